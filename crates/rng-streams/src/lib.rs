//! # rng-streams
//!
//! Deterministic random streams: one ChaCha8 generator per task, derived from a master seed
//! and the task's position (its *path*), so results never depend on thread scheduling.
//!
//! Operon and most parallel GP engines follow the same scheme: a worker does not share a
//! generator, it asks for the stream of `(seed, generation, slot)`. This crate is the one
//! derivation of such streams in the workspace: `gp-core` re-exports it as
//! `gp_core::rng::stream`, `pareto`'s NSGA-II driver draws its task streams from it, and
//! `crane-model`'s experiment plans and `mggp`'s start subsampling use it too.
//!
//! ```
//! use rand::RngExt;
//! use rng_streams::stream;
//! // Slot 3 of generation 7 gets the same numbers whichever thread asks, and when.
//! let a: f64 = stream(42, &[7, 3]).random();
//! let b: f64 = stream(42, &[7, 3]).random();
//! assert_eq!(a.to_bits(), b.to_bits());
//! ```
#![deny(missing_docs)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The 64-bit golden-ratio increment of SplitMix64.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 output function (Steele, Lea & Flood 2014, "Fast splittable pseudorandom
/// number generators"; the variant of Vigna's `splitmix64.c`): a bijective avalanche mixer.
const fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A ChaCha8 stream derived deterministically from a master seed and a task path (e.g.
/// `&[generation, slot]`); independent of thread scheduling.
///
/// The path is folded into a 64-bit key with SplitMix64 mixing (each element, and the path's
/// length, so `[]`, `[0]` and `[0, 0]` differ), and the key seeds a SplitMix64 sequence whose
/// first four outputs form ChaCha8's 256-bit seed.
///
/// Different paths give different keys with probability `1 − 2⁻⁶⁴` per pair (the mixer is a
/// bijection, the fold is not); the streams themselves are ChaCha8's, so their quality is
/// ChaCha8's.
///
/// # Examples
/// ```
/// use rand::RngExt;
/// use rng_streams::stream;
/// let a: u64 = stream(42, &[3, 7]).random();
/// let b: u64 = stream(42, &[3, 7]).random();
/// let c: u64 = stream(42, &[3, 8]).random();
/// assert_eq!(a, b);
/// assert_ne!(a, c);
/// ```
pub fn stream(seed: u64, path: &[u64]) -> ChaCha8Rng {
    let mut key = mix(seed.wrapping_add(GOLDEN));
    for &p in path {
        key = mix(key.wrapping_add(GOLDEN) ^ mix(p.wrapping_add(GOLDEN.rotate_left(17))));
    }
    key = mix(key ^ (path.len() as u64).wrapping_mul(GOLDEN));
    let mut state = key;
    let mut bytes = [0u8; 32];
    for chunk in bytes.chunks_exact_mut(8) {
        state = state.wrapping_add(GOLDEN);
        chunk.copy_from_slice(&mix(state).to_le_bytes());
    }
    ChaCha8Rng::from_seed(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::RngExt;
    use std::collections::HashSet;

    fn first(seed: u64, path: &[u64]) -> u64 {
        stream(seed, path).random()
    }

    /// The first outputs of a few streams, recorded when the derivation moved here from
    /// `gp_core::rng` (where mggp's engine has used it since its start): a change to the
    /// derivation would change every evolution run, so it must be deliberate.
    #[test]
    fn derivation_is_pinned() {
        let got = [first(0, &[]), first(1, &[0]), first(42, &[3, 7])];
        assert_eq!(got, PINNED);
    }
    const PINNED: [u64; 3] = [
        8_927_801_352_111_325_387,
        28_930_158_850_373_075,
        15_108_274_551_942_822_784,
    ];

    #[test]
    fn same_inputs_same_stream() {
        let mut a = stream(7, &[1, 2, 3]);
        let mut b = stream(7, &[1, 2, 3]);
        for _ in 0..100 {
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
    }

    #[test]
    fn nearby_paths_and_seeds_give_distinct_streams() {
        let mut seen = HashSet::new();
        for seed in 0..8 {
            assert!(seen.insert(first(seed, &[])));
            for g in 0..16 {
                assert!(seen.insert(first(seed, &[g])));
                for s in 0..16 {
                    assert!(seen.insert(first(seed, &[g, s])));
                }
            }
        }
        // Order and length matter.
        assert_ne!(first(1, &[2, 3]), first(1, &[3, 2]));
        assert_ne!(first(1, &[0]), first(1, &[0, 0]));
    }

    #[test]
    fn streams_look_uniform() {
        // Mean of 10 000 uniforms from each of a few streams: within 5 standard errors of 0.5.
        for g in 0..4 {
            let mut r = stream(99, &[g, 0]);
            let n = 10_000;
            let mean = (0..n).map(|_| r.random::<f64>()).sum::<f64>() / f64::from(n);
            let se = (1.0 / 12.0 / f64::from(n)).sqrt();
            assert!((mean - 0.5).abs() < 5.0 * se, "stream {g} mean {mean}");
        }
    }

    /// The first four outputs of a stream: a 2⁻²⁵⁶-chance collision, so equal means same key.
    fn head(seed: u64, path: &[u64]) -> [u64; 4] {
        let mut r = stream(seed, path);
        [r.random(), r.random(), r.random(), r.random()]
    }

    proptest! {
        #[test]
        fn same_path_same_stream(seed in any::<u64>(), path in prop::collection::vec(any::<u64>(), 0..6)) {
            let mut a = stream(seed, &path);
            let mut b = stream(seed, &path);
            for _ in 0..32 {
                prop_assert_eq!(a.random::<u64>(), b.random::<u64>());
            }
        }

        #[test]
        fn different_paths_differ(
            seed in any::<u64>(),
            a in prop::collection::vec(any::<u64>(), 0..6),
            b in prop::collection::vec(any::<u64>(), 0..6),
        ) {
            prop_assume!(a != b);
            prop_assert_ne!(head(seed, &a), head(seed, &b));
        }

        #[test]
        fn different_seeds_differ(s in any::<u64>(), t in any::<u64>(), path in prop::collection::vec(any::<u64>(), 0..4)) {
            prop_assume!(s != t);
            prop_assert_ne!(head(s, &path), head(t, &path));
        }

        /// A path and the same path with zeros appended (or cut) differ: the length is folded
        /// in, so `[x]`, `[x, 0]` and `[x, 0, 0]` are three streams.
        #[test]
        fn path_length_matters(seed in any::<u64>(), path in prop::collection::vec(any::<u64>(), 0..5), extra in 1usize..4) {
            let mut longer = path.clone();
            longer.extend(std::iter::repeat_n(0, extra));
            prop_assert_ne!(head(seed, &path), head(seed, &longer));
        }
    }
}
