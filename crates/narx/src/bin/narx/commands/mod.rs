//! The subcommands of `narx`, one file each: its clap `Args` and an `exec`.

pub mod evaluate;
pub mod export;
pub mod fit;
pub mod predict;
pub mod resid;

use anyhow::Result;
use narx::{DataArg, NarxModelFile};

/// Parses DATA arguments (no file is opened).
pub fn parse_data(args: &[String]) -> Result<Vec<DataArg>> {
    Ok(args
        .iter()
        .map(|a| DataArg::parse(a))
        .collect::<Result<_, _>>()?)
}

/// Reads the model file `path`; every error names it.
pub fn load_model(path: &std::path::Path) -> Result<NarxModelFile> {
    narx::cli::load_model(path, NarxModelFile::load)
}

/// Says on standard error when the model file `path` has no divergence bounds.
pub fn note_without_bounds(path: &std::path::Path, file: &NarxModelFile) {
    if file.divergence_bounds.is_none() {
        narx::cli::note_without_bounds(path);
    }
}

/// Creates the figure folder `dir` (and its parents) if missing; an error names it.
pub fn plot_dir(dir: &std::path::Path) -> Result<()> {
    use anyhow::Context as _;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--plot {}: cannot create the folder", dir.display()))
}
