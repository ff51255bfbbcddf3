//! The seed's analytic inverses and reference solutions, derived independently of the
//! compiler: pure math on f64 and, for the chain, exact rationals ([`crate::rational`]).
//! Nothing here calls servo-model; the tests hold the compiler against these.
//!
//! - [`mass_on_car`]: Eq. 4.7, the flat inverse of the mass-on-car (α = 0, d = 0);
//! - [`extended`]: Eq. 4.37, the internal dynamics of the extended mass-on-car, and its RK4
//!   integration with the leading error coefficient of implicit Euler;
//! - [`chain`]: Eq. 4.74 generalized to f masses, by the elimination of Eqs. 4.70–4.73 and,
//!   independently, by the transfer function (Eq. 4.69 generalized); the damped chain;
//! - [`crane`]: beyond the seed, the planar overhead crane's flat inverse (the load position
//!   as the flat output);
//! - [`lever`]: beyond the seed, the exact bounded, non-causal inverse of the mass-on-car with
//!   a non-minimum-phase lever output (stable inversion).

pub mod chain;
pub mod crane;
pub mod extended;
pub mod lever;
pub mod mass_on_car;
