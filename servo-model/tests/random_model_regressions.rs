//! Models found by the random valid-model generator (tests/random_models.rs,
//! examples/random_models.rs) that hung or panicked, kept as regressions (issue 9).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use servo_cas::CasError;
use servo_model::{AnalysisError, FormulationError, Kind};

/// Found by `random_models --models 100 --seed 1` (its first cart pendulum): a cart with
/// three pendulum links and two inputs. Before the CAS work budget, `analyze` ran for
/// minutes (not finished after 10 min): the Bareiss elimination for the rank of P
/// (`Cas::rank` → `echelon`) zero-tests entries whose expansion has up to 200 000 terms of
/// large rationals and applies the Pythagorean rules to them one rewrite at a time. Now
/// the analysis, and the projected and extended forms, stop with `CasError::TooLarge`;
/// the original and substituted forms (no elimination) are still built.
const THREE_LINK_PENDULUM: &str = "
model CartPendulum {
    parameters { mc = 2.36, g = 9.81, m1 = 1.91, l1 = 1.00, m2 = 0.86, l2 = 0.38, m3 = 0.61, l3 = 0.57, dc = 0.76 }
    coordinates { xc, phi1, phi2, phi3 }
    inputs { u1, u2 }
    let vx1 = der(xc) + l1 * cos(phi1) * der(phi1);
    let vy1 = 0 + l1 * sin(phi1) * der(phi1);
    let vx2 = der(xc) + l1 * cos(phi1) * der(phi1) + l2 * cos(phi2) * der(phi2);
    let vy2 = 0 + l1 * sin(phi1) * der(phi1) + l2 * sin(phi2) * der(phi2);
    let vx3 = der(xc) + l1 * cos(phi1) * der(phi1) + l2 * cos(phi2) * der(phi2) + l3 * cos(phi3) * der(phi3);
    let vy3 = 0 + l1 * sin(phi1) * der(phi1) + l2 * sin(phi2) * der(phi2) + l3 * sin(phi3) * der(phi3);
    kinetic_energy = mc / 2 * der(xc)^2 + m1 / 2 * (vx1^2 + vy1^2) + m2 / 2 * (vx2^2 + vy2^2) + m3 / 2 * (vx3^2 + vy3^2);
    potential_energy = m1 * g * (0 - l1 * cos(phi1)) + m2 * g * (0 - l1 * cos(phi1) - l2 * cos(phi2)) + m3 * g * (0 - l1 * cos(phi1) - l2 * cos(phi2) - l3 * cos(phi3));
    dissipation = dc / 2 * der(xc)^2;
    generalized_forces { xc = u1, phi1 = u2 }
    outputs { z1 = xc, z2 = phi1 }
}
";

fn too_large(e: &CasError) -> bool {
    matches!(e, CasError::TooLarge { .. })
}

#[test]
fn three_link_pendulum_stops_at_the_work_budget_instead_of_hanging() {
    let mut model = servo_model::compile_source(THREE_LINK_PENDULUM, &HashMap::new())
        .unwrap()
        .remove(0);
    // A hundredth of the default budget keeps the debug build quick; the default gives the same
    // outcome in release within about 2 s per stage.
    model
        .cas
        .set_work_limit(servo_cas::DEFAULT_WORK_LIMIT / 100);
    let start = Instant::now();
    match servo_model::analyze(&model, &HashMap::new()) {
        Err(AnalysisError::Cas(e)) => {
            assert!(too_large(&e), "{e}");
            let msg = e.to_string();
            assert!(msg.contains("too large") && msg.contains("budget"), "{msg}");
        }
        other => panic!("expected TooLarge, got {other:?}"),
    }
    for kind in Kind::ALL {
        match servo_model::formulate(&mut model, kind) {
            Ok(f) => {
                // What was built is usable: a tape.
                servo_model::tape::build(&mut model, &f, &HashMap::new())
                    .unwrap_or_else(|e| panic!("{}: {e}", kind.as_str()));
            }
            Err(FormulationError::Analysis(AnalysisError::Cas(e))) => {
                assert!(too_large(&e), "{}: {e}", kind.as_str())
            }
            Err(e) => panic!("{}: unexpected {e}", kind.as_str()),
        }
    }
    assert!(
        start.elapsed() < Duration::from_secs(60),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn the_work_budget_is_per_derivation_and_restartable() {
    // The budget is reset by every analysis and formulation: a model that fits is not
    // penalised by the work done before it on the same arena.
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/crane.servo"
    ))
    .unwrap();
    let mut model = servo_model::compile_source(&src, &HashMap::new())
        .unwrap()
        .remove(0);
    for _ in 0..3 {
        for kind in Kind::ALL {
            let _ = servo_model::formulate(&mut model, kind);
        }
        servo_model::analyze(&model, &HashMap::new()).expect("the crane fits the budget");
    }
    // A budget too small for it is a clean error, not a wrong answer.
    model.cas.set_work_limit(100);
    match servo_model::analyze(&model, &HashMap::new()) {
        Err(AnalysisError::Cas(e)) => assert!(too_large(&e), "{e}"),
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

/// Found by the long run (`random_models --models 10000 --seed 1`): its watchdog reported
/// this model over 120 s once (a linear car with three bodies on inclines, angles as
/// parameters inside cos/sin, so P is a 1×1 entry of nested numeric trig constants). It
/// reruns deterministically in about 2 s in release (the analysis and the projected and
/// extended forms stop at the work budget); kept with a time bound.
const THREE_INCLINES: &str = "
model Incline {
    parameters { m0 = 2.75, m1 = 1.29, k1 = 1.93, a1 = 0.62, m2 = 2.21, k2 = 7.19, a2 = 1.29, d2 = 0.35, m3 = 1.97, k3 = 6.33, a3 = 0.85, d3 = 0.60 }
    coordinates { x0, s1, s2, s3 }
    inputs { u1 }
    let vx1 = der(x0) + der(s1) * cos(a1);
    let vy1 = 0 + der(s1) * sin(a1);
    let vx2 = der(x0) + der(s1) * cos(a1) + der(s2) * cos(a2);
    let vy2 = 0 + der(s1) * sin(a1) + der(s2) * sin(a2);
    let vx3 = der(x0) + der(s1) * cos(a1) + der(s2) * cos(a2) + der(s3) * cos(a3);
    let vy3 = 0 + der(s1) * sin(a1) + der(s2) * sin(a2) + der(s3) * sin(a3);
    kinetic_energy = m0 / 2 * der(x0)^2 + m1 / 2 * (vx1^2 + vy1^2) + m2 / 2 * (vx2^2 + vy2^2) + m3 / 2 * (vx3^2 + vy3^2);
    potential_energy = k1 / 2 * s1^2 + k2 / 2 * s2^2 + k3 / 2 * s3^2;
    dissipation = d2 / 2 * der(s2)^2 + d3 / 2 * der(s3)^2;
    generalized_forces { x0 = u1 }
    outputs { z1 = x0 - 0.5 * s1 + 0.25 * x0 }
}
";

/// Found by the long run (seed 1, before the budget was checked in the relative degree):
/// a 7-mass chain with the output q4 + 0.1 sin(q4). `vector_relative_degree` took 8 time
/// derivatives of sin(q4) through the chain's dynamics without a budget check and ran for
/// over 15 minutes. Now the analysis stops with `TooLarge` (release: about 2.7 s in all).
const CHAIN_WITH_SINE_OUTPUT: &str = "
model ChainExplicit {
    parameters { m1 = 2.05, m2 = 1.93, m3 = 2.29, m4 = 2.90, m5 = 3.00, m6 = 1.52, m7 = 1.69, k1 = 7.98, k2 = 6.29, d2 = 0.88, k3 = 9.42, d3 = 0.51, k4 = 7.71, k5 = 3.58, d5 = 0.36, k6 = 1.47, k7 = 6.74 }
    coordinates { q1, q2, q3, q4, q5, q6, q7 }
    inputs { u1 }
    mass_matrix { [m1, 0, 0, 0, 0, 0, 0], [0, m2, 0, 0, 0, 0, 0], [0, 0, m3, 0, 0, 0, 0], [0, 0, 0, m4, 0, 0, 0], [0, 0, 0, 0, m5, 0, 0], [0, 0, 0, 0, 0, m6, 0], [0, 0, 0, 0, 0, 0, m7] }
    forces { -k1 * q1, -k2 * q2 + k2 * q1 - d2 * der(q2), -k3 * q3 + k3 * q2 - d3 * der(q3), -k4 * q4 + k4 * q3, -k5 * q5 + k5 * q4 - d5 * der(q5), -k6 * q6 + k6 * q5, -k7 * q7 + k7 * q6 }
    input_matrix { [0], [0], [0], [0], [0], [0], [1] }
    outputs { z1 = q4 + 0.1 * sin(q4) }
}
";

/// Every stage ends in Ok or a clean error within `bound`, at a hundredth of the budget.
fn finishes_cleanly(src: &str, bound: Duration) {
    let mut model = servo_model::compile_source(src, &HashMap::new())
        .unwrap()
        .remove(0);
    model
        .cas
        .set_work_limit(servo_cas::DEFAULT_WORK_LIMIT / 100);
    let start = Instant::now();
    let _ = servo_model::analyze(&model, &HashMap::new());
    let _ = servo_model::relative_degree(&model, &HashMap::new());
    for kind in Kind::ALL {
        if let Ok(f) = servo_model::formulate(&mut model, kind) {
            let _ = servo_model::tape::build(&mut model, &f, &HashMap::new());
        }
    }
    assert!(start.elapsed() < bound, "{:?}", start.elapsed());
}

#[test]
fn three_inclines_finish() {
    finishes_cleanly(THREE_INCLINES, Duration::from_secs(60));
}

#[test]
fn chain_with_a_sine_output_stops_at_the_budget_in_the_relative_degree() {
    let model = servo_model::compile_source(CHAIN_WITH_SINE_OUTPUT, &HashMap::new())
        .unwrap()
        .remove(0);
    let mut m = model.clone();
    m.cas.set_work_limit(servo_cas::DEFAULT_WORK_LIMIT / 100);
    match servo_model::relative_degree(&m, &HashMap::new()) {
        Err(AnalysisError::Cas(e)) => assert!(too_large(&e), "{e}"),
        other => panic!("expected TooLarge, got {other:?}"),
    }
    finishes_cleanly(CHAIN_WITH_SINE_OUTPUT, Duration::from_secs(60));
}

/// Found by the long run (model 273 of seed 1): a 6-mass chain behind a first-order
/// actuator, output x2 + 0.99 x4. `analyze` never returned (> 300 s): nalgebra's
/// `complex_eigenvalues` (a Schur decomposition without an iteration limit) looped on its
/// zero-dynamics matrix. Now `Schur::try_new` with a limit (NaN eigenvalues if it fails).
const ACTUATED_CHAIN: &str = "
model ActuatedChain {
    parameters { tau = 0.49, ka = 6.82, m1 = 1.49, m2 = 2.30, k2 = 6.94, m3 = 2.56, k3 = 7.38, m4 = 1.50, k4 = 6.19, m5 = 1.15, k5 = 4.75, m6 = 2.71, k6 = 5.03, c13 = 0.99 }
    coordinates { x1, x2, x3, x4, x5, x6 }
    states { w }
    inputs { u1 }
    kinetic_energy = m1 / 2 * der(x1)^2 + m2 / 2 * der(x2)^2 + m3 / 2 * der(x3)^2 + m4 / 2 * der(x4)^2 + m5 / 2 * der(x5)^2 + m6 / 2 * der(x6)^2;
    potential_energy = ka / 2 * (x1 - w)^2 + k2 / 2 * (x2 - x1)^2 + k3 / 2 * (x3 - x2)^2 + k4 / 2 * (x4 - x3)^2 + k5 / 2 * (x5 - x4)^2 + k6 / 2 * (x6 - x5)^2;
    dynamics { der(w) = (u1 - w) / tau }
    outputs { z1 = x2 + c13 * x4 }
}
";

#[test]
fn actuated_chain_zero_dynamics_eigenvalues_terminate() {
    let model = servo_model::compile_source(ACTUATED_CHAIN, &HashMap::new())
        .unwrap()
        .remove(0);
    let start = Instant::now();
    let a = servo_model::analyze(&model, &HashMap::new()).expect("the analysis");
    assert!(
        start.elapsed() < Duration::from_secs(30),
        "{:?}",
        start.elapsed()
    );
    assert!(a.internal_dynamics_dim > 0);
}

/// Saved by the watchdog of `random_models --models 5000 --seed N --work-limit 2000000`
/// (model 167 of seed 3, 566 of seed 4, 540 of seed 5) as runs past 120 s. They were false
/// alarms: the watchdog computed `now_ms - start_ms` in `u64`, with `start_ms` stored one
/// millisecond ahead, so a check in the millisecond a model started wrapped to about
/// 1.8·10¹⁹ ms (one check in a few hundred models). Each finishes in at most 2 s in release
/// with the harness's run seed (`random_models --file F --seed 3000176 / 4000566 / 5000555
/// --work-limit 2000000`); kept as finish-time checks of every compiler stage.
#[test]
fn models_saved_by_the_watchdog_finish() {
    for src in [
        include_str!("random_model_regressions/four_inclines.servo"),
        include_str!("random_model_regressions/three_masses_two_inputs.servo"),
        include_str!("random_model_regressions/six_masses_sine_output.servo"),
    ] {
        finishes_cleanly(src, Duration::from_secs(60));
    }
}
