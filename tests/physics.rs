//! The model against physics computable by hand (issue 2's acceptance list).

use ev_plant::config;
use ev_plant::cycle::{self, Cycle};
use ev_plant::model::{self, transmission, vehicle::GRAVITY_MPS2, Inputs, Params, State};
use ev_plant::sim::{self, RunOptions};

fn safari() -> Params {
    config::load(None, "vehicle_plant", &[]).expect("embedded parameters are valid")
}

fn with(overrides: &[&str]) -> Params {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load(None, "vehicle_plant", &overrides).expect("valid overrides")
}

/// One 10 ms step of `p` from `speed_mps` under `inputs`: the state after it and what it did.
fn one_step(p: &Params, speed_mps: f64, inputs: Inputs) -> (State, model::Outputs) {
    let mut state = State::new(p);
    state.speed_mps = speed_mps;
    let out = model::step(p, &mut state, &inputs, 0.01);
    (state, out)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn steady_cruise_battery_power_is_road_load_over_drivetrain_efficiency() {
    let p = safari();
    for speed_kmh in [30.0, 50.0, 80.0] {
        let v = speed_kmh / 3.6;
        let road_load_n = p.vehicle.aero_force_n(v) + p.vehicle.rolling_force_n(v, 0.0);
        // Accelerator that balances road load exactly: F_T = a·T_max·G·η_T/R_w.
        let accelerator =
            road_load_n / transmission::tractive_force_n(&p.vehicle, p.motor.max_torque_nm);
        let mut state = State::new(&p);
        state.speed_mps = v;
        let out = model::step(
            &p,
            &mut state,
            &Inputs {
                accelerator,
                brake: 0.0,
                grade_rad: 0.0,
            },
            0.01,
        );
        let eta =
            p.vehicle.transmission_efficiency * p.motor.efficiency * p.motor.inverter_efficiency;
        let expected_w = road_load_n * v / eta + p.auxiliary.power_w;
        assert!(
            out.acceleration_mps2.abs() < 1e-9,
            "cruise is steady: a = {}",
            out.acceleration_mps2
        );
        assert!(
            rel(out.battery.pack_power_w, expected_w) < 1e-3,
            "{speed_kmh} km/h: battery {} W vs hand {} W",
            out.battery.pack_power_w,
            expected_w
        );
    }
}

/// Reference solution of the coast-down ODE `M·δ·dv/dt = −(½ρC_dA·v² + C_rr(v)·M·g)`, RK4 with a
/// step 100 times smaller than the model's.
fn coast_down_reference(p: &Params, v0: f64, duration_s: f64) -> (f64, f64) {
    let m_eff = p.vehicle.effective_mass_kg();
    let accel = |v: f64| -(p.vehicle.aero_force_n(v) + p.vehicle.rolling_force_n(v, 0.0)) / m_eff;
    let h = 1e-4;
    let (mut v, mut x) = (v0, 0.0);
    for _ in 0..(duration_s / h).round() as usize {
        let k1v = accel(v);
        let k2v = accel(v + 0.5 * h * k1v);
        let k3v = accel(v + 0.5 * h * k2v);
        let k4v = accel(v + h * k3v);
        x += h / 6.0 * (v + 2.0 * (v + 0.5 * h * k1v) + 2.0 * (v + 0.5 * h * k2v) + (v + h * k3v));
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    (v, x)
}

#[test]
fn coast_down_matches_the_integrated_aero_and_rolling_ode() {
    let p = safari();
    let v0 = 80.0 / 3.6;
    let mut state = State::new(&p);
    state.speed_mps = v0;
    let dt = 0.01;
    for _ in 0..6000 {
        model::step(&p, &mut state, &Inputs::default(), dt);
    }
    let (v_ref, x_ref) = coast_down_reference(&p, v0, 60.0);
    assert!(
        rel(state.speed_mps, v_ref) < 1e-3,
        "speed {} vs {}",
        state.speed_mps,
        v_ref
    );
    assert!(
        rel(state.distance_m, x_ref) < 1e-3,
        "distance {} vs {}",
        state.distance_m,
        x_ref
    );
    // And it really slowed down: the test is not vacuous.
    assert!(v_ref < 0.8 * v0);
}

#[test]
fn constant_current_discharge_follows_the_closed_form_generic_model() {
    let p = safari();
    let b = &p.battery;
    let cell_current_a = 2.5; // 1C
    let dt = 0.1;
    let mut state = model::BatteryState {
        soc: 1.0,
        filtered_current_a: 0.0,
    };
    let gain = model::low_pass_gain(dt, b.current_filter_tau_s);
    for k in 0..20_000 {
        let voc = b.cell_open_circuit_voltage_v(state.soc, state.filtered_current_a);
        // The cell power that draws exactly the chosen current.
        let cell_power_w = (voc - b.cell_r0_ohm * cell_current_a) * cell_current_a;
        let step = model::battery::step(
            b,
            &mut state,
            voc,
            cell_power_w * f64::from(b.cells_total),
            dt,
            gain,
        );
        // Closed form at the start of this step, t = k·dt.
        let t = k as f64 * dt;
        let it = cell_current_a * t / 3600.0;
        let i_star = cell_current_a * (1.0 - (-t / b.current_filter_tau_s).exp());
        let q = b.cell_capacity_ah;
        let k_pol = b.cell_k_v_per_ah * q / (q - it);
        let v_closed = b.cell_e0_v - k_pol * it + b.cell_a_v * (-b.cell_b_per_ah * it).exp()
            - k_pol * i_star
            - b.cell_r0_ohm * cell_current_a;
        assert!((step.cell_current_a - cell_current_a).abs() < 1e-9);
        assert!(
            (step.cell_voltage_v - v_closed).abs() < 1e-9,
            "t = {t}: {} vs {v_closed}",
            step.cell_voltage_v
        );
    }
    // 2000 s at 1C took 2000/3600 of the charge.
    assert!(
        (state.soc - (1.0 - 2000.0 / 3600.0)).abs() < 1e-9,
        "soc {}",
        state.soc
    );
}

#[test]
fn charge_form_is_used_when_the_filtered_current_is_negative() {
    let b = safari().battery;
    let soc = 0.5;
    let it = 0.5 * b.cell_capacity_ah;
    let i_star = -2.0;
    let expected = b.cell_e0_v
        - b.cell_k_v_per_ah * b.cell_capacity_ah / (b.cell_capacity_ah - it) * it
        + b.cell_a_v * (-b.cell_b_per_ah * it).exp()
        - b.cell_k_v_per_ah * b.cell_capacity_ah / (it + 0.1 * b.cell_capacity_ah) * i_star;
    assert!((b.cell_open_circuit_voltage_v(soc, i_star) - expected).abs() < 1e-12);
}

#[test]
fn coulomb_counting_is_exact_over_a_cycle() {
    let p = safari();
    let c = Cycle::built_in("wltc_class1").unwrap();
    let mut charge_ah = 0.0;
    let summary = sim::run(&p, &c, &RunOptions::default(), |r| {
        charge_ah += r.outputs.battery.pack_current_a * 0.01 / 3600.0;
    })
    .unwrap();
    let soc_drop = summary.soc_start - summary.soc_end;
    let expected = charge_ah / p.battery.nominal_capacity_ah;
    assert!(
        (soc_drop - expected).abs() < 1e-12,
        "{soc_drop} vs {expected}"
    );
    assert!(soc_drop > 0.005);
}

#[test]
fn standing_vehicle_does_not_creep_with_brake_or_no_command() {
    let uphill = with(&["road.grade_deg=3.0"]);
    for (p, name) in [(safari(), "flat"), (uphill, "3 degrees uphill")] {
        for inputs in [
            Inputs::default(),
            Inputs {
                brake: 0.3,
                ..Inputs::default()
            },
            Inputs {
                brake: 1.0,
                ..Inputs::default()
            },
        ] {
            let mut state = State::new(&p);
            for _ in 0..1000 {
                let out = model::step(&p, &mut state, &inputs, 0.01);
                assert_eq!(out.speed_mps, 0.0, "{name}: {inputs:?}");
            }
            assert_eq!(state.distance_m, 0.0, "{name}: {inputs:?}");
        }
    }
}

#[test]
fn braking_to_rest_stops_exactly_at_zero_within_a_step() {
    let p = safari();
    let mut state = State::new(&p);
    state.speed_mps = 10.0;
    for _ in 0..500 {
        let out = model::step(
            &p,
            &mut state,
            &Inputs {
                brake: 0.5,
                ..Inputs::default()
            },
            0.01,
        );
        assert!(out.speed_mps >= 0.0);
    }
    assert_eq!(state.speed_mps, 0.0);
    // Stopping distance v²/(2·a) with the brake and resistances of the model is bounded by the
    // brake force alone: ≤ v²·M·δ/(2·0.5·φ·M·g).
    let bound = 100.0 * p.vehicle.effective_mass_kg() / (2.0 * 0.5 * p.vehicle.max_brake_force_n());
    assert!(state.distance_m <= bound, "{} > {bound}", state.distance_m);
    assert!(state.ledger.closure_error() < 1e-9);
}

#[test]
fn vehicle_starts_only_when_traction_beats_rolling_resistance() {
    let p = safari();
    let rolling_n = p.vehicle.rolling_force_n(0.0, 0.0);
    let full_n = transmission::tractive_force_n(&p.vehicle, p.motor.max_torque_nm);
    let threshold = rolling_n / full_n;
    let mut state = State::new(&p);
    model::step(
        &p,
        &mut state,
        &Inputs {
            accelerator: 0.9 * threshold,
            ..Inputs::default()
        },
        0.01,
    );
    assert_eq!(state.speed_mps, 0.0);
    model::step(
        &p,
        &mut state,
        &Inputs {
            accelerator: 1.1 * threshold,
            ..Inputs::default()
        },
        0.01,
    );
    assert!(state.speed_mps > 0.0);
}

#[test]
fn regen_never_exceeds_its_power_limit_and_friction_takes_the_rest() {
    let p = safari();
    let c = Cycle::built_in("wltc_class3b").unwrap();
    let mut max_regen_w: f64 = 0.0;
    let mut saw_limit = false;
    sim::run(&p, &c, &RunOptions::default(), |r| {
        let regen_shaft_w = -r.outputs.motor_shaft_power_w.min(0.0);
        max_regen_w = max_regen_w.max(regen_shaft_w);
        if r.outputs.limits.regen_power {
            saw_limit = true;
            assert!(r.outputs.brakes.friction_fraction > 0.0);
        }
        let b = &r.outputs.brakes;
        assert!((b.regen_fraction + b.friction_fraction - r.outputs.brake).abs() < 1e-12);
    })
    .unwrap();
    assert!(
        max_regen_w <= p.brakes.max_regen_power_w * (1.0 + 1e-12),
        "regen {max_regen_w} W"
    );
    assert!(
        max_regen_w > 0.9 * p.brakes.max_regen_power_w,
        "the limit is reached on WLTC: {max_regen_w} W"
    );
    assert!(saw_limit);
}

#[test]
fn series_braking_gives_a_light_brake_entirely_to_the_motor() {
    // The paper's eq. 13 read literally would always leave 1 − η_T to friction.
    let p = safari();
    let (_, out) = one_step(
        &p,
        10.0,
        Inputs {
            brake: 0.01,
            ..Inputs::default()
        },
    );
    assert_eq!(out.brakes.friction_fraction, 0.0);
    assert_eq!(out.brakes.regen_fraction, 0.01);
    assert!(out.motor_torque_nm < 0.0);
    assert!(
        out.battery.pack_power_w < 0.0,
        "regen charges: {} W",
        out.battery.pack_power_w
    );
}

#[test]
fn regen_stops_when_the_battery_is_full() {
    let p = with(&["battery.soc_initial=1.0", "battery.soc_max=1.0"]);
    let (_, out) = one_step(
        &p,
        15.0,
        Inputs {
            brake: 0.05,
            ..Inputs::default()
        },
    );
    assert!(out.limits.battery_full);
    assert_eq!(out.brakes.regen_fraction, 0.0);
    assert_eq!(out.brakes.friction_fraction, 0.05);
    assert_eq!(out.battery.pack_power_w, p.auxiliary.power_w);
}

#[test]
fn empty_battery_cuts_traction() {
    let p = with(&["battery.soc_initial=0.13"]);
    let (state, out) = one_step(
        &p,
        0.0,
        Inputs {
            accelerator: 1.0,
            ..Inputs::default()
        },
    );
    assert!(out.limits.battery_empty);
    assert_eq!(out.motor_torque_nm, 0.0);
    assert_eq!(state.speed_mps, 0.0);
}

#[test]
fn battery_power_limit_is_enforced_and_flagged() {
    // A pack of 30 cells cannot feed a 30 kW motor: V_oc²/4R0 ≈ 270 W per cell.
    let p = with(&[
        "battery.cells_total=30",
        "battery.cells_parallel=1",
        "battery.nominal_capacity_ah=2.5",
        "auxiliary.power_w=0.0",
    ]);
    let (state, out) = one_step(
        &p,
        20.0,
        Inputs {
            accelerator: 1.0,
            ..Inputs::default()
        },
    );
    let voc = p
        .battery
        .cell_open_circuit_voltage_v(p.battery.soc_initial, 0.0);
    let max_w = p.battery.max_pack_power_w(voc);
    assert!(out.limits.battery_power);
    assert!(
        out.battery.pack_power_w <= max_w * (1.0 + 1e-12),
        "{} > {max_w}",
        out.battery.pack_power_w
    );
    assert!(out.battery.pack_power_w > 0.99 * max_w);
    assert!(out.battery.pack_voltage_v.is_finite() && out.battery.pack_current_a.is_finite());
    assert!(state.ledger.closure_error() < 1e-9);
}

#[test]
fn motor_torque_stays_inside_the_envelope() {
    let p = safari();
    let c = Cycle::built_in("us06").unwrap();
    sim::run(&p, &c, &RunOptions::default(), |r| {
        let o = r.outputs;
        let envelope = p.motor.available_torque_nm(o.motor_speed_rpm).0;
        assert!(
            o.motor_torque_nm <= envelope + 1e-9,
            "{} > {envelope} at {} rpm",
            o.motor_torque_nm,
            o.motor_speed_rpm
        );
        assert!(-o.motor_torque_nm <= envelope + 1e-9);
    })
    .unwrap();
}

#[test]
fn driver_never_presses_both_pedals() {
    let p = safari();
    for name in ["wltc_class3b", "us06", "udds"] {
        let c = Cycle::built_in(name).unwrap();
        let mut both = 0;
        sim::run(&p, &c, &RunOptions::default(), |r| {
            both += usize::from(r.pedals.accelerator > 0.0 && r.pedals.brake > 0.0);
        })
        .unwrap();
        assert_eq!(both, 0, "{name}");
    }
}

#[test]
fn energy_ledger_closes_on_every_built_in_cycle() {
    let p = safari();
    for (name, _) in cycle::built_in_names() {
        let c = Cycle::built_in(name).unwrap();
        let s = sim::run(&p, &c, &RunOptions::default(), |_| {}).unwrap();
        assert!(
            s.ledger_closure_error < 1e-4,
            "{name}: {}",
            s.ledger_closure_error
        );
        // The sum of the parts is not trivially the whole: check the big items are there.
        let l = &s.ledger_wh;
        assert!(
            l.aero > 0.0
                && l.rolling > 0.0
                && l.motor_inverter_loss > 0.0
                && l.drivetrain_loss > 0.0
        );
        assert!(
            l.kinetic.abs() < 1.0,
            "{name} ends at rest: kinetic {} Wh",
            l.kinetic
        );
        // Battery chemistry: ohmic loss is small but present.
        assert!(l.battery_ohmic > 0.0 && l.battery_ohmic < 0.05 * l.battery);
    }
}

#[test]
fn consumption_converges_in_dt() {
    let p = safari();
    let c = Cycle::built_in("wltc_class3b").unwrap();
    let run = |dt| {
        sim::run(
            &p,
            &c,
            &RunOptions {
                dt_s: dt,
                ..RunOptions::default()
            },
            |_| {},
        )
        .unwrap()
    };
    let coarse = run(0.01);
    let fine = run(0.001);
    let diff = rel(coarse.wh_per_km.unwrap(), fine.wh_per_km.unwrap());
    assert!(
        diff < 0.005,
        "{} vs {} Wh/km ({:.3} %)",
        coarse.wh_per_km.unwrap(),
        fine.wh_per_km.unwrap(),
        100.0 * diff
    );
}

#[test]
fn driver_follows_wltc_class1_within_2_kmh() {
    // Class 1 never asks more than this vehicle's 30 kW can give.
    let p = safari();
    let c = Cycle::built_in("wltc_class1").unwrap();
    let s = sim::run(&p, &c, &RunOptions::default(), |_| {}).unwrap();
    assert!(
        s.max_abs_speed_error_kmh < 2.0,
        "{} km/h",
        s.max_abs_speed_error_kmh
    );
    assert_eq!(s.off_cycle.time_s, 0.0);
}

#[test]
fn off_cycle_time_on_wltc_class3b_is_bound_by_the_motor() {
    let p = safari();
    let c = Cycle::built_in("wltc_class3b").unwrap();
    let s = sim::run(&p, &c, &RunOptions::default(), |_| {}).unwrap();
    let o = &s.off_cycle;
    assert!(o.time_s > 60.0, "the extra-high phase is beyond 30 kW");
    assert!(o.no_limit_s < 0.05 * o.time_s, "{o:?}");
}

#[test]
fn until_empty_drives_to_the_lower_soc_limit() {
    let p = safari();
    let c = Cycle::built_in("wltc_class1").unwrap();
    let s = sim::run(
        &p,
        &c,
        &RunOptions {
            until_empty: true,
            ..RunOptions::default()
        },
        |_| {},
    )
    .unwrap();
    let driven = s.driven_range_km.expect("the battery empties");
    assert!(s.soc_end <= p.battery.soc_min + 1e-6);
    assert!(s.laps > 5);
    // Driven range and the estimate agree to within the voltage-versus-nominal difference.
    assert!(
        rel(driven, s.range_km.unwrap()) < 0.1,
        "driven {driven} km vs estimate {} km",
        s.range_km.unwrap()
    );
}

#[test]
fn grade_costs_m_g_sin_theta_v_over_eta() {
    let flat = safari();
    let hill = with(&["road.grade_deg=2.0"]);
    let v = 40.0 / 3.6;
    let run = |p: &Params| {
        let road_n = p.vehicle.aero_force_n(v)
            + p.vehicle.rolling_force_n(v, p.road.grade_deg.to_radians())
            + p.vehicle.grade_force_n(p.road.grade_deg.to_radians());
        let a = road_n / transmission::tractive_force_n(&p.vehicle, p.motor.max_torque_nm);
        let mut s = State::new(p);
        s.speed_mps = v;
        model::step(
            p,
            &mut s,
            &Inputs {
                accelerator: a,
                ..Inputs::default()
            },
            0.01,
        )
        .battery
        .pack_power_w
    };
    let theta = 2.0_f64.to_radians();
    let eta = 0.85 * 0.97 * 0.98; // Table 1's η_T·η_M·η_I
    let extra = flat.vehicle.mass_kg * GRAVITY_MPS2 * theta.sin() * v / eta;
    let rolling_change = flat.vehicle.rolling_force_n(v, 0.0) * (1.0 - theta.cos()) * v / eta;
    assert!(rel(run(&hill) - run(&flat), extra - rolling_change) < 1e-6);
}

/// Regression (found by the property test): braking lightly down a steep hill, the vehicle speeds
/// up within the step, so a regen torque set from the start speed pushed more than the limit
/// through the motor at the step's mean speed.
#[test]
fn regen_power_limit_holds_when_speeding_up_downhill_while_braking() {
    let p = with(&["road.grade_deg=-12.0"]);
    let mut state = State::new(&p);
    state.speed_mps = 12.0;
    let dt = 0.02;
    for _ in 0..200 {
        let before = state.speed_mps;
        let out = model::step(
            &p,
            &mut state,
            &Inputs {
                brake: 0.12,
                ..Inputs::default()
            },
            dt,
        );
        assert!(state.speed_mps > before, "the hill wins over this brake");
        let regen_w = -out.motor_shaft_power_w;
        assert!(
            regen_w <= p.brakes.max_regen_power_w * (1.0 + 1e-12),
            "{regen_w} W"
        );
        assert!(out.limits.regen_power);
        assert!((out.brakes.regen_fraction + out.brakes.friction_fraction - 0.12).abs() < 1e-12);
    }
    assert!(state.ledger.closure_error() < 1e-9);
}

/// `step` (gain from the state's cache) and `step_prepared` (gain computed once) are one model:
/// bit-identical outputs and states over a drive with launches, braking and the battery limit.
#[test]
fn step_and_step_prepared_are_bit_identical() {
    for p in [
        safari(),
        with(&["battery.cell_r0_ohm=0.25"]),
        with(&["battery.model=ecm"]),
    ] {
        let dt = 0.01;
        let prepared = model::Prepared::new(&p, dt);
        let (mut a, mut b) = (State::new(&p), State::new(&p));
        for k in 0..6000u32 {
            let phase = (k / 500) % 4;
            let inputs = Inputs {
                accelerator: if phase < 2 { 1.0 } else { 0.0 },
                brake: if phase == 3 { 0.4 } else { 0.0 },
                grade_rad: if phase == 1 { 0.03 } else { 0.0 },
            };
            let out_a = model::step(&p, &mut a, &inputs, dt);
            let out_b = model::step_prepared(&p, &prepared, &mut b, &inputs);
            assert_eq!(format!("{out_a:?}"), format!("{out_b:?}"), "step {k}");
            // (`step` also fills the state's gain cache, which `step_prepared` does not use.)
            let physical = |s: &State| {
                format!(
                    "{:?}",
                    (s.speed_mps, s.distance_m, s.battery, s.ledger, s.ecm)
                )
            };
            assert_eq!(physical(&a), physical(&b), "step {k}");
        }
        assert!(a.distance_m > 100.0 && a.ledger.regen_recovered_j > 0.0);
    }
}
