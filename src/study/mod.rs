//! Design studies: grids of parameter variants run through the offline simulator, judged by
//! an objective, reported as a table, CSV, JSON and plots. Orchestration only — the physics of
//! each run (and the standard performance tests) is in [`crate::model`]; the grid, objective and
//! per-point logic is `ev_model::study`, re-exported here beside the thread pool and plots.

pub use ev_model::study::{dt_check, grid, objective};
pub mod plot;
pub mod sweep;
