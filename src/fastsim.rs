//! FASTSim's vehicles as ev_plant parameter files (`ev_plant import fastsim`): a FASTSim 3
//! vehicle file (YAML or JSON, the shape of its bundled BEVs) or one row of FASTSim 2's
//! `FASTSim_py_veh_db.csv`. Every value written names where it came from (a FASTSim field, a
//! formula over fields, or a default a flag can change); every FASTSim field ev_plant does not
//! represent is listed in the output's comments; a vehicle that is not battery-electric, a
//! missing field, a map that is not monotone in power and a negative mass are refused naming
//! the field. The conversions are in docs/model.md, "Imported vehicles".

use std::collections::BTreeSet;
use std::fmt::Write as _;

use serde_yaml::{Mapping, Value};

use crate::config::{self, ConfigError};
use crate::model::{motor, MapInterpolation, MapKind, MotorParams, Params};

/// What the importer refuses: the file, the FASTSim field at fault and why.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: not YAML or JSON: {source}")]
    NotYaml {
        file: String,
        source: serde_yaml::Error,
    },
    #[error("{file}: `{field}` is missing (ev_plant needs it)")]
    Missing { file: String, field: String },
    #[error("{file}: `{field}` must be a number, got {got}")]
    NotNumber {
        file: String,
        field: String,
        got: String,
    },
    #[error("{file}: `{field}` must be > 0, got {got}")]
    NotPositive {
        file: String,
        field: String,
        got: f64,
    },
    #[error("{file}: `{field}` must be >= 0, got {got}")]
    Negative {
        file: String,
        field: String,
        got: f64,
    },
    #[error(
        "{file}: `{field}` is {powertrain}: not a battery-electric vehicle (ev_plant models a \
         battery and one motor: no engine, no fuel)"
    )]
    NotBev {
        file: String,
        field: String,
        powertrain: String,
    },
    #[error(
        "{file}: `{field}`: the efficiency map's power axis is not monotone: \
         entry {at} ({got}) after {previous}"
    )]
    MapNotMonotone {
        file: String,
        field: String,
        at: usize,
        got: f64,
        previous: f64,
    },
    #[error("{file}: `{field}`: {got} efficiencies for {expected} power fractions")]
    MapLength {
        file: String,
        field: String,
        got: usize,
        expected: usize,
    },
    #[error("{file}: `{field}`: entry {at} is {got}, an efficiency must be in (0, 1]")]
    MapEfficiency {
        file: String,
        field: String,
        at: usize,
        got: f64,
    },
    #[error(
        "{file}: `{field}`: interpolation `{strategy}` is not one the importer converts \
         (Linear, LeftNearest, RightNearest, Nearest)"
    )]
    Strategy {
        file: String,
        field: String,
        strategy: String,
    },
    #[error("{file}: `{field}`: not a constant and not a 1-D map over power fraction")]
    NotInterp { file: String, field: String },
    #[error(
        "{file}: a FASTSim 2 database needs --row (its `selection` number or `Scenario name`)"
    )]
    NeedsRow { file: String },
    #[error("{file}: no row `{row}` in the `selection` or `Scenario name` column")]
    NoRow { file: String, row: String },
    #[error("{file} line {line}: {got} fields, the header has {expected}")]
    CsvFields {
        file: String,
        line: usize,
        got: usize,
        expected: usize,
    },
    #[error("--{flag} must be a finite number > 0, got {got}")]
    Flag { flag: &'static str, got: f64 },
    #[error("the imported parameters are refused")]
    Refused(#[from] ConfigError),
}

/// The licence of FASTSim's vehicle data, as the library's files state it.
pub const FASTSIM_LICENCE: &str = "Apache License 2.0, Copyright 2020 Alliance for Energy \
    Innovation, LLC (NREL FASTSim); text in params/vehicles/LICENSE-FASTSim and NOTICE-FASTSim";

/// What FASTSim has no value for, and the defaults the output file states.
#[derive(Debug, Clone)]
pub struct Options {
    /// `motor.max_torque_nm`; default: peak power at [`Options::base_speed_fraction`] of the
    /// top motor speed.
    pub peak_torque_nm: Option<f64>,
    pub max_motor_speed_rpm: f64,
    /// The vehicle's top speed, reached at the top motor speed: it sets the gear ratio.
    pub top_speed_kmh: f64,
    /// The pack's nominal voltage: with the cell it sets the cells in series.
    pub pack_voltage_v: f64,
    /// FASTSim's standard air (`f2_const_air_density`, 1.2 kg/m³).
    pub air_density_kg_m3: f64,
    /// A FASTSim 2 database row: its `selection` number or `Scenario name`.
    pub row: Option<String>,
    /// Where the file came from and under which licence, written into the output's header.
    pub source: Option<String>,
    pub licence: Option<String>,
}

/// Base speed of the default torque: a third of the top motor speed (a permanent-magnet
/// traction motor's typical 3:1 constant-power range).
pub const BASE_SPEED_FRACTION: f64 = 1.0 / 3.0;
/// Cell of the imported packs: the paper's Table 2 cell, its nominal voltage that of the
/// safari pack (108 V / 30 in series).
const CELL_NOMINAL_V: f64 = 3.6;
/// rpm step of the constant-power torque table.
const TABLE_STEP_RPM: f64 = 250.0;

impl Default for Options {
    fn default() -> Self {
        Self {
            peak_torque_nm: None,
            max_motor_speed_rpm: 12000.0,
            top_speed_kmh: 150.0,
            pack_voltage_v: 360.0,
            air_density_kg_m3: 1.2,
            row: None,
            source: None,
            licence: None,
        }
    }
}

/// An imported vehicle: the validated parameters and the parameter file that states them.
pub struct Imported {
    pub name: String,
    pub model_year: Option<u32>,
    pub params: Params,
    pub text: String,
}

/// How a 1-D FASTSim map is read between its points.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Strategy {
    Linear,
    LeftNearest,
    RightNearest,
    Nearest,
}

/// How a FASTSim version reads its motor map for a generating (negative) power.
#[derive(Debug, Clone, Copy, PartialEq)]
enum RegenLookup {
    /// At the power's magnitude (FASTSim 2: `mc_full_eff_array` at |P|).
    Magnitude,
    /// At the signed power fraction, a negative one raised to 0 when the map starts at 0 or
    /// above (FASTSim 3.1's `ElectricMachine::solve`): η(0) for every regenerated power.
    Signed,
}

/// A motor efficiency over output power fraction, FASTSim's form.
#[derive(Debug, Clone)]
struct PowerMap {
    fraction: Vec<f64>,
    eta: Vec<f64>,
    strategy: Strategy,
}

impl PowerMap {
    fn constant(eta: f64) -> Self {
        Self {
            fraction: vec![0.0, 1.0],
            eta: vec![eta, eta],
            strategy: Strategy::Linear,
        }
    }

    /// η at a power fraction; outside the axis the end value holds.
    fn at(&self, x: f64) -> f64 {
        let (f, e) = (&self.fraction, &self.eta);
        if x <= f[0] {
            return e[0];
        }
        if x >= f[f.len() - 1] {
            return e[e.len() - 1];
        }
        let i = f.partition_point(|&a| a <= x) - 1;
        let w = (x - f[i]) / (f[i + 1] - f[i]);
        match self.strategy {
            Strategy::Linear => e[i] + w * (e[i + 1] - e[i]),
            Strategy::LeftNearest => e[i],
            Strategy::RightNearest if w == 0.0 => e[i],
            Strategy::RightNearest => e[i + 1],
            Strategy::Nearest if w < 0.5 => e[i],
            Strategy::Nearest => e[i + 1],
        }
    }
}

/// The FASTSim values the conversion needs, whichever format they came from, each with the
/// field (or formula) it came from.
struct Source {
    file: String,
    format: &'static str,
    name: String,
    model_year: Option<u32>,
    mass_kg: (f64, String),
    drag_coefficient: (f64, String),
    frontal_area_m2: (f64, String),
    wheel_radius_m: (f64, String),
    /// `num_wheels · J`, the wheels' inertia [kg·m²].
    wheels_inertia: (f64, String),
    rolling_coefficient: (f64, String),
    adhesion: (f64, String),
    transmission_eta: (f64, String),
    motor_power_w: (f64, String),
    motor_map: (PowerMap, String),
    /// How the source's tool reads the map for a generating power.
    regen: RegenLookup,
    energy_j: (f64, String),
    soc_min: (f64, String),
    soc_max: (f64, String),
    soc_initial: Option<(f64, String)>,
    aux_w: (f64, String),
    /// `field = value` of every field not represented, for the output's comments.
    unrepresented: Vec<String>,
    /// Extra header lines (a database row's label values).
    notes: Vec<String>,
}

/// Import a FASTSim vehicle file: a `.csv` is FASTSim 2's database, anything else a FASTSim 3
/// vehicle file (YAML, or JSON, which YAML reads).
pub fn import(path: &std::path::Path, options: &Options) -> Result<Imported, ImportError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ImportError::Read {
        file: file.clone(),
        source,
    })?;
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    if is_csv {
        import_fastsim2_text(&text, &file, options)
    } else {
        import_fastsim3_text(&text, &file, options)
    }
}

/// [`import`] of a FASTSim 3 vehicle file's text.
pub fn import_fastsim3_text(
    text: &str,
    file: &str,
    options: &Options,
) -> Result<Imported, ImportError> {
    let root: Value = serde_yaml::from_str(text).map_err(|source| ImportError::NotYaml {
        file: file.to_string(),
        source,
    })?;
    let source = fastsim3_source(&root, file)?;
    convert(&source, options)
}

/// [`import`] of FASTSim 2 database text, the row `options.row`.
pub fn import_fastsim2_text(
    text: &str,
    file: &str,
    options: &Options,
) -> Result<Imported, ImportError> {
    let row = options
        .row
        .as_deref()
        .ok_or_else(|| ImportError::NeedsRow {
            file: file.to_string(),
        })?;
    let source = fastsim2_source(text, file, row)?;
    convert(&source, options)
}

// ---------------------------------------------------------------------------------------------
// FASTSim 3

/// A FASTSim 3 document and the fields read from it.
struct Doc<'a> {
    root: &'a Value,
    file: &'a str,
    used: BTreeSet<String>,
}

impl<'a> Doc<'a> {
    fn get(&self, field: &str) -> Option<&'a Value> {
        field
            .split('.')
            .try_fold(self.root, |node, part| node.get(part))
            .filter(|v| !v.is_null())
    }

    fn value(&mut self, field: &str) -> Result<&'a Value, ImportError> {
        self.used.insert(field.to_string());
        self.get(field).ok_or_else(|| ImportError::Missing {
            file: self.file.to_string(),
            field: field.to_string(),
        })
    }

    fn number(&mut self, field: &str) -> Result<(f64, String), ImportError> {
        let v = self.value(field)?;
        let x = as_number(v).ok_or_else(|| ImportError::NotNumber {
            file: self.file.to_string(),
            field: field.to_string(),
            got: value_text(v),
        })?;
        Ok((x, format!("FASTSim `{field}`")))
    }

    fn positive(&mut self, field: &str) -> Result<(f64, String), ImportError> {
        let (x, from) = self.number(field)?;
        positive(self.file, field, x)?;
        Ok((x, from))
    }

    /// A constant or a 1-D map over power fraction (`{Constant: x}`, a number, or
    /// `{data: {grid: [axis], values}, strategy}` with plain or `{v, dim, data}` arrays).
    fn interp(&mut self, field: &str) -> Result<PowerMap, ImportError> {
        let v = self.value(field)?;
        let v = v.get("Interp1D").unwrap_or(v);
        if let Some(x) = as_number(v).or_else(|| v.get("Constant").and_then(as_number)) {
            return Ok(PowerMap::constant(x));
        }
        let not_interp = || ImportError::NotInterp {
            file: self.file.to_string(),
            field: field.to_string(),
        };
        let data = v.get("data").ok_or_else(not_interp)?;
        let grid = data
            .get("grid")
            .and_then(Value::as_sequence)
            .filter(|g| g.len() == 1)
            .ok_or_else(not_interp)?;
        let fraction = array(&grid[0]).ok_or_else(not_interp)?;
        let eta = data.get("values").and_then(array).ok_or_else(not_interp)?;
        let strategy = match v
            .get("strategy")
            .and_then(Value::as_str)
            .unwrap_or("Linear")
        {
            "Linear" => Strategy::Linear,
            "LeftNearest" => Strategy::LeftNearest,
            "RightNearest" => Strategy::RightNearest,
            "Nearest" => Strategy::Nearest,
            other => {
                return Err(ImportError::Strategy {
                    file: self.file.to_string(),
                    field: format!("{field}.strategy"),
                    strategy: other.to_string(),
                })
            }
        };
        let map = PowerMap {
            fraction,
            eta,
            strategy,
        };
        check_map(&map, self.file, &format!("{field}.data"))?;
        Ok(map)
    }
}

/// A FASTSim array: a sequence of numbers or ndarray's `{v, dim, data}`.
fn array(v: &Value) -> Option<Vec<f64>> {
    let seq = v.as_sequence().or_else(|| v.get("data")?.as_sequence())?;
    seq.iter().map(as_number).collect()
}

fn as_number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        // FASTSim writes `year: "2022"` and the like; numbers in strings are numbers.
        Value::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

fn value_text(v: &Value) -> String {
    serde_yaml::to_string(v).map_or_else(|_| "?".into(), |t| t.trim_end().to_string())
}

fn positive(file: &str, field: &str, x: f64) -> Result<(), ImportError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(ImportError::NotPositive {
            file: file.to_string(),
            field: field.to_string(),
            got: x,
        })
    }
}

fn non_negative(file: &str, field: &str, x: f64) -> Result<(), ImportError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(ImportError::Negative {
            file: file.to_string(),
            field: field.to_string(),
            got: x,
        })
    }
}

/// Refuse a map whose power axis does not rise strictly, or whose efficiencies are not ones.
fn check_map(map: &PowerMap, file: &str, field: &str) -> Result<(), ImportError> {
    for (at, pair) in map.fraction.windows(2).enumerate() {
        if pair[1] <= pair[0] || pair[1].is_nan() {
            return Err(ImportError::MapNotMonotone {
                file: file.to_string(),
                field: format!("{field}.grid"),
                at: at + 1,
                got: pair[1],
                previous: pair[0],
            });
        }
    }
    if map.eta.len() != map.fraction.len() || map.fraction.len() < 2 {
        return Err(ImportError::MapLength {
            file: file.to_string(),
            field: format!("{field}.values"),
            got: map.eta.len(),
            expected: map.fraction.len(),
        });
    }
    if let Some((at, &got)) = map
        .eta
        .iter()
        .enumerate()
        .find(|(_, &e)| !(e > 0.0 && e <= 1.0))
    {
        return Err(ImportError::MapEfficiency {
            file: file.to_string(),
            field: format!("{field}.values"),
            at,
            got,
        });
    }
    Ok(())
}

/// FASTSim 3's names of the battery-electric powertrain.
const BEV_KEYS: [&str; 2] = ["BatteryElectricVehicle", "BEV"];

/// Fields that are run-time state or bookkeeping, not the vehicle.
fn is_bookkeeping(path: &str) -> bool {
    path.split('.').any(|p| {
        matches!(
            p,
            "state" | "history" | "save_interval" | "doc" | "min_fastsim_version"
        )
    })
}

/// Subtrees ev_plant does not represent at all, listed as one entry each.
const THERMAL_GROUPS: [&str; 2] = ["cabin", "hvac"];

fn fastsim3_source(root: &Value, file: &str) -> Result<Source, ImportError> {
    let mut doc = Doc {
        root,
        file,
        used: BTreeSet::new(),
    };
    // Not marked as read: the powertrain's fields are marked one by one.
    let pt = doc.get("pt_type").ok_or_else(|| ImportError::Missing {
        file: file.to_string(),
        field: "pt_type".into(),
    })?;
    let kind = match pt {
        Value::Mapping(m) if m.len() == 1 => m.keys().next().and_then(Value::as_str),
        Value::String(s) => Some(s.as_str()),
        _ => None,
    }
    .unwrap_or("an unknown powertrain");
    let Some(bev) = BEV_KEYS.iter().find(|k| **k == kind) else {
        return Err(ImportError::NotBev {
            file: file.to_string(),
            field: "pt_type".into(),
            powertrain: kind.to_string(),
        });
    };
    let p = format!("pt_type.{bev}");
    let name = doc
        .get("name")
        .and_then(Value::as_str)
        .unwrap_or("unnamed FASTSim vehicle")
        .to_string();
    doc.used.insert("name".into());
    let model_year = doc.get("year").and_then(as_number).map(|y| y as u32);
    doc.used.insert("year".into());

    let mass_kg = doc.positive("mass_kilograms")?;
    let radius = doc.positive("chassis.wheel_radius_meters")?;
    let (num_wheels, _) = doc.positive("chassis.num_wheels")?;
    let (j, _) = doc.number("chassis.wheel_inertia_kilogram_square_meters")?;
    non_negative(file, "chassis.wheel_inertia_kilogram_square_meters", j)?;
    let wheels_inertia = (
        num_wheels * j,
        "FASTSim `chassis.num_wheels` × `chassis.wheel_inertia_kilogram_square_meters`".into(),
    );
    let motor_field = format!("{p}.em.eff_interp_achieved");
    let motor_map = (
        doc.interp(&motor_field)?,
        format!("FASTSim `{motor_field}`"),
    );
    let transmission_field = format!("{p}.transmission.eff_interp");
    let transmission = doc.interp(&transmission_field)?;
    if transmission.eta.iter().any(|&e| e != transmission.eta[0]) {
        return Err(ImportError::NotInterp {
            file: file.to_string(),
            field: format!("{transmission_field} (ev_plant's drivetrain has one efficiency)"),
        });
    }
    let transmission_eta = (
        transmission.eta[0],
        format!("FASTSim `{transmission_field}`"),
    );
    let soc_field = format!("{p}.res.state.soc");
    let soc_initial = doc
        .get(&soc_field)
        .and_then(as_number)
        .map(|x| (x, format!("FASTSim `{soc_field}`")));
    let source = Source {
        file: file.to_string(),
        format: "FASTSim 3 vehicle file",
        regen: RegenLookup::Signed,
        name,
        model_year,
        mass_kg,
        drag_coefficient: doc.positive("chassis.drag_coef")?,
        frontal_area_m2: doc.positive("chassis.frontal_area_square_meters")?,
        wheel_radius_m: radius,
        wheels_inertia,
        rolling_coefficient: doc.positive("chassis.wheel_rr_coef")?,
        adhesion: doc.positive("chassis.wheel_fric_coef")?,
        transmission_eta,
        motor_power_w: doc.positive(&format!("{p}.em.pwr_out_max_watts"))?,
        motor_map,
        energy_j: doc.positive(&format!("{p}.res.energy_capacity_joules"))?,
        soc_min: doc.number(&format!("{p}.res.min_soc"))?,
        soc_max: doc.number(&format!("{p}.res.max_soc"))?,
        soc_initial,
        aux_w: doc.number("pwr_aux_base_watts")?,
        unrepresented: Vec::new(),
        notes: Vec::new(),
    };
    let mut unrepresented = Vec::new();
    collect_unused(root, "", &doc.used, &mut unrepresented);
    Ok(Source {
        unrepresented,
        ..source
    })
}

/// Every leaf (or thermal subtree) of `node` that was not read, as `path = value`.
fn collect_unused(node: &Value, path: &str, used: &BTreeSet<String>, out: &mut Vec<String>) {
    if used.contains(path) || is_bookkeeping(path) || node.is_null() {
        return;
    }
    let leaf_name = path.rsplit('.').next().unwrap_or(path);
    if THERMAL_GROUPS.contains(&leaf_name) || leaf_name == "thrml" {
        if node.as_str() != Some("None") {
            out.push(format!(
                "{path}: a thermal model (not imported; ev_plant has only a battery's, battery.thermal.*)"
            ));
        }
        return;
    }
    match node {
        Value::Mapping(map) => {
            for (k, v) in map {
                let k = k.as_str().unwrap_or("?");
                let child = if path.is_empty() {
                    k.to_string()
                } else {
                    format!("{path}.{k}")
                };
                collect_unused(v, &child, used, out);
            }
        }
        Value::Sequence(_) => out.push(format!("{path}: a table")),
        other => out.push(format!("{path} = {}", value_text(other))),
    }
}

// ---------------------------------------------------------------------------------------------
// FASTSim 2 database

/// FASTSim 2's default motor efficiencies over `mc_pwr_out_perc` when a row has no
/// `mc_eff_map` (FASTSim 2.1.5 `fastsim/parameters.py`: `large_baseline_eff`,
/// `small_baseline_eff`, `modern_max`; blended by motor power between 7.5 and 75 kW as its
/// `vehicle.py` does).
const F2_LARGE_BASELINE_EFF: [f64; 11] = [
    0.83, 0.85, 0.87, 0.89, 0.90, 0.91, 0.93, 0.94, 0.94, 0.93, 0.92,
];
const F2_SMALL_BASELINE_EFF: [f64; 11] = [
    0.12, 0.16, 0.21, 0.29, 0.35, 0.42, 0.75, 0.92, 0.93, 0.93, 0.92,
];
const F2_MODERN_MAX_EFF: f64 = 0.95;
const F2_SMALL_MOTOR_KW: f64 = 7.5;
const F2_LARGE_MOTOR_KW: f64 = 75.0;

/// One CSV line's fields (quoted fields may hold commas, as `"[0.0, 0.02]"`).
fn csv_fields(line: &str) -> Vec<String> {
    let mut fields = vec![String::new()];
    let mut quoted = false;
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(String::new()),
            c => fields.last_mut().expect("one field").push(c),
        }
    }
    fields
}

/// A database row by column name.
struct Row<'a> {
    file: &'a str,
    header: Vec<String>,
    values: Vec<String>,
    used: BTreeSet<&'static str>,
}

impl Row<'_> {
    fn text(&mut self, column: &'static str) -> Option<&str> {
        self.used.insert(column);
        let i = self.header.iter().position(|h| h == column)?;
        Some(self.values[i].trim()).filter(|v| !v.is_empty())
    }

    fn number_opt(&mut self, column: &'static str) -> Result<Option<f64>, ImportError> {
        let file = self.file.to_string();
        self.text(column)
            .map(|t| {
                t.parse().map_err(|_| ImportError::NotNumber {
                    file,
                    field: column.to_string(),
                    got: t.to_string(),
                })
            })
            .transpose()
    }

    fn number(&mut self, column: &'static str) -> Result<(f64, String), ImportError> {
        let x = self
            .number_opt(column)?
            .ok_or_else(|| ImportError::Missing {
                file: self.file.to_string(),
                field: column.to_string(),
            })?;
        Ok((x, format!("FASTSim 2 `{column}`")))
    }

    fn positive(&mut self, column: &'static str) -> Result<(f64, String), ImportError> {
        let (x, from) = self.number(column)?;
        positive(self.file, column, x)?;
        Ok((x, from))
    }

    fn non_negative(&mut self, column: &'static str) -> Result<f64, ImportError> {
        let (x, _) = self.number(column)?;
        non_negative(self.file, column, x)?;
        Ok(x)
    }

    fn list(&mut self, column: &'static str) -> Result<Option<Vec<f64>>, ImportError> {
        let file = self.file.to_string();
        self.text(column)
            .map(|t| {
                t.trim_matches(['[', ']'])
                    .split(',')
                    .map(|x| x.trim().parse::<f64>())
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|_| ImportError::NotNumber {
                        file,
                        field: column.to_string(),
                        got: t.to_string(),
                    })
            })
            .transpose()
    }
}

/// The vehicle's mass as FASTSim 2 sums it when `veh_override_kg` is empty: cargo, glider,
/// transmission, battery and motor, the components scaled by `comp_mass_multiplier`.
fn fastsim2_mass(row: &mut Row) -> Result<(f64, String), ImportError> {
    if let Some(kg) = row.number_opt("veh_override_kg")?.filter(|&kg| kg != 0.0) {
        positive(row.file, "veh_override_kg", kg)?;
        return Ok((kg, "FASTSim 2 `veh_override_kg`".into()));
    }
    let cargo = row.non_negative("cargo_kg")?;
    let glider = row.non_negative("glider_kg")?;
    let trans = row.non_negative("trans_kg")?;
    let multiplier = row.non_negative("comp_mass_multiplier")?;
    let kwh = row.non_negative("ess_max_kwh")?;
    let kg_per_kwh = row.non_negative("ess_kg_per_kwh")?;
    let ess_base = row.non_negative("ess_base_kg")?;
    let kw = row.non_negative("mc_max_kw")?;
    let kg_per_kw = row.non_negative("mc_pe_kg_per_kw")?;
    let mc_base = row.non_negative("mc_pe_base_kg")?;
    let kg = cargo
        + glider
        + trans * multiplier
        + (kwh * kg_per_kwh + ess_base) * multiplier
        + (mc_base + kg_per_kw * kw) * multiplier;
    positive(row.file, "glider_kg", kg)?;
    Ok((
        kg,
        "FASTSim 2's sum: cargo_kg + glider_kg + comp_mass_multiplier × (trans_kg + \
         ess_max_kwh × ess_kg_per_kwh + ess_base_kg + mc_pe_base_kg + mc_pe_kg_per_kw × mc_max_kw)"
            .into(),
    ))
}

/// Label values of the database, kept as notes: the README compares the label with them.
const F2_LABEL_COLUMNS: [&str; 4] = [
    "val_udds_kwh_per_mile",
    "val_hwy_kwh_per_mile",
    "val_comb_kwh_per_mile",
    "val_range_miles",
];

fn fastsim2_source(text: &str, file: &str, wanted: &str) -> Result<Source, ImportError> {
    let mut lines = text.lines().enumerate();
    let header = lines
        .next()
        .map(|(_, h)| csv_fields(h.trim_start_matches('\u{feff}')))
        .unwrap_or_default();
    let mut found = None;
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let values = csv_fields(line);
        if values.len() != header.len() {
            return Err(ImportError::CsvFields {
                file: file.to_string(),
                line: i + 1,
                got: values.len(),
                expected: header.len(),
            });
        }
        let at = |c: &str| {
            header
                .iter()
                .position(|h| h.as_str() == c)
                .map(|j| values[j].trim())
        };
        if at("selection") == Some(wanted) || at("Scenario name") == Some(wanted) {
            found = Some(values);
            break;
        }
    }
    let values = found.ok_or_else(|| ImportError::NoRow {
        file: file.to_string(),
        row: wanted.to_string(),
    })?;
    let mut row = Row {
        file,
        header,
        values,
        used: BTreeSet::new(),
    };
    let selection = row.text("selection").unwrap_or(wanted).to_string();
    let name = row
        .text("Scenario name")
        .ok_or_else(|| ImportError::Missing {
            file: file.to_string(),
            field: "Scenario name".into(),
        })?
        .to_string();
    let pt = row.text("veh_pt_type").unwrap_or("").to_string();
    if pt != "BEV" {
        return Err(ImportError::NotBev {
            file: file.to_string(),
            field: "veh_pt_type".into(),
            powertrain: if pt.is_empty() { "empty".into() } else { pt },
        });
    }
    let model_year = row
        .number_opt("veh_year")?
        .map(|y| y as u32)
        .or_else(|| name.get(..4).and_then(|y| y.parse().ok()));
    let mass_kg = fastsim2_mass(&mut row)?;
    let (num_wheels, _) = row.positive("num_wheels")?;
    let j = row.non_negative("wheel_inertia_kg_m2")?;
    let (motor_kw, _) = row.positive("mc_max_kw")?;
    let fraction = row
        .list("mc_pwr_out_perc")?
        .ok_or_else(|| ImportError::Missing {
            file: file.to_string(),
            field: "mc_pwr_out_perc".into(),
        })?;
    let (eta, eta_from) = match row.list("mc_eff_map")? {
        Some(eta) => (
            eta,
            "FASTSim 2 `mc_eff_map` over `mc_pwr_out_perc`".to_string(),
        ),
        None => {
            let adj = ((motor_kw - F2_SMALL_MOTOR_KW) / (F2_LARGE_MOTOR_KW - F2_SMALL_MOTOR_KW))
                .clamp(0.0, 1.0);
            let large_max = F2_LARGE_BASELINE_EFF.iter().copied().fold(0.0, f64::max);
            let eta = F2_LARGE_BASELINE_EFF
                .iter()
                .zip(F2_SMALL_BASELINE_EFF)
                .map(|(l, s)| adj * (l + F2_MODERN_MAX_EFF - large_max) + (1.0 - adj) * s)
                .collect();
            (
                eta,
                "FASTSim 2's default motor map over `mc_pwr_out_perc` (`mc_eff_map` empty: \
                 its large/small baselines blended by `mc_max_kw`)"
                    .to_string(),
            )
        }
    };
    let motor_map = PowerMap {
        fraction,
        eta,
        strategy: Strategy::Linear,
    };
    check_map(&motor_map, file, "mc_eff_map")?;
    let (kwh, kwh_from) = row.positive("ess_max_kwh")?;
    let (aux_kw, aux_from) = row.number("aux_kw")?;
    let mut notes = vec![format!("FASTSim 2 database row: selection {selection}")];
    for column in F2_LABEL_COLUMNS {
        if let Some(v) = row.text(column) {
            notes.push(format!("EPA label in the database: {column} = {v}"));
        }
    }
    let source = Source {
        file: file.to_string(),
        format: "FASTSim 2 vehicle database row",
        regen: RegenLookup::Magnitude,
        name,
        model_year,
        mass_kg,
        drag_coefficient: row.positive("drag_coef")?,
        frontal_area_m2: row.positive("frontal_area_m2")?,
        wheel_radius_m: row.positive("wheel_radius_m")?,
        wheels_inertia: (
            num_wheels * j,
            "FASTSim 2 `num_wheels` × `wheel_inertia_kg_m2`".into(),
        ),
        rolling_coefficient: row.positive("wheel_rr_coef")?,
        adhesion: row.positive("wheel_coef_of_fric")?,
        transmission_eta: row.positive("trans_eff")?,
        motor_power_w: (motor_kw * 1000.0, "FASTSim 2 `mc_max_kw` × 1000".into()),
        motor_map: (motor_map, eta_from),
        energy_j: (kwh * 3.6e6, format!("{kwh_from} × 3.6 MJ/kWh")),
        soc_min: row.number("min_soc")?,
        soc_max: row.number("max_soc")?,
        soc_initial: None,
        aux_w: (aux_kw * 1000.0, format!("{aux_from} × 1000")),
        unrepresented: Vec::new(),
        notes,
    };
    let unrepresented = row
        .header
        .iter()
        .zip(&row.values)
        .filter(|(h, v)| !v.trim().is_empty() && !row.used.contains(h.as_str()))
        .map(|(h, v)| format!("{h} = {}", v.trim()))
        .collect();
    Ok(Source {
        unrepresented,
        ..source
    })
}

// ---------------------------------------------------------------------------------------------
// The conversion

/// One parameter of the output: dotted key, value, where it came from.
struct Entry {
    key: &'static str,
    value: Value,
    from: String,
}

fn num(x: f64) -> Value {
    Value::Number(x.into())
}

fn numbers(xs: &[f64]) -> Value {
    Value::Sequence(xs.iter().map(|&x| num(x)).collect())
}

fn int(x: u32) -> Value {
    Value::Number(x.into())
}

fn flag(flag: &'static str, got: f64) -> Result<f64, ImportError> {
    if got.is_finite() && got > 0.0 {
        Ok(got)
    } else {
        Err(ImportError::Flag { flag, got })
    }
}

fn convert(s: &Source, options: &Options) -> Result<Imported, ImportError> {
    let max_rpm = flag("max-motor-speed-rpm", options.max_motor_speed_rpm)?;
    let top_kmh = flag("top-speed-kmh", options.top_speed_kmh)?;
    let pack_v = flag("pack-voltage-v", options.pack_voltage_v)?;
    let rho = flag("air-density-kg-m3", options.air_density_kg_m3)?;
    let w_per_rpm = std::f64::consts::PI / 30.0;
    let (power_w, power_from) = (&s.motor_power_w.0, &s.motor_power_w.1);
    let (torque_nm, torque_from) = match options.peak_torque_nm {
        Some(t) => (flag("peak-torque-nm", t)?, "--peak-torque-nm".to_string()),
        None => (
            power_w / (max_rpm * BASE_SPEED_FRACTION * w_per_rpm),
            format!(
                "default: {power_from} at a third of the top motor speed \
                 (FASTSim has no torque; --peak-torque-nm)"
            ),
        ),
    };
    let (curve_rpm, curve_nm) =
        MotorParams::constant_power_table(torque_nm, *power_w, max_rpm, TABLE_STEP_RPM);
    let base_rpm = curve_rpm[1];
    if base_rpm >= max_rpm {
        return Err(ImportError::Flag {
            flag: "peak-torque-nm",
            got: torque_nm,
        });
    }
    let radius = s.wheel_radius_m.0;
    let gear = max_rpm * w_per_rpm * radius / (top_kmh / 3.6);
    let delta = 1.0 + s.wheels_inertia.0 / (radius * radius * s.mass_kg.0);
    let (soc_min, soc_max) = (s.soc_min.0, s.soc_max.0);
    let soc_initial = match &s.soc_initial {
        Some((x, from)) if *x > soc_min && *x < soc_max => (*x, from.clone()),
        _ => (
            0.5 * (soc_min + soc_max),
            "default: the middle of the SOC window (regen is available, as at a label test's start)"
                .into(),
        ),
    };
    let energy_wh = s.energy_j.0 / 3600.0;
    let series = (pack_v / CELL_NOMINAL_V).round().max(1.0) as u32;
    let nominal_v = f64::from(series) * CELL_NOMINAL_V;
    let paper_cell_ah = 2.5;
    let parallel = (energy_wh / (nominal_v * paper_cell_ah)).round().max(1.0) as u32;
    let cell_ah = energy_wh / (nominal_v * f64::from(parallel));
    let map_eta_full = s.motor_map.0.at(1.0);
    let safari =
        config::load(None, "vehicle_plant", &[]).expect("the embedded safari vehicle loads");
    let map = power_map(
        &s.motor_map.0,
        s.regen,
        *power_w,
        motor::envelope_peak_power_w(&curve_rpm, &curve_nm),
    );
    let generating_from = match s.regen {
        _ if map.eta_generating.is_empty() => "the same map both ways, as FASTSim's".to_string(),
        RegenLookup::Signed if s.motor_map.0.fraction[0] < 0.0 => {
            format!("{}'s negative power fractions", s.motor_map.1)
        }
        _ => format!(
            "{} at power fraction 0: FASTSim 3.1 reads a regenerated power's negative fraction \
             as 0 on a map from 0",
            s.motor_map.1
        ),
    };
    let e = |key, value, from: &str| Entry {
        key,
        value,
        from: from.to_string(),
    };
    let entries = vec![
        e("vehicle.mass_kg", num(s.mass_kg.0), &s.mass_kg.1),
        e("vehicle.frontal_area_m2", num(s.frontal_area_m2.0), &s.frontal_area_m2.1),
        e("vehicle.drag_coefficient", num(s.drag_coefficient.0), &s.drag_coefficient.1),
        e(
            "vehicle.air_density_kg_m3",
            num(rho),
            "default: FASTSim's standard air, 1.2 kg/m³ (--air-density-kg-m3)",
        ),
        e(
            "vehicle.rotary_inertia_factor",
            num(delta),
            &format!(
                "derived: 1 + (num_wheels·J)/(r²·M) from {} (the wheels' inertia as FASTSim adds it)",
                s.wheels_inertia.1
            ),
        ),
        e("vehicle.wheel_radius_m", num(radius), &s.wheel_radius_m.1),
        e(
            "vehicle.gear_ratio",
            num(gear),
            &format!(
                "derived: the top motor speed ({max_rpm} rpm) at the top speed ({top_kmh} km/h); \
                 FASTSim has no ratio (--max-motor-speed-rpm, --top-speed-kmh)"
            ),
        ),
        e(
            "vehicle.transmission_efficiency",
            num(s.transmission_eta.0),
            &s.transmission_eta.1,
        ),
        e("vehicle.adhesion_coefficient", num(s.adhesion.0), &s.adhesion.1),
        e(
            "vehicle.rolling_resistance_c0",
            num(s.rolling_coefficient.0),
            &s.rolling_coefficient.1,
        ),
        e(
            "vehicle.rolling_resistance_speed_ref_kmh",
            num(1e12),
            "constant C_rr, as FASTSim's (eq. 5's speed term made negligible)",
        ),
        e("road.grade_deg", num(0.0), "flat (a cycle's grade column adds to it)"),
        e("motor.max_torque_nm", num(torque_nm), &torque_from),
        e(
            "motor.efficiency",
            num(map_eta_full),
            "not used with the map: the map's value at full power",
        ),
        e("motor.inverter_efficiency", num(1.0), "not used with the map: the map is the whole drive"),
        e(
            "motor.torque_curve_rpm",
            numbers(&curve_rpm),
            &format!(
                "derived: max_torque_nm to the base speed ({base_rpm:.0} rpm), then {power_from} \
                 constant, zero above the top motor speed"
            ),
        ),
        e("motor.torque_curve_nm", numbers(&curve_nm), "derived: as motor.torque_curve_rpm"),
        e(
            "motor.efficiency_map.kind",
            Value::String("power".into()),
            "FASTSim's motor efficiency, over shaft power",
        ),
        e(
            "motor.efficiency_map.power_w",
            numbers(&map.power_w),
            &format!(
                "derived: {}'s power fractions × {power_from}, from 0 (docs/model.md, \
                 \"Imported vehicles\")",
                s.motor_map.1
            ),
        ),
        e("motor.efficiency_map.eta", numbers(&map.eta), &s.motor_map.1),
        e(
            "motor.efficiency_map.interpolation",
            Value::String(map.interpolation.into()),
            &format!("{}'s strategy {:?}", s.motor_map.1, s.motor_map.0.strategy),
        ),
        e(
            "motor.efficiency_map.eta_generating",
            numbers(&map.eta_generating),
            &generating_from,
        ),
        e(
            "brakes.max_regen_power_w",
            num(*power_w),
            &format!("{power_from}: FASTSim's regen is bounded by the motor's power only"),
        ),
        e("auxiliary.power_w", num(s.aux_w.0), &s.aux_w.1),
        e(
            "battery.cell_e0_v",
            num(safari.battery.cell_e0_v),
            "the paper's Table 2 cell (FASTSim has no cell model)",
        ),
        e("battery.cell_r0_ohm", num(safari.battery.cell_r0_ohm), "the paper's Table 2 cell"),
        e("battery.cell_a_v", num(safari.battery.cell_a_v), "the paper's Table 2 cell"),
        e("battery.cell_b_per_ah", num(safari.battery.cell_b_per_ah), "the paper's Table 2 cell"),
        e("battery.cell_k_v_per_ah", num(safari.battery.cell_k_v_per_ah), "the paper's Table 2 cell"),
        e(
            "battery.cell_capacity_ah",
            num(cell_ah),
            &format!(
                "derived: {} over nominal_voltage_v × cells_parallel (the paper's 2.5 Ah cell, \
                 scaled so that the pack holds FASTSim's energy)",
                s.energy_j.1
            ),
        ),
        e("battery.cells_total", int(series * parallel), "derived: cells_series × cells_parallel"),
        e(
            "battery.cells_series",
            int(series),
            &format!("derived: --pack-voltage-v ({pack_v} V) over the cell's {CELL_NOMINAL_V} V, rounded"),
        ),
        e(
            "battery.cells_parallel",
            int(parallel),
            "derived: FASTSim's energy over (nominal_voltage_v × 2.5 Ah), rounded",
        ),
        e(
            "battery.nominal_voltage_v",
            num(nominal_v),
            "derived: cells_series × 3.6 V (FASTSim has no pack voltage)",
        ),
        e(
            "battery.nominal_capacity_ah",
            num(cell_ah * f64::from(parallel)),
            "derived: cells_parallel × cell_capacity_ah",
        ),
        e(
            "battery.usable_fraction",
            num(soc_max - soc_min),
            &format!("derived: {} − {}", s.soc_max.1, s.soc_min.1),
        ),
        e(
            "battery.current_filter_tau_s",
            num(safari.battery.current_filter_tau_s),
            "the safari vehicle's (FASTSim has no cell dynamics)",
        ),
        e("battery.soc_initial", num(soc_initial.0), &soc_initial.1),
        e("battery.soc_min", num(soc_min), &s.soc_min.1),
        e("battery.soc_max", num(soc_max), &s.soc_max.1),
        e("driver.kp", num(safari.driver.kp), "the safari vehicle's driver"),
        e("driver.kd", num(safari.driver.kd), "the safari vehicle's driver"),
        e(
            "driver.feedforward_gain",
            num(safari.driver.feedforward_gain),
            "the safari vehicle's driver",
        ),
        e(
            "driver.derivative_filter_tau_s",
            num(safari.driver.derivative_filter_tau_s),
            "the safari vehicle's driver",
        ),
    ];
    let text = render(s, options, &entries);
    // The file, not the tree, is what users get: validate it as any parameter file is read.
    let params = config::load_tree_text(&text, &s.file, "vehicle_plant", &[])
        .and_then(|(tree, source)| config::params_from_tree(tree, &source))?;
    Ok(Imported {
        name: s.name.clone(),
        model_year: s.model_year,
        params,
        text,
    })
}

/// FASTSim's map as a `kind: power` map (docs/model.md, "Imported vehicles").
struct ConvertedMap {
    power_w: Vec<f64>,
    eta: Vec<f64>,
    /// Empty when generating reads the motoring table.
    eta_generating: Vec<f64>,
    interpolation: &'static str,
}

/// The axis is FASTSim's points (and, for `Nearest`, the halfway points where its value
/// changes), folded to magnitudes, from 0, scaled by `P_max`; the last raised to the envelope's
/// peak, which rounding may put a few ulps above `P_max`. A step map holds each interval's
/// value from its point: FASTSim's value inside the interval, so the two differ only exactly at
/// a point of a right-nearest map.
fn power_map(map: &PowerMap, regen: RegenLookup, power_w: f64, peak_w: f64) -> ConvertedMap {
    let f = &map.fraction;
    let halfway: Vec<f64> = match map.strategy {
        Strategy::Nearest => f.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect(),
        _ => Vec::new(),
    };
    let mirrored = regen == RegenLookup::Signed && f[0] < 0.0;
    let mut x: Vec<f64> = std::iter::once(0.0)
        .chain(
            f.iter()
                .chain(&halfway)
                .copied()
                .filter(|&x| x >= 0.0 || mirrored),
        )
        .map(f64::abs)
        .collect();
    x.sort_by(f64::total_cmp);
    x.dedup();
    let step = map.strategy != Strategy::Linear;
    // Where an interval's value is read: its point, or inside it for a step map.
    let read_at: Vec<f64> = (0..x.len())
        .map(|j| match x.get(j + 1) {
            Some(next) if step => 0.5 * (x[j] + next),
            _ => x[j],
        })
        .collect();
    let eta: Vec<f64> = read_at.iter().map(|&x| map.at(x)).collect();
    let eta_generating: Vec<f64> = match regen {
        RegenLookup::Magnitude => Vec::new(),
        RegenLookup::Signed if mirrored => read_at.iter().map(|&x| map.at(-x)).collect(),
        RegenLookup::Signed => vec![map.at(0.0); x.len()],
    };
    let mut axis: Vec<f64> = x.iter().map(|&x| x * power_w).collect();
    let last = axis.len() - 1;
    axis[last] = axis[last].max(peak_w);
    ConvertedMap {
        power_w: axis,
        eta_generating: if eta_generating == eta {
            Vec::new()
        } else {
            eta_generating
        },
        eta,
        interpolation: if step { "step" } else { "linear" },
    }
}

/// A YAML value on one line (flow style).
fn inline(value: &Value) -> String {
    match value {
        Value::Sequence(seq) => {
            let items: Vec<String> = seq.iter().map(inline).collect();
            format!("[{}]", items.join(", "))
        }
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            if n.is_f64() && x.fract() == 0.0 && x.abs() < 1e15 {
                format!("{x:.1}")
            } else {
                n.to_string()
            }
        }
        other => value_text(other),
    }
}

/// The output file: a header naming the source, each key with its origin, then what was not
/// represented.
fn render(s: &Source, options: &Options, entries: &[Entry]) -> String {
    let mut out = String::new();
    let file_name = std::path::Path::new(&s.file)
        .file_name()
        .map_or(s.file.clone(), |f| f.to_string_lossy().into_owned());
    let _ = writeln!(
        out,
        "# {}: imported by `ev_plant import fastsim` from a {}.",
        s.name, s.format
    );
    let _ = writeln!(out, "# Source file: {file_name}");
    if let Some(source) = &options.source {
        let _ = writeln!(out, "# Source: {source}");
    }
    if let Some(licence) = &options.licence {
        let _ = writeln!(out, "# Licence of the source data: {licence}");
    }
    if let Some(year) = s.model_year {
        let _ = writeln!(out, "# Model year: {year}");
    }
    for note in &s.notes {
        let _ = writeln!(out, "# {note}");
    }
    let _ = writeln!(
        out,
        "# Each value's comment says where it came from: a FASTSim field, a formula over fields \
         (docs/model.md,\n# \"Imported vehicles\"), or a default that a flag of `ev_plant import \
         fastsim` changes."
    );
    let _ = writeln!(out, "/**:\n  ros__parameters:");
    let mut open: Vec<&str> = Vec::new();
    for entry in entries {
        let parts: Vec<&str> = entry.key.split('.').collect();
        let (groups, leaf) = parts.split_at(parts.len() - 1);
        let common = open.iter().zip(groups).take_while(|(a, b)| a == b).count();
        open.truncate(common);
        for group in &groups[common..] {
            let _ = writeln!(out, "{}{group}:", "  ".repeat(2 + open.len()));
            open.push(*group);
        }
        let indent = "  ".repeat(2 + open.len());
        let _ = writeln!(out, "{indent}# {}", entry.from);
        let _ = writeln!(out, "{indent}{}: {}", leaf[0], inline(&entry.value));
    }
    if s.unrepresented.is_empty() {
        let _ = writeln!(
            out,
            "# Every FASTSim field of the source is represented above."
        );
    } else {
        let _ = writeln!(
            out,
            "# Not represented by ev_plant (read, listed here, not used): {} fields",
            s.unrepresented.len()
        );
        for field in &s.unrepresented {
            let _ = writeln!(out, "#   {field}");
        }
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Export: a parameter set in FASTSim 3's vehicle format

/// `params` as a FASTSim 3 BEV file (the bundled BEVs' shape), with what FASTSim can hold: the
/// body, the wheels (δ as wheel inertia), η_T, the motor's peak power and its drive efficiency
/// (a `kind: power` map as FASTSim's map over power fraction, else the constant η_M·η_I; a
/// speed × torque map is not exported), the pack's energy and SOC window,
/// aux. Not held: the torque envelope, the gear ratio, the regen cap, the speed term of C_rr,
/// the air density, the cell model and the driver.
pub fn export_fastsim3(params: &Params, name: &str) -> String {
    let v = &params.vehicle;
    let m = &params.motor;
    let b = &params.battery;
    let wheels = 4.0;
    let wheel_inertia =
        (v.rotary_inertia_factor - 1.0) * v.mass_kg * v.wheel_radius_m.powi(2) / wheels;
    let peak_w = m.envelope_peak_power_w();
    let eta = m.efficiency * m.inverter_efficiency;
    let energy_j = b.nominal_voltage_v * b.nominal_capacity_ah * 3600.0;
    let fastsim_map = |grid: &[f64], values: &[f64], strategy: &str| {
        let mut data = Mapping::new();
        data.insert("grid".into(), Value::Sequence(vec![numbers(grid)]));
        data.insert("values".into(), numbers(values));
        let mut map = Mapping::new();
        map.insert("data".into(), Value::Mapping(data));
        map.insert("strategy".into(), strategy.into());
        map.insert("extrapolate".into(), "Error".into());
        Value::Mapping(map)
    };
    let doc = serde_yaml::to_value(serde_json::json!({
        "name": name,
        "year": 2024,
        "pt_type": { "BatteryElectricVehicle": {
            "res": {
                "thrml": "None",
                "pwr_out_max_watts": 1.0e6,
                "energy_capacity_joules": energy_j,
                "eff_interp": { "Constant": 1.0 },
                "min_soc": b.soc_min,
                "max_soc": b.soc_max,
                "state": { "soc": b.soc_initial },
            },
            "em": {
                "pwr_out_max_watts": peak_w,
            },
            "transmission": { "eff_interp": v.transmission_efficiency },
        }},
        "chassis": {
            "drag_coef": v.drag_coefficient,
            "frontal_area_square_meters": v.frontal_area_m2,
            "wheel_rr_coef": v.rolling_resistance_c0,
            "wheel_inertia_kilogram_square_meters": wheel_inertia,
            "num_wheels": wheels,
            "wheel_radius_meters": v.wheel_radius_m,
            "wheel_fric_coef": v.adhesion_coefficient,
        },
        "cabin": "None",
        "hvac": "None",
        "mass_kilograms": v.mass_kg,
        "pwr_aux_base_watts": params.auxiliary.power_w,
    }))
    .expect("JSON is YAML");
    let mut doc = doc;
    let em = doc
        .get_mut("pt_type")
        .and_then(|p| p.get_mut("BatteryElectricVehicle"))
        .and_then(|p| p.get_mut("em"))
        .and_then(Value::as_mapping_mut)
        .expect("em was just written");
    let map = &m.efficiency_map;
    let achieved = if map.kind == MapKind::Power {
        // Over [-1, 1]: FASTSim 3.1 reads a regenerated power on the negative side (at 0 on a
        // map from 0), so the generating table goes there, mirrored.
        let generating = match map.eta_generating.is_empty() {
            true => &map.eta,
            false => &map.eta_generating,
        };
        let fraction = |p: f64| (p / peak_w).min(1.0);
        let grid: Vec<f64> = (map.power_w.iter().skip(1).rev().map(|&p| -fraction(p)))
            .chain(map.power_w.iter().map(|&p| fraction(p)))
            .collect();
        // A left-nearest step at -f(k+1) holds over |f| in (f(k), f(k+1)]: the value of k.
        let (strategy, shift) = match map.interpolation {
            MapInterpolation::Linear => ("Linear", 0),
            MapInterpolation::Step => ("LeftNearest", 1),
        };
        let n = generating.len();
        let values: Vec<f64> = ((1..n).rev().map(|k| generating[k - shift]))
            .chain(map.eta.iter().copied())
            .collect();
        fastsim_map(&grid, &values, strategy)
    } else {
        fastsim_map(&[0.0, 1.0], &[eta, eta], "Linear")
    };
    em.insert("eff_interp_achieved".into(), achieved);
    serde_yaml::to_string(&doc).expect("a YAML tree serializes")
}
