//! Errors of the CAS operations that can fail.

use std::fmt;

/// Why a CAS operation could not produce a result.
#[derive(Debug, Clone, PartialEq)]
pub enum CasError {
    /// Evaluation met a symbol with no value.
    UnboundSymbol(String),
    /// An expansion would exceed the term limit (expression swell).
    ExpressionSwell { terms: usize, limit: usize },
    /// The expression is not a polynomial in the named symbol.
    NotPolynomial { symbol: String, term: String },
    /// A linear solve met a singular matrix (no non-zero pivot in this column).
    Singular { column: usize },
    /// Matrix shapes do not fit the operation.
    Shape { expected: String, found: String },
    /// The expression contains an undefined value (division by zero, `ln(0)`, …).
    Undefined,
    /// A derivation exceeded the work budget of the arena (expression swell: e.g. the
    /// symbolic elimination of a large trigonometric matrix); see
    /// [`crate::DEFAULT_WORK_LIMIT`] and `Cas::set_work_limit`.
    TooLarge {
        /// Work done when it was stopped.
        work: u64,
        /// The budget.
        limit: u64,
        /// Nodes in the arena.
        nodes: usize,
    },
}

impl fmt::Display for CasError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CasError::UnboundSymbol(s) => write!(f, "symbol `{s}` has no value"),
            CasError::ExpressionSwell { terms, limit } => write!(
                f,
                "expansion would produce at least {terms} terms, over the limit of {limit}"
            ),
            CasError::NotPolynomial { symbol, term } => {
                write!(f, "not a polynomial in `{symbol}`: term `{term}`")
            }
            CasError::Singular { column } => {
                write!(f, "singular matrix: no non-zero pivot in column {column}")
            }
            CasError::Shape { expected, found } => {
                write!(f, "matrix shape: expected {expected}, found {found}")
            }
            CasError::TooLarge { work, limit, nodes } => write!(
                f,
                "the symbolic derivation is too large: {work} units of work (budget {limit}), {nodes} expression nodes; the model's expressions swell beyond what the compiler derives"
            ),
            CasError::Undefined => write!(
                f,
                "expression is undefined (division by zero or a function outside its domain)"
            ),
        }
    }
}

impl std::error::Error for CasError {}
