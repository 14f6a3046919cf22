//! Figures (`narx::plot` through `evaluate --plot`, `fit --plot`, `resid --plot`): every
//! PNG decodes to the expected size and is not blank, every SVG is well-formed XML.

use std::path::Path;

use crate::util::{NARX, narx_fit, s, sine_data};

/// Decodes `path` and checks its size and that its pixels are not all one colour.
fn check_png(path: &Path, width: u32, height: u32) {
    let bytes = std::fs::read(path).unwrap();
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{}",
        path.display()
    );
    let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
    assert_eq!(
        (img.width(), img.height()),
        (width, height),
        "{}",
        path.display()
    );
    let first = *img.get_pixel(0, 0);
    let other = img.pixels().filter(|p| **p != first).count();
    // Text, axes and lines: well over a percent of the picture is drawn.
    assert!(
        other * 100 > (width * height) as usize,
        "{}: only {other} pixels differ from the background",
        path.display()
    );
}

/// A tiny well-formedness check: one root, every start tag closed in order, comments and
/// the XML declaration skipped, attribute values quoted.
fn check_svg(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut stack: Vec<String> = Vec::new();
    let mut rest = text.as_str();
    let mut roots = 0;
    while let Some(at) = rest.find('<') {
        rest = &rest[at..];
        if rest.starts_with("<?") || rest.starts_with("<!--") {
            let end = if rest.starts_with("<?") { "?>" } else { "-->" };
            let close = rest.find(end).expect("unterminated declaration or comment");
            rest = &rest[close + end.len()..];
            continue;
        }
        // The tag ends at the first '>' outside quotes.
        let mut quote = None;
        let mut end = None;
        for (i, c) in rest.char_indices().skip(1) {
            match (quote, c) {
                (None, '"' | '\'') => quote = Some(c),
                (Some(q), c) if c == q => quote = None,
                (None, '>') => {
                    end = Some(i);
                    break;
                }
                _ => {}
            }
        }
        let end = end.unwrap_or_else(|| panic!("{}: unterminated tag", path.display()));
        let tag = &rest[1..end];
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack
                .pop()
                .unwrap_or_else(|| panic!("{}: stray </{name}>", path.display()));
            assert_eq!(open, name.trim(), "{}: mismatched tags", path.display());
        } else {
            let name: String = tag
                .chars()
                .take_while(|c| !c.is_whitespace() && *c != '/')
                .collect();
            assert!(!name.is_empty(), "{}: empty tag", path.display());
            if stack.is_empty() {
                roots += 1;
            }
            if !tag.ends_with('/') {
                stack.push(name);
            }
        }
        rest = &rest[end + 1..];
    }
    assert!(stack.is_empty(), "{}: unclosed {stack:?}", path.display());
    assert_eq!(roots, 1, "{}: expected one root element", path.display());
    assert!(text.contains("<svg"), "{}", path.display());
}

#[test]
fn evaluate_fit_and_resid_write_figures_that_open() {
    let dir = tempfile::tempdir().unwrap();
    let data = sine_data(dir.path(), "d.csv", 300, 1.0);
    let train = format!("{},u=u,y=y", s(&data));
    let model = dir.path().join("m.json");
    let figs = dir.path().join("figures");
    NARX.ok(&narx_fit(
        &train,
        &[
            "--validation",
            &train,
            "--population",
            "20",
            "--generations",
            "2",
            "--frols-candidate",
            "--out",
            s(&model),
            "--plot",
            s(&figs),
        ],
    ));
    check_png(&figs.join("front-y.png"), 900, 600);
    check_svg(&figs.join("front-y.svg"));
    let svg = std::fs::read_to_string(figs.join("front-y.svg")).unwrap();
    assert!(
        svg.contains("chosen") && svg.contains("complexity (nodes)"),
        "front legend"
    );
    // Each origin on the front has its legend entry (here the evolution's members only: the
    // FROLS candidate of this exact linear system is dominated).
    assert!(svg.contains("evolved"), "origins in the legend");

    NARX.ok(&[
        "evaluate",
        "--model",
        s(&model),
        "--data",
        &train,
        "--data",
        &train,
        "--plot",
        s(&figs),
    ]);
    for run in ["run1-y", "run2-y"] {
        check_png(&figs.join(format!("{run}.png")), 1000, 700);
        check_svg(&figs.join(format!("{run}.svg")));
    }
    let svg = std::fs::read_to_string(figs.join("run1-y.svg")).unwrap();
    assert!(
        svg.contains("10-step (FIT ") && svg.contains("free run (FIT "),
        "legend scores"
    );

    NARX.ok(&[
        "resid",
        "--model",
        s(&model),
        "--data",
        &train,
        "--plot",
        s(&figs),
    ]);
    check_png(&figs.join("residual-tests-y.png"), 1000, 60 + 230 * 5);
    check_svg(&figs.join("residual-tests-y.svg"));

    // --plot is refused where there is no front to draw, before anything is fitted.
    let arx = dir.path().join("arx.json");
    NARX.fails_with(
        &narx_fit(
            &train,
            &["--method", "arx", "--out", s(&arx), "--plot", s(&figs)],
        ),
        "--plot needs --method mggp",
    );
    assert!(!arx.exists());
    // A figure folder that is a file is a clear error.
    NARX.fails_with(
        &[
            "evaluate",
            "--model",
            s(&model),
            "--data",
            &train,
            "--plot",
            s(&model),
        ],
        "cannot create the folder",
    );
}

/// `fit --report DIR`: report.md has every section, every figure it shows exists and opens,
/// and every figure written in DIR is named in it.
#[test]
fn fit_report_names_every_figure_it_shows() {
    let dir = tempfile::tempdir().unwrap();
    let data = sine_data(dir.path(), "d.csv", 300, 1.0);
    let train = format!("{}:0..200,u=u,y=y", s(&data));
    let validation = format!("{}:200..300,u=u,y=y", s(&data));
    for method in ["mggp", "arx"] {
        let model = dir.path().join(format!("{method}.json"));
        let out = dir.path().join(format!("report-{method}"));
        NARX.ok(&narx_fit(
            &train,
            &[
                "--validation",
                &validation,
                "--method",
                method,
                "--population",
                "20",
                "--generations",
                "2",
                "--out",
                s(&model),
                "--report",
                s(&out),
            ],
        ));
        let md = std::fs::read_to_string(out.join("report.md")).unwrap();
        for section in [
            "## Data",
            "## Settings that differ from the defaults",
            "## Chosen equations",
            "## Scores",
            "## Residual tests",
            "## Figures",
            "$$",
            "training data",
            "validation data",
        ] {
            assert!(md.contains(section), "{method}: {section} in\n{md}");
        }
        assert_eq!(md.contains("## Fronts"), method == "mggp", "{md}");
        if method == "mggp" {
            assert!(md.contains("- `mggp.population_size` = `20`"), "{md}");
            assert!(
                md.contains("| evolved |"),
                "origins in the front table:\n{md}"
            );
        }
        // Every image link exists and opens.
        let mut shown = 0;
        for link in md.split("](").skip(1) {
            let target = link.split(')').next().unwrap();
            let path = out.join(target);
            assert!(path.exists(), "{method}: {target} is shown but missing");
            if target.ends_with(".png") {
                let img = image::open(&path).unwrap();
                assert!(img.width() > 100 && img.height() > 100);
                shown += 1;
            }
        }
        assert!(shown >= 3, "{method}: {shown} figures shown");
        // Every figure written is named.
        let mut files = Vec::new();
        for entry in walk(&out) {
            let rel = entry
                .strip_prefix(&out)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            if rel != "report.md" {
                files.push(rel);
            }
        }
        assert!(!files.is_empty());
        for f in files {
            assert!(
                md.contains(&format!("`{f}`")),
                "{method}: {f} is not named in the report"
            );
        }
    }
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}
