//! Rust emission: a model's formulations as straight-line, allocation-free code on
//! `servo_runtime` (the `servo_model!` macro and `servo codegen`).
//!
//! Each formulation becomes a type holding the parameter struct and implementing
//! `servo_runtime::Dae`. Its bodies are servo-cas [`Program`]s rendered one instruction per
//! `let`: operands are inputs, constants or earlier temporaries, so no expression nests
//! deeper than one operator or wider than [`Program::MAX_WIDTH`] operands, whatever the
//! model's size (rustc overflows its stack on deep or wide expressions otherwise).

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};
use servo_cas::{Func, Op, Operand, Program};
use servo_runtime::{FormulationKind, OwnedPlan, Realization};

use super::compiled::Compiled;
use crate::analysis::Analysis;
use crate::model::Model;

/// The items for one model: parameter struct, constants, `analysis`, and one type per
/// `compiled` formulation. `source` is the model's text (kept as a constant).
pub fn emit(
    model: &Model,
    analysis: &Analysis,
    compiled: &[Compiled],
    source: &str,
) -> TokenStream {
    let name = format_ident!("{}", model.name());
    let params: Vec<Ident> = model
        .parameters()
        .iter()
        .map(|p| format_ident!("{}", p.name))
        .collect();
    let defaults: Vec<Literal> = model
        .parameter_numbers()
        .into_iter()
        .map(Literal::f64_suffixed)
        .collect();
    let param_docs: Vec<String> = model
        .parameters()
        .iter()
        .map(|p| format!("`{}`, default `{}`.", p.name, model.cas().print(p.value)))
        .collect();
    let coordinates = model.names(model.coordinates());
    let states = model.names(model.states());
    let inputs = model.names(model.inputs());
    let outputs = model.output_names();
    let multipliers = model.multipliers().len();
    let mut doc = model.doc().join("\n");
    doc.push_str("\n\n# Analysis at the default parameters\n\n```text\n");
    doc.push_str(&crate::report::text_report(analysis));
    doc.push_str("```\n");
    let analysis_const = analysis_tokens(analysis);
    let mut form_items = Vec::new();
    let mut constructors = Vec::new();
    for c in compiled {
        let (ty, ctor) = formulation_type(c, &name, &params);
        form_items.push(ty);
        constructors.push(ctor);
    }
    let sizes = model.consts().iter().map(|(n, v)| {
        let id = format_ident!("{}", n.to_uppercase());
        let v = *v as usize;
        quote! { pub const #id: usize = #v; }
    });
    quote! {
        #[doc = #doc]
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[allow(non_snake_case, non_camel_case_types)]
        pub struct #name {
            #( #[doc = #param_docs] pub #params: f64, )*
        }

        impl ::core::default::Default for #name {
            fn default() -> Self {
                #name { #( #params: #defaults, )* }
            }
        }

        #[allow(non_snake_case, dead_code)]
        impl #name {
            /// Coordinate names, in the order of the unknowns.
            pub const COORDINATES: &'static [&'static str] = &[#(#coordinates),*];
            /// First-order state names.
            pub const STATES: &'static [&'static str] = &[#(#states),*];
            /// Input names.
            pub const INPUTS: &'static [&'static str] = &[#(#inputs),*];
            /// Output names.
            pub const OUTPUTS: &'static [&'static str] = &[#(#outputs),*];
            /// Number of Lagrange multipliers.
            pub const MULTIPLIERS: usize = #multipliers;
            #( #sizes )*
            /// The analysis at the default parameters (see the type's documentation).
            pub const ANALYSIS: ::servo_runtime::ModelAnalysis = #analysis_const;
            /// The model's source text, to redo the analysis at other parameters.
            pub const SOURCE: &'static str = #source;
            #( #constructors )*
        }

        #( #form_items )*
    }
}

fn analysis_tokens(a: &Analysis) -> TokenStream {
    let rows = crate::report::p_entries(a)
        .into_iter()
        .map(|r| quote! { &[#(#r),*] });
    let p_rank = a.p_rank;
    let realization = match a.realization {
        Realization::Orthogonal => quote! { ::servo_runtime::Realization::Orthogonal },
        Realization::Mixed => quote! { ::servo_runtime::Realization::Mixed },
        Realization::Tangential => quote! { ::servo_runtime::Realization::Tangential },
    };
    let rd = match &a.relative_degree {
        Some(r) => quote! { ::core::option::Option::Some(&[#(#r),*]) },
        None => quote! { ::core::option::Option::None },
    };
    let index = a.dae_index;
    let internal = a.internal_dynamics_dim;
    let flat = a.flat;
    let mp = match a.minimum_phase {
        Some(b) => quote! { ::core::option::Option::Some(#b) },
        None => quote! { ::core::option::Option::None },
    };
    quote! {
        ::servo_runtime::ModelAnalysis {
            p: &[#(#rows),*],
            p_rank: #p_rank,
            realization: #realization,
            relative_degree: #rd,
            dae_index: #index,
            internal_dynamics_dim: #internal,
            flat: #flat,
            minimum_phase: #mp,
        }
    }
}

/// The names of one formulation's items: its type (`MassOnCarOriginal`), its constructor
/// on the parameter struct (`original`), and its `FormulationKind` variant.
fn names(c: &Compiled, model_name: &Ident) -> (Ident, Ident, Ident) {
    let suffix = crate::front::formulation_type_suffix(c.kind);
    let variant = match c.kind {
        FormulationKind::Extended => "Extended",
        _ => suffix,
    };
    (
        format_ident!("{}{}", model_name, suffix),
        format_ident!("{}", c.kind.as_str()),
        format_ident!("{}", variant),
    )
}

/// The rendered bodies of one formulation's programs.
struct Bodies {
    invariants: TokenStream,
    invariants_doc: String,
    residual: TokenStream,
    /// The Jacobians' pattern entries, in pattern order.
    values: TokenStream,
    /// The dense Jacobians.
    jacobians: TokenStream,
    /// `#[inline]`, or `#[inline(never)]` for a large body.
    inline_residual: TokenStream,
    inline_jacobian: TokenStream,
}

impl Bodies {
    fn new(c: &Compiled, params: &[Ident]) -> Bodies {
        let n = c.dimension();
        let sources = input_sources(c, params);
        let invariant_sources: Vec<(Ident, TokenStream)> = sources[..params.len()]
            .iter()
            .zip(params)
            .map(|((id, _), p)| (id.clone(), quote! { params.#p }))
            .collect();
        let invariants = render(&c.invariants, &invariant_sources, |i| {
            let i = Literal::usize_unsuffixed(i);
            quote! { out[#i] }
        });
        let invariants_doc = if c.invariant_text.is_empty() {
            "None: no subexpression of the bodies reads only parameters.".to_owned()
        } else {
            let list: Vec<String> = c
                .invariant_text
                .iter()
                .enumerate()
                .map(|(i, e)| format!("{i}. `{e}`"))
                .collect();
            format!(
                "The subexpressions of the bodies that read only parameters, evaluated once \
                 per parameter set:\n\n{}",
                list.join("\n")
            )
        };
        let residual = render(&c.residual, &sources, |i| {
            let i = Literal::usize_unsuffixed(i);
            quote! { f[#i] }
        });
        let ndw = c.dw_pattern.len();
        let values = render(&c.jacobian, &sources, |i| {
            if i < ndw {
                let at = Literal::usize_unsuffixed(i);
                quote! { dwv[#at] }
            } else {
                let at = Literal::usize_unsuffixed(i - ndw);
                quote! { dwdv[#at] }
            }
        });
        let jacobians = render(&c.jacobian, &sources, |i| {
            if i < ndw {
                let (r, col) = c.dw_pattern[i];
                let at = Literal::usize_unsuffixed(r as usize * n + col as usize);
                quote! { dw[#at] }
            } else {
                let (r, col) = c.dwdot_pattern[i - ndw];
                let at = Literal::usize_unsuffixed(r as usize * n + col as usize);
                quote! { dwdot[#at] }
            }
        });
        // Large bodies are kept out of line: inlined into every monomorphized integrator
        // path they multiply the code LLVM optimizes (release builds of big models took
        // minutes).
        let inline = |p: &Program| {
            if p.len() > 200 {
                quote! { #[inline(never)] }
            } else {
                quote! { #[inline] }
            }
        };
        Bodies {
            invariants,
            invariants_doc,
            residual,
            values,
            jacobians,
            inline_residual: inline(&c.residual),
            inline_jacobian: inline(&c.jacobian),
        }
    }
}

/// The sparse Newton plan as constants (`None` for dense LU).
fn plan_tokens(plan: Option<&OwnedPlan>) -> TokenStream {
    let Some(p) = plan else {
        return quote! { ::core::option::Option::None };
    };
    let (rp, cp, ptr, cols, diag, dwp, dwdp) = (
        &p.row_perm,
        &p.col_perm,
        &p.row_ptr,
        &p.cols,
        &p.diag,
        &p.dw_pos,
        &p.dwdot_pos,
    );
    let (lr, lc, lp, lq, ld, ldw, ldd) = (
        rp.len(),
        cp.len(),
        ptr.len(),
        cols.len(),
        diag.len(),
        dwp.len(),
        dwdp.len(),
    );
    quote! {
        ::core::option::Option::Some({
            const ROW_PERM: [u16; #lr] = [#(#rp),*];
            const COL_PERM: [u16; #lc] = [#(#cp),*];
            const ROW_PTR: [u32; #lp] = [#(#ptr),*];
            const COLS: [u16; #lq] = [#(#cols),*];
            const DIAG: [u32; #ld] = [#(#diag),*];
            const DW_POS: [u32; #ldw] = [#(#dwp),*];
            const DWDOT_POS: [u32; #ldd] = [#(#dwdp),*];
            ::servo_runtime::SparsePlan {
                row_perm: &ROW_PERM,
                col_perm: &COL_PERM,
                row_ptr: &ROW_PTR,
                cols: &COLS,
                diag: &DIAG,
                dw_pos: &DW_POS,
                dwdot_pos: &DWDOT_POS,
            }
        })
    }
}

/// The type's constructors from parameters. The extended form is derived at the default
/// parameter values (its structure depends on them), so it is built from the defaults only,
/// through the model's `extended()`.
fn parameter_api(c: &Compiled, ty: &Ident, model_name: &Ident) -> TokenStream {
    if c.kind == FormulationKind::Extended {
        quote! {
            fn new(params: #model_name) -> Self {
                #ty { params, invariants: Self::eval_invariants(&params) }
            }
        }
    } else {
        quote! {
            /// The formulation with these parameters.
            pub fn new(params: #model_name) -> Self {
                #ty { params, invariants: Self::eval_invariants(&params) }
            }

            /// Change the parameter values (re-evaluates the invariants).
            pub fn set_params(&mut self, params: #model_name) {
                *self = Self::new(params);
            }
        }
    }
}

/// The constructor of the formulation on the parameter struct (`MassOnCar::original`).
fn constructor(c: &Compiled, ty: &Ident, ctor: &Ident) -> TokenStream {
    if c.kind == FormulationKind::Extended {
        let doc = format!(
            "The {} formulation, derived at the default parameter values (which derivatives \
             are hidden constraints depends on them): `None` for any other values. For \
             others, use the run-time tape (`servo solve --param`).",
            c.kind.as_str()
        );
        quote! {
            #[doc = #doc]
            pub fn #ctor(self) -> ::core::option::Option<#ty> {
                if self == <Self as ::core::default::Default>::default() {
                    ::core::option::Option::Some(#ty::new(self))
                } else {
                    ::core::option::Option::None
                }
            }
        }
    } else {
        let doc = format!("The {} formulation with these parameters.", c.kind.as_str());
        quote! {
            #[doc = #doc]
            pub fn #ctor(self) -> #ty { #ty::new(self) }
        }
    }
}

/// The type of one formulation, and its constructor on the parameter struct.
fn formulation_type(
    c: &Compiled,
    model_name: &Ident,
    params: &[Ident],
) -> (TokenStream, TokenStream) {
    let (ty, ctor, kind) = names(c, model_name);
    let (n, k, m) = (c.dimension(), c.known.len(), c.invariant_count());
    let Bodies {
        invariants: invariants_body,
        invariants_doc,
        residual: residual_body,
        values: values_body,
        jacobians: jac_body,
        inline_residual: inline_res,
        inline_jacobian: inline_jac,
    } = Bodies::new(c, params);
    let plan_tokens = plan_tokens(c.plan.as_ref());
    let parameter_api = parameter_api(c, &ty, model_name);
    let unknown_names = &c.unknowns;
    let known_names = &c.known;
    let differential = &c.differential;
    let indices = &c.unknown_indices;
    let nindices = indices.len();
    let (dummy_consts, dummy_fn) = dummy_tokens(c.dummy_derivatives.as_ref());
    let index_consts = unknown_index_consts(&c.unknowns);
    let orders = &c.reference_orders;
    let constant = c.constant_jacobian;
    let (ndw, ndwdot) = (c.dw_pattern.len(), c.dwdot_pattern.len());
    let dw_rows = c.dw_pattern.iter().map(|(r, c)| quote! { (#r, #c) });
    let dwdot_rows = c.dwdot_pattern.iter().map(|(r, c)| quote! { (#r, #c) });
    let doc = format!(
        "`{}` in the {} formulation: N = {n} unknowns `[{}]`, known signals `[{}]`. \
         Implements `servo_runtime::Dae`.",
        c.model,
        c.kind.as_str(),
        unknown_names.join(", "),
        known_names.join(", ")
    );
    let nn = n * n;
    let item = quote! {
        #[doc = #doc]
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[allow(non_camel_case_types)]
        pub struct #ty {
            params: #model_name,
            invariants: [f64; #m],
        }

        #[allow(non_snake_case, dead_code, clippy::all)]
        impl #ty {
            #parameter_api

            /// The parameter values.
            pub fn params(&self) -> &#model_name {
                &self.params
            }

            #[doc = #invariants_doc]
            #[allow(unused_variables, clippy::all)]
            pub fn eval_invariants(params: &#model_name) -> [f64; #m] {
                let mut out = [0.0; #m];
                #invariants_body
                out
            }

            /// N, the number of unknowns.
            pub const N: usize = #n;
            /// Length of the known-signal vector.
            pub const KNOWN: usize = #k;
            /// Unknown names.
            pub const UNKNOWNS: [&'static str; #n] = [#(#unknown_names),*];
            /// Known-signal names.
            pub const KNOWN_NAMES: [&'static str; #k] = [#(#known_names),*];
            /// Differential (true) or algebraic unknowns.
            pub const DIFFERENTIAL: [bool; #n] = [#(#differential),*];
            /// Per unknown, its index as a DAE variable (empty: structurally singular).
            pub const UNKNOWN_INDICES: [u8; #nindices] = [#(#indices),*];
            #index_consts
            #dummy_consts
            /// Per output, the highest reference derivative in the known signals.
            pub const REFERENCE_ORDERS: &'static [usize] = &[#(#orders),*];
            /// Structurally non-zero entries of ∂F/∂w.
            pub const SPARSITY_DW: [(u16, u16); #ndw] = [#(#dw_rows),*];
            /// Structurally non-zero entries of ∂F/∂ẇ.
            pub const SPARSITY_DWDOT: [(u16, u16); #ndwdot] = [#(#dwdot_rows),*];
            /// The Jacobians do not depend on t, w, ẇ or the known signals.
            pub const JACOBIAN_IS_CONSTANT: bool = #constant;

            /// `f ← F(t, w, ẇ, k)`.
            #[allow(unused_variables, clippy::all)]
            #inline_res
            pub fn eval_residual(&self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]) {
                // One length check per slice here lets the compiler drop the per-element
                // bounds checks below.
                let (w, wdot, k, f) = (&w[..#n], &wdot[..#n], &k[..#k], &mut f[..#n]);
                #residual_body
            }

                        /// The Jacobians' pattern entries only: `dwv` in `SPARSITY_DW` order, `dwdv` in
            /// `SPARSITY_DWDOT` order.
            #[allow(unused_variables, clippy::all)]
            #inline_jac
            pub fn eval_jacobian_values(&self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], dwv: &mut [f64], dwdv: &mut [f64]) {
                let (w, wdot, k) = (&w[..#n], &wdot[..#n], &k[..#k]);
                let (dwv, dwdv) = (&mut dwv[..#ndw], &mut dwdv[..#ndwdot]);
                #values_body
            }

            /// `dw ← ∂F/∂w`, `dwdot ← ∂F/∂ẇ`, dense row-major N×N.
            #[allow(unused_variables, clippy::all)]
            #inline_jac
            pub fn eval_jacobians(&self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], dw: &mut [f64], dwdot: &mut [f64]) {
                let (w, wdot, k) = (&w[..#n], &wdot[..#n], &k[..#k]);
                let (dw, dwdot) = (&mut dw[..#nn], &mut dwdot[..#nn]);
                dw.fill(0.0);
                dwdot.fill(0.0);
                #jac_body
            }
        }

        impl ::servo_runtime::Dae for #ty {
            fn dimension(&self) -> usize { #n }
            fn known_len(&self) -> usize { #k }
            fn kind(&self) -> ::servo_runtime::FormulationKind { ::servo_runtime::FormulationKind::#kind }
            fn differential(&self) -> &[bool] { &Self::DIFFERENTIAL }
            fn unknown_name(&self, i: usize) -> &str { Self::UNKNOWNS[i] }
            fn reference_orders(&self) -> &[usize] { Self::REFERENCE_ORDERS }
            fn unknown_indices(&self) -> &[u8] { &Self::UNKNOWN_INDICES }
            #dummy_fn
            fn jacobian_is_constant(&self) -> bool { #constant }
            fn sparsity(&self) -> ::servo_runtime::Sparsity<'_> {
                ::servo_runtime::Sparsity { dw: &Self::SPARSITY_DW, dwdot: &Self::SPARSITY_DWDOT }
            }
            #[inline]
            fn residual(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]) {
                self.eval_residual(t, w, wdot, k, f)
            }
            #[inline]
            fn jacobians(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], dw: &mut [f64], dwdot: &mut [f64]) {
                self.eval_jacobians(t, w, wdot, k, dw, dwdot)
            }
            #[inline]
            fn jacobian_values(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], dw: &mut [f64], dwdot: &mut [f64]) -> bool {
                self.eval_jacobian_values(t, w, wdot, k, dw, dwdot);
                true
            }
            fn sparse_plan(&self) -> ::core::option::Option<::servo_runtime::SparsePlan<'_>> {
                #plan_tokens
            }
        }
    };
    (item, constructor(c, &ty, &ctor))
}

/// The items of a formulation type besides the per-unknown constants: an unknown whose
/// constant would take one of these names gets none.
const GENERATED_ITEMS: [&str; 22] = [
    "N",
    "KNOWN",
    "UNKNOWNS",
    "KNOWN_NAMES",
    "DIFFERENTIAL",
    "UNKNOWN_INDICES",
    "REFERENCE_ORDERS",
    "SPARSITY_DW",
    "SPARSITY_DWDOT",
    "JACOBIAN_IS_CONSTANT",
    "ANALYSIS",
    "DUMMY_CANDIDATES",
    "HIDDEN_ROWS",
    "DUMMY_SLOTS",
    "DUMMY_INITIAL",
    "new",
    "set_params",
    "params",
    "eval_invariants",
    "eval_residual",
    "eval_jacobians",
    "eval_jacobian_values",
];

/// `pub const F: usize = 4;` per unknown, so a host reads `w[MassOnCarOriginal::F]` instead of
/// searching `UNKNOWNS`: the name as written for coordinates, multipliers, states and inputs,
/// `der_x1` for `der(x1)`, `x_1` for `x[1]`, `der_x_1` for `der(x[1])`. Names that would
/// collide (with a generated item or with each other) get no constant.
fn unknown_index_consts(unknowns: &[String]) -> TokenStream {
    let mangle = |name: &str| -> String {
        let inner = name
            .strip_prefix("der(")
            .and_then(|r| r.strip_suffix(')'))
            .map(|r| format!("der_{r}"))
            .unwrap_or_else(|| name.to_owned());
        inner.replace('[', "_").replace(']', "")
    };
    let names: Vec<String> = unknowns.iter().map(|u| mangle(u)).collect();
    let mut items = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let valid = name
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !crate::front::is_rust_keyword(name);
        let unique = names.iter().filter(|n| *n == name).count() == 1
            && !GENERATED_ITEMS.contains(&name.as_str());
        if !(valid && unique) {
            continue;
        }
        let ident = proc_macro2::Ident::new(name, proc_macro2::Span::call_site());
        let doc = format!("The index of `{}` in w.", unknowns[i]);
        items.push(quote! {
            #[doc = #doc]
            #[allow(non_upper_case_globals)]
            pub const #ident: usize = #i;
        });
    }
    quote! { #(#items)* }
}

/// The constants and the `Dae::dummy_derivatives` method of a form with dummy derivatives
/// (nothing for the others: the trait's default says `None`).
fn dummy_tokens(d: Option<&servo_runtime::OwnedDummyDerivatives>) -> (TokenStream, TokenStream) {
    let Some(d) = d else {
        return (TokenStream::new(), TokenStream::new());
    };
    let (candidates, hidden, slots, initial) = (&d.candidates, &d.hidden, &d.slots, &d.initial);
    let ni = initial.len();
    let (nc, nh) = (candidates.len(), hidden.len());
    (
        quote! {
            /// The unknowns whose derivatives the integrator may read from a dummy slot.
            pub const DUMMY_CANDIDATES: [u16; #nc] = [#(#candidates),*];
            /// The rows that are hidden constraints.
            pub const HIDDEN_ROWS: [u16; #nh] = [#(#hidden),*];
            /// The dummy slots, one per hidden constraint.
            pub const DUMMY_SLOTS: [u16; #nh] = [#(#slots),*];
            /// The first pick of dummy derivatives, one candidate per slot.
            pub const DUMMY_INITIAL: [u16; #ni] = [#(#initial),*];
        },
        quote! {
            fn dummy_derivatives(&self) -> ::core::option::Option<::servo_runtime::DummyDerivatives<'_>> {
                ::core::option::Option::Some(::servo_runtime::DummyDerivatives {
                    candidates: &Self::DUMMY_CANDIDATES,
                    hidden: &Self::HIDDEN_ROWS,
                    slots: &Self::DUMMY_SLOTS,
                    initial: &Self::DUMMY_INITIAL,
                })
            }
        },
    )
}

/// How each program input is read, and the local it is bound to: parameters from
/// `self.params` (`p_m1`), the invariants from `self.invariants` (`inv0`), then `t` (`time`), `w[i]` (`w_x1`), `wdot[i]` (`dot_x1`), `k[i]`
/// (`k_z_d`). Names are the model's, made identifiers (`der(x[1])` → `der_x_1`), so the
/// generated code reads like the equations.
fn input_sources(c: &Compiled, params: &[Ident]) -> Vec<(Ident, TokenStream)> {
    let mut taken = std::collections::HashSet::new();
    let mut fresh = |prefix: &str, name: &str| -> Ident {
        let mut base = format!("{prefix}{}", sanitize(name));
        while !taken.insert(base.clone()) {
            base.push('_');
        }
        Ident::new(&base, Span::call_site())
    };
    let mut out: Vec<(Ident, TokenStream)> = params
        .iter()
        .map(|p| (fresh("p_", &p.to_string()), quote! { self.params.#p }))
        .collect();
    for i in 0..c.invariant_count() {
        let at = Literal::usize_unsuffixed(i);
        out.push((
            fresh("inv", &i.to_string()),
            quote! { self.invariants[#at] },
        ));
    }
    out.push((fresh("", "time"), quote! { t }));
    for (i, s) in c.unknowns.iter().enumerate() {
        let at = Literal::usize_unsuffixed(i);
        out.push((fresh("w_", s), quote! { w[#at] }));
    }
    for (i, s) in c.unknowns.iter().enumerate() {
        let at = Literal::usize_unsuffixed(i);
        out.push((fresh("dot_", s), quote! { wdot[#at] }));
    }
    for (i, s) in c.known.iter().enumerate() {
        let at = Literal::usize_unsuffixed(i);
        let name = s.replace('\'', "1");
        out.push((fresh("k_", &name), quote! { k[#at] }));
    }
    out
}

/// `der(x[1])` → `der_x_1`: letters, digits and single underscores.
fn sanitize(name: &str) -> String {
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_end_matches('_').to_owned()
}

/// One `let` per instruction, then the outputs stored through `target`.
fn render(
    p: &Program,
    sources: &[(Ident, TokenStream)],
    target: impl Fn(usize) -> TokenStream,
) -> TokenStream {
    let names: Vec<Ident> = sources.iter().map(|(n, _)| n.clone()).collect();
    let used: Vec<bool> = {
        let mut u = vec![false; sources.len()];
        let mut mark = |o: &Operand| {
            if let Operand::Input(i) = o {
                u[*i as usize] = true;
            }
        };
        for op in &p.instructions {
            for o in operands(op) {
                mark(o);
            }
        }
        p.outputs.iter().for_each(&mut mark);
        u
    };
    let inputs = sources
        .iter()
        .enumerate()
        .filter(|(i, _)| used[*i])
        .map(|(_, (id, s))| quote! { let #id: f64 = #s; });
    let pairs = sin_cos_pairs(&p.instructions);
    let temps = p.instructions.iter().enumerate().filter_map(|(i, op)| {
        let id = format_ident!("t{}", i);
        match pairs[i] {
            Pairing::First { partner, arg } => {
                let (sin, cos) = match op {
                    Op::Func(Func::Sin, _) => (id, format_ident!("t{}", partner)),
                    _ => (format_ident!("t{}", partner), id),
                };
                let x = operand(&arg, &names);
                Some(quote! { let (#sin, #cos): (f64, f64) = ::servo_runtime::math::sin_cos(#x); })
            }
            Pairing::Second => None,
            Pairing::Alone => {
                let e = op_tokens(op, &names);
                Some(quote! { let #id: f64 = #e; })
            }
        }
    });
    let stores = p.outputs.iter().enumerate().map(|(i, o)| {
        let t = target(i);
        let v = operand(o, &names);
        quote! { #t = #v; }
    });
    quote! { #(#inputs)* #(#temps)* #(#stores)* }
}

/// How an instruction is emitted: on its own, or as one half of a sine and cosine of the
/// same operand, computed together (`math::sin_cos`, one argument reduction) where the first
/// of the two stands; the second's `let` is then left out (every use of it comes after it,
/// so after the pair too).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Pairing {
    Alone,
    First { partner: usize, arg: Operand },
    Second,
}

/// The sine–cosine pairs of `instructions` (each sine with the first cosine of its operand
/// after it, or the other way round), in one pass.
fn sin_cos_pairs(instructions: &[Op]) -> Vec<Pairing> {
    // An operand as a key (a constant by its bits).
    let key = |x: &Operand| match *x {
        Operand::Temp(i) => (0u8, u64::from(i)),
        Operand::Input(i) => (1, u64::from(i)),
        Operand::Const(c) => (2, c.to_bits()),
    };
    let mut pairs = vec![Pairing::Alone; instructions.len()];
    // The unpaired sines and cosines so far, by function and operand.
    let mut open: std::collections::HashMap<(Func, (u8, u64)), usize> = Default::default();
    for (j, op) in instructions.iter().enumerate() {
        let Op::Func(f @ (Func::Sin | Func::Cos), x) = op else {
            continue;
        };
        let other = if *f == Func::Sin {
            Func::Cos
        } else {
            Func::Sin
        };
        match open.remove(&(other, key(x))) {
            Some(i) => {
                pairs[i] = Pairing::First {
                    partner: j,
                    arg: *x,
                };
                pairs[j] = Pairing::Second;
            }
            None => {
                open.entry((*f, key(x))).or_insert(j);
            }
        }
    }
    pairs
}

fn operands(op: &Op) -> Vec<&Operand> {
    match op {
        Op::Sum { plus, minus } => plus.iter().chain(minus).collect(),
        Op::Product { numer, denom } => numer.iter().chain(denom).collect(),
        Op::PowI(x, _) | Op::PowF(x, _) | Op::Sqrt(x) | Op::Func(_, x) => vec![x],
        Op::Pow(x, y) => vec![x, y],
    }
}

fn operand(o: &Operand, names: &[Ident]) -> TokenStream {
    match o {
        Operand::Temp(i) => {
            let id = format_ident!("t{}", *i as usize);
            quote! { #id }
        }
        Operand::Input(i) => {
            let id = &names[*i as usize];
            quote! { #id }
        }
        Operand::Const(c) => constant(*c),
    }
}

fn constant(c: f64) -> TokenStream {
    if c.is_nan() {
        quote! { f64::NAN }
    } else if c.is_infinite() {
        if c > 0.0 {
            quote! { f64::INFINITY }
        } else {
            quote! { f64::NEG_INFINITY }
        }
    } else if c < 0.0 {
        let l = Literal::f64_unsuffixed(-c);
        quote! { (-#l) }
    } else {
        let l = Literal::f64_unsuffixed(c);
        quote! { #l }
    }
}

fn op_tokens(op: &Op, names: &[Ident]) -> TokenStream {
    let operand = |o: &Operand| operand(o, names);
    let math = |f: &str, args: TokenStream| {
        let id = Ident::new(f, Span::call_site());
        quote! { ::servo_runtime::math::#id(#args) }
    };
    match op {
        Op::Sum { plus, minus } => {
            let first = plus.first().map(operand).unwrap_or_else(|| quote! { 0.0 });
            let rest_plus = plus.iter().skip(1).map(operand);
            let minus = minus.iter().map(operand);
            quote! { #first #(+ #rest_plus)* #(- #minus)* }
        }
        Op::Product { numer, denom } => {
            let first = numer.first().map(operand).unwrap_or_else(|| quote! { 1.0 });
            let rest = numer.iter().skip(1).map(operand);
            let num = quote! { #first #(* #rest)* };
            if denom.is_empty() {
                num
            } else {
                let d0 = operand(&denom[0]);
                let drest = denom.iter().skip(1).map(operand);
                quote! { #num / (#d0 #(* #drest)*) }
            }
        }
        Op::PowI(x, n) => {
            let x = operand(x);
            match n {
                2 => quote! { #x * #x },
                3 => quote! { #x * #x * #x },
                _ => math("powi", quote! { #x, #n }),
            }
        }
        Op::PowF(x, r) => {
            let x = operand(x);
            let r = constant(*r);
            math("powf", quote! { #x, #r })
        }
        Op::Pow(x, y) => {
            let (x, y) = (operand(x), operand(y));
            math("powf", quote! { #x, #y })
        }
        Op::Sqrt(x) => math("sqrt", operand(x)),
        // The runtime's `math` functions carry servo-cas's names.
        Op::Func(f, x) => math(f.name(), operand(x)),
    }
}

/// `items` formatted by prettyplease, as `servo codegen` prints them.
pub fn format(items: TokenStream) -> Result<String, String> {
    let file: syn::File =
        syn::parse2(items).map_err(|e| format!("generated code does not parse: {e}"))?;
    Ok(prettyplease::unparse(&file))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sines_and_cosines_of_one_operand_pair_up() {
        let (x, y, c) = (Operand::Input(0), Operand::Temp(0), Operand::Const(0.5));
        let instructions = [
            Op::Sum {
                plus: vec![x, c],
                minus: vec![],
            },
            Op::Func(Func::Cos, y), // pairs with 4 (its sine comes later)
            Op::Func(Func::Sin, x), // pairs with 5
            Op::Func(Func::Sin, c), // no cosine of 0.5
            Op::Func(Func::Sin, y),
            Op::Func(Func::Cos, x),
            Op::Func(Func::Cos, Operand::Input(1)), // no sine of input 1
        ];
        let pairs = sin_cos_pairs(&instructions);
        assert_eq!(
            pairs,
            [
                Pairing::Alone,
                Pairing::First { partner: 4, arg: y },
                Pairing::First { partner: 5, arg: x },
                Pairing::Alone,
                Pairing::Second,
                Pairing::Second,
                Pairing::Alone,
            ]
        );
    }
}
