//! The fit report (`narx fit --report DIR`): one `report.md` that says what a fit produced —
//! the data, the settings that differ from the defaults, each output's front with the
//! members' origins, the chosen equations as text and LaTeX, the scores on every data set,
//! the residual tests, and the figures it draws beside it ([`crate::plot`]), each named.
//!
//! The Markdown is built in memory and written atomically ([`crate::write_atomic`]).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use mggp::narx::NarxRun;
use mggp::narx::identify::{IdentifiedSystem, Origin};
use mggp::narx::residuals::ResidualConfig;

use crate::error::Error;
use crate::export::{self, NarxExport, WeightStyle};
use crate::model_file::NarxModelFile;

/// One data set of a report: its role (`training`, `validation`, `test`) and its runs.
#[derive(Clone, Copy, Debug)]
pub struct ReportData<'a> {
    /// The role, also the folder of its figures.
    pub name: &'a str,
    /// The runs.
    pub runs: &'a [NarxRun],
}

/// What [`write_report`] reports on.
#[derive(Clone, Debug)]
pub struct Report<'a> {
    /// The fitted model file.
    pub file: &'a NarxModelFile,
    /// The identification's fronts (MGGP), if any.
    pub system: Option<&'a IdentifiedSystem>,
    /// The data sets, in the order reported; the residual tests use the last one.
    pub data: Vec<ReportData<'a>>,
    /// The settings that differ from the defaults (`path = value`, [`settings_diff`]).
    pub settings: Vec<(String, String)>,
    /// Samples at the start of each run left out of the scores.
    pub skip: usize,
}

/// Every leaf of `used` that differs from `defaults` (or is absent there), as
/// `(dotted.path, value)` in key order.
///
/// # Examples
/// ```
/// let d = serde_json::json!({"a": 1, "b": {"c": 2, "d": [1, 2]}});
/// let u = serde_json::json!({"a": 1, "b": {"c": 3, "d": [1, 2]}});
/// assert_eq!(narx::report::settings_diff(&d, &u), vec![("b.c".to_string(), "3".to_string())]);
/// ```
pub fn settings_diff(
    defaults: &serde_json::Value,
    used: &serde_json::Value,
) -> Vec<(String, String)> {
    fn walk(
        path: &str,
        d: Option<&serde_json::Value>,
        u: &serde_json::Value,
        out: &mut Vec<(String, String)>,
    ) {
        match u {
            serde_json::Value::Object(map) => {
                for (k, v) in map {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    walk(&p, d.and_then(|d| d.get(k)), v, out);
                }
            }
            _ if d != Some(u) => out.push((path.to_string(), u.to_string())),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", Some(defaults), used, &mut out);
    out
}

/// Writes `DIR/report.md` and the figures it shows (`DIR/front-<output>.*` with fronts,
/// `DIR/<data set>/run<i>-<output>.*`, `DIR/residual-tests-<output>.*`); returns every path
/// written, `report.md` last. Scores are k = 1, 10 and the free run after `skip` samples;
/// the residual tests (defaults of [`ResidualConfig`]) are on the last data set.
///
/// # Errors
/// The prediction's, the residual tests' and the figures' errors, and the writes'.
pub fn write_report(report: &Report<'_>, dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let file = report.file;
    let spec = &file.spec;
    let mut md = String::from("# Identification report\n\n");
    let mut written: Vec<PathBuf> = Vec::new();
    let rel = |p: &Path| {
        p.strip_prefix(dir)
            .unwrap_or(p)
            .to_string_lossy()
            .replace('\\', "/")
    };
    let _ = writeln!(
        md,
        "Model kind `{}`; inputs {}; outputs {}; sample time {}.\n",
        serde_json::to_value(file.kind)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        names(spec.inputs().iter().map(|c| (&c.name, &c.lags))),
        names(spec.outputs().iter().map(|c| (&c.name, &c.lags))),
        file.sample_time
            .map_or("not given".to_string(), |t| format!("{t} s"))
    );

    md.push_str(
        "## Data\n\n| data set | run | samples | channel ranges (min … max) |\n|---|---|---|---|\n",
    );
    for d in &report.data {
        for run in d.runs {
            let ranges: Vec<String> = spec
                .inputs()
                .iter()
                .zip(&run.inputs)
                .chain(spec.outputs().iter().zip(&run.outputs))
                .map(|(c, v)| {
                    let (lo, hi) = v
                        .iter()
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                            (a.min(*x), b.max(*x))
                        });
                    format!("{} {lo:.4} … {hi:.4}", c.name)
                })
                .collect();
            let _ = writeln!(
                md,
                "| {} | `{}` | {} | {} |",
                d.name,
                run.name.replace('|', "\\|"),
                run.len(),
                ranges.join("; ")
            );
        }
    }

    md.push_str("\n## Settings that differ from the defaults\n\n");
    if report.settings.is_empty() {
        md.push_str("None: every setting is its default.\n");
    } else {
        for (k, v) in &report.settings {
            let _ = writeln!(md, "- `{k}` = `{v}`");
        }
    }

    if let Some(system) = report.system {
        md.push_str("\n## Fronts\n\n");
        let fronts = crate::plot::front_figures(spec, system, dir)?;
        for (o, found) in system.outputs.iter().enumerate() {
            let name = &spec.outputs()[found.output].name;
            let _ = writeln!(
                md,
                "Output `{name}` (chosen: **#{}**):\n\n| # | complexity | objective | free-run RMS | validation free-run RMS | origin | equation |\n|---|---|---|---|---|---|---|",
                found.chosen
            );
            for (i, m) in found.front.iter().enumerate() {
                let eq = export::text(&NarxExport {
                    spec,
                    output: o,
                    model: &m.model,
                });
                let mark = if i == found.chosen { "**" } else { "" };
                let _ = writeln!(
                    md,
                    "| {mark}{i}{mark} | {} | {:.4e} | {:.4e} | {} | {} | `{}` |",
                    m.complexity,
                    m.horizon_mse,
                    m.free_run_rms,
                    m.validation_free_run_rms
                        .map_or("–".to_string(), |v| format!("{v:.4e}")),
                    origin(m.origin),
                    eq.replace('|', "\\|")
                );
            }
            md.push('\n');
        }
        for p in fronts
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "png"))
        {
            let _ = writeln!(
                md,
                "![front: error against complexity, origins coloured, the chosen member ringed]({})\n",
                rel(p)
            );
        }
        written.extend(fronts);
    }

    md.push_str("## Chosen equations\n\n");
    for m in &file.models {
        let view = NarxExport {
            spec,
            output: m.output,
            model: &m.model,
        };
        let _ = writeln!(
            md,
            "```text\n{}\n```\n\n$$\n{}\n$$\n",
            export::text(&view),
            export::latex(&view, WeightStyle::Numeric { digits: 6 }).trim()
        );
    }

    md.push_str("## Scores\n\n");
    let steps = [Some(1), Some(10), None];
    for d in &report.data {
        let e = crate::evaluate(file, d.runs, &steps, report.skip)?;
        let _ = writeln!(
            md,
            "{} data ({} runs, the first {} samples of each left out):\n\n| steps | output | RMS | FIT % | R² | diverged |\n|---|---|---|---|---|---|",
            d.name,
            d.runs.len(),
            report.skip
        );
        for s in &e.scores {
            let steps = s.steps.map_or("free".to_string(), |k| k.to_string());
            let name = &spec.outputs()[s.output].name;
            match &s.metrics {
                Some(m) => {
                    let _ = writeln!(
                        md,
                        "| {steps} | {name} | {:.6} | {:.2} | {:.4} | {} |",
                        m.mse.sqrt(),
                        m.fit_percent,
                        m.r_squared,
                        s.diverged
                    );
                }
                None => {
                    let _ = writeln!(md, "| {steps} | {name} | – | – | – | {} |", s.diverged);
                }
            }
        }
        md.push('\n');
        let sub = dir.join(d.name);
        std::fs::create_dir_all(&sub).map_err(|source| Error::Io {
            path: sub.clone(),
            source,
        })?;
        let figs = crate::plot::evaluation_figures(file, d.runs, 10, 0, &sub)?;
        for (p, run) in figs
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "png"))
            .zip(
                d.runs
                    .iter()
                    .flat_map(|r| std::iter::repeat_n(r, file.models.len())),
            )
        {
            let _ = writeln!(
                md,
                "![{} run `{}`: measured against the 10-step and free-run predictions, residuals below]({})\n",
                d.name,
                run.name,
                rel(p)
            );
        }
        written.extend(figs);
    }

    if let Some(last) = report.data.last() {
        let config = ResidualConfig::default();
        let analysis = crate::resid(file, last.runs, &config)?;
        let _ = writeln!(
            md,
            "## Residual tests\n\nOne-step residuals on the {} data:\n\n```text\n{}```\n",
            last.name,
            crate::resid_table(file, &analysis)
        );
        let figs = crate::plot::residual_figures(spec, &analysis, dir)?;
        for p in figs
            .iter()
            .filter(|p| p.extension().is_some_and(|e| e == "png"))
        {
            let _ = writeln!(
                md,
                "![residual correlation tests with the 95 % band]({})\n",
                rel(p)
            );
        }
        written.extend(figs);
    }

    md.push_str("## Figures\n\nEvery figure above, as SVG and PNG:\n\n");
    for p in &written {
        let _ = writeln!(md, "- `{}`", rel(p));
    }
    let path = dir.join("report.md");
    crate::write_atomic(&path, md.as_bytes())?;
    written.push(path);
    Ok(written)
}

fn origin(o: Origin) -> &'static str {
    match o {
        Origin::Evolved => "evolved",
        Origin::Frols => "FROLS candidate",
        Origin::Hybrid => "hybrid",
    }
}

fn names<'a>(chs: impl Iterator<Item = (&'a String, &'a Vec<usize>)>) -> String {
    let v: Vec<String> = chs
        .map(|(n, lags)| {
            let (a, b) = (
                lags.first().copied().unwrap_or(0),
                lags.last().copied().unwrap_or(0),
            );
            format!("`{n}` (lags {a}..{b})")
        })
        .collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}
