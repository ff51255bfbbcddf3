//! tests: cross-crate integration tests for servo.
//!
//! This library is empty on purpose; the crate holds test targets only:
//!
//! - `tests/ui.rs`: the trybuild compile-fail suite of `servo_model!`, for what only rustc can
//!   show: the stand-ins that keep a broken model's uses quiet (`tests/ui/cascade/`), the file
//!   form's argument errors (`tests/ui/file/`), several models and mistakes in one invocation
//!   (`tests/ui/multiple/`), and DSL errors as rustc renders their spans (`tests/ui/spans/`:
//!   a few classic ones, and every class of points, bodies, gravity, `der(expr)` and the
//!   unreached output), each with the expected compiler output in `<case>.stderr`.
//!   Regenerate with `TRYBUILD=overwrite cargo test -p tests --test ui` and read every changed
//!   `.stderr`. Model files loaded with `file = "..."` live next to their case
//!   (`tests/ui/file/*.servo`) and are mirrored into trybuild's generated crate, whose
//!   `CARGO_MANIFEST_DIR` is what the macro resolves the path against. Every DSL error class
//!   itself is a case of `docs/examples/errors/`, checked through the CLI and through the
//!   macro's expansion by `servo-cli/tests/dsl_errors.rs`.
//!
//! Its one normal dependency, `servo-link-check` with `workspace-build`, is not for the tests:
//! it keeps workspace-wide builds compiling (see link-check/src/lib.rs).
//!
//! The Rust snippets of the README, of docs/runtime.md and of docs/macro.md are doctests of
//! this crate (`cargo test -p tests --doc`), and `servo-cli/tests/readme.rs` runs the `servo`
//! commands of the README and of every docs/*.md.

// The README's Rust snippets are compiled and run as doctests of this crate.
#[doc = include_str!("../../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;

// So are those of the user documentation that show Rust: the runtime guide and the macro.
#[doc = include_str!("../../docs/runtime.md")]
#[cfg(doctest)]
pub struct RuntimeGuideDoctests;

#[doc = include_str!("../../docs/macro.md")]
#[cfg(doctest)]
pub struct MacroDoctests;
