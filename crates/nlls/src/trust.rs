//! Moré's (1978) trust-region Levenberg–Marquardt iteration, as in MINPACK's `lmder`.
//!
//! Each outer iteration forms the Jacobian at the current point, factors `J·P = Q·R` with
//! column pivoting and updates the scaling `D` (Marquardt's: the running maximum of the
//! column norms, or `I`). Each inner iteration asks [`lmpar`](crate::lmpar::lmpar) for the
//! damping λ whose step `p` has `‖D·p‖ ≈ Δ` (or the Gauss–Newton step when it is shorter),
//! evaluates `r(x + p)` and compares the actual relative reduction of `‖r‖²`,
//! `actred = 1 − (‖r(x+p)‖/‖r(x)‖)²`, with the predicted one,
//! `prered = (‖J·p‖² + 2λ‖D·p‖²)/‖r‖²` (Moré 1978, eq. 4.4 and §6): with `ρ = actred/prered`,
//! the radius shrinks (`Δ ← μ·min(Δ, 10‖D·p‖)`, μ ∈ [0.1, 0.5] from a quadratic
//! interpolation of the reduction) when ρ ≤ ¼, and grows to `2‖D·p‖` when ρ ≥ ¾ or λ = 0;
//! the step is taken when ρ ≥ 10⁻⁴. The initial radius is `factor·‖D·x₀‖` (or `factor`
//! when that is 0).
//!
//! Stopping (MINPACK's tests, with the names of [`Tolerances`](crate::Tolerances)):
//! `cost` (ftol) when `|actred| ≤ ftol`, `prered ≤ ftol` and `ρ ≤ 2`; `step` (xtol) when
//! `Δ ≤ xtol·‖D·x‖`; `gradient` (gtol) when the largest cosine between `r` and a column of
//! `J` is at most gtol; the same tests at machine precision (MINPACK's `info` 6–8) also stop
//! it, as converged: no further progress is possible. With
//! [`FiniteDifference::Adaptive`] the first such stop switches to central differences
//! instead (and resets Δ and λ to their initial values): only a stop on a central-difference
//! Jacobian ends the solve.

use crate::fd::FiniteDifference;
use crate::lm::{Damping, Run, Termination, Workspace, half_squared_norm};
use crate::lmpar::{LmparScratch, apply_qt, lmpar, norm2, qrfac};
use crate::{LeastSquaresProblem, LevenbergMarquardt};

/// Buffers of the trust-region iteration, part of [`Workspace`].
pub(crate) struct TrustScratch {
    /// Rows of the factored matrix: `max(m, n)` (zero rows pad `m < n`).
    ld: usize,
    /// `J` (padded), then its pivoted QR factors.
    a: Vec<f64>,
    ipvt: Vec<usize>,
    rdiag: Vec<f64>,
    acnorm: Vec<f64>,
    /// `Qᵀr` (padded residuals, transformed).
    qtr: Vec<f64>,
    /// The step `p` (lmpar's solution, negated).
    step: Vec<f64>,
    sdiag: Vec<f64>,
    wa1: Vec<f64>,
    wa2: Vec<f64>,
    wa3: Vec<f64>,
}

impl TrustScratch {
    pub(crate) fn new(m: usize, n: usize) -> Self {
        let ld = m.max(n);
        Self {
            ld,
            a: vec![0.0; ld * n],
            ipvt: vec![0; n],
            rdiag: vec![0.0; n],
            acnorm: vec![0.0; n],
            qtr: vec![0.0; ld],
            step: vec![0.0; n],
            sdiag: vec![0.0; n],
            wa1: vec![0.0; n],
            wa2: vec![0.0; n],
            wa3: vec![0.0; n],
        }
    }
}

/// Runs the trust-region iteration from `ws.x` (residuals `ws.r`, cost `run.cost`) until a
/// stopping rule; returns which one.
pub(crate) fn run<P>(
    lm: &LevenbergMarquardt,
    problem: &P,
    ws: &mut Workspace,
    run: &mut Run,
    parallel: bool,
) -> Termination
where
    P: LeastSquaresProblem + Sync + ?Sized,
{
    let (m, n) = (ws.m, ws.n);
    let tol = lm.tolerances;
    let eps = f64::EPSILON;
    let adaptive = lm.finite_difference == FiniteDifference::Adaptive;
    let mut kind = match lm.finite_difference {
        FiniteDifference::Central => FiniteDifference::Central,
        _ => FiniteDifference::Forward,
    };
    let mut fnorm = (2.0 * run.cost).sqrt();
    // An exact fit in all but rounding: ‖r‖ ≤ ε^1.5·‖r(x₀)‖ (see ZERO_COST_RELATIVE).
    let zero_cost = tol.absolute_cost.max(ZERO_COST_RELATIVE * run.cost);
    let start_cost = run.cost;
    let mut first = true;
    let mut delta = 0.0;
    let mut xnorm = 0.0;
    let mut par = 0.0;
    // Steps taken so far (MINPACK's `iter − 1`): until the first, Δ ≤ ‖D·p‖ is enforced.
    let mut taken = 0usize;
    // The stall retry: one Jacobian by central differences with steps relative to
    // max(|xⱼ|, ‖x‖∞, 1), once per solve (see below).
    let mut retried = false;
    let mut floor = 0.0;
    loop {
        if run.cost <= zero_cost {
            return Termination::ZeroCost;
        }
        if run.iterations >= lm.max_iterations {
            return Termination::MaxIterations;
        }
        if run.nfev >= lm.max_evaluations {
            return Termination::MaxEvaluations;
        }
        let retry_kind = if floor > 0.0 {
            FiniteDifference::Central
        } else {
            kind
        };
        let (evaluations, by_fd) = ws.evaluate_jacobian(problem, retry_kind, parallel, floor);
        let retry_jacobian = floor > 0.0;
        floor = 0.0;
        run.nfev += evaluations;
        run.fd_evaluations += evaluations;
        run.njev += 1;
        let t = &mut ws.trust;
        let ld = t.ld;
        for j in 0..n {
            t.a[j * ld..j * ld + m].copy_from_slice(&ws.jac[j * m..(j + 1) * m]);
            t.a[j * ld + m..(j + 1) * ld].fill(0.0);
        }
        qrfac(
            &mut t.a,
            ld,
            n,
            &mut t.ipvt,
            &mut t.rdiag,
            &mut t.acnorm,
            &mut t.wa1,
        );
        if first {
            first = false;
            for (d, &c) in ws.diag.iter_mut().zip(&t.acnorm) {
                *d = match lm.damping {
                    Damping::Marquardt if c > 0.0 => c,
                    _ => 1.0,
                };
            }
            xnorm = scaled_norm(&ws.diag, &ws.x, &mut t.wa3);
            delta = initial_radius(lm.step_bound, xnorm);
        }
        t.qtr[..m].copy_from_slice(&ws.r);
        t.qtr[m..].fill(0.0);
        apply_qt(&mut t.a, ld, n, &t.rdiag, &mut t.qtr);
        // The scaled gradient: the largest cosine between r and a column of J.
        let mut gnorm = 0.0f64;
        if fnorm > 0.0 {
            for j in 0..n {
                let l = t.ipvt[j];
                if t.acnorm[l] != 0.0 {
                    let sum: f64 = (0..=j).map(|i| t.a[i + j * ld] * (t.qtr[i] / fnorm)).sum();
                    gnorm = gnorm.max((sum / t.acnorm[l]).abs());
                }
            }
        }
        if gnorm <= tol.gradient || gnorm <= eps {
            if adaptive && kind == FiniteDifference::Forward && by_fd {
                kind = FiniteDifference::Central;
                continue;
            }
            if by_fd && !retried && !retry_jacobian && tiny(&ws.diag, &ws.x) {
                // As for a stalled step below: a tiny parameter's column may be wrong.
                retried = true;
                floor = ws.x.iter().fold(1.0f64, |a, x| a.max(x.abs()));
                continue;
            }
            return Termination::Gradient;
        }
        if lm.damping == Damping::Marquardt {
            for (d, &c) in ws.diag.iter_mut().zip(&t.acnorm) {
                *d = d.max(c);
            }
        }
        // Inner iteration: damped steps from this Jacobian until one is taken.
        loop {
            if run.iterations >= lm.max_iterations {
                return Termination::MaxIterations;
            }
            if run.nfev >= lm.max_evaluations {
                return Termination::MaxEvaluations;
            }
            run.iterations += 1;
            let t = &mut ws.trust;
            par = lmpar(
                &mut t.a,
                ld,
                n,
                &t.ipvt,
                &ws.diag,
                &t.qtr[..n],
                delta,
                par,
                &mut t.step,
                LmparScratch {
                    sdiag: &mut t.sdiag,
                    wa1: &mut t.wa1,
                    wa2: &mut t.wa2,
                },
            );
            for v in &mut t.step {
                *v = -*v;
            }
            let step_ok = par.is_finite() && t.step.iter().all(|v| v.is_finite());
            let mut ratio = 0.0;
            let mut actred = -1.0;
            let mut prered = 0.0;
            let mut accepted = false;
            if step_ok {
                let pnorm = scaled_norm(&ws.diag, &t.step, &mut t.wa3);
                if taken == 0 {
                    delta = delta.min(pnorm);
                }
                for ((xn, &x), &p) in ws.x_new.iter_mut().zip(&ws.x).zip(&t.step) {
                    *xn = x + p;
                }
                problem.residuals(&ws.x_new, &mut ws.r_new);
                run.nfev += 1;
                let fnorm1 = if ws.r_new.iter().all(|v| v.is_finite()) {
                    norm2(&ws.r_new)
                } else {
                    f64::INFINITY
                };
                if 0.1 * fnorm1 < fnorm {
                    actred = 1.0 - (fnorm1 / fnorm).powi(2);
                }
                // ‖J·p‖ = ‖R·Pᵀ·p‖ from the upper triangle (lmpar left it intact).
                for j in 0..n {
                    t.wa3[j] = 0.0;
                    let temp = t.step[t.ipvt[j]];
                    for i in 0..=j {
                        t.wa3[i] += t.a[i + j * ld] * temp;
                    }
                }
                let temp1 = norm2(&t.wa3) / fnorm;
                let temp2 = par.sqrt() * pnorm / fnorm;
                prered = temp1 * temp1 + temp2 * temp2 / 0.5;
                let dirder = -(temp1 * temp1 + temp2 * temp2);
                if prered != 0.0 {
                    ratio = actred / prered;
                }
                if ratio <= 0.25 {
                    let mut mu = if actred >= 0.0 {
                        0.5
                    } else {
                        0.5 * dirder / (dirder + 0.5 * actred)
                    };
                    if 0.1 * fnorm1 >= fnorm || mu < 0.1 || !mu.is_finite() {
                        mu = 0.1;
                    }
                    delta = mu * delta.min(pnorm / 0.1);
                    par /= mu;
                } else if par == 0.0 || ratio >= 0.75 {
                    delta = pnorm / 0.5;
                    par *= 0.5;
                }
                if ratio >= 1e-4 {
                    std::mem::swap(&mut ws.x, &mut ws.x_new);
                    std::mem::swap(&mut ws.r, &mut ws.r_new);
                    fnorm = fnorm1;
                    run.cost = half_squared_norm(&ws.r);
                    xnorm = scaled_norm(&ws.diag, &ws.x, &mut t.wa3);
                    accepted = true;
                    taken += 1;
                }
            } else {
                // A non-finite step (overflow in the factors): shrink and retry.
                delta *= 0.1;
                par = if par.is_finite() { par * 10.0 } else { 0.0 };
            }
            if lm.cost_history {
                run.cost_history.push(run.cost);
            }
            if accepted && run.cost <= zero_cost {
                return Termination::ZeroCost;
            }
            let small_reduction = |tol: f64| actred.abs() <= tol && prered <= tol && ratio <= 2.0;
            let ftol_hit = step_ok && (small_reduction(tol.cost) || small_reduction(eps));
            let xtol_hit = delta <= tol.step * xnorm || delta <= eps * xnorm;
            // Near the solution (see ADAPTIVE_SWITCH): a small relative reduction, a small
            // radius, or a cost already 20 orders below the start (a zero-residual fit
            // converging linearly, where neither of the others gets small).
            let near = step_ok
                && (small_reduction(ADAPTIVE_SWITCH)
                    || delta <= ADAPTIVE_SWITCH * xnorm
                    || run.cost <= 1e-20 * start_cost);
            if adaptive
                && kind == FiniteDifference::Forward
                && by_fd
                && near
                && !(ftol_hit || xtol_hit)
                && accepted
            {
                kind = FiniteDifference::Central;
                delta = initial_radius(lm.step_bound, xnorm);
                par = 0.0;
                break;
            }
            if ftol_hit || xtol_hit {
                if adaptive && kind == FiniteDifference::Forward && by_fd {
                    // Near the solution: continue on central differences, with the
                    // initial radius again (the forward model may have shrunk it).
                    kind = FiniteDifference::Central;
                    delta = initial_radius(lm.step_bound, xnorm);
                    par = 0.0;
                    break;
                }
                if by_fd && !retried && !retry_jacobian && !accepted && tiny(&ws.diag, &ws.x) {
                    // A stalled finite-difference model with a parameter whose scaled size
                    // |Dⱼxⱼ| is below √ε times the largest (Watson's x₀ → 0): rounding in
                    // the terms it is added to swallows its relative step, so its column
                    // is wrong. Retry this point once with
                    // steps relative to max(|xⱼ|, ‖x‖∞, 1) and the initial radius; later
                    // Jacobians use the configured steps again.
                    retried = true;
                    floor = ws.x.iter().fold(1.0f64, |a, x| a.max(x.abs()));
                    delta = initial_radius(lm.step_bound, xnorm);
                    par = 0.0;
                    break;
                }
                return if ftol_hit {
                    Termination::Cost
                } else {
                    Termination::Step
                };
            }
            if delta.is_nan() || delta <= 0.0 {
                return Termination::DampingLimit;
            }
            if accepted {
                break;
            }
        }
    }
}

/// The trust-region iteration also stops with [`Termination::ZeroCost`] when the cost falls
/// to `ε³` times its start (`‖r‖ ≤ ε^1.5·‖r(x₀)‖ ≈ 3e-24·‖r(x₀)‖`, an exact fit for any data
/// of fewer than 24 digits): on zero-residual problems with a singular Jacobian at the
/// solution (Powell's singular function) the iterates converge only linearly and neither
/// the relative step nor the relative reduction ever gets small.
const ZERO_COST_RELATIVE: f64 = f64::EPSILON * f64::EPSILON * f64::EPSILON;

/// [`FiniteDifference::Adaptive`] switches to central differences once the relative
/// reduction of `‖r‖²` (actual and predicted) or the trust radius relative to `‖D·x‖` falls
/// below this (or the cost below 1e-20 of its start): forward differences (relative error ~1e-8) still give steps that make
/// progress there, and the central ones then take the parameters the rest of the way.
const ADAPTIVE_SWITCH: f64 = 1e-6;

/// Whether some parameter's scaled size `|Dⱼxⱼ|` is below `√ε·maxₖ |Dₖxₖ|` (invariant to
/// the parameters' units, since `Dⱼ` scales inversely to `xⱼ`).
fn tiny(diag: &[f64], x: &[f64]) -> bool {
    let largest = diag
        .iter()
        .zip(x)
        .fold(0.0f64, |a, (d, x)| a.max((d * x).abs()));
    diag.iter()
        .zip(x)
        .any(|(d, x)| (d * x).abs() < f64::EPSILON.sqrt() * largest)
}

/// `‖D·v‖`, using `wa` as scratch.
fn scaled_norm(diag: &[f64], v: &[f64], wa: &mut [f64]) -> f64 {
    for ((w, &d), &x) in wa.iter_mut().zip(diag).zip(v) {
        *w = d * x;
    }
    norm2(wa)
}

/// `factor·‖D·x‖`, or `factor` when that is 0 (MINPACK's initial step bound).
fn initial_radius(factor: f64, xnorm: f64) -> f64 {
    let delta = factor * xnorm;
    if delta > 0.0 { delta } else { factor }
}
