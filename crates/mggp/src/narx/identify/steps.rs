//! The steps of [`Identification::run`](super::Identification::run), one function each: the
//! evolution, the scores of a member, the polish of the front, the FROLS candidate with its
//! path and hybrids, and the choice.

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use gp_core::Tree;
use rayon::prelude::*;

use super::choice::{SelectionRule, choose};
use super::config::{ConstantTuning, InitialModels, PoolScore, PoolSource};
use super::linear::linear_individuals;
use super::pool::{GenePoolCollector, PathScore, PoolingFitness, pool_models};
use super::scoring::Scoring;
use super::{FrontMember, Origin, Progress, ProgressFn, Setting, hybrid_model, probe};
use crate::engine::{Control, Dataset, Engine, GenerationStats, MggpResult};
use crate::model::Model;
use crate::narx::data::NarxRun;
use crate::narx::error::NarxError;
use crate::narx::fitness::{FitnessReport, HorizonFitness};
use crate::narx::frols::{FrolsConfig, fit_frols_output};
use crate::narx::metrics::mse;
use crate::narx::predict::{DivergenceBounds, StartSelection};

/// What the evolution leaves: the final front and what it cost.
pub(super) struct Evolved {
    pub(super) result: MggpResult,
    /// With [`IdentifyConfig::gene_pool`](super::IdentifyConfig::gene_pool): the genes of the
    /// fronts it names ([`GenePoolCollector`]); empty otherwise.
    pub(super) pool: GenePoolCollector,
    pub(super) time: Duration,
    /// Offspring that reused a parent's or sibling's evaluation.
    pub(super) reused: usize,
    /// The work of the evolution's fitness (scoring and LM refinement).
    pub(super) report: FitnessReport,
}

/// The horizon fitness of the evolution's objective on its starts, with the partners, before
/// its refinement settings: what the evolution scores by and the gene pool screens with.
fn evolution_fitness<'s>(s: &Setting<'s>) -> HorizonFitness<'s> {
    let config = s.config;
    HorizonFitness::new(
        s.spec,
        s.train,
        s.output,
        config.objective_on(
            s.spec,
            s.train,
            config.horizon.starts,
            s.train_weights.clone(),
        ),
    )
    .with_partners(s.partners.to_vec())
}

/// Step 1: MGGP with the horizon fitness, from the linear and the given initial individuals.
pub(super) fn evolve(
    s: &Setting<'_>,
    extra: Vec<Vec<Tree>>,
    mut progress: Option<ProgressFn<'_>>,
) -> Result<Evolved, NarxError> {
    let config = s.config;
    let checked = config.mggp.validate()?;
    let mut ps = s
        .spec
        .regressors(s.output)
        .primitive_set()
        .with_functions(&config.functions);
    if let Some(constants) = &config.constants {
        ps = ps.with_constants(constants.clone());
    }
    let columns = s.regressors.column_refs();
    let lm = config
        .solver
        .solver()
        .with_max_iterations(config.lm_iterations.max(1));
    let refine_limit = if config.lm_iterations == 0 {
        0
    } else {
        config.refine_per_generation
    };
    let fitness = evolution_fitness(s)
        .with_solver(lm)
        .with_filter(config.filter)
        .with_refine_limit(refine_limit)
        .with_constant_tuning(config.tune_constants == ConstantTuning::Always)
        .with_refine_order(config.refine_order)
        .with_cases(if config.mggp.lexicase > 0.0 {
            config.case_windows
        } else {
            0
        });
    // The horizon objective must be buildable at all (runs long enough for the lags and
    // the horizon): fail before the evolution, not with a front of infinities after it.
    fitness.objective(&probe())?;
    let generations = config.mggp.generations;
    let output = s.output;
    let t0 = Instant::now();
    let mut reused = 0;
    let mut observer = |st: &GenerationStats<'_>| {
        reused = st.total_counts.reused;
        if let Some(p) = progress.as_mut() {
            p(&Progress {
                output,
                generation: st.generation,
                generations,
                best_error: st.best_error,
                front_size: st.front.len(),
            });
        }
        ControlFlow::Continue(())
    };
    let mut seeds = match config.initial_models {
        InitialModels::Random => Vec::new(),
        InitialModels::Linear => linear_individuals(s.spec, s.output, config.mggp.max_genes)?,
    };
    seeds.extend(extra.into_iter().filter(|g| !g.is_empty()));
    let data = Dataset {
        columns: &columns,
        target: s.regressors.target(),
    };
    let mut pool = GenePoolCollector::default();
    let result = match config.gene_pool.as_ref().map(|p| p.source) {
        Some(PoolSource::Candidates) => {
            let pooling = PoolingFitness::new(&fitness);
            let result = crate::engine::run_seeded(
                &checked,
                &ps,
                data,
                &pooling,
                Control {
                    cancel: None,
                    observer: Some(&mut observer),
                },
                &seeds,
            )?;
            pool = pooling.into_collector();
            result
        }
        // `run_seeded`'s loop, one generation at a time, to see every generation's front.
        Some(PoolSource::EveryFront) => {
            let mut engine = Engine::with_seeds(&checked, &ps, data, &fitness, &seeds)?;
            let stopped_early = loop {
                let stop = engine.observe(|st| observer(st)).is_break();
                pool.add_front(&engine.front());
                if stop || engine.generation() == generations {
                    break engine.generation() < generations;
                }
                engine.step();
            };
            engine.into_result(stopped_early)
        }
        source => {
            let result = crate::engine::run_seeded(
                &checked,
                &ps,
                data,
                &fitness,
                Control {
                    cancel: None,
                    observer: Some(&mut observer),
                },
                &seeds,
            )?;
            if source == Some(PoolSource::FinalFront) {
                pool.add_front(&result.front);
            }
            result
        }
    };
    let time = t0.elapsed();
    Ok(Evolved {
        result,
        pool,
        time,
        reused,
        report: fitness.report(),
    })
}

/// Step 2's scores of one member: training and validation horizon MSE, P-step Theil and
/// free-run RMS, validation runs judged against the training range.
pub(super) struct Judge<'j> {
    setting: &'j Setting<'j>,
    columns: Vec<&'j [f64]>,
    validation: &'j [NarxRun],
    validate: Option<HorizonFitness<'j>>,
    scores: Scoring<'j>,
    bounds: &'j DivergenceBounds,
}

impl<'j> Judge<'j> {
    pub(super) fn new(
        s: &'j Setting<'j>,
        validation: &'j [NarxRun],
        bounds: &'j DivergenceBounds,
    ) -> Result<Judge<'j>, NarxError> {
        let config = s.config;
        let val_weights = config.run_weights(s.spec, s.train, validation, &[s.output], false)?;
        let validate = (!validation.is_empty()).then(|| {
            HorizonFitness::new(
                s.spec,
                validation,
                s.output,
                config.objective_on(s.spec, validation, StartSelection::All, val_weights),
            )
            .with_partners(s.partners.to_vec())
            .with_divergence_bounds(bounds.clone())
        });
        Ok(Judge {
            setting: s,
            columns: s.regressors.column_refs(),
            validation,
            validate,
            scores: Scoring {
                spec: s.spec,
                output: s.output,
                partners: s.partners,
                horizon: config.horizon.horizon,
                skip: config.free_run_skip,
            },
            bounds,
        })
    }

    /// `model` as a front member with the training `horizon_mse` the polish gave it.
    pub(super) fn member(&self, model: Model, horizon_mse: f64, origin: Origin) -> FrontMember {
        let train = self.setting.train;
        let validation = self.validation;
        let has_validation = !validation.is_empty();
        let one_step = model.predict(&self.columns);
        FrontMember {
            complexity: model.complexity(),
            one_step_mse: mse(self.setting.regressors.target(), &one_step),
            horizon_mse,
            validation_horizon_mse: self.validate.as_ref().map(|v| v.screen(&model)),
            horizon_theil: self.scores.p_step(train, None, &model),
            validation_horizon_theil: has_validation
                .then(|| self.scores.p_step(validation, Some(self.bounds), &model)),
            free_run_rms: self.scores.free_run(train, None, &model),
            validation_free_run_rms: has_validation
                .then(|| self.scores.free_run(validation, Some(self.bounds), &model)),
            model,
            origin,
        }
    }
}

/// Step 2: the `members` lowest-error members of the evolved front (ties to the simpler)
/// refined again on the polish objective, every member scored.
pub(super) fn polish_front(
    result: &MggpResult,
    polish: &HorizonFitness<'_>,
    judge: &Judge<'_>,
    members: usize,
) -> Vec<FrontMember> {
    let mut by_error: Vec<usize> = (0..result.front.len()).collect();
    by_error.sort_by(|&a, &b| {
        result.front[a]
            .error
            .total_cmp(&result.front[b].error)
            .then(a.cmp(&b))
    });
    let mut polish_this = vec![false; result.front.len()];
    for &i in by_error.iter().take(members) {
        polish_this[i] = true;
    }
    result
        .front
        .par_iter()
        .zip(&polish_this)
        .map(|(m, &go)| {
            let (horizon_mse, model) = if go {
                polish.score(&m.model, 0.0)
            } else {
                (polish.screen(&m.model), m.model.clone())
            };
            judge.member(model, horizon_mse, Origin::Evolved)
        })
        .collect()
}

/// Step 2b ([`IdentifyConfig::gene_pool`](super::IdentifyConfig::gene_pool)): the models of
/// the selection path over the evolved gene pool ([`pool_models`]), polished like the front,
/// join it (origin evolved) unless a member at most as complex is at least as accurate.
/// Returns how many joined.
pub(super) fn add_pool(
    s: &Setting<'_>,
    pool: &GenePoolCollector,
    polish: &HorizonFitness<'_>,
    judge: &Judge<'_>,
    front: &mut Vec<FrontMember>,
) -> usize {
    let Some(settings) = &s.config.gene_pool else {
        return 0;
    };
    let genes = pool.pool(settings.max_pool);
    let columns = s.regressors.column_refs();
    let config = s.config;
    // The evolution's objective, on its starts, without refinement.
    let screening = evolution_fitness(s);
    let score = |m: &Model| screening.screen(m);
    let max_genes = settings.max_genes_of(config);
    // The most accurate evolved member within the gene limit (ties: the simpler).
    let start: Vec<Tree> = front
        .iter()
        .filter(|m| m.origin == Origin::Evolved && m.model.genes().len() <= max_genes)
        .min_by(|a, b| {
            a.horizon_mse
                .total_cmp(&b.horizon_mse)
                .then(a.complexity.cmp(&b.complexity))
        })
        .map(|m| m.model.genes().to_vec())
        .unwrap_or_default();
    let path = match settings.score {
        PoolScore::Err => PathScore::Err,
        PoolScore::Objective => PathScore::Model(&score),
        PoolScore::Exchange => PathScore::Exchange(&start, settings.passes, &score),
    };
    let models = pool_models(
        &genes,
        &columns,
        s.regressors.target(),
        max_genes,
        settings.prefixes,
        path,
    );
    let scored: Vec<(f64, Model)> = models.par_iter().map(|m| polish.score(m, 0.0)).collect();
    let mut joined = 0;
    for (horizon_mse, model) in scored {
        let complexity = model.complexity();
        let dominated = front
            .iter()
            .any(|m| m.complexity <= complexity && m.horizon_mse <= horizon_mse);
        if horizon_mse.is_finite() && !dominated {
            front.push(judge.member(model, horizon_mse, Origin::Evolved));
            joined += 1;
        }
    }
    joined
}

/// Step 3: the classical identifier's model and its hybrids with the most accurate evolved
/// members, polished like the front, join it unless a member at most as complex is at least
/// as accurate. Returns the FROLS selection path, every prefix at its least-squares weights.
pub(super) fn add_frols(
    s: &Setting<'_>,
    frols: &FrolsConfig,
    polish: &HorizonFitness<'_>,
    judge: &Judge<'_>,
    front: &mut Vec<FrontMember>,
) -> Result<Vec<FrontMember>, NarxError> {
    let fitted = fit_frols_output(s.spec, s.train, s.output, &frols.validate()?)?;
    let path = fitted
        .path_models(s.spec, s.train)?
        .into_par_iter()
        .map(|m| {
            let horizon_mse = polish.screen(&m);
            judge.member(m, horizon_mse, Origin::Frols)
        })
        .collect();
    // Hybrids: the FROLS terms with the genes of the most accurate evolved members.
    let mut evolved: Vec<usize> = (0..front.len())
        .filter(|&i| front[i].horizon_mse.is_finite())
        .collect();
    evolved.sort_by(|&a, &b| {
        front[a]
            .horizon_mse
            .total_cmp(&front[b].horizon_mse)
            .then(a.cmp(&b))
    });
    let columns = s.regressors.column_refs();
    let mut starts = vec![(Origin::Frols, fitted.model().clone())];
    for &i in evolved.iter().take(s.config.frols_hybrids) {
        starts.push((
            Origin::Hybrid,
            hybrid_model(
                fitted.model(),
                &front[i].model,
                &columns,
                s.regressors.target(),
            ),
        ));
    }
    let scored: Vec<(Origin, (f64, Model))> = starts
        .par_iter()
        .map(|(origin, m)| (*origin, polish.score(m, 0.0)))
        .collect();
    for (origin, (horizon_mse, model)) in scored {
        let complexity = model.complexity();
        let dominated = front
            .iter()
            .any(|m| m.complexity <= complexity && m.horizon_mse <= horizon_mse);
        if horizon_mse.is_finite() && !dominated {
            front.push(judge.member(model, horizon_mse, origin));
        }
    }
    Ok(path)
}

/// Step 4: the front by increasing complexity (then error), and the member `rule` chooses;
/// an error when there is none or the chosen one diverges on the training runs.
pub(super) fn sort_and_choose(
    front: &mut [FrontMember],
    rule: SelectionRule,
) -> Result<usize, NarxError> {
    front.sort_by(|a, b| {
        a.complexity
            .cmp(&b.complexity)
            .then(a.horizon_mse.total_cmp(&b.horizon_mse))
    });
    if front.is_empty() {
        return Err(NarxError::NoData {
            reason: "the evolution produced no model".into(),
        });
    }
    let chosen = choose(front, rule);
    if !front[chosen].horizon_mse.is_finite() {
        return Err(NarxError::NoData {
            reason: format!(
                "every model of the front diverges on the training runs (objective {}); \
                 the data may need scaling, more samples than the lags and horizon, or \
                 another terminal set",
                front[chosen].horizon_mse
            ),
        });
    }
    Ok(chosen)
}
