//! The physics individuals: genes read off the crane's equations of motion (eqs. 7–9),
//! put into the initial population so the search starts in the plant's basin
//! ([`crate::IdentifySettings::physics_individual`]).

use gp_core::{Symbol, Tree};
use mggp::narx::Term;

use crate::error::PredictorError;
use crate::runs::{channel, narx_spec};
use crate::terminals::{Output, TerminalConfig};

/// An individual for the initial population from the equations of motion (eqs. 7–9),
/// linearised but for the sway's cubic term and discretised by central differences at
/// `k − 1`:
///
/// * trolley: `M ẍ = u − F_fr + m g α` gives the genes `x(k-1)`, `x(k-2)`, `u(k-d)`,
///   `u(k-d-1)` (`d` the smallest input lag), `m·α(k-1)` when coupled, and the smoothed
///   Coulomb friction `aq(Δx, Δx)` with `Δx = x(k-1) − x(k-2)`;
/// * rope: `l α̈ = −g α − ẍ` gives `α(k-1)`, `α(k-2)`, `α(k-1)/l`, `ẍ/l` as
///   `(x(k-1) − 2x(k-2) + x(k-3))/l` when coupled, otherwise `u(k-d)/l` and `m·α(k-1)/l`,
///   and `α(k-3)`; and, from the large-angle `g sin α ≈ g (α − α³/6)`, the gene
///   `α(k-1)³/l` (weight about `g·ts²/6`). With it the search starts in the pendulum's basin:
///   on the coupled pair the evolved-only sway error at 20 steps was 6.30–6.68 ×10⁻³ over
///   five seeds, where without it one seed in five ended at 9.45 ×10⁻³
///   (`docs/bench-records/2026-12-25-physics-cubic.md`).
///
/// Only genes whose terminals are in the set are kept, at most `max_genes`; the weights
/// (`2`, `ts²/M`, …) are left to least squares.
///
/// # Errors
/// An invalid terminal set.
///
/// # Examples
/// ```
/// use crane_predictor::physics_individual;
/// use crane_predictor::{Coupling, Output, TerminalConfig};
/// let coupled = TerminalConfig { coupling: Coupling::Coupled, ..TerminalConfig::simulation() };
/// let genes = physics_individual(&coupled, Output::Sway, 8).unwrap();
/// assert!(genes.len() >= 4 && genes.len() <= 8);
/// ```
pub fn physics_individual(
    terminals: &TerminalConfig,
    output: Output,
    max_genes: usize,
) -> Result<Vec<Tree>, PredictorError> {
    let spec = narx_spec(terminals)?;
    let ch = channel(output);
    let layout = spec.regressors(ch);
    let var = |t: Term| layout.index_of(t).map(|v| Symbol::Var(v as u16));
    let y = |c: Output, lag: usize| {
        var(Term::Output {
            channel: channel(c),
            lag,
        })
    };
    let d = terminals.input_lags.iter().copied().min().unwrap_or(1);
    let u = |lag: usize| var(Term::Input { channel: 0, lag });
    // Run constants are `m, g, 1/l, ts` in this order (see `runs::narx_spec`).
    let m = var(Term::Constant { index: 0 });
    let inv_l = var(Term::Constant { index: 2 });
    let (x, a) = (Output::Position, Output::Sway);
    // Postfix programs; a gene with a missing terminal is dropped.
    let genes: Vec<Vec<Option<Symbol>>> = match output {
        Output::Position => vec![
            vec![y(x, 1)],
            vec![y(x, 2)],
            vec![u(d)],
            vec![u(d + 1)],
            vec![m, y(a, 1), Some(Symbol::Mul)],
            vec![
                y(x, 1),
                y(x, 2),
                Some(Symbol::Sub),
                y(x, 1),
                y(x, 2),
                Some(Symbol::Sub),
                Some(Symbol::Aq),
            ],
            vec![y(a, 1)],
        ]
        .into_iter()
        .chain(
            // Without sway lags the load's reaction `m g α` is unseen; what the data show of
            // it on average scales with the load: a mass-proportional damping and input gain.
            y(a, 1)
                .is_none()
                .then(|| {
                    [
                        vec![m, y(x, 1), y(x, 2), Some(Symbol::Sub), Some(Symbol::Mul)],
                        vec![m, u(d), Some(Symbol::Mul)],
                    ]
                })
                .into_iter()
                .flatten(),
        )
        .collect(),
        Output::Sway => vec![
            vec![y(a, 1)],
            vec![y(a, 2)],
            vec![inv_l, y(a, 1), Some(Symbol::Mul)],
            vec![
                inv_l,
                y(x, 1),
                y(x, 2),
                Some(Symbol::Sub),
                y(x, 2),
                y(x, 3),
                Some(Symbol::Sub),
                Some(Symbol::Sub),
                Some(Symbol::Mul),
            ],
            vec![inv_l, u(d), Some(Symbol::Mul)],
            vec![inv_l, m, Some(Symbol::Mul), y(a, 1), Some(Symbol::Mul)],
            vec![y(a, 3)],
            vec![
                inv_l,
                y(a, 1),
                y(a, 1),
                Some(Symbol::Mul),
                y(a, 1),
                Some(Symbol::Mul),
                Some(Symbol::Mul),
            ],
        ],
    };
    let trees = genes
        .into_iter()
        .filter_map(|g| g.into_iter().collect::<Option<Vec<Symbol>>>())
        .filter_map(|g| Tree::from_postfix(&g).ok())
        .take(max_genes)
        .collect();
    Ok(trees)
}
