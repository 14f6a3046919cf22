//! Batched iterated k-step-ahead prediction, free-run simulation and one-step prediction.
//!
//! **k-step-ahead** (the convention of MATLAB's `predict(sys, data, K)` and of the paper's
//! Tables 5 and 9): to predict `y(t)`, start at `s = t − K + 1` with the *measured* outputs
//! before `s` and the measured inputs, iterate the one-step model `K` times feeding back its own
//! output predictions (inputs stay measured), and keep the last one. The *k-step series* is
//! that prediction for every `t` that has `max_lag` measured samples before its start.
//! `K = 1` is one-step prediction; **free-run simulation** is the single start `s = max_lag`
//! iterated to the end of the run (only the first `max_lag` outputs are measured).
//!
//! **Batching.** Starts are grouped in *segments*: consecutive start times of one run (at most
//! `block_len` of them). For a segment starting at `s₀` with `n` starts, every regressor column
//! at step `h` is a contiguous slice, so the engine evaluates each gene once per step over the
//! whole segment with [`gp_core::eval::Evaluator::eval_into`], reading measured columns and the
//! columns of its own earlier predictions in place, without copying. Segments are independent;
//! they run on rayon and their results are combined in a fixed order, so results do not depend
//! on the number of threads.
//!
//! **Coupling.** A [`Predictor`] holds one model per predicted output; a model that sees
//! another output's lags (coupled mode) reads that output's predictions, so coupled models are
//! iterated jointly. Every output a model feeds back must be predicted by one of the models.
//!
//! **Divergence.** A prediction is *diverged* when it is not finite or lies farther than
//! `divergence_factor × R` from the midpoint of the measured output's range, `R` being the
//! range (max − min) of that output (at least `1e-9·max(1, |max|, |min|)`). By default the
//! range is taken over the runs given (for [`Predictor::k_step`] and
//! [`Predictor::simulate`]: the one run predicted). A run's own range needs all its future
//! measurements and moves with the data being judged, so a test run, or a prediction in real
//! time, should use [`DivergenceBounds`] fixed beforehand, usually
//! [`DivergenceBounds::from_runs`] over the training runs
//! ([`Predictor::with_divergence_bounds`]); the factor still applies.
//! A diverged value is replaced by NaN, which then propagates along its start's recursion; the
//! horizon objective turns any NaN into the worst objective `+∞`. Nothing panics.

/// Default of [`Predictor::with_divergence_factor`] and
/// [`super::HorizonConfig::divergence_factor`]: a prediction more than 10 data ranges from the
/// middle of the data is diverged.
pub const DEFAULT_DIVERGENCE_FACTOR: f64 = 10.0;

/// Default number of starts evaluated together (see the module docs).
pub const DEFAULT_BLOCK_LEN: usize = 512;

mod bounds;
mod predictor;
mod recursion;
mod series;
mod starts;
#[cfg(test)]
mod tests;

pub(crate) use bounds::range_floor;
pub use bounds::{DivergenceBounds, OutputBounds};
pub use predictor::Predictor;
pub(crate) use recursion::*;
pub use series::{HorizonPrediction, PredictedSeries};
pub use starts::{Segment, StartSelection, Starts};
