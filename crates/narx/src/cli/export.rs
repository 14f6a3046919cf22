//! `export --format`: the formats both command lines write, parsed one way.

use anyhow::{Result, bail};

use crate::export::{self, Exportable, Language, WeightStyle};

/// What `export --format` writes: an equation or a one-step function in code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExportFormat {
    /// The equation as plain text (`text`).
    Text,
    /// A LaTeX equation with θ symbols and a table of the weights (`latex`).
    Latex,
    /// A LaTeX equation with the numeric weights, 5 significant digits (`latex-numeric`).
    LatexNumeric,
    /// A C99 function (`c`).
    C,
    /// A Rust function (`rust`).
    Rust,
    /// An IEC 61131-3 Structured Text function block (`st`).
    St,
}

impl ExportFormat {
    /// The formats with their names on the command line, in the order the help lists them.
    pub const ALL: [(&'static str, ExportFormat); 6] = [
        ("text", ExportFormat::Text),
        ("latex", ExportFormat::Latex),
        ("latex-numeric", ExportFormat::LatexNumeric),
        ("c", ExportFormat::C),
        ("rust", ExportFormat::Rust),
        ("st", ExportFormat::St),
    ];

    /// The format named `text` on the command line. Parsed here rather than by clap, so
    /// that a bad value (however long) is quoted short.
    ///
    /// # Errors
    /// `--format TEXT: expected text, latex, latex-numeric, c, rust or st`.
    ///
    /// # Examples
    /// ```
    /// use narx::cli::ExportFormat;
    /// assert_eq!(ExportFormat::parse("st").unwrap(), ExportFormat::St);
    /// let e = ExportFormat::parse("pdf").unwrap_err().to_string();
    /// assert_eq!(e, "--format pdf: expected text, latex, latex-numeric, c, rust or st");
    /// ```
    pub fn parse(text: &str) -> Result<ExportFormat> {
        match Self::ALL.iter().find(|(name, _)| *name == text) {
            Some((_, f)) => Ok(*f),
            None => bail!(
                "--format {}: expected text, latex, latex-numeric, c, rust or st",
                super::short(text)
            ),
        }
    }

    /// The programming language of a code format; `None` for the equations.
    pub fn language(self) -> Option<Language> {
        match self {
            ExportFormat::C => Some(Language::C),
            ExportFormat::Rust => Some(Language::Rust),
            ExportFormat::St => Some(Language::StructuredText),
            ExportFormat::Text | ExportFormat::Latex | ExportFormat::LatexNumeric => None,
        }
    }

    /// A line of text as a comment of this format (plain for `text`).
    pub fn comment(self, text: &str) -> String {
        match self {
            ExportFormat::Text => text.to_string(),
            ExportFormat::Latex | ExportFormat::LatexNumeric => format!("% {text}"),
            ExportFormat::C => format!("/* {text} */"),
            ExportFormat::Rust => format!("// {text}"),
            ExportFormat::St => format!("(* {text} *)"),
        }
    }

    /// `model` in this format; code formats as a function called `name`.
    ///
    /// # Errors
    /// The generators' [`crate::Error::Export`]: a number that is not finite, a name or a
    /// terminal identifier that would not compile.
    pub fn render(self, model: &impl Exportable, name: &str) -> Result<String, crate::Error> {
        Ok(match self {
            ExportFormat::Text => export::text(model),
            ExportFormat::Latex => export::latex(model, WeightStyle::Symbolic),
            ExportFormat::LatexNumeric => export::latex(model, WeightStyle::Numeric { digits: 5 }),
            ExportFormat::C => export::c(model, name)?,
            ExportFormat::Rust => export::rust(model, name)?,
            ExportFormat::St => export::structured_text(model, name)?,
        })
    }
}

/// Every model of the generic model file `file` (read from `path`, which errors name) in
/// `format`, as `narx export` prints it: one piece per model, each ending in a newline; an
/// ensemble starts with a comment saying the rule (the per-sample median of the members)
/// and a comment before each member. Code is one function per model, called `name` (default:
/// `narx_` and the output name made an identifier), `NAME_1`, `NAME_2`, … for the members of
/// an ensemble.
///
/// # Errors
/// A generator's error (a terminal whose identifier would not compile), naming the file and
/// the model.
pub fn export_file(
    file: &crate::NarxModelFile,
    path: &std::path::Path,
    format: ExportFormat,
    name: Option<&str>,
) -> Result<String> {
    use anyhow::Context as _;
    let count = file.members.len() + 1;
    let mut out = String::new();
    if file.is_ensemble() {
        out += &format.comment(&format!(
            "median ensemble of {count} members: the prediction is the per-sample median of \
             the members' predictions, each member iterated on its own output"
        ));
        out.push('\n');
    }
    for (index, m) in file
        .all_members()
        .enumerate()
        .flat_map(|(i, ms)| ms.iter().map(move |m| (i, m)))
    {
        if file.is_ensemble() {
            out += &format.comment(&format!("member {} of {count}:", index + 1));
            out.push('\n');
        }
        let view = crate::export::NarxExport {
            spec: &file.spec,
            output: m.output,
            model: &m.model,
        };
        let output = &file.spec.outputs()[m.output].name;
        let function = name.map_or_else(
            || {
                let ident: String = output
                    .chars()
                    .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
                    .collect();
                format!("narx_{ident}")
            },
            str::to_string,
        );
        // Each member's code is its own function: `NAME_1`, `NAME_2`, ...
        let function = if file.is_ensemble() {
            format!("{function}_{}", index + 1)
        } else {
            function
        };
        let text = format
            .render(&view, &function)
            .with_context(|| format!("{}: the model of {output}", path.display()))?;
        out += &text;
        out.push('\n');
    }
    Ok(out)
}
