//! Figures, each written as SVG and PNG: measured outputs against k-step and free-run
//! predictions with the residuals over time ([`evaluation_figures`], `narx evaluate
//! --plot`), the residual correlation tests with their 95 % band ([`residual_figures`]), and
//! an identification's front, error against complexity with each member's origin and the
//! chosen member marked ([`front_figures`], `narx fit --plot`).
//!
//! A figure is rendered into memory by plotters (the SVG as text, the PNG as an RGB buffer
//! encoded by the `image` crate) and written atomically ([`crate::write_atomic`]). Text is
//! drawn in DejaVu Sans embedded from `fixtures/fonts` (as `xtask`'s figures), so a machine
//! without fonts or graphics libraries draws the same figures.

use std::path::{Path, PathBuf};
use std::sync::Once;

use mggp::narx::identify::{IdentifiedSystem, Origin};
use mggp::narx::residuals::ResidualAnalysis;
use mggp::narx::{Metrics, NarxRun, NarxSpec};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::Error;
use crate::model_file::NarxModelFile;

/// The pixel size of one panel of a figure.
const PANEL: (u32, u32) = (1000, 320);

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../../fixtures/fonts/DejaVuSans.ttf");
        // Registration fails only on unparsable bytes: a broken checkout, caught by the tests.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

/// One figure in memory.
struct Rendered {
    svg: String,
    rgb: Vec<u8>,
    size: (u32, u32),
}

fn plot_err<E: std::fmt::Debug>(stem: &Path) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Plot {
        path: stem.with_extension("svg"),
        reason: format!("{e:?}"),
    }
}

/// Draws `$draw(area, args…)` once into an SVG string and once into an RGB buffer.
macro_rules! render {
    ($stem:expr, $size:expr, $draw:ident($($arg:expr),*)) => {{
        let (w, h) = $size;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
            $draw(&root, $stem, $($arg),*)?;
            root.present().map_err(plot_err($stem))?;
        }
        let mut rgb = vec![255u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            $draw(&root, $stem, $($arg),*)?;
            root.present().map_err(plot_err($stem))?;
        }
        Rendered { svg, rgb, size: (w, h) }
    }};
}

/// Writes `stem.svg` and `stem.png`; the two paths.
fn write(stem: &Path, figure: &Rendered) -> Result<Vec<PathBuf>, Error> {
    use image::ImageEncoder as _;
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    crate::write_atomic(&svg, figure.svg.as_bytes())?;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(
            &figure.rgb,
            figure.size.0,
            figure.size.1,
            image::ColorType::Rgb8,
        )
        .map_err(plot_err(stem))?;
    crate::write_atomic(&png, &bytes)?;
    Ok(vec![svg, png])
}

/// A file-name part from a run or channel name: ASCII letters, digits, `-` and `_` kept,
/// anything else `_`.
fn file_part(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() { "_".into() } else { s }
}

const BLACK_: RGBColor = RGBColor(0, 0, 0);
const RED_: RGBColor = RGBColor(214, 39, 40);
const BLUE_: RGBColor = RGBColor(31, 119, 180);
const GREEN_: RGBColor = RGBColor(44, 160, 44);
const PURPLE_: RGBColor = RGBColor(148, 103, 189);
const GREY_: RGBColor = RGBColor(128, 128, 128);

/// `(min, max)` of the finite values, widened by 5 % (and to a unit range around a constant).
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

/// One line of a time-series panel: `(x, y)` points, NaN breaking the line.
struct Line {
    label: String,
    points: Vec<(f64, f64)>,
    colour: RGBColor,
}

struct Panel {
    title: String,
    x_label: String,
    y_label: String,
    lines: Vec<Line>,
}

fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    stem: &Path,
    title: &str,
    panels: &[Panel],
) -> Result<(), Error> {
    let err = plot_err(stem);
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(&err)?;
    for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let (x0, x1) = padded_range(
            panel
                .lines
                .iter()
                .flat_map(|l| l.points.iter().map(|p| p.0)),
        );
        let (y0, y1) = padded_range(
            panel
                .lines
                .iter()
                .flat_map(|l| l.points.iter().map(|p| p.1)),
        );
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .light_line_style(WHITE)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(&err)?;
        for line in &panel.lines {
            let colour = line.colour;
            let mut first = true;
            for segment in line
                .points
                .split(|p| !(p.0.is_finite() && p.1.is_finite()))
                .filter(|s| !s.is_empty())
            {
                let series = chart
                    .draw_series(LineSeries::new(
                        segment.iter().copied(),
                        colour.stroke_width(1),
                    ))
                    .map_err(&err)?;
                if std::mem::take(&mut first) {
                    series.label(line.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK_)
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(&err)?;
    }
    Ok(())
}

/// A legend label `name (FIT f %, RMS r)` of the finite predictions of `measured`.
/// The legend of a prediction: FIT % and RMS over its samples at times `≥ skip` (`first` is
/// the time of `predicted[0]`), saying from which sample when that drops any.
fn scored(name: &str, measured: &[f64], predicted: &[f64], first: usize, skip: usize) -> String {
    let drop = skip.saturating_sub(first).min(predicted.len());
    let (y, p): (Vec<f64>, Vec<f64>) = measured[drop.min(measured.len())..]
        .iter()
        .zip(&predicted[drop..])
        .filter(|(_, p)| p.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip();
    if y.is_empty() {
        return format!("{name} (diverged)");
    }
    let m = Metrics::of(&y, &p);
    let from = if drop > 0 {
        format!(" from sample {skip}")
    } else {
        String::new()
    };
    format!(
        "{name} (FIT {:.1} %, RMS {:.4}{from})",
        m.fit_percent,
        m.mse.sqrt()
    )
}

/// For every run and every output of `file`: a figure `DIR/run<i>-<output>.{svg,png}` (`i`
/// the run's 1-based position in `runs`, its name in the title) with
/// the measured output against its `k`-step and free-run predictions (legend: FIT % and RMS
/// over the run's predicted samples from sample `skip` on, as `narx evaluate --skip` scores
/// them) and, below, both residuals over time; the time axis is
/// in seconds when the file has a sample time, in samples otherwise. Returns the paths
/// written, SVG then PNG per figure.
///
/// # Errors
/// The prediction's errors, [`Error::Plot`] when drawing fails, and the writes' errors.
///
/// # Examples
/// ```
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
/// use narx::{ModelKind, NarxModelFile, NarxStoredModel};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let g = |v| gp_core::Tree::leaf(gp_core::Symbol::Var(v));
/// let file = NarxModelFile { kind: ModelKind::Mggp, spec, sample_time: Some(0.1),
///     models: vec![NarxStoredModel { output: 0, model: Model::new(vec![g(0), g(1)], 0.0,
///     vec![1.0, 0.5]), metrics: Default::default(), origin: None }], members: vec![],
///     settings: serde_json::Value::Null, divergence_bounds: None, divergence_factor: 10.0 };
/// let u: Vec<f64> = (0..100).map(|k| (k as f64 * 0.3).sin()).collect();
/// let mut y = vec![0.0; 100];
/// for k in 1..100 { y[k] = 0.5 * y[k - 1] + u[k - 1]; }
/// let run = NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] };
/// let dir = tempfile::tempdir().unwrap();
/// let written = narx::plot::evaluation_figures(&file, &[run], 10, 0, dir.path()).unwrap();
/// assert_eq!(written.len(), 2);
/// assert!(written[1].ends_with("run1-y.png"));
/// ```
pub fn evaluation_figures(
    file: &NarxModelFile,
    runs: &[NarxRun],
    k: usize,
    skip: usize,
    dir: &Path,
) -> Result<Vec<PathBuf>, Error> {
    register_font();
    let predictor = file.ensemble()?;
    let (ts, x_label) = match file.sample_time {
        Some(t) => (t, "t [s]".to_string()),
        None => (1.0, "sample k".to_string()),
    };
    let mut written = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        let ahead = predictor.k_step(run, k)?;
        let free = predictor.simulate(run)?;
        for (slot, stored) in file.models.iter().enumerate() {
            let name = &file.spec.outputs()[stored.output].name;
            let y = &run.outputs[stored.output];
            let at = |first: usize, values: &[f64]| -> Vec<(f64, f64)> {
                values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| ((first + i) as f64 * ts, *v))
                    .collect()
            };
            let resid = |first: usize, values: &[f64]| -> Vec<(f64, f64)> {
                values
                    .iter()
                    .enumerate()
                    .map(|(i, v)| ((first + i) as f64 * ts, y[first + i] - v))
                    .collect()
            };
            let (ka, fr) = (&ahead.values[slot], &free.values[slot]);
            let k_label = format!("{k}-step");
            let panels = [
                Panel {
                    title: format!("{name}: measured and predicted"),
                    x_label: x_label.clone(),
                    y_label: name.clone(),
                    lines: vec![
                        Line {
                            label: "measured".into(),
                            points: at(0, y),
                            colour: BLACK_,
                        },
                        Line {
                            label: scored(
                                &k_label,
                                ahead.measured(run, slot),
                                ka,
                                ahead.first,
                                skip,
                            ),
                            points: at(ahead.first, ka),
                            colour: RED_,
                        },
                        Line {
                            label: scored(
                                "free run",
                                free.measured(run, slot),
                                fr,
                                free.first,
                                skip,
                            ),
                            points: at(free.first, fr),
                            colour: BLUE_,
                        },
                    ],
                },
                Panel {
                    title: format!("{name}: residuals (measured − predicted)"),
                    x_label: x_label.clone(),
                    y_label: format!("{name} residual"),
                    lines: vec![
                        Line {
                            label: format!("{k_label} residual"),
                            points: resid(ahead.first, ka),
                            colour: RED_,
                        },
                        Line {
                            label: "free-run residual".into(),
                            points: resid(free.first, fr),
                            colour: BLUE_,
                        },
                    ],
                },
            ];
            let stem = dir.join(format!("run{}-{}", r + 1, file_part(name)));
            let title = format!("run {}, output {name}", run.name);
            let figure = render!(
                &stem,
                (PANEL.0, 60 + PANEL.1 * 2),
                draw_panels(&title, &panels)
            );
            written.extend(write(&stem, &figure)?);
        }
    }
    Ok(written)
}

fn draw_correlations<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    stem: &Path,
    title: &str,
    spec: &NarxSpec,
    analysis: &ResidualAnalysis,
    output: usize,
) -> Result<(), Error> {
    let err = plot_err(stem);
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(&err)?;
    let tests: Vec<_> = analysis
        .tests
        .iter()
        .filter(|t| t.output == output)
        .collect();
    let band = analysis.band;
    for (area, t) in root.split_evenly((tests.len(), 1)).iter().zip(&tests) {
        let input = t.input.map_or("u", |i| spec.inputs()[i].name.as_str());
        let (l0, l1) = (
            *t.lags.first().unwrap_or(&0) as f64 - 0.5,
            *t.lags.last().unwrap_or(&0) as f64 + 0.5,
        );
        let top = t
            .values
            .iter()
            .map(|v| v.abs())
            .fold(2.0 * band, f64::max)
            .min(1.0)
            * 1.1;
        let verdict = if t.passes { "pass" } else { "FAIL" };
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{}: {} of {} lags outside ±{band:.4} (allowed {}), max |φ| {:.3}, {verdict}",
                    t.kind.symbol(input),
                    t.outside,
                    t.tested,
                    t.allowed,
                    t.max_abs
                ),
                ("sans-serif", 15),
            )
            .margin(8)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(l0..l1, -top..top)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("lag τ")
            .y_desc("correlation")
            .light_line_style(WHITE)
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(&err)?;
        let colour = if t.passes { BLUE_ } else { RED_ };
        chart
            .draw_series(t.lags.iter().zip(&t.values).map(|(&lag, &v)| {
                PathElement::new(
                    vec![(lag as f64, 0.0), (lag as f64, v)],
                    colour.stroke_width(3),
                )
            }))
            .map_err(&err)?;
        for b in [band, -band] {
            let s = chart
                .draw_series(LineSeries::new([(l0, b), (l1, b)], GREY_.stroke_width(1)))
                .map_err(&err)?;
            if b > 0.0 {
                s.label("95 % band ±1.96/√N").legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], GREY_.stroke_width(1))
                });
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK_)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(&err)?;
    }
    Ok(())
}

/// For every output of `analysis`: a figure `DIR/residual-tests-<output>.{svg,png}` with one
/// panel per correlation test (stems per lag, blue when the test passes, red when it
/// fails, and the 95 % band). Returns the paths written.
///
/// # Errors
/// [`Error::Plot`] when drawing fails, and the writes' errors.
pub fn residual_figures(
    spec: &NarxSpec,
    analysis: &ResidualAnalysis,
    dir: &Path,
) -> Result<Vec<PathBuf>, Error> {
    register_font();
    let mut outputs: Vec<usize> = analysis.tests.iter().map(|t| t.output).collect();
    outputs.dedup();
    let mut written = Vec::new();
    for o in outputs {
        let panels = analysis.tests.iter().filter(|t| t.output == o).count() as u32;
        let name = &spec.outputs()[o].name;
        let stem = dir.join(format!("residual-tests-{}", file_part(name)));
        let title = format!(
            "residual tests of {name}: N = {}, L = {}",
            analysis.samples, analysis.config.max_lag
        );
        let figure = render!(
            &stem,
            (PANEL.0, 60 + 230 * panels),
            draw_correlations(&title, spec, analysis, o)
        );
        written.extend(write(&stem, &figure)?);
    }
    Ok(written)
}

/// The error a front figure plots for a member: the validation free-run RMS when every
/// member has one, else the training objective.
fn front_error(system: &IdentifiedSystem, output: usize) -> (Vec<f64>, &'static str) {
    let front = &system.outputs[output].front;
    if front.iter().all(|m| m.validation_free_run_rms.is_some()) {
        (
            front
                .iter()
                .map(|m| m.validation_free_run_rms.unwrap_or(f64::NAN))
                .collect(),
            "validation free-run RMS",
        )
    } else {
        (
            front.iter().map(|m| m.horizon_mse).collect(),
            "training objective (MSE)",
        )
    }
}

fn draw_front<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    stem: &Path,
    title: &str,
    system: &IdentifiedSystem,
    output: usize,
) -> Result<(), Error> {
    let err = plot_err(stem);
    root.fill(&WHITE).map_err(&err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(&err)?;
    let found = &system.outputs[output];
    let (errors, what) = front_error(system, output);
    // Log scale: an exact member (error 0) is drawn on the axis's floor, the smallest
    // positive error over 1.3 (or 1e-12 when none is positive); a diverged one is left out.
    let positive = errors
        .iter()
        .filter(|e| e.is_finite() && **e > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), e| {
            (a.min(*e), b.max(*e))
        });
    let (lo, hi) = if positive.0.is_finite() {
        (positive.0 / 1.3, positive.1 * 1.3)
    } else {
        (1e-12, 1.0)
    };
    let points: Vec<(f64, f64, Origin)> = found
        .front
        .iter()
        .zip(&errors)
        .filter(|(_, e)| e.is_finite())
        .map(|(m, e)| (m.complexity as f64, e.max(lo), m.origin))
        .collect();
    let (x0, x1) = padded_range(points.iter().map(|p| p.0));
    let mut chart = ChartBuilder::on(&root)
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(90)
        .build_cartesian_2d(x0.max(0.0)..x1, (lo..hi).log_scale())
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("complexity (nodes)")
        .y_desc(what)
        .light_line_style(WHITE)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(&err)?;
    for (origin, colour, label) in [
        (Origin::Evolved, BLUE_, "evolved"),
        (Origin::Frols, GREEN_, "FROLS candidate"),
        (Origin::Hybrid, PURPLE_, "hybrid (FROLS + evolved)"),
    ] {
        let mine: Vec<(f64, f64)> = points
            .iter()
            .filter(|p| p.2 == origin)
            .map(|p| (p.0, p.1))
            .collect();
        if mine.is_empty() {
            continue;
        }
        chart
            .draw_series(
                mine.iter()
                    .map(|&(x, y)| Circle::new((x, y), 5, colour.filled())),
            )
            .map_err(&err)?
            .label(label)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.filled()));
    }
    let c = found.chosen();
    let ce = errors[found.chosen].max(lo);
    if ce.is_finite() {
        chart
            .draw_series(std::iter::once(Circle::new(
                (c.complexity as f64, ce),
                10,
                RED_.stroke_width(2),
            )))
            .map_err(&err)?
            .label("chosen")
            .legend(|(x, y)| Circle::new((x + 10, y), 7, RED_.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK_)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(&err)?;
    Ok(())
}

/// For every output of an MGGP identification: a figure `DIR/front-<output>.{svg,png}` of its
/// final front, the error (the validation free-run RMS when validation runs were given, the
/// training objective otherwise; log scale, an exact member on the axis's floor) against
/// complexity, each member coloured by
/// its origin (evolved, FROLS candidate, hybrid) and the chosen member ringed in red.
/// Returns the paths written.
///
/// # Errors
/// [`Error::Plot`] when drawing fails, and the writes' errors.
pub fn front_figures(
    spec: &NarxSpec,
    system: &IdentifiedSystem,
    dir: &Path,
) -> Result<Vec<PathBuf>, Error> {
    register_font();
    let mut written = Vec::new();
    for (o, found) in system.outputs.iter().enumerate() {
        let name = &spec.outputs()[found.output].name;
        let stem = dir.join(format!("front-{}", file_part(name)));
        let title = format!(
            "{name}: final front ({} members), chosen complexity {}",
            found.front.len(),
            found.chosen().complexity
        );
        let figure = render!(&stem, (900, 600), draw_front(&title, system, o));
        written.extend(write(&stem, &figure)?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::scored;

    /// The legend scores the samples `narx evaluate --skip` scores: from `skip` on, counted
    /// from the time of the first prediction, and says so.
    #[test]
    fn legend_scores_from_the_skip() {
        let measured = [0.0, 0.0, 1.0, 2.0, 3.0];
        let predicted = [5.0, 5.0, 1.0, 2.0, 4.0];
        // Predictions start at time 1: skip 3 drops the first two.
        let tail = scored("free run", &measured, &predicted, 1, 3);
        assert!(tail.ends_with("RMS 0.5774 from sample 3)"), "{tail}");
        // A skip before the first prediction drops nothing and is not mentioned.
        let all = scored("free run", &measured, &predicted, 1, 0);
        assert!(all.ends_with("RMS 3.1937)"), "{all}");
        assert_eq!(
            scored("x", &measured, &predicted, 3, 2),
            all.replace("free run", "x")
        );
    }
}
