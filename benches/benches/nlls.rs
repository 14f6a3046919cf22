//! Benchmarks of `nlls`: one Levenberg–Marquardt solve of a 1000-residual, 9-parameter
//! curve fit (three damped cosines) with a finite-difference Jacobian, and the NIST StRD set.
//!
//! - `nlls/solve_fd_1000x9`: the whole solve with `LevenbergMarquardt::default()`
//!   (trust region, adaptive differences), residual evaluations included;
//!   `nlls/solve_fd_1000x9_nielsen_v1` the same with the previous default.
//! - `nlls/residual_1000`: one residual evaluation, for the share of the solve it explains.
//! - `nlls/solver_overhead_1000x9`: the same solve against a *replay* of the residual
//!   vectors the real solve computed (the solver is deterministic, so it takes the same
//!   path, bit for bit); each evaluation is then a 1000-number copy, and the time is the
//!   solver's own work (QR of J, damped steps, bookkeeping). Divide by the iteration count
//!   printed at start-up for the overhead per iteration.
//!
//! - `nlls_nist/default` and `nlls_nist/nielsen_v1`: the 27 NIST StRD problems from both
//!   certified starts (54 solves) with `LevenbergMarquardt::default()` (trust region,
//!   adaptive differences) and with the previous default; throughput in residual
//!   evaluations (counted once at start-up and printed with the digits reached), time on
//!   the bench thread's CPU clock where available (the machine is shared).
//!
//! - `nlls_tall/nielsen_480000x40`: a solve with `Method::Nielsen` of a tall, mildly nonlinear
//!   problem with an analytic Jacobian (`r = Ap − b + 0.1·sin(Ap)`, 480,000 residuals, 40
//!   parameters: the size of a 39-term model's horizon polish on the crane plan), where the
//!   QR of each Jacobian is the cost; throughput in Jacobian rows factored (rows × Jacobians),
//!   wall time on all threads (the blocked factorisation is parallel).
//!
//! Run with `cargo bench -p benches --bench nlls`.

use std::hint::black_box;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nlls::{LeastSquaresProblem, LevenbergMarquardt, Parallelism};

// The NIST problems, their fixture loader and models are the integration tests' (one copy);
// its #[test] functions are not compiled here.
#[allow(dead_code)]
#[path = "../../crates/nlls/tests/it/nist.rs"]
mod nist;

const M: usize = 1000;
const TRUTH: [f64; 9] = [1.0, 0.3, 2.0, 0.5, 0.1, 5.0, 0.25, 0.05, 11.0];
const START: [f64; 9] = [0.8, 0.4, 2.1, 0.6, 0.12, 4.9, 0.2, 0.06, 11.1];

/// y(t) = Σₖ aₖ·exp(−bₖ·t)·cos(ωₖ·t), p = [a₀, b₀, ω₀, a₁, …].
fn model(p: &[f64], t: f64) -> f64 {
    p.chunks_exact(3)
        .map(|c| c[0] * (-c[1] * t).exp() * (c[2] * t).cos())
        .sum()
}

struct Fit {
    t: Vec<f64>,
    y: Vec<f64>,
}

impl Fit {
    fn new() -> Self {
        let t: Vec<f64> = (0..M).map(|i| i as f64 * 0.01).collect();
        // Deterministic "noise" so the optimum is not an exact zero.
        let y = t
            .iter()
            .enumerate()
            .map(|(i, &t)| model(&TRUTH, t) + 1e-3 * ((i * 7919 % 1000) as f64 / 500.0 - 1.0))
            .collect();
        Self { t, y }
    }
}

impl LeastSquaresProblem for Fit {
    fn num_params(&self) -> usize {
        9
    }
    fn num_residuals(&self) -> usize {
        M
    }
    fn residuals(&self, p: &[f64], out: &mut [f64]) {
        for ((o, &t), y) in out.iter_mut().zip(&self.t).zip(&self.y) {
            *o = model(p, t) - y;
        }
    }
}

/// Records every residual vector the solver asks for, in call order.
struct Recorder<'a> {
    inner: &'a Fit,
    calls: Mutex<Vec<Vec<f64>>>,
}

impl LeastSquaresProblem for Recorder<'_> {
    fn num_params(&self) -> usize {
        9
    }
    fn num_residuals(&self) -> usize {
        M
    }
    fn residuals(&self, p: &[f64], out: &mut [f64]) {
        self.inner.residuals(p, out);
        self.calls.lock().unwrap().push(out.to_vec());
    }
}

/// Plays the recorded residual vectors back by call index (a copy per evaluation).
struct Replay {
    calls: Vec<Vec<f64>>,
    next: AtomicUsize,
}

impl LeastSquaresProblem for Replay {
    fn num_params(&self) -> usize {
        9
    }
    fn num_residuals(&self) -> usize {
        M
    }
    fn residuals(&self, _: &[f64], out: &mut [f64]) {
        let i = self.next.fetch_add(1, Ordering::Relaxed);
        out.copy_from_slice(&self.calls[i]);
    }
}

fn bench(c: &mut Criterion) {
    let fit = Fit::new();
    // Sequential columns: the replay needs the call order, and the figure is per core.
    let lm = LevenbergMarquardt::default().with_parallelism(Parallelism::Sequential);

    let recorder = Recorder {
        inner: &fit,
        calls: Mutex::new(Vec::new()),
    };
    let mut p = START;
    let report = lm.minimize(&recorder, &mut p).unwrap();
    let calls = recorder.calls.into_inner().unwrap();
    eprintln!(
        "nlls bench: {:?} after {} iterations, {} Jacobians, {} residual evaluations, cost {:.3e} -> {:.3e}",
        report.termination,
        report.iterations,
        report.jacobian_evaluations,
        report.residual_evaluations,
        report.initial_cost,
        report.final_cost
    );

    let mut group = c.benchmark_group("nlls");
    group.throughput(Throughput::Elements(1));
    group.bench_function("solve_fd_1000x9", |b| {
        b.iter(|| {
            let mut p = START;
            black_box(lm.minimize(&fit, &mut p).unwrap());
            p
        })
    });
    let v1 = LevenbergMarquardt::nielsen_v1().with_parallelism(Parallelism::Sequential);
    let mut p = START;
    let r = v1.minimize(&fit, &mut p).unwrap();
    eprintln!(
        "nlls bench (nielsen_v1): {:?} after {} iterations, {} Jacobians, {} residual evaluations, cost {:.3e} -> {:.3e}",
        r.termination,
        r.iterations,
        r.jacobian_evaluations,
        r.residual_evaluations,
        r.initial_cost,
        r.final_cost
    );
    group.bench_function("solve_fd_1000x9_nielsen_v1", |b| {
        b.iter(|| {
            let mut p = START;
            black_box(v1.minimize(&fit, &mut p).unwrap());
            p
        })
    });
    let mut out = vec![0.0; M];
    group.throughput(Throughput::Elements(M as u64));
    group.bench_function("residual_1000", |b| {
        b.iter(|| fit.residuals(black_box(&START), &mut out))
    });
    let replay = Replay {
        calls,
        next: AtomicUsize::new(0),
    };
    group.throughput(Throughput::Elements(report.iterations as u64));
    group.bench_function("solver_overhead_1000x9", |b| {
        b.iter(|| {
            replay.next.store(0, Ordering::Relaxed);
            let mut p = START;
            let r = lm.minimize(&replay, &mut p).unwrap();
            assert_eq!(r.iterations, report.iterations, "the replay diverged");
            p
        })
    });
    group.finish();
}

/// Solves all 54 (problem, start) pairs; returns the residual evaluations.
fn solve_all(problems: &[nist::Nist], lm: &LevenbergMarquardt) -> usize {
    let mut evaluations = 0;
    for p in problems {
        for start in [&p.start1, &p.start2] {
            let mut b = start.clone();
            let report = lm.minimize(p, &mut b).unwrap();
            evaluations += report.residual_evaluations;
            black_box(&b);
        }
    }
    evaluations
}

fn bench_nist(c: &mut Criterion) {
    let problems = nist::problems();
    let solvers = [
        (
            "default",
            LevenbergMarquardt::default().with_parallelism(Parallelism::Sequential),
        ),
        (
            "nielsen_v1",
            LevenbergMarquardt::nielsen_v1().with_parallelism(Parallelism::Sequential),
        ),
    ];
    let mut group = c.benchmark_group("nlls_nist");
    for (name, lm) in &solvers {
        let (mut ok1, mut ok2) = (0, 0);
        for p in &problems {
            ok1 += usize::from(nist::solve(p, &p.start1, lm).0 >= 6.0);
            ok2 += usize::from(nist::solve(p, &p.start2, lm).0 >= 6.0);
        }
        let evaluations = solve_all(&problems, lm);
        eprintln!(
            "nlls_nist/{name}: 54 solves, {evaluations} residual evaluations, >= 6 digits on {ok1}/27 (start 1) and {ok2}/27 (start 2)"
        );
        group.throughput(Throughput::Elements(evaluations as u64));
        group.bench_function(*name, |b| {
            if benches::thread_cpu_time().is_some() {
                b.iter_custom(|iters| {
                    let start = benches::thread_cpu_time().expect("checked above");
                    for _ in 0..iters {
                        black_box(solve_all(&problems, lm));
                    }
                    benches::thread_cpu_time().expect("checked above") - start
                })
            } else {
                b.iter(|| solve_all(&problems, lm))
            }
        });
    }
    group.finish();
}

/// `r = A·p − b + 0.1·sin(A·p)` with a fixed pseudo-random `A` (column-major) and `b`.
struct Tall {
    m: usize,
    n: usize,
    a: Vec<f64>,
    b: Vec<f64>,
}

impl Tall {
    fn new(m: usize, n: usize) -> Self {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let a: Vec<f64> = (0..m * n).map(|_| rng.random_range(-0.5..0.5)).collect();
        let b: Vec<f64> = (0..m).map(|_| rng.random_range(-0.5..0.5)).collect();
        Self { m, n, a, b }
    }

    fn ap(&self, p: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.m];
        for (j, &pj) in p.iter().enumerate() {
            for (o, a) in out.iter_mut().zip(&self.a[j * self.m..(j + 1) * self.m]) {
                *o += a * pj;
            }
        }
        out
    }
}

impl LeastSquaresProblem for Tall {
    fn num_params(&self) -> usize {
        self.n
    }
    fn num_residuals(&self) -> usize {
        self.m
    }
    fn residuals(&self, p: &[f64], out: &mut [f64]) {
        for ((o, v), b) in out.iter_mut().zip(self.ap(p)).zip(&self.b) {
            *o = v - b + 0.1 * v.sin();
        }
    }
    fn jacobian(&self, p: &[f64], jac: &mut [f64]) -> bool {
        let d: Vec<f64> = self.ap(p).iter().map(|v| 1.0 + 0.1 * v.cos()).collect();
        for (col, a) in jac
            .chunks_exact_mut(self.m)
            .zip(self.a.chunks_exact(self.m))
        {
            for ((j, a), d) in col.iter_mut().zip(a).zip(&d) {
                *j = a * d;
            }
        }
        true
    }
}

fn bench_tall(c: &mut Criterion) {
    let (m, n) = (480_000, 40);
    let problem = Tall::new(m, n);
    let lm = LevenbergMarquardt::default()
        .with_method(nlls::Method::Nielsen)
        .with_max_iterations(4);
    let start = vec![1.0; n];
    let mut p = start.clone();
    let report = lm.minimize(&problem, &mut p).unwrap();
    eprintln!(
        "nlls tall bench: {:?} after {} iterations, {} Jacobians, cost {:.6e} -> {:.6e}",
        report.termination,
        report.iterations,
        report.jacobian_evaluations,
        report.initial_cost,
        report.final_cost
    );
    let mut group = c.benchmark_group("nlls_tall");
    group.sample_size(10);
    group.throughput(Throughput::Elements(
        (m * report.jacobian_evaluations) as u64,
    ));
    group.bench_function("nielsen_480000x40", |b| {
        b.iter(|| {
            let mut p = start.clone();
            black_box(lm.minimize(&problem, &mut p).unwrap());
            p
        })
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = benches::config();
    targets = bench, bench_nist, bench_tall
}
criterion_main!(benches);
