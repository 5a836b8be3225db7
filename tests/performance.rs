//! The standard performance tests against hand calculations, on a simplified vehicle: no aero
//! (`drag_coefficient = 0`) and constant rolling resistance (a huge
//! `rolling_resistance_speed_ref_kmh`), so the acceleration integrates in closed form.

use ev_plant::config;
use ev_plant::model::performance::{self, Limit, MPS_PER_KMH};
use ev_plant::model::{vehicle::GRAVITY_MPS2, Params};

/// The simplified safari vehicle; the motor table regenerated densely (100 rpm) so that it is
/// constant power above the base speed to well within the tolerance.
fn simplified(extra: &[&str]) -> Params {
    let mut overrides: Vec<String> = [
        "vehicle.drag_coefficient=0",
        "vehicle.rolling_resistance_speed_ref_kmh=1e12",
        "motor.peak_power_w=30000",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    overrides.extend(extra.iter().map(|s| s.to_string()));
    config::load(None, "vehicle_plant", &overrides).expect("valid overrides")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Time and distance from standstill to `v_mps` at full accelerator, by hand: constant force
/// `F1 = T_max·G·η_T/R_w` up to the base speed, then constant wheel power `A = P·η_T` against
/// the constant rolling force `B`: `M·δ·v·dv/dt·… ` integrates to
/// `t = M·δ·[−v/B − A/B²·ln(A − B·v)]`, `d = M·δ·[−v²/(2B) − A·v/B² − A²/B³·ln(A − B·v)]`.
fn hand_acceleration(p: &Params, peak_power_w: f64, v_mps: f64) -> (f64, f64) {
    let veh = &p.vehicle;
    let m_eff = veh.effective_mass_kg();
    let b = veh.rolling_resistance_c0 * veh.mass_kg * GRAVITY_MPS2;
    let f1 =
        p.motor.max_torque_nm * veh.gear_ratio * veh.transmission_efficiency / veh.wheel_radius_m;
    let base_radps = peak_power_w / p.motor.max_torque_nm;
    let v_base = base_radps * veh.wheel_radius_m / veh.gear_ratio;
    let a1 = (f1 - b) / m_eff;
    if v_mps <= v_base {
        return (v_mps / a1, v_mps * v_mps / (2.0 * a1));
    }
    let (t1, d1) = (v_base / a1, v_base * v_base / (2.0 * a1));
    let a = peak_power_w * veh.transmission_efficiency;
    let t_of = |v: f64| m_eff * (-v / b - a / (b * b) * (a - b * v).ln());
    let d_of = |v: f64| {
        m_eff * (-v * v / (2.0 * b) - a * v / (b * b) - a * a / (b * b * b) * (a - b * v).ln())
    };
    (
        t1 + t_of(v_mps) - t_of(v_base),
        d1 + d_of(v_mps) - d_of(v_base),
    )
}

#[test]
fn acceleration_matches_the_hand_calculation_within_one_percent() {
    // At Table 1's 4.88:1 the base speed is 46.8 km/h: 0–50 and 0–100 both cross into constant
    // power; at the built vehicle's 3.5:1 it is 65.3 km/h, so 0–50 stays in the torque region.
    for gear in ["4.88", "3.5"] {
        let p = simplified(&[&format!("vehicle.gear_ratio={gear}")]);
        let targets = [50.0 * MPS_PER_KMH, 100.0 * MPS_PER_KMH];
        let marks = performance::acceleration(&p, &targets, 0.001);
        for (v, mark) in targets.iter().zip(marks) {
            let mark = mark.unwrap_or_else(|| panic!("{} km/h reached at {gear}:1", v * 3.6));
            let (t_hand, d_hand) = hand_acceleration(&p, 30000.0, *v);
            assert!(
                rel(mark.time_s, t_hand) < 0.01,
                "{gear}:1 to {:.0} km/h: {} s vs hand {t_hand} s",
                v * 3.6,
                mark.time_s
            );
            assert!(
                rel(mark.distance_m, d_hand) < 0.01,
                "{gear}:1 to {:.0} km/h: {} m vs hand {d_hand} m",
                v * 3.6,
                mark.distance_m
            );
        }
    }
}

#[test]
fn a_speed_above_the_top_speed_is_not_reachable() {
    // 10:1 and 6000 rpm: 61.7 km/h at most.
    let p = simplified(&["vehicle.gear_ratio=10"]);
    let marks = performance::acceleration(&p, &[50.0 * MPS_PER_KMH, 100.0 * MPS_PER_KMH], 0.01);
    assert!(marks[0].is_some());
    assert_eq!(marks[1], None);
}

#[test]
fn top_speed_is_the_rpm_limit_without_aero() {
    // No aero: 30 kW beats rolling resistance up to 185 m/s, so 6000 rpm binds (49.1 m/s at
    // Table 1's 4.88:1 and 0.381 m).
    let p = simplified(&[]);
    let top = performance::top_speed(&p);
    let hand_mps = 6000.0 * 2.0 * std::f64::consts::PI / 60.0 * 0.381 / 4.88;
    assert!(
        rel(top.speed_mps, hand_mps) < 0.01,
        "{} vs {hand_mps}",
        top.speed_mps
    );
    assert_eq!(top.limit, Limit::MotorRpm);
}

#[test]
fn top_speed_is_the_power_limit_where_wheel_power_meets_rolling() {
    // c0 = 0.1: F_rr = 1373 N, v = P·η_T/F_rr = 18.6 m/s, at 2271 rpm (below 6000).
    let p = simplified(&["vehicle.rolling_resistance_c0=0.1"]);
    let top = performance::top_speed(&p);
    let hand_mps = 30000.0 * 0.85 / (0.1 * 1400.0 * GRAVITY_MPS2);
    assert!(
        rel(top.speed_mps, hand_mps) < 0.01,
        "{} vs {hand_mps}",
        top.speed_mps
    );
    assert_eq!(top.limit, Limit::MotorPower);
}

#[test]
fn gradeability_from_standstill_matches_the_force_balance() {
    // Torque binds: sinθ + c·cosθ = F/(M·g) ⇒ θ = asin(k/√(1+c²)) − atan(c).
    let p = simplified(&[]);
    let g = performance::gradeability(&p, 0.0, 0.5);
    // Table 1: T_max = 180 N·m, G = 4.88, η_T = 0.85, R_wheel = 0.381 m.
    let f = 180.0 * 4.88 * 0.85 / 0.381;
    let (k, c): (f64, f64) = (f / (1400.0 * GRAVITY_MPS2), 0.01);
    let hand_rad = (k / (1.0 + c * c).sqrt()).asin() - c.atan();
    assert!(
        rel(g.grade_rad, hand_rad) < 1e-6,
        "{} vs {hand_rad}",
        g.grade_rad
    );
    assert_eq!(g.limit, Limit::MotorTorque);
    // 30:1: traction (12.0 kN) beats the driven axle's grip (5.8 kN): tanθ = φ·share − c.
    let p = simplified(&["vehicle.gear_ratio=30"]);
    let g = performance::gradeability(&p, 0.0, 0.5);
    let hand_pct = 100.0 * (0.85 * 0.5 - 0.01);
    assert!(
        rel(g.grade_pct, hand_pct) < 1e-6,
        "{} vs {hand_pct}",
        g.grade_pct
    );
    assert_eq!(g.limit, Limit::Adhesion);
}

#[test]
fn starting_torque_is_the_launch_force_back_through_the_gear() {
    let p = simplified(&[]);
    // 0 → 1.5 m/s in 1 s, then 1.5 → 2 m/s: the first interval asks for the most.
    let trace_t = [0.0, 1.0, 2.0];
    let trace_v = [0.0, 1.5, 2.0];
    let s = performance::starting_torque_required(&p, &trace_t, &trace_v, None);
    let force_n = 1400.0 * 1.15 * 1.5 + 0.01 * 1400.0 * GRAVITY_MPS2;
    let hand_nm = force_n * 0.381 / (4.88 * 0.85); // Table 1's R_wheel, G, η_T
    assert!(
        rel(s.required_nm, hand_nm) < 1e-9,
        "{} vs {hand_nm}",
        s.required_nm
    );
    assert_eq!(s.time_s, 0.0);
    // Twice the ratio asks for half the motor torque.
    let p_twice = simplified(&["vehicle.gear_ratio=9.76"]);
    let s_twice = performance::starting_torque_required(&p_twice, &trace_t, &trace_v, None);
    assert!(rel(s_twice.required_nm, hand_nm / 2.0) < 1e-9);
}

#[test]
fn cruise_power_is_road_load_through_the_drivetrain_plus_aux() {
    let p = simplified(&[]);
    let v = 50.0 * MPS_PER_KMH;
    let c = performance::cruise(&p, v);
    let load_n = 0.01 * 1400.0 * GRAVITY_MPS2;
    let hand_w = load_n * v / 0.85 / (0.97 * 0.98) + 300.0; // Table 1's η_T, η_M, η_I, P_aux
    assert!(
        rel(c.battery_power_w, hand_w) < 1e-9,
        "{} vs {hand_w}",
        c.battery_power_w
    );
    assert!(c.sustainable);
}
