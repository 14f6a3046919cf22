//! The error type of the MGGP engine (the NARX module has its own).

use thiserror::Error;

/// What can go wrong when configuring or starting an MGGP run.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum MggpError {
    /// A configuration field is out of its allowed range.
    #[error("invalid MGGP configuration: `{field}` is {value}, expected {expected}")]
    InvalidConfig {
        /// The offending field of [`crate::MggpConfig`].
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// What is allowed.
        expected: &'static str,
    },
    /// The training data cannot be used.
    #[error("invalid training data: {reason}")]
    InvalidData {
        /// What is wrong, in words.
        reason: String,
    },
    /// A seed individual of [`crate::run_seeded`] breaks the configuration's limits.
    #[error("invalid seed individual {index}: {reason}")]
    InvalidSeed {
        /// Index of the seed.
        index: usize,
        /// What is wrong, in words.
        reason: String,
    },
    /// The primitive set cannot build trees.
    #[error(transparent)]
    PrimitiveSet(#[from] gp_core::TreeError),
}
