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

impl From<atomic_write::Error> for Error {
    /// A failed write names its file ([`Error::Io`]); a refused target is an
    /// [`Error::Invalid`] output path, with the same words.
    fn from(e: atomic_write::Error) -> Error {
        match e {
            atomic_write::Error::Io { path, source } => Error::Io { path, source },
            other => Error::invalid("output path", other.expected()),
        }
    }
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
    /// A cell does not hold the kind of value expected. The crate's own readers now report
    /// [`Problem::BadValue`], which also names the column; this variant stays for callers
    /// that build or match it.
    #[error("cell `{cell}` is not {expected}")]
    BadCell {
        /// The cell text.
        cell: String,
        /// What was expected, e.g. "a finite number".
        expected: String,
    },
    /// One or more samples are missing: the time stamp jumped by whole sample times.
    #[error(
        "{missing} missing sample(s) before this row: time {found} s, expected {expected} s ({})",
        gap_hint(*missing)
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
    /// A cell of a named column holds no usable value (not a number, not finite, or beyond
    /// the documented magnitude limit).
    #[error("column `{column}`: `{cell}` is not {expected}")]
    BadValue {
        /// The column's name from the header.
        column: String,
        /// The cell text (at most [`MAX_QUOTED_CHARS`] characters of it).
        cell: String,
        /// What was expected, e.g. "a finite number".
        expected: String,
    },
    /// A `# key: value` metadata line has a value that cannot be used.
    #[error("metadata `{key}`: `{value}` is not {expected}")]
    BadMetadata {
        /// The key.
        key: String,
        /// The value text (at most [`MAX_QUOTED_CHARS`] characters of it).
        value: String,
        /// What was expected, and what to write instead.
        expected: String,
    },
    /// The file does not end with a newline: the last line may be cut short.
    #[error(
        "the last line `{last}` has no final newline: the file looks cut short (a complete \
         file ends with a newline)"
    )]
    Truncated {
        /// The last line (at most [`MAX_QUOTED_CHARS`] characters of it).
        last: String,
    },
    /// Two rows are in the wrong order: the time stamp is one sample ahead and the next row
    /// holds the missing one.
    #[error(
        "time {found} s comes before {next} s on the next line: rows out of order \
         (expected {expected} s here)"
    )]
    OutOfOrder {
        /// Time stamp found on this row.
        found: f64,
        /// Time stamp on the next row.
        next: f64,
        /// Time stamp expected on this row.
        expected: f64,
    },
    /// A configuration field has a value outside its range.
    #[error("field `{field}`: expected {expected}")]
    BadField {
        /// The field, e.g. `command_scale` or `position_encoder.ppr`.
        field: String,
        /// What was expected and what was given.
        expected: String,
    },
    /// More of something than the documented limit allows.
    #[error("more than {limit} {what}, the documented limit")]
    TooMany {
        /// What is counted, e.g. "samples".
        what: String,
        /// The limit.
        limit: usize,
    },
}

fn gap_hint(missing: usize) -> &'static str {
    if missing == 1 {
        "`\"repair\": \"interpolate_one\"` in the stand configuration fills a single missing sample"
    } else {
        "the interpolate_one repair fills single missing samples only"
    }
}

/// Longest excerpt of the input, in characters, that an error quotes (a cell, a line, a
/// name); longer text is cut there and marked with `…`, so an error about a 1 GB line stays
/// short.
pub const MAX_QUOTED_CHARS: usize = 80;

/// A JSON error's message without serde's own ` at line L column C` (the error names the
/// position already), cut to a few excerpts' length (it may quote a field name or value).
pub(crate) fn json_message(e: &serde_json::Error) -> String {
    let full = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    let bare = full.strip_suffix(&suffix).unwrap_or(&full);
    excerpt_n(bare, 3 * MAX_QUOTED_CHARS)
}

/// `text` cut to [`MAX_QUOTED_CHARS`] characters, with `…` when it was longer.
pub(crate) fn excerpt(text: &str) -> String {
    excerpt_n(text, MAX_QUOTED_CHARS)
}

/// `text` cut to `n` characters, with `…` when it was longer.
pub(crate) fn excerpt_n(text: &str, n: usize) -> String {
    match text.char_indices().nth(n) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text.to_owned(),
    }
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
