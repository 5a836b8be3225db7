//! The `pedal_operator` node: holds the pedals where its parameters say (`cmd/driver` at
//! `rate_hz`) and prints every `vehicle/state` it receives to stdout as one JSON line, then a
//! summary line `{"states_received": N, "commands_sent": M}` when it stops (after `duration_s`,
//! or on a signal). A scriptable operator: the DDS Security tests use it as the secured driver,
//! as the observer of a secured plant, and as an unsecured or foreign-CA intruder.

use std::io::Write;

use futures::StreamExt;
use ros2_client::ParameterValue;

use crate::sim::step_ns;

use super::clock::{system_now_ns, Ticker};
use super::msgs::{DriverCommand, Header, Time, VehicleState};
use super::node::{shutdown_signal, RosNode};
use super::params::{checks, NodeParam};

pub const NAME: &str = "pedal_operator";

pub fn parameters() -> Vec<NodeParam> {
    use ParameterValue::{Boolean, Double};
    vec![
        NodeParam::new("accelerator", Double(0.0))
            .check(checks::fraction)
            .runtime(),
        NodeParam::new("brake", Double(0.0))
            .check(checks::fraction)
            .runtime(),
        NodeParam::new("rate_hz", Double(20.0)).check(checks::positive),
        // false: only observe (no cmd/driver publisher at all).
        NodeParam::new("publish", Boolean(true)),
        // 0: run until SIGINT/SIGTERM.
        NodeParam::new("duration_s", Double(0.0)).check(checks::non_negative),
    ]
}

fn state_line(state: &VehicleState) -> String {
    serde_json::json!({
        "step": state.step,
        "speed_mps": state.speed_mps,
        "accelerator_cmd": state.accelerator_cmd,
        "brake_cmd": state.brake_cmd,
        "command_timed_out": state.command_timed_out,
    })
    .to_string()
}

pub async fn run(mut node: RosNode) -> anyhow::Result<()> {
    let params = node.params.clone();
    let states = node.subscription::<VehicleState>("vehicle/state")?;
    let commands = if params.bool("publish") {
        Some(node.publisher::<DriverCommand>("cmd/driver")?)
    } else {
        None
    };
    node.info(&format!(
        "{} {}",
        if commands.is_some() {
            "commanding"
        } else {
            "observing"
        },
        node.topic_name("cmd/driver")
    ));
    let duration_s = params.f64("duration_s");
    let period_ns = step_ns(1.0 / params.f64("rate_hz"));
    let mut ticker = Ticker::start(period_ns);
    let mut done = 0;
    let mut state_stream = states.async_stream().boxed();
    let mut shutdown = Box::pin(shutdown_signal());
    let deadline = async {
        if duration_s > 0.0 {
            tokio::time::sleep(std::time::Duration::from_secs_f64(duration_s)).await;
        } else {
            std::future::pending::<()>().await;
        }
    };
    tokio::pin!(deadline);
    let (mut states_received, mut commands_sent) = (0u64, 0u64);
    let mut out = std::io::stdout().lock();
    let reason = loop {
        tokio::select! {
            biased;
            sig = &mut shutdown => break sig,
            _ = &mut deadline => break "duration_s elapsed",
            msg = state_stream.next() => {
                let Some(Ok((state, _))) = msg else { continue };
                states_received += 1;
                // Line by line, so a test reading the output sees each state as it comes.
                writeln!(out, "{}", state_line(&state))?;
                out.flush()?;
            }
            due = ticker.wait_past(done) => {
                done = due;
                if let Some(commands) = &commands {
                    let sent = commands.publish(DriverCommand {
                        header: Header {
                            stamp: Time::from_ns(system_now_ns()),
                            frame_id: String::new(),
                        },
                        accelerator: params.f64("accelerator"),
                        brake: params.f64("brake"),
                    });
                    commands_sent += u64::from(sent.is_ok());
                }
            }
        }
    };
    writeln!(
        out,
        "{}",
        serde_json::json!({"states_received": states_received, "commands_sent": commands_sent})
    )?;
    out.flush()?;
    node.info(&format!("stopping ({reason})"));
    Ok(())
}
