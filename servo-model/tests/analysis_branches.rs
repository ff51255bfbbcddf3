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
