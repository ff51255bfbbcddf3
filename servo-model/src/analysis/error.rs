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
