//! The projected form, seed Eqs. 3.16–3.19: `ẏ = v`, `Gᵀ(M v̇ − q − B u) = 0`,
//! `H M⁻¹(q + B u) + Ḣ v − z̈_d = 0`, `z − z_d = 0`, with `H G = 0` (Eq. 3.14). For
//! mechanical models in minimal coordinates.

// Matrix code indexes rows and columns together.
#![allow(clippy::needless_range_loop)]

use servo_cas::{Cas, ExprId, Matrix};

use super::form::FormulationError;
use super::form::{Draft, kinematic_rows, references, velocity_dots};
use crate::analysis::{AnalysisError, output_jacobian};
use crate::mechanics::motion_rows;
use crate::model::Model;

pub(super) fn projected(model: &Model, cas: &mut Cas) -> Result<Draft, FormulationError> {
    if model.outputs().is_empty() {
        return Err(FormulationError::NotApplicable(
            "the model has no outputs".into(),
        ));
    }
    if !model.constraints().is_empty() {
        return Err(FormulationError::NotApplicable(
            "the projection of Eqs. 3.16–3.19 is for models in minimal coordinates (no geometric constraints)".into(),
        ));
    }
    if !model.states().is_empty() {
        return Err(FormulationError::NotApplicable(
            "the projection of Eqs. 3.16–3.19 is for mechanical models (no first-order states)"
                .into(),
        ));
    }
    let (m, n) = (model.outputs().len(), model.coordinates().len());
    let (known, per) = references(model, cas, 2);
    let h = output_jacobian(model, cas);
    let g = cas.null_space(&h);
    if g.cols() != n - m {
        return Err(FormulationError::NotApplicable(
            "the output Jacobian H does not have full rank".into(),
        ));
    }
    let vdots = velocity_dots(model, cas);
    let motion = motion_rows(model, cas, &[], &vdots);
    let mut residual = kinematic_rows(model, cas);
    for c in 0..g.cols() {
        let terms: Vec<ExprId> = (0..n).map(|i| cas.mul2(g.get(i, c), motion[i])).collect();
        residual.push(cas.add(&terms));
    }
    // X = M⁻¹ [q | B] by a solve.
    let mut rhs = Matrix::zeros(n, 1 + m, cas.zero());
    for i in 0..n {
        rhs.set(i, 0, model.forces()[i]);
        for k in 0..m {
            rhs.set(i, 1 + k, model.input_matrix().get(i, k));
        }
    }
    let x = cas
        .solve(model.mass_matrix(), &rhs)
        .map_err(|_| AnalysisError::SingularMassMatrix("M(y) is not invertible".into()))?;
    for o in 0..m {
        let mut terms = Vec::new();
        // H M⁻¹ (q + B u)
        for i in 0..n {
            terms.push(cas.mul2(h.get(o, i), x.get(i, 0)));
            for (k, u) in model.inputs().iter().enumerate() {
                let ue = cas.sym_expr(*u);
                let t = cas.mul2(x.get(i, 1 + k), ue);
                terms.push(cas.mul2(h.get(o, i), t));
            }
        }
        // Ḣ v = Σ_j ∂(H v)/∂y_j v_j
        let mut hv = Vec::new();
        for i in 0..n {
            let vi = cas.sym_expr(model.velocities()[i]);
            hv.push(cas.mul2(h.get(o, i), vi));
        }
        let hv = cas.add(&hv);
        for j in 0..n {
            let d = cas.diff(hv, model.coordinates()[j]);
            let vj = cas.sym_expr(model.velocities()[j]);
            terms.push(cas.mul2(d, vj));
        }
        let zdd = cas.sym_expr(per[o][2]);
        terms.push(cas.neg(zdd));
        residual.push(cas.add(&terms));
    }
    for (o, r) in model.outputs().iter().zip(&per) {
        let re = cas.sym_expr(r[0]);
        residual.push(cas.sub(o.expr, re));
    }
    let mut unknowns = model.coordinates().to_vec();
    unknowns.extend(model.velocities());
    unknowns.extend(model.inputs());
    Ok(Draft {
        unknowns,
        known,
        reference_orders: vec![2; m],
        residual,
        replaced: Vec::new(),
        recovered: Vec::new(),
        dummy_derivatives: None,
    })
}
