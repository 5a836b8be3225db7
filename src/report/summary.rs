//! The run's summary as labelled rows: the table `simulate` prints and the report shows.

use crate::model::performance::{PerformanceSummary, DEFAULT_DRIVEN_AXLE_SHARE};
use crate::model::Params;
use crate::sim::Summary;

/// The cells' temperature over a run that models it: start -> end, the maximum and the heat.
pub fn battery_temperature_text(t: &crate::sim::TemperatureSummary) -> String {
    format!(
        "{:.1} -> {:.1} °C (max {:.1} °C); cell heat {:.1} Wh",
        t.battery_temperature_start_c,
        t.battery_temperature_end_c,
        t.battery_temperature_max_c,
        t.battery_heat_wh
    )
}

/// A consumption as the summaries print it, "n/a" where it is not defined (no distance).
pub fn wh_per_km_text(wh_per_km: Option<f64>) -> String {
    wh_per_km.map_or("n/a (no distance driven)".into(), |v| {
        format!("{v:.1} Wh/km")
    })
}

/// The laps of a run: whole ones, or a fraction when the battery emptied in one.
fn laps_text(s: &Summary) -> String {
    let fraction = (s.laps_driven - s.laps_driven.round()).abs() > 0.005;
    if s.battery_empty_at_s.is_some() && fraction {
        format!(
            "{:.2} laps, the battery emptied in lap {}",
            s.laps_driven, s.laps
        )
    } else {
        format!("{} lap{}", s.laps, if s.laps == 1 { "" } else { "s" })
    }
}

/// A cycle whose time does not start at 0 is driven from its first time: say so.
fn start_text(s: &Summary) -> String {
    s.cycle_starts_at_s.map_or(String::new(), |t0| {
        format!("; its time starts at {t0} s, driven as t = 0")
    })
}

/// A distance in km, "n/a" where it is not defined (a range without a consumption).
pub fn km_text(km: Option<f64>) -> String {
    km.map_or("n/a".into(), |v| format!("{v:.1} km"))
}

/// `(label, value with unit)` rows of a run's summary; `extra` rows (the performance tests)
/// go before the wall-time row, which stays last.
pub fn summary_rows(
    s: &Summary,
    params: &Params,
    extra: Vec<(&'static str, String)>,
) -> Vec<(&'static str, String)> {
    let off = &s.off_cycle;
    let mut rows: Vec<(&'static str, String)> = vec![
        ("cycle", format!("{} ({}, dt = {} s{})", s.cycle, laps_text(s), s.dt_s, start_text(s))),
        ("distance", format!("{:.3} km", s.distance_km)),
        ("energy from battery", format!("{:.1} Wh", s.energy_wh)),
        ("consumption", wh_per_km_text(s.wh_per_km)),
        (
            "range estimate",
            format!("{} ({:.0} Wh usable / Wh/km)", km_text(s.range_km), params.battery.usable_energy_wh()),
        ),
        ("SOC", format!("{:.4} -> {:.4}", s.soc_start, s.soc_end)),
        ("worst speed error", format!("{:.2} km/h at t = {:.1} s", s.max_abs_speed_error_kmh, s.max_abs_speed_error_time_s)),
        (
            "off the cycle (> 2 km/h)",
            format!(
                "{:.1} s, {:.0} m; bound by motor torque {:.1} s, motor power {:.1} s, rpm {:.1} s, battery {:.1} s, no limit {:.1} s",
                off.time_s, off.distance_m, off.motor_torque_s, off.motor_power_s, off.motor_rpm_s, off.battery_s, off.no_limit_s
            ),
        ),
        ("peak motor torque", format!("{:.1} N·m (regen down to {:.1} N·m)", s.peak_motor_torque_nm, s.min_motor_torque_nm)),
        ("regen recovered", format!("{:.1} Wh", s.regen_wh)),
        ("friction brakes", format!("{:.1} Wh", s.friction_brake_wh)),
        ("ledger closure error", format!("{:.2e}", s.ledger_closure_error)),
        (
            "simulated / wall time",
            format!("{:.1} s / {:.4} s ({} steps, {:.0}x real time)", s.sim_time_s, s.wall_time_s, s.steps, s.sim_time_s / s.wall_time_s.max(1e-9)),
        ),
    ];
    let wall_row = rows.pop();
    if let Some(t) = &s.temperature {
        rows.push(("battery temperature", battery_temperature_text(t)));
    }
    if let Some(c) = &s.climate {
        let cabin = match (c.cabin_temperature_start_c, c.cabin_temperature_end_c) {
            (Some(start), Some(end)) => format!("; cabin {start:.1} -> {end:.1} °C"),
            _ => String::new(),
        };
        rows.push(("hvac", format!("{:.1} Wh{cabin}", c.hvac_energy_wh)));
    }
    rows.extend(extra);
    rows.extend(wall_row);
    if let (Some(range_km), Some(empty_s)) = (s.driven_range_km, s.battery_empty_at_s) {
        rows.insert(5, ("driven range (to empty)", format!("{range_km:.1} km")));
        rows.insert(
            6,
            ("battery empty", {
                let after_s = s.sim_time_s - empty_s;
                let rest = if after_s > 0.05 {
                    format!(", no traction for the last {after_s:.1} s")
                } else {
                    String::new()
                };
                format!(
                    "at t = {empty_s:.1} s, {range_km:.3} km: soc_min {:.2} reached{rest}",
                    params.battery.soc_min
                )
            }),
        );
    }
    if let Some(cap) = s.until_empty_lap_cap {
        rows.insert(
            5,
            (
                "driven range (to empty)",
                format!(
                    "not reached: the battery is not empty after {cap} laps, the --until-empty cap"
                ),
            ),
        );
    }
    rows
}

/// A time and distance to a speed, or that it is not reached.
pub fn speed_mark_text(time_s: Option<f64>, distance_m: Option<f64>, top_speed_kmh: f64) -> String {
    match (time_s, distance_m) {
        (Some(t), Some(d)) => format!("{t:.2} s, {d:.0} m"),
        _ => format!("not reachable (top speed {top_speed_kmh:.1} km/h)"),
    }
}

/// The standard performance tests as summary rows (the extra rows of [`summary_rows`] in `simulate`'s printout and the report page).
pub fn performance_rows(p: &PerformanceSummary) -> Vec<(&'static str, String)> {
    let share = DEFAULT_DRIVEN_AXLE_SHARE * 100.0;
    vec![
        ("0-50 km/h (full accelerator)", speed_mark_text(p.accel_0_50_s, p.accel_0_50_m, p.top_speed_kmh)),
        ("0-100 km/h (full accelerator)", speed_mark_text(p.accel_0_100_s, p.accel_0_100_m, p.top_speed_kmh)),
        (
            "top speed",
            format!("{:.1} km/h at {:.0} rpm, limited by {}", p.top_speed_kmh, p.top_speed_motor_rpm, p.top_speed_limit.describe()),
        ),
        (
            "gradeability",
            format!(
                "{:.1} % from standstill ({}), {:.1} % at 20 km/h ({}); {share:.0} % of the weight on the driven axle",
                p.gradeability_0_pct,
                p.gradeability_0_limit.describe(),
                p.gradeability_20_pct,
                p.gradeability_20_limit.describe()
            ),
        ),
        (
            "starting torque required",
            format!("{:.1} N·m by the cycle at t = {:.0} s (launches below 20 km/h)", p.starting_torque_required_nm, p.starting_torque_required_time_s),
        ),
        ("cruise at 50 km/h", format!("{:.0} W from the battery, {:.1} Wh/km", p.cruise_50_battery_w, p.cruise_50_wh_per_km)),
    ]
}
