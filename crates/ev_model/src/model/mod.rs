//! The ROS-free model core: the paper's forward-approach EV model with its errors corrected
//! (docs/model.md).
//!
//! Plain data in, plain data out: [`step`] advances a [`State`] by an explicit `dt` under a
//! [`Params`] set and pedal [`Inputs`], and returns what happened as [`Outputs`]. No clock, no
//! I/O, no allocation. The physical state is [`State`]; what only speeds a run up (memoized
//! gains, a carried exponential, a table cursor) is in [`Caches`], kept beside it by the caller.
//!
//! Each component has its own file, parameter group and step output: the cells ([`cells`]: the
//! generic model and the ECM behind one trait), the motor ([`motor`]: envelope and efficiency),
//! the drivetrain ([`transmission`]), the brakes ([`brakes`]), the body ([`vehicle`]), and beside
//! them the kinematic steering and pose ([`lateral`], stepped by whoever needs a pose); the
//! step is the short list of their calls below, and the [`ledger`] books what each did.

pub mod battery;
pub mod brakes;
pub mod cells;
pub mod climate;
pub mod driver;
pub mod ecm;
pub mod efficiency_map;
pub mod lateral;
pub mod ledger;
pub mod motor;
pub mod params;
pub mod performance;
pub mod thermal;
pub mod transmission;
pub mod vehicle;

pub use battery::{BatteryParams, BatteryState, BatteryStep};
pub use brakes::{BrakeParams, BrakeSplit};
pub use cells::{CellModel, EcmCells, GenericCells};
pub use climate::{
    CabinHvac, CabinModel, CabinParams, ClimateControl, ClimateState, ControlModel, HeatSource,
    PackConditioning,
};
pub use driver::{DriverParams, DriverState, PedalScales, Pedals};
pub use ecm::{BatteryModel, EcmParams, EcmState};
pub use efficiency_map::{EfficiencyMap, MapInterpolation, MapKind};
pub use lateral::{DeadTime, Kinematics, SteeringParams};
pub use ledger::EnergyLedger;
pub use motor::{EnvelopeRegion, MotorParams, TractionTorque};
pub use params::{AuxiliaryParams, ParamError, ParamProblem, Params};
pub use thermal::{
    Arrhenius, CellConstants, DeratingModel, DeratingParams, EffectsModel, EnvironmentParams,
    TemperatureEffectsParams, ThermalModel, ThermalParams,
};
pub use transmission::Drivetrain;
pub use vehicle::{RoadLoad, RoadParams, VehicleParams};

use cells::with_cell_model;

/// Exact discrete gain of a first-order low-pass over one step: `1 − exp(−dt/τ)`.
#[inline]
pub fn low_pass_gain(dt_s: f64, tau_s: f64) -> f64 {
    -(-dt_s / tau_s).exp_m1()
}

/// A low-pass gain remembered for the `(dt, τ)` it was computed for, so a fixed-step loop pays
/// for the exponential once.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// The plant's physical state between steps: what a run carries from one step to the next.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct State {
    pub step: u64,
    pub speed_mps: f64,
    pub distance_m: f64,
    pub battery: BatteryState,
    pub ledger: EnergyLedger,
    /// RC branch voltages of the equivalent-circuit battery (`battery.model: ecm`).
    pub ecm: EcmState,
    /// The cells' temperature (docs/model.md, "Battery temperature") [°C].
    #[serde(default = "default_temperature_c")]
    pub battery_temperature_c: f64,
    /// The cabin's temperature (docs/model.md, "Cabin and climate control") [°C].
    #[serde(default = "default_temperature_c")]
    pub cabin_temperature_c: f64,
    /// The climate controls' integral terms.
    #[serde(default)]
    pub climate: ClimateState,
}

fn default_temperature_c() -> f64 {
    thermal::DEFAULT_AMBIENT_C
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
            battery_temperature_c: params.battery_temperature_initial_c(),
            cabin_temperature_c: params.cabin_temperature_initial_c(),
            climate: ClimateState::default(),
        }
    }

    /// Cell voltage with no current flowing [V], as the selected battery model gives it: what
    /// a plant reports before its first step.
    pub fn cell_rest_voltage_v(&self, params: &Params) -> f64 {
        let cell = params.battery.nominal_cell().at(
            params.battery.arrhenius().as_ref(),
            self.battery_temperature_c,
            params.environment.ambient_temperature_c,
        );
        with_cell_model!(params.battery.model, C => C::rest_voltage_v(&params.battery, &cell, self))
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

/// A run's caches: values that depend on a parameter and `dt` or on the previous step, kept so
/// that a fixed-step loop does not recompute them. Not physics: a run starts with
/// `Caches::default()` beside `State::new` and hands both to every step. The generic cell's
/// `exp(−B·it)` is carried as a series from step to step (exact to rounding, not to the bit), so
/// a run's bits depend on the caches starting fresh with its state.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Caches {
    battery_filter: GainCache,
    #[serde(default)]
    battery_thermal: GainCache,
    #[serde(default)]
    cabin_thermal: GainCache,
    pub(crate) exp_zone: battery::ExpZoneCache,
    ecm_gains: [GainCache; 2],
    pub(crate) grade: vehicle::Grade,
    pub(crate) envelope_cursor: motor::TableCursor,
}

/// The steepest grade the model takes, from any source (`road.grade_deg`, a cycle, a route, an
/// extra grade input; docs/model.md, "Inputs"): 45°.
pub const MAX_GRADE_RAD: f64 = std::f64::consts::FRAC_PI_4;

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

    /// The motor's envelope bound the torque in `region`.
    #[inline(always)]
    pub fn bound_by(&mut self, region: EnvelopeRegion) {
        match region {
            EnvelopeRegion::Torque => self.motor_torque = true,
            EnvelopeRegion::Power => self.motor_power = true,
            EnvelopeRegion::OverSpeed => self.motor_rpm = true,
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
    /// Electrical power of the cabin's HVAC and the pack's conditioning, held over the step.
    pub hvac_power_w: f64,
    pub battery: BatteryStep,
    pub soc: f64,
    pub limits: Limits,
}

impl Outputs {
    /// Before the first step there are no outputs: the state at rest, the pack at its
    /// open-circuit voltage (no current flows), the SOC limits a full or empty pack already has.
    pub fn at_rest(params: &Params, state: &State) -> Self {
        let cell_v = state.cell_rest_voltage_v(params);
        let mut out = Self {
            speed_mps: state.speed_mps,
            distance_m: state.distance_m,
            soc: state.battery.soc,
            limits: Limits::at_soc(state.battery.soc, &params.battery),
            ..Self::default()
        };
        out.battery.cell_voltage_v = cell_v;
        out.battery.pack_voltage_v = cell_v * f64::from(params.battery.cells_series);
        out
    }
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
pub(crate) fn min_of_number(number: f64, b: f64) -> f64 {
    if b < number {
        b
    } else {
        number
    }
}

/// The inputs as the step applies them.
#[derive(Clone, Copy)]
struct Applied {
    accelerator: f64,
    brake: f64,
    sanitized: bool,
    grade_rad: f64,
}

impl Applied {
    /// Pedals the state can trust (the brake wins over both pressed) and the road's grade.
    #[inline(always)]
    fn of(inputs: &Inputs, road: &RoadParams) -> Self {
        let (mut accelerator, bad_a) = sanitize_pedal(inputs.accelerator);
        let (brake, bad_b) = sanitize_pedal(inputs.brake);
        let both = accelerator > 0.0 && brake > 0.0;
        if both {
            accelerator = 0.0;
        }
        let extra_grade_rad = if inputs.grade_rad.is_finite() {
            inputs.grade_rad
        } else {
            0.0
        };
        Self {
            accelerator,
            brake,
            sanitized: bad_a || bad_b || both,
            grade_rad: road.grade_deg.to_radians() + extra_grade_rad,
        }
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

/// The battery alone for one step (a load pulse, a bench test): draw `pack_power_w` (positive
/// discharging), limited to what the pack can give, from the selected cell model. Updates SOC,
/// the cell model's state and the cells' temperature only; the vehicle and the ledger are
/// untouched.
#[inline]
pub fn step_battery(
    params: &Params,
    state: &mut State,
    caches: &mut Caches,
    pack_power_w: f64,
    dt_s: f64,
) -> BatteryStep {
    let prepared = Prepared::cached(params, caches, dt_s);
    with_cell_model!(params.battery.model, C => {
        let cell = prepared.cell(params, state);
        let (cell_voc, max_pack_power_w, source) =
            C::source(&params.battery, &cell, state, caches, dt_s);
        let max_pack_power_w = prepared.power_limit_w(params, state, max_pack_power_w);
        let step = C::draw(
            &params.battery,
            state,
            cell_voc,
            &source,
            pack_power_w.min(max_pack_power_w),
            dt_s,
            prepared.battery_filter_gain,
        );
        prepared.heat(params, &cell, state, &step, 0.0);
        step
    })
}

/// Most torque reductions a battery-limited step tries before clamping the power (a map's
/// losses are not proportional to the torque; constants need one).
pub(crate) const BATTERY_LIMIT_PASSES: usize = 8;

/// What [`step`] needs besides the parameters that depends only on them and `dt`: a loop with
/// a fixed step computes it once ([`Prepared::new`]) instead of checking a cache every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prepared {
    pub dt_s: f64,
    /// `1 − exp(−dt/τ)` of the battery's `i*` filter.
    pub battery_filter_gain: f64,
    /// `1 − exp(−dt/τ)` of the lumped thermal model.
    pub battery_thermal_gain: f64,
    /// The cell's temperature effects, `None` when off.
    pub temperature_effects: Option<Arrhenius>,
    /// A cabin or the pack's conditioning is on: the step runs the climate controls.
    pub climate_on: bool,
    /// `1 − exp(−dt·UA/C)` of the cabin.
    pub cabin_gain: f64,
    /// The pack's power limit follows its temperature (`battery.derating.model: window`).
    pub derating_on: bool,
}

impl Prepared {
    pub fn new(params: &Params, dt_s: f64) -> Self {
        Self {
            dt_s,
            battery_filter_gain: low_pass_gain(dt_s, params.battery.current_filter_tau_s),
            battery_thermal_gain: low_pass_gain(dt_s, params.battery.thermal.time_constant_s),
            temperature_effects: params.battery.arrhenius(),
            climate_on: params.climate_on(),
            cabin_gain: low_pass_gain(dt_s, params.cabin.time_constant_s()),
            derating_on: params.battery.derating.model != thermal::DeratingModel::None,
        }
    }

    /// What [`Prepared::new`] gives, its gains from `caches` (a caller whose dt or parameters
    /// may change between steps).
    #[inline(always)]
    fn cached(params: &Params, caches: &mut Caches, dt_s: f64) -> Self {
        let b = &params.battery;
        Self {
            dt_s,
            battery_filter_gain: caches.battery_filter.gain(dt_s, b.current_filter_tau_s),
            battery_thermal_gain: caches.battery_thermal.gain(dt_s, b.thermal.time_constant_s),
            temperature_effects: b.arrhenius(),
            climate_on: params.climate_on(),
            cabin_gain: caches
                .cabin_thermal
                .gain(dt_s, params.cabin.time_constant_s()),
            derating_on: b.derating.model != thermal::DeratingModel::None,
        }
    }

    /// The pack's power limit `max_pack_power_w`, derated by the cells' temperature at the
    /// step's start when the parameters ask (docs/model.md, "Cabin and climate control").
    #[inline(always)]
    fn power_limit_w(&self, params: &Params, state: &State, max_pack_power_w: f64) -> f64 {
        if self.derating_on {
            max_pack_power_w * params.battery.derating.factor(state.battery_temperature_c)
        } else {
            max_pack_power_w
        }
    }

    /// The generic cell's constants at the cells' temperature at the step's start.
    #[inline(always)]
    fn cell(&self, params: &Params, state: &State) -> CellConstants {
        params.battery.nominal_cell().at(
            self.temperature_effects.as_ref(),
            state.battery_temperature_c,
            params.environment.ambient_temperature_c,
        )
    }

    /// The cells' heat over the step that drew `step` (`N·(R·I² − ∂E/∂T·I·T)` at the step's
    /// start temperature) and the conditioning's `conditioning_w`, into the lumped model: the
    /// new temperature and where the heat went.
    #[inline(always)]
    fn heat(
        &self,
        params: &Params,
        cell: &CellConstants,
        state: &mut State,
        step: &BatteryStep,
        conditioning_w: f64,
    ) -> thermal::HeatStep {
        let b = &params.battery;
        // Temperature off (the default): no reversible heat and no lumped step to take.
        if self.temperature_effects.is_none() && b.thermal.model == ThermalModel::None {
            let generated_j = step.ohmic_loss_w * self.dt_s;
            return thermal::HeatStep {
                generated_j,
                conditioning_j: 0.0,
                stored_j: 0.0,
                to_ambient_j: generated_j,
            };
        }
        let reversible_w = f64::from(b.cells_total)
            * cell.reversible_heat_w(step.cell_current_a, state.battery_temperature_c);
        thermal::step(
            &b.thermal,
            b.cells_total,
            params.environment.ambient_temperature_c,
            &mut state.battery_temperature_c,
            step.ohmic_loss_w + reversible_w,
            conditioning_w,
            self.dt_s,
            self.battery_thermal_gain,
        )
    }
}

/// Advance the plant by `dt_s` (> 0). Forces are evaluated at the start of the step and held
/// over it; displacement is exact for constant acceleration, and shaft power is torque times the
/// mean motor speed over the step, so the energy ledger closes to rounding (docs/model.md).
// Always inlined: one call site per loop, and the caller drops the outputs it does not read.
#[inline(always)]
pub fn step(
    params: &Params,
    state: &mut State,
    caches: &mut Caches,
    inputs: &Inputs,
    dt_s: f64,
) -> Outputs {
    // A caller whose dt or parameters may change between steps: the gains come from the cache
    // (the same values `Prepared::new` computes).
    let prepared = Prepared::cached(params, caches, dt_s);
    step_prepared(params, &prepared, state, caches, inputs)
}

/// [`step`] with the per-run constants computed by the caller; `prepared` must come from
/// `Prepared::new(params, dt_s)` for these `params`.
#[inline(always)]
pub fn step_prepared(
    params: &Params,
    prepared: &Prepared,
    state: &mut State,
    caches: &mut Caches,
    inputs: &Inputs,
) -> Outputs {
    // One copy of the step per cell model: none tests the model inside.
    with_cell_model!(params.battery.model, C => step_with::<C>(params, prepared, state, caches, inputs))
}

/// What the traction side did over the step: torque after every limit, the wheel force, the
/// motion it gave, and the shaft and electrical power it took.
#[derive(Clone, Copy)]
struct Traction {
    torque_nm: f64,
    tractive_n: f64,
    end_speed_mps: f64,
    distance_m: f64,
    acceleration_mps2: f64,
    shaft_w: f64,
    electrical_w: f64,
}

/// The step's forces on the body, held over the step.
#[derive(Clone, Copy)]
struct Body {
    start_speed_mps: f64,
    grade_n: f64,
    /// Drag, rolling resistance and both brakes: they only oppose motion.
    resist_n: f64,
    inverse_mass_per_kg: f64,
    dt_s: f64,
    /// `1/dt`, computed once per step off the state's dependency chain.
    per_dt: f64,
}

impl Body {
    #[inline(always)]
    fn motion(&self, tractive_n: f64) -> (f64, f64, f64) {
        integrate_motion(
            self.start_speed_mps,
            tractive_n - self.grade_n,
            self.resist_n,
            self.inverse_mass_per_kg,
            self.dt_s,
        )
    }
}

/// Motor torque through the drivetrain into motion, then the motor's electrical power; when
/// that exceeds what the cells can give (`V_oc²/4R0` less the auxiliaries), the torque is
/// scaled down. With constant efficiencies one pass is enough (a smaller torque never raises the
/// mean speed); a map is not linear in torque, so its scaling repeats until within the budget.
#[inline(always)]
fn traction(
    motor: &MotorParams,
    drivetrain: &Drivetrain,
    body: &Body,
    torque_nm: f64,
    traction_budget_w: f64,
    limits: &mut Limits,
) -> Traction {
    let per_dt = body.per_dt;
    let mut torque_nm = torque_nm;
    let mut tractive_n = drivetrain.tractive_force_n(torque_nm);
    let (mut v1, mut distance_m, mut accel) = body.motion(tractive_n);
    // Mean shaft speed over the step: ω̄·dt = d·G/R_w.
    let shaft_angle_per_m = drivetrain.shaft_angle_per_m();
    let mean_rpm =
        |distance_m: f64| transmission::radps_to_rpm(distance_m * shaft_angle_per_m * per_dt);
    let mut shaft_w = torque_nm * distance_m * shaft_angle_per_m * per_dt;
    let mut electrical_w = motor.electrical_power_at_w(shaft_w, mean_rpm(distance_m), torque_nm);
    if electrical_w > traction_budget_w {
        limits.battery_power = true;
        for _ in 0..BATTERY_LIMIT_PASSES {
            let scale = (traction_budget_w / electrical_w).max(0.0);
            torque_nm *= scale;
            tractive_n = drivetrain.tractive_force_n(torque_nm);
            (v1, distance_m, accel) = body.motion(tractive_n);
            shaft_w = torque_nm * distance_m * shaft_angle_per_m * per_dt;
            electrical_w = motor.electrical_power_at_w(shaft_w, mean_rpm(distance_m), torque_nm);
            if torque_nm == 0.0 || electrical_w <= traction_budget_w * (1.0 + 1e-12) {
                break;
            }
        }
        electrical_w = electrical_w.min(traction_budget_w.max(0.0));
    }
    Traction {
        torque_nm,
        tractive_n,
        end_speed_mps: v1,
        distance_m,
        acceleration_mps2: accel,
        shaft_w,
        electrical_w,
    }
}

/// The regen half of the brake split through the motor at the step's mean speed: shaft power
/// (positive absorbed) and electrical power (negative charging). Only a brake pedal puts regen
/// through the motor; without one the split is all +0, its cap cannot bind, and the powers are
/// the exact zeros the braking branch would give (+0 at the shaft, ±0 electrical), so every sum
/// that adds them is the same without them.
#[inline(always)]
fn regen(
    params: &Params,
    drivetrain: &Drivetrain,
    split: &mut BrakeSplit,
    braking: bool,
    mean_motor_speed_radps: f64,
    limits: &mut Limits,
) -> (f64, f64) {
    if !braking {
        return (0.0, -0.0);
    }
    // The regen limit was set at the step's start speed; a vehicle that speeds up while braking
    // (downhill) would push more than the limit through the motor at the mean speed. Friction
    // takes that excess: the total brake force, and so the motion, stay as integrated.
    if split.cap_regen_power(
        drivetrain,
        mean_motor_speed_radps,
        params.brakes.max_regen_power_w,
    ) {
        limits.regen_power = true;
    }
    let regen_shaft_w = split.regen_shaft_torque_nm * mean_motor_speed_radps;
    let regen_electrical_w = params.motor.electrical_power_at_w(
        -regen_shaft_w,
        transmission::radps_to_rpm(mean_motor_speed_radps),
        split.regen_shaft_torque_nm,
    );
    (regen_shaft_w, regen_electrical_w)
}

/// [`step_prepared`] for one cell model: the components in the order the energy flows.
#[inline(always)]
fn step_with<C: CellModel>(
    params: &Params,
    prepared: &Prepared,
    state: &mut State,
    caches: &mut Caches,
    inputs: &Inputs,
) -> Outputs {
    let dt_s = prepared.dt_s;
    let vehicle = &params.vehicle;
    let applied = Applied::of(inputs, &params.road);
    let drivetrain = Drivetrain::engaged(vehicle);

    let v0 = state.speed_mps;
    let omega0 = drivetrain.motor_speed_radps(v0);
    let rpm0 = transmission::radps_to_rpm(omega0);

    // Cells: what the pack can give this step.
    let mut limits = Limits::at_soc(state.battery.soc, &params.battery);
    let cell = prepared.cell(params, state);
    let (cell_voc, max_pack_power_w, source) =
        C::source(&params.battery, &cell, state, caches, dt_s);
    let max_pack_power_w = prepared.power_limit_w(params, state, max_pack_power_w);

    // Motor: the accelerator's torque within the envelope; none from an empty battery, which
    // (not the motor) is then what limits the vehicle.
    let motor_torque =
        params
            .motor
            .traction_torque(applied.accelerator, rpm0, &mut caches.envelope_cursor);
    let torque_nm = if limits.battery_empty {
        0.0
    } else {
        if let Some(region) = motor_torque.bound_by {
            limits.bound_by(region);
        }
        motor_torque.torque_nm
    };

    // Body and brakes: the resisting forces at the start of the step.
    let grade = *caches.grade.update(applied.grade_rad);
    let road = vehicle.road_load(v0, &grade);
    let mut split = brakes::split(
        vehicle,
        &drivetrain,
        &params.brakes,
        applied.brake,
        v0,
        omega0,
        motor_torque.available_nm,
        !limits.battery_full,
    );
    limits.regen_power = split.regen_power_limited;
    let effective_mass_kg = vehicle.effective_mass_kg();
    let body = Body {
        start_speed_mps: v0,
        grade_n: road.grade_n,
        resist_n: road.aero_n + road.rolling_n + split.regen_force_n + split.friction_force_n,
        // Reciprocals of parameters: computed off the state's dependency chain, multiplied on it.
        inverse_mass_per_kg: 1.0 / effective_mass_kg,
        dt_s,
        per_dt: 1.0 / dt_s,
    };
    let per_dt = body.per_dt;
    let aux_w = min_of_number(params.auxiliary.power_w, max_pack_power_w);
    // Climate: the HVAC and the pack's conditioning beside the auxiliaries, within what the
    // cells have left; off (the default), the loads are the auxiliaries' bit for bit.
    let (climate, loads_w) = if prepared.climate_on {
        let d = climate_demands(params, state, dt_s).within(max_pack_power_w - aux_w);
        (d, aux_w + d.electrical_w())
    } else {
        (climate::Demands::default(), aux_w)
    };

    // Traction within the cells' budget, then regen at the step's mean motor speed.
    let drive = traction(
        &params.motor,
        &drivetrain,
        &body,
        torque_nm,
        max_pack_power_w - loads_w,
        &mut limits,
    );
    let distance_m = drive.distance_m;
    let braking = applied.brake > 0.0;
    let (regen_shaft_w, regen_electrical_w) = regen(
        params,
        &drivetrain,
        &mut split,
        braking,
        distance_m * drivetrain.shaft_angle_per_m() * per_dt,
        &mut limits,
    );

    // Cells: the step's draw.
    let pack_power_w = drive.electrical_w + regen_electrical_w + loads_w;
    let battery_step = C::draw(
        &params.battery,
        state,
        cell_voc,
        &source,
        pack_power_w,
        dt_s,
        prepared.battery_filter_gain,
    );
    let battery_heat = prepared.heat(
        params,
        &cell,
        state,
        &battery_step,
        climate.battery.thermal_w,
    );
    let climate_flows = if prepared.climate_on {
        Some(climate_step(params, prepared, state, &climate))
    } else {
        None
    };

    state.ledger.record(&ledger::StepFlows {
        dt_s,
        per_dt,
        distance_m,
        start_speed_mps: v0,
        end_speed_mps: drive.end_speed_mps,
        effective_mass_kg,
        pack_power_w,
        aux_w,
        traction_electrical_w: drive.electrical_w,
        traction_shaft_w: drive.shaft_w,
        tractive_n: drive.tractive_n,
        braking,
        regen_shaft_w,
        regen_electrical_w,
        regen_force_n: split.regen_force_n,
        friction_force_n: split.friction_force_n,
        aero_n: road.aero_n,
        rolling_n: road.rolling_n,
        grade_n: road.grade_n,
        battery_ohmic_w: battery_step.ohmic_loss_w,
        battery_heat,
        climate: climate_flows,
    });

    state.speed_mps = drive.end_speed_mps;
    state.distance_m += distance_m;
    state.step += 1;

    let regen_torque_nm = if distance_m > 0.0 {
        split.regen_shaft_torque_nm
    } else {
        0.0
    };
    Outputs {
        accelerator: applied.accelerator,
        brake: applied.brake,
        inputs_sanitized: applied.sanitized,
        speed_mps: drive.end_speed_mps,
        distance_m: state.distance_m,
        acceleration_mps2: drive.acceleration_mps2,
        motor_speed_rpm: rpm0,
        motor_torque_nm: drive.torque_nm - regen_torque_nm,
        motor_shaft_power_w: drive.shaft_w - regen_shaft_w,
        grade_rad: applied.grade_rad,
        tractive_force_n: drive.tractive_n,
        aero_force_n: road.aero_n,
        rolling_force_n: road.rolling_n,
        grade_force_n: road.grade_n,
        brakes: split,
        hvac_power_w: climate.electrical_w(),
        battery: battery_step,
        soc: state.battery.soc,
        limits,
    }
}

/// What the cabin's HVAC and the pack's conditioning ask for at the step's start temperatures,
/// advancing their integral terms.
#[inline(never)]
fn climate_demands(params: &Params, state: &mut State, dt_s: f64) -> climate::Demands {
    let cabin = if params.cabin.model == CabinModel::Lumped {
        params.cabin.hvac.demand(
            state.cabin_temperature_c,
            &mut state.climate.cabin_integral_w,
            dt_s,
        )
    } else {
        climate::Demand::default()
    };
    let battery = params.battery.thermal.conditioning.demand(
        state.battery_temperature_c,
        &mut state.climate.battery_integral_w,
        dt_s,
    );
    climate::Demands { cabin, battery }
}

/// The cabin over the step with its HVAC's heat, and what the ledger books of both controls.
#[inline(never)]
fn climate_step(
    params: &Params,
    prepared: &Prepared,
    state: &mut State,
    demands: &climate::Demands,
) -> ledger::ClimateFlows {
    let cabin = if params.cabin.model == CabinModel::Lumped {
        climate::cabin_step(
            &params.cabin,
            params.environment.ambient_temperature_c,
            &mut state.cabin_temperature_c,
            demands.cabin.thermal_w,
            prepared.dt_s,
            prepared.cabin_gain,
        )
    } else {
        climate::CabinHeat::default()
    };
    ledger::ClimateFlows {
        hvac_cabin_j: demands.cabin.electrical_w * prepared.dt_s,
        hvac_battery_j: demands.battery.electrical_w * prepared.dt_s,
        cabin,
    }
}
