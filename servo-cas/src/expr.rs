//! Expression nodes: what the arena stores.

use crate::number::Rational;

/// An interned expression. Two ids are equal exactly when the expressions are structurally
/// equal in canonical form (hash-consing), so equality is a comparison of integers.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct ExprId(pub(crate) u32);

impl ExprId {
    /// The position of the node in its arena; children always have smaller indices.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// An interned symbol name.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct Symbol(pub(crate) u32);

/// The elementary functions of one argument. `sqrt` is not here: it is the power `x^(1/2)`.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
    Abs,
}

impl Func {
    /// The name used by the printer and the parser.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Exp => "exp",
            Func::Ln => "ln",
            Func::Abs => "abs",
        }
    }

    /// The function with this name, if any.
    pub fn from_name(name: &str) -> Option<Func> {
        Some(match name {
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "exp" => Func::Exp,
            "ln" => Func::Ln,
            "abs" => Func::Abs,
            _ => return None,
        })
    }

    /// The function applied to a float.
    pub fn apply(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Abs => x.abs(),
        }
    }
}

/// One node of the expression DAG, always in canonical form (see [`crate::Cas`] for the
/// invariants each variant keeps).
#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    /// An exact rational constant.
    Num(Rational),
    /// The constant π, exact.
    Pi,
    /// A free symbol.
    Sym(Symbol),
    /// A sum of at least two terms: flattened, like terms collected, at most one constant,
    /// sorted in canonical order.
    Add(Box<[ExprId]>),
    /// A product of at least two factors: flattened, like bases collected, at most one
    /// rational coefficient (first, never 0 or 1), sorted in canonical order.
    Mul(Box<[ExprId]>),
    /// `base ^ exponent` with the exponent never 0 or 1.
    Pow(ExprId, ExprId),
    /// An elementary function applied to an argument.
    Func(Func, ExprId),
    /// The result of an undefined operation (`1/0`, `ln(0)`, `tan(pi/2)`); absorbs everything
    /// it is combined with, like NaN, so callers can check once at the end.
    Undefined,
}
