//! The candidate monomials of a FROLS fit and their chunked products: a monomial of degree
//! `e ≥ 1` is a node `(parent, var)` whose parent has degree `e − 1`, so the dot products of
//! every candidate with a vector come from the regressor columns, chunk by chunk, without the
//! candidate matrix (see the parent module's docs).

use gp_core::functions::psqrt;
use gp_core::{Symbol, Tree};
use serde::{Deserialize, Serialize};

use super::CHUNK_ROWS;

/// The flag of a [`Monomial`] variable index that stands for the factor `√|x_v|` (gp-core's
/// protected square root, [`gp_core::functions::psqrt`]) instead of `x_v`:
/// `v | SQRT_FACTOR` ([`crate::narx::frols::FrolsConfig::sqrt_factors`]).
pub const SQRT_FACTOR: u16 = 1 << 15;

/// A monomial `x_a·x_b·…` of a model's regressors: the variable indices with repetition,
/// non-decreasing (empty for the constant `1`); an index with [`SQRT_FACTOR`] set is the
/// factor `√|x_v|`.
///
/// # Examples
/// ```
/// use mggp::narx::frols::{Monomial, SQRT_FACTOR};
/// let m = Monomial::new(vec![2, 0, 2]);
/// assert_eq!(m.vars(), [0, 2, 2]);
/// assert_eq!(m.degree(), 3);
/// let names = ["u".to_string(), "v".to_string(), "y".to_string()];
/// assert_eq!(m.name(&names), "u*y^2");
/// assert_eq!(Monomial::constant().name(&names), "1");
/// let torricelli = Monomial::new(vec![2 | SQRT_FACTOR, 0]);
/// assert_eq!(torricelli.name(&names), "u*sqrt(y)");
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(from = "Vec<u16>", into = "Vec<u16>")]
pub struct Monomial {
    vars: Vec<u16>,
}

impl From<Vec<u16>> for Monomial {
    fn from(vars: Vec<u16>) -> Monomial {
        Monomial::new(vars)
    }
}

impl From<Monomial> for Vec<u16> {
    fn from(m: Monomial) -> Vec<u16> {
        m.vars
    }
}

impl Monomial {
    /// The monomial of these variables (any order; sorted here).
    pub fn new(mut vars: Vec<u16>) -> Monomial {
        vars.sort_unstable();
        Monomial { vars }
    }

    /// The constant `1`.
    pub fn constant() -> Monomial {
        Monomial { vars: Vec::new() }
    }

    /// The variable indices, non-decreasing.
    pub fn vars(&self) -> &[u16] {
        &self.vars
    }

    /// The degree (0 for the constant).
    pub fn degree(&self) -> usize {
        self.vars.len()
    }

    /// Whether this is the constant `1`.
    pub fn is_constant(&self) -> bool {
        self.vars.is_empty()
    }

    /// The gene of this monomial: the product tree `x_a x_b × x_c × …` (postfix, evaluated
    /// left to right); `None` for the constant, which is a model's bias.
    pub fn tree(&self) -> Option<Tree> {
        let (&first, rest) = self.vars.split_first()?;
        let factor = |s: &mut Vec<Symbol>, v: u16| {
            s.push(Symbol::Var(v & !SQRT_FACTOR));
            if v & SQRT_FACTOR != 0 {
                s.push(Symbol::Sqrt);
            }
        };
        let mut s = Vec::new();
        factor(&mut s, first);
        for &v in rest {
            factor(&mut s, v);
            s.push(Symbol::Mul);
        }
        Some(Tree::from_postfix(&s).expect("a product of variables is a valid tree"))
    }

    /// The monomial's name from the terminal names, e.g. `u(k-1)*y(k-2)^2`; `1` for the
    /// constant.
    ///
    /// # Panics
    /// If a variable has no name.
    #[track_caller]
    pub fn name(&self, names: &[String]) -> String {
        if self.vars.is_empty() {
            return "1".into();
        }
        let mut parts = Vec::new();
        let mut i = 0;
        while i < self.vars.len() {
            let v = self.vars[i];
            let run = self.vars[i..].iter().take_while(|&&w| w == v).count();
            let base = &names[usize::from(v & !SQRT_FACTOR)];
            let n = if v & SQRT_FACTOR != 0 {
                format!("sqrt({base})")
            } else {
                base.clone()
            };
            parts.push(if run == 1 {
                n.clone()
            } else {
                format!("{n}^{run}")
            });
            i += run;
        }
        parts.join("*")
    }

    /// The monomial's values on these columns (`columns[v]` the data of variable `v`), the
    /// product taken left to right as the gene tree evaluates it.
    ///
    /// # Panics
    /// If a variable is out of range.
    #[track_caller]
    pub fn values(&self, columns: &[&[f64]], rows: usize) -> Vec<f64> {
        let Some((&first, rest)) = self.vars.split_first() else {
            return vec![1.0; rows];
        };
        let column = |v: u16| columns[usize::from(v & !SQRT_FACTOR)];
        let mut out = column(first).to_vec();
        if first & SQRT_FACTOR != 0 {
            out.iter_mut().for_each(|x| *x = psqrt(*x));
        }
        for &v in rest {
            let sqrt = v & SQRT_FACTOR != 0;
            for (o, &x) in out.iter_mut().zip(column(v)) {
                *o *= if sqrt { psqrt(x) } else { x };
            }
        }
        out
    }
}

/// Every monomial of degree `1..=degree` in `n_vars` variables (combinations with
/// repetition), ordered by degree and then lexicographically, preceded by the constant when
/// `constant`: `C(n_vars + degree, degree)` monomials with the constant.
///
/// # Examples
/// ```
/// use mggp::narx::frols::candidate_monomials;
/// let c = candidate_monomials(2, 2, true);
/// let vars: Vec<&[u16]> = c.iter().map(|m| m.vars()).collect();
/// assert_eq!(vars, [&[][..], &[0], &[1], &[0, 0], &[0, 1], &[1, 1]]);
/// assert_eq!(candidate_monomials(13, 3, true).len(), 560);
/// ```
pub fn candidate_monomials(n_vars: usize, degree: usize, constant: bool) -> Vec<Monomial> {
    let set = CandidateSet::new(n_vars, degree, constant);
    (0..set.len()).map(|j| set.monomial(j)).collect()
}
/// The candidates as a tree of products: candidate monomials of degree `e ≥ 1` are nodes
/// `(parent, var)` with a parent of degree `e − 1` (parent 0 is the constant, parent `i + 1`
/// node `i`), ordered by degree, then lexicographically.
pub(super) struct CandidateSet {
    /// Variables of the products: the `base` regressors, then (with square-root factors)
    /// their square roots.
    pub(super) n_vars: usize,
    base: usize,
    pub(super) constant: bool,
    nodes: Vec<Node>,
    /// Nodes `0..low` have degree `< d`: they are the parents, kept per chunk.
    low: usize,
}

#[derive(Clone, Copy)]
struct Node {
    parent: u32,
    var: u16,
}

impl CandidateSet {
    pub(super) fn new(n_vars: usize, degree: usize, constant: bool) -> CandidateSet {
        CandidateSet::build(n_vars, n_vars, degree, constant)
    }

    /// The monomials of `base` regressors and their square roots (variables `base..2·base`,
    /// named `v | SQRT_FACTOR` by [`CandidateSet::monomial`]), no root twice in a monomial.
    pub(super) fn with_sqrt(base: usize, degree: usize, constant: bool) -> CandidateSet {
        CandidateSet::build(2 * base, base, degree, constant)
    }

    fn build(n_vars: usize, base: usize, degree: usize, constant: bool) -> CandidateSet {
        let mut nodes: Vec<Node> = (0..n_vars)
            .map(|v| Node {
                parent: 0,
                var: v as u16,
            })
            .collect();
        let mut prev = 0..nodes.len();
        let mut low = 0;
        for _ in 2..=degree {
            low = nodes.len();
            let start = nodes.len();
            for i in prev.clone() {
                let last = nodes[i].var;
                for v in last..n_vars as u16 {
                    // A root twice is |x|, the same column as x for data of one sign.
                    if v == last && usize::from(v) >= base {
                        continue;
                    }
                    nodes.push(Node {
                        parent: i as u32 + 1,
                        var: v,
                    });
                }
            }
            prev = start..nodes.len();
        }
        CandidateSet {
            n_vars,
            base,
            constant,
            nodes,
            low,
        }
    }

    pub(super) fn len(&self) -> usize {
        usize::from(self.constant) + self.nodes.len()
    }

    /// The node of candidate `j`, `None` for the constant.
    fn node(&self, j: usize) -> Option<usize> {
        if self.constant {
            j.checked_sub(1)
        } else {
            Some(j)
        }
    }

    pub(super) fn monomial(&self, j: usize) -> Monomial {
        let mut vars = Vec::new();
        let mut at = self.node(j);
        while let Some(i) = at {
            let v = self.nodes[i].var;
            let base = self.base as u16;
            vars.push(if v >= base {
                (v - base) | SQRT_FACTOR
            } else {
                v
            });
            at = (self.nodes[i].parent as usize).checked_sub(1);
        }
        vars.reverse();
        Monomial { vars }
    }

    /// Fills `parents` (`(1 + low) × CHUNK_ROWS`) with the parents' values on rows
    /// `r0..r0 + len`: slot 0 the constant, slot `i + 1` node `i`.
    fn fill_parents(&self, cols: &[&[f64]], r0: usize, len: usize, parents: &mut [f64]) {
        parents[..len].fill(1.0);
        for (i, node) in self.nodes[..self.low].iter().enumerate() {
            let (src, dst) = parents.split_at_mut((i + 1) * CHUNK_ROWS);
            let p = &src[node.parent as usize * CHUNK_ROWS..][..len];
            let x = &cols[usize::from(node.var)][r0..r0 + len];
            for ((d, a), b) in dst[..len].iter_mut().zip(p).zip(x) {
                *d = a * b;
            }
        }
    }
}
#[derive(Clone, Copy, PartialEq)]
pub(super) enum State {
    Active,
    Chosen,
    Dependent,
}
/// Buffers of the chunked candidate products.
pub(super) struct Chunks {
    parents: Vec<f64>,
    scaled: Vec<f64>,
    tmp: Vec<f64>,
}

impl Chunks {
    pub(super) fn new(set: &CandidateSet) -> Chunks {
        Chunks {
            parents: vec![0.0; (1 + set.low) * CHUNK_ROWS],
            scaled: vec![0.0; set.n_vars * CHUNK_ROWS],
            tmp: vec![0.0; CHUNK_ROWS],
        }
    }
}

/// Squared norms `‖c‖²` and products `c·y` of every candidate.
pub(super) fn moments(
    set: &CandidateSet,
    cols: &[&[f64]],
    y: &[f64],
    buf: &mut Chunks,
) -> (Vec<f64>, Vec<f64>) {
    let n = y.len();
    let mut norms = vec![0.0; set.len()];
    let mut ty = vec![0.0; set.len()];
    let off = usize::from(set.constant);
    if set.constant {
        norms[0] = n as f64;
        ty[0] = y.iter().sum();
    }
    for r0 in (0..n).step_by(CHUNK_ROWS) {
        let len = CHUNK_ROWS.min(n - r0);
        set.fill_parents(cols, r0, len, &mut buf.parents);
        let yc = &y[r0..r0 + len];
        for (i, node) in set.nodes.iter().enumerate() {
            let p = &buf.parents[node.parent as usize * CHUNK_ROWS..][..len];
            let x = &cols[usize::from(node.var)][r0..r0 + len];
            let v = &mut buf.tmp[..len];
            for ((d, a), b) in v.iter_mut().zip(p).zip(x) {
                *d = a * b;
            }
            norms[off + i] += dot(v, v);
            ty[off + i] += dot(v, yc);
        }
    }
    (norms, ty)
}

/// `alpha[j] = q·c_j` for every active candidate `j` (others left at 0).
pub(super) fn project(
    set: &CandidateSet,
    cols: &[&[f64]],
    q: &[f64],
    state: &[State],
    buf: &mut Chunks,
    alpha: &mut [f64],
) {
    let n = q.len();
    alpha.fill(0.0);
    let off = usize::from(set.constant);
    if set.constant && state[0] == State::Active {
        alpha[0] = q.iter().sum();
    }
    for r0 in (0..n).step_by(CHUNK_ROWS) {
        let len = CHUNK_ROWS.min(n - r0);
        set.fill_parents(cols, r0, len, &mut buf.parents);
        let qc = &q[r0..r0 + len];
        for (v, col) in cols.iter().enumerate() {
            let dst = &mut buf.scaled[v * CHUNK_ROWS..][..len];
            for ((d, a), b) in dst.iter_mut().zip(&col[r0..r0 + len]).zip(qc) {
                *d = a * b;
            }
        }
        // Nodes with one parent are consecutive: four at a time share the parent's loads.
        let mut i = 0;
        while i < set.nodes.len() {
            let node = set.nodes[i];
            let p = &buf.parents[node.parent as usize * CHUNK_ROWS..][..len];
            let xq = |v: u16| &buf.scaled[usize::from(v) * CHUNK_ROWS..][..len];
            let four = i + 4 <= set.nodes.len()
                && set.nodes[i..i + 4].iter().all(|n| n.parent == node.parent)
                && state[off + i..off + i + 4]
                    .iter()
                    .all(|&s| s == State::Active);
            if four {
                let v = |k: usize| xq(set.nodes[i + k].var);
                let d = dot4(p, [v(0), v(1), v(2), v(3)]);
                for (a, d) in alpha[off + i..off + i + 4].iter_mut().zip(d) {
                    *a += d;
                }
                i += 4;
            } else {
                if state[off + i] == State::Active {
                    alpha[off + i] += dot(p, xq(node.var));
                }
                i += 1;
            }
        }
    }
}

/// `[p·x₀, p·x₁, p·x₂, p·x₃]`, each with four partial sums (fixed order): one load of `p`
/// serves four products.
fn dot4(p: &[f64], x: [&[f64]; 4]) -> [f64; 4] {
    let n = p.len() / 4 * 4;
    let [x0, x1, x2, x3] = x.map(|v| &v[..n]);
    let mut s = [[0.0f64; 4]; 4];
    let rows = p[..n]
        .chunks_exact(4)
        .zip(x0.chunks_exact(4))
        .zip(x1.chunks_exact(4))
        .zip(x2.chunks_exact(4))
        .zip(x3.chunks_exact(4));
    for ((((pv, a), b), c), d) in rows {
        for l in 0..4 {
            s[0][l] += pv[l] * a[l];
            s[1][l] += pv[l] * b[l];
            s[2][l] += pv[l] * c[l];
            s[3][l] += pv[l] * d[l];
        }
    }
    let mut out = [0.0; 4];
    for ((o, sk), xk) in out.iter_mut().zip(&s).zip(&x) {
        let tail: f64 = p[n..].iter().zip(&xk[n..]).map(|(a, b)| a * b).sum();
        *o = (sk[0] + sk[1]) + (sk[2] + sk[3]) + tail;
    }
    out
}
/// `Σ aᵢbᵢ` with eight independent partial sums (vectorisable, fixed order).
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0f64; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            s[k] += x[k] * y[k];
        }
    }
    ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7])) + tail
}

/// `y ← y + a·x`.
pub(crate) fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (v, u) in y.iter_mut().zip(x) {
        *v += a * u;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidate_counts_are_binomial() {
        let binom = |n: usize, k: usize| (0..k).fold(1usize, |a, i| a * (n - i) / (i + 1));
        for n in 1..6 {
            for d in 1..5 {
                let c = candidate_monomials(n, d, true);
                assert_eq!(c.len(), binom(n + d, d), "n = {n}, d = {d}");
                assert_eq!(candidate_monomials(n, d, false).len(), c.len() - 1);
                let mut sorted = c.clone();
                sorted.sort_by(|a, b| a.degree().cmp(&b.degree()).then(a.cmp(b)));
                assert_eq!(sorted, c, "ordered by degree, then lexicographically");
                sorted.dedup();
                assert_eq!(sorted.len(), c.len(), "no monomial twice");
            }
        }
    }

    #[test]
    fn chunked_projections_equal_plain_dot_products() {
        let n = 2 * CHUNK_ROWS + 37;
        let val = |a: usize, b: usize| ((a * 31 + b * 17) % 23) as f64 / 7.0 - 1.5;
        // Five variables: parents with four or more children, so groups of four and
        // single nodes both occur.
        let cols: Vec<Vec<f64>> = (0..5)
            .map(|v| (0..n).map(|i| val(i, v)).collect())
            .collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let q: Vec<f64> = (0..n).map(|i| val(i, 7)).collect();
        let set = CandidateSet::new(5, 3, true);
        check_projections(&set, &refs, &q);
        // With square-root factors: variables 5..10 are the roots, the monomials name them
        // by the flag, and the chunked products read them as columns 5..10.
        let roots: Vec<Vec<f64>> = cols
            .iter()
            .map(|c| c.iter().map(|&x| psqrt(x)).collect())
            .collect();
        let all: Vec<&[f64]> = refs
            .iter()
            .copied()
            .chain(roots.iter().map(Vec::as_slice))
            .collect();
        let set = CandidateSet::with_sqrt(5, 2, true);
        assert_eq!(set.len(), 66 - 5); // C(10 + 2, 2) without the 5 squared roots
        assert!(
            set.monomial(set.len() - 1)
                .vars()
                .iter()
                .all(|v| v & SQRT_FACTOR != 0)
        );
        check_projections(&set, &all, &q);
    }

    /// The chunked products of `set` on `refs` against plain dot products of each
    /// monomial's values (which read a root's base column through the flag).
    fn check_projections(set: &CandidateSet, refs: &[&[f64]], q: &[f64]) {
        let n = q.len();
        let mut buf = Chunks::new(set);
        let mut alpha = vec![0.0; set.len()];
        // Every candidate active, then every third one inactive (the groups break up).
        let mut state = vec![State::Active; set.len()];
        project(set, refs, q, &state, &mut buf, &mut alpha);
        let all = alpha.clone();
        for j in (0..set.len()).step_by(3) {
            state[j] = State::Chosen;
        }
        project(set, refs, q, &state, &mut buf, &mut alpha);
        let (norms, ty) = moments(set, refs, q, &mut buf);
        for j in 0..set.len() {
            let c = set.monomial(j).values(refs, n);
            let want: f64 = c.iter().zip(q).map(|(a, b)| a * b).sum();
            let close = |got: f64| (got - want).abs() <= 1e-12 * want.abs().max(1.0);
            assert!(close(all[j]), "{j}");
            if j % 3 == 0 {
                assert_eq!(alpha[j].to_bits(), 0f64.to_bits(), "{j} is not active");
            } else {
                assert!(close(alpha[j]), "{j}");
            }
            assert!((ty[j] - want).abs() <= 1e-12 * want.abs().max(1.0), "{j}");
            let nn: f64 = c.iter().map(|a| a * a).sum();
            assert!((norms[j] - nn).abs() <= 1e-12 * nn, "{j}");
        }
    }

    #[test]
    fn monomial_trees_and_names() {
        let m = Monomial::new(vec![1, 0, 1]);
        let t = m.tree().unwrap();
        assert_eq!(t.len(), 5);
        let x0 = [2.0, 3.0];
        let x1 = [5.0, -1.0];
        assert_eq!(gp_core::evaluate(&t, &[&x0, &x1]), m.values(&[&x0, &x1], 2));
        assert_eq!(m.values(&[&x0, &x1], 2), [50.0, 3.0]);
        assert!(Monomial::constant().tree().is_none());
        let names = ["a".to_string(), "b".to_string()];
        assert_eq!(m.name(&names), "a*b^2");
        // Square-root factors: the tree is the product of `sqrt(x)` nodes, evaluated as the
        // values are (gp-core's protected root of |x|).
        let r = Monomial::new(vec![1 | SQRT_FACTOR, 0, 1 | SQRT_FACTOR]);
        assert_eq!(r.vars(), [0, 1 | SQRT_FACTOR, 1 | SQRT_FACTOR]);
        assert_eq!(r.degree(), 3);
        assert_eq!(r.name(&names), "a*sqrt(b)^2");
        let t = r.tree().unwrap();
        assert_eq!(t.len(), 7);
        assert_eq!(gp_core::evaluate(&t, &[&x0, &x1]), r.values(&[&x0, &x1], 2));
        for (got, want) in r.values(&[&x0, &x1], 2).iter().zip([2.0 * 5.0, 3.0]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        let one = Monomial::new(vec![SQRT_FACTOR]);
        assert_eq!(one.values(&[&x0, &x1], 2), [2f64.sqrt(), 3f64.sqrt()]);
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(json, "[0,1,1]");
        let back: Monomial = serde_json::from_str("[1,1,0]").unwrap();
        assert_eq!(back, m);
    }
}
