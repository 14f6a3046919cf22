//! Levenberg–Marquardt over a model's bias, outer weights *and* the numeric constants inside
//! its genes ([`tune_constants`]).
//!
//! [`refine`](super::refine) tunes `θ = [bias, w₁, …, w_n]` only: a gene such as
//! `sqrt(y(k−1) − c)` keeps the `c` it was drawn with, so an offset or a gain inside a gene is
//! only as good as its random draw. Here the parameter vector is `[bias, w₁, …, w_n, c₁, …,
//! c_q]`, the `c`s being every [`gp_core::Symbol::Const`] node of the genes, gene after gene,
//! each gene's in postfix order (two nodes of equal value are two parameters). The objective is
//! the one [`HorizonFitness::objective`] builds (eq. 4 over its runs, with its partners and
//! divergence bounds), so its cost is the `J` that [`refine`](super::refine) minimises.
//!
//! **Jacobian.** Every column is exact ([`HorizonObjective::exact_jacobian_with_constants`]):
//! a constant's sensitivity runs through the recursion like a weight's, with the direct term
//! `θ_g ∂G_g/∂c` from gp-core's forward mode
//! ([`gp_core::eval::Evaluator::eval_with_derivatives`]). The columns agree with central
//! differences (a property test); they replaced them because each central-difference column
//! cost two objective evaluations per constant and iteration: on the crane's uncoupled sway,
//! a polish that tunes the constants fell from 13.4 s to 4.0 s with the same model
//! (`docs/bench-records/2026-12-25-exact-constant-sensitivities.md`). With
//! [`JacobianMode::FiniteDifference`](super::JacobianMode) in the fitness's configuration
//! every column is left to the solver.
//!
//! **Never worse.** The result's cost is at most the start's: a start whose prediction
//! diverges (`+∞`), a solver that ends higher or at NaN, all return the start unchanged. A
//! diverging prediction scores `+∞` and a diverged row is a NaN residual, as everywhere in
//! [`super`].

use gp_core::{Symbol, Tree};
use nlls::{LeastSquaresProblem, LevenbergMarquardt};

use super::error::NarxError;
use super::fitness::HorizonFitness;
use super::objective::{HorizonObjective, JacobianMode};
use crate::model::{Model, Site};

/// What [`tune_constants`] did.
#[derive(Clone, Debug)]
pub struct TuneReport {
    /// The objective's cost at the start (`+∞` if it diverges).
    pub initial_cost: f64,
    /// The cost of the returned model, never above `initial_cost`.
    pub final_cost: f64,
    /// Number of constants tuned (the `Const` nodes of the genes).
    pub constants: usize,
    /// The solver's report; `None` when the start diverged and LM was not run.
    pub lm: Option<nlls::Report>,
}

/// The least-squares problem over `[bias, w…, c…]`: each evaluation puts the constants into
/// the genes and evaluates the fitness's objective for that model.
struct TuneProblem<'f, 'a> {
    fitness: &'f HorizonFitness<'a>,
    template: &'f Model,
    sites: Vec<Site>,
    /// `1 + number of genes`.
    outer: usize,
    rows: usize,
    exact: bool,
}

impl TuneProblem<'_, '_> {
    /// The model with the outer parameters and constants of `params`.
    fn model_at(&self, params: &[f64]) -> Model {
        let mut genes: Vec<Tree> = self.template.genes().to_vec();
        for (&(g, i), &c) in self.sites.iter().zip(&params[self.outer..]) {
            genes[g] = genes[g].with_symbol(i, Symbol::Const(c));
        }
        Model::new(genes, params[0], params[1..self.outer].to_vec())
    }

    /// The cost `J` at `params`; `+∞` when it diverges or no objective can be built.
    fn cost(&self, params: &[f64]) -> f64 {
        let model = self.model_at(params);
        self.fitness
            .objective(&model)
            .map_or(f64::INFINITY, |o| o.cost(&params[..self.outer]))
    }
}

impl LeastSquaresProblem for TuneProblem<'_, '_> {
    fn num_params(&self) -> usize {
        self.outer + self.sites.len()
    }

    fn num_residuals(&self) -> usize {
        self.rows
    }

    fn residuals(&self, params: &[f64], out: &mut [f64]) {
        let model = self.model_at(params);
        match self.fitness.objective(&model) {
            Ok(o) => o.residuals(&params[..self.outer], out),
            // Cannot happen for constants the solver keeps finite (the genes' structure does
            // not change); a failed evaluation to the solver.
            Err(_) => out.fill(f64::NAN),
        }
    }

    fn jacobian(&self, params: &[f64], jac: &mut [f64]) -> bool {
        if !self.exact {
            return false;
        }
        let model = self.model_at(params);
        let Ok(objective) = self.fitness.objective(&model) else {
            return false;
        };
        objective.exact_jacobian_with_constants(&params[..self.outer], &self.sites, jac);
        true
    }
}

impl TuneProblem<'_, '_> {
    /// The inner constants' Jacobian columns by central differences of the residuals (the
    /// reference the exact columns are tested against).
    #[cfg(test)]
    fn finite_difference_columns(&self, params: &[f64], inner_cols: &mut [f64]) {
        use nlls::{FiniteDifference, FnProblem, Parallelism, finite_difference_jacobian};
        let model = self.model_at(params);
        let objective = self.fitness.objective(&model).unwrap();
        let outer = &params[..self.outer];
        let inner = FnProblem::new(self.sites.len(), self.rows, |c: &[f64], out: &mut [f64]| {
            let mut full = outer.to_vec();
            full.extend_from_slice(c);
            self.residuals(&full, out);
        });
        // Central differences ignore r0 except for one-sided fallbacks, which need it.
        let mut r0 = vec![0.0; self.rows];
        objective.residuals(outer, &mut r0);
        finite_difference_jacobian(
            &inner,
            &params[self.outer..],
            &r0,
            FiniteDifference::Central,
            // The objective itself may run on rayon; columns one after the other keep the
            // nesting simple (the result is the same in every mode).
            Parallelism::Sequential,
            inner_cols,
        );
    }
}

/// Refines the bias, the outer weights and every numeric constant inside the genes of
/// `model` by Levenberg–Marquardt on `fitness`'s objective ([`HorizonFitness::objective`]:
/// eq. 4 over its runs, with its partners and divergence bounds), starting from the model as
/// it is. See the module docs for the parameter layout and the Jacobian. Deterministic: the
/// same inputs give the same result at any thread count.
///
/// A model without constants is refined over `[bias, w…]` exactly as
/// [`refine`](super::refine) does on the same objective. The result is never worse than the
/// start on that objective; a start that diverges is returned unchanged.
///
/// # Errors
/// As [`HorizonFitness::objective`] when no objective can be built for `model` (e.g. it reads
/// a variable the specification does not have); [`NarxError::Solver`] when `nlls` rejects
/// the problem or the settings. (A NaN weight or constant in the start is no error: its
/// predictions are NaN, so its cost is `+∞` and it is returned unchanged.)
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{
///     tune_constants, Channel, Coupling, HorizonConfig, HorizonFitness, NarxRun, NarxSpec,
/// };
/// use nlls::LevenbergMarquardt;
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// // y(k) = 0.5 y(k−1) + sqrt(u(k−1) + 2)
/// let u: Vec<f64> = (0..120).map(|k| ((k * 7) % 11) as f64 * 0.15 - 0.5).collect();
/// let mut y = vec![0.0; 120];
/// for k in 1..120 { y[k] = 0.5 * y[k - 1] + (u[k - 1] + 2.0).sqrt(); }
/// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
/// // Variables: 0 = u(k-1), 1 = y(k-1); the gene sqrt(u(k-1) + c) starts at c = 1.
/// let gene = Tree::from_postfix(&[Symbol::Var(0), Symbol::Const(1.0), Symbol::Add,
///                                 Symbol::Sqrt]).unwrap();
/// let start = Model::new(vec![Tree::leaf(Symbol::Var(1)), gene], 0.0, vec![0.5, 1.0]);
/// let fitness = HorizonFitness::new(&spec, &runs, 0,
///                                   HorizonConfig { horizon: 10, ..HorizonConfig::default() });
/// let lm = LevenbergMarquardt::nielsen_v1().with_max_iterations(200);
/// let (tuned, report) = tune_constants(&fitness, &start, &lm).unwrap();
/// assert_eq!(report.constants, 1);
/// assert!(report.final_cost < 1e-16);
/// assert!((tuned.inner_constants()[0] - 2.0).abs() < 1e-5);
/// ```
pub fn tune_constants(
    fitness: &HorizonFitness<'_>,
    model: &Model,
    lm: &LevenbergMarquardt,
) -> Result<(Model, TuneReport), NarxError> {
    let objective: HorizonObjective<'_> = fitness.objective(model)?;
    let problem = TuneProblem {
        fitness,
        template: model,
        sites: model.constant_sites(),
        outer: model.genes().len() + 1,
        rows: objective.num_residuals(),
        exact: objective.config().jacobian == JacobianMode::Exact,
    };
    // `inner_constants` and `constant_sites` walk the genes in the same order.
    let mut start = model.parameters();
    start.extend(model.inner_constants());
    let initial_cost = objective.cost(&start[..problem.outer]);
    let constants = problem.sites.len();
    if !initial_cost.is_finite() {
        return Ok((
            model.clone(),
            TuneReport {
                initial_cost,
                final_cost: initial_cost,
                constants,
                lm: None,
            },
        ));
    }
    let mut params = start.clone();
    let report = lm
        .minimize(&problem, &mut params)
        .map_err(|e| NarxError::Solver(e.to_string()))?;
    let final_cost = problem.cost(&params);
    if final_cost.is_nan() || final_cost > initial_cost {
        return Ok((
            model.clone(),
            TuneReport {
                initial_cost,
                final_cost: initial_cost,
                constants,
                lm: Some(report),
            },
        ));
    }
    Ok((
        problem.model_at(&params),
        TuneReport {
            initial_cost,
            final_cost,
            constants,
            lm: Some(report),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narx::{Channel, Coupling, HorizonConfig, NarxRun, NarxSpec, refine};
    use proptest::prelude::*;

    fn spec() -> NarxSpec {
        NarxSpec::new(
            vec![Channel::new("u", [1])],
            vec![Channel::new("y", [1])],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap()
    }

    /// `y(k) = 0.5 y(k−1) + sqrt(u(k−1) + 2)` driven by a deterministic input in [−0.5, 1]
    /// (so `u + c` stays away from the kink of the protected `sqrt(|·|)` for `c` near 1).
    fn sqrt_runs(n: usize) -> Vec<NarxRun> {
        let u: Vec<f64> = (0..n)
            .map(|k| ((k * 7 + k * k % 13) % 11) as f64 * 0.15 - 0.5)
            .collect();
        let mut y = vec![0.0; n];
        for k in 1..n {
            y[k] = 0.5 * y[k - 1] + (u[k - 1] + 2.0).sqrt();
        }
        vec![NarxRun {
            name: "sqrt".into(),
            inputs: vec![u],
            outputs: vec![y],
            constants: vec![],
        }]
    }

    fn sqrt_gene(c: f64) -> Tree {
        Tree::from_postfix(&[Symbol::Var(0), Symbol::Const(c), Symbol::Add, Symbol::Sqrt]).unwrap()
    }

    /// `bias + w_y·y(k−1) + w_s·sqrt(u(k−1) + c)`.
    fn sqrt_model(bias: f64, w_y: f64, c: f64, w_s: f64) -> Model {
        Model::new(
            vec![Tree::leaf(Symbol::Var(1)), sqrt_gene(c)],
            bias,
            vec![w_y, w_s],
        )
    }

    fn lm() -> LevenbergMarquardt {
        LevenbergMarquardt::nielsen_v1().with_max_iterations(200)
    }

    fn free_run(runs: &[NarxRun]) -> HorizonConfig {
        HorizonConfig {
            horizon: runs[0].len() - 1,
            ..HorizonConfig::default()
        }
    }

    #[test]
    fn recovers_the_inner_constant_of_a_sqrt_gene() {
        let runs = sqrt_runs(200);
        let spec = spec();
        for config in [
            HorizonConfig {
                horizon: 10,
                ..HorizonConfig::default()
            },
            free_run(&runs),
        ] {
            let fitness = HorizonFitness::new(&spec, &runs, 0, config);
            let start = sqrt_model(0.0, 0.5, 1.0, 1.0);
            let (tuned, report) = tune_constants(&fitness, &start, &lm()).unwrap();
            assert_eq!(report.constants, 1);
            assert!(report.initial_cost > 1e-3, "{report:?}");
            assert!(report.final_cost < 1e-18, "{report:?}");
            assert!(
                (tuned.inner_constants()[0] - 2.0).abs() < 1e-6,
                "{:?}",
                tuned.inner_constants()
            );
            assert!((tuned.weights()[0] - 0.5).abs() < 1e-6);
            assert!((tuned.weights()[1] - 1.0).abs() < 1e-6);
            assert!(tuned.bias().abs() < 1e-6);
        }
    }

    #[test]
    fn outer_weights_alone_cannot_fit_the_offset() {
        // The reason for this module: refine keeps c = 1 and stays far from the optimum.
        let runs = sqrt_runs(200);
        let spec = spec();
        let fitness = HorizonFitness::new(&spec, &runs, 0, free_run(&runs));
        let start = sqrt_model(0.0, 0.5, 1.0, 1.0);
        let objective = fitness.objective(&start).unwrap();
        let (_, refined) = refine(&start, &objective, &lm()).unwrap();
        let (_, tuned) = tune_constants(&fitness, &start, &lm()).unwrap();
        assert!(refined.final_cost > 1e-8, "{refined:?}");
        assert!(tuned.final_cost < 1e-6 * refined.final_cost);
    }

    #[test]
    fn without_constants_it_matches_refine() {
        let runs = sqrt_runs(150);
        let spec = spec();
        let fitness = HorizonFitness::new(&spec, &runs, 0, free_run(&runs));
        let gene = Tree::from_postfix(&[Symbol::Var(0), Symbol::Sqrt]).unwrap();
        let start = Model::new(vec![Tree::leaf(Symbol::Var(1)), gene], 0.3, vec![0.4, 1.2]);
        let objective = fitness.objective(&start).unwrap();
        let (by_refine, r) = refine(&start, &objective, &lm()).unwrap();
        let (by_tune, t) = tune_constants(&fitness, &start, &lm()).unwrap();
        assert_eq!(t.constants, 0);
        assert!(r.final_cost < r.initial_cost);
        let tol = 1e-9 * r.initial_cost;
        assert!((t.final_cost - r.final_cost).abs() <= tol, "{t:?} {r:?}");
        for (a, b) in by_tune.parameters().iter().zip(by_refine.parameters()) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
    }

    #[test]
    fn a_diverging_start_is_returned_unchanged() {
        let runs = sqrt_runs(150);
        let spec = spec();
        let fitness = HorizonFitness::new(&spec, &runs, 0, free_run(&runs));
        // y(k) = 3 y(k−1) + …: the free run explodes past the divergence bound.
        let start = sqrt_model(0.0, 3.0, 1.0, 1.0);
        let (out, report) = tune_constants(&fitness, &start, &lm()).unwrap();
        assert_eq!(report.initial_cost.to_bits(), f64::INFINITY.to_bits());
        assert_eq!(report.final_cost.to_bits(), f64::INFINITY.to_bits());
        assert!(report.lm.is_none());
        assert_eq!(out.parameters(), start.parameters());
        assert_eq!(out.inner_constants(), start.inner_constants());
    }

    #[test]
    fn a_model_the_objective_cannot_read_is_an_error() {
        let runs = sqrt_runs(60);
        let spec = spec();
        let fitness = HorizonFitness::new(&spec, &runs, 0, free_run(&runs));
        // Variable 7 does not exist (the spec has two regressors).
        let start = Model::new(vec![Tree::leaf(Symbol::Var(7))], 0.0, vec![1.0]);
        assert!(tune_constants(&fitness, &start, &lm()).is_err());
    }

    #[test]
    fn a_nan_constant_scores_infinity_and_is_returned_unchanged() {
        let runs = sqrt_runs(60);
        let spec = spec();
        let fitness = HorizonFitness::new(
            &spec,
            &runs,
            0,
            HorizonConfig {
                horizon: 5,
                ..HorizonConfig::default()
            },
        );
        let start = Model::new(vec![sqrt_gene(f64::NAN)], 0.0, vec![1.0]);
        // The cost at a NaN constant is +∞ (NaN predictions): returned unchanged, not tuned.
        let (out, report) = tune_constants(&fitness, &start, &lm()).unwrap();
        assert!(report.lm.is_none());
        assert!(out.inner_constants()[0].is_nan());
    }

    #[test]
    fn deterministic_and_serial_equals_parallel() {
        let runs = sqrt_runs(200);
        let spec = spec();
        let start = sqrt_model(0.1, 0.45, 0.7, 1.1);
        let mut out = Vec::new();
        for parallel in [true, false, true] {
            let config = HorizonConfig {
                horizon: 20,
                block_len: 16,
                parallel,
                ..HorizonConfig::default()
            };
            let fitness = HorizonFitness::new(&spec, &runs, 0, config);
            let lm = LevenbergMarquardt::nielsen_v1().with_max_iterations(5);
            let (m, r) = tune_constants(&fitness, &start, &lm).unwrap();
            out.push((m.parameters(), m.inner_constants(), r.final_cost.to_bits()));
        }
        assert_eq!(out[0], out[1]);
        assert_eq!(out[0], out[2]);
    }

    #[test]
    fn finite_difference_mode_leaves_every_column_to_the_solver() {
        let runs = sqrt_runs(200);
        let spec = spec();
        let config = HorizonConfig {
            horizon: 10,
            jacobian: JacobianMode::FiniteDifference,
            ..HorizonConfig::default()
        };
        let fitness = HorizonFitness::new(&spec, &runs, 0, config);
        let start = sqrt_model(0.0, 0.5, 1.0, 1.0);
        let (tuned, report) = tune_constants(&fitness, &start, &lm()).unwrap();
        assert!(report.final_cost < 1e-14, "{report:?}");
        assert!((tuned.inner_constants()[0] - 2.0).abs() < 1e-4);
    }

    /// The problem `tune_constants` solves for `model` on `fitness`, its parameters, and its
    /// Jacobian: the exact one, and the same with the constants' columns by central
    /// differences.
    fn both_jacobians(fitness: &HorizonFitness<'_>, model: &Model) -> (Vec<f64>, Vec<f64>, usize) {
        let rows = fitness.objective(model).unwrap().num_residuals();
        let problem = TuneProblem {
            fitness,
            template: model,
            sites: model.constant_sites(),
            outer: model.genes().len() + 1,
            rows,
            exact: true,
        };
        let mut params = model.parameters();
        params.extend(model.inner_constants());
        let mut exact = vec![0.0; rows * params.len()];
        assert!(problem.jacobian(&params, &mut exact));
        let mut reference = exact.clone();
        problem.finite_difference_columns(&params, &mut reference[rows * problem.outer..]);
        (exact, reference, rows)
    }

    /// Every column agrees with central differences to `tol` of the column's largest entry.
    fn assert_columns_agree(exact: &[f64], reference: &[f64], rows: usize, tol: f64) {
        for (j, (e, r)) in exact.chunks(rows).zip(reference.chunks(rows)).enumerate() {
            let scale = r.iter().fold(1e-12f64, |a, v| a.max(v.abs()));
            for (i, (a, b)) in e.iter().zip(r).enumerate() {
                assert!(
                    (a - b).abs() <= tol * scale,
                    "column {j}, row {i}: exact {a}, central differences {b} (scale {scale})"
                );
            }
        }
    }

    /// Genes with constants that reach the prediction through the fed-back output as well.
    fn recursive_model(c: [f64; 3], w: [f64; 3]) -> Model {
        let spec = spec();
        let ps = spec.regressors(0).primitive_set();
        let parse = |t: &str| gp_core::text::parse_infix(t, &ps).unwrap();
        let genes = vec![
            parse(&format!("y(k-1) * {} + u(k-1)", c[0])),
            parse(&format!("sqrt(u(k-1) + {})", c[1])),
            parse(&format!("aq(y(k-1), {}) * u(k-1)", c[2])),
        ];
        Model::new(genes, 0.05, w.to_vec())
    }

    #[test]
    fn exact_constant_columns_match_central_differences_with_a_partner() {
        // y0(k) = 0.4 y0(k−1) + 0.3 y1(k−1) + u(k−1); y1(k) = 0.5 y1(k−1) + 0.2 y0(k−1).
        let spec = NarxSpec::new(
            vec![Channel::new("u", [1])],
            vec![Channel::new("a", [1]), Channel::new("b", [1])],
            vec![],
            Coupling::Coupled,
        )
        .unwrap();
        let n = 120;
        let u: Vec<f64> = (0..n).map(|k| ((k * 5 % 9) as f64) * 0.1 - 0.3).collect();
        let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
        for k in 1..n {
            a[k] = 0.4 * a[k - 1] + 0.3 * b[k - 1] + u[k - 1];
            b[k] = 0.5 * b[k - 1] + 0.2 * a[k - 1];
        }
        let runs = vec![NarxRun {
            name: "pair".into(),
            inputs: vec![u],
            outputs: vec![a, b],
            constants: vec![],
        }];
        let ps = |o: usize| spec.regressors(o).primitive_set();
        let parse = |o: usize, t: &str| gp_core::text::parse_infix(t, &ps(o)).unwrap();
        let model = Model::new(
            vec![
                parse(0, "a(k-1) * 0.7 + b(k-1)"),
                parse(0, "aq(u(k-1), b(k-1) + 1.5)"),
            ],
            0.01,
            vec![0.6, 0.8],
        );
        let partner = Model::new(
            vec![parse(1, "b(k-1)"), parse(1, "a(k-1)")],
            0.0,
            vec![0.5, 0.2],
        );
        let config = HorizonConfig {
            horizon: 8,
            ..HorizonConfig::default()
        };
        let fitness =
            HorizonFitness::new(&spec, &runs, 0, config).with_partners(vec![(1, partner)]);
        let (exact, reference, rows) = both_jacobians(&fitness, &model);
        assert_columns_agree(&exact, &reference, rows, 1e-6);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// The constants' exact columns are the central differences' (to their truncation
        /// error), through the recursion and at every horizon.
        #[test]
        fn exact_constant_columns_match_central_differences(
            c0 in -0.9f64..0.9,
            c1 in 1.0f64..3.0,
            c2 in 0.5f64..2.0,
            w in prop::array::uniform3(-0.5f64..0.5),
            horizon in 1usize..12,
        ) {
            let runs = sqrt_runs(90);
            let spec = spec();
            let fitness = HorizonFitness::new(&spec, &runs, 0, HorizonConfig {
                horizon,
                ..HorizonConfig::default()
            });
            let model = recursive_model([c0, c1, c2], w);
            // A start that diverges is never solved from (`tune_constants` returns it), and
            // central differences across a diverged row are no reference.
            let cost = fitness.objective(&model).unwrap().cost(&model.parameters());
            prop_assume!(cost.is_finite());
            let (exact, reference, rows) = both_jacobians(&fitness, &model);
            assert_columns_agree(&exact, &reference, rows, 1e-5);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]

        /// The objective never rises, whatever the start (diverging starts included).
        #[test]
        fn the_objective_never_rises(
            c in -3.0f64..3.0,
            w0 in -1.5f64..1.5,
            w1 in -2.0f64..2.0,
            bias in -1.0f64..1.0,
            horizon in 1usize..40,
            iterations in 1usize..20,
        ) {
            let runs = sqrt_runs(80);
            let spec = spec();
            let fitness = HorizonFitness::new(&spec, &runs, 0, HorizonConfig {
                horizon,
                ..HorizonConfig::default()
            });
            let start = sqrt_model(bias, w0, c, w1);
            let lm = LevenbergMarquardt::nielsen_v1().with_max_iterations(iterations);
            let (out, report) = tune_constants(&fitness, &start, &lm).unwrap();
            let before = fitness.objective(&start).unwrap().cost(&start.parameters());
            let after = fitness.objective(&out).unwrap().cost(&out.parameters());
            prop_assert_eq!(report.initial_cost.to_bits(), before.to_bits());
            prop_assert_eq!(report.final_cost.to_bits(), after.to_bits());
            prop_assert!(after <= before, "{} > {}", after, before);
        }
    }
}
