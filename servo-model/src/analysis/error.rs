//! Why an analysis (or a derivation that uses its steps) could not be completed.

use servo_cas::CasError;

/// Why an analysis could not be completed.
#[derive(Debug, Clone, PartialEq)]
pub enum AnalysisError {
    /// The mass matrix (or the constrained saddle-point matrix) is singular.
    SingularMassMatrix(String),
    /// The servo-constraints never determine all inputs and multipliers: the outputs are
    /// dependent, or an input never reaches them.
    IndexUndetermined(String),
    /// The inputs' columns are linearly dependent: B (stacked on the inputs' coefficients in
    /// the first-order dynamics) has rank below the number of inputs, so only some
    /// combinations of the inputs act and no servo-constraints determine the inputs.
    DependentInputs {
        /// The generic rank of the inputs' coefficients.
        rank: usize,
        /// The number of inputs.
        inputs: usize,
        /// The combinations that act (independent rows of the coefficients times u), printed.
        acting: Vec<String>,
        /// Whether the inputs enter first-order dynamics (the coefficients are then
        /// `[B; ∂f/∂u]`, not B alone).
        with_dynamics: bool,
    },
    /// A CAS operation failed (e.g. expression swell).
    Cas(CasError),
}

impl AnalysisError {
    /// Whether the derivation stopped at the CAS work budget (expression swell): a later
    /// stage on the same model would spend its budget the same way.
    pub fn is_too_large(&self) -> bool {
        matches!(self, AnalysisError::Cas(CasError::TooLarge { .. }))
    }
}

impl std::fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnalysisError::SingularMassMatrix(s) => write!(f, "singular mass matrix: {s}"),
            AnalysisError::IndexUndetermined(s) => {
                write!(f, "the differentiation index is not defined: {s}")
            }
            AnalysisError::DependentInputs {
                rank,
                inputs,
                acting,
                with_dynamics,
            } => {
                let matrix = if *with_dynamics {
                    "the inputs' coefficients [B; ∂f/∂u] (`input_matrix` or `generalized_forces`, and `dynamics`)"
                } else {
                    "the input matrix B"
                };
                let acts = if acting.len() == 1 { "acts" } else { "act" };
                write!(
                    f,
                    "the inputs are not independent: {matrix} has rank {rank} < {inputs} inputs (only {} {acts}, so the inverse is not unique): each input needs a column of its own, independent of the others",
                    acting.join(" and ")
                )
            }
            AnalysisError::Cas(e) => write!(f, "symbolic computation failed: {e}"),
        }
    }
}

impl std::error::Error for AnalysisError {}

impl From<CasError> for AnalysisError {
    fn from(e: CasError) -> Self {
        AnalysisError::Cas(e)
    }
}
