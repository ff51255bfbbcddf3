//! Spanned errors, collected rather than thrown one at a time.

use std::fmt;

use proc_macro2::Span;

/// One error at a source position: what is wrong and what would be right.
#[derive(Debug, Clone)]
pub struct Diagnostic {
    /// The offending token.
    pub span: Span,
    /// The message, e.g. "expected `=` after the parameter name, found `,`".
    pub message: String,
}

impl Diagnostic {
    /// A diagnostic at `span`.
    pub fn new(span: Span, message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            span,
            message: message.into(),
        }
    }

    /// 1-based line and 1-based column of the start of the span (as editors count). Only
    /// meaningful for sources parsed from text; inside a proc macro the compiler renders
    /// the span itself.
    pub fn line_column(&self) -> (usize, usize) {
        let start = self.span.start();
        (start.line, start.column + 1)
    }

    /// `file:line:column: error: message`, with the source line and a caret under the token.
    pub fn render(&self, file: &str, source: &str) -> String {
        let (line, column) = self.line_column();
        let mut out = format!("{file}:{line}:{column}: error: {}\n", self.message);
        if let Some(text) = source.lines().nth(line.saturating_sub(1)) {
            let width = {
                let (s, e) = (self.span.start(), self.span.end());
                if s.line == e.line && e.column > s.column {
                    e.column - s.column
                } else {
                    1
                }
            };
            let chars: Vec<char> = text.chars().collect();
            if chars.len() <= CONTEXT {
                let before = &chars[..(column - 1).min(chars.len())];
                out.push_str(&format!(
                    "  | {text}\n  | {}{}\n",
                    padding(before),
                    "^".repeat(width)
                ));
            } else {
                // A long line (a generated one-line model) shows a window around the column.
                let at = (column - 1).min(chars.len());
                let from = at.saturating_sub(CONTEXT / 3).min(chars.len() - CONTEXT);
                let to = from + CONTEXT;
                let shown: String = chars[from..to].iter().collect();
                let before = if from > 0 { "…" } else { "" };
                let after = if to < chars.len() { "…" } else { "" };
                out.push_str(&format!(
                    "  | {before}{shown}{after}\n  | {}{}{}\n",
                    if from > 0 { " " } else { "" },
                    padding(&chars[from..at]),
                    "^".repeat(width.min(to.saturating_sub(at)).max(1))
                ));
            }
        }
        out
    }
}

/// What goes under `shown` before the caret: a tab where the line has one (so the caret
/// lands under the token whatever the terminal's tab width), a space for anything else.
fn padding(shown: &[char]) -> String {
    shown
        .iter()
        .map(|c| if *c == '\t' { '\t' } else { ' ' })
        .collect()
}

/// The most characters of a source line an error shows.
const CONTEXT: usize = 500;

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (line, column) = self.line_column();
        write!(f, "{line}:{column}: {}", self.message)
    }
}

/// All errors of one stage. Never empty when returned as an error.
#[derive(Debug, Clone, Default)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// Record an error.
    pub fn push(&mut self, span: Span, message: impl Into<String>) {
        self.0.push(Diagnostic::new(span, message));
    }

    /// Whether no error was recorded.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The errors, in source order of discovery.
    pub fn iter(&self) -> impl Iterator<Item = &Diagnostic> {
        self.0.iter()
    }

    /// Every error rendered against its source text.
    pub fn render(&self, file: &str, source: &str) -> String {
        self.0.iter().map(|d| d.render(file, source)).collect()
    }
}

impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, d) in self.0.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{d}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostics {}
