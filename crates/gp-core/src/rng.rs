//! Deterministic random streams: one ChaCha8 generator per task, derived from a master seed
//! and the task's position (its *path*), so results never depend on thread scheduling.
//!
//! Operon and most parallel GP engines follow the same scheme: a worker does not share a
//! generator, it asks for the stream of `(seed, generation, slot)`.
//!
//! [`stream`] is the workspace's one derivation, defined in the `rng-streams` crate (so crates
//! that know nothing of trees, such as `pareto` and `crane-model`, use the same one) and
//! re-exported here; its algorithm, tests and pinned outputs live there.
//!
//! # Examples
//! ```
//! use gp_core::rng::stream;
//! use rand::RngExt;
//! let a: u64 = stream(42, &[3, 7]).random();
//! let b: u64 = stream(42, &[3, 7]).random();
//! let c: u64 = stream(42, &[3, 8]).random();
//! assert_eq!(a, b);
//! assert_ne!(a, c);
//! assert_eq!(a, rng_streams::stream(42, &[3, 7]).random::<u64>());
//! ```

pub use rng_streams::stream;
