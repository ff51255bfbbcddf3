//! The run-time tape of a compiled formulation: the same servo-cas [`Program`]s the
//! generated Rust renders, lowered to `servo_runtime::tape` instructions. The CLI solves
//! `.servo` files with it; the differential tests hold it against the generated code and
//! the CAS.

use servo_cas::{Func, Op, Operand, Program};
use servo_runtime::tape::{Instr, Slot, Tape, TapeDae};

use super::compiled::Compiled;

/// The tape of `compiled`, at the parameter values it was compiled with.
pub fn build(compiled: &Compiled) -> TapeDae {
    let mut dae = TapeDae::new(
        compiled.kind,
        compiled.unknowns.clone(),
        compiled.differential.clone(),
        compiled.reference_orders.clone(),
        compiled.known.len(),
        // The tape's parameter slots hold the parameters and then the invariants, which are
        // the next inputs of the bodies.
        compiled.parameter_slots(),
        lower(&compiled.residual),
        lower(&compiled.jacobian),
        compiled.dw_pattern.clone(),
        compiled.dwdot_pattern.clone(),
        compiled.constant_jacobian,
    );
    dae.plan = compiled.plan.clone();
    dae.unknown_indices = compiled.unknown_indices.clone();
    dae.dummy_derivatives = compiled.dummy_derivatives.clone();
    dae
}

/// n-ary sums and products become chains of binary instructions.
fn lower(p: &Program) -> Tape {
    let mut b = Builder {
        inputs: p.inputs.len(),
        instrs: Vec::new(),
        temps: Vec::with_capacity(p.instructions.len()),
    };
    for op in &p.instructions {
        let s = b.op(op);
        b.temps.push(s);
    }
    let outputs = p.outputs.iter().map(|o| b.operand(o)).collect();
    Tape {
        inputs: p.inputs.len(),
        instrs: b.instrs,
        outputs,
    }
}

struct Builder {
    inputs: usize,
    instrs: Vec<Instr>,
    /// Program temporary → slot.
    temps: Vec<Slot>,
}

impl Builder {
    fn push(&mut self, i: Instr) -> Slot {
        self.instrs.push(i);
        (self.inputs + self.instrs.len() - 1) as Slot
    }

    fn operand(&mut self, o: &Operand) -> Slot {
        match o {
            Operand::Temp(t) => self.temps[*t as usize],
            Operand::Input(i) => *i,
            Operand::Const(c) => self.push(Instr::Const(*c)),
        }
    }

    fn chain(
        &mut self,
        first: Option<&Operand>,
        rest: &[Operand],
        unit: f64,
        op: fn(Slot, Slot) -> Instr,
    ) -> Slot {
        let mut acc = match first {
            Some(o) => self.operand(o),
            None => self.push(Instr::Const(unit)),
        };
        for o in rest {
            let s = self.operand(o);
            acc = self.push(op(acc, s));
        }
        acc
    }

    fn op(&mut self, op: &Op) -> Slot {
        match op {
            Op::Sum { plus, minus } => {
                let rest = if plus.is_empty() { &[][..] } else { &plus[1..] };
                let mut acc = self.chain(plus.first(), rest, 0.0, Instr::Add);
                for o in minus {
                    let s = self.operand(o);
                    acc = self.push(Instr::Sub(acc, s));
                }
                acc
            }
            Op::Product { numer, denom } => {
                let rest = if numer.is_empty() {
                    &[][..]
                } else {
                    &numer[1..]
                };
                let num = self.chain(numer.first(), rest, 1.0, Instr::Mul);
                if denom.is_empty() {
                    return num;
                }
                let den = self.chain(denom.first(), &denom[1..], 1.0, Instr::Mul);
                self.push(Instr::Div(num, den))
            }
            Op::PowI(x, n) => {
                let a = self.operand(x);
                self.push(Instr::PowI(a, *n))
            }
            Op::PowF(x, r) => {
                let a = self.operand(x);
                self.push(Instr::PowF(a, *r))
            }
            Op::Pow(x, y) => {
                let (a, b) = (self.operand(x), self.operand(y));
                self.push(Instr::Pow(a, b))
            }
            Op::Sqrt(x) => {
                let a = self.operand(x);
                self.push(Instr::Sqrt(a))
            }
            Op::Func(f, x) => {
                let a = self.operand(x);
                self.push(match f {
                    Func::Sin => Instr::Sin(a),
                    Func::Cos => Instr::Cos(a),
                    Func::Tan => Instr::Tan(a),
                    Func::Exp => Instr::Exp(a),
                    Func::Ln => Instr::Ln(a),
                    Func::Abs => Instr::Abs(a),
                })
            }
        }
    }
}
