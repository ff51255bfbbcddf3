//! servo-derive: the `servo_model!` macro. Thin by design (STYLE.md, after serde_derive):
//! everything happens in [`servo_model::expand::expand`], an ordinary, testable function.
//!
//! ```ignore
//! servo_model::servo_model! {
//!     model MassOnCar { ... }            // the DSL of DESIGN.md
//! }
//! servo_model!(file = "models/mass_on_car.servo");   // relative to CARGO_MANIFEST_DIR
//! ```
//!
//! For `model Name`, it emits the parameter struct `Name` (with `Default`), its name and
//! size constants, `Name::ANALYSIS` (also in the type's rustdoc), `Name::SOURCE`, and one
//! type per available formulation (`NameOriginal`, `NameProjected`, `NameSubstituted`,
//! `NameForward`) implementing `servo_runtime::Dae`. Generated code names only
//! `servo_runtime::…` paths.

use proc_macro::TokenStream;

/// Compile a servo model (inline, or `file = "path.servo"`) into Rust items.
#[proc_macro]
pub fn servo_model(input: TokenStream) -> TokenStream {
    servo_model::expand::expand(input.into()).into()
}
