//! Adaptive embedded Runge–Kutta integration over one sample interval: Dormand–Prince
//! 8(5,3) (the default) and Dormand–Prince 5(4).
//!
//! The input is held constant over each sample (zero-order hold), so the right-hand side is
//! smooth inside an interval and jumps at its ends. Integrating each interval on its own,
//! with the last step shortened to land exactly on the sample time, gives exact sample hits
//! and never steps across an input discontinuity.
//!
//! Methods:
//! * DOP853: Dormand & Prince's 12-stage pair of order 8 with a 5th- and a 3rd-order error
//!   estimate, coefficients and error estimator as published in Hairer, Nørsett & Wanner,
//!   *Solving Ordinary Differential Equations I*, 2nd ed., §II.10 and the authors' DOP853
//!   code description (error estimate combining the 5th- and 3rd-order differences,
//!   step-size control with exponent 1/8, safety factor 0.9, factor limits 1/3–6).
//! * DOPRI5: Dormand & Prince, "A family of embedded Runge–Kutta formulae", J. Comput. Appl.
//!   Math. 6 (1980) 19–26; step-size control as in Hairer, Nørsett & Wanner, §II.4 (error
//!   norm, safety factor 0.9, factor limits 0.2–5).
//!
//! Both share one driver ([`interval`]): exact landing on the sample time, first-same-as-last
//! reuse of `f(y_new)`, rejection of non-finite trials, and the step-size proposal carried
//! from one interval to the next.

use crate::error::{Error, Result};

/// Dimension of every state integrated here: two positions and two velocities.
pub(crate) const N: usize = 4;

/// A state vector.
pub(crate) type Vector = [f64; N];

/// The embedded Runge–Kutta pair used by the adaptive integrator.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Integrator {
    /// Dormand–Prince 8(5,3) (Hairer's DOP853): 12 right-hand sides per step, order 8.
    #[default]
    Dop853,
    /// Dormand–Prince 5(4) (DOPRI5): 6 right-hand sides per step, order 5.
    Dopri5,
}

/// Error tolerances and method of the adaptive integrator.
///
/// A step is accepted when the method's error estimate, measured in the weights
/// `scᵢ = atol + rtol·max(|yᵢ|, |ŷᵢ|)`, is at most 1: for DOPRI5 the weighted RMS of the
/// embedded 4th-order difference; for DOP853 Hairer's combination
/// `err = h·E₅ / sqrt(N·(E₅ + 0.01·E₃))` of the sums of squares `E₅`, `E₃` of the weighted
/// 5th- and 3rd-order differences.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tolerance {
    /// Relative tolerance per step.
    pub rtol: f64,
    /// Absolute tolerance per step (in the units of each state component: m, rad, m/s, rad/s).
    pub atol: f64,
    /// The Runge–Kutta pair (DOP853 when absent from a file).
    #[serde(default)]
    pub integrator: Integrator,
}

impl Default for Tolerance {
    /// DOP853 with `rtol = 1e-11`, `atol = 1e-13`: fine enough that halving both changes the
    /// sampled outputs of the paper's runs by less than 1e-9 relative to each channel's
    /// largest magnitude (tested).
    fn default() -> Self {
        Self {
            rtol: 1e-11,
            atol: 1e-13,
            integrator: Integrator::Dop853,
        }
    }
}

impl Tolerance {
    /// DOPRI5 at `rtol = 1e-11`, `atol = 1e-13`, the loosest tried setting at which this
    /// method meets the 1e-9 halving criterion (`1e-10` missed it by 3×); about four times
    /// the work of the default.
    ///
    /// ```
    /// use crane_model::{Integrator, Tolerance};
    ///
    /// assert_eq!(Tolerance::dopri5().integrator, Integrator::Dopri5);
    /// ```
    pub fn dopri5() -> Self {
        Self {
            rtol: 1e-11,
            atol: 1e-13,
            integrator: Integrator::Dopri5,
        }
    }

    /// Checks that both tolerances are finite and positive.
    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.rtol.is_finite() && self.rtol > 0.0 && self.atol.is_finite() && self.atol > 0.0) {
            return Err(Error::invalid(
                "integrator tolerance",
                format!(
                    "rtol and atol finite and > 0, got rtol = {}, atol = {}",
                    self.rtol, self.atol
                ),
            ));
        }
        Ok(())
    }
}

/// Work counters of an integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps.
    pub rejected: u64,
}

/// Most steps allowed in one sample interval before giving up.
const MAX_STEPS_PER_INTERVAL: u64 = 1_000_000;

/// `y + h Σ cⱼ kⱼ` over the stages named in `terms` (a const table, so the loop unrolls).
#[inline(always)]
fn combine(y: &Vector, k: &[Vector], terms: &[(usize, f64)], h: f64) -> Vector {
    let mut acc = [0.0; N];
    for &(j, c) in terms {
        for i in 0..N {
            acc[i] += c * k[j][i];
        }
    }
    std::array::from_fn(|i| y[i] + h * acc[i])
}

/// One trial step of an embedded pair.
struct Trial {
    /// The propagated (higher-order) solution.
    y: Vector,
    /// The scaled error estimate; the step is accepted when it is at most 1.
    err: f64,
    /// `f(y)` when the error estimate already needed it (DOPRI5's 7th stage).
    f_end: Option<Vector>,
}

/// An embedded Runge–Kutta pair with its step-size rule.
trait Method {
    /// Trial step of size `h` from `y`, where `k1 = f(y)`.
    fn trial<F: FnMut(&Vector) -> Vector>(
        f: &mut F,
        y: &Vector,
        k1: &Vector,
        h: f64,
        tol: &Tolerance,
    ) -> Trial;

    /// Step-size factor for the next step after an error estimate `err` (> 0, finite).
    fn factor(err: f64) -> f64;

    /// Largest step-size factor (used when the error estimate is exactly 0).
    const FAC_MAX: f64;
}

/// The error weight of component `i`: `atol + rtol·max(|yᵢ|, |ŷᵢ|)`.
#[inline(always)]
fn weight(tol: &Tolerance, y: f64, y_new: f64) -> f64 {
    tol.atol + tol.rtol * y.abs().max(y_new.abs())
}

/// Dormand–Prince 5(4).
struct Dopri5;

mod dopri5 {
    //! Butcher tableau of DOPRI5 (Dormand & Prince 1980; Hairer et al., Table II.5.2).
    pub(super) const A: [&[(usize, f64)]; 6] = [
        &[],
        &[(0, 1.0 / 5.0)],
        &[(0, 3.0 / 40.0), (1, 9.0 / 40.0)],
        &[(0, 44.0 / 45.0), (1, -56.0 / 15.0), (2, 32.0 / 9.0)],
        &[
            (0, 19372.0 / 6561.0),
            (1, -25360.0 / 2187.0),
            (2, 64448.0 / 6561.0),
            (3, -212.0 / 729.0),
        ],
        &[
            (0, 9017.0 / 3168.0),
            (1, -355.0 / 33.0),
            (2, 46732.0 / 5247.0),
            (3, 49.0 / 176.0),
            (4, -5103.0 / 18656.0),
        ],
    ];
    /// 5th-order weights.
    pub(super) const B: &[(usize, f64)] = &[
        (0, 35.0 / 384.0),
        (2, 500.0 / 1113.0),
        (3, 125.0 / 192.0),
        (4, -2187.0 / 6784.0),
        (5, 11.0 / 84.0),
    ];
    /// Differences between the 5th- and the embedded 4th-order weights (stage 6 is
    /// `f(y_new)`).
    pub(super) const E: &[(usize, f64)] = &[
        (0, 71.0 / 57600.0),
        (2, -71.0 / 16695.0),
        (3, 71.0 / 1920.0),
        (4, -17253.0 / 339200.0),
        (5, 22.0 / 525.0),
        (6, -1.0 / 40.0),
    ];
}

impl Method for Dopri5 {
    #[inline(always)]
    fn trial<F: FnMut(&Vector) -> Vector>(
        f: &mut F,
        y: &Vector,
        k1: &Vector,
        h: f64,
        tol: &Tolerance,
    ) -> Trial {
        let mut k = [[0.0; N]; 7];
        k[0] = *k1;
        for s in 1..6 {
            k[s] = f(&combine(y, &k, dopri5::A[s], h));
        }
        let y_new = combine(y, &k, dopri5::B, h);
        k[6] = f(&y_new);
        let e = combine(&[0.0; N], &k, dopri5::E, h);
        let mut sum = 0.0;
        for i in 0..N {
            let r = e[i] / weight(tol, y[i], y_new[i]);
            sum += r * r;
        }
        Trial {
            y: y_new,
            err: (sum / N as f64).sqrt(),
            f_end: Some(k[6]),
        }
    }

    #[inline(always)]
    fn factor(err: f64) -> f64 {
        (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
    }

    const FAC_MAX: f64 = 5.0;
}

/// Dormand–Prince 8(5,3).
struct Dop853;

#[allow(clippy::excessive_precision)] // the published 30-digit values, rounded by the compiler
mod dop853 {
    //! Coefficients of DOP853 as published by Hairer, Nørsett & Wanner (*Solving ODEs I*,
    //! §II.10, and the authors' DOP853 documentation). Stage `s` (0-based) is evaluated at
    //! `t + c[s]·h` with `c = [0, c₂, …, c₁₁, 1]`; `c` is implied by the rows of `A` (each row
    //! sums to its node, tested). Only the 12 stages of the step itself are listed (not the
    //! extra stages of the dense output).
    pub(super) const A: [&[(usize, f64)]; 12] = [
        &[],
        &[(0, 5.26001519587677318785587544488e-2)],
        &[
            (0, 1.97250569845378994544595329183e-2),
            (1, 5.91751709536136983633785987549e-2),
        ],
        &[
            (0, 2.95875854768068491816892993775e-2),
            (2, 8.87627564304205475450678981324e-2),
        ],
        &[
            (0, 2.41365134159266685502369798665e-1),
            (2, -8.84549479328286085344864962717e-1),
            (3, 9.24834003261792003115737966543e-1),
        ],
        &[
            (0, 3.7037037037037037037037037037e-2),
            (3, 1.70828608729473871279604482173e-1),
            (4, 1.25467687566822425016691814123e-1),
        ],
        &[
            (0, 3.7109375e-2),
            (3, 1.70252211019544039314978060272e-1),
            (4, 6.02165389804559606850219397283e-2),
            (5, -1.7578125e-2),
        ],
        &[
            (0, 3.70920001185047927108779319836e-2),
            (3, 1.70383925712239993810214054705e-1),
            (4, 1.07262030446373284651809199168e-1),
            (5, -1.53194377486244017527936158236e-2),
            (6, 8.27378916381402288758473766002e-3),
        ],
        &[
            (0, 6.24110958716075717114429577812e-1),
            (3, -3.36089262944694129406857109825e0),
            (4, -8.68219346841726006818189891453e-1),
            (5, 2.75920996994467083049415600797e1),
            (6, 2.01540675504778934086186788979e1),
            (7, -4.34898841810699588477366255144e1),
        ],
        &[
            (0, 4.77662536438264365890433908527e-1),
            (3, -2.48811461997166764192642586468e0),
            (4, -5.90290826836842996371446475743e-1),
            (5, 2.12300514481811942347288949897e1),
            (6, 1.52792336328824235832596922938e1),
            (7, -3.32882109689848629194453265587e1),
            (8, -2.03312017085086261358222928593e-2),
        ],
        &[
            (0, -9.3714243008598732571704021658e-1),
            (3, 5.18637242884406370830023853209e0),
            (4, 1.09143734899672957818500254654e0),
            (5, -8.14978701074692612513997267357e0),
            (6, -1.85200656599969598641566180701e1),
            (7, 2.27394870993505042818970056734e1),
            (8, 2.49360555267965238987089396762e0),
            (9, -3.0467644718982195003823669022e0),
        ],
        &[
            (0, 2.27331014751653820792359768449e0),
            (3, -1.05344954667372501984066689879e1),
            (4, -2.00087205822486249909675718444e0),
            (5, -1.79589318631187989172765950534e1),
            (6, 2.79488845294199600508499808837e1),
            (7, -2.85899827713502369474065508674e0),
            (8, -8.87285693353062954433549289258e0),
            (9, 1.23605671757943030647266201528e1),
            (10, 6.43392746015763530355970484046e-1),
        ],
    ];

    /// 8th-order weights.
    pub(super) const B: &[(usize, f64)] = &[
        (0, 5.42937341165687622380535766363e-2),
        (5, 4.45031289275240888144113950566e0),
        (6, 1.89151789931450038304281599044e0),
        (7, -5.8012039600105847814672114227e0),
        (8, 3.1116436695781989440891606237e-1),
        (9, -1.52160949662516078556178806805e-1),
        (10, 2.01365400804030348374776537501e-1),
        (11, 4.47106157277725905176885569043e-2),
    ];

    /// Weights of the embedded 3rd-order solution (on stages 1, 9 and 12); the 3rd-order
    /// error is `h (B − BHH)·k`.
    pub(super) const BHH: &[(usize, f64)] = &[
        (0, 0.244094488188976377952755905512e0),
        (8, 0.733846688281611857341361741547e0),
        (11, 0.220588235294117647058823529412e-1),
    ];

    /// The 5th-order error: `h ER·k`.
    pub(super) const ER: &[(usize, f64)] = &[
        (0, 0.1312004499419488073250102996e-1),
        (5, -0.1225156446376204440720569753e1),
        (6, -0.4957589496572501915214079952e0),
        (7, 0.1664377182454986536961530415e1),
        (8, -0.3503288487499736816886487290e0),
        (9, 0.3341791187130174790297318841e0),
        (10, 0.8192320648511571246570742613e-1),
        (11, -0.2235530786388629525884427845e-1),
    ];
}

impl Method for Dop853 {
    #[inline(always)]
    fn trial<F: FnMut(&Vector) -> Vector>(
        f: &mut F,
        y: &Vector,
        k1: &Vector,
        h: f64,
        tol: &Tolerance,
    ) -> Trial {
        let mut k = [[0.0; N]; 12];
        k[0] = *k1;
        for s in 1..12 {
            k[s] = f(&combine(y, &k, dop853::A[s], h));
        }
        let zero = [0.0; N];
        let bk = combine(&zero, &k, dop853::B, 1.0);
        let bhh = combine(&zero, &k, dop853::BHH, 1.0);
        let er = combine(&zero, &k, dop853::ER, 1.0);
        let y_new: Vector = std::array::from_fn(|i| y[i] + h * bk[i]);
        let (mut e5, mut e3) = (0.0, 0.0);
        for i in 0..N {
            let w = weight(tol, y[i], y_new[i]);
            let r3 = (bk[i] - bhh[i]) / w;
            let r5 = er[i] / w;
            e3 += r3 * r3;
            e5 += r5 * r5;
        }
        // Hairer's combination: the 5th-order estimate, damped by the 3rd-order one so that
        // the rule behaves like an 8th-order estimate (err ~ h⁸) for small h.
        let mut deno = e5 + 0.01 * e3;
        if deno <= 0.0 {
            deno = 1.0;
        }
        Trial {
            y: y_new,
            err: h.abs() * e5 * (1.0 / (N as f64 * deno)).sqrt(),
            f_end: None,
        }
    }

    #[inline(always)]
    fn factor(err: f64) -> f64 {
        // err^(1/8) by three square roots (cheaper than powf).
        (0.9 / err.sqrt().sqrt().sqrt()).clamp(1.0 / 3.0, 6.0)
    }

    const FAC_MAX: f64 = 6.0;
}

/// Integrates the autonomous system `ẏ = f(y)` from `y` over a time span `span`, landing
/// exactly on its end, with the pair chosen in `tol`. `h` carries the step-size proposal from
/// one interval to the next.
///
/// `t0` is only used to report where a failure happened.
pub(crate) fn interval<F: FnMut(&Vector) -> Vector>(
    f: &mut F,
    y: &mut Vector,
    span: f64,
    h: &mut f64,
    tol: Tolerance,
    t0: f64,
    stats: &mut Stats,
) -> Result<()> {
    match tol.integrator {
        Integrator::Dop853 => drive::<Dop853, F>(f, y, span, h, &tol, t0, stats),
        Integrator::Dopri5 => drive::<Dopri5, F>(f, y, span, h, &tol, t0, stats),
    }
}

fn drive<M: Method, F: FnMut(&Vector) -> Vector>(
    f: &mut F,
    y: &mut Vector,
    span: f64,
    h: &mut f64,
    tol: &Tolerance,
    t0: f64,
    stats: &mut Stats,
) -> Result<()> {
    let mut t = 0.0;
    let mut k1 = f(y);
    let mut steps = 0u64;
    let mut rejected_last = false;
    if !(*h > 0.0 && h.is_finite()) {
        *h = span * 0.1;
    }
    while t < span {
        steps += 1;
        if steps > MAX_STEPS_PER_INTERVAL {
            return Err(Error::Integration {
                t: t0 + t,
                reason: format!("more than {MAX_STEPS_PER_INTERVAL} steps in one sample"),
            });
        }
        let remaining = span - t;
        // Land exactly on the interval end; the shortened last step does not shrink the
        // proposal carried to the next interval.
        let last = *h >= remaining * (1.0 - 1e-12);
        let step = if last { remaining } else { *h };
        let trial = M::trial(f, y, &k1, step, tol);
        let err = trial.err;
        if !err.is_finite() || trial.y.iter().any(|v| !v.is_finite()) {
            // A non-finite trial may just be a too-long step; shrink hard, and fail only once
            // the step is negligible.
            if step < span * 1e-14 {
                return Err(Error::Integration {
                    t: t0 + t,
                    reason: "the state became non-finite".into(),
                });
            }
            *h = step * 0.1;
            stats.rejected += 1;
            rejected_last = true;
            continue;
        }
        let mut factor = if err == 0.0 {
            M::FAC_MAX
        } else {
            M::factor(err)
        };
        if err <= 1.0 {
            // No growth right after a rejection (Hairer et al. §II.4).
            if rejected_last {
                factor = factor.min(1.0);
            }
            *y = trial.y;
            stats.accepted += 1;
            rejected_last = false;
            if last {
                // The next interval has another input, so `f(y)` at the end is not reused:
                // skip it (one right-hand side per sample for DOP853).
                if factor < 1.0 {
                    *h = step * factor;
                }
                break;
            }
            t += step;
            k1 = match trial.f_end {
                Some(k) => k,
                None => f(y),
            }; // first-same-as-last
            *h = step * factor;
        } else {
            stats.rejected += 1;
            rejected_last = true;
            *h = step * factor.min(1.0);
            if *h < span * 1e-14 {
                return Err(Error::Integration {
                    t: t0 + t,
                    reason: format!("step size underflow ({:e} s)", *h),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` fixed steps of the pair `M` over `span` (no error control).
    fn fixed<M: Method, F: FnMut(&Vector) -> Vector>(
        f: &mut F,
        y0: Vector,
        span: f64,
        n: usize,
    ) -> Vector {
        let h = span / n as f64;
        let mut y = y0;
        for _ in 0..n {
            let k1 = f(&y);
            y = M::trial(f, &y, &k1, h, &Tolerance::default()).y;
        }
        y
    }

    /// A nonlinear system with a closed-form solution from `[1, 1, 1, 0]`: `ẏ₀ = −y₀²`
    /// (`y₀ = 1/(1+t)`), `ẏ₁ = y₀·y₁` (`y₁ = 1+t`, coupled to `y₀`) and the harmonic
    /// oscillator `ẏ₂ = ω y₃, ẏ₃ = −ω y₂` (`cos ωt`, `−sin ωt`).
    fn known(y: &Vector) -> Vector {
        [-y[0] * y[0], y[0] * y[1], OMEGA * y[3], -OMEGA * y[2]]
    }

    /// Oscillator frequency of [`known`]: fast enough that fixed steps of 0.2–0.0125 are in
    /// the asymptotic range with errors well above rounding.
    const OMEGA: f64 = 4.0;

    fn known_exact(t: f64) -> Vector {
        [
            1.0 / (1.0 + t),
            1.0 + t,
            (OMEGA * t).cos(),
            -(OMEGA * t).sin(),
        ]
    }

    fn max_error<M: Method>(n: usize) -> f64 {
        let span = 2.0;
        let y = fixed::<M, _>(&mut known, [1.0, 1.0, 1.0, 0.0], span, n);
        let exact = known_exact(span);
        y.iter()
            .zip(exact)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
    }

    #[test]
    fn dop853_is_of_order_eight() {
        // Error ratios between halvings of a fixed step: 2⁸ = 256 in the asymptotic range
        // (steps of 0.2, 0.1, 0.05 over [0, 2]; errors about 9e-8, 3e-10, 1e-12, well above
        // the rounding level; measured ratios 259 and 258).
        let errs: Vec<f64> = [10, 20, 40]
            .iter()
            .map(|&n| max_error::<Dop853>(n))
            .collect();
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                (230.0..285.0).contains(&ratio),
                "ratio {ratio:.1} ({errs:?})"
            );
        }
    }

    #[test]
    fn dopri5_is_of_order_five() {
        // 2⁵ = 32 (steps of 0.05, 0.025, 0.0125; measured ratios 31.7 and 32.1).
        let errs: Vec<f64> = [40, 80, 160]
            .iter()
            .map(|&n| max_error::<Dopri5>(n))
            .collect();
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!((29.0..35.0).contains(&ratio), "ratio {ratio:.1} ({errs:?})");
        }
    }

    #[test]
    fn dop853_tableau_is_consistent() {
        // Nodes: each row of A sums to cᵢ, and the published nodes are
        // (6−√6)/67.5, (6−√6)/45, (6−√6)/30, (6+√6)/30, 1/3, 1/4, 4/13, 127/195, 3/5, 6/7, 1.
        let s6 = 6f64.sqrt();
        let c = [
            0.0,
            (6.0 - s6) / 67.5,
            (6.0 - s6) / 45.0,
            (6.0 - s6) / 30.0,
            (6.0 + s6) / 30.0,
            1.0 / 3.0,
            1.0 / 4.0,
            4.0 / 13.0,
            127.0 / 195.0,
            3.0 / 5.0,
            6.0 / 7.0,
            1.0,
        ];
        for (s, row) in dop853::A.iter().enumerate() {
            let sum: f64 = row.iter().map(|&(_, a)| a).sum();
            assert!((sum - c[s]).abs() < 1e-14, "row {s}: {sum} vs {}", c[s]);
            assert!(row.iter().all(|&(j, _)| j < s), "row {s} is explicit");
        }
        // Quadrature conditions Σ bᵢ cᵢ^(q−1) = 1/q for q = 1..8.
        for q in 1..=8 {
            let sum: f64 = dop853::B.iter().map(|&(i, b)| b * c[i].powi(q - 1)).sum();
            assert!((sum - 1.0 / f64::from(q)).abs() < 1e-14, "q={q}: {sum}");
        }
        // The 3rd-order weights integrate polynomials up to degree 2 exactly, and the 5th-order
        // error weights annihilate them up to degree 4 (both are differences of quadratures).
        for q in 1..=3 {
            let sum: f64 = dop853::BHH.iter().map(|&(i, b)| b * c[i].powi(q - 1)).sum();
            assert!((sum - 1.0 / f64::from(q)).abs() < 1e-14, "bhh q={q}: {sum}");
        }
        for q in 1..=5 {
            let sum: f64 = dop853::ER.iter().map(|&(i, e)| e * c[i].powi(q - 1)).sum();
            assert!(sum.abs() < 1e-13, "er q={q}: {sum}");
        }
    }

    #[test]
    fn harmonic_oscillator_matches_closed_form() {
        // ẍ = -x from (1, 0): x = cos t.
        for tol in [Tolerance::default(), Tolerance::dopri5()] {
            let mut f = |y: &Vector| [y[2], y[3], -y[0], -y[1]];
            let mut y = [1.0, 0.0, 0.0, 1.0];
            let mut h = 0.0;
            let mut stats = Stats::default();
            for k in 0..100 {
                interval(&mut f, &mut y, 0.1, &mut h, tol, k as f64 * 0.1, &mut stats).unwrap();
            }
            let t: f64 = 10.0;
            assert!((y[0] - t.cos()).abs() < 1e-9, "{tol:?}: {}", y[0] - t.cos());
            assert!((y[1] - t.sin()).abs() < 1e-9);
            assert!(stats.accepted >= 100);
        }
    }

    #[test]
    fn non_finite_dynamics_is_an_error() {
        for tol in [Tolerance::default(), Tolerance::dopri5()] {
            let mut f = |_: &Vector| [f64::NAN; N];
            let mut y = [0.0; N];
            let mut h = 0.0;
            let err = interval(&mut f, &mut y, 0.1, &mut h, tol, 0.0, &mut Stats::default());
            assert!(matches!(err, Err(Error::Integration { .. })), "{tol:?}");
        }
    }

    #[test]
    fn bad_tolerances_are_rejected() {
        for (rtol, atol) in [
            (0.0, 1e-9),
            (1e-9, -1.0),
            (f64::NAN, 1e-9),
            (1e-9, f64::INFINITY),
        ] {
            assert!(
                Tolerance {
                    rtol,
                    atol,
                    ..Tolerance::default()
                }
                .validate()
                .is_err()
            );
        }
    }

    #[test]
    fn tolerance_files_without_an_integrator_read_as_dop853() {
        let t: Tolerance = serde_json::from_str(r#"{"rtol": 1e-9, "atol": 1e-12}"#).unwrap();
        assert_eq!(t.integrator, Integrator::Dop853);
        let back: Tolerance =
            serde_json::from_str(&serde_json::to_string(&Tolerance::dopri5()).unwrap()).unwrap();
        assert_eq!(back, Tolerance::dopri5());
    }
}
