//! Printing as readable math: `m1 + m2*cos(alpha)^2`, `-k*s1/m2`, `sqrt(2)/2`.
//!
//! The output is deterministic (it follows the canonical order, plus one presentational
//! rule: a sum's constant term is printed last) and parses back to the same expression
//! with [`Cas::parse`](crate::Cas::parse).

use std::fmt::Write;

use num_traits::{One, Signed};

use crate::cas::Cas;
use crate::expr::{ExprId, Node};
use crate::number::{self, Rational};

const SUM: u8 = 1;
const PRODUCT: u8 = 2;
const UNARY: u8 = 3;
const POWER: u8 = 4;
const ATOM: u8 = 5;

impl Cas {
    /// The expression as readable, re-parseable text.
    pub fn print(&self, e: ExprId) -> String {
        let mut out = String::new();
        self.write(&mut out, e, 0);
        out
    }

    fn write(&self, out: &mut String, e: ExprId, min: u8) {
        let (text, prec) = self.render(e);
        if prec < min {
            out.push('(');
            out.push_str(&text);
            out.push(')');
        } else {
            out.push_str(&text);
        }
    }

    fn render(&self, e: ExprId) -> (String, u8) {
        match self.node(e) {
            Node::Num(r) => render_number(r),
            Node::Pi => ("pi".into(), ATOM),
            Node::Sym(s) => (self.symbol_name(*s).to_owned(), ATOM),
            Node::Undefined => ("undefined".into(), ATOM),
            Node::Func(f, x) => {
                let mut s = format!("{}(", f.name());
                self.write(&mut s, *x, 0);
                s.push(')');
                (s, ATOM)
            }
            Node::Add(terms) => {
                let mut order: Vec<ExprId> = terms.to_vec();
                if self.as_number(order[0]).is_some() {
                    order.rotate_left(1);
                }
                let mut s = String::new();
                for (i, t) in order.iter().enumerate() {
                    let (text, prec) = self.render(*t);
                    if i == 0 {
                        s.push_str(&text);
                    } else if let Some(rest) = text.strip_prefix('-').filter(|_| prec <= UNARY) {
                        s.push_str(" - ");
                        s.push_str(rest);
                    } else {
                        s.push_str(" + ");
                        s.push_str(&text);
                    }
                }
                (s, SUM)
            }
            Node::Mul(_) => self.render_product(e),
            Node::Pow(b, x) => {
                if let Some(r) = self.as_number(*x)
                    && r.is_negative()
                {
                    return self.render_product(e);
                }
                if self.as_number(*x) == Some(&number::ratio(1, 2)) {
                    let mut s = String::from("sqrt(");
                    self.write(&mut s, *b, 0);
                    s.push(')');
                    return (s, ATOM);
                }
                let mut s = String::new();
                self.write(&mut s, *b, ATOM);
                s.push('^');
                self.write(&mut s, *x, ATOM);
                (s, POWER)
            }
        }
    }

    /// A product, with factors of negative exponent written as a denominator.
    fn render_product(&self, e: ExprId) -> (String, u8) {
        let factors: Vec<ExprId> = match self.node(e) {
            Node::Mul(fs) => fs.to_vec(),
            _ => vec![e],
        };
        let mut coeff = Rational::one();
        let mut numer: Vec<String> = Vec::new();
        let mut denom: Vec<String> = Vec::new();
        for f in factors {
            match self.node(f) {
                Node::Num(r) => coeff = r.clone(),
                Node::Pow(b, x) if self.as_number(*x).is_some_and(|r| r.is_negative()) => {
                    let r = -self.as_number(*x).cloned().unwrap_or_default();
                    let mut s = String::new();
                    if r.is_one() {
                        self.write(&mut s, *b, POWER);
                    } else if r == number::ratio(1, 2) {
                        s.push_str("sqrt(");
                        self.write(&mut s, *b, 0);
                        s.push(')');
                    } else {
                        self.write(&mut s, *b, ATOM);
                        s.push('^');
                        s.push_str(&self.render_exponent(&r));
                    }
                    denom.push(s);
                }
                _ => {
                    let mut s = String::new();
                    self.write(&mut s, f, POWER);
                    numer.push(s);
                }
            }
        }
        let negative = coeff.is_negative();
        let coeff = coeff.abs();
        if !coeff.numer().is_one() || numer.is_empty() {
            numer.insert(0, coeff.numer().to_string());
        }
        // A numeric denominator beside a sum in the denominator is written on its own
        // (`x/2/(a + b)`): `x/(2*(a + b))` would parse as `x/(2*a + 2*b)`, another node.
        let separate_number = !coeff.denom().is_one() && denom.iter().any(|d| d.starts_with('('));
        if !coeff.denom().is_one() && !separate_number {
            denom.insert(0, coeff.denom().to_string());
        }
        let mut s = String::new();
        if negative {
            s.push('-');
        }
        s.push_str(&numer.join("*"));
        if separate_number {
            let _ = write!(s, "/{}", coeff.denom());
        }
        if !denom.is_empty() {
            s.push('/');
            if denom.len() == 1 {
                s.push_str(&denom[0]);
            } else {
                let _ = write!(s, "({})", denom.join("*"));
            }
        }
        let prec = if negative {
            UNARY
        } else if numer.len() == 1 && denom.is_empty() {
            POWER
        } else {
            PRODUCT
        };
        (s, prec)
    }

    fn render_exponent(&self, r: &Rational) -> String {
        let (text, prec) = render_number(r);
        if prec < ATOM {
            format!("({text})")
        } else {
            text
        }
    }
}

fn render_number(r: &Rational) -> (String, u8) {
    let text = if r.denom().is_one() {
        r.numer().to_string()
    } else {
        format!("{}/{}", r.numer(), r.denom())
    };
    let prec = if r.is_negative() {
        UNARY
    } else if r.denom().is_one() {
        ATOM
    } else {
        PRODUCT
    };
    (text, prec)
}
