//! # gp-core
//!
//! The genetic-programming engine the other crates of crane-predictor stand on: expression
//! trees in a flat postfix form, the analytic quotient and the other protected functions,
//! primitive sets, tree creation, genetic operators and fast batched evaluation.
//!
//! ```
//! use gp_core::{Symbol, Tree};
//! let t = Tree::from_postfix(&[Symbol::Var(0), Symbol::Var(1), Symbol::Aq]).unwrap();
//! assert_eq!(t.len(), 3);
//! ```
#![deny(missing_docs)]

pub mod error;
pub mod eval;
pub mod functions;
pub mod init;
pub mod ops;
pub mod primitives;
pub mod rng;
pub mod simplify;
pub mod text;
pub mod tree;

pub use error::{ParseError, TreeError};
pub use eval::{Evaluator, Wrt, eval_row, evaluate};
pub use ops::Limits;
pub use primitives::{ConstantSpec, PrimitiveSet, Variable};
pub use tree::{MAX_NODES, Node, Symbol, Tree};
