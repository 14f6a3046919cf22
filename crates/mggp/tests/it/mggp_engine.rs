//! Engine behaviour: determinism across thread counts, cache accounting, observation,
//! cancellation, pluggable fitness, typed errors and serialisation.

use std::ops::ControlFlow;
use std::sync::atomic::{AtomicBool, Ordering};

use gp_core::{PrimitiveSet, Symbol};
use mggp::{
    Candidate, Control, Dataset, Evaluation, Fitness, MggpConfig, MggpError, MggpResult,
    OneStepMse, run, symbolic_regression,
};

use crate::mggp_util::{Problem, with_data};

fn problem() -> Problem {
    // A target the function set cannot express exactly, so the front stays busy.
    Problem::new(2, 100, -2.0, 2.0, |x| {
        (x[0] * 1.3).sin() + x[0] * x[1] - 0.5 * x[1]
    })
}

fn small(seed: u64) -> MggpConfig {
    MggpConfig {
        population_size: 60,
        generations: 12,
        seed,
        ..MggpConfig::default()
    }
}

fn fingerprint(r: &MggpResult) -> Vec<(u64, usize, Vec<u64>)> {
    r.front
        .iter()
        .map(|m| {
            let params = m.model.parameters().iter().map(|p| p.to_bits()).collect();
            (m.error.to_bits(), m.complexity, params)
        })
        .collect()
}

/// Runs `config` on rayon pools of 1, 2 and 8 threads, checks that the fronts (bit for bit,
/// and as JSON) and the counts are the same, and returns the front's fingerprint.
fn same_run_at_one_two_and_eight_threads(
    p: &Problem,
    config: &mggp::CheckedConfig,
) -> Vec<(u64, usize, Vec<u64>)> {
    let runs: Vec<MggpResult> = [1, 2, 8]
        .iter()
        .map(|&t| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap();
            pool.install(|| with_data(p, |d| symbolic_regression(config, &p.ps, d)).unwrap())
        })
        .collect();
    let first = fingerprint(&runs[0]);
    assert!(!first.is_empty());
    for r in &runs[1..] {
        assert_eq!(fingerprint(r), first);
        assert_eq!(r.counts, runs[0].counts);
        let json = |r: &MggpResult| serde_json::to_string(&r.front).unwrap();
        assert_eq!(json(r), json(&runs[0]));
    }
    first
}

#[test]
fn same_front_at_one_two_and_eight_threads() {
    let p = problem();
    let first = same_run_at_one_two_and_eight_threads(&p, &small(42).validate().unwrap());
    // A different seed gives a different run.
    let other = small(43).validate().unwrap();
    let r = with_data(&p, |d| symbolic_regression(&other, &p.ps, d)).unwrap();
    assert_ne!(fingerprint(&r), first);
}

#[test]
fn front_errors_match_recomputed_predictions() {
    // Checks the gene cache end to end: each front model's reported one-step MSE must be the
    // MSE of its own predictions, computed afresh from the genes.
    let p = problem();
    let config = small(5).validate().unwrap();
    let result = with_data(&p, |d| symbolic_regression(&config, &p.ps, d)).unwrap();
    let mut last_error = f64::INFINITY;
    for m in &result.front {
        let yhat = m.model.predict(&p.refs());
        let mse = p
            .target
            .iter()
            .zip(&yhat)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            / p.target.len() as f64;
        assert!(
            (mse - m.error).abs() <= 1e-9 * (1.0 + m.error),
            "{mse} vs {}",
            m.error
        );
        assert_eq!(m.complexity, m.model.complexity());
        assert!(m.model.genes().len() <= 8);
        // Sorted by complexity, so errors strictly fall along the front.
        assert!(m.error < last_error);
        last_error = m.error;
    }
    let c = result.counts;
    assert!(c.cache_hits > 0 && c.gene_evaluations > 0);
    // Every new individual is either evaluated or reuses an identical one's evaluation.
    assert_eq!(c.individuals + c.reused, 60 * 13);
    assert!(c.individuals > 60);
}

#[test]
fn observer_sees_every_generation_and_can_stop() {
    let p = problem();
    let config = small(1).validate().unwrap();
    let mut seen = Vec::new();
    let mut observer = |s: &mggp::GenerationStats<'_>| {
        assert!(!s.front.is_empty());
        assert!(
            s.front
                .iter()
                .any(|f| f[0].to_bits() == s.best_error.to_bits())
        );
        assert!(s.mean_complexity >= 1.0);
        assert_eq!(s.counts.individuals + s.counts.reused, 60);
        assert_eq!(
            s.total_counts.individuals + s.total_counts.reused,
            60 * (s.generation + 1)
        );
        seen.push(s.generation);
        if s.generation == 4 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    let control = Control {
        cancel: None,
        observer: Some(&mut observer),
    };
    let r = with_data(&p, |d| run(&config, &p.ps, d, &OneStepMse, control)).unwrap();
    assert_eq!(seen, [0, 1, 2, 3, 4]);
    assert!(r.stopped_early);
    assert_eq!(r.generations, 4);
    // The best error never gets worse (elitism).
    let mut best = Vec::new();
    let mut observer = |s: &mggp::GenerationStats<'_>| {
        best.push(s.best_error);
        ControlFlow::Continue(())
    };
    let control = Control {
        cancel: None,
        observer: Some(&mut observer),
    };
    let r = with_data(&p, |d| run(&config, &p.ps, d, &OneStepMse, control)).unwrap();
    assert!(!r.stopped_early);
    assert_eq!(best.len(), 13);
    assert!(best.windows(2).all(|w| w[1] <= w[0]));
}

#[test]
fn cancellation_flag_stops_the_run() {
    let p = problem();
    let config = small(2).validate().unwrap();
    let flag = AtomicBool::new(false);
    let mut observer = |s: &mggp::GenerationStats<'_>| {
        if s.generation == 2 {
            flag.store(true, Ordering::Relaxed);
        }
        ControlFlow::Continue(())
    };
    let control = Control {
        cancel: Some(&flag),
        observer: Some(&mut observer),
    };
    let r = with_data(&p, |d| run(&config, &p.ps, d, &OneStepMse, control)).unwrap();
    assert!(r.stopped_early);
    assert_eq!(r.generations, 2);
    assert!(!r.front.is_empty());
}

/// Mean absolute error of shifted parameters, and NaN for individuals with three or more
/// genes: exercises refined parameters and non-finite objectives.
struct ShiftedMae;

impl Fitness for ShiftedMae {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        if c.genes.len() >= 3 {
            return Evaluation {
                error: f64::NAN,
                ..Evaluation::from_fit(c.fit, 0.0)
            };
        }
        let bias = c.fit.bias + 0.25;
        let n = c.target.len();
        let outputs: Vec<Vec<f64>> = c
            .genes
            .iter()
            .map(|g| gp_core::eval::evaluate(g, c.columns))
            .collect();
        let mae = (0..n)
            .map(|r| {
                let yhat: f64 = bias
                    + c.fit
                        .weights
                        .iter()
                        .zip(&outputs)
                        .map(|(w, g)| w * g[r])
                        .sum::<f64>();
                (c.target[r] - yhat).abs()
            })
            .sum::<f64>()
            / n as f64;
        Evaluation::new(mae, bias, c.fit.weights.clone())
    }
}

#[test]
fn custom_fitness_objectives_and_parameters_are_used() {
    let p = problem();
    let config = small(9).validate().unwrap();
    let r = with_data(&p, |d| {
        run(&config, &p.ps, d, &ShiftedMae, Control::default())
    })
    .unwrap();
    assert!(!r.front.is_empty());
    for m in &r.front {
        assert!(m.error.is_finite());
        assert!(
            m.model.genes().len() < 3,
            "a NaN-error individual reached the front"
        );
        let yhat = m.model.predict(&p.refs());
        let mae = p
            .target
            .iter()
            .zip(&yhat)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / p.target.len() as f64;
        assert!((mae - m.error).abs() < 1e-9, "{mae} vs {}", m.error);
    }
}

/// A fitness that always fails: every individual is worst, and the run still completes.
struct AlwaysInf;

impl Fitness for AlwaysInf {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        Evaluation::new(f64::INFINITY, f64::NAN, vec![f64::NAN; c.genes.len()])
    }
}

#[test]
fn non_finite_fitness_never_panics_nor_leaks_nan() {
    let p = problem();
    let config = MggpConfig {
        generations: 3,
        ..small(3)
    }
    .validate()
    .unwrap();
    let r = with_data(&p, |d| {
        run(&config, &p.ps, d, &AlwaysInf, Control::default())
    })
    .unwrap();
    for m in &r.front {
        assert!(m.error.is_infinite());
        assert!(m.model.parameters().iter().all(|v| v.is_finite()));
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let config = small(0).validate().unwrap();
    let ps = PrimitiveSet::new(["a", "b"]);
    let x = [1.0, 2.0, 3.0];
    let short = [1.0, 2.0];
    let y = [1.0, 2.0, 3.0];
    let go = |cols: &[&[f64]], y: &[f64], ps: &PrimitiveSet| {
        symbolic_regression(
            &config,
            ps,
            Dataset {
                columns: cols,
                target: y,
            },
        )
        .unwrap_err()
    };
    assert!(matches!(go(&[&x], &y, &ps), MggpError::InvalidData { .. }));
    assert!(matches!(
        go(&[&x, &short], &y, &ps),
        MggpError::InvalidData { .. }
    ));
    assert!(matches!(
        go(&[&x, &x], &[1.0, f64::NAN, 0.0], &ps),
        MggpError::InvalidData { .. }
    ));
    assert!(matches!(
        go(&[&x, &x], &[], &ps),
        MggpError::InvalidData { .. }
    ));
    let no_terminals = PrimitiveSet::new(Vec::<String>::new()).with_functions(&[Symbol::Add]);
    assert!(matches!(
        go(&[], &y, &no_terminals),
        MggpError::PrimitiveSet(_)
    ));
    let msg = go(&[&x, &short], &y, &ps).to_string();
    assert!(msg.contains("column 1 has 2 rows"), "{msg}");
}

#[test]
fn result_round_trips_through_json_and_predicts() {
    let p = problem();
    let config = MggpConfig {
        generations: 3,
        ..small(4)
    }
    .validate()
    .unwrap();
    let r = with_data(&p, |d| symbolic_regression(&config, &p.ps, d)).unwrap();
    let back: MggpResult = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
    // serde_json without its `float_roundtrip` feature may parse the last bit differently.
    let close = |u: f64, v: f64| (u - v).abs() <= 1e-14 * (1.0 + u.abs());
    assert_eq!(back.front.len(), r.front.len());
    let x0 = [0.3, -1.1];
    let x1 = [2.0, 0.5];
    for (a, b) in back.front.iter().zip(&r.front) {
        assert!(close(a.error, b.error));
        assert_eq!(a.complexity, b.complexity);
        assert!(
            a.model
                .genes()
                .iter()
                .zip(b.model.genes())
                .all(|(g, h)| g.same_as(h))
        );
        let (pa, pb) = (a.model.predict(&[&x0, &x1]), b.model.predict(&[&x0, &x1]));
        assert!(pa.iter().zip(&pb).all(|(u, v)| close(*u, *v)));
        assert!(!a.model.to_latex(&p.ps).is_empty());
    }
}

/// Counts the candidates it is given, batch by batch.
struct CountingFitness {
    calls: std::sync::Mutex<Vec<usize>>,
}

impl Fitness for CountingFitness {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        Evaluation::from_fit(c.fit, c.fit.mse)
    }

    fn evaluate_batch(&self, candidates: &[Candidate<'_>]) -> Vec<Evaluation> {
        self.calls.lock().unwrap().push(candidates.len());
        candidates.iter().map(|c| self.evaluate(c)).collect()
    }
}

#[test]
fn unchanged_individuals_reuse_their_evaluation() {
    let p = problem();
    // Reproduction only: every offspring is a copy of a parent, so nothing after the
    // initial population needs the fitness.
    let config = MggpConfig {
        high_level_crossover: 0.0,
        mutation: 0.0,
        gene_addition: 0.0,
        gene_deletion: 0.0,
        reproduction: 1.0,
        generations: 3,
        ..small(5)
    }
    .validate()
    .unwrap();
    let fitness = CountingFitness {
        calls: std::sync::Mutex::new(Vec::new()),
    };
    let copies = with_data(&p, |d| run(&config, &p.ps, d, &fitness, Control::default())).unwrap();
    let plain = with_data(&p, |d| symbolic_regression(&config, &p.ps, d)).unwrap();
    // One batch per generation; the first is the whole initial population.
    let calls = fitness.calls.into_inner().unwrap();
    assert_eq!(calls, vec![60, 0, 0, 0]);
    assert_eq!(copies.counts.individuals, 60);
    assert_eq!(copies.counts.reused, 3 * 60);
    // A sequential batch override gives the front of the default parallel batch.
    assert_eq!(fingerprint(&copies), fingerprint(&plain));
}

#[test]
fn seeds_enter_the_initial_population_and_bad_seeds_are_errors() {
    use gp_core::Tree;
    let p = Problem::new(2, 100, -2.0, 2.0, |x| x[0] * x[1] - 0.5 * x[1] + 0.25);
    let config = MggpConfig {
        generations: 0,
        ..small(9)
    }
    .validate()
    .unwrap();
    // Genes x0·x1 and x1: the seed is the exact model.
    let x0 = Tree::leaf(Symbol::Var(0));
    let x1 = Tree::leaf(Symbol::Var(1));
    let product = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul]).unwrap();
    let seed = vec![product.clone(), x1.clone()];
    let seeded = with_data(&p, |d| {
        mggp::run_seeded(
            &config,
            &p.ps,
            d,
            &OneStepMse,
            Control::default(),
            std::slice::from_ref(&seed),
        )
    })
    .unwrap();
    assert!(seeded.best().unwrap().error < 1e-20);
    assert!(
        seeded
            .front
            .iter()
            .any(|m| m.model.genes().len() == 2 && m.model.genes()[0].same_as(&product))
    );
    let c = config.config().clone();
    let err = |seeds: &[Vec<Tree>]| {
        with_data(&p, |d| {
            mggp::run_seeded(&config, &p.ps, d, &OneStepMse, Control::default(), seeds)
        })
        .unwrap_err()
    };
    assert!(matches!(
        err(&[vec![]]),
        MggpError::InvalidSeed { index: 0, .. }
    ));
    let too_many = vec![x0.clone(); c.max_genes + 1];
    assert!(matches!(
        err(&[seed.clone(), too_many]),
        MggpError::InvalidSeed { index: 1, .. }
    ));
    let unknown = vec![Tree::leaf(Symbol::Var(7))];
    assert!(matches!(
        err(&[unknown]),
        MggpError::InvalidSeed { index: 0, .. }
    ));
    let crowd = vec![seed; c.population_size + 1];
    assert!(matches!(err(&crowd), MggpError::InvalidSeed { .. }));
}

/// One-step MSE that also counts, over every candidate it is shown, the genes and the
/// ephemeral constants in them.
#[derive(Default)]
struct CountingConstants {
    genes: std::sync::atomic::AtomicUsize,
    with_constants: std::sync::atomic::AtomicUsize,
    constants: std::sync::atomic::AtomicUsize,
    out_of_range: std::sync::atomic::AtomicUsize,
}

impl Fitness for CountingConstants {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        for g in c.genes {
            let consts: Vec<f64> = g
                .symbols()
                .filter_map(|s| match s {
                    Symbol::Const(v) => Some(v),
                    _ => None,
                })
                .collect();
            self.genes.fetch_add(1, Ordering::Relaxed);
            self.with_constants
                .fetch_add(usize::from(!consts.is_empty()), Ordering::Relaxed);
            self.constants.fetch_add(consts.len(), Ordering::Relaxed);
            self.out_of_range.fetch_add(
                consts.iter().filter(|v| !(-2.0..3.0).contains(*v)).count(),
                Ordering::Relaxed,
            );
        }
        Evaluation::from_fit(c.fit, c.fit.mse)
    }
}

#[test]
fn ephemeral_constants_reach_the_evaluated_genes_and_the_front() {
    // y = (x0 + 1.5)·x1 needs a constant inside a product: with constants in the set the
    // evaluated genes must hold some, and the front is expected to use them.
    let mut p = Problem::new(2, 100, -2.0, 2.0, |x| (x[0] + 1.5) * x[1]);
    p.ps = p.ps.clone().with_constants(gp_core::ConstantSpec {
        weight: 1.0,
        low: -2.0,
        high: 3.0,
    });
    let config = small(7).validate().unwrap();
    let fitness = CountingConstants::default();
    let r = with_data(&p, |d| run(&config, &p.ps, d, &fitness, Control::default())).unwrap();
    let genes = fitness.genes.load(Ordering::Relaxed);
    let with = fitness.with_constants.load(Ordering::Relaxed);
    assert!(genes > 0);
    // 2 variables and the constants at weight 1 each: a third of the terminals are
    // constants, so far more than a tenth of the genes with more than one node hold one.
    assert!(
        with * 10 > genes,
        "{with} of {genes} evaluated genes hold a constant"
    );
    assert_eq!(fitness.out_of_range.load(Ordering::Relaxed), 0);
    let front_constants = r
        .front
        .iter()
        .flat_map(|m| m.model.genes())
        .flat_map(|g| g.symbols())
        .filter(|s| matches!(s, Symbol::Const(_)))
        .count();
    assert!(front_constants > 0, "no constant on the front");
    // The same run without constants sees none.
    let mut q = Problem::new(2, 100, -2.0, 2.0, |x| (x[0] + 1.5) * x[1]);
    q.ps = PrimitiveSet::new(["x0", "x1"]);
    let none = CountingConstants::default();
    with_data(&q, |d| run(&config, &q.ps, d, &none, Control::default())).unwrap();
    assert_eq!(none.constants.load(Ordering::Relaxed), 0);
}

/// `y = 2·sqrt(x + 1.7) − 0.5·x` over `x ∈ [0, 4]` with `+ − × sqrt` and constants: the
/// offset inside the root needs a tuned constant.
fn offset_problem() -> Problem {
    let mut p = Problem::new(1, 120, 0.0, 4.0, |x| 2.0 * (x[0] + 1.7).sqrt() - 0.5 * x[0]);
    p.ps = PrimitiveSet::new(["x0"])
        .with_functions(&[Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Sqrt])
        .with_constants(gp_core::ConstantSpec {
            weight: 1.0,
            low: -1.0,
            high: 1.0,
        });
    p
}

#[test]
fn the_local_search_tunes_constants_and_never_does_worse_than_the_draw() {
    let p = offset_problem();
    let run_with = |iterations: usize, threads: usize| {
        let config = MggpConfig {
            local_search: mggp::LocalSearch {
                iterations,
                max_rows: 64,
            },
            ..small(3)
        }
        .validate()
        .unwrap();
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| with_data(&p, |d| symbolic_regression(&config, &p.ps, d)).unwrap())
    };
    let off = run_with(0, 1);
    let on = run_with(10, 1);
    let best = |r: &MggpResult| r.best().unwrap().error;
    assert!(
        best(&on) < 1e-3 * best(&off),
        "local search {} against none {}",
        best(&on),
        best(&off)
    );
    assert!(best(&on) < 1e-12, "{}", best(&on));
    // Tuned genes are what the population holds: the front's models predict their error.
    for m in &on.front {
        let refs = p.refs();
        let pred = m.model.predict(&refs);
        let mse = pred
            .iter()
            .zip(&p.target)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            / p.target.len() as f64;
        approx::assert_relative_eq!(mse, m.error, max_relative = 1e-6, epsilon = 1e-18);
    }
    // Deterministic at any thread count.
    assert_eq!(fingerprint(&on), fingerprint(&run_with(10, 3)));
}

/// One-step MSE after moving every constant of a candidate to 1.0 (a stand-in for a local
/// search of its own): the engine must take the genes it returns.
struct ConstantsToOne;

impl Fitness for ConstantsToOne {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        let genes: Vec<gp_core::Tree> = c
            .genes
            .iter()
            .map(|g| {
                let mut t = g.clone();
                for (i, s) in g.symbols().enumerate() {
                    if matches!(s, Symbol::Const(_)) {
                        t = t.with_symbol(i, Symbol::Const(1.0));
                    }
                }
                t
            })
            .collect();
        Evaluation {
            genes: Some(genes),
            ..Evaluation::from_fit(c.fit, c.fit.mse)
        }
    }
}

#[test]
fn genes_a_fitness_returns_replace_the_candidates() {
    let p = offset_problem();
    let config = small(5).validate().unwrap();
    let r = with_data(&p, |d| {
        run(&config, &p.ps, d, &ConstantsToOne, Control::default())
    })
    .unwrap();
    let constants: Vec<f64> = r
        .front
        .iter()
        .flat_map(|m| m.model.genes())
        .flat_map(|g| g.symbols())
        .filter_map(|s| match s {
            Symbol::Const(c) => Some(c),
            _ => None,
        })
        .collect();
    assert!(!constants.is_empty(), "the front holds no constant");
    assert!(
        constants.iter().all(|&c| c.to_bits() == 1.0_f64.to_bits()),
        "{constants:?}"
    );
}

/// A record of several gene blocks (9,000 rows) whose third column holds an infinity and a
/// NaN, so genes reading it are dropped by the least squares' restart.
fn long_record() -> (Vec<Vec<f64>>, Vec<f64>) {
    let n = 9000;
    let x0: Vec<f64> = (0..n)
        .map(|i| ((i * 37 % 101) as f64) / 50.0 - 1.0)
        .collect();
    let x1: Vec<f64> = (0..n).map(|i| (i as f64 * 0.013).sin()).collect();
    let mut x2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.007).cos()).collect();
    x2[5000] = f64::INFINITY;
    x2[8100] = f64::NAN;
    let y = x0
        .iter()
        .zip(&x1)
        .map(|(a, b)| a * b + 0.3 * a - b * b * b)
        .collect();
    (vec![x0, x1, x2], y)
}

/// Genes evaluated block by block, the individuals keeping no columns
/// (`gene_column_budget: 0`), give the run the whole-column cache gives, bit for bit: the
/// fronts, their errors and parameters, with and without the coefficient local search.
#[test]
fn block_evaluation_gives_the_runs_of_the_gene_cache() {
    let (cols, y) = long_record();
    let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let data = Dataset {
        columns: &refs,
        target: &y,
    };
    let ps = PrimitiveSet::new(["a", "b", "c"]).with_constants(gp_core::ConstantSpec {
        weight: 0.5,
        low: -1.0,
        high: 1.0,
    });
    for local_search in [0, 3] {
        let config = |budget: usize| MggpConfig {
            population_size: 40,
            generations: 6,
            seed: 5,
            gene_column_budget: budget,
            local_search: mggp::LocalSearch {
                iterations: local_search,
                max_rows: 700,
            },
            ..MggpConfig::default()
        };
        let cached = config(mggp::DEFAULT_GENE_COLUMN_BUDGET).validate().unwrap();
        let blocked = config(0).validate().unwrap();
        assert!(cached.keeps_gene_columns(y.len()) && !blocked.keeps_gene_columns(y.len()));
        let a = symbolic_regression(&cached, &ps, data).unwrap();
        let b = symbolic_regression(&blocked, &ps, data).unwrap();
        assert!(!a.front.is_empty());
        assert_eq!(
            fingerprint(&a),
            fingerprint(&b),
            "local search {local_search}"
        );
        let infix = |r: &MggpResult| -> Vec<String> {
            r.front.iter().map(|m| m.model.to_infix(&ps)).collect()
        };
        assert_eq!(infix(&a), infix(&b));
        // The cache evaluates fewer genes: only those no parent holds.
        assert!(a.counts.node_evaluations < b.counts.node_evaluations);
    }
}

fn islands(count: usize, interval: usize, seed: u64) -> MggpConfig {
    MggpConfig {
        islands: mggp::Islands {
            count,
            interval,
            migrants: 2,
        },
        ..small(seed)
    }
}

#[test]
fn islands_give_the_same_front_at_any_thread_count() {
    let p = problem();
    let first = same_run_at_one_two_and_eight_threads(&p, &islands(3, 4, 42).validate().unwrap());
    // Islands are another search than one population of the same size and seed.
    let one = with_data(&p, |d| {
        symbolic_regression(&small(42).validate().unwrap(), &p.ps, d)
    })
    .unwrap();
    assert_ne!(fingerprint(&one), first);
}

#[test]
fn islands_with_migration_solve_an_exact_problem_and_migration_matters() {
    // x0·x1 − 0.5·x1 is two genes of the paper's function set: every island setting finds it.
    let p = Problem::new(2, 100, -2.0, 2.0, |x| x[0] * x[1] - 0.5 * x[1]);
    let run_with = |interval: usize| {
        let config = MggpConfig {
            generations: 20,
            ..islands(4, interval, 3)
        };
        with_data(&p, |d| {
            symbolic_regression(&config.validate().unwrap(), &p.ps, d)
        })
        .unwrap()
    };
    let migrating = run_with(2);
    assert!(migrating.best().unwrap().error < 1e-20);
    // Without migration the islands never meet, so the run differs.
    let isolated = run_with(0);
    assert_ne!(fingerprint(&isolated), fingerprint(&migrating));
    // The front is non-dominated over all islands together.
    for (a, b) in migrating.front.iter().zip(&migrating.front[1..]) {
        assert!(a.complexity < b.complexity && a.error > b.error);
    }
}

#[test]
fn island_settings_are_checked() {
    let field = |c: MggpConfig| match c.validate().unwrap_err() {
        MggpError::InvalidConfig { field, .. } => field,
        e => panic!("unexpected {e:?}"),
    };
    assert_eq!(field(islands(0, 10, 1)), "islands.count");
    assert_eq!(field(islands(31, 10, 1)), "islands.count"); // 60 / 31 < 2 each
    // Islands of 4 (60 / 15) cannot send 3 and keep them.
    let mut c = islands(15, 10, 1);
    c.islands.migrants = 3;
    assert_eq!(field(c), "islands.migrants");
    // Islands of 2 can send 1.
    let mut c = islands(30, 10, 1);
    assert_eq!(field(c.clone()), "islands.migrants");
    c.islands.migrants = 1;
    assert!(c.validate().is_ok());
}

/// The one-step MSE, with the mean squared residual of each of 10 blocks of rows as cases.
struct RowBlockCases;

impl Fitness for RowBlockCases {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        let outputs: Vec<Vec<f64>> = c
            .genes
            .iter()
            .map(|g| gp_core::eval::evaluate(g, c.columns))
            .collect();
        let n = c.target.len();
        let mut sums = [(0.0f64, 0usize); 10];
        for (k, y) in c.target.iter().enumerate() {
            let yhat = c.fit.bias
                + outputs
                    .iter()
                    .zip(&c.fit.weights)
                    .map(|(o, w)| w * o[k])
                    .sum::<f64>();
            let cell = &mut sums[k * 10 / n];
            cell.0 += (yhat - y) * (yhat - y);
            cell.1 += 1;
        }
        Evaluation {
            cases: sums.iter().map(|(s, c)| s / *c as f64).collect(),
            ..Evaluation::from_fit(c.fit, c.fit.mse)
        }
    }
}

fn run_with_cases(p: &Problem, config: &MggpConfig, threads: usize) -> MggpResult {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let config = config.validate().unwrap();
    pool.install(|| {
        with_data(p, |d| {
            run(&config, &p.ps, d, &RowBlockCases, Control::default())
        })
    })
    .unwrap()
}

#[test]
fn lexicase_runs_are_the_same_at_any_thread_count_and_unused_cases_change_nothing() {
    let p = problem();
    let lex = MggpConfig {
        lexicase: 0.5,
        ..small(42)
    };
    let first = run_with_cases(&p, &lex, 1);
    for t in [2, 8] {
        let r = run_with_cases(&p, &lex, t);
        assert_eq!(fingerprint(&r), fingerprint(&first));
        assert_eq!(r.counts, first.counts);
    }
    // With lexicase off, a fitness's cases change nothing: the same run as without them.
    let off = run_with_cases(&p, &small(42), 2);
    let plain = with_data(&p, |d| {
        symbolic_regression(&small(42).validate().unwrap(), &p.ps, d)
    })
    .unwrap();
    assert_eq!(fingerprint(&off), fingerprint(&plain));
    // And lexicase is another search.
    assert_ne!(fingerprint(&first), fingerprint(&off));
}

#[test]
fn lexicase_selection_solves_an_exact_problem() {
    let p = Problem::new(2, 100, -2.0, 2.0, |x| x[0] * x[1] - 0.5 * x[1]);
    let config = MggpConfig {
        lexicase: 1.0,
        generations: 20,
        ..small(3)
    };
    let r = run_with_cases(&p, &config, 2);
    assert!(r.best().unwrap().error < 1e-20);
    for (a, b) in r.front.iter().zip(&r.front[1..]) {
        assert!(a.complexity < b.complexity && a.error > b.error);
    }
}

#[test]
fn the_lexicase_share_is_checked() {
    for bad in [-0.1, 1.5, f64::NAN, f64::INFINITY] {
        let c = MggpConfig {
            lexicase: bad,
            ..small(1)
        };
        match c.validate().unwrap_err() {
            MggpError::InvalidConfig { field, .. } => assert_eq!(field, "lexicase"),
            e => panic!("unexpected {e:?}"),
        }
    }
}
