//! `servo solve --stable-inversion` end to end: the nonlinear passive arm (tip output, zeros
//! −10.59 and 21.20 at its equilibrium) solved by the boundary value problem, whose computed
//! input, fed to the forward model from the window's start, tracks z_d to 1e-4 of its range;
//! the window and the CSV starting before t0; and the bad uses, each a clear error with
//! nothing written (or, where stable inversion is not needed, a note and the causal solve).
//! The exact linear comparison is `models/tests/stable_inversion.rs`.

mod support;

use support::{rows, scratch, servo_status};

/// The largest tracking error the summary reports, "tracks z_d within X".
fn tracking(err: &str) -> f64 {
    let at = err
        .find("tracks z_d within ")
        .unwrap_or_else(|| panic!("no tracking line: {err}"));
    err[at + 18..]
        .split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn the_nonlinear_arm_is_tracked_by_its_bounded_inverse() {
    let (status, out, err) = servo_status(&[
        "solve",
        "models/passive_arm.servo",
        "--traj",
        "z=smoothstep(0,1,0,2,4)",
        "--dt",
        "0.0005",
        "--stable-inversion",
    ]);
    assert_eq!(status, Some(0), "{err}");
    // The forward simulation from the window's start, over the whole window.
    let e = tracking(&err);
    assert!(e < 1e-4, "tracking error {e:e} (range 1)\n{err}");
    let (header, data) = rows(&out);
    // Pre-actuation ln(1e6)/21.196 = 0.652 s on the grid of 0.0005, post ln(1e6)/10.589.
    assert!(
        (data[0][0] + 0.652).abs() < 1e-9,
        "starts at {}",
        data[0][0]
    );
    assert!((data.last().unwrap()[0] - (2.0 + 1.305)).abs() < 1e-9);
    let t_col = header.iter().position(|h| h == "t").unwrap();
    let torque = header.iter().position(|h| h == "T").unwrap();
    let at = |t: f64| data.iter().find(|r| (r[t_col] - t).abs() < 1e-9).unwrap()[torque];
    // The input moves before the reference does (pre-actuation) and rests at the window's
    // ends at the equilibria's torques.
    let (start, end) = (data[0][torque], data.last().unwrap()[torque]);
    // (about 0.01 against the static torque 19.07 that holds the arm against gravity)
    assert!((at(-0.1) - start).abs() > 1e-3, "{} {start}", at(-0.1));
    assert!(err.contains("1 stable and 1 unstable part"), "{err}");
    assert!(end.is_finite());
}

/// A planned path given as samples: the post-actuation reads past the last sample, where the
/// path rests at its last value and the filter settles toward it; the forward check holds.
#[test]
fn a_sampled_path_is_inverted_with_its_post_actuation() {
    let (status, out, err) = servo_status(&[
        "solve",
        "models/mass_on_car_lever.servo",
        "--traj",
        "z=@docs/examples/planned_path.csv",
        "--dt",
        "0.01",
        "--stable-inversion",
    ]);
    assert_eq!(status, Some(0), "{err}");
    let (_, data) = rows(&out);
    // The samples end at t = 6; the window at 6 + ln(1e6)/1.
    assert!(
        data.last().unwrap()[0] > 19.8,
        "{}",
        data.last().unwrap()[0]
    );
    assert!(tracking(&err) < 1e-2, "{err}");
}

/// `--stable-inversion` on the lever at c = 1/4, where its output is minimum phase.
const MINIMUM_PHASE_LEVER: [&str; 10] = [
    "solve",
    "models/mass_on_car_lever.servo",
    "--param",
    "c=1/4",
    "--traj",
    "z=smoothstep(0,1,0,2,4)",
    "--dt",
    "0.01",
    "--stable-inversion",
    "--no-verify",
];

#[test]
fn where_it_is_not_needed_the_solve_is_causal() {
    let (status, out, err) = servo_status(&MINIMUM_PHASE_LEVER);
    assert_eq!(status, Some(0), "{err}");
    assert!(err.contains("--stable-inversion is not needed"), "{err}");
    assert!(err.contains("minimum phase"), "{err}");
    let (_, data) = rows(&out);
    assert_eq!(data[0][0], 0.0, "the causal solve starts at t0");
}

/// `--allow-unstable-zero-dynamics` asks to integrate unstable zero dynamics forward, which
/// `--stable-inversion` never does: given both, the solve says the first has no effect
/// (it was accepted without a word), and solves as `--stable-inversion` alone would.
#[test]
fn allowing_unstable_zero_dynamics_beside_stable_inversion_is_said_to_do_nothing() {
    let args = |allow: bool| {
        let mut a = MINIMUM_PHASE_LEVER.to_vec();
        if allow {
            a.push("--allow-unstable-zero-dynamics");
        }
        servo_status(&a)
    };
    let (status, out, err) = args(true);
    assert_eq!(status, Some(0), "{err}");
    assert!(
        err.contains("--allow-unstable-zero-dynamics has no effect with --stable-inversion"),
        "{err}"
    );
    let (status, alone, err) = args(false);
    assert_eq!(status, Some(0), "{err}");
    assert!(!err.contains("has no effect"), "{err}");
    assert_eq!(out, alone);
}

#[test]
fn bad_uses_are_errors_that_write_nothing() {
    let dir = scratch("stable_bad");
    let out = dir.join("run.csv");
    let out_arg = out.to_str().unwrap().to_owned();
    let lever = "models/mass_on_car_lever.servo";
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--param", "c=0", "--param", "d=0"],
            "zeros ±2.236068i of `MassOnCarLever` on the imaginary axis: no bounded inverse exists",
        ),
        (
            vec!["--preactuation", "0.5"],
            "`--preactuation 0.5` is too short for the unstable zero 5",
        ),
        (
            vec!["--postactuation", "1"],
            "`--postactuation 1` is too short for the stable zero -1",
        ),
        (
            vec!["--postactuation", "inf"],
            "`--postactuation inf`: the window's length must be a finite number ≥ 0",
        ),
        (
            vec!["--preactuation=-1"],
            "`--preactuation -1`: the window's length must be a finite number ≥ 0",
        ),
        (
            vec!["--method", "bdf3"],
            "`--method bdf3` is not available with it",
        ),
        (
            vec!["--formulation", "projected"],
            "`--formulation projected` is not available with it",
        ),
        (vec!["--condition"], "--condition reports the Newton matrix"),
    ];
    for (extra, expected) in cases {
        let mut args = vec![
            "solve",
            lever,
            "--traj",
            "z=smoothstep(0,1,0,2,4)",
            "--dt",
            "0.01",
            "--stable-inversion",
            "--out",
            &out_arg,
        ];
        args.extend(&extra);
        let (status, _, err) = servo_status(&args);
        assert_eq!(status, Some(1), "{extra:?}: {err}");
        assert!(err.contains(expected), "{extra:?}: {err}");
        assert!(!out.exists(), "{extra:?}: nothing is written");
    }
    // The window options need the mode.
    let (status, _, err) = servo_status(&[
        "solve",
        lever,
        "--traj",
        "z=smoothstep(0,1,0,2,4)",
        "--dt",
        "0.01",
        "--preactuation",
        "1",
    ]);
    assert_eq!(status, Some(2), "{err}");
    assert!(err.contains("--stable-inversion"), "{err}");
}
