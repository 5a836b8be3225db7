//! Battery limits in the plant's log. The model flags `battery_empty`, `battery_full` and
//! `battery_power` on every step it takes (the state topic carries them); here each becomes one
//! line when the event starts and one when it ends — never one per step. A flag that flickers
//! (the power limit at full accelerator comes and goes as the pack voltage sags and recovers) is
//! one event until it has stayed off for [`QUIET_NS`] of plant time.

use ros2_client::log::LogLevel;

use crate::model::{Outputs, Params};

/// Plant time a flag must stay off before its event counts as over [ns].
pub const QUIET_NS: u64 = 1_000_000_000;

/// One limit's event: when it started, when the flag was last on, how many steps it was on.
#[derive(Debug, Clone, Copy, Default)]
struct Event {
    active: bool,
    started_ns: u64,
    last_on_ns: u64,
    steps: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Edge {
    Started,
    /// Over: it lasted this long [ns] with the flag on for this many steps.
    Ended {
        duration_ns: u64,
        steps: u64,
    },
}

impl Event {
    fn update(&mut self, on: bool, t_ns: u64) -> Option<Edge> {
        if on {
            self.last_on_ns = t_ns;
            self.steps += 1;
            if !self.active {
                *self = Self {
                    active: true,
                    started_ns: t_ns,
                    last_on_ns: t_ns,
                    steps: 1,
                };
                return Some(Edge::Started);
            }
        } else if self.active && t_ns.saturating_sub(self.last_on_ns) >= QUIET_NS {
            self.active = false;
            return Some(Edge::Ended {
                duration_ns: self.last_on_ns - self.started_ns,
                steps: self.steps,
            });
        }
        None
    }
}

/// The limits that are logged.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Empty,
    Full,
    Power,
}

/// The log line for an edge of one limit's event.
fn describe(kind: Kind, edge: Edge, params: &Params, out: &Outputs) -> (LogLevel, String) {
    let b = &params.battery;
    let soc = out.soc;
    let secs = |ns: u64| ns as f64 * 1e-9;
    match (kind, edge) {
        (Kind::Empty, Edge::Started) => (
            LogLevel::Warn,
            format!(
                "battery empty: SOC {soc:.4} at or below battery.soc_min {}: traction cut \
                 (the accelerator has no effect until the SOC is above it)",
                b.soc_min
            ),
        ),
        (Kind::Empty, Edge::Ended { duration_ns, .. }) => (
            LogLevel::Info,
            format!(
                "battery no longer empty (SOC {soc:.4} above battery.soc_min {}) after {:.1} s: \
                 traction restored",
                b.soc_min,
                secs(duration_ns)
            ),
        ),
        (Kind::Full, Edge::Started) => (
            LogLevel::Info,
            format!(
                "battery full: SOC {soc:.4} at or above battery.soc_max {}: regen cut, braking \
                 on the friction brakes only",
                b.soc_max
            ),
        ),
        (Kind::Full, Edge::Ended { duration_ns, .. }) => (
            LogLevel::Info,
            format!(
                "battery no longer full (SOC {soc:.4} below battery.soc_max {}) after {:.1} s: \
                 regen available again",
                b.soc_max,
                secs(duration_ns)
            ),
        ),
        (Kind::Power, Edge::Started) => (
            LogLevel::Warn,
            format!(
                "battery power limit: traction demand above what the cells can deliver; limited \
                 to {:.1} kW at the pack (SOC {soc:.4}, {:.1} V)",
                out.battery.pack_power_w * 1e-3,
                out.battery.pack_voltage_v
            ),
        ),
        (Kind::Power, Edge::Ended { duration_ns, steps }) => (
            LogLevel::Info,
            format!(
                "battery power limit over: {steps} limited steps in {:.1} s",
                secs(duration_ns)
            ),
        ),
    }
}

/// The battery-limit events of one plant, indexed by [`Kind`].
#[derive(Debug, Clone, Default)]
pub struct LimitLog {
    events: [Event; 3],
}

impl LimitLog {
    /// The outputs of a model step that ended at plant time `t_ns`; `log` gets the lines.
    pub fn update(
        &mut self,
        t_ns: u64,
        params: &Params,
        out: &Outputs,
        mut log: impl FnMut(LogLevel, &str),
    ) {
        let l = &out.limits;
        let flags = [
            (Kind::Empty, l.battery_empty),
            (Kind::Full, l.battery_full),
            (Kind::Power, l.battery_power),
        ];
        for (kind, on) in flags {
            if let Some(edge) = self.events[kind as usize].update(on, t_ns) {
                let (level, line) = describe(kind, edge, params, out);
                log(level, &line);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn a_flickering_flag_is_one_event_until_it_stays_off() {
        let mut e = Event::default();
        assert_eq!(e.update(false, 0), None);
        assert_eq!(e.update(true, 10 * MS), Some(Edge::Started));
        // On and off every other step for a second: still the same event.
        for k in 2..100 {
            assert_eq!(e.update(k % 2 == 0, k * 10 * MS), None, "step {k}");
        }
        // Off for less than QUIET_NS after the last on (990 ms): not over yet.
        assert_eq!(e.update(false, 980 * MS + QUIET_NS - MS), None);
        assert_eq!(
            e.update(false, 980 * MS + QUIET_NS),
            Some(Edge::Ended {
                duration_ns: 970 * MS,
                steps: 50
            })
        );
        assert_eq!(e.update(false, 5 * QUIET_NS), None, "reported once");
        assert_eq!(
            e.update(true, 6 * QUIET_NS),
            Some(Edge::Started),
            "a new event"
        );
    }

    #[test]
    fn empty_battery_is_logged_once_per_event() {
        let params = crate::config::load(None, "vehicle_plant", &[]).expect("embedded parameters");
        let mut log = LimitLog::default();
        let mut out = Outputs::default();
        let mut lines = Vec::new();
        out.limits.battery_empty = true;
        out.soc = 0.1299;
        for k in 0..500 {
            log.update(k * 10 * MS, &params, &out, |level, line| {
                lines.push((level, line.to_string()))
            });
        }
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert_eq!(lines[0].0, LogLevel::Warn);
        assert!(
            lines[0].1.starts_with("battery empty: SOC 0.1299"),
            "{lines:?}"
        );
        assert!(lines[0].1.contains("battery.soc_min"), "{lines:?}");
        // Charged above soc_min again (a parameter change, regen): over once it stays so.
        out.limits.battery_empty = false;
        out.soc = 0.2;
        for k in 500..700 {
            log.update(k * 10 * MS, &params, &out, |level, line| {
                lines.push((level, line.to_string()))
            });
        }
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(
            lines[1].1.starts_with("battery no longer empty"),
            "{lines:?}"
        );
        assert!(lines[1].1.contains("after 5.0 s"), "{lines:?}");
    }
}
