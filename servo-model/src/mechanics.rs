//! The mechanics every stage shares: the equations of motion from energies (Lagrange's
//! equations), and the right-hand side of seed Eq. 2.9, `q + C_gᵀλ + B u`, written once.
//!
//! Lagrange's equations `d/dt ∂T/∂v − ∂T/∂y + ∂V/∂y + ∂D/∂v = Q(y, v, u)` give
//! `M = ∂²T/∂v∂v`, `q = ∂T/∂y − (∂²T/∂v∂y) v − ∂²T/∂v∂t − ∂V/∂y − ∂D/∂v + Q|_{u=0}` and
//! `B = ∂Q/∂u`.

use std::collections::{HashMap, HashSet};

use servo_cas::{Cas, ExprId, Func, Matrix, Node, Symbol};

use crate::model::Model;

/// The energy form of a model: what Lagrange's equations are taken of.
pub(crate) struct Lagrangian<'a> {
    /// T(y, v, t).
    pub(crate) kinetic: ExprId,
    /// V(y, w, t).
    pub(crate) potential: ExprId,
    /// D(y, v, w, t), Rayleigh's dissipation function.
    pub(crate) dissipation: ExprId,
    /// Q(y, v, w, t, u), one per coordinate, affine in u.
    pub(crate) generalized: &'a [ExprId],
    pub(crate) coordinates: &'a [Symbol],
    pub(crate) velocities: &'a [Symbol],
    pub(crate) inputs: &'a [Symbol],
    pub(crate) time: Symbol,
}

/// `M v̇ = q + B u`.
pub(crate) struct EquationsOfMotion {
    pub(crate) mass_matrix: Matrix,
    pub(crate) forces: Vec<ExprId>,
    pub(crate) input_matrix: Matrix,
}

/// The kinetic energy is not quadratic in the velocities: its Hessian depends on them.
pub(crate) struct NotQuadratic;

/// The largest expression (DAG nodes) [`smaller_trig`] tries to rewrite: the canonical form
/// multiplies sums out, which for a large expression costs more than it can save.
const TRIG_REDUCTION_MAX_NODES: usize = 4000;

/// `e` or its trigonometric canonical form ([`Cas::reduce_trig`]), whichever has fewer
/// nodes (`e` on a tie, or where the rewrite fails). Only for sines and cosines of the
/// coordinates (DESIGN.md: angle sums of coordinates): functions of parameters alone are
/// constants of the model, computed once, and stay as written.
fn smaller_trig(cas: &mut Cas, e: ExprId, coordinates: &HashSet<Symbol>) -> ExprId {
    let order = cas.topological_order(&[e]);
    let size = order.len();
    if size > TRIG_REDUCTION_MAX_NODES {
        return e;
    }
    let of_coordinates = order.iter().any(|n| match cas.node(*n) {
        Node::Func(Func::Sin | Func::Cos, x) => cas.depends_on_any(*x, coordinates),
        _ => false,
    });
    if !of_coordinates {
        return e;
    }
    match cas.reduce_trig(e) {
        Ok(r) if cas.topological_order(&[r]).len() < size => r,
        _ => e,
    }
}

/// M, q and B by Lagrange's equations.
pub(crate) fn lagrange(cas: &mut Cas, l: &Lagrangian) -> Result<EquationsOfMotion, NotQuadratic> {
    let n = l.coordinates.len();
    let zero = cas.zero();
    let mut mass = Matrix::zeros(n, n, zero);
    let mut forces = Vec::with_capacity(n);
    let mut quadratic = true;
    let velocity_set: HashSet<Symbol> = l.velocities.iter().copied().collect();
    let no_inputs: HashMap<Symbol, ExprId> = l.inputs.iter().map(|u| (*u, zero)).collect();
    // The energies in the trigonometric canonical form where it is smaller (a link's
    // ½m(ẋ² + ẏ²) with x, y sums of l·cos, l·sin collapses to the hand derivation's terms
    // in cos of the relative angles), so M, q and everything derived from them stay small.
    let coordinate_set: HashSet<Symbol> = l.coordinates.iter().copied().collect();
    let kinetic = smaller_trig(cas, l.kinetic, &coordinate_set);
    let potential = smaller_trig(cas, l.potential, &coordinate_set);
    for i in 0..n {
        let dt_dv = cas.diff(kinetic, l.velocities[i]);
        for (j, vj) in l.velocities.iter().enumerate() {
            let mij = cas.diff(dt_dv, *vj);
            if cas.depends_on_any(mij, &velocity_set) {
                quadratic = false;
            }
            let mij = cas.simplify(mij);
            let mij = smaller_trig(cas, mij, &coordinate_set);
            mass.set(i, j, mij);
        }
        let mut terms = vec![cas.diff(kinetic, l.coordinates[i])];
        for j in 0..n {
            let g = cas.diff(dt_dv, l.coordinates[j]);
            let vj = cas.sym_expr(l.velocities[j]);
            let gv = cas.mul2(g, vj);
            terms.push(cas.neg(gv));
        }
        let dtt = cas.diff(dt_dv, l.time);
        terms.push(cas.neg(dtt));
        let dv = cas.diff(potential, l.coordinates[i]);
        terms.push(cas.neg(dv));
        let dd = cas.diff(l.dissipation, l.velocities[i]);
        terms.push(cas.neg(dd));
        terms.push(cas.substitute(l.generalized[i], &no_inputs));
        let qi = cas.add(&terms);
        let qi = cas.simplify(qi);
        forces.push(smaller_trig(cas, qi, &coordinate_set));
    }
    if !quadratic {
        return Err(NotQuadratic);
    }
    let mut b = Matrix::zeros(n, l.inputs.len(), zero);
    for (i, g) in l.generalized.iter().enumerate() {
        for (k, u) in l.inputs.iter().enumerate() {
            let bik = cas.diff(*g, *u);
            b.set(i, k, bik);
        }
    }
    Ok(EquationsOfMotion {
        mass_matrix: mass,
        forces,
        input_matrix: b,
    })
}

/// C_g = ∂c_g/∂y, n_c × n.
pub(crate) fn constraint_jacobian(model: &Model, cas: &mut Cas) -> Matrix {
    let (k, n) = (model.constraints().len(), model.coordinates().len());
    let zero = cas.zero();
    let mut c = Matrix::zeros(k, n, zero);
    for i in 0..k {
        for j in 0..n {
            let d = cas.diff(model.constraints()[i], model.coordinates()[j]);
            c.set(i, j, d);
        }
    }
    c
}

/// The terms of row `i` of `q + C_gᵀλ + B u` (seed Eq. 2.9), with the multipliers
/// `lambdas` (empty where λ is eliminated or there are no constraints) and the inputs as
/// symbols; `cg` is [`constraint_jacobian`].
fn force_terms(
    model: &Model,
    cas: &mut Cas,
    cg: &Matrix,
    lambdas: &[Symbol],
    i: usize,
) -> Vec<ExprId> {
    let mut terms = vec![model.forces()[i]];
    for (c, l) in lambdas.iter().enumerate() {
        let le = cas.sym_expr(*l);
        terms.push(cas.mul2(cg.get(c, i), le));
    }
    for (k, u) in model.inputs().iter().enumerate() {
        let ue = cas.sym_expr(*u);
        terms.push(cas.mul2(model.input_matrix().get(i, k), ue));
    }
    terms
}

/// `q + C_gᵀλ + B u`, one entry per coordinate (see [`force_terms`]).
pub(crate) fn applied_forces(model: &Model, cas: &mut Cas, lambdas: &[Symbol]) -> Vec<ExprId> {
    let cg = constraint_jacobian(model, cas);
    (0..model.coordinates().len())
        .map(|i| {
            let terms = force_terms(model, cas, &cg, lambdas, i);
            cas.add(&terms)
        })
        .collect()
}

/// The equations of motion as residual rows, `M v̇ − q − C_gᵀλ − B u`, with `v̇` given as
/// the symbols `vdots` (seed Eq. 3.2; M-scaled rows, as seed Eq. 4.77).
pub(crate) fn motion_rows(
    model: &Model,
    cas: &mut Cas,
    lambdas: &[Symbol],
    vdots: &[Symbol],
) -> Vec<ExprId> {
    let cg = constraint_jacobian(model, cas);
    let n = model.coordinates().len();
    let mut rows = Vec::with_capacity(n);
    for i in 0..n {
        let mut terms = Vec::new();
        for (j, vd) in vdots.iter().enumerate() {
            let a = cas.sym_expr(*vd);
            terms.push(cas.mul2(model.mass_matrix().get(i, j), a));
        }
        for t in force_terms(model, cas, &cg, lambdas, i) {
            terms.push(cas.neg(t));
        }
        rows.push(cas.add(&terms));
    }
    rows
}
