use models::*;
use servo_runtime::Dae;

#[test]
fn chain_original_residual_matches_hand_derivation() {
    // Chain f = 2 at m = 1, k = 5, d = 0: F3 = m v1' + k x1 + k (x1 - x2), F5 = x1 - z_d.
    let mut f = Chain::default().original();
    assert_eq!(f.dimension(), 5);
    let w = [0.5, 0.25, 0.0, 0.0, 2.0];
    let wdot = [0.0, 0.0, 1.0, -1.0, 0.0];
    let mut r = [0.0; 5];
    f.residual(0.0, &w, &wdot, &[0.125], &mut r);
    assert_eq!(r[2], 1.0 + 5.0 * 0.5 + 5.0 * 0.25);
    assert_eq!(r[4], 0.5 - 0.125);
    assert_eq!(Chain::ANALYSIS.dae_index, 5);
}

/// Every unknown's index as a constant of the generated type (issue 19), named as written,
/// `der_x` for a velocity and `x_1` for an indexed element: the names are those of
/// `UNKNOWNS` at those indices.
#[test]
fn unknowns_have_named_indices() {
    use models::{ChainOriginal, CraneOriginal, MassOnCarOriginal};
    assert_eq!(MassOnCarOriginal::UNKNOWNS[MassOnCarOriginal::F], "F");
    assert_eq!(MassOnCarOriginal::UNKNOWNS[MassOnCarOriginal::x1], "x1");
    assert_eq!(
        MassOnCarOriginal::UNKNOWNS[MassOnCarOriginal::der_s1],
        "der(s1)"
    );
    assert_eq!(ChainOriginal::UNKNOWNS[ChainOriginal::x_2], "x[2]");
    assert_eq!(ChainOriginal::UNKNOWNS[ChainOriginal::der_x_1], "der(x[1])");
    assert_eq!(CraneOriginal::UNKNOWNS[CraneOriginal::lambda1], "lambda1");
    assert_eq!(CraneOriginal::UNKNOWNS[CraneOriginal::F2], "F2");
}

/// The Rust side of the smoothness check: the mass-on-car's output has relative degree 4
/// (seed Sect. 4.1), so a smoothstep with s = 3 gives a discontinuous input and s = 4 does not.
#[test]
fn the_analysis_says_when_a_reference_is_not_smooth_enough() {
    use models::MassOnCar;
    let a = MassOnCar::ANALYSIS;
    assert_eq!(a.relative_degree, Some(&[4usize][..]));
    let e = a.check_smoothness(0, 3).unwrap_err();
    assert_eq!((e.smoothness, e.relative_degree), (3, 4));
    assert!(e.to_string().contains("will not be continuous"));
    assert!(a.check_smoothness(0, 4).is_ok());
}
