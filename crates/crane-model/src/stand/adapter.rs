//! The stand adapter: raw PLC/encoder logs to positions and angles.
//!
//! Conversions (all from the [`StandConfig`]):
//!
//! ```text
//! x(k) = position_origin + sign_x · (c_x(k) − c_x(0)) · metres_per_rev / (ppr_x · quad_x)
//! α(k) = sign_α · (c_α(k) − mean(c_α(0..n0))) · 2π / (ppr_α · quad_α)
//! u(k) = command_scale · command(k) + command_offset
//! ```
//!
//! with the counters `c` unwrapped ([`unwrap_step`]) and `n0 = sway_zero_samples`.

use std::collections::BTreeMap;
use std::path::Path;

use super::{RepairPolicy, StandConfig, unwrap_step};
use crate::error::{Error, Problem, Result, excerpt};
use crate::run::{MAX_SAMPLES, Run, metadata_number, parse_value, read_text};

/// A filled-in missing sample.
///
/// Its [`Display`](std::fmt::Display) says what happened, e.g. `line 57: sample 42 at t = 4.2 s was
/// missing; filled with the counters interpolated halfway and the command held`.
#[derive(Clone, Debug, PartialEq)]
pub struct Repair {
    /// Line of the log row after the gap.
    pub line: usize,
    /// Grid time of the filled sample, s.
    pub time: f64,
    /// Index of the filled sample in the converted series.
    pub sample: usize,
}

impl std::fmt::Display for Repair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "line {}: sample {} at t = {} s was missing; filled with the counters interpolated \
             halfway between its neighbours and the command held from the sample before",
            self.line, self.sample, self.time
        )
    }
}

/// A converted stand log.
#[derive(Clone, Debug, PartialEq)]
pub struct StandLog {
    /// Time stamps, s (the grid time for filled samples).
    pub time: Vec<f64>,
    /// Scaled command.
    pub u: Vec<f64>,
    /// Bridge position, m.
    pub x: Vec<f64>,
    /// Sway angle, rad.
    pub alpha: Vec<f64>,
    /// The sway zero found, in counts (unwrapped, relative to the first sample's counter).
    pub sway_zero_counts: f64,
    /// `# key: value` comment lines before the header.
    pub meta: BTreeMap<String, String>,
    /// The line of each `meta` entry, and the 1-based character column of its value.
    pub meta_lines: BTreeMap<String, (usize, usize)>,
    /// The name the log was read under (the file), for errors about its metadata.
    pub source: String,
    /// Samples filled by the repair policy, in order; empty unless it is enabled.
    pub repairs: Vec<Repair>,
    /// The sample time the log was read with.
    pub ts: f64,
}

impl StandLog {
    /// Packages the log as a run at rope length `l` (m) and payload mass `m` (kg).
    ///
    /// # Errors
    /// [`Error::Invalid`] if the name is not a valid run name or `l`, `m` are not > 0.
    pub fn into_run(self, name: &str, l: f64, m: f64) -> Result<Run> {
        let run = Run {
            name: name.to_owned(),
            ts: self.ts,
            l,
            m,
            u: self.u,
            x: self.x,
            alpha: self.alpha,
            dx: None,
            dalpha: None,
        };
        run.validate()?;
        Ok(run)
    }

    /// A metadata value parsed as a number, e.g. `l` or `m` written by the emulator; `None`
    /// when it is absent *or* not a number (use [`StandLog::meta_number`] to tell the two
    /// apart and to report the bad value).
    pub fn meta_f64(&self, key: &str) -> Option<f64> {
        self.meta.get(key).and_then(|v| v.parse().ok())
    }

    /// A metadata value in `unit` (named in the error): `Ok(None)` if the key is absent, the
    /// number if it is finite, > 0 and at most [`crate::MAX_MAGNITUDE`].
    ///
    /// ```
    /// use crane_model::stand::{read_log_str, StandConfig};
    /// let config = StandConfig { sway_zero_samples: 1, ..StandConfig::default() };
    /// let log = read_log_str("# l: 0.9 m\nt,command,x_counts,alpha_counts\n0,0,0,0\n", "lab.log", &config)?;
    /// let err = log.meta_number("l", "metres").unwrap_err().to_string();
    /// assert!(err.starts_with("lab.log:1:6: metadata `l`: `0.9 m` is not a plain number of metres"), "{err}");
    /// assert_eq!(log.meta_number("m", "kilograms")?, None);
    /// # Ok::<(), crane_model::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Parse`] naming the log, the metadata line and the key, and what is wrong with
    /// the value (e.g. a unit written after the number).
    pub fn meta_number(&self, key: &str, unit: &str) -> Result<Option<f64>> {
        let Some(raw) = self.meta.get(key) else {
            return Ok(None);
        };
        let (line, column) = self.meta_lines.get(key).copied().unwrap_or((1, 1));
        metadata_number(raw, key, unit)
            .map(Some)
            .map_err(|problem| Error::parse(&self.source, line, column, problem))
    }
}

/// Reads and converts a stand log file.
///
/// # Errors
/// [`Error::Io`] if the file cannot be read, else as [`read_log_str`].
pub fn read_log(path: &Path, config: &StandConfig) -> Result<StandLog> {
    let text = read_text(path)?;
    read_log_str(&text, &path.display().to_string(), config)
}

struct Col {
    time: usize,
    command: usize,
    position: usize,
    sway: usize,
    width: usize,
}

/// Converts the text of a stand log; `file` names it in errors.
///
/// ```
/// use crane_model::stand::{read_log_str, StandConfig};
///
/// let config = StandConfig { sway_zero_samples: 2, ..StandConfig::default() };
/// let log = "t,command,x_counts,alpha_counts\n0,0,100,7\n0.1,0,100,7\n0.2,500,260,4294967295\n";
/// let out = read_log_str(log, "demo.csv", &config)?;
/// assert!((out.x[2] - 0.1 * std::f64::consts::PI * 0.2).abs() < 1e-12); // 160 counts: 0.1 rev
/// assert!((out.alpha[2] + 8.0 * std::f64::consts::TAU / 8000.0).abs() < 1e-12); // wrapped to −1, 8 below zero
/// # Ok::<(), crane_model::Error>(())
/// ```
///
/// # Errors
/// [`Error::Invalid`] if the configuration is invalid; [`Error::Parse`] naming the line and
/// column for: an empty log, missing, unknown or duplicate columns, a row with the wrong
/// number of fields, a non-numeric or non-finite cell, a counter outside the counter range,
/// a time stamp that does not increase, is off the grid by more than `ts_tolerance`, or
/// skips samples (unless the repair policy fills a single one), a counter step larger than
/// `max_speed`/`max_sway_rate` allow, too few samples to find the sway zero, and sway counts
/// that move during the zeroing window.
pub fn read_log_str(text: &str, file: &str, config: &StandConfig) -> Result<StandLog> {
    config.validate()?;
    let err =
        |line: usize, column: usize, problem: Problem| Error::parse(file, line, column, problem);
    let mut meta = BTreeMap::new();
    let mut meta_lines = BTreeMap::new();
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l)).peekable();
    let mut header = None;
    for (no, line) in lines.by_ref() {
        if let Some(rest) = line.strip_prefix('#') {
            if let Some((k, v)) = rest.split_once(':') {
                let value_at = line.len() - v.trim_start().len();
                let column = line[..value_at].chars().count() + 1;
                meta.insert(k.trim().to_owned(), v.trim().to_owned());
                meta_lines.insert(k.trim().to_owned(), (no, column));
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        header = Some((no, line));
        break;
    }
    let c = &config.columns;
    let Some((header_no, header)) = header else {
        return Err(err(
            text.lines().count().max(1),
            1,
            Problem::Empty {
                expected: format!(
                    "a header `{},{},{},{}` and samples",
                    c.time, c.command, c.position, c.sway
                ),
            },
        ));
    };
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let known = || {
        let mut k = vec![
            c.time.as_str(),
            c.command.as_str(),
            c.position.as_str(),
            c.sway.as_str(),
        ];
        k.extend(c.ignored.iter().map(String::as_str));
        k.join(", ")
    };
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(err(
                header_no,
                i + 1,
                Problem::DuplicateColumn { name: excerpt(n) },
            ));
        }
        let is_known = [&c.time, &c.command, &c.position, &c.sway]
            .iter()
            .any(|k| k.as_str() == *n)
            || c.ignored.iter().any(|k| k == n);
        if !is_known {
            return Err(err(
                header_no,
                i + 1,
                Problem::UnknownColumn {
                    name: excerpt(n),
                    expected: known(),
                },
            ));
        }
    }
    let find = |name: &str| {
        names.iter().position(|n| *n == name).ok_or_else(|| {
            err(
                header_no,
                names.len() + 1,
                Problem::MissingColumn {
                    name: name.to_owned(),
                },
            )
        })
    };
    let col = Col {
        time: find(&c.time)?,
        command: find(&c.command)?,
        position: find(&c.position)?,
        sway: find(&c.sway)?,
        width: names.len(),
    };

    let bits = config.counter_bits;
    // In u64 first: for a 63-bit counter, 2^63 − 1 is i64::MAX and 1 << 63 is not an i64.
    let counter_max = ((1u64 << bits) - 1) as i64;
    let counter_min = -(1i64 << (bits - 1));
    let parse_count = |cell: &str, line: usize, column: usize| -> Result<i64> {
        cell.trim()
            .parse::<i64>()
            .ok()
            .filter(|v| (counter_min..=counter_max).contains(v))
            .ok_or_else(|| {
                err(
                    line,
                    column + 1,
                    Problem::BadValue {
                        column: names[column].to_owned(),
                        cell: excerpt(cell),
                        expected: format!(
                            "an integer count in {counter_min}..={counter_max} ({bits}-bit counter)"
                        ),
                    },
                )
            })
    };
    let parse_number = |cell: &str, line: usize, column: usize| -> Result<f64> {
        parse_value(cell).map_err(|expected| {
            err(
                line,
                column + 1,
                Problem::BadValue {
                    column: names[column].to_owned(),
                    cell: excerpt(cell),
                    expected,
                },
            )
        })
    };
    // A log cut in the middle of its last line may end in a shorter number that parses.
    let complete = text.ends_with('\n');

    let (ts, tol) = (config.ts, config.ts_tolerance);
    let max_steps = [config.max_position_step(), config.max_sway_step()];
    let mut time = Vec::new();
    let mut command = Vec::new();
    let mut counts: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    let mut prev_raw = [0i64; 2];
    // Unwrapped counts relative to the first sample, in i128: a 63-bit counter's steps of up
    // to 2^62 counts add up past i64 long before a run ends.
    let mut unwrapped = [0i128; 2];
    let mut repairs = Vec::new();
    let mut cells: Vec<&str> = Vec::with_capacity(col.width);
    while let Some((no, line)) = lines.next() {
        if time.len() >= MAX_SAMPLES {
            return Err(err(
                no,
                1,
                Problem::TooMany {
                    what: "samples (MAX_SAMPLES)".into(),
                    limit: MAX_SAMPLES,
                },
            ));
        }
        if !complete && lines.peek().is_none() {
            return Err(err(
                no,
                line.split(',').count(),
                Problem::Truncated {
                    last: excerpt(line),
                },
            ));
        }
        cells.clear();
        cells.extend(line.split(','));
        if cells.len() != col.width {
            return Err(err(
                no,
                cells.len().min(col.width) + 1,
                Problem::FieldCount {
                    found: cells.len(),
                    expected: col.width,
                },
            ));
        }
        let t = parse_number(cells[col.time], no, col.time)?;
        let cmd = parse_number(cells[col.command], no, col.command)?;
        let raw = [
            parse_count(cells[col.position], no, col.position)?,
            parse_count(cells[col.sway], no, col.sway)?,
        ];
        let mut gap = 1;
        if let Some(&prev) = time.last() {
            let t0: f64 = time[0];
            let expected = t0 + time.len() as f64 * ts;
            if t <= prev {
                return Err(err(
                    no,
                    col.time + 1,
                    Problem::TimeBackwards {
                        found: t,
                        previous: prev,
                    },
                ));
            }
            if (t - expected).abs() > tol {
                let skipped = ((t - expected) / ts).round();
                let on_grid = skipped >= 1.0 && (t - (expected + skipped * ts)).abs() <= tol;
                if !on_grid {
                    return Err(err(
                        no,
                        col.time + 1,
                        Problem::TimeJitter {
                            found: t,
                            expected,
                            tolerance: tol,
                        },
                    ));
                }
                // One sample ahead and the next row holds the one expected here: two rows
                // swapped, not a missing sample.
                let next_time = lines.peek().and_then(|(_, next)| {
                    let cell = next.split(',').nth(col.time)?;
                    cell.trim().parse::<f64>().ok()
                });
                if let Some(next) = next_time
                    && next < t
                    && (next - expected).abs() <= tol
                {
                    return Err(err(
                        no,
                        col.time + 1,
                        Problem::OutOfOrder {
                            found: t,
                            next,
                            expected,
                        },
                    ));
                }
                let missing = skipped as usize;
                if missing > 1 || config.repair != RepairPolicy::InterpolateOne {
                    return Err(err(
                        no,
                        col.time + 1,
                        Problem::MissingSamples {
                            missing,
                            found: t,
                            expected,
                        },
                    ));
                }
                gap = 2;
            }
            for ch in 0..2 {
                let step = unwrap_step(prev_raw[ch], raw[ch], bits);
                let max = max_steps[ch] * gap;
                if step.abs() > max {
                    let column = if ch == 0 { col.position } else { col.sway } + 1;
                    return Err(err(no, column, Problem::CounterJump { jump: step, max }));
                }
                let next = unwrapped[ch] + i128::from(step);
                if gap == 2 {
                    counts[ch].push(0.5 * (unwrapped[ch] + next) as f64);
                }
                unwrapped[ch] = next;
            }
            if gap == 2 {
                let filled = time.len();
                repairs.push(Repair {
                    line: no,
                    time: expected,
                    sample: filled,
                });
                time.push(expected);
                command.push(*command.last().expect("a previous sample exists"));
            }
        }
        prev_raw = raw;
        time.push(t);
        command.push(cmd);
        counts[0].push(unwrapped[0] as f64);
        counts[1].push(unwrapped[1] as f64);
    }
    let n0 = config.sway_zero_samples;
    if time.len() < n0.max(1) {
        let line = text.lines().count().max(1);
        if time.is_empty() {
            return Err(err(
                line,
                1,
                Problem::Empty {
                    expected: "samples after the header".into(),
                },
            ));
        }
        return Err(err(
            line,
            1,
            Problem::TooShort {
                found: time.len(),
                expected: n0,
            },
        ));
    }
    let window = &counts[1][..n0];
    let (lo, hi) = window
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let spread = (hi - lo).ceil() as i64;
    if spread > config.rest_tolerance_counts {
        return Err(err(
            header_no + 1,
            col.sway + 1,
            Problem::NotAtRest {
                spread,
                samples: n0,
                tolerance: config.rest_tolerance_counts,
            },
        ));
    }
    let zero = window.iter().sum::<f64>() / n0 as f64;
    let mx = f64::from(config.position_encoder.sign) * config.metres_per_count();
    let ma = f64::from(config.sway_encoder.sign) * config.radians_per_count();
    Ok(StandLog {
        x: counts[0]
            .iter()
            .map(|c| config.position_origin + mx * c)
            .collect(),
        alpha: counts[1].iter().map(|c| ma * (c - zero)).collect(),
        u: command
            .iter()
            .map(|v| config.command_scale * v + config.command_offset)
            .collect(),
        time,
        sway_zero_counts: zero,
        meta,
        meta_lines,
        source: file.to_owned(),
        repairs,
        ts,
    })
}
