//! Crane runs as NARX data: a `crane_model::Run` (u, x, α, l, m, ts) becomes a
//! `mggp::narx::NarxRun` with one input `u`, the outputs `x` and `alpha` (channels 0 and 1) and
//! the run constants `m`, `g`, `1/l`, `ts`, and a [`TerminalConfig`] becomes the matching
//! `NarxSpec`, whose regressors are exactly [`TerminalConfig::terminals`].

use crane_model::Run;
use mggp::narx::{Channel, NarxRun, NarxSpec, RunConstant};

use crate::error::PredictorError;
use crate::terminals::{Output, RunConstants, TerminalConfig};

/// Gravitational acceleration used for the `g` terminal (the plant's value, Table 1 setting).
pub const GRAVITY: f64 = 9.81;

/// The NARX specification of a terminal set: input `u`, outputs `x` (channel 0) and `alpha`
/// (channel 1), and the run constants when enabled.
///
/// # Errors
/// [`PredictorError::InvalidSettings`] for an invalid terminal set.
pub fn narx_spec(config: &TerminalConfig) -> Result<NarxSpec, PredictorError> {
    config.validate()?;
    let constants = if config.run_constants {
        vec![
            RunConstant::new("m"),
            RunConstant::new("g"),
            RunConstant::new("1/l").with_latex("\\frac{1}{l}"),
            RunConstant::new("ts").with_latex("t_s"),
        ]
    } else {
        Vec::new()
    };
    let coupling = config.coupling;
    Ok(NarxSpec::new(
        vec![Channel::new("u", config.input_lags.iter().copied())],
        vec![
            Channel::new("x", config.output_lags.iter().copied()),
            Channel::new("alpha", config.output_lags.iter().copied()).with_latex("\\alpha"),
        ],
        constants,
        coupling,
    )?)
}

/// The output channel of `output` in [`narx_spec`].
pub fn channel(output: Output) -> usize {
    output.index()
}

/// The run constants of a crane run (`g` is [`GRAVITY`]).
pub fn run_constants(run: &Run) -> RunConstants {
    RunConstants {
        mass: run.m,
        gravity: GRAVITY,
        rope_length: run.l,
        sample_time: run.ts,
    }
}

/// A crane run as a NARX run for a terminal set.
///
/// # Errors
/// [`PredictorError::InvalidData`] when the series differ in length or the constants are
/// invalid (non-positive rope length or sample time).
pub fn narx_run(run: &Run, config: &TerminalConfig) -> Result<NarxRun, PredictorError> {
    if run.x.len() != run.u.len() || run.alpha.len() != run.u.len() {
        return Err(PredictorError::InvalidData {
            reason: format!(
                "run {}: u, x and alpha have {}, {} and {} samples, expected equal lengths",
                run.name,
                run.u.len(),
                run.x.len(),
                run.alpha.len()
            ),
        });
    }
    let c = run_constants(run);
    c.validate().map_err(|e| PredictorError::InvalidData {
        reason: format!("run {}: {e}", run.name),
    })?;
    let constants = if config.run_constants {
        vec![c.mass, c.gravity, 1.0 / c.rope_length, c.sample_time]
    } else {
        Vec::new()
    };
    Ok(NarxRun {
        name: run.name.clone(),
        inputs: vec![run.u.clone()],
        outputs: vec![run.x.clone(), run.alpha.clone()],
        constants,
    })
}

/// [`narx_run`] for several runs.
///
/// # Errors
/// As [`narx_run`].
pub fn narx_runs(runs: &[Run], config: &TerminalConfig) -> Result<Vec<NarxRun>, PredictorError> {
    runs.iter().map(|r| narx_run(r, config)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terminals::Coupling;

    #[test]
    fn spec_regressors_are_the_terminals() {
        for cfg in [
            TerminalConfig::simulation(),
            TerminalConfig::stand(),
            TerminalConfig::simulation().with_coupling(Coupling::Coupled),
            TerminalConfig {
                run_constants: false,
                ..TerminalConfig::stand()
            },
        ] {
            let spec = narx_spec(&cfg).unwrap();
            for o in Output::ALL {
                let names: Vec<String> = cfg.terminals(o).iter().map(|t| t.name()).collect();
                assert_eq!(spec.regressors(channel(o)).names(), names.as_slice());
                let latex: Vec<String> = cfg.terminals(o).iter().map(|t| t.latex()).collect();
                assert_eq!(spec.regressors(channel(o)).latex_names(), latex.as_slice());
            }
        }
    }

    #[test]
    fn runs_map_constants_and_reject_bad_shapes() {
        let run = Run {
            name: "r".into(),
            ts: 0.1,
            l: 2.0,
            m: 20.0,
            u: vec![1.0, 2.0],
            x: vec![0.0, 0.1],
            alpha: vec![0.0, -0.1],
            dx: None,
            dalpha: None,
        };
        let n = narx_run(&run, &TerminalConfig::simulation()).unwrap();
        assert_eq!(n.constants, [20.0, GRAVITY, 0.5, 0.1]);
        assert_eq!(n.outputs[1], run.alpha);
        let short = Run {
            alpha: vec![0.0],
            ..run.clone()
        };
        assert!(narx_run(&short, &TerminalConfig::simulation()).is_err());
        let bad = Run { l: 0.0, ..run };
        assert!(narx_run(&bad, &TerminalConfig::simulation()).is_err());
    }
}
