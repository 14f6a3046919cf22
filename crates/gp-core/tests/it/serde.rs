//! Serde form of trees: a JSON array of postfix symbols that round-trips exactly, and that is
//! checked on load, so malformed input is an error rather than a broken tree.

use gp_core::{Symbol, Tree};
use proptest::prelude::*;

use crate::strategies::{finite_constant, trees};

fn t(s: &[Symbol]) -> Tree {
    Tree::from_postfix(s).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// JSON round-trips every tree with finite constants exactly: same symbols, constants
    /// with the same bits, valid cached lengths.
    #[test]
    fn json_round_trip_is_exact(
        tree in trees(5, &Symbol::FUNCTIONS, prop_oneof![finite_constant(), prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO], 6, 40),
    ) {
        let json = serde_json::to_string(&tree).unwrap();
        let back: Tree = serde_json::from_str(&json).unwrap();
        back.validate().unwrap();
        prop_assert!(back.same_as(&tree), "{json}");
    }

    /// Any JSON array of symbols either loads as a valid tree or is rejected; never a panic
    /// and never an invalid tree.
    #[test]
    fn arbitrary_symbol_arrays_load_valid_or_fail(
        symbols in prop::collection::vec(prop_oneof![
            prop::sample::select(Symbol::FUNCTIONS.to_vec()),
            (0u16..4).prop_map(Symbol::Var),
            (-3.0f64..3.0).prop_map(Symbol::Const),
        ], 0..12),
    ) {
        let json = serde_json::to_string(&symbols).unwrap();
        match serde_json::from_str::<Tree>(&json) {
            Ok(tree) => {
                tree.validate().unwrap();
                prop_assert_eq!(tree.len(), symbols.len());
            }
            Err(e) => prop_assert!(Tree::from_postfix(&symbols).is_err(), "{json}: {e}"),
        }
    }
}

#[test]
fn json_form_is_a_postfix_symbol_array() {
    let tree = t(&[Symbol::Var(0), Symbol::Const(-2.5), Symbol::Aq, Symbol::Neg]);
    assert_eq!(
        serde_json::to_string(&tree).unwrap(),
        r#"[{"var":0},{"const":-2.5},"aq","neg"]"#
    );
    // The capitalised names written before the settings' spellings were unified still load.
    let old: Tree = serde_json::from_str(r#"[{"Var":0},{"Const":-2.5},"Aq","Neg"]"#).unwrap();
    assert!(old.same_as(&tree));
}

/// Each malformed input is rejected with a message containing the given text.
#[track_caller]
fn check_rejected(json: &str, message: &str) {
    let err = serde_json::from_str::<Tree>(json).unwrap_err().to_string();
    assert!(err.contains(message), "{json}: {err}");
}

#[test]
fn malformed_json_is_rejected() {
    check_rejected("[]", "at least one node");
    check_rejected(r#"["Add"]"#, "takes 2 operands but only 0 precede it");
    check_rejected(
        r#"[{"Var":0},"Sin","Aq"]"#,
        "takes 2 operands but only 1 precede it",
    );
    check_rejected(r#"[{"Var":0},{"Var":1}]"#, "leaves 2 roots");
    check_rejected(r#"[{"Var":-1}]"#, "invalid value");
    check_rejected(r#"[{"Var":65536}]"#, "invalid value");
    check_rejected(r#"[{"Const":"1.5"}]"#, "invalid type");
    check_rejected(r#"["Div"]"#, "unknown variant");
    check_rejected(r#"{"nodes":[]}"#, "invalid type");
    check_rejected(r#""Add""#, "invalid type");
    check_rejected(r#"[{"Var":0}"#, "EOF");
}

#[test]
fn non_finite_constants_do_not_survive_json() {
    // JSON has no NaN or infinity: serde_json writes them as `null`, which does not load back
    // as a constant. Trees meant for JSON files should hold finite constants only.
    for c in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let json = serde_json::to_string(&t(&[Symbol::Const(c)])).unwrap();
        assert_eq!(json, r#"[{"const":null}]"#);
        assert!(serde_json::from_str::<Tree>(&json).is_err());
    }
}
