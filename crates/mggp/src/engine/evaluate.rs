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
use crate::weights::{LsFit, least_squares};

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
    let rows = data.target.len();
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
    for ind in &fresh_genes {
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
    let prepared: Vec<Prepared> = prepared.into_iter().map(|(p, _)| p).collect();
    let refs: Vec<Vec<&[f64]>> = prepared
        .iter()
        .map(|p| p.outputs.iter().map(|o| &o[..]).collect())
        .collect();
    let candidates: Vec<Candidate<'_>> = prepared
        .iter()
        .zip(&refs)
        .map(|(p, r)| Candidate {
            genes: &p.genes,
            gene_outputs: r,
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
    drop(refs);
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

/// Least squares and removal of zero-weight genes.
pub(super) fn prepare(
    mut genes: Vec<Tree>,
    mut outputs: Vec<Arc<[f64]>>,
    data: Dataset<'_>,
) -> Prepared {
    let refs: Vec<&[f64]> = outputs.iter().map(|o| &o[..]).collect();
    let mut fit = least_squares(&refs, data.target);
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
        outputs = keep.iter().map(|&i| Arc::clone(&outputs[i])).collect();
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
                    work += (t.len() * rows) as u64;
                    let mut out = vec![0.0; rows];
                    eval.eval_into(&t, ctx.data.columns, &mut out);
                    outputs[i] = Arc::from(out);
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
        },
        work,
    )
}
