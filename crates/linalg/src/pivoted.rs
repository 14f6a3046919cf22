//! Column-pivoted Householder QR of a small dense matrix, and triangular solves.
//!
//! These work on the `w × w` triangles a [`crate::Triangle`] produces (or on a few columns
//! picked from one), never on the tall data: `O(w³)`, plain loops, no dispatch. Every dot
//! product is [`crate::kernels::dot`]'s fixed order, so they give the same bits on every CPU.

use crate::kernels::{dot, reflector, sub_scaled};

/// Column-pivoted Householder QR (Businger & Golub 1965) of the column-major `rows × cols`
/// matrix `a` (`rows` entries per column), in place: `a·P = Q·R`, `R` in `a`'s upper
/// triangle (the reflectors' tails are left below it), `Qᵀ` applied to `rhs` when given
/// (`rows` entries). Returns the permutation: column `j` of `a·P` is column `perm[j]` of the
/// input.
///
/// At step `j` the column of largest norm over rows `j..` among columns `j..` (recomputed,
/// not downdated: exact for the small sizes this is for; ties to the lower index) becomes
/// column `j`, so `|R[0,0]| ≥ |R[1,1]| ≥ …`: the numerical rank is the number of leading
/// diagonal entries above a tolerance relative to `|R[0,0]|` (Golub & Van Loan, *Matrix
/// Computations*, 4th ed., §5.4.2). Callers pick the tolerance.
///
/// # Panics
/// If `a.len() != rows · cols` or `rhs` has not `rows` entries.
///
/// # Examples
/// ```
/// // Two equal columns and one independent: the rank shows on R's diagonal.
/// let mut a = vec![1.0, 2.0, 3.0, 1.0, 2.0, 3.0, 0.0, 1.0, -1.0];
/// let perm = linalg::pivoted_qr(&mut a, 3, 3, None);
/// assert_eq!(perm.len(), 3);
/// let d: Vec<f64> = (0..3).map(|j| a[j * 3 + j].abs()).collect();
/// assert!(d[0] >= d[1] && d[1] > 1e-8 && d[2] < 1e-14);
/// ```
#[track_caller]
pub fn pivoted_qr(
    a: &mut [f64],
    rows: usize,
    cols: usize,
    mut rhs: Option<&mut [f64]>,
) -> Vec<usize> {
    assert_eq!(a.len(), rows * cols, "pivoted_qr: a is not rows × cols");
    if let Some(b) = &rhs {
        assert_eq!(b.len(), rows, "pivoted_qr: rhs has not `rows` entries");
    }
    let mut perm: Vec<usize> = (0..cols).collect();
    for j in 0..rows.min(cols) {
        let mut best = j;
        let mut best_norm = -1.0;
        for c in j..cols {
            let col = &a[c * rows + j..(c + 1) * rows];
            let norm = dot(col, col);
            if norm > best_norm {
                best = c;
                best_norm = norm;
            }
        }
        if best != j {
            for i in 0..rows {
                a.swap(j * rows + i, best * rows + i);
            }
            perm.swap(j, best);
        }
        let (head, tail) = a.split_at_mut((j + 1) * rows);
        let x0 = head[j * rows + j];
        let v = &mut head[j * rows + j + 1..(j + 1) * rows];
        let Some((alpha, tau)) = reflector(x0, v) else {
            continue;
        };
        head[j * rows + j] = alpha;
        let v = &head[j * rows + j + 1..(j + 1) * rows];
        for c in 0..cols - j - 1 {
            let col = &mut tail[c * rows + j..(c + 1) * rows];
            let (first, rest) = col.split_at_mut(1);
            let s = tau * (first[0] + dot(v, rest));
            first[0] -= s;
            sub_scaled(rest, s, v);
        }
        if let Some(b) = rhs.as_deref_mut() {
            let (first, rest) = b[j..].split_at_mut(1);
            let s = tau * (first[0] + dot(v, rest));
            first[0] -= s;
            sub_scaled(rest, s, v);
        }
    }
    perm
}

/// Solves `R·x = z` in place for the leading `n × n` block of the upper-triangular `r`
/// (column-major, `ld` entries per column): back substitution, each row's sum over the
/// columns after it in increasing order.
///
/// # Panics
/// If `z` has fewer than `n` entries or `r` is too short for `n` columns of `ld`.
///
/// # Examples
/// ```
/// // [2 1; 0 4]·x = [4, 8] gives x = [1, 2].
/// let r = [2.0, 0.0, 1.0, 4.0];
/// let mut z = [4.0, 8.0];
/// linalg::solve_upper(&r, 2, 2, &mut z);
/// assert_eq!(z, [1.0, 2.0]);
/// ```
#[track_caller]
pub fn solve_upper(r: &[f64], ld: usize, n: usize, z: &mut [f64]) {
    assert!(z.len() >= n, "solve_upper: z has fewer than n entries");
    assert!(
        n == 0 || r.len() >= (n - 1) * ld + n,
        "solve_upper: r is too short"
    );
    for i in (0..n).rev() {
        let mut acc = z[i];
        for c in i + 1..n {
            acc -= r[c * ld + i] * z[c];
        }
        z[i] = acc / r[i * ld + i];
    }
}

/// The inverse of the leading `n × n` block of the upper-triangular `r` (column-major, `ld`
/// entries per column), column-major `n × n` and upper triangular: column `j` solves
/// `R·x = eⱼ` by [`solve_upper`].
///
/// # Panics
/// As [`solve_upper`].
///
/// # Examples
/// ```
/// let r = [2.0, 0.0, 1.0, 4.0];
/// let x = linalg::invert_upper(&r, 2, 2);
/// assert_eq!(x, [0.5, 0.0, -0.125, 0.25]);
/// ```
#[track_caller]
pub fn invert_upper(r: &[f64], ld: usize, n: usize) -> Vec<f64> {
    let mut x = vec![0.0; n * n];
    for j in 0..n {
        let col = &mut x[j * n..(j + 1) * n];
        col[j] = 1.0;
        // Rows below j stay zero: solve the leading (j+1)×(j+1) block only.
        solve_upper(r, ld, j + 1, &mut col[..=j]);
    }
    x
}
