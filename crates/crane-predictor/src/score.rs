//! What `crane-predictor predict` and `evaluate` compute for one or more model files: each
//! file predicted on its own (a pair stored together iterated jointly, as it was fitted),
//! every model on the samples all of them predict.

use crane_model::Run;
use mggp::narx::{Metrics, MetricsSummary, NarxRun, PredictedSeries};
use narx::{DivergedOutput, Prediction};

use crate::error::PredictorError;
use crate::model::CraneModel;
use crate::model_file::ModelFile;
use crate::runs::narx_run;
use crate::terminals::Output;

/// One row of [`evaluate_files`]: the `steps`-ahead metrics of one model on every run.
#[derive(Clone, Debug, PartialEq)]
pub struct FileScore {
    /// Steps ahead.
    pub steps: usize,
    /// The model's output.
    pub output: Output,
    /// The metrics on each run, in run order (NaN where the prediction diverged).
    pub per_run: Vec<Metrics>,
    /// Their mean and standard deviation.
    pub summary: MetricsSummary,
}

/// One predicted output: its model, and its series on the run as the model's file maps it.
struct PredictedColumn<'a> {
    model: &'a CraneModel,
    nrun: &'a NarxRun,
    series: &'a PredictedSeries,
    slot: usize,
}

impl PredictedColumn<'_> {
    /// The measured and the predicted value at time `k` (within the series).
    fn at(&self, k: usize) -> (f64, f64) {
        let i = k - self.series.first;
        (
            self.series.measured(self.nrun, self.slot)[i],
            self.series.values[self.slot][i],
        )
    }
}

/// The `steps`-ahead prediction of `run` by each file on its own, with the run as that
/// file's terminal set maps it. Models from different files are uncoupled (a coupled
/// model's file holds its partner too, so another file cannot add a model of either
/// output). A file's divergence bounds (the training range), when it has them, judge its
/// predictions ([`ModelFile::predictor`]); a version-1 file's are judged against the run's
/// own range.
fn predict_each(
    files: &[ModelFile],
    run: &Run,
    steps: usize,
) -> Result<Vec<(NarxRun, PredictedSeries)>, PredictorError> {
    let mut predicted = Vec::with_capacity(files.len());
    for file in files {
        let nrun = narx_run(run, &file.terminal_config)?;
        let series = file.predictor()?.k_step(&nrun, steps)?;
        predicted.push((nrun, series));
    }
    Ok(predicted)
}

/// The columns of `predicted` (one per model, in file order) and the times every one of
/// them predicts, `first..end` (files with different lags start at different times).
fn common_columns<'a>(
    files: &'a [ModelFile],
    predicted: &'a [(NarxRun, PredictedSeries)],
) -> (Vec<PredictedColumn<'a>>, std::ops::Range<usize>) {
    let columns: Vec<PredictedColumn> = files
        .iter()
        .zip(predicted)
        .flat_map(|(file, (nrun, series))| {
            file.models
                .iter()
                .enumerate()
                .map(move |(slot, m)| PredictedColumn {
                    model: &m.model,
                    nrun,
                    series,
                    slot,
                })
        })
        .collect();
    let first = columns.iter().map(|c| c.series.first).max().unwrap_or(0);
    let end = columns
        .iter()
        .map(|c| c.series.first + c.series.len())
        .min()
        .unwrap_or(0);
    (columns, first..end.max(first))
}

/// The `steps`-ahead prediction of `run` by every model of `files` (at most one model of
/// each output over all of them) as CSV: `k`, then for each output (position first) its
/// measured series and its prediction, `k,x_measured,x_predicted_10,alpha_measured,…`, on
/// the times every model predicts. [`DivergedOutput::output`] is [`Output::index`].
///
/// # Errors
/// A run that does not fit a file's terminal set, or models that do not form a predictor.
pub fn predict_files(
    files: &[ModelFile],
    run: &Run,
    steps: usize,
) -> Result<Prediction, PredictorError> {
    let predicted = predict_each(files, run, steps)?;
    let (mut columns, rows) = common_columns(files, &predicted);
    columns.sort_by_key(|c| c.model.output().index());
    let csv_error = |e: csv::Error| PredictorError::InvalidData {
        reason: format!("writing the prediction CSV: {e}"),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["k".to_string()];
    for c in &columns {
        let symbol = c.model.output().symbol();
        header.push(format!("{symbol}_measured"));
        header.push(format!("{symbol}_predicted_{steps}"));
    }
    w.write_record(&header).map_err(csv_error)?;
    for k in rows.clone() {
        let mut rec = vec![k.to_string()];
        for c in &columns {
            let (measured, value) = c.at(k);
            rec.push(format!("{measured}"));
            rec.push(format!("{value}"));
        }
        w.write_record(&rec).map_err(csv_error)?;
    }
    let csv = w
        .into_inner()
        .map_err(|e| csv_error(e.into_error().into()))?;
    let diverged = columns
        .iter()
        .filter_map(|c| {
            let values: Vec<f64> = rows.clone().map(|k| c.at(k).1).collect();
            let at = values.iter().position(|v| !v.is_finite())?;
            Some(DivergedOutput {
                output: c.model.output().index(),
                samples: values.iter().filter(|v| !v.is_finite()).count(),
                of: values.len(),
                first: rows.start + at,
            })
        })
        .collect();
    Ok(Prediction { csv, diverged })
}

/// The k-step metrics of every model of `files` (in file order) on `runs` for each `k` in
/// `steps`, each file predicted on its own as [`predict_files`] does, every model scored on
/// the samples all of them predict: models of the same lags on their whole series (as
/// [`crate::identify::evaluate`]), a model of shorter lags on the later start of the others.
///
/// # Errors
/// As [`predict_files`]; [`PredictorError::InvalidData`] for a run on which no sample is
/// predicted by every model.
pub fn evaluate_files(
    files: &[ModelFile],
    runs: &[Run],
    steps: &[usize],
) -> Result<Vec<FileScore>, PredictorError> {
    let models = files.iter().map(|f| f.models.len()).sum::<usize>();
    let mut rows = Vec::new();
    for &k in steps {
        let mut per_model = vec![Vec::with_capacity(runs.len()); models];
        for run in runs {
            let predicted = predict_each(files, run, k)?;
            let (columns, times) = common_columns(files, &predicted);
            if times.is_empty() {
                return Err(PredictorError::InvalidData {
                    reason: format!(
                        "run {} ({} samples): no sample that every model predicts {k} steps \
                         ahead",
                        run.name,
                        run.len()
                    ),
                });
            }
            for (column, out) in columns.iter().zip(&mut per_model) {
                let (measured, predicted): (Vec<f64>, Vec<f64>) =
                    times.clone().map(|i| column.at(i)).unzip();
                out.push(Metrics::of(&measured, &predicted));
            }
        }
        let outputs = files
            .iter()
            .flat_map(|f| f.models.iter().map(|m| m.model.output()));
        for (output, per_run) in outputs.zip(per_model) {
            rows.push(FileScore {
                steps: k,
                output,
                summary: MetricsSummary::of(&per_run),
                per_run,
            });
        }
    }
    Ok(rows)
}
