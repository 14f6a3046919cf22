//! The error type of `crane-predictor`.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong in the façade: bad model files, bad runs, unexportable models, bad
/// settings. Every message names the input and what was expected.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PredictorError {
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A model file is not valid JSON or does not have the expected shape.
    #[error("model file {path}: {message}")]
    ModelJson {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// What serde_json reported.
        message: String,
    },
    /// A model file declares a format version this build does not read.
    #[error("model file has format version {found}, this build reads versions up to {supported}")]
    UnsupportedVersion {
        /// The version in the file.
        found: u32,
        /// The newest version this build reads (older ones down to the first read too).
        supported: u32,
    },
    /// A field of a model file holds an invalid value.
    #[error("model file field `{field}`: {message}")]
    InvalidField {
        /// JSON path of the field, e.g. `genes[2]`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A model cannot be exported to the requested language.
    #[error("cannot export the model: {reason}")]
    Export {
        /// Why, e.g. a non-finite weight.
        reason: String,
    },
    /// The settings of an identification or a terminal set are unusable.
    #[error("invalid settings: {reason}")]
    InvalidSettings {
        /// What is wrong, in words.
        reason: String,
    },
    /// The generic NARX machinery rejected the data or the models.
    #[error(transparent)]
    Narx(#[from] mggp::narx::NarxError),
    /// The GP engine rejected its settings or data.
    #[error(transparent)]
    Mggp(#[from] mggp::MggpError),
    /// A crane run, plan or stand log is unusable.
    #[error(transparent)]
    Crane(#[from] crane_model::Error),
    /// A cell, line or header of a CSV data file is unusable.
    #[error("{}:{line}{}: {message}", path.display(), column.map(|c| format!(":{c}")).unwrap_or_default())]
    Csv {
        /// The file.
        path: PathBuf,
        /// Line number (1 is the header).
        line: u64,
        /// Column number (1-based), when one cell is at fault.
        column: Option<usize>,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Input data (runs, histories) do not fit the model or the settings.
    #[error("invalid data: {reason}")]
    InvalidData {
        /// What is wrong, in words.
        reason: String,
    },
}

impl narx::cli::NamesFile for PredictorError {
    fn names_file(&self) -> bool {
        matches!(
            self,
            PredictorError::Io { .. }
                | PredictorError::ModelJson { .. }
                | PredictorError::Csv { .. }
        )
    }
}

impl From<narx::Error> for PredictorError {
    /// The generic application's errors (data files, model files, settings, export) keep
    /// their variant and their words: the crane model file and the crane command line read
    /// and write through `narx`, and their errors look as they always did.
    fn from(e: narx::Error) -> PredictorError {
        use narx::Error as E;
        match e {
            E::Io { path, source } => PredictorError::Io { path, source },
            E::Write(atomic_write) => match crane_model::Error::from(atomic_write) {
                crane_model::Error::Io { path, source } => PredictorError::Io { path, source },
                other => PredictorError::Crane(other),
            },
            E::ModelJson { path, message } => PredictorError::ModelJson { path, message },
            E::UnsupportedVersion { found, supported } => {
                PredictorError::UnsupportedVersion { found, supported }
            }
            E::InvalidField { field, message } => PredictorError::InvalidField { field, message },
            E::Export { reason } => PredictorError::Export { reason },
            E::InvalidSettings { reason } => PredictorError::InvalidSettings { reason },
            E::Narx(e) => PredictorError::Narx(e),
            E::Mggp(e) => PredictorError::Mggp(e),
            E::Csv {
                path,
                line,
                column,
                message,
            } => PredictorError::Csv {
                path,
                line,
                column,
                message,
            },
            E::InvalidData { reason } => PredictorError::InvalidData { reason },
            other => PredictorError::InvalidData {
                reason: other.to_string(),
            },
        }
    }
}
