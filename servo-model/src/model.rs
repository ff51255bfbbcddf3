//! The model IR: a lowered model, every name resolved to a CAS symbol and every equation
//! built in the CAS, in the form of seed Eqs. 2.8–2.10 plus first-order states:
//!
//! ```text
//! ẏ = v
//! M(y, t) v̇ = q(y, v, w, t) + C_gᵀ(y) λ + B(y) u      (mechanical part)
//! 0 = c_g(y)                                         (geometric constraints)
//! ẇ = f(y, v, w, u, t)                               (first-order states)
//! z = z(y, w)                                        (outputs)
//! ```
//!
//! **Invariants** (established by lowering, relied on by analysis and formulations): `M` is
//! n×n and does not depend on v or u; `q` has n entries and no inputs; `B` is n×m and
//! depends on y only; `f` is affine in u; outputs depend on y and w only; as many outputs as
//! inputs; every expression is defined (no division by a constant zero).

use std::collections::HashMap;

use servo_cas::{Cas, ExprId, Matrix, Symbol};

/// A named constant with its default value, kept exact (`pi/4`, `0.1` = 1/10).
#[derive(Debug, Clone)]
pub struct Parameter {
    /// The name as written.
    pub name: String,
    /// Its symbol in the model's CAS.
    pub symbol: Symbol,
    /// The default value, a constant expression.
    pub default: ExprId,
}

/// A named output `z = expr(y, w)`.
#[derive(Debug, Clone)]
pub struct Output {
    /// The name as written.
    pub name: String,
    /// The output function.
    pub expr: ExprId,
}

/// How the mechanical part was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// `mass_matrix`, `forces`, `input_matrix`.
    Explicit,
    /// Energies and generalized forces, through Lagrange's equations.
    Energy,
    /// No coordinates: first-order states only.
    FirstOrder,
}

/// A lowered model.
#[derive(Debug, Clone)]
pub struct Model {
    /// The model's name.
    pub name: String,
    /// Its `///` doc comment lines.
    pub doc: Vec<String>,
    /// The arena every expression of the model lives in.
    pub cas: Cas,
    /// The time `t`.
    pub time: Symbol,
    /// Parameters in declaration order.
    pub parameters: Vec<Parameter>,
    /// Structural sizes as used (after `--const` overrides), in declaration order.
    pub consts: Vec<(String, i64)>,
    /// How the mechanical part was written.
    pub form: Form,
    /// Coordinates y (indexed ones expanded: `x[1]`, `x[2]`, …).
    pub coordinates: Vec<Symbol>,
    /// Velocities v = ẏ, named `der(x1)`, one per coordinate.
    pub velocities: Vec<Symbol>,
    /// First-order states w.
    pub states: Vec<Symbol>,
    /// Inputs u.
    pub inputs: Vec<Symbol>,
    /// Outputs z, as many as inputs.
    pub outputs: Vec<Output>,
    /// M(y, t), n×n.
    pub mass_matrix: Matrix,
    /// q(y, v, w, t), n entries.
    pub forces: Vec<ExprId>,
    /// B(y), n×m.
    pub input_matrix: Matrix,
    /// c_g(y), one entry per constraint (one multiplier each).
    pub constraints: Vec<ExprId>,
    /// f(y, v, w, u, t), one entry per state: ẇ = f.
    pub dynamics: Vec<ExprId>,
}

impl Model {
    /// The symbol's name (`x[1]`, `der(s1)`, `alpha`).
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

    /// The parameter named `name`.
    pub fn parameter(&self, name: &str) -> Option<&Parameter> {
        self.parameters.iter().find(|p| p.name == name)
    }

    /// Parameter values: the defaults, with `overrides` (symbol → constant) replacing some.
    pub fn parameter_values(&self, overrides: &HashMap<Symbol, ExprId>) -> HashMap<Symbol, ExprId> {
        self.parameters
            .iter()
            .map(|p| {
                (
                    p.symbol,
                    overrides.get(&p.symbol).copied().unwrap_or(p.default),
                )
            })
            .collect()
    }

    /// The multiplier symbols `lambda1`, `lambda2`, … (one per geometric constraint), the
    /// names every formulation, the analysis and the CSV use.
    pub fn multiplier_symbols(&mut self) -> Vec<Symbol> {
        (1..=self.constraints.len())
            .map(|i| self.cas.symbol(&format!("lambda{i}")))
            .collect()
    }

    /// Number of Lagrange multipliers (one per geometric constraint).
    pub fn multipliers(&self) -> usize {
        self.constraints.len()
    }

    /// The same model with every parameter replaced by its value: the form the analysis
    /// works on ("at given parameter values").
    pub fn at_values(&self, values: &HashMap<Symbol, ExprId>) -> Model {
        let mut m = self.clone();
        let cas = &mut m.cas;
        m.mass_matrix = cas.mat_substitute(&self.mass_matrix, values);
        m.input_matrix = cas.mat_substitute(&self.input_matrix, values);
        let sub = |cas: &mut Cas, v: &[ExprId]| -> Vec<ExprId> {
            v.iter().map(|e| cas.substitute(*e, values)).collect()
        };
        m.forces = sub(cas, &self.forces);
        m.constraints = sub(cas, &self.constraints);
        m.dynamics = sub(cas, &self.dynamics);
        for o in &mut m.outputs {
            o.expr = cas.substitute(o.expr, values);
        }
        m
    }
}
