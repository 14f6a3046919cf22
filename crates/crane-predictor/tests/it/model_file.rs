//! Model files: round trips are bit-identical, bad files are typed errors naming the field.

use std::collections::BTreeMap;

use crane_predictor::{
    CraneModel, ModelFile, ModelKind, Output, PredictorError, StoredModel, TerminalConfig,
};
use gp_core::Symbol;
use proptest::prelude::*;

use crate::common::{random_model, random_rows};

fn file_of(models: Vec<CraneModel>) -> ModelFile {
    ModelFile {
        kind: ModelKind::Mggp,
        terminal_config: TerminalConfig::simulation(),
        models: models
            .into_iter()
            .map(|model| StoredModel {
                model,
                metrics: BTreeMap::from([
                    ("horizon_mse".to_string(), 1.25e-6),
                    ("diverged".to_string(), f64::NAN),
                ]),
                origin: Some(crane_predictor::Origin::Hybrid),
            })
            .collect(),
        settings: serde_json::json!({ "population": 200, "identify": { "mggp": { "seed": 42 } } }),
        divergence_bounds: None,
        divergence_factor: 0.1 + 0.2,
    }
}

fn predictions(m: &CraneModel) -> Vec<f64> {
    let rows = random_rows(9, 50, m.terminals().len());
    let cols: Vec<Vec<f64>> = (0..m.terminals().len())
        .map(|j| rows.iter().map(|r| r[j]).collect())
        .collect();
    let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    m.model().predict(&refs)
}

fn assert_same(a: &CraneModel, b: &CraneModel) {
    assert_eq!(a.output(), b.output());
    assert_eq!(a.terminals(), b.terminals());
    assert_eq!(a.genes().len(), b.genes().len());
    for (x, y) in a.genes().iter().zip(b.genes()) {
        assert!(x.same_as(y), "{x:?} vs {y:?}");
    }
    assert_eq!(a.bias().to_bits(), b.bias().to_bits());
    for (x, y) in a.weights().iter().zip(b.weights()) {
        assert_eq!(x.to_bits(), y.to_bits());
    }
    for (x, y) in predictions(a).iter().zip(predictions(b)) {
        assert_eq!(x.to_bits(), y.to_bits());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn round_trip_is_bit_identical(seed in 0u64..100_000, bits in prop::collection::vec(any::<u64>(), 9)) {
        let base = random_model(seed, Output::Sway, &Symbol::FUNCTIONS);
        // Arbitrary finite weights (any exponent) and constants from the random trees.
        let pick = |b: u64| { let x = f64::from_bits(b); if x.is_finite() { x } else { 1.0 / 3.0 } };
        let weights: Vec<f64> = base.weights().iter().zip(&bits).map(|(_, &b)| pick(b)).collect();
        let model = CraneModel::new(Output::Sway, base.terminals().to_vec(), base.genes().to_vec(), pick(bits[8]), weights).unwrap();
        let file = file_of(vec![model.clone()]);
        let text = file.to_json().unwrap();
        let back = ModelFile::from_json(&text).unwrap();
        assert_same(&model, &back.models[0].model);
        prop_assert_eq!(back.seed(), Some(42));
        prop_assert_eq!(back.divergence_factor.to_bits(), (0.1f64 + 0.2).to_bits());
        prop_assert!(back.models[0].metrics["diverged"].is_nan());
        prop_assert_eq!(back.models[0].metrics["horizon_mse"].to_bits(), 1.25e-6f64.to_bits());
        // Saving what was loaded gives the same text.
        prop_assert_eq!(back.to_json().unwrap(), text);
    }
}

#[test]
fn save_and_load_through_a_file_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sway.json");
    let file = file_of(vec![
        random_model(1, Output::Sway, &Symbol::FUNCTIONS),
        random_model(2, Output::Position, &Symbol::FUNCTIONS),
    ]);
    file.save(&path).unwrap();
    file.save(&path).unwrap(); // overwriting is fine
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["sway.json"], "no temporary file left behind");
    let back = ModelFile::load(&path).unwrap();
    assert_eq!(back.outputs(), [Output::Sway, Output::Position]);
    assert_same(
        file.model(Output::Position).unwrap(),
        back.model(Output::Position).unwrap(),
    );
    let missing = ModelFile::load(&dir.path().join("nope.json")).unwrap_err();
    assert!(matches!(missing, PredictorError::Io { .. }), "{missing}");
    assert!(
        file.save(&dir.path().join("no-dir").join("x.json"))
            .is_err()
    );
}

fn edited(f: impl FnOnce(&mut serde_json::Value)) -> Result<ModelFile, PredictorError> {
    let file = file_of(vec![random_model(
        3,
        Output::Sway,
        &[Symbol::Add, Symbol::Mul, Symbol::Aq],
    )]);
    let mut v: serde_json::Value = serde_json::from_str(&file.to_json().unwrap()).unwrap();
    f(&mut v);
    ModelFile::from_json(&v.to_string())
}

fn field_of(e: &PredictorError) -> &str {
    match e {
        PredictorError::InvalidField { field, .. } => field,
        other => panic!("expected InvalidField, got {other:?}"),
    }
}

#[test]
fn bad_files_are_typed_errors_naming_the_field() {
    let e = edited(|v| v["version"] = 5.into()).unwrap_err();
    assert!(
        matches!(
            e,
            PredictorError::UnsupportedVersion {
                found: 5,
                supported: 4
            }
        ),
        "{e}"
    );
    let e = edited(|v| v["version"] = "one".into()).unwrap_err();
    assert_eq!(field_of(&e), "version");
    let e = edited(|v| v["format"] = "something-else".into()).unwrap_err();
    assert_eq!(field_of(&e), "format");
    let e = edited(|v| v["models"][0]["genes"][0] = "u(k-1) / 2".into()).unwrap_err();
    assert_eq!(field_of(&e), "models[0].genes[0]");
    assert!(e.to_string().contains("aq(a, b)"), "{e}");
    let e = edited(|v| v["models"][0]["genes"][0] = "q(k-1) + 1".into()).unwrap_err();
    assert_eq!(field_of(&e), "models[0].genes[0]");
    let e = edited(|v| v["models"][0]["terminals"][2] = "z(k-3)".into()).unwrap_err();
    assert_eq!(field_of(&e), "models[0].terminals[2]");
    let e = edited(|v| {
        v["models"][0]["terminals"]
            .as_array_mut()
            .unwrap()
            .swap(0, 1)
    })
    .unwrap_err();
    assert_eq!(field_of(&e), "models[0].terminals");
    let e = edited(|v| {
        v["models"][0]["weights"]
            .as_array_mut()
            .unwrap()
            .push(1.0.into())
    })
    .unwrap_err();
    assert_eq!(field_of(&e), "models[0].weights");
    let e = edited(|v| v["models"][0]["bias"] = serde_json::Value::Null).unwrap_err();
    assert!(
        matches!(e, PredictorError::ModelJson { .. }) && e.to_string().contains("bias")
            || e.to_string().contains("null"),
        "{e}"
    );
    let e = edited(|v| {
        v.as_object_mut().unwrap().remove("models");
    })
    .unwrap_err();
    assert!(e.to_string().contains("models"), "{e}");
    let e = edited(|v| v["surprise"] = 1.into()).unwrap_err();
    assert!(e.to_string().contains("surprise"), "{e}");
    let e = edited(|v| {
        let m = v["models"][0].clone();
        v["models"].as_array_mut().unwrap().push(m);
    })
    .unwrap_err();
    assert_eq!(field_of(&e), "models");
    assert!(ModelFile::from_json("{ not json").is_err());
}

/// Each model's origin round-trips from version 4; a version-3 file loads with every origin
/// unknown (`None`), and one that has an origin is refused.
#[test]
fn origins_round_trip_and_older_files_have_none() {
    use crane_predictor::Origin;
    let mut file = file_of(vec![
        random_model(4, Output::Position, &Symbol::FUNCTIONS),
        random_model(5, Output::Sway, &Symbol::FUNCTIONS),
    ]);
    file.models[0].origin = Some(Origin::Evolved);
    let text = file.to_json().unwrap();
    assert!(text.contains(r#""origin": "evolved""#) && text.contains(r#""origin": "hybrid""#));
    let back = ModelFile::from_json(&text).unwrap();
    let origins: Vec<_> = back.models.iter().map(|m| m.origin).collect();
    assert_eq!(origins, [Some(Origin::Evolved), Some(Origin::Hybrid)]);
    let e = edited(|v| v["version"] = 3.into()).unwrap_err();
    assert_eq!(field_of(&e), "origin");
    let old = edited(|v| {
        v["version"] = 3.into();
        v["models"][0].as_object_mut().unwrap().remove("origin");
    })
    .unwrap();
    assert_eq!(old.models[0].origin, None);
    let e = edited(|v| v["models"][0]["origin"] = "ensemble".into()).unwrap_err();
    assert!(
        e.to_string().contains("`ensemble`") && e.to_string().contains("`evolved`"),
        "{e}"
    );
}

#[test]
fn non_finite_weights_cannot_be_saved() {
    let m = random_model(5, Output::Position, &[Symbol::Add]);
    let bad = CraneModel::new(
        m.output(),
        m.terminals().to_vec(),
        m.genes().to_vec(),
        m.bias(),
        vec![f64::INFINITY; m.genes().len()],
    )
    .unwrap();
    let e = file_of(vec![bad]).to_json().unwrap_err();
    assert_eq!(field_of(&e), "models[0].weights");
}
