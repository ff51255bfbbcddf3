//! Common-subexpression elimination into a straight-line program.
//!
//! Hash-consing already shares every repeated subexpression; compiling the DAG reachable
//! from the outputs in topological order gives each distinct node at most one instruction
//! (instructions no output reads are removed).
//! The program is flat — every operand is an input, a constant or an earlier temporary —
//! and no instruction has more than [`Program::MAX_WIDTH`] operands (wide sums and products
//! are split into partial results), so emitted code never nests deeply or grows wide.
//! This one program is what every emitter (generated Rust, the run-time tape) consumes.

use std::collections::HashMap;

use num_traits::{Signed, ToPrimitive};

use crate::cas::Cas;
use crate::error::CasError;
use crate::expr::{ExprId, Func, Node, Symbol};
use crate::number;

/// An operand of an instruction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operand {
    /// The value of an earlier instruction.
    Temp(u32),
    /// A program input (index into [`Program::inputs`]).
    Input(u32),
    /// A constant.
    Const(f64),
}

/// One instruction; its result is the next temporary.
#[derive(Debug, Clone, PartialEq)]
pub enum Op {
    /// `Σ plus − Σ minus`.
    Sum {
        plus: Vec<Operand>,
        minus: Vec<Operand>,
    },
    /// `Π numer / Π denom`.
    Product {
        numer: Vec<Operand>,
        denom: Vec<Operand>,
    },
    /// `x^n` for an integer `n ≥ 2`.
    PowI(Operand, i32),
    /// `x^r` for a constant non-integer `r`.
    PowF(Operand, f64),
    /// `x^y` with a non-constant exponent.
    Pow(Operand, Operand),
    /// `sqrt(x)`.
    Sqrt(Operand),
    /// An elementary function.
    Func(Func, Operand),
}

/// A straight-line program: temporaries in order, then outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    /// The input symbols, in the order [`Program::eval`] expects their values.
    pub inputs: Vec<Symbol>,
    /// The instructions; instruction `k` defines `Temp(k)` and reads only earlier temps.
    pub instructions: Vec<Op>,
    /// One operand per output expression.
    pub outputs: Vec<Operand>,
}

impl Program {
    /// The largest operand count of one instruction.
    pub const MAX_WIDTH: usize = 16;

    /// Compile `outputs` over `inputs`. Errors on a symbol that is not an input and on
    /// undefined values.
    pub fn compile(
        cas: &mut Cas,
        inputs: &[Symbol],
        outputs: &[ExprId],
    ) -> Result<Program, CasError> {
        let mut c = Compiler {
            input_index: inputs
                .iter()
                .enumerate()
                .map(|(i, s)| (*s, i as u32))
                .collect(),
            memo: HashMap::new(),
            instructions: Vec::new(),
        };
        for n in cas.topological_order(outputs) {
            c.compile_node(cas, n)?;
        }
        let outputs: Vec<Operand> = outputs.iter().map(|o| c.memo[o]).collect();
        Ok(eliminate_dead(Program {
            inputs: inputs.to_vec(),
            instructions: c.instructions,
            outputs,
        }))
    }

    /// The number of instructions (temporaries).
    pub fn len(&self) -> usize {
        self.instructions.len()
    }

    /// Whether the program has no instruction (outputs are inputs or constants).
    pub fn is_empty(&self) -> bool {
        self.instructions.is_empty()
    }

    /// Evaluate without allocating: `temps.len()` must be at least [`Program::len`] and
    /// `outputs.len()` the number of outputs.
    pub fn eval_into(&self, inputs: &[f64], temps: &mut [f64], outputs: &mut [f64]) {
        for (k, op) in self.instructions.iter().enumerate() {
            let (done, _) = temps.split_at_mut(k);
            let v = |o: &Operand| match *o {
                Operand::Temp(i) => done[i as usize],
                Operand::Input(i) => inputs[i as usize],
                Operand::Const(c) => c,
            };
            temps[k] = match op {
                Op::Sum { plus, minus } => {
                    plus.iter().map(v).sum::<f64>() - minus.iter().map(v).sum::<f64>()
                }
                Op::Product { numer, denom } => {
                    let n: f64 = numer.iter().map(v).product();
                    if denom.is_empty() {
                        n
                    } else {
                        n / denom.iter().map(v).product::<f64>()
                    }
                }
                Op::PowI(x, n) => v(x).powi(*n),
                Op::PowF(x, r) => v(x).powf(*r),
                Op::Pow(x, y) => v(x).powf(v(y)),
                Op::Sqrt(x) => v(x).sqrt(),
                Op::Func(f, x) => f.apply(v(x)),
            };
        }
        for (o, out) in self.outputs.iter().zip(outputs.iter_mut()) {
            *out = match *o {
                Operand::Temp(i) => temps[i as usize],
                Operand::Input(i) => inputs[i as usize],
                Operand::Const(c) => c,
            };
        }
    }

    /// Evaluate, allocating the scratch space.
    pub fn eval(&self, inputs: &[f64]) -> Vec<f64> {
        let mut temps = vec![0.0; self.len()];
        let mut out = vec![0.0; self.outputs.len()];
        self.eval_into(inputs, &mut temps, &mut out);
        out
    }
}

struct Compiler {
    input_index: HashMap<Symbol, u32>,
    memo: HashMap<ExprId, Operand>,
    instructions: Vec<Op>,
}

impl Compiler {
    fn push(&mut self, op: Op) -> Operand {
        self.instructions.push(op);
        Operand::Temp(self.instructions.len() as u32 - 1)
    }

    /// The operand of `n`, whose children are already compiled (or are derived nodes whose
    /// children are).
    fn operand(&mut self, cas: &mut Cas, n: ExprId) -> Result<Operand, CasError> {
        if let Some(o) = self.memo.get(&n) {
            return Ok(*o);
        }
        for ch in cas.children(n) {
            if !self.memo.contains_key(&ch) {
                self.operand(cas, ch)?;
            }
        }
        self.compile_node(cas, n)
    }

    fn compile_node(&mut self, cas: &mut Cas, n: ExprId) -> Result<Operand, CasError> {
        if let Some(o) = self.memo.get(&n) {
            return Ok(*o);
        }
        let o = match cas.node(n).clone() {
            Node::Num(r) => Operand::Const(number::to_f64(&r)),
            Node::Pi => Operand::Const(std::f64::consts::PI),
            Node::Undefined => return Err(CasError::Undefined),
            Node::Sym(s) => match self.input_index.get(&s) {
                Some(i) => Operand::Input(*i),
                None => return Err(CasError::UnboundSymbol(cas.symbol_name(s).to_owned())),
            },
            Node::Add(terms) => {
                let (mut plus, mut minus) = (Vec::new(), Vec::new());
                for t in terms.iter() {
                    let (c, rest) = cas.split_coefficient(*t);
                    if c == -number::int(1) {
                        minus.push(self.operand(cas, rest)?);
                    } else if let Some(o) = self.earlier_negation(cas, *t) {
                        minus.push(o);
                    } else {
                        plus.push(self.operand(cas, *t)?);
                    }
                }
                self.sum(plus, minus)
            }
            Node::Mul(factors) => {
                let (mut numer, mut denom) = (Vec::new(), Vec::new());
                for f in factors.iter() {
                    match cas.node(*f).clone() {
                        Node::Pow(b, x) if cas.as_number(x).is_some_and(|r| r.is_negative()) => {
                            let r = -cas.as_number(x).cloned().unwrap_or_default();
                            let pos = cas.number(r);
                            let d = cas.pow(b, pos);
                            denom.push(self.operand(cas, d)?);
                        }
                        _ => numer.push(self.operand(cas, *f)?),
                    }
                }
                self.product(numer, denom)
            }
            Node::Pow(b, x) => {
                let base = self.operand(cas, b)?;
                match cas.as_number(x).cloned() {
                    Some(r) if r.is_negative() => {
                        let pos = cas.number(-r);
                        let d = cas.pow(b, pos);
                        let dop = self.operand(cas, d)?;
                        self.push(Op::Product {
                            numer: vec![Operand::Const(1.0)],
                            denom: vec![dop],
                        })
                    }
                    Some(r) if number::is_integer(&r) => match r.to_integer().to_i32() {
                        Some(k) => self.push(Op::PowI(base, k)),
                        None => self.push(Op::PowF(base, number::to_f64(&r))),
                    },
                    Some(r) if r == number::ratio(1, 2) => self.push(Op::Sqrt(base)),
                    Some(r) => self.push(Op::PowF(base, number::to_f64(&r))),
                    None => {
                        let e = self.operand(cas, x)?;
                        self.push(Op::Pow(base, e))
                    }
                }
            }
            Node::Func(f, x) => {
                let a = self.operand(cas, x)?;
                self.push(Op::Func(f, a))
            }
        };
        self.memo.insert(n, o);
        Ok(o)
    }

    /// The temporary of `−t`, if it was computed before `t`'s own: a sum then subtracts it
    /// instead of adding `t` (`λ(2x − 2y)` and `λ(−2x + 2y)` are distinct canonical
    /// products, so hash-consing alone computes both). The same value up to rounding, and to
    /// the bit when both were evaluated in the same order (negation commutes with rounding);
    /// a sum of three or more terms may be ordered differently from its negation. The earlier
    /// one is always the one kept, so two sums never read each other's and the later
    /// computation is left dead.
    fn earlier_negation(&mut self, cas: &mut Cas, t: ExprId) -> Option<Operand> {
        if !matches!(cas.node(t), Node::Add(_) | Node::Mul(_)) {
            return None;
        }
        let Some(Operand::Temp(own)) = self.memo.get(&t).copied() else {
            return None;
        };
        let negated = cas.neg(t);
        match self.memo.get(&negated).copied() {
            Some(Operand::Temp(earlier)) if earlier < own => Some(Operand::Temp(earlier)),
            _ => None,
        }
    }

    /// A sum, split into partial sums of at most `MAX_WIDTH` operands.
    fn sum(&mut self, plus: Vec<Operand>, minus: Vec<Operand>) -> Operand {
        self.bounded(plus, minus, |plus, minus| Op::Sum { plus, minus })
    }

    /// A product, split into partial products of at most `MAX_WIDTH` operands.
    fn product(&mut self, numer: Vec<Operand>, denom: Vec<Operand>) -> Operand {
        self.bounded(numer, denom, |numer, denom| Op::Product { numer, denom })
    }

    /// `make(pos, neg)`, with chunks of the longer side folded into partial results
    /// (`make(chunk, [])`) until at most `MAX_WIDTH` operands remain.
    fn bounded(
        &mut self,
        mut pos: Vec<Operand>,
        mut neg: Vec<Operand>,
        make: fn(Vec<Operand>, Vec<Operand>) -> Op,
    ) -> Operand {
        while pos.len() + neg.len() > Program::MAX_WIDTH {
            let side = if pos.len() >= neg.len() {
                &mut pos
            } else {
                &mut neg
            };
            let chunk: Vec<Operand> = side.drain(..Program::MAX_WIDTH.min(side.len())).collect();
            let t = self.push(make(chunk, Vec::new()));
            side.push(t);
        }
        self.push(make(pos, neg))
    }
}

/// Remove instructions that no output reads (a sum reads `b*c` for its term `-b*c`, so the
/// instruction of `-b*c` itself may be dead) and renumber the rest, keeping their order.
fn eliminate_dead(p: Program) -> Program {
    let n = p.instructions.len();
    let mut live = vec![false; n];
    let mark = |o: &Operand, live: &mut Vec<bool>| {
        if let Operand::Temp(i) = o {
            live[*i as usize] = true;
        }
    };
    for o in &p.outputs {
        mark(o, &mut live);
    }
    for k in (0..n).rev() {
        if live[k] {
            for o in operands(&p.instructions[k]) {
                mark(o, &mut live);
            }
        }
    }
    let mut new_index = vec![u32::MAX; n];
    let mut next = 0u32;
    for k in 0..n {
        if live[k] {
            new_index[k] = next;
            next += 1;
        }
    }
    let remap = |o: &Operand| match *o {
        Operand::Temp(i) => Operand::Temp(new_index[i as usize]),
        other => other,
    };
    let instructions = p
        .instructions
        .iter()
        .enumerate()
        .filter(|(k, _)| live[*k])
        .map(|(_, op)| map_operands(op, &remap))
        .collect();
    let outputs = p.outputs.iter().map(remap).collect();
    Program {
        inputs: p.inputs,
        instructions,
        outputs,
    }
}

fn operands(op: &Op) -> Vec<&Operand> {
    match op {
        Op::Sum { plus: a, minus: b } | Op::Product { numer: a, denom: b } => {
            a.iter().chain(b).collect()
        }
        Op::PowI(x, _) | Op::PowF(x, _) | Op::Sqrt(x) | Op::Func(_, x) => vec![x],
        Op::Pow(x, y) => vec![x, y],
    }
}

fn map_operands(op: &Op, f: &dyn Fn(&Operand) -> Operand) -> Op {
    let all = |v: &[Operand]| v.iter().map(f).collect::<Vec<_>>();
    match op {
        Op::Sum { plus, minus } => Op::Sum {
            plus: all(plus),
            minus: all(minus),
        },
        Op::Product { numer, denom } => Op::Product {
            numer: all(numer),
            denom: all(denom),
        },
        Op::PowI(x, k) => Op::PowI(f(x), *k),
        Op::PowF(x, r) => Op::PowF(f(x), *r),
        Op::Pow(x, y) => Op::Pow(f(x), f(y)),
        Op::Sqrt(x) => Op::Sqrt(f(x)),
        Op::Func(g, x) => Op::Func(*g, f(x)),
    }
}
