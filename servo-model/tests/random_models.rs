//! CI smoke test of the random valid-model generator (issue 9): a few hundred random models
//! (chains of 1..8 masses, springs, dampers, angles, cart pendulums, inclines, redundant
//! coordinates with geometric constraints, first-order states, actuated chains; outputs
//! that are coordinates or combinations) through compile → analyse → every formulation
//! (and `available`) → tape → residual/Jacobian evaluation with a finite-difference check
//! → 20 steps of implicit Euler and BDF2 at Δt = 0.01. Every stage must end in `Ok` or a
//! clean `Err`: no panic, no Jacobian mismatch, no invalid generated model, and every
//! model within the bound below.
//!
//! The long run is `cargo run --release -p servo-model --example random_models --
//! --models 10000 --seed 1`. `SERVO_RANDOM_MODELS=N` changes the count here.

#[path = "support/random_models.rs"]
mod random_models;

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use random_models::{CHECK_AVAILABLE, Rng, WORK_LIMIT, generate, install_panic_hook, run};

/// The bound per model in this (debug) build at the smoke test's work budget.
const PER_MODEL: Duration = Duration::from_secs(20);

#[test]
fn random_valid_models_never_panic() {
    let count: usize = std::env::var("SERVO_RANDOM_MODELS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    install_panic_hook();
    // A 400th of the default budget (50 000 units; the largest stage of `models/`, the
    // crane's analysis, needs 51 278): the debug build is tens of times slower, so a
    // swelling model is cut off about as fast as in release, and the generator's small
    // models still fit. `available` (every form again) is left to the long run.
    WORK_LIMIT.store(servo_cas::DEFAULT_WORK_LIMIT / 400, Ordering::Relaxed);
    CHECK_AVAILABLE.store(false, Ordering::Relaxed);
    let mut rng = Rng::new(0x5EED_0009);
    let start = Instant::now();
    let mut failures = Vec::new();
    let mut worst = Duration::ZERO;
    let mut solved = 0;
    for i in 0..count {
        let (family, src) = generate(&mut rng);
        let out = run(&src, i as u64);
        worst = worst.max(out.elapsed);
        solved += out
            .counts
            .iter()
            .filter(|(k, _)| k.starts_with("solve:") && k.ends_with(":ok"))
            .map(|(_, v)| v)
            .sum::<usize>();
        if !out.failures.is_empty() || out.elapsed > PER_MODEL {
            failures.push(format!(
                "model {i} ({family}, {:?}): {:?}\n{src}",
                out.elapsed, out.failures
            ));
        }
    }
    println!(
        "{count} random models in {:?} (slowest {worst:?}), {solved} short solves ok",
        start.elapsed()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(
        solved > count,
        "the generator should produce mostly solvable models"
    );
}
