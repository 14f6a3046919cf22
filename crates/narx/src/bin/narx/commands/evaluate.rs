//! `narx evaluate`: the metrics of a model on data, k steps ahead and free-run.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Result, bail};
use narx::cli::{MAX_STEPS, listed, parse_steps};

/// The arguments of `narx evaluate`.
#[derive(clap::Args)]
pub struct Args {
    /// Model file.
    #[arg(long)]
    model: PathBuf,
    /// Data to score (repeat for several runs).
    #[arg(long = "data", required = true, value_name = "DATA")]
    data: Vec<String>,
    /// Steps ahead, comma separated; `free` is the free run.
    #[arg(long, value_delimiter = ',', default_value = "1,10,free")]
    steps: Vec<String>,
    /// Samples at the start of each run left out of the scores (an initialisation window).
    #[arg(long, default_value_t = 0)]
    skip: usize,
    /// Write a figure per run and output (measured against the k-step and free-run
    /// predictions, k the largest of --steps, 1 when only `free`, and the residuals over
    /// time) as DIR/run<i>-<output>.svg and .png (i the run's position) (DIR is created if missing).
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

/// Checks every flag before a file is read, scores the model ([`narx::evaluate`]) and prints
/// the table whole once every row is computed (an error prints no part of it); the runs
/// whose prediction diverged are named on standard error.
pub fn exec(args: Args) -> Result<()> {
    let steps: Vec<(String, Option<usize>)> = args
        .steps
        .iter()
        .map(|s| Ok((s.trim().to_string(), parse_steps(s)?)))
        .collect::<Result<_>>()?;
    if args.skip > MAX_STEPS {
        bail!("--skip {}: expected at most {MAX_STEPS} samples", args.skip);
    }
    let data = super::parse_data(&args.data)?;
    let file = super::load_model(&args.model)?;
    let runs = data
        .iter()
        .map(|a| a.load(&file.spec))
        .collect::<Result<Vec<_>, _>>()?;
    let ks: Vec<Option<usize>> = steps.iter().map(|(_, k)| *k).collect();
    let evaluation = narx::evaluate(&file, &runs, &ks, args.skip)?;
    let mut table = String::from(
        "steps   output        RMS          NRMSE        FIT %      Theil        R²   diverged\n",
    );
    let per_step = file.models.len();
    for (score, (step, _)) in evaluation
        .scores
        .iter()
        .zip(steps.iter().flat_map(|s| std::iter::repeat_n(s, per_step)))
    {
        let name = &file.spec.outputs()[score.output].name;
        if !score.diverged_runs.is_empty() {
            let runs_listed = listed(score.diverged_runs.iter().map(|d| {
                format!(
                    "`{}` ({} samples, first at k = {})",
                    d.run, d.samples, d.first
                )
            }));
            let what = score
                .steps
                .map_or("free-run".to_string(), |k| format!("{k}-step"));
            eprintln!(
                "warning: the {what} prediction of {name} diverged (NaN or infinite) on {} of \
                 {} runs, left out of the scores: {runs_listed}",
                score.diverged_runs.len(),
                runs.len()
            );
        }
        let diverged = score.diverged;
        match &score.metrics {
            None => {
                let _ = writeln!(
                    table,
                    "{step:>5}   {name:<10} no finite prediction ({diverged} diverged samples)"
                );
            }
            Some(m) => {
                let _ = writeln!(
                    table,
                    "{step:>5}   {name:<10} {:>11.4e} {:>12.4e} {:>9.2} {:>12.4e} {:>9.4} \
                     {diverged:>8}",
                    m.mse.sqrt(),
                    m.normalized_mse.sqrt(),
                    m.fit_percent,
                    m.theil,
                    m.r_squared,
                );
            }
        }
    }
    if let Some(rms) = &evaluation.free_run_rms {
        for (m, r) in file.models.iter().zip(rms) {
            let _ = writeln!(
                table,
                "free-run RMS of {} after {} samples: {r:.6}",
                file.spec.outputs()[m.output].name,
                args.skip
            );
        }
    }
    print!("{table}");
    if let Some(dir) = &args.plot {
        super::plot_dir(dir)?;
        let k = ks.iter().flatten().copied().max().unwrap_or(1);
        for path in narx::plot::evaluation_figures(&file, &runs, k, args.skip, dir)? {
            eprintln!("wrote {}", path.display());
        }
    }
    // After the table: an error is the only line of a failed command.
    super::note_without_bounds(&args.model, &file);
    Ok(())
}
