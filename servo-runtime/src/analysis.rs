//! The analysis a generated model carries as a constant (computed at compile time at the
//! default parameter values; `servo analyze` redoes it at others).

/// How the inputs reach the outputs (seed Sect. 3, Fig. 2): the one type for this concept,
/// used by the compiler's analysis and the generated analysis constant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Realization {
    /// rank P = m: index 3 for second-order outputs.
    Orthogonal,
    /// 0 < rank P < m.
    Mixed,
    /// P = 0.
    Tangential,
}

impl Realization {
    /// The JSON spelling: `orthogonal`, `mixed`, `tangential`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Realization::Orthogonal => "orthogonal",
            Realization::Mixed => "mixed",
            Realization::Tangential => "tangential",
        }
    }
}

/// The analysis of a model at its default parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelAnalysis {
    /// P = H M⁻¹ B, printed entry by entry, row-major.
    pub p: &'static [&'static [&'static str]],
    /// Generic rank of P.
    pub p_rank: usize,
    /// From the rank.
    pub realization: Realization,
    /// Vector relative degree; `None` where the decoupling matrix is singular.
    pub relative_degree: Option<&'static [usize]>,
    /// Differentiation index of the servo-constraint DAE.
    pub dae_index: usize,
    /// Dimension of the internal dynamics.
    pub internal_dynamics_dim: usize,
    /// No internal dynamics.
    pub flat: bool,
    /// All zeros in the open left half-plane; `None` without internal dynamics.
    pub minimum_phase: Option<bool>,
}
