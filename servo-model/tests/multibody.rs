//! Points, bodies and gravity against hand derivations: the mass matrix and forces of a
//! planar two-link arm written with bodies (the textbook M, Coriolis and gravity terms), of a
//! spherical pendulum (a spatial point under gravity), and of a spatial body turned by
//! rotz(a)·rotx(b) (ω in body axes by hand).

#[path = "support/evaluate.rs"]
mod evaluate;

use evaluate::{file_model, model, point};
use servo_model::Model;

/// M and f (M v̇ = f + B u at u = 0) at a point, against the expected values.
fn check(m: &Model, values: &[(&str, f64)], mass: &[Vec<f64>], forces: &[f64]) {
    let at = point(m, values);
    let eval = |e| m.cas().eval(e, &at).unwrap();
    for (r, row) in mass.iter().enumerate() {
        for (c, e) in row.iter().enumerate() {
            let got = eval(m.mass_matrix().get(r, c));
            assert!(
                (got - e).abs() < 1e-12,
                "M[{r}][{c}] at {values:?}: {got} vs {e}"
            );
        }
    }
    for (i, (f, e)) in m.forces().iter().zip(forces).enumerate() {
        let got = eval(*f);
        assert!(
            (got - e).abs() < 1e-11,
            "f[{i}] at {values:?}: {got} vs {e}"
        );
    }
}

/// DESIGN.md's passive arm. With centres at lc = l/2 (Spong, Robot Modeling and Control,
/// Sect. 7.4, by hand): M₁₁ = m₁lc₁² + m₂(l₁² + lc₂² + 2l₁lc₂ cos b) + J₁ + J₂,
/// M₁₂ = m₂(lc₂² + l₁lc₂ cos b) + J₂, M₂₂ = m₂lc₂² + J₂; with h = m₂l₁lc₂ sin b the
/// velocity terms are f₁ ∋ h(2ȧḃ + ḃ²), f₂ ∋ −hȧ²; gravity G₁ = (m₁lc₁ + m₂l₁)g cos a +
/// m₂lc₂g cos(a + b), G₂ = m₂lc₂g cos(a + b); the spring and damper on b: −kb − dḃ.
#[test]
fn a_two_link_arm_written_with_bodies_has_the_textbook_equations() {
    let m = file_model("passive_arm.servo")
        .with_parameters(&[
            ("m1", "1.5"),
            ("m2", "0.8"),
            ("l1", "1.2"),
            ("l2", "0.9"),
            ("J1", "0.1"),
            ("J2", "0.07"),
        ])
        .unwrap();
    let (m1, m2, l1, l2, j1, j2, k, d, g) = (1.5, 0.8, 1.2, 0.9, 0.1, 0.07, 10.0, 0.5, 9.81);
    let (lc1, lc2) = (l1 / 2.0, l2 / 2.0);
    for (a, b, va, vb) in [
        (0.3, -0.8, 1.1, -0.4),
        (2.0, 1.4, -0.6, 2.2),
        (-1.0, 0.0, 0.0, 0.0),
    ] {
        let cb = f64::cos(b);
        let m11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * cb) + j1 + j2;
        let m12 = m2 * (lc2 * lc2 + l1 * lc2 * cb) + j2;
        let m22 = m2 * lc2 * lc2 + j2;
        let h = m2 * l1 * lc2 * f64::sin(b);
        let g1 = (m1 * lc1 + m2 * l1) * g * f64::cos(a) + m2 * lc2 * g * f64::cos(a + b);
        let g2 = m2 * lc2 * g * f64::cos(a + b);
        let f1 = h * (2.0 * va * vb + vb * vb) - g1;
        let f2 = -h * va * va - g2 - k * b - d * vb;
        check(
            &m,
            &[("a", a), ("b", b), ("der(a)", va), ("der(b)", vb)],
            &[vec![m11, m12], vec![m12, m22]],
            &[f1, f2],
        );
    }
}

/// A point on a rod of length l at azimuth a and polar angle b from the downward vertical,
/// position (l sin b cos a, l sin b sin a, −l cos b), gravity (0, 0, −g): by hand
/// T = m l²/2 (sin²b ȧ² + ḃ²), V = −m g l cos b, so M = diag(m l² sin²b, m l²) and
/// f = (−2 m l² sin b cos b ȧ ḃ, m l² sin b cos b ȧ² − m g l sin b).
#[test]
fn a_spherical_pendulum_is_a_spatial_point_under_gravity() {
    let m = model(
        "model Spherical {
            parameters { m = 0.7, l = 1.3, g = 9.81 }
            coordinates { a, b }
            inputs { T }
            point load { mass = m, position = (l*sin(b)*cos(a), l*sin(b)*sin(a), -l*cos(b)) }
            gravity = (0, 0, -g);
            generalized_forces { a = T }
            outputs { z = a }
        }",
    );
    let (mass, l, g) = (0.7, 1.3, 9.81);
    for (a, b, va, vb) in [(0.4, 0.9, 1.5, -0.7), (-2.5, 2.0, -0.3, 0.8)] {
        let (s, c) = (f64::sin(b), f64::cos(b));
        check(
            &m,
            &[("a", a), ("b", b), ("der(a)", va), ("der(b)", vb)],
            &[vec![mass * l * l * s * s, 0.0], vec![0.0, mass * l * l]],
            &[
                -2.0 * mass * l * l * s * c * va * vb,
                mass * l * l * s * c * va * va - mass * g * l * s,
            ],
        );
    }
}

/// A body at a fixed point turned by R = rotz(a)·rotx(b): by hand Rᵀ Ṙ has the axial
/// vector ω = (ḃ, ȧ sin b, ȧ cos b) in body axes, so T = ½(Ixx ḃ² + (Iyy sin²b + Izz cos²b) ȧ²),
/// M = diag(Iyy sin²b + Izz cos²b, Ixx), f = (−2(Iyy − Izz) sin b cos b ȧ ḃ,
/// (Iyy − Izz) sin b cos b ȧ²).
#[test]
fn a_spatial_body_turns_with_the_angular_velocity_in_body_axes() {
    let m = model(
        "model Gimbal {
            parameters { m = 2, Ixx = 0.3, Iyy = 0.5, Izz = 0.2 }
            coordinates { a, b }
            inputs { T }
            body disc { mass = m, inertia = (Ixx, Iyy, Izz), position = (0, 0, 1), rotation = rotz(a) * rotx(b) }
            generalized_forces { a = T }
            outputs { z = a }
        }",
    );
    let (ixx, iyy, izz) = (0.3, 0.5, 0.2);
    for (a, b, va, vb) in [(0.2, 0.7, 1.3, -0.4), (1.0, -1.9, -0.8, 2.1)] {
        let (s, c) = (f64::sin(b), f64::cos(b));
        check(
            &m,
            &[("a", a), ("b", b), ("der(a)", va), ("der(b)", vb)],
            &[vec![iyy * s * s + izz * c * c, 0.0], vec![0.0, ixx]],
            &[
                -2.0 * (iyy - izz) * s * c * va * vb,
                (iyy - izz) * s * c * va * va,
            ],
        );
    }
}

/// The arm's zeros at its equilibrium, by a second method: the textbook linearization
/// M₀ q̈ + D q̇ + K q = B T at rest with z = 2a + b = 0 (default parameters, lc = 1/2), where
/// the static balance of joint 2, m₂ lc₂ g cos(a + b) + k b = 0 with b = −2a, is solved by
/// Newton here. With B = (1, 0) and C = (2, 1) the zeros are the roots of
/// det [[M₀ s² + D s + K, −B], [C, 0]] = −[(M₂₁ − 2M₂₂) s² − 2d s + (K₂₁ − 2K₂₂)].
/// P = H M⁻¹ B of the arm at the defaults, by hand: H = (l1 + l2, l2) = (2, 1), B = (1, 0),
/// M₁₁ = 1.7 + cos b, M₁₂ = 0.35 + cos(b)/2, M₂₂ = 0.35, det M = 0.4725 − cos²(b)/4, so
/// P = (2M₂₂ − M₁₂)/det M = (0.35 − cos(b)/2)/(0.4725 − cos²(b)/4) = (200 cos b − 140)/(100
/// cos²b − 189): one fraction in cos(b), as printed.
#[test]
fn the_arms_coupling_prints_like_a_hand_derivation() {
    let a = servo_model::analyze(&file_model("passive_arm.servo")).unwrap();
    let p = a.model.cas().print(a.p.get(0, 0));
    assert_eq!(p, "(200*cos(b) - 140)/(100*cos(b)^2 - 189)");
}

#[test]
fn the_arms_zeros_are_those_of_the_textbook_linearization() {
    let m = file_model("passive_arm.servo");
    let (m2, l1, l2, j2, k, d, g) = (1.0, 1.0, 1.0, 0.1, 10.0, 0.5, 9.81);
    let lc2 = l2 / 2.0;
    // a with b = −2a: m₂ lc₂ g cos(−a) − 2k a = 0.
    let mut a = 0.0f64;
    for _ in 0..50 {
        let r = m2 * lc2 * g * a.cos() - 2.0 * k * a;
        let dr = -m2 * lc2 * g * a.sin() - 2.0 * k;
        a -= r / dr;
    }
    let b = -2.0 * a;
    let m21 = m2 * (lc2 * lc2 + l1 * lc2 * b.cos()) + j2;
    let m22 = m2 * lc2 * lc2 + j2;
    // K = ∂(G + (0, k b))/∂q; the second row: G₂ = m₂ lc₂ g cos(a + b).
    let k21 = -m2 * lc2 * g * (a + b).sin();
    let k22 = -m2 * lc2 * g * (a + b).sin() + k;
    let (qa, qb, qc) = (m21 - 2.0 * m22, -2.0 * d, k21 - 2.0 * k22);
    let disc = qb * qb - 4.0 * qa * qc;
    assert!(disc > 0.0, "real zeros expected");
    let mut expected = [
        (-qb - disc.sqrt()) / (2.0 * qa),
        (-qb + disc.sqrt()) / (2.0 * qa),
    ];
    expected.sort_by(f64::total_cmp);
    let mut zeros = servo_model::analyze(&m).unwrap().zero_dynamics_eigenvalues;
    zeros.sort_by(|p, q| p[0].total_cmp(&q[0]));
    assert_eq!(zeros.len(), 2, "{zeros:?}");
    for (z, e) in zeros.iter().zip(expected) {
        assert!(
            z[1].abs() < 1e-9 && (z[0] - e).abs() < 1e-7 * e.abs(),
            "{zeros:?} vs {expected:?}"
        );
    }
}

/// The rotary pendulum of `models/rotary_pendulum.servo`, by hand: the load at
/// p = (r cos a − l sin b sin a, r sin a + l sin b cos a, −l cos b) has
/// |∂p/∂a|² = r² + l² sin²b, ∂p/∂a·∂p/∂b = r l cos b, |∂p/∂b|² = l², and the arm adds
/// ma (r/2)² + Iz to M₁₁ (ω = (0, 0, ȧ) in body axes). So
/// M = [[ma r²/4 + Iz + m(r² + l² sin²b), m r l cos b], [m r l cos b, m l²]] and, from
/// Lagrange's equations, f = (m r l sin b ḃ² − 2 m l² sin b cos b ȧ ḃ,
/// m l² sin b cos b ȧ² − m g l sin b). With the arm held (z = a) the load is a plane
/// pendulum: zeros ±i √(g/l).
#[test]
fn a_rotary_pendulum_has_the_hand_derived_equations_and_zeros() {
    let m = file_model("rotary_pendulum.servo");
    let (ma, r, iz, mass, l, g) = (0.5, 0.4, 0.007, 0.2, 0.5, 9.81);
    for (a, b, va, vb) in [(0.3, 0.6, 1.2, -0.5), (-1.7, -2.2, 0.4, 1.9)] {
        let (s, c) = (f64::sin(b), f64::cos(b));
        let m11 = ma * r * r / 4.0 + iz + mass * (r * r + l * l * s * s);
        let m12 = mass * r * l * c;
        check(
            &m,
            &[("a", a), ("b", b), ("der(a)", va), ("der(b)", vb)],
            &[vec![m11, m12], vec![m12, mass * l * l]],
            &[
                mass * r * l * s * vb * vb - 2.0 * mass * l * l * s * c * va * vb,
                mass * l * l * s * c * va * va - mass * g * l * s,
            ],
        );
    }
    let omega = (g / l).sqrt();
    let mut zeros = servo_model::analyze(&m).unwrap().zero_dynamics_eigenvalues;
    zeros.sort_by(|p, q| p[1].total_cmp(&q[1]));
    assert_eq!(zeros.len(), 2, "{zeros:?}");
    for (z, im) in zeros.iter().zip([-omega, omega]) {
        assert!(
            z[0].abs() < 1e-9 && (z[1] - im).abs() < 1e-9,
            "{zeros:?} vs ±{omega}i"
        );
    }
}
