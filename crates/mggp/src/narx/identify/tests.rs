use super::*;
use crate::narx::JacobianMode;
use crate::narx::metrics::MetricsSummary;
use crate::narx::predict::Predictor;
use crate::narx::spec::Channel;

/// The validation scores are the scores with the training runs' bounds, which the result
/// carries: recomputed through the public API with those bounds they agree bit for bit.
#[test]
fn validation_runs_are_scored_with_the_training_bounds() {
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1])],
        vec![Channel::new("y", [1])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let run = |phase: usize, amplitude: f64| {
        let u: Vec<f64> = (0..120)
            .map(|k| amplitude * ((((k + phase) * 37 % 17) as f64) - 8.0) / 8.0)
            .collect();
        let mut y = vec![0.0; 120];
        for k in 1..120 {
            y[k] = 0.6 * y[k - 1] + 0.5 * u[k - 1] * u[k - 1];
        }
        NarxRun {
            name: format!("run{phase}"),
            inputs: vec![u],
            outputs: vec![y],
            constants: vec![],
        }
    };
    let train = [run(0, 1.0), run(5, 1.0)];
    // Ten times the input, a hundred times the output: far outside the training range.
    let validation = [run(3, 10.0)];
    let mut config = IdentifyConfig::default();
    config.mggp.population_size = 20;
    config.mggp.generations = 3;
    config.horizon.horizon = 5;
    let found = Identification::new(&spec, &train, 0, &config)
        .validation(&validation)
        .run()
        .unwrap();
    let bounds = DivergenceBounds::from_runs(&spec, &train).unwrap();
    assert_eq!(found.divergence_bounds, bounds);
    // Validation runs change no training score, nor the models.
    let alone = Identification::new(&spec, &train, 0, &config)
        .run()
        .unwrap();
    assert_eq!(alone.divergence_bounds, bounds);
    assert_eq!(alone.front.len(), found.front.len());
    for (a, b) in alone.front.iter().zip(&found.front) {
        assert_eq!(a.model.genes(), b.model.genes());
        let bits = |m: &Model| {
            m.parameters()
                .iter()
                .map(|p| p.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a.model), bits(&b.model));
        for (x, y) in [
            (a.horizon_mse, b.horizon_mse),
            (a.horizon_theil, b.horizon_theil),
            (a.free_run_rms, b.free_run_rms),
            (a.one_step_mse, b.one_step_mse),
        ] {
            assert_eq!(x.to_bits(), y.to_bits());
        }
        assert!(a.validation_free_run_rms.is_none());
    }
    for member in &found.front {
        let fixed = Predictor::single(&spec, 0, &member.model)
            .unwrap()
            .with_divergence_bounds(bounds.clone())
            .unwrap();
        let want = free_run_rms(&fixed, &validation, config.free_run_skip)
            .map_or(f64::INFINITY, |r| finite_or_inf(r[0]));
        let got = member.validation_free_run_rms.unwrap();
        assert_eq!(got.to_bits(), want.to_bits(), "{got} vs {want}");
        let theil = fixed
            .k_step_metrics(&validation, config.horizon.horizon)
            .map_or(f64::INFINITY, |m| {
                finite_or_inf(MetricsSummary::of(&m[0]).mean.theil)
            });
        let got = member.validation_horizon_theil.unwrap();
        assert_eq!(got.to_bits(), theil.to_bits(), "{got} vs {theil}");
    }
}

/// Two runs of a second-order nonlinear system of one input and one output, and a tiny
/// budget (24 individuals, 4 generations, 3 genes, horizon 5) for pipeline tests.
fn two_runs_and_a_tiny_budget() -> (NarxSpec, [NarxRun; 2], IdentifyConfig) {
    let spec = NarxSpec::new(
        vec![Channel::new("u", [1, 2])],
        vec![Channel::new("y", [1, 2])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap();
    let run = |phase: usize| {
        let u: Vec<f64> = (0..150)
            .map(|k| ((((k + phase) * 37 % 17) as f64) - 8.0) / 8.0)
            .collect();
        let mut y = vec![0.0; 150];
        for k in 2..150 {
            y[k] = 0.5 * y[k - 1] - 0.2 * y[k - 2]
                + 0.4 * u[k - 1] * u[k - 2]
                + 0.3 * u[k - 1] * y[k - 1];
        }
        NarxRun {
            name: format!("run{phase}"),
            inputs: vec![u],
            outputs: vec![y],
            constants: vec![],
        }
    };
    let mut base = IdentifyConfig::default();
    base.mggp.population_size = 24;
    base.mggp.generations = 4;
    base.mggp.max_genes = 3;
    base.horizon.horizon = 5;
    (spec, [run(0), run(5)], base)
}

/// The gene pool leaves the evolution as it was: every member of the front without the
/// pool is in the front with it (same genes, same weights to the bit); the pool's members
/// are evolved, at most `max_genes` genes, drawn from the fronts' genes; and the result is
/// the same on a second run.
#[test]
fn gene_pool_adds_members_and_changes_nothing_else() {
    let (spec, train, base) = two_runs_and_a_tiny_budget();
    let without = Identification::new(&spec, &train, 0, &base).run().unwrap();
    let settings = [
        (PoolSource::Candidates, PoolScore::Err),
        (PoolSource::EveryFront, PoolScore::Err),
        (PoolSource::FinalFront, PoolScore::Objective),
        (PoolSource::Candidates, PoolScore::Exchange),
    ];
    for (source, score) in settings {
        let config = IdentifyConfig {
            gene_pool: Some(GenePool {
                source,
                score,
                passes: 2,
                ..GenePool::default()
            }),
            ..base.clone()
        };
        let with = Identification::new(&spec, &train, 0, &config)
            .run()
            .unwrap();
        let bits = |m: &Model| {
            m.parameters()
                .iter()
                .map(|p| p.to_bits())
                .collect::<Vec<_>>()
        };
        for a in &without.front {
            assert!(
                with.front
                    .iter()
                    .any(|b| b.model.genes() == a.model.genes() && bits(&b.model) == bits(&a.model)),
                "{source:?}: a member without the pool is missing"
            );
        }
        assert!(with.timings.gene_pool.genes > 0);
        assert_eq!(
            with.front.len(),
            without.front.len() + with.timings.gene_pool.members
        );
        for m in &with.front {
            assert_eq!(m.origin, Origin::Evolved);
            assert!(m.model.genes().len() <= 3);
        }
        let again = Identification::new(&spec, &train, 0, &config)
            .run()
            .unwrap();
        assert_eq!(again.front.len(), with.front.len());
        for (a, b) in again.front.iter().zip(&with.front) {
            assert_eq!(a.model.genes(), b.model.genes());
            assert_eq!(bits(&a.model), bits(&b.model));
        }
        assert_eq!(again.chosen, with.chosen);
    }
}

/// ε-lexicase selection over the runs and windows of the objective: the run is another
/// search than the tournaments' and is the same at 1 and 3 threads.
#[test]
fn lexicase_over_windows_of_the_runs_is_deterministic() {
    let (spec, train, base) = two_runs_and_a_tiny_budget();
    let lex = IdentifyConfig {
        case_windows: 3,
        mggp: crate::MggpConfig {
            lexicase: 1.0,
            ..base.mggp.clone()
        },
        ..base.clone()
    };
    let at = |threads: usize, config: &IdentifyConfig| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Identification::new(&spec, &train, 0, config).run().unwrap())
    };
    let key = |r: &Identified| {
        r.front
            .iter()
            .map(|m| (m.complexity, m.horizon_mse.to_bits()))
            .collect::<Vec<_>>()
    };
    let one = at(1, &lex);
    assert_eq!(key(&at(3, &lex)), key(&one));
    assert_ne!(key(&at(1, &base)), key(&one));
    assert!(one.front.iter().any(|m| m.horizon_mse.is_finite()));
    let mut bad = lex.clone();
    bad.case_windows = 0;
    assert!(bad.validate().is_err());
}

#[test]
fn gene_pool_settings_are_checked() {
    let mut config = IdentifyConfig {
        gene_pool: Some(GenePool {
            max_pool: 0,
            ..GenePool::default()
        }),
        ..IdentifyConfig::default()
    };
    assert!(config.validate().is_err());
    config.gene_pool = Some(GenePool {
        max_genes: 2000,
        ..GenePool::default()
    });
    assert!(config.validate().is_err());
    config.gene_pool = Some(GenePool::default());
    assert!(config.validate().is_ok());
    let json = serde_json::to_string(&config).unwrap();
    let back: IdentifyConfig = serde_json::from_str(&json).unwrap();
    assert_eq!(back, config);
    assert!(serde_json::from_str::<GenePool>(r#"{"max_pol": 3}"#).is_err());
}

/// Every settings enum is written in snake_case, and the capitalised names that model files
/// and settings held before the spellings were unified still load to the same values.
#[test]
fn settings_spellings_are_snake_case_and_old_spellings_load() {
    let new = r#"{"functions": ["add", "aq", "sqrt"], "polish_starts": "first",
                  "mggp": {"complexity": "expressional"}}"#;
    let old = r#"{"functions": ["Add", "Aq", "Sqrt"], "polish_starts": "First",
                  "mggp": {"complexity": "Expressional"}}"#;
    let a: IdentifyConfig = serde_json::from_str(new).unwrap();
    let b: IdentifyConfig = serde_json::from_str(old).unwrap();
    assert_eq!(a, b);
    assert_eq!(
        a.functions,
        vec![
            gp_core::Symbol::Add,
            gp_core::Symbol::Aq,
            gp_core::Symbol::Sqrt
        ]
    );
    assert_eq!(a.mggp.complexity, crate::ComplexityMeasure::Expressional);
    let written = serde_json::to_value(&a).unwrap();
    assert_eq!(
        written["functions"],
        serde_json::json!(["add", "aq", "sqrt"])
    );
    assert_eq!(written["polish_starts"], "first");
    assert_eq!(written["horizon"]["jacobian"], "exact");
    assert_eq!(written["horizon"]["starts"], "all");
    for (text, mode) in [
        (r#""finite_difference""#, JacobianMode::FiniteDifference),
        (r#""FiniteDifference""#, JacobianMode::FiniteDifference),
        (r#""Exact""#, JacobianMode::Exact),
    ] {
        assert_eq!(serde_json::from_str::<JacobianMode>(text).unwrap(), mode);
    }
    assert_eq!(written["mggp"]["complexity"], "expressional");
    let sub: crate::narx::StartSelection =
        serde_json::from_str(r#"{"Subsample": {"segment_len": 4, "fraction": 0.5, "seed": 3}}"#)
            .unwrap();
    assert_eq!(
        serde_json::to_value(sub).unwrap(),
        serde_json::json!({"subsample": {"segment_len": 4, "fraction": 0.5, "seed": 3}})
    );
}
