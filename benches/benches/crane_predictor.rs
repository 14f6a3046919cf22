//! Benchmarks of crane-predictor: the real-time predictor (20-step prediction of the paper's
//! eq. 16 sway model and of a coupled pair), the target being < 10 µs per 20-step prediction;
//! and the identification at the paper's size (population 200, P = 20, the 12 training runs of
//! 2000 samples), as the initial population plus one generation, per candidate scored.

use crane_predictor::{
    Coupling, CraneModel, History, Output, RealtimePredictor, RunConstants, TerminalConfig,
};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gp_core::{Symbol, Tree};
use std::hint::black_box;

/// The paper's eq. 16 (Table 3 weights) over the simulation terminal set.
fn eq16() -> CraneModel {
    use Symbol::*;
    let t = |s: &[Symbol]| Tree::from_postfix(s).unwrap();
    let genes = vec![
        t(&[Var(6)]),
        t(&[Var(10), Var(5), Mul]),
        t(&[Var(10), Var(1), Mul]),
        t(&[Var(5)]),
        t(&[Var(10), Var(2), Mul]),
        t(&[Var(5), Var(5), Mul, Var(0), Mul]),
    ];
    let w = vec![-0.9987, -0.1042, -1.0723e-5, 1.9993, -8.4135e-6, -1.5966e-4];
    CraneModel::new(
        Output::Sway,
        TerminalConfig::simulation().terminals(Output::Sway),
        genes,
        0.0,
        w,
    )
    .unwrap()
}

/// A larger model: 8 genes of 9 nodes each (72 nodes), coupled terminals.
fn big(output: Output) -> CraneModel {
    use Symbol::*;
    let cfg = TerminalConfig::simulation().with_coupling(Coupling::Coupled);
    let genes: Vec<Tree> = (0..8u16)
        .map(|i| {
            Tree::from_postfix(&[
                Var(i % 5),
                Var(5 + i % 6),
                Aq,
                Var(5 + (i + 1) % 6),
                Mul,
                Var(11 + i % 4),
                Var(5),
                Add,
                Sub,
            ])
            .unwrap()
        })
        .collect();
    let w = (0..8).map(|i| 1e-3 * (i as f64 + 1.0)).collect();
    CraneModel::new(output, cfg.terminals(output), genes, 0.0, w).unwrap()
}

fn bench(c: &mut Criterion) {
    let constants = RunConstants {
        mass: 20.0,
        gravity: 9.81,
        rope_length: 1.3,
        sample_time: 0.1,
    };
    let u: Vec<f64> = (0..40).map(|k| (k as f64 * 0.3).sin()).collect();
    let y: Vec<f64> = (0..40).map(|k| 0.01 * (k as f64 * 0.2).cos()).collect();
    let h = History {
        u_past: &u[..10],
        u_future: &u[10..29],
        x_past: &y[..10],
        alpha_past: &y[..10],
    };
    let mut g = c.benchmark_group("realtime");
    g.throughput(Throughput::Elements(20));
    let m = eq16();
    let mut p = RealtimePredictor::new(&[&m], 20, constants).unwrap();
    let mut out = vec![0.0; 20];
    g.bench_function("eq16_sway_20_steps", |b| {
        b.iter(|| {
            p.predict(black_box(&h), &mut out).unwrap();
            black_box(out[19])
        })
    });
    let (bx, ba) = (big(Output::Position), big(Output::Sway));
    let mut p2 = RealtimePredictor::new(&[&bx, &ba], 20, constants).unwrap();
    let mut out2 = vec![0.0; 40];
    g.bench_function("coupled_2x72_nodes_20_steps", |b| {
        b.iter(|| {
            p2.predict(black_box(&h), &mut out2).unwrap();
            black_box(out2[39])
        })
    });
    g.finish();
}

fn identify_bench(c: &mut Criterion) {
    use crane_predictor::IdentifySettings;
    let data = crane_model::paper::SimulationPlan::default()
        .generate(1)
        .expect("the paper plan simulates");
    let train: Vec<crane_model::Run> = data.train().cloned().collect();
    let mut g = c.benchmark_group("identify_paper_size");
    g.sample_size(10);
    for (name, coupling) in [
        ("uncoupled_sway_gen0_plus_1", Coupling::Uncoupled),
        ("coupled_sway_gen0_plus_1", Coupling::Coupled),
    ] {
        let mut s = IdentifySettings::simulation();
        s.identify.mggp.generations = 1;
        s.identify.polish_iterations = 0;
        s.terminals.coupling = coupling;
        // 200 initial individuals and 200 offspring.
        g.throughput(Throughput::Elements(400));
        g.bench_function(name, |b| {
            b.iter(|| {
                let r =
                    crane_predictor::identify(&train, &[], Output::Sway, &s, None).expect("fits");
                black_box(r.chosen().horizon_mse)
            })
        });
    }
    g.finish();
}

fn config() -> Criterion {
    benches::config()
}

criterion_group! { name = benches_group; config = config(); targets = bench, identify_bench }
criterion_main!(benches_group);
