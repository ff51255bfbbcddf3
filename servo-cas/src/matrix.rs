//! Symbolic matrices: product, transpose, determinant, solve, rank, null space.
//!
//! Elimination is fraction-free (Bareiss): every update `(p·a_ij − a_ic·a_rj) / p_prev` is an
//! exact polynomial division ([`Cas::exact_quotient`]), so entries stay polynomials of
//! bounded size and no symbolic inverse is ever formed. Pivots are chosen by the zero test
//! ([`Cas::is_zero`]), preferring constant pivots, then the smallest expression.

use std::collections::HashMap;

use crate::cas::Cas;
use crate::error::CasError;
use crate::expr::{ExprId, Symbol};

/// A dense matrix of expressions, row-major.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Matrix {
    rows: usize,
    cols: usize,
    data: Vec<ExprId>,
}

impl Matrix {
    /// A matrix from row-major entries; `data.len()` must be `rows * cols`.
    pub fn new(rows: usize, cols: usize, data: Vec<ExprId>) -> Result<Matrix, CasError> {
        if data.len() != rows * cols {
            return Err(CasError::Shape {
                expected: format!("{} entries for {rows}×{cols}", rows * cols),
                found: format!("{} entries", data.len()),
            });
        }
        Ok(Matrix { rows, cols, data })
    }

    /// A matrix from rows, which must all have the same length.
    pub fn from_rows(rows: Vec<Vec<ExprId>>) -> Result<Matrix, CasError> {
        let cols = rows.first().map_or(0, Vec::len);
        if let Some(bad) = rows.iter().find(|r| r.len() != cols) {
            return Err(CasError::Shape {
                expected: format!("rows of length {cols}"),
                found: format!("a row of length {}", bad.len()),
            });
        }
        let n = rows.len();
        Ok(Matrix {
            rows: n,
            cols,
            data: rows.into_iter().flatten().collect(),
        })
    }

    /// The `rows × cols` matrix of zeros (`zero` is the arena's 0).
    pub fn zeros(rows: usize, cols: usize, zero: ExprId) -> Matrix {
        Matrix {
            rows,
            cols,
            data: vec![zero; rows * cols],
        }
    }

    /// The number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Entry `(i, j)`.
    pub fn get(&self, i: usize, j: usize) -> ExprId {
        self.data[i * self.cols + j]
    }

    /// Set entry `(i, j)`.
    pub fn set(&mut self, i: usize, j: usize, e: ExprId) {
        self.data[i * self.cols + j] = e;
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[ExprId] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Column `j`.
    pub fn column(&self, j: usize) -> Vec<ExprId> {
        (0..self.rows).map(|i| self.get(i, j)).collect()
    }

    /// All entries, row-major.
    pub fn entries(&self) -> &[ExprId] {
        &self.data
    }

    /// The transpose.
    pub fn transpose(&self) -> Matrix {
        let mut data = Vec::with_capacity(self.data.len());
        for j in 0..self.cols {
            for i in 0..self.rows {
                data.push(self.get(i, j));
            }
        }
        Matrix {
            rows: self.cols,
            cols: self.rows,
            data,
        }
    }

    fn swap_rows(&mut self, a: usize, b: usize) {
        for j in 0..self.cols {
            self.data.swap(a * self.cols + j, b * self.cols + j);
        }
    }
}

/// A fraction-free row echelon form.
struct Echelon {
    m: Matrix,
    /// `(row, column)` of each pivot, in order.
    pivots: Vec<(usize, usize)>,
    /// +1 or -1: the parity of the row swaps.
    sign: i64,
}

impl Cas {
    /// `a · b`.
    pub fn mat_mul(&mut self, a: &Matrix, b: &Matrix) -> Result<Matrix, CasError> {
        if a.cols != b.rows {
            return Err(CasError::Shape {
                expected: format!("{} rows on the right", a.cols),
                found: format!("{}", b.rows),
            });
        }
        let mut data = Vec::with_capacity(a.rows * b.cols);
        for i in 0..a.rows {
            for j in 0..b.cols {
                let terms: Vec<ExprId> = (0..a.cols)
                    .map(|k| self.mul2(a.get(i, k), b.get(k, j)))
                    .collect();
                data.push(self.add(&terms));
            }
        }
        Ok(Matrix {
            rows: a.rows,
            cols: b.cols,
            data,
        })
    }

    /// Every entry simplified ([`Cas::simplify`]).
    pub fn mat_simplify(&mut self, a: &Matrix) -> Matrix {
        let data = a.data.iter().map(|e| self.simplify(*e)).collect();
        Matrix {
            rows: a.rows,
            cols: a.cols,
            data,
        }
    }

    /// Every entry with symbols replaced (e.g. parameters by their exact values).
    pub fn mat_substitute(&mut self, a: &Matrix, bindings: &HashMap<Symbol, ExprId>) -> Matrix {
        let data = a
            .data
            .iter()
            .map(|e| self.substitute(*e, bindings))
            .collect();
        Matrix {
            rows: a.rows,
            cols: a.cols,
            data,
        }
    }

    /// Fraction-free elimination on the first `pivot_cols` columns.
    fn echelon(&mut self, a: &Matrix, pivot_cols: usize) -> Echelon {
        let mut m = a.clone();
        let mut prev = self.one();
        let mut r = 0;
        let mut sign = 1;
        let mut pivots = Vec::new();
        for c in 0..pivot_cols.min(m.cols) {
            if r == m.rows || self.over_budget() {
                // Out of budget: the caller's `check_budget` reports it.
                break;
            }
            let Some(p_row) = self.choose_pivot(&m, r, c) else {
                continue;
            };
            if p_row != r {
                m.swap_rows(p_row, r);
                sign = -sign;
            }
            let p = m.get(r, c);
            for i in r + 1..m.rows {
                if self.over_budget() {
                    // A row of a large matrix is thousands of entries: stop within it.
                    break;
                }
                let f = m.get(i, c);
                for j in c + 1..m.cols {
                    // Sparse fast path: (p·0 − f·a_rj)/prev is 0 when f or a_rj is.
                    if m.get(i, j) == self.zero()
                        && (f == self.zero() || m.get(r, j) == self.zero())
                    {
                        continue;
                    }
                    let a1 = self.mul2(p, m.get(i, j));
                    let a2 = self.mul2(f, m.get(r, j));
                    let num = self.sub(a1, a2);
                    let q = self.exact_quotient(num, prev);
                    let q = self.simplify(q);
                    let q = if q != self.zero() && self.is_zero(q) {
                        self.zero()
                    } else {
                        q
                    };
                    m.set(i, j, q);
                }
                m.set(i, c, self.zero());
            }
            // Rows that were above the pivot row keep their entries; rows below now carry
            // the factor p (Bareiss): the next division is by p.
            prev = p;
            pivots.push((r, c));
            r += 1;
        }
        Echelon { m, pivots, sign }
    }

    /// The row (≥ `from`) holding the best non-zero pivot in column `c`: a constant if there
    /// is one, else the smallest expression.
    fn choose_pivot(&mut self, m: &Matrix, from: usize, c: usize) -> Option<usize> {
        let mut best: Option<(usize, (bool, usize))> = None;
        for i in from..m.rows {
            let e = m.get(i, c);
            if e == self.zero() || self.is_zero(e) {
                continue;
            }
            let size = self.dag_size(&[e]);
            self.charge(size);
            let key = (self.as_number(e).is_none(), size);
            if best.as_ref().is_none_or(|(_, k)| key < *k) {
                best = Some((i, key));
            }
        }
        best.map(|(i, _)| i)
    }

    /// The determinant, by Bareiss elimination.
    pub fn det(&mut self, a: &Matrix) -> Result<ExprId, CasError> {
        if a.rows != a.cols {
            return Err(CasError::Shape {
                expected: "a square matrix".into(),
                found: format!("{}×{}", a.rows, a.cols),
            });
        }
        if a.rows == 0 {
            return Ok(self.one());
        }
        let ech = self.echelon(a, a.cols);
        if ech.pivots.len() < a.rows {
            return Ok(self.zero());
        }
        let d = ech.m.get(a.rows - 1, a.cols - 1);
        let d = if ech.sign < 0 { self.neg(d) } else { d };
        Ok(self.simplify(d))
    }

    /// The rank over the symbols the entries contain (generic rank), by fraction-free
    /// elimination with zero-tested pivots.
    pub fn rank(&mut self, a: &Matrix) -> usize {
        self.echelon(a, a.cols).pivots.len()
    }

    /// The rank with some symbols fixed (e.g. parameters, or a configuration), generic in
    /// the rest.
    pub fn rank_at(&mut self, a: &Matrix, values: &HashMap<Symbol, ExprId>) -> usize {
        let s = self.mat_substitute(a, values);
        self.rank(&s)
    }

    /// Solve `a · x = b` fraction-free: returns `(X, D)` with `x = X / D`, `D = ±det(a)`, and
    /// `X` polynomial in the entries. Errors if `a` is singular.
    pub fn solve_fraction_free(
        &mut self,
        a: &Matrix,
        b: &Matrix,
    ) -> Result<(Matrix, ExprId), CasError> {
        let n = a.rows;
        if a.cols != n || b.rows != n {
            return Err(CasError::Shape {
                expected: format!("a square system with {n} rows on both sides"),
                found: format!("{}×{} and {}×{}", a.rows, a.cols, b.rows, b.cols),
            });
        }
        if n == 0 {
            return Ok((Matrix::zeros(0, b.cols, self.zero()), self.one()));
        }
        let mut aug = Vec::with_capacity(n * (n + b.cols));
        for i in 0..n {
            aug.extend_from_slice(a.row(i));
            aug.extend_from_slice(b.row(i));
        }
        let aug = Matrix {
            rows: n,
            cols: n + b.cols,
            data: aug,
        };
        let ech = self.echelon(&aug, n);
        for (k, (_, c)) in ech.pivots.iter().enumerate() {
            if *c != k {
                return Err(CasError::Singular { column: k });
            }
        }
        if ech.pivots.len() < n {
            return Err(CasError::Singular {
                column: ech.pivots.len(),
            });
        }
        let m = ech.m;
        let d = m.get(n - 1, n - 1);
        let mut x = Matrix::zeros(n, b.cols, self.zero());
        for col in 0..b.cols {
            for i in (0..n).rev() {
                let db = self.mul2(d, m.get(i, n + col));
                let mut terms = vec![db];
                for j in i + 1..n {
                    let t = self.mul2(m.get(i, j), x.get(j, col));
                    terms.push(self.neg(t));
                }
                let num = self.add(&terms);
                let xi = self.exact_quotient(num, m.get(i, i));
                let xi = self.simplify(xi);
                x.set(i, col, xi);
            }
        }
        Ok((x, d))
    }

    /// Solve `a · x = b` (never by forming `a⁻¹`); entries have common content cancelled.
    pub fn solve(&mut self, a: &Matrix, b: &Matrix) -> Result<Matrix, CasError> {
        let (x, d) = self.solve_fraction_free(a, b)?;
        let data = x.data.iter().map(|e| self.cancel_content(*e, d)).collect();
        Ok(Matrix {
            rows: x.rows,
            cols: x.cols,
            data,
        })
    }

    /// A basis of the right null space: the columns of `G` with `a · G = 0` (seed Eq. 3.14
    /// for `G` with `H G = 0`), fraction-free where the divisions are exact.
    pub fn null_space(&mut self, a: &Matrix) -> Matrix {
        let ech = self.echelon(a, a.cols);
        let pivot_cols: Vec<usize> = ech.pivots.iter().map(|(_, c)| *c).collect();
        let free: Vec<usize> = (0..a.cols).filter(|c| !pivot_cols.contains(c)).collect();
        let scale = ech
            .pivots
            .last()
            .map_or(self.one(), |(r, c)| ech.m.get(*r, *c));
        let mut g = Matrix::zeros(a.cols, free.len(), self.zero());
        for (k, &f) in free.iter().enumerate() {
            let mut v = vec![self.zero(); a.cols];
            v[f] = scale;
            for &(r, c) in ech.pivots.iter().rev() {
                let mut terms = Vec::new();
                for (j, vj) in v.iter().enumerate().skip(c + 1) {
                    let t = self.mul2(ech.m.get(r, j), *vj);
                    terms.push(t);
                }
                let s = self.add(&terms);
                let ns = self.neg(s);
                let q = self.exact_quotient(ns, ech.m.get(r, c));
                v[c] = self.simplify(q);
            }
            // Remove the common rational/monomial content, so `[1, cos a]` gives
            // `[-cos a, 1]` rather than a multiple of it.
            let v = self.primitive_vector(&v);
            for (i, e) in v.into_iter().enumerate() {
                g.set(i, k, e);
            }
        }
        g
    }

    /// A vector divided by the common content of its entries (when the entries are
    /// polynomials), sign fixed so the last non-zero entry's leading coefficient is positive.
    fn primitive_vector(&mut self, v: &[ExprId]) -> Vec<ExprId> {
        let nonzero: Vec<ExprId> = v.iter().copied().filter(|e| *e != self.zero()).collect();
        let Some(&last) = nonzero.last() else {
            return v.to_vec();
        };
        // Use cancel_content against the last non-zero entry to find the common factor.
        let mut common = last;
        for &e in &nonzero {
            let q = self.cancel_content(e, common);
            // q = e'/common' with the content removed: common / common' is the content.
            if let Some((_, den)) = self.numer_denom(q) {
                let c = self.exact_quotient(common, den);
                if self.as_number(c).is_none() && !self.is_polynomial_factor(c) {
                    return v.to_vec();
                }
                common = c;
            }
        }
        v.iter()
            .map(|e| {
                let q = self.exact_quotient(*e, common);
                self.simplify(q)
            })
            .collect()
    }

    /// Split `e` into numerator and denominator (factors with negative integer exponents).
    pub fn numer_denom(&mut self, e: ExprId) -> Option<(ExprId, ExprId)> {
        let factors: Vec<ExprId> = match self.node(e) {
            crate::Node::Mul(fs) => fs.to_vec(),
            _ => vec![e],
        };
        let mut num = Vec::new();
        let mut den = Vec::new();
        for f in factors {
            match self.node(f) {
                crate::Node::Pow(b, x) if self.as_integer(*x).is_some_and(|k| k < 0.into()) => {
                    let b = *b;
                    let k = -self.as_integer(*x)?;
                    let ke = self.number(crate::Rational::from_integer(k));
                    den.push(self.pow(b, ke));
                }
                _ => num.push(f),
            }
        }
        let n = self.mul(&num);
        let d = self.mul(&den);
        Some((n, d))
    }

    fn is_polynomial_factor(&self, e: ExprId) -> bool {
        !matches!(self.node(e), crate::Node::Pow(_, x) if self.as_integer(*x).is_some_and(|k| k < 0.into()))
    }
}
