//! Accuracy on ill-conditioned least squares against a reference computed in double-double
//! arithmetic (about 106 bits): the triangle's solution must be as close to it as faer's
//! Householder QR, the implementation the workspace used before.
//!
//! The problems are polynomial fits `min ‖A·x − b‖` with monomial columns `tʲ`, `t` in
//! `[1, 2]` (condition numbers of the unit-scaled columns from 1e2 to 9e9 for degrees 2 to
//! 9), each column optionally scaled by `10^(3j)` (badly scaled units), and a target with a
//! residual that does not vanish (so the error grows like `κ²·ε`, the hard case). The reference solves the normal
//! equations `AᵀA·x = Aᵀb` in double-double: with `κ(AᵀA) = κ² ≤ 1e20` and a unit round-off
//! of `2⁻¹⁰⁶ ≈ 1.2e-32` its relative error is at most about `1e-12`, far below the `f64`
//! solvers' errors it is compared with (the inputs are the same `f64` values, exactly).

use faer::Mat;
use faer::linalg::solvers::SolveLstsqCore;
use linalg::{Triangle, pivoted_qr, solve_upper};

/// A double-double number `hi + lo`, `|lo| ≤ ulp(hi)/2` (Dekker 1971; Hida, Li & Bailey 2001).
#[derive(Clone, Copy, Debug)]
struct Dd {
    hi: f64,
    lo: f64,
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

fn quick_two_sum(a: f64, b: f64) -> Dd {
    let s = a + b;
    Dd {
        hi: s,
        lo: b - (s - a),
    }
}

impl Dd {
    fn from(v: f64) -> Dd {
        Dd { hi: v, lo: 0.0 }
    }

    fn add(self, o: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, o.hi);
        let (t, f) = two_sum(self.lo, o.lo);
        let r = quick_two_sum(s, e + t);
        quick_two_sum(r.hi, r.lo + f)
    }

    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }

    fn sub(self, o: Dd) -> Dd {
        self.add(o.neg())
    }

    fn mul(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        // The exact error of the product (a fused multiply–add; only in this reference).
        let e = self.hi.mul_add(o.hi, -p);
        quick_two_sum(p, e + (self.hi * o.lo + self.lo * o.hi))
    }

    fn div(self, o: Dd) -> Dd {
        let q1 = self.hi / o.hi;
        let r = self.sub(o.mul(Dd::from(q1)));
        let q2 = r.hi / o.hi;
        let r = r.sub(o.mul(Dd::from(q2)));
        let q3 = r.hi / o.hi;
        quick_two_sum(q1, q2).add(Dd::from(q3))
    }
}

/// The least-squares solution by the normal equations in double-double, Gaussian
/// elimination with partial pivoting.
#[allow(clippy::needless_range_loop)] // textbook index form, kept obviously correct
fn reference(cols: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = cols.len();
    let dot = |x: &[f64], y: &[f64]| {
        x.iter().zip(y).fold(Dd::from(0.0), |acc, (p, q)| {
            acc.add(Dd::from(*p).mul(Dd::from(*q)))
        })
    };
    let mut g: Vec<Vec<Dd>> = (0..n)
        .map(|i| {
            let mut row: Vec<Dd> = (0..n).map(|j| dot(&cols[i], &cols[j])).collect();
            row.push(dot(&cols[i], b));
            row
        })
        .collect();
    for k in 0..n {
        let piv = (k..n)
            .max_by(|&x, &y| g[x][k].hi.abs().total_cmp(&g[y][k].hi.abs()))
            .expect("a pivot row");
        g.swap(k, piv);
        for i in k + 1..n {
            let f = g[i][k].div(g[k][k]);
            for j in k..=n {
                let t = f.mul(g[k][j]);
                g[i][j] = g[i][j].sub(t);
            }
        }
    }
    let mut x = vec![Dd::from(0.0); n];
    for k in (0..n).rev() {
        let mut s = g[k][n];
        for j in k + 1..n {
            s = s.sub(g[k][j].mul(x[j]));
        }
        x[k] = s.div(g[k][k]);
    }
    x.iter().map(|v| v.hi + v.lo).collect()
}

/// Monomial columns `(10^(3j))·tʲ` (`scaled`) or `tʲ` on `m` points of `[1, 2]`, and a target
/// `sin(4t) + 0.01·cos(37t)` that no polynomial of these degrees fits exactly.
fn problem(m: usize, n: usize, scaled: bool) -> (Vec<Vec<f64>>, Vec<f64>) {
    let t: Vec<f64> = (0..m).map(|i| 1.0 + i as f64 / (m - 1) as f64).collect();
    let cols = (0..n)
        .map(|j| {
            let s = if scaled {
                10f64.powi(3 * j as i32)
            } else {
                1.0
            };
            t.iter().map(|v| s * v.powi(j as i32)).collect()
        })
        .collect();
    let b = t
        .iter()
        .map(|v| (4.0 * v).sin() + 0.01 * (37.0 * v).cos())
        .collect();
    (cols, b)
}

/// The Frobenius condition number `‖A·S‖_F·‖(A·S)⁺‖_F = ‖R‖_F·‖R⁻¹‖_F` of `A` with its
/// columns scaled to unit norm (`S`), which is what decides the accuracy of a Householder
/// QR and of the reference (both insensitive to column scaling, van der Sluis 1969).
fn condition(cols: &[Vec<f64>]) -> f64 {
    let n = cols.len();
    let unit: Vec<Vec<f64>> = cols
        .iter()
        .map(|c| {
            let s = c.iter().map(|v| v * v).sum::<f64>().sqrt();
            c.iter().map(|v| v / s).collect()
        })
        .collect();
    let refs: Vec<&[f64]> = unit.iter().map(Vec::as_slice).collect();
    let mut t = Triangle::new(n);
    t.push_rows(&refs);
    let r = t.finish().to_vec();
    let inv = linalg::invert_upper(&r, n, n);
    let fro = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    fro(&r) * fro(&inv)
}

/// `‖x − want‖ / ‖want‖`.
fn relative_error(x: &[f64], want: &[f64]) -> f64 {
    let d: f64 = x.iter().zip(want).map(|(a, b)| (a - b) * (a - b)).sum();
    let w: f64 = want.iter().map(|v| v * v).sum();
    (d / w).sqrt()
}

/// Ours from the triangle of `[A b]`: back substitution, and the column-pivoted QR of the
/// triangle (what `mggp`'s weights do).
fn ours(cols: &[Vec<f64>], b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = cols.len();
    let w = n + 1;
    let mut refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    refs.push(b);
    let mut t = Triangle::new(w);
    t.push_rows(&refs);
    let r = t.finish().to_vec();
    let mut plain = r[n * w..n * w + n].to_vec();
    solve_upper(&r, w, n, &mut plain);
    let mut small: Vec<f64> = (0..n).flat_map(|c| r[c * w..c * w + n].to_vec()).collect();
    let mut z = r[n * w..n * w + n].to_vec();
    let perm = pivoted_qr(&mut small, n, n, Some(&mut z));
    solve_upper(&small, n, n, &mut z);
    let mut pivoted = vec![0.0; n];
    for (j, &p) in perm.iter().enumerate() {
        pivoted[p] = z[j];
    }
    (plain, pivoted)
}

/// faer's Householder QR and column-pivoted QR least squares.
fn faer(cols: &[Vec<f64>], b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (m, n) = (b.len(), cols.len());
    let a = Mat::<f64>::from_fn(m, n, |i, j| cols[j][i]);
    let solve = |piv: bool| {
        let mut rhs = Mat::<f64>::from_fn(m, 1, |i, _| b[i]);
        if piv {
            a.col_piv_qr()
                .solve_lstsq_in_place_with_conj(faer::Conj::No, rhs.as_mut());
        } else {
            a.qr()
                .solve_lstsq_in_place_with_conj(faer::Conj::No, rhs.as_mut());
        }
        (0..n).map(|j| rhs[(j, 0)]).collect::<Vec<f64>>()
    };
    (solve(false), solve(true))
}

#[test]
fn ill_conditioned_fits_are_as_accurate_as_faer() {
    for scaled in [false, true] {
        for n in [3, 5, 7, 9, 10] {
            let (cols, b) = problem(1000, n, scaled);
            let want = reference(&cols, &b);
            let (plain, pivoted) = ours(&cols, &b);
            let (f_plain, f_pivoted) = faer(&cols, &b);
            let kappa = condition(&cols);
            assert!(
                kappa < 1e10,
                "the reference needs κ² ε₁₀₆ small: κ = {kappa:.1e}"
            );
            let e = [
                relative_error(&plain, &want),
                relative_error(&pivoted, &want),
                relative_error(&f_plain, &want),
                relative_error(&f_pivoted, &want),
            ];
            eprintln!(
                "degree {} scaled {scaled} κ_F {kappa:.1e}: triangle {:.1e}, pivoted {:.1e}; faer qr {:.1e}, \
                 col_piv_qr {:.1e}",
                n - 1,
                e[0],
                e[1],
                e[2],
                e[3]
            );
            // As accurate as faer: within a factor 10 of the less accurate of faer's two
            // solvers (rounding errors of different, equally stable orders of operations; on
            // these problems the solvers' errors spread over a factor of up to 8 between
            // themselves), and far inside the first-order bound κ·ε·(1 + κ·‖r‖/(‖A‖‖x‖)) of a
            // backward-stable solver: below κ·1e-15.
            let faer_worst = e[2].max(e[3]);
            for (name, err) in [("triangle", e[0]), ("pivoted", e[1])] {
                assert!(
                    err <= 10.0 * faer_worst && err <= kappa * 1e-15,
                    "degree {} scaled {scaled}: {name} error {err:.2e}, faer {faer_worst:.2e}",
                    n - 1
                );
            }
        }
    }
}

/// The reference itself is right: on a problem with an exact polynomial solution (zero
/// residual) it recovers the coefficients to double-double accuracy.
#[test]
fn the_reference_recovers_an_exact_polynomial() {
    let (cols, _) = problem(200, 6, false);
    let coef = [0.5, -2.0, 3.0, 0.25, -1.5, 1.0];
    // b computed exactly in double-double, rounded once: the residual is at most ½ ulp per row.
    let b: Vec<f64> = (0..200)
        .map(|i| {
            let v = cols.iter().zip(&coef).fold(Dd::from(0.0), |acc, (c, k)| {
                acc.add(Dd::from(c[i]).mul(Dd::from(*k)))
            });
            v.hi + v.lo
        })
        .collect();
    let x = reference(&cols, &b);
    assert!(relative_error(&x, &coef) < 1e-10, "{x:?}");
}
