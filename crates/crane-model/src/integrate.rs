//! Adaptive Dormand–Prince 5(4) integration over one sample interval.
//!
//! The input is held constant over each sample (zero-order hold), so the right-hand side is
//! smooth inside an interval and jumps at its ends. Integrating each interval on its own,
//! with the last step shortened to land exactly on the sample time, gives exact sample hits
//! and never steps across an input discontinuity.
//!
//! Method: Dormand & Prince, "A family of embedded Runge–Kutta formulae", J. Comput. Appl.
//! Math. 6 (1980) 19–26; step-size control as in Hairer, Nørsett & Wanner, *Solving Ordinary
//! Differential Equations I*, §II.4 (error norm, safety factor 0.9, factor limits 0.2–5).

use crate::error::{Error, Result};

/// Dimension of every state integrated here: two positions and two velocities.
pub(crate) const N: usize = 4;

/// A state vector.
pub(crate) type Vector = [f64; N];

/// Error tolerances of the adaptive integrator.
///
/// A step is accepted when the weighted RMS of the embedded error estimate,
/// `sqrt(mean((eᵢ / (atol + rtol·max(|yᵢ|, |ŷᵢ|)))²))`, is at most 1.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tolerance {
    /// Relative tolerance per step.
    pub rtol: f64,
    /// Absolute tolerance per step (in the units of each state component: m, rad, m/s, rad/s).
    pub atol: f64,
}

impl Default for Tolerance {
    /// `rtol = 1e-11`, `atol = 1e-13`: fine enough that halving both changes the sampled
    /// outputs of the paper's runs by less than 1e-9 relative to each channel's largest
    /// magnitude (tested; `1e-10` was not).
    fn default() -> Self {
        Self {
            rtol: 1e-11,
            atol: 1e-13,
        }
    }
}

impl Tolerance {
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

// Butcher tableau of DOPRI5.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Differences between the 5th- and the embedded 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// Most steps allowed in one sample interval before giving up.
const MAX_STEPS_PER_INTERVAL: u64 = 1_000_000;

#[inline(always)]
fn axpy(y: &Vector, terms: &[(f64, &Vector)], h: f64) -> Vector {
    let mut out = *y;
    for (c, k) in terms {
        for i in 0..N {
            out[i] += h * c * k[i];
        }
    }
    out
}

/// Integrates the autonomous system `ẏ = f(y)` from `y` over a time span `span`, landing
/// exactly on its end. `h` carries the step-size proposal from one interval to the next.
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
    let mut t = 0.0;
    let mut k1 = f(y);
    let mut steps = 0u64;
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
        let k2 = f(&axpy(y, &[(A21, &k1)], step));
        let k3 = f(&axpy(y, &[(A31, &k1), (A32, &k2)], step));
        let k4 = f(&axpy(y, &[(A41, &k1), (A42, &k2), (A43, &k3)], step));
        let k5 = f(&axpy(
            y,
            &[(A51, &k1), (A52, &k2), (A53, &k3), (A54, &k4)],
            step,
        ));
        let k6 = f(&axpy(
            y,
            &[(A61, &k1), (A62, &k2), (A63, &k3), (A64, &k4), (A65, &k5)],
            step,
        ));
        let y_new = axpy(
            y,
            &[(B1, &k1), (B3, &k3), (B4, &k4), (B5, &k5), (B6, &k6)],
            step,
        );
        let k7 = f(&y_new);
        let mut sum = 0.0;
        for i in 0..N {
            let e = step
                * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let scale = tol.atol + tol.rtol * y[i].abs().max(y_new[i].abs());
            sum += (e / scale) * (e / scale);
        }
        let err = (sum / N as f64).sqrt();
        if !err.is_finite() || y_new.iter().any(|v| !v.is_finite()) {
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
            continue;
        }
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        if err <= 1.0 {
            t = if last { span } else { t + step };
            *y = y_new;
            k1 = k7; // first-same-as-last
            stats.accepted += 1;
            if !last || factor < 1.0 {
                *h = step * factor;
            }
        } else {
            stats.rejected += 1;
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

    #[test]
    fn harmonic_oscillator_matches_closed_form() {
        // ẍ = -x from (1, 0): x = cos t.
        let mut f = |y: &Vector| [y[2], y[3], -y[0], -y[1]];
        let mut y = [1.0, 0.0, 0.0, 1.0];
        let mut h = 0.0;
        let mut stats = Stats::default();
        for k in 0..100 {
            interval(
                &mut f,
                &mut y,
                0.1,
                &mut h,
                Tolerance::default(),
                k as f64 * 0.1,
                &mut stats,
            )
            .unwrap();
        }
        let t: f64 = 10.0;
        assert!((y[0] - t.cos()).abs() < 1e-9, "{}", y[0] - t.cos());
        assert!((y[1] - t.sin()).abs() < 1e-9);
        assert!(stats.accepted >= 100);
    }

    #[test]
    fn non_finite_dynamics_is_an_error() {
        let mut f = |_: &Vector| [f64::NAN; N];
        let mut y = [0.0; N];
        let mut h = 0.0;
        let err = interval(
            &mut f,
            &mut y,
            0.1,
            &mut h,
            Tolerance::default(),
            0.0,
            &mut Stats::default(),
        );
        assert!(matches!(err, Err(Error::Integration { .. })));
    }

    #[test]
    fn bad_tolerances_are_rejected() {
        for (rtol, atol) in [
            (0.0, 1e-9),
            (1e-9, -1.0),
            (f64::NAN, 1e-9),
            (1e-9, f64::INFINITY),
        ] {
            assert!(Tolerance { rtol, atol }.validate().is_err());
        }
    }
}
