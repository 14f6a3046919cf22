//! The paper's identification pipeline (§2) for cranes: the presets of Tables 2 and 6, the
//! physics individuals, and the mapping of crane runs and models onto the generic pipeline
//! [`mggp::narx::identify`], which does the work (evolution, polish, choice, run weights,
//! coupled identification with partners and the joint polish).
//!
//! [`identify`] identifies one output, [`identify_with_partner`] one coupled output with a
//! given partner, [`identify_pair`] both outputs. The ARX baseline ([`fit_arx`],
//! [`fit_arx_pair`]) goes through the same prediction and metrics code ([`evaluate`]).

use std::time::Duration;

use crane_model::Run;
use gp_core::Tree;
use mggp::Model;
use mggp::narx::frols::FrolsConfig;
use mggp::narx::identify::{
    self as generic, ConstantTuning, Identification, IdentifyConfig, OutputSettings,
};
use mggp::narx::{
    ArxConfig, ArxOrders, MetricsSummary, Predictor, RefineFilter, RefineOrder, StartSelection,
};
use serde::{Deserialize, Serialize};

use crate::error::PredictorError;
use crate::model::CraneModel;
use crate::physics::physics_individual;
use crate::runs::{channel, narx_runs, narx_spec};
use crate::terminals::{Coupling, Output, TerminalConfig};

pub use mggp::narx::identify::{
    HORIZON_MSE_PARSIMONY_TOLERANCE, MIN_EFFECTIVE_RUNS, Objective, Origin, PARSIMONY_TOLERANCE,
    RunWeighting, SelectionRule, Timings, choose,
};

/// A member of a crane model's final front: the crane model and its scores.
pub type FrontMember = generic::FrontMember<CraneModel>;

/// Settings of [`identify`]: the crane's terminal set, the generic pipeline's settings, and
/// whether the physics individual joins the initial population. The paper's Tables 2 and 6
/// by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdentifySettings {
    /// The terminal set (lags, coupling, run constants).
    pub terminals: TerminalConfig,
    /// The pipeline's settings: GP engine (and its RNG seed), horizon, LM budgets, choice,
    /// run weighting per output (position, sway).
    pub identify: IdentifyConfig,
    /// Whether the [`physics_individual`] joins the initial population (beyond the paper).
    pub physics_individual: bool,
    /// The per-output settings of uncoupled identifications, in place of
    /// `identify.outputs` when not empty ([`IdentifySettings::pipeline`]): an uncoupled
    /// model must rebuild the trolley's motion from the input lags, through the filters the
    /// lag expansion creates, where a coupled one reads it from the position lags. Empty:
    /// `identify.outputs` for both couplings.
    pub uncoupled_outputs: Vec<OutputSettings>,
}

impl Default for IdentifySettings {
    fn default() -> Self {
        IdentifySettings::simulation()
    }
}

impl IdentifySettings {
    /// Table 2 (simulation): population 200, 100 generations, P = 20 (the defaults of
    /// `MggpConfig` and `HorizonConfig`), terminal set `u(k-1..k-5)`, `y(k-1..k-3)`, `m`, `g`,
    /// `1/l`, `ts`; evolution on 10 % of the starts in segments of 50; the seed of both
    /// command lines and of `cargo xtask reproduce` (`MggpConfig::default().seed`).
    ///
    /// Beyond the paper, each tuned on crane data (figures: `docs/bench-records/`):
    /// * LM refines only candidates whose one-step MSE is at most `1e-3` of the target's
    ///   variance (a plain ARX already reaches about `1e-6` for position and `1e-4` for
    ///   sway), at most four per generation;
    /// * the linear and the physics individuals join the initial population;
    /// * parents are chosen by ε-lexicase (`mggp.lexicase` 1) over the horizon MSE in 4
    ///   windows of time of each training run (`case_windows`), and the coupled pair's two
    ///   position passes run half the generations each: the first only partners sway's
    ///   evolution (`partner_budget`), the second starts from the final sway partner
    ///   (`repeat_budget`) (`docs/bench-records/2026-12-25-lexicase-presets.md`);
    /// * sway's identifications alone (`outputs[1]`) run the coefficient levers: one-step
    ///   refine order, lag expansion 0.1 and a local search of 5 LM iterations on at most 512
    ///   rows over every constant. With the cubic gene of the [`physics_individual`], the
    ///   evolved-only coupled pair (8 genes each) then beats coupled FROLS in every cell on
    ///   seeds 1–3 of the maximin design and on the plain design, and the uncoupled
    ///   evolved-only sway error falls from 0.0107 / 0.0089 to 0.0058 / 0.0071 (Theil at
    ///   10 / 20 steps, seeds 1–3; FROLS 0.0055 / 0.0066), for up to 1.2× the pair's time
    ///   (`docs/bench-records/2026-12-25-physics-cubic.md`);
    /// * uncoupled, sway's constants are also tuned on the horizon objective in the final
    ///   polish (`uncoupled_outputs`): the evolved-only sway error fell on every one of
    ///   seeds 1–5 at 10 steps and on four at 20 steps, from 0.00570 / 0.00690 to
    ///   0.00555 / 0.00676 (means), for 2.8 s more on seed 1's 29 s fit. On the coupled
    ///   pair the same tuning made seed 2 lose to coupled FROLS by 0.2–0.8 %, so coupled
    ///   sway stays untuned (`docs/bench-records/2026-12-25-exact-constant-sensitivities.md`);
    /// * the polished degree-3 FROLS model joins the final front as a candidate
    ///   (`frols_candidate`): without it coupled sway lost to FROLS by 12–14 % at the paper's
    ///   budget (`docs/bench-records/2026-12-17-frols-candidate.md`), and so does one hybrid
    ///   of its terms with the genes of the most accurate evolved member (`frols_hybrids`;
    ///   `docs/bench-records/2026-12-17-frols-hybrid.md`);
    /// * the runs are weighed per output: position `Auto` (balanced when uncoupled), sway
    ///   `Pooled`. *Position:* without sway lags, its error is dominated by the load
    ///   reaction `m g α`, which the model cannot see and which grows with the load;
    ///   balancing raised the ratio to ARX at 20 steps from 0.89 to 0.97–1.07 in six runs.
    ///   Balancing coupled position cost the sway it partners (coupled sway at 10 / 20
    ///   steps 29.8 / 30.2, against 38.7–43.0 / 48.1–52.9 pooled). *Sway:* the reference
    ///   ARX predicts sway 20–40 times worse than the models found, so it is no yardstick.
    pub fn simulation() -> IdentifySettings {
        // The paper's GP settings, P = 20 and the number of members polished are
        // `IdentifyConfig::default()`'s (their one home); the preset sets only what differs.
        // The LM budget during evolution stays the one the crane tables and the coupled
        // pair's time were measured with: 4 candidates of each generation, lowest screened
        // error first, 10 iterations each. The generic default's 40 of 5, set on Cascaded
        // Tanks, lowers the evolved-only sway Theil by only 1 % / 5 % (10 / 20 steps, mean of
        // seeds 1–5) for 3.5× the fit's time (docs/bench-records/2026-12-24-refine-budget.md).
        let mut identify = IdentifyConfig {
            refine_per_generation: 4,
            refine_order: RefineOrder::Screened,
            lm_iterations: 10,
            filter: RefineFilter::OneStepNmseBelow(1e-3),
            polish_iterations: 20,
            frols_candidate: Some(FrolsConfig::default()),
            frols_hybrids: 1,
            run_weighting: vec![RunWeighting::Auto, RunWeighting::Pooled],
            case_windows: 4,
            partner_budget: 0.5,
            repeat_budget: 0.5,
            outputs: vec![OutputSettings::default(), sway_levers()],
            ..IdentifyConfig::default()
        };
        identify.mggp.lexicase = 1.0;
        identify.horizon.starts = StartSelection::Subsample {
            segment_len: 50,
            fraction: 0.1,
            seed: 0,
        };
        IdentifySettings {
            terminals: TerminalConfig::simulation(),
            identify,
            physics_individual: true,
            uncoupled_outputs: vec![
                OutputSettings::default(),
                OutputSettings {
                    tune_constants: Some(ConstantTuning::Polish),
                    ..sway_levers()
                },
            ],
        }
    }

    /// Table 6 (lab stand): as [`IdentifySettings::simulation`] with `u(k-5..k-9)`.
    pub fn stand() -> IdentifySettings {
        IdentifySettings {
            terminals: TerminalConfig::stand(),
            ..IdentifySettings::simulation()
        }
    }

    /// A named preset: `simulation` or `stand`.
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] for another name.
    pub fn preset(name: &str) -> Result<IdentifySettings, PredictorError> {
        match name {
            "simulation" | "sim" => Ok(IdentifySettings::simulation()),
            "stand" => Ok(IdentifySettings::stand()),
            other => Err(PredictorError::InvalidSettings {
                reason: format!("unknown preset `{other}`, expected `simulation` or `stand`"),
            }),
        }
    }

    /// The prediction horizon `P`.
    pub fn horizon(&self) -> usize {
        self.identify.horizon.horizon
    }

    /// Sets the same run weighting for both outputs.
    pub fn set_run_weighting(&mut self, weighting: RunWeighting) {
        self.identify.run_weighting = vec![weighting];
    }

    /// The pipeline's settings for the terminal set's coupling: `identify`, with
    /// `uncoupled_outputs` in place of its per-output entries when the terminal set is
    /// uncoupled and `uncoupled_outputs` is not empty.
    ///
    /// # Examples
    /// ```
    /// use crane_predictor::{ConstantTuning, Coupling, IdentifySettings};
    /// let mut settings = IdentifySettings::simulation();
    /// assert_eq!(settings.pipeline().for_output(1).tune_constants, ConstantTuning::Polish);
    /// settings.terminals.coupling = Coupling::Coupled;
    /// assert_eq!(settings.pipeline().for_output(1).tune_constants, ConstantTuning::Off);
    /// ```
    pub fn pipeline(&self) -> IdentifyConfig {
        if self.terminals.coupling == Coupling::Uncoupled && !self.uncoupled_outputs.is_empty() {
            self.uncoupled_pipeline()
        } else {
            self.identify.clone()
        }
    }

    /// `identify` with `uncoupled_outputs` as its per-output entries.
    fn uncoupled_pipeline(&self) -> IdentifyConfig {
        IdentifyConfig {
            outputs: self.uncoupled_outputs.clone(),
            ..self.identify.clone()
        }
    }

    /// Checks the settings.
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] naming the field, or the pipeline's config error.
    pub fn validate(&self) -> Result<(), PredictorError> {
        self.terminals.validate()?;
        self.identify.validate()?;
        // Checked whatever the coupling: `--coupled` may be flipped over the same file.
        if !self.uncoupled_outputs.is_empty() {
            self.uncoupled_pipeline()
                .validate()
                .map_err(|e| PredictorError::InvalidSettings {
                    reason: format!("uncoupled_outputs: {e}"),
                })?;
        }
        Ok(())
    }

    /// The initial individuals of `output` beyond the generic ones.
    fn individuals(&self, output: Output) -> Result<Vec<Vec<Tree>>, PredictorError> {
        if !self.physics_individual {
            return Ok(Vec::new());
        }
        let genes = physics_individual(&self.terminals, output, self.identify.mggp.max_genes)?;
        Ok(if genes.is_empty() {
            Vec::new()
        } else {
            vec![genes]
        })
    }
}

/// The coefficient levers of the presets' sway identifications: candidates refined in the
/// order of their one-step fit, lag expansion (a lag becomes a filter over its channel's
/// lags, probability 0.1 per offspring) and LM on every constant of each new individual (5
/// iterations on at most 512 rows). With them the evolution tunes the filters over the sway
/// and input lags scaled by `1/l` that the pendulum's equation holds
/// (`docs/bench-records/2026-12-25-physics-cubic.md`). 10 iterations on 2,048 rows, the
/// local search's default, fitted seed 1's coupled sway model better still, but on seed 1
/// the full preset's pair took 11 % longer and its chosen position model was 1.7–1.9× less
/// accurate.
fn sway_levers() -> OutputSettings {
    OutputSettings {
        refine_order: Some(RefineOrder::OneStep),
        lag_expansion: Some(0.1),
        local_search: Some(mggp::LocalSearch {
            iterations: 5,
            max_rows: 512,
        }),
        tune_constants: None,
    }
}

/// The result of [`identify`].
#[derive(Clone, Debug)]
pub struct Identified {
    /// The output identified.
    pub output: Output,
    /// The final front, by increasing complexity.
    pub front: Vec<FrontMember>,
    /// Index in `front` of the chosen model.
    pub chosen: usize,
    /// The fixed model of the other output the front was scored with (coupled models only).
    pub partner: Option<CraneModel>,
    /// Generations run.
    pub generations: usize,
    /// Where the time went.
    pub timings: Timings,
    /// The FROLS candidate's selection path at least-squares weights, one member per prefix
    /// (empty without a FROLS candidate): [`mggp::narx::identify::Identified::frols_path`].
    pub frols_path: Vec<FrontMember>,
}

impl Identified {
    /// The chosen member.
    pub fn chosen(&self) -> &FrontMember {
        &self.front[self.chosen]
    }

    /// Index in `front` of the *evolved-only* choice ([`mggp::narx::identify::partner_index`]):
    /// `chosen` when the chosen member is evolved, else the member `rule` (the settings'
    /// [`IdentifyConfig::selection`]) chooses among the evolved ones. The FROLS candidate and
    /// its hybrids join the front after the evolution and never displace an evolved member,
    /// so this is what the same pipeline chooses with them off.
    ///
    /// # Examples
    /// ```no_run
    /// use crane_model::paper::SimulationPlan;
    /// use crane_predictor::{IdentifySettings, Origin, Output, identify};
    /// let data = SimulationPlan::default().generate(1).unwrap();
    /// let train: Vec<_> = data.train().cloned().collect();
    /// let settings = IdentifySettings::simulation();
    /// let found = identify(&train, &[], Output::Sway, &settings, None).unwrap();
    /// let evolved = &found.front[found.evolved_index(settings.identify.selection)];
    /// assert_eq!(evolved.origin, Origin::Evolved);
    /// ```
    pub fn evolved_index(&self, rule: SelectionRule) -> usize {
        generic::partner_index(&self.front, self.chosen, rule)
    }

    /// The evolved-only choice: the member at [`Identified::evolved_index`].
    pub fn evolved_choice(&self, rule: SelectionRule) -> &FrontMember {
        &self.front[self.evolved_index(rule)]
    }

    /// The generic result as crane models over `terminals`.
    fn of(
        found: generic::Identified,
        terminals: &TerminalConfig,
    ) -> Result<Identified, PredictorError> {
        let output = Output::from_index(found.output);
        let wrap = |o: Output, m: Model| CraneModel::from_model(o, terminals.terminals(o), m);
        let members = |ms: Vec<generic::FrontMember>| {
            ms.into_iter()
                .map(|m| {
                    let model = wrap(output, m.model.clone())?;
                    Ok(m.with_model(model))
                })
                .collect::<Result<Vec<_>, PredictorError>>()
        };
        let front = members(found.front)?;
        let frols_path = members(found.frols_path)?;
        let partner = found
            .partners
            .into_iter()
            .next()
            .map(|(c, m)| wrap(Output::from_index(c), m))
            .transpose()?;
        Ok(Identified {
            output,
            front,
            chosen: found.chosen,
            partner,
            generations: found.generations,
            timings: found.timings,
            frols_path,
        })
    }
}

/// Progress of [`identify`], reported after every generation.
pub type Progress = generic::Progress;

/// The linear model of `output` over a terminal set: one gene per lagged input and output
/// terminal (run constants left out), bias and weights by one-step least squares. It is the
/// default partner of coupled identification, an ARX model with the terminal set's lags.
///
/// # Errors
/// Runs that do not fit the terminal set.
///
/// # Examples
/// ```
/// use crane_model::paper::SimulationPlan;
/// use crane_predictor::linear_model;
/// use crane_predictor::{Coupling, Output, TerminalConfig};
/// let data = SimulationPlan { samples: 300, ..SimulationPlan::default() }.generate(1).unwrap();
/// let train: Vec<_> = data.train().cloned().collect();
/// let terminals = TerminalConfig { coupling: Coupling::Coupled, ..TerminalConfig::simulation() };
/// let x = linear_model(&train, Output::Position, &terminals).unwrap();
/// assert_eq!(x.genes().len(), 5 + 3 + 3); // u(k-1..5), x(k-1..3), alpha(k-1..3)
/// ```
pub fn linear_model(
    train: &[Run],
    output: Output,
    terminals: &TerminalConfig,
) -> Result<CraneModel, PredictorError> {
    let spec = narx_spec(terminals)?;
    let runs = narx_runs(train, terminals)?;
    let model = generic::linear_model(&spec, &runs, channel(output))?;
    CraneModel::from_model(output, terminals.terminals(output), model)
}

/// Identifies a model of `output` from training runs (paper §2; see the module docs).
///
/// `validation` runs only score the final front for the choice; they may be empty. With a
/// coupled terminal set the candidates are scored with the [`linear_model`] of the other
/// output as their partner (use [`identify_with_partner`] to give another, or
/// [`identify_pair`] for both outputs).
///
/// # Errors
/// Invalid settings, runs that do not fit the terminal set, or errors of the pipeline.
pub fn identify(
    train: &[Run],
    validation: &[Run],
    output: Output,
    settings: &IdentifySettings,
    progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<Identified, PredictorError> {
    let partner = match settings.terminals.coupling {
        Coupling::Uncoupled => None,
        Coupling::Coupled => Some(linear_model(train, output.other(), &settings.terminals)?),
    };
    identify_with_partner(
        train,
        validation,
        output,
        partner.as_ref(),
        settings,
        progress,
    )
}

/// As [`identify`], with the model of the other output that coupled candidates are iterated
/// with (`None` for an uncoupled terminal set).
///
/// # Errors
/// As [`identify`]; [`PredictorError::InvalidSettings`] when a coupled terminal set has no
/// partner, an uncoupled one has one, or the partner predicts `output` or uses other
/// terminals.
pub fn identify_with_partner(
    train: &[Run],
    validation: &[Run],
    output: Output,
    partner: Option<&CraneModel>,
    settings: &IdentifySettings,
    progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<Identified, PredictorError> {
    settings.validate()?;
    check_partner(settings, output, partner)?;
    let spec = narx_spec(&settings.terminals)?;
    let runs = narx_runs(train, &settings.terminals)?;
    let val_runs = narx_runs(validation, &settings.terminals)?;
    let partners = partner
        .map(|p| vec![(channel(p.output()), p.model().clone())])
        .unwrap_or_default();
    let config = settings.pipeline();
    let mut id = Identification::new(&spec, &runs, channel(output), &config)
        .validation(&val_runs)
        .partners(partners)
        .initial_individuals(settings.individuals(output)?);
    if let Some(p) = progress {
        id = id.progress(p);
    }
    Identified::of(id.run()?, &settings.terminals)
}

/// Whether `partner` fits a model of `output` under `settings`: none when uncoupled, one of
/// the other output over the same terminal set when coupled.
fn check_partner(
    settings: &IdentifySettings,
    output: Output,
    partner: Option<&CraneModel>,
) -> Result<(), PredictorError> {
    let invalid = |reason: String| Err(PredictorError::InvalidSettings { reason });
    match (settings.terminals.coupling, partner) {
        (Coupling::Uncoupled, Some(_)) => {
            return invalid("an uncoupled model needs no partner model".into());
        }
        (Coupling::Coupled, None) => {
            return invalid(format!(
                "a coupled {output} model needs a partner model of the {}",
                output.other()
            ));
        }
        (Coupling::Coupled, Some(p)) => {
            if p.output() != output.other() {
                return invalid(format!(
                    "the partner of a {output} model must predict the {}, not the {}",
                    output.other(),
                    p.output()
                ));
            }
            if p.terminals() != settings.terminals.terminals(p.output()).as_slice() {
                return invalid(
                    "the partner model's terminals differ from the terminal set".into(),
                );
            }
        }
        (Coupling::Uncoupled, None) => {}
    }
    Ok(())
}

/// Models of both outputs, identified together.
#[derive(Clone, Debug)]
pub struct IdentifiedPair {
    /// The position identification (its front and choice).
    pub position: Identified,
    /// The sway identification.
    pub sway: Identified,
    /// The final models, position then sway: the chosen members, refined jointly when
    /// coupled.
    pub models: [CraneModel; 2],
    /// The *evolved-only* models, position then sway: each output's
    /// [`Identified::evolved_choice`], refined jointly when coupled — what the pipeline gives
    /// with the FROLS candidate and hybrids off; equal to `models` when neither output chose
    /// a candidate ([`mggp::narx::identify::IdentifiedSystem::evolved`]).
    pub evolved: [CraneModel; 2],
    /// Wall time of the joint refinement (zero when uncoupled).
    pub joint_polish: Duration,
    /// Where the time of the identifications before the last of each output went (coupled:
    /// the first position pass), in the order run.
    pub earlier: Vec<(Output, Timings)>,
}

/// Identifies models of both outputs ([`mggp::narx::identify::identify_system`]).
///
/// Uncoupled: two independent identifications. Coupled, in three evolutions: position with
/// the [`linear_model`] of sway as partner (only to serve as sway's partner), then sway with
/// that position model, then position again with the chosen sway model (its evolved choice
/// when the FROLS candidate or a hybrid is chosen, [`mggp::narx::identify::partner_index`]);
/// finally both chosen models are refined jointly by LM on the horizon objective of both
/// outputs, each output's MSE relative to its own before the refinement.
///
/// # Errors
/// As [`identify`].
pub fn identify_pair(
    train: &[Run],
    validation: &[Run],
    settings: &IdentifySettings,
    progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<IdentifiedPair, PredictorError> {
    settings.validate()?;
    let spec = narx_spec(&settings.terminals)?;
    let runs = narx_runs(train, &settings.terminals)?;
    let val_runs = narx_runs(validation, &settings.terminals)?;
    let initial = Output::ALL
        .iter()
        .map(|&o| settings.individuals(o))
        .collect::<Result<Vec<_>, _>>()?;
    let system = generic::identify_system(
        &spec,
        &runs,
        &val_runs,
        &settings.pipeline(),
        &initial,
        progress,
    )?;
    let earlier = system
        .earlier
        .into_iter()
        .map(|e| (Output::ALL[e.output], e.timings))
        .collect();
    let t = &settings.terminals;
    let mut outputs = system.outputs.into_iter();
    let (Some(position), Some(sway)) = (outputs.next(), outputs.next()) else {
        unreachable!("a crane specification has two outputs");
    };
    let pair = |models: Vec<Model>| -> Result<[CraneModel; 2], PredictorError> {
        let [x, a]: [Model; 2] = models.try_into().map_err(|_| PredictorError::InvalidData {
            reason: "expected two models".into(),
        })?;
        Ok([
            CraneModel::from_model(Output::Position, t.terminals(Output::Position), x)?,
            CraneModel::from_model(Output::Sway, t.terminals(Output::Sway), a)?,
        ])
    };
    Ok(IdentifiedPair {
        position: Identified::of(position, t)?,
        sway: Identified::of(sway, t)?,
        models: pair(system.models)?,
        evolved: pair(system.evolved)?,
        joint_polish: system.joint_polish,
        earlier,
    })
}

/// The run weights of [`RunWeighting::Balanced`] for `output`'s model
/// ([`mggp::narx::identify::run_weights`] on crane runs): the reference ARX models
/// ([`mggp::narx::identify::reference_arx_orders`], with the terminal set's coupling) fitted on `train`, each run
/// of `runs` weighed by the inverse of the reference's horizon MSE on it, tempered, mean 1.
///
/// # Errors
/// Runs that do not fit the terminal set, or a failed reference fit.
///
/// # Examples
/// ```
/// use crane_model::paper::SimulationPlan;
/// use crane_predictor::run_weights;
/// use crane_predictor::{Output, TerminalConfig};
/// let data = SimulationPlan { samples: 300, ..SimulationPlan::default() }.generate(1).unwrap();
/// let train: Vec<_> = data.train().cloned().collect();
/// let w = run_weights(&train, &train, Output::Position, &TerminalConfig::simulation(), 20).unwrap();
/// assert_eq!(w.len(), train.len());
/// assert!((w.iter().sum::<f64>() / w.len() as f64 - 1.0).abs() < 1e-12);
/// ```
pub fn run_weights(
    train: &[Run],
    runs: &[Run],
    output: Output,
    terminals: &TerminalConfig,
    horizon: usize,
) -> Result<Vec<f64>, PredictorError> {
    let spec = narx_spec(terminals)?;
    Ok(generic::run_weights(
        &spec,
        &narx_runs(train, terminals)?,
        &narx_runs(runs, terminals)?,
        channel(output),
        horizon,
    )?)
}

/// The ARX baseline (eqs. 13–14) of `output` by least squares, with orders `na`, `nb` and
/// delay `nk` (the paper: 2, 2, 1, no bias), uncoupled; the model's terminals are the ARX
/// terminal set ([`arx_terminals`]).
///
/// # Errors
/// Runs that do not fit, or errors of the least-squares fit.
pub fn fit_arx(
    train: &[Run],
    output: Output,
    orders: ArxOrders,
) -> Result<CraneModel, PredictorError> {
    let config = ArxConfig {
        orders,
        ..ArxConfig::paper()
    };
    let [x, a] = fit_arx_pair(train, &config)?;
    Ok(match output {
        Output::Position => x,
        Output::Sway => a,
    })
}

/// ARX models of both outputs (position, sway) with any [`ArxConfig`]: orders, delay, bias,
/// and coupling (coupled, each model also sees the other output's lags `1..na`, and the two
/// are predicted jointly). Their terminals are [`arx_terminal_config`]`(config)`.
///
/// # Errors
/// Runs that do not fit, or errors of the least-squares fit.
///
/// # Examples
/// ```
/// use crane_model::paper::SimulationPlan;
/// use crane_predictor::{arx_terminal_config, evaluate, fit_arx_pair};
/// use mggp::narx::{ArxConfig, Coupling};
/// let data = SimulationPlan { samples: 300, ..SimulationPlan::default() }.generate(2).unwrap();
/// let train: Vec<_> = data.train().cloned().collect();
/// let test: Vec<_> = data.test().cloned().collect();
/// let config = ArxConfig { coupling: Coupling::Coupled, ..ArxConfig::paper() };
/// let [x, alpha] = fit_arx_pair(&train, &config).unwrap();
/// assert_eq!(alpha.genes().len(), 2 + 2 + 2); // u(k-1..2), x(k-1..2), alpha(k-1..2)
/// let table = evaluate(&[&x, &alpha], &arx_terminal_config(&config), &test, &[10]).unwrap();
/// assert_eq!(table.len(), 2);
/// ```
pub fn fit_arx_pair(train: &[Run], config: &ArxConfig) -> Result<[CraneModel; 2], PredictorError> {
    let terminals = arx_terminal_config(config);
    let spec = narx_spec(&terminals)?;
    let runs = narx_runs(train, &terminals)?;
    let arx = mggp::narx::fit_arx(&spec, &runs, config)?;
    let model = |o: Output| {
        CraneModel::from_model(o, terminals.terminals(o), arx.models()[channel(o)].clone())
    };
    Ok([model(Output::Position)?, model(Output::Sway)?])
}

/// The polynomial NARX baseline of both outputs by FROLS ([`mggp::narx::frols`]) over
/// `terminals`' regressors, with least-squares weights: the classical identifier the MGGP
/// models are measured against. With [`Coupling::Coupled`] each output's candidates hold the
/// lags of both outputs and the two models are iterated jointly.
///
/// # Errors
/// Terminals or runs that do not fit; FROLS's errors (bad settings, non-finite products).
///
/// # Examples
/// ```
/// use crane_model::paper::SimulationPlan;
/// use crane_predictor::{evaluate, fit_frols_pair};
/// use crane_predictor::{Coupling, TerminalConfig};
/// use mggp::narx::frols::FrolsConfig;
/// let data = SimulationPlan { samples: 300, ..SimulationPlan::default() }.generate(1).unwrap();
/// let train: Vec<_> = data.train().cloned().collect();
/// let test: Vec<_> = data.test().cloned().collect();
/// let terminals = TerminalConfig { coupling: Coupling::Coupled, ..TerminalConfig::simulation() };
/// let config = FrolsConfig { max_terms: 10, ..FrolsConfig::default() };
/// let [x, alpha] = fit_frols_pair(&train, &terminals, &config).unwrap();
/// assert!(alpha.genes().len() <= 10);
/// let table = evaluate(&[&x, &alpha], &terminals, &test, &[10]).unwrap();
/// assert!(table[1].summary.mean.r_squared > 0.9);
/// ```
pub fn fit_frols_pair(
    train: &[Run],
    terminals: &TerminalConfig,
    config: &FrolsConfig,
) -> Result<[CraneModel; 2], PredictorError> {
    let spec = narx_spec(terminals)?;
    let runs = narx_runs(train, terminals)?;
    let fit = mggp::narx::frols::fit_frols(&spec, &runs, &config.validate()?)?;
    let model = |o: Output| {
        let j = channel(o);
        let fitted = fit
            .outputs()
            .iter()
            .find(|f| f.output() == j)
            .expect("FROLS fits every output of the specification");
        CraneModel::from_model(o, terminals.terminals(o), fitted.model().clone())
    };
    Ok([model(Output::Position)?, model(Output::Sway)?])
}

/// The terminal set of ARX models with `config`'s orders and coupling.
pub fn arx_terminal_config(config: &ArxConfig) -> TerminalConfig {
    TerminalConfig {
        coupling: config.coupling,
        ..arx_terminals(config.orders)
    }
}

/// The terminal set of an ARX model: `u(k-nk … k-nk-nb+1)`, `y(k-1 … k-na)`, run constants.
pub fn arx_terminals(orders: ArxOrders) -> TerminalConfig {
    TerminalConfig {
        input_lags: (orders.nk..orders.nk + orders.nb).collect(),
        output_lags: (1..=orders.na).collect(),
        coupling: Coupling::Uncoupled,
        run_constants: true,
    }
}

/// k-step-ahead metrics of one output.
#[derive(Clone, Debug, Serialize)]
pub struct StepMetrics {
    /// Steps ahead.
    pub steps: usize,
    /// The output.
    pub output: Output,
    /// Metrics per run, in run order.
    pub per_run: Vec<mggp::narx::Metrics>,
    /// Mean and standard deviation over runs.
    pub summary: MetricsSummary,
}

/// The k-step-ahead prediction metrics of models (one per output; two are iterated jointly,
/// as coupled models must be) on `runs`, for every `k` in `steps`
/// ([`Predictor::k_step_metrics`]). MGGP and ARX models go through this same code.
///
/// # Errors
/// Models that do not form a predictor (e.g. a coupled model without its partner), runs that
/// do not fit or are too short.
pub fn evaluate(
    models: &[&CraneModel],
    terminals: &TerminalConfig,
    runs: &[Run],
    steps: &[usize],
) -> Result<Vec<StepMetrics>, PredictorError> {
    evaluate_with_bounds(models, terminals, runs, steps, None)
}

/// [`evaluate`] with divergence bounds fixed beforehand: with `Some(bounds)` (usually a
/// model file's [`crate::ModelFile::divergence_bounds`], the training runs' range from
/// [`crate::model_file::training_bounds`]) a prediction is diverged when it leaves the
/// default factor times that range ([`Predictor::with_divergence_bounds`]), as it would be
/// in real time; with `None`, against each run's own range, exactly as [`evaluate`].
///
/// `bounds` has one entry per output of `narx_spec(terminals)` (`x`, then `alpha`).
///
/// # Errors
/// As [`evaluate`], and bounds of another number of outputs.
///
/// # Examples
/// A sway model `alpha(k) = 1.1·alpha(k-1)` that drifts away from small test swings: judged
/// by the test runs' own range its 20-step prediction stays finite; judged by a tight
/// training range it diverges (NaN metrics).
/// ```
/// use crane_model::Run;
/// use crane_predictor::evaluate_with_bounds;
/// use crane_predictor::training_bounds;
/// use crane_predictor::{CraneModel, Output, TerminalConfig};
/// use gp_core::{Symbol, Tree};
/// let terminals = TerminalConfig::simulation();
/// let t = terminals.terminals(Output::Sway);
/// assert_eq!(t[5].name(), "alpha(k-1)");
/// let sway = CraneModel::new(Output::Sway, t, vec![Tree::leaf(Symbol::Var(5))], 0.0, vec![1.1])
///     .unwrap();
/// let run = |name: &str, scale: f64| Run { name: name.into(), ts: 0.1, l: 1.0, m: 10.0,
///     u: vec![0.0; 60], x: vec![0.0; 60],
///     alpha: (0..60).map(|k| scale * (0.3 * k as f64).sin()).collect(), dx: None, dalpha: None };
/// let test = [run("test", 1.0)];
/// let own = evaluate_with_bounds(&[&sway], &terminals, &test, &[20], None).unwrap();
/// assert!(own[0].per_run[0].mse.is_finite());
/// let bounds = training_bounds(&terminals, &[run("train", 1e-3)]).unwrap();
/// let fixed = evaluate_with_bounds(&[&sway], &terminals, &test, &[20], Some(&bounds)).unwrap();
/// assert!(fixed[0].per_run[0].mse.is_nan());
/// ```
pub fn evaluate_with_bounds(
    models: &[&CraneModel],
    terminals: &TerminalConfig,
    runs: &[Run],
    steps: &[usize],
    bounds: Option<&mggp::narx::DivergenceBounds>,
) -> Result<Vec<StepMetrics>, PredictorError> {
    let spec = narx_spec(terminals)?;
    let nruns = narx_runs(runs, terminals)?;
    for m in models {
        if m.terminals() != terminals.terminals(m.output()).as_slice() {
            return Err(PredictorError::InvalidData {
                reason: format!(
                    "the {} model's terminals differ from the terminal set",
                    m.output()
                ),
            });
        }
    }
    let pairs: Vec<(usize, &Model)> = models
        .iter()
        .map(|m| (channel(m.output()), m.model()))
        .collect();
    let predictor = match bounds {
        Some(b) => Predictor::new(&spec, &pairs)?.with_divergence_bounds(b.clone())?,
        None => Predictor::new(&spec, &pairs)?,
    };
    let mut out = Vec::new();
    for &k in steps {
        let per_slot = predictor.k_step_metrics(&nruns, k)?;
        for (slot, per_run) in per_slot.into_iter().enumerate() {
            out.push(StepMetrics {
                steps: k,
                output: models[slot].output(),
                summary: MetricsSummary::of(&per_run),
                per_run,
            });
        }
    }
    Ok(out)
}
