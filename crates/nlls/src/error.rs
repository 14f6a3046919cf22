//! The crate's error type: everything a user's problem or settings can get wrong.

/// Errors reported by [`crate::LevenbergMarquardt::minimize`] and [`crate::statistics`].
///
/// "Did not converge" is not an error: it is the [`crate::Termination`] of a
/// [`crate::Report`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NllsError {
    /// The problem has no parameters or no residuals.
    #[error("the problem must have at least one {what}, it has none")]
    Empty {
        /// `"parameter"` or `"residual"`.
        what: &'static str,
    },
    /// The parameter slice does not have `num_params()` entries.
    #[error("expected {expected} parameters (num_params), got a slice of {found}")]
    ParameterCount {
        /// `problem.num_params()`.
        expected: usize,
        /// `params.len()`.
        found: usize,
    },
    /// A starting parameter is NaN or infinite.
    #[error("starting parameter {index} is {value}, expected a finite number")]
    NonFiniteParameter {
        /// Index of the first offending parameter.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The residuals at the starting parameters are not all finite, so there is no
    /// cost to improve on.
    #[error("residual {index} at the starting parameters is {value}, expected a finite number")]
    NonFiniteStart {
        /// Index of the first offending residual.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A solver setting is out of its valid range.
    #[error("setting `{name}` is {value}, expected {expected}")]
    InvalidSetting {
        /// Name of the setting, as in the builder method.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the setting must be.
        expected: &'static str,
    },
    /// Covariance needs more residuals than identifiable parameters (σ² = Σr²/(m − rank)).
    #[error("{residuals} residuals leave no degrees of freedom for {rank} identifiable parameters")]
    NoDegreesOfFreedom {
        /// Number of residuals m.
        residuals: usize,
        /// Numerical rank of the Jacobian.
        rank: usize,
    },
}
