//! Non-minimum-phase outputs (issue 8): `servo analyze` names the unstable zeros, and
//! `servo solve` refuses to integrate such an inverse model forward in time, before writing
//! anything. The model is `models/mass_on_car_lever.servo`, whose zeros are derived by hand
//! in its doc comment: the roots of (1 − c) m2 s² + d s + k.

mod support;

use serde_json::Value;
use support::{json, scratch, servo};

const LEVER: &str = "models/mass_on_car_lever.servo";

fn pairs(v: &Value) -> Vec<[f64; 2]> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|z| [z[0].as_f64().unwrap(), z[1].as_f64().unwrap()])
        .collect()
}

/// The roots of a s² + b s + c (a ≠ 0), sorted by real part then imaginary part (the
/// analysis' order).
fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<[f64; 2]> {
    let disc = b * b - 4.0 * a * c;
    let mut roots = if disc >= 0.0 {
        vec![
            [(-b - disc.sqrt()) / (2.0 * a), 0.0],
            [(-b + disc.sqrt()) / (2.0 * a), 0.0],
        ]
    } else {
        let (re, im) = (-b / (2.0 * a), (-disc).sqrt() / (2.0 * a).abs());
        vec![[re, -im], [re, im]]
    };
    roots.sort_by(|x, y| x[0].total_cmp(&y[0]).then(x[1].total_cmp(&y[1])));
    roots
}

fn assert_zeros(what: &str, got: &[[f64; 2]], expected: &[[f64; 2]]) {
    assert_eq!(got.len(), expected.len(), "{what}: {got:?} vs {expected:?}");
    for (g, e) in got.iter().zip(expected) {
        assert!(
            (g[0] - e[0]).abs() <= 1e-9 && (g[1] - e[1]).abs() <= 1e-9,
            "{what}: zeros {got:?}, by hand {expected:?}"
        );
    }
}

/// At the defaults (m1 = m2 = 1, k = 5, d = 4, c = 2) the zero polynomial is
/// −s² + 4 s + 5 = −(s − 5)(s + 1): zeros −1 and 5, and the analysis says so exactly.
#[test]
fn analyze_json_reports_the_hand_derived_zeros() {
    let v = json(&["analyze", LEVER, "--json"]);
    assert_eq!(v["model"], "MassOnCarLever");
    assert_eq!(v["realization"], "orthogonal");
    assert_eq!(v["relative_degree"], serde_json::json!([2]));
    assert_eq!(v["dae_index"], 3);
    assert_eq!(v["internal_dynamics_dim"], 2);
    assert_eq!(v["flat"], false);
    assert_eq!(v["minimum_phase"], false);
    assert_zeros(
        "defaults",
        &pairs(&v["zero_dynamics_eigenvalues"]),
        &[[-1.0, 0.0], [5.0, 0.0]],
    );
    assert_zeros("unstable", &pairs(&v["unstable_zeros"]), &[[5.0, 0.0]]);
    assert!(pairs(&v["imaginary_axis_zeros"]).is_empty());
    assert_eq!(
        v["transfer_function"],
        "(-s^2 + 4*s + 5) / (s^4 + 8*s^3 + 10*s^2)"
    );
}

/// The hand formula at other parameters: (1 − c) m2 s² + d s + k = 0. Non-minimum phase for
/// every c > 1; minimum phase for c < 1 with d > 0; on the imaginary axis for d = 0; a complex
/// right-half-plane pair with (unphysical) negative damping.
#[test]
fn the_zeros_follow_the_hand_formula() {
    // (m2, k, d, c, minimum phase)
    let cases: [(&[&str], [f64; 4], Option<bool>); 5] = [
        (&["c=3", "d=1"], [1.0, 5.0, 1.0, 3.0], Some(false)),
        (
            &["c=3/2", "m2=2", "k=7", "d=0"],
            [2.0, 7.0, 0.0, 1.5],
            Some(false),
        ),
        (&["c=1/4"], [1.0, 5.0, 4.0, 0.25], Some(true)),
        (&["c=0", "d=0"], [1.0, 5.0, 0.0, 0.0], Some(false)),
        (&["c=0", "d=-1"], [1.0, 5.0, -1.0, 0.0], Some(false)),
    ];
    for (params, [m2, k, d, c], minimum_phase) in cases {
        let mut args = vec!["analyze", LEVER, "--json"];
        for p in params {
            args.extend(["--param", p]);
        }
        let v = json(&args);
        let what = format!("{params:?}");
        assert_zeros(
            &what,
            &pairs(&v["zero_dynamics_eigenvalues"]),
            &quadratic_roots((1.0 - c) * m2, d, k),
        );
        assert_eq!(
            v["minimum_phase"],
            serde_json::json!(minimum_phase),
            "{what}"
        );
    }
}

#[test]
fn analyze_report_says_non_minimum_phase_and_names_the_zeros() {
    let (ok, out, err) = servo(&["analyze", LEVER]);
    assert!(ok, "{err}");
    assert!(out.contains("  minimum phase      no\n"), "{out}");
    assert!(
        out.contains(
            "non-minimum phase: unstable zero 5 — the inverse model cannot be integrated forward in time (its internal dynamics grows without bound); stable inversion gives the bounded, non-causal inverse (`servo solve --stable-inversion`: the input starts before the motion and settles after it)"
        ),
        "{out}"
    );
    // A complex pair in the right half-plane: s² − s + 5, zeros 1/2 ± i √19 / 2.
    let (ok, out, err) = servo(&["analyze", LEVER, "--param", "c=0", "--param", "d=-1"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("non-minimum phase: unstable zeros 0.5±2.179449i — "),
        "{out}"
    );
    // A minimum-phase choice says nothing of the kind.
    let (ok, out, err) = servo(&["analyze", LEVER, "--param", "c=1/4"]);
    assert!(ok, "{err}");
    assert!(out.contains("  minimum phase      yes\n"), "{out}");
    assert!(!out.contains("non-minimum phase"), "{out}");
    assert!(!out.contains("not minimum phase"), "{out}");
}

/// Zeros on the imaginary axis (undamped, z = x1: s² + 5) are not minimum phase, but not
/// unstable either: the report says which, and names them.
#[test]
fn zeros_on_the_imaginary_axis_are_marginal() {
    let (ok, out, err) = servo(&["analyze", LEVER, "--param", "c=0", "--param", "d=0"]);
    assert!(ok, "{err}");
    assert!(
        out.contains("not minimum phase: zeros on the imaginary axis ±2.236068i — "),
        "{out}"
    );
    assert!(!out.contains("non-minimum phase: unstable"), "{out}");
    let v = json(&[
        "analyze", LEVER, "--param", "c=0", "--param", "d=0", "--json",
    ]);
    assert_eq!(v["minimum_phase"], false);
    assert!(pairs(&v["unstable_zeros"]).is_empty());
    let s5 = 5f64.sqrt();
    assert_zeros(
        "imaginary axis",
        &pairs(&v["imaginary_axis_zeros"]),
        &[[0.0, -s5], [0.0, s5]],
    );
}

#[test]
fn solve_refuses_non_minimum_phase_outputs_and_writes_nothing() {
    let dir = scratch("refuse");
    let (csv, svg) = (dir.join("run.csv"), dir.join("run.svg"));
    let (csv_s, svg_s) = (csv.to_str().unwrap(), svg.to_str().unwrap());
    for extra in [&[][..], &["--formulation", "projected"][..]] {
        let mut args = vec![
            "solve",
            LEVER,
            "--traj",
            "z=smoothstep(0,1,0,2,2)",
            "--dt",
            "0.01",
            "--out",
            csv_s,
            "--plot",
            svg_s,
        ];
        args.extend(extra);
        let (ok, out, err) = servo(&args);
        assert!(!ok, "{extra:?}: the solve must fail: {err}");
        assert!(
            err.contains(
                "error: the output z of `MassOnCarLever` is non-minimum phase at these parameters: unstable zero 5 "
            ),
            "{err}"
        );
        assert!(
            err.contains("cannot be integrated forward in time"),
            "{err}"
        );
        assert!(err.contains("like e^(5 t)"), "{err}");
        assert!(err.contains("--allow-unstable-zero-dynamics"), "{err}");
        assert!(out.is_empty(), "{out}");
        assert!(!csv.exists() && !svg.exists(), "{extra:?}: output written");
        let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert!(leftovers.is_empty(), "{leftovers:?}");
    }
    // Without --out the CSV would go to stdout: nothing there either.
    let (ok, out, err) = servo(&[
        "solve",
        LEVER,
        "--traj",
        "z=smoothstep(0,1,0,2,2)",
        "--dt",
        "0.01",
        "--param",
        "c=0",
        "--param",
        "d=-1",
    ]);
    assert!(!ok);
    assert!(out.is_empty(), "{out}");
    assert!(err.contains("unstable zeros 0.5±2.179449i"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The escape hatch integrates anyway, with a warning, and the internal dynamics is seen to
/// grow (the spring deflection s1 follows e^(5 t) once the reference has stopped).
#[test]
fn allow_unstable_zero_dynamics_integrates_anyway() {
    let (ok, out, err) = servo(&[
        "solve",
        LEVER,
        "--traj",
        "z=smoothstep(0,1,0,1,2)",
        "--dt",
        "0.01",
        "--t-end",
        "3",
        "--no-verify",
        "--allow-unstable-zero-dynamics",
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains("warning: the output z of `MassOnCarLever` is non-minimum phase"),
        "{err}"
    );
    let s1: Vec<f64> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let (at1, at3) = (s1[100].abs(), s1[300].abs());
    assert!(at3 > 1e3 * at1.max(1e-3), "s1(1) = {at1}, s1(3) = {at3}");
}

/// Minimum-phase outputs still solve without a word about it; zeros on the imaginary axis
/// solve with a warning. (BDF2: implicit Euler's first-order input at dt = 0.01 misses z_d
/// by more than 1e-2 of its range here, which the solve's forward check reports with exit
/// status 3.)
#[test]
fn minimum_phase_outputs_still_solve() {
    for (file, params) in [
        (LEVER, &["--param", "c=1/4"][..]),
        ("models/chain_collocated.servo", &["--const", "f=4"][..]),
    ] {
        let mut args = vec![
            "solve",
            file,
            "--traj",
            "z=smoothstep(0,1,0,2,4)",
            "--dt",
            "0.01",
            "--method",
            "bdf2",
        ];
        args.extend(params);
        let (ok, out, err) = servo(&args);
        assert!(ok, "{file} {params:?}: {err}");
        assert!(
            out.lines().count() == 202,
            "{file}: {} rows",
            out.lines().count()
        );
        assert!(!err.contains("minimum phase"), "{err}");
    }
    let (ok, out, err) = servo(&[
        "solve",
        LEVER,
        "--traj",
        "z=smoothstep(0,1,0,2,4)",
        "--dt",
        "0.01",
        "--param",
        "c=0",
        "--param",
        "d=0",
        "--method",
        "bdf2",
    ]);
    assert!(ok, "{err}");
    assert_eq!(out.lines().count(), 202);
    assert!(
        err.contains("warning: the output z of `MassOnCarLever` is not minimum phase: zeros on the imaginary axis ±2.236068i"),
        "{err}"
    );
}
