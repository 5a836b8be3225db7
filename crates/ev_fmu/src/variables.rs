//! The FMU's variables, one table: inputs, outputs, the FMU's own parameters, then every model
//! key of the parameter set (each entry of a list key its own variable). A variable's value
//! reference is its index here; modelDescription.xml and the binary both build the table from
//! the same parameter set, so they agree.

use ev_model::catalog;
use ev_model::config;
use ev_model::model::Params;
use ev_model::signals::{self, SignalInfo};
use serde_yaml::Value;

/// Real inputs, in value-reference order (`Core::inputs` is indexed by these).
pub const INPUTS: &[Input] = &[
    input("accelerator", None, "Accelerator pedal, 0..1 (pedal mode)"),
    input("brake", None, "Brake pedal, 0..1 (pedal mode)"),
    input(
        "grade_rad",
        Some("rad"),
        "Road grade on top of road.grade_deg, positive uphill",
    ),
    input(
        "reference_speed_mps",
        Some("m/s"),
        "Speed the built-in driver follows (use_reference_speed = true)",
    ),
];
pub const INPUT_ACCELERATOR: usize = 0;
pub const INPUT_BRAKE: usize = 1;
pub const INPUT_GRADE: usize = 2;
pub const INPUT_REFERENCE: usize = 3;

/// A named input with its unit.
pub struct Input {
    pub name: &'static str,
    pub unit: Option<&'static str>,
    pub description: &'static str,
}

const fn input(name: &'static str, unit: Option<&'static str>, description: &'static str) -> Input {
    Input {
        name,
        unit,
        description,
    }
}

/// The outputs: the FMU's signals of the catalog, Reals then Booleans, each a variable whose
/// role holds its row in [`signals::SIGNALS`]. The values are those of `ev_plant simulate --csv`
/// for the same step (README "FMU (FMI 2.0 Co-Simulation)").
fn outputs() -> impl Iterator<Item = (usize, &'static SignalInfo)> {
    let fmu = || {
        signals::SIGNALS
            .iter()
            .enumerate()
            .filter(|(_, s)| s.in_fmu())
    };
    fmu()
        .filter(|(_, s)| !s.is_flag())
        .chain(fmu().filter(|(_, s)| s.is_flag()))
}

/// The FMU's own fixed parameters.
pub const STEP_NAME: &str = "dt_s";
pub const STEP_DESCRIPTION: &str =
    "Internal fixed step; every communication step must be a whole multiple of it";
pub const DEFAULT_STEP_S: f64 = 0.01;
pub const MODE_NAME: &str = "use_reference_speed";
pub const MODE_DESCRIPTION: &str =
    "true: the built-in driver follows reference_speed_mps; false: the pedal inputs drive";

/// How a model key is typed in FMI.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    Real,
    Integer,
    /// A text key, as FMI enumeration values `1..=choices.len()`.
    Choice(&'static [&'static str]),
}

/// What a variable is.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    Input(usize),
    /// A Real output: its row in [`signals::SIGNALS`].
    Output(usize),
    /// A Boolean output: its row in [`signals::SIGNALS`].
    Flag(usize),
    Step,
    ReferenceMode,
    Model {
        key: String,
        /// Entry of a list key.
        index: Option<usize>,
        kind: ModelKind,
        tunable: bool,
    },
}

/// One variable of the FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    pub name: String,
    pub description: String,
    pub unit: Option<&'static str>,
    pub role: Role,
    /// The start value of a parameter or input, as the parameter set has it.
    pub start: Value,
}

impl Variable {
    /// FMI's type element name.
    pub fn type_name(&self) -> &'static str {
        match &self.role {
            Role::Flag(_) | Role::ReferenceMode => "Boolean",
            Role::Model {
                kind: ModelKind::Integer,
                ..
            } => "Integer",
            Role::Model {
                kind: ModelKind::Choice(_),
                ..
            } => "Enumeration",
            _ => "Real",
        }
    }
}

/// Keys that can change while the FMU runs: every number but the pack's cell counts (three keys
/// that only change together), the text keys, and the initial SOC (read once, at the start).
fn tunable(key: &str, kind: ModelKind) -> bool {
    kind == ModelKind::Real && key != "battery.soc_initial"
}

fn model_kind(key: &str, value: &Value) -> ModelKind {
    match value {
        Value::String(_) => ModelKind::Choice(catalog::info(key).map_or(&[], |p| p.choices)),
        Value::Number(n) if n.is_i64() || n.is_u64() => ModelKind::Integer,
        _ => ModelKind::Real,
    }
}

/// The variable table of a parameter set.
pub fn variables(params: &Params) -> Vec<Variable> {
    let mut out = Vec::new();
    for (i, s) in INPUTS.iter().enumerate() {
        out.push(Variable {
            name: s.name.into(),
            description: s.description.into(),
            unit: s.unit,
            role: Role::Input(i),
            start: Value::from(0.0),
        });
    }
    for (i, s) in outputs() {
        out.push(Variable {
            name: s.name.into(),
            description: s.description.into(),
            unit: s.unit,
            role: if s.is_flag() {
                Role::Flag(i)
            } else {
                Role::Output(i)
            },
            start: Value::Null,
        });
    }
    out.push(Variable {
        name: STEP_NAME.into(),
        description: STEP_DESCRIPTION.into(),
        unit: Some("s"),
        role: Role::Step,
        start: Value::from(DEFAULT_STEP_S),
    });
    out.push(Variable {
        name: MODE_NAME.into(),
        description: MODE_DESCRIPTION.into(),
        unit: None,
        role: Role::ReferenceMode,
        start: Value::Bool(false),
    });
    for (key, value) in config::flatten(params) {
        let info = catalog::info(&key);
        let (unit, description) = info.map_or((None, ""), |p| (p.unit, p.description));
        let mut push = |name: String, index: Option<usize>, value: &Value| {
            let kind = model_kind(&key, value);
            out.push(Variable {
                name,
                description: description.into(),
                unit,
                role: Role::Model {
                    key: key.clone(),
                    index,
                    kind,
                    tunable: tunable(&key, kind),
                },
                start: value.clone(),
            });
        };
        match &value {
            Value::Sequence(items) => {
                for (i, item) in items.iter().enumerate() {
                    push(format!("{key}[{i}]"), Some(i), item);
                }
            }
            scalar => push(key.clone(), None, scalar),
        }
    }
    out
}

/// A unit's SI base-unit exponents (kg, m, s, A, K, rad), factor and offset (value in base
/// units = factor · value + offset), for `<UnitDefinitions>`.
pub fn base_unit(unit: &str) -> Option<([i8; 6], f64, f64)> {
    use std::f64::consts::PI;
    Some(match unit {
        "kg" => ([1, 0, 0, 0, 0, 0], 1.0, 0.0),
        "m" => ([0, 1, 0, 0, 0, 0], 1.0, 0.0),
        "m2" => ([0, 2, 0, 0, 0, 0], 1.0, 0.0),
        "kg/m3" => ([1, -3, 0, 0, 0, 0], 1.0, 0.0),
        "s" => ([0, 0, 1, 0, 0, 0], 1.0, 0.0),
        "1/s" => ([0, 0, -1, 0, 0, 0], 1.0, 0.0),
        "m/s" => ([0, 1, -1, 0, 0, 0], 1.0, 0.0),
        "m/s2" => ([0, 1, -2, 0, 0, 0], 1.0, 0.0),
        "km/h" => ([0, 1, -1, 0, 0, 0], 1.0 / 3.6, 0.0),
        "rad" => ([0, 0, 0, 0, 0, 1], 1.0, 0.0),
        "deg" => ([0, 0, 0, 0, 0, 1], PI / 180.0, 0.0),
        "rpm" => ([0, 0, -1, 0, 0, 1], PI / 30.0, 0.0),
        "N" => ([1, 1, -2, 0, 0, 0], 1.0, 0.0),
        "N.m" => ([1, 2, -2, 0, 0, 0], 1.0, 0.0),
        "W" => ([1, 2, -3, 0, 0, 0], 1.0, 0.0),
        "Wh" => ([1, 2, -2, 0, 0, 0], 3600.0, 0.0),
        "A" => ([0, 0, 0, 1, 0, 0], 1.0, 0.0),
        "V" => ([1, 2, -3, -1, 0, 0], 1.0, 0.0),
        "Ohm" => ([1, 2, -3, -2, 0, 0], 1.0, 0.0),
        "A.h" => ([0, 0, 1, 1, 0, 0], 3600.0, 0.0),
        "1/(A.h)" => ([0, 0, -1, -1, 0, 0], 1.0 / 3600.0, 0.0),
        "V/(A.h)" => ([1, 2, -4, -2, 0, 0], 1.0 / 3600.0, 0.0),
        "degC" => ([0, 0, 0, 0, 1, 0], 1.0, 273.15),
        "K/W" => ([-1, -2, 3, 0, 1, 0], 1.0, 0.0),
        "K" => ([0, 0, 0, 0, 1, 0], 1.0, 0.0),
        "W/K" => ([1, 2, -3, 0, -1, 0], 1.0, 0.0),
        "W/(K.s)" => ([1, 2, -4, 0, -1, 0], 1.0, 0.0),
        "J/K" => ([1, 2, -2, 0, -1, 0], 1.0, 0.0),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn safari() -> Params {
        config::load(None, "vehicle_plant", &[]).expect("safari loads")
    }

    #[test]
    fn every_unit_of_the_table_has_a_definition() {
        for v in variables(&safari()) {
            if let Some(u) = v.unit {
                assert!(base_unit(u).is_some(), "{}: unit {u}", v.name);
            }
        }
    }

    #[test]
    fn every_model_key_is_described_and_each_list_entry_is_its_own_variable() {
        let vars = variables(&safari());
        let names: Vec<&str> = vars.iter().map(|v| v.name.as_str()).collect();
        assert!(names.contains(&"motor.torque_curve_nm[19]"));
        assert!(!names.contains(&"motor.torque_curve_nm[20]"));
        for v in &vars {
            assert!(!v.description.is_empty(), "{}", v.name);
        }
        let unique: std::collections::BTreeSet<&str> = names.iter().copied().collect();
        assert_eq!(unique.len(), names.len(), "names are unique");
    }

    #[test]
    fn text_keys_are_enumerations_and_cell_counts_integers() {
        let vars = variables(&safari());
        let kind = |name: &str| vars.iter().find(|v| v.name == name).unwrap().type_name();
        assert_eq!(kind("battery.model"), "Enumeration");
        assert_eq!(kind("battery.cells_series"), "Integer");
        assert_eq!(kind("vehicle.mass_kg"), "Real");
        assert_eq!(kind("battery_full"), "Boolean");
    }
}
