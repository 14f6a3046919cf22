//! Median ensembles of NARX models over a grid of lag sets.
//!
//! A model identified at one lag set is a high-variance estimate: on a short record the lags
//! that predict the estimation data best are not the lags that simulate new data best, and
//! no rule on the estimation data alone tells them apart reliably. An ensemble avoids the
//! choice: identify one model at every lag set of a grid ([`LagGrid`]), embed each in the
//! largest specification ([`embed_model`]), and predict with the per-sample **median** of the
//! members' predictions ([`Ensemble`]). Each member is iterated on its own (fed back its
//! own output), as when it is used alone; the median, unlike the mean, ignores a member
//! that diverges while fewer than half do.

use std::ops::RangeInclusive;

use gp_core::{Symbol, Tree};
use rayon::prelude::*;

use super::data::NarxRun;
use super::error::NarxError;
use super::predict::{PredictedSeries, Predictor};
use super::spec::{Channel, NarxSpec};
use crate::Model;

/// The most members a [`LagGrid`] may give: each is one whole identification.
pub const MAX_GRID_MEMBERS: usize = 1_000;

/// A grid of lag sets inside one specification: channel `name` keeps the first `n` of its
/// lags, for every `n` of its range; channels not named keep all their lags. The members are
/// every combination, the first channel's count varying slowest.
///
/// # Examples
/// `u(k-1..6)`, `y(k-1..3)`; `u` keeps 2 to 6 lags, `y` 1 to 3: 15 lag sets.
/// ```
/// use mggp::narx::{Channel, Coupling, LagGrid, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", 1..=6)], vec![Channel::new("y", 1..=3)],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let grid = LagGrid::new(vec![("u".into(), 2..=6), ("y".into(), 1..=3)]);
/// let specs = grid.specs(&spec).unwrap();
/// assert_eq!(specs.len(), 15);
/// assert_eq!(specs[0].inputs()[0].lags, vec![1, 2]);
/// assert_eq!(specs[0].outputs()[0].lags, vec![1]);
/// assert_eq!(specs[14].outputs()[0].lags, vec![1, 2, 3]);
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LagGrid {
    counts: Vec<(String, RangeInclusive<usize>)>,
}

impl LagGrid {
    /// A grid from `(channel name, range of lag counts)` pairs.
    pub fn new(counts: Vec<(String, RangeInclusive<usize>)>) -> LagGrid {
        LagGrid { counts }
    }

    /// The `(channel name, range of lag counts)` pairs.
    pub fn counts(&self) -> &[(String, RangeInclusive<usize>)] {
        &self.counts
    }

    /// The members' specifications, each a copy of `spec` with the named channels cut to
    /// their first lags.
    ///
    /// # Errors
    /// [`NarxError::InvalidConfig`] (`lag_grid`) when the grid is empty, names a channel
    /// twice or a channel that `spec` does not have, a range is empty, starts at 0 or passes
    /// the channel's lag count, or the grid has more than [`MAX_GRID_MEMBERS`] members;
    /// [`NarxError::InvalidSpec`] when a member leaves some output without a regressor.
    pub fn specs(&self, spec: &NarxSpec) -> Result<Vec<NarxSpec>, NarxError> {
        let bad = |value: String, expected: &'static str| NarxError::InvalidConfig {
            name: "lag_grid",
            value,
            expected,
        };
        if self.counts.is_empty() {
            return Err(bad(
                "no channel".into(),
                "at least one channel with a range of lag counts",
            ));
        }
        let mut members = 1usize;
        for (i, (name, range)) in self.counts.iter().enumerate() {
            if self.counts[..i].iter().any(|(n, _)| n == name) {
                return Err(bad(format!("`{name}` twice"), "each channel at most once"));
            }
            let lags = channel(spec, name)
                .ok_or_else(|| {
                    bad(
                        format!("`{name}`"),
                        "the name of an input or output channel",
                    )
                })?
                .lags
                .len();
            if range.is_empty() || *range.start() == 0 || *range.end() > lags {
                return Err(bad(
                    format!("{name}={}..{} ({lags} lags)", range.start(), range.end()),
                    "a range of lag counts A..B with 1 <= A <= B <= the channel's lag count",
                ));
            }
            members = members.saturating_mul(range.end() - range.start() + 1);
        }
        if members > MAX_GRID_MEMBERS {
            return Err(bad(
                format!("{members} members"),
                "at most 1000 members (MAX_GRID_MEMBERS)",
            ));
        }
        let mut out = Vec::with_capacity(members);
        let mut count: Vec<usize> = self.counts.iter().map(|(_, r)| *r.start()).collect();
        loop {
            let cut = |channels: &[Channel]| -> Vec<Channel> {
                channels
                    .iter()
                    .map(|c| {
                        let mut c = c.clone();
                        if let Some(i) = self.counts.iter().position(|(n, _)| *n == c.name) {
                            c.lags.truncate(count[i]);
                        }
                        c
                    })
                    .collect()
            };
            out.push(NarxSpec::new(
                cut(spec.inputs()),
                cut(spec.outputs()),
                spec.constants().to_vec(),
                spec.coupling(),
            )?);
            // The last channel's count varies fastest.
            let mut i = count.len();
            loop {
                if i == 0 {
                    return Ok(out);
                }
                i -= 1;
                if count[i] < *self.counts[i].1.end() {
                    count[i] += 1;
                    break;
                }
                count[i] = *self.counts[i].1.start();
            }
        }
    }
}

fn channel<'s>(spec: &'s NarxSpec, name: &str) -> Option<&'s Channel> {
    spec.inputs()
        .iter()
        .chain(spec.outputs())
        .find(|c| c.name == name)
}

/// `model`, identified for `output` over the regressors of `member`, rewritten over the
/// regressors of `full` (every term of `member` must be a term of `full`): its predictions
/// do not change, only the numbering of its variables.
///
/// # Errors
/// [`NarxError::ModelMismatch`] when the output is out of range, a gene uses a variable
/// outside `member`'s regressors, or one of them is not a regressor of `full`.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{embed_model, Channel, Coupling, NarxSpec};
/// let full = NarxSpec::new(vec![Channel::new("u", 1..=3)], vec![Channel::new("y", 1..=2)],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let member = NarxSpec::new(vec![Channel::new("u", 1..=1)], vec![Channel::new("y", 1..=1)],
///                            vec![], Coupling::Uncoupled).unwrap();
/// // y(k-1) is variable 1 of the member and variable 3 of the full specification.
/// let model = Model::new(vec![Tree::leaf(Symbol::Var(1))], 0.5, vec![0.9]);
/// let embedded = embed_model(&member, &full, 0, &model).unwrap();
/// assert_eq!(embedded.genes()[0].variables(), vec![3]);
/// ```
pub fn embed_model(
    member: &NarxSpec,
    full: &NarxSpec,
    output: usize,
    model: &Model,
) -> Result<Model, NarxError> {
    let mismatch = |reason: String| NarxError::ModelMismatch { reason };
    if output >= member.outputs().len() || output >= full.outputs().len() {
        return Err(mismatch(format!("output {output} is out of range")));
    }
    let from = member.regressors(output);
    let to = full.regressors(output);
    let map = from
        .terms()
        .iter()
        .zip(from.names())
        .map(|(&t, name)| {
            to.index_of(t)
                .and_then(|i| u16::try_from(i).ok())
                .ok_or_else(|| {
                    mismatch(format!(
                        "regressor `{name}` is not a regressor of the full specification"
                    ))
                })
        })
        .collect::<Result<Vec<u16>, NarxError>>()?;
    let genes = model
        .genes()
        .iter()
        .map(|g| {
            let symbols =
                g.symbols()
                    .map(|s| match s {
                        Symbol::Var(v) => map
                            .get(usize::from(v))
                            .map(|&w| Symbol::Var(w))
                            .ok_or_else(|| {
                                mismatch(format!(
                                    "variable {v} is outside the member's {} regressors",
                                    map.len()
                                ))
                            }),
                        other => Ok(other),
                    })
                    .collect::<Result<Vec<Symbol>, NarxError>>()?;
            // The same shape with other leaf labels: always a valid tree.
            Tree::from_postfix(&symbols).map_err(|e| mismatch(e.to_string()))
        })
        .collect::<Result<Vec<Tree>, NarxError>>()?;
    Ok(Model::new(genes, model.bias(), model.weights().to_vec()))
}

/// Predictors of the same outputs over the same specification, predicting with the
/// per-sample median of their predictions (the mean of the two middle values for an even
/// count). A member's diverged (NaN) sample counts as larger than every finite one, so the
/// median stays finite while fewer than half of the members diverge at that sample, and is
/// NaN otherwise. An ensemble of one member predicts exactly as that member.
///
/// # Examples
/// Three constant models, 1, 2 and 10: the ensemble predicts their median, 2.
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, Ensemble, NarxRun, NarxSpec, Predictor};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let models: Vec<Model> = [1.0, 2.0, 10.0].iter()
///     .map(|&c| Model::new(vec![Tree::leaf(Symbol::Var(0))], c, vec![0.0])).collect();
/// let members = models.iter().map(|m| Predictor::single(&spec, 0, m)).collect::<Result<_, _>>().unwrap();
/// let ensemble = Ensemble::new(members).unwrap();
/// let level = vec![0.0, 1.0, 2.0, 3.0, 4.0];
/// let run = NarxRun { name: "r".into(), inputs: vec![vec![0.0; 5]], outputs: vec![level],
///                     constants: vec![] };
/// assert_eq!(ensemble.simulate(&run).unwrap().values[0], vec![2.0; 4]);
/// ```
/// A grid of two members, embedded and predicted together (the crate README's example):
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{embed_model, Channel, Coupling, Ensemble, LagGrid, NarxRun, NarxSpec, Predictor};
/// let spec = NarxSpec::new(vec![Channel::new("u", 1..=2)], vec![Channel::new("y", 1..=2)],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let members = LagGrid::new(vec![("y".into(), 1..=2)]).specs(&spec).unwrap();
/// // One model per member (here by hand: y(k) = 0.5·y(k-1) + u(k-1) over each member's
/// // regressors, whose variable 2 is y(k-1) in both).
/// let models: Vec<Model> = members.iter().map(|m| {
///     let model = Model::new(vec![Tree::leaf(Symbol::Var(2)), Tree::leaf(Symbol::Var(0))],
///                            0.0, vec![0.5, 1.0]);
///     embed_model(m, &spec, 0, &model).unwrap()
/// }).collect();
/// let predictors = models.iter().map(|m| Predictor::single(&spec, 0, m))
///     .collect::<Result<Vec<_>, _>>().unwrap();
/// let ensemble = Ensemble::new(predictors).unwrap();
/// let u = vec![1.0; 30];
/// let mut y = vec![0.0; 30];
/// for k in 1..30 { y[k] = 0.5 * y[k - 1] + u[k - 1]; }
/// let run = NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] };
/// assert!(ensemble.free_run_rms(&[run], 0).unwrap()[0] < 1e-12);
/// ```
#[derive(Clone, Debug)]
pub struct Ensemble<'a> {
    members: Vec<Predictor<'a>>,
}

impl<'a> Ensemble<'a> {
    /// An ensemble of `members`.
    ///
    /// # Errors
    /// [`NarxError::ModelMismatch`] when there is no member, or the members do not predict
    /// the same outputs in the same order from the same largest lag.
    pub fn new(members: Vec<Predictor<'a>>) -> Result<Ensemble<'a>, NarxError> {
        let first = members.first().ok_or_else(|| NarxError::ModelMismatch {
            reason: "an ensemble needs at least one member".into(),
        })?;
        let (outputs, lag) = (first.outputs(), first.max_lag());
        if let Some(i) = members
            .iter()
            .position(|m| m.outputs() != outputs || m.max_lag() != lag)
        {
            return Err(NarxError::ModelMismatch {
                reason: format!(
                    "ensemble member {i} predicts other outputs, or from another largest lag, \
                     than member 0 (expected outputs {outputs:?} from lag {lag})"
                ),
            });
        }
        Ok(Ensemble { members })
    }

    /// The members.
    pub fn members(&self) -> &[Predictor<'a>] {
        &self.members
    }

    /// The output channel of each model slot, in order (every member's).
    pub fn outputs(&self) -> Vec<usize> {
        self.members[0].outputs()
    }

    /// The largest lag: predictions start at `max_lag`.
    pub fn max_lag(&self) -> usize {
        self.members[0].max_lag()
    }

    /// The median of the members' free runs of `run` ([`Predictor::simulate`]).
    ///
    /// # Errors
    /// As [`Predictor::simulate`].
    pub fn simulate(&self, run: &NarxRun) -> Result<PredictedSeries, NarxError> {
        self.median_of(|p| p.simulate(run))
    }

    /// The median of the members' k-step-ahead series of `run` ([`Predictor::k_step`]).
    ///
    /// # Errors
    /// As [`Predictor::k_step`].
    pub fn k_step(&self, run: &NarxRun, k: usize) -> Result<PredictedSeries, NarxError> {
        self.median_of(|p| p.k_step(run, k))
    }

    /// The free-run RMS of every output over `runs`, pooled as
    /// [`crate::narx::identify::free_run_rms`] pools a single predictor's.
    ///
    /// # Errors
    /// As [`crate::narx::identify::free_run_rms`].
    pub fn free_run_rms(&self, runs: &[NarxRun], skip: usize) -> Result<Vec<f64>, NarxError> {
        super::identify::pooled_free_run_rms(
            self.outputs().len(),
            self.max_lag(),
            runs,
            skip,
            |run| self.simulate(run),
        )
    }

    fn median_of(
        &self,
        predict: impl Fn(&Predictor<'a>) -> Result<PredictedSeries, NarxError> + Sync,
    ) -> Result<PredictedSeries, NarxError> {
        // Members on rayon, gathered in member order: the same result at any thread count.
        let mut series = self
            .members
            .par_iter()
            .map(&predict)
            .collect::<Result<Vec<_>, _>>()?;
        if series.len() == 1 {
            return Ok(series.swap_remove(0));
        }
        let (first, outputs) = (series[0].first, series[0].outputs.clone());
        let len = series[0].len();
        let mut column = Vec::with_capacity(series.len());
        let values = (0..outputs.len())
            .map(|slot| {
                (0..len)
                    .map(|i| {
                        column.clear();
                        column.extend(series.iter().map(|s| s.values[slot][i]));
                        median(&mut column)
                    })
                    .collect()
            })
            .collect();
        Ok(PredictedSeries {
            first,
            outputs,
            values,
        })
    }
}

/// The median of `values`, NaN counted above every number (see [`Ensemble`]); NaN when the
/// middle falls on a NaN. Sorts `values` in place.
fn median(values: &mut [f64]) -> f64 {
    // Infinite predictions are diverged predictions too.
    for v in values.iter_mut() {
        if !v.is_finite() {
            *v = f64::NAN;
        }
    }
    values.sort_by(|a, b| match (a.is_nan(), b.is_nan()) {
        (false, false) => a.total_cmp(b),
        (a_nan, b_nan) => a_nan.cmp(&b_nan),
    });
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        // NaN in either middle value makes the mean NaN.
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narx::spec::Coupling;
    use proptest::prelude::*;

    fn spec(u: usize, y: usize) -> NarxSpec {
        NarxSpec::new(
            vec![Channel::new("u", 1..=u)],
            vec![Channel::new("y", 1..=y)],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap()
    }

    fn run(n: usize) -> NarxRun {
        let u: Vec<f64> = (0..n).map(|k| ((k * 7 % 11) as f64 - 5.0) / 5.0).collect();
        let mut y = vec![0.0; n];
        for k in 2..n {
            y[k] = 1.2 * y[k - 1] - 0.5 * y[k - 2] + 0.3 * u[k - 1] + 0.1 * u[k - 2] * y[k - 1];
        }
        NarxRun {
            name: "r".into(),
            inputs: vec![u],
            outputs: vec![y],
            constants: vec![],
        }
    }

    #[test]
    fn median_counts_nan_above_every_number() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]).to_bits(), 2.0f64.to_bits());
        assert_eq!(
            median(&mut [4.0, 1.0, 2.0, 3.0]).to_bits(),
            2.5f64.to_bits()
        );
        assert_eq!(
            median(&mut [f64::NAN, 1.0, 5.0]).to_bits(),
            5.0f64.to_bits()
        );
        assert_eq!(
            median(&mut [f64::INFINITY, 1.0, 5.0]).to_bits(),
            5.0f64.to_bits()
        );
        assert!(median(&mut [f64::NAN, f64::NAN, 5.0]).is_nan());
        assert_eq!(
            median(&mut [f64::NAN, 1.0, 2.0, 5.0]).to_bits(),
            3.5f64.to_bits()
        );
        assert!(median(&mut [f64::NAN, 1.0, f64::NAN, 5.0]).is_nan());
        assert_eq!(
            median(&mut [f64::NAN, 1.0, 2.0, 5.0, 9.0]).to_bits(),
            5.0f64.to_bits()
        );
    }

    #[test]
    fn grid_counts_and_refusals() {
        let full = spec(4, 3);
        let specs = LagGrid::new(vec![("y".into(), 1..=3), ("u".into(), 3..=4)])
            .specs(&full)
            .unwrap();
        let lags: Vec<(usize, usize)> = specs
            .iter()
            .map(|s| (s.outputs()[0].lags.len(), s.inputs()[0].lags.len()))
            .collect();
        assert_eq!(lags, vec![(1, 3), (1, 4), (2, 3), (2, 4), (3, 3), (3, 4)]);
        for (grid, what) in [
            (vec![], "no channel"),
            (vec![("v".to_string(), 1..=2)], "`v`"),
            (vec![("u".to_string(), 0..=2)], "u=0..2"),
            (vec![("u".to_string(), 2..=5)], "u=2..5"),
            (
                vec![("u".to_string(), 1..=2), ("u".to_string(), 1..=2)],
                "twice",
            ),
        ] {
            let e = LagGrid::new(grid).specs(&full).unwrap_err().to_string();
            assert!(e.contains("lag_grid") && e.contains(what), "{e}");
        }
    }

    #[test]
    fn ensemble_of_one_is_its_member_bit_for_bit() {
        let full = spec(2, 2);
        let model = Model::new(
            vec![
                Tree::leaf(Symbol::Var(2)),
                Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(3), Symbol::Mul]).unwrap(),
            ],
            0.01,
            vec![0.9, 0.2],
        );
        let p = Predictor::single(&full, 0, &model).unwrap();
        let e = Ensemble::new(vec![p.clone()]).unwrap();
        let r = run(60);
        assert_eq!(e.simulate(&r).unwrap(), p.simulate(&r).unwrap());
        assert_eq!(e.k_step(&r, 3).unwrap(), p.k_step(&r, 3).unwrap());
    }

    /// The members run on rayon; the median is the same at any thread count.
    #[test]
    fn the_median_does_not_depend_on_the_thread_count() {
        let full = spec(3, 2);
        let models: Vec<Model> = (0..5)
            .map(|i| {
                let w = 0.1 * i as f64;
                Model::new(
                    vec![
                        Tree::leaf(Symbol::Var(3)),
                        Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(4), Symbol::Mul]).unwrap(),
                    ],
                    0.01 * w,
                    vec![0.7 + w, 0.3 - w],
                )
            })
            .collect();
        let ensemble = Ensemble::new(
            models
                .iter()
                .map(|m| Predictor::single(&full, 0, m).unwrap())
                .collect(),
        )
        .unwrap();
        let r = run(120);
        let at = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    (
                        ensemble.simulate(&r).unwrap(),
                        ensemble.k_step(&r, 4).unwrap(),
                    )
                })
        };
        assert_eq!(at(1), at(3));
    }

    /// A coupled pair: every member iterates its two models jointly; the ensemble's value
    /// of each output is the median of the members' values of that output.
    #[test]
    fn a_coupled_pair_is_the_median_per_output() {
        let full = NarxSpec::new(
            vec![Channel::new("u", 1..=2)],
            vec![Channel::new("a", 1..=2), Channel::new("b", 1..=2)],
            vec![],
            Coupling::Coupled,
        )
        .unwrap();
        let members = LagGrid::new(vec![("a".into(), 1..=2), ("b".into(), 1..=2)])
            .specs(&full)
            .unwrap();
        assert_eq!(members.len(), 4);
        // Member i: a(k) = c·a(k-1) + 0.1·b(k-1) + u(k-1), b(k) = 0.5·a(k-1) + (0.2 + 0.1i)·u(k-2),
        // written over each member's own regressors (u lags, then a's, then b's).
        let models: Vec<Vec<Model>> = members
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let r = m.regressors(0);
                let at = |t| u16::try_from(r.index_of(t).unwrap()).unwrap();
                let a1 = at(crate::narx::Term::Output { channel: 0, lag: 1 });
                let b1 = at(crate::narx::Term::Output { channel: 1, lag: 1 });
                let c = 0.3 + 0.1 * i as f64;
                let a = Model::new(
                    vec![
                        Tree::leaf(Symbol::Var(a1)),
                        Tree::leaf(Symbol::Var(b1)),
                        Tree::leaf(Symbol::Var(0)),
                    ],
                    0.0,
                    vec![c, 0.1, 1.0],
                );
                let b = Model::new(
                    vec![Tree::leaf(Symbol::Var(a1)), Tree::leaf(Symbol::Var(1))],
                    0.0,
                    vec![0.5, 0.2 + 0.1 * i as f64],
                );
                vec![
                    embed_model(m, &full, 0, &a).unwrap(),
                    embed_model(m, &full, 1, &b).unwrap(),
                ]
            })
            .collect();
        let predictors: Vec<Predictor<'_>> = models
            .iter()
            .map(|ms| Predictor::new(&full, &[(0, &ms[0]), (1, &ms[1])]).unwrap())
            .collect();
        let n = 60;
        let u: Vec<f64> = (0..n).map(|k| ((k * 5 % 9) as f64 - 4.0) / 4.0).collect();
        let run = NarxRun {
            name: "pair".into(),
            inputs: vec![u.clone()],
            outputs: vec![
                u.iter().map(|v| 2.0 * v).collect(),
                u.iter().map(|v| v - 1.0).collect(),
            ],
            constants: vec![],
        };
        let alone: Vec<PredictedSeries> = predictors
            .iter()
            .map(|p| p.simulate(&run).unwrap())
            .collect();
        let together = Ensemble::new(predictors).unwrap().simulate(&run).unwrap();
        assert_eq!(together.outputs, vec![0, 1]);
        for slot in 0..2 {
            for i in 0..together.len() {
                let mut v: Vec<f64> = alone.iter().map(|s| s.values[slot][i]).collect();
                v.sort_by(f64::total_cmp);
                let m = 0.5 * (v[1] + v[2]);
                assert_eq!(
                    together.values[slot][i].to_bits(),
                    m.to_bits(),
                    "slot {slot}, i {i}"
                );
            }
        }
    }

    #[test]
    fn members_must_agree_on_outputs_and_lag() {
        let m = Model::new(vec![Tree::leaf(Symbol::Var(0))], 0.0, vec![1.0]);
        let (a, b) = (spec(1, 1), spec(3, 1));
        let err = Ensemble::new(vec![
            Predictor::single(&a, 0, &m).unwrap(),
            Predictor::single(&b, 0, &m).unwrap(),
        ])
        .unwrap_err();
        assert!(err.to_string().contains("member 1"), "{err}");
        assert!(Ensemble::new(vec![]).is_err());
    }

    #[test]
    fn embedding_refuses_a_term_outside_the_full_spec() {
        let m = Model::new(vec![Tree::leaf(Symbol::Var(2))], 0.0, vec![1.0]);
        let err = embed_model(&spec(3, 1), &spec(2, 1), 0, &m).unwrap_err();
        assert!(err.to_string().contains("u(k-3)"), "{err}");
        let outside = Model::new(vec![Tree::leaf(Symbol::Var(9))], 0.0, vec![1.0]);
        assert!(embed_model(&spec(3, 1), &spec(3, 1), 0, &outside).is_err());
    }

    proptest! {
        /// A member embedded in the full specification predicts, from the full
        /// specification's largest lag on, exactly what it predicts over its own regressors.
        #[test]
        fn embedding_keeps_predictions(
            u in 1usize..4, y in 1usize..3, vars in proptest::collection::vec(0u16..8, 1..4),
            weights in proptest::collection::vec(-0.4f64..0.4, 3),
        ) {
            let member = spec(u, y);
            let full = spec(4, 3);
            let n = member.regressors(0).len() as u16;
            let genes: Vec<Tree> = vars.iter().map(|&v| {
                let a = Symbol::Var(v % n);
                let b = Symbol::Var((v / 2) % n);
                Tree::from_postfix(&[a, b, Symbol::Mul, a, Symbol::Add]).unwrap()
            }).collect();
            let model = Model::new(genes.clone(), 0.05, weights[..genes.len()].to_vec());
            let embedded = embed_model(&member, &full, 0, &model).unwrap();
            let r = run(80);
            let own = Predictor::single(&member, 0, &model).unwrap().k_step(&r, 4).unwrap();
            let big = Predictor::single(&full, 0, &embedded).unwrap().k_step(&r, 4).unwrap();
            let skip = big.first - own.first;
            for (a, b) in own.values[0][skip..].iter().zip(&big.values[0]) {
                prop_assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
            }
        }

        /// Without NaN the median is the middle of the sorted values (the mean of the two
        /// middle ones for an even count), bit for bit.
        #[test]
        fn median_is_the_sorted_middle(values in proptest::collection::vec(-10.0f64..10.0, 1..9)) {
            let mut v = values.clone();
            let m = median(&mut v);
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            let n = sorted.len();
            let expected = if n % 2 == 1 { sorted[n / 2] } else { 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]) };
            prop_assert_eq!(m.to_bits(), expected.to_bits());
        }
    }
}
