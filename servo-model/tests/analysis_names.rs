//! A model's own names never merge with the symbols the compiler introduces (the Laplace
//! variable, the multipliers): the analysis of a model does not depend on what its variables
//! are called.

use std::collections::HashMap;

use servo_model::{analyze, compile_source};

/// The damped 2-mass chain of seed Eq. 4.66 (m = 1, k = 5, d = 1), output the position of the
/// first mass, with that coordinate named `first`. By Eq. 4.68 the numerator of G(s) is
/// k₂ + d₂ s, so the one zero is −k/d = −5.
fn chain(first: &str, stiffness: &str) -> String {
    format!(
        "model Chain2 {{
            parameters {{ m = 1, {stiffness} = 5, d = 1 }}
            coordinates {{ {first}, x2 }}
            inputs {{ F }}
            kinetic_energy = m/2*der({first})^2 + m/2*der(x2)^2;
            potential_energy = {stiffness}/2*{first}^2 + {stiffness}/2*(x2 - {first})^2;
            dissipation = d/2*der({first})^2 + d/2*(der(x2) - der({first}))^2;
            generalized_forces {{ x2 = F }}
            outputs {{ z = {first} }}
        }}"
    )
}

fn zeros_and_symbolic_tf(src: &str) -> (Vec<[f64; 2]>, String) {
    let model = compile_source(src, &HashMap::new())
        .unwrap_or_else(|d| panic!("{}", d.render("chain", src)))
        .remove(0);
    let a = analyze(&model)
        .expect("the analysis")
        .with_symbolic_transfer_function(&model);
    let tf = a
        .symbolic_transfer_function
        .as_ref()
        .map(servo_model::report::transfer_function)
        .expect("a linear SISO model has a symbolic G(s)");
    (a.zero_dynamics_eigenvalues, tf)
}

#[test]
fn a_coordinate_or_parameter_named_s_is_not_the_laplace_variable() {
    let (zeros, reference_tf) = zeros_and_symbolic_tf(&chain("x1", "k"));
    assert_eq!(zeros.len(), 1, "{zeros:?}");
    assert!(
        (zeros[0][0] + 5.0).abs() < 1e-9 && zeros[0][1] == 0.0,
        "{zeros:?}"
    );
    // The coordinate called `s`: the same zero.
    let (zeros_s, _) = zeros_and_symbolic_tf(&chain("s", "k"));
    assert_eq!(zeros_s, zeros, "a coordinate named s");
    // The stiffness called `s`: G(s) with `s` both a parameter and the variable would
    // collapse; the printed G(s) must be the one of the model with `k`, `k` renamed.
    let (zeros_p, tf_p) = zeros_and_symbolic_tf(&chain("x1", "s"));
    assert_eq!(zeros_p, zeros, "a parameter named s");
    assert_eq!(
        reference_tf,
        "(d*s + k) / (m^2*s^4 + 3*d*m*s^3 + (d^2 + 3*k*m)*s^2 + 2*d*k*s + k^2)"
    );
    // The coefficients name the parameter, the powers name the variable.
    assert_eq!(
        tf_p,
        "(d*s + s) / (m^2*s^4 + 3*d*m*s^3 + (d^2 + 3*m*s)*s^2 + 2*d*s*s + s^2)"
    );
}
