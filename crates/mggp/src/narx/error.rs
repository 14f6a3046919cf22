//! The error type of NARX identification: everything a user's specification or data can get
//! wrong.

use thiserror::Error;

/// What can go wrong when specifying a NARX system, reading its runs, or fitting and refining
/// models on them.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum NarxError {
    /// The system specification (channels, lags, constants) is unusable.
    #[error("invalid NARX specification: {reason}")]
    InvalidSpec {
        /// What is wrong, in words.
        reason: String,
    },
    /// A run does not have the shape the specification asks for.
    #[error("run `{run}`: {reason}")]
    InvalidRun {
        /// Name of the run.
        run: String,
        /// What is wrong, in words.
        reason: String,
    },
    /// A run holds a NaN or infinite sample.
    #[error(
        "run `{run}`: {channel} has a non-finite value {value} at sample {k}, expected finite data"
    )]
    NonFinite {
        /// Name of the run.
        run: String,
        /// Name of the channel or constant.
        channel: String,
        /// Sample index (0 for a run constant).
        k: usize,
        /// The offending value.
        value: f64,
    },
    /// The runs are too short for the lags (and horizon) asked for: nothing to fit or score.
    #[error("no usable samples: {reason}")]
    NoData {
        /// Why, in words (lags, horizon and run lengths).
        reason: String,
    },
    /// The models do not fit the specification (wrong output, wrong count, a variable outside
    /// the terminal set, a fed-back output that no model predicts).
    #[error("models do not match the specification: {reason}")]
    ModelMismatch {
        /// What is wrong, in words.
        reason: String,
    },
    /// A configuration value is out of range.
    #[error("invalid setting {name} = {value}: expected {expected}")]
    InvalidConfig {
        /// Name of the setting.
        name: &'static str,
        /// The value given, as text.
        value: String,
        /// What is allowed.
        expected: &'static str,
    },
    /// The GP engine rejected its settings or data.
    #[error(transparent)]
    Engine(#[from] crate::error::MggpError),
    /// The nonlinear least-squares solver refused the problem.
    #[error("Levenberg-Marquardt refinement failed: {0}")]
    Solver(String),
}
