//! servo-seed: the seed paper's experiments (Sect. 4) and its analytic references, in one
//! place for `servo paper` and the tests.
//!
//! - [`references`]: the analytic inverses (Eq. 4.7; Eq. 4.74 generalized to f masses, by
//!   two independent methods) and reference solutions (an RK4 integration of the internal
//!   dynamics Eq. 4.37), derived independently of the compiler;
//! - [`experiments`]: what the seed runs, as data: model files, the parameters of Tables 2,
//!   3 and 5, trajectories, step sizes, formulations and methods, and the structural
//!   Tables 1 and 4;
//! - [`rational`] and [`poly`]: the exact rationals and coefficient vectors the chain's
//!   references are computed in.
//!
//! The crate does not depend on servo-model: the references are the oracle the compiler is
//! checked against, so they must never call it.

pub mod experiments;
pub mod poly;
pub mod rational;
pub mod references;
