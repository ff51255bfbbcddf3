//! The body of `servo_model!`: tokens in, items or spanned `compile_error!`s out. Kept here,
//! not in the proc-macro crate, so it is an ordinary function the tests can call.

use std::collections::HashMap;

use proc_macro2::{Span, TokenStream, TokenTree};
use quote::{quote, quote_spanned};

use crate::diagnostic::Diagnostics;

/// Expand `servo_model! { model … }` or `servo_model!(file = "path.servo")` (the path
/// relative to the invoking crate's `CARGO_MANIFEST_DIR`).
pub fn expand(input: TokenStream) -> TokenStream {
    match file_argument(&input) {
        Some(Ok((path, span))) => expand_file(&path, span),
        Some(Err((msg, span))) => error_at(span, &msg),
        None => expand_inline(input),
    }
}

/// `file = "..."`: `Some(Ok((path, span of the literal)))`; `None` for an inline model.
fn file_argument(input: &TokenStream) -> Option<Result<(String, Span), (String, Span)>> {
    let toks: Vec<TokenTree> = input.clone().into_iter().collect();
    match toks.as_slice() {
                [TokenTree::Ident(i), rest @ ..] if i == "file" => match rest {
            [TokenTree::Punct(eq), other] if eq.as_char() == '=' && !matches!(other, TokenTree::Literal(_)) => Some(Err((
                "expected a string literal: `servo_model!(file = \"models/name.servo\")`".into(),
                other.span(),
            ))),
            [TokenTree::Punct(eq), TokenTree::Literal(_), extra, ..] if eq.as_char() == '=' => Some(Err((
                "unexpected tokens after the file name: write `servo_model!(file = \"path.servo\")`".into(),
                extra.span(),
            ))),
            [TokenTree::Punct(eq), TokenTree::Literal(lit)] if eq.as_char() == '=' => {
                let text = lit.to_string();
                if text.len() >= 2 && text.starts_with('"') && text.ends_with('"') {
                    Some(Ok((text[1..text.len() - 1].replace("\\\\", "\\"), lit.span())))
                } else {
                    Some(Err((
                        "expected a string literal: `servo_model!(file = \"models/name.servo\")`".into(),
                        lit.span(),
                    )))
                }
            }
            _ => Some(Err((
                "expected `file = \"path.servo\"` (relative to CARGO_MANIFEST_DIR) or an inline `model Name { ... }`".into(),
                i.span(),
            ))),
        },
        _ => None,
    }
}

fn expand_file(path: &str, span: Span) -> TokenStream {
    let root = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let full = std::path::Path::new(&root).join(path);
    let src = match std::fs::read_to_string(&full) {
        Ok(s) => s,
        Err(e) => return error_at(span, &format!("cannot read {}: {e}", full.display())),
    };
    let shown = full.display().to_string();
    let models = match crate::compile_source(&src, &HashMap::new()) {
        Ok(m) => m,
        Err(_) => {
            // Inside a proc macro, tokens parsed from a string get the call site's span, so the
            // positions in the file are lost. Parse again with proc-macro2's own tokenizer,
            // which records lines and columns, and report file:line:column.
            proc_macro2::fallback::force();
            let again = crate::compile_source(&src, &HashMap::new());
            proc_macro2::fallback::unforce();
            let message = match again {
                Err(d) => d
                    .iter()
                    .map(|e| {
                        let (line, column) = e.line_column();
                        let text = src.lines().nth(line.saturating_sub(1)).unwrap_or("");
                        format!("{path}:{line}:{column}: {}\n  | {text}", e.message)
                    })
                    .collect::<Vec<_>>()
                    .join("\n"),
                Ok(_) => "the model file has errors".to_owned(),
            };
            return error_at(span, &message);
        }
    };
    let mut out = quote! {
        // Rebuild when the model file changes.
        const _: &str = include_str!(#shown);
    };
    for m in &models {
        match crate::emit_model(m, &src) {
            Ok(items) => out.extend(items),
            Err(e) => out.extend(error_at(span, &e.to_string())),
        }
    }
    out
}

fn expand_inline(input: TokenStream) -> TokenStream {
    let source = input.to_string();
    let asts = match crate::parse_models(input) {
        Ok(a) => a,
        Err(d) => return errors(&d),
    };
    let mut out = TokenStream::new();
    for ast in &asts {
        match crate::lower(ast, &HashMap::new()) {
            Ok(m) => match crate::emit_model(&m, &source) {
                Ok(items) => out.extend(items),
                Err(e) => out.extend(error_at(ast.name.span(), &e.to_string())),
            },
            Err(d) => out.extend(errors(&d)),
        }
    }
    out
}

fn errors(d: &Diagnostics) -> TokenStream {
    d.iter().map(|e| error_at(e.span, &e.message)).collect()
}

fn error_at(span: Span, msg: &str) -> TokenStream {
    quote_spanned! { span=> ::core::compile_error!(#msg); }
}
