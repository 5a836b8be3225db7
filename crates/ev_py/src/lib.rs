//! `ev_plant._model`: the native half of the `ev_plant` Python package (README "Python").
//!
//! Thin wrappers over `ev_model`: the parameters, cycles, offline runner, performance tests
//! and sweep points are the model crate's own, so results equal the CLI's bit for bit. Arrays
//! cross the boundary as little-endian `f64` bytes (the Python half views them as NumPy
//! arrays); summaries and sweep points as JSON text (doubles written shortest-exact). Long runs
//! release the GIL and look for signals every [`SIGNAL_CHECK_INTERVAL`] of wall time.

use std::ffi::c_ulong;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Mutex, OnceLock, PoisonError, TryLockError};
use std::time::{Duration, Instant};

use ev_calib::fitted::parameter_file;
use ev_calib::{calibrate, FitKey, FitOptions, Problem, Trip, TripOptions};
use ev_model::config::{self, ConfigError};
use ev_model::cycle::{Cycle as ModelCycle, CycleError, CycleProblem};
use ev_model::inputs;
use ev_model::measured::{Mapping, Measured};
use ev_model::model::performance::PerformanceSummary;
use ev_model::model::{self, Caches, Pedals, State};
use ev_model::route::Route;
use ev_model::sim::{self, Record, RunError, RunOptions, STEP_COLUMNS};
use ev_model::stepper::{check_dt, Command, StepError, Stepped, Stepper};
use ev_model::study::dt_check::DtCheck;
use ev_model::study::objective::Point;
use ev_model::study::sweep::{self, ParamsText, SweepOutput, SweepSpec};
use ev_model::study::StudyError;
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict, PyTuple};

mod plants;

create_exception!(
    _model,
    ParameterError,
    PyValueError,
    "A parameter set the model refuses: `.source` (a file, or `override` for a KEY=VALUE override), `.key` (dotted, or None), `.reason`."
);
create_exception!(
    _model,
    CycleFileError,
    PyValueError,
    "A cycle or route the model refuses: `.source`, `.line` (1-based, or None), `.reason`."
);

/// Wall time between two looks for a pending signal (Ctrl-C) during a long run: each look is
/// a GIL round trip, and an interrupt is answered within about one of these.
const SIGNAL_CHECK_INTERVAL: Duration = Duration::from_millis(5);

/// Steps between two looks at the clock (≈ 0.1 ms of stepping; a look costs ≈ 25 ns).
const CLOCK_CHECK_STEPS: u64 = 1 << 10;

/// The node whose section of a ROS 2 parameter file applies (as `ev_plant simulate` reads it).
const NODE: &str = "vehicle_plant";

fn parameter_error(py: Python<'_>, e: &ConfigError) -> PyErr {
    let err = ParameterError::new_err(e.to_string());
    let value = err.value(py);
    // Attribute setting on a fresh exception instance cannot fail.
    let _ = value.setattr("source", e.source.clone());
    let _ = value.setattr("key", e.key.clone());
    let _ = value.setattr("reason", e.reason.to_string());
    err
}

fn cycle_error(py: Python<'_>, e: &CycleError) -> PyErr {
    let err = CycleFileError::new_err(e.to_string());
    let value = err.value(py);
    let _ = value.setattr("source", e.source.clone());
    let _ = value.setattr("line", e.line);
    let _ = value.setattr("reason", e.reason.to_string());
    err
}

fn value_error(e: impl ToString) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A step the model refuses, named as the Python caller gave it (`dt`, `dt_s`).
fn step_error(name: &str, e: StepError) -> PyErr {
    value_error(format!("{name}: {e}"))
}

fn json_text(value: &impl serde::Serialize) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// `f64`s as little-endian bytes, for `numpy.frombuffer`.
fn f64_bytes<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyByteArray> {
    let mut bytes = Vec::with_capacity(values.len() * 8);
    for v in values {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    PyByteArray::new(py, &bytes)
}

/// Step rows as one bytearray of float64 columns (`[column][step]`), transposed in place.
fn columns_bytearray<'py>(
    py: Python<'py>,
    rows: &[[f64; STEP_COLUMNS.len()]],
) -> PyResult<Bound<'py, PyByteArray>> {
    let n = rows.len();
    PyByteArray::new_with(py, n * STEP_COLUMNS.len() * 8, |bytes| {
        for (k, row) in rows.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                let at = (c * n + k) * 8;
                bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
            }
        }
        Ok(())
    })
}

/// A vehicle's parameters: a parameter file's text and the `KEY=VALUE` overrides laid over it,
/// validated as `ev_plant simulate --params FILE --set KEY=VALUE …` validates them.
#[pyclass(module = "ev_plant._model", frozen, skip_from_py_object)]
#[derive(Clone)]
pub struct Params {
    /// What a sweep description names: the path as given, the embedded default, or `<dict>`.
    label: String,
    text: String,
    text_source: String,
    overrides: Vec<String>,
    pub(crate) params: model::Params,
}

impl Params {
    fn build(
        py: Python<'_>,
        label: String,
        text: String,
        text_source: String,
        overrides: Vec<String>,
    ) -> PyResult<Self> {
        let (tree, source) = config::load_tree_text(&text, &text_source, NODE, &overrides)
            .map_err(|e| parameter_error(py, &e))?;
        let params =
            config::params_from_tree(tree, &source).map_err(|e| parameter_error(py, &e))?;
        Ok(Self {
            label,
            text,
            text_source,
            overrides,
            params,
        })
    }
}

#[pymethods]
impl Params {
    /// The embedded default (params/safari.yaml: the paper's safari vehicle).
    #[new]
    fn new(py: Python<'_>) -> PyResult<Self> {
        Self::build(
            py,
            config::EMBEDDED_SAFARI.into(),
            model::Params::SAFARI_YAML.into(),
            config::EMBEDDED_SAFARI.into(),
            Vec::new(),
        )
    }

    /// A ROS 2 parameter file (`/**: ros__parameters: {...}`), as `--params` reads it.
    #[staticmethod]
    fn from_yaml(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let (text, source) = config::read(&path).map_err(|e| parameter_error(py, &e))?;
        Self::build(py, path.display().to_string(), text, source, Vec::new())
    }

    /// Copies with partial parameter files laid over the file, in order, as `simulate --overlay`
    /// lays them (below the `set` overrides, which apply after them).
    fn with_overlays(&self, py: Python<'_>, paths: Vec<PathBuf>) -> PyResult<Self> {
        let overlays: Vec<&std::path::Path> = paths.iter().map(PathBuf::as_path).collect();
        let (text, source) = config::overlay_text(&self.text, &self.text_source, &overlays, NODE)
            .map_err(|e| parameter_error(py, &e))?;
        let label = paths.iter().fold(self.label.clone(), |label, p| {
            format!("{label} + {}", p.display())
        });
        Self::build(py, label, text, source, self.overrides.clone())
    }

    /// Parameters from YAML (or JSON) text of the parameter-file shape; `source` names it in
    /// errors.
    #[staticmethod]
    #[pyo3(signature = (text, source = "<dict>".to_string()))]
    fn from_text(py: Python<'_>, text: String, source: String) -> PyResult<Self> {
        Self::build(py, source.clone(), text, source, Vec::new())
    }

    /// Copies with `KEY=VALUE` overrides appended (values as YAML text, as `--set` takes them).
    fn with_overrides(&self, py: Python<'_>, assignments: Vec<String>) -> PyResult<Self> {
        let mut overrides = self.overrides.clone();
        overrides.extend(assignments);
        Self::build(
            py,
            self.label.clone(),
            self.text.clone(),
            self.text_source.clone(),
            overrides,
        )
    }

    /// The validated parameters as JSON text (nested groups, keys with units).
    fn to_json(&self) -> PyResult<String> {
        json_text(&self.params)
    }

    /// Every parameter as `(dotted key, JSON value text)`, in file order.
    fn flat(&self) -> PyResult<Vec<(String, String)>> {
        config::flatten(&self.params)
            .into_iter()
            .map(|(k, v)| Ok((k, json_text(&v)?)))
            .collect()
    }

    /// Where the parameters came from, with "with overrides" when overridden.
    #[getter]
    fn source(&self) -> String {
        if self.overrides.is_empty() {
            self.text_source.clone()
        } else {
            format!("{} with overrides", self.text_source)
        }
    }

    /// The `KEY=VALUE` overrides applied, in order.
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.overrides.clone()
    }

    /// Pickles as what made it (the file text and overrides), rebuilt in the other process.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let restore = py.import("ev_plant._model")?.getattr("_restore_params")?;
        let args = (
            me.label.clone(),
            me.text.clone(),
            me.text_source.clone(),
            me.overrides.clone(),
        );
        PyTuple::new(py, [restore.into_any(), args.into_pyobject(py)?.into_any()])
    }
}

#[pyfunction]
fn _restore_params(
    py: Python<'_>,
    label: String,
    text: String,
    text_source: String,
    overrides: Vec<String>,
) -> PyResult<Params> {
    Params::build(py, label, text, text_source, overrides)
}

/// How a cycle was made, so that it can be made again in another process.
#[derive(Clone)]
enum CycleRecipe {
    /// A built-in name or a CSV path, as `--cycle` takes it.
    Load(String),
    /// CSV text, its source in errors and the cycle's name.
    Text(String, String, String),
}

/// A drive cycle: speed against time, optionally grade, optionally a route (grade by distance).
#[pyclass(module = "ev_plant._model", frozen, skip_from_py_object)]
#[derive(Clone)]
pub struct Cycle {
    recipe: CycleRecipe,
    route: Option<(String, String)>,
    cycle: ModelCycle,
}

impl Cycle {
    fn make(
        py: Python<'_>,
        recipe: CycleRecipe,
        route: Option<(String, String)>,
    ) -> PyResult<Self> {
        let mut cycle = match &recipe {
            CycleRecipe::Load(name) => ModelCycle::load(name),
            CycleRecipe::Text(text, source, name) => {
                ModelCycle::parse_csv(text, source).map(|mut c| {
                    c.name = name.clone();
                    c
                })
            }
        }
        .map_err(|e| cycle_error(py, &e))?;
        if let Some((text, source)) = &route {
            let parsed = Route::parse_csv(text, source).map_err(|e| cycle_error(py, &e))?;
            cycle = cycle.with_route(parsed);
        }
        Ok(Self {
            recipe,
            route,
            cycle,
        })
    }

    /// What a sweep description names as its cycle (`--cycle`'s argument).
    fn spec_name(&self) -> String {
        match &self.recipe {
            CycleRecipe::Load(name) => name.clone(),
            CycleRecipe::Text(_, source, _) => source.clone(),
        }
    }
}

#[pymethods]
impl Cycle {
    /// A built-in cycle by name (`wltc_class3b`, `nedc`, `us06`, …) or a CSV file path.
    #[new]
    fn new(py: Python<'_>, name_or_path: String) -> PyResult<Self> {
        Self::make(py, CycleRecipe::Load(name_or_path), None)
    }

    /// A cycle from CSV text (`time_s` and `speed_mps` or `speed_kmh`, optional `grade_pct`).
    #[staticmethod]
    #[pyo3(signature = (text, source, name = None))]
    fn from_csv_text(
        py: Python<'_>,
        text: String,
        source: String,
        name: Option<String>,
    ) -> PyResult<Self> {
        let name = name.unwrap_or_else(|| source.clone());
        Self::make(py, CycleRecipe::Text(text, source, name), None)
    }

    /// This cycle on a route: a CSV file of `distance_m` with `grade_pct` or `elevation_m`
    /// (as `simulate --route`).
    fn with_route(&self, py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| {
            cycle_error(
                py,
                &CycleError {
                    source: source.clone(),
                    line: None,
                    reason: CycleProblem::CannotRead(e),
                },
            )
        })?;
        Self::make(py, self.recipe.clone(), Some((text, source)))
    }

    /// The built-in cycles: `(name, description)`.
    #[staticmethod]
    fn built_in() -> Vec<(String, String)> {
        ev_model::cycle::built_in_names()
            .map(|(n, d)| (n.to_string(), d.to_string()))
            .collect()
    }

    #[getter]
    fn name(&self) -> String {
        self.cycle.name.clone()
    }

    /// Sample times [s], as float64 bytes.
    fn _time_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyByteArray> {
        f64_bytes(py, &self.cycle.time_s)
    }

    /// Reference speeds [m/s], as float64 bytes.
    fn _speed_mps<'py>(&self, py: Python<'py>) -> Bound<'py, PyByteArray> {
        f64_bytes(py, &self.cycle.speed_mps)
    }

    /// Grade per sample [rad], as float64 bytes, or None.
    fn _grade_rad<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyByteArray>> {
        self.cycle.grade_rad.as_deref().map(|g| f64_bytes(py, g))
    }

    /// Duration from the first sample to the last [s].
    #[getter]
    fn duration_s(&self) -> f64 {
        self.cycle.duration_s()
    }

    /// Distance of the reference trace [m].
    #[getter]
    fn distance_m(&self) -> f64 {
        self.cycle.distance_m()
    }

    /// Named phases: `(name, start_s, end_s)`.
    #[getter]
    fn phases(&self) -> Vec<(String, f64, f64)> {
        self.cycle
            .phases
            .iter()
            .map(|p| (p.name.clone(), p.start_s, p.end_s))
            .collect()
    }

    #[getter]
    fn has_route(&self) -> bool {
        self.cycle.route.is_some()
    }

    fn __repr__(&self) -> String {
        format!(
            "Cycle({:?}: {} samples, {:.1} s, {:.3} km{})",
            self.cycle.name,
            self.cycle.time_s.len(),
            self.cycle.duration_s(),
            self.cycle.distance_m() / 1000.0,
            if self.cycle.route.is_some() {
                ", on a route"
            } else {
                ""
            }
        )
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let restore = py.import("ev_plant._model")?.getattr("_restore_cycle")?;
        let (kind, a, b, c) = match &me.recipe {
            CycleRecipe::Load(name) => ("load", name.clone(), String::new(), String::new()),
            CycleRecipe::Text(t, s, n) => ("text", t.clone(), s.clone(), n.clone()),
        };
        let args = (kind, a, b, c, me.route.clone());
        PyTuple::new(py, [restore.into_any(), args.into_pyobject(py)?.into_any()])
    }
}

#[pyfunction]
fn _restore_cycle(
    py: Python<'_>,
    kind: &str,
    a: String,
    b: String,
    c: String,
    route: Option<(String, String)>,
) -> PyResult<Cycle> {
    let recipe = match kind {
        "load" => CycleRecipe::Load(a),
        _ => CycleRecipe::Text(a, b, c),
    };
    Cycle::make(py, recipe, route)
}

/// Looks for a pending signal from a thread without the GIL. Only on the main thread (the one
/// Python runs signal handlers on: elsewhere a look finds nothing and only costs the GIL), and
/// at most every [`SIGNAL_CHECK_INTERVAL`], so the check rate does not depend on step speed.
struct SignalWatch {
    main_thread: bool,
    last: Instant,
    /// The signal handler's exception (KeyboardInterrupt for SIGINT), once raised.
    pending: Option<PyErr>,
}

impl SignalWatch {
    fn new(py: Python<'_>) -> Self {
        Self {
            main_thread: on_main_thread(py),
            last: Instant::now(),
            pending: None,
        }
    }

    /// Called every step with the step count: looks at the clock every
    /// [`CLOCK_CHECK_STEPS`] steps. Inlined into the drive loop: a call on every step would
    /// keep the loop's state out of registers.
    #[inline(always)]
    fn interrupted_at(&mut self, steps: u64) -> bool {
        steps.is_multiple_of(CLOCK_CHECK_STEPS) && self.main_thread && self.interrupted()
    }

    /// Runs the signal handlers if [`SIGNAL_CHECK_INTERVAL`] has passed since the last look;
    /// true once one raised.
    #[cold]
    #[inline(never)]
    fn interrupted(&mut self) -> bool {
        if self.pending.is_some() {
            return true;
        }
        if !self.main_thread || self.last.elapsed() < SIGNAL_CHECK_INTERVAL {
            return false;
        }
        self.last = Instant::now();
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            self.pending = Some(e);
            return true;
        }
        false
    }

    /// The exception to raise for a call stopped after `what`: KeyboardInterrupt saying so for
    /// SIGINT, a handler's own exception as it raised it.
    fn error(self, py: Python<'_>, what: String) -> PyErr {
        match self.pending {
            Some(e) if e.is_instance_of::<PyKeyboardInterrupt>(py) => {
                PyKeyboardInterrupt::new_err(what)
            }
            Some(e) => e,
            None => PyKeyboardInterrupt::new_err(what),
        }
    }
}

/// `threading.main_thread().ident`, read when the module is imported.
static MAIN_THREAD_IDENT: OnceLock<c_ulong> = OnceLock::new();

extern "C" {
    // CPython's stable ABI: the calling thread's `threading.get_ident()`, without running any
    // Python code (which would run, and could swallow, a pending signal's handler).
    fn PyThread_get_thread_ident() -> c_ulong;
}

/// Is this the interpreter's main thread? Unknown (the module not initialised): assume so, as
/// a look for signals from another thread is harmless.
fn on_main_thread(_py: Python<'_>) -> bool {
    // SAFETY: a plain C call that reads the thread id; the GIL is held (`_py`).
    let me = unsafe { PyThread_get_thread_ident() };
    MAIN_THREAD_IDENT.get().is_none_or(|&main| main == me)
}

/// Drive `cycle` as `ev_plant simulate` does. Returns `(summary JSON, columns as float64
/// bytes [column][step] or None, steps)`; `summary["wall_time_s"]` is the drive's wall time.
#[pyfunction]
#[pyo3(signature = (params, cycle, dt_s = 0.01, until_empty = false, laps = 1, columns = true))]
fn _simulate<'py>(
    py: Python<'py>,
    params: &Params,
    cycle: &Cycle,
    dt_s: f64,
    until_empty: bool,
    laps: u32,
    columns: bool,
) -> PyResult<(String, Option<Bound<'py, PyByteArray>>, usize)> {
    if laps < 1 {
        return Err(value_error(format!("laps must be >= 1, got {laps}")));
    }
    let options = RunOptions {
        dt_s,
        laps,
        until_empty,
        ..RunOptions::default()
    };
    let (params, cycle) = (&params.params, &cycle.cycle);
    let mut watch = SignalWatch::new(py);
    let (result, rows, wall_time_s) = py
        .detach(|| {
            let started = Instant::now();
            let mut rows = Vec::new();
            let result = if columns {
                let expected = (cycle.duration_s() / dt_s).ceil() * f64::from(laps);
                // A run too long to keep every step of raises MemoryError, not an abort.
                if rows
                    .try_reserve(if until_empty { 0 } else { expected as usize })
                    .is_err()
                {
                    return Err(expected);
                }
                sim::drive_with(params, cycle, &options, |r: &Record| {
                    rows.push(r.values());
                    if watch.interrupted_at(r.state.step) {
                        ControlFlow::Break(())
                    } else {
                        ControlFlow::Continue(())
                    }
                })
            } else {
                sim::drive_with(params, cycle, &options, |r: &Record| {
                    if watch.interrupted_at(r.state.step) {
                        ControlFlow::Break(())
                    } else {
                        ControlFlow::Continue(())
                    }
                })
            };
            Ok((result, rows, started.elapsed().as_secs_f64()))
        })
        .map_err(|steps| {
            PyMemoryError::new_err(format!(
                "simulate: {steps} steps of {} columns do not fit in memory; columns=False keeps \
             only the summary",
                STEP_COLUMNS.len()
            ))
        })?;
    let drive = result.map_err(|e| match e {
        RunError::Stopped(steps) => {
            watch.error(py, format!("simulate stopped after {steps} steps"))
        }
        RunError::BadStep(e) => step_error("dt", e),
    })?;
    let mut summary = drive.summary(params, cycle);
    summary.wall_time_s = wall_time_s;
    let bytes = if columns {
        Some(columns_bytearray(py, &rows)?)
    } else {
        None
    };
    Ok((json_text(&summary)?, bytes, rows.len()))
}

/// The standard performance tests (the flat `accel_0_50_s`, `top_speed_kmh`, … keys of a
/// summary), with the starting torque `cycle` asks for; JSON text.
#[pyfunction]
#[pyo3(signature = (params, cycle, dt_s = 0.01))]
fn _perf(params: &Params, cycle: &Cycle, dt_s: f64) -> PyResult<String> {
    check_dt(dt_s).map_err(|e| step_error("dt", e))?;
    let c = &cycle.cycle;
    json_text(&PerformanceSummary::compute(
        &params.params,
        dt_s,
        &c.time_s,
        &c.speed_mps,
        c.grade_rad.as_deref(),
    ))
}

/// One row of the parameter catalog as Python sees it: key, unit, description, choices, and
/// the bounds `((low, open), (high, open))` validation refuses a value outside of.
type CatalogRow = (
    &'static str,
    Option<&'static str>,
    &'static str,
    Vec<&'static str>,
    ((f64, bool), (f64, bool)),
    String,
);

/// Every model key's catalog row, in parameter-file order (`Params.describe`).
#[pyfunction]
fn _parameter_catalog() -> Vec<CatalogRow> {
    ev_model::catalog::PARAMETERS
        .iter()
        .map(|p| {
            let rule = if p.choices.is_empty() {
                p.bounds.rule()
            } else {
                String::new()
            };
            (
                p.key,
                p.unit,
                p.description,
                p.choices.to_vec(),
                p.bounds.ends(),
                rule,
            )
        })
        .collect()
}

/// The names of the step columns, in order (`simulate --csv`'s header).
#[pyfunction]
fn step_columns() -> Vec<&'static str> {
    STEP_COLUMNS.to_vec()
}

/// A copy of a plant's whole state (speed, distance, battery, ledger, filters), for rollback.
#[pyclass(module = "ev_plant._model", frozen, skip_from_py_object)]
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct PlantState {
    state: State,
    // The run's caches go with the state, so a rolled-back plant steps on bit for bit.
    caches: Caches,
    dt_s: f64,
}

#[pymethods]
impl PlantState {
    /// Steps taken.
    #[getter]
    fn step(&self) -> u64 {
        self.state.step
    }
    #[getter]
    fn speed_mps(&self) -> f64 {
        self.state.speed_mps
    }
    #[getter]
    fn distance_m(&self) -> f64 {
        self.state.distance_m
    }
    #[getter]
    fn soc(&self) -> f64 {
        self.state.battery.soc
    }
    /// Energy drawn from the battery so far [Wh].
    #[getter]
    fn battery_energy_wh(&self) -> f64 {
        self.state.ledger.battery_wh()
    }
    /// Pickles as its whole state, every double exact (YAML text: NaN survives too).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let text = serde_yaml::to_string(slf.get()).map_err(value_error)?;
        let restore = py
            .import("ev_plant._model")?
            .getattr("_restore_plant_state")?;
        PyTuple::new(
            py,
            [restore.into_any(), (text,).into_pyobject(py)?.into_any()],
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "PlantState(step={}, t_s={}, speed_mps={}, soc={})",
            self.state.step,
            sim::ns_to_s(self.state.step * sim::step_ns(self.dt_s)),
            self.state.speed_mps,
            self.state.battery.soc
        )
    }
}

#[pyfunction]
fn _restore_plant_state(text: &str) -> PyResult<PlantState> {
    serde_yaml::from_str(text).map_err(|e| value_error(format!("not a pickled PlantState: {e}")))
}

/// One step's outputs: the step columns of the signal catalog (`t_s`, `speed_mps`,
/// `motor_torque_nm`, `pack_voltage_v`, `pack_current_a`, `soc`, limits as 0/1, …;
/// `reference_speed_mps` is NaN: a plant has no reference).
#[pyclass(module = "ev_plant._model", frozen)]
pub struct Step {
    values: [f64; STEP_COLUMNS.len()],
}

#[pymethods]
impl Step {
    fn __getattr__(&self, name: &str) -> PyResult<f64> {
        STEP_COLUMNS
            .iter()
            .position(|c| *c == name)
            .map(|i| self.values[i])
            .ok_or_else(|| {
                pyo3::exceptions::PyAttributeError::new_err(format!(
                    "Step has no column `{name}` (columns: {})",
                    STEP_COLUMNS.join(", ")
                ))
            })
    }

    /// `{column: value}` in column order.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in STEP_COLUMNS.iter().zip(self.values) {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    fn __dir__(&self) -> Vec<&'static str> {
        STEP_COLUMNS.to_vec()
    }

    /// A step's outputs are what the model computed: they cannot be set.
    fn __setattr__(&self, name: &str, _value: &Bound<'_, PyAny>) -> PyResult<()> {
        Err(read_only(name))
    }

    fn __delattr__(&self, name: &str) -> PyResult<()> {
        Err(read_only(name))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let restore = py.import("ev_plant._model")?.getattr("_restore_step")?;
        let values = slf.get().values.to_vec();
        PyTuple::new(
            py,
            [restore.into_any(), (values,).into_pyobject(py)?.into_any()],
        )
    }

    fn __repr__(&self) -> String {
        let shown: Vec<String> = [
            "t_s",
            "speed_mps",
            "motor_torque_nm",
            "pack_current_a",
            "soc",
        ]
        .iter()
        .map(|k| {
            let i = STEP_COLUMNS.iter().position(|c| c == k).expect("a column");
            format!("{k}={}", self.values[i])
        })
        .collect();
        format!("Step({})", shown.join(", "))
    }
}

fn read_only(name: &str) -> PyErr {
    let what = if STEP_COLUMNS.contains(&name) {
        format!("`{name}` is one of its columns")
    } else {
        format!("nor has it a column `{name}`")
    };
    pyo3::exceptions::PyAttributeError::new_err(format!(
        "a Step is read-only: its values are the outputs the model computed ({what}); \
         step.to_dict() gives a dict to change"
    ))
}

#[pyfunction]
fn _restore_step(values: Vec<f64>) -> PyResult<Step> {
    let values = values.try_into().map_err(|v: Vec<f64>| {
        value_error(format!(
            "not a pickled Step: {} values, a step has {}",
            v.len(),
            STEP_COLUMNS.len()
        ))
    })?;
    Ok(Step { values })
}

/// The plant for co-simulation: the model stepped at a fixed `dt`, the pedals from the caller.
/// Shared between threads it works: each call has the plant to itself (README "Python"), and
/// one waiting for another (a `step_many` that released the GIL) waits without the GIL.
#[pyclass(module = "ev_plant._model", subclass, frozen)]
pub struct Plant {
    core: Mutex<PlantCore>,
}

/// What a plant holds; [`Plant::with_core`] hands it to one call at a time.
struct PlantCore {
    params: model::Params,
    stepper: Stepper,
    dt_ns: u64,
}

impl PlantCore {
    #[inline]
    fn advance(
        &mut self,
        accelerator: f64,
        brake: f64,
        grade_rad: f64,
    ) -> [f64; STEP_COLUMNS.len()] {
        let command = Command::Pedals(Pedals { accelerator, brake });
        let Stepped { outputs, .. } = self.stepper.step(&self.params, command, grade_rad, None);
        let state = &self.stepper.state;
        Record {
            t_s: sim::ns_to_s(state.step * self.dt_ns),
            lap: 0,
            reference_mps: f64::NAN,
            pedals: Pedals {
                accelerator: outputs.accelerator,
                brake: outputs.brake,
            },
            outputs: &outputs,
            state,
        }
        .values()
    }
}

impl Plant {
    /// `f` with the plant to itself: at once when no other thread has it, else after waiting
    /// for it with the GIL released (the other thread may need the GIL to finish).
    fn with_core<R: Send>(&self, py: Python<'_>, f: impl FnOnce(&mut PlantCore) -> R + Send) -> R {
        match self.core.try_lock() {
            Ok(mut core) => f(&mut core),
            Err(TryLockError::Poisoned(poisoned)) => f(&mut poisoned.into_inner()),
            Err(TryLockError::WouldBlock) => {
                py.detach(|| f(&mut self.core.lock().unwrap_or_else(PoisonError::into_inner)))
            }
        }
    }
}

/// Column indices a caller asked for, each below the number of step columns.
fn check_columns(what: &str, columns: &[usize]) -> PyResult<()> {
    match columns.iter().find(|&&c| c >= STEP_COLUMNS.len()) {
        Some(c) => Err(value_error(format!(
            "{what}: column index {c} is not below {}",
            STEP_COLUMNS.len()
        ))),
        None => Ok(()),
    }
}

/// Are the pedal and grade bytes `n` float64 values each (`grade` None: no grade)?
fn inputs_of_length(n: usize, accelerator: &[u8], brake: &[u8], grade: Option<&[u8]>) -> bool {
    accelerator.len() == n * 8 && brake.len() == n * 8 && grade.is_none_or(|g| g.len() == n * 8)
}

/// The `k`-th little-endian `f64` of `bytes` (the caller checked the length).
fn f64_at(bytes: &[u8], k: usize) -> f64 {
    f64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().expect("8 bytes"))
}

/// Pedals and grade under the model's input policy, each named as Python names it.
fn admit_inputs(accelerator: f64, brake: f64, grade_rad: f64) -> Result<(), inputs::InputError> {
    inputs::pedal_input("accelerator", accelerator)
        .and(inputs::pedal_input("brake", brake))
        .and(inputs::grade_input("grade_rad", grade_rad))
        .map(|_| ())
}

/// Pedals and grade under the model's input policy (docs/model.md, "Inputs"), as the ROS plant
/// and the FMU take them: refused before the step, naming the value (and its index in a
/// sequence).
fn check_inputs(accelerator: f64, brake: f64, grade_rad: f64, at: Option<usize>) -> PyResult<()> {
    admit_inputs(accelerator, brake, grade_rad).map_err(|e| match at {
        Some(i) => value_error(format!("at index {i}: {e}")),
        None => value_error(e),
    })
}

#[pymethods]
impl Plant {
    /// A plant at rest with the battery at `battery.soc_initial`, stepped every `dt_s` [s].
    #[new]
    #[pyo3(signature = (params, dt_s = 0.01))]
    fn new(params: &Params, dt_s: f64) -> PyResult<Self> {
        let params = params.params.clone();
        Ok(Self {
            core: Mutex::new(PlantCore {
                stepper: Stepper::new(&params, dt_s, 1).map_err(|e| step_error("dt_s", e))?,
                params,
                dt_ns: sim::step_ns(dt_s),
            }),
        })
    }

    /// One step of `dt_s` with accelerator and brake in [0, 1] (both pressed: brake only) and
    /// extra grade [rad] on top of `road.grade_deg`. A pedal outside [0, 1] (50 for 50 %), a
    /// grade steeper than 45°, NaN or infinite: ValueError, the plant unchanged.
    #[pyo3(signature = (accelerator, brake, grade_rad = 0.0))]
    fn step(&self, py: Python<'_>, accelerator: f64, brake: f64, grade_rad: f64) -> PyResult<Step> {
        check_inputs(accelerator, brake, grade_rad, None)?;
        Ok(Step {
            values: self.with_core(py, |core| core.advance(accelerator, brake, grade_rad)),
        })
    }

    /// Steps for whole pedal sequences, the GIL released. The inputs are float64 values as
    /// little-endian bytes (`numpy.ndarray.tobytes`), `n` each (`grade` None: no grade); the
    /// result is a bytearray of the chosen `columns` (indices into [`STEP_COLUMNS`]) as
    /// little-endian float64, `[column][step]`. Private to `ev_plant.Plant.step_many`, which
    /// makes the bytes and wraps the result: the limited API of CPython 3.10 has no buffer
    /// protocol, and bytes keep every access bounds-checked. Every input is checked before the
    /// first step (a bad one changes nothing). A signal (Ctrl-C) is looked for every
    /// [`SIGNAL_CHECK_INTERVAL`]: it raises, and the plant is rolled back to where the call
    /// found it.
    #[pyo3(signature = (accelerator, brake, grade, columns))]
    fn _step_many<'py>(
        &self,
        py: Python<'py>,
        accelerator: &[u8],
        brake: &[u8],
        grade: Option<&[u8]>,
        columns: Vec<usize>,
    ) -> PyResult<Bound<'py, PyByteArray>> {
        let n = accelerator.len() / 8;
        if !inputs_of_length(n, accelerator, brake, grade) {
            return Err(value_error(
                "step_many: accelerator, brake and grade_rad must be float64 bytes of one length",
            ));
        }
        check_columns("step_many", &columns)?;
        let value = f64_at;
        for k in 0..n {
            let g = grade.map_or(0.0, |g| value(g, k));
            check_inputs(value(accelerator, k), value(brake, k), g, Some(k))?;
        }
        PyByteArray::new_with(py, columns.len() * n * 8, |out| {
            // The bytearray is not yet visible to Python: no other thread can reach it.
            let mut watch = SignalWatch::new(py);
            let interrupted = py.detach(|| {
                let mut core = self.core.lock().unwrap_or_else(PoisonError::into_inner);
                let before = (core.stepper.state.clone(), core.stepper.caches);
                for k in 0..n {
                    if k > 0 && watch.interrupted_at(k as u64) {
                        (core.stepper.state, core.stepper.caches) = before;
                        return Some(k);
                    }
                    let g = grade.map_or(0.0, |g| value(g, k));
                    let row = core.advance(value(accelerator, k), value(brake, k), g);
                    for (j, &c) in columns.iter().enumerate() {
                        let at = (j * n + k) * 8;
                        out[at..at + 8].copy_from_slice(&row[c].to_le_bytes());
                    }
                }
                None
            });
            match interrupted {
                None => Ok(()),
                Some(k) => Err(watch.error(
                    py,
                    format!(
                        "step_many interrupted after {k} of {n} steps; the plant is rolled back \
                         to where the call found it"
                    ),
                )),
            }
        })
    }

    /// A copy of the whole state; assign one back to roll the plant back to it.
    #[getter]
    fn get_state(&self, py: Python<'_>) -> PlantState {
        self.with_core(py, |core| PlantState {
            state: core.stepper.state.clone(),
            caches: core.stepper.caches,
            dt_s: core.stepper.tick_dt_s(),
        })
    }

    /// Refused from a plant of another `dt_s`: its step count would mean another time.
    #[setter]
    fn set_state(&self, py: Python<'_>, state: &PlantState) -> PyResult<()> {
        self.with_core(py, |core| {
            if state.dt_s != core.stepper.tick_dt_s() {
                return Err(value_error(format!(
                    "Plant.state: the state is of a plant with dt_s {} s, this plant steps {} s",
                    state.dt_s,
                    core.stepper.tick_dt_s()
                )));
            }
            core.stepper.state = state.state.clone();
            core.stepper.caches = state.caches;
            Ok(())
        })
    }

    /// Back to rest, battery at `battery.soc_initial`.
    fn reset(&self, py: Python<'_>) {
        self.with_core(py, |core| core.stepper.reset(&core.params))
    }

    #[getter]
    fn dt_s(&self, py: Python<'_>) -> f64 {
        self.with_core(py, |core| core.stepper.tick_dt_s())
    }

    /// Simulated time [s]: steps × dt (in whole nanoseconds, as the runner counts it).
    #[getter]
    fn t_s(&self, py: Python<'_>) -> f64 {
        self.with_core(py, |core| {
            sim::ns_to_s(core.stepper.state.step * core.dt_ns)
        })
    }

    #[getter]
    fn speed_mps(&self, py: Python<'_>) -> f64 {
        self.with_core(py, |core| core.stepper.state.speed_mps)
    }

    #[getter]
    fn soc(&self, py: Python<'_>) -> f64 {
        self.with_core(py, |core| core.stepper.state.battery.soc)
    }
}

/// A prepared sweep: its description, the parameter tree its points start from, the cycle.
/// Picklable (it pickles as what made it), so an executor can evaluate points in other
/// processes or machines.
#[pyclass(module = "ev_plant._model", frozen)]
pub struct SweepJob {
    params: Params,
    sets: Vec<String>,
    cycle: Cycle,
    spec: SweepSpec,
    base_tree: serde_yaml::Value,
    source: String,
    /// `dt_check` and `dt_tolerance` as given (what the job pickles as), and parsed.
    dt_check_text: Option<String>,
    dt_check: Option<DtCheck>,
}

impl SweepJob {
    /// Point `index`, or None once `stop` answers true (asked every few hundred steps).
    fn evaluate_until(&self, index: usize, stop: impl FnMut() -> bool) -> Option<Point> {
        sweep::evaluate_point_until(
            &self.spec,
            &self.base_tree,
            &self.source,
            &self.cycle.cycle,
            index,
            stop,
        )
    }

    /// The result; with a step check, its sample re-run at the fine step in this thread.
    fn output(&self, py: Python<'_>, points: Vec<Point>) -> PyResult<(String, String)> {
        let mut output: SweepOutput = self.spec.finish(None, points).map_err(value_error)?;
        if let Some(check) = &self.dt_check {
            let fine_spec = check.fine_spec(&self.spec);
            let fine: Vec<Point> = py.detach(|| {
                output
                    .dt_sample(check)
                    .into_iter()
                    .map(|i| {
                        sweep::evaluate_point(
                            &fine_spec,
                            &self.base_tree,
                            &self.source,
                            &self.cycle.cycle,
                            i,
                        )
                    })
                    .collect()
            });
            output = output.with_dt_check(check, &fine);
        }
        let json = serde_json::to_string(&output.to_json())
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((json, sweep::to_table(&output)))
    }
}

#[pymethods]
impl SweepJob {
    /// `sets` as `ev_plant sweep --set` takes them, after the parameters' own overrides.
    /// `dt_check`: `"DT_FINE[:N]"` as `--dt-check`; `dt_tolerance` as `--dt-tolerance`.
    #[new]
    #[pyo3(signature = (params, sets, cycle, dt_s = 0.01, until_empty = false, objective = None, dt_check = None, dt_tolerance = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params: &Params,
        sets: Vec<String>,
        cycle: &Cycle,
        dt_s: f64,
        until_empty: bool,
        objective: Option<String>,
        dt_check: Option<String>,
        dt_tolerance: Option<f64>,
    ) -> PyResult<Self> {
        let mut all = params.overrides.clone();
        all.extend(sets.iter().cloned());
        let base = ParamsText {
            label: params.label.clone(),
            text: &params.text,
            source: &params.text_source,
        };
        let (spec, base_tree, source) = SweepSpec::prepare_text(
            &base,
            &all,
            &cycle.spec_name(),
            dt_s,
            until_empty,
            objective.as_deref(),
        )
        .map_err(|e| match e {
            StudyError::Step(e) => step_error("dt", e),
            e => value_error(e),
        })?;
        if dt_tolerance.is_some() && dt_check.is_none() {
            return Err(value_error("dt_tolerance needs dt_check"));
        }
        let check = dt_check
            .as_deref()
            .map(|text| DtCheck::parse(text, dt_s, dt_tolerance))
            .transpose()
            .map_err(value_error)?;
        // The job's own parameters are the file without overrides: they are in `all`.
        let bare = Params {
            overrides: Vec::new(),
            ..params.clone()
        };
        Ok(Self {
            params: bare,
            sets: all,
            cycle: cycle.clone(),
            spec,
            base_tree,
            source,
            dt_check_text: dt_check,
            dt_check: check,
        })
    }

    /// Number of grid points.
    #[getter]
    fn points(&self) -> usize {
        self.spec.grid_points
    }

    /// The points at `indices`, evaluated in this thread (GIL released), as a JSON list.
    /// Ctrl-C raises KeyboardInterrupt within about [`SIGNAL_CHECK_INTERVAL`].
    fn evaluate_json(&self, py: Python<'_>, indices: Vec<usize>) -> PyResult<String> {
        if let Some(&i) = indices.iter().find(|&&i| i >= self.spec.grid_points) {
            return Err(value_error(format!(
                "index {i} is outside the grid of {} points",
                self.spec.grid_points
            )));
        }
        let mut watch = SignalWatch::new(py);
        let points: Option<Vec<Point>> = py.detach(|| {
            indices
                .iter()
                .map(|&i| self.evaluate_until(i, || watch.interrupted()))
                .collect()
        });
        match points {
            Some(points) => json_text(&points),
            None => Err(watch.error(
                py,
                format!("sweep interrupted in a chunk of {} points", indices.len()),
            )),
        }
    }

    /// Every point on `workers` threads (GIL released); `(sweep JSON, table text)`. The calling
    /// thread waits for the workers' points and, on the main thread, answers Ctrl-C within
    /// about [`SIGNAL_CHECK_INTERVAL`]: it stops every worker (each point looks for the stop
    /// every few hundred steps), joins them, and raises KeyboardInterrupt.
    fn run(&self, py: Python<'_>, workers: usize) -> PyResult<(String, String)> {
        let n = self.spec.grid_points;
        let workers = workers.clamp(1, n.max(1));
        let mut watch = SignalWatch::new(py);
        let (slots, done) = py.detach(|| {
            let next = AtomicUsize::new(0);
            let stop = AtomicBool::new(false);
            let mut slots: Vec<Option<Point>> = vec![None; n];
            let mut done = 0;
            std::thread::scope(|scope| {
                let (sender, points) = mpsc::channel::<(usize, Point)>();
                for _ in 0..workers {
                    let sender = sender.clone();
                    let (next, stop) = (&next, &stop);
                    scope.spawn(move || loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n || stop.load(Ordering::Relaxed) {
                            break;
                        }
                        match self.evaluate_until(i, || stop.load(Ordering::Relaxed)) {
                            // A closed channel: the caller stopped waiting.
                            Some(p) => {
                                if sender.send((i, p)).is_err() {
                                    break;
                                }
                            }
                            None => break,
                        }
                    });
                }
                drop(sender);
                while done < n {
                    match points.recv_timeout(SIGNAL_CHECK_INTERVAL) {
                        Ok((i, p)) => {
                            slots[i] = Some(p);
                            done += 1;
                        }
                        Err(RecvTimeoutError::Timeout) => {}
                        // Every worker ended: a panicking one (the scope re-raises it).
                        Err(RecvTimeoutError::Disconnected) => break,
                    }
                    if watch.interrupted() {
                        stop.store(true, Ordering::Relaxed);
                        break;
                    }
                }
            });
            (slots, done)
        });
        if done < n {
            return Err(watch.error(
                py,
                format!("sweep interrupted after {done} of {n} points; every worker stopped"),
            ));
        }
        let points = slots
            .into_iter()
            .map(|p| p.expect("every point evaluated"))
            .collect();
        self.output(py, points)
    }

    /// The whole result from points evaluated elsewhere: JSON lists in grid order, together
    /// every point once. `(sweep JSON, table text)`.
    fn finish(&self, py: Python<'_>, chunks: Vec<String>) -> PyResult<(String, String)> {
        let mut points: Vec<Point> = Vec::with_capacity(self.spec.grid_points);
        for chunk in &chunks {
            let part: Vec<Point> = serde_json::from_str(chunk).map_err(value_error)?;
            points.extend(part);
        }
        let in_order = points.len() == self.spec.grid_points
            && points
                .iter()
                .enumerate()
                .all(|(i, p)| p.get("index").and_then(serde_json::Value::as_u64) == Some(i as u64));
        if !in_order {
            return Err(value_error(
                "the evaluated points are not the grid's, each once and in order",
            ));
        }
        self.output(py, points)
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let class = py.get_type::<SweepJob>();
        let args = (
            me.params.clone(),
            me.sets.clone(),
            me.cycle.clone(),
            me.spec.dt_s,
            me.spec.until_empty,
            me.spec.objective.clone(),
            me.dt_check_text.clone(),
            me.dt_check.and_then(|c| c.tolerance),
        );
        PyTuple::new(py, [class.into_any(), args.into_pyobject(py)?.into_any()])
    }
}

/// Measured logs as trips: `(source, CSV text)` pairs read with the `--map`s given.
fn calib_trips(
    logs: &[(String, String)],
    mappings: &[Mapping],
    options: &TripOptions,
) -> PyResult<Vec<Trip>> {
    logs.iter()
        .map(|(source, text)| {
            let m = Measured::parse_csv(text, source, mappings).map_err(value_error)?;
            Trip::from_measured(&m, options).map_err(value_error)
        })
        .collect()
}

/// A calibration problem (README "Calibrating to a measured drive"): `run` fits it as
/// `ev_plant calibrate` does; `residuals` evaluates it for another solver (scipy).
#[pyclass(module = "ev_plant._model", frozen)]
pub struct Calibration {
    problem: Problem,
    validate: Vec<Trip>,
}

#[pymethods]
impl Calibration {
    #[new]
    #[pyo3(signature = (params, measured, fit, validate, maps, skip_missing, dt_s))]
    // The Python constructor's keywords, one argument each (ev_plant.calibrate passes them).
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        params: &Params,
        measured: Vec<(String, String)>,
        fit: Vec<(String, f64, f64)>,
        validate: Vec<(String, String)>,
        maps: Vec<String>,
        skip_missing: bool,
        dt_s: f64,
    ) -> PyResult<Self> {
        let mappings = Mapping::parse_all(&maps).map_err(value_error)?;
        let (tree, source) =
            config::load_tree_text(&params.text, &params.text_source, NODE, &params.overrides)
                .map_err(|e| parameter_error(py, &e))?;
        let options = TripOptions {
            skip_missing,
            route: None,
        };
        let trips = calib_trips(&measured, &mappings, &options)?;
        let validate = calib_trips(&validate, &mappings, &options)?;
        let keys = fit
            .into_iter()
            .map(|(key, low, high)| FitKey { key, low, high })
            .collect();
        let problem = Problem::new(tree, source, keys, trips, dt_s).map_err(value_error)?;
        Ok(Self { problem, validate })
    }

    /// The fitted keys, in order.
    #[getter]
    fn keys(&self) -> Vec<String> {
        self.problem.keys.iter().map(|k| k.key.clone()).collect()
    }

    /// Their values in the base parameters.
    #[getter]
    fn initial(&self) -> Vec<f64> {
        self.problem.initial.clone()
    }

    /// `(lows, highs)`, as `scipy.optimize.least_squares` takes bounds.
    #[getter]
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let k = &self.problem.keys;
        (
            k.iter().map(|k| k.low).collect(),
            k.iter().map(|k| k.high).collect(),
        )
    }

    /// The weighted residuals at `x` (trips in parallel, the GIL released).
    fn residuals(&self, py: Python<'_>, x: Vec<f64>) -> PyResult<Vec<f64>> {
        if x.len() != self.problem.keys.len() {
            return Err(value_error(format!(
                "{} values for {} keys",
                x.len(),
                self.problem.keys.len()
            )));
        }
        py.detach(|| self.problem.residuals(&x)).ok_or_else(|| {
            value_error("the model refuses these parameters or computes a non-number")
        })
    }

    /// Residual vectors evaluated so far.
    #[getter]
    fn evaluations(&self) -> usize {
        self.problem.evaluations()
    }

    /// Fit: `(report JSON, fitted parameter file text)`.
    fn run(&self, py: Python<'_>, max_evaluations: usize) -> PyResult<(String, String)> {
        let report = py
            .detach(|| {
                calibrate(
                    &self.problem,
                    &self.validate,
                    &FitOptions {
                        max_evaluations,
                        ..FitOptions::default()
                    },
                )
            })
            .map_err(value_error)?;
        Ok((json_text(&report)?, parameter_file(&self.problem, &report)))
    }
}

#[pymodule]
fn _model(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let main: c_ulong = py
        .import("threading")?
        .call_method0("main_thread")?
        .getattr("ident")?
        .extract()?;
    let _ = MAIN_THREAD_IDENT.set(main);
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("CycleFileError", py.get_type::<CycleFileError>())?;
    m.add("MAX_DT_S", sim::MAX_DT_S)?;
    m.add("EMBEDDED_SAFARI", config::EMBEDDED_SAFARI)?;
    m.add_class::<Params>()?;
    m.add_class::<Cycle>()?;
    m.add_class::<Plant>()?;
    m.add_class::<PlantState>()?;
    m.add_class::<plants::Plants>()?;
    m.add_class::<Step>()?;
    m.add_class::<SweepJob>()?;
    m.add_class::<Calibration>()?;
    m.add_function(wrap_pyfunction!(_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(_perf, m)?)?;
    m.add_function(wrap_pyfunction!(step_columns, m)?)?;
    m.add_function(wrap_pyfunction!(_parameter_catalog, m)?)?;
    m.add_function(wrap_pyfunction!(_restore_params, m)?)?;
    m.add_function(wrap_pyfunction!(_restore_cycle, m)?)?;
    m.add_function(wrap_pyfunction!(_restore_plant_state, m)?)?;
    m.add_function(wrap_pyfunction!(_restore_step, m)?)?;
    Ok(())
}
