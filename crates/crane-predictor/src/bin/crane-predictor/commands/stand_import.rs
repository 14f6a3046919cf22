//! `crane-predictor stand-import`: a raw lab-stand (PLC/encoder) log into a run file.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use narx::check_output;

/// How many repairs `stand-import` lists one by one (the rest are counted).
const MAX_REPAIRS_SHOWN: usize = 20;

/// The arguments of `crane-predictor stand-import`.
#[derive(clap::Args)]
pub struct Args {
    /// The log file.
    #[arg(long)]
    log: PathBuf,
    /// Stand configuration JSON (default: the lab stand's).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run name.
    #[arg(long)]
    name: String,
    /// Rope length in m (default: the log's `l` metadata).
    #[arg(long)]
    l: Option<f64>,
    /// Payload mass in kg (default: the log's `m` metadata).
    #[arg(long)]
    m: Option<f64>,
    /// Output run file.
    #[arg(long)]
    out: PathBuf,
}

/// Checks the flags and the output before reading, converts the log (every repair printed
/// as a warning) and writes the run.
pub fn exec(args: Args) -> Result<()> {
    let Args {
        log,
        config,
        name,
        l,
        m,
        out,
    } = args;
    let (log, config, out) = (log.as_path(), config.as_deref(), out.as_path());
    for (flag, value, what) in [
        ("--l", l, "rope length in m"),
        ("--m", m, "payload mass in kg"),
    ] {
        if let Some(v) = value {
            super::check_positive(flag, v, what)?;
        }
    }
    let mut inputs = vec![("--log", log)];
    inputs.extend(config.map(|c| ("--config", c)));
    check_output("--out", out, &inputs)?;
    let cfg = match config {
        Some(p) => crane_model::stand::StandConfig::load(p)?,
        None => crane_model::stand::StandConfig::default(),
    };
    let parsed = crane_model::stand::read_log(log, &cfg)?;
    // A flag replaces the log's value; without it the log's value must be a plain number
    // (`# l: 0.9 m` is an error naming the line, not "no rope length").
    let l = match l {
        Some(v) => Some(v),
        None => parsed.meta_number("l", "metres")?,
    };
    let m = match m {
        Some(v) => Some(v),
        None => parsed.meta_number("m", "kilograms")?,
    };
    let l = l.with_context(|| {
        format!(
            "{}: no rope length: pass --l or add a `# l: ...` line",
            log.display()
        )
    })?;
    let m = m.with_context(|| {
        format!(
            "{}: no payload mass: pass --m or add a `# m: ...` line",
            log.display()
        )
    })?;
    let repairs = parsed.repairs.len();
    for r in parsed.repairs.iter().take(MAX_REPAIRS_SHOWN) {
        eprintln!("warning: {}: {r}", log.display());
    }
    if repairs > MAX_REPAIRS_SHOWN {
        eprintln!(
            "warning: {}: {} more samples repaired ({repairs} in all)",
            log.display(),
            repairs - MAX_REPAIRS_SHOWN
        );
    }
    let run = parsed.into_run(&name, l, m)?;
    run.save(out)?;
    tracing::info!(samples = run.len(), repairs, out = %out.display(), "run written");
    Ok(())
}
