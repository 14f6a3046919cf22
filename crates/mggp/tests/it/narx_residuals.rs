//! Residual tests (`mggp::narx::residuals`): the true structure of a simulated system
//! passes, a model that omits its nonlinear term fails the tests that should catch it, and
//! the correlation's invariants hold for any data.

use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::residuals::{
    CorrelationKind, ResidualConfig, ResidualSeries, analyse, cross_correlation, residual_tests,
};
use mggp::narx::{ArxConfig, ArxOrders, Channel, Coupling, NarxRun, NarxSpec, Predictor, fit_arx};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn spec() -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("y", [1])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap()
}

/// y(k) = 0.5 y(k−1) + u(k−1) + 0.4 u(k−1) y(k−1) + e(k), u uniform on [−1, 1], e white.
fn runs(seed: u64) -> Vec<NarxRun> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..2)
        .map(|r| {
            let n = 1500;
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut y = vec![0.0; n];
            for k in 1..n {
                y[k] = 0.5 * y[k - 1]
                    + u[k - 1]
                    + 0.4 * u[k - 1] * y[k - 1]
                    + 0.05 * rng.random_range(-1.0..1.0);
            }
            NarxRun {
                name: format!("r{r}"),
                inputs: vec![u],
                outputs: vec![y],
                constants: vec![],
            }
        })
        .collect()
}

#[test]
fn the_true_structure_passes_every_test() {
    let spec = spec();
    let runs = runs(1);
    // Terminals: 0 = u(k−1), 1 = y(k−1).
    let model = Model::new(
        vec![
            Tree::leaf(Symbol::Var(0)),
            Tree::leaf(Symbol::Var(1)),
            Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul]).unwrap(),
        ],
        0.0,
        vec![1.0, 0.5, 0.4],
    );
    let p = Predictor::single(&spec, 0, &model).unwrap();
    let a = residual_tests(&p, &spec, &runs, &ResidualConfig::default()).unwrap();
    assert_eq!(a.samples, 2 * 1499);
    assert!((a.band - 1.96 / (2998f64).sqrt()).abs() < 1e-15);
    assert_eq!(a.tests.len(), 5);
    for t in &a.tests {
        assert!(
            t.passes,
            "{:?}: {} of {} outside, max {}",
            t.kind, t.outside, t.tested, t.max_abs
        );
    }
    assert!(a.passes());
    let auto = a.get(CorrelationKind::Autocorrelation, 0, None).unwrap();
    assert_eq!(auto.lags.len(), 51);
    assert_eq!(auto.tested, 25);
    assert!((auto.values[25] - 1.0).abs() < 1e-12);
    let prod = a.get(CorrelationKind::ResidualProduct, 0, Some(0)).unwrap();
    assert_eq!(prod.lags, (0..25).collect::<Vec<_>>());
}

#[test]
fn a_linear_arx_of_a_bilinear_system_fails_the_nonlinear_tests() {
    let spec = spec();
    let runs = runs(2);
    let arx = fit_arx(
        &spec,
        &runs,
        &ArxConfig {
            orders: ArxOrders {
                na: 2,
                nb: 2,
                nk: 1,
            },
            coupling: Coupling::Uncoupled,
            bias: true,
        },
    )
    .unwrap();
    let a = residual_tests(
        &arx.predictor().unwrap(),
        arx.spec(),
        &runs,
        &ResidualConfig::default(),
    )
    .unwrap();
    let outcome: Vec<(CorrelationKind, bool)> =
        a.tests.iter().map(|t| (t.kind, t.passes)).collect();
    // Least squares leaves the residual uncorrelated with the linear regressors, so the
    // linear tests cannot see the missing u·y term; φ_ε(εu), the test of cross terms, must.
    let get = |k| a.get(k, 0, Some(0)).unwrap();
    assert!(get(CorrelationKind::InputResidual).passes, "{outcome:?}");
    let prod = get(CorrelationKind::ResidualProduct);
    assert!(!prod.passes, "{outcome:?}");
    assert!(
        prod.max_abs > 3.0 * a.band,
        "{} vs band {}",
        prod.max_abs,
        a.band
    );
    assert!(!a.passes());
}

#[test]
fn bad_settings_and_short_data_are_errors() {
    let spec = spec();
    let runs = runs(3);
    let model = Model::new(vec![Tree::leaf(Symbol::Var(0))], 0.0, vec![1.0]);
    let p = Predictor::single(&spec, 0, &model).unwrap();
    for bad in [
        ResidualConfig {
            max_lag: 0,
            ..ResidualConfig::default()
        },
        ResidualConfig {
            significance: 1.5,
            ..ResidualConfig::default()
        },
        ResidualConfig {
            significance: f64::NAN,
            ..ResidualConfig::default()
        },
    ] {
        let e = residual_tests(&p, &spec, &runs, &bad).unwrap_err();
        assert!(e.to_string().contains("residual test"), "{e}");
    }
    let short = vec![ResidualSeries {
        run: "r0".into(),
        first: 1,
        outputs: vec![0],
        values: vec![vec![0.1; 10]],
    }];
    let e = analyse(&spec, &runs[..1], short, &ResidualConfig::default()).unwrap_err();
    assert!(e.to_string().contains("need at least 27"), "{e}");
    // A model whose one-step prediction is not finite has no residual.
    let nan = Model::new(vec![Tree::leaf(Symbol::Var(0))], f64::NAN, vec![1.0]);
    let p = Predictor::single(&spec, 0, &nan).unwrap();
    let e = residual_tests(&p, &spec, &runs, &ResidualConfig::default()).unwrap_err();
    assert!(e.to_string().contains("diverged"), "{e}");
}

#[test]
fn constant_residuals_correlate_with_nothing() {
    let a = [0.0; 20];
    let b: Vec<f64> = (0..20).map(|k| k as f64).collect();
    assert!(
        cross_correlation(&[&a], &[&b], -3..=3)
            .iter()
            .all(|v| *v == 0.0)
    );
    assert!(cross_correlation(&[], &[], 0..=2).iter().all(|v| *v == 0.0));
}

/// The definition, written out: pooled means, pairs within a segment, full-sample norms.
fn naive(a: &[Vec<f64>], b: &[Vec<f64>], tau: isize) -> f64 {
    let n: usize = a.iter().map(Vec::len).sum();
    let ma = a.iter().flatten().sum::<f64>() / n as f64;
    let mb = b.iter().flatten().sum::<f64>() / n as f64;
    let mut num = 0.0;
    for (x, y) in a.iter().zip(b) {
        for t in 0..x.len() as isize {
            let s = t + tau;
            if s >= 0 && s < y.len() as isize {
                num += (x[t as usize] - ma) * (y[s as usize] - mb);
            }
        }
    }
    let sa: f64 = a.iter().flatten().map(|v| (v - ma) * (v - ma)).sum();
    let sb: f64 = b.iter().flatten().map(|v| (v - mb) * (v - mb)).sum();
    num / (sa * sb).sqrt()
}

fn segments() -> impl Strategy<Value = (Vec<Vec<f64>>, Vec<Vec<f64>>)> {
    prop::collection::vec(2usize..40, 1..4).prop_flat_map(|lens| {
        let seg = |lens: &Vec<usize>| {
            lens.iter()
                .map(|&l| prop::collection::vec(-10.0f64..10.0, l))
                .collect::<Vec<_>>()
        };
        (seg(&lens), seg(&lens))
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn correlation_invariants((a, b) in segments(), lag in 0isize..6) {
        let ar: Vec<&[f64]> = a.iter().map(Vec::as_slice).collect();
        let br: Vec<&[f64]> = b.iter().map(Vec::as_slice).collect();
        let ab = cross_correlation(&ar, &br, -lag..=lag);
        let ba = cross_correlation(&br, &ar, -lag..=lag);
        let aa = cross_correlation(&ar, &ar, -lag..=lag);
        let varies = |s: &[Vec<f64>]| {
            let v: Vec<f64> = s.iter().flatten().copied().collect();
            v.iter().any(|x| (x - v[0]).abs() > 1e-9)
        };
        for (i, tau) in (-lag..=lag).enumerate() {
            // In [−1, 1]; φ_ab(τ) = φ_ba(−τ); φ_aa symmetric.
            prop_assert!(ab[i].abs() <= 1.0 && aa[i].abs() <= 1.0);
            prop_assert!((ab[i] - ba[ab.len() - 1 - i]).abs() < 1e-12);
            prop_assert!((aa[i] - aa[aa.len() - 1 - i]).abs() < 1e-12);
            if varies(&a) && varies(&b) {
                prop_assert!((ab[i] - naive(&a, &b, tau)).abs() < 1e-9);
            }
        }
        if varies(&a) {
            prop_assert!((aa[lag as usize] - 1.0).abs() < 1e-12);
        }
    }
}
