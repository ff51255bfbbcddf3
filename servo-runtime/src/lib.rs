//! servo-runtime: the real-time side of servo.
//!
//! It defines the contract every compiled model implements, [`Dae`] (generated code through
//! `servo_model!`, and the run-time tape of the CLI), the fixed-step integrators over it
//! ([`Integrator`]: implicit Euler, linear implicit Euler, BDF 2–5, Radau IIA, with Newton and
//! caller-owned buffers, no allocation in a step; [`FixedEuler`]: the same implicit Euler on
//! arrays sized at compile time, for real-time loops), consistent initial values, trajectories,
//! and the math the generated code calls ([`math`]), so that generated code names only
//! `servo_runtime::…` paths. `no_std` without the default `std` feature; with it, the tape
//! ([`tape`]) and the one-call solve [`integrate`] over a [`Schedule`].
#![cfg_attr(not(feature = "std"), no_std)]

pub mod analysis;
#[cfg(feature = "std")]
pub mod band;
pub mod dae;
pub mod dummies;
pub mod filter;
pub mod fixed;
pub mod integrator;
#[cfg(feature = "std")]
pub mod inversion;
pub mod linalg;
pub mod math;
mod newton;
#[cfg(feature = "std")]
pub mod run;
pub mod sampled;
pub mod start;
#[cfg(feature = "std")]
pub mod tape;
pub mod trajectory;

pub use analysis::{ModelAnalysis, NotSmoothEnough, Realization};
#[cfg(feature = "std")]
pub use dae::OwnedDummyDerivatives;
pub use dae::{Dae, DummyDerivatives, FormulationKind, Sparsity};
pub use filter::{FilterError, StateVariableFilter};
pub use fixed::FixedEuler;
pub use integrator::{
    Buffers, Integrator, Method, NewtonOptions, SolveError, StepStats, consistent_initial_values,
};
#[cfg(feature = "std")]
pub use inversion::{InverseTrajectory, InversionError, Window, stable_inversion};
#[cfg(feature = "std")]
pub use linalg::OwnedPlan;
pub use linalg::SparsePlan;
#[cfg(feature = "std")]
pub use run::{
    Schedule, consistent_start, integrate, integrate_from, integrate_from_state, static_equilibrium,
};
pub use sampled::Sampled;
pub use start::{at_rest, is_at_rest, moving_start, transfer_state};
pub use trajectory::{
    PreparedSmoothstep, Smoothstep, Trajectory, TrajectoryError, reference_signals,
};
