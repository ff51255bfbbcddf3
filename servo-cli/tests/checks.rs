//! `servo solve`'s own checks (DESIGN.md, exit status 3): the model's constraints on the
//! solution and the forward simulation's tracking of z_d, against `--verify-tol` times the
//! scales docs/cli.md defines ("The checks"); the summary line; the option checks, the
//! message of a failed step and the end of the time grid.
//!
//! Every expected value is derived here from the CSV the solve wrote and from hand formulas
//! (the smoothstep's closed form, the crane's rope constraint and its gradient, the
//! oscillator's equation of motion integrated by RK4), not from the code under test.

mod support;

use support::{rows, scratch, servo_status};

fn col(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

/// The number right after the first `prefix` in `text`.
fn number_after(text: &str, prefix: &str) -> f64 {
    let start = text
        .find(prefix)
        .unwrap_or_else(|| panic!("no `{prefix}` in: {text}"))
        + prefix.len();
    let token: String = text[start..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | 'e' | '-' | '+'))
        .collect();
    token
        .parse()
        .unwrap_or_else(|_| panic!("`{token}` after `{prefix}` is no number: {text}"))
}

/// The line of `stderr` that starts with `start`.
fn line<'a>(stderr: &'a str, start: &str) -> &'a str {
    stderr
        .lines()
        .find(|l| l.starts_with(start))
        .unwrap_or_else(|| panic!("no line starting with `{start}`: {stderr}"))
}

/// smoothstep(z0, z1, t0, tf, s) by the closed form of the polynomial with s vanishing
/// derivatives at both ends: p_s(τ) = τ^(s+1) Σ_{j=0}^{s} C(s+j, j) (1 − τ)^j.
fn smoothstep(z0: f64, z1: f64, t0: f64, tf: f64, s: u32, t: f64) -> f64 {
    let tau = ((t - t0) / (tf - t0)).clamp(0.0, 1.0);
    let mut sum = 0.0;
    let mut binomial = 1.0; // C(s + j, j)
    for j in 0..=s {
        if j > 0 {
            binomial *= f64::from(s + j) / f64::from(j);
        }
        sum += binomial * (1.0 - tau).powi(j as i32);
    }
    z0 + (z1 - z0) * tau.powi(s as i32 + 1) * sum
}

/// The scale of docs/cli.md for a quantity sampled over the run: its range; where it does not
/// move, its magnitude; where it is zero throughout, the largest of the others; else 1.
fn motion_scales(columns: &[Vec<f64>]) -> Vec<f64> {
    let own: Vec<f64> = columns
        .iter()
        .map(|c| {
            let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
            let magnitude = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if hi > lo { hi - lo } else { magnitude }
        })
        .collect();
    let largest = own.iter().copied().fold(0.0, f64::max);
    own.iter()
        .map(|s| match (*s > 0.0, largest > 0.0) {
            (true, _) => *s,
            (false, true) => largest,
            (false, false) => 1.0,
        })
        .collect()
}

/// The crane's rope constraint c = (xL − xc)² + yL² − l² and its natural scale
/// ‖(∂c/∂y_i · L_i)‖ at every row of a solve's CSV, with the gradient by hand:
/// ∂c/∂(xc, l, xL, yL) = (−2(xL − xc), −2l, 2(xL − xc), 2yL).
fn rope(header: &[String], data: &[Vec<f64>]) -> Vec<(f64, f64)> {
    let names = ["xc", "l", "xL", "yL"];
    let idx: Vec<usize> = names.iter().map(|n| col(header, n)).collect();
    let columns: Vec<Vec<f64>> = idx
        .iter()
        .map(|i| data.iter().map(|r| r[*i]).collect())
        .collect();
    let scales = motion_scales(&columns);
    data.iter()
        .map(|r| {
            let (xc, l, xl, yl) = (r[idx[0]], r[idx[1]], r[idx[2]], r[idx[3]]);
            let c = (xl - xc).powi(2) + yl * yl - l * l;
            let gradient = [-2.0 * (xl - xc), -2.0 * l, 2.0 * (xl - xc), 2.0 * yl];
            let scale = gradient
                .iter()
                .zip(&scales)
                .map(|(g, s)| (g * s).powi(2))
                .sum::<f64>()
                .sqrt();
            (c, scale)
        })
        .collect()
}

/// A solve whose checks hold exits 0, and its summary names the constraint residual (which
/// constraint, where) and the Newton residual separately. Mass-on-car is linear: in the
/// original form z − z_d is a row of F and Newton solves the linear step system exactly, so
/// the servo-constraint residual, recomputed here from the CSV (z = x1 + s1 cos α, α = 0),
/// is at the rounding level of z ≈ 2.5.
#[test]
fn a_run_that_holds_its_checks_exits_0_and_names_both_residuals() {
    let (code, out, err) = servo_status(&[
        "solve",
        "models/mass_on_car.servo",
        "--traj",
        "z=smoothstep(0.5,2.5,0,10,4)",
        "--dt",
        "0.01",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let (header, data) = rows(&out);
    assert_eq!(data.len(), 1001);
    let (t, x1, s1, res) = (
        col(&header, "t"),
        col(&header, "x1"),
        col(&header, "s1"),
        col(&header, "residual_norm"),
    );
    let residuals: Vec<f64> = data
        .iter()
        .map(|r| (r[x1] + r[s1] - smoothstep(0.5, 2.5, 0.0, 10.0, 4, r[t])).abs())
        .collect();
    let largest = residuals.iter().copied().fold(0.0, f64::max);
    assert!(largest < 1e-12, "|z − z_d| up to {largest:e}");

    let summary = line(&err, "MassOnCar / original: 1000 steps of implicit-euler");
    assert_eq!(summary.matches("largest constraint residual").count(), 1);
    assert_eq!(summary.matches("largest Newton residual").count(), 1);
    let reported = number_after(summary, "largest constraint residual ");
    assert!(
        (reported - largest).abs() <= 2e-15 + 1e-3 * largest,
        "reported {reported:e}, recomputed {largest:e}: {summary}"
    );
    assert!(
        summary.contains(&format!(
            "largest constraint residual {reported:.3e} (servo-constraint z, at t = "
        )),
        "{summary}"
    );
    let at = number_after(summary, "(servo-constraint z, at t = ");
    let row = data
        .iter()
        .position(|r| (r[t] - at).abs() < 1e-9)
        .expect("the time is a row");
    assert!(residuals[row] >= largest - 2e-15, "{summary}");

    // The Newton residual is the CSV's residual_norm (max |F_i|), a different number.
    let newton = data.iter().map(|r| r[res]).fold(0.0, f64::max);
    let reported = number_after(summary, "largest Newton residual ");
    assert!(
        (reported - newton).abs() <= 1e-3 * newton,
        "{reported:e} vs {newton:e}"
    );
    let at = number_after(
        summary,
        &format!("largest Newton residual {reported:.3e} (at t = "),
    );
    let row = data.iter().position(|r| (r[t] - at).abs() < 1e-9).unwrap();
    assert!(
        (data[row][res] - newton).abs() <= 1e-3 * newton,
        "{summary}"
    );
    assert!(summary.ends_with("Newton iterations per step"), "{summary}");

    // The forward check's tolerance is 1e-2 of the reference's range, 2.5 − 0.5.
    let verification = line(&err, "verification:");
    assert!(
        verification.contains("its tolerance 2.000e-2"),
        "{verification}"
    );
    assert!(!err.contains("error"), "{err}");
}

/// `--verify-tol 1e-300` is below any rounding: the constraint check fails with exit status
/// 3, says which constraint, where, by how much and against what, and the CSV and the plot
/// are still written in full. The crane's substituted form replaces the load's coordinates
/// by the reference, so its servo-constraints hold exactly and the rope is what is off.
#[test]
fn a_tolerance_below_rounding_fails_the_constraint_check_with_exit_3() {
    let dir = scratch("below-rounding");
    let (csv, svg) = (dir.join("run.csv"), dir.join("run.svg"));
    let (code, out, err) = servo_status(&[
        "solve",
        "models/crane.servo",
        "--traj",
        "zx=smoothstep(0,1,0,5,6)",
        "--traj",
        "zy=smoothstep(-1,-1,0,5,6)",
        "--dt",
        "0.01",
        "--formulation",
        "substituted",
        "--method",
        "bdf3",
        "--no-verify",
        "--verify-tol",
        "1e-300",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(3), "{err}");
    assert!(out.is_empty());
    let (header, data) = rows(&std::fs::read_to_string(&csv).unwrap());
    assert_eq!(data.len(), 501, "every row");
    let t = col(&header, "t");
    assert!((data[500][t] - 5.0).abs() < 1e-9);
    assert!(data.iter().flatten().all(|v| v.is_finite()));
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    line(&err, "Crane / substituted: 500 steps of bdf3");

    let failed = line(&err, "error: check failed: ");
    assert!(
        failed.starts_with("error: check failed: geometric constraint 1, "),
        "{failed}"
    );
    let value = number_after(failed, "is off by ");
    let at = number_after(failed, "at t = ");
    let tolerance = number_after(failed, "above its tolerance ");
    let scale = number_after(failed, "(--verify-tol 1e-300 × ");
    let row = data
        .iter()
        .position(|r| (r[t] - at).abs() < 1e-9)
        .expect("the time is a row");
    let (c, natural) = rope(&header, &data)[row];
    assert!(value > 0.0 && value < 1e-12, "{failed}");
    assert!(
        (value - c.abs()).abs() <= 2e-15,
        "{value:e} vs |c| = {:e}",
        c.abs()
    );
    assert!(
        (scale - natural).abs() <= 1e-3 * natural,
        "scale {scale} vs {natural}: {failed}"
    );
    assert!(
        (tolerance / (1e-300 * scale) - 1.0).abs() < 1e-3,
        "{failed}"
    );
    assert_eq!(
        err.lines().last().unwrap(),
        "error: the solve finished, but a check failed (exit status 3); all 501 rows and the plot were written"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A run whose constraint residual is far off at the default tolerance: linear implicit
/// Euler makes one Newton iteration per step, which leaves the crane's rope constraint
/// (quadratic) unsatisfied by O(Δt²). The verdict and the worst row come from the CSV and the
/// documented scales alone; the threshold sits exactly where the scales put it.
#[test]
fn a_constraint_far_off_fails_with_exit_3_at_its_worst_row() {
    let args = |tol: &str| -> Vec<String> {
        [
            "solve",
            "models/crane.servo",
            "--traj",
            "zx=smoothstep(0,1,0,2,6)",
            "--traj",
            "zy=smoothstep(-1,-1,0,2,6)",
            "--dt",
            "0.1",
            "--method",
            "linear-implicit-euler",
            "--no-verify",
            "--verify-tol",
            tol,
        ]
        .map(str::to_owned)
        .to_vec()
    };
    let run = |tol: &str| {
        let a = args(tol);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        servo_status(&a)
    };
    let (code, out, err) = run("1e-2");
    let (header, data) = rows(&out);
    assert_eq!(data.len(), 21, "every row: {err}");
    let (t, xl, yl) = (col(&header, "t"), col(&header, "xL"), col(&header, "yL"));
    // Ratios to the tolerance 1e-2 × scale: the rope (its natural scale), zx (range 1), zy
    // (it does not move: its magnitude 1).
    let mut worst = (0.0f64, String::new(), 0.0f64, 0.0f64);
    for (r, (c, natural)) in data.iter().zip(rope(&header, &data)) {
        let zx = r[xl] - smoothstep(0.0, 1.0, 0.0, 2.0, 6, r[t]);
        let zy = r[yl] + 1.0;
        for (ratio, which, value) in [
            (c.abs() / (1e-2 * natural), "geometric constraint 1", c),
            (zx.abs() / 1e-2, "servo-constraint zx", zx),
            (zy.abs() / 1e-2, "servo-constraint zy", zy),
        ] {
            if ratio > worst.0 {
                worst = (ratio, which.to_owned(), r[t], value.abs());
            }
        }
    }
    let (ratio, which, at, value) = worst;
    assert!(ratio > 1.0, "the run is expected to be off: {ratio}");
    assert_eq!(code, Some(3), "{err}");
    let failed = line(&err, "error: check failed: ");
    assert!(
        failed.starts_with(&format!("error: check failed: {which}, ")),
        "{which}: {failed}"
    );
    assert!(
        (number_after(failed, "at t = ") - at).abs() < 1e-9,
        "{failed}"
    );
    let reported = number_after(failed, "is off by ");
    assert!((reported - value).abs() <= 1e-3 * value, "{failed}");
    assert!(failed.contains("(--verify-tol 1e-2 × "), "{failed}");
    assert!(err.contains("all 21 rows were written"), "{err}");

    // Just above the worst ratio the run passes; just below it fails.
    let (code, _, err) = run(&format!("{:e}", 1e-2 * ratio * 1.01));
    assert_eq!(code, Some(0), "{err}");
    let (code, _, err) = run(&format!("{:e}", 1e-2 * ratio * 0.99));
    assert_eq!(code, Some(3), "{err}");
}

/// The forward check: the oscillator 2ẍ + 8x = F, its substituted form at Δt = 0.5. The
/// computed input is exact at the samples (F = 2 z̈_d + 8 z_d), but the forward simulation
/// joins them by cubics through four samples (docs/cli.md), and so misses z_d at so coarse a
/// step; how far is computed here by RK4 on that interpolant. Past the tolerance (1e-2 of the
/// range 1) the solve exits 3, the CSV complete.
#[test]
fn a_forward_check_that_misses_z_d_exits_3() {
    let run = |extra: &[&str]| {
        let mut args = vec![
            "solve",
            "docs/examples/oscillator.servo",
            "--traj",
            "z=smoothstep(0,1,0,2,2)",
            "--dt",
            "0.5",
            "--formulation",
            "substituted",
        ];
        args.extend(extra);
        servo_status(&args)
    };
    let (code, out, err) = run(&[]);
    let (header, data) = rows(&out);
    assert_eq!(data.len(), 5, "every row: {err}");
    let (t, f) = (col(&header, "t"), col(&header, "F"));
    // The samples are exact: z_d = 10τ³ − 15τ⁴ + 6τ⁵, τ = t/2, z̈_d = (60τ − 180τ² + 120τ³)/4.
    for r in &data {
        let tau = r[t] / 2.0;
        let z = 10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5);
        assert!((z - smoothstep(0.0, 1.0, 0.0, 2.0, 2, r[t])).abs() < 1e-12);
        let zdd = (60.0 * tau - 180.0 * tau * tau + 120.0 * tau.powi(3)) / 4.0;
        assert!((r[f] - (2.0 * zdd + 8.0 * z)).abs() < 1e-12, "{r:?}");
    }
    // RK4 on x' = v, v' = (F(t) − 8x)/2 from rest, F on [t_i, t_i+1] the Lagrange cubic
    // through samples i − 1 … i + 2 (0 … 3 in the first interval, 1 … 4 in the last).
    let input = |time: f64| -> f64 {
        let i = ((time / 0.5).floor() as usize).min(data.len() - 2);
        let first = i.saturating_sub(1).min(data.len() - 4);
        (first..first + 4)
            .map(|a| {
                let weight: f64 = (first..first + 4)
                    .filter(|&b| b != a)
                    .map(|b| (time - data[b][t]) / (data[a][t] - data[b][t]))
                    .product();
                weight * data[a][f]
            })
            .sum()
    };
    let rhs = |time: f64, s: [f64; 2]| [s[1], (input(time) - 8.0 * s[0]) / 2.0];
    let (mut s, h, per_sample) = ([0.0f64, 0.0], 0.5 / 2000.0, 2000);
    let mut miss = (0.0f64, 0.0f64);
    for i in 0..4 * per_sample {
        let t0 = i as f64 * h;
        let k1 = rhs(t0, s);
        let k2 = rhs(
            t0 + h / 2.0,
            [s[0] + h / 2.0 * k1[0], s[1] + h / 2.0 * k1[1]],
        );
        let k3 = rhs(
            t0 + h / 2.0,
            [s[0] + h / 2.0 * k2[0], s[1] + h / 2.0 * k2[1]],
        );
        let k4 = rhs(t0 + h, [s[0] + h * k3[0], s[1] + h * k3[1]]);
        for j in 0..2 {
            s[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        if (i + 1) % per_sample == 0 {
            let time = (i + 1) as f64 * h;
            let e = (s[0] - smoothstep(0.0, 1.0, 0.0, 2.0, 2, time)).abs();
            if e > miss.0 {
                miss = (e, time);
            }
        }
    }
    let (e, at) = miss;
    assert!(
        e > 1e-2,
        "the interpolant is expected to miss z_d by more than 1e-2: {e}"
    );
    assert_eq!(code, Some(3), "{err}");
    let failed = line(&err, "error: check failed: ");
    assert!(
        failed.starts_with(
            "error: check failed: the forward simulation of the computed input misses z_d by "
        ),
        "{failed}"
    );
    let reported = number_after(failed, "misses z_d by ");
    assert!(
        (reported - e).abs() <= 1e-3 * e,
        "{reported:e} vs RK4 {e:e}"
    );
    assert!(
        (number_after(failed, "at t = ") - at).abs() < 1e-9,
        "{failed}"
    );
    assert!(
        failed.contains("above its tolerance 1.000e-2 (--verify-tol 1e-2 × 1.000e0, the range of z_d over the run)"),
        "{failed}"
    );
    assert!(err.ends_with("all 5 rows were written\n"), "{err}");
    // The oscillator's eigenvalues ±2i do not grow: no word of instability.
    assert!(!failed.contains("unstable"), "{failed}");
    // The tolerance decides: just above the miss the solve passes, just below it fails;
    // without the forward check only the constraints (exact here) are checked.
    let (code, _, err) = run(&["--verify-tol", &format!("{:e}", e * 1.01)]);
    assert_eq!(code, Some(0), "{err}");
    let (code, _, err) = run(&["--verify-tol", &format!("{:e}", e * 0.99)]);
    assert_eq!(code, Some(3), "{err}");
    let (code, _, err) = run(&["--no-verify"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("verification:"), "{err}");
}

/// `--newton-tol` and `--verify-tol` must be positive and finite (a NaN tolerance accepted
/// every Newton iterate); the error comes before anything is computed or written.
#[test]
fn bad_tolerances_are_refused_and_write_nothing() {
    let dir = scratch("bad-tolerances");
    let out = dir.join("run.csv");
    std::fs::write(&out, "old\n").unwrap();
    for option in ["--newton-tol", "--verify-tol"] {
        for value in ["nan", "NaN", "-1", "0", "inf", "-inf"] {
            let given = format!("{option}={value}");
            let (code, stdout, err) = servo_status(&[
                "solve",
                "docs/examples/oscillator.servo",
                "--traj",
                "z=smoothstep(0,1,0,2,2)",
                "--dt",
                "0.1",
                &given,
                "--out",
                out.to_str().unwrap(),
            ]);
            assert_eq!(code, Some(1), "{given}: {err}");
            assert!(stdout.is_empty());
            assert!(
                err.starts_with(&format!("error: `{option} "))
                    && err.contains("must be a positive finite number"),
                "{given}: {err}"
            );
        }
    }
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "old\n");
    std::fs::remove_dir_all(&dir).ok();
}

/// A failed step is named once, with its time, and the rows kept are counted in words that
/// fit (one row, or n rows and the times they span). `rank_loss.servo`'s input gain cos(w)
/// vanishes when the reference reaches π/2 at t = 1.
#[test]
fn a_failed_step_is_named_once_and_its_rows_counted() {
    let solve = |dt: &str| {
        servo_status(&[
            "solve",
            "docs/examples/rank_loss.servo",
            "--traj",
            "z=smoothstep(0,pi/2,0,1,1)",
            "--dt",
            dt,
            "--t-end",
            "2",
        ])
    };
    let (code, out, err) = solve("0.25");
    assert_eq!(
        code,
        Some(1),
        "a failed step is an error, not a failed check: {err}"
    );
    assert_eq!(rows(&out).1.len(), 4);
    assert_eq!(
        err.trim_end(),
        "error: the solve failed at step 4 of 8 (t = 1): singular Newton matrix (no pivot in column 1); the 4 rows before it (t = 0 to 0.75) were written"
    );
    let (code, out, err) = solve("1");
    assert_eq!(code, Some(1));
    assert_eq!(rows(&out).1.len(), 1);
    assert_eq!(err.matches("step 1").count(), 1, "{err}");
    assert!(
        err.trim_end()
            .ends_with("; the row before it (t = 0) was written"),
        "{err}"
    );
    assert!(!err.contains("1 rows"), "{err}");
}

/// The run ends at `--t-end` (or the latest tf), or at the last step before it when dt does
/// not divide the interval (a warning says so), never past it: 2 / 0.3 is 6 steps, the
/// last at 1.8 (rounding the count gave 7, ending at 2.1).
#[test]
fn runs_end_at_t_end_or_the_last_step_before_it() {
    let solve = |dt: &str, t_end: Option<&str>| {
        let mut args = vec![
            "solve",
            "docs/examples/oscillator.servo",
            "--traj",
            "z=smoothstep(0,1,0,2,2)",
            "--dt",
            dt,
            "--formulation",
            "substituted",
            "--no-verify",
        ];
        if let Some(t) = t_end {
            args.extend(["--t-end", t]);
        }
        servo_status(&args)
    };
    for (dt, t_end, steps, last, warns) in [
        ("0.3", None, 6, 1.8, true),
        ("0.1", None, 20, 2.0, false),
        ("0.7", None, 2, 1.4, true),
        ("0.1", Some("1.05"), 10, 1.0, true),
        ("0.1", Some("0.3"), 3, 0.3, false),
    ] {
        let (code, out, err) = solve(dt, t_end);
        assert_eq!(code, Some(0), "{dt} {t_end:?}: {err}");
        let (header, data) = rows(&out);
        let t = col(&header, "t");
        assert_eq!(data.len(), steps + 1, "{dt} {t_end:?}");
        let end = data.last().unwrap()[t];
        assert!((end - last).abs() < 1e-9, "{dt} {t_end:?}: ends at {end}");
        let limit: f64 = t_end.map_or(2.0, |s| s.parse().unwrap());
        assert!(end <= limit + 1e-12, "{dt} {t_end:?}: past the end, {end}");
        assert_eq!(
            err.contains("does not divide"),
            warns,
            "{dt} {t_end:?}: {err}"
        );
        assert!(
            err.contains(&format!("{steps} steps of implicit-euler")),
            "{err}"
        );
    }
    let (code, _, err) = solve("3", None);
    assert_eq!(code, Some(1));
    assert!(err.contains("not one step fits"), "{err}");
    let (code, _, err) = solve("0.1", Some("inf"));
    assert_eq!(code, Some(1));
    assert!(err.contains("must be finite"), "{err}");
}

/// Every formulation is held to the model's own constraints, evaluated on the model's
/// variables: the crane's rope and load position in the original form (where they are rows
/// of F), the substituted form (the load's coordinates recovered from the reference) and the
/// extended form (which replaces the rope by its derivatives and hidden constraints), and
/// mass-on-car's output in the projected form (Eqs. 3.16–3.19). The largest residual the
/// summary reports is the largest one recomputed here from the CSV, at rounding level.
#[test]
fn every_formulation_is_held_to_the_model_constraints() {
    let summary_residual = |err: &str| {
        let summary = err
            .lines()
            .find(|l| l.contains("largest constraint residual"))
            .unwrap_or_else(|| panic!("no summary: {err}"));
        number_after(summary, "largest constraint residual ")
    };
    for form in ["original", "substituted", "extended"] {
        let (code, out, err) = servo_status(&[
            "solve",
            "models/crane.servo",
            "--traj",
            "zx=smoothstep(0,1,0,3,6)",
            "--traj",
            "zy=smoothstep(-1,-0.5,0,3,6)",
            "--dt",
            "0.01",
            "--method",
            "bdf3",
            "--formulation",
            form,
        ]);
        assert_eq!(code, Some(0), "{form}: {err}");
        let (header, data) = rows(&out);
        assert_eq!(data.len(), 301, "{form}");
        let (t, xl, yl) = (col(&header, "t"), col(&header, "xL"), col(&header, "yL"));
        let mut largest = 0.0f64;
        for (r, (c, _)) in data.iter().zip(rope(&header, &data)) {
            let zx = r[xl] - smoothstep(0.0, 1.0, 0.0, 3.0, 6, r[t]);
            let zy = r[yl] - smoothstep(-1.0, -0.5, 0.0, 3.0, 6, r[t]);
            largest = largest.max(c.abs()).max(zx.abs()).max(zy.abs());
        }
        let reported = summary_residual(&err);
        assert!(largest < 1e-10, "{form}: {largest:e}");
        assert!(
            (reported - largest).abs() <= 1e-3 * largest + 4e-15,
            "{form}: reported {reported:e}, recomputed {largest:e}"
        );
    }
    let (code, out, err) = servo_status(&[
        "solve",
        "models/mass_on_car.servo",
        "--traj",
        "z=smoothstep(0.5,2.5,0,10,4)",
        "--dt",
        "0.01",
        "--method",
        "bdf3",
        "--formulation",
        "projected",
    ]);
    assert_eq!(code, Some(0), "{err}");
    let (header, data) = rows(&out);
    let (t, x1, s1) = (col(&header, "t"), col(&header, "x1"), col(&header, "s1"));
    let largest = data
        .iter()
        .map(|r| (r[x1] + r[s1] - smoothstep(0.5, 2.5, 0.0, 10.0, 4, r[t])).abs())
        .fold(0.0, f64::max);
    let reported = summary_residual(&err);
    assert!(largest < 1e-10, "{largest:e}");
    assert!(
        (reported - largest).abs() <= 1e-3 * largest + 4e-15,
        "reported {reported:e}, recomputed {largest:e}"
    );
}

/// A forward check that fails on a model unstable without feedback says so, with the growth
/// rate of its linearization where the check first failed, also when the simulation runs off
/// to infinity and stops. Both models hold a point mass m
/// on a rod of length l above its pivot: a short move (BDF3, so the input is accurate) to
/// rest at the angle a₀, where the small deviation it left grows until the check fails; held
/// there, the rate is derived by hand:
/// - driven by a torque T at the joint, angle coordinates: m l² ä = m g l sin a + T with T
///   fixed, so s² = g cos a₀ / l;
/// - driven by a horizontal force F on the mass, Cartesian coordinates with the rod as a
///   constraint (index 3, so the constraint's infinite eigenvalues must not count):
///   m l² ä = m g l sin a + F l cos a, F = −m g tan a₀, so s² = (g cos a₀ − F sin a₀ / m) / l
///   = g / (l cos a₀).
#[test]
fn an_unstable_model_fails_the_forward_check_with_its_growth_rate() {
    let dir = scratch("unstable");
    // The model `text` solved for `traj` with implicit Euler or `method`, Δt = 0.01 up to
    // `t_end`; it must fail a check: that line of stderr.
    let fails = |name: &str, text: &str, traj: &str, method: &str, t_end: &str| -> String {
        let path = dir.join(format!("{name}.servo"));
        std::fs::write(&path, text).unwrap();
        let out = dir.join(format!("{name}.csv"));
        let (code, _, err) = servo_status(&[
            "solve",
            path.to_str().unwrap(),
            "--traj",
            traj,
            "--method",
            method,
            "--t-end",
            t_end,
            "--dt",
            "0.01",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, Some(3), "{name}: {err}");
        line(&err, "error: check failed: ").to_owned()
    };
    let rate_in = |failed: &str| {
        number_after(
            failed,
            "the model is unstable (an eigenvalue with real part ",
        )
    };
    let (g, l, x0): (f64, f64, f64) = (9.81, 1.0, 0.3);
    let a0 = (x0 / l).asin();
    let models = [
        (
            "joint",
            "model Joint {\n  parameters { m = 1, l = 1, g = 9.81 }\n  coordinates { a }\n  \
             inputs { T }\n  kinetic_energy = m/2*l^2*der(a)^2;\n  \
             potential_energy = m*g*l*cos(a);\n  generalized_forces { a = T }\n  \
             outputs { z = a }\n}\n",
            a0,
            (g * a0.cos() / l).sqrt(),
        ),
        (
            "rod",
            "model Rod {\n  parameters { m = 1, l = 1, g = 9.81 }\n  coordinates { x, y }\n  \
             inputs { F }\n  kinetic_energy = m/2*(der(x)^2 + der(y)^2);\n  \
             potential_energy = m*g*y;\n  generalized_forces { x = F }\n  \
             constraints { x^2 + y^2 - l^2 }\n  outputs { z = x }\n}\n",
            x0,
            (g / (l * a0.cos())).sqrt(),
        ),
    ];
    for (name, text, z0, rate) in models {
        let traj = format!("z=smoothstep({},{z0},0,1,3)", z0 - 0.1);
        let failed = fails(name, text, &traj, "bdf3", "10");
        // It first fails after the move, at rest (the rate is the held one's).
        assert!(
            number_after(&failed, "first above its tolerance at t = ") > 1.5,
            "{failed}"
        );
        let reported = rate_in(&failed);
        assert!(
            (reported - rate).abs() <= 2e-3 * rate,
            "{name}: {reported} vs {rate} by hand: {failed}"
        );
        assert!(
            failed.contains(&format!("grows like e^({reported:.3} t)")),
            "{failed}"
        );
    }
    // A mass on a spring of negative stiffness, m ẍ = k x + F: s = √(k/m) = 50 1/s at any
    // state. The forward simulation runs off to infinity and stops; the message says why.
    let failed = fails(
        "negative_spring",
        "model NegativeSpring {\n  parameters { m = 1, k = 2500 }\n  coordinates { x }\n  \
         inputs { F }\n  kinetic_energy = m/2*der(x)^2;\n  potential_energy = -k/2*x^2;\n  \
         generalized_forces { x = F }\n  outputs { z = x }\n}\n",
        "z=smoothstep(0,1,0,1,3)",
        "implicit-euler",
        "30",
    );
    assert!(
        failed.starts_with(
            "error: check failed: the forward simulation of the computed input stopped: "
        ),
        "{failed}"
    );
    let first = number_after(&failed, "linearized at t = ");
    assert!(first > 0.0 && first < 14.0, "{failed}");
    let reported = rate_in(&failed);
    assert!(
        (reported - 50.0).abs() <= 1e-3,
        "{reported} vs 50: {failed}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// An undamped three-mass chain driven at the last mass, output the first: flat, the input
/// F = 3z + 61/8 z'' + 2 z'''' + z⁽⁶⁾/8 (by hand; for this z_d F(0.5) = −89.16969198 and
/// F(1) = 3/2), and F has index 7 in the original form, so implicit Euler at Δt = 10⁻³
/// carries the states' rounding errors into F amplified by about Δt⁻⁶ = 10¹⁸: F scatters
/// by hundreds of newtons from step to step. The plant is a sixth-order low-pass, so the
/// forward check passes (the seed's Fig. 6 shows such noise for the mass-on-car); the solve
/// must say that the input is noise. The extended form (index 1) gives the exact input, with
/// no such warning.
#[test]
fn an_input_dominated_by_rounding_noise_is_reported() {
    let dir = scratch("noise");
    let path = dir.join("chain3.servo");
    std::fs::write(
        &path,
        "model Chain3Flat {
            parameters { m1 = 1, m2 = 2, m3 = 0.5, k1 = 3, k2 = 2, k3 = 4 }
            coordinates { x1, x2, x3 }
            inputs { F }
            mass_matrix { [m1, 0, 0], [0, m2, 0], [0, 0, m3] }
            forces {
                -k1*x1 + k2*(x2 - x1),
                -k2*(x2 - x1) + k3*(x3 - x2),
                -k3*(x3 - x2)
            }
            input_matrix { [0], [0], [1] }
            outputs { z = x1 }
        }",
    )
    .unwrap();
    let solve = |form: &str| {
        servo_status(&[
            "solve",
            path.to_str().unwrap(),
            "--traj",
            "z=smoothstep(0,1,0,2,6)",
            "--dt",
            "0.001",
            "--t-end",
            "1.5",
            "--formulation",
            form,
            "--no-verify",
        ])
    };
    let at = |out: &str, t: f64| {
        let (header, data) = rows(out);
        let f = col(&header, "F");
        data.iter()
            .find(|r| (r[0] - t).abs() < 1e-9)
            .map(|r| r[f])
            .unwrap()
    };
    let (code, out, err) = solve("original");
    assert_eq!(code, Some(0), "{err}");
    let warning = line(
        &err,
        "warning: the input `F` is dominated by rounding noise",
    );
    assert!(warning.contains("index 7"), "{warning}");
    let scatter = number_after(warning, "its step-to-step scatter is about ");
    assert!(scatter > 20.0, "{warning}");
    assert!(
        (at(&out, 0.5) + 89.16969198).abs() > 1.0,
        "the noisy input is off"
    );
    let (code, out, err) = solve("extended");
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("rounding noise"), "{err}");
    assert!(
        (at(&out, 0.5) + 89.16969198).abs() < 1e-6,
        "{}",
        at(&out, 0.5)
    );
    assert!((at(&out, 1.0) - 1.5).abs() < 1e-6, "{}", at(&out, 1.0));
    std::fs::remove_dir_all(&dir).ok();
}
