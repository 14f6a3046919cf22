//! Printing trees as infix text and LaTeX: an explicit stack of jobs (no recursion), the
//! fewest parentheses that keep the tree's structure, numbers in the shortest form that reads
//! back bit for bit.

use std::fmt::Write as _;

use super::{SCIENTIFIC_BELOW, SCIENTIFIC_FROM};
use crate::primitives::PrimitiveSet;
use crate::tree::{Symbol, Tree};

/// Prints `tree` as infix text, with the primitive set's variable names.
///
/// Binary operators are `+`, `-` and `*` with spaces around them, squaring is `^2`, the other
/// functions are calls (`aq(a, b)`, `sin(a)`). Parentheses appear only where precedence or
/// left-associativity need them, so `a - (b + c)` keeps its parentheses and `(a + b) + c`
/// prints as `a + b + c`; a negative operand on the right is parenthesised for readability
/// (`x * (-2)`). [`parse_infix`](super::parse_infix) reads the text back into the same tree, as long as the
/// text nests no deeper than [`MAX_NESTING`](super::MAX_NESTING) (a tree whose every level needs parentheses or
/// a call prints fine beyond that, but is rejected when parsed).
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, Symbol::*, Tree};
/// use gp_core::text::to_infix;
/// let ps = PrimitiveSet::new(["x(k-1)", "u(k-5)", "x(k-3)"]);
/// let t = Tree::from_postfix(&[Var(0), Var(1), Var(2), Aq, Mul]).unwrap();
/// assert_eq!(to_infix(&t, &ps), "x(k-1) * aq(u(k-5), x(k-3))");
/// ```
pub fn to_infix(tree: &Tree, ps: &PrimitiveSet) -> String {
    let mut out = String::with_capacity(8 * tree.len());
    Printer {
        tree,
        ps,
        latex: None,
    }
    .print(tree.len() - 1, &mut out);
    out
}

/// How [`to_latex_with`] prints constants.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct LatexOptions {
    /// Round constants to this many significant digits (at least 1); `None` prints the
    /// shortest decimal that identifies the `f64`, as [`to_infix`] does.
    pub significant_digits: Option<usize>,
}

impl LatexOptions {
    /// Rounds constants to `digits` significant digits (the paper's tables use 5).
    ///
    /// # Panics
    /// If `digits` is 0.
    #[track_caller]
    pub fn with_significant_digits(mut self, digits: usize) -> LatexOptions {
        assert!(digits >= 1, "significant digits must be at least 1");
        self.significant_digits = Some(digits);
        self
    }
}

/// Prints `tree` as LaTeX (math mode), with the primitive set's LaTeX variable names
/// ([`crate::Variable::latex`], falling back to the plain names) and constants in full
/// precision. See [`to_latex_with`] for the notation and for rounding constants.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, Symbol::*, Tree};
/// use gp_core::text::to_latex;
/// let ps = PrimitiveSet::new(["a(k-1)", "u(k-1)", "1/l"]).with_latex(0, r"\alpha(k-1)")
///     .with_latex(2, r"\frac{1}{l}");
/// let t = Tree::from_postfix(&[Var(2), Var(0), Square, Mul, Var(1), Mul]).unwrap();
/// assert_eq!(to_latex(&t, &ps), r"\frac{1}{l} \cdot \alpha(k-1)^{2} \cdot u(k-1)");
/// ```
pub fn to_latex(tree: &Tree, ps: &PrimitiveSet) -> String {
    to_latex_with(tree, ps, &LatexOptions::default())
}

/// Prints `tree` as LaTeX (math mode) with the given options.
///
/// The notation follows equations 15–18 of the paper: `a + b`, `a - b`, `a \cdot b`,
/// `\operatorname{aq}\left(a, b\right)`, `a^{2}`, `\sin\left(a\right)` (also `\cos`, `\tanh`,
/// `\exp`, `\log`, which stand for the protected definitions of [`crate::functions`]), and
/// `\sqrt{\left|a\right|}` for the protected square root. Grouping uses `\left( … \right)`
/// where the infix text would need parentheses. Constants of magnitude below
/// [`SCIENTIFIC_BELOW`] or from [`SCIENTIFIC_FROM`] on are written `1.23 \times 10^{-5}`;
/// NaN and infinities as `\mathrm{NaN}` and `\infty`.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, Symbol::*, Tree};
/// use gp_core::text::{LatexOptions, to_latex_with};
/// let ps = PrimitiveSet::new(["u(k-2)"]);
/// let t = Tree::from_postfix(&[Const(-8.168_912_3e-6), Var(0), Mul]).unwrap();
/// let opts = LatexOptions::default().with_significant_digits(5);
/// assert_eq!(to_latex_with(&t, &ps, &opts), r"-8.1689 \times 10^{-6} \cdot u(k-2)");
/// ```
pub fn to_latex_with(tree: &Tree, ps: &PrimitiveSet, options: &LatexOptions) -> String {
    let mut out = String::with_capacity(12 * tree.len());
    Printer {
        tree,
        ps,
        latex: Some(*options),
    }
    .print(tree.len() - 1, &mut out);
    out
}

/// Binding strength of a printed form; a child printed at a lower strength than its context
/// needs parentheses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    /// `a + b`, `a - b`.
    Sum,
    /// `a * b`; also a positive LaTeX constant in scientific notation
    /// (`1.2 \times 10^{-5}`).
    Product,
    /// `-a`, and negative constants (they print with a leading minus).
    Unary,
    /// `a^2`.
    Power,
    /// Variables, non-negative constants, calls.
    Atom,
}

struct Printer<'a> {
    tree: &'a Tree,
    ps: &'a PrimitiveSet,
    /// `None` prints infix, `Some` LaTeX.
    latex: Option<LatexOptions>,
}

impl Printer<'_> {
    fn symbol(&self, i: usize) -> Symbol {
        self.tree.nodes()[i].symbol()
    }

    /// Children of binary node `i`: the right child ends just before it, the left before that.
    fn pair(&self, i: usize) -> (usize, usize) {
        let right = i - 1;
        (right - self.tree.nodes()[right].len(), right)
    }

    fn prec(&self, i: usize) -> Prec {
        match self.symbol(i) {
            Symbol::Add | Symbol::Sub => Prec::Sum,
            Symbol::Mul => Prec::Product,
            Symbol::Neg => Prec::Unary,
            Symbol::Square => Prec::Power,
            Symbol::Const(c) => {
                if c.is_sign_negative() && !c.is_nan() {
                    Prec::Unary
                } else if let Some(opts) = self.latex
                    && c.is_finite()
                    && c != 0.0
                    && latex_uses_scientific(latex_scientific(c, opts.significant_digits).1)
                {
                    Prec::Product
                } else {
                    Prec::Atom
                }
            }
            _ => Prec::Atom,
        }
    }

    fn open(&self) -> &'static str {
        if self.latex.is_some() { r"\left(" } else { "(" }
    }

    fn close(&self) -> &'static str {
        if self.latex.is_some() {
            r"\right)"
        } else {
            ")"
        }
    }

    /// Prints the subtree rooted at `root`. Iterative, with an explicit stack of pending
    /// pieces on the heap: a chain of 100,000 nested nodes prints like a flat sum, in time
    /// and memory linear in the tree's size.
    fn print(&self, root: usize, out: &mut String) {
        let mut jobs = vec![Job::Node(root)];
        while let Some(job) = jobs.pop() {
            match job {
                Job::Text(s) => out.push_str(s),
                Job::Node(i) => self.node(i, out, &mut jobs),
            }
        }
    }

    /// Writes leaf `i` to `out`, or queues the pieces of function node `i` on `jobs` (in
    /// reverse, the stack pops the first piece first).
    fn node(&self, i: usize, out: &mut String, jobs: &mut Vec<Job>) {
        let latex = self.latex.is_some();
        let sym = self.symbol(i);
        let mark = jobs.len();
        // Pieces are pushed in reading order, then the new tail of the stack is reversed.
        let wrapped = |jobs: &mut Vec<Job>, c: usize, wrap: bool| {
            if wrap {
                jobs.push(Job::Text(self.open()));
                jobs.push(Job::Node(c));
                jobs.push(Job::Text(self.close()));
            } else {
                jobs.push(Job::Node(c));
            }
        };
        let call = |jobs: &mut Vec<Job>, name: &'static str, args: &[usize]| {
            jobs.push(Job::Text(name));
            jobs.push(Job::Text(self.open()));
            for (k, &a) in args.iter().enumerate() {
                if k > 0 {
                    jobs.push(Job::Text(", "));
                }
                jobs.push(Job::Node(a));
            }
            jobs.push(Job::Text(self.close()));
        };
        match sym {
            Symbol::Var(v) => {
                if latex {
                    out.push_str(&self.ps.latex_name(v));
                } else {
                    out.push_str(&self.ps.name(v));
                }
            }
            Symbol::Const(c) => match self.latex {
                Some(opts) => latex_number(c, opts.significant_digits, out),
                None => infix_number(c, out),
            },
            Symbol::Add | Symbol::Sub | Symbol::Mul => {
                let (l, r) = self.pair(i);
                let p = self.prec(i);
                let op = match (sym, latex) {
                    (Symbol::Add, _) => " + ",
                    (Symbol::Sub, _) => " - ",
                    (_, false) => " * ",
                    (_, true) => r" \cdot ",
                };
                // Left-associative: the left operand may share the precedence, the right may
                // not; a right operand starting with a minus is bracketed so `x - -y` reads
                // `x - (-y)`.
                wrapped(jobs, l, self.prec(l) < p);
                jobs.push(Job::Text(op));
                let rp = self.prec(r);
                wrapped(jobs, r, rp <= p || rp == Prec::Unary);
            }
            Symbol::Neg => {
                let c = i - 1;
                jobs.push(Job::Text("-"));
                // `-(2.5)` is neg(2.5): without the parentheses the minus would join the
                // literal. `-(-x)` rather than `--x`.
                let plain_literal = !latex && matches!(self.symbol(c), Symbol::Const(_));
                wrapped(jobs, c, self.prec(c) <= Prec::Unary || plain_literal);
            }
            Symbol::Square => {
                let c = i - 1;
                let wrap = self.prec(c) < Prec::Atom
                    || (latex
                        && matches!(self.symbol(c), Symbol::Var(v) if self.ps.latex_name(v).contains(r"\frac")));
                wrapped(jobs, c, wrap);
                jobs.push(Job::Text(if latex { "^{2}" } else { "^2" }));
            }
            Symbol::Aq => {
                let (l, r) = self.pair(i);
                let name = if latex { r"\operatorname{aq}" } else { "aq" };
                call(jobs, name, &[l, r]);
            }
            Symbol::Sqrt if latex => {
                jobs.push(Job::Text(r"\sqrt{\left|"));
                jobs.push(Job::Node(i - 1));
                jobs.push(Job::Text(r"\right|}"));
            }
            _ => {
                let name = if latex {
                    match sym {
                        Symbol::Sin => r"\sin",
                        Symbol::Cos => r"\cos",
                        Symbol::Tanh => r"\tanh",
                        Symbol::Exp => r"\exp",
                        Symbol::Log => r"\log",
                        other => other.name(),
                    }
                } else {
                    sym.name()
                };
                call(jobs, name, &[i - 1]);
            }
        }
        jobs[mark..].reverse();
    }
}

/// A pending piece of printed output.
#[derive(Clone, Copy)]
enum Job {
    /// Fixed text.
    Text(&'static str),
    /// The subtree rooted at this node.
    Node(usize),
}

pub(super) fn is_scientific(c: f64) -> bool {
    let a = c.abs();
    a != 0.0 && !(SCIENTIFIC_BELOW..SCIENTIFIC_FROM).contains(&a)
}

/// The shortest decimal that parses back to `c`'s bits (Rust's `Display`/`LowerExp` are both
/// shortest round-trip); scientific below [`SCIENTIFIC_BELOW`] and from [`SCIENTIFIC_FROM`] on.
fn infix_number(c: f64, out: &mut String) {
    if c.is_nan() {
        out.push_str("NaN");
    } else if c.is_infinite() {
        out.push_str(if c > 0.0 { "inf" } else { "-inf" });
    } else if is_scientific(c) {
        let _ = write!(out, "{c:e}");
    } else {
        let _ = write!(out, "{c}");
    }
}

/// `c` in Rust's scientific form, rounded to `digits` significant digits if given, and its
/// decimal exponent. Rounding first and choosing the notation from the rounded exponent makes
/// 9.99996e-4 at 5 digits print as 0.001, and f64::MAX at 1 digit as 2e308 (not infinity).
pub(super) fn latex_scientific(c: f64, digits: Option<usize>) -> (String, i32) {
    let s = match digits {
        Some(d) => format!("{:.*e}", d.saturating_sub(1), c),
        None => format!("{c:e}"),
    };
    let exponent = s
        .split_once('e')
        .and_then(|(_, e)| e.parse().ok())
        .expect("LowerExp of a finite f64 has an integer exponent");
    (s, exponent)
}

/// Whether a LaTeX constant with this decimal exponent is written `m \times 10^{e}`.
pub(super) fn latex_uses_scientific(exponent: i32) -> bool {
    // The exponents of SCIENTIFIC_BELOW and SCIENTIFIC_FROM.
    !(-3..6).contains(&exponent)
}

fn latex_number(c: f64, digits: Option<usize>, out: &mut String) {
    if c.is_nan() {
        out.push_str(r"\mathrm{NaN}");
        return;
    }
    if c.is_infinite() {
        out.push_str(if c > 0.0 { r"\infty" } else { r"-\infty" });
        return;
    }
    if c == 0.0 {
        out.push('0');
        return;
    }
    let (s, exponent) = latex_scientific(c, digits);
    if !latex_uses_scientific(exponent) {
        let rounded: f64 = s.parse().expect("LowerExp output parses");
        let _ = write!(out, "{rounded}");
        return;
    }
    let mantissa = s.split_once('e').expect("LowerExp has an exponent").0;
    let mantissa = if mantissa.contains('.') {
        mantissa.trim_end_matches('0').trim_end_matches('.')
    } else {
        mantissa
    };
    match mantissa {
        "1" => {}
        "-1" => out.push('-'),
        m => {
            out.push_str(m);
            out.push_str(r" \times ");
        }
    }
    let _ = write!(out, "10^{{{exponent}}}");
}
