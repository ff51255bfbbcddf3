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

/// A reference not smooth enough for its output: the computed input jumps where the
/// reference's derivative of order `smoothness + 1` does (for a smoothstep, at both ends of
/// the motion), since the input reads z_d up to its relative degree.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotSmoothEnough {
    /// The output.
    pub output: usize,
    /// The reference's s: derivatives up to s are continuous.
    pub smoothness: usize,
    /// The output's relative degree.
    pub relative_degree: usize,
}

impl core::fmt::Display for NotSmoothEnough {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "the reference of output {} has s = {} below its relative degree {}: the computed input will not be continuous",
            self.output, self.smoothness, self.relative_degree
        )
    }
}

impl ModelAnalysis {
    /// Whether a reference whose derivatives up to order `smoothness` are continuous (a
    /// smoothstep's s) gives output `output` a continuous input: it must be at least the
    /// output's relative degree (DESIGN.md, "Trajectories"). `Ok` where the relative degree
    /// is not defined or the output does not exist (nothing to say).
    pub fn check_smoothness(
        &self,
        output: usize,
        smoothness: usize,
    ) -> Result<(), NotSmoothEnough> {
        match self.relative_degree.and_then(|r| r.get(output)) {
            Some(&r) if smoothness < r => Err(NotSmoothEnough {
                output,
                smoothness,
                relative_degree: r,
            }),
            _ => Ok(()),
        }
    }
}
