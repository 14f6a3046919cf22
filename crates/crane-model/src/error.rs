//! The error type of `crane-model`: one enum for bad parameters, bad files and failed
//! integrations, with messages that name the input and what was expected.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong when simulating, generating, writing or reading crane data.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter or setting is outside its documented range.
    #[error("invalid {what}: {expected}")]
    Invalid {
        /// Which parameter or setting.
        what: String,
        /// What was expected (and what was given).
        expected: String,
    },
    /// Reading or writing a file failed at the operating-system level.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A run file, manifest, stand configuration or stand log has bad content.
    ///
    /// `line` and `column` are 1-based; `column` counts comma-separated fields in CSV files
    /// and characters in JSON files.
    #[error("{file}:{line}:{column}: {problem}")]
    Parse {
        /// The file (or the name given to an in-memory source).
        file: String,
        /// 1-based line number.
        line: usize,
        /// 1-based column (CSV field, or JSON character).
        column: usize,
        /// What was found and what was expected.
        problem: Problem,
    },
    /// The integrator could not meet its tolerance (e.g. the state became non-finite).
    #[error("integration failed at t = {t} s: {reason}")]
    Integration {
        /// Simulation time at which it failed.
        t: f64,
        /// Why, in words.
        reason: String,
    },
}

/// The specific content problem of an [`Error::Parse`].
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum Problem {
    /// The file has no content (or only comments) where data was expected.
    #[error("empty file, expected {expected}")]
    Empty {
        /// What the file should have held.
        expected: String,
    },
    /// A required column is absent from the header.
    #[error("missing column `{name}`, expected a header naming it")]
    MissingColumn {
        /// The configured column name.
        name: String,
    },
    /// A header names a column the configuration does not know.
    #[error("unknown column `{name}`, expected one of {expected}")]
    UnknownColumn {
        /// The column name found.
        name: String,
        /// The accepted names.
        expected: String,
    },
    /// A header names the same column twice.
    #[error("duplicate column `{name}`")]
    DuplicateColumn {
        /// The repeated name.
        name: String,
    },
    /// A row has the wrong number of fields.
    #[error("row has {found} fields, expected {expected}")]
    FieldCount {
        /// Fields found.
        found: usize,
        /// Fields the header declares.
        expected: usize,
    },
    /// A cell does not hold the kind of value expected.
    #[error("cell `{cell}` is not {expected}")]
    BadCell {
        /// The cell text.
        cell: String,
        /// What was expected, e.g. "a finite number".
        expected: String,
    },
    /// One or more samples are missing: the time stamp jumped by whole sample times.
    #[error(
        "{missing} missing sample(s): time {found} s, expected {expected} s \
         (enable the one-sample interpolation repair to accept a single gap)"
    )]
    MissingSamples {
        /// Number of samples missing before this row.
        missing: usize,
        /// Time stamp found.
        found: f64,
        /// Time stamp expected.
        expected: f64,
    },
    /// A time stamp does not increase.
    #[error("time {found} s does not increase (previous {previous} s)")]
    TimeBackwards {
        /// Time stamp found.
        found: f64,
        /// Previous time stamp.
        previous: f64,
    },
    /// A time stamp is off the sample grid by more than the tolerance.
    #[error("time {found} s is off the sample grid: expected {expected} s ± {tolerance} s")]
    TimeJitter {
        /// Time stamp found.
        found: f64,
        /// Grid time expected.
        expected: f64,
        /// The configured tolerance.
        tolerance: f64,
    },
    /// An encoder counter moved further in one sample than the configured maximum speed allows.
    #[error("counter jumped by {jump} counts in one sample, expected at most {max} counts")]
    CounterJump {
        /// The (unwrapped) jump in counts.
        jump: i64,
        /// The physically possible maximum.
        max: i64,
    },
    /// The sway counter moved during the samples used to find the sway zero.
    #[error(
        "sway counter spans {spread} counts over the first {samples} samples, expected the \
         payload at rest (at most {tolerance} counts)"
    )]
    NotAtRest {
        /// Max minus min of the sway counts over the zeroing window.
        spread: i64,
        /// Length of the zeroing window.
        samples: usize,
        /// The configured tolerance.
        tolerance: i64,
    },
    /// Too few samples for the zeroing window or for a run.
    #[error("{found} samples, expected at least {expected}")]
    TooShort {
        /// Samples found.
        found: usize,
        /// Samples needed.
        expected: usize,
    },
    /// A header or metadata line is malformed.
    #[error("{found}, expected {expected}")]
    Malformed {
        /// What was found.
        found: String,
        /// What was expected.
        expected: String,
    },
}

/// Shorthand for results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Builds an [`Error::Invalid`].
    pub(crate) fn invalid(what: impl Into<String>, expected: impl Into<String>) -> Self {
        Self::Invalid {
            what: what.into(),
            expected: expected.into(),
        }
    }

    /// Builds an [`Error::Parse`].
    pub(crate) fn parse(file: &str, line: usize, column: usize, problem: Problem) -> Self {
        Self::Parse {
            file: file.to_owned(),
            line,
            column,
            problem,
        }
    }

    /// The content problem, if this is a parse error.
    pub fn problem(&self) -> Option<&Problem> {
        match self {
            Self::Parse { problem, .. } => Some(problem),
            _ => None,
        }
    }
}
