//! Reference trajectories with exact derivatives of every order (DESIGN.md, "Trajectories").

/// A reference signal z_d(t) whose derivatives are known exactly.
pub trait Trajectory {
    /// `out[j] = z_d^(j)(t)` for `j < out.len()` (value first).
    fn derivatives(&self, t: f64, out: &mut [f64]);
}

/// The known signals `k` of an inverse formulation at `t`: per output, in output order, its
/// reference and derivatives up to its order, `z₁, ż₁, …, z₁^(d₁), z₂, …`
/// ([`crate::Dae::reference_orders`]). A `k` shorter than `Σ (dᵢ + 1)` gets the leading
/// entries only.
#[inline]
pub fn reference_signals<T: Trajectory>(
    trajectories: &[T],
    orders: &[usize],
    t: f64,
    k: &mut [f64],
) {
    let mut rest = k;
    for (trajectory, d) in trajectories.iter().zip(orders) {
        let (this, tail) = rest.split_at_mut((d + 1).min(rest.len()));
        trajectory.derivatives(t, this);
        rest = tail;
    }
}

/// `smoothstep(z0, z1, t0, tf, s)`: `z0 + (z1 − z0) p_s(τ)`, `τ = (t − t0)/(tf − t0)` clamped
/// to [0, 1], where `p_s` is the polynomial of degree 2s + 1 with `p(0) = 0`, `p(1) = 1` and
/// derivatives 1…s zero at both ends. Its input is continuous when s is at least the relative
/// degree.
///
/// Evaluated in stable forms rather than by monomial coefficients (which reach 10¹⁰ and
/// cancel for large s): the value in Bernstein form,
/// `p_s(τ) = Σ_{k=s+1}^{2s+1} C(2s+1, k) τ^k (1−τ)^(2s+1−k)`, and the derivatives from
/// `p_s'(τ) = (2s+1) C(2s, s) τ^s (1−τ)^s` by Leibniz's rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothstep {
    /// Start value.
    pub z0: f64,
    /// End value.
    pub z1: f64,
    /// Start time.
    pub t0: f64,
    /// End time.
    pub tf: f64,
    /// Smoothness: derivatives 1…s vanish at both ends.
    pub s: usize,
}

/// Why a smoothstep cannot be built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrajectoryError {
    /// `tf ≤ t0` or a non-finite argument.
    BadTimes,
    /// `s` above [`Smoothstep::MAX_S`].
    TooSmooth,
}

impl core::fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            TrajectoryError::BadTimes => write!(f, "smoothstep needs finite values and tf > t0"),
            TrajectoryError::TooSmooth => {
                write!(f, "smoothstep supports s ≤ {}", Smoothstep::MAX_S)
            }
        }
    }
}

impl Smoothstep {
    /// The largest supported s.
    pub const MAX_S: usize = 64;

    /// Build; errors on `tf ≤ t0`, non-finite values or `s > MAX_S`.
    pub fn new(
        z0: f64,
        z1: f64,
        t0: f64,
        tf: f64,
        s: usize,
    ) -> Result<Smoothstep, TrajectoryError> {
        if !(z0.is_finite() && z1.is_finite() && t0.is_finite() && tf.is_finite()) || tf <= t0 {
            return Err(TrajectoryError::BadTimes);
        }
        if s > Self::MAX_S {
            return Err(TrajectoryError::TooSmooth);
        }
        Ok(Smoothstep { z0, z1, t0, tf, s })
    }

    /// `p_s^(j)(τ)` for τ in [0, 1].
    pub fn polynomial_derivative(&self, tau: f64, j: usize) -> f64 {
        let s = self.s;
        if j == 0 {
            let mut coefficients = [0.0; Self::MAX_S + 1];
            value_coefficients(s, &mut coefficients);
            return step_value(&coefficients[..=s], tau);
        }
        if j - 1 > 2 * s {
            return 0.0;
        }
        derivative_with_lead(s, tau, j - 1, lead(s, j - 1))
    }

    /// The same smoothstep with the constants of its polynomial computed once (for a
    /// reference evaluated at every step of a real-time loop).
    pub fn prepare(&self) -> PreparedSmoothstep {
        let mut value = [0.0; Self::MAX_S + 1];
        value_coefficients(self.s, &mut value);
        let mut leads = [0.0; 2 * Self::MAX_S + 1];
        for (m, l) in leads.iter_mut().enumerate().take(2 * self.s + 1) {
            *l = lead(self.s, m);
        }
        PreparedSmoothstep {
            step: *self,
            value,
            leads,
        }
    }
}

/// A [`Smoothstep`] whose binomials and leading factors are computed once, at
/// [`Smoothstep::prepare`]: its derivatives are the plain smoothstep's to the last bit (the
/// same operations in the same order), without the O(s) constants recomputed per call.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedSmoothstep {
    step: Smoothstep,
    /// `C(s + k, k)` for k = 0 … s: the value's coefficients in 1 − τ ([`step_value`]).
    value: [f64; Smoothstep::MAX_S + 1],
    /// [`lead`]`(s, m)` for m = 0 … 2s.
    leads: [f64; 2 * Smoothstep::MAX_S + 1],
}

impl PreparedSmoothstep {
    /// The smoothstep it was prepared from.
    pub fn smoothstep(&self) -> &Smoothstep {
        &self.step
    }

    /// `p_s^(j)(τ)` for τ in [0, 1], as [`Smoothstep::polynomial_derivative`].
    #[inline]
    pub fn polynomial_derivative(&self, tau: f64, j: usize) -> f64 {
        let s = self.step.s;
        if j == 0 {
            return step_value(&self.value[..=s], tau);
        }
        if j - 1 > 2 * s {
            return 0.0;
        }
        derivative_with_lead(s, tau, j - 1, self.leads[j - 1])
    }
}

/// `D^(m+1) p_s(τ)` for m ≤ 2s from its leading factor `lead(s, m)`.
///
/// D^m [τ^s (1−τ)^s] by Rodrigues' formula for the Jacobi polynomials P_n^(a,a) (x = 2τ − 1),
/// which the three-term recurrence evaluates stably (the Leibniz sum alternates and loses all
/// digits for s ≳ 30 at middle orders):
///   m ≤ s:      (−1)^m m! (τ(1−τ))^(s−m) P_m^(s−m, s−m)(x),
///   s < m ≤ 2s: (−1)^s m! P_(2s−m)^(m−s, m−s)(x).
fn derivative_with_lead(s: usize, tau: f64, m: usize, lead: f64) -> f64 {
    let u = 1.0 - tau;
    let x = 2.0 * tau - 1.0;
    let (n, a, envelope, sign) = if m <= s {
        let odd = m % 2 == 1;
        (m, s - m, powi(tau * u, s - m), if odd { -1.0 } else { 1.0 })
    } else {
        (2 * s - m, m - s, 1.0, if s % 2 == 1 { -1.0 } else { 1.0 })
    };
    sign * lead * envelope * jacobi_symmetric(n, a, x)
}

/// P_n^(a,a)(x), the Jacobi (Gegenbauer) polynomial with α = β = a, by the three-term
/// recurrence 2k(k+2a)(2k+2a−2) P_k = (2k+2a−1)(2k+2a)(2k+2a−2) x P_(k−1)
/// − 2(k+a−1)²(2k+2a) P_(k−2), from P_0 = 1, P_1 = (a+1) x.
fn jacobi_symmetric(n: usize, a: usize, x: f64) -> f64 {
    let a = a as f64;
    let (mut p0, mut p1) = (1.0, (a + 1.0) * x);
    if n == 0 {
        return p0;
    }
    for k in 2..=n {
        let k = k as f64;
        let c = 2.0 * k + 2.0 * a;
        let next = ((c - 1.0) * c * (c - 2.0) * x * p1
            - 2.0 * (k + a - 1.0) * (k + a - 1.0) * c * p0)
            / (2.0 * k * (k + 2.0 * a) * (c - 2.0));
        p0 = p1;
        p1 = next;
    }
    p1
}

/// `p_s(τ)` for τ in [0, 1] as `τ^(s+1) Σ_{k=0}^{s} C(s+k, k) (1−τ)^k` (the Bernstein form
/// `Σ_{k=s+1}^{2s+1} C(2s+1, k) τ^k (1−τ)^(2s+1−k)` summed by columns), by Horner's rule in
/// 1 − τ over `coefficients[k] = C(s+k, k)` ([`value_coefficients`]): every term is positive,
/// so there is no cancellation (exact for dyadic τ and small s).
#[inline]
fn step_value(coefficients: &[f64], tau: f64) -> f64 {
    // The common smoothnesses unrolled, in the same operations (the power's squarings and the
    // Horner loop with a compile-time length).
    macro_rules! unrolled {
        ($($len:literal)*) => {
            match coefficients.len() {
                $($len => {
                    if let Ok(c) = <&[f64; $len]>::try_from(coefficients) {
                        return horner_value(c, tau);
                    }
                })*
                _ => {}
            }
        };
    }
    unrolled!(1 2 3 4 5 6 7 8 9);
    horner_value(coefficients, tau)
}

/// [`step_value`]'s sum: inlined, so a length known where it is called unrolls the loop and
/// the power.
#[inline(always)]
fn horner_value(coefficients: &[f64], tau: f64) -> f64 {
    let u = 1.0 - tau;
    let mut acc = 0.0;
    for c in coefficients.iter().rev() {
        acc = acc * u + c;
    }
    acc * powi(tau, coefficients.len())
}

/// `out[k] = C(s+k, k)` for k = 0 … s: C(2s, s) first, then C(s+k−1, k−1) = C(s+k, k) k/(s+k)
/// going down, so no binomial is computed afresh.
fn value_coefficients(s: usize, out: &mut [f64]) {
    let mut c = 1.0;
    for i in 0..s {
        c = c * (2 * s - i) as f64 / (i + 1) as f64;
    }
    out[s] = c;
    for k in (1..=s).rev() {
        c = c * k as f64 / (s + k) as f64;
        out[k - 1] = c;
    }
}

/// (2s + 1) C(2s, s) m!, the leading factor of D^(m+1) p_s, in one product of moderate factors
/// (no overflow before the end for s ≤ MAX_S).
fn lead(s: usize, m: usize) -> f64 {
    let mut r = (2 * s + 1) as f64;
    for i in 0..s {
        r = r * (2 * s - i) as f64 / (i + 1) as f64;
    }
    for q in 2..=m {
        r *= q as f64;
    }
    r
}

#[cfg(test)]
fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    let k = k.min(n - k);
    let mut r = 1.0;
    for i in 0..k {
        r = r * (n - i) as f64 / (i + 1) as f64;
    }
    libm::round(r)
}

/// n (n−1) … (n−k+1).
#[cfg(test)]
fn falling(n: usize, k: usize) -> f64 {
    (0..k).map(|q| (n - q) as f64).product()
}

fn powi(x: f64, n: usize) -> f64 {
    crate::math::powi(x, n as i32)
}

/// `out[j] = z_d^(j)(t)` of `step` from its polynomial's derivatives `p(τ, j)`.
#[inline]
fn fill_derivatives(step: &Smoothstep, t: f64, out: &mut [f64], p: impl Fn(f64, usize) -> f64) {
    let span = step.tf - step.t0;
    let tau = (t - step.t0) / span;
    let Some((value, rates)) = out.split_first_mut() else {
        return;
    };
    // At rest before and after the motion (a NaN τ goes on to the polynomial and stays NaN).
    let rest = if tau <= 0.0 {
        Some(step.z0)
    } else if tau >= 1.0 {
        Some(step.z1)
    } else {
        None
    };
    if let Some(z) = rest {
        *value = z;
        rates.fill(0.0);
        return;
    }
    // (z1 − z0) / span^j, by one division per order.
    let mut scale = step.z1 - step.z0;
    *value = step.z0 + p(tau, 0) * scale;
    for (j, o) in rates.iter_mut().enumerate() {
        scale /= span;
        *o = 0.0 + p(tau, j + 1) * scale;
    }
}

impl Trajectory for Smoothstep {
    fn derivatives(&self, t: f64, out: &mut [f64]) {
        fill_derivatives(self, t, out, |tau, j| self.polynomial_derivative(tau, j));
    }
}

impl Trajectory for PreparedSmoothstep {
    #[inline]
    fn derivatives(&self, t: f64, out: &mut [f64]) {
        fill_derivatives(&self.step, t, out, |tau, j| {
            self.polynomial_derivative(tau, j)
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_signals_are_packed_output_by_output() {
        let a = Smoothstep::new(0.0, 1.0, 0.0, 2.0, 3).unwrap();
        let b = Smoothstep::new(2.0, -1.0, 0.5, 1.5, 2).unwrap();
        let t = 0.8;
        let mut k = [0.0; 5];
        reference_signals(&[a, b], &[2, 1], t, &mut k);
        let (mut da, mut db) = ([0.0; 3], [0.0; 2]);
        a.derivatives(t, &mut da);
        b.derivatives(t, &mut db);
        assert_eq!(k, [da[0], da[1], da[2], db[0], db[1]]);
        // Too short: the leading entries, no panic.
        let mut short = [0.0; 4];
        reference_signals(&[a, b], &[2, 1], t, &mut short);
        assert_eq!(short, [da[0], da[1], da[2], db[0]]);
    }

    /// Monomial coefficients of p_s by the textbook formula
    /// `τ^(s+1) Σ_n C(s+n, n) C(2s+1, s−n) (−τ)^n` (exact integers for small s).
    fn monomial(s: usize) -> std::vec::Vec<f64> {
        let mut c = std::vec![0.0; 2 * s + 2];
        for n in 0..=s {
            let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
            c[s + 1 + n] = sign * binomial(s + n, n) * binomial(2 * s + 1, s - n);
        }
        c
    }

    #[test]
    fn textbook_polynomials() {
        // By hand: s = 1: 3τ² − 2τ³; s = 2: 10τ³ − 15τ⁴ + 6τ⁵.
        assert_eq!(monomial(1), [0.0, 0.0, 3.0, -2.0]);
        assert_eq!(monomial(2), [0.0, 0.0, 0.0, 10.0, -15.0, 6.0]);
    }

    #[test]
    fn stable_forms_equal_the_monomial_form() {
        for s in 0..=8 {
            let p = Smoothstep::new(0.0, 1.0, 0.0, 1.0, s).unwrap();
            let c = monomial(s);
            for &tau in &[0.1, 0.37, 0.5, 0.81, 0.99] {
                for j in 0..=2 * s + 1 {
                    let terms = c
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| *i >= j)
                        .map(|(i, ci)| ci * falling(i, j) * libm::pow(tau, (i - j) as f64));
                    let direct: f64 = terms.clone().sum();
                    // The monomial sum cancels: its rounding error is about ε Σ|terms|.
                    let magnitude: f64 = terms.map(f64::abs).sum();
                    let stable = p.polynomial_derivative(tau, j);
                    assert!(
                        (direct - stable).abs() <= 1e-14 * magnitude + 1e-12,
                        "s = {s}, j = {j}, τ = {tau}: {direct} vs {stable}"
                    );
                }
            }
        }
    }

    /// The value by Horner's rule in 1 − τ against the Bernstein sum term by term (all terms
    /// positive in both, so both are accurate to a few ε relative), for every s and τ on
    /// both sides of 1/2.
    #[test]
    fn the_value_is_the_bernstein_sum() {
        for s in 0..=Smoothstep::MAX_S {
            let n = 2 * s + 1;
            for &tau in &[1e-3, 0.1, 0.37, 0.5, 0.500001, 0.81, 0.999] {
                let sum: f64 = (s + 1..=n)
                    .map(|k| {
                        binomial(n, k)
                            * libm::pow(tau, k as f64)
                            * libm::pow(1.0 - tau, (n - k) as f64)
                    })
                    .sum();
                let value = Smoothstep::new(0.0, 1.0, 0.0, 1.0, s)
                    .unwrap()
                    .polynomial_derivative(tau, 0);
                assert!(
                    (value - sum).abs() <= 1e-13 * sum,
                    "s = {s}, τ = {tau}: {value} vs {sum}"
                );
            }
        }
    }

    /// s = 64 (the 32-mass chain needs p^(j) up to j = 64): exact values of the monomial
    /// form in rationals (Python's fractions, dyadic τ). The Leibniz sum this replaced was off
    /// by factors up to 170 at middle orders.
    #[test]
    fn large_s_derivatives_are_exact_to_rounding() {
        let p = Smoothstep::new(0.0, 1.0, 0.0, 1.0, 64).unwrap();
        let exact = [
            (0.375, 1, 0.1459614784703703),
            (0.375, 20, 7.772964216601235e+33),
            (0.375, 41, -6.169041673516431e+76),
            (0.375, 64, 1.6491309659480234e+125),
            (0.375, 65, -3.2880851835337283e+127),
            (0.375, 90, 1.8279597093107734e+180),
            (0.375, 129, 1.1914507711874142e+255),
            (0.8125, 1, 1.5512903070994465e-13),
            (0.8125, 20, 8.648021480093428e+28),
            (0.8125, 41, -2.5015694242667207e+74),
            (0.8125, 64, -1.1386991665039767e+125),
            (0.8125, 65, 3.9981061955767483e+127),
            (0.8125, 90, -6.832784354536734e+182),
            (0.8125, 129, 1.1914507711874142e+255),
        ];
        for (tau, j, v) in exact {
            let got = p.polynomial_derivative(tau, j);
            assert!(
                ((got - v) / v).abs() < 1e-12,
                "τ = {tau}, j = {j}: {got:e} vs {v:e}"
            );
        }
        assert_eq!(p.polynomial_derivative(0.5, 130), 0.0);
    }

    /// The prepared smoothstep computes the same operations in the same order: its derivatives
    /// are the plain one's bit for bit, at every s, inside, at and beyond the ends, for every
    /// order including those past the polynomial's degree.
    #[test]
    fn prepared_equals_plain_to_the_bit() {
        for s in 0..=Smoothstep::MAX_S {
            let plain = Smoothstep::new(-0.3, 2.1, 0.5, 4.0, s).unwrap();
            let prepared = plain.prepare();
            assert_eq!(prepared.smoothstep(), &plain);
            let orders = 2 * s + 4;
            let (mut a, mut b) = (
                [0.0; 2 * Smoothstep::MAX_S + 4],
                [0.0; 2 * Smoothstep::MAX_S + 4],
            );
            for t in [0.0, 0.5, 0.500001, 1.3, 2.25, 3.99, 4.0, 7.0] {
                plain.derivatives(t, &mut a[..orders]);
                prepared.derivatives(t, &mut b[..orders]);
                for j in 0..orders {
                    assert_eq!(
                        a[j].to_bits(),
                        b[j].to_bits(),
                        "s = {s}, t = {t}, order {j}"
                    );
                }
            }
        }
    }

    #[test]
    fn end_conditions_hold_for_large_s() {
        for s in [1, 4, 10, 20, 30, 64] {
            let p = Smoothstep::new(0.0, 1.0, 0.0, 1.0, s).unwrap();
            assert!((p.polynomial_derivative(1.0, 0) - 1.0).abs() < 1e-14);
            assert_eq!(p.polynomial_derivative(0.0, 0), 0.0);
            for j in 1..=s {
                assert_eq!(
                    p.polynomial_derivative(0.0, j),
                    0.0,
                    "s = {s}, j = {j} at 0"
                );
                assert_eq!(
                    p.polynomial_derivative(1.0, j),
                    0.0,
                    "s = {s}, j = {j} at 1"
                );
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences_and_clamp() {
        let p = Smoothstep::new(0.5, 2.5, 0.0, 10.0, 4).unwrap();
        let mut d = [0.0; 6];
        let mut dp = [0.0; 6];
        let mut dm = [0.0; 6];
        let (t, h) = (3.7, 1e-5);
        p.derivatives(t, &mut d);
        p.derivatives(t + h, &mut dp);
        p.derivatives(t - h, &mut dm);
        for j in 0..5 {
            let fd = (dp[j] - dm[j]) / (2.0 * h);
            assert!(
                (fd - d[j + 1]).abs() < 1e-6 * (1.0 + d[j + 1].abs()),
                "order {}",
                j + 1
            );
        }
        p.derivatives(-1.0, &mut d);
        assert_eq!(d, [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        p.derivatives(12.0, &mut d);
        assert_eq!(d, [2.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        p.derivatives(5.0, &mut d);
        assert!((d[0] - 1.5).abs() < 1e-15, "symmetric midpoint");
    }
}
