//! servo-model: the model compiler of servo.
//!
//! It will hold the DSL parser (over syn/proc-macro2 tokens, with spanned errors), the model IR,
//! the derivation of the equations of motion from energies (Lagrange's equations), the analysis of
//! the servo-constraint problem (P = H M⁻¹ B, rank and realization, relative degree, DAE index,
//! internal dynamics), the inverse-model formulations (original, projected, substituted), Rust
//! emission (quote) and a compiled tape for run-time evaluation. It builds on `servo-cas` and is
//! the library that the macro, the CLI and the tests call.
//!
//! Not implemented yet: see issues 3 (DSL front end and analysis) and 4 (formulations, Jacobians
//! and code generation). This crate currently contains no code.
