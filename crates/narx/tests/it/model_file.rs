//! The generic model file read back from its text: round trips bit for bit, members and
//! versions checked, sizes checked before the specification, and arbitrary or mutated text
//! loads to a consistent file or gives one short error, never a panic.

use gp_core::{Symbol, Tree};
use mggp::Model;
use mggp::narx::identify::Origin;
use mggp::narx::{Channel, Coupling, DivergenceBounds, NarxSpec, RunConstant};
use narx::{MAX_LAGS_PER_CHANNEL, ModelKind, NarxModelFile, NarxStoredModel};
use proptest::strategy::Strategy as _;

/// A valid file: two inputs, a coupled pair of outputs, a run constant.
fn valid_text() -> String {
    let spec = NarxSpec::new(
        vec![Channel::new("pump", [1, 2]), Channel::new("valve", [3])],
        vec![Channel::new("level", 1..=2), Channel::new("flow", [1])],
        vec![RunConstant::new("area")],
        Coupling::Coupled,
    )
    .unwrap();
    let n = spec.regressors(0).len() as u16;
    let gene = |a: u16, b: u16| {
        Tree::from_postfix(&[Symbol::Var(a), Symbol::Var(b), Symbol::Aq, Symbol::Sqrt]).unwrap()
    };
    let models = (0..2)
        .map(|o| NarxStoredModel {
            output: o,
            model: Model::new(
                vec![gene(0, n - 1), gene(2, 1), Tree::leaf(Symbol::Const(-0.25))],
                0.1 * o as f64,
                vec![0.5, -1.5e-3, 2.0],
            ),
            metrics: [("horizon_mse".to_string(), 0.01)].into_iter().collect(),
            origin: Some([Origin::Evolved, Origin::Hybrid][o]),
        })
        .collect::<Vec<_>>();
    // A second member: the same genes at other weights.
    let member = models
        .iter()
        .map(|m: &NarxStoredModel| NarxStoredModel {
            model: Model::new(m.model.genes().to_vec(), -0.5, vec![0.25, 1e-3, -1.0]),
            ..m.clone()
        })
        .collect();
    NarxModelFile {
        kind: ModelKind::Mggp,
        spec,
        sample_time: Some(0.5),
        models,
        members: vec![member],
        settings: serde_json::json!({"population": 10, "mggp": {"seed": 3}}),
        divergence_bounds: Some(
            DivergenceBounds::new(vec![
                mggp::narx::OutputBounds {
                    midpoint: 0.25,
                    half_range: 1.5e-3,
                },
                mggp::narx::OutputBounds {
                    midpoint: -2.0,
                    half_range: 0.1 + 0.2,
                },
            ])
            .unwrap(),
        ),
        divergence_factor: 7.5,
    }
    .to_json()
    .unwrap()
}

/// Further members must predict the first member's outputs in its order, and only a
/// version-3 file may have them; the ensemble of a file predicts the median.
#[test]
fn members_are_checked_and_versioned() {
    let text = valid_text();
    let file = NarxModelFile::from_json(&text).unwrap();
    assert!(file.is_ensemble());
    let mut swapped = file.clone();
    swapped.members[0].reverse();
    let e = swapped.check().unwrap_err().to_string();
    assert!(
        e.contains("members[0]") && e.contains("[flow, level]"),
        "{e}"
    );
    let mut short = file.clone();
    short.members[0].pop();
    assert!(short.check().is_err());
    let v2 = text.replace("\"version\": 5", "\"version\": 2");
    let e = NarxModelFile::from_json(&v2).unwrap_err().to_string();
    assert!(e.contains("added in version 3"), "{e}");
    let single = NarxModelFile {
        members: vec![],
        ..file.clone()
    };
    assert!(!single.is_ensemble());
    assert!(!single.to_json().unwrap().contains("\"members\""));
    assert_eq!(file.ensemble().unwrap().members().len(), 2);
}

#[test]
fn the_valid_file_round_trips() {
    let text = valid_text();
    let back = NarxModelFile::from_json(&text).unwrap();
    assert_eq!(back.to_json().unwrap(), text);
}

#[test]
fn sizes_are_checked_before_the_spec() {
    let text = valid_text().replacen(
        "\"lags\": [\n          1,",
        "\"lags\": [\n          99999999999,",
        1,
    );
    let e = NarxModelFile::from_json(&text).unwrap_err().to_string();
    assert!(e.contains("lag 99999999999, expected at most 20000"), "{e}");
    let mut v: serde_json::Value = serde_json::from_str(&valid_text()).unwrap();
    v["spec"]["inputs"][0]["lags"] = (1..=MAX_LAGS_PER_CHANNEL + 1).collect::<Vec<_>>().into();
    let e = NarxModelFile::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("`spec.inputs[0].lags`: 1001 lags"), "{e}");
}

/// A loaded file is consistent: its models form a predictor and it writes back to a
/// file that loads to the same text.
fn check_loaded(file: &NarxModelFile) -> Result<(), proptest::test_runner::TestCaseError> {
    proptest::prop_assert!(file.predictor().is_ok());
    let text = file.to_json().unwrap();
    let again = NarxModelFile::from_json(&text).unwrap();
    proptest::prop_assert_eq!(again.to_json().unwrap(), text);
    Ok(())
}

proptest::proptest! {
    /// Any text: a consistent file or one short error, never a panic.
    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,300}") {
        match NarxModelFile::from_json(&text) {
            Ok(f) => check_loaded(&f)?,
            Err(e) => proptest::prop_assert!(e.to_string().len() < 600),
        }
    }

    /// The valid file with a few characters replaced, inserted or deleted: a consistent
    /// file or one short error, never a panic.
    #[test]
    fn mutated_files_never_panic(
        edits in proptest::collection::vec((0usize..4000, 0u8..3, proptest::char::any()), 1..4),
    ) {
        let mut chars: Vec<char> = valid_text().chars().collect();
        for (at, op, c) in edits {
            let at = at % chars.len();
            match op {
                0 => chars[at] = c,
                1 => chars.insert(at, c),
                _ => { chars.remove(at); }
            }
        }
        let text: String = chars.into_iter().collect();
        match NarxModelFile::from_json(&text) {
            Ok(f) => check_loaded(&f)?,
            Err(e) => {
                let e = e.to_string();
                proptest::prop_assert!(e.len() < 600, "{} bytes: {}", e.len(), e);
            }
        }
    }

    /// One JSON value of the valid file replaced by an arbitrary one (a number, a
    /// string, a list, an object): a consistent file or an error naming what is wrong.
    #[test]
    fn a_replaced_value_is_accepted_or_refused(
        pick in 0usize..1000,
        replacement in proptest::prop_oneof![
            proptest::num::f64::ANY.prop_map(|x| serde_json::json!(x)),
            proptest::num::i64::ANY.prop_map(|x| serde_json::json!(x)),
            "\\PC{0,20}".prop_map(|s| serde_json::json!(s)),
            "[a-z(),+*0-9 .-]{0,30}".prop_map(|s| serde_json::json!(s)),
            proptest::collection::vec(0u64..5, 0..4).prop_map(|v| serde_json::json!(v)),
            proptest::strategy::Just(serde_json::json!(null)),
            proptest::strategy::Just(serde_json::json!({})),
        ],
    ) {
        let mut v: serde_json::Value = serde_json::from_str(&valid_text()).unwrap();
        let mut slots = Vec::new();
        collect_pointers(&v, String::new(), &mut slots);
        let at = &slots[pick % slots.len()];
        *v.pointer_mut(at).unwrap() = replacement;
        match NarxModelFile::from_json(&v.to_string()) {
            Ok(f) => check_loaded(&f)?,
            Err(e) => {
                let e = e.to_string();
                proptest::prop_assert!(e.len() < 600, "{} bytes: {}", e.len(), e);
            }
        }
    }
}

/// JSON pointers of every value below `v`.
fn collect_pointers(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let p = format!("{at}/{}", k.replace('~', "~0").replace('/', "~1"));
                out.push(p.clone());
                collect_pointers(x, p, out);
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let p = format!("{at}/{i}");
                out.push(p.clone());
                collect_pointers(x, p, out);
            }
        }
        _ => {}
    }
}

/// Version 4 stores the divergence factor and predicts with it; an older file (no factor,
/// the seed at the top level too) loads with the default factor and its seed in the
/// settings; a top-level seed in version 4, or one that disagrees with the settings, is
/// refused.
#[test]
fn the_divergence_factor_and_the_seed_are_stored_once() {
    let text = valid_text();
    assert!(text.contains("\"divergence_factor\": 7.5"), "{text}");
    assert!(!text.contains("\"seed\": 3,\n  \"settings\""), "{text}");
    let file = NarxModelFile::from_json(&text).unwrap();
    assert_eq!(file.divergence_factor.to_bits(), 7.5f64.to_bits());
    assert_eq!(file.seed(), Some(3));
    // The same file as a version-3 build wrote it.
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["version"] = 3.into();
    v.as_object_mut().unwrap().remove("divergence_factor");
    v["settings"]["mggp"]
        .as_object_mut()
        .unwrap()
        .remove("seed");
    v["seed"] = 3.into();
    strip_origins(&mut v);
    let old = NarxModelFile::from_json(&v.to_string()).unwrap();
    assert_eq!(
        old.divergence_factor.to_bits(),
        mggp::narx::DEFAULT_DIVERGENCE_FACTOR.to_bits()
    );
    assert_eq!(old.seed(), Some(3));
    let again = old.to_json().unwrap();
    assert!(again.contains("\"version\": 5") && again.contains("\"divergence_factor\": 10.0"));
    assert_eq!(NarxModelFile::from_json(&again).unwrap().seed(), Some(3));
    // A version-3 file with a factor, a version-4 one without or with a top-level seed.
    let mut bad = v.clone();
    bad["divergence_factor"] = 2.0.into();
    let e = NarxModelFile::from_json(&bad.to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`divergence_factor`: not a field of format version 3"),
        "{e}"
    );
    let mut bad = v.clone();
    bad["settings"]["mggp"]["seed"] = 4.into();
    let e = NarxModelFile::from_json(&bad.to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`seed`: 3, but `settings/mggp/seed` is 4"),
        "{e}"
    );
    let mut bad: serde_json::Value = serde_json::from_str(&text).unwrap();
    bad["seed"] = 3.into();
    let e = NarxModelFile::from_json(&bad.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("`seed`: not a field of format version 5"), "{e}");
    for factor in [
        serde_json::json!(0.0),
        serde_json::json!(-1.0),
        serde_json::Value::Null,
    ] {
        let mut bad: serde_json::Value = serde_json::from_str(&text).unwrap();
        bad["divergence_factor"] = factor;
        let e = NarxModelFile::from_json(&bad.to_string())
            .unwrap_err()
            .to_string();
        assert!(e.contains("divergence_factor"), "{e}");
    }
}

/// Removes every model's `origin` (what a build before version 5 wrote).
fn strip_origins(v: &mut serde_json::Value) {
    let strip = |models: &mut serde_json::Value| {
        for m in models.as_array_mut().unwrap() {
            m.as_object_mut().unwrap().remove("origin");
        }
    };
    strip(&mut v["models"]);
    if let Some(members) = v.get_mut("members").and_then(|m| m.as_array_mut()) {
        members.iter_mut().for_each(strip);
    }
}

/// Every model's origin (each member's too) round-trips from version 5; a version-4 file
/// loads with every origin unknown (`None`), and one that has an origin is refused.
#[test]
fn origins_round_trip_and_older_files_have_none() {
    let text = valid_text();
    assert!(text.contains("\"version\": 5") && text.contains("\"origin\": \"hybrid\""));
    let file = NarxModelFile::from_json(&text).unwrap();
    let origins = |f: &NarxModelFile| -> Vec<Option<Origin>> {
        f.all_members().flatten().map(|m| m.origin).collect()
    };
    let want = vec![Some(Origin::Evolved), Some(Origin::Hybrid)];
    assert_eq!(origins(&file), [want.clone(), want].concat());
    let mut none = file.clone();
    none.models[0].origin = None;
    let back = NarxModelFile::from_json(&none.to_json().unwrap()).unwrap();
    assert_eq!(back.models[0].origin, None);
    assert_eq!(back.models[1].origin, Some(Origin::Hybrid));
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["version"] = 4.into();
    let e = NarxModelFile::from_json(&v.to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`origin`: not a field of format version 4"),
        "{e}"
    );
    strip_origins(&mut v);
    let old = NarxModelFile::from_json(&v.to_string()).unwrap();
    assert!(origins(&old).iter().all(Option::is_none));
    let mut bad: serde_json::Value = serde_json::from_str(&text).unwrap();
    bad["models"][0]["origin"] = "ensemble".into();
    assert!(NarxModelFile::from_json(&bad.to_string()).is_err());
}

/// A prediction leaves the training range times the file's factor, not the default one.
#[test]
fn the_file_predicts_with_its_divergence_factor() {
    let spec = NarxSpec::new(
        vec![],
        vec![Channel::new("y", [1])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    // y(k) = 2·y(k-1): grows without bound.
    let model = Model::new(vec![Tree::leaf(Symbol::Var(0))], 0.0, vec![2.0]);
    let bounds = DivergenceBounds::new(vec![mggp::narx::OutputBounds {
        midpoint: 0.0,
        half_range: 1.0,
    }])
    .unwrap();
    let file = |factor: f64| NarxModelFile {
        kind: ModelKind::Mggp,
        spec: spec.clone(),
        sample_time: None,
        models: vec![NarxStoredModel {
            output: 0,
            model: model.clone(),
            metrics: Default::default(),
            origin: None,
        }],
        members: vec![],
        settings: serde_json::Value::Null,
        divergence_bounds: Some(bounds.clone()),
        divergence_factor: factor,
    };
    let run = mggp::narx::NarxRun {
        name: "r".into(),
        inputs: vec![],
        outputs: vec![vec![1.0; 12]],
        constants: vec![],
    };
    let finite = |factor: f64| {
        let f = NarxModelFile::from_json(&file(factor).to_json().unwrap()).unwrap();
        let p = narx::predict(&f, &run, None).unwrap();
        p.diverged.first().map_or(11, |d| d.first - 1)
    };
    // 2^k stays within factor · 2 · 1 of 0 while 2^k <= 2·factor.
    assert_eq!(finite(10.0), 4);
    assert_eq!(finite(1000.0), 10);
}
