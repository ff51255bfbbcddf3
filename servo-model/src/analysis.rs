//! The analysis of seed Sects. 2–3 at given parameter values: the coupling matrix P and the
//! realization, the vector relative degree, the differentiation index of the servo-constraint
//! DAE, the internal dynamics, and the linearization about the equilibrium (transfer
//! function, transmission zeros, minimum phase).
//!
//! Methods, and why:
//! - **P** is solved, never inverted: `M X = B`, `P = H X` (Eq. 3.9). With geometric
//!   constraints the accelerations obey the constraints too, so P is the *constrained*
//!   coupling `H X` with `[M C_gᵀ; C_g 0] [X; Λ] = [B; 0]`, which equals
//!   `H (M⁻¹ − M⁻¹C_gᵀ(C_g M⁻¹ C_gᵀ)⁻¹C_g M⁻¹) B`. Eq. 3.9 applied literally would ignore the
//!   constraint forces (it gives P = 0 for the redundant mass-on-car at 45°, where r = 2).
//! - **Relative degree**: Lie derivatives of each output along the dynamics (λ eliminated
//!   by the acceleration-level constraint) until an input appears; the vector relative degree
//!   exists when the decoupling matrix has full generic rank.
//! - **Index**: the servo-constraint DAE (Eqs. 3.1–3.4) is semi-explicit, `ẋ = f(x, μ, t)`,
//!   `0 = g(x, t)`, with algebraic unknowns μ = (u, λ). Each step takes the Jacobian
//!   `J = ∂g/∂μ`; the combinations `Nᵀg` with `NᵀJ = 0` are constraints on the state alone
//!   (hidden constraints), and are differentiated along the flow once more; the rows that do
//!   reach μ are kept. When `J` has full rank, one more differentiation gives μ̇: the index
//!   is the number of steps plus one. The hidden constraints are exact symbolic functions, so
//!   there is no rank test at inconsistent random points; their count gives the dimension of
//!   the internal dynamics, `dim x − #constraints`. For ODE models this is `max rᵢ + 1`.
//! - **Zeros**: the linearization about the equilibrium with the outputs at zero, as the
//!   second-order pencil `S(s) = [M s² + D s + K, …]`. Its determinant is the denominator of
//!   G(s); the Rosenbrock determinant `det [S, −B; C, 0]` is the numerator (SISO) or the
//!   invariant-zero polynomial (MIMO). The zeros are the zero-dynamics eigenvalues.

use std::collections::{HashMap, HashSet};
use std::fmt;

use nalgebra::DMatrix;
use servo_cas::{Cas, CasError, ExprId, Matrix, Symbol};

use crate::model::Model;

/// How the inputs reach the outputs (seed Sect. 3, Fig. 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Realization {
    /// P has full rank m: index 3 (for second-order outputs).
    Orthogonal,
    /// 0 < rank P < m.
    Mixed,
    /// P = 0: no output is actuated directly.
    Tangential,
}

impl Realization {
    /// The JSON spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Realization::Orthogonal => "orthogonal",
            Realization::Mixed => "mixed",
            Realization::Tangential => "tangential",
        }
    }
}

/// Why an analysis could not be completed.
#[derive(Debug, Clone, PartialEq)]
pub enum AnalysisError {
    /// The mass matrix (or the constrained saddle-point matrix) is singular.
    SingularMassMatrix(String),
    /// The servo-constraints never determine all inputs and multipliers: the outputs are
    /// dependent, or an input never reaches them.
    IndexUndetermined(String),
    /// A CAS operation failed (e.g. expression swell).
    Cas(CasError),
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalysisError::SingularMassMatrix(s) => write!(f, "singular mass matrix: {s}"),
            AnalysisError::IndexUndetermined(s) => {
                write!(f, "the differentiation index is not defined: {s}")
            }
            AnalysisError::Cas(e) => write!(f, "symbolic computation failed: {e}"),
        }
    }
}

impl std::error::Error for AnalysisError {}

impl From<CasError> for AnalysisError {
    fn from(e: CasError) -> Self {
        AnalysisError::Cas(e)
    }
}

/// A transfer function `G(s) = n(s)/d(s)`, coefficients from s⁰ up.
#[derive(Debug, Clone)]
pub struct TransferFunction {
    /// Numerator coefficients (the Rosenbrock determinant), lowest power first.
    pub numerator: Vec<ExprId>,
    /// Denominator coefficients (the pencil determinant), lowest power first.
    pub denominator: Vec<ExprId>,
    /// The symbol `s`.
    pub s: Symbol,
}

impl TransferFunction {
    /// `(k2 + d2*s) / (m1*m2*s^4 + ...)`: each polynomial in descending powers of s, the
    /// coefficients printed by servo-cas.
    pub fn display(&self, cas: &mut Cas) -> String {
        format!(
            "({}) / ({})",
            polynomial_text(cas, &self.numerator),
            polynomial_text(cas, &self.denominator)
        )
    }

    /// The numerator and denominator as expressions in s.
    pub fn polynomials(&self, cas: &mut Cas) -> (ExprId, ExprId) {
        (
            polynomial(cas, &self.numerator, self.s),
            polynomial(cas, &self.denominator, self.s),
        )
    }
}

/// `c_n s^n + … + c_0`, highest power first, zero terms left out.
fn polynomial_text(cas: &mut Cas, coeffs: &[ExprId]) -> String {
    let mut out = String::new();
    for (k, c) in coeffs.iter().enumerate().rev() {
        if cas.is_zero_literal(*c) {
            continue;
        }
        let (sign, magnitude) = match cas.as_number(*c) {
            Some(r) if r < &servo_cas::Rational::from_integer(0.into()) => {
                let m = cas.neg(*c);
                ("-", m)
            }
            _ => ("+", *c),
        };
        let text = cas.print(magnitude);
        let is_sum = matches!(cas.node(magnitude), servo_cas::Node::Add(_));
        let coefficient = if is_sum { format!("({text})") } else { text };
        let power = match k {
            0 => String::new(),
            1 => "s".to_owned(),
            _ => format!("s^{k}"),
        };
        let term = match (coefficient.as_str(), power.is_empty()) {
            (c, true) => c.to_owned(),
            ("1", false) => power,
            (c, false) => format!("{c}*{power}"),
        };
        if out.is_empty() {
            if sign == "-" {
                out.push('-');
            }
        } else {
            out.push_str(&format!(" {sign} "));
        }
        out.push_str(&term);
    }
    if out.is_empty() {
        out.push('0');
    }
    out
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

/// Everything `servo analyze` reports.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The model's name.
    pub model: String,
    /// Coordinate names.
    pub coordinates: Vec<String>,
    /// First-order state names.
    pub states: Vec<String>,
    /// Input names.
    pub inputs: Vec<String>,
    /// Output names.
    pub outputs: Vec<String>,
    /// Number of Lagrange multipliers.
    pub multipliers: usize,
    /// The parameter values analysed at: (name, exact value printed, value).
    pub parameters: Vec<(String, String, f64)>,
    /// The output functions at those values, printed.
    pub output_functions: Vec<String>,
    /// P(y) printed by servo-cas, at the parameter values.
    pub p: Vec<Vec<String>>,
    /// P at the equilibrium.
    pub p_numeric: Vec<Vec<f64>>,
    /// Generic rank of P over the configurations.
    pub p_rank: usize,
    /// From the rank.
    pub realization: Realization,
    /// Vector relative degree, `None` where the decoupling matrix is singular.
    pub relative_degree: Option<Vec<usize>>,
    /// Differentiation index of the servo-constraint DAE.
    pub dae_index: usize,
    /// Dimension of the internal dynamics.
    pub internal_dynamics_dim: usize,
    /// No internal dynamics.
    pub flat: bool,
    /// Zeros of the linearization, `[re, im]`, sorted.
    pub zero_dynamics_eigenvalues: Vec<[f64; 2]>,
    /// All zeros in the open left half-plane; `None` without internal dynamics.
    pub minimum_phase: Option<bool>,
    /// SISO only: G(s) at the parameter values, printed.
    pub transfer_function: Option<String>,
    /// SISO linear models only: G(s) with every parameter symbolic (Eq. 3.13), printed.
    pub transfer_function_symbolic: Option<String>,
    /// The equilibrium with the outputs at zero: (name, value) for coordinates, states,
    /// multipliers and inputs.
    pub equilibrium: Vec<(String, f64)>,
    /// The value every output has at that equilibrium (0 unless there is none there).
    pub equilibrium_outputs: f64,
    /// Things the user should know (rank loss at the equilibrium, …).
    pub warnings: Vec<String>,
}

impl Analysis {
    /// The highest relative degree, or `index − 1` where the vector relative degree does
    /// not exist: how many derivatives of the reference the input needs.
    pub fn reference_smoothness(&self) -> usize {
        match &self.relative_degree {
            Some(r) => r.iter().copied().max().unwrap_or(0),
            None => self.dae_index.saturating_sub(1),
        }
    }

    /// A plain-words verdict, e.g. "tangential realization, flat: the inverse is algebraic;
    /// DAE index 5; the reference must be C⁴".
    pub fn verdict(&self) -> String {
        let inner = if self.flat {
            "flat: the inverse is algebraic".to_owned()
        } else {
            let stability = match self.minimum_phase {
                Some(true) => "minimum phase: the zero dynamics are asymptotically stable",
                Some(false)
                    if self
                        .zero_dynamics_eigenvalues
                        .iter()
                        .any(|z| z[0] > MARGIN * (1.0 + z[0].hypot(z[1]))) =>
                {
                    "not minimum phase: the zero dynamics are unstable"
                }
                Some(false) => {
                    "not minimum phase: zeros on the imaginary axis (the zero dynamics are only marginally stable)"
                }
                None => "stability of the zero dynamics unknown",
            };
            format!(
                "internal dynamics of dimension {} ({stability})",
                self.internal_dynamics_dim
            )
        };
        format!(
            "{} realization, {inner}; DAE index {}; the reference must be C{}",
            self.realization.as_str(),
            self.dae_index,
            superscript(self.reference_smoothness())
        )
    }
}

fn superscript(n: usize) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    n.to_string()
        .chars()
        .map(|c| DIGITS[c.to_digit(10).unwrap_or(0) as usize])
        .collect()
}

// ---- the coupling matrix ------------------------------------------------------------------

/// H = ∂z/∂y (Z = I, so H̃ = H), m × n.
pub fn output_jacobian(model: &mut Model) -> Matrix {
    let (m, n) = (model.outputs.len(), model.coordinates.len());
    let zero = model.cas.zero();
    let mut h = Matrix::zeros(m, n, zero);
    for i in 0..m {
        for j in 0..n {
            let d = model.cas.diff(model.outputs[i].expr, model.coordinates[j]);
            h.set(i, j, d);
        }
    }
    h
}

/// C_g = ∂c_g/∂y, n_c × n.
pub fn constraint_jacobian(model: &mut Model) -> Matrix {
    let (k, n) = (model.constraints.len(), model.coordinates.len());
    let zero = model.cas.zero();
    let mut c = Matrix::zeros(k, n, zero);
    for i in 0..k {
        for j in 0..n {
            let d = model.cas.diff(model.constraints[i], model.coordinates[j]);
            c.set(i, j, d);
        }
    }
    c
}

/// Solve the mechanical accelerations for right-hand sides `rhs` (n × k), honouring the
/// constraints when there are any: `[M C_gᵀ; C_g 0] [X; Λ] = [rhs; extra]`, returning X.
fn constrained_solve(
    model: &mut Model,
    cg: &Matrix,
    rhs: &Matrix,
    extra: Option<&Matrix>,
) -> Result<Matrix, AnalysisError> {
    let n = model.coordinates.len();
    let k = cg.rows();
    let zero = model.cas.zero();
    let size = n + k;
    let mut a = Matrix::zeros(size, size, zero);
    for i in 0..n {
        for j in 0..n {
            a.set(i, j, model.mass_matrix.get(i, j));
        }
    }
    for c in 0..k {
        for j in 0..n {
            let e = cg.get(c, j);
            let ne = model.cas.neg(e);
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
    let x = model.cas.solve(&a, &b).map_err(|e| match e {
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
            let e = model.cas.simplify(x.get(i, j));
            top.set(i, j, e);
        }
    }
    Ok(top)
}

/// P = H M⁻¹ B (Eq. 3.9), the constrained coupling when the model has geometric constraints.
/// Parameters stay symbolic unless the model was substituted ([`Model::at_values`]).
pub fn coupling_matrix(model: &mut Model) -> Result<Matrix, AnalysisError> {
    let h = output_jacobian(model);
    let cg = constraint_jacobian(model);
    let b = model.input_matrix.clone();
    let x = constrained_solve(model, &cg, &b, None)?;
    let p = model.cas.mat_mul(&h, &x)?;
    Ok(model.cas.mat_simplify(&p))
}

// ---- time derivatives along the flow ------------------------------------------------------

/// `d/dt` along `ẋ = f(x, μ, t)`, with the reference derivatives `z_d^(k)` as symbols.
struct Flow {
    /// (variable, its time derivative).
    derivatives: Vec<(Symbol, ExprId)>,
    time: Symbol,
    /// `reference[i][k]` = z_{d,i}^(k).
    reference: Vec<Vec<Symbol>>,
    output_names: Vec<String>,
}

impl Flow {
    fn reference_symbol(&mut self, cas: &mut Cas, i: usize, k: usize) -> Symbol {
        while self.reference[i].len() <= k {
            let j = self.reference[i].len();
            let s = cas.symbol(&format!("{}_d^({j})", self.output_names[i]));
            self.reference[i].push(s);
        }
        self.reference[i][k]
    }

    fn ddt(&mut self, cas: &mut Cas, e: ExprId) -> ExprId {
        if cas.over_budget() {
            // The caller's `check_budget` reports it; the result is not used.
            return e;
        }
        let free = cas.free_symbols(e);
        let mut terms = Vec::new();
        for (x, dx) in &self.derivatives {
            if free.contains(x) {
                let d = cas.diff(e, *x);
                terms.push(cas.mul2(d, *dx));
            }
        }
        if free.contains(&self.time) {
            terms.push(cas.diff(e, self.time));
        }
        for i in 0..self.reference.len() {
            for k in 0..self.reference[i].len() {
                let r = self.reference[i][k];
                if free.contains(&r) {
                    let d = cas.diff(e, r);
                    let next = self.reference_symbol(cas, i, k + 1);
                    let n = cas.sym_expr(next);
                    terms.push(cas.mul2(d, n));
                }
            }
        }
        if cas.over_budget() {
            // A derivative stopped at the budget: do not sum and simplify what it left.
            return e;
        }
        let sum = cas.add(&terms);
        cas.simplify(sum)
    }
}

/// The first-order system: x = (y, v, w) with ẏ = v, v̇ = a, ẇ = f.
fn state_flow(model: &mut Model, accelerations: &[ExprId]) -> Flow {
    let mut derivatives = Vec::new();
    for (y, v) in model.coordinates.iter().zip(&model.velocities) {
        derivatives.push((*y, model.cas.sym_expr(*v)));
    }
    for (v, a) in model.velocities.iter().zip(accelerations) {
        derivatives.push((*v, *a));
    }
    for (w, f) in model.states.iter().zip(&model.dynamics) {
        derivatives.push((*w, *f));
    }
    Flow {
        derivatives,
        time: model.time,
        reference: vec![Vec::new(); model.outputs.len()],
        output_names: model.outputs.iter().map(|o| o.name.clone()).collect(),
    }
}

/// a = M⁻¹(q + C_gᵀλ + B u), λ as unknowns (for the index reduction).
fn accelerations_with_multipliers(
    model: &mut Model,
    lambdas: &[Symbol],
) -> Result<Vec<ExprId>, AnalysisError> {
    let n = model.coordinates.len();
    let cg = constraint_jacobian(model);
    let mut rhs = Vec::with_capacity(n);
    for i in 0..n {
        let mut terms = vec![model.forces[i]];
        for (c, l) in lambdas.iter().enumerate() {
            let le = model.cas.sym_expr(*l);
            terms.push(model.cas.mul2(cg.get(c, i), le));
        }
        for (k, u) in model.inputs.clone().iter().enumerate() {
            let ue = model.cas.sym_expr(*u);
            terms.push(model.cas.mul2(model.input_matrix.get(i, k), ue));
        }
        rhs.push(model.cas.add(&terms));
    }
    let rhs = Matrix::new(n, 1, rhs)?;
    let none = Matrix::zeros(0, n, model.cas.zero());
    let x = constrained_solve(model, &none, &rhs, None)?;
    Ok(x.column(0))
}

/// a(y, v, w, u) with λ eliminated by the acceleration-level constraint
/// `C_g a + (d/dt C_g) v = 0` (for the relative degree).
fn accelerations_eliminated(model: &mut Model) -> Result<Vec<ExprId>, AnalysisError> {
    let n = model.coordinates.len();
    let cg = constraint_jacobian(model);
    let mut rhs = Vec::with_capacity(n);
    for i in 0..n {
        let mut terms = vec![model.forces[i]];
        for (k, u) in model.inputs.clone().iter().enumerate() {
            let ue = model.cas.sym_expr(*u);
            terms.push(model.cas.mul2(model.input_matrix.get(i, k), ue));
        }
        rhs.push(model.cas.add(&terms));
    }
    let rhs = Matrix::new(n, 1, rhs)?;
    // γ = −Σ_j ∂(C_g v)/∂y_j v_j
    let mut gamma = Vec::with_capacity(cg.rows());
    for c in 0..cg.rows() {
        let mut cv = Vec::new();
        for j in 0..n {
            let vj = model.cas.sym_expr(model.velocities[j]);
            cv.push(model.cas.mul2(cg.get(c, j), vj));
        }
        let cv = model.cas.add(&cv);
        let mut terms = Vec::new();
        for j in 0..n {
            let d = model.cas.diff(cv, model.coordinates[j]);
            let vj = model.cas.sym_expr(model.velocities[j]);
            terms.push(model.cas.mul2(d, vj));
        }
        let s = model.cas.add(&terms);
        gamma.push(model.cas.neg(s));
    }
    let gamma = Matrix::new(cg.rows(), 1, gamma)?;
    let x = constrained_solve(model, &cg, &rhs, Some(&gamma))?;
    Ok(x.column(0))
}

fn jacobian(cas: &mut Cas, rows: &[ExprId], vars: &[Symbol]) -> Matrix {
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

// ---- relative degree ----------------------------------------------------------------------

/// The vector relative degree of a model already at its parameter values: per output, the
/// first derivative an input appears in (within `dim x`), provided every output has one and
/// the decoupling matrix has full generic rank; `None` otherwise.
fn vector_relative_degree(model: &mut Model) -> Result<Option<Vec<usize>>, AnalysisError> {
    let a = accelerations_eliminated(model)?;
    let mut flow = state_flow(model, &a);
    let dim = 2 * model.coordinates.len() + model.states.len();
    let inputs = model.inputs.clone();
    let mut degrees = Vec::new();
    let mut rows: Vec<Vec<ExprId>> = Vec::new();
    for i in 0..model.outputs.len() {
        let mut e = model.outputs[i].expr;
        let mut found = None;
        for k in 1..=dim.max(1) {
            // Each time derivative of a nonlinear output can multiply its size.
            model.cas.check_budget()?;
            e = flow.ddt(&mut model.cas, e);
            let row: Vec<ExprId> = inputs.iter().map(|u| model.cas.diff(e, *u)).collect();
            if row.iter().any(|d| !model.cas.is_zero(*d)) {
                found = Some(k);
                rows.push(row);
                break;
            }
        }
        degrees.push(found);
    }
    let rank = if rows.is_empty() {
        0
    } else {
        let m = Matrix::from_rows(rows)?;
        model.cas.rank(&m)
    };
    Ok(
        (degrees.iter().all(Option::is_some) && rank == model.outputs.len())
            .then(|| degrees.iter().map(|r| r.unwrap_or(0)).collect()),
    )
}

/// The vector relative degree at the given parameter values alone (cheaper than
/// [`analyze`], which also linearizes): `None` where the decoupling matrix is singular.
pub fn relative_degree(
    model: &Model,
    overrides: &HashMap<Symbol, ExprId>,
) -> Result<Option<Vec<usize>>, AnalysisError> {
    let values = model.parameter_values(overrides);
    let mut m = model.at_values(&values);
    m.cas.reset_work();
    let r = vector_relative_degree(&mut m);
    m.cas.check_budget()?;
    r
}

// ---- index reduction ----------------------------------------------------------------------

/// Every free symbol of `exprs` at a pseudo-random value in [0.3, 1.7], the same for the
/// same `seed`: a generic point (away from 0, where divisions and square roots of
/// coordinates are singular) for rank decisions that hold almost everywhere.
pub(crate) fn sample_point<'a>(
    cas: &Cas,
    exprs: impl IntoIterator<Item = &'a ExprId>,
    seed: u64,
) -> HashMap<Symbol, f64> {
    let mut symbols: Vec<Symbol> = exprs
        .into_iter()
        .flat_map(|e| cas.free_symbols(*e))
        .collect();
    symbols.sort();
    symbols.dedup();
    let mut state = seed;
    let mut env = HashMap::new();
    for s in symbols {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        env.insert(s, 0.3 + 1.4 * ((state >> 11) as f64 / (1u64 << 53) as f64));
    }
    env
}

/// The rank of `j` at a pseudo-random point (all free symbols in [0.3, 1.7], fixed seed), or
/// `None` if it cannot be evaluated there. A rank found this way is a lower bound of the
/// generic rank, and equals it unless the point is special (probability zero).
fn sampled_rank(cas: &Cas, j: &Matrix) -> Option<usize> {
    let env = sample_point(cas, j.entries(), 0x9e37_79b9_7f4a_7c15);
    let rows: Vec<Vec<f64>> = (0..j.rows())
        .map(|r| {
            (0..j.cols())
                .map(|c| cas.eval(j.get(r, c), &env).unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    match numeric_rank(&rows) {
        usize::MAX => None,
        r => Some(r),
    }
}

/// The outcome of the index reduction: the hidden constraints the differentiation
/// uncovers and the final equations, from which the minimal extension
/// ([`crate::extended`]) builds its index-1 form.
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

/// The differentiation index and the number of hidden (state-only) constraints.
fn index_by_reduction(model: &mut Model) -> Result<(usize, usize), AnalysisError> {
    let r = reduction(model)?;
    Ok((r.index, r.hidden.len()))
}

/// Differentiate the geometric and servo-constraints along the flow (accelerations with
/// multipliers, so both inputs and multipliers count as what the constraints must reach)
/// until their Jacobian in (u, λ) has full rank; the combinations free of (u, λ) on the way
/// are the hidden constraints.
pub(crate) fn reduction(model: &mut Model) -> Result<Reduction, AnalysisError> {
    let lambdas = model.multiplier_symbols();
    let a = accelerations_with_multipliers(model, &lambdas)?;
    let mut flow = state_flow(model, &a);
    let mut mu = model.inputs.clone();
    mu.extend(&lambdas);
    let mut rows: Vec<ExprId> = model.constraints.clone();
    for i in 0..model.outputs.len() {
        let r = flow.reference_symbol(&mut model.cas, i, 0);
        let re = model.cas.sym_expr(r);
        rows.push(model.cas.sub(model.outputs[i].expr, re));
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
    let dim = 2 * model.coordinates.len() + model.states.len();
    for step in 0..=dim + rows.len() {
        // Each differentiation can multiply the size of the rows (expression swell).
        model.cas.check_budget()?;
        let j = jacobian(&mut model.cas, &rows, &mu);
        // Full rank at one point is full generic rank (the last step's entries can be large
        // for the symbolic elimination); anything less is settled exactly.
        if sampled_rank(&model.cas, &j) == Some(mu.len()) || model.cas.rank(&j) == mu.len() {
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
            if model.cas.rank(&t) > keep.len() {
                keep.push(r);
            }
        }
        let null = model.cas.null_space(&j.transpose());
        let mut next: Vec<ExprId> = keep.iter().map(|k| rows[*k]).collect();
        for c in 0..null.cols() {
            let mut terms = Vec::new();
            for (r, row) in rows.iter().enumerate() {
                terms.push(model.cas.mul2(null.get(r, c), *row));
            }
            let combo = model.cas.add(&terms);
            let combo = model.cas.simplify(combo);
            if model.cas.is_zero(combo) {
                return Err(AnalysisError::IndexUndetermined(
                    "the servo- and geometric constraints are dependent (e.g. two outputs with the same function, or an output fixed by the geometric constraints)".to_owned(),
                ));
            }
            hidden.push(combo);
            next.push(flow.ddt(&mut model.cas, combo));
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

// ---- equilibrium --------------------------------------------------------------------------

/// The unknowns of the static equilibrium with the outputs at zero, in order.
struct Equilibrium {
    symbols: Vec<Symbol>,
    values: Vec<f64>,
}

/// The equilibrium with the outputs at zero; where there is none (a crane's load cannot hang
/// at the height of its trolley), with the outputs at −1, then at 1. Each from the origin,
/// then from a point off it (constraint gradients often vanish at the origin).
fn equilibrium(
    model: &mut Model,
    lambdas: &[Symbol],
    p: &Matrix,
) -> Result<(Equilibrium, f64), String> {
    let mut first_error = None;
    for target in [0.0, -1.0, 1.0] {
        for offset in [0.0, 0.5] {
            match equilibrium_at(model, lambdas, target, offset) {
                Ok(eq) => {
                    // A singular configuration (a rope of length 0) is no operating point.
                    let env: HashMap<Symbol, f64> = eq
                        .symbols
                        .iter()
                        .copied()
                        .zip(eq.values.iter().copied())
                        .collect();
                    let regular = p
                        .entries()
                        .iter()
                        .all(|e| model.cas.eval(*e, &env).is_ok_and(f64::is_finite));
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
    model: &mut Model,
    lambdas: &[Symbol],
    target: f64,
    offset: f64,
) -> Result<Equilibrium, String> {
    let n = model.coordinates.len();
    let cg = constraint_jacobian(model);
    let mut eqs = Vec::new();
    let zero = model.cas.zero();
    let still: HashMap<Symbol, ExprId> = model
        .velocities
        .iter()
        .map(|v| (*v, zero))
        .chain([(model.time, zero)])
        .collect();
    for i in 0..n {
        let mut terms = vec![model.forces[i]];
        for (c, l) in lambdas.iter().enumerate() {
            let le = model.cas.sym_expr(*l);
            terms.push(model.cas.mul2(cg.get(c, i), le));
        }
        for (k, u) in model.inputs.clone().iter().enumerate() {
            let ue = model.cas.sym_expr(*u);
            terms.push(model.cas.mul2(model.input_matrix.get(i, k), ue));
        }
        let e = model.cas.add(&terms);
        eqs.push(model.cas.substitute(e, &still));
    }
    eqs.extend(model.constraints.clone());
    for f in model.dynamics.clone() {
        eqs.push(model.cas.substitute(f, &still));
    }
    let target_e = servo_cas::number::from_f64(target).map_or(zero, |r| model.cas.number(r));
    for o in model.outputs.clone() {
        eqs.push(model.cas.sub(o.expr, target_e));
    }
    let mut symbols: Vec<Symbol> = model.coordinates.clone();
    symbols.extend(&model.states);
    symbols.extend(lambdas);
    symbols.extend(&model.inputs);
    let jac = jacobian(&mut model.cas, &eqs, &symbols);
    let size = symbols.len();
    let mut x = vec![offset; size];
    let eval = |cas: &Cas, e: ExprId, x: &[f64]| -> Result<f64, String> {
        let env: HashMap<Symbol, f64> = symbols.iter().copied().zip(x.iter().copied()).collect();
        cas.eval(e, &env).map_err(|e| e.to_string())
    };
    for _ in 0..50 {
        let f: Vec<f64> = eqs
            .iter()
            .map(|e| eval(&model.cas, *e, &x))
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
                j[(r, c)] = eval(&model.cas, jac.get(r, c), &x)?;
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

// ---- linearization ------------------------------------------------------------------------

/// Whether the model's equations are linear in y, v, w, u, λ (Jacobians constant), so the
/// linearization does not depend on the operating point and may keep parameters symbolic.
fn is_linear(model: &mut Model) -> bool {
    let mut vars: Vec<Symbol> = model.coordinates.clone();
    vars.extend(&model.velocities);
    vars.extend(&model.states);
    vars.extend(&model.inputs);
    let mut exprs: Vec<ExprId> = model.mass_matrix.entries().to_vec();
    exprs.extend(model.input_matrix.entries());
    let mut linear_parts = model.forces.clone();
    linear_parts.extend(model.constraints.clone());
    linear_parts.extend(model.dynamics.clone());
    linear_parts.extend(model.outputs.iter().map(|o| o.expr));
    for e in linear_parts {
        for v in &vars {
            exprs.push(model.cas.diff(e, *v));
        }
    }
    let vars: HashSet<Symbol> = vars.into_iter().collect();
    exprs.iter().all(|e| !model.cas.depends_on_any(*e, &vars))
}

/// The transfer function (SISO) or the invariant-zero polynomial over the denominator
/// (MIMO) of the linearization at `point` (values of y, w, λ, u; velocities are zero).
fn linear_pencil(
    model: &mut Model,
    lambdas: &[Symbol],
    point: &HashMap<Symbol, ExprId>,
) -> Result<TransferFunction, AnalysisError> {
    let cg = constraint_jacobian(model);
    let cas = &mut model.cas;
    let s = cas.symbol("s");
    let se = cas.sym_expr(s);
    let s2 = cas.powi(se, 2);
    let zero = cas.zero();
    let (n, nw, nc, m) = (
        model.coordinates.len(),
        model.states.len(),
        lambdas.len(),
        model.inputs.len(),
    );
    let mut at = point.clone();
    for v in &model.velocities {
        at.insert(*v, zero);
    }
    at.insert(model.time, zero);
    // Constraint forces and input forces, whose y-derivatives add to the stiffness.
    let mut total = Vec::with_capacity(n);
    for i in 0..n {
        let mut terms = vec![model.forces[i]];
        for (c, l) in lambdas.iter().enumerate() {
            let le = cas.sym_expr(*l);
            terms.push(cas.mul2(cg.get(c, i), le));
        }
        for (k, u) in model.inputs.iter().enumerate() {
            let ue = cas.sym_expr(*u);
            terms.push(cas.mul2(model.input_matrix.get(i, k), ue));
        }
        total.push(cas.add(&terms));
    }
    let size = n + nw + nc;
    let mut r = Matrix::zeros(size + m, size + m, zero);
    let put = |cas: &mut Cas, r: &mut Matrix, i: usize, j: usize, e: ExprId| {
        let e = cas.substitute(e, &at);
        let e = cas.expand(e).unwrap_or(e);
        r.set(i, j, e);
    };
    for (i, &ti) in total.iter().enumerate() {
        for j in 0..n {
            let mij = cas.mul2(model.mass_matrix.get(i, j), s2);
            let dv = cas.diff(ti, model.velocities[j]);
            let dvs = cas.mul2(dv, se);
            let dy = cas.diff(ti, model.coordinates[j]);
            let e = cas.sub(mij, dvs);
            let e = cas.sub(e, dy);
            put(cas, &mut r, i, j, e);
        }
        for (l, w) in model.states.iter().enumerate() {
            let d = cas.diff(ti, *w);
            let nd = cas.neg(d);
            put(cas, &mut r, i, n + l, nd);
        }
        for c in 0..nc {
            let nd = cas.neg(cg.get(c, i));
            put(cas, &mut r, i, n + nw + c, nd);
        }
        for (k, u) in model.inputs.iter().enumerate() {
            let d = cas.diff(ti, *u);
            let nd = cas.neg(d);
            put(cas, &mut r, i, size + k, nd);
        }
    }
    for (l, f) in model.dynamics.iter().enumerate() {
        let row = n + l;
        for j in 0..n {
            let dy = cas.diff(*f, model.coordinates[j]);
            let dv = cas.diff(*f, model.velocities[j]);
            let dvs = cas.mul2(dv, se);
            let e = cas.add2(dy, dvs);
            let ne = cas.neg(e);
            put(cas, &mut r, row, j, ne);
        }
        for (c, w) in model.states.iter().enumerate() {
            let d = cas.diff(*f, *w);
            let mut e = cas.neg(d);
            if c == l {
                e = cas.add2(e, se);
            }
            put(cas, &mut r, row, n + c, e);
        }
        for (k, u) in model.inputs.iter().enumerate() {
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
    for (o, out) in model.outputs.iter().enumerate() {
        for j in 0..n {
            let d = cas.diff(out.expr, model.coordinates[j]);
            put(cas, &mut r, size + o, j, d);
        }
        for (l, w) in model.states.iter().enumerate() {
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
    Ok(TransferFunction {
        numerator: coefficients(cas, num)?,
        denominator: coefficients(cas, den)?,
        s,
    })
}

/// G(s) of a linear SISO model (or the zero polynomial over the pole polynomial of a MIMO
/// one) with `values` substituted and every other parameter symbolic. Errors if the model
/// is not linear (its linearization would depend on the operating point).
pub fn transfer_function(
    model: &Model,
    values: &HashMap<Symbol, ExprId>,
) -> Result<(Model, TransferFunction), AnalysisError> {
    let mut m = model.at_values(values);
    if !is_linear(&mut m) {
        return Err(AnalysisError::IndexUndetermined(
            "the model is nonlinear: its transfer function depends on the operating point (use `analyze`, which linearizes about the equilibrium)".to_owned(),
        ));
    }
    let lambdas = m.multiplier_symbols();
    let tf = linear_pencil(&mut m, &lambdas, &HashMap::new())?;
    Ok((m, tf))
}

/// Above this pencil dimension (coordinates, states, multipliers and inputs) the symbolic
/// G(s) is not formed: it fills pages, and its determinant over symbolic parameters takes
/// seconds at 33 (the 32-mass chain) and minutes at 65.
pub const SYMBOLIC_TRANSFER_FUNCTION_MAX: usize = 24;

/// Fill [`Analysis::transfer_function_symbolic`] for a linear SISO model (G(s) with every
/// parameter symbolic, Eq. 3.13) of pencil dimension up to
/// [`SYMBOLIC_TRANSFER_FUNCTION_MAX`]; left `None` otherwise.
pub fn add_symbolic_transfer_function(analysis: &mut Analysis, model: &Model) {
    let dimension =
        model.coordinates.len() + model.states.len() + model.constraints.len() + model.inputs.len();
    if model.outputs.len() != 1 || dimension > SYMBOLIC_TRANSFER_FUNCTION_MAX {
        return;
    }
    if let Ok((mut m, tf)) = transfer_function(model, &HashMap::new()) {
        analysis.transfer_function_symbolic = Some(tf.display(&mut m.cas));
    }
}

/// The eigenvalues of `m` as (re, im), by a Schur decomposition with an iteration limit:
/// NaN where it does not converge or `m` is not finite. (`complex_eigenvalues` iterates
/// without a limit and never returned on a zero-dynamics matrix found by the random-model
/// generator, tests/random_model_regressions.rs.)
fn eigenvalues(m: DMatrix<f64>) -> Vec<[f64; 2]> {
    let n = m.nrows();
    if m.iter().any(|x| !x.is_finite()) {
        return vec![[f64::NAN, f64::NAN]; n];
    }
    match nalgebra::linalg::Schur::try_new(m, f64::EPSILON, 100 * n.max(1) + 1000) {
        Some(schur) => schur
            .complex_eigenvalues()
            .iter()
            .map(|z| [z.re, z.im])
            .collect(),
        None => vec![[f64::NAN, f64::NAN]; n],
    }
}

/// Roots of `Σ c_k s^k` by the eigenvalues of the companion matrix, sorted.
fn polynomial_roots(coeffs: &[f64]) -> Vec<[f64; 2]> {
    let mut c = coeffs.to_vec();
    while c.last().is_some_and(|x| *x == 0.0) {
        c.pop();
    }
    if c.iter().any(|x| !x.is_finite()) {
        return Vec::new();
    }
    let deg = c.len().saturating_sub(1);
    if deg == 0 {
        return Vec::new();
    }
    let lead = c[deg];
    let mut comp = DMatrix::zeros(deg, deg);
    for i in 1..deg {
        comp[(i, i - 1)] = 1.0;
    }
    for i in 0..deg {
        comp[(i, deg - 1)] = -c[i] / lead;
    }
    let mut roots = eigenvalues(comp);
    roots.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    roots
}

/// A zero counts as in the open left half-plane when Re z < −MARGIN (1 + |z|).
const MARGIN: f64 = 1e-9;

/// The roots whose real part's sign is in doubt, with the error estimate. With δ the
/// residual |p(z)| (at least its rounding level ε Σ|c_k||z|^k) and t_m the Taylor
/// coefficients of p at z, some root of p lies within (C(n, m) δ / |t_m|)^(1/m) of z for
/// every m = 1 … n (t_m / t_0 is an elementary symmetric function of the reciprocal
/// distances h_i, so |t_m / t_0| ≤ C(n, m) / min|h_i|^m); the smallest is the estimate.
/// Companion-matrix roots of a polynomial with clustered roots can be off by far more than
/// the coefficients' rounding suggests, and this sees it.
fn roots_with_uncertain_sign(coeffs: &[f64], roots: &[[f64; 2]]) -> Vec<([f64; 2], f64)> {
    use nalgebra::Complex;
    let n = coeffs.len().saturating_sub(1);
    let eps = 4.0 * f64::EPSILON * coeffs.len() as f64;
    let mut out = Vec::new();
    for r in roots {
        let z = Complex::new(r[0], r[1]);
        let floor = eps
            * coeffs
                .iter()
                .rev()
                .fold(0.0, |acc, c| acc * z.norm() + c.abs());
        // Taylor coefficients at z by repeated synthetic division (highest degree first):
        // pass m leaves t_m in the last live slot.
        let mut t: Vec<Complex<f64>> = coeffs.iter().rev().map(|c| Complex::new(*c, 0.0)).collect();
        let mut delta = floor;
        let mut error = f64::INFINITY;
        for m in 0..coeffs.len() {
            let len = t.len() - m;
            for i in 1..len {
                let prev = t[i - 1];
                t[i] += prev * z;
            }
            let tm = t[len - 1].norm();
            if m == 0 {
                delta = delta.max(tm);
            } else if tm > 0.0 {
                error = error.min((binomial(n, m) * delta / tm).powf(1.0 / m as f64));
            }
        }
        // The verdict compares Re z with −τ (`minimum_phase`), so that is the distance
        // the error must stay under.
        let tau = MARGIN * (1.0 + z.norm());
        // (NaN errors count as uncertain.)
        if error.is_nan() || error >= (r[0] + tau).abs() {
            out.push((*r, error));
        }
    }
    out
}

fn binomial(n: usize, m: usize) -> f64 {
    (0..m).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The zero dynamics' eigenvalues when every output has relative degree 2 at the point
/// `env`: no constraints and no first-order states, outputs z = h(y) as many as inputs,
/// and P = C M⁻¹ B invertible (C = ∂h/∂y, B = ∂f/∂u). Holding z = 0 gives
/// u = P⁻¹ C M⁻¹ (K y + D ẏ) and ÿ = −Π M⁻¹ (K y + D ẏ) with Π = I − M⁻¹ B P⁻¹ C, on
/// y = N η with N an orthonormal basis of ker C: η̈ = −Nᵀ Π M⁻¹ (K N η + D N η̇), where
/// K = −∂f/∂y and D = −∂f/∂ẏ. `None` where this does not apply.
fn zero_dynamics_relative_degree_two(
    model: &mut Model,
    env: &HashMap<Symbol, f64>,
) -> Option<Vec<[f64; 2]>> {
    let (n, m) = (model.coordinates.len(), model.inputs.len());
    if !model.constraints.is_empty()
        || !model.states.is_empty()
        || m == 0
        || model.outputs.len() != m
        || m >= n
    {
        return None;
    }
    let mut env = env.clone();
    for v in &model.velocities {
        env.insert(*v, 0.0);
    }
    env.insert(model.time, 0.0);
    for u in &model.inputs {
        env.entry(*u).or_insert(0.0);
    }
    let cas = &mut model.cas;
    let value = |cas: &mut Cas, e: ExprId| cas.eval(e, &env).ok().filter(|v| v.is_finite());
    let mut total = Vec::with_capacity(n);
    for i in 0..n {
        let mut terms = vec![model.forces[i]];
        for (k, u) in model.inputs.iter().enumerate() {
            let ue = cas.sym_expr(*u);
            terms.push(cas.mul2(model.input_matrix.get(i, k), ue));
        }
        total.push(cas.add(&terms));
    }
    let (mut mass, mut k, mut d) = (
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
    );
    let mut b = DMatrix::zeros(n, m);
    let mut c = DMatrix::zeros(m, n);
    for i in 0..n {
        for j in 0..n {
            mass[(i, j)] = value(cas, model.mass_matrix.get(i, j))?;
            let dy = cas.diff(total[i], model.coordinates[j]);
            k[(i, j)] = -value(cas, dy)?;
            let dv = cas.diff(total[i], model.velocities[j]);
            d[(i, j)] = -value(cas, dv)?;
        }
        for (l, u) in model.inputs.iter().enumerate() {
            let du = cas.diff(total[i], *u);
            b[(i, l)] = value(cas, du)?;
        }
    }
    for (o, out) in model.outputs.iter().enumerate() {
        // Outputs of velocities or inputs are not of this kind.
        let others = model.velocities.iter().chain(&model.inputs);
        for s in others {
            if cas.depends_on(out.expr, *s) {
                return None;
            }
        }
        for j in 0..n {
            let dy = cas.diff(out.expr, model.coordinates[j]);
            c[(o, j)] = value(cas, dy)?;
        }
    }
    let minv = mass.try_inverse()?;
    let p = &c * &minv * &b;
    let svd = p.clone().svd(false, false);
    let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
    if smin.is_nan() || smin <= 1e-10 * smax {
        return None;
    }
    let pinv = p.try_inverse()?;
    let pi = DMatrix::identity(n, n) - &minv * &b * pinv * &c;
    // ker C: the right singular vectors beyond rank m.
    let full = c.clone().svd(false, true);
    let vt = full.v_t?;
    let mut order: Vec<usize> = (0..full.singular_values.len()).collect();
    order.sort_by(|a, b| full.singular_values[*b].total_cmp(&full.singular_values[*a]));
    // Complete the row space of C to an orthonormal basis of R^n; its complement is ker C.
    let mut basis = DMatrix::zeros(n, n);
    for (r, &i) in order.iter().enumerate().take(m) {
        basis.set_column(r, &vt.row(i).transpose());
    }
    let mut filled = m;
    for e in 0..n {
        if filled == n {
            break;
        }
        let mut v = nalgebra::DVector::zeros(n);
        v[e] = 1.0;
        for q in 0..filled {
            let col = basis.column(q).clone_owned();
            let dot = col.dot(&v);
            v -= col * dot;
        }
        let norm = v.norm();
        if norm > 1e-8 {
            basis.set_column(filled, &(v / norm));
            filled += 1;
        }
    }
    let kernel = basis.columns(m, n - m).clone_owned();
    let a = kernel.transpose() * &pi * &minv;
    let (kz, dz) = (&a * &k * &kernel, &a * &d * &kernel);
    let r = n - m;
    let mut z = DMatrix::zeros(2 * r, 2 * r);
    for i in 0..r {
        z[(i, r + i)] = 1.0;
        for j in 0..r {
            z[(r + i, j)] = -kz[(i, j)];
            z[(r + i, r + j)] = -dz[(i, j)];
        }
    }
    let mut roots = eigenvalues(z);
    roots.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    Some(roots)
}

// ---- the analysis -------------------------------------------------------------------------

/// Analyse `model` at its default parameter values, with `overrides` (parameter symbol →
/// constant) replacing some.
///
/// The derivation runs on the CAS work budget ([`servo_cas::DEFAULT_WORK_LIMIT`]): a model
/// whose expressions swell past it gets `AnalysisError::Cas(CasError::TooLarge)` instead of
/// an unbounded derivation.
pub fn analyze(
    model: &Model,
    overrides: &HashMap<Symbol, ExprId>,
) -> Result<Analysis, AnalysisError> {
    let values = model.parameter_values(overrides);
    let mut m = model.at_values(&values);
    m.cas.reset_work();
    let result = analyze_at(model, &values, &mut m);
    // Past the budget the CAS stops early: whatever was derived (or failed) is unusable.
    m.cas.check_budget()?;
    result
}

fn analyze_at(
    model: &Model,
    values: &HashMap<Symbol, ExprId>,
    m: &mut Model,
) -> Result<Analysis, AnalysisError> {
    let parameters = model
        .parameters
        .iter()
        .map(|p| {
            let v = values[&p.symbol];
            let f = m.cas.eval_constant(v).unwrap_or(f64::NAN);
            (p.name.clone(), m.cas.print(v), f)
        })
        .collect();
    let output_functions = m.outputs.iter().map(|o| m.cas.print(o.expr)).collect();
    let mut warnings = Vec::new();

    // P and the realization.
    let p = coupling_matrix(m)?;
    let p_rank = m.cas.rank(&p);
    let outputs = m.outputs.len();
    let realization = if outputs > 0 && p_rank == outputs {
        Realization::Orthogonal
    } else if p_rank == 0 {
        Realization::Tangential
    } else {
        Realization::Mixed
    };

    // Relative degree and index.
    let relative_degree = vector_relative_degree(m)?;
    let (dae_index, hidden) = index_by_reduction(m)?;
    let dim = 2 * m.coordinates.len() + m.states.len();
    let internal_dynamics_dim = dim.saturating_sub(hidden);
    if let Some(r) = &relative_degree {
        let rmax = r.iter().copied().max().unwrap_or(0);
        let expected = if m.constraints.is_empty() {
            rmax + 1
        } else {
            (rmax + 1).max(3)
        };
        if expected != dae_index {
            warnings.push(format!(
                "the index by reduction ({dae_index}) differs from the relative degree's prediction ({expected})"
            ));
        }
    }

    // The equilibrium, P there, the linearization.
    let lambdas = m.multiplier_symbols();
    let mut equilibrium_outputs = 0.0;
    let eq = match equilibrium(m, &lambdas, &p) {
        Ok((eq, target)) => {
            equilibrium_outputs = target;
            if target != 0.0 {
                warnings.push(format!(
                    "there is no equilibrium with the outputs at zero; P_numeric and the zeros are taken at the equilibrium with every output at {target}"
                ));
            }
            eq
        }
        Err(why) => {
            warnings.push(format!(
                "no equilibrium with the outputs at zero was found ({why}); P_numeric and the zeros are taken at the origin"
            ));
            let mut symbols = m.coordinates.clone();
            symbols.extend(&m.states);
            symbols.extend(&lambdas);
            symbols.extend(&m.inputs);
            let values = vec![0.0; symbols.len()];
            Equilibrium { symbols, values }
        }
    };
    let env: HashMap<Symbol, f64> = eq
        .symbols
        .iter()
        .copied()
        .zip(eq.values.iter().copied())
        .collect();
    let p_numeric: Vec<Vec<f64>> = (0..p.rows())
        .map(|i| {
            (0..p.cols())
                .map(|j| m.cas.eval(p.get(i, j), &env).unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let numeric_rank = numeric_rank(&p_numeric);
    if numeric_rank < p_rank {
        warnings.push(format!(
            "P loses rank at the initial equilibrium (rank {numeric_rank} there, {p_rank} generically)"
        ));
    }
    let mut point: HashMap<Symbol, ExprId> = HashMap::new();
    for (s, v) in eq.symbols.iter().zip(&eq.values) {
        let r = servo_cas::number::from_f64(*v).unwrap_or_default();
        point.insert(*s, m.cas.number(r));
    }
    let tf = linear_pencil(m, &lambdas, &point)?;
    let numerator: Vec<f64> = tf
        .numerator
        .iter()
        .map(|c| m.cas.eval_constant(*c).unwrap_or(f64::NAN))
        .collect();
    // With relative degree 2 in every output the zero dynamics is a plain eigenproblem of
    // the linearization; it stays accurate where the roots of a degree-126 polynomial (the
    // 64-mass collocated chain) do not.
    let mut uncertain = Vec::new();
    let zeros = if let Some(z) = zero_dynamics_relative_degree_two(m, &env) {
        z
    } else if numerator.iter().all(|c| *c == 0.0) {
        warnings.push(
            "the linearization's zero polynomial vanishes identically (the linearized outputs are not independent)".to_owned(),
        );
        Vec::new()
    } else {
        let roots = polynomial_roots(&numerator);
        uncertain = roots_with_uncertain_sign(&numerator, &roots);
        roots
    };
    if !uncertain.is_empty() {
        let list: Vec<String> = uncertain
            .iter()
            .map(|(z, e)| format!("{:.3e}{:+.3e}i (±{e:.1e})", z[0], z[1]))
            .collect();
        warnings.push(format!(
            "the zeros are roots of a polynomial of degree {} and the sign of the real part of {} of them is within rounding error ({}); minimum phase is left undecided",
            numerator.len() - 1,
            uncertain.len(),
            list.join(", ")
        ));
    }
    if zeros.len() != internal_dynamics_dim {
        warnings.push(format!(
            "the linearization at the equilibrium has {} finite zeros, but the internal dynamics has dimension {internal_dynamics_dim} (the relative degree changes at the equilibrium)",
            zeros.len()
        ));
    }
    let minimum_phase = if internal_dynamics_dim == 0 || !uncertain.is_empty() {
        None
    } else {
        Some(
            zeros
                .iter()
                .all(|z| z[0] < -MARGIN * (1.0 + z[0].hypot(z[1]))),
        )
    };
    let transfer_function = (outputs == 1).then(|| tf.display(&mut m.cas));
    // The symbolic G(s) is a determinant over every parameter: costly for large models, so
    // it is added on request (`add_symbolic_transfer_function`), not here.
    let transfer_function_symbolic = None;
    let mut equilibrium_named = Vec::new();
    for (s, v) in eq.symbols.iter().zip(&eq.values) {
        equilibrium_named.push((m.cas.symbol_name(*s).to_owned(), *v));
    }
    let p_text = (0..p.rows())
        .map(|i| (0..p.cols()).map(|j| m.cas.print(p.get(i, j))).collect())
        .collect();
    Ok(Analysis {
        model: m.name.clone(),
        coordinates: m.names(&m.coordinates),
        states: m.names(&m.states),
        inputs: m.names(&m.inputs),
        outputs: m.outputs.iter().map(|o| o.name.clone()).collect(),
        multipliers: m.constraints.len(),
        parameters,
        output_functions,
        p: p_text,
        p_numeric,
        p_rank,
        realization,
        relative_degree,
        dae_index,
        internal_dynamics_dim,
        flat: internal_dynamics_dim == 0,
        zero_dynamics_eigenvalues: zeros,
        minimum_phase,
        transfer_function,
        transfer_function_symbolic,
        equilibrium: equilibrium_named,
        equilibrium_outputs,
        warnings,
    })
}

/// Rank by singular values; `usize::MAX` (no comparison) when an entry is not finite.
fn numeric_rank(rows: &[Vec<f64>]) -> usize {
    if rows.is_empty() || rows[0].is_empty() {
        return 0;
    }
    if rows.iter().flatten().any(|v| !v.is_finite()) {
        return usize::MAX;
    }
    let m = DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j]);
    let sv = m.singular_values();
    let max = sv.iter().fold(0.0f64, |a, v| a.max(*v));
    sv.iter()
        .filter(|v| **v > 1e-10 * max.max(1e-300) && **v > 1e-14)
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Coefficients (lowest degree first) of Π (s − r).
    fn poly(roots: &[f64]) -> Vec<f64> {
        let mut c = vec![1.0];
        for r in roots {
            let mut next = vec![0.0; c.len() + 1];
            for (k, a) in c.iter().enumerate() {
                next[k + 1] += a;
                next[k] -= a * r;
            }
            c = next;
        }
        c
    }

    #[test]
    fn well_separated_roots_have_a_certain_sign() {
        let c = poly(&[-1.0, -2.0, 3.0]);
        let roots = polynomial_roots(&c);
        assert!(
            roots_with_uncertain_sign(&c, &roots).is_empty(),
            "{roots:?}"
        );
    }

    #[test]
    fn a_root_within_rounding_of_the_axis_is_uncertain() {
        // (s + 1e-3)^8: rounding moves the octuple root by about (1e-15)^(1/8) ≈ 4e-3, more
        // than its distance from the axis, and some computed roots land in the right
        // half-plane. Each of those must be flagged; a computed root farther left than its
        // error is not (the true root −1e-3 is indeed stable).
        let c = poly(&[-1e-3; 8]);
        let roots = polynomial_roots(&c);
        assert!(roots.iter().any(|r| r[0] > 0.0), "{roots:?}");
        let uncertain = roots_with_uncertain_sign(&c, &roots);
        for r in roots.iter().filter(|r| r[0] > -1e-3) {
            assert!(
                uncertain.iter().any(|(u, _)| u == r),
                "{r:?} in {uncertain:?}"
            );
        }
        for (r, e) in &uncertain {
            assert!(*e > 1e-3 && *e < 1e-2, "{r:?}: {e}");
        }
        // On the axis exactly (s² + 5) the verdict is certain: marginal, not stable.
        let c = [5.0, 0.0, 1.0];
        let roots = polynomial_roots(&c);
        assert!(
            roots_with_uncertain_sign(&c, &roots).is_empty(),
            "{roots:?}"
        );
        // A clustered (Wilkinson-like) set far from the axis stays certain in sign even
        // where the individual roots are inaccurate.
        let cluster: Vec<f64> = (1..=12).map(|k| -(k as f64)).collect();
        let c = poly(&cluster);
        let roots = polynomial_roots(&c);
        assert!(roots.iter().all(|r| r[0] < 0.0));
        assert!(roots_with_uncertain_sign(&c, &roots).is_empty());
    }
}
