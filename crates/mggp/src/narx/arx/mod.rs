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
//!
//! [`select_arx`] chooses the orders from a grid ([`ArxGrid`]) by the free run of the data
//! the choice is made on, with one QR per output and delay for the whole grid (`search.rs`).

mod search;

pub use search::{ArxChoice, ArxGrid, MAX_ARX_ORDERS, fit_arx_orders, select_arx};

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
