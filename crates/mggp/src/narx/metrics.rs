//! Accuracy metrics of a predicted series `ŷ` against the measured series `y` (both of length
//! `n`), per run and as mean ± standard deviation over runs.
//!
//! | metric | formula | perfect | source |
//! |---|---|---|---|
//! | [`mse`] | `Σ(y−ŷ)² / n` | 0 | |
//! | [`theil_inequality`] | `sqrt(mean((y−ŷ)²)) / (sqrt(mean(ŷ²)) + sqrt(mean(y²)))` | 0 | the paper's "NMSE", eq. 11 (Theil's U₁) |
//! | [`normalized_mse`] | `mean((y−ŷ)²) / var(y)`, `var(y) = mean((y−ȳ)²)` | 0 | the usual NMSE |
//! | [`r_squared`] | `1 − SSE/SST`, `SSE = Σ(y−ŷ)²`, `SST = Σ(y−ȳ)²` | 1 | eq. 12 |
//! | [`fit_percent`] | `100·(1 − ‖y−ŷ‖₂ / ‖y−ȳ‖₂)` | 100 | MATLAB `compare` |
//!
//! The paper calls Theil's inequality coefficient "NMSE"; it lies in `[0, 1]` and is *not*
//! MSE/variance. For a zero-mean signal whose prediction has about the signal's power
//! (`mean(ŷ²) ≈ mean(y²)`), `U₁ ≈ sqrt(MSE/var y)/2 = sqrt(1 − R²)/2` (see
//! `shared/paper/NOTES.md`: R² = 0.9868 gives 0.057, the paper's Table 5 has 0.0578), and
//! `FIT = 100·(1 − sqrt(1 − R²))`.
//!
//! Degenerate cases are defined, not NaN: a constant measured series (`var y = 0`) gives
//! normalised MSE 0 and R² 1 and FIT 100 when the prediction is exact, and `+∞`, `−∞`, `−∞`
//! otherwise; two all-zero series have Theil coefficient 0. An empty series or any NaN in `ŷ`
//! (e.g. a diverged prediction) gives NaN for every metric.

use serde::{Deserialize, Serialize};

#[track_caller]
fn check(y: &[f64], yhat: &[f64]) {
    assert_eq!(
        y.len(),
        yhat.len(),
        "measured and predicted series differ in length ({} vs {})",
        y.len(),
        yhat.len()
    );
}

fn mean(v: impl Iterator<Item = f64>, n: usize) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        v.sum::<f64>() / n as f64
    }
}

fn sse(y: &[f64], yhat: &[f64]) -> f64 {
    y.iter().zip(yhat).map(|(a, b)| (a - b) * (a - b)).sum()
}

fn sst(y: &[f64]) -> f64 {
    let m = mean(y.iter().copied(), y.len());
    y.iter().map(|a| (a - m) * (a - m)).sum()
}

/// `err / scale` with the conventions of the module docs: `0/0 = 0`, `x/0 = +∞` for `x > 0`.
fn ratio(err: f64, scale: f64) -> f64 {
    if err.is_nan() || scale.is_nan() {
        f64::NAN
    } else if scale > 0.0 {
        err / scale
    } else if err > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

/// Mean squared error `Σ(y−ŷ)² / n`.
///
/// # Panics
/// If the lengths differ.
#[track_caller]
pub fn mse(y: &[f64], yhat: &[f64]) -> f64 {
    check(y, yhat);
    if y.is_empty() {
        return f64::NAN;
    }
    sse(y, yhat) / y.len() as f64
}

/// Theil's inequality coefficient U₁ (the paper's "NMSE", eq. 11):
/// `sqrt(mean((y−ŷ)²)) / (sqrt(mean(ŷ²)) + sqrt(mean(y²)))`, in `[0, 1]`.
///
/// # Panics
/// If the lengths differ.
///
/// # Examples
/// ```
/// use mggp::narx::theil_inequality;
/// // sqrt(mean([1, 1])) / (sqrt(mean([4, 0])) + sqrt(mean([1, 1]))) = 1 / (sqrt(2) + 1)
/// let u = theil_inequality(&[1.0, -1.0], &[2.0, 0.0]);
/// assert!((u - 1.0 / (2f64.sqrt() + 1.0)).abs() < 1e-15);
/// ```
#[track_caller]
pub fn theil_inequality(y: &[f64], yhat: &[f64]) -> f64 {
    let n = y.len();
    let num = mse(y, yhat).sqrt();
    let den = mean(yhat.iter().map(|v| v * v), n).sqrt() + mean(y.iter().map(|v| v * v), n).sqrt();
    ratio(num, den)
}

/// Normalised mean squared error `mean((y−ŷ)²) / var(y)` with the population variance
/// `var(y) = mean((y−ȳ)²)`; equals `1 − R²`.
///
/// # Panics
/// If the lengths differ.
#[track_caller]
pub fn normalized_mse(y: &[f64], yhat: &[f64]) -> f64 {
    check(y, yhat);
    if y.is_empty() {
        return f64::NAN;
    }
    ratio(sse(y, yhat), sst(y))
}

/// Coefficient of determination (eq. 12): `R² = 1 − SSE/SST`, `SSE = Σ(y−ŷ)²`,
/// `SST = Σ(y−ȳ)²`. Negative when the prediction is worse than the mean.
///
/// # Panics
/// If the lengths differ.
///
/// # Examples
/// ```
/// use mggp::narx::r_squared;
/// // ȳ = 2, SST = 2, SSE = 0.5
/// assert!((r_squared(&[1.0, 2.0, 3.0], &[1.5, 2.0, 2.5]) - 0.75).abs() < 1e-15);
/// ```
#[track_caller]
pub fn r_squared(y: &[f64], yhat: &[f64]) -> f64 {
    1.0 - normalized_mse(y, yhat)
}

/// FIT percentage (as MATLAB's `compare`): `100·(1 − ‖y−ŷ‖₂ / ‖y−ȳ‖₂)`.
///
/// # Panics
/// If the lengths differ.
#[track_caller]
pub fn fit_percent(y: &[f64], yhat: &[f64]) -> f64 {
    100.0 * (1.0 - normalized_mse(y, yhat).sqrt())
}

/// The population variance `Σ(x − x̄)² / n` of a series (two passes; 0 for an empty one): the
/// one variance of the crate (output weights, the refine filter, the ARX grid's NRMSE).
pub(crate) fn variance(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let (n, s) = v.clone().fold((0usize, 0.0), |(n, s), x| (n + 1, s + x));
    if n == 0 {
        return 0.0;
    }
    let mean = s / n as f64;
    v.map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64
}

/// Every metric of one predicted series.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Mean squared error.
    pub mse: f64,
    /// Theil's inequality coefficient U₁ (the paper's "NMSE").
    pub theil: f64,
    /// MSE / variance of `y`.
    pub normalized_mse: f64,
    /// R² (eq. 12).
    pub r_squared: f64,
    /// FIT %.
    pub fit_percent: f64,
}

impl Metrics {
    /// Computes every metric of `yhat` against `y`.
    ///
    /// # Panics
    /// If the lengths differ.
    #[track_caller]
    pub fn of(y: &[f64], yhat: &[f64]) -> Metrics {
        Metrics {
            mse: mse(y, yhat),
            theil: theil_inequality(y, yhat),
            normalized_mse: normalized_mse(y, yhat),
            r_squared: r_squared(y, yhat),
            fit_percent: fit_percent(y, yhat),
        }
    }

    fn to_array(self) -> [f64; 5] {
        [
            self.mse,
            self.theil,
            self.normalized_mse,
            self.r_squared,
            self.fit_percent,
        ]
    }

    fn from_array(a: [f64; 5]) -> Metrics {
        Metrics {
            mse: a[0],
            theil: a[1],
            normalized_mse: a[2],
            r_squared: a[3],
            fit_percent: a[4],
        }
    }
}

/// Mean and standard deviation of each metric over several runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsSummary {
    /// Number of runs summarised.
    pub runs: usize,
    /// Mean of each metric over the runs.
    pub mean: Metrics,
    /// Sample standard deviation (`n − 1` in the denominator, as MATLAB's `std`) of each
    /// metric; 0 for a single run.
    pub std: Metrics,
}

impl MetricsSummary {
    /// Summarises per-run metrics; NaN everywhere for no runs.
    pub fn of(per_run: &[Metrics]) -> MetricsSummary {
        let n = per_run.len();
        let mut m = [0.0; 5];
        let mut s = [0.0; 5];
        for i in 0..5 {
            let vals: Vec<f64> = per_run.iter().map(|r| r.to_array()[i]).collect();
            m[i] = mean(vals.iter().copied(), n);
            s[i] = match n {
                0 => f64::NAN,
                1 => 0.0,
                _ => (vals.iter().map(|v| (v - m[i]) * (v - m[i])).sum::<f64>() / (n - 1) as f64)
                    .sqrt(),
            };
        }
        MetricsSummary {
            runs: n,
            mean: Metrics::from_array(m),
            std: Metrics::from_array(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn hand_computed_values() {
        // y = [1, 2, 3, 4], ŷ = [1, 3, 2, 4]: SSE = 2, MSE = 0.5, ȳ = 2.5, SST = 5,
        // mean(y²) = 7.5 = mean(ŷ²).
        let y = [1.0, 2.0, 3.0, 4.0];
        let yh = [1.0, 3.0, 2.0, 4.0];
        let m = Metrics::of(&y, &yh);
        assert_relative_eq!(m.mse, 0.5);
        assert_relative_eq!(
            m.theil,
            0.5f64.sqrt() / (2.0 * 7.5f64.sqrt()),
            max_relative = 1e-14
        );
        assert_relative_eq!(m.normalized_mse, 0.4);
        assert_relative_eq!(m.r_squared, 0.6);
        assert_relative_eq!(
            m.fit_percent,
            100.0 * (1.0 - 0.4f64.sqrt()),
            max_relative = 1e-14
        );
    }

    #[test]
    fn perfect_and_degenerate() {
        let y = [0.5, -1.0, 2.0];
        let m = Metrics::of(&y, &y);
        assert_eq!(
            m.to_array().map(f64::to_bits),
            [0.0, 0.0, 0.0, 1.0, 100.0].map(f64::to_bits)
        );
        let zeros = [0.0; 3];
        assert_eq!(theil_inequality(&zeros, &zeros).to_bits(), 0f64.to_bits());
        let c = [2.0; 3];
        assert_relative_eq!(r_squared(&c, &c), 1.0);
        assert!(normalized_mse(&c, &[2.0, 2.0, 3.0]).is_infinite());
        assert!(r_squared(&c, &[2.0, 2.0, 3.0]) == f64::NEG_INFINITY);
        assert!(theil_inequality(&[], &[]).is_nan());
        let nan = Metrics::of(&y, &[0.5, f64::NAN, 2.0]);
        assert!(nan.to_array().iter().all(|v| v.is_nan()));
    }

    #[test]
    fn theil_is_half_sqrt_one_minus_r2_for_zero_mean_equal_power() {
        // Whole periods of a sine and of the same sine shifted: zero mean, equal power.
        let n = 400;
        let w = 2.0 * std::f64::consts::PI / 100.0;
        let y: Vec<f64> = (0..n).map(|k| (w * k as f64).sin()).collect();
        let yh: Vec<f64> = (0..n).map(|k| (w * k as f64 - 0.2).sin()).collect();
        let r2 = r_squared(&y, &yh);
        assert_relative_eq!(
            theil_inequality(&y, &yh),
            (1.0 - r2).sqrt() / 2.0,
            max_relative = 1e-9
        );
        // NOTES.md's numbers: R² = 0.9868 -> 0.057.
        assert_relative_eq!((1.0f64 - 0.9868).sqrt() / 2.0, 0.0574, epsilon = 1e-4);
    }

    #[test]
    fn summary_mean_and_sample_std() {
        let a = Metrics::from_array([1.0, 0.1, 0.2, 0.8, 50.0]);
        let b = Metrics::from_array([3.0, 0.3, 0.4, 0.6, 70.0]);
        let s = MetricsSummary::of(&[a, b]);
        assert_eq!(s.runs, 2);
        assert_relative_eq!(s.mean.mse, 2.0);
        assert_relative_eq!(s.std.mse, 2f64.sqrt());
        assert_relative_eq!(s.std.fit_percent, 200f64.sqrt());
        assert_eq!(MetricsSummary::of(&[a]).std.theil.to_bits(), 0f64.to_bits());
    }
}
