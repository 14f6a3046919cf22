//! The recursion engine: one batched iteration of every model over segments of starts, with
//! forward sensitivities for the horizon objective's Jacobian.

use gp_core::Tree;
use gp_core::eval::{Evaluator, Wrt};
use rayon::prelude::*;

use super::bounds::{measured_range, range_floor};
use super::{DivergenceBounds, Segment, Starts};
use crate::model::Site;
use crate::narx::data::NarxRun;
use crate::narx::error::NarxError;
use crate::narx::spec::{NarxSpec, RegressorSpec, Term};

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
    /// Forward-mode targets and derivatives of a gene holding tuned constants.
    wrt: Vec<Wrt>,
    dout: Vec<f64>,
    /// `θ_g ∂G_g/∂c_q` per tuned constant `q` of the current slot, `[q][i]`.
    cdir: Vec<f64>,
}

/// The numeric constants inside one slot's genes that get sensitivity columns of their own
/// after the free `[bias, weights…]` ones ([`SensOut::constants`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ConstantSites<'c> {
    /// The slot whose genes hold the constants.
    pub(crate) slot: usize,
    /// `(gene, node)` of each constant, in column order.
    pub(crate) sites: &'c [Site],
}

/// Where [`Recursion::run_segment`] writes the sensitivities: this segment's rows of every
/// Jacobian column.
pub(crate) struct SensOut<'s, 'j> {
    /// One slice per free parameter `q`, `[h][t][i]` over the scored slots `t` (the first
    /// `scales.len()` slots), receiving `scales[t] · ∂ŷ_t/∂θ_q`, 0 where `ŷ_t` diverged.
    pub(crate) cols: &'s mut [&'j mut [f64]],
    /// The residual scale of each scored slot.
    pub(crate) scales: &'s [f64],
    /// Constants inside the genes whose columns follow those of the free parameters in
    /// `cols`: `∂ŷ/∂c` flows through the recursion like a weight's, its direct term
    /// `θ_g ∂G_g/∂c` from gp-core's forward mode.
    pub(crate) constants: Option<ConstantSites<'s>>,
}

/// The direct term `k ∂_direct` of a sensitivity: a constant (the bias's `k`, or 0) or `k`
/// times a gene's output (a weight's).
#[derive(Clone, Copy)]
pub(super) enum Direct<'a> {
    Fill(f64),
    Scaled(f64, &'a [f64]),
}

/// `dst = direct + Σ_f c_f · s_f` over the `n` terms, left to right, then 0 where `mask` is
/// NaN; fused in passes of up to eight terms so `dst` is loaded and stored once per pass.
#[inline]
pub(super) fn sensitivity_step<'a>(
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
pub(super) fn fused<const N: usize>(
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
pub(super) fn grow(buf: &mut Vec<f64>, len: usize) {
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
    /// `Ŝ_m = k_m ∂ŷ_m/∂θ`, the recursion of the module docs of [`crate::narx::objective`] reads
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
        let constants = sens.as_ref().and_then(|s| s.constants);
        let np_all = np + constants.map_or(0, |c| c.sites.len());
        debug_assert_eq!(pred.len(), horizon * m_slots * len);
        let Workspace {
            ev,
            consts,
            gout,
            coef,
            partner_sens,
            vars,
            active,
            wrt,
            dout,
            cdir,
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
            debug_assert_eq!(s.cols.len(), np_all);
            debug_assert!(s.cols.iter().all(|c| c.len() == horizon * scored * len));
            grow(partner_sens, np_all * horizon * partners * len);
        }
        if let Some(c) = constants {
            grow(cdir, c.sites.len() * len);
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
                let own = constants.filter(|cs| cs.slot == m);
                for (g, tree) in slot.genes.iter().enumerate() {
                    let go = &mut gout[g * len..(g + 1) * len];
                    let w = p[g + 1];
                    let fed = slot.gene_feedback[g]
                        .iter()
                        .any(|&f| slot.feedback[f].lag <= h);
                    let tuned = own.filter(|cs| cs.sites.iter().any(|&(sg, _)| sg == g));
                    if let Some(cs) = tuned {
                        // Forward mode by the active fed-back variables and this gene's
                        // constants at once.
                        wrt.clear();
                        wrt.extend(vars.iter().map(|&v| Wrt::Var(v)));
                        wrt.extend(
                            cs.sites
                                .iter()
                                .filter(|&&(sg, _)| sg == g)
                                .map(|&(_, node)| Wrt::Const(node)),
                        );
                        grow(dout, wrt.len() * len);
                        let d = &mut dout[..wrt.len() * len];
                        ev.eval_with_derivatives(tree, &cols, wrt, go, d);
                        for (cj, dj) in c.chunks_mut(len).zip(d.chunks(len)) {
                            for (a, b) in cj.iter_mut().zip(dj) {
                                *a += w * b;
                            }
                        }
                        // The constants' derivatives follow the variables', in site order.
                        let mut by_constant = d.chunks(len).skip(vars.len());
                        for (q, _) in cs.sites.iter().enumerate().filter(|(_, s)| s.0 == g) {
                            let dst = &mut cdir[q * len..(q + 1) * len];
                            let src = by_constant.next().expect("one column per constant");
                            for (a, b) in dst.iter_mut().zip(src) {
                                *a = w * b;
                            }
                        }
                    } else if sens.is_some() && fed {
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
                for q in 0..np_all {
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
                    let direct = if q >= np {
                        match own {
                            Some(_) => Direct::Scaled(k, &cdir[(q - np) * len..(q - np + 1) * len]),
                            None => Direct::Fill(0.0),
                        }
                    } else if rel == 0 {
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
