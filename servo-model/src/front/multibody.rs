//! Points, bodies and gravity (DESIGN.md, "Multibody declarations"): each point or body adds
//! its kinetic energy to the energy form, and `gravity` adds the potential energy of all of
//! them.
//!
//! - `point p { mass = m, position = (x, y[, z]) }`: T += m/2 ‖ṙ‖².
//! - `body b { mass = m, inertia = J, position = (x, y), angle = φ }` (planar):
//!   T += m/2 ‖ṙ‖² + J/2 φ̇².
//! - `body b { mass = m, inertia = (Ixx, Iyy, Izz), position = (x, y, z), rotation = R }`
//!   (spatial, R a product of `rotx`, `roty`, `rotz`, principal inertias in body axes):
//!   T += m/2 ‖ṙ‖² + ½ ωᵀ I ω with ω from the skew matrix Rᵀ Ṙ (body axes).
//! - `gravity = g` (a 2- or 3-vector): V −= m g · r over the points and bodies.
//!
//! Velocities are total derivatives of the positions ([`Lowerer::total_derivative`]). A model
//! is planar or spatial throughout; every misuse is a spanned error.

use std::collections::HashMap;

use proc_macro2::Span;
use servo_cas::ExprId;

use super::ast::*;
use super::context::Class;
use super::lower::Lowerer;
use super::parser::closest;
use super::validate;

/// The energies the points and bodies add.
pub(super) struct Energies {
    /// Σ of their kinetic energies.
    pub(super) kinetic: ExprId,
    /// Their potential energy in the gravity field (zero without `gravity`).
    pub(super) potential: ExprId,
}

/// The fields a point or body may have.
const POINT_FIELDS: [&str; 2] = ["mass", "position"];
const BODY_FIELDS: [&str; 5] = ["mass", "inertia", "position", "angle", "rotation"];

/// The elementary rotations a `rotation` is a product of.
const ROTATIONS: [&str; 3] = ["rotx", "roty", "rotz"];

/// Planar (2) or spatial (3), and what made it so.
#[derive(Clone)]
struct Dimension {
    n: usize,
    what: String,
}

impl Lowerer<'_> {
    /// The energies of the model's points and bodies (zero if it declares none), or `None`
    /// after an error (reported).
    pub(super) fn multibody(&mut self) -> Option<Energies> {
        let zero = self.cx.cas.zero();
        let sections: Vec<&Section> = self.cx.ast.sections.iter().collect();
        let elements: Vec<(&Element, bool)> = sections
            .iter()
            .filter_map(|s| match &s.kind {
                SectionKind::Point(e) => Some((e, false)),
                SectionKind::Body(e) => Some((e, true)),
                _ => None,
            })
            .collect();
        let gravity = sections.iter().find_map(|s| match &s.kind {
            SectionKind::Gravity(v) => Some((v, s.keyword)),
            _ => None,
        });
        if elements.is_empty() {
            if let Some((_, keyword)) = gravity {
                self.cx.error(keyword, "`gravity` acts on points and bodies, and this model declares none: write the potential energy in `potential_energy` instead");
                return None;
            }
            return Some(Energies {
                kinetic: zero,
                potential: zero,
            });
        }
        let mut ok = self.element_names(&elements);
        let mut dimension: Option<Dimension> = None;
        let mut kinetic = Vec::new();
        // (mass, position) of every element, for gravity.
        let mut placed: Vec<(ExprId, Vec<ExprId>)> = Vec::new();
        for (e, is_body) in &elements {
            match self.element(e, *is_body, &mut dimension) {
                Some((t, mass, position)) => {
                    kinetic.push(t);
                    placed.push((mass, position));
                }
                None => ok = false,
            }
        }
        let mut potential = Vec::new();
        if let Some((value, _)) = gravity {
            match self.gravity(value, &mut dimension) {
                Some(g) => {
                    for (mass, position) in &placed {
                        for (gi, ri) in g.iter().zip(position) {
                            let minus_one = self.cx.cas.int(-1);
                            potential.push(self.cx.cas.mul(&[minus_one, *mass, *gi, *ri]));
                        }
                    }
                }
                None => ok = false,
            }
        }
        if !ok {
            return None;
        }
        Some(Energies {
            kinetic: self.cx.cas.add(&kinetic),
            potential: self.cx.cas.add(&potential),
        })
    }

    /// Every point and body has a name of its own: not another element's, not a declared
    /// one.
    fn element_names(&mut self, elements: &[(&Element, bool)]) -> bool {
        let mut ok = true;
        let mut seen: HashMap<String, Span> = HashMap::new();
        for (e, _) in elements {
            let name = e.name.to_string();
            if self.cx.scope.names.contains_key(&name) || seen.contains_key(&name) {
                self.cx.error(
                    e.name.span(),
                    format!("duplicate name `{name}`: already declared"),
                );
                ok = false;
            } else if matches!(name.as_str(), "pi" | "t") {
                self.cx.error(
                    e.name.span(),
                    format!(
                        "`{name}` is reserved (the constant pi or the time t): choose another name"
                    ),
                );
                ok = false;
            }
            seen.insert(name, e.name.span());
        }
        ok
    }

    /// One point or body: its kinetic energy, mass and position.
    fn element(
        &mut self,
        e: &Element,
        is_body: bool,
        dimension: &mut Option<Dimension>,
    ) -> Option<(ExprId, ExprId, Vec<ExprId>)> {
        let kind = if is_body { "body" } else { "point" };
        let allowed: &[&'static str] = if is_body { &BODY_FIELDS } else { &POINT_FIELDS };
        let fields = self.fields(e, kind, allowed)?;
        let need = |this: &mut Self, key: &str, what: &str| -> Option<&Field> {
            let f = fields.get(key).copied();
            if f.is_none() {
                this.cx.error(
                    e.name.span(),
                    format!("the {kind} `{}` needs `{key} = {what}`", e.name),
                );
            }
            f
        };
        let mass_field = need(self, "mass", "...");
        let position_field = need(self, "position", "(x, y) or (x, y, z)");
        let (mass_field, position_field) = (mass_field?, position_field?);
        let mass = self.scalar(mass_field, &validate::ELEMENT_CONSTANT)?;
        let position = self.tuple(position_field, &validate::ELEMENT_MOTION)?;
        let n = position.len();
        if !(n == 2 || n == 3) {
            self.cx.error(
                position_field.value.span(),
                format!("a position is `(x, y)` (planar) or `(x, y, z)` (spatial), and this one has {n} entries"),
            );
            return None;
        }
        self.same_dimension(
            dimension,
            Dimension {
                n,
                what: format!("the position of `{}`", e.name),
            },
            position_field.value.span(),
        )?;
        // m/2 ‖ṙ‖².
        let mut terms = Vec::new();
        for (r, item) in position.iter().zip(position_items(position_field)) {
            let v = self.total_derivative_of_motion(*r, item.span)?;
            terms.push(self.square(v));
        }
        let half = self.cx.cas.rational(1, 2);
        let speed2 = self.cx.cas.add(&terms);
        let mut kinetic = vec![self.cx.cas.mul(&[half, mass, speed2])];
        let mut moves = position.iter().any(|r| self.depends_on_a_coordinate(*r));
        if is_body {
            let inertia_field = need(
                self,
                "inertia",
                if n == 2 { "J" } else { "(Ixx, Iyy, Izz)" },
            )?;
            if n == 2 {
                if let Some(r) = fields.get("rotation") {
                    self.cx.error(r.key.span(), format!("`rotation` is for spatial bodies (position `(x, y, z)`); the planar body `{}` turns by `angle = ...`", e.name));
                    return None;
                }
                let angle_field = need(self, "angle", "...")?;
                let inertia = self.scalar(inertia_field, &validate::ELEMENT_CONSTANT)?;
                let angle = self.scalar(angle_field, &validate::ELEMENT_MOTION)?;
                moves |= self.depends_on_a_coordinate(angle);
                let w = self.total_derivative_of_motion(angle, angle_field.value.span())?;
                let w2 = self.square(w);
                kinetic.push(self.cx.cas.mul(&[half, inertia, w2]));
            } else {
                if let Some(a) = fields.get("angle") {
                    self.cx.error(a.key.span(), format!("`angle` is for planar bodies (position `(x, y)`); the spatial body `{}` turns by `rotation = rotz(..) * roty(..) * rotx(..)`", e.name));
                    return None;
                }
                let rotation_field = need(self, "rotation", "rotz(..) * roty(..) * rotx(..)")?;
                let inertia = self.tuple(inertia_field, &validate::ELEMENT_CONSTANT)?;
                if inertia.len() != 3 {
                    self.cx.error(
                        inertia_field.value.span(),
                        format!("a spatial body's inertia is its principal moments `(Ixx, Iyy, Izz)` in body axes, and this one has {} entries", inertia.len()),
                    );
                    return None;
                }
                let Value::Expr(rotation) = &rotation_field.value else {
                    self.cx.error(rotation_field.value.span(), "a rotation is a product of `rotx(..)`, `roty(..)` and `rotz(..)`, not a tuple");
                    return None;
                };
                let (r, angles) = self.rotation(rotation)?;
                moves |= angles.iter().any(|a| self.depends_on_a_coordinate(*a));
                let omega = self.angular_velocity(&r, rotation.span)?;
                for (i, w) in inertia.iter().zip(omega) {
                    let w2 = self.square(w);
                    kinetic.push(self.cx.cas.mul(&[half, *i, w2]));
                }
            }
        }
        if !moves {
            self.cx.error(
                e.name.span(),
                format!("the {kind} `{}` never moves: its position{} involve no coordinate, so it adds nothing to the equations of motion", e.name, if is_body { " and orientation" } else { "" }),
            );
            return None;
        }
        Some((self.cx.cas.add(&kinetic), mass, position))
    }

    /// The fields of `e` by name; unknown and duplicate fields are errors.
    fn fields<'f>(
        &mut self,
        e: &'f Element,
        kind: &str,
        allowed: &[&'static str],
    ) -> Option<HashMap<&'static str, &'f Field>> {
        let mut out: HashMap<&'static str, &'f Field> = HashMap::new();
        let mut ok = true;
        for f in &e.fields {
            let key = f.key.to_string();
            let Some(known) = allowed.iter().copied().find(|k| *k == key) else {
                let hint = closest(&key, allowed)
                    .map(|c| format!(" (did you mean `{c}`?)"))
                    .unwrap_or_default();
                self.cx.error(
                    f.key.span(),
                    format!(
                        "unknown field `{key}` of a {kind}{hint}: a {kind} has {}",
                        allowed.join(", ")
                    ),
                );
                ok = false;
                continue;
            };
            if out.insert(known, f).is_some() {
                self.cx.error(
                    f.key.span(),
                    format!("duplicate field `{key}` in the {kind} `{}`", e.name),
                );
                ok = false;
            }
        }
        ok.then_some(out)
    }

    /// A field that is one expression.
    fn scalar(&mut self, f: &Field, allowed: &validate::Allowed) -> Option<ExprId> {
        match &f.value {
            Value::Expr(e) => self.checked(e, allowed),
            Value::Tuple { span, .. } => {
                self.cx
                    .error(*span, format!("`{}` is one value, not a tuple", f.key));
                None
            }
        }
    }

    /// A field that is a tuple.
    fn tuple(&mut self, f: &Field, allowed: &validate::Allowed) -> Option<Vec<ExprId>> {
        match &f.value {
            Value::Tuple { items, .. } => {
                let mut out = Vec::new();
                for item in items {
                    out.push(self.checked(item, allowed));
                }
                out.into_iter().collect()
            }
            Value::Expr(e) => {
                self.cx.error(
                    e.span,
                    format!("`{}` is a tuple, `(x, y)` or `(x, y, z)`", f.key),
                );
                None
            }
        }
    }

    /// The model is planar or spatial throughout: `this` (written at `span`) has the
    /// dimension of the first position or gravity.
    fn same_dimension(
        &mut self,
        dimension: &mut Option<Dimension>,
        this: Dimension,
        span: Span,
    ) -> Option<()> {
        match dimension {
            None => {
                *dimension = Some(this);
                Some(())
            }
            Some(d) if d.n == this.n => Some(()),
            Some(d) => {
                let name = |n| if n == 2 { "planar" } else { "spatial" };
                let msg = format!(
                    "{} is {} ({} entries), but the model is {}: {} has {} entries",
                    this.what,
                    name(this.n),
                    this.n,
                    name(d.n),
                    d.what,
                    d.n
                );
                self.cx.error(span, msg);
                None
            }
        }
    }

    /// The gravity vector, of the model's dimension.
    fn gravity(&mut self, value: &Value, dimension: &mut Option<Dimension>) -> Option<Vec<ExprId>> {
        let Value::Tuple { items, span } = value else {
            self.cx.error(
                value.span(),
                "`gravity` is a vector, `(gx, gy)` or `(gx, gy, gz)`",
            );
            return None;
        };
        let mut g = Vec::new();
        for item in items {
            g.push(self.checked(item, &validate::ELEMENT_CONSTANT));
        }
        let g: Vec<ExprId> = g.into_iter().collect::<Option<_>>()?;
        self.same_dimension(
            dimension,
            Dimension {
                n: g.len(),
                what: "`gravity`".into(),
            },
            *span,
        )?;
        Some(g)
    }

    /// R and the angles of `rotx(..) * roty(..) * rotz(..)` (any order, any number of
    /// factors).
    fn rotation(&mut self, e: &Expr) -> Option<([[ExprId; 3]; 3], Vec<ExprId>)> {
        let mut factors = Vec::new();
        flatten_product(e, &mut factors);
        let one = self.cx.cas.one();
        let zero = self.cx.cas.zero();
        let mut r = [[zero; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            row[i] = one;
        }
        let mut angles = Vec::new();
        for f in factors {
            let ExprKind::Call { func, args } = &f.kind else {
                self.cx.error(
                    f.span,
                    "a rotation is a product of `rotx(..)`, `roty(..)` and `rotz(..)`",
                );
                return None;
            };
            let name = func.to_string();
            let Some(axis) = ROTATIONS.iter().position(|k| *k == name) else {
                let hint = closest(&name, &ROTATIONS)
                    .map(|c| format!(" (did you mean `{c}`?)"))
                    .unwrap_or_default();
                self.cx.error(func.span(), format!("a rotation is a product of `rotx(..)`, `roty(..)` and `rotz(..)`, and `{name}` is none of them{hint}"));
                return None;
            };
            if args.len() != 1 {
                self.cx.error(
                    f.span,
                    format!("`{name}` takes one angle, found {}", args.len()),
                );
                return None;
            }
            let angle = self.checked(&args[0], &validate::ELEMENT_MOTION)?;
            angles.push(angle);
            let elementary = self.elementary_rotation(axis, angle);
            r = self.matmul(&r, &elementary);
        }
        Some((r, angles))
    }

    /// The rotation by `angle` about axis x (0), y (1) or z (2).
    fn elementary_rotation(&mut self, axis: usize, angle: ExprId) -> [[ExprId; 3]; 3] {
        let cas = &mut self.cx.cas;
        let (c, s) = (cas.cos(angle), cas.sin(angle));
        let ms = cas.neg(s);
        let (one, zero) = (cas.one(), cas.zero());
        match axis {
            0 => [[one, zero, zero], [zero, c, ms], [zero, s, c]],
            1 => [[c, zero, s], [zero, one, zero], [ms, zero, c]],
            _ => [[c, ms, zero], [s, c, zero], [zero, zero, one]],
        }
    }

    fn matmul(&mut self, a: &[[ExprId; 3]; 3], b: &[[ExprId; 3]; 3]) -> [[ExprId; 3]; 3] {
        let zero = self.cx.cas.zero();
        let mut out = [[zero; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let terms: Vec<ExprId> = (0..3)
                    .map(|k| self.cx.cas.mul(&[a[i][k], b[k][j]]))
                    .collect();
                out[i][j] = self.cx.cas.add(&terms);
            }
        }
        out
    }

    /// ω in body axes: the axial vector of the skew matrix Rᵀ Ṙ.
    fn angular_velocity(&mut self, r: &[[ExprId; 3]; 3], span: Span) -> Option<[ExprId; 3]> {
        let zero = self.cx.cas.zero();
        let mut rdot = [[zero; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rdot[i][j] = self.total_derivative_of_motion(r[i][j], span)?;
            }
        }
        let mut rt = [[zero; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rt[i][j] = r[j][i];
            }
        }
        let w = self.matmul(&rt, &rdot);
        Some([w[2][1], w[0][2], w[1][0]])
    }

    /// The total derivative of a position or angle (already checked to be a function of the
    /// coordinates and `t`); zero where it is constant.
    fn total_derivative_of_motion(&mut self, x: ExprId, span: Span) -> Option<ExprId> {
        if !self
            .cx
            .cas
            .free_symbols(x)
            .iter()
            .any(|s| self.is_varying(*s))
        {
            return Some(self.cx.cas.zero());
        }
        self.total_derivative(x, span, span)
    }

    fn square(&mut self, x: ExprId) -> ExprId {
        let two = self.cx.cas.int(2);
        self.cx.cas.pow(x, two)
    }

    /// A coordinate or the time.
    fn is_varying(&self, s: servo_cas::Symbol) -> bool {
        matches!(
            self.cx.scope.class_of.get(&s),
            Some(Class::Coordinate | Class::Time)
        )
    }

    fn depends_on_a_coordinate(&self, x: ExprId) -> bool {
        self.cx
            .cas
            .free_symbols(x)
            .iter()
            .any(|s| self.cx.scope.class_of.get(s) == Some(&Class::Coordinate))
    }
}

/// The entries of a tuple field (for spans).
fn position_items(f: &Field) -> Vec<&Expr> {
    match &f.value {
        Value::Tuple { items, .. } => items.iter().collect(),
        Value::Expr(e) => vec![e],
    }
}

/// The factors of `a * b * c`.
fn flatten_product<'e>(e: &'e Expr, out: &mut Vec<&'e Expr>) {
    match &e.kind {
        ExprKind::Binary {
            op: BinOp::Mul,
            lhs,
            rhs,
        } => {
            flatten_product(lhs, out);
            flatten_product(rhs, out);
        }
        _ => out.push(e),
    }
}
