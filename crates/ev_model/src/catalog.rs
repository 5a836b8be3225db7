//! The parameter catalog: every model key with its unit and a one-line description, for tools
//! that describe the parameters to someone else (an FMU's modelDescription.xml, a Python
//! `to_dict`). The keys are those of [`config::flatten`](crate::config::flatten); a list key
//! (`motor.torque_curve_rpm`) describes each of its entries.

/// One model key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParameterInfo {
    /// Dotted key, as in a parameter file.
    pub key: &'static str,
    /// Unit in Modelica's notation (`N.m`, `kg/m3`, `1/(A.h)`); `None` for a plain number.
    pub unit: Option<&'static str>,
    pub description: &'static str,
    /// The values a text key takes (`battery.model`); empty for numbers.
    pub choices: &'static [&'static str],
}

const fn number(
    key: &'static str,
    unit: Option<&'static str>,
    description: &'static str,
) -> ParameterInfo {
    ParameterInfo {
        key,
        unit,
        description,
        choices: &[],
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
    }
}

/// Every model key, in parameter-file order.
pub const PARAMETERS: &[ParameterInfo] = &[
    number("vehicle.mass_kg", Some("kg"), "Vehicle mass with driver"),
    number("vehicle.frontal_area_m2", Some("m2"), "Frontal area"),
    number(
        "vehicle.drag_coefficient",
        None,
        "Aerodynamic drag coefficient C_d",
    ),
    number("vehicle.air_density_kg_m3", Some("kg/m3"), "Air density"),
    number(
        "vehicle.rotary_inertia_factor",
        None,
        "Rotating masses as a factor on the translating mass (delta >= 1)",
    ),
    number("vehicle.wheel_radius_m", Some("m"), "Wheel rolling radius"),
    number(
        "vehicle.gear_ratio",
        None,
        "Single reduction ratio, motor to wheel",
    ),
    number(
        "vehicle.transmission_efficiency",
        None,
        "Transmission efficiency eta_T",
    ),
    number(
        "vehicle.adhesion_coefficient",
        None,
        "Tyre-road adhesion coefficient phi: sets the most braking force",
    ),
    number(
        "vehicle.rolling_resistance_c0",
        None,
        "Rolling resistance C_rr = c0 (1 + v / speed_ref)",
    ),
    number(
        "vehicle.rolling_resistance_speed_ref_kmh",
        Some("km/h"),
        "Speed scale of the rolling resistance's rise with speed",
    ),
    number(
        "road.grade_deg",
        Some("deg"),
        "Constant road grade, positive uphill (a cycle's grade adds to it)",
    ),
    number(
        "motor.max_torque_nm",
        Some("N.m"),
        "Torque of a full accelerator and the regen torque ceiling",
    ),
    number(
        "motor.efficiency",
        None,
        "Constant motor efficiency eta_M (without an efficiency map)",
    ),
    number(
        "motor.inverter_efficiency",
        None,
        "Constant inverter efficiency eta_I (without an efficiency map)",
    ),
    number(
        "motor.torque_curve_rpm",
        Some("rpm"),
        "Torque envelope: speeds, strictly increasing (no torque above the last)",
    ),
    number(
        "motor.torque_curve_nm",
        Some("N.m"),
        "Torque envelope: most shaft torque at each speed",
    ),
    choice(
        "motor.efficiency_map.kind",
        &["none", "efficiency", "loss"],
        "Motor + inverter map: none (constant efficiencies), efficiency or loss cells",
    ),
    number(
        "motor.efficiency_map.speed_rpm",
        Some("rpm"),
        "Efficiency map: speed axis, from 0",
    ),
    number(
        "motor.efficiency_map.torque_nm",
        Some("N.m"),
        "Efficiency map: torque axis, from 0",
    ),
    number(
        "motor.efficiency_map.eta",
        None,
        "Efficiency map (kind efficiency): drive efficiency, row-major, one row per speed",
    ),
    number(
        "motor.efficiency_map.eta_generating",
        None,
        "Efficiency map (kind efficiency): generating efficiency; empty: eta serves both",
    ),
    number(
        "motor.efficiency_map.loss_w",
        Some("W"),
        "Efficiency map (kind loss): drive loss, row-major, one row per speed",
    ),
    number(
        "motor.efficiency_map.loss_generating_w",
        Some("W"),
        "Efficiency map (kind loss): generating loss; empty: loss_w serves both",
    ),
    number(
        "brakes.max_regen_power_w",
        Some("W"),
        "Most power the motor absorbs at its shaft while braking",
    ),
    number(
        "auxiliary.power_w",
        Some("W"),
        "Constant auxiliary load on the pack",
    ),
    number("battery.cell_e0_v", Some("V"), "Cell constant voltage E0"),
    number(
        "battery.cell_r0_ohm",
        Some("Ohm"),
        "Cell internal resistance R0",
    ),
    number(
        "battery.cell_a_v",
        Some("V"),
        "Cell exponential-zone amplitude A",
    ),
    number(
        "battery.cell_b_per_ah",
        Some("1/(A.h)"),
        "Cell exponential-zone inverse time constant B",
    ),
    number(
        "battery.cell_k_v_per_ah",
        Some("V/(A.h)"),
        "Cell polarization constant K",
    ),
    number("battery.cell_capacity_ah", Some("A.h"), "Cell capacity Q"),
    number("battery.cells_total", None, "Cells in the pack"),
    number("battery.cells_series", None, "Cells in series"),
    number("battery.cells_parallel", None, "Strings in parallel"),
    number(
        "battery.nominal_voltage_v",
        Some("V"),
        "Pack nominal voltage",
    ),
    number(
        "battery.nominal_capacity_ah",
        Some("A.h"),
        "Pack nominal capacity",
    ),
    number(
        "battery.usable_fraction",
        None,
        "Share of the nominal energy the range estimate counts as usable",
    ),
    number(
        "battery.current_filter_tau_s",
        Some("s"),
        "Time constant of the filtered current i* (battery response time)",
    ),
    number("battery.soc_initial", None, "State of charge at the start"),
    number(
        "battery.soc_min",
        None,
        "At or below this state of charge traction is cut (battery empty)",
    ),
    number(
        "battery.soc_max",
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
        None,
        "Equivalent circuit: state-of-charge breakpoints, 0 to 1",
    ),
    number(
        "battery.ecm.ocv_v",
        Some("V"),
        "Equivalent circuit: open-circuit cell voltage at each breakpoint",
    ),
    number(
        "battery.ecm.r0_ohm",
        Some("Ohm"),
        "Equivalent circuit: series resistance",
    ),
    number(
        "battery.ecm.r1_ohm",
        Some("Ohm"),
        "Equivalent circuit: first RC branch resistance",
    ),
    number(
        "battery.ecm.tau1_s",
        Some("s"),
        "Equivalent circuit: first RC branch time constant",
    ),
    number(
        "battery.ecm.r2_ohm",
        Some("Ohm"),
        "Equivalent circuit: second RC branch resistance (0: one branch)",
    ),
    number(
        "battery.ecm.tau2_s",
        Some("s"),
        "Equivalent circuit: second RC branch time constant",
    ),
    number(
        "driver.kp",
        Some("1/s"),
        "Driver: demanded acceleration per m/s of speed error",
    ),
    number(
        "driver.kd",
        None,
        "Driver: demanded acceleration per m/s2 of speed-error rate",
    ),
    number(
        "driver.feedforward_gain",
        None,
        "Driver: gain on the reference acceleration",
    ),
    number(
        "driver.derivative_filter_tau_s",
        Some("s"),
        "Driver: time constant of the error-rate filter",
    ),
];

/// The catalog entry of a dotted key (an entry's index, `[3]`, ignored).
pub fn info(key: &str) -> Option<&'static ParameterInfo> {
    let key = key.split('[').next().unwrap_or(key);
    PARAMETERS.iter().find(|p| p.key == key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config;
    use crate::model::Params;

    fn safari() -> Params {
        config::load(None, "vehicle_plant", &[]).expect("safari loads")
    }

    #[test]
    fn every_flattened_key_has_exactly_one_catalog_entry_in_file_order() {
        let keys: Vec<String> = config::flatten(&safari())
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        let catalog: Vec<&str> = PARAMETERS.iter().map(|p| p.key).collect();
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

    #[test]
    fn an_entry_of_a_list_is_described_by_its_list() {
        assert_eq!(
            info("motor.torque_curve_rpm[3]").map(|p| p.unit),
            Some(Some("rpm"))
        );
        assert!(info("vehicle.no_such_key").is_none());
    }
}
