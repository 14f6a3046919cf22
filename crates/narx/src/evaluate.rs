//! What `narx evaluate` computes: the scores of a model file on runs, k steps ahead and
//! free-run, every diverged sample counted and left out of the scores.

use mggp::narx::{Metrics, NarxRun};

use crate::error::Error;
use crate::model_file::NarxModelFile;

/// A run whose prediction diverged (not finite, or beyond the divergence bound).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DivergedRun {
    /// The run's name.
    pub run: String,
    /// How many of its scored samples diverged.
    pub samples: usize,
    /// The first diverged sample `k` (the run's own sample index).
    pub first: usize,
}

/// The scores of one output at one number of steps ahead.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    /// Steps ahead; `None` for the free run.
    pub steps: Option<usize>,
    /// The output (index into the file's specification).
    pub output: usize,
    /// The metrics over every run's finite predictions after the skipped samples; `None`
    /// when no prediction is finite.
    pub metrics: Option<Metrics>,
    /// Diverged samples over all runs.
    pub diverged: usize,
    /// The runs whose prediction diverged, in run order.
    pub diverged_runs: Vec<DivergedRun>,
}

/// The result of [`evaluate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// One score per steps entry and output, steps first, outputs in the file's order.
    pub scores: Vec<Score>,
    /// With a free-run entry: the pooled free-run RMS after the skipped samples per output
    /// of the file (the Cascaded Tanks protocol's figure).
    pub free_run_rms: Option<Vec<f64>>,
}

/// Scores `file` on `runs` at every entry of `steps` (`None`: the free run), leaving the
/// first `skip` samples of each run out. A single model is an ensemble of one, predicted
/// exactly as alone; every output of a run comes from one prediction (of every member of an
/// ensemble). Samples whose prediction diverged are counted, named per run, and left out of
/// the metrics.
///
/// # Errors
/// The prediction's errors (runs that do not fit the specification).
///
/// # Examples
/// ```
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
/// use narx::{ModelKind, NarxModelFile, NarxStoredModel};
/// let spec = NarxSpec::new(vec![], vec![Channel::new("y", [1])], vec![], Coupling::Uncoupled)
///     .unwrap();
/// let model = Model::new(vec![gp_core::Tree::leaf(gp_core::Symbol::Var(0))], 0.0, vec![0.5]);
/// let file = NarxModelFile { kind: ModelKind::Mggp, spec, sample_time: None,
///     models: vec![NarxStoredModel { output: 0, model, metrics: Default::default(),
///                                    origin: None }],
///     members: vec![], settings: serde_json::Value::Null, divergence_bounds: None,
///     divergence_factor: 10.0 };
/// let y: Vec<f64> = (0..20).map(|k| 0.5f64.powi(k)).collect();
/// let run = NarxRun { name: "r".into(), inputs: vec![], outputs: vec![y], constants: vec![] };
/// let e = narx::evaluate(&file, &[run], &[Some(1), None], 0).unwrap();
/// assert!(e.scores[0].metrics.unwrap().mse < 1e-30);
/// assert!(e.free_run_rms.unwrap()[0] < 1e-15);
/// ```
pub fn evaluate(
    file: &NarxModelFile,
    runs: &[NarxRun],
    steps: &[Option<usize>],
    skip: usize,
) -> Result<Evaluation, Error> {
    let predictor = file.ensemble()?;
    let mut scores = Vec::new();
    for &k in steps {
        let predicted = runs
            .iter()
            .map(|run| match k {
                None => predictor.simulate(run),
                Some(k) => predictor.k_step(run, k),
            })
            .collect::<Result<Vec<_>, _>>()?;
        for (slot, m) in file.models.iter().enumerate() {
            let (mut y, mut yhat, mut diverged) = (Vec::new(), Vec::new(), 0usize);
            let mut diverged_runs = Vec::new();
            for (run, series) in runs.iter().zip(&predicted) {
                let measured = series.measured(run, slot);
                let from = skip.saturating_sub(series.first).min(measured.len());
                let (mut n, mut first) = (0usize, None);
                for (i, (a, b)) in measured[from..]
                    .iter()
                    .zip(&series.values[slot][from..])
                    .enumerate()
                {
                    if b.is_finite() {
                        y.push(*a);
                        yhat.push(*b);
                    } else {
                        n += 1;
                        first.get_or_insert(series.first + from + i);
                    }
                }
                if let Some(first) = first {
                    diverged += n;
                    diverged_runs.push(DivergedRun {
                        run: run.name.clone(),
                        samples: n,
                        first,
                    });
                }
            }
            scores.push(Score {
                steps: k,
                output: m.output,
                metrics: (!y.is_empty()).then(|| Metrics::of(&y, &yhat)),
                diverged,
                diverged_runs,
            });
        }
    }
    let free_run_rms = if steps.iter().any(Option::is_none) {
        Some(predictor.free_run_rms(runs, skip)?)
    } else {
        None
    };
    Ok(Evaluation {
        scores,
        free_run_rms,
    })
}
