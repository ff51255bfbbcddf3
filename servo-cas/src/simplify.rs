//! Rewrites beyond the canonical form: expansion and the Pythagorean identity.

use std::collections::{HashMap, HashSet};

use crate::cas::Cas;
use crate::error::CasError;
use crate::expr::{ExprId, Func, Node};

/// The default term limit of [`Cas::expand`]: past it, expansion is refused with
/// [`CasError::ExpressionSwell`] instead of exhausting memory.
pub const DEFAULT_EXPAND_LIMIT: usize = 200_000;

impl Cas {
    /// Expand products of sums and positive integer powers of sums, everywhere (also inside
    /// function arguments and denominators). Memoised.
    pub fn expand(&mut self, e: ExprId) -> Result<ExprId, CasError> {
        self.expand_limited(e, DEFAULT_EXPAND_LIMIT)
    }

    /// [`Cas::expand`] with an explicit limit on the number of terms of any intermediate sum.
    pub fn expand_limited(&mut self, e: ExprId, limit: usize) -> Result<ExprId, CasError> {
        if let Some(&x) = self.expand_memo.get(&e) {
            return Ok(x);
        }
        let mut map: HashMap<ExprId, ExprId> = HashMap::new();
        for n in self.topological_order(&[e]) {
            self.check_budget()?;
            if let Some(&x) = self.expand_memo.get(&n) {
                map.insert(n, x);
                continue;
            }
            let rebuilt = self.rebuild_node(n, &map);
            let x = match self.node(rebuilt).clone() {
                Node::Mul(fs) => self.expand_product(&fs, limit)?,
                Node::Pow(b, x) => match (self.node(b), self.as_integer(x)) {
                    (Node::Add(_), Some(k)) if k > num_bigint::BigInt::from(1) => {
                        let k: usize = k.try_into().map_err(|_| CasError::ExpressionSwell {
                            terms: usize::MAX,
                            limit,
                        })?;
                        self.expand_product(&vec![b; k], limit)?
                    }
                    _ => rebuilt,
                },
                _ => rebuilt,
            };
            map.insert(n, x);
            self.expand_memo.insert(n, x);
        }
        Ok(map[&e])
    }

    /// Multiply out factors whose sums are already expanded.
    fn expand_product(&mut self, factors: &[ExprId], limit: usize) -> Result<ExprId, CasError> {
        let mut acc: Vec<ExprId> = vec![self.one()];
        for &f in factors {
            let terms: Vec<ExprId> = match self.node(f) {
                Node::Add(ts) => ts.to_vec(),
                _ => vec![f],
            };
            self.check_budget()?;
            let n = acc.len().saturating_mul(terms.len());
            if n > limit {
                return Err(CasError::ExpressionSwell { terms: n, limit });
            }
            let mut next = Vec::with_capacity(n);
            for a in &acc {
                self.check_budget()?;
                for t in &terms {
                    next.push(self.mul2(*a, *t));
                }
            }
            // Collect like terms as we go to keep intermediate sums small.
            let s = self.add(&next);
            acc = match self.node(s) {
                Node::Add(ts) => ts.to_vec(),
                _ => vec![s],
            };
        }
        Ok(self.add(&acc))
    }

    /// Simplify: the canonical form plus the Pythagorean identity on every sum, applied
    /// bottom-up until no rule applies. For terms `c·R·f(a)²` with `f` in {sin, cos}:
    /// `c·R·sin(a)² + c·R·cos(a)² = c·R`, `c·R − c·R·cos(a)² = c·R·sin(a)²` and
    /// `c·R − c·R·sin(a)² = c·R·cos(a)²`. Each rule removes a term, so it terminates.
    /// Sums are not expanded first; use [`Cas::expand`] for that.
    pub fn simplify(&mut self, e: ExprId) -> ExprId {
        if let Some(&x) = self.simplify_memo.get(&e) {
            return x;
        }
        if self.over_budget() {
            // Before the walk below, which alone is linear in the size of `e`.
            return e;
        }
        let order = self.topological_order(&[e]);
        self.charge(order.len());
        let mut map: HashMap<ExprId, ExprId> = HashMap::new();
        for n in order {
            if self.over_budget() {
                // Out of budget: the caller's `check_budget` reports it; nothing is memoised.
                return e;
            }
            if let Some(&x) = self.simplify_memo.get(&n) {
                map.insert(n, x);
                continue;
            }
            let rebuilt = self.rebuild_node(n, &map);
            let x = if matches!(self.node(rebuilt), Node::Add(_)) {
                self.pythagoras(rebuilt)
            } else {
                rebuilt
            };
            map.insert(n, x);
            self.simplify_memo.insert(n, x);
        }
        map[&e]
    }

    /// Apply the Pythagorean rules to one sum until none applies.
    fn pythagoras(&mut self, sum: ExprId) -> ExprId {
        let mut current = sum;
        'outer: loop {
            if self.over_budget() {
                return current;
            }
            let terms: Vec<ExprId> = match self.node(current) {
                Node::Add(ts) => ts.to_vec(),
                _ => return current,
            };
            self.charge(terms.len());
            let present: HashSet<ExprId> = terms.iter().copied().collect();
            for &t in &terms {
                for (f, arg) in self.squared_trig_factors(t) {
                    let other = if f == Func::Sin { Func::Cos } else { Func::Sin };
                    let fa = self.func(f, arg);
                    let ga = self.func(other, arg);
                    let f2inv = self.powi(fa, -2);
                    let g2 = self.powi(ga, 2);
                    // r = t / f(a)^2 = c·R
                    let r = self.mul2(t, f2inv);
                    // rule 1: c·R·f² + c·R·g² -> c·R
                    let partner = self.mul2(r, g2);
                    if partner != t && present.contains(&partner) {
                        current = self.replace_terms(&terms, &[t, partner], r);
                        continue 'outer;
                    }
                    // rules 2, 3: -c·R + c·R·f² -> -c·R·g²
                    let neg_r = self.neg(r);
                    if present.contains(&neg_r) {
                        let ng = self.mul2(neg_r, g2);
                        current = self.replace_terms(&terms, &[t, neg_r], ng);
                        continue 'outer;
                    }
                }
            }
            return current;
        }
    }

    fn replace_terms(&mut self, terms: &[ExprId], remove: &[ExprId], add: ExprId) -> ExprId {
        let mut kept: Vec<ExprId> = terms
            .iter()
            .copied()
            .filter(|t| !remove.contains(t))
            .collect();
        kept.push(add);
        self.add(&kept)
    }

    /// The `(f, a)` with `f(a)^k`, `k ≥ 2` an integer, among the factors of a term.
    fn squared_trig_factors(&self, t: ExprId) -> Vec<(Func, ExprId)> {
        let factors: Vec<ExprId> = match self.node(t) {
            Node::Mul(fs) => fs.to_vec(),
            _ => vec![t],
        };
        factors
            .into_iter()
            .filter_map(|f| match self.node(f) {
                Node::Pow(b, x) => {
                    let k = self.as_integer(*x)?;
                    if k < num_bigint::BigInt::from(2) {
                        return None;
                    }
                    match self.node(*b) {
                        Node::Func(g @ (Func::Sin | Func::Cos), a) => Some((*g, *a)),
                        _ => None,
                    }
                }
                _ => None,
            })
            .collect()
    }
}

/// The most terms an angle sum inside sin/cos may have for [`Cas::reduce_trig`] to expand
/// it, and the largest integer multiple it expands (`sin(4a)`): beyond, the addition formulas
/// multiply terms faster than a hand derivation would use them.
const MAX_ANGLE_TERMS: usize = 4;
const MAX_ANGLE_MULTIPLE: i64 = 4;

impl Cas {
    /// The trigonometric canonical form of a sum of products: sines and cosines of sums of
    /// angles expanded by the addition formulas into functions of the single angles, the
    /// products multiplied out, and `sin(x)^k` (k ≥ 2) rewritten as `sin(x)^(k−2)(1 −
    /// cos(x)^2)` until every sine appears at most linearly in each term. Two trigonometric
    /// polynomials that are equal have the same canonical form, so `sin(a)sin(a + b) +
    /// cos(a)cos(a + b)` becomes `cos(b)`, as a hand derivation writes it. The form can be
    /// larger than the input (`cos(a + b)` becomes two terms): callers keep the smaller.
    /// Expressions without sin or cos are returned unchanged.
    pub fn reduce_trig(&mut self, e: ExprId) -> Result<ExprId, CasError> {
        let has_trig = self
            .topological_order(&[e])
            .iter()
            .any(|n| matches!(self.node(*n), Node::Func(Func::Sin | Func::Cos, _)));
        if !has_trig {
            return Ok(e);
        }
        let split = self.expand_angle_sums(e)?;
        let mut current = self.expand(split)?;
        // sin² → 1 − cos², term by term, until no term holds a sine squared.
        loop {
            self.check_budget()?;
            let terms: Vec<ExprId> = match self.node(current) {
                Node::Add(ts) => ts.to_vec(),
                _ => vec![current],
            };
            let mut changed = false;
            let mut next = Vec::with_capacity(terms.len() + 4);
            for t in terms {
                let squared = self
                    .squared_trig_factors(t)
                    .into_iter()
                    .find(|(f, _)| *f == Func::Sin);
                match squared {
                    Some((_, x)) => {
                        let s = self.sin(x);
                        let c = self.cos(x);
                        let s_inv2 = self.powi(s, -2);
                        let rest = self.mul2(t, s_inv2);
                        let c2 = self.powi(c, 2);
                        let minus = self.mul2(rest, c2);
                        next.push(rest);
                        next.push(self.neg(minus));
                        changed = true;
                    }
                    None => next.push(t),
                }
            }
            current = self.add(&next);
            if !changed {
                return Ok(current);
            }
        }
    }

    /// `e` with every `sin(s)` and `cos(s)` of an angle sum `s` (at most [`MAX_ANGLE_TERMS`]
    /// terms, integer multiples up to [`MAX_ANGLE_MULTIPLE`]) written by the addition
    /// formulas in the functions of its terms.
    fn expand_angle_sums(&mut self, e: ExprId) -> Result<ExprId, CasError> {
        let mut map: HashMap<ExprId, ExprId> = HashMap::new();
        for n in self.topological_order(&[e]) {
            self.check_budget()?;
            let rebuilt = self.rebuild_node(n, &map);
            let x = match self.node(rebuilt).clone() {
                Node::Func(f @ (Func::Sin | Func::Cos), arg) => {
                    let (s, c) = self.sin_cos_of_sum(arg);
                    if f == Func::Sin { s } else { c }
                }
                _ => rebuilt,
            };
            map.insert(n, x);
        }
        Ok(map[&e])
    }

    /// (sin x, cos x) with x split into its terms and integer multiples where that is
    /// within the limits; the plain functions otherwise.
    fn sin_cos_of_sum(&mut self, x: ExprId) -> (ExprId, ExprId) {
        let plain = |cas: &mut Cas| (cas.sin(x), cas.cos(x));
        match self.node(x).clone() {
            Node::Add(terms) if terms.len() <= MAX_ANGLE_TERMS => {
                let (s0, c0) = self.sin_cos_of_sum(terms[0]);
                let rest = if terms.len() == 2 {
                    terms[1]
                } else {
                    self.add(&terms[1..])
                };
                let (s1, c1) = self.sin_cos_of_sum(rest);
                // sin(a + b) = sin a cos b + cos a sin b, cos(a + b) = cos a cos b − sin a sin b.
                let (p, q) = (self.mul2(s0, c1), self.mul2(c0, s1));
                let sin = self.add(&[p, q]);
                let (r, u) = (self.mul2(c0, c1), self.mul2(s0, s1));
                let nu = self.neg(u);
                let cos = self.add(&[r, nu]);
                (sin, cos)
            }
            _ => {
                let (k, atom) = self.split_coefficient(x);
                let Some(k) = k
                    .is_integer()
                    .then(|| num_traits::ToPrimitive::to_i64(&k.to_integer()))
                    .flatten()
                else {
                    return plain(self);
                };
                if !(2..=MAX_ANGLE_MULTIPLE).contains(&k.abs()) {
                    return plain(self);
                }
                // k·a = (k − 1)·a + a (sign: sin(−y) = −sin y, cos(−y) = cos y).
                let (s1, c1) = (self.sin(atom), self.cos(atom));
                let (mut s, mut c) = (s1, c1);
                for _ in 1..k.abs() {
                    let (p, q) = (self.mul2(s, c1), self.mul2(c, s1));
                    let (r, u) = (self.mul2(c, c1), self.mul2(s, s1));
                    let nu = self.neg(u);
                    (s, c) = (self.add(&[p, q]), self.add(&[r, nu]));
                }
                if k < 0 {
                    s = self.neg(s);
                }
                (s, c)
            }
        }
    }
}

impl Cas {
    /// A sum whose terms all have the same denominator written as one fraction, `a/d + b/d →
    /// (a + b)/d`, the numerators collected; anything else is returned unchanged.
    pub fn over_common_denominator(&mut self, e: ExprId) -> ExprId {
        let Node::Add(terms) = self.node(e).clone() else {
            return e;
        };
        let mut denominator: Option<ExprId> = None;
        let mut numerators = Vec::with_capacity(terms.len());
        for t in terms.iter() {
            let factors: Vec<ExprId> = match self.node(*t) {
                Node::Mul(fs) => fs.to_vec(),
                _ => vec![*t],
            };
            let (mut numer, mut denom) = (Vec::new(), Vec::new());
            for f in factors {
                match self.node(f).clone() {
                    Node::Pow(b, x)
                        if self
                            .as_number(x)
                            .is_some_and(num_traits::Signed::is_negative) =>
                    {
                        let positive = self.neg(x);
                        denom.push(self.pow(b, positive));
                    }
                    _ => numer.push(f),
                }
            }
            let d = self.mul(&denom);
            match denominator {
                None => denominator = Some(d),
                Some(previous) if previous == d => {}
                Some(_) => return e,
            }
            numerators.push(self.mul(&numer));
        }
        let Some(d) = denominator else {
            return e;
        };
        if d == self.one() {
            return e;
        }
        let n = self.add(&numerators);
        let inverse = self.powi(d, -1);
        self.mul2(n, inverse)
    }
}
