//! Gene selection by orthogonal least squares over the evolved gene pool
//! ([`IdentifyConfig::gene_pool`]).
//!
//! The evolution's individuals hold at most `max_genes` genes each and selection sees whole
//! individuals, so a useful gene found by one individual and another found by a second one
//! never meet in one model unless crossover happens to join them. This step pools the
//! distinct genes of the evolution's fronts ([`GenePoolCollector`]) and picks at most
//! `max_genes` of them by forward orthogonal least squares on the error reduction ratio
//! ([`select_genes`]), the scheme FROLS uses for monomials
//! ([`crate::narx::frols`], Billings 2013, ch. 3), here over evolved bases as in FFX's
//! pathwise regression (McConaghy 2011, *FFX: fast, scalable, deterministic symbolic
//! regression technology*, GPTP IX) and in the MGGP variants that prune genes by ERR. The
//! models of the selection path ([`pool_models`]) get the treatment the front's members get
//! (polish on the objective, scores) and join the front with origin
//! [`Origin::Evolved`](super::Origin::Evolved): every gene they hold comes from the evolution.
//!
//! **Determinism.** The pool is ordered by a stable key (the lowest error of an individual
//! that held the gene, then its size, its [`Tree::structural_hash`] and the order in which the
//! fronts met it), never by hash-map iteration; columns are evaluated and projected in
//! parallel but every number is computed by one thread in a fixed order, so the selection
//! does not depend on the thread count.
//!
//! [`IdentifyConfig::gene_pool`]: super::IdentifyConfig::gene_pool

use std::collections::HashMap;
use std::sync::Mutex;

use gp_core::{Symbol, Tree};
use rayon::prelude::*;

use crate::engine::FrontModel;
use crate::fitness::{Candidate, Evaluation, Fitness};
use crate::model::Model;
use crate::narx::frols::{DEPENDENCE_RTOL, EXACT_FIT_RTOL, axpy, dot};
use crate::weights::least_squares;

/// The forward selection path of [`select_genes`].
#[derive(Clone, Debug, PartialEq)]
pub struct GeneSelection {
    /// Indices of the chosen columns, in the order chosen.
    pub chosen: Vec<usize>,
    /// After each step, the error-to-signal ratio `‖r‖²/‖y − ȳ‖²` of the one-step residual
    /// of the bias and the columns chosen so far (non-increasing, in `[0, 1]`).
    pub esr: Vec<f64>,
}

/// Forward orthogonal selection of at most `max_genes` of `columns` by the error reduction
/// ratio, for `target ≈ θ₀ + Σ θᵢ·columns[chosenᵢ]`.
///
/// The bias is always in the model, so the target and the columns are centred first. With
/// `q̂₁..q̂ₖ` the orthonormalised centred columns chosen so far and `y` the centred target, a
/// column `c` with orthogonal part `w = c − Σᵢ (q̂ᵢ·c) q̂ᵢ` has
/// `ERR(c) = (w·y)² / ((w·w)(y·y))` (Billings 2013, eq. 3.29); each step takes the largest
/// (ties: the lower index), orthogonalises it explicitly by modified Gram–Schmidt, twice,
/// and downdates the other columns' `w·w` and `w·y` by one dot product each, as
/// [`crate::narx::frols`] does. Columns with a non-finite entry or a centred norm of zero are
/// never chosen; a column whose orthogonal part has `‖w‖ ≤ DEPENDENCE_RTOL·‖c‖`
/// ([`DEPENDENCE_RTOL`]) is dependent on the chosen ones and skipped from then on. The path
/// stops after `max_genes` steps, when no column is left, when the best ERR is 0 or when the
/// fit is exact to round-off ([`EXACT_FIT_RTOL`]). A target with a non-finite entry or no
/// variance gives an empty selection.
///
/// # Panics
/// If a column's length differs from `target`'s.
///
/// # Examples
/// ```
/// use mggp::narx::identify::select_genes;
/// let x: Vec<f64> = (0..100).map(|k| (k as f64 * 0.37).sin()).collect();
/// let z: Vec<f64> = (0..100).map(|k| (k as f64 * 0.11).cos()).collect();
/// let noise: Vec<f64> = (0..100).map(|k| ((k * 7919 % 13) as f64) / 13.0).collect();
/// let y: Vec<f64> = x.iter().zip(&z).map(|(a, b)| 1.0 + 3.0 * a - 0.5 * b).collect();
/// let s = select_genes(&[&noise, &z, &x], &y, 2);
/// assert_eq!(s.chosen, [2, 1]); // x explains most, then z; the fit is then exact
/// assert!(s.esr[1] < 1e-20);
/// ```
#[track_caller]
pub fn select_genes(columns: &[&[f64]], target: &[f64], max_genes: usize) -> GeneSelection {
    let n = target.len();
    for (i, c) in columns.iter().enumerate() {
        assert_eq!(
            c.len(),
            n,
            "select_genes: column {i} has {} rows, the target has {n}",
            c.len()
        );
    }
    let mut selection = GeneSelection {
        chosen: Vec::new(),
        esr: Vec::new(),
    };
    if n == 0 || !target.iter().all(|v| v.is_finite()) {
        return selection;
    }
    let y = centred(target);
    let yy = dot(&y, &y);
    if !(yy > 0.0 && yy.is_finite()) {
        return selection;
    }
    // Centred columns; `None` for a column that can never be chosen.
    let cols: Vec<Option<Vec<f64>>> = columns
        .par_iter()
        .map(|c| {
            if !c.iter().all(|v| v.is_finite()) {
                return None;
            }
            let c = centred(c);
            let cc = dot(&c, &c);
            (cc > 0.0 && cc.is_finite()).then_some(c)
        })
        .collect();
    let norms0: Vec<f64> = cols
        .iter()
        .map(|c| c.as_ref().map_or(0.0, |c| dot(c, c)))
        .collect();
    let mut norms = norms0.clone();
    let mut ty: Vec<f64> = cols
        .par_iter()
        .map(|c| c.as_ref().map_or(0.0, |c| dot(c, &y)))
        .collect();
    let mut active: Vec<bool> = cols.iter().map(Option::is_some).collect();
    let tol2 = DEPENDENCE_RTOL * DEPENDENCE_RTOL;
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut r = y.clone();
    let cap = max_genes.min(n.saturating_sub(1));
    'path: while selection.chosen.len() < cap {
        let (chosen, q) = loop {
            let mut best: Option<(usize, f64)> = None;
            for j in 0..cols.len() {
                if !active[j] {
                    continue;
                }
                if norms[j] <= tol2 * norms0[j] {
                    active[j] = false;
                    continue;
                }
                let err = ty[j] * ty[j] / (norms[j] * yy);
                if best.is_none_or(|(_, b)| err > b) {
                    best = Some((j, err));
                }
            }
            let Some((j, err)) = best else { break 'path };
            if err.is_nan() || err <= 0.0 {
                break 'path;
            }
            let mut w = cols[j].clone().expect("active columns exist");
            for _ in 0..2 {
                for q in &basis {
                    let a = dot(q, &w);
                    axpy(&mut w, -a, q);
                }
            }
            let ww = dot(&w, &w);
            active[j] = false;
            if ww <= tol2 * norms0[j] {
                continue;
            }
            let s = 1.0 / ww.sqrt();
            w.iter_mut().for_each(|v| *v *= s);
            break (j, w);
        };
        let g = dot(&q, &r);
        axpy(&mut r, -g, &q);
        let rss = dot(&r, &r);
        selection.chosen.push(chosen);
        selection.esr.push(rss / yy);
        if rss <= EXACT_FIT_RTOL * EXACT_FIT_RTOL * yy || selection.chosen.len() == cap {
            break;
        }
        let qy = dot(&q, &y);
        let alpha: Vec<f64> = cols
            .par_iter()
            .zip(&active)
            .map(|(c, &a)| match c {
                Some(c) if a => dot(&q, c),
                _ => 0.0,
            })
            .collect();
        for j in 0..cols.len() {
            if active[j] {
                norms[j] -= alpha[j] * alpha[j];
                ty[j] -= alpha[j] * qy;
            }
        }
        basis.push(q);
    }
    selection
}

/// How [`pool_models`] picks the next gene of the path.
#[derive(Clone, Copy)]
pub(crate) enum PathScore<'s> {
    /// The error reduction ratio of the one-step fit ([`select_genes`]).
    Err,
    /// The smallest score of the model the gene would make with those chosen so far, at
    /// their one-step least-squares weights ([`select_by_score`]).
    Model(&'s (dyn Fn(&Model) -> f64 + Sync)),
    /// [`exchange_genes`] from these genes (appended to the pool where they are not in it),
    /// this many passes, by this score.
    Exchange(&'s [Tree], usize, &'s (dyn Fn(&Model) -> f64 + Sync)),
}

/// Forward selection of at most `max_genes` of `columns` by a score of the whole model: each
/// step, every column not chosen yet is tried with the chosen ones, the bias and weights
/// from one-step least squares ([`least_squares`]) on `target`, and the column whose model
/// has the smallest `score` is taken (ties: the lower index); a column least squares drops
/// (non-finite, constant, dependent on the chosen ones) is not tried. The path stops when no
/// column gives a finite score below the current model's. Returns the chosen indices in the
/// order chosen, with the score after each step. Columns are tried in parallel; every score
/// is computed by one thread, so the path does not depend on the thread count.
///
/// With the horizon objective as the score this is the forward part of simulation-error
/// selection (Piroddi & Spinelli 2003) over evolved genes instead of monomials.
///
/// # Panics
/// If a column's length differs from `target`'s, or `genes` and `columns` differ in length.
#[track_caller]
pub(crate) fn select_by_score(
    genes: &[Tree],
    columns: &[&[f64]],
    target: &[f64],
    max_genes: usize,
    score: &(dyn Fn(&Model) -> f64 + Sync),
) -> (Vec<usize>, Vec<f64>) {
    assert_eq!(
        genes.len(),
        columns.len(),
        "select_by_score: one column per gene"
    );
    let mut chosen: Vec<usize> = Vec::new();
    let mut scores: Vec<f64> = Vec::new();
    let mut current = f64::INFINITY;
    while chosen.len() < max_genes.min(columns.len()) {
        let tried: Vec<f64> = (0..columns.len())
            .into_par_iter()
            .map(|j| {
                if chosen.contains(&j) {
                    return f64::INFINITY;
                }
                let mut cols: Vec<&[f64]> = chosen.iter().map(|&i| columns[i]).collect();
                cols.push(columns[j]);
                let fit = least_squares(&cols, target);
                if fit.dropped.contains(&chosen.len()) {
                    return f64::INFINITY;
                }
                let mut g: Vec<Tree> = chosen.iter().map(|&i| genes[i].clone()).collect();
                g.push(genes[j].clone());
                let s = score(&Model::new(g, fit.bias, fit.weights));
                if s.is_nan() { f64::INFINITY } else { s }
            })
            .collect();
        let mut best: Option<(usize, f64)> = None;
        for (j, &s) in tried.iter().enumerate() {
            if best.is_none_or(|(_, b)| s < b) {
                best = Some((j, s));
            }
        }
        match best {
            Some((j, s)) if s.is_finite() && s < current => {
                chosen.push(j);
                scores.push(s);
                current = s;
            }
            _ => break,
        }
    }
    (chosen, scores)
}

/// Gene exchange from `start` (indices into `genes` and `columns`): each pass tries every
/// exchange of one gene of the current set for one of `columns` not in it, and while the set
/// has fewer than `max_genes` genes every addition, each model with its one-step
/// least-squares bias and weights on `target`; the move of smallest `score` is made (ties:
/// the earlier position, then the lower index) if it is below the current set's. Stops after
/// `passes` passes or when no move improves (a Fedorov-style exchange, with the model's score
/// instead of a design criterion). Returns the final set and its score, never above the
/// start's. A move whose new column least squares drops is not tried; moves are scored in
/// parallel, each by one thread, so the result does not depend on the thread count.
///
/// # Panics
/// If a column's length differs from `target`'s, or `genes` and `columns` differ in length.
#[track_caller]
pub(crate) fn exchange_genes(
    start: &[usize],
    genes: &[Tree],
    columns: &[&[f64]],
    target: &[f64],
    max_genes: usize,
    passes: usize,
    score: &(dyn Fn(&Model) -> f64 + Sync),
) -> (Vec<usize>, f64) {
    assert_eq!(
        genes.len(),
        columns.len(),
        "exchange_genes: one column per gene"
    );
    let model_score = |set: &[usize], fresh: Option<usize>| -> f64 {
        let cols: Vec<&[f64]> = set.iter().map(|&i| columns[i]).collect();
        let fit = least_squares(&cols, target);
        if fresh.is_some_and(|p| fit.dropped.contains(&p)) {
            return f64::INFINITY;
        }
        let g: Vec<Tree> = set.iter().map(|&i| genes[i].clone()).collect();
        let s = score(&Model::new(g, fit.bias, fit.weights));
        if s.is_nan() { f64::INFINITY } else { s }
    };
    let mut set = start.to_vec();
    let mut current = model_score(&set, None);
    for _ in 0..passes {
        // (position, gene): position `set.len()` adds the gene.
        let slots = if set.len() < max_genes {
            set.len() + 1
        } else {
            set.len()
        };
        let moves: Vec<(usize, usize)> = (0..slots)
            .flat_map(|p| (0..columns.len()).map(move |j| (p, j)))
            .filter(|(_, j)| !set.contains(j))
            .collect();
        let scores: Vec<f64> = moves
            .par_iter()
            .map(|&(p, j)| {
                let mut next = set.clone();
                if p == next.len() {
                    next.push(j);
                } else {
                    next[p] = j;
                }
                model_score(&next, Some(p))
            })
            .collect();
        let mut best: Option<(usize, f64)> = None;
        for (m, &s) in scores.iter().enumerate() {
            if best.is_none_or(|(_, b)| s < b) {
                best = Some((m, s));
            }
        }
        match best {
            Some((m, s)) if s < current => {
                let (p, j) = moves[m];
                if p == set.len() {
                    set.push(j);
                } else {
                    set[p] = j;
                }
                current = s;
            }
            _ => break,
        }
    }
    (set, current)
}

/// The models of the selection path over `pool`: the genes `path` picks from the pool's
/// columns on `columns` (a [`crate::narx::Regressors`]' column references) against `target`,
/// at most `max_genes`; for each prefix of the path (every prefix with `prefixes`, else the
/// whole path only) a model with the one-step least-squares bias and weights
/// ([`least_squares`]), by increasing number of genes. Empty when no gene can be chosen.
pub(crate) fn pool_models(
    pool: &[Tree],
    columns: &[&[f64]],
    target: &[f64],
    max_genes: usize,
    prefixes: bool,
    path: PathScore<'_>,
) -> Vec<Model> {
    let mut pool = pool.to_vec();
    let mut start = Vec::new();
    if let PathScore::Exchange(genes, _, _) = path {
        for g in genes {
            let i = match pool.iter().position(|p| p.same_as(g)) {
                Some(i) => i,
                None => {
                    pool.push(g.clone());
                    pool.len() - 1
                }
            };
            if !start.contains(&i) {
                start.push(i);
            }
        }
    }
    let pool = pool.as_slice();
    let values: Vec<Vec<f64>> = pool
        .par_iter()
        .map(|g| gp_core::evaluate(g, columns))
        .collect();
    let refs: Vec<&[f64]> = values.iter().map(Vec::as_slice).collect();
    let (chosen, prefixes) = match path {
        PathScore::Err => (select_genes(&refs, target, max_genes).chosen, prefixes),
        PathScore::Model(score) => (
            select_by_score(pool, &refs, target, max_genes, score).0,
            prefixes,
        ),
        // The exchange's set is one model, not a path.
        PathScore::Exchange(_, passes, score) => (
            exchange_genes(&start, pool, &refs, target, max_genes, passes, score).0,
            false,
        ),
    };
    let k = chosen.len();
    let sizes = if prefixes { 1..=k } else { k..=k };
    sizes
        .filter(|&size| size > 0)
        .map(|size| {
            let chosen = &chosen[..size];
            let cols: Vec<&[f64]> = chosen.iter().map(|&j| refs[j]).collect();
            let fit = least_squares(&cols, target);
            let genes = chosen.iter().map(|&j| pool[j].clone()).collect();
            Model::new(genes, fit.bias, fit.weights)
        })
        .collect()
}

/// A [`Fitness`] that scores as `inner` does and shows the genes of every candidate, with
/// its error, to a [`GenePoolCollector`] ([`PoolSource::Candidates`]): in the order of each
/// batch, which the engine makes in slot order, so the pool does not depend on scheduling.
///
/// [`PoolSource::Candidates`]: super::PoolSource::Candidates
pub(crate) struct PoolingFitness<'f, F> {
    inner: &'f F,
    collector: Mutex<GenePoolCollector>,
}

impl<'f, F: Fitness> PoolingFitness<'f, F> {
    pub(crate) fn new(inner: &'f F) -> Self {
        PoolingFitness {
            inner,
            collector: Mutex::new(GenePoolCollector::default()),
        }
    }

    pub(crate) fn into_collector(self) -> GenePoolCollector {
        self.collector
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

impl<F: Fitness> Fitness for PoolingFitness<'_, F> {
    fn evaluate(&self, candidate: &Candidate<'_>) -> Evaluation {
        self.evaluate_batch(std::slice::from_ref(candidate))
            .pop()
            .expect("one evaluation per candidate")
    }

    fn evaluate_batch(&self, candidates: &[Candidate<'_>]) -> Vec<Evaluation> {
        let evaluations = self.inner.evaluate_batch(candidates);
        let mut collector = self
            .collector
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        for (c, e) in candidates.iter().zip(&evaluations) {
            let error = if e.error.is_finite() {
                e.error
            } else {
                f64::INFINITY
            };
            for g in e.genes.as_deref().unwrap_or(c.genes) {
                collector.add(g, error);
            }
        }
        evaluations
    }
}

/// The distinct genes of the models it is shown, each with the lowest error of a model that
/// held it: the pool of [`select_genes`]. Lookups go through a hash map; the order of the
/// pool never does ([`GenePoolCollector::pool`]).
#[derive(Debug, Default)]
pub(crate) struct GenePoolCollector {
    /// Gene, lowest error of a model holding it, in the order first met.
    genes: Vec<(Tree, f64)>,
    /// `(structural hash, size)` → indices into `genes`.
    index: HashMap<(u64, usize), Vec<usize>>,
}

impl GenePoolCollector {
    /// Adds the genes of every model of `front`.
    pub(crate) fn add_front(&mut self, front: &[FrontModel]) {
        for m in front {
            for g in m.model.genes() {
                self.add(g, m.error);
            }
        }
    }

    /// Adds one gene of a model of error `error`.
    pub(crate) fn add(&mut self, gene: &Tree, error: f64) {
        let key = (gene.structural_hash(), gene.len());
        let slots = self.index.entry(key).or_default();
        match slots.iter().find(|&&i| self.genes[i].0.same_as(gene)) {
            Some(&i) => {
                if error.total_cmp(&self.genes[i].1).is_lt() {
                    self.genes[i].1 = error;
                }
            }
            None => {
                slots.push(self.genes.len());
                self.genes.push((gene.clone(), error));
            }
        }
    }

    /// Distinct genes met so far.
    pub(crate) fn len(&self) -> usize {
        self.genes.len()
    }

    /// At most `max_pool` genes, by the lowest error of a model that held them, then fewer
    /// nodes, then the symbols in postfix order (a total order on distinct genes: the pool
    /// does not depend on the order the genes were met in).
    pub(crate) fn pool(&self, max_pool: usize) -> Vec<Tree> {
        let mut order: Vec<usize> = (0..self.genes.len()).collect();
        order.sort_by(|&a, &b| {
            let (ga, ea) = &self.genes[a];
            let (gb, eb) = &self.genes[b];
            ea.total_cmp(eb)
                .then(ga.len().cmp(&gb.len()))
                .then_with(|| {
                    ga.symbols()
                        .map(symbol_key)
                        .cmp(gb.symbols().map(symbol_key))
                })
                .then(a.cmp(&b))
        });
        order
            .into_iter()
            .take(max_pool)
            .map(|i| self.genes[i].0.clone())
            .collect()
    }
}

/// A total order on symbols: functions in [`Symbol::FUNCTIONS`] order, then variables by
/// index, then constants by bit pattern.
fn symbol_key(s: Symbol) -> (u8, u64) {
    match s {
        Symbol::Var(v) => (u8::MAX - 1, u64::from(v)),
        Symbol::Const(c) => (u8::MAX, c.to_bits()),
        f => (
            Symbol::FUNCTIONS
                .iter()
                .position(|&g| g == f)
                .map_or(u8::MAX - 2, |i| i as u8),
            0,
        ),
    }
}

fn centred(v: &[f64]) -> Vec<f64> {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    v.iter().map(|x| x - mean).collect()
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    fn var(v: u16) -> Tree {
        Tree::leaf(Symbol::Var(v))
    }

    fn mul(a: &Tree, b: &Tree) -> Tree {
        let mut s: Vec<Symbol> = a.symbols().collect();
        s.extend(b.symbols());
        s.push(Symbol::Mul);
        Tree::from_postfix(&s).unwrap()
    }

    /// Columns of `n` rows from deterministic pseudo-random seeds.
    fn data(seeds: &[u64], n: usize) -> Vec<Vec<f64>> {
        seeds
            .iter()
            .map(|&s| {
                let mut x = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (0..n)
                    .map(|_| {
                        x = x
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        ((x >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn exact_model_is_found_and_path_stops() {
        let cols = data(&[1, 2, 3, 4], 80);
        let y: Vec<f64> = (0..80)
            .map(|k| 0.3 + 2.0 * cols[3][k] - cols[1][k])
            .collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let s = select_genes(&refs, &y, 4);
        assert_eq!(s.chosen.len(), 2);
        let mut c = s.chosen.clone();
        c.sort_unstable();
        assert_eq!(c, [1, 3]);
    }

    #[test]
    fn bad_columns_are_never_chosen() {
        let mut cols = data(&[5, 6], 50);
        cols.push(vec![2.0; 50]); // constant: the bias already holds it
        let mut nan = cols[0].clone();
        nan[10] = f64::NAN;
        cols.push(nan);
        cols.push(cols[0].iter().map(|v| 2.0 * v + 1.0).collect()); // dependent on column 0
        let y: Vec<f64> = (0..50).map(|k| cols[0][k] + 0.1 * cols[1][k]).collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let s = select_genes(&refs, &y, 5);
        assert!(!s.chosen.contains(&2) && !s.chosen.contains(&3));
        assert!(!(s.chosen.contains(&0) && s.chosen.contains(&4)));
        assert_eq!(s.chosen.len(), 2);
    }

    #[test]
    fn degenerate_targets_give_nothing() {
        let cols = data(&[7], 20);
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        assert!(select_genes(&refs, &[1.0; 20], 3).chosen.is_empty());
        let mut y = cols[0].clone();
        y[3] = f64::INFINITY;
        assert!(select_genes(&refs, &y, 3).chosen.is_empty());
        assert!(select_genes(&refs, &cols[0], 0).chosen.is_empty());
    }

    #[test]
    fn collector_keeps_distinct_genes_by_lowest_error() {
        let (a, b) = (var(0), var(1));
        let ab = mul(&a, &b);
        let mut c = GenePoolCollector::default();
        let m = |genes: Vec<Tree>, error: f64| FrontModel {
            model: Model::new(genes.clone(), 0.0, vec![1.0; genes.len()]),
            error,
            complexity: 0,
        };
        c.add_front(&[m(vec![a.clone(), ab.clone()], 3.0), m(vec![b.clone()], 2.0)]);
        c.add_front(&[m(vec![ab.clone(), a.clone()], 1.0)]);
        assert_eq!(c.len(), 3);
        // `a` and `ab` reached 1.0, `a` is smaller; `b` 2.0.
        assert_eq!(c.pool(10), [a.clone(), ab, b]);
        assert_eq!(c.pool(1), [a]);
    }

    #[test]
    fn pool_models_are_the_path_prefixes() {
        let cols = data(&[11, 12, 13], 60);
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let y: Vec<f64> = (0..60)
            .map(|k| 1.0 + cols[0][k] * cols[1][k] + 0.2 * cols[2][k])
            .collect();
        let pool = [var(0), var(1), var(2), mul(&var(0), &var(1))];
        let all = pool_models(&pool, &refs, &y, 3, true, PathScore::Err);
        assert_eq!(all.len(), 2); // exact after two genes
        assert_eq!(all[0].genes(), [mul(&var(0), &var(1))]);
        assert_eq!(all[1].genes()[1], var(2));
        assert!((all[1].bias() - 1.0).abs() < 1e-9);
        let last = pool_models(&pool, &refs, &y, 3, false, PathScore::Err);
        assert_eq!(last.len(), 1);
        assert_eq!(last[0].genes(), all[1].genes());
    }

    /// The residual sum of squares of the bias and `chosen` columns, by least squares.
    fn ls_mse(refs: &[&[f64]], chosen: &[usize], y: &[f64]) -> f64 {
        let cols: Vec<&[f64]> = chosen.iter().map(|&j| refs[j]).collect();
        least_squares(&cols, y).mse
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// At most `max_genes` distinct columns; the ESR path is non-increasing and agrees
        /// with least squares on the chosen columns (the oracle); the first choice is the
        /// best single column (brute force); the selection does not depend on the order of
        /// the pool beyond ties (a reversed pool gives the same columns).
        #[test]
        fn selection_invariants(
            seeds in proptest::collection::btree_set(0u64..1000, 2..9),
            coefs in proptest::collection::vec(-2.0f64..2.0, 9),
            max_genes in 1usize..6,
            n in 12usize..60,
        ) {
            // Distinct seeds, distinct columns: no exact ties between columns.
            let seeds: Vec<u64> = seeds.into_iter().collect();
            let cols = data(&seeds, n);
            let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let noise = data(&[4242], n).remove(0);
            // A target nonlinear in the columns, so no subset fits exactly.
            let y: Vec<f64> = (0..n)
                .map(|k| {
                    refs.iter().zip(&coefs).map(|(c, w)| w * c[k]).sum::<f64>()
                        + 0.3 * refs[0][k] * refs[1][k]
                        + 0.05 * noise[k]
                })
                .collect();
            let s = select_genes(&refs, &y, max_genes);
            prop_assert!(s.chosen.len() <= max_genes);
            prop_assert_eq!(s.chosen.len(), s.esr.len());
            let mut distinct = s.chosen.clone();
            distinct.sort_unstable();
            distinct.dedup();
            prop_assert_eq!(distinct.len(), s.chosen.len());
            let var = {
                let m = y.iter().sum::<f64>() / n as f64;
                y.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64
            };
            for k in 0..s.chosen.len() {
                if k > 0 {
                    prop_assert!(s.esr[k] <= s.esr[k - 1] * (1.0 + 1e-12) + 1e-15);
                }
                let mse = ls_mse(&refs, &s.chosen[..=k], &y);
                prop_assert!((mse - s.esr[k] * var).abs() <= 1e-8 * var + 1e-14,
                    "step {}: ls {} against path {}", k, mse, s.esr[k] * var);
            }
            if let Some(&first) = s.chosen.first() {
                let best = (0..refs.len())
                    .map(|j| ls_mse(&refs, &[j], &y))
                    .fold(f64::INFINITY, f64::min);
                prop_assert!(ls_mse(&refs, &[first], &y) <= best * (1.0 + 1e-9) + 1e-15);
            }
            // Deterministic, and the same columns from a reversed pool.
            prop_assert_eq!(&select_genes(&refs, &y, max_genes), &s);
            let rev: Vec<&[f64]> = refs.iter().rev().copied().collect();
            let r = select_genes(&rev, &y, max_genes);
            let back: Vec<usize> = r.chosen.iter().map(|&j| refs.len() - 1 - j).collect();
            prop_assert_eq!(back, s.chosen);
        }

        /// Selection by a model score (here the one-step MSE, so least squares is the
        /// oracle): at most `max_genes` distinct genes, scores strictly decreasing along the
        /// path, the first pick the best single gene, the same path on a second call.
        #[test]
        fn selection_by_score_invariants(
            seeds in proptest::collection::btree_set(0u64..1000, 2..7),
            max_genes in 1usize..5,
        ) {
            let seeds: Vec<u64> = seeds.into_iter().collect();
            let n = 30;
            let cols = data(&seeds, n);
            let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let y: Vec<f64> = (0..n)
                .map(|k| refs[0][k] + 0.5 * refs[1][k] * refs[0][k] - 0.2 * refs[1][k])
                .collect();
            let genes: Vec<Tree> = (0..refs.len() as u16).map(var).collect();
            let score = |m: &Model| {
                let p = m.predict(&refs);
                p.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / n as f64
            };
            let (chosen, scores) = select_by_score(&genes, &refs, &y, max_genes, &score);
            prop_assert!(!chosen.is_empty() && chosen.len() <= max_genes);
            prop_assert_eq!(chosen.len(), scores.len());
            for w in scores.windows(2) {
                prop_assert!(w[1] < w[0]);
            }
            let mut distinct = chosen.clone();
            distinct.sort_unstable();
            distinct.dedup();
            prop_assert_eq!(distinct.len(), chosen.len());
            let best = (0..refs.len())
                .map(|j| ls_mse(&refs, &[j], &y))
                .fold(f64::INFINITY, f64::min);
            prop_assert!(scores[0] <= best * (1.0 + 1e-9) + 1e-15);
            prop_assert_eq!(select_by_score(&genes, &refs, &y, max_genes, &score), (chosen, scores));
        }

        /// Gene exchange with the one-step MSE as the score: the result is never worse than
        /// the individual it starts from (the invariant of the brief: never worse than the
        /// best individual's model built from the same pool), at most `max_genes` distinct
        /// genes, deterministic.
        #[test]
        fn exchange_never_worse_than_its_start(
            seeds in proptest::collection::btree_set(0u64..1000, 3..8),
            start_len in 1usize..4,
            max_genes in 3usize..5,
            passes in 0usize..4,
        ) {
            let seeds: Vec<u64> = seeds.into_iter().collect();
            let n = 30;
            let cols = data(&seeds, n);
            let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let y: Vec<f64> = (0..n)
                .map(|k| refs[refs.len() - 1][k] - refs[1][k] * refs[0][k] + 0.3 * refs[2][k])
                .collect();
            let genes: Vec<Tree> = (0..refs.len() as u16).map(var).collect();
            let score = |m: &Model| {
                let p = m.predict(&refs);
                p.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / n as f64
            };
            let start: Vec<usize> = (0..start_len.min(refs.len())).collect();
            let before = ls_mse(&refs, &start, &y);
            let (set, after) = exchange_genes(&start, &genes, &refs, &y, max_genes, passes, &score);
            prop_assert!(after <= before * (1.0 + 1e-9) + 1e-15, "{} > {}", after, before);
            prop_assert!((ls_mse(&refs, &set, &y) - after).abs() <= 1e-9 * before + 1e-15);
            prop_assert!(set.len() <= max_genes.max(start.len()));
            let mut distinct = set.clone();
            distinct.sort_unstable();
            distinct.dedup();
            prop_assert_eq!(distinct.len(), set.len());
            prop_assert_eq!(
                exchange_genes(&start, &genes, &refs, &y, max_genes, passes, &score),
                (set, after)
            );
        }

        /// The pool model's one-step MSE is never above that of the best model made of any
        /// single gene of the pool, at most `max_genes` genes, and every longer prefix of
        /// the path is at least as accurate as the shorter one.
        #[test]
        fn pool_model_beats_every_single_gene(
            seeds in proptest::collection::vec(0u64..1000, 2..6),
            max_genes in 1usize..5,
        ) {
            let n = 40;
            let cols = data(&seeds, n);
            let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
            let y: Vec<f64> = (0..n).map(|k| refs[0][k] - refs[1][k] * refs[1][k]).collect();
            let vars: Vec<Tree> = (0..refs.len() as u16).map(var).collect();
            let mut pool = vars.clone();
            pool.push(mul(&vars[1], &vars[1]));
            let models = pool_models(&pool, &refs, &y, max_genes, true, PathScore::Err);
            prop_assert!(!models.is_empty());
            let last = models.last().unwrap();
            prop_assert!(last.genes().len() <= max_genes);
            let mse = |m: &Model| {
                let p = m.predict(&refs);
                p.iter().zip(&y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / n as f64
            };
            let single = pool
                .iter()
                .map(|g| {
                    let v = gp_core::evaluate(g, &refs);
                    least_squares(&[&v], &y).mse
                })
                .fold(f64::INFINITY, f64::min);
            prop_assert!(mse(last) <= single * (1.0 + 1e-9) + 1e-15);
            for w in models.windows(2) {
                prop_assert!(mse(&w[1]) <= mse(&w[0]) * (1.0 + 1e-9) + 1e-15);
            }
        }
    }
}
