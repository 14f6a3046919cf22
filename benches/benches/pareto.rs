//! Benchmarks of `pareto`: non-dominated sorting + crowding distance ([`pareto::rank_and_crowding`])
//! for N = 400 (the GP's 200 parents + 200 children), 1e4 and 1e5 points, M = 2 and 3
//! objectives, uniform random in the unit cube; plus the GP-shaped case (continuous error,
//! integer complexity, many ties) and sort-only / crowding-only splits at M = 2, N = 1e5.
//! Throughput is in points.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use pareto::{SortAlgorithm, crowding_distance, non_dominated_sort_with, rank_and_crowding};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn uniform(n: usize, m: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| (0..m).map(|_| rng.random::<f64>()).collect())
        .collect()
}

fn rank_and_crowd(c: &mut Criterion) {
    let mut group = c.benchmark_group("pareto_rank_and_crowding");
    for m in [2usize, 3] {
        for n in [400usize, 10_000, 100_000] {
            if n >= 100_000 {
                group.sample_size(10);
            }
            let objs = uniform(n, m, 42);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new(format!("m{m}"), n), &objs, |b, objs| {
                b.iter(|| rank_and_crowding(black_box(objs)))
            });
        }
        group.sample_size(30);
    }
    group.finish();
}

fn gp_shaped(c: &mut Criterion) {
    // (horizon error, complexity): the mggp use, 200 + 200 individuals.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let objs: Vec<[f64; 2]> = (0..400)
        .map(|_| [rng.random::<f64>(), f64::from(rng.random_range(3..120u32))])
        .collect();
    let mut group = c.benchmark_group("pareto_gp_shaped");
    group.throughput(Throughput::Elements(400));
    group.bench_function("rank_and_crowding_400", |b| {
        b.iter(|| rank_and_crowding(black_box(&objs)))
    });
    group.finish();
}

fn split_m2(c: &mut Criterion) {
    let n = 100_000;
    let objs = uniform(n, 2, 42);
    let fronts = non_dominated_sort_with(&objs, SortAlgorithm::Sweep);
    let mut group = c.benchmark_group("pareto_split_m2_100000");
    group.sample_size(10);
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("sort_only", |b| {
        b.iter(|| non_dominated_sort_with(black_box(&objs), SortAlgorithm::Sweep))
    });
    group.bench_function("crowding_only", |b| {
        b.iter(|| {
            fronts
                .iter()
                .map(|f| crowding_distance(black_box(&objs), f).len())
                .sum::<usize>()
        })
    });
    group.finish();
}

fn ens_vs_deb(c: &mut Criterion) {
    // Deb's O(M N²) sort against ENS-BS where both are affordable.
    let objs = uniform(2_000, 3, 3);
    let mut group = c.benchmark_group("pareto_sort_m3_2000");
    group.throughput(Throughput::Elements(2_000));
    group.bench_function("ens_bs", |b| {
        b.iter(|| non_dominated_sort_with(black_box(&objs), SortAlgorithm::EnsBs))
    });
    group.sample_size(10);
    group.bench_function("deb", |b| {
        b.iter(|| non_dominated_sort_with(black_box(&objs), SortAlgorithm::Deb))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = rank_and_crowd, gp_shaped, split_m2, ens_vs_deb
}
criterion_main!(benches);
