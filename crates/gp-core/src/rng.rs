//! Deterministic random streams: one ChaCha8 generator per task, derived from a master seed
//! and the task's position (its *path*), so results never depend on thread scheduling.
//!
//! Operon and most parallel GP engines follow the same scheme: a worker does not share a
//! generator, it asks for the stream of `(seed, generation, slot)`.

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
/// # Examples
/// ```
/// use gp_core::rng::stream;
/// use rand::RngExt;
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
    use rand::RngExt;
    use std::collections::HashSet;

    fn first(seed: u64, path: &[u64]) -> u64 {
        stream(seed, path).random()
    }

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
}
