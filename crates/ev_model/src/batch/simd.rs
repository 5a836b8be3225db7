//! The driver and the model step over [`LANES`] lanes at once (docs/model.md, "Stepping
//! loop"): the scalar step's equations in the scalar step's operation order, each written lane
//! by lane in straight-line code that the compiler packs into SIMD instructions. Branches become masks: both arms are
//! computed and each lane keeps the one its scalar step would have taken. IEEE add, multiply,
//! divide and square root round the same in a vector lane as in a scalar register, and nothing
//! here is fused into a multiply-add, so every lane is the scalar step's bits.
//!
//! What the arithmetic cannot share is done lane by lane with the scalar functions themselves:
//! the motor's torque-table lookup (each lane's own cursor), the grade's `sin_cos` when a lane's
//! grade changed, and `exp` on the lanes whose carried `exp(−B·it)` refreshes.
//!
//! Covered: the generic cell with no temperature effects, no thermal model and no derating, a
//! motor with constant efficiencies (no efficiency map), no cabin or pack conditioning. [`covers`] says which parameter sets; the batch
//! steps every other lane with the scalar stepper.

use crate::model::battery::{DENOMINATOR_FLOOR, EXP_ZONE_REFRESH_STEPS, EXP_ZONE_SERIES_MAX};
use crate::model::brakes::REGEN_MIN_MOTOR_SPEED_RADPS;
use crate::model::thermal::DeratingModel;
use crate::model::vehicle::GRAVITY_MPS2;
use crate::model::{
    transmission, BatteryModel, BatteryStep, BrakeSplit, Inputs, Limits, MapKind, Outputs, Params,
    Pedals, ThermalModel, BATTERY_LIMIT_PASSES,
};
use crate::route::Route;
use crate::stepper::{Command, Stepped, Stepper};

/// Lanes per chunk: one 256-bit vector of `f64` under AVX2, two 128-bit ones under SSE2.
pub const LANES: usize = 4;

type L = [f64; LANES];
type M = [Mask; LANES];

/// A lane's condition as a vector compare leaves it: all ones or all zeros (a `bool` per lane
/// would be packed into bytes and back at every use).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Mask(u64);

impl Mask {
    #[inline(always)]
    fn on(self) -> bool {
        self.0 != 0
    }
}

impl From<bool> for Mask {
    #[inline(always)]
    fn from(b: bool) -> Self {
        Mask(u64::from(b).wrapping_neg())
    }
}

impl std::ops::BitAnd for Mask {
    type Output = Mask;
    #[inline(always)]
    fn bitand(self, other: Mask) -> Mask {
        Mask(self.0 & other.0)
    }
}

impl std::ops::BitOr for Mask {
    type Output = Mask;
    #[inline(always)]
    fn bitor(self, other: Mask) -> Mask {
        Mask(self.0 | other.0)
    }
}

impl std::ops::Not for Mask {
    type Output = Mask;
    #[inline(always)]
    fn not(self) -> Mask {
        Mask(!self.0)
    }
}

/// Each lane's condition as a [`Mask`].
#[inline(always)]
fn mask(mut f: impl FnMut(usize) -> bool) -> M {
    each(|i| Mask::from(f(i)))
}

/// `[f(0), f(1), f(2), f(3)]`: straight-line code the compiler packs into vector
/// instructions (a loop, or `array::from_fn`, is not always unrolled).
#[inline(always)]
fn each<T>(mut f: impl FnMut(usize) -> T) -> [T; LANES] {
    [f(0), f(1), f(2), f(3)]
}

#[inline(always)]
fn pick(mask: &M, a: &L, b: &L) -> L {
    each(|i| sel(mask[i], a[i], b[i]))
}

#[inline(always)]
fn any(mask: &M) -> bool {
    mask.iter().fold(Mask(0), |a, &m| a | m).on()
}

/// Does the SIMD step cover lanes of these parameters? (The others step as scalar lanes.)
pub fn covers(params: &Params) -> bool {
    let b = &params.battery;
    b.model == BatteryModel::Generic
        && b.arrhenius().is_none()
        && b.thermal.model == ThermalModel::None
        && b.derating.model == DeratingModel::None
        && !params.climate_on()
        && params.motor.efficiency_map.kind == MapKind::None
}

/// One lane's constants, as the scalar step forms them from the parameters (each product and
/// quotient grouped as the scalar expression groups it, so the bits are the same).
#[derive(Debug, Clone, Copy)]
pub(super) struct LaneConstants {
    road_grade_rad: f64,
    shaft_angle_per_m: f64,
    tractive_per_nm: f64,
    regen_wheel_denominator: f64,
    regen_shaft_per_n: f64,
    ratio: f64,
    drivetrain_efficiency: f64,
    soc_min: f64,
    soc_max: f64,
    capacity_ah: f64,
    extracted_hi_ah: f64,
    b_per_ah: f64,
    kq: f64,
    tenth_q: f64,
    floor_q: f64,
    e0_v: f64,
    a_v: f64,
    r0_ohm: f64,
    cells: f64,
    per_cell: f64,
    quarter_per_r: f64,
    cells_r0: f64,
    cells_series: f64,
    cells_parallel: f64,
    soc_per_a: f64,
    filter_gain: f64,
    aero_coefficient: f64,
    rolling_c0: f64,
    rolling_per_mps: f64,
    mass_kg: f64,
    mass_g_n: f64,
    max_brake_n: f64,
    max_regen_w: f64,
    half_effective_mass_kg: f64,
    inverse_mass_per_kg: f64,
    aux_w: f64,
    drive_efficiency: f64,
    per_drive_efficiency: f64,
    dt_s: f64,
    per_dt: f64,
    kp: f64,
    kd: f64,
    feedforward_gain: f64,
    per_tick_dt: f64,
    driver_gain: f64,
    driver_mass_kg: f64,
    per_full_accelerator_n: f64,
    per_full_brake_n: f64,
}

impl LaneConstants {
    pub(super) fn new(params: &Params, stepper: &Stepper) -> Self {
        let prepared = stepper.prepared();
        let (scales, tick_dt_s, driver_gain) = stepper.driver_constants();
        let v = &params.vehicle;
        let b = &params.battery;
        let (ratio, radius_m, eta) = (v.gear_ratio, v.wheel_radius_m, v.transmission_efficiency);
        let q = b.cell_capacity_ah;
        let cells = f64::from(b.cells_total);
        let drive_efficiency = params.motor.drive_efficiency();
        let effective_mass_kg = v.effective_mass_kg();
        let dt_s = prepared.dt_s;
        Self {
            road_grade_rad: params.road.grade_deg.to_radians(),
            shaft_angle_per_m: ratio / radius_m,
            tractive_per_nm: ratio * eta / radius_m,
            regen_wheel_denominator: eta * radius_m,
            regen_shaft_per_n: radius_m * eta / ratio,
            ratio,
            drivetrain_efficiency: eta,
            soc_min: b.soc_min,
            soc_max: b.soc_max,
            capacity_ah: q,
            extracted_hi_ah: q * (1.0 - DENOMINATOR_FLOOR),
            b_per_ah: b.cell_b_per_ah,
            kq: b.cell_k_v_per_ah * q,
            tenth_q: 0.1 * q,
            floor_q: q * DENOMINATOR_FLOOR,
            e0_v: b.cell_e0_v,
            a_v: b.cell_a_v,
            r0_ohm: b.cell_r0_ohm,
            cells,
            per_cell: 1.0 / cells,
            quarter_per_r: 0.25 / b.cell_r0_ohm,
            cells_r0: cells * b.cell_r0_ohm,
            cells_series: f64::from(b.cells_series),
            cells_parallel: f64::from(b.cells_parallel),
            soc_per_a: dt_s / (3600.0 * q),
            filter_gain: prepared.battery_filter_gain,
            aero_coefficient: 0.5 * v.air_density_kg_m3 * v.drag_coefficient * v.frontal_area_m2,
            rolling_c0: v.rolling_resistance_c0,
            rolling_per_mps: 3.6 / v.rolling_resistance_speed_ref_kmh,
            mass_kg: v.mass_kg,
            mass_g_n: v.mass_kg * GRAVITY_MPS2,
            max_brake_n: v.max_brake_force_n(),
            max_regen_w: params.brakes.max_regen_power_w,
            half_effective_mass_kg: 0.5 * effective_mass_kg,
            inverse_mass_per_kg: 1.0 / effective_mass_kg,
            aux_w: params.auxiliary.power_w,
            drive_efficiency,
            per_drive_efficiency: 1.0 / drive_efficiency,
            dt_s,
            per_dt: 1.0 / dt_s,
            kp: params.driver.kp,
            kd: params.driver.kd,
            feedforward_gain: params.driver.feedforward_gain,
            per_tick_dt: 1.0 / tick_dt_s,
            driver_gain,
            driver_mass_kg: scales.effective_mass_kg,
            per_full_accelerator_n: 1.0 / scales.full_accelerator_force_n,
            per_full_brake_n: 1.0 / scales.full_brake_force_n,
        }
    }
}

/// [`LaneConstants`] of a chunk's lanes, field by field.
macro_rules! chunk_constants {
    ($($field:ident),* $(,)?) => {
        /// The constants of [`LANES`] lanes side by side.
        #[derive(Debug, Clone, Copy)]
        pub(super) struct ChunkConstants {
            $($field: L,)*
        }

        impl ChunkConstants {
            pub(super) fn new(lanes: &[LaneConstants; LANES]) -> Self {
                Self { $($field: each(|i| lanes[i].$field),)* }
            }
        }
    };
}

chunk_constants!(
    road_grade_rad,
    shaft_angle_per_m,
    tractive_per_nm,
    regen_wheel_denominator,
    regen_shaft_per_n,
    ratio,
    drivetrain_efficiency,
    soc_min,
    soc_max,
    capacity_ah,
    extracted_hi_ah,
    b_per_ah,
    kq,
    tenth_q,
    floor_q,
    e0_v,
    a_v,
    r0_ohm,
    cells,
    per_cell,
    quarter_per_r,
    cells_r0,
    cells_series,
    cells_parallel,
    soc_per_a,
    filter_gain,
    aero_coefficient,
    rolling_c0,
    rolling_per_mps,
    mass_kg,
    mass_g_n,
    max_brake_n,
    max_regen_w,
    half_effective_mass_kg,
    inverse_mass_per_kg,
    aux_w,
    drive_efficiency,
    per_drive_efficiency,
    dt_s,
    per_dt,
    kp,
    kd,
    feedforward_gain,
    per_tick_dt,
    driver_gain,
    driver_mass_kg,
    per_full_accelerator_n,
    per_full_brake_n,
);

/// `MotorParams::electrical_power_w`: divide by the drive efficiency motoring, multiply
/// generating.
#[inline(always)]
fn electrical_w(c: &ChunkConstants, shaft_w: &L) -> L {
    each(|i| {
        let motoring = shaft_w[i] * c.per_drive_efficiency[i];
        let generating = shaft_w[i] * c.drive_efficiency[i];
        if shaft_w[i] >= 0.0 {
            motoring
        } else {
            generating
        }
    })
}

/// A lane's choice between two values both computed: a select, not a branch.
#[inline(always)]
fn sel(mask: impl Into<Mask>, a: f64, b: f64) -> f64 {
    if mask.into().on() {
        a
    } else {
        b
    }
}

/// `f64::clamp`'s two comparisons, without its check of `lo ≤ hi` (true of every bound here).
#[inline(always)]
fn clamp(value: f64, lo: f64, hi: f64) -> f64 {
    let value = sel(value < lo, lo, value);
    sel(value > hi, hi, value)
}

/// `integrate_motion` (model/mod.rs) at the body's forces of the step.
#[inline(always)]
fn motion(c: &ChunkConstants, v0: &L, grade_n: &L, resist_n: &L, tractive_n: &L) -> (L, L, L) {
    let net_n: L = each(|i| (tractive_n[i] - grade_n[i]) - resist_n[i]);
    let at_rest: M = mask(|i| (v0[i] <= 0.0) & (net_n[i] <= 0.0));
    let accel: L = each(|i| net_n[i] * c.inverse_mass_per_kg[i]);
    let end_speed: L = each(|i| v0[i] + accel[i] * c.dt_s[i]);
    let stops: M = mask(|i| end_speed[i] < 0.0);
    let stop_m: L = each(|i| 0.5 * v0[i] * v0[i] / -accel[i]);
    let run_m: L = each(|i| 0.5 * (v0[i] + end_speed[i]) * c.dt_s[i]);
    (
        each(|i| sel(at_rest[i] | stops[i], 0.0, end_speed[i])),
        each(|i| sel(at_rest[i], 0.0, sel(stops[i], stop_m[i], run_m[i]))),
        each(|i| sel(at_rest[i], 0.0, accel[i])),
    )
}

/// What [`Batch`](super::Batch) keeps of a chunk between its model steps: the lanes' state and
/// caches side by side (written back to the lanes' steppers after the tick).
struct ChunkState {
    speed_mps: L,
    distance_m: L,
    soc: L,
    filtered_current_a: L,
    exp_it_ah: L,
    exp_b_per_ah: L,
    exp_value: L,
    exp_steps_left: [u32; LANES],
    ledger: [L; 16],
}

/// The ledger's fields in [`ChunkState::ledger`]'s order.
macro_rules! ledger_fields {
    ($m:ident) => {
        $m!(
            battery_j,
            auxiliary_j,
            motor_inverter_loss_j,
            drivetrain_loss_j,
            aero_j,
            rolling_j,
            grade_j,
            friction_brake_j,
            kinetic_j,
            regen_recovered_j,
            regen_wheel_j,
            traction_electrical_j,
            battery_ohmic_j,
            battery_heat_j,
            battery_heat_stored_j,
            battery_heat_to_ambient_j
        )
    };
}

impl ChunkState {
    // Out of line, as `store` and `ChunkOutputs::write`: the chunk's values then live in
    // memory side by side, which is what the compiler packs into vectors.
    #[inline(never)]
    fn load(lanes: &[Stepper; LANES]) -> Self {
        let mut ledger = [[0.0; LANES]; 16];
        for (i, lane) in lanes.iter().enumerate() {
            let l = &lane.state.ledger;
            macro_rules! get {
                ($($f:ident),*) => { [$(l.$f),*] };
            }
            for (k, v) in ledger_fields!(get).into_iter().enumerate() {
                ledger[k][i] = v;
            }
        }
        Self {
            speed_mps: each(|i| lanes[i].state.speed_mps),
            distance_m: each(|i| lanes[i].state.distance_m),
            soc: each(|i| lanes[i].state.battery.soc),
            filtered_current_a: each(|i| lanes[i].state.battery.filtered_current_a),
            exp_it_ah: each(|i| lanes[i].caches.exp_zone.it_ah),
            exp_b_per_ah: each(|i| lanes[i].caches.exp_zone.b_per_ah),
            exp_value: each(|i| lanes[i].caches.exp_zone.value),
            exp_steps_left: each(|i| lanes[i].caches.exp_zone.steps_left),
            ledger,
        }
    }

    #[inline(never)]
    fn store(&self, lanes: &mut [Stepper; LANES]) {
        for (i, lane) in lanes.iter_mut().enumerate() {
            let s = &mut lane.state;
            s.speed_mps = self.speed_mps[i];
            s.distance_m = self.distance_m[i];
            s.battery.soc = self.soc[i];
            s.battery.filtered_current_a = self.filtered_current_a[i];
            let e = &mut lane.caches.exp_zone;
            e.it_ah = self.exp_it_ah[i];
            e.b_per_ah = self.exp_b_per_ah[i];
            e.value = self.exp_value[i];
            e.steps_left = self.exp_steps_left[i];
            let l = &mut s.ledger;
            macro_rules! set {
                ($($f:ident),*) => { [$(&mut l.$f),*] };
            }
            for (k, v) in ledger_fields!(set).into_iter().enumerate() {
                *v = self.ledger[k][i];
            }
        }
    }
}

/// One tick of a chunk's lanes, as each lane's [`Stepper::step`] takes it.
pub(super) struct Chunk<'a> {
    /// Lane i's parameters, covered by [`covers`], and their constants.
    pub params: [&'a Params; LANES],
    pub constants: &'a ChunkConstants,
    pub lanes: &'a mut [Stepper; LANES],
    /// Each lane's command, cycle grade and route (`LANES` long).
    pub commands: &'a [Command],
    pub cycle_grades_rad: &'a [f64],
    pub routes: [Option<&'a Route>; LANES],
    pub substeps: u32,
    /// Each lane's result (`LANES` long).
    pub out: &'a mut [Stepped],
}

/// The chunk's tick: the driver (over the lanes when every lane follows a reference, else
/// lane by lane), the grade, then `substeps` model steps.
#[inline(always)]
pub(super) fn tick(chunk: Chunk) {
    let Chunk {
        params,
        constants,
        lanes,
        commands,
        cycle_grades_rad,
        routes,
        substeps,
        out,
    } = chunk;
    let mut reference_mps = [0.0; LANES];
    let all_follow = commands
        .iter()
        .zip(&mut reference_mps)
        .all(|(c, r)| matches!(c, Command::Reference { speed_mps } if { *r = *speed_mps; true }));
    let pedals: [Pedals; LANES] = if all_follow {
        drive(constants, lanes, &reference_mps)
    } else {
        std::array::from_fn(|i| lanes[i].tick_inputs(params[i], commands[i], 0.0, None).0)
    };
    let inputs: [Inputs; LANES] = std::array::from_fn(|i| Inputs {
        accelerator: pedals[i].accelerator,
        brake: pedals[i].brake,
        grade_rad: lanes[i].tick_grade_rad(cycle_grades_rad[i], routes[i]),
    });
    let mut state = ChunkState::load(lanes);
    let mut outputs = ChunkOutputs::default();
    for _ in 0..substeps {
        model_step(params, constants, &mut state, lanes, &inputs, &mut outputs);
    }
    state.store(lanes);
    outputs.write(out);
    for ((lane, out), pedals) in lanes.iter_mut().zip(out.iter_mut()).zip(pedals) {
        lane.state.step += u64::from(substeps);
        out.pedals = pedals;
    }
}

/// `model::step_with::<GenericCells>` over the chunk's lanes.
#[inline(always)]
fn model_step(
    params: [&Params; LANES],
    c: &ChunkConstants,
    s: &mut ChunkState,
    lanes: &mut [Stepper; LANES],
    inputs: &[Inputs; LANES],
    o: &mut ChunkOutputs,
) {
    // Applied::of and sanitize_pedal: NaN/inf become 0, the rest is clamped into [0, 1], the
    // brake wins over both pressed; the road's grade plus the finite extra grade.
    let pedal = |value: f64| sel(value.is_finite(), clamp(value, 0.0, 1.0), 0.0);
    let a_in: L = each(|i| inputs[i].accelerator);
    let b_in: L = each(|i| inputs[i].brake);
    let a_ok: M = mask(|i| (a_in[i] >= 0.0) & (a_in[i] <= 1.0));
    let b_ok: M = mask(|i| (b_in[i] >= 0.0) & (b_in[i] <= 1.0));
    let a_applied: L = each(|i| sel(a_ok[i], a_in[i], pedal(a_in[i])));
    let brake: L = each(|i| sel(b_ok[i], b_in[i], pedal(b_in[i])));
    let both: M = mask(|i| (a_applied[i] > 0.0) & (brake[i] > 0.0));
    let accelerator: L = each(|i| sel(both[i], 0.0, a_applied[i]));
    let sanitized: M = each(|i| !a_ok[i] | !b_ok[i] | both[i]);
    let grade_rad: L = each(|i| {
        let extra = inputs[i].grade_rad;
        c.road_grade_rad[i] + sel(extra.is_finite(), extra, 0.0)
    });

    // Drivetrain::motor_speed_radps, radps_to_rpm.
    let v0 = s.speed_mps;
    let omega0: L = each(|i| v0[i] * c.shaft_angle_per_m[i]);
    let rpm0: L = each(|i| transmission::radps_to_rpm(omega0[i]));

    // Limits::at_soc.
    let battery_empty: M = mask(|i| s.soc[i] <= c.soc_min[i]);
    let battery_full: M = mask(|i| s.soc[i] >= c.soc_max[i]);

    // CellConstants::extracted_charge_ah (clamp_on_chain: in range, or clamped).
    let it: L = each(|i| {
        clamp(
            (1.0 - s.soc[i]) * c.capacity_ah[i],
            0.0,
            c.extracted_hi_ah[i],
        )
    });
    // ExpZoneCache::exp_neg: the series on the lanes that carry it, libm's exp on the others.
    let x: L = each(|i| -c.b_per_ah[i] * (it[i] - s.exp_it_ah[i]));
    let series: M = mask(|i| {
        (s.exp_steps_left[i] > 0)
            & (c.b_per_ah[i] == s.exp_b_per_ah[i])
            & (x[i].abs() < EXP_ZONE_SERIES_MAX)
    });
    let mut exp_zone: L = each(|i| {
        let x = x[i];
        let x2 = x * x;
        let x4 = x2 * x2;
        let exp_m1 = (x + x2 * (1.0 / 2.0 + x * (1.0 / 6.0)))
            + x4 * ((1.0 / 24.0 + x * (1.0 / 120.0)) + x2 * (1.0 / 720.0));
        s.exp_value[i] + s.exp_value[i] * exp_m1
    });
    if any(&each(|i| !series[i])) {
        exp_zone = fresh_exp(&series, &exp_zone, &c.b_per_ah, &it);
    }
    s.exp_steps_left = each(|i| {
        if series[i].on() {
            s.exp_steps_left[i].wrapping_sub(1)
        } else {
            EXP_ZONE_REFRESH_STEPS
        }
    });
    s.exp_b_per_ah = each(|i| sel(series[i], s.exp_b_per_ah[i], c.b_per_ah[i]));
    s.exp_it_ah = it;
    s.exp_value = exp_zone;
    // BatteryParams::cell_open_circuit_voltage_at_v, then pack_power_limit_w.
    let cell_voc: L = each(|i| {
        let polarization = c.kq[i] / (c.capacity_ah[i] - it[i]);
        let filtered = s.filtered_current_a[i];
        let discharge = polarization * filtered;
        let charge = c.kq[i] / (it[i] + c.tenth_q[i]).max(c.floor_q[i]) * filtered;
        let filtered_term = sel(filtered >= 0.0, discharge, charge);
        c.e0_v[i] - polarization * it[i] + c.a_v[i] * exp_zone[i] - filtered_term
    });
    let max_pack_w: L = each(|i| c.cells[i] * cell_voc[i] * cell_voc[i] * c.quarter_per_r[i]);

    // MotorParams::traction_torque, lane by lane: each lane's table and cursor; no torque from
    // an empty battery.
    let mut torque_nm = [0.0; LANES];
    let mut available_nm = [0.0; LANES];
    let mut bound = [Limits::default(); LANES];
    for i in 0..LANES {
        let t = params[i].motor.traction_torque(
            accelerator[i],
            rpm0[i],
            &mut lanes[i].caches.envelope_cursor,
        );
        available_nm[i] = t.available_nm;
        torque_nm[i] = sel(battery_empty[i], 0.0, t.torque_nm);
        if let (false, Some(region)) = (battery_empty[i].on(), t.bound_by) {
            bound[i].bound_by(region);
        }
    }

    // Grade::update (sin_cos on the lanes whose grade changed), VehicleParams::road_load.
    let changed: M = mask(|i| lanes[i].caches.grade.rad != grade_rad[i]);
    if any(&changed) {
        new_grades(lanes, &changed, &grade_rad);
    }
    let sin: L = each(|i| lanes[i].caches.grade.sin);
    let cos: L = each(|i| lanes[i].caches.grade.cos);
    let aero_n: L = each(|i| c.aero_coefficient[i] * v0[i] * v0[i]);
    let rolling_n: L = each(|i| {
        c.rolling_c0[i]
            * (1.0 + v0[i] * c.rolling_per_mps[i])
            * c.mass_kg[i]
            * GRAVITY_MPS2
            * cos[i]
    });
    let grade_n: L = each(|i| c.mass_g_n[i] * sin[i]);

    // brakes::split: the motor takes what its regen power and torque limits allow.
    let x_bmax_n = c.max_brake_n;
    let power_torque_nm: L = each(|i| c.max_regen_w[i] / omega0[i]);
    let limit_nm: L = each(|i| power_torque_nm[i].min(available_nm[i]));
    let all_of_it: M = mask(|i| {
        brake[i] * x_bmax_n[i] * v0[i] * c.drivetrain_efficiency[i] / omega0[i] <= limit_nm[i]
    });
    let regen_on: M =
        each(|i| !battery_full[i] & Mask::from(omega0[i] > REGEN_MIN_MOTOR_SPEED_RADPS));
    let em_available: L = each(|i| {
        let limit_fraction = limit_nm[i] * c.ratio[i] / c.regen_wheel_denominator[i] / x_bmax_n[i];
        sel(
            regen_on[i],
            sel(all_of_it[i], brake[i], limit_fraction),
            0.0,
        )
    });
    let on: M = mask(|i| brake[i] > 0.0);
    let takes_all: M = mask(|i| brake[i] <= em_available[i]);
    let mut regen_fraction: L =
        each(|i| sel(on[i], sel(takes_all[i], brake[i], em_available[i]), 0.0));
    let mut friction_fraction: L = each(|i| {
        sel(
            on[i],
            sel(takes_all[i], 0.0, brake[i] - em_available[i]),
            0.0,
        )
    });
    let mut regen_force_n: L = each(|i| regen_fraction[i] * x_bmax_n[i]);
    let mut friction_force_n: L = each(|i| friction_fraction[i] * x_bmax_n[i]);
    let mut regen_shaft_nm: L = each(|i| regen_force_n[i] * c.regen_shaft_per_n[i]);
    let mut regen_power: M = each(|i| {
        on[i] & regen_on[i] & !all_of_it[i] & Mask::from(power_torque_nm[i] <= available_nm[i])
    });
    let resist_n: L = each(|i| aero_n[i] + rolling_n[i] + regen_force_n[i] + friction_force_n[i]);
    // min_of_number.
    let aux_w: L = each(|i| sel(max_pack_w[i] < c.aux_w[i], max_pack_w[i], c.aux_w[i]));
    let budget_w: L = each(|i| max_pack_w[i] - aux_w[i]);

    // traction: the torque through the drivetrain into motion, scaled down while the motor
    // asks more than the cells' budget, lane by lane until every lane is within its own.
    let tractive_of = |t: &L| -> L { each(|i| t[i] * c.tractive_per_nm[i]) };
    let shaft_of =
        |t: &L, d: &L| -> L { each(|i| t[i] * d[i] * c.shaft_angle_per_m[i] * c.per_dt[i]) };
    let mut tractive_n = tractive_of(&torque_nm);
    let (mut v1, mut distance_m, mut accel) = motion(c, &v0, &grade_n, &resist_n, &tractive_n);
    let mut shaft_w = shaft_of(&torque_nm, &distance_m);
    let mut traction_w = electrical_w(c, &shaft_w);
    let over: M = mask(|i| traction_w[i] > budget_w[i]);
    if any(&over) {
        let mut passing = over;
        for _ in 0..BATTERY_LIMIT_PASSES {
            if !any(&passing) {
                break;
            }
            let scaled: L = each(|i| torque_nm[i] * (budget_w[i] / traction_w[i]).max(0.0));
            let tractive = tractive_of(&scaled);
            let (v, d, a) = motion(c, &v0, &grade_n, &resist_n, &tractive);
            let shaft = shaft_of(&scaled, &d);
            let electrical = electrical_w(c, &shaft);
            torque_nm = pick(&passing, &scaled, &torque_nm);
            tractive_n = pick(&passing, &tractive, &tractive_n);
            v1 = pick(&passing, &v, &v1);
            distance_m = pick(&passing, &d, &distance_m);
            accel = pick(&passing, &a, &accel);
            shaft_w = pick(&passing, &shaft, &shaft_w);
            traction_w = pick(&passing, &electrical, &traction_w);
            passing = each(|i| {
                let done = (scaled[i] == 0.0) | (electrical[i] <= budget_w[i] * (1.0 + 1e-12));
                passing[i] & Mask::from(!done)
            });
        }
        traction_w = each(|i| {
            sel(
                over[i],
                traction_w[i].min(budget_w[i].max(0.0)),
                traction_w[i],
            )
        });
    }

    // regen: BrakeSplit::cap_regen_power at the step's mean motor speed, then the generating
    // motor's electrical power; nothing without a brake pedal.
    let braking = on;
    let mean_omega: L = each(|i| distance_m[i] * c.shaft_angle_per_m[i] * c.per_dt[i]);
    // Not `>`: the scalar cap returns early on `<=` only, so a NaN power goes on to the cap.
    let capped: M = each(|i| {
        let within = regen_shaft_nm[i] * mean_omega[i] <= c.max_regen_w[i];
        braking[i] & Mask::from(!within)
    });
    if any(&capped) {
        let keep: L = each(|i| c.max_regen_w[i] / (regen_shaft_nm[i] * mean_omega[i]));
        let total_n: L = each(|i| regen_force_n[i] + friction_force_n[i]);
        let total_fraction: L = each(|i| regen_fraction[i] + friction_fraction[i]);
        let torque: L = each(|i| regen_shaft_nm[i] * keep[i]);
        let force: L = each(|i| torque[i] * c.ratio[i] / c.regen_wheel_denominator[i]);
        let fraction: L = each(|i| regen_fraction[i] * keep[i]);
        regen_shaft_nm = pick(&capped, &torque, &regen_shaft_nm);
        regen_force_n = pick(&capped, &force, &regen_force_n);
        friction_force_n = each(|i| sel(capped[i], total_n[i] - force[i], friction_force_n[i]));
        regen_fraction = pick(&capped, &fraction, &regen_fraction);
        friction_fraction = each(|i| {
            sel(
                capped[i],
                total_fraction[i] - fraction[i],
                friction_fraction[i],
            )
        });
        regen_power = each(|i| regen_power[i] | capped[i]);
    }
    let regen_shaft_w: L = each(|i| sel(braking[i], regen_shaft_nm[i] * mean_omega[i], 0.0));
    let regen_electrical_w: L = {
        let generating = electrical_w(c, &each(|i| -(regen_shaft_nm[i] * mean_omega[i])));
        each(|i| sel(braking[i], generating[i], -0.0))
    };

    // battery::step_at with cell_current_for_power_a: the cell current for the pack's power,
    // the SOC and the filtered current.
    let pack_power_w: L = each(|i| traction_w[i] + regen_electrical_w[i] + aux_w[i]);
    let cell_current_a: L = each(|i| {
        let cell_w = pack_power_w[i] * c.per_cell[i];
        let voc = cell_voc[i];
        let d = voc * voc - 4.0 * c.r0_ohm[i] * cell_w;
        let disc = sel(d >= 0.0, d, d.max(0.0));
        let denom = voc + disc.sqrt();
        sel(denom > 0.0, 2.0 * cell_w / denom, 0.0)
    });
    let cell_voltage_v: L = each(|i| cell_voc[i] - c.r0_ohm[i] * cell_current_a[i]);
    let ohmic_w: L = each(|i| c.cells_r0[i] * cell_current_a[i] * cell_current_a[i]);
    s.soc = each(|i| clamp(s.soc[i] - cell_current_a[i] * c.soc_per_a[i], 0.0, 1.0));
    s.filtered_current_a = each(|i| {
        s.filtered_current_a[i] + c.filter_gain[i] * (cell_current_a[i] - s.filtered_current_a[i])
    });

    // EnergyLedger::record, with the heat of a pack without temperature (Prepared::heat).
    let l = &mut s.ledger;
    let dt_s = c.dt_s;
    let d = distance_m;
    let generated_j: L = each(|i| ohmic_w[i] * dt_s[i]);
    l[0] = each(|i| l[0][i] + pack_power_w[i] * dt_s[i]);
    l[1] = each(|i| l[1][i] + aux_w[i] * dt_s[i]);
    l[11] = each(|i| l[11][i] + traction_w[i] * dt_s[i]);
    let inverter_j: L = each(|i| (traction_w[i] - shaft_w[i]) * dt_s[i]);
    let drivetrain_j: L = each(|i| (shaft_w[i] - tractive_n[i] * d[i] * c.per_dt[i]) * dt_s[i]);
    l[2] = each(|i| {
        let regen_j = inverter_j[i] + (regen_shaft_w[i] + regen_electrical_w[i]) * dt_s[i];
        l[2][i] + sel(braking[i], regen_j, inverter_j[i])
    });
    l[3] = each(|i| {
        let regen_j = drivetrain_j[i] + (regen_force_n[i] * d[i] - regen_shaft_w[i] * dt_s[i]);
        l[3][i] + sel(braking[i], regen_j, drivetrain_j[i])
    });
    l[7] = each(|i| sel(braking[i], l[7][i] + friction_force_n[i] * d[i], l[7][i]));
    l[10] = each(|i| sel(braking[i], l[10][i] + regen_force_n[i] * d[i], l[10][i]));
    l[9] = each(|i| {
        sel(
            braking[i],
            l[9][i] + -regen_electrical_w[i] * dt_s[i],
            l[9][i],
        )
    });
    l[4] = each(|i| l[4][i] + aero_n[i] * d[i]);
    l[5] = each(|i| l[5][i] + rolling_n[i] * d[i]);
    l[6] = each(|i| l[6][i] + grade_n[i] * d[i]);
    l[8] = each(|i| l[8][i] + c.half_effective_mass_kg[i] * (v1[i] * v1[i] - v0[i] * v0[i]));
    l[12] = each(|i| l[12][i] + ohmic_w[i] * dt_s[i]);
    l[13] = each(|i| l[13][i] + generated_j[i]);
    l[14] = each(|i| l[14][i] + 0.0);
    l[15] = each(|i| l[15][i] + generated_j[i]);

    s.speed_mps = v1;
    s.distance_m = each(|i| s.distance_m[i] + distance_m[i]);

    o.accelerator = accelerator;
    o.brake = brake;
    o.sanitized = sanitized;
    o.speed_mps = v1;
    o.distance_m = s.distance_m;
    o.acceleration_mps2 = accel;
    o.motor_speed_rpm = rpm0;
    o.motor_torque_nm = each(|i| torque_nm[i] - sel(distance_m[i] > 0.0, regen_shaft_nm[i], 0.0));
    o.motor_shaft_power_w = each(|i| shaft_w[i] - regen_shaft_w[i]);
    o.grade_rad = grade_rad;
    o.tractive_force_n = tractive_n;
    o.aero_force_n = aero_n;
    o.rolling_force_n = rolling_n;
    o.grade_force_n = grade_n;
    o.regen_fraction = regen_fraction;
    o.friction_fraction = friction_fraction;
    o.regen_force_n = regen_force_n;
    o.friction_force_n = friction_force_n;
    o.regen_shaft_torque_nm = regen_shaft_nm;
    o.regen_power = regen_power;
    o.cell_current_a = cell_current_a;
    o.cell_voltage_v = cell_voltage_v;
    o.pack_current_a = each(|i| cell_current_a[i] * c.cells_parallel[i]);
    o.pack_voltage_v = each(|i| cell_voltage_v[i] * c.cells_series[i]);
    o.pack_power_w = pack_power_w;
    o.ohmic_loss_w = ohmic_w;
    o.soc = s.soc;
    o.bound = bound;
    o.battery_power = over;
    o.battery_empty = battery_empty;
    o.battery_full = battery_full;
}

/// A chunk's outputs of a model step, lane by lane in each field.
#[derive(Default)]
struct ChunkOutputs {
    accelerator: L,
    brake: L,
    sanitized: M,
    speed_mps: L,
    distance_m: L,
    acceleration_mps2: L,
    motor_speed_rpm: L,
    motor_torque_nm: L,
    motor_shaft_power_w: L,
    grade_rad: L,
    tractive_force_n: L,
    aero_force_n: L,
    rolling_force_n: L,
    grade_force_n: L,
    regen_fraction: L,
    friction_fraction: L,
    regen_force_n: L,
    friction_force_n: L,
    regen_shaft_torque_nm: L,
    regen_power: M,
    cell_current_a: L,
    cell_voltage_v: L,
    pack_current_a: L,
    pack_voltage_v: L,
    pack_power_w: L,
    ohmic_loss_w: L,
    soc: L,
    /// The motor envelope's limits.
    bound: [Limits; LANES],
    battery_power: M,
    battery_empty: M,
    battery_full: M,
}

impl ChunkOutputs {
    /// Each lane's [`Outputs`], as the scalar step returns them.
    #[inline(never)]
    fn write(&self, out: &mut [Stepped]) {
        for (i, out) in out.iter_mut().enumerate() {
            out.outputs = Outputs {
                accelerator: self.accelerator[i],
                brake: self.brake[i],
                inputs_sanitized: self.sanitized[i].on(),
                speed_mps: self.speed_mps[i],
                distance_m: self.distance_m[i],
                acceleration_mps2: self.acceleration_mps2[i],
                motor_speed_rpm: self.motor_speed_rpm[i],
                motor_torque_nm: self.motor_torque_nm[i],
                motor_shaft_power_w: self.motor_shaft_power_w[i],
                grade_rad: self.grade_rad[i],
                tractive_force_n: self.tractive_force_n[i],
                aero_force_n: self.aero_force_n[i],
                rolling_force_n: self.rolling_force_n[i],
                grade_force_n: self.grade_force_n[i],
                brakes: BrakeSplit {
                    regen_fraction: self.regen_fraction[i],
                    friction_fraction: self.friction_fraction[i],
                    regen_force_n: self.regen_force_n[i],
                    friction_force_n: self.friction_force_n[i],
                    regen_shaft_torque_nm: self.regen_shaft_torque_nm[i],
                    regen_power_limited: self.regen_power[i].on(),
                },
                battery: BatteryStep {
                    cell_current_a: self.cell_current_a[i],
                    cell_voltage_v: self.cell_voltage_v[i],
                    pack_current_a: self.pack_current_a[i],
                    pack_voltage_v: self.pack_voltage_v[i],
                    pack_power_w: self.pack_power_w[i],
                    ohmic_loss_w: self.ohmic_loss_w[i],
                },
                soc: self.soc[i],
                // No climate control in a covered lane (see `covers`).
                hvac_power_w: 0.0,
                limits: Limits {
                    regen_power: self.regen_power[i].on(),
                    battery_power: self.battery_power[i].on(),
                    battery_empty: self.battery_empty[i].on(),
                    battery_full: self.battery_full[i].on(),
                    ..self.bound[i]
                },
            };
        }
    }
}

/// `Grade::update` on the lanes whose grade changed: out of line, so that the compiler does
/// not take `sin_cos` of every lane to spare itself the branch.
#[cold]
#[inline(never)]
fn new_grades(lanes: &mut [Stepper; LANES], changed: &M, grade_rad: &L) {
    for i in 0..LANES {
        if changed[i].on() {
            lanes[i].caches.grade.update(grade_rad[i]);
        }
    }
}

/// `exp(−B·it)` afresh on the lanes that do not carry the series (`series` false): out of line,
/// so that the compiler keeps the series in vector form for the others.
#[cold]
#[inline(never)]
fn fresh_exp(series: &M, carried: &L, b_per_ah: &L, it_ah: &L) -> L {
    each(|i| {
        if series[i].on() {
            carried[i]
        } else {
            (-b_per_ah[i] * it_ah[i]).exp()
        }
    })
}

/// `driver::command` over the chunk's lanes: the pedals toward `reference_mps`, each lane's
/// memory updated as the scalar driver updates it (not at all for a reference or speed that is
/// not finite).
#[inline(always)]
pub(super) fn drive(
    c: &ChunkConstants,
    lanes: &mut [Stepper; LANES],
    reference_mps: &L,
) -> [Pedals; LANES] {
    let r = reference_mps;
    let v: L = each(|i| lanes[i].state.speed_mps);
    let previous: [Option<f64>; LANES] = each(|i| lanes[i].driver.previous_reference_mps);
    let has_previous: M = mask(|i| previous[i].is_some());
    let previous_mps: L = each(|i| previous[i].unwrap_or(0.0));
    let previous_error_mps: L = each(|i| lanes[i].driver.previous_error_mps);
    let filtered: L = each(|i| lanes[i].driver.filtered_error_rate_mps2);
    // both_finite: x − x is 0 for every finite x, NaN for NaN and ±inf.
    #[allow(clippy::eq_op)]
    let finite: M = mask(|i| (r[i] - r[i]) + (v[i] - v[i]) == 0.0);
    let error_mps: L = each(|i| r[i] - v[i]);
    let reference_accel: L = each(|i| {
        sel(
            has_previous[i],
            (r[i] - previous_mps[i]) * c.per_tick_dt[i],
            0.0,
        )
    });
    let error_rate: L = each(|i| {
        sel(
            has_previous[i],
            (error_mps[i] - previous_error_mps[i]) * c.per_tick_dt[i],
            0.0,
        )
    });
    let new_filtered: L = each(|i| filtered[i] + c.driver_gain[i] * (error_rate[i] - filtered[i]));
    let force_n: L = each(|i| {
        let demanded = c.feedforward_gain[i] * reference_accel[i]
            + c.kp[i] * error_mps[i]
            + c.kd[i] * new_filtered[i];
        c.driver_mass_kg[i] * demanded
    });
    for i in 0..LANES {
        if finite[i].on() {
            let d = &mut lanes[i].driver;
            d.filtered_error_rate_mps2 = new_filtered[i];
            d.previous_reference_mps = Some(r[i]);
            d.previous_error_mps = error_mps[i];
        }
    }
    each(|i| {
        let accelerator = (force_n[i] * c.per_full_accelerator_n[i]).min(1.0);
        let brake = (-force_n[i] * c.per_full_brake_n[i]).min(1.0);
        let ok = finite[i];
        Pedals {
            accelerator: sel(ok & Mask::from(force_n[i] > 0.0), accelerator, 0.0),
            brake: sel(ok & Mask::from(force_n[i] < 0.0), brake, 0.0),
        }
    })
}
