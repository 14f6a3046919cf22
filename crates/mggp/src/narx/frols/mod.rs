//! Polynomial NARX models chosen by forward orthogonal regression with the error reduction
//! ratio (FROLS; Billings, Chen & Korenberg 1989; Billings 2013, *Nonlinear System
//! Identification*, ch. 3), on the same pipeline as the MGGP models: the result is one
//! [`Model`] per output whose genes are monomial trees, so [`Predictor`], the metrics and the
//! horizon refinement serve it unchanged.
//!
//! # Candidates
//! For the model of output `j` the regressors are `x₁..x_n` = [`NarxSpec::regressors`]`(j)`
//! (input lags, output lags — own or all by [`Coupling`] — and run constants). The candidate
//! terms are every monomial `x_a·x_b·…` of degree `1..=d` (combinations with repetition,
//! [`candidate_monomials`]) and, when [`FrolsConfig::constant`] is set, the constant `1`:
//! `C(n + d, d)` terms with the constant (560 for `n = 13`, `d = 3`). With
//! [`FrolsConfig::sqrt_factors`] every regressor also offers the factor `√|x_v|`
//! ([`SQRT_FACTOR`]), no root twice in a monomial. The one-step rows are
//! [`Regressors::build`]'s: pooled over the runs, lags never cross a run boundary.
//!
//! # Selection (ERR)
//! With `y` the one-step target over all `N` rows and `q̂₁..q̂_k` the orthonormalised columns
//! of the terms chosen so far, a candidate column `c` has the orthogonal part
//! `w = c − Σᵢ (q̂ᵢ·c) q̂ᵢ`, and its *error reduction ratio* is
//!
//! `ERR(c) = (w·y)² / ((w·w)(y·y))`,
//!
//! the fraction of `‖y‖²` it would explain beyond the chosen terms (Billings 2013, eq. 3.29).
//! Each step takes the candidate of largest ERR (ties: the first in candidate order). Its
//! column is orthogonalised explicitly by modified Gram–Schmidt, twice ("twice is enough",
//! Giraud, Langou & Rozložník 2005), so the `q̂ᵢ` are orthonormal to round-off; the residual
//! `r ← r − (q̂·r) q̂` is updated the same way and the recorded ERR of the chosen term is
//! `(q̂·r)²/‖y‖²`. The sum of the ERR values is `1 − ESR`, `ESR = ‖r‖²/‖y‖²` the
//! error-to-signal ratio: at most 1.
//!
//! *How the other candidates are scored.* Their orthogonal parts are never formed: because the
//! `q̂ᵢ` are orthonormal, `w·w = ‖c‖² − Σᵢ (q̂ᵢ·c)²` and `w·y = c·y − Σᵢ (q̂ᵢ·c)(q̂ᵢ·y)`, the
//! same numbers MGS would give in exact arithmetic, so each step costs one dot product
//! `q̂ₖ·c` per candidate. Those dot products are computed on the fly from the `n` regressor
//! columns, in chunks of [`CHUNK_ROWS`] rows: a monomial of degree `e` is its parent of degree
//! `e − 1` times one regressor, so with the parents' values `P` (all monomials of degree
//! `< d`) and `xq_v = x_v ⊙ q̂ₖ` for the chunk, `q̂ₖ·c = Σ P_parent ⊙ xq_v`, both vectors in the
//! L1 cache; the candidate matrix (107 MB for 560 candidates × 24 000 rows) is never stored.
//!
//! *Dependent candidates.* A candidate whose orthogonal part has `‖w‖ ≤ DEPENDENCE_RTOL·‖c‖`
//! ([`DEPENDENCE_RTOL`]) is skipped from then on: it is (numerically) a combination of the
//! chosen terms, e.g. a run constant that is the same in every run next to the constant term,
//! or an all-zero column. The test is made on the downdated norm for every candidate and again
//! on the explicit `w` of the one chosen.
//!
//! # Selection by simulation error
//! With [`TermScore::SimulationError`] each step scores a candidate by the free run of the
//! model it would make instead of by ERR (the forward part of SEMP, Piroddi & Spinelli 2003,
//! *An identification algorithm for polynomial NARX models based on simulation error
//! minimization*, Int. J. Control 76(17)): the candidate's column is orthogonalised against
//! the chosen ones (modified Gram–Schmidt, twice), the one-step least-squares coefficients of
//! the enlarged set follow from `R θ = Qᵀy`, and that model is run free over every training
//! row (each run started from its measured outputs before its first row). It is for
//! uncoupled specifications only: a coupled model run free alone would read the other
//! output from the data, and a pair chosen that way can diverge when iterated jointly
//! ([`NarxError::InvalidConfig`] for a coupled one). The candidate of smallest free-run sum of
//! squares is taken; a candidate whose free run is not finite or leaves the divergence
//! bounds of the training range ([`crate::narx::DEFAULT_DIVERGENCE_FACTOR`] ranges) scores
//! `+∞`, and the path stops when every candidate does. The recorded `esr` is the free-run
//! error over `‖y‖²`, `err` its decrease at that step (negative when the best candidate makes
//! the free run worse), and the criteria use `σ² =` the free-run mean square. With
//! [`FrolsConfig::simulation_window`] `= W` the free run restarts from the measured outputs
//! every `W` rows (windows of a run, the last one shorter): the error of simulations of up
//! to `W` steps, at the cost of one free run; `W = 1` scores the one-step error of the
//! refitted model. The greedy path adds one term at a time, so a model that needs two terms
//! at once to do anything in a free run (a lightly damped oscillation: `y(k-1)` and
//! `y(k-2)` together) may start from the wrong terms; a short window or ERR is then the
//! better score (on the crane's sway it was). One-step
//! prediction error hides what output-error noise and slow drifts do to a model run free;
//! the simulation error sees it, at the price of one free run per candidate and step
//! (candidates in parallel, chosen in candidate order: the path does not depend on the
//! thread count).
//!
//! No centring or scaling: ERR is invariant to the scale of a column, and the constant is a
//! candidate like any other monomial (as in Billings 2013), so its coefficient is the model's
//! bias; without it the bias is 0.
//!
//! # Stopping
//! The path is computed up to [`FrolsConfig::max_terms`] terms (at most `N − 1`), stopping
//! early when every candidate is chosen or dependent, when the best ERR is 0, or when the fit
//! is exact to round-off (`‖r‖ ≤ EXACT_FIT_RTOL·‖y‖`, [`EXACT_FIT_RTOL`]: another term would
//! only fit round-off). With `σ²ₖ = ‖rₖ‖²/N` the residual variance after `k` terms, the
//! [`StopCriterion`]s are (SysIdentPy's forms of the criteria):
//!
//! - AIC (Akaike 1974): `N ln σ²ₖ + 2k`;
//! - BIC (Schwarz 1978): `N ln σ²ₖ + k ln N`;
//! - FPE (Akaike 1969): `N ln σ²ₖ + N ln((N + k)/(N − k))`;
//! - LILC (Hannan & Quinn 1979): `N ln σ²ₖ + 2k ln ln N`;
//!
//! each evaluated along the whole path, the prefix with the smallest value kept (the first on a
//! tie; `σ²` is floored at the smallest positive `f64` so an exact fit scores finitely).
//! [`StopCriterion::ErrThreshold`] stops once `ESR ≤ esr` (Billings' `1 − ΣERR < ρ`);
//! [`StopCriterion::TermCap`] keeps every term of the path.
//!
//! # Coefficients
//! The kept terms' coefficients are the least-squares solution on their columns (the constant
//! as a column of ones), by a Householder QR ([`linalg::Triangle`], the same bits on every
//! CPU) after scaling every column to unit norm.
//! [`FrolsModel::polish`] optionally refines them by Levenberg–Marquardt on the horizon
//! objective (eq. 4), jointly for coupled models.
//!
//! Every step is a fixed sequence of floating-point operations; outputs are fitted in parallel
//! on rayon, each on its own, so the result does not depend on the thread count.
//!
//! # Examples
//! Recovering `y(k) = 0.2 y(k−1) + 0.1 y(k−1) u(k−1) + 0.9 u(k−2)` (SysIdentPy's SISO example).
//! ```
//! use mggp::narx::frols::{fit_frols, FrolsConfig, StopCriterion};
//! use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
//! let spec = NarxSpec::new(vec![Channel::new("u", 1..=2)], vec![Channel::new("y", 1..=2)],
//!                          vec![], Coupling::Uncoupled).unwrap();
//! let u: Vec<f64> = (0..400).map(|k| ((k * 37 % 101) as f64 / 50.0) - 1.0).collect();
//! let mut y = vec![0.0; 400];
//! for k in 2..400 { y[k] = 0.2 * y[k - 1] + 0.1 * y[k - 1] * u[k - 1] + 0.9 * u[k - 2]; }
//! let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
//! let config = FrolsConfig { degree: 2, criterion: StopCriterion::Bic, ..FrolsConfig::default() };
//! let fit = fit_frols(&spec, &runs, &config.validate().unwrap()).unwrap();
//! let out = &fit.outputs()[0];
//! let names = spec.regressors(0).names().to_vec();
//! let terms: Vec<String> = out.terms().iter().map(|s| s.term.name(&names)).collect();
//! assert_eq!(terms, ["u(k-2)", "y(k-1)", "u(k-1)*y(k-1)"]);
//! let c = out.coefficients(&names);
//! assert!((c[2].1 - 0.1).abs() < 1e-9);
//! ```
use gp_core::functions::psqrt;
use nlls::LevenbergMarquardt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::data::{NarxRun, Regressors};
use super::error::NarxError;
use super::objective::{HorizonConfig, HorizonObjective, RefineReport, refine, refine_joint};
use super::predict::Predictor;
use super::spec::{Coupling, NarxSpec};
use crate::model::Model;
use candidates::CandidateSet;
pub(crate) use candidates::{axpy, dot};
use select::select;
use simulation::select_by_simulation;

mod candidates;
mod path;
mod select;
mod simulation;

pub use candidates::{Monomial, SQRT_FACTOR, candidate_monomials};

/// Relative tolerance below which a candidate counts as dependent on the chosen terms: its
/// part orthogonal to them has `‖w‖ ≤ DEPENDENCE_RTOL·‖c‖`. Its coefficient would be amplified
/// by more than `1/DEPENDENCE_RTOL`; and the downdated `‖w‖²/‖c‖²` the scores use carries an
/// absolute error of a few `ε ≈ 1e-16`, far below this tolerance squared (`1e-12`), so the
/// decision is not round-off.
pub const DEPENDENCE_RTOL: f64 = 1e-6;

/// The fit counts as exact once the residual has `‖r‖ ≤ EXACT_FIT_RTOL·‖y‖`; selection stops
/// there because a further term would only fit round-off (on noise-free data the information
/// criteria would otherwise keep adding such terms).
pub const EXACT_FIT_RTOL: f64 = 1e-10;

/// The largest monomial degree [`FrolsConfig::validate`] accepts.
pub const MAX_DEGREE: usize = 8;

/// The default [`FrolsConfig::max_terms`].
pub const DEFAULT_MAX_TERMS: usize = 30;

/// Rows per chunk of the on-the-fly candidate products (fits the parents' values of a
/// degree-3 set over 13 regressors, 105 × 256 × 8 B = 215 kB, in L2 and each pair of operands
/// in L1).
pub const CHUNK_ROWS: usize = 256;
/// When the forward selection stops and which prefix of its path is kept (formulas in the
/// module docs).
///
/// In settings and model files it is snake_case like every other setting (`"aic"`,
/// `{"err_threshold": {"esr": 0.01}}`, `"term_cap"`); the CamelCase names that files written
/// before 2026-12-17 hold (`"Aic"`, `"TermCap"`, …) still load.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopCriterion {
    /// Akaike's information criterion `N ln σ² + 2k` (the default, as in SysIdentPy).
    #[default]
    #[serde(alias = "Aic")]
    Aic,
    /// The Bayesian information criterion `N ln σ² + k ln N`.
    #[serde(alias = "Bic")]
    Bic,
    /// The final prediction error `N ln σ² + N ln((N + k)/(N − k))`.
    #[serde(alias = "Fpe")]
    Fpe,
    /// The law of iterated logarithm criterion `N ln σ² + 2k ln ln N`.
    #[serde(alias = "Lilc")]
    Lilc,
    /// Stop once the error-to-signal ratio `ESR = 1 − ΣERR` is at most `esr` (Billings' `ρ`,
    /// typically `1e-2`..`1e-4` on noisy data); must lie in `(0, 1)`.
    #[serde(alias = "ErrThreshold")]
    ErrThreshold {
        /// The threshold `ρ`.
        esr: f64,
    },
    /// Keep every term up to [`FrolsConfig::max_terms`].
    #[serde(alias = "TermCap")]
    TermCap,
}

impl StopCriterion {
    /// The criterion's value after `k` terms with residual variance `sigma2` on `n` rows;
    /// `None` for the criteria that are not information criteria.
    fn information(self, n: usize, k: usize, sigma2: f64) -> Option<f64> {
        let nf = n as f64;
        let kf = k as f64;
        let fit = nf * sigma2.max(f64::MIN_POSITIVE).ln();
        match self {
            StopCriterion::Aic => Some(fit + 2.0 * kf),
            StopCriterion::Bic => Some(fit + kf * nf.ln()),
            StopCriterion::Fpe => Some(fit + nf * ((nf + kf) / (nf - kf)).ln()),
            StopCriterion::Lilc => Some(fit + 2.0 * kf * nf.ln().ln()),
            StopCriterion::ErrThreshold { .. } | StopCriterion::TermCap => None,
        }
    }
}

/// How each step of the forward selection scores a candidate term (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TermScore {
    /// The error reduction ratio of the one-step prediction (FROLS; the default): fast, one
    /// dot product per candidate and step.
    #[default]
    OneStepErr,
    /// The free-run (simulation) error of the one-step least-squares model with the
    /// candidate added (the forward part of SEMP, Piroddi & Spinelli 2003): one
    /// orthogonalisation and one free run of the training rows per candidate and step, so
    /// several hundred times slower than ERR, but a model that is unstable when run free is
    /// never chosen and the terms are the ones that matter for simulation. Uncoupled
    /// specifications only.
    SimulationError,
}

/// Settings of a FROLS fit: plain data, checked once by [`FrolsConfig::validate`].
///
/// # Examples
/// ```
/// use mggp::narx::frols::{FrolsConfig, StopCriterion};
/// let c = FrolsConfig::default();
/// assert_eq!((c.degree, c.max_terms, c.criterion, c.constant), (3, 30, StopCriterion::Aic, true));
/// assert!(FrolsConfig { degree: 0, ..c.clone() }.validate().is_err());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrolsConfig {
    /// Largest monomial degree `d` (default 3), `1..=MAX_DEGREE`.
    pub degree: usize,
    /// Length of the selection path (default [`DEFAULT_MAX_TERMS`] = 30), at least 1; the
    /// path also stops at `N − 1` terms for `N` rows.
    pub max_terms: usize,
    /// Which prefix of the path is kept (default [`StopCriterion::Aic`]).
    pub criterion: StopCriterion,
    /// Whether the constant `1` is a candidate (default true); its coefficient is the bias.
    pub constant: bool,
    /// How candidates are scored (default [`TermScore::OneStepErr`]; files without the field
    /// load with the default).
    #[serde(default)]
    pub score: TermScore,
    /// Whether every regressor `x_v` also offers the factor `√|x_v|` to the monomials
    /// (default false; files without the field load with the default): the candidates are
    /// the monomials of degree `1..=d` in the `2n` variables `x_v`, `√|x_v|` in which no root
    /// appears twice (`(√|x|)² = |x|` would repeat `x` for data of one sign), e.g.
    /// `u(k-1)·√y(k-1)`, the Torricelli outflow of a tank. A factor `√|x|` is gp-core's
    /// protected square root ([`gp_core::functions::psqrt`]), so the genes are ordinary trees.
    #[serde(default)]
    pub sqrt_factors: bool,
    /// With [`TermScore::SimulationError`]: run free in windows of this many rows, each
    /// restarted from the measured outputs before it, instead of one free run per run (the
    /// default `None`; files without the field load with it). For lightly damped
    /// oscillations a free run of thousands of samples punishes any phase drift more than a
    /// model that predicts nothing, so a window of the horizon that matters (e.g. the `P` of
    /// the objective) scores what the model is for; a window costs nothing extra. At least 1.
    #[serde(default)]
    pub simulation_window: Option<usize>,
}

impl Default for FrolsConfig {
    fn default() -> Self {
        FrolsConfig {
            degree: 3,
            max_terms: DEFAULT_MAX_TERMS,
            criterion: StopCriterion::Aic,
            constant: true,
            score: TermScore::OneStepErr,
            sqrt_factors: false,
            simulation_window: None,
        }
    }
}

impl FrolsConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`NarxError::InvalidConfig`] naming the field: a degree outside `1..=MAX_DEGREE`,
    /// `max_terms = 0`, a simulation window of 0, or an ERR threshold outside `(0, 1)`.
    pub fn validate(&self) -> Result<CheckedFrolsConfig, NarxError> {
        if !(1..=MAX_DEGREE).contains(&self.degree) {
            return Err(NarxError::InvalidConfig {
                name: "degree",
                value: self.degree.to_string(),
                expected: "a monomial degree from 1 to 8",
            });
        }
        if self.max_terms == 0 {
            return Err(NarxError::InvalidConfig {
                name: "max_terms",
                value: "0".into(),
                expected: "at least 1 term",
            });
        }
        if self.simulation_window == Some(0) {
            return Err(NarxError::InvalidConfig {
                name: "simulation_window",
                value: "0".into(),
                expected: "a window of at least 1 row, or none for one free run per run",
            });
        }
        if let StopCriterion::ErrThreshold { esr } = self.criterion
            && !(esr > 0.0 && esr < 1.0)
        {
            return Err(NarxError::InvalidConfig {
                name: "criterion.ErrThreshold.esr",
                value: esr.to_string(),
                expected: "an error-to-signal ratio strictly between 0 and 1",
            });
        }
        Ok(CheckedFrolsConfig(self.clone()))
    }
}

/// A [`FrolsConfig`] that passed [`FrolsConfig::validate`].
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedFrolsConfig(FrolsConfig);

impl CheckedFrolsConfig {
    /// The settings.
    pub fn config(&self) -> &FrolsConfig {
        &self.0
    }
}
/// One step of the selection path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathStep {
    /// The term chosen at this step.
    pub term: Monomial,
    /// Its error reduction ratio: the fraction of `‖y‖²` it explains beyond the earlier terms
    /// (with [`TermScore::SimulationError`]: the decrease of the free-run `esr` at this step,
    /// negative when the free run got worse).
    pub err: f64,
    /// The error-to-signal ratio `‖r‖²/‖y‖² = 1 − ΣERR` after this step (with
    /// [`TermScore::SimulationError`]: the free run's sum of squares over `‖y‖²`).
    pub esr: f64,
    /// The information criterion after this step (`None` for
    /// [`StopCriterion::ErrThreshold`] and [`StopCriterion::TermCap`]).
    pub criterion: Option<f64>,
}

/// The FROLS fit of one output.
#[derive(Clone, Debug, Serialize)]
pub struct FrolsOutput {
    output: usize,
    model: Model,
    path: Vec<PathStep>,
    kept: usize,
    candidates: usize,
    dependent: usize,
    rows: usize,
    ls_mse: f64,
}

impl FrolsOutput {
    /// The output channel this model predicts.
    pub fn output(&self) -> usize {
        self.output
    }

    /// The model: genes are the kept non-constant terms in selection order, the bias is the
    /// constant term's coefficient (0 when it is not kept).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The kept terms, in selection order (a prefix of [`FrolsOutput::path`]).
    pub fn terms(&self) -> &[PathStep] {
        &self.path[..self.kept]
    }

    /// The whole selection path the criterion was evaluated on.
    pub fn path(&self) -> &[PathStep] {
        &self.path
    }

    /// Number of candidate terms.
    pub fn candidates(&self) -> usize {
        self.candidates
    }

    /// Number of candidates skipped as dependent on the chosen terms ([`DEPENDENCE_RTOL`]) by
    /// the end of the path.
    pub fn dependent(&self) -> usize {
        self.dependent
    }

    /// Number of one-step rows (pooled over the runs).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The one-step mean squared error of the least-squares coefficients on the kept terms.
    pub fn ls_mse(&self) -> f64 {
        self.ls_mse
    }

    /// The kept terms and their coefficients (the model's current ones), in selection order,
    /// named by `names` (the output's terminal names).
    ///
    /// # Panics
    /// If a variable has no name.
    #[track_caller]
    pub fn coefficients(&self, names: &[String]) -> Vec<(String, f64)> {
        let mut w = self.model.weights().iter();
        self.terms()
            .iter()
            .map(|s| {
                let c = if s.term.is_constant() {
                    self.model.bias()
                } else {
                    *w.next().expect("one weight per non-constant term")
                };
                (s.term.name(names), c)
            })
            .collect()
    }
}

/// A FROLS model of every output of a [`NarxSpec`].
#[derive(Clone, Debug, Serialize)]
pub struct FrolsModel {
    spec: NarxSpec,
    config: FrolsConfig,
    outputs: Vec<FrolsOutput>,
}

impl FrolsModel {
    /// The specification the models are over.
    pub fn spec(&self) -> &NarxSpec {
        &self.spec
    }

    /// The settings of the fit.
    pub fn config(&self) -> &FrolsConfig {
        &self.config
    }

    /// One fit per output, in output order.
    pub fn outputs(&self) -> &[FrolsOutput] {
        &self.outputs
    }

    /// A predictor of every output, iterated jointly (for uncoupled models the same as each
    /// alone).
    ///
    /// # Errors
    /// Never for a fitted model; the signature is [`Predictor::new`]'s.
    pub fn predictor(&self) -> Result<Predictor<'_>, NarxError> {
        let pairs: Vec<(usize, &Model)> =
            self.outputs.iter().map(|o| (o.output, &o.model)).collect();
        Predictor::new(&self.spec, &pairs)
    }

    /// The same terms with their bias and weights refined by Levenberg–Marquardt on the
    /// horizon objective (eq. 4, [`HorizonObjective`]) over `runs`: each output on its own when
    /// uncoupled ([`refine`]), all outputs jointly when coupled ([`refine_joint`]). The bias is
    /// a parameter there even when the constant term was not kept. The path and
    /// [`FrolsOutput::ls_mse`] still describe the least-squares selection. Never worse on the
    /// objective than the start (see [`refine`]).
    ///
    /// # Errors
    /// [`HorizonObjective::joint`]'s and [`refine`]'s.
    pub fn polish(
        &self,
        runs: &[NarxRun],
        horizon: &HorizonConfig,
        lm: &LevenbergMarquardt,
    ) -> Result<(FrolsModel, Vec<RefineReport>), NarxError> {
        let mut out = self.clone();
        let mut reports = Vec::new();
        match self.spec.coupling() {
            Coupling::Coupled => {
                let pairs: Vec<(usize, &Model)> =
                    self.outputs.iter().map(|o| (o.output, &o.model)).collect();
                let obj = HorizonObjective::joint(&self.spec, runs, &pairs, horizon)?;
                let models: Vec<Model> = self.outputs.iter().map(|o| o.model.clone()).collect();
                let (best, report) = refine_joint(&models, &obj, lm)?;
                for (o, m) in out.outputs.iter_mut().zip(best) {
                    o.model = m;
                }
                reports.push(report);
            }
            Coupling::Uncoupled => {
                for o in &mut out.outputs {
                    let obj = HorizonObjective::new(&self.spec, runs, o.output, &o.model, horizon)?;
                    let (best, report) = refine(&o.model, &obj, lm)?;
                    o.model = best;
                    reports.push(report);
                }
            }
        }
        Ok((out, reports))
    }
}

/// Fits a polynomial NARX model of every output of `spec` on `runs` by FROLS (see the module
/// docs), the outputs in parallel.
///
/// # Errors
/// [`Regressors::build`]'s (bad shapes, NaN or infinite data, runs too short for the lags);
/// [`NarxError::InvalidConfig`] (field `degree`) when a monomial of the data overflows to
/// infinity; [`NarxError::Solver`] if the final least squares gives a non-finite
/// coefficient.
pub fn fit_frols(
    spec: &NarxSpec,
    runs: &[NarxRun],
    config: &CheckedFrolsConfig,
) -> Result<FrolsModel, NarxError> {
    let config = config.config();
    let outputs = (0..spec.outputs().len())
        .into_par_iter()
        .map(|j| {
            let reg = Regressors::build(spec, j, runs)?;
            fit_output(&reg, j, config)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(FrolsModel {
        spec: spec.clone(),
        config: config.clone(),
        outputs,
    })
}

/// Fits the polynomial NARX model of output `output` of `spec` alone (what [`fit_frols`]
/// gives for that output).
///
/// # Errors
/// As [`fit_frols`]; [`NarxError::InvalidSpec`] for an output out of range.
pub fn fit_frols_output(
    spec: &NarxSpec,
    runs: &[NarxRun],
    output: usize,
    config: &CheckedFrolsConfig,
) -> Result<FrolsOutput, NarxError> {
    if output >= spec.outputs().len() {
        return Err(NarxError::InvalidSpec {
            reason: format!(
                "output {output} does not exist, the specification has {} output(s)",
                spec.outputs().len()
            ),
        });
    }
    let reg = Regressors::build(spec, output, runs)?;
    fit_output(&reg, output, config.config())
}

/// FROLS on one output's pooled one-step matrix.
fn fit_output(
    reg: &Regressors,
    output: usize,
    config: &FrolsConfig,
) -> Result<FrolsOutput, NarxError> {
    let cols = reg.column_refs();
    let y = reg.target();
    let set = if config.sqrt_factors {
        CandidateSet::with_sqrt(cols.len(), config.degree, config.constant)
    } else {
        CandidateSet::new(cols.len(), config.degree, config.constant)
    };
    let sel = match config.score {
        TermScore::OneStepErr => {
            // The chunked products read the square roots as variables `n..2n`.
            let roots: Vec<Vec<f64>> = if config.sqrt_factors {
                cols.iter()
                    .map(|c| c.iter().map(|&x| psqrt(x)).collect())
                    .collect()
            } else {
                Vec::new()
            };
            let product_cols: Vec<&[f64]> = cols
                .iter()
                .copied()
                .chain(roots.iter().map(Vec::as_slice))
                .collect();
            select(&set, &product_cols, y, config)?
        }
        TermScore::SimulationError => select_by_simulation(&set, reg, config)?,
    };
    let kept = match config.criterion {
        StopCriterion::ErrThreshold { .. } | StopCriterion::TermCap => sel.path.len(),
        StopCriterion::Aic | StopCriterion::Bic | StopCriterion::Fpe | StopCriterion::Lilc => {
            // The shortest prefix with the smallest criterion (every step has a value).
            let mut best: Option<(usize, f64)> = None;
            for (k, s) in sel.path.iter().enumerate() {
                let v = s.criterion.unwrap_or(f64::INFINITY);
                if best.is_none_or(|(_, b)| v < b) {
                    best = Some((k + 1, v));
                }
            }
            best.map_or(0, |(k, _)| k)
        }
    };
    let terms: Vec<Monomial> = sel.path[..kept].iter().map(|s| s.term.clone()).collect();
    let (coefs, ls_mse) = least_squares_on(&terms, &cols, y)?;
    Ok(FrolsOutput {
        output,
        model: model_of(&terms, &coefs),
        path: sel.path,
        kept,
        candidates: set.len(),
        dependent: sel.dependent,
        rows: y.len(),
        ls_mse,
    })
}

/// The model `Σ cᵢ·termᵢ`: the constant's coefficient is the bias, every other term a gene.
fn model_of(terms: &[Monomial], coefs: &[f64]) -> Model {
    let mut bias = 0.0;
    let mut genes = Vec::new();
    let mut weights = Vec::new();
    for (t, &c) in terms.iter().zip(coefs) {
        match t.tree() {
            None => bias = c,
            Some(g) => {
                genes.push(g);
                weights.push(c);
            }
        }
    }
    Model::new(genes, bias, weights)
}

/// Least squares of `y` on the terms' columns: the Householder triangle of the unit-norm
/// columns and `y` ([`linalg::Triangle`], the same bits on every CPU), then back
/// substitution.
fn least_squares_on(
    terms: &[Monomial],
    cols: &[&[f64]],
    y: &[f64],
) -> Result<(Vec<f64>, f64), NarxError> {
    let n = y.len();
    if terms.is_empty() {
        return Ok((Vec::new(), dot(y, y) / n as f64));
    }
    let values: Vec<Vec<f64>> = terms.iter().map(|t| t.values(cols, n)).collect();
    let scales: Vec<f64> = values.iter().map(|v| dot(v, v).sqrt()).collect();
    let k = terms.len();
    let mut triangle = linalg::Triangle::new(k + 1);
    // Unit-norm columns, a block of rows at a time (one copy of a block, not of the matrix).
    let block = 4 * linalg::GROUP_ROWS;
    let mut unit = vec![0.0; k * block];
    for lo in (0..n).step_by(block) {
        let hi = (lo + block).min(n);
        let len = hi - lo;
        for (j, (v, s)) in values.iter().zip(&scales).enumerate() {
            for (dst, x) in unit[j * len..(j + 1) * len].iter_mut().zip(&v[lo..hi]) {
                *dst = x / s;
            }
        }
        let mut parts: Vec<&[f64]> = unit[..k * len].chunks(len).collect();
        parts.push(&y[lo..hi]);
        triangle.push_rows(&parts);
    }
    let w = k + 1;
    let r = triangle.finish();
    let mut z = r[k * w..k * w + k].to_vec();
    linalg::solve_upper(r, w, k, &mut z);
    let coefs: Vec<f64> = z.iter().zip(&scales).map(|(b, s)| b / s).collect();
    if let Some(j) = coefs.iter().position(|c| !c.is_finite()) {
        return Err(NarxError::Solver(format!(
            "the least-squares coefficient of FROLS term {j} is {}, expected a finite value",
            coefs[j]
        )));
    }
    let mut resid = y.to_vec();
    for (v, &c) in values.iter().zip(&coefs) {
        axpy(&mut resid, -c, v);
    }
    Ok((coefs, dot(&resid, &resid) / n as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kept terms' least squares give the same bits at every SIMD level (the Householder
    /// triangle's fixed order; faer's kernels, used before, rounded differently at each).
    #[test]
    fn coefficients_are_the_same_bits_at_every_simd_level() {
        let n = 1500;
        let x: Vec<f64> = (0..n).map(|k| (k as f64 * 0.013).sin()).collect();
        let z: Vec<f64> = (0..n)
            .map(|k| ((k * 7919) % 113) as f64 / 56.5 - 1.0)
            .collect();
        let y: Vec<f64> = (0..n)
            .map(|k| 0.3 + 0.8 * x[k] - 0.25 * x[k] * z[k] + 0.01 * ((k % 5) as f64 - 2.0))
            .collect();
        let cols: Vec<&[f64]> = vec![&x, &z];
        let terms = vec![
            Monomial::constant(),
            Monomial::new(vec![0]),
            Monomial::new(vec![0, 1]),
            Monomial::new(vec![1, 1]),
        ];
        let bits = |(c, mse): (Vec<f64>, f64)| {
            let mut b: Vec<u64> = c.iter().map(|v| v.to_bits()).collect();
            b.push(mse.to_bits());
            b
        };
        let want = bits(least_squares_on(&terms, &cols, &y).unwrap());
        for level in linalg::SimdLevel::supported() {
            let got = linalg::with_simd_level(level, || least_squares_on(&terms, &cols, &y));
            assert_eq!(bits(got.unwrap()), want, "{level}");
        }
    }

    /// snake_case like every other setting; files written with the CamelCase names load.
    #[test]
    fn criteria_are_snake_case_in_files_and_old_names_still_load() {
        let all = [
            (StopCriterion::Aic, r#""aic""#, r#""Aic""#),
            (StopCriterion::Bic, r#""bic""#, r#""Bic""#),
            (StopCriterion::Fpe, r#""fpe""#, r#""Fpe""#),
            (StopCriterion::Lilc, r#""lilc""#, r#""Lilc""#),
            (StopCriterion::TermCap, r#""term_cap""#, r#""TermCap""#),
            (
                StopCriterion::ErrThreshold { esr: 0.01 },
                r#"{"err_threshold":{"esr":0.01}}"#,
                r#"{"ErrThreshold":{"esr":0.01}}"#,
            ),
        ];
        for (c, new, old) in all {
            assert_eq!(serde_json::to_string(&c).unwrap(), new);
            assert_eq!(serde_json::from_str::<StopCriterion>(new).unwrap(), c);
            assert_eq!(serde_json::from_str::<StopCriterion>(old).unwrap(), c);
        }
        assert!(serde_json::from_str::<StopCriterion>(r#""AIC""#).is_err());
    }

    #[test]
    fn criteria_match_their_formulas() {
        let (n, k, s2) = (1000usize, 7usize, 0.25f64);
        let fit = 1000.0 * 0.25f64.ln();
        let get = |c: StopCriterion| c.information(n, k, s2).unwrap();
        assert!((get(StopCriterion::Aic) - (fit + 14.0)).abs() < 1e-9);
        assert!((get(StopCriterion::Bic) - (fit + 7.0 * 1000f64.ln())).abs() < 1e-9);
        assert!((get(StopCriterion::Fpe) - (fit + 1000.0 * (1007.0f64 / 993.0).ln())).abs() < 1e-9);
        assert!((get(StopCriterion::Lilc) - (fit + 14.0 * 1000f64.ln().ln())).abs() < 1e-9);
        assert!(StopCriterion::TermCap.information(n, k, s2).is_none());
        assert!(
            StopCriterion::Aic
                .information(n, k, 0.0)
                .unwrap()
                .is_finite()
        );
    }

    #[test]
    fn bad_configs_are_errors() {
        let ok = FrolsConfig::default();
        ok.validate().unwrap();
        for bad in [
            FrolsConfig {
                degree: 0,
                ..ok.clone()
            },
            FrolsConfig {
                degree: MAX_DEGREE + 1,
                ..ok.clone()
            },
            FrolsConfig {
                max_terms: 0,
                ..ok.clone()
            },
            FrolsConfig {
                criterion: StopCriterion::ErrThreshold { esr: 0.0 },
                ..ok.clone()
            },
            FrolsConfig {
                criterion: StopCriterion::ErrThreshold { esr: 1.0 },
                ..ok.clone()
            },
            FrolsConfig {
                criterion: StopCriterion::ErrThreshold { esr: f64::NAN },
                ..ok.clone()
            },
        ] {
            assert!(
                matches!(bad.validate(), Err(NarxError::InvalidConfig { .. })),
                "{bad:?}"
            );
        }
    }
}
