//! servo-derive: the thin proc-macro crate that will provide `servo_model!`.
//!
//! The macro will parse a model written in the servo DSL (inline, or from a `.servo` file with
//! `servo_model!(file = "...")`), hand it to `servo-model` for checking, analysis and
//! formulation, and emit the specialized, allocation-free residual and Jacobian code that runs
//! on `servo-runtime`. All logic will live in `servo-model`; this crate stays a few lines.
//!
//! Not implemented yet: see issue 4. This crate currently exports no macro.
