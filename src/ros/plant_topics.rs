//! The topics `vehicle_plant` publishes, named and typed once: the node ([`super::plant`]),
//! offline bags ([`crate::bag::plant_topics`]) and `fleet` all take them from here, so that a
//! renamed or added topic reaches all three. Names are relative (a namespace applies), except
//! the absolute `/clock`.

use std::marker::PhantomData;

use super::msgs::{BatteryState, Clock, Float64, Odometry, RosType, VehicleState};

/// A topic of the ev_plant graph: relative name and `pkg/msg/Type`, whatever the type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GraphTopic {
    pub name: &'static str,
    pub package: &'static str,
    pub type_name: &'static str,
}

impl GraphTopic {
    pub const fn of<M: RosType>(name: &'static str) -> Self {
        Self {
            name,
            package: M::PACKAGE,
            type_name: M::NAME,
        }
    }

    pub fn full_type(&self) -> String {
        format!("{}/msg/{}", self.package, self.type_name)
    }
}

/// A topic and its message type: a publisher made from a `Topic<M>` is a `Publisher<M>`, so a
/// user cannot put another type on the name.
pub struct Topic<M> {
    pub name: &'static str,
    message: PhantomData<fn() -> M>,
}

// By hand: derived impls would ask `M: Clone`, and the message types need not be.
impl<M> Clone for Topic<M> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M> Copy for Topic<M> {}

impl<M: RosType> Topic<M> {
    pub const fn new(name: &'static str) -> Self {
        Self {
            name,
            message: PhantomData,
        }
    }

    /// Name and type, for a list of topics of several types.
    pub const fn graph(self) -> GraphTopic {
        GraphTopic::of::<M>(self.name)
    }
}

/// Published in lockstep only: the plant's time, for `use_sim_time` nodes.
pub const CLOCK: Topic<Clock> = Topic::new("/clock");
pub const STATE: Topic<VehicleState> = Topic::new("vehicle/state");
pub const ODOM: Topic<Odometry> = Topic::new("odom");
pub const SPEED: Topic<Float64> = Topic::new("vehicle/speed");
pub const MOTOR_TORQUE: Topic<Float64> = Topic::new("motor/torque");
pub const MOTOR_SPEED: Topic<Float64> = Topic::new("motor/speed");
pub const BATTERY_VOLTAGE: Topic<Float64> = Topic::new("battery/voltage");
pub const BATTERY_CURRENT: Topic<Float64> = Topic::new("battery/current");
pub const BATTERY_SOC: Topic<Float64> = Topic::new("battery/soc");
pub const BATTERY_STATE: Topic<BatteryState> = Topic::new("battery/state");

/// Everything the plant publishes, in the order of its publish round, which is also the order
/// of an offline bag's channels.
pub const OUTPUTS: [GraphTopic; 10] = [
    CLOCK.graph(),
    STATE.graph(),
    ODOM.graph(),
    SPEED.graph(),
    MOTOR_TORQUE.graph(),
    MOTOR_SPEED.graph(),
    BATTERY_VOLTAGE.graph(),
    BATTERY_CURRENT.graph(),
    BATTERY_SOC.graph(),
    BATTERY_STATE.graph(),
];

/// Where `name` is in [`OUTPUTS`], if the plant publishes it.
pub fn position(name: &str) -> Option<usize> {
    OUTPUTS.iter().position(|t| t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_are_the_published_topics_in_order() {
        let names: Vec<&str> = OUTPUTS.iter().map(|t| t.name).collect();
        assert_eq!(
            names,
            [
                "/clock",
                "vehicle/state",
                "odom",
                "vehicle/speed",
                "motor/torque",
                "motor/speed",
                "battery/voltage",
                "battery/current",
                "battery/soc",
                "battery/state",
            ]
        );
        assert_eq!(OUTPUTS[0].full_type(), "rosgraph_msgs/msg/Clock");
        assert_eq!(OUTPUTS[1].full_type(), "ev_plant/msg/VehicleState");
        assert_eq!(OUTPUTS[2].full_type(), "nav_msgs/msg/Odometry");
        for t in &OUTPUTS[3..9] {
            assert_eq!(t.full_type(), "std_msgs/msg/Float64", "{}", t.name);
        }
        assert_eq!(OUTPUTS[9].full_type(), "sensor_msgs/msg/BatteryState");
    }

    #[test]
    fn a_name_has_one_position() {
        for (i, t) in OUTPUTS.iter().enumerate() {
            assert_eq!(position(t.name), Some(i), "{}", t.name);
        }
        assert_eq!(position("cmd/driver"), None);
    }
}
