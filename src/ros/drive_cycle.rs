//! The `drive_cycle` node: publishes `reference_speed` (std_msgs/Float64, m/s) from a built-in
//! or CSV cycle.
//!
//! - Wall clock: at `rate_hz`, drift-free; cycle time counts from the node's start.
//! - `use_sim_time`: one reference per `/clock` message, for the cycle time `clock − first
//!   clock`. Against a lockstep plant (whose clock starts at 0 and is republished while it waits)
//!   this gives one reference per plant step, but a Float64 carries no stamp, so which step a
//!   reference lands on is up to the graph's timing. For a bit-exact closed loop give the `cycle`
//!   to `driver_model` or to the plant instead; this node then only shows the reference to
//!   observers (plots, bags).
//!
//! A non-looping cycle holds its last value (normally 0 m/s) once it ends.
//!
//! Replay: with `bag` set to a rosbag2 directory, the cycle is that bag's speed topic
//! (`bag_topic`: std_msgs/Float64 `reference_speed`, or `vehicle/state`'s speed), so a recorded
//! test drive drives the plant on the graph's clock.

use futures::StreamExt;
use ros2_client::ParameterValue;

use crate::cycle::{self, Cycle};
use crate::sim::step_ns;

use super::clock::{CycleClock, Ticker};
use super::msgs::{Clock, Float64};
use super::node::{shutdown_signal, RosNode};
use super::params::{checks, NodeParam, USE_SIM_TIME};

pub const NAME: &str = "drive_cycle";

pub fn parameters() -> Vec<NodeParam> {
    use ParameterValue::{Boolean, Double, String as Str};
    vec![
        NodeParam::new("cycle", Str(cycle::DEFAULT_CYCLE.into())),
        NodeParam::new("rate_hz", Double(100.0)).check(checks::positive),
        NodeParam::new("loop", Boolean(false)),
        NodeParam::new("bag", Str(String::new())),
        // Empty: the bag's reference_speed, else its vehicle/state (bag::reference::speed_topic).
        NodeParam::new("bag_topic", Str(String::new())),
    ]
}

/// The cycle to publish: a bag's speed topic when `bag` is set, else `cycle`.
fn load_cycle(params: &super::params::ParamHandle) -> anyhow::Result<Cycle> {
    let bag = params.string("bag");
    if bag.is_empty() {
        Ok(Cycle::load(&params.string("cycle"))?)
    } else {
        // The cycle's name says which topic it is (logged at start).
        crate::bag::reference::load_cycle(
            std::path::Path::new(&bag),
            Some(&params.string("bag_topic")),
        )
    }
}

pub async fn run(mut node: RosNode) -> anyhow::Result<()> {
    let params = node.params.clone();
    let mut cycle = CycleClock::new(load_cycle(&params)?, params.bool("loop"));
    let publisher = node.publisher::<Float64>("reference_speed")?;
    let use_sim_time = params.bool(USE_SIM_TIME);
    let clock_sub = if use_sim_time {
        Some(node.subscription_with::<Clock>(
            "/clock",
            ros2_client::QosProfile::subscription_default(),
        )?)
    } else {
        None
    };
    node.info(&format!(
        "cycle {} ({:.0} s{}) on {}",
        cycle.cycle.name,
        cycle.cycle.duration_s(),
        if cycle.looping { ", looping" } else { "" },
        if use_sim_time {
            "/clock".to_string()
        } else {
            format!("the wall clock at {} Hz", params.f64("rate_hz"))
        }
    ));
    let mut ended = false;
    let mut publish = |node: &RosNode, t_ns: u64| {
        let (v, _) = cycle.sample(t_ns);
        let _ = publisher.publish(Float64 { data: v });
        if !ended && cycle.finished(t_ns) {
            ended = true;
            node.info("cycle finished; holding its last value");
        }
    };
    let mut shutdown = Box::pin(shutdown_signal());
    let reason = if let Some(clock_sub) = &clock_sub {
        let mut clocks = clock_sub.async_stream().boxed();
        let mut origin_ns: Option<u64> = None;
        loop {
            tokio::select! {
                biased;
                sig = &mut shutdown => break sig,
                msg = clocks.next() => {
                    let Some(Ok((clock, _))) = msg else { continue };
                    let now = clock.clock.to_ns();
                    let origin = *origin_ns.get_or_insert(now);
                    publish(&node, now.saturating_sub(origin));
                }
            }
        }
    } else {
        let period_ns = step_ns(1.0 / params.f64("rate_hz"));
        let mut ticker = Ticker::start(period_ns);
        let mut done = 0;
        publish(&node, 0);
        loop {
            tokio::select! {
                biased;
                sig = &mut shutdown => break sig,
                due = ticker.wait_past(done) => {
                    done = due;
                    publish(&node, due * period_ns);
                }
            }
        }
    };
    node.info(&format!("stopping ({reason})"));
    Ok(())
}
