//! Benchmarks of `mggp::narx::frols`: a degree-3 FROLS fit of the crane's two outputs on the
//! paper's simulation training plan (`crane_model::paper::simulation_plan(1)`, its 12 training
//! runs × 2000 samples), coupled, over 13 regressors: `u(k−1..k−5)`, `x(k−1..k−3)`,
//! `alpha(k−1..k−3)`, `m` and `1/l` (the preset's `g` and `ts` are the same in every run, so
//! they would only add candidates dependent on the constant): 560 candidate terms with the
//! constant, 30 terms selected per output (`StopCriterion::TermCap`).
//!
//! `frols_cpu/fit_two_outputs_preset_constants` is the same with all four of the preset's
//! constants (`ts = 0.1` here; 15 regressors, 816 candidates).
//!
//! `frols_cpu/fit_two_outputs` is the whole fit (both outputs, final least squares; the two
//! outputs run on rayon) timed by the on-CPU time of every thread of the process, i.e. the
//! time it takes on one core; `frols/fit_two_outputs_wall` is the same by wall clock. `Throughput::Elements` = candidate terms × rows × selected terms of
//! every output fitted (the multiply-adds of the selection's dot products).
//!
//! Run with `cargo bench -p benches --bench frols`; with `FROLS_POLISH=1` the setup also
//! polishes the 30-term models by the joint horizon LM and prints their test accuracy.

use std::hint::black_box;
use std::time::Duration;

use crane_model::Role;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mggp::narx::frols::{FrolsConfig, StopCriterion, TermScore, fit_frols};
use mggp::narx::{Channel, Coupling, HorizonConfig, NarxRun, NarxSpec, RunConstant};
use nlls::LevenbergMarquardt;

const TERMS: usize = 30;

/// The coupled simulation terminal set without the run-invariant constants.
fn spec() -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", 1..=5)],
        vec![Channel::new("x", 1..=3), Channel::new("alpha", 1..=3)],
        vec![RunConstant::new("m"), RunConstant::new("1/l")],
        Coupling::Coupled,
    )
    .unwrap()
}

/// The training or test runs of the paper's simulation plan (seed 1).
fn plan_runs(role: Role) -> Vec<NarxRun> {
    crane_model::paper::simulation_plan(1)
        .entries
        .into_iter()
        .filter(|e| e.role == role)
        .map(|e| NarxRun {
            name: e.run.name,
            inputs: vec![e.run.u],
            outputs: vec![e.run.x, e.run.alpha],
            constants: vec![e.run.m, 1.0 / e.run.l],
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let spec = spec();
    let runs = plan_runs(Role::Train);
    // Degree 3 with the constant, the defaults.
    let config = FrolsConfig {
        max_terms: TERMS,
        criterion: StopCriterion::TermCap,
        ..FrolsConfig::default()
    }
    .validate()
    .unwrap();
    let fit = fit_frols(&spec, &runs, &config).unwrap();
    let out = &fit.outputs()[0];
    let rows = out.rows() as u64;
    let candidates = out.candidates() as u64;
    eprintln!(
        "frols bench: {} runs, {rows} rows, {candidates} candidates, {} and {} terms selected",
        runs.len(),
        fit.outputs()[0].path().len(),
        fit.outputs()[1].path().len()
    );
    let per_output = candidates * rows * TERMS as u64;
    // Not timed: how well these models predict the plan's test runs (mean Theil over runs),
    // for the 30-term path and for the default criterion (AIC).
    let test = plan_runs(Role::Test);
    let aic = FrolsConfig::default().validate().unwrap();
    let mut models = vec![
        ("30 terms".to_string(), fit.clone()),
        ("AIC".to_string(), fit_frols(&spec, &runs, &aic).unwrap()),
    ];
    // With FROLS_POLISH=1 also the 30-term models polished by the joint horizon LM (P = 20,
    // every start): slow, so off by default.
    if std::env::var_os("FROLS_POLISH").is_some() {
        let t = std::time::Instant::now();
        let (polished, reports) = fit
            .polish(
                &runs,
                &HorizonConfig::default(),
                &LevenbergMarquardt::default(),
            )
            .unwrap();
        eprintln!(
            "frols polish: {:.1} s wall, horizon cost {:.3e} -> {:.3e}",
            t.elapsed().as_secs_f64(),
            reports[0].initial_cost,
            reports[0].final_cost
        );
        models.push(("30 terms polished".to_string(), polished));
    }
    for (name, model) in &models {
        let p = model.predictor().unwrap();
        let kept: Vec<usize> = model.outputs().iter().map(|o| o.terms().len()).collect();
        for h in [10, 20] {
            let m = p.k_step_metrics(&test, h).unwrap();
            let theil: Vec<f64> = m
                .iter()
                .map(|per_run| per_run.iter().map(|r| r.theil).sum::<f64>() / per_run.len() as f64)
                .collect();
            eprintln!(
                "frols {name} ({kept:?} terms): {} test runs, h = {h}: mean Theil x {:.5}, alpha {:.5}",
                test.len(),
                theil[0],
                theil[1]
            );
        }
    }

    let mut g = c.benchmark_group("frols_cpu");
    g.throughput(Throughput::Elements(2 * per_output));
    bench_cpu(&mut g, "fit_two_outputs", || {
        fit_frols(black_box(&spec), &runs, &config).unwrap()
    });
    // The preset's full constant set (m, g, 1/l, ts): 15 regressors, 816 candidates, of which
    // every multiple of g or ts by the others' monomials is dependent.
    let full_spec = NarxSpec::new(
        spec.inputs().to_vec(),
        spec.outputs().to_vec(),
        ["m", "g", "1/l", "ts"]
            .into_iter()
            .map(RunConstant::new)
            .collect(),
        Coupling::Coupled,
    )
    .unwrap();
    let full_runs: Vec<NarxRun> = runs
        .iter()
        .map(|r| NarxRun {
            constants: vec![r.constants[0], 9.81, r.constants[1], 0.1],
            ..r.clone()
        })
        .collect();
    let full = fit_frols(&full_spec, &full_runs, &config).unwrap();
    let full_elements = 2 * full.outputs()[0].candidates() as u64 * rows * TERMS as u64;
    eprintln!(
        "frols bench, preset constants: {} candidates, {} and {} dependent at the end",
        full.outputs()[0].candidates(),
        full.outputs()[0].dependent(),
        full.outputs()[1].dependent()
    );
    g.throughput(Throughput::Elements(full_elements));
    bench_cpu(&mut g, "fit_two_outputs_preset_constants", || {
        fit_frols(black_box(&full_spec), &full_runs, &config).unwrap()
    });
    g.finish();

    let mut g = c.benchmark_group("frols");
    g.throughput(Throughput::Elements(2 * per_output));
    g.bench_function("fit_two_outputs_wall", |b| {
        b.iter(|| black_box(fit_frols(black_box(&spec), &runs, &config).unwrap()))
    });
    g.finish();
}

/// Selection by simulation error (`TermScore::SimulationError`, SEMP's forward selection) on
/// the Cascaded Tanks estimation record (`fixtures/cascaded-tanks`, 1,024 samples): lags
/// `u(k-1..6)`, `y(k-1..3)`, degree 3, 220 candidates, a path of 30 terms, on-CPU time (every
/// thread of the process) and wall time. `Throughput::Elements` = the rows of all free runs
/// the selection simulates (Σ over steps of the active candidates × rows), so the figure is
/// per simulated row.
/// The Cascaded Tanks fixture's estimation (`test = false`) or test record as a run.
fn tanks_run(test: bool) -> NarxRun {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fixtures/cascaded-tanks/dataBenchmark.csv"
    );
    let text = std::fs::read_to_string(path).expect("the Cascaded Tanks fixture");
    let (mut u, mut y) = (Vec::new(), Vec::new());
    let (cu, cy) = if test { (1, 3) } else { (0, 2) };
    for line in text.lines().skip(1).filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.trim_end().split(',').collect();
        u.push(f[cu].parse::<f64>().expect("u is a number"));
        y.push(f[cy].parse::<f64>().expect("y is a number"));
    }
    NarxRun {
        name: if test { "test" } else { "est" }.into(),
        inputs: vec![u],
        outputs: vec![y],
        constants: vec![],
    }
}

/// Lags `u(k-1..6)`, `y(k-1..3)` of the Cascaded Tanks benches.
fn tanks_spec() -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", 1..=6)],
        vec![Channel::new("y", 1..=3)],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap()
}

fn frols_simulation(c: &mut Criterion) {
    let spec = tanks_spec();
    let runs = vec![tanks_run(false)];
    // Degree 3 with the constant, the defaults.
    let config = FrolsConfig {
        max_terms: TERMS,
        criterion: StopCriterion::TermCap,
        score: TermScore::SimulationError,
        ..FrolsConfig::default()
    }
    .validate()
    .unwrap();
    let fit = fit_frols(&spec, &runs, &config).unwrap();
    let out = &fit.outputs()[0];
    let steps = out.path().len() as u64;
    let candidates = out.candidates() as u64;
    // Step s scores the candidates not yet chosen (none is dependent on this record).
    let simulated: u64 = (0..steps).map(|s| candidates - s).sum::<u64>() * out.rows() as u64;
    eprintln!(
        "frols simulation bench: {} rows, {candidates} candidates, {steps} steps, {} dependent",
        out.rows(),
        out.dependent()
    );
    let mut g = c.benchmark_group("frols_simulation");
    g.throughput(Throughput::Elements(simulated));
    bench_cpu(&mut g, "cascaded_tanks_220x30_cpu", || {
        fit_frols(black_box(&spec), &runs, &config).unwrap()
    });
    g.bench_function("cascaded_tanks_220x30_wall", |b| {
        b.iter(|| black_box(fit_frols(black_box(&spec), &runs, &config).unwrap()))
    });
    g.finish();
}

/// The FROLS candidate of the identification pipeline (`IdentifyConfig::frols_candidate`),
/// what it adds to a fit: the degree-3 FROLS model of coupled sway (AIC over at most 30 terms)
/// and its polish as the crane presets polish the front (P = 20 on every start, 20 Nielsen
/// LM iterations, exact sensitivities, the linear position model as partner), on-CPU time;
/// and the same for one hybrid (`IdentifyConfig::frols_hybrids`: the FROLS terms with 8
/// evolved genes). `Throughput::Elements` = training rows.
fn frols_candidate(c: &mut Criterion) {
    use mggp::narx::frols::fit_frols_output;
    use mggp::narx::identify::linear_model;
    use mggp::narx::{HorizonFitness, StartSelection};
    let spec = spec();
    let runs = plan_runs(Role::Train);
    let config = FrolsConfig::default().validate().unwrap();
    let partner = linear_model(&spec, &runs, 0).unwrap();
    let horizon = HorizonConfig {
        horizon: 20,
        starts: StartSelection::All,
        ..HorizonConfig::default()
    };
    let polish = HorizonFitness::new(&spec, &runs, 1, horizon)
        .with_solver(LevenbergMarquardt::nielsen_v1().with_max_iterations(20))
        .with_partners(vec![(0, partner)]);
    let once = || {
        let fitted = fit_frols_output(&spec, &runs, 1, &config).unwrap();
        polish.score(fitted.model(), 0.0)
    };
    let (cost, model) = once();
    eprintln!(
        "frols candidate: {} genes, horizon MSE after the polish {cost:.4e}",
        model.genes().len()
    );
    let rows: u64 = runs.iter().map(|r| (r.len() - spec.max_lag()) as u64).sum();
    let mut g = c.benchmark_group("frols_candidate");
    g.throughput(Throughput::Elements(rows));
    bench_cpu(&mut g, "sway_fit_and_polish_cpu", once);
    // The hybrid (`IdentifyConfig::frols_hybrids`): the same FROLS terms with the 8 genes of
    // the evolved coupled sway member the paper-budget run fused them with (seed 1,
    // `docs/bench-records/2026-12-17-frols-hybrid.md`; `ts` dropped with the bench's run
    // constants), least squares on all 38, then the same polish.
    let names = spec.regressors(1).names().to_vec();
    let ps =
        gp_core::PrimitiveSet::new(names).with_functions(&gp_core::PrimitiveSet::PAPER_FUNCTIONS);
    let evolved: Vec<gp_core::Tree> = [
        "1/l * alpha(k-1)",
        "1/l * alpha(k-2)",
        "1/l * u(k-1)",
        "1/l * (x(k-1) - x(k-2) - (x(k-2) - x(k-3)))",
        "alpha(k-3)",
        "u(k-1) * alpha(k-1) * u(k-1) * aq(alpha(k-2) * alpha(k-3), aq(x(k-3) + u(k-1), u(k-1))) - x(k-2)",
        "x(k-2) - x(k-3)",
        "alpha(k-1)",
    ]
    .iter()
    .map(|t| gp_core::text::parse_infix(t, &ps).unwrap())
    .collect();
    let reg = mggp::narx::Regressors::build(&spec, 1, &runs).unwrap();
    let cols = reg.column_refs();
    let frols_model = fit_frols_output(&spec, &runs, 1, &config)
        .unwrap()
        .model()
        .clone();
    let evolved = mggp::Model::new(evolved, 0.0, vec![1.0; 8]);
    let hybrid = || {
        let model = mggp::narx::identify::hybrid_model(&frols_model, &evolved, &cols, reg.target());
        polish.score(&model, 0.0)
    };
    let (hcost, hmodel) = hybrid();
    eprintln!(
        "frols hybrid: {} genes, horizon MSE after the polish {hcost:.4e}",
        hmodel.genes().len()
    );
    bench_cpu(&mut g, "sway_hybrid_build_and_polish_cpu", hybrid);
    g.finish();
}

/// Benchmarks `f` by the on-CPU time of the whole process ([`process_cpu_time`]); skipped
/// where that clock does not exist.
fn bench_cpu<R>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    mut f: impl FnMut() -> R,
) {
    if process_cpu_time().is_none() {
        return;
    }
    g.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let start = process_cpu_time().expect("checked above");
            for _ in 0..iters {
                black_box(f());
            }
            process_cpu_time().expect("checked above") - start
        })
    });
}

/// On-CPU time of the whole process: the first field of every thread's
/// `/proc/self/task/*/schedstat`, summed (ns), so work done on rayon's workers counts too;
/// `None` where those files do not exist (non-Linux).
fn process_cpu_time() -> Option<Duration> {
    let mut ns = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let path = task.ok()?.path().join("schedstat");
        let text = std::fs::read_to_string(path).ok()?;
        ns += text.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(Duration::from_nanos(ns))
}

/// The free run of a median ensemble (`mggp::narx::Ensemble`) of the 15 simulation-error
/// FROLS models over the lag grid `u(k-1..2..6)` × `y(k-1..1..3)` (AIC, not polished) on the
/// Cascaded Tanks test record, against the free run of one of them alone.
/// `Throughput::Elements` = simulated rows of all members (members × rows), so the figure is
/// per member row.
fn ensemble_simulation(c: &mut Criterion) {
    use mggp::narx::{Ensemble, LagGrid, Predictor, embed_model};
    let spec = tanks_spec();
    let train = vec![tanks_run(false)];
    let test = tanks_run(true);
    let config = FrolsConfig {
        score: TermScore::SimulationError,
        ..FrolsConfig::default()
    }
    .validate()
    .unwrap();
    let members = LagGrid::new(vec![("u".into(), 2..=6), ("y".into(), 1..=3)])
        .specs(&spec)
        .unwrap();
    let models: Vec<_> = members
        .iter()
        .map(|m| {
            let fit = fit_frols(m, &train, &config).unwrap();
            embed_model(m, &spec, 0, fit.outputs()[0].model()).unwrap()
        })
        .collect();
    let predictors: Vec<_> = models
        .iter()
        .map(|m| Predictor::single(&spec, 0, m).unwrap())
        .collect();
    let single = predictors[predictors.len() - 1].clone();
    let ensemble = Ensemble::new(predictors).unwrap();
    let rows = (test.len() - spec.max_lag()) as u64;
    let mut g = c.benchmark_group("ensemble_simulation");
    g.throughput(Throughput::Elements(rows * members.len() as u64));
    g.bench_function("cascaded_tanks_15_members", |b| {
        b.iter(|| black_box(ensemble.simulate(black_box(&test)).unwrap()))
    });
    g.throughput(Throughput::Elements(rows));
    g.bench_function("cascaded_tanks_one_member", |b| {
        b.iter(|| black_box(single.simulate(black_box(&test)).unwrap()))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = benches::config().sample_size(10);
    targets = bench, frols_candidate, frols_simulation, ensemble_simulation
}
criterion_main!(benches);
