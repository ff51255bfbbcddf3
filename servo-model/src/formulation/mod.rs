//! Inverse-model formulations: the servo-constraint DAE written as `F(t, w, ẇ, k) = 0`, in
//! the forms of seed Sect. 3.2, with symbolic Jacobians. One module per form (`original`,
//! `projected`, `substituted`, `extended`, `forward`), each building a draft that [`form`]
//! assembles.
//!
//! Conventions shared by every form (the generated code and the snapshots follow them):
//! - unknowns w in the order coordinates y, velocities v, multipliers λ, first-order states,
//!   inputs u (each group in declaration order, removed entries skipped);
//! - the derivative of unknown `name` is the symbol `dot(name)`; `der(x)` is the velocity
//!   of coordinate `x`, itself an unknown;
//! - equations in the order kinematics `ẏ − v`, equations of motion
//!   `M v̇ − q − C_gᵀλ − B u` (M-scaled rows, as seed Eq. 4.77, not the M⁻¹-scaled rows of
//!   Eq. 4.76), first-order dynamics `ẇ − f`, geometric constraints `c_g`, then the
//!   servo-constraints `z − z_d`;
//! - the known signals k: per output, `z_d^(0) … z_d^(d)` (symbols `z_d`, `z_d'`, `z_d''`),
//!   or the inputs u for the forward model.

mod extended;
pub mod form;
mod forward;
mod original;
mod projected;
mod substituted;

pub use form::{Formulation, FormulationError};
pub use servo_runtime::FormulationKind;

use crate::model::Model;

/// Build form `kind` of `model`. The parameters stay symbolic, except in the extended form,
/// which is derived at the model's parameter values (`Model::with_parameters` sets them).
///
/// The derivation runs on the CAS work budget ([`servo_cas::DEFAULT_WORK_LIMIT`] unless the
/// model sets another): past it the result is `Err(… CasError::TooLarge …)`, not an unbounded
/// derivation.
pub fn formulate(model: &Model, kind: FormulationKind) -> Result<Formulation, FormulationError> {
    let at_values;
    let base = if kind == FormulationKind::Extended {
        at_values = model.at_parameter_values();
        &at_values
    } else {
        model
    };
    let mut cas = base.scratch();
    let draft = match kind {
        FormulationKind::Original => original::original(base, &mut cas),
        FormulationKind::Projected => projected::projected(base, &mut cas),
        FormulationKind::Substituted => substituted::substituted(base, &mut cas),
        FormulationKind::Extended => extended::extended(base, &mut cas),
        FormulationKind::Forward => forward::forward(base, &mut cas),
    };
    // Past the budget the CAS stops early: whatever was derived (or failed) is unusable.
    cas.check_budget()?;
    form::assemble(base, cas, kind, draft?)
}

/// Every form that applies to `model`, in [`FormulationKind::ALL`] order, with the reasons
/// for the ones that do not.
pub fn available(model: &Model) -> (Vec<Formulation>, Vec<(FormulationKind, FormulationError)>) {
    let mut ok = Vec::new();
    let mut not = Vec::new();
    for k in FormulationKind::ALL {
        match formulate(model, k) {
            Ok(f) => ok.push(f),
            Err(e) => not.push((k, e)),
        }
    }
    (ok, not)
}
