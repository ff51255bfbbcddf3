//! `--traj z=EXPR` end to end: an expression reference solves the mass-on-car with the
//! first-order accuracy of implicit Euler against the seed's exact inverse (Eq. 4.7,
//! F = (m1 + m2) z̈ + (m1 m2 / k) z⁽⁴⁾ at Table 2), with z's derivatives derived here by
//! Leibniz's rule, independently of the CAS; a reference moving at t0 starts the model in
//! motion (or is refused when no consistent state meets it); every bad reference is a clear
//! error that writes nothing.

mod support;

use servo_runtime::{Smoothstep, Trajectory};
use support::{rows, scratch, servo, servo_status};

/// z = 0.2 sin(2πt) σ(t), σ = smoothstep(0, 1, 0, 1, 4): z^(j) = Σ C(j, i) s^(i) σ^(j−i) with
/// s^(i) = 0.2 (2π)^i sin(2πt + iπ/2).
fn z_derivative(t: f64, j: usize) -> f64 {
    let sigma = Smoothstep::new(0.0, 1.0, 0.0, 1.0, 4).unwrap();
    let mut d = [0.0; 5];
    sigma.derivatives(t, &mut d);
    let w = 2.0 * std::f64::consts::PI;
    let mut binomial = 1.0;
    let mut sum = 0.0;
    for i in 0..=j {
        let s = 0.2 * w.powi(i as i32) * (w * t + i as f64 * std::f64::consts::FRAC_PI_2).sin();
        sum += binomial * s * d[j - i];
        binomial = binomial * (j - i) as f64 / (i + 1) as f64;
    }
    sum
}

/// max |F − F_exact| over the run at step `dt` (projected form, implicit Euler).
fn input_error(dt: &str) -> f64 {
    let (ok, out, err) = servo(&[
        "solve",
        "models/mass_on_car.servo",
        "--traj",
        "z=0.2*sin(2*pi*t)*smoothstep(0,1,0,1,4)",
        "--t-end",
        "2",
        "--dt",
        dt,
        "--formulation",
        "projected",
        "--no-verify",
    ]);
    assert!(ok, "{err}");
    let (header, data) = rows(&out);
    let f = header.iter().position(|h| h == "F").unwrap();
    data.iter()
        .map(|r| (r[f] - (2.0 * z_derivative(r[0], 2) + z_derivative(r[0], 4) / 5.0)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn an_expression_reference_solves_with_first_order_accuracy() {
    let (coarse, fine) = (input_error("0.01"), input_error("0.005"));
    let order = (coarse / fine).log2();
    assert!(
        (order - 1.0).abs() < 0.15,
        "errors {coarse:e}, {fine:e}: order {order}"
    );
}

/// z = 0.2 sin(2πt + 0.3), moving at t = 0 (every derivative non-zero there): z^(j).
fn moving(t: f64, j: usize) -> f64 {
    let w = 2.0 * std::f64::consts::PI;
    0.2 * w.powi(j as i32) * (w * t + 0.3 + j as f64 * std::f64::consts::FRAC_PI_2).sin()
}

/// The solve of the moving sine by `formulation` and `method` at Δt = 0.004 over one second:
/// the header and rows.
fn moving_solve(formulation: &str, method: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let (ok, out, err) = servo(&[
        "solve",
        "models/mass_on_car.servo",
        "--traj",
        "z=0.2*sin(2*pi*t + 0.3)",
        "--t-end",
        "1",
        "--dt",
        "0.004",
        "--formulation",
        formulation,
        "--method",
        method,
        "--no-verify",
    ]);
    assert!(ok, "{err}");
    assert!(!err.contains("warning"), "{err}");
    rows(&out)
}

/// A reference moving at t0 starts the model in motion: the first row is the exact flat
/// state (s1 = −z̈/5, x1 = z − s1 and their derivatives, F of Eq. 4.7), in every form; the
/// index-1 extended form then stays exact from the first step, and Radau IIA on the
/// projected form stays within 1e-4 of F's amplitude.
#[test]
fn a_reference_moving_at_the_start_starts_in_motion() {
    for (formulation, method, tolerance) in [
        ("extended", "implicit-euler", 1e-9),
        ("projected", "radau5", 5e-3),
        ("substituted", "radau5", 5e-3),
        ("original", "implicit-euler", f64::INFINITY),
    ] {
        let (header, data) = moving_solve(formulation, method);
        let at = |name: &str| header.iter().position(|h| h == name).unwrap();
        let first = &data[0];
        let s1 = -moving(0.0, 2) / 5.0;
        let s1_dot = -moving(0.0, 3) / 5.0;
        for (name, exact) in [
            ("x1", moving(0.0, 0) - s1),
            ("s1", s1),
            ("der(x1)", moving(0.0, 1) - s1_dot),
            ("der(s1)", s1_dot),
            ("F", 2.0 * moving(0.0, 2) + moving(0.0, 4) / 5.0),
        ] {
            let got = first[at(name)];
            assert!(
                (got - exact).abs() <= 1e-9 * (1.0 + exact.abs()),
                "{formulation}: {name} = {got} at t = 0, exactly {exact}"
            );
        }
        let worst = data
            .iter()
            .map(|r| (r[at("F")] - (2.0 * moving(r[0], 2) + moving(r[0], 4) / 5.0)).abs())
            .fold(0.0, f64::max);
        assert!(
            worst <= tolerance,
            "{formulation}/{method}: error {worst:e}"
        );
    }
}

/// An output that cannot move where the reference starts (z = q², at q = 0 with ż_d = 1):
/// refused with the reason, nothing written.
#[test]
fn a_reference_no_consistent_state_meets_is_refused() {
    let dir = scratch("unreachable_start");
    let model = dir.join("square.servo");
    std::fs::write(
        &model,
        "model Square {\n coordinates { q }\n inputs { u }\n mass_matrix { [1] }\n forces { 0 }\n input_matrix { [1] }\n outputs { z = q * q }\n}\n",
    )
    .unwrap();
    let out = dir.join("run.csv");
    let (status, _, err) = servo_status(&[
        "solve",
        model.to_str().unwrap(),
        "--traj",
        "z=t",
        "--t-end",
        "1",
        "--dt",
        "0.01",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(status, Some(1), "{err}");
    assert!(
        err.contains("is moving at t = 0") && err.contains("no consistent start meets it"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn bad_references_are_errors_that_write_nothing() {
    let dir = scratch("bad_references");
    let out = dir.join("run.csv");
    let out_arg = out.to_str().unwrap();
    for (traj, t_end, expected) in [
        ("z=sin(2*pi*x)", Some("2"), "unknown name `x`"),
        ("z=sin(2*pi*t", Some("2"), "is never closed"),
        ("z=1/t", Some("2"), "its value is not finite at t = 0"),
        ("z=ln(t - 1)", Some("2"), "not finite"),
        // Smooth, but its derivative as computed, 2/t^3·exp(-1/t^2), is 0/0 at t = 0: not
        // finite, not "moving".
        (
            "z=exp(-1/t^2)",
            Some("2"),
            "`--traj z=exp(-1/t^2)`: its derivative of order 1 is not finite at t = 0",
        ),
        ("z=0.2*sin(t)", None, "give `--t-end T`"),
        ("z=step(0,1)", Some("2"), "unknown function `step`"),
        ("z=smoothstep(0,1,t,2,4)", Some("2"), "constants"),
    ] {
        let mut args = vec![
            "solve",
            "models/mass_on_car.servo",
            "--traj",
            traj,
            "--dt",
            "0.01",
        ];
        if let Some(t) = t_end {
            args.extend(["--t-end", t]);
        }
        args.extend(["--out", out_arg]);
        let (status, _, err) = servo_status(&args);
        assert_eq!(status, Some(1), "{traj}: {err}");
        assert!(err.contains(expected), "{traj}: {err}");
        assert!(!out.exists(), "{traj}: nothing is written");
    }
}
