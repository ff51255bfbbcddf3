//! The coupling of inputs and outputs (seed Eq. 3.9): P = H M⁻¹ B, solved, never inverted,
//! and with geometric constraints the *constrained* coupling (the saddle-point solve
//! `[M C_gᵀ; C_g 0] [X; Λ] = [B; 0]`, so P = H X); its generic rank gives the realization
//! (Fig. 2). Also the accelerations the flow of the other analyses needs.

use servo_cas::{Cas, CasError, ExprId, Matrix, Symbol};
use servo_runtime::Realization;

use super::error::AnalysisError;
use crate::mechanics::{applied_forces, constraint_jacobian};
use crate::model::Model;

/// H = ∂z/∂y (Z = I, so H̃ = H), m × n.
pub fn output_jacobian(model: &Model, cas: &mut Cas) -> Matrix {
    let (m, n) = (model.outputs().len(), model.coordinates().len());
    let zero = cas.zero();
    let mut h = Matrix::zeros(m, n, zero);
    for i in 0..m {
        for j in 0..n {
            let d = cas.diff(model.outputs()[i].expr, model.coordinates()[j]);
            h.set(i, j, d);
        }
    }
    h
}

/// Solve the mechanical accelerations for right-hand sides `rhs` (n × k), honouring the
/// constraints when there are any: `[M C_gᵀ; C_g 0] [X; Λ] = [rhs; extra]`, returning X.
pub(super) fn constrained_solve(
    model: &Model,
    cas: &mut Cas,
    cg: &Matrix,
    rhs: &Matrix,
    extra: Option<&Matrix>,
) -> Result<Matrix, AnalysisError> {
    let n = model.coordinates().len();
    let k = cg.rows();
    let zero = cas.zero();
    let size = n + k;
    let mut a = Matrix::zeros(size, size, zero);
    for i in 0..n {
        for j in 0..n {
            a.set(i, j, model.mass_matrix().get(i, j));
        }
    }
    for c in 0..k {
        for j in 0..n {
            let e = cg.get(c, j);
            let ne = cas.neg(e);
            a.set(j, n + c, ne);
            a.set(n + c, j, e);
        }
    }
    let mut b = Matrix::zeros(size, rhs.cols(), zero);
    for i in 0..n {
        for j in 0..rhs.cols() {
            b.set(i, j, rhs.get(i, j));
        }
    }
    if let Some(extra) = extra {
        for c in 0..k {
            for j in 0..rhs.cols() {
                b.set(n + c, j, extra.get(c, j));
            }
        }
    }
    let x = cas.solve(&a, &b).map_err(|e| match e {
        CasError::Singular { .. } => AnalysisError::SingularMassMatrix(if k == 0 {
            "M(y) is not invertible".to_owned()
        } else {
            "the saddle-point matrix [M C_gᵀ; C_g 0] is not invertible (redundant constraints, or M singular on the constraint manifold)".to_owned()
        }),
        e => AnalysisError::Cas(e),
    })?;
    let mut top = Matrix::zeros(n, rhs.cols(), zero);
    for i in 0..n {
        for j in 0..rhs.cols() {
            let e = cas.simplify(x.get(i, j));
            top.set(i, j, e);
        }
    }
    Ok(top)
}

/// P = H M⁻¹ B (Eq. 3.9), the constrained coupling when the model has geometric constraints.
/// Parameters stay symbolic unless the model is taken at its values.
pub fn coupling_matrix(model: &Model, cas: &mut Cas) -> Result<Matrix, AnalysisError> {
    let h = output_jacobian(model, cas);
    let cg = constraint_jacobian(model, cas);
    let b = model.input_matrix().clone();
    let x = constrained_solve(model, cas, &cg, &b, None)?;
    let p = cas.mat_mul(&h, &x)?;
    let mut p = cas.mat_simplify(&p);
    // Entries that are sums over one denominator (H M⁻¹ B of a 2×2 M: adj(M)/det M) as one
    // fraction, as a hand derivation writes them, where that is smaller.
    for i in 0..p.rows() {
        for j in 0..p.cols() {
            let e = p.get(i, j);
            let one = cas.over_common_denominator(e);
            if cas.topological_order(&[one]).len() < cas.topological_order(&[e]).len() {
                p.set(i, j, one);
            }
        }
    }
    Ok(p)
}

/// The inputs act through B (Eq. 2.2) and their coefficients in the first-order dynamics
/// only: where the columns of `[B; ∂f/∂u]` are linearly dependent (generic rank below the
/// number of inputs), some combinations of the inputs move nothing, and the servo-constraints
/// cannot determine the inputs however often they are differentiated. An error naming the
/// combinations that do act (`F1 + 2*F2` for B = [[1, 2], [1, 2]]), each the model's row of
/// inputs scaled to a leading coefficient 1.
pub(super) fn independent_inputs(model: &Model, cas: &mut Cas) -> Result<(), AnalysisError> {
    let inputs = model.inputs();
    if inputs.is_empty() {
        return Ok(());
    }
    let b = model.input_matrix();
    let mut rows: Vec<Vec<ExprId>> = (0..b.rows()).map(|i| b.row(i).to_vec()).collect();
    let mut with_dynamics = false;
    for f in model.dynamics() {
        let row: Vec<ExprId> = inputs.iter().map(|u| cas.diff(*f, *u)).collect();
        if row.iter().any(|e| !cas.is_zero_literal(*e)) {
            with_dynamics = true;
            rows.push(row);
        }
    }
    let rank = if rows.is_empty() {
        0
    } else {
        let g = Matrix::from_rows(rows.clone())?;
        cas.rank(&g)
    };
    if rank == inputs.len() {
        return Ok(());
    }
    // The rows that raise the rank, in order: a basis of the combinations that act.
    let mut kept: Vec<Vec<ExprId>> = Vec::new();
    for row in rows {
        let mut trial = kept.clone();
        trial.push(row.clone());
        let t = Matrix::from_rows(trial)?;
        if cas.rank(&t) > kept.len() {
            kept.push(row);
        }
    }
    let acting = kept
        .iter()
        .map(|row| {
            let lead = row
                .iter()
                .copied()
                .find(|e| !cas.is_zero_literal(*e))
                .unwrap_or_else(|| cas.one());
            let terms: Vec<ExprId> = row
                .iter()
                .zip(inputs)
                .map(|(c, u)| {
                    let c = cas.div(*c, lead);
                    let u = cas.sym_expr(*u);
                    cas.mul2(c, u)
                })
                .collect();
            let combination = cas.add(&terms);
            let combination = cas.simplify(combination);
            cas.print(combination)
        })
        .collect();
    Err(AnalysisError::DependentInputs {
        rank,
        inputs: inputs.len(),
        acting,
        with_dynamics,
    })
}

/// The realization of a coupling of generic rank `rank` for `outputs` outputs.
pub fn realization(rank: usize, outputs: usize) -> Realization {
    if outputs > 0 && rank == outputs {
        Realization::Orthogonal
    } else if rank == 0 {
        Realization::Tangential
    } else {
        Realization::Mixed
    }
}

/// a = M⁻¹(q + C_gᵀλ + B u), λ as unknowns (for the index reduction).
pub(super) fn accelerations_with_multipliers(
    model: &Model,
    cas: &mut Cas,
    lambdas: &[Symbol],
) -> Result<Vec<ExprId>, AnalysisError> {
    let n = model.coordinates().len();
    let rhs = applied_forces(model, cas, lambdas);
    let rhs = Matrix::new(n, 1, rhs)?;
    let none = Matrix::zeros(0, n, cas.zero());
    let x = constrained_solve(model, cas, &none, &rhs, None)?;
    Ok(x.column(0))
}

/// a(y, v, w, u) with λ eliminated by the acceleration-level constraint
/// `C_g a + (d/dt C_g) v = 0` (for the relative degree).
pub(super) fn accelerations_eliminated(
    model: &Model,
    cas: &mut Cas,
) -> Result<Vec<ExprId>, AnalysisError> {
    let n = model.coordinates().len();
    let cg = constraint_jacobian(model, cas);
    let rhs = applied_forces(model, cas, &[]);
    let rhs = Matrix::new(n, 1, rhs)?;
    // γ = −Σ_j ∂(C_g v)/∂y_j v_j
    let mut gamma = Vec::with_capacity(cg.rows());
    for c in 0..cg.rows() {
        let mut cv = Vec::new();
        for j in 0..n {
            let vj = cas.sym_expr(model.velocities()[j]);
            cv.push(cas.mul2(cg.get(c, j), vj));
        }
        let cv = cas.add(&cv);
        let mut terms = Vec::new();
        for j in 0..n {
            let d = cas.diff(cv, model.coordinates()[j]);
            let vj = cas.sym_expr(model.velocities()[j]);
            terms.push(cas.mul2(d, vj));
        }
        let s = cas.add(&terms);
        gamma.push(cas.neg(s));
    }
    let gamma = Matrix::new(cg.rows(), 1, gamma)?;
    let x = constrained_solve(model, cas, &cg, &rhs, Some(&gamma))?;
    Ok(x.column(0))
}

/// ∂rows/∂vars.
pub(super) fn jacobian(cas: &mut Cas, rows: &[ExprId], vars: &[Symbol]) -> Matrix {
    let zero = cas.zero();
    let mut j = Matrix::zeros(rows.len(), vars.len(), zero);
    for (r, e) in rows.iter().enumerate() {
        for (c, v) in vars.iter().enumerate() {
            let d = cas.diff(*e, *v);
            j.set(r, c, d);
        }
    }
    j
}
