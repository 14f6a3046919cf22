//! Evaluating a generation: the population-wide gene cache, least squares, the batch
//! fitness, the optional local search, and the errors at selection precision.

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use gp_core::Tree;
use gp_core::eval::Evaluator;
use rayon::prelude::*;

use super::{Dataset, EvaluationCounts, Individual, PhaseTimes};
use crate::config::{CheckedConfig, ComplexityMeasure};
use crate::fitness::{Candidate, Evaluation, Fitness};
use crate::local_search::{self, Subset};
use crate::weights::{BlockLeastSquares, LsFit, least_squares};

/// A gene and its output column.
pub(super) type Entry<'t> = (&'t Tree, Arc<[f64]>);

/// Gene outputs already computed, keyed by structural hash.
#[derive(Default)]
pub(super) struct GeneCache<'t> {
    pub(super) map: HashMap<u64, Vec<Entry<'t>>>,
}

impl<'t> GeneCache<'t> {
    fn get(&self, hash: u64, tree: &Tree) -> Option<&Arc<[f64]>> {
        self.map
            .get(&hash)?
            .iter()
            .find(|(t, _)| t.same_as(tree))
            .map(|(_, o)| o)
    }

    fn insert(&mut self, hash: u64, tree: &'t Tree, out: Arc<[f64]>) {
        self.map.entry(hash).or_default().push((tree, out));
    }
}

/// An individual after least squares, before the fitness.
pub(super) struct Prepared {
    pub(super) genes: Vec<Tree>,
    pub(super) outputs: Vec<Arc<[f64]>>,
    pub(super) fit: LsFit,
}

/// Where a new individual's evaluation comes from.
#[derive(Clone, Copy)]
pub(super) enum Source {
    /// This parent's evaluation.
    Parent(usize),
    /// This evaluated new individual (index into the prepared list), its own or an earlier
    /// sibling's with the same gene list.
    New(usize),
}

/// Order-sensitive hash of a gene list.
pub(super) fn genes_hash(genes: &[Tree]) -> u64 {
    genes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, g| {
        (h ^ g.structural_hash()).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

pub(super) fn same_genes(a: &[Tree], b: &[Tree]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_as(y))
}

/// What the evaluation of new individuals reads.
pub(super) struct Context<'c> {
    pub(super) config: &'c CheckedConfig,
    pub(super) data: Dataset<'c>,
    pub(super) subset: Option<&'c Subset>,
    /// Whether individuals keep their genes' whole columns
    /// ([`CheckedConfig::keeps_gene_columns`]); otherwise they keep none and genes are
    /// evaluated block by block.
    pub(super) keep_columns: bool,
}

/// Evaluates new individuals: an individual whose gene list equals a parent's (or an
/// earlier sibling's) reuses that evaluation, being the same model; the others get their
/// gene outputs through the cache (seeded with the genes of `population`), the coefficient
/// local search (when on) and least squares in parallel, then one
/// [`Fitness::evaluate_batch`] call, all in slot order.
pub(super) fn evaluate_all<F: Fitness>(
    genes: Vec<Vec<Tree>>,
    population: &[Individual],
    ctx: &Context<'_>,
    fitness: &F,
    times: &mut PhaseTimes,
) -> (Vec<Individual>, EvaluationCounts) {
    let data = ctx.data;
    let t0 = Instant::now();
    let mut counts = EvaluationCounts::default();

    // Unchanged individuals (reproduction, or crossover that gave back a parent).
    let mut known: HashMap<u64, Vec<Source>> = HashMap::new();
    for (i, ind) in population.iter().enumerate() {
        known
            .entry(genes_hash(&ind.genes))
            .or_default()
            .push(Source::Parent(i));
    }
    let mut sources = Vec::with_capacity(genes.len());
    let mut fresh_genes: Vec<Vec<Tree>> = Vec::new();
    for g in genes {
        let h = genes_hash(&g);
        let hit = known.get(&h).and_then(|v| {
            v.iter().copied().find(|&s| match s {
                Source::Parent(i) => same_genes(&population[i].genes, &g),
                Source::New(i) => same_genes(&fresh_genes[i], &g),
            })
        });
        if let Some(s) = hit {
            counts.reused += 1;
            sources.push(s);
        } else {
            let s = Source::New(fresh_genes.len());
            known.entry(h).or_default().push(s);
            sources.push(s);
            fresh_genes.push(g);
        }
    }

    let prepared: Vec<Prepared> = if ctx.keep_columns {
        prepare_from_cache(&fresh_genes, population, ctx, &mut counts)
    } else {
        prepare_by_blocks(&fresh_genes, ctx, &mut counts)
    };
    let candidates: Vec<Candidate<'_>> = prepared
        .iter()
        .map(|p| Candidate {
            genes: &p.genes,
            columns: data.columns,
            fit: &p.fit,
            target: data.target,
        })
        .collect();
    times.one_step += t0.elapsed();
    let t0 = Instant::now();
    let evaluations = fitness.evaluate_batch(&candidates);
    times.fitness += t0.elapsed();
    assert_eq!(
        evaluations.len(),
        candidates.len(),
        "Fitness::evaluate_batch returned {} evaluations for {} candidates",
        evaluations.len(),
        candidates.len()
    );
    drop(candidates);
    let finished: Vec<(Individual, u64)> = prepared
        .into_par_iter()
        .zip(evaluations)
        .map_init(Evaluator::new, |eval, (p, ev)| finish(p, ev, ctx, eval))
        .collect();
    counts.node_evaluations += finished.iter().map(|(_, n)| n).sum::<u64>();
    let fresh: Vec<Individual> = finished.into_iter().map(|(i, _)| i).collect();
    let individuals: Vec<Individual> = sources
        .iter()
        .map(|s| match *s {
            Source::Parent(i) => population[i].clone(),
            Source::New(i) => fresh[i].clone(),
        })
        .collect();
    counts.individuals = fresh.len();
    (individuals, counts)
}

/// Least squares of the new individuals from whole gene columns: the genes nobody in
/// `population` holds are evaluated once each on every row, the others come from the cache;
/// then the local search (when on). Its node evaluations go into `counts`.
fn prepare_from_cache(
    fresh_genes: &[Vec<Tree>],
    population: &[Individual],
    ctx: &Context<'_>,
    counts: &mut EvaluationCounts,
) -> Vec<Prepared> {
    let data = ctx.data;
    let rows = data.target.len();
    let mut cache = GeneCache::default();
    for ind in population {
        for (g, o) in ind.genes.iter().zip(&ind.outputs) {
            let h = g.structural_hash();
            if cache.get(h, g).is_none() {
                cache.insert(h, g, Arc::clone(o));
            }
        }
    }
    // The genes nobody holds, each once, in a deterministic order.
    let mut todo: Vec<&Tree> = Vec::new();
    let mut todo_index: HashMap<u64, Vec<usize>> = HashMap::new();
    for ind in fresh_genes {
        for g in ind {
            let h = g.structural_hash();
            let pending = todo_index
                .get(&h)
                .is_some_and(|v| v.iter().any(|&i| todo[i].same_as(g)));
            if cache.get(h, g).is_some() || pending {
                counts.cache_hits += 1;
            } else {
                todo_index.entry(h).or_default().push(todo.len());
                todo.push(g);
            }
        }
    }
    counts.gene_evaluations = todo.len();
    counts.node_evaluations = todo.iter().map(|t| (t.len() * rows) as u64).sum();
    let computed: Vec<Arc<[f64]>> = todo
        .par_iter()
        .map_init(Evaluator::new, |ev, t| {
            let mut out = vec![0.0; rows];
            ev.eval_into(t, data.columns, &mut out);
            Arc::from(out)
        })
        .collect();
    for (t, o) in todo.iter().zip(computed) {
        cache.insert(t.structural_hash(), t, o);
    }
    let prepared: Vec<(Prepared, u64)> = fresh_genes
        .par_iter()
        .map_init(Evaluator::new, |ev, g| {
            let outputs: Vec<Arc<[f64]>> = g
                .iter()
                .map(|t| {
                    Arc::clone(
                        cache
                            .get(t.structural_hash(), t)
                            .expect("every gene is cached"),
                    )
                })
                .collect();
            let drawn = prepare(g.clone(), outputs, data);
            match ctx.subset {
                Some(subset) => improve_constants(drawn, subset, ctx, ev),
                None => (drawn, 0),
            }
        })
        .collect();
    counts.node_evaluations += prepared.iter().map(|(_, n)| n).sum::<u64>();
    prepared.into_iter().map(|(p, _)| p).collect()
}

/// Rows per block when genes are evaluated block by block: the block columns of a whole
/// population (at most `population_size · max_genes` genes, 1,600 by default) take
/// 1,600 · 4,096 · 8 bytes = 52 MB, whatever the record's length.
pub(super) const GENE_BLOCK_ROWS: usize = 4096;

/// Least squares of the new individuals without whole gene columns: every distinct gene
/// of theirs is evaluated block by block of [`GENE_BLOCK_ROWS`] rows and each
/// individual's [`BlockLeastSquares`] accumulates its genes' blocks, which gives the bits
/// of [`least_squares`] on whole columns; then the local search (when on), whose tuned
/// genes are fitted by blocks in the same way. The individuals hold no columns; the node
/// evaluations go into `counts`.
fn prepare_by_blocks(
    fresh_genes: &[Vec<Tree>],
    ctx: &Context<'_>,
    counts: &mut EvaluationCounts,
) -> Vec<Prepared> {
    let data = ctx.data;
    let lists: Vec<&[Tree]> = fresh_genes.iter().map(Vec::as_slice).collect();
    let (fits, work, distinct) = fit_by_blocks(&lists, data);
    counts.gene_evaluations = distinct;
    counts.cache_hits = lists.iter().map(|g| g.len()).sum::<usize>() - counts.gene_evaluations;
    counts.node_evaluations += work;
    let drawn: Vec<Prepared> = fresh_genes
        .iter()
        .zip(fits)
        .map(|(g, fit)| prune(g.clone(), Vec::new(), fit))
        .collect();
    let Some(subset) = ctx.subset else {
        return drawn;
    };
    let settings = &ctx.config.config().local_search;
    let tuned: Vec<Option<Vec<Tree>>> = drawn
        .par_iter()
        .map(|p| {
            if local_search::has_constants(&p.genes) {
                local_search::tune(&p.genes, &p.fit, subset, settings)
            } else {
                None
            }
        })
        .collect();
    let tuned_lists: Vec<&[Tree]> = tuned.iter().flatten().map(Vec::as_slice).collect();
    let (tuned_fits, work, _) = fit_by_blocks(&tuned_lists, data);
    counts.node_evaluations += work;
    let mut tuned_fits = tuned_fits.into_iter();
    drawn
        .into_iter()
        .zip(tuned)
        .map(|(drawn, tuned)| {
            let Some(genes) = tuned else {
                return drawn;
            };
            let fit = tuned_fits.next().expect("one fit per tuned individual");
            let candidate = prune(genes, Vec::new(), fit);
            if candidate.fit.mse < drawn.fit.mse {
                candidate
            } else {
                drawn
            }
        })
        .collect()
}

/// The least-squares fit of each gene list in `lists` on the training rows, computed block
/// by block (see [`prepare_by_blocks`]), the node evaluations it took, and the number of
/// structurally distinct genes in `lists`.
/// A list whose gene turns out non-finite somewhere is pushed again without that gene
/// ([`BlockLeastSquares::finish`]), in a further pass over the rows of the lists that need
/// one.
pub(super) fn fit_by_blocks(lists: &[&[Tree]], data: Dataset<'_>) -> (Vec<LsFit>, u64, usize) {
    let rows = data.target.len();
    // The distinct genes, in first-seen order, and each list's genes as pool indices.
    let mut pool: Vec<&Tree> = Vec::new();
    let mut index: HashMap<u64, Vec<usize>> = HashMap::new();
    let slots: Vec<Vec<usize>> = lists
        .iter()
        .map(|genes| {
            genes
                .iter()
                .map(|g| {
                    let v = index.entry(g.structural_hash()).or_default();
                    match v.iter().copied().find(|&p| pool[p].same_as(g)) {
                        Some(p) => p,
                        None => {
                            v.push(pool.len());
                            pool.push(g);
                            pool.len() - 1
                        }
                    }
                })
                .collect()
        })
        .collect();
    let mut fits: Vec<Option<LsFit>> = vec![None; lists.len()];
    let mut pending: Vec<(usize, BlockLeastSquares)> = lists
        .iter()
        .enumerate()
        .map(|(i, g)| (i, BlockLeastSquares::new(g.len())))
        .collect();
    let mut work = 0u64;
    while !pending.is_empty() {
        // The genes some pending list still reads, and where each one's block goes.
        let mut place = vec![usize::MAX; pool.len()];
        let mut needed: Vec<usize> = Vec::new();
        for (i, ls) in &pending {
            for (j, &p) in slots[*i].iter().enumerate() {
                if ls.uses(j) && place[p] == usize::MAX {
                    place[p] = needed.len();
                    needed.push(p);
                }
            }
        }
        work += needed
            .iter()
            .map(|&p| (pool[p].len() * rows) as u64)
            .sum::<u64>();
        let mut blocks: Vec<Vec<f64>> = vec![vec![0.0; GENE_BLOCK_ROWS.min(rows)]; needed.len()];
        for lo in (0..rows).step_by(GENE_BLOCK_ROWS) {
            let hi = (lo + GENE_BLOCK_ROWS).min(rows);
            let len = hi - lo;
            let columns: Vec<&[f64]> = data.columns.iter().map(|c| &c[lo..hi]).collect();
            blocks
                .par_iter_mut()
                .zip(&needed)
                .for_each_init(Evaluator::new, |ev, (out, &p)| {
                    ev.eval_into(pool[p], &columns, &mut out[..len]);
                });
            let y = &data.target[lo..hi];
            pending.par_iter_mut().for_each(|(i, ls)| {
                let gene_blocks: Vec<&[f64]> = slots[*i]
                    .iter()
                    .enumerate()
                    .map(|(j, &p)| {
                        if ls.uses(j) {
                            &blocks[place[p]][..len]
                        } else {
                            &[][..]
                        }
                    })
                    .collect();
                ls.push_rows(&gene_blocks, y);
            });
        }
        pending.retain_mut(|(i, ls)| match ls.finish() {
            Some(fit) => {
                fits[*i] = Some(fit);
                false
            }
            None => true,
        });
    }
    let fits = fits
        .into_iter()
        .map(|f| f.expect("every list is fitted"))
        .collect();
    (fits, work, pool.len())
}

/// Least squares and removal of zero-weight genes.
pub(super) fn prepare(genes: Vec<Tree>, outputs: Vec<Arc<[f64]>>, data: Dataset<'_>) -> Prepared {
    let refs: Vec<&[f64]> = outputs.iter().map(|o| &o[..]).collect();
    let fit = least_squares(&refs, data.target);
    prune(genes, outputs, fit)
}

/// Removal of the genes `fit` gave no weight (with their columns, when `outputs` holds
/// them; empty when the individual keeps none).
pub(super) fn prune(
    mut genes: Vec<Tree>,
    mut outputs: Vec<Arc<[f64]>>,
    mut fit: LsFit,
) -> Prepared {
    // Genes without weight (constant, non-finite or collinear outputs) are removed: the model
    // is the same with a lower complexity. One gene always stays.
    if !fit.dropped.is_empty() {
        let keep: Vec<usize> = if fit.rank == 0 {
            vec![0]
        } else {
            (0..genes.len())
                .filter(|i| fit.dropped.binary_search(i).is_err())
                .collect()
        };
        genes = keep.iter().map(|&i| genes[i].clone()).collect();
        if !outputs.is_empty() {
            outputs = keep.iter().map(|&i| Arc::clone(&outputs[i])).collect();
        }
        fit = LsFit {
            weights: keep.iter().map(|&i| fit.weights[i]).collect(),
            dropped: if fit.rank == 0 { vec![0] } else { Vec::new() },
            ..fit
        };
    }
    Prepared {
        genes,
        outputs,
        fit,
    }
}

/// The coefficient local search of one prepared individual (see [`crate::LocalSearch`]):
/// its constants tuned on the subset, kept when the least-squares fit on all rows improves.
/// Returns the individual to use and the node evaluations spent on its tuned genes.
pub(super) fn improve_constants(
    drawn: Prepared,
    subset: &Subset,
    ctx: &Context<'_>,
    ev: &mut Evaluator,
) -> (Prepared, u64) {
    let settings = &ctx.config.config().local_search;
    if !local_search::has_constants(&drawn.genes) {
        return (drawn, 0);
    }
    let Some(tuned) = local_search::tune(&drawn.genes, &drawn.fit, subset, settings) else {
        return (drawn, 0);
    };
    let rows = ctx.data.target.len();
    let mut work = 0;
    let outputs: Vec<Arc<[f64]>> = tuned
        .iter()
        .zip(&drawn.genes)
        .zip(&drawn.outputs)
        .map(|((t, d), o)| {
            if t.same_as(d) {
                Arc::clone(o)
            } else {
                work += (t.len() * rows) as u64;
                let mut out = vec![0.0; rows];
                ev.eval_into(t, ctx.data.columns, &mut out);
                Arc::from(out)
            }
        })
        .collect();
    let candidate = prepare(tuned, outputs, ctx.data);
    if candidate.fit.mse < drawn.fit.mse {
        (candidate, work)
    } else {
        (drawn, work)
    }
}

/// Bits of an error's 52-bit fraction that selection reads ([`at_selection_precision`]).
pub(super) const SELECTION_FRACTION_BITS: u32 = 36;

/// `error` with its fraction cut to [`SELECTION_FRACTION_BITS`] bits (a relative precision
/// of `2^-36 ≈ 1.5e-11`): the error objective every comparison of the run reads. Two
/// candidates whose errors differ by rounding alone — one model with its genes in another
/// order, or the same data in other units — then tie, and ties go by complexity and index,
/// so a run does not hang on the last bits of a sum: data given in millivolts instead of
/// volts (with [`crate::narx::Scaling::Rms`]) evolve the same models.
pub(super) fn at_selection_precision(error: f64) -> f64 {
    f64::from_bits(error.to_bits() & !((1u64 << (52 - SELECTION_FRACTION_BITS)) - 1))
}

/// Checks and sanitises the fitness's answer, takes the genes it tuned (evaluating them on
/// the training rows again), and measures the complexity. Returns the individual and the
/// node evaluations spent on replaced genes.
pub(super) fn finish(
    p: Prepared,
    mut ev: Evaluation,
    ctx: &Context<'_>,
    eval: &mut Evaluator,
) -> (Individual, u64) {
    let Prepared {
        mut genes,
        mut outputs,
        fit,
    } = p;
    assert_eq!(
        ev.weights.len(),
        genes.len(),
        "Fitness::evaluate returned {} weights for {} genes",
        ev.weights.len(),
        genes.len()
    );
    if !(ev.bias.is_finite() && ev.weights.iter().all(|w| w.is_finite())) {
        ev = Evaluation::from_fit(&fit, f64::INFINITY);
    }
    let error = if ev.error.is_finite() {
        at_selection_precision(ev.error)
    } else {
        f64::INFINITY
    };
    let mut work = 0;
    if let Some(tuned) = ev.genes.take() {
        assert_eq!(
            tuned.len(),
            genes.len(),
            "Fitness::evaluate returned {} tuned genes for {} genes",
            tuned.len(),
            genes.len()
        );
        if error.is_finite() {
            let rows = ctx.data.target.len();
            for (i, t) in tuned.into_iter().enumerate() {
                if !t.same_as(&genes[i]) {
                    if ctx.keep_columns {
                        work += (t.len() * rows) as u64;
                        let mut out = vec![0.0; rows];
                        eval.eval_into(&t, ctx.data.columns, &mut out);
                        outputs[i] = Arc::from(out);
                    }
                    genes[i] = t;
                }
            }
        }
    }
    let complexity = match ctx.config.config().complexity {
        ComplexityMeasure::Nodes => genes.iter().map(Tree::len).sum(),
        ComplexityMeasure::Expressional => genes
            .iter()
            .map(|g| g.nodes().iter().map(|n| n.len()).sum::<usize>())
            .sum(),
    };
    (
        Individual {
            genes,
            outputs,
            bias: ev.bias,
            weights: ev.weights,
            error,
            complexity,
            cases: ev.cases,
        },
        work,
    )
}

#[cfg(test)]
mod tests {
    use gp_core::Symbol;
    use proptest::prelude::*;

    use super::*;

    fn tree(postfix: &[Symbol]) -> Tree {
        Tree::from_postfix(postfix).unwrap()
    }

    /// Genes of every kind least squares meets: plain, product, constant, collinear with
    /// another, reading a column with non-finite entries, and one that overflows.
    fn genes() -> Vec<Tree> {
        use Symbol::*;
        vec![
            tree(&[Var(0)]),
            tree(&[Var(0), Var(1), Mul]),
            tree(&[Const(2.0)]),
            tree(&[Var(0), Var(0), Add]),
            tree(&[Var(2), Var(1), Sub]),
            tree(&[Var(1), Var(1), Var(1), Mul, Mul]),
            tree(&[Var(3), Var(3), Mul]),
            tree(&[Var(1), Var(0), Aq]),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Fitting gene lists block by block gives, for every list, the bits of
        /// [`least_squares`] on whole columns, whatever the rows, the lists and the
        /// non-finite entries (one restart per poisoned gene).
        #[test]
        fn block_fits_are_the_whole_column_fits(
            rows in 1usize..(2 * GENE_BLOCK_ROWS + 300),
            lists in proptest::collection::vec(
                proptest::collection::vec(0usize..8, 1..6), 1..6),
            bad_row in any::<prop::sample::Index>(),
            seed in 0u64..1000,
        ) {
            let wave = |k: f64| -> Vec<f64> {
                (0..rows).map(|i| ((i as f64 + seed as f64) * k).sin()).collect()
            };
            let x0 = wave(0.011);
            let x1 = wave(0.37);
            let mut x2 = wave(0.05);
            x2[bad_row.index(rows)] = f64::NAN;
            let x3: Vec<f64> = (0..rows).map(|i| if i % 3 == 0 { 1e200 } else { 1.0 }).collect();
            let y: Vec<f64> = x0.iter().zip(&x1).map(|(a, b)| a - 0.5 * a * b + b * b).collect();
            let columns: Vec<&[f64]> = vec![&x0, &x1, &x2, &x3];
            let data = Dataset { columns: &columns, target: &y };
            let pool = genes();
            let trees: Vec<Vec<Tree>> = lists
                .iter()
                .map(|l| l.iter().map(|&g| pool[g].clone()).collect())
                .collect();
            let refs: Vec<&[Tree]> = trees.iter().map(Vec::as_slice).collect();
            let (fits, _, _) = fit_by_blocks(&refs, data);
            for (genes, fit) in trees.iter().zip(&fits) {
                let outs: Vec<Vec<f64>> =
                    genes.iter().map(|g| gp_core::eval::evaluate(g, &columns)).collect();
                let cols: Vec<&[f64]> = outs.iter().map(Vec::as_slice).collect();
                let whole = least_squares(&cols, &y);
                prop_assert_eq!(fit.bias.to_bits(), whole.bias.to_bits());
                prop_assert_eq!(fit.mse.to_bits(), whole.mse.to_bits());
                prop_assert_eq!(&fit.dropped, &whole.dropped);
                prop_assert_eq!(fit.rank, whole.rank);
                for (a, b) in fit.weights.iter().zip(&whole.weights) {
                    prop_assert_eq!(a.to_bits(), b.to_bits());
                }
            }
        }
    }
}
