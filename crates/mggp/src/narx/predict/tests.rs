use super::*;
use crate::model::Model;
use crate::narx::data::NarxRun;
use crate::narx::error::NarxError;
use crate::narx::spec::NarxSpec;
use crate::narx::spec::{Channel, Coupling};
use gp_core::Symbol;
use gp_core::Tree;
use proptest::prelude::*;

/// One input `u`, two outputs `x` and `a` with lags 1 and 2, coupled or not.
fn spec2(coupling: Coupling) -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("x", [1, 2]), Channel::new("a", [1, 2])],
        vec![],
        coupling,
    )
    .unwrap()
}

fn run2(name: &str, u: Vec<f64>, x: Vec<f64>, a: Vec<f64>) -> NarxRun {
    NarxRun {
        name: name.into(),
        inputs: vec![u],
        outputs: vec![x, a],
        constants: vec![],
    }
}

/// `y(k) = y(k−1) + u(k−1)`, an integrator, as a model of output 0 (variables of
/// [`spec2`] uncoupled: 0 = u(k−1), 1 = x(k−1), 2 = x(k−2)).
fn integrator() -> Model {
    Model::new(
        vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
        0.0,
        vec![1.0, 1.0],
    )
}

/// A ramp `x(k) = step·k` driven by `u = step`, which the integrator predicts exactly.
fn ramp(name: &str, n: usize, step: f64) -> NarxRun {
    run2(
        name,
        vec![step; n],
        (0..n).map(|k| step * k as f64).collect(),
        vec![0.0; n],
    )
}

fn diverged(values: &[f64]) -> usize {
    values.iter().filter(|v| v.is_nan()).count()
}

/// A test run whose own range is huge: judged by its own range the integrator never
/// diverges (it predicts the run exactly); judged by the training range (x in [0, 0.9],
/// so beyond 0.45 ± 10·0.9) it does, from x = 9.45 on, in every prediction kind.
#[test]
fn training_bounds_report_divergence_own_bounds_do_not() {
    let spec = spec2(Coupling::Uncoupled);
    let model = integrator();
    let train = ramp("train", 10, 0.1);
    let test = ramp("test", 300, 1.0);
    let bounds = DivergenceBounds::from_runs(&spec, std::slice::from_ref(&train)).unwrap();
    assert_eq!(
        bounds.outputs()[0].midpoint.to_bits(),
        (0.5 * (0.1 * 9.0_f64)).to_bits()
    );
    assert_eq!(
        bounds.outputs()[0].half_range.to_bits(),
        (0.5 * (0.1 * 9.0_f64)).to_bits()
    );
    let own = Predictor::single(&spec, 0, &model).unwrap();
    let fixed = own.clone().with_divergence_bounds(bounds.clone()).unwrap();
    assert!(own.divergence_bounds().is_none());
    assert_eq!(fixed.divergence_bounds(), Some(&bounds));

    let free_own = own.simulate(&test).unwrap();
    assert_eq!(diverged(&free_own.values[0]), 0);
    assert_eq!(free_own.values[0], &test.outputs[0][free_own.first..]);
    let free_fixed = fixed.simulate(&test).unwrap();
    // x(k) = k is diverged once k − 0.45 > 9, i.e. from time 10 on (NaN then propagates
    // to the end).
    let first_nan = free_fixed.values[0]
        .iter()
        .position(|v| v.is_nan())
        .unwrap();
    assert_eq!(first_nan + free_fixed.first, 10);
    assert_eq!(diverged(&free_fixed.values[0]), 300 - 10);

    let k_own = own.k_step(&test, 5).unwrap();
    assert_eq!(diverged(&k_own.values[0]), 0);
    let k_fixed = fixed.k_step(&test, 5).unwrap();
    assert!(diverged(&k_fixed.values[0]) > 250);

    let runs = [train.clone(), test.clone()];
    let h_own = own.predict_horizons(&runs, 3, StartSelection::All).unwrap();
    let h_fixed = fixed
        .predict_horizons(&runs, 3, StartSelection::All)
        .unwrap();
    let count = |h: &HorizonPrediction| {
        (0..h.starts().len())
            .filter(|&i| h.get(0, i, 3).is_nan())
            .count()
    };
    assert_eq!(count(&h_own), 0);
    assert!(count(&h_fixed) > 250);
    // The training run itself stays inside its own bounds either way.
    // (Its starts 2..=7 are the first six.)
    assert!((0..6).all(|i| h_fixed.get(0, i, 3).is_finite()));
}

/// The factor still applies to fixed bounds: at factor 1000 the same test run is inside.
#[test]
fn the_factor_scales_fixed_bounds() {
    let spec = spec2(Coupling::Uncoupled);
    let model = integrator();
    let bounds = DivergenceBounds::from_runs(&spec, &[ramp("train", 10, 0.1)]).unwrap();
    let p = Predictor::single(&spec, 0, &model)
        .unwrap()
        .with_divergence_factor(1000.0)
        .with_divergence_bounds(bounds)
        .unwrap();
    // 0.45 + 1000·0.9 = 900.45 > 299.
    assert_eq!(
        diverged(&p.simulate(&ramp("test", 300, 1.0)).unwrap().values[0]),
        0
    );
}

#[test]
fn bounds_round_trip_through_json_bit_for_bit() {
    let spec = spec2(Coupling::Coupled);
    let x: Vec<f64> = (0..40)
        .map(|k| (k as f64 * 0.37).sin() * 1e-3 + 1.0 / 3.0)
        .collect();
    let a: Vec<f64> = (0..40).map(|k| (k as f64 * 0.11).cos() * 7.3e5).collect();
    let b = DivergenceBounds::from_runs(&spec, &[run2("r", vec![0.0; 40], x, a)]).unwrap();
    let json = serde_json::to_string(&b).unwrap();
    let back: DivergenceBounds = serde_json::from_str(&json).unwrap();
    assert_eq!(back.outputs().len(), 2);
    for (p, q) in b.outputs().iter().zip(back.outputs()) {
        assert_eq!(p.midpoint.to_bits(), q.midpoint.to_bits());
        assert_eq!(p.half_range.to_bits(), q.half_range.to_bits());
    }
}

#[test]
fn bad_bounds_are_clear_errors() {
    let ob = |midpoint, half_range| OutputBounds {
        midpoint,
        half_range,
    };
    let field = |r: Result<DivergenceBounds, NarxError>| match r {
        Err(NarxError::InvalidConfig { name, value, .. }) => format!("{name}: {value}"),
        other => panic!("expected InvalidConfig, got {other:?}"),
    };
    assert_eq!(
        field(DivergenceBounds::new(vec![ob(0.0, 1.0), ob(f64::NAN, 1.0)])),
        "divergence_bounds.midpoint: output 1: NaN"
    );
    assert_eq!(
        field(DivergenceBounds::new(vec![ob(0.0, -2.0)])),
        "divergence_bounds.half_range: output 0: -2"
    );
    for bad in [0.0, f64::NAN, f64::INFINITY] {
        assert!(
            field(DivergenceBounds::new(vec![ob(0.0, bad)]))
                .starts_with("divergence_bounds.half_range: output 0")
        );
    }
    assert!(field(DivergenceBounds::new(vec![ob(f64::INFINITY, 1.0)])).contains("midpoint"));
    assert!(field(DivergenceBounds::new(vec![])).contains("no outputs"));
    // A file is checked the same way.
    let err = serde_json::from_str::<DivergenceBounds>(
        r#"{"outputs":[{"midpoint":0.0,"half_range":-1.0}]}"#,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("half_range") && err.contains("-1"), "{err}");
    let err = serde_json::from_str::<DivergenceBounds>(
        r#"{"outputs":[{"midpoint":0.0,"half_range":1.0}],"extra":1}"#,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("extra"), "{err}");
    // Bounds of another specification do not fit.
    let one = DivergenceBounds::new(vec![ob(0.0, 1.0)]).unwrap();
    let model = integrator();
    let p = Predictor::single(&spec2(Coupling::Uncoupled), 0, &model).unwrap();
    assert!(matches!(
        p.with_divergence_bounds(one),
        Err(NarxError::ModelMismatch { .. })
    ));
}

#[test]
fn constant_output_gets_the_documented_floor_and_no_runs_is_an_error() {
    let spec = spec2(Coupling::Uncoupled);
    let b = DivergenceBounds::from_runs(
        &spec,
        &[run2("c", vec![0.0; 5], vec![-3e9; 5], vec![0.5; 5])],
    )
    .unwrap();
    assert_eq!(b.outputs()[0].midpoint.to_bits(), (-3e9f64).to_bits());
    assert_eq!(
        b.outputs()[0].half_range.to_bits(),
        (0.5 * (1e-9 * 3e9_f64)).to_bits()
    );
    assert_eq!(
        b.outputs()[1].half_range.to_bits(),
        (0.5 * 1e-9f64).to_bits()
    );
    assert!(matches!(
        DivergenceBounds::from_runs(&spec, &[]),
        Err(NarxError::NoData { .. })
    ));
}

/// A linear model of each output with random weights (some stable, some not, so that
/// divergence happens): the variables of [`spec2`] are u(k−1), own lags, and in coupled
/// mode the other output's lags.
fn linear_models(coupling: Coupling, w: &[f64]) -> Vec<Model> {
    let vars = match coupling {
        Coupling::Uncoupled => 3,
        Coupling::Coupled => 5,
    };
    (0..2)
        .map(|o| {
            let genes = (0..vars)
                .map(|v| Tree::leaf(Symbol::Var(v as u16)))
                .collect();
            Model::new(genes, w[o * 6], w[o * 6 + 1..o * 6 + 1 + vars].to_vec())
        })
        .collect()
}

fn same_bits(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// With bounds fixed to `from_runs` of the runs predicted, every prediction (horizon,
    /// k-step, free run) equals the default's bit for bit, diverged values included.
    #[test]
    fn bounds_from_the_predicted_runs_equal_the_default(
        coupled in any::<bool>(),
        w in prop::collection::vec(-1.3f64..1.3, 12),
        data in prop::collection::vec(-5.0f64..5.0, 3 * 60),
        n in 8usize..60,
        scale in prop::sample::select(vec![1e-6, 1.0, 1e4]),
        horizon in 1usize..6,
        factor in prop::sample::select(vec![0.05, 1.0, 10.0]),
    ) {
        let coupling = if coupled { Coupling::Coupled } else { Coupling::Uncoupled };
        let spec = spec2(coupling);
        let col = |c: usize, from: usize, len: usize| -> Vec<f64> {
            data[c * 60 + from..c * 60 + from + len].iter().map(|v| v * scale).collect()
        };
        let runs = [
            run2("a", col(0, 0, n), col(1, 0, n), col(2, 0, n)),
            run2("b", col(0, 60 - n, n), col(1, 60 - n, n), col(2, 60 - n, n)),
        ];
        let models = linear_models(coupling, &w);
        let pairs = [(0, &models[0]), (1, &models[1])];
        let default = Predictor::new(&spec, &pairs).unwrap().with_divergence_factor(factor);
        let fixed = default
            .clone()
            .with_divergence_bounds(DivergenceBounds::from_runs(&spec, &runs).unwrap())
            .unwrap();
        let h0 = default.predict_horizons(&runs, horizon, StartSelection::All).unwrap();
        let h1 = fixed.predict_horizons(&runs, horizon, StartSelection::All).unwrap();
        prop_assert!(same_bits(&h0.values, &h1.values));
        for run in &runs {
            let own = default
                .clone()
                .with_divergence_bounds(
                    DivergenceBounds::from_runs(&spec, std::slice::from_ref(run)).unwrap(),
                )
                .unwrap();
            let (s0, s1) = (default.simulate(run).unwrap(), own.simulate(run).unwrap());
            let (k0, k1) = (default.k_step(run, horizon).unwrap(), own.k_step(run, horizon).unwrap());
            for slot in 0..2 {
                prop_assert!(same_bits(&s0.values[slot], &s1.values[slot]));
                prop_assert!(same_bits(&k0.values[slot], &k1.values[slot]));
            }
        }
    }
}

/// The fused sensitivity passes equal the plain left-to-right sum bit for bit, for any
/// number of terms (one pass or several), with and without the divergence mask.
#[test]
fn fused_sensitivity_step_equals_plain_sum() {
    let n = 37;
    let val = |a: usize, b: usize| ((a * 31 + b * 17) % 23) as f64 / 7.0 - 1.5;
    let gene: Vec<f64> = (0..n).map(|i| val(i, 99)).collect();
    let mask: Vec<f64> = (0..n)
        .map(|i| if i % 5 == 2 { f64::NAN } else { 1.0 })
        .collect();
    let c: Vec<Vec<f64>> = (0..17)
        .map(|j| (0..n).map(|i| val(i, j)).collect())
        .collect();
    let s: Vec<Vec<f64>> = (0..17)
        .map(|j| (0..n).map(|i| val(i, j + 40)).collect())
        .collect();
    for terms in 0..=17 {
        for direct in [Direct::Fill(0.7), Direct::Scaled(0.3, &gene)] {
            for masked in [false, true] {
                let mut dst = vec![f64::NAN; n];
                let mut it = (0..terms).map(|j| (&c[j][..], &s[j][..]));
                let m = masked.then_some(&mask[..]);
                sensitivity_step(&mut dst, direct, &mut it, terms, m);
                assert!(it.next().is_none());
                for i in 0..n {
                    let mut want = match direct {
                        Direct::Fill(k) => k,
                        Direct::Scaled(k, g) => k * g[i],
                    };
                    for j in 0..terms {
                        want += c[j][i] * s[j][i];
                    }
                    if masked && mask[i].is_nan() {
                        want = 0.0;
                    }
                    assert_eq!(dst[i].to_bits(), want.to_bits(), "{terms} terms, row {i}");
                }
            }
        }
    }
}
