//! Equations: LaTeX like eqs. 15–18 of the paper, and plain text.
//!
//! Genes are printed by `gp_core::text` (`to_latex`, `to_infix`) against the model's
//! primitive set, so the equations use the model's terminal names ([`Exportable`]).

use std::fmt::Write as _;

use gp_core::Symbol;
use gp_core::text::{LatexOptions, to_latex_with};

use super::Exportable;

/// How weights appear in an equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WeightStyle {
    /// `θ₁ x(k-2) + θ₂ …` followed by a table of the weights (Table 3 style).
    Symbolic,
    /// The numbers written in, with this many significant digits.
    Numeric {
        /// Significant digits, at least 1.
        digits: usize,
    },
}

/// A gene's root is a sum or difference: it needs parentheses after a weight.
fn needs_parens(gene: &gp_core::Tree) -> bool {
    matches!(gene.root().symbol(), Symbol::Add | Symbol::Sub)
}

/// `x` with `digits` significant digits in LaTeX: `1.9947`, `-8.1689 \times 10^{-6}`.
fn latex_number(x: f64, digits: usize) -> String {
    let digits = digits.max(1);
    let s = format!("{:.*e}", digits - 1, x);
    let (mantissa, exponent) = s.split_once('e').expect("exponent form");
    let exponent: i32 = exponent.parse().expect("integer exponent");
    if (-3..=3).contains(&exponent) {
        // Plain decimal with the same number of significant digits.
        let decimals = (digits as i32 - 1 - exponent).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{mantissa} \\times 10^{{{exponent}}}")
    }
}

/// The model as a LaTeX `equation` (a `split` of two terms per line when there are more than
/// three terms, as eqs. 17–18 of the paper), followed for [`WeightStyle::Symbolic`] by a `tabular`
/// of the weights, like eq. 15 with Table 3 of the paper.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, NarxSpec, RunConstant};
/// use narx::export::{self, NarxExport};
/// let spec = NarxSpec::new(vec![], vec![Channel::new("alpha", [1]).with_latex(r"\alpha")],
///                          vec![RunConstant::new("1/l").with_latex(r"\frac{1}{l}")],
///                          Coupling::Uncoupled).unwrap();
/// let gene = Tree::from_postfix(&[Symbol::Var(1), Symbol::Var(0), Symbol::Mul]).unwrap();
/// let model = Model::new(vec![gene], 0.0, vec![-0.1042]);
/// let view = NarxExport { spec: &spec, output: 0, model: &model };
/// let tex = export::latex(&view, export::WeightStyle::Symbolic);
/// assert!(tex.contains(r"\alpha(k) = \theta_{1} \frac{1}{l} \cdot \alpha(k-1)"), "{tex}");
/// assert!(tex.contains(r"$\theta_{1}$ & $-0.10420$"));
/// ```
pub fn latex(model: &impl Exportable, style: WeightStyle) -> String {
    let ps = model.primitive_set();
    let lhs = format!("{}(k)", model.output_latex());
    // Constants inside genes: full precision for θ symbols, rounded like the weights otherwise.
    let options = match style {
        WeightStyle::Symbolic => LatexOptions::default(),
        WeightStyle::Numeric { digits } => {
            LatexOptions::default().with_significant_digits(digits.max(1))
        }
    };
    // (θ symbol, value, gene body); the bias has no body and is left out when exactly 0.
    let mut terms: Vec<(String, f64, String)> = Vec::new();
    if model.bias().to_bits() != 0 {
        terms.push(("\\theta_{0}".into(), model.bias(), String::new()));
    }
    for (i, (g, w)) in model.genes().iter().zip(model.weights()).enumerate() {
        let body = to_latex_with(g, &ps, &options);
        let body = if needs_parens(g) {
            format!("\\left({body}\\right)")
        } else {
            body
        };
        terms.push((format!("\\theta_{{{}}}", i + 1), *w, body));
    }
    let long = terms.len() > 3;
    let mut eq = String::from("\\begin{equation}\n");
    if long {
        eq.push_str("\\begin{split}\n");
        let _ = write!(eq, "{lhs} = {{}}& ");
    } else {
        let _ = write!(eq, "{lhs} = ");
    }
    if terms.is_empty() {
        eq.push('0');
    }
    for (i, (sym, w, body)) in terms.iter().enumerate() {
        // Numeric weights carry their own sign; a negative one turns ` + ` into ` - `.
        let (negative, coefficient) = match style {
            WeightStyle::Symbolic => (false, sym.clone()),
            WeightStyle::Numeric { digits } => {
                let n = latex_number(w.abs(), digits);
                (w.is_sign_negative(), n)
            }
        };
        let op = if negative { "-" } else { "+" };
        if i == 0 {
            if negative {
                eq.push('-');
            }
        } else if long && i % 2 == 0 {
            let _ = write!(eq, "\\\\\n  &{op} ");
        } else {
            let _ = write!(eq, " {op} ");
        }
        eq.push_str(&coefficient);
        if !body.is_empty() {
            let sep = if matches!(style, WeightStyle::Numeric { .. }) {
                " \\cdot "
            } else {
                " "
            };
            eq.push_str(sep);
            eq.push_str(body);
        }
    }
    if long {
        eq.push_str("\n\\end{split}");
    }
    eq.push_str("\n\\end{equation}\n");
    if let WeightStyle::Symbolic = style {
        let _ = writeln!(
            eq,
            "\\begin{{tabular}}{{lr}}\nWeight & ${lhs}$ \\\\ \\hline"
        );
        for (sym, w, _) in &terms {
            let _ = writeln!(eq, "${sym}$ & ${}$ \\\\", latex_number(*w, 5));
        }
        eq.push_str("\\end{tabular}\n");
    }
    eq
}

/// The model as one line of plain text, `x(k) = b + w1 * (G1) + …`, weights in full
/// (shortest round-trip) precision and genes as infix expressions (`gp_core::text::to_infix`).
pub fn text(model: &impl Exportable) -> String {
    let ps = model.primitive_set();
    let mut s = format!("{}(k) = {}", model.output_symbol(), model.bias());
    for (g, w) in model.genes().iter().zip(model.weights()) {
        let body = gp_core::text::to_infix(g, &ps);
        let body = if needs_parens(g) {
            format!("({body})")
        } else {
            body
        };
        if w.is_sign_negative() {
            let _ = write!(s, " - {} * {body}", -w);
        } else {
            let _ = write!(s, " + {w} * {body}");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latex_numbers() {
        for (x, want) in [
            (1.9947, "1.9947"),
            (-0.9947, "-0.99470"),
            (-8.1689e-6, "-8.1689 \\times 10^{-6}"),
            (1.3829e-4, "1.3829 \\times 10^{-4}"),
            (1234.5, "1234.5"),
        ] {
            assert_eq!(latex_number(x, 5), want, "{x}");
        }
    }
}
