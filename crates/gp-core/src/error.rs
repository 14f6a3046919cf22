//! The error type of `gp-core`.

use thiserror::Error;

/// What can go wrong when building, checking or parsing trees and primitive sets.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum TreeError {
    /// A tree needs at least one node.
    #[error("a tree needs at least one node, got none")]
    Empty,
    /// A function found fewer operands before it (in postfix order) than its arity.
    #[error("node {index} ({symbol}) takes {arity} operands but only {available} precede it")]
    Underflow {
        /// Position of the offending node in postfix order.
        index: usize,
        /// Name of the function.
        symbol: &'static str,
        /// Operands the function takes.
        arity: usize,
        /// Operands that were available.
        available: usize,
    },
    /// More than one expression is left at the end: the array is not a single tree.
    #[error("postfix array leaves {roots} roots, expected exactly one")]
    Dangling {
        /// Number of roots left.
        roots: usize,
    },
    /// Too many nodes for the cached `u32` subtree lengths.
    #[error("tree has {len} nodes, more than the supported maximum")]
    TooLarge {
        /// Number of nodes given.
        len: usize,
    },
    /// A node's cached subtree length or height disagrees with the tree (a corrupted tree).
    #[error("node {index} has a stale cached subtree length or height")]
    StaleCache {
        /// Position of the offending node.
        index: usize,
    },
    /// A primitive set is unusable as configured.
    #[error("invalid primitive set: {reason}")]
    InvalidPrimitiveSet {
        /// What is wrong, in words.
        reason: String,
    },
    /// Infix text could not be parsed into a tree.
    #[error(transparent)]
    Parse(#[from] ParseError),
}

/// Why infix text (see [`crate::text::parse_infix`]) is not a valid expression: where, what
/// the parser expected there and what it found instead.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("at column {column} (byte {offset}): expected {expected}, found {found}{}", hint_suffix(.hint))]
#[non_exhaustive]
pub struct ParseError {
    /// Byte offset of the offending token in the input.
    pub offset: usize,
    /// 1-based character column of the offending token (counts Unicode scalar values, so
    /// names such as `α(k-1)` do not shift it).
    pub column: usize,
    /// What would have been valid at this position, in words (e.g. ``an operand``).
    pub expected: String,
    /// What was there instead: the token in backticks, or `end of input`.
    pub found: String,
    /// A suggestion, when the mistake is a common one (e.g. `/` instead of `aq(a, b)`).
    pub hint: Option<String>,
}

fn hint_suffix(hint: &Option<String>) -> String {
    hint.as_ref()
        .map_or_else(String::new, |h| format!(" ({h})"))
}
