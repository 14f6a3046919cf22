//! Run weights of the horizon objective: a weighted mean of the runs' eq. 4 errors.

use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{
    Channel, Coupling, HorizonConfig, HorizonObjective, JacobianMode, NarxError, NarxRun, NarxSpec,
    StartSelection,
};
use nlls::LeastSquaresProblem;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Three runs of different lengths of y(k) = 0.6 y(k−1) + 0.3 y(k−1)·u(k−1) + 0.5 u(k−1).
fn data() -> (NarxSpec, Vec<NarxRun>) {
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("y", [1, 2])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let runs = [60, 90, 45]
        .into_iter()
        .enumerate()
        .map(|(r, n)| {
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut y = vec![0.0; n];
            for k in 1..n {
                y[k] = 0.6 * y[k - 1] + 0.3 * y[k - 1] * u[k - 1] + 0.5 * u[k - 1];
            }
            NarxRun {
                name: format!("r{r}"),
                inputs: vec![u],
                outputs: vec![y],
                constants: vec![],
            }
        })
        .collect();
    (spec, runs)
}

/// A model with the wrong weights (so every run has errors), variables 0 = u(k-1),
/// 1 = y(k-1), 2 = y(k-2).
fn model(params: &[f64; 4]) -> Model {
    let genes = vec![
        Tree::leaf(Symbol::Var(1)),
        Tree::from_postfix(&[Symbol::Var(1), Symbol::Var(0), Symbol::Mul]).unwrap(),
        Tree::leaf(Symbol::Var(0)),
    ];
    Model::new(genes, params[0], params[1..].to_vec())
}

fn config(run_weights: Option<Vec<f64>>, jacobian: JacobianMode) -> HorizonConfig {
    HorizonConfig {
        horizon: 6,
        starts: StartSelection::All,
        jacobian,
        run_weights,
        ..HorizonConfig::default()
    }
}

proptest! {
    /// The weighted cost is `Σ ρ_r N_r J_r / Σ ρ_r N_r`, `J_r` the unweighted objective of run
    /// `r` alone; scaling every weight by one factor changes nothing.
    #[test]
    fn weighted_cost_is_the_weighted_mean_of_the_runs(
        w in prop::collection::vec(0.01f64..100.0, 3),
        p in prop::array::uniform4(-0.3f64..0.8),
        scale in 0.1f64..10.0,
    ) {
        let (spec, runs) = data();
        let m = model(&p);
        let params = m.parameters();
        let obj = HorizonObjective::new(&spec, &runs, 0, &m, &config(Some(w.clone()), JacobianMode::Exact)).unwrap();
        let (mut num, mut den) = (0.0, 0.0);
        for (r, run) in runs.iter().enumerate() {
            let one = HorizonObjective::new(&spec, std::slice::from_ref(run), 0, &m, &config(None, JacobianMode::Exact)).unwrap();
            let n = one.num_starts() as f64;
            num += w[r] * n * one.cost(&params);
            den += w[r] * n;
        }
        let want = num / den;
        let got = obj.cost(&params);
        prop_assert!((got - want).abs() <= 1e-12 * want.abs().max(1e-300), "{got} vs {want}");
        prop_assert!((obj.mse_per_output(&params)[0] - want).abs() <= 1e-12 * want.abs().max(1e-300));
        let scaled: Vec<f64> = w.iter().map(|v| v * scale).collect();
        let obj2 = HorizonObjective::new(&spec, &runs, 0, &m, &config(Some(scaled), JacobianMode::Exact)).unwrap();
        let c2 = obj2.cost(&params);
        prop_assert!((c2 - got).abs() <= 1e-12 * got.abs().max(1e-300));
    }

    /// The exact Jacobian of the weighted residuals agrees with central differences.
    #[test]
    fn weighted_jacobian_matches_central_differences(
        w in prop::collection::vec(0.01f64..100.0, 3),
        p in prop::array::uniform4(-0.3f64..0.8),
    ) {
        let (spec, runs) = data();
        let m = model(&p);
        let params = m.parameters();
        let obj = HorizonObjective::new(&spec, &runs, 0, &m, &config(Some(w), JacobianMode::Exact)).unwrap();
        let (nr, np) = (obj.num_residuals(), obj.num_params());
        let mut jac = vec![0.0; nr * np];
        prop_assert!(obj.jacobian(&params, &mut jac));
        let (mut up, mut down) = (vec![0.0; nr], vec![0.0; nr]);
        for j in 0..np {
            let h = 1e-6;
            let mut q = params.clone();
            q[j] += h;
            obj.residuals(&q, &mut up);
            q[j] -= 2.0 * h;
            obj.residuals(&q, &mut down);
            for i in 0..nr {
                let fd = (up[i] - down[i]) / (2.0 * h);
                let a = jac[j * nr + i];
                prop_assert!((fd - a).abs() <= 1e-6 * (1.0 + a.abs()), "row {i} col {j}: {a} vs {fd}");
            }
        }
    }
}

#[test]
fn equal_run_weights_give_eq4_exactly_and_bad_weights_are_refused() {
    let (spec, runs) = data();
    let m = model(&[0.05, 0.5, 0.2, 0.4]);
    let params = m.parameters();
    let pooled = HorizonObjective::new(&spec, &runs, 0, &m, &config(None, JacobianMode::Exact))
        .unwrap()
        .cost(&params);
    let ones = HorizonObjective::new(
        &spec,
        &runs,
        0,
        &m,
        &config(Some(vec![1.0; 3]), JacobianMode::Exact),
    )
    .unwrap()
    .cost(&params);
    assert!(pooled > 0.0);
    assert!(
        (pooled - ones).abs() <= 1e-15 * pooled,
        "{pooled} vs {ones}"
    );
    // A heavier run pulls the cost towards its own error.
    let last = HorizonObjective::new(&spec, &runs[2..], 0, &m, &config(None, JacobianMode::Exact))
        .unwrap()
        .cost(&params);
    let heavy = HorizonObjective::new(
        &spec,
        &runs,
        0,
        &m,
        &config(Some(vec![1e-6, 1e-6, 1.0]), JacobianMode::Exact),
    )
    .unwrap()
    .cost(&params);
    assert!((heavy - last).abs() <= 1e-4 * last, "{heavy} vs {last}");
    for bad in [
        vec![1.0, 1.0],
        vec![1.0, 0.0, 1.0],
        vec![1.0, -1.0, 1.0],
        vec![1.0, f64::NAN, 1.0],
        vec![1.0, f64::INFINITY, 1.0],
    ] {
        let err = HorizonObjective::new(
            &spec,
            &runs,
            0,
            &m,
            &config(Some(bad.clone()), JacobianMode::Exact),
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                NarxError::InvalidConfig {
                    name: "run_weights",
                    ..
                }
            ),
            "{bad:?}: {err}"
        );
    }
}

#[test]
fn finite_difference_and_exact_refinements_agree_with_run_weights() {
    use mggp::narx::refine;
    use nlls::LevenbergMarquardt;
    let (spec, runs) = data();
    let start = model(&[0.05, 0.5, 0.2, 0.4]);
    let w = Some(vec![3.0, 0.5, 1.0]);
    let mut results = Vec::new();
    for mode in [JacobianMode::Exact, JacobianMode::FiniteDifference] {
        let obj = HorizonObjective::new(&spec, &runs, 0, &start, &config(w.clone(), mode)).unwrap();
        let (best, report) = refine(&start, &obj, &LevenbergMarquardt::default()).unwrap();
        assert!(report.final_cost < 1e-16, "{mode:?}: {report:?}");
        results.push(best.parameters());
    }
    for (a, b) in results[0].iter().zip(&results[1]) {
        assert!((a - b).abs() < 1e-6, "{results:?}");
    }
    // The exact model is the optimum whatever the weights.
    assert!((results[0][1] - 0.6).abs() < 1e-6 && (results[0][3] - 0.5).abs() < 1e-6);
}
