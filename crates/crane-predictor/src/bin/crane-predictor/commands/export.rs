//! `crane-predictor export`: a crane model as equations or code.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use crane_predictor::Output;
use narx::cli::ExportFormat;
use narx::export::check_function_name;
use narx::{check_output, write_atomic};

/// The arguments of `crane-predictor export`.
#[derive(clap::Args)]
pub struct Args {
    /// The model file.
    #[arg(long)]
    model: PathBuf,
    /// What to write: `latex` (θ symbols and a weights table), `latex-numeric`, `text`, `c`
    /// (a C99 function), `rust` or `st` (an IEC 61131-3 Structured Text function block).
    #[arg(long)]
    format: String,
    /// Which model of the file (default: the first).
    #[arg(long)]
    output: Option<Output>,
    /// Function name (default: crane_position / crane_sway).
    #[arg(long)]
    name: Option<String>,
    /// Output file (default: standard output).
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Checks the flags and the output before reading, and writes one model of the file as the
/// format asks (to standard output by default).
pub fn exec(args: Args) -> Result<()> {
    if let Some(p) = &args.out {
        check_output("--out", p, &[("--model", &args.model)])?;
    }
    let format = ExportFormat::parse(&args.format)?;
    if let (Some(name), Some(language)) = (&args.name, format.language()) {
        check_function_name(name, language)?;
    }
    let model = &args.model;
    let file = super::load_model(model)?;
    let m = match args.output {
        Some(o) => file.model(o).with_context(|| {
            format!(
                "{}: no {o} model in the file (it has {:?})",
                model.display(),
                file.outputs()
            )
        })?,
        None => &file.models[0].model,
    };
    let name = args
        .name
        .unwrap_or_else(|| crane_predictor::default_function_name(m));
    let mut text = format.render(m, &name)?;
    if format == ExportFormat::Text {
        text.push('\n');
    }
    match &args.out {
        Some(p) => write_atomic(p, text.as_bytes())?,
        None => print!("{text}"),
    }
    Ok(())
}
