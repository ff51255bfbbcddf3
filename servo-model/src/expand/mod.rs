//! The body of `servo_model!`: tokens in, items or spanned `compile_error!`s out. Kept here,
//! not in the proc-macro crate, so it is an ordinary function the tests can call.

use std::collections::HashMap;

use proc_macro2::{Span, TokenStream, TokenTree};
use quote::{quote, quote_spanned};

use crate::diagnostic::Diagnostics;

pub mod stub;

/// Expand `servo_model! { model … }` or `servo_model!(file = "path.servo")` (the path
/// relative to the invoking crate's `CARGO_MANIFEST_DIR`). The file form takes optional
/// `const NAME = INTEGER` overrides of the file's sizes and `name = TypeName` to rename the
/// model, so one file gives several sizes:
/// `servo_model!(file = "chain.servo", const f = 16, name = ChainF16)`.
pub fn expand(input: TokenStream) -> TokenStream {
    match file_argument(&input) {
        Some(Ok(args)) => expand_file(&args),
        Some(Err((msg, span))) => error_at(span, &msg),
        None => expand_inline(input),
    }
}

/// The arguments of the file form.
struct FileArgs {
    path: String,
    span: Span,
    consts: HashMap<String, i64>,
    name: Option<String>,
}

const FILE_FORM: &str = "`servo_model!(file = \"path.servo\")`, optionally followed by `, const f = 16` and `, name = TypeName`";

/// `None` for an inline model; otherwise the file form's arguments or the first error.
fn file_argument(input: &TokenStream) -> Option<Result<FileArgs, (String, Span)>> {
    let toks: Vec<TokenTree> = input.clone().into_iter().collect();
    match toks.first() {
        Some(TokenTree::Ident(i)) if i == "file" => {}
        _ => return None,
    }
    Some(parse_file_args(&toks))
}

fn parse_file_args(toks: &[TokenTree]) -> Result<FileArgs, (String, Span)> {
    let is_punct =
        |t: Option<&TokenTree>, c: char| matches!(t, Some(TokenTree::Punct(p)) if p.as_char() == c);
    let span_of = |t: Option<&TokenTree>| t.map_or(toks[0].span(), TokenTree::span);
    if !is_punct(toks.get(1), '=') {
        return Err((
            format!("expected `=` after `file`: {FILE_FORM}"),
            span_of(toks.get(1)),
        ));
    }
    let (path, span) = match toks.get(2) {
        Some(TokenTree::Literal(lit)) => {
            let text = lit.to_string();
            if text.len() >= 2 && text.starts_with('"') && text.ends_with('"') {
                (text[1..text.len() - 1].replace("\\\\", "\\"), lit.span())
            } else {
                return Err((
                    format!("expected a string literal: {FILE_FORM}"),
                    lit.span(),
                ));
            }
        }
        other => {
            return Err((
                format!("expected a string literal: {FILE_FORM}"),
                span_of(other),
            ));
        }
    };
    let mut args = FileArgs {
        path,
        span,
        consts: HashMap::new(),
        name: None,
    };
    let mut at = 3;
    while at < toks.len() {
        if !is_punct(toks.get(at), ',') {
            return Err((
                format!("unexpected tokens after the file name: {FILE_FORM}"),
                span_of(toks.get(at)),
            ));
        }
        at += 1;
        match toks.get(at) {
            None => break, // a trailing comma
            Some(TokenTree::Ident(kw)) if kw == "const" => {
                let name = match toks.get(at + 1) {
                    Some(TokenTree::Ident(n)) => n.to_string(),
                    other => {
                        return Err((
                            format!("expected a size name after `const`: {FILE_FORM}"),
                            span_of(other),
                        ));
                    }
                };
                if !is_punct(toks.get(at + 2), '=') {
                    return Err((
                        format!("expected `=` after `const {name}`"),
                        span_of(toks.get(at + 2)),
                    ));
                }
                let value = match toks.get(at + 3) {
                    Some(TokenTree::Literal(l)) => l
                        .to_string()
                        .parse::<i64>()
                        .map_err(|_| (format!("`const {name}` needs an integer"), l.span()))?,
                    other => {
                        return Err((format!("`const {name}` needs an integer"), span_of(other)));
                    }
                };
                args.consts.insert(name, value);
                at += 4;
            }
            Some(TokenTree::Ident(kw)) if kw == "name" => {
                if !is_punct(toks.get(at + 1), '=') {
                    return Err((
                        "expected `=` after `name`".into(),
                        span_of(toks.get(at + 1)),
                    ));
                }
                match toks.get(at + 2) {
                    Some(TokenTree::Ident(n)) => args.name = Some(n.to_string()),
                    other => {
                        return Err((
                            format!("expected a type name after `name =`: {FILE_FORM}"),
                            span_of(other),
                        ));
                    }
                }
                at += 3;
            }
            other => {
                return Err((
                    format!("unexpected tokens after the file name: {FILE_FORM}"),
                    span_of(other),
                ));
            }
        }
    }
    Ok(args)
}

fn expand_file(args: &FileArgs) -> TokenStream {
    let (path, span) = (args.path.as_str(), args.span);
    let root = std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into());
    let full = std::path::Path::new(&root).join(path);
    let src = match std::fs::read_to_string(&full) {
        Ok(s) => s,
        Err(e) => {
            let mut out = error_at(span, &format!("cannot read {}: {e}", full.display()));
            if let Some(name) = &args.name {
                let name = quote::format_ident!("{}", name);
                out.extend(stub::for_tokens(&quote! { model #name }));
            }
            return out;
        }
    };
    let shown = full.display().to_string();
    let models = match crate::front::compile_source(&src, &args.consts) {
        Ok(mut m) => {
            if let Some(name) = &args.name {
                if m.len() != 1 {
                    return error_at(span, "`name = ...` needs a file with exactly one model");
                }
                m[0] = m[0].renamed(name);
            }
            m
        }
        Err(_) => {
            // Inside a proc macro, tokens parsed from a string get the call site's span, so the
            // positions in the file are lost. Parse again with proc-macro2's own tokenizer,
            // which records lines and columns, and report file:line:column.
            proc_macro2::fallback::force();
            let again = crate::front::compile_source(&src, &args.consts);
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
            let mut out = error_at(span, &message);
            out.extend(file_stubs(&src, args.name.as_deref()));
            return out;
        }
    };
    let mut out = quote! {
        // Rebuild when the model file changes.
        const _: &str = include_str!(#shown);
    };
    for m in &models {
        match crate::pipeline::emit(m, &src) {
            Ok(items) => out.extend(items),
            Err(e) => {
                out.extend(error_at(span, &e.to_string()));
                let params: Vec<&str> = m.parameters().iter().map(|p| p.name.as_str()).collect();
                out.extend(stub::named(m.name(), &params));
            }
        }
    }
    out
}

/// The stand-ins for the models of a file that did not compile, renamed to `name` if given.
fn file_stubs(src: &str, name: Option<&str>) -> TokenStream {
    match crate::front::parser::parse_source(src) {
        Ok(asts) => (0..asts.len())
            .filter(|&i| name.is_some() || !defined_before(&asts, i))
            .map(|i| stub::for_ast(&asts[i], name))
            .collect(),
        Err(_) => match (name, src.parse::<TokenStream>()) {
            (Some(n), _) => {
                let n = quote::format_ident!("{}", n);
                stub::for_tokens(&quote::quote! { model #n })
            }
            (None, Ok(tokens)) => stub::for_tokens(&tokens),
            (None, Err(_)) => TokenStream::new(),
        },
    }
}

/// On an error the model's names are still defined ([`crate::stub`]), so the error is the
/// only one the user's crate shows.
fn expand_inline(input: TokenStream) -> TokenStream {
    let source = input.to_string();
    let asts = match crate::front::parser::parse_models(input.clone()) {
        Ok(a) => a,
        Err(d) => {
            let mut out = errors(&d);
            out.extend(stub::for_tokens(&input));
            return out;
        }
    };
    let mut out = TokenStream::new();
    for (i, ast) in asts.iter().enumerate() {
        let duplicate = defined_before(&asts, i);
        match crate::front::lower_in_file(&asts, i, &HashMap::new()) {
            Ok(m) => match crate::pipeline::emit(&m, &source) {
                Ok(items) => out.extend(items),
                Err(e) => {
                    out.extend(error_at(ast.name.span(), &e.to_string()));
                    out.extend(stub::for_ast(ast, None));
                }
            },
            Err(d) => {
                out.extend(errors(&d));
                // A second model of a name, or one whose types an earlier model defines:
                // the stand-ins would define them twice.
                if !duplicate {
                    out.extend(stub::for_ast(ast, None));
                }
            }
        }
    }
    out
}

/// Whether an earlier model of `asts` defines a type that `asts[i]`'s items (or stand-ins)
/// would define: a model of the same name, or one like `M` before `MOriginal`.
fn defined_before(asts: &[crate::front::ast::ModelAst], i: usize) -> bool {
    asts[..i].iter().any(|a| a.name == asts[i].name) || crate::front::type_clash(asts, i).is_some()
}

fn errors(d: &Diagnostics) -> TokenStream {
    d.iter().map(|e| error_at(e.span, &e.message)).collect()
}

fn error_at(span: Span, msg: &str) -> TokenStream {
    quote_spanned! { span=> ::core::compile_error!(#msg); }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `M`'s original formulation is the type `MOriginal`: a model `MOriginal` next to it is
    /// one error naming both, and no stand-in defines `MOriginal` a second time (rustc's
    /// E0428 on top of the error).
    #[test]
    fn models_whose_generated_types_meet_are_one_error_and_define_each_type_once() {
        let src = "model M { coordinates { x } inputs { u } mass_matrix { [1] } \
                   input_matrix { [1] } outputs { z = x } } \
                   model MOriginal { coordinates { x } inputs { u } mass_matrix { [1] } \
                   input_matrix { [1] } outputs { z = x } }";
        let out = expand(src.parse().unwrap()).to_string();
        let errors: Vec<&str> = out
            .match_indices("compile_error")
            .map(|(i, _)| &out[i..])
            .collect();
        assert_eq!(errors.len(), 1, "{out}");
        assert!(
            errors[0].contains("model `MOriginal` and model `M`")
                && errors[0].contains("the original formulation of `M`"),
            "{}",
            errors[0]
        );
        assert_eq!(out.matches("struct MOriginal ").count(), 1, "{out}");
        assert_eq!(out.matches("struct M ").count(), 1, "{out}");
    }
}
