//! The back ends: a formulation [`compiled`] once into straight-line programs, rendered as
//! Rust ([`rust`]) or lowered to the run-time [`tape`]; the sparse Newton plan both carry
//! ([`sparse`]), and the index of each unknown, by Pryce's signature method (`signature`).

pub mod compiled;
pub mod rust;
mod signature;
pub mod sparse;
pub mod tape;
