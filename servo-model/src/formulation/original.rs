//! The original form, seed Eqs. 3.1–3.4: kinematics, equations of motion (with the
//! multipliers of the geometric constraints), first-order dynamics, the geometric
//! constraints and the servo-constraints `z − z_d`.

use servo_cas::Cas;

use super::form::FormulationError;
use super::form::{Draft, kinematic_rows, model_unknowns, references, state_rows, velocity_dots};
use crate::mechanics::motion_rows;
use crate::model::Model;

pub(super) fn original(model: &Model, cas: &mut Cas) -> Result<Draft, FormulationError> {
    if model.outputs().is_empty() {
        return Err(FormulationError::NotApplicable(
            "the model has no outputs (no servo-constraints)".into(),
        ));
    }
    let (known, per) = references(model, cas, 0);
    let vdots = velocity_dots(model, cas);
    let mut residual = kinematic_rows(model, cas);
    residual.extend(motion_rows(model, cas, model.multipliers(), &vdots));
    residual.extend(state_rows(model, cas));
    residual.extend(model.constraints());
    for (o, r) in model.outputs().iter().zip(&per) {
        let re = cas.sym_expr(r[0]);
        residual.push(cas.sub(o.expr, re));
    }
    Ok(Draft {
        unknowns: model_unknowns(model, true),
        known,
        reference_orders: vec![0; model.outputs().len()],
        residual,
        replaced: Vec::new(),
        recovered: Vec::new(),
        dummy_derivatives: None,
    })
}
