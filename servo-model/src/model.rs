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
//! **Invariants** (established by the front end, relied on by every later stage): `M` is
//! n×n and does not depend on v or u; `q` has n entries and no inputs; `B` is n×m and
//! depends on y only; `f` is affine in u; outputs depend on y and w only; as many outputs as
//! inputs; every expression is defined (no division by a constant zero, nor by a divisor that
//! is zero at the parameter values, nor a call of `ln`, `sqrt` or `tan` outside its domain
//! there); every parameter has a finite value.
//!
//! A `Model` is never mutated once built: its fields are private, and a stage that needs to
//! derive new expressions works on its own copy of the arena ([`Model::cas`] cloned). Other
//! parameter values, another name or another work budget give a *new* model
//! ([`Model::with_parameters`], [`Model::renamed`], [`Model::with_work_limit`]).

use std::collections::HashMap;

use servo_cas::{Cas, ExprId, Matrix, Symbol};

/// A named constant with its value, kept exact (`pi/4`, `0.1` = 1/10).
#[derive(Debug, Clone)]
pub struct Parameter {
    /// The name as written.
    pub name: String,
    /// Its symbol in the model's CAS.
    pub symbol: Symbol,
    /// The value the model is taken at: the declared default unless
    /// [`Model::with_parameters`] set another; a constant expression.
    pub value: ExprId,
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

/// A lowered, valid model (see the module documentation for what "valid" guarantees).
#[derive(Debug, Clone)]
pub struct Model {
    name: String,
    doc: Vec<String>,
    cas: Cas,
    time: Symbol,
    parameters: Vec<Parameter>,
    consts: Vec<(String, i64)>,
    form: Form,
    coordinates: Vec<Symbol>,
    velocities: Vec<Symbol>,
    states: Vec<Symbol>,
    inputs: Vec<Symbol>,
    multipliers: Vec<Symbol>,
    outputs: Vec<Output>,
    mass_matrix: Matrix,
    forces: Vec<ExprId>,
    input_matrix: Matrix,
    constraints: Vec<ExprId>,
    dynamics: Vec<ExprId>,
    /// The divisors written in the model that involve parameters: none is zero at the
    /// parameter values.
    divisors: Vec<ExprId>,
    /// The calls of `ln`, `sqrt` and `tan` written in the model whose arguments involve
    /// parameters: none is outside its function's domain at the parameter values.
    restricted_calls: Vec<RestrictedCall>,
}

/// A call of a function that is not defined for every real argument (`ln`, `sqrt`, `tan`),
/// as written in the model.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct RestrictedCall {
    /// The call as built (`ln(a - 1)`, in the CAS's canonical form).
    pub(crate) call: ExprId,
    /// The argument as written (`a - 1`).
    pub(crate) argument: ExprId,
    /// The function's DSL name.
    pub(crate) function: &'static str,
    /// Its domain, as the message says it ("takes positive arguments only").
    pub(crate) domain: &'static str,
}

impl RestrictedCall {
    /// Where the call has no real value at the values of `parameters` (its argument is
    /// outside the domain: `ln(a - 1)` at `a = 1`), the message, `whose` naming the argument
    /// ("the argument", "the model's argument"), and the parameters it involves. A call that
    /// still reads variables there is outside only where it is undefined whatever they are
    /// (`ln(a*x)` at `a = 0`).
    pub(crate) fn outside_domain(
        &self,
        cas: &mut Cas,
        parameters: &[Parameter],
        whose: &str,
    ) -> Option<(String, Vec<String>)> {
        let free = cas.free_symbols(self.argument);
        let involved: Vec<&Parameter> = parameters
            .iter()
            .filter(|p| free.contains(&p.symbol))
            .collect();
        let values: HashMap<Symbol, ExprId> =
            involved.iter().map(|p| (p.symbol, p.value)).collect();
        let at = cas.substitute(self.call, &values);
        let real = !cas.is_undefined(at)
            && (!cas.free_symbols(at).is_empty()
                || cas.eval_constant(at).is_some_and(f64::is_finite));
        if real {
            return None;
        }
        let written = cas.print(self.argument);
        let argument = cas.substitute(self.argument, &values);
        let printed = cas.print(argument);
        let approximate = cas
            .eval_constant(argument)
            .filter(|v| v.is_finite() && cas.as_number(argument).is_none())
            .map(approximately);
        let is = match approximate {
            Some(v) if printed == written => format!(" is about {v}"),
            Some(v) => format!(" is {printed} (about {v})"),
            None => format!(" is {printed}"),
        };
        let at = if involved.is_empty() {
            String::new()
        } else {
            let list: Vec<String> = involved
                .iter()
                .map(|p| format!("{} = {}", p.name, cas.print(p.value)))
                .collect();
            format!(" at the parameter values ({})", list.join(", "))
        };
        let f = self.function;
        Some((
            format!(
                "`{f}` outside its domain: {whose} `{written}`{is}{at}, and `{f}` {}",
                self.domain
            ),
            involved.iter().map(|p| p.name.clone()).collect(),
        ))
    }
}

/// `v` in six significant digits, for a message.
fn approximately(v: f64) -> String {
    if v != 0.0 && !(1e-3..1e6).contains(&v.abs()) {
        return format!("{v:.5e}");
    }
    let s = format!("{v:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_owned()
}

/// The pieces of a [`Model`], as the front end builds them (nothing else constructs one).
#[derive(Debug)]
pub(crate) struct ModelParts {
    pub(crate) name: String,
    pub(crate) doc: Vec<String>,
    pub(crate) cas: Cas,
    pub(crate) time: Symbol,
    pub(crate) parameters: Vec<Parameter>,
    pub(crate) consts: Vec<(String, i64)>,
    pub(crate) form: Form,
    pub(crate) coordinates: Vec<Symbol>,
    pub(crate) velocities: Vec<Symbol>,
    pub(crate) states: Vec<Symbol>,
    pub(crate) inputs: Vec<Symbol>,
    pub(crate) multipliers: Vec<Symbol>,
    pub(crate) outputs: Vec<Output>,
    pub(crate) mass_matrix: Matrix,
    pub(crate) forces: Vec<ExprId>,
    pub(crate) input_matrix: Matrix,
    pub(crate) constraints: Vec<ExprId>,
    pub(crate) dynamics: Vec<ExprId>,
    pub(crate) divisors: Vec<ExprId>,
    pub(crate) restricted_calls: Vec<RestrictedCall>,
}

/// Why [`Model::with_parameters`] refused a value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ParameterError {
    /// The model has no parameter of this name.
    Unknown {
        /// The name given.
        name: String,
        /// The model's parameters, in declaration order.
        known: Vec<String>,
    },
    /// The same parameter was given twice.
    Duplicate(String),
    /// The value is not a finite constant expression, or a divisor of the model is zero
    /// at it, or a function of the model is called outside its domain there.
    Value {
        /// The parameter.
        name: String,
        /// What is wrong with the value.
        message: String,
    },
}

impl std::fmt::Display for ParameterError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParameterError::Unknown { name, known } => write!(
                f,
                "no parameter `{name}` (the parameters: {})",
                if known.is_empty() {
                    "none".to_owned()
                } else {
                    known.join(", ")
                }
            ),
            ParameterError::Duplicate(name) => {
                write!(f, "the parameter `{name}` is given twice")
            }
            ParameterError::Value { message, .. } => f.write_str(message),
        }
    }
}

impl std::error::Error for ParameterError {}

impl Model {
    /// The model made of `parts` (the front end has checked them).
    pub(crate) fn from_parts(parts: ModelParts) -> Model {
        Model {
            name: parts.name,
            doc: parts.doc,
            cas: parts.cas,
            time: parts.time,
            parameters: parts.parameters,
            consts: parts.consts,
            form: parts.form,
            coordinates: parts.coordinates,
            velocities: parts.velocities,
            states: parts.states,
            inputs: parts.inputs,
            multipliers: parts.multipliers,
            outputs: parts.outputs,
            mass_matrix: parts.mass_matrix,
            forces: parts.forces,
            input_matrix: parts.input_matrix,
            constraints: parts.constraints,
            dynamics: parts.dynamics,
            divisors: parts.divisors,
            restricted_calls: parts.restricted_calls,
        }
    }

    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its `///` doc comment lines.
    pub fn doc(&self) -> &[String] {
        &self.doc
    }

    /// The arena every expression of the model lives in. Clone it to derive more.
    pub fn cas(&self) -> &Cas {
        &self.cas
    }

    /// The time `t`.
    pub fn time(&self) -> Symbol {
        self.time
    }

    /// Parameters in declaration order, with the values the model is taken at.
    pub fn parameters(&self) -> &[Parameter] {
        &self.parameters
    }

    /// Structural sizes as used (after `--const` overrides), in declaration order.
    pub fn consts(&self) -> &[(String, i64)] {
        &self.consts
    }

    /// How the mechanical part was written.
    pub fn form(&self) -> Form {
        self.form
    }

    /// Coordinates y (indexed ones expanded: `x[1]`, `x[2]`, …).
    pub fn coordinates(&self) -> &[Symbol] {
        &self.coordinates
    }

    /// Velocities v = ẏ, named `der(x1)`, one per coordinate.
    pub fn velocities(&self) -> &[Symbol] {
        &self.velocities
    }

    /// First-order states w.
    pub fn states(&self) -> &[Symbol] {
        &self.states
    }

    /// Inputs u.
    pub fn inputs(&self) -> &[Symbol] {
        &self.inputs
    }

    /// The Lagrange multipliers λ (`lambda1`, `lambda2`, …), one per geometric constraint:
    /// the names every formulation, the analysis and the CSV use.
    pub fn multipliers(&self) -> &[Symbol] {
        &self.multipliers
    }

    /// Outputs z, as many as inputs.
    pub fn outputs(&self) -> &[Output] {
        &self.outputs
    }

    /// M(y, t), n×n.
    pub fn mass_matrix(&self) -> &Matrix {
        &self.mass_matrix
    }

    /// q(y, v, w, t), n entries.
    pub fn forces(&self) -> &[ExprId] {
        &self.forces
    }

    /// B(y), n×m.
    pub fn input_matrix(&self) -> &Matrix {
        &self.input_matrix
    }

    /// c_g(y), one entry per constraint (one multiplier each).
    pub fn constraints(&self) -> &[ExprId] {
        &self.constraints
    }

    /// f(y, v, w, u, t), one entry per state: ẇ = f.
    pub fn dynamics(&self) -> &[ExprId] {
        &self.dynamics
    }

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

    /// The output names, in order.
    pub fn output_names(&self) -> Vec<String> {
        self.outputs.iter().map(|o| o.name.clone()).collect()
    }

    /// The parameter named `name`.
    pub fn parameter(&self, name: &str) -> Option<&Parameter> {
        self.parameters.iter().find(|p| p.name == name)
    }

    /// The parameter values as numbers, in declaration order (all finite: the front end
    /// and [`Model::with_parameters`] refuse others).
    pub fn parameter_numbers(&self) -> Vec<f64> {
        self.parameters
            .iter()
            .map(|p| self.cas.eval_constant(p.value).unwrap_or(f64::NAN))
            .collect()
    }

    /// The same model taken at other parameter values: `(name, exact constant expression)`
    /// pairs such as `("alpha", "pi/4")`; the others keep their values. Every value must be a
    /// finite constant (numbers, `pi`, arithmetic, the functions), no divisor written in the
    /// model may be zero at the new values, and no `ln`, `sqrt` or `tan` written in it may be
    /// called outside its domain there.
    pub fn with_parameters(&self, values: &[(&str, &str)]) -> Result<Model, ParameterError> {
        let mut m = self.clone();
        let mut given: Vec<&str> = Vec::new();
        for (name, text) in values {
            let name = name.trim();
            if given.contains(&name) {
                return Err(ParameterError::Duplicate(name.to_owned()));
            }
            given.push(name);
            let Some(i) = m.parameters.iter().position(|p| p.name == name) else {
                return Err(ParameterError::Unknown {
                    name: name.to_owned(),
                    known: m.parameters.iter().map(|p| p.name.clone()).collect(),
                });
            };
            let value =
                crate::front::constant::constant_value(&mut m.cas, text).map_err(|message| {
                    ParameterError::Value {
                        name: name.to_owned(),
                        message,
                    }
                })?;
            if !m.cas.eval_constant(value).is_some_and(f64::is_finite) {
                return Err(ParameterError::Value {
                    name: name.to_owned(),
                    message: format!("`{}` is not a finite number", text.trim()),
                });
            }
            m.parameters[i].value = value;
        }
        // Every expression stays defined: no divisor written in the model may vanish at the
        // new values (the front end checks the defaults the same way).
        let values: HashMap<Symbol, ExprId> =
            m.parameters.iter().map(|p| (p.symbol, p.value)).collect();
        for d in m.divisors.clone() {
            let at = m.cas.substitute(d, &values);
            if !m.cas.is_zero(at) {
                continue;
            }
            let free = m.cas.free_symbols(d);
            let involved: Vec<&Parameter> = m
                .parameters
                .iter()
                .filter(|p| free.contains(&p.symbol))
                .collect();
            // At the defaults the divisor is not zero, so a parameter given here is in it.
            let name = involved
                .iter()
                .find(|p| given.contains(&p.name.as_str()))
                .or(involved.first())
                .map_or_else(String::new, |p| p.name.clone());
            let at: Vec<String> = involved
                .iter()
                .map(|p| format!("{} = {}", p.name, m.cas.print(p.value)))
                .collect();
            return Err(ParameterError::Value {
                name,
                message: format!(
                    "division by zero: the model's divisor `{}` is 0 at the parameter values ({})",
                    m.cas.print(d),
                    at.join(", ")
                ),
            });
        }
        // Nor may a function written in the model be called outside its domain there.
        for c in m.restricted_calls.clone() {
            let Some((message, involved)) =
                c.outside_domain(&mut m.cas, &m.parameters, "the model's argument")
            else {
                continue;
            };
            // At the defaults the call is defined, so a parameter given here is in it.
            let name = involved
                .iter()
                .find(|p| given.contains(&p.as_str()))
                .or(involved.first())
                .cloned()
                .unwrap_or_default();
            return Err(ParameterError::Value { name, message });
        }
        Ok(m)
    }

    /// The same model under another name (the macro's `name = TypeName`).
    pub fn renamed(&self, name: &str) -> Model {
        let mut m = self.clone();
        m.name = name.to_owned();
        m
    }

    /// The same model with another CAS work budget for the stages that follow
    /// (`servo_cas::DEFAULT_WORK_LIMIT` by default): each stage gets this budget anew.
    pub fn with_work_limit(&self, limit: u64) -> Model {
        let mut m = self.clone();
        m.cas.set_work_limit(limit);
        m
    }

    /// Every parameter replaced by its value: the model the analysis and the extended form
    /// work on ("at given parameter values"). Its arena extends this one's, so every id of
    /// this model stays valid in it.
    pub fn at_parameter_values(&self) -> Model {
        self.at_values_of(|_| true)
    }

    /// The parameters for which `fixed(name)` holds replaced by their values, the others
    /// left symbolic.
    pub fn at_values_of(&self, fixed: impl Fn(&str) -> bool) -> Model {
        let values: HashMap<Symbol, ExprId> = self
            .parameters
            .iter()
            .filter(|p| fixed(&p.name))
            .map(|p| (p.symbol, p.value))
            .collect();
        let mut m = self.clone();
        let cas = &mut m.cas;
        m.mass_matrix = cas.mat_substitute(&self.mass_matrix, &values);
        m.input_matrix = cas.mat_substitute(&self.input_matrix, &values);
        let sub = |cas: &mut Cas, v: &[ExprId]| -> Vec<ExprId> {
            v.iter().map(|e| cas.substitute(*e, &values)).collect()
        };
        m.forces = sub(cas, &self.forces);
        m.constraints = sub(cas, &self.constraints);
        m.dynamics = sub(cas, &self.dynamics);
        for o in &mut m.outputs {
            o.expr = cas.substitute(o.expr, &values);
        }
        m
    }

    /// The same model with its arena replaced by `cas`, an extension of it (a stage's scratch
    /// arena: every id of this model is valid there, and the stage's results live in it).
    pub(crate) fn with_arena(mut self, cas: Cas) -> Model {
        self.cas = cas;
        self
    }

    /// A private copy of the arena with a fresh work budget, for one stage to derive in.
    pub(crate) fn scratch(&self) -> Cas {
        let mut cas = self.cas.clone();
        cas.reset_work();
        cas
    }
}
