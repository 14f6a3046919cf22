//! `crane-predictor simulate`: one of the paper's plans into a data set folder.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, Result};
use clap::ValueEnum;
use narx::cli::check_at_most;

/// Which of the paper's plans.
#[derive(Clone, Copy, ValueEnum)]
pub enum Plan {
    /// The paper's simulation plan (12 training, 4 test runs).
    Simulation,
    /// The emulated lab stand plan.
    Stand,
}

/// The arguments of `crane-predictor simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// The plan.
    #[arg(long, value_enum, default_value = "simulation")]
    plan: Plan,
    /// Samples per run (default: the plan's 2000).
    #[arg(long)]
    samples: Option<usize>,
    /// Seed of the plan's excitation signals.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory (written with a manifest).
    #[arg(long)]
    out: PathBuf,
}

/// Generates the plan's data set and writes it (into a temporary folder renamed into place).
pub fn exec(args: Args) -> Result<()> {
    if let Some(n) = args.samples {
        check_at_most("--samples", n, crane_model::MAX_SAMPLES)?;
    }
    let t = Instant::now();
    let set = match args.plan {
        Plan::Simulation => {
            let mut p = crane_model::paper::SimulationPlan::default();
            if let Some(n) = args.samples {
                p.samples = n;
            }
            p.generate(args.seed)?
        }
        Plan::Stand => {
            let mut p = crane_model::paper::StandPlan::default();
            if let Some(n) = args.samples {
                p.samples = n;
            }
            p.generate(args.seed)?
        }
    };
    let out = &args.out;
    set.save(out)
        .with_context(|| format!("writing data set {}", out.display()))?;
    tracing::info!(runs = set.entries.len(), dir = %out.display(), secs = t.elapsed().as_secs_f64(), "data set written");
    Ok(())
}
