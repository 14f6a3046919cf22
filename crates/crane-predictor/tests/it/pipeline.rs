//! End-to-end identification on a small simulated plan (fast settings).

use crane_model::Run;
use crane_model::paper::SimulationPlan;
use crane_predictor::run_constants;
use crane_predictor::{History, Output, RealtimePredictor, TerminalConfig};
use crane_predictor::{IdentifySettings, Origin, SelectionRule};
use mggp::narx::{ArxOrders, StartSelection};

fn plan() -> (Vec<Run>, Vec<Run>) {
    let set = SimulationPlan {
        samples: 250,
        ..SimulationPlan::default()
    }
    .generate(3)
    .unwrap();
    (
        set.train().cloned().collect(),
        set.test().cloned().collect(),
    )
}

fn fast() -> IdentifySettings {
    let mut s = IdentifySettings::simulation();
    s.identify.mggp.population_size = 20;
    s.identify.mggp.generations = 3;
    s.identify.mggp.seed = 11;
    s.identify.horizon.horizon = 5;
    s.identify.horizon.starts = StartSelection::Subsample {
        segment_len: 20,
        fraction: 0.3,
        seed: 1,
    };
    s.identify.lm_iterations = 5;
    s.identify.polish_iterations = 10;
    s
}

#[test]
fn identify_is_deterministic_at_any_thread_count_and_picks_by_the_rule() {
    let (train, _) = plan();
    let mut settings = fast();
    settings.identify.selection = SelectionRule::LowestValidationError;
    let run_with = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                crane_predictor::identify(&train[..4], &train[4..6], Output::Sway, &settings, None)
                    .unwrap()
            })
    };
    let a = run_with(1);
    let b = run_with(2);
    assert!(!a.front.is_empty());
    assert_eq!(a.front.len(), b.front.len());
    for (x, y) in a.front.iter().zip(&b.front) {
        assert_eq!(x.horizon_mse.to_bits(), y.horizon_mse.to_bits());
        assert_eq!(x.model.genes(), y.model.genes());
        assert_eq!(x.model.weights(), y.model.weights());
    }
    assert_eq!(a.chosen, b.chosen);
    // The evolved-only choice is an evolved member, the chosen one itself when that is
    // evolved.
    let rule = settings.identify.selection;
    let evolved = a.evolved_index(rule);
    assert_eq!(a.front[evolved].origin, Origin::Evolved);
    assert_eq!(evolved == a.chosen, a.chosen().origin == Origin::Evolved);
    assert_eq!(
        a.evolved_choice(rule).model.genes(),
        a.front[evolved].model.genes()
    );
    let mut all_evolved = a.clone();
    all_evolved.front.retain(|m| m.origin == Origin::Evolved);
    all_evolved.chosen = crane_predictor::choose(&all_evolved.front, rule);
    assert_eq!(all_evolved.evolved_index(rule), all_evolved.chosen);
    // The FROLS candidate's path: one member per prefix at least-squares weights, the
    // FROLS's own terms, each scored like the front.
    let frols = settings.identify.frols_candidate.as_ref().unwrap();
    assert!(!a.frols_path.is_empty() && a.frols_path.len() <= frols.max_terms);
    for (k, m) in a.frols_path.iter().enumerate() {
        assert_eq!(m.origin, Origin::Frols);
        let terms = m.model.genes().len() + usize::from(m.model.bias() != 0.0);
        assert!(terms == k + 1 || terms == k, "prefix {k}: {terms} terms");
        assert_eq!(m.complexity, m.model.complexity());
    }
    for (x, y) in a.frols_path.iter().zip(&b.frols_path) {
        assert_eq!(x.horizon_mse.to_bits(), y.horizon_mse.to_bits());
    }
    // Sorted by complexity; the chosen one has the lowest validation error.
    assert!(
        a.front
            .windows(2)
            .all(|w| w[0].complexity <= w[1].complexity)
    );
    let best = a
        .front
        .iter()
        .map(|m| m.validation_horizon_mse.unwrap())
        .fold(f64::INFINITY, f64::min);
    assert_eq!(
        a.chosen().validation_horizon_mse.unwrap().to_bits(),
        best.to_bits()
    );
    assert!(a.chosen().horizon_mse.is_finite() && a.chosen().one_step_mse.is_finite());
    assert_eq!(a.generations, 3);
    // Every new individual was scored or reused an identical one's evaluation.
    assert_eq!(a.timings.candidates + a.timings.reused, 20 * 4);
    assert!(a.timings.refined <= settings.identify.refine_per_generation * 4);
    // The knee rule returns a member of the front too.
    assert!(crane_predictor::choose(&a.front, SelectionRule::Knee) < a.front.len());
    // The parsimonious rules: the simplest member within the tolerance of the lowest
    // validation error, the P-step Theil coefficient or the horizon MSE.
    type Key = fn(&crane_predictor::FrontMember) -> f64;
    let theil: Key = |m| m.validation_horizon_theil.unwrap();
    let mse: Key = |m| m.validation_horizon_mse.unwrap();
    for (rule, key, tolerance) in [
        (
            SelectionRule::Parsimonious,
            theil,
            crane_predictor::PARSIMONY_TOLERANCE,
        ),
        (
            SelectionRule::ParsimoniousHorizonMse,
            mse,
            crane_predictor::HORIZON_MSE_PARSIMONY_TOLERANCE,
        ),
    ] {
        let p = crane_predictor::choose(&a.front, rule);
        let best = a.front.iter().map(key).fold(f64::INFINITY, f64::min);
        assert!(best.is_finite(), "{rule:?}");
        assert!(key(&a.front[p]) <= best * (1.0 + tolerance), "{rule:?}");
        for m in &a.front {
            if key(m) <= best * (1.0 + tolerance) {
                assert!(m.complexity >= a.front[p].complexity, "{rule:?}");
            }
        }
    }
    // The P-step Theil coefficient is the mean over runs of `evaluate`'s, at the horizon.
    for m in &a.front {
        for (runs, value) in [
            (&train[..4], m.horizon_theil),
            (&train[4..6], m.validation_horizon_theil.unwrap()),
        ] {
            let table = crane_predictor::evaluate(
                &[&m.model],
                &settings.terminals,
                runs,
                &[settings.horizon()],
            )
            .unwrap();
            let mean = table[0].per_run.iter().map(|r| r.theil).sum::<f64>() / runs.len() as f64;
            assert!((mean - value).abs() <= 1e-12 * mean.abs(), "{mean} {value}");
        }
    }
}

#[test]
fn arx_metrics_match_the_real_time_predictor_started_at_every_time() {
    let (train, test) = plan();
    let orders = ArxOrders {
        na: 2,
        nb: 2,
        nk: 1,
    };
    let arx = crane_predictor::fit_arx(&train, Output::Position, orders).unwrap();
    let terminals: TerminalConfig = crane_predictor::arx_terminals(orders);
    let k = 7;
    let table = crane_predictor::evaluate(&[&arx], &terminals, &test[..1], &[k]).unwrap();
    assert_eq!(table.len(), 1);
    let m = &table[0].summary.mean;
    assert!(m.r_squared > 0.9, "ARX position R² {}", m.r_squared);
    // Recompute the k-step series with the real-time predictor and the metric by hand.
    let run = &test[0];
    let mut p = RealtimePredictor::new(&[&arx], k, run_constants(run)).unwrap();
    let lag = 2;
    let mut out = vec![0.0; k];
    let (mut num, mut den_p, mut den_y, mut n) = (0.0, 0.0, 0.0, 0.0);
    for s in lag..=run.len() - k {
        let h = History {
            u_past: &run.u[..s],
            u_future: &run.u[s..s + k - 1],
            x_past: &run.x[..s],
            alpha_past: &[],
        };
        p.predict(&h, &mut out).unwrap();
        let (y, yhat) = (run.x[s + k - 1], out[k - 1]);
        num += (y - yhat) * (y - yhat);
        den_p += yhat * yhat;
        den_y += y * y;
        n += 1.0;
    }
    let theil = (num / n).sqrt() / ((den_p / n).sqrt() + (den_y / n).sqrt());
    assert!(
        (theil - m.theil).abs() <= 1e-9 * theil,
        "{theil} vs {}",
        m.theil
    );
}

#[test]
fn bad_settings_and_runs_are_errors() {
    let (train, _) = plan();
    let mut s = fast();
    s.identify.horizon.horizon = 0;
    assert!(crane_predictor::identify(&train[..2], &[], Output::Position, &s, None).is_err());
    let mut s = fast();
    s.identify.mggp.population_size = 0;
    assert!(crane_predictor::identify(&train[..2], &[], Output::Position, &s, None).is_err());
    let mut bad = train[0].clone();
    bad.x.pop();
    assert!(crane_predictor::identify(&[bad], &[], Output::Position, &fast(), None).is_err());
}

#[test]
fn coupled_pair_feeds_back_both_outputs_and_is_deterministic() {
    use crane_predictor::Coupling;
    let (train, test) = plan();
    let mut settings = fast();
    settings.terminals.coupling = Coupling::Coupled;
    let run_with = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| crane_predictor::identify_pair(&train[..4], &[], &settings, None).unwrap())
    };
    let a = run_with(1);
    let b = run_with(2);
    for (x, y) in a.models.iter().zip(&b.models) {
        assert_eq!(x.genes(), y.genes());
        assert_eq!(x.weights(), y.weights());
        assert_eq!(x.bias().to_bits(), y.bias().to_bits());
    }
    // Sway was scored with a first position model (itself scored with the linear sway
    // model, and identified without the FROLS candidate and its hybrids: that pass only
    // provides a partner, and run for the presets' share of the generations), the final
    // position front with the chosen sway model.
    let mut partner_settings = settings.clone();
    partner_settings.identify.frols_candidate = None;
    partner_settings.identify.frols_hybrids = 0;
    partner_settings.identify.mggp.generations = settings.identify.partner_generations();
    assert!(partner_settings.identify.mggp.generations < settings.identify.mggp.generations);
    let first =
        crane_predictor::identify(&train[..4], &[], Output::Position, &partner_settings, None)
            .unwrap();
    assert_eq!(
        a.sway.partner.as_ref().unwrap().genes(),
        first.chosen().model.genes()
    );
    let linear =
        crane_predictor::linear_model(&train[..4], Output::Sway, &settings.terminals).unwrap();
    assert_eq!(first.partner.as_ref().unwrap().genes(), linear.genes());
    // The final position front was scored with sway's evolved choice (the chosen member
    // unless FROLS or a hybrid was chosen), the joint polish pairs the chosen members.
    let sway_partner = mggp::narx::identify::partner_index(
        &a.sway.front,
        a.sway.chosen,
        settings.identify.selection,
    );
    assert_eq!(
        a.sway.front[sway_partner].origin,
        mggp::narx::identify::Origin::Evolved
    );
    assert_eq!(
        a.position.partner.as_ref().unwrap().genes(),
        a.sway.front[sway_partner].model.genes()
    );
    assert_eq!(a.models[1].genes(), a.sway.chosen().model.genes());
    assert_eq!(a.models[0].output(), Output::Position);
    // The evolved-only pair holds each output's evolved choice (jointly polished: the
    // same genes), the chosen pair itself when both chosen members are evolved.
    for (slot, id) in [&a.position, &a.sway].into_iter().enumerate() {
        let evolved = id.evolved_choice(settings.identify.selection);
        assert_eq!(a.evolved[slot].genes(), evolved.model.genes());
        assert_eq!(a.evolved[slot].output(), a.models[slot].output());
    }
    if [&a.position, &a.sway]
        .iter()
        .all(|id| id.chosen().origin == Origin::Evolved)
    {
        for (e, m) in a.evolved.iter().zip(&a.models) {
            assert_eq!(e.genes(), m.genes());
            assert_eq!(e.weights(), m.weights());
        }
    }
    // The joint polish weighs each output by its own error before it: the sum of the
    // outputs' relative errors does not rise (on the polish starts, all of them here).
    let spec = crane_predictor::narx_spec(&settings.terminals).unwrap();
    let runs = crane_predictor::narx_runs(&train[..4], &settings.terminals).unwrap();
    let config = mggp::narx::HorizonConfig {
        horizon: settings.horizon(),
        ..mggp::narx::HorizonConfig::default()
    };
    let mse = |pair: [&crane_predictor::CraneModel; 2]| {
        let slots = [(0, pair[0].model()), (1, pair[1].model())];
        let p: Vec<f64> = pair.iter().flat_map(|m| m.model().parameters()).collect();
        mggp::narx::HorizonObjective::joint(&spec, &runs, &slots, &config)
            .unwrap()
            .mse_per_output(&p)
    };
    let before = mse([&a.position.chosen().model, &a.sway.chosen().model]);
    let after = mse([&a.models[0], &a.models[1]]);
    let relative: f64 = after.iter().zip(&before).map(|(a, b)| a / b).sum();
    assert!(relative <= 2.0 + 1e-9, "{before:?} -> {after:?}");
    // The pair is predicted jointly; either model alone is not a predictor when it reads
    // the other output.
    let table = crane_predictor::evaluate(
        &[&a.models[0], &a.models[1]],
        &settings.terminals,
        &test[..1],
        &[5],
    )
    .unwrap();
    assert_eq!(table.len(), 2);
    assert!(table.iter().all(|m| m.summary.mean.theil.is_finite()));
    let reads_other = a.models[1].outputs_read().contains(&Output::Position);
    let alone = crane_predictor::evaluate(&[&a.models[1]], &settings.terminals, &test[..1], &[5]);
    assert_eq!(alone.is_err(), reads_other);
}

#[test]
fn partners_must_match_the_coupling() {
    use crane_predictor::Coupling;
    let (train, _) = plan();
    let uncoupled = fast();
    let x = crane_predictor::fit_arx(
        &train[..2],
        Output::Position,
        ArxOrders {
            na: 2,
            nb: 2,
            nk: 1,
        },
    )
    .unwrap();
    let e = crane_predictor::identify_with_partner(
        &train[..2],
        &[],
        Output::Sway,
        Some(&x),
        &uncoupled,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("no partner"), "{e}");
    let mut coupled = fast();
    coupled.terminals.coupling = Coupling::Coupled;
    let e = crane_predictor::identify_with_partner(
        &train[..2],
        &[],
        Output::Sway,
        None,
        &coupled,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("needs a partner"), "{e}");
    let alpha =
        crane_predictor::linear_model(&train[..2], Output::Sway, &coupled.terminals).unwrap();
    let e = crane_predictor::identify_with_partner(
        &train[..2],
        &[],
        Output::Sway,
        Some(&alpha),
        &coupled,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("must predict the position"), "{e}");
    // An ARX partner has other terminals than the coupled set.
    let e = crane_predictor::identify_with_partner(
        &train[..2],
        &[],
        Output::Sway,
        Some(&x),
        &coupled,
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("terminals differ"), "{e}");
}

#[test]
fn coupled_arx_sees_both_outputs_and_matches_the_uncoupled_fit_when_uncoupled() {
    use mggp::narx::{ArxConfig, Coupling};
    let (train, test) = plan();
    let paper = ArxConfig::paper();
    // The pair with the paper's (uncoupled) configuration is `fit_arx` for each output.
    let [x, a] = crane_predictor::fit_arx_pair(&train, &paper).unwrap();
    let x1 = crane_predictor::fit_arx(&train, Output::Position, paper.orders).unwrap();
    let a1 = crane_predictor::fit_arx(&train, Output::Sway, paper.orders).unwrap();
    assert_eq!(x.weights(), x1.weights());
    assert_eq!(a.weights(), a1.weights());
    // Coupled: the sway model reads x lags, so only the pair is a predictor.
    let coupled = ArxConfig {
        coupling: Coupling::Coupled,
        ..paper
    };
    let [cx, ca] = crane_predictor::fit_arx_pair(&train, &coupled).unwrap();
    assert!(ca.outputs_read().contains(&Output::Position));
    let terminals = crane_predictor::arx_terminal_config(&coupled);
    assert!(crane_predictor::evaluate(&[&ca], &terminals, &test, &[10]).is_err());
    let table = crane_predictor::evaluate(&[&cx, &ca], &terminals, &test, &[10]).unwrap();
    assert!(table.iter().all(|m| m.summary.mean.theil.is_finite()));
}

#[test]
fn balanced_run_weights_equalise_the_reference_error_and_change_the_objective() {
    use crane_predictor::{RunWeighting, arx_terminals, run_weights};
    use crane_predictor::{narx_runs, narx_spec};
    use mggp::narx::{HorizonConfig, HorizonObjective};
    let (train, test) = plan();
    let terminals = TerminalConfig::simulation();
    for output in Output::ALL {
        let w = run_weights(&train, &test, output, &terminals, 5).unwrap();
        assert_eq!(w.len(), test.len());
        assert!(w.iter().all(|v| v.is_finite() && *v > 0.0), "{w:?}");
        // By definition w_r ∝ J_r^(-γ), J_r the reference's eq. 4 error, with γ = 1 unless
        // that leaves fewer than half the runs effective.
        let orders = mggp::narx::identify::reference_arx_orders(&narx_spec(&terminals).unwrap());
        assert_eq!((orders.na, orders.nb, orders.nk), (2, 2, 1));
        let reference = crane_predictor::fit_arx(&train, output, orders).unwrap();
        let tc = arx_terminals(orders);
        let spec = narx_spec(&tc).unwrap();
        let errors: Vec<f64> = test
            .iter()
            .map(|run| {
                let one = narx_runs(std::slice::from_ref(run), &tc).unwrap();
                let config = HorizonConfig {
                    horizon: 5,
                    ..HorizonConfig::default()
                };
                let ch = crane_predictor::channel(output);
                let obj =
                    HorizonObjective::new(&spec, &one, ch, reference.model(), &config).unwrap();
                obj.cost(&reference.model().parameters())
            })
            .collect();
        let gamma = (w[1] / w[0]).ln() / (errors[0] / errors[1]).ln();
        assert!(gamma > 0.0 && gamma <= 1.0 + 1e-9, "{gamma}");
        for (wr, er) in w.iter().zip(&errors) {
            let want = w[0] * (errors[0] / er).powf(gamma);
            assert!((wr - want).abs() <= 1e-9 * want, "{w:?} {errors:?}");
        }
        let effective = w.iter().sum::<f64>().powi(2) / w.iter().map(|v| v * v).sum::<f64>();
        assert!(effective >= 0.5 * w.len() as f64 - 1e-9, "{w:?}");
        if gamma < 1.0 - 1e-9 {
            assert!((effective - 0.5 * w.len() as f64).abs() < 1e-6, "{w:?}");
        }
    }
    // Coupled, the reference is the coupled ARX pair iterated jointly: other weights.
    let coupled = TerminalConfig {
        coupling: crane_predictor::Coupling::Coupled,
        ..TerminalConfig::simulation()
    };
    let wc = run_weights(&train, &test, Output::Sway, &coupled, 5).unwrap();
    let wu = run_weights(&train, &test, Output::Sway, &terminals, 5).unwrap();
    assert!(wc.iter().all(|v| v.is_finite() && *v > 0.0), "{wc:?}");
    assert!(
        wc.iter().zip(&wu).any(|(a, b)| (a - b).abs() > 1e-6),
        "{wc:?} {wu:?}"
    );
    // The setting reaches the objective: the same fit scored pooled and balanced differs, and
    // both are deterministic.
    let mut s = fast();
    s.set_run_weighting(RunWeighting::Pooled);
    let pooled = crane_predictor::identify(&train, &test, Output::Position, &s, None).unwrap();
    s.set_run_weighting(RunWeighting::Balanced);
    let balanced = crane_predictor::identify(&train, &test, Output::Position, &s, None).unwrap();
    let again = crane_predictor::identify(&train, &test, Output::Position, &s, None).unwrap();
    assert_eq!(
        balanced.chosen().model.weights(),
        again.chosen().model.weights()
    );
    let (p, b) = (pooled.chosen().horizon_mse, balanced.chosen().horizon_mse);
    assert!(p.is_finite() && b.is_finite());
    assert!((p - b).abs() > 1e-6 * p, "{p} vs {b}");
}
