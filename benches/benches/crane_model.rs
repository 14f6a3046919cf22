//! Benchmarks of `crane-model`: simulating one 2000-sample run of the paper's simulation
//! plan (target: under 5 ms on one core) with the default DOP853 and with DOPRI5, and
//! emulating plus reading back one stand run.
//!
//! Run with `cargo bench -p benches --bench crane_model`. The `crane_model` group is
//! wall-clock time; `crane_model_cpu` measures the same simulations in the benchmark
//! thread's own on-CPU time, read from `/proc/thread-self/schedstat` (Linux only; the group
//! is skipped elsewhere). On a shared machine with more runnable threads than cores,
//! wall-clock time mostly measures waiting; on-CPU time is what "on one core" means.

use std::hint::black_box;

use crane_model::excitation::{BandSpec, band_limited_noise};
use crane_model::paper::StandPlan;
use crane_model::stand::{Emulator, read_log_str};
use crane_model::{CraneParams, Plant, Tolerance, Trajectory};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SAMPLES: usize = 2000;

/// The benchmark input (seed 1 of the simulation plan's noise) and the simulated plants:
/// the shortest rope swings fastest and needs the most steps, 1.7 m is a typical run; each
/// with the default DOP853 and with DOPRI5.
fn workloads() -> (Vec<f64>, Vec<(String, Plant)>) {
    let spec = BandSpec {
        samples: SAMPLES,
        ts: 0.1,
        f_low: 0.03,
        f_high: 1.0,
        std: 30.0,
    };
    let u = band_limited_noise(&mut ChaCha8Rng::seed_from_u64(1), &spec).expect("valid band");
    let mut plants = Vec::new();
    for l in [0.5, 1.7] {
        let plant = Plant::new(CraneParams::table1(l, 10.0)).expect("valid plant");
        let dopri5 = plant
            .clone()
            .with_tolerance(Tolerance::dopri5())
            .expect("valid tolerance");
        plants.push((format!("simulate_2000_samples_l{l}"), plant));
        plants.push((format!("simulate_2000_samples_l{l}_dopri5"), dopri5));
    }
    (u, plants)
}

fn simulate(c: &mut Criterion) {
    let (u, plants) = workloads();
    let mut group = c.benchmark_group("crane_model");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    for (name, plant) in &plants {
        let mut out = Trajectory::default();
        group.bench_function(name, |b| {
            b.iter(|| {
                plant
                    .simulate_into(black_box(&u), 0.1, &mut out)
                    .expect("simulates");
                black_box(out.x[SAMPLES - 1])
            })
        });
    }
    let plan = StandPlan::default();
    let spec = crane_model::excitation::StepSpec {
        samples: SAMPLES,
        ..plan.steps
    };
    let cmd: Vec<f64> =
        crane_model::excitation::step_sequence(&mut ChaCha8Rng::seed_from_u64(2), &spec)
            .expect("valid steps")
            .into_iter()
            .map(f64::round)
            .collect();
    let emulator = Emulator::default();
    let log = emulator
        .emulate(&mut ChaCha8Rng::seed_from_u64(3), "b", 1.2, 20.0, &cmd)
        .expect("emulates")
        .log;
    group.bench_function("emulate_stand_2000_samples", |b| {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        b.iter(|| {
            black_box(
                emulator
                    .emulate(&mut rng, "b", 1.2, 20.0, black_box(&cmd))
                    .expect("emulates")
                    .log
                    .len(),
            )
        })
    });
    group.bench_function("read_stand_log_2000_samples", |b| {
        b.iter(|| {
            black_box(
                read_log_str(black_box(&log), "b.log", &emulator.config)
                    .expect("reads")
                    .x
                    .len(),
            )
        })
    });
    group.finish();
}

fn simulate_cpu(c: &mut Criterion) {
    if benches::thread_cpu_time().is_none() {
        return;
    }
    let (u, plants) = workloads();
    let mut group = c.benchmark_group("crane_model_cpu");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    for (name, plant) in &plants {
        let mut out = Trajectory::default();
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let start = benches::thread_cpu_time().expect("checked above");
                for _ in 0..iters {
                    plant
                        .simulate_into(black_box(&u), 0.1, &mut out)
                        .expect("simulates");
                    black_box(out.x[SAMPLES - 1]);
                }
                benches::thread_cpu_time().expect("checked above") - start
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = simulate, simulate_cpu
}
criterion_main!(benches);
