//! `narx::tune_constants`: recovery of an inner constant under joint iteration with a fixed
//! partner, and, for random models with constants, a cost that never rises and equals the
//! naive per-start reference of eq. 4.

use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{
    Channel, Coupling, HorizonConfig, HorizonFitness, NarxRun, NarxSpec, tune_constants,
};
use nlls::LevenbergMarquardt;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::narx_util::{close, naive_horizons, random_model, random_run};

/// x(k) = 0.8 x(k−1) + 0.3 (u(k−1) + 0.5) a(k−1),  a(k) = 0.5 a(k−1) − 0.3 x(k−1) + u(k−1):
/// the constant 0.5 inside x's gene is recovered from 0.1 while a's model stays fixed and
/// both are iterated jointly.
#[test]
fn recovers_an_inner_constant_with_a_fixed_partner() {
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("x", [1]), Channel::new("a", [1])],
        vec![],
        Coupling::Coupled,
    )
    .unwrap();
    let n = 150;
    let u: Vec<f64> = (0..n).map(|k| ((k * 5) % 7) as f64 / 3.0 - 1.0).collect();
    let (mut x, mut a) = (vec![0.0; n], vec![0.0; n]);
    for k in 1..n {
        x[k] = 0.8 * x[k - 1] + 0.3 * (u[k - 1] + 0.5) * a[k - 1];
        a[k] = 0.5 * a[k - 1] - 0.3 * x[k - 1] + u[k - 1];
    }
    let runs = [NarxRun {
        name: "r".into(),
        inputs: vec![u],
        outputs: vec![x, a],
        constants: vec![],
    }];
    // Variables: 0 = u(k-1), 1 = x(k-1), 2 = a(k-1).
    let leaf = |v| Tree::leaf(Symbol::Var(v));
    let gene = |c| {
        Tree::from_postfix(&[
            Symbol::Var(0),
            Symbol::Const(c),
            Symbol::Add,
            Symbol::Var(2),
            Symbol::Mul,
        ])
        .unwrap()
    };
    let partner = Model::new(vec![leaf(2), leaf(1), leaf(0)], 0.0, vec![0.5, -0.3, 1.0]);
    let start = Model::new(vec![leaf(1), gene(0.1)], 0.0, vec![0.8, 0.3]);
    let config = HorizonConfig {
        horizon: n - 1,
        ..HorizonConfig::default()
    };
    let fitness = HorizonFitness::new(&spec, &runs, 0, config).with_partners(vec![(1, partner)]);
    let lm = LevenbergMarquardt::nielsen_v1().with_max_iterations(200);
    let (tuned, report) = tune_constants(&fitness, &start, &lm).unwrap();
    assert!(report.initial_cost > 1e-4, "{report:?}");
    assert!(report.final_cost < 1e-18, "{report:?}");
    assert!((tuned.inner_constants()[0] - 0.5).abs() < 1e-6);
    assert!((tuned.weights()[1] - 0.3).abs() < 1e-6);
    // The cost reported is the fitness's own objective at the returned model.
    let again = fitness.objective(&tuned).unwrap().cost(&tuned.parameters());
    assert_eq!(again.to_bits(), report.final_cost.to_bits());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Random models with constants on random data: the tuned cost never exceeds the start's,
    /// the structure (every non-constant node) is kept, and the reported cost equals eq. 4
    /// computed by the naive per-start loop for the returned model.
    #[test]
    fn never_rises_and_matches_the_naive_objective(
        seed in any::<u64>(),
        p in 1usize..8,
        len in 20usize..50,
        iterations in 1usize..15,
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let spec = NarxSpec::new(
            vec![Channel::new("u", [1, 2])],
            vec![Channel::new("y", [1, 2])],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap();
        let runs = vec![random_run(&mut rng, &spec, "r", len)];
        let nvars = spec.regressors(0).terms().len();
        let model = random_model(&mut rng, nvars, 3, 4);
        let fitness = HorizonFitness::new(&spec, &runs, 0, HorizonConfig {
            horizon: p,
            ..HorizonConfig::default()
        });
        let lm = LevenbergMarquardt::nielsen_v1().with_max_iterations(iterations);
        let (tuned, report) = tune_constants(&fitness, &model, &lm).unwrap();
        prop_assert!(report.final_cost <= report.initial_cost || report.initial_cost.is_infinite());
        prop_assert_eq!(report.constants, model.inner_constants().len());
        for (a, b) in tuned.genes().iter().zip(model.genes()) {
            prop_assert_eq!(a.len(), b.len());
            for (x, y) in a.symbols().zip(b.symbols()) {
                prop_assert!(matches!((x, y), (Symbol::Const(_), Symbol::Const(_))) || x == y);
            }
        }
        // Eq. 4 for the returned model, one start at a time.
        let run = &runs[0];
        let lag = spec.max_lag();
        let (mut sum, mut starts, mut diverged) = (0.0, 0usize, false);
        for s in lag..=run.len() - p {
            let pred = naive_horizons(&spec, &[(0, &tuned)], &runs, run, s, p);
            for (h, row) in pred.iter().enumerate() {
                let e = row[0] - run.outputs[0][s + h];
                diverged |= !e.is_finite();
                sum += e * e;
            }
            starts += 1;
        }
        let naive = if diverged { f64::INFINITY } else { sum / (starts * p) as f64 };
        prop_assert!(
            close(report.final_cost, naive, 1e-9) || (naive.is_infinite() && report.final_cost.is_infinite()),
            "tuned cost {} vs naive {}", report.final_cost, naive
        );
    }
}
