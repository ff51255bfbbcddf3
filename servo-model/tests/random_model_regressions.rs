//! Models found by the random valid-model generator (tests/random_models.rs,
//! examples/random_models.rs) that hung or panicked, kept as regressions (issue 9).

use std::collections::HashMap;
use std::time::{Duration, Instant};

use servo_cas::CasError;
use servo_model::{AnalysisError, FormulationError, FormulationKind, Model};

/// Found by `random_models --models 100 --seed 1` (its first cart pendulum): a cart with
/// three pendulum links and two inputs. Before the CAS work budget, `analyze` ran for
/// minutes (not finished after 10 min): the Bareiss elimination for the rank of P
/// (`Cas::rank` → `echelon`) zero-tests entries whose expansion has up to 200 000 terms of
/// large rationals and applies the Pythagorean rules to them one rewrite at a time. Now
/// the analysis, and the projected and extended forms, stop with `CasError::TooLarge`;
/// the original and substituted forms (no elimination) are still built.
const THREE_LINK_PENDULUM: &str =
    include_str!("random_model_regressions/three_link_pendulum.servo");

fn too_large(e: &CasError) -> bool {
    matches!(e, CasError::TooLarge { .. })
}

/// The single model of `src`, with a hundredth of the default work budget: the debug build
/// is tens of times slower than release, and the swelling stages stop as they would there.
fn at_a_hundredth_of_the_budget(src: &str) -> Model {
    servo_model::compile_source(src, &HashMap::new())
        .unwrap()
        .remove(0)
        .with_work_limit(servo_cas::DEFAULT_WORK_LIMIT / 100)
}

#[test]
fn three_link_pendulum_stops_at_the_work_budget_instead_of_hanging() {
    // The default budget gives the same outcome in release within a few seconds per stage.
    let model = at_a_hundredth_of_the_budget(THREE_LINK_PENDULUM);
    let start = Instant::now();
    match servo_model::analyze(&model) {
        Err(AnalysisError::Cas(e)) => {
            assert!(too_large(&e), "{e}");
            let msg = e.to_string();
            assert!(msg.contains("too large") && msg.contains("budget"), "{msg}");
        }
        other => panic!("expected TooLarge, got {other:?}"),
    }
    for kind in FormulationKind::ALL {
        match servo_model::formulate(&model, kind) {
            Ok(f) => {
                // What was built is usable: a tape.
                servo_model::Compiled::new(f.clone())
                    .map(|c| servo_model::backend::tape::build(&c))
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
        for kind in FormulationKind::ALL {
            let _ = servo_model::formulate(&model, kind);
        }
        servo_model::analyze(&model).expect("the crane fits the budget");
    }
    // A budget too small for it is a clean error, not a wrong answer.
    model = model.with_work_limit(100);
    match servo_model::analyze(&model) {
        Err(AnalysisError::Cas(e)) => assert!(too_large(&e), "{e}"),
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

/// Saved by the watchdog of the long run (`random_models --models 10000 --seed 1`) as over
/// 120 s: a linear car with three bodies on inclines, angles as parameters inside cos/sin,
/// so P is a 1×1 entry of nested numeric trig constants. A false alarm of the watchdog (see
/// `models_saved_by_the_watchdog_finish`): it reruns in about 2 s in release (the analysis
/// and the projected and extended forms stop at the work budget); kept with a time bound.
const THREE_INCLINES: &str = include_str!("random_model_regressions/three_inclines.servo");

/// Found by the long run (seed 1, before the budget was checked in the relative degree):
/// a 7-mass chain with the output q4 + 0.1 sin(q4). `vector_relative_degree` took 8 time
/// derivatives of sin(q4) through the chain's dynamics without a budget check and ran for
/// over 15 minutes. Now the analysis stops with `TooLarge` (release: about 2.7 s in all).
const CHAIN_WITH_SINE_OUTPUT: &str =
    include_str!("random_model_regressions/chain_with_sine_output.servo");

/// Every stage ends in Ok or a clean error within `bound`, at a hundredth of the budget.
fn finishes_cleanly(src: &str, bound: Duration) {
    let model = at_a_hundredth_of_the_budget(src);
    let start = Instant::now();
    let _ = servo_model::analyze(&model);
    let _ = servo_model::relative_degree(&model);
    for kind in FormulationKind::ALL {
        if let Ok(f) = servo_model::formulate(&model, kind) {
            let _ = servo_model::Compiled::new(f.clone())
                .map(|c| servo_model::backend::tape::build(&c));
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
    let model = at_a_hundredth_of_the_budget(CHAIN_WITH_SINE_OUTPUT);
    match servo_model::relative_degree(&model) {
        Err(AnalysisError::Cas(e)) => assert!(too_large(&e), "{e}"),
        other => panic!("expected TooLarge, got {other:?}"),
    }
    finishes_cleanly(CHAIN_WITH_SINE_OUTPUT, Duration::from_secs(60));
}

/// Found by the long run (model 273 of seed 1): a 6-mass chain behind a first-order
/// actuator, output x2 + 0.99 x4. `analyze` never returned (> 300 s): nalgebra's
/// `complex_eigenvalues` (a Schur decomposition without an iteration limit) looped on its
/// zero-dynamics matrix. Now `Schur::try_new` with a limit (NaN eigenvalues if it fails).
const ACTUATED_CHAIN: &str = include_str!("random_model_regressions/actuated_chain.servo");

#[test]
fn actuated_chain_zero_dynamics_eigenvalues_terminate() {
    let model = servo_model::compile_source(ACTUATED_CHAIN, &HashMap::new())
        .unwrap()
        .remove(0);
    let start = Instant::now();
    let a = servo_model::analyze(&model).expect("the analysis");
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
