//! servo-cli: the `servo` command-line tool: `analyze`, `solve`, `simulate`, `codegen` and
//! `paper` (docs/cli.md). A shell over the libraries: it parses arguments, runs the
//! servo-model pipeline and the servo-runtime integrators, and formats their results; it
//! never touches the CAS.

mod analyze;
mod checks;
mod codegen;
mod forward;
mod paper;
mod plot;
mod reference;
mod samples;
mod simulate;
mod solve;
mod stable;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Inverse models of underactuated mechanical systems by servo-constraints.
#[derive(Parser)]
#[command(name = "servo", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse a model: P, realization, relative degree, DAE index, internal and zero dynamics.
    Analyze(analyze::Args),
    /// Print the Rust code `servo_model!` generates for a model (formatted).
    Codegen(codegen::Args),
    /// Solve the inverse model for reference trajectories (CSV of DESIGN.md).
    Solve(solve::Args),
    /// Simulate the forward model under a CSV of inputs (the check of a solve).
    Simulate(simulate::Args),
    /// Reproduce the seed's tables and figures into DIR/report.md (default `results/`).
    Paper(paper::Args),
}

/// How a command that did not succeed ends: its message for stderr and its exit status.
pub enum Failure {
    /// An error the command reports itself (bad input, a failed step): exit status 1.
    Error(String),
    /// The command finished and wrote its results, but one of its own checks failed
    /// (DESIGN.md: a constraint residual or the forward simulation's tracking error above
    /// its tolerance): exit status 3.
    Check(String),
}

impl From<String> for Failure {
    fn from(message: String) -> Failure {
        Failure::Error(message)
    }
}

/// Write `text` to `path` through a temporary file in the same directory and a rename, so a
/// failure never leaves a partial file behind.
pub fn write_atomically(path: &std::path::Path, text: &str) -> Result<(), String> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    // A failed write (disk full) leaves no half-written temporary behind.
    std::fs::write(&tmp, text).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("error: cannot write {}: {e}", path.display())
    })?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("error: cannot write {}: {e}", path.display())
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(args) => analyze::run(&args).map_err(Failure::Error),
        Command::Codegen(args) => codegen::run(&args).map_err(Failure::Error),
        Command::Solve(args) => solve::run(&args),
        Command::Simulate(args) => simulate::run(&args).map_err(Failure::Error),
        Command::Paper(args) => paper::run(&args).map_err(Failure::Error),
    };
    let (message, status) = match result {
        Ok(()) => return ExitCode::SUCCESS,
        Err(Failure::Error(message)) => (message, ExitCode::FAILURE),
        Err(Failure::Check(message)) => (message, ExitCode::from(3)),
    };
    eprint!("{message}");
    if !message.ends_with('\n') {
        eprintln!();
    }
    status
}
