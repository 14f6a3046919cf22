//! Crane terminals: the lagged inputs and outputs and the run constants `m`, `g`, `1/l`, `ts`
//! that a crane model's genes may use (the terminal sets of Tables 2 and 6 of the paper).
//!
//! A terminal is a description, not data: [`Terminal::Input`]`{ lag: 5 }` is `u(k-5)`. The
//! [`TerminalConfig`] presets build the paper's sets; [`TerminalConfig::terminals`] lists them
//! in the order that gene variables index (`Symbol::Var(i)` is `terminals[i]`).

use serde::{Deserialize, Serialize};

use crate::error::PredictorError;

/// An output of the crane that a model predicts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Output {
    /// Trolley (or bridge) position `x` in metres.
    Position,
    /// Sway angle `α` of the rope in radians.
    Sway,
}

impl Output {
    /// Both outputs, position first.
    pub const ALL: [Output; 2] = [Output::Position, Output::Sway];

    /// The symbol used in names and code identifiers: `x` or `alpha`.
    pub const fn symbol(self) -> &'static str {
        match self {
            Output::Position => "x",
            Output::Sway => "alpha",
        }
    }

    /// The LaTeX symbol: `x` or `\alpha`.
    pub const fn latex(self) -> &'static str {
        match self {
            Output::Position => "x",
            Output::Sway => "\\alpha",
        }
    }

    /// The other output (position ↔ sway).
    pub const fn other(self) -> Output {
        match self {
            Output::Position => Output::Sway,
            Output::Sway => Output::Position,
        }
    }

    /// The output of channel `index` (0 position; any other index sway: a crane
    /// specification has two outputs).
    pub const fn from_index(index: usize) -> Output {
        if index == 0 {
            Output::Position
        } else {
            Output::Sway
        }
    }

    /// Index in [`Output::ALL`].
    pub const fn index(self) -> usize {
        match self {
            Output::Position => 0,
            Output::Sway => 1,
        }
    }
}

impl std::fmt::Display for Output {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Output::Position => "position",
            Output::Sway => "sway",
        })
    }
}

impl std::str::FromStr for Output {
    type Err = PredictorError;
    fn from_str(s: &str) -> Result<Output, PredictorError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "position" | "x" => Ok(Output::Position),
            "sway" | "alpha" | "angle" => Ok(Output::Sway),
            other => Err(PredictorError::InvalidSettings {
                reason: format!(
                    "unknown output `{other}`, expected `position` (x) or `sway` (alpha)"
                ),
            }),
        }
    }
}

/// One terminal of a crane model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Terminal {
    /// The input `u(k-lag)` (force in the simulation, speed command on the stand).
    Input {
        /// Delay in samples, at least 1.
        lag: usize,
    },
    /// A measured or fed-back output `x(k-lag)` or `α(k-lag)`.
    Output {
        /// Which output.
        output: Output,
        /// Delay in samples, at least 1.
        lag: usize,
    },
    /// Payload mass `m` in kg (constant within a run).
    Mass,
    /// Gravitational acceleration `g` in m/s² (constant).
    Gravity,
    /// Inverse rope length `1/l` in 1/m (constant within a run).
    InvRopeLength,
    /// Sampling time `ts` in s (constant).
    SampleTime,
}

impl Terminal {
    /// The name in infix text, as the expression parser (`gp_core::text`) reads it: `u(k-1)`,
    /// `x(k-2)`, `alpha(k-1)`, `m`, `g`, `1/l`, `ts`.
    pub fn name(self) -> String {
        match self {
            Terminal::Input { lag } => format!("u(k-{lag})"),
            Terminal::Output { output, lag } => format!("{}(k-{lag})", output.symbol()),
            Terminal::Mass => "m".into(),
            Terminal::Gravity => "g".into(),
            Terminal::InvRopeLength => "1/l".into(),
            Terminal::SampleTime => "ts".into(),
        }
    }

    /// The LaTeX form: `u(k-1)`, `\alpha(k-1)`, `\frac{1}{l}`, `t_s`.
    pub fn latex(self) -> String {
        match self {
            Terminal::Input { lag } => format!("u(k-{lag})"),
            Terminal::Output { output, lag } => format!("{}(k-{lag})", output.latex()),
            Terminal::Mass => "m".into(),
            Terminal::Gravity => "g".into(),
            Terminal::InvRopeLength => "\\frac{1}{l}".into(),
            Terminal::SampleTime => "t_s".into(),
        }
    }

    /// An identifier valid in C, Rust and IEC 61131-3 Structured Text: `u_k1`, `alpha_k2`,
    /// `m`, `g`, `inv_l`, `ts`.
    pub fn ident(self) -> String {
        match self {
            Terminal::Input { lag } => format!("u_k{lag}"),
            Terminal::Output { output, lag } => format!("{}_k{lag}", output.symbol()),
            Terminal::Mass => "m".into(),
            Terminal::Gravity => "g".into(),
            Terminal::InvRopeLength => "inv_l".into(),
            Terminal::SampleTime => "ts".into(),
        }
    }

    /// Whether the terminal is constant within a run (`m`, `g`, `1/l`, `ts`).
    pub const fn is_run_constant(self) -> bool {
        matches!(
            self,
            Terminal::Mass | Terminal::Gravity | Terminal::InvRopeLength | Terminal::SampleTime
        )
    }

    /// Parses a name as printed by [`Terminal::name`] (`inv_l` is accepted for `1/l`).
    ///
    /// # Errors
    /// [`PredictorError::InvalidField`] (field `terminals`) for an unknown name.
    pub fn parse(name: &str) -> Result<Terminal, PredictorError> {
        let bad = || PredictorError::InvalidField {
            field: "terminals".into(),
            message: format!(
                "unknown terminal `{name}`, expected u(k-N), x(k-N), alpha(k-N), m, g, 1/l or ts"
            ),
        };
        match name {
            "m" => return Ok(Terminal::Mass),
            "g" => return Ok(Terminal::Gravity),
            "1/l" | "inv_l" => return Ok(Terminal::InvRopeLength),
            "ts" => return Ok(Terminal::SampleTime),
            _ => {}
        }
        let (head, rest) = name.split_once("(k-").ok_or_else(bad)?;
        let lag: usize = rest
            .strip_suffix(')')
            .ok_or_else(bad)?
            .parse()
            .map_err(|_| bad())?;
        if lag == 0 {
            return Err(bad());
        }
        match head {
            "u" => Ok(Terminal::Input { lag }),
            "x" => Ok(Terminal::Output {
                output: Output::Position,
                lag,
            }),
            "alpha" => Ok(Terminal::Output {
                output: Output::Sway,
                lag,
            }),
            _ => Err(bad()),
        }
    }
}

/// The values of a run's constant terminals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunConstants {
    /// Payload mass `m` in kg.
    pub mass: f64,
    /// Gravitational acceleration `g` in m/s².
    pub gravity: f64,
    /// Rope length `l` in m (the terminal is `1/l`).
    pub rope_length: f64,
    /// Sampling time `ts` in s.
    pub sample_time: f64,
}

impl RunConstants {
    /// The value of a run-constant terminal, `None` for lagged terminals.
    pub fn value(&self, terminal: Terminal) -> Option<f64> {
        match terminal {
            Terminal::Mass => Some(self.mass),
            Terminal::Gravity => Some(self.gravity),
            Terminal::InvRopeLength => Some(1.0 / self.rope_length),
            Terminal::SampleTime => Some(self.sample_time),
            Terminal::Input { .. } | Terminal::Output { .. } => None,
        }
    }

    /// Checks that every value is finite and the rope length and sample time are positive.
    ///
    /// # Errors
    /// [`PredictorError::InvalidData`] naming the bad value.
    pub fn validate(&self) -> Result<(), PredictorError> {
        let ok = self.mass.is_finite()
            && self.gravity.is_finite()
            && self.rope_length.is_finite()
            && self.rope_length > 0.0
            && self.sample_time.is_finite()
            && self.sample_time > 0.0;
        if ok {
            Ok(())
        } else {
            Err(PredictorError::InvalidData {
                reason: format!(
                    "run constants m = {}, g = {}, l = {}, ts = {}: expected finite values with l > 0 and ts > 0",
                    self.mass, self.gravity, self.rope_length, self.sample_time
                ),
            })
        }
    }
}

/// Whether a model sees only its own output's lags (the paper) or both outputs' lags: the
/// generic [`mggp::narx::Coupling`], the one definition.
pub use mggp::narx::Coupling;

/// Which lags and constants form a model's terminal set.
///
/// # Examples
/// ```
/// use crane_predictor::{Output, TerminalConfig};
/// let names: Vec<String> = TerminalConfig::simulation()
///     .terminals(Output::Sway)
///     .iter()
///     .map(|t| t.name())
///     .collect();
/// assert_eq!(names[0], "u(k-1)");
/// assert_eq!(names[5], "alpha(k-1)");
/// assert_eq!(names[8..], ["m", "g", "1/l", "ts"]);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TerminalConfig {
    /// Lags of the input, e.g. `[1, 2, 3, 4, 5]`.
    pub input_lags: Vec<usize>,
    /// Lags of each output the model sees, e.g. `[1, 2, 3]`.
    pub output_lags: Vec<usize>,
    /// Own output only, or both outputs.
    pub coupling: Coupling,
    /// Whether `m`, `g`, `1/l` and `ts` are terminals.
    pub run_constants: bool,
}

impl TerminalConfig {
    /// Table 2 (simulation): `u(k-1..k-5)`, `y(k-1..k-3)`, `m`, `g`, `1/l`, `ts`, uncoupled.
    pub fn simulation() -> TerminalConfig {
        TerminalConfig {
            input_lags: (1..=5).collect(),
            output_lags: (1..=3).collect(),
            coupling: Coupling::Uncoupled,
            run_constants: true,
        }
    }

    /// Table 6 (lab stand, with its dead time): `u(k-5..k-9)`, `y(k-1..k-3)`, `m`, `g`, `1/l`,
    /// `ts`, uncoupled.
    pub fn stand() -> TerminalConfig {
        TerminalConfig {
            input_lags: (5..=9).collect(),
            output_lags: (1..=3).collect(),
            coupling: Coupling::Uncoupled,
            run_constants: true,
        }
    }

    /// A preset by name: `simulation` or `stand`.
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] for another name.
    pub fn preset(name: &str) -> Result<TerminalConfig, PredictorError> {
        match name {
            "simulation" | "sim" => Ok(TerminalConfig::simulation()),
            "stand" => Ok(TerminalConfig::stand()),
            other => Err(PredictorError::InvalidSettings {
                reason: format!(
                    "unknown terminal preset `{other}`, expected `simulation` or `stand`"
                ),
            }),
        }
    }

    /// The same set with the given coupling.
    pub fn with_coupling(mut self, coupling: Coupling) -> TerminalConfig {
        self.coupling = coupling;
        self
    }

    /// Checks that there is at least one lag of the input and of the output, that no lag is
    /// 0 and that no lag repeats.
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] naming the problem.
    pub fn validate(&self) -> Result<(), PredictorError> {
        for (what, lags) in [
            ("input_lags", &self.input_lags),
            ("output_lags", &self.output_lags),
        ] {
            if lags.is_empty() {
                return Err(PredictorError::InvalidSettings {
                    reason: format!("{what} is empty, expected at least one lag"),
                });
            }
            if lags.contains(&0) {
                return Err(PredictorError::InvalidSettings {
                    reason: format!("{what} contains lag 0, expected lags >= 1 (a one-step model)"),
                });
            }
            let mut sorted = lags.clone();
            sorted.sort_unstable();
            sorted.dedup();
            if sorted.len() != lags.len() {
                return Err(PredictorError::InvalidSettings {
                    reason: format!("{what} {lags:?} repeats a lag"),
                });
            }
        }
        Ok(())
    }

    /// The outputs a model of `output` sees: its own, or both in channel order (position,
    /// sway) when coupled.
    pub fn outputs_seen(&self, output: Output) -> Vec<Output> {
        match self.coupling {
            Coupling::Uncoupled => vec![output],
            Coupling::Coupled => Output::ALL.to_vec(),
        }
    }

    /// The terminals of a model of `output`, in variable order (the order of
    /// `mggp::narx::NarxSpec::regressors`): input lags, output lags (its own, or position's
    /// then sway's when coupled), then `m`, `g`, `1/l`, `ts`.
    pub fn terminals(&self, output: Output) -> Vec<Terminal> {
        let mut t: Vec<Terminal> = self
            .input_lags
            .iter()
            .map(|&lag| Terminal::Input { lag })
            .collect();
        for o in self.outputs_seen(output) {
            t.extend(
                self.output_lags
                    .iter()
                    .map(|&lag| Terminal::Output { output: o, lag }),
            );
        }
        if self.run_constants {
            t.extend([
                Terminal::Mass,
                Terminal::Gravity,
                Terminal::InvRopeLength,
                Terminal::SampleTime,
            ]);
        }
        t
    }

    /// The dead time: the smallest input lag (1 without lags), the delay of the ARX
    /// baseline over this terminal set ([`mggp::narx::ArxOrders::paper`]).
    pub fn dead_time(&self) -> usize {
        self.input_lags.iter().copied().min().unwrap_or(1)
    }

    /// The largest lag of any terminal (the number of past samples a prediction needs).
    pub fn max_lag(&self) -> usize {
        self.input_lags
            .iter()
            .chain(&self.output_lags)
            .copied()
            .max()
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back() {
        for cfg in [
            TerminalConfig::simulation(),
            TerminalConfig::stand().with_coupling(Coupling::Coupled),
        ] {
            for o in Output::ALL {
                for t in cfg.terminals(o) {
                    assert_eq!(Terminal::parse(&t.name()).unwrap(), t);
                }
            }
        }
        for bad in ["u(k-0)", "y(k-1)", "u(k1)", "x(k-)", "1/m", ""] {
            assert!(Terminal::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn presets_match_tables_2_and_6() {
        let sim = TerminalConfig::simulation().terminals(Output::Position);
        let names: Vec<String> = sim.iter().map(|t| t.name()).collect();
        assert_eq!(
            names,
            [
                "u(k-1)", "u(k-2)", "u(k-3)", "u(k-4)", "u(k-5)", "x(k-1)", "x(k-2)", "x(k-3)",
                "m", "g", "1/l", "ts"
            ]
        );
        let stand = TerminalConfig::stand()
            .with_coupling(Coupling::Coupled)
            .terminals(Output::Sway);
        let names: Vec<String> = stand.iter().map(|t| t.name()).collect();
        assert_eq!(names[0], "u(k-5)");
        assert_eq!(names[4], "u(k-9)");
        assert_eq!(
            names[5..11],
            [
                "x(k-1)",
                "x(k-2)",
                "x(k-3)",
                "alpha(k-1)",
                "alpha(k-2)",
                "alpha(k-3)"
            ]
        );
        assert_eq!(TerminalConfig::stand().max_lag(), 9);
    }

    #[test]
    fn validation_names_the_problem() {
        let mut c = TerminalConfig::simulation();
        c.output_lags = vec![1, 0];
        assert!(c.validate().unwrap_err().to_string().contains("lag 0"));
        c.output_lags = vec![];
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("output_lags is empty")
        );
        c.output_lags = vec![2, 2];
        assert!(c.validate().unwrap_err().to_string().contains("repeats"));
        let bad = RunConstants {
            mass: 10.0,
            gravity: 9.81,
            rope_length: 0.0,
            sample_time: 0.1,
        };
        assert!(bad.validate().is_err());
        let nan = RunConstants {
            mass: f64::NAN,
            ..bad
        };
        assert!(nan.validate().is_err());
    }
}
