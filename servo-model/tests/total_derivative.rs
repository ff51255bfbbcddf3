//! `der(expr)`, the total time derivative of an expression, against hand derivations: the
//! mass matrix and forces of a cart with a pendulum link whose velocities are written as `der`
//! of its centre's position, and a damper on a support that moves in time.

#[path = "support/evaluate.rs"]
mod evaluate;

use evaluate::{model, point};

/// T = (mc + m)/2 ẋ² + m l/2 cos(a) ẋ ȧ + (m l²/8 + J/2) ȧ², V = −m g l/2 cos(a), by hand
/// from the centre (x + l/2 sin a, −l/2 cos a). Lagrange's equations give
/// M = [[mc + m, m l/2 cos a], [m l/2 cos a, m l²/4 + J]] and, on the right of M v̇,
/// f = [m l/2 sin(a) ȧ², −m g l/2 sin a] (the Coriolis terms of the second row cancel).
#[test]
fn a_pendulum_written_with_der_of_its_position_has_the_hand_derived_equations() {
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../docs/examples/pendulum_der.servo"
    ))
    .unwrap();
    let m = model(&src);
    let (mc, mass, l, j, g) = (1.0, 0.5, 1.0, 0.05, 9.81);
    for (a, va, vx) in [(0.3, -1.2, 0.7), (-2.0, 0.4, -0.1), (1.1, 2.5, 3.0)] {
        let at = point(&m, &[("x", 0.8), ("a", a), ("der(x)", vx), ("der(a)", va)]);
        let eval = |e| m.cas().eval(e, &at).unwrap();
        let mm = m.mass_matrix();
        let expected_m = [
            [mc + mass, mass * l / 2.0 * a.cos()],
            [mass * l / 2.0 * a.cos(), mass * l * l / 4.0 + j],
        ];
        for (r, row) in expected_m.iter().enumerate() {
            for (c, e) in row.iter().enumerate() {
                let got = eval(mm.get(r, c));
                assert!((got - e).abs() < 1e-12, "M[{r}][{c}] at a = {a}: {got}");
            }
        }
        let expected_f = [
            mass * l / 2.0 * a.sin() * va * va,
            -mass * g * l / 2.0 * a.sin(),
        ];
        for (i, (f, e)) in m.forces().iter().zip(expected_f).enumerate() {
            let got = eval(*f);
            assert!((got - e).abs() < 1e-12, "f[{i}] at a = {a}: {got} vs {e}");
        }
    }
    // With the cart held (z = x = const) the link is a pendulum on a fixed hinge:
    // (m l²/4 + J) ä = −m g l/2 sin a, so the zeros are ±i √(m g l/2 / (m l²/4 + J)).
    let omega = (mass * g * l / 2.0 / (mass * l * l / 4.0 + j)).sqrt();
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

/// A damper c to a support at sin(t): the force −c·der(x − sin t) = −c (ẋ − cos t); `der` of
/// an expression of `t` differentiates in t too.
#[test]
fn der_differentiates_the_time_as_well() {
    let m = model(
        "model Support {
            parameters { m = 1, c = 0.5 }
            coordinates { x }
            inputs { F }
            kinetic_energy = m / 2 * der(x)^2;
            generalized_forces { x = F - c * der(x - sin(t)) }
            outputs { z = x }
        }",
    );
    for (t, v) in [(0.0, 1.0), (0.7, -0.3), (2.0, 0.0)] {
        let at = point(&m, &[("x", 0.2), ("der(x)", v), ("t", t)]);
        let got = m.cas().eval(m.forces()[0], &at).unwrap();
        let expected = -0.5 * (v - f64::cos(t));
        assert!(
            (got - expected).abs() < 1e-14,
            "t = {t}: {got} vs {expected}"
        );
    }
}

/// `der` of a coordinate is still its velocity, and `der` of a sum of coordinates the sum of
/// the velocities: the two ways of writing a relative velocity give one model.
#[test]
fn der_of_a_sum_is_the_sum_of_the_velocities() {
    let write = |damper: &str| {
        format!(
            "model Two {{
                parameters {{ m = 1, k = 5, d = 0.5 }}
                coordinates {{ x1, x2 }}
                inputs {{ F }}
                kinetic_energy = m/2*der(x1)^2 + m/2*der(x2)^2;
                potential_energy = k/2*(x2 - x1)^2;
                dissipation = d/2*({damper})^2;
                generalized_forces {{ x2 = F }}
                outputs {{ z = x1 }}
            }}"
        )
    };
    let a = model(&write("der(x2 - x1)"));
    let b = model(&write("der(x2) - der(x1)"));
    let vals = [
        ("x1", 0.1),
        ("x2", -0.4),
        ("der(x1)", 0.9),
        ("der(x2)", -1.7),
    ];
    let (pa, pb) = (point(&a, &vals), point(&b, &vals));
    for (fa, fb) in a.forces().iter().zip(b.forces()) {
        let (va, vb) = (
            a.cas().eval(*fa, &pa).unwrap(),
            b.cas().eval(*fb, &pb).unwrap(),
        );
        assert_eq!(va, vb);
    }
}
