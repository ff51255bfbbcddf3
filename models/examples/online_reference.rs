//! A real-time loop driven by a reference that arrives sample by sample: each control period a
//! new sample of the desired position comes in (here from a function standing in for a
//! planner), the state-variable filter turns it into z_d, ż_d and z̈_d, and the projected
//! mass-on-car on `FixedEuler` returns the feedforward force for that period. The filter and
//! the step allocate nothing (`models/tests/no_allocation.rs`).
//!
//! `cargo run --release -p models --example online_reference`
//!
//! Prints the force every 0.5 s, and at the end the largest |z − z_filtered| (the
//! servo-constraint, to Newton's tolerance) and the median time of one period (sample, filter
//! and step) over the run.

use std::time::Instant;

use models::{MassOnCar, MassOnCarProjected};
use servo_runtime::{FixedEuler, Method, NewtonOptions, StateVariableFilter};

/// The planner's target position at t: 0.5 → 1.5 m in 4 s along 3τ² − 2τ³ (only its first
/// derivative is continuous: the filter supplies the smoothness the inverse model needs), then
/// a hold.
fn planner(t: f64) -> f64 {
    let tau = (t / 4.0).clamp(0.0, 1.0);
    0.5 + tau * tau * (3.0 - 2.0 * tau)
}

fn main() -> Result<(), String> {
    let dt = 0.01;
    // The projected form reads z_d, ż_d, z̈_d; the mass-on-car's relative degree is 4, so
    // the filter gives derivatives up to 4 (its input is then continuous).
    let mut filter =
        StateVariableFilter::new(4, 5.0 * dt, dt, 0.0, planner(0.0)).map_err(|e| e.to_string())?;
    let mut euler = FixedEuler::<_, { MassOnCarProjected::N }, { MassOnCarProjected::KNOWN }>::new(
        MassOnCar::default().projected(),
        Method::ImplicitEuler,
        NewtonOptions::default(),
        0.0,
        // At rest at the first sample: x1 = z_d(0), s1 = 0 (the static equilibrium).
        [planner(0.0), 0.0, 0.0, 0.0, 0.0],
    )
    .map_err(|e| e.to_string())?;
    let mut zd = [0.0; 5];
    let mut worst: f64 = 0.0;
    let mut periods = Vec::with_capacity(800);
    for i in 1..=800 {
        let t = i as f64 * dt;
        let start = Instant::now();
        filter.push(planner(t)).map_err(|e| e.to_string())?;
        filter.derivatives(&mut zd);
        euler
            .step(dt, &[zd[0], zd[1], zd[2]])
            .map_err(|e| format!("t = {t}: {e}"))?;
        let force = euler.state()[MassOnCarProjected::F];
        periods.push(start.elapsed().as_nanos() as f64);
        // z = x1 + s1 cos(alpha), alpha = 0 at the defaults.
        let w = euler.state();
        worst = worst.max((w[MassOnCarProjected::x1] + w[MassOnCarProjected::s1] - zd[0]).abs());
        if i % 50 == 0 {
            println!("t = {t:4.2} s  z_d = {:.6}  F = {force:+.6} N", zd[0]);
        }
    }
    periods.sort_by(f64::total_cmp);
    println!("largest |z - z_d| over the run: {worst:.3e}");
    println!(
        "one period (sample, filter, step): median {:.0} ns over {} periods",
        periods[periods.len() / 2],
        periods.len()
    );
    Ok(())
}
