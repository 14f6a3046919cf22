//! Plain input/output data from CSV files with a header: columns chosen by name, optional row
//! ranges, every cell checked (a clear error naming file, line, column and the column's
//! name, never a silent fix).

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::error::Error;

/// Largest magnitude accepted in a data cell: beyond it squares and products of a few lags
/// overflow `f64` (1e150² = 1e300), so such a value is refused rather than fitted.
pub const MAX_MAGNITUDE: f64 = 1e150;

/// At most this many characters of an offending cell are quoted in an error.
const EXCERPT: usize = 40;

/// Columns read from a CSV file: one series per requested name, in the order asked.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    /// The file read.
    pub path: PathBuf,
    /// The requested columns' values, in request order.
    pub values: Vec<Vec<f64>>,
    /// The 0-based data row of each sample (the first data row is row 0).
    pub first_row: usize,
}

fn excerpt(s: &str) -> String {
    let mut out: String = s.chars().take(EXCERPT).collect();
    if s.chars().count() > EXCERPT {
        out.push('…');
    }
    out
}

/// `Some(Ok(K))` for a name `#K` (decimal digits), `Some(Err(()))` for another name starting
/// with `#`, `None` otherwise.
fn column_index(name: &str) -> Option<Result<usize, ()>> {
    let digits = name.strip_prefix('#')?;
    Some(
        if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
            digits.parse::<usize>().map_err(|_| ())
        } else {
            Err(())
        },
    )
}

/// Reads the named columns of a CSV file with a header row (quoted or not, `,` separated,
/// LF or CRLF line ends, extra columns ignored), data rows `rows` (0-based, end exclusive;
/// all by default). A name `#K` that is no column's name picks column `K` by its 0-based
/// index (for files whose header names only the first column of a block, `"u",,,,`).
///
/// # Errors
/// [`Error::Io`] when the file cannot be read; [`Error::Csv`] naming the
/// line and column for a missing or repeated column name, a cell that is empty, not a
/// number, not finite or larger than [`MAX_MAGNITUDE`], a row with too few fields, a last
/// line without a line end (the file may be cut short), a range outside the data, or no
/// data row.
///
/// # Examples
/// ```
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("d.csv");
/// std::fs::write(&path, "\"t\",\"u\",\"y\",\n0,1.5,2\n4,-1,3e-1\n").unwrap();
/// let c = narx::read_columns(&path, &["y", "u"], None).unwrap();
/// assert_eq!(c.values, vec![vec![2.0, 0.3], vec![1.5, -1.0]]);
/// let e = narx::read_columns(&path, &["v"], None).unwrap_err();
/// assert!(e.to_string().contains("no column `v`"), "{e}");
/// let c = narx::read_columns(&path, &["#2", "#0"], None).unwrap();
/// assert_eq!(c.values, vec![vec![2.0, 0.3], vec![0.0, 4.0]]);
/// let e = narx::read_columns(&path, &["#4"], None).unwrap_err();
/// assert!(e.to_string().contains("column #4 is out of range: the header has 4 columns"), "{e}");
/// ```
pub fn read_columns(
    path: &Path,
    names: &[&str],
    rows: Option<Range<usize>>,
) -> Result<Columns, Error> {
    use std::io::{Read as _, Seek as _};
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let err = |line: u64, column: Option<usize>, message: String| Error::Csv {
        path: path.to_path_buf(),
        line,
        column,
        message,
    };
    // The file is streamed: memory stays at one record, whatever the file's size.
    let mut file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    if len > 0 {
        let mut last = [0u8];
        file.seek(std::io::SeekFrom::Start(len - 1)).map_err(io)?;
        file.read_exact(&mut last).map_err(io)?;
        if last[0] != b'\n' {
            file.rewind().map_err(io)?;
            let mut lines = 1u64;
            let mut buf = vec![0u8; 1 << 16];
            loop {
                let n = file.read(&mut buf).map_err(io)?;
                if n == 0 {
                    break;
                }
                lines += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
            }
            return Err(err(
                lines,
                None,
                "the last line has no line end: the file may be cut short (add a final newline \
                 if it is complete)"
                    .into(),
            ));
        }
        file.rewind().map_err(io)?;
    }
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(std::io::BufReader::new(file));
    let header = reader
        .headers()
        .map_err(|e| err(1, None, format!("unreadable header: {e}")))?
        .clone();
    if header.is_empty() {
        return Err(err(1, None, "empty file: expected a header row".into()));
    }
    let mut index = Vec::with_capacity(names.len());
    for name in names {
        let hits: Vec<usize> = (0..header.len()).filter(|&i| &header[i] == *name).collect();
        match hits.as_slice() {
            [i] => index.push(*i),
            [] if column_index(name).is_some() => match column_index(name) {
                Some(Ok(k)) if k < header.len() => index.push(k),
                Some(Ok(k)) => {
                    return Err(err(
                        1,
                        None,
                        format!(
                            "column #{k} is out of range: the header has {} columns, #0 to #{}",
                            header.len(),
                            header.len() - 1
                        ),
                    ));
                }
                _ => {
                    return Err(err(
                        1,
                        None,
                        format!(
                            "column `{}`: expected #K with K a 0-based column index",
                            excerpt(name)
                        ),
                    ));
                }
            },
            [] => {
                let known: Vec<String> = header
                    .iter()
                    .filter(|h| !h.is_empty())
                    .take(20)
                    .map(excerpt)
                    .collect();
                return Err(err(
                    1,
                    None,
                    format!("no column `{}`; the header has {known:?}", excerpt(name)),
                ));
            }
            _ => {
                return Err(err(
                    1,
                    Some(hits[1] + 1),
                    format!("column `{}` appears {} times", excerpt(name), hits.len()),
                ));
            }
        }
    }
    let mut values = vec![Vec::new(); names.len()];
    let range = rows.clone().unwrap_or(0..usize::MAX);
    let mut row = 0usize;
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            err(line, None, format!("unreadable row: {e}"))
        })?;
        let line = record.position().map_or(0, |p| p.line());
        if range.contains(&row) {
            for (slot, (&i, name)) in index.iter().zip(names).enumerate() {
                let Some(cell) = record.get(i) else {
                    return Err(err(
                        line,
                        None,
                        format!(
                            "the row has {} fields, column `{}` is field {}",
                            record.len(),
                            excerpt(name),
                            i + 1
                        ),
                    ));
                };
                let cell_err = |what: &str| {
                    err(
                        line,
                        Some(i + 1),
                        format!("column `{}`: `{}` {what}", excerpt(name), excerpt(cell)),
                    )
                };
                let v: f64 = cell.parse().map_err(|_| cell_err("is not a number"))?;
                if !v.is_finite() {
                    return Err(cell_err("is not finite, expected a finite number"));
                }
                if v.abs() > MAX_MAGNITUDE {
                    return Err(cell_err(&format!(
                        "exceeds the largest accepted magnitude {MAX_MAGNITUDE:e}"
                    )));
                }
                values[slot].push(v);
            }
        }
        row += 1;
    }
    if let Some(r) = &rows
        && (r.start >= r.end || r.end > row)
    {
        return Err(err(
            1,
            None,
            format!(
                "row range {}..{} is outside the {row} data rows (0-based, end exclusive)",
                r.start, r.end
            ),
        ));
    }
    if row == 0 {
        return Err(err(2, None, "no data rows after the header".into()));
    }
    Ok(Columns {
        path: path.to_path_buf(),
        values,
        first_row: range.start.min(row),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `bytes` written to `data.csv` in a new temporary folder (kept while the guard lives).
    fn file(bytes: impl AsRef<[u8]>) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("data.csv");
        std::fs::write(&path, bytes).unwrap();
        (dir, path)
    }

    #[test]
    fn reads_quoted_crlf_with_trailing_comma_and_ranges() {
        let (_d, p) = file("\"u\",\"y\",\"Ts\",\r\n1,2,4,\r\n3,4,,\r\n5,6,,\r\n");
        let c = read_columns(&p, &["u", "y"], Some(1..3)).unwrap();
        assert_eq!(c.values, vec![vec![3.0, 5.0], vec![4.0, 6.0]]);
        assert_eq!(c.first_row, 1);
    }

    #[test]
    fn bad_cells_name_file_line_column_and_name() {
        let cases = [
            ("u,y\n1,2\n3,x\n", "3:2: column `y`: `x` is not a number"),
            ("u,y\n1,2\n3,\n", "3:2: column `y`: `` is not a number"),
            ("u,y\n1,inf\n", "2:2: column `y`: `inf` is not finite"),
            ("u,y\n1,1e308\n", "exceeds the largest accepted magnitude"),
            ("u,y\n1,2\n3,4", "3: the last line has no line end"),
            ("u,y\n1\n", "2: the row has 1 fields, column `y` is field 2"),
            ("u,u\n1,2\n", "1:2: column `u` appears 2 times"),
            ("u,y\n", "no data rows"),
        ];
        for (text, want) in cases {
            let (_d, p) = file(text);
            let e = read_columns(&p, &["u", "y"], None).unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
            assert!(e.contains("data.csv"), "{e}");
        }
        let (_d, p) = file("u,y\n1,2\n");
        let e = read_columns(&p, &["u"], Some(0..5))
            .unwrap_err()
            .to_string();
        assert!(e.contains("outside the 1 data rows"), "{e}");
    }

    proptest::proptest! {
        /// Any bytes give columns or one short error naming the file, never a panic.
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..400)) {
            let (_dir, path) = file(&bytes);
            match read_columns(&path, &["u", "y"], None) {
                Ok(c) => {
                    proptest::prop_assert_eq!(c.values[0].len(), c.values[1].len());
                    proptest::prop_assert!(c.values.iter().flatten().all(|v| v.is_finite()));
                }
                Err(e) => {
                    let e = e.to_string();
                    proptest::prop_assert!(e.contains("data.csv") && e.len() < 600, "{}", e);
                }
            }
        }

        /// A valid file with one cell replaced by arbitrary text is read or refused at that
        /// cell's line.
        #[test]
        fn a_mutated_cell_is_refused_at_its_line(row in 0usize..5, text in "[ -~]{0,30}") {
            let mut lines = vec!["u,y".to_string()];
            for k in 0..5 {
                lines.push(if k == row { format!("{k},{text}") } else { format!("{k},{}", k * 2) });
            }
            let (_dir, path) = file(lines.join("\n") + "\n");
            if let Err(e) = read_columns(&path, &["u", "y"], None) {
                let e = e.to_string();
                proptest::prop_assert!(e.contains(&format!("data.csv:{}", row + 2)), "{}", e);
            }
        }
    }

    /// The line an error names: the number after `data.csv:`.
    fn error_line(e: &str) -> Option<u64> {
        let rest = &e[e.find("data.csv:")? + "data.csv:".len()..];
        let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
        digits.parse().ok()
    }

    /// A valid file of `rows` data rows: a quoted header with an extra column, CRLF or LF.
    fn valid_file(rows: usize, crlf: bool) -> Vec<u8> {
        let end = if crlf { "\r\n" } else { "\n" };
        let mut s = format!("\"t\",\"u\",\"y\"{end}");
        for k in 0..rows {
            s += &format!(
                "{k},{},{:e}{end}",
                k as f64 * 0.5 - 1.0,
                1.0 / (k as f64 + 3.0)
            );
        }
        s.into_bytes()
    }

    proptest::proptest! {
        /// A valid file with a few bytes replaced, inserted or deleted anywhere (header,
        /// separators, line ends, quotes): columns of equal length of finite values, or one
        /// short error naming the file and a line of it, never a panic.
        #[test]
        fn mutated_files_are_read_or_refused_at_a_line(
            rows in 1usize..12,
            crlf in proptest::bool::ANY,
            edits in proptest::collection::vec((0usize..1000, 0u8..3, proptest::num::u8::ANY), 1..4),
        ) {
            let mut bytes = valid_file(rows, crlf);
            for (at, op, b) in edits {
                let at = at % (bytes.len() + 1);
                match op {
                    0 if at < bytes.len() => bytes[at] = b,
                    1 => bytes.insert(at, b),
                    _ if at < bytes.len() => { bytes.remove(at); }
                    _ => bytes.push(b),
                }
            }
            let lines = bytes.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
            let (_dir, path) = file(&bytes);
            match read_columns(&path, &["u", "y"], None) {
                Ok(c) => {
                    proptest::prop_assert_eq!(c.values[0].len(), c.values[1].len());
                    proptest::prop_assert!(!c.values[0].is_empty());
                    proptest::prop_assert!(
                        c.values.iter().flatten().all(|v| v.is_finite() && v.abs() <= MAX_MAGNITUDE)
                    );
                }
                Err(e) => {
                    let e = e.to_string();
                    proptest::prop_assert!(e.len() < 600, "{} bytes: {}", e.len(), e);
                    let line = error_line(&e);
                    proptest::prop_assert!(
                        line.is_some_and(|l| (1..=lines).contains(&l)),
                        "{} (the file has {} lines)", e, lines
                    );
                }
            }
        }

        /// Row ranges: inside the data they give exactly those rows; outside, an error.
        #[test]
        fn row_ranges_give_those_rows(rows in 1usize..20, a in 0usize..25, n in 0usize..25) {
            let (_dir, path) = file(valid_file(rows, false));
            let range = a..a + n;
            match read_columns(&path, &["t"], Some(range.clone())) {
                Ok(c) => {
                    proptest::prop_assert!(n > 0 && a + n <= rows);
                    let want: Vec<f64> = range.map(|k| k as f64).collect();
                    proptest::prop_assert_eq!(&c.values[0], &want);
                    proptest::prop_assert_eq!(c.first_row, a);
                }
                Err(e) => {
                    proptest::prop_assert!(n == 0 || a + n > rows);
                    proptest::prop_assert!(e.to_string().contains("row range"), "{}", e);
                }
            }
        }
    }

    /// Long column names and cells are quoted short, whatever their size; a file of one
    /// 4 MB line is refused with a short error.
    #[test]
    fn long_names_and_lines_are_quoted_short() {
        let long = "n".repeat(100_000);
        let (_d, p) = file(format!("u,{long}\n1\n"));
        let e = read_columns(&p, &["u", &long], None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("the row has 1 fields") && e.len() < 300, "{e}");
        let (_d, p) = file(format!("u,{long}\n1,x\n"));
        let e = read_columns(&p, &[&long], None).unwrap_err().to_string();
        assert!(e.contains("`x` is not a number") && e.len() < 300, "{e}");
        let (_d, p) = file("7".repeat(4 << 20));
        let e = read_columns(&p, &["u"], None).unwrap_err().to_string();
        assert!(
            e.contains("data.csv:1: the last line has no line end"),
            "{e}"
        );
        assert!(e.len() < 300, "{} bytes", e.len());
    }

    #[test]
    fn a_huge_cell_is_quoted_short() {
        let long = "9".repeat(100_000);
        let (_d, p) = file(format!("u\n{long}x\n"));
        let e = read_columns(&p, &["u"], None).unwrap_err().to_string();
        assert!(e.len() < 300, "{} bytes", e.len());
    }
}
