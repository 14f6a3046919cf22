//! The forward selection path of FROLS: the greedy ERR choice, the explicit orthogonalisation
//! of the chosen column and the downdated scores of the others (see the parent module's docs).

use super::candidates::{CandidateSet, Chunks, State, axpy, dot, moments, project};
use super::{DEPENDENCE_RTOL, EXACT_FIT_RTOL, FrolsConfig, PathStep, StopCriterion};
use crate::narx::error::NarxError;

/// The selection path and the number of dependent candidates at its end.
pub(super) struct Path {
    pub(super) path: Vec<PathStep>,
    pub(super) dependent: usize,
}
/// The forward selection path (module docs).
pub(super) fn select(
    set: &CandidateSet,
    cols: &[&[f64]],
    y: &[f64],
    config: &FrolsConfig,
) -> Result<Path, NarxError> {
    let n = y.len();
    let mut buf = Chunks::new(set);
    let yy = dot(y, y);
    let (norms0, ty0) = moments(set, cols, y, &mut buf);
    if let Some(j) = norms0.iter().position(|v| !v.is_finite()) {
        return Err(NarxError::InvalidConfig {
            name: "degree",
            value: format!("{} (candidate {} overflows)", config.degree, j),
            expected: "a degree whose monomials of the data stay finite: scale the data",
        });
    }
    let tol2 = DEPENDENCE_RTOL * DEPENDENCE_RTOL;
    let mut norms = norms0.clone();
    let mut ty = ty0;
    let mut state = vec![State::Active; set.len()];
    let mut path: Vec<PathStep> = Vec::new();
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut alpha = vec![0.0; set.len()];
    let mut r = y.to_vec();
    let cap = config.max_terms.min(n.saturating_sub(1));
    if yy == 0.0 {
        return Ok(Path { path, dependent: 0 });
    }
    'path: while path.len() < cap {
        // The candidate of largest ERR whose explicit orthogonal part is not negligible.
        let (chosen, q) = loop {
            let mut best: Option<(usize, f64)> = None;
            for j in 0..set.len() {
                if state[j] != State::Active {
                    continue;
                }
                if norms[j] <= tol2 * norms0[j] {
                    state[j] = State::Dependent;
                    continue;
                }
                let err = ty[j] * ty[j] / (norms[j] * yy);
                if best.is_none_or(|(_, b)| err > b) {
                    best = Some((j, err));
                }
            }
            let Some((j, err)) = best else { break 'path };
            if err.is_nan() || err <= 0.0 {
                break 'path;
            }
            let mut w = set.monomial(j).values(cols, n);
            for _ in 0..2 {
                for q in &basis {
                    let a = dot(q, &w);
                    axpy(&mut w, -a, q);
                }
            }
            let ww = dot(&w, &w);
            if ww <= tol2 * norms0[j] {
                state[j] = State::Dependent;
                continue;
            }
            let s = 1.0 / ww.sqrt();
            w.iter_mut().for_each(|v| *v *= s);
            break (j, w);
        };
        state[chosen] = State::Chosen;
        let g = dot(&q, &r);
        axpy(&mut r, -g, &q);
        let rss = dot(&r, &r);
        let esr = rss / yy;
        path.push(PathStep {
            term: set.monomial(chosen),
            err: g * g / yy,
            esr,
            criterion: config
                .criterion
                .information(n, path.len() + 1, rss / n as f64),
        });
        let exact = rss <= EXACT_FIT_RTOL * EXACT_FIT_RTOL * yy;
        let threshold =
            matches!(config.criterion, StopCriterion::ErrThreshold { esr: rho } if esr <= rho);
        if exact || threshold || path.len() == cap {
            break;
        }
        project(set, cols, &q, &state, &mut buf, &mut alpha);
        let qy = dot(&q, y);
        for j in 0..set.len() {
            if state[j] == State::Active {
                norms[j] -= alpha[j] * alpha[j];
                ty[j] -= alpha[j] * qy;
            }
        }
        basis.push(q);
    }
    let dependent = state.iter().filter(|&&s| s == State::Dependent).count();
    Ok(Path { path, dependent })
}
