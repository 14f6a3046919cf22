//! The adjoint program of [`super::Evaluator::eval_add_gradient`]: its instructions, its
//! compilation from a tree and the kernels of its backward sweep.

use crate::Symbol;
use crate::tree::Tree;

use super::*;

/// Where a value of the adjoint program's forward sweep comes from.
#[derive(Clone, Copy, Debug)]
pub(super) enum AOperand {
    /// A function node's value buffer.
    Buf(usize),
    /// A data column, read in place.
    Var(usize),
    /// A constant, broadcast.
    Const(f64),
}

/// Forward step of the adjoint program: value buffer `dst ← op(a, b)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct AInstr {
    pub(super) op: Symbol,
    pub(super) dst: usize,
    pub(super) a: AOperand,
    pub(super) b: AOperand,
}

/// The local partial derivative a backward step multiplies by, as a function of one operand
/// value `x` and the node's own value `y` (see the module docs' table).
#[derive(Clone, Copy, Debug)]
pub(super) enum PartialKind {
    /// `∂(a·b)/∂a = b`: `x` is the other factor.
    MulOther,
    /// `∂aq(a, b)/∂a = 1/s(b)`: `x = b`.
    AqA,
    /// `∂aq(a, b)/∂b = −(y/s)·(b/s)`: `x = b`.
    AqB,
    /// A unary function's derivative at `x = a`.
    Unary(Symbol),
}

/// Where a backward step writes.
#[derive(Clone, Copy, Debug)]
pub(super) enum BDst {
    /// A new adjoint buffer.
    Buf(usize),
    /// Added into column `j` of the gradient.
    Grad(usize),
}

/// Backward step: `dst (=|+=) scale · ā · ∂` where `ā` is the parent's adjoint buffer (1 when
/// `adj` is `None`) and `∂` the partial (1 when `partial` is `None`).
#[derive(Clone, Copy, Debug)]
pub(super) struct BInstr {
    pub(super) partial: Option<(PartialKind, AOperand, usize)>,
    pub(super) scale: f64,
    pub(super) adj: Option<usize>,
    pub(super) dst: BDst,
}

/// A compiled adjoint program with its reusable compile-time state.
#[derive(Clone, Debug, Default)]
pub(super) struct AdjointProgram {
    pub(super) forward: Vec<AInstr>,
    pub(super) backward: Vec<BInstr>,
    /// Per node: where its value is.
    pub(super) operand: Vec<AOperand>,
    /// Per node: whether a wanted variable is in its subtree.
    pub(super) live: Vec<bool>,
    /// Per node: its adjoint as (buffer or constant 1, factor).
    pub(super) adj: Vec<(Option<usize>, f64)>,
    /// Value buffers (one per function node) plus adjoint buffers.
    pub(super) buffers: usize,
    /// The gradient rows (indices into `vars`) the backward sweep writes more than once (a
    /// variable that occurs several times), each listed once.
    pub(super) grads: Vec<usize>,
    /// Per gradient row: how many backward steps write it.
    pub(super) writes: Vec<usize>,
}

impl AdjointProgram {
    /// Compiles `tree` for [`Evaluator::eval_add_gradient`] with the given seed and wanted
    /// variables.
    #[track_caller]
    pub(super) fn compile(&mut self, tree: &Tree, ncols: usize, seed: f64, vars: &[u16]) {
        let nodes = tree.nodes();
        self.forward.clear();
        self.backward.clear();
        self.operand.clear();
        self.live.clear();
        self.adj.clear();
        // Forward sweep: every function node gets a value buffer, in postfix order.
        let mut bufs = 0;
        for (k, node) in nodes.iter().enumerate() {
            let (operand, live) = match node.symbol() {
                Symbol::Var(v) => {
                    assert!(
                        usize::from(v) < ncols,
                        "tree uses variable {v} but only {ncols} columns were given"
                    );
                    (AOperand::Var(usize::from(v)), vars.contains(&v))
                }
                Symbol::Const(c) => (AOperand::Const(c), false),
                op => {
                    let (l, r) = children(tree, k);
                    let b = r.map_or(AOperand::Const(0.0), |r| self.operand[r]);
                    self.forward.push(AInstr {
                        op,
                        dst: bufs,
                        a: self.operand[l],
                        b,
                    });
                    bufs += 1;
                    (
                        AOperand::Buf(bufs - 1),
                        self.live[l] || r.is_some_and(|r| self.live[r]),
                    )
                }
            };
            self.operand.push(operand);
            self.live.push(live);
            self.adj.push((None, 0.0));
        }
        // Backward sweep, from the root: parents come after their children in postfix order.
        let root = nodes.len() - 1;
        self.adj[root] = (None, seed);
        if let Symbol::Var(v) = nodes[root].symbol() {
            self.leaf(v, vars, None, seed, None);
        }
        for k in (0..nodes.len()).rev() {
            let op = nodes[k].symbol();
            if op.is_terminal() || !self.live[k] {
                continue;
            }
            let (abuf, scale) = self.adj[k];
            let AOperand::Buf(ybuf) = self.operand[k] else {
                unreachable!("a function node has a value buffer")
            };
            let (l, r) = children(tree, k);
            for (child, other) in [(Some(l), r), (r, Some(l))] {
                let Some(c) = child else { continue };
                if !self.live[c] {
                    continue;
                }
                let first = c == l;
                // The child's adjoint: a factor on the parent's (no loop), or a partial.
                let linear = match op {
                    Symbol::Add => Some(scale),
                    Symbol::Sub => Some(if first { scale } else { -scale }),
                    Symbol::Neg => Some(-scale),
                    Symbol::Mul => match other.map(|o| self.operand[o]) {
                        Some(AOperand::Const(v)) => Some(scale * v),
                        _ => None,
                    },
                    Symbol::Aq if first => match other.map(|o| self.operand[o]) {
                        Some(AOperand::Const(v)) => Some(scale * (1.0 / aq_denominator(v))),
                        _ => None,
                    },
                    _ => None,
                };
                let partial = match (linear, op) {
                    (Some(_), _) => None,
                    (None, Symbol::Mul) => Some((
                        PartialKind::MulOther,
                        self.operand[other.unwrap_or(c)],
                        ybuf,
                    )),
                    (None, Symbol::Aq) => Some((
                        if first {
                            PartialKind::AqA
                        } else {
                            PartialKind::AqB
                        },
                        self.operand[r.unwrap_or(c)],
                        ybuf,
                    )),
                    (None, unary) => Some((PartialKind::Unary(unary), self.operand[c], ybuf)),
                };
                let factor = linear.unwrap_or(scale);
                match nodes[c].symbol() {
                    Symbol::Var(v) => self.leaf(v, vars, abuf, factor, partial),
                    _ => match partial {
                        None => self.adj[c] = (abuf, factor),
                        Some(p) => {
                            self.backward.push(BInstr {
                                partial: Some(p),
                                scale: factor,
                                adj: abuf,
                                dst: BDst::Buf(bufs),
                            });
                            self.adj[c] = (Some(bufs), 1.0);
                            bufs += 1;
                        }
                    },
                }
            }
        }
        self.buffers = bufs;
        // Rows written once are added into `grad` directly (the same sum); rows written
        // several times are summed in a buffer first.
        self.writes.clear();
        self.writes.resize(vars.len(), 0);
        for ins in &self.backward {
            if let BDst::Grad(j) = ins.dst {
                self.writes[j] += 1;
            }
        }
        self.grads.clear();
        self.grads
            .extend((0..vars.len()).filter(|&j| self.writes[j] > 1));
    }

    /// A wanted variable's leaf: its adjoint is added into every gradient column of `v`.
    fn leaf(
        &mut self,
        v: u16,
        vars: &[u16],
        adj: Option<usize>,
        scale: f64,
        partial: Option<(PartialKind, AOperand, usize)>,
    ) {
        for (j, _) in vars.iter().enumerate().filter(|&(_, &w)| w == v) {
            self.backward.push(BInstr {
                partial,
                scale,
                adj,
                dst: BDst::Grad(j),
            });
        }
    }
}

/// The children `(left, right)` of function node `k` (postfix: the right child ends just
/// before its parent, the left one before the right's subtree).
pub(super) fn children(tree: &Tree, k: usize) -> (usize, Option<usize>) {
    if tree.nodes()[k].symbol().arity() == 1 {
        (k - 1, None)
    } else {
        let r = k - 1;
        (r - tree.nodes()[r].len(), Some(r))
    }
}

/// `dst += scale · adj` (or `+= scale` without an adjoint buffer), canonicalising NaN.
#[inline(always)]
pub(super) fn adjoint_add(dst: &mut [f64], scale: f64, adj: Option<&[f64]>) {
    match adj {
        Some(a) => {
            for (d, &x) in dst.iter_mut().zip(a) {
                *d = canonical(*d + scale * x);
            }
        }
        None => {
            for d in dst.iter_mut() {
                *d = canonical(*d + scale);
            }
        }
    }
}

/// `dst = scale · adj · ∂(x, y)`, or `dst += …` when accumulating into a gradient.
#[inline(always)]
pub(super) fn adjoint_kernel(
    dst: &mut [f64],
    accumulate: bool,
    scale: f64,
    adj: Option<&[f64]>,
    x: &[f64],
    y: &[f64],
    p: impl Fn(f64, f64) -> f64,
) {
    let n = dst.len();
    let (x, y) = (&x[..n], &y[..n]);
    match (adj, accumulate) {
        (Some(a), false) => {
            let a = &a[..n];
            for i in 0..n {
                dst[i] = scale * a[i] * p(x[i], y[i]);
            }
        }
        (Some(a), true) => {
            let a = &a[..n];
            for i in 0..n {
                dst[i] = canonical(dst[i] + scale * a[i] * p(x[i], y[i]));
            }
        }
        (None, false) => {
            for i in 0..n {
                dst[i] = scale * p(x[i], y[i]);
            }
        }
        (None, true) => {
            for i in 0..n {
                dst[i] = canonical(dst[i] + scale * p(x[i], y[i]));
            }
        }
    }
}

/// One backward step with a partial; the partials are those of [`tangent`] (module docs).
#[inline(always)]
pub(super) fn adjoint_partial(
    kind: PartialKind,
    dst: &mut [f64],
    acc: bool,
    scale: f64,
    adj: Option<&[f64]>,
    x: &[f64],
    y: &[f64],
) {
    match kind {
        PartialKind::MulOther => adjoint_kernel(dst, acc, scale, adj, x, y, |x, _| x),
        PartialKind::AqA => {
            adjoint_kernel(dst, acc, scale, adj, x, y, |b, _| 1.0 / aq_denominator(b))
        }
        PartialKind::AqB => adjoint_kernel(dst, acc, scale, adj, x, y, |b, y| {
            let s = aq_denominator(b);
            -(y / s) * (b / s)
        }),
        PartialKind::Unary(op) => match op {
            Symbol::Square => adjoint_kernel(dst, acc, scale, adj, x, y, |a, _| 2.0 * a),
            Symbol::Sqrt => adjoint_kernel(dst, acc, scale, adj, x, y, |a, y| {
                if a == 0.0 {
                    0.0
                } else {
                    a.signum() / (2.0 * y)
                }
            }),
            Symbol::Sin => adjoint_kernel(dst, acc, scale, adj, x, y, |a, _| a.cos()),
            Symbol::Cos => adjoint_kernel(dst, acc, scale, adj, x, y, |a, _| -a.sin()),
            Symbol::Tanh => adjoint_kernel(dst, acc, scale, adj, x, y, |_, y| 1.0 - y * y),
            Symbol::Exp => adjoint_kernel(dst, acc, scale, adj, x, y, |a, y| {
                if a > EXP_CLAMP { 0.0 } else { y }
            }),
            Symbol::Log => adjoint_kernel(dst, acc, scale, adj, x, y, |a, _| {
                if a.abs() > LARGE {
                    1.0 / a
                } else {
                    a / (a * a + LOG_EPS)
                }
            }),
            other => unreachable!("{other:?} has no partial step"),
        },
    }
}
