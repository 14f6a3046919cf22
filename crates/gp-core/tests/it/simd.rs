//! Every SIMD level the CPU supports gives the scalar path's bits: values, forward-mode
//! derivatives and reverse-mode gradients, for random trees over hostile data, any chunk
//! size, any row count and any alignment of the columns.

use gp_core::eval::{Evaluator, SimdLevel, Wrt, eval_row};
use gp_core::{Symbol, Tree};
use proptest::prelude::*;

use crate::support::{NVARS, any_set, nasty_f64, same_value, tree_over};

/// Doubles biased towards what breaks vector code: NaN, ±∞, ±0, subnormals, the largest
/// and smallest normals, values just around `LARGE` (where `aq` and `plog` switch formula)
/// and the exponential's clamp, and ordinary numbers.
fn hostile_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        8 => nasty_f64(),
        1 => prop::sample::select(vec![
            f64::MAX, -f64::MAX, f64::MIN_POSITIVE, -f64::MIN_POSITIVE, 5e-324, -5e-324,
            1e150, -1e150, 1.000_000_000_000_1e150, 1e154, 1e-160, 100.0, 100.5, 1e-4, -1e-2,
        ]),
    ]
}

/// `NVARS` columns of `rows + skip` hostile values.
fn data() -> impl Strategy<Value = (Vec<Vec<f64>>, usize)> {
    (1usize..300, 0usize..9).prop_flat_map(|(rows, skip)| {
        (
            prop::collection::vec(prop::collection::vec(hostile_f64(), rows + skip), NVARS),
            Just(skip),
        )
    })
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Every variable and every constant node of `tree`.
fn targets(tree: &Tree) -> Vec<Wrt> {
    let mut wrt: Vec<Wrt> = (0..NVARS as u16).map(Wrt::Var).collect();
    wrt.extend(
        tree.nodes()
            .iter()
            .enumerate()
            .filter(|(_, n)| matches!(n.symbol(), Symbol::Const(_)))
            .map(|(k, _)| Wrt::Const(k)),
    );
    wrt
}

/// Values, forward-mode derivatives and reverse-mode gradient (onto a non-zero start) of
/// `tree` at one level and chunk size.
fn everything(level: SimdLevel, chunk: usize, tree: &Tree, cols: &[&[f64]]) -> [Vec<u64>; 4] {
    let n = cols[0].len();
    let mut ev = Evaluator::with_chunk_size(chunk).with_simd_level(level);
    let mut out = vec![0.0; n];
    ev.eval_into(tree, cols, &mut out);
    let wrt = targets(tree);
    let (mut fout, mut dout) = (vec![0.0; n], vec![0.0; wrt.len() * n]);
    ev.eval_with_derivatives(tree, cols, &wrt, &mut fout, &mut dout);
    assert_eq!(
        bits(&fout),
        bits(&out),
        "{level}: the derivative pass's values"
    );
    let vars = [2u16, 0, 1, 0];
    let (mut gout, mut grad) = (vec![0.0; n], vec![0.25; vars.len() * n]);
    ev.eval_add_gradient(tree, cols, -1.5, &vars, &mut gout, &mut grad);
    [bits(&out), bits(&fout), bits(&dout), bits(&grad)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Each supported level, at a random chunk size and on columns that start at a random
    /// offset (so no vector load is aligned the same way twice), equals the scalar level bit
    /// for bit, and the scalar level's values equal the row-by-row reference.
    #[test]
    fn every_level_gives_the_scalar_bits(
        tree in any_set().prop_flat_map(tree_over),
        (cols, skip) in data(),
        chunk in prop_oneof![Just(1usize), 2usize..40, 100usize..520],
    ) {
        let views: Vec<&[f64]> = cols.iter().map(|c| &c[skip..]).collect();
        let want = everything(SimdLevel::Scalar, 1, &tree, &views);
        for (r, &got) in want[0].iter().enumerate() {
            let row: Vec<f64> = views.iter().map(|c| c[r]).collect();
            let reference = eval_row(&tree, &row);
            prop_assert!(same_value(f64::from_bits(got), reference), "row {}", r);
            prop_assert_eq!(got, reference.to_bits(), "row {}: NaN not canonical", r);
        }
        for level in SimdLevel::supported() {
            let got = everything(level, chunk, &tree, &views);
            for (part, name) in ["values", "derivative-pass values", "derivatives", "gradient"].iter().enumerate() {
                prop_assert!(got[part] == want[part], "{} differ at level {}, chunk {}", name, level, chunk);
            }
        }
    }
}

#[test]
fn levels_are_ordered_named_and_detected() {
    assert!(SimdLevel::ALL.windows(2).all(|w| w[0] < w[1]));
    for level in SimdLevel::ALL {
        assert_eq!(SimdLevel::from_name(level.name()), Some(level));
        assert_eq!(level.to_string(), level.name());
    }
    let supported = SimdLevel::supported();
    assert_eq!(supported.last(), Some(&SimdLevel::detect()));
    assert!(supported.contains(&SimdLevel::Baseline));
    // `Evaluator::new` takes its level from the environment (unset in CI: the detected one).
    assert_eq!(Evaluator::new().simd_level(), SimdLevel::from_env());
    if std::env::var_os(gp_core::eval::SIMD_ENV).is_none() {
        assert_eq!(SimdLevel::from_env(), SimdLevel::detect());
    }
}

#[test]
fn an_unsupported_level_is_refused() {
    let Some(&missing) = SimdLevel::ALL.iter().find(|l| !l.is_supported()) else {
        return; // this CPU has them all
    };
    let refused = std::panic::catch_unwind(|| Evaluator::new().with_simd_level(missing));
    assert!(
        refused.is_err(),
        "{missing} was accepted on a CPU without it"
    );
}

/// Long runs of hand-picked edge values through every function, at every level: the rows
/// where vector code is most likely to differ (NaN signs, infinities, the `LARGE` switch,
/// subnormals) in every lane position.
#[test]
fn edge_values_through_every_function_at_every_level() {
    let edges = [
        0.0,
        -0.0,
        1.0,
        -1.0,
        f64::NAN,
        -f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::MAX,
        -f64::MAX,
        f64::MIN_POSITIVE,
        5e-324,
        -5e-324,
        1e150,
        1.000_000_000_000_1e150,
        -1e300,
        1e-160,
        100.0,
        100.000_000_000_01,
        -745.2,
        709.8,
        0.01,
    ];
    // Every (a, b) pair, so each pair lands in several lane positions across levels.
    let a: Vec<f64> = edges
        .iter()
        .flat_map(|&x| edges.iter().map(move |_| x))
        .collect();
    let b: Vec<f64> = edges.iter().cycle().take(a.len()).copied().collect();
    let cols: [&[f64]; 2] = [&a, &b];
    for f in Symbol::FUNCTIONS {
        let post: Vec<Symbol> = if f.arity() == 2 {
            vec![Symbol::Var(0), Symbol::Var(1), f]
        } else {
            vec![Symbol::Var(0), f]
        };
        let tree = Tree::from_postfix(&post).unwrap();
        let want = everything_two(SimdLevel::Scalar, &tree, &cols);
        for level in SimdLevel::supported() {
            assert!(
                everything_two(level, &tree, &cols) == want,
                "{f:?} differs at {level}"
            );
        }
    }
}

/// Values and derivatives by both variables of a tree over two columns.
fn everything_two(level: SimdLevel, tree: &Tree, cols: &[&[f64]]) -> [Vec<u64>; 3] {
    let n = cols[0].len();
    let mut ev = Evaluator::new().with_simd_level(level);
    let mut out = vec![0.0; n];
    ev.eval_into(tree, cols, &mut out);
    let (mut fout, mut dout) = (vec![0.0; n], vec![0.0; 2 * n]);
    ev.eval_with_derivatives(
        tree,
        cols,
        &[Wrt::Var(0), Wrt::Var(1)],
        &mut fout,
        &mut dout,
    );
    let (mut gout, mut grad) = (vec![0.0; n], vec![0.0; 2 * n]);
    ev.eval_add_gradient(tree, cols, 1.0, &[0, 1], &mut gout, &mut grad);
    [bits(&out), bits(&dout), bits(&grad)]
}
