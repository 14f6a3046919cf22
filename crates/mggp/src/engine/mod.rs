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
//!
//! # Long records
//! The cache holds up to `2 · population_size · max_genes` whole columns. When that could
//! exceed [`crate::MggpConfig::gene_column_budget`], individuals keep no columns: each
//! generation evaluates the new individuals' distinct genes block by block of rows and
//! accumulates each individual's least squares over the blocks
//! ([`crate::BlockLeastSquares`]), so memory stays bounded whatever the record's length. The
//! fits, and so the whole run, are the same bits as with the cache; the genes the parents
//! already held are evaluated again, which is the time the cache saves.

use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use gp_core::rng::stream;
use gp_core::{PrimitiveSet, Tree};
use pareto::{
    Ranking, crowded_tournament, environmental_selection, pareto_front, rank_and_crowding,
};
use rayon::prelude::*;

use crate::config::CheckedConfig;
use crate::error::MggpError;
use crate::fitness::{Fitness, OneStepMse};
use crate::local_search::Subset;
use crate::model::Model;
use crate::variation::{draw_event, random_individual, vary};

/// One evaluated individual of the population.
#[derive(Clone, Debug)]
struct Individual {
    genes: Vec<Tree>,
    outputs: Vec<Arc<[f64]>>,
    bias: f64,
    weights: Vec<f64>,
    error: f64,
    complexity: usize,
    /// The fitness's per-case errors (empty when it has none).
    cases: Vec<f64>,
}

impl Individual {
    fn objectives(&self) -> [f64; 2] {
        [self.error, self.complexity as f64]
    }

    fn model(&self) -> Model {
        Model::new(self.genes.clone(), self.bias, self.weights.clone())
    }
}

mod evaluate;
mod lexicase;
mod stats;

use evaluate::*;
pub use stats::*;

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
    /// The whole population, island after island.
    pop: Vec<Individual>,
    /// The slots of each island in `pop` (one range over all of it without islands).
    islands: Vec<Range<usize>>,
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
        let islands = island_ranges(config);
        let seed_at = seed_slots(&islands, seeds.len());
        let genes: Vec<Vec<Tree>> = (0..c.population_size as u64)
            .into_par_iter()
            .map(|slot| match seed_at[slot as usize] {
                Some(i) => seeds[i].clone(),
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
            keep_columns: config.keeps_gene_columns(data.target.len()),
        };
        let (pop, counts) = evaluate_all(genes, &[], &ctx, fitness, &mut times);
        Ok(Engine {
            config,
            ps,
            data,
            fitness,
            subset,
            pop,
            islands,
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
        let rankings: Vec<Ranking> = self
            .islands
            .iter()
            .map(|r| {
                let objs: Vec<[f64; 2]> = self.pop[r.clone()]
                    .iter()
                    .map(Individual::objectives)
                    .collect();
                rank_and_crowding(&objs)
            })
            .collect();
        // Each island's cases and their ε, once per generation (none: tournaments only).
        let cases: Vec<IslandCases<'_>> = self
            .islands
            .iter()
            .map(|r| {
                if c.lexicase > 0.0 {
                    let cases: Vec<&[f64]> =
                        self.pop[r.clone()].iter().map(|i| &i.cases[..]).collect();
                    let epsilons = lexicase::case_epsilons(&cases);
                    IslandCases { cases, epsilons }
                } else {
                    IslandCases::default()
                }
            })
            .collect();
        self.times.selection += t0.elapsed();
        let t0 = Instant::now();
        self.generation += 1;
        let g = self.generation as u64;
        let (pop, ps, config, islands) = (&self.pop, self.ps, self.config, &self.islands);
        let offspring: Vec<Vec<Tree>> = (0..c.population_size as u64)
            .into_par_iter()
            .map(|slot| {
                // Offspring slot `s` is bred in the island that holds slot `s`.
                let j = islands.partition_point(|r| r.end <= slot as usize);
                let parents = &pop[islands[j].clone()];
                make_offspring(
                    &mut stream(c.seed, &[g, slot]),
                    Parents {
                        pop: parents,
                        ranking: &rankings[j],
                        cases: &cases[j],
                    },
                    ps,
                    config,
                )
            })
            .collect();
        self.times.variation += t0.elapsed();
        let ctx = Context {
            config,
            data: self.data,
            subset: self.subset.as_ref(),
            keep_columns: config.keeps_gene_columns(self.data.target.len()),
        };
        let (children, counts) = evaluate_all(offspring, pop, &ctx, self.fitness, &mut self.times);
        let t0 = Instant::now();
        self.counts = counts;
        self.total += counts;
        // Islands are contiguous and in order, in the parents and the children alike.
        let mut parents = std::mem::take(&mut self.pop).into_iter();
        let mut children = children.into_iter();
        let mut next = Vec::with_capacity(c.population_size);
        for r in &self.islands {
            // Parents first: `selection_objectives` keeps the first of identical vectors.
            let all: Vec<Individual> = parents
                .by_ref()
                .take(r.len())
                .chain(children.by_ref().take(r.len()))
                .collect();
            let keep = environmental_selection(&selection_objectives(&all), r.len());
            let mut slots: Vec<Option<Individual>> = all.into_iter().map(Some).collect();
            next.extend(
                keep.iter()
                    .map(|&i| slots[i].take().expect("indices are distinct")),
            );
        }
        self.pop = next;
        if c.islands.migrates_after(self.generation) {
            migrate(&mut self.pop, &self.islands, c.islands.migrants);
        }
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

/// One island's per-case errors, one slice per individual, and the ε of each case
/// ([`lexicase::case_epsilons`]); no ε: tournaments only.
#[derive(Default)]
struct IslandCases<'p> {
    cases: Vec<&'p [f64]>,
    epsilons: Vec<f64>,
}

/// What parent selection sees of one island.
struct Parents<'p> {
    pop: &'p [Individual],
    ranking: &'p Ranking,
    cases: &'p IslandCases<'p>,
}

impl Parents<'_> {
    /// One parent: by ε-lexicase with probability `config.lexicase` (when the island has
    /// cases), else by the crowded tournament. No draw is spent on the choice when lexicase
    /// is off, so such runs keep their streams.
    fn pick<R: rand::Rng + ?Sized>(&self, rng: &mut R, config: &CheckedConfig) -> usize {
        use rand::RngExt;
        let c = config.config();
        let IslandCases { cases, epsilons } = self.cases;
        if c.lexicase > 0.0
            && !epsilons.is_empty()
            && rng.random_bool(c.lexicase)
            && let Some(i) = lexicase::select(rng, cases, epsilons)
        {
            return i;
        }
        crowded_tournament(rng, self.ranking, c.tournament_size)
    }
}

fn make_offspring<R: rand::Rng + ?Sized>(
    rng: &mut R,
    parents: Parents<'_>,
    ps: &PrimitiveSet,
    config: &CheckedConfig,
) -> Vec<Tree> {
    let event = draw_event(rng, config);
    let a = parents.pick(rng, config);
    let b = if event.needs_two_parents() {
        parents.pick(rng, config)
    } else {
        a
    };
    let pop = parents.pop;
    vary(rng, event, &pop[a].genes, &pop[b].genes, ps, config)
}

/// The slots of each island in the population, in order.
fn island_ranges(config: &CheckedConfig) -> Vec<Range<usize>> {
    let c = config.config();
    consecutive_ranges(&c.islands.sizes(c.population_size))
}

/// Consecutive ranges of the given lengths, from 0.
fn consecutive_ranges(sizes: &[usize]) -> Vec<Range<usize>> {
    let mut start = 0;
    sizes
        .iter()
        .map(|&n| {
            start += n;
            start - n..start
        })
        .collect()
}

/// Which seed each slot of the initial population holds: seed `i` goes to island
/// `i mod count`, at the island's next free slot, so every island starts from the given
/// models (with one island, seed `i` is slot `i`). Slots keep their random streams either way.
fn seed_slots(islands: &[Range<usize>], seeds: usize) -> Vec<Option<usize>> {
    let total = islands.last().map_or(0, |r| r.end);
    let mut at = vec![None; total];
    let mut next: Vec<usize> = islands.iter().map(|r| r.start).collect();
    let mut island = 0;
    for i in 0..seeds {
        // A full island passes its turn (seeds never outnumber the population).
        while next[island] == islands[island].end {
            island = (island + 1) % islands.len();
        }
        at[next[island]] = Some(i);
        next[island] += 1;
        island = (island + 1) % islands.len();
    }
    at
}

/// One migration along the ring: island `j` sends copies of its `migrants` most accurate
/// individuals (lowest error, then lowest complexity, distinct objective vectors, finite) to
/// island `j + 1`, where they replace the last by the crowded order among those the
/// receiving island does not send itself (so an island never loses its most accurate
/// members). The emigrants are chosen before any island changes, so the result does not
/// depend on the order of the islands.
fn migrate(pop: &mut [Individual], islands: &[Range<usize>], migrants: usize) {
    let senders: Vec<Vec<usize>> = islands
        .iter()
        .map(|r| {
            let island = &pop[r.clone()];
            let mut order: Vec<usize> = (0..island.len())
                .filter(|&i| island[i].error.is_finite())
                .collect();
            order.sort_by(|&a, &b| {
                let (oa, ob) = (island[a].objectives(), island[b].objectives());
                oa[0]
                    .total_cmp(&ob[0])
                    .then(oa[1].total_cmp(&ob[1]))
                    .then(a.cmp(&b))
            });
            // Bitwise, as `selection_objectives` tells copies apart.
            let bits = |i: usize| island[i].objectives().map(f64::to_bits);
            order.dedup_by(|a, b| bits(*a) == bits(*b));
            order.truncate(migrants);
            order
        })
        .collect();
    let emigrants: Vec<Vec<Individual>> = islands
        .iter()
        .zip(&senders)
        .map(|(r, send)| send.iter().map(|&i| pop[r.start + i].clone()).collect())
        .collect();
    for (j, r) in islands.iter().enumerate() {
        let from = &emigrants[(j + islands.len() - 1) % islands.len()];
        let island = &mut pop[r.clone()];
        let objs: Vec<[f64; 2]> = island.iter().map(Individual::objectives).collect();
        let ranking = rank_and_crowding(&objs);
        let mut order: Vec<usize> = (0..island.len())
            .filter(|i| !senders[j].contains(i))
            .collect();
        order.sort_by(|&a, &b| ranking.crowded_cmp(a, b).then(a.cmp(&b)));
        for (slot, ind) in order.into_iter().rev().zip(from) {
            island[slot] = ind.clone();
        }
    }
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

#[cfg(test)]
mod tests {
    use gp_core::Symbol;
    use proptest::prelude::*;

    use super::*;
    use crate::config::Islands;

    fn individual(error: f64, complexity: usize) -> Individual {
        Individual {
            genes: vec![Tree::leaf(Symbol::Var(0))],
            outputs: Vec::new(),
            bias: 0.0,
            weights: vec![1.0],
            error,
            complexity,
            cases: Vec::new(),
        }
    }

    #[test]
    fn one_island_keeps_every_seed_at_its_slot() {
        let at = seed_slots(&consecutive_ranges(&[6]), 3);
        assert_eq!(at, vec![Some(0), Some(1), Some(2), None, None, None]);
    }

    #[test]
    fn seeds_are_dealt_to_the_islands_in_turn() {
        // Islands 0..3, 3..5, 5..7; five seeds: one per island, then again, then island 0.
        let at = seed_slots(&consecutive_ranges(&[3, 2, 2]), 5);
        assert_eq!(
            at,
            vec![Some(0), Some(3), None, Some(1), Some(4), Some(2), None]
        );
        // A full island passes its turn; every seed still finds a slot.
        let at = seed_slots(&consecutive_ranges(&[3, 2, 2]), 7);
        let mut placed: Vec<usize> = at.iter().flatten().copied().collect();
        placed.sort_unstable();
        assert_eq!(placed, (0..7).collect::<Vec<_>>());
    }

    #[test]
    fn migration_sends_the_most_accurate_and_replaces_the_last() {
        // Island 0: errors 5, 1, 3 (complexity 1, 2, 3); island 1: errors 4, 2, 9 with 9 the
        // most complex and least accurate (dominated, so last by the crowded order).
        let mut pop = vec![
            individual(5.0, 1),
            individual(1.0, 2),
            individual(3.0, 3),
            individual(4.0, 1),
            individual(2.0, 2),
            individual(9.0, 3),
        ];
        migrate(&mut pop, &consecutive_ranges(&[3, 3]), 1);
        // Island 1's dominated member is replaced by island 0's most accurate.
        let island1: Vec<[f64; 2]> = pop[3..].iter().map(Individual::objectives).collect();
        assert_eq!(island1, vec![[4.0, 1.0], [2.0, 2.0], [1.0, 2.0]]);
        // Island 0 received island 1's most accurate (error 2) in place of its dominated
        // member (error 3 at complexity 3).
        let island0: Vec<[f64; 2]> = pop[..3].iter().map(Individual::objectives).collect();
        assert_eq!(island0, vec![[5.0, 1.0], [1.0, 2.0], [2.0, 2.0]]);
    }

    #[test]
    fn diverged_individuals_never_migrate() {
        let mut pop = vec![
            individual(f64::INFINITY, 1),
            individual(f64::INFINITY, 2),
            individual(4.0, 1),
            individual(2.0, 2),
        ];
        migrate(&mut pop, &consecutive_ranges(&[2, 2]), 1);
        // Nothing finite to send from island 0: island 1 is unchanged.
        let objs = |p: &[Individual]| p.iter().map(Individual::objectives).collect::<Vec<_>>();
        assert_eq!(objs(&pop[2..]), vec![[4.0, 1.0], [2.0, 2.0]]);
        // Island 0 got island 1's best.
        assert!(objs(&pop[..2]).contains(&[2.0, 2.0]));
    }

    proptest! {
        #[test]
        fn island_sizes_split_the_population(population in 2usize..500, count in 1usize..40) {
            let islands = Islands { count, ..Islands::default() };
            let sizes = islands.sizes(population);
            prop_assert_eq!(sizes.len(), count);
            prop_assert_eq!(sizes.iter().sum::<usize>(), population);
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            prop_assert!(hi - lo <= 1);
            prop_assert!(sizes.windows(2).all(|w| w[0] >= w[1]));
        }

        #[test]
        fn seeds_fill_distinct_slots_and_reach_every_island(
            sizes in prop::collection::vec(1usize..6, 1..6),
            seeds in 0usize..30,
        ) {
            let islands = consecutive_ranges(&sizes);
            let total: usize = sizes.iter().sum();
            let seeds = seeds.min(total);
            let at = seed_slots(&islands, seeds);
            let mut placed: Vec<usize> = at.iter().flatten().copied().collect();
            placed.sort_unstable();
            prop_assert_eq!(placed, (0..seeds).collect::<Vec<_>>());
            // While seeds last, no island is left without one.
            if seeds >= islands.len() {
                for r in &islands {
                    prop_assert!(at[r.clone()].iter().any(Option::is_some));
                }
            }
        }

        #[test]
        fn migration_keeps_island_sizes_and_only_moves_members(
            errors in prop::collection::vec((0.0f64..10.0, 1usize..20), 6..40),
            count in 2usize..4,
            migrants in 1usize..4,
        ) {
            let mut pop: Vec<Individual> =
                errors.iter().map(|&(e, c)| individual(e, c)).collect();
            let before: Vec<[f64; 2]> = pop.iter().map(Individual::objectives).collect();
            let islands = consecutive_ranges(&Islands { count, ..Islands::default() }.sizes(pop.len()));
            prop_assume!(islands.iter().all(|r| 2 * migrants <= r.len()));
            migrate(&mut pop, &islands, migrants);
            prop_assert_eq!(pop.len(), before.len());
            // Every individual after the migration existed before it.
            for ind in &pop {
                prop_assert!(before.contains(&ind.objectives()));
            }
            // Each island's most accurate member is at least as accurate as before.
            for (j, r) in islands.iter().enumerate() {
                let best = |v: &[[f64; 2]]| v.iter().map(|o| o[0]).fold(f64::INFINITY, f64::min);
                let now: Vec<[f64; 2]> = pop[r.clone()].iter().map(Individual::objectives).collect();
                let prev = &before[r.clone()];
                let src = &before[islands[(j + count - 1) % count].clone()];
                prop_assert!(best(&now) <= best(prev));
                prop_assert!(best(&now) <= best(src));
            }
        }
    }
}
