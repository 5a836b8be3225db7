//! Cabin and climate control (docs/model.md, "Cabin and climate control"): the lumped cabin
//! against its exponential, the controller's limits, the ledger closing with the HVAC's energy,
//! the refusals, and the open safari vehicle unchanged.

use ev_model::cycle::Cycle;
use ev_model::model::{self, climate, Params, State};
use ev_model::sim::{self, RunOptions, Summary};

mod common;

use common::{refusal, with};

fn drive(p: &Params, cycle: &str) -> (Summary, State) {
    let c = Cycle::built_in(cycle).unwrap();
    let d = sim::drive(p, &c, &RunOptions::default(), |_| {}).unwrap();
    (d.summary(p, &c), d.state().clone())
}

const CABIN: &str = "cabin.model=lumped";
const HVAC: &str = "cabin.hvac.model=active";

#[test]
fn a_cabin_under_constant_heat_approaches_the_exponential_of_its_conductance_and_capacity() {
    // No sun, a held 2 kW: T(t) = T_a + q/UA·(1 − exp(−t·UA/C)), at every dt.
    let p = with(&[
        CABIN,
        "cabin.solar_load_w=0",
        "environment.ambient_temperature_c=-5",
    ]);
    let c = &p.cabin;
    let (ua, cap, q_w) = (c.conductance_w_per_k, c.heat_capacity_j_per_k, 2000.0);
    for dt_s in [0.01, 1.0, 30.0] {
        let gain = model::low_pass_gain(dt_s, c.time_constant_s());
        let mut cabin_c = -5.0;
        let steps = (1800.0 / dt_s) as u64;
        let (mut stored_j, mut to_ambient_j) = (0.0, 0.0);
        for k in 1..=steps {
            let h = climate::cabin_step(c, -5.0, &mut cabin_c, q_w, dt_s, gain);
            stored_j += h.stored_j;
            to_ambient_j += h.to_ambient_j;
            let t_s = k as f64 * dt_s;
            let expected = -5.0 + q_w / ua * (1.0 - (-t_s * ua / cap).exp());
            assert!(
                (cabin_c - expected).abs() < 1e-9,
                "dt {dt_s} s, t {t_s} s: {cabin_c} vs {expected}"
            );
        }
        // Heat in = stored + to the ambient, and stored = C·ΔT.
        let heat_j = q_w * steps as f64 * dt_s;
        assert!((heat_j - stored_j - to_ambient_j).abs() < 1e-9 * heat_j);
        assert!((stored_j - cap * (cabin_c + 5.0)).abs() < 1e-6 * stored_j);
    }
}

#[test]
fn the_hvac_is_idle_in_its_deadband_and_bounded_in_heat_and_in_electrical_power() {
    let p = with(&[CABIN, HVAC]);
    let h = &p.cabin.hvac;
    let mut integral_w = 0.0;
    let idle = h.demand(h.set_point_c + 0.9 * h.deadband_k, &mut integral_w, 1.0);
    assert_eq!((idle.thermal_w, idle.electrical_w), (0.0, 0.0));
    // Far below the set point: the resistive heater at its electrical cap, COP 1.
    let cold = h.demand(-20.0, &mut integral_w, 1.0);
    assert_eq!(cold.electrical_w, h.max_electrical_power_w);
    assert_eq!(cold.thermal_w, h.max_electrical_power_w);
    // Above it: cooling, the heat removed COP times the electrical power.
    let mut integral_w = 0.0;
    let hot = h.demand(h.set_point_c + 2.0, &mut integral_w, 1.0);
    assert!(hot.thermal_w < 0.0, "{hot:?}");
    assert!((-hot.thermal_w / hot.electrical_w - h.cooling_cop).abs() < 1e-12);
    assert!(hot.electrical_w <= h.max_electrical_power_w);
    // A heat pump at its electrical cap gives COP times the heat.
    let pump = with(&[
        CABIN,
        HVAC,
        "cabin.hvac.heating=heat_pump",
        "cabin.hvac.heating_cop=2.5",
    ]);
    let h = &pump.cabin.hvac;
    let mut integral_w = 0.0;
    let cold = h.demand(-20.0, &mut integral_w, 1.0);
    assert_eq!(cold.electrical_w, h.max_electrical_power_w);
    assert_eq!(cold.thermal_w, 2.5 * h.max_electrical_power_w);
}

#[test]
fn the_ledger_closes_with_the_hvac_energy_and_the_cabin_reaches_its_set_point() {
    let p = with(&[
        CABIN,
        HVAC,
        "environment.ambient_temperature_c=-5",
        "cabin.solar_load_w=300",
        "auxiliary.power_w=200",
    ]);
    let (s, state) = drive(&p, "wltc_class3b");
    let l = &state.ledger;
    assert!(
        l.hvac_cabin_j > 3.6e5,
        "a cold cabin takes heat: {} J",
        l.hvac_cabin_j
    );
    assert_eq!(l.hvac_battery_j, 0.0, "no pack conditioning asked for");
    assert!(s.ledger_closure_error < 1e-9, "{}", s.ledger_closure_error);
    // The HVAC's energy is in the battery's: the same drive without it draws that much less.
    let (open, _) = drive(
        &with(&[
            "environment.ambient_temperature_c=-5",
            "auxiliary.power_w=200",
        ]),
        "wltc_class3b",
    );
    let hvac_wh = l.hvac_cabin_j / 3600.0;
    let climate = s.climate.expect("climate in the summary");
    assert_eq!(climate.hvac_energy_wh, hvac_wh);
    let extra_wh = s.ledger_wh.battery - open.ledger_wh.battery;
    assert!(
        (extra_wh - hvac_wh).abs() < 0.02 * hvac_wh,
        "{extra_wh} vs {hvac_wh}"
    );
    assert!(climate.cabin_heat_closure_error.unwrap() < 1e-9);
    // Held near the set point's lower edge: the integral restarts in the deadband (as FASTSim's).
    let (set_c, band_k) = (p.cabin.hvac.set_point_c, p.cabin.hvac.deadband_k);
    let end_c = climate.cabin_temperature_end_c.unwrap();
    assert!(
        (set_c - band_k - 1.5..=set_c + band_k).contains(&end_c),
        "cabin at {end_c} °C"
    );
    assert_eq!(
        climate.cabin_temperature_start_c,
        Some(-5.0),
        "a cold start"
    );
}

#[test]
fn the_pack_conditioning_heats_a_cold_pack_from_the_pack_and_its_heat_balance_closes() {
    let p = with(&[
        "battery.thermal.model=lumped",
        "battery.thermal.conditioning.model=active",
        "environment.ambient_temperature_c=-10",
    ]);
    let (s, state) = drive(&p, "wltc_class3b");
    let l = &state.ledger;
    assert!(l.hvac_battery_j > 0.0 && l.battery_heat_conditioning_j > 0.0);
    // Resistive: every electrical joule is a joule of heat in the pack.
    assert!((l.hvac_battery_j - l.battery_heat_conditioning_j).abs() < 1e-9 * l.hvac_battery_j);
    let t = s.temperature.expect("temperature modelled");
    assert!(
        t.battery_heat_closure_error < 1e-9,
        "{}",
        t.battery_heat_closure_error
    );
    assert!(s.ledger_closure_error < 1e-9);
    // Without the conditioning the pack stays colder.
    let (cold, _) = drive(
        &with(&[
            "battery.thermal.model=lumped",
            "environment.ambient_temperature_c=-10",
        ]),
        "wltc_class3b",
    );
    assert!(
        t.battery_temperature_end_c > cold.temperature.unwrap().battery_temperature_end_c + 1.0
    );
}

#[test]
fn bad_climate_input_is_refused_naming_the_key_and_the_bound() {
    for (set, key, bound) in [
        (
            "cabin.conductance_w_per_k=0",
            "cabin.conductance_w_per_k",
            "> 0",
        ),
        (
            "cabin.conductance_w_per_k=-3",
            "cabin.conductance_w_per_k",
            "> 0",
        ),
        (
            "cabin.heat_capacity_j_per_k=0",
            "cabin.heat_capacity_j_per_k",
            "> 0",
        ),
        ("cabin.hvac.cooling_cop=0", "cabin.hvac.cooling_cop", "> 0"),
        ("cabin.hvac.heating_cop=-1", "cabin.hvac.heating_cop", "> 0"),
        (
            "battery.thermal.conditioning.cooling_cop=0",
            "battery.thermal.conditioning.cooling_cop",
            "> 0",
        ),
        (
            "cabin.hvac.set_point_c=-61",
            "cabin.hvac.set_point_c",
            ">= -60",
        ),
        (
            "cabin.hvac.set_point_c=81",
            "cabin.hvac.set_point_c",
            "<= 80",
        ),
        (
            "battery.thermal.conditioning.set_point_c=90",
            "battery.thermal.conditioning.set_point_c",
            "<= 80",
        ),
        (
            "cabin.temperature_initial_c=-70",
            "cabin.temperature_initial_c",
            ">= -60",
        ),
    ] {
        let (got, message) = refusal(&[CABIN, HVAC, set]);
        assert_eq!(got.as_deref(), Some(key), "{set}: {message}");
        assert!(message.contains(bound), "{set}: {message}");
    }
    // A control switched on whose subject is off: the subject's key is named.
    let (key, message) = refusal(&[HVAC]);
    assert_eq!(key.as_deref(), Some("cabin.model"), "{message}");
    let (key, message) = refusal(&["battery.thermal.conditioning.model=active"]);
    assert_eq!(key.as_deref(), Some("battery.thermal.model"), "{message}");
}

#[test]
fn the_open_safari_vehicle_has_no_climate_and_a_passive_cabin_draws_nothing() {
    let safari = with(&[]);
    assert!(!safari.climate_on());
    let (s, state) = drive(&safari, "wltc_class1");
    assert!(s.climate.is_none() && s.ledger_wh.climate.is_none());
    assert_eq!(state.ledger.hvac_j(), 0.0);
    let json = serde_json::to_string(&s).unwrap();
    assert!(!json.contains("hvac") && !json.contains("cabin"), "{json}");
    // A closed cabin without HVAC warms in the sun and costs no energy.
    let passive = with(&[CABIN, "cabin.solar_load_w=500"]);
    let (p, state) = drive(&passive, "wltc_class1");
    assert_eq!(
        p.ledger_wh.battery, s.ledger_wh.battery,
        "the drive is the same"
    );
    assert!(state.cabin_temperature_c > 25.0 + 0.5);
    assert_eq!(p.climate.unwrap().hvac_energy_wh, 0.0);
}

#[test]
fn a_cold_pack_is_derated_linearly_toward_the_window_and_not_inside_it() {
    const DERATE: &str = "battery.derating.model=window";
    // The greatest power the pack gives at a cell temperature, asked for far more.
    let most_w = |overrides: &[&str]| {
        let p = with(overrides);
        let mut state = State::new(&p);
        let mut caches = model::Caches::default();
        model::step_battery(&p, &mut state, &mut caches, 1e9, 0.01).pack_power_w
    };
    let full_w = most_w(&["environment.ambient_temperature_c=-20"]);
    // Defaults: none at −30 °C, full from 10 °C: at −20 °C a quarter.
    let derated_w = most_w(&[DERATE, "environment.ambient_temperature_c=-20"]);
    assert!(
        (derated_w / full_w - 0.25).abs() < 1e-12,
        "{derated_w} of {full_w}"
    );
    let inside = [DERATE, "environment.ambient_temperature_c=20"];
    assert_eq!(
        most_w(&inside),
        most_w(&["environment.ambient_temperature_c=20"])
    );
    let p = with(&[DERATE]);
    assert_eq!(p.battery.derating.factor(55.0), 1.0 / 3.0);
    assert_eq!(p.battery.derating.factor(-40.0), 0.0);
    // A window out of order is refused naming the key and the one it must be above.
    let (key, message) = refusal(&[DERATE, "battery.derating.cold_full_c=-35"]);
    assert_eq!(
        key.as_deref(),
        Some("battery.derating.cold_full_c"),
        "{message}"
    );
    assert!(
        message.contains("battery.derating.cold_zero_c"),
        "{message}"
    );
}
