//! Validation: the rules of DESIGN.md that make a lowered model valid (see `crate::model`),
//! checked on each expression as it is lowered, where the spans of its names are still
//! known. Which variables each section may read is one table ([`Allowed`] constants); the
//! input rules (inputs enter linearly, their coefficients in a generalized force depend on
//! the coordinates only) and the section-level rules (no duplicate sections) follow.

use std::collections::HashMap;

use proc_macro2::Span;
use servo_cas::ExprId;

use super::context::{Class, Context};

/// Where a section's expressions may reach, and what to say when they reach further.
pub(super) struct Allowed {
    pub(super) classes: &'static [Class],
    pub(super) what: &'static str,
}

use Class::{Coordinate, Input, State, Time, Velocity};

pub(super) const MASS_MATRIX: Allowed = Allowed {
    classes: &[Coordinate, Time],
    what: "the mass matrix",
};
pub(super) const FORCES: Allowed = Allowed {
    classes: &[Coordinate, Velocity, State, Time],
    what: "the forces (inputs enter through `input_matrix`)",
};
pub(super) const INPUT_MATRIX: Allowed = Allowed {
    classes: &[Coordinate],
    what: "the input matrix",
};
pub(super) const KINETIC_ENERGY: Allowed = Allowed {
    classes: &[Coordinate, Velocity, Time],
    what: "the kinetic energy",
};
pub(super) const POTENTIAL_ENERGY: Allowed = Allowed {
    classes: &[Coordinate, State, Time],
    what: "the potential energy",
};
pub(super) const DISSIPATION: Allowed = Allowed {
    classes: &[Coordinate, Velocity, State, Time],
    what: "the dissipation function",
};
pub(super) const GENERALIZED_FORCE: Allowed = Allowed {
    classes: &[Coordinate, Velocity, State, Time, Input],
    what: "a generalized force",
};
pub(super) const CONSTRAINT: Allowed = Allowed {
    classes: &[Coordinate],
    what: "a geometric constraint (holonomic, c_g(y) = 0)",
};
pub(super) const DYNAMICS: Allowed = Allowed {
    classes: &[Coordinate, Velocity, State, Input, Time],
    what: "a state's dynamics",
};
pub(super) const ELEMENT_CONSTANT: Allowed = Allowed {
    classes: &[],
    what: "a mass, an inertia or gravity (constants: numbers and parameters)",
};
pub(super) const ELEMENT_MOTION: Allowed = Allowed {
    classes: &[Coordinate, Time],
    what: "a position or an orientation (functions of the coordinates and `t`)",
};
pub(super) const OUTPUT: Allowed = Allowed {
    classes: &[Coordinate, State],
    what: "an output (outputs are functions of the coordinates, z(y))",
};

impl Context<'_> {
    /// Each section at most once (`const`, `let`, `point` and `body` may repeat).
    pub(super) fn check_duplicate_sections(&mut self) {
        let mut seen: HashMap<&'static str, Span> = HashMap::new();
        for s in self.sections() {
            let k = s.kind.keyword();
            if matches!(k, "const" | "let" | "point" | "body") {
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

    /// `v` reaches only the classes `allowed` lets it read; an error at the first use of each
    /// variable that it may not.
    pub(super) fn check_allowed(&mut self, v: ExprId, allowed: &Allowed) {
        let mut bad: Vec<(Span, String)> = Vec::new();
        for s in self.cas.free_symbols(v) {
            let Some(class) = self.scope.class(s) else {
                continue; // a parameter
            };
            if !allowed.classes.contains(&class) {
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

    /// Inputs must enter linearly, with coefficients free of inputs.
    pub(super) fn affine_in_inputs(&mut self, e: ExprId, span: Span, what: &str) -> bool {
        for u in self.scope.inputs.clone() {
            let du = self.cas.diff(e, u);
            let bad = self.scope.inputs.iter().any(|w| {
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
    pub(super) fn input_coefficients_on_coordinates(&mut self, e: ExprId, span: Span) -> bool {
        for u in self.scope.inputs.clone() {
            let du = self.cas.diff(e, u);
            for s in self.cas.free_symbols(du) {
                let class = self.scope.class(s);
                if matches!(class, Some(Velocity | State | Time | Input)) {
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
}
