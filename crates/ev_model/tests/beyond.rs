//! Beyond the paper, in the model: efficiency maps, the equivalent-circuit battery, routes.
//! (Their refusals through the CLI are the root package's tests/beyond.rs.)

use std::path::Path;

use ev_model::config;
use ev_model::cycle::Cycle;
use ev_model::model::{vehicle::GRAVITY_MPS2, MapInterpolation, MapKind, Outputs, Params};
use ev_model::route::Route;
use ev_model::sim::{self, RunOptions, Summary};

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
        MapKind::None | MapKind::Power => unreachable!("a speed x torque map"),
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

/// A `kind: power` map over the safari envelope (peak 30 kW).
fn power_map_params(
    base: &Params,
    power_w: &[f64],
    eta: &[f64],
    eta_generating: &[f64],
    interpolation: MapInterpolation,
) -> Params {
    let mut p = base.clone();
    let map = &mut p.motor.efficiency_map;
    map.kind = MapKind::Power;
    map.power_w = power_w.to_vec();
    map.eta = eta.to_vec();
    map.eta_generating = eta_generating.to_vec();
    map.interpolation = interpolation;
    p.validate().expect("a valid power map");
    p
}

#[test]
fn constant_power_map_equals_the_constant_model_exactly() {
    let base = with(&[]);
    let eta = base.motor.efficiency * base.motor.inverter_efficiency;
    for interpolation in [MapInterpolation::Linear, MapInterpolation::Step] {
        let mapped = power_map_params(
            &base,
            &[0.0, 5000.0, 40000.0],
            &[eta; 3],
            &[],
            interpolation,
        );
        let cycle = Cycle::built_in("us06").unwrap();
        let (out_const, sum_const) = run_all(&base, &cycle, 0.01);
        let (out_map, sum_map) = run_all(&mapped, &cycle, 0.01);
        assert_eq!(sum_const, sum_map, "{interpolation:?}");
        assert!(
            out_const == out_map,
            "{interpolation:?}: per-step outputs differ"
        );
    }
}

#[test]
fn power_map_losses_are_each_steps_power_at_its_step_efficiency() {
    // A step map: 0.80 below 2 kW, 0.90 to 10 kW, 0.95 above; generating 0.85 throughout.
    let axis = [0.0, 2000.0, 10000.0, 40000.0];
    let eta = [0.80, 0.90, 0.95, 0.95];
    let mapped = power_map_params(&with(&[]), &axis, &eta, &[0.85; 4], MapInterpolation::Step);
    let eta_at = |p: f64| match p {
        p if p < 2000.0 => 0.80,
        p if p < 10000.0 => 0.90,
        _ => 0.95,
    };
    let dt = 0.01;
    let (outputs, summary) = run_all(&mapped, &Cycle::built_in("wltc_class1").unwrap(), dt);
    let expected_wh: f64 = outputs
        .iter()
        .map(|o| match o.motor_shaft_power_w {
            p if p > 0.0 => p * (1.0 / eta_at(p) - 1.0),
            p => -p * (1.0 - 0.85),
        })
        .sum::<f64>()
        * dt
        / 3600.0;
    let ledger_wh = summary.ledger_wh.motor_inverter_loss;
    assert!(
        rel(ledger_wh, expected_wh) < 1e-9,
        "ledger {ledger_wh} Wh vs map {expected_wh} Wh"
    );
    assert!(summary.ledger_closure_error < 1e-10);
    // Not vacuous: every step of the map is driven, and regen too.
    for band in [0.0..2000.0, 2000.0..10000.0, 10000.0..40000.0] {
        assert!(outputs
            .iter()
            .any(|o| band.contains(&o.motor_shaft_power_w)));
    }
    assert!(outputs.iter().any(|o| o.motor_shaft_power_w < 0.0));
}

#[test]
fn power_map_keys_are_refused_naming_the_key_and_the_rule() {
    let base = with(&[]);
    let set = |f: &dyn Fn(&mut Params)| {
        let mut p = power_map_params(
            &base,
            &[0.0, 40000.0],
            &[0.9, 0.9],
            &[],
            MapInterpolation::Linear,
        );
        f(&mut p);
        p.validate().unwrap_err().to_string()
    };
    let short = set(&|p| p.motor.efficiency_map.power_w = vec![0.0, 20000.0]);
    assert!(
        short.starts_with("motor.efficiency_map.power_w[1]:"),
        "{short}"
    );
    assert!(short.contains("peak power"), "{short}");
    let count = set(&|p| p.motor.efficiency_map.eta_generating = vec![0.9; 3]);
    assert!(
        count.starts_with("motor.efficiency_map.eta_generating: has 3 values but motor.efficiency_map.power_w has 2"),
        "{count}"
    );
    let cell = set(&|p| p.motor.efficiency_map.eta[1] = 1.2);
    assert!(cell.starts_with("motor.efficiency_map.eta[1]:"), "{cell}");
    let grid = set(&|p| p.motor.efficiency_map.speed_rpm = vec![0.0, 6000.0]);
    assert_eq!(
        grid,
        "motor.efficiency_map.speed_rpm: is not used by a kind power map: leave it out"
    );
    let eta = base.motor.efficiency * base.motor.inverter_efficiency;
    let mut step_grid = map_params(&base, MapKind::Efficiency, |_, _| eta);
    step_grid.motor.efficiency_map.interpolation = MapInterpolation::Step;
    assert_eq!(
        step_grid.validate().unwrap_err().to_string(),
        "motor.efficiency_map.interpolation: is not used by a kind efficiency map: leave it out"
    );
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

// ---------------------------------------------------------------- equivalent-circuit battery

/// Hold one cell current for `steps` of `dt`, returning each step's terminal voltage.
fn hold_cell_current(
    p: &Params,
    battery: &mut ev_model::model::BatteryState,
    rc: &mut ev_model::model::EcmState,
    current_a: f64,
    dt_s: f64,
    steps: usize,
) -> Vec<f64> {
    let b = &p.battery;
    let cells = f64::from(b.cells_total);
    let mut gains = [ev_model::model::GainCache::default(); 2];
    (0..steps)
        .map(|_| {
            let source = b.ecm.step_source(battery.soc, rc, &mut gains, dt_s);
            // The power that draws exactly this current from the step's source.
            let cell_power_w =
                (source.open_circuit_v - source.resistance_ohm * current_a) * current_a;
            let out = ev_model::model::cells::ecm_step(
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
    let mut battery = ev_model::model::BatteryState::new(&p.battery);
    let mut rc = ev_model::model::EcmState::default();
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
