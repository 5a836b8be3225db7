//! Design studies without threads or files: grids over parameters, objectives, and the
//! per-point evaluation of a sweep (the CLI's `ev_plant sweep` and the Python package share it).

pub mod dt_check;
pub mod grid;
pub mod objective;
pub mod sweep;

mod error;
pub use error::{ObjectiveProblem, RangeProblem, StudyError};
