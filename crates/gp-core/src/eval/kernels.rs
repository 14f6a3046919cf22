//! The element-wise kernels every pass runs: binary and unary operations over operand slices,
//! and the tangent updates of the forward-mode derivatives.

use crate::Symbol;

use super::*;

/// Grows `buf` to at least `len` (never shrinks, so reuse does not allocate).
pub(super) fn grow(buf: &mut Vec<f64>, len: usize) {
    if buf.len() < len {
        buf.resize(len, 0.0);
    }
}

#[track_caller]
pub(super) fn check_columns(columns: &[&[f64]], n: usize) {
    for (v, c) in columns.iter().enumerate() {
        assert_eq!(
            c.len(),
            n,
            "column {v} has {} rows but the output has {n}",
            c.len()
        );
    }
}

/// `dst ← f(a, b)` over one chunk, for every combination of operand sources; with `CANON`,
/// NaN results are stored as the canonical NaN.
#[inline(always)]
pub(super) fn binary<const CANON: bool>(
    dst: &mut [f64],
    a: Src<'_>,
    b: Src<'_>,
    f: impl Fn(f64, f64) -> f64,
) {
    let f = |x, y| {
        let r = f(x, y);
        if CANON { canonical(r) } else { r }
    };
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

/// `dst ← f(a)` over one chunk; with `CANON`, NaN results are stored as the canonical NaN.
#[inline(always)]
pub(super) fn unary<const CANON: bool>(dst: &mut [f64], a: Src<'_>, f: impl Fn(f64) -> f64) {
    let f = |x| {
        let r = f(x);
        if CANON { canonical(r) } else { r }
    };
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
#[inline(always)]
pub(super) fn run_binary<const CANON: bool>(op: Symbol, dst: &mut [f64], a: Src<'_>, b: Src<'_>) {
    match op {
        Symbol::Add => binary::<CANON>(dst, a, b, |x, y| x + y),
        Symbol::Sub => binary::<CANON>(dst, a, b, |x, y| x - y),
        Symbol::Mul => binary::<CANON>(dst, a, b, |x, y| x * y),
        Symbol::Aq => binary::<CANON>(dst, a, b, aq),
        _ => run_unary::<CANON>(op, dst, a),
    }
}

#[inline(always)]
pub(super) fn run_unary<const CANON: bool>(op: Symbol, dst: &mut [f64], a: Src<'_>) {
    match op {
        Symbol::Neg => unary::<CANON>(dst, a, |x| -x),
        Symbol::Square => unary::<CANON>(dst, a, |x| x * x),
        Symbol::Sqrt => unary::<CANON>(dst, a, psqrt),
        Symbol::Sin => unary::<CANON>(dst, a, f64::sin),
        Symbol::Cos => unary::<CANON>(dst, a, f64::cos),
        Symbol::Tanh => unary::<CANON>(dst, a, f64::tanh),
        Symbol::Exp => unary::<CANON>(dst, a, pexp),
        Symbol::Log => unary::<CANON>(dst, a, plog),
        other => unreachable!("{other:?} is not a unary function"),
    }
}

/// `dy ← ∂y/∂a · da + ∂y/∂b · db`, with a term left out entirely when its tangent is
/// structurally zero (`live` bit 0 for `da`, bit 1 for `db`). `da` is read from `dy` itself
/// (each row is read before it is written), so the tangent needs no buffer of its own.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // one chunk's worth of every operand; a struct would only rename them
pub(super) fn tangent2(
    live: u8,
    a: &[f64],
    b: &[f64],
    y: &[f64],
    dy: &mut [f64],
    db: &[f64],
    pa: impl Fn(f64, f64, f64) -> f64,
    pb: impl Fn(f64, f64, f64) -> f64,
) {
    let n = dy.len();
    let (a, b, y, db) = (&a[..n], &b[..n], &y[..n], &db[..n]);
    match live {
        1 => {
            // `x * y` and `y * x` are the same IEEE product, so `*=` keeps `∂·da`'s bits.
            for i in 0..n {
                dy[i] *= pa(a[i], b[i], y[i]);
            }
        }
        2 => {
            for i in 0..n {
                dy[i] = pb(a[i], b[i], y[i]) * db[i];
            }
        }
        _ => {
            for i in 0..n {
                dy[i] = pa(a[i], b[i], y[i]) * dy[i] + pb(a[i], b[i], y[i]) * db[i];
            }
        }
    }
}

/// `dy ← f'(a) · da` for a unary function, given `a` and `y = f(a)`; `da` is read from `dy`.
#[inline(always)]
pub(super) fn tangent1(a: &[f64], y: &[f64], dy: &mut [f64], p: impl Fn(f64, f64) -> f64) {
    for ((d, &x), &v) in dy.iter_mut().zip(a).zip(y) {
        *d *= p(x, v); // the same IEEE product as `p · da`
    }
}

/// Whether [`tangent`] reads the node's value `y` (so it must be computed first).
#[inline(always)]
pub(super) fn partials_read_value(op: Symbol) -> bool {
    matches!(op, Symbol::Aq | Symbol::Sqrt | Symbol::Tanh | Symbol::Exp)
}

/// The operand slots `(a, b)` of a derivative-program step at stack position `p` (`b = a`
/// for unary functions, which ignore it).
#[inline(always)]
pub(super) fn operands(
    scratch: &[f64],
    op: Symbol,
    p: usize,
    chunk: usize,
    len: usize,
) -> (&[f64], &[f64]) {
    let a = &scratch[p * chunk..p * chunk + len];
    let b = if op.arity() == 2 {
        &scratch[(p + 1) * chunk..(p + 1) * chunk + len]
    } else {
        a
    };
    (a, b)
}

/// The tangent of one function application, in place over `da` (see [`tangent2`]); the
/// partial derivatives are listed in the module docs. `y` is only read by the functions
/// [`partials_read_value`] names.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // as `tangent2`
pub(super) fn tangent(
    op: Symbol,
    live: u8,
    a: &[f64],
    b: &[f64],
    y: &[f64],
    dy: &mut [f64],
    db: &[f64],
) {
    match op {
        Symbol::Add => tangent2(live, a, b, y, dy, db, |_, _, _| 1.0, |_, _, _| 1.0),
        Symbol::Sub => tangent2(live, a, b, y, dy, db, |_, _, _| 1.0, |_, _, _| -1.0),
        Symbol::Mul => tangent2(live, a, b, y, dy, db, |_, b, _| b, |a, _, _| a),
        Symbol::Aq => tangent2(
            live,
            a,
            b,
            y,
            dy,
            db,
            |_, b, _| 1.0 / aq_denominator(b),
            |_, b, y| {
                let s = aq_denominator(b);
                -(y / s) * (b / s)
            },
        ),
        Symbol::Neg => tangent1(a, y, dy, |_, _| -1.0),
        Symbol::Square => tangent1(a, y, dy, |a, _| 2.0 * a),
        Symbol::Sqrt => tangent1(a, y, dy, |a, y| {
            if a == 0.0 {
                0.0
            } else {
                a.signum() / (2.0 * y)
            }
        }),
        Symbol::Sin => tangent1(a, y, dy, |a, _| a.cos()),
        Symbol::Cos => tangent1(a, y, dy, |a, _| -a.sin()),
        Symbol::Tanh => tangent1(a, y, dy, |_, y| 1.0 - y * y),
        Symbol::Exp => tangent1(a, y, dy, |a, y| if a > EXP_CLAMP { 0.0 } else { y }),
        Symbol::Log => tangent1(a, y, dy, |a, _| {
            if a.abs() > LARGE {
                1.0 / a
            } else {
                a / (a * a + LOG_EPS)
            }
        }),
        other => unreachable!("{other:?} is not a function"),
    }
}
