//! Benchmarks of `crane-model`: simulating one 2000-sample run of the paper's simulation
//! plan (target: under 5 ms on one core), and emulating plus reading back one stand run.

use std::hint::black_box;

use crane_model::excitation::{BandSpec, band_limited_noise};
use crane_model::paper::StandPlan;
use crane_model::stand::{Emulator, read_log_str};
use crane_model::{CraneParams, Plant, Trajectory};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SAMPLES: usize = 2000;

fn simulate(c: &mut Criterion) {
    let spec = BandSpec {
        samples: SAMPLES,
        ts: 0.1,
        f_low: 0.03,
        f_high: 1.0,
        std: 30.0,
    };
    let u = band_limited_noise(&mut ChaCha8Rng::seed_from_u64(1), &spec).expect("valid band");
    let mut group = c.benchmark_group("crane_model");
    group.throughput(Throughput::Elements(SAMPLES as u64));
    // The shortest rope swings fastest and needs the most steps; 1.7 m is a typical run.
    for l in [0.5, 1.7] {
        let plant = Plant::new(CraneParams::table1(l, 10.0)).expect("valid plant");
        let mut out = Trajectory::default();
        group.bench_function(format!("simulate_2000_samples_l{l}"), |b| {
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

criterion_group! {
    name = benches;
    config = benches::config();
    targets = simulate
}
criterion_main!(benches);
