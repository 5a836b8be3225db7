//! The ROS-free model core: the paper's forward-approach EV model, corrected (DESIGN.md §2).
//!
//! Plain data in, plain data out: [`step`] advances a [`State`] by an explicit `dt` under a
//! [`Params`] set and pedal [`Inputs`], and returns what happened as [`Outputs`]. No clock, no
//! I/O, no allocation. Each component has its own file and parameter group.

pub mod battery;
pub mod brakes;
pub mod driver;
pub mod ecm;
pub mod efficiency_map;
pub mod ledger;
pub mod motor;
pub mod params;
pub mod performance;
pub mod transmission;
pub mod vehicle;

pub use battery::{BatteryParams, BatteryState, BatteryStep};
pub use brakes::{BrakeParams, BrakeSplit};
pub use driver::{DriverParams, DriverState, PedalScales, Pedals};
pub use ecm::{BatteryModel, EcmParams, EcmState};
pub use efficiency_map::{EfficiencyMap, MapKind};
pub use ledger::EnergyLedger;
pub use motor::{EnvelopeRegion, MotorParams};
pub use params::{AuxiliaryParams, ParamError, Params};
pub use vehicle::{RoadParams, VehicleParams};

/// Exact discrete gain of a first-order low-pass over one step: `1 − exp(−dt/τ)`.
#[inline]
pub fn low_pass_gain(dt_s: f64, tau_s: f64) -> f64 {
    -(-dt_s / tau_s).exp_m1()
}

/// A low-pass gain remembered for the `(dt, τ)` it was computed for, so a fixed-step loop pays
/// for the exponential once.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GainCache {
    dt_s: f64,
    tau_s: f64,
    gain: f64,
}

impl GainCache {
    #[inline]
    pub fn gain(&mut self, dt_s: f64, tau_s: f64) -> f64 {
        if self.dt_s != dt_s || self.tau_s != tau_s {
            *self = Self {
                dt_s,
                tau_s,
                gain: low_pass_gain(dt_s, tau_s),
            };
        }
        self.gain
    }
}

/// The plant's state between steps.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub step: u64,
    pub speed_mps: f64,
    pub distance_m: f64,
    pub battery: BatteryState,
    pub ledger: EnergyLedger,
    /// RC branch voltages of the equivalent-circuit battery (`battery.model: ecm`).
    pub ecm: EcmState,
    battery_filter: GainCache,
    exp_zone: battery::ExpZoneCache,
    grade: vehicle::Grade,
    envelope_cursor: motor::TableCursor,
}

impl State {
    /// At rest, battery at its initial SOC.
    pub fn new(params: &Params) -> Self {
        Self {
            step: 0,
            speed_mps: 0.0,
            distance_m: 0.0,
            battery: BatteryState::new(&params.battery),
            ledger: EnergyLedger::default(),
            ecm: EcmState::default(),
            battery_filter: GainCache::default(),
            exp_zone: battery::ExpZoneCache::default(),
            grade: vehicle::Grade::default(),
            envelope_cursor: motor::TableCursor::default(),
        }
    }

    /// Cell voltage with no current flowing [V], as the selected battery model gives it: what
    /// a plant reports before its first step.
    pub fn cell_rest_voltage_v(&self, params: &Params) -> f64 {
        let b = &params.battery;
        match b.model {
            BatteryModel::Generic => {
                b.cell_open_circuit_voltage_v(self.battery.soc, self.battery.filtered_current_a)
            }
            BatteryModel::Ecm => b.ecm.rest_voltage_v(self.battery.soc, &self.ecm),
        }
    }

    /// Consumption so far [Wh/km]; not defined (`None`) until a metre has been driven — the
    /// one rule for every summary (README "The main job").
    pub fn consumption_wh_per_km(&self) -> Option<f64> {
        (self.distance_m >= 1.0).then(|| self.ledger.battery_wh() / (self.distance_m / 1000.0))
    }

    /// Range estimate from the consumption so far (eqs. 20–21) [km]; not defined while the
    /// consumption is not, or is not positive (no energy drawn per km: no finite range).
    pub fn range_estimate(&self, params: &Params) -> Option<f64> {
        self.consumption_wh_per_km()
            .filter(|&wh_per_km| wh_per_km > 0.0)
            .map(|wh_per_km| params.battery.usable_energy_wh() / wh_per_km)
    }

    /// [`State::consumption_wh_per_km`] as a message field carries it: 0 while not defined.
    pub fn wh_per_km(&self) -> f64 {
        self.consumption_wh_per_km().unwrap_or(0.0)
    }

    /// [`State::range_estimate`] as a message field carries it: 0 while not defined.
    pub fn range_estimate_km(&self, params: &Params) -> f64 {
        self.range_estimate(params).unwrap_or(0.0)
    }
}

/// Inputs for one step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Inputs {
    /// Accelerator pedal `a ∈ [0, 1]`.
    pub accelerator: f64,
    /// Brake pedal `b ∈ [0, 1]`.
    pub brake: f64,
    /// Extra road grade on top of `road.grade_deg` (e.g. from the cycle) [rad].
    pub grade_rad: f64,
}

/// Limits that bound a step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Limits {
    pub motor_torque: bool,
    pub motor_power: bool,
    pub motor_rpm: bool,
    pub battery_power: bool,
    pub regen_power: bool,
    pub battery_empty: bool,
    pub battery_full: bool,
}

impl Limits {
    /// The limits that follow from the state of charge alone: what a step at `soc` starts from,
    /// and all a state at rest (before any step) can say.
    #[inline]
    pub fn at_soc(soc: f64, battery: &BatteryParams) -> Self {
        Self {
            battery_empty: soc <= battery.soc_min,
            battery_full: soc >= battery.soc_max,
            ..Self::default()
        }
    }

    /// Did a traction-side limit (not regen) keep the vehicle from what was demanded?
    pub fn traction_limited(&self) -> bool {
        self.motor_torque
            || self.motor_power
            || self.motor_rpm
            || self.battery_power
            || self.battery_empty
    }
}

/// What one step did. Torques, forces and powers are held over the step; speed, distance and
/// SOC are the state at its end.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Outputs {
    /// Pedals as applied, after sanitizing.
    pub accelerator: f64,
    pub brake: f64,
    /// The inputs were not finite or out of [0, 1], or both pedals were pressed.
    pub inputs_sanitized: bool,
    pub speed_mps: f64,
    pub distance_m: f64,
    pub acceleration_mps2: f64,
    /// Motor speed at the start of the step, where the envelope was evaluated.
    pub motor_speed_rpm: f64,
    /// Shaft torque: positive motoring, negative generating.
    pub motor_torque_nm: f64,
    /// Mean shaft power over the step, signed like the torque.
    pub motor_shaft_power_w: f64,
    pub grade_rad: f64,
    pub tractive_force_n: f64,
    pub aero_force_n: f64,
    pub rolling_force_n: f64,
    pub grade_force_n: f64,
    pub brakes: BrakeSplit,
    pub battery: BatteryStep,
    pub soc: f64,
    pub limits: Limits,
}

/// A pedal value the model can use: NaN/inf become 0, the rest is clamped into [0, 1].
#[inline(always)]
fn sanitize_pedal(value: f64) -> (f64, bool) {
    // The usual pedal first: one range test (false for NaN), then the rare repairs.
    if (0.0..=1.0).contains(&value) {
        (value, false)
    } else if !value.is_finite() {
        (0.0, true)
    } else {
        (value.clamp(0.0, 1.0), true)
    }
}

/// `number.min(b)` where `number` is never NaN (a sanitized pedal's torque, a validated
/// parameter): the value `f64::min` gives there, including which zero, without its NaN select.
#[inline(always)]
fn min_of_number(number: f64, b: f64) -> f64 {
    if b < number {
        b
    } else {
        number
    }
}

/// Motion over one step under constant forces: end speed, displacement and acceleration.
/// Resisting forces (`resist_n ≥ 0`) only oppose motion: from rest the vehicle moves only when
/// `drive_n` beats them, and it never goes backwards (it stops within the step instead).
#[inline]
fn integrate_motion(
    speed_mps: f64,
    drive_n: f64,
    resist_n: f64,
    inverse_mass_per_kg: f64,
    dt_s: f64,
) -> (f64, f64, f64) {
    let net_n = drive_n - resist_n;
    if speed_mps <= 0.0 && net_n <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    let accel = net_n * inverse_mass_per_kg;
    let end_speed = speed_mps + accel * dt_s;
    if end_speed < 0.0 {
        // Stops at t = v0 / |a| within the step.
        (0.0, 0.5 * speed_mps * speed_mps / -accel, accel)
    } else {
        (end_speed, 0.5 * (speed_mps + end_speed) * dt_s, accel)
    }
}

/// The cells as a source over a step: the open-circuit cell voltage, the pack's power limit, and
/// for the ECM (`ECM`, i.e. `battery.model: ecm`) its mean-over-the-step Thevenin equivalent
/// (the generic model's is V_oc behind R0).
#[inline(always)]
fn battery_source<const ECM: bool>(
    battery_params: &BatteryParams,
    state: &mut State,
    dt_s: f64,
) -> (f64, f64, Option<ecm::StepSource>) {
    let soc = state.battery.soc;
    if ECM {
        let source = battery_params.ecm.step_source(soc, &mut state.ecm, dt_s);
        let max_w = battery::pack_power_limit_w(
            battery_params.cells_total,
            source.open_circuit_v,
            source.resistance_ohm,
        );
        (source.open_circuit_v, max_w, Some(source))
    } else {
        let it = battery_params.extracted_charge_ah(soc);
        let exp_zone = state.exp_zone.exp_neg(battery_params.cell_b_per_ah, it);
        let voc = battery_params.cell_open_circuit_voltage_at_v(
            it,
            state.battery.filtered_current_a,
            exp_zone,
        );
        (voc, battery_params.max_pack_power_w(voc), None)
    }
}

/// Draw `pack_power_w` (within the limit of [`battery_source`]) from the selected cell model.
#[inline(always)]
fn battery_draw(
    battery_params: &BatteryParams,
    state: &mut State,
    cell_voc: f64,
    ecm_source: Option<&ecm::StepSource>,
    pack_power_w: f64,
    dt_s: f64,
    filter_gain: f64,
) -> BatteryStep {
    match ecm_source {
        None => battery::step(
            battery_params,
            &mut state.battery,
            cell_voc,
            pack_power_w,
            dt_s,
            filter_gain,
        ),
        Some(source) => ecm::step(
            battery_params,
            &mut state.battery,
            &mut state.ecm,
            source,
            pack_power_w,
            dt_s,
            filter_gain,
        ),
    }
}

/// The battery alone for one step (a load pulse, a bench test): draw `pack_power_w` (positive
/// discharging), limited to what the pack can give, from the selected cell model. Updates SOC
/// and the cell model's state only; the vehicle and the ledger are untouched.
#[inline]
pub fn step_battery(
    params: &Params,
    state: &mut State,
    pack_power_w: f64,
    dt_s: f64,
) -> BatteryStep {
    let (cell_voc, max_pack_power_w, source) = match params.battery.model {
        BatteryModel::Generic => battery_source::<false>(&params.battery, state, dt_s),
        BatteryModel::Ecm => battery_source::<true>(&params.battery, state, dt_s),
    };
    let filter_gain = state
        .battery_filter
        .gain(dt_s, params.battery.current_filter_tau_s);
    battery_draw(
        &params.battery,
        state,
        cell_voc,
        source.as_ref(),
        pack_power_w.min(max_pack_power_w),
        dt_s,
        filter_gain,
    )
}

/// Most torque reductions a battery-limited step tries before clamping the power (a map's
/// losses are not proportional to the torque; constants need one).
const BATTERY_LIMIT_PASSES: usize = 8;

/// What [`step`] needs besides the parameters that depends only on them and `dt`: a loop with
/// a fixed step computes it once ([`Prepared::new`]) instead of checking a cache every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prepared {
    pub dt_s: f64,
    /// `1 − exp(−dt/τ)` of the battery's `i*` filter.
    pub battery_filter_gain: f64,
}

impl Prepared {
    pub fn new(params: &Params, dt_s: f64) -> Self {
        Self {
            dt_s,
            battery_filter_gain: low_pass_gain(dt_s, params.battery.current_filter_tau_s),
        }
    }
}

/// Advance the plant by `dt_s` (> 0). Forces are evaluated at the start of the step and held
/// over it; displacement is exact for constant acceleration, and shaft power is torque times the
/// mean motor speed over the step, so the energy ledger closes to rounding.
// Always inlined: one call site per loop, and the caller drops the outputs it does not read.
#[inline(always)]
pub fn step(params: &Params, state: &mut State, inputs: &Inputs, dt_s: f64) -> Outputs {
    // A caller whose dt or parameters may change between steps: the gain comes from the cache
    // (the same value `Prepared::new` computes).
    let battery_filter_gain = state
        .battery_filter
        .gain(dt_s, params.battery.current_filter_tau_s);
    let prepared = Prepared {
        dt_s,
        battery_filter_gain,
    };
    step_prepared(params, &prepared, state, inputs)
}

/// [`step`] with the per-run constants computed by the caller; `prepared` must come from
/// `Prepared::new(params, dt_s)` for these `params`.
#[inline(always)]
pub fn step_prepared(
    params: &Params,
    prepared: &Prepared,
    state: &mut State,
    inputs: &Inputs,
) -> Outputs {
    // One copy of the step per cell model: the generic model's copy tests no model and carries
    // no (empty) ECM source through the step.
    match params.battery.model {
        BatteryModel::Generic => step_cells::<false>(params, prepared, state, inputs),
        BatteryModel::Ecm => step_cells::<true>(params, prepared, state, inputs),
    }
}

/// [`step_prepared`] for one cell model (`ECM`: `battery.model: ecm`).
#[inline(always)]
fn step_cells<const ECM: bool>(
    params: &Params,
    prepared: &Prepared,
    state: &mut State,
    inputs: &Inputs,
) -> Outputs {
    let dt_s = prepared.dt_s;
    let vehicle = &params.vehicle;
    let motor = &params.motor;
    let battery_params = &params.battery;

    // Inputs the state can trust.
    let (mut accelerator, bad_a) = sanitize_pedal(inputs.accelerator);
    let (brake, bad_b) = sanitize_pedal(inputs.brake);
    let both = accelerator > 0.0 && brake > 0.0;
    if both {
        accelerator = 0.0; // the brake wins
    }
    let extra_grade_rad = if inputs.grade_rad.is_finite() {
        inputs.grade_rad
    } else {
        0.0
    };
    let grade_rad = params.road.grade_deg.to_radians() + extra_grade_rad;

    let v0 = state.speed_mps;
    let omega0 = transmission::motor_speed_radps(vehicle, v0);
    let rpm0 = transmission::radps_to_rpm(omega0);

    let soc = state.battery.soc;
    let mut limits = Limits::at_soc(soc, battery_params);
    let (cell_voc, max_pack_power_w, ecm_source) =
        battery_source::<ECM>(battery_params, state, dt_s);

    // Motor torque demand, envelope and SOC limit (eq. 14).
    let demand_nm = accelerator * motor.max_torque_nm;
    let (available_nm, region) = motor.available_torque_from(rpm0, &mut state.envelope_cursor);
    let mut torque_nm = min_of_number(demand_nm, available_nm);
    if limits.battery_empty {
        // An empty battery, not the motor, is what limits the vehicle then.
        torque_nm = 0.0;
    } else if demand_nm > 0.0 && demand_nm >= available_nm {
        // At (or beyond) the envelope the motor, not the pedal, sets the torque.
        match region {
            EnvelopeRegion::Torque => limits.motor_torque = true,
            EnvelopeRegion::Power => limits.motor_power = true,
            EnvelopeRegion::OverSpeed => limits.motor_rpm = true,
        }
    }

    // Resisting forces at the start of the step.
    let grade = *state.grade.update(grade_rad);
    let aero_n = vehicle.aero_force_n(v0);
    let rolling_n = vehicle.rolling_force_on_n(v0, &grade);
    let grade_n = vehicle.grade_force_on_n(&grade);
    let mut split = brakes::split(
        vehicle,
        &params.brakes,
        brake,
        v0,
        omega0,
        available_nm,
        !limits.battery_full,
    );
    limits.regen_power = split.regen_power_limited;
    let resist_n = aero_n + rolling_n + split.regen_force_n + split.friction_force_n;
    let effective_mass_kg = vehicle.effective_mass_kg();
    // Reciprocals of parameters: computed off the state's dependency chain, multiplied on it.
    let inverse_mass_per_kg = 1.0 / effective_mass_kg;
    let per_dt = 1.0 / dt_s;
    let aux_w = min_of_number(params.auxiliary.power_w, max_pack_power_w);

    let mut tractive_n = transmission::tractive_force_n(vehicle, torque_nm);
    let (mut v1, mut distance_m, mut accel) = integrate_motion(
        v0,
        tractive_n - grade_n,
        resist_n,
        inverse_mass_per_kg,
        dt_s,
    );
    // Mean shaft speed over the step: ω̄·dt = d·G/R_w.
    let shaft_angle_per_m = vehicle.gear_ratio / vehicle.wheel_radius_m;
    let mean_rpm =
        |distance_m: f64| transmission::radps_to_rpm(distance_m * shaft_angle_per_m * per_dt);
    let mut traction_shaft_w = torque_nm * distance_m * shaft_angle_per_m * per_dt;
    let mut traction_electrical_w =
        motor.electrical_power_at_w(traction_shaft_w, mean_rpm(distance_m), torque_nm);

    // The cells cannot give more than V_oc²/4R0. With constant efficiencies scaling the torque
    // down by the excess is enough in one pass (a smaller torque never raises the mean speed); a
    // map is not linear in torque, so its scaling repeats until within the budget.
    let traction_budget_w = max_pack_power_w - aux_w;
    if traction_electrical_w > traction_budget_w {
        limits.battery_power = true;
        for _ in 0..BATTERY_LIMIT_PASSES {
            let scale = (traction_budget_w / traction_electrical_w).max(0.0);
            torque_nm *= scale;
            tractive_n = transmission::tractive_force_n(vehicle, torque_nm);
            (v1, distance_m, accel) = integrate_motion(
                v0,
                tractive_n - grade_n,
                resist_n,
                inverse_mass_per_kg,
                dt_s,
            );
            traction_shaft_w = torque_nm * distance_m * shaft_angle_per_m * per_dt;
            traction_electrical_w =
                motor.electrical_power_at_w(traction_shaft_w, mean_rpm(distance_m), torque_nm);
            if torque_nm == 0.0 || traction_electrical_w <= traction_budget_w * (1.0 + 1e-12) {
                break;
            }
        }
        traction_electrical_w = traction_electrical_w.min(traction_budget_w.max(0.0));
    }

    // Only a brake pedal puts regen through the motor. Without one the split is all +0, its cap
    // cannot bind, and the regen powers are the exact zeros the braking branch would give (+0 at
    // the shaft, ±0 electrical): every sum below that adds them is the same without them.
    let braking = brake > 0.0;
    let (regen_shaft_w, regen_electrical_w) = if braking {
        // The regen limit was set at the step's start speed; a vehicle that speeds up while
        // braking (downhill) would push more than the limit through the motor at the mean speed.
        // Friction takes that excess: the total brake force, and so the motion, stay as
        // integrated.
        let mean_motor_speed_radps = distance_m * shaft_angle_per_m * per_dt;
        if split.cap_regen_power(
            vehicle,
            mean_motor_speed_radps,
            params.brakes.max_regen_power_w,
        ) {
            limits.regen_power = true;
        }
        let regen_shaft_w = split.regen_shaft_torque_nm * mean_motor_speed_radps;
        let regen_electrical_w = motor.electrical_power_at_w(
            -regen_shaft_w,
            transmission::radps_to_rpm(mean_motor_speed_radps),
            split.regen_shaft_torque_nm,
        );
        (regen_shaft_w, regen_electrical_w)
    } else {
        (0.0, -0.0)
    };
    let pack_power_w = traction_electrical_w + regen_electrical_w + aux_w;

    let battery_step = battery_draw(
        battery_params,
        state,
        cell_voc,
        ecm_source.as_ref(),
        pack_power_w,
        dt_s,
        prepared.battery_filter_gain,
    );

    // Ledger: every term is force × the same displacement, or power × dt.
    let m = &mut state.ledger;
    m.battery_j += pack_power_w * dt_s;
    m.auxiliary_j += aux_w * dt_s;
    m.traction_electrical_j += traction_electrical_w * dt_s;
    let traction_inverter_loss_j = (traction_electrical_w - traction_shaft_w) * dt_s;
    let traction_drivetrain_loss_j = (traction_shaft_w - tractive_n * distance_m * per_dt) * dt_s;
    if braking {
        m.motor_inverter_loss_j +=
            traction_inverter_loss_j + (regen_shaft_w + regen_electrical_w) * dt_s;
        m.drivetrain_loss_j +=
            traction_drivetrain_loss_j + (split.regen_force_n * distance_m - regen_shaft_w * dt_s);
        m.friction_brake_j += split.friction_force_n * distance_m;
        m.regen_wheel_j += split.regen_force_n * distance_m;
        m.regen_recovered_j += -regen_electrical_w * dt_s;
    } else {
        // No brake pedal: every braking term above is an exact ±0, and a sum that starts at +0
        // is never −0, so leaving them out changes no bit of the ledger.
        m.motor_inverter_loss_j += traction_inverter_loss_j;
        m.drivetrain_loss_j += traction_drivetrain_loss_j;
    }
    m.aero_j += aero_n * distance_m;
    m.rolling_j += rolling_n * distance_m;
    m.grade_j += grade_n * distance_m;
    m.kinetic_j += 0.5 * effective_mass_kg * (v1 * v1 - v0 * v0);
    m.battery_ohmic_j += battery_step.ohmic_loss_w * dt_s;

    state.speed_mps = v1;
    state.distance_m += distance_m;
    state.step += 1;

    let regen_torque_nm = if distance_m > 0.0 {
        split.regen_shaft_torque_nm
    } else {
        0.0
    };
    Outputs {
        accelerator,
        brake,
        inputs_sanitized: bad_a || bad_b || both,
        speed_mps: v1,
        distance_m: state.distance_m,
        acceleration_mps2: accel,
        motor_speed_rpm: rpm0,
        motor_torque_nm: torque_nm - regen_torque_nm,
        motor_shaft_power_w: traction_shaft_w - regen_shaft_w,
        grade_rad,
        tractive_force_n: tractive_n,
        aero_force_n: aero_n,
        rolling_force_n: rolling_n,
        grade_force_n: grade_n,
        brakes: split,
        battery: battery_step,
        soc: state.battery.soc,
        limits,
    }
}
