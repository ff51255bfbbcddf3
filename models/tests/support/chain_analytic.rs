//! The analytic flat inverse of the undamped f-mass chain (models/chain.servo, seed Sect. 4.3,
//! Eqs. 4.54–4.74), derived here independently of the compiler, and the independent second
//! derivation through the transfer function that the test files check it against.
//! Included by test files as
//! `#[path = "support/chain_analytic.rs"] mod chain_analytic;`.
//!
//! ## The model (the energies of models/chain.servo are the ground truth)
//!
//! Masses m_1 … m_f at absolute positions x_1 … x_f, springs k_1 (wall to mass 1) and k_i
//! (mass i − 1 to mass i), no damping, the force F on the last mass, output z = x_1:
//!   T = Σ_i m_i/2 ẋ_i²,   V = k_1/2 x_1² + Σ_{i≥2} k_i/2 (x_i − x_{i−1})²,
//! so Lagrange's equations M ẍ + K x = e_f F have M = diag(m_i) and the tridiagonal
//! K_ii = k_i + k_{i+1} (k_{f+1} ≡ 0), K_{i,i+1} = K_{i+1,i} = −k_{i+1}; row by row, with
//! x_0 ≡ 0,
//!   m_i ẍ_i = −k_i (x_i − x_{i−1}) + k_{i+1} (x_{i+1} − x_i)     (1 ≤ i < f),
//!   m_f ẍ_f = −k_f (x_f − x_{f−1}) + F.
//! [`energies`] recovers M and K from T and V as written in the model file (polarization of
//! the quadratic forms), and [`eom_residuals`] checks the inverse against those rows.
//!
//! ## Method 1: recursive elimination (Eqs. 4.70–4.74), [`elimination`]
//!
//! The servo-constraint gives x_1 = z_d. Solving row i for the next coordinate,
//!   x_{i+1} = x_i + (m_i ẍ_i + k_i (x_i − x_{i−1})) / k_{i+1}
//! (for equal m, k: x_{i+1} = (m ẍ_i + 2k x_i − k x_{i−1})/k; Eq. 4.71 for i = 1), so by
//! induction every x_i = Σ_j c_{i,j} z_d^(j) is a linear differential operator applied to
//! z_d, of order 2(i − 1), with only even j; the last row gives
//!   F = m_f ẍ_f + k_f (x_f − x_{f−1})     (Eq. 4.74 for f = 2),
//! of order 2f (the relative degree; DAE index 2f + 1). An operator is a coefficient vector
//! `c`, `c[j]` multiplying z_d^(j) (odd entries zero); D² shifts it by two. The recursion
//! runs in exact rationals ([`Q`]) or in f64 ([`Scalar`]).
//!
//! ## Method 2: the transfer function, [`pole_polynomial`]
//!
//! With zero initial conditions, (M s² + K) X(s) = e_f F(s), so
//!   G(s) = Z(s)/F(s) = e_1ᵀ (M s² + K)⁻¹ e_f = cof_{f,1}(A) / det A,   A = M s² + K.
//! A is tridiagonal, so the (f,1) cofactor is (−1)^{f+1} Π_{i=2}^{f} (−k_i) = Π_{i=2}^{f} k_i
//! and G(s) = (Π_{i≥2} k_i) / D_f(s) with D_f = det A, of degree 2f; hence
//!   F = D_f(d/dt) z_d / Π_{i≥2} k_i       (= D_f(d/dt) z_d / k^{f−1} for equal springs).
//! D_f is computed here by the continuant recursion of the trailing principal minors
//! (bottom-up, so not the same recursion as the elimination, which runs top-down):
//!   φ_{f+1} = 1,  φ_f = a_f,  φ_i = a_i φ_{i+1} − k_{i+1}² φ_{i+2},  D_f = φ_1,
//!   a_i = m_i s² + k_i + k_{i+1},
//! as a polynomial in s with all powers (the odd ones must come out zero).
//! For equal m, k the closed form ([`closed_form`]) is
//!   D_f(s) = Σ_{j=0}^{f} C(f + j, 2j) k^{f−j} m^j s^{2j},
//! e.g. (m = 1, k = 5, Table 5)
//!   D_2 = s⁴ + 15 s² + 25                       (= m² s⁴ + 3km s² + k², Eq. 4.69),
//!   D_3 = s⁶ + 25 s⁴ + 150 s² + 125,
//!   D_4 = s⁸ + 35 s⁶ + 375 s⁴ + 1250 s² + 625,
//!   D_5 = s¹⁰ + 45 s⁸ + 700 s⁶ + 4375 s⁴ + 9375 s² + 3125.
//! A third, purely numerical, evaluation of G(s) is [`transfer_function_at`] (Gaussian
//! elimination on the dense M s² + K).

// Inner attributes: the including test files each use a part of the module.
#![allow(dead_code)]
#![allow(clippy::needless_range_loop)]

use std::fmt;
use std::ops::{Add, Div, Mul, Neg, Sub};

use servo_runtime::{Smoothstep, Trajectory};

// ---------------------------------------------------------------------------------------
// Exact rationals.

/// An exact rational n/d over i128, always normalized (d > 0, gcd(n, d) = 1); every
/// operation panics on overflow rather than rounding.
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
    pub fn int(n: i128) -> Q {
        Q { n, d: 1 }
    }
    pub fn numer(self) -> i128 {
        self.n
    }
    pub fn denom(self) -> i128 {
        self.d
    }
    pub fn is_zero(self) -> bool {
        self.n == 0
    }
    /// Correctly rounded for |n|, d < 2^53 (every value in these tests); otherwise one
    /// rounding of each.
    pub fn to_f64(self) -> f64 {
        self.n as f64 / self.d as f64
    }
    /// `p` or `p/q` (the Display form of servo-cas's big rationals).
    pub fn parse(s: &str) -> Option<Q> {
        let s = s.trim();
        match s.split_once('/') {
            Some((a, b)) => Some(Q::new(a.trim().parse().ok()?, b.trim().parse().ok()?)),
            None => Some(Q::int(s.parse().ok()?)),
        }
    }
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

/// The number types the recursions run in: exact [`Q`] or f64.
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
    fn zero() -> Self;
    fn one() -> Self;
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

// ---------------------------------------------------------------------------------------
// Coefficient vectors: `c[j]` multiplies z^(j) (an operator in D) or s^j (a polynomial).

pub fn poly_add<T: Scalar>(a: &[T], b: &[T]) -> Vec<T> {
    let n = a.len().max(b.len());
    (0..n)
        .map(|j| a.get(j).copied().unwrap_or(T::zero()) + b.get(j).copied().unwrap_or(T::zero()))
        .collect()
}

pub fn poly_sub<T: Scalar>(a: &[T], b: &[T]) -> Vec<T> {
    poly_add(a, &poly_scale(b, -T::one()))
}

pub fn poly_scale<T: Scalar>(a: &[T], c: T) -> Vec<T> {
    a.iter().map(|x| c * *x).collect()
}

/// D^p a (s^p a): every coefficient moves up p places.
pub fn poly_shift<T: Scalar>(a: &[T], p: usize) -> Vec<T> {
    let mut out = vec![T::zero(); p];
    out.extend_from_slice(a);
    out
}

pub fn poly_mul<T: Scalar>(a: &[T], b: &[T]) -> Vec<T> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![T::zero(); a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] = out[i + j] + *x * *y;
        }
    }
    out
}

/// Without trailing zero coefficients (the zero polynomial becomes empty).
pub fn trim<T: Scalar>(a: &[T]) -> Vec<T> {
    let mut v = a.to_vec();
    while v.last().is_some_and(|x| *x == T::zero()) {
        v.pop();
    }
    v
}

pub fn to_f64s<T: Scalar>(a: &[T]) -> Vec<f64> {
    a.iter().map(|x| x.to_f64()).collect()
}

/// Σ_j c_j d[j + shift]: the operator applied to z, with `d[i]` = z^(i) (shift = 1 gives
/// the time derivative of the combination).
pub fn apply(c: &[f64], d: &[f64], shift: usize) -> f64 {
    c.iter().enumerate().map(|(j, cj)| cj * d[j + shift]).sum()
}

/// Σ_j c_j s^j.
pub fn poly_at(c: &[f64], s: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, cj| acc * s + cj)
}

// ---------------------------------------------------------------------------------------
// Method 1: the recursive elimination.

/// The flat inverse as operators on z_d.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainInverse<T> {
    /// x_1 … x_f (`x[i − 1]` is x_i), each of length 2i − 1.
    pub x: Vec<Vec<T>>,
    /// F, of length 2f + 1.
    pub force: Vec<T>,
}

/// The elimination of Eqs. 4.70–4.74 for masses `m[0..f]` (m_1 … m_f) and springs `k[0..f]`
/// (k_1 the wall spring, k_i between masses i − 1 and i).
pub fn elimination<T: Scalar>(m: &[T], k: &[T]) -> ChainInverse<T> {
    let f = m.len();
    assert!(f >= 1 && k.len() == f);
    // xs[0] is the wall (x_0 ≡ 0), xs[1] = z_d.
    let mut xs: Vec<Vec<T>> = vec![vec![T::zero()], vec![T::one()]];
    for i in 1..f {
        // x_{i+1} = x_i + (m_i D² x_i + k_i (x_i − x_{i−1})) / k_{i+1}
        let (mi, ki, kn) = (m[i - 1], k[i - 1], k[i]);
        let inertia = poly_scale(&poly_shift(&xs[i], 2), mi);
        let spring = poly_scale(&poly_sub(&xs[i], &xs[i - 1]), ki);
        let next = poly_add(
            &xs[i],
            &poly_scale(&poly_add(&inertia, &spring), T::one() / kn),
        );
        xs.push(next);
    }
    // F = m_f D² x_f + k_f (x_f − x_{f−1})
    let inertia = poly_scale(&poly_shift(&xs[f], 2), m[f - 1]);
    let spring = poly_scale(&poly_sub(&xs[f], &xs[f - 1]), k[f - 1]);
    let force = poly_add(&inertia, &spring);
    ChainInverse {
        x: xs[1..].to_vec(),
        force,
    }
}

/// [`elimination`] with all masses `m` and all springs `k` equal (Table 5).
pub fn elimination_equal<T: Scalar>(f: usize, m: T, k: T) -> ChainInverse<T> {
    elimination(&vec![m; f], &vec![k; f])
}

// ---------------------------------------------------------------------------------------
// The equations of motion from the energies.

/// V of models/chain.servo, as written there, at positions `x` (x_1 … x_f).
pub fn potential<T: Scalar>(k: &[T], x: &[T]) -> T {
    let half = T::one() / (T::one() + T::one());
    let mut v = half * k[0] * x[0] * x[0];
    for i in 1..x.len() {
        let e = x[i] - x[i - 1];
        v = v + half * k[i] * e * e;
    }
    v
}

/// T of models/chain.servo at velocities `v`.
pub fn kinetic<T: Scalar>(m: &[T], v: &[T]) -> T {
    let half = T::one() / (T::one() + T::one());
    (0..v.len()).fold(T::zero(), |acc, i| acc + half * m[i] * v[i] * v[i])
}

/// The Hessian of a quadratic form q by polarization: H_ii = 2 q(e_i),
/// H_ij = q(e_i + e_j) − q(e_i) − q(e_j) (exact for a quadratic form).
fn hessian<T: Scalar>(n: usize, q: impl Fn(&[T]) -> T) -> Vec<Vec<T>> {
    let e = |idx: &[usize]| {
        let mut v = vec![T::zero(); n];
        for &i in idx {
            v[i] = v[i] + T::one();
        }
        v
    };
    let mut h = vec![vec![T::zero(); n]; n];
    for i in 0..n {
        for j in 0..n {
            h[i][j] = if i == j {
                (T::one() + T::one()) * q(&e(&[i]))
            } else {
                q(&e(&[i, j])) - q(&e(&[i])) - q(&e(&[j]))
            };
        }
    }
    h
}

/// (M, K) = (∂²T/∂ẋ², ∂²V/∂x²) of the model file's energies.
pub fn energies<T: Scalar>(m: &[T], k: &[T]) -> (Vec<Vec<T>>, Vec<Vec<T>>) {
    let n = m.len();
    (
        hessian(n, |v| kinetic(m, v)),
        hessian(n, |x| potential(k, x)),
    )
}

/// Row r of M D² x + K x − e_f F applied to the inverse, as an operator on z_d (each must
/// vanish identically).
pub fn eom_residuals<T: Scalar>(m: &[T], k: &[T], inv: &ChainInverse<T>) -> Vec<Vec<T>> {
    let f = m.len();
    let (mm, kk) = energies(m, k);
    (0..f)
        .map(|r| {
            let mut row = Vec::new();
            for c in 0..f {
                row = poly_add(&row, &poly_scale(&poly_shift(&inv.x[c], 2), mm[r][c]));
                row = poly_add(&row, &poly_scale(&inv.x[c], kk[r][c]));
            }
            if r == f - 1 {
                row = poly_sub(&row, &inv.force);
            }
            row
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Method 2: the transfer function.

/// D_f(s) = det(M s² + K), coefficients of s^0 … s^(2f), by the bottom-up continuant.
pub fn pole_polynomial<T: Scalar>(m: &[T], k: &[T]) -> Vec<T> {
    let f = m.len();
    let kk = |i: usize| if i <= f { k[i - 1] } else { T::zero() }; // k_i, 1-based
    let a = |i: usize| vec![kk(i) + kk(i + 1), T::zero(), m[i - 1]]; // m_i s² + k_i + k_{i+1}
    // phi[i] for i = f + 1 down to 1.
    let mut next2: Vec<T> = vec![T::one()]; // φ_{i+2}
    let mut next1: Vec<T> = a(f); // φ_{i+1}
    if f == 1 {
        return next1;
    }
    for i in (1..f).rev() {
        let ki1 = kk(i + 1);
        let phi = poly_sub(&poly_mul(&a(i), &next1), &poly_scale(&next2, ki1 * ki1));
        next2 = next1;
        next1 = phi;
    }
    next1
}

/// The numerator of G(s): Π_{i=2}^{f} k_i (the (f,1) cofactor of the tridiagonal M s² + K).
pub fn zero_polynomial<T: Scalar>(k: &[T]) -> T {
    k[1..].iter().fold(T::one(), |r, x| r * *x)
}

/// F as an operator on z_d by method 2: D_f(d/dt) / Π_{i≥2} k_i.
pub fn force_from_transfer_function<T: Scalar>(m: &[T], k: &[T]) -> Vec<T> {
    let den = pole_polynomial(m, k);
    poly_scale(&den, T::one() / zero_polynomial(k))
}

pub fn binomial(n: u64, r: u64) -> i128 {
    (0..r).fold(1i128, |acc, i| acc * (n - i) as i128 / (i + 1) as i128)
}

/// D_f(s) = Σ_j C(f + j, 2j) k^{f−j} m^j s^{2j} for equal masses and springs.
pub fn closed_form(f: usize, m: Q, k: Q) -> Vec<Q> {
    let mut c = vec![Q::int(0); 2 * f + 1];
    for j in 0..=f {
        c[2 * j] = Q::int(binomial((f + j) as u64, 2 * j as u64))
            * k.pow((f - j) as u32)
            * m.pow(j as u32);
    }
    c
}

/// G(s) = e_1ᵀ (M s² + K)⁻¹ e_f, numerically: Gaussian elimination with partial pivoting on
/// the dense matrix (from Eqs. 4.57, 4.59, 4.60 with D = 0).
pub fn transfer_function_at(m: &[f64], k: &[f64], s: f64) -> f64 {
    let f = m.len();
    let mut a = vec![vec![0.0; f + 1]; f];
    for i in 0..f {
        a[i][i] = m[i] * s * s + k[i] + if i + 1 < f { k[i + 1] } else { 0.0 };
        if i + 1 < f {
            a[i][i + 1] = -k[i + 1];
            a[i + 1][i] = -k[i + 1];
        }
    }
    a[f - 1][f] = 1.0; // right-hand side B = e_f
    for c in 0..f {
        let p = (c..f)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap();
        a.swap(c, p);
        for r in c + 1..f {
            let l = a[r][c] / a[c][c];
            for q in c..=f {
                a[r][q] -= l * a[c][q];
            }
        }
    }
    let mut x = vec![0.0; f];
    for r in (0..f).rev() {
        let mut v = a[r][f];
        for q in r + 1..f {
            v -= a[r][q] * x[q];
        }
        x[r] = v / a[r][r];
    }
    x[0]
}

// ---------------------------------------------------------------------------------------
// The reference solution in time (Table 5, the seed's trajectory).

/// Table 5: m = 1 kg, k = 5 N/m (d = 0).
pub const M: i128 = 1;
pub const K: i128 = 5;
/// z_d from 0 to 2 m in 15 s (seed Sect. 4.3).
pub const Z0: f64 = 0.0;
pub const Z1: f64 = 2.0;
pub const T0: f64 = 0.0;
pub const TF: f64 = 15.0;

/// The seed's reference for f masses: smoothstep(0, 2, 0, 15, s), s = 2f by default (the
/// relative degree: F continuous).
pub fn reference_trajectory(f: usize, s: usize) -> Smoothstep {
    assert!(s >= 2 * f, "s = {s} < 2f = {}: F would jump", 2 * f);
    Smoothstep::new(Z0, Z1, T0, TF, s).expect("valid smoothstep")
}

/// One instant of the inverse.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// x_1 … x_f.
    pub x: Vec<f64>,
    /// ẋ_1 … ẋ_f.
    pub v: Vec<f64>,
    /// F.
    pub force: f64,
}

/// The analytic inverse of the f-mass chain along a trajectory: the exact operators
/// (method 1) rounded once to f64 and applied to the exact derivatives of z_d.
#[derive(Debug, Clone)]
pub struct Reference {
    pub f: usize,
    pub traj: Smoothstep,
    /// The exact operators.
    pub exact: ChainInverse<Q>,
    /// The same in f64.
    pub x: Vec<Vec<f64>>,
    pub force: Vec<f64>,
}

impl Reference {
    /// Table 5 parameters, smoothstep with `s` (≥ 2f).
    pub fn new(f: usize, s: usize) -> Reference {
        Reference::with(f, Q::int(M), Q::int(K), reference_trajectory(f, s))
    }

    /// Equal masses `m` and springs `k`, any trajectory.
    pub fn with(f: usize, m: Q, k: Q, traj: Smoothstep) -> Reference {
        assert!(traj.s >= 2 * f, "the trajectory must be C^(2f)");
        let exact = elimination_equal(f, m, k);
        Reference {
            f,
            traj,
            x: exact.x.iter().map(|c| to_f64s(c)).collect(),
            force: to_f64s(&exact.force),
            exact,
        }
    }

    /// z_d^(0) … z_d^(2f) at t.
    pub fn derivatives(&self, t: f64) -> Vec<f64> {
        let mut d = vec![0.0; 2 * self.f + 1];
        self.traj.derivatives(t, &mut d);
        d
    }

    /// x_i, ẋ_i and F at t.
    pub fn at(&self, t: f64) -> Sample {
        let d = self.derivatives(t);
        Sample {
            x: self.x.iter().map(|c| apply(c, &d, 0)).collect(),
            v: self.x.iter().map(|c| apply(c, &d, 1)).collect(),
            force: apply(&self.force, &d, 0),
        }
    }

    /// F at t.
    pub fn force_at(&self, t: f64) -> f64 {
        apply(&self.force, &self.derivatives(t), 0)
    }
}

// ---------------------------------------------------------------------------------------
// The damped chain (d > 0): not flat, for measuring orders.
//
// With equal dampers d (dissipation d/2 ẋ_1² + Σ d/2 (ẋ_i − ẋ_{i−1})², so D = (d/k) K),
// A(s) = m s² I + c(s) T with c = k + d s and T = K/k; the (f,1) cofactor is c^{f−1}, so
//   G(s) = c^{f−1} / det A,   det A = Σ_j C(f + j, 2j) c^{f−j} m^j s^{2j}
// (the closed form holds as an identity in the commuting m s² and c; [`pole_polynomial_damped`]
// checks it by the continuant), relative degree 2f − (f − 1) = f + 1, the f − 1 zeros at
// s = −k/d (stable). The inverse is F = det A / c^{f−1} z:
//   F = k z + d ż + C(f + 1, 2) m z̈ + Σ_{j=2}^{f} C(f + j, 2j) m^j d^{1−j} (D + a)^{1−j} z^(2j),
// a = k/d, the filters (D + a)^{−l} started from rest (the chain is at rest at t = 0 and
// z_d^(i)(0) = 0 for 1 ≤ i ≤ s). For a polynomial w, y = (D + a)^{−l} w is
//   y = P + e^{−a t} H,   P = Σ_n C(n + l − 1, l − 1) (−1)^n w^(n) / a^{n+l}
// (the series (a + D)^{−l} = a^{−l} (1 + D/a)^{−l}, finite on a polynomial) and H of degree
// < l fixed by y^(i)(0) = 0, i < l. z_d is one polynomial on [t0, tf], so this is exact there.

/// D_f(s) = det(M s² + D s + K) for masses m_i, dampers d_i and springs k_i (d_1, k_1 at the
/// wall), by the bottom-up continuant: a_i = m_i s² + (d_i + d_{i+1}) s + k_i + k_{i+1},
/// off-diagonal −(k_{i+1} + d_{i+1} s).
pub fn pole_polynomial_damped<T: Scalar>(m: &[T], d: &[T], k: &[T]) -> Vec<T> {
    let f = m.len();
    let kk = |i: usize| if i <= f { k[i - 1] } else { T::zero() };
    let dd = |i: usize| if i <= f { d[i - 1] } else { T::zero() };
    let a = |i: usize| vec![kk(i) + kk(i + 1), dd(i) + dd(i + 1), m[i - 1]];
    let off = |i: usize| vec![kk(i), dd(i)]; // k_i + d_i s
    let mut next2: Vec<T> = vec![T::one()];
    let mut next1: Vec<T> = a(f);
    for i in (1..f).rev() {
        let o = off(i + 1);
        let phi = poly_sub(
            &poly_mul(&a(i), &next1),
            &poly_mul(&poly_mul(&o, &o), &next2),
        );
        next2 = next1;
        next1 = phi;
    }
    next1
}

/// Σ_j C(f + j, 2j) (k + d s)^{f−j} m^j s^{2j}.
pub fn closed_form_damped(f: usize, m: Q, d: Q, k: Q) -> Vec<Q> {
    let c = vec![k, d];
    let mut out = Vec::new();
    for j in 0..=f {
        let mut term = vec![Q::int(binomial((f + j) as u64, 2 * j as u64)) * m.pow(j as u32)];
        for _ in 0..f - j {
            term = poly_mul(&term, &c);
        }
        out = poly_add(&out, &poly_shift(&term, 2 * j));
    }
    out
}

/// z_d^(j)(t) of the polynomial piece on [t0, tf] (not clamped: at t0 the right limit).
fn piece_derivative(traj: &Smoothstep, t: f64, j: usize) -> f64 {
    let span = traj.tf - traj.t0;
    let tau = ((t - traj.t0) / span).clamp(0.0, 1.0);
    let base = if j == 0 { traj.z0 } else { 0.0 };
    base + (traj.z1 - traj.z0) * traj.polynomial_derivative(tau, j) * span.powi(-(j as i32))
}

/// y(t) = [(D + a)^{−l} z^(order)](t) from rest at t0, for t in [t0, tf].
fn filtered(traj: &Smoothstep, a: f64, l: usize, order: usize, t: f64) -> f64 {
    let top = 2 * traj.s + 1; // z is of degree 2s + 1 on the piece
    if order > top {
        return 0.0;
    }
    let coeff = |n: usize| binomial((n + l - 1) as u64, (l - 1) as u64) as f64;
    // P^(i)(t) = Σ_n C(n+l−1, l−1) (−1)^n z^(order+n+i)(t) / a^{n+l}
    let p = |i: usize, t: f64| -> f64 {
        (0..=top.saturating_sub(order + i))
            .map(|n| {
                let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
                sign * coeff(n) * piece_derivative(traj, t, order + n + i) / a.powi((n + l) as i32)
            })
            .sum()
    };
    // H^(q)(0) from y^(i)(t0) = 0: P^(i) + Σ_{q≤i} C(i,q) (−a)^{i−q} H^(q) = 0.
    let mut h = vec![0.0; l];
    for i in 0..l {
        let mut v = -p(i, traj.t0);
        for q in 0..i {
            v -= binomial(i as u64, q as u64) as f64 * (-a).powi((i - q) as i32) * h[q];
        }
        h[i] = v;
    }
    let s = t - traj.t0;
    let mut hom = 0.0;
    let mut fact = 1.0;
    for (q, hq) in h.iter().enumerate() {
        if q > 0 {
            fact *= q as f64;
        }
        hom += hq / fact * s.powi(q as i32);
    }
    p(0, t) + (-a * s).exp() * hom
}

/// The analytic input of the damped chain (equal m, d > 0, k) along `traj`, t in [t0, tf].
pub fn damped_force(f: usize, m: f64, d: f64, k: f64, traj: &Smoothstep, t: f64) -> f64 {
    assert!(d > 0.0 && traj.s > f, "s ≥ f + 1, the relative degree");
    let a = k / d;
    let z = |j| piece_derivative(traj, t, j);
    let mut force = k * z(0) + d * z(1) + binomial(f as u64 + 1, 2) as f64 * m * z(2);
    for j in 2..=f {
        let c =
            binomial((f + j) as u64, 2 * j as u64) as f64 * m.powi(j as i32) / d.powi(j as i32 - 1);
        force += c * filtered(traj, a, j - 1, 2 * j, t);
    }
    force
}
