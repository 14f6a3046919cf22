//! Batched iterated k-step-ahead prediction, free-run simulation and one-step prediction.
//!
//! **k-step-ahead** (the convention of MATLAB's `predict(sys, data, K)` and of the paper's
//! Tables 5 and 9): to predict `y(t)`, start at `s = t − K + 1` with the *measured* outputs
//! before `s` and the measured inputs, iterate the one-step model `K` times feeding back its own
//! output predictions (inputs stay measured), and keep the last one. The *k-step series* is
//! that prediction for every `t` that has `max_lag` measured samples before its start.
//! `K = 1` is one-step prediction; **free-run simulation** is the single start `s = max_lag`
//! iterated to the end of the run (only the first `max_lag` outputs are measured).
//!
//! **Batching.** Starts are grouped in *segments*: consecutive start times of one run (at most
//! `block_len` of them). For a segment starting at `s₀` with `n` starts, every regressor column
//! at step `h` is a contiguous slice, so the engine evaluates each gene once per step over the
//! whole segment with [`gp_core::eval::Evaluator::eval_into`], reading measured columns and the
//! columns of its own earlier predictions in place, without copying. Segments are independent;
//! they run on rayon and their results are combined in a fixed order, so results do not depend
//! on the number of threads.
//!
//! **Coupling.** A [`Predictor`] holds one model per predicted output; a model that sees
//! another output's lags (coupled mode) reads that output's predictions, so coupled models are
//! iterated jointly. Every output a model feeds back must be predicted by one of the models.
//!
//! **Divergence.** A prediction is *diverged* when it is not finite or lies farther than
//! `divergence_factor × R` from the midpoint of the measured output's range, `R` being the
//! range (max − min) of that output (at least `1e-9·max(1, |max|, |min|)`). By default the
//! range is taken over the runs given (for [`Predictor::k_step`] and
//! [`Predictor::simulate`]: the one run predicted). A run's own range needs all its future
//! measurements and moves with the data being judged, so a test run, or a prediction in real
//! time, should use [`DivergenceBounds`] fixed beforehand, usually
//! [`DivergenceBounds::from_runs`] over the training runs
//! ([`Predictor::with_divergence_bounds`]); the factor still applies.
//! A diverged value is replaced by NaN, which then propagates along its start's recursion; the
//! horizon objective turns any NaN into the worst objective `+∞`. Nothing panics.

use gp_core::Tree;
use gp_core::eval::Evaluator;
use rand::RngExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::data::{NarxRun, RowIndex, validate_runs};
use super::error::NarxError;
use super::spec::{NarxSpec, RegressorSpec, Term};
use crate::model::Model;

/// Default of [`Predictor::with_divergence_factor`] and
/// [`super::HorizonConfig::divergence_factor`]: a prediction more than 10 data ranges from the
/// middle of the data is diverged.
pub const DEFAULT_DIVERGENCE_FACTOR: f64 = 10.0;

/// Default number of starts evaluated together (see the module docs).
pub const DEFAULT_BLOCK_LEN: usize = 512;

/// The path tag of the start subsample's stream ([`StartSelection::Subsample`]): ASCII
/// `"SUBSAMPL"`, a one-element path, so its path differs from every `[generation, slot]` path
/// of the engine even when the two seeds are equal.
const SUBSAMPLE_STREAM: u64 = u64::from_be_bytes(*b"SUBSAMPL");

/// A fed-back output regressor of one model: variable `var` is the prediction of slot `slot`
/// `lag` steps back.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Feedback {
    pub(crate) var: u16,
    pub(crate) slot: usize,
    pub(crate) lag: usize,
}

/// One predicted output inside the recursion.
#[derive(Clone, Debug)]
pub(crate) struct Slot<'a> {
    pub(crate) output: usize,
    pub(crate) genes: &'a [Tree],
    pub(crate) layout: RegressorSpec,
    pub(crate) feedback: Vec<Feedback>,
    /// Per gene: indices into `feedback` of the fed-back variables the gene uses.
    pub(crate) gene_feedback: Vec<Vec<usize>>,
    /// Per feedback entry: whether any gene uses it.
    pub(crate) used_feedback: Vec<bool>,
    /// Where this slot's `[bias, weights…]` come from.
    pub(crate) params: ParamSource,
}

/// Where a slot's `[bias, weights…]` come from.
#[derive(Clone, Debug)]
pub(crate) enum ParamSource {
    /// Varied by the caller: at this offset of the parameter vector, with sensitivities.
    Free {
        /// Offset of `[bias, weights…]` in the parameter vector.
        offset: usize,
    },
    /// Held fixed (a partner model): no parameters, no sensitivity columns of its own, but
    /// its predictions still carry the sensitivities of the free parameters they depend on.
    Fixed(Vec<f64>),
}

impl Slot<'_> {
    /// This slot's `[bias, weights…]` given the free parameter vector.
    #[inline]
    pub(crate) fn parameters<'p>(&'p self, params: &'p [f64]) -> &'p [f64] {
        match &self.params {
            ParamSource::Free { offset } => &params[*offset..*offset + self.genes.len() + 1],
            ParamSource::Fixed(p) => p,
        }
    }

    /// Offset of this slot's parameters in the free parameter vector, if they are free.
    #[inline]
    pub(crate) fn free_offset(&self) -> Option<usize> {
        match self.params {
            ParamSource::Free { offset } => Some(offset),
            ParamSource::Fixed(_) => None,
        }
    }
}

/// A model given to [`Recursion::new`]: `(output, genes, fixed parameters or None if free)`.
pub(crate) type SlotModel<'a> = (usize, &'a [Tree], Option<Vec<f64>>);

/// The structure of an iterated prediction: which models predict which outputs, and how
/// their regressors are fed. Free parameters are passed separately so LM can vary them;
/// `num_params` counts the free ones only.
#[derive(Clone, Debug)]
pub(crate) struct Recursion<'a> {
    pub(crate) spec: NarxSpec,
    pub(crate) slots: Vec<Slot<'a>>,
    pub(crate) max_lag: usize,
    pub(crate) num_params: usize,
}

/// Per-worker buffers of [`Recursion::run_segment`]: grown to the largest segment seen and
/// reused, so evaluating segment after segment allocates nothing.
#[derive(Clone, Debug, Default)]
pub(crate) struct Workspace {
    ev: Evaluator,
    /// The run constants broadcast to the segment length, one after the other.
    consts: Vec<f64>,
    /// Gene outputs of the current slot, `[gene][i]`.
    gout: Vec<f64>,
    /// `c_f = Σ_g θ_g ∂G_g/∂φ_f` per active fed-back regressor, `[f][i]`.
    coef: Vec<f64>,
    /// Sensitivities of unscored (fixed partner) slots, `[q][h][partner][i]`.
    partner_sens: Vec<f64>,
    vars: Vec<u16>,
    active: Vec<usize>,
}

/// Where [`Recursion::run_segment`] writes the sensitivities: this segment's rows of every
/// Jacobian column.
pub(crate) struct SensOut<'s, 'j> {
    /// One slice per free parameter `q`, `[h][t][i]` over the scored slots `t` (the first
    /// `scales.len()` slots), receiving `scales[t] · ∂ŷ_t/∂θ_q`, 0 where `ŷ_t` diverged.
    pub(crate) cols: &'s mut [&'j mut [f64]],
    /// The residual scale of each scored slot.
    pub(crate) scales: &'s [f64],
}

/// The direct term `k ∂_direct` of a sensitivity: a constant (the bias's `k`, or 0) or `k`
/// times a gene's output (a weight's).
#[derive(Clone, Copy)]
enum Direct<'a> {
    Fill(f64),
    Scaled(f64, &'a [f64]),
}

/// `dst = direct + Σ_f c_f · s_f` over the `n` terms, left to right, then 0 where `mask` is
/// NaN; fused in passes of up to eight terms so `dst` is loaded and stored once per pass.
#[inline]
fn sensitivity_step<'a>(
    dst: &mut [f64],
    direct: Direct<'_>,
    terms: &mut impl Iterator<Item = (&'a [f64], &'a [f64])>,
    n: usize,
    mask: Option<&[f64]>,
) {
    let mut left = n;
    let mut first = true;
    loop {
        let take = left.min(8);
        left -= take;
        let last = left == 0;
        let mut c: [&[f64]; 8] = [&[]; 8];
        let mut s: [&[f64]; 8] = [&[]; 8];
        for j in 0..take {
            let (cj, sj) = terms.next().expect("as many terms as announced");
            c[j] = cj;
            s[j] = sj;
        }
        let init = if first { Some(direct) } else { None };
        let m = if last { mask } else { None };
        match take {
            0 => fused::<0>(dst, init, c, s, m),
            1 => fused::<1>(dst, init, c, s, m),
            2 => fused::<2>(dst, init, c, s, m),
            3 => fused::<3>(dst, init, c, s, m),
            4 => fused::<4>(dst, init, c, s, m),
            5 => fused::<5>(dst, init, c, s, m),
            6 => fused::<6>(dst, init, c, s, m),
            7 => fused::<7>(dst, init, c, s, m),
            _ => fused::<8>(dst, init, c, s, m),
        }
        first = false;
        if last {
            break;
        }
    }
}

/// One pass of [`sensitivity_step`] with `N` terms; `init` `None` continues from `dst`.
#[inline(always)]
fn fused<const N: usize>(
    dst: &mut [f64],
    init: Option<Direct<'_>>,
    c: [&[f64]; 8],
    s: [&[f64]; 8],
    mask: Option<&[f64]>,
) {
    let n = dst.len();
    let c: [&[f64]; N] = std::array::from_fn(|j| &c[j][..n]);
    let s: [&[f64]; N] = std::array::from_fn(|j| &s[j][..n]);
    let body = |i: usize, v: f64| {
        let mut v = v;
        for j in 0..N {
            v += c[j][i] * s[j][i];
        }
        v
    };
    // Each (init, mask) pair gets its own loop so the compiler vectorises all of them.
    macro_rules! pass {
        ($start:expr) => {
            match mask {
                Some(m) => {
                    let m = &m[..n];
                    for i in 0..n {
                        let v = body(i, $start(i));
                        dst[i] = if m[i].is_nan() { 0.0 } else { v };
                    }
                }
                None => {
                    for i in 0..n {
                        dst[i] = body(i, $start(i));
                    }
                }
            }
        };
    }
    match init {
        None => pass!(|i: usize| dst[i]),
        Some(Direct::Fill(k)) => pass!(|_| k),
        Some(Direct::Scaled(k, g)) => {
            let g = &g[..n];
            pass!(|i: usize| k * g[i])
        }
    }
}

/// Grows `buf` to at least `len` (never shrinks).
fn grow(buf: &mut Vec<f64>, len: usize) {
    if buf.len() < len {
        buf.resize(len, 0.0);
    }
}

impl<'a> Recursion<'a> {
    /// `models[i] = (output, genes, fixed)`: `fixed` is `None` for a model whose parameters
    /// are free (concatenated in order), or the `[bias, weights…]` a partner is held at.
    pub(crate) fn new(
        spec: &NarxSpec,
        models: &[SlotModel<'a>],
    ) -> Result<Recursion<'a>, NarxError> {
        let bad = |reason: String| Err(NarxError::ModelMismatch { reason });
        if models.is_empty() {
            return bad("no model given".into());
        }
        let mut slots = Vec::with_capacity(models.len());
        let mut offset = 0;
        for (i, (output, genes, fixed)) in models.iter().enumerate() {
            let (output, genes) = (*output, *genes);
            if output >= spec.outputs().len() {
                return bad(format!(
                    "model {i} predicts output {output}, the specification has {}",
                    spec.outputs().len()
                ));
            }
            if models[..i].iter().any(|&(o, _, _)| o == output) {
                return bad(format!(
                    "two models predict output `{}`",
                    spec.outputs()[output].name
                ));
            }
            let layout = spec.regressors(output);
            for (g, tree) in genes.iter().enumerate() {
                if let Some(v) = tree
                    .variables()
                    .into_iter()
                    .find(|&v| usize::from(v) >= layout.len())
                {
                    return bad(format!(
                        "gene {g} of the model for `{}` uses variable {v}, the terminal set has {}",
                        spec.outputs()[output].name,
                        layout.len()
                    ));
                }
            }
            slots.push(Slot {
                output,
                genes,
                layout,
                feedback: Vec::new(),
                gene_feedback: Vec::new(),
                used_feedback: Vec::new(),
                params: match fixed {
                    None => {
                        let at = offset;
                        offset += genes.len() + 1;
                        ParamSource::Free { offset: at }
                    }
                    Some(p) => {
                        assert_eq!(
                            p.len(),
                            genes.len() + 1,
                            "a fixed model needs a bias and one weight per gene"
                        );
                        ParamSource::Fixed(p.clone())
                    }
                },
            });
        }
        let outputs: Vec<usize> = slots.iter().map(|s| s.output).collect();
        for s in &mut slots {
            for (v, &t) in s.layout.terms().iter().enumerate() {
                if let Term::Output { channel, lag } = t {
                    let Some(slot) = outputs.iter().position(|&o| o == channel) else {
                        return bad(format!(
                            "the model for `{}` feeds back `{}`, which no model predicts \
                             (coupled models must be predicted jointly)",
                            spec.outputs()[s.output].name,
                            spec.outputs()[channel].name
                        ));
                    };
                    s.feedback.push(Feedback {
                        var: v as u16,
                        slot,
                        lag,
                    });
                }
            }
            s.gene_feedback = s
                .genes
                .iter()
                .map(|tree| {
                    let vars = tree.variables();
                    (0..s.feedback.len())
                        .filter(|&f| vars.contains(&s.feedback[f].var))
                        .collect()
                })
                .collect();
            s.used_feedback = (0..s.feedback.len())
                .map(|f| s.gene_feedback.iter().any(|g| g.contains(&f)))
                .collect();
        }
        let max_lag = slots.iter().map(|s| s.layout.max_lag()).max().unwrap_or(0);
        Ok(Recursion {
            spec: spec.clone(),
            slots,
            max_lag,
            num_params: offset,
        })
    }

    /// Divergence bounds `(midpoint, half-width)` per slot from the runs' measured outputs.
    pub(crate) fn bounds(&self, runs: &[NarxRun], factor: f64) -> Vec<(f64, f64)> {
        self.slots
            .iter()
            .map(|s| {
                let (lo, hi) = measured_range(runs, s.output);
                let range = (hi - lo).max(range_floor(lo, hi));
                (0.5 * (lo + hi), factor * range)
            })
            .collect()
    }

    /// Divergence bounds `(midpoint, half-width)` per slot from bounds fixed beforehand.
    ///
    /// # Panics
    /// If `bounds` has no entry for a slot's output: callers check
    /// [`DivergenceBounds::check_outputs`] against the specification first.
    #[track_caller]
    pub(crate) fn fixed_bounds(&self, bounds: &DivergenceBounds, factor: f64) -> Vec<(f64, f64)> {
        self.slots
            .iter()
            .map(|s| {
                let b = bounds.outputs[s.output];
                // 2·half_range is the range exactly (a power-of-two scaling), so bounds from
                // the same runs give the same half-width as `bounds` bit for bit.
                (b.midpoint, factor * (2.0 * b.half_range))
            })
            .collect()
    }

    /// Simulates one segment: `pred` receives `[h][slot][i]` (length `horizon·slots·len`).
    ///
    /// With `sens`, the exact sensitivities `∂ŷ/∂θ` of the free parameters are written straight
    /// into the Jacobian columns, scaled and with diverged rows zeroed (see [`SensOut`]). They
    /// are carried *scaled*: with `k_m` the scale of slot `m` (1 for an unscored slot) and
    /// `Ŝ_m = k_m ∂ŷ_m/∂θ`, the recursion of the module docs of [`super::objective`] reads
    /// `Ŝ_m(h) = k_m ∂_direct + Σ_f (k_m / k_{c(f)}) c_f(h) Ŝ_{c(f)}(h − d_f)`, where
    /// `c_f = Σ_g θ_g ∂G_g/∂φ_f` comes from one reverse sweep per gene
    /// ([`Evaluator::eval_add_gradient`], seeded with the gene's weight).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run_segment(
        &self,
        ws: &mut Workspace,
        run: &NarxRun,
        seg: Segment,
        horizon: usize,
        params: &[f64],
        bounds: &[(f64, f64)],
        pred: &mut [f64],
        mut sens: Option<SensOut<'_, '_>>,
    ) {
        let len = seg.len;
        let m_slots = self.slots.len();
        let np = self.num_params;
        debug_assert_eq!(pred.len(), horizon * m_slots * len);
        let Workspace {
            ev,
            consts,
            gout,
            coef,
            partner_sens,
            vars,
            active,
        } = ws;
        consts.clear();
        for &c in &run.constants {
            consts.extend(std::iter::repeat_n(c, len));
        }
        let max_genes = self.slots.iter().map(|s| s.genes.len()).max().unwrap_or(0);
        grow(gout, max_genes * len);
        let max_fb = self
            .slots
            .iter()
            .map(|s| s.feedback.len())
            .max()
            .unwrap_or(0);
        grow(coef, max_fb * len);
        // Scored slots come first; the others (fixed partners) keep their sensitivities here,
        // `[q][h][partner][i]`.
        let scored = sens.as_ref().map_or(0, |s| s.scales.len());
        let partners = m_slots - scored;
        if let Some(s) = &sens {
            debug_assert_eq!(s.cols.len(), np);
            debug_assert!(s.cols.iter().all(|c| c.len() == horizon * scored * len));
            grow(partner_sens, np * horizon * partners * len);
        }
        let scales: &[f64] = sens.as_ref().map_or(&[], |s| s.scales);
        let scale_of = |slot: usize| if slot < scored { scales[slot] } else { 1.0 };
        for h in 0..horizon {
            let (past, cur) = pred.split_at_mut(h * m_slots * len);
            let cur = &mut cur[..m_slots * len];
            for (m, slot) in self.slots.iter().enumerate() {
                let base = seg.first + h;
                let cols: Vec<&[f64]> = slot
                    .layout
                    .terms()
                    .iter()
                    .enumerate()
                    .map(|(v, &t)| match t {
                        Term::Input { channel, lag } => {
                            &run.inputs[channel][base - lag..base - lag + len]
                        }
                        Term::Output { lag, .. } if lag <= h => {
                            // Recursion::new made one feedback entry per output term.
                            let s = slot
                                .feedback
                                .iter()
                                .find(|f| usize::from(f.var) == v)
                                .map_or(0, |f| f.slot);
                            let at = ((h - lag) * m_slots + s) * len;
                            &past[at..at + len]
                        }
                        Term::Output { channel, lag } => {
                            &run.outputs[channel][base - lag..base - lag + len]
                        }
                        Term::Constant { index } => &consts[index * len..(index + 1) * len],
                    })
                    .collect();
                let p = slot.parameters(params);
                let y = &mut cur[m * len..(m + 1) * len];
                y.fill(p[0]);
                // The fed-back regressors that are predictions at this step (lag ≤ h) and
                // used by some gene: the sensitivities flow through these only.
                active.clear();
                vars.clear();
                if sens.is_some() {
                    for (f, fb) in slot.feedback.iter().enumerate() {
                        if fb.lag <= h && slot.used_feedback[f] {
                            active.push(f);
                            vars.push(fb.var);
                        }
                    }
                }
                let c = &mut coef[..active.len() * len];
                c.fill(0.0);
                for (g, tree) in slot.genes.iter().enumerate() {
                    let go = &mut gout[g * len..(g + 1) * len];
                    let w = p[g + 1];
                    let fed = slot.gene_feedback[g]
                        .iter()
                        .any(|&f| slot.feedback[f].lag <= h);
                    if sens.is_some() && fed {
                        // c_f += w_g ∂G_g/∂φ_f for every active f, in one reverse sweep.
                        ev.eval_add_gradient(tree, &cols, w, vars, go, c);
                    } else {
                        ev.eval_into(tree, &cols, go);
                    }
                    for (yi, gi) in y.iter_mut().zip(go.iter()) {
                        *yi += w * gi;
                    }
                }
                let (mid, half) = bounds[m];
                for yi in y.iter_mut() {
                    // NaN counts as diverged too.
                    let d = (*yi - mid).abs();
                    if d.is_nan() || d > half {
                        *yi = f64::NAN;
                    }
                }
                let Some(out) = sens.as_mut() else { continue };
                // Ŝ_m(h) = k_m ∂_direct + Σ_f (k_m / k_c(f)) c_f Ŝ_c(f)(h − d_f).
                let k = scale_of(m);
                for (j, &f) in active.iter().enumerate() {
                    let ratio = k / scale_of(slot.feedback[f].slot);
                    // Scaling by exactly 1 (every single-model case) would change nothing.
                    if ratio.to_bits() != 1.0f64.to_bits() {
                        for v in &mut c[j * len..(j + 1) * len] {
                            *v *= ratio;
                        }
                    }
                }
                let ng = slot.genes.len();
                let y = &cur[m * len..(m + 1) * len];
                for q in 0..np {
                    let col = &mut *out.cols[q];
                    let (past_s, cur_s) = col.split_at_mut(h * scored * len);
                    let pq = &mut partner_sens
                        [q * horizon * partners * len..(q + 1) * horizon * partners * len];
                    let (past_p, cur_p) = pq.split_at_mut(h * partners * len);
                    let dst = if m < scored {
                        &mut cur_s[m * len..(m + 1) * len]
                    } else {
                        &mut cur_p[(m - scored) * len..(m - scored + 1) * len]
                    };
                    let rel = slot.free_offset().map_or(usize::MAX, |o| q.wrapping_sub(o));
                    let direct = if rel == 0 {
                        Direct::Fill(k)
                    } else if rel <= ng {
                        Direct::Scaled(k, &gout[(rel - 1) * len..rel * len])
                    } else {
                        Direct::Fill(0.0)
                    };
                    let mut terms = active.iter().enumerate().map(|(j, &f)| {
                        let fb = slot.feedback[f];
                        let back = h - fb.lag;
                        let src = if fb.slot < scored {
                            let at = (back * scored + fb.slot) * len;
                            &past_s[at..at + len]
                        } else {
                            let at = (back * partners + fb.slot - scored) * len;
                            &past_p[at..at + len]
                        };
                        (&c[j * len..(j + 1) * len], src)
                    });
                    // Diverged rows of a scored slot get no gradient (their residual is NaN).
                    let mask = (m < scored).then_some(y);
                    sensitivity_step(dst, direct, &mut terms, active.len(), mask);
                }
            }
        }
    }

    /// Iterated predictions for every start of `starts`: `[segment][h][slot][i]`, segment after
    /// segment (the layout of [`HorizonPrediction`]).
    pub(crate) fn predict_all(
        &self,
        runs: &[NarxRun],
        starts: &Starts,
        params: &[f64],
        bounds: &[(f64, f64)],
        parallel: bool,
    ) -> Vec<f64> {
        let per_start = starts.horizon * self.slots.len();
        let mut out = vec![0.0; starts.total * per_start];
        let chunks = split_by_segments(&mut out, &starts.segments, per_start);
        let work = |ws: &mut Workspace, (seg, chunk): (&Segment, &mut [f64])| {
            self.run_segment(
                ws,
                &runs[seg.run],
                *seg,
                starts.horizon,
                params,
                bounds,
                chunk,
                None,
            );
        };
        if parallel {
            starts
                .segments
                .par_iter()
                .zip(chunks)
                .for_each_init(Workspace::default, work);
        } else {
            let mut ws = Workspace::default();
            starts
                .segments
                .iter()
                .zip(chunks)
                .for_each(|x| work(&mut ws, x));
        }
        out
    }
}

/// Splits `out` into one chunk per segment of `seg.len · per_start` entries.
pub(crate) fn split_by_segments<'b>(
    mut out: &'b mut [f64],
    segments: &[Segment],
    per_start: usize,
) -> Vec<&'b mut [f64]> {
    let mut chunks = Vec::with_capacity(segments.len());
    for s in segments {
        let (a, b) = out.split_at_mut(s.len * per_start);
        chunks.push(a);
        out = b;
    }
    chunks
}

/// Consecutive start times `first, first + 1, …, first + len − 1` of run `run`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Segment {
    /// Index of the run.
    pub run: usize,
    /// First start time (the first predicted sample).
    pub first: usize,
    /// Number of starts.
    pub len: usize,
}

/// Which start times a horizon prediction or objective uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum StartSelection {
    /// Every start `s` with `max_lag ≤ s ≤ n − P` in every run (eq. 4).
    #[default]
    All,
    /// A deterministic subsample: the starts are cut into segments of `segment_len`
    /// consecutive starts, and `ceil(fraction · segments)` of them (at least one) are drawn
    /// without replacement by the ChaCha8 stream `gp_core::rng::stream(seed, &[SUBSAMPLE_STREAM])`
    /// (the workspace's one derivation of streams, with a tag of its own), then kept in time
    /// order.
    /// Contiguous segments keep the evaluation batched and copy-free.
    Subsample {
        /// Starts per segment (≥ 1).
        segment_len: usize,
        /// Fraction of segments kept, in `(0, 1]`.
        fraction: f64,
        /// Seed of the draw.
        seed: u64,
    },
    /// The first start of every run (`s = max_lag`) only: with the horizon `P = n − max_lag`
    /// of the shortest run, a free-run simulation of every run (truncated to the shortest).
    First,
}

/// The start times of a horizon prediction, as segments, with the horizon `P`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Starts {
    segments: Vec<Segment>,
    total: usize,
    horizon: usize,
}

impl Starts {
    /// Every start `s` with `max_lag ≤ s ≤ n − horizon` of every run (so all `horizon`
    /// predictions of a start lie in its run), selected by `selection`, in segments of at most
    /// `block_len` starts.
    ///
    /// # Errors
    /// [`NarxError::InvalidConfig`] for `horizon == 0`, `block_len == 0` or a bad subsample;
    /// [`NarxError::NoData`] when no run has a start.
    pub fn new(
        runs: &[NarxRun],
        max_lag: usize,
        horizon: usize,
        selection: StartSelection,
        block_len: usize,
    ) -> Result<Starts, NarxError> {
        if horizon == 0 {
            return Err(NarxError::InvalidConfig {
                name: "horizon",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        if block_len == 0 {
            return Err(NarxError::InvalidConfig {
                name: "block_len",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        let mut segments = Vec::new();
        let piece = match selection {
            StartSelection::All | StartSelection::First => block_len,
            StartSelection::Subsample {
                segment_len,
                fraction,
                ..
            } => {
                if segment_len == 0 {
                    return Err(NarxError::InvalidConfig {
                        name: "segment_len",
                        value: "0".into(),
                        expected: "at least 1",
                    });
                }
                if !(fraction > 0.0 && fraction <= 1.0) {
                    return Err(NarxError::InvalidConfig {
                        name: "fraction",
                        value: fraction.to_string(),
                        expected: "in (0, 1]",
                    });
                }
                segment_len.min(block_len)
            }
        };
        for (ri, r) in runs.iter().enumerate() {
            let n = r.len();
            if n < max_lag.saturating_add(horizon) {
                continue;
            }
            let last = match selection {
                StartSelection::First => max_lag,
                _ => n - horizon, // inclusive
            };
            let mut s = max_lag;
            while s <= last {
                let len = piece.min(last + 1 - s);
                segments.push(Segment {
                    run: ri,
                    first: s,
                    len,
                });
                s += len;
            }
        }
        if segments.is_empty() {
            return Err(NarxError::NoData {
                reason: format!(
                    "no run has {} samples, needed for lags up to {max_lag} and a horizon of {horizon}",
                    max_lag.saturating_add(horizon)
                ),
            });
        }
        if let StartSelection::Subsample { fraction, seed, .. } = selection {
            let keep =
                ((fraction * segments.len() as f64).ceil() as usize).clamp(1, segments.len());
            let mut rng = gp_core::rng::stream(seed, &[SUBSAMPLE_STREAM]);
            // Partial Fisher–Yates over indices, then back to time order.
            let mut idx: Vec<usize> = (0..segments.len()).collect();
            for i in 0..keep {
                let j = rng.random_range(i..idx.len());
                idx.swap(i, j);
            }
            let mut chosen = idx[..keep].to_vec();
            chosen.sort_unstable();
            segments = chosen.into_iter().map(|i| segments[i]).collect();
        }
        let total = segments.iter().map(|s| s.len).sum();
        Ok(Starts {
            segments,
            total,
            horizon,
        })
    }

    /// The segments, in order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Number of starts.
    pub fn len(&self) -> usize {
        self.total
    }

    /// Whether there are no starts (never true for a built set).
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// The horizon `P`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Every start as (run, start time), in order.
    pub fn iter(&self) -> impl Iterator<Item = RowIndex> + '_ {
        self.segments
            .iter()
            .flat_map(|s| (s.first..s.first + s.len).map(move |k| RowIndex { run: s.run, k }))
    }
}

/// Iterated predictions for every start and horizon.
#[derive(Clone, Debug, PartialEq)]
pub struct HorizonPrediction {
    starts: Starts,
    slots: usize,
    /// `[segment][h][slot][i]`.
    values: Vec<f64>,
    offsets: Vec<usize>,
}

impl HorizonPrediction {
    /// The starts predicted from.
    pub fn starts(&self) -> &Starts {
        &self.starts
    }

    /// The prediction of model `slot` for time `s + h − 1` from start number `start` (in the
    /// order of [`Starts::iter`]), for horizon `h` in `1..=P`. NaN when diverged.
    ///
    /// # Panics
    /// If an index is out of range.
    #[track_caller]
    pub fn get(&self, slot: usize, start: usize, h: usize) -> f64 {
        assert!(
            slot < self.slots && h >= 1 && h <= self.starts.horizon,
            "index out of range"
        );
        let seg = self.offsets.partition_point(|&o| o <= start) - 1;
        let s = self.starts.segments[seg];
        let i = start - self.offsets[seg];
        let base = self.offsets[seg] * self.starts.horizon * self.slots;
        self.values[base + ((h - 1) * self.slots + slot) * s.len + i]
    }
}

/// A predicted series aligned with a run: `values[slot][i]` predicts the sample at time
/// `first + i`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredictedSeries {
    /// Time index of the first predicted sample.
    pub first: usize,
    /// Output channel of each model, aligned with `values`.
    pub outputs: Vec<usize>,
    /// One series per model; NaN where the prediction diverged.
    pub values: Vec<Vec<f64>>,
}

impl PredictedSeries {
    /// The measured samples the series predicts, for model `slot`.
    ///
    /// # Panics
    /// If the run is shorter than the series.
    #[track_caller]
    pub fn measured<'r>(&self, run: &'r NarxRun, slot: usize) -> &'r [f64] {
        &run.outputs[self.outputs[slot]][self.first..self.first + self.values[slot].len()]
    }

    /// Number of predicted samples.
    pub fn len(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }

    /// Whether nothing was predicted.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// `(min, max)` of output `output`'s measured samples over `runs` (`(+∞, −∞)` when there are
/// none).
fn measured_range(runs: &[NarxRun], output: usize) -> (f64, f64) {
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
/// [`Predictor::with_divergence_bounds`]).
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
    outputs: Vec<OutputBounds>,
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

/// One or several output models, iterated jointly: the user-facing prediction entry point.
///
/// # Examples
/// A first-order system `y(k) = 0.5·y(k−1) + u(k−1)` as a two-gene model.
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec, Predictor};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// // Variables: 0 = u(k-1), 1 = y(k-1).
/// let model = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
///                        0.0, vec![1.0, 0.5]);
/// let u = vec![1.0, 0.0, 0.0, 2.0, 0.0];
/// let mut y = vec![0.0; 5];
/// for k in 1..5 { y[k] = 0.5 * y[k - 1] + u[k - 1]; }
/// let run = NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y.clone()], constants: vec![] };
/// let p = Predictor::single(&spec, 0, &model).unwrap();
/// let free = p.simulate(&run).unwrap();
/// assert_eq!(free.first, 1);
/// assert_eq!(free.values[0], &y[1..]);
/// ```
#[derive(Clone, Debug)]
pub struct Predictor<'a> {
    recursion: Recursion<'a>,
    params: Vec<f64>,
    divergence_factor: f64,
    /// Bounds fixed beforehand; `None`: from the runs predicted.
    divergence_bounds: Option<DivergenceBounds>,
    parallel: bool,
}

impl<'a> Predictor<'a> {
    /// A predictor of the given `(output, model)` pairs, iterated jointly.
    ///
    /// # Errors
    /// [`NarxError::ModelMismatch`] when an output is out of range or predicted twice, a gene
    /// uses a variable outside its model's terminal set, or a model feeds back an output no
    /// model predicts.
    pub fn new(spec: &NarxSpec, models: &[(usize, &'a Model)]) -> Result<Predictor<'a>, NarxError> {
        let genes: Vec<_> = models.iter().map(|&(o, m)| (o, m.genes(), None)).collect();
        let recursion = Recursion::new(spec, &genes)?;
        let params = models.iter().flat_map(|(_, m)| m.parameters()).collect();
        Ok(Predictor {
            recursion,
            params,
            divergence_factor: DEFAULT_DIVERGENCE_FACTOR,
            divergence_bounds: None,
            parallel: true,
        })
    }

    /// A predictor of one output's model (uncoupled, or any model that feeds back only its own
    /// output).
    ///
    /// # Errors
    /// As [`Predictor::new`].
    pub fn single(
        spec: &NarxSpec,
        output: usize,
        model: &'a Model,
    ) -> Result<Predictor<'a>, NarxError> {
        Predictor::new(spec, &[(output, model)])
    }

    /// Sets the divergence factor (see the module docs).
    ///
    /// # Panics
    /// If `factor` is not positive.
    #[track_caller]
    pub fn with_divergence_factor(mut self, factor: f64) -> Predictor<'a> {
        assert!(factor > 0.0, "divergence factor must be > 0, got {factor}");
        self.divergence_factor = factor;
        self
    }

    /// Judges divergence against `bounds` fixed beforehand (usually
    /// [`DivergenceBounds::from_runs`] over the training runs) instead of the range of the runs
    /// predicted; the divergence factor still applies. Without it (the default) the bounds
    /// come from the runs predicted (see the module docs).
    ///
    /// # Errors
    /// [`NarxError::ModelMismatch`] when `bounds` has not one entry per output of the
    /// specification.
    ///
    /// # Examples
    /// A test run that climbs far beyond the training range: judged by its own range the
    /// model's free run never diverges; judged by the training range it does.
    /// ```
    /// use gp_core::{Symbol, Tree};
    /// use mggp::Model;
    /// use mggp::narx::{Channel, Coupling, DivergenceBounds, NarxRun, NarxSpec, Predictor};
    /// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
    ///                          vec![], Coupling::Uncoupled).unwrap();
    /// // y(k) = y(k-1) + u(k-1): an integrator.
    /// let model = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
    ///                        0.0, vec![1.0, 1.0]);
    /// let run = |name: &str, n: usize, step: f64| {
    ///     let u = vec![step; n];
    ///     let y: Vec<f64> = (0..n).map(|k| step * k as f64).collect();
    ///     NarxRun { name: name.into(), inputs: vec![u], outputs: vec![y], constants: vec![] }
    /// };
    /// let train = run("train", 10, 0.1); // y in [0, 0.9]
    /// let test = run("test", 200, 1.0); // y in [0, 199]
    /// let bounds = DivergenceBounds::from_runs(&spec, &[train]).unwrap();
    /// let own = Predictor::single(&spec, 0, &model).unwrap();
    /// assert!(own.simulate(&test).unwrap().values[0].iter().all(|v| v.is_finite()));
    /// let fixed = own.clone().with_divergence_bounds(bounds).unwrap();
    /// assert!(fixed.simulate(&test).unwrap().values[0].iter().any(|v| v.is_nan()));
    /// ```
    pub fn with_divergence_bounds(
        mut self,
        bounds: DivergenceBounds,
    ) -> Result<Predictor<'a>, NarxError> {
        bounds.check_outputs(&self.recursion.spec)?;
        self.divergence_bounds = Some(bounds);
        Ok(self)
    }

    /// The bounds fixed by [`Predictor::with_divergence_bounds`], if any.
    pub fn divergence_bounds(&self) -> Option<&DivergenceBounds> {
        self.divergence_bounds.as_ref()
    }

    /// The `(midpoint, half-width)` per slot for predicting `runs`.
    fn bounds(&self, runs: &[NarxRun]) -> Vec<(f64, f64)> {
        match &self.divergence_bounds {
            // Checked against the specification when set.
            Some(b) => self.recursion.fixed_bounds(b, self.divergence_factor),
            None => self.recursion.bounds(runs, self.divergence_factor),
        }
    }

    /// Whether segments run on rayon (default true; results are identical either way).
    pub fn with_parallel(mut self, parallel: bool) -> Predictor<'a> {
        self.parallel = parallel;
        self
    }

    /// The output channel of each model, in order.
    pub fn outputs(&self) -> Vec<usize> {
        self.recursion.slots.iter().map(|s| s.output).collect()
    }

    /// The largest lag of any model: predictions start at `max_lag`.
    pub fn max_lag(&self) -> usize {
        self.recursion.max_lag
    }

    /// Iterated predictions over horizons `1..=horizon` from every start of `runs` chosen by
    /// `selection` (see [`Starts::new`]); divergence bounds come from `runs` unless fixed by
    /// [`Predictor::with_divergence_bounds`].
    ///
    /// # Errors
    /// A run's validation error, or [`Starts::new`]'s.
    pub fn predict_horizons(
        &self,
        runs: &[NarxRun],
        horizon: usize,
        selection: StartSelection,
    ) -> Result<HorizonPrediction, NarxError> {
        validate_runs(&self.recursion.spec, runs)?;
        let starts = Starts::new(
            runs,
            self.recursion.max_lag,
            horizon,
            selection,
            DEFAULT_BLOCK_LEN,
        )?;
        let bounds = self.bounds(runs);
        let values =
            self.recursion
                .predict_all(runs, &starts, &self.params, &bounds, self.parallel);
        let mut offsets = Vec::with_capacity(starts.segments.len());
        let mut o = 0;
        for s in &starts.segments {
            offsets.push(o);
            o += s.len;
        }
        Ok(HorizonPrediction {
            slots: self.recursion.slots.len(),
            starts,
            values,
            offsets,
        })
    }

    /// The k-step-ahead series of `run` (see the module docs): `values[slot][i]` predicts time
    /// `first + i` with `first = max_lag + k − 1`, from measured outputs up to
    /// `first + i − k`.
    ///
    /// # Errors
    /// A run's validation error, [`NarxError::InvalidConfig`] for `k == 0`, and
    /// [`NarxError::NoData`] when the run is shorter than `max_lag + k`.
    pub fn k_step(&self, run: &NarxRun, k: usize) -> Result<PredictedSeries, NarxError> {
        let runs = std::slice::from_ref(run);
        validate_runs(&self.recursion.spec, runs)?;
        let starts = Starts::new(
            runs,
            self.recursion.max_lag,
            k,
            StartSelection::All,
            DEFAULT_BLOCK_LEN,
        )?;
        let bounds = self.bounds(runs);
        let values =
            self.recursion
                .predict_all(runs, &starts, &self.params, &bounds, self.parallel);
        let m = self.recursion.slots.len();
        let mut series = vec![Vec::with_capacity(starts.total); m];
        let mut base = 0;
        for s in &starts.segments {
            for (slot, out) in series.iter_mut().enumerate() {
                let at = base + ((k - 1) * m + slot) * s.len;
                out.extend_from_slice(&values[at..at + s.len]);
            }
            base += s.len * k * m;
        }
        Ok(PredictedSeries {
            first: self.recursion.max_lag + k - 1,
            outputs: self.outputs(),
            values: series,
        })
    }

    /// One-step-ahead prediction of `run` (the k-step series for `k = 1`).
    ///
    /// # Errors
    /// As [`Predictor::k_step`].
    pub fn one_step(&self, run: &NarxRun) -> Result<PredictedSeries, NarxError> {
        self.k_step(run, 1)
    }

    /// Free-run simulation of `run`: measured outputs only before `max_lag`, then the models'
    /// own predictions to the end of the run, driven by the measured inputs.
    ///
    /// # Errors
    /// A run's validation error, and [`NarxError::NoData`] when the run has no sample after
    /// `max_lag`.
    pub fn simulate(&self, run: &NarxRun) -> Result<PredictedSeries, NarxError> {
        let runs = std::slice::from_ref(run);
        validate_runs(&self.recursion.spec, runs)?;
        let lag = self.recursion.max_lag;
        if run.len() <= lag {
            return Err(NarxError::NoData {
                reason: format!(
                    "run `{}` has {} samples, a free run needs more than the largest lag {lag}",
                    run.name,
                    run.len()
                ),
            });
        }
        let horizon = run.len() - lag;
        let seg = Segment {
            run: 0,
            first: lag,
            len: 1,
        };
        let m = self.recursion.slots.len();
        let bounds = self.bounds(runs);
        let mut pred = vec![0.0; horizon * m];
        self.recursion.run_segment(
            &mut Workspace::default(),
            run,
            seg,
            horizon,
            &self.params,
            &bounds,
            &mut pred,
            None,
        );
        let values = (0..m)
            .map(|slot| (0..horizon).map(|h| pred[h * m + slot]).collect())
            .collect();
        Ok(PredictedSeries {
            first: lag,
            outputs: self.outputs(),
            values,
        })
    }

    /// Metrics of the k-step series of every run, per model and run: `result[slot][run]`.
    ///
    /// # Errors
    /// As [`Predictor::k_step`].
    pub fn k_step_metrics(
        &self,
        runs: &[NarxRun],
        k: usize,
    ) -> Result<Vec<Vec<super::metrics::Metrics>>, NarxError> {
        let mut out = vec![Vec::with_capacity(runs.len()); self.recursion.slots.len()];
        for run in runs {
            let s = self.k_step(run, k)?;
            for (slot, o) in out.iter_mut().enumerate() {
                o.push(super::metrics::Metrics::of(
                    s.measured(run, slot),
                    &s.values[slot],
                ));
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narx::spec::{Channel, Coupling};
    use gp_core::Symbol;
    use proptest::prelude::*;

    /// One input `u`, two outputs `x` and `a` with lags 1 and 2, coupled or not.
    fn spec2(coupling: Coupling) -> NarxSpec {
        NarxSpec::new(
            vec![Channel::new("u", [1])],
            vec![Channel::new("x", [1, 2]), Channel::new("a", [1, 2])],
            vec![],
            coupling,
        )
        .unwrap()
    }

    fn run2(name: &str, u: Vec<f64>, x: Vec<f64>, a: Vec<f64>) -> NarxRun {
        NarxRun {
            name: name.into(),
            inputs: vec![u],
            outputs: vec![x, a],
            constants: vec![],
        }
    }

    /// `y(k) = y(k−1) + u(k−1)`, an integrator, as a model of output 0 (variables of
    /// [`spec2`] uncoupled: 0 = u(k−1), 1 = x(k−1), 2 = x(k−2)).
    fn integrator() -> Model {
        Model::new(
            vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
            0.0,
            vec![1.0, 1.0],
        )
    }

    /// A ramp `x(k) = step·k` driven by `u = step`, which the integrator predicts exactly.
    fn ramp(name: &str, n: usize, step: f64) -> NarxRun {
        run2(
            name,
            vec![step; n],
            (0..n).map(|k| step * k as f64).collect(),
            vec![0.0; n],
        )
    }

    fn diverged(values: &[f64]) -> usize {
        values.iter().filter(|v| v.is_nan()).count()
    }

    /// A test run whose own range is huge: judged by its own range the integrator never
    /// diverges (it predicts the run exactly); judged by the training range (x in [0, 0.9],
    /// so beyond 0.45 ± 10·0.9) it does, from x = 9.45 on, in every prediction kind.
    #[test]
    fn training_bounds_report_divergence_own_bounds_do_not() {
        let spec = spec2(Coupling::Uncoupled);
        let model = integrator();
        let train = ramp("train", 10, 0.1);
        let test = ramp("test", 300, 1.0);
        let bounds = DivergenceBounds::from_runs(&spec, std::slice::from_ref(&train)).unwrap();
        assert_eq!(
            bounds.outputs()[0].midpoint.to_bits(),
            (0.5 * (0.1 * 9.0_f64)).to_bits()
        );
        assert_eq!(
            bounds.outputs()[0].half_range.to_bits(),
            (0.5 * (0.1 * 9.0_f64)).to_bits()
        );
        let own = Predictor::single(&spec, 0, &model).unwrap();
        let fixed = own.clone().with_divergence_bounds(bounds.clone()).unwrap();
        assert!(own.divergence_bounds().is_none());
        assert_eq!(fixed.divergence_bounds(), Some(&bounds));

        let free_own = own.simulate(&test).unwrap();
        assert_eq!(diverged(&free_own.values[0]), 0);
        assert_eq!(free_own.values[0], &test.outputs[0][free_own.first..]);
        let free_fixed = fixed.simulate(&test).unwrap();
        // x(k) = k is diverged once k − 0.45 > 9, i.e. from time 10 on (NaN then propagates
        // to the end).
        let first_nan = free_fixed.values[0]
            .iter()
            .position(|v| v.is_nan())
            .unwrap();
        assert_eq!(first_nan + free_fixed.first, 10);
        assert_eq!(diverged(&free_fixed.values[0]), 300 - 10);

        let k_own = own.k_step(&test, 5).unwrap();
        assert_eq!(diverged(&k_own.values[0]), 0);
        let k_fixed = fixed.k_step(&test, 5).unwrap();
        assert!(diverged(&k_fixed.values[0]) > 250);

        let runs = [train.clone(), test.clone()];
        let h_own = own.predict_horizons(&runs, 3, StartSelection::All).unwrap();
        let h_fixed = fixed
            .predict_horizons(&runs, 3, StartSelection::All)
            .unwrap();
        let count = |h: &HorizonPrediction| {
            (0..h.starts().len())
                .filter(|&i| h.get(0, i, 3).is_nan())
                .count()
        };
        assert_eq!(count(&h_own), 0);
        assert!(count(&h_fixed) > 250);
        // The training run itself stays inside its own bounds either way.
        // (Its starts 2..=7 are the first six.)
        assert!((0..6).all(|i| h_fixed.get(0, i, 3).is_finite()));
    }

    /// The factor still applies to fixed bounds: at factor 1000 the same test run is inside.
    #[test]
    fn the_factor_scales_fixed_bounds() {
        let spec = spec2(Coupling::Uncoupled);
        let model = integrator();
        let bounds = DivergenceBounds::from_runs(&spec, &[ramp("train", 10, 0.1)]).unwrap();
        let p = Predictor::single(&spec, 0, &model)
            .unwrap()
            .with_divergence_factor(1000.0)
            .with_divergence_bounds(bounds)
            .unwrap();
        // 0.45 + 1000·0.9 = 900.45 > 299.
        assert_eq!(
            diverged(&p.simulate(&ramp("test", 300, 1.0)).unwrap().values[0]),
            0
        );
    }

    #[test]
    fn bounds_round_trip_through_json_bit_for_bit() {
        let spec = spec2(Coupling::Coupled);
        let x: Vec<f64> = (0..40)
            .map(|k| (k as f64 * 0.37).sin() * 1e-3 + 1.0 / 3.0)
            .collect();
        let a: Vec<f64> = (0..40).map(|k| (k as f64 * 0.11).cos() * 7.3e5).collect();
        let b = DivergenceBounds::from_runs(&spec, &[run2("r", vec![0.0; 40], x, a)]).unwrap();
        let json = serde_json::to_string(&b).unwrap();
        let back: DivergenceBounds = serde_json::from_str(&json).unwrap();
        assert_eq!(back.outputs().len(), 2);
        for (p, q) in b.outputs().iter().zip(back.outputs()) {
            assert_eq!(p.midpoint.to_bits(), q.midpoint.to_bits());
            assert_eq!(p.half_range.to_bits(), q.half_range.to_bits());
        }
    }

    #[test]
    fn bad_bounds_are_clear_errors() {
        let ob = |midpoint, half_range| OutputBounds {
            midpoint,
            half_range,
        };
        let field = |r: Result<DivergenceBounds, NarxError>| match r {
            Err(NarxError::InvalidConfig { name, value, .. }) => format!("{name}: {value}"),
            other => panic!("expected InvalidConfig, got {other:?}"),
        };
        assert_eq!(
            field(DivergenceBounds::new(vec![ob(0.0, 1.0), ob(f64::NAN, 1.0)])),
            "divergence_bounds.midpoint: output 1: NaN"
        );
        assert_eq!(
            field(DivergenceBounds::new(vec![ob(0.0, -2.0)])),
            "divergence_bounds.half_range: output 0: -2"
        );
        for bad in [0.0, f64::NAN, f64::INFINITY] {
            assert!(
                field(DivergenceBounds::new(vec![ob(0.0, bad)]))
                    .starts_with("divergence_bounds.half_range: output 0")
            );
        }
        assert!(field(DivergenceBounds::new(vec![ob(f64::INFINITY, 1.0)])).contains("midpoint"));
        assert!(field(DivergenceBounds::new(vec![])).contains("no outputs"));
        // A file is checked the same way.
        let err = serde_json::from_str::<DivergenceBounds>(
            r#"{"outputs":[{"midpoint":0.0,"half_range":-1.0}]}"#,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("half_range") && err.contains("-1"), "{err}");
        let err = serde_json::from_str::<DivergenceBounds>(
            r#"{"outputs":[{"midpoint":0.0,"half_range":1.0}],"extra":1}"#,
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("extra"), "{err}");
        // Bounds of another specification do not fit.
        let one = DivergenceBounds::new(vec![ob(0.0, 1.0)]).unwrap();
        let model = integrator();
        let p = Predictor::single(&spec2(Coupling::Uncoupled), 0, &model).unwrap();
        assert!(matches!(
            p.with_divergence_bounds(one),
            Err(NarxError::ModelMismatch { .. })
        ));
    }

    #[test]
    fn constant_output_gets_the_documented_floor_and_no_runs_is_an_error() {
        let spec = spec2(Coupling::Uncoupled);
        let b = DivergenceBounds::from_runs(
            &spec,
            &[run2("c", vec![0.0; 5], vec![-3e9; 5], vec![0.5; 5])],
        )
        .unwrap();
        assert_eq!(b.outputs()[0].midpoint.to_bits(), (-3e9f64).to_bits());
        assert_eq!(
            b.outputs()[0].half_range.to_bits(),
            (0.5 * (1e-9 * 3e9_f64)).to_bits()
        );
        assert_eq!(
            b.outputs()[1].half_range.to_bits(),
            (0.5 * 1e-9f64).to_bits()
        );
        assert!(matches!(
            DivergenceBounds::from_runs(&spec, &[]),
            Err(NarxError::NoData { .. })
        ));
    }

    /// A linear model of each output with random weights (some stable, some not, so that
    /// divergence happens): the variables of [`spec2`] are u(k−1), own lags, and in coupled
    /// mode the other output's lags.
    fn linear_models(coupling: Coupling, w: &[f64]) -> Vec<Model> {
        let vars = match coupling {
            Coupling::Uncoupled => 3,
            Coupling::Coupled => 5,
        };
        (0..2)
            .map(|o| {
                let genes = (0..vars)
                    .map(|v| Tree::leaf(Symbol::Var(v as u16)))
                    .collect();
                Model::new(genes, w[o * 6], w[o * 6 + 1..o * 6 + 1 + vars].to_vec())
            })
            .collect()
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

        /// With bounds fixed to `from_runs` of the runs predicted, every prediction (horizon,
        /// k-step, free run) equals the default's bit for bit, diverged values included.
        #[test]
        fn bounds_from_the_predicted_runs_equal_the_default(
            coupled in any::<bool>(),
            w in prop::collection::vec(-1.3f64..1.3, 12),
            data in prop::collection::vec(-5.0f64..5.0, 3 * 60),
            n in 8usize..60,
            scale in prop::sample::select(vec![1e-6, 1.0, 1e4]),
            horizon in 1usize..6,
            factor in prop::sample::select(vec![0.05, 1.0, 10.0]),
        ) {
            let coupling = if coupled { Coupling::Coupled } else { Coupling::Uncoupled };
            let spec = spec2(coupling);
            let col = |c: usize, from: usize, len: usize| -> Vec<f64> {
                data[c * 60 + from..c * 60 + from + len].iter().map(|v| v * scale).collect()
            };
            let runs = [
                run2("a", col(0, 0, n), col(1, 0, n), col(2, 0, n)),
                run2("b", col(0, 60 - n, n), col(1, 60 - n, n), col(2, 60 - n, n)),
            ];
            let models = linear_models(coupling, &w);
            let pairs = [(0, &models[0]), (1, &models[1])];
            let default = Predictor::new(&spec, &pairs).unwrap().with_divergence_factor(factor);
            let fixed = default
                .clone()
                .with_divergence_bounds(DivergenceBounds::from_runs(&spec, &runs).unwrap())
                .unwrap();
            let h0 = default.predict_horizons(&runs, horizon, StartSelection::All).unwrap();
            let h1 = fixed.predict_horizons(&runs, horizon, StartSelection::All).unwrap();
            prop_assert!(same_bits(&h0.values, &h1.values));
            for run in &runs {
                let own = default
                    .clone()
                    .with_divergence_bounds(
                        DivergenceBounds::from_runs(&spec, std::slice::from_ref(run)).unwrap(),
                    )
                    .unwrap();
                let (s0, s1) = (default.simulate(run).unwrap(), own.simulate(run).unwrap());
                let (k0, k1) = (default.k_step(run, horizon).unwrap(), own.k_step(run, horizon).unwrap());
                for slot in 0..2 {
                    prop_assert!(same_bits(&s0.values[slot], &s1.values[slot]));
                    prop_assert!(same_bits(&k0.values[slot], &k1.values[slot]));
                }
            }
        }
    }

    /// The fused sensitivity passes equal the plain left-to-right sum bit for bit, for any
    /// number of terms (one pass or several), with and without the divergence mask.
    #[test]
    fn fused_sensitivity_step_equals_plain_sum() {
        let n = 37;
        let val = |a: usize, b: usize| ((a * 31 + b * 17) % 23) as f64 / 7.0 - 1.5;
        let gene: Vec<f64> = (0..n).map(|i| val(i, 99)).collect();
        let mask: Vec<f64> = (0..n)
            .map(|i| if i % 5 == 2 { f64::NAN } else { 1.0 })
            .collect();
        let c: Vec<Vec<f64>> = (0..17)
            .map(|j| (0..n).map(|i| val(i, j)).collect())
            .collect();
        let s: Vec<Vec<f64>> = (0..17)
            .map(|j| (0..n).map(|i| val(i, j + 40)).collect())
            .collect();
        for terms in 0..=17 {
            for direct in [Direct::Fill(0.7), Direct::Scaled(0.3, &gene)] {
                for masked in [false, true] {
                    let mut dst = vec![f64::NAN; n];
                    let mut it = (0..terms).map(|j| (&c[j][..], &s[j][..]));
                    let m = masked.then_some(&mask[..]);
                    sensitivity_step(&mut dst, direct, &mut it, terms, m);
                    assert!(it.next().is_none());
                    for i in 0..n {
                        let mut want = match direct {
                            Direct::Fill(k) => k,
                            Direct::Scaled(k, g) => k * g[i],
                        };
                        for j in 0..terms {
                            want += c[j][i] * s[j][i];
                        }
                        if masked && mask[i].is_nan() {
                            want = 0.0;
                        }
                        assert_eq!(dst[i].to_bits(), want.to_bits(), "{terms} terms, row {i}");
                    }
                }
            }
        }
    }
}
