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
