//! A generic NSGA-II driver (Deb et al. 2002, §III-C): the caller supplies initialisation,
//! variation and evaluation through the [`Problem`] trait; [`run`] does the rest.
//!
//! Each generation: pick ⌈N/2⌉ parent pairs by crowded tournament, vary each pair into two
//! children (the last one dropped when N is odd), evaluate the N children, and keep N of the
//! 2N parents + children by [`crate::environmental_selection`]. An external archive keeps the
//! non-dominated set of everything evaluated so far (one copy per objective vector, oldest
//! first), optionally truncated by crowding. A callback sees every generation and may stop the
//! run.
//!
//! **Determinism.** Every random stream is a ChaCha8 generator derived from the master seed and
//! the task ([`task_rng`]: initialisation of slot i, the tournaments of generation g, the
//! variation of pair j of generation g), never from thread scheduling. Initialisation,
//! variation and evaluation run in parallel with rayon, each task on its own stream, and results
//! are gathered in slot order, so a run is bitwise identical at any thread count — provided the
//! problem's methods are deterministic functions of their inputs and stream.

use std::ops::ControlFlow;

use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::ParetoError;
use crate::indicators::pareto_front;
use crate::selection::{Ranking, crowded_tournament, environmental_selection, rank_and_crowding};
use crate::sort::{canonical, lex_cmp};

/// What NSGA-II needs from a problem: how to create, vary and evaluate solutions.
///
/// The methods may be called concurrently from several threads (hence `Sync`), each call with
/// its own random stream.
pub trait Problem: Sync {
    /// A candidate solution (genotype).
    type Solution: Clone + Send + Sync;
    /// Its objective vector, minimised; every evaluation must return the same length.
    type Objectives: AsRef<[f64]> + Clone + Send + Sync;

    /// A random initial solution.
    fn initialize<R: Rng + ?Sized>(&self, rng: &mut R) -> Self::Solution;

    /// Two children of two parents (e.g. crossover then mutation).
    fn vary<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        first: &Self::Solution,
        second: &Self::Solution,
    ) -> (Self::Solution, Self::Solution);

    /// The objectives of `solution`. It may refine the solution in place (e.g. fit a model's
    /// linear weights), which is then what the population keeps.
    fn evaluate(&self, solution: &mut Self::Solution) -> Self::Objectives;
}

/// Settings of an NSGA-II run; plain data, checked by [`Nsga2Config::validate`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct Nsga2Config {
    /// Population size N (≥ 1).
    pub population_size: usize,
    /// Generations after the initial one (0 evaluates the initial population only).
    pub generations: usize,
    /// Crowded tournament size k (≥ 1); 2 in Deb et al. 2002, 8 in the crane paper.
    pub tournament_size: usize,
    /// Master seed of every random stream.
    pub seed: u64,
    /// Largest archive kept (≥ 1), or `None` for the whole non-dominated set.
    pub archive_capacity: Option<usize>,
}

impl Default for Nsga2Config {
    fn default() -> Self {
        Self {
            population_size: 100,
            generations: 100,
            tournament_size: 2,
            seed: 0,
            archive_capacity: None,
        }
    }
}

impl Nsga2Config {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`ParetoError::InvalidConfig`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), ParetoError> {
        let invalid = |field, value: usize, expected| ParetoError::InvalidConfig {
            field,
            value: value.to_string(),
            expected,
        };
        if self.population_size == 0 {
            return Err(invalid("population_size", 0, "at least 1"));
        }
        if self.tournament_size == 0 {
            return Err(invalid("tournament_size", 0, "at least 1"));
        }
        if self.archive_capacity == Some(0) {
            return Err(invalid(
                "archive_capacity",
                0,
                "at least 1, or None for no limit",
            ));
        }
        Ok(())
    }
}

/// A solution with its objectives, front rank and crowding distance in its set (population or
/// archive).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Individual<S, O> {
    /// The solution, as left by [`Problem::evaluate`].
    pub solution: S,
    /// Its objectives.
    pub objectives: O,
    /// Its front in the set, 0 best.
    pub rank: usize,
    /// Its crowding distance within its front.
    pub crowding: f64,
}

/// What the callback sees after each generation (generation 0 is the initial population).
#[derive(Debug)]
pub struct GenerationReport<'a, S, O> {
    /// Generation index, 0 for the initial population.
    pub generation: usize,
    /// Evaluations so far.
    pub evaluations: usize,
    /// The current population (N individuals).
    pub population: &'a [Individual<S, O>],
    /// The current archive: non-dominated, one per objective vector.
    pub archive: &'a [Individual<S, O>],
}

/// The outcome of [`run`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Nsga2Result<S, O> {
    /// The final population, ranked.
    pub population: Vec<Individual<S, O>>,
    /// The final archive (all rank 0), oldest first.
    pub archive: Vec<Individual<S, O>>,
    /// Generations completed after the initial one.
    pub generations: usize,
    /// Total evaluations.
    pub evaluations: usize,
    /// Whether the callback stopped the run before `generations`.
    pub stopped_early: bool,
}

/// Task tags of [`task_rng`] paths, so different tasks never share a stream.
const INIT: u64 = 0;
const SELECT: u64 = 1;
const VARY: u64 = 2;

/// The ChaCha8 stream of one task (e.g. `[tag, generation, slot]`): the workspace's one
/// derivation of random streams, [`rng_streams::stream`], re-exported under this name so the
/// driver's public path stays. It depends on nothing but the master seed and the path.
///
/// # Examples
/// ```
/// use pareto::nsga2::task_rng;
/// use rand::RngExt;
/// let a: u64 = task_rng(42, &[1, 2]).random();
/// assert_eq!(a, task_rng(42, &[1, 2]).random::<u64>());
/// assert_ne!(a, task_rng(42, &[2, 1]).random::<u64>());
/// assert_eq!(a, rng_streams::stream(42, &[1, 2]).random::<u64>());
/// ```
pub use rng_streams::stream as task_rng;

/// Runs NSGA-II on `problem`.
///
/// The callback is called after the initial population (generation 0) and after each
/// generation; returning [`ControlFlow::Break`] stops the run there.
///
/// # Errors
/// [`ParetoError::InvalidConfig`] for a bad `config`; [`ParetoError::DimensionMismatch`] when an
/// evaluation returns an objective vector whose length differs from the first one (`index` is
/// then the slot within that generation's batch).
///
/// # Examples
/// ```
/// use pareto::{Nsga2Config, Problem, run};
/// use rand::{Rng, RngExt};
/// use std::ops::ControlFlow;
///
/// /// Schaffer's problem: minimise x² and (x − 2)²; the front is x ∈ [0, 2].
/// struct Schaffer;
/// impl Problem for Schaffer {
///     type Solution = f64;
///     type Objectives = [f64; 2];
///     fn initialize<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
///         rng.random_range(-10.0..10.0)
///     }
///     fn vary<R: Rng + ?Sized>(&self, rng: &mut R, a: &f64, b: &f64) -> (f64, f64) {
///         let t: f64 = rng.random();
///         let blend = t * a + (1.0 - t) * b;
///         (blend + rng.random_range(-0.1..0.1), (a + b) / 2.0)
///     }
///     fn evaluate(&self, x: &mut f64) -> [f64; 2] {
///         [*x * *x, (*x - 2.0) * (*x - 2.0)]
///     }
/// }
///
/// let config = Nsga2Config { population_size: 40, generations: 30, ..Nsga2Config::default() };
/// let result = run(&Schaffer, &config, |_| ControlFlow::Continue(())).unwrap();
/// assert_eq!(result.evaluations, 40 * 31);
/// assert!(result.population.iter().all(|i| (-0.2..=2.2).contains(&i.solution)));
/// ```
pub fn run<P, F>(
    problem: &P,
    config: &Nsga2Config,
    mut callback: F,
) -> Result<Nsga2Result<P::Solution, P::Objectives>, ParetoError>
where
    P: Problem,
    F: FnMut(&GenerationReport<'_, P::Solution, P::Objectives>) -> ControlFlow<()>,
{
    config.validate()?;
    let n = config.population_size;
    let seed = config.seed;

    let mut solutions: Vec<P::Solution> = (0..n)
        .into_par_iter()
        .map(|slot| problem.initialize(&mut task_rng(seed, &[INIT, slot as u64])))
        .collect();
    let objectives = evaluate_all(problem, &mut solutions, None)?;
    let m = objectives[0].as_ref().len();
    let mut archive = Vec::new();
    update_archive(
        &mut archive,
        &solutions,
        &objectives,
        config.archive_capacity,
    );
    let (mut population, mut ranking) = ranked(solutions, objectives);
    let mut evaluations = n;

    let mut stopped_early = callback(&GenerationReport {
        generation: 0,
        evaluations,
        population: &population,
        archive: &archive,
    })
    .is_break();
    let mut completed = 0;
    while !stopped_early && completed < config.generations {
        let g = (completed + 1) as u64;
        let mut select_rng = task_rng(seed, &[SELECT, g]);
        let pairs: Vec<(usize, usize)> = (0..n.div_ceil(2))
            .map(|_| {
                let a = crowded_tournament(&mut select_rng, &ranking, config.tournament_size);
                let b = crowded_tournament(&mut select_rng, &ranking, config.tournament_size);
                (a, b)
            })
            .collect();
        let children: Vec<(P::Solution, P::Solution)> = pairs
            .par_iter()
            .enumerate()
            .map(|(slot, &(a, b))| {
                let mut rng = task_rng(seed, &[VARY, g, slot as u64]);
                problem.vary(&mut rng, &population[a].solution, &population[b].solution)
            })
            .collect();
        let mut offspring: Vec<P::Solution> = children
            .into_iter()
            .flat_map(|(c, d)| [c, d])
            .take(n)
            .collect();
        let offspring_objectives = evaluate_all(problem, &mut offspring, Some(m))?;
        evaluations += n;
        update_archive(
            &mut archive,
            &offspring,
            &offspring_objectives,
            config.archive_capacity,
        );

        let merged: Vec<&[f64]> = population
            .iter()
            .map(|i| i.objectives.as_ref())
            .chain(offspring_objectives.iter().map(AsRef::as_ref))
            .collect();
        let kept = environmental_selection(&merged, n);
        drop(merged);
        let mut parents: Vec<Option<Individual<P::Solution, P::Objectives>>> =
            population.into_iter().map(Some).collect();
        let mut children: Vec<Option<(P::Solution, P::Objectives)>> = offspring
            .into_iter()
            .zip(offspring_objectives)
            .map(Some)
            .collect();
        let (mut sols, mut objs) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for k in kept {
            let (s, o) = if k < n {
                let ind = parents[k].take().expect("survivor indices are distinct");
                (ind.solution, ind.objectives)
            } else {
                children[k - n]
                    .take()
                    .expect("survivor indices are distinct")
            };
            sols.push(s);
            objs.push(o);
        }
        (population, ranking) = ranked(sols, objs);
        completed += 1;
        let stop = callback(&GenerationReport {
            generation: completed,
            evaluations,
            population: &population,
            archive: &archive,
        })
        .is_break();
        stopped_early = stop && completed < config.generations;
    }
    Ok(Nsga2Result {
        population,
        archive,
        generations: completed,
        evaluations,
        stopped_early,
    })
}

/// Evaluates every solution in parallel, in slot order, checking the objective count.
fn evaluate_all<P: Problem>(
    problem: &P,
    solutions: &mut [P::Solution],
    expected: Option<usize>,
) -> Result<Vec<P::Objectives>, ParetoError> {
    let objectives: Vec<P::Objectives> = solutions
        .par_iter_mut()
        .map(|s| problem.evaluate(s))
        .collect();
    let expected = expected.unwrap_or_else(|| objectives[0].as_ref().len());
    match objectives.iter().position(|o| o.as_ref().len() != expected) {
        None => Ok(objectives),
        Some(index) => Err(ParetoError::DimensionMismatch {
            index,
            expected,
            found: objectives[index].as_ref().len(),
        }),
    }
}

/// Pairs solutions with objectives and their rank and crowding.
fn ranked<S, O: AsRef<[f64]> + Sync>(
    solutions: Vec<S>,
    objectives: Vec<O>,
) -> (Vec<Individual<S, O>>, Ranking) {
    let ranking = rank_and_crowding(&objectives);
    let population = solutions
        .into_iter()
        .zip(objectives)
        .enumerate()
        .map(|(i, (solution, objectives))| Individual {
            solution,
            objectives,
            rank: ranking.rank[i],
            crowding: ranking.crowding[i],
        })
        .collect();
    (population, ranking)
}

/// Merges the new solutions into the archive: keeps the non-dominated set of both, one
/// individual per objective vector (the oldest), truncated by crowding to `capacity`. Only the
/// newcomers that enter are cloned; the archive's own members are moved.
fn update_archive<S: Clone, O: AsRef<[f64]> + Clone + Sync>(
    archive: &mut Vec<Individual<S, O>>,
    solutions: &[S],
    objectives: &[O],
    capacity: Option<usize>,
) {
    let a = archive.len();
    let all: Vec<&[f64]> = archive
        .iter()
        .map(|i| i.objectives.as_ref())
        .chain(objectives.iter().map(AsRef::as_ref))
        .collect();
    let mut front = pareto_front(&all);
    // One per objective vector: the lowest index, i.e. archive members before newcomers.
    let mut keyed: Vec<(Vec<f64>, usize)> = front
        .iter()
        .map(|&i| (all[i].iter().map(|&x| canonical(x)).collect(), i))
        .collect();
    keyed.sort_unstable_by(|x, y| lex_cmp(&x.0, &y.0).then(x.1.cmp(&y.1)));
    keyed.dedup_by(|x, y| lex_cmp(&x.0, &y.0).is_eq());
    front = keyed.into_iter().map(|(_, i)| i).collect();
    front.sort_unstable();
    if let Some(cap) = capacity
        && front.len() > cap
    {
        let objs: Vec<&[f64]> = front.iter().map(|&i| all[i]).collect();
        front = environmental_selection(&objs, cap)
            .into_iter()
            .map(|k| front[k])
            .collect();
    }
    drop(all);
    let mut old: Vec<Option<Individual<S, O>>> =
        std::mem::take(archive).into_iter().map(Some).collect();
    let mut next: Vec<Individual<S, O>> = front
        .iter()
        .map(|&i| {
            if i < a {
                old[i].take().expect("archive indices are distinct")
            } else {
                Individual {
                    solution: solutions[i - a].clone(),
                    objectives: objectives[i - a].clone(),
                    rank: 0,
                    crowding: 0.0,
                }
            }
        })
        .collect();
    let objs: Vec<&[f64]> = next.iter().map(|i| i.objectives.as_ref()).collect();
    let ranking = rank_and_crowding(&objs);
    drop(objs);
    for (k, ind) in next.iter_mut().enumerate() {
        ind.rank = ranking.rank[k];
        ind.crowding = ranking.crowding[k];
    }
    *archive = next;
}
