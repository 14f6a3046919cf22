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
    ev.eval_add_gradient(&deep, &cols, 1.0, &[0, 1], &mut out, &mut dout);
    let ptrs = |ev: &Evaluator| {
        (
            ev.scratch.as_ptr(),
            ev.dscratch.as_ptr(),
            ev.program.as_ptr(),
            ev.dprogram.as_ptr(),
            ev.live.as_ptr(),
            ev.adjoint.forward.as_ptr(),
            ev.adjoint.backward.as_ptr(),
            ev.adjoint.adj.as_ptr(),
        )
    };
    let before = ptrs(&ev);
    for tree in [&shallow, &deep, &shallow] {
        ev.eval_into(tree, &cols, &mut out);
        ev.eval_with_derivatives(tree, &cols, &wrt, &mut out, &mut dout);
        ev.eval_add_gradient(tree, &cols, 0.5, &[1, 0], &mut out, &mut dout);
    }
    let after = ptrs(&ev);
    assert_eq!(before, after, "a buffer was reallocated after warm-up");
}

/// A random tree over `x0..x2` with every function and constants in [-3, 3).
fn random_tree(seed: u64) -> Tree {
    use crate::primitives::{ConstantSpec, PrimitiveSet};
    let ps = PrimitiveSet::new(["x0", "x1", "x2"])
        .with_functions(&Symbol::FUNCTIONS)
        .with_constants(ConstantSpec {
            weight: 1.0,
            low: -3.0,
            high: 3.0,
        });
    let mut rng = crate::rng::stream(seed, &[1]);
    crate::init::ptc2(&mut rng, &ps, 1 + (seed % 40) as usize, 8)
}

fn data(seed: u64, n: usize, nasty: bool) -> Vec<Vec<f64>> {
    use rand::RngExt;
    let mut rng = crate::rng::stream(seed, &[2]);
    (0..3)
        .map(|_| {
            (0..n)
                .map(|_| match rng.random_range(0..12) {
                    0 if nasty => f64::NAN,
                    1 if nasty => f64::INFINITY,
                    2 if nasty => 0.0,
                    3 if nasty => 1e300,
                    _ => rng.random_range(-2.0..2.0),
                })
                .collect()
        })
        .collect()
}

fn views(cols: &[Vec<f64>]) -> Vec<&[f64]> {
    cols.iter().map(Vec::as_slice).collect()
}

/// `(out, grad)` of `eval_add_gradient` starting from `grad = init`.
fn adjoint(
    ev: &mut Evaluator,
    tree: &Tree,
    cols: &[Vec<f64>],
    seed: f64,
    vars: &[u16],
    init: f64,
) -> (Vec<f64>, Vec<f64>) {
    let n = cols[0].len();
    let (mut out, mut grad) = (vec![0.0; n], vec![init; n * vars.len()]);
    ev.eval_add_gradient(tree, &views(cols), seed, vars, &mut out, &mut grad);
    (out, grad)
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 256, ..Default::default() })]

    /// The reverse sweep's gradient equals the forward mode's (added to what was there,
    /// times the seed) on smooth data; its values are bitwise `eval_into`'s.
    #[test]
    fn adjoint_matches_forward_mode(seed in 0u64..1_000_000, n in 1usize..300, w in -2.0f64..2.0) {
        let tree = random_tree(seed);
        let cols = data(seed, n, false);
        let vars = [2u16, 0, 1];
        let (out, grad) = adjoint(&mut Evaluator::with_chunk_size(64), &tree, &cols, w, &vars, 0.5);
        let mut want = vec![0.0; n];
        Evaluator::new().eval_into(&tree, &views(&cols), &mut want);
        proptest::prop_assert!(out.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()));
        let wrt: Vec<Wrt> = vars.iter().map(|&v| Wrt::Var(v)).collect();
        let (mut fout, mut d) = (vec![0.0; n], vec![0.0; n * 3]);
        Evaluator::new().eval_with_derivatives(&tree, &views(&cols), &wrt, &mut fout, &mut d);
        for (i, (&g, &dv)) in grad.iter().zip(&d).enumerate() {
            let expect = 0.5 + w * dv;
            let tol = 1e-9 * (1.0 + expect.abs() + (w * dv).abs());
            proptest::prop_assert!(
                (g.is_nan() && expect.is_nan()) || g.to_bits() == expect.to_bits() || (g - expect).abs() <= tol,
                "entry {}: reverse {} vs forward {}", i, g, expect
            );
        }
    }

    /// With NaN, ∞ and huge inputs: the values are still `eval_into`'s, every NaN is
    /// canonical, and no bit depends on the chunk size or the chunk alignment.
    #[test]
    fn adjoint_is_chunk_independent_on_nasty_data(seed in 0u64..1_000_000, n in 1usize..300, skip in 0usize..50) {
        let tree = random_tree(seed);
        let cols = data(seed, n + skip, true);
        let vars = [0u16, 1, 2, 1];
        let (out, grad) = adjoint(&mut Evaluator::new(), &tree, &cols, 1.5, &vars, 0.0);
        let mut want = vec![0.0; n + skip];
        Evaluator::new().eval_into(&tree, &views(&cols), &mut want);
        proptest::prop_assert!(out.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()));
        proptest::prop_assert!(grad.iter().filter(|g| g.is_nan()).all(|g| g.to_bits() == f64::NAN.to_bits()));
        for chunk in [1, 7, 100] {
            let (o2, g2) = adjoint(&mut Evaluator::with_chunk_size(chunk), &tree, &cols, 1.5, &vars, 0.0);
            proptest::prop_assert!(o2.iter().zip(&out).all(|(a, b)| a.to_bits() == b.to_bits()));
            proptest::prop_assert!(g2.iter().zip(&grad).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
        let shifted: Vec<Vec<f64>> = cols.iter().map(|c| c[skip..].to_vec()).collect();
        let (_, g3) = adjoint(&mut Evaluator::new(), &tree, &shifted, 1.5, &vars, 0.0);
        for j in 0..vars.len() {
            let full = &grad[j * (n + skip) + skip..(j + 1) * (n + skip)];
            let part = &g3[j * n..(j + 1) * n];
            proptest::prop_assert!(full.iter().zip(part).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }
}

/// Data-driven: `check(postfix, x0, x1, seed, ∂/∂x0, ∂/∂x1)` at one row.
#[test]
fn adjoint_by_hand() {
    let check = |s: &[Symbol], x: [f64; 2], seed: f64, want: [f64; 2]| {
        let tree = t(s);
        let cols = [vec![x[0]], vec![x[1]]];
        let (mut out, mut grad) = ([0.0], [0.0; 2]);
        let views: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        Evaluator::new().eval_add_gradient(&tree, &views, seed, &[0, 1], &mut out, &mut grad);
        for j in 0..2 {
            approx::assert_relative_eq!(grad[j], want[j], max_relative = 1e-12, epsilon = 1e-300);
        }
    };
    // Linear steps: no partial loops, just factors.
    check(
        &[Var(0), Const(3.0), Var(1), Mul, Add],
        [1.0, 2.0],
        2.0,
        [2.0, 6.0],
    );
    check(&[Var(0), Var(1), Sub, Neg], [1.0, 2.0], 1.0, [-1.0, 1.0]);
    let s2 = (4.0f64 + 1e-4).sqrt();
    check(&[Var(0), Const(2.0), Aq], [5.0, 0.0], 1.0, [1.0 / s2, 0.0]);
    // Products and quotients of variables.
    check(
        &[Var(0), Var(1), Mul, Var(0), Mul],
        [3.0, 2.0],
        1.0,
        [12.0, 9.0],
    );
    check(
        &[Var(0), Var(1), Aq],
        [3.0, 2.0],
        1.0,
        [1.0 / s2, -3.0 * 2.0 / (s2 * s2 * s2)],
    );
    // Chains through unary functions: d sin(x0²)/dx0 = cos(x0²)·2x0.
    check(
        &[Var(0), Square, Sin],
        [0.7, 0.0],
        1.0,
        [0.49f64.cos() * 1.4, 0.0],
    );
    check(&[Var(0), Sqrt], [0.0, 0.0], 1.0, [0.0, 0.0]); // the kink
    check(
        &[Var(0), Exp, Var(1), Tanh, Mul],
        [0.3, 0.2],
        1.0,
        [
            0.3f64.exp() * 0.2f64.tanh(),
            0.3f64.exp() * (1.0 - 0.2f64.tanh().powi(2)),
        ],
    );
    check(
        &[Var(1), Log, Var(0), Cos, Add],
        [0.3, 0.5],
        -1.0,
        [0.3f64.sin(), -0.5 / (0.25 + 1e-4)],
    );
    // Lone terminals and constants.
    check(&[Var(1)], [9.0, 9.0], 4.0, [0.0, 4.0]);
    check(&[Const(2.0)], [9.0, 9.0], 4.0, [0.0, 0.0]);
    check(
        &[Const(2.0), Var(0), Mul, Const(1.0), Add, Sin],
        [0.25, 0.0],
        1.0,
        [2.0 * 1.5f64.cos(), 0.0],
    );
}

#[test]
fn adjoint_structural_zeros_repeated_targets_and_no_rows() {
    // ∂(x0·x1)/∂x0 = x1 = 2 at x0 = ∞, whatever happens to x1's partial.
    let tree = t(&[Var(0), Var(1), Mul]);
    let (mut out, mut grad) = ([0.0], [0.0]);
    Evaluator::new().eval_add_gradient(
        &tree,
        &[&[f64::INFINITY], &[2.0]],
        1.0,
        &[0],
        &mut out,
        &mut grad,
    );
    assert_eq!(grad[0].to_bits(), 2.0f64.to_bits());
    // A variable asked for twice gets both columns; one the tree lacks gets nothing.
    let (mut out, mut grad) = ([0.0], [1.0, 1.0, 1.0]);
    Evaluator::new().eval_add_gradient(
        &tree,
        &[&[3.0], &[2.0], &[5.0]],
        1.0,
        &[1, 2, 1],
        &mut out,
        &mut grad,
    );
    assert_eq!(grad.map(f64::to_bits), [4.0, 1.0, 4.0].map(f64::to_bits));
    let mut none: [f64; 0] = [];
    Evaluator::new().eval_add_gradient(&tree, &[&[], &[]], 1.0, &[0], &mut [], &mut none);
}

#[test]
#[should_panic(expected = "grad has 1 entries, expected 2 variables")]
fn adjoint_wrong_grad_length_panics() {
    let tree = t(&[Var(0), Var(1), Mul]);
    Evaluator::new().eval_add_gradient(
        &tree,
        &[&[1.0], &[1.0]],
        1.0,
        &[0, 1],
        &mut [0.0],
        &mut [0.0],
    );
}

#[test]
fn the_reference_evaluates_deep_trees() {
    // x - (x - (x - …)), 100,000 deep: alternately 0 and x.
    let mut post = vec![Symbol::Var(0); 100_001];
    post.extend(std::iter::repeat_n(Symbol::Sub, 100_000));
    let t = Tree::from_postfix(&post).unwrap();
    assert_eq!(eval_row(&t, &[2.5]).to_bits(), 2.5f64.to_bits());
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
