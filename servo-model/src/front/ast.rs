//! The spanned syntax tree of the DSL (DESIGN.md, "The DSL"), as written: names are not
//! resolved yet and expressions are not built. Lowering turns it into a `Model`.

use proc_macro2::{Ident, Span};
use servo_cas::Rational;

/// A `model Name { ... }` declaration.
#[derive(Debug, Clone)]
pub struct ModelAst {
    /// The model's name.
    pub name: Ident,
    /// The `///` doc comment lines before `model`.
    pub doc: Vec<String>,
    /// The sections, in source order.
    pub sections: Vec<Section>,
}

/// A name with its span, optionally declared with a size (`x[f]`).
#[derive(Debug, Clone)]
pub struct Declared {
    /// The name.
    pub name: Ident,
    /// The size expression of an indexed declaration, `f` in `x[f]`.
    pub size: Option<Expr>,
}

/// `name = expr`.
#[derive(Debug, Clone)]
pub struct Binding {
    /// The bound name.
    pub name: Ident,
    /// The value.
    pub value: Expr,
}

/// `lhs = expr` where the left side is an expression (`x[f] = F`, `der(w) = -w`).
#[derive(Debug, Clone)]
pub struct Equation {
    /// The left side.
    pub lhs: Expr,
    /// The right side.
    pub rhs: Expr,
}

/// One section of a model body; `keyword` is the span of the section's keyword.
#[derive(Debug, Clone)]
pub struct Section {
    /// The span of the keyword (`parameters`, `const`, …), for "duplicate section" errors.
    pub keyword: Span,
    /// What the section declares.
    pub kind: SectionKind,
}

/// The sections of DESIGN.md's table.
#[derive(Debug, Clone)]
pub enum SectionKind {
    /// `parameters { name = value, ... }`
    Parameters(Vec<Binding>),
    /// `const name = integer;`
    Const(Binding),
    /// `coordinates { x1, s1, x[f] }`
    Coordinates(Vec<Declared>),
    /// `inputs { F, ... }`
    Inputs(Vec<Declared>),
    /// `outputs { z = expr, ... }`
    Outputs(Vec<Binding>),
    /// `mass_matrix { [..], .. }`
    MassMatrix(Vec<Row>),
    /// `forces { .. }`
    Forces(Vec<Expr>),
    /// `input_matrix { [..], .. }`
    InputMatrix(Vec<Row>),
    /// `kinetic_energy = expr;`
    KineticEnergy(Expr),
    /// `potential_energy = expr;`
    PotentialEnergy(Expr),
    /// `dissipation = expr;`
    Dissipation(Expr),
    /// `generalized_forces { coord = expr, ... }`
    GeneralizedForces(Vec<Equation>),
    /// `constraints { expr(y), ... }`
    Constraints(Vec<Expr>),
    /// `states { w, ... }`
    States(Vec<Declared>),
    /// `dynamics { der(w) = expr, ... }`
    Dynamics(Vec<Equation>),
    /// `let name = expr;`
    Let(Binding),
    /// `point name { mass = m, position = (x, y[, z]) }`
    Point(Element),
    /// `body name { mass = m, inertia = .., position = (..), angle = .. | rotation = .. }`
    Body(Element),
    /// `gravity = (gx, gy[, gz]);`
    Gravity(Value),
}

/// A point or body: its name and its `key = value` fields, as written.
#[derive(Debug, Clone)]
pub struct Element {
    /// The element's name.
    pub name: Ident,
    /// The fields, in source order.
    pub fields: Vec<Field>,
}

/// `key = value` inside a point or body.
#[derive(Debug, Clone)]
pub struct Field {
    /// The field's name (`mass`, `inertia`, `position`, `angle`, `rotation`).
    pub key: Ident,
    /// Its value.
    pub value: Value,
}

/// A field's value: an expression, or a tuple `(a, b[, c])` of them.
#[derive(Debug, Clone)]
pub enum Value {
    /// One expression.
    Expr(Expr),
    /// `(a, b, ...)`, with the span of the parentheses.
    Tuple {
        /// The parentheses.
        span: Span,
        /// The entries.
        items: Vec<Expr>,
    },
}

impl Value {
    /// Where it is written.
    pub fn span(&self) -> Span {
        match self {
            Value::Expr(e) => e.span,
            Value::Tuple { span, .. } => *span,
        }
    }
}

impl SectionKind {
    /// The keyword that introduces the section.
    pub fn keyword(&self) -> &'static str {
        match self {
            SectionKind::Parameters(_) => "parameters",
            SectionKind::Const(_) => "const",
            SectionKind::Coordinates(_) => "coordinates",
            SectionKind::Inputs(_) => "inputs",
            SectionKind::Outputs(_) => "outputs",
            SectionKind::MassMatrix(_) => "mass_matrix",
            SectionKind::Forces(_) => "forces",
            SectionKind::InputMatrix(_) => "input_matrix",
            SectionKind::KineticEnergy(_) => "kinetic_energy",
            SectionKind::PotentialEnergy(_) => "potential_energy",
            SectionKind::Dissipation(_) => "dissipation",
            SectionKind::GeneralizedForces(_) => "generalized_forces",
            SectionKind::Constraints(_) => "constraints",
            SectionKind::States(_) => "states",
            SectionKind::Dynamics(_) => "dynamics",
            SectionKind::Let(_) => "let",
            SectionKind::Point(_) => "point",
            SectionKind::Body(_) => "body",
            SectionKind::Gravity(_) => "gravity",
        }
    }
}

/// One bracketed matrix row, `[a, b]`.
#[derive(Debug, Clone)]
pub struct Row {
    /// The bracket's span.
    pub span: Span,
    /// The entries.
    pub entries: Vec<Expr>,
}

/// An expression with the span of its first token.
#[derive(Debug, Clone)]
pub struct Expr {
    /// Where it starts.
    pub span: Span,
    /// What it is.
    pub kind: ExprKind,
}

/// Binary operators, by precedence: `^` > `* /` > `+ -`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

/// The expression forms of the DSL.
#[derive(Debug, Clone)]
pub enum ExprKind {
    /// An exact number (`0.5` is 1/2).
    Number(Rational),
    /// A name: parameter, coordinate, input, `let`, `const`, sum variable, `pi`, `t`.
    Name(Ident),
    /// `x[i]`.
    Index { name: Ident, index: Box<Expr> },
    /// `f(args)`: `sin cos tan exp ln sqrt abs der`.
    Call { func: Ident, args: Vec<Expr> },
    /// `sum(i in lo..=hi, body)`.
    Sum {
        var: Ident,
        lo: Box<Expr>,
        hi: Box<Expr>,
        body: Box<Expr>,
    },
    /// `-x`.
    Neg(Box<Expr>),
    /// `lhs op rhs`.
    Binary {
        op: BinOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
}
