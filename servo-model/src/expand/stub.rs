//! Stand-in items for a model the macro could not compile.
//!
//! Next to its spanned `compile_error!`, `servo_model!` still defines the model's names —
//! the parameter struct with the fields it could read, the formulation types with the
//! generated API and `servo_runtime::Dae` — so the user's code that uses them type-checks
//! and the one real error is all the user sees (thiserror's fallback emission, STYLE.md).
//! The crate does not build, so none of this ever runs.

use proc_macro2::{Ident, TokenStream, TokenTree};
use quote::{format_ident, quote};
use servo_runtime::FormulationKind;

use crate::front::ast::{ModelAst, SectionKind};

/// The stand-ins for `model`'s name and parameters (as far as they parsed).
pub fn for_ast(model: &ModelAst, name: Option<&str>) -> TokenStream {
    if name.is_none() && crate::front::is_rust_keyword(&model.name.to_string()) {
        // No stand-in can be named so; the model's own error is all there is.
        return TokenStream::new();
    }
    let mut params = Vec::new();
    for s in &model.sections {
        if let SectionKind::Parameters(bindings) = &s.kind {
            // A keyword is refused as a parameter name: it cannot be a stand-in's field.
            params.extend(
                bindings
                    .iter()
                    .map(|b| b.name.clone())
                    .filter(|n| !crate::front::is_rust_keyword(&n.to_string())),
            );
        }
    }
    let name = match name {
        Some(n) => format_ident!("{}", n),
        None => model.name.clone(),
    };
    items(&name, &params)
}

/// The stand-ins for the models named in tokens that did not parse (`model Name {` found
/// by a scan of the top level).
pub fn for_tokens(input: &TokenStream) -> TokenStream {
    let toks: Vec<TokenTree> = input.clone().into_iter().collect();
    let mut out = TokenStream::new();
    for w in toks.windows(2) {
        if let (TokenTree::Ident(k), TokenTree::Ident(name)) = (&w[0], &w[1])
            && k == "model"
        {
            out.extend(items(name, &[]));
        }
    }
    out
}

/// The stand-ins for a model called `name` with these parameters.
pub fn named(name: &str, params: &[&str]) -> TokenStream {
    let params: Vec<Ident> = params.iter().map(|p| format_ident!("{}", p)).collect();
    items(&format_ident!("{}", name), &params)
}

fn items(name: &Ident, params: &[Ident]) -> TokenStream {
    let mut forms = TokenStream::new();
    let mut ctors = TokenStream::new();
    for kind in FormulationKind::ALL {
        let ty = format_ident!("{}{}", name, crate::front::formulation_type_suffix(kind));
        let ctor = format_ident!("{}", kind.as_str());
        forms.extend(form(&ty, name));
        // The extended form exists at the default parameters only (`Option`).
        ctors.extend(if kind == FormulationKind::Extended {
            quote! { pub fn #ctor(self) -> ::core::option::Option<#ty> { ::core::option::Option::None } }
        } else {
            quote! { pub fn #ctor(self) -> #ty { #ty { params: self } } }
        });
    }
    quote! {
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        #[allow(non_snake_case, non_camel_case_types, dead_code)]
        pub struct #name { #( pub #params: f64, )* }

        #[allow(non_snake_case, dead_code)]
        impl #name {
            pub const COORDINATES: &'static [&'static str] = &[];
            pub const STATES: &'static [&'static str] = &[];
            pub const INPUTS: &'static [&'static str] = &[];
            pub const OUTPUTS: &'static [&'static str] = &[];
            pub const MULTIPLIERS: usize = 0;
            pub const SOURCE: &'static str = "";
            pub const ANALYSIS: ::servo_runtime::ModelAnalysis = ::servo_runtime::ModelAnalysis {
                p: &[],
                p_rank: 0,
                realization: ::servo_runtime::Realization::Tangential,
                relative_degree: ::core::option::Option::None,
                dae_index: 0,
                internal_dynamics_dim: 0,
                flat: true,
                minimum_phase: ::core::option::Option::None,
            };
            #ctors
        }

        #forms
    }
}

fn form(ty: &Ident, model: &Ident) -> TokenStream {
    quote! {
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[allow(non_camel_case_types, dead_code)]
        pub struct #ty { params: #model }

        #[allow(non_snake_case, dead_code, unused_variables)]
        impl #ty {
            pub const N: usize = 0;
            pub const KNOWN: usize = 0;
            pub const UNKNOWNS: [&'static str; 0] = [];
            pub const KNOWN_NAMES: [&'static str; 0] = [];
            pub const DIFFERENTIAL: [bool; 0] = [];
            pub const REFERENCE_ORDERS: &'static [usize] = &[];
            pub const SPARSITY_DW: [(u16, u16); 0] = [];
            pub const SPARSITY_DWDOT: [(u16, u16); 0] = [];
            pub const JACOBIAN_IS_CONSTANT: bool = true;
            pub fn new(params: #model) -> Self { #ty { params } }
            pub fn params(&self) -> &#model { &self.params }
            pub fn set_params(&mut self, params: #model) { self.params = params; }
            pub fn eval_invariants(params: &#model) -> [f64; 0] { [] }
            pub fn eval_residual(&self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]) {}
            pub fn eval_jacobian_values(&self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], dwv: &mut [f64], dwdv: &mut [f64]) {}
            pub fn eval_jacobians(&self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], dw: &mut [f64], dwdot: &mut [f64]) {}
        }

        #[allow(unused_variables)]
        impl ::servo_runtime::Dae for #ty {
            fn dimension(&self) -> usize { 0 }
            fn known_len(&self) -> usize { 0 }
            fn kind(&self) -> ::servo_runtime::FormulationKind { ::servo_runtime::FormulationKind::Original }
            fn differential(&self) -> &[bool] { &[] }
            fn unknown_name(&self, i: usize) -> &str { "" }
            fn reference_orders(&self) -> &[usize] { &[] }
            fn jacobian_is_constant(&self) -> bool { true }
            fn sparsity(&self) -> ::servo_runtime::Sparsity<'_> {
                ::servo_runtime::Sparsity { dw: &[], dwdot: &[] }
            }
            fn residual(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]) {}
            fn jacobians(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], dw: &mut [f64], dwdot: &mut [f64]) {}
        }
    }
}
