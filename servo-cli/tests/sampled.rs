//! `--traj z=@file.csv[:column]` end to end: a sampled smoothstep through the state-variable
//! filter solves the mass-on-car, and the input matches the exact inverse of the *filtered*
//! signal, F = (m1 + m2) z̈_f + (m1 m2 / k) z_f⁽⁴⁾ (seed Eq. 4.7 at Table 2), with z_f's
//! derivatives derived here independently of the filter's discretization: by the filter's
//! impulse response h(s) = s^r e^(−s/τ) / (τ^(r+1) r!) convolved with the samples joined
//! linearly, z_f^(j)(t) = z₀ + ∫_{t0}^{t} h^(j)(t − σ) (u(σ) − z₀) dσ (j ≤ r: h and its first
//! r − 1 derivatives vanish at 0), by composite Simpson quadrature. Every bad sample file is
//! a clear error with nothing written.

mod support;

use support::{rows, scratch, servo, servo_status};

/// The samples: z = smoothstep(0, 1, 0.2, 2.2, 4), at 0.01 from 0 to 3.
const INTERVAL: f64 = 0.01;
const SAMPLES: usize = 301;

fn smoothstep(t: f64) -> f64 {
    let x = ((t - 0.2) / 2.0).clamp(0.0, 1.0);
    x.powi(5) * (126.0 - 420.0 * x + 540.0 * x * x - 315.0 * x.powi(3) + 70.0 * x.powi(4))
}

fn samples() -> Vec<(f64, f64)> {
    (0..SAMPLES)
        .map(|i| {
            let t = i as f64 * INTERVAL;
            (t, smoothstep(t))
        })
        .collect()
}

/// The samples joined linearly.
fn hold(samples: &[(f64, f64)], t: f64) -> f64 {
    let i = ((t / INTERVAL).floor() as usize).min(samples.len() - 2);
    let (t0, u0) = samples[i];
    let (_, u1) = samples[i + 1];
    u0 + (u1 - u0) * (t - t0) / INTERVAL
}

/// h^(j)(s) for the (r + 1)-fold lag with time constant τ, by Leibniz's rule on s^r e^(−s/τ).
fn impulse_derivative(r: usize, tau: f64, j: usize, s: f64) -> f64 {
    let factorial = |n: usize| (1..=n).map(|k| k as f64).product::<f64>();
    let mut sum = 0.0;
    for i in 0..=j.min(r) {
        let binomial = factorial(j) / (factorial(i) * factorial(j - i));
        let power = factorial(r) / factorial(r - i) * s.powi((r - i) as i32);
        let exponential = (-1.0 / tau).powi((j - i) as i32) * (-s / tau).exp();
        sum += binomial * power * exponential;
    }
    sum / (tau.powi(r as i32 + 1) * factorial(r))
}

/// z_f^(j)(t) by the convolution, Simpson with 256 panels per sample interval (the hold is
/// linear on each, the kernel smooth).
fn filtered(samples: &[(f64, f64)], r: usize, tau: f64, j: usize, t: f64) -> f64 {
    let z0 = samples[0].1;
    let panels = 256 * ((t / INTERVAL).ceil() as usize).max(1);
    let h = t / panels as f64;
    let f = |sigma: f64| impulse_derivative(r, tau, j, t - sigma) * (hold(samples, sigma) - z0);
    let mut sum = f(0.0) + f(t);
    for k in 1..panels {
        sum += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    let integral = sum * h / 3.0;
    if j == 0 { z0 + integral } else { integral }
}

fn write_samples(dir: &std::path::Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_owned()
}

fn samples_csv(column: &str) -> String {
    let mut text = format!("t,{column}\n");
    for (t, z) in samples() {
        text.push_str(&format!("{t:?},{z:?}\n"));
    }
    text
}

/// The extended (index-1) form gives the exact inverse of what it is fed, so its input is
/// the exact inverse of the filter's output: against the convolution, at every row.
#[test]
fn a_sampled_smoothstep_gives_the_exact_inverse_of_the_filtered_signal() {
    let dir = scratch("sampled_smoothstep");
    let file = write_samples(&dir, "path.csv", &samples_csv("z"));
    // Default τ: 5 sample intervals; r = 4 (the mass-on-car's relative degree).
    let (r, tau) = (4, 5.0 * INTERVAL);
    let traj = format!("z=@{file}");
    let (ok, out, err) = servo(&[
        "solve",
        "models/mass_on_car.servo",
        "--traj",
        &traj,
        "--dt",
        "0.01",
        "--formulation",
        "extended",
    ]);
    assert!(ok, "{err}");
    let (header, data) = rows(&out);
    assert_eq!(data.len(), SAMPLES, "the run spans the samples");
    assert_eq!(data.last().unwrap()[0], 3.0);
    let f = header.iter().position(|h| h == "F").unwrap();
    let samples = samples();
    let mut worst = 0.0f64;
    let mut peak = 0.0f64;
    for row in data.iter().step_by(10) {
        let t = row[0];
        let exact = 2.0 * filtered(&samples, r, tau, 2, t) + filtered(&samples, r, tau, 4, t) / 5.0;
        worst = worst.max((row[f] - exact).abs());
        peak = peak.max(exact.abs());
    }
    assert!(peak > 1.0, "the input moves: {peak}");
    assert!(worst < 1e-8 * peak, "error {worst:e} against {peak:e}");
}

/// A column chosen by name, `--filter-tau` (a slower filter lags more), and the start at the
/// first sample's time.
#[test]
fn a_named_column_and_the_filter_time_constant() {
    let dir = scratch("sampled_column");
    let mut text = String::from("t,other,path\n");
    for (t, z) in samples() {
        text.push_str(&format!("{:?},0,{z:?}\n", t + 1.0));
    }
    let file = write_samples(&dir, "two.csv", &text);
    let traj = format!("z=@{file}:path");
    let solve = |tau: &str| {
        let (ok, out, err) = servo(&[
            "solve",
            "models/mass_on_car.servo",
            "--traj",
            &traj,
            "--dt",
            "0.01",
            "--formulation",
            "extended",
            "--filter-tau",
            tau,
            "--no-verify",
        ]);
        assert!(ok, "{err}");
        rows(&out).1
    };
    let (fast, slow) = (solve("0.05"), solve("0.2"));
    assert_eq!(fast[0][0], 1.0, "the run starts at the first sample");
    // Half-way through the motion (t = 1 + 1.2) the slower filter's output lags behind.
    let at = |rows: &[Vec<f64>], t: f64| {
        let r = rows.iter().find(|r| (r[0] - t).abs() < 1e-9).unwrap();
        r[1] + r[2] // z = x1 + s1
    };
    let (zf, zs) = (at(&fast, 2.2), at(&slow, 2.2));
    // The filter is time-invariant: the unshifted samples at t − 1.
    let samples = samples();
    let exact_fast = filtered(&samples, 4, 0.05, 0, 1.2);
    let exact_slow = filtered(&samples, 4, 0.2, 0, 1.2);
    assert!((zf - exact_fast).abs() < 1e-9, "{zf} against {exact_fast}");
    assert!((zs - exact_slow).abs() < 1e-9, "{zs} against {exact_slow}");
    assert!(zs < zf - 0.1, "the slower filter lags: {zs} against {zf}");
}

#[test]
fn bad_sample_files_are_errors_that_write_nothing() {
    let dir = scratch("sampled_bad");
    let out = dir.join("run.csv");
    let out_arg = out.to_str().unwrap().to_owned();
    let cases: Vec<(String, Vec<&str>, &str)> = vec![
        (
            write_samples(&dir, "decreasing.csv", "t,z\n0,0\n0.02,0\n0.01,0\n"),
            vec![],
            "the times must increase, but sample 3 is at t = 0.01 after t = 0.02",
        ),
        (
            write_samples(&dir, "gap.csv", "t,z\n0,0\n0.01,\n0.02,0\n"),
            vec![],
            "is not a number",
        ),
        (
            write_samples(&dir, "uneven.csv", "t,z\n0,0\n0.01,0\n0.03,0\n0.04,0\n"),
            vec![],
            "must be equally spaced",
        ),
        (
            write_samples(&dir, "nan.csv", "t,z\n0,0\n0.01,nan\n"),
            vec![],
            "sample 2 (t = 0.01, z = NaN) is not finite",
        ),
        (
            write_samples(&dir, "nocolumn.csv", "t,y\n0,0\n0.01,0\n"),
            vec![],
            "has no column `z` (its columns: t, y)",
        ),
        (
            write_samples(&dir, "twice.csv", "t,z,z\n0,0,0\n0.01,0,0\n"),
            vec![],
            "the column `z` appears twice (columns 2 and 3)",
        ),
        (
            write_samples(&dir, "one.csv", "t,z\n0,0\n"),
            vec![],
            "has 1 sample: the filter needs at least two",
        ),
        (
            write_samples(&dir, "short.csv", "t,z\n0,0\n0.01,0\n0.02,0\n"),
            vec!["--t-end", "1"],
            "the samples end at t = 0.02, before the run's end at t = 1",
        ),
        (
            write_samples(&dir, "tau.csv", "t,z\n0,0\n0.01,0\n0.02,0\n"),
            vec!["--filter-tau", "0"],
            "`--filter-tau 0`: the filter's time constant must be a positive finite number",
        ),
        (
            dir.join("missing.csv").to_str().unwrap().to_owned(),
            vec![],
            "cannot read",
        ),
    ];
    for (file, extra, expected) in cases {
        let traj = format!("z=@{file}");
        let mut args = vec![
            "solve",
            "models/mass_on_car.servo",
            "--traj",
            &traj,
            "--dt",
            "0.01",
            "--out",
            &out_arg,
        ];
        args.extend(extra);
        let (status, _, err) = servo_status(&args);
        assert_eq!(status, Some(1), "{file}: {err}");
        assert!(err.contains(expected), "{file}: {err}");
        assert!(err.starts_with("error: `--"), "{file}: {err}");
        assert!(!out.exists(), "{file}: nothing is written");
    }
}
