//! # pareto
//!
//! NSGA-II multi-objective optimisation (Deb, Pratap, Agarwal, Meyarivan 2002, "A fast and
//! elitist multiobjective genetic algorithm: NSGA-II", IEEE TEC 6(2)) as a reusable crate:
//! non-dominated sorting, crowding distance, selection, indicators and a generic driver.
//!
//! Objectives are **minimised**. Every function takes the caller's storage as `&[O]` with
//! `O: AsRef<[f64]>`, so rows may be `[f64; M]`, `Vec<f64>` or any slice-like type; all vectors of
//! one call must have the same length M ≥ 0 ([`check_dimensions`] checks user data).
//!
//! - [`mod@dominance`]: the dominance relation; NaN vectors rank behind every NaN-free vector.
//! - [`sort`]: non-dominated sorting — O(N log N) sweep for M ≤ 2, ENS-BS for M ≥ 3, Deb's fast
//!   sort as a reference — chosen automatically by [`non_dominated_sort`].
//! - [`crowding`]: crowding distance with documented edge cases.
//! - [`selection`]: [`Ranking`], crowded comparison, environmental selection, crowded
//!   tournaments.
//! - [`indicators`]: Pareto front, exact 2-D hypervolume, knee point.
//! - [`nsga2`]: a generic NSGA-II driver over a user [`Problem`], parallel and deterministic.
//!
//! ```
//! use pareto::{environmental_selection, non_dominated_sort, rank_and_crowding};
//! let objs = vec![[1.0, 5.0], [2.0, 3.0], [4.0, 1.0], [3.0, 4.0], [5.0, 5.0]];
//! assert_eq!(non_dominated_sort(&objs), vec![vec![0, 1, 2], vec![3], vec![4]]);
//! let ranking = rank_and_crowding(&objs);
//! assert_eq!(ranking.rank, vec![0, 0, 0, 1, 2]);
//! assert_eq!(environmental_selection(&objs, 4), vec![0, 1, 2, 3]);
//! ```
#![deny(missing_docs)]

pub mod crowding;
pub mod dominance;
pub mod error;
pub mod indicators;
pub mod nsga2;
pub mod selection;
pub mod sort;

pub use crowding::{crowding_distance, crowding_distance_into};
pub use dominance::{Dominance, check_dimensions, dominance, dominates, has_nan};
pub use error::ParetoError;
pub use indicators::{hypervolume_2d, knee_point_2d, pareto_front};
pub use nsga2::{GenerationReport, Individual, Nsga2Config, Nsga2Result, Problem, run};
pub use selection::{
    Ranking, crowded_tournament, environmental_selection, rank_and_crowding, ranking_from_ranks,
};
pub use sort::{
    SortAlgorithm, front_ranks, front_ranks_with, fronts_from_ranks, non_dominated_sort,
    non_dominated_sort_with,
};

/// Compiles and runs the README's example as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
