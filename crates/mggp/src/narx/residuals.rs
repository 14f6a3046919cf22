//! Residual analysis of a model: the one-step residuals on runs and the correlation tests
//! of Billings (*Nonlinear System Identification*, Wiley 2013, ch. 5; Billings & Voon,
//! *Int. J. Control* 44, 1986) that say whether a model has left structure in its errors.
//!
//! The one-step residual of output `j` at sample `t` is `ε(t) = y_j(t) − ŷ_j(t | t−1)`, the
//! measured output less the one-step-ahead prediction from measured past outputs and inputs
//! ([`one_step_residuals`]). For a model of the right structure the residuals are
//! unpredictable from the past: white and uncorrelated with the inputs. With
//! `a' = a − ā` (means pooled over every run) the normalised correlation is
//!
//! `φ_ab(τ) = Σ_t a'(t) b'(t+τ) / √(Σ_t a'(t)² · Σ_t b'(t)²)`,
//!
//! the sums over every run's samples, a pair `(t, t+τ)` never crossing a run boundary
//! ([`cross_correlation`]; by Cauchy–Schwarz `|φ_ab(τ)| ≤ 1`, and `φ_aa(0) = 1`). With `τ > 0`,
//! `a` leads `b`: `φ_uε(3)` pairs `u(t)` with `ε(t+3)`. The tests, for every output's residual
//! and every input `u` ([`CorrelationKind`]):
//!
//! | test | statistic | should be 0 for | catches |
//! |---|---|---|---|
//! | φ_εε | `φ_εε(τ)` | `τ = 1..L` (`τ = 0` is 1) | missing lags, coloured noise |
//! | φ_uε | `φ_uε(τ)` | `τ = −L..L` | missing (linear) input terms |
//! | φ_u²'ε | `φ_{u²'ε}(τ)`, `u²' = u² − mean(u²)` | `τ = −L..L` | missing even input terms (`u²`) |
//! | φ_u²'ε² | `φ_{u²'ε²'}(τ)` | `τ = −L..L` | missing terms whose square correlates with `u²` (odd terms, `u·y`) |
//! | φ_ε(εu) | `E[ε(t) ε(t−1−τ) u(t−1−τ)]` normalised, `φ_{(εu),ε}(1+τ)` | `τ = 0..L−1` | missing cross terms of inputs with past outputs or residuals (`u·y`, `u·ε`) |
//!
//! (Billings 2013, eq. 5.32–5.36: all five near zero is the sign of an adequate model.)
//!
//! # The rule ([`ResidualConfig`])
//! Under the hypothesis that the statistic is 0, `√N·φ(τ)` is approximately standard
//! normal, so `|φ(τ)| ≤ 1.96/√N` ([`BAND_Z`], `N` the number of residual samples) at each lag
//! with probability 95 %. Even white residuals put one lag in twenty outside that band, so
//! "no lag outside" would fail a correct model most of the time. A test **passes** when both
//! - the number of its `n` tested lags outside the band is at most the critical count
//!   [`critical_count`]`(n, α)`: the smallest `c` with `P(X > c) ≤ α` for `X ~ Binomial(n,
//!   0.05)`, the count of white residuals, at [`ResidualConfig::significance`] `α`
//!   (default [`DEFAULT_SIGNIFICANCE`] = 1 %: 4 of 25 lags, 7 of 51), and
//! - no tested lag is beyond [`ResidualConfig::strong_factor`] times the band (default
//!   [`DEFAULT_STRONG_FACTOR`] = 2, `|√N·φ| > 3.92`, probability ≈ 9·10⁻⁵ per lag for white
//!   residuals, ≈ 0.5 % over 51 lags): a missing term often shows at one or two lags only,
//!   but strongly (a `u·y` term in `φ_ε(εu)` at lag 0).
//!
//! The binomial count treats the lags as independent, which they are for white residuals
//! and an independent input; a correct model then fails a test with probability ≈ 1–1.5 %.
//! [`CorrelationTest`] reports the count outside and the largest `|φ|` beside the band, for
//! a reader who prefers another rule.
//!
//! ```
//! use gp_core::{Symbol, Tree};
//! use mggp::Model;
//! use mggp::narx::residuals::{ResidualConfig, residual_tests};
//! use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec, Predictor};
//! let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
//!                          vec![], Coupling::Uncoupled).unwrap();
//! // y(k) = 0.5 y(k−1) + u(k−1) + e(k), e a deterministic pseudo-random sequence.
//! let noise = |k: usize| ((k * 7919 % 1013) as f64 / 1013.0 - 0.5) * 0.1;
//! let u: Vec<f64> = (0..1000).map(|k| ((k * 104_729 % 997) as f64 / 997.0) - 0.5).collect();
//! let mut y = vec![0.0; 1000];
//! for k in 1..1000 { y[k] = 0.5 * y[k - 1] + u[k - 1] + noise(k); }
//! let run = NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] };
//! let model = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
//!                        0.0, vec![1.0, 0.5]);
//! let p = Predictor::single(&spec, 0, &model).unwrap();
//! let a = residual_tests(&p, &spec, &[run], &ResidualConfig::default()).unwrap();
//! assert_eq!(a.samples, 999);
//! assert_eq!(a.tests.len(), 5); // one output, one input
//! assert!(a.tests.iter().all(|t| t.values.iter().all(|v| v.abs() <= 1.0)));
//! ```

use std::ops::RangeInclusive;

use serde::{Deserialize, Serialize};

use super::NarxRun;
use super::data::validate_runs;
use super::error::NarxError;
use super::predict::{PredictedSeries, Predictor};
use super::spec::NarxSpec;

/// The default largest lag `L` of the correlation tests (MATLAB's `resid` uses 25).
pub const DEFAULT_MAX_LAG: usize = 25;

/// The largest lag a test may ask for.
pub const MAX_CORRELATION_LAG: usize = 10_000;

/// The normal quantile of the 95 % band `±1.96/√N`.
pub const BAND_Z: f64 = 1.96;

/// The default significance of the count of lags outside the band ([`critical_count`]).
pub const DEFAULT_SIGNIFICANCE: f64 = 0.01;

/// The default multiple of the band that no tested lag may exceed for the test to pass.
pub const DEFAULT_STRONG_FACTOR: f64 = 2.0;

/// Settings of the residual tests.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualConfig {
    /// The largest lag `L`: lags `−L..L` (see the module docs for which each test checks).
    pub max_lag: usize,
    /// A test passes only when its count of lags outside the band is at most
    /// [`critical_count`]`(tested, significance)`.
    pub significance: f64,
    /// A test passes only when no tested lag's `|φ|` exceeds this multiple of the band.
    pub strong_factor: f64,
}

impl Default for ResidualConfig {
    fn default() -> ResidualConfig {
        ResidualConfig {
            max_lag: DEFAULT_MAX_LAG,
            significance: DEFAULT_SIGNIFICANCE,
            strong_factor: DEFAULT_STRONG_FACTOR,
        }
    }
}

impl ResidualConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`NarxError::InvalidConfig`] for a lag of 0 or above [`MAX_CORRELATION_LAG`], a
    /// significance outside `(0, 1)`, or a strong factor that is not finite and ≥ 1.
    pub fn validate(&self) -> Result<(), NarxError> {
        if self.max_lag == 0 || self.max_lag > MAX_CORRELATION_LAG {
            return Err(NarxError::InvalidConfig {
                name: "residual test lag",
                value: self.max_lag.to_string(),
                expected: "from 1 to 10000",
            });
        }
        if !(self.significance > 0.0 && self.significance < 1.0) {
            return Err(NarxError::InvalidConfig {
                name: "residual test significance",
                value: self.significance.to_string(),
                expected: "a probability in (0, 1), e.g. 0.01",
            });
        }
        if !(self.strong_factor.is_finite() && self.strong_factor >= 1.0) {
            return Err(NarxError::InvalidConfig {
                name: "residual test strong factor",
                value: self.strong_factor.to_string(),
                expected: "a finite multiple of the band, at least 1",
            });
        }
        Ok(())
    }
}

/// The one-step residuals of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualSeries {
    /// The run's name.
    pub run: String,
    /// The run's sample index of the first residual.
    pub first: usize,
    /// The output channel of each series.
    pub outputs: Vec<usize>,
    /// `values[slot][i] = y(first + i) − ŷ(first + i | first + i − 1)`.
    pub values: Vec<Vec<f64>>,
}

/// The residuals `measured − predicted` of one-step predictions (`one_step[r]` of
/// `runs[r]`, from [`Predictor::one_step`] or an ensemble's `k_step(run, 1)`).
///
/// # Errors
/// [`NarxError::InvalidRun`] when a prediction is not finite (the one-step prediction of
/// the run diverged, so it has no residual), or the two slices differ in length.
pub fn one_step_residuals(
    one_step: &[PredictedSeries],
    runs: &[NarxRun],
) -> Result<Vec<ResidualSeries>, NarxError> {
    if one_step.len() != runs.len() {
        return Err(NarxError::NoData {
            reason: format!(
                "{} one-step predictions for {} runs",
                one_step.len(),
                runs.len()
            ),
        });
    }
    one_step
        .iter()
        .zip(runs)
        .map(|(series, run)| {
            let values = (0..series.values.len())
                .map(|slot| {
                    let measured = series.measured(run, slot);
                    measured
                        .iter()
                        .zip(&series.values[slot])
                        .enumerate()
                        .map(|(i, (y, p))| {
                            if p.is_finite() {
                                Ok(y - p)
                            } else {
                                Err(NarxError::InvalidRun {
                                    run: run.name.clone(),
                                    reason: format!(
                                        "the one-step prediction of output {} diverged at \
                                         sample {}: no residual",
                                        series.outputs[slot],
                                        series.first + i
                                    ),
                                })
                            }
                        })
                        .collect::<Result<Vec<f64>, NarxError>>()
                })
                .collect::<Result<Vec<_>, _>>()?;
            Ok(ResidualSeries {
                run: run.name.clone(),
                first: series.first,
                outputs: series.outputs.clone(),
                values,
            })
        })
        .collect()
}

/// `φ_ab(τ)` for every `τ` of `lags` (module docs), over segments `a[r]`, `b[r]` of equal
/// length (one per run): means pooled over every segment, products only within a segment.
/// When `a` or `b` does not vary (or there are no samples), every value is 0: nothing
/// correlates with a constant.
///
/// # Panics
/// If `a` and `b` have different numbers of segments or a segment pair differs in length.
///
/// # Examples
/// ```
/// use mggp::narx::residuals::cross_correlation;
/// let a = [1.0, -1.0, 2.0, 0.5, -2.0, 0.0];
/// let b = [0.0, 1.0, -1.0, 2.0, 0.5, -2.0]; // a delayed by one sample
/// let r = cross_correlation(&[&a], &[&b], -1..=1);
/// assert!(r[2] > 0.7); // φ_ab(1): a(t) against b(t+1) = a(t)
/// let r = cross_correlation(&[&a], &[&a], 0..=0);
/// assert!((r[0] - 1.0).abs() < 1e-15);
/// ```
#[track_caller]
pub fn cross_correlation(a: &[&[f64]], b: &[&[f64]], lags: RangeInclusive<isize>) -> Vec<f64> {
    assert_eq!(a.len(), b.len(), "cross_correlation: segment counts differ");
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            x.len(),
            y.len(),
            "cross_correlation: segment lengths differ"
        );
    }
    let n: usize = a.iter().map(|s| s.len()).sum();
    let mean = |s: &[&[f64]]| {
        if n == 0 {
            0.0
        } else {
            s.iter().flat_map(|x| x.iter()).sum::<f64>() / n as f64
        }
    };
    let (ma, mb) = (mean(a), mean(b));
    let ss = |s: &[&[f64]], m: f64| {
        s.iter()
            .flat_map(|x| x.iter())
            .map(|v| (v - m) * (v - m))
            .sum::<f64>()
    };
    let denom = (ss(a, ma) * ss(b, mb)).sqrt();
    lags.map(|tau| {
        if !(denom.is_finite() && denom > 0.0) {
            return 0.0;
        }
        let mut acc = 0.0;
        for (x, y) in a.iter().zip(b) {
            let len = x.len() as isize;
            // pairs (t, t + τ) with both in 0..len
            let (lo, hi) = ((-tau).max(0), (len - tau).min(len));
            for t in lo..hi {
                acc += (x[t as usize] - ma) * (y[(t + tau) as usize] - mb);
            }
        }
        (acc / denom).clamp(-1.0, 1.0)
    })
    .collect()
}

/// Which correlation a [`CorrelationTest`] is (module docs' table).
///
/// Written in snake_case, e.g. `"input_residual"` (the capitalised names are read too).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum CorrelationKind {
    /// `φ_εε(τ)`, the residual's autocorrelation; tested at `τ = 1..L`.
    #[serde(alias = "Autocorrelation")]
    Autocorrelation,
    /// `φ_uε(τ)`, input against residual; tested at `τ = −L..L`.
    #[serde(alias = "InputResidual")]
    InputResidual,
    /// `φ_u²'ε(τ)`, the centred squared input against the residual; `τ = −L..L`.
    #[serde(alias = "SquaredInputResidual")]
    SquaredInputResidual,
    /// `φ_u²'ε²(τ)`, the centred squared input against the squared residual; `τ = −L..L`.
    #[serde(alias = "SquaredInputSquaredResidual")]
    SquaredInputSquaredResidual,
    /// `φ_ε(εu)(τ) = E[ε(t) ε(t−1−τ) u(t−1−τ)]` normalised; `τ = 0..L−1`.
    #[serde(alias = "ResidualProduct")]
    ResidualProduct,
}

impl CorrelationKind {
    /// Every kind, in the order [`residual_tests`] reports them.
    pub const ALL: [CorrelationKind; 5] = [
        CorrelationKind::Autocorrelation,
        CorrelationKind::InputResidual,
        CorrelationKind::SquaredInputResidual,
        CorrelationKind::SquaredInputSquaredResidual,
        CorrelationKind::ResidualProduct,
    ];

    /// The statistic's symbol with the input named `input`, as in Billings' book:
    /// `φ_εε`, `φ_uε`, `φ_u²'ε`, `φ_u²'ε²`, `φ_ε(εu)`.
    pub fn symbol(self, input: &str) -> String {
        match self {
            CorrelationKind::Autocorrelation => "φ_εε".into(),
            CorrelationKind::InputResidual => format!("φ_{input}ε"),
            CorrelationKind::SquaredInputResidual => format!("φ_{input}²'ε"),
            CorrelationKind::SquaredInputSquaredResidual => format!("φ_{input}²'ε²"),
            CorrelationKind::ResidualProduct => format!("φ_ε(ε{input})"),
        }
    }

    /// What a failure of the test suggests the model lacks.
    pub fn suggests(self) -> &'static str {
        match self {
            CorrelationKind::Autocorrelation => "output lags or a noise model",
            CorrelationKind::InputResidual => "input terms (lags or dead time)",
            CorrelationKind::SquaredInputResidual => "even nonlinear input terms (u²)",
            CorrelationKind::SquaredInputSquaredResidual => {
                "nonlinear terms whose square follows u² (odd terms, u·y)"
            }
            CorrelationKind::ResidualProduct => "cross terms of the input with past outputs (u·y)",
        }
    }

    /// Whether the kind involves an input.
    pub fn has_input(self) -> bool {
        !matches!(self, CorrelationKind::Autocorrelation)
    }
}

/// One correlation test of one output's residual (and one input).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CorrelationTest {
    /// The statistic.
    pub kind: CorrelationKind,
    /// The output whose residual it tests.
    pub output: usize,
    /// The input, for every kind but the autocorrelation.
    pub input: Option<usize>,
    /// The lags computed, ascending (`−L..L`, or `0..L−1` for [`CorrelationKind::ResidualProduct`]).
    pub lags: Vec<isize>,
    /// `φ` at each lag, in `[−1, 1]`.
    pub values: Vec<f64>,
    /// How many lags the rule looks at (all but `τ ≤ 0` of the autocorrelation).
    pub tested: usize,
    /// How many of those are outside the band.
    pub outside: usize,
    /// The largest `|φ|` over the tested lags.
    pub max_abs: f64,
    /// The most lags that may be outside the band ([`critical_count`]).
    pub allowed: usize,
    /// Whether at most `allowed` tested lags are outside the band and none beyond
    /// [`ResidualConfig::strong_factor`] times it.
    pub passes: bool,
}

/// The result of [`residual_tests`]: every test of every output (and input).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualAnalysis {
    /// `N`, the residual samples pooled over runs (per output; every output has as many).
    pub samples: usize,
    /// The half-width of the 95 % band, `1.96/√N`.
    pub band: f64,
    /// The settings the tests ran with.
    pub config: ResidualConfig,
    /// Per output in the series' order: the autocorrelation, then per input the four input
    /// kinds in [`CorrelationKind::ALL`]'s order.
    pub tests: Vec<CorrelationTest>,
    /// The residuals the tests were computed on.
    pub residuals: Vec<ResidualSeries>,
}

impl ResidualAnalysis {
    /// Whether every test passes.
    pub fn passes(&self) -> bool {
        self.tests.iter().all(|t| t.passes)
    }

    /// The test of `kind` for `output` (and `input`), if computed.
    pub fn get(
        &self,
        kind: CorrelationKind,
        output: usize,
        input: Option<usize>,
    ) -> Option<&CorrelationTest> {
        self.tests
            .iter()
            .find(|t| t.kind == kind && t.output == output && t.input == input)
    }
}

/// The residual tests of `predictor`'s one-step residuals on `runs` ([`analyse`] of
/// [`one_step_residuals`]).
///
/// # Errors
/// The runs' validation errors, [`one_step_residuals`]'s and [`analyse`]'s.
pub fn residual_tests(
    predictor: &Predictor<'_>,
    spec: &NarxSpec,
    runs: &[NarxRun],
    config: &ResidualConfig,
) -> Result<ResidualAnalysis, NarxError> {
    validate_runs(spec, runs)?;
    let one_step = runs
        .iter()
        .map(|r| predictor.one_step(r))
        .collect::<Result<Vec<_>, _>>()?;
    let residuals = one_step_residuals(&one_step, runs)?;
    analyse(spec, runs, residuals, config)
}

/// The correlation tests (module docs) of `residuals` (one per run, from
/// [`one_step_residuals`]) against the inputs of `runs` at the same samples.
///
/// # Errors
/// [`ResidualConfig::validate`]'s; [`NarxError::NoData`] when there are no residuals or
/// fewer samples than `L + 2` in all; [`NarxError::InvalidRun`] when a series does not fit
/// its run.
pub fn analyse(
    spec: &NarxSpec,
    runs: &[NarxRun],
    residuals: Vec<ResidualSeries>,
    config: &ResidualConfig,
) -> Result<ResidualAnalysis, NarxError> {
    config.validate()?;
    validate_runs(spec, runs)?;
    if residuals.len() != runs.len() || residuals.is_empty() {
        return Err(NarxError::NoData {
            reason: format!(
                "{} residual series for {} runs (expected one per run, at least one)",
                residuals.len(),
                runs.len()
            ),
        });
    }
    let slots = residuals[0].values.len();
    for (s, run) in residuals.iter().zip(runs) {
        let fits = s.values.len() == slots
            && s.outputs == residuals[0].outputs
            && s.values
                .iter()
                .all(|v| v.len() == s.values[0].len() && s.first + v.len() <= run.len());
        if !fits {
            return Err(NarxError::InvalidRun {
                run: run.name.clone(),
                reason: "its residual series do not fit the run (outputs or length)".into(),
            });
        }
    }
    let samples: usize = residuals
        .iter()
        .map(|s| s.values.first().map_or(0, Vec::len))
        .sum();
    let l = config.max_lag;
    if slots == 0 || samples < l + 2 {
        return Err(NarxError::NoData {
            reason: format!(
                "{samples} residual samples: the tests at lags up to {l} need at least {}",
                l + 2
            ),
        });
    }
    let band = BAND_Z / (samples as f64).sqrt();
    let li = l as isize;
    let mut tests = Vec::new();
    for slot in 0..slots {
        let output = residuals[0].outputs[slot];
        let eps: Vec<&[f64]> = residuals
            .iter()
            .map(|s| s.values[slot].as_slice())
            .collect();
        let eps2: Vec<Vec<f64>> = eps
            .iter()
            .map(|e| e.iter().map(|v| v * v).collect())
            .collect();
        let eps2: Vec<&[f64]> = eps2.iter().map(Vec::as_slice).collect();
        let lags: Vec<isize> = (-li..=li).collect();
        tests.push(judge(
            CorrelationKind::Autocorrelation,
            output,
            None,
            lags.clone(),
            cross_correlation(&eps, &eps, -li..=li),
            |tau| tau >= 1,
            band,
            config,
        ));
        for input in 0..spec.inputs().len() {
            let u: Vec<&[f64]> = residuals
                .iter()
                .zip(runs)
                .map(|(s, r)| &r.inputs[input][s.first..s.first + s.values[slot].len()])
                .collect();
            let u2: Vec<Vec<f64>> = u
                .iter()
                .map(|x| x.iter().map(|v| v * v).collect())
                .collect();
            let u2: Vec<&[f64]> = u2.iter().map(Vec::as_slice).collect();
            let eu: Vec<Vec<f64>> = eps
                .iter()
                .zip(&u)
                .map(|(e, x)| e.iter().zip(x.iter()).map(|(a, b)| a * b).collect())
                .collect();
            let eu: Vec<&[f64]> = eu.iter().map(Vec::as_slice).collect();
            let all = |_: isize| true;
            for (kind, a, b) in [
                (CorrelationKind::InputResidual, &u, &eps),
                (CorrelationKind::SquaredInputResidual, &u2, &eps),
                (CorrelationKind::SquaredInputSquaredResidual, &u2, &eps2),
            ] {
                tests.push(judge(
                    kind,
                    output,
                    Some(input),
                    lags.clone(),
                    cross_correlation(a, b, -li..=li),
                    all,
                    band,
                    config,
                ));
            }
            // φ_ε(εu)(τ) = φ_{(εu),ε}(1 + τ), τ = 0..L−1.
            tests.push(judge(
                CorrelationKind::ResidualProduct,
                output,
                Some(input),
                (0..li).collect(),
                cross_correlation(&eu, &eps, 1..=li),
                all,
                band,
                config,
            ));
        }
    }
    Ok(ResidualAnalysis {
        samples,
        band,
        config: *config,
        tests,
        residuals,
    })
}

/// Applies the rule (module docs) to one statistic.
#[allow(clippy::too_many_arguments)]
fn judge(
    kind: CorrelationKind,
    output: usize,
    input: Option<usize>,
    lags: Vec<isize>,
    values: Vec<f64>,
    tested_lag: impl Fn(isize) -> bool,
    band: f64,
    config: &ResidualConfig,
) -> CorrelationTest {
    let tested: Vec<f64> = lags
        .iter()
        .zip(&values)
        .filter(|(t, _)| tested_lag(**t))
        .map(|(_, v)| v.abs())
        .collect();
    let outside = tested.iter().filter(|v| **v > band).count();
    let max_abs = tested.iter().copied().fold(0.0, f64::max);
    let allowed = critical_count(tested.len(), config.significance);
    let passes = outside <= allowed && max_abs <= config.strong_factor * band;
    CorrelationTest {
        kind,
        output,
        input,
        lags,
        values,
        tested: tested.len(),
        outside,
        max_abs,
        allowed,
        passes,
    }
}

/// The smallest `c` with `P(X > c) ≤ alpha` for `X ~ Binomial(n, 0.05)`: how many of `n`
/// independent lags of white residuals may fall outside the 95 % band before the count itself
/// is significant at `alpha` (module docs). The probabilities are summed in log space, so
/// any `n` works.
///
/// # Examples
/// ```
/// use mggp::narx::residuals::critical_count;
/// assert_eq!(critical_count(25, 0.01), 4);
/// assert_eq!(critical_count(51, 0.01), 7);
/// assert_eq!(critical_count(0, 0.01), 0);
/// ```
pub fn critical_count(n: usize, alpha: f64) -> usize {
    let p: f64 = 0.05;
    let (lp, lq) = (p.ln(), (1.0 - p).ln());
    // ln C(n, k) by running sums: ln C(n, k) = ln C(n, k−1) + ln(n − k + 1) − ln k.
    let mut ln_c = 0.0;
    let mut cdf = 0.0;
    for c in 0..=n {
        if c > 0 {
            ln_c += ((n - c + 1) as f64).ln() - (c as f64).ln();
        }
        cdf += (ln_c + c as f64 * lp + (n - c) as f64 * lq).exp();
        if 1.0 - cdf <= alpha {
            return c;
        }
    }
    n
}
