//! Scoring a member on runs: P-step Theil and free-run RMS with the partners and divergence
//! bounds of the identification.

use crate::model::Model;
use crate::narx::data::NarxRun;
use crate::narx::error::NarxError;
use crate::narx::metrics::MetricsSummary;
use crate::narx::predict::{DivergenceBounds, PredictedSeries, Predictor};
use crate::narx::spec::NarxSpec;

/// The scores of a front member beyond the objective.
pub(super) struct Scoring<'s> {
    pub(super) spec: &'s NarxSpec,
    pub(super) output: usize,
    pub(super) partners: &'s [(usize, Model)],
    pub(super) horizon: usize,
    pub(super) skip: usize,
}

impl Scoring<'_> {
    pub(super) fn models<'m>(&'m self, model: &'m Model) -> Vec<(usize, &'m Model)> {
        let mut models: Vec<(usize, &Model)> = vec![(self.output, model)];
        models.extend(self.partners.iter().map(|(c, m)| (*c, m)));
        models
    }

    /// The predictor of `model` with its partners (the default divergence factor, as
    /// always for these scores); divergence judged against `bounds` when given (runs other
    /// than the training runs), else against the runs predicted (the default, kept for the
    /// training runs so that their scores do not move).
    pub(super) fn predictor<'m>(
        &'m self,
        model: &'m Model,
        bounds: Option<&DivergenceBounds>,
    ) -> Option<Predictor<'m>> {
        let predictor = Predictor::new(self.spec, &self.models(model)).ok()?;
        match bounds {
            Some(b) => predictor.with_divergence_bounds(b.clone()).ok(),
            None => Some(predictor),
        }
    }

    /// The mean over `runs` of Theil's coefficient of the P-step-ahead prediction; infinity
    /// when it fails or is not finite.
    pub(super) fn p_step(
        &self,
        runs: &[NarxRun],
        bounds: Option<&DivergenceBounds>,
        model: &Model,
    ) -> f64 {
        let Some(predictor) = self.predictor(model, bounds) else {
            return f64::INFINITY;
        };
        match predictor.k_step_metrics(runs, self.horizon) {
            Ok(per_slot) => finite_or_inf(MetricsSummary::of(&per_slot[0]).mean.theil),
            Err(_) => f64::INFINITY,
        }
    }

    /// The pooled free-run RMS over `runs` after the initialisation window.
    pub(super) fn free_run(
        &self,
        runs: &[NarxRun],
        bounds: Option<&DivergenceBounds>,
        model: &Model,
    ) -> f64 {
        let Some(predictor) = self.predictor(model, bounds) else {
            return f64::INFINITY;
        };
        free_run_rms(&predictor, runs, self.skip).map_or(f64::INFINITY, |r| finite_or_inf(r[0]))
    }
}

pub(super) fn finite_or_inf(v: f64) -> f64 {
    if v.is_finite() { v } else { f64::INFINITY }
}

/// The free-run (simulation) RMS of every model of `predictor` over `runs`, pooled over the
/// samples of all runs from `max(skip, max_lag)` on: `result[slot]`, in the output's units;
/// NaN when a free run diverges.
///
/// # Errors
/// A run that does not fit, or [`NarxError::NoData`] when no run has a sample past the
/// window.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::identify::free_run_rms;
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec, Predictor};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let u = vec![1.0; 20];
/// let y: Vec<f64> = (0..20).map(|k| k as f64).collect(); // y(k) = y(k-1) + u(k-1)
/// let run = NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] };
/// let model = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
///                        0.0, vec![1.0, 1.0]);
/// let p = Predictor::single(&spec, 0, &model).unwrap();
/// assert_eq!(free_run_rms(&p, &[run], 5).unwrap(), vec![0.0]);
/// ```
pub fn free_run_rms(
    predictor: &Predictor<'_>,
    runs: &[NarxRun],
    skip: usize,
) -> Result<Vec<f64>, NarxError> {
    pooled_free_run_rms(
        predictor.outputs().len(),
        predictor.max_lag(),
        runs,
        skip,
        |run| predictor.simulate(run),
    )
}

/// [`free_run_rms`] of any free-run `simulate` with `slots` models predicting from
/// `max_lag` (a single predictor's, an ensemble's).
pub(crate) fn pooled_free_run_rms(
    slots: usize,
    max_lag: usize,
    runs: &[NarxRun],
    skip: usize,
    simulate: impl Fn(&NarxRun) -> Result<PredictedSeries, NarxError>,
) -> Result<Vec<f64>, NarxError> {
    let mut sum = vec![0.0; slots];
    let mut count = 0usize;
    for run in runs {
        let from = skip.max(max_lag);
        if run.len() <= from {
            continue;
        }
        let series = simulate(run)?;
        let offset = from - series.first;
        for (slot, s) in sum.iter_mut().enumerate() {
            let measured = series.measured(run, slot);
            *s += series.values[slot][offset..]
                .iter()
                .zip(&measured[offset..])
                .map(|(p, y)| (p - y) * (p - y))
                .sum::<f64>();
        }
        count += run.len() - from;
    }
    if count == 0 {
        return Err(NarxError::NoData {
            reason: format!(
                "no run has a sample past the initialisation window of {skip} samples and the \
                 largest lag {max_lag}"
            ),
        });
    }
    Ok(sum.into_iter().map(|s| (s / count as f64).sqrt()).collect())
}
