//! `crane-predictor evaluate`: the k-step-ahead metrics table of one or more model files on
//! the test (or training) runs of a data set.

use std::path::PathBuf;

use anyhow::{Result, bail};
use crane_model::Role;
use narx::cli::check_steps;

/// The arguments of `crane-predictor evaluate`.
#[derive(clap::Args)]
pub struct Args {
    /// Model files: one (a single model or a pair stored together), or several with one
    /// model of each output (e.g. an uncoupled position and sway model, fitted apart, or
    /// files of different lags), every model scored on the samples all of them predict.
    #[arg(long, required = true)]
    model: Vec<PathBuf>,
    /// Data set directory.
    #[arg(long)]
    data: PathBuf,
    /// Which runs: `test` or `train`.
    #[arg(long, default_value = "test")]
    role: String,
    /// Steps ahead, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "10,20")]
    steps: Vec<usize>,
}

/// Scores every model of the files ([`crane_predictor::evaluate_files`]) and prints
/// the table; the runs whose prediction diverged are named on standard error.
pub fn exec(args: Args) -> Result<()> {
    for &k in &args.steps {
        check_steps("--steps", k)?;
    }
    let files = super::load_models(&args.model)?;
    let set = super::load_set(&args.data)?;
    let role = match args.role.as_str() {
        "test" => Role::Test,
        "train" => Role::Train,
        other => bail!("--role {other}: expected `test` or `train`"),
    };
    let runs: Vec<crane_model::Run> = set.with_role(role).cloned().collect();
    if runs.is_empty() {
        bail!("{}: no runs with that role", args.data.display());
    }
    let lags: Vec<usize> = files.iter().map(|f| f.terminal_config.max_lag()).collect();
    if lags.iter().any(|&l| l != lags[0]) {
        eprintln!(
            "note: the model files' lags differ (largest lag per file: {}): every model is scored on \
             the samples all of them predict",
            lags.iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let table = crane_predictor::evaluate_files(&files, &runs, &args.steps)?;
    println!(
        "output    steps   Theil (NMSE)          normalised MSE        R²                    FIT %           diverged"
    );
    for row in &table {
        let (m, s) = (&row.summary.mean, &row.summary.std);
        // A run whose prediction diverged has NaN metrics (mggp::narx::Metrics), so the
        // row's means are NaN: count and name those runs.
        let diverged: Vec<&str> = row
            .per_run
            .iter()
            .zip(&runs)
            .filter(|(metrics, _)| metrics.mse.is_nan() || metrics.theil.is_nan())
            .map(|(_, run)| run.name.as_str())
            .collect();
        if !diverged.is_empty() {
            eprintln!(
                "warning: the {}-step prediction of the {} diverged (NaN) on {} of {} runs: {}",
                row.steps,
                row.output,
                diverged.len(),
                runs.len(),
                diverged.join(", ")
            );
        }
        println!(
            "{:<9} {:>5}   {:.4e} ± {:.1e}   {:.4e} ± {:.1e}   {:.6} ± {:.1e}   {:.3} ± {:.2}   {}/{}",
            row.output.to_string(),
            row.steps,
            m.theil,
            s.theil,
            m.normalized_mse,
            s.normalized_mse,
            m.r_squared,
            s.r_squared,
            m.fit_percent,
            s.fit_percent,
            diverged.len(),
            runs.len()
        );
    }
    super::note_without_bounds(&files, &args.model);
    Ok(())
}
