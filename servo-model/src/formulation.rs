//! Inverse-model formulations: the servo-constraint DAE written as `F(t, w, ẇ, k) = 0`, in
//! the forms of seed Sect. 3.2, with symbolic Jacobians.
//!
//! Conventions shared by every form (the generated code and the snapshots follow them):
//! - unknowns w in the order coordinates y, velocities v, multipliers λ, first-order states,
//!   inputs u (each group in declaration order, removed entries skipped);
//! - the derivative of unknown `name` is the symbol `dot(name)`; `der(x)` is the velocity
//!   of coordinate `x`, itself an unknown;
//! - equations in the order kinematics `ẏ − v`, equations of motion
//!   `M v̇ − q − C_gᵀλ − B u` (M-scaled rows, as seed Eq. 4.77, not the M⁻¹-scaled rows of
//!   Eq. 4.76), first-order dynamics `ẇ − f`, geometric constraints `c_g`, then the
//!   servo-constraints `z − z_d`;
//! - the known signals k: per output, `z_d^(0) … z_d^(d)` (symbols `z_d`, `z_d'`, `z_d''`),
//!   or the inputs u for the forward model.

// Matrix code indexes rows and columns together.
#![allow(clippy::needless_range_loop)]

use std::collections::{HashMap, HashSet};

use servo_cas::{Cas, ExprId, Matrix, Symbol};

use crate::analysis::{AnalysisError, constraint_jacobian, output_jacobian};
use crate::model::Model;

/// Which form of the inverse model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Kind {
    /// Eqs. 3.1–3.4.
    Original,
    /// Eqs. 3.16–3.19.
    Projected,
    /// Sect. 3.2.3, generalized by the coordinate change of Sect. 3.2.2.
    Substituted,
    /// Index 1 by minimal extension (Kunkel–Mehrmann; Altmann & Heiland for
    /// servo-constraints): the hidden constraints added, with dummy unknowns for as many
    /// derivatives ([`crate::extended`]).
    Extended,
    /// The model with the inputs given.
    Forward,
}

impl Kind {
    /// The CLI spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Original => "original",
            Kind::Projected => "projected",
            Kind::Substituted => "substituted",
            Kind::Extended => "extended",
            Kind::Forward => "forward",
        }
    }

    /// Every form, in a fixed order.
    pub const ALL: [Kind; 5] = [
        Kind::Original,
        Kind::Projected,
        Kind::Substituted,
        Kind::Extended,
        Kind::Forward,
    ];
}

/// One formulation of a model: residual, unknowns, known signals, Jacobians.
#[derive(Debug, Clone)]
pub struct Formulation {
    /// Which form.
    pub kind: Kind,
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
}

impl Formulation {
    /// N.
    pub fn dimension(&self) -> usize {
        self.unknowns.len()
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

    /// The Newton matrix of implicit Euler, `∂F/∂w + (1/Δt) ∂F/∂ẇ`, with `h_inv` the symbol
    /// standing for 1/Δt.
    pub fn newton_matrix(&self, cas: &mut Cas, h_inv: Symbol) -> Matrix {
        let n = self.dimension();
        let hi = cas.sym_expr(h_inv);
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
}

/// Why a form does not exist for a model, or could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum FormulationError {
    /// The form does not apply (e.g. projection with geometric constraints).
    NotApplicable(String),
    /// A symbolic step failed.
    Analysis(AnalysisError),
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

/// Build `kind` for `model` (parameters stay symbolic).
///
/// The derivation runs on the CAS work budget ([`servo_cas::DEFAULT_WORK_LIMIT`], reset
/// here): past it the result is `Err(… CasError::TooLarge …)`, not an unbounded derivation.
pub fn formulate(model: &mut Model, kind: Kind) -> Result<Formulation, FormulationError> {
    model.cas.reset_work();
    let result = match kind {
        Kind::Original => original(model),
        Kind::Projected => projected(model),
        Kind::Substituted => substituted(model),
        Kind::Extended => crate::extended::extended(model),
        Kind::Forward => forward(model),
    };
    // Past the budget the CAS stops early: whatever was derived (or failed) is unusable.
    model.cas.check_budget()?;
    result
}

/// Every form that applies to `model`, in [`Kind::ALL`] order, with the reasons for the
/// ones that do not.
pub fn available(model: &mut Model) -> (Vec<Formulation>, Vec<(Kind, FormulationError)>) {
    let mut ok = Vec::new();
    let mut not = Vec::new();
    for k in Kind::ALL {
        match formulate(model, k) {
            Ok(f) => ok.push(f),
            Err(e) => not.push((k, e)),
        }
    }
    (ok, not)
}

pub(crate) fn dot(cas: &mut Cas, s: Symbol) -> Symbol {
    let name = format!("dot({})", cas.symbol_name(s));
    cas.symbol(&name)
}

/// `z_d`, `z_d'`, … up to `order` for every output, in the k layout.
fn references(model: &mut Model, order: usize) -> (Vec<Symbol>, Vec<Vec<Symbol>>) {
    let mut flat = Vec::new();
    let mut per = Vec::new();
    for o in model.outputs.clone() {
        let mut v = Vec::new();
        for k in 0..=order {
            let s = model.cas.symbol(&format!("{}_d{}", o.name, "'".repeat(k)));
            v.push(s);
            flat.push(s);
        }
        per.push(v);
    }
    (flat, per)
}

/// Equations of motion rows `M v̇ − q − C_gᵀλ − B u`, with `v̇` the `dot(v)` symbols.
pub(crate) fn motion_rows(model: &mut Model, lambdas: &[Symbol]) -> Vec<ExprId> {
    let n = model.coordinates.len();
    let cg = constraint_jacobian(model);
    let vdots: Vec<Symbol> = model
        .velocities
        .clone()
        .iter()
        .map(|v| dot(&mut model.cas, *v))
        .collect();
    let cas = &mut model.cas;
    let mut rows = Vec::with_capacity(n);
    for i in 0..n {
        let mut terms = Vec::new();
        for (j, vd) in vdots.iter().enumerate() {
            let a = cas.sym_expr(*vd);
            terms.push(cas.mul2(model.mass_matrix.get(i, j), a));
        }
        terms.push(cas.neg(model.forces[i]));
        for (c, l) in lambdas.iter().enumerate() {
            let le = cas.sym_expr(*l);
            let t = cas.mul2(cg.get(c, i), le);
            terms.push(cas.neg(t));
        }
        for (k, u) in model.inputs.iter().enumerate() {
            let ue = cas.sym_expr(*u);
            let t = cas.mul2(model.input_matrix.get(i, k), ue);
            terms.push(cas.neg(t));
        }
        rows.push(cas.add(&terms));
    }
    rows
}

pub(crate) fn kinematic_rows(model: &mut Model) -> Vec<ExprId> {
    let mut rows = Vec::new();
    for (y, v) in model
        .coordinates
        .clone()
        .iter()
        .zip(model.velocities.clone())
    {
        let yd = dot(&mut model.cas, *y);
        let yde = model.cas.sym_expr(yd);
        let ve = model.cas.sym_expr(v);
        rows.push(model.cas.sub(yde, ve));
    }
    rows
}

pub(crate) fn state_rows(model: &mut Model) -> Vec<ExprId> {
    let mut rows = Vec::new();
    for (w, f) in model.states.clone().iter().zip(model.dynamics.clone()) {
        let wd = dot(&mut model.cas, *w);
        let wde = model.cas.sym_expr(wd);
        rows.push(model.cas.sub(wde, f));
    }
    rows
}

/// Assemble a formulation: derivatives, differential flags, Jacobians.
pub(crate) fn assemble(
    model: &mut Model,
    kind: Kind,
    unknowns: Vec<Symbol>,
    known: Vec<Symbol>,
    reference_orders: Vec<usize>,
    residual: Vec<ExprId>,
    replaced: Vec<Symbol>,
) -> Result<Formulation, FormulationError> {
    let cas = &mut model.cas;
    if residual.len() != unknowns.len() {
        return Err(FormulationError::NotApplicable(format!(
            "{} equations for {} unknowns",
            residual.len(),
            unknowns.len()
        )));
    }
    let residual: Vec<ExprId> = residual.iter().map(|e| cas.simplify(*e)).collect();
    let derivatives: Vec<Symbol> = unknowns.iter().map(|u| dot(cas, *u)).collect();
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
    varying.push(model.time);
    let varying: HashSet<Symbol> = varying.into_iter().collect();
    let constant_jacobian = dw
        .entries()
        .iter()
        .chain(dwdot.entries())
        .all(|e| !cas.depends_on_any(*e, &varying));
    Ok(Formulation {
        kind,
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
        recovered: Vec::new(),
    })
}

/// Eqs. 3.1–3.4 (with multipliers for geometric constraints).
fn original(model: &mut Model) -> Result<Formulation, FormulationError> {
    if model.outputs.is_empty() {
        return Err(FormulationError::NotApplicable(
            "the model has no outputs (no servo-constraints)".into(),
        ));
    }
    let lambdas = model.multiplier_symbols();
    let (known, per) = references(model, 0);
    let mut residual = kinematic_rows(model);
    residual.extend(motion_rows(model, &lambdas));
    residual.extend(state_rows(model));
    residual.extend(model.constraints.clone());
    for (o, r) in model.outputs.clone().iter().zip(&per) {
        let re = model.cas.sym_expr(r[0]);
        residual.push(model.cas.sub(o.expr, re));
    }
    let mut unknowns = model.coordinates.clone();
    unknowns.extend(&model.velocities);
    unknowns.extend(&lambdas);
    unknowns.extend(&model.states);
    unknowns.extend(&model.inputs);
    let orders = vec![0; model.outputs.len()];
    assemble(
        model,
        Kind::Original,
        unknowns,
        known,
        orders,
        residual,
        Vec::new(),
    )
}

/// Eqs. 3.16–3.19: `ẏ = v`, `Gᵀ(M v̇ − q − B u) = 0`, `H M⁻¹(q + B u) + Ḣ v − z̈_d = 0`,
/// `z − z_d = 0`, with `H G = 0` (Eq. 3.14).
fn projected(model: &mut Model) -> Result<Formulation, FormulationError> {
    if model.outputs.is_empty() {
        return Err(FormulationError::NotApplicable(
            "the model has no outputs".into(),
        ));
    }
    if !model.constraints.is_empty() {
        return Err(FormulationError::NotApplicable(
            "the projection of Eqs. 3.16–3.19 is for models in minimal coordinates (no geometric constraints)".into(),
        ));
    }
    if !model.states.is_empty() {
        return Err(FormulationError::NotApplicable(
            "the projection of Eqs. 3.16–3.19 is for mechanical models (no first-order states)"
                .into(),
        ));
    }
    let (m, n) = (model.outputs.len(), model.coordinates.len());
    let (known, per) = references(model, 2);
    let h = output_jacobian(model);
    let g = model.cas.null_space(&h);
    if g.cols() != n - m {
        return Err(FormulationError::NotApplicable(
            "the output Jacobian H does not have full rank".into(),
        ));
    }
    let motion = motion_rows(model, &[]);
    let mut residual = kinematic_rows(model);
    for c in 0..g.cols() {
        let terms: Vec<ExprId> = (0..n)
            .map(|i| model.cas.mul2(g.get(i, c), motion[i]))
            .collect();
        residual.push(model.cas.add(&terms));
    }
    // X = M⁻¹ [q | B] by a solve.
    let mut rhs = Matrix::zeros(n, 1 + m, model.cas.zero());
    for i in 0..n {
        rhs.set(i, 0, model.forces[i]);
        for k in 0..m {
            rhs.set(i, 1 + k, model.input_matrix.get(i, k));
        }
    }
    let x = model
        .cas
        .solve(&model.mass_matrix, &rhs)
        .map_err(|_| AnalysisError::SingularMassMatrix("M(y) is not invertible".into()))?;
    for o in 0..m {
        let cas = &mut model.cas;
        let mut terms = Vec::new();
        // H M⁻¹ (q + B u)
        for i in 0..n {
            terms.push(cas.mul2(h.get(o, i), x.get(i, 0)));
            for (k, u) in model.inputs.iter().enumerate() {
                let ue = cas.sym_expr(*u);
                let t = cas.mul2(x.get(i, 1 + k), ue);
                terms.push(cas.mul2(h.get(o, i), t));
            }
        }
        // Ḣ v = Σ_j ∂(H v)/∂y_j v_j
        let mut hv = Vec::new();
        for i in 0..n {
            let vi = cas.sym_expr(model.velocities[i]);
            hv.push(cas.mul2(h.get(o, i), vi));
        }
        let hv = cas.add(&hv);
        for j in 0..n {
            let d = cas.diff(hv, model.coordinates[j]);
            let vj = cas.sym_expr(model.velocities[j]);
            terms.push(cas.mul2(d, vj));
        }
        let zdd = cas.sym_expr(per[o][2]);
        terms.push(cas.neg(zdd));
        residual.push(cas.add(&terms));
    }
    for (o, r) in model.outputs.clone().iter().zip(&per) {
        let re = model.cas.sym_expr(r[0]);
        residual.push(model.cas.sub(o.expr, re));
    }
    let mut unknowns = model.coordinates.clone();
    unknowns.extend(&model.velocities);
    unknowns.extend(&model.inputs);
    assemble(
        model,
        Kind::Projected,
        unknowns,
        known,
        vec![2; m],
        residual,
        Vec::new(),
    )
}

/// Sect. 3.2.3, generalized: each output is solved for one coordinate it is affine in
/// (`z = a(y') y_k + b(y')`, the coordinate change of Sect. 3.2.2 when y_k is actuated), and
/// `y_k`, `v_k`, `v̇_k` are replaced by their expressions in the reference and the remaining
/// coordinates; the servo-constraints are then satisfied identically and dropped.
fn substituted(model: &mut Model) -> Result<Formulation, FormulationError> {
    if model.outputs.is_empty() {
        return Err(FormulationError::NotApplicable(
            "the model has no outputs".into(),
        ));
    }
    if model.outputs.iter().any(|o| {
        model
            .states
            .iter()
            .any(|w| model.cas.depends_on(o.expr, *w))
    }) {
        return Err(FormulationError::NotApplicable(
            "an output depends on a first-order state, not on the coordinates alone".into(),
        ));
    }
    let chosen = choose_replaced(model)?;
    let (known, per) = references(model, 2);
    let n = model.coordinates.len();
    let rest: Vec<usize> = (0..n).filter(|j| !chosen.contains(j)).collect();
    let mut map: HashMap<Symbol, ExprId> = HashMap::new();
    let mut vdot_map: HashMap<Symbol, ExprId> = HashMap::new();
    for (o, &k) in chosen.iter().enumerate() {
        let cas = &mut model.cas;
        let yk = model.coordinates[k];
        let z = model.outputs[o].expr;
        let a = cas.diff(z, yk);
        let zero = cas.zero();
        let b = cas.substitute(z, &HashMap::from([(yk, zero)]));
        let zd = cas.sym_expr(per[o][0]);
        let num = cas.sub(zd, b);
        let phi = cas.div(num, a);
        let phi = cas.simplify(phi);
        // v_k = dφ/dt, v̇_k = d²φ/dt² (the remaining v̇ as dot symbols).
        let mut vterms = Vec::new();
        for &j in &rest {
            let d = cas.diff(phi, model.coordinates[j]);
            let vj = cas.sym_expr(model.velocities[j]);
            vterms.push(cas.mul2(d, vj));
        }
        let d0 = cas.diff(phi, per[o][0]);
        let z1 = cas.sym_expr(per[o][1]);
        vterms.push(cas.mul2(d0, z1));
        let vphi = cas.add(&vterms);
        let vphi = cas.simplify(vphi);
        let mut aterms = Vec::new();
        for &j in &rest {
            let dy = cas.diff(vphi, model.coordinates[j]);
            let vj = cas.sym_expr(model.velocities[j]);
            aterms.push(cas.mul2(dy, vj));
            let dv = cas.diff(vphi, model.velocities[j]);
            let vd = dot(cas, model.velocities[j]);
            let vde = cas.sym_expr(vd);
            aterms.push(cas.mul2(dv, vde));
        }
        for step in 0..2 {
            let d = cas.diff(vphi, per[o][step]);
            let next = cas.sym_expr(per[o][step + 1]);
            aterms.push(cas.mul2(d, next));
        }
        let aphi = cas.add(&aterms);
        let aphi = cas.simplify(aphi);
        map.insert(yk, phi);
        map.insert(model.velocities[k], vphi);
        let vkdot = dot(cas, model.velocities[k]);
        vdot_map.insert(vkdot, aphi);
    }
    let lambdas = model.multiplier_symbols();
    let kin = kinematic_rows(model);
    let mut residual: Vec<ExprId> = rest.iter().map(|&j| kin[j]).collect();
    let mut full = motion_rows(model, &lambdas);
    full.extend(state_rows(model));
    full.extend(model.constraints.clone());
    let mut all = map.clone();
    all.extend(vdot_map);
    for e in full {
        let s = model.cas.substitute(e, &all);
        residual.push(s);
    }
    let mut unknowns: Vec<Symbol> = rest.iter().map(|&j| model.coordinates[j]).collect();
    unknowns.extend(rest.iter().map(|&j| model.velocities[j]));
    unknowns.extend(&lambdas);
    unknowns.extend(&model.states);
    unknowns.extend(&model.inputs);
    let replaced = chosen.iter().map(|&k| model.coordinates[k]).collect();
    let mut recovered: Vec<(Symbol, ExprId)> = Vec::new();
    for &k in &chosen {
        let (y, v) = (model.coordinates[k], model.velocities[k]);
        recovered.push((y, map[&y]));
        recovered.push((v, map[&v]));
    }
    let m = model.outputs.len();
    let mut f = assemble(
        model,
        Kind::Substituted,
        unknowns,
        known,
        vec![2; m],
        residual,
        replaced,
    )?;
    f.recovered = recovered;
    Ok(f)
}

/// For each output, a coordinate it is affine in, that no other output reaches, with a
/// coefficient free of the other chosen coordinates. Actuated coordinates first (the
/// coordinate change of Sect. 3.2.2 replaces y_a by z).
fn choose_replaced(model: &mut Model) -> Result<Vec<usize>, FormulationError> {
    let n = model.coordinates.len();
    let actuated: Vec<bool> = (0..n)
        .map(|i| {
            (0..model.inputs.len())
                .any(|k| !model.cas.is_zero_literal(model.input_matrix.get(i, k)))
        })
        .collect();
    let mut order: Vec<usize> = (0..n).filter(|i| actuated[*i]).collect();
    order.extend((0..n).filter(|i| !actuated[*i]));
    let mut chosen: Vec<usize> = Vec::new();
    for (o, out) in model.outputs.clone().iter().enumerate() {
        let pick = order.iter().copied().find(|&k| {
            if chosen.contains(&k) {
                return false;
            }
            let yk = model.coordinates[k];
            let cas = &mut model.cas;
            if !cas.depends_on(out.expr, yk) {
                return false;
            }
            let a = cas.diff(out.expr, yk);
            let a2 = cas.diff(a, yk);
            if !cas.is_zero(a2) {
                return false;
            }
            let others_reach = model
                .outputs
                .iter()
                .enumerate()
                .any(|(p, q)| p != o && cas.depends_on(q.expr, yk));
            let coefficient_free = chosen
                .iter()
                .all(|&c| !cas.depends_on(a, model.coordinates[c]));
            !others_reach && coefficient_free && !cas.is_zero(a)
        });
        match pick {
            Some(k) => chosen.push(k),
            None => {
                return Err(FormulationError::NotApplicable(format!(
                    "output `{}` is not affine in a coordinate of its own, so it cannot replace one",
                    out.name
                )));
            }
        }
    }
    Ok(chosen)
}

/// The model with the inputs known: `ẏ − v`, `M v̇ − q − C_gᵀλ − B u`, `ẇ − f`, `c_g`.
fn forward(model: &mut Model) -> Result<Formulation, FormulationError> {
    let lambdas = model.multiplier_symbols();
    let mut residual = kinematic_rows(model);
    residual.extend(motion_rows(model, &lambdas));
    residual.extend(state_rows(model));
    residual.extend(model.constraints.clone());
    let mut unknowns = model.coordinates.clone();
    unknowns.extend(&model.velocities);
    unknowns.extend(&lambdas);
    unknowns.extend(&model.states);
    let known = model.inputs.clone();
    assemble(
        model,
        Kind::Forward,
        unknowns,
        known,
        Vec::new(),
        residual,
        Vec::new(),
    )
}

/// A readable account of a formulation: unknowns, known signals, residual, and the Newton
/// matrix `J = ∂F/∂w + (1/dt) ∂F/∂ẇ`, `1/dt` printed as a symbol (the snapshot format).
pub fn describe(model: &mut Model, f: &Formulation) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let cas = &mut model.cas;
    let names = |cas: &Cas, v: &[Symbol]| -> String {
        v.iter()
            .map(|s| cas.symbol_name(*s).to_owned())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let _ = writeln!(
        out,
        "{} / {} (N = {})",
        model.name,
        f.kind.as_str(),
        f.dimension()
    );
    let _ = writeln!(out, "unknowns w = [{}]", names(cas, &f.unknowns));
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
    let _ = writeln!(out, "known k = [{}]", names(cas, &f.known));
    let _ = writeln!(out, "constant Jacobian: {}", f.constant_jacobian);
    let _ = writeln!(out, "F:");
    for (i, r) in f.residual.iter().enumerate() {
        let _ = writeln!(out, "  F{} = {}", i + 1, cas.print(*r));
    }
    // A name no DSL identifier can take, so it never merges with a parameter `h`.
    let h = cas.symbol("1/dt");
    let j = f.newton_matrix(cas, h);
    let _ = writeln!(out, "J = dF/dw + (1/dt) dF/d(dot w):");
    let cells: Vec<Vec<String>> = (0..j.rows())
        .map(|r| (0..j.cols()).map(|c| cas.print(j.get(r, c))).collect())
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
