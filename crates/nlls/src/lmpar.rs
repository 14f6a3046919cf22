//! The linear algebra of Moré's trust-region step: a column-pivoted Householder QR of the
//! Jacobian (MINPACK's `qrfac`), the damped least-squares solve by Givens rotations
//! (`qrsolv`) and the search for the damping λ whose step has the trust-region length
//! (`lmpar`).
//!
//! All matrices are column-major. `R` is the `n × n` upper triangle of an `ld × n` array
//! (`ld ≥ n`); `P` is the column permutation `ipvt` (`J·P = Q·R`, column `j` of `J·P` is
//! column `ipvt[j]` of `J`).
//!
//! The λ search (Moré 1978, §5–§7): with `D` the scaling diagonal and `Δ` the trust-region
//! radius, find `λ ≥ 0` such that the solution `p(λ)` of
//! `min ‖[J; √λ·D]·p + [r; 0]‖` satisfies `φ(λ) = ‖D·p(λ)‖ − Δ ≈ 0` (to 10 %), or `λ = 0`
//! when the Gauss–Newton step is inside the region (`φ(0) ≤ 0.1·Δ`). Newton's method on
//! `φ`, safeguarded by bounds `parl ≤ λ ≤ paru` that are updated every iteration, with
//! `φ'(λ) = −‖S⁻ᵀ·Pᵀ·Dᵀ·D·p‖² / ‖D·p‖` from the triangular factor `S` of the damped
//! system; at most 10 iterations (MINPACK's limit).

/// `‖v‖₂` without overflow or harmful underflow: the plain sum of squares when it is a
/// normal finite number, otherwise the sum of squares scaled by the largest magnitude.
pub(crate) fn norm2(v: &[f64]) -> f64 {
    let plain: f64 = v.iter().map(|x| x * x).sum();
    if plain.is_finite() && plain > 1e-280 {
        return plain.sqrt();
    }
    let scale = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    let sum: f64 = v.iter().map(|x| (x / scale) * (x / scale)).sum();
    scale * sum.sqrt()
}

/// QR with column pivoting of the `ld × n` matrix `a` in place (Householder, largest
/// remaining column norm first): on return the strict upper triangle of `a` holds `R`
/// without its diagonal (which is in `rdiag`), the lower part with the diagonal the
/// Householder vectors (`a[j, j]` is the vector's first entry, used by
/// [`apply_qt`]); `acnorm` holds the norms of the columns of the original `a`.
/// `wa` is scratch of length `n`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn qrfac(
    a: &mut [f64],
    ld: usize,
    n: usize,
    ipvt: &mut [usize],
    rdiag: &mut [f64],
    acnorm: &mut [f64],
    wa: &mut [f64],
) {
    for j in 0..n {
        let norm = norm2(&a[j * ld..(j + 1) * ld]);
        acnorm[j] = norm;
        rdiag[j] = norm;
        wa[j] = norm;
        ipvt[j] = j;
    }
    let eps = f64::EPSILON;
    for j in 0..ld.min(n) {
        // Bring the column of largest remaining norm to position j.
        let mut kmax = j;
        for k in j..n {
            if rdiag[k] > rdiag[kmax] {
                kmax = k;
            }
        }
        if kmax != j {
            for i in 0..ld {
                a.swap(i + j * ld, i + kmax * ld);
            }
            rdiag[kmax] = rdiag[j];
            wa[kmax] = wa[j];
            ipvt.swap(j, kmax);
        }
        // The Householder reflection that zeroes a[j+1.., j].
        let mut ajnorm = norm2(&a[j + j * ld..(j + 1) * ld]);
        if ajnorm != 0.0 {
            if a[j + j * ld] < 0.0 {
                ajnorm = -ajnorm;
            }
            for v in &mut a[j + j * ld..(j + 1) * ld] {
                *v /= ajnorm;
            }
            a[j + j * ld] += 1.0;
            // Apply it to the remaining columns and update their norms.
            let (left, right) = a.split_at_mut((j + 1) * ld);
            let vj = &left[j + j * ld..(j + 1) * ld];
            let ajj = vj[0];
            for k in j + 1..n {
                let col = &mut right[(k - j - 1) * ld..(k - j) * ld];
                let tail = &mut col[j..];
                let sum: f64 = vj.iter().zip(tail.iter()).map(|(a, b)| a * b).sum();
                let temp = sum / ajj;
                for (c, &v) in tail.iter_mut().zip(vj) {
                    *c -= temp * v;
                }
                if rdiag[k] != 0.0 {
                    let t = col[j] / rdiag[k];
                    rdiag[k] *= (1.0 - t * t).max(0.0).sqrt();
                    if 0.05 * (rdiag[k] / wa[k]).powi(2) <= eps {
                        // Cancellation: recompute the norm instead of downdating it.
                        rdiag[k] = norm2(&col[j + 1..]);
                        wa[k] = rdiag[k];
                    }
                }
            }
        }
        rdiag[j] = -ajnorm;
    }
}

/// `v ← Qᵀ·v` for the Householder vectors left in `a` by [`qrfac`] (length `ld`), then
/// puts `rdiag` on the diagonal of `a`, so `a`'s upper triangle is `R`.
pub(crate) fn apply_qt(a: &mut [f64], ld: usize, n: usize, rdiag: &[f64], v: &mut [f64]) {
    for j in 0..ld.min(n) {
        let col = &a[j * ld..(j + 1) * ld];
        let ajj = col[j];
        if ajj != 0.0 {
            let sum: f64 = col[j..].iter().zip(&v[j..]).map(|(a, b)| a * b).sum();
            let temp = -sum / ajj;
            for (x, &c) in v[j..].iter_mut().zip(&col[j..]) {
                *x += temp * c;
            }
        }
        a[j + j * ld] = rdiag[j];
    }
}

/// Solves `min ‖[R·Pᵀ; D]·x − [qtb; 0]‖` for `x` (MINPACK's `qrsolv`): Givens rotations
/// reduce `[R; Pᵀ·D·P]` to an upper triangular `S` whose diagonal goes to `sdiag` and whose
/// strict upper triangle, transposed, to the strict lower triangle of `r` (the upper
/// triangle and diagonal of `r` are left as they were). A singular `S` gives the
/// least-squares solution with the trailing components zero. `wa` is scratch.
#[allow(clippy::too_many_arguments)]
pub(crate) fn qrsolv(
    r: &mut [f64],
    ld: usize,
    n: usize,
    ipvt: &[usize],
    diag: &[f64],
    qtb: &[f64],
    x: &mut [f64],
    sdiag: &mut [f64],
    wa: &mut [f64],
) {
    for j in 0..n {
        for i in j..n {
            r[i + j * ld] = r[j + i * ld];
        }
        x[j] = r[j + j * ld];
        wa[j] = qtb[j];
    }
    for j in 0..n {
        let l = ipvt[j];
        if diag[l] != 0.0 {
            sdiag[j..n].fill(0.0);
            sdiag[j] = diag[l];
            // The rotations eliminate row j of D, and modify Qᵀb alongside.
            let mut qtbpj = 0.0;
            for k in j..n {
                if sdiag[k] == 0.0 {
                    continue;
                }
                let rkk = r[k + k * ld];
                let (cos, sin) = if rkk.abs() < sdiag[k].abs() {
                    let cotan = rkk / sdiag[k];
                    let sin = 0.5 / (0.25 + 0.25 * cotan * cotan).sqrt();
                    (sin * cotan, sin)
                } else {
                    let tan = sdiag[k] / rkk;
                    let cos = 0.5 / (0.25 + 0.25 * tan * tan).sqrt();
                    (cos, cos * tan)
                };
                r[k + k * ld] = cos * rkk + sin * sdiag[k];
                let temp = cos * wa[k] + sin * qtbpj;
                qtbpj = -sin * wa[k] + cos * qtbpj;
                wa[k] = temp;
                for i in k + 1..n {
                    let rik = r[i + k * ld];
                    let temp = cos * rik + sin * sdiag[i];
                    sdiag[i] = -sin * rik + cos * sdiag[i];
                    r[i + k * ld] = temp;
                }
            }
        }
        sdiag[j] = r[j + j * ld];
        r[j + j * ld] = x[j];
    }
    // Back substitution with S (transposed in the lower triangle), least squares if singular.
    let mut nsing = n;
    for j in 0..n {
        if sdiag[j] == 0.0 && nsing == n {
            nsing = j;
        }
        if nsing < n {
            wa[j] = 0.0;
        }
    }
    for j in (0..nsing).rev() {
        let sum: f64 = (j + 1..nsing).map(|i| r[i + j * ld] * wa[i]).sum();
        wa[j] = (wa[j] - sum) / sdiag[j];
    }
    for j in 0..n {
        x[ipvt[j]] = wa[j];
    }
}

/// Buffers of [`lmpar`].
pub(crate) struct LmparScratch<'a> {
    /// Receives `S`'s diagonal (length n).
    pub sdiag: &'a mut [f64],
    /// Scratch (length n).
    pub wa1: &'a mut [f64],
    /// Scratch (length n).
    pub wa2: &'a mut [f64],
}

/// Moré's λ search (MINPACK's `lmpar`): given `R`, `P`, `D = diag`, `qtb = (Qᵀr)[..n]` and
/// the radius `delta`, returns λ and writes into `x` the step `p` with
/// `(JᵀJ + λDᵀD)·p = Jᵀr` solved in least squares (so the step to take is `−x`), with
/// `‖D·x‖` within 10 % of `delta` or λ = 0 and `‖D·x‖ ≤ 1.1·delta`. `par` is the initial
/// guess (the previous λ). On return the strict lower triangle of `r` holds `Sᵀ` of the
/// last solve.
#[allow(clippy::too_many_arguments)]
pub(crate) fn lmpar(
    r: &mut [f64],
    ld: usize,
    n: usize,
    ipvt: &[usize],
    diag: &[f64],
    qtb: &[f64],
    delta: f64,
    par: f64,
    x: &mut [f64],
    s: LmparScratch<'_>,
) -> f64 {
    let LmparScratch { sdiag, wa1, wa2 } = s;
    let dwarf = f64::MIN_POSITIVE;
    let mut par = par;
    // The Gauss–Newton step (least squares if R is singular).
    let mut nsing = n;
    for j in 0..n {
        wa1[j] = qtb[j];
        if r[j + j * ld] == 0.0 && nsing == n {
            nsing = j;
        }
        if nsing < n {
            wa1[j] = 0.0;
        }
    }
    for j in (0..nsing).rev() {
        wa1[j] /= r[j + j * ld];
        let temp = wa1[j];
        for i in 0..j {
            wa1[i] -= r[i + j * ld] * temp;
        }
    }
    for j in 0..n {
        x[ipvt[j]] = wa1[j];
    }
    for j in 0..n {
        wa2[j] = diag[j] * x[j];
    }
    let mut dxnorm = norm2(&wa2[..n]);
    let mut fp = dxnorm - delta;
    if fp <= 0.1 * delta {
        return 0.0;
    }
    // Lower bound parl from the Newton step at λ = 0 (zero when J is rank deficient).
    let mut parl = 0.0;
    if nsing >= n {
        for j in 0..n {
            let l = ipvt[j];
            wa1[j] = diag[l] * (wa2[l] / dxnorm);
        }
        for j in 0..n {
            let sum: f64 = (0..j).map(|i| r[i + j * ld] * wa1[i]).sum();
            wa1[j] = (wa1[j] - sum) / r[j + j * ld];
        }
        let temp = norm2(&wa1[..n]);
        parl = ((fp / delta) / temp) / temp;
    }
    // Upper bound paru = ‖(JᵀJ)·…‖: the scaled gradient norm over delta.
    for j in 0..n {
        let sum: f64 = (0..=j).map(|i| r[i + j * ld] * qtb[i]).sum();
        wa1[j] = sum / diag[ipvt[j]];
    }
    let gnorm = norm2(&wa1[..n]);
    let mut paru = gnorm / delta;
    if paru == 0.0 {
        paru = dwarf / delta.min(0.1);
    }
    par = par.max(parl).min(paru);
    if par == 0.0 {
        par = gnorm / dxnorm;
    }
    let mut iter = 0;
    loop {
        iter += 1;
        if par == 0.0 {
            par = dwarf.max(0.001 * paru);
        }
        let sq = par.sqrt();
        for j in 0..n {
            wa1[j] = sq * diag[j];
        }
        qrsolv(r, ld, n, ipvt, wa1, qtb, x, sdiag, wa2);
        for j in 0..n {
            wa2[j] = diag[j] * x[j];
        }
        dxnorm = norm2(&wa2[..n]);
        let previous = fp;
        fp = dxnorm - delta;
        if fp.abs() <= 0.1 * delta
            || (parl == 0.0 && fp <= previous && previous < 0.0)
            || iter == 10
            || !fp.is_finite()
        {
            break;
        }
        // Newton correction from φ'(λ).
        for j in 0..n {
            let l = ipvt[j];
            wa1[j] = diag[l] * (wa2[l] / dxnorm);
        }
        for j in 0..n {
            wa1[j] /= sdiag[j];
            let temp = wa1[j];
            for i in j + 1..n {
                wa1[i] -= r[i + j * ld] * temp;
            }
        }
        let temp = norm2(&wa1[..n]);
        let parc = ((fp / delta) / temp) / temp;
        if fp > 0.0 {
            parl = parl.max(par);
        }
        if fp < 0.0 {
            paru = paru.min(par);
        }
        par = parl.max(par + parc);
    }
    par
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `JᵀJ·x` for a column-major m × n matrix.
    fn jtj_times(j: &[f64], m: usize, n: usize, x: &[f64]) -> Vec<f64> {
        let jx: Vec<f64> = (0..m)
            .map(|i| (0..n).map(|k| j[i + k * m] * x[k]).sum())
            .collect();
        (0..n)
            .map(|k| (0..m).map(|i| j[i + k * m] * jx[i]).sum())
            .collect()
    }

    fn sample() -> (Vec<f64>, Vec<f64>, usize, usize) {
        let (m, n) = (6, 3);
        let j: Vec<f64> = (0..m * n)
            .map(|k| ((k * 37 % 11) as f64 - 5.0) / 3.0 + if k % 7 == 0 { 2.0 } else { 0.0 })
            .collect();
        let r: Vec<f64> = (0..m).map(|i| (i as f64 * 1.3).sin()).collect();
        (j, r, m, n)
    }

    /// Factor, then return R (n × n, with its diagonal), ipvt and Qᵀr.
    fn factor(j: &[f64], r: &[f64], m: usize, n: usize) -> (Vec<f64>, Vec<usize>, Vec<f64>) {
        let mut a = j.to_vec();
        let (mut ipvt, mut rdiag, mut acnorm, mut wa) =
            (vec![0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        qrfac(&mut a, m, n, &mut ipvt, &mut rdiag, &mut acnorm, &mut wa);
        let mut qtr = r.to_vec();
        apply_qt(&mut a, m, n, &rdiag, &mut qtr);
        for (k, c) in acnorm.iter().enumerate() {
            let norm = norm2(&j[k * m..(k + 1) * m]);
            assert!((c - norm).abs() <= 1e-14 * norm);
        }
        (a, ipvt, qtr)
    }

    #[test]
    fn pivoted_qr_reproduces_the_matrix() {
        let (j, _, m, n) = sample();
        let (a, ipvt, _) = factor(&j, &vec![0.0; m], m, n);
        // RᵀR = (JP)ᵀ(JP): compare entry by entry.
        for p in 0..n {
            for q in 0..n {
                let rtr: f64 = (0..=p.min(q)).map(|i| a[i + p * m] * a[i + q * m]).sum();
                let jtj: f64 = (0..m)
                    .map(|i| j[i + ipvt[p] * m] * j[i + ipvt[q] * m])
                    .sum();
                assert!((rtr - jtj).abs() <= 1e-12 * jtj.abs().max(1.0), "{p} {q}");
            }
        }
        // Pivoting puts the diagonal in decreasing magnitude order.
        for k in 1..n {
            assert!(a[k + k * m].abs() <= a[(k - 1) + (k - 1) * m].abs() * (1.0 + 1e-12));
        }
    }

    #[test]
    fn damped_solve_satisfies_the_normal_equations() {
        let (j, r, m, n) = sample();
        let (mut a, ipvt, qtr) = factor(&j, &r, m, n);
        let d = [0.5, 2.0, 1.5];
        let lambda: f64 = 0.3;
        let dl: Vec<f64> = d.iter().map(|v| v * lambda.sqrt()).collect();
        let (mut x, mut sdiag, mut wa) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        qrsolv(
            &mut a,
            m,
            n,
            &ipvt,
            &dl,
            &qtr[..n],
            &mut x,
            &mut sdiag,
            &mut wa,
        );
        // (JᵀJ + λDᵀD)·x = Jᵀr.
        let lhs = jtj_times(&j, m, n, &x);
        for k in 0..n {
            let jtr: f64 = (0..m).map(|i| j[i + k * m] * r[i]).sum();
            let value = lhs[k] + lambda * d[k] * d[k] * x[k];
            assert!((value - jtr).abs() <= 1e-12 * jtr.abs().max(1.0), "{k}");
        }
    }

    #[test]
    fn lambda_search_hits_the_radius_or_takes_the_gauss_newton_step() {
        let (j, r, m, n) = sample();
        let d = [1.0, 3.0, 0.2];
        for delta in [1e-3, 0.05, 0.5, 1e3] {
            let (mut a, ipvt, qtr) = factor(&j, &r, m, n);
            let (mut x, mut sdiag, mut wa1, mut wa2) =
                (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let scratch = LmparScratch {
                sdiag: &mut sdiag,
                wa1: &mut wa1,
                wa2: &mut wa2,
            };
            let par = lmpar(
                &mut a,
                m,
                n,
                &ipvt,
                &d,
                &qtr[..n],
                delta,
                0.0,
                &mut x,
                scratch,
            );
            let dx: Vec<f64> = x.iter().zip(&d).map(|(x, d)| x * d).collect();
            let len = norm2(&dx);
            if par == 0.0 {
                assert!(len <= 1.1 * delta, "delta {delta}: {len}");
            } else {
                assert!((len - delta).abs() <= 0.1 * delta, "delta {delta}: {len}");
                // And x solves the damped normal equations for that λ.
                let lhs = jtj_times(&j, m, n, &x);
                for k in 0..n {
                    let jtr: f64 = (0..m).map(|i| j[i + k * m] * r[i]).sum();
                    let value = lhs[k] + par * d[k] * d[k] * x[k];
                    assert!((value - jtr).abs() <= 1e-10 * jtr.abs().max(1.0));
                }
            }
        }
    }

    proptest::proptest! {
        /// The λ search on random problems: the step has the trust-region length (to 10 %)
        /// and solves the damped normal equations for the λ returned, or λ = 0 and the
        /// Gauss–Newton step fits in the region (brute force: the normal equations).
        #[test]
        fn lambda_search_invariants(
            m in 3usize..9,
            n in 1usize..4,
            seed in proptest::collection::vec(-2.0f64..2.0, 48),
            d in proptest::collection::vec(0.1f64..10.0, 4),
            log_delta in -4.0f64..3.0,
        ) {
            let j: Vec<f64> = (0..m * n).map(|k| seed[k % 48] + 0.1 * (k as f64).sin()).collect();
            let r: Vec<f64> = (0..m).map(|i| seed[(i * 7 + 3) % 48]).collect();
            let d = &d[..n];
            let delta = 10f64.powf(log_delta);
            let (mut a, ipvt, qtr) = factor(&j, &r, m, n);
            // Skip (numerically) rank-deficient draws: the bounds there are different.
            let smallest = (0..n).map(|k| a[k + k * m].abs()).fold(f64::INFINITY, f64::min);
            proptest::prop_assume!(smallest > 1e-6);
            let (mut x, mut sdiag, mut wa1, mut wa2) =
                (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let scratch = LmparScratch { sdiag: &mut sdiag, wa1: &mut wa1, wa2: &mut wa2 };
            let par = lmpar(&mut a, m, n, &ipvt, d, &qtr[..n], delta, 0.0, &mut x, scratch);
            let dx: Vec<f64> = x.iter().zip(d).map(|(x, d)| x * d).collect();
            let len = norm2(&dx);
            proptest::prop_assert!(par >= 0.0 && par.is_finite());
            if par == 0.0 {
                proptest::prop_assert!(len <= 1.1 * delta, "λ = 0 but ‖Dx‖ = {} > 1.1·{}", len, delta);
            } else {
                proptest::prop_assert!((len - delta).abs() <= 0.1 * delta, "‖Dx‖ = {} vs Δ = {}", len, delta);
            }
            let lhs = jtj_times(&j, m, n, &x);
            for k in 0..n {
                let jtr: f64 = (0..m).map(|i| j[i + k * m] * r[i]).sum();
                let value = lhs[k] + par * d[k] * d[k] * x[k];
                proptest::prop_assert!((value - jtr).abs() <= 1e-8 * (jtr.abs() + lhs[k].abs() + 1.0));
            }
        }
    }

    #[test]
    fn norm_survives_overflow_and_underflow() {
        assert!((norm2(&[3e200, 4e200]) - 5e200).abs() <= 1e186);
        assert!((norm2(&[3e-200, 4e-200]) - 5e-200).abs() <= 1e-214);
        assert_eq!(norm2(&[0.0, 0.0]).to_bits(), 0.0f64.to_bits());
    }
}
