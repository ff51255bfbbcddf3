//! servo-cas: a small, exact, deterministic computer algebra core.
//!
//! Expressions live in an arena ([`Cas`]) as a hash-consed DAG: every node is interned in
//! canonical form, so structurally equal expressions share one [`ExprId`] and equality is an
//! integer comparison. Constants are exact rationals; `pi` and radicals stay exact.

mod cas;
mod diff;
mod error;
mod eval;
mod traverse;
mod expr;
pub mod number;
mod order;
mod parse;
mod print;
mod trig;

pub use cas::Cas;
pub use error::CasError;
pub use expr::{ExprId, Func, Node, Symbol};
pub use number::Rational;
pub use parse::ParseError;
