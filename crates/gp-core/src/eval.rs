//! Tree evaluation: a naive recursive reference ([`eval_row`]), the fast batched
//! [`Evaluator`], and forward-mode derivatives ([`Evaluator::eval_with_derivatives`]).
//!
//! Everything follows the scalar definitions in [`crate::functions`] exactly, so the three
//! paths give bit-identical values row by row (Rust never contracts `a * b + c` into a fused
//! multiply-add, and every operation is element-wise, so neither batching nor chunk
//! boundaries change a single bit). NaN results are all returned as the canonical
//! [`f64::NAN`], since vectorised and scalar code may differ in a NaN's sign or payload.
//!
//! # How the batched evaluator works
//! A tree is first compiled into a short register program: the postfix value stack becomes a
//! set of scratch *slots*, one chunk of rows each. Terminals never occupy a slot: an operand
//! is either a slot, a data column (read in place) or a constant (broadcast). The rows are
//! then processed in chunks small enough for the L1 cache (default [`DEFAULT_CHUNK`] rows);
//! per chunk every instruction is one tight, branch-free loop over slices, which the
//! compiler vectorises. Nothing is allocated once the evaluator's buffers have grown to the
//! largest tree seen.
//!
//! # Derivatives and their definitions at non-smooth points
//! [`Evaluator::eval_with_derivatives`] propagates tangents forward (dual numbers) next to
//! the values. The partial derivatives are the textbook ones of the functions in
//! [`crate::functions`]:
//!
//! | symbol | value `y` | `∂y/∂a` | `∂y/∂b` |
//! |---|---|---|---|
//! | `a + b` | | 1 | 1 |
//! | `a − b` | | 1 | −1 |
//! | `a × b` | | `b` | `a` |
//! | `aq(a, b)` | `a / s`, `s = sqrt(b² + 1e-4)` | `1 / s` | `−(y/s)·(b/s)` |
//! | `−a` | | −1 | |
//! | `a²` | | `2a` | |
//! | `sqrt(|a|)` | | `sign(a) / (2y)` for `a ≠ 0`, **0 at `a = 0`** | |
//! | `sin a` | | `cos a` | |
//! | `cos a` | | `−sin a` | |
//! | `tanh a` | | `1 − y²` | |
//! | `exp(min(a, 100))` | | `y` for `a ≤ 100`, **0 for `a > 100`** (NaN for NaN `a`) | |
//! | `½·ln(a² + 1e-4)` | | `a / (a² + 1e-4)` (`1/a` past [`LARGE`]) | |
//!
//! At the two kinks the one-sided derivatives disagree (`±∞` for `sqrt(|a|)` at 0; `e^100`
//! and 0 for the clamped exponential at 100); the finite choices above keep Jacobians finite
//! and match the left-hand derivative of the exponential. Where [`aq`] clamps an overflowing
//! quotient to `±f64::MAX`, the derivative is still that of the unclamped formula. Sub-expressions that do not depend
//! on any differentiation target are tracked at compile time and contribute no term at all
//! (so `0 · ∞` never turns a derivative into NaN through a branch that does not depend on
//! the target).

use crate::functions::{EXP_CLAMP, LARGE, LOG_EPS, aq, aq_denominator, pexp, plog, psqrt};
use crate::tree::{Symbol, Tree};

/// Rows per chunk unless set with [`Evaluator::with_chunk_size`]: 128 rows of `f64` are 1 KiB
/// per slot, so even deep trees keep their scratch inside a 32 KiB L1 data cache.
pub const DEFAULT_CHUNK: usize = 128;

/// Applies a function symbol to its operands (`b` is ignored by unary functions), following
/// [`crate::functions`] exactly: the scalar kernel every evaluator shares, also for callers
/// that run their own interpreter (e.g. an allocation-free real-time predictor).
///
/// # Panics
/// For a terminal symbol.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, eval::apply};
/// assert_eq!(apply(Symbol::Sub, 5.0, 3.0), 2.0);
/// assert_eq!(apply(Symbol::Neg, 4.0, 0.0), -4.0);
/// ```
#[inline(always)]
pub fn apply(symbol: Symbol, a: f64, b: f64) -> f64 {
    match symbol {
        Symbol::Add => a + b,
        Symbol::Sub => a - b,
        Symbol::Mul => a * b,
        Symbol::Aq => aq(a, b),
        Symbol::Neg => -a,
        Symbol::Square => a * a,
        Symbol::Sqrt => psqrt(a),
        Symbol::Sin => a.sin(),
        Symbol::Cos => a.cos(),
        Symbol::Tanh => a.tanh(),
        Symbol::Exp => pexp(a),
        Symbol::Log => plog(a),
        Symbol::Var(_) | Symbol::Const(_) => unreachable!("terminals are not applied"),
    }
}

/// Evaluates `tree` on one data row by plain recursion: `row[v]` is the value of `Var(v)`.
///
/// This is the reference the batched [`Evaluator`] is tested against; it is simple rather
/// than fast.
///
/// # Panics
/// If the tree uses a variable index `>= row.len()`.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree, eval::eval_row};
/// let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul]).unwrap();
/// assert_eq!(eval_row(&t, &[3.0, 4.0]), 12.0);
/// ```
#[track_caller]
pub fn eval_row(tree: &Tree, row: &[f64]) -> f64 {
    canonical(eval_node(tree, tree.len() - 1, row))
}

/// NaN results leave every evaluator as the canonical quiet NaN [`f64::NAN`]: vectorised and
/// scalar code (and different chunk boundaries) may produce NaNs of different sign or
/// payload, and this keeps results bitwise reproducible at the cost of one select per row.
#[inline(always)]
fn canonical(x: f64) -> f64 {
    if x.is_nan() { f64::NAN } else { x }
}

/// Copies `src` to `dst`, canonicalising NaNs.
#[inline(always)]
fn store(dst: &mut [f64], src: &[f64]) {
    for (d, &x) in dst.iter_mut().zip(src) {
        *d = canonical(x);
    }
}

#[track_caller]
fn eval_node(tree: &Tree, i: usize, row: &[f64]) -> f64 {
    let node = &tree.nodes()[i];
    match node.symbol() {
        Symbol::Var(v) => {
            let v = usize::from(v);
            assert!(
                v < row.len(),
                "tree uses variable {v} but the row has only {} values",
                row.len()
            );
            row[v]
        }
        Symbol::Const(c) => c,
        s if s.arity() == 1 => apply(s, eval_node(tree, i - 1, row), 0.0),
        s => {
            // Postfix: the right child ends just before the parent, the left child before it.
            let right = i - 1;
            let left = right - tree.nodes()[right].len();
            apply(s, eval_node(tree, left, row), eval_node(tree, right, row))
        }
    }
}

/// Evaluates `tree` on column-major data, allocating the result (the convenient tier; use
/// [`Evaluator::eval_into`] in loops).
///
/// `columns[v]` is the data column of `Var(v)`; all columns have the same length, which is
/// the number of rows. With no columns there are no rows and the result is empty.
///
/// # Panics
/// As [`Evaluator::eval_into`].
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree, eval::evaluate};
/// let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Const(1.0), Symbol::Add]).unwrap();
/// assert_eq!(evaluate(&t, &[&[1.0, 2.0, 3.0]]), [2.0, 3.0, 4.0]);
/// ```
#[track_caller]
pub fn evaluate(tree: &Tree, columns: &[&[f64]]) -> Vec<f64> {
    let n = columns.first().map_or(0, |c| c.len());
    let mut out = vec![0.0; n];
    Evaluator::new().eval_into(tree, columns, &mut out);
    out
}

/// What [`Evaluator::eval_with_derivatives`] differentiates by.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrt {
    /// The variable (data column) `Var(v)`: the derivative sums over every occurrence.
    Var(u16),
    /// The constant at this node index (postfix order) of the tree being evaluated.
    Const(usize),
}

/// Where an instruction's operand comes from.
#[derive(Clone, Copy, Debug)]
enum Operand {
    /// The scratch slot implied by the operand's stack position.
    Slot,
    /// A data column, read in place.
    Var(usize),
    /// A constant, broadcast.
    Const(f64),
}

/// One function application of the compiled value program: `slot ← op(a, b)`.
#[derive(Clone, Copy, Debug)]
struct Instr {
    op: Symbol,
    slot: usize,
    a: Operand,
    b: Operand,
}

/// One step of the compiled derivative program (terminals included: in the derivative pass
/// every stack position is materialised in its slot).
#[derive(Clone, Copy, Debug)]
struct DInstr {
    op: Symbol,
    slot: usize,
}

/// A tree evaluator with reusable scratch buffers: make one per worker thread and reuse it.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree, eval::Evaluator};
/// // aq(x0, x1)
/// let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Aq]).unwrap();
/// let x0 = [3.0, -1.0];
/// let x1 = [2.0, 0.0];
/// let mut out = [0.0; 2];
/// let mut ev = Evaluator::new();
/// ev.eval_into(&t, &[&x0, &x1], &mut out);
/// assert!((out[0] - 1.5).abs() < 1e-4);
/// assert!((out[1] + 100.0).abs() < 1e-12);
/// ```
#[derive(Clone, Debug)]
pub struct Evaluator {
    chunk: usize,
    program: Vec<Instr>,
    stack: Vec<Operand>,
    scratch: Vec<f64>,
    dprogram: Vec<DInstr>,
    /// Per derivative-program step and target: bit 0 = the step's first operand (or a
    /// terminal's own value) depends on the target, bit 1 = the second operand does.
    live: Vec<u8>,
    /// Compile-time tangent liveness of each stack position, `nwrt` entries per position.
    live_stack: Vec<bool>,
    dscratch: Vec<f64>,
    tmp: Vec<f64>,
    dtmp: Vec<f64>,
    zeros: Vec<f64>,
}

impl Default for Evaluator {
    fn default() -> Self {
        Evaluator::new()
    }
}

/// A source of operand values for one chunk.
#[derive(Clone, Copy)]
enum Src<'a> {
    /// The destination slot itself (in-place update).
    InPlace,
    Slice(&'a [f64]),
    Const(f64),
}

impl Evaluator {
    /// An evaluator with [`DEFAULT_CHUNK`] rows per chunk and empty buffers.
    pub fn new() -> Self {
        Evaluator::with_chunk_size(DEFAULT_CHUNK)
    }

    /// An evaluator processing `rows` rows per chunk. Results do not depend on it (bit for
    /// bit); only speed does.
    ///
    /// # Panics
    /// If `rows` is 0.
    #[track_caller]
    pub fn with_chunk_size(rows: usize) -> Self {
        assert!(rows > 0, "an evaluator needs at least one row per chunk");
        Evaluator {
            chunk: rows,
            program: Vec::new(),
            stack: Vec::new(),
            scratch: Vec::new(),
            dprogram: Vec::new(),
            live: Vec::new(),
            live_stack: Vec::new(),
            dscratch: Vec::new(),
            tmp: Vec::new(),
            dtmp: Vec::new(),
            zeros: Vec::new(),
        }
    }

    /// Rows per chunk.
    pub fn chunk_size(&self) -> usize {
        self.chunk
    }

    /// Evaluates `tree` on every row: `columns[v]` is the data column of `Var(v)`, all of
    /// length `out.len()`, and `out[r]` receives the value at row `r`.
    ///
    /// No allocation happens once the evaluator has seen a tree at least this deep.
    ///
    /// # Panics
    /// If a column's length differs from `out.len()`, or the tree uses a variable index
    /// `>= columns.len()`.
    #[track_caller]
    pub fn eval_into(&mut self, tree: &Tree, columns: &[&[f64]], out: &mut [f64]) {
        let n = out.len();
        check_columns(columns, n);
        let slots = self.compile(tree, columns.len());
        let chunk = self.chunk;
        grow(&mut self.scratch, slots * chunk);
        if self.program.is_empty() {
            // A single terminal.
            match self.stack[0] {
                Operand::Var(v) => store(out, columns[v]),
                Operand::Const(c) => out.fill(canonical(c)),
                Operand::Slot => unreachable!("a lone terminal occupies no slot"),
            }
            return;
        }
        let mut start = 0;
        while start < n {
            let len = chunk.min(n - start);
            for ins in &self.program {
                let p = ins.slot;
                let (lo, hi) = self.scratch.split_at_mut((p + 1) * chunk);
                let dst = &mut lo[p * chunk..p * chunk + len];
                let a = match ins.a {
                    Operand::Slot => Src::InPlace,
                    Operand::Var(v) => Src::Slice(&columns[v][start..start + len]),
                    Operand::Const(c) => Src::Const(c),
                };
                if ins.op.arity() == 1 {
                    run_unary(ins.op, dst, a);
                } else {
                    let b = match ins.b {
                        Operand::Slot => Src::Slice(&hi[..len]),
                        Operand::Var(v) => Src::Slice(&columns[v][start..start + len]),
                        Operand::Const(c) => Src::Const(c),
                    };
                    run_binary(ins.op, dst, a, b);
                }
            }
            store(&mut out[start..start + len], &self.scratch[..len]);
            start += len;
        }
    }

    /// Value and partial derivatives in one forward-mode pass.
    ///
    /// `columns` and `out` are as in [`Evaluator::eval_into`]; `wrt[j]` says what to
    /// differentiate by, and `dout` is column-major: `dout[j*n .. (j+1)*n]` receives
    /// `∂tree/∂wrt[j]` at every row (`n = out.len()`). A target the tree does not depend on
    /// gets zeros. The definitions at non-smooth points are in the [module docs](self).
    ///
    /// # Panics
    /// As [`Evaluator::eval_into`]; also if `dout.len() != wrt.len() * out.len()`, or a
    /// [`Wrt::Const`] index is not a constant node of `tree`.
    ///
    /// # Examples
    /// ```
    /// use gp_core::{Symbol, Tree, eval::{Evaluator, Wrt}};
    /// // 2.5 * x0 * x0: ∂/∂x0 = 5 x0, ∂/∂c = x0²
    /// let t = Tree::from_postfix(&[Symbol::Const(2.5), Symbol::Var(0), Symbol::Mul,
    ///                              Symbol::Var(0), Symbol::Mul]).unwrap();
    /// let (mut out, mut dout) = ([0.0; 2], [0.0; 4]);
    /// Evaluator::new().eval_with_derivatives(&t, &[&[1.0, 2.0]], &[Wrt::Var(0), Wrt::Const(0)],
    ///                                        &mut out, &mut dout);
    /// assert_eq!(out, [2.5, 10.0]);
    /// assert_eq!(dout, [5.0, 10.0, 1.0, 4.0]);
    /// ```
    #[track_caller]
    pub fn eval_with_derivatives(
        &mut self,
        tree: &Tree,
        columns: &[&[f64]],
        wrt: &[Wrt],
        out: &mut [f64],
        dout: &mut [f64],
    ) {
        let n = out.len();
        let nw = wrt.len();
        check_columns(columns, n);
        assert_eq!(
            dout.len(),
            nw * n,
            "dout has {} entries, expected {} targets × {n} rows",
            dout.len(),
            nw
        );
        for w in wrt {
            if let Wrt::Const(k) = *w {
                assert!(
                    matches!(
                        tree.nodes().get(k).map(|n| n.symbol()),
                        Some(Symbol::Const(_))
                    ),
                    "Wrt::Const({k}) does not name a constant node of a tree of {} nodes",
                    tree.len()
                );
            }
        }
        let slots = self.compile_derivatives(tree, columns.len(), wrt);
        let chunk = self.chunk;
        grow(&mut self.scratch, slots * chunk);
        grow(&mut self.dscratch, slots * nw * chunk);
        grow(&mut self.tmp, chunk);
        grow(&mut self.dtmp, chunk);
        grow(&mut self.zeros, chunk);
        let mut start = 0;
        while start < n {
            let len = chunk.min(n - start);
            for (step, ins) in self.dprogram.iter().enumerate() {
                let p = ins.slot;
                let live = &self.live[step * nw..(step + 1) * nw];
                let vslot = p * chunk..p * chunk + len;
                match ins.op {
                    Symbol::Var(v) => {
                        self.scratch[vslot]
                            .copy_from_slice(&columns[usize::from(v)][start..start + len]);
                    }
                    Symbol::Const(c) => self.scratch[vslot].fill(c),
                    _ => {}
                }
                if ins.op.is_terminal() {
                    for (j, &l) in live.iter().enumerate() {
                        if l != 0 {
                            let d = (p * nw + j) * chunk;
                            self.dscratch[d..d + len].fill(1.0);
                        }
                    }
                    continue;
                }
                let a = &self.scratch[p * chunk..p * chunk + len];
                let b = if ins.op.arity() == 2 {
                    &self.scratch[(p + 1) * chunk..(p + 1) * chunk + len]
                } else {
                    a
                };
                let y = &mut self.tmp[..len];
                run_binary(ins.op, y, Src::Slice(a), Src::Slice(b));
                let y = &self.tmp[..len];
                let zeros = &self.zeros[..len];
                for (j, &l) in live.iter().enumerate() {
                    if l == 0 {
                        continue;
                    }
                    let da_at = (p * nw + j) * chunk;
                    let db_at = ((p + 1) * nw + j) * chunk;
                    let da = if l & 1 != 0 {
                        &self.dscratch[da_at..da_at + len]
                    } else {
                        zeros
                    };
                    let db = if l & 2 != 0 {
                        &self.dscratch[db_at..db_at + len]
                    } else {
                        zeros
                    };
                    let dy = &mut self.dtmp[..len];
                    tangent(ins.op, l, a, b, y, da, db, dy);
                    self.dscratch[da_at..da_at + len].copy_from_slice(&self.dtmp[..len]);
                }
                self.scratch[p * chunk..p * chunk + len].copy_from_slice(&self.tmp[..len]);
            }
            store(&mut out[start..start + len], &self.scratch[..len]);
            for (j, &l) in self.live_stack[..nw].iter().enumerate() {
                let target = &mut dout[j * n + start..j * n + start + len];
                if l {
                    store(target, &self.dscratch[j * chunk..j * chunk + len]);
                } else {
                    target.fill(0.0);
                }
            }
            start += len;
        }
    }

    /// Compiles the value program into `self.program`; returns the number of slots. A lone
    /// terminal compiles to no instruction and is left in `self.stack[0]`.
    #[track_caller]
    fn compile(&mut self, tree: &Tree, ncols: usize) -> usize {
        self.program.clear();
        self.stack.clear();
        let mut slots = 0;
        for node in tree.nodes() {
            match node.symbol() {
                Symbol::Var(v) => {
                    let v = usize::from(v);
                    assert!(
                        v < ncols,
                        "tree uses variable {v} but only {ncols} columns were given"
                    );
                    self.stack.push(Operand::Var(v));
                }
                Symbol::Const(c) => self.stack.push(Operand::Const(c)),
                op => {
                    let (a, b) = if op.arity() == 1 {
                        (self.stack.pop(), Some(Operand::Const(0.0)))
                    } else {
                        let b = self.stack.pop();
                        (self.stack.pop(), b)
                    };
                    let (Some(a), Some(b)) = (a, b) else {
                        unreachable!("a Tree is well-formed postfix")
                    };
                    let slot = self.stack.len();
                    slots = slots.max(slot + 1);
                    self.program.push(Instr { op, slot, a, b });
                    self.stack.push(Operand::Slot);
                }
            }
        }
        slots
    }

    /// Compiles the derivative program: every node gets a step, and the liveness of each
    /// step's operand tangents is decided here once. Returns the number of slots.
    #[track_caller]
    fn compile_derivatives(&mut self, tree: &Tree, ncols: usize, wrt: &[Wrt]) -> usize {
        let nw = wrt.len();
        self.dprogram.clear();
        self.live.clear();
        self.live_stack.clear();
        let mut depth = 0;
        let mut slots = 0;
        for (k, node) in tree.nodes().iter().enumerate() {
            let op = node.symbol();
            match op {
                Symbol::Var(v) => {
                    assert!(
                        usize::from(v) < ncols,
                        "tree uses variable {v} but only {ncols} columns were given"
                    );
                    for w in wrt {
                        let l = *w == Wrt::Var(v);
                        self.live.push(u8::from(l));
                        self.live_stack.push(l);
                    }
                }
                Symbol::Const(_) => {
                    for w in wrt {
                        let l = *w == Wrt::Const(k);
                        self.live.push(u8::from(l));
                        self.live_stack.push(l);
                    }
                }
                _ => {
                    let arity = op.arity();
                    depth -= arity;
                    let base = depth * nw;
                    for j in 0..nw {
                        let la = self.live_stack[base + j];
                        let lb = arity == 2 && self.live_stack[base + nw + j];
                        self.live.push(u8::from(la) | (u8::from(lb) << 1));
                        self.live_stack[base + j] = la || lb;
                    }
                    self.live_stack.truncate(base + nw);
                }
            }
            self.dprogram.push(DInstr { op, slot: depth });
            depth += 1;
            slots = slots.max(depth);
        }
        slots
    }
}

/// Grows `buf` to at least `len` (never shrinks, so reuse does not allocate).
fn grow(buf: &mut Vec<f64>, len: usize) {
    if buf.len() < len {
        buf.resize(len, 0.0);
    }
}

#[track_caller]
fn check_columns(columns: &[&[f64]], n: usize) {
    for (v, c) in columns.iter().enumerate() {
        assert_eq!(
            c.len(),
            n,
            "column {v} has {} rows but the output has {n}",
            c.len()
        );
    }
}

/// `dst ← f(a, b)` over one chunk, for every combination of operand sources.
#[inline(always)]
fn binary(dst: &mut [f64], a: Src<'_>, b: Src<'_>, f: impl Fn(f64, f64) -> f64) {
    match (a, b) {
        (Src::InPlace, Src::Slice(b)) => {
            for (d, &y) in dst.iter_mut().zip(b) {
                *d = f(*d, y);
            }
        }
        (Src::InPlace, Src::Const(c)) => {
            for d in dst.iter_mut() {
                *d = f(*d, c);
            }
        }
        (Src::Slice(a), Src::Slice(b)) => {
            for ((d, &x), &y) in dst.iter_mut().zip(a).zip(b) {
                *d = f(x, y);
            }
        }
        (Src::Slice(a), Src::Const(c)) => {
            for (d, &x) in dst.iter_mut().zip(a) {
                *d = f(x, c);
            }
        }
        (Src::Const(c), Src::Slice(b)) => {
            for (d, &y) in dst.iter_mut().zip(b) {
                *d = f(c, y);
            }
        }
        // The same operation once instead of per row: the same bits.
        (Src::Const(x), Src::Const(y)) => dst.fill(f(x, y)),
        (_, Src::InPlace) => unreachable!("the second operand is never the destination"),
    }
}

/// `dst ← f(a)` over one chunk.
#[inline(always)]
fn unary(dst: &mut [f64], a: Src<'_>, f: impl Fn(f64) -> f64) {
    match a {
        Src::InPlace => {
            for d in dst.iter_mut() {
                *d = f(*d);
            }
        }
        Src::Slice(a) => {
            for (d, &x) in dst.iter_mut().zip(a) {
                *d = f(x);
            }
        }
        Src::Const(c) => dst.fill(f(c)),
    }
}

/// Dispatches a function symbol (either arity; `b` is ignored by unary ones) to its loop.
#[inline]
fn run_binary(op: Symbol, dst: &mut [f64], a: Src<'_>, b: Src<'_>) {
    match op {
        Symbol::Add => binary(dst, a, b, |x, y| x + y),
        Symbol::Sub => binary(dst, a, b, |x, y| x - y),
        Symbol::Mul => binary(dst, a, b, |x, y| x * y),
        Symbol::Aq => binary(dst, a, b, aq),
        _ => run_unary(op, dst, a),
    }
}

#[inline]
fn run_unary(op: Symbol, dst: &mut [f64], a: Src<'_>) {
    match op {
        Symbol::Neg => unary(dst, a, |x| -x),
        Symbol::Square => unary(dst, a, |x| x * x),
        Symbol::Sqrt => unary(dst, a, psqrt),
        Symbol::Sin => unary(dst, a, f64::sin),
        Symbol::Cos => unary(dst, a, f64::cos),
        Symbol::Tanh => unary(dst, a, f64::tanh),
        Symbol::Exp => unary(dst, a, pexp),
        Symbol::Log => unary(dst, a, plog),
        other => unreachable!("{other:?} is not a unary function"),
    }
}

/// `dy ← ∂y/∂a · da + ∂y/∂b · db`, with a term left out entirely when its tangent is
/// structurally zero (`live` bit 0 for `da`, bit 1 for `db`).
#[inline(always)]
#[allow(clippy::too_many_arguments)] // one chunk's worth of every operand; a struct would only rename them
fn tangent2(
    live: u8,
    a: &[f64],
    b: &[f64],
    y: &[f64],
    da: &[f64],
    db: &[f64],
    dy: &mut [f64],
    pa: impl Fn(f64, f64, f64) -> f64,
    pb: impl Fn(f64, f64, f64) -> f64,
) {
    let n = dy.len();
    let (a, b, y, da, db) = (&a[..n], &b[..n], &y[..n], &da[..n], &db[..n]);
    match live {
        1 => {
            for i in 0..n {
                dy[i] = pa(a[i], b[i], y[i]) * da[i];
            }
        }
        2 => {
            for i in 0..n {
                dy[i] = pb(a[i], b[i], y[i]) * db[i];
            }
        }
        _ => {
            for i in 0..n {
                dy[i] = pa(a[i], b[i], y[i]) * da[i] + pb(a[i], b[i], y[i]) * db[i];
            }
        }
    }
}

/// `dy ← f'(a) · da` for a unary function, given `a` and `y = f(a)`.
#[inline(always)]
fn tangent1(a: &[f64], y: &[f64], da: &[f64], dy: &mut [f64], p: impl Fn(f64, f64) -> f64) {
    for (((d, &x), &v), &t) in dy.iter_mut().zip(a).zip(y).zip(da) {
        *d = p(x, v) * t;
    }
}

/// The tangent of one function application; the partial derivatives are listed in the
/// module docs.
#[allow(clippy::too_many_arguments)] // as `tangent2`
fn tangent(
    op: Symbol,
    live: u8,
    a: &[f64],
    b: &[f64],
    y: &[f64],
    da: &[f64],
    db: &[f64],
    dy: &mut [f64],
) {
    match op {
        Symbol::Add => tangent2(live, a, b, y, da, db, dy, |_, _, _| 1.0, |_, _, _| 1.0),
        Symbol::Sub => tangent2(live, a, b, y, da, db, dy, |_, _, _| 1.0, |_, _, _| -1.0),
        Symbol::Mul => tangent2(live, a, b, y, da, db, dy, |_, b, _| b, |a, _, _| a),
        Symbol::Aq => tangent2(
            live,
            a,
            b,
            y,
            da,
            db,
            dy,
            |_, b, _| 1.0 / aq_denominator(b),
            |_, b, y| {
                let s = aq_denominator(b);
                -(y / s) * (b / s)
            },
        ),
        Symbol::Neg => tangent1(a, y, da, dy, |_, _| -1.0),
        Symbol::Square => tangent1(a, y, da, dy, |a, _| 2.0 * a),
        Symbol::Sqrt => tangent1(a, y, da, dy, |a, y| {
            if a == 0.0 {
                0.0
            } else {
                a.signum() / (2.0 * y)
            }
        }),
        Symbol::Sin => tangent1(a, y, da, dy, |a, _| a.cos()),
        Symbol::Cos => tangent1(a, y, da, dy, |a, _| -a.sin()),
        Symbol::Tanh => tangent1(a, y, da, dy, |_, y| 1.0 - y * y),
        Symbol::Exp => tangent1(a, y, da, dy, |a, y| if a > EXP_CLAMP { 0.0 } else { y }),
        Symbol::Log => tangent1(a, y, da, dy, |a, _| {
            if a.abs() > LARGE {
                1.0 / a
            } else {
                a / (a * a + LOG_EPS)
            }
        }),
        other => unreachable!("{other:?} is not a function"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Symbol::*;

    fn t(s: &[Symbol]) -> Tree {
        Tree::from_postfix(s).unwrap()
    }

    #[test]
    fn row_reference_on_hand_computed_values() {
        // (x0 - 2) * aq(x1, 0) = (5 - 2) * 7 / sqrt(1e-4) = 2100
        let tree = t(&[Var(0), Const(2.0), Sub, Var(1), Const(0.0), Aq, Mul]);
        approx::assert_relative_eq!(eval_row(&tree, &[5.0, 7.0]), 2100.0, max_relative = 1e-12);
        let tree = t(&[Var(0), Sin, Square, Var(0), Cos, Square, Add]);
        approx::assert_relative_eq!(eval_row(&tree, &[0.7]), 1.0, max_relative = 1e-12);
    }

    #[test]
    fn terminals_take_no_slot() {
        let mut ev = Evaluator::new();
        // (x0 + x1) * (x2 - 3): two function results alive at once, so two slots.
        let tree = t(&[Var(0), Var(1), Add, Var(2), Const(3.0), Sub, Mul]);
        assert_eq!(ev.compile(&tree, 3), 2);
        assert_eq!(ev.program.len(), 3);
        assert!(matches!(ev.program[0].a, Operand::Var(0)));
        assert!(matches!(ev.program[1].b, Operand::Const(_)));
        assert!(matches!(
            (ev.program[2].a, ev.program[2].b),
            (Operand::Slot, Operand::Slot)
        ));
        // A left-leaning chain needs a single slot however long it is.
        let chain = t(&[
            Var(0),
            Var(1),
            Add,
            Var(2),
            Mul,
            Var(0),
            Sub,
            Const(1.0),
            Aq,
        ]);
        assert_eq!(ev.compile(&chain, 3), 1);
    }

    #[test]
    fn buffers_are_reused_without_reallocation() {
        let mut ev = Evaluator::with_chunk_size(64);
        let deep = t(&[Var(0), Var(1), Var(0), Var(1), Mul, Sub, Add, Sin]);
        let shallow = t(&[Var(0), Var(1), Aq]);
        let cols: [&[f64]; 2] = [&[1.0; 300], &[2.0; 300]];
        let mut out = [0.0; 300];
        let mut dout = [0.0; 600];
        let wrt = [Wrt::Var(0), Wrt::Var(1)];
        ev.eval_into(&deep, &cols, &mut out);
        ev.eval_with_derivatives(&deep, &cols, &wrt, &mut out, &mut dout);
        let before = (
            ev.scratch.as_ptr(),
            ev.dscratch.as_ptr(),
            ev.program.as_ptr(),
            ev.dprogram.as_ptr(),
            ev.live.as_ptr(),
        );
        for tree in [&shallow, &deep, &shallow] {
            ev.eval_into(tree, &cols, &mut out);
            ev.eval_with_derivatives(tree, &cols, &wrt, &mut out, &mut dout);
        }
        let after = (
            ev.scratch.as_ptr(),
            ev.dscratch.as_ptr(),
            ev.program.as_ptr(),
            ev.dprogram.as_ptr(),
            ev.live.as_ptr(),
        );
        assert_eq!(before, after, "a buffer was reallocated after warm-up");
    }

    #[test]
    fn nan_results_are_canonical() {
        // inf - inf is the "default NaN", which x86 makes negative.
        let tree = t(&[Var(0), Var(0), Sub]);
        let mut out = [0.0; 3];
        Evaluator::new().eval_into(&tree, &[&[f64::INFINITY; 3]], &mut out);
        assert!(out.iter().all(|x| x.to_bits() == f64::NAN.to_bits()));
        assert_eq!(
            eval_row(&tree, &[f64::INFINITY]).to_bits(),
            f64::NAN.to_bits()
        );
    }
}
