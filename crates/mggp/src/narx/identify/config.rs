//! The configuration of an identification: objective, horizon solver, constant tuning,
//! initial models and [`IdentifyConfig`], checked once by [`IdentifyConfig::validate`].

use gp_core::{ConstantSpec, Symbol};
use nlls::LevenbergMarquardt;
use serde::{Deserialize, Serialize};

use super::choice::SelectionRule;
use super::weighting::{RunWeighting, run_weights};
#[cfg(doc)]
use super::{Identification, linear_individuals, model_individuals, select_genes};
use crate::config::MggpConfig;
use crate::local_search::LocalSearch;
use crate::narx::data::NarxRun;
use crate::narx::error::NarxError;
use crate::narx::fitness::{RefineFilter, RefineOrder};
use crate::narx::frols::FrolsConfig;
use crate::narx::objective::HorizonConfig;
use crate::narx::predict::StartSelection;
use crate::narx::scaling::Scaling;
use crate::narx::spec::NarxSpec;

/// Largest horizon `P` [`IdentifyConfig::validate`] accepts (as many steps as a run has at
/// most samples in `crane-model`).
pub const MAX_HORIZON: usize = 10_000_000;

/// Largest [`IdentifyConfig::case_windows`] [`IdentifyConfig::validate`] accepts.
pub const MAX_CASE_WINDOWS: usize = 100_000;

/// The error objective of the evolution and the polish.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The horizon MSE of eq. 4: every start iterated `P` = [`HorizonConfig::horizon`]
    /// steps (the paper; what k-step-ahead prediction scores).
    #[default]
    Horizon,
    /// Free-run simulation: one start per run, at its largest lag, iterated to the end of
    /// the shortest training run (to the end of every run when the runs are equally long);
    /// what simulation benchmarks score. [`HorizonConfig::horizon`] and
    /// [`HorizonConfig::starts`] are then ignored in the evolution and the polish (the
    /// P-step Theil coefficient of the front still uses `horizon`).
    FreeRun,
}

/// The Levenberg–Marquardt settings of the horizon refinement (evolution, polish, joint
/// polish).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HorizonSolver {
    /// `nlls`'s Nielsen preset ([`LevenbergMarquardt::nielsen_v1`]): the settings the
    /// pipeline was tuned and measured with (the crane reproductions, the run weighting, the
    /// choice rules). The default, so that results stay as recorded.
    #[default]
    Nielsen,
    /// `nlls`'s default, Moré's trust region with MINPACK's stopping rules (certified
    /// accuracy on the NIST problems); on the horizon objective its effect is recorded in
    /// `docs/bench-records/2026-12-17-generic-pipeline.md`.
    TrustRegion,
}

impl HorizonSolver {
    /// The solver settings.
    pub fn solver(self) -> LevenbergMarquardt {
        match self {
            HorizonSolver::Nielsen => LevenbergMarquardt::nielsen_v1(),
            HorizonSolver::TrustRegion => LevenbergMarquardt::default(),
        }
    }
}

/// Which LM refinements of an identification tune the constants inside the genes
/// ([`IdentifyConfig::tune_constants`]); the tuned genes of the evolution's refinements go
/// back into the population.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ConstantTuning {
    /// Bias and weights only (the paper).
    #[default]
    Off,
    /// The final polish of the front only.
    Polish,
    /// The evolution's refinements and the polish.
    Always,
}

/// Which individuals enter the initial population besides the random (PTC2) ones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InitialModels {
    /// A fully random population (the paper).
    Random,
    /// The [`linear_individuals`] (ARX-like models) as well: they give the evolution a
    /// linear floor. The default, as it costs one or two slots of the population.
    #[default]
    Linear,
}

/// Where the genes of the gene pool come from ([`GenePool::source`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoolSource {
    /// The genes of the evolution's final front.
    FinalFront,
    /// The genes of the front of every generation (the initial population's too): genes the
    /// evolution found and later lost stay in the pool.
    EveryFront,
    /// The genes of every candidate the evolution scored, each with the lowest error of a
    /// candidate that held it: the whole search, not only what survived selection.
    #[default]
    Candidates,
}

/// How the gene pool's selection path picks its next gene ([`GenePool::score`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoolScore {
    /// The error reduction ratio of the one-step fit ([`select_genes`]): one dot product per
    /// gene and step.
    #[default]
    Err,
    /// The evolution's objective (its starts) of the model the gene would make with those
    /// chosen so far, at their one-step least-squares weights: one objective evaluation per
    /// gene and step, like the evolution's screening of a candidate.
    Objective,
    /// Not a path: from the genes of the most accurate evolved member (lowest polished
    /// objective, at most `max_genes` genes), each pass makes the one exchange of a gene for a
    /// pool gene (or, below `max_genes`, the one addition) that lowers the evolution's
    /// objective at one-step least-squares weights the most, for at most
    /// [`GenePool::passes`] passes; one objective evaluation per gene, position and pass.
    Exchange,
}

/// Gene selection by orthogonal least squares over the evolved gene pool
/// ([`IdentifyConfig::gene_pool`], [`select_genes`]): after the evolution, the distinct genes
/// of its fronts are pooled, at most [`GenePool::max_genes`] of them chosen by forward
/// orthogonal least squares on the error reduction ratio of the one-step fit, and the
/// models of that selection path polished like the front's members; each joins the front,
/// with origin [`Origin::Evolved`](super::Origin::Evolved) (all its genes come from the
/// evolution), unless a member at most as complex is at least as accurate.
///
/// # Examples
/// ```
/// use mggp::narx::identify::{GenePool, IdentifyConfig, PoolSource};
/// let config: IdentifyConfig =
///     serde_json::from_str(r#"{"gene_pool": {"source": "final_front"}}"#).unwrap();
/// let pool = config.gene_pool.as_ref().unwrap();
/// assert_eq!(pool.source, PoolSource::FinalFront);
/// assert_eq!(pool.max_genes_of(&config), config.mggp.max_genes);
/// assert!(config.validate().is_ok());
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GenePool {
    /// Genes of a selected model at most; 0 (the default) for `mggp.max_genes`, the
    /// evolution's own limit.
    pub max_genes: usize,
    /// Distinct genes in the pool at most (default [`GenePool::DEFAULT_MAX_POOL`]): those of
    /// the lowest error of a front individual that held them, then the smaller. The pool's
    /// one-step columns are held in memory, `8·rows` bytes per gene (190 MB for 1,000 genes
    /// over 24,000 rows).
    pub max_pool: usize,
    /// Which fronts the genes come from.
    pub source: PoolSource,
    /// How the path picks its next gene.
    pub score: PoolScore,
    /// Passes of [`PoolScore::Exchange`] at most (default 8).
    pub passes: usize,
    /// Whether every prefix of the selection path (the first 1, 2, … genes chosen) is a
    /// candidate, each polished (default), or only the whole path.
    pub prefixes: bool,
}

impl GenePool {
    /// The default [`GenePool::max_pool`].
    pub const DEFAULT_MAX_POOL: usize = 1000;

    /// The genes of a selected model at most under `config`.
    pub fn max_genes_of(&self, config: &IdentifyConfig) -> usize {
        if self.max_genes == 0 {
            config.mggp.max_genes
        } else {
            self.max_genes
        }
    }
}

impl Default for GenePool {
    fn default() -> Self {
        GenePool {
            max_genes: 0,
            max_pool: GenePool::DEFAULT_MAX_POOL,
            source: PoolSource::default(),
            score: PoolScore::default(),
            passes: 8,
            prefixes: true,
        }
    }
}

/// Settings of one output's identifications that differ from the shared ones
/// ([`IdentifyConfig::outputs`]): each field given replaces the shared value for that output
/// alone, each field left out (`None`) keeps it. For the levers that pay on one output and
/// cost on another: on the crane's coupled pair, the coefficient levers for sway alone gave
/// an evolved-only sway model 9–25 % more accurate than coupled FROLS on two seeds, where
/// for both outputs they had cost twice the time
/// (`docs/bench-records/2026-12-25-physics-cubic.md`).
///
/// # Examples
/// ```
/// use mggp::LocalSearch;
/// use mggp::narx::RefineOrder;
/// use mggp::narx::identify::{IdentifyConfig, OutputSettings};
/// let mut config = IdentifyConfig::default();
/// config.outputs = vec![
///     OutputSettings::default(),
///     OutputSettings {
///         lag_expansion: Some(0.1),
///         local_search: Some(LocalSearch { iterations: 10, max_rows: 1024 }),
///         ..OutputSettings::default()
///     },
/// ];
/// assert_eq!(config.for_output(0).mggp.lag_expansion, 0.0);
/// assert_eq!(config.for_output(1).mggp.lag_expansion, 0.1);
/// assert_eq!(config.for_output(1).refine_order, RefineOrder::OneStep); // the shared value
/// assert!(config.for_output(1).outputs.is_empty());
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSettings {
    /// [`IdentifyConfig::refine_order`] of this output.
    pub refine_order: Option<RefineOrder>,
    /// [`MggpConfig::lag_expansion`] of this output.
    pub lag_expansion: Option<f64>,
    /// [`MggpConfig::local_search`] of this output.
    pub local_search: Option<LocalSearch>,
    /// [`IdentifyConfig::tune_constants`] of this output.
    pub tune_constants: Option<ConstantTuning>,
}

/// Settings of an identification: one home for each value (the RNG seed is
/// `mggp.seed`, the horizon `horizon.horizon`, the LM budgets `lm_iterations` and
/// `polish_iterations`).
///
/// The defaults assume nothing about the data: the paper's GP settings (Table 2), the
/// horizon objective with `P = 20` on every start, LM refinements of 5 iterations for the 40
/// candidates of each generation with the best one-step fit, without a one-step filter,
/// pooled runs, the choice by the P-step error. Crane presets live in `crane-predictor`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IdentifyConfig {
    /// The GP engine's settings (population, generations, rates, limits, RNG seed).
    pub mggp: MggpConfig,
    /// The function set of the genes (default: the paper's `+ − × aq`).
    pub functions: Vec<Symbol>,
    /// Ephemeral random constants among the genes' terminals (default: none, the paper's
    /// terminal set). With [`MggpConfig::local_search`] on, every new individual's
    /// constants are tuned before it is scored.
    pub constants: Option<ConstantSpec>,
    /// Which LM refinements also tune the numeric constants inside the genes, on the
    /// objective itself ([`crate::narx::tune_constants`], with exact sensitivities for the
    /// constants as for the weights). Default [`ConstantTuning::Off`].
    pub tune_constants: ConstantTuning,
    /// How the channels are scaled for the search ([`Scaling`]): the models and scores of
    /// the result are always in the units of the data given. Default [`Scaling::None`].
    pub scaling: Scaling,
    /// The error objective.
    pub objective: Objective,
    /// The horizon objective: `horizon` (`P`), `starts` of the evolution, Jacobian mode,
    /// divergence bound, output weights. Its `run_weights`, when given, are used as they are
    /// (one per training run) instead of the [`IdentifyConfig::run_weighting`] rule.
    pub horizon: HorizonConfig,
    /// Start times of the final polish and of the training errors of the front.
    pub polish_starts: StartSelection,
    /// Which candidates may be refined by LM during evolution. Default `Always`: with the
    /// per-generation limit only the most promising few are refined anyway, and a one-step
    /// threshold tuned on one kind of data (the crane presets use `OneStepNmseBelow(1e-3)`)
    /// would switch LM off without a word on noisier data.
    pub filter: RefineFilter,
    /// At most this many new candidates per generation are refined by LM: those that pass
    /// the filter, first in the [`IdentifyConfig::refine_order`]. `usize::MAX` refines every
    /// candidate that passes (the paper). Default 40 (a fifth of the paper's population),
    /// with [`IdentifyConfig::lm_iterations`] 5: on Cascaded Tanks this budget gave a median
    /// evolved test RMS of 0.421 V over seeds 1–10, 4 refinements of 10 iterations 0.527 V,
    /// 20 of 10 about the same as 40 of 5, and 80 of 3 or 50 of 10 no better, at 2–3× the
    /// base's time (`docs/bench-records/2026-12-24-refine-budget.md`).
    pub refine_per_generation: usize,
    /// Which candidates of a generation are refined first ([`RefineOrder`]).
    pub refine_order: RefineOrder,
    /// The cases of ε-lexicase selection, when `mggp.lexicase` is above 0: the error
    /// objective's MSE in each of `case_windows` equal windows of time of each training run
    /// ([`HorizonObjective::case_errors`](crate::narx::HorizonObjective::case_errors)), so a
    /// parent can win by predicting one run, or one stretch of a single record, best.
    /// Default 1: one case per run. At least 1.
    pub case_windows: usize,
    /// The share of `mggp.generations` that a coupled system's earlier passes run, the ones
    /// that only provide a partner for the next output's evolution
    /// ([`identify_system`](super::identify_system)): `⌈share · generations⌉`, at least one.
    /// Default 1, the final passes' budget. The crane presets set ½: on the coupled crane
    /// pair with ε-lexicase parents, a partner pass of 50 generations instead of 100 gave
    /// final models as accurate or more in 3 seeds of 3, for 0.7× the pair's time
    /// (`docs/bench-records/2026-12-25-lexicase-presets.md`). In (0, 1].
    pub partner_budget: f64,
    /// The share of `mggp.generations` that the final pass of an output identified a second
    /// time runs (coupled systems: every output but the last, then with the final partners),
    /// `⌈share · generations⌉`, at least one. Default 1. The crane presets set ½: on the
    /// coupled crane pair it left the evolved-only sway model as it was (seeds 1–3) and the
    /// position model 6–11× more accurate than FROLS, and brought the full preset's pair
    /// from 123 s to 110 s on seed 1 (`docs/bench-records/2026-12-25-lexicase-presets.md`).
    /// In (0, 1].
    pub repeat_budget: f64,
    /// The LM solver of the horizon refinement.
    pub solver: HorizonSolver,
    /// LM iterations per candidate during evolution (0: no refinement during evolution).
    /// Default 5 (see [`IdentifyConfig::refine_per_generation`]).
    pub lm_iterations: usize,
    /// LM iterations of the final polish (0 skips the polish). Default 50: on Cascaded Tanks
    /// the free-run polish of a 30-term model stops at an objective 6 % above its converged
    /// value after 20 iterations and reaches it by 50 (100 and 200 give the same); a
    /// converged polish costs nothing where it converges sooner. The crane presets keep the
    /// 20 they were measured with.
    pub polish_iterations: usize,
    /// How many members of the final front are polished: those with the lowest error
    /// objective (the others are only rescored on the polish starts). `usize::MAX` polishes
    /// all.
    pub polish_members: usize,
    /// How the model is chosen from the front.
    pub selection: SelectionRule,
    /// Individuals of the initial population besides the random ones.
    pub initial_models: InitialModels,
    /// When set, the polynomial NARX model that FROLS with these settings fits on the
    /// training runs ([`crate::narx::frols`]), its weights polished like the front's (same
    /// starts, budget, solver and partners), joins the final front unless a member at most as
    /// complex is at least as accurate; the choice then treats it like any member, and a
    /// coupled system's joint polish refines it with the others. The evolution never beats
    /// the classical identifier by less than nothing: its front can only gain. Default
    /// `None`: FROLS's cost grows with the number of regressors to the power of the degree
    /// (560 candidates for 13 regressors at degree 3, about a second on 24,000 rows), which
    /// a generic default should not impose. (To start the evolution from such a model
    /// instead, pass [`model_individuals`] to [`Identification::initial_individuals`]; that
    /// measured slower, `docs/bench-records/2026-12-17-frols-candidate.md`.)
    pub frols_candidate: Option<FrolsConfig>,
    /// With [`IdentifyConfig::frols_candidate`]: this many *hybrid* candidates also join the
    /// final front, each the FROLS model's terms together with the genes of one of the
    /// most accurate evolved members (lowest polished horizon MSE first), their weights by
    /// one-step least squares on all of them and then polished like the front. Gene-level
    /// crossover of the two identifiers: the polynomial brings the many small terms a
    /// gene-limited individual cannot hold, the evolved genes what no monomial expresses
    /// (saturations, quotients). Default 0; each costs one more polish.
    pub frols_hybrids: usize,
    /// When set, gene selection by orthogonal least squares over the evolved gene pool
    /// ([`GenePool`]): models made of the most useful genes the evolution found, whichever
    /// individuals held them, join the front after the polish. Default `None` (not measured
    /// to pay: `docs/bench-records/2026-12-24-gene-pool-selection.md`).
    pub gene_pool: Option<GenePool>,
    /// How the runs' errors are weighed, per output: entry `j` for output `j`, the last entry
    /// for the outputs beyond; empty means [`RunWeighting::Pooled`] for all.
    pub run_weighting: Vec<RunWeighting>,
    /// Settings that differ per output: entry `j` for output `j`'s identifications
    /// ([`IdentifyConfig::for_output`]); the outputs beyond take the shared settings, and more
    /// entries than outputs is an error. Empty by default.
    pub outputs: Vec<OutputSettings>,
    /// Samples at the start of every run skipped by the free-run RMS of the front (an
    /// initialisation window, counted from the run's first sample; the largest lag is always
    /// skipped).
    pub free_run_skip: usize,
}

/// `error` of the settings of `outputs[output]`, saying which entry it comes from.
fn in_output_entry(error: NarxError, output: usize) -> NarxError {
    let entry = |value: String| format!("{value} (in `outputs[{output}]`)");
    match error {
        NarxError::InvalidConfig {
            name,
            value,
            expected,
        } => NarxError::InvalidConfig {
            name,
            value: entry(value),
            expected,
        },
        NarxError::Engine(crate::error::MggpError::InvalidConfig {
            field,
            value,
            expected,
        }) => NarxError::Engine(crate::error::MggpError::InvalidConfig {
            field,
            value: entry(value),
            expected,
        }),
        other => other,
    }
}

impl Default for IdentifyConfig {
    fn default() -> Self {
        IdentifyConfig {
            mggp: MggpConfig::default(),
            functions: gp_core::PrimitiveSet::PAPER_FUNCTIONS.to_vec(),
            constants: None,
            tune_constants: ConstantTuning::Off,
            scaling: Scaling::None,
            objective: Objective::Horizon,
            horizon: HorizonConfig::default(),
            polish_starts: StartSelection::All,
            filter: RefineFilter::Always,
            refine_per_generation: 40,
            refine_order: RefineOrder::default(),
            case_windows: 1,
            partner_budget: 1.0,
            repeat_budget: 1.0,
            solver: HorizonSolver::default(),
            lm_iterations: 5,
            polish_iterations: 50,
            polish_members: 6,
            selection: SelectionRule::default(),
            initial_models: InitialModels::default(),
            frols_candidate: None,
            frols_hybrids: 0,
            gene_pool: None,
            run_weighting: Vec::new(),
            outputs: Vec::new(),
            free_run_skip: 0,
        }
    }
}

impl IdentifyConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`NarxError::InvalidConfig`] naming the field, or the engine's config error.
    pub fn validate(&self) -> Result<(), NarxError> {
        self.mggp.validate()?;
        if self.horizon.horizon == 0 || self.horizon.horizon > MAX_HORIZON {
            return Err(NarxError::InvalidConfig {
                name: "horizon",
                value: self.horizon.horizon.to_string(),
                expected: "in 1..=10000000",
            });
        }
        if self.functions.is_empty() || self.functions.iter().any(|f| f.arity() == 0) {
            return Err(NarxError::InvalidConfig {
                name: "functions",
                value: format!("{:?}", self.functions),
                expected: "at least one function symbol (no variables or constants)",
            });
        }
        if self.case_windows == 0 || self.case_windows > MAX_CASE_WINDOWS {
            return Err(NarxError::InvalidConfig {
                name: "case_windows",
                value: self.case_windows.to_string(),
                expected: "in 1..=100000",
            });
        }
        for (name, share) in [
            ("partner_budget", self.partner_budget),
            ("repeat_budget", self.repeat_budget),
        ] {
            if !(share > 0.0 && share <= 1.0) {
                return Err(NarxError::InvalidConfig {
                    name,
                    value: share.to_string(),
                    expected: "in (0, 1]: a share of `mggp.generations`",
                });
            }
        }
        if let Some(frols) = &self.frols_candidate {
            frols.validate()?;
        }
        if self.frols_hybrids > 0 && self.frols_candidate.is_none() {
            return Err(NarxError::InvalidConfig {
                name: "frols_hybrids",
                value: self.frols_hybrids.to_string(),
                expected: "0 unless `frols_candidate` is set (a hybrid fuses the FROLS model \
                           with evolved genes)",
            });
        }
        if let Some(pool) = &self.gene_pool {
            if pool.max_pool == 0 {
                return Err(NarxError::InvalidConfig {
                    name: "gene_pool.max_pool",
                    value: pool.max_pool.to_string(),
                    expected: "at least 1 gene",
                });
            }
            if pool.max_genes > crate::config::MAX_GENES {
                return Err(NarxError::InvalidConfig {
                    name: "gene_pool.max_genes",
                    value: pool.max_genes.to_string(),
                    expected: "at most 1024 (0 for `mggp.max_genes`)",
                });
            }
        }
        self.filter.validate()?;
        for output in 0..self.outputs.len() {
            self.for_output(output)
                .validate()
                .map_err(|e| in_output_entry(e, output))?;
        }
        Ok(())
    }

    /// The settings of output `output`'s identifications: these, with the fields of
    /// `outputs[output]` in place of the shared ones, and no per-output entries.
    pub fn for_output(&self, output: usize) -> IdentifyConfig {
        let mut config = self.clone();
        config.outputs = Vec::new();
        if let Some(o) = self.outputs.get(output) {
            if let Some(order) = o.refine_order {
                config.refine_order = order;
            }
            if let Some(share) = o.lag_expansion {
                config.mggp.lag_expansion = share;
            }
            if let Some(search) = o.local_search {
                config.mggp.local_search = search;
            }
            if let Some(tuning) = o.tune_constants {
                config.tune_constants = tuning;
            }
        }
        config
    }

    /// The generations of a coupled system's earlier (partner) passes:
    /// `⌈partner_budget · mggp.generations⌉`, at least 1.
    ///
    /// # Examples
    /// ```
    /// use mggp::narx::identify::IdentifyConfig;
    /// let mut config = IdentifyConfig::default();
    /// config.mggp.generations = 100;
    /// config.partner_budget = 0.5;
    /// assert_eq!(config.partner_generations(), 50);
    /// config.partner_budget = 0.001;
    /// assert_eq!(config.partner_generations(), 1);
    /// ```
    pub fn partner_generations(&self) -> usize {
        self.share_of_generations(self.partner_budget)
    }

    /// The generations of a coupled system's repeated final passes:
    /// `⌈repeat_budget · mggp.generations⌉`, at least 1.
    pub fn repeat_generations(&self) -> usize {
        self.share_of_generations(self.repeat_budget)
    }

    fn share_of_generations(&self, share: f64) -> usize {
        ((share * self.mggp.generations as f64).ceil() as usize).max(1)
    }

    /// The run weighting of output `output`'s model.
    pub fn run_weighting_of(&self, output: usize) -> RunWeighting {
        self.run_weighting
            .get(output)
            .or(self.run_weighting.last())
            .copied()
            .unwrap_or_default()
    }

    pub(super) fn horizon_with(
        &self,
        starts: StartSelection,
        run_weights: Option<Vec<f64>>,
    ) -> HorizonConfig {
        HorizonConfig {
            starts,
            run_weights,
            ..self.horizon.clone()
        }
    }

    /// The objective's horizon configuration on `runs` for `starts`: the configured horizon,
    /// or for [`Objective::FreeRun`] one start per run to the end of the shortest (what the
    /// evolution and the polish minimise; pass it to [`crate::narx::frols::FrolsModel::polish`]
    /// to polish a FROLS model on the same objective).
    ///
    /// # Examples
    /// ```
    /// use mggp::narx::identify::{IdentifyConfig, Objective};
    /// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec, StartSelection};
    /// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1, 2])],
    ///                          vec![], Coupling::Uncoupled).unwrap();
    /// let run = NarxRun { name: "r".into(), inputs: vec![vec![0.0; 100]],
    ///                     outputs: vec![vec![0.0; 100]], constants: vec![] };
    /// let mut config = IdentifyConfig::default();
    /// config.objective = Objective::FreeRun;
    /// let h = config.objective_on(&spec, &[run], StartSelection::All, None);
    /// assert_eq!(h.horizon, 98); // from the largest lag to the end
    /// assert_eq!(h.starts, StartSelection::First);
    /// ```
    pub fn objective_on(
        &self,
        spec: &NarxSpec,
        runs: &[NarxRun],
        starts: StartSelection,
        run_weights: Option<Vec<f64>>,
    ) -> HorizonConfig {
        match self.objective {
            Objective::Horizon => self.horizon_with(starts, run_weights),
            Objective::FreeRun => {
                let shortest = runs.iter().map(NarxRun::len).min().unwrap_or(0);
                HorizonConfig {
                    horizon: shortest.saturating_sub(spec.max_lag()).max(1),
                    ..self.horizon_with(StartSelection::First, run_weights)
                }
            }
        }
    }

    /// The run weights of output `outputs`' models for `runs`, with the reference fitted on
    /// `train` (averaged over the outputs, a pooled output counting with weight 1 per run);
    /// `None` when every one is pooled. Explicit `horizon.run_weights` win on the training
    /// runs.
    pub(super) fn run_weights(
        &self,
        spec: &NarxSpec,
        train: &[NarxRun],
        runs: &[NarxRun],
        outputs: &[usize],
        on_training_runs: bool,
    ) -> Result<Option<Vec<f64>>, NarxError> {
        if on_training_runs && self.horizon.run_weights.is_some() {
            return Ok(self.horizon.run_weights.clone());
        }
        let balanced = |o: &usize| self.run_weighting_of(*o).balances(spec.coupling());
        if runs.is_empty() || !outputs.iter().any(balanced) {
            return Ok(None);
        }
        let mut total = vec![0.0; runs.len()];
        for o in outputs {
            let w = if balanced(o) {
                run_weights(spec, train, runs, *o, self.horizon.horizon)?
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
