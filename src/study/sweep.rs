//! The sweep engine's thread pool: the grid's points ([`evaluate_point`], in `ev_model`) run in
//! parallel with rayon. Everything else of a sweep is re-exported from `ev_model::study::sweep`.

use rayon::prelude::*;
use serde_yaml::Value as Yaml;

pub use ev_model::study::sweep::*;

use super::grid::Shard;
use crate::cycle::Cycle;
use ev_model::study::dt_check::DtCheck;
use ev_model::study::objective::Point;
use ev_model::study::StudyError;

/// A sweep that could not run, or whose points cannot be reported.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("cannot start {threads} threads: {source}")]
    Threads {
        threads: usize,
        source: rayon::ThreadPoolBuildError,
    },
    #[error(transparent)]
    Study(#[from] StudyError),
}

/// `indices` of `spec`'s grid evaluated on `threads` threads (0: all cores), in order.
fn evaluate_all(
    spec: &SweepSpec,
    base_tree: &Yaml,
    source: &str,
    cycle: &Cycle,
    indices: &[usize],
    threads: usize,
) -> Result<Vec<Point>, RunError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| RunError::Threads { threads, source })?;
    Ok(pool.install(|| {
        indices
            .par_iter()
            .map(|&i| evaluate_point(spec, base_tree, source, cycle, i))
            .collect()
    }))
}

/// Run the grid (or one shard of it) on `threads` threads (0: all cores).
pub fn run(
    spec: &SweepSpec,
    base_tree: &Yaml,
    source: &str,
    cycle: &Cycle,
    shard: Option<Shard>,
    threads: usize,
) -> Result<SweepOutput, RunError> {
    let points = evaluate_all(
        spec,
        base_tree,
        source,
        cycle,
        &spec.indices(shard),
        threads,
    )?;
    Ok(spec.finish(shard, points)?)
}

/// `output` with its step check: the sample re-run at the fine step on `threads` threads.
pub fn run_dt_check(
    output: SweepOutput,
    check: &DtCheck,
    base_tree: &Yaml,
    source: &str,
    cycle: &Cycle,
    threads: usize,
) -> Result<SweepOutput, RunError> {
    let fine = evaluate_all(
        &check.fine_spec(&output.spec),
        base_tree,
        source,
        cycle,
        &output.dt_sample(check),
        threads,
    )?;
    Ok(output.with_dt_check(check, &fine))
}
