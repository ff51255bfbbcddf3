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

use servo_cas::{Cas, ExprId, Matrix, Symbol};

use super::coupling::{accelerations_with_multipliers, jacobian};
use super::error::AnalysisError;
use super::flow::state_flow;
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

/// Differentiate the geometric and servo-constraints along the flow (accelerations with
/// multipliers, so both inputs and multipliers count as what the constraints must reach)
/// until their Jacobian in (u, λ) has full rank; the combinations free of (u, λ) on the way
/// are the hidden constraints.
pub(crate) fn reduction(model: &Model, cas: &mut Cas) -> Result<Reduction, AnalysisError> {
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
