//! [`Predictor`], the public face of the recursion: k-step, free run, one-step and horizon
//! predictions of one or several output models.

use super::{
    DEFAULT_BLOCK_LEN, DEFAULT_DIVERGENCE_FACTOR, DivergenceBounds, HorizonPrediction,
    PredictedSeries, Recursion, Segment, StartSelection, Starts, Workspace,
};
use crate::model::Model;
use crate::narx::data::{NarxRun, validate_runs};
use crate::narx::error::NarxError;
use crate::narx::spec::NarxSpec;

/// One or several output models, iterated jointly: the user-facing prediction entry point.
///
/// # Examples
/// A first-order system `y(k) = 0.5·y(k−1) + u(k−1)` as a two-gene model.
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::{Channel, Coupling, NarxRun, NarxSpec, Predictor};
/// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
///                          vec![], Coupling::Uncoupled).unwrap();
/// // Variables: 0 = u(k-1), 1 = y(k-1).
/// let model = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
///                        0.0, vec![1.0, 0.5]);
/// let u = vec![1.0, 0.0, 0.0, 2.0, 0.0];
/// let mut y = vec![0.0; 5];
/// for k in 1..5 { y[k] = 0.5 * y[k - 1] + u[k - 1]; }
/// let run = NarxRun { name: "r".into(), inputs: vec![u], outputs: vec![y.clone()], constants: vec![] };
/// let p = Predictor::single(&spec, 0, &model).unwrap();
/// let free = p.simulate(&run).unwrap();
/// assert_eq!(free.first, 1);
/// assert_eq!(free.values[0], &y[1..]);
/// ```
#[derive(Clone, Debug)]
pub struct Predictor<'a> {
    recursion: Recursion<'a>,
    params: Vec<f64>,
    divergence_factor: f64,
    /// Bounds fixed beforehand; `None`: from the runs predicted.
    divergence_bounds: Option<DivergenceBounds>,
    parallel: bool,
}

impl<'a> Predictor<'a> {
    /// A predictor of the given `(output, model)` pairs, iterated jointly.
    ///
    /// # Errors
    /// [`NarxError::ModelMismatch`] when an output is out of range or predicted twice, a gene
    /// uses a variable outside its model's terminal set, or a model feeds back an output no
    /// model predicts.
    pub fn new(spec: &NarxSpec, models: &[(usize, &'a Model)]) -> Result<Predictor<'a>, NarxError> {
        let genes: Vec<_> = models.iter().map(|&(o, m)| (o, m.genes(), None)).collect();
        let recursion = Recursion::new(spec, &genes)?;
        let params = models.iter().flat_map(|(_, m)| m.parameters()).collect();
        Ok(Predictor {
            recursion,
            params,
            divergence_factor: DEFAULT_DIVERGENCE_FACTOR,
            divergence_bounds: None,
            parallel: true,
        })
    }

    /// A predictor of one output's model (uncoupled, or any model that feeds back only its own
    /// output).
    ///
    /// # Errors
    /// As [`Predictor::new`].
    pub fn single(
        spec: &NarxSpec,
        output: usize,
        model: &'a Model,
    ) -> Result<Predictor<'a>, NarxError> {
        Predictor::new(spec, &[(output, model)])
    }

    /// Sets the divergence factor (see the module docs).
    ///
    /// # Panics
    /// If `factor` is not positive.
    #[track_caller]
    pub fn with_divergence_factor(mut self, factor: f64) -> Predictor<'a> {
        assert!(factor > 0.0, "divergence factor must be > 0, got {factor}");
        self.divergence_factor = factor;
        self
    }

    /// Judges divergence against `bounds` fixed beforehand (usually
    /// [`DivergenceBounds::from_runs`] over the training runs) instead of the range of the runs
    /// predicted; the divergence factor still applies. Without it (the default) the bounds
    /// come from the runs predicted (see the module docs).
    ///
    /// # Errors
    /// [`NarxError::ModelMismatch`] when `bounds` has not one entry per output of the
    /// specification.
    ///
    /// # Examples
    /// A test run that climbs far beyond the training range: judged by its own range the
    /// model's free run never diverges; judged by the training range it does.
    /// ```
    /// use gp_core::{Symbol, Tree};
    /// use mggp::Model;
    /// use mggp::narx::{Channel, Coupling, DivergenceBounds, NarxRun, NarxSpec, Predictor};
    /// let spec = NarxSpec::new(vec![Channel::new("u", [1])], vec![Channel::new("y", [1])],
    ///                          vec![], Coupling::Uncoupled).unwrap();
    /// // y(k) = y(k-1) + u(k-1): an integrator.
    /// let model = Model::new(vec![Tree::leaf(Symbol::Var(0)), Tree::leaf(Symbol::Var(1))],
    ///                        0.0, vec![1.0, 1.0]);
    /// let run = |name: &str, n: usize, step: f64| {
    ///     let u = vec![step; n];
    ///     let y: Vec<f64> = (0..n).map(|k| step * k as f64).collect();
    ///     NarxRun { name: name.into(), inputs: vec![u], outputs: vec![y], constants: vec![] }
    /// };
    /// let train = run("train", 10, 0.1); // y in [0, 0.9]
    /// let test = run("test", 200, 1.0); // y in [0, 199]
    /// let bounds = DivergenceBounds::from_runs(&spec, &[train]).unwrap();
    /// let own = Predictor::single(&spec, 0, &model).unwrap();
    /// assert!(own.simulate(&test).unwrap().values[0].iter().all(|v| v.is_finite()));
    /// let fixed = own.clone().with_divergence_bounds(bounds).unwrap();
    /// assert!(fixed.simulate(&test).unwrap().values[0].iter().any(|v| v.is_nan()));
    /// ```
    pub fn with_divergence_bounds(
        mut self,
        bounds: DivergenceBounds,
    ) -> Result<Predictor<'a>, NarxError> {
        bounds.check_outputs(&self.recursion.spec)?;
        self.divergence_bounds = Some(bounds);
        Ok(self)
    }

    /// The bounds fixed by [`Predictor::with_divergence_bounds`], if any.
    pub fn divergence_bounds(&self) -> Option<&DivergenceBounds> {
        self.divergence_bounds.as_ref()
    }

    /// The `(midpoint, half-width)` per slot for predicting `runs`.
    fn bounds(&self, runs: &[NarxRun]) -> Vec<(f64, f64)> {
        match &self.divergence_bounds {
            // Checked against the specification when set.
            Some(b) => self.recursion.fixed_bounds(b, self.divergence_factor),
            None => self.recursion.bounds(runs, self.divergence_factor),
        }
    }

    /// Whether segments run on rayon (default true; results are identical either way).
    pub fn with_parallel(mut self, parallel: bool) -> Predictor<'a> {
        self.parallel = parallel;
        self
    }

    /// The output channel of each model, in order.
    pub fn outputs(&self) -> Vec<usize> {
        self.recursion.slots.iter().map(|s| s.output).collect()
    }

    /// The largest lag of any model: predictions start at `max_lag`.
    pub fn max_lag(&self) -> usize {
        self.recursion.max_lag
    }

    /// Iterated predictions over horizons `1..=horizon` from every start of `runs` chosen by
    /// `selection` (see [`Starts::new`]); divergence bounds come from `runs` unless fixed by
    /// [`Predictor::with_divergence_bounds`].
    ///
    /// # Errors
    /// A run's validation error, or [`Starts::new`]'s.
    pub fn predict_horizons(
        &self,
        runs: &[NarxRun],
        horizon: usize,
        selection: StartSelection,
    ) -> Result<HorizonPrediction, NarxError> {
        validate_runs(&self.recursion.spec, runs)?;
        let starts = Starts::new(
            runs,
            self.recursion.max_lag,
            horizon,
            selection,
            DEFAULT_BLOCK_LEN,
        )?;
        let bounds = self.bounds(runs);
        let values =
            self.recursion
                .predict_all(runs, &starts, &self.params, &bounds, self.parallel);
        let mut offsets = Vec::with_capacity(starts.segments.len());
        let mut o = 0;
        for s in &starts.segments {
            offsets.push(o);
            o += s.len;
        }
        Ok(HorizonPrediction {
            slots: self.recursion.slots.len(),
            starts,
            values,
            offsets,
        })
    }

    /// The k-step-ahead series of `run` (see the module docs): `values[slot][i]` predicts time
    /// `first + i` with `first = max_lag + k − 1`, from measured outputs up to
    /// `first + i − k`.
    ///
    /// # Errors
    /// A run's validation error, [`NarxError::InvalidConfig`] for `k == 0`, and
    /// [`NarxError::NoData`] when the run is shorter than `max_lag + k`.
    pub fn k_step(&self, run: &NarxRun, k: usize) -> Result<PredictedSeries, NarxError> {
        let runs = std::slice::from_ref(run);
        validate_runs(&self.recursion.spec, runs)?;
        let starts = Starts::new(
            runs,
            self.recursion.max_lag,
            k,
            StartSelection::All,
            DEFAULT_BLOCK_LEN,
        )?;
        let bounds = self.bounds(runs);
        let values =
            self.recursion
                .predict_all(runs, &starts, &self.params, &bounds, self.parallel);
        let m = self.recursion.slots.len();
        let mut series = vec![Vec::with_capacity(starts.total); m];
        let mut base = 0;
        for s in &starts.segments {
            for (slot, out) in series.iter_mut().enumerate() {
                let at = base + ((k - 1) * m + slot) * s.len;
                out.extend_from_slice(&values[at..at + s.len]);
            }
            base += s.len * k * m;
        }
        Ok(PredictedSeries {
            first: self.recursion.max_lag + k - 1,
            outputs: self.outputs(),
            values: series,
        })
    }

    /// One-step-ahead prediction of `run` (the k-step series for `k = 1`).
    ///
    /// # Errors
    /// As [`Predictor::k_step`].
    pub fn one_step(&self, run: &NarxRun) -> Result<PredictedSeries, NarxError> {
        self.k_step(run, 1)
    }

    /// Free-run simulation of `run`: measured outputs only before `max_lag`, then the models'
    /// own predictions to the end of the run, driven by the measured inputs.
    ///
    /// # Errors
    /// A run's validation error, and [`NarxError::NoData`] when the run has no sample after
    /// `max_lag`.
    pub fn simulate(&self, run: &NarxRun) -> Result<PredictedSeries, NarxError> {
        let runs = std::slice::from_ref(run);
        validate_runs(&self.recursion.spec, runs)?;
        let lag = self.recursion.max_lag;
        if run.len() <= lag {
            return Err(NarxError::NoData {
                reason: format!(
                    "run `{}` has {} samples, a free run needs more than the largest lag {lag}",
                    run.name,
                    run.len()
                ),
            });
        }
        let horizon = run.len() - lag;
        let seg = Segment {
            run: 0,
            first: lag,
            len: 1,
        };
        let m = self.recursion.slots.len();
        let bounds = self.bounds(runs);
        let mut pred = vec![0.0; horizon * m];
        self.recursion.run_segment(
            &mut Workspace::default(),
            run,
            seg,
            horizon,
            &self.params,
            &bounds,
            &mut pred,
            None,
        );
        let values = (0..m)
            .map(|slot| (0..horizon).map(|h| pred[h * m + slot]).collect())
            .collect();
        Ok(PredictedSeries {
            first: lag,
            outputs: self.outputs(),
            values,
        })
    }

    /// Metrics of the k-step series of every run, per model and run: `result[slot][run]`.
    ///
    /// # Errors
    /// As [`Predictor::k_step`].
    pub fn k_step_metrics(
        &self,
        runs: &[NarxRun],
        k: usize,
    ) -> Result<Vec<Vec<crate::narx::metrics::Metrics>>, NarxError> {
        let mut out = vec![Vec::with_capacity(runs.len()); self.recursion.slots.len()];
        for run in runs {
            let s = self.k_step(run, k)?;
            for (slot, o) in out.iter_mut().enumerate() {
                o.push(crate::narx::metrics::Metrics::of(
                    s.measured(run, slot),
                    &s.values[slot],
                ));
            }
        }
        Ok(out)
    }
}
