//! Evaluation to `f64`.

use std::collections::HashMap;

use crate::cas::Cas;
use crate::error::CasError;
use crate::expr::{ExprId, Node, Symbol};
use crate::number;

impl Cas {
    /// The value of `e` with symbols taken from `values`. Undefined nodes evaluate to NaN.
    pub fn eval(&self, e: ExprId, values: &HashMap<Symbol, f64>) -> Result<f64, CasError> {
        Ok(self.eval_many(&[e], values)?[0])
    }

    /// The values of several expressions, sharing common subexpressions.
    pub fn eval_many(
        &self,
        roots: &[ExprId],
        values: &HashMap<Symbol, f64>,
    ) -> Result<Vec<f64>, CasError> {
        let mut val: HashMap<ExprId, f64> = HashMap::new();
        for n in self.topological_order(roots) {
            let v = match self.node(n) {
                Node::Num(r) => number::to_f64(r),
                Node::Pi => std::f64::consts::PI,
                Node::Sym(s) => *values
                    .get(s)
                    .ok_or_else(|| CasError::UnboundSymbol(self.symbol_name(*s).to_owned()))?,
                Node::Add(xs) => xs.iter().map(|x| val[x]).sum(),
                Node::Mul(xs) => xs.iter().map(|x| val[x]).product(),
                Node::Pow(b, x) => pow_f64(
                    val[b],
                    val[x],
                    self.as_integer(*x).and_then(|n| i32::try_from(n).ok()),
                ),
                Node::Func(f, x) => f.apply(val[x]),
                Node::Undefined => f64::NAN,
            };
            val.insert(n, v);
        }
        Ok(roots.iter().map(|r| val[r]).collect())
    }

    /// The value of a constant expression (no symbols), if it has one.
    pub fn eval_constant(&self, e: ExprId) -> Option<f64> {
        self.eval(e, &HashMap::new()).ok()
    }
}

/// `b^x`, using repeated multiplication for integer exponents (exact signs for negative bases).
pub(crate) fn pow_f64(b: f64, x: f64, integer: Option<i32>) -> f64 {
    match integer {
        Some(n) => b.powi(n),
        None if x == 0.5 => b.sqrt(),
        None => b.powf(x),
    }
}
