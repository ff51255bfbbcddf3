//! Polynomials: univariate coefficients (transfer functions) and multivariate exact division
//! (the fraction-free matrix algorithms).
//!
//! A multivariate polynomial is read off an expanded expression over *kernels*: every factor
//! that is not a number or an integer power is a kernel (symbols, `sin(a)`, `sqrt(2)`,
//! `(a + b)^-1`'s base `a + b`, …). Kernels are treated as independent indeterminates, with
//! integer (possibly negative) exponents — a Laurent polynomial.

use std::collections::BTreeMap;

use num_bigint::BigInt;
use num_traits::{One, ToPrimitive, Zero};

use crate::cas::{Cas, num_cost};
use crate::error::CasError;
use crate::expr::{ExprId, Node, Symbol};
use crate::number::{self, Rational};

/// A Laurent polynomial over kernels, terms keyed by exponent vectors (lexicographic order:
/// the last key is the leading term).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MPoly {
    terms: BTreeMap<Vec<i64>, Rational>,
}

/// The kernel list shared by the polynomials of one computation.
#[derive(Debug, Default)]
pub(crate) struct Kernels {
    list: Vec<ExprId>,
}

impl Kernels {
    fn index(&mut self, k: ExprId) -> usize {
        match self.list.iter().position(|x| *x == k) {
            Some(i) => i,
            None => {
                self.list.push(k);
                self.list.len() - 1
            }
        }
    }
}

impl MPoly {
    fn pad(&mut self, n: usize) {
        let old = std::mem::take(&mut self.terms);
        for (mut k, c) in old {
            k.resize(n, 0);
            self.terms.insert(k, c);
        }
    }

    fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }

    /// Shift so every exponent is ≥ 0 with at least one term at 0 per kernel; returns the
    /// shift applied.
    fn normalize(&mut self, n: usize) -> Vec<i64> {
        let mut mins = vec![i64::MAX; n];
        for k in self.terms.keys() {
            for (m, e) in mins.iter_mut().zip(k) {
                *m = (*m).min(*e);
            }
        }
        for m in &mut mins {
            if *m == i64::MAX {
                *m = 0;
            }
        }
        let old = std::mem::take(&mut self.terms);
        for (k, c) in old {
            let shifted: Vec<i64> = k.iter().zip(&mins).map(|(e, m)| e - m).collect();
            self.terms.insert(shifted, c);
        }
        mins
    }

    /// Exact division in the polynomial ring; `None` if `divisor` does not divide `self`, or
    /// after 10⁶ quotient terms or once the work passes `allowance` (the arena's budget
    /// left): the caller then keeps the plain quotient, which is just as exact.
    /// Returns the work done as well: one unit per term update plus the size of its
    /// rational coefficient.
    fn exact_div(&self, divisor: &MPoly, allowance: u64) -> (Option<MPoly>, u64) {
        let Some((lead_key, lead_coeff)) = divisor.terms.iter().next_back() else {
            return (None, 0);
        };
        let mut rem = self.clone();
        let mut quot = MPoly {
            terms: BTreeMap::new(),
        };
        let (mut work, mut steps) = (0u64, 0usize);
        while let Some((rk, rc)) = rem.terms.iter().next_back() {
            steps += 1;
            if work > allowance || steps > 1_000_000 {
                return (None, work);
            }
            if rk.iter().zip(lead_key).any(|(a, b)| a < b) {
                return (None, work);
            }
            let qk: Vec<i64> = rk.iter().zip(lead_key).map(|(a, b)| a - b).collect();
            let qc = rc / lead_coeff;
            for (dk, dc) in &divisor.terms {
                let key: Vec<i64> = dk.iter().zip(&qk).map(|(a, b)| a + b).collect();
                let entry = rem.terms.entry(key.clone()).or_insert_with(Rational::zero);
                *entry -= &qc * dc;
                work = work.saturating_add(1 + num_cost(entry) as u64);
                if entry.is_zero() {
                    rem.terms.remove(&key);
                }
            }
            *quot.terms.entry(qk).or_insert_with(Rational::zero) += qc;
        }
        quot.terms.retain(|_, c| !c.is_zero());
        (Some(quot), work)
    }
}

impl Cas {
    /// Read an expanded expression as a Laurent polynomial over kernels.
    pub(crate) fn read_mpoly(
        &mut self,
        e: ExprId,
        kernels: &mut Kernels,
    ) -> Result<MPoly, CasError> {
        let x = self.expand(e)?;
        let terms: Vec<ExprId> = match self.node(x) {
            Node::Add(ts) => ts.to_vec(),
            _ => vec![x],
        };
        let mut poly = MPoly {
            terms: BTreeMap::new(),
        };
        self.charge(terms.len());
        for t in terms {
            if t == self.zero() {
                continue;
            }
            let (c, rest) = self.split_coefficient(t);
            let factors: Vec<ExprId> = match self.node(rest) {
                Node::Mul(fs) => fs.to_vec(),
                _ if rest == self.one() => Vec::new(),
                _ => vec![rest],
            };
            let mut key: Vec<(usize, i64)> = Vec::new();
            for f in factors {
                let (base, k) = match self.node(f) {
                    Node::Pow(b, x) => match self.as_integer(*x).and_then(|n| n.to_i64()) {
                        Some(k) => (*b, k),
                        None => (f, 1),
                    },
                    _ => (f, 1),
                };
                key.push((kernels.index(base), k));
            }
            let mut exps = vec![0i64; kernels.list.len()];
            for (i, k) in key {
                exps[i] += k;
            }
            *poly.terms.entry(exps).or_insert_with(Rational::zero) += c;
        }
        poly.terms.retain(|_, c| !c.is_zero());
        Ok(poly)
    }

    pub(crate) fn write_mpoly(
        &mut self,
        p: &MPoly,
        kernels: &Kernels,
        shift: Option<&[i64]>,
    ) -> ExprId {
        let mut terms = Vec::with_capacity(p.terms.len());
        for (k, c) in &p.terms {
            let mut fs = vec![self.number(c.clone())];
            for (i, e) in k.iter().enumerate() {
                let e = e + shift.map_or(0, |s| s.get(i).copied().unwrap_or(0));
                if e != 0 {
                    let ei = self.int(e);
                    fs.push(self.pow(kernels.list[i], ei));
                }
            }
            terms.push(self.mul(&fs));
        }
        self.add(&terms)
    }

    /// Numerator and denominator as polynomials over one shared kernel list, padded to its
    /// length; `None` if either cannot be expanded.
    fn read_fraction(&mut self, n: ExprId, d: ExprId) -> Option<(Kernels, MPoly, MPoly)> {
        let mut ks = Kernels::default();
        let mut pn = self.read_mpoly(n, &mut ks).ok()?;
        let mut pd = self.read_mpoly(d, &mut ks).ok()?;
        let len = ks.list.len();
        pn.pad(len);
        pd.pad(len);
        Some((ks, pn, pd))
    }

    /// `n / d` as an expanded polynomial when the division is exact over the kernels (the
    /// divisions of Bareiss elimination are); otherwise the plain quotient `n * d^-1`.
    pub fn exact_quotient(&mut self, n: ExprId, d: ExprId) -> ExprId {
        if d == self.one() {
            return n;
        }
        if n == self.zero() {
            return n;
        }
        let Some((ks, mut pn, mut pd)) = self.read_fraction(n, d) else {
            return self.div(n, d);
        };
        if pd.is_zero() {
            return self.undefined();
        }
        let len = ks.list.len();
        let sn = pn.normalize(len);
        let sd = pd.normalize(len);
        let (quotient, work) = pn.exact_div(&pd, self.work_left());
        self.charge(usize::try_from(work).unwrap_or(usize::MAX));
        match quotient {
            Some(q) => {
                let shift: Vec<i64> = sn.iter().zip(&sd).map(|(a, b)| a - b).collect();
                self.write_mpoly(&q, &ks, Some(&shift))
            }
            None => self.div(n, d),
        }
    }

    /// `n / d` with the common monomial content and rational content of numerator and
    /// denominator cancelled (`(m2 - m2*c^2)/(m1*m2 + m2^2)` → `(1 - c^2)/(m1 + m2)`), the
    /// denominator made monic in its leading term's sign.
    pub fn cancel_content(&mut self, n: ExprId, d: ExprId) -> ExprId {
        let Some((ks, pn, pd)) = self.read_fraction(n, d) else {
            return self.div(n, d);
        };
        if pd.is_zero() {
            return self.undefined();
        }
        if pn.is_zero() {
            return self.zero();
        }
        let len = ks.list.len();
        // Monomial gcd: the minimum exponent of each kernel over both polynomials.
        let mut mins = vec![i64::MAX; len];
        let mut content = Rational::zero();
        for (k, c) in pn.terms.iter().chain(pd.terms.iter()) {
            for (m, e) in mins.iter_mut().zip(k) {
                *m = (*m).min(*e);
            }
            content = number::gcd(&content, c);
        }
        let scale = |p: &MPoly| MPoly {
            terms: p
                .terms
                .iter()
                .map(|(k, c)| {
                    (
                        k.iter().zip(&mins).map(|(e, m)| e - m).collect(),
                        c / &content,
                    )
                })
                .collect(),
        };
        let (qn, qd) = (scale(&pn), scale(&pd));
        let mut num = self.write_mpoly(&qn, &ks, None);
        let mut den = self.write_mpoly(&qd, &ks, None);
        // Sign convention: the denominator's first term (canonical order) is positive.
        if let Some(pos) = self.negated(den) {
            den = pos;
            num = self.neg(num);
        }
        self.div(num, den)
    }
}

/// A polynomial in one symbol with expression coefficients, lowest degree first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UniPoly {
    /// The indeterminate.
    pub var: Symbol,
    /// `coeffs[k]` multiplies `var^k`; the last entry is non-zero (empty for the zero
    /// polynomial).
    pub coeffs: Vec<ExprId>,
}

impl UniPoly {
    /// The degree; `None` for the zero polynomial.
    pub fn degree(&self) -> Option<usize> {
        self.coeffs.len().checked_sub(1)
    }

    /// The leading coefficient; `None` for the zero polynomial.
    pub fn leading_coefficient(&self) -> Option<ExprId> {
        self.coeffs.last().copied()
    }
}

impl Cas {
    /// `e` as a polynomial in `var` (after expansion). Coefficients are simplified and zero
    /// tested, so the degree is exact.
    pub fn univariate(&mut self, e: ExprId, var: Symbol) -> Result<UniPoly, CasError> {
        let x = self.expand(e)?;
        let terms: Vec<ExprId> = match self.node(x) {
            Node::Add(ts) => ts.to_vec(),
            _ => vec![x],
        };
        let mut by_degree: BTreeMap<usize, Vec<ExprId>> = BTreeMap::new();
        let v = self.sym_expr(var);
        for t in terms {
            let factors: Vec<ExprId> = match self.node(t) {
                Node::Mul(fs) => fs.to_vec(),
                _ => vec![t],
            };
            let mut degree = 0usize;
            let mut rest = Vec::new();
            for f in factors {
                let (base, k) = match self.node(f) {
                    Node::Pow(b, x) => (*b, self.as_integer(*x)),
                    _ => (f, Some(BigInt::one())),
                };
                if base == v {
                    match k.and_then(|k| k.to_usize()) {
                        Some(k) => degree += k,
                        None => return Err(self.not_polynomial(var, t)),
                    }
                } else if self.depends_on(f, var) {
                    return Err(self.not_polynomial(var, t));
                } else {
                    rest.push(f);
                }
            }
            let c = self.mul(&rest);
            by_degree.entry(degree).or_default().push(c);
        }
        let top = by_degree.keys().next_back().copied().map_or(0, |d| d + 1);
        let mut coeffs = vec![self.zero(); top];
        for (d, cs) in by_degree {
            let s = self.add(&cs);
            coeffs[d] = self.simplify(s);
        }
        while let Some(&c) = coeffs.last() {
            if self.is_zero(c) {
                coeffs.pop();
            } else {
                break;
            }
        }
        Ok(UniPoly { var, coeffs })
    }

    fn not_polynomial(&self, var: Symbol, term: ExprId) -> CasError {
        CasError::NotPolynomial {
            symbol: self.symbol_name(var).to_owned(),
            term: self.print(term),
        }
    }
}
