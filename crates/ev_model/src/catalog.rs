//! The parameter catalog: every model key with its unit, the values it takes and a one-line
//! description, declared once. [`Params::validate`](crate::model::Params::validate) refuses a
//! value outside a key's [`Bounds`]; tools that describe the parameters to someone else (`ros2
//! param describe`, an FMU's modelDescription.xml, the Python `Params.describe`) show the same
//! row. The keys are those of [`config::flatten`](crate::config::flatten); a list key
//! (`motor.torque_curve_rpm`) describes, and bounds, each of its entries.

use std::fmt;

/// One model key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterInfo {
    /// Dotted key, as in a parameter file.
    pub key: &'static str,
    /// Unit in Modelica's notation (`N.m`, `kg/m3`, `1/(A.h)`); `None` for a plain number.
    pub unit: Option<&'static str>,
    pub description: &'static str,
    /// The values a text key takes (`battery.model`); empty for numbers.
    pub choices: &'static [&'static str],
    /// The values a number (or each entry of a list) takes on its own; rules between keys (cells
    /// that divide, `soc_min < soc_max`, increasing tables) come on top. Unbounded for text keys.
    pub bounds: Bounds,
}

/// The lower end of a key's [`Bounds`]. Every bound also refuses a value that is not finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Low {
    /// Any finite number.
    Finite,
    /// `> 0`.
    Positive,
    /// `>= 0`.
    NonNegative,
    /// `>= min`.
    AtLeast(f64),
}

/// The upper end of a key's [`Bounds`]: the finite ones lie far beyond any road vehicle, to keep
/// the arithmetic finite, not the design conventional.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum High {
    Unbounded,
    /// `<= max`.
    AtMost(f64),
    /// `< max`.
    Below(f64),
}

/// The values one number takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bounds {
    /// An efficiency: in (0, 1].
    Efficiency,
    /// A share or a state of charge: in [0, 1].
    Fraction,
    Interval(Low, High),
}

impl Bounds {
    pub const FINITE: Bounds = Bounds::Interval(Low::Finite, High::Unbounded);
    pub const POSITIVE: Bounds = Bounds::Interval(Low::Positive, High::Unbounded);
    pub const EFFICIENCY: Bounds = Bounds::Efficiency;
    pub const FRACTION: Bounds = Bounds::Fraction;
    /// A count (cells): a whole number from 1 to what the parameter's `u32` holds.
    pub const COUNT: Bounds = Bounds::Interval(Low::AtLeast(1.0), High::AtMost(u32::MAX as f64));

    pub const fn positive_to(max: f64) -> Bounds {
        Bounds::Interval(Low::Positive, High::AtMost(max))
    }
    pub const fn non_negative_to(max: f64) -> Bounds {
        Bounds::Interval(Low::NonNegative, High::AtMost(max))
    }
    pub const fn between(min: f64, max: f64) -> Bounds {
        Bounds::Interval(Low::AtLeast(min), High::AtMost(max))
    }

    /// The two ends as `(low, high)`, each `(value, open)`: `-inf`/`inf` where unbounded.
    pub fn ends(self) -> ((f64, bool), (f64, bool)) {
        match self {
            Bounds::Efficiency => ((0.0, true), (1.0, false)),
            Bounds::Fraction => ((0.0, false), (1.0, false)),
            Bounds::Interval(low, high) => {
                let low = match low {
                    Low::Finite => (f64::NEG_INFINITY, true),
                    Low::Positive => (0.0, true),
                    Low::NonNegative => (0.0, false),
                    Low::AtLeast(min) => (min, false),
                };
                let high = match high {
                    High::Unbounded => (f64::INFINITY, true),
                    High::AtMost(max) => (max, false),
                    High::Below(max) => (max, true),
                };
                (low, high)
            }
        }
    }

    /// Is `x` (finite) within the bounds?
    pub fn contains(self, x: f64) -> bool {
        let ((low, low_open), (high, high_open)) = self.ends();
        let above = if low_open { x > low } else { x >= low };
        let below = if high_open { x < high } else { x <= high };
        x.is_finite() && above && below
    }

    /// The rule in words (`in (0, 1]`, `> 0`, `in [0, 1e9]`), for refusals and descriptions.
    pub fn rule(self) -> String {
        let ((low, low_open), (high, high_open)) = self.ends();
        let (low, high) = (short(low), short(high));
        match (!low.contains("inf"), !high.contains("inf")) {
            (false, false) => "finite".to_string(),
            (true, false) => format!("{} {low}", if low_open { ">" } else { ">=" }),
            (false, true) => format!("{} {high}", if high_open { "<" } else { "<=" }),
            (true, true) => format!(
                "in {}{low}, {high}{}",
                if low_open { "(" } else { "[" },
                if high_open { ")" } else { "]" }
            ),
        }
    }
}

/// A bound as text, in powers of ten where that is shorter (`1e9`, not `1000000000`).
fn short(x: f64) -> String {
    let (plain, exponent) = (x.to_string(), format!("{x:e}"));
    if exponent.len() < plain.len() {
        exponent
    } else {
        plain
    }
}

/// What a refusal says: "must be in (0, 1]", "an efficiency must be in (0, 1]".
impl fmt::Display for Bounds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Bounds::Efficiency => write!(f, "an efficiency must be {}", self.rule()),
            _ => write!(f, "must be {}", self.rule()),
        }
    }
}

const fn number(
    key: &'static str,
    bounds: Bounds,
    unit: Option<&'static str>,
    description: &'static str,
) -> ParameterInfo {
    ParameterInfo {
        key,
        unit,
        description,
        choices: &[],
        bounds,
    }
}

const fn choice(
    key: &'static str,
    choices: &'static [&'static str],
    description: &'static str,
) -> ParameterInfo {
    ParameterInfo {
        key,
        unit: None,
        description,
        choices,
        bounds: Bounds::FINITE,
    }
}

/// The temperatures the model takes, from any key (docs/model.md, "Battery temperature").
const TEMPERATURE: Bounds = Bounds::between(
    crate::model::thermal::TEMPERATURE_RANGE_C.0,
    crate::model::thermal::TEMPERATURE_RANGE_C.1,
);

/// Keys a parameter file may leave out and the default tree does not hold (their absence
/// means something: the initial temperature is then the ambient).
pub const ABSENT_BY_DEFAULT: &[&str] = &[
    "battery.temperature_initial_c",
    "cabin.temperature_initial_c",
];

/// The rows of one climate control under the key prefix `$prefix` (docs/model.md, "Cabin and
/// climate control"): the cabin's HVAC and the pack's conditioning take the same keys.
macro_rules! climate_control_rows {
    ($prefix:literal, $what:literal) => {
        [
            choice(
                concat!($prefix, ".model"),
                &["none", "active"],
                concat!(
                    $what,
                    ": none, or active (heats below, cools above the window)"
                ),
            ),
            number(
                concat!($prefix, ".set_point_c"),
                TEMPERATURE,
                Some("degC"),
                concat!($what, ": the temperature it holds"),
            ),
            number(
                concat!($prefix, ".deadband_k"),
                Bounds::non_negative_to(100.0),
                Some("K"),
                concat!($what, ": idle within this of the set point"),
            ),
            number(
                concat!($prefix, ".proportional_gain_w_per_k"),
                Bounds::non_negative_to(1e6),
                Some("W/K"),
                concat!($what, ": heat per kelvin from the set point"),
            ),
            number(
                concat!($prefix, ".integral_gain_w_per_k_s"),
                Bounds::non_negative_to(1e6),
                Some("W/(K.s)"),
                concat!($what, ": integral term's growth per kelvin and second"),
            ),
            number(
                concat!($prefix, ".integral_max_w"),
                Bounds::non_negative_to(1e7),
                Some("W"),
                concat!($what, ": most heat the integral term holds"),
            ),
            number(
                concat!($prefix, ".max_thermal_power_w"),
                Bounds::non_negative_to(1e7),
                Some("W"),
                concat!($what, ": most heat it moves, heating or cooling"),
            ),
            number(
                concat!($prefix, ".max_electrical_power_w"),
                Bounds::non_negative_to(1e7),
                Some("W"),
                concat!($what, ": most electrical power it draws from the pack"),
            ),
            choice(
                concat!($prefix, ".heating"),
                &["resistive", "heat_pump"],
                concat!(
                    $what,
                    ": heats with a resistive heater (COP 1) or a heat pump"
                ),
            ),
            number(
                concat!($prefix, ".heating_cop"),
                Bounds::positive_to(100.0),
                None,
                concat!($what, ": heat per electrical watt of the heat pump"),
            ),
            number(
                concat!($prefix, ".cooling_cop"),
                Bounds::positive_to(100.0),
                None,
                concat!($what, ": heat removed per electrical watt when cooling"),
            ),
        ]
    };
}

/// `parts` one after the other, `N` rows in all.
const fn joined<const N: usize>(parts: &[&[ParameterInfo]]) -> [ParameterInfo; N] {
    let mut out = [parts[0][0]; N];
    let (mut part, mut n) = (0, 0);
    while part < parts.len() {
        let mut i = 0;
        while i < parts[part].len() {
            out[n] = parts[part][i];
            (i, n) = (i + 1, n + 1);
        }
        part += 1;
    }
    assert!(n == N, "N is the rows' count");
    out
}

const CONDITIONING: [ParameterInfo; 11] =
    climate_control_rows!("battery.thermal.conditioning", "Pack conditioning");

const CABIN: &[ParameterInfo] = &[
    choice(
        "cabin.model",
        &["none", "lumped"],
        "Cabin: none (an open vehicle) or lumped (one heat capacity behind a conductance)",
    ),
    number(
        "cabin.heat_capacity_j_per_k",
        Bounds::positive_to(1e9),
        Some("J/K"),
        "Cabin: heat capacity of its air and interior",
    ),
    number(
        "cabin.conductance_w_per_k",
        Bounds::positive_to(1e6),
        Some("W/K"),
        "Cabin: thermal conductance to the ambient",
    ),
    number(
        "cabin.solar_load_w",
        Bounds::non_negative_to(1e6),
        Some("W"),
        "Cabin: sun absorbed, held over the run",
    ),
    number(
        "cabin.temperature_initial_c",
        TEMPERATURE,
        Some("degC"),
        "Cabin temperature at the start (absent: the ambient)",
    ),
];

const HVAC: [ParameterInfo; 11] = climate_control_rows!("cabin.hvac", "Cabin HVAC");

const PARTS: &[&[ParameterInfo]] = &[
    MODEL_BEFORE_CONDITIONING,
    &CONDITIONING,
    MODEL_AFTER_CONDITIONING,
    CABIN,
    &HVAC,
];

const PARAMETER_COUNT: usize = {
    let (mut part, mut n) = (0, 0);
    while part < PARTS.len() {
        n += PARTS[part].len();
        part += 1;
    }
    n
};

/// Every model key, in parameter-file order.
pub const PARAMETERS: &[ParameterInfo] = &joined::<PARAMETER_COUNT>(PARTS);

/// The keys up to the pack's lumped thermal model.
const MODEL_BEFORE_CONDITIONING: &[ParameterInfo] = &[
    number(
        "vehicle.mass_kg",
        Bounds::positive_to(1e6),
        Some("kg"),
        "Vehicle mass with driver",
    ),
    number(
        "vehicle.frontal_area_m2",
        Bounds::positive_to(100.0),
        Some("m2"),
        "Frontal area",
    ),
    number(
        "vehicle.drag_coefficient",
        Bounds::non_negative_to(10.0),
        None,
        "Aerodynamic drag coefficient C_d",
    ),
    number(
        "vehicle.air_density_kg_m3",
        Bounds::positive_to(10.0),
        Some("kg/m3"),
        "Air density",
    ),
    number(
        "vehicle.rotary_inertia_factor",
        Bounds::between(1.0, 10.0),
        None,
        "Rotating masses as a factor on the translating mass (delta >= 1)",
    ),
    number(
        "vehicle.wheel_radius_m",
        Bounds::between(0.01, 10.0),
        Some("m"),
        "Wheel rolling radius",
    ),
    number(
        "vehicle.gear_ratio",
        Bounds::positive_to(1000.0),
        None,
        "Single reduction ratio, motor to wheel",
    ),
    number(
        "vehicle.transmission_efficiency",
        Bounds::EFFICIENCY,
        None,
        "Transmission efficiency eta_T",
    ),
    number(
        "vehicle.adhesion_coefficient",
        Bounds::positive_to(5.0),
        None,
        "Tyre-road adhesion coefficient phi: sets the most braking force",
    ),
    number(
        "vehicle.rolling_resistance_c0",
        Bounds::non_negative_to(1.0),
        None,
        "Rolling resistance C_rr = c0 (1 + v / speed_ref)",
    ),
    number(
        "vehicle.rolling_resistance_speed_ref_kmh",
        Bounds::POSITIVE,
        Some("km/h"),
        "Speed scale of the rolling resistance's rise with speed",
    ),
    number(
        "road.grade_deg",
        Bounds::Interval(Low::AtLeast(-45.0), High::Below(45.0)),
        Some("deg"),
        "Constant road grade, positive uphill (a cycle's grade adds to it)",
    ),
    number(
        "environment.ambient_temperature_c",
        TEMPERATURE,
        Some("degC"),
        "Ambient air temperature around the pack",
    ),
    number(
        "motor.max_torque_nm",
        Bounds::positive_to(1e6),
        Some("N.m"),
        "Torque of a full accelerator and the regen torque ceiling",
    ),
    number(
        "motor.efficiency",
        Bounds::EFFICIENCY,
        None,
        "Constant motor efficiency eta_M (without an efficiency map)",
    ),
    number(
        "motor.inverter_efficiency",
        Bounds::EFFICIENCY,
        None,
        "Constant inverter efficiency eta_I (without an efficiency map)",
    ),
    number(
        "motor.torque_curve_rpm",
        Bounds::non_negative_to(1e6),
        Some("rpm"),
        "Torque envelope: speeds, strictly increasing (no torque above the last)",
    ),
    number(
        "motor.torque_curve_nm",
        Bounds::non_negative_to(1e6),
        Some("N.m"),
        "Torque envelope: most shaft torque at each speed",
    ),
    choice(
        "motor.efficiency_map.kind",
        &["none", "efficiency", "loss", "power"],
        "Motor + inverter map: none (constant efficiencies), efficiency or loss cells over speed \
         x torque, or efficiency over shaft power",
    ),
    number(
        "motor.efficiency_map.speed_rpm",
        Bounds::FINITE,
        Some("rpm"),
        "Efficiency map: speed axis, from 0",
    ),
    number(
        "motor.efficiency_map.torque_nm",
        Bounds::FINITE,
        Some("N.m"),
        "Efficiency map: torque axis, from 0",
    ),
    number(
        "motor.efficiency_map.eta",
        Bounds::EFFICIENCY,
        None,
        "Efficiency map: drive efficiency (kind efficiency: row-major, one row per speed; kind \
         power: one per power point)",
    ),
    number(
        "motor.efficiency_map.eta_generating",
        Bounds::EFFICIENCY,
        None,
        "Efficiency map (kind efficiency or power): generating efficiency; empty: eta serves both",
    ),
    number(
        "motor.efficiency_map.loss_w",
        Bounds::non_negative_to(1e9),
        Some("W"),
        "Efficiency map (kind loss): drive loss, row-major, one row per speed",
    ),
    number(
        "motor.efficiency_map.loss_generating_w",
        Bounds::non_negative_to(1e9),
        Some("W"),
        "Efficiency map (kind loss): generating loss; empty: loss_w serves both",
    ),
    number(
        "motor.efficiency_map.power_w",
        Bounds::FINITE,
        Some("W"),
        "Efficiency map (kind power): shaft power axis, from 0 to the envelope's peak power",
    ),
    choice(
        "motor.efficiency_map.interpolation",
        &["linear", "step"],
        "Efficiency map (kind power): linear between points, or step (each point's value up to \
         the next)",
    ),
    number(
        "brakes.max_regen_power_w",
        Bounds::non_negative_to(1e9),
        Some("W"),
        "Most power the motor absorbs at its shaft while braking",
    ),
    number(
        "auxiliary.power_w",
        Bounds::non_negative_to(1e7),
        Some("W"),
        "Constant auxiliary load on the pack",
    ),
    number(
        "battery.cell_e0_v",
        Bounds::positive_to(100.0),
        Some("V"),
        "Cell constant voltage E0",
    ),
    number(
        "battery.cell_r0_ohm",
        Bounds::positive_to(100.0),
        Some("Ohm"),
        "Cell internal resistance R0",
    ),
    number(
        "battery.cell_a_v",
        Bounds::non_negative_to(100.0),
        Some("V"),
        "Cell exponential-zone amplitude A",
    ),
    number(
        "battery.cell_b_per_ah",
        Bounds::non_negative_to(1e6),
        Some("1/(A.h)"),
        "Cell exponential-zone inverse time constant B",
    ),
    number(
        "battery.cell_k_v_per_ah",
        Bounds::non_negative_to(100.0),
        Some("V/(A.h)"),
        "Cell polarization constant K",
    ),
    number(
        "battery.cell_capacity_ah",
        Bounds::positive_to(1e6),
        Some("A.h"),
        "Cell capacity Q",
    ),
    number(
        "battery.cells_total",
        Bounds::COUNT,
        None,
        "Cells in the pack",
    ),
    number(
        "battery.cells_series",
        Bounds::COUNT,
        None,
        "Cells in series",
    ),
    number(
        "battery.cells_parallel",
        Bounds::COUNT,
        None,
        "Strings in parallel",
    ),
    number(
        "battery.nominal_voltage_v",
        Bounds::POSITIVE,
        Some("V"),
        "Pack nominal voltage",
    ),
    number(
        "battery.nominal_capacity_ah",
        Bounds::POSITIVE,
        Some("A.h"),
        "Pack nominal capacity",
    ),
    number(
        "battery.usable_fraction",
        Bounds::EFFICIENCY,
        None,
        "Share of the nominal energy the range estimate counts as usable",
    ),
    number(
        "battery.current_filter_tau_s",
        Bounds::positive_to(1e6),
        Some("s"),
        "Time constant of the filtered current i* (battery response time)",
    ),
    number(
        "battery.soc_initial",
        Bounds::FRACTION,
        None,
        "State of charge at the start",
    ),
    number(
        "battery.soc_min",
        Bounds::FRACTION,
        None,
        "At or below this state of charge traction is cut (battery empty)",
    ),
    number(
        "battery.soc_max",
        Bounds::FRACTION,
        None,
        "At or above this state of charge regen is cut (battery full)",
    ),
    choice(
        "battery.model",
        &["generic", "ecm"],
        "Cell model: generic (the paper's) or ecm (equivalent circuit)",
    ),
    number(
        "battery.ecm.ocv_soc",
        Bounds::FRACTION,
        None,
        "Equivalent circuit: state-of-charge breakpoints, 0 to 1",
    ),
    number(
        "battery.ecm.ocv_v",
        Bounds::positive_to(1e3),
        Some("V"),
        "Equivalent circuit: open-circuit cell voltage at each breakpoint",
    ),
    number(
        "battery.ecm.r0_ohm",
        Bounds::positive_to(1e3),
        Some("Ohm"),
        "Equivalent circuit: series resistance",
    ),
    number(
        "battery.ecm.r1_ohm",
        Bounds::non_negative_to(1e3),
        Some("Ohm"),
        "Equivalent circuit: first RC branch resistance",
    ),
    number(
        "battery.ecm.tau1_s",
        Bounds::positive_to(1e9),
        Some("s"),
        "Equivalent circuit: first RC branch time constant",
    ),
    number(
        "battery.ecm.r2_ohm",
        Bounds::non_negative_to(1e3),
        Some("Ohm"),
        "Equivalent circuit: second RC branch resistance (0: one branch)",
    ),
    number(
        "battery.ecm.tau2_s",
        Bounds::positive_to(1e9),
        Some("s"),
        "Equivalent circuit: second RC branch time constant",
    ),
    number(
        "battery.temperature_initial_c",
        TEMPERATURE,
        Some("degC"),
        "Cell temperature at the start (absent: the ambient)",
    ),
    choice(
        "battery.thermal.model",
        &["none", "lumped"],
        "Pack thermal model: none (cells stay at their initial temperature) or lumped",
    ),
    number(
        "battery.thermal.cell_thermal_resistance_k_per_w",
        Bounds::positive_to(1e6),
        Some("K/W"),
        "Lumped thermal model: thermal resistance, one cell to the ambient",
    ),
    number(
        "battery.thermal.time_constant_s",
        Bounds::positive_to(1e9),
        Some("s"),
        "Lumped thermal model: thermal time constant (resistance x heat capacity)",
    ),
];

/// The keys after the pack's conditioning, to the driver's.
const MODEL_AFTER_CONDITIONING: &[ParameterInfo] = &[
    choice(
        "battery.temperature_effects.model",
        &["none", "arrhenius"],
        "Generic cell's temperature effects: none, or arrhenius from a second parameter set",
    ),
    number(
        "battery.temperature_effects.nominal_ambient_c",
        TEMPERATURE,
        Some("degC"),
        "Temperature effects: ambient at which battery.cell_* hold",
    ),
    number(
        "battery.temperature_effects.second_ambient_c",
        TEMPERATURE,
        Some("degC"),
        "Temperature effects: the second ambient, where the values below hold",
    ),
    number(
        "battery.temperature_effects.cell_e0_v",
        Bounds::positive_to(1e3),
        Some("V"),
        "Temperature effects: E0 at the second ambient",
    ),
    number(
        "battery.temperature_effects.cell_k_v_per_ah",
        Bounds::positive_to(1e3),
        Some("V/(A.h)"),
        "Temperature effects: K at the second ambient",
    ),
    number(
        "battery.temperature_effects.cell_r0_ohm",
        Bounds::positive_to(1e3),
        Some("Ohm"),
        "Temperature effects: R0 at the second ambient",
    ),
    number(
        "battery.temperature_effects.cell_capacity_ah",
        Bounds::positive_to(1e6),
        Some("A.h"),
        "Temperature effects: Q at an ambient of the second ambient",
    ),
    choice(
        "battery.derating.model",
        &["none", "window"],
        "Pack power limit by cell temperature: none, or window (full inside, none at its ends)",
    ),
    number(
        "battery.derating.cold_zero_c",
        TEMPERATURE,
        Some("degC"),
        "Derating: no discharge power at or below this cell temperature",
    ),
    number(
        "battery.derating.cold_full_c",
        TEMPERATURE,
        Some("degC"),
        "Derating: full discharge power from this cell temperature",
    ),
    number(
        "battery.derating.hot_full_c",
        TEMPERATURE,
        Some("degC"),
        "Derating: full discharge power up to this cell temperature",
    ),
    number(
        "battery.derating.hot_zero_c",
        TEMPERATURE,
        Some("degC"),
        "Derating: no discharge power at or above this cell temperature",
    ),
    number(
        "driver.kp",
        Bounds::non_negative_to(1e3),
        Some("1/s"),
        "Driver: demanded acceleration per m/s of speed error",
    ),
    number(
        "driver.kd",
        Bounds::non_negative_to(1e3),
        None,
        "Driver: demanded acceleration per m/s2 of speed-error rate",
    ),
    number(
        "driver.feedforward_gain",
        Bounds::non_negative_to(10.0),
        None,
        "Driver: gain on the reference acceleration",
    ),
    number(
        "driver.derivative_filter_tau_s",
        Bounds::positive_to(1e3),
        Some("s"),
        "Driver: time constant of the error-rate filter",
    ),
];

/// The catalog entry of a dotted key (an entry's index, `[3]`, ignored).
pub fn info(key: &str) -> Option<&'static ParameterInfo> {
    let key = key.split('[').next().unwrap_or(key);
    PARAMETERS.iter().find(|p| p.key == key)
}

/// The bounds of a key of the catalog (an entry's index ignored), for the model's own checks.
///
/// # Panics
/// When `key` is not in the catalog: a key the model checks is one it declares.
pub fn bounds(key: &str) -> Bounds {
    info(key)
        .unwrap_or_else(|| panic!("{key} is in the parameter catalog"))
        .bounds
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{self, ConfigProblem};
    use crate::model::{ParamProblem, Params};
    use serde_yaml::Value;

    fn safari() -> Params {
        config::load(None, "vehicle_plant", &[]).expect("safari loads")
    }

    #[test]
    fn every_flattened_key_has_exactly_one_catalog_entry_in_file_order() {
        let keys: Vec<String> = config::flatten(&safari())
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        let catalog: Vec<&str> = PARAMETERS
            .iter()
            .map(|p| p.key)
            .filter(|k| !ABSENT_BY_DEFAULT.contains(k))
            .collect();
        assert_eq!(keys, catalog);
    }

    #[test]
    fn a_unit_is_the_one_its_key_names() {
        // The key's unit suffix (README "Parameters": units in every name) and the catalog agree.
        let suffixes = [
            ("_kg", "kg"),
            ("_m2", "m2"),
            ("_kg_m3", "kg/m3"),
            ("_m", "m"),
            ("_kmh", "km/h"),
            ("_deg", "deg"),
            ("_nm", "N.m"),
            ("_rpm", "rpm"),
            ("_w", "W"),
            ("_v", "V"),
            ("_ohm", "Ohm"),
            ("_per_ah", "1/(A.h)"),
            ("_v_per_ah", "V/(A.h)"),
            ("_ah", "A.h"),
            ("_s", "s"),
            ("_c", "degC"),
            ("_k_per_w", "K/W"),
            ("_k", "K"),
            ("_w_per_k", "W/K"),
            ("_w_per_k_s", "W/(K.s)"),
            ("_j_per_k", "J/K"),
        ];
        for p in PARAMETERS {
            // The longest suffix that matches names the unit.
            let named = suffixes
                .iter()
                .filter(|(s, _)| p.key.ends_with(s))
                .max_by_key(|(s, _)| s.len())
                .map(|(_, u)| *u);
            match (named, p.unit) {
                (Some(n), Some(u)) => assert_eq!(n, u, "{}", p.key),
                (None, None) => {}
                (None, Some(u)) => assert_eq!((p.key, u), ("driver.kp", "1/s")),
                (Some(n), None) => panic!("{}: the key names {n}, the catalog no unit", p.key),
            }
        }
    }

    #[test]
    fn text_keys_list_the_values_their_parameter_file_accepts() {
        for p in PARAMETERS.iter().filter(|p| !p.choices.is_empty()) {
            for choice in p.choices {
                let set = format!("{}={choice}", p.key);
                let params = config::load(None, "vehicle_plant", &[set]);
                // `kind: efficiency` needs its tables: a refusal names the table, not the kind.
                if let Err(e) = params {
                    assert_ne!(e.key.as_deref(), Some(p.key), "{choice}: {e}");
                }
            }
            let bad = format!("{}=no_such_choice", p.key);
            let err = config::load(None, "vehicle_plant", &[bad]).unwrap_err();
            assert_eq!(err.key.as_deref(), Some(p.key), "{err}");
        }
    }

    /// The float next to `x`, up or down.
    fn next_to(x: f64, up: bool) -> f64 {
        if x == 0.0 {
            let tiny = f64::from_bits(1);
            return if up { tiny } else { -tiny };
        }
        let bits = x.to_bits();
        f64::from_bits(if (x > 0.0) == up { bits + 1 } else { bits - 1 })
    }

    /// The safari vehicle's parameter tree with what `key` needs switched on: the
    /// equivalent-circuit cell for `battery.ecm.*`, an efficiency or a loss map for the map's keys.
    fn tree_for(key: &str) -> Value {
        let mut tree = serde_yaml::to_value(safari()).expect("parameters serialize");
        let mut set = |k: &str, yaml: &str| {
            let value = serde_yaml::from_str(yaml).expect("test YAML");
            config::set_key(&mut tree, k, value).expect("a parameter path");
        };
        if key.starts_with("battery.ecm.") {
            set("battery.model", "ecm");
        }
        if ABSENT_BY_DEFAULT.contains(&key) {
            set(key, "25.0");
        }
        if key == "motor.efficiency_map.power_w" {
            // The safari envelope's peak is 30 kW.
            set("motor.efficiency_map.kind", "power");
            set("motor.efficiency_map.power_w", "[0.0, 10000.0, 40000.0]");
            set("motor.efficiency_map.eta", "[0.9, 0.9, 0.9]");
        } else if key.starts_with("motor.efficiency_map.") {
            set("motor.efficiency_map.speed_rpm", "[0.0, 6000.0]");
            set("motor.efficiency_map.torque_nm", "[0.0, 180.0]");
            if key.contains("loss") {
                set("motor.efficiency_map.kind", "loss");
                set(
                    "motor.efficiency_map.loss_w",
                    "[100.0, 200.0, 300.0, 400.0]",
                );
                set(
                    "motor.efficiency_map.loss_generating_w",
                    "[100.0, 200.0, 300.0, 400.0]",
                );
            } else {
                set("motor.efficiency_map.kind", "efficiency");
                set("motor.efficiency_map.eta", "[0.9, 0.9, 0.9, 0.9]");
                set(
                    "motor.efficiency_map.eta_generating",
                    "[0.9, 0.9, 0.9, 0.9]",
                );
            }
        }
        tree
    }

    /// Keys whose own bounds are wider than what the rules between keys leave (cells that
    /// divide, the pack's capacity and voltage from its cells, `soc_min < soc_max`): just inside
    /// their bounds, such a rule may refuse them, but not their bounds.
    const TIED: &[&str] = &[
        "battery.cell_e0_v",
        "battery.cell_capacity_ah",
        "battery.cells_total",
        "battery.cells_series",
        "battery.cells_parallel",
        "battery.nominal_voltage_v",
        "battery.nominal_capacity_ah",
        "battery.soc_min",
        "battery.soc_max",
    ];

    /// The tree for `key` with its value (or one entry of its list: the first for the low
    /// end, the last for the high end, a map's first cell) set to `x`; and the key a refusal names.
    fn with_value(key: &str, x: f64, high_end: bool) -> (Value, String) {
        let mut tree = tree_for(key);
        let current = config::value_at(&tree, key)
            .cloned()
            .expect("a catalog key is in the tree");
        let number = |x: f64| {
            if bounds(key) == Bounds::COUNT {
                Value::Number((x as u64).into())
            } else {
                Value::Number(x.into())
            }
        };
        let (value, named) = match current {
            Value::Sequence(mut items) => {
                let cells = key.starts_with("motor.efficiency_map.")
                    && !key.ends_with("_nm")
                    && !key.ends_with("_rpm")
                    && !key.ends_with(".power_w");
                let i = if high_end && !cells {
                    items.len() - 1
                } else {
                    0
                };
                items[i] = number(x);
                let named = if cells {
                    format!("{key}[0][0]")
                } else {
                    format!("{key}[{i}]")
                };
                (Value::Sequence(items), named)
            }
            _ => (number(x), key.to_string()),
        };
        config::set_key(&mut tree, key, value).expect("a parameter path");
        (tree, named)
    }

    fn refused_by_bounds(problem: &ConfigProblem) -> bool {
        matches!(
            problem,
            ConfigProblem::Param(
                ParamProblem::NotFinite { .. }
                    | ParamProblem::NotPositive { .. }
                    | ParamProblem::Negative { .. }
                    | ParamProblem::NotEfficiency { .. }
                    | ParamProblem::NotFraction { .. }
                    | ParamProblem::BelowMin { .. }
                    | ParamProblem::AboveMax { .. }
                    | ParamProblem::NotBelow { .. }
                    | ParamProblem::MapCell { .. }
            )
        )
    }

    #[test]
    fn every_bound_of_the_catalog_is_where_validation_starts_refusing() {
        let mut checked = 0;
        for p in PARAMETERS.iter().filter(|p| p.choices.is_empty()) {
            let ((low, low_open), (high, high_open)) = p.bounds.ends();
            let whole = p.bounds == Bounds::COUNT;
            // (inside, outside) of one end; `up` points out of the bounds.
            let end = |bound: f64, open: bool, up: bool| {
                let step = if up { 1.0 } else { -1.0 };
                let outward = if whole {
                    bound + step
                } else {
                    next_to(bound, up)
                };
                let inward = if whole { bound } else { next_to(bound, !up) };
                if open {
                    (inward, bound)
                } else {
                    (bound, outward)
                }
            };
            let mut ends = Vec::new();
            for (high_end, bound, open) in [(false, low, low_open), (true, high, high_open)] {
                if bound.is_finite() {
                    let (inside, outside) = end(bound, open, high_end);
                    ends.push((high_end, inside, outside));
                }
            }
            if ends.is_empty() {
                // Only finiteness: a NaN is refused.
                ends.push((false, f64::NAN, f64::NAN));
            }
            for (high_end, inside, outside) in ends {
                if !inside.is_nan() {
                    let (tree, named) = with_value(p.key, inside, high_end);
                    match config::params_from_tree(tree, "test") {
                        Ok(_) => {}
                        Err(e) => {
                            assert!(TIED.contains(&p.key), "{named} = {inside:?} is inside: {e}");
                            assert!(
                                !(e.key.as_deref() == Some(&named) && refused_by_bounds(&e.reason)),
                                "{named} = {inside:?} is inside its bounds: {e}"
                            );
                        }
                    }
                }
                let (tree, named) = with_value(p.key, outside, high_end);
                let e = config::params_from_tree(tree, "test").expect_err(&format!(
                    "{named} = {outside:?} is outside {}",
                    p.bounds.rule()
                ));
                assert_eq!(e.key.as_deref(), Some(named.as_str()), "{e}");
                checked += 1;
            }
        }
        assert!(checked > PARAMETERS.len(), "{checked} ends checked");
    }

    #[test]
    fn an_entry_of_a_list_is_described_by_its_list() {
        assert_eq!(
            info("motor.torque_curve_rpm[3]").map(|p| p.unit),
            Some(Some("rpm"))
        );
        assert!(info("vehicle.no_such_key").is_none());
    }
}
