//! A nonlinear model can rest in several equilibria with the same outputs; the analysis
//! linearizes about the one a system at rest sits in, whatever branch Newton meets first.

use std::collections::HashMap;

use servo_model::{analyze, compile_source};

/// The crane of `docs/examples/swinging_crane.servo`: trolley and rope length as outputs,
/// y pointing down, so the load hangs at yL = +|l| below the trolley. `flip` mirrors the
/// vertical axis (y up, the load hanging at yL = −|l|), which must not change the zeros.
fn crane(flip: bool) -> String {
    let sign = if flip { "" } else { "-" };
    format!(
        "model SwingingCrane {{
            parameters {{ mc = 10, J = 1, mL = 2, g = 9.81 }}
            coordinates {{ xc, l, xL, yL }}
            inputs {{ F1, F2 }}
            kinetic_energy = mc/2*der(xc)^2 + J/2*der(l)^2 + mL/2*(der(xL)^2 + der(yL)^2);
            potential_energy = {sign}mL*g*yL;
            generalized_forces {{ xc = F1, l = F2 }}
            constraints {{ (xL - xc)^2 + yL^2 - l^2 }}
            outputs {{ zc = xc, zl = l }}
        }}"
    )
}

/// With the trolley and the rope held, the load is a pendulum of length |l| = 1 (the outputs
/// at −1: there is no equilibrium with a rope of length 0): hanging, its linearization
/// oscillates at ω = √(g/|l|) = √9.81 (zeros ±3.132092i); balanced above the trolley it
/// would give the real pair ±√9.81.
#[test]
fn the_crane_is_analysed_with_its_load_hanging() {
    for flip in [false, true] {
        let src = crane(flip);
        let model = compile_source(&src, &HashMap::new())
            .unwrap_or_else(|d| panic!("{}", d.render("crane", &src)))
            .remove(0);
        let a = analyze(&model).expect("the analysis");
        let value = |name: &str| {
            a.equilibrium
                .iter()
                .find(|(s, _)| a.model.name_of(*s) == name)
                .map(|(_, v)| *v)
                .unwrap()
        };
        let below = if flip { -1.0 } else { 1.0 };
        assert!(
            (value("yL") - below * value("l").abs()).abs() < 1e-12,
            "flip {flip}: the load at yL = {} with l = {}",
            value("yL"),
            value("l")
        );
        let omega = 9.81f64.sqrt();
        let mut zeros = a.zero_dynamics_eigenvalues.clone();
        zeros.sort_by(|p, q| p[1].total_cmp(&q[1]));
        assert_eq!(zeros.len(), 2, "{zeros:?}");
        for (z, im) in zeros.iter().zip([-omega, omega]) {
            assert!(
                z[0].abs() < 1e-9 && (z[1] - im).abs() < 1e-9,
                "flip {flip}: {zeros:?}"
            );
        }
    }
}

/// The analysis of `src`'s first model, and its equilibrium value of `name`.
fn analysed(src: &str) -> (servo_model::Analysis, HashMap<String, f64>) {
    let model = compile_source(src, &HashMap::new())
        .unwrap_or_else(|d| panic!("{}", d.render("model", src)))
        .remove(0);
    let a = analyze(&model).expect("the analysis");
    let at = a
        .equilibrium
        .iter()
        .map(|(s, v)| (a.model.name_of(*s).to_owned(), *v))
        .collect();
    (a, at)
}

/// A crane in minimal coordinates (trolley xc, rope length l, swing angle φ from the
/// vertical), trolley and rope length held: the load hangs at φ = 0, the winch holds it
/// with F2 = −mL g = −19.62 (∂V/∂l = −mL g cos φ), and the load swings at ω = √(g/l) with
/// l = 2 (zeros ±2.214723i, by hand). Newton from the origin (a rope of length 0) lands on
/// φ = −3π, the load above the trolley; its half turn is the hanging load at −2π, the same
/// configuration as 0, which is how the analysis must report it.
#[test]
fn an_angle_is_analysed_hanging_and_within_a_turn() {
    let src = "model CraneWinch {
        parameters { mc = 10, J = 1, mL = 2, g = 9.81 }
        coordinates { xc, l, phi }
        inputs { F1, F2 }
        kinetic_energy = mc/2*der(xc)^2 + J/2*der(l)^2
            + mL/2*(der(xc + l*sin(phi))^2 + der(-l*cos(phi))^2);
        potential_energy = -mL*g*l*cos(phi);
        generalized_forces { xc = F1, l = F2 }
        outputs { zc = xc, zl = l - 2 }
    }";
    let (a, at) = analysed(src);
    assert!(at["phi"].abs() < 1e-12, "{at:?}");
    assert!((at["l"] - 2.0).abs() < 1e-12, "{at:?}");
    assert!((at["F2"] + 19.62).abs() < 1e-9, "{at:?}");
    let omega = (9.81f64 / 2.0).sqrt();
    let mut zeros = a.zero_dynamics_eigenvalues.clone();
    zeros.sort_by(|p, q| p[1].total_cmp(&q[1]));
    assert_eq!(zeros.len(), 2, "{zeros:?}");
    for (z, im) in zeros.iter().zip([-omega, omega]) {
        assert!(z[0].abs() < 1e-9 && (z[1] - im).abs() < 1e-9, "{zeros:?}");
    }
}

/// A rheonomic mass matrix, M = 2 + t, and a known force 1 + sin t: at rest at t = 0 the
/// input holds F = −1 and P = 1/M = 1/2 (by hand). P must be evaluated at t = 0 like the
/// rest of the analysis (it was NaN, and the equilibrium taken for a singular point).
#[test]
fn a_time_varying_mass_matrix_is_evaluated_at_the_start() {
    let src = "model ForcedOsc {
        parameters { k = 4 }
        coordinates { x }
        inputs { F }
        mass_matrix { [2 + t] }
        forces { -k*x + 1 + sin(t) }
        input_matrix { [1] }
        outputs { z = x }
    }";
    let (a, at) = analysed(src);
    assert!((at["F"] + 1.0).abs() < 1e-12, "{at:?}");
    assert!((a.p_numeric[0][0] - 0.5).abs() < 1e-15, "{:?}", a.p_numeric);
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
}

/// A two-link arm in the horizontal plane, torque at joint 1, an elastic passive joint 2,
/// output the tip's height: stretched out at rest, the tip sits at the first link's centre
/// of percussion (M = [[2.62, 0.72], [0.72, 0.32]], M⁻¹B = [1, −2.25], H = [1.8, 0.8]:
/// P = 1.8 − 1.8 = 0), so the relative degree is 3 there, not 2. The linearization
/// G(s) = 90 (s + 20) / (s² (80 s² + 131 s + 2620)) has the one finite zero −20 (by hand);
/// the second zero is infinite and must not appear as a huge number (it was 5e15, "not
/// minimum phase"). Two internal states and one finite zero: stability undecided.
#[test]
fn a_coupling_that_vanishes_at_the_equilibrium_gives_no_infinite_zero() {
    let src = "model ArmTip {
        parameters { m1 = 1, m2 = 0.5, l1 = 1, l2 = 0.8, k = 4, d = 0.2 }
        coordinates { a, b }
        inputs { T }
        point p1 { mass = m1, position = (l1*cos(a), l1*sin(a)) }
        point p2 { mass = m2, position = (l1*cos(a) + l2*cos(a+b), l1*sin(a) + l2*sin(a+b)) }
        potential_energy = k/2*b^2;
        dissipation = d/2*der(b)^2;
        generalized_forces { a = T }
        outputs { z = l1*sin(a) + l2*sin(a+b) }
    }";
    let (a, _) = analysed(src);
    assert!(a.p_numeric[0][0].abs() < 1e-15, "{:?}", a.p_numeric);
    assert_eq!(
        a.zero_dynamics_eigenvalues.len(),
        1,
        "{:?}",
        a.zero_dynamics_eigenvalues
    );
    let z = a.zero_dynamics_eigenvalues[0];
    assert!((z[0] + 20.0).abs() < 1e-9 && z[1] == 0.0, "{z:?}");
    assert_eq!(a.minimum_phase, None);
}
