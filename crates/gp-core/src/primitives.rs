//! Primitive sets: which functions and terminals a run may use, and how likely each is.
//!
//! Run-level constants of a system (the crane's `m`, `g`, `1/l`, `ts`) are ordinary variables
//! whose column happens to be constant within a run; nothing here treats them specially.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::error::TreeError;
use crate::tree::Symbol;

/// A named input variable (one data column).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variable {
    /// Name as printed in infix text and accepted by the parser, e.g. `u(k-1)` or `x0`.
    pub name: String,
    /// Name as printed in LaTeX, e.g. `u(k-1)` or `\frac{1}{l}`; `None` uses `name`.
    pub latex: Option<String>,
    /// Relative probability of drawing this variable among the terminals.
    pub weight: f64,
    /// Variables of one group are samples of one signal (the lags of a channel): operators
    /// such as `mggp`'s lag expansion may replace one by a weighted sum of its group. `None`:
    /// a variable of its own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<u32>,
}

/// Ephemeral random constants: when and how terminals become numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConstantSpec {
    /// Relative probability of drawing a constant among the terminals (against the sum of
    /// the variables' weights).
    pub weight: f64,
    /// Constants are drawn uniformly from `[low, high)`.
    pub low: f64,
    /// Upper end of the uniform range.
    pub high: f64,
}

/// The functions and terminals in play, each with a relative probability.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, Symbol};
/// let ps = PrimitiveSet::new(["x", "y"]).with_functions(&[Symbol::Add, Symbol::Mul, Symbol::Aq]);
/// ps.validate().unwrap();
/// assert_eq!(ps.variables().len(), 2);
/// assert_eq!(ps.index_of("y"), Some(1));
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrimitiveSet {
    functions: Vec<(Symbol, f64)>,
    variables: Vec<Variable>,
    constants: Option<ConstantSpec>,
}

impl PrimitiveSet {
    /// The paper's function set `+ − × aq`, each equally likely.
    pub const PAPER_FUNCTIONS: [Symbol; 4] = [Symbol::Add, Symbol::Sub, Symbol::Mul, Symbol::Aq];

    /// A set over the named variables (all equally likely) with the paper's functions
    /// `+ − × aq` and no constants.
    pub fn new<I, S>(names: I) -> PrimitiveSet
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        PrimitiveSet {
            functions: Self::PAPER_FUNCTIONS.iter().map(|&f| (f, 1.0)).collect(),
            variables: names
                .into_iter()
                .map(|n| Variable {
                    name: n.into(),
                    latex: None,
                    weight: 1.0,
                    group: None,
                })
                .collect(),
            constants: None,
        }
    }

    /// Replaces the function set by these functions, equally likely.
    pub fn with_functions(mut self, functions: &[Symbol]) -> PrimitiveSet {
        self.functions = functions.iter().map(|&f| (f, 1.0)).collect();
        self
    }

    /// Replaces the function set by these functions with explicit relative probabilities.
    pub fn with_weighted_functions(mut self, functions: &[(Symbol, f64)]) -> PrimitiveSet {
        self.functions = functions.to_vec();
        self
    }

    /// Enables ephemeral random constants.
    pub fn with_constants(mut self, spec: ConstantSpec) -> PrimitiveSet {
        self.constants = Some(spec);
        self
    }

    /// Sets the LaTeX name of variable `index`.
    ///
    /// # Panics
    /// If `index` is out of bounds.
    #[track_caller]
    pub fn with_latex(mut self, index: usize, latex: impl Into<String>) -> PrimitiveSet {
        self.variables[index].latex = Some(latex.into());
        self
    }

    /// Sets the relative probability of variable `index`.
    ///
    /// # Panics
    /// If `index` is out of bounds.
    #[track_caller]
    pub fn with_variable_weight(mut self, index: usize, weight: f64) -> PrimitiveSet {
        self.variables[index].weight = weight;
        self
    }

    /// Puts variable `index` in group `group` (see [`Variable::group`]).
    ///
    /// # Panics
    /// If `index` is out of bounds.
    #[track_caller]
    pub fn with_group(mut self, index: usize, group: u32) -> PrimitiveSet {
        self.variables[index].group = Some(group);
        self
    }

    /// The variables of `index`'s group in index order, `index` included; just `index` when
    /// it has no group (or is out of range).
    ///
    /// # Examples
    /// ```
    /// use gp_core::PrimitiveSet;
    /// let ps = PrimitiveSet::new(["u1", "u2", "y1", "m"]).with_group(0, 0).with_group(1, 0)
    ///     .with_group(2, 1);
    /// assert_eq!(ps.group_of(1), vec![0, 1]);
    /// assert_eq!(ps.group_of(2), vec![2]);
    /// assert_eq!(ps.group_of(3), vec![3]);
    /// ```
    pub fn group_of(&self, index: u16) -> Vec<u16> {
        match self.variables.get(usize::from(index)).and_then(|v| v.group) {
            Some(g) => (0..self.variables.len())
                .filter(|&i| self.variables[i].group == Some(g))
                .map(|i| u16::try_from(i).expect("validate() allows at most u16::MAX variables"))
                .collect(),
            None => vec![index],
        }
    }

    /// The functions and their relative probabilities.
    pub fn functions(&self) -> &[(Symbol, f64)] {
        &self.functions
    }

    /// The variables, indexed as in [`Symbol::Var`].
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// The constant specification, if constants are enabled.
    pub fn constants(&self) -> Option<&ConstantSpec> {
        self.constants.as_ref()
    }

    /// Index of the variable with this name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.variables.iter().position(|v| v.name == name)
    }

    /// Name of variable `index` for infix text (`x{index}` when out of range, so printing a
    /// tree against the wrong set stays readable rather than panicking).
    pub fn name(&self, index: u16) -> String {
        self.variables
            .get(usize::from(index))
            .map_or_else(|| format!("x{index}"), |v| v.name.clone())
    }

    /// Name of variable `index` for LaTeX.
    pub fn latex_name(&self, index: u16) -> String {
        match self.variables.get(usize::from(index)) {
            Some(v) => v.latex.clone().unwrap_or_else(|| v.name.clone()),
            None => format!("x_{{{index}}}"),
        }
    }

    /// Number of functions with a positive weight (the ones that can be drawn).
    pub fn function_count(&self) -> usize {
        self.functions.iter().filter(|(_, w)| *w > 0.0).count()
    }

    /// Number of terminal kinds with a positive weight: each such variable, plus one for the
    /// constants if they are enabled with a positive weight.
    pub fn terminal_count(&self) -> usize {
        self.variables.iter().filter(|v| v.weight > 0.0).count()
            + usize::from(self.constants.as_ref().is_some_and(|c| c.weight > 0.0))
    }

    /// Draws a function with probability proportional to its weight; `None` if no function
    /// has a positive weight.
    pub fn sample_function<R: Rng + ?Sized>(&self, rng: &mut R) -> Option<Symbol> {
        self.sample_function_where(rng, |_| true)
    }

    /// Draws a function of exactly this arity (weighted); `None` if there is none.
    pub fn sample_function_with_arity<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        arity: usize,
    ) -> Option<Symbol> {
        self.sample_function_where(rng, |f| f.arity() == arity)
    }

    /// Draws a function of at most this arity (weighted); `None` if there is none. PTC2 uses
    /// it to never overshoot its target size.
    pub fn sample_function_with_max_arity<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        max_arity: usize,
    ) -> Option<Symbol> {
        self.sample_function_where(rng, |f| f.arity() <= max_arity)
    }

    fn sample_function_where<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        keep: impl Fn(Symbol) -> bool,
    ) -> Option<Symbol> {
        let eligible = || {
            self.functions
                .iter()
                .filter(|(f, w)| *w > 0.0 && keep(*f))
                .map(|&(f, w)| (f, w))
        };
        weighted_pick(rng, eligible)
    }

    /// Draws a terminal: a variable with probability proportional to its weight, or (against
    /// the constants' weight) an ephemeral random constant uniform in `[low, high)`.
    ///
    /// # Panics
    /// If no terminal has a positive weight (a set that fails [`PrimitiveSet::validate`]).
    #[track_caller]
    pub fn sample_terminal<R: Rng + ?Sized>(&self, rng: &mut R) -> Symbol {
        // `None` stands for "a constant".
        let eligible = || {
            self.variables
                .iter()
                .enumerate()
                .filter(|(_, v)| v.weight > 0.0)
                .map(|(i, v)| (Some(i), v.weight))
                .chain(
                    self.constants
                        .iter()
                        .filter(|c| c.weight > 0.0)
                        .map(|c| (None, c.weight)),
                )
        };
        match weighted_pick(rng, eligible) {
            Some(Some(i)) => {
                Symbol::Var(u16::try_from(i).expect("validate() allows at most u16::MAX variables"))
            }
            Some(None) => Symbol::Const(self.sample_constant(rng)),
            None => panic!("primitive set has no terminal with a positive weight"),
        }
    }

    /// Draws an ephemeral random constant uniformly from `[low, high)`.
    ///
    /// # Panics
    /// If constants are not enabled, or their range is not a finite, non-empty interval.
    #[track_caller]
    pub fn sample_constant<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let c = self
            .constants
            .as_ref()
            .expect("sample_constant needs a primitive set with constants enabled");
        assert!(
            c.low.is_finite() && c.high.is_finite() && c.low < c.high,
            "constant range [{}, {}) is not a finite, non-empty interval",
            c.low,
            c.high
        );
        rng.random_range(c.low..c.high)
    }

    /// Checks that the set can build trees: at least one terminal with positive weight, only
    /// function symbols in the function list, finite non-negative weights, unique non-empty
    /// variable names, at most `u16::MAX` variables, and a finite, ordered constant range.
    ///
    /// # Errors
    /// [`TreeError::InvalidPrimitiveSet`] naming the first problem.
    pub fn validate(&self) -> Result<(), TreeError> {
        let bad = |reason: String| Err(TreeError::InvalidPrimitiveSet { reason });
        if self.variables.len() > usize::from(u16::MAX) {
            return bad(format!(
                "{} variables, at most {}",
                self.variables.len(),
                u16::MAX
            ));
        }
        for (f, w) in &self.functions {
            if f.is_terminal() {
                return bad(format!("{f:?} is a terminal, not a function"));
            }
            if !(w.is_finite() && *w >= 0.0) {
                return bad(format!(
                    "function {} has weight {w}, expected finite and >= 0",
                    f.name()
                ));
            }
        }
        for (i, v) in self.variables.iter().enumerate() {
            if v.name.trim().is_empty() {
                return bad(format!("variable {i} has an empty name"));
            }
            if !(v.weight.is_finite() && v.weight >= 0.0) {
                return bad(format!(
                    "variable {} has weight {}, expected finite and >= 0",
                    v.name, v.weight
                ));
            }
            if self.variables[..i].iter().any(|o| o.name == v.name) {
                return bad(format!("variable name {} appears twice", v.name));
            }
        }
        let mut terminal_weight: f64 = self.variables.iter().map(|v| v.weight).sum();
        if let Some(c) = &self.constants {
            if !(c.weight.is_finite() && c.weight >= 0.0) {
                return bad(format!(
                    "constant weight {}, expected finite and >= 0",
                    c.weight
                ));
            }
            if !(c.low.is_finite() && c.high.is_finite() && c.low < c.high) {
                return bad(format!(
                    "constant range [{}, {}) is not a finite, non-empty interval",
                    c.low, c.high
                ));
            }
            terminal_weight += c.weight;
        }
        if terminal_weight <= 0.0 {
            return bad("no terminal has a positive weight".to_string());
        }
        Ok(())
    }
}

/// Picks an item with probability proportional to its (positive) weight, or `None` if there
/// are no items. `items` is called twice (sum, then scan) instead of collecting, so drawing
/// never allocates.
fn weighted_pick<R, T, I>(rng: &mut R, items: impl Fn() -> I) -> Option<T>
where
    R: Rng + ?Sized,
    I: Iterator<Item = (T, f64)>,
{
    let total: f64 = items().map(|(_, w)| w).sum();
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    let mut r = rng.random::<f64>() * total;
    let mut last = None;
    for (item, w) in items() {
        if r < w {
            return Some(item);
        }
        r -= w;
        last = Some(item);
    }
    // Rounding in the running subtraction can leave `r` just above the last weight.
    last
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    fn frequencies(n: usize, mut draw: impl FnMut() -> usize, k: usize) -> Vec<f64> {
        let mut counts = vec![0usize; k];
        for _ in 0..n {
            counts[draw()] += 1;
        }
        counts.iter().map(|&c| c as f64 / n as f64).collect()
    }

    #[test]
    fn weighted_function_choice_follows_weights() {
        let ps = PrimitiveSet::new(["x"]).with_weighted_functions(&[
            (Symbol::Add, 1.0),
            (Symbol::Mul, 3.0),
            (Symbol::Sin, 0.0),
        ]);
        let mut rng = stream(1, &[]);
        let f = frequencies(
            20_000,
            || match ps.sample_function(&mut rng).unwrap() {
                Symbol::Add => 0,
                Symbol::Mul => 1,
                other => panic!("drew zero-weight {other:?}"),
            },
            2,
        );
        // Binomial standard error at n = 20 000 is about 0.003.
        assert!((f[0] - 0.25).abs() < 0.02, "{f:?}");
        assert_eq!(ps.function_count(), 2);
        assert_eq!(ps.sample_function_with_arity(&mut rng, 1), None);
        assert_eq!(
            ps.sample_function_with_max_arity(&mut rng, 1),
            None,
            "Sin has weight 0"
        );
    }

    #[test]
    fn terminal_choice_mixes_variables_and_constants() {
        let ps = PrimitiveSet::new(["a", "b"])
            .with_variable_weight(0, 0.0)
            .with_constants(ConstantSpec {
                weight: 1.0,
                low: -2.0,
                high: 3.0,
            });
        assert_eq!(ps.terminal_count(), 2);
        let mut rng = stream(2, &[]);
        let f = frequencies(
            20_000,
            || match ps.sample_terminal(&mut rng) {
                Symbol::Var(1) => 0,
                Symbol::Const(c) => {
                    assert!((-2.0..3.0).contains(&c), "{c}");
                    1
                }
                other => panic!("unexpected terminal {other:?}"),
            },
            2,
        );
        assert!((f[0] - 0.5).abs() < 0.02, "{f:?}");
    }

    #[test]
    #[should_panic(expected = "no terminal")]
    fn no_terminal_panics() {
        let ps = PrimitiveSet::new(["a"]).with_variable_weight(0, 0.0);
        ps.sample_terminal(&mut stream(0, &[]));
    }
}
