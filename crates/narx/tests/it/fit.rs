//! The library functions behind `narx fit` (`narx::fit`): each gives the model file the
//! command writes, with the settings, bounds and factor it records.

use mggp::narx::identify::IdentifyConfig;
use mggp::narx::{Channel, Coupling, LagGrid, NarxRun, NarxSpec};
use narx::{ModelKind, NarxModelFile};

/// `y(k) = 0.8·y(k-1) + 0.3·u(k-1)` driven by a sine, `n` samples.
fn run(n: usize, amplitude: f64) -> NarxRun {
    let u: Vec<f64> = (0..n).map(|k| amplitude * (k as f64 * 0.7).sin()).collect();
    let mut y = vec![0.0];
    for k in 1..n {
        y.push(0.8 * y[k - 1] + 0.3 * u[k - 1]);
    }
    NarxRun {
        name: "sine".into(),
        inputs: vec![u],
        outputs: vec![y],
        constants: vec![],
    }
}

fn spec(u: usize, y: usize) -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", 1..=u)],
        vec![Channel::new("y", 1..=y)],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap()
}

/// A file survives its own text: what `fit` writes loads back to the same file.
fn round_trip(file: &NarxModelFile) -> NarxModelFile {
    let text = file.to_json().unwrap();
    let back = NarxModelFile::from_json(&text).unwrap();
    assert_eq!(back.to_json().unwrap(), text);
    back
}

#[test]
fn frols_finds_the_linear_system_and_polishes_it() {
    let train = [run(120, 1.0)];
    let spec = spec(2, 2);
    let frols = mggp::narx::frols::FrolsConfig::default();
    let fit = narx::fit::frols(&spec, &train, &frols, None, 7.0).unwrap();
    assert_eq!(fit.file.kind, ModelKind::Frols);
    assert!(fit.polish.is_empty());
    assert!(fit.file.models[0].metrics["one_step_mse"] < 1e-20);
    assert_eq!(fit.file.divergence_factor.to_bits(), 7f64.to_bits());
    let back = round_trip(&fit.file);
    assert_eq!(back.seed(), None);
    let config = IdentifyConfig {
        polish_iterations: 2,
        ..IdentifyConfig::default()
    };
    let polished = narx::fit::frols(&spec, &train, &frols, Some(&config), 7.0).unwrap();
    assert_eq!(polished.polish.len(), 1);
    assert!(
        polished.file.models[0]
            .metrics
            .contains_key("polished_horizon_cost")
    );
    assert_eq!(polished.file.settings["polish"]["polish_iterations"], 2);
}

#[test]
fn arx_chooses_orders_and_stores_the_training_range() {
    let train = [run(120, 1.0)];
    let fit = narx::fit::arx(&spec(3, 3), &train, &[], 10.0).unwrap();
    assert_eq!(fit.file.kind, ModelKind::Arx);
    assert!(!fit.choice.scores.is_empty());
    let b = fit.file.divergence_bounds.clone().unwrap();
    let y = &train[0].outputs[0];
    let hi = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lo = y.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(
        b.outputs()[0].midpoint.to_bits(),
        (0.5 * (hi + lo)).to_bits()
    );
    round_trip(&fit.file);
}

#[test]
fn an_ensemble_embeds_every_member_and_scores_its_median() {
    let train = [run(150, 1.0)];
    let validation = [run(80, 0.5)];
    let spec = spec(3, 2);
    let grid = LagGrid::new(vec![("u".into(), 2..=3), ("y".into(), 1..=2)]);
    let mut seen = Vec::new();
    let fit = narx::fit::ensemble(&spec, &grid, &train, &validation, 0, |i, member| {
        seen.push((i, member.max_lag()));
        narx::fit::frols(
            member,
            &train,
            &mggp::narx::frols::FrolsConfig::default(),
            None,
            10.0,
        )
        .map(|f| f.file)
    })
    .unwrap();
    assert_eq!(fit.members, 4);
    assert_eq!(seen.iter().map(|s| s.0).collect::<Vec<_>>(), [0, 1, 2, 3]);
    assert!(fit.file.is_ensemble());
    assert_eq!(fit.file.members.len(), 3);
    assert_eq!(fit.file.spec, spec);
    assert_eq!(fit.file.settings["ensemble_lags"][0]["channel"], "u");
    assert_eq!(fit.scores.len(), 2);
    for (what, rms) in &fit.scores {
        let rms = rms.as_ref().unwrap();
        assert!(rms[0] < 1e-6, "{what}: {rms:?}");
    }
    round_trip(&fit.file);
}

#[test]
fn mggp_stores_the_chosen_models_with_their_settings_and_seed() {
    let train = [run(100, 1.0)];
    let mut config = IdentifyConfig::default();
    config.mggp.population_size = 12;
    config.mggp.generations = 1;
    config.mggp.seed = 5;
    config.horizon.horizon = 5;
    config.horizon.divergence_factor = 3.0;
    let fit = narx::fit::mggp(&spec(2, 2), &train, &[], &config, None).unwrap();
    assert_eq!(fit.file.kind, ModelKind::Mggp);
    assert_eq!(fit.system.outputs.len(), 1);
    assert_eq!(fit.file.models.len(), 1);
    assert!(fit.file.models[0].metrics.contains_key("horizon_mse"));
    let back = round_trip(&fit.file);
    assert_eq!(back.seed(), Some(5));
    assert_eq!(back.divergence_factor.to_bits(), 3f64.to_bits());
}
