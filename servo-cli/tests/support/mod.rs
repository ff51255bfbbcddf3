//! Helpers shared by the `servo` CLI integration tests (`mod support;` in each test file).

// Every test file compiles its own copy of this module and uses only some of the helpers.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// Runs the built `servo` binary from the workspace root (so `models/…` paths resolve) and
/// returns (success, stdout, stderr).
pub fn servo(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_servo"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("run servo");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs the built `servo` binary like [`servo`] and returns (exit status, stdout, stderr):
/// for the statuses DESIGN.md gives a meaning (1 an error, 3 a failed check of a finished
/// solve).
pub fn servo_status(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_servo"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
        .output()
        .expect("run servo");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `servo` with `args`, asserts that it succeeds, and parses its stdout as JSON.
pub fn json(args: &[&str]) -> serde_json::Value {
    let (ok, stdout, stderr) = servo(args);
    assert!(ok, "servo {args:?} failed: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {stdout}"))
}

/// A per-test path under the temp directory, unique to this test binary, `name` and process,
/// removed if a stale one exists but not created (for commands that create it themselves).
pub fn scratch_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "servo-{}-{name}-{}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A fresh, empty scratch directory of its own per test (see [`scratch_path`]).
pub fn scratch(name: &str) -> PathBuf {
    let dir = scratch_path(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A CSV as written by `servo solve`: the header, then every row's numbers (a field that is
/// not a number is NaN).
pub fn rows(csv: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = csv.lines();
    let header = lines
        .next()
        .unwrap_or_default()
        .split(',')
        .map(str::to_owned)
        .collect();
    let data = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, data)
}
