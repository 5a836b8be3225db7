//! The plant's outputs as messages: one function per published message type but `Float64` and
//! `Clock` (built in the table of `super::plant_topics`), no physics (everything is read from
//! the model's [`State`] and [`Outputs`]).

use crate::model::{Outputs, Params, Pedals, State};

use super::msgs::{
    battery_state as bs, BatteryState, Header, Odometry, Time, Vector3, VehicleState,
};

/// Frame ids of the published messages (node parameters).
#[derive(Debug, Clone, Default)]
pub struct Frames {
    /// `odom` header and `vehicle/state` header.
    pub odom: String,
    /// `odom` child frame (the vehicle).
    pub base: String,
    /// `battery/state` header.
    pub battery: String,
}

/// What the plant knows besides the model when it reports a step.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepContext {
    pub stamp_ns: u64,
    /// NaN when no reference is in use.
    pub reference_mps: f64,
    pub pedals: Pedals,
    pub command_timed_out: bool,
    pub rejected_commands: u32,
    pub clamped_commands: u32,
}

pub fn vehicle_state(
    params: &Params,
    state: &State,
    out: &Outputs,
    ctx: &StepContext,
    frame_id: &str,
) -> VehicleState {
    let l = &out.limits;
    VehicleState {
        header: Header {
            stamp: Time::from_ns(ctx.stamp_ns),
            frame_id: frame_id.to_string(),
        },
        step: state.step,
        reference_speed_mps: ctx.reference_mps,
        speed_mps: state.speed_mps,
        acceleration_mps2: out.acceleration_mps2,
        distance_m: state.distance_m,
        accelerator_cmd: out.accelerator,
        brake_cmd: out.brake,
        motor_speed_rpm: out.motor_speed_rpm,
        motor_torque_nm: out.motor_torque_nm,
        tractive_force_n: out.tractive_force_n,
        aero_force_n: out.aero_force_n,
        rolling_force_n: out.rolling_force_n,
        grade_force_n: out.grade_force_n,
        regen_brake_force_n: out.brakes.regen_force_n,
        friction_brake_force_n: out.brakes.friction_force_n,
        regen_fraction: out.brakes.regen_fraction,
        friction_fraction: out.brakes.friction_fraction,
        battery_power_w: out.battery.pack_power_w,
        pack_voltage_v: out.battery.pack_voltage_v,
        pack_current_a: out.battery.pack_current_a,
        soc: state.battery.soc,
        energy_used_wh: state.ledger.battery_wh(),
        wh_per_km: state.wh_per_km(),
        range_estimate_km: state.range_estimate_km(params),
        limit_motor_torque: l.motor_torque,
        limit_motor_power: l.motor_power,
        limit_motor_rpm: l.motor_rpm,
        limit_battery_power: l.battery_power,
        limit_regen_power: l.regen_power,
        battery_empty: l.battery_empty,
        battery_full: l.battery_full,
        command_timed_out: ctx.command_timed_out,
        rejected_commands: ctx.rejected_commands,
        clamped_commands: ctx.clamped_commands,
    }
}

/// `sensor_msgs/BatteryState` in ROS conventions: current negative when discharging (the model
/// counts discharge positive), percentage 0..1, charge and capacity in Ah, one `cell_voltage`
/// entry per series cell group (the model's cells are identical, so they share one voltage).
pub fn battery_state(
    params: &Params,
    state: &State,
    out: &Outputs,
    stamp_ns: u64,
    frame_id: &str,
) -> BatteryState {
    let b = &params.battery;
    let current_a = -out.battery.pack_current_a;
    let status = if out.limits.battery_full && current_a <= 0.0 {
        bs::POWER_SUPPLY_STATUS_FULL
    } else if current_a > 0.0 {
        bs::POWER_SUPPLY_STATUS_CHARGING
    } else if current_a < 0.0 {
        bs::POWER_SUPPLY_STATUS_DISCHARGING
    } else {
        bs::POWER_SUPPLY_STATUS_NOT_CHARGING
    };
    let cell_v = (out.battery.pack_voltage_v / f64::from(b.cells_series)) as f32;
    BatteryState {
        header: Header {
            stamp: Time::from_ns(stamp_ns),
            frame_id: frame_id.to_string(),
        },
        voltage: out.battery.pack_voltage_v as f32,
        temperature: f32::NAN, // not modelled
        current: current_a as f32,
        charge: (state.battery.soc * b.nominal_capacity_ah) as f32,
        capacity: b.nominal_capacity_ah as f32,
        design_capacity: b.nominal_capacity_ah as f32,
        percentage: state.battery.soc as f32,
        power_supply_status: status,
        // Empty (at soc_min) is the model's cut-off, not a failed pack: health stays good.
        power_supply_health: bs::POWER_SUPPLY_HEALTH_GOOD,
        power_supply_technology: bs::POWER_SUPPLY_TECHNOLOGY_LION,
        present: true,
        cell_voltage: vec![cell_v; b.cells_series as usize],
        cell_temperature: vec![f32::NAN; b.cells_series as usize],
        location: "traction_pack".into(),
        serial_number: String::new(),
    }
}

/// `nav_msgs/Odometry` along the road: x is the distance driven, the vehicle heads along +x.
pub fn odometry(state: &State, stamp_ns: u64, frames: &Frames) -> Odometry {
    let mut odom = Odometry {
        header: Header {
            stamp: Time::from_ns(stamp_ns),
            frame_id: frames.odom.clone(),
        },
        child_frame_id: frames.base.clone(),
        ..Odometry::default()
    };
    odom.pose.position = Vector3 {
        x: state.distance_m,
        ..Vector3::default()
    };
    odom.twist.linear = Vector3 {
        x: state.speed_mps,
        ..Vector3::default()
    };
    odom
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config;

    fn at_rest(overrides: &[&str]) -> crate::model::Limits {
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        let params = config::load(None, "vehicle_plant", &overrides).expect("valid overrides");
        Outputs::at_rest(&params, &State::new(&params)).limits
    }

    /// Regression: the state a plant publishes before its first step said `battery_full` false
    /// for a pack that starts above `battery.soc_max` (test_faults.py's full-pack test saw it).
    #[test]
    fn a_plant_that_starts_full_or_empty_says_so_before_its_first_step() {
        assert!(at_rest(&["battery.soc_max=0.95"]).battery_full);
        assert!(at_rest(&["battery.soc_initial=0.13"]).battery_empty);
        let normal = at_rest(&[]);
        assert!(!normal.battery_full && !normal.battery_empty);
    }
}
