//! The batched evaluator against the recursive reference, chunking and alignment invariance,
//! and forward-mode derivatives against central finite differences.

use gp_core::eval::{DEFAULT_CHUNK, Evaluator, Wrt, eval_row, evaluate};
use gp_core::init::ptc2;
use gp_core::rng::stream;
use gp_core::{Symbol, Tree};
use proptest::prelude::*;

use crate::support::{any_tree, columns, full_set, nasty_f64, same_value, views};

fn t(s: &[Symbol]) -> Tree {
    Tree::from_postfix(s).unwrap()
}

fn run(ev: &mut Evaluator, tree: &Tree, cols: &[Vec<f64>]) -> Vec<f64> {
    let n = cols[0].len();
    let mut out = vec![f64::NAN; n];
    ev.eval_into(tree, &views(cols), &mut out);
    out
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Chunked evaluation equals the naive recursive evaluator row by row (same bits, or both
    /// NaN), for NaN/∞/subnormal inputs too, and is bitwise the same for every chunk size.
    #[test]
    fn chunked_equals_row_reference(tree in any_tree(), cols in columns(1..400, nasty_f64())) {
        let reference = run(&mut Evaluator::new(), &tree, &cols);
        for (r, &got) in reference.iter().enumerate() {
            let row: Vec<f64> = cols.iter().map(|c| c[r]).collect();
            let want = eval_row(&tree, &row);
            prop_assert!(same_value(got, want), "row {r}: batched {got:e}, reference {want:e}");
        }
        for chunk in [1, 3, 64, 100, 256] {
            let other = run(&mut Evaluator::with_chunk_size(chunk), &tree, &cols);
            prop_assert_eq!(bits(&other), bits(&reference), "chunk size {}", chunk);
        }
        prop_assert_eq!(bits(&evaluate(&tree, &views(&cols))), bits(&reference));
    }

    /// Starting the data at any row (so chunk boundaries fall elsewhere) changes no bit.
    #[test]
    fn any_chunk_alignment_gives_identical_bits(
        tree in any_tree(),
        cols in columns(1..600, nasty_f64()),
        offset in 0usize..300,
    ) {
        let full = run(&mut Evaluator::new(), &tree, &cols);
        let offset = offset % cols[0].len();
        let shifted: Vec<Vec<f64>> = cols.iter().map(|c| c[offset..].to_vec()).collect();
        let part = run(&mut Evaluator::new(), &tree, &shifted);
        prop_assert_eq!(bits(&part), bits(&full[offset..]));
    }

    /// One evaluator reused across different trees gives what fresh ones give.
    #[test]
    fn reused_evaluator_matches_fresh(a in any_tree(), b in any_tree(), cols in columns(1..300, nasty_f64())) {
        let mut ev = Evaluator::with_chunk_size(64);
        let first = run(&mut ev, &a, &cols);
        let second = run(&mut ev, &b, &cols);
        let again = run(&mut ev, &a, &cols);
        prop_assert_eq!(bits(&first), bits(&again));
        prop_assert_eq!(bits(&second), bits(&run(&mut Evaluator::new(), &b, &cols)));
    }

    /// The derivative pass computes exactly the same values as the value pass.
    #[test]
    fn derivative_pass_values_are_bitwise_the_value_pass(
        tree in any_tree(),
        cols in columns(1..300, nasty_f64()),
        chunk in 1usize..200,
    ) {
        let want = run(&mut Evaluator::new(), &tree, &cols);
        let wrt = all_targets(&tree);
        let n = cols[0].len();
        let (mut out, mut dout) = (vec![0.0; n], vec![0.0; wrt.len() * n]);
        Evaluator::with_chunk_size(chunk).eval_with_derivatives(&tree, &views(&cols), &wrt, &mut out, &mut dout);
        prop_assert_eq!(bits(&out), bits(&want));
        // And the derivatives themselves do not depend on the chunk size.
        let (mut out2, mut dout2) = (vec![0.0; n], vec![0.0; wrt.len() * n]);
        Evaluator::new().eval_with_derivatives(&tree, &views(&cols), &wrt, &mut out2, &mut dout2);
        prop_assert_eq!(bits(&dout), bits(&dout2));
    }

    /// Forward-mode derivatives match central finite differences wherever the function is
    /// smooth and well conditioned at the finite-difference scale.
    #[test]
    fn derivatives_match_central_differences(
        tree in any_tree(),
        cols in columns(1..12, -2.0f64..2.0),
    ) {
        let stats = check_derivatives(&tree, &cols);
        prop_assert!(stats.mismatches.is_empty(), "{:?}", stats.mismatches);
    }
}

/// Every variable of the set and every constant node of `tree`.
fn all_targets(tree: &Tree) -> Vec<Wrt> {
    let mut wrt: Vec<Wrt> = (0..3).map(Wrt::Var).collect();
    wrt.extend(
        tree.nodes()
            .iter()
            .enumerate()
            .filter(|(_, n)| matches!(n.symbol(), Symbol::Const(_)))
            .map(|(k, _)| Wrt::Const(k)),
    );
    wrt
}

#[derive(Default)]
struct FdStats {
    checked: usize,
    skipped: usize,
    mismatches: Vec<String>,
}

/// Compares every derivative the pass computes with central differences of `eval_row`,
/// skipping points where two step sizes disagree (a kink or bad conditioning nearby).
fn check_derivatives(tree: &Tree, cols: &[Vec<f64>]) -> FdStats {
    let wrt = all_targets(tree);
    let n = cols[0].len();
    let (mut out, mut dout) = (vec![0.0; n], vec![0.0; wrt.len() * n]);
    Evaluator::new().eval_with_derivatives(tree, &views(cols), &wrt, &mut out, &mut dout);
    let mut stats = FdStats::default();
    for r in 0..n {
        let row: Vec<f64> = cols.iter().map(|c| c[r]).collect();
        // Huge intermediate values (e.g. a clamped exp) absorb small changes elsewhere, so
        // finite differences cannot see derivatives there: only well-scaled rows are checked.
        let largest = (0..tree.len())
            .map(|i| eval_row(&tree.extract(i), &row).abs())
            .fold(0.0, f64::max);
        if largest.is_nan() || largest >= 1e6 {
            stats.skipped += wrt.len();
            continue;
        }
        for (j, w) in wrt.iter().enumerate() {
            let d = dout[j * n + r];
            let f = |delta: f64| match *w {
                Wrt::Var(v) => {
                    let mut row = row.clone();
                    row[usize::from(v)] += delta;
                    eval_row(tree, &row)
                }
                Wrt::Const(k) => {
                    let Symbol::Const(c) = tree.nodes()[k].symbol() else {
                        unreachable!()
                    };
                    eval_row(&tree.with_symbol(k, Symbol::Const(c + delta)), &row)
                }
            };
            let x = match *w {
                Wrt::Var(v) => row[usize::from(v)],
                Wrt::Const(k) => match tree.nodes()[k].symbol() {
                    Symbol::Const(c) => c,
                    _ => unreachable!(),
                },
            };
            let h = 1e-6 * x.abs().max(1.0);
            let fd = |h: f64| (f(h) - f(-h)) / (2.0 * h);
            let (fd1, fd2) = (fd(h), fd(4.0 * h));
            let scale = d.abs().max(fd1.abs()).max(1.0);
            let smooth = out[r].is_finite()
                && out[r].abs() < 1e8
                && fd1.is_finite()
                && (fd1 - fd2).abs() <= 1e-5 * scale;
            if !smooth {
                stats.skipped += 1;
                continue;
            }
            stats.checked += 1;
            if (d - fd1).abs() > 1e-4 * scale {
                stats
                    .mismatches
                    .push(format!("row {r} wrt {w:?}: forward {d:e}, central {fd1:e}"));
            }
        }
    }
    stats
}

/// Over many random trees, nearly every point is smooth enough to check (so the filter in
/// `check_derivatives` does not hide a broken derivative), and all checked ones agree.
#[test]
fn finite_difference_filter_rarely_skips() {
    let ps = full_set();
    let mut total = FdStats::default();
    for seed in 0..200 {
        let mut rng = stream(seed, &[]);
        let tree = ptc2(&mut rng, &ps, 5 + (seed as usize % 40), 7);
        let cols: Vec<Vec<f64>> = (0..3)
            .map(|v| {
                (0..4)
                    .map(|r| ((seed * 7 + v * 3 + r) as f64 * 0.77).sin() * 2.0)
                    .collect()
            })
            .collect();
        let s = check_derivatives(&tree, &cols);
        total.checked += s.checked;
        total.skipped += s.skipped;
        total.mismatches.extend(s.mismatches);
    }
    assert!(total.mismatches.is_empty(), "{:?}", total.mismatches);
    assert!(
        total.skipped * 20 < total.checked,
        "skipped {} of {} points",
        total.skipped,
        total.skipped + total.checked
    );
}

/// Data-driven: the derivative of each function of one variable at one point, by hand.
#[test]
fn derivative_of_each_function_by_hand() {
    use Symbol::*;
    let check = |f: Symbol, x: f64, want: f64| {
        let tree = t(&[Var(0), f]);
        let (mut out, mut dout) = ([0.0], [0.0]);
        Evaluator::new().eval_with_derivatives(&tree, &[&[x]], &[Wrt::Var(0)], &mut out, &mut dout);
        approx::assert_relative_eq!(dout[0], want, max_relative = 1e-12, epsilon = 1e-300);
    };
    check(Neg, 1.5, -1.0);
    check(Square, 1.5, 3.0);
    check(Sqrt, 4.0, 0.25);
    check(Sqrt, -4.0, -0.25);
    check(Sqrt, 0.0, 0.0); // the documented choice at the kink
    check(Sin, 0.3, 0.3f64.cos());
    check(Cos, 0.3, -(0.3f64.sin()));
    check(Tanh, 0.3, 1.0 - 0.3f64.tanh().powi(2));
    check(Exp, 0.3, 0.3f64.exp());
    check(Exp, 100.0, 100f64.exp()); // left derivative at the clamp
    check(Exp, 100.5, 0.0); // flat beyond it
    check(Log, 0.5, 0.5 / (0.25 + 1e-4));
    check(Log, 1e200, 1e-200);
    // Binary functions, by both arguments: f(x0, x1) at (3, 2).
    let check2 = |f: Symbol, da: f64, db: f64| {
        let tree = t(&[Var(0), Var(1), f]);
        let (mut out, mut dout) = ([0.0], [0.0; 2]);
        Evaluator::new().eval_with_derivatives(
            &tree,
            &[&[3.0], &[2.0]],
            &[Wrt::Var(0), Wrt::Var(1)],
            &mut out,
            &mut dout,
        );
        approx::assert_relative_eq!(dout[0], da, max_relative = 1e-12);
        approx::assert_relative_eq!(dout[1], db, max_relative = 1e-12);
    };
    check2(Add, 1.0, 1.0);
    check2(Sub, 1.0, -1.0);
    check2(Mul, 2.0, 3.0);
    let s = (4.0f64 + 1e-4).sqrt();
    check2(Aq, 1.0 / s, -3.0 * 2.0 / (s * s * s));
}

#[test]
fn repeated_variable_and_constant_targets() {
    use Symbol::*;
    // c0 · x0 · x0 + c3, at x0 = 3: ∂/∂x0 = 2 c0 x0, ∂/∂c0 = x0², ∂/∂c3 = 1, ∂/∂x1 = 0.
    let tree = t(&[Const(1.5), Var(0), Mul, Var(0), Mul, Const(-2.0), Add]);
    let wrt = [Wrt::Var(0), Wrt::Const(0), Wrt::Const(5), Wrt::Var(1)];
    let (mut out, mut dout) = ([0.0], [f64::NAN; 4]);
    Evaluator::new().eval_with_derivatives(&tree, &[&[3.0], &[7.0]], &wrt, &mut out, &mut dout);
    assert_eq!(out[0].to_bits(), 11.5f64.to_bits());
    let want = [9.0f64, 9.0, 1.0, 0.0];
    for (g, w) in dout.iter().zip(want) {
        assert_eq!(g.to_bits(), w.to_bits());
    }
}

#[test]
fn structurally_zero_tangents_add_no_term() {
    use Symbol::*;
    // ∂(x0·x1)/∂x0 = x1 = 2 even when x0 = ∞: the (∂/∂x1)·0 term must not give ∞·0 = NaN.
    let tree = t(&[Var(0), Var(1), Mul]);
    let (mut out, mut dout) = ([0.0], [0.0]);
    Evaluator::new().eval_with_derivatives(
        &tree,
        &[&[f64::INFINITY], &[2.0]],
        &[Wrt::Var(0)],
        &mut out,
        &mut dout,
    );
    assert_eq!(dout[0].to_bits(), 2.0f64.to_bits());
}

#[test]
fn lone_terminals_and_empty_data() {
    use Symbol::*;
    let cols = [vec![1.0, 2.0, 3.0]];
    assert_eq!(
        bits(&run(&mut Evaluator::new(), &Tree::leaf(Var(0)), &cols)),
        bits(&cols[0])
    );
    assert_eq!(
        bits(&run(&mut Evaluator::new(), &Tree::leaf(Const(4.0)), &cols)),
        bits(&[4.0; 3])
    );
    let (mut out, mut dout) = ([0.0; 3], [0.0; 6]);
    Evaluator::new().eval_with_derivatives(
        &Tree::leaf(Var(0)),
        &views(&cols),
        &[Wrt::Var(0), Wrt::Var(1)],
        &mut out,
        &mut dout,
    );
    assert_eq!(bits(&out), bits(&cols[0]));
    assert_eq!(bits(&dout), bits(&[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]));
    // No rows: nothing to do, nothing to panic about.
    let tree = t(&[Var(0), Var(0), Aq]);
    let mut none: [f64; 0] = [];
    Evaluator::new().eval_into(&tree, &[&[]], &mut none);
    assert!(evaluate(&tree, &[&[]]).is_empty());
}

#[test]
fn default_chunk_is_within_the_l1_range() {
    assert!((64..=256).contains(&DEFAULT_CHUNK));
    assert_eq!(Evaluator::default().chunk_size(), DEFAULT_CHUNK);
}

#[test]
#[should_panic(expected = "column 1 has 2 rows but the output has 3")]
fn mismatched_column_length_panics() {
    let tree = t(&[Symbol::Var(0), Symbol::Var(1), Symbol::Add]);
    Evaluator::new().eval_into(&tree, &[&[1.0, 2.0, 3.0], &[1.0, 2.0]], &mut [0.0; 3]);
}

#[test]
#[should_panic(expected = "tree uses variable 2 but only 2 columns were given")]
fn missing_variable_column_panics() {
    let tree = t(&[Symbol::Var(0), Symbol::Var(2), Symbol::Add]);
    Evaluator::new().eval_into(&tree, &[&[1.0], &[1.0]], &mut [0.0]);
}

#[test]
#[should_panic(expected = "does not name a constant node")]
fn derivative_by_a_non_constant_node_panics() {
    let tree = t(&[Symbol::Var(0), Symbol::Const(1.0), Symbol::Add]);
    Evaluator::new().eval_with_derivatives(
        &tree,
        &[&[1.0]],
        &[Wrt::Const(0)],
        &mut [0.0],
        &mut [0.0],
    );
}

#[test]
#[should_panic(expected = "dout has 1 entries, expected 2 targets")]
fn wrong_dout_length_panics() {
    let tree = t(&[Symbol::Var(0), Symbol::Const(1.0), Symbol::Add]);
    Evaluator::new().eval_with_derivatives(
        &tree,
        &[&[1.0]],
        &[Wrt::Var(0), Wrt::Const(1)],
        &mut [0.0],
        &mut [0.0],
    );
}

#[test]
fn evaluator_is_send_and_clone() {
    fn check<T: Send + Clone + Default>() {}
    check::<Evaluator>();
}
