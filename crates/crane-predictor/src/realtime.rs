//! A real-time predictor for model predictive control: crane models compiled to flat code
//! that predicts the next `P` steps from the current history without allocating.
//!
//! Time convention: predictions start at sample `k`. The caller gives the measured outputs up
//! to `y(k-1)`, the applied inputs up to `u(k-1)` and the planned inputs `u(k) … u(k+P-2)`
//! (the last prediction, `y(k+P-1)`, needs inputs up to `u(k+P-2)` only). Step `j` evaluates
//! each one-step model with the measured outputs where they exist and the predictions of
//! steps `< j` in their place (the iterated predictor of Figure 3b of the paper); with two
//! models (coupled position and sway) each feeds its prediction back into both.
//!
//! A diverging model gives non-finite predictions; they are returned as they are.

use gp_core::Symbol;
use gp_core::eval::apply;

use crate::error::PredictorError;
use crate::model::CraneModel;
use crate::terminals::{Output, RunConstants, Terminal};

/// Where a terminal's value comes from at each step.
#[derive(Clone, Copy, Debug)]
enum Source {
    Input(usize),
    Output(usize, usize),
    Constant(Terminal),
}

/// One model compiled to postfix code over terminal slots.
#[derive(Clone, Debug)]
struct Compiled {
    output: Output,
    code: Vec<Symbol>,
    gene_ends: Vec<usize>,
    weights: Vec<f64>,
    bias: f64,
    sources: Vec<Source>,
}

impl Compiled {
    /// `ŷ = θ₀ + Σ θᵢ·Gᵢ(t)`, genes by a value stack, summed left to right.
    #[inline]
    fn eval(&self, t: &[f64], stack: &mut [f64]) -> f64 {
        let mut y = self.bias;
        let mut start = 0;
        for (&end, &w) in self.gene_ends.iter().zip(&self.weights) {
            let mut sp = 0usize;
            for &s in &self.code[start..end] {
                match s {
                    Symbol::Var(v) => {
                        stack[sp] = t[usize::from(v)];
                        sp += 1;
                    }
                    Symbol::Const(c) => {
                        stack[sp] = c;
                        sp += 1;
                    }
                    binary if binary.arity() == 2 => {
                        sp -= 1;
                        stack[sp - 1] = apply(binary, stack[sp - 1], stack[sp]);
                    }
                    unary => stack[sp - 1] = apply(unary, stack[sp - 1], 0.0),
                }
            }
            y += w * stack[0];
            start = end;
        }
        y
    }
}

/// Past and planned signals for one prediction; every slice is oldest first.
#[derive(Clone, Copy, Debug)]
pub struct History<'a> {
    /// Applied inputs, the last one `u(k-1)`; at least [`RealtimePredictor::input_history`].
    pub u_past: &'a [f64],
    /// Planned inputs `u(k) … u(k+P-2)`: at least `P - 1` values (extra ones are ignored).
    pub u_future: &'a [f64],
    /// Measured positions, the last one `x(k-1)`; at least
    /// [`RealtimePredictor::output_history`] when a model reads `x`, else may be empty.
    pub x_past: &'a [f64],
    /// Measured sway angles, the last one `α(k-1)`; as `x_past`.
    pub alpha_past: &'a [f64],
}

/// One or two compiled crane models (one per output) iterated together over a fixed horizon.
///
/// # Examples
/// ```
/// use crane_predictor::{CraneModel, History, Output, RealtimePredictor, RunConstants, Terminal};
/// use gp_core::{Symbol, Tree};
/// // x(k) = 2 x(k-1) - x(k-2): a constant velocity.
/// let terms = vec![
///     Terminal::Output { output: Output::Position, lag: 1 },
///     Terminal::Output { output: Output::Position, lag: 2 },
/// ];
/// let genes = vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))];
/// let model = CraneModel::new(Output::Position, terms, genes, 0.0, vec![2.0, -1.0]).unwrap();
/// let constants = RunConstants { mass: 10.0, gravity: 9.81, rope_length: 1.0, sample_time: 0.1 };
/// let mut p = RealtimePredictor::new(&[&model], 3, constants).unwrap();
/// let mut out = [0.0; 3];
/// let h = History { u_past: &[], u_future: &[0.0, 0.0], x_past: &[1.0, 2.0], alpha_past: &[] };
/// p.predict(&h, &mut out).unwrap();
/// assert_eq!(out, [3.0, 4.0, 5.0]);
/// ```
#[derive(Clone, Debug)]
pub struct RealtimePredictor {
    models: Vec<Compiled>,
    outputs: Vec<Output>,
    horizon: usize,
    input_history: usize,
    output_history: usize,
    constants: RunConstants,
    /// `offset` past samples then `horizon` predicted ones, per output (indexed by
    /// `Output::index`), and the same for the input.
    y_buf: [Vec<f64>; 2],
    u_buf: Vec<f64>,
    terminal_values: Vec<f64>,
    stack: Vec<f64>,
}

impl RealtimePredictor {
    /// Compiles models (at most one per output) for predictions over `horizon` steps.
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] for no models, two models of one output, a model
    /// that reads an output no model predicts, or a zero horizon; [`PredictorError::InvalidData`]
    /// for bad run constants.
    pub fn new(
        models: &[&CraneModel],
        horizon: usize,
        constants: RunConstants,
    ) -> Result<RealtimePredictor, PredictorError> {
        let bad = |reason: String| Err(PredictorError::InvalidSettings { reason });
        if models.is_empty() {
            return bad("a real-time predictor needs at least one model".into());
        }
        if horizon == 0 {
            return bad("prediction horizon 0, expected at least 1 step".into());
        }
        constants.validate()?;
        let outputs: Vec<Output> = models.iter().map(|m| m.output()).collect();
        if outputs.len() == 2 && outputs[0] == outputs[1] {
            return bad(format!(
                "two models of the {} given, expected one per output",
                outputs[0]
            ));
        }
        let mut input_history = 0;
        let mut output_history = 0;
        let mut compiled = Vec::with_capacity(models.len());
        let mut max_stack = 1;
        let mut max_terminals = 0;
        for m in models {
            for read in m.outputs_read() {
                if !outputs.contains(&read) {
                    return bad(format!(
                        "the {} model reads {} lags but no {} model is given to predict them",
                        m.output(),
                        read.symbol(),
                        read
                    ));
                }
            }
            let sources: Vec<Source> = m
                .terminals()
                .iter()
                .map(|&t| match t {
                    Terminal::Input { lag } => {
                        input_history = input_history.max(lag);
                        Source::Input(lag)
                    }
                    Terminal::Output { output, lag } => {
                        output_history = output_history.max(lag);
                        Source::Output(output.index(), lag)
                    }
                    c => Source::Constant(c),
                })
                .collect();
            let mut code = Vec::new();
            let mut gene_ends = Vec::new();
            for g in m.genes() {
                let mut sp: usize = 0;
                for s in g.symbols() {
                    sp = sp + 1 - s.arity();
                    max_stack = max_stack.max(sp);
                    code.push(s);
                }
                gene_ends.push(code.len());
            }
            max_terminals = max_terminals.max(sources.len());
            compiled.push(Compiled {
                output: m.output(),
                code,
                gene_ends,
                weights: m.weights().to_vec(),
                bias: m.bias(),
                sources,
            });
        }
        // Operand stacks of postfix code need at most (number of leaves) slots; `max_stack`
        // is the exact peak found above.
        let offset = input_history.max(output_history);
        Ok(RealtimePredictor {
            models: compiled,
            outputs,
            horizon,
            input_history,
            output_history,
            constants,
            y_buf: [vec![0.0; offset + horizon], vec![0.0; offset + horizon]],
            u_buf: vec![0.0; offset + horizon],
            terminal_values: vec![0.0; max_terminals],
            stack: vec![0.0; max_stack],
        })
    }

    /// Replaces the run constants (e.g. after a change of rope length).
    ///
    /// # Errors
    /// [`PredictorError::InvalidData`] for bad constants.
    pub fn set_constants(&mut self, constants: RunConstants) -> Result<(), PredictorError> {
        constants.validate()?;
        self.constants = constants;
        Ok(())
    }

    /// The outputs predicted, in the order of the models given to [`RealtimePredictor::new`]
    /// (and of the blocks of `out` in [`RealtimePredictor::predict`]).
    pub fn outputs(&self) -> &[Output] {
        &self.outputs
    }

    /// The number of steps predicted.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Past inputs needed: the largest input lag.
    pub fn input_history(&self) -> usize {
        self.input_history
    }

    /// Past outputs needed: the largest output lag.
    pub fn output_history(&self) -> usize {
        self.output_history
    }

    fn offset(&self) -> usize {
        self.input_history.max(self.output_history)
    }

    /// Predicts `y(k) … y(k+P-1)` of every output into `out` (length `outputs().len() · P`,
    /// output-major: `out[o·P + j]` is output `o` at `k + j`). Allocates nothing.
    ///
    /// # Errors
    /// [`PredictorError::InvalidData`] when a history is shorter than needed or `out` has the
    /// wrong length.
    pub fn predict(
        &mut self,
        history: &History<'_>,
        out: &mut [f64],
    ) -> Result<(), PredictorError> {
        let p = self.horizon;
        let offset = self.offset();
        if out.len() != self.outputs.len() * p {
            return Err(PredictorError::InvalidData {
                reason: format!(
                    "output buffer of {} values, expected {}",
                    out.len(),
                    self.outputs.len() * p
                ),
            });
        }
        check_len("u_past", history.u_past, self.input_history)?;
        check_len("u_future", history.u_future, p - 1)?;
        let nu = self.input_history;
        self.u_buf[offset - nu..offset]
            .copy_from_slice(&history.u_past[history.u_past.len() - nu..]);
        self.u_buf[offset..offset + p - 1].copy_from_slice(&history.u_future[..p - 1]);
        let ny = self.output_history;
        for &o in &self.outputs {
            let (name, past) = match o {
                Output::Position => ("x_past", history.x_past),
                Output::Sway => ("alpha_past", history.alpha_past),
            };
            let reads = self.models.iter().any(|m| {
                m.sources
                    .iter()
                    .any(|s| matches!(s, Source::Output(i, _) if *i == o.index()))
            });
            if reads {
                check_len(name, past, ny)?;
                self.y_buf[o.index()][offset - ny..offset]
                    .copy_from_slice(&past[past.len() - ny..]);
            }
        }
        for j in 0..p {
            let now = offset + j;
            for (mi, m) in self.models.iter().enumerate() {
                for (slot, src) in self.terminal_values.iter_mut().zip(&m.sources) {
                    *slot = match *src {
                        Source::Input(lag) => self.u_buf[now - lag],
                        Source::Output(o, lag) => self.y_buf[o][now - lag],
                        Source::Constant(t) => self.constants.value(t).expect("a run constant"),
                    };
                }
                out[mi * p + j] = m.eval(&self.terminal_values, &mut self.stack);
            }
            // Feed back only after every model has used the values of steps < j.
            for (mi, m) in self.models.iter().enumerate() {
                self.y_buf[m.output.index()][now] = out[mi * p + j];
            }
        }
        Ok(())
    }

    /// The one-step prediction of model `index` from the values of its terminals (in the
    /// model's terminal order), by the compiled code.
    ///
    /// # Panics
    /// If `index` is out of range or `terminal_values` is shorter than the model's terminals.
    #[track_caller]
    pub fn one_step(&mut self, index: usize, terminal_values: &[f64]) -> f64 {
        let m = &self.models[index];
        assert!(
            terminal_values.len() >= m.sources.len(),
            "{} terminal values for a model of {} terminals",
            terminal_values.len(),
            m.sources.len()
        );
        m.eval(terminal_values, &mut self.stack)
    }
}

fn check_len(name: &str, s: &[f64], need: usize) -> Result<(), PredictorError> {
    if s.len() < need {
        Err(PredictorError::InvalidData {
            reason: format!(
                "{name} has {} samples, the models need at least {need}",
                s.len()
            ),
        })
    } else {
        Ok(())
    }
}
