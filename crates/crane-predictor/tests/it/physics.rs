//! The physics individual against the plant it comes from: fitted by least squares on
//! simulated runs, its sway genes take the weights of the discretised pendulum.

use crane_model::paper::SimulationPlan;
use crane_predictor::{Coupling, GRAVITY, Output, TerminalConfig};
use crane_predictor::{channel, narx_runs, narx_spec, physics_individual};
use gp_core::{Symbol, Tree};
use mggp::least_squares;
use mggp::narx::{Regressors, Term};

/// The sway physics individual's genes, their least-squares weights on the simulation plan
/// (in the same order), and the plan's sample time.
fn fitted_sway_individual(terminals: &TerminalConfig) -> (Vec<Tree>, Vec<f64>, f64) {
    let plan = SimulationPlan::default();
    let set = plan.generate(1).unwrap();
    let train: Vec<_> = set.train().cloned().collect();
    let spec = narx_spec(terminals).unwrap();
    let runs = narx_runs(&train, terminals).unwrap();
    let regressors = Regressors::build(&spec, channel(Output::Sway), &runs).unwrap();
    let genes = physics_individual(terminals, Output::Sway, 8).unwrap();
    let cols: Vec<&[f64]> = regressors.columns().iter().map(Vec::as_slice).collect();
    let values: Vec<Vec<f64>> = genes.iter().map(|g| gp_core::evaluate(g, &cols)).collect();
    let value_cols: Vec<&[f64]> = values.iter().map(Vec::as_slice).collect();
    let fit = least_squares(&value_cols, regressors.target());
    (genes, fit.weights, plan.ts)
}

/// The postfix program of `α(k-1)·(1/l)` and `α(k-1)³·(1/l)` over `terminals`' sway layout.
fn sway_gene(terminals: &TerminalConfig, cubic: bool) -> Tree {
    let spec = narx_spec(terminals).unwrap();
    let layout = spec.regressors(channel(Output::Sway));
    let var = |t: Term| Symbol::Var(layout.index_of(t).unwrap() as u16);
    let a1 = var(Term::Output {
        channel: channel(Output::Sway),
        lag: 1,
    });
    // Run constants are `m, g, 1/l, ts` in this order.
    let inv_l = var(Term::Constant { index: 2 });
    let program = if cubic {
        vec![inv_l, a1, a1, Symbol::Mul, a1, Symbol::Mul, Symbol::Mul]
    } else {
        vec![inv_l, a1, Symbol::Mul]
    };
    Tree::from_postfix(&program).unwrap()
}

#[test]
fn the_sway_individual_fits_the_pendulum_constants() {
    for coupling in [Coupling::Uncoupled, Coupling::Coupled] {
        let terminals = TerminalConfig {
            coupling,
            ..TerminalConfig::simulation()
        };
        let (genes, weights, ts) = fitted_sway_individual(&terminals);
        let weight_of = |cubic: bool| {
            let gene = sway_gene(&terminals, cubic);
            let i = genes
                .iter()
                .position(|g| *g == gene)
                .expect("the individual holds the gene");
            weights[i]
        };
        // α(k) ≈ 2α(k−1) − α(k−2) − (g·ts²/l)·(α(k−1) − α(k−1)³/6) − …: the linear term within
        // 10 % (measured: 4 % uncoupled, where it also stands in for the unseen trolley, 1 %
        // coupled), the cubic one (small, and shared with the neglected cos α and friction
        // terms; measured 27 % above) within a factor of two and with its sign.
        let g_ts2 = GRAVITY * ts * ts;
        let linear = weight_of(false);
        assert!(
            (linear + g_ts2).abs() < 0.1 * g_ts2,
            "{coupling:?}: weight of α(k-1)/l is {linear}, expected about −{g_ts2}"
        );
        let cubic = weight_of(true);
        assert!(
            cubic > g_ts2 / 12.0 && cubic < g_ts2 / 3.0,
            "{coupling:?}: weight of α(k-1)³/l is {cubic}, expected about {}",
            g_ts2 / 6.0
        );
    }
}
