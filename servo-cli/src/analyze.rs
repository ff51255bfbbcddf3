//! `servo analyze FILE [--model NAME] [--param k=v]... [--const f=4]... [--json]`.

use std::collections::HashMap;
use std::path::PathBuf;

use serde_json::{Value, json};
use servo_model::report;
use servo_model::{Analysis, Model, ParameterError};

/// Arguments of `servo analyze`.
#[derive(clap::Args)]
pub struct Args {
    /// The `.servo` file.
    file: PathBuf,
    /// Which model of the file (needed when it declares several).
    #[arg(long)]
    model: Option<String>,
    /// Override a parameter value, e.g. `--param alpha=pi/4` (an exact constant expression).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Override a structural size, e.g. `--const f=8`.
    #[arg(long = "const", value_name = "NAME=INTEGER")]
    consts: Vec<String>,
    /// Print DESIGN.md's JSON object instead of the readable report.
    #[arg(long)]
    json: bool,
    /// The model's text given in-process (`servo_cli::api`) instead of read from `file`.
    #[arg(skip)]
    pub(crate) source: Option<crate::input::Source>,
}

/// Run the command; `Err` carries the whole message for stderr.
pub fn run(args: &Args) -> Result<(), String> {
    let text = analysis_text(args)?;
    crate::output::to_stdout(&text)
}

/// What `run` prints: the report, or DESIGN.md's JSON object with `--json`.
pub(crate) fn analysis_text(args: &Args) -> Result<String, String> {
    let model = load(
        &args.file,
        args.source.as_ref(),
        args.model.as_deref(),
        &args.params,
        &args.consts,
    )?;
    let analysis = servo_model::analyze(&model)
        .map_err(|e| {
            format!(
                "error: {}: cannot analyse model `{}`: {e}",
                args.source
                    .as_ref()
                    .map_or(args.file.display().to_string(), |s| s.name.clone()),
                model.name()
            )
        })?
        .with_symbolic_transfer_function(&model);
    if args.json {
        let text = serde_json::to_string_pretty(&to_json(&analysis))
            .map_err(|e| format!("error: cannot write JSON: {e}"))?;
        Ok(format!("{text}\n"))
    } else {
        Ok(report::text_report(&analysis))
    }
}

/// Read, compile and select the model, taken at the `--param` values.
pub fn load(
    file: &std::path::Path,
    source: Option<&crate::input::Source>,
    name: Option<&str>,
    params: &[String],
    consts: &[String],
) -> Result<Model, String> {
    let (shown, src) = crate::input::model_text(file, source)?;
    let sizes = parse_consts(consts)?;
    let models = servo_model::compile_source(&src, &sizes).map_err(|d| d.render(&shown, &src))?;
    let model = match name {
        Some(n) => models
            .into_iter()
            .find(|m| m.name() == n)
            .ok_or_else(|| format!("error: {shown} declares no model `{n}`"))?,
        None => {
            if models.len() > 1 {
                let names: Vec<&str> = models.iter().map(|m| m.name()).collect();
                return Err(format!(
                    "error: {shown} declares several models ({}): choose one with --model NAME",
                    names.join(", ")
                ));
            }
            models
                .into_iter()
                .next()
                .ok_or_else(|| format!("error: {shown} declares no model"))?
        }
    };
    let mut pairs = Vec::with_capacity(params.len());
    for p in params {
        let (k, v) = p.split_once('=').ok_or_else(|| {
            format!("error: `--param {p}`: expected NAME=VALUE, e.g. `--param alpha=pi/4`")
        })?;
        pairs.push((p, k.trim(), v));
    }
    let values: Vec<(&str, &str)> = pairs.iter().map(|(_, k, v)| (*k, *v)).collect();
    model.with_parameters(&values).map_err(|e| {
        let given = |name: &str| {
            pairs
                .iter()
                .rev()
                .find(|(_, k, _)| *k == name)
                .map_or(name.to_owned(), |(p, _, _)| (*p).clone())
        };
        match e {
            ParameterError::Unknown { name, known } => format!(
                "error: `--param {}`: model `{}` has no parameter `{name}` (its parameters: {})",
                given(&name),
                model.name(),
                if known.is_empty() {
                    "none".to_owned()
                } else {
                    known.join(", ")
                }
            ),
            ParameterError::Duplicate(name) => format!(
                "error: `--param {}`: the parameter `{name}` is given twice",
                given(&name)
            ),
            ParameterError::Value { name, message } => {
                format!("error: `--param {}`: {message}", given(&name))
            }
        }
    })
}

/// `--const NAME=INTEGER` options.
pub fn parse_consts(consts: &[String]) -> Result<HashMap<String, i64>, String> {
    let mut sizes = HashMap::new();
    for c in consts {
        let (k, v) = c.split_once('=').ok_or_else(|| {
            format!("error: `--const {c}`: expected NAME=INTEGER, e.g. `--const f=4`")
        })?;
        let v: i64 = v.trim().parse().map_err(|e: std::num::ParseIntError| {
            use std::num::IntErrorKind;
            let sizes = format!("sizes must lie in 0..={}", servo_model::front::MAX_SIZE);
            match e.kind() {
                IntErrorKind::PosOverflow => {
                    format!("error: `--const {c}`: `{}` is too large: {sizes}", v.trim())
                }
                IntErrorKind::NegOverflow => {
                    format!("error: `--const {c}`: `{}` is too small: {sizes}", v.trim())
                }
                _ => format!("error: `--const {c}`: `{v}` is not an integer"),
            }
        })?;
        if sizes.insert(k.trim().to_owned(), v).is_some() {
            return Err(format!(
                "error: `--const {c}`: the size `{}` is given twice",
                k.trim()
            ));
        }
    }
    Ok(sizes)
}

/// DESIGN.md's keys first, in its order, then the extras.
fn to_json(a: &Analysis) -> Value {
    let zeros: Vec<Value> = a
        .zero_dynamics_eigenvalues
        .iter()
        .map(|z| json!([z[0], z[1]]))
        .collect();
    // Why it is not minimum phase (empty unless `minimum_phase` is false): the zeros with
    // positive real part and those on the imaginary axis, within the minimum-phase tolerance.
    let nmp = a.non_minimum_phase();
    let pairs =
        |zs: &[[f64; 2]]| -> Vec<Value> { zs.iter().map(|z| json!([z[0], z[1]])).collect() };
    let params: serde_json::Map<String, Value> = report::parameters(a)
        .into_iter()
        .map(|(n, exact, v)| (n, json!({ "value": v, "exact": exact })))
        .collect();
    let equilibrium: serde_json::Map<String, Value> = report::equilibrium(a)
        .into_iter()
        .map(|(n, v)| (n, json!(v)))
        .collect();
    let names = report::names(a);
    let warnings: Vec<String> = a.warnings.iter().map(ToString::to_string).collect();
    json!({
        "model": a.model.name(),
        "coordinates": names.coordinates,
        "inputs": names.inputs,
        "outputs": names.outputs,
        "multipliers": names.multipliers,
        "P": report::p_entries(a),
        "P_numeric": a.p_numeric,
        "P_rank": a.p_rank,
        "realization": a.realization.as_str(),
        "relative_degree": a.relative_degree,
        "dae_index": a.dae_index,
        "internal_dynamics_dim": a.internal_dynamics_dim,
        "flat": a.flat,
        "zero_dynamics_eigenvalues": zeros,
        "minimum_phase": a.minimum_phase,
        "warnings": warnings,
        "unstable_zeros": pairs(&nmp.unstable),
        "imaginary_axis_zeros": pairs(&nmp.marginal),
        "states": names.states,
        "output_functions": report::output_functions(a),
        "parameters": params,
        "transfer_function": a.transfer_function.as_ref().map(report::transfer_function),
        "transfer_function_symbolic": a.symbolic_transfer_function.as_ref().map(report::transfer_function),
        "equilibrium": equilibrium,
        "verdict": report::verdict(a),
    })
}
