//! `servo analyze FILE [--model NAME] [--param k=v]... [--const f=4]... [--json]`.

use std::collections::HashMap;
use std::path::PathBuf;

use serde_json::{Value, json};
use servo_cas::{ExprId, Symbol};
use servo_model::{Analysis, Model};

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
}

/// Run the command; `Err` carries the whole message for stderr.
pub fn run(args: &Args) -> Result<(), String> {
    let (model, overrides) = load(
        &args.file,
        args.model.as_deref(),
        &args.params,
        &args.consts,
    )?;
    let mut analysis = servo_model::analyze(&model, &overrides).map_err(|e| {
        format!(
            "error: {}: cannot analyse model `{}`: {e}",
            args.file.display(),
            model.name
        )
    })?;
    servo_model::add_symbolic_transfer_function(&mut analysis, &model);
    if args.json {
        let text = serde_json::to_string_pretty(&to_json(&analysis))
            .map_err(|e| format!("error: cannot write JSON: {e}"))?;
        println!("{text}");
    } else {
        print!("{}", servo_model::text_report(&analysis));
    }
    Ok(())
}

/// Read, compile and select the model, and evaluate the `--param` overrides.
pub fn load(
    file: &PathBuf,
    name: Option<&str>,
    params: &[String],
    consts: &[String],
) -> Result<(Model, HashMap<Symbol, ExprId>), String> {
    let shown = file.display().to_string();
    let src =
        std::fs::read_to_string(file).map_err(|e| format!("error: cannot read {shown}: {e}"))?;
    let sizes = parse_consts(consts)?;
    let models = servo_model::compile_source(&src, &sizes).map_err(|d| d.render(&shown, &src))?;
    let mut model = match name {
        Some(n) => models
            .into_iter()
            .find(|m| m.name == n)
            .ok_or_else(|| format!("error: {shown} declares no model `{n}`"))?,
        None => {
            if models.len() > 1 {
                let names: Vec<&str> = models.iter().map(|m| m.name.as_str()).collect();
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
    let mut overrides = HashMap::new();
    for p in params {
        let (k, v) = p.split_once('=').ok_or_else(|| {
            format!("error: `--param {p}`: expected NAME=VALUE, e.g. `--param alpha=pi/4`")
        })?;
        let k = k.trim();
        let Some(symbol) = model.parameter(k).map(|p| p.symbol) else {
            let known: Vec<&str> = model.parameters.iter().map(|p| p.name.as_str()).collect();
            return Err(format!(
                "error: `--param {p}`: model `{}` has no parameter `{k}` (its parameters: {})",
                model.name,
                if known.is_empty() {
                    "none".to_owned()
                } else {
                    known.join(", ")
                }
            ));
        };
        let value = servo_model::constant_value(&mut model.cas, v)
            .map_err(|e| format!("error: `--param {p}`: {e}"))?;
        overrides.insert(symbol, value);
    }
    Ok((model, overrides))
}

/// `--const NAME=INTEGER` options.
pub fn parse_consts(consts: &[String]) -> Result<HashMap<String, i64>, String> {
    let mut sizes = HashMap::new();
    for c in consts {
        let (k, v) = c.split_once('=').ok_or_else(|| {
            format!("error: `--const {c}`: expected NAME=INTEGER, e.g. `--const f=4`")
        })?;
        let v: i64 = v
            .trim()
            .parse()
            .map_err(|_| format!("error: `--const {c}`: `{v}` is not an integer"))?;
        sizes.insert(k.trim().to_owned(), v);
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
    let nmp = servo_model::report::NonMinimumPhase::of(a);
    let pairs =
        |zs: &[[f64; 2]]| -> Vec<Value> { zs.iter().map(|z| json!([z[0], z[1]])).collect() };
    let params: serde_json::Map<String, Value> = a
        .parameters
        .iter()
        .map(|(n, exact, v)| (n.clone(), json!({ "value": v, "exact": exact })))
        .collect();
    let equilibrium: serde_json::Map<String, Value> = a
        .equilibrium
        .iter()
        .map(|(n, v)| (n.clone(), json!(v)))
        .collect();
    json!({
        "model": a.model,
        "coordinates": a.coordinates,
        "inputs": a.inputs,
        "outputs": a.outputs,
        "multipliers": a.multipliers,
        "P": a.p,
        "P_numeric": a.p_numeric,
        "P_rank": a.p_rank,
        "realization": a.realization.as_str(),
        "relative_degree": a.relative_degree,
        "dae_index": a.dae_index,
        "internal_dynamics_dim": a.internal_dynamics_dim,
        "flat": a.flat,
        "zero_dynamics_eigenvalues": zeros,
        "minimum_phase": a.minimum_phase,
        "warnings": a.warnings,
        "unstable_zeros": pairs(&nmp.unstable),
        "imaginary_axis_zeros": pairs(&nmp.marginal),
        "states": a.states,
        "output_functions": a.output_functions,
        "parameters": params,
        "transfer_function": a.transfer_function,
        "transfer_function_symbolic": a.transfer_function_symbolic,
        "equilibrium": equilibrium,
        "verdict": a.verdict(),
    })
}
