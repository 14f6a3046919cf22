//! The DATA argument of the `narx` command line, `FILE[:A..B][,NAME=COLUMN|NAME=VALUE …]`:
//! a CSV file with a header, optionally only its data rows `A..B` (0-based, end exclusive),
//! with channel `NAME` read from column `COLUMN` (default: the column named like the channel;
//! `#K` picks the column of 0-based index `K` when no column is named so) and run constant
//! `NAME` set to `VALUE`.
//!
//! [`DataArg::parse`] reads the text alone (no file is opened), so the command line can check
//! its outputs against the data files before any work; [`DataArg::load`] then reads the run a
//! [`NarxSpec`] needs. The file name cannot contain `,`; a suffix after the last `:` that
//! contains `..` is always a row range.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use mggp::narx::{NarxRun, NarxSpec};

use crate::error::Error;
use crate::table::{MAX_MAGNITUDE, read_columns};

/// At most this many characters of an argument, a name or a value are quoted in an error.
const EXCERPT: usize = 60;

fn excerpt(s: &str) -> String {
    let mut out: String = s.chars().take(EXCERPT).collect();
    if s.chars().nth(EXCERPT).is_some() {
        out.push('…');
    }
    out
}

/// A parsed DATA argument.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DataArg {
    /// The argument as given, shortened to a few dozen characters (for messages and as the
    /// run's name).
    pub label: String,
    /// The CSV file.
    pub path: PathBuf,
    /// The data rows to read (0-based, end exclusive, start < end); all when `None`.
    pub rows: Option<Range<usize>>,
    /// The `NAME=VALUE` assignments in order, each name once: a column for a channel, a
    /// value for a run constant (which one is known only against a specification).
    pub assignments: Vec<(String, String)>,
}

impl DataArg {
    /// Parses `FILE[:A..B][,NAME=VALUE …]`.
    ///
    /// # Errors
    /// [`Error::InvalidData`] quoting a short excerpt of the argument: an empty
    /// file name, a row range that is not `A..B` with `A < B`, a part that is not
    /// `NAME=VALUE`, an empty name, or a name given twice.
    ///
    /// # Examples
    /// ```
    /// use narx::DataArg;
    /// let d = DataArg::parse("tanks.csv:0..800,u=uEst,y=yEst").unwrap();
    /// assert_eq!(d.path, std::path::Path::new("tanks.csv"));
    /// assert_eq!(d.rows, Some(0..800));
    /// assert_eq!(d.assignments[1], ("y".to_string(), "yEst".to_string()));
    /// let e = DataArg::parse("tanks.csv:800..0").unwrap_err().to_string();
    /// assert!(e.contains("row range `800..0` is empty"), "{e}");
    /// ```
    pub fn parse(arg: &str) -> Result<DataArg, Error> {
        let label = excerpt(arg);
        let fail = |what: String| {
            Err(Error::InvalidData {
                reason: format!(
                    "data `{label}`: {what} (expected FILE[:A..B][,NAME=COLUMN|NAME=VALUE …])"
                ),
            })
        };
        let mut parts = arg.split(',');
        let head = parts.next().unwrap_or_default();
        let (file, rows) = match head.rsplit_once(':') {
            Some((file, range)) if range.contains("..") => {
                let (a, b) = range.split_once("..").unwrap_or_default();
                let bound = |v: &str| {
                    let v = v.trim();
                    // Digits only: `usize::from_str` would also take a sign.
                    (!v.is_empty() && v.bytes().all(|c| c.is_ascii_digit()))
                        .then(|| v.parse::<usize>().ok())
                        .flatten()
                };
                let (Some(a), Some(b)) = (bound(a), bound(b)) else {
                    return fail(format!(
                        "row range `{}`: expected A..B, data rows A to B (0-based, end \
                         exclusive) with numbers up to {}",
                        excerpt(range),
                        usize::MAX
                    ));
                };
                if a >= b {
                    return fail(format!(
                        "row range `{a}..{b}` is empty: expected A..B with A < B"
                    ));
                }
                (file, Some(a..b))
            }
            _ => (head, None),
        };
        if file.trim().is_empty() {
            return fail("no file name".into());
        }
        let mut assignments: Vec<(String, String)> = Vec::new();
        for part in parts {
            let Some((k, v)) = part.split_once('=') else {
                return fail(format!("`{}` is not NAME=VALUE", excerpt(part)));
            };
            let (k, v) = (k.trim(), v.trim());
            if k.is_empty() {
                return fail(format!("`{}` has no name before `=`", excerpt(part)));
            }
            if assignments.iter().any(|(n, _)| n == k) {
                return fail(format!("`{}` is given twice", excerpt(k)));
            }
            assignments.push((k.to_string(), v.to_string()));
        }
        Ok(DataArg {
            label,
            path: PathBuf::from(file),
            rows,
            assignments,
        })
    }

    /// Reads the run of `spec` this argument names: one column per input and output channel
    /// (renamed by an assignment, else the channel's name), one value per run constant.
    ///
    /// # Errors
    /// [`Error::InvalidData`] for an assignment that names no channel or constant, a
    /// constant's value that is not a finite number of magnitude at most
    /// [`MAX_MAGNITUDE`], a missing constant, or a run no longer than the largest lag;
    /// [`read_columns`]'s errors (file, line, column); [`Error::Narx`] for a run
    /// that does not fit the specification.
    pub fn load(&self, spec: &NarxSpec) -> Result<NarxRun, Error> {
        let fail = |what: String| {
            Err(Error::InvalidData {
                reason: format!("data `{}`: {what}", self.label),
            })
        };
        let mut column: BTreeMap<&str, &str> = BTreeMap::new();
        let mut constant: BTreeMap<&str, f64> = BTreeMap::new();
        for (k, v) in &self.assignments {
            if spec.constants().iter().any(|c| &c.name == k) {
                match v.parse::<f64>() {
                    Ok(x) if x.is_finite() && x.abs() <= MAX_MAGNITUDE => {
                        constant.insert(k, x);
                    }
                    _ => {
                        return fail(format!(
                            "run constant {} = `{}`, expected a finite number of magnitude at \
                             most {MAX_MAGNITUDE:e}",
                            excerpt(k),
                            excerpt(v)
                        ));
                    }
                }
            } else if spec
                .inputs()
                .iter()
                .chain(spec.outputs())
                .any(|c| &c.name == k)
            {
                column.insert(k, v);
            } else {
                let known: Vec<String> = spec
                    .inputs()
                    .iter()
                    .chain(spec.outputs())
                    .map(|c| excerpt(&c.name))
                    .chain(spec.constants().iter().map(|c| excerpt(&c.name)))
                    .take(20)
                    .collect();
                return fail(format!(
                    "`{}` is no channel or run constant (expected one of {})",
                    excerpt(k),
                    known.join(", ")
                ));
            }
        }
        let names: Vec<&str> = spec
            .inputs()
            .iter()
            .chain(spec.outputs())
            .map(|c| column.get(c.name.as_str()).copied().unwrap_or(&c.name))
            .collect();
        let cols = read_columns(Path::new(&self.path), &names, self.rows.clone())?;
        let mut constants = Vec::with_capacity(spec.constants().len());
        for c in spec.constants() {
            match constant.get(c.name.as_str()) {
                Some(&x) => constants.push(x),
                None => {
                    return fail(format!(
                        "no value of run constant {} (add `,{}=VALUE`)",
                        excerpt(&c.name),
                        excerpt(&c.name)
                    ));
                }
            }
        }
        let mut values = cols.values.into_iter();
        let inputs: Vec<Vec<f64>> = values.by_ref().take(spec.inputs().len()).collect();
        let outputs: Vec<Vec<f64>> = values.collect();
        let run = NarxRun {
            name: self.label.clone(),
            inputs,
            outputs,
            constants,
        };
        run.validate(spec)?;
        if run.len() <= spec.max_lag() {
            return fail(format!(
                "{} samples, not more than the largest lag {}: nothing to fit or score",
                run.len(),
                spec.max_lag()
            ));
        }
        Ok(run)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mggp::narx::{Channel, Coupling, RunConstant};

    #[track_caller]
    fn check_err(arg: &str, want: &str) {
        let e = DataArg::parse(arg).unwrap_err().to_string();
        assert!(e.contains(want), "{arg:?}: {e}");
    }

    #[test]
    fn parses_files_ranges_and_assignments() {
        let d = DataArg::parse("d.csv").unwrap();
        assert_eq!(
            (d.path.to_str(), d.rows, d.assignments.len()),
            (Some("d.csv"), None, 0)
        );
        let d = DataArg::parse("C:/x/d.csv: 3 .. 7 , u = a ,m=2.5").unwrap();
        assert_eq!(d.path, Path::new("C:/x/d.csv"));
        assert_eq!(d.rows, Some(3..7));
        assert_eq!(
            d.assignments,
            [("u".into(), "a".into()), ("m".into(), "2.5".into())]
        );
        // A colon without `..` is part of the file name.
        assert_eq!(
            DataArg::parse("a:b.csv").unwrap().path,
            Path::new("a:b.csv")
        );
        // An empty value is kept: it is refused against the data (no column ``).
        assert_eq!(DataArg::parse("d.csv,u=").unwrap().assignments[0].1, "");
    }

    #[test]
    fn bad_arguments_say_what_is_wrong() {
        check_err("", "no file name");
        check_err(":0..5", "no file name");
        check_err("d.csv:5..5", "row range `5..5` is empty");
        check_err("d.csv:9..2", "row range `9..2` is empty");
        check_err("d.csv:..5", "row range `..5`: expected A..B");
        check_err("d.csv:1..", "row range `1..`: expected A..B");
        check_err("d.csv:+1..5", "row range `+1..5`: expected A..B");
        check_err("d.csv:1..2..3", "row range `1..2..3`");
        check_err("d.csv:0..99999999999999999999999", "expected A..B");
        check_err("d.csv,u", "`u` is not NAME=VALUE");
        check_err("d.csv,", "`` is not NAME=VALUE");
        check_err("d.csv,=a", "has no name before `=`");
        check_err("d.csv,u=a,u=b", "`u` is given twice");
        let long = format!("{},u", "x".repeat(10_000));
        let e = DataArg::parse(&long).unwrap_err().to_string();
        assert!(e.len() < 400, "{} bytes", e.len());
    }

    fn spec() -> NarxSpec {
        NarxSpec::new(
            vec![Channel::new("u", 1..=2)],
            vec![Channel::new("y", 1..=2)],
            vec![RunConstant::new("m")],
            Coupling::Uncoupled,
        )
        .unwrap()
    }

    #[test]
    fn loads_columns_and_constants_against_a_spec() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.csv");
        std::fs::write(&p, "a,y,b\n1,2,3\n4,5,6\n7,8,9\n10,11,12\n").unwrap();
        let d = DataArg::parse(&format!("{}:1..4,u=b,m=2", p.display())).unwrap();
        let run = d.load(&spec()).unwrap();
        assert_eq!(run.inputs, [vec![6.0, 9.0, 12.0]]);
        assert_eq!(run.outputs, [vec![5.0, 8.0, 11.0]]);
        assert_eq!(run.constants, [2.0]);
        let load_err = |arg: String, want: &str| {
            let e = DataArg::parse(&arg).unwrap().load(&spec()).unwrap_err();
            let e = e.to_string();
            assert!(e.contains(want), "{arg}: {e}");
        };
        let f = p.display();
        load_err(
            format!("{f},u=b"),
            "no value of run constant m (add `,m=VALUE`)",
        );
        load_err(format!("{f},u=b,m=1e200"), "run constant m = `1e200`");
        load_err(format!("{f},u=b,m=nan"), "run constant m = `nan`");
        load_err(
            format!("{f},u=b,m=2,q=1"),
            "`q` is no channel or run constant (expected one of u, y, m)",
        );
        load_err(format!("{f},m=2"), "no column `u`");
        load_err(
            format!("{f}:0..2,u=b,m=2"),
            "2 samples, not more than the largest lag 2",
        );
    }

    /// A DATA argument written from its parts.
    fn written(file: &str, rows: Option<(usize, usize)>, kv: &[(String, String)]) -> String {
        let mut s = file.to_string();
        if let Some((a, b)) = rows {
            s += &format!(":{a}..{b}");
        }
        for (k, v) in kv {
            s += &format!(",{k}={v}");
        }
        s
    }

    proptest::proptest! {
        /// Any text: a parsed argument or one short error, never a panic; a parsed one has a
        /// non-empty file, a non-empty range and distinct names.
        #[test]
        fn arbitrary_text_never_panics(arg in "\\PC{0,200}") {
            match DataArg::parse(&arg) {
                Ok(d) => {
                    proptest::prop_assert!(!d.path.as_os_str().is_empty());
                    if let Some(r) = &d.rows {
                        proptest::prop_assert!(r.start < r.end);
                    }
                    for (i, (k, _)) in d.assignments.iter().enumerate() {
                        proptest::prop_assert!(!k.is_empty());
                        proptest::prop_assert!(d.assignments[..i].iter().all(|(o, _)| o != k));
                    }
                }
                Err(e) => proptest::prop_assert!(e.to_string().len() < 500),
            }
        }

        /// An argument written from parts parses back to those parts.
        #[test]
        fn written_arguments_parse_back(
            file in "[a-zA-Z0-9_./-]{1,20}",
            rows in proptest::option::of((0usize..1000, 1usize..1000)),
            names in proptest::collection::btree_set("[a-z][a-z0-9_]{0,8}", 0..5),
            value in "[a-zA-Z0-9_.+-]{0,10}",
        ) {
            let rows = rows.map(|(a, n)| (a, a + n));
            let kv: Vec<(String, String)> =
                names.into_iter().map(|n| (n, value.clone())).collect();
            let d = DataArg::parse(&written(&file, rows, &kv)).unwrap();
            proptest::prop_assert_eq!(d.path, PathBuf::from(&file));
            proptest::prop_assert_eq!(d.rows, rows.map(|(a, b)| a..b));
            proptest::prop_assert_eq!(d.assignments, kv);
        }

        /// A valid argument with one character replaced, inserted or deleted: parsed or
        /// refused, never a panic, and the error quotes it short.
        #[test]
        fn mutated_arguments_never_panic(
            at in 0usize..40,
            op in 0u8..3,
            c in proptest::char::any(),
        ) {
            let base = "data/tanks.csv:10..800,u=uEst,y=yEst,m=2.5";
            let mut chars: Vec<char> = base.chars().collect();
            let at = at.min(chars.len() - 1);
            match op {
                0 => chars[at] = c,
                1 => chars.insert(at, c),
                _ => { chars.remove(at); }
            }
            let arg: String = chars.into_iter().collect();
            if let Err(e) = DataArg::parse(&arg) {
                let e = e.to_string();
                proptest::prop_assert!(e.contains("data `") && e.len() < 500, "{}", e);
            }
        }
    }
}
