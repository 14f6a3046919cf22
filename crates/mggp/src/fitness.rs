//! Pluggable fitness: what the engine minimises besides complexity.
//!
//! For every new individual the engine evaluates its genes on the training columns (through
//! the population-wide gene cache, or block by block on long records), fits the weights by [`least_squares`](crate::least_squares),
//! removes the genes that got weight 0, and hands the result to a [`Fitness`]. The fitness
//! returns the error objective and, optionally, refined parameters (the crane predictor
//! replaces the one-step error by the horizon error of eq. 4 and refines the weights by LM).
//! The default, [`OneStepMse`], is the least-squares one-step MSE.

use gp_core::Tree;
use rayon::prelude::*;

use crate::weights::LsFit;

/// Everything the engine knows about a freshly built individual.
#[derive(Clone, Copy, Debug)]
pub struct Candidate<'a> {
    /// The genes (duplicates and zero-weight genes already removed; at least one).
    pub genes: &'a [Tree],
    /// The training columns the genes read (variable `i` is `columns[i]`). The engine keeps
    /// no gene outputs for a fitness to read (on a long record it never holds a whole one,
    /// see [`crate::MggpConfig::gene_column_budget`]): a fitness that needs them evaluates
    /// the genes on these columns ([`gp_core::eval::evaluate`]).
    pub columns: &'a [&'a [f64]],
    /// The least-squares fit of the target on the genes' outputs (aligned with `genes`).
    pub fit: &'a LsFit,
    /// The training target.
    pub target: &'a [f64],
}

/// What a [`Fitness`] returns for one individual.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The error objective (minimised). NaN or infinite means "worst": the engine turns it
    /// into `f64::INFINITY`.
    pub error: f64,
    /// The bias the individual's model gets.
    pub bias: f64,
    /// One weight per gene of [`Candidate::genes`].
    pub weights: Vec<f64>,
    /// Genes that replace the candidate's in the population (Lamarckian local search: the
    /// same genes with tuned constants), one per gene of [`Candidate::genes`]; `None` keeps
    /// the candidate's genes. The engine evaluates replaced genes on the training rows again.
    pub genes: Option<Vec<Tree>>,
    /// The error on each of the fitness's cases (for instance one per training run, or per
    /// window of a record), for ε-lexicase parent selection
    /// ([`crate::MggpConfig::lexicase`]); lower is better, non-finite is the worst. Empty (the
    /// default) when the fitness has no cases: such individuals are chosen by tournament.
    pub cases: Vec<f64>,
}

impl Evaluation {
    /// The least-squares parameters with `error`.
    pub fn from_fit(fit: &LsFit, error: f64) -> Evaluation {
        Evaluation::new(error, fit.bias, fit.weights.clone())
    }

    /// An evaluation that keeps the candidate's genes.
    pub fn new(error: f64, bias: f64, weights: Vec<f64>) -> Evaluation {
        Evaluation {
            error,
            bias,
            weights,
            genes: None,
            cases: Vec::new(),
        }
    }
}

/// The error objective of an individual, computed from its genes, their outputs and the
/// least-squares fit. Must be `Sync`: the engine calls it from several threads at once, and
/// it must be a pure function of the candidate for runs to be reproducible.
///
/// # Examples
/// A fitness that penalises the one-step MSE by the size of the weights:
/// ```
/// use mggp::{Candidate, Evaluation, Fitness};
/// struct Ridge(f64);
/// impl Fitness for Ridge {
///     fn evaluate(&self, c: &Candidate<'_>) -> Evaluation {
///         let penalty: f64 = c.fit.weights.iter().map(|w| w * w).sum();
///         Evaluation::from_fit(c.fit, c.fit.mse + self.0 * penalty)
///     }
/// }
/// ```
pub trait Fitness: Sync {
    /// The error objective and the parameters of `candidate`'s model.
    ///
    /// Returning weights of the wrong length is a programming error (the engine panics);
    /// non-finite errors or parameters are not: the individual gets the worst error and its
    /// least-squares parameters.
    fn evaluate(&self, candidate: &Candidate<'_>) -> Evaluation;

    /// Evaluates all new individuals of one generation, returning one evaluation per
    /// candidate in order. The engine calls this (never [`Fitness::evaluate`] directly); the
    /// default evaluates each candidate on rayon.
    ///
    /// Override it when the work one candidate gets depends on the others, e.g. an expensive
    /// refinement given only to the most promising few of each generation. The result must
    /// depend only on the candidates and their order (not on thread scheduling) for runs to
    /// be reproducible.
    fn evaluate_batch(&self, candidates: &[Candidate<'_>]) -> Vec<Evaluation> {
        candidates.par_iter().map(|c| self.evaluate(c)).collect()
    }
}

/// The default fitness: the one-step mean squared error of the least-squares fit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OneStepMse;

impl Fitness for OneStepMse {
    fn evaluate(&self, candidate: &Candidate<'_>) -> Evaluation {
        Evaluation::from_fit(candidate.fit, candidate.fit.mse)
    }
}
