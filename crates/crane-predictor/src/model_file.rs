//! The versioned JSON model file.
//!
//! A file holds one or two crane models (one per output: an uncoupled fit of one output, or
//! a coupled pair) with everything needed to use and to reproduce them:
//!
//! ```json
//! {
//!   "format": "crane-predictor-model",
//!   "version": 4,
//!   "kind": "mggp",
//!   "terminal_config": { "input_lags": [1, 2, 3, 4, 5], "output_lags": [1, 2, 3],
//!                        "coupling": "uncoupled", "run_constants": true },
//!   "settings": { … the identification settings, the seed in `identify.mggp.seed` … },
//!   "models": [ {
//!     "output": "sway",
//!     "terminals": ["u(k-1)", …, "alpha(k-1)", …, "m", "g", "1/l", "ts"],
//!     "genes": ["alpha(k-2)", "1/l * alpha(k-1)", …],
//!     "bias": 0.0, "weights": [-0.9987, …], "origin": "evolved",
//!     "metrics": { "horizon_mse": 1.2e-6, … }
//!   } ],
//!   "divergence_bounds": { "outputs": [ { "midpoint": 0.4, "half_range": 0.5 },
//!                                       { "midpoint": 0.0, "half_range": 0.1 } ] },
//!   "divergence_factor": 10.0
//! }
//! ```
//!
//! `divergence_bounds` (added in version 2) holds the range of the training runs' measured
//! outputs, one entry per output of [`crate::runs::narx_spec`] (`x`, then `alpha`), whichever
//! models the file holds; [`ModelFile::predictor`] judges a prediction diverged against it
//! (`mggp::narx::Predictor::with_divergence_bounds`), not against the range of the run being
//! predicted, which would need that run's future measurements. A file without it (every
//! version-1 file) falls back to the run's own range.
//!
//! Version 3 stores `divergence_factor`, the factor the models were fitted and predict with
//! (older files predict with `mggp::narx::DEFAULT_DIVERGENCE_FACTOR`, as they did), and the
//! seed once, in `settings` (`settings.identify.mggp.seed`): an older file's top-level `seed`
//! is read into its settings.
//!
//! Version 4 stores each model's `origin` (`"evolved"`, `"frols"` or `"hybrid"`:
//! [`crate::Origin`], which member of the pipeline's front it is), so a reader knows whether
//! the evolution or the classical identifier produced it; an MGGP fit writes it for every
//! model, a FROLS baseline `"frols"`, an ARX fit none. In an older file it is unknown
//! ([`StoredModel::origin`] is `None`: such a file may hold a FROLS candidate or hybrid the
//! pipeline chose). Files of versions 1 to 3 still load.
//!
//! Genes are infix expressions in the language of `gp_core::text` over the terminal names;
//! constants and weights are written in the shortest form that reads back to the same `f64`,
//! so a loaded model predicts bit for bit what the saved one did. A file of another format
//! version, or with an invalid field, is a [`PredictorError`] naming the field.

use std::collections::BTreeMap;
use std::path::Path;

use crane_model::Run;
use gp_core::text::{parse_infix, to_infix};
use mggp::Model;
use mggp::narx::identify::Origin;
use mggp::narx::{DivergenceBounds, Predictor};
use serde::{Deserialize, Serialize};

use narx::{FileFormat, read_text};

use crate::error::PredictorError;
use crate::model::{CraneModel, primitive_set};
use crate::runs::{narx_runs, narx_spec};
use crate::terminals::{Output, Terminal, TerminalConfig};

/// The `format` field of every model file.
pub const FORMAT: &str = "crane-predictor-model";

/// The format version this build writes; it reads every version from
/// [`OLDEST_FORMAT_VERSION`] to this one. Version 2 added `divergence_bounds`, version 3
/// `divergence_factor` (and the seed only in `settings`), version 4 each model's `origin`.
pub const FORMAT_VERSION: u32 = 4;

/// The version that added each model's `origin`.
const ORIGIN_VERSION: u32 = 4;

/// The version that added `divergence_factor` and stores the seed once, in `settings`.
const FACTOR_VERSION: u32 = 3;

/// Where the crane settings (`IdentifySettings`) keep the seed.
const SEED_POINTER: &str = "/identify/mggp/seed";

/// The oldest format version this build reads (version 1: no `divergence_bounds`).
pub const OLDEST_FORMAT_VERSION: u32 = 1;

pub use narx::ModelKind;

/// The crane model file's format: [`FORMAT`], versions
/// [`OLDEST_FORMAT_VERSION`]`..=`[`FORMAT_VERSION`].
const FILE: FileFormat = FileFormat {
    name: FORMAT,
    oldest: OLDEST_FORMAT_VERSION,
    current: FORMAT_VERSION,
};

/// One model with its training metrics (name → value; non-finite values are kept as NaN).
#[derive(Clone, Debug)]
pub struct StoredModel {
    /// The model.
    pub model: CraneModel,
    /// Training metrics, e.g. `one_step_mse`, `horizon_mse`.
    pub metrics: BTreeMap<String, f64>,
    /// Where the model comes from in the pipeline's front (evolved, FROLS or hybrid);
    /// `None` when unknown (a file older than version 4) or not from that pipeline (ARX).
    pub origin: Option<Origin>,
}

/// The content of a model file.
#[derive(Clone, Debug)]
pub struct ModelFile {
    /// What produced the models.
    pub kind: ModelKind,
    /// The terminal set every model uses (each model's terminals are
    /// `terminal_config.terminals(output)`).
    pub terminal_config: TerminalConfig,
    /// The models, at most one per output.
    pub models: Vec<StoredModel>,
    /// The identification settings as recorded (`null` when none); an MGGP fit's hold its
    /// seed ([`ModelFile::seed`]).
    pub settings: serde_json::Value,
    /// The divergence bounds of the training runs, one per output of
    /// [`crate::runs::narx_spec`] (`x`, `alpha`), usually [`training_bounds`]; `None` (a
    /// version-1 file): predictions are judged against the range of the run predicted.
    pub divergence_bounds: Option<DivergenceBounds>,
    /// A prediction is diverged beyond this many ranges from the middle of the range
    /// (`mggp::narx::Predictor::with_divergence_factor`): the factor the models were fitted
    /// with, [`mggp::narx::DEFAULT_DIVERGENCE_FACTOR`] for a file older than version 3.
    pub divergence_factor: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileJson {
    format: String,
    version: u32,
    kind: ModelKind,
    terminal_config: TerminalConfig,
    /// Versions 1 and 2: the seed, also in the settings (version 3: only there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    seed: Option<u64>,
    #[serde(default)]
    settings: serde_json::Value,
    models: Vec<ModelV1>,
    /// Version 2 on; checked by `DivergenceBounds`'s own deserialisation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    divergence_bounds: Option<DivergenceBounds>,
    /// Version 3 on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    divergence_factor: Option<f64>,
}

/// The divergence bounds of crane training runs (usually those a model was fitted on): the
/// range of their measured `x` and `alpha` ([`DivergenceBounds::from_runs`] over the runs as
/// [`narx_runs`] maps them), in the order of [`narx_spec`]'s outputs, for
/// [`ModelFile::divergence_bounds`].
///
/// # Errors
/// [`PredictorError::InvalidSettings`] for an invalid terminal set,
/// [`PredictorError::InvalidData`] for a run that does not map, and
/// [`PredictorError::Narx`] for no runs or runs without samples.
///
/// # Examples
/// ```
/// use crane_model::Run;
/// use crane_predictor::TerminalConfig;
/// use crane_predictor::training_bounds;
/// let run = Run { name: "r".into(), ts: 0.1, l: 1.0, m: 10.0, u: vec![0.0; 3],
///                 x: vec![0.0, 0.5, 1.0], alpha: vec![-0.1, 0.0, 0.1], dx: None, dalpha: None };
/// let b = training_bounds(&TerminalConfig::simulation(), &[run]).unwrap();
/// assert_eq!(b.outputs()[0].midpoint, 0.5);
/// assert_eq!(b.outputs()[1].half_range, 0.1);
/// ```
pub fn training_bounds(
    terminal_config: &TerminalConfig,
    train: &[Run],
) -> Result<DivergenceBounds, PredictorError> {
    let spec = narx_spec(terminal_config)?;
    let runs = narx_runs(train, terminal_config)?;
    Ok(DivergenceBounds::from_runs(&spec, &runs)?)
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelV1 {
    output: Output,
    terminals: Vec<String>,
    genes: Vec<String>,
    bias: f64,
    weights: Vec<f64>,
    /// Version 4 on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    origin: Option<Origin>,
    #[serde(default)]
    metrics: BTreeMap<String, Option<f64>>,
}

fn invalid(field: impl Into<String>, message: impl Into<String>) -> PredictorError {
    PredictorError::InvalidField {
        field: field.into(),
        message: message.into(),
    }
}

impl ModelFile {
    /// The master seed of the identification, as its settings record it (`None` for a
    /// baseline, which draws no random number).
    pub fn seed(&self) -> Option<u64> {
        FileFormat::seed(&self.settings, SEED_POINTER)
    }

    /// The model of `output`, if the file has one.
    pub fn model(&self, output: Output) -> Option<&CraneModel> {
        self.models
            .iter()
            .map(|m| &m.model)
            .find(|m| m.output() == output)
    }

    /// The outputs of the models, in file order.
    pub fn outputs(&self) -> Vec<Output> {
        self.models.iter().map(|m| m.model.output()).collect()
    }

    /// A predictor of every stored model, iterated jointly, over
    /// `runs::narx_spec(&self.terminal_config)` (map runs with [`crate::runs::narx_run`]);
    /// with the file's [`ModelFile::divergence_bounds`] when it has them, so a prediction is
    /// diverged when it leaves the training range times the file's
    /// [`ModelFile::divergence_factor`].
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] for an invalid terminal set,
    /// [`PredictorError::Narx`] for models that do not form a predictor (a coupled model
    /// without its partner) or bounds of another number of outputs.
    pub fn predictor(&self) -> Result<Predictor<'_>, PredictorError> {
        let spec = narx_spec(&self.terminal_config)?;
        let pairs: Vec<(usize, &Model)> = self
            .models
            .iter()
            .map(|m| (m.model.output().index(), m.model.model()))
            .collect();
        let predictor =
            Predictor::new(&spec, &pairs)?.with_divergence_factor(self.divergence_factor);
        Ok(match &self.divergence_bounds {
            Some(b) => predictor.with_divergence_bounds(b.clone())?,
            None => predictor,
        })
    }

    /// Serialises to pretty JSON.
    ///
    /// # Errors
    /// [`PredictorError::InvalidField`] when a bias or weight is not finite (JSON has no such
    /// numbers) or the file is inconsistent (see [`ModelFile::check`]).
    pub fn to_json(&self) -> Result<String, PredictorError> {
        self.check()?;
        let mut models = Vec::with_capacity(self.models.len());
        for (i, m) in self.models.iter().enumerate() {
            let cm = &m.model;
            let params_finite = cm.bias().is_finite() && cm.weights().iter().all(|w| w.is_finite());
            if !params_finite {
                return Err(invalid(
                    format!("models[{i}].weights"),
                    "a bias or weight is not finite",
                ));
            }
            let ps = cm.primitive_set();
            models.push(ModelV1 {
                output: cm.output(),
                terminals: cm.terminals().iter().map(|t| t.name()).collect(),
                genes: cm.genes().iter().map(|g| to_infix(g, &ps)).collect(),
                bias: cm.bias(),
                weights: cm.weights().to_vec(),
                origin: m.origin,
                metrics: m
                    .metrics
                    .iter()
                    .map(|(k, v)| (k.clone(), v.is_finite().then_some(*v)))
                    .collect(),
            });
        }
        let file = FileJson {
            format: FORMAT.into(),
            version: FORMAT_VERSION,
            kind: self.kind,
            terminal_config: self.terminal_config.clone(),
            seed: None,
            settings: self.settings.clone(),
            models,
            divergence_bounds: self.divergence_bounds.clone(),
            divergence_factor: Some(self.divergence_factor),
        };
        let mut s =
            serde_json::to_string_pretty(&file).map_err(|e| invalid("<file>", e.to_string()))?;
        s.push('\n');
        Ok(s)
    }

    /// Checks that the divergence factor is finite and `> 0`, that the models agree with the
    /// terminal set, that no output repeats and that the divergence bounds, if any, have one
    /// entry per output of the terminal set's specification (two: `x` and `alpha`).
    ///
    /// # Errors
    /// [`PredictorError::InvalidField`] naming the model, `divergence_factor` or
    /// `divergence_bounds`.
    pub fn check(&self) -> Result<(), PredictorError> {
        FileFormat::divergence_factor(
            Some(self.divergence_factor),
            FACTOR_VERSION,
            FACTOR_VERSION,
        )?;
        self.terminal_config
            .validate()
            .map_err(|e| invalid("terminal_config", e.to_string()))?;
        if self.models.is_empty() {
            return Err(invalid("models", "no model, expected one or two"));
        }
        for (i, m) in self.models.iter().enumerate() {
            let out = m.model.output();
            if self.models[..i].iter().any(|o| o.model.output() == out) {
                return Err(invalid("models", format!("two models of the {out}")));
            }
            if m.model.terminals() != self.terminal_config.terminals(out).as_slice() {
                return Err(invalid(
                    format!("models[{i}].terminals"),
                    "differ from terminal_config's terminals for this output",
                ));
            }
        }
        if let Some(b) = &self.divergence_bounds {
            let n = Output::ALL.len();
            if b.outputs().len() != n {
                return Err(invalid(
                    "divergence_bounds.outputs",
                    format!("{} bounds, expected {n} (x, then alpha)", b.outputs().len()),
                ));
            }
        }
        Ok(())
    }

    /// Parses a model file.
    ///
    /// # Errors
    /// [`PredictorError::ModelJson`] for malformed JSON or a missing/mistyped field,
    /// [`PredictorError::UnsupportedVersion`] for a version outside
    /// [`OLDEST_FORMAT_VERSION`]`..=`[`FORMAT_VERSION`], [`PredictorError::InvalidField`] for
    /// a wrong `format`, an unknown terminal, an invalid gene expression, an inconsistent
    /// model, or divergence bounds of the wrong number of outputs or in a version-1 file.
    /// Bounds that are not finite, or a half-range `<= 0`, are a
    /// [`PredictorError::ModelJson`] naming the file, the line and the output.
    pub fn from_json(text: &str) -> Result<ModelFile, PredictorError> {
        Self::from_json_named(text, Path::new("<memory>"))
    }

    fn from_json_named(text: &str, path: &Path) -> Result<ModelFile, PredictorError> {
        let (version, file): (u32, FileJson) = FILE.parse(text, path)?;
        FileFormat::refuse_before(
            "divergence_bounds",
            file.divergence_bounds.is_some(),
            version,
            2,
        )?;
        let divergence_factor =
            FileFormat::divergence_factor(file.divergence_factor, version, FACTOR_VERSION)?;
        let mut settings = file.settings;
        FileFormat::fold_seed(
            &mut settings,
            SEED_POINTER,
            file.seed,
            version,
            FACTOR_VERSION,
        )?;
        FileFormat::refuse_before(
            "origin",
            file.models.iter().any(|m| m.origin.is_some()),
            version,
            ORIGIN_VERSION,
        )?;
        let mut models = Vec::with_capacity(file.models.len());
        for (i, m) in file.models.into_iter().enumerate() {
            let terminals = m
                .terminals
                .iter()
                .enumerate()
                .map(|(j, n)| {
                    Terminal::parse(n).map_err(|e| match e {
                        PredictorError::InvalidField { message, .. } => {
                            invalid(format!("models[{i}].terminals[{j}]"), message)
                        }
                        other => other,
                    })
                })
                .collect::<Result<Vec<Terminal>, PredictorError>>()?;
            // Parse against the terminal names (the function list does not restrict parsing).
            let ps = primitive_set(&terminals, &[]);
            let genes = m
                .genes
                .iter()
                .enumerate()
                .map(|(g, text)| {
                    parse_infix(text, &ps).map_err(|e| {
                        invalid(format!("models[{i}].genes[{g}]"), format!("`{text}`: {e}"))
                    })
                })
                .collect::<Result<Vec<_>, PredictorError>>()?;
            if m.weights.len() != genes.len() {
                return Err(invalid(
                    format!("models[{i}].weights"),
                    format!("{} weights for {} genes", m.weights.len(), genes.len()),
                ));
            }
            let model = CraneModel::new(m.output, terminals, genes, m.bias, m.weights).map_err(
                |e| match e {
                    PredictorError::InvalidField { field, message } => {
                        invalid(format!("models[{i}].{field}"), message)
                    }
                    other => other,
                },
            )?;
            let metrics = m
                .metrics
                .into_iter()
                .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
                .collect();
            models.push(StoredModel {
                model,
                metrics,
                origin: m.origin,
            });
        }
        let out = ModelFile {
            kind: file.kind,
            terminal_config: file.terminal_config,
            models,
            settings,
            divergence_bounds: file.divergence_bounds,
            divergence_factor,
        };
        out.check()?;
        Ok(out)
    }

    /// Writes the file atomically ([`narx::write_atomic`]).
    ///
    /// # Errors
    /// As [`ModelFile::to_json`], and [`PredictorError::Io`].
    pub fn save(&self, path: &Path) -> Result<(), PredictorError> {
        Ok(narx::write_atomic(path, self.to_json()?.as_bytes())?)
    }

    /// Reads a model file.
    ///
    /// # Errors
    /// [`PredictorError::Io`] when the file cannot be read, else as [`ModelFile::from_json`].
    pub fn load(path: &Path) -> Result<ModelFile, PredictorError> {
        Self::from_json_named(&read_text(path)?, path)
    }
}
