//! Runs (experiments) and the one-step regressor matrix built from them.
//!
//! Identification data come as several runs; a lag never reaches across the boundary of a run:
//! the row for time `k` of a run exists only when every term's `k − d` is a sample of the same
//! run, i.e. for `k ≥ max_lag` (the largest lag of the model's terms).

use serde::{Deserialize, Serialize};

use super::error::NarxError;
use super::spec::{NarxSpec, RegressorSpec, Term};

/// One run (experiment) of a NARX system: its input and output series and its constants.
///
/// `inputs[i][k]` is input `i` at sample `k`, `outputs[j][k]` output `j`; every series of a run
/// has the same length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NarxRun {
    /// Name used in error messages and reports.
    pub name: String,
    /// One series per input channel.
    pub inputs: Vec<Vec<f64>>,
    /// One series per output channel.
    pub outputs: Vec<Vec<f64>>,
    /// One value per run constant.
    pub constants: Vec<f64>,
}

impl NarxRun {
    /// Number of samples (the length of the first output series).
    pub fn len(&self) -> usize {
        self.outputs.first().map_or(0, Vec::len)
    }

    /// Whether the run has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The value of `term` at time `k`, read from the measured data.
    ///
    /// # Panics
    /// If `k < term.lag()` or the term's channel or time is out of range.
    #[track_caller]
    pub fn value(&self, term: Term, k: usize) -> f64 {
        match term {
            Term::Input { channel, lag } => self.inputs[channel][k - lag],
            Term::Output { channel, lag } => self.outputs[channel][k - lag],
            Term::Constant { index } => self.constants[index],
        }
    }

    /// Checks that the run fits `spec`: one series per channel, all of one length, one value
    /// per constant, and only finite numbers.
    ///
    /// # Errors
    /// [`NarxError::InvalidRun`] for a wrong shape, [`NarxError::NonFinite`] for NaN or ±∞.
    pub fn validate(&self, spec: &NarxSpec) -> Result<(), NarxError> {
        let bad = |reason: String| {
            Err(NarxError::InvalidRun {
                run: self.name.clone(),
                reason,
            })
        };
        let counts = [
            ("input series", self.inputs.len(), spec.inputs().len()),
            ("output series", self.outputs.len(), spec.outputs().len()),
            ("constants", self.constants.len(), spec.constants().len()),
        ];
        for (what, got, want) in counts {
            if got != want {
                return bad(format!("{got} {what}, expected {want}"));
            }
        }
        let n = self.len();
        let series = spec
            .inputs()
            .iter()
            .zip(&self.inputs)
            .chain(spec.outputs().iter().zip(&self.outputs));
        for (ch, s) in series {
            if s.len() != n {
                return bad(format!(
                    "series `{}` has {} samples, expected {n} like the first output",
                    ch.name,
                    s.len()
                ));
            }
            if let Some(k) = s.iter().position(|v| !v.is_finite()) {
                return Err(NarxError::NonFinite {
                    run: self.name.clone(),
                    channel: ch.name.clone(),
                    k,
                    value: s[k],
                });
            }
        }
        for (c, &v) in spec.constants().iter().zip(&self.constants) {
            if !v.is_finite() {
                return Err(NarxError::NonFinite {
                    run: self.name.clone(),
                    channel: c.name.clone(),
                    k: 0,
                    value: v,
                });
            }
        }
        Ok(())
    }
}

/// Validates every run against `spec` (see [`NarxRun::validate`]).
///
/// # Errors
/// The first run's error; [`NarxError::NoData`] when `runs` is empty.
pub fn validate_runs(spec: &NarxSpec, runs: &[NarxRun]) -> Result<(), NarxError> {
    if runs.is_empty() {
        return Err(NarxError::NoData {
            reason: "no runs given".into(),
        });
    }
    runs.iter().try_for_each(|r| r.validate(spec))
}

/// Where a regressor row comes from: run `run`, time `k`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RowIndex {
    /// Index of the run in the slice the matrix was built from.
    pub run: usize,
    /// Sample (time) index within the run.
    pub k: usize,
}

/// The one-step regressor matrix over several runs, column-major: `columns()[v][r]` is term
/// `v` at row `r`, `target()[r]` the measured output there, and `rows()[r]` says which run and
/// time the row is. Rows are the times `k ≥ max_lag` of every run, run after run.
///
/// # Examples
/// ```
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec, Regressors};
/// let spec = NarxSpec::new(
///     vec![Channel::new("u", [1])],
///     vec![Channel::new("y", [1, 2])],
///     vec![],
///     Coupling::Uncoupled,
/// )
/// .unwrap();
/// let run = |name: &str, y: Vec<f64>| NarxRun {
///     name: name.into(),
///     inputs: vec![vec![10.0; y.len()]],
///     outputs: vec![y],
///     constants: vec![],
/// };
/// let runs = [run("a", vec![1.0, 2.0, 3.0, 4.0]), run("b", vec![5.0, 6.0, 7.0])];
/// let reg = Regressors::build(&spec, 0, &runs).unwrap();
/// assert_eq!(reg.len(), 2 + 1); // k = 2, 3 of run a; k = 2 of run b
/// assert_eq!(reg.target(), [3.0, 4.0, 7.0]);
/// assert_eq!(reg.columns()[1], [2.0, 3.0, 6.0]); // y(k-1), never reaching into run a
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Regressors {
    spec: RegressorSpec,
    columns: Vec<Vec<f64>>,
    target: Vec<f64>,
    rows: Vec<RowIndex>,
}

impl Regressors {
    /// Builds the one-step regressor matrix of the model for `output` over `runs`.
    ///
    /// # Errors
    /// A run's validation error (see [`NarxRun::validate`]), or [`NarxError::NoData`] when no
    /// run is longer than the largest lag.
    ///
    /// # Panics
    /// If `output` is out of range.
    pub fn build(
        spec: &NarxSpec,
        output: usize,
        runs: &[NarxRun],
    ) -> Result<Regressors, NarxError> {
        validate_runs(spec, runs)?;
        let rs = spec.regressors(output);
        let lag = rs.max_lag();
        let n_rows: usize = runs.iter().map(|r| r.len().saturating_sub(lag)).sum();
        if n_rows == 0 {
            return Err(NarxError::NoData {
                reason: format!(
                    "every run has at most {lag} samples, the largest lag: no regressor row"
                ),
            });
        }
        let mut columns = vec![Vec::with_capacity(n_rows); rs.len()];
        let mut target = Vec::with_capacity(n_rows);
        let mut rows = Vec::with_capacity(n_rows);
        for (ri, run) in runs.iter().enumerate() {
            for k in lag..run.len() {
                for (col, &t) in columns.iter_mut().zip(rs.terms()) {
                    col.push(run.value(t, k));
                }
                target.push(run.outputs[output][k]);
                rows.push(RowIndex { run: ri, k });
            }
        }
        Ok(Regressors {
            spec: rs,
            columns,
            target,
            rows,
        })
    }

    /// The regressors these columns hold.
    pub fn spec(&self) -> &RegressorSpec {
        &self.spec
    }

    /// The columns, one per term.
    pub fn columns(&self) -> &[Vec<f64>] {
        &self.columns
    }

    /// The columns as slices, ready for [`gp_core::eval::Evaluator::eval_into`].
    pub fn column_refs(&self) -> Vec<&[f64]> {
        self.columns.iter().map(Vec::as_slice).collect()
    }

    /// The measured output at every row.
    pub fn target(&self) -> &[f64] {
        &self.target
    }

    /// Row → (run, time).
    pub fn rows(&self) -> &[RowIndex] {
        &self.rows
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.target.len()
    }

    /// Whether there are no rows (never true for a built matrix).
    pub fn is_empty(&self) -> bool {
        self.target.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narx::spec::{Channel, Coupling, RunConstant};

    fn spec() -> NarxSpec {
        NarxSpec::new(
            vec![Channel::new("u", [0, 2])],
            vec![Channel::new("y", [1])],
            vec![RunConstant::new("c")],
            Coupling::Uncoupled,
        )
        .unwrap()
    }

    fn run(name: &str, n: usize, c: f64) -> NarxRun {
        NarxRun {
            name: name.into(),
            inputs: vec![(0..n).map(|k| k as f64).collect()],
            outputs: vec![(0..n).map(|k| 100.0 + k as f64).collect()],
            constants: vec![c],
        }
    }

    #[test]
    fn rows_start_at_max_lag_in_each_run() {
        let runs = [run("a", 4, 1.0), run("b", 2, 2.0), run("c", 3, 3.0)];
        let reg = Regressors::build(&spec(), 0, &runs).unwrap();
        let rows: Vec<_> = reg.rows().iter().map(|r| (r.run, r.k)).collect();
        assert_eq!(rows, [(0, 2), (0, 3), (2, 2)]);
        assert_eq!(reg.columns()[0], [2.0, 3.0, 2.0]); // u(k)
        assert_eq!(reg.columns()[1], [0.0, 1.0, 0.0]); // u(k-2)
        assert_eq!(reg.columns()[2], [101.0, 102.0, 101.0]); // y(k-1)
        assert_eq!(reg.columns()[3], [1.0, 1.0, 3.0]); // c
        assert_eq!(reg.target(), [102.0, 103.0, 102.0]);
    }

    #[test]
    fn bad_runs_are_errors() {
        let s = spec();
        let mut r = run("a", 4, 1.0);
        r.outputs[0][2] = f64::NAN;
        assert!(matches!(
            r.validate(&s),
            Err(NarxError::NonFinite { k: 2, .. })
        ));
        let mut r = run("a", 4, f64::INFINITY);
        assert!(matches!(r.validate(&s), Err(NarxError::NonFinite { .. })));
        r.constants.push(1.0);
        assert!(matches!(r.validate(&s), Err(NarxError::InvalidRun { .. })));
        let mut r = run("a", 4, 1.0);
        r.inputs[0].pop();
        assert!(matches!(r.validate(&s), Err(NarxError::InvalidRun { .. })));
        assert!(matches!(
            Regressors::build(&s, 0, &[run("short", 2, 1.0)]),
            Err(NarxError::NoData { .. })
        ));
        assert!(matches!(
            validate_runs(&s, &[]),
            Err(NarxError::NoData { .. })
        ));
    }
}
