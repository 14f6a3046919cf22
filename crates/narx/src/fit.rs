//! What `narx fit` computes: one model file from training (and validation) runs, by MGGP
//! ([`mggp()`]), a least-squares ARX ([`arx`]), a FROLS polynomial NARX ([`frols`]) or a
//! median ensemble of any of them over a grid of lag sets ([`ensemble`]). Each returns the
//! file to save and what the command prints; nothing here prints or writes.
//!
//! # Examples
//! ```
//! use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
//! let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
//!                          vec![], Coupling::Uncoupled).unwrap();
//! // y(k) = 0.8·y(k-1) + 0.3·u(k-1) + 0.1
//! let u: Vec<f64> = (0..200).map(|k| (k as f64 * 0.7).sin()).collect();
//! let mut y = vec![0.0];
//! for k in 1..200 { y.push(0.8 * y[k - 1] + 0.3 * u[k - 1] + 0.1); }
//! let run = NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] };
//! let fit = narx::fit::arx(&spec, &[run], &[], 10.0).unwrap();
//! assert_eq!(fit.file.kind, narx::ModelKind::Arx);
//! assert!((fit.file.models[0].model.bias() - 0.1).abs() < 1e-9);
//! ```

use std::collections::BTreeMap;

use mggp::Model;
use mggp::narx::frols::{FrolsConfig, FrolsModel, fit_frols};
use mggp::narx::identify::{
    FrontMember, IdentifiedSystem, IdentifyConfig, Objective, Origin, ProgressFn, SelectionRule,
    identify_system,
};
use mggp::narx::{
    ArxChoice, ArxConfig, ArxGrid, DivergenceBounds, LagGrid, NarxError, NarxRun, NarxSpec,
    RefineReport, embed_model, select_arx,
};

use crate::error::Error;
use crate::model_file::{ModelKind, NarxModelFile, NarxStoredModel};

/// The settings for simulation-type use, scored by the free run (`narx fit --preset
/// free-run`): what benchmarks that score the free run need, where the defaults (the horizon
/// objective, P = 20, the P-step choice) were set on crane data. Over
/// [`IdentifyConfig::default()`]: the functions `add, sub, mul, aq, sqrt`, the free-run
/// objective, the parsimonious free-run choice, and the FROLS candidate
/// (`FrolsConfig::default()`) joining the final front: docs/CLI.md's first recipe, 0.343 V
/// free-run test RMS on Cascaded Tanks with lags `u = 1..5`, `y = 1..2`.
///
/// # Examples
/// ```
/// use mggp::narx::identify::{IdentifyConfig, Objective};
/// let c = narx::fit::free_run_preset();
/// assert_eq!(c.objective, Objective::FreeRun);
/// assert!(c.frols_candidate.is_some());
/// assert_eq!(c.mggp, IdentifyConfig::default().mggp);
/// ```
pub fn free_run_preset() -> IdentifyConfig {
    use gp_core::Symbol;
    IdentifyConfig {
        functions: vec![
            Symbol::Add,
            Symbol::Sub,
            Symbol::Mul,
            Symbol::Aq,
            Symbol::Sqrt,
        ],
        objective: Objective::FreeRun,
        selection: SelectionRule::ParsimoniousFreeRun,
        frols_candidate: Some(FrolsConfig::default()),
        ..IdentifyConfig::default()
    }
}

/// The result of [`mggp()`].
#[derive(Clone, Debug)]
pub struct MggpFit {
    /// The model file: the chosen models (refined jointly when coupled) with their metrics,
    /// the settings, the training runs' divergence bounds.
    pub file: NarxModelFile,
    /// The identification: every output's front and choice.
    pub system: IdentifiedSystem,
}

/// Identifies a model of every output of `spec` by MGGP (`mggp::narx::identify_system`)
/// and puts the chosen models in a model file.
///
/// # Errors
/// The pipeline's errors; [`Error::NonFinite`] when a chosen model's one-step MSE or
/// objective is not finite (it would predict nothing useful).
pub fn mggp(
    spec: &NarxSpec,
    train: &[NarxRun],
    validation: &[NarxRun],
    config: &IdentifyConfig,
    progress: Option<ProgressFn<'_>>,
) -> Result<MggpFit, Error> {
    let system = identify_system(spec, train, validation, config, &[], progress)?;
    let mut models = Vec::new();
    for (o, (found, model)) in system.outputs.iter().zip(&system.models).enumerate() {
        let c = found.chosen();
        let name = &spec.outputs()[o].name;
        check_finite(
            name,
            "chosen",
            &[
                ("one-step MSE", c.one_step_mse),
                ("objective", c.horizon_mse),
            ],
        )?;
        models.push(stored_member(o, c, model.clone()));
    }
    // Every output was identified on the same training runs, so every output's bounds are
    // those of `DivergenceBounds::from_runs(spec, train)`.
    let divergence_bounds = match system.outputs.first() {
        Some(found) => found.divergence_bounds.clone(),
        None => DivergenceBounds::from_runs(spec, train)?,
    };
    let settings = serde_json::to_value(config).map_err(|e| Error::InvalidSettings {
        reason: e.to_string(),
    })?;
    let file = NarxModelFile {
        kind: ModelKind::Mggp,
        spec: spec.clone(),
        sample_time: None,
        models,
        members: vec![],
        settings,
        divergence_bounds: Some(divergence_bounds),
        divergence_factor: config.horizon.divergence_factor,
    };
    Ok(MggpFit { file, system })
}

/// The model file entry of front member `member` of output `output`: `model` (the member's
/// own, or its jointly refined form in a coupled system) with the member's training metrics
/// and origin, as [`mggp()`] stores the chosen member.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::identify::{FrontMember, Origin};
/// let model = Model::new(vec![Tree::leaf(Symbol::Var(0))], 0.0, vec![1.0]);
/// let member = FrontMember {
///     model: model.clone(), complexity: 1, one_step_mse: 0.1, horizon_mse: 0.2,
///     validation_horizon_mse: None, horizon_theil: 0.3, validation_horizon_theil: None,
///     free_run_rms: 0.4, validation_free_run_rms: Some(0.5), origin: Origin::Evolved,
/// };
/// let stored = narx::fit::stored_member(0, &member, model);
/// assert_eq!(stored.origin, Some(Origin::Evolved));
/// assert_eq!(stored.metrics["validation_free_run_rms"], 0.5);
/// ```
pub fn stored_member(output: usize, member: &FrontMember, model: Model) -> NarxStoredModel {
    let mut metrics = BTreeMap::new();
    metrics.insert("horizon_mse".into(), member.horizon_mse);
    metrics.insert("horizon_theil".into(), member.horizon_theil);
    metrics.insert("free_run_rms".into(), member.free_run_rms);
    if let Some(v) = member.validation_free_run_rms {
        metrics.insert("validation_free_run_rms".into(), v);
    }
    NarxStoredModel {
        output,
        model,
        metrics,
        origin: Some(member.origin),
    }
}

/// The result of [`arx`].
#[derive(Clone, Debug)]
pub struct ArxFit {
    /// The model file (kind `arx`), over the specification of the chosen orders.
    pub file: NarxModelFile,
    /// The chosen orders and every candidate's score.
    pub choice: ArxChoice,
}

/// The ARX model with bias whose orders give the lowest free-run error on the validation
/// runs (the training runs when none are given): every `na ∈ 1..=` the largest output lag
/// and `nb ∈ 1..=` the largest input lag less the dead time plus one of `spec`, with the
/// delay `nk` its dead time ([`ArxGrid::up_to`], searched by [`select_arx`]: one QR per
/// output for the whole grid); of the orders within 1 % of the lowest, the fewest lags. It is
/// coupled when the specification is and predicts with `divergence_factor` (the
/// identification settings', usually [`mggp::narx::DEFAULT_DIVERGENCE_FACTOR`]).
///
/// # Errors
/// The ARX fit's errors; [`Error::NonFinite`] when the chosen orders' score is not finite.
pub fn arx(
    spec: &NarxSpec,
    train: &[NarxRun],
    validation: &[NarxRun],
    divergence_factor: f64,
) -> Result<ArxFit, Error> {
    let template = ArxConfig {
        coupling: spec.coupling(),
        bias: true,
        ..ArxConfig::paper()
    };
    let score_on = if validation.is_empty() {
        train
    } else {
        validation
    };
    let choice = select_arx(spec, train, score_on, &ArxGrid::up_to(spec), &template)?;
    let o = choice.config.orders;
    if let Some((_, score)) = choice.scores.iter().find(|(orders, _)| *orders == o) {
        let outputs: Vec<&str> = spec.outputs().iter().map(|c| c.name.as_str()).collect();
        check_finite(&outputs.join(", "), "ARX", &[("free-run NRMSE", *score)])?;
    }
    let arx_spec = choice.model.spec().clone();
    let models = choice
        .model
        .models()
        .iter()
        .enumerate()
        .map(|(output, model)| NarxStoredModel {
            output,
            model: model.clone(),
            metrics: BTreeMap::new(),
            origin: None,
        })
        .collect();
    let divergence_bounds = DivergenceBounds::from_runs(&arx_spec, train)?;
    let settings = serde_json::to_value(choice.config).map_err(|e| Error::InvalidSettings {
        reason: e.to_string(),
    })?;
    let file = NarxModelFile {
        kind: ModelKind::Arx,
        spec: arx_spec,
        sample_time: None,
        models,
        members: vec![],
        settings,
        divergence_bounds: Some(divergence_bounds),
        divergence_factor,
    };
    Ok(ArxFit { file, choice })
}

/// The result of [`frols`].
#[derive(Clone, Debug)]
pub struct FrolsFit {
    /// The model file (kind `frols`).
    pub file: NarxModelFile,
    /// The selection as fitted (its path of terms with their error reduction), before any
    /// polish.
    pub selection: FrolsModel,
    /// The polish's reports (one joint report when coupled, one per output otherwise);
    /// empty without a polish.
    pub polish: Vec<RefineReport>,
}

/// A FROLS polynomial NARX model over the specification's regressors; with `polish`, its
/// weights refined by the pipeline's polish solver (`LevenbergMarquardt::nielsen_v1`,
/// `polish.polish_iterations`) on that configuration's objective. It predicts with
/// `divergence_factor`.
///
/// # Errors
/// The FROLS fit's and the polish's errors; [`Error::NonFinite`] when a selected model's
/// one-step MSE, or the polished horizon cost, is not finite.
pub fn frols(
    spec: &NarxSpec,
    train: &[NarxRun],
    frols: &FrolsConfig,
    polish: Option<&IdentifyConfig>,
    divergence_factor: f64,
) -> Result<FrolsFit, Error> {
    let checked = frols.validate()?;
    let selection = fit_frols(spec, train, &checked)?;
    for o in selection.outputs() {
        check_finite(
            &spec.outputs()[o.output()].name,
            "FROLS",
            &[("one-step MSE", o.ls_mse())],
        )?;
    }
    let (fitted, reports) = match polish {
        None => (selection.clone(), Vec::new()),
        Some(config) => {
            let lm = mggp::narx::identify::HorizonSolver::Nielsen
                .solver()
                .with_max_iterations(config.polish_iterations.max(1));
            let objective = config.objective_on(spec, train, config.horizon.starts, None);
            let (polished, reports) = selection.polish(train, &objective, &lm)?;
            if let Some(c) = reports
                .iter()
                .map(|r| r.final_cost)
                .find(|c| !c.is_finite())
            {
                let outputs: Vec<&str> = spec.outputs().iter().map(|c| c.name.as_str()).collect();
                return Err(Error::NonFinite {
                    what: "polished FROLS".into(),
                    output: outputs.join(", "),
                    measure: "horizon cost".into(),
                    value: c,
                });
            }
            (polished, reports)
        }
    };
    let polish_cost: Vec<f64> = reports.iter().map(|r| r.final_cost).collect();
    let models: Vec<NarxStoredModel> = fitted
        .outputs()
        .iter()
        .map(|o| {
            let mut metrics = BTreeMap::new();
            metrics.insert("one_step_mse".into(), o.ls_mse());
            metrics.insert("terms".into(), o.terms().len() as f64);
            metrics.insert("candidates".into(), o.candidates() as f64);
            // Coupled: one joint report for all outputs; uncoupled: one per output.
            let cost = polish_cost.get(o.output()).or(polish_cost.first()).copied();
            if let Some(c) = cost {
                metrics.insert("polished_horizon_cost".into(), c);
            }
            NarxStoredModel {
                output: o.output(),
                model: o.model().clone(),
                metrics,
                origin: Some(Origin::Frols),
            }
        })
        .collect();
    let file = NarxModelFile {
        kind: ModelKind::Frols,
        spec: spec.clone(),
        sample_time: None,
        models,
        members: vec![],
        settings: serde_json::json!({
            "frols": frols,
            "polish": polish.map(|c| serde_json::json!({
                "objective": c.objective,
                "horizon": c.horizon,
                "polish_iterations": c.polish_iterations,
            })),
        }),
        divergence_bounds: Some(DivergenceBounds::from_runs(spec, train)?),
        divergence_factor,
    };
    Ok(FrolsFit {
        file,
        selection,
        polish: reports,
    })
}

/// The result of [`ensemble`].
#[derive(Debug)]
pub struct EnsembleFit {
    /// The model file of the median ensemble: the first member's file (kind, settings with
    /// the grid recorded as `ensemble_lags`) with every member's models embedded in the full
    /// specification.
    pub file: NarxModelFile,
    /// How many members the grid has.
    pub members: usize,
    /// The ensemble's free-run RMS after `skip` samples per output on the training runs and,
    /// when given, on the validation runs: `(what, one value per output or why there is
    /// none)`. A score the fits did not need never costs the fitted members: an error here is
    /// the command's to report, not the fit's.
    pub scores: Vec<(&'static str, Result<Vec<f64>, NarxError>)>,
}

/// Fits one model file per lag set of `grid` over `spec` with `fit` (called with the member's
/// index and specification, in grid order), embeds every member's models in `spec` and
/// returns the median ensemble (`mggp::narx::Ensemble`), scored free-run after `skip`
/// samples.
///
/// # Errors
/// The grid's errors (a channel it names that `spec` lacks, more than
/// `mggp::narx::MAX_GRID_MEMBERS` members), `fit`'s errors (with the member's number), and a
/// member whose models do not embed.
pub fn ensemble<E>(
    spec: &NarxSpec,
    grid: &LagGrid,
    train: &[NarxRun],
    validation: &[NarxRun],
    skip: usize,
    mut fit: impl FnMut(usize, &NarxSpec) -> Result<NarxModelFile, E>,
) -> Result<EnsembleFit, E>
where
    E: From<Error>,
{
    let member_specs = grid.specs(spec).map_err(Error::from)?;
    let mut first = None;
    let mut fitted = Vec::with_capacity(member_specs.len());
    for (i, member) in member_specs.iter().enumerate() {
        let file = fit(i, member)?;
        let embedded = file
            .models
            .iter()
            .map(|m| {
                Ok(NarxStoredModel {
                    model: embed_model(member, spec, m.output, &m.model)?,
                    ..m.clone()
                })
            })
            .collect::<Result<Vec<_>, NarxError>>()
            .map_err(Error::from)?;
        fitted.push(embedded);
        // The first member's file gives everything but the models.
        first.get_or_insert(file);
    }
    let mut fitted = fitted.into_iter();
    let (Some(first), Some(models)) = (first, fitted.next()) else {
        return Err(Error::InvalidSettings {
            reason: "an ensemble needs a member: the lag grid is empty".into(),
        }
        .into());
    };
    let mut settings = first.settings.clone();
    if let serde_json::Value::Object(map) = &mut settings {
        map.insert(
            "ensemble_lags".into(),
            grid.counts()
                .iter()
                .map(|(name, r)| serde_json::json!({"channel": name, "from": r.start(), "to": r.end()}))
                .collect(),
        );
    }
    let file = NarxModelFile {
        spec: spec.clone(),
        models,
        members: fitted.collect(),
        settings,
        divergence_bounds: Some(DivergenceBounds::from_runs(spec, train).map_err(Error::from)?),
        ..first
    };
    let ensemble = file.ensemble()?;
    let scores = [("training", train), ("validation", validation)]
        .into_iter()
        .filter(|(_, runs)| !runs.is_empty())
        .map(|(what, runs)| (what, ensemble.free_run_rms(runs, skip)))
        .collect();
    drop(ensemble);
    Ok(EnsembleFit {
        members: member_specs.len(),
        file,
        scores,
    })
}

/// Refuses a fitted model whose `values` (name, value) are not all finite: it predicts
/// nothing useful, and nothing is written.
fn check_finite(output: &str, what: &str, values: &[(&str, f64)]) -> Result<(), Error> {
    match values.iter().find(|(_, v)| !v.is_finite()) {
        Some(&(measure, value)) => Err(Error::NonFinite {
            what: what.into(),
            output: output.into(),
            measure: measure.into(),
            value,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_objectives_are_refused() {
        assert!(check_finite("y", "chosen", &[("a", 1.0), ("b", 0.0)]).is_ok());
        for v in [f64::NAN, f64::INFINITY] {
            let e = check_finite("y", "chosen", &[("a", 1.0), ("objective", v)])
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("the chosen model of y has a non-finite objective"),
                "{e}"
            );
            assert!(e.contains("nothing was written"), "{e}");
        }
    }
}
