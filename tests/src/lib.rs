//! tests: cross-crate integration tests for servo: reproduction of the seed paper's results,
//! insta snapshots of generated Jacobians, and trybuild compile-fail cases for every DSL error
//! class.
//!
//! Not implemented yet: see issues 4-6. This crate currently contains no tests.
