//! A parser for the DSL's expression grammar, over text.
//!
//! ```text
//! expr     := term (('+' | '-') term)*
//! term     := unary (('*' | '/') unary)*
//! unary    := ('-' | '+') unary | power
//! power    := atom ('^' exponent)?          // right-associative
//! exponent := ('-' | '+') exponent | power   // so x^-2 is x^(-2)
//! atom     := number | 'pi' | name | func '(' expr ')' | '(' expr ')'
//! name     := ident ('[' integer ']')* | 'der' '(' name ')'
//! ```
//! `^` binds tighter than unary minus (`-x^2` is `-(x^2)`); decimal literals are exact
//! (`0.5` is 1/2, `1e-3` is 1/1000). Every name other than `pi` and the functions is a
//! symbol. The model compiler parses the same grammar over proc-macro2 tokens; this one
//! serves tests, tools and the `parse(print(e)) == e` round trip.

use std::fmt;

use num_traits::One;

use crate::cas::Cas;
use crate::expr::{ExprId, Func};
use crate::number::{self, Rational};

/// A syntax error with its byte offset in the input.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// Byte offset of the offending token.
    pub offset: usize,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at offset {}: {}", self.offset, self.message)
    }
}

impl std::error::Error for ParseError {}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(Rational),
    Ident(String),
    Op(char),
    End,
}

struct Lexer {
    toks: Vec<(Tok, usize)>,
    pos: usize,
}

fn lex(src: &str) -> Result<Vec<(Tok, usize)>, ParseError> {
    let bytes = src.as_bytes();
    let mut i = 0;
    let mut out = Vec::new();
    while i < bytes.len() {
        let c = bytes[i] as char;
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c.is_ascii_digit()
            || (c == '.' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit))
        {
            let start = i;
            while i < bytes.len() && bytes[i].is_ascii_digit() {
                i += 1;
            }
            if i < bytes.len() && bytes[i] == b'.' {
                i += 1;
                while i < bytes.len() && bytes[i].is_ascii_digit() {
                    i += 1;
                }
            }
            if i < bytes.len() && (bytes[i] == b'e' || bytes[i] == b'E') {
                let mut j = i + 1;
                if j < bytes.len() && (bytes[j] == b'-' || bytes[j] == b'+') {
                    j += 1;
                }
                let es = j;
                while j < bytes.len() && bytes[j].is_ascii_digit() {
                    j += 1;
                }
                if j > es {
                    i = j;
                }
            }
            let value = number::parse_decimal(&src[start..i]).ok_or_else(|| ParseError {
                offset: start,
                message: "malformed number literal (or exponent beyond ±10000)".into(),
            })?;
            out.push((Tok::Num(value), start));
        } else if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            out.push((Tok::Ident(src[start..i].to_owned()), start));
        } else if "+-*/^()[],".contains(c) {
            out.push((Tok::Op(c), i));
            i += 1;
        } else {
            return Err(ParseError {
                offset: i,
                message: format!(
                    "unexpected character `{c}`; expected a number, a name, an operator or a parenthesis"
                ),
            });
        }
    }
    out.push((Tok::End, src.len()));
    Ok(out)
}

impl Lexer {
    fn peek(&self) -> &Tok {
        &self.toks[self.pos].0
    }
    fn offset(&self) -> usize {
        self.toks[self.pos].1
    }
    fn bump(&mut self) -> Tok {
        let t = self.toks[self.pos].0.clone();
        if self.pos + 1 < self.toks.len() {
            self.pos += 1;
        }
        t
    }
    fn eat(&mut self, c: char) -> bool {
        if self.peek() == &Tok::Op(c) {
            self.bump();
            true
        } else {
            false
        }
    }
    fn expect(&mut self, c: char, what: &str) -> Result<(), ParseError> {
        if self.eat(c) {
            Ok(())
        } else {
            Err(self.error(&format!("expected `{c}` {what}")))
        }
    }
    fn error(&self, msg: &str) -> ParseError {
        let found = match self.peek() {
            Tok::Num(r) => format!("number `{r}`"),
            Tok::Ident(s) => format!("`{s}`"),
            Tok::Op(c) => format!("`{c}`"),
            Tok::End => "end of input".into(),
        };
        ParseError {
            offset: self.offset(),
            message: format!("{msg}, found {found}"),
        }
    }
}

/// Nesting deeper than this is rejected rather than risking the stack.
const MAX_DEPTH: usize = 256;

impl Cas {
    /// Parse an expression (see the module docs for the grammar).
    pub fn parse(&mut self, src: &str) -> Result<ExprId, ParseError> {
        let mut lx = Lexer {
            toks: lex(src)?,
            pos: 0,
        };
        let e = self.parse_expr(&mut lx, 0)?;
        if lx.peek() != &Tok::End {
            return Err(lx.error("expected an operator or the end of the expression"));
        }
        Ok(e)
    }

    fn parse_expr(&mut self, lx: &mut Lexer, depth: usize) -> Result<ExprId, ParseError> {
        if depth > MAX_DEPTH {
            return Err(ParseError {
                offset: lx.offset(),
                message: format!("expression nested deeper than {MAX_DEPTH} levels"),
            });
        }
        let mut terms = vec![self.parse_term(lx, depth)?];
        loop {
            if lx.eat('+') {
                terms.push(self.parse_term(lx, depth)?);
            } else if lx.eat('-') {
                let t = self.parse_term(lx, depth)?;
                terms.push(self.neg(t));
            } else {
                break;
            }
        }
        Ok(if terms.len() == 1 {
            terms[0]
        } else {
            self.add(&terms)
        })
    }

    fn parse_term(&mut self, lx: &mut Lexer, depth: usize) -> Result<ExprId, ParseError> {
        let mut acc = self.parse_unary(lx, depth)?;
        loop {
            if lx.eat('*') {
                let r = self.parse_unary(lx, depth)?;
                acc = self.mul2(acc, r);
            } else if lx.eat('/') {
                let r = self.parse_unary(lx, depth)?;
                acc = self.div(acc, r);
            } else {
                break;
            }
        }
        Ok(acc)
    }

    fn parse_unary(&mut self, lx: &mut Lexer, depth: usize) -> Result<ExprId, ParseError> {
        if depth > MAX_DEPTH {
            return Err(ParseError {
                offset: lx.offset(),
                message: format!("expression nested deeper than {MAX_DEPTH} levels"),
            });
        }
        if lx.eat('-') {
            let x = self.parse_unary(lx, depth + 1)?;
            return Ok(self.neg(x));
        }
        if lx.eat('+') {
            return self.parse_unary(lx, depth + 1);
        }
        self.parse_power(lx, depth)
    }

    fn parse_power(&mut self, lx: &mut Lexer, depth: usize) -> Result<ExprId, ParseError> {
        let base = self.parse_atom(lx, depth)?;
        if lx.eat('^') {
            let e = self.parse_exponent(lx, depth + 1)?;
            return Ok(self.pow(base, e));
        }
        Ok(base)
    }

    fn parse_exponent(&mut self, lx: &mut Lexer, depth: usize) -> Result<ExprId, ParseError> {
        if depth > MAX_DEPTH {
            return Err(ParseError {
                offset: lx.offset(),
                message: format!("expression nested deeper than {MAX_DEPTH} levels"),
            });
        }
        if lx.eat('-') {
            let x = self.parse_exponent(lx, depth + 1)?;
            return Ok(self.neg(x));
        }
        if lx.eat('+') {
            return self.parse_exponent(lx, depth + 1);
        }
        self.parse_power(lx, depth)
    }

    fn parse_atom(&mut self, lx: &mut Lexer, depth: usize) -> Result<ExprId, ParseError> {
        match lx.peek().clone() {
            Tok::Num(r) => {
                lx.bump();
                Ok(self.number(r))
            }
            Tok::Op('(') => {
                lx.bump();
                let e = self.parse_expr(lx, depth + 1)?;
                lx.expect(')', "to close the parenthesis")?;
                Ok(e)
            }
            Tok::Ident(name) => {
                lx.bump();
                if name == "pi" {
                    return Ok(self.pi());
                }
                if name == "undefined" {
                    return Ok(self.undefined());
                }
                if name == "sqrt" || Func::from_name(&name).is_some() {
                    lx.expect('(', &format!("after the function name `{name}`"))?;
                    let x = self.parse_expr(lx, depth + 1)?;
                    lx.expect(')', "to close the function argument")?;
                    return Ok(match Func::from_name(&name) {
                        Some(f) => self.func(f, x),
                        None => self.sqrt(x),
                    });
                }
                if name == "der" {
                    lx.expect('(', "after `der`")?;
                    let inner = self.parse_name(lx)?;
                    lx.expect(')', "to close `der(...)`")?;
                    return Ok(self.sym(&format!("der({inner})")));
                }
                let full = self.parse_indices(lx, name)?;
                Ok(self.sym(&full))
            }
            _ => Err(lx.error("expected a number, a name, a function or `(`")),
        }
    }

    fn parse_name(&mut self, lx: &mut Lexer) -> Result<String, ParseError> {
        match lx.peek().clone() {
            Tok::Ident(name) if name != "der" => {
                lx.bump();
                self.parse_indices(lx, name)
            }
            Tok::Ident(_) => {
                lx.bump();
                lx.expect('(', "after `der`")?;
                let inner = self.parse_name(lx)?;
                lx.expect(')', "to close `der(...)`")?;
                Ok(format!("der({inner})"))
            }
            _ => Err(lx.error("expected a coordinate name")),
        }
    }

    fn parse_indices(&mut self, lx: &mut Lexer, mut name: String) -> Result<String, ParseError> {
        while lx.eat('[') {
            match lx.bump() {
                Tok::Num(r) if r.denom().is_one() => name.push_str(&format!("[{}]", r.numer())),
                _ => {
                    return Err(ParseError {
                        offset: lx.toks[lx.pos.saturating_sub(1)].1,
                        message: "expected an integer index".into(),
                    });
                }
            }
            lx.expect(']', "to close the index")?;
        }
        Ok(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_are_exact() {
        let mut cas = Cas::new();
        let e = cas.parse("0.1").unwrap();
        assert_eq!(cas.as_number(e), Some(&crate::number::ratio(1, 10)));
        let e = cas.parse("2.5e-3").unwrap();
        assert_eq!(cas.as_number(e), Some(&crate::number::ratio(1, 400)));
        let one = cas.parse("1.").unwrap();
        assert!(cas.as_number(one).unwrap().is_one());
    }

    #[test]
    fn errors_point_at_the_token() {
        let mut cas = Cas::new();
        let err = cas.parse("x + * y").unwrap_err();
        assert_eq!(err.offset, 4);
        assert!(err.message.contains("expected a number"), "{err}");
        let err = cas.parse("sin x").unwrap_err();
        assert_eq!(err.offset, 4);
        let err = cas.parse("(x + 1").unwrap_err();
        assert!(err.message.contains("to close the parenthesis"), "{err}");
        let err = cas.parse("x $ 2").unwrap_err();
        assert_eq!(err.offset, 2);
        let ok = "(".repeat(250) + "x" + &")".repeat(250);
        assert!(cas.parse(&ok).is_ok());
        let deep = "(".repeat(2000) + "x" + &")".repeat(2000);
        assert!(
            cas.parse(&deep)
                .unwrap_err()
                .message
                .contains("nested deeper")
        );
    }
}
