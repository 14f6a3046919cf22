use super::*;

/// A tall `m × n` Jacobian and residual of a fixed pseudo-random stream, some columns
/// nearly dependent (as genes of one model often are).
fn tall(m: usize, n: usize) -> Workspace {
    let mut ws = Workspace::new(m, n);
    let mut s = 7u64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for j in 0..n {
        for i in 0..m {
            ws.jac[j * m + i] = if j == 1 {
                ws.jac[i] + 1e-6 * next()
            } else {
                next() * (j + 1) as f64
            };
        }
    }
    for v in &mut ws.r {
        *v = next();
    }
    ws
}

/// The blocked factorisation against brute force: `RᵀR = JᵀJ`, `g = Jᵀr` and
/// `Rᵀ(Qᵀr) = Jᵀr`, to rounding.
#[test]
fn blocked_factorisation_agrees_with_the_normal_equations() {
    let (m, n) = (4 * BLOCK_ROWS + 123, 6);
    assert!(tall_blocks(m, n).is_some());
    let mut ws = tall(m, n);
    let (jac, r) = (ws.jac.clone(), ws.r.clone());
    ws.factor_jacobian();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    for a in 0..n {
        let ja = &jac[a * m..(a + 1) * m];
        let jtr = dot(ja, &r);
        assert!(
            (ws.g[a] - jtr).abs() <= 1e-9 * jtr.abs().max(1.0),
            "{a}: {} {jtr}",
            ws.g[a]
        );
        assert!((ws.col_norm[a] - dot(ja, ja).sqrt()).abs() <= 1e-12 * ws.col_norm[a]);
        for b in 0..n {
            let jtj = dot(ja, &jac[b * m..(b + 1) * m]);
            let w = n + 1;
            let rtr: f64 = (0..=a.min(b))
                .map(|i| ws.rfac[a * w + i] * ws.rfac[b * w + i])
                .sum();
            assert!(
                (rtr - jtj).abs() <= 1e-10 * jtj.abs().max(1.0),
                "{a},{b}: {rtr} {jtj}"
            );
        }
    }
    // ‖Qᵀr‖ ≤ ‖r‖: the projection of r on J's columns.
    let qtr = &ws.rfac[n * (n + 1)..n * (n + 1) + n];
    assert!(dot(qtr, qtr) <= dot(&r, &r));
}

/// The Gauss–Newton step from the blocked factors solves the linear least-squares problem
/// as the whole QR does.
#[test]
fn blocked_and_whole_factorisations_give_the_same_step() {
    let (m, n) = (4 * BLOCK_ROWS + 5, 4);
    let mut blocked = tall(m, n);
    blocked.factor_jacobian();
    assert!(blocked.solve_step(1e-3));
    let mut whole = tall(m, n);
    whole.factor_jacobian_by(None);
    whole.diag.copy_from_slice(&blocked.diag);
    assert!(whole.solve_step(1e-3));
    for (a, b) in blocked.h.iter().zip(&whole.h) {
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-12), "{a} vs {b}");
    }
    assert!(
        (blocked.predicted_reduction(1e-3) - whole.predicted_reduction(1e-3)).abs()
            <= 1e-9 * whole.predicted_reduction(1e-3)
    );
}

/// The factors, the gradient and the damped step are the same bits at every SIMD level,
/// for the blocked (parallel) factorisation and the whole one, at 1 and 3 threads.
#[test]
fn factors_and_steps_are_the_same_bits_at_every_level() {
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    let run = |level: linalg::SimdLevel, m: usize, blocked: bool| {
        let mut ws = linalg::with_simd_level(level, || tall(m, 6));
        ws.factor_jacobian_by(blocked.then(|| tall_blocks(m, 6).expect("tall")));
        for (d, c) in ws.diag.iter_mut().zip(&ws.col_norm) {
            *d = c * c;
        }
        assert!(ws.solve_step(0.25));
        [bits(&ws.rfac), bits(&ws.g), bits(&ws.h)]
    };
    for (m, blocked) in [(300, false), (4 * BLOCK_ROWS + 77, true)] {
        let want = run(linalg::SimdLevel::Baseline, m, blocked);
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for level in linalg::SimdLevel::supported() {
                assert!(
                    pool.install(|| run(level, m, blocked)) == want,
                    "m = {m}, {level}, {threads} threads"
                );
            }
        }
    }
}

/// The damped step solves `(JᵀJ + λD)·h = −Jᵀr` (Gaussian elimination on the normal
/// equations as the independent reference, fine for this well-conditioned Jacobian).
#[test]
#[allow(clippy::needless_range_loop)] // textbook index form, kept obviously correct
fn the_damped_step_solves_the_normal_equations() {
    let (m, n) = (300, 5);
    let mut ws = tall(m, n);
    for j in 0..m {
        ws.jac[m + j] = ws.jac[j] + 0.3 * ws.jac[2 * m + j]; // no near-dependence
    }
    ws.factor_jacobian();
    for (d, c) in ws.diag.iter_mut().zip(&ws.col_norm) {
        *d = c * c;
    }
    let lambda = 0.7;
    assert!(ws.solve_step(lambda));
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let col = |j: usize| &ws.jac[j * m..(j + 1) * m];
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut row: Vec<f64> = (0..n).map(|j| dot(col(i), col(j))).collect();
            row[i] += lambda * ws.diag[i];
            row.push(-dot(col(i), &ws.r));
            row
        })
        .collect();
    for k in 0..n {
        for i in k + 1..n {
            let f = a[i][k] / a[k][k];
            for j in k..=n {
                a[i][j] -= f * a[k][j];
            }
        }
    }
    let mut h = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[k][j] * h[j]).sum();
        h[k] = (a[k][n] - s) / a[k][k];
    }
    for (ours, want) in ws.h.iter().zip(&h) {
        assert!(
            (ours - want).abs() <= 1e-10 * want.abs().max(1e-3),
            "{ours} vs {want}"
        );
    }
    // L(0) − L(h) = ½‖Rh‖² + λ·hᵀDh from the factors equals its definition
    // ½‖r‖² − ½‖r + Jh‖² for the exact damped step.
    let jh_r: Vec<f64> = (0..m)
        .map(|i| ws.r[i] + (0..n).map(|j| ws.jac[j * m + i] * ws.h[j]).sum::<f64>())
        .collect();
    let definition = 0.5 * dot(&ws.r, &ws.r) - 0.5 * dot(&jh_r, &jh_r);
    let factored = ws.predicted_reduction(lambda);
    assert!(
        (factored - definition).abs() <= 1e-9 * factored,
        "{factored} vs {definition}"
    );
}

#[test]
fn only_tall_narrow_jacobians_are_blocked() {
    assert_eq!(tall_blocks(4 * BLOCK_ROWS - 1, 10), None);
    assert_eq!(tall_blocks(4 * BLOCK_ROWS, BLOCK_ROWS / 8), None);
    assert_eq!(tall_blocks(10 * BLOCK_ROWS + 3, 40), Some(10));
}
