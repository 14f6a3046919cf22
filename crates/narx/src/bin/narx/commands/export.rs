//! `narx export`: a model file's equations, or its one-step function as code.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use narx::cli::{ExportFormat, export_file};
use narx::export::check_function_name;

/// The arguments of `narx export`.
#[derive(clap::Args)]
pub struct Args {
    /// Model file.
    #[arg(long)]
    model: PathBuf,
    /// `text`, `latex` (θ symbols and a weights table), `latex-numeric`, `c`, `rust` or
    /// `st` (IEC 61131-3 Structured Text).
    #[arg(long, default_value = "text")]
    format: String,
    /// Function name of generated code (default: `narx_` and the output name, as an identifier).
    #[arg(long)]
    name: Option<String>,
}

/// Prints every model of the file; the format and a function name are checked before the
/// file is read.
pub fn exec(args: Args) -> Result<()> {
    let format = ExportFormat::parse(&args.format)?;
    if let (Some(name), Some(language)) = (&args.name, format.language()) {
        check_function_name(name, language).context("--name")?;
    }
    let file = super::load_model(&args.model)?;
    print!(
        "{}",
        export_file(&file, &args.model, format, args.name.as_deref())?
    );
    Ok(())
}
