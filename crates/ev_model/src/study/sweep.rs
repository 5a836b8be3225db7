//! The sweep engine's pure part: a sweep's description from `--set` assignments, one
//! [`sim::run`] per grid point reported with its swept keys and the `simulate --json` summary
//! keys, the objective's verdict over the points, shards of a grid and their merge, and the
//! table and CSV of a result. No threads and no files here: callers (the CLI's thread pool, the
//! Python package's executors) decide how points are spread.
//!
//! Orchestration only: the physics is the model's, the parameters are `config`'s. Every point
//! is an independent, deterministic run, so parallelism and sharding change nothing.

use std::ops::ControlFlow;
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value as Json;
use serde_yaml::Value as Yaml;

use super::dt_check::{DtCheck, DtReport};
use super::grid::{parse_axis, Grid, Shard};
use super::objective::{evaluate, Best, Objective, Point};
use super::StudyError;
use crate::config;
use crate::cycle::Cycle;
use crate::sim::{self, RunOptions, Summary};

/// What was swept and how: everything that decides a point's result, so shards of the same
/// sweep can be recognized (and others refused) when merging.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSpec {
    /// Parameter file, or the embedded default.
    pub params: String,
    /// Fixed `--set KEY=VALUE` overrides, applied before the swept ones.
    pub fixed: Vec<String>,
    pub grid: Grid,
    pub cycle: String,
    pub dt_s: f64,
    pub until_empty: bool,
    pub objective: Option<String>,
    /// Number of grid points (all shards together).
    pub grid_points: usize,
}

/// A sweep's (or shard's) result.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOutput {
    pub spec: SweepSpec,
    pub shard: Option<Shard>,
    /// In grid order; each has `index`, the swept keys, then the summary keys or `error`.
    pub points: Vec<Point>,
    /// The objective's verdict; only for a whole grid (a shard cannot know the best).
    pub best: Option<Best>,
    /// The step check (`--dt-check`), when asked for: see [`Self::with_dt_check`].
    pub dt_check: Option<DtReport>,
}

/// The limit that kept the vehicle off the cycle longest (`none` if it never was).
fn bound_by(summary: &Summary) -> &'static str {
    let off = &summary.off_cycle;
    if off.time_s <= 0.0 {
        return "none";
    }
    [
        (off.motor_torque_s, "motor_torque"),
        (off.motor_power_s, "motor_power"),
        (off.motor_rpm_s, "motor_rpm"),
        (off.battery_s, "battery"),
        (off.no_limit_s, "driver_lag"),
    ]
    .into_iter()
    .fold(
        (0.0, "none"),
        |best, (t, name)| if t > best.0 { (t, name) } else { best },
    )
    .1
}

/// The YAML value a swept number is set as: an integer for a count axis.
fn yaml_value(value: f64, integer: bool) -> Yaml {
    if integer {
        Yaml::Number((value as i64).into())
    } else {
        Yaml::Number(value.into())
    }
}

/// Run one grid point. A parameter set the model refuses is reported in the point's `error`
/// with the validation reason.
pub fn evaluate_point(
    spec: &SweepSpec,
    base_tree: &Yaml,
    source: &str,
    cycle: &Cycle,
    index: usize,
) -> Point {
    evaluate_point_until(spec, base_tree, source, cycle, index, || false)
        .expect("a point nothing stops runs to its end")
}

/// Steps between two calls of [`evaluate_point_until`]'s `stop`.
pub const STOP_CHECK_STEPS: u64 = 1024;

/// [`evaluate_point`] that gives up (`None`) once `stop` answers true; `stop` is asked every
/// [`STOP_CHECK_STEPS`] steps of the drive (a caller answering Ctrl-C cancels a long point).
pub fn evaluate_point_until(
    spec: &SweepSpec,
    base_tree: &Yaml,
    source: &str,
    cycle: &Cycle,
    index: usize,
    mut stop: impl FnMut() -> bool,
) -> Option<Point> {
    let values = spec.grid.point(index);
    let mut point = Point::new();
    point.insert("index".into(), Json::from(index));
    for (axis, &v) in spec.grid.axes.iter().zip(&values) {
        let json = if axis.integer {
            Json::from(v as i64)
        } else {
            Json::from(v)
        };
        point.insert(axis.key.clone(), json);
    }
    let mut tree = base_tree.clone();
    let applied = spec
        .grid
        .axes
        .iter()
        .zip(&values)
        .try_for_each(|(axis, &v)| {
            config::apply_override(&mut tree, &axis.key, yaml_value(v, axis.integer))
                .map_err(|reason| format!("{}: {reason}", axis.key))
        });
    let result = applied
        .and_then(|()| config::params_from_tree(tree, source).map_err(|e| e.to_string()))
        .and_then(|params| {
            let options = RunOptions {
                dt_s: spec.dt_s,
                until_empty: spec.until_empty,
                ..RunOptions::default()
            };
            let observer = |r: &sim::Record| {
                if r.state.step % STOP_CHECK_STEPS == 0 && stop() {
                    ControlFlow::Break(())
                } else {
                    ControlFlow::Continue(())
                }
            };
            match sim::drive_with(&params, cycle, &options, observer) {
                Ok(drive) => Ok(Some(drive.summary(&params, cycle))),
                Err(sim::RunError::Stopped(_)) => Ok(None),
                Err(e) => Err(e.to_string()),
            }
        });
    match result {
        Ok(None) => return None,
        Ok(Some(summary)) => {
            let bound = bound_by(&summary);
            let Json::Object(fields) = serde_json::to_value(&summary).expect("summary serializes")
            else {
                unreachable!("a summary is an object");
            };
            for (k, v) in fields {
                // Wall time differs run to run; a sweep's points are the deterministic part.
                if k != "wall_time_s" {
                    point.insert(k, v);
                }
            }
            point.insert("bound_by".into(), Json::from(bound));
        }
        Err(reason) => {
            point.insert("error".into(), Json::from(reason));
        }
    }
    Some(point)
}

/// The parameter file a sweep starts from, as text.
pub struct ParamsText<'a> {
    /// What the sweep description names: the path as given, or the embedded default.
    pub label: String,
    pub text: &'a str,
    /// The file's name in error messages.
    pub source: &'a str,
}

impl SweepSpec {
    /// A sweep from `--set` assignments (`KEY=START:STOP:STEP` or `KEY=[V1, V2, …]` sweeps,
    /// `KEY=VALUE` fixes) over
    /// `params_file` (or the embedded default): the spec, the parameter tree with the fixed
    /// assignments applied (what [`evaluate_point`] starts from) and its source. Refuses, before
    /// anything runs, a misspelt key, a bad range, a fractional count, a fixed value of the wrong
    /// type, a bad `dt` or objective.
    pub fn prepare(
        params_file: Option<&Path>,
        sets: &[String],
        cycle: &str,
        dt_s: f64,
        until_empty: bool,
        objective: Option<&str>,
    ) -> Result<(Self, Yaml, String), StudyError> {
        let (text, source) = match params_file {
            Some(path) => config::read(path)?,
            None => (
                crate::model::Params::SAFARI_YAML.to_string(),
                config::EMBEDDED_SAFARI.to_string(),
            ),
        };
        let label = params_file.map_or(config::EMBEDDED_SAFARI.to_string(), |p| {
            p.display().to_string()
        });
        let base = ParamsText {
            label,
            text: &text,
            source: &source,
        };
        Self::prepare_text(&base, sets, cycle, dt_s, until_empty, objective)
    }

    /// [`Self::prepare`] over a parameter file's text.
    pub fn prepare_text(
        base: &ParamsText,
        sets: &[String],
        cycle: &str,
        dt_s: f64,
        until_empty: bool,
        objective: Option<&str>,
    ) -> Result<(Self, Yaml, String), StudyError> {
        let (plain_tree, _) = config::load_tree_text(base.text, base.source, "vehicle_plant", &[])?;
        let mut fixed = Vec::new();
        let mut axes = Vec::new();
        for assignment in sets {
            // A list for a table parameter (motor.torque_curve_nm) is its value.
            let table_list = assignment.split_once('=').is_some_and(|(key, value)| {
                value.trim_start().starts_with('[') && config::is_list_key(&plain_tree, key.trim())
            });
            match if table_list {
                None
            } else {
                parse_axis(assignment)?
            } {
                Some(axis) => axes.push(axis),
                None => fixed.push(assignment.clone()),
            }
        }
        let (base_tree, source) =
            config::load_tree_text(base.text, base.source, "vehicle_plant", &fixed)?;
        // A fixed value of the wrong type (`vehicle.gear_ratio=abc`) would fail every point:
        // refuse it once, up front (README "Sweeps").
        config::check_types(&base_tree, &source)?;
        // A misspelt key would make every point fail the same way: refuse it once, up front.
        let keys = fixed
            .iter()
            .filter_map(|a| a.split_once('=').map(|(k, _)| k.trim()))
            .chain(axes.iter().map(|a| a.key.as_str()));
        for key in keys {
            config::check_key(&base_tree, key).map_err(StudyError::SetKey)?;
        }
        let axes = axes
            .into_iter()
            .map(|a| {
                if config::is_integer_key(&base_tree, &a.key) {
                    a.as_integer()
                } else {
                    Ok(a)
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        crate::stepper::check_dt(dt_s)?;
        if let Some(text) = objective {
            Objective::parse(text)?;
        }
        let grid = Grid::new(axes)?;
        let spec = Self {
            params: base.label.clone(),
            fixed,
            grid_points: grid.len(),
            grid,
            cycle: cycle.to_string(),
            dt_s,
            until_empty,
            objective: objective.map(str::to_string),
        };
        Ok((spec, base_tree, source))
    }

    /// The grid indices a run (or one shard of it) evaluates, in order.
    pub fn indices(&self, shard: Option<Shard>) -> Vec<usize> {
        match shard {
            Some(s) => s.indices(self.grid_points).collect(),
            None => (0..self.grid_points).collect(),
        }
    }

    /// The result of a run from its evaluated `points` (in the order of [`Self::indices`]):
    /// the objective's verdict for a whole grid (a shard cannot know the best).
    pub fn finish(
        &self,
        shard: Option<Shard>,
        points: Vec<Point>,
    ) -> Result<SweepOutput, StudyError> {
        let objective = self
            .objective
            .as_deref()
            .map(Objective::parse)
            .transpose()?;
        let best = match (&objective, shard) {
            (Some(o), None) => Some(evaluate(o, &points, &swept_keys(self))?),
            _ => None,
        };
        Ok(SweepOutput {
            spec: self.clone(),
            shard,
            points,
            best,
            dt_check: None,
        })
    }
}

fn swept_keys(spec: &SweepSpec) -> Vec<String> {
    spec.grid.axes.iter().map(|a| a.key.clone()).collect()
}

impl SweepOutput {
    /// `{"sweep": spec, "shard": "K/N" | null, "points": [...], "best": ... | null}`, and
    /// `"dt_check": {...}` when the sweep was checked.
    pub fn to_json(&self) -> Json {
        let mut json = serde_json::json!({
            "sweep": self.spec,
            "shard": self.shard.map(|s| s.to_string()),
            "points": self.points,
            "best": self.best,
        });
        if let Some(check) = &self.dt_check {
            json["dt_check"] = serde_json::to_value(check).expect("a step check serializes");
        }
        json
    }

    /// The grid indices `check` re-runs: spread over this run's points, with the best one.
    pub fn dt_sample(&self, check: &DtCheck) -> Vec<usize> {
        let indices: Vec<usize> = self
            .points
            .iter()
            .filter_map(|p| p.get("index").and_then(Json::as_u64).map(|i| i as usize))
            .collect();
        let best = self.best.as_ref().and_then(|b| b.index).map(|i| i as usize);
        check.sample(&indices, best)
    }

    /// This output with the step check's report, from the sampled points re-run at the fine
    /// step (by the caller's threads: [`DtCheck::fine_spec`] and [`evaluate_point`]).
    pub fn with_dt_check(mut self, check: &DtCheck, fine_points: &[Point]) -> Self {
        self.dt_check = Some(DtReport::new(check, &self, fine_points));
        self
    }

    pub fn swept_keys(&self) -> Vec<String> {
        swept_keys(&self.spec)
    }
}

/// Join shard outputs (`(file name, JSON)`) into the result one run over the whole grid gives.
/// Refuses shards of different sweeps, a point given twice, and a grid left incomplete.
pub fn merge(files: &[(String, Json)]) -> Result<SweepOutput, StudyError> {
    let Some((first_name, first)) = files.first() else {
        return Err(StudyError::NoFiles);
    };
    let spec_of = |name: &str, json: &Json| -> Result<SweepSpec, StudyError> {
        let sweep = json
            .get("sweep")
            .ok_or_else(|| StudyError::NotSweepOutput {
                file: name.to_string(),
            })?;
        serde_json::from_value(sweep.clone()).map_err(|error| StudyError::NotSweepDescription {
            file: name.to_string(),
            error,
        })
    };
    let spec = spec_of(first_name, first)?;
    let mut slots: Vec<Option<(Point, &str)>> = vec![None; spec.grid_points];
    for (name, json) in files {
        if spec_of(name, json)? != spec {
            return Err(StudyError::DifferentSweep {
                file: name.clone(),
                first: first_name.clone(),
            });
        }
        let points = json
            .get("points")
            .and_then(Json::as_array)
            .ok_or_else(|| StudyError::NoPoints { file: name.clone() })?;
        for p in points {
            let Some(point) = p.as_object() else {
                return Err(StudyError::PointNotObject { file: name.clone() });
            };
            let index = point
                .get("index")
                .and_then(Json::as_u64)
                .map(|i| i as usize)
                .filter(|&i| i < spec.grid_points)
                .ok_or_else(|| StudyError::NoValidIndex { file: name.clone() })?;
            if let Some((_, other)) = &slots[index] {
                return Err(StudyError::PointTwice {
                    index,
                    first: other.to_string(),
                    second: name.clone(),
                });
            }
            slots[index] = Some((point.clone(), name));
        }
    }
    let missing: Vec<usize> = (0..spec.grid_points)
        .filter(|&i| slots[i].is_none())
        .collect();
    if !missing.is_empty() {
        return Err(StudyError::MissingPoints {
            missing,
            total: spec.grid_points,
        });
    }
    let points: Vec<Point> = slots.into_iter().flatten().map(|(p, _)| p).collect();
    let best = match &spec.objective {
        Some(text) => Some(evaluate(
            &Objective::parse(text)?,
            &points,
            &swept_keys(&spec),
        )?),
        None => None,
    };
    let mut output = SweepOutput {
        spec,
        shard: None,
        points,
        best,
        dt_check: None,
    };
    output.dt_check = merged_dt_check(files)?.map(|c| c.warned(&output));
    Ok(output)
}

/// The shards' step checks pooled: one report over every shard's samples (each shard checks
/// its own points: README "Sweeps on many machines: shards"). Refuses checks that disagree.
fn merged_dt_check(files: &[(String, Json)]) -> Result<Option<DtReport>, StudyError> {
    let mut first: Option<(&str, DtReport)> = None;
    let mut samples = Vec::new();
    for (name, json) in files {
        let Some(value) = json.get("dt_check") else {
            continue;
        };
        let report: DtReport =
            serde_json::from_value(value.clone()).map_err(|error| StudyError::NotDtCheck {
                file: name.clone(),
                error,
            })?;
        if let Some((first_name, f)) = &first {
            let same = f.fine_dt_s == report.fine_dt_s && f.tolerance == report.tolerance;
            if !same {
                return Err(StudyError::DifferentDtCheck {
                    file: name.clone(),
                    first: first_name.to_string(),
                });
            }
        }
        samples.extend(report.samples.iter().cloned());
        first.get_or_insert((name, report));
    }
    Ok(first.map(|(_, f)| DtReport::from_samples(f.dt_s, &f.check(), samples)))
}

/// Scalar cells of a point, nested groups flattened to dotted keys, in point order.
fn flat_cells(point: &Point) -> Vec<(String, String)> {
    fn walk(prefix: &str, value: &Json, out: &mut Vec<(String, String)>) {
        match value {
            Json::Object(map) => {
                for (k, v) in map {
                    walk(&format!("{prefix}.{k}"), v, out);
                }
            }
            Json::Null => out.push((prefix.to_string(), String::new())),
            Json::String(s) => out.push((prefix.to_string(), s.clone())),
            other => out.push((prefix.to_string(), other.to_string())),
        }
    }
    let mut out = Vec::new();
    for (k, v) in point {
        walk(k, v, &mut out);
    }
    out
}

/// One CSV row per point, every scalar key a column (nested ones dotted); errors in `error`.
pub fn to_csv(output: &SweepOutput) -> String {
    let rows: Vec<Vec<(String, String)>> = output.points.iter().map(flat_cells).collect();
    let mut columns: Vec<String> = Vec::new();
    for row in &rows {
        for (k, _) in row {
            if !columns.contains(k) {
                columns.push(k.clone());
            }
        }
    }
    let quote = |s: &str| {
        if s.contains([',', '"', '\n']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    let mut text = columns
        .iter()
        .map(|c| quote(c))
        .collect::<Vec<_>>()
        .join(",");
    text.push('\n');
    for row in &rows {
        let cells: Vec<String> = columns
            .iter()
            .map(|c| {
                row.iter()
                    .find(|(k, _)| k == c)
                    .map_or(String::new(), |(_, v)| quote(v))
            })
            .collect();
        text.push_str(&cells.join(","));
        text.push('\n');
    }
    text
}

/// The per-point figures a table shows, beside the swept keys.
pub const TABLE_METRICS: &[(&str, &str)] = &[
    ("wh_per_km", "Wh/km"),
    ("range_km", "range km"),
    ("accel_0_50_s", "0-50 s"),
    ("top_speed_kmh", "vmax km/h"),
    ("gradeability_0_pct", "grade %"),
    ("max_abs_speed_error_kmh", "max err km/h"),
];

/// A text table: one row per point, refused points with their reason.
pub fn to_table(output: &SweepOutput) -> String {
    let swept = output.swept_keys();
    let mut header: Vec<String> = swept.clone();
    header.extend(TABLE_METRICS.iter().map(|(_, h)| h.to_string()));
    header.push("vmax limit".into());
    header.push("bound by".into());
    let mut rows = vec![header];
    for p in &output.points {
        let mut row: Vec<String> = swept
            .iter()
            .map(|k| p.get(k).map_or(String::new(), Json::to_string))
            .collect();
        if let Some(error) = p.get("error").and_then(Json::as_str) {
            row.push(format!("refused: {error}"));
        } else {
            for (key, _) in TABLE_METRICS {
                row.push(
                    super::objective::lookup(p, key).map_or("-".into(), |v| format!("{v:.2}")),
                );
            }
            for key in ["top_speed_limit", "bound_by"] {
                row.push(p.get(key).and_then(Json::as_str).unwrap_or("").to_string());
            }
        }
        rows.push(row);
    }
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..columns)
        .map(|c| {
            rows.iter()
                .filter(|r| r.len() == columns || c < swept.len())
                .filter_map(|r| r.get(c).map(|s| s.chars().count()))
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut text = String::new();
    for row in rows {
        let cells: Vec<String> = row
            .iter()
            .enumerate()
            .map(|(c, s)| format!("{s:>w$}", w = widths[c]))
            .collect();
        text.push_str(cells.join("  ").trim_end());
        text.push('\n');
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_stopped_mid_drive_is_none_and_one_never_stopped_is_evaluate_point() {
        let sets = ["vehicle.gear_ratio=6:8:2".to_string()];
        let (spec, tree, source) =
            SweepSpec::prepare(None, &sets, "wltc_class1", 0.01, false, None).unwrap();
        let cycle = Cycle::load("wltc_class1").unwrap();
        let mut asked = 0u32;
        let stopped = evaluate_point_until(&spec, &tree, &source, &cycle, 1, || {
            asked += 1;
            asked == 3
        });
        // Asked every 1024 steps: stopped at the third ask, long before the 1611 s cycle ends.
        assert!(stopped.is_none());
        assert_eq!(asked, 3);
        let whole = evaluate_point_until(&spec, &tree, &source, &cycle, 1, || false).unwrap();
        assert_eq!(whole, evaluate_point(&spec, &tree, &source, &cycle, 1));
        assert_eq!(whole["vehicle.gear_ratio"], Json::from(8.0));
        assert_eq!(whole["steps"], Json::from(161_100));
    }
}
