//! The factorisations against faer (an independent implementation), to rounding.

use faer::Mat;
use linalg::{Triangle, pivoted_qr, solve_upper};
use proptest::prelude::*;

fn random_columns(seed: u64, w: usize, m: usize) -> Vec<Vec<f64>> {
    let mut s = seed | 1;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..w)
        .map(|j| (0..m).map(|_| next() * (j + 1) as f64).collect())
        .collect()
}

fn mat(c: &[Vec<f64>]) -> Mat<f64> {
    Mat::from_fn(c[0].len(), c.len(), |i, j| c[j][i])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The triangle is faer's `R` up to the sign of each row.
    #[test]
    fn triangle_is_the_r_of_a_householder_qr(seed in any::<u64>(), w in 1usize..10, extra in 0usize..900) {
        let m = w + extra;
        let cols = random_columns(seed, w, m);
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let mut t = Triangle::new(w);
        t.push_rows(&refs);
        let r = t.finish().to_vec();
        let a = mat(&cols);
        let qr = a.qr();
        let theirs = qr.thin_R();
        for i in 0..w {
            let sign = (r[i * w + i] * theirs[(i, i)]).signum();
            for j in i..w {
                let norm: f64 = cols[j].iter().map(|v| v * v).sum::<f64>().sqrt();
                let d = (r[j * w + i] - sign * theirs[(i, j)]).abs();
                prop_assert!(d <= 1e-12 * norm, "R[{i},{j}]: {} vs {}", r[j * w + i], theirs[(i, j)]);
            }
        }
    }

    /// Least squares from the triangle of `[A b]` is faer's solution.
    #[test]
    fn least_squares_matches_faer(seed in any::<u64>(), n in 1usize..8, extra in 1usize..500) {
        let m = n + extra;
        let mut cols = random_columns(seed, n + 1, m);
        let b = cols.pop().unwrap();
        let mut all = cols.clone();
        all.push(b.clone());
        let refs: Vec<&[f64]> = all.iter().map(Vec::as_slice).collect();
        let mut t = Triangle::new(n + 1);
        t.push_rows(&refs);
        let r = t.finish().to_vec();
        let mut z: Vec<f64> = r[n * (n + 1)..n * (n + 1) + n].to_vec();
        solve_upper(&r, n + 1, n, &mut z);
        let mut rhs = Mat::from_fn(m, 1, |i, _| b[i]);
        use faer::linalg::solvers::SolveLstsqCore;
        mat(&cols).qr().solve_lstsq_in_place_with_conj(faer::Conj::No, rhs.as_mut());
        for j in 0..n {
            prop_assert!((z[j] - rhs[(j, 0)]).abs() <= 1e-10 * (1.0 + rhs[(j, 0)].abs()));
        }
        // |R[n, n]| is the residual norm.
        let resid: f64 = (0..m)
            .map(|i| b[i] - (0..n).map(|j| cols[j][i] * z[j]).sum::<f64>())
            .map(|e| e * e)
            .sum::<f64>()
            .sqrt();
        prop_assert!((r[n * (n + 1) + n].abs() - resid).abs() <= 1e-10 * resid.max(1e-300));
    }

    /// The pivoted QR: A·P = Q·R (so RᵀR = (AP)ᵀ(AP)), a non-increasing diagonal, and the rank
    /// faer's column-pivoted QR gives by the same rule on a rank-deficient matrix.
    #[test]
    fn pivoted_qr_reveals_the_rank(seed in any::<u64>(), w in 2usize..9, dependent in 0usize..3) {
        let m = w + 5;
        let mut cols = random_columns(seed, w, m);
        for d in 0..dependent.min(w - 1) {
            // Column d becomes a mix of the two after it (or of the last one).
            let (a, b) = ((d + 1) % w, (d + 2) % w);
            cols[d] = (0..m).map(|i| 2.0 * cols[a][i] - 0.5 * cols[b][i]).collect();
        }
        let mut a: Vec<f64> = cols.concat();
        let perm = pivoted_qr(&mut a, m, w, None);
        let diag: Vec<f64> = (0..w).map(|j| a[j * m + j].abs()).collect();
        prop_assert!(diag.windows(2).all(|d| d[1] <= d[0] * (1.0 + 1e-12)));
        for p in 0..w {
            for q in 0..w {
                let ata: f64 = (0..m).map(|i| cols[perm[p]][i] * cols[perm[q]][i]).sum();
                let rtr: f64 = (0..=p.min(q)).map(|i| a[p * m + i] * a[q * m + i]).sum();
                prop_assert!((ata - rtr).abs() <= 1e-10 * (1.0 + ata.abs()));
            }
        }
        let rank = |d: &[f64]| d.iter().take_while(|&&x| x > 1e-10 * d[0]).count();
        let theirs = mat(&cols).col_piv_qr();
        let tr = theirs.thin_R();
        let their_diag: Vec<f64> = (0..w).map(|j| tr[(j, j)].abs()).collect();
        prop_assert_eq!(rank(&diag), rank(&their_diag));
    }
}
