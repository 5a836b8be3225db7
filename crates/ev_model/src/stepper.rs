//! The stepping sequence every loop shares (docs/model.md "Stepping loop"): the command (pedals
//! as given, or the driver's toward a reference speed), the grade (the cycle's, plus the
//! route's where the step starts), then `substeps` model steps under that one command.
//!
//! A [`Stepper`] owns what a run carries besides the parameters: the physical state, the
//! model's caches, the driver's memory, the route's cursor and the per-run constants. The
//! callers keep only their own loop: laps and tallies (the offline runner), clocks, ticks and
//! timeouts (the plant node), threads (the fleet), a binding's bookkeeping (Python, FMI).

use crate::model::{
    self, driver, Caches, DriverState, Inputs, Outputs, Params, PedalScales, Pedals, Prepared,
    State,
};
use crate::route::{Route, RouteCursor};

/// Largest model step [s]: the driver and the explicit force hold are tuned for steps well
/// below the vehicle's time constants (docs/model.md, "Stepping loop").
pub const MAX_DT_S: f64 = 0.1;

/// A tick the stepper does not take. The text names no front end's option: each caller says
/// which of its own (`--dt`, `dt_s`, `rate_hz`) gave the value.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("the model step must be in (0, {MAX_DT_S}] s, got {model_dt_s} s")]
    OutOfRange { model_dt_s: f64 },
    #[error("a tick takes at least one model step, got 0 substeps")]
    NoSubsteps,
}

/// `dt_s` [s] if the model takes a step of that length.
pub fn check_dt(dt_s: f64) -> Result<f64, StepError> {
    if dt_s > 0.0 && dt_s <= MAX_DT_S {
        Ok(dt_s)
    } else {
        Err(StepError::OutOfRange { model_dt_s: dt_s })
    }
}

/// What drives one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Pedals as given (the model sanitizes them).
    Pedals(Pedals),
    /// A reference speed the driver follows, deciding at the tick's `dt`.
    Reference { speed_mps: f64 },
}

/// What a tick did: the pedals commanded (the driver's, or those given) and the outputs of its
/// last model step.
#[derive(Debug, Clone, Copy)]
pub struct Stepped {
    pub pedals: Pedals,
    pub outputs: Outputs,
}

/// What depends only on the parameters, the tick and the substeps: computed once by
/// [`Stepper::prepare`] rather than checked in a cache every step.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Constants {
    tick_dt_s: f64,
    substeps: u32,
    /// The model's constants at `tick_dt_s / substeps`.
    prepared: Prepared,
    pedal_scales: PedalScales,
    /// The driver's derivative-filter gain at `tick_dt_s`.
    driver_gain: f64,
}

impl Constants {
    fn new(params: &Params, tick_dt_s: f64, substeps: u32) -> Self {
        Self {
            tick_dt_s,
            substeps,
            prepared: Prepared::new(params, tick_dt_s / f64::from(substeps)),
            pedal_scales: params.pedal_scales(),
            driver_gain: model::low_pass_gain(tick_dt_s, params.driver.derivative_filter_tau_s),
        }
    }
}

/// A run of the model: state, caches, driver memory, route cursor and per-run constants.
/// Every method that steps takes the `params` the stepper was last prepared with.
#[derive(Debug, Clone)]
pub struct Stepper {
    pub state: State,
    /// Not physics, but part of what makes a run's bits: a copy of the state that must step on
    /// bit for bit (a rollback, an FMU snapshot) takes the caches with it.
    pub caches: Caches,
    pub driver: DriverState,
    route_cursor: RouteCursor,
    constants: Constants,
}

impl Stepper {
    /// A run at rest (battery at `battery.soc_initial`) whose ticks last `tick_dt_s` [s], each
    /// `substeps` (≥ 1) model steps of `tick_dt_s / substeps`, which must be in (0, [`MAX_DT_S`]].
    pub fn new(params: &Params, tick_dt_s: f64, substeps: u32) -> Result<Self, StepError> {
        if substeps == 0 {
            return Err(StepError::NoSubsteps);
        }
        check_dt(tick_dt_s / f64::from(substeps))?;
        Ok(Self::at_rest(params, tick_dt_s, substeps))
    }

    /// [`Stepper::new`] for a tick already checked.
    fn at_rest(params: &Params, tick_dt_s: f64, substeps: u32) -> Self {
        Self {
            state: State::new(params),
            caches: Caches::default(),
            driver: DriverState::default(),
            route_cursor: RouteCursor::default(),
            constants: Constants::new(params, tick_dt_s, substeps),
        }
    }

    /// The per-run constants for `params` (same tick and substeps): call after the parameters
    /// changed, before the next step. State, caches and driver memory carry on.
    pub fn prepare(&mut self, params: &Params) {
        let c = &self.constants;
        self.constants = Constants::new(params, c.tick_dt_s, c.substeps);
    }

    /// Back to rest under `params`, as [`Stepper::new`] starts (same tick and substeps).
    pub fn reset(&mut self, params: &Params) {
        *self = Self::at_rest(params, self.constants.tick_dt_s, self.constants.substeps);
    }

    pub fn tick_dt_s(&self) -> f64 {
        self.constants.tick_dt_s
    }

    pub fn substeps(&self) -> u32 {
        self.constants.substeps
    }

    /// The model's step [s]: `tick_dt_s / substeps`.
    pub fn model_dt_s(&self) -> f64 {
        self.constants.prepared.dt_s
    }

    /// One more model step of a tick with substeps.
    #[inline(never)]
    fn substep(&mut self, params: &Params, inputs: &Inputs) -> Outputs {
        model::step_prepared(
            params,
            &self.constants.prepared,
            &mut self.state,
            &mut self.caches,
            inputs,
        )
    }

    /// One tick: the pedals of `command`, the grade (`cycle_grade_rad` plus `route`'s at the
    /// distance where the tick starts), then `substeps` model steps with those inputs.
    #[inline(always)]
    pub fn step(
        &mut self,
        params: &Params,
        command: Command,
        cycle_grade_rad: f64,
        route: Option<&Route>,
    ) -> Stepped {
        self.step_each(params, command, cycle_grade_rad, route, |_, _| {})
    }

    /// [`Stepper::step`], handing each model step's outputs and the state after it to `each`
    /// (with substeps: every one, not only the last).
    // Always inlined, as `model::step_prepared` is: the offline runner's hot loop.
    #[inline(always)]
    pub fn step_each(
        &mut self,
        params: &Params,
        command: Command,
        cycle_grade_rad: f64,
        route: Option<&Route>,
        mut each: impl FnMut(&Outputs, &State),
    ) -> Stepped {
        let (pedals, inputs) = self.tick_inputs(params, command, cycle_grade_rad, route);
        let c = &self.constants;
        // The first model step inlined here (the offline runner's only one), the others out
        // of line: one inlined copy of the step, straight-line for the runner.
        let mut outputs = model::step_prepared(
            params,
            &c.prepared,
            &mut self.state,
            &mut self.caches,
            &inputs,
        );
        each(&outputs, &self.state);
        for _ in 1..c.substeps {
            outputs = self.substep(params, &inputs);
            each(&outputs, &self.state);
        }
        Stepped { pedals, outputs }
    }

    /// What a tick's model steps take: the pedals of `command` and the inputs with the grade
    /// where the tick starts (the batch's lanes take them from here too).
    #[inline(always)]
    pub(crate) fn tick_inputs(
        &mut self,
        params: &Params,
        command: Command,
        cycle_grade_rad: f64,
        route: Option<&Route>,
    ) -> (Pedals, Inputs) {
        let c = &self.constants;
        let pedals = match command {
            Command::Pedals(pedals) => pedals,
            Command::Reference { speed_mps } => driver::command(
                &params.driver,
                &c.pedal_scales,
                &mut self.driver,
                speed_mps,
                self.state.speed_mps,
                c.tick_dt_s,
                c.driver_gain,
            ),
        };
        let inputs = Inputs {
            accelerator: pedals.accelerator,
            brake: pedals.brake,
            grade_rad: self.tick_grade_rad(cycle_grade_rad, route),
        };
        (pedals, inputs)
    }

    /// The tick's grade: the cycle's, plus the route's where the tick starts.
    #[inline(always)]
    pub(crate) fn tick_grade_rad(&mut self, cycle_grade_rad: f64, route: Option<&Route>) -> f64 {
        match route {
            // Where the vehicle is, not when: the tick starts at this distance.
            Some(route) => {
                cycle_grade_rad + route.grade_rad_at(self.state.distance_m, &mut self.route_cursor)
            }
            None => cycle_grade_rad,
        }
    }

    /// The driver's constants: pedal scales, tick [s] and derivative-filter gain.
    pub(crate) fn driver_constants(&self) -> (&PedalScales, f64, f64) {
        let c = &self.constants;
        (&c.pedal_scales, c.tick_dt_s, c.driver_gain)
    }

    /// The model's constants at the model step, for the batch's lanes.
    pub(crate) fn prepared(&self) -> &Prepared {
        &self.constants.prepared
    }
}
