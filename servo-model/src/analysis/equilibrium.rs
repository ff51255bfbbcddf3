//! The static equilibrium the analysis linearizes about: Newton's method on the symbolic
//! equations evaluated numerically (a few unknowns, once per analysis).

use std::collections::HashMap;

use nalgebra::DMatrix;
use servo_cas::{Cas, ExprId, Matrix, Symbol};

use super::coupling::jacobian;
use crate::mechanics::applied_forces;
use crate::model::Model;

/// The unknowns of the static equilibrium with the outputs at zero, in order.
pub(crate) struct Equilibrium {
    pub(crate) symbols: Vec<Symbol>,
    pub(crate) values: Vec<f64>,
}

/// The equilibrium with the outputs at zero; where there is none (a crane's load cannot hang
/// at the height of its trolley), with the outputs at −1, then at 1. Each from the origin,
/// then from a point off it (constraint gradients often vanish at the origin). With `p`, a
/// point where P cannot be evaluated (a singular configuration) is passed over.
pub(crate) fn equilibrium(
    model: &Model,
    cas: &mut Cas,
    p: Option<&Matrix>,
) -> Result<(Equilibrium, f64), String> {
    let mut first_error = None;
    for target in [0.0, -1.0, 1.0] {
        for offset in [0.0, 0.5] {
            match equilibrium_at(model, cas, target, offset) {
                Ok(eq) => {
                    // A singular configuration (a rope of length 0) is no operating point.
                    let env: HashMap<Symbol, f64> = eq
                        .symbols
                        .iter()
                        .copied()
                        .zip(eq.values.iter().copied())
                        .collect();
                    let regular = p.is_none_or(|p| {
                        p.entries()
                            .iter()
                            .all(|e| cas.eval(*e, &env).is_ok_and(f64::is_finite))
                    });
                    if regular {
                        return Ok((eq, target));
                    }
                    first_error.get_or_insert_with(|| {
                        "the equilibrium found is a singular configuration".to_owned()
                    });
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
    }
    Err(first_error.unwrap_or_default())
}

/// Newton on `q(y, 0, w) + C_gᵀλ + B u = 0`, `c_g = 0`, `f(y, 0, w, u) = 0`, `z = target`,
/// starting at `offset` in every unknown.
fn equilibrium_at(
    model: &Model,
    cas: &mut Cas,
    target: f64,
    offset: f64,
) -> Result<Equilibrium, String> {
    let lambdas = model.multipliers();
    let zero = cas.zero();
    let still: HashMap<Symbol, ExprId> = model
        .velocities()
        .iter()
        .map(|v| (*v, zero))
        .chain([(model.time(), zero)])
        .collect();
    let mut eqs: Vec<ExprId> = applied_forces(model, cas, lambdas)
        .into_iter()
        .map(|e| cas.substitute(e, &still))
        .collect();
    eqs.extend(model.constraints());
    for f in model.dynamics() {
        eqs.push(cas.substitute(*f, &still));
    }
    let target_e = servo_cas::number::from_f64(target).map_or(zero, |r| cas.number(r));
    for o in model.outputs() {
        eqs.push(cas.sub(o.expr, target_e));
    }
    let symbols = unknowns(model);
    let jac = jacobian(cas, &eqs, &symbols);
    let size = symbols.len();
    let mut x = vec![offset; size];
    let eval = |cas: &Cas, e: ExprId, x: &[f64]| -> Result<f64, String> {
        let env: HashMap<Symbol, f64> = symbols.iter().copied().zip(x.iter().copied()).collect();
        cas.eval(e, &env).map_err(|e| e.to_string())
    };
    for _ in 0..50 {
        let f: Vec<f64> = eqs
            .iter()
            .map(|e| eval(cas, *e, &x))
            .collect::<Result<_, _>>()?;
        let norm = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if !norm.is_finite() {
            return Err("non-finite residual".to_owned());
        }
        if norm < 1e-13 {
            return Ok(Equilibrium { symbols, values: x });
        }
        let mut j = DMatrix::zeros(size, size);
        for r in 0..size {
            for c in 0..size {
                j[(r, c)] = eval(cas, jac.get(r, c), &x)?;
            }
        }
        let rhs = nalgebra::DVector::from_vec(f.iter().map(|v| -v).collect());
        if j.iter().any(|v| !v.is_finite()) {
            return Err("non-finite Jacobian of the equilibrium equations".to_owned());
        }
        let dx = j
            .lu()
            .solve(&rhs)
            .ok_or_else(|| "singular Jacobian of the equilibrium equations".to_owned())?;
        for (xi, d) in x.iter_mut().zip(dx.iter()) {
            *xi += d;
        }
    }
    Err("Newton did not converge in 50 iterations".to_owned())
}

/// The unknowns of the static equilibrium, in order: coordinates, states, multipliers,
/// inputs.
pub(super) fn unknowns(model: &Model) -> Vec<Symbol> {
    let mut symbols: Vec<Symbol> = model.coordinates().to_vec();
    symbols.extend(model.states());
    symbols.extend(model.multipliers());
    symbols.extend(model.inputs());
    symbols
}
