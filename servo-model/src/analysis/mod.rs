//! The analysis of seed Sects. 2–3 at the model's parameter values: the coupling matrix P
//! and the realization ([`coupling`]), the vector relative degree
//! ([`relative_degree`](mod@relative_degree)), the differentiation index of the
//! servo-constraint DAE and its hidden constraints (`index`, by reduction along the flow of
//! `flow`), the internal dynamics, the static equilibrium ([`equilibrium`]), the
//! linearization about it ([`linearize`]: transfer function, zero polynomial) and its zeros
//! ([`zeros`]: certified signs, minimum phase). Rank decisions at generic points are in
//! `generic`.
//!
//! Every result is a value (numbers, expressions in [`Analysis::model`]'s arena, enums);
//! turning them into text is [`crate::report`]'s job.

pub mod coupling;
pub mod equilibrium;
mod error;
mod flow;
pub(crate) mod generic;
pub(crate) mod index;
pub mod linearize;
mod reach;
pub mod relative_degree;
pub mod zeros;

use std::collections::HashMap;

use servo_cas::{ExprId, Matrix, Symbol};
use servo_runtime::Realization;

pub use coupling::{coupling_matrix, output_jacobian};
pub use error::AnalysisError;
pub use linearize::{
    SYMBOLIC_TRANSFER_FUNCTION_MAX, TransferFunction, symbolic_transfer_function, transfer_function,
};
pub use relative_degree::relative_degree;
pub use zeros::NonMinimumPhase;

use crate::model::Model;

/// Something the user should know about an analysis that did complete.
#[derive(Debug, Clone, PartialEq)]
pub enum Warning {
    /// The index found by the reduction is not the relative degree's prediction
    /// (`max r + 1`, at least 3 with geometric constraints).
    IndexNotPredicted {
        /// The index by reduction.
        index: usize,
        /// The prediction.
        predicted: usize,
    },
    /// No equilibrium with the outputs at zero; one with every output at `outputs` instead.
    EquilibriumOffZero {
        /// The value of every output there.
        outputs: f64,
    },
    /// No equilibrium was found; the origin is used.
    NoEquilibrium {
        /// Why the search failed.
        why: String,
    },
    /// P is rank deficient at the equilibrium.
    CouplingLosesRank {
        /// Its rank there.
        at_equilibrium: usize,
        /// Its generic rank.
        generic: usize,
    },
    /// The zero polynomial of the linearization is identically zero.
    ZeroPolynomialVanishes,
    /// The sign of the real part of some zeros is within rounding error.
    UncertainZeros {
        /// The zero polynomial's degree.
        degree: usize,
        /// Each uncertain zero with its error estimate.
        zeros: Vec<([f64; 2], f64)>,
    },
    /// The linearization has another number of finite zeros than the internal dynamics'
    /// dimension.
    ZeroCount {
        /// Finite zeros of the linearization.
        zeros: usize,
        /// The internal dynamics' dimension.
        internal: usize,
    },
}

/// Everything the analysis finds.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The model analysed, every parameter replaced by its value: the arena of every
    /// expression below, with the names and the parameter values.
    pub model: Model,
    /// P(y) = H M⁻¹ B (Eq. 3.9; constrained with geometric constraints), at the parameter
    /// values.
    pub p: Matrix,
    /// P at the equilibrium.
    pub p_numeric: Vec<Vec<f64>>,
    /// Generic rank of P over the configurations.
    pub p_rank: usize,
    /// From the rank (Fig. 2).
    pub realization: Realization,
    /// Vector relative degree, `None` where the decoupling matrix is singular.
    pub relative_degree: Option<Vec<usize>>,
    /// Differentiation index of the servo-constraint DAE.
    pub dae_index: usize,
    /// Dimension of the internal dynamics.
    pub internal_dynamics_dim: usize,
    /// No internal dynamics.
    pub flat: bool,
    /// Zeros of the linearization, `[re, im]`, sorted.
    pub zero_dynamics_eigenvalues: Vec<[f64; 2]>,
    /// All zeros in the open left half-plane; `None` without internal dynamics, or where a
    /// zero's sign is within rounding error.
    pub minimum_phase: Option<bool>,
    /// SISO only: G(s) at the parameter values.
    pub transfer_function: Option<TransferFunction>,
    /// SISO linear models only, on request ([`Analysis::with_symbolic_transfer_function`]):
    /// G(s) with every parameter symbolic (Eq. 3.13).
    pub symbolic_transfer_function: Option<TransferFunction>,
    /// The equilibrium linearized about: values of the coordinates, states, multipliers and
    /// inputs.
    pub equilibrium: Vec<(Symbol, f64)>,
    /// The value every output has at that equilibrium (0 unless there is none there).
    pub equilibrium_outputs: f64,
    /// Things the user should know.
    pub warnings: Vec<Warning>,
}

impl Analysis {
    /// The highest relative degree, or `index − 1` where the vector relative degree does
    /// not exist: how many derivatives of the reference the input needs.
    pub fn reference_smoothness(&self) -> usize {
        match &self.relative_degree {
            Some(r) => r.iter().copied().max().unwrap_or(0),
            None => self.dae_index.saturating_sub(1),
        }
    }

    /// Why the outputs are not minimum phase, if they are not: the zeros in the closed right
    /// half-plane.
    pub fn non_minimum_phase(&self) -> NonMinimumPhase {
        NonMinimumPhase::classify(&self.zero_dynamics_eigenvalues, self.minimum_phase)
    }

    /// The same analysis with [`Analysis::symbolic_transfer_function`] filled for `model`
    /// (the model analysed, parameters symbolic) where it applies: a determinant over every
    /// parameter, so it is computed on request only.
    pub fn with_symbolic_transfer_function(mut self, model: &Model) -> Analysis {
        self.symbolic_transfer_function = symbolic_transfer_function(model);
        self
    }
}

/// Analyse `model` at its parameter values.
///
/// The derivation runs on the CAS work budget ([`servo_cas::DEFAULT_WORK_LIMIT`] unless the
/// model sets another): a model whose expressions swell past it gets
/// `AnalysisError::Cas(CasError::TooLarge)` instead of an unbounded derivation.
pub fn analyze(model: &Model) -> Result<Analysis, AnalysisError> {
    let m = model.at_parameter_values();
    let mut cas = m.scratch();
    let result = analyze_at(&m, &mut cas);
    // Past the budget the CAS stops early: whatever was derived (or failed) is unusable.
    cas.check_budget()?;
    Ok(result?(m.with_arena(cas)))
}

/// The derivation; the analysis is completed with the model and the arena it derived in.
fn analyze_at(
    m: &Model,
    cas: &mut servo_cas::Cas,
) -> Result<impl FnOnce(Model) -> Analysis + use<>, AnalysisError> {
    let mut warnings = Vec::new();

    // An output no input reaches has no index: say so before differentiating it in vain.
    if let Some(i) = reach::unreached_output(m) {
        return Err(AnalysisError::IndexUndetermined(format!(
            "no input reaches the output `{}`: neither the equations of motion nor the states' dynamics carry an input to the coordinates and states it depends on (is an input missing from `generalized_forces` or `input_matrix`?)",
            m.outputs()[i].name
        )));
    }

    // P and the realization.
    let p = coupling::coupling_matrix(m, cas)?;
    let p_rank = cas.rank(&p);
    let outputs = m.outputs().len();
    let realization = coupling::realization(p_rank, outputs);

    // Relative degree and index.
    let relative_degree = relative_degree::vector_relative_degree(m, cas)?;
    let reduction = index::reduction(m, cas, None)?;
    let dae_index = reduction.index;
    let dim = 2 * m.coordinates().len() + m.states().len();
    let internal_dynamics_dim = dim.saturating_sub(reduction.hidden.len());
    if let Some(r) = &relative_degree {
        let rmax = r.iter().copied().max().unwrap_or(0);
        let predicted = if m.constraints().is_empty() {
            rmax + 1
        } else {
            (rmax + 1).max(3)
        };
        if predicted != dae_index {
            warnings.push(Warning::IndexNotPredicted {
                index: dae_index,
                predicted,
            });
        }
    }

    // The equilibrium, P there, the linearization.
    let mut equilibrium_outputs = 0.0;
    let eq = match equilibrium::equilibrium(m, cas, Some(&p)) {
        Ok((eq, target)) => {
            equilibrium_outputs = target;
            if target != 0.0 {
                warnings.push(Warning::EquilibriumOffZero { outputs: target });
            }
            eq
        }
        Err(why) => {
            warnings.push(Warning::NoEquilibrium { why });
            let symbols = equilibrium::unknowns(m);
            let values = vec![0.0; symbols.len()];
            equilibrium::Equilibrium { symbols, values }
        }
    };
    let env = equilibrium::rest_environment(m, &eq);
    let p_numeric: Vec<Vec<f64>> = (0..p.rows())
        .map(|i| {
            (0..p.cols())
                .map(|j| cas.eval(p.get(i, j), &env).unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let numeric_rank = generic::numeric_rank(&p_numeric);
    if numeric_rank < p_rank {
        warnings.push(Warning::CouplingLosesRank {
            at_equilibrium: numeric_rank,
            generic: p_rank,
        });
    }
    let mut point: HashMap<Symbol, ExprId> = HashMap::new();
    for (s, v) in eq.symbols.iter().zip(&eq.values) {
        let r = servo_cas::number::from_f64(*v).unwrap_or_default();
        point.insert(*s, cas.number(r));
    }
    let tf = linearize::linear_pencil(m, cas, &point)?;
    let numerator: Vec<f64> = tf
        .numerator
        .iter()
        .map(|c| cas.eval_constant(*c).unwrap_or(f64::NAN))
        .collect();
    let mut uncertain = Vec::new();
    let zeros = if let Some(z) = zeros::zero_dynamics_relative_degree_two(m, cas, &env) {
        z
    } else if numerator.iter().all(|c| *c == 0.0) {
        warnings.push(Warning::ZeroPolynomialVanishes);
        Vec::new()
    } else {
        let roots = zeros::polynomial_roots(&numerator);
        uncertain = zeros::roots_with_uncertain_sign(&numerator, &roots);
        roots
    };
    if !uncertain.is_empty() {
        warnings.push(Warning::UncertainZeros {
            degree: numerator.len() - 1,
            zeros: uncertain.clone(),
        });
    }
    if zeros.len() != internal_dynamics_dim {
        warnings.push(Warning::ZeroCount {
            zeros: zeros.len(),
            internal: internal_dynamics_dim,
        });
    }
    // Fewer finite zeros than internal states: the relative degree changes at the
    // equilibrium, and the zeros there do not tell the zero dynamics' stability.
    let minimum_phase = if internal_dynamics_dim == 0
        || !uncertain.is_empty()
        || zeros.len() != internal_dynamics_dim
    {
        None
    } else {
        Some(zeros.iter().all(|z| zeros::is_stable(*z)))
    };
    let equilibrium = eq.symbols.iter().copied().zip(eq.values).collect();
    Ok(move |model| Analysis {
        model,
        p,
        p_numeric,
        p_rank,
        realization,
        relative_degree,
        dae_index,
        internal_dynamics_dim,
        flat: internal_dynamics_dim == 0,
        zero_dynamics_eigenvalues: zeros,
        minimum_phase,
        transfer_function: (outputs == 1).then_some(tf),
        symbolic_transfer_function: None,
        equilibrium,
        equilibrium_outputs,
        warnings,
    })
}
