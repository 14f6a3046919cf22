//! Every SIMD level this CPU supports gives the bits of the documented order
//! (`reference.rs`), whatever the width, the row count, the data (NaN, ±∞, huge, tiny and
//! zero columns included) and the chunks the rows arrive in.

use linalg::{SimdLevel, Triangle, with_simd_level};
use proptest::prelude::*;

use crate::reference;

/// Bits with every NaN the same: NaN payloads are not part of any result.
fn bits(v: &[f64]) -> Vec<u64> {
    v.iter()
        .map(|x| if x.is_nan() { u64::MAX } else { x.to_bits() })
        .collect()
}

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        20 => -10.0f64..10.0,
        2 => prop::sample::select(vec![0.0, -0.0, 1.0, 1e-200, -1e-200, 1e200, 5e-324, 1e154]),
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX]),
    ]
}

/// `w` columns of `m` rows; some columns all zero, some scaled far up or down.
fn columns() -> impl Strategy<Value = Vec<Vec<f64>>> {
    (1usize..12, 0usize..700).prop_flat_map(|(w, m)| {
        prop::collection::vec(
            (
                prop::collection::vec(value(), m),
                prop::sample::select(vec![1.0, 1.0, 1.0, 0.0, 1e-160, 1e150]),
            )
                .prop_map(|(c, k)| c.into_iter().map(|v| v * k).collect::<Vec<f64>>()),
            w,
        )
    })
}

fn refs(c: &[Vec<f64>]) -> Vec<&[f64]> {
    c.iter().map(Vec::as_slice).collect()
}

/// The triangle of `columns` at `level`, rows pushed in chunks cut at `cuts`.
fn at_level(level: SimdLevel, columns: &[Vec<f64>], cuts: &[usize]) -> Vec<f64> {
    let m = columns[0].len();
    let mut t = with_simd_level(level, || Triangle::new(columns.len()));
    assert_eq!(t.simd_level(), level);
    let mut bounds: Vec<usize> = cuts.iter().map(|c| c % (m + 1)).collect();
    bounds.push(0);
    bounds.push(m);
    bounds.sort_unstable();
    for w in bounds.windows(2) {
        let part: Vec<&[f64]> = columns.iter().map(|c| &c[w[0]..w[1]]).collect();
        t.push_rows(&part);
    }
    t.finish().to_vec()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn every_level_gives_the_reference_bits(columns in columns(), cuts in prop::collection::vec(any::<usize>(), 0..5)) {
        let want = bits(&reference::triangle(&columns));
        for level in SimdLevel::supported() {
            let got = bits(&at_level(level, &columns, &cuts));
            prop_assert_eq!(&got, &want, "{}", level);
        }
    }

    #[test]
    fn merges_give_the_reference_bits(a in columns(), split in any::<prop::sample::Index>()) {
        let m = a[0].len();
        let at = split.index(m + 1);
        let top: Vec<Vec<f64>> = a.iter().map(|c| c[..at].to_vec()).collect();
        let bottom: Vec<Vec<f64>> = a.iter().map(|c| c[at..].to_vec()).collect();
        let want = bits(&reference::merged(&top, &bottom));
        for level in SimdLevel::supported() {
            let (mut x, mut y) = with_simd_level(level, || (Triangle::new(a.len()), Triangle::new(a.len())));
            x.push_rows(&refs(&top));
            y.push_rows(&refs(&bottom));
            x.merge(&mut y);
            prop_assert_eq!(x.rows(), m);
            prop_assert_eq!(&bits(x.finish()), &want, "{}", level);
        }
    }

    #[test]
    fn dot_gives_the_reference_bits(v in prop::collection::vec((value(), value()), 0..100)) {
        let (a, b): (Vec<f64>, Vec<f64>) = v.into_iter().unzip();
        prop_assert_eq!(bits(&[linalg::dot(&a, &b)]), bits(&[reference::dot(&a, &b)]));
    }
}

/// The finiteness flags see every value pushed, and clearing forgets them.
#[test]
fn finiteness_is_tracked_per_column() {
    let mut t = Triangle::new(3);
    let a = vec![1.0; 300];
    let mut b = a.clone();
    b[257] = f64::INFINITY;
    let mut c = a.clone();
    c[3] = f64::NAN;
    t.push_rows(&[&a[..200], &b[..200], &c[..200]]);
    assert!(t.column_finite(0) && t.column_finite(1) && !t.column_finite(2));
    t.push_rows(&[&a[200..], &b[200..], &c[200..]]);
    assert!(t.column_finite(0) && !t.column_finite(1));
    t.clear();
    assert!((0..3).all(|j| t.column_finite(j)) && t.rows() == 0);
    assert!(t.finish().iter().all(|v| v.to_bits() == 0));
}
