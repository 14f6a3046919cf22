//! `crane-predictor import`: a plain CSV with a header (columns `t,u,x,alpha` by default) into
//! a run file.

use std::path::PathBuf;

use anyhow::{Context as _, Result, bail};
use crane_predictor::{CsvImport, MAX_TS_TOLERANCE, SampleTime, import_csv};
use narx::check_output;

use super::check_positive;

/// The arguments of `crane-predictor import`.
#[derive(clap::Args)]
pub struct Args {
    /// The CSV file: a header row, then one sample per row (extra columns ignored).
    #[arg(long)]
    csv: PathBuf,
    /// Rope length in m (a plain CSV does not hold it).
    #[arg(long)]
    l: f64,
    /// Payload mass in kg (a plain CSV does not hold it).
    #[arg(long)]
    m: f64,
    /// Sample time in s (default: read from the time column, whose steps must all be
    /// within --ts-tolerance of their median).
    #[arg(long, conflicts_with_all = ["t_column", "ts_tolerance"])]
    ts: Option<f64>,
    /// Relative tolerance of each time step around the median step; below 0.5.
    #[arg(long, default_value_t = crane_predictor::DEFAULT_TS_TOLERANCE)]
    ts_tolerance: f64,
    /// Column of the time stamps in s.
    #[arg(long, default_value = "t")]
    t_column: String,
    /// Column of the input (force command).
    #[arg(long, default_value = "u")]
    u_column: String,
    /// Column of the trolley position in m.
    #[arg(long, default_value = "x")]
    x_column: String,
    /// Column of the sway angle in rad.
    #[arg(long, default_value = "alpha")]
    alpha_column: String,
    /// Run name (default: the file stem of --out).
    #[arg(long)]
    name: Option<String>,
    /// Output run file (never the input).
    #[arg(long)]
    out: PathBuf,
}

/// Checks the flags, converts the CSV (the run named after `--out` unless `--name` is given)
/// and writes the run, never over the input.
pub fn exec(args: Args) -> Result<()> {
    let Args {
        csv,
        l,
        m,
        ts,
        ts_tolerance,
        t_column,
        u_column,
        x_column,
        alpha_column,
        name,
        out,
    } = args;
    let sample_time = match ts {
        Some(ts) => {
            check_positive("--ts", ts, "sample time in s")?;
            SampleTime::Fixed(ts)
        }
        None => {
            let max = MAX_TS_TOLERANCE;
            if !(0.0..max).contains(&ts_tolerance) {
                bail!(
                    "--ts-tolerance {ts_tolerance:e}: expected a relative tolerance in [0, {max})"
                );
            }
            SampleTime::Column {
                name: t_column,
                tolerance: ts_tolerance,
            }
        }
    };
    check_positive("--l", l, "rope length in m")?;
    check_positive("--m", m, "payload mass in kg")?;
    let from_stem = name.is_none();
    let name = match name {
        Some(n) => n,
        None => out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .with_context(|| {
                format!(
                    "--out {}: no file stem to name the run; pass --name",
                    out.display()
                )
            })?,
    };
    let settings = CsvImport {
        name,
        l,
        m,
        sample_time,
        u: u_column,
        x: x_column,
        alpha: alpha_column,
    };
    import_run(&csv, &settings, &out, from_stem)
}

/// `import`: the plain CSV `csv` as a run file `out`, never over the input; `from_stem`: the
/// run is named after `out` (a bad name then says so).
fn import_run(
    csv: &std::path::Path,
    settings: &CsvImport,
    out: &std::path::Path,
    from_stem: bool,
) -> Result<()> {
    check_output("--out", out, &[("--csv", csv)])?;
    let run = import_csv(csv, settings).map_err(|e| {
        let bad_name = matches!(
            &e,
            crane_predictor::PredictorError::Crane(crane_model::Error::Invalid { what, .. })
                if what == "run name"
        );
        let e = anyhow::Error::new(e);
        if bad_name && from_stem {
            e.context(format!(
                "the run is named after --out {}; pass --name",
                out.display()
            ))
        } else {
            e
        }
    })?;
    run.save(out)?;
    tracing::info!(samples = run.len(), ts = run.ts, out = %out.display(), "run written");
    Ok(())
}
