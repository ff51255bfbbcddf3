//! Compile-fail cases for `servo_model!` in a real crate: what only rustc can show. Each DSL
//! error class is a case of `docs/examples/errors/`, checked through the CLI and through the
//! macro's expansion (`servo-cli/tests/dsl_errors.rs`); here are only
//!
//! - `cascade/`: a broken model's stand-in items, so that its uses in the crate add no errors;
//! - `file/`: the file form's argument errors, a missing file, an error inside the file;
//! - `multiple/`: a good and a bad model in one invocation, two errors in one model;
//! - `spans/`: a few DSL errors as rustc renders them: at a keyword (`missing_semicolon`),
//!   over a bracket group (`mass_matrix_row_too_short`), at the first token of an expression
//!   (`input_coefficient_velocity`), with non-ASCII text (`let_cycle_through_two_lets`).
//!
//! Each case has the compiler's output in `<case>.stderr` (regenerate with
//! `TRYBUILD=overwrite cargo test -p tests --test ui`, then read every changed `.stderr`: the
//! caret must sit under the offending token).
//!
//! `file = "..."` cases: trybuild does not compile a case in this crate but in a generated one,
//! `<target dir>/tests/trybuild/tests/`, and that is the `CARGO_MANIFEST_DIR` the macro sees. So
//! that `file = "tests/ui/file/x.servo"` means what it would mean in this crate (a path relative
//! to this crate's manifest), the `.servo` files under `tests/ui/` are mirrored to the same
//! relative paths in the generated crate before trybuild runs.

use std::path::{Path, PathBuf};

#[test]
fn ui() {
    mirror_model_files_into_trybuild_crate();
    trybuild::TestCases::new().compile_fail("tests/ui/*/*.rs");
}

/// Copy every `tests/ui/*/*.servo` to `<target dir>/tests/trybuild/<crate name>/tests/ui/...`,
/// the directory trybuild builds the cases in (its `CARGO_MANIFEST_DIR`).
fn mirror_model_files_into_trybuild_crate() {
    let manifest_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let generated = target_directory()
        .join("tests")
        .join("trybuild")
        .join(env!("CARGO_PKG_NAME"));
    let ui = manifest_dir.join("tests").join("ui");
    let topics = std::fs::read_dir(&ui).unwrap_or_else(|e| panic!("{}: {e}", ui.display()));
    for topic in topics {
        let topic = topic.expect("directory entry").path();
        if !topic.is_dir() {
            continue;
        }
        let entries =
            std::fs::read_dir(&topic).unwrap_or_else(|e| panic!("{}: {e}", topic.display()));
        for entry in entries {
            let file = entry.expect("directory entry").path();
            if file.extension().is_none_or(|e| e != "servo") {
                continue;
            }
            let relative = file.strip_prefix(manifest_dir).expect("under the crate");
            let copy = generated.join(relative);
            std::fs::create_dir_all(copy.parent().expect("a parent directory"))
                .unwrap_or_else(|e| panic!("{}: {e}", copy.display()));
            std::fs::copy(&file, &copy).unwrap_or_else(|e| {
                panic!("copying {} to {}: {e}", file.display(), copy.display())
            });
        }
    }
}

/// The workspace's target directory as trybuild finds it (`cargo metadata`), so that a
/// `CARGO_TARGET_DIR` or `build.target-dir` setting is honoured.
fn target_directory() -> PathBuf {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let output = std::process::Command::new(cargo)
        .args(["metadata", "--no-deps", "--format-version=1"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("running `cargo metadata`");
    assert!(
        output.status.success(),
        "`cargo metadata` failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let metadata: serde_json::Value =
        serde_json::from_slice(&output.stdout).expect("`cargo metadata` prints JSON");
    let dir = metadata["target_directory"]
        .as_str()
        .expect("`target_directory` in `cargo metadata`");
    PathBuf::from(dir)
}
