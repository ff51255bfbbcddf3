//! servo-runtime: the real-time side of servo.
//!
//! Today it defines the contract every compiled model implements, [`Dae`] (generated code
//! through `servo_model!`, and the run-time tape of the CLI), and re-exports the math the
//! generated code calls ([`math`]), so that generated code names only `servo_runtime::…`
//! paths. The integrators (Newton, implicit Euler, BDF, Radau IIA), consistent
//! initialization, trajectories and diagnostics arrive with issue 5.
#![cfg_attr(not(feature = "std"), no_std)]

pub mod analysis;
pub mod dae;
pub mod integrator;
pub mod linalg;
pub mod math;
pub mod sampled;
#[cfg(feature = "std")]
pub mod tape;
pub mod trajectory;

pub use analysis::{ModelAnalysis, Realization};
pub use dae::{Dae, FormulationKind, Sparsity};
pub use integrator::{
    Buffers, Integrator, Method, NewtonOptions, SolveError, StepStats, consistent_initial_values,
};
pub use linalg::SparsePlan;
pub use sampled::Sampled;
pub use trajectory::{Smoothstep, Trajectory, TrajectoryError};
