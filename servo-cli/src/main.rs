//! The `servo` binary: everything is in the library (`servo_cli`).

fn main() -> std::process::ExitCode {
    servo_cli::main()
}
