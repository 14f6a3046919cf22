//! The identification pipeline for any system: from runs to a front of models and a choice.
//!
//! 1. **Evolution**: MGGP ([`crate::run_seeded`]) evolves gene sets; each candidate's weights
//!    come from one-step least squares (eq. 2, by QR). Its error objective is the horizon MSE
//!    (eq. 4) on the evolution starts ([`crate::narx::HorizonFitness`]); of each generation's
//!    candidates that pass the [`RefineFilter`], the `refine_per_generation` most promising
//!    get their weights refined by Levenberg–Marquardt on that objective. NSGA-II keeps the
//!    front of (error, complexity).
//! 2. **Polish**: the `polish_members` lowest-error members of the final front are refined
//!    again on the polish starts (all starts by default); every member is scored on the
//!    training runs and, when given, on the validation runs: horizon MSE, P-step Theil
//!    coefficient and free-run RMS. Divergence on the validation runs is judged against the
//!    training runs' range ([`Identified::divergence_bounds`], a [`DivergenceBounds`]), not
//!    the validation runs' own; score test runs the same way with
//!    [`Predictor::with_divergence_bounds`]. With [`IdentifyConfig::frols_candidate`] the
//!    output's FROLS model, polished the same way, joins the front unless a member at most as
//!    complex is at least as accurate.
//! 3. **Choice** ([`SelectionRule`]).
//!
//! **Coupled models** see the lags of every output and are iterated jointly. A candidate for
//! one output is then scored with fixed *partners* predicting the others: [`Identification`]
//! uses the [`linear_model`]s unless given others; [`identify_system`] identifies every output
//! in turn with the latest models of the others, then all but the last again, and finally
//! refines all chosen models jointly.
//!
//! The [`Objective`] is the horizon MSE over `P` steps (the paper) or the free-run
//! simulation error (one start per run): the latter is what simulation benchmarks score.
//!
//! # Examples
//! Identifying a nonlinear first-order system `y(k) = 0.6 y(k−1) + u(k−1)² · 0.5` from two
//! runs, with a small budget:
//! ```
//! use mggp::narx::identify::{IdentifyConfig, Identification};
//! use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
//! let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
//!                          vec![], Coupling::Uncoupled).unwrap();
//! let run = |phase: usize| {
//!     let u: Vec<f64> = (0..200).map(|k| (((k + phase) * 37 % 17) as f64 - 8.0) / 8.0).collect();
//!     let mut y = vec![0.0; 200];
//!     for k in 1..200 { y[k] = 0.6 * y[k - 1] + 0.5 * u[k - 1] * u[k - 1]; }
//!     NarxRun { name: format!("run{phase}"), inputs: vec![u], outputs: vec![y], constants: vec![] }
//! };
//! let train = [run(0), run(5)];
//! let mut config = IdentifyConfig::default();
//! config.mggp.population_size = 30;
//! config.mggp.generations = 8;
//! config.horizon.horizon = 5;
//! let found = Identification::new(&spec, &train, 0, &config).run().unwrap();
//! let best = found.chosen();
//! assert!(best.horizon_mse < 1e-3 * 0.1, "{}", best.horizon_mse);
//! ```

mod choice;
mod config;
mod linear;
mod pool;
mod scoring;
mod seeds;
mod steps;
mod system;
mod weighting;

use std::time::{Duration, Instant};

use gp_core::{Symbol, Tree};
use nlls::LevenbergMarquardt;
use serde::{Deserialize, Serialize};

pub use choice::{
    HORIZON_MSE_PARSIMONY_TOLERANCE, PARSIMONY_TOLERANCE, SelectionRule, choose, partner_index,
};
pub use config::*;
pub use linear::{linear_individuals, linear_model};
pub use pool::{GeneSelection, select_genes};
pub use scoring::*;
pub use seeds::{model_individuals, packed_genes};
pub use system::{IdentifiedSystem, identify_system};
pub use weighting::{MIN_EFFECTIVE_RUNS, RunWeighting, reference_arx_orders, run_weights};

use crate::engine::PhaseTimes;
use crate::model::Model;
use crate::narx::data::{NarxRun, Regressors, validate_runs};
use crate::narx::error::NarxError;
use crate::narx::fitness::{HorizonFitness, RefineFilter};
use crate::narx::predict::DivergenceBounds;
#[cfg(doc)]
use crate::narx::predict::Predictor;
use crate::narx::scaling::{ChannelScales, Scaling};
use crate::narx::spec::{Coupling, NarxSpec};

/// One member of the final front: a model (a [`Model`], or a wrapper of one such as a
/// crane model) and its scores.
#[derive(Clone, Debug)]
pub struct FrontMember<M = Model> {
    /// The model (weights after the final polish).
    pub model: M,
    /// Total node count.
    pub complexity: usize,
    /// One-step MSE on the training runs.
    pub one_step_mse: f64,
    /// The objective (horizon MSE, eq. 4, or the free-run MSE) on the polish starts of the
    /// training runs.
    pub horizon_mse: f64,
    /// The same on the validation runs (all starts), if any were given, with divergence
    /// judged against the training runs' range ([`Identified::divergence_bounds`]).
    pub validation_horizon_mse: Option<f64>,
    /// The P-step error on the training runs: the mean over runs of Theil's coefficient of
    /// the `horizon`-step-ahead prediction (iterated with the partners when coupled);
    /// infinity when it diverges or no run is long enough.
    pub horizon_theil: f64,
    /// The same on the validation runs, if any were given (divergence judged against the
    /// training runs' range).
    pub validation_horizon_theil: Option<f64>,
    /// The free-run (simulation) RMS on the training runs in the output's units, pooled over
    /// runs, after the initialisation window ([`IdentifyConfig::free_run_skip`]); infinity
    /// when a free run diverges.
    pub free_run_rms: f64,
    /// The same on the validation runs, if any were given (divergence judged against the
    /// training runs' range).
    pub validation_free_run_rms: Option<f64>,
    /// Where the model comes from: the evolution, FROLS or a hybrid of both.
    pub origin: Origin,
}

/// Where a [`FrontMember`] comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// The evolution's final front.
    #[default]
    Evolved,
    /// The FROLS candidate ([`IdentifyConfig::frols_candidate`]).
    Frols,
    /// A hybrid of the FROLS model and an evolved member ([`IdentifyConfig::frols_hybrids`]).
    Hybrid,
}

impl Origin {
    /// The name files and tables use: `evolved`, `frols`, `hybrid` (as serde writes it).
    ///
    /// # Examples
    /// ```
    /// use mggp::narx::identify::Origin;
    /// assert_eq!(Origin::Hybrid.name(), "hybrid");
    /// assert_eq!(Origin::Frols.to_string(), "frols");
    /// ```
    pub fn name(self) -> &'static str {
        match self {
            Origin::Evolved => "evolved",
            Origin::Frols => "frols",
            Origin::Hybrid => "hybrid",
        }
    }
}

impl std::fmt::Display for Origin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl<M> FrontMember<M> {
    /// The same scores with another model (e.g. the same one wrapped with its terminals).
    pub fn with_model<N>(self, model: N) -> FrontMember<N> {
        FrontMember {
            model,
            complexity: self.complexity,
            one_step_mse: self.one_step_mse,
            horizon_mse: self.horizon_mse,
            validation_horizon_mse: self.validation_horizon_mse,
            horizon_theil: self.horizon_theil,
            validation_horizon_theil: self.validation_horizon_theil,
            free_run_rms: self.free_run_rms,
            validation_free_run_rms: self.validation_free_run_rms,
            origin: self.origin,
        }
    }
}

/// Where the time of an identification went. Fitness times are summed over worker threads.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timings {
    /// Wall time of the evolution.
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
    /// The gene pool step ([`IdentifyConfig::gene_pool`]; zeros without it).
    pub gene_pool: GenePoolTimings,
}

/// What the gene pool step ([`IdentifyConfig::gene_pool`]) did and cost.
#[derive(Clone, Debug, Default, Serialize)]
pub struct GenePoolTimings {
    /// Distinct genes met on the fronts (before [`GenePool::max_pool`] caps the pool).
    pub genes: usize,
    /// Models of the selection path that joined the front.
    pub members: usize,
    /// Wall time of the selection, the polish of its models and their scores (part of
    /// [`Timings::polish`]).
    pub time: Duration,
}

/// The result of an [`Identification`].
#[derive(Clone, Debug)]
pub struct Identified {
    /// The output identified.
    pub output: usize,
    /// The final front, by increasing complexity (never empty).
    pub front: Vec<FrontMember>,
    /// Index in `front` of the chosen model.
    pub chosen: usize,
    /// The fixed models of the other outputs the front was scored with (coupled only).
    pub partners: Vec<(usize, Model)>,
    /// Generations run.
    pub generations: usize,
    /// Where the time went.
    pub timings: Timings,
    /// The divergence bounds of the training runs ([`DivergenceBounds::from_runs`]), which
    /// the validation runs were scored with; give them to
    /// [`Predictor::with_divergence_bounds`] to score test runs the same way.
    pub divergence_bounds: DivergenceBounds,
    /// With [`IdentifyConfig::frols_candidate`]: the FROLS candidate's selection path, every
    /// prefix of it ([`crate::narx::frols::FrolsOutput::path_models`], 1 to `max_terms`
    /// terms) at its **least-squares** weights (not polished: polishing each prefix would
    /// cost as much as polishing the front again), scored like the front's unpolished
    /// members (origin [`Origin::Frols`]), by increasing number of terms; empty without the
    /// candidate. So a report can show where the evolution stands against the classical
    /// identifier at every complexity; the polished candidate itself is in `front` unless
    /// an evolved member dominates it.
    pub frols_path: Vec<FrontMember>,
}

impl Identified {
    /// The chosen member.
    pub fn chosen(&self) -> &FrontMember {
        &self.front[self.chosen]
    }

    /// The *evolved-only* choice ([`partner_index`]): the chosen member when it is evolved,
    /// else the member `rule` chooses among the evolved ones — what the pipeline chooses with
    /// the FROLS candidate and hybrids off (they join the front after the evolution and never
    /// displace an evolved member). [`identify_system`] gives it to the other outputs' later
    /// identifications as their partner.
    pub fn evolved_choice(&self, rule: SelectionRule) -> &FrontMember {
        &self.front[partner_index(&self.front, self.chosen, rule)]
    }
}

/// Progress of an identification, reported after every generation.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// The output being identified.
    pub output: usize,
    /// Generation just finished (0 is the initial population).
    pub generation: usize,
    /// Generations to run.
    pub generations: usize,
    /// Lowest error objective in the population.
    pub best_error: f64,
    /// Size of the current first front.
    pub front_size: usize,
}

/// The progress callback of an identification.
pub type ProgressFn<'p> = &'p mut dyn FnMut(&Progress);

/// One identification of one output's model (see the module docs), built step by step:
/// `Identification::new(&spec, &train, output, &config)`, then optionally
/// [`validation`](Identification::validation), [`partners`](Identification::partners),
/// [`initial_individuals`](Identification::initial_individuals) and
/// [`progress`](Identification::progress), then [`run`](Identification::run).
pub struct Identification<'a> {
    spec: &'a NarxSpec,
    train: &'a [NarxRun],
    validation: &'a [NarxRun],
    output: usize,
    config: &'a IdentifyConfig,
    partners: Option<Vec<(usize, Model)>>,
    extra: Vec<Vec<Tree>>,
    progress: Option<ProgressFn<'a>>,
}

impl<'a> Identification<'a> {
    /// An identification of output `output` from the training runs.
    pub fn new(
        spec: &'a NarxSpec,
        train: &'a [NarxRun],
        output: usize,
        config: &'a IdentifyConfig,
    ) -> Identification<'a> {
        Identification {
            spec,
            train,
            validation: &[],
            output,
            config,
            partners: None,
            extra: Vec::new(),
            progress: None,
        }
    }

    /// Runs that only score the final front for the choice (none by default: the choice
    /// then reads the training errors).
    pub fn validation(mut self, runs: &'a [NarxRun]) -> Self {
        self.validation = runs;
        self
    }

    /// The fixed models of the other outputs that coupled candidates are iterated with (by
    /// default the [`linear_model`]s; none for an uncoupled specification).
    pub fn partners(mut self, partners: Vec<(usize, Model)>) -> Self {
        self.partners = Some(partners);
        self
    }

    /// More individuals for the initial population (e.g. from physics), after the
    /// [`InitialModels`] of the settings.
    pub fn initial_individuals(mut self, individuals: Vec<Vec<Tree>>) -> Self {
        self.extra = individuals;
        self
    }

    /// A callback after every generation.
    pub fn progress(mut self, progress: ProgressFn<'a>) -> Self {
        self.progress = Some(progress);
        self
    }

    /// Runs the identification.
    ///
    /// # Errors
    /// Invalid settings, runs that do not fit the specification or are too short for its
    /// lags and the horizon, partners that do not fit, errors of the engine, and
    /// [`NarxError::NoData`] when every model of the front diverges.
    pub fn run(self) -> Result<Identified, NarxError> {
        let Identification {
            spec,
            train,
            validation,
            output,
            config,
            partners,
            extra,
            progress,
        } = self;
        config.validate()?;
        if config.outputs.len() > spec.outputs().len() {
            return Err(NarxError::InvalidConfig {
                name: "outputs",
                value: format!(
                    "{} entries for {} output(s)",
                    config.outputs.len(),
                    spec.outputs().len()
                ),
                expected: "at most one entry per output of the specification",
            });
        }
        if !config.outputs.is_empty() {
            // This output's own settings, resolved once: every step below reads one config.
            let own = config.for_output(output);
            let progress = progress.map(|p| -> &mut dyn FnMut(&Progress) { p });
            return Identification {
                spec,
                train,
                validation,
                output,
                config: &own,
                partners,
                extra,
                progress,
            }
            .run();
        }
        validate_runs(spec, train)?;
        if !validation.is_empty() {
            validate_runs(spec, validation)?;
        }
        if config.scaling == Scaling::Rms {
            return run_scaled(Identification {
                spec,
                train,
                validation,
                output,
                config,
                partners,
                extra,
                progress,
            });
        }
        let partners = match partners {
            Some(p) => p,
            None => default_partners(spec, train, output)?,
        };
        check_partners(spec, output, &partners)?;
        // Runs other than the training runs are judged against the training range.
        let divergence_bounds = DivergenceBounds::from_runs(spec, train)?;
        let regressors = Regressors::build(spec, output, train)?;
        let train_weights = config.run_weights(spec, train, train, &[output], true)?;
        let setting = Setting {
            spec,
            train,
            output,
            config,
            partners: &partners,
            regressors: &regressors,
            train_weights: &train_weights,
        };

        let evolved = steps::evolve(&setting, extra, progress)?;

        let t1 = Instant::now();
        let judge = steps::Judge::new(&setting, validation, &divergence_bounds)?;
        let polish = polisher(spec, train, output, config, &train_weights, &partners);
        let mut front =
            steps::polish_front(&evolved.result, &polish, &judge, config.polish_members);
        let t_pool = Instant::now();
        let pool_members = steps::add_pool(&setting, &evolved.pool, &polish, &judge, &mut front);
        let gene_pool = GenePoolTimings {
            genes: evolved.pool.len(),
            members: pool_members,
            time: t_pool.elapsed(),
        };
        let frols_path = match &config.frols_candidate {
            Some(frols) => steps::add_frols(&setting, frols, &polish, &judge, &mut front)?,
            None => Vec::new(),
        };
        let chosen = steps::sort_and_choose(&mut front, config.selection)?;
        let polish_time = t1.elapsed();

        let report = evolved.report;
        Ok(Identified {
            output,
            front,
            chosen,
            partners,
            generations: evolved.result.generations,
            timings: Timings {
                evolution: evolved.time,
                polish: polish_time,
                lm_thread_time: report.refinement,
                horizon_thread_time: report.screening,
                candidates: report.evaluated,
                reused: evolved.reused,
                refined: report.refined,
                phases: evolved.result.times,
                gene_pool,
            },
            divergence_bounds,
            frols_path,
        })
    }
}

/// The hybrid of [`IdentifyConfig::frols_hybrids`]: the genes of `frols` and of `evolved`
/// (those not already among the former) with the one-step least-squares bias and weights on
/// `columns` against `target` (a [`Regressors`]' [`Regressors::column_refs`] and
/// [`Regressors::target`]). Genes the solver drops keep weight 0: they cost nothing in
/// prediction and a polish may still use them.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::identify::hybrid_model;
/// let x: Vec<f64> = (0..50).map(|k| k as f64 / 10.0).collect();
/// let sq: Vec<f64> = x.iter().map(|v| v * v).collect();
/// let y: Vec<f64> = x.iter().zip(&sq).map(|(a, b)| 1.0 + 2.0 * a - 0.5 * b).collect();
/// let v0 = Tree::leaf(Symbol::Var(0));
/// let frols = Model::new(vec![v0.clone()], 0.0, vec![1.0]);
/// let evolved = Model::new(vec![v0.clone(), Tree::leaf(Symbol::Var(1))], 0.0, vec![1.0, 1.0]);
/// let h = hybrid_model(&frols, &evolved, &[&x, &sq], &y);
/// assert_eq!(h.genes().len(), 2); // `Var(0)` once
/// assert!((h.weights()[1] + 0.5).abs() < 1e-9 && (h.bias() - 1.0).abs() < 1e-9);
/// ```
///
/// # Panics
/// If a column's length differs from `target`'s ([`crate::least_squares`]).
#[track_caller]
pub fn hybrid_model(frols: &Model, evolved: &Model, columns: &[&[f64]], target: &[f64]) -> Model {
    let mut genes: Vec<Tree> = frols.genes().to_vec();
    for g in evolved.genes() {
        if !genes.contains(g) {
            genes.push(g.clone());
        }
    }
    let values: Vec<Vec<f64>> = genes
        .iter()
        .map(|g| gp_core::evaluate(g, columns))
        .collect();
    let refs: Vec<&[f64]> = values.iter().map(Vec::as_slice).collect();
    let fit = crate::weights::least_squares(&refs, target);
    Model::new(genes, fit.bias, fit.weights)
}

/// The fitness of the final polish of output `output`'s models: every polish start, the
/// polish budget of the configured solver, the partners.
fn polisher<'a>(
    spec: &NarxSpec,
    train: &'a [NarxRun],
    output: usize,
    config: &IdentifyConfig,
    train_weights: &Option<Vec<f64>>,
    partners: &[(usize, Model)],
) -> HorizonFitness<'a> {
    HorizonFitness::new(
        spec,
        train,
        output,
        config.objective_on(spec, train, config.polish_starts, train_weights.clone()),
    )
    .with_solver(
        config
            .solver
            .solver()
            .with_max_iterations(config.polish_iterations.max(1)),
    )
    .with_filter(if config.polish_iterations > 0 {
        RefineFilter::Always
    } else {
        RefineFilter::Never
    })
    .with_partners(partners.to_vec())
    .with_constant_tuning(config.tune_constants != ConstantTuning::Off)
}

/// [`Identification::run`] on channels divided by their RMS over the training runs
/// ([`Scaling::Rms`], [`ChannelScales`]): the partners go in rewritten over the scaled
/// channels, the front, its scores and the partners come out rewritten into the user's
/// units (errors and RMS scaled back, Theil coefficients unchanged: they are ratios), the
/// front sorted again by the rewritten models' complexity.
fn run_scaled(id: Identification<'_>) -> Result<Identified, NarxError> {
    let Identification {
        spec,
        train,
        validation,
        output,
        config,
        partners,
        extra,
        mut progress,
    } = id;
    // A callback of this call's lifetime (the caller's is tied to the caller's runs).
    let mut forward = |p: &Progress| {
        if let Some(f) = progress.as_mut() {
            f(p);
        }
    };
    let scales = ChannelScales::from_runs(spec, train);
    let (scaled_train, scaled_validation) =
        (scales.scale_runs(train), scales.scale_runs(validation));
    let inner_config = IdentifyConfig {
        scaling: Scaling::None,
        ..config.clone()
    };
    let scaled_partners = partners.map(|p| {
        p.iter()
            .map(|(o, m)| (*o, scales.scale_model(spec, *o, m)))
            .collect()
    });
    let inner = Identification {
        spec,
        train: &scaled_train,
        validation: &scaled_validation,
        output,
        config: &inner_config,
        partners: scaled_partners,
        extra,
        progress: Some(&mut forward),
    };
    let scaled = inner.run()?;
    let s = scales.outputs()[output];
    let unscale_mse = |v: f64| v * s * s;
    let unscale = |m: FrontMember| {
        let model = scales.unscale_model(spec, output, &m.model);
        FrontMember {
            complexity: model.complexity(),
            one_step_mse: unscale_mse(m.one_step_mse),
            horizon_mse: unscale_mse(m.horizon_mse),
            validation_horizon_mse: m.validation_horizon_mse.map(unscale_mse),
            horizon_theil: m.horizon_theil,
            validation_horizon_theil: m.validation_horizon_theil,
            free_run_rms: m.free_run_rms * s,
            validation_free_run_rms: m.validation_free_run_rms.map(|v| v * s),
            model,
            origin: m.origin,
        }
    };
    let mut front: Vec<(bool, FrontMember)> = scaled
        .front
        .into_iter()
        .enumerate()
        .map(|(i, m)| (i == scaled.chosen, unscale(m)))
        .collect();
    let frols_path = scaled.frols_path.into_iter().map(unscale).collect();
    front.sort_by(|(_, a), (_, b)| {
        a.complexity
            .cmp(&b.complexity)
            .then(a.horizon_mse.total_cmp(&b.horizon_mse))
    });
    let chosen = front
        .iter()
        .position(|(c, _)| *c)
        .expect("the chosen member stays");
    Ok(Identified {
        output,
        front: front.into_iter().map(|(_, m)| m).collect(),
        chosen,
        partners: scaled
            .partners
            .iter()
            .map(|(o, m)| (*o, scales.unscale_model(spec, *o, m)))
            .collect(),
        generations: scaled.generations,
        timings: scaled.timings,
        divergence_bounds: DivergenceBounds::from_runs(spec, train)?,
        frols_path,
    })
}

/// The default solver of a [`HorizonFitness`]: [`HorizonSolver::default`]'s.
pub(crate) fn horizon_solver() -> LevenbergMarquardt {
    HorizonSolver::default().solver()
}

/// The default partners of output `output`: the [`linear_model`]s of the other outputs when
/// coupled, none when uncoupled.
fn default_partners(
    spec: &NarxSpec,
    train: &[NarxRun],
    output: usize,
) -> Result<Vec<(usize, Model)>, NarxError> {
    match spec.coupling() {
        Coupling::Uncoupled => Ok(Vec::new()),
        Coupling::Coupled => (0..spec.outputs().len())
            .filter(|&o| o != output)
            .map(|o| Ok((o, linear_model(spec, train, o)?)))
            .collect(),
    }
}

fn check_partners(
    spec: &NarxSpec,
    output: usize,
    partners: &[(usize, Model)],
) -> Result<(), NarxError> {
    let mismatch = |reason: String| Err(NarxError::ModelMismatch { reason });
    let n = spec.outputs().len();
    if output >= n {
        return mismatch(format!(
            "output {output} does not exist, the specification has {n}"
        ));
    }
    match spec.coupling() {
        Coupling::Uncoupled if !partners.is_empty() => {
            mismatch("an uncoupled model needs no partner models".into())
        }
        Coupling::Coupled => {
            let mut seen: Vec<usize> = partners.iter().map(|(o, _)| *o).collect();
            seen.sort_unstable();
            let want: Vec<usize> = (0..n).filter(|&o| o != output).collect();
            if seen != want {
                return mismatch(format!(
                    "a coupled model of output {output} needs one partner for each of the \
                     outputs {want:?}, got partners for {seen:?}"
                ));
            }
            Ok(())
        }
        Coupling::Uncoupled => Ok(()),
    }
}

/// A one-gene model over the first regressor (every specification has one): only to build
/// the objective once and learn whether the runs fit.
fn probe() -> Model {
    Model::new(vec![Tree::leaf(Symbol::Var(0))], 0.0, vec![0.0])
}

/// What every step of [`Identification::run`] reads: the problem, the settings, the
/// partners and the training regressors.
struct Setting<'s> {
    spec: &'s NarxSpec,
    train: &'s [NarxRun],
    output: usize,
    config: &'s IdentifyConfig,
    partners: &'s [(usize, Model)],
    regressors: &'s Regressors,
    train_weights: &'s Option<Vec<f64>>,
}

#[cfg(test)]
mod tests;
