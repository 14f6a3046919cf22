//! Tests of printing and parsing: data-driven checks of both directions, error messages,
//! limits, and trees too large to print recursively.

use super::print::{is_scientific, latex_scientific, latex_uses_scientific};
use super::*;
use crate::primitives::PrimitiveSet;
use crate::tree::Symbol::*;
use crate::tree::{Symbol, Tree};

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
