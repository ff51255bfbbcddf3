//! Symbolic differentiation, memoised per (expression, symbol).

use std::collections::HashMap;

use crate::cas::Cas;
use crate::expr::{ExprId, Func, Node, Symbol};

impl Cas {
    /// `∂e/∂s`, in canonical form. Results are memoised in the arena, so differentiating
    /// shared subexpressions (or the same expression again) costs nothing. Past the work
    /// budget ([`Cas::over_budget`]) it stops and returns the undefined expression.
    pub fn diff(&mut self, e: ExprId, s: Symbol) -> ExprId {
        if let Some(&d) = self.diff_memo.get(&(e, s)) {
            return d;
        }
        // Post-order over the nodes not yet memoised: a memoised subtree is not entered
        // again, so differentiating many roots that share a DAG costs its size once.
        let mut local: HashMap<ExprId, ExprId> = HashMap::new();
        let mut stack: Vec<(ExprId, bool)> = vec![(e, false)];
        while let Some((n, expanded)) = stack.pop() {
            if local.contains_key(&n) {
                continue;
            }
            if let Some(&d) = self.diff_memo.get(&(n, s)) {
                local.insert(n, d);
                continue;
            }
            if !expanded {
                stack.push((n, true));
                for c in self.children(n).into_iter().rev() {
                    if !local.contains_key(&c) {
                        stack.push((c, false));
                    }
                }
                continue;
            }
            if self.over_budget() {
                // Out of budget: the caller's `check_budget` reports it; what is memoised
                // so far is exact, the rest is not derived.
                return self.undefined();
            }
            let d = self.diff_node(n, s, &local);
            local.insert(n, d);
            self.diff_memo.insert((n, s), d);
        }
        local[&e]
    }

    /// `∂e/∂x` where `x` must be a bare symbol expression.
    pub fn diff_by(&mut self, e: ExprId, x: ExprId) -> Option<ExprId> {
        let s = self.as_symbol(x)?;
        Some(self.diff(e, s))
    }

    fn diff_node(&mut self, n: ExprId, s: Symbol, d: &HashMap<ExprId, ExprId>) -> ExprId {
        let zero = self.zero();
        // A compound node whose children are all independent of `s` is independent too:
        // skip rebuilding a sum of zeros.
        if matches!(
            self.node(n),
            Node::Add(_) | Node::Mul(_) | Node::Pow(..) | Node::Func(..)
        ) && self.children(n).iter().all(|c| d[c] == zero)
        {
            return zero;
        }
        match self.node(n).clone() {
            Node::Num(_) | Node::Pi => zero,
            Node::Undefined => n,
            Node::Sym(t) => {
                if t == s {
                    self.one()
                } else {
                    zero
                }
            }
            Node::Add(xs) => {
                let ds: Vec<ExprId> = xs.iter().map(|x| d[x]).collect();
                self.add(&ds)
            }
            Node::Mul(xs) => {
                let mut terms = Vec::new();
                for (i, x) in xs.iter().enumerate() {
                    let dx = d[x];
                    if dx == zero {
                        continue;
                    }
                    let mut fs: Vec<ExprId> = xs.to_vec();
                    fs[i] = dx;
                    terms.push(self.mul(&fs));
                }
                self.add(&terms)
            }
            Node::Pow(b, x) => {
                let (db, dx) = (d[&b], d[&x]);
                let mut terms = Vec::new();
                if db != zero {
                    // x * b^(x-1) * b'
                    let m1 = self.minus_one();
                    let xm1 = self.add2(x, m1);
                    let p = self.pow(b, xm1);
                    terms.push(self.mul(&[x, p, db]));
                }
                if dx != zero {
                    // b^x * ln(b) * x'
                    let lb = self.func(Func::Ln, b);
                    terms.push(self.mul(&[n, lb, dx]));
                }
                self.add(&terms)
            }
            Node::Func(f, x) => {
                let dx = d[&x];
                if dx == zero {
                    return zero;
                }
                let outer = match f {
                    Func::Sin => self.func(Func::Cos, x),
                    Func::Cos => {
                        let s = self.func(Func::Sin, x);
                        self.neg(s)
                    }
                    Func::Tan => {
                        // 1 + tan(x)^2
                        let t2 = self.powi(n, 2);
                        let one = self.one();
                        self.add2(one, t2)
                    }
                    Func::Exp => n,
                    Func::Ln => self.powi(x, -1),
                    // d|x| = x/|x| (undefined at 0, like the derivative)
                    Func::Abs => self.div(x, n),
                };
                self.mul2(outer, dx)
            }
        }
    }
}
