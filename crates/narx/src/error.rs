//! The error type of `narx`: bad data files, bad model files, unusable settings, code that
//! would not compile, fits that give no usable model. Every message names the input (the
//! file, the line and column, the field) and what was expected.

use std::path::PathBuf;

use thiserror::Error as ThisError;

/// What can go wrong in the generic application. Every message names the input and what was
/// expected.
#[derive(Debug, ThisError)]
#[non_exhaustive]
pub enum Error {
    /// Reading a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Drawing a figure failed.
    #[error("figure {}: {reason}", path.display())]
    Plot {
        /// The figure's file.
        path: PathBuf,
        /// What went wrong, in words.
        reason: String,
    },
    /// Writing a file failed or was refused (an existing target that is not a regular file).
    #[error(transparent)]
    Write(#[from] atomic_write::Error),
    /// A model file is not valid JSON or does not have the expected shape.
    #[error("model file {path}: {message}")]
    ModelJson {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// What serde_json reported, with its line and column.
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
    /// Settings (a settings file, a configuration) are unusable.
    #[error("invalid settings: {reason}")]
    InvalidSettings {
        /// What is wrong, in words.
        reason: String,
    },
    /// The NARX machinery rejected the data or the models.
    #[error(transparent)]
    Narx(#[from] mggp::narx::NarxError),
    /// The GP engine rejected its settings or data.
    #[error(transparent)]
    Mggp(#[from] mggp::MggpError),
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
    /// Input data (runs, data arguments) do not fit the model or the settings.
    #[error("invalid data: {reason}")]
    InvalidData {
        /// What is wrong, in words.
        reason: String,
    },
    /// A fit gave a model whose objective is not finite: it predicts nothing useful, so no
    /// file is written.
    #[error(
        "the {what} model of {output} has a non-finite {measure} ({value}): the training data \
         do not give a usable model; nothing was written"
    )]
    NonFinite {
        /// Which model, e.g. `chosen`, `ARX`, `polished FROLS`.
        what: String,
        /// The output (or outputs) it predicts.
        output: String,
        /// The measure that is not finite, e.g. `objective`.
        measure: String,
        /// Its value.
        value: f64,
    },
}

impl Error {
    /// Whether the message already names the file it is about ([`Error::Io`],
    /// [`Error::ModelJson`], [`Error::Csv`], [`Error::Write`]); the others (a field, a
    /// version) need the file's name added by whoever read it.
    pub fn names_file(&self) -> bool {
        matches!(
            self,
            Error::Io { .. } | Error::ModelJson { .. } | Error::Csv { .. } | Error::Write(_)
        )
    }
}

/// An [`Error::InvalidField`] of `field`.
pub(crate) fn invalid(field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::InvalidField {
        field: field.into(),
        message: message.into(),
    }
}
