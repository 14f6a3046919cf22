//! Parsing infix text back into a tree: a recursive-descent parser over the language of the
//! module docs, its depth bounded by [`MAX_NESTING`], every error a [`ParseError`] naming the
//! column and what was expected.

use super::{MAX_NESTING, MAX_QUOTED_CHARS};
use crate::error::ParseError;
use crate::primitives::PrimitiveSet;
use crate::tree::{Symbol, Tree};

/// Parses infix text (the language described in the [module docs](super)) into a tree over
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
