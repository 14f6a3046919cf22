//! The linear-in-the-parameters multi-gene model `ŷ = θ0 + Σ θi·Gi(x)` (eq. 1 of the paper),
//! shared by the GP engine, NARX identification and ARX.

use gp_core::eval::Evaluator;
use gp_core::{PrimitiveSet, Symbol, Tree};
use serde::{Deserialize, Serialize};

/// A multi-gene model: expression trees (genes) combined linearly with a bias.
///
/// `ŷ = bias + Σ weights[i]·genes[i](x)`. The genes and weights always have the same length.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// use mggp::Model;
/// // 1 + 2·x0 + 0.5·(x0·x1)
/// let g0 = Tree::leaf(Symbol::Var(0));
/// let g1 = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Mul]).unwrap();
/// let model = Model::new(vec![g0, g1], 1.0, vec![2.0, 0.5]);
/// let x0 = [1.0, 2.0];
/// let x1 = [4.0, -2.0];
/// assert_eq!(model.predict(&[&x0, &x1]), vec![5.0, 3.0]);
/// assert_eq!(model.complexity(), 4);
/// assert_eq!(model.parameters(), vec![1.0, 2.0, 0.5]);
/// ```
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "ModelData", into = "ModelData")]
pub struct Model {
    genes: Vec<Tree>,
    bias: f64,
    weights: Vec<f64>,
}

/// Serialised form of [`Model`], checked on load.
#[derive(Serialize, Deserialize)]
struct ModelData {
    genes: Vec<Tree>,
    bias: f64,
    weights: Vec<f64>,
}

impl TryFrom<ModelData> for Model {
    type Error = String;
    fn try_from(d: ModelData) -> Result<Model, String> {
        if d.genes.len() != d.weights.len() {
            return Err(format!(
                "model has {} genes but {} weights, expected one weight per gene",
                d.genes.len(),
                d.weights.len()
            ));
        }
        Ok(Model {
            genes: d.genes,
            bias: d.bias,
            weights: d.weights,
        })
    }
}

impl From<Model> for ModelData {
    fn from(m: Model) -> ModelData {
        ModelData {
            genes: m.genes,
            bias: m.bias,
            weights: m.weights,
        }
    }
}

impl Model {
    /// A model from its genes, bias and one weight per gene.
    ///
    /// # Panics
    /// If `genes.len() != weights.len()`.
    #[track_caller]
    pub fn new(genes: Vec<Tree>, bias: f64, weights: Vec<f64>) -> Model {
        assert_eq!(
            genes.len(),
            weights.len(),
            "Model::new: {} genes but {} weights",
            genes.len(),
            weights.len()
        );
        Model {
            genes,
            bias,
            weights,
        }
    }

    /// The genes `Gi`.
    pub fn genes(&self) -> &[Tree] {
        &self.genes
    }

    /// The bias `θ0`.
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// The gene weights `θ1..θn`.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Replaces the bias and the weights.
    ///
    /// # Panics
    /// If `weights.len()` differs from the number of genes.
    #[track_caller]
    pub fn set_parameters(&mut self, bias: f64, weights: &[f64]) {
        assert_eq!(
            weights.len(),
            self.genes.len(),
            "set_parameters: {} weights for {} genes",
            weights.len(),
            self.genes.len()
        );
        self.bias = bias;
        self.weights.copy_from_slice(weights);
    }

    /// All parameters as one vector `[bias, w1, .., wn]` (the layout LM refinement uses).
    pub fn parameters(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.weights.len() + 1);
        p.push(self.bias);
        p.extend_from_slice(&self.weights);
        p
    }

    /// The values of every constant node inside the genes, gene after gene, each gene in
    /// postfix order (the order [`crate::narx::tune_constants`] tunes them in).
    ///
    /// # Examples
    /// ```
    /// use gp_core::{Symbol, Tree};
    /// use mggp::Model;
    /// let gene = Tree::from_postfix(&[Symbol::Var(0), Symbol::Const(2.5), Symbol::Add]).unwrap();
    /// let m = Model::new(vec![Tree::leaf(Symbol::Var(1)), gene], 0.0, vec![1.0, 1.0]);
    /// assert_eq!(m.inner_constants(), vec![2.5]);
    /// ```
    pub fn inner_constants(&self) -> Vec<f64> {
        self.genes
            .iter()
            .flat_map(Tree::symbols)
            .filter_map(|s| match s {
                Symbol::Const(c) => Some(c),
                _ => None,
            })
            .collect()
    }

    /// Where each of [`Model::inner_constants`] sits: `(gene, node)`, gene after gene, each
    /// gene's in postfix order (the `sites` of
    /// [`crate::narx::HorizonObjective::exact_jacobian_with_constants`]).
    ///
    /// # Examples
    /// ```
    /// use gp_core::{Symbol, Tree};
    /// use mggp::Model;
    /// let gene = Tree::from_postfix(&[Symbol::Var(0), Symbol::Const(2.5), Symbol::Add]).unwrap();
    /// let m = Model::new(vec![Tree::leaf(Symbol::Var(1)), gene], 0.0, vec![1.0, 1.0]);
    /// assert_eq!(m.constant_sites(), vec![(1, 1)]);
    /// ```
    pub fn constant_sites(&self) -> Vec<(usize, usize)> {
        constant_sites(&self.genes)
    }

    /// Total node count of the genes: the complexity objective of the paper (§3).
    pub fn complexity(&self) -> usize {
        self.genes.iter().map(Tree::len).sum()
    }

    /// Expressional complexity: the sum over genes of the node counts of every subtree
    /// (Smits & Kotanchek 2005, "Pareto-front exploitation in symbolic regression"; GPTIPS's
    /// default). It favours flat trees over deep ones of the same size.
    pub fn expressional_complexity(&self) -> usize {
        self.genes.iter().map(expressional_complexity).sum()
    }

    /// Predictions `ŷ` for every row; `columns[v]` is the data of `Var(v)`.
    ///
    /// # Panics
    /// If the columns have different lengths or a gene uses a variable `>= columns.len()`.
    #[track_caller]
    pub fn predict(&self, columns: &[&[f64]]) -> Vec<f64> {
        let n = columns.first().map_or(0, |c| c.len());
        let mut out = vec![0.0; n];
        let mut scratch = vec![0.0; n];
        self.predict_into(&mut Evaluator::new(), columns, &mut out, &mut scratch);
        out
    }

    /// In-place prediction into `out`, with a reusable evaluator and a caller-provided
    /// `scratch` of the same length for the gene outputs (no allocation after warm-up).
    ///
    /// # Panics
    /// If `out`, `scratch` and the columns differ in length or a gene uses a variable
    /// `>= columns.len()`.
    #[track_caller]
    pub fn predict_into(
        &self,
        ev: &mut Evaluator,
        columns: &[&[f64]],
        out: &mut [f64],
        scratch: &mut [f64],
    ) {
        assert_eq!(
            scratch.len(),
            out.len(),
            "predict_into: scratch has {} rows, out has {}",
            scratch.len(),
            out.len()
        );
        out.fill(self.bias);
        for (g, &w) in self.genes.iter().zip(&self.weights) {
            ev.eval_into(g, columns, scratch);
            for (o, s) in out.iter_mut().zip(scratch.iter()) {
                *o += w * s;
            }
        }
    }

    /// The model as an infix equation in `gp_core::text`'s language (each gene printed by
    /// [`gp_core::text::to_infix`], weights and bias as shortest round-tripping decimals),
    /// e.g. `0.5 + 2 * x - 0.25 * x * (y + x)`.
    pub fn to_infix(&self, ps: &PrimitiveSet) -> String {
        let mut s = infix_number(self.bias, ps);
        for (g, &w) in self.genes.iter().zip(&self.weights) {
            s.push_str(if w.is_sign_negative() { " - " } else { " + " });
            s.push_str(&infix_number(w.abs(), ps));
            s.push_str(" * ");
            let text = gp_core::text::to_infix(g, ps);
            if needs_parentheses(g) {
                s.push_str(&format!("({text})"));
            } else {
                s.push_str(&text);
            }
        }
        s
    }

    /// The model as a LaTeX formula (genes and numbers by [`gp_core::text::to_latex`]), e.g. `0.5 + 2 \cdot x - 0.25 \cdot x \left(y + x\right)`.
    pub fn to_latex(&self, ps: &PrimitiveSet) -> String {
        let mut s = latex_number(self.bias, ps);
        for (g, &w) in self.genes.iter().zip(&self.weights) {
            s.push_str(if w.is_sign_negative() { " - " } else { " + " });
            s.push_str(&latex_number(w.abs(), ps));
            s.push_str(r" \cdot ");
            let text = gp_core::text::to_latex(g, ps);
            if needs_parentheses(g) {
                s.push_str(&format!(r"\left({text}\right)"));
            } else {
                s.push_str(&text);
            }
        }
        s
    }
}

/// A gene whose root is a sum or difference needs parentheses after `w ·`.
fn needs_parentheses(g: &Tree) -> bool {
    matches!(g.root().symbol(), Symbol::Add | Symbol::Sub)
        || matches!(g.root().symbol(), Symbol::Const(c) if c.is_sign_negative())
}

/// A number as `gp_core::text` prints a constant (infix: shortest round-tripping form).
fn infix_number(v: f64, ps: &PrimitiveSet) -> String {
    gp_core::text::to_infix(&Tree::leaf(Symbol::Const(v)), ps)
}

/// A number as `gp_core::text` prints a constant in LaTeX.
fn latex_number(v: f64, ps: &PrimitiveSet) -> String {
    gp_core::text::to_latex(&Tree::leaf(Symbol::Const(v)), ps)
}

/// Sum of subtree sizes over every node of a tree.
fn expressional_complexity(tree: &Tree) -> usize {
    tree.nodes().iter().map(|n| n.len()).sum()
}

/// Where a constant sits: gene index, node index (postfix) within the gene.
pub(crate) type Site = (usize, usize);

/// Every `Const` node of `genes`: `(gene, node)`, gene after gene, in postfix order.
pub(crate) fn constant_sites(genes: &[Tree]) -> Vec<Site> {
    genes
        .iter()
        .enumerate()
        .flat_map(|(g, tree)| {
            tree.symbols()
                .enumerate()
                .filter(|(_, s)| matches!(s, Symbol::Const(_)))
                .map(move |(i, _)| (g, i))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use Symbol::*;

    fn t(s: &[Symbol]) -> Tree {
        Tree::from_postfix(s).unwrap()
    }

    #[test]
    fn predict_matches_hand_computation() {
        // 0.5 − 2·aq(x0, x1) + 3·sqrt(x1)
        let m = Model::new(
            vec![t(&[Var(0), Var(1), Aq]), t(&[Var(1), Sqrt])],
            0.5,
            vec![-2.0, 3.0],
        );
        let x0 = [1.0, -3.0, 0.0];
        let x1 = [2.0, -4.0, 0.0];
        let got = m.predict(&[&x0, &x1]);
        for r in 0..3 {
            let want =
                0.5 - 2.0 * x0[r] / (x1[r] * x1[r] + 1e-4f64).sqrt() + 3.0 * x1[r].abs().sqrt();
            assert!(
                (got[r] - want).abs() < 1e-12,
                "row {r}: {} vs {want}",
                got[r]
            );
        }
    }

    #[test]
    fn parameters_round_trip_and_complexities() {
        let mut m = Model::new(
            vec![t(&[Var(0), Var(1), Add, Var(0), Mul]), t(&[Var(2)])],
            0.0,
            vec![1.0, 1.0],
        );
        m.set_parameters(-1.0, &[2.0, 3.0]);
        assert_eq!(m.parameters(), [-1.0, 2.0, 3.0]);
        assert_eq!(m.complexity(), 6);
        // Subtree sizes 1,1,3,1,5 and 1.
        assert_eq!(m.expressional_complexity(), 12);
    }

    #[test]
    fn serde_rejects_mismatched_lengths() {
        let m = Model::new(vec![t(&[Var(0)])], 1.5, vec![2.0]);
        let json = serde_json::to_string(&m).unwrap();
        let back: Model = serde_json::from_str(&json).unwrap();
        assert_eq!(back.parameters(), m.parameters());
        assert!(back.genes()[0].same_as(&m.genes()[0]));
        let bad = r#"{"genes":[[{"Var":0}]],"bias":0.0,"weights":[]}"#;
        let err = serde_json::from_str::<Model>(bad).unwrap_err().to_string();
        assert!(err.contains("1 genes but 0 weights"), "{err}");
    }

    #[test]
    fn text_forms() {
        let ps = PrimitiveSet::new(["x", "y"]);
        let m = Model::new(
            vec![
                t(&[Var(0), Var(1), Mul]),
                t(&[Var(1), Const(2.0), Aq]),
                t(&[Var(0), Var(1), Sub]),
            ],
            1.0,
            vec![-0.5, 4.0, 1.25e-9],
        );
        assert_eq!(
            m.to_infix(&ps),
            "1 - 0.5 * x * y + 4 * aq(y, 2) + 1.25e-9 * (x - y)"
        );
        let latex = m.to_latex(&ps);
        assert!(latex.starts_with(r"1 - 0.5 \cdot "), "{latex}");
        assert!(
            latex.ends_with(r"1.25 \times 10^{-9} \cdot \left(x - y\right)"),
            "{latex}"
        );
        // The infix text parses back to the same values.
        let x = [0.5, -2.0, 3.0];
        let y = [1.0, 0.25, -4.0];
        let want = m.predict(&[&x, &y]);
        let whole = gp_core::text::parse_infix(&m.to_infix(&ps), &ps).unwrap();
        let got = gp_core::evaluate(&whole, &[&x, &y]);
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    #[should_panic(expected = "2 genes but 1 weights")]
    fn new_checks_lengths() {
        let _ = Model::new(vec![t(&[Var(0)]), t(&[Var(1)])], 0.0, vec![1.0]);
    }
}
