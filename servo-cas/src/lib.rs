//! servo-cas: a small, exact, deterministic computer algebra core.
//!
//! Expressions live in an arena ([`Cas`]) as a hash-consed DAG: every node is interned in
//! canonical form, so structurally equal expressions share one [`ExprId`] and equality is an
//! integer comparison. Constants are exact rationals; `pi` and radicals stay exact.

mod cas;
mod diff;
mod error;
mod eval;
mod expr;
mod hoist;
mod matrix;
pub mod number;
mod order;
mod parse;
mod poly;
mod polydet;
mod print;
mod program;
mod simplify;
mod traverse;
mod trig;
mod zero;

pub use cas::Cas;
pub use error::CasError;
pub use expr::{ExprId, Func, Node, Symbol};
pub use hoist::Hoisted;
pub use matrix::Matrix;
pub use number::Rational;
pub use parse::ParseError;
pub use poly::UniPoly;
pub use program::{Op, Operand, Program};
pub use simplify::DEFAULT_EXPAND_LIMIT;
pub use zero::{RELATIVE_TOLERANCE, SAMPLE_POINTS, ZeroTest};
