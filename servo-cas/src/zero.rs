//! Zero testing: symbolic first, numeric where the simplifier cannot decide.
//!
//! The rule ([`Cas::zero_test`]):
//! 1. `e` is simplified ([`Cas::expand`], then [`Cas::simplify`]); if that gives the constant
//!    0 the answer is [`ZeroTest::Zero`] (proved).
//! 2. Otherwise `e` is evaluated at [`SAMPLE_POINTS`] pseudo-random points (a fixed seed, so
//!    the answer is deterministic), each symbol drawn from ±[0.6, 1.9] (both signs, so
//!    `abs(x) - x` is not mistaken for zero). At each point the value `v` is compared with a
//!    rounding scale `S`: the same expression evaluated with every sum replaced by the sum
//!    of the absolute values of its terms. `|v| > 1e-9·S` at any point is a witness:
//!    [`ZeroTest::NonZero`]. If every point with a finite value has `|v| ≤ 1e-9·S` and at
//!    least half the points were finite, the answer is [`ZeroTest::NumericallyZero`]:
//!    treated as zero by [`Cas::is_zero`]. Otherwise (the expression is undefined almost
//!    everywhere) [`ZeroTest::Undecided`], treated as non-zero.
//!
//! A non-zero expression that vanishes at all sample points to 1e-9 relative accuracy would
//! be misjudged; for the rational-trigonometric expressions of mechanics this requires a
//! root at each of the independent random points, which has probability zero.

use std::collections::HashMap;

use crate::cas::Cas;
use crate::eval::pow_f64;
use crate::expr::{ExprId, Node, Symbol};
use crate::number;

/// The number of random points of the numeric stage.
pub const SAMPLE_POINTS: usize = 8;

/// Relative tolerance of the numeric stage.
pub const RELATIVE_TOLERANCE: f64 = 1e-9;

/// What the zero test could establish.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZeroTest {
    /// Simplification reduced the expression to 0.
    Zero,
    /// Not simplified to 0, but zero to rounding at every sample point.
    NumericallyZero,
    /// A sample point where the value clearly differs from zero.
    NonZero,
    /// Too few sample points where the expression is defined.
    Undecided,
}

/// A small deterministic generator (SplitMix64), so zero tests give the same answer on
/// every run and machine.
pub(crate) struct SplitMix(u64);

impl SplitMix {
    pub(crate) fn new(seed: u64) -> SplitMix {
        SplitMix(seed)
    }
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

impl Cas {
    /// Whether `e` is zero, by the rule in the module docs (`Zero` or `NumericallyZero`).
    pub fn is_zero(&mut self, e: ExprId) -> bool {
        matches!(
            self.zero_test(e),
            ZeroTest::Zero | ZeroTest::NumericallyZero
        )
    }

    /// Whether `a` and `b` are equal (their difference passes [`Cas::is_zero`]).
    pub fn equivalent(&mut self, a: ExprId, b: ExprId) -> bool {
        a == b || {
            let d = self.sub(a, b);
            self.is_zero(d)
        }
    }

    /// The zero test with its full answer.
    pub fn zero_test(&mut self, e: ExprId) -> ZeroTest {
        if e == self.zero() {
            return ZeroTest::Zero;
        }
        if self.as_number(e).is_some() {
            return ZeroTest::NonZero;
        }
        if self.over_budget() {
            // The caller's `check_budget` reports it.
            return ZeroTest::Undecided;
        }
        let s = match self.expand(e) {
            Ok(x) => self.simplify(x),
            Err(_) => self.simplify(e),
        };
        if s == self.zero() {
            return ZeroTest::Zero;
        }
        if self.as_number(s).is_some() {
            return ZeroTest::NonZero;
        }
        self.numeric_zero_test(s)
    }

    fn numeric_zero_test(&self, e: ExprId) -> ZeroTest {
        let symbols = self.free_symbols(e);
        let order = self.topological_order(&[e]);
        let mut rng = SplitMix::new(0x05EE_D0F5_E4B0);
        let mut finite = 0;
        for point in 0..SAMPLE_POINTS {
            let values: HashMap<Symbol, f64> = symbols
                .iter()
                .map(|s| {
                    let magnitude = 0.6 + 1.3 * rng.unit();
                    let sign = if point % 2 == 1 && rng.unit() < 0.5 {
                        -1.0
                    } else {
                        1.0
                    };
                    (*s, sign * magnitude)
                })
                .collect();
            let (v, scale) = self.eval_with_scale(&order, e, &values);
            if !v.is_finite() || !scale.is_finite() {
                continue;
            }
            finite += 1;
            if v.abs() > RELATIVE_TOLERANCE * scale.max(f64::MIN_POSITIVE) {
                return ZeroTest::NonZero;
            }
        }
        if 2 * finite >= SAMPLE_POINTS {
            ZeroTest::NumericallyZero
        } else {
            ZeroTest::Undecided
        }
    }

    /// The value and its rounding scale (sums of absolute values in place of sums).
    fn eval_with_scale(
        &self,
        order: &[ExprId],
        root: ExprId,
        values: &HashMap<Symbol, f64>,
    ) -> (f64, f64) {
        let mut val: HashMap<ExprId, (f64, f64)> = HashMap::with_capacity(order.len());
        for &n in order {
            let vs = match self.node(n) {
                Node::Num(r) => {
                    let x = number::to_f64(r);
                    (x, x.abs())
                }
                Node::Pi => (std::f64::consts::PI, std::f64::consts::PI),
                Node::Sym(s) => {
                    let x = values.get(s).copied().unwrap_or(f64::NAN);
                    (x, x.abs())
                }
                Node::Add(xs) => xs
                    .iter()
                    .fold((0.0, 0.0), |(v, s), x| (v + val[x].0, s + val[x].1)),
                Node::Mul(xs) => xs
                    .iter()
                    .fold((1.0, 1.0), |(v, s), x| (v * val[x].0, s * val[x].1)),
                Node::Pow(b, x) => {
                    let k = self.as_integer(*x).and_then(|n| i32::try_from(n).ok());
                    let v = pow_f64(val[b].0, val[x].0, k);
                    let s = pow_f64(val[b].1, val[x].0, k).abs();
                    (v, s.max(v.abs()))
                }
                Node::Func(f, x) => {
                    let v = f.apply(val[x].0);
                    (v, v.abs())
                }
                Node::Undefined => (f64::NAN, f64::NAN),
            };
            val.insert(n, vs);
        }
        val[&root]
    }
}
