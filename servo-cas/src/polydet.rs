//! The determinant of a matrix of univariate polynomials with rational coefficients, by
//! modular evaluation and interpolation.
//!
//! A zero-polynomial pencil of a chain of f masses is an (f+1)×(f+1) matrix in s. The
//! general fraction-free elimination ([`Cas::det`]) carries expressions, and their
//! canonicalization and exact divisions cost minutes at f = 64. Here the rows are scaled to
//! integer coefficients, and for each of enough word-sized primes p the determinant is
//! evaluated at deg + 1 points by elimination over Z_p (skipping zero entries, so banded
//! matrices stay cheap) and interpolated there. The Chinese remainder theorem then gives
//! the exact integer coefficients, since a bound on their size is known in advance
//! (classic modular determinant; no step can fail for an unlucky prime, because
//! elimination over a field computes det mod p whatever the pivots).

use num_bigint::BigInt;
use num_integer::Integer;
use num_traits::{One, Signed, ToPrimitive, Zero};

use crate::cas::Cas;
use crate::error::CasError;
use crate::expr::{ExprId, Symbol};
use crate::matrix::Matrix;
use crate::number::Rational;

impl Cas {
    /// `det(a)` as an expanded polynomial in `s`, when every entry of the square matrix `a`
    /// is a polynomial in `s` with rational coefficients; `None` otherwise (use
    /// [`Cas::det`]). Exact.
    pub fn det_univariate(&mut self, a: &Matrix, s: Symbol) -> Option<Result<ExprId, CasError>> {
        let n = a.rows();
        if a.cols() != n {
            return Some(Err(CasError::Shape {
                expected: "a square matrix".into(),
                found: format!("{}×{}", a.rows(), a.cols()),
            }));
        }
        // Entries as coefficient vectors, lowest degree first (empty: zero).
        let mut entries: Vec<Vec<Rational>> = Vec::with_capacity(n * n);
        for i in 0..n {
            for j in 0..n {
                let e = a.get(i, j);
                if self.is_zero_literal(e) {
                    entries.push(Vec::new());
                    continue;
                }
                let p = self.univariate(e, s).ok()?;
                let mut c = Vec::with_capacity(p.coeffs.len());
                for x in &p.coeffs {
                    c.push(self.as_number(*x)?.clone());
                }
                entries.push(c);
            }
        }
        let coeffs = match det_coefficients(&entries, n) {
            Some(c) => c,
            None => return Some(Ok(self.zero())),
        };
        let se = self.sym_expr(s);
        let mut terms = Vec::new();
        for (k, c) in coeffs.into_iter().enumerate() {
            if c.is_zero() {
                continue;
            }
            let c = self.number(c);
            let p = self.powi(se, k as i64);
            terms.push(self.mul2(c, p));
        }
        Some(Ok(self.add(&terms)))
    }
}

/// The coefficients of det of the n×n polynomial matrix `entries` (row-major coefficient
/// vectors), lowest degree first; `None` when a row is zero.
fn det_coefficients(entries: &[Vec<Rational>], n: usize) -> Option<Vec<Rational>> {
    // Scale row i by the lcm of its denominators: integer rows, det scaled by Π scale_i.
    let mut scale = BigInt::one();
    let mut rows: Vec<Vec<Vec<BigInt>>> = Vec::with_capacity(n);
    let mut degree = 0usize;
    // |every coefficient of det| ≤ Π_i Σ_j ‖a_ij‖₁ (expand the determinant's n! products).
    let mut bound = BigInt::one();
    for i in 0..n {
        let row = &entries[i * n..(i + 1) * n];
        let lcm = row
            .iter()
            .flatten()
            .fold(BigInt::one(), |l, c| l.lcm(c.denom()));
        let ints: Vec<Vec<BigInt>> = row
            .iter()
            .map(|c| c.iter().map(|x| (x * &lcm).to_integer()).collect())
            .collect();
        let norm: BigInt = ints.iter().flatten().map(|x| x.abs()).sum();
        if norm.is_zero() {
            return None;
        }
        degree += row
            .iter()
            .filter(|c| !c.is_empty())
            .map(|c| c.len() - 1)
            .max()?;
        bound *= norm;
        scale *= lcm;
        rows.push(ints);
    }
    // Points 0..=degree; primes until their product exceeds 2·bound (symmetric residues).
    let points = degree + 1;
    let limit = bound * 2u32 + 1u32;
    let mut modulus = BigInt::one();
    let mut primes = Vec::new();
    let mut residues: Vec<Vec<u64>> = Vec::new();
    let mut candidate = (1u64 << 62) - 1;
    while modulus <= limit {
        while !is_prime(candidate) {
            candidate -= 2;
        }
        let p = candidate;
        candidate -= 2;
        let local: Vec<Vec<u64>> = rows
            .iter()
            .flatten()
            .map(|c| c.iter().map(|x| reduce(x, p)).collect())
            .collect();
        let values: Vec<u64> = (0..points as u64)
            .map(|x| {
                let m: Vec<u64> = local.iter().map(|c| horner(c, x, p)).collect();
                det_mod(m, n, p)
            })
            .collect();
        residues.push(interpolate_mod(values, p));
        modulus *= p;
        primes.push(p);
    }
    let coeffs = (0..points)
        .map(|k| {
            let r: Vec<u64> = residues.iter().map(|c| c[k]).collect();
            Rational::new(crt_symmetric(&r, &primes), scale.clone())
        })
        .collect();
    Some(coeffs)
}

fn mul_mod(a: u64, b: u64, p: u64) -> u64 {
    ((a as u128 * b as u128) % p as u128) as u64
}

fn pow_mod(mut a: u64, mut e: u64, p: u64) -> u64 {
    let mut r = 1u64;
    while e > 0 {
        if e & 1 == 1 {
            r = mul_mod(r, a, p);
        }
        a = mul_mod(a, a, p);
        e >>= 1;
    }
    r
}

fn inv_mod(a: u64, p: u64) -> u64 {
    pow_mod(a, p - 2, p)
}

/// Deterministic Miller–Rabin for 64-bit integers.
fn is_prime(n: u64) -> bool {
    if n < 2 {
        return false;
    }
    const BASES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
    for b in BASES {
        if n.is_multiple_of(b) {
            return n == b;
        }
    }
    let (mut d, mut r) = (n - 1, 0);
    while d % 2 == 0 {
        d /= 2;
        r += 1;
    }
    'bases: for b in BASES {
        let mut x = pow_mod(b, d, n);
        if x == 1 || x == n - 1 {
            continue;
        }
        for _ in 1..r {
            x = mul_mod(x, x, n);
            if x == n - 1 {
                continue 'bases;
            }
        }
        return false;
    }
    true
}

fn reduce(x: &BigInt, p: u64) -> u64 {
    let r = x.mod_floor(&BigInt::from(p));
    r.to_u64().unwrap_or(0)
}

fn horner(c: &[u64], x: u64, p: u64) -> u64 {
    c.iter()
        .rev()
        .fold(0, |acc, a| (mul_mod(acc, x, p) + a) % p)
}

/// det of an n×n matrix over Z_p by elimination, touching a row only where its pivot
/// column entry is non-zero.
fn det_mod(mut m: Vec<u64>, n: usize, p: u64) -> u64 {
    let mut det = 1u64;
    for k in 0..n {
        let Some(r) = (k..n).find(|i| m[i * n + k] != 0) else {
            return 0;
        };
        if r != k {
            for j in 0..n {
                m.swap(r * n + j, k * n + j);
            }
            det = (p - det) % p;
        }
        let pivot = m[k * n + k];
        det = mul_mod(det, pivot, p);
        let inv = inv_mod(pivot, p);
        let cols: Vec<usize> = (k + 1..n).filter(|j| m[k * n + j] != 0).collect();
        for i in k + 1..n {
            let a = m[i * n + k];
            if a == 0 {
                continue;
            }
            let factor = mul_mod(a, inv, p);
            for &j in &cols {
                let d = mul_mod(factor, m[k * n + j], p);
                m[i * n + j] = (m[i * n + j] + p - d) % p;
            }
            m[i * n + k] = 0;
        }
    }
    det
}

/// The coefficients mod p (lowest degree first) of the polynomial of degree < len taking
/// `values[x]` at x = 0, 1, …: Newton's divided differences, then Horner on the Newton form.
fn interpolate_mod(mut values: Vec<u64>, p: u64) -> Vec<u64> {
    let n = values.len();
    let inverses: Vec<u64> = (0..n as u64)
        .map(|d| if d == 0 { 0 } else { inv_mod(d, p) })
        .collect();
    for (level, inverse) in inverses.iter().enumerate().skip(1) {
        for k in (level..n).rev() {
            let diff = (values[k] + p - values[k - 1]) % p;
            values[k] = mul_mod(diff, *inverse, p);
        }
    }
    // coeffs ← coeffs · (x − k) + c_k, from the innermost term out.
    let mut coeffs = vec![0u64; n];
    for k in (0..n).rev() {
        for d in (0..n).rev() {
            let shifted = if d > 0 { coeffs[d - 1] } else { 0 };
            let times_k = mul_mod(coeffs[d], k as u64, p);
            coeffs[d] = (shifted + p - times_k) % p;
        }
        coeffs[0] = (coeffs[0] + values[k]) % p;
    }
    coeffs
}

/// The integer x with |x| < Π primes / 2 and x ≡ residues[i] (mod primes[i]) (Garner).
fn crt_symmetric(residues: &[u64], primes: &[u64]) -> BigInt {
    let mut x = BigInt::zero();
    let mut modulus = BigInt::one();
    for (&r, &p) in residues.iter().zip(primes) {
        // x + modulus·t ≡ r (mod p)
        let xm = reduce(&x, p);
        let mm = reduce(&modulus, p);
        let t = mul_mod((r + p - xm) % p, inv_mod(mm, p), p);
        x += &modulus * t;
        modulus *= p;
    }
    let half = &modulus / 2u32;
    if x > half { x - modulus } else { x }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(cas: &mut Cas, n: usize, entries: &[&str]) -> Matrix {
        let data = entries.iter().map(|e| cas.parse(e).unwrap()).collect();
        Matrix::new(n, n, data).unwrap()
    }

    /// The evaluation-interpolation determinant equals the general elimination's.
    fn agrees_with_elimination(cas: &mut Cas, a: &Matrix, s: Symbol) {
        let fast = cas.det_univariate(a, s).unwrap().unwrap();
        let slow = cas.det(a).unwrap();
        let diff = cas.sub(fast, slow);
        assert!(
            cas.is_zero(diff),
            "{} vs {}",
            cas.print(fast),
            cas.print(slow)
        );
    }

    #[test]
    fn agrees_with_fraction_free_elimination() {
        let mut cas = Cas::new();
        let s = cas.symbol("s");
        // A damped three-mass chain pencil with an output row and input column.
        let a = matrix(
            &mut cas,
            4,
            &[
                "s^2 + s/10 + 10",
                "-5 - s/10",
                "0",
                "0",
                "-5 - s/10",
                "2*s^2 + s/5 + 10",
                "-5 - s/10",
                "-1",
                "0",
                "-5 - s/10",
                "s^2 + s/10 + 5",
                "0",
                "0",
                "1",
                "0",
                "0",
            ],
        );
        agrees_with_elimination(&mut cas, &a, s);
    }

    #[test]
    fn large_coefficients_are_reconstructed_over_several_primes() {
        let mut cas = Cas::new();
        let s = cas.symbol("s");
        // Coefficients of the determinant near 10^60: four or more 62-bit primes.
        let a = matrix(
            &mut cas,
            3,
            &[
                "123456789012345*s^2 - 7/3",
                "98765432109876*s + 1",
                "-55555555555555/7",
                "3",
                "s^2 - 31415926535897*s",
                "27182818284590",
                "-11111111111111*s",
                "2/9",
                "s^2 + 16180339887498",
            ],
        );
        agrees_with_elimination(&mut cas, &a, s);
    }

    #[test]
    fn primality_test_is_exact_on_known_cases() {
        for p in [2u64, 3, 5, 97, 1_000_000_007, (1 << 61) - 1] {
            assert!(is_prime(p), "{p}");
        }
        // Composites, including strong pseudoprimes to small bases.
        for c in [
            1u64,
            4,
            561,
            3_215_031_751,
            3_825_123_056_546_413_051,
            (1 << 62) - 1,
        ] {
            assert!(!is_prime(c), "{c}");
        }
    }

    #[test]
    fn needs_row_exchanges_and_finds_singular_matrices() {
        let mut cas = Cas::new();
        let s = cas.symbol("s");
        let a = matrix(&mut cas, 2, &["0", "s", "s^3 - 1/3", "2"]);
        let d = cas.det_univariate(&a, s).unwrap().unwrap();
        let expected = cas.parse("-s^4 + s/3").unwrap();
        assert_eq!(d, expected);
        let singular = matrix(&mut cas, 2, &["s", "s^2", "1", "s"]);
        let d = cas.det_univariate(&singular, s).unwrap().unwrap();
        assert!(cas.is_zero_literal(d));
        let zero_row = matrix(&mut cas, 2, &["s", "1", "0", "0"]);
        let d = cas.det_univariate(&zero_row, s).unwrap().unwrap();
        assert!(cas.is_zero_literal(d));
    }

    #[test]
    fn declines_entries_that_are_not_rational_polynomials_in_s() {
        let mut cas = Cas::new();
        let s = cas.symbol("s");
        for e in ["k*s", "sqrt(2)*s", "1/s"] {
            let a = matrix(&mut cas, 1, &[e]);
            assert!(cas.det_univariate(&a, s).is_none(), "{e}");
        }
    }
}
