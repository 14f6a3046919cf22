//! Divergence bounds: when a prediction counts as diverged (see the module docs of `predict`).

use serde::{Deserialize, Serialize};

use crate::narx::data::{NarxRun, validate_runs};
use crate::narx::error::NarxError;
use crate::narx::spec::NarxSpec;

/// `(min, max)` of output `output`'s measured samples over `runs` (`(+∞, −∞)` when there are
/// none).
pub(super) fn measured_range(runs: &[NarxRun], output: usize) -> (f64, f64) {
    runs.iter()
        .flat_map(|r| r.outputs[output].iter().copied())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        })
}

/// The smallest range a divergence bound uses, `1e-9·max(1, |lo|, |hi|)`: a constant output
/// (range 0) would otherwise call every prediction that is not exactly the constant diverged.
pub(crate) fn range_floor(lo: f64, hi: f64) -> f64 {
    1e-9 * lo.abs().max(hi.abs()).max(1.0)
}

/// The divergence bound of one output: predictions farther than `divergence_factor × 2 ×
/// half_range` from `midpoint` are diverged (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OutputBounds {
    /// Middle of the measured range, `(max + min) / 2`.
    pub midpoint: f64,
    /// Half the measured range, `(max − min) / 2`; finite and `> 0`.
    pub half_range: f64,
}

/// Divergence bounds fixed beforehand, one [`OutputBounds`] per output channel of a
/// [`NarxSpec`] (in the specification's order), so that runs other than the training runs
/// (validation, test, a prediction in real time) are judged against the same range as the
/// training runs instead of their own (see the module docs and
/// [`Predictor::with_divergence_bounds`](super::Predictor::with_divergence_bounds)).
///
/// Built by [`DivergenceBounds::from_runs`] or checked by [`DivergenceBounds::new`]; a file
/// is checked the same way when it is read (serde), so every value held is finite with a
/// half-range `> 0`.
///
/// # Examples
/// ```
/// use mggp::narx::{Channel, Coupling, DivergenceBounds, NarxRun, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let run = NarxRun { name: "train".into(), inputs: vec![vec![0.0; 4]],
///                     outputs: vec![vec![1.0, 3.0, 2.0, 5.0]], constants: vec![] };
/// let b = DivergenceBounds::from_runs(&spec, &[run]).unwrap();
/// assert_eq!(b.outputs()[0].midpoint, 3.0);
/// assert_eq!(b.outputs()[0].half_range, 2.0);
/// let json = serde_json::to_string(&b).unwrap();
/// assert_eq!(serde_json::from_str::<DivergenceBounds>(&json).unwrap(), b);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "UncheckedBounds", into = "UncheckedBounds")]
pub struct DivergenceBounds {
    pub(super) outputs: Vec<OutputBounds>,
}

/// The serialised form of [`DivergenceBounds`], checked on the way in.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct UncheckedBounds {
    outputs: Vec<OutputBounds>,
}

impl TryFrom<UncheckedBounds> for DivergenceBounds {
    type Error = NarxError;
    fn try_from(raw: UncheckedBounds) -> Result<Self, NarxError> {
        DivergenceBounds::new(raw.outputs)
    }
}

impl From<DivergenceBounds> for UncheckedBounds {
    fn from(b: DivergenceBounds) -> Self {
        UncheckedBounds { outputs: b.outputs }
    }
}

impl DivergenceBounds {
    /// Bounds given per output, checked.
    ///
    /// # Errors
    /// [`NarxError::InvalidConfig`] naming the output when a midpoint is not finite or a
    /// half-range is not finite and `> 0`, or when no output is given.
    pub fn new(outputs: Vec<OutputBounds>) -> Result<DivergenceBounds, NarxError> {
        if outputs.is_empty() {
            return Err(NarxError::InvalidConfig {
                name: "divergence_bounds",
                value: "no outputs".into(),
                expected: "one bound per output channel",
            });
        }
        for (j, b) in outputs.iter().enumerate() {
            if !b.midpoint.is_finite() {
                return Err(NarxError::InvalidConfig {
                    name: "divergence_bounds.midpoint",
                    value: format!("output {j}: {}", b.midpoint),
                    expected: "a finite number",
                });
            }
            if !(b.half_range.is_finite() && b.half_range > 0.0) {
                return Err(NarxError::InvalidConfig {
                    name: "divergence_bounds.half_range",
                    value: format!("output {j}: {}", b.half_range),
                    expected: "finite and > 0",
                });
            }
        }
        Ok(DivergenceBounds { outputs })
    }

    /// The bounds of every output channel of `spec` over the measured outputs of `runs`
    /// (usually the training runs): midpoint and half of `max − min` over all their samples.
    ///
    /// A constant output (range 0) gets the range `1e-9·max(1, |max|, |min|)` instead, the
    /// same floor the default bounds use, so that the bounds equal the default ones of the
    /// same runs bit for bit.
    ///
    /// # Errors
    /// A run's validation error ([`validate_runs`]), and [`NarxError::NoData`] when an output
    /// has no sample in any run.
    pub fn from_runs(spec: &NarxSpec, runs: &[NarxRun]) -> Result<DivergenceBounds, NarxError> {
        validate_runs(spec, runs)?;
        let outputs = spec
            .outputs()
            .iter()
            .enumerate()
            .map(|(j, channel)| {
                let (lo, hi) = measured_range(runs, j);
                if lo > hi {
                    return Err(NarxError::NoData {
                        reason: format!(
                            "output `{}` has no sample in the {} runs given, so it has no range",
                            channel.name,
                            runs.len()
                        ),
                    });
                }
                let range = (hi - lo).max(range_floor(lo, hi));
                Ok(OutputBounds {
                    midpoint: 0.5 * (lo + hi),
                    half_range: 0.5 * range,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        DivergenceBounds::new(outputs)
    }

    /// The bounds, one per output channel, in the specification's order.
    pub fn outputs(&self) -> &[OutputBounds] {
        &self.outputs
    }

    /// Whether these bounds have one entry per output of `spec`.
    pub(crate) fn check_outputs(&self, spec: &NarxSpec) -> Result<(), NarxError> {
        let n = spec.outputs().len();
        if self.outputs.len() == n {
            Ok(())
        } else {
            Err(NarxError::ModelMismatch {
                reason: format!(
                    "divergence bounds for {} outputs, the specification has {n}",
                    self.outputs.len()
                ),
            })
        }
    }
}
