//! Text forms of trees: readable infix ([`to_infix`]), LaTeX ([`to_latex`]) and a parser from
//! infix text back to a tree ([`parse_infix`]).
//!
//! # The infix language
//!
//! ```text
//! expr    := term (("+" | "-") term)*            left-associative
//! term    := unary ("*" unary)*                  left-associative
//! unary   := "-" unary | postfix                 "-2.5" directly before a digit is a literal
//! postfix := atom ("^" "2")*                     squaring only
//! atom    := variable | number | "(" expr ")" | function "(" expr ("," expr)* ")"
//! ```
//!
//! * **Variables** are the primitive set's names, matched literally and longest first, so names
//!   with parentheses or minus signs (`u(k-1)`, `1/l`) are single tokens. A name ending in a
//!   letter, digit or `_` only matches when no such character follows (`x` does not match the
//!   start of `x1`). Where no name matches, `x0`, `x1`, … are accepted as positional names.
//!   A name spelled like a function (`sin`) is read as the function when `(` follows.
//! * **Functions** are called by their [`Symbol::name`]: `aq(a, b)`, `sin(a)`, `sqrt(a)`, …;
//!   the operators also have call forms (`add(a, b)`, `neg(a)`, `square(a)`).
//! * **Numbers** are decimal literals with an optional exponent (`2`, `0.5`, `1.5e-7`), and
//!   `inf`, `NaN` (case-insensitive). A `-` directly followed by a literal is part of it
//!   (`-2.5` is the constant −2.5, `-(2.5)` is `neg(2.5)`), except before `^`: like in
//!   mathematics, `-2^2` is `−(2²)`.
//! * **Division** is not an operator: the function set has only the analytic quotient, written
//!   `aq(a, b)`; a `/` outside a variable name is an error that says so.
//!
//! The printer emits exactly this language with the fewest parentheses that keep the tree's
//! structure, so printing and parsing back gives the same tree node for node, constants bit
//! for bit (the shortest decimal that parses to the same `f64`). Two exceptions: a NaN
//! constant comes back as the canonical NaN (its payload and sign are not printed), and text
//! is ambiguous by construction when a variable's name is itself a valid expression over the
//! others (say names `a`, `b` and `a - b`, with the spaces).
//!
//! ```
//! use gp_core::PrimitiveSet;
//! use gp_core::text::{parse_infix, to_infix, to_latex};
//! let ps = PrimitiveSet::new(["x(k-1)", "u(k-5)", "x(k-3)", "1/l"]).with_latex(3, r"\frac{1}{l}");
//! let tree = parse_infix("x(k-1) * aq(u(k-5), x(k-3)) - 1.5e-7 * 1/l^2", &ps).unwrap();
//! assert_eq!(to_infix(&tree, &ps), "x(k-1) * aq(u(k-5), x(k-3)) - 1.5e-7 * 1/l^2");
//! assert_eq!(
//!     to_latex(&tree, &ps),
//!     r"x(k-1) \cdot \operatorname{aq}\left(u(k-5), x(k-3)\right) - 1.5 \times 10^{-7} \cdot \left(\frac{1}{l}\right)^{2}"
//! );
//! ```

use std::fmt::Write as _;

use crate::error::ParseError;
use crate::primitives::PrimitiveSet;
use crate::tree::{Symbol, Tree};

/// Constants with a magnitude below this (and not zero) are printed in scientific notation.
pub const SCIENTIFIC_BELOW: f64 = 1e-3;

/// Constants with a magnitude at or above this are printed in scientific notation.
pub const SCIENTIFIC_FROM: f64 = 1e6;

/// Deepest nesting of parentheses, calls and unary minus signs the parser accepts; deeper
/// input is rejected with a [`ParseError`] instead of exhausting the stack.
pub const MAX_NESTING: usize = 256;

/// Longest token, in characters, a [`ParseError`] quotes in its `found` field; a longer one
/// is cut there and marked with `…`, so an error about a 1 GB identifier stays short.
pub const MAX_QUOTED_CHARS: usize = 64;

// The other limits: a parsed tree holds at most [`crate::MAX_NODES`] nodes (longer input is a
// `ParseError`, not a panic); printing and [`crate::simplify::simplify`] have no depth limit
// (both are iterative and linear in the tree's size).

/// Prints `tree` as infix text, with the primitive set's variable names.
///
/// Binary operators are `+`, `-` and `*` with spaces around them, squaring is `^2`, the other
/// functions are calls (`aq(a, b)`, `sin(a)`). Parentheses appear only where precedence or
/// left-associativity need them, so `a - (b + c)` keeps its parentheses and `(a + b) + c`
/// prints as `a + b + c`; a negative operand on the right is parenthesised for readability
/// (`x * (-2)`). [`parse_infix`] reads the text back into the same tree, as long as the
/// text nests no deeper than [`MAX_NESTING`] (a tree whose every level needs parentheses or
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

fn is_scientific(c: f64) -> bool {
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
fn latex_scientific(c: f64, digits: Option<usize>) -> (String, i32) {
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
fn latex_uses_scientific(exponent: i32) -> bool {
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

/// Parses infix text (the language described in the [module docs](self)) into a tree over
/// the primitive set's variables.
///
/// Functions outside the primitive set's function list are accepted: the text names symbols,
/// the set only says what evolution may draw.
///
/// # Errors
/// A [`ParseError`] at the first token that cannot continue a valid expression, naming what
/// was expected (an operand, an operator, `)`, `,`, …) and what was found; unknown names, `/`
/// and powers other than `^2` get a hint. Nesting deeper than [`MAX_NESTING`] is an error too.
///
/// # Examples
/// ```
/// use gp_core::{PrimitiveSet, Symbol::*, Tree};
/// use gp_core::text::parse_infix;
/// let ps = PrimitiveSet::new(["u(k-1)", "1/l"]);
/// let t = parse_infix("1/l * u(k-1)^2 - 0.5", &ps).unwrap();
/// let expected = Tree::from_postfix(&[Var(1), Var(0), Square, Mul, Const(0.5), Sub]).unwrap();
/// assert_eq!(t, expected);
///
/// let err = parse_infix("u(k-1) / 2", &ps).unwrap_err();
/// assert_eq!(err.column, 8);
/// assert_eq!(err.found, "`/`");
/// assert!(err.to_string().contains("aq(a, b)"));
/// ```
pub fn parse_infix(text: &str, ps: &PrimitiveSet) -> Result<Tree, ParseError> {
    let mut names: Vec<(&str, u16)> = ps
        .variables()
        .iter()
        .enumerate()
        .take(usize::from(u16::MAX) + 1)
        .map(|(i, v)| (v.name.as_str(), i as u16))
        .filter(|(n, _)| !n.is_empty())
        .collect();
    // Longest first, so `u(k-1)` wins over `u`; ties keep the lower index (stable sort).
    names.sort_by_key(|(n, _)| std::cmp::Reverse(n.len()));
    let mut p = Parser {
        text,
        pos: 0,
        ps,
        names,
        out: Vec::new(),
        nesting: 0,
    };
    p.skip_ws();
    if p.pos == text.len() {
        return Err(p.error("an expression", None));
    }
    p.expr()?;
    p.skip_ws();
    if p.pos < text.len() {
        let hint = p.operator_hint();
        return Err(p.error(
            "an operator (`+`, `-`, `*`, `^2`) or the end of the input",
            hint,
        ));
    }
    // The parser emits well-formed postfix; the only way `from_postfix` fails is a text of
    // more than MAX_NODES symbols.
    Tree::from_postfix(&p.out).map_err(|_| ParseError {
        offset: 0,
        column: 1,
        expected: format!("an expression of at most {} nodes", crate::MAX_NODES),
        found: format!("{} nodes", p.out.len()),
        hint: None,
    })
}

struct Parser<'a> {
    text: &'a str,
    /// Byte offset of the next unread character.
    pos: usize,
    ps: &'a PrimitiveSet,
    /// Variable names, longest first.
    names: Vec<(&'a str, u16)>,
    /// The tree in postfix order, emitted as the descent completes each operand.
    out: Vec<Symbol>,
    nesting: usize,
}

/// `token` cut to [`MAX_QUOTED_CHARS`] characters, with `…` when it was longer.
fn quote(token: &str) -> String {
    match token.char_indices().nth(MAX_QUOTED_CHARS) {
        Some((cut, _)) => format!("{}…", &token[..cut]),
        None => token.to_string(),
    }
}

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

impl Parser<'_> {
    fn rest(&self) -> &str {
        &self.text[self.pos..]
    }

    fn peek(&self) -> Option<char> {
        self.rest().chars().next()
    }

    fn skip_ws(&mut self) {
        let rest = self.rest();
        self.pos += rest.len() - rest.trim_start().len();
    }

    /// An error at the current position.
    fn error(&self, expected: &str, hint: Option<String>) -> ParseError {
        self.error_at(self.pos, expected, hint)
    }

    fn error_at(&self, offset: usize, expected: &str, hint: Option<String>) -> ParseError {
        let rest = &self.text[offset..];
        let found = match rest.chars().next() {
            None => "end of input".to_string(),
            Some(c) if is_ident_char(c) || c == '.' => {
                let end = rest
                    .find(|ch: char| !(is_ident_char(ch) || ch == '.'))
                    .unwrap_or(rest.len());
                format!("`{}`", quote(&rest[..end]))
            }
            Some(c) => format!("`{c}`"),
        };
        ParseError {
            offset,
            column: self.text[..offset].chars().count() + 1,
            expected: expected.to_string(),
            found,
            hint,
        }
    }

    fn enter(&mut self) -> Result<(), ParseError> {
        self.nesting += 1;
        if self.nesting > MAX_NESTING {
            return Err(self.error(&format!("at most {MAX_NESTING} levels of nesting"), None));
        }
        Ok(())
    }

    /// A hint for a token found where an operator should be.
    fn operator_hint(&self) -> Option<String> {
        match self.peek() {
            Some('/') => Some(
                "division is not an operator here: write the analytic quotient aq(a, b)"
                    .to_string(),
            ),
            Some('^') => Some("only squaring is supported: write a^2 or square(a)".to_string()),
            Some(')') => Some("this `)` has no matching `(`".to_string()),
            Some(c) if is_ident_char(c) || c == '(' || c == '.' => {
                Some("write `*` for multiplication".to_string())
            }
            _ => None,
        }
    }

    /// The longest variable name at the current position: its length in bytes and index.
    fn match_var(&self) -> Option<(usize, u16)> {
        let rest = self.rest();
        self.names
            .iter()
            .find(|(name, _)| {
                rest.starts_with(name)
                    && !(name.chars().next_back().is_some_and(is_ident_char)
                        && rest[name.len()..].chars().next().is_some_and(is_ident_char))
            })
            .map(|&(name, i)| (name.len(), i))
    }

    /// Length of the number literal at the current position (`12`, `1.5`, `.5`, `2e-3`).
    fn number_len(&self) -> Option<usize> {
        let b = self.rest().as_bytes();
        let digits = |mut i: usize| {
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            i
        };
        let int_end = digits(0);
        let mut end = int_end;
        if end < b.len() && b[end] == b'.' {
            end = digits(end + 1);
        }
        if end == 0 || (int_end == 0 && end == 1) {
            return None; // no digits at all
        }
        if end < b.len() && (b[end] == b'e' || b[end] == b'E') {
            let mut j = end + 1;
            if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                j += 1;
            }
            let k = digits(j);
            if k > j {
                end = k;
            }
        }
        Some(end)
    }

    /// `inf`, `infinity` or `nan` (any case) at the current position, as a word.
    fn special_number(&self) -> Option<(usize, f64)> {
        let rest = self.rest();
        let end = rest.find(|c: char| !is_ident_char(c)).unwrap_or(rest.len());
        let word = &rest[..end];
        if word.eq_ignore_ascii_case("inf") || word.eq_ignore_ascii_case("infinity") {
            Some((end, f64::INFINITY))
        } else if word.eq_ignore_ascii_case("nan") {
            Some((end, f64::NAN))
        } else {
            None
        }
    }

    /// A numeric literal at the current position (no sign), as its length and value.
    fn literal(&self) -> Option<(usize, f64)> {
        if let Some(len) = self.number_len() {
            let v = self.rest()[..len]
                .parse::<f64>()
                .expect("a lexed decimal literal parses as f64");
            return Some((len, v));
        }
        self.special_number()
    }

    fn expr(&mut self) -> Result<(), ParseError> {
        self.enter()?;
        self.term()?;
        loop {
            self.skip_ws();
            let op = match self.peek() {
                Some('+') => Symbol::Add,
                Some('-') => Symbol::Sub,
                _ => break,
            };
            self.pos += 1;
            self.term()?;
            self.out.push(op);
        }
        self.nesting -= 1;
        Ok(())
    }

    fn term(&mut self) -> Result<(), ParseError> {
        self.unary()?;
        loop {
            self.skip_ws();
            if self.peek() != Some('*') {
                break;
            }
            self.pos += 1;
            self.unary()?;
            self.out.push(Symbol::Mul);
        }
        Ok(())
    }

    fn unary(&mut self) -> Result<(), ParseError> {
        self.skip_ws();
        if self.peek() != Some('-') || self.match_var().is_some() {
            return self.postfix();
        }
        self.enter()?;
        self.pos += 1;
        // A literal right after the minus is a negative constant, unless it is squared
        // (`-2^2` is −(2²), as in mathematics).
        if self.match_var().is_none()
            && let Some((len, v)) = self.literal()
        {
            let after = self.rest()[len..].trim_start();
            if !after.starts_with('^') {
                self.pos += len;
                self.out.push(Symbol::Const(-v));
                self.nesting -= 1;
                return Ok(());
            }
        }
        self.unary()?;
        self.out.push(Symbol::Neg);
        self.nesting -= 1;
        Ok(())
    }

    fn postfix(&mut self) -> Result<(), ParseError> {
        self.atom()?;
        loop {
            self.skip_ws();
            if self.peek() != Some('^') {
                return Ok(());
            }
            self.pos += 1;
            self.skip_ws();
            let two = self.number_len().filter(|&len| &self.rest()[..len] == "2");
            match two {
                Some(len) => self.pos += len,
                None => {
                    return Err(self.error(
                        "`2` after `^`",
                        Some("only squaring is supported: write a^2 or square(a)".to_string()),
                    ));
                }
            }
            self.out.push(Symbol::Square);
        }
    }

    fn atom(&mut self) -> Result<(), ParseError> {
        self.skip_ws();
        let start = self.pos;
        if let Some((len, v)) = self.match_var() {
            let name = &self.rest()[..len];
            let is_call = Symbol::FUNCTIONS.iter().any(|f| f.name() == name)
                && self.rest()[len..].trim_start().starts_with('(');
            if !is_call {
                self.pos += len;
                self.out.push(Symbol::Var(v));
                return Ok(());
            }
        }
        match self.peek() {
            None => Err(self.error("an operand (a variable, a number, `(` or a call)", None)),
            Some('(') => {
                self.pos += 1;
                self.expr()?;
                self.skip_ws();
                if self.peek() == Some(')') {
                    self.pos += 1;
                    Ok(())
                } else {
                    let col = self.text[..start].chars().count() + 1;
                    let hint = self.operator_hint().filter(|_| self.peek() != Some(')'));
                    Err(self.error(&format!("`)` closing the `(` at column {col}"), hint))
                }
            }
            Some(c) if c.is_ascii_digit() || c == '.' => match self.literal() {
                Some((len, v)) => {
                    self.pos += len;
                    self.out.push(Symbol::Const(v));
                    Ok(())
                }
                None => Err(self.error("an operand (a variable, a number, `(` or a call)", None)),
            },
            Some(c) if is_ident_char(c) => self.word(),
            Some(_) => Err(self.error("an operand (a variable, a number, `(` or a call)", None)),
        }
    }

    /// A word that is not a variable name: a call, `inf`/`NaN`, or a positional `x3`.
    fn word(&mut self) -> Result<(), ParseError> {
        let start = self.pos;
        let text = self.text; // borrow the input, not the parser
        let rest = &text[start..];
        let end = rest.find(|c: char| !is_ident_char(c)).unwrap_or(rest.len());
        let word = &rest[..end];
        if let Some(&f) = Symbol::FUNCTIONS.iter().find(|f| f.name() == word) {
            self.pos += end;
            self.skip_ws();
            if self.peek() != Some('(') {
                return Err(self.error(&format!("`(` after the function name `{word}`"), None));
            }
            self.pos += 1;
            self.enter()?;
            let arity = f.arity();
            let plural = if arity == 1 { "" } else { "s" };
            for k in 0..arity {
                if k > 0 {
                    self.skip_ws();
                    if self.peek() != Some(',') {
                        return Err(self.error(
                            &format!("`,` ({word} takes {arity} argument{plural})"),
                            None,
                        ));
                    }
                    self.pos += 1;
                }
                self.expr()?;
            }
            self.skip_ws();
            if self.peek() != Some(')') {
                let hint = if self.peek() == Some(',') {
                    None
                } else {
                    self.operator_hint()
                };
                return Err(self.error(
                    &format!("`)` ({word} takes {arity} argument{plural})"),
                    hint,
                ));
            }
            self.pos += 1;
            self.nesting -= 1;
            self.out.push(f);
            return Ok(());
        }
        if let Some((len, v)) = self.special_number() {
            self.pos += len;
            self.out.push(Symbol::Const(v));
            return Ok(());
        }
        let positional = word
            .strip_prefix('x')
            .filter(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
            .and_then(|d| d.parse::<usize>().ok());
        let n = self.ps.variables().len();
        if let Some(i) = positional
            && i < n
        {
            self.pos += end;
            self.out.push(Symbol::Var(i as u16));
            return Ok(());
        }
        let mut known: Vec<&str> = self
            .ps
            .variables()
            .iter()
            .take(8)
            .map(|v| v.name.as_str())
            .collect();
        if n > 8 {
            known.push("…");
        }
        let hint = if n == 0 {
            "the primitive set has no variables".to_string()
        } else {
            format!(
                "unknown name; the variables are {} (or x0..x{})",
                known.join(", "),
                n - 1
            )
        };
        Err(self.error_at(
            start,
            "a variable, a number, `(` or a function call",
            Some(hint),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::Symbol::*;

    fn ps() -> PrimitiveSet {
        PrimitiveSet::new(["x(k-1)", "u(k-1)", "1/l", "x", "x1", "a(k-1)"])
            .with_latex(2, r"\frac{1}{l}")
            .with_latex(5, r"\alpha(k-1)")
    }

    fn tree(postfix: &[Symbol]) -> Tree {
        Tree::from_postfix(postfix).unwrap()
    }

    /// Printing a postfix tree gives `expected`, and parsing the text gives the tree back.
    #[track_caller]
    fn check_infix(postfix: &[Symbol], expected: &str) {
        let t = tree(postfix);
        let text = to_infix(&t, &ps());
        assert_eq!(text, expected);
        let back = parse_infix(&text, &ps()).unwrap();
        assert!(back.same_as(&t), "{text} parsed as {back:?}");
    }

    #[track_caller]
    fn check_latex(postfix: &[Symbol], expected: &str) {
        assert_eq!(to_latex(&tree(postfix), &ps()), expected);
    }

    /// Parsing `input` fails with exactly this message.
    #[track_caller]
    fn check_error(input: &str, expected: &str) {
        let err = parse_infix(input, &ps()).unwrap_err();
        assert_eq!(err.to_string(), expected, "input {input:?}");
    }

    /// Parsing `input` succeeds and prints back as `expected` (canonical form).
    #[track_caller]
    fn check_parse(input: &str, expected: &str) {
        let t = parse_infix(input, &ps()).unwrap_or_else(|e| panic!("{input:?}: {e}"));
        assert_eq!(to_infix(&t, &ps()), expected, "input {input:?}");
    }

    #[test]
    fn infix_printing() {
        check_infix(
            &[Var(0), Var(1), Var(2), Aq, Mul],
            "x(k-1) * aq(u(k-1), 1/l)",
        );
        check_infix(&[Var(0), Var(1), Add, Var(3), Add], "x(k-1) + u(k-1) + x");
        check_infix(&[Var(0), Var(1), Var(3), Add, Add], "x(k-1) + (u(k-1) + x)");
        check_infix(&[Var(0), Var(1), Var(3), Sub, Sub], "x(k-1) - (u(k-1) - x)");
        check_infix(&[Var(0), Var(1), Sub, Var(3), Sub], "x(k-1) - u(k-1) - x");
        check_infix(&[Var(0), Var(1), Add, Var(3), Mul], "(x(k-1) + u(k-1)) * x");
        check_infix(&[Var(0), Var(1), Var(3), Mul, Add], "x(k-1) + u(k-1) * x");
        check_infix(&[Var(0), Var(1), Var(3), Mul, Mul], "x(k-1) * (u(k-1) * x)");
        check_infix(&[Var(3), Neg], "-x");
        check_infix(&[Var(3), Neg, Neg], "-(-x)");
        check_infix(&[Var(3), Var(4), Mul, Neg], "-(x * x1)");
        check_infix(&[Var(3), Neg, Var(4), Mul], "-x * x1");
        check_infix(&[Var(3), Var(4), Neg, Mul], "x * (-x1)");
        check_infix(&[Var(3), Var(4), Neg, Sub], "x - (-x1)");
        check_infix(&[Var(3), Square], "x^2");
        check_infix(&[Var(3), Square, Square], "(x^2)^2");
        check_infix(&[Var(3), Neg, Square], "(-x)^2");
        check_infix(&[Var(3), Square, Neg], "-x^2");
        check_infix(&[Var(3), Var(4), Add, Square], "(x + x1)^2");
        check_infix(&[Var(5), Square, Var(1), Mul], "a(k-1)^2 * u(k-1)");
        check_infix(&[Var(3), Sin, Cos, Tanh], "tanh(cos(sin(x)))");
        check_infix(&[Var(3), Exp, Log, Sqrt], "sqrt(log(exp(x)))");
        check_infix(&[Var(3), Var(4), Add, Var(3), Aq], "aq(x + x1, x)");
    }

    #[test]
    fn infix_constants() {
        check_infix(&[Const(2.0)], "2");
        check_infix(&[Const(0.1)], "0.1");
        check_infix(&[Const(-2.5)], "-2.5");
        check_infix(&[Const(0.0)], "0");
        check_infix(&[Const(-0.0)], "-0");
        check_infix(&[Const(1e-3)], "0.001");
        check_infix(&[Const(9.99e-4)], "9.99e-4");
        check_infix(&[Const(123_456.5)], "123456.5");
        check_infix(&[Const(1e6)], "1e6");
        check_infix(&[Const(-1.5e300)], "-1.5e300");
        check_infix(&[Const(5e-324)], "5e-324");
        check_infix(&[Const(f64::MAX)], "1.7976931348623157e308");
        check_infix(&[Const(0.1 + 0.2)], "0.30000000000000004");
        check_infix(&[Const(f64::INFINITY)], "inf");
        check_infix(&[Const(f64::NEG_INFINITY)], "-inf");
        check_infix(&[Const(2.5), Neg], "-(2.5)");
        check_infix(&[Const(-2.5), Neg], "-(-2.5)");
        check_infix(&[Const(2.0), Square, Neg], "-2^2");
        check_infix(&[Const(-2.0), Square], "(-2)^2");
        check_infix(&[Var(3), Const(-2.0), Mul], "x * (-2)");
        check_infix(&[Const(-2.0), Var(3), Mul], "-2 * x");
        check_infix(&[Var(3), Const(-2.0), Sub], "x - (-2)");
        check_infix(&[Const(f64::NEG_INFINITY), Square], "(-inf)^2");
    }

    #[test]
    fn nan_constants_round_trip_as_nan() {
        let t = tree(&[Const(f64::NAN), Var(3), Mul]);
        assert_eq!(to_infix(&t, &ps()), "NaN * x");
        let back = parse_infix("NaN * x", &ps()).unwrap();
        assert!(matches!(back.nodes()[0].symbol(), Const(c) if c.is_nan()));
        assert_eq!(to_infix(&tree(&[Const(f64::NAN), Neg]), &ps()), "-(NaN)");
    }

    #[test]
    fn out_of_range_variables_print_positionally() {
        assert_eq!(to_infix(&tree(&[Var(9)]), &ps()), "x9");
        assert_eq!(to_latex(&tree(&[Var(9)]), &ps()), "x_{9}");
    }

    #[test]
    fn latex_printing() {
        check_latex(
            &[Var(0), Var(1), Var(2), Aq, Mul],
            r"x(k-1) \cdot \operatorname{aq}\left(u(k-1), \frac{1}{l}\right)",
        );
        check_latex(&[Var(2), Var(5), Mul], r"\frac{1}{l} \cdot \alpha(k-1)");
        check_latex(
            &[Var(5), Square, Var(1), Mul],
            r"\alpha(k-1)^{2} \cdot u(k-1)",
        );
        check_latex(&[Var(2), Square], r"\left(\frac{1}{l}\right)^{2}");
        check_latex(&[Var(3), Var(4), Add, Square], r"\left(x + x1\right)^{2}");
        check_latex(
            &[Var(3), Var(4), Var(3), Sub, Sub],
            r"x - \left(x1 - x\right)",
        );
        check_latex(&[Var(3), Neg, Neg], r"-\left(-x\right)");
        check_latex(&[Const(2.5), Neg], "-2.5");
        check_latex(&[Var(3), Sqrt], r"\sqrt{\left|x\right|}");
        check_latex(&[Var(3), Sin, Exp], r"\exp\left(\sin\left(x\right)\right)");
        check_latex(
            &[Var(3), Cos, Tanh, Log],
            r"\log\left(\tanh\left(\cos\left(x\right)\right)\right)",
        );
        check_latex(&[Const(1.3829e-4)], r"1.3829 \times 10^{-4}");
        check_latex(&[Const(-8.1689e-6)], r"-8.1689 \times 10^{-6}");
        check_latex(&[Const(5e-5)], r"5 \times 10^{-5}");
        check_latex(&[Const(1e-5)], r"10^{-5}");
        check_latex(&[Const(-1e7)], r"-10^{7}");
        check_latex(&[Const(2.5e6)], r"2.5 \times 10^{6}");
        check_latex(&[Const(0.0062)], "0.0062");
        check_latex(&[Const(-0.0)], "0");
        check_latex(&[Const(f64::NAN)], r"\mathrm{NaN}");
        check_latex(&[Const(f64::NEG_INFINITY)], r"-\infty");
        check_latex(
            &[Var(3), Const(1.5e-5), Mul],
            r"x \cdot \left(1.5 \times 10^{-5}\right)",
        );
        check_latex(&[Const(1.5e-5), Var(3), Mul], r"1.5 \times 10^{-5} \cdot x");
        check_latex(
            &[Const(1.5e-5), Square],
            r"\left(1.5 \times 10^{-5}\right)^{2}",
        );
        check_latex(&[Var(3), Const(-2.0), Mul], r"x \cdot \left(-2\right)");
        check_latex(
            &[Var(3), Const(-1.5e-5), Add],
            r"x + \left(-1.5 \times 10^{-5}\right)",
        );
        check_latex(
            &[Const(-1.5e-5), Var(3), Mul],
            r"-1.5 \times 10^{-5} \cdot x",
        );
        check_latex(&[Const(1e-5), Neg], r"-\left(10^{-5}\right)");
    }

    #[test]
    fn latex_and_infix_switch_notation_at_the_same_magnitudes() {
        for c in [
            1e-3,
            9.99e-4,
            1e6,
            999_999.9,
            -1e-3,
            -1e6,
            0.5,
            5e-324,
            f64::MAX,
        ] {
            assert_eq!(
                is_scientific(c),
                latex_uses_scientific(latex_scientific(c, None).1),
                "{c:e}"
            );
        }
    }

    #[test]
    fn latex_rounding() {
        let opts = |d| LatexOptions::default().with_significant_digits(d);
        let l = |c: f64, d| to_latex_with(&tree(&[Const(c)]), &ps(), &opts(d));
        assert_eq!(l(1.382_937_2e-4, 5), r"1.3829 \times 10^{-4}");
        assert_eq!(l(1.999_349, 5), "1.9993");
        assert_eq!(l(0.006_200_01, 5), "0.0062");
        assert_eq!(l(9.999_96e-4, 5), "0.001");
        assert_eq!(l(-0.513_849, 4), "-0.5138");
        assert_eq!(l(123_456_789.0, 3), r"1.23 \times 10^{8}");
        assert_eq!(l(f64::INFINITY, 3), r"\infty");
        assert_eq!(l(f64::MAX, 1), r"2 \times 10^{308}");
        assert_eq!(l(-f64::MAX, 3), r"-1.8 \times 10^{308}");
        assert_eq!(l(999_999.7, 3), r"10^{6}");
        assert_eq!(l(5e-324, 2), r"4.9 \times 10^{-324}");
        assert_eq!(l(0.5, 3), "0.5");
    }

    #[test]
    fn parsing_accepts_other_spellings() {
        check_parse("x*x1", "x * x1");
        check_parse("  x  +  x1  ", "x + x1");
        check_parse("((x))", "x");
        check_parse("x0 + x2", "x(k-1) + 1/l");
        check_parse("x1", "x1"); // the name, not positional index 1
        check_parse("x5", "a(k-1)");
        check_parse("add(x, mul(x1, 2))", "x + x1 * 2");
        check_parse("neg(x) - square(x1)", "-x - x1^2");
        check_parse("sub(x, neg(x1))", "x - (-x1)");
        check_parse("x - -x1", "x - (-x1)");
        check_parse("x * -2", "x * (-2)");
        check_parse("- 2", "-(2)");
        check_parse("--x", "-(-x)");
        check_parse("-2^2", "-2^2");
        check_parse("(-2)^2", "(-2)^2");
        check_parse("x^2^2", "(x^2)^2");
        check_parse("x ^ 2", "x^2");
        check_parse("1/l*u(k-1)", "1/l * u(k-1)");
        check_parse("u(k-1)-1/l", "u(k-1) - 1/l");
        check_parse("x(k-1)-x", "x(k-1) - x");
        check_parse(".5 + 5. + 1E3 + 2e+1", "0.5 + 5 + 1000 + 20");
        check_parse("INF - Infinity + nan", "inf - inf + NaN");
        check_parse("-inf", "-inf");
        check_parse("1e400", "inf");
        check_parse("aq ( x , x1 )", "aq(x, x1)");
    }

    #[test]
    fn function_names_win_before_a_parenthesis() {
        let ps = PrimitiveSet::new(["sin", "y"]);
        let t = parse_infix("sin(sin) * y", &ps).unwrap();
        assert!(t.same_as(&tree(&[Var(0), Sin, Var(1), Mul])));
        assert_eq!(to_infix(&t, &ps), "sin(sin) * y");
    }

    #[test]
    fn parse_errors() {
        check_error(
            "",
            "at column 1 (byte 0): expected an expression, found end of input",
        );
        check_error(
            "   ",
            "at column 4 (byte 3): expected an expression, found end of input",
        );
        check_error(
            "x +",
            "at column 4 (byte 3): expected an operand (a variable, a number, `(` or a call), found end of input",
        );
        check_error(
            "x / x1",
            "at column 3 (byte 2): expected an operator (`+`, `-`, `*`, `^2`) or the end of the input, found `/` (division is not an operator here: write the analytic quotient aq(a, b))",
        );
        check_error(
            "(x / x1)",
            "at column 4 (byte 3): expected `)` closing the `(` at column 1, found `/` (division is not an operator here: write the analytic quotient aq(a, b))",
        );
        check_error(
            "x^3",
            "at column 3 (byte 2): expected `2` after `^`, found `3` (only squaring is supported: write a^2 or square(a))",
        );
        check_error(
            "x^2.5",
            "at column 3 (byte 2): expected `2` after `^`, found `2.5` (only squaring is supported: write a^2 or square(a))",
        );
        check_error(
            "x^",
            "at column 3 (byte 2): expected `2` after `^`, found end of input (only squaring is supported: write a^2 or square(a))",
        );
        check_error(
            "2 x",
            "at column 3 (byte 2): expected an operator (`+`, `-`, `*`, `^2`) or the end of the input, found `x` (write `*` for multiplication)",
        );
        check_error(
            "x)",
            "at column 2 (byte 1): expected an operator (`+`, `-`, `*`, `^2`) or the end of the input, found `)` (this `)` has no matching `(`)",
        );
        check_error(
            "(x",
            "at column 3 (byte 2): expected `)` closing the `(` at column 1, found end of input",
        );
        check_error(
            "aq(x)",
            "at column 5 (byte 4): expected `,` (aq takes 2 arguments), found `)`",
        );
        check_error(
            "sin(x, x1)",
            "at column 6 (byte 5): expected `)` (sin takes 1 argument), found `,`",
        );
        check_error(
            "sin x",
            "at column 5 (byte 4): expected `(` after the function name `sin`, found `x`",
        );
        check_error(
            "foo + x",
            "at column 1 (byte 0): expected a variable, a number, `(` or a function call, found `foo` (unknown name; the variables are x(k-1), u(k-1), 1/l, x, x1, a(k-1) (or x0..x5))",
        );
        check_error(
            "x + x6",
            "at column 5 (byte 4): expected a variable, a number, `(` or a function call, found `x6` (unknown name; the variables are x(k-1), u(k-1), 1/l, x, x1, a(k-1) (or x0..x5))",
        );
        check_error(
            "u(k-2)",
            "at column 1 (byte 0): expected a variable, a number, `(` or a function call, found `u` (unknown name; the variables are x(k-1), u(k-1), 1/l, x, x1, a(k-1) (or x0..x5))",
        );
        check_error(
            "x * , x1",
            "at column 5 (byte 4): expected an operand (a variable, a number, `(` or a call), found `,`",
        );
        check_error(
            "α + x",
            "at column 1 (byte 0): expected a variable, a number, `(` or a function call, found `α` (unknown name; the variables are x(k-1), u(k-1), 1/l, x, x1, a(k-1) (or x0..x5))",
        );
        check_error(
            "x + α",
            "at column 5 (byte 4): expected a variable, a number, `(` or a function call, found `α` (unknown name; the variables are x(k-1), u(k-1), 1/l, x, x1, a(k-1) (or x0..x5))",
        );
        check_error(
            "1e",
            "at column 2 (byte 1): expected an operator (`+`, `-`, `*`, `^2`) or the end of the input, found `e` (write `*` for multiplication)",
        );
        check_error(
            ".",
            "at column 1 (byte 0): expected an operand (a variable, a number, `(` or a call), found `.`",
        );
        check_error(
            "x ** 2",
            "at column 4 (byte 3): expected an operand (a variable, a number, `(` or a call), found `*`",
        );
    }

    #[test]
    fn error_fields_name_position_and_tokens() {
        let err = parse_infix("α(k-1) + 2 / x", &PrimitiveSet::new(["α(k-1)", "x"])).unwrap_err();
        assert_eq!(err.offset, 12); // `α` is two bytes
        assert_eq!(err.column, 12);
        assert_eq!(err.found, "`/`");
        assert!(err.hint.unwrap().contains("aq(a, b)"));
        let no_vars = PrimitiveSet::new(Vec::<String>::new());
        let err = parse_infix("y", &no_vars).unwrap_err();
        assert_eq!(
            err.hint.as_deref(),
            Some("the primitive set has no variables")
        );
        // The crate-wide error wraps it.
        let wide: crate::TreeError = err.clone().into();
        assert_eq!(wide.to_string(), err.to_string());
    }

    #[test]
    fn nesting_is_bounded() {
        let ok = format!(
            "{}x{}",
            "(".repeat(MAX_NESTING - 1),
            ")".repeat(MAX_NESTING - 1)
        );
        assert!(parse_infix(&ok, &ps()).unwrap().same_as(&tree(&[Var(3)])));
        let deep = format!("{}x{}", "(".repeat(100_000), ")".repeat(100_000));
        let err = parse_infix(&deep, &ps()).unwrap_err();
        assert_eq!(
            err.expected,
            format!("at most {MAX_NESTING} levels of nesting")
        );
        let minus = format!("{}x", "-".repeat(100_000));
        assert!(parse_infix(&minus, &ps()).is_err());
        let calls = format!("{}x{}", "sin(".repeat(100_000), ")".repeat(100_000));
        assert!(parse_infix(&calls, &ps()).is_err());
        let chain = vec!["x"; 10_000].join(" + ");
        assert_eq!(parse_infix(&chain, &ps()).unwrap().len(), 19_999);
    }

    #[test]
    fn errors_quote_a_short_excerpt() {
        let long = "q".repeat(1_000_000);
        let err = parse_infix(&format!("x + {long}"), &ps()).unwrap_err();
        assert_eq!(err.found, format!("`{}…`", "q".repeat(MAX_QUOTED_CHARS)));
        assert!(err.to_string().len() < 400, "{}", err.to_string().len());
        let exact = "q".repeat(MAX_QUOTED_CHARS);
        assert_eq!(
            parse_infix(&exact, &ps()).unwrap_err().found,
            format!("`{exact}`")
        );
        // Multi-byte characters are cut on a character boundary.
        let greek = "α".repeat(100);
        let err = parse_infix(&greek, &ps()).unwrap_err();
        assert_eq!(err.found.chars().count(), MAX_QUOTED_CHARS + 3);
    }

    /// A sum of 50,000 terms and a chain nested 100,000 deep print (infix and LaTeX) without
    /// exhausting the stack; the flat sum parses back to the same tree.
    #[test]
    fn huge_trees_print_iteratively() {
        let mut sum = vec![Var(0)];
        for _ in 1..50_000 {
            sum.extend([Var(1), Add]);
        }
        let t = tree(&sum);
        let text = to_infix(&t, &ps());
        assert_eq!(text.len(), "x(k-1)".len() + 49_999 * " + u(k-1)".len());
        assert!(parse_infix(&text, &ps()).unwrap().same_as(&t));
        assert!(to_latex(&t, &ps()).ends_with(" + u(k-1)"));
        let mut deep = vec![Var(3)];
        for _ in 0..100_000 {
            deep.extend([Var(0), Sub, Neg]);
        }
        let t = tree(&deep);
        let text = to_infix(&t, &ps());
        let expected = format!(
            "{}x - x(k-1)){}",
            "-(".repeat(100_000),
            " - x(k-1))".repeat(99_999)
        );
        assert_eq!(text, expected);
        let latex = to_latex(&t, &ps());
        assert_eq!(latex.matches(r"\left(").count(), 100_000);
        assert_eq!(latex.matches(r"\right)").count(), 100_000);
        // Too deep to parse back: refused with a ParseError, not a crash.
        assert!(parse_infix(&text, &ps()).is_err());
    }
}
