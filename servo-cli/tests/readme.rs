//! Every `servo` command in the README's shell snippets runs and succeeds (the README's Rust
//! snippets are doctests of the `tests` crate; `cargo test` and `.ci/run` are what runs this).

use std::process::Command;

/// The README's `cargo run --release -p servo-cli -- ARGS` lines (continuations joined), as
/// argument lists (single quotes group).
fn servo_commands(readme: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in readme.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = t == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        pending.push_str(t.trim_end_matches('\\'));
        pending.push(' ');
        if t.ends_with('\\') {
            continue;
        }
        let cmd = std::mem::take(&mut pending);
        if let Some(rest) = cmd
            .trim()
            .strip_prefix("cargo run --release -p servo-cli -- ")
        {
            out.push(split(rest));
        }
    }
    out
}

fn split(s: &str) -> Vec<String> {
    let mut args = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    for c in s.chars() {
        match c {
            '\'' => quoted = !quoted,
            ' ' if !quoted => {
                if !cur.is_empty() {
                    args.push(std::mem::take(&mut cur));
                }
            }
            _ => cur.push(c),
        }
    }
    if !cur.is_empty() {
        args.push(cur);
    }
    args
}

#[test]
fn readme_commands_run() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let readme = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
    let commands = servo_commands(&readme);
    let verbs: Vec<&str> = commands.iter().map(|c| c[0].as_str()).collect();
    for verb in ["analyze", "solve", "simulate", "codegen", "paper"] {
        assert!(
            verbs.contains(&verb),
            "the README shows `servo {verb}`: {verbs:?}"
        );
    }
    // In a scratch directory (the commands write run.csv, results/ …) that sees the models.
    let dir = std::env::temp_dir().join(format!("servo-readme-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(format!("{root}/models"), dir.join("models")).unwrap();
    #[cfg(not(unix))]
    return;
    for args in &commands {
        let out = Command::new(env!("CARGO_BIN_EXE_servo"))
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "servo {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(dir.join("results/report.md").exists());
    assert!(dir.join("run.svg").exists() && dir.join("sim.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}
