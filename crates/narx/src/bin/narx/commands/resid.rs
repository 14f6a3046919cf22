//! `narx resid`: the residual tests of a model on data (one-step residuals'
//! autocorrelation, cross-correlation with each input, Billings' nonlinear tests), as a
//! table of which test passes.

use std::path::PathBuf;

use anyhow::Result;
use mggp::narx::residuals::{
    DEFAULT_MAX_LAG, DEFAULT_SIGNIFICANCE, DEFAULT_STRONG_FACTOR, ResidualConfig,
};

/// The arguments of `narx resid`.
#[derive(clap::Args)]
pub struct Args {
    /// Model file.
    #[arg(long)]
    model: PathBuf,
    /// Data to test on (repeat for several runs; the correlations pool them).
    #[arg(long = "data", required = true, value_name = "DATA")]
    data: Vec<String>,
    /// The largest lag L of the correlations (lags −L..L).
    #[arg(long = "max-lag", default_value_t = DEFAULT_MAX_LAG)]
    max_lag: usize,
    /// A test fails when its count of lags outside the 95 % band ±1.96/√N is significant
    /// at this level (a binomial count of white residuals).
    #[arg(long, default_value_t = DEFAULT_SIGNIFICANCE)]
    significance: f64,
    /// A test also fails when one lag's |φ| is beyond this multiple of the band.
    #[arg(long = "strong-factor", default_value_t = DEFAULT_STRONG_FACTOR)]
    strong_factor: f64,
    /// Write a figure per output (one panel per test: the correlation at each lag and the
    /// band) as DIR/residual-tests-<output>.svg and .png (DIR is created if missing).
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

/// Checks the settings before a file is read, runs the tests ([`narx::resid`]) and prints
/// [`narx::resid_table`].
pub fn exec(args: Args) -> Result<()> {
    let config = ResidualConfig {
        max_lag: args.max_lag,
        significance: args.significance,
        strong_factor: args.strong_factor,
    };
    config.validate()?;
    let data = super::parse_data(&args.data)?;
    let file = super::load_model(&args.model)?;
    let runs = data
        .iter()
        .map(|a| a.load(&file.spec))
        .collect::<Result<Vec<_>, _>>()?;
    let analysis = narx::resid(&file, &runs, &config)?;
    print!("{}", narx::resid_table(&file, &analysis));
    if let Some(dir) = &args.plot {
        super::plot_dir(dir)?;
        for path in narx::plot::residual_figures(&file.spec, &analysis, dir)? {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}
