//! The sweep engine's thread pool: the grid's points ([`evaluate_point`], in `ev_model`) run in
//! parallel with rayon. Everything else of a sweep is re-exported from `ev_model::study::sweep`.

use rayon::prelude::*;
use serde_yaml::Value as Yaml;

pub use ev_model::study::sweep::*;

use super::grid::Shard;
use crate::cycle::Cycle;

/// Run the grid (or one shard of it) on `threads` threads (0: all cores).
pub fn run(
    spec: &SweepSpec,
    base_tree: &Yaml,
    source: &str,
    cycle: &Cycle,
    shard: Option<Shard>,
    threads: usize,
) -> Result<SweepOutput, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| format!("cannot start {threads} threads: {e}"))?;
    let points = pool.install(|| {
        spec.indices(shard)
            .par_iter()
            .map(|&i| evaluate_point(spec, base_tree, source, cycle, i))
            .collect()
    });
    spec.finish(shard, points).map_err(|e| e.to_string())
}
