//! The live plant's topics in a bag: the same names (relative, under a namespace), types and
//! messages `vehicle_plant` publishes (DESIGN.md §4), built by the ROS layer's own
//! [`report`] functions, so an offline bag and a live recording are interchangeable.

use crate::model::{Outputs, Params, State};
use crate::ros::args::expand_name;
use crate::ros::msgs::{Clock, DriverCommand, Float64, Time};
use crate::ros::plant;
use crate::ros::plant_topics::{GraphTopic, OUTPUTS};
use crate::ros::report::{self, Frames, StepContext};

use super::writer::{BagWriter, TopicId};

/// What the nodes subscribe to (recordable too).
pub const PLANT_INPUTS: &[GraphTopic] = &[
    GraphTopic::of::<DriverCommand>("cmd/driver"),
    GraphTopic::of::<Float64>("cmd/accelerator"),
    GraphTopic::of::<Float64>("cmd/brake"),
    GraphTopic::of::<Float64>("reference_speed"),
];

/// Every topic of the ev_plant graph: what `vehicle_plant` publishes
/// ([`crate::ros::plant_topics::OUTPUTS`]), then what the nodes subscribe to.
pub fn graph_topics() -> impl Iterator<Item = &'static GraphTopic> {
    OUTPUTS.iter().chain(PLANT_INPUTS)
}

/// The graph topic whose absolute name under `namespace` is `full_name`.
pub fn find(full_name: &str, namespace: &str) -> Option<&'static GraphTopic> {
    graph_topics().find(|t| expand_name(t.name, namespace) == full_name)
}

/// The frame ids the plant uses unless its parameters say otherwise.
pub fn default_frames() -> Frames {
    let defaults = plant::PlantParams::default();
    Frames {
        odom: defaults.frame_id,
        base: defaults.child_frame_id,
        battery: defaults.battery_frame_id,
    }
}

/// The plant's output topics registered in a bag, in [`OUTPUTS`] order.
pub struct PlantTopics {
    ids: [TopicId; OUTPUTS.len()],
    pub frames: Frames,
}

impl PlantTopics {
    pub fn add(writer: &mut BagWriter, namespace: &str, frames: Frames) -> anyhow::Result<Self> {
        let mut ids = Vec::with_capacity(OUTPUTS.len());
        for t in &OUTPUTS {
            ids.push(writer.add_topic_named(&expand_name(t.name, namespace), &t.full_type())?);
        }
        Ok(Self {
            ids: ids.try_into().expect("one id per output"),
            frames,
        })
    }

    /// Everything the plant publishes for one step, stamped `ctx.stamp_ns`, as `publish` does.
    pub fn write_step(
        &self,
        writer: &mut BagWriter,
        params: &Params,
        state: &State,
        out: &Outputs,
        ctx: &StepContext,
    ) -> anyhow::Result<()> {
        let t = ctx.stamp_ns;
        let [clock, vstate, odom, speed, torque, motor_speed, voltage, current, soc, battery] =
            self.ids;
        writer.write(
            clock,
            t,
            &Clock {
                clock: Time::from_ns(t),
            },
        )?;
        writer.write(
            vstate,
            t,
            &report::vehicle_state(params, state, out, ctx, &self.frames.odom),
        )?;
        writer.write(odom, t, &report::odometry(state, t, &self.frames))?;
        let v = report::scalars(state, out);
        for (id, data) in [
            (speed, v.speed_mps),
            (torque, v.motor_torque_nm),
            (motor_speed, v.motor_speed_radps),
            (voltage, v.battery_voltage_v),
            (current, v.battery_current_a),
            (soc, v.battery_soc),
        ] {
            writer.write(id, t, &Float64 { data })?;
        }
        writer.write(
            battery,
            t,
            &report::battery_state(params, state, out, t, &self.frames.battery),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bag::cdr::{self, CdrEncode};
    use crate::bag::{Bag, WriterOptions};
    use crate::model::{self, Inputs};
    use crate::ros::msgs::RosType;
    use crate::ros::plant_topics::{
        Topic, BATTERY_CURRENT, BATTERY_SOC, BATTERY_STATE, BATTERY_VOLTAGE, CLOCK, MOTOR_SPEED,
        MOTOR_TORQUE, ODOM, SPEED, STATE,
    };

    /// A stored message as (topic, type, payload).
    type Stored = (String, String, Vec<u8>);

    fn stored<M: RosType + CdrEncode>(topic: Topic<M>, namespace: &str, message: &M) -> Stored {
        let mut payload = Vec::new();
        cdr::encode_payload(&mut payload, message);
        (
            expand_name(topic.name, namespace),
            topic.graph().full_type(),
            payload,
        )
    }

    /// A step in a bag is the plant's publish round: each topic with its message type and the
    /// value it carries live, in the order the plant publishes them.
    #[test]
    fn a_step_is_written_as_the_plant_publishes_it() {
        let params = crate::config::load(None, plant::NAME, &[]).expect("embedded parameters");
        let mut state = State::new(&params);
        let inputs = Inputs {
            accelerator: 0.5,
            ..Inputs::default()
        };
        let mut out = report::outputs_at_rest(&params, &state);
        for _ in 0..50 {
            out = model::step(&params, &mut state, &inputs, 0.01);
        }
        let ctx = StepContext {
            stamp_ns: 500_000_000,
            ..StepContext::default()
        };
        let frames = default_frames();

        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("step");
        let mut writer = BagWriter::create(&dir, WriterOptions::default()).unwrap();
        let topics = PlantTopics::add(&mut writer, "/car1", frames.clone()).unwrap();
        topics
            .write_step(&mut writer, &params, &state, &out, &ctx)
            .unwrap();
        writer.finish().unwrap();
        let mut written: Vec<Stored> = Vec::new();
        Bag::open(&dir)
            .unwrap()
            .visit(&mut |m| {
                written.push((m.topic.into(), m.type_name.into(), m.payload.into()));
                Ok(())
            })
            .unwrap();

        let (t, ns) = (ctx.stamp_ns, "/car1");
        let v = report::scalars(&state, &out);
        let float = |topic, data| stored(topic, ns, &Float64 { data });
        let expected = vec![
            stored(
                CLOCK,
                ns,
                &Clock {
                    clock: Time::from_ns(t),
                },
            ),
            stored(
                STATE,
                ns,
                &report::vehicle_state(&params, &state, &out, &ctx, &frames.odom),
            ),
            stored(ODOM, ns, &report::odometry(&state, t, &frames)),
            float(SPEED, v.speed_mps),
            float(MOTOR_TORQUE, v.motor_torque_nm),
            float(MOTOR_SPEED, v.motor_speed_radps),
            float(BATTERY_VOLTAGE, v.battery_voltage_v),
            float(BATTERY_CURRENT, v.battery_current_a),
            float(BATTERY_SOC, v.battery_soc),
            stored(
                BATTERY_STATE,
                ns,
                &report::battery_state(&params, &state, &out, t, &frames.battery),
            ),
        ];
        assert_eq!(written, expected);
    }
}
