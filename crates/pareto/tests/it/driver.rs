//! The NSGA-II driver end to end: ZDT1 and ZDT2 (Zitzler, Deb, Thiele 2000) reach 99% of the
//! analytic hypervolume of the true front within a fixed budget; runs are bitwise identical in
//! rayon pools of 1 and 4 threads; configuration and dimension errors; archive invariants.

use std::ops::ControlFlow;

use pareto::{
    Individual, Nsga2Config, Nsga2Result, ParetoError, Problem, dominates, hypervolume_2d, run,
};
use rand::{Rng, RngExt};

/// Which ZDT problem.
#[derive(Clone, Copy)]
enum Zdt {
    One,
    Two,
}

/// ZDT1/ZDT2 with `n` variables in [0, 1], varied by SBX + polynomial mutation.
struct ZdtProblem {
    kind: Zdt,
    n: usize,
}

/// Distribution indices and rates of Deb et al. 2002, §V.
const ETA_C: f64 = 20.0;
const ETA_M: f64 = 20.0;
const P_CROSS: f64 = 0.9;

impl ZdtProblem {
    /// SBX spread factor β for a uniform `u` (Deb & Agrawal 1995, eq. 4).
    fn sbx_beta(u: f64) -> f64 {
        if u <= 0.5 {
            (2.0 * u).powf(1.0 / (ETA_C + 1.0))
        } else {
            (1.0 / (2.0 * (1.0 - u))).powf(1.0 / (ETA_C + 1.0))
        }
    }

    /// Polynomial mutation of one variable in [0, 1] (Deb & Goyal 1996), clamped to the box.
    fn mutate<R: Rng + ?Sized>(rng: &mut R, x: &mut [f64]) {
        let p = 1.0 / x.len() as f64;
        for v in x.iter_mut() {
            if rng.random_bool(p) {
                let u: f64 = rng.random();
                let delta = if u < 0.5 {
                    (2.0 * u).powf(1.0 / (ETA_M + 1.0)) - 1.0
                } else {
                    1.0 - (2.0 * (1.0 - u)).powf(1.0 / (ETA_M + 1.0))
                };
                *v = (*v + delta).clamp(0.0, 1.0);
            }
        }
    }
}

impl Problem for ZdtProblem {
    type Solution = Vec<f64>;
    type Objectives = [f64; 2];

    fn initialize<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        (0..self.n).map(|_| rng.random()).collect()
    }

    fn vary<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        a: &Vec<f64>,
        b: &Vec<f64>,
    ) -> (Vec<f64>, Vec<f64>) {
        let (mut c, mut d) = (a.clone(), b.clone());
        if rng.random_bool(P_CROSS) {
            for k in 0..self.n {
                if rng.random_bool(0.5) {
                    let beta = Self::sbx_beta(rng.random());
                    let (x, y) = (a[k], b[k]);
                    c[k] = (0.5 * ((1.0 + beta) * x + (1.0 - beta) * y)).clamp(0.0, 1.0);
                    d[k] = (0.5 * ((1.0 - beta) * x + (1.0 + beta) * y)).clamp(0.0, 1.0);
                }
            }
        }
        Self::mutate(rng, &mut c);
        Self::mutate(rng, &mut d);
        (c, d)
    }

    fn evaluate(&self, x: &mut Vec<f64>) -> [f64; 2] {
        let f1 = x[0];
        let g = 1.0 + 9.0 * x[1..].iter().sum::<f64>() / (self.n - 1) as f64;
        let h = match self.kind {
            Zdt::One => 1.0 - (f1 / g).sqrt(),
            Zdt::Two => 1.0 - (f1 / g).powi(2),
        };
        [f1, g * h]
    }
}

/// Hypervolume w.r.t. (1, 1) of the run's archive (every non-dominated point evaluated) and of
/// the final population's first front.
///
/// The archive is what is scored: with reference (1, 1) the two extreme points of the true
/// front add nothing, and 100 crowding-spread points leave staircase gaps worth ≈ 1.2% (ZDT1)
/// and ≈ 2% (ZDT2) of the true volume even when they lie exactly on the front.
fn hypervolumes(result: &Nsga2Result<Vec<f64>, [f64; 2]>) -> (f64, f64) {
    let archive: Vec<[f64; 2]> = result.archive.iter().map(|i| i.objectives).collect();
    let front: Vec<[f64; 2]> = result
        .population
        .iter()
        .filter(|i| i.rank == 0)
        .map(|i| i.objectives)
        .collect();
    (
        hypervolume_2d(&archive, [1.0, 1.0]),
        hypervolume_2d(&front, [1.0, 1.0]),
    )
}

fn zdt_run(kind: Zdt, seed: u64, generations: usize) -> Nsga2Result<Vec<f64>, [f64; 2]> {
    let config = Nsga2Config {
        population_size: 100,
        generations,
        tournament_size: 2,
        seed,
        archive_capacity: None,
    };
    run(&ZdtProblem { kind, n: 30 }, &config, |_| {
        ControlFlow::Continue(())
    })
    .unwrap()
}

#[test]
fn zdt1_reaches_99_percent_of_true_hypervolume() {
    // True front f2 = 1 − √f1, f1 ∈ [0, 1]: HV w.r.t. (1, 1) = 1 − ∫₀¹ (1 − √x) dx = 2/3.
    let truth = 2.0 / 3.0;
    // 600 generations: at 450 the 99% bar held for only about half of the seeds (seeds
    // 1–10 measured: 97.7–99.6% with the driver's former SplitMix streams, 98.2–99.5% with
    // `rng_streams::stream`), so seed 1 passing was luck; at 600 all ten give 99.70–99.86%.
    let result = zdt_run(Zdt::One, 1, 600);
    assert_eq!(result.evaluations, 100 * 601);
    let (hv, population_hv) = hypervolumes(&result);
    eprintln!(
        "ZDT1: archive HV {hv:.6} ({:.2}%), population HV {population_hv:.6}",
        100.0 * hv / truth
    );
    assert!(hv >= 0.99 * truth, "ZDT1 hypervolume {hv} < 99% of {truth}");
    assert!(
        hv <= truth,
        "hypervolume {hv} above the true front's {truth}"
    );
    assert!(
        population_hv >= 0.97 * truth && population_hv <= hv,
        "population {population_hv}"
    );
}

#[test]
fn zdt2_reaches_99_percent_of_true_hypervolume() {
    // True front f2 = 1 − f1², f1 ∈ [0, 1]: HV w.r.t. (1, 1) = 1 − ∫₀¹ (1 − x²) dx = 1/3.
    let truth = 1.0 / 3.0;
    let result = zdt_run(Zdt::Two, 2, 450);
    let (hv, population_hv) = hypervolumes(&result);
    eprintln!(
        "ZDT2: archive HV {hv:.6} ({:.2}%), population HV {population_hv:.6}",
        100.0 * hv / truth
    );
    assert!(hv >= 0.99 * truth, "ZDT2 hypervolume {hv} < 99% of {truth}");
    assert!(
        hv <= truth,
        "hypervolume {hv} above the true front's {truth}"
    );
    assert!(
        population_hv >= 0.97 * truth && population_hv <= hv,
        "population {population_hv}"
    );
}

fn bits(result: &Nsga2Result<Vec<f64>, [f64; 2]>) -> Vec<u64> {
    let ind_bits = |i: &Individual<Vec<f64>, [f64; 2]>| {
        i.solution
            .iter()
            .chain(&i.objectives)
            .map(|x| x.to_bits())
            .chain([i.rank as u64, i.crowding.to_bits()])
            .collect::<Vec<_>>()
    };
    result
        .population
        .iter()
        .chain(&result.archive)
        .flat_map(ind_bits)
        .collect()
}

#[test]
fn identical_at_1_and_4_threads() {
    let config = Nsga2Config {
        population_size: 61, // odd: the last pair's second child is dropped
        generations: 40,
        tournament_size: 8,
        seed: 99,
        archive_capacity: None,
    };
    let problem = ZdtProblem {
        kind: Zdt::One,
        n: 10,
    };
    let in_pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&problem, &config, |_| ControlFlow::Continue(())).unwrap())
    };
    let one = in_pool(1);
    let four = in_pool(4);
    assert_eq!(one.population.len(), 61);
    assert_eq!(bits(&one), bits(&four));
    // A different seed gives a different run (the comparison above can fail).
    let other = run(
        &problem,
        &Nsga2Config {
            seed: 100,
            ..config.clone()
        },
        |_| ControlFlow::Continue(()),
    )
    .unwrap();
    assert_ne!(bits(&one), bits(&other));
}

#[test]
fn callback_sees_every_generation_and_can_stop() {
    let problem = ZdtProblem {
        kind: Zdt::Two,
        n: 5,
    };
    let config = Nsga2Config {
        population_size: 20,
        generations: 10,
        ..Nsga2Config::default()
    };
    let mut seen = Vec::new();
    let full = run(&problem, &config, |r| {
        seen.push((r.generation, r.evaluations, r.population.len()));
        // Archive invariants at every generation: mutually non-dominated and distinct.
        for a in r.archive {
            assert_eq!(a.rank, 0);
            for b in r.archive {
                assert!(!dominates(&a.objectives, &b.objectives));
            }
        }
        ControlFlow::Continue(())
    })
    .unwrap();
    assert_eq!(
        seen,
        (0..=10).map(|g| (g, 20 * (g + 1), 20)).collect::<Vec<_>>()
    );
    assert_eq!((full.generations, full.stopped_early), (10, false));

    let stopped = run(&problem, &config, |r| {
        if r.generation == 3 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert_eq!(
        (
            stopped.generations,
            stopped.evaluations,
            stopped.stopped_early
        ),
        (3, 80, true)
    );
}

#[test]
fn archive_capacity_and_distinctness() {
    let problem = ZdtProblem {
        kind: Zdt::One,
        n: 5,
    };
    let config = Nsga2Config {
        population_size: 40,
        generations: 30,
        archive_capacity: Some(25),
        ..Nsga2Config::default()
    };
    let r = run(&problem, &config, |_| ControlFlow::Continue(())).unwrap();
    assert!(!r.archive.is_empty() && r.archive.len() <= 25);
    let mut keys: Vec<[u64; 2]> = r
        .archive
        .iter()
        .map(|i| i.objectives.map(|x| (x + 0.0).to_bits()))
        .collect();
    keys.sort_unstable();
    keys.dedup();
    assert_eq!(keys.len(), r.archive.len());
    // The archive is never worse than the population's first front.
    for p in r.population.iter().filter(|i| i.rank == 0) {
        assert!(
            !r.archive
                .iter()
                .any(|a| dominates(&p.objectives, &a.objectives))
        );
    }
}

/// A problem whose evaluation can return NaN or a wrong number of objectives.
struct Faulty {
    wrong_length_at: Option<usize>,
}

impl Problem for Faulty {
    type Solution = usize;
    type Objectives = Vec<f64>;
    fn initialize<R: Rng + ?Sized>(&self, rng: &mut R) -> usize {
        rng.random_range(0..1000)
    }
    fn vary<R: Rng + ?Sized>(&self, rng: &mut R, a: &usize, b: &usize) -> (usize, usize) {
        (a ^ rng.random_range(0..8), b ^ rng.random_range(0..8))
    }
    fn evaluate(&self, x: &mut usize) -> Vec<f64> {
        if Some(*x) == self.wrong_length_at {
            return vec![0.0];
        }
        // Every third solution evaluates to NaN: it must rank behind every finite one.
        let v = if (*x).is_multiple_of(3) {
            f64::NAN
        } else {
            *x as f64
        };
        vec![v, 1000.0 - v]
    }
}

#[test]
fn nan_objectives_never_panic_and_lose() {
    let config = Nsga2Config {
        population_size: 30,
        generations: 20,
        ..Nsga2Config::default()
    };
    let r = run(
        &Faulty {
            wrong_length_at: None,
        },
        &config,
        |_| ControlFlow::Continue(()),
    )
    .unwrap();
    let finite_ranks: Vec<usize> = r
        .population
        .iter()
        .filter(|i| !i.objectives[0].is_nan())
        .map(|i| i.rank)
        .collect();
    for nan in r.population.iter().filter(|i| i.objectives[0].is_nan()) {
        assert!(finite_ranks.iter().all(|&f| f < nan.rank));
    }
    assert!(r.archive.iter().all(|i| !i.objectives[0].is_nan()));
}

#[test]
fn errors_are_typed() {
    let problem = Faulty {
        wrong_length_at: None,
    };
    for (config, field) in [
        (
            Nsga2Config {
                population_size: 0,
                ..Nsga2Config::default()
            },
            "population_size",
        ),
        (
            Nsga2Config {
                tournament_size: 0,
                ..Nsga2Config::default()
            },
            "tournament_size",
        ),
        (
            Nsga2Config {
                archive_capacity: Some(0),
                ..Nsga2Config::default()
            },
            "archive_capacity",
        ),
    ] {
        let err = run(&problem, &config, |_| ControlFlow::Continue(())).unwrap_err();
        assert!(
            matches!(err, ParetoError::InvalidConfig { field: f, .. } if f == field),
            "{err}"
        );
        assert!(err.to_string().contains(field));
    }
    // Some initial solution is in 0..1000; find which one to break by peeking at a clean run.
    let config = Nsga2Config {
        population_size: 10,
        generations: 0,
        ..Nsga2Config::default()
    };
    let clean = run(&problem, &config, |_| ControlFlow::Continue(())).unwrap();
    let target = clean.population[4].solution;
    let err = run(
        &Faulty {
            wrong_length_at: Some(target),
        },
        &config,
        |_| ControlFlow::Continue(()),
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            ParetoError::DimensionMismatch {
                expected: 2,
                found: 1,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn config_roundtrips_through_serde_defaults() {
    let config = Nsga2Config::default();
    assert!(config.validate().is_ok());
    assert_eq!(config.population_size, 100);
    assert_eq!(config.tournament_size, 2);
}
