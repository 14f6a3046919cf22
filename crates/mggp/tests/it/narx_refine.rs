//! Levenberg–Marquardt refinement on the horizon objective.

use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::{
    Channel, Coupling, HorizonConfig, HorizonObjective, JacobianMode, NarxRun, NarxSpec,
    Regressors, refine,
};
use nlls::LevenbergMarquardt;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// y(k) = 0.1 + 0.7 y(k−1) − 0.2 y(k−1)·u(k−1) + 0.5 u(k−1) (+ noise on the measurement).
fn data(noise: f64) -> (NarxSpec, Vec<NarxRun>) {
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("y", [1])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let runs = (0..3)
        .map(|r| {
            let n = 120;
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut y = vec![0.0; n];
            for k in 1..n {
                y[k] = 0.1 + 0.7 * y[k - 1] - 0.2 * y[k - 1] * u[k - 1] + 0.5 * u[k - 1];
            }
            let y = y
                .iter()
                .map(|v| v + noise * rng.random_range(-1.0..1.0))
                .collect();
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

fn genes() -> Vec<Tree> {
    // Variables: 0 = u(k-1), 1 = y(k-1).
    vec![
        Tree::leaf(Symbol::Var(1)),
        Tree::from_postfix(&[Symbol::Var(1), Symbol::Var(0), Symbol::Mul]).unwrap(),
        Tree::leaf(Symbol::Var(0)),
    ]
}

#[test]
fn refine_recovers_true_parameters_with_both_jacobians() {
    let (spec, runs) = data(0.0);
    let start = Model::new(genes(), 0.0, vec![0.6, -0.1, 0.4]);
    for mode in [JacobianMode::Exact, JacobianMode::FiniteDifference] {
        let config = HorizonConfig {
            horizon: 10,
            jacobian: mode,
            ..HorizonConfig::default()
        };
        let obj = HorizonObjective::new(&spec, &runs, 0, &start, &config).unwrap();
        let (best, report) = refine(&start, &obj, &LevenbergMarquardt::default()).unwrap();
        assert!(report.final_cost < 1e-18, "{mode:?}: {report:?}");
        let want = [0.1, 0.7, -0.2, 0.5];
        for (g, w) in best.parameters().iter().zip(want) {
            assert!((g - w).abs() < 1e-7, "{mode:?}: {:?}", best.parameters());
        }
        let lm = report.lm.unwrap();
        if mode == JacobianMode::Exact {
            // Analytic Jacobians: no residual evaluations spent on differences.
            assert!(lm.residual_evaluations <= lm.iterations + 2, "{lm:?}");
        }
    }
}

#[test]
fn refine_improves_on_one_step_least_squares_and_never_worsens() {
    let (spec, runs) = data(0.05);
    let reg = Regressors::build(&spec, 0, &runs).unwrap();
    let cols = reg.column_refs();
    let gcols: Vec<Vec<f64>> = genes()
        .iter()
        .map(|g| gp_core::eval::evaluate(g, &cols))
        .collect();
    let refs: Vec<&[f64]> = gcols.iter().map(Vec::as_slice).collect();
    let ls = mggp::least_squares(&refs, reg.target());
    let start = Model::new(genes(), ls.bias, ls.weights.clone());
    let obj = HorizonObjective::new(&spec, &runs, 0, &start, &HorizonConfig::default()).unwrap();
    let (best, report) = refine(&start, &obj, &LevenbergMarquardt::default()).unwrap();
    assert!(report.final_cost < report.initial_cost);
    assert!((obj.cost(&best.parameters()) - report.final_cost).abs() <= 1e-15);
    // Refining the optimum again does not move it.
    let (again, r2) = refine(&best, &obj, &LevenbergMarquardt::default()).unwrap();
    assert!(r2.final_cost <= r2.initial_cost);
    assert!((obj.cost(&again.parameters()) - report.final_cost).abs() <= 1e-12 * report.final_cost);
    // Other genes than the objective's are refused.
    let other = Model::new(vec![Tree::leaf(Symbol::Var(0))], 0.0, vec![1.0]);
    assert!(refine(&other, &obj, &LevenbergMarquardt::default()).is_err());
}

#[test]
fn horizon_fitness_scores_by_eq4_and_refines_filtered_candidates() {
    use mggp::narx::{HorizonFitness, RefineFilter};
    use mggp::{Candidate, Fitness};
    let (spec, runs) = data(0.05);
    let reg = Regressors::build(&spec, 0, &runs).unwrap();
    let cols = reg.column_refs();
    let genes = genes();
    let gcols: Vec<Vec<f64>> = genes
        .iter()
        .map(|g| gp_core::eval::evaluate(g, &cols))
        .collect();
    let refs: Vec<&[f64]> = gcols.iter().map(Vec::as_slice).collect();
    let ls = mggp::least_squares(&refs, reg.target());
    let cand = Candidate {
        genes: &genes,
        columns: &cols,
        fit: &ls,
        target: reg.target(),
    };
    let ls_model = Model::new(genes.clone(), ls.bias, ls.weights.clone());
    let obj = HorizonObjective::new(&spec, &runs, 0, &ls_model, &HorizonConfig::default()).unwrap();
    let at_ls = obj.cost(&ls_model.parameters());
    let plain = HorizonFitness::new(&spec, &runs, 0, HorizonConfig::default())
        .with_filter(RefineFilter::Never)
        .evaluate(&cand);
    assert!((plain.error - at_ls).abs() <= 1e-15 * at_ls);
    assert_eq!(plain.weights.len(), 3);
    let refined = HorizonFitness::new(&spec, &runs, 0, HorizonConfig::default())
        .with_filter(RefineFilter::OneStepNmseBelow(1.0))
        .evaluate(&cand);
    assert!(refined.error < at_ls);
    let strict = HorizonFitness::new(&spec, &runs, 0, HorizonConfig::default())
        .with_filter(RefineFilter::OneStepNmseBelow(1e-9))
        .evaluate(&cand);
    assert!((strict.error - at_ls).abs() <= 1e-15 * at_ls);
}

/// The objective by row blocks (one start segment per block) is its residual vector and its
/// exact Jacobian, bit for bit, and LM by blocks reaches the minimum of the whole solve.
#[test]
fn the_objective_by_row_blocks_is_its_residuals_and_jacobian() {
    use nlls::{LeastSquaresProblem, RowBlockProblem};
    let (spec, runs) = data(0.05);
    let start = Model::new(genes(), 0.0, vec![0.6, -0.1, 0.4]);
    let config = HorizonConfig {
        block_len: 16,
        ..HorizonConfig::default()
    };
    let obj = HorizonObjective::new(&spec, &runs, 0, &start, &config).unwrap();
    let params = start.parameters();
    let (m, n) = (obj.num_residuals(), obj.num_params());
    let mut r = vec![0.0; m];
    obj.residuals(&params, &mut r);
    let mut jac = vec![0.0; m * n];
    obj.exact_jacobian(&params, &mut jac);
    assert!(RowBlockProblem::num_blocks(&obj) > 3);
    let mut row = 0;
    for b in 0..RowBlockProblem::num_blocks(&obj) {
        let rows = obj.block_rows(b);
        let mut rb = vec![0.0; rows];
        let mut jb = vec![0.0; rows * n];
        assert!(obj.block(&params, b, &mut rb, Some(&mut jb)));
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&rb), bits(&r[row..row + rows]));
        for c in 0..n {
            assert_eq!(
                bits(&jb[c * rows..(c + 1) * rows]),
                bits(&jac[c * m + row..c * m + row + rows])
            );
        }
        let mut alone = vec![0.0; rows];
        assert!(!obj.block(&params, b, &mut alone, None));
        assert_eq!(bits(&alone), bits(&rb));
        row += rows;
    }
    assert_eq!(row, m);
    let lm = LevenbergMarquardt::nielsen_v1();
    let mut whole = params.clone();
    let a = lm.minimize(&obj, &mut whole).unwrap();
    let mut blocks = params.clone();
    let b = lm.minimize_blocks(&obj, &mut blocks).unwrap();
    assert!(b.final_cost < b.initial_cost);
    assert!(
        (a.final_cost - b.final_cost).abs() <= 1e-9 * a.final_cost,
        "{} against {}",
        a.final_cost,
        b.final_cost
    );
    for (x, y) in whole.iter().zip(&blocks) {
        assert!((x - y).abs() < 1e-6, "{whole:?} against {blocks:?}");
    }
}
