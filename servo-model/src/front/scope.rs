//! The declarations: consts, parameters, coordinates, inputs and states enter the
//! [`Scope`](super::context::Scope), each name once, reserved names and sizes checked.

use std::collections::{HashMap, HashSet};

use proc_macro2::Span;

use super::ast::{Declared, SectionKind};
use super::constant::{FUNCTIONS, constant};
use super::context::{Class, Context, Entity};
use super::limits::{MAX_DIMENSION, MAX_SIZE};
use crate::model::Parameter;

impl Context<'_> {
    /// Declare `name`; false (and an error) if it is taken or reserved.
    pub(super) fn declare(&mut self, name: &str, entity: Entity, span: Span) -> bool {
        if matches!(name, "pi" | "t") || FUNCTIONS.contains(&name) {
            self.error(
                span,
                format!("`{name}` is reserved (the constant pi, the time t, or a function): choose another name"),
            );
            return false;
        }
        if self.scope.names.contains_key(name) {
            self.error(
                span,
                format!("duplicate name `{name}`: it is already declared in this model"),
            );
            return false;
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

    pub(super) fn declare_parameters(&mut self) {
        for s in self.sections() {
            let SectionKind::Parameters(bs) = &s.kind else {
                continue;
            };
            for b in bs {
                let name = b.name.to_string();
                let value = constant(&mut self.cas, &b.value, &mut self.diags);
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
        if self.declare(name, Entity::Poisoned, span) {
            match class {
                Class::Coordinate => self.scope.poisoned_coordinates = true,
                Class::Input => self.scope.poisoned_inputs = true,
                _ => {}
            }
        }
    }
}
