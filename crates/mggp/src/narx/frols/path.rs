//! The models along a FROLS selection path ([`FrolsOutput::path_models`]): every prefix of the
//! path with its least-squares coefficients, so that a report can draw the classical
//! identifier at every size, not only at the size its criterion keeps.

use super::{FrolsOutput, least_squares_on, model_of};
use crate::model::Model;
use crate::narx::data::{NarxRun, Regressors};
use crate::narx::error::NarxError;
use crate::narx::spec::NarxSpec;

impl FrolsOutput {
    /// The model of every prefix of the selection path: entry `k − 1` holds the first `k`
    /// terms of [`FrolsOutput::path`] with their least-squares coefficients on the one-step
    /// rows of `runs`, computed exactly as the kept model's (the constant term's coefficient
    /// is the bias, 0 while the constant is not among the terms). Entry
    /// `terms().len() − 1` is [`FrolsOutput::model`] bit for bit.
    ///
    /// `spec` and `runs` must be the ones the output was fitted on.
    ///
    /// # Errors
    /// [`Regressors::build`]'s; [`NarxError::ModelMismatch`] when `runs` give another number
    /// of one-step rows than the fit had, or `spec` fewer regressors than the terms use;
    /// [`NarxError::Solver`] if a prefix's least squares gives a non-finite coefficient.
    ///
    /// # Examples
    /// ```
    /// use mggp::narx::frols::{FrolsConfig, fit_frols};
    /// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec};
    /// let spec = NarxSpec::new(vec![Channel::new("u", 1..=2)], vec![Channel::new("y", 1..=2)],
    ///                          vec![], Coupling::Uncoupled).unwrap();
    /// let u: Vec<f64> = (0..300).map(|k| ((k * 37 % 101) as f64 / 50.0) - 1.0).collect();
    /// let mut y = vec![0.0; 300];
    /// for k in 2..300 { y[k] = 0.2 * y[k - 1] + 0.1 * y[k - 1] * u[k - 1] + 0.9 * u[k - 2]; }
    /// let runs = [NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y], constants: vec![] }];
    /// let config = FrolsConfig { degree: 2, max_terms: 6, ..FrolsConfig::default() };
    /// let fit = fit_frols(&spec, &runs, &config.validate().unwrap()).unwrap();
    /// let out = &fit.outputs()[0];
    /// let models = out.path_models(&spec, &runs).unwrap();
    /// assert_eq!(models.len(), out.path().len());
    /// let kept = &models[out.terms().len() - 1];
    /// assert_eq!(kept.genes(), out.model().genes());
    /// assert_eq!(kept.parameters(), out.model().parameters());
    /// ```
    pub fn path_models(&self, spec: &NarxSpec, runs: &[NarxRun]) -> Result<Vec<Model>, NarxError> {
        let reg = Regressors::build(spec, self.output, runs)?;
        let cols = reg.column_refs();
        let y = reg.target();
        if y.len() != self.rows {
            return Err(NarxError::ModelMismatch {
                reason: format!(
                    "the runs give {} one-step rows, the FROLS fit of output {} had {}: pass \
                     the runs it was fitted on",
                    y.len(),
                    self.output,
                    self.rows
                ),
            });
        }
        let used = self
            .path
            .iter()
            .flat_map(|s| s.term.vars())
            .map(|&v| usize::from(v & !super::SQRT_FACTOR))
            .max();
        if let Some(v) = used
            && v >= cols.len()
        {
            return Err(NarxError::ModelMismatch {
                reason: format!(
                    "the FROLS path of output {} uses regressor {v}, the specification has {}",
                    self.output,
                    cols.len()
                ),
            });
        }
        let terms: Vec<_> = self.path.iter().map(|s| s.term.clone()).collect();
        (1..=terms.len())
            .map(|k| {
                let (coefs, _) = least_squares_on(&terms[..k], &cols, y)?;
                Ok(model_of(&terms[..k], &coefs))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::narx::frols::{FrolsConfig, StopCriterion, fit_frols};
    use crate::narx::spec::{Channel, Coupling};

    fn system() -> (NarxSpec, Vec<NarxRun>) {
        let spec = NarxSpec::new(
            vec![Channel::new("u", 1..=2)],
            vec![Channel::new("y", 1..=2)],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap();
        let run = |phase: usize| {
            let u: Vec<f64> = (0..250)
                .map(|k| (((k + phase) * 37 % 101) as f64 / 50.0) - 1.0)
                .collect();
            let mut y = vec![0.0; 250];
            for k in 2..250 {
                y[k] = 0.3 + 0.2 * y[k - 1] + 0.1 * y[k - 1] * u[k - 1] + 0.9 * u[k - 2];
            }
            NarxRun {
                name: format!("r{phase}"),
                inputs: vec![u],
                outputs: vec![y],
                constants: vec![],
            }
        };
        (spec, vec![run(0), run(11)])
    }

    /// Every prefix holds its first `k` terms (the constant as the bias), the kept prefix is
    /// the fitted model bit for bit, and the least-squares error never grows along the path.
    #[test]
    fn prefixes_hold_their_terms_and_the_kept_one_is_the_model() {
        let (spec, runs) = system();
        for criterion in [StopCriterion::Aic, StopCriterion::Bic] {
            let config = FrolsConfig {
                degree: 2,
                max_terms: 8,
                criterion,
                ..FrolsConfig::default()
            };
            let fit = fit_frols(&spec, &runs, &config.validate().unwrap()).unwrap();
            let out = &fit.outputs()[0];
            let models = out.path_models(&spec, &runs).unwrap();
            assert_eq!(models.len(), out.path().len());
            let kept = &models[out.terms().len() - 1];
            assert_eq!(kept.genes(), out.model().genes());
            let bits =
                |m: &Model| -> Vec<u64> { m.parameters().iter().map(|p| p.to_bits()).collect() };
            assert_eq!(bits(kept), bits(out.model()));
            let reg = Regressors::build(&spec, 0, &runs).unwrap();
            let cols = reg.column_refs();
            let mut last = f64::INFINITY;
            for (k, m) in models.iter().enumerate() {
                let prefix = &out.path()[..=k];
                let constant = prefix.iter().any(|s| s.term.is_constant());
                assert_eq!(m.genes().len() + usize::from(constant), k + 1);
                if !constant {
                    assert_eq!(m.bias().to_bits(), 0.0f64.to_bits());
                }
                let mse = crate::narx::mse(reg.target(), &m.predict(&cols));
                assert!(mse <= last * (1.0 + 1e-9), "step {k}: {mse} after {last}");
                last = mse;
            }
        }
    }

    /// Least squares by the normal equations and Gauss–Jordan elimination with partial
    /// pivoting: slow, obvious, and independent of faer's QR.
    fn normal_equations(columns: &[Vec<f64>], y: &[f64]) -> Vec<f64> {
        let n = columns.len();
        let mut a: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let mut row: Vec<f64> = (0..n)
                    .map(|j| columns[i].iter().zip(&columns[j]).map(|(p, q)| p * q).sum())
                    .collect();
                row.push(columns[i].iter().zip(y).map(|(p, q)| p * q).sum());
                row
            })
            .collect();
        for c in 0..n {
            let p = (c..n)
                .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
                .unwrap();
            a.swap(c, p);
            let pivot = a[c].clone();
            for (r, row) in a.iter_mut().enumerate() {
                if r != c {
                    let f = row[c] / pivot[c];
                    for (x, q) in row.iter_mut().zip(&pivot).skip(c) {
                        *x -= f * q;
                    }
                }
            }
        }
        (0..n).map(|i| a[i][n] / a[i][i]).collect()
    }

    /// Oracle: each prefix's coefficients are those of fitting its terms directly.
    #[test]
    fn every_prefix_is_the_least_squares_fit_of_its_terms() {
        let (spec, runs) = system();
        let config = FrolsConfig {
            degree: 2,
            max_terms: 7,
            criterion: StopCriterion::TermCap,
            ..FrolsConfig::default()
        };
        let fit = fit_frols(&spec, &runs, &config.validate().unwrap()).unwrap();
        let out = &fit.outputs()[0];
        let models = out.path_models(&spec, &runs).unwrap();
        let reg = Regressors::build(&spec, 0, &runs).unwrap();
        let cols = reg.column_refs();
        let y = reg.target();
        for (k, m) in models.iter().enumerate() {
            let terms: Vec<_> = out.path()[..=k].iter().map(|s| s.term.clone()).collect();
            let columns: Vec<Vec<f64>> = terms.iter().map(|t| t.values(&cols, y.len())).collect();
            let want = normal_equations(&columns, y);
            let mut genes = m.weights().iter();
            for (t, w) in terms.iter().zip(&want) {
                let got = if t.is_constant() {
                    m.bias()
                } else {
                    *genes.next().unwrap()
                };
                approx::assert_relative_eq!(got, *w, max_relative = 1e-6, epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn other_runs_or_a_smaller_specification_are_refused() {
        let (spec, runs) = system();
        let config = FrolsConfig {
            degree: 2,
            max_terms: 5,
            ..FrolsConfig::default()
        };
        let fit = fit_frols(&spec, &runs, &config.validate().unwrap()).unwrap();
        let out = &fit.outputs()[0];
        assert!(matches!(
            out.path_models(&spec, &runs[..1]),
            Err(NarxError::ModelMismatch { .. })
        ));
        let small = NarxSpec::new(
            vec![Channel::new("u", 1..=1)],
            vec![Channel::new("y", 1..=1)],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap();
        // One lag fewer gives one more row per run and fewer regressors: refused either way.
        assert!(matches!(
            out.path_models(&small, &runs),
            Err(NarxError::ModelMismatch { .. })
        ));
    }
}
