//! Tree simplification: constant folding and algebraic identities that never change a tree's
//! value (see [`simplify`] for exactly what is guaranteed).

use crate::eval::apply;
use crate::tree::{Symbol, Tree};

/// Simplifies `tree` by constant folding and algebraic identities, bottom-up to a fixpoint.
///
/// Every rewrite removes at least one node, so the result is never larger than the input, and
/// simplifying the result again changes nothing.
///
/// # What is guaranteed
/// **On every row where every node of the original tree evaluates to a finite number, the
/// simplified tree evaluates to the same number** (equal as `f64` values under `==`; a zero
/// may come back with the other sign, which no function of the set can turn into a
/// different non-zero value). Most rules are stronger and keep the value on every row,
/// including NaN and infinite ones (bit for bit apart from NaN payloads and zero signs):
///
/// | rule | holds on |
/// |---|---|
/// | a function of constants → its value (by [`crate::functions`] and IEEE arithmetic, so exactly what the evaluator computes) | all rows |
/// | `x + 0`, `0 + x`, `x - 0`, `x * 1`, `1 * x` → `x` | all rows |
/// | `0 - x`, `x * (-1)`, `(-1) * x` → `-x` | all rows |
/// | `x + (-y)` → `x - y`, `(-x) + y` → `y - x`, `x - (-y)` → `x + y` | all rows |
/// | `(-x) * (-y)` → `x * y`, `-(-x)` → `x`, `-(x - y)` → `y - x` | all rows |
/// | `aq(x, -y)` → `aq(x, y)`, `(-x)^2` → `x^2`, `sqrt(-x)` → `sqrt(x)`, `log(-x)` → `log(x)` (even functions) | all rows |
/// | `x * 0`, `0 * x` → `0`; `x - x` → `0` (for structurally equal `x`) | rows where `x` is finite |
/// | `aq(0, y)` → `0` | rows where `y` is not NaN |
///
/// Rules chain: `x + (-x)` becomes `x - x` by an exact rule and then `0` by a finite-only
/// one, so a tree needs only `+` and `neg` to meet the finite-only rules.
///
/// The finite-only rules are why the guarantee is stated for finite intermediates: where
/// `x` is infinite, `x * 0` and `x - x` are NaN but their simplification is 0; the guarantee
/// assumes nothing about how the functions treat NaN or infinity. Rules that would round differently (reassociating `(x + 1) + 2`,
/// turning `aq(x, c)` into a product) are deliberately absent.
///
/// # Examples
/// ```
/// use gp_core::PrimitiveSet;
/// use gp_core::simplify::simplify;
/// use gp_core::text::{parse_infix, to_infix};
/// let ps = PrimitiveSet::new(["x", "y"]);
/// let t = parse_infix("(x - x) * y + 1 * aq(y, -(2 * 3)) - -x", &ps).unwrap();
/// assert_eq!(to_infix(&simplify(&t), &ps), "aq(y, -6) + x");
/// ```
pub fn simplify(tree: &Tree) -> Tree {
    let mut current: Vec<Symbol> = tree.symbols().collect();
    loop {
        let mut dag = Dag::default();
        let root = dag.build(&current);
        if !dag.changed {
            break;
        }
        let next = dag.postfix(root);
        debug_assert!(next.len() < current.len(), "every rewrite shrinks the tree");
        current = next;
    }
    Tree::from_postfix(&current).expect("rewrites replace whole subtrees by whole subtrees")
}

/// No child (the second slot of a unary node, both slots of a leaf).
const NONE: usize = usize::MAX;

/// The tree under simplification as a DAG of nodes that point at their children: a rewrite
/// reuses whole subtrees by id instead of copying them, so each is O(1) and a pass is linear
/// in the tree's size, with no recursion (a chain of 100,000 nested nodes is fine). Each node
/// carries a structural hash, so `x - x` compares two subtrees in O(1) unless they are equal
/// (or collide), and then walks them once.
#[derive(Default)]
struct Dag {
    sym: Vec<Symbol>,
    kids: Vec<[usize; 2]>,
    /// Node count of each id's subtree written out as a tree.
    size: Vec<usize>,
    /// Structural hash of each id's subtree (constants by their bits).
    hash: Vec<u64>,
    changed: bool,
}

/// A 64-bit mix (the SplitMix64 finaliser) to combine node hashes.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// How a node and its (already simplified) children are replaced.
enum Rewrite {
    /// By this existing subtree.
    Copy(usize),
    /// By a constant.
    Const(f64),
    /// By a new unary node over this subtree; the new node is simplified in turn.
    Unary(usize, Symbol),
    /// By a new binary node over these subtrees (left, right); the new node is simplified in
    /// turn.
    Binary(usize, usize, Symbol),
}

impl Dag {
    /// The id of a new node `s` over `kids`, without rewriting.
    fn make(&mut self, s: Symbol, kids: [usize; 2]) -> usize {
        let payload = match s {
            Symbol::Var(v) => u64::from(v),
            Symbol::Const(c) => c.to_bits(),
            _ => 0,
        };
        let mut hash = mix(u64::from(s.kind_id()) ^ mix(payload));
        let mut size = 1;
        for &k in kids.iter().filter(|&&k| k != NONE) {
            hash = mix(hash ^ self.hash[k]);
            size += self.size[k];
        }
        let id = self.sym.len();
        self.sym.push(s);
        self.kids.push(kids);
        self.size.push(size);
        self.hash.push(hash);
        id
    }

    /// Whether subtrees `a` and `b` are structurally equal (constants by their bits).
    fn same(&self, a: usize, b: usize) -> bool {
        if a == b {
            return true;
        }
        if self.size[a] != self.size[b] || self.hash[a] != self.hash[b] {
            return false;
        }
        let mut pairs = vec![(a, b)];
        while let Some((x, y)) = pairs.pop() {
            if x == y {
                continue;
            }
            if !self.sym[x].same_as(self.sym[y]) {
                return false;
            }
            for (&kx, &ky) in self.kids[x].iter().zip(&self.kids[y]) {
                if kx != NONE {
                    pairs.push((kx, ky));
                }
            }
        }
        true
    }

    /// Simplifies a postfix array bottom-up; returns the root's id.
    fn build(&mut self, postfix: &[Symbol]) -> usize {
        // Rewrites add at most a few nodes per input node; most add none.
        let n = postfix.len();
        self.sym.reserve(n);
        self.kids.reserve(n);
        self.size.reserve(n);
        self.hash.reserve(n);
        let mut stack: Vec<usize> = Vec::with_capacity(64);
        for &s in postfix {
            let kids = match s.arity() {
                0 => [NONE, NONE],
                1 => [stack.pop().expect("well-formed postfix"), NONE],
                _ => {
                    let b = stack.pop().expect("well-formed postfix");
                    let a = stack.pop().expect("well-formed postfix");
                    [a, b]
                }
            };
            let id = self.emit(s, kids);
            stack.push(id);
        }
        stack.pop().expect("a tree has a root")
    }

    /// Node `s` over the simplified `kids`, rewritten until no rule applies (a loop, not
    /// recursion: a rewrite yields at most one new root to look at).
    fn emit(&mut self, mut s: Symbol, mut kids: [usize; 2]) -> usize {
        loop {
            let Some(rewrite) = self.rule(s, kids) else {
                return self.make(s, kids);
            };
            self.changed = true;
            match rewrite {
                Rewrite::Copy(x) => return x,
                Rewrite::Const(c) => return self.make(Symbol::Const(c), [NONE, NONE]),
                Rewrite::Unary(x, root) => (s, kids) = (root, [x, NONE]),
                Rewrite::Binary(x, y, root) => (s, kids) = (root, [x, y]),
            }
        }
    }

    /// The tree rooted at `root` in postfix order (iterative).
    fn postfix(&self, root: usize) -> Vec<Symbol> {
        let mut out = Vec::with_capacity(self.size[root]);
        // (id, whether its children are already written)
        let mut stack = vec![(root, false)];
        while let Some((id, done)) = stack.pop() {
            if done || self.sym[id].arity() == 0 {
                out.push(self.sym[id]);
                continue;
            }
            stack.push((id, true));
            let [a, b] = self.kids[id];
            if b != NONE {
                stack.push((b, false));
            }
            stack.push((a, false));
        }
        out
    }

    fn konst(&self, id: usize) -> Option<f64> {
        match self.sym[id] {
            Symbol::Const(c) => Some(c),
            _ => None,
        }
    }

    fn is_zero(&self, id: usize) -> bool {
        self.konst(id).is_some_and(|c| c.abs().to_bits() == 0)
    }

    fn is_value(&self, id: usize, v: f64) -> bool {
        self.konst(id).is_some_and(|c| c.to_bits() == v.to_bits())
    }

    /// The operand of `id` if it is a `Neg`.
    fn negated(&self, id: usize) -> Option<usize> {
        (self.sym[id] == Symbol::Neg).then(|| self.kids[id][0])
    }

    fn rule(&self, s: Symbol, kids: [usize; 2]) -> Option<Rewrite> {
        use Rewrite::{Binary, Const, Copy, Unary};
        use Symbol::{Add, Aq, Log, Mul, Neg, Sqrt, Square, Sub};
        if s.arity() == 0 {
            return None;
        }
        let [a, b] = kids;
        // Constant folding, through the evaluator's own scalar definitions.
        let left = self.konst(a);
        let right = if s.arity() == 1 {
            Some(0.0) // unary: `apply` ignores the second operand
        } else {
            self.konst(b)
        };
        if let (Some(x), Some(y)) = (left, right) {
            return Some(Const(apply(s, x, y)));
        }
        if s.arity() == 1 {
            let inner = self.negated(a);
            return match s {
                Neg => match self.sym[a] {
                    Neg => Some(Copy(self.kids[a][0])),
                    Sub => {
                        let [p, q] = self.kids[a];
                        Some(Binary(q, p, Sub))
                    }
                    _ => None,
                },
                Square | Sqrt | Log => inner.map(|x| Unary(x, s)),
                _ => None,
            };
        }
        match s {
            Add => {
                if self.is_zero(a) {
                    Some(Copy(b))
                } else if self.is_zero(b) {
                    Some(Copy(a))
                } else if let Some(y) = self.negated(b) {
                    Some(Binary(a, y, Sub))
                } else {
                    self.negated(a).map(|x| Binary(b, x, Sub))
                }
            }
            Sub => {
                if self.is_zero(b) {
                    Some(Copy(a))
                } else if self.is_zero(a) {
                    Some(Unary(b, Neg))
                } else if self.same(a, b) {
                    Some(Const(0.0))
                } else {
                    self.negated(b).map(|y| Binary(a, y, Add))
                }
            }
            Mul => {
                if self.is_zero(a) || self.is_zero(b) {
                    Some(Const(0.0))
                } else if self.is_value(a, 1.0) {
                    Some(Copy(b))
                } else if self.is_value(b, 1.0) {
                    Some(Copy(a))
                } else if self.is_value(a, -1.0) {
                    Some(Unary(b, Neg))
                } else if self.is_value(b, -1.0) {
                    Some(Unary(a, Neg))
                } else {
                    match (self.negated(a), self.negated(b)) {
                        (Some(x), Some(y)) => Some(Binary(x, y, Mul)),
                        _ => None,
                    }
                }
            }
            Aq => {
                if self.is_zero(a) {
                    // aq(±0, y) = ±0 / sqrt(y² + ε): keep the zero's own sign.
                    Some(Copy(a))
                } else {
                    self.negated(b).map(|y| Binary(a, y, Aq))
                }
            }
            _ => None,
        }
    }
}

/// The first simplifier (a postfix builder that copies subtrees, quadratic on deep chains),
/// kept as the oracle of the linear one.
#[cfg(test)]
mod reference {
    use crate::eval::apply;
    use crate::tree::{Symbol, Tree};

    pub(super) fn simplify(tree: &Tree) -> Tree {
        let mut current: Vec<Symbol> = tree.symbols().collect();
        loop {
            let mut b = Builder::default();
            for &s in &current {
                b.emit(s);
            }
            if !b.changed {
                break;
            }
            debug_assert!(
                b.syms.len() < current.len(),
                "every rewrite shrinks the tree"
            );
            current = b.syms;
        }
        Tree::from_postfix(&current).expect("rewrites replace whole subtrees by whole subtrees")
    }

    /// Postfix output under construction, with each symbol's subtree length, so the children of
    /// a new node are contiguous ranges at the end.
    #[derive(Default)]
    struct Builder {
        syms: Vec<Symbol>,
        lens: Vec<usize>,
        changed: bool,
    }

    /// How a node and its (already simplified) children are replaced.
    enum Rewrite {
        /// By a copy of this range of the output.
        Copy(std::ops::Range<usize>),
        /// By a constant.
        Const(f64),
        /// By a new unary node over this range of the output; the new node is simplified in turn.
        Unary(std::ops::Range<usize>, Symbol),
        /// By a new binary node over these ranges of the output (left, right); the new node is
        /// simplified in turn.
        Binary(std::ops::Range<usize>, std::ops::Range<usize>, Symbol),
    }

    fn konst(syms: &[Symbol]) -> Option<f64> {
        match syms {
            [Symbol::Const(c)] => Some(*c),
            _ => None,
        }
    }

    fn is_zero(syms: &[Symbol]) -> bool {
        konst(syms).is_some_and(|c| c.abs().to_bits() == 0)
    }

    fn is_value(syms: &[Symbol], v: f64) -> bool {
        konst(syms).is_some_and(|c| c.to_bits() == v.to_bits())
    }

    fn same(a: &[Symbol], b: &[Symbol]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.same_as(*y))
    }

    impl Builder {
        /// Appends `s` without rewriting, computing its subtree length.
        fn push_raw(&mut self, s: Symbol) {
            let end = self.syms.len();
            let mut start = end;
            for _ in 0..s.arity() {
                start -= self.lens[start - 1];
            }
            self.syms.push(s);
            self.lens.push(end - start + 1);
        }

        /// Start of the subtree whose root is at `end - 1`.
        fn start_of(&self, end: usize) -> usize {
            end - self.lens[end - 1]
        }

        /// Appends `s` over the subtrees at the end of the output, rewriting it if a rule applies.
        fn emit(&mut self, s: Symbol) {
            let end = self.syms.len();
            let (start, kids) = match s.arity() {
                0 => {
                    self.push_raw(s);
                    return;
                }
                1 => {
                    let a = self.start_of(end);
                    (a, [a..end, end..end])
                }
                _ => {
                    let b = self.start_of(end);
                    let a = self.start_of(b);
                    (a, [a..b, b..end])
                }
            };
            let Some(rewrite) = self.rule(s, &kids[..s.arity()]) else {
                self.push_raw(s);
                return;
            };
            self.changed = true;
            match rewrite {
                Rewrite::Copy(r) => {
                    let copy = self.syms[r].to_vec();
                    self.replace(start, &copy);
                }
                Rewrite::Const(c) => self.replace(start, &[Symbol::Const(c)]),
                Rewrite::Unary(x, root) => {
                    let copy = self.syms[x].to_vec();
                    self.replace(start, &copy);
                    self.emit(root);
                }
                Rewrite::Binary(x, y, root) => {
                    let mut copy = self.syms[x].to_vec();
                    copy.extend_from_slice(&self.syms[y]);
                    self.replace(start, &copy);
                    self.emit(root);
                }
            }
        }

        fn replace(&mut self, start: usize, with: &[Symbol]) {
            self.syms.truncate(start);
            self.lens.truncate(start);
            for &s in with {
                self.push_raw(s);
            }
        }

        /// The child range of the operand of a `Neg` rooted at the end of `r`, if it is one.
        fn negated(&self, r: &std::ops::Range<usize>) -> Option<std::ops::Range<usize>> {
            (self.syms[r.end - 1] == Symbol::Neg).then(|| r.start..r.end - 1)
        }

        fn rule(&self, s: Symbol, kids: &[std::ops::Range<usize>]) -> Option<Rewrite> {
            use Rewrite::{Binary, Const, Copy, Unary};
            use Symbol::{Add, Aq, Log, Mul, Neg, Sqrt, Square, Sub};
            let syms = &self.syms;
            // Constant folding, through the evaluator's own scalar definitions.
            let left = konst(&syms[kids[0].clone()]);
            let right = match kids.get(1) {
                Some(r) => konst(&syms[r.clone()]),
                None => Some(0.0), // unary: `apply` ignores the second operand
            };
            if let (Some(x), Some(y)) = (left, right) {
                return Some(Const(apply(s, x, y)));
            }
            let a = kids[0].clone();
            let sa = &syms[a.clone()];
            if s.arity() == 1 {
                let inner = self.negated(&a);
                return match s {
                    Neg => match syms[a.end - 1] {
                        Neg => Some(Copy(a.start..a.end - 1)),
                        Sub => {
                            let q_end = a.end - 1;
                            let q = self.start_of(q_end)..q_end;
                            let p = a.start..q.start;
                            Some(Binary(q, p, Sub))
                        }
                        _ => None,
                    },
                    Square | Sqrt | Log => inner.map(|x| Unary(x, s)),
                    _ => None,
                };
            }
            let b = kids[1].clone();
            let sb = &syms[b.clone()];
            match s {
                Add => {
                    if is_zero(sa) {
                        Some(Copy(b))
                    } else if is_zero(sb) {
                        Some(Copy(a))
                    } else if let Some(y) = self.negated(&b) {
                        Some(Binary(a, y, Sub))
                    } else {
                        self.negated(&a).map(|x| Binary(b, x, Sub))
                    }
                }
                Sub => {
                    if is_zero(sb) {
                        Some(Copy(a))
                    } else if is_zero(sa) {
                        Some(Unary(b, Neg))
                    } else if same(sa, sb) {
                        Some(Const(0.0))
                    } else {
                        self.negated(&b).map(|y| Binary(a, y, Add))
                    }
                }
                Mul => {
                    if is_zero(sa) || is_zero(sb) {
                        Some(Const(0.0))
                    } else if is_value(sa, 1.0) {
                        Some(Copy(b))
                    } else if is_value(sb, 1.0) {
                        Some(Copy(a))
                    } else if is_value(sa, -1.0) {
                        Some(Unary(b, Neg))
                    } else if is_value(sb, -1.0) {
                        Some(Unary(a, Neg))
                    } else {
                        match (self.negated(&a), self.negated(&b)) {
                            (Some(x), Some(y)) => Some(Binary(x, y, Mul)),
                            _ => None,
                        }
                    }
                }
                Aq => {
                    if is_zero(sa) {
                        // aq(±0, y) = ±0 / sqrt(y² + ε): keep the zero's own sign.
                        Some(Copy(a))
                    } else {
                        self.negated(&b).map(|y| Binary(a, y, Aq))
                    }
                }
                _ => None,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PrimitiveSet;
    use crate::eval::eval_row;
    use crate::text::{parse_infix, to_infix};

    fn ps() -> PrimitiveSet {
        PrimitiveSet::new(["x", "y", "z"])
    }

    /// `input` simplifies to `expected` (both infix), never grows, and is a fixpoint.
    #[track_caller]
    fn check(input: &str, expected: &str) {
        let t = parse_infix(input, &ps()).unwrap();
        let s = simplify(&t);
        s.validate().unwrap();
        assert_eq!(to_infix(&s, &ps()), expected, "simplifying {input}");
        assert!(s.len() <= t.len());
        assert!(simplify(&s).same_as(&s), "not a fixpoint: {expected}");
    }

    #[test]
    fn identities() {
        check("x + 0", "x");
        check("0 + x", "x");
        check("x + -0", "x");
        check("x - 0", "x");
        check("0 - x", "-x");
        check("x * 1", "x");
        check("1 * x", "x");
        check("x * -1", "-x");
        check("-1 * x", "-x");
        check("x * 0", "0");
        check("0 * sin(x)", "0");
        check("x - x", "0");
        check("sin(x * y) - sin(x * y)", "0");
        check("x - y", "x - y");
        check("x + -y", "x - y");
        check("-x + y", "y - x");
        check("x - -y", "x + y");
        check("-x * -y", "x * y");
        check("-x * y", "-x * y");
        check("--x", "x");
        check("---x", "-x");
        check("-(x - y)", "y - x");
        check("aq(x, -y)", "aq(x, y)");
        check("aq(0, y)", "0");
        check("aq(-0, y)", "-0");
        check("aq(-x, y)", "aq(-x, y)");
        check("(-x)^2", "x^2");
        check("sqrt(-x)", "sqrt(x)");
        check("log(-x)", "log(x)");
        check("sin(-x)", "sin(-x)");
        check("cos(-x)", "cos(-x)");
    }

    #[test]
    fn folding_and_cascades() {
        check("2 * 3", "6");
        check("1 + 2 + x", "3 + x");
        check("x + 1 + 2", "x + 1 + 2"); // reassociating would round differently
        check("-(2.5)", "-2.5");
        check(
            "aq(1, 0)",
            &to_infix(
                &Tree::leaf(Symbol::Const(crate::functions::aq(1.0, 0.0))),
                &ps(),
            ),
        );
        check("(x - x) * y + z", "z");
        check("(0 - x) + y", "y - x");
        check("-(0 - x)", "x");
        check("x * (y - y + 1)", "x");
        check("-(x - 0) * -(1 * y)", "x * y");
        check("sqrt(-4)", "2");
        check(
            "exp(1000)",
            &to_infix(&Tree::leaf(Symbol::Const(100f64.exp())), &ps()),
        );
        check("1e300 * 1e300", "inf");
        check("inf - inf", "NaN");
        check("x * NaN", "x * NaN");
        check("0 * NaN", "NaN");
    }

    #[test]
    fn folding_matches_the_evaluator_bit_for_bit() {
        for text in [
            "sin(0.3) * cos(1.7)",
            "tanh(2) - log(0.001)",
            "aq(3, 0.01)",
            "exp(101)",
            "sqrt(-2)^2",
        ] {
            let t = parse_infix(text, &ps()).unwrap();
            let s = simplify(&t);
            assert_eq!(s.len(), 1, "{text}");
            assert_eq!(
                eval_row(&s, &[]).to_bits(),
                eval_row(&t, &[]).to_bits(),
                "{text}"
            );
        }
    }

    #[test]
    fn finite_only_rules_differ_on_non_finite_rows() {
        // The documented limit: with x = inf, x * 0 and x - x are NaN, their simplification 0.
        for text in ["x * 0", "x - x"] {
            let t = parse_infix(text, &ps()).unwrap();
            let s = simplify(&t);
            assert_eq!(to_infix(&s, &ps()), "0");
            let row = [f64::INFINITY, 0.0, 0.0];
            assert!(eval_row(&t, &row).is_nan());
            assert_eq!(eval_row(&s, &row).to_bits(), 0f64.to_bits());
        }
    }
}

#[cfg(test)]
mod oracle {
    use super::*;
    use proptest::prelude::*;

    /// A tree from a byte program: leaves (variables and the constants the rules look for),
    /// unary and binary functions where the stack allows, the rest summed at the end.
    fn tree_from(program: &[u8]) -> Tree {
        const LEAVES: [Symbol; 8] = [
            Symbol::Var(0),
            Symbol::Var(1),
            Symbol::Const(0.0),
            Symbol::Const(-0.0),
            Symbol::Const(1.0),
            Symbol::Const(-1.0),
            Symbol::Const(2.5),
            Symbol::Const(f64::NAN),
        ];
        let mut out = Vec::new();
        let mut depth = 0usize;
        for &b in program {
            let f = Symbol::FUNCTIONS[usize::from(b) % Symbol::FUNCTIONS.len()];
            if b >= 128 || depth < f.arity() {
                out.push(LEAVES[usize::from(b) % LEAVES.len()]);
                depth += 1;
            } else {
                out.push(f);
                depth = depth + 1 - f.arity();
            }
        }
        if depth == 0 {
            out.push(Symbol::Var(0));
            depth = 1;
        }
        out.extend(std::iter::repeat_n(Symbol::Add, depth - 1));
        Tree::from_postfix(&out).unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

        /// The linear simplifier gives exactly the first (quadratic) simplifier's tree.
        #[test]
        fn matches_the_reference(program in prop::collection::vec(any::<u8>(), 1..80)) {
            let t = tree_from(&program);
            let fast = simplify(&t);
            let slow = reference::simplify(&t);
            prop_assert!(fast.same_as(&slow), "{t:?}: {fast:?} vs {slow:?}");
        }
    }

    #[test]
    fn deep_chains_simplify_without_recursion() {
        // 100,000 nested `0 + (...)` around a 100,000-node sum: the first simplifier copied
        // the sum once per level; this one rewrites each level in O(1).
        let n = 100_000;
        let mut post = vec![Symbol::Var(0)];
        for _ in 1..n / 2 {
            post.extend([Symbol::Var(1), Symbol::Add]);
        }
        let sum_len = post.len();
        let mut wrapped = Vec::with_capacity(3 * n);
        wrapped.extend(std::iter::repeat_n(Symbol::Const(0.0), n));
        wrapped.extend_from_slice(&post);
        wrapped.extend(std::iter::repeat_n(Symbol::Add, n));
        // Postfix `0 0 … 0 sum + + … +`: each `+` takes the zero below the subtree on top, so
        // this is 0 + (0 + (… + sum)).
        let t = Tree::from_postfix(&wrapped).unwrap();
        let s = simplify(&t);
        assert_eq!(s.len(), sum_len);
        let neg = Tree::from_postfix(
            &std::iter::once(Symbol::Var(0))
                .chain(std::iter::repeat_n(Symbol::Neg, 100_001))
                .collect::<Vec<_>>(),
        )
        .unwrap();
        assert_eq!(simplify(&neg).len(), 2);
    }
}
