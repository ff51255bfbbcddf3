//! servo-cli: the `servo` command-line tool: `analyze`, `solve`, `simulate`, `codegen` and
//! `paper` (docs/cli.md), as a library: the binary (`src/main.rs`) calls [`main`], and the
//! Python package (`servo-py`) runs the same commands in-process through [`api`]. A shell over the libraries: it parses arguments, runs the
//! servo-model pipeline and the servo-runtime integrators, and formats their results; it
//! never touches the CAS.

// stderr carries notes, warnings and the summary. With stderr closed (`servo paper 2>&1 |
// head -1`) there is nobody to tell, and the standard macros would panic (exit status 101)
// in the middle of a run that can still finish its files: these write and ignore errors.
// Defined before the modules, they replace the standard ones in all of them.
macro_rules! eprintln {
    () => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr());
    }};
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

macro_rules! eprint {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr(), $($arg)*);
    }};
}

mod analyze;
pub mod api;
mod checks;
mod codegen;
mod forward;
pub mod input;
mod output;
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
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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

/// The `servo` command: parse the arguments, run, print the failure, the exit status.
pub fn main() -> ExitCode {
    output::install_signal_cleanup();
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
    // An empty message is a quiet end (`output::QUIET`: the reader of stdout went away).
    if !message.is_empty() {
        eprint!("{message}");
        if !message.ends_with('\n') {
            eprintln!();
        }
    }
    status
}
