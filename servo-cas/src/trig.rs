//! Exact values of sin, cos and tan at the angles users write.
//!
//! Arguments that are rational multiples `c·π` with the denominator of `c` in {1, 2, 3, 4, 6}
//! fold to exact constants (`cos(pi/2) = 0`, `sin(pi/4) = sqrt(2)/2`, `tan(pi/2)` undefined).
//! The seed's cases hinge on it: with `alpha = pi/2` the coupling `cos(alpha)` must vanish
//! exactly, or the realization of Table 1 comes out wrong.

use num_bigint::BigInt;
use num_integer::Integer;
use num_traits::{ToPrimitive, Zero};

use crate::cas::Cas;
use crate::expr::{ExprId, Func, Node};
use crate::number::Rational;

/// `c` if `x` is `c·π` for a rational `c` (including 0).
pub fn pi_multiple(cas: &Cas, x: ExprId) -> Option<Rational> {
    match cas.node(x) {
        Node::Num(r) if r.is_zero() => Some(r.clone()),
        Node::Pi => Some(crate::number::int(1)),
        Node::Mul(fs) if fs.len() == 2 => match (cas.node(fs[0]), cas.node(fs[1])) {
            (Node::Num(c), Node::Pi) => Some(c.clone()),
            _ => None,
        },
        _ => None,
    }
}

/// The exact value of `f(x)`, if `x` is a multiple of π/6 or π/4.
pub fn exact_value(cas: &mut Cas, f: Func, x: ExprId) -> Option<ExprId> {
    let c = pi_multiple(cas, x)?;
    // n = 12 c must be an integer: multiples of pi/12 cover pi/6 and pi/4.
    let twelve = c * Rational::from_integer(BigInt::from(12));
    if !num_traits::One::is_one(twelve.denom()) {
        return None;
    }
    let n = twelve.to_integer().mod_floor(&BigInt::from(24)).to_i64()?;
    if n % 2 != 0 && n % 3 != 0 {
        return None; // odd multiples of pi/12 other than pi/4 multiples: leave symbolic
    }
    match f {
        Func::Sin => Some(sin_twelfths(cas, n)),
        Func::Cos => Some(sin_twelfths(cas, (n + 6) % 24)),
        Func::Tan => {
            let s = sin_twelfths(cas, n);
            let co = sin_twelfths(cas, (n + 6) % 24);
            if co == cas.zero() {
                Some(cas.undefined())
            } else {
                Some(cas.div(s, co))
            }
        }
        _ => None,
    }
}

/// `sin(n·π/12)` for `n` in `0..24`, a multiple of 2 or 3.
fn sin_twelfths(cas: &mut Cas, n: i64) -> ExprId {
    let (reference, negative) = match n {
        0..=6 => (n, false),
        7..=12 => (12 - n, false),
        13..=18 => (n - 12, true),
        _ => (24 - n, true),
    };
    let magnitude = match reference {
        0 => cas.zero(),
        2 => cas.rational(1, 2),
        3 => half_root(cas, 2),
        4 => half_root(cas, 3),
        6 => cas.one(),
        _ => unreachable!("sin_twelfths called with n = {n}"),
    };
    if negative {
        cas.neg(magnitude)
    } else {
        magnitude
    }
}

/// `sqrt(k)/2`.
fn half_root(cas: &mut Cas, k: i64) -> ExprId {
    let kk = cas.int(k);
    let r = cas.sqrt(kk);
    let h = cas.rational(1, 2);
    cas.mul2(h, r)
}
