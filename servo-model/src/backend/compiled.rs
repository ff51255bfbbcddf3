//! A formulation compiled once for every back end: the whole numeric contract between the
//! compiler and everything that runs a model. The generated Rust ([`super::rust`]) renders
//! these programs, the run-time tape ([`super::tape`]) lowers them, and the CLI evaluates the
//! outputs, the recovered variables and the model's constraints (its check of a solution)
//! from them; none of them needs the CAS afterwards.

use std::collections::HashSet;

use servo_cas::{CasError, ExprId, Program, Symbol};
use servo_runtime::{FormulationKind, OwnedDummyDerivatives, OwnedPlan};

use crate::formulation::Formulation;

/// Why a formulation could not be compiled.
#[derive(Debug, Clone, PartialEq)]
pub enum CompileError {
    /// A parameter has no finite value (`1e308*10`).
    Parameter(String),
    /// A program could not be formed (expression swell past the work budget, an undefined
    /// value), in `model / form`.
    Program {
        /// `Model / form`.
        what: String,
        /// What servo-cas reported.
        error: CasError,
    },
}

impl std::fmt::Display for CompileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CompileError::Parameter(name) => write!(f, "parameter `{name}` has no finite value"),
            CompileError::Program { what, error } => write!(f, "{what}: {error}"),
        }
    }
}

impl std::error::Error for CompileError {}

/// Where a model variable's value comes from in a formulation's solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// Unknown `i` of w.
    Unknown(usize),
    /// Known signal `i` of k (the inputs of the forward model).
    Known(usize),
    /// Output `i` of [`Compiled::recovered`].
    Recovered(usize),
}

/// The programs of one formulation, with everything a back end needs to run them.
///
/// Every body reads the same inputs, in this order: the parameters, the invariants, t, the
/// unknowns w, their derivatives ẇ, the known signals k. Subexpressions that read only
/// parameters (`cos α`, `m₁ + m₂`, `m₂ cos α`) are hoisted out of the residual and the
/// Jacobians into [`Compiled::invariants`], evaluated once per parameter set.
#[derive(Debug, Clone, PartialEq)]
pub struct Compiled {
    /// Which form.
    pub kind: FormulationKind,
    /// The model's name.
    pub model: String,
    /// Parameter names, in the model's order.
    pub parameters: Vec<String>,
    /// The values the model is taken at (defaults, or `Model::with_parameters`).
    pub parameter_values: Vec<f64>,
    /// Unknown names (`x1`, `der(x1)`, `lambda1`, `F`, `#dummy1`).
    pub unknowns: Vec<String>,
    /// Known-signal names (`z_d`, `z_d'`, …; the inputs for the forward model).
    pub known: Vec<String>,
    /// Per unknown: differential (its derivative appears in F) or algebraic.
    pub differential: Vec<bool>,
    /// Per unknown: its index as a DAE variable (1 for the states and the algebraic
    /// unknowns F fixes directly, k for an unknown F fixes after k − 1 differentiations),
    /// by Pryce's signature method on the patterns; empty when F is structurally singular.
    pub unknown_indices: Vec<u8>,
    /// Per output, the highest reference derivative in k (empty for the forward model).
    pub reference_orders: Vec<usize>,
    /// The Jacobians do not depend on t, w, ẇ or k.
    pub constant_jacobian: bool,
    /// The invariants: one program over the parameters whose outputs are the invariant
    /// inputs of the bodies, in order.
    pub invariants: Program,
    /// Each invariant's expression over the parameters, printed (for documentation).
    pub invariant_text: Vec<String>,
    /// F(t, w, ẇ, k).
    pub residual: Program,
    /// The entries of ∂F/∂w at `dw_pattern`, then those of ∂F/∂ẇ at `dwdot_pattern`.
    pub jacobian: Program,
    /// Structurally non-zero (row, column) entries of ∂F/∂w.
    pub dw_pattern: Vec<(u16, u16)>,
    /// Structurally non-zero (row, column) entries of ∂F/∂ẇ.
    pub dwdot_pattern: Vec<(u16, u16)>,
    /// The sparse Newton plan, from [`super::sparse::SPARSE_FROM`] unknowns on (not for a
    /// form with dummy derivatives, whose Newton matrix changes with the pick).
    pub plan: Option<OwnedPlan>,
    /// The dummy derivatives the integrator picks at run time (the extended form).
    pub dummy_derivatives: Option<OwnedDummyDerivatives>,
    /// Output names.
    pub output_names: Vec<String>,
    /// The model's outputs z in terms of the inputs of the bodies.
    pub outputs: Program,
    /// The model variables that are not unknowns here (the substituted form's replaced
    /// coordinates and their velocities), in terms of the inputs of the bodies.
    pub recovered: Program,
    /// The model's variables in DESIGN.md's CSV order (coordinates, velocities, first-order
    /// states, inputs, multipliers), by name, with where each value comes from (`None`: not
    /// part of this formulation's solution).
    pub variables: Vec<(String, Option<Source>)>,
    /// The model's constraints, the check of a solution whatever the form eliminated
    /// (DESIGN.md, "Diagnostics users rely on"). Unlike the bodies above it reads the model's
    /// own variables: the parameters, t, then the values of [`Compiled::variables`] as
    /// [`Compiled::eval_variables`] returns them (the substituted form's replaced
    /// coordinates recovered). Its outputs are the model's outputs z(y), one per output (the
    /// servo-constraints are z(y) − z_d(t)), then the geometric constraints c_g(y).
    pub constraints: Program,
    /// ∂c_g/∂y over the inputs of [`Compiled::constraints`], row-major: a row per geometric
    /// constraint, a column per coordinate (the coordinates are the first variables).
    pub constraint_jacobian: Program,
    /// Each geometric constraint, printed (for messages).
    pub geometric_constraint_text: Vec<String>,
}

impl Compiled {
    /// Compile `f` (taking its arena: the invariants' symbols are added to it).
    pub fn new(f: Formulation) -> Result<Compiled, CompileError> {
        let Formulation {
            kind,
            model,
            mut cas,
            parameters,
            parameter_values,
            time,
            unknowns,
            derivatives,
            differential,
            known,
            reference_orders,
            residual,
            dw,
            dwdot,
            constant_jacobian,
            recovered,
            output_names,
            outputs,
            variables,
            dummy_derivatives,
            output_functions,
            geometric_constraints,
            geometric_gradient,
            ..
        } = f;
        // Hoisting and compiling build nodes too: this stage gets a budget of its own.
        cas.reset_work();
        let what = format!("{model} / {}", kind.as_str());
        let fail = |error: CasError| CompileError::Program {
            what: what.clone(),
            error,
        };
        let parameter_names: Vec<String> = parameters
            .iter()
            .map(|p| cas.symbol_name(*p).to_owned())
            .collect();
        if let Some(i) = parameter_values.iter().position(|v| !v.is_finite()) {
            return Err(CompileError::Parameter(parameter_names[i].clone()));
        }
        let dw_pattern = Formulation::pattern(&cas, &dw);
        let dwdot_pattern = Formulation::pattern(&cas, &dwdot);
        let mut bodies: Vec<ExprId> = residual.clone();
        bodies.extend(
            dw_pattern
                .iter()
                .map(|(r, c)| dw.get(*r as usize, *c as usize)),
        );
        bodies.extend(
            dwdot_pattern
                .iter()
                .map(|(r, c)| dwdot.get(*r as usize, *c as usize)),
        );
        let over: HashSet<Symbol> = parameters.iter().copied().collect();
        // `#` cannot start a user's name, so these symbols never clash with the model's.
        let hoisted = cas.hoist_invariants(&bodies, &over, "#invariant");
        let invariant_exprs: Vec<ExprId> = hoisted.invariants.iter().map(|(_, e)| *e).collect();
        let invariants = Program::compile(&mut cas, &parameters, &invariant_exprs).map_err(fail)?;
        let mut inputs = parameters.clone();
        inputs.extend(hoisted.invariants.iter().map(|(s, _)| *s));
        inputs.push(time);
        inputs.extend(&unknowns);
        inputs.extend(&derivatives);
        inputs.extend(&known);
        let n = residual.len();
        let residual = Program::compile(&mut cas, &inputs, &hoisted.exprs[..n]).map_err(fail)?;
        let jacobian = Program::compile(&mut cas, &inputs, &hoisted.exprs[n..]).map_err(fail)?;
        let outputs_program = Program::compile(&mut cas, &inputs, &outputs).map_err(fail)?;
        let recovered_exprs: Vec<ExprId> = recovered.iter().map(|(_, e)| *e).collect();
        let recovered_program =
            Program::compile(&mut cas, &inputs, &recovered_exprs).map_err(fail)?;
        // The constraints read the model's variables, not the bodies' inputs.
        let mut model_inputs = parameters.clone();
        model_inputs.push(time);
        model_inputs.extend(&variables);
        let mut constraint_exprs = output_functions;
        constraint_exprs.extend(&geometric_constraints);
        let constraints =
            Program::compile(&mut cas, &model_inputs, &constraint_exprs).map_err(fail)?;
        let constraint_jacobian =
            Program::compile(&mut cas, &model_inputs, &geometric_gradient).map_err(fail)?;
        let geometric_constraint_text = geometric_constraints
            .iter()
            .map(|e| cas.print(*e))
            .collect();
        let variables = variables
            .iter()
            .map(|v| {
                let source = if let Some(i) = unknowns.iter().position(|u| u == v) {
                    Some(Source::Unknown(i))
                } else if let Some(i) = known.iter().position(|k| k == v) {
                    Some(Source::Known(i))
                } else {
                    recovered
                        .iter()
                        .position(|(s, _)| s == v)
                        .map(Source::Recovered)
                };
                (cas.symbol_name(*v).to_owned(), source)
            })
            .collect();
        cas.check_budget().map_err(fail)?;
        let unknown_indices =
            super::signature::unknown_indices(unknowns.len(), &dw_pattern, &dwdot_pattern)
                .unwrap_or_default();
        let plan = if dummy_derivatives.is_some() {
            None
        } else {
            super::sparse::plan_for(unknowns.len(), &dw_pattern, &dwdot_pattern)
        };
        let names = |v: &[Symbol]| -> Vec<String> {
            v.iter().map(|s| cas.symbol_name(*s).to_owned()).collect()
        };
        Ok(Compiled {
            kind,
            unknowns: names(&unknowns),
            known: names(&known),
            output_names,
            model,
            parameters: parameter_names,
            parameter_values,
            differential,
            unknown_indices,
            reference_orders,
            constant_jacobian,
            invariant_text: invariant_exprs.iter().map(|e| cas.print(*e)).collect(),
            invariants,
            residual,
            jacobian,
            dw_pattern,
            dwdot_pattern,
            plan,
            dummy_derivatives,
            outputs: outputs_program,
            recovered: recovered_program,
            variables,
            constraints,
            constraint_jacobian,
            geometric_constraint_text,
        })
    }

    /// N, the number of unknowns.
    pub fn dimension(&self) -> usize {
        self.unknowns.len()
    }

    /// The number of parameters (the first inputs).
    pub fn parameter_count(&self) -> usize {
        self.invariants.inputs.len()
    }

    /// The number of invariants (the inputs after the parameters).
    pub fn invariant_count(&self) -> usize {
        self.invariants.outputs.len()
    }

    /// The parameter values followed by the invariants at them: the first inputs of every
    /// body, and the parameter slots of the tape.
    pub fn parameter_slots(&self) -> Vec<f64> {
        let mut slots = self.parameter_values.clone();
        slots.extend(self.invariants.eval(&self.parameter_values));
        slots
    }

    /// The inputs of the bodies at `(t, w, ẇ, k)`.
    fn body_inputs(&self, t: f64, w: &[f64], wdot: &[f64], k: &[f64]) -> Vec<f64> {
        let mut inputs = self.parameter_slots();
        inputs.push(t);
        inputs.extend(w);
        inputs.extend(wdot);
        inputs.extend(k);
        inputs
    }

    /// The model's outputs z at a solution point (`wdot` is not read by the outputs).
    pub fn eval_outputs(&self, t: f64, w: &[f64], k: &[f64]) -> Vec<f64> {
        let wdot = vec![0.0; w.len()];
        self.outputs.eval(&self.body_inputs(t, w, &wdot, k))
    }

    /// The number of geometric constraints.
    pub fn geometric_constraint_count(&self) -> usize {
        self.geometric_constraint_text.len()
    }

    /// The inputs of [`Compiled::constraints`]: the parameters, t, the model's variables.
    fn model_inputs(&self, t: f64, variables: &[f64]) -> Vec<f64> {
        let mut inputs = self.parameter_values.clone();
        inputs.push(t);
        inputs.extend(variables);
        inputs
    }

    /// The outputs z(y), then the geometric constraints c_g(y), at the model's `variables`
    /// (as [`Compiled::eval_variables`] returns them) at time `t`.
    pub fn eval_constraints(&self, t: f64, variables: &[f64]) -> Vec<f64> {
        self.constraints.eval(&self.model_inputs(t, variables))
    }

    /// ∂c_g/∂y (row-major, a column per coordinate) at the model's `variables` at `t`.
    pub fn eval_constraint_jacobian(&self, t: f64, variables: &[f64]) -> Vec<f64> {
        if self.constraint_jacobian.outputs.is_empty() {
            return Vec::new();
        }
        self.constraint_jacobian
            .eval(&self.model_inputs(t, variables))
    }

    /// The model's variables ([`Compiled::variables`] order) at a solution point; NaN for
    /// those the formulation does not determine.
    pub fn eval_variables(&self, t: f64, w: &[f64], k: &[f64]) -> Vec<f64> {
        let recovered = if self.recovered.outputs.is_empty() {
            Vec::new()
        } else {
            let wdot = vec![0.0; w.len()];
            self.recovered.eval(&self.body_inputs(t, w, &wdot, k))
        };
        self.variables
            .iter()
            .map(|(_, source)| match source {
                Some(Source::Unknown(i)) => w[*i],
                Some(Source::Known(i)) => k[*i],
                Some(Source::Recovered(i)) => recovered[*i],
                None => f64::NAN,
            })
            .collect()
    }
}
