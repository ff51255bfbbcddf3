//! `--traj OUTPUT=REFERENCE` (DESIGN.md, "Trajectories"): a smoothstep, or any expression in
//! `t` with smoothsteps as functions of t, compiled with exact derivatives up to the order
//! the formulation reads; or `@file.csv[:column]`, samples through the state-variable filter
//! ([`crate::samples`]).

use std::collections::HashMap;

use servo_model::{ExpressionReference, Model};
use servo_runtime::{PreparedSmoothstep, Smoothstep, Trajectory};

use crate::samples::SampledReference;

/// One output's reference.
#[derive(Debug)]
pub enum Reference {
    /// `smoothstep(z0,z1,t0,tf,s)` alone: evaluated directly (boxed: its tables are large).
    Smoothstep(Box<PreparedSmoothstep>),
    /// Any other expression in t.
    Expression(Box<ExpressionReference>),
    /// Samples through the state-variable filter.
    Sampled(Box<SampledReference>),
}

impl Reference {
    /// The smoothsteps it contains.
    pub fn smoothsteps(&self) -> Vec<Smoothstep> {
        match self {
            Reference::Smoothstep(p) => vec![*p.smoothstep()],
            Reference::Expression(e) => e.smoothsteps().to_vec(),
            Reference::Sampled(_) => Vec::new(),
        }
    }

    /// The first and the last sample's times of a sampled reference.
    pub fn samples_span(&self) -> Option<(f64, f64)> {
        match self {
            Reference::Sampled(s) => Some(s.span()),
            _ => None,
        }
    }

    /// How many derivatives are continuous everywhere (`None`: all, the expression is
    /// analytic): a smoothstep's s, an expression's smallest s, 0 with a kink (`abs`).
    pub fn smoothness(&self) -> Option<usize> {
        match self {
            Reference::Smoothstep(p) => Some(p.smoothstep().s),
            Reference::Expression(e) => e.smoothness(),
            // The filter's output is r + 1 times continuously differentiable (its input, the
            // hold, is continuous).
            Reference::Sampled(s) => Some(s.order() + 1),
        }
    }
}

impl Trajectory for Reference {
    fn derivatives(&self, t: f64, out: &mut [f64]) {
        match self {
            Reference::Smoothstep(p) => p.derivatives(t, out),
            Reference::Expression(e) => e.derivatives(t, out),
            Reference::Sampled(s) => s.derivatives(t, out),
        }
    }
}

/// A `--traj` argument split and checked against the model's outputs.
pub struct Spec {
    /// The argument as given, for messages.
    pub spec: String,
    /// The output's name.
    pub output: String,
    /// The right side.
    pub text: String,
    /// For samples: the filter's order r (it gives z_d … z_d^(r)), the output's relative
    /// degree; `None` until the analysis sets it (then the order asked for).
    pub filter_order: Option<usize>,
    /// For samples: `--filter-tau` (default 5 sample intervals).
    pub filter_tau: Option<f64>,
}

/// One spec per output, in the model's output order.
pub fn parse_specs(model: &Model, specs: &[String]) -> Result<Vec<Spec>, String> {
    let mut by_name: HashMap<String, Spec> = HashMap::new();
    for spec in specs {
        let (name, rest) = spec.split_once('=').ok_or_else(|| {
            format!("error: `--traj {spec}`: expected OUTPUT=REFERENCE, e.g. z=smoothstep(z0,z1,t0,tf,s) or z=0.2*sin(2*pi*t)")
        })?;
        let name = name.trim();
        if !model.outputs().iter().any(|o| o.name == name) {
            let names: Vec<&str> = model.outputs().iter().map(|o| o.name.as_str()).collect();
            return Err(format!(
                "error: `--traj {spec}`: model `{}` has no output `{name}` (its outputs: {})",
                model.name(),
                names.join(", ")
            ));
        }
        let parsed = Spec {
            spec: spec.clone(),
            output: name.to_owned(),
            text: rest.trim().to_owned(),
            filter_order: None,
            filter_tau: None,
        };
        if by_name.insert(name.to_owned(), parsed).is_some() {
            return Err(format!("error: two trajectories for the output `{name}`"));
        }
    }
    let mut out = Vec::new();
    for o in model.outputs() {
        match by_name.remove(&o.name) {
            Some(s) => out.push(s),
            None => {
                return Err(format!(
                    "error: no trajectory for the output `{}`: add `--traj {}=smoothstep(z0,z1,t0,tf,s)` (or any expression in t)",
                    o.name, o.name
                ));
            }
        }
    }
    Ok(out)
}

/// The reference of `spec` with its derivatives up to `order`. A lone
/// `smoothstep(z0,z1,t0,tf,s)` is evaluated directly (the same values the expression would
/// give, without the program around them).
pub fn compile(spec: &Spec, order: usize) -> Result<Reference, String> {
    if let Some(file) = spec.text.strip_prefix('@') {
        let (path, column) = split_file(file);
        let filter_order = spec.filter_order.unwrap_or(order).max(order);
        let sampled =
            SampledReference::read(path, column, &spec.output, filter_order, spec.filter_tau)
                .map_err(|e| format!("error: `--traj {}`: {e}", spec.spec))?;
        return Ok(Reference::Sampled(Box::new(sampled)));
    }
    let e = ExpressionReference::compile(&spec.text, order)
        .map_err(|e| format!("error: `--traj {}`: {e}", spec.spec))?;
    Ok(match e.as_smoothstep() {
        Some(step) => Reference::Smoothstep(Box::new(step.prepare())),
        None => Reference::Expression(Box::new(e)),
    })
}

/// The samples' file of a `@file.csv[:column]` reference.
pub fn sample_file(spec: &Spec) -> Option<std::path::PathBuf> {
    let file = spec.text.strip_prefix('@')?;
    Some(split_file(file).0.into())
}

/// `path` or `path:column`: a name that is a file is the path whole (it may contain `:`);
/// otherwise the text after the last `:` is the column.
fn split_file(file: &str) -> (&str, Option<&str>) {
    if std::path::Path::new(file).is_file() {
        return (file, None);
    }
    match file.rsplit_once(':') {
        Some((path, column)) if !path.is_empty() && !column.is_empty() => (path, Some(column)),
        _ => (file, None),
    }
}
