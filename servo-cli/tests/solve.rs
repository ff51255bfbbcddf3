//! `servo solve` end to end: DESIGN.md's CSV, the seed's analytic inverse, and failures.

mod support;

use support::{rows, scratch, servo};

/// p_4(τ) derivatives for the analytic F of Eq. 4.7: F = (m1 + m2) z̈ + (m1 m2 / k) z⁽⁴⁾ with
/// z = 0.5 + 2 p(t/10), p(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹ (smoothstep s = 4, by hand).
fn exact_input(t: f64) -> f64 {
    let c = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
    let tau = (t / 10.0).clamp(0.0, 1.0);
    let deriv = |j: usize| -> f64 {
        if !(0.0..1.0).contains(&tau) || tau == 0.0 {
            return 0.0;
        }
        let mut s = 0.0;
        for (i, ci) in c.iter().enumerate().skip(j) {
            let falling: f64 = (0..j).map(|q| (i - q) as f64).product();
            s += ci * falling * tau.powi((i - j) as i32);
        }
        2.0 * s / 10f64.powi(j as i32)
    };
    2.0 * deriv(2) + deriv(4) / 5.0
}

#[test]
fn csv_columns_and_first_order_accuracy() {
    for form in ["original", "projected", "substituted"] {
        let (ok, out, err) = servo(&[
            "solve",
            "models/mass_on_car.servo",
            "--traj",
            "z=smoothstep(0.5,2.5,0,10,4)",
            "--dt",
            "0.01",
            "--formulation",
            form,
        ]);
        assert!(ok, "{form}: {err}");
        let (header, data) = rows(&out);
        assert_eq!(
            header,
            [
                "t",
                "x1",
                "s1",
                "der(x1)",
                "der(s1)",
                "F",
                "newton_iterations",
                "residual_norm"
            ],
            "{form}"
        );
        assert_eq!(data.len(), 1001, "{form}: t0 plus 1000 steps");
        // First row: the static equilibrium at z_d(0) = 0.5.
        assert_eq!(&data[0][..6], &[0.0, 0.5, 0.0, 0.0, 0.0, 0.0], "{form}");
        let e_max = data
            .iter()
            .map(|r| (r[5] - exact_input(r[0])).abs())
            .fold(0.0, f64::max);
        // Implicit Euler at dt = 0.01: e_max of order 1e-3 (the discretization error).
        assert!(e_max < 4e-3, "{form}: e_max {e_max}");
        assert!(
            data.iter().all(|r| r[6] >= 1.0 || r[0] == 0.0),
            "{form}: at least one Newton update per step"
        );
    }
}

#[test]
fn failures_are_clear_and_keep_the_rows() {
    let dir = scratch("failures");
    // The input loses its grip at x = 1 (B = 1 - x): the Newton matrix becomes singular there.
    let model = dir.join("grip.servo");
    std::fs::write(
        &model,
        "model Grip {\n  coordinates { x }\n  inputs { F }\n  kinetic_energy = der(x)^2/2;\n  generalized_forces { x = (1 - x)*F }\n  outputs { z = x }\n}\n",
    )
    .unwrap();
    let csv = dir.join("run.csv");
    let (ok, _, err) = servo(&[
        "solve",
        model.to_str().unwrap(),
        "--traj",
        "z=smoothstep(0,2,0,1,2)",
        "--dt",
        "0.01",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("failed at step"), "{err}");
    let written = std::fs::read_to_string(&csv).unwrap();
    let (_, data) = rows(&written);
    assert!(
        data.len() > 10 && data.len() < 101,
        "rows before the failure: {}",
        data.len()
    );
    assert!(
        data.last().unwrap()[1] < 1.0,
        "the last row is before the singular point"
    );
    // Bad invocations.
    for (args, expected) in [
        (
            vec!["solve", "models/mass_on_car.servo", "--dt", "0.01"],
            "no trajectory for the output `z`",
        ),
        (
            vec![
                "solve",
                "models/mass_on_car.servo",
                "--traj",
                "y=smoothstep(0,1,0,1,4)",
                "--dt",
                "0.01",
            ],
            "has no output `y`",
        ),
        (
            vec![
                "solve",
                "models/mass_on_car.servo",
                "--traj",
                "z=smoothstep(0,1,1,0,4)",
                "--dt",
                "0.01",
            ],
            "tf > t0",
        ),
        (
            vec![
                "solve",
                "models/mass_on_car.servo",
                "--traj",
                "z=step(0,1)",
                "--dt",
                "0.01",
            ],
            "unknown function `step`",
        ),
        (
            vec![
                "solve",
                "models/mass_on_car.servo",
                "--traj",
                "z=smoothstep(0,1,0,1,4)",
                "--dt",
                "0",
            ],
            "must be positive",
        ),
        (
            vec![
                "solve",
                "models/mass_on_car.servo",
                "--traj",
                "z=smoothstep(0,1,0,1,4)",
                "--dt",
                "0.1",
                "--method",
                "rk4",
            ],
            "unknown method",
        ),
        (
            vec![
                "solve",
                "models/crane.servo",
                "--traj",
                "zx=smoothstep(0,1,0,1,4)",
                "--traj",
                "zy=smoothstep(-1,-1,0,1,4)",
                "--dt",
                "0.1",
                "--formulation",
                "projected",
            ],
            "not applicable",
        ),
    ] {
        let (ok, _, err) = servo(&args);
        assert!(!ok, "{args:?} should fail");
        assert!(err.contains(expected), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The computed input, fed into the forward model, reproduces z_d (the solve's own check and
/// `servo simulate` on its CSV).
#[test]
fn verification_by_forward_simulation() {
    let dir = scratch("verify");
    let run = dir.join("run.csv");
    let sim = dir.join("sim.csv");
    let (ok, _, err) = servo(&[
        "solve",
        "models/mass_on_car.servo",
        "--traj",
        "z=smoothstep(0.5,2.5,0,10,4)",
        "--dt",
        "0.01",
        "--formulation",
        "substituted",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("verification:"))
        .expect("a verification line");
    let value: f64 = line
        .rsplit("within ")
        .next()
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    // Implicit Euler's input error at dt = 0.01 is about 6e-4 N; the output it produces
    // tracks z_d to well under a millimetre.
    assert!(value < 1e-3, "{line}");
    let (ok, _, err) = servo(&[
        "simulate",
        "models/mass_on_car.servo",
        "--inputs",
        run.to_str().unwrap(),
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (header, data) = rows(&std::fs::read_to_string(&sim).unwrap());
    assert_eq!(header, ["t", "x1", "s1", "der(x1)", "der(s1)", "z"]);
    assert_eq!(data.len(), 1001);
    let last = data.last().unwrap();
    assert!((last[5] - 2.5).abs() < 1e-3, "z at the end: {}", last[5]);
    std::fs::remove_dir_all(&dir).ok();
}

/// `servo simulate` prints its numbers as the solve CSV does (docs/cli.md, "The CSV"): the
/// shortest text that reads back, in exponent form below 1e-4 and from 1e15 on, not
/// `0.00000000000024143146212717414` or a 301-digit integer.
#[test]
fn simulate_prints_numbers_as_the_solve_csv_does() {
    let dir = scratch("simulate_numbers");
    for (name, table) in [
        ("tiny", "t,F,x\n0,1e-20,1e-20\n0.5,1e-20,0\n1,1e-20,0\n"),
        ("huge", "t,F,x\n0,0,1e300\n0.5,0,0\n1,0,0\n"),
    ] {
        let input = dir.join(format!("{name}.csv"));
        std::fs::write(&input, table).unwrap();
        let (ok, out, err) = servo(&[
            "simulate",
            "docs/examples/oscillator.servo",
            "--inputs",
            input.to_str().unwrap(),
        ]);
        assert!(ok, "{name}: {err}");
        let mut lines = out.lines();
        assert_eq!(lines.next(), Some("t,x,der(x),z"), "{name}");
        let mut seen = 0;
        for line in lines {
            for field in line.split(',') {
                let v: f64 = field.parse().unwrap_or_else(|_| panic!("{name}: {field}"));
                let exponent = v != 0.0 && !(1e-4..1e15).contains(&v.abs());
                assert_eq!(field.contains('e'), exponent, "{name}: {field} in {line}");
                assert!(field.len() <= 24, "{name}: {field}");
                seen += usize::from(exponent);
            }
        }
        assert!(seen > 0, "{name}: no number in exponent form in\n{out}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `--condition`: κ₂ of the Newton matrix per step; the reduced forms are better conditioned
/// than the original (seed Fig. 15).
#[test]
fn condition_numbers_follow_fig_15() {
    let mut last = Vec::new();
    for form in ["original", "projected", "substituted"] {
        let (ok, out, err) = servo(&[
            "solve",
            "models/chain.servo",
            "--traj",
            "z=smoothstep(0,2,0,15,4)",
            "--dt",
            "0.01",
            "--condition",
            "--no-verify",
            "--formulation",
            form,
        ]);
        assert!(ok, "{err}");
        let (header, data) = rows(&out);
        assert_eq!(header.last().map(String::as_str), Some("condition_number"));
        let kappa = data.last().unwrap().last().copied().unwrap();
        assert!(kappa.is_finite() && kappa > 1.0, "{form}: {kappa}");
        last.push(kappa);
    }
    assert!(
        last[0] > 10.0 * last[1] && last[0] > 10.0 * last[2],
        "{last:?}"
    );
}

/// `--plot` writes an SVG with the panels' titles and axis labels, for solve and simulate.
#[test]
fn plots_are_svg() {
    let dir = scratch("plot");
    let (run, svg, sim_svg) = (
        dir.join("run.csv"),
        dir.join("run.svg"),
        dir.join("sim.svg"),
    );
    let (ok, _, err) = servo(&[
        "solve",
        "models/mass_on_car.servo",
        "--traj",
        "z=smoothstep(0.5,2.5,0,10,4)",
        "--dt",
        "0.05",
        "--out",
        run.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
        "--no-verify",
    ]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg"), "{}", &text[..80.min(text.len())]);
    for label in [
        "MassOnCar: inverse model",
        "Desired output trajectory",
        "Computed input",
        "t [s]",
        "z_d",
        "x1",
        "F",
    ] {
        assert!(text.contains(label), "missing {label}");
    }
    let (ok, _, err) = servo(&[
        "simulate",
        "models/mass_on_car.servo",
        "--inputs",
        run.to_str().unwrap(),
        "--plot",
        sim_svg.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        std::fs::read_to_string(&sim_svg)
            .unwrap()
            .contains("Simulated outputs")
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The crane's static equilibrium cannot be found by Newton from w = 0 (rope length 0, a
/// singular Jacobian): `solve` retries from other guesses. The rest state it finds has the
/// load hanging on a rope of length 1 under the trolley, as statics demands, and the
/// rope force is the load's weight.
#[test]
fn equilibrium_found_from_another_guess_where_zero_is_singular() {
    let (ok, out, err) = servo(&[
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
    ]);
    assert!(ok, "{err}");
    let (header, data) = rows(&out);
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    let first = &data[0];
    assert!(first[col("xc")].abs() < 1e-9, "{first:?}");
    assert!((first[col("l")].abs() - 1.0).abs() < 1e-9, "{first:?}");
    // The load's row of M v̇ − q − C_gᵀλ = 0 at rest: mL g − λ · 2 yL = 0 with yL = −1 and
    // mL g = 2 · 9.81, so λ = −9.81.
    let lambda = first[col("lambda1")];
    assert!((lambda + 9.81).abs() < 1e-9, "λ = {lambda}");
    assert_eq!(data.len(), 501);
}

/// A cart with a pendulum in redundant coordinates (y up, rope (xp − x)² + yp² = l²): w = 0
/// is singular for the rope, and the next generic guess (every unknown at 1) led Newton to the
/// pendulum balanced upright (yp = +1), which the forward check, starting there too, passed.
/// The solve must start where `servo analyze` linearized, the load hanging: yp = −l = −1 and,
/// from the load's vertical balance m g + λ · 2 yp = 0 at rest, λ = −m g / 2 = −2.4525 (by
/// hand), and it must stay hanging while the cart moves.
#[test]
fn the_static_start_is_the_equilibrium_the_analysis_describes() {
    let dir = scratch("hanging_start");
    let path = dir.join("cart_pendulum.servo");
    std::fs::write(
        &path,
        "model CartPendRed {
            parameters { mc = 1, m = 0.5, l = 1, g = 9.81 }
            coordinates { x, xp, yp }
            inputs { F }
            kinetic_energy = mc/2*der(x)^2 + m/2*(der(xp)^2 + der(yp)^2);
            potential_energy = m*g*yp;
            generalized_forces { x = F }
            constraints { (xp - x)^2 + yp^2 - l^2 }
            outputs { z = x }
        }",
    )
    .unwrap();
    let (ok, out, err) = servo(&[
        "solve",
        path.to_str().unwrap(),
        "--traj",
        "z=smoothstep(0,1,0,2,4)",
        "--dt",
        "0.005",
        "--method",
        "bdf3",
    ]);
    assert!(ok, "{err}");
    let (header, data) = rows(&out);
    let col = |name: &str| header.iter().position(|h| h == name).expect(name);
    let first = &data[0];
    assert!((first[col("yp")] + 1.0).abs() < 1e-12, "{first:?}");
    assert!((first[col("lambda1")] + 2.4525).abs() < 1e-9, "{first:?}");
    assert!(
        data.iter().all(|r| r[col("yp")] < 0.0),
        "the load went above the cart"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The extended form is derived at the `--param` values, not at the file's defaults: with a
/// damper (d = 1) the chain's relative degree drops from 4 to 3 (seed Sect. 4.3), so the
/// extended form of the undamped file would solve another model. Checked against a second
/// method, the substituted form at the same values (both BDF3, Δt = 0.01: their inputs
/// differ by the discretization, far below 1e-5 of max |F| ≈ 10 N); before the fix they
/// differed by 0.44 N.
#[test]
fn the_extended_form_is_derived_at_the_param_values() {
    let solve = |form: &str| {
        let (ok, csv, err) = servo(&[
            "solve",
            "models/chain.servo",
            "--const",
            "f=2",
            "--param",
            "d=1",
            "--traj",
            "z=smoothstep(0,2,0,15,8)",
            "--dt",
            "0.01",
            "--method",
            "bdf3",
            "--formulation",
            form,
            "--no-verify",
        ]);
        assert!(ok, "{form}: {err}");
        let (header, rows) = rows(&csv);
        let f = header.iter().position(|h| h == "F").expect("an F column");
        rows.iter().map(|r| r[f]).collect::<Vec<f64>>()
    };
    let (extended, substituted) = (solve("extended"), solve("substituted"));
    assert_eq!(extended.len(), substituted.len());
    let scale = substituted.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = extended
        .iter()
        .zip(&substituted)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(scale > 5.0, "max |F| = {scale}");
    assert!(worst < 1e-5 * scale, "max |F_ext − F_subs| = {worst:e}");
}
