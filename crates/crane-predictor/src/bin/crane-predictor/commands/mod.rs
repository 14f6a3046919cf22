//! The subcommands of `crane-predictor`, one file each: its clap `Args` and an `exec`.

pub mod evaluate;
pub mod export;
pub mod fit;
pub mod import;
pub mod predict;
pub mod simulate;
pub mod stand_import;

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result, bail};
use crane_model::DataSet;
use crane_predictor::{ModelFile, Output};

/// Reads a data set; an error names its folder.
pub fn load_set(dir: &Path) -> Result<DataSet> {
    DataSet::load(dir).with_context(|| format!("reading data set {}", dir.display()))
}

/// Reads a model file; every error names it.
pub fn load_model(path: &Path) -> Result<ModelFile> {
    narx::cli::load_model(path, ModelFile::load)
}

/// Reads the model files `paths`, refusing a second model of an output over all of them:
/// two sway models side by side would be two columns, or two rows, of the same name.
pub fn load_models(paths: &[PathBuf]) -> Result<Vec<ModelFile>> {
    let files: Vec<ModelFile> = paths.iter().map(|p| load_model(p)).collect::<Result<_>>()?;
    let mut seen: Vec<(Output, &Path)> = Vec::new();
    for (file, path) in files.iter().zip(paths) {
        for m in &file.models {
            let output = m.model.output();
            if let Some((_, first)) = seen.iter().find(|(o, _)| *o == output) {
                bail!(
                    "--model {}: a second {output} model (the first is in {}); give one model \
                     of each output",
                    path.display(),
                    first.display()
                );
            }
            seen.push((output, path));
        }
    }
    Ok(files)
}

/// Says on standard error which model files have no divergence bounds (version-1 files),
/// so their predictions are judged against the range of each run predicted.
pub fn note_without_bounds(files: &[ModelFile], paths: &[PathBuf]) {
    for (file, path) in files.iter().zip(paths) {
        if file.divergence_bounds.is_none() {
            narx::cli::note_without_bounds(path);
        }
    }
}

/// A run constant or sample time given as `flag`: finite, > 0 and at most
/// [`crane_model::MAX_MAGNITUDE`], as a run file requires.
pub fn check_positive(flag: &str, v: f64, what: &str) -> Result<()> {
    if !(v.is_finite() && v > 0.0 && v <= crane_model::MAX_MAGNITUDE) {
        bail!(
            "{flag} {v:e}: expected a {what}, finite, > 0 and at most {:e}",
            crane_model::MAX_MAGNITUDE
        );
    }
    Ok(())
}
