//! The contract between a compiled model and the integrators: a fully implicit DAE
//! `F(t, w, ẇ, k) = 0` with its Jacobians.
//!
//! Generated code (static sizes) and the run-time tape (run-time sizes) both implement
//! [`Dae`]; the integrators are written once against it. Arguments and results are slices,
//! so neither side allocates: generated code works on fixed-size arrays internally and the
//! caller owns every buffer.

#[cfg(feature = "std")]
extern crate alloc;

pub use crate::linalg::SparsePlan;

/// Which form of the inverse model (or the forward model) a DAE is: the one type for this
/// concept, used by the compiler, the generated code, the tape and the CLI.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FormulationKind {
    /// Seed Eqs. 3.1–3.4: equations of motion plus servo-constraints (multipliers included).
    Original,
    /// Seed Eqs. 3.16–3.19: projection onto the constrained and unconstrained subspaces.
    Projected,
    /// Seed Sect. 3.2.3: the servo-constraints substituted into the equations of motion.
    Substituted,
    /// Index 1 by minimal extension: the hidden constraints added, with dummy unknowns for as
    /// many derivatives.
    Extended,
    /// The model itself with the inputs given (`known` = u), for forward simulation.
    Forward,
}

impl FormulationKind {
    /// Every form, in a fixed order.
    pub const ALL: [FormulationKind; 5] = [
        FormulationKind::Original,
        FormulationKind::Projected,
        FormulationKind::Substituted,
        FormulationKind::Extended,
        FormulationKind::Forward,
    ];

    /// The form named `name` (`original`, `projected`, `substituted`, `extended`,
    /// `forward`).
    pub fn from_name(name: &str) -> Option<FormulationKind> {
        FormulationKind::ALL
            .into_iter()
            .find(|k| k.as_str() == name)
    }

    /// The name used by the CLI (`--formulation original`).
    pub const fn as_str(self) -> &'static str {
        match self {
            FormulationKind::Original => "original",
            FormulationKind::Projected => "projected",
            FormulationKind::Substituted => "substituted",
            FormulationKind::Extended => "extended",
            FormulationKind::Forward => "forward",
        }
    }
}

/// The dummy derivatives of an index-1 form by minimal extension (Mattsson & Söderlind):
/// the form holds its hidden constraints H (rows `hidden` of F) beside the equations, and as
/// many *slot* unknowns, which F does not read. The integrator picks as many `candidates`
/// (differential unknowns) as there are hidden constraints, with ∂H/∂(picked) well
/// conditioned, and reads the derivative of the j-th picked unknown from slot j instead of
/// the discretization: that unknown is then fixed by H, and the form has index 1. It starts
/// from the `initial` pick (the compiler's, at a generic point) unless that pick is poor at
/// the initial state, and picks again whenever the current pick degrades (dynamic dummy
/// pivoting), so the form stays regular along the whole motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DummyDerivatives<'a> {
    /// The differential unknowns that may be picked.
    pub candidates: &'a [u16],
    /// The rows of F that are hidden constraints (they read no derivative).
    pub hidden: &'a [u16],
    /// The slot unknowns, one per hidden constraint.
    pub slots: &'a [u16],
    /// The first pick: one candidate per slot (empty: the best at the initial state).
    pub initial: &'a [u16],
}

/// The storage of [`DummyDerivatives`] (the compiler's, the tape's).
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct OwnedDummyDerivatives {
    /// See [`DummyDerivatives::candidates`].
    pub candidates: alloc::vec::Vec<u16>,
    /// See [`DummyDerivatives::hidden`].
    pub hidden: alloc::vec::Vec<u16>,
    /// See [`DummyDerivatives::slots`].
    pub slots: alloc::vec::Vec<u16>,
    /// See [`DummyDerivatives::initial`].
    pub initial: alloc::vec::Vec<u16>,
}

#[cfg(feature = "std")]
impl OwnedDummyDerivatives {
    /// The borrowed view the integrators read.
    pub fn as_dummies(&self) -> DummyDerivatives<'_> {
        DummyDerivatives {
            candidates: &self.candidates,
            hidden: &self.hidden,
            slots: &self.slots,
            initial: &self.initial,
        }
    }
}

/// Which entries of a Jacobian can be non-zero, as (row, column) pairs in row-major order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sparsity<'a> {
    /// Structurally non-zero entries of ∂F/∂w.
    pub dw: &'a [(u16, u16)],
    /// Structurally non-zero entries of ∂F/∂ẇ.
    pub dwdot: &'a [(u16, u16)],
}

/// A fully implicit DAE `F(t, w, ẇ, k) = 0` of dimension N (N equations in N unknowns).
///
/// `k` holds the *known* signals: for an inverse formulation the reference trajectory and
/// the derivatives it needs, output by output (`z₁, ż₁, …, z₁^(d₁), z₂, …`, with `dᵢ` from
/// [`Dae::reference_orders`]); for the forward model the inputs u.
///
/// Implementations are pure functions of their arguments and the model's parameters; they
/// never panic on finite or non-finite input (non-finite values propagate, and the
/// integrator checks for them). Slices must have the documented lengths; implementations
/// may panic on a length mismatch, which is a programming error, not a run-time condition.
pub trait Dae {
    /// N, the number of unknowns and equations.
    fn dimension(&self) -> usize;

    /// Length of `k`.
    fn known_len(&self) -> usize;

    /// The formulation.
    fn kind(&self) -> FormulationKind;

    /// Per unknown: whether its derivative appears in F (differential) or not (algebraic).
    fn differential(&self) -> &[bool];

    /// Name of unknown `i` (`x1`, `der(x1)`, `lambda1`, `F`, …); `i < N`.
    fn unknown_name(&self, i: usize) -> &str;

    /// Per output: the highest derivative of the reference that `k` carries (inverse
    /// formulations; empty for the forward model).
    fn reference_orders(&self) -> &[usize];

    /// Per unknown: its index as a DAE variable (Hairer & Wanner VII.1): 1 for the states
    /// and the algebraic unknowns F fixes directly, k for one F fixes only after k − 1
    /// differentiations (the velocities of an index-3 form have index 2, its inputs 3).
    /// Newton weights an update of an index-k unknown by Δt^(k−1), the size in which errors
    /// of the states reappear in it. Empty (the default) when not known: every unknown then
    /// counts as index 1.
    fn unknown_indices(&self) -> &[u8] {
        &[]
    }

    /// Whether ∂F/∂w and ∂F/∂ẇ do not depend on t, w, ẇ or k (linear models): the Newton
    /// matrix can then be factored once per step size.
    fn jacobian_is_constant(&self) -> bool;

    /// The structurally non-zero entries of the Jacobians.
    fn sparsity(&self) -> Sparsity<'_>;

    /// `f ← F(t, w, ẇ, k)`; `f.len() == N`.
    fn residual(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]);

    /// `dw ← ∂F/∂w`, `dwdot ← ∂F/∂ẇ`, dense row-major N×N (entries outside the sparsity
    /// pattern are written as zero).
    fn jacobians(
        &mut self,
        t: f64,
        w: &[f64],
        wdot: &[f64],
        k: &[f64],
        dw: &mut [f64],
        dwdot: &mut [f64],
    );

    /// The Jacobians' structurally non-zero entries only, in the order of
    /// [`Dae::sparsity`]: `dw[i]` for `sparsity().dw[i]`, `dwdot[i]` likewise. Returns
    /// `false` if not provided (the integrator then uses [`Dae::jacobians`]).
    fn jacobian_values(
        &mut self,
        t: f64,
        w: &[f64],
        wdot: &[f64],
        k: &[f64],
        dw: &mut [f64],
        dwdot: &mut [f64],
    ) -> bool {
        let _ = (t, w, wdot, k, dw, dwdot);
        false
    }

    /// A compile-time plan for a sparse LU of the Newton matrix (with
    /// [`Dae::jacobian_values`]), or `None` for dense LU.
    fn sparse_plan(&self) -> Option<SparsePlan<'_>> {
        None
    }

    /// The dummy derivatives the integrator picks at run time (index-1 forms by minimal
    /// extension), or `None`.
    fn dummy_derivatives(&self) -> Option<DummyDerivatives<'_>> {
        None
    }
}
