//! `ev_plant report --out DIR`: simulate and write the HTML report (same as
//! `simulate --report DIR`, with every `simulate` option available).

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use super::simulate::{self, SimulateArgs};

#[derive(Args)]
pub struct ReportArgs {
    /// Directory for index.html (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[command(flatten)]
    pub simulate: SimulateArgs,
}

pub fn run(args: ReportArgs) -> Result<()> {
    let mut simulate = args.simulate;
    if let Some(report) = &simulate.report {
        anyhow::bail!(
            "--out {} and --report {}: `report` writes one report, into --out",
            args.out.display(),
            report.display()
        );
    }
    simulate.report = Some(args.out);
    simulate::run(&simulate)
}
