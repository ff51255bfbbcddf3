//! The run-time tape: a model's straight-line program as a compact instruction list,
//! interpreted, implementing [`Dae`] with run-time sizes (the CLI's way to solve a `.servo`
//! file without compiling Rust).
//!
//! Slots hold every value: first the inputs (parameters, t, w, ẇ, k, in this order), then one
//! slot per instruction. Instructions are binary or unary, so the interpreter is one `match`
//! per slot; the scratch slots are allocated once, when the tape is built, and a step
//! allocates nothing.

use std::string::String;
use std::vec::Vec;

use crate::dae::{Dae, DummyDerivatives, FormulationKind, OwnedDummyDerivatives, Sparsity};
use crate::linalg::{OwnedPlan, SparsePlan};
use crate::math;

/// A slot index.
pub type Slot = u32;

/// One tape instruction; its result goes to the next slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Instr {
    /// A constant.
    Const(f64),
    /// `a + b`.
    Add(Slot, Slot),
    /// `a − b`.
    Sub(Slot, Slot),
    /// `a · b`.
    Mul(Slot, Slot),
    /// `a / b`.
    Div(Slot, Slot),
    /// `−a`.
    Neg(Slot),
    /// `aⁿ`.
    PowI(Slot, i32),
    /// `a^r`, constant r.
    PowF(Slot, f64),
    /// `a^b`.
    Pow(Slot, Slot),
    /// `√a`.
    Sqrt(Slot),
    /// `sin a`.
    Sin(Slot),
    /// `cos a`.
    Cos(Slot),
    /// `tan a`.
    Tan(Slot),
    /// `eᵃ`.
    Exp(Slot),
    /// `ln a`.
    Ln(Slot),
    /// `|a|`.
    Abs(Slot),
}

/// A program over slots: `inputs` input slots, then `instrs`, then the output slots.
#[derive(Debug, Clone, PartialEq)]
pub struct Tape {
    /// Number of input slots.
    pub inputs: usize,
    /// Instructions, each defining slot `inputs + index`.
    pub instrs: Vec<Instr>,
    /// Where each output is read.
    pub outputs: Vec<Slot>,
}

impl Tape {
    /// Slots needed to run it.
    pub fn slots(&self) -> usize {
        self.inputs + self.instrs.len()
    }

    /// Run with `slots[..inputs]` already filled; results in `slots`.
    pub fn run(&self, slots: &mut [f64]) {
        for (k, ins) in self.instrs.iter().enumerate() {
            let at = self.inputs + k;
            let (done, rest) = slots.split_at_mut(at);
            let g = |s: &Slot| done[*s as usize];
            rest[0] = match ins {
                Instr::Const(c) => *c,
                Instr::Add(a, b) => g(a) + g(b),
                Instr::Sub(a, b) => g(a) - g(b),
                Instr::Mul(a, b) => g(a) * g(b),
                Instr::Div(a, b) => g(a) / g(b),
                Instr::Neg(a) => -g(a),
                Instr::PowI(a, n) => math::powi(g(a), *n),
                Instr::PowF(a, r) => math::powf(g(a), *r),
                Instr::Pow(a, b) => math::powf(g(a), g(b)),
                Instr::Sqrt(a) => math::sqrt(g(a)),
                Instr::Sin(a) => math::sin(g(a)),
                Instr::Cos(a) => math::cos(g(a)),
                Instr::Tan(a) => math::tan(g(a)),
                Instr::Exp(a) => math::exp(g(a)),
                Instr::Ln(a) => math::ln(g(a)),
                Instr::Abs(a) => math::abs(g(a)),
            };
        }
    }
}

/// A formulation as two tapes (residual, Jacobian entries) with its metadata.
#[derive(Debug, Clone)]
pub struct TapeDae {
    /// Which formulation.
    pub kind: FormulationKind,
    /// Unknown names.
    pub unknown_names: Vec<String>,
    /// Differential flags.
    pub differential: Vec<bool>,
    /// Reference orders per output.
    pub reference_orders: Vec<usize>,
    /// Length of k.
    pub known_len: usize,
    /// Parameter values, the first input slots.
    pub params: Vec<f64>,
    /// F.
    pub residual: Tape,
    /// The Jacobian entries: first those of ∂F/∂w in `dw_pattern` order, then ∂F/∂ẇ.
    pub jacobian: Tape,
    /// Non-zero pattern of ∂F/∂w.
    pub dw_pattern: Vec<(u16, u16)>,
    /// Non-zero pattern of ∂F/∂ẇ.
    pub dwdot_pattern: Vec<(u16, u16)>,
    /// Whether the Jacobians are constant.
    pub constant_jacobian: bool,
    /// A sparse LU plan, owned.
    pub plan: Option<OwnedPlan>,
    /// The index of each unknown ([`Dae::unknown_indices`]; empty: unknown).
    pub unknown_indices: Vec<u8>,
    /// The dummy derivatives ([`Dae::dummy_derivatives`]).
    pub dummy_derivatives: Option<OwnedDummyDerivatives>,
    scratch: Vec<f64>,
}

impl TapeDae {
    /// Assemble; the scratch buffer is sized here, once.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        kind: FormulationKind,
        unknown_names: Vec<String>,
        differential: Vec<bool>,
        reference_orders: Vec<usize>,
        known_len: usize,
        params: Vec<f64>,
        residual: Tape,
        jacobian: Tape,
        dw_pattern: Vec<(u16, u16)>,
        dwdot_pattern: Vec<(u16, u16)>,
        constant_jacobian: bool,
    ) -> TapeDae {
        let size = residual.slots().max(jacobian.slots());
        TapeDae {
            kind,
            unknown_names,
            differential,
            reference_orders,
            known_len,
            params,
            residual,
            jacobian,
            dw_pattern,
            dwdot_pattern,
            constant_jacobian,
            plan: None,
            unknown_indices: Vec::new(),
            dummy_derivatives: None,
            scratch: vec_of(size),
        }
    }

    fn load(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64]) {
        let s = &mut self.scratch;
        let mut at = 0;
        for p in &self.params {
            s[at] = *p;
            at += 1;
        }
        s[at] = t;
        at += 1;
        for x in w.iter().chain(wdot).chain(k) {
            s[at] = *x;
            at += 1;
        }
    }
}

fn vec_of(n: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(n);
    v.resize(n, 0.0);
    v
}

impl Dae for TapeDae {
    fn dimension(&self) -> usize {
        self.differential.len()
    }
    fn known_len(&self) -> usize {
        self.known_len
    }
    fn kind(&self) -> FormulationKind {
        self.kind
    }
    fn differential(&self) -> &[bool] {
        &self.differential
    }
    fn unknown_name(&self, i: usize) -> &str {
        &self.unknown_names[i]
    }
    fn reference_orders(&self) -> &[usize] {
        &self.reference_orders
    }
    fn unknown_indices(&self) -> &[u8] {
        &self.unknown_indices
    }
    fn dummy_derivatives(&self) -> Option<DummyDerivatives<'_>> {
        self.dummy_derivatives
            .as_ref()
            .map(OwnedDummyDerivatives::as_dummies)
    }
    fn jacobian_is_constant(&self) -> bool {
        self.constant_jacobian
    }
    fn sparsity(&self) -> Sparsity<'_> {
        Sparsity {
            dw: &self.dw_pattern,
            dwdot: &self.dwdot_pattern,
        }
    }
    fn residual(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]) {
        self.load(t, w, wdot, k);
        self.residual.run(&mut self.scratch);
        for (o, s) in f.iter_mut().zip(&self.residual.outputs) {
            *o = self.scratch[*s as usize];
        }
    }
    fn jacobian_values(
        &mut self,
        t: f64,
        w: &[f64],
        wdot: &[f64],
        k: &[f64],
        dw: &mut [f64],
        dwdot: &mut [f64],
    ) -> bool {
        self.load(t, w, wdot, k);
        self.jacobian.run(&mut self.scratch);
        let nw = self.dw_pattern.len();
        for (i, s) in self.jacobian.outputs.iter().enumerate() {
            let v = self.scratch[*s as usize];
            if i < nw {
                dw[i] = v;
            } else {
                dwdot[i - nw] = v;
            }
        }
        true
    }
    fn sparse_plan(&self) -> Option<SparsePlan<'_>> {
        self.plan.as_ref().map(OwnedPlan::as_plan)
    }
    fn jacobians(
        &mut self,
        t: f64,
        w: &[f64],
        wdot: &[f64],
        k: &[f64],
        dw: &mut [f64],
        dwdot: &mut [f64],
    ) {
        let n = self.dimension();
        self.load(t, w, wdot, k);
        self.jacobian.run(&mut self.scratch);
        dw[..n * n].iter_mut().for_each(|x| *x = 0.0);
        dwdot[..n * n].iter_mut().for_each(|x| *x = 0.0);
        let nw = self.dw_pattern.len();
        for (i, s) in self.jacobian.outputs.iter().enumerate() {
            let v = self.scratch[*s as usize];
            if i < nw {
                let (r, c) = self.dw_pattern[i];
                dw[r as usize * n + c as usize] = v;
            } else {
                let (r, c) = self.dwdot_pattern[i - nw];
                dwdot[r as usize * n + c as usize] = v;
            }
        }
    }
}
