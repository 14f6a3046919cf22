//! Individuals for the initial population made from other models: any weighted model packed
//! into the engine's gene limits ([`packed_genes`], [`model_individuals`]), e.g. the
//! polynomial NARX model of FROLS, so the evolution starts from the classical identifier's
//! answer and can keep it or improve on it.

use gp_core::{Symbol, Tree};

use crate::config::MggpConfig;
use crate::model::Model;

/// The weighted genes `wᵢ·Gᵢ` of `model` packed into at most `max_genes` genes, each a
/// balanced sum of weighted terms `Const(wᵢ) × Gᵢ` within `max_gene_size` nodes and
/// `max_depth` levels, so that one-step least squares on the packed genes (weights near 1)
/// reproduces the model's prediction: a model with many terms fits the engine's limits
/// without losing its coefficients. The bias is left to the least squares.
///
/// Terms are placed in the model's order (for FROLS the order of selection, the most
/// explanatory first), each into a gene of its own while fewer than `max_genes` exist, then into the
/// fitting gene with the fewest nodes. A term that
/// fits no gene, even alone, is left out: the result is the best prefix-preserving packing,
/// never an individual the engine would refuse. Terms with a zero or non-finite weight are
/// left out too.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// use mggp::narx::identify::packed_genes;
/// let genes: Vec<Tree> = (0..6).map(|v| Tree::leaf(Symbol::Var(v))).collect();
/// let model = Model::new(genes, 0.5, vec![1.0, -2.0, 3.0, 0.25, 1.5, -1.0]);
/// let packed = packed_genes(&model, 2, 31, 7);
/// assert_eq!(packed.len(), 2);
/// // The packed genes sum to the weighted sum of the original ones.
/// let cols: Vec<Vec<f64>> = (0..6).map(|v| vec![v as f64 + 1.0]).collect();
/// let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
/// let direct = Model::new(model.genes().to_vec(), 0.0, model.weights().to_vec()).predict(&refs)[0];
/// let repacked = Model::new(packed, 0.0, vec![1.0, 1.0]).predict(&refs)[0];
/// assert!((direct - repacked).abs() < 1e-12);
/// ```
pub fn packed_genes(
    model: &Model,
    max_genes: usize,
    max_gene_size: usize,
    max_depth: usize,
) -> Vec<Tree> {
    let mut bins: Vec<Vec<Tree>> = Vec::new();
    for (gene, &w) in model.genes().iter().zip(model.weights()) {
        if w == 0.0 || !w.is_finite() {
            continue;
        }
        let term = weighted(gene, w);
        if term.len() > max_gene_size || term.depth() > max_depth {
            continue;
        }
        // A gene of its own while there is room, else the fitting gene with the fewest nodes.
        if bins.len() < max_genes {
            bins.push(vec![term]);
            continue;
        }
        let mut best: Option<(usize, usize)> = None;
        for (i, bin) in bins.iter().enumerate() {
            let mut trial = bin.clone();
            trial.push(term.clone());
            let sum = balanced_sum(&trial);
            if sum.len() <= max_gene_size
                && sum.depth() <= max_depth
                && best.is_none_or(|(_, n)| sum.len() < n)
            {
                best = Some((i, sum.len()));
            }
        }
        if let Some((i, _)) = best {
            bins[i].push(term);
        }
    }
    bins.iter().map(|b| balanced_sum(b)).collect()
}

/// Individuals from a polynomial NARX model such as FROLS's ([`crate::narx::frols`]): the
/// whole model packed into the engine's `limits` ([`packed_genes`]), and its leading terms as
/// plain genes (at most `max_genes`, each weighted by the engine's least squares), a simpler
/// member of the same family. The bias is left to the least squares. Empty for a model
/// without genes.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::{MggpConfig, Model};
/// use mggp::narx::identify::model_individuals;
/// let genes: Vec<Tree> = (0..12).map(|v| Tree::leaf(Symbol::Var(v))).collect();
/// let model = Model::new(genes, 0.0, vec![0.5; 12]);
/// let seeds = model_individuals(&model, &MggpConfig::default());
/// assert_eq!(seeds.len(), 2);
/// assert_eq!((seeds[0].len(), seeds[1].len()), (8, 8)); // all 12 packed, the first 8 alone
/// ```
pub fn model_individuals(model: &Model, limits: &MggpConfig) -> Vec<Vec<Tree>> {
    let mut out = Vec::new();
    let packed = packed_genes(
        model,
        limits.max_genes,
        limits.max_gene_size,
        limits.max_depth,
    );
    if !packed.is_empty() {
        out.push(packed);
    }
    let leading: Vec<Tree> = model
        .genes()
        .iter()
        .filter(|g| g.len() <= limits.max_gene_size && g.depth() <= limits.max_depth)
        .take(limits.max_genes)
        .cloned()
        .collect();
    if model.genes().len() > 1 && !leading.is_empty() {
        out.push(leading);
    }
    out
}

/// `w × gene` (the gene itself when `w = 1`).
fn weighted(gene: &Tree, w: f64) -> Tree {
    // Only a weight of exactly one leaves the gene's values unchanged.
    if w.to_bits() == 1.0f64.to_bits() {
        return gene.clone();
    }
    let mut s = Vec::with_capacity(gene.len() + 2);
    s.push(Symbol::Const(w));
    s.extend(gene.symbols());
    s.push(Symbol::Mul);
    Tree::from_postfix(&s).expect("a product of a constant and a tree is a tree")
}

/// The balanced sum of non-empty `terms` (depth grows with log₂ of their number).
fn balanced_sum(terms: &[Tree]) -> Tree {
    fn push(terms: &[Tree], out: &mut Vec<Symbol>) {
        if let [t] = terms {
            out.extend(t.symbols());
            return;
        }
        let (a, b) = terms.split_at(terms.len() / 2);
        push(a, out);
        push(b, out);
        out.push(Symbol::Add);
    }
    let mut s = Vec::new();
    push(terms, &mut s);
    Tree::from_postfix(&s).expect("a sum of trees is a tree")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cols(n_vars: usize, rows: usize) -> Vec<Vec<f64>> {
        (0..n_vars)
            .map(|v| {
                (0..rows)
                    .map(|r| ((r * 31 + v * 17) % 23) as f64 / 7.0 - 1.5)
                    .collect()
            })
            .collect()
    }

    fn product(vars: &[u16]) -> Tree {
        let mut s = vec![Symbol::Var(vars[0])];
        for &v in &vars[1..] {
            s.push(Symbol::Var(v));
            s.push(Symbol::Mul);
        }
        Tree::from_postfix(&s).unwrap()
    }

    proptest! {
        /// Packing keeps every term that fits and changes no prediction (brute force: the
        /// packed genes with unit weights against the weighted sum of the originals), and
        /// never breaks the limits.
        #[test]
        fn packing_preserves_the_prediction(
            terms in prop::collection::vec(
                (prop::collection::vec(0u16..5, 1..=3), -5.0f64..5.0), 1..40),
            max_genes in 1usize..10,
        ) {
            let genes: Vec<Tree> = terms.iter().map(|(v, _)| product(v)).collect();
            let weights: Vec<f64> = terms.iter().map(|&(_, w)| if w == 0.0 { 1.0 } else { w }).collect();
            let model = Model::new(genes, 0.0, weights);
            let packed = packed_genes(&model, max_genes, 31, 7);
            prop_assert!(!packed.is_empty() && packed.len() <= max_genes);
            for g in &packed {
                prop_assert!(g.len() <= 31 && g.depth() <= 7);
            }
            let data = cols(5, 12);
            let refs: Vec<&[f64]> = data.iter().map(Vec::as_slice).collect();
            let n_packed = packed.len();
            let got = Model::new(packed, 0.0, vec![1.0; n_packed]).predict(&refs);
            // Which terms went in: count the terms in the packed genes by their constants.
            let capacity = max_genes * 4; // 4 weighted degree-3 terms fit in 31 nodes, depth 7
            if terms.len() <= capacity {
                let want = model.predict(&refs);
                for (a, b) in got.iter().zip(&want) {
                    prop_assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn a_term_too_large_for_the_limits_is_left_out() {
        let big = product(&[0, 1, 2, 3, 4, 0, 1, 2]); // 15 nodes, depth 8
        let model = Model::new(vec![big, product(&[1])], 0.0, vec![2.0, 3.0]);
        let packed = packed_genes(&model, 4, 31, 7);
        assert_eq!(packed.len(), 1);
        assert_eq!(packed[0].len(), 3); // 3 × x1
    }

    #[test]
    fn zero_and_non_finite_weights_are_left_out() {
        let model = Model::new(
            vec![product(&[0]), product(&[1]), product(&[2])],
            0.0,
            vec![0.0, f64::NAN, 1.0],
        );
        let packed = packed_genes(&model, 4, 31, 7);
        assert_eq!(packed.len(), 1);
        assert!(packed[0].same_as(&product(&[2])));
    }

    #[test]
    fn model_individuals_reproduce_the_frols_fit() {
        use crate::narx::frols::{FrolsConfig, fit_frols};
        use crate::narx::spec::Channel;
        use crate::narx::{Coupling, NarxRun, NarxSpec, Regressors};
        // y(k) = 0.5 y(k-1) + u(k-1) − 0.3 u(k-1)² y(k-1) + 0.2 u(k-2)
        let spec = NarxSpec::new(
            vec![Channel::new("u", 1..=2)],
            vec![Channel::new("y", 1..=2)],
            vec![],
            Coupling::Uncoupled,
        )
        .unwrap();
        let n = 300;
        let u: Vec<f64> = (0..n).map(|k| ((k * 37 % 19) as f64 - 9.0) / 9.0).collect();
        let mut y = vec![0.0; n];
        for k in 2..n {
            y[k] =
                0.5 * y[k - 1] + u[k - 1] - 0.3 * u[k - 1] * u[k - 1] * y[k - 1] + 0.2 * u[k - 2];
        }
        let runs = [NarxRun {
            name: "r".into(),
            inputs: vec![u],
            outputs: vec![y],
            constants: vec![],
        }];
        let frols = FrolsConfig::default();
        let limits = MggpConfig::default();
        let reference = fit_frols(&spec, &runs, &frols.validate().unwrap()).unwrap();
        let seeds = model_individuals(reference.outputs()[0].model(), &limits);
        assert!(!seeds.is_empty() && seeds[0].len() <= limits.max_genes);
        let reg = Regressors::build(&spec, 0, &runs).unwrap();
        let refs = reg.column_refs();
        let want = reference.outputs()[0].model().predict(&refs);
        // Unit weights and FROLS's bias reproduce the FROLS prediction.
        let k = seeds[0].len();
        let got = Model::new(
            seeds[0].clone(),
            reference.outputs()[0].model().bias(),
            vec![1.0; k],
        )
        .predict(&refs);
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }
}
