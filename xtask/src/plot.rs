//! Figures for the reproduction: time series of predictions against measurements (the paper's
//! Figures 5–18) and Pareto fronts, each written as SVG and PNG with plotters.
//!
//! Text is drawn with DejaVu Sans embedded from `fixtures/fonts`, so figures render the same on
//! a machine without any system fonts.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // Registration only fails on unparsable font bytes, which would be a broken checkout.
        let bytes: &'static [u8] = include_bytes!("../../fixtures/fonts/DejaVuSans.ttf");
        if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_err() {
            panic!("fixtures/fonts/DejaVuSans.ttf is not a valid font");
        }
    });
}

/// Draws one figure twice, into `stem.svg` and `stem.png`: the drawing functions are generic
/// over the backend, and the two backends are different types.
macro_rules! svg_and_png {
    ($stem:expr, $size:expr, $draw:ident($($arg:expr),*)) => {{
        let svg = sibling($stem, "svg");
        let png = sibling($stem, "png");
        $draw(SVGBackend::new(&svg, $size).into_drawing_area(), $($arg),*)
            .with_context(|| format!("drawing {}", svg.display()))?;
        $draw(BitMapBackend::new(&png, $size).into_drawing_area(), $($arg),*)
            .with_context(|| format!("drawing {}", png.display()))?;
    }};
}

/// One line of a time-series panel.
pub struct Line<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Samples, one per time step.
    pub values: &'a [f64],
    /// Colour index into the palette (0 = measured in black).
    pub colour: usize,
}

/// A panel: several lines over the same time axis.
pub struct Panel<'a> {
    /// Title above the panel.
    pub title: String,
    /// Y-axis label with unit.
    pub y_label: &'a str,
    /// Lines to draw.
    pub lines: Vec<Line<'a>>,
}

const PALETTE: [RGBColor; 5] = [
    RGBColor(0, 0, 0),
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Writes a stack of time-series panels (sharing the time axis, sample time `ts`) to
/// `stem.svg` and `stem.png`.
pub fn time_series(stem: &Path, title: &str, ts: f64, panels: &[Panel<'_>]) -> Result<()> {
    register_font();
    let height = 60 + 300 * panels.len() as u32;
    svg_and_png!(stem, (1000, height), draw_series(title, ts, panels));
    Ok(())
}

fn draw_series<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    ts: f64,
    panels: &[Panel<'_>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let n = panel
            .lines
            .iter()
            .map(|l| l.values.len())
            .max()
            .unwrap_or(0);
        let (lo, hi) = finite_range(panel.lines.iter().flat_map(|l| l.values.iter().copied()));
        let pad = 0.05 * (hi - lo).max(1e-12);
        let t_end = (n.max(2) - 1) as f64 * ts;
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(panel.y_label)
            .light_line_style(WHITE)
            .draw()
            .map_err(err)?;
        for line in &panel.lines {
            let colour = PALETTE[line.colour % PALETTE.len()];
            // Non-finite samples (a prediction without enough history) break the line.
            let mut segment: Vec<(f64, f64)> = Vec::new();
            let mut segments = Vec::new();
            for (k, &v) in line.values.iter().enumerate() {
                if v.is_finite() {
                    segment.push((k as f64 * ts, v));
                } else if !segment.is_empty() {
                    segments.push(std::mem::take(&mut segment));
                }
            }
            if !segment.is_empty() {
                segments.push(segment);
            }
            let mut first = true;
            for seg in segments {
                let series = chart
                    .draw_series(LineSeries::new(seg, colour.stroke_width(1)))
                    .map_err(err)?;
                if first {
                    series.label(line.label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                    first = false;
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// How the points of a [`FrontSeries`] are drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// Filled circles joined by a line (the evolved front).
    CirclesAndLine,
    /// Crosses joined by a dashed-looking thin line (a selection path).
    CrossesAndLine,
    /// Filled squares, not joined (single candidates).
    Squares,
}

/// One labelled set of (complexity, error) points of a front figure.
pub struct FrontSeries<'a> {
    /// Legend label.
    pub label: &'a str,
    /// The points; non-finite or non-positive errors are left out.
    pub points: Vec<(f64, f64)>,
    /// Colour index into the palette.
    pub colour: usize,
    /// How the points are drawn.
    pub marker: Marker,
}

/// Writes a front figure (complexity on x, error on a log y axis, every series on the same
/// axes, each in the legend) to `stem.svg` and `stem.png`; `chosen`, the chosen model's
/// point, is circled and labelled `chosen_label`.
pub fn pareto_front(
    stem: &Path,
    title: &str,
    series: &[FrontSeries<'_>],
    chosen: Option<((f64, f64), &str)>,
    y_label: &str,
) -> Result<()> {
    register_font();
    svg_and_png!(stem, (800, 500), draw_front(title, series, chosen, y_label));
    Ok(())
}

fn draw_front<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    series: &[FrontSeries<'_>],
    chosen: Option<((f64, f64), &str)>,
    y_label: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
    root.fill(&WHITE).map_err(err)?;
    let drawable = |&(c, e): &(f64, f64)| c.is_finite() && e.is_finite() && e > 0.0;
    let finite: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|s| {
            let mut p: Vec<(f64, f64)> = s.points.iter().copied().filter(drawable).collect();
            p.sort_by(|a, b| a.0.total_cmp(&b.0));
            p
        })
        .collect();
    let all = || finite.iter().flatten();
    let (c_lo, c_hi) = finite_range(all().map(|p| p.0));
    let (e_lo, e_hi) = finite_range(all().map(|p| p.1));
    let (e_lo, e_hi) = if e_lo > 0.0 {
        (e_lo, e_hi)
    } else {
        (1e-12, 1.0)
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(80)
        .build_cartesian_2d(
            (c_lo - 1.0)..(c_hi + 1.0),
            ((e_lo * 0.8)..(e_hi * 1.25)).log_scale(),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("complexity (nodes)")
        .y_desc(y_label)
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .draw()
        .map_err(err)?;
    for (s, points) in series.iter().zip(&finite) {
        let colour = PALETTE[s.colour % PALETTE.len()];
        if matches!(s.marker, Marker::CirclesAndLine | Marker::CrossesAndLine) {
            chart
                .draw_series(LineSeries::new(points.clone(), colour.stroke_width(1)))
                .map_err(err)?;
        }
        let drawn = match s.marker {
            Marker::CirclesAndLine => chart
                .draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                .map_err(err)?,
            Marker::CrossesAndLine => chart
                .draw_series(
                    points
                        .iter()
                        .map(|&p| Cross::new(p, 4, colour.stroke_width(2))),
                )
                .map_err(err)?,
            Marker::Squares => chart
                .draw_series(points.iter().map(|&p| {
                    EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], colour.filled())
                }))
                .map_err(err)?,
        };
        let drawn = drawn.label(s.label);
        match s.marker {
            Marker::CirclesAndLine => {
                drawn.legend(move |(x, y)| Circle::new((x + 10, y), 4, colour.filled()))
            }
            Marker::CrossesAndLine => {
                drawn.legend(move |(x, y)| Cross::new((x + 10, y), 4, colour.stroke_width(2)))
            }
            Marker::Squares => drawn.legend(move |(x, y)| {
                Rectangle::new([(x + 6, y - 4), (x + 14, y + 4)], colour.filled())
            }),
        };
    }
    if let Some((p, label)) = chosen
        && drawable(&p)
    {
        chart
            .draw_series(std::iter::once(Circle::new(
                p,
                7,
                PALETTE[1].stroke_width(3),
            )))
            .map_err(err)?
            .label(label)
            .legend(|(x, y)| Circle::new((x + 10, y), 5, PALETTE[1].stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// `stem` plus `.ext`; unlike `Path::with_extension` it keeps dots inside the stem
/// (`fig05_l0.9_m10` must not become `fig05_l0.svg`).
pub fn sibling(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Smallest and largest finite value (`(0, 1)` when there is none, so axes still build).
fn finite_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_svg_and_png_with_gaps_and_fronts() {
        let dir = std::env::temp_dir().join(format!("xtask-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let measured: Vec<f64> = (0..300).map(|k| (k as f64 * 0.05).sin()).collect();
        let mut predicted = measured.clone();
        predicted[..10].fill(f64::NAN);
        let stem = dir.join("series_l0.9");
        time_series(
            &stem,
            "test",
            0.1,
            &[Panel {
                title: "sway".into(),
                y_label: "α [rad]",
                lines: vec![
                    Line {
                        label: "measured",
                        values: &measured,
                        colour: 0,
                    },
                    Line {
                        label: "10-step",
                        values: &predicted,
                        colour: 1,
                    },
                ],
            }],
        )
        .unwrap();
        assert!(std::fs::metadata(sibling(&stem, "png")).unwrap().len() > 1000);
        let svg = std::fs::read_to_string(sibling(&stem, "svg")).unwrap();
        assert!(svg.contains("10-step"));
        let front = dir.join("front");
        let series = [
            FrontSeries {
                label: "evolved front",
                points: vec![(3.0, 1e-3), (10.0, 1e-5), (f64::NAN, 1.0)],
                colour: 2,
                marker: Marker::CirclesAndLine,
            },
            FrontSeries {
                label: "FROLS path (LS weights)",
                points: vec![(2.0, 1e-2), (8.0, 1e-4), (20.0, 0.0)],
                colour: 3,
                marker: Marker::CrossesAndLine,
            },
            FrontSeries {
                label: "FROLS candidate",
                points: vec![(12.0, 2e-5)],
                colour: 4,
                marker: Marker::Squares,
            },
        ];
        pareto_front(
            &front,
            "front",
            &series,
            Some(((10.0, 1e-5), "chosen model (evolved)")),
            "MSE",
        )
        .unwrap();
        assert!(std::fs::metadata(sibling(&front, "png")).unwrap().len() > 1000);
        let svg = std::fs::read_to_string(sibling(&front, "svg")).unwrap();
        for label in [
            "evolved front",
            "FROLS path (LS weights)",
            "FROLS candidate",
            "chosen model (evolved)",
        ] {
            assert!(svg.contains(label), "{label}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
