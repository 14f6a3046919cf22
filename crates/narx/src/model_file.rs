//! The model file of a generic NARX system (any inputs, outputs and run constants): the
//! specification (channel names, lags, constants, coupling), the sample time, and one model
//! per identified output with its genes as infix text over the regressor names. Versioned;
//! a saved file loads back to bit-identical predictions.
//!
//! ```json
//! { "format": "narx-model", "version": 2, "kind": "mggp", "spec": { … },
//!   "sample_time": 4.0, "seed": 1, "settings": { … },
//!   "models": [ { "output": "y", "genes": ["u(k-1) * y(k-2)", …], "bias": 0.1,
//!                 "weights": [ … ], "metrics": { … } } ],
//!   "divergence_bounds": { "outputs": [ { "midpoint": 2.5, "half_range": 1.5 } ] } }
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
//! the file predicts with the per-sample median of its members' predictions. Files of
//! versions 1 and 2 still load.

use std::collections::BTreeMap;
use std::path::Path;

use gp_core::text::{parse_infix, to_infix};
use mggp::Model;
use mggp::narx::{DivergenceBounds, Ensemble, NarxSpec, Predictor};
use serde::{Deserialize, Serialize};

use crate::error::{Error, invalid};
use crate::files::{FileFormat, read_text, write_atomic};

/// The `format` field of a generic model file.
pub const NARX_FORMAT: &str = "narx-model";

/// The version this build writes; it reads every version from
/// [`NARX_OLDEST_FORMAT_VERSION`] to this one. Version 2 added `divergence_bounds`,
/// version 3 `members`.
pub const NARX_FORMAT_VERSION: u32 = 3;

/// The oldest version this build reads (version 1: no `divergence_bounds`).
pub const NARX_OLDEST_FORMAT_VERSION: u32 = 1;

/// The largest lag a generic model file may give, in samples (the `narx` command line
/// writes lags below 20 000): iterating a model needs this many samples of history.
pub const MAX_FILE_LAG: usize = 1_000_000;

/// The most lags one channel of a generic model file may list.
pub const MAX_FILE_LAGS: usize = 10_000;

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
    /// The settings of the identification as recorded (`null` when none).
    pub settings: serde_json::Value,
    /// The master seed of the identification, if any.
    pub seed: Option<u64>,
    /// The divergence bounds of the training runs, one per output of `spec`
    /// ([`DivergenceBounds::from_runs`]); `None` (a version-1 file): predictions are judged
    /// against the range of the run predicted.
    pub divergence_bounds: Option<DivergenceBounds>,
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
    #[serde(default)]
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
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelV1 {
    output: String,
    genes: Vec<String>,
    bias: f64,
    weights: Vec<f64>,
    #[serde(default)]
    metrics: BTreeMap<String, Option<f64>>,
}

impl NarxModelFile {
    /// The models as `(output, model)` pairs, for [`Predictor::new`].
    pub fn pairs(&self) -> Vec<(usize, &Model)> {
        pairs_of(&self.models)
    }

    /// A predictor of every stored output, iterated jointly; with the file's
    /// [`NarxModelFile::divergence_bounds`] when it has them
    /// ([`Predictor::with_divergence_bounds`]), so a prediction is diverged when it leaves
    /// the training range (times the default divergence factor).
    ///
    /// # Errors
    /// As [`Predictor::new`] and [`Predictor::with_divergence_bounds`] (never for a file
    /// that passed [`NarxModelFile::check`]).
    pub fn predictor(&self) -> Result<Predictor<'_>, Error> {
        self.predictor_of(&self.models)
    }

    fn predictor_of<'m>(&self, models: &'m [NarxStoredModel]) -> Result<Predictor<'m>, Error> {
        let predictor = Predictor::new(&self.spec, &pairs_of(models))?;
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
            seed: self.seed,
            settings: self.settings.clone(),
            models,
            members,
            divergence_bounds: self.divergence_bounds.clone(),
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
    /// use mggp::narx::{Channel, Coupling, NarxSpec};
    /// let spec = NarxSpec::new(vec![Channel::new("pump", [1])], vec![Channel::new("level", 1..=2)],
    ///                          vec![], Coupling::Uncoupled).unwrap();
    /// let gene = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul]).unwrap();
    /// let model = Model::new(vec![gene], 0.1, vec![0.1 + 0.2]);
    /// let file = NarxModelFile { kind: ModelKind::Mggp, spec, sample_time: Some(4.0),
    ///     models: vec![NarxStoredModel { output: 0, model, metrics: Default::default() }],
    ///     members: vec![],
    ///     settings: serde_json::Value::Null, seed: Some(1), divergence_bounds: None };
    /// let text = file.to_json().unwrap();
    /// assert!(text.contains("pump(k-1) * level(k-1)"));
    /// let back = NarxModelFile::from_json(&text).unwrap();
    /// assert_eq!(back.models[0].model.weights()[0].to_bits(), (0.1f64 + 0.2).to_bits());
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
                if c.lags.len() > MAX_FILE_LAGS {
                    return Err(invalid(
                        field(),
                        format!("{} lags, expected at most {MAX_FILE_LAGS}", c.lags.len()),
                    ));
                }
                if let Some(l) = c.lags.iter().find(|&&l| l > MAX_FILE_LAG) {
                    return Err(invalid(
                        field(),
                        format!("lag {l}, expected at most {MAX_FILE_LAG}"),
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
        let models = stored_models(&spec, "models", file.models)?;
        FileFormat::refuse_before("members", !file.members.is_empty(), version, 3)?;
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
            settings: file.settings,
            seed: file.seed,
            divergence_bounds: file.divergence_bounds,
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
            metrics: m
                .metrics
                .into_iter()
                .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
                .collect(),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gp_core::{Symbol, Tree};
    use mggp::narx::{Channel, Coupling, RunConstant};
    use proptest::strategy::Strategy as _;

    /// A valid file: two inputs, a coupled pair of outputs, a run constant.
    fn valid_text() -> String {
        let spec = NarxSpec::new(
            vec![Channel::new("pump", [1, 2]), Channel::new("valve", [3])],
            vec![Channel::new("level", 1..=2), Channel::new("flow", [1])],
            vec![RunConstant::new("area")],
            Coupling::Coupled,
        )
        .unwrap();
        let n = spec.regressors(0).len() as u16;
        let gene = |a: u16, b: u16| {
            Tree::from_postfix(&[Symbol::Var(a), Symbol::Var(b), Symbol::Aq, Symbol::Sqrt]).unwrap()
        };
        let models = (0..2)
            .map(|o| NarxStoredModel {
                output: o,
                model: Model::new(
                    vec![gene(0, n - 1), gene(2, 1), Tree::leaf(Symbol::Const(-0.25))],
                    0.1 * o as f64,
                    vec![0.5, -1.5e-3, 2.0],
                ),
                metrics: [("horizon_mse".to_string(), 0.01)].into_iter().collect(),
            })
            .collect::<Vec<_>>();
        // A second member: the same genes at other weights.
        let member = models
            .iter()
            .map(|m: &NarxStoredModel| NarxStoredModel {
                model: Model::new(m.model.genes().to_vec(), -0.5, vec![0.25, 1e-3, -1.0]),
                ..m.clone()
            })
            .collect();
        NarxModelFile {
            kind: ModelKind::Mggp,
            spec,
            sample_time: Some(0.5),
            models,
            members: vec![member],
            settings: serde_json::json!({"population": 10}),
            seed: Some(3),
            divergence_bounds: Some(
                DivergenceBounds::new(vec![
                    mggp::narx::OutputBounds {
                        midpoint: 0.25,
                        half_range: 1.5e-3,
                    },
                    mggp::narx::OutputBounds {
                        midpoint: -2.0,
                        half_range: 0.1 + 0.2,
                    },
                ])
                .unwrap(),
            ),
        }
        .to_json()
        .unwrap()
    }

    /// Further members must predict the first member's outputs in its order, and only a
    /// version-3 file may have them; the ensemble of a file predicts the median.
    #[test]
    fn members_are_checked_and_versioned() {
        let text = valid_text();
        let file = NarxModelFile::from_json(&text).unwrap();
        assert!(file.is_ensemble());
        let mut swapped = file.clone();
        swapped.members[0].reverse();
        let e = swapped.check().unwrap_err().to_string();
        assert!(
            e.contains("members[0]") && e.contains("[flow, level]"),
            "{e}"
        );
        let mut short = file.clone();
        short.members[0].pop();
        assert!(short.check().is_err());
        let v2 = text.replace("\"version\": 3", "\"version\": 2");
        let e = NarxModelFile::from_json(&v2).unwrap_err().to_string();
        assert!(e.contains("added in version 3"), "{e}");
        let single = NarxModelFile {
            members: vec![],
            ..file.clone()
        };
        assert!(!single.is_ensemble());
        assert!(!single.to_json().unwrap().contains("\"members\""));
        assert_eq!(file.ensemble().unwrap().members().len(), 2);
    }

    #[test]
    fn the_valid_file_round_trips() {
        let text = valid_text();
        let back = NarxModelFile::from_json(&text).unwrap();
        assert_eq!(back.to_json().unwrap(), text);
    }

    #[test]
    fn sizes_are_checked_before_the_spec() {
        let text = valid_text().replacen(
            "\"lags\": [\n          1,",
            "\"lags\": [\n          99999999999,",
            1,
        );
        let e = NarxModelFile::from_json(&text).unwrap_err().to_string();
        assert!(
            e.contains("lag 99999999999, expected at most 1000000"),
            "{e}"
        );
        let mut v: serde_json::Value = serde_json::from_str(&valid_text()).unwrap();
        v["spec"]["inputs"][0]["lags"] = (1..=MAX_FILE_LAGS + 1).collect::<Vec<_>>().into();
        let e = NarxModelFile::from_json(&v.to_string())
            .unwrap_err()
            .to_string();
        assert!(e.contains("`spec.inputs[0].lags`: 10001 lags"), "{e}");
    }

    /// A loaded file is consistent: its models form a predictor and it writes back to a
    /// file that loads to the same text.
    fn check_loaded(file: &NarxModelFile) -> Result<(), proptest::test_runner::TestCaseError> {
        proptest::prop_assert!(file.predictor().is_ok());
        let text = file.to_json().unwrap();
        let again = NarxModelFile::from_json(&text).unwrap();
        proptest::prop_assert_eq!(again.to_json().unwrap(), text);
        Ok(())
    }

    proptest::proptest! {
        /// Any text: a consistent file or one short error, never a panic.
        #[test]
        fn arbitrary_text_never_panics(text in "\\PC{0,300}") {
            match NarxModelFile::from_json(&text) {
                Ok(f) => check_loaded(&f)?,
                Err(e) => proptest::prop_assert!(e.to_string().len() < 600),
            }
        }

        /// The valid file with a few characters replaced, inserted or deleted: a consistent
        /// file or one short error, never a panic.
        #[test]
        fn mutated_files_never_panic(
            edits in proptest::collection::vec((0usize..4000, 0u8..3, proptest::char::any()), 1..4),
        ) {
            let mut chars: Vec<char> = valid_text().chars().collect();
            for (at, op, c) in edits {
                let at = at % chars.len();
                match op {
                    0 => chars[at] = c,
                    1 => chars.insert(at, c),
                    _ => { chars.remove(at); }
                }
            }
            let text: String = chars.into_iter().collect();
            match NarxModelFile::from_json(&text) {
                Ok(f) => check_loaded(&f)?,
                Err(e) => {
                    let e = e.to_string();
                    proptest::prop_assert!(e.len() < 600, "{} bytes: {}", e.len(), e);
                }
            }
        }

        /// One JSON value of the valid file replaced by an arbitrary one (a number, a
        /// string, a list, an object): a consistent file or an error naming what is wrong.
        #[test]
        fn a_replaced_value_is_accepted_or_refused(
            pick in 0usize..1000,
            replacement in proptest::prop_oneof![
                proptest::num::f64::ANY.prop_map(|x| serde_json::json!(x)),
                proptest::num::i64::ANY.prop_map(|x| serde_json::json!(x)),
                "\\PC{0,20}".prop_map(|s| serde_json::json!(s)),
                "[a-z(),+*0-9 .-]{0,30}".prop_map(|s| serde_json::json!(s)),
                proptest::collection::vec(0u64..5, 0..4).prop_map(|v| serde_json::json!(v)),
                proptest::strategy::Just(serde_json::json!(null)),
                proptest::strategy::Just(serde_json::json!({})),
            ],
        ) {
            let mut v: serde_json::Value = serde_json::from_str(&valid_text()).unwrap();
            let mut slots = Vec::new();
            collect_pointers(&v, String::new(), &mut slots);
            let at = &slots[pick % slots.len()];
            *v.pointer_mut(at).unwrap() = replacement;
            match NarxModelFile::from_json(&v.to_string()) {
                Ok(f) => check_loaded(&f)?,
                Err(e) => {
                    let e = e.to_string();
                    proptest::prop_assert!(e.len() < 600, "{} bytes: {}", e.len(), e);
                }
            }
        }
    }

    /// JSON pointers of every value below `v`.
    fn collect_pointers(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    let p = format!("{at}/{}", k.replace('~', "~0").replace('/', "~1"));
                    out.push(p.clone());
                    collect_pointers(x, p, out);
                }
            }
            serde_json::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    let p = format!("{at}/{i}");
                    out.push(p.clone());
                    collect_pointers(x, p, out);
                }
            }
            _ => {}
        }
    }
}
