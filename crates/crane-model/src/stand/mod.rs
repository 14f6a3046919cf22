//! The laboratory stand of the paper's §4: a configuration describing its logs, an adapter
//! that turns raw PLC/encoder logs into [`Run`](crate::Run)s, and an emulator that writes such
//! logs when no stand is attached.
//!
//! # Log format
//!
//! A CSV text file, one row per sample, plain numbers separated by commas (no quoting):
//!
//! ```text
//! # l: 0.9
//! # m: 10
//! t,command,x_counts,alpha_counts
//! 0,0,81237,4094000321
//! 0.1001,0,81237,4094000322
//! ```
//!
//! Lines starting with `#` before the header are comments; those of the form `# key: value`
//! are kept as metadata ([`StandLog::meta`]). The header names the columns given in
//! [`Columns`], in any order, plus any listed in [`Columns::ignored`]. Counter cells are
//! integers modulo `2^counter_bits` (values down to `−2^(counter_bits−1)` are accepted as the
//! two's-complement form of the same count).
//!
//! # Configuration file
//!
//! JSON, every field optional (defaults are the paper's stand, [`StandConfig::default`]):
//!
//! ```json
//! {
//!   "columns": { "time": "t", "command": "command", "position": "x_counts",
//!                "sway": "alpha_counts", "ignored": [] },
//!   "position_encoder": { "ppr": 400, "quadrature": 4, "sign": 1 },
//!   "metres_per_rev": 0.6283185307179586,
//!   "position_origin": 0.0,
//!   "sway_encoder": { "ppr": 2000, "quadrature": 4, "sign": 1 },
//!   "counter_bits": 32,
//!   "sway_zero_samples": 10,
//!   "rest_tolerance_counts": 16,
//!   "ts": 0.1,
//!   "ts_tolerance": 0.02,
//!   "command_scale": 0.000946,
//!   "command_offset": 0.0,
//!   "max_speed": 1.5,
//!   "max_sway_rate": 5.0,
//!   "repair": "none"
//! }
//! ```

mod adapter;
mod emulator;

pub use adapter::{Repair, StandLog, read_log, read_log_str};
pub use emulator::{Drive, Emulation, Emulator};

use std::f64::consts::TAU;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Problem, Result};

/// Names of the log's columns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Columns {
    /// Time stamp in s.
    pub time: String,
    /// Raw command to the inverters.
    pub command: String,
    /// Position encoder counter.
    pub position: String,
    /// Sway encoder counter.
    pub sway: String,
    /// Further columns the log may hold and the adapter skips on purpose.
    pub ignored: Vec<String>,
}

impl Default for Columns {
    fn default() -> Self {
        Self {
            time: "t".into(),
            command: "command".into(),
            position: "x_counts".into(),
            sway: "alpha_counts".into(),
            ignored: Vec::new(),
        }
    }
}

/// An incremental encoder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Encoder {
    /// Pulses per revolution.
    pub ppr: u32,
    /// Counts per pulse: 1, 2 or 4 (quadrature decoding on both edges of both channels).
    pub quadrature: u32,
    /// +1 if counts increase with the physical coordinate, −1 if they decrease.
    pub sign: i8,
}

impl Encoder {
    /// Counts per revolution, `ppr · quadrature`.
    pub fn counts_per_rev(&self) -> f64 {
        f64::from(self.ppr) * f64::from(self.quadrature)
    }
}

/// How a log is read: columns, encoders, counters, timing, command scaling and repair.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StandConfig {
    /// Column names.
    pub columns: Columns,
    /// Bridge position encoder (paper: 400 ppr).
    pub position_encoder: Encoder,
    /// Bridge travel per revolution of the position encoder, m (wheel circumference over any
    /// gearing between wheel and encoder). Default: an encoder on a wheel of 0.2 m diameter.
    pub metres_per_rev: f64,
    /// Position assigned to the first sample, m.
    pub position_origin: f64,
    /// Sway encoder (paper: 2000 ppr), turning with the rope: one revolution is 2π rad.
    pub sway_encoder: Encoder,
    /// Width of the hardware counters in bits (2–63); counts wrap modulo `2^counter_bits`.
    /// The FX2N's high-speed counters are 32 bits.
    pub counter_bits: u32,
    /// The sway zero is the mean sway count over this many first samples (payload at rest).
    pub sway_zero_samples: usize,
    /// Largest spread (max − min) of the sway counts over the zeroing samples for the payload
    /// to count as at rest.
    pub rest_tolerance_counts: i64,
    /// Sample time, s.
    pub ts: f64,
    /// Largest allowed distance of a time stamp from its grid time `t0 + k·ts`, s.
    pub ts_tolerance: f64,
    /// Command scaling: `u = command_scale · command + command_offset`. The default maps the
    /// PLC's per-mille of rated inverter frequency to the speed reference in m/s (rated
    /// 0.946 m/s: 1400 rpm motor, 15.5:1 gearbox, 0.2 m wheel).
    pub command_scale: f64,
    /// Command offset, in the units of `u`.
    pub command_offset: f64,
    /// Largest physically possible bridge speed, m/s: a bigger counter step is an error.
    pub max_speed: f64,
    /// Largest physically possible sway rate, rad/s: a bigger counter step is an error.
    pub max_sway_rate: f64,
    /// What to do with a single missing sample.
    pub repair: RepairPolicy,
}

/// The repair policy for missing samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RepairPolicy {
    /// Any missing sample is an error.
    #[default]
    None,
    /// A gap of exactly one sample is filled (counters interpolated linearly, the command held
    /// from the sample before, as the PLC holds it) and reported in [`StandLog::repairs`];
    /// longer gaps are errors.
    InterpolateOne,
}

/// Rated bridge speed of the paper's stand, m/s: 1400 rpm / 15.5 × π × 0.2 m / 60.
pub const RATED_SPEED: f64 = 1400.0 / 15.5 * std::f64::consts::PI * 0.2 / 60.0;

impl Default for StandConfig {
    /// The paper's stand (§4): 400 ppr and 2000 ppr encoders, 32-bit counters, ts = 0.1 s.
    fn default() -> Self {
        Self {
            columns: Columns::default(),
            position_encoder: Encoder {
                ppr: 400,
                quadrature: 4,
                sign: 1,
            },
            metres_per_rev: std::f64::consts::PI * 0.2,
            position_origin: 0.0,
            sway_encoder: Encoder {
                ppr: 2000,
                quadrature: 4,
                sign: 1,
            },
            counter_bits: 32,
            sway_zero_samples: 10,
            rest_tolerance_counts: 16,
            ts: 0.1,
            ts_tolerance: 0.02,
            command_scale: RATED_SPEED / 1000.0,
            command_offset: 0.0,
            max_speed: 1.5,
            max_sway_rate: 5.0,
            repair: RepairPolicy::None,
        }
    }
}

impl StandConfig {
    /// Metres per position count.
    pub fn metres_per_count(&self) -> f64 {
        self.metres_per_rev / self.position_encoder.counts_per_rev()
    }

    /// Radians per sway count.
    pub fn radians_per_count(&self) -> f64 {
        TAU / self.sway_encoder.counts_per_rev()
    }

    /// Largest possible position counter step in one sample, from `max_speed`.
    pub fn max_position_step(&self) -> i64 {
        (self.max_speed * self.ts / self.metres_per_count()).ceil() as i64
    }

    /// Largest possible sway counter step in one sample, from `max_sway_rate`.
    pub fn max_sway_step(&self) -> i64 {
        (self.max_sway_rate * self.ts / self.radians_per_count()).ceil() as i64
    }

    /// Checks every field; in particular that the largest possible counter step (over two
    /// samples when one may be missing) is below half the counter range, so wrap-around can be
    /// undone without ambiguity, and that `command_scale` is not 0 (every input would be 0).
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        self.check().map_err(|e| {
            Error::invalid(
                format!("stand configuration field `{}`", e.field),
                e.expected,
            )
        })
    }

    /// The first bad field, what it should be, and the fields its range depends on.
    fn check(&self) -> std::result::Result<(), FieldError> {
        let bad = |field: &str, expected: String| FieldError {
            field: field.to_owned(),
            expected,
            depends_on: &[],
        };
        let c = &self.columns;
        let mut names = vec![&c.time, &c.command, &c.position, &c.sway];
        names.extend(c.ignored.iter());
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() || n.contains(',') || n.trim() != n.as_str() {
                return Err(bad(
                    "columns",
                    format!(
                        "non-empty names without commas or outer spaces, got {:?}",
                        crate::error::excerpt(n)
                    ),
                ));
            }
            if names[..i].contains(n) {
                return Err(bad(
                    "columns",
                    format!("distinct names, {:?} repeats", crate::error::excerpt(n)),
                ));
            }
        }
        for (what, e) in [
            ("position_encoder", &self.position_encoder),
            ("sway_encoder", &self.sway_encoder),
        ] {
            if e.ppr == 0 {
                return Err(bad(
                    &format!("{what}.ppr"),
                    "at least 1 pulse per revolution, got 0".into(),
                ));
            }
            if ![1, 2, 4].contains(&e.quadrature) {
                return Err(bad(
                    &format!("{what}.quadrature"),
                    format!("1, 2 or 4 counts per pulse, got {}", e.quadrature),
                ));
            }
            if e.sign != 1 && e.sign != -1 {
                return Err(bad(
                    &format!("{what}.sign"),
                    format!("1 or -1, got {}", e.sign),
                ));
            }
        }
        if !(2..=63).contains(&self.counter_bits) {
            return Err(bad(
                "counter_bits",
                format!("2..=63, got {}", self.counter_bits),
            ));
        }
        let positive = [
            ("metres_per_rev", self.metres_per_rev),
            ("ts", self.ts),
            ("max_speed", self.max_speed),
            ("max_sway_rate", self.max_sway_rate),
        ];
        for (what, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(what, format!("finite and > 0, got {v}")));
            }
        }
        if !(self.ts_tolerance.is_finite()
            && self.ts_tolerance >= 0.0
            && self.ts_tolerance < self.ts / 2.0)
        {
            return Err(FieldError {
                depends_on: &["ts"],
                ..bad(
                    "ts_tolerance",
                    format!(
                        "in [0, ts/2) = [0, {}) s, got {}",
                        self.ts / 2.0,
                        self.ts_tolerance
                    ),
                )
            });
        }
        for (what, v) in [
            ("position_origin", self.position_origin),
            ("command_offset", self.command_offset),
        ] {
            if !v.is_finite() {
                return Err(bad(what, format!("finite, got {v}")));
            }
        }
        if !(self.command_scale.is_finite() && self.command_scale != 0.0) {
            return Err(bad(
                "command_scale",
                format!(
                    "finite and not 0 (a zero scale turns every command into the same input), got {}",
                    self.command_scale
                ),
            ));
        }
        if self.sway_zero_samples == 0 || self.sway_zero_samples > crate::MAX_SAMPLES {
            return Err(bad(
                "sway_zero_samples",
                format!(
                    "1..={} (MAX_SAMPLES), got {}",
                    crate::MAX_SAMPLES,
                    self.sway_zero_samples
                ),
            ));
        }
        if self.rest_tolerance_counts < 0 {
            return Err(bad(
                "rest_tolerance_counts",
                format!(">= 0, got {}", self.rest_tolerance_counts),
            ));
        }
        let span = if self.repair == RepairPolicy::InterpolateOne {
            2
        } else {
            1
        };
        let half = 1i64 << (self.counter_bits - 1);
        for (what, step, depends_on) in [
            (
                "max_speed",
                self.max_position_step(),
                &[
                    "ts",
                    "counter_bits",
                    "metres_per_rev",
                    "position_encoder",
                    "repair",
                ][..],
            ),
            (
                "max_sway_rate",
                self.max_sway_step(),
                &["ts", "counter_bits", "sway_encoder", "repair"][..],
            ),
        ] {
            if step.saturating_mul(span) >= half {
                return Err(FieldError {
                    depends_on,
                    ..bad(
                        what,
                        format!(
                            "a counter step per {span} sample(s) ({}) below half the {}-bit \
                             counter range ({half}), or wrap-around is ambiguous",
                            step.saturating_mul(span),
                            self.counter_bits
                        ),
                    )
                });
            }
        }
        Ok(())
    }

    /// Parses a JSON configuration; `file` names it in errors. Missing fields take the
    /// defaults; unknown fields are errors.
    ///
    /// A range that one field's value breaks for another, defaulted, field is blamed on the
    /// field the file gives: `{ "ts": 0.01 }` is an error about `ts` (the default
    /// `ts_tolerance` 0.02 s is not below ts/2).
    ///
    /// ```
    /// let c = crane_model::stand::StandConfig::from_json(r#"{ "counter_bits": 16 }"#, "c.json")?;
    /// assert_eq!(c.counter_bits, 16);
    /// assert_eq!(c.position_encoder.ppr, 400);
    /// let e = crane_model::stand::StandConfig::from_json("{\n  \"command_scale\": 0\n}", "c.json");
    /// assert!(e.unwrap_err().to_string().starts_with("c.json:2:3: field `command_scale`: expected finite and not 0"));
    /// # Ok::<(), crane_model::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::Parse`] with the line and column of a JSON problem, or of the field that
    /// fails [`StandConfig::validate`], naming it.
    pub fn from_json(text: &str, file: &str) -> Result<Self> {
        let config: Self = serde_json::from_str(text).map_err(|e| {
            Error::parse(
                file,
                e.line().max(1),
                e.column().max(1),
                Problem::Malformed {
                    found: crate::error::json_message(&e),
                    expected: "a stand configuration (see crane_model::stand)".into(),
                },
            )
        })?;
        let Err(e) = config.check() else {
            return Ok(config);
        };
        // Valid JSON by now: which top-level fields does the file give?
        let given: Vec<String> = serde_json::from_str::<serde_json::Value>(text)
            .ok()
            .and_then(|v| v.as_object().map(|o| o.keys().cloned().collect()))
            .unwrap_or_default();
        let top = |f: &str| f.split('.').next().unwrap_or(f).to_owned();
        let is_given = |f: &str| given.contains(&top(f));
        let (field, expected) = match e.depends_on.iter().find(|d| is_given(d)) {
            Some(culprit) if !is_given(&e.field) => (
                (*culprit).to_owned(),
                format!(
                    "a value that the default `{}` fits: `{}` must be {} (set `{}` too)",
                    e.field, e.field, e.expected, e.field
                ),
            ),
            _ => (e.field.clone(), e.expected),
        };
        let (line, column) = key_position(text, &top(&field));
        Err(Error::parse(
            file,
            line,
            column,
            Problem::BadField { field, expected },
        ))
    }

    /// Reads a JSON configuration file.
    ///
    /// # Errors
    /// [`Error::Io`] if it cannot be read, else as [`StandConfig::from_json`].
    pub fn load(path: &Path) -> Result<Self> {
        Self::from_json(&crate::run::read_text(path)?, &path.display().to_string())
    }

    /// The configuration as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a configuration always serialises")
    }
}

/// A field that fails [`StandConfig::validate`].
struct FieldError {
    field: String,
    expected: String,
    /// Fields whose values the range of `field` depends on.
    depends_on: &'static [&'static str],
}

/// 1-based line and column of the JSON key `"key"` (a quoted string followed by `:`), or
/// (1, 1) if it is not there (a defaulted field).
fn key_position(text: &str, key: &str) -> (usize, usize) {
    let quoted = format!("\"{key}\"");
    let mut from = 0;
    while let Some(i) = text[from..].find(&quoted) {
        let at = from + i;
        let after = &text[at + quoted.len()..];
        if after.trim_start().starts_with(':') {
            let before = &text[..at];
            let line = before.matches('\n').count() + 1;
            let start = before.rfind('\n').map_or(0, |n| n + 1);
            return (line, before[start..].chars().count() + 1);
        }
        from = at + quoted.len();
    }
    (1, 1)
}

/// The signed change from counter value `prev` to `cur` on a `bits`-wide counter: the
/// representative of `cur − prev` modulo `2^bits` in `[−2^(bits−1), 2^(bits−1))`.
///
/// ```
/// use crane_model::stand::unwrap_step;
/// assert_eq!(unwrap_step(65_530, 4, 16), 10);
/// assert_eq!(unwrap_step(4, 65_530, 16), -10);
/// ```
///
/// # Panics
/// If `bits` is outside 1–63.
#[track_caller]
pub fn unwrap_step(prev: i64, cur: i64, bits: u32) -> i64 {
    assert!(
        (1..=63).contains(&bits),
        "counter width must be 1..=63 bits, got {bits}"
    );
    let modulus = 1i128 << bits;
    let d = (i128::from(cur) - i128::from(prev)).rem_euclid(modulus);
    (if d >= modulus / 2 { d - modulus } else { d }) as i64
}
