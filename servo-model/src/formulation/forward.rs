//! The forward model, the inputs given: `ẏ − v`, `M v̇ − q − C_gᵀλ − B u`, `ẇ − f`, `c_g`,
//! with the inputs u as the known signals (the verification by simulation, seed Sect. 3.3).

use servo_cas::Cas;

use super::form::FormulationError;
use super::form::{Draft, kinematic_rows, model_unknowns, state_rows, velocity_dots};
use crate::mechanics::motion_rows;
use crate::model::Model;

pub(super) fn forward(model: &Model, cas: &mut Cas) -> Result<Draft, FormulationError> {
    let vdots = velocity_dots(model, cas);
    let mut residual = kinematic_rows(model, cas);
    residual.extend(motion_rows(model, cas, model.multipliers(), &vdots));
    residual.extend(state_rows(model, cas));
    residual.extend(model.constraints());
    Ok(Draft {
        unknowns: model_unknowns(model, false),
        known: model.inputs().to_vec(),
        reference_orders: Vec::new(),
        residual,
        replaced: Vec::new(),
        recovered: Vec::new(),
        dummy_derivatives: None,
    })
}
