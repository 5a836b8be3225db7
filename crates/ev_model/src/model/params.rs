//! The whole parameter set and its physical validation.
//!
//! Every group mirrors a group of the ROS 2 parameter file (`vehicle.*`, `motor.*`, …) and
//! refuses unknown keys. [`Params::validate`] refuses values no vehicle can have, naming the key.

use serde::{Deserialize, Serialize};

use super::battery::BatteryParams;
use super::brakes::BrakeParams;
use super::climate::{CabinModel, CabinParams, ClimateControl, ControlDefaults, ControlModel};
use super::driver::{DriverParams, PedalScales};
use super::motor::MotorParams;
use super::thermal::{self, EffectsModel, EnvironmentParams};
use super::transmission;
use super::vehicle::{RoadParams, VehicleParams};
use crate::catalog::{self, Bounds, High, Low};

/// `auxiliary.*` parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuxiliaryParams {
    /// Constant auxiliary load on the pack (lights, controller, pumps) [W].
    pub power_w: f64,
}

/// All model parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    pub vehicle: VehicleParams,
    pub road: RoadParams,
    /// The surroundings (docs/model.md, "Battery temperature"); absent: 25 °C.
    #[serde(default)]
    pub environment: EnvironmentParams,
    pub motor: MotorParams,
    pub brakes: BrakeParams,
    pub auxiliary: AuxiliaryParams,
    pub battery: BatteryParams,
    pub driver: DriverParams,
    /// A closed cabin and its HVAC (docs/model.md, "Cabin and climate control"); absent: open.
    #[serde(default)]
    pub cabin: CabinParams,
}

/// A parameter the model refuses: its key path and what is wrong with it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {problem}")]
pub struct ParamError {
    pub key: String,
    pub problem: ParamProblem,
}

/// What is wrong with a parameter's value: the value got and the bound or rule it breaks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamProblem {
    #[error("must be a finite number, got {got}")]
    NotFinite { got: f64 },
    #[error("must be > 0, got {got}")]
    NotPositive { got: f64 },
    #[error("must be >= 0, got {got}")]
    Negative { got: f64 },
    #[error("an efficiency must be in (0, 1], got {got}")]
    NotEfficiency { got: f64 },
    #[error("must be in [0, 1], got {got}")]
    NotFraction { got: f64 },
    #[error("must be >= {min}, got {got}")]
    BelowMin { min: f64, got: f64 },
    #[error("must be <= {max}, got {got}")]
    AboveMax { max: f64, got: f64 },
    #[error("must be < {max}, got {got}")]
    NotBelow { max: f64, got: f64 },
    #[error("needs at least {needed} points")]
    TooFewPoints { needed: usize },
    /// A table whose length must match another's (`other`, by key).
    #[error("has {got} values but {other} has {expected}")]
    LengthMismatch {
        got: usize,
        other: &'static str,
        expected: usize,
    },
    /// The torque envelope's speeds; `at` is the entry index.
    #[error("must be strictly increasing in rpm: entry {at} ({got}) after {previous}")]
    RpmNotIncreasing { at: usize, got: f64, previous: f64 },
    #[error("must be 0 (the map covers the envelope from standstill), got {got}")]
    MapNotFromStandstill { got: f64 },
    #[error("must be strictly increasing: {got} after {previous}")]
    NotIncreasing { got: f64, previous: f64 },
    /// An efficiency-map axis ending short of the envelope (`what` names the envelope's bound).
    #[error("the map must cover the torque envelope: it ends at {last}, {what} is {cover}")]
    MapTooShort {
        last: f64,
        what: &'static str,
        cover: f64,
    },
    #[error(
        "has {got} cells, needs speed_rpm x torque_nm = {speeds} x {torques} = {} \
         (row-major, one row per speed)",
        .speeds * .torques
    )]
    MapCellCount {
        got: usize,
        speeds: usize,
        torques: usize,
    },
    /// A map cell outside its table's catalog bounds (an efficiency in (0, 1], a loss in
    /// [0, 1e9] W).
    #[error("{bounds}, got {got} (at {speed_rpm} rpm, {torque_nm} N·m)")]
    MapCell {
        bounds: Bounds,
        got: f64,
        speed_rpm: f64,
        torque_nm: f64,
    },
    #[error(
        "{total} cells do not divide into {series} in series x {parallel} in parallel (= {})",
        u64::from(*.series) * u64::from(*.parallel)
    )]
    CellsDoNotDivide {
        total: u32,
        series: u32,
        parallel: u32,
    },
    #[error(
        "{got} Ah disagrees with cells_parallel x cell_capacity_ah = {parallel} x {cell_ah} = {pack_ah} Ah"
    )]
    CapacityMismatch {
        got: f64,
        parallel: u32,
        cell_ah: f64,
        pack_ah: f64,
    },
    #[error(
        "{got} V over {series} cells in series is {per_cell_v:.3} V per cell, outside the cell model's \
         {low_v:.3}..{high_v:.3} V"
    )]
    NominalVoltage {
        got: f64,
        series: u32,
        per_cell_v: f64,
        low_v: f64,
        high_v: f64,
    },
    #[error("must be below battery.soc_max ({got} >= {max})")]
    SocMinNotBelowMax { got: f64, max: f64 },
    #[error("must run from 0 to 1, got {first} to {last}")]
    OcvSocSpan { first: f64, last: f64 },
    #[error("an open-circuit voltage cannot fall as SOC rises: {got} V after {previous} V")]
    OcvFalls { got: f64, previous: f64 },
    #[error("must differ from battery.temperature_effects.nominal_ambient_c ({got} °C)")]
    SameAmbient { got: f64 },
    /// A second-ambient value whose linear temperature law leaves the bound inside the
    /// temperatures the model takes.
    #[error(
        "makes battery.{what} {value} at {at_c} °C (linear from the nominal ambient): \
         it must stay > 0 from {low_c} to {high_c} °C"
    )]
    NonPositiveAtTemperature {
        what: &'static str,
        value: f64,
        at_c: f64,
        low_c: f64,
        high_c: f64,
    },
    #[error("temperature effects are defined for the generic cell only (battery.model: generic)")]
    EffectsNeedGenericCell,
    /// A key of the speed × torque maps given to a `kind: power` map, or the reverse.
    #[error("is not used by a kind {kind} map: leave it out")]
    NotUsedByMapKind { kind: &'static str },
    /// A temperature of a window that is not above the one before it (`below`, by key).
    #[error("must be above {below} ({bound} °C), got {got}")]
    NotAbove {
        below: &'static str,
        bound: f64,
        got: f64,
    },
    /// A model that another, switched on, acts on (`by`) but that is off.
    #[error("must be {needs} for {by}")]
    NeedsModel {
        needs: &'static str,
        by: &'static str,
    },
}

fn refuse(key: &str, problem: ParamProblem) -> ParamError {
    ParamError {
        key: key.to_string(),
        problem,
    }
}

/// Checks on one scalar, each naming the key it refuses.
struct Check<'a> {
    key: &'a str,
    value: f64,
}

impl Check<'_> {
    /// `self` if `ok`, else the key refused with the problem `problem(got)`.
    fn require(
        self,
        ok: bool,
        problem: impl FnOnce(f64) -> ParamProblem,
    ) -> Result<Self, ParamError> {
        if ok {
            Ok(self)
        } else {
            Err(refuse(self.key, problem(self.value)))
        }
    }
    fn finite(self) -> Result<Self, ParamError> {
        let ok = self.value.is_finite();
        self.require(ok, |got| ParamProblem::NotFinite { got })
    }
    fn positive(self) -> Result<Self, ParamError> {
        let s = self.finite()?;
        let ok = s.value > 0.0;
        s.require(ok, |got| ParamProblem::NotPositive { got })
    }
    fn non_negative(self) -> Result<Self, ParamError> {
        let s = self.finite()?;
        let ok = s.value >= 0.0;
        s.require(ok, |got| ParamProblem::Negative { got })
    }
    fn efficiency(self) -> Result<Self, ParamError> {
        let s = self.finite()?;
        let ok = s.value > 0.0 && s.value <= 1.0;
        s.require(ok, |got| ParamProblem::NotEfficiency { got })
    }
    fn fraction(self) -> Result<Self, ParamError> {
        let s = self.finite()?;
        let ok = (0.0..=1.0).contains(&s.value);
        s.require(ok, |got| ParamProblem::NotFraction { got })
    }
    fn at_least(self, min: f64) -> Result<Self, ParamError> {
        let s = self.finite()?;
        let ok = s.value >= min;
        s.require(ok, |got| ParamProblem::BelowMin { min, got })
    }
    /// Upper bounds far beyond any road vehicle: they keep the arithmetic finite, not the design
    /// conventional.
    fn at_most(self, max: f64) -> Result<Self, ParamError> {
        let ok = self.value <= max;
        self.require(ok, |got| ParamProblem::AboveMax { max, got })
    }
    fn below(self, max: f64) -> Result<Self, ParamError> {
        let ok = self.value < max;
        self.require(ok, |got| ParamProblem::NotBelow { max, got })
    }
    /// The checks a catalog row's bounds stand for, in that order (finite, low end, high end).
    fn within(self, bounds: Bounds) -> Result<Self, ParamError> {
        let (low, high) = match bounds {
            Bounds::Efficiency => return self.efficiency(),
            Bounds::Fraction => return self.fraction(),
            Bounds::Interval(low, high) => (low, high),
        };
        let s = match low {
            Low::Finite => self.finite()?,
            Low::Positive => self.positive()?,
            Low::NonNegative => self.non_negative()?,
            Low::AtLeast(min) => self.at_least(min)?,
        };
        match high {
            High::Unbounded => Ok(s),
            High::AtMost(max) => s.at_most(max),
            High::Below(max) => s.below(max),
        }
    }
}

/// A value (or a list's entry, `key[i]`) refused unless within its catalog row's bounds.
fn in_bounds(key: &str, value: f64) -> Result<(), ParamError> {
    check(key, value).within(catalog::bounds(key)).map(drop)
}

/// Every entry of a list within its catalog row's bounds, each named `key[i]`.
fn entries_in_bounds(key: &str, values: &[f64]) -> Result<(), ParamError> {
    values
        .iter()
        .enumerate()
        .try_for_each(|(i, &x)| in_bounds(&format!("{key}[{i}]"), x))
}

/// Tables (curves, map axes) need two points to interpolate between.
const MIN_TABLE_POINTS: usize = 2;

/// A table shorter than [`MIN_TABLE_POINTS`], refused.
fn too_few_points(key: &str) -> ParamError {
    refuse(
        key,
        ParamProblem::TooFewPoints {
            needed: MIN_TABLE_POINTS,
        },
    )
}

/// A climate control's numbers under `prefix` (`cabin.hvac`, `battery.thermal.conditioning`),
/// each named by its key.
fn validate_climate_control<D: ControlDefaults>(
    prefix: &str,
    c: &ClimateControl<D>,
) -> Result<(), ParamError> {
    let values = [
        ("set_point_c", c.set_point_c),
        ("deadband_k", c.deadband_k),
        ("proportional_gain_w_per_k", c.proportional_gain_w_per_k),
        ("integral_gain_w_per_k_s", c.integral_gain_w_per_k_s),
        ("integral_max_w", c.integral_max_w),
        ("max_thermal_power_w", c.max_thermal_power_w),
        ("max_electrical_power_w", c.max_electrical_power_w),
        ("heating_cop", c.heating_cop),
        ("cooling_cop", c.cooling_cop),
    ];
    values
        .iter()
        .try_for_each(|(name, value)| in_bounds(&format!("{prefix}.{name}"), *value))
}

fn check(key: &str, value: f64) -> Check<'_> {
    Check { key, value }
}

impl Params {
    /// The paper's safari vehicle, embedded from `params/safari.yaml`.
    pub const SAFARI_YAML: &'static str = include_str!("../../params/safari.yaml");

    /// The cells' temperature at the start: `battery.temperature_initial_c`, else the
    /// ambient [°C].
    pub fn battery_temperature_initial_c(&self) -> f64 {
        self.battery
            .temperature_initial_c
            .unwrap_or(self.environment.ambient_temperature_c)
    }

    /// Does the run model temperature (a thermal model or temperature effects)? Without, the
    /// cells stay at their initial temperature and no output reports one.
    pub fn models_temperature(&self) -> bool {
        self.battery.thermal.model != thermal::ThermalModel::None
            || self.battery.temperature_effects.model != EffectsModel::None
    }

    /// The cabin's temperature at the start: `cabin.temperature_initial_c`, else the ambient
    /// (a cold start) [°C].
    pub fn cabin_temperature_initial_c(&self) -> f64 {
        self.cabin
            .temperature_initial_c
            .unwrap_or(self.environment.ambient_temperature_c)
    }

    /// Does the vehicle have a closed cabin (`cabin.model: lumped`)?
    pub fn models_cabin(&self) -> bool {
        self.cabin.model == CabinModel::Lumped
    }

    /// Do the climate controls run: a cabin, or the pack's conditioning?
    pub fn climate_on(&self) -> bool {
        self.models_cabin() || self.battery.thermal.conditioning.model == ControlModel::Active
    }

    /// Refuse physically impossible values, naming the first offending key.
    pub fn validate(&self) -> Result<(), ParamError> {
        let v = &self.vehicle;
        in_bounds("vehicle.mass_kg", v.mass_kg)?;
        in_bounds("vehicle.frontal_area_m2", v.frontal_area_m2)?;
        in_bounds("vehicle.drag_coefficient", v.drag_coefficient)?;
        in_bounds("vehicle.air_density_kg_m3", v.air_density_kg_m3)?;
        in_bounds("vehicle.rotary_inertia_factor", v.rotary_inertia_factor)?;
        in_bounds("vehicle.wheel_radius_m", v.wheel_radius_m)?;
        in_bounds("vehicle.gear_ratio", v.gear_ratio)?;
        in_bounds("vehicle.transmission_efficiency", v.transmission_efficiency)?;
        in_bounds("vehicle.adhesion_coefficient", v.adhesion_coefficient)?;
        in_bounds("vehicle.rolling_resistance_c0", v.rolling_resistance_c0)?;
        in_bounds(
            "vehicle.rolling_resistance_speed_ref_kmh",
            v.rolling_resistance_speed_ref_kmh,
        )?;
        in_bounds("road.grade_deg", self.road.grade_deg)?;
        in_bounds(
            "environment.ambient_temperature_c",
            self.environment.ambient_temperature_c,
        )?;

        let m = &self.motor;
        in_bounds("motor.max_torque_nm", m.max_torque_nm)?;
        in_bounds("motor.efficiency", m.efficiency)?;
        in_bounds("motor.inverter_efficiency", m.inverter_efficiency)?;
        if m.torque_curve_rpm.len() < MIN_TABLE_POINTS {
            return Err(too_few_points("motor.torque_curve_rpm"));
        }
        if m.torque_curve_rpm.len() != m.torque_curve_nm.len() {
            return Err(refuse(
                "motor.torque_curve_nm",
                ParamProblem::LengthMismatch {
                    got: m.torque_curve_nm.len(),
                    other: "motor.torque_curve_rpm",
                    expected: m.torque_curve_rpm.len(),
                },
            ));
        }
        for (i, pair) in m.torque_curve_rpm.windows(2).enumerate() {
            if !(pair[0].is_finite() && pair[1].is_finite() && pair[1] > pair[0]) {
                return Err(refuse(
                    "motor.torque_curve_rpm",
                    ParamProblem::RpmNotIncreasing {
                        at: i + 1,
                        got: pair[1],
                        previous: pair[0],
                    },
                ));
            }
        }
        entries_in_bounds("motor.torque_curve_rpm", &m.torque_curve_rpm)?;
        entries_in_bounds("motor.torque_curve_nm", &m.torque_curve_nm)?;

        self.validate_efficiency_map()?;

        in_bounds("brakes.max_regen_power_w", self.brakes.max_regen_power_w)?;
        in_bounds("auxiliary.power_w", self.auxiliary.power_w)?;
        self.validate_battery()?;

        let d = &self.driver;
        in_bounds("driver.kp", d.kp)?;
        in_bounds("driver.kd", d.kd)?;
        in_bounds("driver.feedforward_gain", d.feedforward_gain)?;
        in_bounds("driver.derivative_filter_tau_s", d.derivative_filter_tau_s)?;
        self.validate_cabin()
    }

    /// The cabin and its HVAC: every value in its bounds whether or not the cabin is on (a
    /// value a file gives is a value it means); the HVAC on needs the cabin on.
    fn validate_cabin(&self) -> Result<(), ParamError> {
        let c = &self.cabin;
        in_bounds("cabin.heat_capacity_j_per_k", c.heat_capacity_j_per_k)?;
        in_bounds("cabin.conductance_w_per_k", c.conductance_w_per_k)?;
        in_bounds("cabin.solar_load_w", c.solar_load_w)?;
        if let Some(t) = c.temperature_initial_c {
            in_bounds("cabin.temperature_initial_c", t)?;
        }
        validate_climate_control("cabin.hvac", &c.hvac)?;
        if c.hvac.model == ControlModel::Active && c.model != CabinModel::Lumped {
            return Err(refuse(
                "cabin.model",
                ParamProblem::NeedsModel {
                    needs: "lumped",
                    by: "cabin.hvac.model: active",
                },
            ));
        }
        Ok(())
    }

    /// An axis of the efficiency map: strictly increasing from 0 up to at least `cover`.
    fn validate_map_axis(
        key: &str,
        axis: &[f64],
        cover: f64,
        what: &'static str,
    ) -> Result<(), ParamError> {
        if axis.len() < MIN_TABLE_POINTS {
            return Err(too_few_points(key));
        }
        entries_in_bounds(key, axis)?;
        if axis[0] != 0.0 {
            return Err(refuse(
                &format!("{key}[0]"),
                ParamProblem::MapNotFromStandstill { got: axis[0] },
            ));
        }
        if let Some(i) = axis.windows(2).position(|p| p[1] <= p[0]) {
            return Err(refuse(
                &format!("{key}[{}]", i + 1),
                ParamProblem::NotIncreasing {
                    got: axis[i + 1],
                    previous: axis[i],
                },
            ));
        }
        let last = axis[axis.len() - 1];
        if last < cover {
            return Err(refuse(
                &format!("{key}[{}]", axis.len() - 1),
                ParamProblem::MapTooShort { last, what, cover },
            ));
        }
        Ok(())
    }

    /// The map's tables, when it is on: sizes, and every cell named by `[speed][torque]` (or by
    /// its point, for `kind: power`). No key of the other map form may be given.
    fn validate_efficiency_map(&self) -> Result<(), ParamError> {
        use super::efficiency_map::{MapInterpolation, MapKind};
        let m = &self.motor;
        let map = &m.efficiency_map;
        // A key of the other map form, `set`, is refused rather than ignored.
        let given = |key: &str, set: bool| {
            if !set {
                return Ok(());
            }
            let kind = map.kind.name();
            Err(refuse(
                &format!("motor.efficiency_map.{key}"),
                ParamProblem::NotUsedByMapKind { kind },
            ))
        };
        if map.kind == MapKind::Power {
            given("speed_rpm", !map.speed_rpm.is_empty())?;
            given("torque_nm", !map.torque_nm.is_empty())?;
            return self.validate_power_map();
        }
        if map.kind != MapKind::None {
            given("power_w", !map.power_w.is_empty())?;
            given(
                "interpolation",
                map.interpolation != MapInterpolation::Linear,
            )?;
        }
        // (key, cells, required) for the motoring and the generating table.
        type Tables<'a> = [(&'static str, &'a Vec<f64>, bool); 2];
        let tables: Tables = match map.kind {
            MapKind::None | MapKind::Power => return Ok(()),
            MapKind::Efficiency => [
                ("eta", &map.eta, true),
                ("eta_generating", &map.eta_generating, false),
            ],
            MapKind::Loss => [
                ("loss_w", &map.loss_w, true),
                ("loss_generating_w", &map.loss_generating_w, false),
            ],
        };
        let envelope_top_nm = m.torque_curve_nm.iter().copied().fold(0.0, f64::max);
        Self::validate_map_axis(
            "motor.efficiency_map.speed_rpm",
            &map.speed_rpm,
            m.max_speed_rpm(),
            "the envelope's top speed (motor.torque_curve_rpm)",
        )?;
        Self::validate_map_axis(
            "motor.efficiency_map.torque_nm",
            &map.torque_nm,
            m.max_torque_nm.min(envelope_top_nm),
            "the most torque the envelope gives",
        )?;
        let (n_speed, n_torque) = (map.speed_rpm.len(), map.torque_nm.len());
        for (name, table, required) in tables {
            let key = format!("motor.efficiency_map.{name}");
            if table.is_empty() && !required {
                continue; // the motoring table serves both directions
            }
            if table.len() != n_speed * n_torque {
                return Err(refuse(
                    &key,
                    ParamProblem::MapCellCount {
                        got: table.len(),
                        speeds: n_speed,
                        torques: n_torque,
                    },
                ));
            }
            let bounds = catalog::bounds(&key);
            if let Some(k) = table.iter().position(|&x| !bounds.contains(x)) {
                return Err(refuse(
                    &format!("{key}[{}][{}]", k / n_torque, k % n_torque),
                    ParamProblem::MapCell {
                        bounds,
                        got: table[k],
                        speed_rpm: map.speed_rpm[k / n_torque],
                        torque_nm: map.torque_nm[k % n_torque],
                    },
                ));
            }
        }
        Ok(())
    }

    /// A `kind: power` map: its power axis covers the envelope's peak power, and `eta` (and
    /// `eta_generating`, if given) has one efficiency per point.
    fn validate_power_map(&self) -> Result<(), ParamError> {
        let m = &self.motor;
        let map = &m.efficiency_map;
        let axis_key = "motor.efficiency_map.power_w";
        Self::validate_map_axis(
            axis_key,
            &map.power_w,
            m.envelope_peak_power_w(),
            "the envelope's peak power (motor.torque_curve_*)",
        )?;
        for (name, table, required) in [
            ("eta", &map.eta, true),
            ("eta_generating", &map.eta_generating, false),
        ] {
            let key = format!("motor.efficiency_map.{name}");
            if table.is_empty() && !required {
                continue; // the motoring table serves both directions
            }
            if table.len() != map.power_w.len() {
                return Err(refuse(
                    &key,
                    ParamProblem::LengthMismatch {
                        got: table.len(),
                        other: axis_key,
                        expected: map.power_w.len(),
                    },
                ));
            }
            entries_in_bounds(&key, table)?;
        }
        Ok(())
    }

    fn validate_battery(&self) -> Result<(), ParamError> {
        let b = &self.battery;
        in_bounds("battery.cell_e0_v", b.cell_e0_v)?;
        in_bounds("battery.cell_r0_ohm", b.cell_r0_ohm)?;
        in_bounds("battery.cell_a_v", b.cell_a_v)?;
        in_bounds("battery.cell_b_per_ah", b.cell_b_per_ah)?;
        in_bounds("battery.cell_k_v_per_ah", b.cell_k_v_per_ah)?;
        in_bounds("battery.cell_capacity_ah", b.cell_capacity_ah)?;
        in_bounds("battery.cells_total", f64::from(b.cells_total))?;
        in_bounds("battery.cells_series", f64::from(b.cells_series))?;
        in_bounds("battery.cells_parallel", f64::from(b.cells_parallel))?;
        if u64::from(b.cells_series) * u64::from(b.cells_parallel) != u64::from(b.cells_total) {
            return Err(refuse(
                "battery.cells_total",
                ParamProblem::CellsDoNotDivide {
                    total: b.cells_total,
                    series: b.cells_series,
                    parallel: b.cells_parallel,
                },
            ));
        }
        in_bounds("battery.nominal_capacity_ah", b.nominal_capacity_ah)?;
        let pack_ah = f64::from(b.cells_parallel) * b.cell_capacity_ah;
        if (pack_ah - b.nominal_capacity_ah).abs() > 1e-6 * b.nominal_capacity_ah {
            return Err(refuse(
                "battery.nominal_capacity_ah",
                ParamProblem::CapacityMismatch {
                    got: b.nominal_capacity_ah,
                    parallel: b.cells_parallel,
                    cell_ah: b.cell_capacity_ah,
                    pack_ah,
                },
            ));
        }
        in_bounds("battery.nominal_voltage_v", b.nominal_voltage_v)?;
        // A cell's nominal voltage lies between its constant voltage and its full-charge voltage;
        // allow 20 % either side for datasheet rounding.
        let per_cell_v = b.nominal_voltage_v / f64::from(b.cells_series);
        let (low_v, high_v) = (0.8 * b.cell_e0_v, 1.2 * (b.cell_e0_v + b.cell_a_v));
        if !(low_v..=high_v).contains(&per_cell_v) {
            return Err(refuse(
                "battery.nominal_voltage_v",
                ParamProblem::NominalVoltage {
                    got: b.nominal_voltage_v,
                    series: b.cells_series,
                    per_cell_v,
                    low_v,
                    high_v,
                },
            ));
        }
        in_bounds("battery.usable_fraction", b.usable_fraction)?;
        in_bounds("battery.current_filter_tau_s", b.current_filter_tau_s)?;
        in_bounds("battery.soc_initial", b.soc_initial)?;
        in_bounds("battery.soc_min", b.soc_min)?;
        in_bounds("battery.soc_max", b.soc_max)?;
        if b.soc_min >= b.soc_max {
            return Err(refuse(
                "battery.soc_min",
                ParamProblem::SocMinNotBelowMax {
                    got: b.soc_min,
                    max: b.soc_max,
                },
            ));
        }
        self.validate_ecm()?;
        self.validate_temperature()
    }

    /// The thermal model and the temperature effects. The second parameter set is checked
    /// whether or not the effects are on (a value a file gives is a value it means), its
    /// consequences (`E0` and `Q` linear in temperature) only when they are.
    fn validate_temperature(&self) -> Result<(), ParamError> {
        let b = &self.battery;
        if let Some(t) = b.temperature_initial_c {
            in_bounds("battery.temperature_initial_c", t)?;
        }
        let t = &b.thermal;
        in_bounds(
            "battery.thermal.cell_thermal_resistance_k_per_w",
            t.cell_thermal_resistance_k_per_w,
        )?;
        in_bounds("battery.thermal.time_constant_s", t.time_constant_s)?;
        validate_climate_control("battery.thermal.conditioning", &t.conditioning)?;
        if t.conditioning.model == ControlModel::Active && t.model != thermal::ThermalModel::Lumped
        {
            return Err(refuse(
                "battery.thermal.model",
                ParamProblem::NeedsModel {
                    needs: "lumped",
                    by: "battery.thermal.conditioning.model: active",
                },
            ));
        }
        let e = &b.temperature_effects;
        in_bounds(
            "battery.temperature_effects.nominal_ambient_c",
            e.nominal_ambient_c,
        )?;
        in_bounds(
            "battery.temperature_effects.second_ambient_c",
            e.second_ambient_c,
        )?;
        in_bounds("battery.temperature_effects.cell_e0_v", e.cell_e0_v)?;
        in_bounds(
            "battery.temperature_effects.cell_k_v_per_ah",
            e.cell_k_v_per_ah,
        )?;
        in_bounds("battery.temperature_effects.cell_r0_ohm", e.cell_r0_ohm)?;
        in_bounds(
            "battery.temperature_effects.cell_capacity_ah",
            e.cell_capacity_ah,
        )?;
        self.validate_derating()?;
        if e.model == EffectsModel::None {
            return Ok(());
        }
        if b.model != super::ecm::BatteryModel::Generic {
            return Err(refuse(
                "battery.temperature_effects.model",
                ParamProblem::EffectsNeedGenericCell,
            ));
        }
        if e.second_ambient_c == e.nominal_ambient_c {
            return Err(refuse(
                "battery.temperature_effects.second_ambient_c",
                ParamProblem::SameAmbient {
                    got: e.nominal_ambient_c,
                },
            ));
        }
        // K and R0 are Arrhenius in T: positive at both ambients, positive at every T. E0 and
        // Q are linear: positive at both ends of the range, positive in between.
        let (low_c, high_c) = thermal::TEMPERATURE_RANGE_C;
        let linear = [
            ("cell_e0_v", b.cell_e0_v, e.cell_e0_v),
            ("cell_capacity_ah", b.cell_capacity_ah, e.cell_capacity_ah),
        ];
        for (what, at_nominal, at_second) in linear {
            let slope = (at_second - at_nominal) / (e.second_ambient_c - e.nominal_ambient_c);
            for at_c in [low_c, high_c] {
                let value = at_nominal + slope * (at_c - e.nominal_ambient_c);
                if value <= 0.0 {
                    return Err(refuse(
                        &format!("battery.temperature_effects.{what}"),
                        ParamProblem::NonPositiveAtTemperature {
                            what,
                            value,
                            at_c,
                            low_c,
                            high_c,
                        },
                    ));
                }
            }
        }
        Ok(())
    }

    /// The derating window: each temperature in range; when on, each above the one before
    /// (the full-power window may be a single temperature).
    fn validate_derating(&self) -> Result<(), ParamError> {
        let d = &self.battery.derating;
        let window = [
            ("battery.derating.cold_zero_c", d.cold_zero_c),
            ("battery.derating.cold_full_c", d.cold_full_c),
            ("battery.derating.hot_full_c", d.hot_full_c),
            ("battery.derating.hot_zero_c", d.hot_zero_c),
        ];
        for (key, value) in window {
            in_bounds(key, value)?;
        }
        if d.model == thermal::DeratingModel::None {
            return Ok(());
        }
        for (i, pair) in window.windows(2).enumerate() {
            let ((below, bound), (key, got)) = (pair[0], pair[1]);
            // The full-power window's two ends may meet; the ramps need a width.
            let ok = if i == 1 { got >= bound } else { got > bound };
            if !ok {
                return Err(refuse(key, ParamProblem::NotAbove { below, bound, got }));
            }
        }
        Ok(())
    }

    /// The equivalent-circuit cell, when it is selected.
    fn validate_ecm(&self) -> Result<(), ParamError> {
        let b = &self.battery;
        if b.model != super::ecm::BatteryModel::Ecm {
            return Ok(());
        }
        let e = &b.ecm;
        let (soc, ocv) = (&e.ocv_soc, &e.ocv_v);
        if soc.len() < MIN_TABLE_POINTS {
            return Err(too_few_points("battery.ecm.ocv_soc"));
        }
        if ocv.len() != soc.len() {
            return Err(refuse(
                "battery.ecm.ocv_v",
                ParamProblem::LengthMismatch {
                    got: ocv.len(),
                    other: "battery.ecm.ocv_soc",
                    expected: soc.len(),
                },
            ));
        }
        for (i, (&s, &v)) in soc.iter().zip(ocv).enumerate() {
            in_bounds(&format!("battery.ecm.ocv_soc[{i}]"), s)?;
            in_bounds(&format!("battery.ecm.ocv_v[{i}]"), v)?;
        }
        if soc[0] != 0.0 || soc[soc.len() - 1] != 1.0 {
            return Err(refuse(
                "battery.ecm.ocv_soc",
                ParamProblem::OcvSocSpan {
                    first: soc[0],
                    last: soc[soc.len() - 1],
                },
            ));
        }
        if let Some(i) = soc.windows(2).position(|p| p[1] <= p[0]) {
            return Err(refuse(
                &format!("battery.ecm.ocv_soc[{}]", i + 1),
                ParamProblem::NotIncreasing {
                    got: soc[i + 1],
                    previous: soc[i],
                },
            ));
        }
        if let Some(i) = ocv.windows(2).position(|p| p[1] < p[0]) {
            return Err(refuse(
                &format!("battery.ecm.ocv_v[{}]", i + 1),
                ParamProblem::OcvFalls {
                    got: ocv[i + 1],
                    previous: ocv[i],
                },
            ));
        }
        in_bounds("battery.ecm.r0_ohm", e.r0_ohm)?;
        in_bounds("battery.ecm.r1_ohm", e.r1_ohm)?;
        in_bounds("battery.ecm.tau1_s", e.tau1_s)?;
        in_bounds("battery.ecm.r2_ohm", e.r2_ohm)?;
        in_bounds("battery.ecm.tau2_s", e.tau2_s)?;
        Ok(())
    }

    /// Forces of a full accelerator and a full brake, which scale the driver's demand.
    pub fn pedal_scales(&self) -> PedalScales {
        PedalScales {
            full_accelerator_force_n: transmission::tractive_force_n(
                &self.vehicle,
                self.motor.max_torque_nm,
            ),
            full_brake_force_n: self.vehicle.max_brake_force_n(),
            effective_mass_kg: self.vehicle.effective_mass_kg(),
        }
    }
}
