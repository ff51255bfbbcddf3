//! The differentiation index of the servo-constraint DAE (Eqs. 3.1–3.4) by index reduction.
//!
//! The DAE is semi-explicit, `ẋ = f(x, μ, t)`, `0 = g(x, t)`, with algebraic unknowns
//! μ = (u, λ). Each step takes the Jacobian `J = ∂g/∂μ`; the combinations `Nᵀg` with
//! `NᵀJ = 0` are constraints on the state alone (hidden constraints), and are differentiated
//! along the flow once more; the rows that do reach μ are kept. When `J` has full rank, one
//! more differentiation gives μ̇: the index is the number of steps plus one. The hidden
//! constraints are exact symbolic functions, so there is no rank test at inconsistent random
//! points; their count gives the dimension of the internal dynamics, `dim x − #constraints`.
//! For ODE models this is `max rᵢ + 1`.

use std::collections::HashMap;

use servo_cas::{Cas, ExprId, Matrix, Symbol};

use super::coupling::{accelerations_with_multipliers, independent_inputs, jacobian};
use super::error::AnalysisError;
use super::flow::{Flow, state_flow};
use super::generic::sampled_rank;
use crate::model::Model;

/// The outcome of the index reduction: the hidden constraints the differentiation
/// uncovers and the final equations, from which the minimal extension
/// (`crate::formulation::extended`) builds its index-1 form.
pub(crate) struct Reduction {
    /// The differentiation index of the servo-constraint DAE.
    pub index: usize,
    /// The constraints on (y, v, w) alone, in the order found: the geometric and
    /// servo-constraints themselves, then each multiplier- and input-free combination of
    /// their derivatives. They may read t and the reference derivatives `reference`.
    pub hidden: Vec<ExprId>,
    /// The last equations, as many as there are multipliers and inputs, with full rank in
    /// them (accelerations eliminated, so no derivative of an unknown appears).
    pub last: Vec<ExprId>,
    /// `reference[i][k]` = z_{d,i}^(k) as the symbols used in `hidden` and `last`.
    pub reference: Vec<Vec<Symbol>>,
}

/// A point of (y, v, w, λ, u) with the outputs' values there: where the reduction chooses
/// the rows it keeps (the static equilibrium, where most motions start). The reference is at
/// rest there (z_d = the outputs, its derivatives zero).
pub(crate) struct RestPoint {
    /// Values of the coordinates, states, multipliers and inputs (velocities are zero).
    pub values: HashMap<Symbol, f64>,
    /// The outputs' values.
    pub outputs: Vec<f64>,
}

/// Differentiate the geometric and servo-constraints along the flow (accelerations with
/// multipliers, so both inputs and multipliers count as what the constraints must reach)
/// until their Jacobian in (u, λ) has full rank; the combinations free of (u, λ) on the way
/// are the hidden constraints.
///
/// Of the rows that reach (u, λ) the reduction keeps a set of full rank; which set is a
/// choice (the crane's load accelerations both reach the rope force, one through the rope's
/// horizontal extent, which vanishes when the rope hangs vertical). With `at`, the set is the
/// one best conditioned there (rows by pivoting, `at` typically the static equilibrium);
/// without it, or where that set has lower rank, the first rows in order that raise the rank.
pub(crate) fn reduction(
    model: &Model,
    cas: &mut Cas,
    at: Option<&RestPoint>,
) -> Result<Reduction, AnalysisError> {
    // Inputs whose columns are dependent are never all determined, however often the
    // constraints are differentiated: say so, with the combinations that act.
    independent_inputs(model, cas)?;
    let lambdas = model.multipliers();
    let a = accelerations_with_multipliers(model, cas, lambdas)?;
    let mut flow = state_flow(model, cas, &a);
    let mut mu = model.inputs().to_vec();
    mu.extend(lambdas);
    let mut rows: Vec<ExprId> = model.constraints().to_vec();
    for i in 0..model.outputs().len() {
        let r = flow.reference_symbol(cas, i, 0);
        let re = cas.sym_expr(r);
        rows.push(cas.sub(model.outputs()[i].expr, re));
    }
    let mut hidden = Vec::new();
    if rows.is_empty() {
        return Ok(Reduction {
            index: 0,
            hidden,
            last: rows,
            reference: flow.reference,
        });
    }
    let dim = 2 * model.coordinates().len() + model.states().len();
    for step in 0..=dim + rows.len() {
        // Each differentiation can multiply the size of the rows (expression swell).
        cas.check_budget()?;
        let j = jacobian(cas, &rows, &mu);
        // Full rank at one point is full generic rank (the last step's entries can be large
        // for the symbolic elimination); anything less is settled exactly.
        if sampled_rank(cas, &j) == Some(mu.len()) || cas.rank(&j) == mu.len() {
            return Ok(Reduction {
                index: step + 1,
                hidden,
                last: rows,
                reference: flow.reference,
            });
        }
        // Rows that reach μ independently are kept; the combinations free of μ are
        // hidden constraints and are differentiated once more.
        let mut keep: Vec<usize> = Vec::new();
        for r in 0..rows.len() {
            let mut trial: Vec<Vec<ExprId>> = keep.iter().map(|k| j.row(*k).to_vec()).collect();
            trial.push(j.row(r).to_vec());
            let t = Matrix::from_rows(trial)?;
            if cas.rank(&t) > keep.len() {
                keep.push(r);
            }
        }
        if let Some(point) = at
            && let Some(better) = rows_at(cas, &j, &flow, point, keep.len())
        {
            keep = better;
        }
        let null = cas.null_space(&j.transpose());
        let mut next: Vec<ExprId> = keep.iter().map(|k| rows[*k]).collect();
        for c in 0..null.cols() {
            let mut terms = Vec::new();
            for (r, row) in rows.iter().enumerate() {
                terms.push(cas.mul2(null.get(r, c), *row));
            }
            let combo = cas.add(&terms);
            let combo = cas.simplify(combo);
            if cas.is_zero(combo) {
                return Err(AnalysisError::IndexUndetermined(
                    "the servo- and geometric constraints are dependent (e.g. two outputs with the same function, or an output fixed by the geometric constraints)".to_owned(),
                ));
            }
            hidden.push(combo);
            next.push(flow.ddt(cas, combo));
        }
        if hidden.len() > dim {
            break;
        }
        rows = next;
    }
    Err(AnalysisError::IndexUndetermined(
        "the inputs never appear in the differentiated servo-constraints (an output the inputs cannot reach)".to_owned(),
    ))
}

/// `rank` rows of `j` (symbolic rows × μ) best conditioned at `point`: Gram–Schmidt with
/// row pivoting on the equilibrated rows evaluated there, each step taking the row with the
/// largest part outside the span of those taken. `None` when `j` cannot be evaluated there or
/// has lower rank there (then no choice made there holds near it either), or when the rows
/// taken do not have the symbolic rank.
fn rows_at(
    cas: &mut Cas,
    j: &Matrix,
    flow: &Flow,
    point: &RestPoint,
    rank: usize,
) -> Option<Vec<usize>> {
    let mut env = point.values.clone();
    for (i, refs) in flow.reference.iter().enumerate() {
        for (k, r) in refs.iter().enumerate() {
            env.insert(*r, if k == 0 { point.outputs[i] } else { 0.0 });
        }
    }
    let mut rows: Vec<Vec<f64>> = Vec::with_capacity(j.rows());
    for r in 0..j.rows() {
        let mut row: Vec<f64> = Vec::with_capacity(j.cols());
        for c in 0..j.cols() {
            // Symbols the point does not fix (velocities, t) are zero at rest.
            let e = j.get(r, c);
            let mut local = env.clone();
            for s in cas.free_symbols(e) {
                local.entry(s).or_insert(0.0);
            }
            let v = cas.eval(e, &local).ok()?;
            if !v.is_finite() {
                return None;
            }
            row.push(v);
        }
        let max = row.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if max > 0.0 {
            row.iter_mut().for_each(|v| *v /= max);
        }
        rows.push(row);
    }
    let mut taken: Vec<usize> = Vec::with_capacity(rank);
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(rank);
    for _ in 0..rank {
        let mut best: Option<(usize, f64, Vec<f64>)> = None;
        for (r, row) in rows.iter().enumerate() {
            if taken.contains(&r) {
                continue;
            }
            let mut rest = row.clone();
            for b in &basis {
                let dot: f64 = rest.iter().zip(b).map(|(x, y)| x * y).sum();
                rest.iter_mut().zip(b).for_each(|(x, y)| *x -= dot * y);
            }
            let norm = rest.iter().map(|x| x * x).sum::<f64>().sqrt();
            if best.as_ref().is_none_or(|(_, n, _)| norm > *n) {
                best = Some((r, norm, rest));
            }
        }
        let (r, norm, rest) = best?;
        if norm <= 1e-8 {
            return None;
        }
        taken.push(r);
        basis.push(rest.iter().map(|x| x / norm).collect());
    }
    taken.sort_unstable();
    let chosen = Matrix::from_rows(taken.iter().map(|r| j.row(*r).to_vec()).collect()).ok()?;
    (cas.rank(&chosen) == rank).then_some(taken)
}
