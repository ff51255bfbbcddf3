//! Exact rationals over i128, and the [`Scalar`] trait that lets the chain's recursions
//! (Eqs. 4.70–4.74, [`crate::references::chain`]) run in exact arithmetic or in f64.
//!
//! Deliberately not servo-cas's big rationals: the references share no code with the
//! compiler they check. i128 suffices for the seed's chains (f ≤ 10, tenths as parameters);
//! every operation panics on overflow rather than rounding.

use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// An exact rational n/d over i128, always normalized (d > 0, gcd(n, d) = 1); the number
/// type of the exact chain inverse (Eqs. 4.70–4.74). Every operation panics on overflow.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Q {
    n: i128,
    d: i128,
}

fn gcd(a: i128, b: i128) -> i128 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

impl Q {
    /// n/d, normalized; panics on d = 0.
    pub fn new(n: i128, d: i128) -> Q {
        assert!(d != 0, "rational with zero denominator");
        let g = gcd(n, d).max(1);
        let s = if d < 0 { -1 } else { 1 };
        Q {
            n: s * n / g,
            d: s * d / g,
        }
    }
    /// The integer n.
    pub const fn int(n: i128) -> Q {
        Q { n, d: 1 }
    }
    /// The numerator (carries the sign).
    pub fn numer(self) -> i128 {
        self.n
    }
    /// The denominator (positive).
    pub fn denom(self) -> i128 {
        self.d
    }
    /// Whether the value is 0.
    pub fn is_zero(self) -> bool {
        self.n == 0
    }
    /// Correctly rounded for |n|, d < 2^53 (every value the seed's references take);
    /// otherwise one rounding of each.
    pub fn to_f64(self) -> f64 {
        self.n as f64 / self.d as f64
    }
    /// `p` or `p/q` (also the Display form of servo-cas's big rationals, so that the tests
    /// can read the compiler's exact coefficients).
    pub fn parse(s: &str) -> Option<Q> {
        let s = s.trim();
        match s.split_once('/') {
            Some((a, b)) => Some(Q::new(a.trim().parse().ok()?, b.trim().parse().ok()?)),
            None => Some(Q::int(s.parse().ok()?)),
        }
    }
    /// self^e.
    pub fn pow(self, e: u32) -> Q {
        (0..e).fold(Q::int(1), |r, _| r * self)
    }
}

fn ck(v: Option<i128>) -> i128 {
    v.expect("i128 overflow in exact rational arithmetic")
}

impl Add for Q {
    type Output = Q;
    fn add(self, o: Q) -> Q {
        let g = gcd(self.d, o.d);
        let (a, b) = (self.d / g, o.d / g);
        Q::new(
            ck(ck(self.n.checked_mul(b)).checked_add(ck(o.n.checked_mul(a)))),
            ck(self.d.checked_mul(b)),
        )
    }
}
impl Neg for Q {
    type Output = Q;
    fn neg(self) -> Q {
        Q {
            n: -self.n,
            d: self.d,
        }
    }
}
impl Sub for Q {
    type Output = Q;
    fn sub(self, o: Q) -> Q {
        self + (-o)
    }
}
impl Mul for Q {
    type Output = Q;
    fn mul(self, o: Q) -> Q {
        // Cross-cancel first to keep the intermediates small.
        let g1 = gcd(self.n, o.d).max(1);
        let g2 = gcd(o.n, self.d).max(1);
        Q::new(
            ck((self.n / g1).checked_mul(o.n / g2)),
            ck((self.d / g2).checked_mul(o.d / g1)),
        )
    }
}
impl Div for Q {
    type Output = Q;
    fn div(self, o: Q) -> Q {
        assert!(!o.is_zero(), "division by zero");
        self * Q::new(o.d, o.n)
    }
}
impl fmt::Debug for Q {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.d == 1 {
            write!(f, "{}", self.n)
        } else {
            write!(f, "{}/{}", self.n, self.d)
        }
    }
}
impl fmt::Display for Q {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// The number types the chain's recursions (Eqs. 4.70–4.74) run in: exact [`Q`] or f64.
pub trait Scalar:
    Copy
    + PartialEq
    + fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// 0.
    fn zero() -> Self;
    /// 1.
    fn one() -> Self;
    /// The nearest f64 (exact for f64).
    fn to_f64(self) -> f64;
}

impl Scalar for Q {
    fn zero() -> Q {
        Q::int(0)
    }
    fn one() -> Q {
        Q::int(1)
    }
    fn to_f64(self) -> f64 {
        Q::to_f64(self)
    }
}

impl Scalar for f64 {
    fn zero() -> f64 {
        0.0
    }
    fn one() -> f64 {
        1.0
    }
    fn to_f64(self) -> f64 {
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_is_exact_and_normalized() {
        let (a, b) = (Q::new(6, -4), Q::new(1, 6));
        assert_eq!((a.numer(), a.denom()), (-3, 2));
        assert_eq!(a + b, Q::new(-4, 3));
        assert_eq!(a - b, Q::new(-5, 3));
        assert_eq!(a * b, Q::new(-1, 4));
        assert_eq!(a / b, Q::int(-9));
        assert_eq!(Q::new(2, 3).pow(3), Q::new(8, 27));
        assert_eq!(Q::parse(" -12/8 "), Some(Q::new(-3, 2)));
        assert_eq!(Q::parse("7"), Some(Q::int(7)));
        assert_eq!(Q::parse("x"), None);
        assert_eq!(format!("{} {}", Q::new(3, 6), Q::int(4)), "1/2 4");
        assert_eq!(Q::new(1, 3).to_f64(), 1.0 / 3.0);
    }
}
