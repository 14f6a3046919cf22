//! The bad-input corpus (`fixtures/bad-inputs/`): every run file, data set, stand log and
//! stand configuration there is refused with the error its line in `expected.tsv` names.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crane_model::stand::{StandConfig, read_log_str};
use crane_model::{DataSet, Run};

/// One line of `expected.tsv`.
pub struct Case {
    pub kind: String,
    pub path: String,
    pub expected: String,
    pub config: Option<String>,
}

pub fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/bad-inputs")
}

pub fn cases() -> Vec<Case> {
    let text = std::fs::read_to_string(corpus_dir().join("expected.tsv")).unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            assert!((3..=4).contains(&f.len()), "bad manifest line {l:?}");
            Case {
                kind: f[0].into(),
                path: f[1].into(),
                expected: f[2].into(),
                config: f.get(3).map(|c| (*c).to_owned()),
            }
        })
        .collect()
}

fn read(name: &str) -> String {
    std::fs::read_to_string(corpus_dir().join(name)).unwrap()
}

/// The error the crate gives for a case, or `None` if it is not a crane-model case.
fn error_of(case: &Case) -> Option<Result<(), crane_model::Error>> {
    let config = || match &case.config {
        Some(c) => StandConfig::from_json(&read(c), c).unwrap(),
        None => StandConfig::default(),
    };
    Some(match case.kind.as_str() {
        "run" => Run::from_csv(&read(&case.path), &case.path).map(drop),
        "dataset" => DataSet::load(&corpus_dir().join(&case.path)).map(drop),
        "stand-log" => read_log_str(&read(&case.path), &case.path, &config()).map(drop),
        "stand-meta" => read_log_str(&read(&case.path), &case.path, &config()).and_then(|log| {
            log.meta_number("l", "metres")?;
            log.meta_number("m", "kilograms")?;
            Ok(())
        }),
        "stand-config" => StandConfig::from_json(&read(&case.path), &case.path).map(drop),
        _ => return None,
    })
}

#[test]
fn every_bad_input_gives_its_error() {
    let mut failures = Vec::new();
    let mut checked = 0;
    for case in cases() {
        let Some(result) = error_of(&case) else {
            continue;
        };
        checked += 1;
        match result {
            Ok(()) => failures.push(format!("{}: accepted", case.path)),
            Err(e) => {
                let shown = e.to_string();
                if !shown.contains(&case.expected) {
                    failures.push(format!(
                        "{}:\n  got      {shown}\n  expected {}",
                        case.path, case.expected
                    ));
                }
                // Short enough to read, whatever the input.
                assert!(shown.len() < 600, "{}: {} bytes", case.path, shown.len());
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n"));
    assert!(checked >= 50, "only {checked} crane-model cases");
}

/// Every file of the corpus is a case (or a configuration a case names), and every case's
/// file exists: the corpus and its manifest stay in step.
#[test]
fn the_corpus_and_its_manifest_agree() {
    let cases = cases();
    let mut listed: BTreeSet<String> = BTreeSet::new();
    for c in &cases {
        let top = c.path.split('/').next().unwrap().to_owned();
        assert!(corpus_dir().join(&c.path).exists(), "{} is missing", c.path);
        listed.insert(top);
        listed.extend(c.config.clone());
    }
    listed.insert("expected.tsv".into());
    let present: BTreeSet<String> = std::fs::read_dir(corpus_dir())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    let unlisted: Vec<_> = present.difference(&listed).collect();
    assert!(unlisted.is_empty(), "not in expected.tsv: {unlisted:?}");
}
