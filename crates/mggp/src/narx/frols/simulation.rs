//! Forward selection by simulation error (the forward part of SEMP, Piroddi & Spinelli 2003):
//! each step adds the candidate whose one-step least-squares model has the smallest
//! *free-run* error over the training rows (see the parent module's docs).

use rayon::prelude::*;

use super::candidates::{CandidateSet, State, axpy, dot};
use super::select::Path;
use super::{
    DEPENDENCE_RTOL, EXACT_FIT_RTOL, FrolsConfig, Monomial, PathStep, SQRT_FACTOR, StopCriterion,
};
use crate::narx::data::Regressors;
use crate::narx::error::NarxError;
use crate::narx::predict::{DEFAULT_DIVERGENCE_FACTOR, range_floor};
use crate::narx::spec::Term;
use gp_core::functions::psqrt;

/// What the free runs of the selection need from one output's regressor matrix (of a model
/// that feeds back only its own output).
struct Simulator<'a> {
    cols: Vec<&'a [f64]>,
    y: &'a [f64],
    /// `Some(lag)` for a variable that is the output's own lagged value (fed back).
    feedback: Vec<Option<usize>>,
    /// `(first row, rows)` of each run, in row order.
    runs: Vec<(usize, usize)>,
    /// Predictions outside `lo..=hi` count as diverged (the bounds of [`crate::narx::Predictor`]
    /// from the training range).
    lo: f64,
    hi: f64,
    /// Windows of this many rows, each restarted from the measured outputs before it
    /// (`usize::MAX`: one free run per run).
    window: usize,
}

impl<'a> Simulator<'a> {
    fn new(reg: &'a Regressors, window: usize) -> Simulator<'a> {
        let output = reg.spec().output();
        let feedback: Vec<Option<usize>> = reg
            .spec()
            .terms()
            .iter()
            .map(|t| match *t {
                Term::Output { channel, lag } if channel == output => Some(lag),
                _ => None,
            })
            .collect();
        let cols = reg.column_refs();
        let y = reg.target();
        let mut runs: Vec<(usize, usize)> = Vec::new();
        for (i, row) in reg.rows().iter().enumerate() {
            match runs.last_mut() {
                Some((first, len)) if reg.rows()[*first].run == row.run => *len += 1,
                _ => runs.push((i, 1)),
            }
        }
        // The measured range of the output: the targets and the own lags, which hold the
        // samples before the first row of each run.
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let own = cols
            .iter()
            .zip(&feedback)
            .filter(|(_, f)| f.is_some())
            .map(|(c, _)| *c);
        for v in own.chain(std::iter::once(y)).flatten() {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        let half = 0.5 * (hi - lo).max(range_floor(lo, hi));
        let mid = 0.5 * (lo + hi);
        let reach = DEFAULT_DIVERGENCE_FACTOR * 2.0 * half;
        Simulator {
            cols,
            y,
            feedback,
            runs,
            lo: mid - reach,
            hi: mid + reach,
            window,
        }
    }

    /// A term split for the free runs: the product of its measured factors (inputs, run
    /// constants) over every row, and its fed-back factors.
    fn compile(&self, m: &Monomial) -> SimTerm {
        let n = self.y.len();
        let mut fixed = vec![1.0; n];
        let mut fed = Vec::new();
        for &v in m.vars() {
            let var = usize::from(v & !SQRT_FACTOR);
            let sqrt = v & SQRT_FACTOR != 0;
            match self.feedback[var] {
                Some(lag) => fed.push(Fed { lag, var, sqrt }),
                None => {
                    for (f, &x) in fixed.iter_mut().zip(self.cols[var]) {
                        *f *= if sqrt { psqrt(x) } else { x };
                    }
                }
            }
        }
        SimTerm { fixed, fed }
    }

    /// The sum of squared free-run errors over every row of the model `Σ θᵢ·termᵢ`, each run
    /// started from its measured outputs before its first row (and again at every window);
    /// infinity when a prediction is not finite or leaves the divergence bounds.
    fn sse(&self, terms: &[&SimTerm], theta: &[f64], yhat: &mut Vec<f64>) -> f64 {
        let mut sse = 0.0;
        for &(first, len) in &self.runs {
            yhat.clear();
            // Rows since the start of the current window.
            let mut s = 0;
            for t in 0..len {
                let i = first + t;
                if s == self.window {
                    s = 0;
                }
                let mut pred = 0.0;
                for (term, &c) in terms.iter().zip(theta) {
                    let mut p = term.fixed[i];
                    for f in &term.fed {
                        let x = if s >= f.lag {
                            yhat[t - f.lag]
                        } else {
                            self.cols[f.var][i]
                        };
                        p *= if f.sqrt { psqrt(x) } else { x };
                    }
                    pred += c * p;
                }
                if !(pred >= self.lo && pred <= self.hi) {
                    return f64::INFINITY;
                }
                yhat.push(pred);
                let e = self.y[i] - pred;
                sse += e * e;
                s += 1;
            }
        }
        sse
    }
}

/// A fed-back factor of a term: the output `lag` rows back (variable `var` when measured),
/// or its root.
struct Fed {
    lag: usize,
    var: usize,
    sqrt: bool,
}

/// A term of a candidate model as [`Simulator::sse`] reads it.
struct SimTerm {
    fixed: Vec<f64>,
    fed: Vec<Fed>,
}

/// The orthonormal basis of the chosen terms' columns with `R` and `Qᵀy`, so that a
/// candidate's least-squares model costs one orthogonalisation and a triangular solve.
struct Basis {
    q: Vec<Vec<f64>>,
    /// `r[j]` is column `j` of `R` (length `j + 1`).
    r: Vec<Vec<f64>>,
    qy: Vec<f64>,
}

/// A candidate orthogonalised against the basis: its column of `R`, unit vector and `q·y`.
struct Orthogonal {
    r: Vec<f64>,
    q: Vec<f64>,
    qy: f64,
}

impl Basis {
    /// Orthogonalises `c` (modified Gram–Schmidt, twice) and projects the target `y` on it;
    /// `None` when it is dependent on the basis (`‖w‖ ≤ DEPENDENCE_RTOL·‖c‖`).
    fn orthogonalise(&self, mut w: Vec<f64>, y: &[f64]) -> Option<Orthogonal> {
        let cc = dot(&w, &w);
        let mut r = vec![0.0; self.q.len() + 1];
        for _ in 0..2 {
            for (k, q) in self.q.iter().enumerate() {
                let a = dot(q, &w);
                axpy(&mut w, -a, q);
                r[k] += a;
            }
        }
        let ww = dot(&w, &w);
        // Also refuses a NaN norm.
        if ww.partial_cmp(&(DEPENDENCE_RTOL * DEPENDENCE_RTOL * cc))
            != Some(std::cmp::Ordering::Greater)
        {
            return None;
        }
        let norm = ww.sqrt();
        w.iter_mut().for_each(|v| *v /= norm);
        r[self.q.len()] = norm;
        let qy = dot(&w, y);
        Some(Orthogonal { r, q: w, qy })
    }

    /// The least-squares coefficients of the basis' terms plus `extra` (back substitution
    /// of `R θ = Qᵀy`).
    fn solve(&self, extra: Option<&Orthogonal>) -> Vec<f64> {
        let k = self.q.len() + usize::from(extra.is_some());
        let col = |j: usize| -> &[f64] {
            match extra {
                Some(o) if j == self.q.len() => &o.r,
                _ => &self.r[j],
            }
        };
        let mut theta: Vec<f64> = self.qy.clone();
        theta.extend(extra.map(|o| o.qy));
        for j in (0..k).rev() {
            theta[j] /= col(j)[j];
            let t = theta[j];
            for (i, rij) in col(j)[..j].iter().enumerate() {
                theta[i] -= rij * t;
            }
        }
        theta
    }

    fn push(&mut self, o: Orthogonal) {
        self.qy.push(o.qy);
        self.r.push(o.r);
        self.q.push(o.q);
    }
}

/// The forward path by simulation error (parent module docs, "Selection by simulation
/// error"): at each step every active candidate is added in turn to the chosen terms, the
/// one-step least-squares coefficients of the enlarged set are computed, and the set is run
/// free over the training rows; the candidate of smallest free-run error is chosen (ties: the
/// first in candidate order). Candidates are scored in parallel, the choice made in candidate
/// order, so the path does not depend on the thread count.
pub(super) fn select_by_simulation(
    set: &CandidateSet,
    reg: &Regressors,
    config: &FrolsConfig,
) -> Result<Path, NarxError> {
    let output = reg.spec().output();
    if let Some(other) = reg.spec().terms().iter().find_map(|t| match *t {
        Term::Output { channel, .. } if channel != output => Some(channel),
        _ => None,
    }) {
        // Run free alone, a coupled model would read the other output from the data, and a
        // pair chosen that way can diverge when iterated jointly (it did on the crane plan).
        return Err(NarxError::InvalidConfig {
            name: "score",
            value: format!(
                "simulation_error for output {output}, whose regressors hold lags of output {other}"
            ),
            expected: "an uncoupled specification (each output's model feeds back only its own \
                       output), or the one-step ERR score for coupled models",
        });
    }
    let sim = Simulator::new(reg, config.simulation_window.unwrap_or(usize::MAX));
    let cols = &sim.cols;
    let y = sim.y;
    let n = y.len();
    let yy = dot(y, y);
    let monomials: Vec<Monomial> = (0..set.len()).map(|j| set.monomial(j)).collect();
    if let Some(j) = monomials
        .iter()
        .position(|m| m.values(cols, n).iter().any(|v| !v.is_finite()))
    {
        return Err(NarxError::InvalidConfig {
            name: "degree",
            value: format!("{} (candidate {} overflows)", config.degree, j),
            expected: "a degree whose monomials of the data stay finite: scale the data",
        });
    }
    let mut state = vec![State::Active; set.len()];
    let mut basis = Basis {
        q: Vec::new(),
        r: Vec::new(),
        qy: Vec::new(),
    };
    // The chosen terms, split for the free runs.
    let mut compiled: Vec<SimTerm> = Vec::new();
    let mut path: Vec<PathStep> = Vec::new();
    let cap = config.max_terms.min(n.saturating_sub(1));
    // The empty model predicts 0 at every row: its free-run error is ‖y‖².
    let mut previous = yy;
    if yy == 0.0 {
        return Ok(Path { path, dependent: 0 });
    }
    while path.len() < cap {
        let scored: Vec<Option<(f64, Orthogonal)>> = (0..set.len())
            .into_par_iter()
            .map(|j| {
                if state[j] != State::Active {
                    return None;
                }
                let o = basis.orthogonalise(monomials[j].values(cols, n), y)?;
                let theta = basis.solve(Some(&o));
                let own = sim.compile(&monomials[j]);
                let terms: Vec<&SimTerm> = compiled.iter().chain(std::iter::once(&own)).collect();
                let sse = sim.sse(&terms, &theta, &mut Vec::with_capacity(n));
                Some((sse, o))
            })
            .collect();
        let mut best: Option<(usize, f64)> = None;
        for (j, s) in scored.iter().enumerate() {
            match s {
                None if state[j] == State::Active => state[j] = State::Dependent,
                Some((sse, _)) if best.is_none_or(|(_, b)| *sse < b) => best = Some((j, *sse)),
                _ => {}
            }
        }
        let Some((j, sse)) = best else { break };
        if !sse.is_finite() {
            break;
        }
        let Some(Some((_, o))) = scored.into_iter().nth(j) else {
            unreachable!("the best candidate was scored")
        };
        state[j] = State::Chosen;
        compiled.push(sim.compile(&monomials[j]));
        basis.push(o);
        let esr = sse / yy;
        path.push(PathStep {
            term: monomials[j].clone(),
            err: (previous - sse) / yy,
            esr,
            criterion: config
                .criterion
                .information(n, path.len() + 1, sse / n as f64),
        });
        previous = sse;
        let exact = sse <= EXACT_FIT_RTOL * EXACT_FIT_RTOL * yy;
        let threshold =
            matches!(config.criterion, StopCriterion::ErrThreshold { esr: rho } if esr <= rho);
        if exact || threshold {
            break;
        }
    }
    let dependent = state.iter().filter(|&&s| s == State::Dependent).count();
    Ok(Path { path, dependent })
}

#[cfg(test)]
mod tests {
    use super::super::{FrolsConfig, TermScore, fit_frols_output, least_squares_on, model_of};
    use super::*;
    use crate::narx::data::NarxRun;
    use crate::narx::predict::Predictor;
    use crate::narx::spec::{Channel, Coupling, NarxSpec};
    use proptest::prelude::*;

    fn spec() -> NarxSpec {
        NarxSpec::new(
            vec![Channel::new("u", 1..=2)],
            vec![Channel::new("y", 1..=2)],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap()
    }

    /// Two runs of a stable bilinear system with a deterministic wiggle as noise.
    fn runs(seed: u64) -> Vec<NarxRun> {
        (0..2)
            .map(|r| {
                let n = 120 + 17 * r;
                let u: Vec<f64> = (0..n)
                    .map(|k| {
                        (((k as u64 * 7919 + seed * 104_729 + r as u64) % 97) as f64) / 48.5 - 1.0
                    })
                    .collect();
                let mut y = vec![0.1 * r as f64; n];
                for k in 2..n {
                    y[k] = 0.5 * y[k - 1] - 0.2 * y[k - 2]
                        + 0.4 * u[k - 1]
                        + 0.1 * u[k - 1] * y[k - 1]
                        + 0.01 * (((k * 31) % 7) as f64 - 3.0);
                }
                NarxRun {
                    name: format!("r{r}"),
                    inputs: vec![u],
                    outputs: vec![y],
                    constants: vec![],
                }
            })
            .collect()
    }

    #[test]
    fn a_candidate_s_coefficients_are_the_least_squares_ones() {
        let runs = runs(1);
        let reg = Regressors::build(&spec(), 0, &runs).unwrap();
        let cols = reg.column_refs();
        let set = CandidateSet::new(cols.len(), 2, true);
        let n = reg.len();
        let mut basis = Basis {
            q: Vec::new(),
            r: Vec::new(),
            qy: Vec::new(),
        };
        let mut terms = Vec::new();
        for j in [0, 3, 7, 2] {
            let o = basis
                .orthogonalise(set.monomial(j).values(&cols, n), reg.target())
                .unwrap();
            let theta = basis.solve(Some(&o));
            terms.push(set.monomial(j));
            let (want, _) = least_squares_on(&terms, &cols, reg.target()).unwrap();
            for (a, b) in theta.iter().zip(&want) {
                assert!(
                    (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                    "{theta:?} vs {want:?}"
                );
            }
            basis.push(o);
        }
        // A column dependent on the basis is refused.
        let twice: Vec<f64> = set
            .monomial(3)
            .values(&cols, n)
            .iter()
            .map(|v| 2.0 * v)
            .collect();
        assert!(basis.orthogonalise(twice, reg.target()).is_none());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// Every step's ESR is the free run of the least-squares model of the path so far, as
        /// `Predictor::simulate` runs it (brute force against the selection's own simulator).
        #[test]
        fn the_path_s_errors_are_the_predictor_s_free_runs(
            seed in 0u64..1000,
            degree in 1usize..=3,
            window in prop::option::of(1usize..40),
        ) {
            let runs = runs(seed);
            let spec = spec();
            let config = FrolsConfig {
                degree,
                max_terms: 6,
                criterion: StopCriterion::TermCap,
                score: TermScore::SimulationError,
                simulation_window: window,
                ..FrolsConfig::default()
            };
            let out = fit_frols_output(&spec, &runs, 0, &config.validate().unwrap()).unwrap();
            let reg = Regressors::build(&spec, 0, &runs).unwrap();
            let cols = reg.column_refs();
            let yy = dot(reg.target(), reg.target());
            prop_assert!(!out.path().is_empty());
            // The training runs' bounds, as the selection uses, for every window.
            let bounds = crate::narx::predict::DivergenceBounds::from_runs(&spec, &runs).unwrap();
            for k in 1..=out.path().len() {
                let terms: Vec<Monomial> = out.path()[..k].iter().map(|s| s.term.clone()).collect();
                let (coefs, _) = least_squares_on(&terms, &cols, reg.target()).unwrap();
                let model = model_of(&terms, &coefs);
                let p = Predictor::single(&spec, 0, &model)
                    .unwrap()
                    .with_divergence_bounds(bounds.clone())
                    .unwrap();
                // Each window is the free run of the samples from `lag` before it to its end.
                let lag = p.max_lag();
                let mut sse = 0.0;
                for run in &runs {
                    let rows = run.len() - lag;
                    let w = window.unwrap_or(rows);
                    for start in (0..rows).step_by(w) {
                        let end = (start + w).min(rows) + lag;
                        let part = NarxRun {
                            name: run.name.clone(),
                            inputs: vec![run.inputs[0][start..end].to_vec()],
                            outputs: vec![run.outputs[0][start..end].to_vec()],
                            constants: vec![],
                        };
                        let free = p.simulate(&part).unwrap();
                        for (yh, y) in free.values[0].iter().zip(&part.outputs[0][free.first..]) {
                            sse += (y - yh) * (y - yh);
                        }
                    }
                }
                let esr = out.path()[k - 1].esr;
                prop_assert!((esr - sse / yy).abs() <= 1e-9 * esr.max(1e-12), "step {}: {} vs {}", k, esr, sse / yy);
            }
        }
    }

    #[test]
    fn same_path_at_any_thread_count() {
        let runs = runs(7);
        let config = FrolsConfig {
            max_terms: 8,
            score: TermScore::SimulationError,
            ..FrolsConfig::default()
        }
        .validate()
        .unwrap();
        let fit = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| fit_frols_output(&spec(), &runs, 0, &config).unwrap())
        };
        let (a, b) = (fit(1), fit(3));
        assert_eq!(a.path(), b.path());
        let bits = |m: &crate::Model| {
            m.parameters()
                .iter()
                .map(|w| w.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(a.model()), bits(b.model()));
    }
}
