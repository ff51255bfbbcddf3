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

/// The default work budget of a [`Cas`] between two `Cas::reset_work` calls (one unit per
/// operand or factor handled, per rewrite attempted, per node walked, plus the size of the
/// rationals computed). The compiler resets it at the start of every analysis, formulation
/// and tape build, so this bounds each of them. The models of `models/` need at most 51 278
/// units (the crane's analysis; `cargo run --release -p servo-model --example budget_cost`
/// bisects every stage). Past the budget the derivation stops with [`CasError::TooLarge`]
/// instead of running for minutes; the time this bounds is measured in RELIABILITY.md.
pub const DEFAULT_WORK_LIMIT: u64 = 20_000_000;
pub use zero::{RELATIVE_TOLERANCE, SAMPLE_POINTS, ZeroTest};
