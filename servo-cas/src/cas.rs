//! The arena: interning and the canonical constructors.
//!
//! Every expression is built through the constructors here, which keep the invariants listed
//! on [`Node`]. So canonical simplification (flattening, collecting like terms and like
//! bases, folding constants, `x^0 = 1`, `x^1 = x`, `0*x = 0`, numeric powers, exact radicals,
//! exact trigonometric values) happens once, at construction, and equal expressions get equal
//! ids. Rewrites that can grow an expression (expansion) or need a search
//! (`sin^2 + cos^2`) are separate passes (`expand`, `simplify`).

use std::collections::HashMap;

use num_bigint::BigInt;
use num_integer::Integer;
use num_traits::{One, Signed, Zero};

use crate::error::CasError;
use crate::expr::{ExprId, Func, Node, Symbol};
use crate::number::{self, Rational};

/// The expression arena. Nodes are immutable once interned and children always precede their
/// parents, so the arena itself is a valid evaluation order.
///
/// Every arena carries a work budget ([`Cas::over_budget`], [`crate::DEFAULT_WORK_LIMIT`]).
#[derive(Debug, Clone)]
pub struct Cas {
    nodes: Vec<Node>,
    index: HashMap<Node, ExprId>,
    names: Vec<String>,
    symbols: HashMap<String, Symbol>,
    pub(crate) diff_memo: HashMap<(ExprId, Symbol), ExprId>,
    pub(crate) expand_memo: HashMap<ExprId, ExprId>,
    pub(crate) simplify_memo: HashMap<ExprId, ExprId>,
    /// `primitive_sum` runs on every product holding a sum; its answer never changes.
    primitive_memo: HashMap<ExprId, (Rational, ExprId)>,
    /// Work done since the last [`Cas::reset_work`]: one unit per operand of a sum or
    /// product built and per rewrite attempted (the work budget, see [`Cas::over_budget`]).
    work: u64,
    /// The budget; past it the expensive loops stop early and [`Cas::check_budget`] fails.
    work_limit: u64,
}

impl Default for Cas {
    fn default() -> Self {
        Self::new()
    }
}

impl Cas {
    /// An empty arena holding only the constants 0, 1 and -1.
    pub fn new() -> Cas {
        let mut cas = Cas {
            nodes: Vec::new(),
            index: HashMap::new(),
            names: Vec::new(),
            symbols: HashMap::new(),
            diff_memo: HashMap::new(),
            expand_memo: HashMap::new(),
            simplify_memo: HashMap::new(),
            primitive_memo: HashMap::new(),
            work: 0,
            work_limit: crate::DEFAULT_WORK_LIMIT,
        };
        cas.intern(Node::Num(Rational::zero()));
        cas.intern(Node::Num(Rational::one()));
        cas.intern(Node::Num(-Rational::one()));
        cas
    }

    /// Work done since the last [`Cas::reset_work`] (see [`crate::DEFAULT_WORK_LIMIT`]).
    pub fn work(&self) -> u64 {
        self.work
    }

    /// The work budget (default [`crate::DEFAULT_WORK_LIMIT`]).
    pub fn work_limit(&self) -> u64 {
        self.work_limit
    }

    /// Set the work budget (also counted from the current work).
    pub fn set_work_limit(&mut self, limit: u64) {
        self.work_limit = limit;
    }

    /// Start a new budget: the work counter back to 0.
    pub fn reset_work(&mut self) {
        self.work = 0;
    }

    /// The work left before the budget is spent (0 past it).
    pub(crate) fn work_left(&self) -> u64 {
        self.work_limit.saturating_sub(self.work)
    }

    /// Count `units` of work.
    #[inline]
    pub(crate) fn charge(&mut self, units: usize) {
        self.work = self.work.saturating_add(units as u64);
    }

    /// Whether the budget is spent. Past it, expansion fails with [`CasError::TooLarge`],
    /// and simplification, zero tests and elimination stop early with results that must
    /// not be used: every caller of an expensive derivation checks [`Cas::check_budget`]
    /// before using what it derived.
    #[inline]
    pub fn over_budget(&self) -> bool {
        self.work > self.work_limit
    }

    /// `Err(CasError::TooLarge)` once the budget is spent.
    pub fn check_budget(&self) -> Result<(), CasError> {
        if self.over_budget() {
            Err(CasError::TooLarge {
                work: self.work,
                limit: self.work_limit,
                nodes: self.nodes.len(),
            })
        } else {
            Ok(())
        }
    }

    /// The number of interned nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the arena holds no node (never: 0, 1 and -1 are always there).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node behind an id.
    pub fn node(&self, e: ExprId) -> &Node {
        &self.nodes[e.index()]
    }

    fn intern(&mut self, node: Node) -> ExprId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        // Arithmetic on a rational costs about the square of its length in words: a new
        // large constant is charged so (the swell of exact elimination is in the numbers).
        if let Node::Num(r) = &node {
            self.charge(num_cost(r));
        }
        let id = ExprId(u32::try_from(self.nodes.len()).expect("arena exceeds u32::MAX nodes"));
        self.nodes.push(node.clone());
        self.index.insert(node, id);
        id
    }

    // ---- leaves ----------------------------------------------------------------------------

    /// 0.
    pub fn zero(&self) -> ExprId {
        ExprId(0)
    }

    /// 1.
    pub fn one(&self) -> ExprId {
        ExprId(1)
    }

    /// -1.
    pub fn minus_one(&self) -> ExprId {
        ExprId(2)
    }

    /// An exact rational constant.
    pub fn number(&mut self, r: Rational) -> ExprId {
        self.intern(Node::Num(r))
    }

    /// An integer constant.
    pub fn int(&mut self, n: i64) -> ExprId {
        self.number(number::int(n))
    }

    /// The rational `p/q`; `q` must be non-zero.
    pub fn rational(&mut self, p: i64, q: i64) -> ExprId {
        self.number(number::ratio(p, q))
    }

    /// π.
    pub fn pi(&mut self) -> ExprId {
        self.intern(Node::Pi)
    }

    /// The undefined value (absorbing).
    pub fn undefined(&mut self) -> ExprId {
        self.intern(Node::Undefined)
    }

    /// The symbol of this name, created on first use.
    pub fn symbol(&mut self, name: &str) -> Symbol {
        if let Some(&s) = self.symbols.get(name) {
            return s;
        }
        let s = Symbol(u32::try_from(self.names.len()).expect("too many symbols"));
        self.names.push(name.to_owned());
        self.symbols.insert(name.to_owned(), s);
        s
    }

    /// The symbol of this name if it exists.
    pub fn lookup_symbol(&self, name: &str) -> Option<Symbol> {
        self.symbols.get(name).copied()
    }

    /// The expression consisting of the symbol `name`.
    pub fn sym(&mut self, name: &str) -> ExprId {
        let s = self.symbol(name);
        self.sym_expr(s)
    }

    /// The expression consisting of symbol `s`.
    pub fn sym_expr(&mut self, s: Symbol) -> ExprId {
        self.intern(Node::Sym(s))
    }

    /// The name of a symbol.
    pub fn symbol_name(&self, s: Symbol) -> &str {
        &self.names[s.0 as usize]
    }

    // ---- inspection ------------------------------------------------------------------------

    /// The rational value if `e` is a constant number.
    pub fn as_number(&self, e: ExprId) -> Option<&Rational> {
        match self.node(e) {
            Node::Num(r) => Some(r),
            _ => None,
        }
    }

    /// The symbol if `e` is a bare symbol.
    pub fn as_symbol(&self, e: ExprId) -> Option<Symbol> {
        match self.node(e) {
            Node::Sym(s) => Some(*s),
            _ => None,
        }
    }

    /// Whether `e` is the constant 0.
    pub fn is_zero_literal(&self, e: ExprId) -> bool {
        e == self.zero()
    }

    /// Whether `e` is, or contains, the undefined value.
    pub fn is_undefined(&self, e: ExprId) -> bool {
        matches!(self.node(e), Node::Undefined)
    }

    /// The children of a node, in order.
    pub fn children(&self, e: ExprId) -> Vec<ExprId> {
        match self.node(e) {
            Node::Add(xs) | Node::Mul(xs) => xs.to_vec(),
            Node::Pow(b, x) => vec![*b, *x],
            Node::Func(_, x) => vec![*x],
            _ => Vec::new(),
        }
    }

    /// Split a term into its rational coefficient and the rest (`3*x*y` → `(3, x*y)`).
    pub fn split_coefficient(&mut self, e: ExprId) -> (Rational, ExprId) {
        match self.node(e) {
            Node::Num(r) => (r.clone(), self.one()),
            Node::Mul(fs) => {
                if let Node::Num(c) = self.node(fs[0]) {
                    let c = c.clone();
                    let rest: Vec<ExprId> = fs[1..].to_vec();
                    let rest = if rest.len() == 1 {
                        rest[0]
                    } else {
                        self.intern(Node::Mul(rest.into_boxed_slice()))
                    };
                    (c, rest)
                } else {
                    let fs = fs.to_vec();
                    self.split_sum_content(e, &fs)
                }
            }
            _ => (Rational::one(), e),
        }
    }

    /// For a product holding a bare sum (into which a coefficient was distributed), the
    /// sum's rational content, sign taken from its first non-constant term:
    /// `(-2*z - 2)/x` → `(-2, (z + 1)/x)`. So `c*R` and `-c*R` are collected as like terms.
    fn split_sum_content(&mut self, e: ExprId, factors: &[ExprId]) -> (Rational, ExprId) {
        if !factors
            .iter()
            .any(|f| matches!(self.node(*f), Node::Add(_)))
        {
            return (Rational::one(), e);
        }
        let mut g = Rational::one();
        let mut rest = factors.to_vec();
        for f in rest.iter_mut() {
            if matches!(self.node(*f), Node::Add(_)) {
                let (c, p) = self.primitive_sum(*f);
                g *= c;
                *f = p;
            }
        }
        if g.is_one() {
            return (g, e);
        }
        (g, self.mul(&rest))
    }

    /// A sum as `g * P` with `P` primitive: rational content 1 and its first non-constant
    /// term's coefficient positive (`-2*z - 2` → `(-2, z + 1)`).
    fn primitive_sum(&mut self, sum: ExprId) -> (Rational, ExprId) {
        if let Some(hit) = self.primitive_memo.get(&sum) {
            return hit.clone();
        }
        let result = self.primitive_sum_uncached(sum);
        self.primitive_memo.insert(sum, result.clone());
        result
    }

    fn primitive_sum_uncached(&mut self, sum: ExprId) -> (Rational, ExprId) {
        let Node::Add(terms) = self.node(sum).clone() else {
            return (Rational::one(), sum);
        };
        let coeff_of = |cas: &Cas, t: ExprId| -> Rational {
            match cas.node(t) {
                Node::Num(r) => r.clone(),
                Node::Mul(fs) => match cas.node(fs[0]) {
                    Node::Num(r) => r.clone(),
                    _ => Rational::one(),
                },
                _ => Rational::one(),
            }
        };
        let mut g = Rational::zero();
        for t in terms.iter() {
            g = number::gcd(&g, &coeff_of(self, *t));
        }
        if let Some(first) = terms.iter().find(|t| self.as_number(**t).is_none())
            && coeff_of(self, *first).is_negative()
        {
            g = -g;
        }
        if g.is_one() || g.is_zero() {
            return (Rational::one(), sum);
        }
        let inv = self.number(g.recip());
        let scaled: Vec<ExprId> = terms.iter().map(|t| self.mul(&[inv, *t])).collect();
        (g, self.add(&scaled))
    }

    // ---- sums ------------------------------------------------------------------------------

    /// `a + b`.
    pub fn add2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.add(&[a, b])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.add(&[a, nb])
    }

    /// `-a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        let m = self.minus_one();
        self.mul(&[m, a])
    }

    /// The sum of the terms, in canonical form.
    pub fn add(&mut self, terms: &[ExprId]) -> ExprId {
        self.charge(terms.len() + 1);
        let mut constant = Rational::zero();
        // rest -> index into `collected`; insertion order is deterministic, and the final
        // order is the canonical sort anyway.
        let mut slot: HashMap<ExprId, usize> = HashMap::new();
        let mut collected: Vec<(ExprId, Rational)> = Vec::new();
        let mut stack: Vec<ExprId> = terms.iter().rev().copied().collect();
        // Rational arithmetic, charged to the work budget after the loop.
        let mut cost = 0usize;
        while let Some(t) = stack.pop() {
            match self.node(t) {
                Node::Undefined => return t,
                Node::Num(r) => {
                    cost = cost.saturating_add(num_cost(r));
                    constant += r
                }
                Node::Add(xs) => stack.extend(xs.iter().rev().copied()),
                _ => {
                    let (c, rest) = self.split_coefficient(t);
                    cost = cost.saturating_add(num_cost(&c));
                    match slot.get(&rest) {
                        Some(&i) => collected[i].1 += c,
                        None => {
                            slot.insert(rest, collected.len());
                            collected.push((rest, c));
                        }
                    }
                }
            }
        }
        self.charge(cost);
        let mut out: Vec<ExprId> = Vec::with_capacity(collected.len() + 1);
        if !constant.is_zero() {
            out.push(self.number(constant));
        }
        for (rest, c) in collected {
            if c.is_zero() {
                continue;
            }
            if c.is_one() {
                out.push(rest);
            } else {
                let cn = self.number(c);
                out.push(self.mul_coefficient(cn, rest));
            }
        }
        self.finish_sum(out)
    }

    fn finish_sum(&mut self, mut out: Vec<ExprId>) -> ExprId {
        match out.len() {
            0 => self.zero(),
            1 => out[0],
            _ => {
                out.sort_by(|a, b| self.cmp_canonical(*a, *b));
                self.intern(Node::Add(out.into_boxed_slice()))
            }
        }
    }

    /// `c * rest` for a number `c` and a coefficient-free `rest`, without re-collecting.
    fn mul_coefficient(&mut self, c: ExprId, rest: ExprId) -> ExprId {
        match self.node(rest) {
            Node::Mul(fs) if fs.iter().any(|f| matches!(self.node(*f), Node::Add(_))) => {
                self.mul(&[c, rest])
            }
            Node::Mul(fs) => {
                let mut v = Vec::with_capacity(fs.len() + 1);
                v.push(c);
                v.extend_from_slice(fs);
                self.intern(Node::Mul(v.into_boxed_slice()))
            }
            Node::Add(_) => self.mul(&[c, rest]),
            _ => self.intern(Node::Mul(vec![c, rest].into_boxed_slice())),
        }
    }

    // ---- products --------------------------------------------------------------------------

    /// `a * b`.
    pub fn mul2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.mul(&[a, b])
    }

    /// `a / b` (as `a * b^-1`).
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let m = self.minus_one();
        let inv = self.pow(b, m);
        self.mul(&[a, inv])
    }

    /// The product of the factors, in canonical form. A numeric coefficient is distributed
    /// into a sum factor (`2*(x + y) = 2*x + 2*y`, `-(x + 1)/y = (-x - 1)/y`), so that
    /// `a - (a + b)` folds to `-b` and products have one form whatever their build order.
    pub fn mul(&mut self, factors: &[ExprId]) -> ExprId {
        self.charge(factors.len() + 1);
        let mut coeff = Rational::one();
        let mut slot: HashMap<ExprId, usize> = HashMap::new();
        let mut bases: Vec<(ExprId, Vec<ExprId>)> = Vec::new();
        let mut stack: Vec<ExprId> = factors.iter().rev().copied().collect();
        let mut zero = false;
        let mut cost = 0usize;
        while let Some(f) = stack.pop() {
            // One unit per factor flattened, hashed and sorted (`factors` may be products of
            // thousands of factors), plus the rational arithmetic.
            cost = cost.saturating_add(1);
            match self.node(f) {
                Node::Undefined => return f,
                Node::Num(r) => {
                    if r.is_zero() {
                        zero = true;
                    }
                    cost = cost.saturating_add(num_cost(r).saturating_add(num_cost(&coeff)));
                    coeff *= r;
                }
                Node::Mul(xs) => stack.extend(xs.iter().rev().copied()),
                _ => {
                    let (b, e) = match self.node(f) {
                        Node::Pow(b, e) => (*b, *e),
                        _ => (f, self.one()),
                    };
                    match slot.get(&b) {
                        Some(&i) => bases[i].1.push(e),
                        None => {
                            slot.insert(b, bases.len());
                            bases.push((b, vec![e]));
                        }
                    }
                }
            }
        }
        self.charge(cost);
        cost = 0;
        if zero {
            return self.zero();
        }
        let mut out: Vec<ExprId> = Vec::with_capacity(bases.len() + 1);
        let mut refold = false;
        for (b, es) in bases {
            let e = if es.len() == 1 { es[0] } else { self.add(&es) };
            let p = self.pow(b, e);
            match self.node(p) {
                Node::Undefined => return p,
                Node::Num(r) => {
                    if r.is_zero() {
                        return self.zero();
                    }
                    cost = cost.saturating_add(num_cost(r).saturating_add(num_cost(&coeff)));
                    coeff *= r;
                }
                Node::Mul(_) => {
                    refold = true;
                    out.push(p);
                }
                _ => {
                    if self.node(p) != &Node::Pow(b, e) && !(es.len() == 1 && p == b) {
                        // pow rewrote the base (e.g. (x^2)^(1/2) = abs(x)); it may now
                        // combine with another factor.
                        refold = true;
                    }
                    out.push(p);
                }
            }
        }
        self.charge(cost);
        if refold {
            let c = self.number(coeff);
            out.push(c);
            return self.mul(&out);
        }
        self.finish_product(coeff, out)
    }

    fn finish_product(&mut self, coeff: Rational, mut out: Vec<ExprId>) -> ExprId {
        if out.is_empty() {
            return self.number(coeff);
        }
        if out.len() == 1 && coeff.is_one() {
            return out[0];
        }
        out.sort_by(|a, b| self.cmp_canonical(*a, *b));
        // Bare sum factors are kept primitive (rational content 1, first term positive) and
        // the product's coefficient is distributed into the first of them: `2*((z + 1)/x)`
        // and `(2*(z + 1))/x` are one node, whatever the build order, and printing then
        // parsing a product gives it back.
        if out.iter().any(|f| matches!(self.node(*f), Node::Add(_))) {
            let mut coeff = coeff;
            let mut changed = false;
            for f in out.iter_mut() {
                if matches!(self.node(*f), Node::Add(_)) {
                    let (g, p) = self.primitive_sum(*f);
                    if p != *f {
                        self.work = self
                            .work
                            .saturating_add((num_cost(&g) + num_cost(&coeff)) as u64);
                        coeff *= g;
                        *f = p;
                        changed = true;
                    }
                }
            }
            if changed {
                // Primitive sums may now coincide (P·P = P²): collect again.
                out.push(self.number(coeff));
                return self.mul(&out);
            }
            if !coeff.is_one() {
                let i = out
                    .iter()
                    .position(|f| matches!(self.node(*f), Node::Add(_)))
                    .unwrap_or(0);
                let Node::Add(terms) = self.node(out[i]).clone() else {
                    unreachable!()
                };
                let c = self.number(coeff);
                let scaled: Vec<ExprId> = terms.iter().map(|t| self.mul(&[c, *t])).collect();
                out[i] = self.add(&scaled);
                out.sort_by(|a, b| self.cmp_canonical(*a, *b));
            }
            if out.len() == 1 {
                return out[0];
            }
            return self.intern(Node::Mul(out.into_boxed_slice()));
        }
        if !coeff.is_one() {
            let c = self.number(coeff);
            out.insert(0, c);
        }
        self.intern(Node::Mul(out.into_boxed_slice()))
    }

    // ---- powers ----------------------------------------------------------------------------

    /// `base ^ n` for an integer exponent.
    pub fn powi(&mut self, base: ExprId, n: i64) -> ExprId {
        let e = self.int(n);
        self.pow(base, e)
    }

    /// `sqrt(x)` as `x^(1/2)`.
    pub fn sqrt(&mut self, x: ExprId) -> ExprId {
        let h = self.rational(1, 2);
        self.pow(x, h)
    }

    /// `base ^ exponent` in canonical form. `0^0` is 1 by convention; `0^negative` is undefined.
    pub fn pow(&mut self, base: ExprId, exponent: ExprId) -> ExprId {
        if self.is_undefined(base) {
            return base;
        }
        if self.is_undefined(exponent) {
            return exponent;
        }
        if exponent == self.zero() {
            return self.one();
        }
        if exponent == self.one() || base == self.one() {
            return base;
        }
        let exp_num = self.as_number(exponent).cloned();
        let exp_int = exp_num
            .as_ref()
            .filter(|r| number::is_integer(r))
            .map(|r| r.to_integer());
        match self.node(base).clone() {
            Node::Num(b) => {
                if let Some(e) = &exp_num {
                    return self.pow_numbers(&b, e, base, exponent);
                }
            }
            Node::Pow(b2, e2) => {
                if exp_int.is_some() {
                    let e = self.mul(&[e2, exponent]);
                    return self.pow(b2, e);
                }
                // (x^(2k))^r = abs(x)^(2k*r) for real x.
                if let (Some(inner), Some(outer)) = (self.as_number(e2).cloned(), &exp_num)
                    && number::is_integer(&inner)
                    && inner.to_integer().is_even()
                {
                    let a = self.func(Func::Abs, b2);
                    let e = self.number(inner * outer);
                    return self.pow(a, e);
                }
            }
            Node::Mul(fs) => {
                if exp_int.is_some() {
                    let parts: Vec<ExprId> = fs.iter().map(|f| self.pow(*f, exponent)).collect();
                    return self.mul(&parts);
                }
                // A positive coefficient leaves a root: (4*x)^(1/2) = 2*x^(1/2).
                if let Node::Num(c) = self.node(fs[0]).clone()
                    && c.is_positive()
                {
                    let rest = self.mul(&fs[1..]);
                    let cn = self.number(c);
                    let cp = self.pow(cn, exponent);
                    let rp = self.pow(rest, exponent);
                    return self.mul(&[cp, rp]);
                }
            }
            Node::Func(Func::Abs, x) => {
                // |x|^(2k) = x^(2k)
                if let Some(n) = &exp_int
                    && n.is_even()
                {
                    return self.pow(x, exponent);
                }
            }
            Node::Func(Func::Exp, x) => {
                let e = self.mul(&[x, exponent]);
                return self.func(Func::Exp, e);
            }
            Node::Add(_) if exp_int.is_some() => {
                // A sum under an integer power is kept primitive like a bare sum factor, its
                // content pulled out: (1 - x)^-1 = -(x - 1)^-1. Otherwise `1/((1 - x)*y)`
                // and `-1/((x - 1)*y)` would be two nodes for one value.
                let (g, p) = self.primitive_sum(base);
                if p != base {
                    let gn = self.number(g);
                    let gp = self.pow(gn, exponent);
                    let pp = self.pow(p, exponent);
                    return self.mul(&[gp, pp]);
                }
            }
            _ => {}
        }
        self.intern(Node::Pow(base, exponent))
    }

    fn pow_numbers(
        &mut self,
        b: &Rational,
        e: &Rational,
        base: ExprId,
        exponent: ExprId,
    ) -> ExprId {
        if number::is_integer(e) {
            let n = e.to_integer();
            if b.is_zero() && n.is_negative() {
                return self.undefined();
            }
            if number::foldable_power(b, &n)
                && let Some(r) = number::pow_int(b, &n)
            {
                return self.number(r);
            }
            return self.intern(Node::Pow(base, exponent));
        }
        if b.is_zero() {
            return if e.is_positive() {
                self.zero()
            } else {
                self.undefined()
            };
        }
        if b.is_negative() {
            // A real odd root: (-8)^(1/3) = -2; an even root of a negative number stays
            // symbolic (and evaluates to NaN).
            if e.denom().is_odd() {
                let pos = self.number(-b.clone());
                let p = self.pow(pos, exponent);
                return if e.numer().is_odd() { self.neg(p) } else { p };
            }
            return self.intern(Node::Pow(base, exponent));
        }
        match number::split_radical(b, e) {
            Some((coeff, radicals)) => {
                if coeff.is_one()
                    && radicals.len() == 1
                    && &Rational::from_integer(radicals[0].0.clone()) == b
                    && &radicals[0].1 == e
                {
                    return self.intern(Node::Pow(base, exponent));
                }
                let mut parts = vec![self.number(coeff)];
                for (p, f) in radicals {
                    let pb = self.number(Rational::from_integer(p));
                    let fe = self.number(f);
                    parts.push(self.intern(Node::Pow(pb, fe)));
                }
                self.mul(&parts)
            }
            None => self.intern(Node::Pow(base, exponent)),
        }
    }

    // ---- functions -------------------------------------------------------------------------

    /// `sin(x)`.
    pub fn sin(&mut self, x: ExprId) -> ExprId {
        self.func(Func::Sin, x)
    }

    /// `cos(x)`.
    pub fn cos(&mut self, x: ExprId) -> ExprId {
        self.func(Func::Cos, x)
    }

    /// An elementary function in canonical form: exact values at rational multiples of π
    /// (denominators 1, 2, 3, 4, 6), parity (`sin(-x) = -sin(x)`, `cos(-x) = cos(x)`),
    /// `exp(0) = 1`, `ln(1) = 0`, `ln(exp(x)) = x`, `exp(ln(x)) = x`, `|−x| = |x|`, …
    pub fn func(&mut self, f: Func, x: ExprId) -> ExprId {
        if self.is_undefined(x) {
            return x;
        }
        match f {
            Func::Sin | Func::Cos | Func::Tan => {
                if let Some(v) = crate::trig::exact_value(self, f, x) {
                    return v;
                }
                if let Some(pos) = self.negated(x) {
                    let v = self.func(f, pos);
                    return if f == Func::Cos { v } else { self.neg(v) };
                }
            }
            Func::Exp => {
                if x == self.zero() {
                    return self.one();
                }
                if let Node::Func(Func::Ln, y) = self.node(x) {
                    return *y;
                }
            }
            Func::Ln => {
                if x == self.one() {
                    return self.zero();
                }
                if let Some(r) = self.as_number(x)
                    && !r.is_positive()
                {
                    return self.undefined();
                }
                if let Node::Func(Func::Exp, y) = self.node(x) {
                    return *y;
                }
            }
            Func::Abs => {
                match self.node(x).clone() {
                    Node::Num(r) => return self.number(r.abs()),
                    Node::Pi | Node::Func(Func::Abs, _) | Node::Func(Func::Exp, _) => return x,
                    Node::Pow(_, e) => {
                        if let Some(r) = self.as_number(e)
                            && number::is_integer(r)
                            && r.to_integer().is_even()
                        {
                            return x;
                        }
                    }
                    Node::Mul(fs) => {
                        // |c*x| = |c|*|x|
                        if let Node::Num(c) = self.node(fs[0]).clone() {
                            let rest = self.mul(&fs[1..]);
                            let ar = self.func(Func::Abs, rest);
                            let ac = self.number(c.abs());
                            return self.mul2(ac, ar);
                        }
                    }
                    _ => {}
                }
                if let Some(pos) = self.negated(x) {
                    return self.func(Func::Abs, pos);
                }
            }
        }
        self.intern(Node::Func(f, x))
    }

    /// If `x` has a canonical negative sign, `-x`: negative numbers, products with a negative
    /// coefficient, and sums whose first non-constant term has one.
    pub(crate) fn negated(&mut self, x: ExprId) -> Option<ExprId> {
        let negative = match self.node(x) {
            Node::Num(r) => r.is_negative(),
            Node::Mul(fs) => matches!(self.node(fs[0]), Node::Num(c) if c.is_negative()),
            Node::Add(ts) => {
                let first = ts.iter().find(|t| self.as_number(**t).is_none());
                match first {
                    Some(t) => {
                        matches!(self.node(*t), Node::Mul(fs) if matches!(self.node(fs[0]), Node::Num(c) if c.is_negative()))
                    }
                    None => false,
                }
            }
            _ => false,
        };
        negative.then(|| self.neg(x))
    }

    /// Integer exponent helper for callers: `Some(n)` if `e` is an integer constant.
    pub fn as_integer(&self, e: ExprId) -> Option<BigInt> {
        self.as_number(e)
            .filter(|r| number::is_integer(r))
            .map(|r| r.to_integer())
    }
}

/// The work of one rational operation: its length in bits times its length in words (the
/// binary gcd of the normalization), over 16; 1 for a small constant.
pub(crate) fn num_cost(r: &Rational) -> usize {
    let bits = r.numer().bits() + r.denom().bits();
    let words = bits / 64 + 1;
    usize::try_from(1 + bits.saturating_mul(words) / 16).unwrap_or(usize::MAX)
}
