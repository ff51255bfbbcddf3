//! Invariant hoisting: the subexpressions that depend only on a given set of symbols (a
//! model's parameters) are taken out of a set of expressions and named, so a caller can
//! evaluate them once per parameter set instead of once per call.
//!
//! Sums and products are split by their invariant part: in `v·m₂·cos α` the product
//! `m₂·cos α` is hoisted even though no node of the canonical DAG is exactly that product.

use std::collections::{HashMap, HashSet};

use crate::cas::Cas;
use crate::expr::{ExprId, Node, Symbol};

/// Expressions with their invariant subexpressions replaced by symbols.
#[derive(Debug, Clone, PartialEq)]
pub struct Hoisted {
    /// The rewritten expressions, in the order given.
    pub exprs: Vec<ExprId>,
    /// Each introduced symbol and the invariant expression it stands for, in order of
    /// introduction. The expressions read only invariant symbols, never each other.
    pub invariants: Vec<(Symbol, ExprId)>,
}

impl Cas {
    /// Replace in `exprs` every maximal subexpression that reads only symbols in `over`
    /// and costs an operation (not a lone symbol or number) by a fresh symbol named
    /// `prefix` followed by its number. Equal subexpressions share one symbol, across all
    /// `exprs`. `prefix` should not be a possible user name (e.g. `"#inv"`).
    pub fn hoist_invariants(
        &mut self,
        exprs: &[ExprId],
        over: &HashSet<Symbol>,
        prefix: &str,
    ) -> Hoisted {
        let mut h = Hoister {
            over,
            prefix,
            invariant: HashMap::new(),
            rewritten: HashMap::new(),
            named: HashMap::new(),
            invariants: Vec::new(),
        };
        let exprs = exprs.iter().map(|e| h.rewrite(self, *e)).collect();
        Hoisted {
            exprs,
            invariants: h.invariants,
        }
    }
}

struct Hoister<'a> {
    over: &'a HashSet<Symbol>,
    prefix: &'a str,
    invariant: HashMap<ExprId, bool>,
    rewritten: HashMap<ExprId, ExprId>,
    named: HashMap<ExprId, ExprId>,
    invariants: Vec<(Symbol, ExprId)>,
}

impl Hoister<'_> {
    fn is_invariant(&mut self, cas: &Cas, e: ExprId) -> bool {
        // Post-order over the nodes not yet known, without recursion (deep DAGs).
        let mut stack = vec![(e, false)];
        while let Some((n, expanded)) = stack.pop() {
            if self.invariant.contains_key(&n) {
                continue;
            }
            let children = cas.children(n);
            if !expanded {
                stack.push((n, true));
                stack.extend(
                    children
                        .iter()
                        .filter(|c| !self.invariant.contains_key(c))
                        .map(|c| (*c, false)),
                );
                continue;
            }
            let b = match cas.node(n) {
                Node::Num(_) | Node::Pi => true,
                Node::Sym(s) => self.over.contains(s),
                Node::Undefined => false,
                _ => children.iter().all(|c| self.invariant[c]),
            };
            self.invariant.insert(n, b);
        }
        self.invariant[&e]
    }

    /// The symbol for invariant `e`, or `e` itself when it costs nothing.
    fn name(&mut self, cas: &mut Cas, e: ExprId) -> ExprId {
        if matches!(cas.node(e), Node::Num(_) | Node::Pi | Node::Sym(_)) {
            return e;
        }
        if let Some(s) = self.named.get(&e) {
            return *s;
        }
        let symbol = cas.symbol(&format!("{}{}", self.prefix, self.invariants.len()));
        self.invariants.push((symbol, e));
        let s = cas.sym_expr(symbol);
        self.named.insert(e, s);
        s
    }

    fn rewrite(&mut self, cas: &mut Cas, e: ExprId) -> ExprId {
        if let Some(r) = self.rewritten.get(&e) {
            return *r;
        }
        let r = if self.is_invariant(cas, e) {
            self.name(cas, e)
        } else {
            match cas.node(e).clone() {
                Node::Add(terms) => {
                    let parts = self.split(cas, &terms, Cas::add);
                    cas.add(&parts)
                }
                Node::Mul(factors) => {
                    let parts = self.split(cas, &factors, Cas::mul);
                    cas.mul(&parts)
                }
                Node::Pow(b, x) => {
                    let (b, x) = (self.rewrite(cas, b), self.rewrite(cas, x));
                    cas.pow(b, x)
                }
                Node::Func(f, x) => {
                    let x = self.rewrite(cas, x);
                    cas.func(f, x)
                }
                Node::Num(_) | Node::Pi | Node::Sym(_) | Node::Undefined => e,
            }
        };
        self.rewritten.insert(e, r);
        r
    }

    /// The operands of a sum or product with the invariant ones combined (by `combine`)
    /// into one hoisted operand, and the others rewritten.
    fn split(
        &mut self,
        cas: &mut Cas,
        operands: &[ExprId],
        combine: fn(&mut Cas, &[ExprId]) -> ExprId,
    ) -> Vec<ExprId> {
        let (fixed, varying): (Vec<ExprId>, Vec<ExprId>) =
            operands.iter().partition(|o| self.is_invariant(cas, **o));
        let mut parts: Vec<ExprId> = varying.iter().map(|o| self.rewrite(cas, *o)).collect();
        match fixed.len() {
            0 => {}
            1 => parts.push(self.name(cas, fixed[0])),
            _ => {
                let group = combine(cas, &fixed);
                parts.push(self.name(cas, group));
            }
        }
        parts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn over(cas: &mut Cas, names: &[&str]) -> HashSet<Symbol> {
        names.iter().map(|n| cas.symbol(n)).collect()
    }

    #[test]
    fn splits_the_invariant_part_of_a_product_and_shares_it() {
        let mut cas = Cas::new();
        let params = over(&mut cas, &["m", "a"]);
        let e1 = cas.parse("v*m*cos(a) + x*cos(a) + m + 2").unwrap();
        let e2 = cas.parse("3*u*m*cos(a)").unwrap();
        let h = cas.hoist_invariants(&[e1, e2], &params, "#i");
        let names: Vec<String> = h
            .invariants
            .iter()
            .map(|(s, e)| format!("{} = {}", cas.symbol_name(*s), cas.print(*e)))
            .collect();
        // m*cos(a) (from v*m*cos(a)), cos(a) (from x*cos(a)), m + 2, 3*m*cos(a).
        assert_eq!(names.len(), 4, "{names:?}");
        // Substituting the invariants back gives the original expressions.
        let back: HashMap<Symbol, ExprId> = h.invariants.iter().copied().collect();
        for (orig, new) in [e1, e2].into_iter().zip(&h.exprs) {
            assert_eq!(cas.substitute(*new, &back), orig);
            // No parameter is read outside the invariants except on its own.
            let free = cas.free_symbols(*new);
            assert!(
                !free.iter().any(|s| cas.symbol_name(*s) == "a"),
                "{}",
                cas.print(*new)
            );
        }
    }

    #[test]
    fn leaves_lone_symbols_numbers_and_varying_expressions_alone() {
        let mut cas = Cas::new();
        let params = over(&mut cas, &["k"]);
        let e = cas.parse("k*x + sin(x) + 1").unwrap();
        let h = cas.hoist_invariants(&[e], &params, "#i");
        assert!(h.invariants.is_empty());
        assert_eq!(h.exprs, vec![e]);
    }

    #[test]
    fn a_wholly_invariant_expression_becomes_one_symbol() {
        let mut cas = Cas::new();
        let params = over(&mut cas, &["k", "d"]);
        let e = cas.parse("sqrt(k)*d").unwrap();
        let h = cas.hoist_invariants(&[e, e], &params, "#i");
        assert_eq!(h.invariants.len(), 1);
        assert_eq!(h.exprs[0], h.exprs[1]);
        assert_eq!(cas.as_symbol(h.exprs[0]), Some(h.invariants[0].0));
    }
}
