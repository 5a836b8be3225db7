//! Criterion benchmarks: one model step, one driver + model step, and whole WLTC class 3b runs.
//!
//! Each is measured twice: on the wall clock (groups `step`, `wltc_class3b`) and on this thread's
//! CPU clock (`cpu_step`, `cpu_wltc_class3b`; see `cpu_clock.rs`). On a shared machine the wall
//! clock also counts the time the thread waited for a core; the CPU clock does not.

use std::hint::black_box;

use criterion::measurement::Measurement;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use ev_plant::batch::{Batch, Kernel};
use ev_plant::config;
use ev_plant::cycle::Cycle;
use ev_plant::model::{self, Caches, Inputs, State};
use ev_plant::sim::{self, Driver, RunOptions};
use ev_plant::stepper::{Command, Stepper};

// Not `benches/cpu_clock.rs`: Cargo would take every file there for a bench target of its own.
#[path = "step/cpu_clock.rs"]
mod cpu_clock;

fn step<M: Measurement>(c: &mut Criterion<M>, prefix: &str) {
    let params = config::load(None, "vehicle_plant", &[]).unwrap();
    let mut group = c.benchmark_group(format!("{prefix}step"));
    group.throughput(Throughput::Elements(1000));
    // 1000 steps of a pedal pattern that visits traction, coasting and braking.
    let pattern: Vec<Inputs> = (0..1000)
        .map(|k| match k % 40 {
            0..=19 => Inputs {
                accelerator: 0.3 + 0.01 * (k % 20) as f64,
                ..Inputs::default()
            },
            20..=29 => Inputs::default(),
            _ => Inputs {
                brake: 0.02,
                ..Inputs::default()
            },
        })
        .collect();
    group.bench_function("model_1000_steps", |b| {
        b.iter_batched_ref(
            || {
                let mut s = State::new(&params);
                s.speed_mps = 15.0;
                (s, Caches::default())
            },
            |(state, caches)| {
                for inputs in &pattern {
                    black_box(model::step(&params, state, caches, inputs, 0.01));
                }
            },
            BatchSize::SmallInput,
        )
    });
    // Two vehicles stepped in the same loop, one after the other: their dependency chains are
    // independent, so if one vehicle's step is bound by the latency of its chain (speed → forces
    // → speed, SOC → V_oc → current → SOC) rather than by instruction throughput, two cost
    // less than twice one. Elements are vehicle-steps, so the figures compare directly.
    group.bench_function("model_1000_steps_two_vehicles_interleaved", |b| {
        b.iter_batched_ref(
            || {
                let mut s = State::new(&params);
                s.speed_mps = 15.0;
                let mut other = s.clone();
                other.speed_mps = 12.0;
                (s, Caches::default(), other, Caches::default())
            },
            |(state, caches, other, other_caches)| {
                for inputs in &pattern[..500] {
                    black_box(model::step(&params, state, caches, inputs, 0.01));
                    black_box(model::step(&params, other, other_caches, inputs, 0.01));
                }
            },
            BatchSize::SmallInput,
        )
    });
    // The state-of-charge chain alone: `model::step_battery` (open-circuit voltage, cell current,
    // Coulomb counting: what every model step does in sequence) under a pattern of pack powers,
    // with no vehicle around it. However little the rest of the step cost, one vehicle could
    // not be stepped faster than this.
    let pack_power_w: Vec<f64> = (0..1000)
        .map(|k| match k % 40 {
            0..=19 => 4000.0 + 500.0 * (k % 20) as f64,
            20..=29 => 300.0,
            _ => -2500.0,
        })
        .collect();
    group.bench_function("battery_alone_1000_steps", |b| {
        b.iter_batched_ref(
            || (State::new(&params), Caches::default()),
            |(state, caches)| {
                for &power_w in &pack_power_w {
                    black_box(model::step_battery(&params, state, caches, power_w, 0.01));
                }
            },
            BatchSize::SmallInput,
        )
    });
    group.bench_function("driver_and_model_1000_steps", |b| {
        b.iter_batched_ref(
            || (State::new(&params), Caches::default(), Driver::default()),
            |(state, caches, driver)| {
                for k in 0..1000 {
                    let reference = 10.0 + (k as f64 * 0.01).sin();
                    let p = driver.command(&params, reference, state.speed_mps, 0.01);
                    let inputs = Inputs {
                        accelerator: p.accelerator,
                        brake: p.brake,
                        grade_rad: 0.0,
                    };
                    black_box(model::step(&params, state, caches, &inputs, 0.01));
                }
            },
            BatchSize::SmallInput,
        )
    });
    group.finish();
}

/// The batched stepper against the scalar one, same build, same moment: the driver following a
/// reference with a launch, a cruise and a stop, 1000 ticks. Elements are vehicle-steps.
fn batch<M: Measurement>(c: &mut Criterion<M>, prefix: &str) {
    let params = config::load(None, "vehicle_plant", &[]).unwrap();
    let reference_mps = |k: usize| match k % 400 {
        k if k < 150 => 0.1 * k as f64,
        k if k < 300 => 15.0,
        _ => 0.0,
    };
    let mut group = c.benchmark_group(format!("{prefix}batch"));
    group.throughput(Throughput::Elements(1000));
    group.bench_function("stepper_1000_ticks", |b| {
        b.iter_batched_ref(
            || Stepper::new(&params, 0.01, 1).unwrap(),
            |stepper| {
                for k in 0..1000 {
                    let command = Command::Reference {
                        speed_mps: reference_mps(k),
                    };
                    black_box(stepper.step(&params, command, 0.0, None));
                }
            },
            BatchSize::SmallInput,
        )
    });
    // The batch's default kernel (AVX2 where the CPU has it), the portable SIMD kernel, and
    // every lane on its scalar stepper inside the batch.
    let kernels = [
        (Kernel::detected(), ""),
        (Kernel::Portable, "_portable"),
        (Kernel::Scalar, "_scalar"),
    ];
    for (lanes, (kernel, name)) in [8usize, 64]
        .into_iter()
        .flat_map(|lanes| kernels.map(|k| (lanes, k)))
    {
        group.throughput(Throughput::Elements(1000 * lanes as u64));
        group.bench_function(format!("{lanes}_lanes{name}_1000_ticks"), |b| {
            b.iter_batched_ref(
                || {
                    let mut batch = Batch::new(0.01, 1).unwrap();
                    batch.set_kernel(kernel);
                    for _ in 0..lanes {
                        batch.add_lane(&params, None);
                    }
                    let out = batch.at_rest();
                    (batch, out)
                },
                |(batch, out)| {
                    let grades = vec![0.0; lanes];
                    let mut commands = vec![Command::Reference { speed_mps: 0.0 }; lanes];
                    for k in 0..1000 {
                        // Lanes a tick apart in the pattern: their branches differ.
                        for (lane, command) in commands.iter_mut().enumerate() {
                            *command = Command::Reference {
                                speed_mps: reference_mps(k + lane),
                            };
                        }
                        batch.step(&commands, &grades, out).unwrap();
                    }
                    black_box(&out[0]);
                },
                BatchSize::SmallInput,
            )
        });
    }
    group.finish();
}

fn whole_cycle<M: Measurement>(c: &mut Criterion<M>, prefix: &str) {
    let params = config::load(None, "vehicle_plant", &[]).unwrap();
    let cycle = Cycle::built_in("wltc_class3b").unwrap();
    let mut group = c.benchmark_group(format!("{prefix}wltc_class3b"));
    group.sample_size(20);
    for dt in [0.01, 0.001] {
        let steps = (cycle.duration_s() / dt).round() as u64;
        group.throughput(Throughput::Elements(steps));
        group.bench_function(format!("run_dt_{dt}"), |b| {
            b.iter(|| {
                let options = RunOptions {
                    dt_s: dt,
                    ..RunOptions::default()
                };
                // The drive alone, as `simulate` times it (no summary, no performance tests).
                black_box(sim::drive(&params, &cycle, &options, |_| {}).unwrap())
            })
        });
    }
    group.finish();
}

fn wall(c: &mut Criterion) {
    step(c, "");
    batch(c, "");
    whole_cycle(c, "");
}

fn cpu(c: &mut Criterion<cpu_clock::ThreadCpuTime>) {
    step(c, "cpu_");
    batch(c, "cpu_");
    whole_cycle(c, "cpu_");
}

criterion_group!(wall_clock, wall);
criterion_group! {
    name = cpu_clock_group;
    config = Criterion::default().with_measurement(cpu_clock::ThreadCpuTime);
    targets = cpu
}
criterion_main!(wall_clock, cpu_clock_group);
