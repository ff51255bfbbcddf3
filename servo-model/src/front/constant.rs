//! Constant evaluation (parameter values, `--param`, numbers in the DSL's syntax), and the
//! one table of the DSL's functions. A leaf: it reads the AST and the parser only, so the
//! model can take other parameter values through it.

use servo_cas::{Cas, ExprId, Func};

use super::ast::{BinOp, Expr, ExprKind};
use crate::diagnostic::Diagnostics;

/// An elementary function of the DSL: one of servo-cas's, or `sqrt` (a power there).
#[derive(Clone, Copy)]
pub(crate) enum Elementary {
    Func(Func),
    Sqrt,
}

/// The elementary functions by their DSL names, in the order the messages list them.
const ELEMENTARY: [(&str, Elementary); 7] = [
    ("sin", Elementary::Func(Func::Sin)),
    ("cos", Elementary::Func(Func::Cos)),
    ("tan", Elementary::Func(Func::Tan)),
    ("exp", Elementary::Func(Func::Exp)),
    ("ln", Elementary::Func(Func::Ln)),
    ("sqrt", Elementary::Sqrt),
    ("abs", Elementary::Func(Func::Abs)),
];

/// Every function name of the DSL: the elementary functions, `der` and `sum`. They are
/// reserved (no declaration may take them).
pub(crate) const FUNCTIONS: [&str; 9] = [
    ELEMENTARY[0].0,
    ELEMENTARY[1].0,
    ELEMENTARY[2].0,
    ELEMENTARY[3].0,
    ELEMENTARY[4].0,
    ELEMENTARY[5].0,
    ELEMENTARY[6].0,
    "der",
    "sum",
];

/// The elementary function called `name`.
pub(crate) fn function(name: &str) -> Option<Elementary> {
    ELEMENTARY.iter().find(|(n, _)| *n == name).map(|(_, f)| *f)
}

/// The functions of [`ELEMENTARY`] that are not defined for every real argument, with their
/// domain as messages say it: a call whose argument is outside is an error where the
/// compiler can evaluate it (its argument is a constant or reads parameters only, or the
/// call is undefined whatever the variables are, as `ln(a*x)` at `a = 0`).
const RESTRICTED: [(&str, &str); 3] = [
    ("tan", "is undefined where cos is 0"),
    ("ln", "takes positive arguments only"),
    ("sqrt", "takes non-negative arguments only"),
];

/// The function `name` and its domain, where that is not every real number (`ln`: "takes
/// positive arguments only"); `None` for the others.
pub(crate) fn restricted_domain(name: &str) -> Option<(&'static str, &'static str)> {
    RESTRICTED.iter().find(|(n, _)| *n == name).copied()
}

/// "sin, cos, tan, exp, ln, sqrt, abs, der and sum", for messages.
pub(crate) fn function_list() -> String {
    let (last, rest) = FUNCTIONS.split_last().unwrap_or((&"", &[]));
    format!("{} and {last}", rest.join(", "))
}

pub(crate) fn apply(cas: &mut Cas, f: Elementary, x: ExprId) -> ExprId {
    match f {
        Elementary::Func(f) => cas.func(f, x),
        Elementary::Sqrt => cas.sqrt(x),
    }
}

pub(crate) fn binary(cas: &mut Cas, op: BinOp, a: ExprId, b: ExprId) -> ExprId {
    match op {
        BinOp::Add => cas.add2(a, b),
        BinOp::Sub => cas.sub(a, b),
        BinOp::Mul => cas.mul2(a, b),
        BinOp::Div => cas.div(a, b),
        BinOp::Pow => cas.pow(a, b),
    }
}

/// Evaluate a parameter value given as text (`--param alpha=pi/4`) to a constant in `cas`.
pub(crate) fn constant_value(cas: &mut Cas, text: &str) -> Result<ExprId, String> {
    let e = super::parser::parse_expression(text).map_err(|d| d.to_string())?;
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

/// The value of a constant expression given as text (`0.5`, `pi/4`, `2*sqrt(2)`), as a
/// number: `--traj` arguments and other numeric options written in the DSL's syntax.
pub fn constant_number(text: &str) -> Result<f64, String> {
    let mut cas = Cas::new();
    let e = constant_value(&mut cas, text)?;
    cas.eval_constant(e)
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("`{}` is not a finite number", text.trim()))
}

/// A constant expression: numbers, `pi`, arithmetic and the functions.
pub(crate) fn constant(cas: &mut Cas, e: &Expr, diags: &mut Diagnostics) -> Option<ExprId> {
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
