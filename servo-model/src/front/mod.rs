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
pub use scope::SOLVE_COLUMNS;
pub(crate) use scope::{formulation_type_suffix, is_rust_keyword, type_clash};

use crate::diagnostic::Diagnostics;
use crate::model::Model;
use ast::ModelAst;

/// Parse and lower every model of a `.servo` source. `consts` overrides `const` sizes by name.
pub fn compile_source(src: &str, consts: &HashMap<String, i64>) -> Result<Vec<Model>, Diagnostics> {
    let asts = parser::parse_source(src)?;
    let mut out = Vec::new();
    let mut diags = Diagnostics::default();
    for i in 0..asts.len() {
        match lower_in_file(&asts, i, consts) {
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

/// Lower model `i` of a file's `asts`, with the rules of a file: a name an earlier model
/// has is an error (two types of one name in generated code), so is a name whose generated
/// types meet an earlier model's (`MOriginal` after `M`, whose original formulation is the
/// type `MOriginal`), and so is a model that declares neither coordinates nor states
/// (nothing to move).
pub fn lower_in_file(
    asts: &[ModelAst],
    i: usize,
    consts: &HashMap<String, i64>,
) -> Result<Model, Diagnostics> {
    let ast = &asts[i];
    let mut diags = Diagnostics::default();
    if let Some(first) = asts[..i].iter().find(|a| a.name == ast.name) {
        let at = first.name.span().start();
        diags.push(
            ast.name.span(),
            format!(
                "a second model named `{}`: the first is at line {}, column {}; model names must differ within a file",
                ast.name,
                at.line,
                at.column + 1
            ),
        );
        return Err(diags);
    }
    if let Some((_, message)) = type_clash(asts, i) {
        diags.push(ast.name.span(), message);
        return Err(diags);
    }
    let m = lower(ast, consts)?;
    if m.coordinates().is_empty() && m.states().is_empty() {
        diags.push(
            ast.name.span(),
            format!(
                "model `{}` declares no coordinates and no states: there is nothing to move or to analyse",
                ast.name
            ),
        );
        return Err(diags);
    }
    if m.inputs().is_empty() {
        // Nothing to invert: P, the realization and the index would describe no input.
        diags.push(
            ast.name.span(),
            format!(
                "model `{}` declares no inputs (and so no outputs): the inverse model computes the inputs that make the outputs follow their references, so it needs at least one of each",
                ast.name
            ),
        );
        return Err(diags);
    }
    Ok(m)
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
