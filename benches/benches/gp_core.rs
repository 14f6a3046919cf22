//! Benchmarks of `gp-core` (filled by the gp-core work: evaluation throughput in
//! node-evaluations per second).

use criterion::{Criterion, criterion_group, criterion_main};
use gp_core::{Symbol, Tree};

fn build(c: &mut Criterion) {
    let symbols = [
        Symbol::Var(0),
        Symbol::Var(1),
        Symbol::Aq,
        Symbol::Var(2),
        Symbol::Mul,
    ];
    c.bench_function("tree_from_postfix_5", |b| {
        b.iter(|| Tree::from_postfix(std::hint::black_box(&symbols)))
    });
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = build
}
criterion_main!(benches);
