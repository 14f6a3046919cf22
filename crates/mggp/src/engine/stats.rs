//! What a run reports and how it is driven: work counts, phase times, the observer's view,
//! the final front and result, the training data and the run controls.

use std::ops::ControlFlow;
use std::sync::atomic::AtomicBool;

use gp_core::PrimitiveSet;
use serde::{Deserialize, Serialize};

use crate::error::MggpError;
#[cfg(doc)]
use crate::fitness::Fitness;
use crate::model::Model;

/// Counters of one generation's work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EvaluationCounts {
    /// Individuals evaluated (least squares plus fitness).
    pub individuals: usize,
    /// New individuals whose gene list equalled a parent's or an earlier sibling's, and
    /// which reused that evaluation instead.
    pub reused: usize,
    /// Genes evaluated on the data (cache misses).
    pub gene_evaluations: usize,
    /// Gene look-ups answered by the cache.
    pub cache_hits: usize,
    /// Tree nodes evaluated times rows (the work of the gene evaluations).
    pub node_evaluations: u64,
}

impl std::ops::AddAssign for EvaluationCounts {
    fn add_assign(&mut self, o: EvaluationCounts) {
        self.individuals += o.individuals;
        self.reused += o.reused;
        self.gene_evaluations += o.gene_evaluations;
        self.cache_hits += o.cache_hits;
        self.node_evaluations += o.node_evaluations;
    }
}

/// Wall time spent in each phase of the run so far (not part of the results: it varies from
/// run to run).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Tournaments and variation (making offspring).
    pub variation: std::time::Duration,
    /// Gene evaluation on the training rows and one-step least squares.
    pub one_step: std::time::Duration,
    /// The fitness ([`Fitness::evaluate_batch`]).
    pub fitness: std::time::Duration,
    /// Non-dominated sorting, crowding and environmental selection.
    pub selection: std::time::Duration,
}

impl std::ops::AddAssign for PhaseTimes {
    fn add_assign(&mut self, o: PhaseTimes) {
        self.variation += o.variation;
        self.one_step += o.one_step;
        self.fitness += o.fitness;
        self.selection += o.selection;
    }
}

/// What the per-generation observer sees.
#[derive(Clone, Debug)]
pub struct GenerationStats<'a> {
    /// Generation number: 0 is the initial population.
    pub generation: usize,
    /// The current Pareto front as `[error, complexity]`, by increasing complexity.
    pub front: &'a [[f64; 2]],
    /// Lowest error in the population.
    pub best_error: f64,
    /// Mean complexity of the population.
    pub mean_complexity: f64,
    /// Work of this generation.
    pub counts: EvaluationCounts,
    /// Work since the start of the run.
    pub total_counts: EvaluationCounts,
    /// Where the time went since the start of the run.
    pub times: PhaseTimes,
}

/// One model of the final front.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrontModel {
    /// The model.
    pub model: Model,
    /// Its error objective (as the fitness computed it).
    pub error: f64,
    /// Its complexity objective.
    pub complexity: usize,
}

/// The outcome of a run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MggpResult {
    /// The non-dominated models of the final population, by increasing complexity (one per
    /// distinct objective vector).
    pub front: Vec<FrontModel>,
    /// Generations completed after the initial population.
    pub generations: usize,
    /// Work of the whole run.
    pub counts: EvaluationCounts,
    /// Where the time went (not reproducible, unlike everything else here).
    #[serde(default)]
    pub times: PhaseTimes,
    /// Whether the run stopped early (cancellation or the observer).
    pub stopped_early: bool,
}

impl MggpResult {
    /// The front model with the lowest error (the most complex end of the front).
    pub fn best(&self) -> Option<&FrontModel> {
        self.front.iter().min_by(|a, b| a.error.total_cmp(&b.error))
    }
}

/// Training data: one column per variable of the primitive set, and the target.
#[derive(Clone, Copy, Debug)]
pub struct Dataset<'a> {
    /// `columns[v]` holds `Var(v)` at every row.
    pub columns: &'a [&'a [f64]],
    /// The target at every row.
    pub target: &'a [f64],
}

impl Dataset<'_> {
    pub(super) fn check(&self, ps: &PrimitiveSet) -> Result<(), MggpError> {
        let bad = |reason: String| Err(MggpError::InvalidData { reason });
        let n = self.target.len();
        if n == 0 {
            return bad("the target has no rows".into());
        }
        if self.columns.len() < ps.variables().len() {
            return bad(format!(
                "{} data columns for {} variables of the primitive set",
                self.columns.len(),
                ps.variables().len()
            ));
        }
        for (v, c) in self.columns.iter().enumerate() {
            if c.len() != n {
                return bad(format!(
                    "column {v} has {} rows, the target has {n}",
                    c.len()
                ));
            }
        }
        if let Some(r) = self.target.iter().position(|y| !y.is_finite()) {
            return bad(format!(
                "target row {r} is {}, expected a finite number",
                self.target[r]
            ));
        }
        Ok(())
    }
}

/// The per-generation callback: return `ControlFlow::Break(())` to stop the run.
pub type Observer<'a> = dyn FnMut(&GenerationStats<'_>) -> ControlFlow<()> + 'a;

/// How a run is stopped from outside: a flag polled once per generation, and an observer
/// called after every generation that may return `ControlFlow::Break(())`.
#[derive(Default)]
pub struct Control<'a> {
    /// Set to `true` (from any thread) to stop after the current generation.
    pub cancel: Option<&'a AtomicBool>,
    /// Called after every generation (including the initial population).
    pub observer: Option<&'a mut Observer<'a>>,
}
