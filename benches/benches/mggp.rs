//! Benchmark of `mggp`: one generation of the GP engine — 200 offspring made by tournament
//! and variation, their genes evaluated through the gene cache, least squares and fitness
//! for each, and NSGA-II environmental selection — on 12 000 rows and 14 terminals (the
//! size of the paper's simulation terminal set), with `+ − × aq`; and the same generation
//! with no gene columns kept (`_blocks`: genes evaluated block by block, as on a record
//! beyond `MggpConfig::gene_column_budget`).
//!
//! Also least squares alone at the paper's size (24 000 rows, 8 genes), per row, in wall-clock
//! time and in on-CPU time at every level of `linalg`'s kernels.
//!
//! Run with `cargo bench -p benches --bench mggp`.
//!
//! The engine is built once (initial population evaluated, then 5 warm-up generations) and
//! every iteration is the next generation of the same run, so the measured generations are
//! those of an ongoing run, with a realistic cache hit rate. `Throughput::Elements(1)`
//! makes criterion report generations per second; node-evaluations per second (tree nodes ×
//! rows of the genes actually evaluated, cache misses only) are printed from the engine's
//! own counters over a separate timed stretch of generations.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gp_core::PrimitiveSet;
use gp_core::rng::stream;
use mggp::{Dataset, Engine, MggpConfig, OneStepMse};
use rand::RngExt;

const ROWS: usize = 12_000;
const VARS: usize = 14;

fn data() -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut rng = stream(11, &[]);
    let columns: Vec<Vec<f64>> = (0..VARS)
        .map(|_| (0..ROWS).map(|_| rng.random_range(-2.0..2.0)).collect())
        .collect();
    // A nonlinear target the function set cannot express exactly, so the search stays busy.
    let target = (0..ROWS)
        .map(|r| {
            let x = |v: usize| columns[v][r];
            x(0) * x(5) - 0.3 * x(1).sin() + x(2) / (1.0 + x(3) * x(3)) + 0.1 * x(8)
        })
        .collect();
    (columns, target)
}

fn bench(c: &mut Criterion) {
    let (columns, target) = data();
    let refs: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
    let ps = PrimitiveSet::new((0..VARS).map(|i| format!("x{i}")));
    let config = MggpConfig {
        seed: 3,
        ..MggpConfig::default()
    }
    .validate()
    .expect("default configuration is valid");
    let data = Dataset {
        columns: &refs,
        target: &target,
    };
    let mut engine = Engine::new(&config, &ps, data, &OneStepMse).expect("valid inputs");
    for _ in 0..5 {
        engine.step();
    }

    // Node-evaluation rate from the engine's counters.
    let start = Instant::now();
    let mut nodes = 0u64;
    let mut genes = 0usize;
    let mut hits = 0usize;
    let gens = 10;
    for _ in 0..gens {
        let counts = engine.step();
        nodes += counts.node_evaluations;
        genes += counts.gene_evaluations;
        hits += counts.cache_hits;
    }
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "mggp: {gens} generations in {secs:.3} s = {:.2} generations/s; {:.3e} node-evaluations/s \
         ({:.0} genes evaluated and {:.0} cache hits per generation)",
        gens as f64 / secs,
        nodes as f64 / secs,
        genes as f64 / gens as f64,
        hits as f64 / gens as f64,
    );

    let mut group = c.benchmark_group("mggp");
    group.throughput(Throughput::Elements(1));
    group.bench_function("generation_200_offspring_12000_rows_14_terminals", |b| {
        b.iter(|| black_box(engine.step()))
    });
    // The same run with no gene columns kept (what a record beyond
    // `gene_column_budget` gets): every new individual's genes evaluated block by block,
    // each generation. The fronts are the same bits; the difference is the time the cache
    // saves.
    let blocked_config = MggpConfig {
        gene_column_budget: 0,
        ..config.config().clone()
    }
    .validate()
    .expect("valid");
    let mut blocked = Engine::new(&blocked_config, &ps, data, &OneStepMse).expect("valid inputs");
    for _ in 0..5 {
        blocked.step();
    }
    group.bench_function(
        "generation_200_offspring_12000_rows_14_terminals_blocks",
        |b| b.iter(|| black_box(blocked.step())),
    );
    group.finish();

    // Least squares alone, at the paper's size: 24 000 rows (12 runs of 2000 samples), 8
    // genes, well conditioned and near collinear (lagged copies of a smooth signal, like
    // x(k-1), x(k-2), x(k-3)); the same Householder triangle either way.
    let rows = 24_000;
    let mut rng = stream(12, &[]);
    let genes: Vec<Vec<f64>> = (0..8)
        .map(|_| (0..rows).map(|_| rng.random_range(-2.0..2.0)).collect())
        .collect();
    let smooth: Vec<f64> = (0..rows + 8).map(|k| (k as f64 * 1e-3).sin()).collect();
    let lagged: Vec<Vec<f64>> = (0..8).map(|d| smooth[d..d + rows].to_vec()).collect();
    let y: Vec<f64> = (0..rows)
        .map(|r| genes[0][r] - 0.5 * genes[3][r] + smooth[r])
        .collect();
    let mut group = c.benchmark_group("least_squares");
    group.throughput(Throughput::Elements(rows as u64));
    for (name, cols) in [
        ("24000_rows_8_genes", &genes),
        ("24000_rows_8_collinear_genes", &lagged),
    ] {
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        group.bench_function(name, |b| {
            b.iter(|| black_box(mggp::least_squares(&refs, &y)))
        });
    }
    group.finish();

    // The same, in the thread's on-CPU time (least squares is sequential; on a shared
    // machine wall-clock time mostly measures waiting for a core), at every level of
    // linalg's kernels the CPU supports (the same bits at each).
    if benches::thread_cpu_time().is_none() {
        return;
    }
    let mut group = c.benchmark_group("least_squares_cpu");
    group.throughput(Throughput::Elements(rows as u64));
    for (name, cols) in [
        ("24000_rows_8_genes", &genes),
        ("24000_rows_8_collinear_genes", &lagged),
    ] {
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        for level in linalg::SimdLevel::supported() {
            group.bench_function(format!("{name}/{level}"), |b| {
                b.iter_custom(|iters| {
                    linalg::with_simd_level(level, || {
                        let start = benches::thread_cpu_time().expect("checked above");
                        for _ in 0..iters {
                            black_box(mggp::least_squares(&refs, &y));
                        }
                        benches::thread_cpu_time().expect("checked above") - start
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = bench
}
criterion_main!(benches);
