//! The DSL parser over proc-macro2 tokens, shared by the macro and the CLI.
//!
//! Sections are brace groups or `;`-terminated items, so an error inside one section does not
//! stop the others from being parsed: every error is collected ([`Diagnostics`]) and the
//! parser resynchronises at the next comma (in lists) or the next section keyword.
//! **Invariant:** the parser never panics; it returns a tree or all the errors it found.
//!
//! Limits (each a spanned error, found by fuzzing, `tests/fuzz_regressions.rs`): nesting
//! deeper than 128 levels, more than 1000 binary operators in a row (an expression tree
//! taller than 1001), and numbers outside what an f64 holds (beyond 1e308, or below 1e-308
//! and not 0). Names longer than 64 characters get no "did you mean" hint.
//!
//! Spans come from proc-macro2 with `span-locations`: outside a proc macro every parsed text
//! is kept in a thread-local source map with u32 offsets, so a long-running host that parses
//! gigabytes in one thread must call `proc_macro2::extra::invalidate_current_thread_spans()`
//! between compilations, once no span (no [`Diagnostics`]) of the earlier ones is alive.

use std::str::FromStr;

use proc_macro2::{Delimiter, Ident, Literal, Span, TokenStream, TokenTree};

use super::ast::*;
use crate::diagnostic::Diagnostics;

/// Expressions nested deeper than this are rejected (the parser recurses).
const MAX_DEPTH: usize = 128;

/// At most this many binary operators in a row: a chain `a + b + c + ...` is a tree as tall
/// as it is long (one level per operator, one for the leaves), and the lowering (and dropping
/// the tree) recurses over the height.
const MAX_OPERATORS: usize = 1000;

/// The height of the tallest tree accepted.
const MAX_HEIGHT: usize = MAX_OPERATORS + 1;

/// The height of an expression tree (a leaf is 1). Only called on trees the parser has
/// already bounded by [`MAX_HEIGHT`], so the recursion is bounded.
fn height(e: &Expr) -> usize {
    1 + match &e.kind {
        ExprKind::Number(_) | ExprKind::Name(_) => 0,
        ExprKind::Index { index, .. } => height(index),
        ExprKind::Call { args, .. } => args.iter().map(height).max().unwrap_or(0),
        ExprKind::Sum { lo, hi, body, .. } => height(lo).max(height(hi)).max(height(body)),
        ExprKind::Neg(x) => height(x),
        ExprKind::Binary { lhs, rhs, .. } => height(lhs).max(height(rhs)),
    }
}

/// Whether `r` is 0 or between 1e-308 and 1e308 in magnitude: the generated code computes
/// in f64, and exact numbers of thousands of digits (`1e9999`) made the analysis take seconds.
fn in_f64_range(r: &servo_cas::Rational) -> bool {
    use num_traits::{Signed, Zero};
    let bound = |s| servo_cas::number::parse_decimal(s).unwrap_or_default();
    let a = r.abs();
    a.is_zero() || (a >= bound("1e-308") && a <= bound("1e308"))
}

/// Names longer than this get no "did you mean" hint.
const MAX_HINT_LEN: usize = 64;

/// The section keywords, for "unknown section" messages.
pub const SECTION_KEYWORDS: &[&str] = &[
    "parameters",
    "const",
    "coordinates",
    "inputs",
    "outputs",
    "mass_matrix",
    "forces",
    "input_matrix",
    "kinetic_energy",
    "potential_energy",
    "dissipation",
    "generalized_forces",
    "constraints",
    "states",
    "dynamics",
    "let",
    "point",
    "body",
    "gravity",
];

/// Parse a `.servo` source text: one or more `model Name { ... }` declarations.
pub fn parse_source(src: &str) -> Result<Vec<ModelAst>, Diagnostics> {
    match TokenStream::from_str(src) {
        Ok(ts) => parse_models(ts),
        Err(e) => {
            let mut d = Diagnostics::default();
            let why = unbalanced_delimiter(src)
                .unwrap_or_else(|| format!("{e} (a malformed literal or an unbalanced delimiter)"));
            d.push(e.span(), format!("cannot tokenize the model source: {why}"));
            Err(d)
        }
    }
}

/// The first unbalanced `(`, `[` or `{` of `src` (comments left out), described for a message
/// with its 1-based line and column: where the tokenizer stops, the reason is usually one.
fn unbalanced_delimiter(src: &str) -> Option<String> {
    let mut open: Vec<(char, usize, usize)> = Vec::new();
    let mut chars = src.chars().peekable();
    let (mut line, mut column) = (1, 0);
    while let Some(ch) = chars.next() {
        column += 1;
        match ch {
            '\n' => {
                line += 1;
                column = 0;
            }
            '/' if chars.peek() == Some(&'/') => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        line += 1;
                        column = 0;
                        break;
                    }
                }
            }
            '"' => {
                for c in chars.by_ref() {
                    column += 1;
                    match c {
                        '"' => break,
                        '\n' => {
                            line += 1;
                            column = 0;
                        }
                        _ => {}
                    }
                }
            }
            '(' | '[' | '{' => open.push((ch, line, column)),
            ')' | ']' | '}' => {
                let expected = match ch {
                    ')' => '(',
                    ']' => '[',
                    _ => '{',
                };
                match open.pop() {
                    Some((o, _, _)) if o == expected => {}
                    Some((o, l, c)) => {
                        return Some(format!(
                            "`{ch}` at line {line}, column {column} does not close the `{o}` opened at line {l}, column {c}"
                        ));
                    }
                    None => {
                        return Some(format!(
                            "`{ch}` at line {line}, column {column} closes nothing"
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    open.pop()
        .map(|(o, l, c)| format!("the `{o}` opened at line {l}, column {c} is never closed"))
}

/// Parse a token stream holding one or more model declarations (the macro's input).
pub fn parse_models(ts: TokenStream) -> Result<Vec<ModelAst>, Diagnostics> {
    let mut p = Parser {
        diags: Diagnostics::default(),
    };
    let mut c = Cursor::new(ts, Span::call_site());
    let mut models = Vec::new();
    while !c.at_end() {
        let doc = c.doc_comments();
        if c.at_end() {
            break;
        }
        match p.model(&mut c, doc) {
            Some(m) => models.push(m),
            None => break,
        }
    }
    if models.is_empty() && p.diags.is_empty() {
        p.diags.push(
            c.end_span,
            "expected `model Name { ... }`, found an empty input",
        );
    }
    if p.diags.is_empty() {
        Ok(models)
    } else {
        Err(p.diags)
    }
}

/// Parse one expression in the DSL's grammar (the value of `--param name=value`).
pub fn parse_expression(src: &str) -> Result<Expr, Diagnostics> {
    let ts = match TokenStream::from_str(src) {
        Ok(ts) => ts,
        Err(e) => {
            let mut d = Diagnostics::default();
            let why = unbalanced_delimiter(src)
                .unwrap_or_else(|| format!("{e} (a malformed literal or an unbalanced delimiter)"));
            d.push(e.span(), format!("cannot tokenize `{src}`: {why}"));
            return Err(d);
        }
    };
    let mut p = Parser {
        diags: Diagnostics::default(),
    };
    let mut c = Cursor::new(ts, Span::call_site());
    if c.at_end() {
        p.diags
            .push(c.end_span, "expected an expression, found nothing");
        return Err(p.diags);
    }
    let e = p.expr(&mut c, 0);
    p.expect_end(&c, "the expression");
    match e {
        Some(e) if p.diags.is_empty() => Ok(e),
        _ => Err(p.diags),
    }
}

/// A position in a token list.
struct Cursor {
    toks: Vec<TokenTree>,
    pos: usize,
    /// Where "end of input" errors point: the closing delimiter of the group.
    end_span: Span,
}

impl Cursor {
    fn new(ts: TokenStream, end_span: Span) -> Cursor {
        Cursor {
            toks: ts.into_iter().collect(),
            pos: 0,
            end_span,
        }
    }

    fn of_group(g: &proc_macro2::Group) -> Cursor {
        Cursor::new(g.stream(), g.span_close())
    }

    fn at_end(&self) -> bool {
        self.pos >= self.toks.len()
    }

    fn peek(&self) -> Option<&TokenTree> {
        self.toks.get(self.pos)
    }

    fn peek2(&self) -> Option<&TokenTree> {
        self.toks.get(self.pos + 1)
    }

    fn span(&self) -> Span {
        self.peek().map_or(self.end_span, TokenTree::span)
    }

    fn bump(&mut self) -> Option<TokenTree> {
        let t = self.toks.get(self.pos).cloned();
        self.pos += 1;
        t
    }

    fn is_punct(&self, c: char) -> bool {
        matches!(self.peek(), Some(TokenTree::Punct(p)) if p.as_char() == c)
    }

    /// `=` that is not the start of `==` or `=>`.
    fn is_assign(&self) -> bool {
        match self.peek() {
            Some(TokenTree::Punct(p)) if p.as_char() == '=' => {
                !(p.spacing() == proc_macro2::Spacing::Joint
                    && matches!(self.peek2(), Some(TokenTree::Punct(q)) if matches!(q.as_char(), '=' | '>')))
            }
            _ => false,
        }
    }

    fn eat_punct(&mut self, c: char) -> bool {
        if self.is_punct(c) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn is_ident(&self, name: &str) -> bool {
        matches!(self.peek(), Some(TokenTree::Ident(i)) if i == name)
    }

    /// Collect `#[doc = "..."]` attributes (what `///` comments become).
    /// Whether the cursor is at `#![doc = "..."]`, what proc-macro2 makes of a `//!` line.
    fn is_inner_doc(&self) -> bool {
        self.is_punct('#')
            && matches!(self.peek2(), Some(TokenTree::Punct(p)) if p.as_char() == '!')
    }

    fn doc_comments(&mut self) -> Vec<String> {
        let mut out = Vec::new();
        while self.is_punct('#') {
            let Some(TokenTree::Group(g)) = self.peek2() else {
                break;
            };
            if g.delimiter() != Delimiter::Bracket {
                break;
            }
            let inner: Vec<TokenTree> = g.stream().into_iter().collect();
            if let [
                TokenTree::Ident(d),
                TokenTree::Punct(eq),
                TokenTree::Literal(lit),
            ] = &inner[..]
                && d == "doc"
                && eq.as_char() == '='
            {
                out.push(unquote(lit));
                self.pos += 2;
            } else {
                break;
            }
        }
        out
    }

    /// Skip to just after the next `,` at this level (error recovery in lists).
    fn skip_past_comma(&mut self) {
        while let Some(t) = self.bump() {
            if matches!(t, TokenTree::Punct(p) if p.as_char() == ',') {
                return;
            }
        }
    }

    /// A description of the next token for error messages.
    fn found(&self) -> String {
        match self.peek() {
            None => "the end of the group".into(),
            Some(TokenTree::Ident(i)) => format!("`{i}`"),
            Some(TokenTree::Punct(p)) => format!("`{}`", p.as_char()),
            Some(TokenTree::Literal(l)) => format!("`{l}`"),
            Some(TokenTree::Group(g)) => match g.delimiter() {
                Delimiter::Brace => "`{ ... }`".into(),
                Delimiter::Bracket => "`[ ... ]`".into(),
                Delimiter::Parenthesis => "`( ... )`".into(),
                Delimiter::None => "a group".into(),
            },
        }
    }
}

/// The text of a string literal token (`"..."`), unescaped for the common cases.
fn unquote(lit: &Literal) -> String {
    let s = lit.to_string();
    let s = s
        .strip_prefix('"')
        .and_then(|s| s.strip_suffix('"'))
        .unwrap_or(&s);
    s.replace("\\\"", "\"")
        .replace("\\\\", "\\")
        .trim()
        .to_owned()
}

struct Parser {
    diags: Diagnostics,
}

impl Parser {
    fn error(&mut self, span: Span, msg: impl Into<String>) {
        self.diags.push(span, msg);
    }

    /// `model Name { sections }`. `None` if the input cannot be resynchronised.
    fn model(&mut self, c: &mut Cursor, doc: Vec<String>) -> Option<ModelAst> {
        if c.is_inner_doc() {
            self.error(
                c.span(),
                "`//!` (an inner doc comment) is not part of the DSL: document a model with `///` lines before `model`, or use `//` for a plain comment",
            );
            return None;
        }
        if !c.is_ident("model") {
            let msg = format!("expected `model Name {{ ... }}`, found {}", c.found());
            self.error(c.span(), msg);
            return None;
        }
        c.bump();
        let name = match c.bump() {
            Some(TokenTree::Ident(i)) => i,
            other => {
                let span = other.as_ref().map_or(c.end_span, TokenTree::span);
                self.error(span, "expected the model's name after `model`");
                return None;
            }
        };
        let body = match c.bump() {
            Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Brace => g,
            other => {
                let span = other.as_ref().map_or(c.end_span, TokenTree::span);
                self.error(
                    span,
                    format!("expected `{{` to open the body of model `{name}`"),
                );
                return None;
            }
        };
        let mut b = Cursor::of_group(&body);
        let mut sections = Vec::new();
        while !b.at_end() {
            b.doc_comments();
            if b.at_end() {
                break;
            }
            if let Some(s) = self.section(&mut b) {
                sections.push(s);
            }
        }
        Some(ModelAst {
            name,
            doc,
            sections,
        })
    }

    /// One section; on error, skips to the next section keyword.
    fn section(&mut self, c: &mut Cursor) -> Option<Section> {
        let keyword = c.span();
        let word = match c.peek() {
            Some(TokenTree::Ident(i)) => i.to_string(),
            _ => {
                let msg = format!(
                    "expected a section (one of {}), found {}",
                    SECTION_KEYWORDS.join(", "),
                    c.found()
                );
                self.error(keyword, msg);
                self.skip_to_section(c);
                return None;
            }
        };
        c.bump();
        let before = self.diags.0.len();
        let kind = match word.as_str() {
            "parameters" => self
                .braced(c, &word, |p, g| p.list(g, Self::binding))
                .map(SectionKind::Parameters),
            "outputs" => self
                .braced(c, &word, |p, g| p.list(g, Self::binding))
                .map(SectionKind::Outputs),
            "coordinates" => self
                .braced(c, &word, |p, g| p.list(g, Self::declared))
                .map(SectionKind::Coordinates),
            "inputs" => self
                .braced(c, &word, |p, g| p.list(g, Self::declared))
                .map(SectionKind::Inputs),
            "states" => self
                .braced(c, &word, |p, g| p.list(g, Self::declared))
                .map(SectionKind::States),
            "mass_matrix" => self
                .braced(c, &word, |p, g| p.list(g, Self::row))
                .map(SectionKind::MassMatrix),
            "input_matrix" => self
                .braced(c, &word, |p, g| p.list(g, Self::row))
                .map(SectionKind::InputMatrix),
            "forces" => self
                .braced(c, &word, |p, g| p.list(g, |p, g| p.expr(g, 0)))
                .map(SectionKind::Forces),
            "constraints" => self
                .braced(c, &word, |p, g| p.list(g, |p, g| p.expr(g, 0)))
                .map(SectionKind::Constraints),
            "generalized_forces" => self
                .braced(c, &word, |p, g| p.list(g, Self::equation))
                .map(SectionKind::GeneralizedForces),
            "dynamics" => self
                .braced(c, &word, |p, g| p.list(g, Self::equation))
                .map(SectionKind::Dynamics),
            "kinetic_energy" => self.assigned(c, &word).map(SectionKind::KineticEnergy),
            "potential_energy" => self.assigned(c, &word).map(SectionKind::PotentialEnergy),
            "dissipation" => self.assigned(c, &word).map(SectionKind::Dissipation),
            "point" | "body" => self.element(c, &word).map(|e| {
                if word == "point" {
                    SectionKind::Point(e)
                } else {
                    SectionKind::Body(e)
                }
            }),
            "gravity" => {
                if !c.is_assign() {
                    let msg = format!("expected `=` after `gravity`, found {}", c.found());
                    self.error(c.span(), msg);
                    None
                } else {
                    c.bump();
                    let v = self.value(c);
                    if v.is_some() && !c.eat_punct(';') {
                        let msg =
                            format!("expected `;` after `gravity = (...)`, found {}", c.found());
                        self.error(c.span(), msg);
                    }
                    v.map(SectionKind::Gravity)
                }
            }
            "const" | "let" => {
                let b = self.binding(c);
                if b.is_some() && !c.eat_punct(';') {
                    let msg = format!("expected `;` after the `{word}` item, found {}", c.found());
                    self.error(c.span(), msg);
                }
                b.map(|b| {
                    if word == "const" {
                        SectionKind::Const(b)
                    } else {
                        SectionKind::Let(b)
                    }
                })
            }
            other => {
                let hint = closest(other, SECTION_KEYWORDS)
                    .map(|k| format!(" (did you mean `{k}`?)"))
                    .unwrap_or_default();
                self.error(
                    keyword,
                    format!(
                        "unknown section `{other}`{hint}; expected one of {}",
                        SECTION_KEYWORDS.join(", ")
                    ),
                );
                None
            }
        };
        if self.diags.0.len() > before || kind.is_none() {
            self.skip_to_section(c);
        }
        kind.map(|kind| Section { keyword, kind })
    }

    /// Skip tokens until the next section keyword at the body's top level.
    fn skip_to_section(&mut self, c: &mut Cursor) {
        while let Some(t) = c.peek() {
            if let TokenTree::Ident(i) = t
                && SECTION_KEYWORDS.contains(&i.to_string().as_str())
            {
                return;
            }
            c.bump();
        }
    }

    /// `keyword { contents }`.
    fn braced<T>(
        &mut self,
        c: &mut Cursor,
        word: &str,
        f: impl FnOnce(&mut Self, &mut Cursor) -> Vec<T>,
    ) -> Option<Vec<T>> {
        match c.peek() {
            Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Brace => {
                let g = g.clone();
                c.bump();
                let mut inner = Cursor::of_group(&g);
                Some(f(self, &mut inner))
            }
            _ => {
                let msg = format!("expected `{{` after `{word}`, found {}", c.found());
                self.error(c.span(), msg);
                None
            }
        }
    }

    /// `keyword = expr;`
    fn assigned(&mut self, c: &mut Cursor, word: &str) -> Option<Expr> {
        if !c.is_assign() {
            let msg = format!("expected `=` after `{word}`, found {}", c.found());
            self.error(c.span(), msg);
            return None;
        }
        c.bump();
        let e = self.expr(c, 0)?;
        if !c.eat_punct(';') {
            let msg = format!(
                "expected `;` after the `{word}` expression, found {}",
                c.found()
            );
            self.error(c.span(), msg);
        }
        Some(e)
    }

    /// Comma-separated items (trailing comma allowed); a bad item is reported and skipped.
    fn list<T>(
        &mut self,
        c: &mut Cursor,
        mut item: impl FnMut(&mut Self, &mut Cursor) -> Option<T>,
    ) -> Vec<T> {
        let mut out = Vec::new();
        while !c.at_end() {
            let before = self.diags.0.len();
            match item(self, c) {
                Some(x) if self.diags.0.len() == before => {
                    out.push(x);
                    if c.at_end() {
                        break;
                    }
                    if !c.eat_punct(',') {
                        let msg = format!("expected `,` between items, found {}", c.found());
                        self.error(c.span(), msg);
                        c.skip_past_comma();
                    }
                }
                _ => c.skip_past_comma(),
            }
        }
        out
    }

    fn ident(&mut self, c: &mut Cursor, what: &str) -> Option<Ident> {
        match c.peek() {
            Some(TokenTree::Ident(i)) => {
                let i = i.clone();
                c.bump();
                Some(i)
            }
            _ => {
                let msg = format!("expected {what}, found {}", c.found());
                self.error(c.span(), msg);
                None
            }
        }
    }

    /// `name { key = value, ... }` after `point` or `body`.
    fn element(&mut self, c: &mut Cursor, word: &str) -> Option<Element> {
        let name = self.ident(c, &format!("the name of the {word}"))?;
        let fields = self.braced(c, word, |p, g| p.list(g, Self::field))?;
        Some(Element { name, fields })
    }

    /// `key = value` inside a point or body.
    fn field(&mut self, c: &mut Cursor) -> Option<Field> {
        let key = self.ident(c, "a field name (mass, inertia, position, angle, rotation)")?;
        if !c.is_assign() {
            let msg = format!("expected `=` after `{key}`, found {}", c.found());
            self.error(c.span(), msg);
            return None;
        }
        c.bump();
        let value = self.value(c)?;
        Some(Field { key, value })
    }

    /// An expression, or a tuple `(a, b, ...)`: parentheses holding a comma at their top
    /// level.
    fn value(&mut self, c: &mut Cursor) -> Option<Value> {
        if let Some(TokenTree::Group(g)) = c.peek().cloned()
            && g.delimiter() == Delimiter::Parenthesis
            && g.stream()
                .into_iter()
                .any(|t| matches!(&t, TokenTree::Punct(p) if p.as_char() == ','))
        {
            c.bump();
            let mut inner = Cursor::of_group(&g);
            let items = self.list(&mut inner, |p, g| p.expr(g, 1));
            return Some(Value::Tuple {
                span: g.span(),
                items,
            });
        }
        self.expr(c, 0).map(Value::Expr)
    }

    /// `name = expr`.
    fn binding(&mut self, c: &mut Cursor) -> Option<Binding> {
        let name = self.ident(c, "a name")?;
        if !c.is_assign() {
            let msg = format!("expected `=` after `{name}`, found {}", c.found());
            self.error(c.span(), msg);
            return None;
        }
        c.bump();
        let value = self.expr(c, 0)?;
        Some(Binding { name, value })
    }

    /// `name` or `name[size]`.
    fn declared(&mut self, c: &mut Cursor) -> Option<Declared> {
        let name = self.ident(c, "a name")?;
        let size = match c.peek() {
            Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Bracket => {
                let g = g.clone();
                c.bump();
                let mut inner = Cursor::of_group(&g);
                let e = self.expr(&mut inner, 0)?;
                self.expect_end(&inner, "the size in `[...]`");
                Some(e)
            }
            _ => None,
        };
        Some(Declared { name, size })
    }

    /// `[a, b, ...]`.
    fn row(&mut self, c: &mut Cursor) -> Option<Row> {
        match c.peek() {
            Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Bracket => {
                let g = g.clone();
                c.bump();
                let mut inner = Cursor::of_group(&g);
                let entries = self.list(&mut inner, |p, g| p.expr(g, 0));
                Some(Row {
                    span: g.span(),
                    entries,
                })
            }
            _ => {
                let msg = format!("expected a matrix row `[a, b, ...]`, found {}", c.found());
                self.error(c.span(), msg);
                None
            }
        }
    }

    /// `lhs = rhs`.
    fn equation(&mut self, c: &mut Cursor) -> Option<Equation> {
        let lhs = self.expr(c, 0)?;
        if !c.is_assign() {
            let msg = format!("expected `=` in the equation, found {}", c.found());
            self.error(c.span(), msg);
            return None;
        }
        c.bump();
        let rhs = self.expr(c, 0)?;
        Some(Equation { lhs, rhs })
    }

    fn expect_end(&mut self, c: &Cursor, what: &str) {
        if !c.at_end() {
            let msg = format!("expected the end of {what}, found {}", c.found());
            self.error(c.span(), msg);
        }
    }

    // ---- expressions -----------------------------------------------------------------------

    /// Reject nesting deeper than [`MAX_DEPTH`] (the parser recurses).
    fn depth_ok(&mut self, c: &Cursor, depth: usize) -> bool {
        if depth > MAX_DEPTH {
            self.error(
                c.span(),
                format!("expression nested deeper than {MAX_DEPTH} levels"),
            );
            return false;
        }
        true
    }

    /// `next (op next)*`, left-associative, for one precedence level.
    fn binary_chain(
        &mut self,
        c: &mut Cursor,
        depth: usize,
        ops: &[(char, BinOp)],
        next: fn(&mut Self, &mut Cursor, usize) -> Option<Expr>,
    ) -> Option<Expr> {
        let mut lhs = next(self, c, depth)?;
        let mut h = height(&lhs);
        while let Some(&(_, op)) = ops.iter().find(|(ch, _)| c.is_punct(*ch)) {
            let at = c.span();
            c.bump();
            let rhs = next(self, c, depth)?;
            h = h.max(height(&rhs)) + 1;
            if h > MAX_HEIGHT {
                self.error(
                    at,
                    format!("expression too long: more than {MAX_OPERATORS} operators in a row (write a long sum with `sum(i in a..=b, ...)`, or split it with `let`)"),
                );
                return None;
            }
            lhs = Expr {
                span: lhs.span,
                kind: ExprKind::Binary {
                    op,
                    lhs: Box::new(lhs),
                    rhs: Box::new(rhs),
                },
            };
        }
        Some(lhs)
    }

    fn expr(&mut self, c: &mut Cursor, depth: usize) -> Option<Expr> {
        if !self.depth_ok(c, depth) {
            return None;
        }
        self.binary_chain(
            c,
            depth,
            &[('+', BinOp::Add), ('-', BinOp::Sub)],
            Self::term,
        )
    }

    fn term(&mut self, c: &mut Cursor, depth: usize) -> Option<Expr> {
        self.binary_chain(
            c,
            depth,
            &[('*', BinOp::Mul), ('/', BinOp::Div)],
            Self::unary,
        )
    }

    fn unary(&mut self, c: &mut Cursor, depth: usize) -> Option<Expr> {
        if !self.depth_ok(c, depth) {
            return None;
        }
        let span = c.span();
        if c.eat_punct('-') {
            let x = self.unary(c, depth + 1)?;
            return Some(Expr {
                span,
                kind: ExprKind::Neg(Box::new(x)),
            });
        }
        if c.eat_punct('+') {
            return self.unary(c, depth + 1);
        }
        self.power(c, depth)
    }

    /// `atom ^ exponent`, right-associative, binding tighter than unary minus.
    fn power(&mut self, c: &mut Cursor, depth: usize) -> Option<Expr> {
        let base = self.atom(c, depth)?;
        if c.eat_punct('^') {
            let e = self.exponent(c, depth + 1)?;
            return Some(Expr {
                span: base.span,
                kind: ExprKind::Binary {
                    op: BinOp::Pow,
                    lhs: Box::new(base),
                    rhs: Box::new(e),
                },
            });
        }
        Some(base)
    }

    fn exponent(&mut self, c: &mut Cursor, depth: usize) -> Option<Expr> {
        if !self.depth_ok(c, depth) {
            return None;
        }
        let span = c.span();
        if c.eat_punct('-') {
            let x = self.exponent(c, depth + 1)?;
            return Some(Expr {
                span,
                kind: ExprKind::Neg(Box::new(x)),
            });
        }
        if c.eat_punct('+') {
            return self.exponent(c, depth + 1);
        }
        self.power(c, depth)
    }

    fn atom(&mut self, c: &mut Cursor, depth: usize) -> Option<Expr> {
        let span = c.span();
        match c.peek().cloned() {
            Some(TokenTree::Literal(lit)) => {
                c.bump();
                let text = lit.to_string();
                match servo_cas::number::parse_decimal(&text) {
                    Some(r) if !in_f64_range(&r) => {
                        self.error(
                            span,
                            format!("the number `{text}` is out of range: numbers are at most 1e308 in magnitude, and those that are not 0 at least 1e-308 (what an f64 can hold)"),
                        );
                        None
                    }
                    Some(r) => Some(Expr {
                        span,
                        kind: ExprKind::Number(r),
                    }),
                    None => {
                        let msg = if text.starts_with(['"', '\'', 'b', 'c', 'r']) {
                            format!("expected a number, found the literal `{text}`")
                        } else {
                            format!(
                                "malformed number `{text}`: write a plain decimal like `5`, `0.1` or `1e-3` (no suffix)"
                            )
                        };
                        self.error(span, msg);
                        None
                    }
                }
            }
            Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Parenthesis => {
                c.bump();
                let mut inner = Cursor::of_group(&g);
                if inner.at_end() {
                    self.error(g.span(), "expected an expression inside `( )`");
                    return None;
                }
                let e = self.expr(&mut inner, depth + 1)?;
                self.expect_end(&inner, "the parenthesized expression");
                Some(e)
            }
            Some(TokenTree::Ident(name)) => {
                c.bump();
                match c.peek().cloned() {
                    Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Parenthesis => {
                        c.bump();
                        let mut inner = Cursor::of_group(&g);
                        if name == "sum" {
                            return self.sum(&mut inner, span, depth + 1);
                        }
                        let args = self.list(&mut inner, |p, g| p.expr(g, depth + 1));
                        Some(Expr {
                            span,
                            kind: ExprKind::Call { func: name, args },
                        })
                    }
                    Some(TokenTree::Group(g)) if g.delimiter() == Delimiter::Bracket => {
                        c.bump();
                        let mut inner = Cursor::of_group(&g);
                        if inner.at_end() {
                            self.error(g.span(), format!("expected an index inside `{name}[ ]`"));
                            return None;
                        }
                        let index = self.expr(&mut inner, depth + 1)?;
                        self.expect_end(&inner, "the index");
                        Some(Expr {
                            span,
                            kind: ExprKind::Index {
                                name,
                                index: Box::new(index),
                            },
                        })
                    }
                    _ => Some(Expr {
                        span,
                        kind: ExprKind::Name(name),
                    }),
                }
            }
            _ => {
                let msg = format!(
                    "expected an expression (a number, a name, a function call or `(`), found {}",
                    c.found()
                );
                self.error(span, msg);
                None
            }
        }
    }

    /// `sum(i in lo..=hi, body)`.
    fn sum(&mut self, c: &mut Cursor, span: Span, depth: usize) -> Option<Expr> {
        let var = self.ident(c, "the summation variable in `sum(i in a..=b, expr)`")?;
        if !c.is_ident("in") {
            let msg = format!(
                "expected `in` after the summation variable `{var}`, found {}",
                c.found()
            );
            self.error(c.span(), msg);
            return None;
        }
        c.bump();
        let lo = self.expr(c, depth)?;
        let inclusive = (0..3).all(|k| matches!(c.toks.get(c.pos + k), Some(TokenTree::Punct(p)) if p.as_char() == ['.', '.', '='][k]));
        if inclusive {
            c.pos += 3;
        } else {
            let msg = format!(
                "expected `..=` in the summation range (ranges are inclusive: `1..=f`), found {}",
                c.found()
            );
            self.error(c.span(), msg);
            return None;
        }
        let hi = self.expr(c, depth)?;
        if !c.eat_punct(',') {
            let msg = format!(
                "expected `,` after the summation range, found {}",
                c.found()
            );
            self.error(c.span(), msg);
            return None;
        }
        let body = self.expr(c, depth)?;
        self.expect_end(c, "`sum(...)`");
        Some(Expr {
            span,
            kind: ExprKind::Sum {
                var,
                lo: Box::new(lo),
                hi: Box::new(hi),
                body: Box::new(body),
            },
        })
    }
}

/// The candidate closest to `word` by edit distance, if it is close: one edit for words of
/// two to five letters, two from six letters, none for a single letter (every one-letter
/// name is one edit from every other, so a hint there would be arbitrary). Words longer
/// than [`MAX_HINT_LEN`] get no hint (the edit distance is quadratic in the length).
pub(crate) fn closest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let len = word.chars().count();
    if len > MAX_HINT_LEN {
        return None;
    }
    let allowed = match len {
        0 | 1 => 0,
        2..=5 => 1,
        _ => 2,
    };
    candidates
        .iter()
        .filter(|k| k.chars().count().abs_diff(len) <= allowed)
        .map(|k| (edit_distance(word, k), *k))
        .filter(|(d, _)| *d <= allowed && *d > 0)
        .min()
        .map(|(_, k)| k)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1];
        for (j, cb) in b.iter().enumerate() {
            let cost = usize::from(ca != *cb);
            cur.push((prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1));
        }
        prev = cur;
    }
    prev[b.len()]
}
