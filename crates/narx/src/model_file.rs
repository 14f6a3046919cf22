//! The model file of a generic NARX system (any inputs, outputs and run constants): the
//! specification (channel names, lags, constants, coupling), the sample time, and one model
//! per identified output with its genes as infix text over the regressor names. Versioned;
//! a saved file loads back to bit-identical predictions.
//!
//! ```json
//! { "format": "narx-model", "version": 5, "kind": "mggp", "spec": { … },
//!   "sample_time": 4.0, "settings": { "mggp": { "seed": 1, … }, … },
//!   "models": [ { "output": "y", "genes": ["u(k-1) * y(k-2)", …], "bias": 0.1,
//!                 "weights": [ … ], "origin": "evolved", "metrics": { … } } ],
//!   "divergence_bounds": { "outputs": [ { "midpoint": 2.5, "half_range": 1.5 } ] },
//!   "divergence_factor": 10.0 }
//! ```
//!
//! `divergence_bounds` (added in version 2) holds the range of the training runs' measured
//! outputs, one entry per output of the specification (`mggp::narx::DivergenceBounds`);
//! [`NarxModelFile::predictor`] judges a prediction diverged against it instead of against
//! the range of the run being predicted, which would need that run's future measurements.
//! A file without it (every version-1 file) falls back to the run's own range.
//!
//! `members` (added in version 3) makes the file a median ensemble
//! (`mggp::narx::Ensemble`): each entry lists one further member's models, of the same
//! outputs in the same order as `models` (the first member), over the same specification;
//! the file predicts with the per-sample median of its members' predictions.
//!
//! Version 4 stores `divergence_factor`, the factor the models were fitted and predict with
//! (a prediction is diverged beyond that many training ranges from the middle of the
//! range); older files predict with `mggp::narx::DEFAULT_DIVERGENCE_FACTOR`, as they did. It
//! also stores the seed once, in `settings` (`settings.mggp.seed`, where the identification's
//! settings keep it): an older file's top-level `seed` is read into the settings.
//!
//! Version 5 stores each model's `origin` (`"evolved"`, `"frols"` or `"hybrid"`,
//! `mggp::narx::identify::Origin`): which member of the pipeline's front it is, so a reader
//! knows whether the evolution or the classical identifier produced the chosen model. An
//! MGGP fit writes it for every model (an ensemble for every member's: the file is an
//! ensemble when it has `members`), a FROLS fit writes `"frols"`, an ARX fit none. A file
//! older than version 5 has no origin: [`NarxStoredModel::origin`] is `None`, *unknown*
//! (such a file may hold a FROLS candidate or hybrid chosen by the pipeline). Files of
//! versions 1 to 4 still load.

use std::collections::BTreeMap;
use std::path::Path;

use gp_core::text::{parse_infix, to_infix};
use mggp::Model;
use mggp::narx::identify::Origin;
use mggp::narx::{DivergenceBounds, Ensemble, NarxSpec, Predictor};
use serde::{Deserialize, Serialize};

use crate::error::{Error, invalid};
use crate::files::{FileFormat, read_text, write_atomic};

/// The `format` field of a generic model file.
pub const NARX_FORMAT: &str = "narx-model";

/// The version this build writes; it reads every version from
/// [`NARX_OLDEST_FORMAT_VERSION`] to this one. Version 2 added `divergence_bounds`,
/// version 3 `members`, version 4 `divergence_factor` (and the seed only in `settings`),
/// version 5 each model's `origin`.
pub const NARX_FORMAT_VERSION: u32 = 5;

/// The version that added each model's `origin`.
const ORIGIN_VERSION: u32 = 5;

/// The version that added `divergence_factor` and stores the seed once, in `settings`.
const FACTOR_VERSION: u32 = 4;

/// Where the settings of an identification (`mggp::narx::identify::IdentifyConfig`) keep
/// the seed.
const SEED_POINTER: &str = "/mggp/seed";

/// The oldest version this build reads (version 1: no `divergence_bounds`).
pub const NARX_OLDEST_FORMAT_VERSION: u32 = 1;

/// The largest lag and the largest dead time a command line gives a channel, in samples.
pub const MAX_LAG: usize = 10_000;

/// The largest lag of a channel of a specification, after its dead time (a lag of at most
/// [`MAX_LAG`] shifted by a dead time of at most [`MAX_LAG`]): what a model file may hold.
/// Iterating a model needs this many samples of history.
pub const MAX_SPEC_LAG: usize = 2 * MAX_LAG;

/// The most lags one channel lists, on a command line and in a model file.
pub const MAX_LAGS_PER_CHANNEL: usize = 1000;

/// The generic model file's format: [`NARX_FORMAT`], versions
/// [`NARX_OLDEST_FORMAT_VERSION`]`..=`[`NARX_FORMAT_VERSION`].
const FILE: FileFormat = FileFormat {
    name: NARX_FORMAT,
    oldest: NARX_OLDEST_FORMAT_VERSION,
    current: NARX_FORMAT_VERSION,
};

/// What produced the models of a model file (the generic one and the crane one alike).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Multi-gene genetic programming.
    Mggp,
    /// A least-squares ARX model: genes are single lagged terminals.
    Arx,
    /// A polynomial NARX model chosen by forward orthogonal regression (FROLS): genes are the
    /// kept monomials of the regressors.
    Frols,
}

/// One stored model of a [`NarxModelFile`].
#[derive(Clone, Debug)]
pub struct NarxStoredModel {
    /// The output channel it predicts (index into the specification's outputs).
    pub output: usize,
    /// The model over `spec.regressors(output)`.
    pub model: Model,
    /// Training metrics (name → value; non-finite values are stored as `null`).
    pub metrics: BTreeMap<String, f64>,
    /// Where the model comes from in the pipeline's front (evolved, FROLS or hybrid);
    /// `None` when unknown (a file older than version 5) or not from that pipeline (an ARX
    /// fit).
    pub origin: Option<Origin>,
}

/// The content of a generic model file.
#[derive(Clone, Debug)]
pub struct NarxModelFile {
    /// What produced the models.
    pub kind: ModelKind,
    /// The system: channels with their lags, run constants, coupling.
    pub spec: NarxSpec,
    /// The sample time of the data, when known (seconds or the data's unit).
    pub sample_time: Option<f64>,
    /// The models, at most one per output (the first member of an ensemble).
    pub models: Vec<NarxStoredModel>,
    /// The further members of a median ensemble, each with a model of every output of
    /// [`NarxModelFile::models`] in the same order; empty for a single model.
    pub members: Vec<Vec<NarxStoredModel>>,
    /// The settings of the identification as recorded (`null` when none); an MGGP fit's hold
    /// its seed ([`NarxModelFile::seed`]).
    pub settings: serde_json::Value,
    /// The divergence bounds of the training runs, one per output of `spec`
    /// ([`DivergenceBounds::from_runs`]); `None` (a version-1 file): predictions are judged
    /// against the range of the run predicted.
    pub divergence_bounds: Option<DivergenceBounds>,
    /// A prediction is diverged beyond this many ranges from the middle of the range
    /// (`mggp::narx::Predictor::with_divergence_factor`): the factor the models were fitted
    /// with, [`mggp::narx::DEFAULT_DIVERGENCE_FACTOR`] for a file older than version 4.
    pub divergence_factor: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FileJson {
    format: String,
    version: u32,
    kind: ModelKind,
    spec: NarxSpec,
    #[serde(default)]
    sample_time: Option<f64>,
    /// Versions 1 to 3: the seed, also in the settings (version 4: only there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    seed: Option<u64>,
    #[serde(default)]
    settings: serde_json::Value,
    models: Vec<ModelV1>,
    /// Version 3 on: the further members of an ensemble.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    members: Vec<Vec<ModelV1>>,
    /// Version 2 on; checked by `DivergenceBounds`'s own deserialisation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    divergence_bounds: Option<DivergenceBounds>,
    /// Version 4 on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    divergence_factor: Option<f64>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelV1 {
    output: String,
    genes: Vec<String>,
    bias: f64,
    weights: Vec<f64>,
    /// Version 5 on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    origin: Option<Origin>,
    #[serde(default)]
    metrics: BTreeMap<String, Option<f64>>,
}

impl NarxModelFile {
    /// The master seed of the identification, as its settings record it (`None` for a
    /// baseline, which draws no random number).
    pub fn seed(&self) -> Option<u64> {
        FileFormat::seed(&self.settings, SEED_POINTER)
    }

    /// The models as `(output, model)` pairs, for [`Predictor::new`].
    pub fn pairs(&self) -> Vec<(usize, &Model)> {
        pairs_of(&self.models)
    }

    /// A predictor of every stored output, iterated jointly; with the file's
    /// [`NarxModelFile::divergence_bounds`] when it has them
    /// ([`Predictor::with_divergence_bounds`]), so a prediction is diverged when it leaves
    /// the training range times the file's [`NarxModelFile::divergence_factor`].
    ///
    /// # Errors
    /// As [`Predictor::new`] and [`Predictor::with_divergence_bounds`] (never for a file
    /// that passed [`NarxModelFile::check`]).
    pub fn predictor(&self) -> Result<Predictor<'_>, Error> {
        self.predictor_of(&self.models)
    }

    fn predictor_of<'m>(&self, models: &'m [NarxStoredModel]) -> Result<Predictor<'m>, Error> {
        let predictor = Predictor::new(&self.spec, &pairs_of(models))?
            .with_divergence_factor(self.divergence_factor);
        Ok(match &self.divergence_bounds {
            Some(b) => predictor.with_divergence_bounds(b.clone())?,
            None => predictor,
        })
    }

    /// Every member's models, the first member ([`NarxModelFile::models`]) first.
    pub fn all_members(&self) -> impl Iterator<Item = &[NarxStoredModel]> {
        std::iter::once(self.models.as_slice()).chain(self.members.iter().map(Vec::as_slice))
    }

    /// Whether the file is an ensemble of more than one member.
    pub fn is_ensemble(&self) -> bool {
        !self.members.is_empty()
    }

    /// The file's predictor: the median ensemble of its members, each with the file's
    /// divergence bounds as in [`NarxModelFile::predictor`]. A file of one member predicts
    /// exactly as its [`NarxModelFile::predictor`].
    ///
    /// # Errors
    /// As [`NarxModelFile::predictor`] (never for a file that passed
    /// [`NarxModelFile::check`]).
    pub fn ensemble(&self) -> Result<Ensemble<'_>, Error> {
        let members = self
            .all_members()
            .map(|m| self.predictor_of(m))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Ensemble::new(members)?)
    }

    /// Checks that every model fits the specification, no output repeats, weights are
    /// finite, the models form a predictor (a coupled model needs its partners), every
    /// further member predicts the outputs of `models` in the same order, and the
    /// divergence bounds, if any, have one entry per output of the specification.
    ///
    /// # Errors
    /// [`Error::InvalidField`] naming the model or `divergence_bounds`.
    pub fn check(&self) -> Result<(), Error> {
        if self.models.is_empty() {
            return Err(invalid("models", "no model, expected at least one"));
        }
        if let Some(ts) = self.sample_time
            && !(ts.is_finite() && ts > 0.0)
        {
            return Err(invalid(
                "sample_time",
                format!("{ts}, expected a finite value > 0"),
            ));
        }
        FileFormat::divergence_factor(
            Some(self.divergence_factor),
            FACTOR_VERSION,
            FACTOR_VERSION,
        )?;
        self.check_models("models", &self.models)?;
        for (j, member) in self.members.iter().enumerate() {
            let field = format!("members[{j}]");
            let outputs = |ms: &[NarxStoredModel]| ms.iter().map(|m| m.output).collect::<Vec<_>>();
            if outputs(member) != outputs(&self.models) {
                let names = |ms: &[NarxStoredModel]| {
                    ms.iter()
                        .map(|m| {
                            self.spec
                                .outputs()
                                .get(m.output)
                                .map_or("?", |c| c.name.as_str())
                        })
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                return Err(invalid(
                    field,
                    format!(
                        "models of [{}], expected the outputs of `models` in their order: [{}]",
                        names(member),
                        names(&self.models)
                    ),
                ));
            }
            self.check_models(&field, member)?;
        }
        if let Some(b) = &self.divergence_bounds {
            let n = self.spec.outputs().len();
            if b.outputs().len() != n {
                return Err(invalid(
                    "divergence_bounds.outputs",
                    format!(
                        "{} bounds, expected {n} (one per output of the spec)",
                        b.outputs().len()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The checks of [`NarxModelFile::check`] on one member's models, named `field`.
    fn check_models(&self, field: &str, models: &[NarxStoredModel]) -> Result<(), Error> {
        for (i, m) in models.iter().enumerate() {
            if m.output >= self.spec.outputs().len() {
                return Err(invalid(
                    format!("{field}[{i}].output"),
                    "not an output of the spec",
                ));
            }
            if models[..i].iter().any(|o| o.output == m.output) {
                return Err(invalid(
                    field,
                    format!(
                        "two models of output `{}`, expected at most one per output",
                        self.spec.outputs()[m.output].name
                    ),
                ));
            }
            let n = self.spec.regressors(m.output).len();
            if let Some(v) = m
                .model
                .genes()
                .iter()
                .flat_map(|g| g.variables())
                .find(|&v| usize::from(v) >= n)
            {
                return Err(invalid(
                    format!("{field}[{i}].genes"),
                    format!("variable {v} is outside the {n} regressors"),
                ));
            }
            if !(m.model.bias().is_finite() && m.model.weights().iter().all(|w| w.is_finite())) {
                return Err(invalid(
                    format!("{field}[{i}].weights"),
                    "a bias or weight is not finite",
                ));
            }
        }
        Predictor::new(&self.spec, &pairs_of(models)).map_err(|e| invalid(field, e.to_string()))?;
        Ok(())
    }

    /// The file as pretty JSON.
    ///
    /// # Errors
    /// As [`NarxModelFile::check`].
    pub fn to_json(&self) -> Result<String, Error> {
        self.check()?;
        let json = |models: &[NarxStoredModel]| -> Vec<ModelV1> {
            models
                .iter()
                .map(|m| {
                    let ps = self.spec.regressors(m.output).primitive_set();
                    ModelV1 {
                        output: self.spec.outputs()[m.output].name.clone(),
                        genes: m.model.genes().iter().map(|g| to_infix(g, &ps)).collect(),
                        bias: m.model.bias(),
                        weights: m.model.weights().to_vec(),
                        origin: m.origin,
                        metrics: m
                            .metrics
                            .iter()
                            .map(|(k, v)| (k.clone(), v.is_finite().then_some(*v)))
                            .collect(),
                    }
                })
                .collect()
        };
        let models = json(&self.models);
        let members = self.members.iter().map(|m| json(m)).collect();
        let file = FileJson {
            format: NARX_FORMAT.into(),
            version: NARX_FORMAT_VERSION,
            kind: self.kind,
            spec: self.spec.clone(),
            sample_time: self.sample_time,
            seed: None,
            settings: self.settings.clone(),
            models,
            members,
            divergence_bounds: self.divergence_bounds.clone(),
            divergence_factor: Some(self.divergence_factor),
        };
        let mut s =
            serde_json::to_string_pretty(&file).map_err(|e| invalid("<file>", e.to_string()))?;
        s.push('\n');
        Ok(s)
    }

    /// Parses a generic model file, checking the format and version first.
    ///
    /// # Errors
    /// [`Error::ModelJson`] for malformed JSON or a missing/mistyped field,
    /// [`Error::UnsupportedVersion`] for a version outside
    /// [`NARX_OLDEST_FORMAT_VERSION`]`..=`[`NARX_FORMAT_VERSION`],
    /// [`Error::InvalidField`] for a wrong format, an invalid specification, an
    /// unknown output, a gene that does not parse, an inconsistent model, or divergence
    /// bounds of the wrong number of outputs or in a version-1 file. Bounds that are not
    /// finite, or a half-range `<= 0`, are a [`Error::ModelJson`] naming the file,
    /// the line and the output.
    ///
    /// # Examples
    /// ```
    /// use narx::{ModelKind, NarxModelFile, NarxStoredModel};
    /// use gp_core::{Symbol, Tree};
    /// use mggp::Model;
    /// use mggp::narx::identify::Origin;
    /// use mggp::narx::{Channel, Coupling, NarxSpec};
    /// let spec = NarxSpec::new(vec![Channel::new("pump", [1])], vec![Channel::new("level", 1..=2)],
    ///                          vec![], Coupling::Uncoupled).unwrap();
    /// let gene = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul]).unwrap();
    /// let model = Model::new(vec![gene], 0.1, vec![0.1 + 0.2]);
    /// let file = NarxModelFile { kind: ModelKind::Mggp, spec, sample_time: Some(4.0),
    ///     models: vec![NarxStoredModel { output: 0, model, metrics: Default::default(),
    ///                                    origin: Some(Origin::Evolved) }],
    ///     members: vec![], settings: serde_json::json!({"mggp": {"seed": 1}}),
    ///     divergence_bounds: None, divergence_factor: 10.0 };
    /// let text = file.to_json().unwrap();
    /// assert!(text.contains("pump(k-1) * level(k-1)"));
    /// assert!(text.contains(r#""origin": "evolved""#));
    /// let back = NarxModelFile::from_json(&text).unwrap();
    /// assert_eq!(back.models[0].origin, Some(Origin::Evolved));
    /// assert_eq!(back.models[0].model.weights()[0].to_bits(), (0.1f64 + 0.2).to_bits());
    /// assert_eq!(back.seed(), Some(1));
    /// ```
    pub fn from_json(text: &str) -> Result<NarxModelFile, Error> {
        Self::from_json_named(text, Path::new("<memory>"))
    }

    fn from_json_named(text: &str, path: &Path) -> Result<NarxModelFile, Error> {
        let (version, file): (u32, FileJson) = FILE.parse(text, path)?;
        FileFormat::refuse_before(
            "divergence_bounds",
            file.divergence_bounds.is_some(),
            version,
            2,
        )?;
        // The specification is checked again as if built by hand, its sizes first.
        let s = file.spec;
        for (kind, channels) in [("inputs", s.inputs()), ("outputs", s.outputs())] {
            for (i, c) in channels.iter().enumerate() {
                let field = || format!("spec.{kind}[{i}].lags");
                if c.lags.len() > MAX_LAGS_PER_CHANNEL {
                    return Err(invalid(
                        field(),
                        format!(
                            "{} lags, expected at most {MAX_LAGS_PER_CHANNEL}",
                            c.lags.len()
                        ),
                    ));
                }
                if let Some(l) = c.lags.iter().find(|&&l| l > MAX_SPEC_LAG) {
                    return Err(invalid(
                        field(),
                        format!("lag {l}, expected at most {MAX_SPEC_LAG}"),
                    ));
                }
            }
        }
        let spec = NarxSpec::new(
            s.inputs().to_vec(),
            s.outputs().to_vec(),
            s.constants().to_vec(),
            s.coupling(),
        )
        .map_err(|e| invalid("spec", e.to_string()))?;
        FileFormat::refuse_before("members", !file.members.is_empty(), version, 3)?;
        let has_origin = file
            .models
            .iter()
            .chain(file.members.iter().flatten())
            .any(|m| m.origin.is_some());
        FileFormat::refuse_before("origin", has_origin, version, ORIGIN_VERSION)?;
        let models = stored_models(&spec, "models", file.models)?;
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
        let members = file
            .members
            .into_iter()
            .enumerate()
            .map(|(j, m)| stored_models(&spec, &format!("members[{j}]"), m))
            .collect::<Result<Vec<_>, _>>()?;
        let out = NarxModelFile {
            kind: file.kind,
            spec,
            sample_time: file.sample_time,
            models,
            members,
            settings,
            divergence_bounds: file.divergence_bounds,
            divergence_factor,
        };
        out.check()?;
        Ok(out)
    }

    /// Writes the file atomically.
    ///
    /// # Errors
    /// As [`NarxModelFile::to_json`], and [`Error::Io`].
    pub fn save(&self, path: &Path) -> Result<(), Error> {
        write_atomic(path, self.to_json()?.as_bytes())
    }

    /// Reads a generic model file.
    ///
    /// # Errors
    /// [`Error::Io`], else as [`NarxModelFile::from_json`].
    pub fn load(path: &Path) -> Result<NarxModelFile, Error> {
        Self::from_json_named(&read_text(path)?, path)
    }
}

/// One member's models as `(output, model)` pairs, for [`Predictor::new`].
fn pairs_of(models: &[NarxStoredModel]) -> Vec<(usize, &Model)> {
    models.iter().map(|m| (m.output, &m.model)).collect()
}

/// The models of one member as read from a file, `field` naming it in errors.
fn stored_models(
    spec: &NarxSpec,
    field: &str,
    models: Vec<ModelV1>,
) -> Result<Vec<NarxStoredModel>, Error> {
    let mut out = Vec::with_capacity(models.len());
    for (i, m) in models.into_iter().enumerate() {
        let output = spec.output_index(&m.output).ok_or_else(|| {
            invalid(
                format!("{field}[{i}].output"),
                format!("`{}` is not an output of the spec", m.output),
            )
        })?;
        let ps = spec.regressors(output).primitive_set();
        let genes = m
            .genes
            .iter()
            .enumerate()
            .map(|(g, text)| {
                parse_infix(text, &ps).map_err(|e| {
                    let shown: String = text.chars().take(60).collect();
                    invalid(
                        format!("{field}[{i}].genes[{g}]"),
                        format!("`{shown}`: {e}"),
                    )
                })
            })
            .collect::<Result<Vec<_>, Error>>()?;
        if m.weights.len() != genes.len() {
            return Err(invalid(
                format!("{field}[{i}].weights"),
                format!("{} weights for {} genes", m.weights.len(), genes.len()),
            ));
        }
        out.push(NarxStoredModel {
            output,
            model: Model::new(genes, m.bias, m.weights),
            origin: m.origin,
            metrics: m
                .metrics
                .into_iter()
                .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
                .collect(),
        });
    }
    Ok(out)
}
