//! Models of every output of a system, identified together ([`identify_system`]).

use std::time::{Duration, Instant};

use gp_core::Tree;

use super::{Identification, Identified, IdentifyConfig, Progress, ProgressFn};
use crate::model::Model;
use crate::narx::data::NarxRun;
use crate::narx::error::NarxError;
use crate::narx::objective::{HorizonConfig, HorizonObjective, refine_joint};
use crate::narx::spec::{Coupling, NarxSpec};

/// Models of every output, identified together.
#[derive(Clone, Debug)]
pub struct IdentifiedSystem {
    /// The last identification of each output (its front and choice), in output order.
    pub outputs: Vec<Identified>,
    /// The final models, in output order: the chosen members, refined jointly when coupled.
    pub models: Vec<Model>,
    /// Identifications run before the last of each output (coupled: the first pass of the
    /// outputs identified twice), in the order run.
    pub earlier: Vec<Identified>,
    /// The evolved-only models, in output order: each output's
    /// [`Identified::evolved_choice`], refined jointly when coupled — what the pipeline gives
    /// with the FROLS candidate and hybrids off (equal to `models` when they were off or not
    /// chosen), so a report can show what the evolution found by itself beside the choice.
    pub evolved: Vec<Model>,
    /// Wall time of the joint refinements (zero when uncoupled; a second one when a FROLS
    /// candidate or hybrid was chosen, for `evolved`).
    pub joint_polish: Duration,
}

/// Identifies a model of every output of `spec`.
///
/// Uncoupled: one independent [`Identification`] per output. Coupled: every output in turn
/// with the latest models of the others as partners (the [`super::linear_model`]s before an
/// output has been identified), then every output but the last again with the final
/// partners; finally all chosen models are refined jointly by LM on the objective of every
/// output (`polish_iterations` on the polish starts, each output's MSE relative to its own
/// before the refinement, `Σ_o J_o / J_o(start)`), kept if that lowers the joint cost. For
/// two outputs (a crane's position and sway) that is: position with a linear sway partner,
/// sway with that position model, position again with the chosen sway model, joint polish. A
/// good partner makes the search for the other output far more effective (on the crane
/// simulation plan the sway error at 10 steps halves against a linear partner). The FROLS
/// candidate and its hybrids ([`IdentifyConfig::frols_candidate`],
/// [`IdentifyConfig::frols_hybrids`]) join the front of each output's last identification
/// only, and a later identification takes as partner the output's evolved choice
/// ([`Identified::evolved_choice`]) even when a candidate was chosen: a partner of 30-odd genes
/// makes the next evolution's predictions several times dearer. The joint refinement then
/// pairs the chosen members. The earlier passes run a share of the generations,
/// [`IdentifyConfig::partner_budget`], and the final pass of an output identified before a
/// share of its own, [`IdentifyConfig::repeat_budget`].
///
/// `initial` gives more individuals for the initial population of output `j` at index `j`
/// (may be shorter than the outputs).
///
/// # Errors
/// As [`Identification::run`].
///
/// # Examples
/// ```
/// use mggp::narx::identify::{IdentifyConfig, identify_system};
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])],
///                          vec![Channel::new("a", [1]), Channel::new("b", [1])],
///                          vec![], Coupling::Coupled).unwrap();
/// let u: Vec<f64> = (0..150).map(|k| ((k * 29 % 13) as f64 - 6.0) / 6.0).collect();
/// let (mut a, mut b) = (vec![0.0; 150], vec![0.0; 150]);
/// for k in 1..150 {
///     a[k] = 0.5 * a[k - 1] + u[k - 1];
///     b[k] = 0.3 * b[k - 1] + 0.2 * a[k - 1] * a[k - 1];
/// }
/// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![a, b], constants: vec![] }];
/// let mut config = IdentifyConfig::default();
/// config.mggp.population_size = 20;
/// config.mggp.generations = 3;
/// config.horizon.horizon = 5;
/// let system = identify_system(&spec, &runs, &[], &config, &[], None).unwrap();
/// assert_eq!(system.models.len(), 2);
/// assert_eq!(system.earlier.len(), 1); // output 0 was identified twice
/// ```
pub fn identify_system(
    spec: &NarxSpec,
    train: &[NarxRun],
    validation: &[NarxRun],
    config: &IdentifyConfig,
    initial: &[Vec<Vec<Tree>>],
    mut progress: Option<ProgressFn<'_>>,
) -> Result<IdentifiedSystem, NarxError> {
    let mut report = |p: &Progress| {
        if let Some(f) = progress.as_mut() {
            f(p);
        }
    };
    config.validate()?;
    let n = spec.outputs().len();
    let extra = |o: usize| initial.get(o).cloned().unwrap_or_default();
    // An earlier pass only provides partners: without the FROLS candidate and its hybrids,
    // whose 30-odd genes would make every prediction of the next output's evolution several
    // times dearer (a coupled crane pair took 87 % longer with them in every pass).
    let mut partner_config = config.clone();
    partner_config.frols_candidate = None;
    partner_config.frols_hybrids = 0;
    partner_config.mggp.generations = config.partner_generations();
    // An output identified a second time starts with good partners; its own budget.
    let mut repeat_config = config.clone();
    repeat_config.mggp.generations = config.repeat_generations();
    let identify = |o: usize,
                    partners: Option<Vec<(usize, Model)>>,
                    config: &IdentifyConfig,
                    report: &mut dyn FnMut(&Progress)|
     -> Result<Identified, NarxError> {
        let mut id = Identification::new(spec, train, o, config)
            .validation(validation)
            .initial_individuals(extra(o))
            .progress(report);
        if let Some(p) = partners {
            id = id.partners(p);
        }
        id.run()
    };
    if spec.coupling() == Coupling::Uncoupled {
        let outputs = (0..n)
            .map(|o| identify(o, None, config, &mut report))
            .collect::<Result<Vec<_>, _>>()?;
        let models = outputs.iter().map(|i| i.chosen().model.clone()).collect();
        let evolved = outputs
            .iter()
            .map(|i| i.evolved_choice(config.selection).model.clone())
            .collect();
        return Ok(IdentifiedSystem {
            outputs,
            models,
            evolved,
            earlier: Vec::new(),
            joint_polish: Duration::ZERO,
        });
    }
    // The latest model of each output; the linear model stands in until it is identified.
    let mut latest: Vec<Option<Model>> = vec![None; n];
    let partners_of = |o: usize, latest: &[Option<Model>]| {
        (0..n)
            .filter(|&p| p != o)
            .map(|p| {
                let m = match &latest[p] {
                    Some(m) => m.clone(),
                    None => super::linear_model(spec, train, p)?,
                };
                Ok((p, m))
            })
            .collect::<Result<Vec<_>, NarxError>>()
    };
    let mut last: Vec<Option<Identified>> = vec![None; n];
    let mut earlier = Vec::new();
    let order: Vec<usize> = (0..n).chain(0..n.saturating_sub(1)).collect();
    for (i, &o) in order.iter().enumerate() {
        let pass_config = if order[i + 1..].contains(&o) {
            &partner_config
        } else if order[..i].contains(&o) {
            &repeat_config
        } else {
            config
        };
        let id = identify(o, Some(partners_of(o, &latest)?), pass_config, &mut report)?;
        latest[o] = Some(id.evolved_choice(config.selection).model.clone());
        if let Some(previous) = last[o].replace(id) {
            earlier.push(previous);
        }
    }
    let outputs: Vec<Identified> = last.into_iter().flatten().collect();
    let t0 = Instant::now();
    let mut models: Vec<Model> = outputs.iter().map(|i| i.chosen().model.clone()).collect();
    let all_evolved = outputs
        .iter()
        .all(|i| i.chosen == super::partner_index(&i.front, i.chosen, config.selection));
    let mut evolved: Vec<Model> = outputs
        .iter()
        .map(|i| i.evolved_choice(config.selection).model.clone())
        .collect();
    if config.polish_iterations > 0 {
        joint_polish(spec, train, config, &mut models)?;
        if !all_evolved {
            joint_polish(spec, train, config, &mut evolved)?;
        }
    }
    if all_evolved {
        evolved.clone_from(&models);
    }
    Ok(IdentifiedSystem {
        outputs,
        models,
        evolved,
        earlier,
        joint_polish: t0.elapsed(),
    })
}

/// Refines `models` (one per output, in output order) jointly, each output's error relative
/// to its own at the start, so that a relative gain counts alike in all. Weighing by the
/// inverse variance of the data instead made a crane stand's position error 80 times worse
/// for sway 1.8 times better: a trolley that travels metres has a large variance and a small
/// prediction error.
fn joint_polish(
    spec: &NarxSpec,
    train: &[NarxRun],
    config: &IdentifyConfig,
    models: &mut [Model],
) -> Result<(), NarxError> {
    let outputs: Vec<usize> = (0..models.len()).collect();
    let pair = models.to_vec();
    let slots: Vec<(usize, &Model)> = pair.iter().enumerate().collect();
    let horizon = config.objective_on(
        spec,
        train,
        config.polish_starts,
        config.run_weights(spec, train, train, &outputs, true)?,
    );
    let start: Vec<f64> = pair.iter().flat_map(Model::parameters).collect();
    let before = HorizonObjective::joint(spec, train, &slots, &horizon)?.mse_per_output(&start);
    if before.iter().all(|j| j.is_finite() && *j > 0.0) {
        let horizon = HorizonConfig {
            output_weights: Some(before.iter().map(|j| 1.0 / j).collect()),
            ..horizon
        };
        let objective = HorizonObjective::joint(spec, train, &slots, &horizon)?;
        let lm = config
            .solver
            .solver()
            .with_max_iterations(config.polish_iterations);
        let (refined, _) = refine_joint(&pair, &objective, &lm)?;
        for (m, r) in models.iter_mut().zip(&refined) {
            m.set_parameters(r.bias(), r.weights());
        }
    }
    Ok(())
}
