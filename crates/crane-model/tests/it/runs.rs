//! Run files and data sets round-trip exactly.

use crane_model::{DataSet, MANIFEST, MAX_MAGNITUDE, Role, Run};
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite, at most MAX_MAGNITUDE", |v| v.is_finite()
            && v.abs() <= MAX_MAGNITUDE),
        Just(MAX_MAGNITUDE),
        Just(-MAX_MAGNITUDE),
        -1e3f64..1e3,
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(5e-324),
    ]
}

fn positive() -> impl Strategy<Value = f64> {
    prop_oneof![1e-6f64..1e6, Just(0.1), Just(MAX_MAGNITUDE)]
}

fn run_strategy() -> impl Strategy<Value = Run> {
    (
        "[A-Za-z0-9_][A-Za-z0-9._-]{0,20}",
        positive(),
        positive(),
        positive(),
        0usize..40,
        any::<bool>(),
    )
        .prop_flat_map(|(name, ts, l, m, n, vel)| {
            let series = || proptest::collection::vec(finite(), n);
            (series(), series(), series(), series(), series()).prop_map(
                move |(u, x, alpha, dx, da)| Run {
                    name: name.clone(),
                    ts,
                    l,
                    m,
                    u,
                    x,
                    alpha,
                    dx: vel.then_some(dx),
                    dalpha: vel.then_some(da),
                },
            )
        })
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_same(a: &Run, b: &Run) {
    assert_eq!(a.name, b.name);
    assert_eq!(
        [a.ts, a.l, a.m].map(f64::to_bits),
        [b.ts, b.l, b.m].map(f64::to_bits)
    );
    assert_eq!(bits(&a.u), bits(&b.u));
    assert_eq!(bits(&a.x), bits(&b.x));
    assert_eq!(bits(&a.alpha), bits(&b.alpha));
    assert_eq!(a.dx.as_deref().map(bits), b.dx.as_deref().map(bits));
    assert_eq!(a.dalpha.as_deref().map(bits), b.dalpha.as_deref().map(bits));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn run_files_round_trip_bit_for_bit(run in run_strategy()) {
        let text = run.to_csv().unwrap();
        let back = Run::from_csv(&text, "p.csv").unwrap();
        assert_same(&run, &back);
        // Writing the parsed run again gives the same bytes.
        prop_assert_eq!(back.to_csv().unwrap(), text);
    }
}

#[test]
fn data_sets_round_trip_through_a_directory() {
    let dir = tempfile::tempdir().unwrap();
    let mut set = DataSet::new("demo");
    let mk = |name: &str, k: f64| Run {
        name: name.into(),
        ts: 0.1,
        l: 0.9,
        m: 10.0,
        u: vec![k, 0.1 + k],
        x: vec![0.0, 1.0 / 3.0],
        alpha: vec![0.0, -0.25],
        dx: None,
        dalpha: None,
    };
    set.push(Role::Train, mk("a", 1.0)).unwrap();
    set.push(Role::Test, mk("b", 2.0)).unwrap();
    set.save(dir.path()).unwrap();
    let back = DataSet::load(dir.path()).unwrap();
    assert_eq!(back, set);
    assert_eq!(back.train().count(), 1);
    assert_eq!(back.test().next().unwrap().name, "b");
    // No temporary files are left behind.
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["a.csv", "b.csv", MANIFEST]);
}

#[test]
fn bad_manifests_are_errors_with_positions() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join(MANIFEST),
        "{ \"format\": \"crane-model data set 1\", \"name\": 3 }",
    )
    .unwrap();
    let err = DataSet::load(dir.path()).unwrap_err();
    assert!(
        matches!(err, crane_model::Error::Parse { line: 1, .. }),
        "{err}"
    );
    std::fs::write(
        dir.path().join(MANIFEST),
        r#"{ "format": "other", "name": "x", "runs": [] }"#,
    )
    .unwrap();
    assert!(
        DataSet::load(dir.path())
            .unwrap_err()
            .to_string()
            .contains("crane-model data set 1")
    );
    let missing = tempfile::tempdir().unwrap();
    assert!(matches!(
        DataSet::load(missing.path()),
        Err(crane_model::Error::Io { .. })
    ));
}
