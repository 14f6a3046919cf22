//! The text of `REPORT.md`: each study's section next to the paper's tables, the coupled
//! models and the accuracy targets, the fresh test inputs.

use std::fmt::Write as _;
use std::time::Duration;

use anyhow::Result;
use crane_model::DataSet;

use super::run::{CoupledFit, FreshEval, FrolsFit, OutputFit};
use super::*;
use crate::paper::{COLUMNS, PaperTables, mean_std};

/// Of the runs, how many the model predicts better than ARX (lower Theil), `k` steps ahead.
pub(super) fn wins(model: &[StepMetrics], arx: &[StepMetrics], output: Output, k: usize) -> usize {
    let (Some(model), Some(arx)) = (at(model, output, k), at(arx, output, k)) else {
        return 0;
    };
    model
        .per_run
        .iter()
        .zip(&arx.per_run)
        .filter(|(a, b)| a.theil < b.theil)
        .count()
}

/// The REPORT.md part on the fresh test inputs.
pub(super) fn fresh_section(
    fits: &[OutputFit],
    coupled: Option<&CoupledFit>,
    fresh: &FreshEval,
) -> Result<String> {
    let mut s = String::new();
    writeln!(s, "\n### Fresh test inputs\n")?;
    writeln!(
        s,
        "The same models (the chosen ones, whatever their origin, and the evolved-only choices), ARX and FROLS baselines on the test runs of {} more data sets of this plan \
         (data seeds `data seed + i·0x9E3779B97F4A7C15`, i = 1..{}): the paper's four test cases, each \
         set driven by its own input sequence, {} runs in all. The four test runs above share one \
         input, so that one realisation decides the tables; these show what a gap is worth. Mean \
         Theil coefficient over the runs, ratio = ARX / model, and in how many runs the model \
         beats ARX:\n",
        fresh.seeds.len(),
        fresh.seeds.len(),
        fresh.runs
    )?;
    write!(
        s,
        "| output | steps | ARX | chosen uncoupled | ratio | beats ARX | evolved only, uncoupled | ratio | beats ARX |"
    )?;
    if coupled.is_some() {
        write!(
            s,
            " chosen coupled | ratio | beats ARX | evolved only, coupled | ratio | beats ARX |"
        )?;
    }
    writeln!(
        s,
        " FROLS coupled | ratio | beats ARX | FROLS uncoupled | ratio | beats ARX |"
    )?;
    writeln!(
        s,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|{}---:|---:|---:|---:|---:|---:|",
        if coupled.is_some() {
            "---:|---:|---:|---:|---:|---:|"
        } else {
            ""
        }
    )?;
    let cell = |metrics: &[StepMetrics], arx: f64, output: Output, k: usize| {
        let v = mean_theil(metrics, output, k);
        format!(
            " {} | {:.2} | {} of {} |",
            fmt_num(v),
            arx / v,
            wins(metrics, &fresh.arx, output, k),
            fresh.runs
        )
    };
    for fit in fits {
        for k in STEPS {
            let o = fit.output;
            let arx = mean_theil(&fresh.arx, o, k);
            write!(s, "| {o} | {k} | {} |", fmt_num(arx))?;
            s.push_str(&cell(&fresh.mggp, arx, o, k));
            s.push_str(&cell(&fresh.evolved, arx, o, k));
            if coupled.is_some() {
                s.push_str(&cell(&fresh.coupled, arx, o, k));
                s.push_str(&cell(&fresh.coupled_evolved, arx, o, k));
            }
            s.push_str(&cell(&fresh.frols, arx, o, k));
            s.push_str(&cell(&fresh.frols_uncoupled, arx, o, k));
            s.push('\n');
        }
    }
    Ok(s)
}

/// The metrics of `output` at `steps` ahead, if evaluated.
pub(super) fn at(metrics: &[StepMetrics], output: Output, steps: usize) -> Option<&StepMetrics> {
    metrics
        .iter()
        .find(|m| m.output == output && m.steps == steps)
}

pub(super) fn mean_theil(metrics: &[StepMetrics], output: Output, steps: usize) -> f64 {
    at(metrics, output, steps).map_or(f64::NAN, |m| m.summary.mean.theil)
}

/// The accuracy targets of issue #7 on the simulation plan: `(setting, output, steps,
/// required ARX/MGGP ratio of the mean Theil)`.
pub(super) const TARGETS: [(&str, Output, usize, f64); 8] = [
    ("uncoupled", Output::Position, 10, 1.0),
    ("uncoupled", Output::Position, 20, 1.0),
    ("uncoupled", Output::Sway, 10, 4.0),
    ("uncoupled", Output::Sway, 20, 4.0),
    ("coupled", Output::Position, 10, 6.0),
    ("coupled", Output::Position, 20, 3.0),
    ("coupled", Output::Sway, 10, 30.0),
    ("coupled", Output::Sway, 20, 45.0),
];

/// What joins the final fronts besides the evolved members, for the settings line.
pub(super) fn candidates_phrase(c: &crane_predictor::IdentifyConfig) -> String {
    match &c.frols_candidate {
        None => "no FROLS candidate in the final fronts".into(),
        Some(f) => format!(
            "the polished degree-{} FROLS model and {} hybrid(s) of its terms with evolved \
             genes in the final fronts (`docs/METHOD.md` §3, items 5 and 6)",
            f.degree, c.frols_hybrids
        ),
    }
}

/// The evolution's settings beyond the paper's: parent selection, the coupled passes' budgets
/// and the settings that differ per output.
pub(super) fn evolution_phrase(c: &crane_predictor::IdentifyConfig) -> String {
    let parents = if c.mggp.lexicase > 0.0 {
        format!(
            "{} of the parents by ε-lexicase over {} window(s) of each training run",
            c.mggp.lexicase, c.case_windows
        )
    } else {
        "parents by crowded tournaments".into()
    };
    let outputs = outputs_phrase(&c.outputs);
    let outputs = if outputs.is_empty() {
        String::new()
    } else {
        format!("; per output, {outputs}")
    };
    format!(
        "{parents}; coupled passes: the partner pass {} and the repeated pass {} of the \
         generations{outputs}",
        c.partner_budget, c.repeat_budget
    )
}

/// The per-output settings of uncoupled fits, when the settings give their own
/// (`IdentifySettings::uncoupled_outputs`).
fn uncoupled_phrase(settings: &crane_predictor::IdentifySettings) -> String {
    if settings.uncoupled_outputs.is_empty() {
        return String::new();
    }
    let outputs = outputs_phrase(&settings.uncoupled_outputs);
    if outputs.is_empty() {
        "; uncoupled fits: no per-output settings".into()
    } else {
        format!("; uncoupled fits, per output, {outputs}")
    }
}

/// The per-output settings that differ from the shared ones, output by output (empty when
/// none does).
pub(super) fn outputs_phrase(outputs: &[crane_predictor::OutputSettings]) -> String {
    crane_predictor::Output::ALL
        .iter()
        .zip(outputs)
        .filter(|(_, o)| **o != crane_predictor::OutputSettings::default())
        .map(|(name, o)| {
            let mut parts = Vec::new();
            if let Some(order) = o.refine_order {
                parts.push(format!("refine order {order:?}"));
            }
            if let Some(share) = o.lag_expansion {
                parts.push(format!("lag expansion {share}"));
            }
            if let Some(l) = o.local_search {
                parts.push(format!(
                    "local search on every constant ({} iterations on at most {} rows)",
                    l.iterations, l.max_rows
                ));
            }
            if let Some(tuning) = o.tune_constants {
                parts.push(format!("constants tuned by LM: {tuning:?}"));
            }
            format!("{name}: {}", parts.join(", "))
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The REPORT.md part on the coupled models and, for the simulation, the accuracy targets.
pub(super) fn coupled_section(
    study: Study,
    fits: &[OutputFit],
    frols: &FrolsFit,
    c: &CoupledFit,
    fresh: &FreshEval,
) -> Result<String> {
    let mut s = String::new();
    writeln!(s, "\n### Beyond the paper: coupled models\n")?;
    writeln!(
        s,
        "Both models see the lags of both outputs (`u(k-{}..)`, `x` and `alpha` lags {:?}) and are \
         iterated jointly, each feeding its prediction back into the other. Position is \
         identified first with the linear least-squares sway model as its partner, only to \
         serve as sway's partner; then sway, scored with that position model; then position \
         again, scored with sway's evolved choice (the chosen sway model unless the FROLS \
         model or a hybrid is chosen: their 30-odd genes make that evolution about 50 % slower); \
         then both chosen models are refined jointly on the horizon objective. Same budget and seed as above; at most {} genes per evolved \
         model (the FROLS candidate and its hybrids have more).\n",
        c.settings
            .terminals
            .input_lags
            .first()
            .copied()
            .unwrap_or(0),
        c.settings.terminals.output_lags,
        c.settings.identify.mggp.max_genes
    )?;
    for ((id, m), e) in [&c.pair.position, &c.pair.sway]
        .iter()
        .zip(&c.pair.models)
        .zip(&c.pair.evolved)
    {
        let tm = &id.timings;
        writeln!(
            s,
            "**{}** — chosen: {}, {} genes, complexity {} (evolution {:.1} s, polish {:.1} s, LM thread time \
             {:.1} s, screening thread time {:.1} s, {} scored, {} reused, {} refined):\n\n```text\n{}\n```\n",
            id.output,
            origin_name(id.chosen().origin),
            m.genes().len(),
            m.complexity(),
            tm.evolution.as_secs_f64(),
            tm.polish.as_secs_f64(),
            tm.lm_thread_time.as_secs_f64(),
            tm.horizon_thread_time.as_secs_f64(),
            tm.candidates,
            tm.reused,
            tm.refined,
            export::text(m)
        )?;
        if id.chosen().origin != Origin::Evolved {
            writeln!(
                s,
                "Evolved only (the evolved choice, jointly polished with the other output's): \
                 {} genes, complexity {}:\n\n```text\n{}\n```\n",
                e.genes().len(),
                e.complexity(),
                export::text(e)
            )?;
        }
    }
    writeln!(
        s,
        "Joint refinement: {:.1} s.\n",
        c.pair.joint_polish.as_secs_f64()
    )?;
    writeln!(
        s,
        "The models compared (\"evolved only\" is what the same pipeline gives with the FROLS \
         candidate and hybrids off: each output's evolved choice, and for the coupled pair the \
         two evolved choices polished jointly; it is the chosen model when that is evolved):\n\n\
         | output | model | origin | genes | complexity |\n|---|---|---|---:|---:|"
    )?;
    for (slot, fit) in fits.iter().enumerate() {
        let id = [&c.pair.position, &c.pair.sway][slot];
        let rows: [(&str, String, &CraneModel); 4] = [
            (
                "chosen, uncoupled",
                origin_name(fit.identified.chosen().origin),
                &fit.identified.chosen().model,
            ),
            (
                "evolved only, uncoupled",
                origin_name(Origin::Evolved),
                &fit.evolved().model,
            ),
            (
                "chosen, coupled",
                origin_name(id.chosen().origin),
                &c.pair.models[slot],
            ),
            (
                "evolved only, coupled",
                origin_name(Origin::Evolved),
                &c.pair.evolved[slot],
            ),
        ];
        model_rows(&mut s, fit.output, rows, frols, slot)?;
    }
    writeln!(
        s,
        "\nMean Theil coefficient over the test runs (ratio = ARX / model; higher is better):\n\n\
         | output | steps | ARX | chosen uncoupled | ratio | evolved only, uncoupled | ratio | chosen coupled | ratio | evolved only, coupled | ratio | FROLS coupled | ratio |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    for fit in fits {
        for k in STEPS {
            let o = fit.output;
            let arx = mean_theil(&fit.arx_metrics, o, k);
            write!(s, "| {o} | {k} | {} |", fmt_num(arx))?;
            for metrics in [
                &fit.mggp_metrics,
                &fit.evolved_metrics,
                &c.metrics,
                &c.evolved_metrics,
                &frols.metrics,
            ] {
                let v = mean_theil(metrics, o, k);
                write!(s, " {} | {:.2} |", fmt_num(v), arx / v)?;
            }
            writeln!(s)?;
        }
    }
    if study == Study::Sim {
        writeln!(
            s,
            "\n**Accuracy targets** (issue #7; ratio = ARX / model of the mean Theil; the FROLS \
             columns are the degree-3 coupled polynomial NARX above, the classical baseline the \
             targets were set against, measured here on the same runs; \"measured\" is the chosen \
             model's, whatever its origin, \"evolved only\" the evolution's alone):\n\n\
             | setting | output | steps | required ratio | measured ratio (chosen) | met | on fresh inputs | evolved-only ratio | evolved only on fresh inputs | FROLS ratio | FROLS on fresh inputs |\n|---|---|---:|---:|---:|---|---:|---:|---:|---:|---:|"
        )?;
        for (setting, output, k, need) in TARGETS {
            let Some(fit) = fits.iter().find(|f| f.output == output) else {
                continue;
            };
            let arx = mean_theil(&fit.arx_metrics, output, k);
            let ours = if setting == "coupled" {
                mean_theil(&c.metrics, output, k)
            } else {
                mean_theil(&fit.mggp_metrics, output, k)
            };
            let ratio = arx / ours;
            let fresh_ratio = mean_theil(&fresh.arx, output, k)
                / if setting == "coupled" {
                    mean_theil(&fresh.coupled, output, k)
                } else {
                    mean_theil(&fresh.mggp, output, k)
                };
            let (evolved, evolved_fresh) = if setting == "coupled" {
                (&c.evolved_metrics, &fresh.coupled_evolved)
            } else {
                (&fit.evolved_metrics, &fresh.evolved)
            };
            let evolved_ratio = arx / mean_theil(evolved, output, k);
            let evolved_fresh =
                mean_theil(&fresh.arx, output, k) / mean_theil(evolved_fresh, output, k);
            let frols_ratio = arx / mean_theil(&frols.metrics, output, k);
            let frols_fresh =
                mean_theil(&fresh.arx, output, k) / mean_theil(&fresh.frols, output, k);
            writeln!(
                s,
                "| {setting} | {output} | {k} | ≥ {need} | {ratio:.2} | {} | {fresh_ratio:.2} | \
                 {evolved_ratio:.2} | {evolved_fresh:.2} | {frols_ratio:.2} | {frols_fresh:.2} |",
                if ratio >= need { "yes" } else { "no" }
            )?;
        }
    }
    Ok(s)
}

/// How the REPORT names a model's origin: `evolved`, `FROLS` or `FROLS hybrid`.
/// Rows of a models table for output `output`: `rows`, then both FROLS baselines' models
/// of this output (`slot`).
fn model_rows<'m>(
    s: &mut String,
    output: impl std::fmt::Display,
    rows: impl IntoIterator<Item = (&'m str, String, &'m CraneModel)>,
    frols: &'m FrolsFit,
    slot: usize,
) -> std::fmt::Result {
    let baselines = std::iter::once(("FROLS coupled", &frols.models[slot])).chain(
        frols
            .uncoupled
            .as_ref()
            .map(|u| ("FROLS uncoupled", &u.models[slot])),
    );
    let baselines = baselines.map(|(what, m)| (what, origin_name(Origin::Frols), m));
    for (what, origin, m) in rows.into_iter().chain(baselines) {
        writeln!(
            s,
            "| {output} | {what} | {origin} | {} | {} |",
            m.genes().len(),
            m.complexity()
        )?;
    }
    Ok(())
}

pub(super) fn origin_name(origin: Origin) -> String {
    match origin {
        Origin::Evolved => "evolved".into(),
        Origin::Frols => "FROLS".into(),
        Origin::Hybrid => "FROLS hybrid".into(),
    }
}

pub(super) fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e4).contains(&a) {
        format!("{v:.4e}")
    } else {
        format!("{v:.4}")
    }
}

pub(super) fn metric(m: &crane_predictor::Metrics, name: &str) -> f64 {
    if name == "theil" {
        m.theil
    } else {
        m.r_squared
    }
}

/// The REPORT.md section of one study.
pub(super) fn section(
    study: Study,
    paper: &PaperTables,
    settings: &IdentifySettings,
    data: &DataSet,
    (fits, frols): (&[OutputFit], &FrolsFit),
    timings: &[(String, Duration)],
    opts: &Reproduce,
) -> Result<String> {
    let mut s = String::new();
    let p = paper.study(study.key());
    let (t_weights, t_arx, t_stats) = study.tables();
    writeln!(s, "\n## {}\n", study.title())?;
    writeln!(
        s,
        "Data set `{}`: {} training and {} test runs of {} samples (ts = {} s), saved in `{}/data/`. \
         Test cases (l, m): {}.\n",
        data.name,
        data.train().count(),
        data.test().count(),
        data.train().next().map_or(0, |r| r.x.len()),
        data.train().next().map_or(f64::NAN, |r| r.ts),
        study.key(),
        data.test()
            .map(|r| format!("({} m, {} kg)", r.l, r.m))
            .collect::<Vec<_>>()
            .join(", ")
    )?;
    let t = &settings.terminals;
    writeln!(
        s,
        "Settings: population {}, {} generations, max {} genes, tournament {}, high-level \
         crossover {}, mutation {}, horizon P = {}, input lags {:?}, output lags {:?}, \
         {:?}, LM iterations {} during evolution (for at most {} candidates per generation, \
         filter: {}) and {} in the final polish, Jacobian {:?}, run weighting {:?}, choice \
         rule {:?} (`docs/METHOD.md` §3), {}, {}, seed {}.\n",
        settings.identify.mggp.population_size,
        settings.identify.mggp.generations,
        settings.identify.mggp.max_genes,
        settings.identify.mggp.tournament_size,
        settings.identify.mggp.high_level_crossover,
        settings.identify.mggp.mutation,
        settings.horizon(),
        t.input_lags,
        t.output_lags,
        t.coupling,
        settings.identify.lm_iterations,
        settings.identify.refine_per_generation,
        settings.identify.filter,
        settings.identify.polish_iterations,
        settings.identify.horizon.jacobian,
        settings.identify.run_weighting,
        settings.identify.selection,
        candidates_phrase(&settings.identify),
        evolution_phrase(&settings.identify) + &uncoupled_phrase(settings),
        opts.seed
    )?;

    writeln!(s, "### Time per stage\n\n| stage | seconds |\n|---|---:|")?;
    for (name, d) in timings {
        writeln!(s, "| {name} | {:.2} |", d.as_secs_f64())?;
    }
    writeln!(
        s,
        "\nWhere the time of each MGGP fit went (wall seconds; the fitness phase holds the \
         horizon-objective scoring and the LM refinements, whose thread times are summed over \
         the worker threads):\n\n\
         | output | evolution | one-step (genes + LS) | fitness | ↳ scoring thread time | ↳ LM thread time | selection | variation | polish | scored | reused | refined |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )?;
    for fit in fits {
        let tm = &fit.identified.timings;
        let p = &tm.phases;
        writeln!(
            s,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} |",
            fit.output,
            tm.evolution.as_secs_f64(),
            p.one_step.as_secs_f64(),
            p.fitness.as_secs_f64(),
            tm.horizon_thread_time.as_secs_f64(),
            tm.lm_thread_time.as_secs_f64(),
            p.selection.as_secs_f64(),
            p.variation.as_secs_f64(),
            tm.polish.as_secs_f64(),
            tm.candidates,
            tm.reused,
            tm.refined
        )?;
    }
    writeln!(s)?;

    let eq_numbers = match study {
        Study::Sim => (15, 16),
        Study::Stand => (17, 18),
    };
    writeln!(
        s,
        "\n### Chosen equations (paper: eqs. {} and {}) and weights (Table {t_weights})\n",
        eq_numbers.0, eq_numbers.1
    )?;
    for fit in fits {
        let chosen = fit.identified.chosen();
        let (paper_eq, paper_w) = match fit.output {
            Output::Position => (&p.equations.x, &p.mggp_weights.x),
            Output::Sway => (&p.equations.alpha, &p.mggp_weights.alpha),
        };
        writeln!(
            s,
            "**{}** — chosen: {}, {} genes, complexity {}, training one-step MSE {}, training \
             horizon MSE {}.\n",
            fit.output,
            origin_name(chosen.origin),
            chosen.model.genes().len(),
            chosen.complexity,
            fmt_num(chosen.one_step_mse),
            fmt_num(chosen.horizon_mse)
        )?;
        writeln!(s, "```text\n{}\n```\n", export::text(&chosen.model))?;
        writeln!(
            s,
            "```latex\n{}\n```\n",
            export::latex(&chosen.model, WeightStyle::Symbolic)
        )?;
        writeln!(s, "| weight | ours | paper |\n|---|---:|---:|")?;
        writeln!(s, "| θ0 (bias) | {} | — |", fmt_num(chosen.model.bias()))?;
        let n = chosen.model.weights().len().max(paper_w.len());
        for i in 0..n {
            let ours = chosen
                .model
                .weights()
                .get(i)
                .map_or("—".into(), |w| fmt_num(*w));
            let theirs = paper_w.get(i).map_or("—".into(), |w| fmt_num(*w));
            writeln!(s, "| θ{} | {ours} | {theirs} |", i + 1)?;
        }
        writeln!(
            s,
            "\nThe paper's equation: `{paper_eq}`. The structures differ (each run of GP finds its own), so the weights are listed side by side, not differenced.\n"
        )?;
        if fit.evolved != fit.identified.chosen {
            let e = fit.evolved();
            writeln!(
                s,
                "Evolved only (the choice among the evolved members, what the pipeline gives \
                 with the FROLS candidate and hybrids off): {} genes, complexity {}, training \
                 one-step MSE {}, training horizon MSE {}.\n\n```text\n{}\n```\n",
                e.model.genes().len(),
                e.complexity,
                fmt_num(e.one_step_mse),
                fmt_num(e.horizon_mse),
                export::text(&e.model)
            )?;
        }
        front_table(
            &mut s,
            &fit.identified.front,
            fit.identified.chosen,
            fit.evolved,
        )?;
    }

    writeln!(s, "\n### ARX coefficients (Table {t_arx})\n")?;
    writeln!(
        s,
        "| output | coefficient | ours | paper | difference |\n|---|---|---:|---:|---:|"
    )?;
    for fit in fits {
        let pa = match fit.output {
            Output::Position => &p.arx.x,
            Output::Sway => &p.arx.alpha,
        };
        // Genes are single terminals in order: input lags, then output lags.
        let theirs = [pa.b1, pa.b2, pa.a1, pa.a2];
        let names = ["b1", "b2", "a1", "a2"];
        let weights = fit.arx.weights();
        for (i, name) in names.iter().enumerate() {
            let ours = weights.get(i).copied().unwrap_or(f64::NAN);
            writeln!(
                s,
                "| {} | {name} | {} | {} | {} |",
                fit.output,
                fmt_num(ours),
                fmt_num(theirs[i]),
                fmt_num(ours - theirs[i])
            )?;
        }
        if fit.arx.bias() != 0.0 {
            writeln!(
                s,
                "| {} | bias | {} | — | — |",
                fit.output,
                fmt_num(fit.arx.bias())
            )?;
        }
    }
    writeln!(
        s,
        "\nOur ARX terms: {}.\n",
        fits.iter()
            .map(|f| format!("`{}`", export::text(&f.arx)))
            .collect::<Vec<_>>()
            .join("; ")
    )?;

    writeln!(
        s,
        "\n### Prediction statistics on the test runs (Table {t_stats})\n"
    )?;
    writeln!(
        s,
        "Each cell: ours / paper (Δ = ours − paper). The FROLS columns are ours only (the \
         paper has no such baseline): a degree-3 polynomial NARX model of each output over the \
         coupled regressors of these settings (`u`, `x` and `alpha` lags and the run \
         constants), its terms chosen by forward orthogonal regression with the error \
         reduction ratio and AIC over a path of at most {} terms ({} and {} kept, fitted in \
         {:.2} s on the training runs), least-squares weights, both outputs iterated jointly \
         (`mggp::narx::frols`). The paper's MGGP numbers stand beside the chosen model's, \
         whatever its origin; the *evolved* columns are the evolved-only choice (ours only: \
         what the same pipeline gives with the FROLS candidate and hybrids off, the chosen \
         model itself when that is evolved). The *FROLS uncoupled* columns are the same \
         identifier over the settings' own regressors, each output's lags alone (the \
         uncoupled MGGP models' regressors{}).\n",
        frols.config.max_terms,
        frols.terms[0],
        frols.terms[1],
        frols.fit_time.as_secs_f64(),
        frols.uncoupled.as_ref().map_or(String::new(), |u| format!(
            "; {} and {} terms kept, {:.2} s",
            u.terms[0],
            u.terms[1],
            u.fit_time.as_secs_f64()
        ))
    )?;
    writeln!(
        s,
        "| output | model | origin | genes | complexity |\n|---|---|---|---:|---:|"
    )?;
    for (slot, fit) in fits.iter().enumerate() {
        let chosen = fit.identified.chosen();
        let rows: [(&str, String, &CraneModel); 2] = [
            ("chosen", origin_name(chosen.origin), &chosen.model),
            (
                "evolved only",
                origin_name(Origin::Evolved),
                &fit.evolved().model,
            ),
        ];
        model_rows(&mut s, fit.output, rows, frols, slot)?;
    }
    writeln!(s)?;
    for fit in fits {
        let stats = match fit.output {
            Output::Position => &p.statistics.x,
            Output::Sway => &p.statistics.alpha,
        };
        let chosen_name = origin_name(fit.identified.chosen().origin);
        for (metric_name, paper_cols) in [("theil", &stats.nmse), ("R²", &stats.r2)] {
            writeln!(
                s,
                "**{} — {}**\n\n| case | chosen ({chosen_name}) 10 / paper MGGP | ARX 10 | chosen ({chosen_name}) 20 / paper MGGP | ARX 20 | evolved 10 | evolved 20 | FROLS 10 | FROLS 20 | FROLS uncoupled 10 | FROLS uncoupled 20 |\n|---|---|---|---|---|---|---|---|---|---|---|",
                fit.output,
                if metric_name == "theil" {
                    "Theil (the paper's NMSE)"
                } else {
                    "R²"
                }
            )?;
            let ours_col = |col: &str| -> &StepMetrics {
                let (metrics, k) = match col {
                    "mggp_10" => (&fit.mggp_metrics, 10),
                    "arx_10" => (&fit.arx_metrics, 10),
                    "mggp_20" => (&fit.mggp_metrics, 20),
                    _ => (&fit.arx_metrics, 20),
                };
                metrics
                    .iter()
                    .find(|m| m.steps == k)
                    .expect("both steps evaluated")
            };
            let frols_col =
                |k: usize| at(&frols.metrics, fit.output, k).expect("both steps evaluated");
            // Without an uncoupled baseline its columns read NaN.
            let unc_metrics: &[StepMetrics] = frols.uncoupled.as_ref().map_or(&[], |u| &u.metrics);
            let unc_col = |k: usize| at(unc_metrics, fit.output, k);
            let evolved_col =
                |k: usize| at(&fit.evolved_metrics, fit.output, k).expect("both steps evaluated");
            let mut evolved_all: Vec<Vec<f64>> = vec![Vec::new(); STEPS.len()];
            let ncases = data.test().count();
            let mut ours_all: Vec<Vec<f64>> = vec![Vec::new(); COLUMNS.len()];
            let mut frols_all: Vec<Vec<f64>> = vec![Vec::new(); STEPS.len()];
            let mut unc_all: Vec<Vec<f64>> = vec![Vec::new(); STEPS.len()];
            for (i, run) in data.test().enumerate() {
                let mut row = format!("| l = {} m, m = {} kg |", run.l, run.m);
                for (c, col) in COLUMNS.iter().enumerate() {
                    let ours = metric(&ours_col(col).per_run[i], metric_name);
                    ours_all[c].push(ours);
                    let theirs = paper_cols[*col].get(i).copied().unwrap_or(f64::NAN);
                    write!(
                        row,
                        " {} / {} (Δ {}) |",
                        fmt_num(ours),
                        fmt_num(theirs),
                        fmt_num(ours - theirs)
                    )?;
                }
                for (c, &k) in STEPS.iter().enumerate() {
                    let v = metric(&evolved_col(k).per_run[i], metric_name);
                    evolved_all[c].push(v);
                    write!(row, " {} |", fmt_num(v))?;
                }
                for (c, &k) in STEPS.iter().enumerate() {
                    let v = metric(&frols_col(k).per_run[i], metric_name);
                    frols_all[c].push(v);
                    write!(row, " {} |", fmt_num(v))?;
                }
                for (c, &k) in STEPS.iter().enumerate() {
                    let v = unc_col(k).map_or(f64::NAN, |m| metric(&m.per_run[i], metric_name));
                    unc_all[c].push(v);
                    write!(row, " {} |", fmt_num(v))?;
                }
                writeln!(s, "{row}")?;
            }
            let mut row = String::from("| mean ± std |");
            for (c, col) in COLUMNS.iter().enumerate() {
                let (m, sd) = mean_std(&ours_all[c]);
                let (pm, psd) = mean_std(&paper_cols[*col][..ncases.min(paper_cols[*col].len())]);
                write!(
                    row,
                    " {} ± {} / {} ± {} |",
                    fmt_num(m),
                    fmt_num(sd),
                    fmt_num(pm),
                    fmt_num(psd)
                )?;
            }
            for v in evolved_all.iter().chain(&frols_all).chain(&unc_all) {
                let (m, sd) = mean_std(v);
                write!(row, " {} ± {} |", fmt_num(m), fmt_num(sd))?;
            }
            writeln!(s, "{row}\n")?;
        }
        // The ratio the paper's headline rests on: how much better than ARX.
        let ratio = |k: usize| {
            let ours = fit
                .mggp_metrics
                .iter()
                .find(|m| m.steps == k)
                .map(|m| m.summary.mean.theil);
            let arx = fit
                .arx_metrics
                .iter()
                .find(|m| m.steps == k)
                .map(|m| m.summary.mean.theil);
            match (ours, arx) {
                (Some(o), Some(a)) if o > 0.0 => a / o,
                _ => f64::NAN,
            }
        };
        let paper_ratio = |k: &str| {
            let (m, _) = mean_std(&stats.nmse[&format!("mggp_{k}")]);
            let (a, _) = mean_std(&stats.nmse[&format!("arx_{k}")]);
            a / m
        };
        writeln!(
            s,
            "ARX / chosen ({chosen_name}) mean Theil ratio for {}: {:.2} (10 steps), {:.2} (20 steps); paper's ARX / MGGP {:.2}, {:.2}.\n",
            fit.output,
            ratio(10),
            ratio(20),
            paper_ratio("10"),
            paper_ratio("20")
        )?;
        // ARX's mean Theil over each baseline's, at both horizons.
        let mut baselines: Vec<(&str, &[StepMetrics])> = vec![
            ("evolved-only", &fit.evolved_metrics),
            ("FROLS", &frols.metrics),
        ];
        if let Some(u) = &frols.uncoupled {
            baselines.push(("FROLS uncoupled", &u.metrics));
        }
        for (name, metrics) in baselines {
            let r = |k: usize| {
                mean_theil(&fit.arx_metrics, fit.output, k) / mean_theil(metrics, fit.output, k)
            };
            writeln!(
                s,
                "ARX / {name} mean Theil ratio for {}: {:.2} (10 steps), {:.2} (20 steps).\n",
                fit.output,
                r(10),
                r(20)
            )?;
        }
    }
    writeln!(
        s,
        "### Figures\n\nIn `{0}/figures/`: `figNN_chosen_{2}_*` and `figNN_arx_*` are the paper's \
         Figures {1} (10- and 20-step-ahead predictions against the measured position and sway \
         of each test case; `extra_*` are the cases the paper shows for MGGP only), the file \
         name and title saying which model each output's panel shows (the chosen model's \
         origin: `evolved`, `frols` or `hybrid`); {3}`front_x`, `front_alpha` the final fronts \
         (the chosen model circled), each with FROLS's selection path on the same axes: every \
         prefix of the FROLS candidate's path (1 to {4} terms) at its **least-squares \
         weights, not polished** (polishing each would cost as much as polishing the front \
         again), scored on the same training objective, beside the polished FROLS candidate \
         and hybrids where they are in the front. Each as SVG and PNG.\n",
        study.key(),
        match study {
            Study::Sim => "5–10",
            Study::Stand => "13–18",
        },
        fits.iter()
            .map(|f| format!("{}-{}", f.output.symbol(), f.identified.chosen().origin))
            .collect::<Vec<_>>()
            .join("_"),
        if fits.iter().all(|f| f.evolved == f.identified.chosen) {
            String::new()
        } else {
            "`figNN_evolved_*` the same figures of the evolved-only choices; ".into()
        },
        settings
            .identify
            .frols_candidate
            .as_ref()
            .map_or(0, |f| f.max_terms)
    )?;
    Ok(s)
}

pub(super) fn front_table(
    s: &mut String,
    front: &[FrontMember],
    chosen: usize,
    evolved: usize,
) -> Result<()> {
    writeln!(
        s,
        "<details><summary>Final Pareto front ({} models)</summary>\n",
        front.len()
    )?;
    writeln!(
        s,
        "| complexity | origin | genes | one-step MSE | horizon MSE | P-step Theil | equation |\n|---:|---|---:|---:|---:|---:|---|"
    )?;
    for (i, m) in front.iter().enumerate() {
        let mark = match (i == chosen, i == evolved) {
            (true, _) => " (chosen)",
            (false, true) => " (evolved-only choice)",
            _ => "",
        };
        writeln!(
            s,
            "| {}{mark} | {} | {} | {} | {} | {} | `{}` |",
            m.complexity,
            origin_name(m.origin),
            m.model.genes().len(),
            fmt_num(m.one_step_mse),
            fmt_num(m.horizon_mse),
            fmt_num(m.horizon_theil),
            export::text(&m.model).replace('|', "\\|")
        )?;
    }
    writeln!(s, "\n</details>\n")?;
    Ok(())
}
