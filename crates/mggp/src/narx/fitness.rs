//! The horizon objective as the error objective of the MGGP engine (stage 2 of the paper's
//! method): a [`crate::fitness::Fitness`] that scores every candidate by eq. 4 and refines the
//! weights of promising ones by Levenberg–Marquardt.
//!
//! **Filter rule** ([`RefineFilter`]): the paper sends only individuals with a small one-step
//! residual to LM, without a threshold. Here the default is
//! [`RefineFilter::OneStepNmseBelow`]`(0.01)`: LM runs when the one-step least-squares MSE is
//! at most 1 % of the variance of the training target (normalised one-step MSE ≤ 0.01); every
//! other candidate is scored by the horizon objective at its least-squares weights.

use nlls::LevenbergMarquardt;
use serde::{Deserialize, Serialize};

use super::data::NarxRun;
use super::objective::{HorizonConfig, HorizonObjective, refine};
use super::spec::NarxSpec;
use crate::fitness::{Candidate, Evaluation, Fitness};
use crate::model::Model;

/// Which candidates get their weights refined by LM.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum RefineFilter {
    /// No refinement: the horizon objective at the least-squares weights.
    Never,
    /// Every candidate.
    Always,
    /// Candidates whose one-step MSE is at most this fraction of the target's variance.
    OneStepNmseBelow(f64),
}

impl Default for RefineFilter {
    fn default() -> Self {
        RefineFilter::OneStepNmseBelow(0.01)
    }
}

/// Scores MGGP candidates for output `output` by the horizon objective (eq. 4) over `runs`,
/// refining the weights of the candidates that pass `filter`.
///
/// The engine's training columns must be [`super::Regressors::build`]`(spec, output, runs)`'s
/// columns, so that the genes' variables are this output's regressors. A candidate whose
/// prediction diverges gets the worst error.
#[derive(Clone, Debug)]
pub struct HorizonFitness<'a> {
    spec: NarxSpec,
    runs: &'a [NarxRun],
    output: usize,
    config: HorizonConfig,
    lm: LevenbergMarquardt,
    filter: RefineFilter,
}

impl<'a> HorizonFitness<'a> {
    /// A horizon fitness with the default LM settings and filter.
    pub fn new(spec: &NarxSpec, runs: &'a [NarxRun], output: usize, config: HorizonConfig) -> Self {
        HorizonFitness {
            spec: spec.clone(),
            runs,
            output,
            config,
            lm: LevenbergMarquardt::default(),
            filter: RefineFilter::default(),
        }
    }

    /// Sets the LM solver settings.
    pub fn with_solver(mut self, lm: LevenbergMarquardt) -> Self {
        self.lm = lm;
        self
    }

    /// Sets the filter rule.
    pub fn with_filter(mut self, filter: RefineFilter) -> Self {
        self.filter = filter;
        self
    }

    /// Scores (and maybe refines) one model: `(error, refined model)`; the error is `+∞` when
    /// the model's prediction diverges or the objective cannot be built.
    pub fn score(&self, model: &Model, one_step_nmse: f64) -> (f64, Model) {
        let Ok(obj) =
            HorizonObjective::new(&self.spec, self.runs, self.output, model, &self.config)
        else {
            return (f64::INFINITY, model.clone());
        };
        let go = match self.filter {
            RefineFilter::Never => false,
            RefineFilter::Always => true,
            RefineFilter::OneStepNmseBelow(t) => one_step_nmse <= t,
        };
        if go && let Ok((m, r)) = refine(model, &obj, &self.lm) {
            return (r.final_cost, m);
        }
        (obj.cost(&model.parameters()), model.clone())
    }
}

impl Fitness for HorizonFitness<'_> {
    fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
        let model = Model::new(c.genes.to_vec(), c.fit.bias, c.fit.weights.clone());
        let n = c.target.len() as f64;
        let mean = c.target.iter().sum::<f64>() / n;
        let var = c
            .target
            .iter()
            .map(|y| (y - mean) * (y - mean))
            .sum::<f64>()
            / n;
        let nmse = if var > 0.0 {
            c.fit.mse / var
        } else {
            f64::INFINITY
        };
        let (error, m) = self.score(&model, nmse);
        Evaluation {
            error,
            bias: m.bias(),
            weights: m.weights().to_vec(),
        }
    }
}
