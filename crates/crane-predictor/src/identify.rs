//! The identification pipeline of the paper (§2), composed from `mggp` and `mggp::narx`.
//!
//! 1. **Stage 1**: MGGP (`mggp::run`) evolves gene sets; each candidate's weights come from
//!    one-step least squares (eq. 2, by QR).
//! 2. **Stage 2** (`mggp::narx::HorizonFitness`): every candidate's error objective is its
//!    horizon MSE (eq. 4) on the evolution starts; of each generation's candidates that pass
//!    the one-step filter, the `refine_per_generation` most promising get their weights
//!    refined by Levenberg–Marquardt on that objective. NSGA-II keeps the front of
//!    (horizon MSE, complexity).
//! 3. **Polish**: every member of the final front is refined again on the polish starts (all
//!    starts by default) and scored on the validation runs.
//! 4. **Choice** ([`SelectionRule`]): by default the simplest member whose horizon MSE on
//!    the validation runs (on the training runs when none are given) is within 2 % of the
//!    lowest.
//!
//! **Coupled models** see the lags of both outputs and are iterated jointly. A candidate for
//! one output is then scored with a fixed *partner* predicting the other output: [`identify`]
//! uses the linear least-squares model over the partner's terminal set ([`linear_model`]);
//! [`identify_pair`] identifies position (with the linear sway partner), then sway with that
//! position model, then position again with the chosen sway model, and finally refines both
//! chosen models jointly.
//!
//! The ARX baseline ([`fit_arx`]) goes through the same prediction and metrics code
//! ([`evaluate`]).

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use crane_model::Run;
use gp_core::{Symbol, Tree};
use mggp::narx::{
    ArxConfig, ArxOrders, HorizonConfig, HorizonFitness, HorizonObjective, JacobianMode,
    MetricsSummary, NarxRun, NarxSpec, Predictor, RefineFilter, Regressors, StartSelection, Term,
    refine_joint,
};
use mggp::{Control, Dataset, MggpConfig, Model, PhaseTimes};
use nlls::LevenbergMarquardt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::PredictorError;
use crate::model::CraneModel;
use crate::runs::{channel, narx_runs, narx_spec};
use crate::terminals::{Coupling, Output, TerminalConfig};

/// How one model is chosen from the final front.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectionRule {
    /// The simplest member whose P-step error ([`FrontMember::horizon_theil`]: the mean over
    /// runs of Theil's coefficient of the `horizon`-step-ahead prediction, the paper's metric)
    /// on the validation runs (training runs when none are given) is within
    /// [`PARSIMONY_TOLERANCE`] of the lowest.
    ///
    /// Why not the objective itself: eq. 4 averages horizons 1..P, and near the low-error end
    /// of a front it rewards members that are better a few steps ahead and worse at the full
    /// horizon; and the error falls by fractions of a percent while the complexity doubles,
    /// gains fitted to the training runs rather than to the system. On the simulation plan,
    /// in six evolutions scored on 80 runs with fresh inputs, this rule always chose an
    /// uncoupled position model better than ARX at 20 steps;
    /// [`SelectionRule::ParsimoniousHorizonMse`] chose a worse one in two (see the bench
    /// records).
    #[default]
    Parsimonious,
    /// The simplest member whose horizon MSE (eq. 4) on the validation runs (training runs
    /// when none are given) is within [`HORIZON_MSE_PARSIMONY_TOLERANCE`] of the lowest.
    ParsimoniousHorizonMse,
    /// Lowest horizon MSE on the validation runs (training runs when none are given), ties
    /// to the lower complexity.
    LowestValidationError,
    /// The knee of the (training horizon MSE, complexity) front (`pareto::knee_point_2d`).
    Knee,
}

/// How the runs' errors are weighed in the horizon objective (during evolution, in the
/// polish, and in the validation error the choice uses).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunWeighting {
    /// Every start counts alike: eq. 4 of the paper. The runs with the largest errors (for a
    /// crane's position model without sway lags, the heavy loads) dominate the objective.
    Pooled,
    /// Each run's errors are weighed by the inverse of its horizon MSE under a reference
    /// model, the least-squares ARX model of the output ([`reference_arx_orders`]), so that a
    /// relative improvement counts the same in every run, as in metrics averaged over runs
    /// (the paper's tables). See [`run_weights`].
    Balanced,
    /// `Balanced` when the terminal set is uncoupled (the model cannot see the other
    /// output), `Pooled` when coupled.
    Auto,
}

/// The [`RunWeighting`] of each output's model.
///
/// The default is `Auto` for position and `Pooled` for sway.
///
/// *Position.* Without sway lags (uncoupled), the position model's error is dominated by the
/// load reaction `m g α`. The model cannot see it, and it grows with the load. The reference
/// ARX tracks that error well, so balancing pays: on the simulation plan it raised the ratio
/// at 20 steps from 0.89 to 0.97–1.07 in six runs. A coupled position model
/// sees the sway, and there the runs are pooled. Balancing coupled position made it better
/// but cost the sway it partners: coupled sway at 10 / 20 steps fell to 29.8 / 30.2, against
/// 38.7–43.0 / 48.1–52.9 in four pooled runs.
///
/// *Sway.* The reference ARX predicts sway 20–40 times worse than the models found, and its
/// errors per run follow its own resonance mismatch (tenfold differences between test
/// cases), so they are no yardstick of what a run allows. With both outputs balanced,
/// coupled sway at 10 steps was 29.6–39.4 in six runs (four of them below 31).
/// Figures: `docs/bench-records/2026-12-14.md`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunWeightings {
    /// The position model's.
    pub position: RunWeighting,
    /// The sway model's.
    pub sway: RunWeighting,
}

impl Default for RunWeightings {
    fn default() -> Self {
        RunWeightings {
            position: RunWeighting::Auto,
            sway: RunWeighting::Pooled,
        }
    }
}

impl RunWeightings {
    /// The same weighting for both outputs.
    pub fn all(weighting: RunWeighting) -> RunWeightings {
        RunWeightings {
            position: weighting,
            sway: weighting,
        }
    }

    /// The weighting of `output`'s model.
    pub fn of(&self, output: Output) -> RunWeighting {
        match output {
            Output::Position => self.position,
            Output::Sway => self.sway,
        }
    }
}

/// Relative tolerance of [`SelectionRule::Parsimonious`] on the P-step Theil coefficient:
/// 1 %, about the 2 % of [`HORIZON_MSE_PARSIMONY_TOLERANCE`] on a squared error.
pub const PARSIMONY_TOLERANCE: f64 = 0.01;

/// Relative tolerance of [`SelectionRule::ParsimoniousHorizonMse`] on the horizon MSE: 2 %.
pub const HORIZON_MSE_PARSIMONY_TOLERANCE: f64 = 0.02;

/// Settings of [`identify`]: the paper's Tables 2 and 6 by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdentifySettings {
    /// The terminal set (lags, coupling, run constants).
    pub terminals: TerminalConfig,
    /// The GP engine's settings (population, generations, rates, seed).
    pub mggp: MggpConfig,
    /// The prediction horizon `P` of eq. 4 (paper: 20).
    pub horizon: usize,
    /// Which candidates may be refined by LM during evolution (by default those whose
    /// one-step MSE is at most `1e-3` of the target's variance).
    pub filter: RefineFilter,
    /// At most this many new candidates per generation are refined by LM: those that pass
    /// the filter with the lowest horizon MSE under their least-squares weights (ties to the
    /// earlier). `usize::MAX` refines every candidate that passes the filter (the paper).
    pub refine_per_generation: usize,
    /// Start times of the horizon objective during evolution (a subsample is much faster; the
    /// final front is polished on all starts).
    pub evolution_starts: StartSelection,
    /// LM iterations per candidate during evolution.
    pub lm_iterations: usize,
    /// LM iterations of the final polish (0 skips the polish).
    pub polish_iterations: usize,
    /// How many members of the final front are polished: those with the lowest error
    /// objective (the others are only rescored on the polish starts). `usize::MAX` polishes
    /// all.
    pub polish_members: usize,
    /// Start times of the final polish and of the training horizon MSE of the front.
    pub polish_starts: StartSelection,
    /// Exact sensitivities (default) or finite differences (the paper) for LM's Jacobian.
    pub jacobian: JacobianMode,
    /// How the model is chosen from the front.
    pub selection: SelectionRule,
    /// Which individuals seed the initial population (the rest are PTC2 trees).
    pub seeds: Seeds,
    /// How the runs' errors are weighed in the horizon objective, per output.
    pub run_weighting: RunWeightings,
}

impl Default for IdentifySettings {
    fn default() -> Self {
        IdentifySettings::simulation()
    }
}

impl IdentifySettings {
    /// Table 2 (simulation): population 200, 100 generations, P = 20, terminal set
    /// `u(k-1..k-5)`, `y(k-1..k-3)`, `m`, `g`, `1/l`, `ts`; evolution on 10 % of the starts
    /// in segments of 50.
    pub fn simulation() -> IdentifySettings {
        IdentifySettings {
            terminals: TerminalConfig::simulation(),
            mggp: MggpConfig::default(),
            horizon: 20,
            filter: RefineFilter::default(),
            refine_per_generation: 4,
            evolution_starts: StartSelection::Subsample {
                segment_len: 50,
                fraction: 0.1,
                seed: 0,
            },
            lm_iterations: 10,
            polish_iterations: 20,
            polish_members: 6,
            polish_starts: StartSelection::All,
            jacobian: JacobianMode::Exact,
            selection: SelectionRule::default(),
            seeds: Seeds::default(),
            run_weighting: RunWeightings::default(),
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

    /// Checks the settings.
    ///
    /// # Errors
    /// [`PredictorError::InvalidSettings`] naming the field, or the engine's config error.
    pub fn validate(&self) -> Result<(), PredictorError> {
        self.terminals.validate()?;
        self.mggp.validate()?;
        if self.horizon == 0 {
            return Err(PredictorError::InvalidSettings {
                reason: "horizon is 0, expected at least 1".into(),
            });
        }
        self.filter
            .validate()
            .map_err(|e| PredictorError::InvalidSettings {
                reason: format!("filter: {e}"),
            })?;
        Ok(())
    }

    fn horizon_config(
        &self,
        starts: StartSelection,
        run_weights: Option<Vec<f64>>,
    ) -> HorizonConfig {
        HorizonConfig {
            horizon: self.horizon,
            starts,
            jacobian: self.jacobian,
            run_weights,
            ..HorizonConfig::default()
        }
    }

    /// The run weights of [`IdentifySettings::run_weighting`] for `runs`, with the reference
    /// fitted on `train`, for the models of `outputs` (averaged over them, a pooled output
    /// counting with weight 1 per run); `None` when every one is pooled.
    fn run_weights(
        &self,
        train: &[Run],
        runs: &[Run],
        outputs: &[Output],
    ) -> Result<Option<Vec<f64>>, PredictorError> {
        let balanced = |o: &Output| match self.run_weighting.of(*o) {
            RunWeighting::Balanced => true,
            RunWeighting::Auto => self.terminals.coupling == Coupling::Uncoupled,
            RunWeighting::Pooled => false,
        };
        if runs.is_empty() || !outputs.iter().any(balanced) {
            return Ok(None);
        }
        let mut total = vec![0.0; runs.len()];
        for o in outputs {
            let w = if balanced(o) {
                run_weights(train, runs, *o, &self.terminals, self.horizon)?
            } else {
                vec![1.0; runs.len()]
            };
            for (t, w) in total.iter_mut().zip(w) {
                *t += w / outputs.len() as f64;
            }
        }
        Ok(Some(total))
    }
}

/// One member of the final front.
#[derive(Clone, Debug)]
pub struct FrontMember {
    /// The model (weights after the final polish).
    pub model: CraneModel,
    /// Total node count.
    pub complexity: usize,
    /// One-step MSE on the training runs.
    pub one_step_mse: f64,
    /// Horizon MSE (eq. 4) on all starts of the training runs.
    pub horizon_mse: f64,
    /// Horizon MSE on the validation runs, if any were given.
    pub validation_horizon_mse: Option<f64>,
    /// The P-step error on the training runs: the mean over runs of Theil's coefficient of
    /// the `horizon`-step-ahead prediction (iterated with the partner when coupled); infinity
    /// when it diverges or no run is long enough.
    pub horizon_theil: f64,
    /// The same on the validation runs, if any were given.
    pub validation_horizon_theil: Option<f64>,
}

/// Where the time of [`identify`] went. Fitness times are summed over worker threads.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timings {
    /// Wall time of the evolution (stages 1 and 2).
    pub evolution: Duration,
    /// Wall time of the final polish and scoring of the front.
    pub polish: Duration,
    /// Thread time in LM refinement during evolution.
    pub lm_thread_time: Duration,
    /// Thread time scoring candidates at their least-squares weights.
    pub horizon_thread_time: Duration,
    /// Candidates scored by the fitness (least squares and gene evaluation come before).
    pub candidates: usize,
    /// New individuals that reused an identical individual's evaluation.
    pub reused: usize,
    /// Candidates refined by LM.
    pub refined: usize,
    /// Wall time per phase of the evolution (one-step least squares, fitness, selection,
    /// variation).
    pub phases: PhaseTimes,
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
}

impl Identified {
    /// The chosen member.
    pub fn chosen(&self) -> &FrontMember {
        &self.front[self.chosen]
    }
}

/// Progress of [`identify`], reported after every generation.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// The output being identified.
    pub output: Output,
    /// Generation just finished (0 is the initial population).
    pub generation: usize,
    /// Generations to run.
    pub generations: usize,
    /// Lowest error objective (horizon MSE) in the population.
    pub best_error: f64,
    /// Size of the current first front.
    pub front_size: usize,
}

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
/// use crane_predictor::identify::linear_model;
/// use crane_predictor::terminals::{Coupling, Output, TerminalConfig};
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
    let ch = channel(output);
    let regressors = Regressors::build(&spec, ch, &runs)?;
    let layout = spec.regressors(ch);
    let vars: Vec<usize> = (0..layout.len())
        .filter(|&v| !matches!(layout.terms()[v], Term::Constant { .. }))
        .collect();
    let cols: Vec<&[f64]> = vars
        .iter()
        .map(|&v| regressors.columns()[v].as_slice())
        .collect();
    let fit = mggp::least_squares(&cols, regressors.target());
    let genes = vars
        .iter()
        .map(|&v| Tree::leaf(Symbol::Var(v as u16)))
        .collect();
    let model = Model::new(genes, fit.bias, fit.weights);
    CraneModel::from_model(output, terminals.terminals(output), model)
}

/// Individuals put into the initial population (beyond the paper, whose population is all
/// random). Seeds are scored and selected like any other individual: they only give the
/// evolution a good start and a floor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Seeds {
    /// A fully random population (the paper).
    None,
    /// The [`linear_seeds`] (ARX-like models).
    Linear,
    /// The linear seeds and the [`physics_seed`].
    #[default]
    LinearAndPhysics,
}

/// A seed individual from the linearised equations of motion (eqs. 7–9 with small angles),
/// discretised by central differences at `k − 1`:
///
/// * trolley: `M ẍ = u − F_fr + m g α` gives the genes `x(k-1)`, `x(k-2)`, `u(k-d)`,
///   `u(k-d-1)` (`d` the smallest input lag), `m·α(k-1)` when coupled, and the smoothed
///   Coulomb friction `aq(Δx, Δx)` with `Δx = x(k-1) − x(k-2)`;
/// * rope: `l α̈ = −g α − ẍ` gives `α(k-1)`, `α(k-2)`, `α(k-1)/l`, `ẍ/l` as
///   `(x(k-1) − 2x(k-2) + x(k-3))/l` when coupled, otherwise `u(k-d)/l` and `m·α(k-1)/l`,
///   and `α(k-3)`.
///
/// Only genes whose terminals are in the set are kept, at most `max_genes`; the weights
/// (`2`, `ts²/M`, …) are left to least squares.
///
/// # Errors
/// An invalid terminal set.
///
/// # Examples
/// ```
/// use crane_predictor::identify::physics_seed;
/// use crane_predictor::terminals::{Coupling, Output, TerminalConfig};
/// let coupled = TerminalConfig { coupling: Coupling::Coupled, ..TerminalConfig::simulation() };
/// let seed = physics_seed(&coupled, Output::Sway, 8).unwrap();
/// assert!(seed.len() >= 4 && seed.len() <= 8);
/// ```
pub fn physics_seed(
    terminals: &TerminalConfig,
    output: Output,
    max_genes: usize,
) -> Result<Vec<Tree>, PredictorError> {
    let spec = narx_spec(terminals)?;
    let ch = channel(output);
    let layout = spec.regressors(ch);
    let var = |t: Term| layout.index_of(t).map(|v| Symbol::Var(v as u16));
    let y = |c: Output, lag: usize| {
        var(Term::Output {
            channel: channel(c),
            lag,
        })
    };
    let d = terminals.input_lags.iter().copied().min().unwrap_or(1);
    let u = |lag: usize| var(Term::Input { channel: 0, lag });
    // Run constants are `m, g, 1/l, ts` in this order (see `runs::narx_spec`).
    let m = var(Term::Constant { index: 0 });
    let inv_l = var(Term::Constant { index: 2 });
    let (x, a) = (Output::Position, Output::Sway);
    // Postfix programs; a gene with a missing terminal is dropped.
    let genes: Vec<Vec<Option<Symbol>>> = match output {
        Output::Position => vec![
            vec![y(x, 1)],
            vec![y(x, 2)],
            vec![u(d)],
            vec![u(d + 1)],
            vec![m, y(a, 1), Some(Symbol::Mul)],
            vec![
                y(x, 1),
                y(x, 2),
                Some(Symbol::Sub),
                y(x, 1),
                y(x, 2),
                Some(Symbol::Sub),
                Some(Symbol::Aq),
            ],
            vec![y(a, 1)],
        ]
        .into_iter()
        .chain(
            // Without sway lags the load's reaction `m g α` is unseen; what the data show of
            // it on average scales with the load: a mass-proportional damping and input gain.
            y(a, 1)
                .is_none()
                .then(|| {
                    [
                        vec![m, y(x, 1), y(x, 2), Some(Symbol::Sub), Some(Symbol::Mul)],
                        vec![m, u(d), Some(Symbol::Mul)],
                    ]
                })
                .into_iter()
                .flatten(),
        )
        .collect(),
        Output::Sway => vec![
            vec![y(a, 1)],
            vec![y(a, 2)],
            vec![inv_l, y(a, 1), Some(Symbol::Mul)],
            vec![
                inv_l,
                y(x, 1),
                y(x, 2),
                Some(Symbol::Sub),
                y(x, 2),
                y(x, 3),
                Some(Symbol::Sub),
                Some(Symbol::Sub),
                Some(Symbol::Mul),
            ],
            vec![inv_l, u(d), Some(Symbol::Mul)],
            vec![inv_l, m, Some(Symbol::Mul), y(a, 1), Some(Symbol::Mul)],
            vec![y(a, 3)],
        ],
    };
    let trees = genes
        .into_iter()
        .filter_map(|g| g.into_iter().collect::<Option<Vec<Symbol>>>())
        .filter_map(|g| Tree::from_postfix(&g).ok())
        .take(max_genes)
        .collect();
    Ok(trees)
}

/// Linear seed individuals for `output`'s model: genes that are single lagged terminals, at
/// most `max_genes` of them. The first seed holds the output's own lags, then the input lags;
/// with a coupled terminal set a second holds the own lags, the other output's lags, then the
/// input lags.
///
/// # Errors
/// An invalid terminal set.
pub fn linear_seeds(
    terminals: &TerminalConfig,
    output: Output,
    max_genes: usize,
) -> Result<Vec<Vec<Tree>>, PredictorError> {
    let spec = narx_spec(terminals)?;
    let ch = channel(output);
    let layout = spec.regressors(ch);
    let pick = |take: &dyn Fn(Term) -> bool| -> Vec<usize> {
        (0..layout.len())
            .filter(|&v| take(layout.terms()[v]))
            .collect()
    };
    let own = pick(&|t| matches!(t, Term::Output { channel, .. } if channel == ch));
    let other = pick(&|t| matches!(t, Term::Output { channel, .. } if channel != ch));
    let inputs = pick(&|t| matches!(t, Term::Input { .. }));
    let leaves = |vars: Vec<usize>| -> Vec<Tree> {
        vars.into_iter()
            .take(max_genes)
            .map(|v| Tree::leaf(Symbol::Var(v as u16)))
            .collect()
    };
    let mut seeds = vec![leaves([own.clone(), inputs.clone()].concat())];
    if !other.is_empty() {
        seeds.push(leaves([own, other, inputs].concat()));
    }
    seeds.retain(|s| !s.is_empty());
    Ok(seeds)
}

/// Identifies a model of `output` from training runs (paper §2; see the module docs).
///
/// `validation` runs only score the final front for the choice; they may be empty. With a
/// coupled terminal set the candidates are scored with the [`linear_model`] of the other
/// output as their partner (use [`identify_with_partner`] to give another, or
/// [`identify_pair`] for both outputs).
///
/// # Errors
/// Invalid settings, runs that do not fit the terminal set, or errors of the engine.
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
    mut progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<Identified, PredictorError> {
    settings.validate()?;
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
    let checked = settings.mggp.validate()?;
    let spec = narx_spec(&settings.terminals)?;
    let runs = narx_runs(train, &settings.terminals)?;
    let val_runs = narx_runs(validation, &settings.terminals)?;
    let ch = channel(output);
    let regressors = Regressors::build(&spec, ch, &runs)?;
    let ps = spec.regressors(ch).primitive_set();
    let columns = regressors.column_refs();
    let partners: Vec<(usize, Model)> = partner
        .map(|p| vec![(channel(p.output()), p.model().clone())])
        .unwrap_or_default();
    let lm = LevenbergMarquardt::default().with_max_iterations(settings.lm_iterations.max(1));
    let refine_limit = if settings.lm_iterations == 0 {
        0
    } else {
        settings.refine_per_generation
    };
    let train_weights = settings.run_weights(train, train, &[output])?;
    let fitness = HorizonFitness::new(
        &spec,
        &runs,
        ch,
        settings.horizon_config(settings.evolution_starts, train_weights.clone()),
    )
    .with_solver(lm)
    .with_filter(settings.filter)
    .with_refine_limit(refine_limit)
    .with_partners(partners.clone());
    let generations = settings.mggp.generations;
    let t0 = Instant::now();
    let mut reused = 0;
    let mut observer = |s: &mggp::GenerationStats<'_>| {
        reused = s.total_counts.reused;
        if let Some(p) = progress.as_mut() {
            p(&Progress {
                output,
                generation: s.generation,
                generations,
                best_error: s.best_error,
                front_size: s.front.len(),
            });
        }
        ControlFlow::Continue(())
    };
    let max_genes = settings.mggp.max_genes;
    let seeds = match settings.seeds {
        Seeds::None => Vec::new(),
        Seeds::Linear => linear_seeds(&settings.terminals, output, max_genes)?,
        Seeds::LinearAndPhysics => {
            let mut s = linear_seeds(&settings.terminals, output, max_genes)?;
            let physics = physics_seed(&settings.terminals, output, max_genes)?;
            if !physics.is_empty() {
                s.push(physics);
            }
            s
        }
    };
    let result = mggp::run_seeded(
        &checked,
        &ps,
        Dataset {
            columns: &columns,
            target: regressors.target(),
        },
        &fitness,
        Control {
            cancel: None,
            observer: Some(&mut observer),
        },
        &seeds,
    )?;
    let evolution = t0.elapsed();

    // Polish and score the front.
    let t1 = Instant::now();
    let polish = HorizonFitness::new(
        &spec,
        &runs,
        ch,
        settings.horizon_config(settings.polish_starts, train_weights),
    )
    .with_solver(
        LevenbergMarquardt::default().with_max_iterations(settings.polish_iterations.max(1)),
    )
    .with_filter(if settings.polish_iterations > 0 {
        RefineFilter::Always
    } else {
        RefineFilter::Never
    })
    .with_partners(partners.clone());
    let val_weights = settings.run_weights(train, validation, &[output])?;
    let validate = (!val_runs.is_empty()).then(|| {
        HorizonFitness::new(
            &spec,
            &val_runs,
            ch,
            settings.horizon_config(StartSelection::All, val_weights),
        )
        .with_partners(partners.clone())
    });
    let terminals = settings.terminals.terminals(output);
    // The members with the lowest evolution error are polished (ties to the simpler).
    let mut by_error: Vec<usize> = (0..result.front.len()).collect();
    by_error.sort_by(|&a, &b| {
        result.front[a]
            .error
            .total_cmp(&result.front[b].error)
            .then(a.cmp(&b))
    });
    let mut polish_this = vec![false; result.front.len()];
    for &i in by_error.iter().take(settings.polish_members) {
        polish_this[i] = true;
    }
    let p_step = |runs: &[NarxRun], model: &Model| {
        let mut models: Vec<(usize, &Model)> = vec![(ch, model)];
        models.extend(partners.iter().map(|(c, m)| (*c, m)));
        mean_theil_at(&spec, runs, &models, settings.horizon)
    };
    let mut front: Vec<FrontMember> = result
        .front
        .par_iter()
        .zip(&polish_this)
        .map(|(member, &go)| {
            let (horizon_mse, model) = if go {
                polish.score(&member.model, 0.0)
            } else {
                (polish.screen(&member.model), member.model.clone())
            };
            let one_step = model.predict(&columns);
            Ok(FrontMember {
                complexity: model.complexity(),
                one_step_mse: mggp::narx::metrics::mse(regressors.target(), &one_step),
                horizon_mse,
                validation_horizon_mse: validate.as_ref().map(|v| v.screen(&model)),
                horizon_theil: p_step(&runs, &model),
                validation_horizon_theil: (!val_runs.is_empty()).then(|| p_step(&val_runs, &model)),
                model: CraneModel::from_model(output, terminals.clone(), model)?,
            })
        })
        .collect::<Result<_, PredictorError>>()?;
    front.sort_by(|a, b| {
        a.complexity
            .cmp(&b.complexity)
            .then(a.horizon_mse.total_cmp(&b.horizon_mse))
    });
    if front.is_empty() {
        return Err(PredictorError::InvalidData {
            reason: "the evolution produced no model".into(),
        });
    }
    let chosen = choose(&front, settings.selection);
    let polish_time = t1.elapsed();
    let report = fitness.report();
    Ok(Identified {
        output,
        front,
        chosen,
        partner: partner.cloned(),
        generations: result.generations,
        timings: Timings {
            evolution,
            polish: polish_time,
            lm_thread_time: report.refinement,
            horizon_thread_time: report.screening,
            candidates: report.evaluated,
            reused,
            refined: report.refined,
            phases: result.times,
        },
    })
}

/// The mean over `runs` of Theil's coefficient of the `k`-step-ahead prediction of the first
/// model (iterated jointly with the others); infinity when it fails or is not finite.
fn mean_theil_at(spec: &NarxSpec, runs: &[NarxRun], models: &[(usize, &Model)], k: usize) -> f64 {
    let Ok(predictor) = Predictor::new(spec, models) else {
        return f64::INFINITY;
    };
    match predictor.k_step_metrics(runs, k) {
        Ok(per_slot) => {
            let mean = MetricsSummary::of(&per_slot[0]).mean.theil;
            if mean.is_finite() {
                mean
            } else {
                f64::INFINITY
            }
        }
        Err(_) => f64::INFINITY,
    }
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
    /// Wall time of the joint refinement (zero when uncoupled).
    pub joint_polish: Duration,
}

/// Identifies models of both outputs.
///
/// Uncoupled: two independent [`identify`] runs. Coupled, in three evolutions: position with
/// the [`linear_model`] of sway as partner (only to serve as sway's partner), then sway with
/// that position model, then position again with the chosen sway model; finally both chosen
/// models are refined jointly by LM on the horizon objective of both outputs
/// (`polish_iterations` on the polish starts, each output's MSE relative to its own before
/// the refinement, `Σ_o J_o / J_o(start)`) and kept if that lowers the joint cost. A good position
/// partner makes the sway search far more effective (on the simulation plan the sway error
/// at 10 steps halves against a linear partner).
///
/// # Errors
/// As [`identify`].
pub fn identify_pair(
    train: &[Run],
    validation: &[Run],
    settings: &IdentifySettings,
    mut progress: Option<&mut dyn FnMut(&Progress)>,
) -> Result<IdentifiedPair, PredictorError> {
    let mut report = |p: &Progress| {
        if let Some(f) = progress.as_mut() {
            f(p);
        }
    };
    if settings.terminals.coupling == Coupling::Uncoupled {
        let position = identify(
            train,
            validation,
            Output::Position,
            settings,
            Some(&mut report),
        )?;
        let sway = identify(train, validation, Output::Sway, settings, Some(&mut report))?;
        let models = [position.chosen().model.clone(), sway.chosen().model.clone()];
        return Ok(IdentifiedPair {
            position,
            sway,
            models,
            joint_polish: Duration::ZERO,
        });
    }
    // Position first, with the linear sway model as partner: it is only the partner that
    // sway is scored with (a good position model makes the sway search far more
    // effective). Then position again, with the chosen sway model.
    let first = identify(
        train,
        validation,
        Output::Position,
        settings,
        Some(&mut report),
    )?;
    let sway = identify_with_partner(
        train,
        validation,
        Output::Sway,
        Some(&first.chosen().model),
        settings,
        Some(&mut report),
    )?;
    let position = identify_with_partner(
        train,
        validation,
        Output::Position,
        Some(&sway.chosen().model),
        settings,
        Some(&mut report),
    )?;
    let t0 = Instant::now();
    let mut models = [position.chosen().model.clone(), sway.chosen().model.clone()];
    if settings.polish_iterations > 0 {
        let spec = narx_spec(&settings.terminals)?;
        let runs = narx_runs(train, &settings.terminals)?;
        let pair = [models[0].model().clone(), models[1].model().clone()];
        let slots = [(0, &pair[0]), (1, &pair[1])];
        let config = settings.horizon_config(
            settings.polish_starts,
            settings.run_weights(train, train, &Output::ALL)?,
        );
        let start: Vec<f64> = pair.iter().flat_map(Model::parameters).collect();
        let before = HorizonObjective::joint(&spec, &runs, &slots, &config)?.mse_per_output(&start);
        // Each output's error relative to its own at the start, so that a relative gain
        // counts alike in both. Weighing by the inverse variance of the data instead made
        // the stand's position error 80 times worse for sway 1.8 times better: a trolley
        // that travels metres has a large variance and a small prediction error.
        if before.iter().all(|j| j.is_finite() && *j > 0.0) {
            let config = HorizonConfig {
                output_weights: Some(before.iter().map(|j| 1.0 / j).collect()),
                ..config
            };
            let objective = HorizonObjective::joint(&spec, &runs, &slots, &config)?;
            let lm = LevenbergMarquardt::default().with_max_iterations(settings.polish_iterations);
            let (refined, _) = refine_joint(&pair, &objective, &lm)?;
            for (m, r) in models.iter_mut().zip(&refined) {
                m.set_parameters(r.bias(), r.weights());
            }
        }
    }
    Ok(IdentifiedPair {
        position,
        sway,
        models,
        joint_polish: t0.elapsed(),
    })
}

/// Applies a [`SelectionRule`] to a front (non-finite errors never win while a finite one
/// exists).
pub fn choose(front: &[FrontMember], rule: SelectionRule) -> usize {
    let finite = |e: f64| if e.is_finite() { e } else { f64::INFINITY };
    let mse = |m: &FrontMember| finite(m.validation_horizon_mse.unwrap_or(m.horizon_mse));
    let theil = |m: &FrontMember| finite(m.validation_horizon_theil.unwrap_or(m.horizon_theil));
    let lowest = |key: &dyn Fn(&FrontMember) -> f64| {
        (0..front.len())
            .min_by(|&a, &b| {
                key(&front[a])
                    .total_cmp(&key(&front[b]))
                    .then(front[a].complexity.cmp(&front[b].complexity))
            })
            .unwrap_or(0)
    };
    let parsimonious = |key: &dyn Fn(&FrontMember) -> f64, tolerance: f64| {
        let best = key(&front[lowest(key)]);
        if !best.is_finite() {
            return None;
        }
        (0..front.len())
            .filter(|&i| key(&front[i]) <= best * (1.0 + tolerance))
            .min_by(|&a, &b| {
                front[a]
                    .complexity
                    .cmp(&front[b].complexity)
                    .then(key(&front[a]).total_cmp(&key(&front[b])))
            })
    };
    match rule {
        SelectionRule::LowestValidationError => lowest(&mse),
        // A front whose P-step errors all diverge (or whose runs are all shorter than the
        // horizon) falls back to the horizon MSE.
        SelectionRule::Parsimonious => parsimonious(&theil, PARSIMONY_TOLERANCE)
            .or_else(|| parsimonious(&mse, HORIZON_MSE_PARSIMONY_TOLERANCE))
            .unwrap_or_else(|| lowest(&mse)),
        SelectionRule::ParsimoniousHorizonMse => {
            parsimonious(&mse, HORIZON_MSE_PARSIMONY_TOLERANCE).unwrap_or_else(|| lowest(&mse))
        }
        SelectionRule::Knee => {
            let members: Vec<usize> = (0..front.len())
                .filter(|&i| front[i].horizon_mse.is_finite())
                .collect();
            let points: Vec<[f64; 2]> = members
                .iter()
                .map(|&i| [front[i].horizon_mse, front[i].complexity as f64])
                .collect();
            match pareto::knee_point_2d(&points) {
                Some(k) => members[k],
                None => lowest(&|m: &FrontMember| finite(m.horizon_mse)),
            }
        }
    }
}

/// Orders of the reference model of [`RunWeighting::Balanced`]: the paper's ARX orders
/// `na = 2`, `nb = 2`, with the terminal set's smallest input lag as the delay.
pub fn reference_arx_orders(terminals: &TerminalConfig) -> ArxOrders {
    ArxOrders {
        na: 2,
        nb: 2,
        nk: terminals.input_lags.iter().copied().min().unwrap_or(1),
    }
}

/// The run weights of [`RunWeighting::Balanced`] for `output`'s model: the reference ARX
/// models ([`reference_arx_orders`], with the terminal set's coupling: a coupled pair is
/// predicted jointly) are fitted on `train` by least squares, each run of `runs` gets the
/// inverse of the reference's horizon MSE of `output` (eq. 4, all starts, horizon `horizon`)
/// on it, tempered (raised to a power `γ ≤ 1`) when needed to keep an effective number of
/// runs of at least [`MIN_EFFECTIVE_RUNS`] of them, and scaled to mean 1.
///
/// Why: eq. 4 pools every start, so the runs with the largest errors dominate it. On a
/// crane without sway lags those are the heavy loads, whose reaction the position model
/// cannot see; LM then bends the weights towards them and the light loads' predictions get
/// worse. Weighing each run by its reference error makes a relative gain count alike in
/// every run.
///
/// A run with no start for the horizon gets the geometric mean of the others' weights; a run
/// whose reference prediction diverges gets the smallest weight of the others, and an error
/// of 0 is floored at `1e-12` of the largest.
///
/// # Errors
/// Runs that do not fit the terminal set, or a failed reference fit.
///
/// # Examples
/// ```
/// use crane_model::paper::SimulationPlan;
/// use crane_predictor::identify::run_weights;
/// use crane_predictor::terminals::{Output, TerminalConfig};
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
    let config = ArxConfig {
        orders: reference_arx_orders(terminals),
        coupling: terminals.coupling.into(),
        ..ArxConfig::paper()
    };
    let reference = fit_arx_pair(train, &config)?;
    let arx_terminals = arx_terminal_config(&config);
    let spec = narx_spec(&arx_terminals)?;
    let nruns = narx_runs(runs, &arx_terminals)?;
    let horizon_config = HorizonConfig {
        horizon,
        ..HorizonConfig::default()
    };
    // Uncoupled, the output's own model alone; coupled, the pair iterated jointly.
    let models: Vec<(usize, &Model)> = match terminals.coupling {
        Coupling::Uncoupled => vec![(channel(output), reference[channel(output)].model())],
        Coupling::Coupled => reference
            .iter()
            .map(|m| (channel(m.output()), m.model()))
            .collect(),
    };
    let slot = models
        .iter()
        .position(|&(c, _)| c == channel(output))
        .unwrap_or(0);
    let params: Vec<f64> = models.iter().flat_map(|(_, m)| m.parameters()).collect();
    let mut errors = Vec::with_capacity(nruns.len());
    for run in &nruns {
        let one = std::slice::from_ref(run);
        match HorizonObjective::joint(&spec, one, &models, &horizon_config) {
            Ok(o) => errors.push(Some(o.mse_per_output(&params)[slot])),
            Err(mggp::narx::NarxError::NoData { .. }) => errors.push(None),
            Err(e) => return Err(e.into()),
        }
    }
    let largest = errors
        .iter()
        .flatten()
        .copied()
        .filter(|e| e.is_finite())
        .fold(0.0_f64, f64::max);
    let floor = if largest > 0.0 { largest * 1e-12 } else { 1.0 };
    // Log weights −ln J_r (None where diverged or without starts); a diverged reference then
    // gets the smallest, a run without starts the mean of the others.
    let logs: Vec<Option<f64>> = errors
        .iter()
        .map(|e| e.filter(|e| e.is_finite()).map(|e| -e.max(floor).ln()))
        .collect();
    let finite: Vec<f64> = logs.iter().flatten().copied().collect();
    let lowest = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let mean_log = if finite.is_empty() {
        0.0
    } else {
        finite.iter().sum::<f64>() / finite.len() as f64
    };
    let log_weights: Vec<f64> = errors
        .iter()
        .zip(&logs)
        .map(|(e, l)| match (e, l) {
            (_, Some(l)) => *l,
            (None, None) => mean_log,
            (Some(_), None) if lowest.is_finite() => lowest,
            (Some(_), None) => 0.0,
        })
        .collect();
    Ok(tempered_weights(&log_weights, MIN_EFFECTIVE_RUNS))
}

/// The least effective number of runs of [`run_weights`], as a fraction of the runs: 1/2,
/// the usual threshold of importance-sampling methods.
pub const MIN_EFFECTIVE_RUNS: f64 = 0.5;

/// Weights `exp(γ·l_r)` scaled to mean 1, with the largest `γ ∈ [0, 1]` whose effective
/// number of runs `(Σw)² / Σw²` (Kish's effective sample size) is at least
/// `min_fraction · N`: `γ = 1` when the plain weights already spread that far, else tempered
/// towards equal weights. A reference that happens to predict one run very well (ARX sway
/// near its own resonance) would otherwise put most of the objective on that run.
fn tempered_weights(log_weights: &[f64], min_fraction: f64) -> Vec<f64> {
    let n = log_weights.len();
    if n == 0 {
        return Vec::new();
    }
    let top = log_weights
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let at = |gamma: f64| -> Vec<f64> {
        log_weights
            .iter()
            .map(|l| (gamma * (l - top)).exp())
            .collect()
    };
    let effective = |w: &[f64]| {
        let s: f64 = w.iter().sum();
        let s2: f64 = w.iter().map(|v| v * v).sum();
        s * s / s2
    };
    let need = min_fraction * n as f64;
    let gamma = if effective(&at(1.0)) >= need {
        1.0
    } else {
        // The effective number falls as γ grows (from N at γ = 0): bisect.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if effective(&at(mid)) >= need {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    let mut w = at(gamma);
    let mean = w.iter().sum::<f64>() / n as f64;
    for v in &mut w {
        *v /= mean;
    }
    w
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
    let terminals = arx_terminals(orders);
    let spec = narx_spec(&terminals)?;
    let runs = narx_runs(train, &terminals)?;
    let config = ArxConfig {
        orders,
        ..ArxConfig::paper()
    };
    let arx = mggp::narx::fit_arx(&spec, &runs, &config)?;
    let model = arx.models()[channel(output)].clone();
    CraneModel::from_model(output, terminals.terminals(output), model)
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
/// use crane_predictor::identify::{arx_terminal_config, evaluate, fit_arx_pair};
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

/// The terminal set of ARX models with `config`'s orders and coupling.
pub fn arx_terminal_config(config: &ArxConfig) -> TerminalConfig {
    TerminalConfig {
        coupling: config.coupling.into(),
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
/// as coupled models must be) on `runs`, for every `k` in `steps`. MGGP and ARX models go
/// through this same code.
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
    let predictor = Predictor::new(&spec, &pairs)?;
    let mut out = Vec::new();
    for &k in steps {
        let mut per_slot: Vec<Vec<mggp::narx::Metrics>> = vec![Vec::new(); models.len()];
        for run in &nruns {
            let series = predictor.k_step(run, k)?;
            for (slot, per) in per_slot.iter_mut().enumerate() {
                per.push(mggp::narx::Metrics::of(
                    series.measured(run, slot),
                    &series.values[slot],
                ));
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn effective(w: &[f64]) -> f64 {
        let s: f64 = w.iter().sum();
        s * s / w.iter().map(|v| v * v).sum::<f64>()
    }

    proptest! {
        /// Tempered weights have mean 1, keep the order of the log weights, and keep at least
        /// the required effective number of runs; untempered when that already holds.
        #[test]
        fn tempered_weights_keep_half_the_runs_effective(
            logs in prop::collection::vec(-30.0f64..30.0, 1..20),
        ) {
            let w = tempered_weights(&logs, MIN_EFFECTIVE_RUNS);
            let n = logs.len() as f64;
            prop_assert!((w.iter().sum::<f64>() / n - 1.0).abs() < 1e-9);
            prop_assert!(effective(&w) >= MIN_EFFECTIVE_RUNS * n * (1.0 - 1e-9), "{w:?}");
            for i in 0..logs.len() {
                for j in 0..logs.len() {
                    if logs[i] > logs[j] {
                        prop_assert!(w[i] >= w[j]);
                    }
                }
            }
            let top = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let plain: Vec<f64> = logs.iter().map(|l| (l - top).exp()).collect();
            if effective(&plain) >= MIN_EFFECTIVE_RUNS * n {
                let mean = plain.iter().sum::<f64>() / n;
                for (a, b) in w.iter().zip(&plain) {
                    prop_assert!((a - b / mean).abs() <= 1e-12 * (1.0 + a.abs()));
                }
            }
        }
    }

    #[test]
    fn run_weightings_default_per_output_and_read_back() {
        let d = RunWeightings::default();
        assert_eq!(d.of(Output::Position), RunWeighting::Auto);
        assert_eq!(d.of(Output::Sway), RunWeighting::Pooled);
        assert_eq!(
            RunWeightings::all(RunWeighting::Pooled).of(Output::Position),
            RunWeighting::Pooled
        );
        let text = serde_json::to_string(&d).unwrap();
        assert_eq!(text, r#"{"position":"auto","sway":"pooled"}"#);
        let back: RunWeightings =
            serde_json::from_str(r#"{"position":"balanced","sway":"balanced"}"#).unwrap();
        assert_eq!(back, RunWeightings::all(RunWeighting::Balanced));
        assert!(serde_json::from_str::<RunWeightings>(r#"{"swing":"pooled"}"#).is_err());
    }

    #[test]
    fn one_dominant_run_is_tempered_and_equal_runs_get_equal_weights() {
        let w = tempered_weights(&[0.0, 0.0, 0.0, 8.0], 0.5);
        assert!((effective(&w) - 2.0).abs() < 1e-6, "{w:?}");
        assert!(w[3] > w[0]);
        let w = tempered_weights(&[1.5; 5], 0.5);
        assert!(w.iter().all(|v| (v - 1.0).abs() < 1e-15));
        assert!(tempered_weights(&[], 0.5).is_empty());
    }
}
