//! The expression texts of the bad-input corpus (`fixtures/bad-inputs/`, kind `expression`
//! in `expected.tsv`) are refused with the error their line names.

use std::path::{Path, PathBuf};

use gp_core::PrimitiveSet;
use gp_core::text::parse_infix;

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/bad-inputs")
}

#[test]
fn every_bad_expression_gives_its_error() {
    let ps = PrimitiveSet::new(["x(k-1)", "u(k-1)", "a(k-1)", "1/l"]);
    let manifest = std::fs::read_to_string(corpus_dir().join("expected.tsv")).unwrap();
    let mut failures = Vec::new();
    let mut checked = 0;
    for line in manifest.lines().filter(|l| l.starts_with("expression\t")) {
        let fields: Vec<&str> = line.split('\t').collect();
        let (path, expected) = (fields[1], fields[2]);
        let text = std::fs::read_to_string(corpus_dir().join(path)).unwrap();
        let text = text.strip_suffix('\n').unwrap_or(&text);
        checked += 1;
        match parse_infix(text, &ps) {
            Ok(t) => failures.push(format!("{path}: accepted as {t:?}")),
            Err(e) => {
                let shown = e.to_string();
                if !shown.contains(expected) {
                    failures.push(format!(
                        "{path}:\n  got      {shown}\n  expected {expected}"
                    ));
                }
                assert!(shown.len() < 600, "{path}: {} bytes", shown.len());
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
    assert!(checked >= 10, "only {checked} expression cases");
}
