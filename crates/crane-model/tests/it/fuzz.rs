//! Every parser of `crane-model` under arbitrary bytes and under mutations of valid files:
//! never a panic, errors of bounded length, and anything accepted is valid (finite, within
//! the documented limits).

use crane_model::stand::{Emulator, StandConfig, read_log_str};
use crane_model::{DataSet, MANIFEST, Role, Run};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Longest error message any input may produce (file name, position, two excerpts).
const MAX_MESSAGE: usize = 600;

fn valid_run() -> Run {
    Run {
        name: "fuzz-1".into(),
        ts: 0.1,
        l: 0.9,
        m: 10.0,
        u: vec![1.5, -2.0, 0.0, 3.25],
        x: vec![0.0, 0.001, 0.0025, 0.004],
        alpha: vec![0.0, -0.01, 0.02, 1e-300],
        dx: Some(vec![0.0, 0.1, 0.2, 0.3]),
        dalpha: Some(vec![0.0, -0.1, 0.0, 0.1]),
    }
}

fn valid_log() -> String {
    let emulator = Emulator::default();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let cmd: Vec<f64> = (0..24).map(|k| if k < 12 { 0.0 } else { 200.0 }).collect();
    emulator
        .emulate(&mut rng, "e", 1.0, 20.0, &cmd)
        .unwrap()
        .log
}

fn small_config() -> StandConfig {
    StandConfig {
        sway_zero_samples: 2,
        repair: crane_model::stand::RepairPolicy::InterpolateOne,
        ..StandConfig::default()
    }
}

/// One edit of a text: delete, duplicate or swap lines, cut it anywhere, or insert, delete
/// or replace bytes with ones that matter to the formats.
#[derive(Clone, Debug)]
enum Mutation {
    DeleteLine(prop::sample::Index),
    DuplicateLine(prop::sample::Index),
    SwapLines(prop::sample::Index, prop::sample::Index),
    Cut(prop::sample::Index),
    Insert(prop::sample::Index, &'static str),
    Delete(prop::sample::Index, usize),
    Replace(prop::sample::Index, &'static str),
}

const PIECES: &[&str] = &[
    ",",
    "\n",
    "#",
    ":",
    "-",
    ".",
    "e",
    "e308",
    "NaN",
    "inf",
    "0",
    "9",
    "99999999999999999999",
    " ",
    "\r\n",
    "é",
    "\"",
    "{",
    "}",
    "[",
    "]",
    "1e9",
    "-1e10",
    "9223372036854775807",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    let i = any::<prop::sample::Index>;
    let piece = || prop::sample::select(PIECES);
    prop_oneof![
        i().prop_map(Mutation::DeleteLine),
        i().prop_map(Mutation::DuplicateLine),
        (i(), i()).prop_map(|(a, b)| Mutation::SwapLines(a, b)),
        i().prop_map(Mutation::Cut),
        (i(), piece()).prop_map(|(a, p)| Mutation::Insert(a, p)),
        (i(), 1usize..6).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (i(), piece()).prop_map(|(a, p)| Mutation::Replace(a, p)),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<&str> = text.split_inclusive('\n').collect();
    let mut bytes = text.as_bytes().to_vec();
    let n = bytes.len();
    let by_line = matches!(
        m,
        Mutation::DeleteLine(_) | Mutation::DuplicateLine(_) | Mutation::SwapLines(..)
    );
    // An index into an empty collection is meaningless: an emptied text stays empty.
    if (by_line && lines.is_empty()) || (matches!(m, Mutation::Replace(..)) && n == 0) {
        return text.to_owned();
    }
    match m {
        Mutation::DeleteLine(i) => {
            lines.remove(i.index(lines.len()));
            return lines.concat();
        }
        Mutation::DuplicateLine(i) => {
            let k = i.index(lines.len());
            lines.insert(k, lines[k]);
            return lines.concat();
        }
        Mutation::SwapLines(a, b) => {
            let (a, b) = (a.index(lines.len()), b.index(lines.len()));
            lines.swap(a, b);
            return lines.concat();
        }
        Mutation::Cut(i) => bytes.truncate(i.index(n + 1)),
        Mutation::Insert(i, p) => {
            let at = i.index(n + 1);
            bytes.splice(at..at, p.bytes());
        }
        Mutation::Delete(i, len) => {
            let at = i.index(n + 1);
            bytes.drain(at..(at + len).min(n));
        }
        Mutation::Replace(i, p) => {
            let at = i.index(n);
            bytes.splice(at..(at + p.len()).min(n), p.bytes());
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn check_run(text: &str) -> Result<(), TestCaseError> {
    match Run::from_csv(text, "fuzz.csv") {
        Ok(run) => prop_assert!(run.validate().is_ok(), "accepted an invalid run {run:?}"),
        Err(e) => prop_assert!(e.to_string().len() <= MAX_MESSAGE, "{e}"),
    }
    Ok(())
}

fn check_log(text: &str, config: &StandConfig) -> Result<(), TestCaseError> {
    match read_log_str(text, "fuzz.log", config) {
        Ok(log) => {
            for v in log
                .x
                .iter()
                .chain(&log.alpha)
                .chain(&log.u)
                .chain(&log.time)
            {
                prop_assert!(v.is_finite(), "accepted a non-finite value");
            }
            prop_assert_eq!(log.x.len(), log.time.len());
            for key in ["l", "m", "name"] {
                if let Err(e) = log.meta_number(key, "units") {
                    prop_assert!(e.to_string().len() <= MAX_MESSAGE, "{e}");
                }
            }
        }
        Err(e) => prop_assert!(e.to_string().len() <= MAX_MESSAGE, "{e}"),
    }
    Ok(())
}

fn check_config(text: &str) -> Result<(), TestCaseError> {
    match StandConfig::from_json(text, "fuzz.json") {
        Ok(c) => prop_assert!(c.validate().is_ok()),
        Err(e) => prop_assert!(e.to_string().len() <= MAX_MESSAGE, "{e}"),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// Arbitrary bytes (read as the files are, lossy UTF-8) into every text parser.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        check_run(&text)?;
        check_log(&text, &StandConfig::default())?;
        check_log(&text, &small_config())?;
        check_config(&text)?;
    }

    /// Arbitrary text after a valid header reaches the row parsers.
    #[test]
    fn arbitrary_rows_never_panic(rows in "[-0-9.,eE#:\\n a-z]{0,300}") {
        let run_head = "# crane-model run 1\n# name: r\n# ts: 0.1\n# l: 1\n# m: 2\nk,u,x,alpha\n";
        check_run(&format!("{run_head}{rows}"))?;
        check_log(&format!("t,command,x_counts,alpha_counts\n{rows}"), &small_config())?;
    }

    /// Valid run files, stand logs and configurations after one to three edits.
    #[test]
    fn mutated_valid_files_never_panic(edits in prop::collection::vec(mutation(), 1..4)) {
        let mut run = valid_run().to_csv().unwrap();
        let mut log = valid_log();
        let mut config = StandConfig::default().to_json();
        for m in &edits {
            run = apply(&run, m);
            log = apply(&log, m);
            config = apply(&config, m);
        }
        check_run(&run)?;
        check_log(&log, &StandConfig::default())?;
        check_log(&log, &small_config())?;
        check_config(&config)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// A saved data set with its manifest edited: loaded (and then valid) or refused with a
    /// short error, never a panic.
    #[test]
    fn mutated_manifests_never_panic(edits in prop::collection::vec(mutation(), 1..4)) {
        let dir = tempfile::tempdir().unwrap();
        let mut set = DataSet::new("fuzz");
        set.push(Role::Train, valid_run()).unwrap();
        set.save(dir.path()).unwrap();
        let path = dir.path().join(MANIFEST);
        let mut text = std::fs::read_to_string(&path).unwrap();
        for m in &edits {
            text = apply(&text, m);
        }
        std::fs::write(&path, &text).unwrap();
        match DataSet::load(dir.path()) {
            Ok(set) => prop_assert!(set.validate().is_ok()),
            Err(e) => prop_assert!(e.to_string().len() <= MAX_MESSAGE + dir.path().as_os_str().len(), "{e}"),
        }
    }
}

/// Errors about huge inputs quote excerpts only: a 4 MB line gives a short message.
#[test]
fn huge_lines_give_short_errors() {
    let big = "1".repeat(4 << 20);
    let head = "# crane-model run 1\n# name: r\n# ts: 0.1\n# l: 1\n# m: 2\nk,u,x,alpha\n";
    for text in [
        format!("{big}\n"),
        format!("# crane-model run 1\n# name: {big}\n"),
        format!("# crane-model run 1\n# {big}: 1\n"),
        format!("{head}0,{big}x,0,0\n"),
        format!("{head}0,1,2,{big}"),
    ] {
        let e = Run::from_csv(&text, "big.csv").unwrap_err().to_string();
        assert!(e.len() <= MAX_MESSAGE, "{} bytes: {}", e.len(), &e[..200]);
    }
    for text in [
        format!("t,command,x_counts,{big}\n"),
        format!("t,command,x_counts,alpha_counts\n0,0,{big},0\n"),
        format!("# l: {big}\nt,command,x_counts,alpha_counts\n0,0,0,0\n"),
    ] {
        let config = StandConfig {
            sway_zero_samples: 1,
            ..StandConfig::default()
        };
        let e = match read_log_str(&text, "big.log", &config) {
            Err(e) => e,
            Ok(log) => log.meta_number("l", "metres").unwrap_err(),
        };
        assert!(
            e.to_string().len() <= MAX_MESSAGE,
            "{} bytes",
            e.to_string().len()
        );
    }
    let e = StandConfig::from_json(
        &format!("{{ \"columns\": {{ \"time\": \"{big},\" }} }}"),
        "c.json",
    )
    .unwrap_err()
    .to_string();
    assert!(e.len() <= MAX_MESSAGE, "{} bytes", e.len());
}
