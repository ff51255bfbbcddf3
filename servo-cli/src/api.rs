//! The commands in-process, for the Python package (`servo-py`): the same code the binary
//! runs, so the results equal the CLI's to the last printed digit, with the model's text
//! given directly (a source string, not only a file) and the results returned instead of
//! written. Notes and warnings still go to stderr, as the CLI's do.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::Parser;

use crate::input::Source;
use crate::{Cli, Command, Failure};

/// The figures a solve's summary prints (`largest constraint residual …`, `largest Newton
/// residual …`, `tracks z_d within …`), as numbers.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Checks {
    /// The largest constraint residual over the rows (servo- and geometric constraints).
    pub constraint_residual: Option<f64>,
    /// The largest Newton residual max |F_i| of an accepted step.
    pub newton_residual: Option<f64>,
    /// The forward simulation's largest tracking error |z − z_d| (`None` without it).
    pub tracking_error: Option<f64>,
}

thread_local! {
    /// The checks of the command running on this thread (see [`record`]).
    static CHECKS: std::cell::Cell<Checks> = const {
        std::cell::Cell::new(Checks {
            constraint_residual: None,
            newton_residual: None,
            tracking_error: None,
        })
    };
}

/// Note a figure of the running command's checks (solve, verify call it).
pub(crate) fn record(update: impl FnOnce(&mut Checks)) {
    CHECKS.with(|c| {
        let mut v = c.get();
        update(&mut v);
        c.set(v);
    });
}

/// How a command ended: DESIGN.md's exit status, the message it printed on failure, and what
/// it wrote (the CSV, the JSON, the code).
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// 0 success, 1 an error, 2 a usage error, 3 a finished solve whose checks failed.
    pub status: u8,
    /// The message on failure (the CLI's stderr text), empty on success.
    pub message: String,
    /// The command's result: the CSV of `solve` and `simulate`, the code of `codegen`, the
    /// JSON of `analyze --json` (empty where nothing was written).
    pub output: String,
    /// A solve's checks, as numbers.
    pub checks: Checks,
}

/// Unique names for the temporary outputs of concurrent calls.
static CALLS: AtomicUsize = AtomicUsize::new(0);

/// Run `servo COMMAND MODEL OPTIONS…` in-process. `model` is the file, or with `source` the
/// name messages show for the text given. The command's output is returned, never written
/// where the options would not write it: `solve`, `simulate` and `codegen` write to a
/// temporary file read back and removed.
pub fn run(command: &str, model: &str, source: Option<&str>, options: &[String]) -> Outcome {
    let dir = std::env::temp_dir().join(format!(
        "servo-api-{}-{}",
        std::process::id(),
        CALLS.fetch_add(1, Ordering::SeqCst)
    ));
    let out = dir.join("output");
    let mut argv: Vec<String> = vec!["servo".into(), command.into(), model.into()];
    argv.extend(options.iter().cloned());
    match command {
        "solve" | "simulate" => argv.extend(["--out".into(), out.display().to_string()]),
        "codegen" => argv.extend(["-o".into(), out.display().to_string()]),
        _ => {}
    }
    let cli = match Cli::try_parse_from(&argv) {
        Ok(c) => c,
        Err(e) => {
            return Outcome {
                status: 2,
                message: e.to_string(),
                output: String::new(),
                checks: Checks::default(),
            };
        }
    };
    let given = source.map(|text| Source {
        name: model.to_owned(),
        text: text.to_owned(),
    });
    if let Err(e) = std::fs::create_dir_all(&dir) {
        return Outcome {
            status: 1,
            message: format!("error: cannot create {}: {e}", dir.display()),
            output: String::new(),
            checks: Checks::default(),
        };
    }
    let mut text = None;
    CHECKS.with(|c| c.set(Checks::default()));
    let result = match cli.command {
        Command::Analyze(mut a) => {
            a.source = given;
            crate::analyze::analysis_text(&a)
                .map(|t| text = Some(t))
                .map_err(Failure::Error)
        }
        Command::Solve(mut a) => {
            a.source = given;
            crate::solve::run(&a)
        }
        Command::Simulate(mut a) => {
            a.source = given;
            crate::simulate::run(&a).map_err(Failure::Error)
        }
        Command::Codegen(mut a) => {
            a.source = given;
            crate::codegen::run(&a).map_err(Failure::Error)
        }
        Command::Paper(_) => Err(Failure::Error(
            "error: `paper` is not available in-process".to_owned(),
        )),
    };
    let output = text.unwrap_or_else(|| std::fs::read_to_string(&out).unwrap_or_default());
    let _ = std::fs::remove_dir_all(&dir);
    let (status, message) = match result {
        Ok(()) => (0, String::new()),
        Err(Failure::Error(m)) => (1, m),
        Err(Failure::Check(m)) => (3, m),
    };
    Outcome {
        status,
        message,
        output,
        checks: CHECKS.with(|c| c.get()),
    }
}

/// A path for a samples file of the Python package's sampled references: a fresh
/// temporary directory's file `name`, which the caller writes and removes.
pub fn scratch_file(name: &str) -> PathBuf {
    std::env::temp_dir()
        .join(format!(
            "servo-api-{}-{}",
            std::process::id(),
            CALLS.fetch_add(1, Ordering::SeqCst)
        ))
        .join(name)
}
