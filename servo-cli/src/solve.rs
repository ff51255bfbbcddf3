//! `servo solve FILE --traj z=smoothstep(z0,z1,t0,tf,s) ... --dt 0.01`: the inverse model by
//! a fixed-step integrator on the run-time tape, written as DESIGN.md's CSV.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use servo_model::report;
use servo_model::{Compiled, FormulationKind, Model};
use servo_runtime::{
    Dae, Method, NewtonOptions, Schedule, Smoothstep, Trajectory, reference_signals,
};

/// Arguments of `servo solve`.
#[derive(clap::Args)]
pub struct Args {
    /// The `.servo` file.
    file: PathBuf,
    /// Which model of the file.
    #[arg(long)]
    model: Option<String>,
    /// A reference per output: `z=smoothstep(z0,z1,t0,tf,s)`.
    #[arg(long = "traj", value_name = "OUTPUT=smoothstep(z0,z1,t0,tf,s)")]
    trajectories: Vec<String>,
    /// The step size.
    #[arg(long)]
    dt: f64,
    /// End time (default: the latest tf of the trajectories).
    #[arg(long = "t-end")]
    t_end: Option<f64>,
    /// original | projected | substituted | extended (index 1 by minimal extension).
    #[arg(long, default_value = "original")]
    formulation: String,
    /// implicit-euler | linear-implicit-euler | bdf2 … bdf5 | radau3 | radau5.
    #[arg(long, default_value = "implicit-euler")]
    method: String,
    /// Newton iterations per step.
    #[arg(long = "newton-max-iter", default_value_t = 10)]
    newton_max_iter: usize,
    /// Newton tolerance (scaled update and backward-error residual).
    #[arg(long = "newton-tol", default_value_t = 1e-10)]
    newton_tol: f64,
    /// Override a parameter, e.g. `--param alpha=pi/4`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Override a structural size, e.g. `--const f=4`.
    #[arg(long = "const", value_name = "NAME=INTEGER")]
    consts: Vec<String>,
    /// Write the CSV here (default: stdout).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write an SVG plot of the reference, the coordinates and the inputs here.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Skip the forward simulation of the computed input.
    #[arg(long = "no-verify")]
    no_verify: bool,
    /// Add a `condition_number` column: κ₂ of the Newton matrix at each step (seed Fig. 15).
    #[arg(long)]
    condition: bool,
    /// Integrate even when the outputs are non-minimum phase (zeros with positive real part):
    /// the internal dynamics then grows without bound.
    #[arg(long = "allow-unstable-zero-dynamics")]
    allow_unstable_zero_dynamics: bool,
}

/// Run the command; `Err` carries the whole message for stderr.
pub fn run(args: &Args) -> Result<(), String> {
    let model = crate::analyze::load(
        &args.file,
        args.model.as_deref(),
        &args.params,
        &args.consts,
    )?;
    let kind = FormulationKind::from_name(&args.formulation)
        .filter(|k| *k != FormulationKind::Forward)
        .ok_or_else(|| {
            format!(
                "error: unknown formulation `{}`: expected original, projected, substituted or extended",
                args.formulation
            )
        })?;
    let method = Method::from_name(&args.method).ok_or_else(|| {
        format!(
            "error: unknown method `{}`: expected implicit-euler, linear-implicit-euler, bdf2, bdf3, bdf4, bdf5, radau3 or radau5",
            args.method
        )
    })?;
    if !(args.dt > 0.0 && args.dt.is_finite()) {
        return Err(format!(
            "error: `--dt {}`: the step size must be positive",
            args.dt
        ));
    }
    let trajectories = parse_trajectories(&model, &args.trajectories)?;
    let t0 = trajectories
        .iter()
        .map(|t| t.t0)
        .fold(f64::INFINITY, f64::min);
    let t_end = args.t_end.unwrap_or_else(|| {
        trajectories
            .iter()
            .map(|t| t.tf)
            .fold(f64::NEG_INFINITY, f64::max)
    });
    if t_end.is_nan() || t_end <= t0 {
        return Err(format!(
            "error: `--t-end {t_end}` is not after the start time {t0}"
        ));
    }
    // One analysis at these parameters: the zero dynamics (refuse unstable ones before
    // integrating) and the relative degree.
    let relative_degree = match servo_model::analyze(&model) {
        Ok(a) => {
            check_zero_dynamics(&a, args.allow_unstable_zero_dynamics)?;
            a.relative_degree
        }
        Err(e) => {
            eprintln!(
                "warning: the zero dynamics of `{}` was not checked (the analysis failed: {e})",
                model.name()
            );
            // The relative degree is the analysis' first step: past the work budget there,
            // a second try would spend the same budget again for the same error.
            if e.is_too_large() {
                None
            } else {
                servo_model::relative_degree(&model).ok().flatten()
            }
        }
    };
    // The input is continuous only if s ≥ r (DESIGN.md, "Trajectories").
    if let Some(r) = relative_degree {
        for ((o, tr), ri) in model.outputs().iter().zip(&trajectories).zip(&r) {
            if tr.s < *ri {
                eprintln!(
                    "warning: the trajectory of `{}` has s = {} below the relative degree {ri}: the computed input will not be continuous",
                    o.name, tr.s
                );
            }
        }
    }
    let compiled = servo_model::compile(&model, kind).map_err(|e| format!("error: {e}"))?;
    let dae = servo_model::backend::tape::build(&compiled);
    let table = Table::new(&compiled);
    let options = NewtonOptions {
        max_iterations: args.newton_max_iter.max(1),
        tolerance: args.newton_tol,
    };
    let schedule = Schedule::until(method, t0, t_end, args.dt).with_options(options);
    let steps = schedule.steps;
    let orders = &compiled.reference_orders;
    let n = dae.dimension();
    let mut k = vec![0.0; dae.known_len()];
    let mut newton_matrix = vec![0.0; n * n];
    let mut csv = table.header(args.condition);
    let (mut worst, mut most_iterations) = (0.0f64, 0);
    let solved = servo_runtime::integrate(
        dae,
        &schedule,
        |t, out| reference_signals(&trajectories, orders, t, out),
        |integrator, stats| {
            // Rows at t0 + i·dt exactly (the integrator's clock sums the steps).
            let t = schedule.time(integrator.steps());
            reference_signals(&trajectories, orders, t, &mut k);
            let (iterations, residual, kappa) = match stats {
                None => (0, 0.0, args.condition.then_some(f64::NAN)),
                Some(stats) => {
                    worst = worst.max(stats.residual_norm);
                    most_iterations = most_iterations.max(stats.iterations);
                    let kappa = args.condition.then(|| {
                        if integrator.newton_matrix(&mut newton_matrix) {
                            condition_number(&newton_matrix, n)
                        } else {
                            f64::NAN
                        }
                    });
                    (stats.iterations, stats.residual_norm, kappa)
                }
            };
            table.row(
                &mut csv,
                t,
                integrator.state(),
                &k,
                iterations,
                residual,
                kappa,
            );
        },
    );
    if let Err(e) = solved {
        finish(args, &csv)?;
        return Err(match e.step() {
            Some(0) => format!(
                "error: consistent initial values (static equilibrium at z_d(t0)) failed: {e}"
            ),
            Some(i) => format!(
                "error: the solve failed at step {i} of {steps}: {e}; the {i} rows before it were written"
            ),
            None => format!("error: {e}"),
        });
    }
    finish(args, &csv)?;
    if args.plot.is_some() || !args.no_verify {
        // Plot and verify what was written, read back as `servo simulate` reads it: the check
        // then covers the printed precision too, not only the solver's values.
        let table = crate::simulate::Csv::parse(&csv, "the solution")?;
        if let Some(path) = &args.plot {
            plot_solution(path, &model, &table, &trajectories)?;
        }
        if !args.no_verify {
            verify(&model, &table, &trajectories)?;
        }
    }
    eprintln!(
        "{} / {}: {steps} steps of {} with dt = {}; largest constraint residual {worst:.3e}; at most {most_iterations} Newton iterations per step",
        model.name(),
        kind.as_str(),
        args.method,
        args.dt
    );
    Ok(())
}

/// Refuse a non-minimum-phase model (zeros with Re z > 0 beyond the analysis' tolerance):
/// integrated forward in time, its inverse model follows internal dynamics that grows
/// exponentially, so the computed input is useless however small the step. Zeros on the
/// imaginary axis (an undamped chain) only warn: that internal dynamics is bounded for
/// simple zeros and the seed solves such cases.
fn check_zero_dynamics(a: &servo_model::Analysis, allow_unstable: bool) -> Result<(), String> {
    let nmp = a.non_minimum_phase();
    let output_names = a.model.output_names();
    let outputs = output_names.join(", ");
    let many = output_names.len() > 1;
    let model = a.model.name();
    if !nmp.unstable.is_empty() {
        let largest = nmp
            .unstable
            .iter()
            .map(|z| z[0])
            .fold(f64::NEG_INFINITY, f64::max);
        let rate = report::format_zeros(&[[largest, 0.0]]);
        let zeros = report::format_zeros(&nmp.unstable);
        let what = format!(
            "the output{} {outputs} of `{}` {} non-minimum phase at these parameters: unstable zero{} {zeros} (zero dynamics eigenvalues with positive real part)",
            if many { "s" } else { "" },
            model,
            if many { "are" } else { "is" },
            if nmp.unstable.len() == 1 { "" } else { "s" },
        );
        if allow_unstable {
            eprintln!(
                "warning: {what}; integrating anyway (--allow-unstable-zero-dynamics): the internal dynamics grows like e^({rate} t)"
            );
            return Ok(());
        }
        return Err(format!(
            "error: {what}.\n\
             The inverse model cannot be integrated forward in time: its internal dynamics grows without bound (like e^({rate} t)) whatever the step size, and so would the computed input. \
             Stable inversion (a boundary value problem in time, non-causal) is not implemented yet; choose outputs whose zeros are in the left half-plane (`servo analyze` lists them), or pass --allow-unstable-zero-dynamics to integrate anyway. Nothing was written."
        ));
    }
    if !nmp.marginal.is_empty() {
        eprintln!(
            "warning: the output{} {outputs} of `{}` {} not minimum phase: zero{} on the imaginary axis {} (marginally stable zero dynamics); the solve proceeds, but the internal dynamics of the inverse model does not decay",
            if many { "s" } else { "" },
            model,
            if many { "are" } else { "is" },
            if nmp.marginal.len() == 1 { "" } else { "s" },
            report::format_zeros(&nmp.marginal)
        );
    } else if a.minimum_phase.is_none() && a.internal_dynamics_dim > 0 {
        eprintln!(
            "warning: whether the zero dynamics of `{}` is stable was left undecided by the analysis (see `servo analyze`); the solve proceeds",
            model
        );
    }
    Ok(())
}

fn finish(args: &Args, csv: &str) -> Result<(), String> {
    match &args.out {
        Some(p) => crate::write_atomically(p, csv),
        None => {
            print!("{csv}");
            Ok(())
        }
    }
}

/// One smoothstep per output, in the model's output order.
fn parse_trajectories(model: &Model, specs: &[String]) -> Result<Vec<Smoothstep>, String> {
    let mut by_name: HashMap<String, Smoothstep> = HashMap::new();
    for spec in specs {
        let (name, rest) = spec.split_once('=').ok_or_else(|| {
            format!("error: `--traj {spec}`: expected OUTPUT=smoothstep(z0,z1,t0,tf,s)")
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
        let rest = rest.trim();
        let inner = rest
            .strip_prefix("smoothstep(")
            .and_then(|r| r.strip_suffix(')'))
            .ok_or_else(|| format!("error: `--traj {spec}`: expected smoothstep(z0,z1,t0,tf,s)"))?;
        let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
        if parts.len() != 5 {
            return Err(format!(
                "error: `--traj {spec}`: smoothstep takes 5 arguments (z0, z1, t0, tf, s), found {}",
                parts.len()
            ));
        }
        let mut v = [0.0; 4];
        for (slot, text) in v.iter_mut().zip(&parts[..4]) {
            *slot = servo_model::constant_number(text)
                .map_err(|e| format!("error: `--traj {spec}`: `{text}`: {e}"))?;
        }
        let s: usize = parts[4].parse().map_err(|_| {
            format!(
                "error: `--traj {spec}`: s = `{}` must be a non-negative integer",
                parts[4]
            )
        })?;
        let tr = Smoothstep::new(v[0], v[1], v[2], v[3], s)
            .map_err(|e| format!("error: `--traj {spec}`: {e}"))?;
        if by_name.insert(name.to_owned(), tr).is_some() {
            return Err(format!("error: two trajectories for the output `{name}`"));
        }
    }
    let mut out = Vec::new();
    for o in model.outputs() {
        match by_name.remove(&o.name) {
            Some(t) => out.push(t),
            None => {
                return Err(format!(
                    "error: no trajectory for the output `{}`: add `--traj {}=smoothstep(z0,z1,t0,tf,s)`",
                    o.name, o.name
                ));
            }
        }
    }
    Ok(out)
}

/// The CSV columns of DESIGN.md, read from a solution row through the compiled formulation.
struct Table<'a> {
    compiled: &'a Compiled,
}

impl<'a> Table<'a> {
    fn new(compiled: &'a Compiled) -> Table<'a> {
        Table { compiled }
    }

    fn header(&self, condition: bool) -> String {
        let mut names = vec!["t"];
        names.extend(self.compiled.variables.iter().map(|(n, _)| n.as_str()));
        names.extend(["newton_iterations", "residual_norm"]);
        let mut s = names.join(",");
        if condition {
            s.push_str(",condition_number");
        }
        s.push('\n');
        s
    }

    #[allow(clippy::too_many_arguments)]
    fn row(
        &self,
        out: &mut String,
        t: f64,
        w: &[f64],
        k: &[f64],
        iterations: usize,
        residual: f64,
        kappa: Option<f64>,
    ) {
        let _ = write!(out, "{}", number(t));
        for v in self.compiled.eval_variables(t, w, k) {
            let _ = write!(out, ",{}", number(v));
        }
        let _ = write!(out, ",{iterations},{residual:e}");
        if let Some(c) = kappa {
            let _ = write!(out, ",{c:e}");
        }
        out.push('\n');
    }
}

/// Shortest round-trip text: plain for ordinary magnitudes, exponent form otherwise.
fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Feed the computed input into the forward model and report how closely the outputs
/// follow z_d (seed Sect. 3.3: a DAE solver may return a wrong solution without notice).
fn verify(
    model: &Model,
    table: &crate::simulate::Csv,
    trajectories: &[Smoothstep],
) -> Result<(), String> {
    let (sim, error) = crate::forward::simulate_table(model, table, "the solution", 4)?;
    let mut worst: f64 = 0.0;
    let mut zd = [0.0];
    for (tk, _, z) in &sim.rows {
        for (zi, tr) in z.iter().zip(trajectories) {
            tr.derivatives(*tk, &mut zd);
            worst = worst.max((zi - zd[0]).abs());
        }
    }
    match error {
        Some(e) => eprintln!("verification: {e} (tracking error up to there {worst:.3e})"),
        None => eprintln!(
            "verification: the forward simulation of the computed input tracks z_d within {worst:.3e} (max over the samples)"
        ),
    }
    Ok(())
}

/// κ₂ = σ_max / σ_min of a row-major n×n matrix (seed Fig. 15); infinite when singular.
fn condition_number(j: &[f64], n: usize) -> f64 {
    let m = nalgebra::DMatrix::from_row_slice(n, n, j);
    if m.iter().any(|x| !x.is_finite()) {
        return f64::NAN;
    }
    let sv = m.singular_values();
    let (max, min) = sv
        .iter()
        .fold((0.0f64, f64::INFINITY), |(a, b), v| (a.max(*v), b.min(*v)));
    if min == 0.0 { f64::INFINITY } else { max / min }
}

/// Reference, coordinates and inputs over time.
fn plot_solution(
    path: &std::path::Path,
    model: &Model,
    table: &crate::simulate::Csv,
    trajectories: &[Smoothstep],
) -> Result<(), String> {
    use crate::plot::Panel;
    let t = table.column("t").unwrap_or(0);
    let series = |names: &[String]| -> Vec<(String, Vec<(f64, f64)>)> {
        names
            .iter()
            .filter_map(|n| {
                table
                    .column(n)
                    .map(|c| (n.clone(), table.rows.iter().map(|r| (r[t], r[c])).collect()))
            })
            .collect()
    };
    let mut zd = [0.0];
    let reference: Vec<(String, Vec<(f64, f64)>)> = model
        .outputs()
        .iter()
        .zip(trajectories)
        .map(|(o, tr)| {
            let pts = table
                .rows
                .iter()
                .map(|r| {
                    tr.derivatives(r[t], &mut zd);
                    (r[t], zd[0])
                })
                .collect();
            (format!("{}_d", o.name), pts)
        })
        .collect();
    let panels = [
        Panel {
            title: "Desired output trajectory".into(),
            y_label: "z_d".into(),
            series: reference,
        },
        Panel {
            title: "Coordinates".into(),
            y_label: "y".into(),
            series: series(&model.names(model.coordinates())),
        },
        Panel {
            title: "Computed input".into(),
            y_label: "u".into(),
            series: series(&model.names(model.inputs())),
        },
    ];
    crate::plot::write_svg(path, &format!("{}: inverse model", model.name()), &panels)
}
