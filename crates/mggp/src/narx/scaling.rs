//! Channels on a common scale: the evolution sees every channel divided by its RMS over the
//! training runs, and the models it finds are rewritten exactly into the user's units.
//!
//! **Why.** The genes' building blocks assume values near 1: the analytic quotient's
//! `1e-4` (eq. 10) is negligible beside `b²` only when `|b| ≫ 0.01`, PTC2's constants are
//! drawn from a fixed range, and the least-squares and LM tolerances are relative to the
//! data. A sway angle in radians (±0.05), a force in newtons (±100) and a level in millivolts
//! (thousands) would each make another search. Dividing every channel (inputs, outputs, run
//! constants) by its root mean square over the training runs makes the search see the same
//! numbers whatever the units: data given in millivolts instead of volts give the same model,
//! up to the units, as the same data in volts.
//!
//! **Scaled, not centred.** Channels are divided by their RMS and not shifted: the zero of a
//! measured channel is often physical (the square root of a tank's level, a quotient by a
//! rope length), and centring every channel cost accuracy on the measured Cascaded Tanks data
//! (`docs/bench-records/2026-12-24-evolution-levers.md`). A shift of the data is a change
//! of the problem for a model class with `sqrt` and `aq`, not of units.
//!
//! **Back to the user's units** ([`ChannelScales::unscale_model`]). With `s_v = 1 / σ_v`
//! the scale of regressor `v` and `σ_y` the output's, a scaled model
//! `ŷ/σ_y = θ₀ + Σ θ_i G_i(s ⊙ φ)` is rewritten gene by gene, bottom up, as `G_i(s ⊙ φ) =
//! c_i · H_i(φ)` with `H_i` a tree in the user's variables and `c_i` a number, pushing every
//! factor as high as the identities allow: `(c·A)·(d·B) = (cd)·(A·B)`; `c·A ± d·B =
//! c·(A ± (d/c)·B)` (no node added when `c = d`, as for two lags of one channel);
//! `aq(c·A, B) = c·aq(A, B)`; `sqrt(|c·A|) = sqrt(c)·sqrt(|A|)` (c > 0); `(c·A)² = c²·A²`;
//! `−(c·A) = c·(−A)`. Other functions (`aq`'s denominator, `sin`, `exp`, …) get their
//! argument written out as `Mul(Const(c), A)`. Then `θ_i' = σ_y θ_i c_i` and `θ₀' = σ_y θ₀`.
//! The rewritten model computes the same numbers up to rounding; genes over one channel, or
//! products of channels, keep their node count.

use gp_core::{Symbol, Tree};
use serde::{Deserialize, Serialize};

use super::data::NarxRun;
use super::spec::{NarxSpec, Term};
use crate::model::Model;

/// How the channels are scaled for the evolution ([`super::identify::IdentifyConfig::scaling`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scaling {
    /// The data as given (the paper).
    #[default]
    None,
    /// Every channel divided by its RMS over the training runs (see the module docs).
    Rms,
}

/// The divisor of every channel: `x_scaled = x / σ`.
///
/// # Examples
/// ```
/// use mggp::narx::{Channel, ChannelScales, Coupling, NarxRun, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// let run = NarxRun { name: "r".into(), inputs: vec![vec![3.0, -3.0, 3.0, -3.0]],
///                     outputs: vec![vec![0.0, 2.0, 0.0, 2.0]], constants: vec![] };
/// let scales = ChannelScales::from_runs(&spec, std::slice::from_ref(&run));
/// assert_eq!(scales.inputs(), &[3.0]);
/// let scaled = scales.scale_runs(&[run]);
/// assert_eq!(scaled[0].inputs[0], vec![1.0, -1.0, 1.0, -1.0]);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChannelScales {
    inputs: Vec<f64>,
    outputs: Vec<f64>,
    constants: Vec<f64>,
}

/// The RMS of the values, or 1 when it is zero or not finite (a channel that is all zeros
/// needs no scaling).
fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v * v;
        n += 1;
    }
    let r = (sum / n.max(1) as f64).sqrt();
    if r.is_finite() && r > 0.0 { r } else { 1.0 }
}

impl ChannelScales {
    /// The RMS of every channel over `runs` (a run constant's over the runs' values).
    pub fn from_runs(spec: &NarxSpec, runs: &[NarxRun]) -> ChannelScales {
        let series = |pick: &dyn Fn(&NarxRun) -> &Vec<f64>| {
            rms(runs.iter().flat_map(|r| pick(r).iter().copied()))
        };
        ChannelScales {
            inputs: (0..spec.inputs().len())
                .map(|i| series(&|r: &NarxRun| &r.inputs[i]))
                .collect(),
            outputs: (0..spec.outputs().len())
                .map(|o| series(&|r: &NarxRun| &r.outputs[o]))
                .collect(),
            constants: (0..spec.constants().len())
                .map(|c| rms(runs.iter().map(|r| r.constants[c])))
                .collect(),
        }
    }

    /// Scales of nothing: every divisor 1.
    pub fn identity(spec: &NarxSpec) -> ChannelScales {
        ChannelScales {
            inputs: vec![1.0; spec.inputs().len()],
            outputs: vec![1.0; spec.outputs().len()],
            constants: vec![1.0; spec.constants().len()],
        }
    }

    /// The divisor of each input channel.
    pub fn inputs(&self) -> &[f64] {
        &self.inputs
    }

    /// The divisor of each output channel.
    pub fn outputs(&self) -> &[f64] {
        &self.outputs
    }

    /// The divisor of each run constant.
    pub fn constants(&self) -> &[f64] {
        &self.constants
    }

    /// The runs with every channel divided by its scale.
    pub fn scale_runs(&self, runs: &[NarxRun]) -> Vec<NarxRun> {
        let div = |series: &[Vec<f64>], scales: &[f64]| -> Vec<Vec<f64>> {
            series
                .iter()
                .zip(scales)
                .map(|(s, &d)| s.iter().map(|v| v / d).collect())
                .collect()
        };
        runs.iter()
            .map(|r| NarxRun {
                name: r.name.clone(),
                inputs: div(&r.inputs, &self.inputs),
                outputs: div(&r.outputs, &self.outputs),
                constants: r
                    .constants
                    .iter()
                    .zip(&self.constants)
                    .map(|(v, d)| v / d)
                    .collect(),
            })
            .collect()
    }

    /// The scale of each regressor of output `output`'s model (its channel's).
    fn regressor_scales(&self, spec: &NarxSpec, output: usize) -> Vec<f64> {
        spec.regressors(output)
            .terms()
            .iter()
            .map(|t| match *t {
                Term::Input { channel, .. } => self.inputs[channel],
                Term::Output { channel, .. } => self.outputs[channel],
                Term::Constant { index } => self.constants[index],
            })
            .collect()
    }

    /// Rewrites `model`, a model of output `output` over the scaled regressors, into the same
    /// model over the regressors in the user's units (see the module docs).
    pub fn unscale_model(&self, spec: &NarxSpec, output: usize, model: &Model) -> Model {
        self.rescale_model(spec, output, model, false)
    }

    /// The inverse of [`ChannelScales::unscale_model`]: a model in the user's units rewritten
    /// over the scaled regressors (e.g. a partner model given in the user's units).
    pub fn scale_model(&self, spec: &NarxSpec, output: usize, model: &Model) -> Model {
        self.rescale_model(spec, output, model, true)
    }

    fn rescale_model(&self, spec: &NarxSpec, output: usize, model: &Model, forward: bool) -> Model {
        // A scaled regressor is `φ / σ`: a user-unit variable times `1/σ` when unscaling,
        // and a scaled variable times `σ` when scaling.
        let factors: Vec<f64> = self
            .regressor_scales(spec, output)
            .iter()
            .map(|&s| if forward { s } else { 1.0 / s })
            .collect();
        let out = if forward {
            1.0 / self.outputs[output]
        } else {
            self.outputs[output]
        };
        let (genes, gains): (Vec<Tree>, Vec<f64>) = model
            .genes()
            .iter()
            .map(|g| push_factors(g, &factors))
            .unzip();
        let weights = model
            .weights()
            .iter()
            .zip(&gains)
            .map(|(w, c)| out * w * c)
            .collect();
        Model::new(genes, out * model.bias(), weights)
    }
}

/// A subtree's value as `factor · tree`, `tree` over the target variables.
struct Scaled {
    symbols: Vec<Symbol>,
    factor: f64,
}

impl Scaled {
    /// `factor · tree` written out as one tree (`Mul(Const(factor), tree)`, folded into a
    /// constant, or the tree itself when the factor is 1).
    fn written_out(self) -> Vec<Symbol> {
        if self.factor.to_bits() == 1.0_f64.to_bits() {
            return self.symbols;
        }
        if let [Symbol::Const(c)] = self.symbols[..] {
            return vec![Symbol::Const(c * self.factor)];
        }
        let mut s = Vec::with_capacity(self.symbols.len() + 2);
        s.push(Symbol::Const(self.factor));
        s.extend(self.symbols);
        s.push(Symbol::Mul);
        s
    }
}

/// Rewrites `gene` with variable `v` standing for `factors[v] · v`, as `gain · tree` (see the
/// module docs): returns `(tree, gain)`. Bottom up with an explicit stack (no recursion).
fn push_factors(gene: &Tree, factors: &[f64]) -> (Tree, f64) {
    let mut stack: Vec<Scaled> = Vec::new();
    for s in gene.symbols() {
        let node = match s {
            Symbol::Var(v) => Scaled {
                symbols: vec![s],
                factor: factors[usize::from(v)],
            },
            Symbol::Const(_) => Scaled {
                symbols: vec![s],
                factor: 1.0,
            },
            _ if s.arity() == 2 => {
                let b = stack.pop().expect("a valid tree");
                let a = stack.pop().expect("a valid tree");
                binary(s, a, b)
            }
            _ => {
                let a = stack.pop().expect("a valid tree");
                unary(s, a)
            }
        };
        stack.push(node);
    }
    let root = stack.pop().expect("a tree has a root");
    let tree = Tree::from_postfix(&root.symbols).expect("the rewrite keeps a valid tree");
    (tree, root.factor)
}

fn join(mut a: Vec<Symbol>, b: Vec<Symbol>, op: Symbol) -> Vec<Symbol> {
    a.extend(b);
    a.push(op);
    a
}

fn binary(op: Symbol, a: Scaled, b: Scaled) -> Scaled {
    match op {
        Symbol::Mul => Scaled {
            factor: a.factor * b.factor,
            symbols: join(a.symbols, b.symbols, op),
        },
        Symbol::Add | Symbol::Sub => {
            let factor = a.factor;
            let b = Scaled {
                factor: b.factor / factor,
                symbols: b.symbols,
            };
            Scaled {
                factor,
                symbols: join(a.symbols, b.written_out(), op),
            }
        }
        // aq(c·A, B) = c·aq(A, B); the denominator is written out (its 1e-4 is in the
        // original units of B).
        Symbol::Aq => Scaled {
            factor: a.factor,
            symbols: join(a.symbols, b.written_out(), op),
        },
        _ => unreachable!("binary symbols are + − × aq"),
    }
}

fn unary(op: Symbol, a: Scaled) -> Scaled {
    let with = |factor: f64, mut symbols: Vec<Symbol>| {
        symbols.push(op);
        Scaled { symbols, factor }
    };
    match op {
        // Scales are positive: sqrt(|c·A|) = sqrt(c)·sqrt(|A|).
        Symbol::Sqrt if a.factor > 0.0 => with(a.factor.sqrt(), a.symbols),
        Symbol::Square => with(a.factor * a.factor, a.symbols),
        Symbol::Neg => with(a.factor, a.symbols),
        _ => with(1.0, a.written_out()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gp_core::PrimitiveSet;
    use gp_core::eval::eval_row;
    use gp_core::text::parse_infix;
    use proptest::prelude::*;

    fn ps() -> PrimitiveSet {
        PrimitiveSet::new(["a", "b", "c"]).with_functions(&[
            Symbol::Add,
            Symbol::Sub,
            Symbol::Mul,
            Symbol::Aq,
            Symbol::Sqrt,
            Symbol::Square,
            Symbol::Neg,
            Symbol::Tanh,
        ])
    }

    /// `(gene text, node count after the rewrite)` for factors `[2, 2, 0.5]`.
    fn check(text: &str, nodes: usize) {
        let ps = ps();
        let gene = parse_infix(text, &ps).unwrap();
        let f = [2.0, 2.0, 0.5];
        let (tree, gain) = push_factors(&gene, &f);
        assert_eq!(tree.len(), nodes, "{}", gp_core::text::to_infix(&tree, &ps));
        for row in [[0.3, -1.2, 4.0], [2.0, 0.5, -0.25], [-3.0, 1e-3, 7.0]] {
            let scaled: Vec<f64> = row.iter().zip(&f).map(|(x, s)| x * s).collect();
            let want = eval_row(&gene, &scaled);
            let got = gain * eval_row(&tree, &row);
            approx::assert_relative_eq!(got, want, max_relative = 1e-12, epsilon = 1e-12);
        }
    }

    #[test]
    fn factors_move_up_through_the_identities() {
        check("a", 1);
        check("a * c", 3);
        check("a - b", 3); // same factor: nothing added
        check("a + c", 5); // a + (1/4)·c
        check("sqrt(a * b)", 4);
        check("aq(a, c)", 5); // the denominator written out
        check("aq(a * b, a - b)", 9);
        check("square(a + b) - neg(c)", 9);
        check("tanh(a)", 4);
        check("a + 3", 3); // 2·(a + 1.5)
    }

    fn tree() -> impl Strategy<Value = Tree> {
        let leaf = prop_oneof![
            (0u16..3).prop_map(Symbol::Var),
            (-3.0f64..3.0).prop_map(Symbol::Const),
        ];
        let funcs = [
            Symbol::Add,
            Symbol::Sub,
            Symbol::Mul,
            Symbol::Aq,
            Symbol::Sqrt,
            Symbol::Square,
            Symbol::Neg,
            Symbol::Tanh,
        ];
        (
            prop::collection::vec(leaf, 1..8),
            prop::collection::vec((0usize..funcs.len(), any::<bool>()), 0..10),
        )
            .prop_map(move |(leaves, ops)| {
                // Build a random postfix: push leaves, apply functions while the stack allows.
                let mut out = Vec::new();
                let mut depth = 0usize;
                let mut leaves = leaves.into_iter();
                for (f, push) in ops {
                    if (push || depth < 2)
                        && let Some(l) = leaves.next()
                    {
                        out.push(l);
                        depth += 1;
                    }
                    let op = funcs[f];
                    if depth >= op.arity() && depth > 0 {
                        out.push(op);
                        depth = depth + 1 - op.arity();
                    }
                }
                for l in leaves {
                    out.push(l);
                    depth += 1;
                }
                while depth > 1 {
                    out.push(Symbol::Add);
                    depth -= 1;
                }
                Tree::from_postfix(&out).unwrap()
            })
    }

    proptest! {
        #[test]
        fn the_rewrite_computes_the_same_numbers(
            gene in tree(),
            f in prop::collection::vec(0.01f64..100.0, 3),
            row in prop::collection::vec(-5.0f64..5.0, 3),
        ) {
            let (t, gain) = push_factors(&gene, &f);
            let scaled: Vec<f64> = row.iter().zip(&f).map(|(x, s)| x * s).collect();
            let want = eval_row(&gene, &scaled);
            let got = gain * eval_row(&t, &row);
            prop_assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{want} vs {got}"
            );
        }
    }

    #[test]
    fn models_round_trip_and_predict_alike() {
        use crate::narx::{Channel, Coupling};
        let spec = NarxSpec::new(
            vec![Channel::new("u", [1, 2])],
            vec![Channel::new("y", [1])],
            vec![crate::narx::RunConstant::new("m")],
            Coupling::Uncoupled,
        )
        .unwrap();
        let run = NarxRun {
            name: "r".into(),
            inputs: vec![(0..20).map(|k| f64::from(k) * 30.0 - 200.0).collect()],
            outputs: vec![(0..20).map(|k| 0.01 * f64::from(k % 7)).collect()],
            constants: vec![40.0],
        };
        let scales = ChannelScales::from_runs(&spec, std::slice::from_ref(&run));
        let ps = spec
            .regressors(0)
            .primitive_set()
            .with_functions(&ps().functions().iter().map(|f| f.0).collect::<Vec<_>>());
        let genes = ["u(k-1) * y(k-1)", "aq(u(k-2), m)", "sqrt(y(k-1) + m)"]
            .iter()
            .map(|g| parse_infix(g, &ps).unwrap())
            .collect();
        let scaled_model = Model::new(genes, 0.1, vec![0.5, -2.0, 3.0]);
        let user = scales.unscale_model(&spec, 0, &scaled_model);
        let back = scales.scale_model(&spec, 0, &user);
        let user_runs = [run];
        let scaled_runs = scales.scale_runs(&user_runs);
        let cols = |runs: &[NarxRun]| crate::narx::Regressors::build(&spec, 0, runs).unwrap();
        let (uc, sc) = (cols(&user_runs), cols(&scaled_runs));
        let want: Vec<f64> = scaled_model
            .predict(&sc.column_refs())
            .iter()
            .map(|v| v * scales.outputs()[0])
            .collect();
        for (w, g) in want.iter().zip(user.predict(&uc.column_refs())) {
            approx::assert_relative_eq!(*w, g, max_relative = 1e-12, epsilon = 1e-15);
        }
        for (w, g) in scaled_model
            .predict(&sc.column_refs())
            .iter()
            .zip(back.predict(&sc.column_refs()))
        {
            approx::assert_relative_eq!(*w, g, max_relative = 1e-12, epsilon = 1e-15);
        }
    }
}
