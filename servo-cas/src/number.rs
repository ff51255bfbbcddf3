//! Exact rational numbers and the integer arithmetic the canonical form needs.
//!
//! Constants are arbitrary-precision rationals ([`BigRational`]), so folding never overflows or
//! wraps. Radicals are kept exact: `b^(p/q)` with a rational base is split into a rational
//! coefficient times prime bases with exponents in `(0, 1)` (see [`split_radical`]).

use num_bigint::{BigInt, Sign};
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// An exact rational constant.
pub type Rational = BigRational;

/// `n` as a rational.
pub fn int(n: i64) -> Rational {
    Rational::from_integer(BigInt::from(n))
}

/// `p/q` as a rational; `q` must be non-zero.
pub fn ratio(p: i64, q: i64) -> Rational {
    Rational::new(BigInt::from(p), BigInt::from(q))
}

/// The value as `f64` (nearest representable; huge values become infinite).
pub fn to_f64(r: &Rational) -> f64 {
    if let (Some(n), Some(d)) = (r.numer().to_f64(), r.denom().to_f64())
        && n.is_finite()
        && d.is_finite()
    {
        return n / d;
    }
    // Scale down very large numerators/denominators before dividing.
    let nb = r.numer().bits() as i64;
    let db = r.denom().bits() as i64;
    let shift = (nb.max(db) - 1000).max(0) as u64;
    let n = (r.numer() >> shift).to_f64().unwrap_or(f64::NAN);
    let d = (r.denom() >> shift).to_f64().unwrap_or(f64::NAN);
    n / d
}

/// The exact rational value of a finite `f64` (every finite double is a dyadic rational).
pub fn from_f64(x: f64) -> Option<Rational> {
    Rational::from_float(x)
}

/// `base^exp` for an integer exponent; `None` for `0^negative`.
pub fn pow_int(base: &Rational, exp: &BigInt) -> Option<Rational> {
    if exp.is_zero() {
        return Some(Rational::one());
    }
    if base.is_zero() {
        return if exp.is_negative() {
            None
        } else {
            Some(Rational::zero())
        };
    }
    let e = exp.abs().to_u32()?;
    let numer = num_traits::pow(base.numer().clone(), e as usize);
    let denom = num_traits::pow(base.denom().clone(), e as usize);
    let r = Rational::new(numer, denom);
    Some(if exp.is_negative() { r.recip() } else { r })
}

/// Whether `r` is an integer.
pub fn is_integer(r: &Rational) -> bool {
    r.denom().is_one()
}

/// Exponents above this are not folded (`2^100000` stays symbolic instead of allocating).
const MAX_FOLD_EXPONENT_BITS: u64 = 4096;

/// Whether `base^exp` is small enough to fold into one rational.
pub fn foldable_power(base: &Rational, exp: &BigInt) -> bool {
    let Some(e) = exp.abs().to_u64() else {
        return false;
    };
    let bits = base.numer().bits().max(base.denom().bits());
    bits.saturating_mul(e) <= MAX_FOLD_EXPONENT_BITS
}

/// Trial division bound: integers whose cofactor after trial division exceeds this are kept as
/// one "prime" base. The canonical form stays deterministic either way; only sharing of
/// radicals between huge integers is lost.
const TRIAL_DIVISION_LIMIT: u64 = 1 << 16;

/// Factor a positive integer into `(prime, multiplicity)` pairs, ascending. A cofactor that
/// trial division cannot split is returned as one base.
pub fn factor(n: &BigInt) -> Vec<(BigInt, u64)> {
    debug_assert!(n.is_positive());
    let mut n = n.clone();
    let mut out = Vec::new();
    let mut p: u64 = 2;
    while p <= TRIAL_DIVISION_LIMIT {
        let bp = BigInt::from(p);
        if &bp * &bp > n {
            break;
        }
        let mut k = 0;
        loop {
            let (q, r) = n.div_rem(&bp);
            if !r.is_zero() {
                break;
            }
            n = q;
            k += 1;
        }
        if k > 0 {
            out.push((bp, k));
        }
        p += if p == 2 { 1 } else { 2 };
    }
    if !n.is_one() {
        out.push((n, 1));
    }
    out
}

/// `r^(p/q)` for a positive rational `r` and a non-integer exponent, split into an exact
/// rational coefficient and radical factors `(prime, exponent)` with exponents in `(0, 1)`:
/// `8^(1/2) = 2 * 2^(1/2)`, `2^(-1/2) = 1/2 * 2^(1/2)`, `(1/3)^(1/2) = 1/3 * 3^(1/2)`.
/// `None` if the coefficient would be too large to fold.
pub fn split_radical(r: &Rational, exp: &Rational) -> Option<(Rational, Vec<(BigInt, Rational)>)> {
    debug_assert!(r.is_positive());
    let mut coeff = Rational::one();
    let mut radicals = Vec::new();
    let mut push = |prime: BigInt, e: Rational, coeff: &mut Rational| -> Option<()> {
        // prime^e = prime^floor(e) * prime^frac(e)
        let fl = e.floor();
        let frac = &e - &fl;
        let whole = fl.to_integer();
        let base = Rational::from_integer(prime.clone());
        if !foldable_power(&base, &whole) {
            return None;
        }
        *coeff *= pow_int(&base, &whole)?;
        if !frac.is_zero() {
            radicals.push((prime, frac));
        }
        Some(())
    };
    for (p, k) in factor(r.numer()) {
        push(p, exp * Rational::from_integer(BigInt::from(k)), &mut coeff)?;
    }
    for (p, k) in factor(r.denom()) {
        push(
            p,
            -(exp * Rational::from_integer(BigInt::from(k))),
            &mut coeff,
        )?;
    }
    radicals.sort_by(|a, b| a.0.cmp(&b.0));
    Some((coeff, radicals))
}

/// The exact value of a decimal literal `digits[.digits][(e|E)[+-]digits]` (underscores
/// allowed between digits, as in Rust): `0.1` is 1/10, `2.5e-3` is 1/400. `None` if the text
/// is not such a literal or its exponent exceeds ±10000.
pub fn parse_decimal(text: &str) -> Option<Rational> {
    let text: String = text.chars().filter(|c| *c != '_').collect();
    let (mantissa, exp) = match text.find(['e', 'E']) {
        Some(i) => (&text[..i], text[i + 1..].parse::<i64>().ok()?),
        None => (&text[..], 0),
    };
    let (int_part, frac) = match mantissa.find('.') {
        Some(i) => (&mantissa[..i], &mantissa[i + 1..]),
        None => (mantissa, ""),
    };
    if int_part.is_empty() && frac.is_empty()
        || !int_part
            .bytes()
            .chain(frac.bytes())
            .all(|b| b.is_ascii_digit())
    {
        return None;
    }
    let digits = format!("{int_part}{frac}");
    let m: BigInt = digits.parse().ok()?;
    let scale = exp.checked_sub(frac.len() as i64)?;
    if scale.abs() > 10_000 {
        return None;
    }
    let p = num_traits::pow(BigInt::from(10), scale.unsigned_abs() as usize);
    Some(if scale >= 0 {
        Rational::from_integer(m * p)
    } else {
        Rational::new(m, p)
    })
}

/// Greatest common divisor of two rationals (of numerators over lcm of denominators), positive.
pub fn gcd(a: &Rational, b: &Rational) -> Rational {
    if a.is_zero() {
        return b.abs();
    }
    if b.is_zero() {
        return a.abs();
    }
    Rational::new(a.numer().gcd(b.numer()), a.denom().lcm(b.denom()))
}

/// The sign of a rational as -1, 0 or 1.
pub fn sign(r: &Rational) -> i32 {
    match r.numer().sign() {
        Sign::Minus => -1,
        Sign::NoSign => 0,
        Sign::Plus => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radicals_split_into_coefficient_and_primes() {
        let (c, r) = split_radical(&int(8), &ratio(1, 2)).unwrap();
        assert_eq!(c, int(2));
        assert_eq!(r, vec![(BigInt::from(2), ratio(1, 2))]);
        let (c, r) = split_radical(&int(2), &ratio(-1, 2)).unwrap();
        assert_eq!(c, ratio(1, 2));
        assert_eq!(r, vec![(BigInt::from(2), ratio(1, 2))]);
        let (c, r) = split_radical(&ratio(4, 9), &ratio(1, 2)).unwrap();
        assert_eq!(c, ratio(2, 3));
        assert!(r.is_empty());
        let (c, r) = split_radical(&int(12), &ratio(1, 2)).unwrap();
        assert_eq!(c, int(2));
        assert_eq!(r, vec![(BigInt::from(3), ratio(1, 2))]);
    }

    #[test]
    fn factor_small_and_large() {
        assert_eq!(
            factor(&BigInt::from(360)),
            vec![
                (BigInt::from(2), 3),
                (BigInt::from(3), 2),
                (BigInt::from(5), 1)
            ]
        );
        let big = BigInt::from(1_000_000_007u64) * BigInt::from(998_244_353u64);
        assert_eq!(factor(&big), vec![(big.clone(), 1)]);
    }

    #[test]
    fn to_f64_of_huge_values() {
        let big = pow_int(&int(10), &BigInt::from(400)).unwrap();
        assert!((to_f64(&(&big / (&big * int(3)))) - 1.0 / 3.0).abs() < 1e-15);
    }
}
