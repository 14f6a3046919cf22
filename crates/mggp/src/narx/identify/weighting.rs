//! Run weights of the horizon objective ([`RunWeighting`], [`run_weights`]).

use serde::{Deserialize, Serialize};

use crate::model::Model;
use crate::narx::arx::{ArxConfig, ArxOrders, fit_arx};
use crate::narx::data::NarxRun;
use crate::narx::error::NarxError;
use crate::narx::objective::{HorizonConfig, HorizonObjective};
use crate::narx::spec::{Coupling, NarxSpec};

/// How the runs' errors are weighed in the horizon objective (during evolution, in the
/// polish, and in the validation error the choice uses).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunWeighting {
    /// Every start counts alike: eq. 4 of the paper. The runs with the largest errors
    /// dominate the objective. The default: it assumes nothing about the data.
    #[default]
    Pooled,
    /// Each run's errors are weighed by the inverse of its horizon MSE under a reference
    /// model, the least-squares ARX model of the output ([`reference_arx_orders`]), so that a
    /// relative improvement counts the same in every run, as in metrics averaged over runs.
    /// See [`run_weights`].
    Balanced,
    /// `Balanced` when the specification is uncoupled (a model cannot see the other outputs,
    /// whose effect then shows as run-dependent error), `Pooled` when coupled.
    Auto,
}

impl RunWeighting {
    /// Whether this weighting balances the runs under a specification of `coupling`.
    pub fn balances(self, coupling: Coupling) -> bool {
        match self {
            RunWeighting::Balanced => true,
            RunWeighting::Auto => coupling == Coupling::Uncoupled,
            RunWeighting::Pooled => false,
        }
    }
}

/// Orders of the reference model of [`RunWeighting::Balanced`]: the paper's ARX orders
/// `na = 2`, `nb = 2`, with the specification's smallest input lag as the delay (1 without
/// inputs).
pub fn reference_arx_orders(spec: &NarxSpec) -> ArxOrders {
    ArxOrders::paper(spec.dead_time())
}

/// The least effective number of runs of [`run_weights`], as a fraction of the runs: 1/2,
/// the usual threshold of importance-sampling methods.
pub const MIN_EFFECTIVE_RUNS: f64 = 0.5;

/// The run weights of [`RunWeighting::Balanced`] for output `output`'s model: the reference
/// ARX models ([`reference_arx_orders`], with the specification's coupling: coupled, all
/// outputs are predicted jointly) are fitted on `train` by least squares, each run of `runs`
/// gets the inverse of the reference's horizon MSE of `output` (eq. 4, all starts, horizon
/// `horizon`) on it, tempered (raised to a power `γ ≤ 1`) when needed to keep an effective
/// number of runs of at least [`MIN_EFFECTIVE_RUNS`] of them, and scaled to mean 1.
///
/// Why: eq. 4 pools every start, so the runs with the largest errors dominate it. On a
/// crane without sway lags those are the heavy loads, whose reaction the position model
/// cannot see; LM then bends the weights towards them and the light loads' predictions get
/// worse. Weighing each run by its reference error makes a relative gain count alike in
/// every run.
///
/// A run with no start for the horizon gets the geometric mean of the others' weights; a run
/// whose reference prediction diverges gets the smallest weight of the others, and an error
/// of 0 is floored at `1e-12` of the largest.
///
/// # Errors
/// Runs that do not fit the specification, or a failed reference fit.
///
/// # Examples
/// ```
/// use mggp::narx::identify::run_weights;
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", 1..=2)], vec![Channel::new("y", 1..=2)],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let run = |gain: f64, name: &str| {
///     let u: Vec<f64> = (0..200).map(|k| ((k * 17 % 13) as f64 - 6.0) / 6.0).collect();
///     let mut y = vec![0.0; 200];
///     for k in 2..200 { y[k] = 0.7 * y[k - 1] + gain * u[k - 1] * u[k - 1]; }
///     NarxRun { name: name.into(), inputs: vec![u], outputs: vec![y], constants: vec![] }
/// };
/// let runs = [run(0.1, "small"), run(2.0, "large")];
/// let w = run_weights(&spec, &runs, &runs, 0, 10).unwrap();
/// assert!((w.iter().sum::<f64>() / 2.0 - 1.0).abs() < 1e-12);
/// assert!(w[0] > w[1]); // the run the reference predicts worse in absolute terms weighs less
/// ```
pub fn run_weights(
    spec: &NarxSpec,
    train: &[NarxRun],
    runs: &[NarxRun],
    output: usize,
    horizon: usize,
) -> Result<Vec<f64>, NarxError> {
    let config = ArxConfig {
        orders: reference_arx_orders(spec),
        coupling: spec.coupling(),
        ..ArxConfig::paper()
    };
    let reference = fit_arx(spec, train, &config)?;
    let arx_spec = reference.spec();
    let horizon_config = HorizonConfig {
        horizon,
        ..HorizonConfig::default()
    };
    // Uncoupled, the output's own model alone; coupled, every output iterated jointly.
    let models: Vec<(usize, &Model)> = match spec.coupling() {
        Coupling::Uncoupled => vec![(output, &reference.models()[output])],
        Coupling::Coupled => reference.models().iter().enumerate().collect(),
    };
    let slot = models.iter().position(|&(c, _)| c == output).unwrap_or(0);
    let params: Vec<f64> = models.iter().flat_map(|(_, m)| m.parameters()).collect();
    let mut errors = Vec::with_capacity(runs.len());
    for run in runs {
        let one = std::slice::from_ref(run);
        match HorizonObjective::joint(arx_spec, one, &models, &horizon_config) {
            Ok(o) => errors.push(Some(o.mse_per_output(&params)[slot])),
            Err(NarxError::NoData { .. }) => errors.push(None),
            Err(e) => return Err(e),
        }
    }
    let largest = errors
        .iter()
        .flatten()
        .copied()
        .filter(|e| e.is_finite())
        .fold(0.0_f64, f64::max);
    let floor = if largest > 0.0 { largest * 1e-12 } else { 1.0 };
    // Log weights −ln J_r (None where diverged or without starts); a diverged reference then
    // gets the smallest, a run without starts the mean of the others.
    let logs: Vec<Option<f64>> = errors
        .iter()
        .map(|e| e.filter(|e| e.is_finite()).map(|e| -e.max(floor).ln()))
        .collect();
    let finite: Vec<f64> = logs.iter().flatten().copied().collect();
    let lowest = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let mean_log = if finite.is_empty() {
        0.0
    } else {
        finite.iter().sum::<f64>() / finite.len() as f64
    };
    let log_weights: Vec<f64> = errors
        .iter()
        .zip(&logs)
        .map(|(e, l)| match (e, l) {
            (_, Some(l)) => *l,
            (None, None) => mean_log,
            (Some(_), None) if lowest.is_finite() => lowest,
            (Some(_), None) => 0.0,
        })
        .collect();
    Ok(tempered_weights(&log_weights, MIN_EFFECTIVE_RUNS))
}

/// Weights `exp(γ·l_r)` scaled to mean 1, with the largest `γ ∈ [0, 1]` whose effective
/// number of runs `(Σw)² / Σw²` (Kish's effective sample size) is at least
/// `min_fraction · N`: `γ = 1` when the plain weights already spread that far, else tempered
/// towards equal weights. A reference that happens to predict one run very well (ARX sway
/// near its own resonance) would otherwise put most of the objective on that run.
pub(crate) fn tempered_weights(log_weights: &[f64], min_fraction: f64) -> Vec<f64> {
    let n = log_weights.len();
    if n == 0 {
        return Vec::new();
    }
    let top = log_weights
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let at = |gamma: f64| -> Vec<f64> {
        log_weights
            .iter()
            .map(|l| (gamma * (l - top)).exp())
            .collect()
    };
    let effective = |w: &[f64]| {
        let s: f64 = w.iter().sum();
        let s2: f64 = w.iter().map(|v| v * v).sum();
        s * s / s2
    };
    let need = min_fraction * n as f64;
    let gamma = if effective(&at(1.0)) >= need {
        1.0
    } else {
        // The effective number falls as γ grows (from N at γ = 0): bisect.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if effective(&at(mid)) >= need {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    let mut w = at(gamma);
    let mean = w.iter().sum::<f64>() / n as f64;
    for v in &mut w {
        *v /= mean;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn effective(w: &[f64]) -> f64 {
        let s: f64 = w.iter().sum();
        s * s / w.iter().map(|v| v * v).sum::<f64>()
    }

    proptest! {
        /// Tempered weights have mean 1, keep the order of the log weights, and keep at least
        /// the required effective number of runs; untempered when that already holds.
        #[test]
        fn tempered_weights_keep_half_the_runs_effective(
            logs in prop::collection::vec(-30.0f64..30.0, 1..20),
        ) {
            let w = tempered_weights(&logs, MIN_EFFECTIVE_RUNS);
            let n = logs.len() as f64;
            prop_assert!((w.iter().sum::<f64>() / n - 1.0).abs() < 1e-9);
            prop_assert!(effective(&w) >= MIN_EFFECTIVE_RUNS * n * (1.0 - 1e-9), "{w:?}");
            for i in 0..logs.len() {
                for j in 0..logs.len() {
                    if logs[i] > logs[j] {
                        prop_assert!(w[i] >= w[j]);
                    }
                }
            }
            let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let plain: Vec<f64> = logs.iter().map(|l| (l - top).exp()).collect();
            if effective(&plain) >= MIN_EFFECTIVE_RUNS * n {
                let mean = plain.iter().sum::<f64>() / n;
                for (a, b) in w.iter().zip(&plain) {
                    prop_assert!((a - b / mean).abs() <= 1e-12 * (1.0 + a.abs()));
                }
            }
        }
    }

    #[test]
    fn one_dominant_run_is_tempered_and_equal_runs_get_equal_weights() {
        let w = tempered_weights(&[0.0, 0.0, 0.0, 8.0], 0.5);
        assert!((effective(&w) - 2.0).abs() < 1e-6, "{w:?}");
        assert!(w[3] > w[0]);
        let w = tempered_weights(&[1.5; 5], 0.5);
        assert!(w.iter().all(|v| (v - 1.0).abs() < 1e-15));
        assert!(tempered_weights(&[], 0.5).is_empty());
    }

    #[test]
    fn auto_balances_only_uncoupled() {
        assert!(RunWeighting::Auto.balances(Coupling::Uncoupled));
        assert!(!RunWeighting::Auto.balances(Coupling::Coupled));
        assert!(RunWeighting::Balanced.balances(Coupling::Coupled));
        assert!(!RunWeighting::Pooled.balances(Coupling::Uncoupled));
    }
}
