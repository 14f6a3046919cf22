//! Pareto dominance between minimised objective vectors.
//!
//! `a` dominates `b` (Deb et al. 2002, §II) when `a` is no worse than `b` in every objective
//! and strictly better in at least one. Equal vectors (duplicates) do not dominate each other.
//!
//! **Non-finite values.** Infinities are ordinary extended reals (`-inf` is the best possible
//! value, `+inf` the worst). A vector holding a NaN in any objective ranks *behind every NaN-free
//! vector*: every NaN-free vector dominates it, and it dominates nothing. Among themselves NaN
//! vectors are mutually non-dominated, so they all end up in one last front. This relation is
//! still a strict partial order (irreflexive and transitive), so every algorithm of this crate
//! stays exact with NaN present, and none of them panics on NaN.

use crate::error::ParetoError;

/// The outcome of comparing two objective vectors under Pareto dominance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dominance {
    /// The first vector dominates the second.
    Dominates,
    /// The second vector dominates the first.
    DominatedBy,
    /// Neither dominates, and they are equal in every objective.
    Equal,
    /// Neither dominates, and they differ (each is better somewhere), or both hold a NaN.
    Incomparable,
}

/// Whether the vector holds a NaN in some objective.
#[inline]
pub fn has_nan(v: &[f64]) -> bool {
    v.iter().any(|x| x.is_nan())
}

/// Whether `a` Pareto-dominates `b` (objectives minimised; see the module docs for NaN).
///
/// # Panics
/// If `a` and `b` have different lengths.
///
/// # Examples
/// ```
/// use pareto::dominates;
/// assert!(dominates(&[1.0, 2.0], &[1.0, 3.0]));
/// assert!(!dominates(&[1.0, 2.0], &[1.0, 2.0])); // duplicates do not dominate
/// assert!(!dominates(&[1.0, 4.0], &[2.0, 3.0])); // incomparable
/// assert!(dominates(&[1e9, 1e9], &[0.0, f64::NAN])); // NaN ranks behind every NaN-free vector
/// ```
#[inline]
#[track_caller]
pub fn dominates(a: &[f64], b: &[f64]) -> bool {
    dominance(a, b) == Dominance::Dominates
}

/// Compares `a` with `b` under Pareto dominance in one pass.
///
/// # Panics
/// If `a` and `b` have different lengths.
///
/// # Examples
/// ```
/// use pareto::{Dominance, dominance};
/// assert_eq!(dominance(&[2.0, 3.0], &[1.0, 3.0]), Dominance::DominatedBy);
/// assert_eq!(dominance(&[1.0, 4.0], &[2.0, 3.0]), Dominance::Incomparable);
/// assert_eq!(dominance(&[0.0, 1.0], &[-0.0, 1.0]), Dominance::Equal);
/// ```
#[track_caller]
pub fn dominance(a: &[f64], b: &[f64]) -> Dominance {
    assert_eq!(
        a.len(),
        b.len(),
        "dominance: objective vectors have different lengths ({} and {})",
        a.len(),
        b.len()
    );
    match (has_nan(a), has_nan(b)) {
        (true, true) => Dominance::Incomparable,
        (true, false) => Dominance::DominatedBy,
        (false, true) => Dominance::Dominates,
        (false, false) => {
            let (mut better, mut worse) = (false, false);
            for (x, y) in a.iter().zip(b) {
                better |= x < y;
                worse |= x > y;
            }
            match (better, worse) {
                (true, false) => Dominance::Dominates,
                (false, true) => Dominance::DominatedBy,
                (false, false) => Dominance::Equal,
                (true, true) => Dominance::Incomparable,
            }
        }
    }
}

/// Checks that every objective vector has the length of the first one and returns that length
/// (0 for an empty set).
///
/// The sorting functions panic on mismatched lengths (a programmer error); call this first when
/// the vectors come from user data.
///
/// # Errors
/// [`ParetoError::DimensionMismatch`] naming the first vector whose length differs.
///
/// # Examples
/// ```
/// use pareto::check_dimensions;
/// assert_eq!(check_dimensions(&[vec![1.0, 2.0], vec![3.0, 4.0]]), Ok(2));
/// assert!(check_dimensions(&[vec![1.0, 2.0], vec![3.0]]).is_err());
/// ```
pub fn check_dimensions<O: AsRef<[f64]>>(objs: &[O]) -> Result<usize, ParetoError> {
    let Some(first) = objs.first() else {
        return Ok(0);
    };
    let expected = first.as_ref().len();
    match objs.iter().position(|o| o.as_ref().len() != expected) {
        None => Ok(expected),
        Some(index) => Err(ParetoError::DimensionMismatch {
            index,
            expected,
            found: objs[index].as_ref().len(),
        }),
    }
}

/// Like [`check_dimensions`] but panics: for the internal entry points.
#[track_caller]
pub(crate) fn dimension<O: AsRef<[f64]>>(objs: &[O]) -> usize {
    match check_dimensions(objs) {
        Ok(m) => m,
        Err(e) => panic!("{e}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(a: &[f64], b: &[f64], expected: Dominance) {
        assert_eq!(dominance(a, b), expected, "dominance({a:?}, {b:?})");
        let mirrored = match expected {
            Dominance::Dominates => Dominance::DominatedBy,
            Dominance::DominatedBy => Dominance::Dominates,
            other => other,
        };
        assert_eq!(dominance(b, a), mirrored, "dominance({b:?}, {a:?})");
        assert_eq!(dominates(a, b), expected == Dominance::Dominates);
    }

    #[test]
    fn cases() {
        use Dominance::*;
        check(&[], &[], Equal);
        check(&[1.0], &[2.0], Dominates);
        check(&[1.0], &[1.0], Equal);
        check(&[1.0, 2.0], &[1.0, 3.0], Dominates);
        check(&[1.0, 2.0], &[2.0, 1.0], Incomparable);
        check(&[0.0, 5.0], &[-0.0, 5.0], Equal);
        check(&[f64::NEG_INFINITY, 0.0], &[-1e308, 0.0], Dominates);
        check(&[f64::INFINITY, 0.0], &[f64::INFINITY, 0.0], Equal);
        check(&[1e300, 1e300], &[0.0, f64::NAN], Dominates);
        check(&[f64::INFINITY, 0.0], &[f64::NAN, f64::NAN], Dominates);
        check(&[f64::NAN, 0.0], &[0.0, f64::NAN], Incomparable);
        check(&[f64::NAN], &[f64::NAN], Incomparable);
        check(&[1.0, 2.0, 3.0], &[1.0, 2.0, 4.0], Dominates);
    }

    #[test]
    #[should_panic(expected = "different lengths")]
    fn length_mismatch_panics() {
        let _ = dominates(&[1.0], &[1.0, 2.0]);
    }

    #[test]
    fn dimension_check() {
        let empty: [Vec<f64>; 0] = [];
        assert_eq!(check_dimensions(&empty), Ok(0));
        assert_eq!(
            check_dimensions(&[vec![1.0], vec![2.0], vec![]]),
            Err(ParetoError::DimensionMismatch {
                index: 2,
                expected: 1,
                found: 0
            })
        );
    }
}
