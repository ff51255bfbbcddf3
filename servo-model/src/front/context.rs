//! What the parts of the lowering share: the model's AST, the arena, the errors found, the
//! names declared ([`Scope`]) and the first use of each symbol in the expression being
//! lowered. The declarations ([`super::scope`]), constant evaluation ([`super::constant`]),
//! the `let` bookkeeping ([`super::lets`]) and the rules ([`super::validate`]) work on it;
//! the lowering of expressions and sections ([`super::lower`]) drives them.

use std::collections::{BTreeMap, HashMap};

use proc_macro2::Span;
use servo_cas::{Cas, Symbol};

use super::ast::{ModelAst, Section};
use crate::diagnostic::Diagnostics;
use crate::model::Parameter;

/// What a declared name stands for.
#[derive(Debug, Clone)]
pub(super) enum Entity {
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
pub(super) enum Class {
    Coordinate,
    Velocity,
    State,
    Input,
    Time,
}

impl Class {
    pub(super) fn describe(self) -> &'static str {
        match self {
            Class::Coordinate => "a coordinate",
            Class::Velocity => "a velocity",
            Class::State => "a state",
            Class::Input => "an input",
            Class::Time => "the time `t`",
        }
    }
}

/// Everything the declarations define.
#[derive(Default)]
pub(super) struct Scope {
    /// Every declared name, with what it is and where it was declared.
    pub(super) names: HashMap<String, (Entity, Span)>,
    /// Class of every variable symbol (velocities and `t` included).
    pub(super) class_of: HashMap<Symbol, Class>,
    /// Coordinate symbol → velocity symbol.
    pub(super) velocity_of: HashMap<Symbol, Symbol>,
    /// Where each variable symbol was declared.
    pub(super) declared_at: HashMap<Symbol, Span>,
    /// A coordinate declaration failed: the equations of motion are not checked.
    pub(super) poisoned_coordinates: bool,
    /// An input declaration failed: the number of inputs is not checked.
    pub(super) poisoned_inputs: bool,
    /// A state declaration failed (`states { w, w }`): a second equation for a state is
    /// then the one mistake again, not another.
    pub(super) poisoned_states: bool,
    pub(super) coordinates: Vec<Symbol>,
    pub(super) velocities: Vec<Symbol>,
    pub(super) states: Vec<Symbol>,
    pub(super) inputs: Vec<Symbol>,
}

impl Scope {
    /// The class of a variable symbol; `None` for parameters.
    pub(super) fn class(&self, s: Symbol) -> Option<Class> {
        self.class_of.get(&s).copied()
    }
}

/// The shared state of one model's lowering.
pub(super) struct Context<'a> {
    pub(super) ast: &'a ModelAst,
    pub(super) cas: Cas,
    pub(super) diags: Diagnostics,
    /// What the declarations define.
    pub(super) scope: Scope,
    pub(super) parameters: Vec<Parameter>,
    pub(super) consts: Vec<(String, i64)>,
    /// First use of each symbol in the expression being lowered, for pointed errors.
    pub(super) uses: BTreeMap<Symbol, Span>,
}

impl<'a> Context<'a> {
    pub(super) fn new(ast: &'a ModelAst, cas: Cas) -> Context<'a> {
        Context {
            ast,
            cas,
            diags: Diagnostics::default(),
            scope: Scope::default(),
            parameters: Vec::new(),
            consts: Vec::new(),
            uses: BTreeMap::new(),
        }
    }

    pub(super) fn error(&mut self, span: Span, msg: impl Into<String>) {
        // Past the work budget the derivatives are undefined, and the checks on them (inputs
        // entering linearly, …) would report follow-on errors: only the budget is reported.
        if !self.cas.over_budget() {
            self.diags.push(span, msg);
        }
    }

    pub(super) fn sections(&self) -> impl Iterator<Item = &'a Section> + 'a {
        self.ast.sections.iter()
    }

    /// The section introduced by `keyword`, if the model has one.
    pub(super) fn find(&self, keyword: &str) -> Option<&'a Section> {
        self.ast
            .sections
            .iter()
            .find(|s| s.kind.keyword() == keyword)
    }
}
