//! The library functions behind `crane-predictor fit`, `predict` and `evaluate`
//! (`crane_predictor::fit`, `crane_predictor::score`): the files the commands write and the
//! tables they print, computed without a binary.

use crane_model::paper::SimulationPlan;
use crane_model::{DataSet, Run};
use crane_predictor::Coupling;
use crane_predictor::IdentifySettings;
use crane_predictor::training_bounds;
use crane_predictor::{FitMethod, arx_model_file, fit_model_file};
use crane_predictor::{ModelKind, Output};
use crane_predictor::{evaluate_files, predict_files};
use mggp::narx::ArxOrders;

fn data() -> DataSet {
    SimulationPlan {
        samples: 300,
        ..SimulationPlan::default()
    }
    .generate(2)
    .unwrap()
}

#[test]
fn baselines_store_the_outputs_asked_for_or_the_coupled_pair() {
    let set = data();
    let train: Vec<Run> = set.train().cloned().collect();
    let mut settings = IdentifySettings::simulation();
    settings.identify.horizon.divergence_factor = 4.0;
    for (method, kind) in [
        (FitMethod::Arx, ModelKind::Arx),
        (
            FitMethod::Frols(mggp::narx::frols::FrolsConfig::default()),
            ModelKind::Frols,
        ),
    ] {
        let fit = fit_model_file(&train, &[], &[Output::Sway], &settings, &method, None).unwrap();
        assert_eq!(fit.file.kind, kind);
        assert_eq!(fit.file.outputs(), [Output::Sway]);
        assert!(fit.fronts.is_empty() && fit.joint_polish.is_none());
        assert_eq!(fit.file.divergence_factor.to_bits(), 4f64.to_bits());
        let want = training_bounds(&fit.file.terminal_config, &train).unwrap();
        assert_eq!(fit.file.divergence_bounds.as_ref(), Some(&want));
        let mut coupled = settings.clone();
        coupled.terminals.coupling = Coupling::Coupled;
        let pair = fit_model_file(&train, &[], &[Output::Sway], &coupled, &method, None).unwrap();
        assert_eq!(pair.file.outputs(), Output::ALL);
    }
    let arx = arx_model_file(&train, &Output::ALL, ArxOrders::paper(1), 10.0).unwrap();
    assert_eq!(arx.kind, ModelKind::Arx);
    assert_eq!(arx.outputs(), Output::ALL);
    assert_eq!(arx.seed(), None);
}

#[test]
fn mggp_fits_record_their_fronts_and_seed() {
    let set = data();
    let train: Vec<Run> = set.train().take(4).cloned().collect();
    let mut settings = IdentifySettings::simulation();
    settings.identify.mggp.population_size = 12;
    settings.identify.mggp.generations = 1;
    settings.identify.horizon.horizon = 5;
    settings.identify.frols_candidate = None;
    settings.identify.frols_hybrids = 0;
    let fit = fit_model_file(
        &train,
        &[],
        &[Output::Position],
        &settings,
        &FitMethod::Mggp,
        None,
    )
    .unwrap();
    assert_eq!(fit.fronts.len(), 1);
    assert_eq!(fit.file.kind, ModelKind::Mggp);
    assert_eq!(fit.file.seed(), Some(settings.identify.mggp.seed));
    assert_eq!(
        fit.file.model(Output::Position).unwrap().genes(),
        fit.fronts[0].chosen().model.genes()
    );
}

/// Two uncoupled files side by side predict what each predicts alone, and their scores are
/// `crane_predictor::evaluate`'s when their lags agree.
#[test]
fn files_are_predicted_and_scored_side_by_side() {
    let set = data();
    let train: Vec<Run> = set.train().cloned().collect();
    let test: Vec<Run> = set.test().cloned().collect();
    let settings = IdentifySettings::simulation();
    let files: Vec<_> = Output::ALL
        .iter()
        .map(|&o| {
            fit_model_file(&train, &[], &[o], &settings, &FitMethod::Arx, None)
                .unwrap()
                .file
        })
        .collect();
    let p = predict_files(&files, &test[0], 10).unwrap();
    let csv = String::from_utf8(p.csv).unwrap();
    assert!(
        csv.starts_with("k,x_measured,x_predicted_10,alpha_measured,alpha_predicted_10\n"),
        "{csv}"
    );
    assert!(p.diverged.is_empty());
    let scores = evaluate_files(&files, &test, &[10]).unwrap();
    for (file, score) in files.iter().zip(&scores) {
        let m = &file.models[0].model;
        let alone = crane_predictor::evaluate(&[m], &file.terminal_config, &test, &[10]).unwrap();
        assert_eq!(score.output, m.output());
        assert_eq!(
            score.summary.mean.theil.to_bits(),
            alone[0].summary.mean.theil.to_bits()
        );
    }
}

/// The presets tune sway's constants in the polish of uncoupled fits alone; both couplings
/// keep the sway levers and leave position alone.
#[test]
fn the_presets_tune_sway_constants_only_when_uncoupled() {
    use crane_predictor::{ConstantTuning, Coupling};
    use mggp::narx::RefineOrder;
    for mut s in [IdentifySettings::simulation(), IdentifySettings::stand()] {
        for (coupling, sway_tuning) in [
            (Coupling::Uncoupled, ConstantTuning::Polish),
            (Coupling::Coupled, ConstantTuning::Off),
        ] {
            s.terminals.coupling = coupling;
            let config = s.pipeline();
            assert_eq!(config.for_output(1).tune_constants, sway_tuning);
            assert_eq!(config.for_output(1).refine_order, RefineOrder::OneStep);
            assert_eq!(config.for_output(0).tune_constants, ConstantTuning::Off);
            assert_eq!(config.for_output(0).refine_order, RefineOrder::Screened);
        }
    }
    // A bad uncoupled entry is an error of the settings, naming the entry.
    let mut s = IdentifySettings::simulation();
    s.uncoupled_outputs[1].lag_expansion = Some(2.0);
    let err = s.validate().unwrap_err().to_string();
    assert!(
        err.contains("outputs[1]") && err.contains("lag_expansion"),
        "{err}"
    );
}

/// `fixtures/settings/crane-thorough.json`, the documented recipe for more accurate sway
/// models at about three times the time, layers over both presets, keeps their lexicase
/// parents, and fits.
#[test]
fn the_thorough_settings_file_layers_over_the_presets_and_fits() {
    use mggp::narx::RefineOrder;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/settings/crane-thorough.json");
    for preset in [IdentifySettings::simulation(), IdentifySettings::stand()] {
        let s = narx::layer_file(&preset, &path).unwrap();
        s.validate().unwrap();
        assert_eq!(s.identify.refine_order, RefineOrder::OneStep);
        assert_eq!(s.identify.mggp.lag_expansion.to_bits(), 0.1f64.to_bits());
        assert_eq!(s.identify.mggp.local_search.iterations, 10);
        // Both outputs take the thorough levers, coupled or not: no per-output entry of the
        // preset is left.
        assert!(s.identify.outputs.is_empty());
        assert!(s.uncoupled_outputs.is_empty());
        assert_eq!(s.pipeline(), s.identify);
        assert_eq!(s.identify.for_output(1).mggp.local_search.max_rows, 2048);
        assert_eq!(
            s.identify.mggp.lexicase.to_bits(),
            preset.identify.mggp.lexicase.to_bits()
        );
        assert_eq!(s.terminals, preset.terminals);
    }
    let mut s = narx::layer_file(&IdentifySettings::simulation(), &path).unwrap();
    s.identify.mggp.population_size = 16;
    s.identify.mggp.generations = 2;
    s.identify.horizon.horizon = 5;
    s.identify.frols_candidate = None;
    s.identify.frols_hybrids = 0;
    let train: Vec<Run> = data().train().take(3).cloned().collect();
    let fit = fit_model_file(&train, &[], &[Output::Sway], &s, &FitMethod::Mggp, None).unwrap();
    assert_eq!(fit.file.outputs(), [Output::Sway]);
}
