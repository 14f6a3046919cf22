//! # linalg
//!
//! Dense least-squares kernels whose results are the same bits on every CPU.
//!
//! General-purpose linear-algebra libraries pick their kernels at run time (faer through
//! pulp: scalar, AVX2 or AVX-512) and block and sum differently at each level, so a
//! least-squares solution differs in its last bits between machines, and iterative methods
//! (Levenberg–Marquardt, an evolution selecting by those numbers) carry the difference into
//! different results. Here every operation has one fixed order, documented with it:
//!
//! - [`Triangle`]: the `R` factor of a Householder QR of a tall matrix, accumulated from its
//!   rows in `O(w²)` memory (groups of [`GROUP_ROWS`] rows merged by reflections of the
//!   stacked `[R; B]`), triangles of row ranges merged in a fixed order. With the
//!   right-hand side as the last column it solves least squares without keeping the matrix.
//! - [`pivoted_qr`]: column-pivoted Householder QR of a small dense matrix (rank decisions on
//!   a triangle's columns), [`solve_upper`], [`invert_upper`].
//! - [`dot`]: the dot product every kernel uses, eight partial sums in a fixed order.
//!
//! The row kernels are vectorised with run-time dispatch ([`SimdLevel`]: SSE2, AVX2,
//! AVX-512), but only in a way that keeps the per-lane order of operations: the eight partial
//! sums are the same at every width, no fused multiply–add. [`with_simd_level`] forces a
//! level (tests compare every level bit for bit, `tests/it/levels.rs`).
//!
//! ```
//! use linalg::Triangle;
//! // y = 2 + 3x, least squares from the triangle of [1 x y].
//! let x: Vec<f64> = (0..1000).map(|i| i as f64 / 100.0).collect();
//! let y: Vec<f64> = x.iter().map(|v| 2.0 + 3.0 * v).collect();
//! let ones = vec![1.0; x.len()];
//! let mut t = Triangle::new(3);
//! t.push_rows(&[&ones, &x, &y]);
//! let r = t.finish();
//! let mut z = [r[6], r[7]];
//! linalg::solve_upper(r, 3, 2, &mut z);
//! assert!((z[0] - 2.0).abs() < 1e-12 && (z[1] - 3.0).abs() < 1e-12);
//! assert!(r[8].abs() < 1e-10); // the residual norm
//! ```
#![deny(missing_docs)]

mod kernels;
mod pivoted;
mod simd;
mod triangle;

pub use kernels::LANES;
pub use pivoted::{invert_upper, pivoted_qr, solve_upper};
pub use simd::{SIMD_ENV, SimdLevel, simd_level, with_simd_level};
pub use triangle::{GROUP_ROWS, Triangle};

/// `Σ aᵢ·bᵢ` with [`LANES`] partial sums in a fixed order: element `i` of the first
/// `8·⌊n/8⌋` goes to sum `i mod 8`, the remaining ones to sums `0, 1, …`, and the sums are
/// added as `((s0 + s4) + (s2 + s6)) + ((s1 + s5) + (s3 + s7))`; no fused multiply–add.
/// Compiled for the baseline target (not dispatched): the same bits on every CPU.
///
/// # Panics
/// If the slices differ in length.
///
/// # Examples
/// ```
/// assert_eq!(linalg::dot(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]), 32.0);
/// ```
#[track_caller]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    kernels::dot(a, b)
}
