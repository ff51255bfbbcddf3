//! A formulation compiled once for every back end: the straight-line programs that the
//! generated Rust ([`crate::emit`]) renders and the run-time tape ([`crate::tape`]) lowers.
//! Both read this one value, so they cannot drift apart.

use std::collections::HashSet;

use servo_cas::{ExprId, Program, Symbol};

use crate::emit::EmitError;
use crate::formulation::Formulation;
use crate::model::Model;

/// The programs of one formulation.
///
/// Subexpressions that read only parameters (`cos α`, `m₁ + m₂`, `m₂ cos α`) are hoisted
/// out of the residual and the Jacobians into [`Compiled::invariants`], evaluated once per
/// parameter set; the bodies read their values as inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Compiled {
    /// Inputs of `residual` and `jacobian`, in this order: the parameters, the invariants,
    /// t, the unknowns w, their derivatives ẇ, the known signals k.
    pub inputs: Vec<Symbol>,
    /// The invariants: one program over the parameters (its inputs) whose outputs are the
    /// invariant inputs of the bodies, in order.
    pub invariants: Program,
    /// The expression of each invariant, over the parameters (for documentation).
    pub invariant_exprs: Vec<ExprId>,
    /// F(t, w, ẇ, k).
    pub residual: Program,
    /// The entries of ∂F/∂w at `dw_pattern`, then those of ∂F/∂ẇ at `dwdot_pattern`.
    pub jacobian: Program,
    /// Structurally non-zero (row, column) entries of ∂F/∂w.
    pub dw_pattern: Vec<(u16, u16)>,
    /// Structurally non-zero (row, column) entries of ∂F/∂ẇ.
    pub dwdot_pattern: Vec<(u16, u16)>,
}

impl Compiled {
    /// Compile `f`, a formulation of `model` (adds the invariants' symbols to its CAS).
    pub fn new(model: &mut Model, f: &Formulation) -> Result<Compiled, EmitError> {
        let what = format!("{} / {}", model.name, f.kind.as_str());
        let fail = |e: servo_cas::CasError| EmitError(format!("{what}: {e}"));
        let dw_pattern = Formulation::pattern(&model.cas, &f.dw);
        let dwdot_pattern = Formulation::pattern(&model.cas, &f.dwdot);
        let mut bodies: Vec<ExprId> = f.residual.clone();
        bodies.extend(
            dw_pattern
                .iter()
                .map(|(r, c)| f.dw.get(*r as usize, *c as usize)),
        );
        bodies.extend(
            dwdot_pattern
                .iter()
                .map(|(r, c)| f.dwdot.get(*r as usize, *c as usize)),
        );
        let params: Vec<Symbol> = model.parameters.iter().map(|p| p.symbol).collect();
        let over: HashSet<Symbol> = params.iter().copied().collect();
        // `#` cannot start a user's name, so these symbols never clash with the model's.
        let hoisted = model.cas.hoist_invariants(&bodies, &over, "#invariant");
        let invariant_exprs: Vec<ExprId> = hoisted.invariants.iter().map(|(_, e)| *e).collect();
        let invariants =
            Program::compile(&mut model.cas, &params, &invariant_exprs).map_err(fail)?;
        let mut inputs = params;
        inputs.extend(hoisted.invariants.iter().map(|(s, _)| *s));
        inputs.push(model.time);
        inputs.extend(&f.unknowns);
        inputs.extend(&f.derivatives);
        inputs.extend(&f.known);
        let n = f.residual.len();
        let residual =
            Program::compile(&mut model.cas, &inputs, &hoisted.exprs[..n]).map_err(fail)?;
        let jacobian =
            Program::compile(&mut model.cas, &inputs, &hoisted.exprs[n..]).map_err(fail)?;
        Ok(Compiled {
            inputs,
            invariants,
            invariant_exprs,
            residual,
            jacobian,
            dw_pattern,
            dwdot_pattern,
        })
    }

    /// The number of parameters (the first inputs).
    pub fn parameter_count(&self) -> usize {
        self.invariants.inputs.len()
    }

    /// The number of invariants (the inputs after the parameters).
    pub fn invariant_count(&self) -> usize {
        self.invariants.outputs.len()
    }
}
