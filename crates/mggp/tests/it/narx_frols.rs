//! FROLS (`mggp::narx::frols`): exact recovery of known polynomial NARX systems, noisy
//! recovery, runs that must not be crossed, dependent candidates, bad input, and properties
//! against brute-force least squares.

use mggp::narx::frols::{
    FrolsConfig, FrolsModel, StopCriterion, TermScore, candidate_monomials, fit_frols,
};
use mggp::narx::{
    Channel, Coupling, HorizonConfig, NarxError, NarxRun, NarxSpec, Regressors, RunConstant,
};
use nlls::LevenbergMarquardt;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn fit(spec: &NarxSpec, runs: &[NarxRun], config: FrolsConfig) -> FrolsModel {
    fit_frols(spec, runs, &config.validate().unwrap()).unwrap()
}

/// The kept terms of `output` with their coefficients must be exactly `want` (any order),
/// each coefficient within `tol`.
fn check(model: &FrolsModel, output: usize, want: &[(&str, f64)], tol: f64) {
    check_with_zeros(model, output, want, &[], tol);
}

/// As [`check`], but the terms `zeros` may be kept too, with coefficients at most `tol`: a
/// greedy path can pick a term early that the later ones make redundant.
fn check_with_zeros(
    model: &FrolsModel,
    output: usize,
    want: &[(&str, f64)],
    zeros: &[&str],
    tol: f64,
) {
    let names = model.spec().regressors(output).names().to_vec();
    let mut got = model.outputs()[output].coefficients(&names);
    got.retain(|(n, c)| !(zeros.contains(&n.as_str()) && c.abs() <= tol));
    got.sort_by(|a, b| a.0.cmp(&b.0));
    let mut want: Vec<(String, f64)> = want.iter().map(|(n, c)| (n.to_string(), *c)).collect();
    want.sort_by(|a, b| a.0.cmp(&b.0));
    let got_names: Vec<&str> = got.iter().map(|(n, _)| n.as_str()).collect();
    let want_names: Vec<&str> = want.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(got_names, want_names, "terms of output {output}: {got:?}");
    for ((n, g), (_, w)) in got.iter().zip(&want) {
        assert!((g - w).abs() <= tol, "{n}: {g} vs {w} (tol {tol})");
    }
}

fn uniform(rng: &mut ChaCha8Rng, n: usize, amp: f64) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-amp..amp)).collect()
}

/// Piroddi & Spinelli (2003), system S1, with a constant and a cubic term added:
/// `y(k) = 0.1 − 0.605 y(k−1) − 0.163 y(k−2)² + 0.588 u(k−1) − 0.24 u(k−2)
///  + 0.05 u(k−1)² y(k−1)`.
const S1: [(&str, f64); 6] = [
    ("1", 0.1),
    ("y(k-1)", -0.605),
    ("y(k-2)^2", -0.163),
    ("u(k-1)", 0.588),
    ("u(k-2)", -0.24),
    ("u(k-1)^2*y(k-1)", 0.05),
];

fn s1_runs(seed: u64, runs: usize, n: usize, noise: f64) -> Vec<NarxRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..runs)
        .map(|r| {
            let u = uniform(&mut rng, n, 1.0);
            let mut y = vec![0.0; n];
            y[0] = 0.3 * r as f64;
            for k in 2..n {
                y[k] = 0.1 - 0.605 * y[k - 1] - 0.163 * y[k - 2] * y[k - 2] + 0.588 * u[k - 1]
                    - 0.24 * u[k - 2]
                    + 0.05 * u[k - 1] * u[k - 1] * y[k - 1];
            }
            for v in &mut y {
                *v += noise * rng.random_range(-1.0..1.0);
            }
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u],
                outputs: vec![y],
                constants: vec![],
            }
        })
        .collect()
}

fn siso(lags: usize) -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", 1..=lags)],
        vec![Channel::new("y", 1..=lags)],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap()
}

#[test]
fn recovers_a_known_siso_system_exactly() {
    let runs = s1_runs(1, 3, 400, 0.0);
    for criterion in [
        StopCriterion::Aic,
        StopCriterion::Bic,
        StopCriterion::Fpe,
        StopCriterion::Lilc,
    ] {
        let config = FrolsConfig {
            criterion,
            ..FrolsConfig::default()
        };
        let m = fit(&siso(3), &runs, config);
        check(&m, 0, &S1, 1e-9);
        let out = &m.outputs()[0];
        assert_eq!(out.candidates(), 84); // C(6 + 3, 3)
        assert!(out.ls_mse() < 1e-24, "{}", out.ls_mse());
        // The exact fit ends the path: no term fitted to round-off.
        assert_eq!(out.path().len(), S1.len());
    }
}

#[test]
fn recovers_terms_and_close_coefficients_under_output_noise() {
    // Uniform output noise of ±0.0002 on a signal of amplitude about 1 (at ±0.002 the
    // output-error bias already makes BIC keep extra lags).
    let runs = s1_runs(2, 4, 1000, 2e-4);
    let config = FrolsConfig {
        criterion: StopCriterion::Bic,
        ..FrolsConfig::default()
    };
    let m = fit(&siso(3), &runs, config);
    check(&m, 0, &S1, 0.01);
    let p = m.predictor().unwrap();
    let metrics = p.k_step_metrics(&runs, 10).unwrap();
    for r in &metrics[0] {
        assert!(r.r_squared > 0.999, "{r:?}");
    }
}

/// `x(k) = 0.5 x(k−1) + 0.2 a(k−1) u(k−1) + 0.3 u(k−1) + 0.1 m u(k−2)`,
/// `a(k) = 0.6 a(k−1) − 0.1 x(k−1)² + 0.4 u(k−2) − 0.05`: each output reads the other.
fn mimo_runs(seed: u64) -> Vec<NarxRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..3)
        .map(|r| {
            let n = 500;
            let m = 0.5 + r as f64;
            let u = uniform(&mut rng, n, 1.0);
            let (mut x, mut a) = (vec![0.0; n], vec![0.0; n]);
            for k in 2..n {
                x[k] = 0.5 * x[k - 1]
                    + 0.2 * a[k - 1] * u[k - 1]
                    + 0.3 * u[k - 1]
                    + 0.1 * m * u[k - 2];
                a[k] = 0.6 * a[k - 1] - 0.1 * x[k - 1] * x[k - 1] + 0.4 * u[k - 2] - 0.05;
            }
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u],
                outputs: vec![x, a],
                constants: vec![m],
            }
        })
        .collect()
}

fn mimo_spec(coupling: Coupling) -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", 1..=2)],
        vec![Channel::new("x", 1..=2), Channel::new("a", 1..=2)],
        vec![RunConstant::new("m")],
        coupling,
    )
    .unwrap()
}

#[test]
fn recovers_a_coupled_mimo_system_and_predicts_it_jointly() {
    let runs = mimo_runs(3);
    let m = fit(&mimo_spec(Coupling::Coupled), &runs, FrolsConfig::default());
    check(
        &m,
        0,
        &[
            ("x(k-1)", 0.5),
            ("u(k-1)*a(k-1)", 0.2),
            ("u(k-1)", 0.3),
            ("u(k-2)*m", 0.1),
        ],
        1e-9,
    );
    // The greedy path takes x(k−1) third, before x(k−1)² (with which it is correlated);
    // once x(k−1)² is in, its least-squares coefficient is 0 to round-off.
    check_with_zeros(
        &m,
        1,
        &[
            ("a(k-1)", 0.6),
            ("x(k-1)^2", -0.1),
            ("u(k-2)", 0.4),
            ("1", -0.05),
        ],
        &["x(k-1)"],
        1e-9,
    );
    assert_eq!(m.outputs()[0].candidates(), 120); // 7 regressors: C(10, 3)
    let metrics = m.predictor().unwrap().k_step_metrics(&runs, 20).unwrap();
    for per_run in &metrics {
        for r in per_run {
            assert!(r.r_squared > 1.0 - 1e-12, "{r:?}");
        }
    }
}

#[test]
fn uncoupled_models_see_only_their_own_output() {
    let runs = mimo_runs(4);
    let m = fit(
        &mimo_spec(Coupling::Uncoupled),
        &runs,
        FrolsConfig::default(),
    );
    for (j, out) in m.outputs().iter().enumerate() {
        assert_eq!(out.candidates(), 56); // 5 regressors: C(8, 3)
        let names = m.spec().regressors(j).names().to_vec();
        let other = if j == 0 { "a(" } else { "x(" };
        for (n, _) in out.coefficients(&names) {
            assert!(!n.contains(other), "output {j} uses {n}");
        }
        // The other output is missing, so the fit cannot be exact.
        assert!(out.path().last().unwrap().esr > 1e-8);
    }
}

#[test]
fn lags_never_cross_runs() {
    // y(k) = 0.8 y(k−1) − 0.15 y(k−2) + 0.5 u(k−1), each run from its own initial state.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let runs: Vec<NarxRun> = (0..3)
        .map(|r| {
            let n = 200;
            let u = uniform(&mut rng, n, 1.0);
            let mut y = vec![0.0; n];
            y[0] = 4.0 * (r as f64 - 1.0);
            y[1] = -3.0 * (r as f64 - 1.0);
            for k in 2..n {
                y[k] = 0.8 * y[k - 1] - 0.15 * y[k - 2] + 0.5 * u[k - 1];
            }
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u],
                outputs: vec![y],
                constants: vec![],
            }
        })
        .collect();
    let config = FrolsConfig {
        degree: 2,
        ..FrolsConfig::default()
    };
    let spec = siso(2);
    let m = fit(&spec, &runs, config.clone());
    check(
        &m,
        0,
        &[("y(k-1)", 0.8), ("y(k-2)", -0.15), ("u(k-1)", 0.5)],
        1e-9,
    );
    assert_eq!(m.outputs()[0].rows(), 3 * 198);
    // The same samples as one run: the rows at the two joins break the equation.
    let joined = NarxRun {
        name: "joined".into(),
        inputs: vec![runs.iter().flat_map(|r| r.inputs[0].clone()).collect()],
        outputs: vec![runs.iter().flat_map(|r| r.outputs[0].clone()).collect()],
        constants: vec![],
    };
    let j = fit(&spec, &[joined], config);
    assert_eq!(j.outputs()[0].rows(), 600 - 2);
    assert!(
        j.outputs()[0].ls_mse() > 1e-3,
        "{}",
        j.outputs()[0].ls_mse()
    );
}

#[test]
fn dependent_candidates_are_skipped() {
    // `g` is the same in every run: it and the constant are one column, and so are `g·u` and
    // `u`, and so on.
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let runs: Vec<NarxRun> = (0..2)
        .map(|r| {
            let n = 300;
            let u = uniform(&mut rng, n, 1.0);
            let mut y = vec![0.0; n];
            for k in 1..n {
                y[k] = 0.3 + 0.7 * y[k - 1] + 0.5 * u[k - 1] * u[k - 1];
            }
            NarxRun {
                name: format!("run{r}"),
                inputs: vec![u, vec![0.0; n]],
                outputs: vec![y],
                constants: vec![9.81],
            }
        })
        .collect();
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1]), Channel::new("zero", [1])],
        vec![Channel::new("y", [1])],
        vec![RunConstant::new("g")],
        Coupling::Uncoupled,
    )
    .unwrap();
    for constant in [true, false] {
        let config = FrolsConfig {
            degree: 2,
            constant,
            criterion: StopCriterion::TermCap,
            ..FrolsConfig::default()
        };
        let m = fit(&spec, &runs, config);
        let out = &m.outputs()[0];
        assert_eq!(out.path().len(), 3, "{:?}", out.path());
        assert!(out.ls_mse() < 1e-24);
        assert!(out.dependent() > 0);
        let names = spec.regressors(0).names().to_vec();
        let terms: Vec<String> = out.terms().iter().map(|s| s.term.name(&names)).collect();
        assert!(!terms.iter().any(|t| t.contains("zero")), "{terms:?}");
        let metrics = m.predictor().unwrap().k_step_metrics(&runs, 15).unwrap();
        assert!(metrics[0][0].r_squared > 1.0 - 1e-12);
        if !constant {
            // `g` or `g²` stands in for the constant (the two columns are one up to scale,
            // so round-off decides between them), e.g. 0.3 = (0.3 / 9.81)·g.
            let powers = terms
                .iter()
                .filter(|t| *t == "g" || t.starts_with("g^"))
                .count();
            assert_eq!(powers, 1, "{terms:?}");
            assert_eq!(out.model().bias().to_bits(), 0f64.to_bits());
        }
    }
}

#[test]
fn bad_data_are_errors_not_panics() {
    let mut runs = s1_runs(7, 2, 50, 0.0);
    runs[1].outputs[0][10] = f64::NAN;
    let c = FrolsConfig::default().validate().unwrap();
    assert!(matches!(
        fit_frols(&siso(2), &runs, &c),
        Err(NarxError::NonFinite { k: 10, .. })
    ));
    runs[1].outputs[0][10] = f64::INFINITY;
    assert!(matches!(
        fit_frols(&siso(2), &runs, &c),
        Err(NarxError::NonFinite { .. })
    ));
    // Finite data whose cubes overflow.
    let mut runs = s1_runs(7, 1, 50, 0.0);
    runs[0].inputs[0][20] = 1e120;
    let err = fit_frols(&siso(2), &runs, &c).unwrap_err();
    assert!(err.to_string().contains("degree"), "{err}");
    assert!(matches!(
        fit_frols(&siso(2), &[], &c),
        Err(NarxError::NoData { .. })
    ));
}

#[test]
fn an_all_zero_output_gives_the_zero_model() {
    let mut runs = s1_runs(8, 2, 60, 0.0);
    for r in &mut runs {
        r.outputs[0].fill(0.0);
    }
    let m = fit(&siso(2), &runs, FrolsConfig::default());
    let out = &m.outputs()[0];
    assert!(out.path().is_empty());
    assert!(out.model().genes().is_empty());
    assert_eq!(out.model().bias().to_bits(), 0f64.to_bits());
}

#[test]
fn err_threshold_stops_once_the_esr_is_reached() {
    let runs = s1_runs(9, 2, 300, 0.0);
    let esr = 1e-3;
    let config = FrolsConfig {
        criterion: StopCriterion::ErrThreshold { esr },
        ..FrolsConfig::default()
    };
    let m = fit(&siso(3), &runs, config);
    let path = m.outputs()[0].path();
    assert!(path.last().unwrap().esr <= esr);
    for s in &path[..path.len() - 1] {
        assert!(s.esr > esr);
        assert!(s.criterion.is_none());
    }
    assert_eq!(m.outputs()[0].terms().len(), path.len());
}

#[test]
fn same_result_at_any_thread_count() {
    let runs = mimo_runs(10);
    let spec = mimo_spec(Coupling::Coupled);
    let noisy: Vec<NarxRun> = runs
        .into_iter()
        .map(|mut r| {
            for (k, v) in r.outputs[1].iter_mut().enumerate() {
                *v += 1e-3 * ((k * 7919 % 13) as f64 - 6.0);
            }
            r
        })
        .collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| fit(&spec, &noisy, FrolsConfig::default()))
    };
    let a = run(1);
    let b = run(2);
    for (x, y) in a.outputs().iter().zip(b.outputs()) {
        assert_eq!(x.path(), y.path());
        assert_eq!(x.model().bias().to_bits(), y.model().bias().to_bits());
        let bits = |m: &mggp::Model| m.weights().iter().map(|w| w.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(x.model()), bits(y.model()));
    }
}

#[test]
fn polish_refines_the_weights_and_never_worsens_the_horizon_objective() {
    let spec = mimo_spec(Coupling::Coupled);
    let mut runs = mimo_runs(11);
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for r in &mut runs {
        for y in &mut r.outputs {
            for v in y.iter_mut() {
                *v += 0.01 * rng.random_range(-1.0..1.0);
            }
        }
    }
    let m = fit(
        &spec,
        &runs,
        FrolsConfig {
            max_terms: 8,
            ..FrolsConfig::default()
        },
    );
    let horizon = HorizonConfig {
        horizon: 10,
        ..HorizonConfig::default()
    };
    let (p, reports) = m
        .polish(&runs, &horizon, &LevenbergMarquardt::default())
        .unwrap();
    assert_eq!(reports.len(), 1, "coupled outputs are refined jointly");
    let r = &reports[0];
    assert!(r.final_cost <= r.initial_cost);
    assert!(r.final_cost < 0.999 * r.initial_cost, "{r:?}");
    for (a, b) in m.outputs().iter().zip(p.outputs()) {
        assert_eq!(a.path(), b.path());
        assert_eq!(a.model().genes().len(), b.model().genes().len());
        for (x, y) in a.model().genes().iter().zip(b.model().genes()) {
            assert!(x.same_as(y));
        }
    }
    let uncoupled = mimo_spec(Coupling::Uncoupled);
    let m = fit(
        &uncoupled,
        &runs,
        FrolsConfig {
            max_terms: 6,
            ..FrolsConfig::default()
        },
    );
    let (_, reports) = m
        .polish(&runs, &horizon, &LevenbergMarquardt::default())
        .unwrap();
    assert_eq!(reports.len(), 2, "uncoupled outputs are refined one by one");
    assert!(reports.iter().all(|r| r.final_cost <= r.initial_cost));
}

/// Least squares by the normal equations (Cholesky), an independent oracle for small
/// well-conditioned problems: the residual sum of squares of `y` on `cols`.
fn brute_rss(cols: &[Vec<f64>], y: &[f64]) -> f64 {
    let k = cols.len();
    let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut g = vec![vec![0.0; k]; k];
    let mut b = vec![0.0; k];
    for i in 0..k {
        for j in 0..k {
            g[i][j] = d(&cols[i], &cols[j]);
        }
        b[i] = d(&cols[i], y);
    }
    // Cholesky G = L Lᵀ, then forward and back substitution.
    let mut l = vec![vec![0.0; k]; k];
    for i in 0..k {
        for j in 0..=i {
            let s: f64 = g[i][j] - (0..j).map(|p| l[i][p] * l[j][p]).sum::<f64>();
            l[i][j] = if i == j { s.sqrt() } else { s / l[j][j] };
        }
    }
    let mut z = vec![0.0; k];
    for i in 0..k {
        z[i] = (b[i] - (0..i).map(|p| l[i][p] * z[p]).sum::<f64>()) / l[i][i];
    }
    let mut theta = vec![0.0; k];
    for i in (0..k).rev() {
        theta[i] = (z[i] - (i + 1..k).map(|p| l[p][i] * theta[p]).sum::<f64>()) / l[i][i];
    }
    let mut r = y.to_vec();
    for (c, t) in cols.iter().zip(&theta) {
        for (v, x) in r.iter_mut().zip(c) {
            *v -= t * x;
        }
    }
    d(&r, &r)
}

/// A monomial's column computed independently: the product of its variables' columns.
fn column(vars: &[u16], reg: &Regressors) -> Vec<f64> {
    (0..reg.len())
        .map(|i| {
            vars.iter()
                .map(|&v| reg.columns()[usize::from(v)][i])
                .product()
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// On random data with few candidates: every step's choice is the candidate whose
    /// addition leaves the smallest least-squares residual (brute force over all candidates),
    /// the path's ESR equals the brute-force residual of each prefix, the first choice is the
    /// best single candidate by ERR, ERR values lie in [0, 1] and sum with the final ESR to 1,
    /// and the model's one-step MSE is the least-squares one on the kept terms.
    #[test]
    fn greedy_path_matches_brute_force_least_squares(
        seed in 0u64..1_000_000,
        constant in any::<bool>(),
        terms in 1usize..7,
        criterion in prop_oneof![
            Just(StopCriterion::TermCap),
            Just(StopCriterion::Aic),
            Just(StopCriterion::Bic),
        ],
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let spec = NarxSpec::new(
            vec![Channel::new("u", 1..=2)],
            vec![Channel::new("y", [1])],
            vec![],
            Coupling::Uncoupled,
        ).unwrap();
        let runs: Vec<NarxRun> = (0..2).map(|r| NarxRun {
            name: format!("r{r}"),
            inputs: vec![uniform(&mut rng, 30, 1.0)],
            outputs: vec![uniform(&mut rng, 30, 2.0).iter().map(|v| v + 0.5).collect()],
            constants: vec![],
        }).collect();
        let config = FrolsConfig { degree: 2, max_terms: terms, criterion, constant, ..FrolsConfig::default() };
        let m = fit(&spec, &runs, config);
        let reg = Regressors::build(&spec, 0, &runs).unwrap();
        let y = reg.target();
        let yy: f64 = y.iter().map(|v| v * v).sum();
        let cands = candidate_monomials(3, 2, constant);
        let out = &m.outputs()[0];
        prop_assert_eq!(out.path().len(), terms);
        let mut prefix: Vec<Vec<f64>> = Vec::new();
        let mut used: Vec<&[u16]> = Vec::new();
        let mut sum = 0.0;
        for (k, step) in out.path().iter().enumerate() {
            prop_assert!((0.0..=1.0).contains(&step.err), "{:?}", step);
            sum += step.err;
            let best = cands.iter()
                .filter(|c| !used.contains(&c.vars()))
                .map(|c| {
                    let mut cols = prefix.clone();
                    cols.push(column(c.vars(), &reg));
                    brute_rss(&cols, y)
                })
                .fold(f64::INFINITY, f64::min);
            prefix.push(column(step.term.vars(), &reg));
            used.push(step.term.vars());
            let rss = brute_rss(&prefix, y);
            prop_assert!(rss <= best + 1e-9 * yy, "step {}: {} vs best {}", k, rss, best);
            prop_assert!((step.esr * yy - rss).abs() <= 1e-9 * yy, "step {}: {} vs {}", k, step.esr * yy, rss);
            if k == 0 {
                let err1 = |c: &[f64]| {
                    let cy: f64 = c.iter().zip(y).map(|(a, b)| a * b).sum();
                    let cc: f64 = c.iter().map(|a| a * a).sum();
                    cy * cy / (cc * yy)
                };
                let top = cands.iter().map(|c| err1(&column(c.vars(), &reg))).fold(0.0, f64::max);
                prop_assert!((step.err - top).abs() <= 1e-12, "{} vs {}", step.err, top);
            }
        }
        prop_assert!(sum <= 1.0 + 1e-12);
        prop_assert!((sum + out.path().last().unwrap().esr - 1.0).abs() <= 1e-12);
        let kept = out.terms().len();
        prop_assert!(kept >= 1 && kept <= terms);
        let rss = brute_rss(&prefix[..kept], y);
        prop_assert!((out.ls_mse() * y.len() as f64 - rss).abs() <= 1e-9 * yy);
        // The model predicts what the least squares fitted.
        let pred = m.outputs()[0].model().predict(&reg.column_refs());
        let mse: f64 = pred.iter().zip(y).map(|(p, v)| (p - v) * (p - v)).sum::<f64>() / y.len() as f64;
        prop_assert!((mse - out.ls_mse()).abs() <= 1e-12 * yy);
        if let StopCriterion::Aic | StopCriterion::Bic = criterion {
            let vals: Vec<f64> = out.path().iter().map(|s| s.criterion.unwrap()).collect();
            let min = vals.iter().copied().fold(f64::INFINITY, f64::min);
            prop_assert_eq!(vals[kept - 1].to_bits(), min.to_bits());
            prop_assert!(vals[..kept - 1].iter().all(|&v| v > min));
        }
    }
}

/// `w(k) = 0.75 w(k−2) + 0.25 u(k−1) − 0.2 w(k−2) u(k−1)`, measured as `y = w + e` with white
/// output noise `e` (Piroddi & Spinelli 2003, the first example of their method).
fn oe_runs(seed: u64, n: usize, noise: f64) -> Vec<NarxRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let u = uniform(&mut rng, n, 1.0);
    let mut w = vec![0.0; n];
    for k in 2..n {
        w[k] = 0.75 * w[k - 2] + 0.25 * u[k - 1] - 0.2 * w[k - 2] * u[k - 1];
    }
    let y = w
        .iter()
        .map(|v| v + noise * rng.random_range(-1.0..1.0))
        .collect();
    vec![NarxRun {
        name: "oe".into(),
        inputs: vec![u],
        outputs: vec![y],
        constants: vec![],
    }]
}

/// Output-error noise biases the one-step least squares, so ERR picks a term that explains the
/// noise's echo in the lagged outputs (`u(k-3)` instead of `u(k-1)·y(k-2)`); the simulation
/// error of SEMP's forward selection still finds the system's terms (the motivation of
/// Piroddi & Spinelli 2003). Noise ±0.2 on an output of standard deviation about 0.3.
#[test]
fn simulation_error_selection_recovers_the_system_under_output_error_noise() {
    let spec = siso(3);
    let names = spec.regressors(0).names().to_vec();
    let mut want = ["u(k-1)", "u(k-1)*y(k-2)", "y(k-2)"];
    want.sort_unstable();
    for seed in 1..=4 {
        let runs = oe_runs(seed, 1000, 0.2);
        let terms = |score| {
            let config = FrolsConfig {
                degree: 2,
                criterion: StopCriterion::TermCap,
                max_terms: 3,
                constant: false,
                score,
                sqrt_factors: false,
                simulation_window: None,
            };
            let m = fit(&spec, &runs, config);
            let mut t: Vec<String> = m.outputs()[0]
                .terms()
                .iter()
                .map(|s| s.term.name(&names))
                .collect();
            t.sort();
            t
        };
        assert_eq!(terms(TermScore::SimulationError), want, "seed {seed}");
        assert_ne!(
            terms(TermScore::OneStepErr),
            want,
            "seed {seed}: ERR is misled here"
        );
    }
}

/// One tank with Torricelli outflow, `h(k) = h(k−1) − 0.08 √h(k−1) + 0.3 u(k−1)` (Euler, the
/// level in volts): a square-root term no polynomial holds exactly.
fn tank_runs(seed: u64) -> Vec<NarxRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..2)
        .map(|r| {
            let n = 600;
            // A piecewise-constant pump voltage, held for 20 samples.
            let mut u = Vec::with_capacity(n);
            while u.len() < n {
                let v = rng.random_range(0.0..1.0);
                u.extend(std::iter::repeat_n(v, 20));
            }
            u.truncate(n);
            let mut h = vec![2.0 + r as f64; n];
            for k in 1..n {
                h[k] = h[k - 1] - 0.08 * h[k - 1].sqrt() + 0.3 * u[k - 1];
            }
            NarxRun {
                name: format!("tank{r}"),
                inputs: vec![u],
                outputs: vec![h],
                constants: vec![],
            }
        })
        .collect()
}

/// With square-root factors FROLS (ERR or simulation error) finds the three terms and their
/// coefficients and the free run reproduces the data; without them the degree-2 polynomial
/// only approximates the outflow.
#[test]
fn square_root_factors_recover_a_torricelli_tank() {
    let runs = tank_runs(4);
    let spec = siso(2);
    let want = [("y(k-1)", 1.0), ("sqrt(y(k-1))", -0.08), ("u(k-1)", 0.3)];
    for score in [TermScore::OneStepErr, TermScore::SimulationError] {
        let config = FrolsConfig {
            degree: 2,
            criterion: StopCriterion::Bic,
            sqrt_factors: true,
            score,
            ..FrolsConfig::default()
        };
        let m = fit(&spec, &runs, config);
        // A term the greedy path took early may end with a zero coefficient.
        let names = spec.regressors(0).names().to_vec();
        let extra: Vec<String> = m.outputs()[0]
            .coefficients(&names)
            .into_iter()
            .filter(|(n, _)| !want.iter().any(|(w, _)| w == n))
            .map(|(n, _)| n)
            .collect();
        let extra: Vec<&str> = extra.iter().map(String::as_str).collect();
        check_with_zeros(&m, 0, &want, &extra, 1e-8);
        let out = &m.outputs()[0];
        assert_eq!(out.candidates(), 45 - 4); // C(8 + 2, 2) without the 4 squared roots
        let p = m.predictor().unwrap();
        for run in &runs {
            let free = p.simulate(run).unwrap();
            for (a, b) in free.values[0].iter().zip(&run.outputs[0][free.first..]) {
                assert!((a - b).abs() < 1e-7, "{a} vs {b}");
            }
        }
    }
    let plain = fit(
        &spec,
        &runs,
        FrolsConfig {
            degree: 2,
            criterion: StopCriterion::Bic,
            ..FrolsConfig::default()
        },
    );
    assert!(
        plain.outputs()[0].ls_mse() > 1e-12,
        "{}",
        plain.outputs()[0].ls_mse()
    );
}

/// Selection by simulation error runs one output free at a time: a coupled specification is a
/// clear error (naming the setting), not a pair that may diverge when iterated jointly.
#[test]
fn simulation_error_selection_refuses_coupled_models() {
    let runs = mimo_runs(3);
    let config = FrolsConfig {
        score: TermScore::SimulationError,
        ..FrolsConfig::default()
    }
    .validate()
    .unwrap();
    let err = fit_frols(&mimo_spec(Coupling::Coupled), &runs, &config).unwrap_err();
    assert!(
        matches!(err, NarxError::InvalidConfig { name: "score", .. }),
        "{err}"
    );
    assert!(err.to_string().contains("uncoupled"), "{err}");
    fit_frols(&mimo_spec(Coupling::Uncoupled), &runs, &config).unwrap();
}
