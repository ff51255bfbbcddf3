//! servo-cli: the `servo` command-line tool (DESIGN.md, "The CLI `servo`").
//!
//! `servo analyze` is implemented; `solve`, `simulate`, `codegen` and `paper` arrive with the
//! issues that build the formulations, the runtime and the paper reproduction.

mod analyze;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Inverse models of underactuated mechanical systems by servo-constraints.
#[derive(Parser)]
#[command(
    name = "servo",
    version,
    about,
    after_help = "solve, simulate, codegen and paper are not available yet."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse a model: P, realization, relative degree, DAE index, internal and zero dynamics.
    Analyze(analyze::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Analyze(args) => analyze::run(&args),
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
