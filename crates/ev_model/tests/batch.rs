//! The batched stepper against the scalar one: every lane takes, bit for bit, the steps a
//! `Stepper` of its own takes on the same inputs, and the offline runner's summary figures
//! come out the same from a lane as from `sim::run`.

use ev_model::batch::{Batch, BatchError, Kernel, LaneRefusal};
use ev_model::config;
use ev_model::cycle::{self, Cycle};
use ev_model::inputs::InputError;
use ev_model::model::{Outputs, Params, Pedals};
use ev_model::sim::{self, step_ns, CycleClock, RunOptions};
use ev_model::stepper::{Command, Stepped, Stepper};

fn with(overrides: &[&str]) -> Params {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    config::load(None, "vehicle_plant", &overrides).expect("valid overrides")
}

/// The outputs' bits a run's figures are made of (PartialEq alone would take −0 for +0).
fn bits(o: &Outputs) -> [u64; 8] {
    [
        o.speed_mps,
        o.distance_m,
        o.soc,
        o.motor_torque_nm,
        o.battery.pack_power_w,
        o.battery.cell_current_a,
        o.battery.pack_voltage_v,
        o.brakes.friction_fraction,
    ]
    .map(f64::to_bits)
}

/// Bit for bit, NaN and the sign of zero included.
fn same<T: std::fmt::Debug>(a: &T, b: &T) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

/// One lane: its parameters and the cycle it drives.
struct Lane {
    params: Params,
    cycle: Cycle,
}

/// Drive every lane along its own cycle as the offline runner does (the reference at the
/// tick's start, a lane finishing when its cycle ends), in a batch and in scalar steppers side
/// by side; every tick's outputs and the final runs must be the same bits. Returns the batch.
fn drive_side_by_side(lanes: &[Lane], dt_s: f64) -> Batch {
    drive_side_by_side_with(lanes, dt_s, 1, Kernel::detected()).0
}

/// [`drive_side_by_side`] with ticks of `substeps` model steps, under `kernel`; also the
/// most lanes a tick stepped in SIMD chunks.
fn drive_side_by_side_with(
    lanes: &[Lane],
    dt_s: f64,
    substeps: u32,
    kernel: Kernel,
) -> (Batch, usize) {
    let mut most_simd_lanes = 0;
    let mut batch = Batch::new(dt_s, substeps).unwrap();
    batch.set_kernel(kernel);
    let mut scalar: Vec<Stepper> = Vec::new();
    let mut clocks: Vec<CycleClock<&Cycle>> = Vec::new();
    for lane in lanes {
        batch.add_lane(&lane.params, lane.cycle.route.as_ref());
        scalar.push(Stepper::new(&lane.params, dt_s, substeps).unwrap());
        clocks.push(CycleClock::new(&lane.cycle, false));
    }
    let dt_ns = step_ns(dt_s);
    let steps: Vec<u64> = clocks
        .iter()
        .map(|c| c.duration_ns().div_ceil(dt_ns))
        .collect();
    let mut samples: Vec<(f64, f64)> = clocks
        .iter_mut()
        .zip(lanes)
        .map(|(c, l)| c.sample_at(l.cycle.start_s()))
        .collect();
    let mut out = batch.at_rest();
    let mut commands = vec![Command::Reference { speed_mps: 0.0 }; lanes.len()];
    let mut grades = vec![0.0; lanes.len()];
    for k in 0..steps.iter().copied().max().unwrap() {
        for lane in 0..lanes.len() {
            if k == steps[lane] {
                batch.finish(lane).unwrap();
            }
            commands[lane] = Command::Reference {
                speed_mps: samples[lane].0,
            };
            grades[lane] = samples[lane].1;
        }
        batch.step(&commands, &grades, &mut out).unwrap();
        most_simd_lanes = most_simd_lanes.max(batch.simd_lanes());
        for lane in (0..lanes.len()).filter(|&l| !batch.finished(l)) {
            let l = &lanes[lane];
            let s = scalar[lane].step(
                &l.params,
                commands[lane],
                grades[lane],
                l.cycle.route.as_ref(),
            );
            assert_eq!(s.pedals, out[lane].pedals, "lane {lane} tick {k}");
            assert_eq!(s.outputs, out[lane].outputs, "lane {lane} tick {k}");
            assert_eq!(
                bits(&s.outputs),
                bits(&out[lane].outputs),
                "lane {lane} tick {k}"
            );
            let t = clocks[lane].cycle_time_s((k + 1) * dt_ns);
            samples[lane] = clocks[lane].sample_at(t);
        }
    }
    for (lane, s) in scalar.iter().enumerate() {
        let b = batch.stepper(lane);
        assert!(same(&b.state, &s.state), "lane {lane}");
        assert!(same(&b.caches, &s.caches), "lane {lane}");
        assert!(same(&b.driver, &s.driver), "lane {lane}");
        assert_eq!(
            b.state.step,
            steps[lane] * u64::from(substeps),
            "lane {lane} stopped at its cycle's end"
        );
    }
    (batch, most_simd_lanes)
}

/// `sim::run`'s figures of a lane's final state must be the runner's, to the bit.
fn assert_lane_is_the_runners(batch: &Batch, lane: usize, cycle: &Cycle, dt_s: f64) {
    let params = batch.params(lane);
    let options = RunOptions {
        dt_s,
        ..RunOptions::default()
    };
    let summary = sim::run(params, cycle, &options, |_| {}).unwrap();
    let state = &batch.stepper(lane).state;
    assert_eq!(summary.steps, state.step, "lane {lane}");
    assert_eq!(
        summary.energy_wh.to_bits(),
        state.ledger.battery_wh().to_bits(),
        "lane {lane}"
    );
    assert_eq!(
        summary.distance_km.to_bits(),
        (state.distance_m / 1000.0).to_bits(),
        "lane {lane}"
    );
    assert_eq!(
        summary.soc_end.to_bits(),
        state.battery.soc.to_bits(),
        "lane {lane}"
    );
}

#[test]
fn every_built_in_cycle_in_one_batch_steps_as_its_own_stepper_and_lanes_finish_at_their_ends() {
    let params = with(&[]);
    let lanes: Vec<Lane> = cycle::built_in_names()
        .map(|(name, _)| Lane {
            params: params.clone(),
            cycle: Cycle::built_in(name).unwrap(),
        })
        .collect();
    assert!(lanes.len() >= 3, "built-in cycles of different lengths");
    let batch = drive_side_by_side(&lanes, 0.01);
    // Only the longest cycle's lanes still tick after the last tick; the others finished.
    let longest_s = lanes
        .iter()
        .map(|l| l.cycle.duration_s())
        .fold(0.0, f64::max);
    let longest = lanes
        .iter()
        .filter(|l| l.cycle.duration_s() == longest_s)
        .count();
    assert!(longest < lanes.len());
    assert_eq!(batch.active(), longest);
    for (lane, l) in lanes.iter().enumerate() {
        assert_lane_is_the_runners(&batch, lane, &l.cycle, 0.01);
    }
}

fn hill() -> Cycle {
    Cycle::parse_csv(
        "time_s,speed_kmh,grade_pct\n0,0,0\n20,40,5\n60,40,5\n80,30,-6\n120,30,-6\n140,0,0\n",
        "hill.csv",
    )
    .unwrap()
}

#[test]
fn the_goldens_configurations_with_different_parameter_sets_in_one_batch_are_the_runners_bits() {
    let us06 = || Cycle::built_in("us06").unwrap();
    let lanes = vec![
        Lane {
            params: with(&[]),
            cycle: Cycle::built_in("wltc_class1").unwrap(),
        },
        Lane {
            params: with(&["road.grade_deg=2"]),
            cycle: us06(),
        },
        Lane {
            params: with(&[]),
            cycle: hill(),
        },
        Lane {
            params: with(&["battery.cell_r0_ohm=0.25"]),
            cycle: us06(),
        },
        Lane {
            params: with(&["battery.model=ecm"]),
            cycle: Cycle::built_in("wltc_class3b").unwrap(),
        },
    ];
    let batch = drive_side_by_side(&lanes, 0.01);
    for (lane, l) in lanes.iter().enumerate() {
        assert_lane_is_the_runners(&batch, lane, &l.cycle, 0.01);
    }
    // The battery-limited lane was limited: the configuration did what it is there for.
    assert!(batch.stepper(3).state.battery.soc < batch.stepper(1).state.battery.soc);

    // The golden at 5 ms, in a batch of its own dt.
    let at_5ms = vec![Lane {
        params: with(&["road.grade_deg=2"]),
        cycle: us06(),
    }];
    let batch = drive_side_by_side(&at_5ms, 0.005);
    assert_lane_is_the_runners(&batch, 0, &at_5ms[0].cycle, 0.005);
}

#[test]
fn a_lane_of_another_dt_or_substep_count_is_refused_with_its_index() {
    let p = with(&[]);
    let mut batch = Batch::new(0.01, 1).unwrap();
    batch.add_lane(&p, None);
    for (dt, substeps) in [(0.005, 1), (0.02, 2)] {
        let err = batch
            .add_stepper(&p, Stepper::new(&p, dt, substeps).unwrap(), None)
            .unwrap_err();
        assert_eq!(
            err,
            BatchError::MixedDt {
                lane: 1,
                lane_tick_dt_s: dt,
                lane_substeps: substeps,
                batch_tick_dt_s: 0.01,
                batch_substeps: 1,
            }
        );
        assert!(err.to_string().starts_with("lane 1 ticks "), "{err}");
    }
    assert_eq!(batch.lanes(), 1, "nothing of a refused lane stays behind");
    assert_eq!(
        batch.add_stepper(&p, Stepper::new(&p, 0.01, 1).unwrap(), None),
        Ok(1)
    );
    assert!(Batch::new(0.5, 1).is_err() && Batch::new(0.01, 0).is_err());
}

#[test]
fn nan_in_one_lane_refuses_that_lanes_tick_and_the_others_step_on() {
    let params = [with(&[]), with(&["vehicle.mass_kg=1800"]), with(&[])];
    let mut batch = Batch::new(0.01, 1).unwrap();
    let mut scalar: Vec<Stepper> = Vec::new();
    for p in &params {
        batch.add_lane(p, None);
        scalar.push(Stepper::new(p, 0.01, 1).unwrap());
    }
    let pedals = |accelerator| {
        Command::Pedals(Pedals {
            accelerator,
            brake: 0.0,
        })
    };
    let mut out = batch.at_rest();
    let grades = [0.0; 3];
    for _ in 0..200 {
        batch.step(&[pedals(0.5); 3], &grades, &mut out).unwrap();
        for (s, p) in scalar.iter_mut().zip(&params) {
            s.step(p, pedals(0.5), 0.0, None);
        }
    }
    let before = batch.stepper(1).state.clone();
    let bad = [pedals(0.5), pedals(f64::NAN), pedals(0.5)];
    let err = batch.step(&bad, &grades, &mut out).unwrap_err();
    match err {
        BatchError::Refused {
            lane: 1,
            refusal:
                LaneRefusal::Input(InputError::Pedal {
                    name: "accelerator",
                    value,
                }),
            refused: 1,
        } if value.is_nan() => {}
        other => panic!("{other:?}"),
    }
    assert!(
        err.to_string()
            .starts_with("lane 1 did not step: accelerator is NaN"),
        "{err}"
    );
    assert!(batch.refused(1) && !batch.refused(0) && !batch.refused(2));
    assert!(
        same(&batch.stepper(1).state, &before),
        "no NaN reached lane 1's state"
    );
    for lane in [0, 2] {
        scalar[lane].step(&params[lane], pedals(0.5), 0.0, None);
        assert!(
            same(&batch.stepper(lane).state, &scalar[lane].state),
            "lane {lane}"
        );
    }
    // A NaN grade and a NaN reference are refused the same way, naming their lane.
    let err = batch
        .step(&[pedals(0.5); 3], &[0.0, 0.0, f64::NAN], &mut out)
        .unwrap_err();
    assert!(
        matches!(
            err,
            BatchError::Refused {
                lane: 2,
                refused: 1,
                ..
            }
        ),
        "{err:?}"
    );
    let reference = [
        Command::Reference {
            speed_mps: f64::INFINITY,
        },
        Command::Reference { speed_mps: 5.0 },
        Command::Reference { speed_mps: 5.0 },
    ];
    let err = batch.step(&reference, &grades, &mut out).unwrap_err();
    assert!(
        matches!(
            err,
            BatchError::Refused {
                lane: 0,
                refusal: LaneRefusal::Reference { .. },
                ..
            }
        ),
        "{err:?}"
    );
    // The next tick with good inputs steps every lane again.
    batch.step(&[pedals(0.5); 3], &grades, &mut out).unwrap();
    assert!(!batch.refused(0) && !batch.refused(1) && !batch.refused(2));
}

#[test]
fn slices_of_the_wrong_length_are_refused_before_any_lane_steps() {
    let p = with(&[]);
    let mut batch = Batch::new(0.01, 1).unwrap();
    batch.add_lane(&p, None);
    batch.add_lane(&p, None);
    let mut out: Vec<Stepped> = batch.at_rest();
    let command = Command::Reference { speed_mps: 3.0 };
    let err = batch.step(&[command], &[0.0, 0.0], &mut out).unwrap_err();
    assert_eq!(
        err,
        BatchError::Length {
            slice: "commands",
            got: 1,
            lanes: 2
        }
    );
    assert_eq!(batch.stepper(0).state.step, 0);
    assert_eq!(batch.stepper(1).state.step, 0);
}

/// The kernels a test runs under: the scalar steppers, the portable SIMD kernel, and AVX2
/// where this CPU has it (`set_kernel` falls back to the portable one elsewhere).
const KERNELS: [Kernel; 3] = [Kernel::Scalar, Kernel::Portable, Kernel::Avx2];

/// Lanes of every kind the SIMD step branches on: the driver launching, cruising and
/// stopping on a cycle, a grade that changes (hill), a battery-limited pack, a regen cap that
/// binds, an empty and a full battery, a heavier car, a road grade, and lanes the SIMD step
/// does not cover (ECM cells, a lumped thermal model) in the second chunk. Cycles of different
/// lengths, so lanes finish inside chunks.
fn varied_lanes() -> Vec<Lane> {
    let built_in = |name| Cycle::built_in(name).unwrap();
    let lane = |overrides: &[&str], cycle| Lane {
        params: with(overrides),
        cycle,
    };
    vec![
        lane(&[], built_in("wltc_class1")),
        lane(&["battery.cell_r0_ohm=0.25"], built_in("us06")),
        lane(&["brakes.max_regen_power_w=500"], hill()),
        lane(&["battery.soc_initial=0.1301"], built_in("us06")),
        lane(&["battery.soc_initial=1.0"], hill()),
        lane(&["battery.model=ecm"], built_in("wltc_class1")),
        lane(
            &["vehicle.mass_kg=1800", "road.grade_deg=2"],
            built_in("us06"),
        ),
        lane(&["battery.thermal.model=lumped"], hill()),
        lane(&["road.grade_deg=-3"], built_in("wltc_class1")),
        lane(&["vehicle.mass_kg=900"], hill()),
        lane(&[], built_in("us06")),
        lane(&["battery.cell_r0_ohm=0.25"], hill()),
        // Past the last full chunk: a scalar lane.
        lane(&[], hill()),
    ]
}

#[test]
fn every_kernel_steps_varied_lanes_as_their_own_steppers_to_the_bit() {
    let lanes = varied_lanes();
    for kernel in KERNELS {
        let (batch, simd_lanes) = drive_side_by_side_with(&lanes, 0.01, 1, kernel);
        // Chunks 0 and 2 are covered, chunk 1 (ECM, thermal) and lane 12 step as scalar lanes.
        let covered = if kernel == Kernel::Scalar { 0 } else { 8 };
        assert_eq!(simd_lanes, covered, "{kernel:?}");
        for (lane, l) in lanes.iter().enumerate() {
            assert_lane_is_the_runners(&batch, lane, &l.cycle, 0.01);
        }
    }
    // The configurations did what they are there for (checked on the last batch).
    let soc = |batch: &Batch, lane: usize| batch.stepper(lane).state.battery.soc;
    let (batch, _) = drive_side_by_side_with(&lanes, 0.01, 1, Kernel::Portable);
    assert!(soc(&batch, 1) < soc(&batch, 10), "the battery-limited lane");
    assert!(
        soc(&batch, 3) <= 0.13,
        "the lane that starts near empty ends empty"
    );
}

#[test]
fn substeps_in_the_simd_step_are_the_scalar_steppers_substeps() {
    let lanes: Vec<Lane> = varied_lanes().into_iter().take(8).collect();
    for kernel in KERNELS {
        let (_, simd_lanes) = drive_side_by_side_with(&lanes, 0.02, 4, kernel);
        assert_eq!(simd_lanes, if kernel == Kernel::Scalar { 0 } else { 4 });
    }
}

#[test]
fn given_pedals_including_repaired_ones_step_as_the_scalar_stepper_in_every_kernel() {
    let params: Vec<Params> = (0..8)
        .map(|k| with(&[&format!("vehicle.mass_kg={}", 1000 + 100 * k)]))
        .collect();
    // Within the input policy's tolerance, both pedals pressed, at rest, full travel.
    let pattern = [
        (0.4, 0.0),
        (1.0 + 0.5e-6, 0.0),
        (0.3, 0.2),
        (0.0, -0.5e-6),
        (0.0, 0.05),
        (-0.0, 0.0),
        (1.0, 0.0),
        (0.0, 1.0),
    ];
    for kernel in KERNELS {
        let mut batch = Batch::new(0.01, 1).unwrap();
        batch.set_kernel(kernel);
        let mut scalar: Vec<Stepper> = Vec::new();
        for p in &params {
            batch.add_lane(p, None);
            scalar.push(Stepper::new(p, 0.01, 1).unwrap());
        }
        let mut out = batch.at_rest();
        for k in 0..3000 {
            let commands: Vec<Command> = (0..8)
                .map(|lane| {
                    let (accelerator, brake) = pattern[(k / 150 + lane) % pattern.len()];
                    Command::Pedals(Pedals { accelerator, brake })
                })
                .collect();
            let grades: Vec<f64> = (0..8)
                .map(|lane| 0.01 * ((k / 500 + lane) % 3) as f64)
                .collect();
            batch.step(&commands, &grades, &mut out).unwrap();
            let simd = if kernel == Kernel::Scalar { 0 } else { 8 };
            assert_eq!(batch.simd_lanes(), simd, "{kernel:?}");
            for lane in 0..8 {
                let s = scalar[lane].step(&params[lane], commands[lane], grades[lane], None);
                assert_eq!(
                    s.pedals, out[lane].pedals,
                    "{kernel:?} lane {lane} tick {k}"
                );
                assert_eq!(
                    s.outputs, out[lane].outputs,
                    "{kernel:?} lane {lane} tick {k}"
                );
                assert_eq!(bits(&s.outputs), bits(&out[lane].outputs));
            }
        }
        for (lane, s) in scalar.iter().enumerate() {
            assert!(same(&batch.stepper(lane).state, &s.state), "lane {lane}");
            assert!(same(&batch.stepper(lane).caches, &s.caches), "lane {lane}");
        }
    }
}

#[test]
fn nan_in_one_lane_of_a_simd_chunk_refuses_that_lane_only() {
    let params = with(&[]);
    for kernel in [Kernel::Portable, Kernel::Avx2] {
        let mut batch = Batch::new(0.01, 1).unwrap();
        batch.set_kernel(kernel);
        let mut scalar: Vec<Stepper> = Vec::new();
        for _ in 0..8 {
            batch.add_lane(&params, None);
            scalar.push(Stepper::new(&params, 0.01, 1).unwrap());
        }
        let reference = |k: usize, lane: usize| Command::Reference {
            speed_mps: 0.05 * (k + lane) as f64,
        };
        let mut out = batch.at_rest();
        let grades = [0.0; 8];
        for k in 0..300 {
            let mut commands: Vec<Command> = (0..8).map(|lane| reference(k, lane)).collect();
            let bad = k == 200;
            if bad {
                commands[5] = Command::Reference {
                    speed_mps: f64::NAN,
                };
            }
            match batch.step(&commands, &grades, &mut out) {
                Ok(()) => assert!(!bad),
                Err(BatchError::Refused {
                    lane: 5,
                    refused: 1,
                    ..
                }) => assert!(bad),
                Err(other) => panic!("{other:?}"),
            }
            // The chunk with the refused lane steps its other lanes as scalar lanes.
            assert_eq!(batch.simd_lanes(), if bad { 4 } else { 8 });
            for lane in (0..8).filter(|&l| !(bad && l == 5)) {
                let s = scalar[lane].step(&params, commands[lane], 0.0, None);
                assert_eq!(s.outputs, out[lane].outputs, "lane {lane} tick {k}");
            }
            assert_eq!(batch.refused(5), bad);
        }
        for (lane, s) in scalar.iter().enumerate() {
            assert!(same(&batch.stepper(lane).state, &s.state), "lane {lane}");
            assert!(same(&batch.stepper(lane).driver, &s.driver), "lane {lane}");
        }
    }
}

#[test]
fn the_kernel_in_use_is_the_one_asked_for_or_the_portable_one() {
    let mut batch = Batch::new(0.01, 1).unwrap();
    assert_eq!(batch.kernel(), Kernel::detected());
    assert_eq!(batch.set_kernel(Kernel::Portable), Kernel::Portable);
    assert_eq!(batch.set_kernel(Kernel::Scalar), Kernel::Scalar);
    let avx2 = batch.set_kernel(Kernel::Avx2);
    assert!(avx2 == Kernel::Avx2 || avx2 == Kernel::Portable);
    assert_eq!(batch.kernel(), avx2);
}
