//! servo-runtime: the real-time side of servo.
//!
//! It will be a `#![no_std]`-capable, allocation-free set of integrators over generated code or
//! a run-time tape: Newton's method, implicit Euler, linear implicit Euler, higher-order
//! fixed-step methods (BDF, Radau IIA), consistent initialization, forward simulation,
//! trajectories (`smoothstep` with exact derivatives) and per-step diagnostics.
//!
//! Not implemented yet: see issue 5. This crate currently contains no code; it is only set up to
//! build without `std` from the start (`cargo build -p servo-runtime --no-default-features`).
#![cfg_attr(not(feature = "std"), no_std)]
