//! Integer expressions: sizes, indices and `sum` ranges, over numbers, `const`s and the
//! summation variables in scope.

use std::collections::HashMap;

use super::ast::{BinOp, Expr, ExprKind};
use super::context::{Context, Entity};

impl Context<'_> {
    /// An integer expression: sizes, indices and `sum` ranges, over numbers, `const`s and
    /// the summation variables in `env`.
    pub(super) fn int_expr(&mut self, e: &Expr, env: &HashMap<String, i64>) -> Option<i64> {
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
                match self.scope.names.get(&name) {
                    Some((Entity::Const(v), _)) => Some(*v),
                    Some((Entity::Poisoned, _)) => None,
                    Some(_) => {
                        self.error(n.span(), format!("`{name}` is not an integer constant: sizes and indices use `const`s, numbers and summation variables"));
                        None
                    }
                    None => {
                        let mut candidates: Vec<&str> = env.keys().map(String::as_str).collect();
                        candidates.extend(self.consts.iter().map(|(n, _)| n.as_str()));
                        let hint = super::parser::closest(&name, &candidates)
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
}
