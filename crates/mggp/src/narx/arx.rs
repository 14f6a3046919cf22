//! The ARX baseline (eqs. 13–14 of the paper) as multi-gene models whose genes are single
//! lagged terminals, fitted by one-step least squares.
//!
//! With orders `n_a`, `n_b` and delay `n_k` (MATLAB's `arx` convention), the model for output
//! `y_j` is
//!
//! `y_j(k) = [θ₀] + Σ_{i=1..n_a} a_i y_j(k−i) + Σ_u Σ_{i=0..n_b−1} b_i u(k−n_k−i)`,
//!
//! uncoupled (eq. 13–14: only `y_j`'s own lags), or coupled (every output's lags
//! `1..n_a`). The paper's ARX is `n_a = n_b = 2`, `n_k = 1`, no bias ([`ArxConfig::paper`]).
//! Because an ARX model *is* a [`Model`], it is predicted, iterated and scored by exactly the
//! same code as the MGGP models ([`Predictor`], [`super::metrics`]).
//!
//! Least squares is [`crate::weights::least_squares`] (column-pivoted QR, rank-deficient
//! columns get weight 0). Without a bias the fit is the same solver on the data mirrored as
//! `[X; −X]`, `[y; −y]`: by that symmetry the optimal intercept is exactly 0 and the weights
//! minimise `‖Xθ − y‖`.

use gp_core::{Symbol, Tree};
use serde::{Deserialize, Serialize};

use super::NarxRun;
use super::data::Regressors;
use super::error::NarxError;
use super::predict::Predictor;
use super::spec::{Channel, Coupling, NarxSpec, Term};
use crate::model::Model;
use crate::weights::{LsFit, least_squares};

/// ARX orders in MATLAB's convention.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArxOrders {
    /// Output lags `1..=na`.
    pub na: usize,
    /// Number of input lags per input.
    pub nb: usize,
    /// Input delay: input lags are `nk..nk + nb`.
    pub nk: usize,
}

impl ArxOrders {
    /// The paper's orders (eqs. 13–14: two output lags, two input lags) with input delay
    /// `nk`: 1 for a plant whose input acts at the next sample, the dead time otherwise (an
    /// ARX that looked at `u(k−1)`, `u(k−2)` of a plant with a dead time of 5 samples would
    /// see no effect of its input at all).
    pub fn paper(nk: usize) -> ArxOrders {
        ArxOrders { na: 2, nb: 2, nk }
    }
}

/// Settings of an ARX fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArxConfig {
    /// The orders.
    pub orders: ArxOrders,
    /// Own output lags only, or every output's.
    pub coupling: Coupling,
    /// Whether the model has a bias `θ₀` (the paper's has none).
    pub bias: bool,
}

impl ArxConfig {
    /// The paper's ARX (eqs. 13–14): `n_a = n_b = 2`, `n_k = 1`, uncoupled, no bias.
    pub fn paper() -> ArxConfig {
        ArxConfig {
            orders: ArxOrders::paper(1),
            coupling: Coupling::Uncoupled,
            bias: false,
        }
    }

    /// The ARX specification over `base`'s channels and constants: the channels get the ARX
    /// lags, the constants stay (so the same runs fit) but no ARX gene uses them.
    ///
    /// # Errors
    /// [`NarxError::InvalidSpec`] when the orders leave a model without a regressor.
    pub fn spec(&self, base: &NarxSpec) -> Result<NarxSpec, NarxError> {
        let o = self.orders;
        let chan = |c: &Channel, lags: Vec<usize>| Channel {
            name: c.name.clone(),
            latex: c.latex.clone(),
            lags,
        };
        NarxSpec::new(
            base.inputs()
                .iter()
                .map(|c| chan(c, (o.nk..o.nk + o.nb).collect()))
                .collect(),
            base.outputs()
                .iter()
                .map(|c| chan(c, (1..=o.na).collect()))
                .collect(),
            base.constants().to_vec(),
            self.coupling,
        )
    }
}

/// A fitted ARX model: one [`Model`] per output over [`ArxModel::spec`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ArxModel {
    spec: NarxSpec,
    models: Vec<Model>,
    fits: Vec<LsFit>,
}

impl ArxModel {
    /// The ARX specification the models are over.
    pub fn spec(&self) -> &NarxSpec {
        &self.spec
    }

    /// One model per output, in output order.
    pub fn models(&self) -> &[Model] {
        &self.models
    }

    /// The least-squares fit of each output (rank, dropped terms, one-step MSE).
    pub fn fits(&self) -> &[LsFit] {
        &self.fits
    }

    /// The coefficients of output `output`'s model by terminal name (the bias as `"bias"`
    /// first when the fit has one).
    ///
    /// # Panics
    /// If `output` is out of range.
    #[track_caller]
    pub fn coefficients(&self, output: usize) -> Vec<(String, f64)> {
        let rs = self.spec.regressors(output);
        let m = &self.models[output];
        let mut out = Vec::new();
        if m.bias() != 0.0 {
            out.push(("bias".to_string(), m.bias()));
        }
        for (g, w) in m.genes().iter().zip(m.weights()) {
            if let Symbol::Var(v) = g.root().symbol() {
                out.push((rs.names()[usize::from(v)].clone(), *w));
            }
        }
        out
    }

    /// A predictor of every output, iterated jointly (for uncoupled models this equals
    /// predicting each output alone).
    ///
    /// # Errors
    /// Never for a fitted model; the signature is [`Predictor::new`]'s.
    pub fn predictor(&self) -> Result<Predictor<'_>, NarxError> {
        let pairs: Vec<(usize, &Model)> = self.models.iter().enumerate().collect();
        Predictor::new(&self.spec, &pairs)
    }
}

/// Fits an ARX model of every output of `base` on `runs` by one-step least squares.
///
/// # Errors
/// [`ArxConfig::spec`]'s, [`Regressors::build`]'s (bad runs, too short runs).
///
/// # Examples
/// Identifying `y(k) = 1.5 y(k−1) − 0.7 y(k−2) + u(k−1) + 0.5 u(k−2)` exactly.
/// ```
/// use mggp::narx::{fit_arx, ArxConfig, Channel, Coupling, NarxRun, NarxSpec};
/// let base = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let u: Vec<f64> = (0..200).map(|k| ((k * 37 % 11) as f64 - 5.0) / 5.0).collect();
/// let mut y = vec![0.0; 200];
/// for k in 2..200 { y[k] = 1.5 * y[k-1] - 0.7 * y[k-2] + u[k-1] + 0.5 * u[k-2]; }
/// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
/// let arx = fit_arx(&base, &runs, &ArxConfig::paper()).unwrap();
/// let c = arx.coefficients(0);
/// assert_eq!(c[0].0, "u(k-1)");
/// let want = [1.0, 0.5, 1.5, -0.7];
/// for ((_, got), want) in c.iter().zip(want) { assert!((got - want).abs() < 1e-9); }
/// ```
pub fn fit_arx(
    base: &NarxSpec,
    runs: &[NarxRun],
    config: &ArxConfig,
) -> Result<ArxModel, NarxError> {
    let spec = config.spec(base)?;
    let mut models = Vec::with_capacity(spec.outputs().len());
    let mut fits = Vec::with_capacity(spec.outputs().len());
    for j in 0..spec.outputs().len() {
        let reg = Regressors::build(&spec, j, runs)?;
        let vars: Vec<usize> = reg
            .spec()
            .terms()
            .iter()
            .enumerate()
            .filter(|(_, t)| !matches!(t, Term::Constant { .. }))
            .map(|(v, _)| v)
            .collect();
        let fit = if config.bias {
            let cols: Vec<&[f64]> = vars.iter().map(|&v| reg.columns()[v].as_slice()).collect();
            least_squares(&cols, reg.target())
        } else {
            let mirror =
                |c: &[f64]| -> Vec<f64> { c.iter().copied().chain(c.iter().map(|v| -v)).collect() };
            let cols: Vec<Vec<f64>> = vars.iter().map(|&v| mirror(&reg.columns()[v])).collect();
            let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let mut fit = least_squares(&refs, &mirror(reg.target()));
            fit.bias = 0.0; // exactly 0 by symmetry, up to round-off
            fit
        };
        let genes = vars
            .iter()
            .map(|&v| Tree::leaf(Symbol::Var(v as u16)))
            .collect();
        models.push(Model::new(genes, fit.bias, fit.weights.clone()));
        fits.push(fit);
    }
    Ok(ArxModel { spec, models, fits })
}

/// Orders to choose an ARX model from ([`select_arx`]).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArxGrid {
    /// Candidate numbers of output lags.
    pub na: Vec<usize>,
    /// Candidate numbers of input lags.
    pub nb: Vec<usize>,
    /// Candidate input delays.
    pub nk: Vec<usize>,
}

impl ArxGrid {
    /// `na, nb ∈ 1..=4` with the delay `dead_time`: 16 models, the orders of most ARX studies.
    pub fn around(dead_time: usize) -> ArxGrid {
        ArxGrid {
            na: (1..=4).collect(),
            nb: (1..=4).collect(),
            nk: vec![dead_time],
        }
    }
}

/// The ARX model chosen by [`select_arx`] and the score of every candidate.
#[derive(Clone, Debug)]
pub struct ArxChoice {
    /// The chosen model.
    pub model: ArxModel,
    /// Its settings.
    pub config: ArxConfig,
    /// Every candidate's orders and score (the mean over outputs of the free-run RMS over the
    /// output's standard deviation; infinity when a free run diverges), in grid order.
    pub scores: Vec<(ArxOrders, f64)>,
}

/// Fits an ARX model for every orders of `grid` on `train` by least squares and keeps the one
/// whose free-run simulation of `score_on` (the estimation data it is chosen on: validation
/// runs, or the training runs themselves) has the lowest mean NRMSE over the outputs: of the
/// candidates within 1 % of the lowest, the one with the fewest lags. Choosing by simulation rather than by the one-step error, which only falls
/// as the orders grow, picks the orders that predict far ahead.
///
/// # Errors
/// An empty grid, runs that do not fit, or [`NarxError::NoData`] when every candidate's free
/// run diverges.
///
/// # Examples
/// ```
/// use mggp::narx::{ArxConfig, ArxGrid, Channel, Coupling, NarxRun, NarxSpec, select_arx};
/// let base = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let u: Vec<f64> = (0..400).map(|k| ((k * 37 % 11) as f64 - 5.0) / 5.0).collect();
/// let mut y = vec![0.0; 400];
/// for k in 3..400 { y[k] = 1.2 * y[k-1] - 0.5 * y[k-2] + 0.1 * y[k-3] + u[k-1]; }
/// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
/// let config = ArxConfig { bias: true, ..ArxConfig::paper() };
/// let choice = select_arx(&base, &runs, &runs, &ArxGrid::around(1), &config).unwrap();
/// assert_eq!(choice.config.orders.na, 3);
/// assert_eq!(choice.scores.len(), 16);
/// ```
pub fn select_arx(
    base: &NarxSpec,
    train: &[NarxRun],
    score_on: &[NarxRun],
    grid: &ArxGrid,
    template: &ArxConfig,
) -> Result<ArxChoice, NarxError> {
    if grid.na.is_empty() || grid.nb.is_empty() || grid.nk.is_empty() {
        return Err(NarxError::InvalidConfig {
            name: "ARX grid",
            value: format!("{grid:?}"),
            expected: "at least one value of na, nb and nk",
        });
    }
    let spread: Vec<f64> = (0..base.outputs().len())
        .map(|o| {
            let var = super::metrics::variance(
                score_on.iter().flat_map(|r| r.outputs[o].iter().copied()),
            );
            if var > 0.0 { var.sqrt() } else { 1.0 }
        })
        .collect();
    let mut fitted = Vec::new();
    let mut scores = Vec::new();
    for &nk in &grid.nk {
        for &na in &grid.na {
            for &nb in &grid.nb {
                let config = ArxConfig {
                    orders: ArxOrders { na, nb, nk },
                    ..*template
                };
                let model = fit_arx(base, train, &config)?;
                let score = model
                    .predictor()
                    .and_then(|p| super::identify::free_run_rms(&p, score_on, 0))
                    .map(|rms| {
                        rms.iter().zip(&spread).map(|(r, s)| r / s).sum::<f64>() / rms.len() as f64
                    })
                    .ok()
                    .filter(|s| s.is_finite())
                    .unwrap_or(f64::INFINITY);
                scores.push((config.orders, score));
                fitted.push((model, config));
            }
        }
    }
    let lowest = scores.iter().map(|(_, s)| *s).fold(f64::INFINITY, f64::min);
    if !lowest.is_finite() {
        return Err(NarxError::NoData {
            reason: "the free run of every ARX candidate diverges".into(),
        });
    }
    // Within 1 % of the lowest (or at round-off level of an exact fit), the fewest parameters.
    let within = lowest * (1.0 + super::identify::PARSIMONY_TOLERANCE) + 1e-12;
    let pick = (0..scores.len())
        .filter(|&i| scores[i].1 <= within)
        .min_by(|&a, &b| {
            let size = |i: usize| scores[i].0.na + scores[i].0.nb;
            size(a)
                .cmp(&size(b))
                .then(scores[a].1.total_cmp(&scores[b].1))
        })
        .unwrap_or(0);
    let (model, config) = fitted.swap_remove(pick);
    Ok(ArxChoice {
        model,
        config,
        scores,
    })
}
