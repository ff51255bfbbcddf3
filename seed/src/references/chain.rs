//! The analytic flat inverse of the undamped f-mass chain (models/chain.servo, seed
//! Sect. 4.3, Eqs. 4.54–4.74) by two independent methods, and the exact inverse of the
//! damped chain.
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
//! `c`, `c[j]` multiplying z_d^(j) (odd entries zero; [`crate::poly`]); D² shifts it by two.
//! The recursion runs in exact rationals ([`Q`]) or in f64 ([`Scalar`]).
//!
//! By hand, with equal m and k and a = m/k, the recursion gives
//!   f = 2: x_2 = 2 + a D²,                  F/k = 1 + 3a D² + a² D⁴,
//!   f = 3: x_3 = 3 + 4a D² + a² D⁴,         F/k = 1 + 6a D² + 5a² D⁴ + a³ D⁶,
//!   f = 4: x_4 = 4 + 10a D² + 6a² D⁴ + a³ D⁶, F/k = 1 + 10a D² + 15a² D⁴ + 7a³ D⁶ + a⁴ D⁸,
//! i.e. F/k = Σ_j C(f + j, 2j) a^j D^(2j); for f = 2 that is (m² s⁴ + 3km s² + k²)/k, the
//! denominator over the numerator of G(s) in Eq. 4.69 with m_i = m, k_i = k.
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
//!
//! ## The damped chain (d > 0): not flat, for measuring orders, [`damped_force`]
//!
//! With equal dampers d (dissipation d/2 ẋ_1² + Σ d/2 (ẋ_i − ẋ_{i−1})², so D = (d/k) K),
//! A(s) = m s² I + c(s) T with c = k + d s and T = K/k; the (f,1) cofactor is c^{f−1}, so
//!   G(s) = c^{f−1} / det A,   det A = Σ_j C(f + j, 2j) c^{f−j} m^j s^{2j}
//! (the closed form holds as an identity in the commuting m s² and c;
//! [`pole_polynomial_damped`] checks it by the continuant), relative degree
//! 2f − (f − 1) = f + 1, the f − 1 zeros at s = −k/d (stable). The inverse is
//! F = det A / c^{f−1} z:
//!   F = k z + d ż + C(f + 1, 2) m z̈ + Σ_{j=2}^{f} C(f + j, 2j) m^j d^{1−j} (D + a)^{1−j} z^(2j),
//! a = k/d, the filters (D + a)^{−l} started from rest (the chain is at rest at t = 0 and
//! z_d^(i)(0) = 0 for 1 ≤ i ≤ s). For a polynomial w, y = (D + a)^{−l} w is
//!   y = P + e^{−a t} H,   P = Σ_n C(n + l − 1, l − 1) (−1)^n w^(n) / a^{n+l}
//! (the series (a + D)^{−l} = a^{−l} (1 + D/a)^{−l}, finite on a polynomial) and H of degree
//! < l fixed by y^(i)(0) = 0, i < l. z_d is one polynomial on [t0, tf], so this is exact there.

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

use servo_runtime::{Smoothstep, Trajectory};

use crate::poly;
use crate::rational::{Q, Scalar};

// ---------------------------------------------------------------------------------------
// Method 1: the recursive elimination.

/// The flat inverse of the undamped chain as operators on z_d (Eqs. 4.70–4.74).
#[derive(Debug, Clone, PartialEq)]
pub struct ChainInverse<T> {
    /// x_1 … x_f (`x[i − 1]` is x_i), each of length 2i − 1.
    pub x: Vec<Vec<T>>,
    /// F, of length 2f + 1 (Eq. 4.74 for f = 2).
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
        let inertia = poly::scale(&poly::shift(&xs[i], 2), mi);
        let spring = poly::scale(&poly::sub(&xs[i], &xs[i - 1]), ki);
        let next = poly::add(
            &xs[i],
            &poly::scale(&poly::add(&inertia, &spring), T::one() / kn),
        );
        xs.push(next);
    }
    // F = m_f D² x_f + k_f (x_f − x_{f−1})
    let inertia = poly::scale(&poly::shift(&xs[f], 2), m[f - 1]);
    let spring = poly::scale(&poly::sub(&xs[f], &xs[f - 1]), k[f - 1]);
    let force = poly::add(&inertia, &spring);
    ChainInverse {
        x: xs[1..].to_vec(),
        force,
    }
}

/// [`elimination`] with all masses `m` and all springs `k` equal (Sect. 4.3, Table 5).
pub fn elimination_equal<T: Scalar>(f: usize, m: T, k: T) -> ChainInverse<T> {
    elimination(&vec![m; f], &vec![k; f])
}

// ---------------------------------------------------------------------------------------
// The equations of motion from the energies.

/// V of models/chain.servo (Eqs. 4.54–4.60 with D = 0), as written there, at positions `x`.
fn potential<T: Scalar>(k: &[T], x: &[T]) -> T {
    let half = T::one() / (T::one() + T::one());
    let mut v = half * k[0] * x[0] * x[0];
    for i in 1..x.len() {
        let e = x[i] - x[i - 1];
        v = v + half * k[i] * e * e;
    }
    v
}

/// T of models/chain.servo (Eq. 4.58: M = diag(m_i)) at velocities `v`.
fn kinetic<T: Scalar>(m: &[T], v: &[T]) -> T {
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
    for (i, row) in h.iter_mut().enumerate() {
        for (j, hij) in row.iter_mut().enumerate() {
            *hij = if i == j {
                (T::one() + T::one()) * q(&e(&[i]))
            } else {
                q(&e(&[i, j])) - q(&e(&[i])) - q(&e(&[j]))
            };
        }
    }
    h
}

/// (M, K) = (∂²T/∂ẋ², ∂²V/∂x²) of the model file's energies (Eqs. 4.58, 4.60).
pub fn energies<T: Scalar>(m: &[T], k: &[T]) -> (Vec<Vec<T>>, Vec<Vec<T>>) {
    let n = m.len();
    (
        hessian(n, |v| kinetic(m, v)),
        hessian(n, |x| potential(k, x)),
    )
}

/// Row r of M D² x + K x − e_f F (Eq. 4.55) applied to the inverse, as an operator on z_d
/// (each must vanish identically).
pub fn eom_residuals<T: Scalar>(m: &[T], k: &[T], inv: &ChainInverse<T>) -> Vec<Vec<T>> {
    let f = m.len();
    let (mm, kk) = energies(m, k);
    (0..f)
        .map(|r| {
            let mut row = Vec::new();
            for c in 0..f {
                row = poly::add(&row, &poly::scale(&poly::shift(&inv.x[c], 2), mm[r][c]));
                row = poly::add(&row, &poly::scale(&inv.x[c], kk[r][c]));
            }
            if r == f - 1 {
                row = poly::sub(&row, &inv.force);
            }
            row
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Method 2: the transfer function.

/// D_f(s) = det(M s² + K), the denominator of G(s) (Eq. 4.69 for f = 2), coefficients of
/// s^0 … s^(2f), by the bottom-up continuant.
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
        let phi = poly::sub(&poly::mul(&a(i), &next1), &poly::scale(&next2, ki1 * ki1));
        next2 = next1;
        next1 = phi;
    }
    next1
}

/// The numerator of G(s) (k_2 in Eq. 4.69): Π_{i=2}^{f} k_i, the (f,1) cofactor of the
/// tridiagonal M s² + K.
pub fn zero_polynomial<T: Scalar>(k: &[T]) -> T {
    k[1..].iter().fold(T::one(), |r, x| r * *x)
}

/// F as an operator on z_d by method 2: 1/G(s) = D_f(d/dt) / Π_{i≥2} k_i (Eq. 4.69 for
/// f = 2).
pub fn force_from_transfer_function<T: Scalar>(m: &[T], k: &[T]) -> Vec<T> {
    let den = pole_polynomial(m, k);
    poly::scale(&den, T::one() / zero_polynomial(k))
}

/// The binomial coefficient C(n, r), exactly (the coefficients of [`closed_form`]).
pub fn binomial(n: u64, r: u64) -> i128 {
    (0..r).fold(1i128, |acc, i| acc * (n - i) as i128 / (i + 1) as i128)
}

/// D_f(s) = Σ_j C(f + j, 2j) k^{f−j} m^j s^{2j} for equal masses and springs (Sect. 4.3;
/// Eq. 4.69 for f = 2).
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
            .unwrap_or(c);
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
// The reference solution in time.

/// One instant of the chain's flat inverse (Eqs. 4.70–4.74).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// x_1 … x_f.
    pub x: Vec<f64>,
    /// ẋ_1 … ẋ_f.
    pub v: Vec<f64>,
    /// F.
    pub force: f64,
}

/// The analytic inverse of the undamped f-mass chain with equal masses and springs along a
/// trajectory (Eq. 4.74 generalized to f masses): the exact operators of method 1 rounded
/// once to f64 and applied to the exact derivatives of z_d.
#[derive(Debug, Clone)]
pub struct Reference {
    /// The number of masses.
    pub f: usize,
    /// z_d.
    pub traj: Smoothstep,
    /// The exact operators.
    pub exact: ChainInverse<Q>,
    /// The operators of x_1 … x_f in f64.
    pub x: Vec<Vec<f64>>,
    /// The operator of F in f64.
    pub force: Vec<f64>,
}

impl Reference {
    /// f equal masses `m` and springs `k` along `traj`, which must be C^(2f) (s ≥ 2f, the
    /// relative degree, so that F is continuous).
    pub fn new(f: usize, m: Q, k: Q, traj: Smoothstep) -> Reference {
        assert!(
            traj.s >= 2 * f,
            "s = {} < 2f = {}: F would jump",
            traj.s,
            2 * f
        );
        let exact = elimination_equal(f, m, k);
        Reference {
            f,
            traj,
            x: exact.x.iter().map(|c| poly::to_f64s(c)).collect(),
            force: poly::to_f64s(&exact.force),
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
            x: self.x.iter().map(|c| poly::apply(c, &d, 0)).collect(),
            v: self.x.iter().map(|c| poly::apply(c, &d, 1)).collect(),
            force: poly::apply(&self.force, &d, 0),
        }
    }

    /// F_exact at t (Eq. 4.74 for f = 2).
    pub fn force_at(&self, t: f64) -> f64 {
        poly::apply(&self.force, &self.derivatives(t), 0)
    }
}

// ---------------------------------------------------------------------------------------
// The damped chain (d > 0).

/// D_f(s) = det(M s² + D s + K) for masses m_i, dampers d_i and springs k_i (d_1, k_1 at the
/// wall), the denominator of G(s) (Eq. 4.68 for f = 2), by the bottom-up continuant:
/// a_i = m_i s² + (d_i + d_{i+1}) s + k_i + k_{i+1}, off-diagonal −(k_{i+1} + d_{i+1} s).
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
        let phi = poly::sub(
            &poly::mul(&a(i), &next1),
            &poly::mul(&poly::mul(&o, &o), &next2),
        );
        next2 = next1;
        next1 = phi;
    }
    next1
}

/// Σ_j C(f + j, 2j) (k + d s)^{f−j} m^j s^{2j}: det(M s² + D s + K) of the chain with equal
/// m, d, k (Sect. 4.3; Eq. 4.68 for f = 2 with equal parameters).
pub fn closed_form_damped(f: usize, m: Q, d: Q, k: Q) -> Vec<Q> {
    let c = vec![k, d];
    let mut out = Vec::new();
    for j in 0..=f {
        let mut term = vec![Q::int(binomial((f + j) as u64, 2 * j as u64)) * m.pow(j as u32)];
        for _ in 0..f - j {
            term = poly::mul(&term, &c);
        }
        out = poly::add(&out, &poly::shift(&term, 2 * j));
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
        for (q, hq) in h.iter().enumerate().take(i) {
            v -= binomial(i as u64, q as u64) as f64 * (-a).powi((i - q) as i32) * hq;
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

/// The analytic input of the damped chain (equal m, d > 0, k; Eq. 4.68 generalized to f
/// masses) along `traj` from rest, t in [t0, tf]: F = det A(d/dt) / (k + d d/dt)^{f−1} z_d.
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
