//! The ARX order search ([`select_arx`]): every orders `(n_a, n_b)` of a grid fitted by
//! least squares and scored by its free-run simulation of the data it is chosen on.
//!
//! A grid of hundreds of orders on 10⁴–10⁵ samples is affordable because nothing is done
//! per order that is done once per delay:
//!
//! 1. **One QR per output and delay.** The regressors of the largest orders
//!    (`n_a = max na`, `n_b = max nb`) are every smaller order's columns plus more, so the
//!    regressor matrix `X` (rows `k ≥ L`, `L` the grid's largest lag, the same rows for every
//!    order) is built once, its columns centred (with a bias) and scaled to unit norm as
//!    [`crate::least_squares`] does, and `[X̃ ỹ] = Q·R` factored once (Householder, `linalg::Triangle`: the same bits on every CPU).
//!    Because `Q` is orthogonal, for any subset `S` of the columns
//!    `‖X̃_S β − ỹ‖² = ‖R_{:,S} β − r‖² + ρ²` with `r` the first `p` entries of `R`'s last
//!    column and `ρ` its last: each order is a least-squares problem of `p` rows (the size of
//!    the largest model) instead of `N`, solved by a small Householder QR of `R_{:,S}`
//!    (Golub & Van Loan, *Matrix Computations*, 4th ed., §5.3: the QR solution of a column
//!    subset from the factor of the full matrix). Columns are taken in their order, and one
//!    whose part orthogonal to the earlier kept ones is at most
//!    [`crate::RANK_RTOL`] of its norm gets weight 0 (it depends on them).
//! 2. **A linear simulator.** An ARX candidate is scored by its free run on every scoring run,
//!    from sample `L` for every order (so all are scored on the same samples), by a loop of
//!    multiply-adds over its coefficients instead of the general tree predictor; a value
//!    that is not finite or leaves [`super::super::DEFAULT_DIVERGENCE_FACTOR`] times the
//!    run's range around its middle (the rule of a [`super::Predictor`] without fixed
//!    bounds) makes the score infinite.
//!
//! Orders are fitted and scored on rayon, gathered in grid order: the choice does not depend
//! on the thread count. The chosen orders are fitted once more by [`fit_arx`] on their own
//! rows (`k ≥` their largest lag): the model returned is exactly `fit_arx`'s.

use linalg::Triangle;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{ArxConfig, ArxModel, ArxOrders, fit_arx};
use crate::model::Model;
use crate::narx::NarxRun;
use crate::narx::data::{Regressors, validate_runs};
use crate::narx::error::NarxError;
use crate::narx::predict::{DEFAULT_DIVERGENCE_FACTOR, range_floor};
use crate::narx::spec::{NarxSpec, Term};
use crate::weights::{CONSTANT_RTOL, LsFit, RANK_RTOL};

/// The most orders an [`ArxGrid`] holds: each is a small least-squares problem and a free run
/// of every scoring run.
pub const MAX_ARX_ORDERS: usize = 100_000;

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

    /// The orders up to the lags of `spec`: `na ∈ 1..=` the largest output lag, `nb ∈ 1..=`
    /// the largest input lag less the dead time plus one (the input lags `nk..nk + nb`
    /// reach the largest lag of `spec`), and the delay `nk` = [`NarxSpec::dead_time`]. Lags
    /// `u = 1..48`, `y = 1..8` give 8 × 48 = 384 orders.
    ///
    /// # Examples
    /// ```
    /// use mggp::narx::{ArxGrid, Channel, Coupling, NarxSpec};
    /// let spec = NarxSpec::new(vec![Channel::new("u", 3..=7)], vec![Channel::new("y", 1..=2)],
    ///                          vec![], Coupling::Uncoupled).unwrap();
    /// let g = ArxGrid::up_to(&spec);
    /// assert_eq!((g.na, g.nb, g.nk), (vec![1, 2], vec![1, 2, 3, 4, 5], vec![3]));
    /// ```
    pub fn up_to(spec: &NarxSpec) -> ArxGrid {
        let nk = spec.dead_time();
        let largest = |chs: &[crate::narx::Channel]| {
            chs.iter()
                .flat_map(|c| c.lags.iter().copied())
                .max()
                .unwrap_or(1)
        };
        let na = largest(spec.outputs()).max(1);
        let nb = if spec.inputs().is_empty() {
            1
        } else {
            (largest(spec.inputs()) + 1).saturating_sub(nk).max(1)
        };
        ArxGrid {
            na: (1..=na).collect(),
            nb: (1..=nb).collect(),
            nk: vec![nk],
        }
    }

    /// Every orders of the grid, delays outermost, then `na`, then `nb`.
    pub fn orders(&self) -> Vec<ArxOrders> {
        let mut out = Vec::with_capacity(self.len());
        for &nk in &self.nk {
            for &na in &self.na {
                for &nb in &self.nb {
                    out.push(ArxOrders { na, nb, nk });
                }
            }
        }
        out
    }

    /// The number of orders.
    pub fn len(&self) -> usize {
        self.na.len() * self.nb.len() * self.nk.len()
    }

    /// Whether the grid has no orders.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The grid's largest lag, the first row every order is fitted and scored from.
    fn largest_lag(&self) -> usize {
        let max = |v: &[usize]| v.iter().copied().max().unwrap_or(0);
        max(&self.na).max(max(&self.nk) + max(&self.nb).saturating_sub(1))
    }

    fn check(&self) -> Result<(), NarxError> {
        let zero = self.na.contains(&0) || self.nb.contains(&0) || self.nk.contains(&0);
        if self.is_empty() || zero || self.len() > MAX_ARX_ORDERS {
            return Err(NarxError::InvalidConfig {
                name: "ARX grid",
                value: format!(
                    "{} orders (na {:?}, nb {:?}, nk {:?})",
                    self.len(),
                    self.na,
                    self.nb,
                    self.nk
                ),
                expected: "at least one value of na, nb and nk, each ≥ 1, and at most 100000 orders",
            });
        }
        Ok(())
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
    /// output's standard deviation, every candidate simulated from the grid's largest lag;
    /// infinity when a free run diverges), in grid order ([`ArxGrid::orders`]).
    pub scores: Vec<(ArxOrders, f64)>,
}

/// Fits an ARX model for every orders of `grid` on `train` by least squares (see the module
/// docs: one QR per output and delay) and keeps the one whose free-run simulation of
/// `score_on` (the data it is chosen on: validation runs, or the training runs themselves)
/// has the lowest mean NRMSE over the outputs: of the candidates within 1 % of the lowest,
/// the one with the fewest lags. Choosing by simulation rather than by the one-step error,
/// which only falls as the orders grow, picks the orders that predict far ahead. Every
/// candidate is fitted on the rows `k ≥ L` of the training runs and scored from sample `L`
/// of the scoring runs, `L` the grid's largest lag, so all compare on the same samples; the
/// chosen orders are then fitted by [`fit_arx`] on their own rows.
///
/// # Errors
/// An empty grid (or one of more than [`MAX_ARX_ORDERS`] orders, or an order of 0), runs that
/// do not fit, or [`NarxError::NoData`] when no run is longer than the grid's largest lag or
/// every candidate's free run diverges.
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
    grid.check()?;
    validate_runs(base, score_on)?;
    let start = grid.largest_lag();
    let fitted = fit_arx_orders(base, train, grid, template)?;
    let spread: Vec<f64> = (0..base.outputs().len())
        .map(|o| {
            let var = crate::narx::metrics::variance(
                score_on.iter().flat_map(|r| r.outputs[o].iter().copied()),
            );
            if var > 0.0 { var.sqrt() } else { 1.0 }
        })
        .collect();
    let scores: Vec<(ArxOrders, f64)> = fitted
        .par_iter()
        .map(|(orders, model)| {
            let law = LinearArx::of(model);
            let score = law
                .free_run_rms(score_on, start)
                .map(|rms| {
                    rms.iter().zip(&spread).map(|(r, s)| r / s).sum::<f64>() / rms.len() as f64
                })
                .filter(|s| s.is_finite())
                .unwrap_or(f64::INFINITY);
            (*orders, score)
        })
        .collect();
    let lowest = scores.iter().map(|(_, s)| *s).fold(f64::INFINITY, f64::min);
    if !lowest.is_finite() {
        return Err(NarxError::NoData {
            reason: "the free run of every ARX candidate diverges".into(),
        });
    }
    // Within 1 % of the lowest (or at round-off level of an exact fit), the fewest parameters.
    let within = lowest * (1.0 + crate::narx::identify::PARSIMONY_TOLERANCE) + 1e-12;
    let pick = (0..scores.len())
        .filter(|&i| scores[i].1 <= within)
        .min_by(|&a, &b| {
            let size = |i: usize| scores[i].0.na + scores[i].0.nb;
            size(a)
                .cmp(&size(b))
                .then(scores[a].1.total_cmp(&scores[b].1))
        })
        .unwrap_or(0);
    let config = ArxConfig {
        orders: scores[pick].0,
        ..*template
    };
    let model = fit_arx(base, train, &config)?;
    Ok(ArxChoice {
        model,
        config,
        scores,
    })
}

/// Every orders of `grid` fitted on `train` by least squares on the same rows, `k ≥` the
/// grid's largest lag, with one QR per output and delay (module docs), in grid order
/// ([`ArxGrid::orders`]). Each model equals [`fit_arx`] on those rows up to round-off (the
/// tests check it against `fit_arx` on the runs with their first samples cut).
///
/// # Errors
/// As [`select_arx`].
pub fn fit_arx_orders(
    base: &NarxSpec,
    train: &[NarxRun],
    grid: &ArxGrid,
    template: &ArxConfig,
) -> Result<Vec<(ArxOrders, ArxModel)>, NarxError> {
    grid.check()?;
    let na_max = grid.na.iter().copied().max().unwrap_or(1);
    let nb_max = grid.nb.iter().copied().max().unwrap_or(1);
    let start = grid.largest_lag();
    let mut out = Vec::with_capacity(grid.len());
    for &nk in &grid.nk {
        let full_config = ArxConfig {
            orders: ArxOrders {
                na: na_max,
                nb: nb_max,
                nk,
            },
            ..*template
        };
        let full = full_config.spec(base)?;
        // The rows k ≥ start of every run: cut the runs so that the full specification's own
        // first row is `start`.
        let cut = start - full.max_lag();
        let runs: Vec<NarxRun> = train.iter().map(|r| cut_run(r, cut)).collect();
        let factors = (0..full.outputs().len())
            .map(|j| Factor::of(&full, j, &runs, template.bias))
            .collect::<Result<Vec<_>, _>>()?;
        let orders: Vec<ArxOrders> = grid.orders().into_iter().filter(|o| o.nk == nk).collect();
        let models: Vec<(ArxOrders, ArxModel)> = orders
            .par_iter()
            .map(|&orders| {
                let config = ArxConfig {
                    orders,
                    ..*template
                };
                let spec = config.spec(base)?;
                let (models, fits) = factors.iter().map(|f| f.solve(orders)).unzip();
                Ok((orders, ArxModel { spec, models, fits }))
            })
            .collect::<Result<_, NarxError>>()?;
        out.extend(models);
    }
    Ok(out)
}

/// `run` without its first `cut` samples (no copy of the constants' meaning: they stay).
fn cut_run(run: &NarxRun, cut: usize) -> NarxRun {
    let tail = |v: &Vec<f64>| v.get(cut..).unwrap_or_default().to_vec();
    NarxRun {
        name: run.name.clone(),
        inputs: run.inputs.iter().map(tail).collect(),
        outputs: run.outputs.iter().map(tail).collect(),
        constants: run.constants.clone(),
    }
}

/// The factor `[X̃ ỹ] = Q·R` of one output's regressors at the largest orders of one delay.
struct Factor {
    /// The full specification's terms of the columns (no run constant).
    terms: Vec<Term>,
    /// Per column: its mean (0 without a bias) and the norm it was scaled by; `None` for a
    /// column dropped before the QR (constant or not finite).
    scale: Vec<Option<(f64, f64)>>,
    /// The `(p + 1) × (p + 1)` upper triangular factor ([`Triangle`]), column-major.
    r: Vec<f64>,
    /// The mean of the target (0 without a bias).
    y_mean: f64,
    /// The number of rows `N`.
    rows: usize,
    bias: bool,
}

impl Factor {
    fn of(
        spec: &NarxSpec,
        output: usize,
        runs: &[NarxRun],
        bias: bool,
    ) -> Result<Factor, NarxError> {
        let reg = Regressors::build(spec, output, runs)?;
        let n = reg.len();
        let columns: Vec<(Term, &[f64])> = reg
            .spec()
            .terms()
            .iter()
            .zip(reg.columns())
            .filter(|(t, _)| !matches!(t, Term::Constant { .. }))
            .map(|(t, c)| (*t, c.as_slice()))
            .collect();
        let p = columns.len();
        let y = reg.target();
        let y_mean = if bias { mean(y) } else { 0.0 };
        let mut scale = Vec::with_capacity(p);
        let w = p + 1;
        let mut a = vec![vec![0.0; n]; w];
        for (j, (_, c)) in columns.iter().enumerate() {
            let mu = if bias { mean(c) } else { 0.0 };
            let raw = norm(c.iter().copied());
            let centred = norm(c.iter().map(|v| v - mu));
            if !(raw.is_finite() && centred.is_finite() && centred > CONSTANT_RTOL * raw) {
                scale.push(None);
                continue;
            }
            scale.push(Some((mu, centred)));
            for (dst, v) in a[j].iter_mut().zip(c.iter()) {
                *dst = (v - mu) / centred;
            }
        }
        for (dst, v) in a[p].iter_mut().zip(y) {
            *dst = v - y_mean;
        }
        // The ISA-independent Householder triangle, so the chosen orders and their
        // coefficients are the same bits on every CPU.
        let mut tri = Triangle::new(w);
        let refs: Vec<&[f64]> = a.iter().map(|c| c.as_slice()).collect();
        tri.push_rows(&refs);
        let r = tri.finish().to_vec();
        Ok(Factor {
            terms: columns.iter().map(|(t, _)| *t).collect(),
            scale,
            r,
            y_mean,
            rows: n,
            bias,
        })
    }

    /// The least-squares model of `orders` from the factor: the columns of the smaller
    /// orders' terms, solved on `p` rows.
    fn solve(&self, orders: ArxOrders) -> (Model, LsFit) {
        let keep: Vec<usize> = (0..self.terms.len())
            .filter(|&j| match self.terms[j] {
                Term::Input { lag, .. } => lag < orders.nk + orders.nb,
                Term::Output { lag, .. } => lag <= orders.na,
                Term::Constant { .. } => false,
            })
            .collect();
        let p = self.terms.len();
        let rows = p + 1;
        let z: Vec<f64> = self.r[p * rows..(p + 1) * rows].to_vec();
        let cols: Vec<Option<Vec<f64>>> = keep
            .iter()
            .map(|&j| self.scale[j].map(|_| self.r[j * rows..(j + 1) * rows].to_vec()))
            .collect();
        let (beta, rss) = small_least_squares(cols, z);
        let mut weights = vec![0.0; keep.len()];
        let mut dropped = Vec::new();
        let mut bias = self.y_mean;
        for (slot, (&j, b)) in keep.iter().zip(&beta).enumerate() {
            match (b, self.scale[j]) {
                (Some(b), Some((mu, s))) => {
                    let w = b / s;
                    weights[slot] = w;
                    bias -= w * mu;
                }
                _ => dropped.push(slot),
            }
        }
        if !self.bias {
            bias = 0.0;
        }
        let genes = (0..keep.len())
            .map(|v| gp_core::Tree::leaf(gp_core::Symbol::Var(v as u16)))
            .collect();
        let fit = LsFit {
            bias,
            weights: weights.clone(),
            rank: keep.len() - dropped.len(),
            mse: if self.rows > 0 {
                rss / self.rows as f64
            } else {
                f64::INFINITY
            },
            dropped,
        };
        (Model::new(genes, bias, weights), fit)
    }
}

/// `min ‖Σ_j β_j cols_j − z‖` by Householder QR taking the columns in order; a column whose
/// part orthogonal to the kept ones before it is at most [`RANK_RTOL`] of its norm (or that
/// is `None`) gets `None`. Returns the coefficients and the residual sum of squares (the
/// part of `z` no column reaches).
fn small_least_squares(
    mut cols: Vec<Option<Vec<f64>>>,
    mut z: Vec<f64>,
) -> (Vec<Option<f64>>, f64) {
    let m = z.len();
    let mut pivots: Vec<(usize, usize)> = Vec::new();
    let mut row = 0;
    for j in 0..cols.len() {
        let Some(col) = cols[j].as_ref() else {
            continue;
        };
        if row >= m {
            cols[j] = None;
            continue;
        }
        let whole = norm(col.iter().copied());
        let rest = norm(col[row..].iter().copied());
        if !(rest.is_finite() && rest > RANK_RTOL * whole) {
            cols[j] = None;
            continue;
        }
        // The reflector that maps col[row..] onto −sign(col[row])·rest·e₁.
        let alpha = if col[row] >= 0.0 { -rest } else { rest };
        let mut v: Vec<f64> = col[row..].to_vec();
        v[0] -= alpha;
        let vv: f64 = v.iter().map(|x| x * x).sum();
        let reflect = |x: &mut [f64]| {
            let d: f64 = v.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
            let f = 2.0 * d / vv;
            for (xi, vi) in x.iter_mut().zip(&v) {
                *xi -= f * vi;
            }
        };
        if vv > 0.0 {
            for later in cols[j + 1..].iter_mut().flatten() {
                reflect(&mut later[row..]);
            }
            reflect(&mut z[row..]);
        }
        if let Some(col) = cols[j].as_mut() {
            col[row] = if vv > 0.0 { alpha } else { col[row] };
        }
        pivots.push((j, row));
        row += 1;
    }
    let mut beta = vec![None; cols.len()];
    for (i, &(j, r)) in pivots.iter().enumerate().rev() {
        let mut acc = z[r];
        for &(q, _) in &pivots[i + 1..] {
            if let (Some(col), Some(b)) = (&cols[q], beta[q]) {
                acc -= col[r] * b;
            }
        }
        let d = cols[j].as_ref().map_or(1.0, |c| c[r]);
        beta[j] = Some(acc / d);
    }
    let rss = z[row.min(m)..].iter().map(|x| x * x).sum();
    (beta, rss)
}

/// One lagged term of a linear law: `(channel, lag, weight)`.
type LinearTerm = (usize, usize, f64);

/// An ARX model as its coefficients per output, for the linear free run.
struct LinearArx {
    /// Per output of the specification, in its order: the bias, the input terms and the
    /// output terms.
    laws: Vec<(f64, Vec<LinearTerm>, Vec<LinearTerm>)>,
}

impl LinearArx {
    fn of(model: &ArxModel) -> LinearArx {
        let laws = model
            .models()
            .iter()
            .enumerate()
            .map(|(j, m)| {
                let rs = model.spec().regressors(j);
                let (mut ins, mut outs) = (Vec::new(), Vec::new());
                for (g, &w) in m.genes().iter().zip(m.weights()) {
                    if let gp_core::Symbol::Var(v) = g.root().symbol() {
                        match rs.terms()[usize::from(v)] {
                            Term::Input { channel, lag } => ins.push((channel, lag, w)),
                            Term::Output { channel, lag } => outs.push((channel, lag, w)),
                            Term::Constant { .. } => {}
                        }
                    }
                }
                (m.bias(), ins, outs)
            })
            .collect();
        LinearArx { laws }
    }

    /// The free-run RMS of every output over `runs`, each simulated from sample `start`
    /// (measured outputs before it), pooled over runs; `None` when a prediction diverges or
    /// no run is longer than `start`.
    fn free_run_rms(&self, runs: &[NarxRun], start: usize) -> Option<Vec<f64>> {
        let n_out = self.laws.len();
        let mut sum = vec![0.0; n_out];
        let mut count = 0usize;
        for run in runs {
            if run.len() <= start {
                continue;
            }
            let limits: Vec<(f64, f64)> = run
                .outputs
                .iter()
                .map(|y| {
                    let (lo, hi) = y
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                            (a.min(*v), b.max(*v))
                        });
                    let range = (hi - lo).max(range_floor(lo, hi));
                    (0.5 * (lo + hi), DEFAULT_DIVERGENCE_FACTOR * range)
                })
                .collect();
            let mut sim: Vec<Vec<f64>> = run.outputs.iter().map(|y| y[..start].to_vec()).collect();
            for k in start..run.len() {
                for (j, (bias, ins, outs)) in self.laws.iter().enumerate() {
                    let mut v = *bias;
                    for &(c, lag, w) in ins {
                        v += w * run.inputs[c][k - lag];
                    }
                    for &(c, lag, w) in outs {
                        v += w * sim[c][k - lag];
                    }
                    let (mid, half) = limits[j];
                    if !(v.is_finite() && (v - mid).abs() <= half) {
                        return None;
                    }
                    sum[j] += (v - run.outputs[j][k]) * (v - run.outputs[j][k]);
                    sim[j].push(v);
                }
            }
            count += run.len() - start;
        }
        (count > 0).then(|| sum.iter().map(|s| (s / count as f64).sqrt()).collect())
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The Euclidean norm, scaled so that large values do not overflow.
fn norm(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let big = v.clone().fold(0.0f64, |m, x| m.max(x.abs()));
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    big * v.map(|x| (x / big) * (x / big)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_least_squares_solves_and_drops_dependent_columns() {
        // z = 2·a − b, with c = a + b dependent.
        let a = vec![1.0, 0.0, 0.0, 1.0];
        let b = vec![0.0, 1.0, 0.0, 1.0];
        let c: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + y).collect();
        let z: Vec<f64> = a.iter().zip(&b).map(|(x, y)| 2.0 * x - y).collect();
        let (beta, rss) = small_least_squares(vec![Some(a), Some(b), Some(c), None], z);
        assert!((beta[0].unwrap() - 2.0).abs() < 1e-12);
        assert!((beta[1].unwrap() + 1.0).abs() < 1e-12);
        assert_eq!((beta[2], beta[3]), (None, None));
        assert!(rss < 1e-24);
    }
}
