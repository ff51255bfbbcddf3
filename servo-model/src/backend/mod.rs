//! The back ends: a formulation [`compiled`] once into straight-line programs, rendered as
//! Rust ([`rust`]) or lowered to the run-time [`tape`]; the sparse Newton plan both carry
//! ([`sparse`]).

pub mod compiled;
pub mod rust;
pub mod sparse;
pub mod tape;
