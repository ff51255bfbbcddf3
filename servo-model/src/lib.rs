//! servo-model: the model compiler of servo.
//!
//! Stages with one job each, every one a module whose input and output types say what it
//! guarantees (STYLE.md, after thiserror):
//!
//! - [`front`]: DSL tokens → spanned AST ([`front::parser`]) → a valid [`Model`] (names
//!   resolved, constants evaluated, expressions built and checked, all errors collected as
//!   [`Diagnostics`]);
//! - [`mechanics`]: energies → M, q, B by Lagrange's equations, and `q + C_gᵀλ + B u`;
//! - [`analysis`]: P, realization, relative degree, index, internal and zero dynamics, as
//!   values; [`report`] turns them into text;
//! - [`formulation`]: the original, projected, substituted, extended (index-1) and forward
//!   DAEs with their Jacobians;
//! - [`backend`]: each formulation [`Compiled`] once into straight-line programs (the whole
//!   numeric contract), rendered as Rust or lowered to the run-time tape;
//! - [`pipeline`]: model → artifacts (analysis, formulations, compiled programs), for the
//!   macro ([`expand`]), the CLI and the tests alike.
//!
//! Data flows one way; a [`Model`] is never mutated once built (each stage derives in its own
//! copy of the model's CAS arena), and no module depends on a later stage.

pub mod analysis;
pub mod backend;
pub mod diagnostic;
pub mod expand;
pub mod formulation;
pub mod front;
pub mod mechanics;
pub mod model;
pub mod pipeline;
pub mod reference;
pub mod report;

pub use analysis::equilibrium::rest_state;
pub use analysis::{Analysis, AnalysisError, Warning, analyze, relative_degree};
pub use backend::compiled::{CompileError, Compiled, Source};
pub use diagnostic::{Diagnostic, Diagnostics};
pub use formulation::{Formulation, FormulationError, FormulationKind, available, formulate};
pub use front::parser::{parse_expression, parse_models, parse_source};
pub use front::{LOWERING_WORK_LIMIT, SOLVE_COLUMNS, compile_source, constant_number, lower};
pub use model::{Form, Model, Output, Parameter, ParameterError};
pub use pipeline::{Artifacts, PipelineError, artifacts, codegen_source, compile, emit, tape};
pub use reference::{ExpressionReference, ReferenceError};
pub use report::text_report;
pub use servo_runtime::Realization;
