//! The choice of one model from the final front ([`SelectionRule`], [`choose`]).

use serde::{Deserialize, Serialize};

use super::{FrontMember, Origin};

/// How one model is chosen from the final front.
///
/// Every rule reads the validation errors of the members when validation runs were given, the
/// training errors otherwise; non-finite errors never win while a finite one exists. Before
/// any rule, a member whose prediction diverges where another member's does not (any of its
/// scores infinite or NaN, training or validation, that is finite for some other member) is
/// left out while a member remains whose every score is finite: such a model free-runs
/// through the training record but blows up from other starts, and did on the test record
/// of Cascaded Tanks (a FROLS hybrid with weights of −233 and −798, chosen by its free run).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectionRule {
    /// The simplest member whose P-step error ([`FrontMember::horizon_theil`]: the mean over
    /// runs of Theil's coefficient of the `horizon`-step-ahead prediction, the paper's metric)
    /// is within [`PARSIMONY_TOLERANCE`] of the lowest.
    ///
    /// Why not the objective itself: eq. 4 averages horizons 1..P, and near the low-error end
    /// of a front it rewards members that are better a few steps ahead and worse at the full
    /// horizon; and the error falls by fractions of a percent while the complexity doubles,
    /// gains fitted to the training runs rather than to the system. On the crane simulation
    /// plan, in six evolutions scored on 80 runs with fresh inputs, this rule always chose an
    /// uncoupled position model better than ARX at 20 steps;
    /// [`SelectionRule::ParsimoniousHorizonMse`] chose a worse one in two (see the bench
    /// records of 2026-12-14).
    #[default]
    Parsimonious,
    /// The simplest member whose horizon MSE (eq. 4) is within
    /// [`HORIZON_MSE_PARSIMONY_TOLERANCE`] of the lowest.
    ParsimoniousHorizonMse,
    /// The simplest member whose free-run (simulation) RMS is within
    /// [`PARSIMONY_TOLERANCE`] of the lowest: the rule for data scored by simulation, such as
    /// the nonlinear benchmarks (Cascaded Tanks). Falls back to
    /// [`SelectionRule::Parsimonious`] when every free run diverges.
    ParsimoniousFreeRun,
    /// Lowest horizon MSE, ties to the lower complexity.
    LowestValidationError,
    /// The knee of the (training horizon MSE, complexity) front (`pareto::knee_point_2d`).
    Knee,
}

/// Relative tolerance of [`SelectionRule::Parsimonious`] on the P-step Theil coefficient (and
/// of [`SelectionRule::ParsimoniousFreeRun`] on the free-run RMS): 1 %, about the 2 % of
/// [`HORIZON_MSE_PARSIMONY_TOLERANCE`] on a squared error.
pub const PARSIMONY_TOLERANCE: f64 = 0.01;

/// Relative tolerance of [`SelectionRule::ParsimoniousHorizonMse`] on the horizon MSE: 2 %.
pub const HORIZON_MSE_PARSIMONY_TOLERANCE: f64 = 0.02;

/// Applies a [`SelectionRule`] to a front (non-finite errors never win while a finite one
/// exists); `0` for an empty front.
///
/// # Examples
/// ```
/// use mggp::narx::identify::{FrontMember, Origin, SelectionRule, choose};
/// use mggp::Model;
/// use gp_core::{Symbol, Tree};
/// let member = |complexity: usize, theil: f64| FrontMember {
///     model: Model::new(vec![Tree::leaf(Symbol::Var(0)); complexity], 0.0, vec![1.0; complexity]),
///     complexity,
///     one_step_mse: 0.0,
///     horizon_mse: theil * theil,
///     validation_horizon_mse: None,
///     horizon_theil: theil,
///     validation_horizon_theil: None,
///     free_run_rms: f64::INFINITY,
///     validation_free_run_rms: None,
///     origin: Origin::Evolved,
/// };
/// let front = [member(1, 0.30), member(3, 0.1005), member(9, 0.1000)];
/// assert_eq!(choose(&front, SelectionRule::Parsimonious), 1); // within 1 % of the lowest
/// assert_eq!(choose(&front, SelectionRule::LowestValidationError), 2);
/// ```
pub fn choose<M>(front: &[FrontMember<M>], rule: SelectionRule) -> usize {
    let scores = |m: &FrontMember<M>| {
        [
            Some(m.horizon_mse),
            Some(m.horizon_theil),
            Some(m.free_run_rms),
            m.validation_horizon_mse,
            m.validation_horizon_theil,
            m.validation_free_run_rms,
        ]
    };
    // The scores some member has finite: diverging there is a flaw, not the data's lot.
    let mut attainable = [false; 6];
    for m in front {
        for (a, s) in attainable.iter_mut().zip(scores(m)) {
            *a |= s.is_some_and(f64::is_finite);
        }
    }
    let sound: Vec<usize> = (0..front.len())
        .filter(|&i| {
            scores(&front[i])
                .iter()
                .zip(attainable)
                .all(|(s, a)| !a || s.is_some_and(f64::is_finite))
        })
        .collect();
    let members: Vec<usize> = if sound.is_empty() {
        (0..front.len()).collect()
    } else {
        sound
    };
    choose_among(front, &members, rule)
}

/// [`choose`] among `members` (indices into `front`, not empty unless `front` is).
fn choose_among<M>(front: &[FrontMember<M>], members: &[usize], rule: SelectionRule) -> usize {
    let finite = |e: f64| if e.is_finite() { e } else { f64::INFINITY };
    let mse = |m: &FrontMember<M>| finite(m.validation_horizon_mse.unwrap_or(m.horizon_mse));
    let theil = |m: &FrontMember<M>| finite(m.validation_horizon_theil.unwrap_or(m.horizon_theil));
    let free = |m: &FrontMember<M>| finite(m.validation_free_run_rms.unwrap_or(m.free_run_rms));
    let lowest = |key: &dyn Fn(&FrontMember<M>) -> f64| {
        members
            .iter()
            .copied()
            .min_by(|&a, &b| {
                key(&front[a])
                    .total_cmp(&key(&front[b]))
                    .then(front[a].complexity.cmp(&front[b].complexity))
            })
            .unwrap_or(0)
    };
    let parsimonious = |key: &dyn Fn(&FrontMember<M>) -> f64, tolerance: f64| {
        let best = key(front.get(lowest(key))?);
        if !best.is_finite() {
            return None;
        }
        members
            .iter()
            .copied()
            .filter(|&i| key(&front[i]) <= best * (1.0 + tolerance))
            .min_by(|&a, &b| {
                front[a]
                    .complexity
                    .cmp(&front[b].complexity)
                    .then(key(&front[a]).total_cmp(&key(&front[b])))
            })
    };
    // A front whose P-step errors all diverge (or whose runs are all shorter than the
    // horizon) falls back to the horizon MSE.
    let by_theil = || {
        parsimonious(&theil, PARSIMONY_TOLERANCE)
            .or_else(|| parsimonious(&mse, HORIZON_MSE_PARSIMONY_TOLERANCE))
            .unwrap_or_else(|| lowest(&mse))
    };
    match rule {
        SelectionRule::LowestValidationError => lowest(&mse),
        SelectionRule::Parsimonious => by_theil(),
        SelectionRule::ParsimoniousFreeRun => {
            parsimonious(&free, PARSIMONY_TOLERANCE).unwrap_or_else(by_theil)
        }
        SelectionRule::ParsimoniousHorizonMse => {
            parsimonious(&mse, HORIZON_MSE_PARSIMONY_TOLERANCE).unwrap_or_else(|| lowest(&mse))
        }
        SelectionRule::Knee => {
            let finite_members: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&i| front[i].horizon_mse.is_finite())
                .collect();
            let points: Vec<[f64; 2]> = finite_members
                .iter()
                .map(|&i| [front[i].horizon_mse, front[i].complexity as f64])
                .collect();
            match pareto::knee_point_2d(&points) {
                Some(k) => finite_members[k],
                None => lowest(&|m: &FrontMember<M>| finite(m.horizon_mse)),
            }
        }
    }
}

/// The index of the member of `front` that serves as the partner of the other outputs' later
/// identifications in [`super::identify_system`]: `chosen` if that member is evolved, else
/// the member `rule` chooses among the evolved ones (`chosen` when none is). A FROLS
/// candidate or hybrid has 30-odd genes, and a partner is predicted at every step of every
/// candidate of the next evolution: on a paper-size crane pair a 38-gene sway partner made
/// the last position evolution 51 % slower.
///
/// # Examples
/// ```
/// use mggp::narx::identify::{FrontMember, Origin, SelectionRule, partner_index};
/// use mggp::Model;
/// use gp_core::{Symbol, Tree};
/// let member = |complexity: usize, theil: f64, origin: Origin| FrontMember {
///     model: Model::new(vec![Tree::leaf(Symbol::Var(0)); complexity], 0.0, vec![1.0; complexity]),
///     complexity,
///     one_step_mse: 0.0,
///     horizon_mse: theil * theil,
///     validation_horizon_mse: None,
///     horizon_theil: theil,
///     validation_horizon_theil: None,
///     free_run_rms: f64::INFINITY,
///     validation_free_run_rms: None,
///     origin,
/// };
/// let front = [member(1, 0.3, Origin::Evolved), member(4, 0.2, Origin::Evolved),
///              member(30, 0.1, Origin::Hybrid)];
/// assert_eq!(partner_index(&front, 2, SelectionRule::Parsimonious), 1);
/// assert_eq!(partner_index(&front, 0, SelectionRule::Parsimonious), 0);
/// ```
pub fn partner_index<M: Clone>(
    front: &[FrontMember<M>],
    chosen: usize,
    rule: SelectionRule,
) -> usize {
    if front
        .get(chosen)
        .is_none_or(|m| m.origin == Origin::Evolved)
    {
        return chosen;
    }
    let evolved: Vec<usize> = (0..front.len())
        .filter(|&i| front[i].origin == Origin::Evolved)
        .collect();
    if evolved.is_empty() {
        return chosen;
    }
    let members: Vec<FrontMember<M>> = evolved.iter().map(|&i| front[i].clone()).collect();
    evolved[choose(&members, rule)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Model;
    use gp_core::{Symbol, Tree};
    use proptest::prelude::*;

    fn member(complexity: usize, theil: f64, free: f64) -> FrontMember<Model> {
        FrontMember {
            model: Model::new(vec![Tree::leaf(Symbol::Var(0))], 0.0, vec![1.0]),
            complexity,
            one_step_mse: 0.0,
            horizon_mse: theil * theil,
            validation_horizon_mse: None,
            horizon_theil: theil,
            validation_horizon_theil: None,
            free_run_rms: free,
            validation_free_run_rms: None,
            origin: Origin::Evolved,
        }
    }

    const RULES: [SelectionRule; 5] = [
        SelectionRule::Parsimonious,
        SelectionRule::ParsimoniousHorizonMse,
        SelectionRule::ParsimoniousFreeRun,
        SelectionRule::LowestValidationError,
        SelectionRule::Knee,
    ];

    #[test]
    fn a_member_that_diverges_where_others_do_not_is_never_chosen() {
        // The lowest free run, but its P-step prediction diverges on some start.
        let front = [
            member(3, 0.05, 0.50),
            member(9, 0.04, 0.30),
            member(20, f64::INFINITY, 0.10),
        ];
        assert_eq!(choose(&front, SelectionRule::ParsimoniousFreeRun), 1);
        // A NaN validation score counts too.
        let mut front = front;
        front[1].validation_free_run_rms = Some(f64::NAN);
        front[0].validation_free_run_rms = Some(0.6);
        assert_eq!(choose(&front, SelectionRule::ParsimoniousFreeRun), 0);
    }

    #[test]
    fn a_score_no_member_has_finite_is_ignored() {
        // Runs shorter than the horizon: every P-step score is infinite, the free runs decide.
        let front = [member(3, f64::INFINITY, 0.5), member(9, f64::INFINITY, 0.3)];
        assert_eq!(choose(&front, SelectionRule::ParsimoniousFreeRun), 1);
        // Every member diverging somewhere still gives a choice, by the rule alone.
        let front = [member(3, f64::INFINITY, 0.5), member(9, 0.1, f64::INFINITY)];
        assert_eq!(choose(&front, SelectionRule::ParsimoniousFreeRun), 0);
        assert_eq!(choose(&front, SelectionRule::Parsimonious), 1);
    }

    proptest! {
        /// Whatever the rule, the choice is a member whose every score is finite when one
        /// exists, and always an index of the front.
        #[test]
        fn the_choice_is_sound_when_a_sound_member_exists(
            scores in prop::collection::vec(
                (1usize..40, prop::option::of(1e-3f64..1.0), prop::option::of(1e-3f64..1.0)),
                1..12,
            ),
        ) {
            let front: Vec<FrontMember<Model>> = scores
                .iter()
                .map(|&(c, t, f)| member(c, t.unwrap_or(f64::INFINITY), f.unwrap_or(f64::NAN)))
                .collect();
            let any_sound = scores.iter().any(|(_, t, f)| t.is_some() && f.is_some());
            for rule in RULES {
                let i = choose(&front, rule);
                prop_assert!(i < front.len());
                if any_sound {
                    prop_assert!(front[i].horizon_theil.is_finite(), "{rule:?}");
                    prop_assert!(front[i].free_run_rms.is_finite(), "{rule:?}");
                }
            }
        }
    }
}
