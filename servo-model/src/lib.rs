//! servo-model: the model compiler of servo.
//!
//! Stages, each a module whose types say what it guarantees (STYLE.md, after thiserror):
//! parse ([`parser`], a spanned [`ast`] and all errors as [`Diagnostics`]) → lower (names
//! resolved, expressions built in the CAS) → validate → analyse → formulate → emit.
//!
//! Emission goes through [`compiled`]: one set of straight-line programs per formulation,
//! parameter-only subexpressions hoisted out, rendered as Rust ([`emit`], the macro's
//! [`expand`]) or lowered to the run-time [`tape`].

pub mod analysis;
pub mod ast;
pub mod compiled;
pub mod diagnostic;
pub mod emit;
pub mod expand;
pub mod extended;
pub mod formulation;
pub mod lower;
pub mod model;
pub mod parser;
pub mod report;
pub mod sparse;
pub mod stub;
pub mod tape;

pub use analysis::{
    Analysis, AnalysisError, Realization, add_symbolic_transfer_function, analyze, coupling_matrix,
    relative_degree, transfer_function,
};
pub use diagnostic::{Diagnostic, Diagnostics};
pub use emit::{EmitError, codegen_source, emit_model};
pub use formulation::{Formulation, FormulationError, Kind, available, formulate};
pub use lower::{LOWERING_WORK_LIMIT, compile_source, constant_value, lower};
pub use model::{Form, Model, Output, Parameter};
pub use parser::{parse_expression, parse_models, parse_source};
pub use report::text_report;
