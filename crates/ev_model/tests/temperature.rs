//! Battery temperature (docs/model.md, "Battery temperature"): the Arrhenius cell against its
//! closed form, the lumped thermal model against its exponential, the heat in the ledger, the
//! refusals, and the paper's vehicle unchanged while temperature is not asked for.

use ev_model::cycle::Cycle;
use ev_model::model::{self, thermal, Caches, Params, State};
use ev_model::sim::{self, RunOptions, Summary};

mod common;

use common::{refusal, with};

fn wltc(p: &Params) -> (Summary, State) {
    let c = Cycle::built_in("wltc_class1").unwrap();
    let drive = sim::drive(p, &c, &RunOptions::default(), |_| {}).unwrap();
    let summary = drive.summary(p, &c);
    (summary, drive.state().clone())
}

const EFFECTS: &str = "battery.temperature_effects.model=arrhenius";
const LUMPED: &str = "battery.thermal.model=lumped";

#[test]
fn arrhenius_cell_is_table_2_at_the_nominal_ambient_and_the_second_set_at_the_second() {
    let p = with(&[EFFECTS]);
    let b = &p.battery;
    let e = &b.temperature_effects;
    let a = b.arrhenius().expect("effects on");
    let t1 = e.nominal_ambient_c;
    let at_t1 = b.nominal_cell().at(Some(&a), t1, t1);
    assert_eq!(at_t1.r0_ohm, b.cell_r0_ohm, "R(T1) = R0 exactly");
    assert_eq!(at_t1.k_v_per_ah, b.cell_k_v_per_ah);
    assert_eq!(at_t1.e0_v, b.cell_e0_v);
    assert_eq!(at_t1.capacity_ah, b.cell_capacity_ah);

    let t2 = e.second_ambient_c;
    let at_t2 = b.nominal_cell().at(Some(&a), t2, t2);
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.abs();
    assert!(close(at_t2.r0_ohm, e.cell_r0_ohm), "{}", at_t2.r0_ohm);
    assert!(close(at_t2.k_v_per_ah, e.cell_k_v_per_ah));
    assert!(close(at_t2.e0_v, e.cell_e0_v));
    assert!(close(at_t2.capacity_ah, e.cell_capacity_ah));

    // Between and beyond: R(T) = R0·(R2/R0)^((1/T − 1/T1)/(1/T2 − 1/T1)), by hand in kelvin.
    for t_c in [-20.0, 10.0, 40.0] {
        let inv = |c: f64| 1.0 / (c + 273.15);
        let share = (inv(t_c) - inv(t1)) / (inv(t2) - inv(t1));
        let expected = b.cell_r0_ohm * (e.cell_r0_ohm / b.cell_r0_ohm).powf(share);
        let got = b.nominal_cell().at(Some(&a), t_c, t1).r0_ohm;
        assert!(
            (got - expected).abs() < 1e-15,
            "{t_c} °C: {got} vs {expected}"
        );
    }
    // The default second set doubles R0 at 0 °C: colder is more resistive, warmer less.
    let r = |t_c: f64| b.nominal_cell().at(Some(&a), t_c, t1).r0_ohm;
    assert!(r(-20.0) > r(0.0) && r(0.0) > r(25.0) && r(25.0) > r(40.0));
}

#[test]
fn lumped_cell_under_constant_heat_follows_the_exponential_of_r_th_and_tau() {
    let p = with(&[LUMPED, "environment.ambient_temperature_c=20"]);
    let t = &p.battery.thermal;
    let cells = p.battery.cells_total;
    // A 3C pulse through every cell: q = N·R0·I².
    let current_a = 3.0 * p.battery.cell_capacity_ah;
    let pack_heat_w = f64::from(cells) * p.battery.cell_r0_ohm * current_a * current_a;
    let settled_rise_c = pack_heat_w / f64::from(cells) * t.cell_thermal_resistance_k_per_w;
    for dt_s in [0.01, 1.0, 60.0] {
        let gain = model::low_pass_gain(dt_s, t.time_constant_s);
        let mut cell_c = 20.0;
        let steps = (1200.0 / dt_s) as u64;
        let mut stored_j = 0.0;
        for k in 1..=steps {
            stored_j +=
                thermal::step(t, cells, 20.0, &mut cell_c, pack_heat_w, 0.0, dt_s, gain).stored_j;
            let t_s = k as f64 * dt_s;
            let expected = 20.0 + settled_rise_c * (1.0 - (-t_s / t.time_constant_s).exp());
            assert!(
                (cell_c - expected).abs() < 1e-9,
                "dt {dt_s} s, t {t_s} s: {cell_c} vs {expected}"
            );
        }
        // The stored heat is the heat capacity times the rise.
        let capacity_j_per_k =
            f64::from(cells) * t.time_constant_s / t.cell_thermal_resistance_k_per_w;
        assert!((stored_j - capacity_j_per_k * (cell_c - 20.0)).abs() < 1e-6 * stored_j);
    }
}

#[test]
fn a_pulse_from_the_pack_heats_the_cells_as_the_exponential_of_its_ohmic_heat() {
    let p = with(&[LUMPED, "environment.ambient_temperature_c=10"]);
    let mut state = State::new(&p);
    let mut caches = Caches::default();
    assert_eq!(state.battery_temperature_c, 10.0, "starts at the ambient");
    let (dt_s, pulse_s) = (0.1, 900.0);
    let power_w = 40_000.0;
    let mut heat_w = Vec::new();
    for _ in 0..(pulse_s / dt_s) as usize {
        let out = model::step_battery(&p, &mut state, &mut caches, power_w, dt_s);
        heat_w.push(out.ohmic_loss_w);
    }
    // The current drifts a little as the SOC falls; the exponential of the mean heat.
    let t = &p.battery.thermal;
    let mean_w = heat_w.iter().sum::<f64>() / heat_w.len() as f64;
    let per_cell_w = mean_w / f64::from(p.battery.cells_total);
    let expected = 10.0
        + per_cell_w
            * t.cell_thermal_resistance_k_per_w
            * (1.0 - (-pulse_s / t.time_constant_s).exp());
    let rise = state.battery_temperature_c - 10.0;
    assert!(rise > 1.0, "a 40 kW pulse warms the pack: {rise} K");
    assert!(
        (state.battery_temperature_c - expected).abs() < 0.01 * rise,
        "{} vs {expected}",
        state.battery_temperature_c
    );
}

#[test]
fn the_ledger_carries_the_cells_heat_and_still_closes() {
    let p = with(&[
        LUMPED,
        EFFECTS,
        "environment.ambient_temperature_c=0",
        "battery.temperature_initial_c=5",
        // E0 rises 0.64 mV/K: a reversible term.
        "battery.temperature_effects.cell_e0_v=3.35",
    ]);
    let (s, state) = wltc(&p);
    let l = &state.ledger;
    assert!(s.ledger_closure_error < 1e-12, "{}", s.ledger_closure_error);
    assert!(l.heat_closure_error() < 1e-12, "{}", l.heat_closure_error());
    // What the heat capacity holds is N·C·ΔT, computed from the temperatures alone.
    let t = &p.battery.thermal;
    let capacity_j_per_k = f64::from(p.battery.cells_total) * t.cell_heat_capacity_j_per_k();
    let stored_j = capacity_j_per_k * (state.battery_temperature_c - 5.0);
    assert!(
        (l.battery_heat_stored_j - stored_j).abs() < 1e-12 * stored_j.abs(),
        "{} vs {stored_j}",
        l.battery_heat_stored_j
    );
    // Heat is the ohmic loss plus the reversible term, −I·T·∂E/∂T: with ∂E/∂T > 0 a drive that
    // discharges on balance absorbs some of its ohmic heat.
    assert!(l.battery_ohmic_j > 0.0 && l.battery_heat_j < l.battery_ohmic_j);
    let (s_no_rev, state_no_rev) = wltc(&with(&[LUMPED, EFFECTS]));
    let l0 = &state_no_rev.ledger;
    assert!(s_no_rev.ledger_closure_error < 1e-12);
    assert_eq!(
        l0.battery_heat_j, l0.battery_ohmic_j,
        "no reversible term with E0 flat"
    );

    let temp = s.temperature.expect("temperature modelled");
    assert_eq!(temp.battery_temperature_start_c, 5.0);
    assert_eq!(temp.battery_temperature_end_c, state.battery_temperature_c);
    assert!(temp.battery_temperature_max_c >= temp.battery_temperature_end_c);
    assert!((temp.battery_heat_wh - l.battery_heat_j / 3600.0).abs() < 1e-12);
    let json = serde_json::to_value(&s).unwrap();
    for key in [
        "battery_temperature_start_c",
        "battery_temperature_max_c",
        "battery_temperature_end_c",
        "battery_heat_wh",
    ] {
        assert!(json[key].is_number(), "{key} in the summary");
    }
    assert!(json["ledger_wh"]["battery_heat_to_ambient"].is_number());
}

#[test]
fn a_cold_pack_gives_less_charge_per_km_than_a_warm_one() {
    let soc_used = |ambient: &str| {
        let set = format!("environment.ambient_temperature_c={ambient}");
        let (s, _) = wltc(&with(&[LUMPED, EFFECTS, &set]));
        s.soc_start - s.soc_end
    };
    let (cold, nominal, warm) = (soc_used("-10"), soc_used("25"), soc_used("40"));
    assert!(cold > nominal && nominal > warm, "{cold} {nominal} {warm}");
}

#[test]
fn temperatures_thermal_resistances_and_second_sets_out_of_bounds_are_refused_by_key() {
    let cases: &[(&[&str], &str, &str)] = &[
        (
            &["environment.ambient_temperature_c=-61"],
            "environment.ambient_temperature_c",
            "-60",
        ),
        (
            &["battery.temperature_initial_c=81"],
            "battery.temperature_initial_c",
            "80",
        ),
        (
            &["battery.thermal.cell_thermal_resistance_k_per_w=0"],
            "battery.thermal.cell_thermal_resistance_k_per_w",
            "> 0",
        ),
        (
            &["battery.thermal.time_constant_s=-5"],
            "battery.thermal.time_constant_s",
            "> 0",
        ),
        (
            &[EFFECTS, "battery.temperature_effects.cell_r0_ohm=-0.01"],
            "battery.temperature_effects.cell_r0_ohm",
            "> 0",
        ),
        (
            &[EFFECTS, "battery.temperature_effects.cell_k_v_per_ah=0"],
            "battery.temperature_effects.cell_k_v_per_ah",
            "> 0",
        ),
        (
            // 2.5 Ah at 25 °C and 0.5 Ah at 0 °C: negative below −6 °C.
            &[EFFECTS, "battery.temperature_effects.cell_capacity_ah=0.5"],
            "battery.temperature_effects.cell_capacity_ah",
            "-60",
        ),
        (
            &[EFFECTS, "battery.temperature_effects.second_ambient_c=25"],
            "battery.temperature_effects.second_ambient_c",
            "differ",
        ),
        (
            &[EFFECTS, "battery.model=ecm"],
            "battery.temperature_effects.model",
            "generic",
        ),
        (&["battery.thermal.model=hot"], "battery.thermal.model", ""),
    ];
    for (overrides, key, says) in cases {
        let (got_key, message) = refusal(overrides);
        assert_eq!(got_key.as_deref(), Some(*key), "{overrides:?}: {message}");
        assert!(message.contains(says), "{overrides:?}: {message}");
    }
}

#[test]
fn without_temperature_asked_for_the_run_is_the_papers_and_reports_no_temperature() {
    let default = with(&[]);
    assert!(!default.models_temperature());
    let (s0, state0) = wltc(&default);
    assert!(s0.temperature.is_none() && s0.ledger_wh.battery_heat.is_none());
    let json = serde_json::to_value(&s0).unwrap();
    assert!(json.get("battery_temperature_max_c").is_none());
    assert!(json["ledger_wh"].get("battery_heat").is_none());

    // Another ambient without a thermal model or effects changes nothing but the reported state.
    let (s1, state1) = wltc(&with(&["environment.ambient_temperature_c=35"]));
    assert_eq!(state1.battery_temperature_c, 35.0);
    // The effects at the nominal ambient with the thermal model off: the same cell, bit for bit.
    let (s2, state2) = wltc(&with(&[EFFECTS]));
    for (s, state) in [(&s1, &state1), (&s2, &state2)] {
        assert_eq!(s.energy_wh.to_bits(), s0.energy_wh.to_bits());
        assert_eq!(state.battery.soc.to_bits(), state0.battery.soc.to_bits());
        assert_eq!(state.speed_mps.to_bits(), state0.speed_mps.to_bits());
        assert_eq!(state.ledger.battery_ohmic_j, state0.ledger.battery_ohmic_j);
    }
    // Effects on, thermal off: the cells stay at the ambient, their heat all goes to it.
    assert_eq!(state2.battery_temperature_c, 25.0);
    assert_eq!(state2.ledger.battery_heat_stored_j, 0.0);
}

#[test]
fn the_step_with_its_constants_prepared_and_from_the_caches_agree_bit_for_bit() {
    let p = with(&[LUMPED, EFFECTS, "environment.ambient_temperature_c=-5"]);
    let dt_s = 0.01;
    let prepared = model::Prepared::new(&p, dt_s);
    let (mut a, mut b) = (State::new(&p), State::new(&p));
    let (mut ca, mut cb) = (Caches::default(), Caches::default());
    for k in 0..20_000u32 {
        // Full pedal, then coasting, then braking, in turns.
        let phase = (k / 2000) % 3;
        let inputs = model::Inputs {
            accelerator: if phase == 0 { 1.0 } else { 0.0 },
            brake: if phase == 2 { 0.3 } else { 0.0 },
            grade_rad: 0.0,
        };
        model::step(&p, &mut a, &mut ca, &inputs, dt_s);
        model::step_prepared(&p, &prepared, &mut b, &mut cb, &inputs);
    }
    assert_eq!(a, b);
    assert!(a.battery_temperature_c > -5.0, "the drive warmed the pack");
}

#[test]
fn the_equivalent_circuit_heats_the_lumped_pack_with_its_resistors_heat() {
    let p = with(&["battery.model=ecm", LUMPED]);
    let (s, state) = wltc(&p);
    let l = &state.ledger;
    assert_eq!(
        l.battery_heat_j, l.battery_ohmic_j,
        "no reversible term in the ECM"
    );
    assert!(s.ledger_closure_error < 1e-12 && l.heat_closure_error() < 1e-12);
    let t = s.temperature.expect("modelled");
    assert!(t.battery_temperature_end_c > 25.0);
}
