//! The static equilibrium the analysis linearizes about: Newton's method on the symbolic
//! equations evaluated numerically (a few unknowns, once per analysis).

use std::collections::{HashMap, VecDeque};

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

/// Where Newton starts, every unknown at the same value: the origin, then points off it
/// (constraint gradients often vanish at the origin).
const STARTS: [f64; 3] = [0.0, 0.5, -0.5];

/// How many coordinates are reflected in the search for a stable branch.
const MAX_REFLECTIONS: usize = 16;

/// The equilibrium with the outputs at zero; where there is none (a crane's load cannot hang
/// at the height of its trolley), with the outputs at −1, then at 1, each from the [`STARTS`]. With `p`, a
/// point where P cannot be evaluated (a singular configuration) is passed over.
///
/// A nonlinear model can rest in several equilibria with the same outputs (a pendulum
/// hanging or upright). The one taken is the one a system at rest sits in: the fewest
/// directions in which the potential decreases (see [`Stiffness::unstable_directions`]), the first
/// found among equals, so a model with a single equilibrium is unaffected.
pub(crate) fn equilibrium(
    model: &Model,
    cas: &mut Cas,
    p: Option<&Matrix>,
) -> Result<(Equilibrium, f64), String> {
    let mut first_error = None;
    // Built when the first regular equilibrium is met, then shared by every candidate.
    let mut stiffness: Option<Stiffness> = None;
    for target in [0.0, -1.0, 1.0] {
        let targets = vec![target; model.outputs().len()];
        if let Some(eq) = rest_search(model, cas, p, &targets, &mut stiffness, &mut first_error) {
            return Ok((eq, target));
        }
    }
    Err(first_error.unwrap_or_default())
}

/// The rest state with the outputs at `outputs` (one value each) that the analysis
/// would take, by name (coordinates, first-order states, multipliers, inputs): where a
/// solve starts, on the branch the analysis linearizes about (a pendulum hanging, not
/// upright), whatever a generic Newton guess would meet first.
pub fn rest_state(model: &Model, outputs: &[f64]) -> Result<Vec<(String, f64)>, String> {
    if outputs.len() != model.outputs().len() {
        return Err("one value per output is needed".to_owned());
    }
    let model = model.at_parameter_values();
    let mut cas = model.scratch();
    let mut first_error = None;
    let mut stiffness = None;
    let found = rest_search(
        &model,
        &mut cas,
        None,
        outputs,
        &mut stiffness,
        &mut first_error,
    );
    // Past the CAS budget whatever was derived is unusable.
    cas.check_budget().map_err(|e| e.to_string())?;
    match found {
        Some(eq) => Ok(eq
            .symbols
            .iter()
            .map(|s| model.name_of(*s).to_owned())
            .zip(eq.values)
            .collect()),
        None => Err(first_error.unwrap_or_default()),
    }
}

/// The search of [`equilibrium`] for one set of output values: Newton from each of
/// [`STARTS`], then from the reflections and half turns of an unstable rest point; the
/// rest point with the fewest unstable directions, within the fewest turns. Errors met on
/// the way go to `first_error`.
fn rest_search(
    model: &Model,
    cas: &mut Cas,
    p: Option<&Matrix>,
    targets: &[f64],
    stiffness: &mut Option<Stiffness>,
    first_error: &mut Option<String>,
) -> Option<Equilibrium> {
    let mut best: Option<(usize, Equilibrium)> = None;
    let system = RestSystem::new(model, cas, targets);
    let size = system.symbols.len();
    let mut starts: VecDeque<Vec<f64>> = STARTS.iter().map(|v| vec![*v; size]).collect();
    let mut reflected = false;
    while let Some(x0) = starts.pop_front() {
        match system.solve(cas, x0) {
            Ok(eq) => {
                // A singular configuration (a rope of length 0) is no operating point.
                let env = rest_environment(model, &eq);
                let regular = p.is_none_or(|p| {
                    p.entries()
                        .iter()
                        .all(|e| cas.eval(*e, &env).is_ok_and(f64::is_finite))
                });
                if !regular {
                    first_error.get_or_insert_with(|| {
                        "the equilibrium found is a singular configuration".to_owned()
                    });
                    continue;
                }
                let unstable = stiffness
                    .get_or_insert_with(|| Stiffness::new(model, cas))
                    .unstable_directions(cas, &env);
                // An unstable rest point: look for the other branches of the geometry
                // from its reflections, one coordinate at a time (a pendulum's load
                // above its pivot, reflected below it), and from half turns of each
                // coordinate towards zero (an angle: the load at φ = −3π, above its
                // pivot, turned to −2π below it).
                if unstable > 0 && !reflected {
                    reflected = true;
                    starts.clear();
                    for i in 0..model.coordinates().len().min(MAX_REFLECTIONS) {
                        let mut x = eq.values.clone();
                        x[i] = -x[i];
                        starts.push_back(x);
                    }
                    for i in 0..model.coordinates().len().min(MAX_REFLECTIONS) {
                        let mut x = eq.values.clone();
                        x[i] -= std::f64::consts::PI.copysign(x[i]);
                        starts.push_back(x);
                    }
                }
                if best.as_ref().is_none_or(|(u, _)| unstable < *u) {
                    best = Some((unstable, eq));
                }
                if unstable == 0 {
                    break;
                }
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    best.map(|(_, eq)| system.fewest_turns(cas, eq))
}

/// The stiffness of the forces at rest and the gradients of what an equilibrium holds (the
/// constraints and the outputs), symbolically in the coordinates: built once, evaluated at
/// each candidate equilibrium.
struct Stiffness {
    /// ∂(q + C_gᵀλ + Bu)/∂y at rest, n × n.
    stiffness: Matrix,
    /// ∂(c_g, z)/∂y, one row per constraint and output.
    gradients: Matrix,
    rows: usize,
    n: usize,
}

impl Stiffness {
    fn new(model: &Model, cas: &mut Cas) -> Stiffness {
        let coordinates = model.coordinates().to_vec();
        let forces = forces_at_rest(model, cas);
        let mut held: Vec<ExprId> = model.constraints().to_vec();
        held.extend(model.outputs().iter().map(|o| o.expr));
        Stiffness {
            stiffness: jacobian(cas, &forces, &coordinates),
            gradients: jacobian(cas, &held, &coordinates),
            rows: held.len(),
            n: coordinates.len(),
        }
    }

    /// At an equilibrium `env`, the number of directions in which the configuration can
    /// move with the constraints and the outputs held and the forces pushing it on: the
    /// negative eigenvalues of the stiffness K = −∂(q + C_gᵀλ + Bu)/∂y (λ, u and the states
    /// held), symmetrized and restricted to the null space of the constraint and output
    /// gradients. Zero for a hanging pendulum, one for an upright one; `usize::MAX` where it
    /// cannot be evaluated, so such a point is taken only when there is no other.
    fn unstable_directions(&self, cas: &Cas, env: &HashMap<Symbol, f64>) -> usize {
        let n = self.n;
        if n == 0 {
            // First-order dynamics only: no configuration to move (nalgebra refuses empty
            // eigenproblems).
            return 0;
        }
        let numeric = |m: &Matrix, rows: usize| -> Option<DMatrix<f64>> {
            let mut out = DMatrix::zeros(rows, n);
            for r in 0..rows {
                for c in 0..n {
                    out[(r, c)] = cas.eval(m.get(r, c), env).ok().filter(|v| v.is_finite())?;
                }
            }
            Some(out)
        };
        let (Some(k), Some(g)) = (
            numeric(&self.stiffness, n),
            numeric(&self.gradients, self.rows),
        ) else {
            return usize::MAX;
        };
        let k = -(&k + k.transpose()) / 2.0;
        // An orthonormal basis of the null space of g: the eigenvectors of gᵀg (n × n, so
        // complete whatever the number of rows) beyond its rank.
        let gram = g.transpose() * &g;
        let eigen = gram.symmetric_eigen();
        let largest = eigen.eigenvalues.iter().copied().fold(0.0f64, f64::max);
        let null: Vec<usize> = (0..n)
            .filter(|&i| eigen.eigenvalues[i] <= 1e-12 * largest.max(1.0))
            .collect();
        let basis = DMatrix::from_fn(n, null.len(), |r, c| eigen.eigenvectors[(r, null[c])]);
        if basis.ncols() == 0 {
            return 0;
        }
        let restricted = basis.transpose() * k * &basis;
        let scale = restricted.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        restricted
            .symmetric_eigenvalues()
            .iter()
            .filter(|e| **e < -1e-9 * scale.max(1e-300))
            .count()
    }
}

/// The static equilibrium's equations with the outputs at their targets, `q(y, 0, w) + C_gᵀλ +
/// B u = 0`, `c_g = 0`, `f(y, 0, w, u) = 0`, `z = target`, and their Jacobian in the
/// unknowns: built once per target, solved from every start.
struct RestSystem {
    symbols: Vec<Symbol>,
    /// The first `coordinates` symbols are the model's coordinates.
    coordinates: usize,
    eqs: Vec<ExprId>,
    jac: Matrix,
}

impl RestSystem {
    fn new(model: &Model, cas: &mut Cas, targets: &[f64]) -> RestSystem {
        let still = at_rest(model, cas);
        let mut eqs = forces_at_rest(model, cas);
        eqs.extend(model.constraints());
        for f in model.dynamics() {
            eqs.push(cas.substitute(*f, &still));
        }
        let zero = cas.zero();
        for (o, target) in model.outputs().iter().zip(targets) {
            let target_e = servo_cas::number::from_f64(*target).map_or(zero, |r| cas.number(r));
            eqs.push(cas.sub(o.expr, target_e));
        }
        let symbols = unknowns(model);
        let jac = jacobian(cas, &eqs, &symbols);
        RestSystem {
            coordinates: model.coordinates().len(),
            symbols,
            eqs,
            jac,
        }
    }

    /// `eq` with each coordinate beyond ±π moved by whole turns towards zero where the
    /// equations hold there as well (an angle of −2π is the rest at 0): the same
    /// configuration, as a user would write it. A coordinate the equations are not periodic
    /// in stays.
    fn fewest_turns(&self, cas: &Cas, mut eq: Equilibrium) -> Equilibrium {
        use std::f64::consts::TAU;
        for i in 0..self.coordinates {
            let turns = (eq.values[i] / TAU).round();
            if turns == 0.0 {
                continue;
            }
            let mut x = eq.values.clone();
            x[i] -= turns * TAU;
            if self.residual_norm(cas, &x).is_some_and(|r| r < 1e-12) {
                eq.values = x;
            }
        }
        eq
    }

    /// The unknowns at the values `x`, as the CAS evaluates them.
    fn environment(&self, x: &[f64]) -> HashMap<Symbol, f64> {
        self.symbols
            .iter()
            .copied()
            .zip(x.iter().copied())
            .collect()
    }

    /// `max |equations|` at `x`; `None` where they cannot be evaluated.
    fn residual_norm(&self, cas: &Cas, x: &[f64]) -> Option<f64> {
        let env = self.environment(x);
        self.eqs.iter().try_fold(0.0f64, |m, e| {
            let v = cas.eval(*e, &env).ok().filter(|v| v.is_finite())?;
            Some(m.max(v.abs()))
        })
    }

    /// Newton's method from `x`.
    fn solve(&self, cas: &Cas, mut x: Vec<f64>) -> Result<Equilibrium, String> {
        let size = self.symbols.len();
        let eval = |e: ExprId, x: &[f64]| -> Result<f64, String> {
            cas.eval(e, &self.environment(x)).map_err(|e| e.to_string())
        };
        for _ in 0..50 {
            let f: Vec<f64> = self
                .eqs
                .iter()
                .map(|e| eval(*e, &x))
                .collect::<Result<_, _>>()?;
            let norm = f.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !norm.is_finite() {
                return Err("non-finite residual".to_owned());
            }
            if norm < 1e-13 {
                return Ok(Equilibrium {
                    symbols: self.symbols.clone(),
                    values: x,
                });
            }
            let mut j = DMatrix::zeros(size, size);
            for r in 0..size {
                for c in 0..size {
                    j[(r, c)] = eval(self.jac.get(r, c), &x)?;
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
}

/// The values of an equilibrium's unknowns and t = 0, where the model is evaluated at rest
/// (P, the stiffness: a rheonomic model's mass matrix reads t).
pub(crate) fn rest_environment(model: &Model, eq: &Equilibrium) -> HashMap<Symbol, f64> {
    let mut env: HashMap<Symbol, f64> = eq
        .symbols
        .iter()
        .copied()
        .zip(eq.values.iter().copied())
        .collect();
    env.insert(model.time(), 0.0);
    env
}

/// Every velocity and t at zero.
fn at_rest(model: &Model, cas: &mut Cas) -> HashMap<Symbol, ExprId> {
    let zero = cas.zero();
    model
        .velocities()
        .iter()
        .map(|v| (*v, zero))
        .chain([(model.time(), zero)])
        .collect()
}

/// q + C_gᵀλ + Bu with every velocity and t at zero: what must vanish at rest.
fn forces_at_rest(model: &Model, cas: &mut Cas) -> Vec<ExprId> {
    let still = at_rest(model, cas);
    applied_forces(model, cas, model.multipliers())
        .into_iter()
        .map(|e| cas.substitute(e, &still))
        .collect()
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
