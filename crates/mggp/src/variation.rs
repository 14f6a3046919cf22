//! Creation and variation of multi-gene individuals (gene lists).
//!
//! Variation events, after Searson's GPTIPS (Searson, Leahy & Willis 2010, "GPTIPS: an open
//! source genetic programming toolbox for multigene symbolic regression") and Table 2 of the
//! paper: *high-level crossover* exchanges whole genes between two parents, *low-level
//! crossover* is subtree crossover between one gene of each, *mutation* is subtree mutation
//! of one gene, plus gene addition, gene deletion and reproduction. Every event keeps an
//! individual valid: 1..=`max_genes` genes, no duplicate genes, every gene within the
//! offspring limits (the tree operators of `gp_core::ops` guarantee the limits for genes
//! derived from genes within them).

use gp_core::init::ptc2_sized;
use gp_core::ops::{subtree_crossover, subtree_mutation};
use gp_core::{PrimitiveSet, Symbol, Tree};
use rand::{Rng, RngExt};

use crate::config::CheckedConfig;

/// The variation event that makes one offspring.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// Genes exchanged between two parents.
    HighLevelCrossover,
    /// Subtree crossover between one gene of each parent.
    LowLevelCrossover,
    /// Subtree mutation of one gene.
    Mutation,
    /// A fresh random gene appended (or replacing one at `max_genes`).
    GeneAddition,
    /// A random gene removed (mutation instead for a single-gene parent).
    GeneDeletion,
    /// The parent copied.
    Reproduction,
    /// One variable of one gene replaced by a weighted sum of its group (the lags of its
    /// channel), `v + 0·w₁ + 0·w₂ …`: the same model with new constants for the coefficient
    /// local search to tune ([`lag_expansion`]).
    LagExpansion,
}

impl Event {
    /// Whether the event needs a second parent.
    pub fn needs_two_parents(self) -> bool {
        matches!(self, Event::HighLevelCrossover | Event::LowLevelCrossover)
    }
}

/// Draws an event with the configured probabilities.
pub fn draw_event<R: Rng + ?Sized>(rng: &mut R, config: &CheckedConfig) -> Event {
    let c = config.config();
    let u: f64 = rng.random();
    let mut acc = 0.0;
    for (p, e) in [
        (c.high_level_crossover, Event::HighLevelCrossover),
        (c.mutation, Event::Mutation),
        (c.gene_addition, Event::GeneAddition),
        (c.gene_deletion, Event::GeneDeletion),
        (c.reproduction, Event::Reproduction),
        (c.lag_expansion, Event::LagExpansion),
    ] {
        acc += p;
        if u < acc {
            return e;
        }
    }
    Event::LowLevelCrossover
}

/// A fresh gene: PTC2 with a target size uniform in `1..=init_max_size` and the
/// initialisation depth limit.
pub fn random_gene<R: Rng + ?Sized>(
    rng: &mut R,
    ps: &PrimitiveSet,
    config: &CheckedConfig,
) -> Tree {
    let c = config.config();
    ptc2_sized(rng, ps, 1, c.init_max_size, c.init_max_depth)
}

/// A fresh individual: a number of genes uniform in `1..=max_genes`, duplicates removed.
pub fn random_individual<R: Rng + ?Sized>(
    rng: &mut R,
    ps: &PrimitiveSet,
    config: &CheckedConfig,
) -> Vec<Tree> {
    let n = rng.random_range(1..=config.config().max_genes);
    dedupe((0..n).map(|_| random_gene(rng, ps, config)).collect())
}

/// Removes repeated genes (structural identity, [`Tree::same_as`]), keeping the first.
pub fn dedupe(genes: Vec<Tree>) -> Vec<Tree> {
    let mut out: Vec<Tree> = Vec::with_capacity(genes.len());
    for g in genes {
        if !out.iter().any(|o| o.same_as(&g)) {
            out.push(g);
        }
    }
    out
}

/// Applies `event` to parent `a` (and `b` for crossovers) and returns the offspring's genes.
pub fn vary<R: Rng + ?Sized>(
    rng: &mut R,
    event: Event,
    a: &[Tree],
    b: &[Tree],
    ps: &PrimitiveSet,
    config: &CheckedConfig,
) -> Vec<Tree> {
    let limits = config.limits();
    let max_genes = config.config().max_genes;
    let mut child: Vec<Tree> = a.to_vec();
    match event {
        Event::HighLevelCrossover => {
            // Each gene of either parent takes part with probability ½; at least one of `a`.
            let mut from_a: Vec<bool> = a.iter().map(|_| rng.random_bool(0.5)).collect();
            if !from_a.iter().any(|&x| x) {
                from_a[rng.random_range(0..a.len())] = true;
            }
            child = a
                .iter()
                .zip(&from_a)
                .filter(|(_, out)| !**out)
                .map(|(g, _)| g.clone())
                .collect();
            child.extend(b.iter().filter(|_| rng.random_bool(0.5)).cloned());
            child = dedupe(child);
            while child.len() > max_genes {
                child.remove(rng.random_range(0..child.len()));
            }
            if child.is_empty() {
                child = a.to_vec();
            }
        }
        Event::LowLevelCrossover => {
            let i = rng.random_range(0..a.len());
            let j = rng.random_range(0..b.len());
            child[i] = subtree_crossover(rng, &a[i], &b[j], &limits).0;
        }
        Event::Mutation => mutate(rng, &mut child, ps, config),
        Event::GeneAddition => {
            let fresh = random_gene(rng, ps, config);
            if child.len() < max_genes {
                child.push(fresh);
            } else {
                let i = rng.random_range(0..child.len());
                child[i] = fresh;
            }
        }
        Event::GeneDeletion => {
            if child.len() > 1 {
                child.remove(rng.random_range(0..child.len()));
            } else {
                mutate(rng, &mut child, ps, config);
            }
        }
        Event::Reproduction => {}
        Event::LagExpansion => {
            let i = rng.random_range(0..child.len());
            child[i] = lag_expansion(rng, &child[i], ps, &limits);
        }
    }
    dedupe(child)
}

/// Replaces one variable of `tree` that has a group of at least two (the lags of one
/// channel, [`PrimitiveSet::group_of`]) by `v + 0·w₁ + 0·w₂ + …` over the other members in
/// index order: a filter of the channel whose coefficients start where they change nothing,
/// so the coefficient local search ([`crate::LocalSearch`]) can move them. The tree is
/// returned unchanged when no variable has such a group or the sum breaks `limits`.
///
/// # Examples
/// ```
/// use gp_core::{Limits, PrimitiveSet, Symbol, Tree, rng::stream};
/// use mggp::variation::lag_expansion;
/// let ps = PrimitiveSet::new(["y1", "y2", "m"]).with_group(0, 0).with_group(1, 0);
/// let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(2), Symbol::Mul]).unwrap();
/// let limits = Limits { max_depth: 7, max_size: 31 };
/// let e = lag_expansion(&mut stream(1, &[]), &t, &ps, &limits);
/// let text = gp_core::text::to_infix(&e, &ps);
/// assert_eq!(text, "(y1 + 0 * y2) * m");
/// ```
pub fn lag_expansion<R: Rng + ?Sized>(
    rng: &mut R,
    tree: &Tree,
    ps: &PrimitiveSet,
    limits: &gp_core::Limits,
) -> Tree {
    let sites: Vec<(usize, Vec<u16>)> = tree
        .symbols()
        .enumerate()
        .filter_map(|(i, s)| match s {
            Symbol::Var(v) => {
                let group = ps.group_of(v);
                (group.len() > 1).then_some((i, group))
            }
            _ => None,
        })
        .collect();
    if sites.is_empty() {
        return tree.clone();
    }
    let (at, group) = &sites[rng.random_range(0..sites.len())];
    let Symbol::Var(v) = tree.nodes()[*at].symbol() else {
        unreachable!("sites are variables")
    };
    let mut sum = vec![Symbol::Var(v)];
    for &w in group.iter().filter(|&&w| w != v) {
        sum.extend([Symbol::Const(0.0), Symbol::Var(w), Symbol::Mul, Symbol::Add]);
    }
    let filter = Tree::from_postfix(&sum).expect("a valid sum");
    let out = tree.replace_subtree(*at, &filter);
    if limits.admits(&out) {
        out
    } else {
        tree.clone()
    }
}

fn mutate<R: Rng + ?Sized>(
    rng: &mut R,
    genes: &mut [Tree],
    ps: &PrimitiveSet,
    config: &CheckedConfig,
) {
    let i = rng.random_range(0..genes.len());
    genes[i] = subtree_mutation(rng, &genes[i], ps, &config.limits());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::MggpConfig;
    use gp_core::rng::stream;
    use gp_core::{ConstantSpec, Symbol};
    use proptest::prelude::*;

    fn ps() -> PrimitiveSet {
        PrimitiveSet::new(["a", "b", "c"])
            .with_functions(&[
                Symbol::Add,
                Symbol::Sub,
                Symbol::Mul,
                Symbol::Aq,
                Symbol::Sin,
            ])
            .with_constants(ConstantSpec {
                weight: 0.5,
                low: -1.0,
                high: 1.0,
            })
            .with_group(0, 0)
            .with_group(1, 0)
    }

    fn check_valid(genes: &[Tree], config: &CheckedConfig) -> Result<(), TestCaseError> {
        let limits = config.limits();
        prop_assert!(!genes.is_empty() && genes.len() <= config.config().max_genes);
        for (i, g) in genes.iter().enumerate() {
            prop_assert!(g.validate().is_ok());
            prop_assert!(
                limits.admits(g),
                "gene {} size {} depth {}",
                i,
                g.len(),
                g.depth()
            );
            prop_assert!(g.variables().iter().all(|&v| v < 3));
            prop_assert!(
                !genes[..i].iter().any(|o| o.same_as(g)),
                "duplicate gene {}",
                i
            );
        }
        Ok(())
    }

    fn arb_config() -> impl Strategy<Value = CheckedConfig> {
        (1usize..9, 1usize..6, 0usize..4, 1usize..16, 0usize..20).prop_map(
            |(max_genes, init_depth, extra_depth, init_size, extra_size)| {
                MggpConfig {
                    max_genes,
                    init_max_depth: init_depth,
                    max_depth: init_depth + extra_depth,
                    init_max_size: init_size,
                    max_gene_size: init_size + extra_size,
                    ..MggpConfig::default()
                }
                .validate()
                .unwrap()
            },
        )
    }

    const EVENTS: [Event; 7] = [
        Event::HighLevelCrossover,
        Event::LowLevelCrossover,
        Event::Mutation,
        Event::GeneAddition,
        Event::GeneDeletion,
        Event::Reproduction,
        Event::LagExpansion,
    ];

    proptest! {
        #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]
        #[test]
        fn variation_keeps_individuals_valid(config in arb_config(), seed in any::<u64>(), steps in 1usize..12) {
            let ps = ps();
            let mut rng = stream(seed, &[]);
            let mut pool: Vec<Vec<Tree>> = (0..4).map(|_| random_individual(&mut rng, &ps, &config)).collect();
            for p in &pool {
                check_valid(p, &config)?;
            }
            for s in 0..steps {
                let event = EVENTS[rng.random_range(0..EVENTS.len())];
                let a = rng.random_range(0..pool.len());
                let b = rng.random_range(0..pool.len());
                let child = vary(&mut rng, event, &pool[a], &pool[b], &ps, &config);
                check_valid(&child, &config)?;
                pool[s % 4] = child;
            }
        }
    }

    #[test]
    fn event_frequencies_follow_the_configuration() {
        let config = MggpConfig {
            gene_addition: 0.05,
            reproduction: 0.1,
            ..MggpConfig::default()
        }
        .validate()
        .unwrap();
        let mut rng = stream(3, &[]);
        let n = 20_000;
        let mut counts = [0usize; 7];
        for _ in 0..n {
            let e = draw_event(&mut rng, &config);
            counts[EVENTS.iter().position(|&x| x == e).unwrap()] += 1;
        }
        let freq = |i: usize| counts[i] as f64 / n as f64;
        // Binomial standard deviation is at most 0.0035 here: allow 5 of them.
        for (i, want) in [
            (0, 0.2),
            (1, 0.51),
            (2, 0.14),
            (3, 0.05),
            (4, 0.0),
            (5, 0.1),
            (6, 0.0),
        ] {
            assert!(
                (freq(i) - want).abs() < 0.018,
                "event {i}: {} vs {want}",
                freq(i)
            );
        }
    }

    #[test]
    fn high_level_crossover_mixes_genes_of_both_parents() {
        let config = MggpConfig::default().validate().unwrap();
        let leaf = |v| Tree::leaf(Symbol::Var(v));
        let a = vec![leaf(0), leaf(1)];
        let b = vec![leaf(2)];
        let mut saw_mix = false;
        let mut rng = stream(11, &[]);
        for _ in 0..64 {
            let c = vary(&mut rng, Event::HighLevelCrossover, &a, &b, &ps(), &config);
            assert!(c.iter().all(|g| a.contains(g) || b.contains(g)));
            saw_mix |= c.contains(&b[0]) && c.iter().any(|g| a.contains(g));
        }
        assert!(saw_mix);
    }

    proptest! {
        #[test]
        fn lag_expansion_keeps_every_value_and_the_limits(seed in any::<u64>(), x in prop::collection::vec(-3.0f64..3.0, 3)) {
            // The coefficients start at 0: the expanded gene computes what the gene did.
            let ps = ps();
            let config = MggpConfig::default().validate().unwrap();
            let mut rng = stream(seed, &[]);
            let gene = random_gene(&mut rng, &ps, &config);
            let e = lag_expansion(&mut rng, &gene, &ps, &config.limits());
            prop_assert!(config.limits().admits(&e));
            let (a, b) = (gp_core::eval_row(&gene, &x), gp_core::eval_row(&e, &x));
            prop_assert!(a.to_bits() == b.to_bits() || (a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} {b}");
            let vars_in = |t: &Tree, v: u16| t.variables().contains(&v);
            if !e.same_as(&gene) {
                // Only group 0 (variables 0 and 1) expands, and into both of its members.
                prop_assert!(vars_in(&e, 0) && vars_in(&e, 1));
            }
        }
    }

    #[test]
    fn lag_expansion_leaves_trees_without_groups_alone() {
        let ps = PrimitiveSet::new(["a", "b"]);
        let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Add]).unwrap();
        let limits = MggpConfig::default().validate().unwrap().limits();
        assert!(lag_expansion(&mut stream(1, &[]), &t, &ps, &limits).same_as(&t));
        // Nor does it break the size limit.
        let ps = ps.with_group(0, 0).with_group(1, 0);
        let tight = gp_core::Limits {
            max_depth: 7,
            max_size: 3,
        };
        assert!(lag_expansion(&mut stream(1, &[]), &t, &ps, &tight).same_as(&t));
    }

    #[test]
    fn dedupe_keeps_first_occurrences() {
        let leaf = |v| Tree::leaf(Symbol::Var(v));
        assert_eq!(
            dedupe(vec![leaf(1), leaf(0), leaf(1), leaf(0), leaf(2)]),
            vec![leaf(1), leaf(0), leaf(2)]
        );
    }
}
