//! Every `servo` command in the shell snippets of the README and of `docs/*.md` runs, and the
//! outputs the documents show are the outputs the commands print. (Their Rust snippets are
//! doctests of the `tests` crate; `cargo test` and `.ci/run` are what runs this.)
//!
//! The snippets follow a few conventions, so that a document says what a command does and
//! this test holds it to that:
//!
//! - In a ```` ```sh ```` block, every `cargo run --release -p servo-cli -- ARGS` line (with
//!   `\` continuations joined, single quotes grouping) is run with ARGS, in a scratch
//!   directory that sees the repository's `models/` and `docs/`. It must succeed.
//! - A ```` ```sh ```` block preceded by `<!-- fails -->` demonstrates errors: each of its
//!   commands must exit with a non-zero status (an error, not a crash).
//! - A ```` ```text ```` block preceded by `<!-- stderr -->` (or `<!-- stdout -->`) is what the
//!   commands of the last shell block print on that stream, concatenated.
//! - A block preceded by `<!-- file: PATH -->` shows the file PATH (relative to the root of the
//!   repository) verbatim.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The start of a command line this test runs.
const PREFIX: &str = "cargo run --release -p servo-cli -- ";

/// A fenced code block with the HTML comment right before it, if any.
struct Block {
    /// The info string: `sh`, `text`, `rust`, …
    lang: String,
    /// The text of a `<!-- ... -->` line before the fence (blank lines between allowed).
    marker: Option<String>,
    /// The line of the opening fence (1-based), for messages.
    line: usize,
    /// The lines inside the fence.
    body: Vec<String>,
}

fn blocks(markdown: &str) -> Vec<Block> {
    let lines: Vec<&str> = markdown.lines().collect();
    let mut out = Vec::new();
    let mut marker: Option<String> = None;
    let mut i = 0;
    while i < lines.len() {
        let t = lines[i].trim();
        if let Some(lang) = t.strip_prefix("```") {
            let open = i;
            i += 1;
            let mut body = Vec::new();
            while i < lines.len() && lines[i].trim() != "```" {
                body.push(lines[i].to_owned());
                i += 1;
            }
            out.push(Block {
                lang: lang.trim().to_owned(),
                marker: marker.take(),
                line: open + 1,
                body,
            });
        } else if let Some(comment) = t.strip_prefix("<!--").and_then(|c| c.strip_suffix("-->")) {
            marker = Some(comment.trim().to_owned());
        } else if !t.is_empty() {
            marker = None;
        }
        i += 1;
    }
    out
}

/// The `cargo run --release -p servo-cli -- ARGS` lines of a shell block (continuations
/// joined), as argument lists (single quotes group).
fn commands(block: &Block) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut pending = String::new();
    for line in &block.body {
        let t = line.trim();
        pending.push_str(t.trim_end_matches('\\'));
        pending.push(' ');
        if t.ends_with('\\') {
            continue;
        }
        let cmd = std::mem::take(&mut pending);
        if let Some(rest) = cmd.trim().strip_prefix(PREFIX) {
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

/// Trailing whitespace of every line and trailing blank lines removed.
fn normalized(text: &str) -> String {
    let lines: Vec<&str> = text.lines().map(str::trim_end).collect();
    lines.join("\n").trim_end().to_owned()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A fresh scratch directory (the commands write run.csv, results/ …) that sees the
/// repository's models and documents by the relative paths the snippets use.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("servo-{name}-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    #[cfg(unix)]
    for shared in ["models", "docs"] {
        std::os::unix::fs::symlink(root().join(shared), dir.join(shared)).unwrap();
    }
    dir
}

/// Run every command of `document` (a path relative to the root) in `dir` as its markers say;
/// the problems found, and the commands run.
fn check_document(document: &str, dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(root().join(document))
        .unwrap_or_else(|e| panic!("cannot read {document}: {e}"));
    let mut problems = Vec::new();
    let mut ran = Vec::new();
    let mut last: Vec<Output> = Vec::new();
    for block in blocks(&text) {
        let at = format!("{document}:{}", block.line);
        let marker = block.marker.as_deref().unwrap_or("");
        if let Some(path) = marker.strip_prefix("file:") {
            let path = path.trim();
            match std::fs::read_to_string(root().join(path)) {
                Ok(file) if normalized(&file) == normalized(&block.body.join("\n")) => {}
                Ok(_) => problems.push(format!("{at}: the block differs from {path}")),
                Err(e) => problems.push(format!("{at}: cannot read {path}: {e}")),
            }
            continue;
        }
        if block.lang == "sh" {
            let fails = marker == "fails";
            last.clear();
            for args in commands(&block) {
                let out = Command::new(env!("CARGO_BIN_EXE_servo"))
                    .args(&args)
                    .current_dir(dir)
                    .output()
                    .unwrap();
                let stderr = String::from_utf8_lossy(&out.stderr);
                let shown = format!("servo {}", args.join(" "));
                if fails {
                    // An error is an exit status of its own (1, or 2 for usage), not a crash.
                    if out.status.success() || out.status.code().is_none() {
                        problems.push(format!("{at}: `{shown}` should fail: {:?}", out.status));
                    } else if stderr.contains("panicked") {
                        problems.push(format!("{at}: `{shown}` panicked: {stderr}"));
                    }
                } else if !out.status.success() {
                    problems.push(format!("{at}: `{shown}` failed: {stderr}"));
                }
                ran.push(args);
                last.push(out);
            }
            continue;
        }
        let stream: fn(&Output) -> Vec<u8> = match marker {
            "stderr" => |o| o.stderr.clone(),
            "stdout" => |o| o.stdout.clone(),
            _ => continue,
        };
        if last.is_empty() {
            problems.push(format!(
                "{at}: `<!-- {marker} -->` without commands before it"
            ));
            continue;
        }
        let printed: Vec<u8> = last.iter().flat_map(stream).collect();
        let printed = normalized(&String::from_utf8_lossy(&printed));
        let shown = normalized(&block.body.join("\n"));
        if printed != shown {
            problems.push(format!(
                "{at}: the commands print on {marker}:\n{printed}\n--- but the document shows:\n{shown}"
            ));
        }
    }
    (problems, ran)
}

#[test]
fn readme_commands_run() {
    let dir = scratch("readme");
    #[cfg(not(unix))]
    return;
    let (problems, commands) = check_document("README.md", &dir);
    assert!(problems.is_empty(), "{}", problems.join("\n\n"));
    let verbs: Vec<&str> = commands.iter().map(|c| c[0].as_str()).collect();
    for verb in ["analyze", "solve", "simulate", "codegen", "paper"] {
        assert!(
            verbs.contains(&verb),
            "the README shows `servo {verb}`: {verbs:?}"
        );
    }
    assert!(dir.join("results/report.md").exists());
    assert!(dir.join("run.svg").exists() && dir.join("sim.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// The user documentation: docs/README.md links every document, and each one's commands run
/// and print what it shows.
#[test]
fn docs_commands_run() {
    let docs = root().join("docs");
    let mut documents: Vec<String> = std::fs::read_dir(&docs)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", docs.display()))
        .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.ends_with(".md"))
        .collect();
    documents.sort();
    for required in ["README.md", "cli.md", "dsl.md", "macro.md", "runtime.md"] {
        assert!(
            documents.iter().any(|d| d == required),
            "docs/{required} is missing"
        );
    }
    let index = std::fs::read_to_string(docs.join("README.md")).unwrap();
    let mut problems = Vec::new();
    for document in &documents {
        if document != "README.md" && !index.contains(&format!("]({document})")) {
            problems.push(format!("docs/README.md does not link {document}"));
        }
    }
    #[cfg(not(unix))]
    return;
    for document in &documents {
        let dir = scratch(&format!("docs-{}", document.trim_end_matches(".md")));
        let (found, _) = check_document(&format!("docs/{document}"), &dir);
        problems.extend(found);
        std::fs::remove_dir_all(&dir).ok();
    }
    assert!(problems.is_empty(), "{}", problems.join("\n\n"));
}
