//! The crate's error type: what a caller's data or configuration can get wrong.

/// Errors from checking user-supplied objective vectors and NSGA-II configurations.
///
/// Programmer errors in hot paths (e.g. objective vectors of different lengths passed to
/// [`crate::non_dominated_sort`]) panic instead; call [`crate::check_dimensions`] first when the
/// vectors come from a user or a file.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ParetoError {
    /// A configuration field is out of its valid range.
    #[error("invalid NSGA-II configuration: `{field}` is {value}, expected {expected}")]
    InvalidConfig {
        /// Name of the offending field.
        field: &'static str,
        /// The value found, printed.
        value: String,
        /// What the field must satisfy.
        expected: &'static str,
    },
    /// Objective vectors of one set do not all have the same length.
    #[error(
        "objective vector {index} has {found} objectives, expected {expected} (the length of vector 0)"
    )]
    DimensionMismatch {
        /// Index of the first vector whose length differs from vector 0.
        index: usize,
        /// Length of vector 0.
        expected: usize,
        /// Length of vector `index`.
        found: usize,
    },
}
