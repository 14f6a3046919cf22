//! What `narx predict` computes: the k-step-ahead (or free-run) prediction of a run as CSV.

use mggp::narx::NarxRun;

use crate::error::Error;
use crate::model_file::NarxModelFile;

/// An output whose prediction diverged somewhere (written as `NaN` or `inf`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DivergedOutput {
    /// The output (index into the file's specification).
    pub output: usize,
    /// How many predicted samples diverged.
    pub samples: usize,
    /// How many samples were predicted.
    pub of: usize,
    /// The first diverged sample `k` (the run's own index).
    pub first: usize,
}

/// The result of [`predict`].
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    /// The CSV: `k`, then for each output of the file its measured series (named like the
    /// output) and its prediction (`NAME_predicted`), one row per predicted sample.
    pub csv: Vec<u8>,
    /// The outputs whose prediction diverged, in the file's order.
    pub diverged: Vec<DivergedOutput>,
}

/// The `steps`-ahead prediction of `run` by `file` (`None`: the free run), median of the
/// members for an ensemble, as CSV. Channel names with a `,` or a quote are quoted, not
/// split.
///
/// # Errors
/// The prediction's errors (a run that does not fit the specification).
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
/// let run = NarxRun { name: "r".into(), inputs: vec![], outputs: vec![vec![4.0, 2.0, 1.0]],
///                     constants: vec![] };
/// let p = narx::predict(&file, &run, None).unwrap();
/// assert_eq!(String::from_utf8(p.csv).unwrap(), "k,y,y_predicted\n1,2,2\n2,1,1\n");
/// ```
pub fn predict(
    file: &NarxModelFile,
    run: &NarxRun,
    steps: Option<usize>,
) -> Result<Prediction, Error> {
    let predictor = file.ensemble()?;
    let series = match steps {
        None => predictor.simulate(run)?,
        Some(k) => predictor.k_step(run, k)?,
    };
    let csv_error = |e: csv::Error| Error::InvalidData {
        reason: format!("writing the prediction CSV: {e}"),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["k".to_string()];
    for m in &file.models {
        let name = &file.spec.outputs()[m.output].name;
        header.push(name.clone());
        header.push(format!("{name}_predicted"));
    }
    w.write_record(&header).map_err(csv_error)?;
    for i in 0..series.len() {
        let mut record = vec![(series.first + i).to_string()];
        for (slot, m) in file.models.iter().enumerate() {
            record.push(run.outputs[m.output][series.first + i].to_string());
            record.push(series.values[slot][i].to_string());
        }
        w.write_record(&record).map_err(csv_error)?;
    }
    let csv = w
        .into_inner()
        .map_err(|e| csv_error(e.into_error().into()))?;
    let diverged = file
        .models
        .iter()
        .enumerate()
        .filter_map(|(slot, m)| {
            let values = &series.values[slot];
            let first = values.iter().position(|v| !v.is_finite())?;
            Some(DivergedOutput {
                output: m.output,
                samples: values.iter().filter(|v| !v.is_finite()).count(),
                of: values.len(),
                first: series.first + first,
            })
        })
        .collect();
    Ok(Prediction { csv, diverged })
}
