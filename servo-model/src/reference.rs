//! Reference expressions (DESIGN.md, "Trajectories"): `--traj z=0.2*sin(2*pi*t)`, any
//! expression in `t` of the DSL's expression language, with `smoothstep(z0, z1, t0, tf, s)`
//! as a function of t, and exact derivatives up to the order a formulation reads.
//!
//! The derivatives come from the CAS by the chain rule on a jet: each smoothstep occurrence
//! σ is a symbol with symbols for its derivatives σ', σ'', …, and
//! `d/dt e(t, σ, σ', …) = ∂e/∂t + Σ ∂e/∂σ^(j) · σ^(j+1)`. The smoothsteps' own derivatives
//! are the runtime's exact ones, so nothing is approximated, and the smoothstep's piecewise
//! definition (constant outside [t0, tf]) stays where it belongs.

use std::cell::RefCell;
use std::fmt;

use servo_cas::{Cas, ExprId, Program, Symbol};
use servo_runtime::{PreparedSmoothstep, Smoothstep, Trajectory};

use crate::diagnostic::Diagnostics;
use crate::front::ast::{Expr, ExprKind};
use crate::front::constant::{apply, binary, function};
use crate::front::parser::parse_expression;

/// Why a reference expression was refused: the diagnostics, rendered against its text.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceError {
    /// The rendered errors (`1:COLUMN: error: …` with the text and a caret).
    pub message: String,
}

impl fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ReferenceError {}

/// A reference z_d(t) given as an expression, with its derivatives up to an order.
#[derive(Debug)]
pub struct ExpressionReference {
    text: String,
    /// Inputs `t`, then per smoothstep its value and derivatives 0 … order + 1; outputs z_d,
    /// ż_d, … up to the order.
    program: Program,
    smoothsteps: Vec<Smoothstep>,
    prepared: Vec<PreparedSmoothstep>,
    order: usize,
    /// Whether it takes `abs` of something that varies in time (a kink where it changes
    /// sign: no derivative is continuous there).
    kinked: bool,
    /// Whether it is one smoothstep and nothing else.
    lone: bool,
    /// Inputs, temporaries and smoothstep jets of one evaluation.
    scratch: RefCell<Scratch>,
}

#[derive(Debug, Default)]
struct Scratch {
    inputs: Vec<f64>,
    temps: Vec<f64>,
    outputs: Vec<f64>,
}

impl ExpressionReference {
    /// Compile `text` (an expression in `t`) with its derivatives up to `order`.
    pub fn compile(text: &str, order: usize) -> Result<ExpressionReference, ReferenceError> {
        // `column C: error: …`, the text and a caret under the column (one line: no line
        // numbers).
        let fail = |d: Diagnostics| ReferenceError {
            message: d
                .iter()
                .map(|x| {
                    let (_, column) = x.line_column();
                    let rendered = x.render("", text);
                    let body = rendered
                        .split_once(": error: ")
                        .map_or(rendered.as_str(), |(_, b)| b);
                    format!("column {column}: {body}")
                })
                .collect::<String>()
                .trim_end()
                .to_owned(),
        };
        let ast = parse_expression(text).map_err(fail)?;
        let mut cas = Cas::new();
        let time = cas.symbol("t");
        let mut lowering = Lowering {
            cas: &mut cas,
            time,
            smoothsteps: Vec::new(),
            jets: Vec::new(),
            order,
            kinked: false,
            diags: Diagnostics::default(),
        };
        let value = lowering.expr(&ast);
        let (Some(value), true) = (value, lowering.diags.is_empty()) else {
            return Err(fail(lowering.diags));
        };
        let Lowering {
            smoothsteps,
            jets,
            kinked,
            ..
        } = lowering;
        let lone = jets.len() == 1 && value == cas.sym_expr(jets[0][0]);
        // z_d, ż_d, …: each the total derivative of the one before.
        let mut derivatives = vec![value];
        for _ in 0..order {
            let e = *derivatives.last().expect("the value");
            let mut terms = vec![cas.diff(e, time)];
            for jet in &jets {
                for j in 0..order + 1 {
                    let partial = cas.diff(e, jet[j]);
                    let next = cas.sym_expr(jet[j + 1]);
                    terms.push(cas.mul2(partial, next));
                }
            }
            derivatives.push(cas.add(&terms));
        }
        let mut inputs = vec![time];
        for jet in &jets {
            inputs.extend(jet.iter().copied());
        }
        let program =
            Program::compile(&mut cas, &inputs, &derivatives).map_err(|e| ReferenceError {
                message: format!("cannot evaluate `{text}`: {e}"),
            })?;
        let scratch = Scratch {
            inputs: vec![0.0; inputs.len()],
            temps: vec![0.0; program.len()],
            outputs: vec![0.0; order + 1],
        };
        Ok(ExpressionReference {
            text: text.to_owned(),
            program,
            prepared: smoothsteps.iter().map(Smoothstep::prepare).collect(),
            smoothsteps,
            order,
            kinked,
            lone,
            scratch: RefCell::new(scratch),
        })
    }

    /// The expression as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The highest derivative it gives.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The smoothsteps it contains, in the order written (their t0 and tf bound the run).
    pub fn smoothsteps(&self) -> &[Smoothstep] {
        &self.smoothsteps
    }

    /// The smoothstep, if the expression is one smoothstep and nothing else (a host can then
    /// evaluate it directly: the same values, without the program).
    pub fn as_smoothstep(&self) -> Option<&Smoothstep> {
        if self.lone {
            self.smoothsteps.first()
        } else {
            None
        }
    }

    /// How many derivatives are continuous everywhere: the smallest s of its smoothsteps,
    /// 0 where it takes `abs` of something that varies (a kink), `None` when every part is
    /// analytic. (Other functions are smooth where they are defined.)
    pub fn smoothness(&self) -> Option<usize> {
        if self.kinked {
            return Some(0);
        }
        self.smoothsteps.iter().map(|s| s.s).min()
    }
}

impl Trajectory for ExpressionReference {
    /// `out[j] = z_d^(j)(t)` for `j ≤ order` (NaN beyond: not derived).
    fn derivatives(&self, t: f64, out: &mut [f64]) {
        let mut s = self.scratch.borrow_mut();
        let Scratch {
            inputs,
            temps,
            outputs,
        } = &mut *s;
        inputs[0] = t;
        let width = self.order + 2;
        for (i, p) in self.prepared.iter().enumerate() {
            p.derivatives(t, &mut inputs[1 + i * width..1 + (i + 1) * width]);
        }
        self.program.eval_into(inputs, temps, outputs);
        for (j, o) in out.iter_mut().enumerate() {
            *o = outputs.get(j).copied().unwrap_or(f64::NAN);
        }
    }
}

/// The AST of a reference to a CAS expression in `t` and the smoothsteps' jets.
struct Lowering<'c> {
    cas: &'c mut Cas,
    time: Symbol,
    smoothsteps: Vec<Smoothstep>,
    /// Per smoothstep, the symbols of its value and derivatives 0 … order + 1.
    jets: Vec<Vec<Symbol>>,
    order: usize,
    /// An `abs` of something that varies was lowered.
    kinked: bool,
    diags: Diagnostics,
}

impl Lowering<'_> {
    fn expr(&mut self, e: &Expr) -> Option<ExprId> {
        match &e.kind {
            ExprKind::Number(r) => Some(self.cas.number(r.clone())),
            ExprKind::Name(n) => match n.to_string().as_str() {
                "t" => Some(self.cas.sym_expr(self.time)),
                "pi" => Some(self.cas.pi()),
                other => {
                    self.diags.push(n.span(), format!("unknown name `{other}`: a reference is an expression in the time `t` (with `pi`, the functions and `smoothstep(z0, z1, t0, tf, s)`)"));
                    None
                }
            },
            ExprKind::Index { name, .. } => {
                self.diags.push(
                    name.span(),
                    format!("`{name}[...]`: a reference has no indexed names, only `t` and `pi`"),
                );
                None
            }
            ExprKind::Sum { .. } => {
                self.diags.push(e.span, "`sum(...)` is not available in a reference: write the terms out, or add smoothsteps");
                None
            }
            ExprKind::Neg(x) => {
                let x = self.expr(x)?;
                Some(self.cas.neg(x))
            }
            ExprKind::Binary { op, lhs, rhs } => {
                let (a, b) = (self.expr(lhs), self.expr(rhs));
                Some(binary(self.cas, *op, a?, b?))
            }
            ExprKind::Call { func, args } => {
                let name = func.to_string();
                if name == "smoothstep" {
                    return self.smoothstep(e, args);
                }
                let Some(f) = function(&name) else {
                    self.diags.push(func.span(), format!("unknown function `{name}` in a reference: the functions are sin, cos, tan, exp, ln, sqrt, abs and smoothstep(z0, z1, t0, tf, s)"));
                    return None;
                };
                if args.len() != 1 {
                    self.diags.push(
                        e.span,
                        format!("`{name}` takes one argument, found {}", args.len()),
                    );
                    return None;
                }
                let x = self.expr(&args[0])?;
                if name == "abs" && !self.cas.free_symbols(x).is_empty() {
                    self.kinked = true;
                }
                Some(apply(self.cas, f, x))
            }
        }
    }

    /// `smoothstep(z0, z1, t0, tf, s)`: constant arguments, s a non-negative integer; the
    /// symbol of its value, with a jet of derivative symbols beside it.
    fn smoothstep(&mut self, e: &Expr, args: &[Expr]) -> Option<ExprId> {
        if args.len() != 5 {
            self.diags.push(
                e.span,
                format!(
                    "smoothstep takes 5 arguments (z0, z1, t0, tf, s), found {}",
                    args.len()
                ),
            );
            return None;
        }
        let mut values = [0.0; 5];
        for (slot, a) in values.iter_mut().zip(args) {
            let v = self.expr(a)?;
            if !self.cas.free_symbols(v).is_empty() {
                self.diags.push(a.span, "the arguments of smoothstep are constants (numbers, `pi` and arithmetic), not functions of `t`");
                return None;
            }
            match self.cas.eval(v, &Default::default()) {
                Ok(x) if x.is_finite() => *slot = x,
                _ => {
                    self.diags
                        .push(a.span, "this argument of smoothstep is not a finite number");
                    return None;
                }
            }
        }
        let s = values[4];
        if !(s >= 0.0 && s.fract() == 0.0 && s <= Smoothstep::MAX_S as f64) {
            self.diags.push(
                args[4].span,
                format!("s = {s} must be an integer from 0 to {}", Smoothstep::MAX_S),
            );
            return None;
        }
        let step = match Smoothstep::new(values[0], values[1], values[2], values[3], s as usize) {
            Ok(step) => step,
            Err(err) => {
                self.diags.push(e.span, err.to_string());
                return None;
            }
        };
        let i = self.smoothsteps.len();
        self.smoothsteps.push(step);
        // Names no DSL identifier can take, so they never meet `t` or `pi`.
        let jet: Vec<Symbol> = (0..self.order + 2)
            .map(|j| self.cas.symbol(&format!("smoothstep#{i}^({j})")))
            .collect();
        let value = self.cas.sym_expr(jet[0]);
        self.jets.push(jet);
        Some(value)
    }
}
