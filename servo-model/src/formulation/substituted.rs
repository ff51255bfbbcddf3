//! The substituted form, seed Sect. 3.2.3, generalized by the coordinate change of
//! Sect. 3.2.2: each output is solved for one coordinate it is affine in
//! (`z = a(y') y_k + b(y')`, the coordinate change when y_k is actuated), and `y_k`, `v_k`,
//! `v̇_k` are replaced by their expressions in the reference and the remaining coordinates;
//! the servo-constraints are then satisfied identically and dropped.

use std::collections::HashMap;

use servo_cas::{Cas, ExprId, Symbol};

use super::form::FormulationError;
use super::form::{Draft, dot, kinematic_rows, references, state_rows, velocity_dots};
use crate::mechanics::motion_rows;
use crate::model::Model;

pub(super) fn substituted(model: &Model, cas: &mut Cas) -> Result<Draft, FormulationError> {
    if model.outputs().is_empty() {
        return Err(FormulationError::NotApplicable(
            "the model has no outputs".into(),
        ));
    }
    if model
        .outputs()
        .iter()
        .any(|o| model.states().iter().any(|w| cas.depends_on(o.expr, *w)))
    {
        return Err(FormulationError::NotApplicable(
            "an output depends on a first-order state, not on the coordinates alone".into(),
        ));
    }
    let chosen = choose_replaced(model, cas)?;
    let (known, per) = references(model, cas, 2);
    let (coordinates, velocities) = (model.coordinates(), model.velocities());
    let n = coordinates.len();
    let rest: Vec<usize> = (0..n).filter(|j| !chosen.contains(j)).collect();
    let mut map: HashMap<Symbol, ExprId> = HashMap::new();
    let mut vdot_map: HashMap<Symbol, ExprId> = HashMap::new();
    for (o, &k) in chosen.iter().enumerate() {
        let yk = coordinates[k];
        let z = model.outputs()[o].expr;
        let a = cas.diff(z, yk);
        let zero = cas.zero();
        let b = cas.substitute(z, &HashMap::from([(yk, zero)]));
        let zd = cas.sym_expr(per[o][0]);
        let num = cas.sub(zd, b);
        let phi = cas.div(num, a);
        let phi = cas.simplify(phi);
        // v_k = dφ/dt, v̇_k = d²φ/dt² (the remaining v̇ as dot symbols).
        let mut vterms = Vec::new();
        for &j in &rest {
            let d = cas.diff(phi, coordinates[j]);
            let vj = cas.sym_expr(velocities[j]);
            vterms.push(cas.mul2(d, vj));
        }
        let d0 = cas.diff(phi, per[o][0]);
        let z1 = cas.sym_expr(per[o][1]);
        vterms.push(cas.mul2(d0, z1));
        let vphi = cas.add(&vterms);
        let vphi = cas.simplify(vphi);
        let mut aterms = Vec::new();
        for &j in &rest {
            let dy = cas.diff(vphi, coordinates[j]);
            let vj = cas.sym_expr(velocities[j]);
            aterms.push(cas.mul2(dy, vj));
            let dv = cas.diff(vphi, velocities[j]);
            let vd = dot(cas, velocities[j]);
            let vde = cas.sym_expr(vd);
            aterms.push(cas.mul2(dv, vde));
        }
        for step in 0..2 {
            let d = cas.diff(vphi, per[o][step]);
            let next = cas.sym_expr(per[o][step + 1]);
            aterms.push(cas.mul2(d, next));
        }
        let aphi = cas.add(&aterms);
        let aphi = cas.simplify(aphi);
        map.insert(yk, phi);
        map.insert(velocities[k], vphi);
        let vkdot = dot(cas, velocities[k]);
        vdot_map.insert(vkdot, aphi);
    }
    let kin = kinematic_rows(model, cas);
    let mut residual: Vec<ExprId> = rest.iter().map(|&j| kin[j]).collect();
    let vdots = velocity_dots(model, cas);
    let mut full = motion_rows(model, cas, model.multipliers(), &vdots);
    full.extend(state_rows(model, cas));
    full.extend(model.constraints());
    let mut all = map.clone();
    all.extend(vdot_map);
    for e in full {
        let s = cas.substitute(e, &all);
        residual.push(s);
    }
    let mut unknowns: Vec<Symbol> = rest.iter().map(|&j| coordinates[j]).collect();
    unknowns.extend(rest.iter().map(|&j| velocities[j]));
    unknowns.extend(model.multipliers());
    unknowns.extend(model.states());
    unknowns.extend(model.inputs());
    let replaced = chosen.iter().map(|&k| coordinates[k]).collect();
    let mut recovered: Vec<(Symbol, ExprId)> = Vec::new();
    for &k in &chosen {
        let (y, v) = (coordinates[k], velocities[k]);
        recovered.push((y, map[&y]));
        recovered.push((v, map[&v]));
    }
    Ok(Draft {
        unknowns,
        known,
        reference_orders: vec![2; model.outputs().len()],
        residual,
        replaced,
        recovered,
        dummy_derivatives: None,
    })
}

/// For each output, a coordinate it is affine in, that no other output reaches, with a
/// coefficient free of the other chosen coordinates. Actuated coordinates first (the
/// coordinate change of Sect. 3.2.2 replaces y_a by z).
fn choose_replaced(model: &Model, cas: &mut Cas) -> Result<Vec<usize>, FormulationError> {
    let n = model.coordinates().len();
    let actuated: Vec<bool> = (0..n)
        .map(|i| {
            (0..model.inputs().len()).any(|k| !cas.is_zero_literal(model.input_matrix().get(i, k)))
        })
        .collect();
    let mut order: Vec<usize> = (0..n).filter(|i| actuated[*i]).collect();
    order.extend((0..n).filter(|i| !actuated[*i]));
    let mut chosen: Vec<usize> = Vec::new();
    for (o, out) in model.outputs().iter().enumerate() {
        let pick = order.iter().copied().find(|&k| {
            if chosen.contains(&k) {
                return false;
            }
            let yk = model.coordinates()[k];
            if !cas.depends_on(out.expr, yk) {
                return false;
            }
            let a = cas.diff(out.expr, yk);
            let a2 = cas.diff(a, yk);
            if !cas.is_zero(a2) {
                return false;
            }
            let others_reach = model
                .outputs()
                .iter()
                .enumerate()
                .any(|(p, q)| p != o && cas.depends_on(q.expr, yk));
            let coefficient_free = chosen
                .iter()
                .all(|&c| !cas.depends_on(a, model.coordinates()[c]));
            !others_reach && coefficient_free && !cas.is_zero(a)
        });
        match pick {
            Some(k) => chosen.push(k),
            None => {
                return Err(FormulationError::NotApplicable(format!(
                    "output `{}` is not affine in a coordinate of its own, so it cannot replace one",
                    out.name
                )));
            }
        }
    }
    Ok(chosen)
}
