//! `ev_plant import fastsim`, the vehicle library and `--params NAME`: FASTSim's own files
//! (tests/fixtures/fastsim/, Apache-2.0, see its README) in, parameter files out, without
//! FASTSim installed.

mod common {
    pub mod run;
}

use common::run::{ev_plant, stderr};

use std::path::{Path, PathBuf};

use ev_plant::config;
use ev_plant::fastsim::{self, ImportError, Options};
use ev_plant::library;
use ev_plant::model::{MapInterpolation, MapKind, Params};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/fastsim")
        .join(name)
}

fn fixture_text(name: &str) -> String {
    std::fs::read_to_string(fixture(name)).unwrap()
}

fn import(name: &str) -> Params {
    fastsim::import(&fixture(name), &Options::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .params
}

fn import_row(row: &str) -> Params {
    let options = Options {
        row: Some(row.into()),
        ..Options::default()
    };
    fastsim::import(&fixture(DATABASE), &options)
        .unwrap_or_else(|e| panic!("row {row}: {e}"))
        .params
}

const DATABASE: &str = "FASTSim_py_veh_db_bev_rows.csv";

/// What a source file says, typed in from it by hand: mass, frontal area, C_d, wheel radius,
/// C_rr, adhesion, η_T, aux [W], motor peak [W], energy [J], SOC min, max, wheel J [kg·m²].
struct Said {
    mass_kg: f64,
    area_m2: f64,
    cd: f64,
    radius_m: f64,
    crr: f64,
    adhesion: f64,
    eta_t: f64,
    aux_w: f64,
    motor_w: f64,
    energy_j: f64,
    soc_min: f64,
    soc_max: f64,
    wheel_j: f64,
}

fn close(got: f64, want: f64, what: &str) {
    assert!(
        (got - want).abs() <= 1e-9 * want.abs().max(1.0),
        "{what}: got {got}, the source says {want}"
    );
}

/// Every key the source determines, compared with what it says.
fn assert_says(p: &Params, s: &Said) {
    let v = &p.vehicle;
    close(v.mass_kg, s.mass_kg, "vehicle.mass_kg");
    close(v.frontal_area_m2, s.area_m2, "vehicle.frontal_area_m2");
    close(v.drag_coefficient, s.cd, "vehicle.drag_coefficient");
    close(v.wheel_radius_m, s.radius_m, "vehicle.wheel_radius_m");
    close(
        v.rolling_resistance_c0,
        s.crr,
        "vehicle.rolling_resistance_c0",
    );
    close(
        v.adhesion_coefficient,
        s.adhesion,
        "vehicle.adhesion_coefficient",
    );
    close(
        v.transmission_efficiency,
        s.eta_t,
        "vehicle.transmission_efficiency",
    );
    close(
        v.rotary_inertia_factor,
        1.0 + 4.0 * s.wheel_j / (s.radius_m * s.radius_m * s.mass_kg),
        "vehicle.rotary_inertia_factor",
    );
    close(p.auxiliary.power_w, s.aux_w, "auxiliary.power_w");
    let peak_w = p.motor.envelope_peak_power_w();
    assert!(
        (peak_w - s.motor_w).abs() < 1e-6 * s.motor_w,
        "envelope peak {peak_w} W, the source's motor {} W",
        s.motor_w
    );
    close(
        p.brakes.max_regen_power_w,
        s.motor_w,
        "brakes.max_regen_power_w",
    );
    let b = &p.battery;
    close(
        b.nominal_voltage_v * b.nominal_capacity_ah * 3600.0,
        s.energy_j,
        "battery energy (nominal_voltage_v × nominal_capacity_ah)",
    );
    close(b.soc_min, s.soc_min, "battery.soc_min");
    close(b.soc_max, s.soc_max, "battery.soc_max");
    close(
        b.usable_fraction,
        s.soc_max - s.soc_min,
        "battery.usable_fraction",
    );
}

#[test]
fn the_bundled_leaf_imports_as_its_file_says() {
    let p = import("2016_Nissan_Leaf_30_kWh_thrml.yaml");
    assert_says(
        &p,
        &Said {
            mass_kg: 1636.03,
            area_m2: 2.755,
            cd: 0.315,
            radius_m: 0.336,
            crr: 0.008,
            adhesion: 0.7,
            eta_t: 0.98,
            aux_w: 250.0,
            motor_w: 80000.0,
            energy_j: 108e6,
            soc_min: 0.05,
            soc_max: 0.95,
            wheel_j: 0.815,
        },
    );
}

#[test]
fn the_bundled_bolt_imports_as_its_file_says() {
    let p = import("2020_Chevrolet_Bolt_EV_thrml.yaml");
    assert_says(
        &p,
        &Said {
            mass_kg: 1626.129,
            area_m2: 2.396898,
            cd: 0.309,
            radius_m: 0.3234,
            crr: 0.007767205248456686,
            adhesion: 0.7,
            eta_t: 0.98,
            aux_w: 250.0,
            motor_w: 149139.974,
            energy_j: 237.6e6,
            soc_min: 0.0,
            soc_max: 1.0,
            wheel_j: 0.815,
        },
    );
}

#[test]
fn the_bundled_model_3_imports_as_its_file_says() {
    let p = import("2022_Tesla_Model_3_RWD_thrml.yaml");
    assert_says(
        &p,
        &Said {
            mass_kg: 1752.0,
            area_m2: 2.22,
            cd: 0.23,
            radius_m: 0.33435,
            crr: 0.007,
            adhesion: 0.7,
            eta_t: 0.98,
            aux_w: 250.0,
            motor_w: 239000.0,
            energy_j: 194.4e6,
            soc_min: 0.05,
            soc_max: 0.98,
            wheel_j: 0.815,
        },
    );
}

#[test]
fn the_bundled_zoe_imports_as_its_file_says() {
    let p = import("2022_Renault_Zoe_ZE50_R135.yaml");
    assert_says(
        &p,
        &Said {
            mass_kg: 1600.0,
            area_m2: 2.5121646,
            cd: 0.33,
            radius_m: 0.31045,
            crr: 0.009,
            adhesion: 0.8,
            eta_t: 0.92,
            aux_w: 250.0,
            motor_w: 100000.0,
            energy_j: 196.776e6,
            soc_min: 0.029,
            soc_max: 0.98,
            wheel_j: 0.815,
        },
    );
}

#[test]
fn a_database_row_without_a_mass_gets_fastsim_2s_component_sum() {
    // Row 20: 136 + 817.894 + 1.4 × (114 + 30 × 7 + 75 + 21.6 + 0.833 × 80) = 1636.03 kg, the
    // mass FASTSim 3's bundled Leaf carries too.
    let p = import_row("20");
    assert_says(
        &p,
        &Said {
            mass_kg: 136.0 + 817.894 + 1.4 * (114.0 + 30.0 * 7.0 + 75.0 + 21.6 + 0.833 * 80.0),
            area_m2: 2.755,
            cd: 0.315,
            radius_m: 0.336,
            crr: 0.008,
            adhesion: 0.7,
            eta_t: 0.98,
            aux_w: 250.0,
            motor_w: 80000.0,
            energy_j: 30.0 * 3.6e6,
            soc_min: 0.05,
            soc_max: 0.95,
            wheel_j: 0.815,
        },
    );
    close(p.vehicle.mass_kg, 1636.03, "vehicle.mass_kg");
}

/// The Leaf's motor map (its `eff_interp_achieved`): power fractions and efficiencies.
const LEAF_FRACTIONS: [f64; 11] = [0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0];
const LEAF_ETA: [f64; 11] = [
    0.84,
    0.86,
    0.88,
    0.9,
    0.91,
    0.92,
    0.9400000000000001,
    0.95,
    0.95,
    0.9400000000000001,
    0.93,
];

#[test]
fn the_map_is_fastsims_efficiency_over_shaft_power_and_its_regen_at_zero_power() {
    // LeftNearest over fraction, 80 kW: a step map over fraction x 80 kW. FASTSim 3.1 reads a
    // regenerated power's negative fraction as 0 on a map from 0: 0.84 for every regen power.
    let p = import(LEAF);
    let map = &p.motor.efficiency_map;
    assert_eq!(map.kind, MapKind::Power);
    assert_eq!(map.interpolation, MapInterpolation::Step);
    let want: Vec<f64> = LEAF_FRACTIONS.iter().map(|f| f * 80000.0).collect();
    let last = want.len() - 1;
    assert_eq!(map.power_w[..last], want[..last]);
    // The last point is the envelope's peak, within rounding of 80 kW.
    assert!((map.power_w[last] - 80000.0).abs() < 1e-6);
    assert!(map.power_w[last] >= p.motor.envelope_peak_power_w());
    assert_eq!(map.eta, LEAF_ETA);
    assert_eq!(map.eta_generating, vec![0.84; LEAF_ETA.len()]);
    // The model reads it as FASTSim does: 0.86 from 1.6 kW to just below 3.2 kW.
    let electrical = |shaft_w: f64| map.electrical_power_w(shaft_w, 1000.0, 10.0).unwrap();
    assert_eq!(electrical(1600.0), 1600.0 / 0.86);
    assert_eq!(electrical(3199.0), 3199.0 / 0.86);
    assert_eq!(electrical(3200.0), 3200.0 / 0.88);
    assert_eq!(electrical(-40000.0), -40000.0 * 0.84);
}

#[test]
fn a_database_row_regenerates_on_its_motoring_map_as_fastsim_2_does() {
    let map = import_row("18").motor.efficiency_map;
    assert_eq!(map.kind, MapKind::Power);
    assert!(map.eta_generating.is_empty(), "{:?}", map.eta_generating);
}

/// The Leaf with its motor map replaced by `grid`, `values` and `strategy`.
fn leaf_with_map(grid: &str, values: &str, strategy: &str) -> Params {
    let text = fixture_text(LEAF);
    let start = text.find("      eff_interp_achieved:").unwrap();
    let end = text[start..]
        .find("      eff_interp_at_max_input:")
        .unwrap()
        + start;
    let map = format!(
        "      eff_interp_achieved:\n        data:\n          grid: [{grid}]\n          values: \
         {values}\n        strategy: {strategy}\n        extrapolate: Error\n"
    );
    let text = format!("{}{map}{}", &text[..start], &text[end..]);
    fastsim::import_fastsim3_text(&text, "leaf.yaml", &Options::default())
        .unwrap_or_else(|e| panic!("{e}"))
        .params
}

#[test]
fn a_nearest_map_steps_halfway_between_its_points() {
    let map = leaf_with_map("[0.0, 0.5, 1.0]", "[0.8, 0.9, 0.95]", "Nearest")
        .motor
        .efficiency_map;
    assert_eq!(map.interpolation, MapInterpolation::Step);
    assert_eq!(map.power_w[..4], [0.0, 20000.0, 40000.0, 60000.0]);
    assert_eq!(map.eta, [0.8, 0.9, 0.9, 0.95, 0.95]);
}

#[test]
fn a_map_over_minus_one_to_one_regenerates_on_its_negative_side() {
    let p = leaf_with_map(
        "[-1.0, -0.5, 0.0, 0.5, 1.0]",
        "[0.8, 0.85, 0.9, 0.92, 0.94]",
        "Linear",
    );
    let map = &p.motor.efficiency_map;
    assert_eq!(map.interpolation, MapInterpolation::Linear);
    assert_eq!(map.power_w[..2], [0.0, 40000.0]);
    assert_eq!(map.eta, [0.9, 0.92, 0.94]);
    assert_eq!(map.eta_generating, [0.9, 0.85, 0.8]);
}

#[test]
fn a_library_vehicles_power_map_survives_a_round_trip_through_fastsims_format() {
    for name in ["leaf_2016_30kwh", "spark_ev_2016"] {
        let vehicle = library::find(name).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join(format!("{name}.yaml"));
        std::fs::write(&file, vehicle.text).unwrap();
        let params = config::load(Some(&file), "vehicle_plant", &[]).unwrap();
        let path = dir.path().join("back.yaml");
        std::fs::write(&path, fastsim::export_fastsim3(&params, name)).unwrap();
        let back = fastsim::import(&path, &Options::default()).unwrap().params;
        let (a, b) = (&params.motor.efficiency_map, &back.motor.efficiency_map);
        assert_eq!(b.interpolation, a.interpolation, "{name}");
        for (x, y) in a.power_w.iter().zip(&b.power_w) {
            assert!(
                (x - y).abs() <= 1e-9 * a.power_w[a.power_w.len() - 1],
                "{name}: {x} {y}"
            );
        }
        let generating = |m: &ev_plant::model::EfficiencyMap| match m.eta_generating.is_empty() {
            true => m.eta.clone(),
            false => m.eta_generating.clone(),
        };
        assert_eq!(b.eta, a.eta, "{name}");
        assert_eq!(generating(b), generating(a), "{name}");
    }
}

#[test]
fn the_safari_vehicle_survives_a_round_trip_through_fastsims_format() {
    let safari = config::load(None, "vehicle_plant", &[]).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("safari.yaml");
    std::fs::write(&path, fastsim::export_fastsim3(&safari, "safari")).unwrap();
    let back = fastsim::import(&path, &Options::default()).unwrap().params;
    let (a, b) = (&safari.vehicle, &back.vehicle);
    for (what, x, y) in [
        ("mass_kg", a.mass_kg, b.mass_kg),
        ("frontal_area_m2", a.frontal_area_m2, b.frontal_area_m2),
        ("drag_coefficient", a.drag_coefficient, b.drag_coefficient),
        (
            "rotary_inertia_factor",
            a.rotary_inertia_factor,
            b.rotary_inertia_factor,
        ),
        ("wheel_radius_m", a.wheel_radius_m, b.wheel_radius_m),
        (
            "transmission_efficiency",
            a.transmission_efficiency,
            b.transmission_efficiency,
        ),
        (
            "adhesion_coefficient",
            a.adhesion_coefficient,
            b.adhesion_coefficient,
        ),
        (
            "rolling_resistance_c0",
            a.rolling_resistance_c0,
            b.rolling_resistance_c0,
        ),
        (
            "auxiliary.power_w",
            safari.auxiliary.power_w,
            back.auxiliary.power_w,
        ),
        (
            "battery.soc_min",
            safari.battery.soc_min,
            back.battery.soc_min,
        ),
        (
            "battery.soc_max",
            safari.battery.soc_max,
            back.battery.soc_max,
        ),
        (
            "battery.soc_initial",
            safari.battery.soc_initial,
            back.battery.soc_initial,
        ),
        (
            "battery energy",
            safari.battery.nominal_voltage_v * safari.battery.nominal_capacity_ah,
            back.battery.nominal_voltage_v * back.battery.nominal_capacity_ah,
        ),
    ] {
        close(y, x, what);
    }
    // The motor's peak power, and the constant η_M·η_I as a map equal everywhere.
    let peak = |p: &Params| p.motor.envelope_peak_power_w();
    assert!((peak(&back) - peak(&safari)).abs() < 1e-6 * peak(&safari));
    let eta = safari.motor.efficiency * safari.motor.inverter_efficiency;
    assert!(back.motor.efficiency_map.eta.iter().all(|&e| e == eta));
}

fn refusal(text: &str) -> String {
    fastsim::import_fastsim3_text(text, "bad.yaml", &Options::default())
        .err()
        .expect("refused")
        .to_string()
}

const LEAF: &str = "2016_Nissan_Leaf_30_kWh_thrml.yaml";

#[test]
fn a_file_without_the_drag_coefficient_is_refused_naming_it() {
    let text = fixture_text(LEAF).replace("  drag_coef: 0.315\n", "");
    let e = refusal(&text);
    assert!(e.contains("`chassis.drag_coef` is missing"), "{e}");
}

#[test]
fn a_negative_mass_is_refused_naming_the_field() {
    let text = fixture_text(LEAF).replace("mass_kilograms: 1636.03", "mass_kilograms: -1636.03");
    let e = refusal(&text);
    assert!(
        e.contains("`mass_kilograms` must be > 0, got -1636.03"),
        "{e}"
    );
}

#[test]
fn a_map_not_monotone_in_power_is_refused_naming_the_field() {
    // Swap the power fractions 0.4 and 0.6 of the motor's map.
    let text = fixture_text(LEAF).replacen(
        "                - 0.4\n                - 0.6\n",
        "                - 0.6\n                - 0.4\n",
        1,
    );
    let e = refusal(&text);
    assert!(
        e.contains("`pt_type.BatteryElectricVehicle.em.eff_interp_achieved.data.grid`"),
        "{e}"
    );
    assert!(e.contains("not monotone"), "{e}");
}

#[test]
fn a_fastsim_3_conventional_vehicle_is_refused_as_not_a_bev() {
    let text = fixture_text(LEAF).replace("BatteryElectricVehicle:", "ConventionalVehicle:");
    let e = refusal(&text);
    assert!(
        e.contains("`pt_type` is ConventionalVehicle: not a battery-electric"),
        "{e}"
    );
}

#[test]
fn a_database_conventional_car_is_refused_as_not_a_bev() {
    let options = Options {
        row: Some("1".into()),
        ..Options::default()
    };
    let e = fastsim::import(&fixture(DATABASE), &options).err().unwrap();
    assert!(
        matches!(&e, ImportError::NotBev { field, powertrain, .. } if field == "veh_pt_type" && powertrain == "Conv"),
        "{e}"
    );
}

#[test]
fn nothing_the_importer_does_not_use_is_dropped_silently() {
    let text = fastsim::import(&fixture(LEAF), &Options::default())
        .unwrap()
        .text;
    for listed in [
        "#   cabin: a thermal model",
        "#   hvac: a thermal model",
        "pt_type.BatteryElectricVehicle.res.thrml: a thermal model",
        "pt_type.BatteryElectricVehicle.res.pwr_out_max_watts = 86000.0",
        "pt_type.BatteryElectricVehicle.res.eff_interp.Constant = 0.9848857801796105",
        "chassis.drive_axle_weight_frac = 0.59",
    ] {
        assert!(text.contains(listed), "`{listed}` not listed in\n{text}");
    }
}

/// The library's imported vehicles and the commands that made them (README, "Vehicle library").
const LIBRARY: &[(&str, &str, Option<&str>)] = &[
    ("leaf_2016_30kwh", LEAF, None),
    ("bolt_2020", "2020_Chevrolet_Bolt_EV_thrml.yaml", None),
    ("model3_rwd_2022", "2022_Tesla_Model_3_RWD_thrml.yaml", None),
    ("zoe_ze50_2022", "2022_Renault_Zoe_ZE50_R135.yaml", None),
    ("bolt_2017", DATABASE, Some("17")),
    ("spark_ev_2016", DATABASE, Some("18")),
    ("leaf_2016_24kwh", DATABASE, Some("19")),
    ("leaf_2016_30kwh_vehdb", DATABASE, Some("20")),
    ("imiev_2016", DATABASE, Some("21")),
    ("model_s60_2016", DATABASE, Some("22")),
];

#[test]
fn every_library_vehicle_is_what_the_importer_makes_of_its_source() {
    for (name, file, row) in LIBRARY {
        let vehicle = library::find(name).unwrap_or_else(|| panic!("{name} not in the library"));
        let source = if row.is_some() {
            "FASTSim 2.1.5 (PyPI wheel), fastsim/resources/FASTSim_py_veh_db.csv"
        } else {
            "FASTSim 3.1.0 (PyPI wheel), a bundled vehicle file"
        };
        let options = Options {
            row: row.map(String::from),
            source: Some(source.into()),
            licence: Some(fastsim::FASTSIM_LICENCE.into()),
            ..Options::default()
        };
        let made = fastsim::import(&fixture(file), &options).unwrap().text;
        assert_eq!(
            made, vehicle.text,
            "{name}: regenerate it with its command (README)"
        );
    }
}

#[test]
fn every_file_in_params_vehicles_is_in_the_library_and_loads() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("params/vehicles");
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "yaml") {
            let stem = path.file_stem().unwrap().to_str().unwrap();
            let vehicle = library::find(stem).unwrap_or_else(|| panic!("{stem} is not listed"));
            assert_eq!(vehicle.text, std::fs::read_to_string(&path).unwrap());
            config::load(Some(Path::new(stem)), "vehicle_plant", &[])
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

#[test]
fn params_takes_a_library_name_and_refuses_a_wrong_one_listing_the_library() {
    let o = ev_plant(&[
        "simulate",
        "--params",
        "leaf_2016_30kwh",
        "--cycle",
        "wltc_class1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ev_plant(&["simulate", "--params", "leaf_2061"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("leaf_2061: no such file, and not a library vehicle (the library: safari,"),
        "{e}"
    );
    assert!(e.contains("leaf_2016_30kwh"), "{e}");
}

#[test]
fn import_writes_a_parameter_file_that_simulate_takes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("zoe.yaml");
    let file = fixture("2022_Renault_Zoe_ZE50_R135.yaml");
    let o = ev_plant(&[
        "import",
        "fastsim",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ev_plant(&[
        "simulate",
        "--params",
        out.to_str().unwrap(),
        "--cycle",
        "udds",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_refused_import_leaves_no_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("conv.yaml");
    let o = ev_plant(&[
        "import",
        "fastsim",
        fixture(DATABASE).to_str().unwrap(),
        "--row",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("`veh_pt_type` is Conv"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

#[test]
fn a_larger_motor_keeps_its_power_map_over_the_power_fraction() {
    // FASTSim's efficiency is over P/P_max: `motor.peak_power_w` and `motor.torque_scale`
    // scale a kind power map's axis with the envelope's peak.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("leaf.yaml");
    std::fs::write(&file, library::find("leaf_2016_30kwh").unwrap().text).unwrap();
    let load = |set: &str| config::load(Some(&file), "vehicle_plant", &[set.to_string()]);
    let base = load("vehicle.mass_kg=1636.03").unwrap();
    for (set, ratio) in [
        ("motor.peak_power_w=120000", 1.5),
        ("motor.torque_scale=1.2", 1.2),
    ] {
        let p = load(set).unwrap_or_else(|e| panic!("{set}: {e}"));
        let (a, b) = (&base.motor.efficiency_map, &p.motor.efficiency_map);
        let peak = p.motor.envelope_peak_power_w();
        assert!(
            (peak / base.motor.envelope_peak_power_w() - ratio).abs() < 1e-6,
            "{set}"
        );
        assert_eq!(b.eta, a.eta, "{set}");
        for (x, y) in a.power_w.iter().zip(&b.power_w) {
            assert!((y - x * ratio).abs() <= 1e-6 * peak, "{set}: {x} -> {y}");
        }
        assert!(b.power_w[b.power_w.len() - 1] >= peak, "{set}");
    }
}
