//! What a NARX system looks like: its channels, the lags each model sees, the run constants,
//! and the terminal set this defines.
//!
//! A model for output `y_j` predicts `y_j(k)` from *regressors* (terminals): lagged inputs
//! `u_i(k−d)`, lagged outputs `y_l(k−d)` (`d ≥ 1`) and run constants `c` (a column that is
//! constant within a run, such as a crane's rope length). The terminal order is fixed and
//! documented on [`NarxSpec::regressors`], so variable `v` of a tree always means the same
//! regressor.

use gp_core::PrimitiveSet;
use serde::{Deserialize, Serialize};

use super::error::NarxError;

/// One input or output channel: its name and the lags at which the models see it.
///
/// # Examples
/// ```
/// use mggp::narx::Channel;
/// let u = Channel::new("u", 5..=9); // u(k-5) .. u(k-9): a dead time of 5 samples
/// assert_eq!(u.lags, vec![5, 6, 7, 8, 9]);
/// let alpha = Channel::new("alpha", 1..=3).with_latex(r"\alpha");
/// assert_eq!(alpha.latex.as_deref(), Some(r"\alpha"));
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Channel {
    /// Name used in terminal names, e.g. `x` gives `x(k-1)`.
    pub name: String,
    /// LaTeX name, e.g. `\alpha`; `None` uses [`Channel::name`].
    pub latex: Option<String>,
    /// Lags `d` of the terminals `name(k-d)`, in terminal order. Output lags must be `≥ 1`; an
    /// input lag of 0 (direct feed-through) is allowed.
    pub lags: Vec<usize>,
}

impl Channel {
    /// A channel seen at these lags.
    pub fn new(name: impl Into<String>, lags: impl IntoIterator<Item = usize>) -> Channel {
        Channel {
            name: name.into(),
            latex: None,
            lags: lags.into_iter().collect(),
        }
    }

    /// Sets the LaTeX name.
    pub fn with_latex(mut self, latex: impl Into<String>) -> Channel {
        self.latex = Some(latex.into());
        self
    }

    fn latex_name(&self) -> &str {
        self.latex.as_deref().unwrap_or(&self.name)
    }
}

/// A run constant (one value per run), e.g. `m`, `g`, `1/l`, `ts`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunConstant {
    /// Name as printed and parsed.
    pub name: String,
    /// LaTeX name, e.g. `\frac{1}{l}`; `None` uses [`RunConstant::name`].
    pub latex: Option<String>,
}

impl RunConstant {
    /// A constant with this name and no LaTeX name of its own.
    pub fn new(name: impl Into<String>) -> RunConstant {
        RunConstant {
            name: name.into(),
            latex: None,
        }
    }

    /// Sets the LaTeX name.
    pub fn with_latex(mut self, latex: impl Into<String>) -> RunConstant {
        self.latex = Some(latex.into());
        self
    }
}

/// Which output lags a model sees. Written `"uncoupled"` / `"coupled"` (the capitalised
/// names are read too).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coupling {
    /// The model for output `j` sees only `y_j`'s lags (the paper's setting); each output is
    /// predicted on its own.
    #[default]
    #[serde(alias = "Uncoupled")]
    Uncoupled,
    /// Every model sees the lags of every output; the models are iterated jointly, each
    /// feeding its prediction back into all.
    #[serde(alias = "Coupled")]
    Coupled,
}

/// One regressor (terminal) of a model.
///
/// Written `{"input": {…}}`, `{"output": {…}}`, `{"constant": {…}}` (the capitalised names are
/// read too).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Term {
    /// Input channel `channel` at time `k − lag`.
    #[serde(alias = "Input")]
    Input {
        /// Index of the input channel.
        channel: usize,
        /// Lag `d` in `u(k−d)`.
        lag: usize,
    },
    /// Output channel `channel` at time `k − lag` (`lag ≥ 1`): measured in one-step
    /// prediction, fed back from the model's own predictions when iterated.
    #[serde(alias = "Output")]
    Output {
        /// Index of the output channel.
        channel: usize,
        /// Lag `d` in `y(k−d)`.
        lag: usize,
    },
    /// Run constant `index`.
    #[serde(alias = "Constant")]
    Constant {
        /// Index of the run constant.
        index: usize,
    },
}

impl Term {
    /// The lag of a lagged term; 0 for a constant.
    pub fn lag(self) -> usize {
        match self {
            Term::Input { lag, .. } | Term::Output { lag, .. } => lag,
            Term::Constant { .. } => 0,
        }
    }
}

/// The regressors of the model for one output: variable `v` of its trees is `terms[v]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegressorSpec {
    output: usize,
    terms: Vec<Term>,
    names: Vec<String>,
    latex: Vec<String>,
}

impl RegressorSpec {
    /// The output this model predicts.
    pub fn output(&self) -> usize {
        self.output
    }

    /// The terms, indexed like the trees' variables.
    pub fn terms(&self) -> &[Term] {
        &self.terms
    }

    /// Terminal names, e.g. `u(k-1)`, `y(k-2)`, `m`.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// LaTeX terminal names, e.g. `\alpha(k-1)`, `\frac{1}{l}`.
    pub fn latex_names(&self) -> &[String] {
        &self.latex
    }

    /// Number of terms (variables).
    pub fn len(&self) -> usize {
        self.terms.len()
    }

    /// Whether there are no terms (never true for a validated specification).
    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// The largest lag among the terms: one-step rows exist for `k ≥ max_lag()`.
    pub fn max_lag(&self) -> usize {
        self.terms.iter().map(|t| t.lag()).max().unwrap_or(0)
    }

    /// Index of the variable holding this term.
    pub fn index_of(&self, term: Term) -> Option<usize> {
        self.terms.iter().position(|&t| t == term)
    }

    /// The terminal set: a primitive set over these terms (all equally likely) with the
    /// paper's function set `+ − × aq` and no ephemeral constants; adjust it with the
    /// [`PrimitiveSet`] builders.
    ///
    /// # Examples
    /// ```
    /// use mggp::narx::{Channel, Coupling, NarxSpec, RunConstant};
    /// let spec = NarxSpec::new(
    ///     vec![Channel::new("u", 1..=2)],
    ///     vec![Channel::new("x", 1..=1), Channel::new("alpha", 1..=2).with_latex(r"\alpha")],
    ///     vec![RunConstant::new("1/l").with_latex(r"\frac{1}{l}")],
    ///     Coupling::Uncoupled,
    /// )
    /// .unwrap();
    /// let ps = spec.regressors(1).primitive_set();
    /// let names: Vec<_> = ps.variables().iter().map(|v| v.name.as_str()).collect();
    /// assert_eq!(names, ["u(k-1)", "u(k-2)", "alpha(k-1)", "alpha(k-2)", "1/l"]);
    /// assert_eq!(ps.latex_name(2), r"\alpha(k-1)");
    /// ```
    pub fn primitive_set(&self) -> PrimitiveSet {
        let mut ps = PrimitiveSet::new(self.names.iter().cloned());
        for (i, l) in self.latex.iter().enumerate() {
            if *l != self.names[i] {
                ps = ps.with_latex(i, l.clone());
            }
        }
        // The lags of one channel form a group (inputs first, then outputs), so variation may
        // turn one lag into a filter of them (`mggp::variation::Event::LagExpansion`).
        let inputs = self
            .terms
            .iter()
            .filter_map(|t| match *t {
                Term::Input { channel, .. } => Some(channel + 1),
                _ => None,
            })
            .max()
            .unwrap_or(0);
        for (i, t) in self.terms.iter().enumerate() {
            let group = match *t {
                Term::Input { channel, .. } => Some(channel),
                Term::Output { channel, .. } => Some(inputs + channel),
                Term::Constant { .. } => None,
            };
            if let Some(g) = group {
                ps = ps.with_group(i, u32::try_from(g).expect("fewer than 2^32 channels"));
            }
        }
        ps
    }
}

/// A NARX system: inputs `u_1..u_a`, outputs `y_1..y_b`, run constants `c_1..c_c`, the lags
/// each is seen at, and whether the output models are coupled.
///
/// # Examples
/// The paper's simulation terminal set for the sway model (Table 2): `u(k−1..k−5)`,
/// `α(k−1..k−3)` and the run constants.
/// ```
/// use mggp::narx::{Channel, Coupling, NarxSpec, RunConstant};
/// let spec = NarxSpec::new(
///     vec![Channel::new("u", 1..=5)],
///     vec![Channel::new("x", 1..=3), Channel::new("alpha", 1..=3)],
///     ["m", "g", "1/l", "ts"].into_iter().map(RunConstant::new).collect(),
///     Coupling::Uncoupled,
/// )
/// .unwrap();
/// let sway = spec.regressors(1);
/// assert_eq!(sway.len(), 5 + 3 + 4);
/// assert_eq!(sway.names()[5], "alpha(k-1)");
/// assert_eq!(sway.max_lag(), 5);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NarxSpec {
    inputs: Vec<Channel>,
    outputs: Vec<Channel>,
    constants: Vec<RunConstant>,
    coupling: Coupling,
}

impl NarxSpec {
    /// Checks and builds a specification.
    ///
    /// # Errors
    /// [`NarxError::InvalidSpec`] when there is no output, a name is empty or repeated, an
    /// output lag is 0, a channel repeats a lag, or some output's model would have no
    /// regressor at all.
    pub fn new(
        inputs: Vec<Channel>,
        outputs: Vec<Channel>,
        constants: Vec<RunConstant>,
        coupling: Coupling,
    ) -> Result<NarxSpec, NarxError> {
        let bad = |reason: String| Err(NarxError::InvalidSpec { reason });
        if outputs.is_empty() {
            return bad("at least one output channel is needed".into());
        }
        let mut names: Vec<&str> = Vec::new();
        for n in inputs
            .iter()
            .map(|c| c.name.as_str())
            .chain(outputs.iter().map(|c| c.name.as_str()))
            .chain(constants.iter().map(|c| c.name.as_str()))
        {
            if n.trim().is_empty() {
                return bad("a channel or constant has an empty name".into());
            }
            if names.contains(&n) {
                return bad(format!("name `{n}` is used twice"));
            }
            names.push(n);
        }
        for (kind, chans) in [("input", &inputs), ("output", &outputs)] {
            for c in chans {
                for (i, &l) in c.lags.iter().enumerate() {
                    if c.lags[..i].contains(&l) {
                        return bad(format!("{kind} `{}` lists lag {l} twice", c.name));
                    }
                    if kind == "output" && l == 0 {
                        return bad(format!(
                            "output `{}` has lag 0: a model cannot see the value it predicts",
                            c.name
                        ));
                    }
                }
            }
        }
        let spec = NarxSpec {
            inputs,
            outputs,
            constants,
            coupling,
        };
        for j in 0..spec.outputs.len() {
            let r = spec.regressors(j);
            if r.is_empty() {
                return bad(format!(
                    "the model for output `{}` has no regressor",
                    spec.outputs[j].name
                ));
            }
            if r.len() > usize::from(u16::MAX) {
                return bad(format!("{} regressors, at most {}", r.len(), u16::MAX));
            }
        }
        Ok(spec)
    }

    /// The input channels.
    pub fn inputs(&self) -> &[Channel] {
        &self.inputs
    }

    /// The output channels.
    pub fn outputs(&self) -> &[Channel] {
        &self.outputs
    }

    /// The run constants.
    pub fn constants(&self) -> &[RunConstant] {
        &self.constants
    }

    /// Coupled or uncoupled output models.
    pub fn coupling(&self) -> Coupling {
        self.coupling
    }

    /// Index of the output channel with this name.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.iter().position(|c| c.name == name)
    }

    /// The dead time: the smallest lag of any input (1 without inputs), the delay of the
    /// ARX models over this specification.
    pub fn dead_time(&self) -> usize {
        self.inputs
            .iter()
            .flat_map(|c| c.lags.iter().copied())
            .min()
            .unwrap_or(1)
    }

    /// The largest lag of any channel (inputs and outputs).
    pub fn max_lag(&self) -> usize {
        self.inputs
            .iter()
            .chain(&self.outputs)
            .flat_map(|c| c.lags.iter().copied())
            .max()
            .unwrap_or(0)
    }

    /// The regressors of the model for output `output`, in this order: every input channel's
    /// lags (channel by channel, lags as listed), then the output lags (only `output`'s own
    /// when uncoupled, every output's in channel order when coupled), then the run constants.
    /// Terminal names are `name(k-d)` (`name(k)` for lag 0); LaTeX names use the channel's
    /// LaTeX name the same way.
    ///
    /// # Panics
    /// If `output` is out of range.
    #[track_caller]
    pub fn regressors(&self, output: usize) -> RegressorSpec {
        assert!(
            output < self.outputs.len(),
            "output {output} out of range: the specification has {} outputs",
            self.outputs.len()
        );
        let lagged = |name: &str, d: usize| {
            if d == 0 {
                format!("{name}(k)")
            } else {
                format!("{name}(k-{d})")
            }
        };
        let mut terms = Vec::new();
        let mut names = Vec::new();
        let mut latex = Vec::new();
        for (c, ch) in self.inputs.iter().enumerate() {
            for &lag in &ch.lags {
                terms.push(Term::Input { channel: c, lag });
                names.push(lagged(&ch.name, lag));
                latex.push(lagged(ch.latex_name(), lag));
            }
        }
        for (c, ch) in self.outputs.iter().enumerate() {
            if self.coupling == Coupling::Uncoupled && c != output {
                continue;
            }
            for &lag in &ch.lags {
                terms.push(Term::Output { channel: c, lag });
                names.push(lagged(&ch.name, lag));
                latex.push(lagged(ch.latex_name(), lag));
            }
        }
        for (i, k) in self.constants.iter().enumerate() {
            terms.push(Term::Constant { index: i });
            names.push(k.name.clone());
            latex.push(k.latex.clone().unwrap_or_else(|| k.name.clone()));
        }
        RegressorSpec {
            output,
            terms,
            names,
            latex,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(coupling: Coupling) -> NarxSpec {
        NarxSpec::new(
            vec![Channel::new("u", [1, 2])],
            vec![
                Channel::new("x", [1, 2]),
                Channel::new("alpha", [1]).with_latex(r"\alpha"),
            ],
            vec![RunConstant::new("m")],
            coupling,
        )
        .unwrap()
    }

    #[test]
    fn uncoupled_terms_see_only_own_output() {
        let r = spec(Coupling::Uncoupled).regressors(1);
        assert_eq!(r.names(), ["u(k-1)", "u(k-2)", "alpha(k-1)", "m"]);
        assert_eq!(r.latex_names()[2], r"\alpha(k-1)");
        assert_eq!(r.terms()[2], Term::Output { channel: 1, lag: 1 });
        assert_eq!(r.max_lag(), 2);
    }

    #[test]
    fn coupled_terms_see_all_outputs() {
        let s = spec(Coupling::Coupled);
        let r0 = s.regressors(0);
        let r1 = s.regressors(1);
        assert_eq!(
            r0.names(),
            ["u(k-1)", "u(k-2)", "x(k-1)", "x(k-2)", "alpha(k-1)", "m"]
        );
        assert_eq!(r0.terms(), r1.terms());
        assert_eq!(r1.output(), 1);
    }

    #[test]
    fn lag_zero_input_is_named_k() {
        let s = NarxSpec::new(
            vec![Channel::new("u", [0])],
            vec![Channel::new("y", [1])],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap();
        assert_eq!(s.regressors(0).names(), ["u(k)", "y(k-1)"]);
    }

    #[test]
    fn bad_specs_are_errors() {
        let check = |inputs: Vec<Channel>, outputs: Vec<Channel>, consts: Vec<RunConstant>| {
            assert!(matches!(
                NarxSpec::new(inputs, outputs, consts, Coupling::Uncoupled),
                Err(NarxError::InvalidSpec { .. })
            ));
        };
        check(vec![Channel::new("u", [1])], vec![], vec![]);
        check(vec![], vec![Channel::new("y", [0])], vec![]);
        check(vec![], vec![Channel::new("y", [1, 1])], vec![]);
        check(
            vec![Channel::new("y", [1])],
            vec![Channel::new("y", [1])],
            vec![],
        );
        check(
            vec![],
            vec![Channel::new("y", [1])],
            vec![RunConstant::new(" ")],
        );
        check(vec![], vec![Channel::new("y", [])], vec![]);
    }

    #[test]
    fn primitive_set_validates() {
        let ps = spec(Coupling::Coupled).regressors(0).primitive_set();
        ps.validate().unwrap();
        assert_eq!(ps.index_of("x(k-2)"), Some(3));
    }

    #[test]
    fn coupling_is_written_snake_case_and_read_in_both_spellings() {
        assert_eq!(
            serde_json::to_string(&Coupling::Coupled).unwrap(),
            "\"coupled\""
        );
        for (text, want) in [
            ("\"uncoupled\"", Coupling::Uncoupled),
            ("\"Uncoupled\"", Coupling::Uncoupled),
            ("\"coupled\"", Coupling::Coupled),
            ("\"Coupled\"", Coupling::Coupled),
        ] {
            assert_eq!(serde_json::from_str::<Coupling>(text).unwrap(), want);
        }
        assert!(serde_json::from_str::<Coupling>("\"both\"").is_err());
    }
}
