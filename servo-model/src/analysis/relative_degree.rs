//! The vector relative degree: per output, the first time derivative along the flow (λ
//! eliminated by the acceleration-level constraint) in which an input appears; it exists when
//! the decoupling matrix of those rows has full generic rank.

use servo_cas::{Cas, ExprId, Matrix};

use super::coupling::accelerations_eliminated;
use super::error::AnalysisError;
use super::flow::state_flow;
use crate::model::Model;

/// The vector relative degree of a model already at its parameter values: per output, the
/// first derivative an input appears in (within `dim x`), provided every output has one and
/// the decoupling matrix has full generic rank; `None` otherwise.
pub(super) fn vector_relative_degree(
    model: &Model,
    cas: &mut Cas,
) -> Result<Option<Vec<usize>>, AnalysisError> {
    let a = accelerations_eliminated(model, cas)?;
    let mut flow = state_flow(model, cas, &a);
    let dim = 2 * model.coordinates().len() + model.states().len();
    let inputs = model.inputs();
    let mut degrees = Vec::new();
    let mut rows: Vec<Vec<ExprId>> = Vec::new();
    for i in 0..model.outputs().len() {
        let mut e = model.outputs()[i].expr;
        let mut found = None;
        for k in 1..=dim.max(1) {
            // Each time derivative of a nonlinear output can multiply its size.
            cas.check_budget()?;
            e = flow.ddt(cas, e);
            let row: Vec<ExprId> = inputs.iter().map(|u| cas.diff(e, *u)).collect();
            if row.iter().any(|d| !cas.is_zero(*d)) {
                found = Some(k);
                rows.push(row);
                break;
            }
        }
        degrees.push(found);
    }
    let rank = if rows.is_empty() {
        0
    } else {
        let m = Matrix::from_rows(rows)?;
        cas.rank(&m)
    };
    Ok(
        (degrees.iter().all(Option::is_some) && rank == model.outputs().len())
            .then(|| degrees.iter().map(|r| r.unwrap_or(0)).collect()),
    )
}

/// The vector relative degree of `model` at its parameter values alone (cheaper than
/// [`super::analyze`], which also linearizes): `None` where the decoupling matrix is singular.
pub fn relative_degree(model: &Model) -> Result<Option<Vec<usize>>, AnalysisError> {
    let m = model.at_parameter_values();
    let mut cas = m.scratch();
    let r = vector_relative_degree(&m, &mut cas);
    cas.check_budget()?;
    r
}
