//! The offline runner: the driver follows a cycle, the plant steps at a fixed `dt`, and the run
//! is summarized. Pure computation: records leave through the observer hook, nothing is
//! written here.

use std::borrow::Borrow;
use std::ops::ControlFlow;

use serde::Serialize;

use crate::cycle::{Cycle, CycleCursor};
use crate::model::performance::PerformanceSummary;
use crate::model::{self, driver, DriverState, GainCache, Outputs, Params, Pedals, State};
use crate::signals;
use crate::stepper::{Command, StepError, Stepped, Stepper};

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    pub dt_s: f64,
    /// Laps of the cycle to drive, back to back (the driver keeps its memory across the seam,
    /// as a looping `driver_model` does). Ignored with `until_empty`.
    pub laps: u32,
    /// Repeat the cycle until the battery reaches `battery.soc_min`.
    pub until_empty: bool,
    /// Safety stop for `until_empty` (a vehicle that never empties its battery).
    pub max_laps: u32,
    /// Speed error beyond which the vehicle "does not follow" the cycle [km/h].
    pub tracking_tolerance_kmh: f64,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            dt_s: 0.01,
            laps: 1,
            until_empty: false,
            max_laps: 1000,
            tracking_tolerance_kmh: 2.0,
        }
    }
}

pub use crate::stepper::MAX_DT_S;

/// Nanoseconds in a step of `dt_s`: time is counted in whole nanoseconds, as ROS stamps it, so
/// a plant or driver that gets its time from a `/clock` or a header computes the same
/// reference as the offline runner.
#[inline]
pub fn step_ns(dt_s: f64) -> u64 {
    (dt_s * 1e9).round() as u64
}

/// Seconds of a nanosecond count, the one conversion every layer uses.
#[inline]
pub fn ns_to_s(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// [`ns_to_s`] of a count that fits an `i64`: the same value (the conversion to f64 rounds the
/// same integer), in one instruction where the unsigned conversion of x86-64 takes several.
#[inline]
pub fn ns_to_s_signed(ns: i64) -> f64 {
    ns as f64 * 1e-9
}

/// A cycle read at a time counted in whole nanoseconds from its start, as every loop counts it
/// (docs/model.md, "Stepping loop"): the cycle's own time is `start + min(t, T)`, or
/// `start + t mod T` when looping. The offline runner, the ROS nodes and the fleet read cycles
/// through it, so that a node's reference at a stamp is the runner's at that time.
#[derive(Debug, Clone)]
pub struct CycleClock<C = Cycle> {
    pub cycle: C,
    cursor: CycleCursor,
    duration_ns: u64,
    pub looping: bool,
}

impl<C: Borrow<Cycle>> CycleClock<C> {
    pub fn new(cycle: C, looping: bool) -> Self {
        let duration_ns = (cycle.borrow().duration_s() * 1e9).round() as u64;
        // Lap times are converted from signed nanoseconds (see `ns_to_s_signed`); a lap of
        // 2⁶³ ns (292 years) is not a cycle.
        assert!(
            i64::try_from(duration_ns).is_ok(),
            "cycle longer than 292 years"
        );
        Self {
            cycle,
            cursor: CycleCursor::default(),
            duration_ns,
            looping,
        }
    }

    /// The cycle's duration in whole nanoseconds.
    pub fn duration_ns(&self) -> u64 {
        self.duration_ns
    }

    /// Has a non-looping cycle ended at `t_ns` after its start?
    pub fn finished(&self, t_ns: u64) -> bool {
        !self.looping && t_ns >= self.duration_ns
    }

    /// The cycle's own time [s] `t_ns` after its start.
    #[inline(always)]
    pub fn cycle_time_s(&self, t_ns: u64) -> f64 {
        let in_lap_ns = if self.looping && self.duration_ns > 0 {
            t_ns % self.duration_ns
        } else {
            t_ns.min(self.duration_ns)
        };
        // in_lap_ns ≤ duration_ns fits an i64 (checked in `new`).
        self.cycle.borrow().start_s() + ns_to_s_signed(in_lap_ns as i64)
    }

    /// Reference speed [m/s] and grade [rad] at the cycle's own time `cycle_time_s`.
    #[inline(always)]
    pub fn sample_at(&mut self, cycle_time_s: f64) -> (f64, f64) {
        self.cursor.sample(self.cycle.borrow(), cycle_time_s)
    }

    /// Reference speed [m/s] and grade [rad] `t_ns` after the cycle's start.
    #[inline(always)]
    pub fn sample(&mut self, t_ns: u64) -> (f64, f64) {
        self.sample_at(self.cycle_time_s(t_ns))
    }
}

/// The per-step columns of a run, in order: `simulate --csv`'s header and the Python package's
/// arrays, the columns of [`signals`](crate::signals). Flags are 0 or 1.
// The step record the signals read, here where the runner hands it to its observer.
pub use crate::signals::Record;

pub const STEP_COLUMNS: [&str; signals::COLUMN_COUNT] = signals::COLUMN_NAMES;

/// Time and distance spent off the cycle, and what bound the vehicle meanwhile.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct OffCycle {
    pub time_s: f64,
    pub distance_m: f64,
    pub motor_torque_s: f64,
    pub motor_power_s: f64,
    pub motor_rpm_s: f64,
    pub battery_s: f64,
    /// Off the cycle with no limit active: the driver's own lag (or too fast, braking).
    pub no_limit_s: f64,
}

/// Where the energy went, in Wh (the ledger of [`model::EnergyLedger`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LedgerWh {
    pub battery: f64,
    pub auxiliary: f64,
    pub motor_inverter_loss: f64,
    pub drivetrain_loss: f64,
    pub aero: f64,
    pub rolling: f64,
    pub grade: f64,
    pub friction_brake: f64,
    pub kinetic: f64,
    pub regen_recovered: f64,
    pub regen_at_wheel: f64,
    pub battery_ohmic: f64,
    /// The cells' heat balance, when the run models temperature (docs/model.md, "Battery
    /// temperature"): generated = stored + to the ambient.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub battery_heat: Option<HeatWh>,
    /// The climate controls' energy and the cabin's heat, when they are on (docs/model.md,
    /// "Cabin and climate control").
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub climate: Option<ClimateWh>,
}

/// The climate controls' electrical energy and where the cabin's heat went, in Wh.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ClimateWh {
    pub hvac_cabin: f64,
    pub hvac_battery: f64,
    pub battery_heat_conditioning: f64,
    pub cabin_heat_hvac: f64,
    pub cabin_heat_sun: f64,
    pub cabin_heat_stored: f64,
    pub cabin_heat_to_ambient: f64,
}

/// The climate over a run with a cabin or the pack's conditioning (summary keys
/// `hvac_energy_wh`, `cabin_temperature_*`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClimateSummary {
    /// Electrical energy of the cabin's HVAC and the pack's conditioning [Wh].
    pub hvac_energy_wh: f64,
    /// The cabin's temperature; absent without a cabin.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cabin_temperature_start_c: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cabin_temperature_end_c: Option<f64>,
    /// `|hvac + sun − stored − to ambient|` relative to the cabin's heat.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cabin_heat_closure_error: Option<f64>,
}

/// Where the cells' heat went, in Wh.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct HeatWh {
    pub battery_heat: f64,
    pub battery_heat_stored: f64,
    pub battery_heat_to_ambient: f64,
}

/// The cells' temperature over a run that models it (summary keys `battery_temperature_*`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TemperatureSummary {
    pub battery_temperature_start_c: f64,
    pub battery_temperature_max_c: f64,
    pub battery_temperature_end_c: f64,
    /// Heat generated in the cells [Wh].
    pub battery_heat_wh: f64,
    /// `|generated − stored − to ambient|` relative to the heat.
    pub battery_heat_closure_error: f64,
}

impl From<&model::EnergyLedger> for LedgerWh {
    fn from(l: &model::EnergyLedger) -> Self {
        let wh = |j: f64| j / 3600.0;
        Self {
            battery: wh(l.battery_j),
            auxiliary: wh(l.auxiliary_j),
            motor_inverter_loss: wh(l.motor_inverter_loss_j),
            drivetrain_loss: wh(l.drivetrain_loss_j),
            aero: wh(l.aero_j),
            rolling: wh(l.rolling_j),
            grade: wh(l.grade_j),
            friction_brake: wh(l.friction_brake_j),
            kinetic: wh(l.kinetic_j),
            regen_recovered: wh(l.regen_recovered_j),
            regen_at_wheel: wh(l.regen_wheel_j),
            battery_ohmic: wh(l.battery_ohmic_j),
            battery_heat: None,
            climate: None,
        }
    }
}

/// The result of a run. The field names are the `simulate --json` keys.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub cycle: String,
    /// The cycle's first time when it is not 0: the run starts there, and every time in the
    /// summary counts from that start (README "The main job"); absent for a cycle from t = 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycle_starts_at_s: Option<f64>,
    pub dt_s: f64,
    /// Laps started.
    pub laps: u32,
    /// Laps driven: the simulated time over the cycle's duration (2.95 for a run that emptied
    /// the battery 95 % into its third lap).
    pub laps_driven: f64,
    pub distance_km: f64,
    pub energy_wh: f64,
    /// Energy per distance; `null` when no distance was driven ([`State::consumption_wh_per_km`]).
    pub wh_per_km: Option<f64>,
    /// Estimate from the consumption: usable energy / Wh/km (eqs. 20–21); `null` when the
    /// consumption is not defined or not positive.
    pub range_km: Option<f64>,
    /// Distance driven when the battery reached `soc_min`, in any run; `null` if it never did.
    pub driven_range_km: Option<f64>,
    /// Time the battery reached `soc_min` (from then on it gives no traction); `null` if never.
    pub battery_empty_at_s: Option<f64>,
    /// `--until-empty` only: the lap cap ([`RunOptions::max_laps`]) that ended a run whose
    /// battery never emptied; `null` otherwise.
    pub until_empty_lap_cap: Option<u32>,
    pub soc_start: f64,
    pub soc_end: f64,
    pub max_abs_speed_error_kmh: f64,
    pub max_abs_speed_error_time_s: f64,
    pub off_cycle: OffCycle,
    pub peak_motor_torque_nm: f64,
    pub min_motor_torque_nm: f64,
    pub peak_pack_current_a: f64,
    pub min_pack_voltage_v: f64,
    pub regen_wh: f64,
    pub friction_brake_wh: f64,
    pub ledger_closure_error: f64,
    pub ledger_wh: LedgerWh,
    /// Absent unless the parameters model temperature ([`Params::models_temperature`]).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub temperature: Option<TemperatureSummary>,
    /// Absent unless the climate controls run ([`Params::climate_on`]).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub climate: Option<ClimateSummary>,
    /// The standard performance tests of these parameters (flat keys: `accel_0_50_s`,
    /// `top_speed_kmh`, …); the starting torque is the one this cycle asks for.
    #[serde(flatten)]
    pub performance: PerformanceSummary,
    pub sanitized_inputs: u64,
    pub steps: u64,
    pub sim_time_s: f64,
    /// Filled by the caller that timed the run: `simulate` times [`drive`], the stepping, without
    /// process start-up and without the performance tests of the summary.
    pub wall_time_s: f64,
}

/// Statistics gathered step by step.
struct Tally {
    max_err_kmh: f64,
    max_err_t_s: f64,
    off: OffCycle,
    peak_torque: f64,
    min_torque: f64,
    peak_current: f64,
    min_voltage: f64,
    sanitized: u64,
    /// Time and distance of the first step with an empty battery.
    empty_at: Option<(f64, f64)>,
    max_temperature_c: f64,
}

impl Tally {
    fn new() -> Self {
        Self {
            max_err_kmh: 0.0,
            max_err_t_s: 0.0,
            off: OffCycle::default(),
            peak_torque: 0.0,
            min_torque: 0.0,
            peak_current: 0.0,
            min_voltage: f64::INFINITY,
            sanitized: 0,
            empty_at: None,
            max_temperature_c: f64::NEG_INFINITY,
        }
    }

    #[inline]
    fn add(
        &mut self,
        t_s: f64,
        error_kmh: f64,
        out: &Outputs,
        (distance_m, moved_m): (f64, f64),
        dt_s: f64,
        tolerance_kmh: f64,
    ) {
        if out.limits.battery_empty && self.empty_at.is_none() {
            self.empty_at = Some((t_s, distance_m));
        }
        let abs_err = error_kmh.abs();
        if abs_err > self.max_err_kmh {
            self.max_err_kmh = abs_err;
            self.max_err_t_s = t_s;
        }
        if abs_err > tolerance_kmh {
            let l = &out.limits;
            self.off.time_s += dt_s;
            self.off.distance_m += moved_m;
            if l.motor_torque {
                self.off.motor_torque_s += dt_s;
            } else if l.motor_power {
                self.off.motor_power_s += dt_s;
            } else if l.motor_rpm {
                self.off.motor_rpm_s += dt_s;
            } else if l.battery_power || l.battery_empty {
                self.off.battery_s += dt_s;
            } else {
                self.off.no_limit_s += dt_s;
            }
        }
        // `if x > peak` rather than `f64::max`: the extremes start non-NaN and a NaN sample
        // leaves them as they are, so this is what `max`/`min` return here, without their
        // NaN-handling instructions.
        raise_to(&mut self.peak_torque, out.motor_torque_nm);
        lower_to(&mut self.min_torque, out.motor_torque_nm);
        raise_to(&mut self.peak_current, out.battery.pack_current_a);
        lower_to(&mut self.min_voltage, out.battery.pack_voltage_v);
        self.sanitized += u64::from(out.inputs_sanitized);
    }
}

/// `*peak = max(*peak, x)` for a `*peak` that is not NaN (a NaN `x` leaves it).
#[inline(always)]
fn raise_to(peak: &mut f64, x: f64) {
    if x > *peak {
        *peak = x;
    }
}

/// `*low = min(*low, x)` for a `*low` that is not NaN (a NaN `x` leaves it).
#[inline(always)]
fn lower_to(low: &mut f64, x: f64) {
    if x < *low {
        *low = x;
    }
}

/// The driver as the runner (and the ROS driver node) runs it: its state and filter gain cache.
#[derive(Debug, Clone, Copy, Default)]
pub struct Driver {
    pub state: DriverState,
    filter: GainCache,
}

impl Driver {
    #[inline]
    pub fn command(
        &mut self,
        params: &Params,
        reference_mps: f64,
        speed_mps: f64,
        dt_s: f64,
    ) -> Pedals {
        let gain = self
            .filter
            .gain(dt_s, params.driver.derivative_filter_tau_s);
        driver::command(
            &params.driver,
            &params.pedal_scales(),
            &mut self.state,
            reference_mps,
            speed_mps,
            dt_s,
            gain,
        )
    }
}

/// Why a run cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    BadStep(#[from] StepError),
    /// The observer of [`drive_with`] stopped the run after this many steps.
    #[error("stopped after {0} steps")]
    Stopped(u64),
}

/// Drive `cycle` (once, or until empty) and summarize. `observer` sees every step.
pub fn run(
    params: &Params,
    cycle: &Cycle,
    options: &RunOptions,
    observer: impl FnMut(&Record),
) -> Result<Summary, RunError> {
    Ok(drive(params, cycle, options, observer)?.summary(params, cycle))
}

/// A driven cycle, before its summary: what [`drive`] leaves for [`Drive::summary`].
pub struct Drive {
    state: State,
    tally: Tally,
    dt_s: f64,
    laps: u32,
    lap_cap: Option<u32>,
    sim_time_s: f64,
}

/// The stepping part of [`run`]: drive `cycle` and keep what the summary needs, without the
/// summary's performance tests (acceleration, top speed, …: separate runs of the model, not
/// of the cycle), so that a caller can time the drive alone.
pub fn drive(
    params: &Params,
    cycle: &Cycle,
    options: &RunOptions,
    mut observer: impl FnMut(&Record),
) -> Result<Drive, RunError> {
    drive_with(params, cycle, options, |record| {
        observer(record);
        ControlFlow::Continue(())
    })
}

/// [`drive`] with an observer that may stop the run ([`RunError::Stopped`]): a caller that
/// must answer an interrupt (Python's Ctrl-C) between steps.
#[inline]
pub fn drive_with(
    params: &Params,
    cycle: &Cycle,
    options: &RunOptions,
    mut observer: impl FnMut(&Record) -> ControlFlow<()>,
) -> Result<Drive, RunError> {
    let dt = options.dt_s;
    let mut stepper = Stepper::new(params, dt, 1)?;
    let mut clock = CycleClock::new(cycle, false);
    let mut tally = Tally::new();
    let t0 = cycle.start_s();
    let duration = cycle.duration_s();
    let dt_ns = step_ns(dt);
    let steps_per_lap = clock.duration_ns().div_ceil(dt_ns);
    let route = cycle.route.as_ref();
    let mut lap = 0u32;
    let mut emptied = false;
    let mut sim_time_s = 0.0;

    'laps: loop {
        let (mut reference, mut grade) = clock.sample_at(t0);
        for k in 0..steps_per_lap {
            let distance_before = stepper.state.distance_m;
            let Stepped { pedals, outputs } = stepper.step(
                params,
                Command::Reference {
                    speed_mps: reference,
                },
                grade,
                route,
            );
            let state = &stepper.state;
            let t_lap = clock.cycle_time_s((k + 1) * dt_ns);
            (reference, grade) = clock.sample_at(t_lap);
            let error_kmh = (reference - state.speed_mps) * 3.6;
            let t_s = f64::from(lap) * duration + (t_lap - t0);
            tally.add(
                t_s,
                error_kmh,
                &outputs,
                (state.distance_m, state.distance_m - distance_before),
                dt,
                options.tracking_tolerance_kmh,
            );
            raise_to(&mut tally.max_temperature_c, state.battery_temperature_c);
            let flow = observer(&Record {
                t_s,
                lap,
                reference_mps: reference,
                pedals,
                outputs: &outputs,
                state,
            });
            if flow.is_break() {
                return Err(RunError::Stopped(state.step));
            }
            sim_time_s = t_s;
            if options.until_empty && outputs.limits.battery_empty {
                emptied = true;
                lap += 1;
                break 'laps;
            }
        }
        lap += 1;
        let last_lap = if options.until_empty {
            options.max_laps
        } else {
            options.laps
        };
        if lap >= last_lap {
            break;
        }
    }

    Ok(Drive {
        state: stepper.state,
        tally,
        dt_s: dt,
        laps: lap,
        lap_cap: (options.until_empty && !emptied).then_some(options.max_laps),
        sim_time_s,
    })
}

impl Drive {
    /// The model's state at the end of the drive.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The run's summary, with the performance tests of `params` (`cycle`: the one driven).
    pub fn summary(&self, params: &Params, cycle: &Cycle) -> Summary {
        let (state, tally) = (&self.state, &self.tally);
        let ledger = &state.ledger;
        Summary {
            cycle: cycle.name.clone(),
            cycle_starts_at_s: (cycle.start_s() != 0.0).then_some(cycle.start_s()),
            dt_s: self.dt_s,
            laps: self.laps,
            laps_driven: self.sim_time_s / cycle.duration_s(),
            distance_km: state.distance_m / 1000.0,
            energy_wh: ledger.battery_wh(),
            wh_per_km: state.consumption_wh_per_km(),
            range_km: state.range_estimate(params),
            driven_range_km: tally.empty_at.map(|(_, distance_m)| distance_m / 1000.0),
            battery_empty_at_s: tally.empty_at.map(|(t_s, _)| t_s),
            until_empty_lap_cap: self.lap_cap,
            // Where `State::new` starts every run.
            soc_start: params.battery.soc_initial,
            soc_end: state.battery.soc,
            max_abs_speed_error_kmh: tally.max_err_kmh,
            max_abs_speed_error_time_s: tally.max_err_t_s,
            off_cycle: tally.off,
            peak_motor_torque_nm: tally.peak_torque,
            min_motor_torque_nm: tally.min_torque,
            peak_pack_current_a: tally.peak_current,
            min_pack_voltage_v: if tally.min_voltage.is_finite() {
                tally.min_voltage
            } else {
                0.0
            },
            regen_wh: ledger.regen_recovered_j / 3600.0,
            friction_brake_wh: ledger.friction_brake_j / 3600.0,
            ledger_closure_error: ledger.closure_error(),
            ledger_wh: LedgerWh {
                battery_heat: params.models_temperature().then(|| HeatWh {
                    battery_heat: ledger.battery_heat_j / 3600.0,
                    battery_heat_stored: ledger.battery_heat_stored_j / 3600.0,
                    battery_heat_to_ambient: ledger.battery_heat_to_ambient_j / 3600.0,
                }),
                climate: params.climate_on().then(|| ClimateWh {
                    hvac_cabin: ledger.hvac_cabin_j / 3600.0,
                    hvac_battery: ledger.hvac_battery_j / 3600.0,
                    battery_heat_conditioning: ledger.battery_heat_conditioning_j / 3600.0,
                    cabin_heat_hvac: ledger.cabin_heat_hvac_j / 3600.0,
                    cabin_heat_sun: ledger.cabin_heat_sun_j / 3600.0,
                    cabin_heat_stored: ledger.cabin_heat_stored_j / 3600.0,
                    cabin_heat_to_ambient: ledger.cabin_heat_to_ambient_j / 3600.0,
                }),
                ..LedgerWh::from(ledger)
            },
            climate: params.climate_on().then(|| {
                let cabin = params.models_cabin();
                ClimateSummary {
                    hvac_energy_wh: ledger.hvac_j() / 3600.0,
                    cabin_temperature_start_c: cabin.then(|| params.cabin_temperature_initial_c()),
                    cabin_temperature_end_c: cabin.then_some(state.cabin_temperature_c),
                    cabin_heat_closure_error: cabin.then(|| ledger.cabin_heat_closure_error()),
                }
            }),
            temperature: params.models_temperature().then(|| {
                // Where `State::new` starts every run.
                let start_c = params.battery_temperature_initial_c();
                TemperatureSummary {
                    battery_temperature_start_c: start_c,
                    battery_temperature_max_c: tally.max_temperature_c.max(start_c),
                    battery_temperature_end_c: state.battery_temperature_c,
                    battery_heat_wh: ledger.battery_heat_j / 3600.0,
                    battery_heat_closure_error: ledger.heat_closure_error(),
                }
            }),
            performance: PerformanceSummary::compute(
                params,
                self.dt_s,
                &cycle.time_s,
                &cycle.speed_mps,
                cycle.grade_rad.as_deref(),
            ),
            sanitized_inputs: tally.sanitized,
            steps: state.step,
            sim_time_s: self.sim_time_s,
            wall_time_s: 0.0,
        }
    }
}
