//! The index-1 inverse model by minimal extension (Kunkel & Mehrmann; for servo-constraints
//! Altmann & Heiland).
//!
//! The index reduction (`crate::analysis::index`) differentiates the geometric and
//! servo-constraints along the flow until the inputs and multipliers μ = (u, λ) appear with
//! full rank. On the way it finds the hidden constraints H(t, y, v, w) = 0, the
//! μ-free combinations, exact, with the reference derivatives z_d^(k) as known signals; the
//! last equations L(t, y, v, w, μ) = 0 fix μ. The minimal extension writes
//!
//! - the kinematics ẏ − v, the equations of motion M v̇ − q − C_gᵀλ − B u and the
//!   first-order dynamics ẇ − f, as in the original form,
//! - every hidden constraint H and the last equations L,
//!
//! and, to stay square, turns the derivatives of as many differential unknowns x_c as
//! there are hidden constraints into new algebraic unknowns ("dummy derivatives"
//! `ddt(x_c)`), choosing the x_c so that ∂H/∂x_c is non-singular. Then ∂F/∂(ẋ, x_c, μ)
//! is block triangular with the blocks diag(I, M, I), ∂H/∂x_c and ∂L/∂μ, all
//! non-singular: the DAE has index 1 whatever the original index (2f + 1 for the chain of
//! f masses), and BDF and Radau IIA reach their full order on it.
//!
//! The choice of x_c and the reduction's combinations hold at generic points. Where ∂L/∂μ
//! or ∂H/∂x_c loses rank on the way the form is singular there: the crane's reduction
//! divides the rope force into the load's horizontal acceleration, λ (x_L − x_c) = z̈_x, so
//! its extended form is singular with the rope vertical, its static rest (the
//! substituted form solves that case). Switching dummies during a run (dynamic dummy
//! pivoting) is not implemented.

use std::collections::HashMap;

use servo_cas::{Cas, ExprId, Symbol};

use super::form::FormulationError;
use super::form::{Draft, dot, kinematic_rows, model_unknowns, state_rows, velocity_dots};
use crate::analysis::index::{RestPoint, reduction};
use crate::mechanics::motion_rows;
use crate::model::Model;

/// The extended formulation of `model`, which must be taken at its parameter values
/// (`Model::at_parameter_values`): unknowns y, v, λ, w, u, then the dummies in the order of
/// the differential unknowns they replace; equations kinematics, motion, first-order
/// dynamics, the hidden constraints, the last equations.
///
/// It is derived at the parameters' values, not for symbolic parameters: which derivatives
/// are hidden constraints depends on the values (a damper in the chain drops its relative
/// degree from 2f), and a form derived for generic parameters would be singular at the
/// seed's d = 0.
pub(super) fn extended(model: &Model, cas: &mut Cas) -> Result<Draft, FormulationError> {
    if model.outputs().is_empty() {
        return Err(FormulationError::NotApplicable(
            "the model has no outputs (no servo-constraints)".into(),
        ));
    }
    // The rows the reduction keeps are chosen where motions start, at the static
    // equilibrium (a crane's rope hangs vertical there), when there is one.
    let rest = crate::analysis::equilibrium::equilibrium(model, cas, None)
        .ok()
        .map(|(eq, target)| RestPoint {
            values: eq
                .symbols
                .iter()
                .copied()
                .zip(eq.values.iter().copied())
                .collect(),
            outputs: vec![target; model.outputs().len()],
        });
    let red = reduction(model, cas, rest.as_ref())?;
    // Reference symbols of the reduction → the formulations' `z_d`, `z_d'`, … (k layout:
    // per output z_d^(0) … z_d^(d_i)).
    let mut renamed: HashMap<Symbol, ExprId> = HashMap::new();
    let mut known = Vec::new();
    let mut orders = Vec::new();
    for (i, refs) in red.reference.iter().enumerate() {
        let name = &model.outputs()[i].name;
        for (k, r) in refs.iter().enumerate() {
            let s = cas.symbol(&format!("{name}_d{}", "'".repeat(k)));
            renamed.insert(*r, cas.sym_expr(s));
            known.push(s);
        }
        orders.push(refs.len().saturating_sub(1));
    }
    let rename = |cas: &mut Cas, e: ExprId| -> ExprId {
        let e = cas.substitute(e, &renamed);
        cas.simplify(e)
    };
    let hidden: Vec<ExprId> = red.hidden.iter().map(|e| rename(cas, *e)).collect();
    let last: Vec<ExprId> = red.last.iter().map(|e| rename(cas, *e)).collect();

    let mut differential: Vec<Symbol> = model.coordinates().to_vec();
    differential.extend(model.velocities());
    differential.extend(model.states());
    let chosen = choose_dummies(cas, &hidden, &differential)?;

    // ẋ_c → ddt(x_c) in the differential equations.
    let mut dummies = Vec::with_capacity(chosen.len());
    let mut replace: HashMap<Symbol, ExprId> = HashMap::new();
    for &c in &chosen {
        let x = differential[c];
        let d = cas.symbol(&format!("ddt({})", cas.symbol_name(x)));
        let xdot = dot(cas, x);
        replace.insert(xdot, cas.sym_expr(d));
        dummies.push(d);
    }
    let vdots = velocity_dots(model, cas);
    let mut residual = kinematic_rows(model, cas);
    residual.extend(motion_rows(model, cas, model.multipliers(), &vdots));
    residual.extend(state_rows(model, cas));
    let mut residual: Vec<ExprId> = residual
        .iter()
        .map(|e| cas.substitute(*e, &replace))
        .collect();
    let mut unknowns = model_unknowns(model, true);
    // The k-th derivative of a constraint carries factors like (k/m)^k (5^9 in the
    // 10-mass chain): each added row is scaled by a power of two to unit size, or the
    // Newton matrix's small pivots in the low-order rows would read as singular.
    let env = sample_point(cas, hidden.iter().chain(&last));
    for e in hidden.iter().chain(&last) {
        let mut size = 0.0f64;
        for x in &unknowns {
            let d = cas.diff(*e, *x);
            size = size.max(cas.eval(d, &env).unwrap_or(0.0).abs());
        }
        let scaled = if size.is_finite() && size > 0.0 {
            let scale = cas.number(
                servo_cas::number::from_f64(2f64.powi(-size.log2().round() as i32))
                    .unwrap_or_else(|| servo_cas::number::int(1)),
            );
            cas.mul2(scale, *e)
        } else {
            *e
        };
        residual.push(cas.simplify(scaled));
    }
    unknowns.extend(&dummies);
    Ok(Draft {
        unknowns,
        known,
        reference_orders: orders,
        residual,
        replaced: Vec::new(),
        recovered: Vec::new(),
    })
}

/// The generic point of this module's choices (`crate::analysis::generic::sample_point`).
fn sample_point<'a>(
    cas: &Cas,
    exprs: impl IntoIterator<Item = &'a ExprId>,
) -> HashMap<Symbol, f64> {
    crate::analysis::generic::sample_point(cas, exprs, 0x2545_f491_4f6c_dd1d)
}

/// Indices into `candidates` of as many unknowns as there are `constraints`, with the
/// constraints' Jacobian in them non-singular: Gaussian elimination with complete pivoting
/// on the Jacobian at a pseudo-random point (a generic point, so a choice that works there
/// works almost everywhere; the integrator's pivoting safeguard covers the rest).
fn choose_dummies(
    cas: &mut Cas,
    constraints: &[ExprId],
    candidates: &[Symbol],
) -> Result<Vec<usize>, FormulationError> {
    let (rows, cols) = (constraints.len(), candidates.len());
    if rows == 0 {
        return Ok(Vec::new());
    }
    let env = sample_point(cas, constraints);
    let mut j = vec![0.0; rows * cols];
    for (r, e) in constraints.iter().enumerate() {
        for (c, x) in candidates.iter().enumerate() {
            let d = cas.diff(*e, *x);
            j[r * cols + c] = cas.eval(d, &env).unwrap_or(f64::NAN);
        }
    }
    if j.iter().any(|v| !v.is_finite()) {
        return Err(FormulationError::NotApplicable(
            "the hidden constraints' Jacobian is not finite at a sample point".into(),
        ));
    }
    // Rows equilibrated: the k-th derivative of a constraint carries factors like (k/m)^k
    // (5^9 in the 10-mass chain), which would hide the low-order rows' pivots.
    for r in 0..rows {
        let row = &mut j[r * cols..(r + 1) * cols];
        let max = row.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if max > 0.0 {
            row.iter_mut().for_each(|v| *v /= max);
        }
    }
    let scale = 1.0;
    let mut free_rows: Vec<usize> = (0..rows).collect();
    let mut free_cols: Vec<usize> = (0..cols).collect();
    let mut chosen = Vec::with_capacity(rows);
    for _ in 0..rows {
        let mut best = (0usize, 0usize, 0.0f64);
        for (ri, &r) in free_rows.iter().enumerate() {
            for (ci, &c) in free_cols.iter().enumerate() {
                let v = j[r * cols + c].abs();
                if v > best.2 {
                    best = (ri, ci, v);
                }
            }
        }
        if best.2 <= 1e-10 * scale {
            return Err(FormulationError::NotApplicable(format!(
                "the {rows} hidden constraints are dependent in the coordinates, velocities and states (rank {} at a sample point)",
                chosen.len()
            )));
        }
        let (pr, pc) = (free_rows.swap_remove(best.0), free_cols.swap_remove(best.1));
        chosen.push(pc);
        let pivot = j[pr * cols + pc];
        for &r in &free_rows {
            let factor = j[r * cols + pc] / pivot;
            if factor != 0.0 {
                for &c in &free_cols {
                    j[r * cols + c] -= factor * j[pr * cols + c];
                }
            }
        }
    }
    chosen.sort_unstable();
    Ok(chosen)
}
