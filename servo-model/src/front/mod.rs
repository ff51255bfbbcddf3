//! The front end: DSL text or tokens to a valid [`Model`], or every error with its span.
//!
//! [`parser`] turns proc-macro2 tokens into the spanned [`ast`] (never panicking, all
//! errors collected); `lower` builds every expression in the CAS and checks it
//! against DESIGN.md's rules (`validate`), with the declarations (`scope`), constant and
//! integer evaluation (`constant`, `integer`) and the `let` bookkeeping (`lets`) working on the
//! state they share (`context`); the equations of motion of the energy form come from
//! [`crate::mechanics`]. The accepted sizes are in `limits`.

pub mod ast;
pub(crate) mod constant;
mod context;
mod integer;
mod lets;
mod limits;
mod lower;
mod multibody;
pub mod parser;
mod scope;
mod validate;

use std::collections::HashMap;

pub use constant::constant_number;
pub use limits::{LOWERING_WORK_LIMIT, MAX_DIMENSION, MAX_EXPONENT, MAX_SIZE, MAX_SUM_TERMS};
pub(crate) use scope::is_rust_keyword;

use crate::diagnostic::Diagnostics;
use crate::model::Model;
use ast::ModelAst;

/// Parse and lower every model of a `.servo` source. `consts` overrides `const` sizes by name.
pub fn compile_source(src: &str, consts: &HashMap<String, i64>) -> Result<Vec<Model>, Diagnostics> {
    let asts = parser::parse_source(src)?;
    let mut out = Vec::new();
    let mut diags = Diagnostics::default();
    for ast in &asts {
        match lower(ast, consts) {
            Ok(m) => out.push(m),
            Err(d) => diags.0.extend(d.0),
        }
    }
    if diags.is_empty() {
        Ok(out)
    } else {
        Err(diags)
    }
}

/// Lower one model. `consts` overrides `const` sizes by name (`--const f=8`); an override
/// naming no `const` of the model is an error.
pub fn lower(ast: &ModelAst, consts: &HashMap<String, i64>) -> Result<Model, Diagnostics> {
    let mut l = lower::Lowerer::new(ast);
    l.run(consts);
    if l.cx.diags.is_empty() {
        Ok(l.finish())
    } else {
        Err(l.cx.diags)
    }
}
