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
}
