//! What a sweep, its grid or its objective refuses, as data a program can match on; each
//! message is the one the CLI and the Python package print.

use crate::config::{ConfigError, ConfigProblem};
use crate::stepper::StepError;

use super::grid::MAX_GRID_POINTS;

/// A sweep that cannot run, or shards that cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("`{assignment}` is not KEY=VALUE or KEY=START:STOP:STEP")]
    NotAssignment { assignment: String },
    #[error("`{assignment}`: {problem}")]
    BadRange {
        assignment: String,
        problem: RangeProblem,
    },
    /// A count key (`battery.cells_parallel`) swept over a range with fractional values.
    #[error("`{key}={spec}`: `{key}` is a count, but the range gives {got}")]
    FractionalCount { key: String, spec: String, got: f64 },
    #[error("`{key}` is swept twice")]
    SweptTwice { key: String },
    #[error(
        "the grid has more than the {} points a sweep may have",
        MAX_GRID_POINTS
    )]
    TooManyPoints,
    #[error("--shard {text}: expected K/N with 1 <= K <= N (e.g. 2/8)")]
    BadShard { text: String },
    #[error(
        "--objective \"{text}\": {problem} (expected `min|max KEY [subject to KEY <= NUMBER and …]`)"
    )]
    BadObjective {
        text: String,
        problem: ObjectiveProblem,
    },
    #[error(
        "--objective: the points have no key `{key}` (see the JSON point keys, e.g. wh_per_km, \
         accel_0_50_s, top_speed_kmh, off_cycle.time_s)"
    )]
    UnknownObjectiveKey { key: String },
    /// The base parameter file (or a fixed override) is refused.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A swept or fixed key the parameters do not have.
    #[error(transparent)]
    SetKey(ConfigProblem),
    /// The step of every point.
    #[error(transparent)]
    Step(#[from] StepError),
    #[error("sweep merge: no files given")]
    NoFiles,
    #[error("{file}: not a sweep output (no `sweep` key)")]
    NotSweepOutput { file: String },
    /// serde_json's reason, in its words.
    #[error("{file}: `sweep` is not a sweep description: {error}")]
    NotSweepDescription {
        file: String,
        error: serde_json::Error,
    },
    #[error(
        "{file}: a different sweep from {first} (parameters, grid, cycle, dt or objective differ)"
    )]
    DifferentSweep { file: String, first: String },
    #[error("--dt-check {text}: {reason} (expected DT_FINE[:N], e.g. 0.01:10)")]
    BadDtCheck { text: String, reason: String },
    #[error(
        "--dt-check: the fine step {fine_dt_s} s is not smaller than the sweep's --dt {dt_s} s"
    )]
    DtCheckNotFiner { fine_dt_s: f64, dt_s: f64 },
    #[error("--dt-tolerance {value}: expected a fraction > 0 (0.002 = 0.2 %)")]
    BadDtTolerance { value: f64 },
    #[error("{file}: its `dt_check` is not {first}'s (fine step and tolerance must agree)")]
    DifferentDtCheck { file: String, first: String },
    #[error("{file}: `dt_check` is not a step check: {error}")]
    NotDtCheck {
        file: String,
        error: serde_json::Error,
    },
    #[error("{file}: no `points` list")]
    NoPoints { file: String },
    #[error("{file}: a point is not an object")]
    PointNotObject { file: String },
    #[error("{file}: a point has no valid `index`")]
    NoValidIndex { file: String },
    #[error("point {index} is in both {first} and {second}")]
    PointTwice {
        index: usize,
        first: String,
        second: String,
    },
    /// Grid points no shard gave, in grid order.
    #[error(
        "sweep merge: {} of {total} grid points are missing (indices {}): a shard is missing or failed",
        .missing.len(),
        first_indices(.missing)
    )]
    MissingPoints { missing: Vec<usize>, total: usize },
}

/// The first ten indices, then an ellipsis if there are more.
fn first_indices(indices: &[usize]) -> String {
    let shown: Vec<String> = indices.iter().take(10).map(usize::to_string).collect();
    let more = if indices.len() > 10 { ", …" } else { "" };
    format!("{}{more}", shown.join(", "))
}

/// Why `START:STOP:STEP` is not a range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RangeProblem {
    #[error("a range is START:STOP:STEP, a list [V1, V2, …]")]
    NotThreeParts,
    #[error("{value} is given twice (at {index})")]
    RepeatedValue { value: f64, index: usize },
    #[error("the list has no values")]
    EmptyList,
    #[error("`{text}` is not a finite number")]
    NotFinite { text: String },
    #[error("STEP must be > 0, got {step}")]
    StepNotPositive { step: f64 },
    #[error("START ({start}) is above STOP ({stop})")]
    StartAboveStop { start: f64, stop: f64 },
    #[error("{count} values, more than the {} a grid may have", MAX_GRID_POINTS)]
    TooManyValues { count: f64 },
}

/// Why an `--objective` text is not `min|max KEY [subject to …]`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ObjectiveProblem {
    #[error("it starts with min or max")]
    NoSense,
    #[error("one key to minimize or maximize")]
    NotOneKey,
    #[error("`{condition}` has no <=, >=, < or >")]
    NoOperator { condition: String },
    #[error("`{bound}` is not a number")]
    BoundNotANumber { bound: String },
    #[error("`{condition}` is not KEY OP NUMBER")]
    NotKeyOpNumber { condition: String },
}
