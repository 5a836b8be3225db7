//! `ev_plant sweep`: run the simulator over a grid of parameters; `ev_plant sweep merge`: join
//! shard outputs.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};

use ev_plant::cycle::{self, Cycle};
use ev_plant::output::write_file;
use ev_plant::study::dt_check::DtCheck;
use ev_plant::study::grid::Shard;
use ev_plant::study::plot::write_plots;
use ev_plant::study::sweep::{self, SweepOutput, SweepSpec};

/// Where the outputs go, shared by a sweep and a merge.
#[derive(Args)]
pub struct OutputArgs {
    /// Write one CSV row per point.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write `{"sweep": …, "shard": …, "points": […], "best": …}`.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write one PNG per figure (Wh/km, range, 0-50 km/h, top speed, …) into this folder.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// Parameter file; default: the embedded safari vehicle.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// KEY=START:STOP:STEP sweeps KEY; KEY=VALUE fixes it (repeatable). Derived keys:
    /// motor.torque_scale, motor.peak_power_w, battery.cells_parallel, battery.cells_series.
    #[arg(long = "set", value_name = "KEY=START:STOP:STEP")]
    pub sets: Vec<String>,
    /// Built-in cycle name or CSV file.
    #[arg(long, default_value = cycle::DEFAULT_CYCLE)]
    pub cycle: String,
    /// Integration step [s].
    #[arg(long, default_value_t = 0.01, value_parser = super::dt_arg)]
    pub dt: f64,
    /// Repeat the cycle until the battery is empty at every point (driven range).
    #[arg(long)]
    pub until_empty: bool,
    /// e.g. "min wh_per_km subject to accel_0_50_s <= 8 and top_speed_kmh >= 80".
    #[arg(long)]
    pub objective: Option<String>,
    /// Re-run N grid points (default 10, spread evenly, plus the objective's best) at the finer
    /// step DT_FINE [s] and report each metric's relative difference coarse vs fine.
    #[arg(long, value_name = "DT_FINE[:N]")]
    pub dt_check: Option<String>,
    /// With --dt-check: warn when a metric differs by more than this fraction (0.002 = 0.2 %).
    #[arg(long, value_name = "FRACTION", requires = "dt_check")]
    pub dt_tolerance: Option<f64>,
    /// Run only slice K of N (1-based) of the grid; join the slices with `sweep merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Worker threads; 0: one per core.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[command(flatten)]
    pub output: OutputArgs,
}

#[derive(Subcommand)]
pub enum SweepCommand {
    /// Join shard JSON outputs into the result one run over the whole grid gives.
    Merge(MergeArgs),
}

#[derive(Args)]
pub struct MergeArgs {
    /// The shards' --json files.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub output: OutputArgs,
}

pub fn run(args: &SweepArgs) -> Result<()> {
    if let Some(SweepCommand::Merge(merge)) = &args.command {
        return run_merge(merge);
    }
    let (spec, base_tree, source) = SweepSpec::prepare(
        args.params.as_deref(),
        &args.sets,
        &args.cycle,
        args.dt,
        args.until_empty,
        args.objective.as_deref(),
    )
    .map_err(anyhow::Error::msg)?;
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(anyhow::Error::msg)?;
    let check = args
        .dt_check
        .as_deref()
        .map(|text| DtCheck::parse(text, args.dt, args.dt_tolerance))
        .transpose()
        .map_err(anyhow::Error::msg)?;
    let cycle = Cycle::load(&args.cycle)?;
    let started = Instant::now();
    let mut output = sweep::run(&spec, &base_tree, &source, &cycle, shard, args.threads)?;
    let wall_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    if let Some(check) = &check {
        output = sweep::run_dt_check(output, check, &base_tree, &source, &cycle, args.threads)?;
    }
    let check_wall_s = started.elapsed().as_secs_f64();
    write_outputs(&output, &args.output)?;
    if !args.output.quiet {
        report(&output);
        let threads = if args.threads == 0 {
            rayon::current_num_threads()
        } else {
            args.threads
        };
        println!(
            "{} points{} in {wall_s:.2} s on {threads} thread{}{}",
            output.points.len(),
            shard.map_or(String::new(), |s| format!(
                " (shard {s} of {} grid points)",
                spec.grid_points
            )),
            if threads == 1 { "" } else { "s" },
            output.dt_check.as_ref().map_or(String::new(), |c| format!(
                "; dt check: {} points in {check_wall_s:.2} s",
                c.points.len()
            )),
        );
    }
    warn_dt_check(&output);
    every_point_refused(&output)
}

/// A sweep none of whose points ran has no answer: an error, after the outputs that say why.
fn every_point_refused(output: &SweepOutput) -> Result<()> {
    let refused = output.points.iter().filter(|p| p.contains_key("error"));
    match (refused.clone().count(), output.points.len()) {
        (n, total) if n == total && total > 0 => {
            let first = refused
                .filter_map(|p| p.get("error").and_then(serde_json::Value::as_str))
                .next()
                .unwrap_or_default();
            anyhow::bail!("every one of the {total} points was refused; the first: {first}")
        }
        _ => Ok(()),
    }
}

fn run_merge(args: &MergeArgs) -> Result<()> {
    let mut files = Vec::new();
    for path in &args.files {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        let json: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        files.push((path.display().to_string(), json));
    }
    let output = sweep::merge(&files).map_err(anyhow::Error::msg)?;
    write_outputs(&output, &args.output)?;
    if !args.output.quiet {
        report(&output);
    }
    warn_dt_check(&output);
    Ok(())
}

fn write_text(path: &Path, text: &str) -> Result<()> {
    write_file(path, text.as_bytes()).with_context(|| format!("{}: cannot write", path.display()))
}

fn write_outputs(output: &SweepOutput, args: &OutputArgs) -> Result<()> {
    let set = ev_plant::output::FileSet::begin();
    if let Some(path) = &args.json {
        let mut text = serde_json::to_string_pretty(&output.to_json())?;
        text.push('\n');
        write_text(path, &text)?;
    }
    if let Some(path) = &args.csv {
        write_text(path, &sweep::to_csv(output))?;
    }
    if let Some(dir) = &args.plot {
        let files = write_plots(output, dir).map_err(anyhow::Error::msg)?;
        if !args.quiet {
            eprintln!("wrote {} plots into {}", files.len(), dir.display());
        }
    }
    set.complete();
    Ok(())
}

fn report(output: &SweepOutput) {
    print!("{}", sweep::to_table(output));
    let refused = output
        .points
        .iter()
        .filter(|p| p.contains_key("error"))
        .count();
    if refused > 0 {
        println!(
            "{refused} of {} points refused (reasons above)",
            output.points.len()
        );
    }
    if let Some(best) = &output.best {
        let head = if best.satisfied { "best" } else { "objective" };
        println!("{head} ({}): {}", best.objective, best.why);
    } else if output.shard.is_some() && output.spec.objective.is_some() {
        println!("objective: judged after `ev_plant sweep merge` (a shard sees part of the grid)");
    }
    if let Some(check) = &output.dt_check {
        print!("{}", check.summary());
    }
}

/// A step check above its tolerance is said on stderr, even with --quiet.
fn warn_dt_check(output: &SweepOutput) {
    if let Some(warning) = output.dt_check.as_ref().and_then(|c| c.warning.as_ref()) {
        eprintln!("{warning}");
    }
}
