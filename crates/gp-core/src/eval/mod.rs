//! Tree evaluation: a naive recursive reference ([`eval_row`]), the fast batched
//! [`Evaluator`], forward-mode derivatives ([`Evaluator::eval_with_derivatives`]) and
//! reverse-mode gradients ([`Evaluator::eval_add_gradient`]).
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
//! # SIMD levels and bit-identity
//! Every pass is compiled once per [`SimdLevel`] and dispatched once per call: the widest
//! level the CPU supports unless [`SIMD_ENV`] (`GP_CORE_SIMD`) or
//! [`Evaluator::with_simd_level`] says otherwise. `Baseline` is what the target guarantees
//! (SSE2's 2 `f64` lanes on x86-64, NEON on aarch64), `Avx2` has 4 lanes, `Avx512` 8;
//! `Scalar` runs the same kernels one row per chunk. The kernels are the element-wise loops
//! described above, written once against [`crate::functions`]; pulp's safe dispatch runs
//! them inside a function with the level's target features, and `#[inline(always)]` down to
//! every loop lets the compiler vectorise them at that width. So every level computes the
//! scalar code's bits, row by row: vectorisation only changes how many rows one instruction
//! handles, `+ − × ÷ sqrt` are correctly rounded in every IEEE 754 vector unit, Rust never
//! contracts `a * b + c` into a fused multiply–add (so the FMA that comes with AVX2 changes
//! nothing), and `sin`, `cos`, `tanh`, `exp`, `ln` stay scalar calls per lane to the one
//! definition of each function.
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
//!
//! # Reverse mode
//! [`Evaluator::eval_add_gradient`] computes the partials by *all* wanted variables in one
//! backward (adjoint) sweep, so its cost does not grow with the number of variables as the
//! forward mode's does (one tangent per target). The forward sweep keeps every function
//! node's value in a buffer of its own; the backward sweep visits the nodes from the root,
//! giving each child on a path to a wanted variable its adjoint `ā_child = ā_parent ·
//! ∂parent/∂child` with the partials of the table above. Linear steps cost nothing: the
//! children of `+`, `−`, `neg`, a product with a constant and an `aq` by a constant share
//! their parent's adjoint buffer with a sign or constant factor decided at compile time, so
//! `θ₁·x + θ₂·y` needs no backward loop at all beyond adding the seed. Subtrees that contain
//! no wanted variable get no adjoint (the same structural zeros as in forward mode).

mod adjoint;
mod kernels;
mod simd;
#[cfg(test)]
mod tests;

use adjoint::*;
use kernels::*;

pub use simd::{SIMD_ENV, SimdLevel};

use crate::functions::{EXP_CLAMP, LARGE, LOG_EPS, aq, aq_denominator, pexp, plog, psqrt};
use crate::tree::{Symbol, Tree};
use simd::Isa;

/// Rows per chunk unless set with [`Evaluator::with_chunk_size`]: 256 rows of `f64` are 2 KiB
/// per slot, so a tree with 16 live slots keeps its scratch inside a 32 KiB L1 data cache,
/// while an AVX-512 loop still runs 32 vector iterations per instruction and chunk (128
/// rows left the per-instruction overhead visible at 8 lanes: 256 was up to 25 % faster
/// on the Operon-shaped `+ − ×` trees and no slower anywhere, see
/// `docs/bench-records/2026-12-24-simd-dispatch.md`).
pub const DEFAULT_CHUNK: usize = 256;

/// Below this many rows [`Evaluator::eval_into`] runs its program row by row instead of in
/// chunk kernels: the one-row calls of a NARX free run spent more on the kernels' set-up than
/// on arithmetic.
const ROW_BY_ROW: usize = 4;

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

/// Evaluates `tree` on one data row by a plain postfix pass with a value stack: `row[v]` is
/// the value of `Var(v)`.
///
/// This is the reference the batched [`Evaluator`] is tested against; it is simple rather
/// than fast. It does not recurse, so a tree nested 100,000 deep evaluates too.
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
    canonical(eval_postfix(tree, row))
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
fn eval_postfix(tree: &Tree, row: &[f64]) -> f64 {
    let mut stack: Vec<f64> = Vec::with_capacity(32);
    for node in tree.nodes() {
        let value = match node.symbol() {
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
            s if s.arity() == 1 => {
                let a = stack.pop().expect("a Tree is well-formed postfix");
                apply(s, a, 0.0)
            }
            s => {
                let b = stack.pop().expect("a Tree is well-formed postfix");
                let a = stack.pop().expect("a Tree is well-formed postfix");
                apply(s, a, b)
            }
        };
        stack.push(value);
    }
    stack.pop().expect("a Tree has a root")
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
    /// The instruction-set level the passes run at, and its detected token.
    level: SimdLevel,
    isa: Isa,
    program: Vec<Instr>,
    scratch: Vec<f64>,
    dprogram: Vec<DInstr>,
    /// Per derivative-program step and target: bit 0 = the step's first operand (or a
    /// terminal's own value) depends on the target, bit 1 = the second operand does.
    live: Vec<u8>,
    /// Compile-time tangent liveness of each stack position, `nwrt` entries per position.
    live_stack: Vec<bool>,
    dscratch: Vec<f64>,
    tmp: Vec<f64>,
    zeros: Vec<f64>,
    /// The adjoint program (see [`Evaluator::eval_add_gradient`]) and its compile state.
    adjoint: AdjointProgram,
    /// One chunk of each gradient row, summed over the tree before it is added to `grad`.
    gscratch: Vec<f64>,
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
    /// An evaluator with [`DEFAULT_CHUNK`] rows per chunk, empty buffers and the SIMD level
    /// of [`SimdLevel::from_env`] (the widest the CPU supports unless [`SIMD_ENV`] says
    /// otherwise).
    ///
    /// # Panics
    /// If [`SIMD_ENV`] is set to something [`SimdLevel::from_env`] rejects.
    #[track_caller]
    pub fn new() -> Self {
        Evaluator::with_chunk_size(DEFAULT_CHUNK)
    }

    /// An evaluator processing `rows` rows per chunk. Results do not depend on it (bit for
    /// bit); only speed does.
    ///
    /// # Panics
    /// If `rows` is 0, or as [`Evaluator::new`].
    #[track_caller]
    pub fn with_chunk_size(rows: usize) -> Self {
        assert!(rows > 0, "an evaluator needs at least one row per chunk");
        let level = SimdLevel::from_env();
        Evaluator {
            chunk: rows,
            level,
            isa: Isa::new(level).expect("SimdLevel::from_env returns a supported level"),
            program: Vec::new(),
            scratch: Vec::new(),
            dprogram: Vec::new(),
            live: Vec::new(),
            live_stack: Vec::new(),
            dscratch: Vec::new(),
            tmp: Vec::new(),

            zeros: Vec::new(),
            adjoint: AdjointProgram::default(),
            gscratch: Vec::new(),
        }
    }

    /// The same evaluator running at `level`: every pass is compiled once per level and
    /// the level is chosen here, once, so this forces, say, the SSE2 path on an AVX-512
    /// machine. Results are bit-identical at every level; only speed differs.
    ///
    /// # Panics
    /// If this CPU does not support `level` (see [`SimdLevel::is_supported`]).
    ///
    /// # Examples
    /// ```
    /// use gp_core::eval::{Evaluator, SimdLevel};
    /// let ev = Evaluator::new().with_simd_level(SimdLevel::Baseline);
    /// assert_eq!(ev.simd_level(), SimdLevel::Baseline);
    /// ```
    #[track_caller]
    #[must_use]
    pub fn with_simd_level(mut self, level: SimdLevel) -> Self {
        let Some(isa) = Isa::new(level) else {
            panic!(
                "this CPU does not support SIMD level {level} (the widest it supports is {})",
                SimdLevel::detect()
            );
        };
        self.level = level;
        self.isa = isa;
        self
    }

    /// The SIMD level the passes run at.
    ///
    /// # Examples
    /// ```
    /// use gp_core::eval::{Evaluator, SimdLevel};
    /// assert!(SimdLevel::supported().contains(&Evaluator::new().simd_level()));
    /// ```
    pub fn simd_level(&self) -> SimdLevel {
        self.level
    }

    /// Rows per chunk.
    pub fn chunk_size(&self) -> usize {
        self.chunk
    }

    /// Rows per chunk at the current level: [`SimdLevel::Scalar`] runs the same kernels one
    /// row at a time, so their vector loops never start.
    fn rows_per_chunk(&self) -> usize {
        if self.level == SimdLevel::Scalar {
            1
        } else {
            self.chunk
        }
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
        let chunk = self.rows_per_chunk();
        grow(&mut self.scratch, slots * chunk);
        if self.program.is_empty() {
            // A single terminal.
            match tree.nodes()[0].symbol() {
                Symbol::Var(v) => store(out, columns[usize::from(v)]),
                Symbol::Const(c) => out.fill(canonical(c)),
                _ => unreachable!("a tree without functions is one terminal"),
            }
            return;
        }
        if n < ROW_BY_ROW {
            self.value_rows(columns, out);
            return;
        }
        let isa = self.isa;
        isa.run(ValuePass {
            ev: self,
            columns,
            out,
        });
    }

    /// [`Evaluator::eval_into`] for a handful of rows: the compiled program run row by row
    /// over scalar registers (the first slots of the scratch buffer) with [`apply`], the same
    /// scalar definitions the kernels use, so the same bits. A chunk kernel's fixed cost per
    /// instruction (operand selection, loop set-up) dwarfs one row's arithmetic.
    fn value_rows(&mut self, columns: &[&[f64]], out: &mut [f64]) {
        let regs = &mut self.scratch;
        for (r, o) in out.iter_mut().enumerate() {
            for ins in &self.program {
                let get = |x: Operand, slot: usize, regs: &[f64]| match x {
                    Operand::Slot => regs[slot],
                    Operand::Var(v) => columns[v][r],
                    Operand::Const(c) => c,
                };
                let a = get(ins.a, ins.slot, regs);
                let b = if ins.op.arity() == 2 {
                    get(ins.b, ins.slot + 1, regs)
                } else {
                    0.0
                };
                regs[ins.slot] = apply(ins.op, a, b);
            }
            *o = canonical(regs[0]);
        }
    }

    /// The chunk loop of [`Evaluator::eval_into`], compiled once per SIMD level through
    /// [`ValuePass`] (hence `inline(always)`, down to every kernel).
    #[inline(always)]
    fn value_chunks(&mut self, columns: &[&[f64]], out: &mut [f64]) {
        let n = out.len();
        let chunk = self.rows_per_chunk();
        let (root, body) = self
            .program
            .split_last()
            .expect("eval_into handles lone terminals itself");
        debug_assert_eq!(root.slot, 0, "the root is the bottom of the stack");
        let mut start = 0;
        while start < n {
            let len = chunk.min(n - start);
            let rows = start..start + len;
            for ins in body {
                let p = ins.slot;
                let (lo, hi) = self.scratch.split_at_mut((p + 1) * chunk);
                let dst = &mut lo[p * chunk..p * chunk + len];
                let a = match ins.a {
                    Operand::Slot => Src::InPlace,
                    Operand::Var(v) => Src::Slice(&columns[v][rows.clone()]),
                    Operand::Const(c) => Src::Const(c),
                };
                if ins.op.arity() == 1 {
                    run_unary::<false>(ins.op, dst, a);
                } else {
                    let b = match ins.b {
                        Operand::Slot => Src::Slice(&hi[..len]),
                        Operand::Var(v) => Src::Slice(&columns[v][rows.clone()]),
                        Operand::Const(c) => Src::Const(c),
                    };
                    run_binary::<false>(ins.op, dst, a, b);
                }
            }
            // The root writes straight into `out`, canonicalising NaNs on the way: one pass
            // over the chunk fewer than computing into slot 0 and copying.
            let src = |o: Operand, slot: usize| match o {
                Operand::Slot => Src::Slice(&self.scratch[slot * chunk..slot * chunk + len]),
                Operand::Var(v) => Src::Slice(&columns[v][rows.clone()]),
                Operand::Const(c) => Src::Const(c),
            };
            let dst = &mut out[rows.clone()];
            if root.op.arity() == 1 {
                run_unary::<true>(root.op, dst, src(root.a, 0));
            } else {
                run_binary::<true>(root.op, dst, src(root.a, 0), src(root.b, 1));
            }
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
        let chunk = self.rows_per_chunk();
        grow(&mut self.scratch, slots * chunk);
        grow(&mut self.dscratch, slots * nw * chunk);
        grow(&mut self.tmp, chunk);
        grow(&mut self.zeros, chunk);
        let isa = self.isa;
        isa.run(DerivativePass {
            ev: self,
            columns,
            out,
            dout,
            nw,
        });
    }

    /// The chunk loop of [`Evaluator::eval_with_derivatives`], compiled once per SIMD level
    /// through [`DerivativePass`].
    #[inline(always)]
    fn derivative_chunks(
        &mut self,
        columns: &[&[f64]],
        out: &mut [f64],
        dout: &mut [f64],
        nw: usize,
    ) {
        let n = out.len();
        let chunk = self.rows_per_chunk();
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
                // Partials that read the node's own value need it before `a` is overwritten:
                // compute it aside, then the tangents, then move it into place. The others
                // get their tangents first and the value in place, without the copy.
                let needs_value = partials_read_value(ins.op);
                if needs_value {
                    let (a, b) = operands(&self.scratch, ins.op, p, chunk, len);
                    run_binary::<false>(ins.op, &mut self.tmp[..len], Src::Slice(a), Src::Slice(b));
                }
                let (a, b) = operands(&self.scratch, ins.op, p, chunk, len);
                let y = &self.tmp[..len];
                let (lo, hi) = self.dscratch.split_at_mut((p + 1) * nw * chunk);
                for (j, &l) in live.iter().enumerate() {
                    if l == 0 {
                        continue;
                    }
                    // The tangent replaces `da` in place, row by row (read, then written).
                    let dy = &mut lo[(p * nw + j) * chunk..][..len];
                    let db = if l & 2 != 0 {
                        &hi[j * chunk..j * chunk + len]
                    } else {
                        &self.zeros[..len]
                    };
                    tangent(ins.op, l, a, b, y, dy, db);
                }
                let (lo, hi) = self.scratch.split_at_mut((p + 1) * chunk);
                let slot = &mut lo[p * chunk..p * chunk + len];
                if needs_value {
                    slot.copy_from_slice(&self.tmp[..len]);
                } else {
                    let b = if ins.op.arity() == 2 {
                        Src::Slice(&hi[..len])
                    } else {
                        Src::Const(0.0) // ignored by unary functions
                    };
                    run_binary::<false>(ins.op, slot, Src::InPlace, b);
                }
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

    /// Value and gradient by one reverse (adjoint) sweep, **added** into `grad`:
    /// `grad[j*n + r] += seed · ∂tree/∂Var(vars[j])` at every row `r` (`n = out.len()`), the
    /// derivative summing over every occurrence of the variable. `out` receives the values, bit
    /// for bit those of [`Evaluator::eval_into`].
    ///
    /// Adding into `grad` lets a caller sum the weighted gradients of several trees (the genes
    /// of a model `Σ_g w_g G_g`) without a pass per tree; `grad` entries that become NaN are
    /// the canonical [`f64::NAN`]. The cost is about two value passes whatever the number of
    /// variables (see the [module docs](self)); the partials and their definitions at
    /// non-smooth points are those of [`Evaluator::eval_with_derivatives`], though products
    /// along a path may be rounded in another order.
    ///
    /// # Panics
    /// As [`Evaluator::eval_into`]; also if `grad.len() != vars.len() * out.len()`.
    ///
    /// # Examples
    /// ```
    /// use gp_core::{Symbol, Tree, eval::Evaluator};
    /// // x0 · x1 + x0: ∂/∂x0 = x1 + 1, ∂/∂x1 = x0
    /// let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul,
    ///                              Symbol::Var(0), Symbol::Add]).unwrap();
    /// let (mut out, mut grad) = ([0.0; 2], [10.0, 10.0, 0.0, 0.0]);
    /// Evaluator::new().eval_add_gradient(&t, &[&[2.0, 3.0], &[5.0, 7.0]], 2.0, &[0, 1],
    ///                                    &mut out, &mut grad);
    /// assert_eq!(out, [12.0, 24.0]);
    /// assert_eq!(grad, [10.0 + 2.0 * 6.0, 10.0 + 2.0 * 8.0, 2.0 * 2.0, 2.0 * 3.0]);
    /// ```
    #[track_caller]
    pub fn eval_add_gradient(
        &mut self,
        tree: &Tree,
        columns: &[&[f64]],
        seed: f64,
        vars: &[u16],
        out: &mut [f64],
        grad: &mut [f64],
    ) {
        let n = out.len();
        check_columns(columns, n);
        assert_eq!(
            grad.len(),
            vars.len() * n,
            "grad has {} entries, expected {} variables × {n} rows",
            grad.len(),
            vars.len()
        );
        self.adjoint.compile(tree, columns.len(), seed, vars);
        let chunk = self.rows_per_chunk();
        grow(&mut self.scratch, self.adjoint.buffers * chunk);
        grow(&mut self.gscratch, vars.len() * chunk);
        let isa = self.isa;
        isa.run(AdjointPass {
            ev: self,
            tree,
            columns,
            out,
            grad,
        });
    }

    /// The chunk loop of [`Evaluator::eval_add_gradient`], compiled once per SIMD level
    /// through [`AdjointPass`].
    #[inline(always)]
    fn adjoint_chunks(
        &mut self,
        tree: &Tree,
        columns: &[&[f64]],
        out: &mut [f64],
        grad: &mut [f64],
    ) {
        let n = out.len();
        let chunk = self.rows_per_chunk();
        let prog = &self.adjoint;
        let gscratch = &mut self.gscratch;
        let mut start = 0;
        while start < n {
            let len = chunk.min(n - start);
            let rows = start..start + len;
            for ins in &prog.forward {
                let (lo, hi) = self.scratch.split_at_mut(ins.dst * chunk);
                let src = |o: AOperand| match o {
                    AOperand::Buf(b) => Src::Slice(&lo[b * chunk..b * chunk + len]),
                    AOperand::Var(v) => Src::Slice(&columns[v][rows.clone()]),
                    AOperand::Const(c) => Src::Const(c),
                };
                run_binary::<false>(ins.op, &mut hi[..len], src(ins.a), src(ins.b));
            }
            match prog.operand[tree.len() - 1] {
                AOperand::Buf(b) => {
                    store(&mut out[rows.clone()], &self.scratch[b * chunk..][..len])
                }
                AOperand::Var(v) => store(&mut out[rows.clone()], &columns[v][rows.clone()]),
                AOperand::Const(c) => out[rows.clone()].fill(canonical(c)),
            }
            // A variable that occurs several times has its contributions summed first and then
            // added to `grad`: `x − x` cancels before it meets `grad`'s value, as in the
            // forward mode, instead of swamping it when the adjoint is huge.
            for &j in &prog.grads {
                gscratch[j * chunk..j * chunk + len].fill(0.0);
            }
            for ins in &prog.backward {
                let (lo, hi, dst, accumulate) = match ins.dst {
                    BDst::Buf(b) => {
                        let (lo, hi) = self.scratch.split_at_mut(b * chunk);
                        (&*lo, Some(hi), None, false)
                    }
                    BDst::Grad(j) => (&self.scratch[..], None, Some(j), true),
                };
                let dst: &mut [f64] = match (hi, dst) {
                    (Some(hi), _) => &mut hi[..len],
                    (None, Some(j)) if prog.writes[j] > 1 => {
                        &mut gscratch[j * chunk..j * chunk + len]
                    }
                    (None, Some(j)) => &mut grad[j * n + start..j * n + start + len],
                    (None, None) => unreachable!(),
                };
                let adj = ins.adj.map(|b| &lo[b * chunk..b * chunk + len]);
                match ins.partial {
                    None => adjoint_add(dst, ins.scale, adj),
                    Some((kind, x, y)) => {
                        let x = match x {
                            AOperand::Buf(b) => &lo[b * chunk..b * chunk + len],
                            AOperand::Var(v) => &columns[v][rows.clone()],
                            AOperand::Const(_) => unreachable!("partials never read a constant"),
                        };
                        let y = &lo[y * chunk..y * chunk + len];
                        adjoint_partial(kind, dst, accumulate, ins.scale, adj, x, y);
                    }
                }
            }
            for &j in &prog.grads {
                let sums = &gscratch[j * chunk..j * chunk + len];
                for (g, &d) in grad[j * n + start..j * n + start + len]
                    .iter_mut()
                    .zip(sums)
                {
                    *g = canonical(*g + d);
                }
            }
            start += len;
        }
    }

    /// Compiles the value program into `self.program`; returns the number of slots. A lone
    /// terminal compiles to no instruction (see [`Evaluator::eval_into`]).
    ///
    /// A function node's operands are read off its children in the tree (the right child
    /// ends just before it, the left one before the right's cached subtree) and its slot is
    /// the value-stack depth, a counter: no stack of operands is pushed and popped, which
    /// stalled on store-to-load forwarding and was a third of a one-row evaluation (the
    /// NARX free run's case).
    #[track_caller]
    fn compile(&mut self, tree: &Tree, ncols: usize) -> usize {
        let nodes = tree.nodes();
        let operand = |k: usize| match nodes[k].symbol() {
            Symbol::Var(v) => Operand::Var(usize::from(v)),
            Symbol::Const(c) => Operand::Const(c),
            _ => Operand::Slot,
        };
        let program = &mut self.program;
        program.clear();
        program.reserve(nodes.len());
        let (mut depth, mut slots) = (0usize, 0usize);
        for (k, node) in nodes.iter().enumerate() {
            match node.symbol() {
                Symbol::Var(v) => {
                    let v = usize::from(v);
                    assert!(
                        v < ncols,
                        "tree uses variable {v} but only {ncols} columns were given"
                    );
                    depth += 1;
                }
                Symbol::Const(_) => depth += 1,
                op => {
                    let (a, b) = if op.arity() == 1 {
                        (operand(k - 1), Operand::Const(0.0))
                    } else {
                        let r = k - 1;
                        (operand(r - nodes[r].len()), operand(r))
                    };
                    let slot = depth - op.arity();
                    depth = slot + 1;
                    slots = slots.max(depth);
                    program.push(Instr { op, slot, a, b });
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

/// [`Evaluator::eval_into`]'s chunk loop as one [`pulp::WithSimd`] operation.
struct ValuePass<'a, 'c> {
    ev: &'a mut Evaluator,
    columns: &'a [&'c [f64]],
    out: &'a mut [f64],
}

impl pulp::WithSimd for ValuePass<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.ev.value_chunks(self.columns, self.out);
    }
}

/// [`Evaluator::eval_with_derivatives`]'s chunk loop as one [`pulp::WithSimd`] operation.
struct DerivativePass<'a, 'c> {
    ev: &'a mut Evaluator,
    columns: &'a [&'c [f64]],
    out: &'a mut [f64],
    dout: &'a mut [f64],
    nw: usize,
}

impl pulp::WithSimd for DerivativePass<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.ev
            .derivative_chunks(self.columns, self.out, self.dout, self.nw);
    }
}

/// [`Evaluator::eval_add_gradient`]'s chunk loop as one [`pulp::WithSimd`] operation.
struct AdjointPass<'a, 'c> {
    ev: &'a mut Evaluator,
    tree: &'a Tree,
    columns: &'a [&'c [f64]],
    out: &'a mut [f64],
    grad: &'a mut [f64],
}

impl pulp::WithSimd for AdjointPass<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        self.ev
            .adjoint_chunks(self.tree, self.columns, self.out, self.grad);
    }
}
