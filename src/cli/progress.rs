//! Progress bars on stderr for work that takes more than about a second.
//!
//! A bar appears only once its work has run for [`SHOW_AFTER`] — a quick run prints nothing
//! extra — and never when stderr is not a terminal (pipes, CI logs) or with `--quiet`.

use std::cell::Cell;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use ev_plant::cycle::Cycle;
use ev_plant::sim::{Record, RunOptions};

/// Work shorter than this shows no bar.
pub const SHOW_AFTER: Duration = Duration::from_secs(1);

/// Steps between two looks at the clock: the observer runs every step, the clock need not.
const STEPS_PER_CHECK: u64 = 2048;

/// Steps of the laps asked for (one lap when repeating until empty) at the options' `dt`.
pub fn expected_steps(cycle: &Cycle, options: &RunOptions) -> usize {
    let laps = if options.until_empty { 1 } else { options.laps };
    (cycle.duration_s() / options.dt_s).ceil() as usize * laps.max(1) as usize
}

/// A bar that stays hidden until its work has taken [`SHOW_AFTER`].
pub struct Progress {
    bar: ProgressBar,
    started: Instant,
    enabled: bool,
    shown: Cell<bool>,
    until_empty: bool,
}

impl Progress {
    fn new(length: u64, template: &str, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(length), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(template)
                .expect("valid template")
                .progress_chars("=> "),
        );
        Self {
            bar,
            started: Instant::now(),
            enabled: !quiet && std::io::stderr().is_terminal(),
            shown: Cell::new(false),
            until_empty: false,
        }
    }

    /// Simulation steps of a run (laps and SOC in the message when repeating until empty).
    pub fn steps(cycle: &Cycle, options: &RunOptions, quiet: bool) -> Self {
        let mut p = Self::new(
            expected_steps(cycle, options) as u64,
            "{prefix} [{bar:40}] {percent:>3}% {msg} eta {eta}",
            quiet,
        );
        p.bar.set_prefix("simulating");
        p.until_empty = options.until_empty;
        p
    }

    /// `length` items of some work, e.g. figures written.
    pub fn items(length: u64, what: &str, quiet: bool) -> Self {
        let p = Self::new(length, "{prefix} [{bar:40}] {pos}/{len} {msg}", quiet);
        p.bar.set_prefix(what.to_string());
        p
    }

    fn reveal_if_slow(&self) {
        if self.enabled && !self.shown.get() && self.started.elapsed() >= SHOW_AFTER {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown.set(true);
        }
    }

    /// One simulation step done. Inlined into the step loop: the bar is looked at only every
    /// `STEPS_PER_CHECK` steps, out of line.
    #[inline(always)]
    pub fn step(&self, record: &Record) {
        // The state counts the steps already: no counter of our own to load and store each step.
        let n = record.state.step;
        if n.is_multiple_of(STEPS_PER_CHECK) {
            // Copies, not the record: what the step loop does not read it need not store.
            self.update(n, record.lap, record.outputs.soc, record.t_s);
        }
    }

    #[cold]
    #[inline(never)]
    fn update(&self, n: u64, lap: u32, soc: f64, t_s: f64) {
        self.reveal_if_slow();
        if self.shown.get() {
            // Repeating laps: the bar shows the current lap, the message the SOC left.
            if self.until_empty {
                let lap_steps = self.bar.length().unwrap_or(1).max(1);
                self.bar.set_position(n % lap_steps);
                self.bar
                    .set_message(format!("lap {} SOC {:.3} t {:.0} s", lap + 1, soc, t_s));
            } else {
                self.bar.set_position(n);
            }
        }
    }

    /// One item done, named in the message.
    pub fn item(&self, name: &str) {
        self.reveal_if_slow();
        self.bar.set_message(name.to_string());
        self.bar.inc(1);
    }

    /// Remove the bar from the terminal.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
