//! Many vehicles stepped together: a sweep's points, a fleet's cars, a population of plants
//! stepped from Python. Every lane is a [`Stepper`] of its own and takes, bit for bit, the steps
//! the scalar stepper takes on the same inputs (docs/model.md, "Stepping loop"): a batch is
//! another loop around the same step, not another model.
//!
//! The lanes are held as structure of arrays (steppers, parameter set of each lane, routes,
//! what a lane's last tick did), and a tick walks them in lane order. Lanes share one tick
//! length and substep count (a batch of mixed `dt` is refused when the lane joins), may have
//! parameter sets of their own (kept once per distinct set), and leave the batch's ticks when
//! they [`Batch::finish`] (a cycle that ended). A lane whose command or grade the input policy
//! ([`crate::inputs`]) refuses does not step that tick; the others do, and the error names the
//! first lane refused and how many were.
//!
//! Lanes run in SIMD chunks: four consecutive lanes whose parameter sets [`simd::covers`] (the
//! generic cell with no temperature effects and no thermal model, a motor without an
//! efficiency map: the default configuration) take the driver and the model step written
//! over the four lanes, the same equations in the same operation order as the scalar ones
//! (`batch/simd.rs`). Every other lane — another cell model, a thermal model, a map motor, a
//! chunk with a lane that finished or was refused this tick, the lanes past the last full
//! chunk — steps with its scalar [`Stepper`]. The kernel is chosen at run time ([`Kernel`]):
//! the SIMD step compiled for AVX2 where the CPU has it, the scalar steppers elsewhere (the
//! same SIMD step compiled for the baseline instructions is selectable, and no faster).
//! Every kernel gives the same bits.

use crate::inputs::{self, InputError};
use crate::model::{Outputs, Params, Pedals};
use crate::route::Route;
use crate::stepper::{check_dt, Command, StepError, Stepped, Stepper};

pub mod simd;

use simd::{ChunkConstants, LaneConstants, LANES};

/// How a batch steps its covered chunks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Every lane with its scalar stepper.
    Scalar,
    /// The SIMD step compiled for the baseline instruction set (SSE2 on x86-64).
    Portable,
    /// The SIMD step compiled for AVX2 (x86-64 CPUs that have it).
    Avx2,
}

impl Kernel {
    /// The kernel a batch starts with, detected once per process: AVX2 where the CPU has it,
    /// else the scalar steppers (the portable SIMD kernel measured slower than them, see
    /// BENCHMARKS.md; it stays selectable with [`Batch::set_kernel`]).
    pub fn detected() -> Kernel {
        static DETECTED: std::sync::OnceLock<Kernel> = std::sync::OnceLock::new();
        *DETECTED.get_or_init(|| if avx2() { Kernel::Avx2 } else { Kernel::Scalar })
    }
}

/// Why one lane's tick was not taken.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LaneRefusal {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("the reference speed is {speed_mps} m/s: it must be finite")]
    Reference { speed_mps: f64 },
}

/// What a batch refuses.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum BatchError {
    #[error(transparent)]
    Step(#[from] StepError),
    #[error(
        "lane {lane} ticks {lane_tick_dt_s} s in {lane_substeps} model steps, the batch \
         {batch_tick_dt_s} s in {batch_substeps}: a batch steps every lane at one dt"
    )]
    MixedDt {
        lane: usize,
        lane_tick_dt_s: f64,
        lane_substeps: u32,
        batch_tick_dt_s: f64,
        batch_substeps: u32,
    },
    #[error("{slice} has {got} values for a batch of {lanes} lanes")]
    Length {
        slice: &'static str,
        got: usize,
        lanes: usize,
    },
    #[error("lane {lane} did not step: {refusal} ({refused} of the batch's lanes refused this tick; the others stepped)")]
    Refused {
        lane: usize,
        refusal: LaneRefusal,
        refused: usize,
    },
    #[error("no lane {lane} in a batch of {lanes}")]
    NoLane { lane: usize, lanes: usize },
}

/// N vehicles stepped tick by tick, each as its own [`Stepper`] would be.
#[derive(Debug, Clone)]
pub struct Batch {
    tick_dt_s: f64,
    substeps: u32,
    /// The distinct parameter sets; `lane_params[k]` is lane k's.
    params: Vec<Params>,
    lane_params: Vec<usize>,
    steppers: Vec<Stepper>,
    routes: Vec<Option<Route>>,
    finished: Vec<bool>,
    /// Lanes refused in the last tick.
    refused: Vec<bool>,
    kernel: Kernel,
    /// Chunk `k`'s constants (lanes `LANES·k ..`) when [`simd::covers`] all its lanes.
    chunks: Vec<Option<ChunkConstants>>,
    /// A lane was added or its parameters or stepper may have changed: `chunks` is rebuilt
    /// before the next tick.
    chunks_stale: bool,
    /// Lanes the last tick stepped in SIMD chunks.
    simd_lanes: usize,
}

impl Batch {
    /// An empty batch whose ticks last `tick_dt_s` [s], each `substeps` model steps (as
    /// [`Stepper::new`] checks them).
    pub fn new(tick_dt_s: f64, substeps: u32) -> Result<Self, BatchError> {
        if substeps == 0 {
            return Err(StepError::NoSubsteps.into());
        }
        check_dt(tick_dt_s / f64::from(substeps))?;
        Ok(Self {
            tick_dt_s,
            substeps,
            params: Vec::new(),
            lane_params: Vec::new(),
            steppers: Vec::new(),
            routes: Vec::new(),
            finished: Vec::new(),
            refused: Vec::new(),
            kernel: Kernel::detected(),
            chunks: Vec::new(),
            chunks_stale: true,
            simd_lanes: 0,
        })
    }

    /// The kernel the batch steps its covered chunks with.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Step with `kernel` from the next tick (AVX2 only where the CPU has it, else the
    /// portable kernel): the kernel now in use. Every kernel gives the same bits.
    pub fn set_kernel(&mut self, kernel: Kernel) -> Kernel {
        self.kernel = match kernel {
            Kernel::Avx2 if !avx2() => Kernel::Portable,
            k => k,
        };
        self.kernel
    }

    fn rebuild_chunks(&mut self) {
        self.chunks = (0..self.lanes() / LANES)
            .map(|chunk| {
                let lanes = chunk * LANES..(chunk + 1) * LANES;
                if !lanes.clone().all(|lane| simd::covers(self.params(lane))) {
                    return None;
                }
                let constants: [LaneConstants; LANES] = std::array::from_fn(|i| {
                    let lane = lanes.start + i;
                    LaneConstants::new(self.params(lane), &self.steppers[lane])
                });
                Some(ChunkConstants::new(&constants))
            })
            .collect();
        self.chunks_stale = false;
    }

    /// A new lane at rest under `params` (and `route`'s grade along the road): its index.
    pub fn add_lane(&mut self, params: &Params, route: Option<&Route>) -> usize {
        let stepper = Stepper::new(params, self.tick_dt_s, self.substeps)
            .expect("the batch's dt was checked in Batch::new");
        self.push(params, stepper, route)
    }

    /// A lane that carries on from `stepper` (a run under way, a restored snapshot), refused
    /// unless it ticks at the batch's dt and substeps.
    pub fn add_stepper(
        &mut self,
        params: &Params,
        stepper: Stepper,
        route: Option<&Route>,
    ) -> Result<usize, BatchError> {
        if stepper.tick_dt_s() != self.tick_dt_s || stepper.substeps() != self.substeps {
            return Err(BatchError::MixedDt {
                lane: self.lanes(),
                lane_tick_dt_s: stepper.tick_dt_s(),
                lane_substeps: stepper.substeps(),
                batch_tick_dt_s: self.tick_dt_s,
                batch_substeps: self.substeps,
            });
        }
        Ok(self.push(params, stepper, route))
    }

    fn push(&mut self, params: &Params, stepper: Stepper, route: Option<&Route>) -> usize {
        // Lanes are usually added in runs of one set (a fleet) or all distinct (a sweep):
        // comparing with the last set keeps both cheap.
        if self.params.last() != Some(params) {
            self.params.push(params.clone());
        }
        self.lane_params.push(self.params.len() - 1);
        self.steppers.push(stepper);
        self.routes.push(route.cloned());
        self.finished.push(false);
        self.refused.push(false);
        self.chunks_stale = true;
        self.steppers.len() - 1
    }

    pub fn lanes(&self) -> usize {
        self.steppers.len()
    }

    pub fn tick_dt_s(&self) -> f64 {
        self.tick_dt_s
    }

    pub fn substeps(&self) -> u32 {
        self.substeps
    }

    fn lane(&self, lane: usize) -> Result<usize, BatchError> {
        if lane < self.lanes() {
            Ok(lane)
        } else {
            Err(BatchError::NoLane {
                lane,
                lanes: self.lanes(),
            })
        }
    }

    /// Lane `lane`'s run: state, caches and driver memory (panics past the last lane).
    pub fn stepper(&self, lane: usize) -> &Stepper {
        &self.steppers[lane]
    }

    /// Lane `lane`'s run, to set its state (a reset, a restored snapshot).
    pub fn stepper_mut(&mut self, lane: usize) -> &mut Stepper {
        self.chunks_stale = true;
        &mut self.steppers[lane]
    }

    /// Lane `lane`'s parameters.
    pub fn params(&self, lane: usize) -> &Params {
        &self.params[self.lane_params[lane]]
    }

    /// New parameters for lane `lane` from its next tick (state, caches and driver memory carry
    /// on, as [`Stepper::prepare`] does).
    pub fn set_params(&mut self, lane: usize, params: &Params) -> Result<(), BatchError> {
        let lane = self.lane(lane)?;
        self.params.push(params.clone());
        self.lane_params[lane] = self.params.len() - 1;
        self.steppers[lane].prepare(params);
        self.chunks_stale = true;
        Ok(())
    }

    /// Lane `lane` takes no more ticks (its cycle ended); its state stays readable.
    pub fn finish(&mut self, lane: usize) -> Result<(), BatchError> {
        let lane = self.lane(lane)?;
        self.finished[lane] = true;
        Ok(())
    }

    pub fn finished(&self, lane: usize) -> bool {
        self.finished[lane]
    }

    /// How many lanes the last tick stepped in SIMD chunks (the others, if any, with their
    /// scalar steppers).
    pub fn simd_lanes(&self) -> usize {
        self.simd_lanes
    }

    /// Did the input policy refuse lane `lane`'s last tick?
    pub fn refused(&self, lane: usize) -> bool {
        self.refused[lane]
    }

    /// Each lane's outputs at rest: what `out` of [`Batch::step`] holds before the first tick.
    pub fn at_rest(&self) -> Vec<Stepped> {
        (0..self.lanes())
            .map(|lane| {
                let (params, state) = (self.params(lane), &self.steppers[lane].state);
                Stepped {
                    pedals: Pedals::default(),
                    outputs: Outputs::at_rest(params, state),
                }
            })
            .collect()
    }

    /// Lanes still ticking.
    pub fn active(&self) -> usize {
        self.finished.iter().filter(|&&f| !f).count()
    }

    /// One tick of every lane that has not finished: lane k's `commands[k]` and
    /// `cycle_grades_rad[k]`, as [`Stepper::step`] takes them, its result into `out[k]`.
    /// A lane the input policy refuses keeps its state and its `out[k]`; the others step, and
    /// the error names the first lane refused.
    pub fn step(
        &mut self,
        commands: &[Command],
        cycle_grades_rad: &[f64],
        out: &mut [Stepped],
    ) -> Result<(), BatchError> {
        self.step_each(commands, cycle_grades_rad, out, |_, _| {})
    }

    /// [`Batch::step`], handing each lane's result to `each` (its lane index first) as it steps.
    pub fn step_each(
        &mut self,
        commands: &[Command],
        cycle_grades_rad: &[f64],
        out: &mut [Stepped],
        mut each: impl FnMut(usize, &Stepped),
    ) -> Result<(), BatchError> {
        let lanes = self.lanes();
        for (slice, got) in [
            ("commands", commands.len()),
            ("cycle_grades_rad", cycle_grades_rad.len()),
            ("out", out.len()),
        ] {
            if got != lanes {
                return Err(BatchError::Length { slice, got, lanes });
            }
        }
        let mut first_refused = None;
        let mut refused = 0;
        for lane in 0..lanes {
            self.refused[lane] = false;
            if self.finished[lane] {
                continue;
            }
            if let Err(refusal) = admit(commands[lane], cycle_grades_rad[lane]) {
                self.refused[lane] = true;
                refused += 1;
                first_refused.get_or_insert((lane, refusal));
            }
        }
        if self.chunks_stale {
            self.rebuild_chunks();
        }
        self.simd_lanes = 0;
        let mut lane = 0;
        while lane < lanes {
            let chunk = lane / LANES;
            let simd = self.kernel != Kernel::Scalar
                && lane % LANES == 0
                && self.chunks.get(chunk).is_some_and(Option::is_some)
                && (lane..lane + LANES).all(|l| !self.finished[l] && !self.refused[l]);
            if simd {
                self.step_chunk(lane, commands, cycle_grades_rad, out);
                self.simd_lanes += LANES;
                for (l, stepped) in out.iter().enumerate().skip(lane).take(LANES) {
                    each(l, stepped);
                }
                lane += LANES;
                continue;
            }
            if !self.finished[lane] && !self.refused[lane] {
                let params = &self.params[self.lane_params[lane]];
                out[lane] = self.steppers[lane].step(
                    params,
                    commands[lane],
                    cycle_grades_rad[lane],
                    self.routes[lane].as_ref(),
                );
                each(lane, &out[lane]);
            }
            lane += 1;
        }
        match first_refused {
            None => Ok(()),
            Some((lane, refusal)) => Err(BatchError::Refused {
                lane,
                refusal,
                refused,
            }),
        }
    }
}

impl Batch {
    /// One tick of the covered chunk whose first lane is `first`, every lane admitted.
    fn step_chunk(
        &mut self,
        first: usize,
        commands: &[Command],
        cycle_grades_rad: &[f64],
        out: &mut [Stepped],
    ) {
        let range = first..first + LANES;
        let lanes: &mut [Stepper; LANES] = (&mut self.steppers[range.clone()])
            .try_into()
            .expect("a chunk is LANES lanes");
        let params: [&Params; LANES] =
            std::array::from_fn(|i| &self.params[self.lane_params[first + i]]);
        let chunk = simd::Chunk {
            params,
            constants: self.chunks[first / LANES]
                .as_ref()
                .expect("a covered chunk"),
            lanes,
            commands: &commands[range.clone()],
            cycle_grades_rad: &cycle_grades_rad[range.clone()],
            routes: std::array::from_fn(|i| self.routes[first + i].as_ref()),
            substeps: self.substeps,
            out: &mut out[range],
        };
        match self.kernel {
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                // SAFETY: `kernel` is `Kernel::Avx2` only where `is_x86_feature_detected!("avx2")`
                // said this CPU has AVX2 (`Kernel::detected`, `Batch::set_kernel`).
                unsafe { tick_avx2(chunk) }
            }
            _ => tick_portable(chunk),
        }
    }
}

/// Does this CPU run AVX2 instructions?
fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        return true;
    }
    false
}

/// The SIMD tick for the baseline instruction set.
#[inline(never)]
fn tick_portable(chunk: simd::Chunk) {
    simd::tick(chunk)
}

/// The SIMD tick compiled with AVX2 (no FMA: nothing may fuse, see `batch/simd.rs`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn tick_avx2(chunk: simd::Chunk) {
    simd::tick(chunk)
}

/// A lane's tick under the input policy: what a front end refuses, a batch refuses.
#[inline]
fn admit(command: Command, cycle_grade_rad: f64) -> Result<(), LaneRefusal> {
    inputs::grade_input("cycle_grade_rad", cycle_grade_rad)?;
    match command {
        Command::Pedals(Pedals { accelerator, brake }) => {
            inputs::pedal_input("accelerator", accelerator)?;
            inputs::pedal_input("brake", brake)?;
        }
        Command::Reference { speed_mps } => {
            if !speed_mps.is_finite() {
                return Err(LaneRefusal::Reference { speed_mps });
            }
        }
    }
    Ok(())
}
