//! What `crane-predictor fit` computes: a crane model file from training (and validation)
//! runs, by the paper's MGGP pipeline or a baseline ([`fit_model_file`]), and the ARX
//! baseline file that `fit --arx-out` writes beside it ([`arx_model_file`]). Nothing here
//! prints or writes a file.

use std::collections::BTreeMap;
use std::time::Duration;

use crane_model::Run;
use mggp::narx::frols::FrolsConfig;
use mggp::narx::identify::{Origin, Timings};
use mggp::narx::{ArxConfig, ArxOrders};

use crate::error::PredictorError;
use crate::identify::{self, Identified, IdentifySettings, Progress};
use crate::model::CraneModel;
use crate::model_file::{ModelFile, ModelKind, StoredModel, training_bounds};
use crate::terminals::{Coupling, Output};

/// What `fit` identifies, with the settings only that method reads.
#[derive(Clone, Debug, PartialEq)]
pub enum FitMethod {
    /// The settings' MGGP evolution (the paper's method).
    Mggp,
    /// The ARX baseline with the paper's orders and the terminal set's dead time as delay.
    Arx,
    /// The FROLS polynomial NARX baseline over the terminal set's regressors.
    Frols(FrolsConfig),
}

/// The result of [`fit_model_file`].
#[derive(Clone, Debug)]
pub struct CraneFit {
    /// The model file to write, with the training runs' divergence bounds: the chosen models
    /// (a coupled pair after its joint polish, a coupled single model with its partner) or the
    /// baseline's.
    pub file: ModelFile,
    /// MGGP: each output's last identification (front and choice), in the order asked;
    /// empty for a baseline.
    pub fronts: Vec<Identified>,
    /// MGGP: where the time of the identifications before the last of each output went.
    pub earlier: Vec<(Output, Timings)>,
    /// MGGP of both outputs: the wall time of the joint polish.
    pub joint_polish: Option<Duration>,
}

/// Fits `outputs` (one, or both: then a coupled pair is identified together) on `train`
/// by `method`, the choice on `validation`, into a model file.
///
/// Uncoupled, only the outputs asked for are stored; a coupled baseline stores both models
/// (each needs the other to predict), and so does a coupled MGGP pair; a coupled single MGGP
/// model is stored with its partner.
///
/// # Errors
/// The identification's or the baseline's errors; [`PredictorError::InvalidData`] when a
/// chosen MGGP model's objective is not finite (it would predict nothing useful).
pub fn fit_model_file(
    train: &[Run],
    validation: &[Run],
    outputs: &[Output],
    settings: &IdentifySettings,
    method: &FitMethod,
    progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<CraneFit, PredictorError> {
    // Every method's file predicts with the factor of the settings' horizon objective.
    let divergence_factor = settings.identify.horizon.divergence_factor;
    let mut fit = match method {
        FitMethod::Mggp => fit_mggp(train, validation, outputs, settings, progress)?,
        FitMethod::Arx => {
            let config = ArxConfig {
                orders: ArxOrders::paper(settings.terminals.dead_time()),
                coupling: settings.terminals.coupling,
                ..ArxConfig::paper()
            };
            let pair = identify::fit_arx_pair(train, &config)?;
            baseline(ModelFile {
                kind: ModelKind::Arx,
                terminal_config: identify::arx_terminal_config(&config),
                models: baseline_models(pair, outputs, config.coupling, None),
                settings: to_json(&config)?,
                divergence_bounds: None,
                divergence_factor,
            })
        }
        FitMethod::Frols(config) => {
            let terminals = &settings.terminals;
            let pair = identify::fit_frols_pair(train, terminals, config)?;
            baseline(ModelFile {
                kind: ModelKind::Frols,
                terminal_config: terminals.clone(),
                models: baseline_models(pair, outputs, terminals.coupling, Some(Origin::Frols)),
                settings: serde_json::json!({ "frols": config }),
                divergence_bounds: None,
                divergence_factor,
            })
        }
    };
    // The training runs' range: `predict` and `evaluate` judge divergence against it.
    fit.file.divergence_bounds = Some(training_bounds(&fit.file.terminal_config, train)?);
    Ok(fit)
}

/// The ARX baseline of `outputs` with `orders` (the paper's: na = nb = 2, no bias, the
/// terminal set's dead time), uncoupled, as a model file with the training runs' bounds that
/// predicts with `divergence_factor`.
///
/// # Errors
/// The ARX fit's errors.
pub fn arx_model_file(
    train: &[Run],
    outputs: &[Output],
    orders: ArxOrders,
    divergence_factor: f64,
) -> Result<ModelFile, PredictorError> {
    let models = outputs
        .iter()
        .map(|&o| {
            Ok(StoredModel {
                model: identify::fit_arx(train, o, orders)?,
                metrics: Default::default(),
                origin: None,
            })
        })
        .collect::<Result<Vec<_>, PredictorError>>()?;
    let terminal_config = identify::arx_terminals(orders);
    Ok(ModelFile {
        kind: ModelKind::Arx,
        divergence_bounds: Some(training_bounds(&terminal_config, train)?),
        terminal_config,
        models,
        settings: to_json(&orders)?,
        divergence_factor,
    })
}

fn baseline(file: ModelFile) -> CraneFit {
    CraneFit {
        file,
        fronts: Vec::new(),
        earlier: Vec::new(),
        joint_polish: None,
    }
}

fn to_json(value: &impl serde::Serialize) -> Result<serde_json::Value, PredictorError> {
    serde_json::to_value(value).map_err(|e| PredictorError::InvalidSettings {
        reason: e.to_string(),
    })
}

/// The models of a baseline pair (position, sway) a file stores: both when coupled (each
/// needs the other to predict), else those of `outputs`; each of `origin`.
fn baseline_models(
    pair: [CraneModel; 2],
    outputs: &[Output],
    coupling: Coupling,
    origin: Option<Origin>,
) -> Vec<StoredModel> {
    let coupled = coupling == Coupling::Coupled;
    pair.into_iter()
        .filter(|m| coupled || outputs.contains(&m.output()))
        .map(|model| StoredModel {
            metrics: [("terms".to_string(), model.genes().len() as f64)].into(),
            model,
            origin,
        })
        .collect()
}

/// The evolution of `outputs` (a coupled pair together), and the file of the models to
/// store: the chosen ones, after the joint polish of a coupled pair, with a coupled single
/// model's partner.
fn fit_mggp(
    train: &[Run],
    validation: &[Run],
    outputs: &[Output],
    settings: &IdentifySettings,
    progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<CraneFit, PredictorError> {
    let (fronts, stored, earlier, joint_polish) = if outputs.len() == 2 {
        let pair = identify::identify_pair(train, validation, settings, progress)?;
        let models = pair.models.to_vec();
        (
            vec![pair.position, pair.sway],
            models,
            pair.earlier,
            Some(pair.joint_polish),
        )
    } else {
        let r = identify::identify(train, validation, outputs[0], settings, progress)?;
        let mut models = vec![r.chosen().model.clone()];
        models.extend(r.partner.clone());
        (vec![r], models, Vec::new(), None)
    };
    // A model whose objective is not finite predicts nothing useful: write nothing.
    for r in &fronts {
        let chosen = r.chosen();
        if !(chosen.one_step_mse.is_finite() && chosen.horizon_mse.is_finite()) {
            return Err(PredictorError::InvalidData {
                reason: format!(
                    "the chosen {} model has a non-finite objective (one-step MSE {}, horizon \
                     MSE {}): the training data do not give a usable model; nothing was \
                     written",
                    r.output, chosen.one_step_mse, chosen.horizon_mse
                ),
            });
        }
    }
    let models = stored
        .into_iter()
        .map(|model| {
            let mut metrics = BTreeMap::new();
            // A coupled single model's partner (not identified here) has no known origin.
            let mut origin = None;
            if let Some(r) = fronts.iter().find(|r| r.output == model.output()) {
                let chosen = r.chosen();
                origin = Some(chosen.origin);
                metrics.insert("one_step_mse".to_string(), chosen.one_step_mse);
                metrics.insert("horizon_mse".to_string(), chosen.horizon_mse);
                metrics.insert("horizon_theil".to_string(), chosen.horizon_theil);
                if let Some(v) = chosen.validation_horizon_mse {
                    metrics.insert("validation_horizon_mse".to_string(), v);
                }
                if let Some(v) = chosen.validation_horizon_theil {
                    metrics.insert("validation_horizon_theil".to_string(), v);
                }
            }
            StoredModel {
                model,
                metrics,
                origin,
            }
        })
        .collect();
    let file = ModelFile {
        kind: ModelKind::Mggp,
        terminal_config: settings.terminals.clone(),
        models,
        settings: to_json(settings)?,
        // Set by `fit_model_file`, as for every method.
        divergence_bounds: None,
        divergence_factor: settings.identify.horizon.divergence_factor,
    };
    Ok(CraneFit {
        file,
        fronts,
        earlier,
        joint_polish,
    })
}
