//! Issue 9, beyond the paper: efficiency maps, the equivalent-circuit battery, routes.

mod common {
    pub mod run;
}

use common::run::ev_plant;

use std::path::Path;

use ev_plant::config;
use ev_plant::cycle::Cycle;
use ev_plant::model::{vehicle::GRAVITY_MPS2, MapKind, Outputs, Params};
use ev_plant::route::Route;
use ev_plant::sim::{self, RunOptions, Summary};

fn with(overrides: &[&str]) -> Params {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load(None, "vehicle_plant", &overrides).expect("valid overrides")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Every step's outputs and the summary of a run.
fn run_all(params: &Params, cycle: &Cycle, dt_s: f64) -> (Vec<Outputs>, Summary) {
    let mut outputs = Vec::new();
    let options = RunOptions {
        dt_s,
        ..RunOptions::default()
    };
    let summary = sim::run(params, cycle, &options, |r| outputs.push(*r.outputs)).unwrap();
    (outputs, summary)
}

/// A bad input: exit non-zero, and an error naming every needle.
fn assert_refused(args: &[&str], needles: &[&str]) {
    let o = ev_plant(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded");
    assert!(!err.contains("panicked"), "{err}");
    for needle in needles {
        assert!(err.contains(needle), "`{needle}` not in: {err}");
    }
}

const LOSS_MAP: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/params/pm_motor_30kw_loss_map.yaml"
);

/// A map over the safari envelope whose every cell is `cell(rpm, torque)`.
fn map_params(base: &Params, kind: MapKind, cell: impl Fn(f64, f64) -> f64) -> Params {
    let mut p = base.clone();
    let map = &mut p.motor.efficiency_map;
    map.kind = kind;
    map.speed_rpm = vec![0.0, 1000.0, 2500.0, 4000.0, 6000.0];
    map.torque_nm = vec![0.0, 60.0, 120.0, 180.0];
    let cells: Vec<f64> = map
        .speed_rpm
        .iter()
        .flat_map(|&s| map.torque_nm.iter().map(move |&t| (s, t)))
        .map(|(s, t)| cell(s, t))
        .collect();
    match kind {
        MapKind::Efficiency => map.eta = cells,
        MapKind::Loss => map.loss_w = cells,
        MapKind::None => {}
    }
    p.validate().expect("a valid map");
    p
}

// ---------------------------------------------------------------- efficiency maps

#[test]
fn constant_efficiency_map_equals_the_constant_model_exactly() {
    // Also on a weak pack, where the battery power limit scales the torque.
    for overrides in [&[][..], &["battery.cell_r0_ohm=0.25"]] {
        let base = with(overrides);
        let eta = base.motor.efficiency * base.motor.inverter_efficiency;
        let mapped = map_params(&base, MapKind::Efficiency, |_, _| eta);
        let cycle = Cycle::built_in("us06").unwrap();
        let (out_const, sum_const) = run_all(&base, &cycle, 0.01);
        let (out_map, sum_map) = run_all(&mapped, &cycle, 0.01);
        assert!(out_const.iter().any(|o| o.limits.battery_power) || overrides.is_empty());
        assert_eq!(sum_const, sum_map, "{overrides:?}");
        assert!(
            out_const == out_map,
            "{overrides:?}: per-step outputs differ"
        );
    }
}

#[test]
fn loss_map_losses_reappear_in_the_ledger() {
    // Bilinear in (rpm, torque), so bilinear interpolation reproduces it exactly everywhere.
    let (a_w, b_w_per_nm, c_w_per_rpm) = (120.0, 6.0, 0.15);
    let mapped = map_params(&with(&[]), MapKind::Loss, |s, t| {
        a_w + b_w_per_nm * t + c_w_per_rpm * s
    });
    let dt = 0.01;
    let (outputs, summary) = run_all(&mapped, &Cycle::built_in("wltc_class1").unwrap(), dt);
    let expected_wh: f64 = outputs
        .iter()
        .filter(|o| o.motor_shaft_power_w != 0.0)
        .map(|o| {
            // The map is read at the mean shaft speed over the step, P / T.
            let mean_rpm =
                o.motor_shaft_power_w / o.motor_torque_nm * 60.0 / (2.0 * std::f64::consts::PI);
            (a_w + b_w_per_nm * o.motor_torque_nm.abs() + c_w_per_rpm * mean_rpm) * dt / 3600.0
        })
        .sum();
    let ledger_wh = summary.ledger_wh.motor_inverter_loss;
    assert!(
        rel(ledger_wh, expected_wh) < 1e-9,
        "ledger {ledger_wh} Wh vs map {expected_wh} Wh"
    );
    assert!(summary.ledger_closure_error < 1e-10);
    // Not vacuous: regen steps are in it, and the loss differs from the constant model's.
    assert!(outputs.iter().any(|o| o.motor_torque_nm < 0.0));
    let (_, constant) = run_all(&with(&[]), &Cycle::built_in("wltc_class1").unwrap(), dt);
    assert!(rel(ledger_wh, constant.ledger_wh.motor_inverter_loss) > 0.05);
}

#[test]
fn sample_loss_map_loads_over_the_vehicle_and_closes_the_ledger() {
    let p = config::load_layered(None, &[Path::new(LOSS_MAP)], "vehicle_plant", &[]).unwrap();
    assert_eq!(p.motor.efficiency_map.kind, MapKind::Loss);
    let (_, s) = run_all(&p, &Cycle::built_in("wltc_class1").unwrap(), 0.01);
    let (_, constant) = run_all(&with(&[]), &Cycle::built_in("wltc_class1").unwrap(), 0.01);
    assert!(s.ledger_closure_error < 1e-10);
    // The illustrative PM drive loses more than Table 1's constant η_M·η_I = 0.97 × 0.98 at the
    // part loads WLTC 1 asks for (README "Beyond the paper": 112.3 against 108.6 Wh/km).
    assert!(s.wh_per_km.unwrap() > 1.02 * constant.wh_per_km.unwrap());
}

#[test]
fn bad_maps_are_refused_naming_file_cell_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(LOSS_MAP).unwrap();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "  2155.4,",
            "  -5.0,",
            &["motor.efficiency_map.loss_w[0][9]", "must be in [0, 1e9]"],
        ),
        (
            "torque_nm: [0.0, 20.0, 40.0",
            "torque_nm: [0.0, 40.0, 20.0",
            &["motor.efficiency_map.torque_nm[2]", "strictly increasing"],
        ),
        (
            ", 6000.0]",
            ", 5900.0]",
            &[
                "motor.efficiency_map.speed_rpm[12]",
                "cover the torque envelope",
            ],
        ),
        (
            "kind: loss",
            "kind: efficiency",
            &["motor.efficiency_map.eta", "has 0 cells"],
        ),
        ("kind: loss", "kind: lossy", &["unknown variant `lossy`"]),
    ];
    for (from, to, needles) in cases {
        assert!(text.contains(from), "{from}");
        let path = dir.path().join("bad_map.yaml");
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        let mut n = needles.to_vec();
        n.push(path.to_str().unwrap());
        assert_refused(&["simulate", "--overlay", path.to_str().unwrap()], &n);
    }
    // An efficiency cell out of (0, 1], through --set.
    let mut eta = vec!["0.9"; 130];
    eta[3 * 10 + 5] = "1.2";
    let set = format!("motor.efficiency_map.eta=[{}]", eta.join(","));
    assert_refused(
        &[
            "simulate",
            "--overlay",
            LOSS_MAP,
            "--set",
            "motor.efficiency_map.kind=efficiency",
            "--set",
            &set,
        ],
        &["motor.efficiency_map.eta[3][5]", "(0, 1]", "--set"],
    );
}

// ---------------------------------------------------------------- equivalent-circuit battery

/// Hold one cell current for `steps` of `dt`, returning each step's terminal voltage.
fn hold_cell_current(
    p: &Params,
    battery: &mut ev_plant::model::BatteryState,
    rc: &mut ev_plant::model::EcmState,
    current_a: f64,
    dt_s: f64,
    steps: usize,
) -> Vec<f64> {
    let b = &p.battery;
    let cells = f64::from(b.cells_total);
    let mut gains = [ev_plant::model::GainCache::default(); 2];
    (0..steps)
        .map(|_| {
            let source = b.ecm.step_source(battery.soc, rc, &mut gains, dt_s);
            // The power that draws exactly this current from the step's source.
            let cell_power_w =
                (source.open_circuit_v - source.resistance_ohm * current_a) * current_a;
            let out = ev_plant::model::cells::ecm_step(
                b,
                battery,
                rc,
                &source,
                cell_power_w * cells,
                dt_s,
                0.0,
            );
            assert!((out.cell_current_a - current_a).abs() < 1e-12);
            out.cell_voltage_v
        })
        .collect()
}

#[test]
fn ecm_current_step_gives_the_r0_drop_then_both_rc_relaxations_in_closed_form() {
    let p = with(&["battery.model=ecm", "battery.soc_initial=0.7"]);
    let e = &p.battery.ecm;
    let (i, dt) = (2.5, 0.05); // 1C
    let mut battery = ev_plant::model::BatteryState::new(&p.battery);
    let mut rc = ev_plant::model::EcmState::default();
    let on_steps = 6000; // 300 s: 37 τ1, 2.5 τ2
    let loaded = hold_cell_current(&p, &mut battery, &mut rc, i, dt, on_steps);
    let soc_at = |t: f64| 0.7 - i * t / (3600.0 * p.battery.cell_capacity_ah);
    // Mean of exp(−t/τ) over a step, as the model reports a step's mean voltage.
    let mean_decay = |tau: f64| tau * (1.0 - (-dt / tau).exp()) / dt;
    for (n, &v) in loaded.iter().enumerate() {
        let t = n as f64 * dt;
        let expected = e.open_circuit_voltage_v(soc_at(t))
            - e.r0_ohm * i
            - [(e.r1_ohm, e.tau1_s), (e.r2_ohm, e.tau2_s)]
                .iter()
                .map(|&(r, tau)| r * i * (1.0 - (-t / tau).exp() * mean_decay(tau)))
                .sum::<f64>();
        assert!(
            (v - expected).abs() < 1e-9,
            "t = {t} s: {v} V vs {expected} V"
        );
    }
    let ocv0 = e.open_circuit_voltage_v(0.7);
    // The first step: the R0 drop, and almost nothing of the branches yet.
    assert!((ocv0 - loaded[0] - e.r0_ohm * i).abs() < 0.01 * e.r0_ohm * i);
    // After τ1 the fast branch has risen to 1 − 1/e of R1·I (the slow one by far less).
    let k = (e.tau1_s / dt) as usize;
    let ocv = e.open_circuit_voltage_v(soc_at(k as f64 * dt));
    let branch1 =
        ocv - loaded[k] - e.r0_ohm * i - e.r2_ohm * i * (1.0 - (-e.tau1_s / e.tau2_s).exp());
    assert!(
        rel(branch1, e.r1_ohm * i * (1.0 - (-1.0f64).exp())) < 0.01,
        "{branch1}"
    );

    // Load removed: the voltage recovers towards the OCV with the same time constants.
    let soc_off = battery.soc;
    let ocv_off = e.open_circuit_voltage_v(soc_off);
    let v_rc = rc.rc_voltage_v;
    let rest = hold_cell_current(&p, &mut battery, &mut rc, 0.0, dt, 12_000);
    for (n, &v) in rest.iter().enumerate() {
        let t = n as f64 * dt;
        let expected = ocv_off
            - v_rc[0] * (-t / e.tau1_s).exp() * mean_decay(e.tau1_s)
            - v_rc[1] * (-t / e.tau2_s).exp() * mean_decay(e.tau2_s);
        assert!((v - expected).abs() < 1e-9, "rest t = {t} s");
    }
    assert!(
        rest[0] > loaded[on_steps - 1] + 0.99 * e.r0_ohm * i,
        "instant R0 recovery"
    );
    assert!(
        rest.windows(2).all(|w| w[1] >= w[0]),
        "recovery is monotonic"
    );
    assert!(
        ocv_off - rest[rest.len() - 1] < 1e-3,
        "within 1 mV of OCV after 5 τ2"
    );
    assert!(
        ocv_off - rest[0] > 0.5 * (v_rc[0] + v_rc[1]),
        "it did sag first"
    );
}

#[test]
fn ecm_on_a_cycle_closes_the_ledger_and_its_own_energy_balance() {
    let p = with(&["battery.model=ecm"]);
    let b = &p.battery;
    let dt = 0.01;
    let cycle = Cycle::built_in("wltc_class1").unwrap();
    let mut soc_before = b.soc_initial;
    // ∫ OCV·I dt with the OCV of the step's starting SOC, which the model holds over the step.
    let mut chemical_j = 0.0;
    let mut final_rc = [0.0; 2];
    let summary = sim::run(
        &p,
        &cycle,
        &RunOptions {
            dt_s: dt,
            ..RunOptions::default()
        },
        |r| {
            chemical_j += f64::from(b.cells_total)
                * b.ecm.open_circuit_voltage_v(soc_before)
                * r.outputs.battery.cell_current_a
                * dt;
            soc_before = r.outputs.soc;
            final_rc = r.state.ecm.rc_voltage_v;
        },
    )
    .unwrap();
    assert!(summary.ledger_closure_error < 1e-10);
    let stored_j: f64 = [(b.ecm.r1_ohm, b.ecm.tau1_s), (b.ecm.r2_ohm, b.ecm.tau2_s)]
        .iter()
        .zip(final_rc)
        .map(|(&(r, tau), v)| f64::from(b.cells_total) * 0.5 * (tau / r) * v * v)
        .sum();
    let l = &summary.ledger_wh;
    let accounted_j = (l.battery + l.battery_ohmic) * 3600.0 + stored_j;
    assert!(
        rel(accounted_j, chemical_j) < 1e-9,
        "chemical {chemical_j} J vs terminal + heat + stored {accounted_j} J"
    );
    // The branches' heat is in it: more than R0 alone would give.
    assert!(stored_j > 0.0 && l.battery_ohmic > 0.0);
    // Same cycle, same driver: the energy at the terminals is close to the generic model's.
    let (_, generic) = run_all(&with(&[]), &cycle, dt);
    assert!(rel(summary.energy_wh, generic.energy_wh) < 0.01);
    assert!(summary.min_pack_voltage_v != generic.min_pack_voltage_v);
}

#[test]
fn bad_ecm_parameters_are_refused_naming_key_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &[&str])] = &[
        (
            "battery.ecm.r0_ohm=0",
            &["battery.ecm.r0_ohm", "must be > 0"],
        ),
        (
            "battery.ecm.tau2_s=-1",
            &["battery.ecm.tau2_s", "must be > 0"],
        ),
        (
            "battery.ecm.ocv_v=[3.0, 3.5]",
            &["battery.ecm.ocv_v", "has 2 values"],
        ),
        (
            "battery.ecm.ocv_soc=[0.1, 1.0]",
            &["battery.ecm.ocv_soc", "from 0 to 1"],
        ),
    ];
    for (set, needles) in cases {
        let mut args = vec!["simulate", "--set", "battery.model=ecm", "--set", set];
        if set.contains("ocv_soc") {
            args.extend(["--set", "battery.ecm.ocv_v=[3.0, 3.5]"]);
        }
        assert_refused(&args, needles);
    }
    // In a file: a falling OCV, named by its index and the file.
    let path = dir.path().join("ecm.yaml");
    std::fs::write(
        &path,
        "/**:\n  ros__parameters:\n    battery:\n      model: ecm\n      ecm:\n        \
         ocv_soc: [0.0, 0.5, 1.0]\n        ocv_v: [3.0, 3.4, 3.3]\n",
    )
    .unwrap();
    assert_refused(
        &["simulate", "--overlay", path.to_str().unwrap()],
        &[
            path.to_str().unwrap(),
            "battery.ecm.ocv_v[2]",
            "cannot fall",
        ],
    );
    assert_refused(
        &["simulate", "--set", "battery.model=spice"],
        &["battery.model", "unknown variant `spice`"],
    );
}

// ---------------------------------------------------------------- routes

/// Flat 500 m, 1000 m at +5 %, 1000 m at −5 %, flat to 3500 m.
const HILL_PCT: &str = "distance_m,grade_pct\n0,0\n500,5\n1500,-5\n2500,0\n3500,0\n";

/// A constant-speed cycle long enough for the hill: ramp up, cruise, stop.
fn cruise(speed_kmh: f64) -> Cycle {
    let cruise_s = 3700.0 / (speed_kmh / 3.6);
    let text = format!(
        "time_s,speed_kmh\n0,0\n20,{speed_kmh}\n{},{speed_kmh}\n{},0\n",
        20.0 + cruise_s,
        40.0 + cruise_s
    );
    Cycle::parse_csv(&text, "cruise").unwrap()
}

fn on_route(cycle: Cycle, route_csv: &str) -> Cycle {
    cycle.with_route(Route::parse_csv(route_csv, "hill").unwrap())
}

/// The step whose start is nearest to `distance_m`.
fn at_distance(outputs: &[Outputs], distance_m: f64) -> &Outputs {
    outputs
        .iter()
        .min_by(|a, b| {
            (a.distance_m - distance_m)
                .abs()
                .total_cmp(&(b.distance_m - distance_m).abs())
        })
        .unwrap()
}

#[test]
fn climb_raises_battery_power_by_mg_sin_theta_v_over_eta_and_the_descent_brakes() {
    let p = with(&[]);
    let (outputs, summary) = run_all(&p, &on_route(cruise(40.0), HILL_PCT), 0.01);
    let eta = p.vehicle.transmission_efficiency * p.motor.efficiency * p.motor.inverter_efficiency;
    let theta = 0.05f64.atan();
    let (flat, climb, descent) = (
        at_distance(&outputs, 400.0),
        at_distance(&outputs, 1400.0),
        at_distance(&outputs, 2400.0),
    );
    for o in [flat, climb] {
        assert!(o.acceleration_mps2.abs() < 1e-3, "steady: {o:?}");
    }
    assert_eq!(climb.grade_rad, theta);
    let m_g = p.vehicle.mass_kg * GRAVITY_MPS2;
    assert!(rel(climb.grade_force_n, m_g * theta.sin()) < 1e-12);
    // The rise the grade causes, plus the (small) change of road load with the driver's speed error.
    let road_w = |o: &Outputs| (o.aero_force_n + o.rolling_force_n) * o.speed_mps;
    let rise_w = climb.battery.pack_power_w - flat.battery.pack_power_w;
    let expected_w = (m_g * theta.sin() * climb.speed_mps + road_w(climb) - road_w(flat)) / eta;
    assert!(
        rel(rise_w, expected_w) < 0.005,
        "rise {rise_w} W vs M·g·sinθ·v/η {expected_w} W"
    );
    // Downhill the 3 kW regen limit binds and friction takes the rest; the battery charges.
    assert_eq!(descent.grade_rad, -theta);
    assert!(descent.brakes.regen_force_n > 0.0 && descent.brakes.friction_force_n > 0.0);
    assert!(descent.limits.regen_power && descent.battery.pack_power_w < 0.0);
    assert!(summary.ledger_closure_error < 1e-10);
    assert!(summary.max_abs_speed_error_kmh < 2.0);
}

#[test]
fn hills_are_where_the_route_puts_them_whatever_the_speed() {
    for speed_kmh in [25.0, 40.0, 70.0] {
        let dt = 0.01;
        let (outputs, _) = run_all(&with(&[]), &on_route(cruise(speed_kmh), HILL_PCT), dt);
        // The first uphill (downhill) step starts at 500 m (1500 m), to within one step's travel.
        let start_of = |o: &Outputs| o.distance_m - o.speed_mps * dt;
        let travel_m = speed_kmh / 3.6 * dt * 1.05;
        let first_up = outputs.iter().find(|o| o.grade_rad > 0.0).unwrap();
        let first_down = outputs.iter().find(|o| o.grade_rad < 0.0).unwrap();
        for (o, at_m) in [(first_up, 500.0), (first_down, 1500.0)] {
            let start_m = start_of(o);
            assert!(
                (0.0..travel_m).contains(&(start_m - at_m)),
                "{speed_kmh} km/h: grade changes at {start_m} m, not {at_m} m"
            );
        }
    }
}

#[test]
fn route_result_does_not_depend_on_dt() {
    let run = |dt: f64| run_all(&with(&[]), &on_route(cruise(40.0), HILL_PCT), dt).1;
    let (coarse, fine) = (run(0.01), run(0.001));
    assert!(
        rel(coarse.wh_per_km.unwrap(), fine.wh_per_km.unwrap()) < 0.001,
        "{} vs {} Wh/km",
        coarse.wh_per_km.unwrap(),
        fine.wh_per_km.unwrap()
    );
    for (a, b) in [
        (coarse.regen_wh, fine.regen_wh),
        (coarse.friction_brake_wh, fine.friction_brake_wh),
    ] {
        assert!(rel(a, b) < 0.005, "{a} vs {b}");
    }
    // Up and down again: the net grade work is ~0, to within a step's travel on a boundary.
    let m_g_wh = with(&[]).vehicle.mass_kg * GRAVITY_MPS2 / 3600.0;
    assert!(coarse.ledger_wh.grade.abs() < m_g_wh * 0.05 * 0.2);
    assert!(fine.ledger_wh.grade.abs() < m_g_wh * 0.05 * 0.02);
}

#[test]
fn elevation_profile_gives_the_grades_of_its_rise_over_run() {
    // The same hill by elevation: 1000 m of road at atan(5 %) rises 1000·sin θ.
    let rise_m = 1000.0 * 0.05f64.atan().sin();
    let by_elevation = format!(
        "distance_m,elevation_m\n0,100\n500,100\n1500,{}\n2500,100\n3500,100\n",
        100.0 + rise_m
    );
    let route = Route::parse_csv(&by_elevation, "e").unwrap();
    let pct = Route::parse_csv(HILL_PCT, "p").unwrap();
    for d in [
        0.0, 499.0, 500.0, 1000.0, 1499.9, 1500.0, 2499.0, 2500.0, 3600.0,
    ] {
        let (a, b) = (route.grade_rad_at_distance(d), pct.grade_rad_at_distance(d));
        assert!((a - b).abs() < 1e-12, "{d} m: {a} vs {b}");
    }
    let (o_e, s_e) = run_all(&with(&[]), &on_route(cruise(40.0), &by_elevation), 0.01);
    let (_, s_p) = run_all(&with(&[]), &on_route(cruise(40.0), HILL_PCT), 0.01);
    assert!(rel(s_e.wh_per_km.unwrap(), s_p.wh_per_km.unwrap()) < 1e-9);
    assert!(o_e.iter().any(|o| o.grade_rad > 0.0));
}

#[test]
fn bad_route_files_are_refused_with_file_line_and_reason() {
    let cases: &[(&str, &[&str])] = &[
        (
            "distance_m,grade_pct\n0,0\n100,5\n100,3\n",
            &["line 4", "does not increase"],
        ),
        (
            "distance_m,grade_pct\n0,0\n100,150\n",
            &["line 3", "steeper than 45°"],
        ),
        (
            "distance_m,elevation_m\n0,0\n100,80\n",
            &["line 3", "steeper than 45°"],
        ),
        (
            "distance_m,grade_pct\n10,0\n100,5\n",
            &["line 2", "starts at distance_m 0"],
        ),
        (
            "distance_m,slope\n0,0\n100,5\n",
            &["line 1", "missing column `grade_pct`"],
        ),
        (
            "distance_m,grade_pct,elevation_m\n0,0,0\n",
            &["line 1", "not both"],
        ),
        (
            "distance_m,grade_pct\n0,0\n100,abc\n",
            &["line 3", "not a finite number"],
        ),
        ("distance_m,grade_pct\n0,0\n", &["at least 2 points"]),
    ];
    for (text, needles) in cases {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad_route.csv");
        std::fs::write(&path, text).unwrap();
        let mut n = needles.to_vec();
        n.push(path.to_str().unwrap());
        assert_refused(&["simulate", "--route", path.to_str().unwrap()], &n);
    }
    // A route given as the cycle: the error says what to do.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hill.csv");
    std::fs::write(&path, HILL_PCT).unwrap();
    assert_refused(
        &["simulate", "--cycle", path.to_str().unwrap()],
        &["missing column `time_s`", "--route"],
    );
}

// ---------------------------------------------------------------- the comparison command

#[test]
fn compare_battery_prints_both_models_and_writes_the_figure() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("cmp.svg");
    let o = ev_plant(&[
        "simulate",
        "--cycle",
        "wltc_class1",
        "--compare-battery",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8(o.stdout).unwrap();
    let row = |model: &str, table: &str| -> Vec<f64> {
        let section = out.split(table).nth(1).unwrap();
        let line = section.lines().find(|l| l.starts_with(model)).unwrap();
        line.split_whitespace()
            .skip(1)
            .map(|x| x.parse().unwrap())
            .collect()
    };
    // Pulse table: rest, +0, end, off+1, off+10, off+60, off+300 [V].
    let ecm = row("ecm", "load pulse");
    assert!(
        ecm[1] < ecm[0] && ecm[2] < ecm[1],
        "sags under load: {ecm:?}"
    );
    assert!(
        ecm[3] > ecm[2] && ecm[6] > ecm[4],
        "recovers at rest: {ecm:?}"
    );
    // Cycle table: same Wh/km to 1 %, the ECM's branches heat the cells more.
    let (g, e) = (row("generic", "\ncycle"), row("ecm", "\ncycle"));
    assert!(rel(g[0], e[0]) < 0.01 && e[4] > g[4], "{g:?} {e:?}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("load pulse") && text.contains("ecm"));
}
