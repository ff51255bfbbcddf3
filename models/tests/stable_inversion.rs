//! Stable inversion through the Rust API on generated code, against the exact non-causal
//! inverse of the mass-on-car with a lever output (models/mass_on_car_lever.servo, zeros 5
//! and −1), derived by hand in `servo_seed::references::lever` (partial fractions of its
//! transfer function: the stable zero's part causal, the unstable zero's anti-causal).

use models::MassOnCarLever;
use servo_runtime::{
    Dae, InversionError, NewtonOptions, Smoothstep, Window, reference_signals, stable_inversion,
};

const T: f64 = 2.0;

/// The exact bounded input at t for z_d = smoothstep(0, 1, 0, T, 4).
fn exact(t: f64) -> f64 {
    servo_seed::references::lever::input(0.0, 1.0, 0.0, T, t)
}

/// The stable inversion at `dt` on [−pre, T + post]: (times, F).
fn solve(dt: f64, pre: f64, post: f64) -> (Vec<f64>, Vec<f64>) {
    let mut dae = MassOnCarLever::default().extended().expect("defaults");
    let traj = [Smoothstep::new(0.0, 1.0, 0.0, T, 4).unwrap()];
    let orders = dae.reference_orders().to_vec();
    let (before, after) = ((pre / dt).round() as usize, (post / dt).round() as usize);
    let window = Window {
        t_start: -(before as f64) * dt,
        dt,
        steps: before + (T / dt).round() as usize + after,
    };
    let solution = stable_inversion(
        &mut dae,
        &window,
        |t, k| reference_signals(&traj, &orders, t, k),
        NewtonOptions::default(),
    )
    .unwrap();
    assert_eq!((solution.stable, solution.unstable), (1, 1));
    let f = (0..dae.dimension())
        .find(|&i| dae.unknown_name(i) == "F")
        .unwrap();
    let times: Vec<f64> = (0..=window.steps).map(|i| window.time(i)).collect();
    let inputs = (0..=window.steps).map(|i| solution.state(i)[f]).collect();
    (times, inputs)
}

fn max_error(times: &[f64], inputs: &[f64]) -> f64 {
    times
        .iter()
        .zip(inputs)
        .step_by(5)
        .map(|(t, u)| (u - exact(*t)).abs())
        .fold(0.0, f64::max)
}

/// The default window of the CLI: tails e^(−σT) = 1e-6, T = ln(1e6)/5 before and ln(1e6)/1
/// after.
fn default_window() -> (f64, f64) {
    let tail = 1e6f64.ln();
    (tail / 5.0, tail)
}

#[test]
fn it_matches_the_exact_non_causal_inverse_at_first_order() {
    let (pre, post) = default_window();
    let errors: Vec<f64> = [0.01, 0.005, 0.0025]
        .iter()
        .map(|dt| {
            let (t, u) = solve(*dt, pre, post);
            max_error(&t, &u)
        })
        .collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (order - 1.0).abs() < 0.1,
            "errors {errors:?}: order {order}"
        );
    }
    // The input's peak is about 3.
    assert!(errors[2] < 0.02, "errors {errors:?}");
}

/// The pre-actuation is real: the bounded input moves before the reference does.
#[test]
fn the_input_starts_before_the_motion_and_settles_after_it() {
    let (pre, post) = default_window();
    let (t, u) = solve(0.0025, pre, post);
    let before = t.iter().zip(&u).find(|(t, _)| **t >= -0.5).unwrap();
    assert!(before.1.abs() > 0.05, "F({}) = {}", before.0, before.1);
    assert!(
        (before.1 - exact(*before.0)).abs() < 0.05 * before.1.abs(),
        "F({}) = {} against {}",
        before.0,
        before.1,
        exact(*before.0)
    );
    let last = *u.last().unwrap();
    assert!(last.abs() < 1e-5, "F at the window's end: {last}");
}

/// The window's length decides how far from rest the solution starts, not its accuracy:
/// with the reference at rest outside [0, T], the bounded solution has no stable part before
/// 0 and no unstable part after T, so the boundary conditions hold exactly on any window
/// around the motion and a short window gives the same solution where they overlap. What it
/// cuts off is the tail before its start: the default window leaves an input below 1e-6 of
/// its peak there (the exact input), a 1 s window one of e^(−5) ≈ 7e-3 of what it is at t0.
#[test]
fn the_window_length_bounds_the_neglected_tail() {
    let (pre, post) = default_window();
    let peak = (0..=400)
        .map(|i| exact(-1.0 + i as f64 * 0.01).abs())
        .fold(0.0, f64::max);
    assert!(
        exact(-pre).abs() < 1e-6 * peak,
        "{} against {peak}",
        exact(-pre)
    );
    let dt = 0.005;
    let (t_long, u_long) = solve(dt, pre, post);
    let (t_short, u_short) = solve(dt, 1.0, 1.0);
    let offset = t_long
        .iter()
        .position(|t| (t - t_short[0]).abs() < 1e-9)
        .unwrap();
    let overlap = u_short.len() - (1.0 / dt) as usize;
    for i in 0..overlap {
        assert!(
            (u_short[i] - u_long[offset + i]).abs() < 1e-9 * peak,
            "t = {}: {} against {}",
            t_short[i],
            u_short[i],
            u_long[offset + i]
        );
    }
    assert!(u_short[0].abs() > 1e-3 * peak, "F(−1) = {}", u_short[0]);
    assert!(u_long[0].abs() < 1e-6 * peak, "F(−pre) = {}", u_long[0]);
}

#[test]
fn a_form_without_hidden_constraints_is_refused() {
    let mut dae = MassOnCarLever::default().original();
    let traj = [Smoothstep::new(0.0, 1.0, 0.0, T, 4).unwrap()];
    let orders = dae.reference_orders().to_vec();
    let window = Window {
        t_start: -1.0,
        dt: 0.01,
        steps: 300,
    };
    let r = stable_inversion(
        &mut dae,
        &window,
        |t, k| reference_signals(&traj, &orders, t, k),
        NewtonOptions::default(),
    );
    assert!(matches!(r, Err(InversionError::NotExtended(_))), "{r:?}");
    let mut dae = MassOnCarLever::default().extended().unwrap();
    let r = stable_inversion(
        &mut dae,
        &Window { steps: 0, ..window },
        |t, k| reference_signals(&traj, &orders, t, k),
        NewtonOptions::default(),
    );
    assert!(matches!(r, Err(InversionError::BadWindow)), "{r:?}");
}
