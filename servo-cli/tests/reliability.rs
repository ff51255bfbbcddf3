//! Issue 9, the CLI: bad files, bad `--param`, missing or extra trajectories, bad steps,
//! unwritable outputs. Each gives a clear message and a non-zero exit, and nothing on disk
//! is lost or left half-written: an output file that existed before a failed run is
//! unchanged, none is created by a run that fails before its results exist, and no
//! temporary file stays behind. A solve that fails midway keeps its rows (DESIGN.md) in a
//! CSV that is still well formed.

mod support;

use std::path::Path;

use support::{scratch, servo};

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

const CAR: &str = "models/mass_on_car.servo";
const LAGGED: &str = "docs/examples/lagged_oscillator.servo";
const TRAJ: &str = "z=smoothstep(0.5,2.5,0,10,4)";

/// Every failure before the results exist: the message, a non-zero exit, the old outputs
/// byte for byte, no new file.
#[test]
fn bad_input_fails_clearly_and_leaves_the_outputs_alone() {
    let dir = scratch("bad-input");
    let out = dir.join("run.csv");
    let plot = dir.join("run.svg");
    std::fs::write(&out, "previous results\n").unwrap();
    let binary = dir.join("binary.servo");
    std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x9f]).unwrap();
    let broken = dir.join("broken.servo");
    std::fs::write(&broken, "model M { coordinates { x } inputs { F }\n").unwrap();
    // Functions with a restricted domain of parameters, defined at the defaults.
    let domain = dir.join("domain.servo");
    std::fs::write(
        &domain,
        "model D { parameters { a = 2, b = 4 } coordinates { x } inputs { F } mass_matrix { [1] } forces { -ln(a - 1)*x - sqrt(b)*der(x) } input_matrix { [1] } outputs { z = x } }\n",
    )
    .unwrap();
    let (o, p) = (out.to_str().unwrap(), plot.to_str().unwrap());
    let (bin, brk) = (binary.to_str().unwrap(), broken.to_str().unwrap());
    let dom = domain.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["nofile.servo", "--traj", TRAJ],
            "cannot read nofile.servo",
        ),
        (vec!["models", "--traj", TRAJ], "cannot read models"),
        (vec![bin, "--traj", TRAJ], "valid UTF-8"),
        (
            vec![brk, "--traj", TRAJ],
            "broken.servo:1:9: error: cannot tokenize",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--param", "q=1"],
            "has no parameter `q`",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--param", "k=abc"],
            "`abc` is not a constant",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--param", "k"],
            "expected NAME=VALUE",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--param", "k=1/0"],
            "division by zero",
        ),
        (
            // `der(Fa) = (u - Fa) / tau`: a value that makes a divisor of the model zero.
            vec![LAGGED, "--traj", TRAJ, "--param", "tau=0"],
            "`--param tau=0`: division by zero: the model's divisor `tau` is 0 at the parameter values (tau = 0)",
        ),
        (
            // A value that puts a function's argument outside its domain (`ln(a - 1)`).
            vec![dom, "--traj", TRAJ, "--param", "a=1"],
            "`--param a=1`: `ln` outside its domain: the model's argument `a - 1` is 0 at the parameter values (a = 1), and `ln` takes positive arguments only",
        ),
        (
            vec![dom, "--traj", TRAJ, "--param", "a=3", "--param", "b=-4"],
            "`--param b=-4`: `sqrt` outside its domain: the model's argument `b` is -4 at the parameter values (b = -4)",
        ),
        (vec![CAR], "no trajectory for the output `z`"),
        (
            vec![CAR, "--traj", TRAJ, "--traj", "w=smoothstep(0,1,0,1,2)"],
            "has no output `w`",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--traj", TRAJ],
            "two trajectories for the output `z`",
        ),
        (vec![CAR, "--traj", "z=smoothstep(0,1,2,1,4)"], "tf > t0"),
        (vec![CAR, "--traj", "z=ramp(0,1)"], "smoothstep"),
        (
            vec![CAR, "--traj", TRAJ, "--formulation", "sideways"],
            "unknown formulation",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--method", "rk4"],
            "unknown method",
        ),
        (vec![CAR, "--traj", TRAJ, "--dt=0"], "must be positive"),
        (vec![CAR, "--traj", TRAJ, "--dt=-0.01"], "must be positive"),
        (
            vec![CAR, "--traj", TRAJ, "--dt=nan"],
            "`--dt NaN`: the step size must be finite",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--t-end=-1"],
            "not after the start time",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--t-end=nan"],
            "`--t-end NaN`: the end time must be finite",
        ),
        (
            vec![CAR, "--traj", TRAJ, "--t-end=inf"],
            "`--t-end inf`: the end time must be finite",
        ),
    ];
    for (args, expected) in cases {
        let mut full = vec!["solve"];
        full.extend(&args);
        if !full.iter().any(|a| a.starts_with("--dt")) {
            full.extend(["--dt", "0.01"]);
        }
        full.extend(["--out", o, "--plot", p]);
        let (ok, stdout, err) = servo(&full);
        assert!(!ok, "{full:?} should fail");
        assert!(
            err.contains(expected),
            "{full:?}: expected `{expected}` in:\n{err}"
        );
        assert!(err.contains("error"), "{full:?}: {err}");
        assert!(stdout.is_empty(), "{full:?}: wrote to stdout: {stdout}");
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "previous results\n",
            "{full:?}"
        );
        assert!(!plot.exists(), "{full:?} created the plot");
        assert_eq!(
            entries(&dir),
            ["binary.servo", "broken.servo", "domain.servo", "run.csv"],
            "{full:?} left files behind"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Outputs that cannot be written: the path in the message, a non-zero exit, and no
/// temporary file left in a directory that exists.
#[test]
fn unwritable_outputs_are_reported_by_path() {
    let dir = scratch("unwritable");
    let missing = dir.join("no/such/dir/run.csv");
    let (ok, _, err) = servo(&[
        "solve",
        CAR,
        "--traj",
        TRAJ,
        "--dt",
        "0.01",
        "--out",
        missing.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        err.contains("cannot write") && err.contains("no/such/dir/run.csv"),
        "{err}"
    );
    // A directory where the file should go: refused before anything is written, so no
    // temporary is left either.
    let target = dir.join("taken");
    std::fs::create_dir_all(target.join("inside")).unwrap();
    let (ok, _, err) = servo(&[
        "solve",
        CAR,
        "--traj",
        TRAJ,
        "--dt",
        "0.01",
        "--out",
        target.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("cannot write"), "{err}");
    assert_eq!(entries(&dir), ["taken"], "a temporary was left behind");
    // Nothing is written when only the plot cannot be: every output is checked first.
    let csv = dir.join("run.csv");
    let (ok, _, err) = servo(&[
        "solve",
        CAR,
        "--traj",
        TRAJ,
        "--dt",
        "0.01",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        missing.with_extension("svg").to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(
        err.contains("cannot write") && err.contains("run.svg"),
        "{err}"
    );
    assert!(err.contains("nothing was done"), "{err}");
    assert!(!csv.exists(), "{err}");
    for cmd in [
        vec!["analyze", "nofile.servo"],
        vec!["codegen", "nofile.servo"],
        vec!["simulate", CAR, "--inputs", "no/such.csv"],
        vec!["paper", "--out", "/proc/no-such-dir-for-servo"],
    ] {
        let (ok, _, err) = servo(&cmd);
        assert!(!ok, "{cmd:?} should fail");
        assert!(err.starts_with("error"), "{cmd:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `simulate` on CSVs it cannot use: a clear message, no output.
#[test]
fn simulate_rejects_bad_input_tables() {
    let dir = scratch("simulate");
    let out = dir.join("sim.csv");
    let cases = [
        ("a,b\n1,2\n", "no `t` column"),
        ("t,x1\n0,0\n0.1,0\n", "F"),
        ("t,F\n0,0\n0,1\n", "in.csv:3: t = 0 does not increase"),
        ("t,F\n0,0\n-0.1,1\n", "does not increase"),
        (
            "t,F\n0,0\n0.1,nan\n",
            "in.csv:3: input `F` = NaN is not finite",
        ),
        ("t,F\n0,0\ninf,1\n", "t = inf is not finite"),
        // The first row's states start the forward model (a NaN one wrote a NaN row, then
        // failed at step 1).
        (
            "t,F,x1,der(x1)\n0,0,nan,0\n1,0,0,0\n",
            "in.csv:2: the initial value `x1` = NaN is not finite",
        ),
        (
            "t,F,der(s1)\n0,0,-inf\n1,0,0\n",
            "in.csv:2: the initial value `der(s1)` = -inf is not finite",
        ),
        ("t,F\n0,0\n0.1,abc\n", "abc"),
        ("", "t"),
    ];
    for (text, expected) in cases {
        let input = dir.join("in.csv");
        std::fs::write(&input, text).unwrap();
        let (ok, _, err) = servo(&[
            "simulate",
            CAR,
            "--inputs",
            input.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!ok, "{text:?} should fail");
        assert!(
            err.contains(expected),
            "{text:?}: expected `{expected}` in {err}"
        );
        assert!(!out.exists(), "{text:?}: wrote {}", out.display());
    }
    std::fs::remove_dir_all(&dir).ok();
}
