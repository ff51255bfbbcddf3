//! servo-cli: the `servo` command-line tool.
//!
//! It will analyse, solve, simulate and generate code for models written in the servo DSL
//! without writing Rust (`servo analyze`, `servo solve`, `servo simulate`, `servo codegen`),
//! and reproduce the seed paper's tables and figures (`servo paper`), on top of `servo-model`
//! and `servo-runtime`.
//!
//! Not implemented yet: see issues 3, 5 and 6. The binary only reports that and exits with
//! status 2.

fn main() {
    eprintln!("servo: the command-line tool is not implemented yet (see issues 3, 5 and 6)");
    std::process::exit(2);
}
