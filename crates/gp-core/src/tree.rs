//! Flat postfix expression trees.
//!
//! A [`Tree`] is a postfix array of [`Node`]s: children come before their parent and the root
//! is the last node. Every node caches the length of its subtree and the subtree's height, so
//! the subtree rooted at `i` is the contiguous slice `nodes[i + 1 - len ..= i]`, crossover and
//! mutation are splices, and evaluation is one forward pass with a value stack.

use std::fmt;
use std::hash::{Hash, Hasher};
use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::error::TreeError;

/// The largest number of nodes a tree may hold (subtree lengths are stored as `u32`).
pub const MAX_NODES: usize = u32::MAX as usize;

/// A function or terminal symbol of an expression tree.
///
/// The protected and analytic functions are total: every finite input gives a finite output
/// (see [`crate::eval`] for the exact definitions and their sources).
///
/// Serialised in snake_case (`"add"`, `{"var": 0}`, `{"const": 1.5}`); the capitalised names
/// (`"Add"`, `{"Var": 0}`) are read too.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Symbol {
    /// `a + b`.
    #[serde(alias = "Add")]
    Add,
    /// `a − b`.
    #[serde(alias = "Sub")]
    Sub,
    /// `a × b`.
    #[serde(alias = "Mul")]
    Mul,
    /// Analytic quotient `aq(a, b) = a / sqrt(b² + 1e-4)` (eq. 10 of the paper).
    #[serde(alias = "Aq")]
    Aq,
    /// `−a`.
    #[serde(alias = "Neg")]
    Neg,
    /// `a²`.
    #[serde(alias = "Square")]
    Square,
    /// Protected square root `sqrt(|a|)`.
    #[serde(alias = "Sqrt")]
    Sqrt,
    /// `sin(a)`.
    #[serde(alias = "Sin")]
    Sin,
    /// `cos(a)`.
    #[serde(alias = "Cos")]
    Cos,
    /// `tanh(a)`.
    #[serde(alias = "Tanh")]
    Tanh,
    /// Protected exponential (argument clamped, see [`crate::eval`]).
    #[serde(alias = "Exp")]
    Exp,
    /// Protected natural logarithm (of `|a|`, see [`crate::eval`]).
    #[serde(alias = "Log")]
    Log,
    /// The variable (data column) with this index into the primitive set's variables.
    #[serde(alias = "Var")]
    Var(u16),
    /// A numeric constant.
    #[serde(alias = "Const")]
    Const(f64),
}

impl Symbol {
    /// Every function symbol, in a fixed order (useful for primitive sets and tests).
    pub const FUNCTIONS: [Symbol; 12] = [
        Symbol::Add,
        Symbol::Sub,
        Symbol::Mul,
        Symbol::Aq,
        Symbol::Neg,
        Symbol::Square,
        Symbol::Sqrt,
        Symbol::Sin,
        Symbol::Cos,
        Symbol::Tanh,
        Symbol::Exp,
        Symbol::Log,
    ];

    /// Number of children this symbol takes: 2 for binary functions, 1 for unary ones, 0 for
    /// terminals.
    ///
    /// # Examples
    /// ```
    /// use gp_core::Symbol;
    /// assert_eq!(Symbol::Aq.arity(), 2);
    /// assert_eq!(Symbol::Sin.arity(), 1);
    /// assert_eq!(Symbol::Var(3).arity(), 0);
    /// ```
    pub const fn arity(self) -> usize {
        match self {
            Symbol::Add | Symbol::Sub | Symbol::Mul | Symbol::Aq => 2,
            Symbol::Neg
            | Symbol::Square
            | Symbol::Sqrt
            | Symbol::Sin
            | Symbol::Cos
            | Symbol::Tanh
            | Symbol::Exp
            | Symbol::Log => 1,
            Symbol::Var(_) | Symbol::Const(_) => 0,
        }
    }

    /// Whether this is a terminal (a variable or a constant).
    pub const fn is_terminal(self) -> bool {
        self.arity() == 0
    }

    /// The function's name as printed and parsed (`"add"`, `"aq"`, `"sin"`, …); `"var"` and
    /// `"const"` for terminals.
    pub const fn name(self) -> &'static str {
        match self {
            Symbol::Add => "add",
            Symbol::Sub => "sub",
            Symbol::Mul => "mul",
            Symbol::Aq => "aq",
            Symbol::Neg => "neg",
            Symbol::Square => "square",
            Symbol::Sqrt => "sqrt",
            Symbol::Sin => "sin",
            Symbol::Cos => "cos",
            Symbol::Tanh => "tanh",
            Symbol::Exp => "exp",
            Symbol::Log => "log",
            Symbol::Var(_) => "var",
            Symbol::Const(_) => "const",
        }
    }

    /// A small integer identifying the symbol's kind (the same for every `Var` and for every
    /// `Const`), used for hashing and compact encodings.
    pub const fn kind_id(self) -> u8 {
        match self {
            Symbol::Add => 0,
            Symbol::Sub => 1,
            Symbol::Mul => 2,
            Symbol::Aq => 3,
            Symbol::Neg => 4,
            Symbol::Square => 5,
            Symbol::Sqrt => 6,
            Symbol::Sin => 7,
            Symbol::Cos => 8,
            Symbol::Tanh => 9,
            Symbol::Exp => 10,
            Symbol::Log => 11,
            Symbol::Var(_) => 12,
            Symbol::Const(_) => 13,
        }
    }

    /// Bitwise identity: like `==` but constants compare by their bit pattern, so a NaN
    /// constant equals itself and `0.0` differs from `-0.0`. This is the equality under which
    /// trees are hashed and deduplicated.
    pub fn same_as(self, other: Symbol) -> bool {
        match (self, other) {
            (Symbol::Const(a), Symbol::Const(b)) => a.to_bits() == b.to_bits(),
            (a, b) => a == b,
        }
    }

    fn hash_into<H: Hasher>(self, state: &mut H) {
        state.write_u8(self.kind_id());
        match self {
            Symbol::Var(i) => state.write_u16(i),
            Symbol::Const(c) => state.write_u64(c.to_bits()),
            _ => {}
        }
    }
}

/// One node of a postfix tree: its symbol plus cached facts about the subtree it roots.
///
/// The cached fields are maintained by [`Tree`]; a `Node` is only ever built through a tree.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Node {
    symbol: Symbol,
    len: u32,
    depth: u16,
}

impl Node {
    /// The node's symbol.
    pub const fn symbol(&self) -> Symbol {
        self.symbol
    }

    /// Number of nodes in the subtree rooted here (1 for a terminal).
    pub const fn len(&self) -> usize {
        self.len as usize
    }

    /// Always false: a subtree holds at least its root. Present for API symmetry with `len`.
    pub const fn is_empty(&self) -> bool {
        false
    }

    /// Height of the subtree rooted here (1 for a terminal).
    pub const fn depth(&self) -> usize {
        self.depth as usize
    }
}

/// An expression tree in postfix order.
///
/// Invariants (checked by every constructor, kept by every edit): the node array is a
/// well-formed postfix expression with exactly one root, every node's cached subtree length
/// and height are correct, and the tree is not empty.
///
/// # Examples
/// ```
/// use gp_core::{Symbol, Tree};
/// // x0 * (x1 + 2)
/// let t = Tree::from_postfix(&[
///     Symbol::Var(0),
///     Symbol::Var(1),
///     Symbol::Const(2.0),
///     Symbol::Add,
///     Symbol::Mul,
/// ])
/// .unwrap();
/// assert_eq!(t.len(), 5);
/// assert_eq!(t.depth(), 3);
/// assert_eq!(t.subtree(3), 1..4); // the `x1 + 2` subtree
/// ```
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "Vec<Symbol>", into = "Vec<Symbol>")]
pub struct Tree {
    nodes: Vec<Node>,
}

impl Tree {
    /// Builds a tree from symbols in postfix order, computing the cached subtree facts.
    ///
    /// # Errors
    /// [`TreeError::Empty`] for no symbols, [`TreeError::Underflow`] when a function has fewer
    /// operands before it than its arity, [`TreeError::Dangling`] when more than one root is
    /// left at the end, and [`TreeError::TooLarge`] past [`MAX_NODES`].
    pub fn from_postfix(symbols: &[Symbol]) -> Result<Tree, TreeError> {
        let mut nodes: Vec<Node> = symbols
            .iter()
            .map(|&symbol| Node {
                symbol,
                len: 1,
                depth: 1,
            })
            .collect();
        recompute(&mut nodes)?;
        Ok(Tree { nodes })
    }

    /// A one-node tree holding a terminal.
    ///
    /// # Panics
    /// If `symbol` is not a terminal.
    #[track_caller]
    pub fn leaf(symbol: Symbol) -> Tree {
        assert!(
            symbol.is_terminal(),
            "Tree::leaf needs a terminal, got {symbol:?}"
        );
        Tree {
            nodes: vec![Node {
                symbol,
                len: 1,
                depth: 1,
            }],
        }
    }

    /// The nodes in postfix order (the root is last).
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The symbols in postfix order.
    pub fn symbols(&self) -> impl ExactSizeIterator<Item = Symbol> + '_ {
        self.nodes.iter().map(|n| n.symbol)
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Always false: a tree has at least one node.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Height of the tree (1 for a single terminal).
    pub fn depth(&self) -> usize {
        self.root().depth()
    }

    /// The root node (the last one).
    pub fn root(&self) -> &Node {
        self.nodes.last().expect("a tree is never empty")
    }

    /// Index range of the subtree rooted at node `i`.
    ///
    /// # Panics
    /// If `i` is out of bounds.
    #[track_caller]
    pub fn subtree(&self, i: usize) -> Range<usize> {
        let len = self.nodes[i].len();
        i + 1 - len..i + 1
    }

    /// Indices of the children of node `i`, left to right.
    ///
    /// # Panics
    /// If `i` is out of bounds.
    #[track_caller]
    pub fn children(&self, i: usize) -> Vec<usize> {
        let arity = self.nodes[i].symbol.arity();
        let mut out = vec![0; arity];
        let mut j = i;
        for slot in out.iter_mut().rev() {
            j -= 1;
            *slot = j;
            j = j + 1 - self.nodes[j].len();
        }
        out
    }

    /// Depth of node `i` below the root (the root is at level 0).
    ///
    /// # Panics
    /// If `i` is out of bounds.
    #[track_caller]
    pub fn level(&self, i: usize) -> usize {
        assert!(i < self.nodes.len(), "node index {i} out of bounds");
        // Walk down from the root towards `i`, choosing the child whose range holds it.
        let mut cur = self.nodes.len() - 1;
        let mut level = 0;
        while cur != i {
            let child = self
                .children(cur)
                .into_iter()
                .find(|&c| self.subtree(c).contains(&i))
                .expect("postfix invariant: every node lies in exactly one child's range");
            cur = child;
            level += 1;
        }
        level
    }

    /// A new tree with the subtree rooted at `i` replaced by `replacement`.
    ///
    /// # Panics
    /// If `i` is out of bounds.
    #[track_caller]
    pub fn replace_subtree(&self, i: usize, replacement: &Tree) -> Tree {
        let range = self.subtree(i);
        let mut nodes = Vec::with_capacity(self.len() - range.len() + replacement.len());
        nodes.extend_from_slice(&self.nodes[..range.start]);
        nodes.extend_from_slice(&replacement.nodes);
        nodes.extend_from_slice(&self.nodes[range.end..]);
        recompute(&mut nodes).expect("splicing a whole subtree keeps a tree well formed");
        Tree { nodes }
    }

    /// The subtree rooted at `i` as a tree of its own.
    ///
    /// # Panics
    /// If `i` is out of bounds.
    #[track_caller]
    pub fn extract(&self, i: usize) -> Tree {
        // A subtree's cached facts do not depend on what is outside it.
        Tree {
            nodes: self.nodes[self.subtree(i)].to_vec(),
        }
    }

    /// A new tree with node `i`'s symbol replaced by one of the same arity.
    ///
    /// # Panics
    /// If the arities differ or `i` is out of bounds.
    #[track_caller]
    pub fn with_symbol(&self, i: usize, symbol: Symbol) -> Tree {
        assert_eq!(
            self.nodes[i].symbol.arity(),
            symbol.arity(),
            "with_symbol must keep the arity of node {i}"
        );
        let mut nodes = self.nodes.clone();
        nodes[i].symbol = symbol;
        Tree { nodes }
    }

    /// Indices of the variables used, sorted and without repeats.
    pub fn variables(&self) -> Vec<u16> {
        let mut v: Vec<u16> = self
            .nodes
            .iter()
            .filter_map(|n| match n.symbol {
                Symbol::Var(i) => Some(i),
                _ => None,
            })
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// A 64-bit structural hash (FNV-1a over symbols, constants by bit pattern). Equal trees
    /// (under [`Tree::same_as`]) have equal hashes; it is stable across runs and platforms, so
    /// it can key caches that must be deterministic.
    pub fn structural_hash(&self) -> u64 {
        let mut h = Fnv1a::default();
        self.hash(&mut h);
        h.finish()
    }

    /// Structural identity: the same symbols in the same order, constants compared bitwise.
    pub fn same_as(&self, other: &Tree) -> bool {
        self.nodes.len() == other.nodes.len()
            && self
                .nodes
                .iter()
                .zip(&other.nodes)
                .all(|(a, b)| a.symbol.same_as(b.symbol))
    }

    /// Checks every invariant from scratch (used by tests and after deserialisation).
    ///
    /// # Errors
    /// The first violation found, as a [`TreeError`].
    pub fn validate(&self) -> Result<(), TreeError> {
        let mut copy = self.nodes.clone();
        recompute(&mut copy)?;
        for (i, (a, b)) in self.nodes.iter().zip(&copy).enumerate() {
            if a.len != b.len || a.depth != b.depth {
                return Err(TreeError::StaleCache { index: i });
            }
        }
        Ok(())
    }
}

impl PartialEq for Tree {
    /// Structural identity, see [`Tree::same_as`].
    fn eq(&self, other: &Self) -> bool {
        self.same_as(other)
    }
}

impl Eq for Tree {}

impl Hash for Tree {
    fn hash<H: Hasher>(&self, state: &mut H) {
        state.write_usize(self.nodes.len());
        for n in &self.nodes {
            n.symbol.hash_into(state);
        }
    }
}

impl TryFrom<Vec<Symbol>> for Tree {
    type Error = TreeError;
    fn try_from(symbols: Vec<Symbol>) -> Result<Tree, TreeError> {
        Tree::from_postfix(&symbols)
    }
}

impl From<Tree> for Vec<Symbol> {
    fn from(tree: Tree) -> Vec<Symbol> {
        tree.symbols().collect()
    }
}

impl fmt::Display for Symbol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Symbol::Var(i) => write!(f, "x{i}"),
            Symbol::Const(c) => write!(f, "{c}"),
            s => f.write_str(s.name()),
        }
    }
}

/// Recomputes every node's subtree length and height in one postfix pass, checking that the
/// array is a single well-formed expression.
fn recompute(nodes: &mut [Node]) -> Result<(), TreeError> {
    if nodes.is_empty() {
        return Err(TreeError::Empty);
    }
    if nodes.len() > MAX_NODES {
        return Err(TreeError::TooLarge { len: nodes.len() });
    }
    // Stack of indices of pending subtree roots.
    let mut stack: Vec<usize> = Vec::with_capacity(32);
    for i in 0..nodes.len() {
        let arity = nodes[i].symbol.arity();
        if stack.len() < arity {
            return Err(TreeError::Underflow {
                index: i,
                symbol: nodes[i].symbol.name(),
                arity,
                available: stack.len(),
            });
        }
        let mut len = 1u32;
        let mut depth = 0u16;
        for _ in 0..arity {
            let c = stack.pop().expect("checked above");
            len += nodes[c].len;
            depth = depth.max(nodes[c].depth);
        }
        nodes[i].len = len;
        nodes[i].depth = depth.saturating_add(1);
        stack.push(i);
    }
    if stack.len() != 1 {
        return Err(TreeError::Dangling { roots: stack.len() });
    }
    Ok(())
}

/// FNV-1a, 64 bit: tiny, deterministic across platforms and runs (unlike `RandomState`).
struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Hasher for Fnv1a {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Symbol::*;

    fn t(s: &[Symbol]) -> Tree {
        Tree::from_postfix(s).unwrap()
    }

    #[test]
    fn cached_lengths_and_depths() {
        // aq(x0, x1 * 3)
        let tree = t(&[Var(0), Var(1), Const(3.0), Mul, Aq]);
        let lens: Vec<usize> = tree.nodes().iter().map(Node::len).collect();
        let depths: Vec<usize> = tree.nodes().iter().map(Node::depth).collect();
        assert_eq!(lens, [1, 1, 1, 3, 5]);
        assert_eq!(depths, [1, 1, 1, 2, 3]);
        assert_eq!(tree.children(4), [0, 3]);
        assert_eq!(tree.children(3), [1, 2]);
        assert_eq!(tree.level(4), 0);
        assert_eq!(tree.level(0), 1);
        assert_eq!(tree.level(2), 2);
    }

    #[test]
    fn malformed_postfix_is_an_error() {
        assert_eq!(Tree::from_postfix(&[]).unwrap_err(), TreeError::Empty);
        assert!(matches!(
            Tree::from_postfix(&[Var(0), Add]).unwrap_err(),
            TreeError::Underflow { index: 1, .. }
        ));
        assert_eq!(
            Tree::from_postfix(&[Var(0), Var(1)]).unwrap_err(),
            TreeError::Dangling { roots: 2 }
        );
    }

    #[test]
    fn splice_recomputes_cache() {
        let tree = t(&[Var(0), Var(1), Add, Sin]);
        let repl = t(&[Var(2), Var(3), Mul, Const(1.0), Sub]);
        let out = tree.replace_subtree(1, &repl);
        assert_eq!(out.len(), 8);
        out.validate().unwrap();
        assert_eq!(out.depth(), 5);
        assert!(out.extract(5).same_as(&repl));
    }

    #[test]
    fn hash_and_identity_are_bitwise_on_constants() {
        let a = t(&[Const(0.0)]);
        let b = t(&[Const(-0.0)]);
        assert!(!a.same_as(&b));
        assert_ne!(a.structural_hash(), b.structural_hash());
        let n = t(&[Const(f64::NAN)]);
        assert!(n.same_as(&n.clone()));
    }

    #[test]
    fn serde_round_trip_is_postfix_symbols() {
        let tree = t(&[Var(0), Const(2.5), Aq, Neg]);
        let json = serde_json::to_string(&tree).unwrap();
        let back: Tree = serde_json::from_str(&json).unwrap();
        assert!(back.same_as(&tree));
        back.validate().unwrap();
        // A malformed array is rejected on load, not accepted and broken later.
        assert!(serde_json::from_str::<Tree>(r#"["Add"]"#).is_err());
    }
}
