//! The linearization about an operating point, as the second-order pencil
//! `S(s) = [M s² + D s + K, …]` (coordinates, states, multipliers, inputs): its determinant
//! is the denominator of G(s); the Rosenbrock determinant `det [S, −B; C, 0]` is the
//! numerator (SISO) or the invariant-zero polynomial (MIMO), whose roots are the zeros
//! (seed Eqs. 3.10–3.13).

use std::collections::{HashMap, HashSet};

use servo_cas::{Cas, ExprId, Matrix, Symbol};

use super::error::AnalysisError;
use crate::mechanics::{applied_forces, constraint_jacobian};
use crate::model::Model;

/// The name of the Laplace variable: not a name the DSL can declare, so a model's `s` (a
/// coordinate, a parameter) never merges with it.
const LAPLACE: &str = "#s";

/// A transfer function `G(s) = n(s)/d(s)`, coefficients from s⁰ up, with the arena they
/// live in.
#[derive(Debug, Clone)]
pub struct TransferFunction {
    /// The arena of the coefficients.
    pub cas: Cas,
    /// Numerator coefficients (the Rosenbrock determinant), lowest power first.
    pub numerator: Vec<ExprId>,
    /// Denominator coefficients (the pencil determinant), lowest power first.
    pub denominator: Vec<ExprId>,
    /// The Laplace variable `s`.
    pub s: Symbol,
}

impl TransferFunction {
    /// The numerator and denominator as expressions in s (in [`TransferFunction::cas`]).
    pub fn polynomials(&mut self) -> (ExprId, ExprId) {
        (
            polynomial(&mut self.cas, &self.numerator, self.s),
            polynomial(&mut self.cas, &self.denominator, self.s),
        )
    }

    /// `text` (servo-cas syntax) as an expression in [`TransferFunction::cas`], with `s`
    /// read as the Laplace variable: a reference polynomial to compare with.
    pub fn parse(&mut self, text: &str) -> Result<ExprId, servo_cas::ParseError> {
        let e = self.cas.parse(text)?;
        let named = self.cas.symbol("s");
        let s = self.cas.sym_expr(self.s);
        Ok(self.cas.substitute(e, &HashMap::from([(named, s)])))
    }
}

fn polynomial(cas: &mut Cas, coeffs: &[ExprId], s: Symbol) -> ExprId {
    let s = cas.sym_expr(s);
    let terms: Vec<ExprId> = coeffs
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let p = cas.powi(s, k as i64);
            cas.mul2(*c, p)
        })
        .collect();
    cas.add(&terms)
}

/// Whether the model's equations are linear in y, v, w, u, λ (Jacobians constant), so the
/// linearization does not depend on the operating point and may keep parameters symbolic.
fn is_linear(model: &Model, cas: &mut Cas) -> bool {
    let mut vars: Vec<Symbol> = model.coordinates().to_vec();
    vars.extend(model.velocities());
    vars.extend(model.states());
    vars.extend(model.inputs());
    let mut exprs: Vec<ExprId> = model.mass_matrix().entries().to_vec();
    exprs.extend(model.input_matrix().entries());
    let mut linear_parts = model.forces().to_vec();
    linear_parts.extend(model.constraints());
    linear_parts.extend(model.dynamics());
    linear_parts.extend(model.outputs().iter().map(|o| o.expr));
    for e in linear_parts {
        for v in &vars {
            exprs.push(cas.diff(e, *v));
        }
    }
    let vars: HashSet<Symbol> = vars.into_iter().collect();
    exprs.iter().all(|e| !cas.depends_on_any(*e, &vars))
}

/// The transfer function (SISO) or the invariant-zero polynomial over the denominator
/// (MIMO) of the linearization at `point` (values of y, w, λ, u; velocities are zero).
pub(super) fn linear_pencil(
    model: &Model,
    cas: &mut Cas,
    point: &HashMap<Symbol, ExprId>,
) -> Result<TransferFunction, AnalysisError> {
    let lambdas = model.multipliers();
    let cg = constraint_jacobian(model, cas);
    let s = cas.symbol(LAPLACE);
    let se = cas.sym_expr(s);
    let s2 = cas.powi(se, 2);
    let zero = cas.zero();
    let (n, nw, nc, m) = (
        model.coordinates().len(),
        model.states().len(),
        lambdas.len(),
        model.inputs().len(),
    );
    let mut at = point.clone();
    for v in model.velocities() {
        at.insert(*v, zero);
    }
    at.insert(model.time(), zero);
    // Constraint forces and input forces, whose y-derivatives add to the stiffness.
    let total = applied_forces(model, cas, lambdas);
    let size = n + nw + nc;
    let mut r = Matrix::zeros(size + m, size + m, zero);
    let put = |cas: &mut Cas, r: &mut Matrix, i: usize, j: usize, e: ExprId| {
        let e = cas.substitute(e, &at);
        let e = cas.expand(e).unwrap_or(e);
        r.set(i, j, e);
    };
    for (i, &ti) in total.iter().enumerate() {
        for j in 0..n {
            let mij = cas.mul2(model.mass_matrix().get(i, j), s2);
            let dv = cas.diff(ti, model.velocities()[j]);
            let dvs = cas.mul2(dv, se);
            let dy = cas.diff(ti, model.coordinates()[j]);
            let e = cas.sub(mij, dvs);
            let e = cas.sub(e, dy);
            put(cas, &mut r, i, j, e);
        }
        for (l, w) in model.states().iter().enumerate() {
            let d = cas.diff(ti, *w);
            let nd = cas.neg(d);
            put(cas, &mut r, i, n + l, nd);
        }
        for c in 0..nc {
            let nd = cas.neg(cg.get(c, i));
            put(cas, &mut r, i, n + nw + c, nd);
        }
        for (k, u) in model.inputs().iter().enumerate() {
            let d = cas.diff(ti, *u);
            let nd = cas.neg(d);
            put(cas, &mut r, i, size + k, nd);
        }
    }
    for (l, f) in model.dynamics().iter().enumerate() {
        let row = n + l;
        for j in 0..n {
            let dy = cas.diff(*f, model.coordinates()[j]);
            let dv = cas.diff(*f, model.velocities()[j]);
            let dvs = cas.mul2(dv, se);
            let e = cas.add2(dy, dvs);
            let ne = cas.neg(e);
            put(cas, &mut r, row, j, ne);
        }
        for (c, w) in model.states().iter().enumerate() {
            let d = cas.diff(*f, *w);
            let mut e = cas.neg(d);
            if c == l {
                e = cas.add2(e, se);
            }
            put(cas, &mut r, row, n + c, e);
        }
        for (k, u) in model.inputs().iter().enumerate() {
            let d = cas.diff(*f, *u);
            let nd = cas.neg(d);
            put(cas, &mut r, row, size + k, nd);
        }
    }
    for c in 0..nc {
        for j in 0..n {
            put(cas, &mut r, n + nw + c, j, cg.get(c, j));
        }
    }
    for (o, out) in model.outputs().iter().enumerate() {
        for j in 0..n {
            let d = cas.diff(out.expr, model.coordinates()[j]);
            put(cas, &mut r, size + o, j, d);
        }
        for (l, w) in model.states().iter().enumerate() {
            let d = cas.diff(out.expr, *w);
            put(cas, &mut r, size + o, n + l, d);
        }
    }
    // Irrational constants (sqrt(2)/2 from cos(pi/4)) become symbols for the elimination:
    // fraction-free division is exact over Q[s, κ], not over Q(√2)[s] as the CAS sees it.
    let mut atoms: HashMap<ExprId, ExprId> = HashMap::new();
    let mut back: HashMap<Symbol, ExprId> = HashMap::new();
    let mut top = Matrix::zeros(size, size, zero);
    for i in 0..size + m {
        for j in 0..size + m {
            let e = cas.rebuild(r.get(i, j), &mut |cas, n| {
                if cas.as_number(n).is_some() || !cas.free_symbols(n).is_empty() {
                    return None;
                }
                if let Some(a) = atoms.get(&n) {
                    return Some(*a);
                }
                let k = cas.symbol(&format!("κ{}", atoms.len() + 1));
                let ke = cas.sym_expr(k);
                atoms.insert(n, ke);
                back.insert(k, n);
                Some(ke)
            });
            r.set(i, j, e);
            if i < size && j < size {
                top.set(i, j, e);
            }
        }
    }
    // Numeric parameters leave polynomials in s alone, whose determinants evaluation and
    // interpolation find in milliseconds where the general elimination takes minutes at
    // f = 64; symbolic parameters and κ atoms take the general path.
    let det = |cas: &mut Cas, a: &Matrix| match cas.det_univariate(a, s) {
        Some(d) => d,
        None => cas.det(a),
    };
    let den = det(cas, &top)?;
    let num = det(cas, &r)?;
    let coefficients = |cas: &mut Cas, e: ExprId| -> Result<Vec<ExprId>, AnalysisError> {
        let e = cas.expand(e)?;
        let e = cas.substitute(e, &back);
        let e = cas.expand(e)?;
        let p = cas.univariate(e, s)?;
        let mut c: Vec<ExprId> = p.coeffs.iter().map(|c| cas.simplify(*c)).collect();
        while c.len() > 1 && c.last().is_some_and(|x| cas.is_zero(*x)) {
            c.pop();
        }
        Ok(c)
    };
    let numerator = coefficients(cas, num)?;
    let denominator = coefficients(cas, den)?;
    Ok(TransferFunction {
        cas: cas.clone(),
        numerator,
        denominator,
        s,
    })
}

/// G(s) of a linear SISO model (or the zero polynomial over the pole polynomial of a MIMO
/// one) with the parameters named in `fixed` at their values and every other symbolic
/// (Eq. 3.13). Errors if the model is not linear (its linearization would depend on the
/// operating point).
pub fn transfer_function(model: &Model, fixed: &[&str]) -> Result<TransferFunction, AnalysisError> {
    let model = &model.at_values_of(|name| fixed.contains(&name));
    let mut cas = model.scratch();
    if !is_linear(model, &mut cas) {
        return Err(AnalysisError::IndexUndetermined(
            "the model is nonlinear: its transfer function depends on the operating point (use `analyze`, which linearizes about the equilibrium)".to_owned(),
        ));
    }
    linear_pencil(model, &mut cas, &HashMap::new())
}

/// Above this pencil dimension (coordinates, states, multipliers and inputs) the symbolic
/// G(s) is not formed: it fills pages, and its determinant over symbolic parameters takes
/// seconds at 33 (the 32-mass chain) and minutes at 65.
pub const SYMBOLIC_TRANSFER_FUNCTION_MAX: usize = 24;

/// G(s) with every parameter symbolic (Eq. 3.13) for a linear SISO model of pencil dimension
/// up to [`SYMBOLIC_TRANSFER_FUNCTION_MAX`]; `None` otherwise.
pub fn symbolic_transfer_function(model: &Model) -> Option<TransferFunction> {
    let dimension = model.coordinates().len()
        + model.states().len()
        + model.constraints().len()
        + model.inputs().len();
    if model.outputs().len() != 1 || dimension > SYMBOLIC_TRANSFER_FUNCTION_MAX {
        return None;
    }
    transfer_function(model, &[]).ok()
}
