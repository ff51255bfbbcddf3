//! Time derivatives along the flow of the first-order system x = (y, v, w): `ẏ = v`,
//! `v̇ = a(x, μ, t)`, `ẇ = f`, with the reference derivatives `z_d^(k)` as symbols whose
//! derivatives are the next ones. The relative degree and the index reduction differentiate
//! along it.

use servo_cas::{Cas, ExprId, Symbol};

use crate::model::Model;

/// `d/dt` along `ẋ = f(x, μ, t)`, with the reference derivatives `z_d^(k)` as symbols.
pub(super) struct Flow {
    /// (variable, its time derivative).
    derivatives: Vec<(Symbol, ExprId)>,
    time: Symbol,
    /// `reference[i][k]` = z_{d,i}^(k).
    pub(super) reference: Vec<Vec<Symbol>>,
    output_names: Vec<String>,
}

impl Flow {
    pub(super) fn reference_symbol(&mut self, cas: &mut Cas, i: usize, k: usize) -> Symbol {
        while self.reference[i].len() <= k {
            let j = self.reference[i].len();
            let s = cas.symbol(&format!("{}_d^({j})", self.output_names[i]));
            self.reference[i].push(s);
        }
        self.reference[i][k]
    }

    /// `de/dt` along the flow, simplified.
    pub(super) fn ddt(&mut self, cas: &mut Cas, e: ExprId) -> ExprId {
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
pub(super) fn state_flow(model: &Model, cas: &mut Cas, accelerations: &[ExprId]) -> Flow {
    let mut derivatives = Vec::new();
    for (y, v) in model.coordinates().iter().zip(model.velocities()) {
        derivatives.push((*y, cas.sym_expr(*v)));
    }
    for (v, a) in model.velocities().iter().zip(accelerations) {
        derivatives.push((*v, *a));
    }
    for (w, f) in model.states().iter().zip(model.dynamics()) {
        derivatives.push((*w, *f));
    }
    Flow {
        derivatives,
        time: model.time(),
        reference: vec![Vec::new(); model.outputs().len()],
        output_names: model.outputs().iter().map(|o| o.name.clone()).collect(),
    }
}
