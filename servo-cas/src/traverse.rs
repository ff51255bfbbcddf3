//! Walking the DAG: topological order, free symbols, size, rebuilding.

use std::collections::{BTreeSet, HashMap, HashSet};

use crate::cas::Cas;
use crate::expr::{ExprId, Func, Node, Symbol};

impl Cas {
    /// Every node reachable from `roots`, children before parents, each once. Deterministic:
    /// a post-order walk visiting children left to right.
    pub fn topological_order(&self, roots: &[ExprId]) -> Vec<ExprId> {
        let mut seen: HashSet<ExprId> = HashSet::new();
        let mut order = Vec::new();
        // (node, children pushed?)
        let mut stack: Vec<(ExprId, bool)> = roots.iter().rev().map(|r| (*r, false)).collect();
        while let Some((e, expanded)) = stack.pop() {
            if expanded {
                order.push(e);
                continue;
            }
            if !seen.insert(e) {
                continue;
            }
            stack.push((e, true));
            for c in self.children(e).into_iter().rev() {
                if !seen.contains(&c) {
                    stack.push((c, false));
                }
            }
        }
        order
    }

    /// The free symbols of `e`, sorted by name in natural order.
    pub fn free_symbols(&self, e: ExprId) -> Vec<Symbol> {
        let set: BTreeSet<Symbol> = self
            .topological_order(&[e])
            .into_iter()
            .filter_map(|n| self.as_symbol(n))
            .collect();
        let mut v: Vec<Symbol> = set.into_iter().collect();
        v.sort_by(|a, b| crate::order::natural_cmp(self.symbol_name(*a), self.symbol_name(*b)));
        v
    }

    /// Whether `e` depends on symbol `s`.
    pub fn depends_on(&self, e: ExprId, s: Symbol) -> bool {
        self.topological_order(&[e])
            .into_iter()
            .any(|n| self.as_symbol(n) == Some(s))
    }

    /// Whether `e` depends on any symbol of `set`: one walk, however large the set (testing
    /// the symbols one by one walks `e` once per symbol).
    pub fn depends_on_any(&self, e: ExprId, set: &HashSet<Symbol>) -> bool {
        if set.is_empty() || self.is_zero_literal(e) {
            return false;
        }
        self.topological_order(&[e])
            .into_iter()
            .any(|n| self.as_symbol(n).is_some_and(|s| set.contains(&s)))
    }

    /// The number of distinct nodes reachable from `roots` (the DAG size).
    pub fn dag_size(&self, roots: &[ExprId]) -> usize {
        self.topological_order(roots).len()
    }

    /// The size of `roots` written out as trees, without sharing (saturating): what the
    /// expressions would cost without hash-consing and common-subexpression elimination.
    pub fn tree_size(&self, roots: &[ExprId]) -> u128 {
        let mut size: HashMap<ExprId, u128> = HashMap::new();
        for e in self.topological_order(roots) {
            let s = self
                .children(e)
                .iter()
                .fold(1u128, |acc, c| acc.saturating_add(size[c]));
            size.insert(e, s);
        }
        roots
            .iter()
            .fold(0u128, |acc, r| acc.saturating_add(size[r]))
    }

    /// Rebuild `e` bottom-up through the canonical constructors, replacing every node for
    /// which `replace` returns `Some` (its children are not visited further).
    pub fn rebuild(
        &mut self,
        e: ExprId,
        replace: &mut dyn FnMut(&mut Cas, ExprId) -> Option<ExprId>,
    ) -> ExprId {
        let mut map: HashMap<ExprId, ExprId> = HashMap::new();
        self.rebuild_with(e, replace, &mut map)
    }

    pub(crate) fn rebuild_with(
        &mut self,
        e: ExprId,
        replace: &mut dyn FnMut(&mut Cas, ExprId) -> Option<ExprId>,
        map: &mut HashMap<ExprId, ExprId>,
    ) -> ExprId {
        // Iterative: visit in topological order; nodes below a replaced node are computed but
        // unused, which is harmless.
        for n in self.topological_order(&[e]) {
            if map.contains_key(&n) {
                continue;
            }
            let new = match replace(self, n) {
                Some(r) => r,
                None => self.rebuild_node(n, map),
            };
            map.insert(n, new);
        }
        map[&e]
    }

    /// `n` with its children replaced through `map`, rebuilt canonically.
    pub(crate) fn rebuild_node(&mut self, n: ExprId, map: &HashMap<ExprId, ExprId>) -> ExprId {
        let get = |c: &ExprId| *map.get(c).unwrap_or(c);
        match self.node(n).clone() {
            Node::Add(xs) => {
                let v: Vec<ExprId> = xs.iter().map(get).collect();
                if v[..] == xs[..] { n } else { self.add(&v) }
            }
            Node::Mul(xs) => {
                let v: Vec<ExprId> = xs.iter().map(get).collect();
                if v[..] == xs[..] { n } else { self.mul(&v) }
            }
            Node::Pow(b, x) => {
                let (nb, nx) = (get(&b), get(&x));
                if (nb, nx) == (b, x) {
                    n
                } else {
                    self.pow(nb, nx)
                }
            }
            Node::Func(f, x) => {
                let nx = get(&x);
                if nx == x { n } else { self.func(f, nx) }
            }
            _ => n,
        }
    }

    /// Replace symbols by expressions, simultaneously (`x -> y, y -> x` swaps).
    pub fn substitute(&mut self, e: ExprId, bindings: &HashMap<Symbol, ExprId>) -> ExprId {
        self.rebuild(e, &mut |cas, n| {
            cas.as_symbol(n).and_then(|s| bindings.get(&s).copied())
        })
    }

    /// Replace every occurrence of the subexpression `from` by `to`.
    pub fn substitute_expr(&mut self, e: ExprId, from: ExprId, to: ExprId) -> ExprId {
        self.rebuild(e, &mut |_, n| (n == from).then_some(to))
    }

    /// Partial evaluation: symbols replaced by exact constant expressions (e.g. parameter
    /// values `alpha = pi/4`), folded by the constructors (`cos(pi/4)` becomes `sqrt(2)/2`).
    pub fn partial_eval(&mut self, e: ExprId, values: &HashMap<Symbol, ExprId>) -> ExprId {
        self.substitute(e, values)
    }

    /// The function node's kind and argument, if `e` is one.
    pub fn as_func(&self, e: ExprId) -> Option<(Func, ExprId)> {
        match self.node(e) {
            Node::Func(f, x) => Some((*f, *x)),
            _ => None,
        }
    }
}
