//! Coefficient local search: the numeric constants inside an individual's genes, tuned
//! together with its bias and weights by Levenberg–Marquardt on the one-step error, and
//! written back into the genome (Lamarckian).
//!
//! The weights of a multi-gene model come from least squares, but a constant inside a gene
//! (`sqrt(y − c)`, `u · c + y`) keeps the value PTC2 or a mutation drew it with, so a
//! structure is only as good as its random draw. Kommenda et al. (*Parameter identification
//! for symbolic regression using nonlinear least squares*, GPEM 21:471–501, 2020) tune every
//! coefficient of every new individual by a few LM iterations; it is the local search that
//! puts Operon among the most accurate symbolic-regression systems. Here it runs on every new
//! individual that holds at least one [`Symbol::Const`] node, before its least squares and
//! its fitness, so selection sees each structure at (near) its best constants.
//!
//! **Problem.** Parameters `p = [θ₀, θ₁ … θ_n, c₁ … c_q]`, residuals
//! `r_t = θ₀ + Σ_i θ_i G_i(x_t; c) − y_t` over the rows `t` of the local-search subset (all
//! rows up to [`LocalSearch::max_rows`], else that many evenly spaced ones: a deterministic
//! choice). The Jacobian is exact: `∂r/∂θ₀ = 1`, `∂r/∂θ_i = G_i`, `∂r/∂c_j = θ_i ∂G_i/∂c_j`
//! for the gene `i` holding `c_j`, from gp-core's forward-mode pass
//! ([`gp_core::eval::Evaluator::eval_with_derivatives`]). The start is the least-squares fit
//! at the drawn constants.
//!
//! **Acceptance.** The tuned genes replace the drawn ones only when their least-squares fit
//! on *all* rows has a lower one-step MSE than the drawn genes' fit: the local search can
//! only improve what the engine's least squares sees, and a subset fit that does not carry
//! over is discarded.

use std::sync::Mutex;

use gp_core::eval::{Evaluator, Wrt};
use gp_core::{Symbol, Tree};
use nlls::{LeastSquaresProblem, LevenbergMarquardt, Parallelism};
use serde::{Deserialize, Serialize};

use crate::model::{Site, constant_sites};
use crate::weights::LsFit;

/// Settings of the coefficient local search: every new individual's constants tuned with its
/// weights by a few LM iterations on the one-step error (Kommenda et al. 2020), written back
/// into its genes, and kept when the least squares on all rows improves.
///
/// # Examples
/// ```
/// use mggp::{LocalSearch, MggpConfig};
/// let config = MggpConfig { local_search: LocalSearch { iterations: 5, ..LocalSearch::default() },
///                           ..MggpConfig::default() };
/// assert!(config.validate().is_ok());
/// assert!(LocalSearch::default().is_off());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LocalSearch {
    /// LM iterations per new individual with constants (0: no local search).
    pub iterations: usize,
    /// Rows the local search fits at most: beyond, that many evenly spaced rows.
    pub max_rows: usize,
}

/// Default of [`LocalSearch::max_rows`]: enough rows to pin a handful of constants, few
/// enough that a generation's local search costs about as much as its gene evaluation on a
/// crane data set (24,000 rows).
pub const DEFAULT_LOCAL_SEARCH_ROWS: usize = 2048;

impl Default for LocalSearch {
    /// Off (0 iterations), at most [`DEFAULT_LOCAL_SEARCH_ROWS`] rows.
    fn default() -> Self {
        LocalSearch {
            iterations: 0,
            max_rows: DEFAULT_LOCAL_SEARCH_ROWS,
        }
    }
}

impl LocalSearch {
    /// Whether the local search is switched off.
    pub fn is_off(&self) -> bool {
        self.iterations == 0
    }
}

/// The rows of the local search: the training columns and target at the subset's rows.
pub(crate) struct Subset {
    columns: Vec<Vec<f64>>,
    target: Vec<f64>,
}

impl Subset {
    /// All rows when there are at most `max_rows`, else `max_rows` evenly spaced ones
    /// (`⌊i · n / max_rows⌋`), so the subset depends on the data's size alone.
    pub(crate) fn new(columns: &[&[f64]], target: &[f64], max_rows: usize) -> Subset {
        let n = target.len();
        let rows: Vec<usize> = if n <= max_rows {
            (0..n).collect()
        } else {
            (0..max_rows).map(|i| i * n / max_rows).collect()
        };
        Subset {
            columns: columns
                .iter()
                .map(|c| rows.iter().map(|&r| c[r]).collect())
                .collect(),
            target: rows.iter().map(|&r| target[r]).collect(),
        }
    }
}

/// Whether any gene holds a constant.
pub(crate) fn has_constants(genes: &[Tree]) -> bool {
    genes
        .iter()
        .any(|t| t.symbols().any(|s| matches!(s, Symbol::Const(_))))
}

/// The one-step problem over `[bias, weights, constants]` on the subset.
struct Problem<'a> {
    genes: &'a [Tree],
    sites: &'a [Site],
    /// Per gene, the indices into `sites` of its constants.
    gene_sites: Vec<Vec<usize>>,
    subset: &'a Subset,
    columns: Vec<&'a [f64]>,
    /// Outputs of the genes without constants on the subset (empty for the others).
    fixed: Vec<Vec<f64>>,
    ev: Mutex<Evaluator>,
}

impl Problem<'_> {
    fn genes_at(&self, consts: &[f64]) -> Vec<Tree> {
        let mut genes = self.genes.to_vec();
        for (&(g, i), &c) in self.sites.iter().zip(consts) {
            genes[g] = genes[g].with_symbol(i, Symbol::Const(c));
        }
        genes
    }

    fn outer(&self) -> usize {
        self.genes.len() + 1
    }
}

impl LeastSquaresProblem for Problem<'_> {
    fn num_params(&self) -> usize {
        self.outer() + self.sites.len()
    }

    fn num_residuals(&self) -> usize {
        self.subset.target.len()
    }

    fn residuals(&self, params: &[f64], out: &mut [f64]) {
        let genes = self.genes_at(&params[self.outer()..]);
        let mut ev = self
            .ev
            .lock()
            .expect("the local search never panics holding it");
        out.fill(params[0]);
        let mut buf = vec![0.0; out.len()];
        for (i, g) in genes.iter().enumerate() {
            let w = params[1 + i];
            let col: &[f64] = if self.gene_sites[i].is_empty() {
                &self.fixed[i]
            } else {
                ev.eval_into(g, &self.columns, &mut buf);
                &buf
            };
            for (o, v) in out.iter_mut().zip(col) {
                *o += w * v;
            }
        }
        for (o, y) in out.iter_mut().zip(&self.subset.target) {
            *o -= y;
        }
    }

    fn jacobian(&self, params: &[f64], jac: &mut [f64]) -> bool {
        let m = self.num_residuals();
        let outer = self.outer();
        let genes = self.genes_at(&params[outer..]);
        let mut ev = self
            .ev
            .lock()
            .expect("the local search never panics holding it");
        jac[..m].fill(1.0);
        for (i, g) in genes.iter().enumerate() {
            let col = &mut jac[(1 + i) * m..(2 + i) * m];
            let sites = &self.gene_sites[i];
            if sites.is_empty() {
                col.copy_from_slice(&self.fixed[i]);
                continue;
            }
            let wrt: Vec<Wrt> = sites.iter().map(|&s| Wrt::Const(self.sites[s].1)).collect();
            let mut dout = vec![0.0; wrt.len() * m];
            ev.eval_with_derivatives(g, &self.columns, &wrt, col, &mut dout);
            let w = params[1 + i];
            for (k, &s) in sites.iter().enumerate() {
                let dst = &mut jac[(outer + s) * m..(outer + s + 1) * m];
                for (d, v) in dst.iter_mut().zip(&dout[k * m..(k + 1) * m]) {
                    *d = w * v;
                }
            }
        }
        jac.iter().all(|v| v.is_finite())
    }
}

/// Tunes the constants of `genes` (with the weights) on the subset, starting from `fit` (the
/// least-squares fit at the drawn constants). Returns the tuned genes, or `None` when there
/// is nothing to tune or LM found nothing better on the subset. The caller decides on all
/// rows whether to keep them (see the module docs).
pub(crate) fn tune(
    genes: &[Tree],
    fit: &LsFit,
    subset: &Subset,
    settings: &LocalSearch,
) -> Option<Vec<Tree>> {
    let sites = constant_sites(genes);
    if sites.is_empty() || settings.is_off() || subset.target.is_empty() {
        return None;
    }
    let mut gene_sites = vec![Vec::new(); genes.len()];
    for (s, &(g, _)) in sites.iter().enumerate() {
        gene_sites[g].push(s);
    }
    let columns: Vec<&[f64]> = subset.columns.iter().map(Vec::as_slice).collect();
    let mut ev = Evaluator::new();
    let fixed: Vec<Vec<f64>> = genes
        .iter()
        .zip(&gene_sites)
        .map(|(g, s)| {
            if s.is_empty() {
                let mut out = vec![0.0; subset.target.len()];
                ev.eval_into(g, &columns, &mut out);
                out
            } else {
                Vec::new()
            }
        })
        .collect();
    let problem = Problem {
        genes,
        sites: &sites,
        gene_sites,
        subset,
        columns,
        fixed,
        ev: Mutex::new(ev),
    };
    let mut params = Vec::with_capacity(problem.num_params());
    params.push(fit.bias);
    params.extend_from_slice(&fit.weights);
    params.extend(
        sites
            .iter()
            .map(|&(g, i)| match genes[g].nodes()[i].symbol() {
                Symbol::Const(c) => c,
                _ => unreachable!("sites are constant nodes"),
            }),
    );
    let report = LevenbergMarquardt::default()
        .with_max_iterations(settings.iterations)
        .with_parallelism(Parallelism::Sequential)
        .minimize(&problem, &mut params)
        .ok()?;
    let improved = report.final_cost < report.initial_cost;
    let consts = &params[problem.outer()..];
    (improved && consts.iter().all(|c| c.is_finite())).then(|| problem.genes_at(consts))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::weights::least_squares;
    use gp_core::eval::evaluate;

    fn gene(postfix: &[Symbol]) -> Tree {
        Tree::from_postfix(postfix).unwrap()
    }

    #[test]
    fn an_offset_inside_a_sqrt_is_found() {
        // y = 2 + 3·sqrt(x + 1.5): the drawn offset 0.2 is tuned to 1.5.
        let x: Vec<f64> = (0..200).map(|i| i as f64 / 20.0).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 + 3.0 * (v + 1.5).sqrt()).collect();
        let g = gene(&[
            Symbol::Var(0),
            Symbol::Const(0.2),
            Symbol::Add,
            Symbol::Sqrt,
        ]);
        let cols: [&[f64]; 1] = [&x];
        let fit = least_squares(&[&evaluate(&g, &cols)], &y);
        let subset = Subset::new(&cols, &y, 64);
        let settings = LocalSearch {
            iterations: 50,
            max_rows: 64,
        };
        let tuned = tune(std::slice::from_ref(&g), &fit, &subset, &settings).unwrap();
        let Symbol::Const(c) = tuned[0].nodes()[1].symbol() else {
            panic!("the constant stays a constant")
        };
        approx::assert_relative_eq!(c, 1.5, epsilon = 1e-6);
        let refit = least_squares(&[&evaluate(&tuned[0], &cols)], &y);
        assert!(refit.mse < 1e-20 && refit.mse < fit.mse, "{}", refit.mse);
    }

    #[test]
    fn nothing_to_tune_without_constants_or_iterations() {
        let x: Vec<f64> = (0..50).map(f64::from).collect();
        let cols: [&[f64]; 1] = [&x];
        let subset = Subset::new(&cols, &x, 10);
        let fit = least_squares(&[&x], &x);
        let plain = [Tree::leaf(Symbol::Var(0))];
        assert!(
            tune(
                &plain,
                &fit,
                &subset,
                &LocalSearch {
                    iterations: 5,
                    max_rows: 10
                }
            )
            .is_none()
        );
        let with_const = [gene(&[Symbol::Var(0), Symbol::Const(1.0), Symbol::Mul])];
        assert!(tune(&with_const, &fit, &subset, &LocalSearch::default()).is_none());
    }

    #[test]
    fn subsets_are_evenly_spaced_and_complete_when_small() {
        let x: Vec<f64> = (0..10).map(f64::from).collect();
        let cols: [&[f64]; 1] = [&x];
        assert_eq!(Subset::new(&cols, &x, 20).target, x);
        assert_eq!(Subset::new(&cols, &x, 4).target, vec![0.0, 2.0, 5.0, 7.0]);
        assert_eq!(
            Subset::new(&cols, &x, 4).columns[0],
            vec![0.0, 2.0, 5.0, 7.0]
        );
    }
}
