//! The pipeline: a valid [`Model`] through analysis, formulation and compilation to the
//! artifacts every client needs. The macro and `servo codegen` take [`artifacts`] (the
//! analysis and every compiled formulation) to [`emit`]; the CLI takes one formulation
//! [`compile`]d (to a [`tape`], and for its outputs and recovered variables); the tests take
//! whichever stage they check.

use proc_macro2::TokenStream;
use servo_runtime::FormulationKind;
use servo_runtime::tape::TapeDae;

use crate::analysis::{Analysis, AnalysisError, analyze};
use crate::backend::compiled::{CompileError, Compiled};
use crate::formulation::{FormulationError, available, formulate};
use crate::model::Model;

/// Why a stage of the pipeline failed.
#[derive(Debug, Clone, PartialEq)]
pub enum PipelineError {
    /// The analysis of the model (needed by the emitted code's analysis constant).
    Analysis {
        /// The model.
        model: String,
        /// Why.
        error: AnalysisError,
    },
    /// The formulation asked for does not apply or could not be derived.
    Formulation {
        /// The model.
        model: String,
        /// The form.
        kind: FormulationKind,
        /// Why.
        error: FormulationError,
    },
    /// A formulation could not be compiled to programs.
    Compile(CompileError),
}

impl std::fmt::Display for PipelineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PipelineError::Analysis { model, error } => write!(f, "model `{model}`: {error}"),
            PipelineError::Formulation { model, kind, error } => {
                write!(f, "the {} formulation of `{model}`: {error}", kind.as_str())
            }
            PipelineError::Compile(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for PipelineError {}

impl From<CompileError> for PipelineError {
    fn from(e: CompileError) -> Self {
        PipelineError::Compile(e)
    }
}

/// What the macro and `servo codegen` emit a model from.
#[derive(Debug, Clone)]
pub struct Artifacts {
    /// The analysis at the model's parameter values.
    pub analysis: Analysis,
    /// Every formulation that applies, compiled, in [`FormulationKind::ALL`] order.
    pub compiled: Vec<Compiled>,
    /// The forms that do not apply, and why.
    pub unavailable: Vec<(FormulationKind, FormulationError)>,
}

/// Form `kind` of `model`, compiled.
pub fn compile(model: &Model, kind: FormulationKind) -> Result<Compiled, PipelineError> {
    let f = formulate(model, kind).map_err(|error| PipelineError::Formulation {
        model: model.name().to_owned(),
        kind,
        error,
    })?;
    Ok(Compiled::new(f)?)
}

/// Form `kind` of `model` as a run-time tape, at the model's parameter values.
pub fn tape(model: &Model, kind: FormulationKind) -> Result<TapeDae, PipelineError> {
    Ok(crate::backend::tape::build(&compile(model, kind)?))
}

/// The analysis and every formulation that applies, compiled.
pub fn artifacts(model: &Model) -> Result<Artifacts, PipelineError> {
    let analysis = analyze(model).map_err(|error| PipelineError::Analysis {
        model: model.name().to_owned(),
        error,
    })?;
    let (forms, unavailable) = available(model);
    let compiled = forms
        .into_iter()
        .map(Compiled::new)
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Artifacts {
        analysis,
        compiled,
        unavailable,
    })
}

/// The Rust items of `model` (`servo_model!`'s expansion); `source` is the model's text,
/// kept as a constant in the generated code.
pub fn emit(model: &Model, source: &str) -> Result<TokenStream, PipelineError> {
    let artifacts = artifacts(model)?;
    Ok(crate::backend::rust::emit(
        model,
        &artifacts.analysis,
        &artifacts.compiled,
        source,
    ))
}

/// The code for every model of a `.servo` source, formatted (`servo codegen`).
pub fn codegen_source(src: &str, models: &[Model]) -> Result<String, String> {
    let mut items = TokenStream::new();
    for m in models {
        items.extend(emit(m, src).map_err(|e| e.to_string())?);
    }
    crate::backend::rust::format(items)
}
