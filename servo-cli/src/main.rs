//! servo-cli: the `servo` command-line tool: `analyze`, `solve`, `simulate`, `codegen` and
//! `paper` (docs/cli.md). A shell over the libraries: it parses arguments, runs the
//! servo-model pipeline and the servo-runtime integrators, and formats their results; it
//! never touches the CAS.

mod analyze;
mod codegen;
mod forward;
mod paper;
mod plot;
mod simulate;
mod solve;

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
        Command::Analyze(args) => analyze::run(&args),
        Command::Codegen(args) => codegen::run(&args),
        Command::Solve(args) => solve::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Paper(args) => paper::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprint!("{message}");
            if !message.ends_with('\n') {
                eprintln!();
            }
            ExitCode::FAILURE
        }
    }
}
