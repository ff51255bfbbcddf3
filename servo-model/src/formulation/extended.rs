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
//! and, to stay square, reads the derivatives of as many differential unknowns x_c as
//! there are hidden constraints from new algebraic unknowns ("dummy derivatives", one
//! *slot* each), with the x_c chosen so that ∂H/∂x_c is non-singular. Then ∂F/∂(ẋ, x_c, μ)
//! is block triangular with the blocks diag(I, M, I), ∂H/∂x_c and ∂L/∂μ, all non-singular:
//! the DAE has index 1 whatever the original index (2f + 1 for the chain of f masses), and
//! BDF and Radau IIA reach their full order on it.
//!
//! Which x_c is a choice that holds in a region, not everywhere: the rope of a swinging load
//! fixes its height well while it hangs, its sideways position when it is horizontal. So the
//! form keeps ẋ of every candidate and leaves the choice to the integrator
//! (`servo_runtime::DummyDerivatives`): it starts from the choice made here at a generic
//! point unless that is poor at the actual initial state, and chooses again whenever the
//! current choice degrades during the run (dynamic dummy pivoting, Mattsson & Söderlind).
//!
//! The rows the reduction keeps to fix μ are a choice as well (the crane's load
//! accelerations both reach the rope force, one through λ (x_L − x_c), which vanishes with
//! the rope vertical); they are chosen at the static equilibrium, where motions start.

use std::collections::HashMap;

use nalgebra::DMatrix;
use num_traits::{One, Zero};
use servo_cas::{Cas, ExprId, Rational, Symbol};

use super::form::FormulationError;
use super::form::{Draft, kinematic_rows, model_unknowns, state_rows, velocity_dots};
use crate::analysis::index::{RestPoint, reduction};
use crate::mechanics::motion_rows;
use crate::model::Model;
use servo_runtime::OwnedDummyDerivatives;

/// The extended formulation of `model`, which must be taken at its parameter values
/// (`Model::at_parameter_values`): unknowns y, v, λ, w, u, then one dummy slot per hidden
/// constraint (`#dummy1`, …); equations kinematics, motion, first-order dynamics, the
/// hidden constraints, the last equations.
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
    // The hidden constraints must be independent in the candidates somewhere; the pick
    // there is the integrator's first, kept at the actual state unless it is poor there.
    let mut mu = model.inputs().to_vec();
    mu.extend(model.multipliers());
    let (hidden, last) = condition_rows(cas, hidden, last, &differential, &mu)?;
    let chosen = choose_dummies(cas, &hidden, &differential)?;

    let vdots = velocity_dots(model, cas);
    let mut residual = kinematic_rows(model, cas);
    residual.extend(motion_rows(model, cas, model.multipliers(), &vdots));
    residual.extend(state_rows(model, cas));
    let hidden_rows: Vec<u16> = (residual.len()..residual.len() + hidden.len())
        .map(|r| r as u16)
        .collect();
    let mut unknowns = model_unknowns(model, true);
    let candidates: Vec<u16> = differential
        .iter()
        .map(|x| unknowns.iter().position(|u| u == x).unwrap_or(0) as u16)
        .collect();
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
    // One slot per hidden constraint: the derivative of the unknown it is picked for.
    let slots: Vec<u16> = (unknowns.len()..unknowns.len() + hidden.len())
        .map(|i| i as u16)
        .collect();
    for j in 1..=hidden.len() {
        unknowns.push(cas.symbol(&format!("#dummy{j}")));
    }
    Ok(Draft {
        unknowns,
        known,
        reference_orders: orders,
        residual,
        replaced: Vec::new(),
        recovered: Vec::new(),
        dummy_derivatives: Some(OwnedDummyDerivatives {
            initial: chosen.iter().map(|c| candidates[*c]).collect(),
            candidates,
            hidden: hidden_rows,
            slots,
        }),
    })
}

/// The generic point of this module's choices (`crate::analysis::generic::sample_point`).
fn sample_point<'a>(
    cas: &Cas,
    exprs: impl IntoIterator<Item = &'a ExprId>,
) -> HashMap<Symbol, f64> {
    crate::analysis::generic::sample_point(cas, exprs, 0x2545_f491_4f6c_dd1d)
}

/// The hidden constraints' Jacobian in the differential unknowns is transformed when its
/// rows (each normalized) have a condition number above this: they would cost more than two
/// digits in the Newton solve. Below it the rows are kept as the reduction wrote them.
const TRANSFORM_ABOVE: f64 = 1e2;

/// The rank decision: singular values of the (transformed, row-normalized) Jacobian at or
/// below this fraction of the largest count as zero.
const RANK_TOLERANCE: f64 = 1e-10;

/// At most this many transformations of each kind (each gains up to 16 digits).
const PASSES: usize = 8;

/// `rows` × `vars` Jacobian at `env`.
fn numeric_jacobian(
    cas: &mut Cas,
    rows: &[ExprId],
    vars: &[Symbol],
    env: &HashMap<Symbol, f64>,
) -> Result<DMatrix<f64>, FormulationError> {
    let mut j = DMatrix::zeros(rows.len(), vars.len());
    for (r, e) in rows.iter().enumerate() {
        for (c, x) in vars.iter().enumerate() {
            let d = cas.diff(*e, *x);
            j[(r, c)] = cas.eval(d, env).unwrap_or(f64::NAN);
        }
    }
    if j.iter().any(|v| !v.is_finite()) {
        return Err(FormulationError::NotApplicable(
            "the hidden constraints' Jacobian is not finite at a sample point".into(),
        ));
    }
    Ok(j)
}

/// The singular values of `j` with every row normalized to unit length (zero rows kept),
/// largest first.
fn normalized_singular_values(j: &DMatrix<f64>) -> Vec<f64> {
    let mut n = j.clone();
    for mut row in n.row_iter_mut() {
        let norm = row.norm();
        if norm > 0.0 {
            row /= norm;
        }
    }
    let mut sv: Vec<f64> = n.singular_values().iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    sv
}

/// `Σ_r t[r] rows[r]`, simplified; the weights are taken exactly (every f64 is a dyadic
/// rational), so cancellations in the combination are exact.
fn combine(cas: &mut Cas, weights: &[f64], rows: &[ExprId]) -> ExprId {
    let mut terms = Vec::new();
    for (w, e) in weights.iter().zip(rows) {
        if *w != 0.0
            && let Some(q) = servo_cas::number::from_f64(*w)
        {
            let c = cas.number(q);
            terms.push(cas.mul2(c, *e));
        }
    }
    let sum = cas.add(&terms);
    cas.simplify(sum)
}

/// An equivalent, well-conditioned set of hidden constraints and last equations, and the
/// rank decision on the hidden constraints.
///
/// The reduction's hidden constraints are the outputs' derivatives z, ż, …, written in the
/// states: for the f-mass chain their Jacobian in (x, v) has the rows e₁ᵀAʲ of a Krylov
/// matrix (A = −M⁻¹K), which is exponentially ill-conditioned in f (κ ≈ 7e4 at f = 8, 7e10
/// at f = 16, 1e22 at f = 32 with the rows normalized): the Newton matrix of the extended
/// form then loses that many digits, and a rank test on it fails (f ≥ 17 at 1e-10). The
/// rows are replaced by T H with a constant non-singular T, which keeps the constraints
/// (T H = 0 ⇔ H = 0): at the sample point, J = ∂H/∂x_d (x_d the differential unknowns),
/// row-normalized, is factored J = L Q (Householder QR of Jᵀ) and T = L⁻¹, so T J has
/// orthonormal rows, whatever dummies are chosen later. T is computed in f64, but applied
/// exactly (its entries are dyadic rationals and the CAS combines the rows exactly), so
/// when κ(J) is beyond 1/ε one pass still gains about 16 digits and is repeated on the
/// exactly transformed rows until they are orthonormal to rounding (Rump's iterated
/// preconditioning of extremely ill-conditioned matrices). When the Jacobian is a rational
/// constant (a linear model with rational parameters, e.g. the chain) T is computed exactly
/// instead, by Gram–Schmidt in rationals ([`exact_rows`]): the rank decision is then exact
/// and T H is the exact elimination of the states by the reference derivatives.
///
/// The last equations L are then reduced by the hidden constraints, L − S (T H) with S
/// such that ∂/∂x_d of the result is orthogonal to the rows of T J (for the chain it
/// vanishes: F = Σ c_j z_d^(j), the seed's Eq. 4.74 form), the same way; their Jacobian in
/// the inputs and multipliers is unchanged.
///
/// Rows whose Jacobian is already well conditioned (κ ≤ [`TRANSFORM_ABOVE`]) are left as
/// they are. The rank decision is on the singular values of the final, row-normalized
/// Jacobian, relative to the largest ([`RANK_TOLERANCE`]); a refusal names them.
fn condition_rows(
    cas: &mut Cas,
    mut hidden: Vec<ExprId>,
    last: Vec<ExprId>,
    candidates: &[Symbol],
    mu: &[Symbol],
) -> Result<(Vec<ExprId>, Vec<ExprId>), FormulationError> {
    let (rows, cols) = (hidden.len(), candidates.len());
    if rows == 0 {
        return Ok((hidden, last));
    }
    if rows > cols {
        return Err(FormulationError::NotApplicable(format!(
            "{rows} hidden constraints on {cols} coordinates, velocities and states"
        )));
    }
    let env = sample_point(cas, hidden.iter().chain(&last));
    let mut j = numeric_jacobian(cas, &hidden, candidates, &env)?;
    let mut sv = normalized_singular_values(&j);
    let kappa0 = sv[0] / sv[rows - 1];
    // NaN (a zero singular value over zero) counts as ill-conditioned.
    let ill_conditioned = kappa0.is_nan() || kappa0 > TRANSFORM_ABOVE;
    if ill_conditioned && let Some(exact) = constant_jacobian(cas, &hidden, candidates) {
        return exact_rows(cas, hidden, last, candidates, &exact, kappa0);
    }
    let mut passes = 0;
    if ill_conditioned {
        for _ in 0..PASSES {
            let kappa = sv[0] / sv[rows - 1];
            if kappa <= 2.0 {
                break;
            }
            // J = D⁻¹ Rᵀ Qᵀ with D the row normalization: T = R⁻ᵀ D.
            let d: Vec<f64> = j.row_iter().map(|r| 1.0 / r.norm()).collect();
            let mut jn = j.clone();
            for (r, s) in d.iter().enumerate() {
                jn.row_mut(r).scale_mut(*s);
            }
            let r = jn.transpose().qr().r();
            if (0..rows).any(|i| r[(i, i)] == 0.0 || !r[(i, i)].is_finite()) {
                break;
            }
            // T = R⁻ᵀ D by forward substitution (Rᵀ is lower triangular).
            let mut t = DMatrix::<f64>::zeros(rows, rows);
            for col in 0..rows {
                for i in col..rows {
                    let mut v = if i == col { 1.0 } else { 0.0 };
                    for k in col..i {
                        v -= r[(k, i)] * t[(k, col)];
                    }
                    t[(i, col)] = v / r[(i, i)];
                }
            }
            for (c, s) in d.iter().enumerate() {
                t.column_mut(c).scale_mut(*s);
            }
            let next: Vec<ExprId> = (0..rows)
                .map(|i| {
                    let w: Vec<f64> = t.row(i).iter().copied().collect();
                    combine(cas, &w, &hidden)
                })
                .collect();
            let jn = numeric_jacobian(cas, &next, candidates, &env)?;
            let svn = normalized_singular_values(&jn);
            // No progress: the rows are dependent to the precision of the point.
            let kappa_next = svn[0] / svn[rows - 1];
            if kappa_next.is_nan() || kappa.is_nan() || kappa_next >= kappa / 10.0 {
                break;
            }
            (hidden, j, sv) = (next, jn, svn);
            passes += 1;
        }
    }
    let rank = sv.iter().filter(|v| **v > RANK_TOLERANCE * sv[0]).count();
    if rank < rows {
        let how = if passes > 0 {
            format!(
                ", after {passes} exact orthogonalizing transformation{} of the rows (condition {kappa0:.1e} before)",
                if passes == 1 { "" } else { "s" }
            )
        } else {
            String::new()
        };
        return Err(FormulationError::NotApplicable(format!(
            "the {rows} hidden constraints are dependent in the coordinates, velocities and states at a sample point: numerical rank {rank}; the singular values of their Jacobian (rows normalized{how}) fall to σ_min = {:.2e}, below the threshold {RANK_TOLERANCE:e} · σ_max = {:.2e}",
            sv[rows - 1],
            RANK_TOLERANCE * sv[0]
        )));
    }
    if passes == 0 || last.is_empty() {
        return Ok((hidden, last));
    }
    let last = reduce_last(cas, &hidden, last, candidates, mu, &env)?;
    Ok((hidden, last))
}

/// `∂rows/∂vars` when every entry is a rational constant (a linear model with rational
/// parameters), exactly.
fn constant_jacobian(
    cas: &mut Cas,
    rows: &[ExprId],
    vars: &[Symbol],
) -> Option<Vec<Vec<Rational>>> {
    let mut j = Vec::with_capacity(rows.len());
    for e in rows {
        let mut row = Vec::with_capacity(vars.len());
        for x in vars {
            let d = cas.diff(*e, *x);
            let d = cas.simplify(d);
            row.push(cas.as_number(d)?.clone());
        }
        j.push(row);
    }
    Some(j)
}

fn dot_q(a: &[Rational], b: &[Rational]) -> Rational {
    let mut s = Rational::zero();
    for (x, y) in a.iter().zip(b) {
        if !x.is_zero() && !y.is_zero() {
            s += x * y;
        }
    }
    s
}

/// [`condition_rows`] for a constant rational Jacobian J: Gram–Schmidt on its rows in exact
/// arithmetic (no square roots: T J has orthogonal rows, T unit lower triangular), so the
/// rank decision is exact and T H is the exact elimination; the last equations lose their
/// part in the row space of T J exactly where their own Jacobian is constant, by the
/// numeric passes otherwise.
fn exact_rows(
    cas: &mut Cas,
    hidden: Vec<ExprId>,
    mut last: Vec<ExprId>,
    candidates: &[Symbol],
    j: &[Vec<Rational>],
    kappa0: f64,
) -> Result<(Vec<ExprId>, Vec<ExprId>), FormulationError> {
    let rows = j.len();
    // q[i] = Σ_k t[i][k] j[k], orthogonal.
    let mut q: Vec<Vec<Rational>> = Vec::with_capacity(rows);
    let mut qq: Vec<Rational> = Vec::with_capacity(rows);
    let mut t: Vec<Vec<Rational>> = Vec::with_capacity(rows);
    for i in 0..rows {
        let mut qi = j[i].clone();
        let mut ti = vec![Rational::zero(); rows];
        ti[i] = Rational::one();
        for k in 0..i {
            let c = dot_q(&qi, &q[k]) / &qq[k];
            if c.is_zero() {
                continue;
            }
            for (a, b) in qi.iter_mut().zip(&q[k]) {
                if !b.is_zero() {
                    *a -= &c * b;
                }
            }
            for (a, b) in ti.iter_mut().zip(&t[k]) {
                if !b.is_zero() {
                    *a -= &c * b;
                }
            }
        }
        let n2 = dot_q(&qi, &qi);
        if n2.is_zero() {
            return Err(FormulationError::NotApplicable(format!(
                "the {rows} hidden constraints are dependent in the coordinates, velocities and states: their Jacobian is constant and hidden constraint {} is exactly a combination of the ones before it (exact Gram–Schmidt; the rows normalized have condition {kappa0:.1e} at best)",
                i + 1
            )));
        }
        q.push(qi);
        qq.push(n2);
        t.push(ti);
    }
    let combine_exact = |cas: &mut Cas, w: &[Rational], rows: &[ExprId]| {
        let mut terms = Vec::new();
        for (c, e) in w.iter().zip(rows) {
            if !c.is_zero() {
                let c = cas.number(c.clone());
                terms.push(cas.mul2(c, *e));
            }
        }
        let sum = cas.add(&terms);
        cas.simplify(sum)
    };
    let hidden: Vec<ExprId> = t.iter().map(|ti| combine_exact(cas, ti, &hidden)).collect();
    if let Some(g) = constant_jacobian(cas, &last, candidates) {
        last = last
            .iter()
            .zip(&g)
            .map(|(l, gl)| {
                let mut w: Vec<Rational> =
                    (0..rows).map(|k| -(dot_q(gl, &q[k]) / &qq[k])).collect();
                w.push(Rational::one());
                let mut rows_l = hidden.clone();
                rows_l.push(*l);
                combine_exact(cas, &w, &rows_l)
            })
            .collect();
        return Ok((hidden, last));
    }
    // A last equation nonlinear in the states: the numeric passes.
    let mut mu: Vec<Symbol> = Vec::new();
    for l in &last {
        for s in cas.free_symbols(*l) {
            if !candidates.contains(&s) && !mu.contains(&s) {
                mu.push(s);
            }
        }
    }
    let env = sample_point(cas, hidden.iter().chain(&last));
    let last = reduce_last(cas, &hidden, last, candidates, &mu, &env)?;
    Ok((hidden, last))
}

/// The last equations without their part in the row space of ∂hidden/∂candidates at
/// `env`, by numeric passes applied exactly (see [`condition_rows`]).
fn reduce_last(
    cas: &mut Cas,
    hidden: &[ExprId],
    mut last: Vec<ExprId>,
    candidates: &[Symbol],
    mu: &[Symbol],
    env: &HashMap<Symbol, f64>,
) -> Result<Vec<ExprId>, FormulationError> {
    let rows = hidden.len();
    // The last equations: remove their part in the row space of T J, pass by pass.
    let mut previous = f64::INFINITY;
    for _ in 0..PASSES {
        let j = numeric_jacobian(cas, hidden, candidates, env)?;
        let g = numeric_jacobian(cas, &last, candidates, env)?;
        let gm = numeric_jacobian(cas, &last, mu, env)?;
        let qr = j.transpose().qr();
        let (q, r) = (qr.q(), qr.r());
        let coeffs = &g * &q; // the row-space components of G in the basis Q
        // Relative to each row's own size (in x_d and μ).
        let mut worst = 0.0f64;
        for i in 0..last.len() {
            let size = g.row(i).norm().max(gm.row(i).norm());
            if size > 0.0 {
                worst = worst.max(coeffs.row(i).norm() / size);
            }
        }
        if worst <= 1e-15 || worst.is_nan() || worst >= previous / 10.0 {
            break;
        }
        previous = worst;
        // G Q Qᵀ = G Q R⁻ᵀ J: S = G Q R⁻ᵀ, i.e. R Sᵀ = (G Q)ᵀ, by back substitution.
        let mut s = DMatrix::<f64>::zeros(last.len(), rows);
        for l in 0..last.len() {
            for i in (0..rows).rev() {
                let mut v = coeffs[(l, i)];
                for k in i + 1..rows {
                    v -= r[(i, k)] * s[(l, k)];
                }
                s[(l, i)] = v / r[(i, i)];
            }
        }
        last = (0..last.len())
            .map(|l| {
                let mut w: Vec<f64> = s.row(l).iter().map(|v| -v).collect();
                w.push(1.0);
                let mut rows_l = hidden.to_vec();
                rows_l.push(last[l]);
                combine(cas, &w, &rows_l)
            })
            .collect();
    }
    Ok(last)
}

/// Indices into `candidates` of as many unknowns as there are `constraints`, with the
/// constraints' Jacobian in them non-singular: Gaussian elimination with complete pivoting
/// on the Jacobian at a pseudo-random point (a generic point, so a choice that works there
/// works almost everywhere; the integrator chooses again where it does not).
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
