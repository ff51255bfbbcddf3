//! Issue 21: the CLI under careless or hostile use. Each test is a reproduced case: closed
//! pipes and full disks (no panic), results that are wrong (no exit 0), outputs that would
//! destroy a file (refused, or written without replacing what must stay), unbounded runs
//! (refused up front), and options that are not validated (errors where they are parsed).
//! RELIABILITY.md ("Hostile use") lists them.

mod support;

use std::os::unix::fs::{FileTypeExt, MetadataExt, PermissionsExt};
use std::path::Path;
use std::process::{Command, Stdio};

use support::{scratch, servo, servo_status};

const CAR: &str = "models/mass_on_car.servo";
const TRAJ: &str = "z=smoothstep(0,1,0,2,4)";

fn servo_command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_servo"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    c
}

/// Run with stdout a pipe whose reader is gone before the command starts.
fn with_closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = servo_command()
        .args(args)
        .stdout(writer)
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_closed_pipe_ends_quietly() {
    for args in [
        vec!["analyze", "models/chain.servo", "--json"],
        vec!["codegen", "models/chain.servo"],
        vec!["solve", CAR, "--traj", TRAJ, "--dt", "0.001", "--no-verify"],
    ] {
        let (status, err) = with_closed_stdout(&args);
        assert_eq!(status, Some(1), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!err.contains("Broken pipe"), "{args:?}: {err}");
    }
}

#[test]
fn a_closed_stderr_does_not_stop_a_run() {
    let dir = scratch("closed_stderr");
    let out = dir.join("run.csv");
    let mut child = servo_command()
        .args(["solve", CAR, "--traj", TRAJ, "--dt", "0.01", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    let status = child.wait().unwrap();
    // The solve's own check fails at this step (exit 3, DESIGN.md), but it finishes.
    assert_eq!(status.code(), Some(3));
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("t,"));
}

#[test]
fn a_full_disk_is_an_error() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = servo_command()
        .args(["codegen", CAR])
        .stdout(full)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("error: cannot write to stdout") && err.contains("No space left"),
        "{err}"
    );
    let (status, _, err) = servo_status(&[
        "solve",
        CAR,
        "--traj",
        TRAJ,
        "--dt",
        "0.01",
        "--out",
        "/dev/full",
    ]);
    assert_eq!(status, Some(1), "{err}");
    assert!(
        err.contains("cannot write /dev/full") && !err.contains("panicked"),
        "{err}"
    );
    assert!(
        std::fs::metadata("/dev/full")
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

/// The 10-mass chain's index-21 form at Δt = 0.01: every step meets Newton's test with
/// unknowns of 1e24 and a residual of 3e9. Not a success, even without the forward check.
#[test]
fn a_meaningless_solution_is_not_a_success() {
    let (status, _, err) = servo_status(&[
        "solve",
        "models/chain.servo",
        "--const",
        "f=10",
        "--formulation",
        "original",
        "--traj",
        "z=smoothstep(0,2,0,15,20)",
        "--dt",
        "0.01",
        "--no-verify",
    ]);
    assert_eq!(status, Some(3), "{err}");
    assert!(err.contains("the Newton residual reached"), "{err}");
    // The crane held at rest (a check of 27 once): now right, and a success.
    let (status, _, err) = servo_status(&[
        "solve",
        "models/crane.servo",
        "--traj",
        "zx=0",
        "--traj",
        "zy=-3",
        "--t-end",
        "2",
        "--dt",
        "0.01",
    ]);
    assert_eq!(status, Some(0), "{err}");
    assert!(err.contains("tracks z_d within"), "{err}");
}

#[test]
fn no_output_overwrites_an_input_or_another_output() {
    let dir = scratch("clobber");
    let model = dir.join("m.servo");
    std::fs::copy(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../models/mass_on_car.servo"),
        &model,
    )
    .unwrap();
    let original = std::fs::read_to_string(&model).unwrap();
    let m = model.to_str().unwrap();
    let link = dir.join("link.servo");
    std::os::unix::fs::symlink(&model, &link).unwrap();
    let x = dir.join("x");
    let xs = x.to_str().unwrap();
    let csv = dir.join("in.csv");
    std::fs::write(&csv, "t,F\n0,0\n1,0\n").unwrap();
    let c = csv.to_str().unwrap();
    for (args, expected) in [
        (
            vec!["solve", m, "--traj", TRAJ, "--dt", "0.01", "--out", m],
            "is the model file",
        ),
        (
            vec![
                "solve",
                m,
                "--traj",
                TRAJ,
                "--dt",
                "0.01",
                "--out",
                link.to_str().unwrap(),
            ],
            "is the model file",
        ),
        (
            vec![
                "solve", m, "--traj", TRAJ, "--dt", "0.01", "--out", xs, "--plot", xs,
            ],
            "name the same file",
        ),
        (vec!["codegen", m, "-o", m], "is the model file"),
        (
            vec!["simulate", m, "--inputs", c, "--out", c],
            "is the inputs file",
        ),
    ] {
        let (status, _, err) = servo_status(&args);
        assert_eq!(status, Some(1), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
    }
    assert_eq!(std::fs::read_to_string(&model).unwrap(), original);
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "t,F\n0,0\n1,0\n");
    assert!(!x.exists());
}

/// Every output path is checked before any work: `--out good.csv --plot nodir/x.svg` wrote
/// good.csv in full, then failed with "cannot write nodir/x.svg".
#[test]
fn outputs_that_cannot_be_written_are_refused_before_any_work() {
    let dir = scratch("unwritable");
    let d = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let (good, old) = (d("good.csv"), d("old.csv"));
    std::fs::write(&old, "old").unwrap();
    let file = d("file.csv");
    std::fs::write(&file, "a file").unwrap();
    std::fs::create_dir(d("sub")).unwrap();
    std::os::unix::fs::symlink(d("missing/target.csv"), d("dangling.csv")).unwrap();
    let inputs = d("in.csv");
    std::fs::write(&inputs, "t,F\n0,0\n1,0\n").unwrap();
    let nodir = d("nodir/x.svg");
    let in_file = format!("{file}/x.svg");
    let solve = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["solve", CAR, "--traj", TRAJ, "--dt", "0.01"]
            .map(str::to_owned)
            .to_vec();
        v.extend(extra.iter().map(|s| (*s).to_owned()));
        v
    };
    let owned = |args: &[&str]| -> Vec<String> { args.iter().map(|s| (*s).to_owned()).collect() };
    for (args, expected) in [
        (solve(&["--out", &good, "--plot", &nodir]), "does not exist"),
        (solve(&["--out", &old, "--plot", &nodir]), "does not exist"),
        (solve(&["--plot", &nodir]), "does not exist"),
        (solve(&["--out", &d("sub")]), "is a directory"),
        (
            solve(&["--out", &good, "--plot", &in_file]),
            "is not a directory",
        ),
        (
            solve(&["--out", &good, "--plot", &d("nodir/")]),
            "names a directory",
        ),
        (
            solve(&["--out", &d("dangling.csv")]),
            "missing does not exist",
        ),
        (
            owned(&[
                "simulate", CAR, "--inputs", &inputs, "--out", &good, "--plot", &nodir,
            ]),
            "does not exist",
        ),
        (
            owned(&["codegen", CAR, "-o", &d("nodir/x.rs")]),
            "does not exist",
        ),
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (status, stdout, err) = servo_status(&args);
        assert_eq!(status, Some(1), "{args:?}: {err}");
        assert!(err.starts_with("error: `"), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(err.contains("nothing was done"), "{args:?}: {err}");
        // Nothing computed, nothing written: no result on stdout, no CSV, the old file kept.
        assert!(!err.contains("steps of"), "{args:?}: {err}");
        assert!(stdout.is_empty(), "{args:?}: {stdout}");
        assert!(!Path::new(&good).exists(), "{args:?}");
        assert_eq!(std::fs::read_to_string(&old).unwrap(), "old", "{args:?}");
    }
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn outputs_keep_links_modes_and_special_files() {
    let dir = scratch("special_outputs");
    // A solve with `--out out` that succeeds; its stdout.
    let solve = |out: &str| {
        let (status, stdout, err) = servo_status(&[
            "solve",
            CAR,
            "--traj",
            TRAJ,
            "--dt",
            "0.01",
            "--no-verify",
            "--out",
            out,
        ]);
        assert_eq!(status, Some(0), "{err}");
        stdout
    };
    let solve_to = |out: &Path| {
        solve(out.to_str().unwrap());
    };
    // A symbolic link: the file it points to is written, the link stays.
    let real = dir.join("real.csv");
    std::fs::write(&real, "old").unwrap();
    std::fs::set_permissions(&real, std::fs::Permissions::from_mode(0o640)).unwrap();
    let link = dir.join("link.csv");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    solve_to(&link);
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(std::fs::read_to_string(&real).unwrap().starts_with("t,"));
    // The mode of the file rewritten stays.
    assert_eq!(
        std::fs::metadata(&real).unwrap().permissions().mode() & 0o777,
        0o640
    );
    // A hard link keeps seeing the new contents.
    let a = dir.join("a.csv");
    let b = dir.join("b.csv");
    std::fs::write(&a, "old").unwrap();
    std::fs::hard_link(&a, &b).unwrap();
    solve_to(&a);
    assert!(std::fs::read_to_string(&b).unwrap().starts_with("t,"));
    assert_eq!(std::fs::metadata(&a).unwrap().nlink(), 2);
    // /dev/null stays a device.
    solve_to(Path::new("/dev/null"));
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
    // A FIFO's reader gets the CSV; the FIFO stays.
    let fifo = dir.join("fifo");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    solve_to(&fifo);
    assert!(reader.join().unwrap().starts_with("t,"));
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    // /dev/stdout into a pipe: written, not replaced.
    assert!(solve("/dev/stdout").starts_with("t,"));
    // `-` is stdout, not a file named `-`.
    assert!(solve("-").starts_with("t,"));
    assert!(!Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../-")).exists());
    // No temporary file stays anywhere.
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// A solve that fails after its first rows plots those rows, so no plot of an earlier run
/// stays beside the new CSV.
#[test]
fn a_failed_solve_replaces_the_old_plot() {
    let dir = scratch("failed_plot");
    let (out, plot) = (dir.join("run.csv"), dir.join("run.svg"));
    std::fs::write(&plot, "<svg>old</svg>").unwrap();
    let (status, _, err) = servo_status(&[
        "solve",
        "models/crane.servo",
        "--traj",
        "zx=smoothstep(0,1,0,2,4)",
        "--traj",
        "zy=smoothstep(-4,-3,0,2,4)",
        "--dt",
        "0.1",
        "--newton-max-iter",
        "1",
        "--out",
        out.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert_eq!(status, Some(1), "{err}");
    assert!(err.contains("step 1"), "{err}");
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("t,"));
    assert_ne!(std::fs::read_to_string(&plot).unwrap(), "<svg>old</svg>");
}

#[test]
fn unbounded_runs_are_refused_up_front() {
    let dir = scratch("unbounded");
    let big = dir.join("big.servo");
    let mut text =
        String::from("model M { coordinates { x } inputs { u } mass_matrix { [1] } forces { ");
    text.push_str(&"x + ".repeat(1_300_000));
    text.push_str("x } input_matrix { [1] } outputs { z = x } }\n");
    std::fs::write(&big, &text).unwrap();
    let long = dir.join("long.servo");
    let mut line =
        String::from("model M { coordinates { x } inputs { u } mass_matrix { [1] } forces { ");
    line.push_str(&"x + ".repeat(100_000));
    line.push_str("x ) } input_matrix { [1] } outputs { z = x } }\n");
    std::fs::write(&long, &line).unwrap();
    let inputs = dir.join("in.csv");
    std::fs::write(&inputs, "t,F\n0,0\n1,0\n").unwrap();
    let i = inputs.to_str().unwrap();
    for (args, expected) in [
        (
            vec![
                "solve", CAR, "--traj", TRAJ, "--dt", "1e-9", "--t-end", "1e3",
            ],
            "above the limit of 2000000",
        ),
        (
            vec!["solve", CAR, "--traj", TRAJ, "--dt", "1e-300"],
            "above the limit",
        ),
        (
            vec![
                "solve",
                CAR,
                "--traj",
                "z=smoothstep(0,1,0,1e300,4)",
                "--dt",
                "0.01",
            ],
            "above the limit",
        ),
        (vec!["analyze", "/dev/zero"], "larger than 4 MiB"),
        (vec!["analyze", big.to_str().unwrap()], "larger than 4 MiB"),
        (
            vec!["simulate", CAR, "--inputs", i, "--substeps", "1000000000"],
            "must be 1 to 1000",
        ),
        (
            vec!["simulate", CAR, "--inputs", i, "--substeps", "0"],
            "must be 1 to 1000",
        ),
    ] {
        let started = std::time::Instant::now();
        let (status, _, err) = servo_status(&args);
        assert_eq!(status, Some(1), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(
            started.elapsed().as_secs() < 30,
            "{args:?} took {:?}",
            started.elapsed()
        );
    }
    // A one-line model's error shows a window of its line, not the line.
    let (status, _, err) = servo_status(&["analyze", long.to_str().unwrap()]);
    assert_eq!(status, Some(1), "{err}");
    assert!(err.len() < 2000, "{} bytes of error", err.len());
    assert!(err.contains('…'), "{err}");
}

#[test]
fn options_are_validated_where_they_are_parsed() {
    let dir = scratch("options");
    let two = dir.join("two.servo");
    let one = "model A { coordinates { x } inputs { u } mass_matrix { [1] } forces { 0 } input_matrix { [1] } outputs { z = x } }\n";
    std::fs::write(&two, format!("{one}{one}")).unwrap();
    let empty = dir.join("empty.servo");
    std::fs::write(&empty, "model E {\n}\n").unwrap();
    let s = ["solve", CAR, "--traj", TRAJ, "--dt", "0.01"];
    let with = |extra: &[&'static str]| -> Vec<&str> {
        let mut v = s.to_vec();
        v.extend(extra);
        v
    };
    for (args, expected) in [
        (
            with(&["--newton-tol", "0"]),
            "must be a positive finite number",
        ),
        (
            with(&["--newton-tol", "nan"]),
            "must be a positive finite number",
        ),
        (
            with(&["--newton-tol=-1"]),
            "must be a positive finite number",
        ),
        (with(&["--newton-max-iter", "0"]), "at least one iteration"),
        (with(&["--t-end", "inf"]), "must be finite"),
        (with(&["--param", "k=1", "--param", "k=2"]), "given twice"),
        (
            vec!["analyze", CAR, "--param", "alpha=1e308*10"],
            "not a finite number",
        ),
        (
            vec![
                "analyze",
                "models/chain.servo",
                "--const",
                "f=2",
                "--const",
                "f=3",
            ],
            "given twice",
        ),
        (
            vec!["analyze", empty.to_str().unwrap()],
            "declares no coordinates and no states",
        ),
        (
            vec!["codegen", two.to_str().unwrap()],
            "a second model named `A`",
        ),
    ] {
        let (status, _, err) = servo_status(&args);
        assert_eq!(status, Some(1), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
    }
}

/// Numbers in messages are short, as written or in exponent form: `--dt 1e-300` printed a
/// 300-digit decimal, `--t-end 1e300` a 301-digit integer; `--dt inf` was "not positive",
/// a size beyond i64 "not an integer".
#[test]
fn numbers_in_messages_are_short_and_say_what_is_wrong() {
    let dir = scratch("short_numbers");
    let samples = dir.join("huge.csv");
    std::fs::write(&samples, "t,z\n0,0\n1e300,1\n5e300,1\n").unwrap();
    let at = format!("z=@{}", samples.to_str().unwrap());
    let s = |extra: &[&'static str]| -> Vec<String> {
        let mut v: Vec<String> = ["solve", CAR, "--traj", TRAJ].map(str::to_owned).to_vec();
        v.extend(extra.iter().map(|x| (*x).to_owned()));
        v
    };
    for (args, expected) in [
        (
            s(&["--dt", "1e-300"]),
            "`--dt 1e-300` from t = 0 to 2 is 2.000e300 steps",
        ),
        (
            s(&["--dt", "0.01", "--t-end", "1e300"]),
            "`--dt 0.01` from t = 0 to 1e300 is 1.000e302 steps",
        ),
        (
            s(&["--dt", "1e-5", "--t-end", "1e-300"]),
            "`--dt 1e-5` is longer than the run from t = 0 to 1e-300",
        ),
        (
            s(&["--dt", "inf"]),
            "`--dt inf`: the step size must be finite",
        ),
        (
            s(&["--dt", "nan"]),
            "`--dt NaN`: the step size must be finite",
        ),
        (
            s(&["--dt=-1e-300"]),
            "`--dt -1e-300`: the step size must be positive",
        ),
        (
            s(&["--dt", "0.01", "--newton-tol", "1e-400"]),
            "`--newton-tol 0`: the Newton tolerance must be a positive finite number",
        ),
        (
            s(&["--dt", "0.01", "--filter-tau=-1e-300"]),
            "`--filter-tau -1e-300`: the filter's time constant must be",
        ),
        (
            vec![
                "solve".into(),
                CAR.into(),
                "--traj".into(),
                at,
                "--dt".into(),
                "0.1".into(),
            ],
            "samples 1 and 2 are 1e300 apart, the mean interval 2.5e300",
        ),
        (
            [
                "analyze",
                "models/chain.servo",
                "--const",
                "f=99999999999999999999",
            ]
            .map(str::to_owned)
            .to_vec(),
            "`--const f=99999999999999999999`: `99999999999999999999` is too large: sizes must lie in 0..=10000",
        ),
        (
            [
                "analyze",
                "models/chain.servo",
                "--const",
                "f=-99999999999999999999",
            ]
            .map(str::to_owned)
            .to_vec(),
            "is too small: sizes must lie in 0..=10000",
        ),
    ] {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (status, _, err) = servo_status(&args);
        assert_eq!(status, Some(1), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(err.len() < 400, "{args:?}: {} bytes: {err}", err.len());
    }
}

/// CSV inputs as spreadsheets write them (a byte-order mark, quoted names) are read; a
/// column named twice is refused.
#[test]
fn csv_inputs_are_read_as_written_and_ambiguity_refused() {
    let dir = scratch("csv_inputs");
    let good = dir.join("good.csv");
    std::fs::write(&good, "\u{feff}\"t\",\"F\"\n0,0\n0.5,1\n1,0\n").unwrap();
    let (ok, _, err) = servo(&["simulate", CAR, "--inputs", good.to_str().unwrap()]);
    assert!(ok, "{err}");
    let twice = dir.join("twice.csv");
    std::fs::write(&twice, "t,F,F\n0,0,1\n1,0,1\n").unwrap();
    let (status, _, err) = servo_status(&["simulate", CAR, "--inputs", twice.to_str().unwrap()]);
    assert_eq!(status, Some(1), "{err}");
    assert!(err.contains("the column `F` appears twice"), "{err}");
}

/// As root, a rewritten file keeps its owner (others cannot give files away, and their own
/// files stay theirs); skipped where the test cannot chown.
#[test]
fn a_rewritten_file_keeps_its_owner() {
    let dir = scratch("owner");
    let out = dir.join("run.csv");
    std::fs::write(&out, "old").unwrap();
    if std::os::unix::fs::chown(&out, Some(4321), Some(4321)).is_err() {
        return;
    }
    let (status, _, err) = servo_status(&[
        "solve",
        CAR,
        "--traj",
        TRAJ,
        "--dt",
        "0.01",
        "--no-verify",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(status, Some(0), "{err}");
    let m = std::fs::metadata(&out).unwrap();
    assert_eq!((m.uid(), m.gid()), (4321, 4321));
}

/// SIGTERM while the CSV is being written: the temporary file goes with the process, the
/// old output stays whole. The write of 27 MB takes some milliseconds; the test watches for
/// the temporary file and sends the signal when it appears.
#[test]
fn a_signal_during_the_write_leaves_no_temporary() {
    let dir = scratch("signal");
    let out = dir.join("run.csv");
    std::fs::write(&out, "old").unwrap();
    for attempt in 0..5 {
        let mut child = servo_command()
            .args([
                "solve",
                CAR,
                "--traj",
                TRAJ,
                "--dt",
                "0.00001",
                "--no-verify",
                "--out",
            ])
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let temporary = || {
            std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .find(|n| n.contains(".tmp"))
        };
        let mut seen = false;
        while child.try_wait().unwrap().is_none() {
            if temporary().is_some() {
                terminate(child.id());
                seen = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
        let status = child.wait().unwrap();
        if !seen {
            // The write was done before the watch saw it; try again.
            std::fs::write(&out, "old").unwrap();
            assert!(attempt < 4, "the temporary file was never seen");
            continue;
        }
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(status.signal(), Some(15), "{status:?}");
        assert_eq!(temporary(), None, "the temporary file stayed");
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(
            text == "old" || text.starts_with("t,"),
            "the output is whole"
        );
        return;
    }
}

/// SIGTERM to a process, through the `kill` command (the tests do not link libc).
fn terminate(pid: u32) {
    let _ = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status();
}
