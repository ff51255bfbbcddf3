//! The extended mass-on-car (Sect. 4.2, Eqs. 4.21–4.25) for 0° < α < 90° with damping:
//! the internal dynamics Eq. 4.37, and its integration by classical RK4 as the reference of
//! Figs. 10 and 11 (the seed uses Matlab's Runge–Kutta 45).
//!
//! ## The internal dynamics (Eqs. 4.36, 4.37)
//!
//! η = [s1, s2, ṡ2], η̇ = A_2 η + f(z̈), with f(z̈) = b z̈ from the z̈ terms of rows 1 and 3 of
//! Eq. 4.36: b = [−(m3/d1 + m2/(d1 sin²α)), 0, −cos α / sin²α]. By hand from Eq. 4.28:
//! row 1 is z̈ = −(m3 F_SD,1 sin²α + m2 F_SD,2 cos α)/(m3 (m2 + m3 sin²α)), so
//! F_SD,1 = d1 ṡ1 + k1 s1 = −(m2 + m3 sin²α)/sin²α · z̈ − m2 cos α F_SD,2/(m3 sin²α), i.e.
//!   d1 ṡ1 = −k1 s1 − (m2/sin²α + m3) z̈ − m2 cos α/(m3 sin²α) F_SD,2          (row 1 of 4.36);
//! row 3 is s̈2 = F_SD,1 cos α/(m2 + m3 sin²α) − (m2 + m3) F_SD,2/(m3 (m2 + m3 sin²α)); with
//! F_SD,1 from above the F_SD,2 terms collect to
//!   −F_SD,2 (m2 cos²α + (m2 + m3) sin²α)/(m3 sin²α (m2 + m3 sin²α)) = −F_SD,2/(m3 sin²α),
//! so s̈2 = −F_SD,2/(m3 sin²α) − (cos α/sin²α) z̈                                (row 3 of 4.36).
//! The unit tests check these rows numerically against Eq. 4.23
//! (M v̇ = −[0, F_SD,1, F_SD,2] + [F, 0, 0]) at arbitrary states.
//!
//! ## The error expected of implicit Euler, [`InternalSample::lead`]
//!
//! The coordinate change of Eq. 4.26 is linear and constant, so the discrete inverse model
//! (Eqs. 4.22, 4.23, 4.25 by implicit Euler) is implicit Euler on Eq. 4.37, driven not by
//! z̈_d but by the discrete acceleration a_{n+1} = (ż_{n+1} − ż_n)/Δt with z_n = z_d(t_n)
//! (the servo-constraint) and ż_{n+1} = (z_{n+1} − z_n)/Δt: a second backward difference,
//! a_{n+1} = z̈_d(t_{n+1}) − Δt z⃛_d(t_{n+1}) + O(Δt²). Implicit Euler's local error is
//! −(Δt²/2) η̈. So the global error is e = Δt E + O(Δt²) with
//!   Ė = A_2 E + η̈/2 − b z⃛_d,   E(0) = 0,
//! which [`internal_reference`] integrates next to η.

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

use servo_runtime::{Smoothstep, Trajectory};

/// The parameters of Table 3 and the angle α (radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    /// m1 (kg) (body 1, driven by F).
    pub m1: f64,
    /// m2 (kg).
    pub m2: f64,
    /// m3 (kg) (body 3, on the incline; its horizontal position is the output).
    pub m3: f64,
    /// k1 (N/m) (body 1 to body 2).
    pub k1: f64,
    /// k2 (N/m) (body 2 to body 3, along the incline).
    pub k2: f64,
    /// d1 (N s/m).
    pub d1: f64,
    /// d2 (N s/m).
    pub d2: f64,
    /// α (rad).
    pub alpha: f64,
}

/// Eq. 4.37: η̇ = A_2 η + b z̈ for η = [s1, s2, ṡ2] (0° < α < 90°, d1 > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalDynamics {
    /// A_2 of Eq. 4.37.
    pub a: [[f64; 3]; 3],
    /// f(z̈) = b z̈, from Eq. 4.36.
    pub b: [f64; 3],
}

impl InternalDynamics {
    /// A_2 and b of Eqs. 4.36, 4.37 at `p`.
    pub fn new(p: &Parameters) -> InternalDynamics {
        let (s2a, ca) = (p.alpha.sin().powi(2), p.alpha.cos());
        let a = [
            [
                -p.k1 / p.d1,
                -p.k2 * p.m2 * ca / (p.d1 * p.m3 * s2a),
                -p.d2 * p.m2 * ca / (p.d1 * p.m3 * s2a),
            ],
            [0.0, 0.0, 1.0],
            [0.0, -p.k2 / (p.m3 * s2a), -p.d2 / (p.m3 * s2a)],
        ];
        let b = [-(p.m3 / p.d1 + p.m2 / (p.d1 * s2a)), 0.0, -ca / s2a];
        InternalDynamics { a, b }
    }

    /// A_2 x.
    fn apply(&self, x: &[f64; 3]) -> [f64; 3] {
        let a = &self.a;
        [0, 1, 2].map(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2])
    }
}

/// One step of [`internal_reference`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InternalSample {
    /// t = n h.
    pub t: f64,
    /// η = [s1, s2, ṡ2] (Eq. 4.37).
    pub eta: [f64; 3],
    /// E, the leading error coefficient of implicit Euler: its η at step Δt is
    /// η + Δt E + O(Δt²) (module comment).
    pub lead: [f64; 3],
}

/// Eq. 4.37 from rest (η(0) = 0, E(0) = 0) driven by the exact z̈_d, z⃛_d of `traj`, by
/// classical RK4 with step `h` up to `t_end`: one sample per step, t = 0 first.
pub fn internal_reference(
    p: &Parameters,
    traj: &Smoothstep,
    h: f64,
    t_end: f64,
) -> Vec<InternalSample> {
    let dynamics = InternalDynamics::new(p);
    let b = dynamics.b;
    // State [η, E]; the right-hand side with z̈, z⃛ at time t.
    let rhs = |t: f64, x: &[f64; 6]| -> [f64; 6] {
        let mut d = [0.0; 4];
        traj.derivatives(t, &mut d);
        let (zdd, zddd) = (d[2], d[3]);
        let eta = [x[0], x[1], x[2]];
        let e = [x[3], x[4], x[5]];
        let ae = dynamics.apply(&eta);
        let etadot = [0, 1, 2].map(|i| ae[i] + b[i] * zdd);
        let aed = dynamics.apply(&etadot);
        let etaddot = [0, 1, 2].map(|i| aed[i] + b[i] * zddd);
        let aee = dynamics.apply(&e);
        let edot = [0, 1, 2].map(|i| aee[i] + 0.5 * etaddot[i] - b[i] * zddd);
        [etadot[0], etadot[1], etadot[2], edot[0], edot[1], edot[2]]
    };
    let steps = (t_end / h).round() as usize;
    let mut x = [0.0; 6];
    let mut out = Vec::with_capacity(steps + 1);
    out.push(InternalSample {
        t: 0.0,
        eta: [0.0; 3],
        lead: [0.0; 3],
    });
    let add = |x: &[f64; 6], k: &[f64; 6], c: f64| -> [f64; 6] {
        [0, 1, 2, 3, 4, 5].map(|i| x[i] + c * k[i])
    };
    for n in 0..steps {
        let t = n as f64 * h;
        let k1 = rhs(t, &x);
        let k2 = rhs(t + h / 2.0, &add(&x, &k1, h / 2.0));
        let k3 = rhs(t + h / 2.0, &add(&x, &k2, h / 2.0));
        let k4 = rhs(t + h, &add(&x, &k3, h));
        for i in 0..6 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out.push(InternalSample {
            t: (n + 1) as f64 * h,
            eta: [x[0], x[1], x[2]],
            lead: [x[3], x[4], x[5]],
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    /// Table 3 with d1 = d2 = 1 at 45° (the seed's case 2, Figs. 9–11).
    const CASE_2: Parameters = Parameters {
        m1: 1.0,
        m2: 1.0,
        m3: 2.0,
        k1: 5.0,
        k2: 5.0,
        d1: 1.0,
        d2: 1.0,
        alpha: FRAC_PI_4,
    };

    /// Solve the 3×3 system `a x = r` (Cramer's rule).
    fn solve3(a: [[f64; 3]; 3], r: [f64; 3]) -> [f64; 3] {
        let det = |m: [[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d = det(a);
        [0, 1, 2].map(|c| {
            let mut m = a;
            for i in 0..3 {
                m[i][c] = r[i];
            }
            det(m) / d
        })
    }

    #[test]
    fn eq_4_36_follows_from_eq_4_23() {
        let p = CASE_2;
        let InternalDynamics { a: a2, b } = InternalDynamics::new(&p);
        let ca = p.alpha.cos();
        // Eq. 4.23.
        let m = [
            [p.m1 + p.m2 + p.m3, p.m2 + p.m3, p.m3 * ca],
            [p.m2 + p.m3, p.m2 + p.m3, p.m3 * ca],
            [p.m3 * ca, p.m3 * ca, p.m3],
        ];
        for (s1, ds1, s2, ds2, force) in [
            (0.3, -0.7, 0.2, 1.1, 2.0),
            (-1.2, 0.4, 0.9, -0.3, -0.8),
            (0.0, 0.0, 0.5, 0.0, 0.0),
        ] {
            let (fsd1, fsd2) = (p.d1 * ds1 + p.k1 * s1, p.d2 * ds2 + p.k2 * s2);
            let vdot = solve3(m, [force, -fsd1, -fsd2]);
            let zdd = vdot[0] + vdot[1] + vdot[2] * ca; // Eq. 4.24 differentiated twice
            let eta = [s1, s2, ds2];
            let rhs = InternalDynamics::new(&p).apply(&eta);
            let etadot = [rhs[0] + b[0] * zdd, rhs[1], rhs[2] + b[2] * zdd];
            let want = [ds1, ds2, vdot[2]];
            for i in 0..3 {
                assert!(
                    (etadot[i] - want[i]).abs() < 1e-12,
                    "row {i}: Eq. 4.37 gives {}, Eq. 4.23 {}",
                    etadot[i],
                    want[i]
                );
            }
            // Eq. 4.36 written out (row 1) equals the A_2 form.
            let s2a = p.alpha.sin().powi(2);
            let row1 = -p.m2 * fsd2 * ca / (p.d1 * p.m3 * s2a) - p.k1 / p.d1 * s1
                + (-p.m3 / p.d1 - p.m2 / (p.d1 * s2a)) * zdd;
            assert!((row1 - ds1).abs() < 1e-12);
        }
        // Eq. 4.38: λ = −k1/d1 and −(d2 ± sqrt(d2² − 4 k2 m3 sin²α))/(2 m3 sin²α); A_2 is
        // block triangular, so the characteristic polynomial is (λ − a11)(λ² − a33 λ − a32).
        assert_eq!(a2[0][0], -p.k1 / p.d1);
        let q = p.m3 * p.alpha.sin().powi(2);
        let disc = p.d2 * p.d2 - 4.0 * p.k2 * q; // < 0: lightly damped
        let (re, im) = (-p.d2 / (2.0 * q), (-disc).sqrt() / (2.0 * q));
        // λ² − a33 λ − a32 at λ = re + i im.
        let real = re * re - im * im - a2[2][2] * re - a2[2][1];
        let imag = 2.0 * re * im - a2[2][2] * im;
        assert!(real.abs() < 1e-12 && imag.abs() < 1e-12);
    }

    /// The leading error coefficient E against implicit Euler on Eq. 4.37 itself, driven by
    /// the second backward difference of z_d (module comment): η_IE − η = Δt E + O(Δt²), so
    /// the remainder at Δt = 0.01 is within 10 % of max |Δt E| and drops by about 4 when Δt
    /// halves.
    #[test]
    fn lead_predicts_implicit_euler_on_eq_4_37() {
        let p = CASE_2;
        let traj = Smoothstep::new(1.0, 4.0, 0.0, 15.0, 3).unwrap();
        let (h, t_end) = (1e-3, 20.0);
        let reference = internal_reference(&p, &traj, h, t_end);
        let dynamics = InternalDynamics::new(&p);
        let remainder = |dt: f64| -> ([f64; 2], [f64; 2]) {
            let mut m = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] = f64::from(u8::from(i == j)) - dt * dynamics.a[i][j];
                }
            }
            let stride = (dt / h).round() as usize;
            let z = |t: f64| {
                let mut d = [0.0; 2];
                traj.derivatives(t, &mut d);
                d
            };
            let (mut eta, mut zdot) = ([0.0; 3], z(0.0)[1]);
            let (mut rem, mut lead) = ([0.0f64; 2], [0.0f64; 2]);
            for n in 0..(t_end / dt).round() as usize {
                let (t0, t1) = (n as f64 * dt, (n + 1) as f64 * dt);
                let zdot1 = (z(t1)[0] - z(t0)[0]) / dt;
                let acc = (zdot1 - zdot) / dt;
                zdot = zdot1;
                eta = solve3(m, [0, 1, 2].map(|i| eta[i] + dt * dynamics.b[i] * acc));
                let r = reference[(n + 1) * stride];
                for j in 0..2 {
                    rem[j] = rem[j].max((eta[j] - r.eta[j] - dt * r.lead[j]).abs());
                    lead[j] = lead[j].max((dt * r.lead[j]).abs());
                }
            }
            (rem, lead)
        };
        let (rem_001, lead_001) = remainder(0.01);
        let (rem_002, _) = remainder(0.02);
        eprintln!(
            "implicit Euler on Eq. 4.37, s1, s2: |e − Δt E| = {:.2e}, {:.2e} (Δt = 0.02), \
             {:.2e}, {:.2e} (Δt = 0.01); max |Δt E| = {:.2e}, {:.2e} (Δt = 0.01)",
            rem_002[0], rem_002[1], rem_001[0], rem_001[1], lead_001[0], lead_001[1]
        );
        for j in 0..2 {
            assert!(
                rem_001[j] <= 0.1 * lead_001[j],
                "s{}: remainder {:e} against Δt E {:e}",
                j + 1,
                rem_001[j],
                lead_001[j]
            );
            assert!(
                rem_002[j] / rem_001[j] > 3.0,
                "s{}: remainder {:e} at 0.02, {:e} at 0.01",
                j + 1,
                rem_002[j],
                rem_001[j]
            );
        }
    }

    /// The RK4 reference against the exact solution of a case with one: with z̈_d = 0 after
    /// the transition (t ≥ tf), η decays by e^{A_2 t}; checked on the s1 row, whose
    /// coupling vanishes at α = 90° (cos α = 0): ṡ1 = −(k1/d1) s1 + b1 z̈, so
    /// s1(t) = ∫ e^{−(k1/d1)(t − τ)} b1 z̈(τ) dτ, here by a fine midpoint sum.
    #[test]
    fn rk4_matches_the_decoupled_s1_row() {
        let p = Parameters {
            alpha: std::f64::consts::FRAC_PI_2,
            ..CASE_2
        };
        let traj = Smoothstep::new(1.0, 4.0, 0.0, 15.0, 3).unwrap();
        let h = 1e-3;
        let r = internal_reference(&p, &traj, h, 16.0);
        let b1 = InternalDynamics::new(&p).b[0];
        let lam = p.k1 / p.d1;
        for &t in &[3.0, 7.5, 12.0, 16.0] {
            let n = 200_000;
            let dt = t / n as f64;
            let mut d = [0.0; 3];
            let s1: f64 = (0..n)
                .map(|i| {
                    let tau = (i as f64 + 0.5) * dt;
                    traj.derivatives(tau, &mut d);
                    (-lam * (t - tau)).exp() * b1 * d[2] * dt
                })
                .sum();
            let got = r[(t / h).round() as usize];
            eprintln!(
                "t = {t}: s1 = {:.9}, |RK4 − quadrature| = {:.1e}",
                s1,
                (got.eta[0] - s1).abs()
            );
            assert!((got.t - t).abs() < 1e-12);
            assert!(
                (got.eta[0] - s1).abs() < 1e-8,
                "t = {t}: RK4 {} vs quadrature {s1}",
                got.eta[0]
            );
        }
    }
}
