//! The run-time tape of a formulation: the same servo-cas [`Program`]s the generated Rust
//! renders, lowered to `servo_runtime::tape` instructions. The CLI solves `.servo` files with
//! it; the differential tests hold it against the generated code and the CAS.

use std::collections::HashMap;

use servo_cas::{ExprId, Func, Op, Operand, Program, Symbol};
use servo_runtime::FormulationKind;
use servo_runtime::tape::{Instr, Slot, Tape, TapeDae};

use crate::compiled::Compiled;
use crate::emit::EmitError;
use crate::formulation::{Formulation, Kind};
use crate::model::Model;

/// The tape of `f` with the parameters at `values` (symbol → constant; the defaults for
/// the others).
pub fn build(
    model: &mut Model,
    f: &Formulation,
    overrides: &HashMap<Symbol, ExprId>,
) -> Result<TapeDae, EmitError> {
    let values = model.parameter_values(overrides);
    let mut params = Vec::new();
    for p in &model.parameters {
        let v = model
            .cas
            .eval_constant(values[&p.symbol])
            // `eval_constant` may give NaN or ±inf (1/0): refused like an unbound value.
            .filter(|v| v.is_finite())
            .ok_or_else(|| EmitError(format!("parameter `{}` has no finite value", p.name)))?;
        params.push(v);
    }
    model.cas.reset_work();
    let compiled = Compiled::new(model, f)?;
    model
        .cas
        .check_budget()
        .map_err(|e| EmitError(format!("{} / {}: {e}", model.name, f.kind.as_str())))?;
    // The tape's parameter slots hold the parameters and then the invariants, which are
    // the next inputs of the bodies (see `Compiled::inputs`).
    let invariants = compiled.invariants.eval(&params);
    params.extend(invariants);
    let kind = match f.kind {
        Kind::Original => FormulationKind::Original,
        Kind::Projected => FormulationKind::Projected,
        Kind::Substituted => FormulationKind::Substituted,
        Kind::Extended => FormulationKind::Extended,
        Kind::Forward => FormulationKind::Forward,
    };
    let Compiled {
        residual,
        jacobian,
        dw_pattern,
        dwdot_pattern,
        ..
    } = compiled;
    let plan = crate::sparse::plan_for(f.dimension(), &dw_pattern, &dwdot_pattern).map(|p| {
        servo_runtime::tape::OwnedPlan {
            row_perm: p.row_perm,
            col_perm: p.col_perm,
            row_ptr: p.row_ptr,
            cols: p.cols,
            diag: p.diag,
            dw_pos: p.dw_pos,
            dwdot_pos: p.dwdot_pos,
        }
    });
    let mut dae = TapeDae::new(
        kind,
        model.names(&f.unknowns),
        f.differential.clone(),
        f.reference_orders.clone(),
        f.known.len(),
        params,
        lower(&residual),
        lower(&jacobian),
        dw_pattern,
        dwdot_pattern,
        f.constant_jacobian,
    );
    dae.plan = plan;
    Ok(dae)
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
