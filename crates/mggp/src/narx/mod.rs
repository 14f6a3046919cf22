//! NARX system identification on top of multi-gene models: any system with inputs
//! `u₁..u_a`, outputs `y₁..y_b` and run constants `c₁..c_c`, identified from several runs.
//!
//! # Regressors ([`NarxSpec`], [`Regressors`])
//! A [`NarxSpec`] names the channels and the lags each is seen at, e.g. `u(k−1..k−5)` (or
//! `u(k−5..k−9)` with a dead time) and `y(k−1..k−3)`, plus the run constants (a crane's `m`,
//! `g`, `1/l`, `ts`). The model for output `j` has the terminals, in this order: every input
//! lag, then the output lags — only `y_j`'s own when [`Coupling::Uncoupled`] (the paper), every
//! output's when [`Coupling::Coupled`] — then the constants; [`RegressorSpec::primitive_set`]
//! turns them into a `gp_core::PrimitiveSet` named like `x(k-1)`, `alpha(k-2)` with LaTeX
//! names. The one-step matrix over several [`NarxRun`]s ([`Regressors`]) is column-major and
//! never lets a lag cross a run boundary: run `r` contributes the rows `k ≥ max_lag`.
//!
//! # k-step-ahead prediction ([`Predictor`])
//! `predict(sys, data, K)` in MATLAB's sense: to predict `y(t)`, start at `t − K + 1` from
//! measured past outputs and inputs and iterate the one-step model `K` times, feeding back its
//! own output predictions while the inputs stay measured. `K = 1` is one-step prediction; a
//! single start iterated to the end of the run is free-run simulation. [`Predictor`] computes
//! k-step series, free runs and predictions over horizons `1..P` from every start, *batched*:
//! at each step every gene is evaluated once over a whole segment of consecutive starts
//! (`gp_core`'s `Evaluator`, columns read in place). Coupled models are iterated jointly.
//! A diverging prediction (non-finite, or more than [`DEFAULT_DIVERGENCE_FACTOR`] data ranges
//! from the data) becomes NaN and never panics.
//!
//! # The horizon objective ([`HorizonObjective`])
//! Eq. 4: `J = Σ_s Σ_{h=1..P} (ŷ(s+h−1 | s) − y(s+h−1))² / (N_s·P)` over every start of every
//! training run (or a deterministic subsample, [`StartSelection`]). [`HorizonObjective`] is an
//! `nlls::LeastSquaresProblem` in the parameters `[bias, w₁, …]` whose cost `½Σr²` equals `J`;
//! its Jacobian is exact (forward sensitivities through the recursion, the default) or left to
//! finite differences ([`JacobianMode`]). [`refine`] runs Levenberg–Marquardt from a model's
//! least-squares weights and never returns something worse; a diverging model scores `+∞`.
//!
//! [`HorizonFitness`] plugs this into the MGGP engine as its error objective, refining the
//! weights of the candidates that pass a one-step filter ([`RefineFilter`]).
//!
//! # Metrics ([`Metrics`]) and ARX ([`fit_arx`])
//! Theil's inequality coefficient (the paper's "NMSE"), MSE / variance, R², FIT %, per run and
//! as mean ± std ([`MetricsSummary`]). The ARX baseline ([`fit_arx`]) is a [`crate::Model`] whose
//! genes are single lagged terminals, so it is predicted and scored by the same code.
//!
//! ```
//! use mggp::narx::{fit_arx, ArxConfig, Channel, Coupling, NarxRun, NarxSpec};
//! let spec = NarxSpec::new(vec![Channel::new("u", 1..=5)], vec![Channel::new("y", 1..=3)],
//!                          vec![], Coupling::Uncoupled).unwrap();
//! let u: Vec<f64> = (0..300).map(|k| ((k * 13 % 7) as f64 - 3.0) / 3.0).collect();
//! let mut y = vec![0.0; 300];
//! for k in 2..300 { y[k] = 1.7 * y[k - 1] - 0.8 * y[k - 2] + 0.1 * u[k - 1]; }
//! let runs = [NarxRun { name: "a".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
//! let arx = fit_arx(&spec, &runs, &ArxConfig::paper()).unwrap();
//! let per_run = arx.predictor().unwrap().k_step_metrics(&runs, 10).unwrap();
//! assert!(per_run[0][0].r_squared > 1.0 - 1e-12); // the exact model predicts 10 steps exactly
//! ```
//!
//! # Residual tests ([`residuals`])
//! The one-step residuals of a model on runs, their autocorrelation, their cross-correlation
//! with every input and Billings' nonlinear correlation tests, each with the 95 % band and a
//! pass rule.
//!
//! The user guide is `crates/mggp/docs/narx.md`.

mod arx;
mod data;
mod ensemble;
mod error;
mod fitness;
pub mod frols;
pub mod identify;
mod metrics;
mod objective;
mod predict;
pub mod residuals;
mod scaling;
mod spec;
mod tune;

pub use arx::{
    ArxChoice, ArxConfig, ArxGrid, ArxModel, ArxOrders, MAX_ARX_ORDERS, fit_arx, fit_arx_orders,
    select_arx,
};
pub use data::{NarxRun, Regressors, RowIndex, validate_runs};
pub use ensemble::{Ensemble, LagGrid, MAX_GRID_MEMBERS, embed_model};
pub use error::NarxError;
pub use fitness::{FitnessReport, HorizonFitness, RefineFilter, RefineOrder};
pub use metrics::{
    Metrics, MetricsSummary, fit_percent, mse, normalized_mse, r_squared, theil_inequality,
};
pub use objective::{
    HorizonConfig, HorizonObjective, JacobianMode, RefineReport, STREAMED_RESIDUALS, refine,
    refine_joint,
};
pub use predict::{
    DEFAULT_BLOCK_LEN, DEFAULT_DIVERGENCE_FACTOR, DivergenceBounds, HorizonPrediction,
    OutputBounds, PredictedSeries, Predictor, Segment, StartSelection, Starts,
};
pub use scaling::{ChannelScales, Scaling};
pub use spec::{Channel, Coupling, NarxSpec, RegressorSpec, RunConstant, Term};
pub use tune::{TuneReport, tune_constants};
