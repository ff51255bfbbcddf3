//! The declarations: consts, parameters, coordinates, inputs and states enter the
//! [`Scope`](super::context::Scope), each name once, reserved names and sizes checked.

use std::collections::{HashMap, HashSet};

use proc_macro2::Span;
use servo_runtime::FormulationKind;

use super::ast::{Declared, ModelAst, SectionKind};
use super::constant::{FUNCTIONS, constant};
use super::context::{Class, Context, Entity};
use super::limits::{MAX_DIMENSION, MAX_SIZE};
use crate::model::Parameter;

/// Rust's keywords (strict and reserved, 2024 edition): the model's name and its parameters'
/// names become Rust identifiers of the generated code (the struct and its fields).
const RUST_KEYWORDS: [&str; 52] = [
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut",
    "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "type",
    "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "try", "typeof", "unsized", "virtual", "yield",
];

/// Whether `name` is a Rust keyword (so it cannot name a generated item or field).
pub(crate) fn is_rust_keyword(name: &str) -> bool {
    RUST_KEYWORDS.contains(&name)
}

/// The suffix of a formulation's generated type (`MassOnCar` + `Original`). Not `Extended`
/// for the extended form: `MassOnCar` + `Extended` is the model `MassOnCarExtended`.
pub(crate) fn formulation_type_suffix(kind: FormulationKind) -> &'static str {
    match kind {
        FormulationKind::Original => "Original",
        FormulationKind::Projected => "Projected",
        FormulationKind::Substituted => "Substituted",
        FormulationKind::Extended => "Index1",
        FormulationKind::Forward => "Forward",
    }
}

/// The types the code of model `model` defines, each with what it is: the parameter struct
/// (`model` itself) and one per formulation (`<model>Original`, …), whether the model has
/// that formulation or not (the stand-ins of a failed model define them all).
pub(crate) fn generated_types(model: &str) -> Vec<(String, String)> {
    let mut types = vec![(
        model.to_owned(),
        format!("the parameter struct of `{model}`"),
    )];
    types.extend(FormulationKind::ALL.into_iter().map(|kind| {
        (
            format!("{model}{}", formulation_type_suffix(kind)),
            format!("the {} formulation of `{model}`", kind.as_str()),
        )
    }));
    types
}

/// The associated constants every generated model type has: a `const` whose upper-case name
/// is one of them would be defined twice.
const GENERATED_CONSTANTS: [&str; 7] = [
    "COORDINATES",
    "STATES",
    "INPUTS",
    "OUTPUTS",
    "MULTIPLIERS",
    "ANALYSIS",
    "SOURCE",
];

/// The columns `servo solve` writes next to the model's own names (DESIGN.md, the solve CSV:
/// `t` first, the multipliers `lambda1`, … where there are geometric constraints, and these):
/// a declared name of one of them would head a second column of that name, and the CSV
/// readers (`servo simulate`, `--traj z=@run.csv`) refuse duplicate columns. `t` is reserved
/// anyway (the time), the multipliers by `Lowerer::check_multiplier_names`.
pub const SOLVE_COLUMNS: [&str; 3] = ["newton_iterations", "residual_norm", "condition_number"];

impl Context<'_> {
    /// Declare `name`; false (and an error) if it is taken or reserved. A reserved name is
    /// still entered, poisoned, so that its uses add no "unknown name" errors. A name of a
    /// solve column ([`SOLVE_COLUMNS`]) is an error but declared as usual (true), so that the
    /// rest of the model is checked as written.
    pub(super) fn declare(&mut self, name: &str, entity: Entity, span: Span) -> bool {
        if matches!(name, "pi" | "t") || FUNCTIONS.contains(&name) {
            self.error(
                span,
                format!("`{name}` is reserved (the constant pi, the time t, or a function): choose another name"),
            );
            self.scope
                .names
                .entry(name.to_owned())
                .or_insert((Entity::Poisoned, span));
            return false;
        }
        if self.scope.names.contains_key(name) {
            self.error(
                span,
                format!("duplicate name `{name}`: it is already declared in this model"),
            );
            return false;
        }
        if SOLVE_COLUMNS.contains(&name) {
            self.error(
                span,
                format!("`{name}` is reserved (`servo solve` writes a column `{name}` next to the model's names): choose another name"),
            );
        }
        self.scope.names.insert(name.to_owned(), (entity, span));
        true
    }

    pub(super) fn declare_consts(&mut self, overrides: &HashMap<String, i64>) {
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
            let upper = name.to_uppercase();
            let clash = GENERATED_CONSTANTS.contains(&upper.as_str()).then(|| {
                format!("`const {name}` would be the generated constant `{upper}`, which every model type already has: choose another name")
            }).or_else(|| {
                self.consts
                    .iter()
                    .find(|(other, _)| other.to_uppercase() == upper)
                    .map(|(other, _)| format!("`const {name}` and `const {other}` would both be the generated constant `{upper}`: choose another name"))
            });
            if let Some(message) = clash {
                self.error(b.name.span(), message);
                self.declare(&name, Entity::Poisoned, b.name.span());
                continue;
            }
            let overridden = overrides.contains_key(&name);
            match value {
                Some(v) if (0..=MAX_SIZE).contains(&v) => {
                    if self.declare(&name, Entity::Const(v), b.name.span()) {
                        self.consts.push((name, v));
                    }
                }
                Some(v) => {
                    let what = if overridden {
                        format!("`const {name}` is overridden to {v}")
                    } else {
                        format!("`const {name}` is {v}")
                    };
                    self.error(
                        b.value.span,
                        format!("{what}: sizes must lie in 0..={MAX_SIZE}"),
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
                    "`const {k}` is overridden (`--const {k}=…`, or `const {k} = …` in `servo_model!`), but model `{}` declares no `const {k}`: {hint}",
                    self.ast.name
                ),
            );
        }
    }

    pub(super) fn declare_parameters(&mut self) {
        for s in self.sections() {
            let SectionKind::Parameters(bs) = &s.kind else {
                continue;
            };
            for b in bs {
                let name = b.name.to_string();
                if is_rust_keyword(&name) {
                    self.error(
                        b.name.span(),
                        format!("`{name}` is a Rust keyword, and every parameter is a field of the generated struct: choose another name"),
                    );
                    self.declare(&name, Entity::Poisoned, b.name.span());
                    continue;
                }
                let mut value = constant(&mut self.cas, &b.value, &mut self.diags);
                // Defined but not a real number (`sqrt(-4)`) or beyond f64 (`10^400`): the
                // analysis, the tape and the generated `Default` need a finite value, as
                // `--param` does (`Model::with_parameters`).
                if let Some(v) = value
                    && !self.cas.eval_constant(v).is_some_and(f64::is_finite)
                {
                    let printed = self.cas.print(v);
                    let shown = if printed.len() <= 40 {
                        format!(", `{printed}`,")
                    } else {
                        String::new()
                    };
                    self.error(
                        b.name.span(),
                        format!("the value of the parameter `{name}`{shown} is not a finite number (a parameter is a real number within the range of f64)"),
                    );
                    value = None;
                }
                let symbol = self.cas.symbol(&name);
                if self.declare(&name, Entity::Parameter(symbol), b.name.span())
                    && let Some(value) = value
                {
                    self.parameters.push(Parameter {
                        name,
                        symbol,
                        value,
                    });
                }
            }
        }
    }

    pub(super) fn declare_variables(&mut self, ds: &[Declared], class: Class) {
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
                    if !self.dimension_ok(&name, n as usize, size.span, class) {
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
            if d.size.is_none() && !self.dimension_ok(&name, 1, d.name.span(), class) {
                self.poison(&name, d.name.span(), class);
                continue;
            }
            if !self.declare(
                &name,
                Entity::Variable {
                    symbols: symbols.clone(),
                    indexed,
                },
                d.name.span(),
            ) {
                // A duplicate or reserved name (already reported): the variable is missing
                // from its section, so the sizes that count it are not checked either.
                self.mark_poisoned(class);
                continue;
            }
            for s in symbols {
                let scope = &mut self.scope;
                scope.class_of.insert(s, class);
                scope.declared_at.insert(s, d.name.span());
                match class {
                    Class::Coordinate => {
                        let v = self
                            .cas
                            .symbol(&format!("der({})", self.cas.symbol_name(s).to_owned()));
                        scope.class_of.insert(v, Class::Velocity);
                        scope.velocity_of.insert(s, v);
                        scope.coordinates.push(s);
                        scope.velocities.push(v);
                    }
                    Class::Input => scope.inputs.push(s),
                    Class::State => scope.states.push(s),
                    _ => {}
                }
            }
        }
    }

    /// Whether declaring `n` more variables of `class` keeps the model within
    /// [`MAX_DIMENSION`]; an error at `span` if not.
    fn dimension_ok(&mut self, name: &str, n: usize, span: Span, class: Class) -> bool {
        let (have, what) = match class {
            Class::Coordinate | Class::State => (
                self.scope.coordinates.len() + self.scope.states.len(),
                "coordinates and states",
            ),
            Class::Input => (self.scope.inputs.len(), "inputs"),
            _ => return true,
        };
        if have + n <= MAX_DIMENSION {
            return true;
        }
        self.error(
            span,
            format!(
                "`{name}` makes {} {what}, more than the {MAX_DIMENSION} the compiler accepts (the equations of motion and the analysis grow like a high power of the dimension)",
                have + n
            ),
        );
        false
    }

    /// A variable whose declaration failed: known, silent on use.
    fn poison(&mut self, name: &str, span: Span, class: Class) {
        self.declare(name, Entity::Poisoned, span);
        self.mark_poisoned(class);
    }

    /// A declaration of `class` failed, so the variables of that class are not all known:
    /// the checks that count them (the shapes of `mass_matrix`, `forces`, `input_matrix`,
    /// as many outputs as inputs) would only repeat the one mistake.
    fn mark_poisoned(&mut self, class: Class) {
        match class {
            Class::Coordinate => self.scope.poisoned_coordinates = true,
            Class::Input => self.scope.poisoned_inputs = true,
            Class::State => self.scope.poisoned_states = true,
            _ => {}
        }
    }
}

/// The first model before `asts[i]` whose generated code would define a type that
/// `asts[i]`'s also defines (`M`'s original formulation `MOriginal` and the model
/// `MOriginal`): its index, and the message for `asts[i]`. Models of one name are reported
/// as such by the caller.
pub(crate) fn type_clash(asts: &[ModelAst], i: usize) -> Option<(usize, String)> {
    let name = asts[i].name.to_string();
    let ours = generated_types(&name);
    asts[..i].iter().enumerate().find_map(|(j, other)| {
        let other_name = other.name.to_string();
        if other_name == name {
            return None;
        }
        let theirs = generated_types(&other_name);
        let (ty, mine) = ours
            .iter()
            .find(|(ty, _)| theirs.iter().any(|(t, _)| t == ty))?;
        let (_, its) = theirs.iter().find(|(t, _)| t == ty)?;
        let at = other.name.span().start();
        Some((
            j,
            format!(
                "model `{name}` and model `{other_name}` (line {}, column {}) would both define the type `{ty}` in the generated code: it is {mine} and {its}; rename one of the models",
                at.line,
                at.column + 1
            ),
        ))
    })
}
