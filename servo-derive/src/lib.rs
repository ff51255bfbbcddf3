//! servo-derive: the `servo_model!` macro. Thin by design (STYLE.md, after serde_derive):
//! everything happens in [`servo_model::expand::expand`], an ordinary, testable function.
//!
//! ```ignore
//! servo_derive::servo_model! {
//!     model MassOnCar { ... }            // the DSL (docs/dsl.md)
//! }
//! // A file, relative to CARGO_MANIFEST_DIR, optionally with sizes and another type name:
//! servo_derive::servo_model!(file = "models/chain.servo", const f = 16, name = ChainF16);
//! ```
//!
//! For `model Name`, it emits the parameter struct `Name` (with `Default`), its name and
//! size constants, `Name::ANALYSIS` (also in the type's rustdoc), `Name::SOURCE`, and one
//! type per available formulation (`NameOriginal`, `NameProjected`, `NameSubstituted`,
//! `NameIndex1` (the extended index-1 form, at the default parameters), `NameForward`)
//! implementing `servo_runtime::Dae`. Generated code names only `servo_runtime::…` paths.
//! Everything it emits and its options are documented in docs/macro.md.

use proc_macro::TokenStream;

/// Compile a servo model (inline, or `file = "path.servo"`) into Rust items.
#[proc_macro]
pub fn servo_model(input: TokenStream) -> TokenStream {
    servo_model::expand::expand(input.into()).into()
}
