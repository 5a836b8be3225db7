//! Wedged writers. RustDDS keeps every sample a reliable reader has not acknowledged, up to
//! 8192 per writer, and then refuses new ones (ros2-client's publish waits 100 ms for room, or
//! fails at once with `WhenFull::Fail`). A reader that acknowledges nothing at all — a process
//! stopped with Ctrl-Z or at a breakpoint, or wedged — keeps the window full until its
//! participant's lease ends (20 s for Fast DDS, longer if configured), and meanwhile no other
//! reader of the topic gets anything either: the driver no longer hears the plant, or the plant
//! its driver. A writer that has refused every message for `writer_stall_s` is therefore
//! replaced by a new one on the same topic: every reader matches it at once (a new writer on a
//! known topic); the wedged one loses the samples it had not acknowledged. A slow reader that
//! still acknowledges frees room every few milliseconds and is never taken for wedged.

use std::time::{Duration, Instant};

use super::params::{node_parameters, Range};

node_parameters! {
    /// The parameter of a node that replaces wedged writers (plant and driver).
    pub struct StallParams {
        /// Time a writer may refuse every message before it is replaced by a new one.
        writer_stall_s: f64 = 1.0, "s", Range::POSITIVE, Restart;
    }
}

/// How long a node's writers have refused every message. Writers are bits of a mask (a node
/// has a handful); each publish round reports the bits of those that refused.
pub struct StallWatch {
    /// When the current run of refused rounds began.
    since: Option<Instant>,
    limit: Duration,
}

impl StallWatch {
    pub fn new(limit_s: f64) -> Self {
        Self {
            since: None,
            limit: Duration::from_secs_f64(limit_s),
        }
    }

    /// The writers to replace after a round in which `refused` refused, if refusals have
    /// lasted `limit`; a round in which every writer took its message starts the count again.
    pub fn observe(&mut self, refused: u16, now: Instant) -> Option<u16> {
        if refused == 0 {
            self.since = None;
            return None;
        }
        let since = *self.since.get_or_insert(now);
        if now.duration_since(since) < self.limit {
            return None;
        }
        self.since = None;
        Some(refused)
    }

    /// The log line for a replacement of `topics` at plant time `t_s`.
    pub fn message(&self, topics: &str, t_s: f64) -> String {
        format!(
            "{topics}: the send window stayed full for {} s at t = {t_s:.3} s (a reliable subscriber \
             acknowledges nothing); replaced the writer, its subscribers lose the messages they \
             had not acknowledged",
            self.limit.as_secs_f64()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_only_after_refusals_lasting_the_limit() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut watch = StallWatch::new(0.5);
        assert_eq!(watch.observe(1, ms(0)), None);
        assert_eq!(watch.observe(1, ms(499)), None);
        // A round that goes through starts the count again.
        assert_eq!(watch.observe(0, ms(600)), None);
        assert_eq!(watch.observe(1, ms(700)), None);
        assert_eq!(watch.observe(0b11, ms(1200)), Some(0b11));
        // After a replacement the new writers get the full limit.
        assert_eq!(watch.observe(1, ms(1300)), None);
        assert_eq!(watch.observe(1, ms(1799)), None);
        assert_eq!(watch.observe(1, ms(1800)), Some(1));
    }
}
