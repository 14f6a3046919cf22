//! Units must not matter: with `Scaling::Rms` the evolution sees every channel divided by
//! its RMS, so the same data in other units give the same models, up to the units.

use gp_core::Symbol;
use mggp::Model;
use mggp::narx::identify::{Identification, Identified, IdentifyConfig, Objective};
use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec, Predictor, Regressors, Scaling};

fn spec() -> NarxSpec {
    NarxSpec::new(
        vec![Channel::new("u", [1, 2])],
        vec![Channel::new("y", [1, 2])],
        vec![],
        Coupling::Uncoupled,
    )
    .unwrap()
}

/// A tank in volts, `y(k) = y(k−1) − 0.08·sqrt(y(k−1)) + 0.05·u(k−1) + 0.02·sin(3·u(k−2))`,
/// driven by steps (the sine is outside the function set: no member is exact).
fn tank(phase: usize) -> NarxRun {
    let u: Vec<f64> = (0..240)
        .map(|k| 1.0 + ((k + phase) / 30 % 4) as f64 * 0.7)
        .collect();
    let mut y = vec![3.0_f64; 240];
    for k in 1..240 {
        let u2 = if k >= 2 { u[k - 2] } else { u[0] };
        y[k] = y[k - 1] - 0.08 * y[k - 1].sqrt() + 0.05 * u[k - 1] + 0.02 * (3.0 * u2).sin();
    }
    NarxRun {
        name: format!("tank{phase}"),
        inputs: vec![u],
        outputs: vec![y],
        constants: vec![],
    }
}

fn in_units(runs: &[NarxRun], u: f64, y: f64) -> Vec<NarxRun> {
    runs.iter()
        .map(|r| NarxRun {
            inputs: vec![r.inputs[0].iter().map(|v| v * u).collect()],
            outputs: vec![r.outputs[0].iter().map(|v| v * y).collect()],
            ..r.clone()
        })
        .collect()
}

fn config() -> IdentifyConfig {
    let mut c = IdentifyConfig::default();
    c.functions.push(Symbol::Sqrt);
    c.objective = Objective::FreeRun;
    c.scaling = Scaling::Rms;
    c.mggp.population_size = 40;
    c.mggp.generations = 6;
    c.mggp.seed = 3;
    c
}

fn identify(runs: &[NarxRun], config: &IdentifyConfig) -> Identified {
    Identification::new(&spec(), runs, 0, config).run().unwrap()
}

/// One-step predictions of `model` on `runs`.
fn one_step(model: &Model, runs: &[NarxRun]) -> Vec<f64> {
    let regs = Regressors::build(&spec(), 0, runs).unwrap();
    model.predict(&regs.column_refs())
}

#[test]
fn data_in_other_units_give_the_same_models_up_to_the_units() {
    let volts = [tank(0), tank(17)];
    let base = identify(&volts, &config());
    for (u, y) in [(1000.0, 1000.0), (1e-3, 1e3), (7.0, 0.01)] {
        let other = in_units(&volts, u, y);
        let found = identify(&other, &config());
        assert_eq!(found.front.len(), base.front.len(), "units ({u}, {y})");
        assert_eq!(found.chosen, base.chosen);
        for (a, b) in base.front.iter().zip(&found.front) {
            assert_eq!(a.complexity, b.complexity);
            assert_eq!(a.model.genes().len(), b.model.genes().len());
            // The same model: its one-step predictions in the other units are the base
            // model's times the output's unit.
            let want: Vec<f64> = one_step(&a.model, &volts).iter().map(|v| v * y).collect();
            for (w, g) in want.iter().zip(one_step(&b.model, &other)) {
                approx::assert_relative_eq!(*w, g, max_relative = 1e-9);
            }
            approx::assert_relative_eq!(a.free_run_rms * y, b.free_run_rms, max_relative = 1e-9);
            approx::assert_relative_eq!(a.horizon_theil, b.horizon_theil, max_relative = 1e-9);
        }
    }
}

#[test]
fn the_scaled_search_reports_in_the_users_units() {
    let volts = [tank(0), tank(17)];
    let found = identify(&volts, &config());
    let chosen = found.chosen();
    // The reported free-run RMS is the chosen model's, simulated in the user's units.
    let predictor = Predictor::single(&spec(), 0, &chosen.model).unwrap();
    let rms = mggp::narx::identify::free_run_rms(&predictor, &volts, 0).unwrap()[0];
    approx::assert_relative_eq!(rms, chosen.free_run_rms, max_relative = 1e-9);
    assert!(chosen.free_run_rms < 0.1, "{}", chosen.free_run_rms);
    assert_eq!(chosen.complexity, chosen.model.complexity());
    for w in found.front.windows(2) {
        assert!(w[0].complexity <= w[1].complexity);
    }
}
