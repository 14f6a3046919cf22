//! What `narx resid` computes: the residual tests of a model file on runs
//! ([`mggp::narx::residuals`]: one-step residuals, their autocorrelation, their
//! cross-correlation with every input and Billings' nonlinear correlation tests), and the
//! table that says which test passes.

use std::fmt::Write as _;

use mggp::narx::NarxRun;
use mggp::narx::residuals::{ResidualAnalysis, ResidualConfig, analyse, one_step_residuals};

use crate::error::Error;
use crate::model_file::NarxModelFile;

/// The residual tests of `file`'s one-step residuals on `runs` (an ensemble's one-step
/// prediction is the median of its members', as `evaluate` predicts it).
///
/// # Errors
/// The prediction's errors (runs that do not fit the specification), a one-step prediction
/// that diverged, bad settings or too few samples ([`mggp::narx::residuals::analyse`]).
///
/// # Examples
/// ```
/// use mggp::Model;
/// use mggp::narx::residuals::ResidualConfig;
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
/// use narx::{ModelKind, NarxModelFile, NarxStoredModel};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let g = |v| gp_core::Tree::leaf(gp_core::Symbol::Var(v));
/// let model = Model::new(vec![g(0), g(1)], 0.0, vec![1.0, 0.5]);
/// let file = NarxModelFile { kind: ModelKind::Mggp, spec, sample_time: None,
///     models: vec![NarxStoredModel { output: 0, model, metrics: Default::default(),
///                                    origin: None }],
///     members: vec![], settings: serde_json::Value::Null, divergence_bounds: None,
///     divergence_factor: 10.0 };
/// let u: Vec<f64> = (0..400).map(|k| ((k * 7919 % 1013) as f64 / 1013.0) - 0.5).collect();
/// let mut y = vec![0.0; 400];
/// for k in 1..400 { y[k] = 0.5 * y[k - 1] + u[k - 1] + 0.01 * ((k * 31 % 17) as f64 - 8.0); }
/// let run = NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] };
/// let a = narx::resid(&file, &[run], &ResidualConfig::default()).unwrap();
/// assert_eq!(a.samples, 399);
/// print!("{}", narx::resid_table(&file, &a));
/// ```
pub fn resid(
    file: &NarxModelFile,
    runs: &[NarxRun],
    config: &ResidualConfig,
) -> Result<ResidualAnalysis, Error> {
    config.validate()?;
    let predictor = file.ensemble()?;
    let one_step = runs
        .iter()
        .map(|run| predictor.k_step(run, 1))
        .collect::<Result<Vec<_>, _>>()?;
    let residuals = one_step_residuals(&one_step, runs)?;
    Ok(analyse(&file.spec, runs, residuals, config)?)
}

/// The table of [`resid`]'s tests: one line per test with its symbol (channel names of
/// `file`), the lags tested, how many are outside the band, the largest `|φ|`, the verdict
/// and, for a failed test, what the model may lack; then a line per output saying whether
/// every test passes.
pub fn resid_table(file: &NarxModelFile, analysis: &ResidualAnalysis) -> String {
    let spec = &file.spec;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "residual tests: N = {} samples, 95 % band ±{:.4}, lags up to {}; a test passes with at \
         most the allowed count of lags outside the band (binomial, significance {}) and none \
         beyond {} × the band",
        analysis.samples,
        analysis.band,
        analysis.config.max_lag,
        analysis.config.significance,
        analysis.config.strong_factor
    );
    let _ = writeln!(
        out,
        "output   test              lags        outside  allowed   max |φ|   result"
    );
    for t in &analysis.tests {
        let output = &spec.outputs()[t.output].name;
        let input = t.input.map_or("u", |i| spec.inputs()[i].name.as_str());
        let lags = match (t.lags.first(), t.lags.last()) {
            (Some(_), Some(b)) if t.tested < t.lags.len() => format!("1..{b}"),
            (Some(a), Some(b)) => format!("{a}..{b}"),
            _ => String::new(),
        };
        let verdict = if t.passes {
            "pass".to_string()
        } else {
            format!("FAIL (missing {}?)", t.kind.suggests())
        };
        let _ = writeln!(
            out,
            "{output:<8} {:<17} {lags:<10} {:>4} / {:<3} {:>5} {:>11.4}   {verdict}",
            t.kind.symbol(input),
            t.outside,
            t.tested,
            t.allowed,
            t.max_abs,
        );
    }
    for (o, c) in spec.outputs().iter().enumerate() {
        let mine: Vec<_> = analysis.tests.iter().filter(|t| t.output == o).collect();
        if mine.is_empty() {
            continue;
        }
        let failed = mine.iter().filter(|t| !t.passes).count();
        let _ = if failed == 0 {
            writeln!(out, "{}: every residual test passes", c.name)
        } else {
            writeln!(
                out,
                "{}: {failed} of {} residual tests fail",
                c.name,
                mine.len()
            )
        };
    }
    out
}
