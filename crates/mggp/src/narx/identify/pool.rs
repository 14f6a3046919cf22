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

use gp_core::Tree;
use rayon::prelude::*;

use crate::engine::FrontModel;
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

/// The models of the selection path over `pool`: the genes [`select_genes`] picks from the
/// pool's columns on `columns` (a [`crate::narx::Regressors`]' column references) against
/// `target`, at most `max_genes`; for each prefix of the path (every prefix with `prefixes`,
/// else the whole path only) a model with the one-step least-squares bias and weights
/// ([`least_squares`]), by increasing number of genes. Empty when no gene can be chosen.
pub(crate) fn pool_models(
    pool: &[Tree],
    columns: &[&[f64]],
    target: &[f64],
    max_genes: usize,
    prefixes: bool,
) -> Vec<Model> {
    let values: Vec<Vec<f64>> = pool
        .par_iter()
        .map(|g| gp_core::evaluate(g, columns))
        .collect();
    let refs: Vec<&[f64]> = values.iter().map(Vec::as_slice).collect();
    let selection = select_genes(&refs, target, max_genes);
    let k = selection.chosen.len();
    let sizes = if prefixes { 1..=k } else { k..=k };
    sizes
        .filter(|&size| size > 0)
        .map(|size| {
            let chosen = &selection.chosen[..size];
            let cols: Vec<&[f64]> = chosen.iter().map(|&j| refs[j]).collect();
            let fit = least_squares(&cols, target);
            let genes = chosen.iter().map(|&j| pool[j].clone()).collect();
            Model::new(genes, fit.bias, fit.weights)
        })
        .collect()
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
    /// nodes, then the structural hash, then the order first met.
    pub(crate) fn pool(&self, max_pool: usize) -> Vec<Tree> {
        let mut order: Vec<usize> = (0..self.genes.len()).collect();
        order.sort_by(|&a, &b| {
            let (ga, ea) = &self.genes[a];
            let (gb, eb) = &self.genes[b];
            ea.total_cmp(eb)
                .then(ga.len().cmp(&gb.len()))
                .then(ga.structural_hash().cmp(&gb.structural_hash()))
                .then(a.cmp(&b))
        });
        order
            .into_iter()
            .take(max_pool)
            .map(|i| self.genes[i].0.clone())
            .collect()
    }
}

fn centred(v: &[f64]) -> Vec<f64> {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    v.iter().map(|x| x - mean).collect()
}

#[cfg(test)]
mod tests {
    use gp_core::Symbol;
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
        let all = pool_models(&pool, &refs, &y, 3, true);
        assert_eq!(all.len(), 2); // exact after two genes
        assert_eq!(all[0].genes(), [mul(&var(0), &var(1))]);
        assert_eq!(all[1].genes()[1], var(2));
        assert!((all[1].bias() - 1.0).abs() < 1e-9);
        let last = pool_models(&pool, &refs, &y, 3, false);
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
            let models = pool_models(&pool, &refs, &y, max_genes, true);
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
