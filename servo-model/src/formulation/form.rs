//! What every formulation is made of: the [`Formulation`] itself, the `Draft` each form
//! builds, the rows the forms share (kinematics, first-order dynamics; the equations of
//! motion are `crate::mechanics::motion_rows`), the reference symbols, and the assembly
//! (derivative symbols, Jacobians, flags).

// Matrix code indexes rows and columns together.
#![allow(clippy::needless_range_loop)]

use std::collections::{HashMap, HashSet};

use servo_cas::{Cas, ExprId, Matrix, Symbol};
use servo_runtime::{FormulationKind, OwnedDummyDerivatives};

use crate::analysis::AnalysisError;
use crate::model::Model;

/// One formulation of a model: residual, unknowns, known signals, Jacobians, and the arena
/// they live in.
#[derive(Debug, Clone)]
pub struct Formulation {
    /// Which form.
    pub kind: FormulationKind,
    /// The model's name.
    pub model: String,
    /// The arena of every expression here (an extension of the model's).
    pub cas: Cas,
    /// The parameters, in the model's order (the extended form has them as values in its
    /// expressions, but its programs still take them as inputs).
    pub parameters: Vec<Symbol>,
    /// The parameters' values as numbers (NaN where a value is not a number).
    pub parameter_values: Vec<f64>,
    /// The time `t`.
    pub time: Symbol,
    /// The unknowns w.
    pub unknowns: Vec<Symbol>,
    /// `dot(w_i)`, one per unknown.
    pub derivatives: Vec<Symbol>,
    /// Whether `dot(w_i)` appears in F.
    pub differential: Vec<bool>,
    /// The known signals k, in order.
    pub known: Vec<Symbol>,
    /// Per output, the highest reference derivative in k (empty for the forward model).
    pub reference_orders: Vec<usize>,
    /// F, one entry per unknown.
    pub residual: Vec<ExprId>,
    /// ∂F/∂w.
    pub dw: Matrix,
    /// ∂F/∂ẇ.
    pub dwdot: Matrix,
    /// The Jacobians do not depend on t, w, ẇ or k.
    pub constant_jacobian: bool,
    /// For the substituted form: which coordinate each output replaced.
    pub replaced: Vec<Symbol>,
    /// Variables of the model that are not unknowns here, as expressions in the unknowns,
    /// the known signals and the parameters (the replaced coordinates and their velocities
    /// of the substituted form), so a solution can be reported in the model's variables.
    pub recovered: Vec<(Symbol, ExprId)>,
    /// The model's output names.
    pub output_names: Vec<String>,
    /// The model's outputs z as expressions in the unknowns, the known signals and the
    /// parameters.
    pub outputs: Vec<ExprId>,
    /// The model's variables in the order of DESIGN.md's CSV: coordinates, velocities,
    /// first-order states, inputs, multipliers.
    pub variables: Vec<Symbol>,
    /// The dummy derivatives the integrator picks at run time (the extended form: its
    /// candidates, hidden-constraint rows and slot unknowns), `None` for the other forms.
    pub dummy_derivatives: Option<OwnedDummyDerivatives>,
    /// The model's outputs z(y) in the model's own variables ([`Formulation::variables`],
    /// the parameters and t), whatever this form eliminated: with z_d they are the
    /// servo-constraints z(y) − z_d(t) a solution is checked against.
    pub output_functions: Vec<ExprId>,
    /// The geometric constraints c_g(y) (Eq. 2.8) in the model's own variables.
    pub geometric_constraints: Vec<ExprId>,
    /// ∂c_g/∂y in the model's own variables, row-major: one row per geometric constraint,
    /// one column per coordinate (the scale of a constraint residual: how much c_g moves
    /// when the coordinates do).
    pub geometric_gradient: Vec<ExprId>,
}

impl Formulation {
    /// N.
    pub fn dimension(&self) -> usize {
        self.unknowns.len()
    }

    /// The name of symbol `s`.
    pub fn name_of(&self, s: Symbol) -> &str {
        self.cas.symbol_name(s)
    }

    /// Names of a list of symbols.
    pub fn names(&self, symbols: &[Symbol]) -> Vec<String> {
        symbols
            .iter()
            .map(|s| self.name_of(*s).to_owned())
            .collect()
    }

    /// (row, column) of the entries of `m` that are not the literal 0.
    pub fn pattern(cas: &Cas, m: &Matrix) -> Vec<(u16, u16)> {
        let mut out = Vec::new();
        for i in 0..m.rows() {
            for j in 0..m.cols() {
                if !cas.is_zero_literal(m.get(i, j)) {
                    out.push((i as u16, j as u16));
                }
            }
        }
        out
    }

    /// The Newton matrix of implicit Euler, `∂F/∂w + (1/Δt) ∂F/∂ẇ`, with the symbol named
    /// `h_inv` standing for 1/Δt.
    pub fn newton_matrix(&mut self, h_inv: &str) -> Matrix {
        let n = self.dimension();
        let cas = &mut self.cas;
        let h = cas.symbol(h_inv);
        let hi = cas.sym_expr(h);
        let mut j = Matrix::zeros(n, n, cas.zero());
        for r in 0..n {
            for c in 0..n {
                let scaled = cas.mul2(hi, self.dwdot.get(r, c));
                let e = cas.add2(self.dw.get(r, c), scaled);
                j.set(r, c, e);
            }
        }
        j
    }

    /// A readable account: unknowns, known signals, residual, and the Newton matrix
    /// `J = ∂F/∂w + (1/dt) ∂F/∂ẇ`, `1/dt` printed as a symbol (the snapshot format).
    pub fn describe(&self) -> String {
        use std::fmt::Write;
        let mut f = self.clone();
        let mut out = String::new();
        let names = |cas: &Cas, v: &[Symbol]| -> String {
            v.iter()
                .map(|s| cas.symbol_name(*s).to_owned())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = writeln!(
            out,
            "{} / {} (N = {})",
            f.model,
            f.kind.as_str(),
            f.dimension()
        );
        let _ = writeln!(out, "unknowns w = [{}]", names(&f.cas, &f.unknowns));
        let diff: Vec<&str> = f
            .differential
            .iter()
            .map(|d| if *d { "d" } else { "a" })
            .collect();
        let _ = writeln!(
            out,
            "differential (d) / algebraic (a) = [{}]",
            diff.join(", ")
        );
        let _ = writeln!(out, "known k = [{}]", names(&f.cas, &f.known));
        let _ = writeln!(out, "constant Jacobian: {}", f.constant_jacobian);
        let _ = writeln!(out, "F:");
        for (i, r) in f.residual.iter().enumerate() {
            let _ = writeln!(out, "  F{} = {}", i + 1, f.cas.print(*r));
        }
        // A name no DSL identifier can take, so it never merges with a parameter `h`.
        let j = f.newton_matrix("1/dt");
        let _ = writeln!(out, "J = dF/dw + (1/dt) dF/d(dot w):");
        let cells: Vec<Vec<String>> = (0..j.rows())
            .map(|r| (0..j.cols()).map(|c| f.cas.print(j.get(r, c))).collect())
            .collect();
        let width = cells
            .iter()
            .flatten()
            .map(|c| c.chars().count())
            .max()
            .unwrap_or(1);
        for row in &cells {
            let padded: Vec<String> = row.iter().map(|c| format!("{c:>width$}")).collect();
            let _ = writeln!(out, "  [ {} ]", padded.join("  "));
        }
        let _ = writeln!(out);
        out
    }
}

/// Why a form does not exist for a model, or could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum FormulationError {
    /// The form does not apply (e.g. projection with geometric constraints).
    NotApplicable(String),
    /// A symbolic step failed.
    Analysis(AnalysisError),
}

impl FormulationError {
    /// Whether the derivation stopped at the CAS work budget.
    pub fn is_too_large(&self) -> bool {
        matches!(self, FormulationError::Analysis(e) if e.is_too_large())
    }
}

impl std::fmt::Display for FormulationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FormulationError::NotApplicable(s) => write!(f, "not applicable: {s}"),
            FormulationError::Analysis(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for FormulationError {}

impl From<AnalysisError> for FormulationError {
    fn from(e: AnalysisError) -> Self {
        FormulationError::Analysis(e)
    }
}

impl From<servo_cas::CasError> for FormulationError {
    fn from(e: servo_cas::CasError) -> Self {
        FormulationError::Analysis(AnalysisError::Cas(e))
    }
}

/// What a form builds before the assembly: its residual over its unknowns and known signals.
pub(super) struct Draft {
    pub(super) unknowns: Vec<Symbol>,
    pub(super) known: Vec<Symbol>,
    pub(super) reference_orders: Vec<usize>,
    pub(super) residual: Vec<ExprId>,
    pub(super) replaced: Vec<Symbol>,
    pub(super) recovered: Vec<(Symbol, ExprId)>,
    /// The dummy derivatives picked at run time (the extended form).
    pub(super) dummy_derivatives: Option<OwnedDummyDerivatives>,
}

/// `dot(name)`: the derivative symbol of an unknown.
pub(super) fn dot(cas: &mut Cas, s: Symbol) -> Symbol {
    let name = format!("dot({})", cas.symbol_name(s));
    cas.symbol(&name)
}

/// `z_d`, `z_d'`, … up to `order` for every output, in the k layout.
pub(super) fn references(
    model: &Model,
    cas: &mut Cas,
    order: usize,
) -> (Vec<Symbol>, Vec<Vec<Symbol>>) {
    let mut flat = Vec::new();
    let mut per = Vec::new();
    for o in model.outputs() {
        let mut v = Vec::new();
        for k in 0..=order {
            let s = cas.symbol(&format!("{}_d{}", o.name, "'".repeat(k)));
            v.push(s);
            flat.push(s);
        }
        per.push(v);
    }
    (flat, per)
}

/// The symbols `dot(v)` of the velocities.
pub(super) fn velocity_dots(model: &Model, cas: &mut Cas) -> Vec<Symbol> {
    model.velocities().iter().map(|v| dot(cas, *v)).collect()
}

/// The kinematics `ẏ − v` (seed Eq. 3.1, Z = I).
pub(super) fn kinematic_rows(model: &Model, cas: &mut Cas) -> Vec<ExprId> {
    let mut rows = Vec::new();
    for (y, v) in model.coordinates().iter().zip(model.velocities()) {
        let yd = dot(cas, *y);
        let yde = cas.sym_expr(yd);
        let ve = cas.sym_expr(*v);
        rows.push(cas.sub(yde, ve));
    }
    rows
}

/// The first-order dynamics `ẇ − f`.
pub(super) fn state_rows(model: &Model, cas: &mut Cas) -> Vec<ExprId> {
    let mut rows = Vec::new();
    for (w, f) in model.states().iter().zip(model.dynamics()) {
        let wd = dot(cas, *w);
        let wde = cas.sym_expr(wd);
        rows.push(cas.sub(wde, *f));
    }
    rows
}

/// The unknowns every form starts from: coordinates, velocities, multipliers, states,
/// inputs (the forward model leaves the inputs out).
pub(super) fn model_unknowns(model: &Model, with_inputs: bool) -> Vec<Symbol> {
    let mut unknowns = model.coordinates().to_vec();
    unknowns.extend(model.velocities());
    unknowns.extend(model.multipliers());
    unknowns.extend(model.states());
    if with_inputs {
        unknowns.extend(model.inputs());
    }
    unknowns
}

/// Assemble a formulation of `model` from `draft` in `cas`: derivatives, differential flags,
/// Jacobians, the constant-Jacobian flag, and the model's outputs and variables.
pub(super) fn assemble(
    model: &Model,
    mut cas: Cas,
    kind: FormulationKind,
    draft: Draft,
) -> Result<Formulation, FormulationError> {
    let Draft {
        unknowns,
        known,
        reference_orders,
        residual,
        replaced,
        recovered,
        dummy_derivatives,
    } = draft;
    if residual.len() != unknowns.len() {
        return Err(FormulationError::NotApplicable(format!(
            "{} equations for {} unknowns",
            residual.len(),
            unknowns.len()
        )));
    }
    let residual: Vec<ExprId> = residual.iter().map(|e| cas.simplify(*e)).collect();
    let derivatives: Vec<Symbol> = unknowns.iter().map(|u| dot(&mut cas, *u)).collect();
    let n = unknowns.len();
    let zero = cas.zero();
    let mut dw = Matrix::zeros(n, n, zero);
    let mut dwdot = Matrix::zeros(n, n, zero);
    for i in 0..n {
        for j in 0..n {
            let a = cas.diff(residual[i], unknowns[j]);
            let a = cas.simplify(a);
            dw.set(i, j, a);
            let b = cas.diff(residual[i], derivatives[j]);
            let b = cas.simplify(b);
            dwdot.set(i, j, b);
        }
    }
    let differential: Vec<bool> = (0..n)
        .map(|j| (0..n).any(|i| !cas.is_zero_literal(dwdot.get(i, j))))
        .collect();
    let mut varying: Vec<Symbol> = unknowns.clone();
    varying.extend(&derivatives);
    varying.extend(&known);
    varying.push(model.time());
    let varying: HashSet<Symbol> = varying.into_iter().collect();
    let constant_jacobian = dw
        .entries()
        .iter()
        .chain(dwdot.entries())
        .all(|e| !cas.depends_on_any(*e, &varying));
    let in_unknowns: HashMap<Symbol, ExprId> = recovered.iter().copied().collect();
    let outputs = model
        .outputs()
        .iter()
        .map(|o| cas.substitute(o.expr, &in_unknowns))
        .collect();
    let mut variables = model.coordinates().to_vec();
    variables.extend(model.velocities());
    variables.extend(model.states());
    variables.extend(model.inputs());
    variables.extend(model.multipliers());
    let output_functions = model.outputs().iter().map(|o| o.expr).collect();
    let geometric_constraints = model.constraints().to_vec();
    let mut geometric_gradient = Vec::new();
    for c in model.constraints() {
        for y in model.coordinates() {
            let d = cas.diff(*c, *y);
            geometric_gradient.push(cas.simplify(d));
        }
    }
    cas.check_budget()?;
    Ok(Formulation {
        kind,
        model: model.name().to_owned(),
        parameters: model.parameters().iter().map(|p| p.symbol).collect(),
        parameter_values: model.parameter_numbers(),
        output_names: model.output_names(),
        time: model.time(),
        cas,
        unknowns,
        derivatives,
        differential,
        known,
        reference_orders,
        residual,
        dw,
        dwdot,
        constant_jacobian,
        replaced,
        recovered,
        outputs,
        variables,
        dummy_derivatives,
        output_functions,
        geometric_constraints,
        geometric_gradient,
    })
}
