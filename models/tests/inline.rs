//! `servo_model!` with the model written inline, and the generated API of DESIGN.md.

use servo_runtime::{Dae, FormulationKind, Realization};

servo_derive::servo_model! {
    /// A single mass on a spring, force input, position output: r = 2, index 3.
    model Oscillator {
        parameters { m = 2, k = 8 }
        coordinates { x }
        inputs { F }
        kinetic_energy = m/2*der(x)^2;
        potential_energy = k/2*x^2;
        generalized_forces { x = F }
        outputs { z = x }
    }
}

#[test]
fn inline_model_has_the_design_api() {
    let p = Oscillator::default();
    assert_eq!((p.m, p.k), (2.0, 8.0));
    assert_eq!(Oscillator::COORDINATES, ["x"]);
    assert_eq!(Oscillator::INPUTS, ["F"]);
    assert_eq!(Oscillator::OUTPUTS, ["z"]);
    assert_eq!(Oscillator::MULTIPLIERS, 0);
    assert!(Oscillator::SOURCE.contains("model Oscillator"));
    // By hand: P = 1/m, orthogonal, r = 2, index 3, flat.
    let a = Oscillator::ANALYSIS;
    assert_eq!(a.p, [["1/2"]]);
    assert_eq!(a.realization, Realization::Orthogonal);
    assert_eq!(a.relative_degree, Some(&[2usize][..]));
    assert_eq!(a.dae_index, 3);
    assert!(a.flat);

    // Original form: w = [x, der(x), F], F = [ẋ − v, m v̇ + k x − F, x − z_d].
    let mut orig = Oscillator { m: 2.0, k: 8.0 }.original();
    assert_eq!(orig.kind(), FormulationKind::Original);
    assert_eq!(OscillatorOriginal::UNKNOWNS, ["x", "der(x)", "F"]);
    assert_eq!(OscillatorOriginal::DIFFERENTIAL, [true, true, false]);
    const { assert!(OscillatorOriginal::JACOBIAN_IS_CONSTANT) };
    let mut f = [0.0; 3];
    orig.residual(0.0, &[0.5, 1.0, 3.0], &[1.5, -1.0, 0.0], &[0.25], &mut f);
    // m v̇ + k x − F = 2·(−1) + 8·0.5 − 3.
    assert_eq!(f, [0.5, -2.0 + 8.0 * 0.5 - 3.0, 0.25]);
    // Forward model: known = [F].
    let fwd = Oscillator::default().forward();
    assert_eq!(fwd.known_len(), 1);
    assert_eq!(OscillatorForward::UNKNOWNS, ["x", "der(x)"]);
}

servo_derive::servo_model!(file = "chain.servo", const f = 3, name = ChainF3);

/// The file form with a size override and a new type name: the 3-mass chain has r = 6 and
/// index 7 (seed Sect. 4.3), N = 2·3 + 1 unknowns in the original form.
#[test]
fn file_form_with_const_and_name() {
    assert_eq!(ChainF3::F, 3);
    assert_eq!(ChainF3::ANALYSIS.dae_index, 7);
    assert_eq!(ChainF3Original::N, 7);
    assert_eq!(ChainF3::COORDINATES, ["x[1]", "x[2]", "x[3]"]);
}
