//! Lowering: the spanned AST to a [`Model`]. Names are resolved, `const` sizes, indices and
//! `sum(...)` are evaluated, `let`s are inlined, expressions are built in the CAS, and the
//! energy form is turned into M, q and B by Lagrange's equations:
//!
//! `d/dt ∂T/∂v − ∂T/∂y + ∂V/∂y + ∂D/∂v = Q(y, v, u)` gives
//! `M = ∂²T/∂v∂v`, `q = ∂T/∂y − (∂²T/∂v∂y) v − ∂²T/∂v∂t − ∂V/∂y − ∂D/∂v + Q|_{u=0}` and
//! `B = ∂Q/∂u`.
//!
//! Every error is collected with the span of the offending token; lowering goes on after an
//! error where the rest can still be checked, so one run reports them all.

use std::collections::{BTreeMap, HashMap, HashSet};

use proc_macro2::Span;
use servo_cas::{Cas, ExprId, Func, Matrix, Symbol};

use crate::ast::*;
use crate::diagnostic::Diagnostics;
use crate::model::{Form, Model, Output, Parameter};
use crate::parser::closest;

/// `sum` ranges and indexed declarations larger than this are rejected (a typo such as
/// `const f = 100000` should not hang the compiler).
pub const MAX_SIZE: i64 = 10_000;

const FUNCTIONS: &[&str] = &[
    "sin", "cos", "tan", "exp", "ln", "sqrt", "abs", "der", "sum",
];

/// Parse and lower every model of a `.servo` source. `consts` overrides `const` sizes by name.
pub fn compile_source(src: &str, consts: &HashMap<String, i64>) -> Result<Vec<Model>, Diagnostics> {
    let asts = crate::parser::parse_source(src)?;
    let mut out = Vec::new();
    let mut diags = Diagnostics::default();
    for ast in &asts {
        match lower(ast, consts) {
            Ok(m) => out.push(m),
            Err(d) => diags.0.extend(d.0),
        }
    }
    if diags.is_empty() {
        Ok(out)
    } else {
        Err(diags)
    }
}

/// Lower one model. `consts` overrides `const` sizes by name (`--const f=8`); an override
/// naming no `const` of the model is an error.
pub fn lower(ast: &ModelAst, consts: &HashMap<String, i64>) -> Result<Model, Diagnostics> {
    let mut l = Lowerer::new(ast);
    l.run(consts);
    if l.diags.is_empty() {
        Ok(l.finish())
    } else {
        Err(l.diags)
    }
}

/// Evaluate a parameter value given as text (`--param alpha=pi/4`) to a constant in `cas`.
pub fn constant_value(cas: &mut Cas, text: &str) -> Result<ExprId, String> {
    let e = crate::parser::parse_expression(text).map_err(|d| d.to_string())?;
    let mut diags = Diagnostics::default();
    let v = constant(cas, &e, &mut diags);
    match v {
        Some(v) if diags.is_empty() => Ok(v),
        _ => Err(diags
            .iter()
            .map(|d| d.message.clone())
            .collect::<Vec<_>>()
            .join("; ")),
    }
}

/// A constant expression: numbers, `pi`, arithmetic and the functions.
fn constant(cas: &mut Cas, e: &Expr, diags: &mut Diagnostics) -> Option<ExprId> {
    let v = match &e.kind {
        ExprKind::Number(r) => cas.number(r.clone()),
        ExprKind::Name(n) if n == "pi" => cas.pi(),
        ExprKind::Name(n) => {
            diags.push(
                n.span(),
                format!(
                    "`{n}` is not a constant: a value is a number, `pi`, or arithmetic on them"
                ),
            );
            return None;
        }
        ExprKind::Neg(x) => {
            let x = constant(cas, x, diags)?;
            cas.neg(x)
        }
        ExprKind::Binary { op, lhs, rhs } => {
            let a = constant(cas, lhs, diags);
            let b = constant(cas, rhs, diags);
            let (a, b) = (a?, b?);
            if *op == BinOp::Div && b == cas.zero() {
                diags.push(rhs.span, "division by zero in a constant expression");
                return None;
            }
            binary(cas, *op, a, b)
        }
        ExprKind::Call { func, args } if args.len() == 1 => {
            let Some(f) = function(&func.to_string()) else {
                diags.push(
                    func.span(),
                    format!("`{func}` is not a function of a constant expression"),
                );
                return None;
            };
            let x = constant(cas, &args[0], diags)?;
            apply(cas, f, x)
        }
        _ => {
            diags.push(
                e.span,
                "expected a constant expression (numbers, `pi`, + - * / ^, functions)",
            );
            return None;
        }
    };
    if cas.is_undefined(v) {
        diags.push(
            e.span,
            "the value is undefined (division by zero or a function outside its domain)",
        );
        return None;
    }
    Some(v)
}

/// "1 entry", "2 entries".
fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn binary(cas: &mut Cas, op: BinOp, a: ExprId, b: ExprId) -> ExprId {
    match op {
        BinOp::Add => cas.add2(a, b),
        BinOp::Sub => cas.sub(a, b),
        BinOp::Mul => cas.mul2(a, b),
        BinOp::Div => cas.div(a, b),
        BinOp::Pow => cas.pow(a, b),
    }
}

/// The elementary functions; `sqrt` is a power.
#[derive(Clone, Copy)]
enum Elementary {
    Func(Func),
    Sqrt,
}

fn function(name: &str) -> Option<Elementary> {
    Some(match name {
        "sin" => Elementary::Func(Func::Sin),
        "cos" => Elementary::Func(Func::Cos),
        "tan" => Elementary::Func(Func::Tan),
        "exp" => Elementary::Func(Func::Exp),
        "ln" => Elementary::Func(Func::Ln),
        "abs" => Elementary::Func(Func::Abs),
        "sqrt" => Elementary::Sqrt,
        _ => return None,
    })
}

fn apply(cas: &mut Cas, f: Elementary, x: ExprId) -> ExprId {
    match f {
        Elementary::Func(f) => cas.func(f, x),
        Elementary::Sqrt => cas.sqrt(x),
    }
}

/// What a declared name stands for.
#[derive(Debug, Clone)]
enum Entity {
    Parameter(Symbol),
    Const(i64),
    /// A coordinate, input or state: one symbol, or `size` symbols `x[1]..x[size]`.
    Variable {
        symbols: Vec<Symbol>,
        indexed: bool,
    },
    Output,
    Let(usize),
    /// Declared, but its declaration had an error (already reported): uses fail silently,
    /// so one mistake does not cascade into "unknown name" errors.
    Poisoned,
}

/// The classes of variables, for "may depend on" checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Class {
    Coordinate,
    Velocity,
    State,
    Input,
    Time,
}

impl Class {
    fn describe(self) -> &'static str {
        match self {
            Class::Coordinate => "a coordinate",
            Class::Velocity => "a velocity",
            Class::State => "a state",
            Class::Input => "an input",
            Class::Time => "the time `t`",
        }
    }
}

/// Where a section's expressions may reach, and what to say when they reach further.
struct Allowed<'a> {
    classes: &'a [Class],
    what: &'a str,
}

struct Lowerer<'a> {
    ast: &'a ModelAst,
    cas: Cas,
    diags: Diagnostics,
    time: Symbol,
    names: HashMap<String, (Entity, Span)>,
    /// Class of every variable symbol (velocities included).
    class_of: HashMap<Symbol, Class>,
    /// Coordinate symbol → velocity symbol.
    velocity_of: HashMap<Symbol, Symbol>,
    parameters: Vec<Parameter>,
    consts: Vec<(String, i64)>,
    coordinates: Vec<Symbol>,
    velocities: Vec<Symbol>,
    states: Vec<Symbol>,
    inputs: Vec<Symbol>,
    lets: Vec<LetSlot<'a>>,
    /// First use of each symbol in the expression being lowered, for pointed errors.
    uses: BTreeMap<Symbol, Span>,
    /// Where each variable symbol was declared.
    declared_at: HashMap<Symbol, Span>,
    /// A coordinate declaration failed: the equations of motion are not checked.
    poisoned_coordinates: bool,
    /// `let`s being lowered, innermost last, for naming cycles.
    let_stack: Vec<usize>,
    // Results.
    form: Form,
    outputs: Vec<Output>,
    mass_matrix: Option<Matrix>,
    forces: Vec<ExprId>,
    input_matrix: Option<Matrix>,
    constraints: Vec<ExprId>,
    dynamics: Vec<ExprId>,
}

struct LetSlot<'a> {
    binding: &'a Binding,
    state: LetState,
}

#[derive(Clone, Copy)]
enum LetState {
    Pending,
    Lowering,
    /// Lowered, with the first-use spans of the symbols it contains (re-reported at uses).
    Done(ExprId),
    Failed,
}

impl<'a> Lowerer<'a> {
    fn new(ast: &'a ModelAst) -> Lowerer<'a> {
        let mut cas = Cas::new();
        let time = cas.symbol("t");
        Lowerer {
            ast,
            cas,
            diags: Diagnostics::default(),
            time,
            names: HashMap::new(),
            class_of: HashMap::new(),
            velocity_of: HashMap::new(),
            parameters: Vec::new(),
            consts: Vec::new(),
            coordinates: Vec::new(),
            velocities: Vec::new(),
            states: Vec::new(),
            inputs: Vec::new(),
            lets: Vec::new(),
            uses: BTreeMap::new(),
            declared_at: HashMap::new(),
            poisoned_coordinates: false,
            let_stack: Vec::new(),
            form: Form::FirstOrder,
            outputs: Vec::new(),
            mass_matrix: None,
            forces: Vec::new(),
            input_matrix: None,
            constraints: Vec::new(),
            dynamics: Vec::new(),
        }
    }

    fn error(&mut self, span: Span, msg: impl Into<String>) {
        self.diags.push(span, msg);
    }

    fn sections(&self) -> impl Iterator<Item = &'a Section> + 'a {
        self.ast.sections.iter()
    }

    fn run(&mut self, overrides: &HashMap<String, i64>) {
        self.check_duplicate_sections();
        self.declare_consts(overrides);
        self.declare_parameters();
        self.class_of.insert(self.time, Class::Time);
        for s in self.sections() {
            match &s.kind {
                SectionKind::Coordinates(ds) => self.declare_variables(ds, Class::Coordinate),
                SectionKind::Inputs(ds) => self.declare_variables(ds, Class::Input),
                SectionKind::States(ds) => self.declare_variables(ds, Class::State),
                _ => {}
            }
        }
        for s in self.sections() {
            match &s.kind {
                SectionKind::Let(b) => {
                    let i = self.lets.len();
                    if self.declare(&b.name.to_string(), Entity::Let(i), b.name.span()) {
                        self.lets.push(LetSlot {
                            binding: b,
                            state: LetState::Pending,
                        });
                    }
                }
                SectionKind::Outputs(bs) => {
                    for b in bs {
                        self.declare(&b.name.to_string(), Entity::Output, b.name.span());
                    }
                }
                _ => {}
            }
        }
        // Every `let` is checked even if unused.
        for i in 0..self.lets.len() {
            self.let_value(i);
        }
        self.mechanics();
        self.lower_constraints();
        self.lower_dynamics();
        self.lower_outputs();
    }

    fn finish(mut self) -> Model {
        let n = self.coordinates.len();
        let m = self.inputs.len();
        let zero = self.cas.zero();
        Model {
            name: self.ast.name.to_string(),
            doc: self.ast.doc.clone(),
            time: self.time,
            parameters: std::mem::take(&mut self.parameters),
            consts: std::mem::take(&mut self.consts),
            form: self.form,
            coordinates: std::mem::take(&mut self.coordinates),
            velocities: std::mem::take(&mut self.velocities),
            states: std::mem::take(&mut self.states),
            inputs: std::mem::take(&mut self.inputs),
            outputs: std::mem::take(&mut self.outputs),
            mass_matrix: self
                .mass_matrix
                .take()
                .unwrap_or_else(|| Matrix::zeros(n, n, zero)),
            forces: if self.forces.len() == n {
                std::mem::take(&mut self.forces)
            } else {
                vec![zero; n]
            },
            input_matrix: self
                .input_matrix
                .take()
                .unwrap_or_else(|| Matrix::zeros(n, m, zero)),
            constraints: std::mem::take(&mut self.constraints),
            dynamics: std::mem::take(&mut self.dynamics),
            cas: self.cas,
        }
    }

    // ---- declarations ----------------------------------------------------------------------

    fn check_duplicate_sections(&mut self) {
        let mut seen: HashMap<&'static str, Span> = HashMap::new();
        for s in self.sections() {
            let k = s.kind.keyword();
            if matches!(k, "const" | "let") {
                continue;
            }
            if seen.contains_key(k) {
                self.error(
                    s.keyword,
                    format!("duplicate section `{k}`: each section may appear at most once"),
                );
            } else {
                seen.insert(k, s.keyword);
            }
        }
    }

    /// Declare `name`; false (and an error) if it is taken or reserved.
    fn declare(&mut self, name: &str, entity: Entity, span: Span) -> bool {
        if matches!(name, "pi" | "t") || FUNCTIONS.contains(&name) {
            self.error(
                span,
                format!("`{name}` is reserved (the constant pi, the time t, or a function): choose another name"),
            );
            return false;
        }
        if self.names.contains_key(name) {
            self.error(
                span,
                format!("duplicate name `{name}`: it is already declared in this model"),
            );
            return false;
        }
        self.names.insert(name.to_owned(), (entity, span));
        true
    }

    fn declare_consts(&mut self, overrides: &HashMap<String, i64>) {
        let mut used = HashSet::new();
        for s in self.sections() {
            let SectionKind::Const(b) = &s.kind else {
                continue;
            };
            let name = b.name.to_string();
            let value = match overrides.get(&name) {
                Some(v) => {
                    used.insert(name.clone());
                    Some(*v)
                }
                None => self.int_expr(&b.value, &HashMap::new()),
            };
            match value {
                Some(v) if (0..=MAX_SIZE).contains(&v) => {
                    if self.declare(&name, Entity::Const(v), b.name.span()) {
                        self.consts.push((name, v));
                    }
                }
                Some(v) => {
                    self.error(
                        b.value.span,
                        format!("`const {name}` is {v}: sizes must lie in 0..={MAX_SIZE}"),
                    );
                    self.declare(&name, Entity::Poisoned, b.name.span());
                }
                None => {
                    self.declare(&name, Entity::Poisoned, b.name.span());
                }
            }
        }
        let mut unknown: Vec<&String> = overrides.keys().filter(|k| !used.contains(*k)).collect();
        unknown.sort();
        for k in unknown {
            let known: Vec<&str> = self.consts.iter().map(|(n, _)| n.as_str()).collect();
            let hint = if known.is_empty() {
                "the model declares no `const`".to_owned()
            } else {
                format!("its consts are {}", known.join(", "))
            };
            self.error(
                self.ast.name.span(),
                format!(
                    "`--const {k}=…` names no `const` of model `{}`: {hint}",
                    self.ast.name
                ),
            );
        }
    }

    fn declare_parameters(&mut self) {
        for s in self.sections() {
            let SectionKind::Parameters(bs) = &s.kind else {
                continue;
            };
            for b in bs {
                let name = b.name.to_string();
                let value = constant(&mut self.cas, &b.value, &mut self.diags);
                let symbol = self.cas.symbol(&name);
                if self.declare(&name, Entity::Parameter(symbol), b.name.span())
                    && let Some(default) = value
                {
                    self.parameters.push(Parameter {
                        name,
                        symbol,
                        default,
                    });
                }
            }
        }
    }

    fn declare_variables(&mut self, ds: &[Declared], class: Class) {
        for d in ds {
            let name = d.name.to_string();
            let (symbols, indexed) = match &d.size {
                None => (vec![self.cas.symbol(&name)], false),
                Some(size) => {
                    let Some(n) = self.int_expr(size, &HashMap::new()) else {
                        self.poison(&name, d.name.span(), class);
                        continue;
                    };
                    if !(1..=MAX_SIZE).contains(&n) {
                        self.error(size.span, format!("`{name}[{n}]`: an indexed declaration needs a size in 1..={MAX_SIZE}"));
                        self.poison(&name, d.name.span(), class);
                        continue;
                    }
                    (
                        (1..=n)
                            .map(|i| self.cas.symbol(&format!("{name}[{i}]")))
                            .collect(),
                        true,
                    )
                }
            };
            if !self.declare(
                &name,
                Entity::Variable {
                    symbols: symbols.clone(),
                    indexed,
                },
                d.name.span(),
            ) {
                continue;
            }
            for s in symbols {
                self.class_of.insert(s, class);
                self.declared_at.insert(s, d.name.span());
                match class {
                    Class::Coordinate => {
                        let v = self
                            .cas
                            .symbol(&format!("der({})", self.cas.symbol_name(s).to_owned()));
                        self.class_of.insert(v, Class::Velocity);
                        self.velocity_of.insert(s, v);
                        self.coordinates.push(s);
                        self.velocities.push(v);
                    }
                    Class::Input => self.inputs.push(s),
                    Class::State => self.states.push(s),
                    _ => {}
                }
            }
        }
    }

    /// A variable whose declaration failed: known, silent on use.
    fn poison(&mut self, name: &str, span: Span, class: Class) {
        if self.declare(name, Entity::Poisoned, span) && class == Class::Coordinate {
            self.poisoned_coordinates = true;
        }
    }

    // ---- integer expressions (sizes, indices, ranges) --------------------------------------

    fn int_expr(&mut self, e: &Expr, env: &HashMap<String, i64>) -> Option<i64> {
        match &e.kind {
            ExprKind::Number(r) => {
                if r.is_integer() {
                    let v = r.to_integer();
                    match i64::try_from(v) {
                        Ok(v) => Some(v),
                        Err(_) => {
                            self.error(e.span, "integer too large");
                            None
                        }
                    }
                } else {
                    let written = e.span.source_text().unwrap_or_else(|| r.to_string());
                    self.error(e.span, format!("expected an integer, found `{written}`"));
                    None
                }
            }
            ExprKind::Name(n) => {
                let name = n.to_string();
                if let Some(v) = env.get(&name) {
                    return Some(*v);
                }
                match self.names.get(&name) {
                    Some((Entity::Const(v), _)) => Some(*v),
                    Some((Entity::Poisoned, _)) => None,
                    Some(_) => {
                        self.error(n.span(), format!("`{name}` is not an integer constant: sizes and indices use `const`s, numbers and summation variables"));
                        None
                    }
                    None => {
                        let mut candidates: Vec<&str> = env.keys().map(String::as_str).collect();
                        candidates.extend(self.consts.iter().map(|(n, _)| n.as_str()));
                        let hint = closest(&name, &candidates)
                            .map(|c| format!(" (did you mean `{c}`?)"))
                            .unwrap_or_default();
                        self.error(
                            n.span(),
                            format!("unknown name `{name}` in an integer expression{hint}"),
                        );
                        None
                    }
                }
            }
            ExprKind::Neg(x) => {
                let v = self.int_expr(x, env)?;
                let r = v.checked_neg();
                if r.is_none() {
                    self.error(e.span, "integer overflow in an integer expression");
                }
                r
            }
            ExprKind::Binary { op, lhs, rhs } => {
                let a = self.int_expr(lhs, env);
                let b = self.int_expr(rhs, env);
                let (a, b) = (a?, b?);
                let r = match op {
                    BinOp::Add => a.checked_add(b),
                    BinOp::Sub => a.checked_sub(b),
                    BinOp::Mul => a.checked_mul(b),
                    BinOp::Div => {
                        if b == 0 {
                            self.error(rhs.span, "division by zero in an integer expression");
                            return None;
                        }
                        match a.checked_rem(b) {
                            Some(0) => a.checked_div(b),
                            Some(_) => {
                                self.error(e.span, format!("{a}/{b} is not an integer"));
                                return None;
                            }
                            None => None,
                        }
                    }
                    BinOp::Pow => u32::try_from(b).ok().and_then(|b| a.checked_pow(b)),
                };
                if r.is_none() {
                    self.error(
                        e.span,
                        "integer overflow (or a negative exponent) in an integer expression",
                    );
                }
                r
            }
            _ => {
                self.error(e.span, "expected an integer expression (numbers, `const`s, summation variables, + - * / ^)");
                None
            }
        }
    }

    // ---- expressions -----------------------------------------------------------------------

    /// Lower `e` and check that it reaches only `allowed` classes of variables.
    fn checked(&mut self, e: &Expr, allowed: &Allowed) -> Option<ExprId> {
        self.uses.clear();
        let v = self.expr(e, &HashMap::new())?;
        self.check_allowed(v, allowed);
        Some(v)
    }

    fn check_allowed(&mut self, v: ExprId, allowed: &Allowed) {
        let mut bad: Vec<(Span, String)> = Vec::new();
        for s in self.cas.free_symbols(v) {
            let Some(class) = self.class_of.get(&s) else {
                continue; // a parameter
            };
            if !allowed.classes.contains(class) {
                let span = self.uses.get(&s).copied().unwrap_or_else(Span::call_site);
                let name = self.cas.symbol_name(s).to_owned();
                bad.push((
                    span,
                    format!(
                        "{} may not depend on {} (`{name}` here)",
                        allowed.what,
                        class.describe()
                    ),
                ));
            }
        }
        for (span, msg) in bad {
            self.error(span, msg);
        }
    }

    fn use_symbol(&mut self, s: Symbol, span: Span) -> ExprId {
        self.uses.entry(s).or_insert(span);
        self.cas.sym_expr(s)
    }

    fn expr(&mut self, e: &Expr, env: &HashMap<String, i64>) -> Option<ExprId> {
        let v = match &e.kind {
            ExprKind::Number(r) => self.cas.number(r.clone()),
            ExprKind::Name(n) => self.name(n, env)?,
            ExprKind::Index { name, index } => {
                let s = self.indexed(name, index, env)?;
                self.use_symbol(s, name.span())
            }
            ExprKind::Neg(x) => {
                let x = self.expr(x, env)?;
                self.cas.neg(x)
            }
            ExprKind::Binary { op, lhs, rhs } => {
                let a = self.expr(lhs, env);
                let b = self.expr(rhs, env);
                let (a, b) = (a?, b?);
                if *op == BinOp::Div && b == self.cas.zero() {
                    self.error(rhs.span, "division by zero: the divisor is the constant 0");
                    return None;
                }
                binary(&mut self.cas, *op, a, b)
            }
            ExprKind::Call { func, args } => self.call(func, args, e.span, env)?,
            ExprKind::Sum { var, lo, hi, body } => {
                let a = self.int_expr(lo, env);
                let b = self.int_expr(hi, env);
                let (a, b) = (a?, b?);
                if i128::from(b) - i128::from(a) >= i128::from(MAX_SIZE) {
                    self.error(
                        e.span,
                        format!("`sum` over {a}..={b} has more than {MAX_SIZE} terms"),
                    );
                    return None;
                }
                let name = var.to_string();
                if self.names.contains_key(&name) || env.contains_key(&name) {
                    self.error(var.span(), format!("the summation variable `{name}` shadows a declared name: choose another"));
                    return None;
                }
                let mut terms = Vec::new();
                let mut inner = env.clone();
                for i in a..=b {
                    inner.insert(name.clone(), i);
                    terms.push(self.expr(body, &inner)?);
                }
                self.cas.add(&terms)
            }
        };
        if self.cas.is_undefined(v) {
            self.error(e.span, "this expression is undefined (division by zero, or a function outside its domain, e.g. tan(pi/2))");
            return None;
        }
        Some(v)
    }

    fn name(&mut self, n: &proc_macro2::Ident, env: &HashMap<String, i64>) -> Option<ExprId> {
        let name = n.to_string();
        if let Some(v) = env.get(&name) {
            return Some(self.cas.int(*v));
        }
        match name.as_str() {
            "pi" => return Some(self.cas.pi()),
            "t" => return Some(self.use_symbol(self.time, n.span())),
            _ => {}
        }
        let Some((entity, _)) = self.names.get(&name).cloned() else {
            let mut candidates: Vec<&str> = self.names.keys().map(String::as_str).collect();
            candidates.extend(env.keys().map(String::as_str));
            candidates.extend(["pi", "t"]);
            candidates.sort();
            let hint = closest(&name, &candidates)
                .map(|c| format!(" (did you mean `{c}`?)"))
                .unwrap_or_default();
            self.error(n.span(), format!("unknown name `{name}`{hint}"));
            return None;
        };
        match entity {
            Entity::Parameter(s) => Some(self.cas.sym_expr(s)),
            Entity::Const(v) => Some(self.cas.int(v)),
            Entity::Variable {
                symbols,
                indexed: false,
                ..
            } => Some(self.use_symbol(symbols[0], n.span())),
            Entity::Variable {
                symbols,
                indexed: true,
                ..
            } => {
                self.error(
                    n.span(),
                    format!(
                        "`{name}` is indexed (`{name}[1]` … `{name}[{}]`): write `{name}[i]`",
                        symbols.len()
                    ),
                );
                None
            }
            Entity::Poisoned => None,
            Entity::Output => {
                self.error(n.span(), format!("`{name}` is an output: outputs cannot be used in expressions (use a `let` for a shared subexpression)"));
                None
            }
            Entity::Let(i) => {
                let v = self.let_value(i)?;
                // Attribute the let's variables to this use for later errors.
                for s in self.cas.free_symbols(v) {
                    self.uses.entry(s).or_insert(n.span());
                }
                Some(v)
            }
        }
    }

    fn let_value(&mut self, i: usize) -> Option<ExprId> {
        match self.lets[i].state {
            LetState::Done(v) => Some(v),
            LetState::Failed => None,
            LetState::Lowering => {
                let b = self.lets[i].binding;
                let start = self.let_stack.iter().position(|k| *k == i).unwrap_or(0);
                let mut names: Vec<String> = self.let_stack[start..]
                    .iter()
                    .map(|k| self.lets[*k].binding.name.to_string())
                    .collect();
                names.push(b.name.to_string());
                if names.len() > 2 {
                    let via: Vec<String> = names[1..names.len() - 1]
                        .iter()
                        .map(|n| format!("`{n}`"))
                        .collect();
                    let msg = format!(
                        "`let {}` refers to itself through {} (a cycle of `let`s: {})",
                        b.name,
                        via.join(", "),
                        names.join(" → ")
                    );
                    self.error(b.name.span(), msg);
                    for k in self.let_stack[start..].iter().copied() {
                        self.lets[k].state = LetState::Failed;
                    }
                    return None;
                }
                self.error(
                    b.name.span(),
                    format!("`let {}` refers to itself (a cycle of `let`s)", b.name),
                );
                self.lets[i].state = LetState::Failed;
                None
            }
            LetState::Pending => {
                self.lets[i].state = LetState::Lowering;
                self.let_stack.push(i);
                let b = self.lets[i].binding;
                let saved = std::mem::take(&mut self.uses);
                let v = self.expr(&b.value, &HashMap::new());
                self.uses = saved;
                self.let_stack.pop();
                // A cycle may have marked it failed meanwhile.
                if matches!(self.lets[i].state, LetState::Failed) {
                    return None;
                }
                self.lets[i].state = match v {
                    Some(v) => LetState::Done(v),
                    None => LetState::Failed,
                };
                v
            }
        }
    }

    /// `x[i]`: the symbol of the i-th element.
    fn indexed(
        &mut self,
        name: &proc_macro2::Ident,
        index: &Expr,
        env: &HashMap<String, i64>,
    ) -> Option<Symbol> {
        let key = name.to_string();
        let i = self.int_expr(index, env);
        match self.names.get(&key).cloned() {
            Some((
                Entity::Variable {
                    symbols,
                    indexed: true,
                    ..
                },
                _,
            )) => {
                let i = i?;
                if i < 1 || i as usize > symbols.len() {
                    self.error(
                        index.span,
                        format!(
                            "index {i} out of range: `{key}` has indices 1..={}",
                            symbols.len()
                        ),
                    );
                    return None;
                }
                Some(symbols[i as usize - 1])
            }
            Some((Entity::Poisoned, _)) => None,
            Some(_) => {
                self.error(
                    name.span(),
                    format!("`{key}` is not indexed: write `{key}` without `[ ]`"),
                );
                None
            }
            None => {
                let candidates: Vec<&str> = self.names.keys().map(String::as_str).collect();
                let hint = closest(&key, &candidates)
                    .map(|c| format!(" (did you mean `{c}`?)"))
                    .unwrap_or_default();
                self.error(name.span(), format!("unknown name `{key}`{hint}"));
                None
            }
        }
    }

    /// The coordinate an expression names (`x1`, `x[i]`), for `der(...)` and
    /// `generalized_forces` left sides.
    fn coordinate_of(
        &mut self,
        e: &Expr,
        env: &HashMap<String, i64>,
        what: &str,
    ) -> Option<Symbol> {
        let s = match &e.kind {
            ExprKind::Name(n) => match self.names.get(&n.to_string()).cloned() {
                Some((
                    Entity::Variable {
                        symbols,
                        indexed: false,
                        ..
                    },
                    _,
                )) => symbols[0],
                Some((Entity::Variable { indexed: true, .. }, _)) => {
                    self.error(n.span(), format!("`{n}` is indexed: write `{n}[i]`"));
                    return None;
                }
                Some((Entity::Poisoned, _)) => return None,
                _ => {
                    if !self.names.contains_key(&n.to_string()) && !env.contains_key(&n.to_string())
                    {
                        let candidates: Vec<&str> = self.names.keys().map(String::as_str).collect();
                        let hint = closest(&n.to_string(), &candidates)
                            .map(|c| format!(" (did you mean `{c}`?)"))
                            .unwrap_or_default();
                        self.error(n.span(), format!("unknown name `{n}`{hint}"));
                    } else {
                        self.error(
                            n.span(),
                            format!("{what} must be a coordinate, and `{n}` is not one"),
                        );
                    }
                    return None;
                }
            },
            ExprKind::Index { name, index } => self.indexed(name, index, env)?,
            _ => {
                self.error(
                    e.span,
                    format!("{what} must be a coordinate (a name such as `x1` or `x[i]`)"),
                );
                return None;
            }
        };
        Some(s)
    }

    fn call(
        &mut self,
        func: &proc_macro2::Ident,
        args: &[Expr],
        span: Span,
        env: &HashMap<String, i64>,
    ) -> Option<ExprId> {
        let name = func.to_string();
        if args.len() != 1 {
            self.error(
                span,
                format!("`{name}` takes one argument, found {}", args.len()),
            );
            return None;
        }
        if name == "der" {
            let what = "the argument of `der`";
            let s = self.coordinate_of(&args[0], env, what)?;
            return match self.class_of.get(&s) {
                Some(Class::Coordinate) => {
                    let v = self.velocity_of[&s];
                    Some(self.use_symbol(v, span))
                }
                Some(Class::State) => {
                    self.error(args[0].span, format!("`der({})`: `{}` is a state; its derivative is defined in `dynamics`, and `der` applies to coordinates only", self.cas.symbol_name(s), self.cas.symbol_name(s)));
                    None
                }
                _ => {
                    self.error(
                        args[0].span,
                        format!(
                            "`der` applies to coordinates only, and `{}` is not one",
                            self.cas.symbol_name(s)
                        ),
                    );
                    None
                }
            };
        }
        let Some(f) = function(&name) else {
            let hint = closest(&name, FUNCTIONS)
                .map(|c| format!(" (did you mean `{c}`?)"))
                .unwrap_or_default();
            self.error(func.span(), format!("unknown function `{name}`{hint}: the functions are sin, cos, tan, exp, ln, sqrt, abs, der and sum"));
            return None;
        };
        let x = self.expr(&args[0], env)?;
        Some(apply(&mut self.cas, f, x))
    }

    // ---- sections --------------------------------------------------------------------------

    fn find(&self, keyword: &str) -> Option<&'a Section> {
        self.ast
            .sections
            .iter()
            .find(|s| s.kind.keyword() == keyword)
    }

    fn mechanics(&mut self) {
        let explicit: Vec<&'a Section> = ["mass_matrix", "forces", "input_matrix"]
            .iter()
            .filter_map(|k| self.find(k))
            .collect();
        let energy: Vec<&'a Section> = [
            "kinetic_energy",
            "potential_energy",
            "dissipation",
            "generalized_forces",
        ]
        .iter()
        .filter_map(|k| self.find(k))
        .collect();
        if let (Some(e), Some(x)) = (explicit.first(), energy.first()) {
            let later = if e.keyword.start() > x.keyword.start() {
                e
            } else {
                x
            };
            let (a, b) = (e.kind.keyword(), x.kind.keyword());
            self.error(later.keyword, format!("`{a}` (explicit form) and `{b}` (energy form) cannot be mixed: write the equations of motion either as mass_matrix/forces/input_matrix or as energies with generalized_forces"));
            return;
        }
        let n = self.coordinates.len();
        if self.poisoned_coordinates {
            return;
        }
        if n == 0 {
            if let Some(s) = explicit.first().or(energy.first()) {
                self.error(
                    s.keyword,
                    format!("`{}` needs `coordinates {{ ... }}`", s.kind.keyword()),
                );
            }
            return;
        }
        if !explicit.is_empty() {
            self.form = Form::Explicit;
            self.explicit_form();
        } else if !energy.is_empty() {
            self.form = Form::Energy;
            self.energy_form();
        } else {
            let span = self
                .find("coordinates")
                .map_or(self.ast.name.span(), |s| s.keyword);
            self.error(span, "the coordinates have no equations of motion: add `mass_matrix`/`forces`/`input_matrix` or `kinetic_energy` (with `potential_energy`, `dissipation`, `generalized_forces`)");
        }
    }

    fn explicit_form(&mut self) {
        let n = self.coordinates.len();
        let m = self.inputs.len();
        let mm = Allowed {
            classes: &[Class::Coordinate, Class::Time],
            what: "the mass matrix",
        };
        let qa = Allowed {
            classes: &[
                Class::Coordinate,
                Class::Velocity,
                Class::State,
                Class::Time,
            ],
            what: "the forces (inputs enter through `input_matrix`)",
        };
        let ba = Allowed {
            classes: &[Class::Coordinate],
            what: "the input matrix",
        };
        match self.find("mass_matrix") {
            Some(Section {
                kind: SectionKind::MassMatrix(rows),
                keyword,
            }) => {
                self.mass_matrix =
                    self.matrix(rows, *keyword, n, n, "mass_matrix", "coordinate", &mm);
            }
            _ => {
                let span = self
                    .find("forces")
                    .or(self.find("input_matrix"))
                    .map_or(self.ast.name.span(), |s| s.keyword);
                self.error(span, "the explicit form needs `mass_matrix { [..], .. }`");
            }
        }
        if let Some(Section {
            kind: SectionKind::Forces(fs),
            keyword,
        }) = self.find("forces")
        {
            if fs.len() != n {
                self.error(
                    *keyword,
                    format!(
                        "`forces` has {}, expected {n} (one per coordinate)",
                        count(fs.len(), "entry", "entries")
                    ),
                );
            }
            let fs: Vec<Option<ExprId>> = fs.iter().map(|f| self.checked(f, &qa)).collect();
            if fs.len() == n && fs.iter().all(Option::is_some) {
                self.forces = fs.into_iter().flatten().collect();
            }
        }
        match self.find("input_matrix") {
            Some(Section {
                kind: SectionKind::InputMatrix(rows),
                keyword,
            }) => {
                self.input_matrix = self.matrix(rows, *keyword, n, m, "input_matrix", "input", &ba);
            }
            _ => {
                if m > 0 && self.find("dynamics").is_none() {
                    let span = self
                        .find("mass_matrix")
                        .map_or(self.ast.name.span(), |s| s.keyword);
                    self.error(
                        span,
                        "the explicit form needs `input_matrix { [..], .. }` for the inputs",
                    );
                }
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn matrix(
        &mut self,
        rows: &[Row],
        keyword: Span,
        n: usize,
        cols: usize,
        what: &str,
        col_what: &str,
        allowed: &Allowed,
    ) -> Option<Matrix> {
        let mut ok = true;
        if rows.len() != n {
            self.error(
                keyword,
                format!(
                    "`{what}` has {} rows, expected {n} (one per coordinate)",
                    rows.len()
                ),
            );
            ok = false;
        }
        let mut data = Vec::new();
        for (i, r) in rows.iter().enumerate() {
            if r.entries.len() != cols {
                self.error(
                    r.span,
                    format!(
                        "row {} of `{what}` has {}, expected {cols} (one per {col_what})",
                        i + 1,
                        count(r.entries.len(), "entry", "entries")
                    ),
                );
                ok = false;
            }
            for e in &r.entries {
                match self.checked(e, allowed) {
                    Some(v) => data.push(v),
                    None => ok = false,
                }
            }
        }
        if !ok {
            return None;
        }
        Matrix::new(n, cols, data).ok()
    }

    fn energy_form(&mut self) {
        let ta = Allowed {
            classes: &[Class::Coordinate, Class::Velocity, Class::Time],
            what: "the kinetic energy",
        };
        let va = Allowed {
            classes: &[Class::Coordinate, Class::State, Class::Time],
            what: "the potential energy",
        };
        let da = Allowed {
            classes: &[
                Class::Coordinate,
                Class::Velocity,
                Class::State,
                Class::Time,
            ],
            what: "the dissipation function",
        };
        let qa = Allowed {
            classes: &[
                Class::Coordinate,
                Class::Velocity,
                Class::State,
                Class::Time,
                Class::Input,
            ],
            what: "a generalized force",
        };
        let zero = self.cas.zero();
        let t_section = self.find("kinetic_energy");
        let t = match t_section {
            Some(Section {
                kind: SectionKind::KineticEnergy(e),
                ..
            }) => self.checked(e, &ta),
            _ => {
                let span = self
                    .find("potential_energy")
                    .or(self.find("generalized_forces"))
                    .or(self.find("dissipation"))
                    .map_or(self.ast.name.span(), |s| s.keyword);
                self.error(span, "the energy form needs `kinetic_energy = ...;`");
                None
            }
        };
        let v = match self.find("potential_energy") {
            Some(Section {
                kind: SectionKind::PotentialEnergy(e),
                ..
            }) => self.checked(e, &va),
            _ => Some(zero),
        };
        let d = match self.find("dissipation") {
            Some(Section {
                kind: SectionKind::Dissipation(e),
                ..
            }) => self.checked(e, &da),
            _ => Some(zero),
        };
        let n = self.coordinates.len();
        let mut generalized = vec![zero; n];
        let mut generalized_ok = true;
        if let Some(Section {
            kind: SectionKind::GeneralizedForces(eqs),
            ..
        }) = self.find("generalized_forces")
        {
            let mut seen: HashMap<Symbol, Span> = HashMap::new();
            for eq in eqs {
                let c = self.coordinate_of(
                    &eq.lhs,
                    &HashMap::new(),
                    "the left side of a generalized force",
                );
                let rhs = self.checked(&eq.rhs, &qa);
                let (Some(c), Some(rhs)) = (c, rhs) else {
                    generalized_ok = false;
                    continue;
                };
                if self.class_of.get(&c) != Some(&Class::Coordinate) {
                    self.error(eq.lhs.span, format!("the left side of a generalized force must be a coordinate, and `{}` is not one", self.cas.symbol_name(c)));
                    generalized_ok = false;
                    continue;
                }
                if seen.insert(c, eq.lhs.span).is_some() {
                    self.error(
                        eq.lhs.span,
                        format!(
                            "duplicate generalized force for `{}`: write their sum once",
                            self.cas.symbol_name(c)
                        ),
                    );
                    generalized_ok = false;
                    continue;
                }
                if !self.affine_in_inputs(rhs, eq.rhs.span, "a generalized force")
                    || !self.input_coefficients_on_coordinates(rhs, eq.rhs.span)
                {
                    generalized_ok = false;
                    continue;
                }
                let i = self
                    .coordinates
                    .iter()
                    .position(|x| *x == c)
                    .expect("a coordinate");
                generalized[i] = rhs;
            }
        }
        let (Some(t), Some(v), Some(d)) = (t, v, d) else {
            return;
        };
        if !generalized_ok {
            return;
        }
        let coords = self.coordinates.clone();
        let vels = self.velocities.clone();
        let inputs = self.inputs.clone();
        let cas = &mut self.cas;
        let mut mass = Matrix::zeros(n, n, zero);
        let mut forces = Vec::with_capacity(n);
        let mut quadratic = true;
        let velocity_set: std::collections::HashSet<Symbol> = vels.iter().copied().collect();
        for i in 0..n {
            let dt_dv = cas.diff(t, vels[i]);
            for (j, vj) in vels.iter().enumerate() {
                let mij = cas.diff(dt_dv, *vj);
                if cas.depends_on_any(mij, &velocity_set) {
                    quadratic = false;
                }
                let mij = cas.simplify(mij);
                mass.set(i, j, mij);
            }
            let mut terms = vec![cas.diff(t, coords[i])];
            for j in 0..n {
                let g = cas.diff(dt_dv, coords[j]);
                let vj = cas.sym_expr(vels[j]);
                let gv = cas.mul2(g, vj);
                terms.push(cas.neg(gv));
            }
            let dtt = cas.diff(dt_dv, self.time);
            terms.push(cas.neg(dtt));
            let dv = cas.diff(v, coords[i]);
            terms.push(cas.neg(dv));
            let dd = cas.diff(d, vels[i]);
            terms.push(cas.neg(dd));
            let no_inputs: HashMap<Symbol, ExprId> = inputs.iter().map(|u| (*u, zero)).collect();
            terms.push(cas.substitute(generalized[i], &no_inputs));
            let qi = cas.add(&terms);
            forces.push(cas.simplify(qi));
        }
        if !quadratic {
            let span = t_section.map_or(self.ast.name.span(), |s| s.keyword);
            self.error(span, "the kinetic energy must be quadratic in the velocities (its Hessian, the mass matrix, may not depend on them)");
            return;
        }
        let mut b = Matrix::zeros(n, inputs.len(), zero);
        for (i, g) in generalized.iter().enumerate() {
            for (k, u) in inputs.iter().enumerate() {
                let bik = self.cas.diff(*g, *u);
                b.set(i, k, bik);
            }
        }
        self.mass_matrix = Some(mass);
        self.forces = forces;
        self.input_matrix = Some(b);
    }

    /// Inputs must enter linearly, with coefficients free of inputs.
    fn affine_in_inputs(&mut self, e: ExprId, span: Span, what: &str) -> bool {
        for u in self.inputs.clone() {
            let du = self.cas.diff(e, u);
            let bad = self.inputs.iter().any(|w| {
                let d2 = self.cas.diff(du, *w);
                !self.cas.is_zero(d2)
            });
            if bad {
                let name = self.cas.symbol_name(u).to_owned();
                let at = self.uses.get(&u).copied().unwrap_or(span);
                self.error(at, format!("the input `{name}` enters {what} nonlinearly: inputs must enter linearly (as B(y) u)"));
                return false;
            }
        }
        true
    }

    /// In a generalized force, each input's coefficient is an entry of B(y): it may depend
    /// on the coordinates (and parameters) only.
    fn input_coefficients_on_coordinates(&mut self, e: ExprId, span: Span) -> bool {
        for u in self.inputs.clone() {
            let du = self.cas.diff(e, u);
            for s in self.cas.free_symbols(du) {
                let class = self.class_of.get(&s).copied();
                if matches!(
                    class,
                    Some(Class::Velocity | Class::State | Class::Time | Class::Input)
                ) {
                    let at = self.uses.get(&s).copied().unwrap_or(span);
                    let input = self.cas.symbol_name(u).to_owned();
                    let by = self.cas.symbol_name(s).to_owned();
                    self.error(at, format!("the input `{input}` is multiplied by `{by}`, {}: in a generalized force an input's coefficient is an entry of B(y) and may depend on the coordinates only", class.map_or("a variable", Class::describe)));
                    return false;
                }
            }
        }
        true
    }

    fn lower_constraints(&mut self) {
        let Some(Section {
            kind: SectionKind::Constraints(cs),
            keyword,
        }) = self.find("constraints")
        else {
            return;
        };
        if self.coordinates.is_empty() {
            self.error(*keyword, "`constraints` needs `coordinates { ... }`");
            return;
        }
        let allowed = Allowed {
            classes: &[Class::Coordinate],
            what: "a geometric constraint (holonomic, c_g(y) = 0)",
        };
        for c in cs {
            if let Some(v) = self.checked(c, &allowed) {
                if self.cas.is_zero(v) {
                    self.error(c.span, "this constraint is identically zero");
                    continue;
                }
                self.constraints.push(v);
            }
        }
    }

    fn lower_dynamics(&mut self) {
        let states_section = self.find("states");
        let dynamics = match self.find("dynamics") {
            Some(Section {
                kind: SectionKind::Dynamics(eqs),
                keyword,
            }) => Some((eqs, *keyword)),
            _ => None,
        };
        let n = self.states.len();
        let Some((eqs, keyword)) = dynamics else {
            if let Some(s) = states_section
                && n > 0
            {
                self.error(
                    s.keyword,
                    "the states need `dynamics { der(w) = ..., ... }`",
                );
            }
            return;
        };
        if n == 0 && states_section.is_none() {
            self.error(keyword, "`dynamics` needs `states { ... }`");
            return;
        }
        let allowed = Allowed {
            classes: &[
                Class::Coordinate,
                Class::Velocity,
                Class::State,
                Class::Input,
                Class::Time,
            ],
            what: "a state's dynamics",
        };
        let zero = self.cas.zero();
        let mut rhs: Vec<Option<ExprId>> = vec![None; n];
        // States with an equation, even one whose right side has an error.
        let mut given = vec![false; n];
        for eq in eqs {
            let state = match &eq.lhs.kind {
                ExprKind::Call { func, args } if func == "der" && args.len() == 1 => {
                    let s = self.coordinate_of_state(&args[0]);
                    s.map(|s| (s, args[0].span))
                }
                _ => {
                    self.error(
                        eq.lhs.span,
                        "the left side of a dynamics equation must be `der(state)`",
                    );
                    None
                }
            };
            if let Some((s, _)) = state
                && let Some(i) = self.states.iter().position(|w| *w == s)
            {
                given[i] = true;
            }
            let value = self.checked(&eq.rhs, &allowed);
            let (Some((s, span)), Some(value)) = (state, value) else {
                continue;
            };
            if !self.affine_in_inputs(value, eq.rhs.span, "a state's dynamics") {
                continue;
            }
            let i = self.states.iter().position(|w| *w == s).expect("a state");
            if rhs[i].is_some() {
                self.error(
                    span,
                    format!("duplicate dynamics for `{}`", self.cas.symbol_name(s)),
                );
                continue;
            }
            rhs[i] = Some(value);
        }
        // One error per declaration with missing equations, at the declaration.
        let mut missing: BTreeMap<(usize, usize), (Span, Vec<String>)> = BTreeMap::new();
        for (i, g) in given.iter().enumerate() {
            if !g {
                let w = self.states[i];
                let span = self.declared_at.get(&w).copied().unwrap_or(keyword);
                let key = (span.start().line, span.start().column);
                let name = self.cas.symbol_name(w).to_owned();
                missing
                    .entry(key)
                    .or_insert((span, Vec::new()))
                    .1
                    .push(name);
            }
        }
        let complete = missing.is_empty() && rhs.iter().all(Option::is_some);
        for (_, (span, names)) in missing {
            self.error(
                span,
                format!(
                    "no `der(w) = ...` in `dynamics` for the state(s) {}",
                    names.join(", ")
                ),
            );
        }
        if !complete {
            return;
        }
        self.dynamics = rhs.into_iter().map(|r| r.unwrap_or(zero)).collect();
    }

    fn coordinate_of_state(&mut self, e: &Expr) -> Option<Symbol> {
        let s = match &e.kind {
            ExprKind::Name(n) => match self.names.get(&n.to_string()).cloned() {
                Some((
                    Entity::Variable {
                        symbols,
                        indexed: false,
                        ..
                    },
                    _,
                )) => Some(symbols[0]),
                _ => None,
            },
            ExprKind::Index { name, index } => self.indexed(name, index, &HashMap::new()),
            _ => None,
        };
        match s {
            Some(s) if self.class_of.get(&s) == Some(&Class::State) => Some(s),
            _ => {
                self.error(e.span, "the left side of a dynamics equation must be `der(w)` for a declared state `w`");
                None
            }
        }
    }

    fn lower_outputs(&mut self) {
        let section = self.find("outputs");
        let m = self.inputs.len();
        let bs: &[Binding] = match section {
            Some(Section {
                kind: SectionKind::Outputs(bs),
                ..
            }) => bs,
            _ => &[],
        };
        if bs.len() != m {
            let span = section.map_or(self.ast.name.span(), |s| s.keyword);
            self.error(span, format!("{} output(s) for {m} input(s): the servo-constraints method needs as many outputs as inputs", bs.len()));
        }
        let allowed = Allowed {
            classes: &[Class::Coordinate, Class::State],
            what: "an output (outputs are functions of the coordinates, z(y))",
        };
        for b in bs {
            if let Some(v) = self.checked(&b.value, &allowed) {
                self.outputs.push(Output {
                    name: b.name.to_string(),
                    expr: v,
                });
            }
        }
    }
}
