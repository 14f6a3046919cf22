//! The MGGP run: PTC2 initialisation, variation, parallel cached evaluation, NSGA-II
//! selection on (error, complexity), observation and cancellation.
//!
//! # Determinism
//! Every random draw comes from `gp_core::rng::stream(seed, &[generation, slot])`: slot `i`
//! of generation `g` (generation 0 is the initial population) uses its own stream, so the
//! offspring do not depend on which thread built them. Gene evaluation and fitness run in
//! parallel with rayon over independent items whose results are collected in slot order, and
//! selection is sequential, so the same seed gives bit-identical fronts at any thread count.
//!
//! # Gene cache
//! Gene outputs are shared by `Arc` between the individuals that hold the same gene
//! (structural identity: `Tree::structural_hash`, confirmed by `Tree::same_as`). Each
//! generation, the offspring's genes are looked up among the genes of the current
//! population; only the genes nobody holds yet are evaluated, each once. A new individual
//! whose whole gene list equals a parent's (or an earlier sibling's) is not evaluated at all:
//! it is the same model, so it takes that evaluation (counted in
//! [`EvaluationCounts::reused`]).

use std::collections::HashMap;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use gp_core::eval::Evaluator;
use gp_core::rng::stream;
use gp_core::{PrimitiveSet, Tree};
use pareto::{
    Ranking, crowded_tournament, environmental_selection, pareto_front, rank_and_crowding,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::{CheckedConfig, ComplexityMeasure};
use crate::error::MggpError;
use crate::fitness::{Candidate, Evaluation, Fitness, OneStepMse};
use crate::local_search::{self, Subset};
use crate::model::Model;
use crate::variation::{draw_event, random_individual, vary};
use crate::weights::{LsFit, least_squares};

/// One evaluated individual of the population.
#[derive(Clone, Debug)]
struct Individual {
    genes: Vec<Tree>,
    outputs: Vec<Arc<[f64]>>,
    bias: f64,
    weights: Vec<f64>,
    error: f64,
    complexity: usize,
}

impl Individual {
    fn objectives(&self) -> [f64; 2] {
        [self.error, self.complexity as f64]
    }

    fn model(&self) -> Model {
        Model::new(self.genes.clone(), self.bias, self.weights.clone())
    }
}

/// Counters of one generation's work.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct EvaluationCounts {
    /// Individuals evaluated (least squares plus fitness).
    pub individuals: usize,
    /// New individuals whose gene list equalled a parent's or an earlier sibling's, and
    /// which reused that evaluation instead.
    pub reused: usize,
    /// Genes evaluated on the data (cache misses).
    pub gene_evaluations: usize,
    /// Gene look-ups answered by the cache.
    pub cache_hits: usize,
    /// Tree nodes evaluated times rows (the work of the gene evaluations).
    pub node_evaluations: u64,
}

impl std::ops::AddAssign for EvaluationCounts {
    fn add_assign(&mut self, o: EvaluationCounts) {
        self.individuals += o.individuals;
        self.reused += o.reused;
        self.gene_evaluations += o.gene_evaluations;
        self.cache_hits += o.cache_hits;
        self.node_evaluations += o.node_evaluations;
    }
}

/// Wall time spent in each phase of the run so far (not part of the results: it varies from
/// run to run).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Tournaments and variation (making offspring).
    pub variation: std::time::Duration,
    /// Gene evaluation on the training rows and one-step least squares.
    pub one_step: std::time::Duration,
    /// The fitness ([`Fitness::evaluate_batch`]).
    pub fitness: std::time::Duration,
    /// Non-dominated sorting, crowding and environmental selection.
    pub selection: std::time::Duration,
}

impl std::ops::AddAssign for PhaseTimes {
    fn add_assign(&mut self, o: PhaseTimes) {
        self.variation += o.variation;
        self.one_step += o.one_step;
        self.fitness += o.fitness;
        self.selection += o.selection;
    }
}

/// What the per-generation observer sees.
#[derive(Clone, Debug)]
pub struct GenerationStats<'a> {
    /// Generation number: 0 is the initial population.
    pub generation: usize,
    /// The current Pareto front as `[error, complexity]`, by increasing complexity.
    pub front: &'a [[f64; 2]],
    /// Lowest error in the population.
    pub best_error: f64,
    /// Mean complexity of the population.
    pub mean_complexity: f64,
    /// Work of this generation.
    pub counts: EvaluationCounts,
    /// Work since the start of the run.
    pub total_counts: EvaluationCounts,
    /// Where the time went since the start of the run.
    pub times: PhaseTimes,
}

/// One model of the final front.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrontModel {
    /// The model.
    pub model: Model,
    /// Its error objective (as the fitness computed it).
    pub error: f64,
    /// Its complexity objective.
    pub complexity: usize,
}

/// The outcome of a run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MggpResult {
    /// The non-dominated models of the final population, by increasing complexity (one per
    /// distinct objective vector).
    pub front: Vec<FrontModel>,
    /// Generations completed after the initial population.
    pub generations: usize,
    /// Work of the whole run.
    pub counts: EvaluationCounts,
    /// Where the time went (not reproducible, unlike everything else here).
    #[serde(default)]
    pub times: PhaseTimes,
    /// Whether the run stopped early (cancellation or the observer).
    pub stopped_early: bool,
}

impl MggpResult {
    /// The front model with the lowest error (the most complex end of the front).
    pub fn best(&self) -> Option<&FrontModel> {
        self.front.iter().min_by(|a, b| a.error.total_cmp(&b.error))
    }
}

/// Training data: one column per variable of the primitive set, and the target.
#[derive(Clone, Copy, Debug)]
pub struct Dataset<'a> {
    /// `columns[v]` holds `Var(v)` at every row.
    pub columns: &'a [&'a [f64]],
    /// The target at every row.
    pub target: &'a [f64],
}

impl Dataset<'_> {
    fn check(&self, ps: &PrimitiveSet) -> Result<(), MggpError> {
        let bad = |reason: String| Err(MggpError::InvalidData { reason });
        let n = self.target.len();
        if n == 0 {
            return bad("the target has no rows".into());
        }
        if self.columns.len() < ps.variables().len() {
            return bad(format!(
                "{} data columns for {} variables of the primitive set",
                self.columns.len(),
                ps.variables().len()
            ));
        }
        for (v, c) in self.columns.iter().enumerate() {
            if c.len() != n {
                return bad(format!(
                    "column {v} has {} rows, the target has {n}",
                    c.len()
                ));
            }
        }
        if let Some(r) = self.target.iter().position(|y| !y.is_finite()) {
            return bad(format!(
                "target row {r} is {}, expected a finite number",
                self.target[r]
            ));
        }
        Ok(())
    }
}

/// The per-generation callback: return `ControlFlow::Break(())` to stop the run.
pub type Observer<'a> = dyn FnMut(&GenerationStats<'_>) -> ControlFlow<()> + 'a;

/// How a run is stopped from outside: a flag polled once per generation, and an observer
/// called after every generation that may return `ControlFlow::Break(())`.
#[derive(Default)]
pub struct Control<'a> {
    /// Set to `true` (from any thread) to stop after the current generation.
    pub cancel: Option<&'a AtomicBool>,
    /// Called after every generation (including the initial population).
    pub observer: Option<&'a mut Observer<'a>>,
}

/// Symbolic regression with the default fitness (one-step least-squares MSE).
///
/// # Errors
/// As [`run`].
///
/// # Examples
/// ```
/// use gp_core::PrimitiveSet;
/// use mggp::{Dataset, MggpConfig, symbolic_regression};
/// let x: Vec<f64> = (0..40).map(|i| i as f64 / 20.0 - 1.0).collect();
/// let y: Vec<f64> = x.iter().map(|v| v * v + v).collect();
/// let config = MggpConfig { population_size: 50, generations: 10, seed: 1, ..MggpConfig::default() };
/// let ps = PrimitiveSet::new(["x"]);
/// let result = symbolic_regression(&config.validate()?, &ps, Dataset { columns: &[&x], target: &y })?;
/// let best = result.best().unwrap();
/// assert!(best.error < 1e-20);
/// println!("{}", best.model.to_infix(&ps));
/// # Ok::<(), mggp::MggpError>(())
/// ```
pub fn symbolic_regression(
    config: &CheckedConfig,
    ps: &PrimitiveSet,
    data: Dataset<'_>,
) -> Result<MggpResult, MggpError> {
    run(config, ps, data, &OneStepMse, Control::default())
}

/// Runs MGGP: `population_size` PTC2 individuals, then `generations` rounds of
/// tournament selection, variation, evaluation and NSGA-II environmental selection over
/// parents and offspring, minimising `[fitness error, complexity]`.
///
/// # Errors
/// [`MggpError::PrimitiveSet`] for an unusable primitive set, [`MggpError::InvalidData`]
/// for empty or mismatched columns or a non-finite target.
///
/// # Panics
/// If the fitness returns a number of weights different from the number of genes.
pub fn run<F: Fitness>(
    config: &CheckedConfig,
    ps: &PrimitiveSet,
    data: Dataset<'_>,
    fitness: &F,
    control: Control<'_>,
) -> Result<MggpResult, MggpError> {
    run_seeded(config, ps, data, fitness, control, &[])
}

/// As [`run`], with the initial population's first individuals given (`seeds`, e.g. a
/// linear model or an earlier run's front); the rest are PTC2 individuals as usual. Seeds go
/// through selection like every other individual: they stay only while they are good.
///
/// # Errors
/// As [`run`]; [`MggpError::InvalidSeed`] for a seed that breaks the configuration's limits
/// (no genes, more than `max_genes`, a gene deeper than `max_depth` or larger than
/// `max_gene_size`, an unknown variable) or when there are more seeds than the population.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, Symbol, Tree};
/// use mggp::{Control, Dataset, MggpConfig, OneStepMse, run_seeded};
/// let x: Vec<f64> = (0..40).map(|i| i as f64 / 20.0 - 1.0).collect();
/// let y: Vec<f64> = x.iter().map(|v| 2.0 * v + 1.0).collect();
/// let ps = PrimitiveSet::new(["x"]);
/// let config = MggpConfig { population_size: 20, generations: 0, ..MggpConfig::default() }
///     .validate()
///     .unwrap();
/// let seed = vec![Tree::leaf(Symbol::Var(0))]; // y = θ0 + θ1·x, exact
/// let data = Dataset { columns: &[&x], target: &y };
/// let result = run_seeded(&config, &ps, data, &OneStepMse, Control::default(), &[seed]).unwrap();
/// assert!(result.best().unwrap().error < 1e-20);
/// ```
pub fn run_seeded<F: Fitness>(
    config: &CheckedConfig,
    ps: &PrimitiveSet,
    data: Dataset<'_>,
    fitness: &F,
    mut control: Control<'_>,
    seeds: &[Vec<Tree>],
) -> Result<MggpResult, MggpError> {
    let mut engine = Engine::with_seeds(config, ps, data, fitness, seeds)?;
    let generations = config.config().generations;
    let mut stopped_early = false;
    loop {
        if let Some(obs) = control.observer.as_mut()
            && engine.observe(|stats| obs(stats)).is_break()
        {
            stopped_early = engine.generation() < generations;
            break;
        }
        if engine.generation() == generations {
            break;
        }
        if control.cancel.is_some_and(|f| f.load(Ordering::Relaxed)) {
            stopped_early = true;
            break;
        }
        engine.step();
    }
    Ok(engine.into_result(stopped_early))
}

/// A run one generation at a time: [`Engine::new`] builds and evaluates the initial
/// population, each [`Engine::step`] makes and evaluates `population_size` offspring and
/// keeps the best `population_size` of parents and offspring by NSGA-II. [`run`] drives it
/// for the configured number of generations; the engine itself has no generation limit.
pub struct Engine<'a, F> {
    config: &'a CheckedConfig,
    ps: &'a PrimitiveSet,
    data: Dataset<'a>,
    fitness: &'a F,
    /// The rows of the coefficient local search (`None` when it is off).
    subset: Option<Subset>,
    pop: Vec<Individual>,
    generation: usize,
    counts: EvaluationCounts,
    total: EvaluationCounts,
    times: PhaseTimes,
}

impl<'a, F: Fitness> Engine<'a, F> {
    /// Checks the inputs and evaluates the initial population (generation 0).
    ///
    /// # Errors
    /// As [`run`].
    pub fn new(
        config: &'a CheckedConfig,
        ps: &'a PrimitiveSet,
        data: Dataset<'a>,
        fitness: &'a F,
    ) -> Result<Self, MggpError> {
        Engine::with_seeds(config, ps, data, fitness, &[])
    }

    /// As [`Engine::new`], with the first individuals of the initial population given (see
    /// [`run_seeded`]).
    ///
    /// # Errors
    /// As [`run_seeded`].
    pub fn with_seeds(
        config: &'a CheckedConfig,
        ps: &'a PrimitiveSet,
        data: Dataset<'a>,
        fitness: &'a F,
        seeds: &[Vec<Tree>],
    ) -> Result<Self, MggpError> {
        ps.validate()?;
        data.check(ps)?;
        let c = config.config();
        check_seeds(seeds, ps, config)?;
        // Random slots keep their streams, so adding seeds does not change the others.
        let genes: Vec<Vec<Tree>> = (0..c.population_size as u64)
            .into_par_iter()
            .map(|slot| match seeds.get(slot as usize) {
                Some(seed) => seed.clone(),
                None => random_individual(&mut stream(c.seed, &[0, slot]), ps, config),
            })
            .collect();
        let mut times = PhaseTimes::default();
        let subset = (!c.local_search.is_off())
            .then(|| Subset::new(data.columns, data.target, c.local_search.max_rows));
        let ctx = Context {
            config,
            data,
            subset: subset.as_ref(),
        };
        let (pop, counts) = evaluate_all(genes, &[], &ctx, fitness, &mut times);
        Ok(Engine {
            config,
            ps,
            data,
            fitness,
            subset,
            pop,
            generation: 0,
            counts,
            total: counts,
            times,
        })
    }

    /// The number of the current generation (0 before the first step).
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// One generation: tournaments, variation, evaluation, environmental selection. Returns
    /// the work it did.
    pub fn step(&mut self) -> EvaluationCounts {
        let c = self.config.config();
        let t0 = Instant::now();
        let objs: Vec<[f64; 2]> = self.pop.iter().map(Individual::objectives).collect();
        let ranking = rank_and_crowding(&objs);
        self.times.selection += t0.elapsed();
        let t0 = Instant::now();
        self.generation += 1;
        let g = self.generation as u64;
        let (pop, ps, config) = (&self.pop, self.ps, self.config);
        let offspring: Vec<Vec<Tree>> = (0..c.population_size as u64)
            .into_par_iter()
            .map(|slot| make_offspring(&mut stream(c.seed, &[g, slot]), pop, &ranking, ps, config))
            .collect();
        self.times.variation += t0.elapsed();
        let ctx = Context {
            config,
            data: self.data,
            subset: self.subset.as_ref(),
        };
        let (children, counts) = evaluate_all(offspring, pop, &ctx, self.fitness, &mut self.times);
        let t0 = Instant::now();
        self.counts = counts;
        self.total += counts;
        let mut all = std::mem::take(&mut self.pop);
        all.extend(children);
        let keep = environmental_selection(&selection_objectives(&all), c.population_size);
        let mut slots: Vec<Option<Individual>> = all.into_iter().map(Some).collect();
        self.pop = keep
            .iter()
            .map(|&i| slots[i].take().expect("indices are distinct"))
            .collect();
        self.times.selection += t0.elapsed();
        counts
    }

    /// Calls `f` with the statistics of the current generation and returns its answer.
    pub fn observe<T>(&self, f: impl FnOnce(&GenerationStats<'_>) -> T) -> T {
        let objs: Vec<[f64; 2]> = self.pop.iter().map(Individual::objectives).collect();
        let front = front_points(&objs);
        f(&GenerationStats {
            generation: self.generation,
            front: &front,
            best_error: objs.iter().map(|o| o[0]).fold(f64::INFINITY, f64::min),
            mean_complexity: objs.iter().map(|o| o[1]).sum::<f64>() / objs.len() as f64,
            counts: self.counts,
            total_counts: self.total,
            times: self.times,
        })
    }

    /// The current non-dominated models, by increasing complexity.
    pub fn front(&self) -> Vec<FrontModel> {
        final_front(&self.pop)
    }

    /// The result as of the current generation.
    pub fn into_result(self, stopped_early: bool) -> MggpResult {
        MggpResult {
            front: final_front(&self.pop),
            generations: self.generation,
            counts: self.total,
            times: self.times,
            stopped_early,
        }
    }
}

fn check_seeds(
    seeds: &[Vec<Tree>],
    ps: &PrimitiveSet,
    config: &CheckedConfig,
) -> Result<(), MggpError> {
    let c = config.config();
    let bad = |index: usize, reason: String| Err(MggpError::InvalidSeed { index, reason });
    if seeds.len() > c.population_size {
        return bad(
            c.population_size,
            format!(
                "{} seeds for a population of {}",
                seeds.len(),
                c.population_size
            ),
        );
    }
    let nvars = ps.variables().len();
    for (i, seed) in seeds.iter().enumerate() {
        if seed.is_empty() || seed.len() > c.max_genes {
            return bad(
                i,
                format!("{} genes, expected 1 to {}", seed.len(), c.max_genes),
            );
        }
        for (g, tree) in seed.iter().enumerate() {
            if tree.depth() > c.max_depth || tree.len() > c.max_gene_size {
                return bad(
                    i,
                    format!(
                        "gene {g} has depth {} and {} nodes, the limits are {} and {}",
                        tree.depth(),
                        tree.len(),
                        c.max_depth,
                        c.max_gene_size
                    ),
                );
            }
            if let Some(v) = tree
                .variables()
                .into_iter()
                .find(|&v| usize::from(v) >= nvars)
            {
                return bad(
                    i,
                    format!("gene {g} uses variable {v}, the primitive set has {nvars}"),
                );
            }
        }
    }
    Ok(())
}

/// Objectives for environmental selection: an individual whose objective vector repeats
/// one met earlier (parents come first) is set to `[∞, ∞]`, so copies survive only when
/// distinct individuals run out. Without this, copies of the small models of the front crowd
/// out the population (NSGA-II gives copies one shared front rank) and diversity collapses.
fn selection_objectives(all: &[Individual]) -> Vec<[f64; 2]> {
    let mut seen = std::collections::HashSet::with_capacity(all.len());
    all.iter()
        .map(|ind| {
            let o = ind.objectives();
            if seen.insert((o[0].to_bits(), o[1].to_bits())) {
                o
            } else {
                [f64::INFINITY, f64::INFINITY]
            }
        })
        .collect()
}

fn make_offspring<R: rand::Rng + ?Sized>(
    rng: &mut R,
    pop: &[Individual],
    ranking: &Ranking,
    ps: &PrimitiveSet,
    config: &CheckedConfig,
) -> Vec<Tree> {
    let k = config.config().tournament_size;
    let event = draw_event(rng, config);
    let a = crowded_tournament(rng, ranking, k);
    let b = if event.needs_two_parents() {
        crowded_tournament(rng, ranking, k)
    } else {
        a
    };
    vary(rng, event, &pop[a].genes, &pop[b].genes, ps, config)
}

/// `[error, complexity]` of the non-dominated points, by increasing complexity, one per
/// distinct vector.
fn front_points(objs: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut f: Vec<[f64; 2]> = pareto_front(objs).into_iter().map(|i| objs[i]).collect();
    f.sort_by(|a, b| a[1].total_cmp(&b[1]).then(a[0].total_cmp(&b[0])));
    f.dedup_by(|a, b| a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits());
    f
}

fn final_front(pop: &[Individual]) -> Vec<FrontModel> {
    let objs: Vec<[f64; 2]> = pop.iter().map(Individual::objectives).collect();
    let mut idx = pareto_front(&objs);
    idx.sort_by(|&a, &b| {
        objs[a][1]
            .total_cmp(&objs[b][1])
            .then(objs[a][0].total_cmp(&objs[b][0]))
            .then(a.cmp(&b))
    });
    idx.dedup_by(|a, b| {
        objs[*a][0].to_bits() == objs[*b][0].to_bits()
            && objs[*a][1].to_bits() == objs[*b][1].to_bits()
    });
    idx.into_iter()
        .map(|i| FrontModel {
            model: pop[i].model(),
            error: pop[i].error,
            complexity: pop[i].complexity,
        })
        .collect()
}

/// A gene and its output column.
type Entry<'t> = (&'t Tree, Arc<[f64]>);

/// Gene outputs already computed, keyed by structural hash.
#[derive(Default)]
struct GeneCache<'t> {
    map: HashMap<u64, Vec<Entry<'t>>>,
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
struct Prepared {
    genes: Vec<Tree>,
    outputs: Vec<Arc<[f64]>>,
    fit: LsFit,
}

/// Where a new individual's evaluation comes from.
#[derive(Clone, Copy)]
enum Source {
    /// This parent's evaluation.
    Parent(usize),
    /// This evaluated new individual (index into the prepared list), its own or an earlier
    /// sibling's with the same gene list.
    New(usize),
}

/// Order-sensitive hash of a gene list.
fn genes_hash(genes: &[Tree]) -> u64 {
    genes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, g| {
        (h ^ g.structural_hash()).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn same_genes(a: &[Tree], b: &[Tree]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_as(y))
}

/// What the evaluation of new individuals reads.
struct Context<'c> {
    config: &'c CheckedConfig,
    data: Dataset<'c>,
    subset: Option<&'c Subset>,
}

/// Evaluates new individuals: an individual whose gene list equals a parent's (or an
/// earlier sibling's) reuses that evaluation, being the same model; the others get their
/// gene outputs through the cache (seeded with the genes of `population`), the coefficient
/// local search (when on) and least squares in parallel, then one
/// [`Fitness::evaluate_batch`] call, all in slot order.
fn evaluate_all<F: Fitness>(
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
fn prepare(mut genes: Vec<Tree>, mut outputs: Vec<Arc<[f64]>>, data: Dataset<'_>) -> Prepared {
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
fn improve_constants(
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
const SELECTION_FRACTION_BITS: u32 = 36;

/// `error` with its fraction cut to [`SELECTION_FRACTION_BITS`] bits (a relative precision
/// of `2^-36 ≈ 1.5e-11`): the error objective every comparison of the run reads. Two
/// candidates whose errors differ by rounding alone — one model with its genes in another
/// order, or the same data in other units — then tie, and ties go by complexity and index,
/// so a run does not hang on the last bits of a sum: data given in millivolts instead of
/// volts (with [`crate::narx::Scaling::Rms`]) evolve the same models.
fn at_selection_precision(error: f64) -> f64 {
    f64::from_bits(error.to_bits() & !((1u64 << (52 - SELECTION_FRACTION_BITS)) - 1))
}

/// Checks and sanitises the fitness's answer, takes the genes it tuned (evaluating them on
/// the training rows again), and measures the complexity. Returns the individual and the
/// node evaluations spent on replaced genes.
fn finish(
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
