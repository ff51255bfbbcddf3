//! `servo solve FILE --traj z=smoothstep(z0,z1,t0,tf,s) ... --dt 0.01`: the inverse model by
//! a fixed-step integrator on the run-time tape, written as DESIGN.md's CSV.

use std::fmt::Write as _;
use std::path::PathBuf;

use servo_model::report;
use servo_model::{Compiled, FormulationKind, Model};
use servo_runtime::tape::TapeDae;
use servo_runtime::{
    Dae, Integrator, Method, NewtonOptions, Schedule, SolveError, StepStats, Trajectory,
    reference_signals,
};

use crate::Failure;
use crate::checks::{ConstraintMonitor, ConstraintReport, TrackingCheck, time};
use crate::reference::{self, Reference};

/// Arguments of `servo solve`.
#[derive(clap::Args)]
pub struct Args {
    /// The `.servo` file.
    pub(crate) file: PathBuf,
    /// Which model of the file.
    #[arg(long)]
    pub(crate) model: Option<String>,
    /// A reference per output: `z=smoothstep(z0,z1,t0,tf,s)`, any expression in t
    /// (`z=0.2*sin(2*pi*t)`, sums of smoothsteps), or samples `z=@file.csv[:column]`.
    #[arg(long = "traj", value_name = "OUTPUT=REFERENCE")]
    pub(crate) trajectories: Vec<String>,
    /// The time constant τ of the state-variable filter (τs + 1)^-(r+1) of sampled
    /// references (default: 5 sample intervals).
    #[arg(long = "filter-tau")]
    pub(crate) filter_tau: Option<f64>,
    /// The step size.
    #[arg(long)]
    pub(crate) dt: f64,
    /// End time (default: the latest tf of the trajectories).
    #[arg(long = "t-end")]
    pub(crate) t_end: Option<f64>,
    /// original | projected | substituted | extended (index 1 by minimal extension).
    /// (Default `original`; `extended` with --stable-inversion.)
    #[arg(long)]
    pub(crate) formulation: Option<String>,
    /// implicit-euler | linear-implicit-euler | bdf2 … bdf5 | radau3 | radau5.
    #[arg(long, default_value = "implicit-euler")]
    pub(crate) method: String,
    /// Newton iterations per step.
    #[arg(long = "newton-max-iter", default_value_t = 10)]
    pub(crate) newton_max_iter: usize,
    /// Newton tolerance (scaled update and backward-error residual).
    #[arg(long = "newton-tol", default_value_t = 1e-10)]
    pub(crate) newton_tol: f64,
    /// Override a parameter, e.g. `--param alpha=pi/4`.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub(crate) params: Vec<String>,
    /// Override a structural size, e.g. `--const f=4`.
    #[arg(long = "const", value_name = "NAME=INTEGER")]
    pub(crate) consts: Vec<String>,
    /// Write the CSV here (default: stdout).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Write an SVG plot of the reference, the coordinates and the inputs here.
    #[arg(long)]
    pub(crate) plot: Option<PathBuf>,
    /// Skip the forward simulation of the computed input (the constraint check stays).
    #[arg(long = "no-verify")]
    pub(crate) no_verify: bool,
    /// Tolerance of the checks (exit status 3 above it), relative to each reference's range
    /// (constraint residuals: to their natural scale); see docs/cli.md.
    #[arg(long = "verify-tol", default_value_t = 1e-2)]
    pub(crate) verify_tol: f64,
    /// Add a `condition_number` column: κ₂ of the Newton matrix at each step (seed Fig. 15).
    #[arg(long)]
    pub(crate) condition: bool,
    /// Integrate even when the outputs are non-minimum phase (zeros with positive real part):
    /// the internal dynamics then grows without bound.
    #[arg(long = "allow-unstable-zero-dynamics")]
    pub(crate) allow_unstable_zero_dynamics: bool,
    /// The bounded, non-causal inverse of a non-minimum-phase output (a boundary value
    /// problem on [t0 − pre, t_end + post], the extended form, implicit Euler).
    #[arg(long = "stable-inversion")]
    pub(crate) stable_inversion: bool,
    /// The pre-actuation before t0 (default: from the unstable zeros, tails below 1e-6).
    #[arg(long, requires = "stable_inversion")]
    pub(crate) preactuation: Option<f64>,
    /// The post-actuation after the end (default: from the stable zeros, tails below 1e-6).
    #[arg(long, requires = "stable_inversion")]
    pub(crate) postactuation: Option<f64>,
    /// The model's text given in-process (`servo_cli::api`) instead of read from `file`.
    #[arg(skip)]
    pub(crate) source: Option<crate::input::Source>,
}

/// Run the command; `Err` carries the whole message for stderr and says which exit status
/// it gets: 1 for an error, 3 for a finished solve whose checks failed (DESIGN.md).
pub fn run(args: &Args) -> Result<(), Failure> {
    let model = crate::analyze::load(
        &args.file,
        args.source.as_ref(),
        args.model.as_deref(),
        &args.params,
        &args.consts,
    )?;
    let formulation = args.formulation.as_deref().unwrap_or("original");
    let kind = FormulationKind::from_name(formulation)
        .filter(|k| *k != FormulationKind::Forward)
        .ok_or_else(|| {
            format!(
                "error: unknown formulation `{}`: expected original, projected, substituted or extended",
                formulation
            )
        })?;
    let method = Method::from_name(&args.method).ok_or_else(|| {
        format!(
            "error: unknown method `{}`: expected implicit-euler, linear-implicit-euler, bdf2, bdf3, bdf4, bdf5, radau3 or radau5",
            args.method
        )
    })?;
    if !args.dt.is_finite() {
        return Err(format!(
            "error: `--dt {}`: the step size must be finite",
            number(args.dt)
        )
        .into());
    }
    if args.dt <= 0.0 {
        return Err(format!(
            "error: `--dt {}`: the step size must be positive",
            number(args.dt)
        )
        .into());
    }
    if args.newton_max_iter == 0 {
        return Err(
            "error: `--newton-max-iter 0`: Newton's method needs at least one iteration per step"
                .to_owned()
                .into(),
        );
    }
    // NaN compares false: a NaN tolerance would accept every Newton iterate.
    for (option, value, what) in [
        ("--newton-tol", args.newton_tol, "the Newton tolerance"),
        (
            "--verify-tol",
            args.verify_tol,
            "the tolerance of the checks",
        ),
    ] {
        if !(value > 0.0 && value.is_finite()) {
            return Err(format!(
                "error: `{option} {}`: {what} must be a positive finite number",
                number(value)
            )
            .into());
        }
    }
    if let Some(tau) = args.filter_tau
        && !(tau > 0.0 && tau.is_finite())
    {
        return Err(format!(
            "error: `--filter-tau {}`: the filter's time constant must be a positive finite number",
            number(tau)
        )
        .into());
    }
    let mut specs = reference::parse_specs(&model, &args.trajectories)?;
    // Nothing is computed toward an output that would overwrite an input or another output.
    let samples: Vec<std::path::PathBuf> =
        specs.iter().filter_map(reference::sample_file).collect();
    let mut inputs = vec![("model file", args.file.as_path())];
    inputs.extend(samples.iter().map(|p| ("samples file", p.as_path())));
    let mut outputs = Vec::new();
    if let Some(p) = &args.out {
        outputs.push(("--out", p.as_path()));
    }
    if let Some(p) = &args.plot {
        outputs.push(("--plot", p.as_path()));
    }
    crate::output::check_paths(&inputs, &outputs)?;
    for s in &mut specs {
        s.filter_tau = args.filter_tau;
    }
    if args.filter_tau.is_some() && !specs.iter().any(|s| s.text.starts_with('@')) {
        eprintln!(
            "warning: `--filter-tau` applies to sampled references (`--traj z=@file.csv`), and there is none"
        );
    }
    // Compiled once here for their errors, their smoothsteps and samples (which bound the
    // run), and again below with the derivatives the formulation reads.
    let probes = specs
        .iter()
        .map(|s| reference::compile(s, 0))
        .collect::<Result<Vec<Reference>, String>>()?;
    let smoothsteps: Vec<_> = probes.iter().flat_map(Reference::smoothsteps).collect();
    let spans: Vec<(f64, f64)> = probes.iter().filter_map(Reference::samples_span).collect();
    // DESIGN.md: the earliest t0 of the smoothsteps or first sample, or 0; the end at the
    // latest tf or last sample.
    let t0 = smoothsteps
        .iter()
        .map(|t| t.t0)
        .chain(spans.iter().map(|s| s.0))
        .reduce(f64::min)
        .unwrap_or(0.0);
    let latest = smoothsteps
        .iter()
        .map(|t| t.tf)
        .chain(spans.iter().map(|s| s.1))
        .reduce(f64::max);
    let t_end = match (args.t_end, latest) {
        (Some(t), _) => t,
        (None, Some(tf)) => tf,
        (None, None) => {
            return Err("error: the references contain no smoothstep and no samples, so nothing ends the run: give `--t-end T`".to_owned().into());
        }
    };
    if !t_end.is_finite() {
        return Err(format!(
            "error: `--t-end {}`: the end time must be finite",
            number(t_end)
        )
        .into());
    }
    if t_end <= t0 {
        return Err(format!(
            "error: `--t-end {}` is not after the start time {}",
            number(t_end),
            number(t0)
        )
        .into());
    }
    for (spec, p) in specs.iter().zip(&probes) {
        if let Some((_, last)) = p.samples_span()
            && t_end > last
        {
            return Err(format!(
                "error: `--traj {}`: the samples end at t = {}, before the run's end at t = {}: give `--t-end` no later than the last sample",
                spec.spec,
                time(last),
                time(t_end)
            )
            .into());
        }
    }
    let ratio = (t_end - t0) / args.dt;
    if ratio > MAX_STEPS as f64 {
        return Err(format!(
            "error: `--dt {}` from t = {} to {} is {ratio:.3e} steps, above the limit of {MAX_STEPS} (every row is kept for the checks): take a larger step or a shorter run",
            number(args.dt),
            time(t0),
            time(t_end)
        )
        .into());
    }
    let (steps, on_grid) = grid_steps(t0, t_end, args.dt);
    if steps == 0 {
        return Err(format!(
            "error: `--dt {}` is longer than the run from t = {} to {}: not one step fits",
            number(args.dt),
            number(t0),
            number(t_end)
        )
        .into());
    }
    if !on_grid {
        eprintln!(
            "warning: dt = {} does not divide the run from t = {} to {}: it ends at t = {}, the last step before {}",
            number(args.dt),
            number(t0),
            number(t_end),
            time(t0 + steps as f64 * args.dt),
            number(t_end)
        );
    }
    // One analysis at these parameters: the zero dynamics (refuse unstable ones before
    // integrating) and the relative degree.
    let analysis = servo_model::analyze(&model);
    // Stable inversion where it applies; where it is not needed, the causal solve below.
    if args.stable_inversion && args.allow_unstable_zero_dynamics {
        eprintln!(
            "warning: --allow-unstable-zero-dynamics has no effect with --stable-inversion: unstable zero dynamics are inverted as a bounded, non-causal input there, never integrated forward"
        );
    }
    let stable_zeros = if args.stable_inversion {
        crate::stable::applies(&analysis)?
    } else {
        None
    };
    let relative_degree = match analysis {
        Ok(a) => {
            if stable_zeros.is_none() {
                check_zero_dynamics(&a, args.allow_unstable_zero_dynamics)?;
            }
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
    // A sampled reference's filter gives z_d … z_d^(r), r the output's relative degree.
    if let Some(r) = &relative_degree {
        for (s, ri) in specs.iter_mut().zip(r) {
            s.filter_order = Some(*ri);
        }
    }
    // The input is continuous only if s ≥ r (DESIGN.md, "Trajectories").
    if let Some(r) = &relative_degree {
        for ((o, tr), ri) in model.outputs().iter().zip(&probes).zip(r) {
            match (tr.smoothness(), tr) {
                (Some(s), Reference::Smoothstep(_)) if s < *ri => eprintln!(
                    "warning: the trajectory of `{}` has s = {s} below the relative degree {ri}: the computed input will not be continuous",
                    o.name
                ),
                (Some(s), Reference::Expression(_)) if s < *ri => eprintln!(
                    "warning: the trajectory of `{}` has continuous derivatives only up to order {s} (its smoothsteps' s, 0 at a kink of `abs`), below the relative degree {ri}: the computed input will not be continuous",
                    o.name
                ),
                _ => {}
            }
        }
    }
    if let Some(zeros) = &stable_zeros {
        return crate::stable::solve(args, &model, &specs, zeros, t0, t_end);
    }
    let compiled = servo_model::compile(&model, kind).map_err(|e| format!("error: {e}"))?;
    let dae = servo_model::backend::tape::build(&compiled);
    let table = Table::new(&compiled);
    let options = NewtonOptions {
        max_iterations: args.newton_max_iter,
        tolerance: args.newton_tol,
    };
    // `Schedule::until` rounds the step count to the nearest integer, which can end the run
    // past t_end; the run ends at t_end or at the last step before it.
    let schedule = Schedule {
        steps,
        ..Schedule::until(method, t0, t_end, args.dt).with_options(options)
    };
    let orders = &compiled.reference_orders;
    let trajectories = specs
        .iter()
        .zip(orders)
        .map(|(s, d)| reference::compile(s, *d))
        .collect::<Result<Vec<Reference>, String>>()?;
    check_finite(&specs, &trajectories, orders, &schedule)?;
    // The static start is looked for first at the rest state the analysis would take with
    // the outputs at z_d(t0) (a pendulum hanging, not balanced upright, as `servo analyze`
    // linearizes); where it finds none, from the runtime's generic guesses.
    let z0: Vec<f64> = trajectories
        .iter()
        .map(|tr| {
            let mut d = [0.0];
            tr.derivatives(t0, &mut d);
            d[0]
        })
        .collect();
    let rest = servo_model::rest_state(&model, &z0).ok();
    let guess = rest.as_deref().map(|eq| rest_guess(eq, &compiled.unknowns));
    let start = moving_start(
        &model,
        kind,
        &dae,
        &specs,
        relative_degree.as_deref(),
        &schedule,
        rest.as_deref(),
    )?;
    let n = dae.dimension();
    let mut k = vec![0.0; dae.known_len()];
    let mut newton_matrix = vec![0.0; n * n];
    let mut csv = RowWriter::open(args, table.header(args.condition))?;
    let mut rows = 0usize;
    // The largest Newton residual max |F_i| and where; the most iterations of a step.
    let (mut newton_worst, mut newton_at, mut most_iterations) = (0.0f64, t0, 0);
    let mut monitor = ConstraintMonitor::new(&compiled);
    let mut z_d = vec![0.0; trajectories.len()];
    let z_d_at = z_d_positions(orders);
    // Every input's samples, for the rounding-noise check (the CSV's rows are not kept
    // where no check reads them).
    let mut inputs: Vec<(String, usize, Vec<f64>)> = model
        .names(model.inputs())
        .into_iter()
        .filter_map(|name| {
            let at = compiled.variables.iter().position(|(v, _)| *v == name)?;
            Some((name, at, Vec::new()))
        })
        .collect();
    // The extended form picks its dummy derivatives anew where the pick degrades (the
    // runtime's dummy pivoting); each switch is said on stderr, the CSV is unchanged.
    let mut pick: Vec<usize> = compiled
        .dummy_derivatives
        .as_ref()
        .map(|d| d.initial.iter().map(|&u| usize::from(u)).collect())
        .unwrap_or_default();
    let mut switches_said = 0usize;
    let known = |t: f64, out: &mut [f64]| reference_signals(&trajectories, orders, t, out);
    let visit = |integrator: &Integrator<'_, TapeDae>, stats: Option<&StepStats>| {
        // Rows at t0 + i·dt exactly (the integrator's clock sums the steps).
        let t = schedule.time(integrator.steps());
        reference_signals(&trajectories, orders, t, &mut k);
        let (iterations, residual, kappa) = match stats {
            None => (0, 0.0, args.condition.then_some(f64::NAN)),
            Some(stats) => {
                if stats.residual_norm > newton_worst || stats.residual_norm.is_nan() {
                    (newton_worst, newton_at) = (stats.residual_norm, t);
                }
                most_iterations = most_iterations.max(stats.iterations);
                let now = integrator.dummy_pick();
                if stats.dummy_switch && !pick.is_empty() && now != pick.as_slice() {
                    switches_said += 1;
                    if switches_said <= MAX_SWITCH_NOTES {
                        eprintln!(
                            "note: t = {}: dummy derivatives switched: {}",
                            time(t),
                            switched(&compiled.unknowns, &pick, now)
                        );
                    } else if switches_said == MAX_SWITCH_NOTES + 1 {
                        eprintln!(
                            "note: further switches of the dummy derivatives are counted in the summary"
                        );
                    }
                }
                pick.clear();
                pick.extend_from_slice(now);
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
        let variables = compiled.eval_variables(t, integrator.state(), &k);
        for (zi, &at) in z_d.iter_mut().zip(&z_d_at) {
            *zi = k[at];
        }
        monitor.record(t, &variables, &z_d);
        for (_, at, samples) in &mut inputs {
            samples.push(variables[*at]);
        }
        table.row(csv.line(), t, &variables, iterations, residual, kappa);
        csv.push();
        rows += 1;
    };
    let solved = match &start {
        Some(w0) => servo_runtime::integrate_from_state(dae, &schedule, w0, known, visit),
        None => servo_runtime::integrate_from(dae, &schedule, guess.as_deref(), known, visit),
    };
    if let Err(e) = solved {
        let table = csv.finish()?;
        // The plot shows the rows kept, so no plot of an earlier run stays beside them.
        if let Some(path) = &args.plot {
            plot_solution(path, &model, &table, &trajectories)?;
        }
        return Err(failed_step(&e, &schedule, rows).into());
    }
    let table = csv.finish()?;
    let constraints = monitor.report(args.verify_tol);
    let mut failures = check_written(args, &model, &table, &constraints, &trajectories)?;
    // Newton accepts an iterate by its weighted update and backward error, which a step of
    // a very high-index form can meet with unknowns of 1e24 and a residual of 1e9: no
    // residual that many orders above the tolerance is a solution.
    // (Linear implicit Euler makes one update by definition: its residual is the
    // linearization's, not a Newton solve's.)
    let newton_limit = NEWTON_RESIDUAL_FACTOR * args.newton_tol;
    if method != Method::LinearImplicitEuler
        && (newton_worst > newton_limit || newton_worst.is_nan())
    {
        failures.push(format!(
            "the Newton residual reached {newton_worst:.3e} at t = {}, more than {NEWTON_RESIDUAL_FACTOR:e} times the Newton tolerance {:e}: the steps met the tolerance only relative to unknowns that large, so the solution is not to be trusted (a form of lower index, e.g. `--formulation extended`, or a larger step may solve it)",
            time(newton_at),
            args.newton_tol
        ));
    }
    for warning in noisy_inputs(&inputs, &compiled, args.dt) {
        eprintln!("warning: {warning}");
    }
    crate::api::record(|c| {
        c.newton_residual = Some(newton_worst);
        c.constraint_residual = Some(constraints.largest.as_ref().map_or(0.0, |l| l.0));
    });
    let largest_newton = if newton_worst == 0.0 {
        format!("{newton_worst:.3e}")
    } else {
        format!("{newton_worst:.3e} (at t = {})", time(newton_at))
    };
    eprintln!(
        "{} / {}: {steps} steps of {} with dt = {}; largest constraint residual {}; largest Newton residual {largest_newton}; at most {most_iterations} Newton iterations per step{}",
        model.name(),
        kind.as_str(),
        args.method,
        number(args.dt),
        largest_constraint(&constraints),
        match (&compiled.dummy_derivatives, switches_said) {
            (None, _) => String::new(),
            (Some(_), 1) => "; the dummy derivatives switched once".to_string(),
            (Some(_), k) => format!("; the dummy derivatives switched {k} times"),
        }
    );
    conclude(args, &failures, rows)
}

/// The share of an input's range above which its step-to-step scatter is reported.
const NOISE_SHARE: f64 = 1e-3;

/// Inputs whose computed values are dominated by rounding noise (seed Sect. 4.1, Fig. 6: a
/// form of high index amplifies the rounding errors of its states by about 1/Δt^(k−1) in an
/// unknown of index k, and a low-pass plant hides that from the forward check): per input,
/// a warning where its scatter is above [`NOISE_SHARE`] of its range.
///
/// The scatter is read from the differences of the input's samples: for a smooth signal the
/// k-th difference is about Δt^k u^(k), smaller with every order, while for noise of size σ
/// it grows, the 4th over the 3rd by √(70/20) ≈ 1.87 (their variances are C(2k, k) σ²). So
/// where the 90th percentiles of |Δ⁴u| and |Δ³u| compare as noise does (ratio above 1.5),
/// σ ≈ p90|Δ³u| / (1.645 √20).
fn noisy_inputs(inputs: &[(String, usize, Vec<f64>)], compiled: &Compiled, dt: f64) -> Vec<String> {
    let mut out = Vec::new();
    for (name, _, u) in inputs {
        let Some(sigma) = scatter(u) else {
            continue;
        };
        let (lo, hi) = u
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        let range = (hi - lo).max(f64::MIN_POSITIVE);
        if sigma <= NOISE_SHARE * range {
            continue;
        }
        let index = compiled
            .unknowns
            .iter()
            .position(|u| u == name)
            .and_then(|i| compiled.unknown_indices.get(i))
            .copied()
            .unwrap_or(0);
        let amplification = if index > 1 {
            format!(
                " (in this form `{name}` has index {index}: rounding errors of the states reappear in it amplified by about 1/dt^{} = {:.0e})",
                index - 1,
                dt.powi(-(i32::from(index) - 1))
            )
        } else {
            String::new()
        };
        out.push(format!(
            "the input `{name}` is dominated by rounding noise: its step-to-step scatter is about {sigma:.2e}, {:.1}% of its range{amplification}; the forward check does not see such noise where the plant filters it. A form of lower index (`--formulation extended`, `projected` or `substituted`) or a larger step gives a smooth input",
            100.0 * sigma / range
        ));
    }
    out
}

/// The noise σ of a sampled signal where its 3rd and 4th differences show noise (see
/// [`noisy_inputs`]); `None` where they do not, or there are too few samples.
fn scatter(u: &[f64]) -> Option<f64> {
    if u.len() < 40 || u.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let differences = |order: usize| -> Vec<f64> {
        let mut d = u.to_vec();
        for _ in 0..order {
            d = d.windows(2).map(|w| w[1] - w[0]).collect();
        }
        d.iter_mut().for_each(|x| *x = x.abs());
        d
    };
    let p90 = |mut d: Vec<f64>| -> f64 {
        d.sort_by(f64::total_cmp);
        d[(d.len() * 9) / 10]
    };
    let (d3, d4) = (p90(differences(3)), p90(differences(4)));
    (d3 > 0.0 && d4 > 1.5 * d3).then(|| d3 / (1.645 * 20f64.sqrt()))
}

/// The checks of a written solution: the constraint check's failure, then (on the numbers
/// printed, see [`RowWriter`]) the plot and the forward simulation's tracking check.
pub(crate) fn check_written(
    args: &Args,
    model: &Model,
    table: &crate::simulate::Csv,
    constraints: &ConstraintReport,
    trajectories: &[Reference],
) -> Result<Vec<String>, String> {
    let mut failures: Vec<String> = constraints.failure.iter().cloned().collect();
    if let Some(path) = &args.plot {
        plot_solution(path, model, table, trajectories)?;
    }
    if !args.no_verify {
        let check = TrackingCheck::new(constraints.reference_scales.clone(), args.verify_tol);
        failures.extend(verify(model, table, trajectories, check)?);
    }
    Ok(failures)
}

/// The summary's largest constraint residual: value, which, where.
pub(crate) fn largest_constraint(constraints: &ConstraintReport) -> String {
    match &constraints.largest {
        Some((v, which, t)) => format!("{v:.3e} ({which}, at t = {})", time(*t)),
        None => format!("{:.3e}", 0.0),
    }
}

/// Success, or exit status 3 with every failed check (DESIGN.md).
pub(crate) fn conclude(args: &Args, failures: &[String], rows: usize) -> Result<(), Failure> {
    if failures.is_empty() {
        return Ok(());
    }
    let mut message: Vec<String> = failures
        .iter()
        .map(|f| format!("error: check failed: {f}"))
        .collect();
    message.push(format!(
        "error: the solve finished, but {} (exit status 3); all {rows} rows{} were written",
        if failures.len() == 1 {
            "a check failed".to_string()
        } else {
            format!("{} checks failed", failures.len())
        },
        if args.plot.is_some() {
            " and the plot"
        } else {
            ""
        }
    ));
    Err(Failure::Check(message.join("\n")))
}

/// Where each output's z_d sits in k (`reference_signals` packs z_d, ż_d, … per output, up
/// to `orders`).
pub(crate) fn z_d_positions(orders: &[usize]) -> Vec<usize> {
    orders
        .iter()
        .scan(0, |at, d| {
            let here = *at;
            *at += d + 1;
            Some(here)
        })
        .collect()
}

/// How far above the Newton tolerance an accepted step's residual max |F_i| may be before
/// the solve's check fails (the solves of `models/` stay below 1e-9 at the default 1e-10,
/// a garbage one of the 10-mass chain's index-21 form reached 2e9). docs/cli.md ("The
/// summary and the checks") documents it with the other checks.
const NEWTON_RESIDUAL_FACTOR: f64 = 1e6;

/// The most steps a solve takes (rows, and stable inversion's window): every row is kept
/// for the checks (about 100 bytes of CSV each), so the bound bounds the memory.
pub(crate) const MAX_STEPS: usize = 2_000_000;

/// How many switches of the dummy derivatives get a note of their own on stderr.
const MAX_SWITCH_NOTES: usize = 20;

/// The slots whose dummy derivative changed from `before` to `now` (indices into
/// `unknowns`): `der(a) → der(b), …`.
fn switched(unknowns: &[String], before: &[usize], now: &[usize]) -> String {
    let name = |u: usize| format!("der({})", unknowns.get(u).map_or("?", String::as_str));
    let changes: Vec<String> = before
        .iter()
        .zip(now)
        .filter(|(b, n)| b != n)
        .map(|(b, n)| format!("{} → {}", name(*b), name(*n)))
        .collect();
    changes.join(", ")
}

/// The number of steps of `dt` from `t0` that end at `t_end` or at the last step before it,
/// and whether they end at `t_end` (up to the rounding of the grid's times).
pub(crate) fn grid_steps(t0: f64, t_end: f64, dt: f64) -> (usize, bool) {
    let exact = (t_end - t0) / dt;
    let nearest = exact.round();
    // A quotient off an integer by rounding alone (0.3 / 0.1 = 2.9999999999999996).
    let on_grid = (exact - nearest).abs() <= 1e-9 * nearest.max(1.0);
    let steps = if on_grid { nearest } else { exact.floor() };
    if steps.is_finite() && steps >= 1.0 {
        (steps as usize, on_grid)
    } else {
        (0, on_grid)
    }
}

/// The message of a failed solve: the step, its time and why, and what was written
/// (`rows`: the rows before the failing step).
fn failed_step(e: &SolveError, schedule: &Schedule, rows: usize) -> String {
    // The runtime's text starts with `step N (t = T): `; the step and time are said here.
    let text = e.to_string();
    let reason = match text.split_once("): ") {
        Some((head, rest)) if head.starts_with("step ") => rest,
        _ => text.as_str(),
    };
    match e.step() {
        Some(0) => format!(
            "error: consistent initial values (static equilibrium at z_d(t0), t0 = {}) failed: {reason}; the CSV holds the header alone",
            time(schedule.t0)
        ),
        Some(i) => format!(
            "error: the solve failed at step {i} of {} (t = {}): {reason}; the {} before it ({}) {} written",
            schedule.steps,
            time(schedule.time(i)),
            if rows == 1 {
                "row".to_string()
            } else {
                format!("{rows} rows")
            },
            if rows == 1 {
                format!("t = {}", time(schedule.t0))
            } else {
                format!(
                    "t = {} to {}",
                    time(schedule.t0),
                    time(schedule.time(rows.saturating_sub(1)))
                )
            },
            if rows == 1 { "was" } else { "were" },
        ),
        None => format!("error: {reason}"),
    }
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
             Pass --stable-inversion for the bounded, non-causal inverse (it starts before t0 and settles after the motion), choose outputs whose zeros are in the left half-plane (`servo analyze` lists them), or pass --allow-unstable-zero-dynamics to integrate anyway. Nothing was written."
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

/// The CSV of a solve as it is computed: each row goes to the output at once (`--out`, or
/// stdout), so no run holds its text, and, where the checks or the plot read the solution
/// back, the row is kept as the numbers printed (parsed from its text, as `servo simulate`
/// would read it: the checks then cover the printed precision too).
pub(crate) struct RowWriter {
    stream: crate::output::Stream,
    /// The first write error; later rows are not written.
    error: Option<String>,
    header: Vec<String>,
    kept: Option<Vec<Vec<f64>>>,
    line: String,
}

impl RowWriter {
    /// Open the output and write `header` (one line).
    pub(crate) fn open(args: &Args, header: String) -> Result<RowWriter, String> {
        let mut stream = crate::output::Stream::open(args.out.as_deref())?;
        stream.write(&header)?;
        Ok(RowWriter {
            stream,
            error: None,
            header: header.trim_end().split(',').map(str::to_owned).collect(),
            kept: (args.plot.is_some() || !args.no_verify).then(Vec::new),
            line: String::new(),
        })
    }

    /// The buffer the next row is formatted into.
    pub(crate) fn line(&mut self) -> &mut String {
        &mut self.line
    }

    /// Write the row formatted into [`Self::line`] and keep its numbers.
    pub(crate) fn push(&mut self) {
        if self.error.is_none()
            && let Err(e) = self.stream.write(&self.line)
        {
            self.error = Some(e);
        }
        if let Some(kept) = &mut self.kept {
            kept.push(
                self.line
                    .trim_end()
                    .split(',')
                    .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
                    .collect(),
            );
        }
        self.line.clear();
    }

    /// Put the output in place; the rows kept, as a table.
    pub(crate) fn finish(self) -> Result<crate::simulate::Csv, String> {
        if let Some(e) = self.error {
            return Err(e);
        }
        self.stream.commit()?;
        Ok(crate::simulate::Csv {
            header: self.header,
            rows: self.kept.unwrap_or_default(),
        })
    }
}

/// The consistent start for a reference that is moving at t0 (DESIGN.md, "Trajectories"):
/// `None` when every derivative of every reference up to the relative degree is zero at t0
/// (the static equilibrium the integration finds is then consistent), else the state of
/// `dae` from the extended form's hidden constraints (`servo_runtime::start`), through the
/// extended form at the same parameters. Where the extended form does not apply, a warning
/// says that the static start does not fit the reference; where no consistent state meets
/// the reference's derivatives, an error says why.
fn moving_start(
    model: &Model,
    kind: FormulationKind,
    dae: &TapeDae,
    specs: &[reference::Spec],
    relative_degree: Option<&[usize]>,
    schedule: &Schedule,
    rest: Option<&[(String, f64)]>,
) -> Result<Option<Vec<f64>>, String> {
    // The reference derivatives a consistent state reads: up to r (the input's level), or
    // generously where r is unknown (the extended form reads what it needs).
    let orders: Vec<usize> = match relative_degree {
        Some(r) => r.to_vec(),
        None => vec![2 * model.coordinates().len() + model.states().len(); specs.len()],
    };
    let mut moving = None;
    for ((spec, o), &r) in specs.iter().zip(model.outputs()).zip(&orders) {
        let probe = reference::compile(spec, r)?;
        let mut d = vec![0.0; r + 1];
        probe.derivatives(schedule.t0, &mut d);
        // A NaN is not motion: `exp(-1/t^2)` has the derivative 0/0 at t = 0 as computed.
        if let Some(j) = d.iter().position(|v| !v.is_finite()) {
            return Err(not_finite(spec, j, schedule.t0));
        }
        if let Some(j) = (1..=r).find(|&j| d[j] != 0.0) {
            moving.get_or_insert((o.name.clone(), j, d[j]));
        }
    }
    let Some((output, j, value)) = moving else {
        return Ok(None);
    };
    let at = time(schedule.t0);
    let moving_at = format!(
        "the reference of `{output}` is moving at t = {at} (its derivative of order {j} is {value:e})"
    );
    let (mut extended, guess) = match servo_model::compile(model, FormulationKind::Extended) {
        Ok(c) => (
            servo_model::backend::tape::build(&c),
            rest.map(|eq| rest_guess(eq, &c.unknowns)),
        ),
        Err(e) => {
            eprintln!(
                "warning: {moving_at}, but its consistent start needs the extended form, which does not apply ({e}): the solve starts from the static equilibrium, and the first steps carry the mismatch (start the reference at rest, e.g. by a smoothstep factor)"
            );
            return Ok(None);
        }
    };
    let trajectories = specs
        .iter()
        .zip(extended.reference_orders())
        .map(|(s, d)| reference::compile(s, *d))
        .collect::<Result<Vec<Reference>, String>>()?;
    let mut k0 = vec![0.0; extended.known_len()];
    reference_signals(
        &trajectories,
        extended.reference_orders(),
        schedule.t0,
        &mut k0,
    );
    let start = servo_runtime::consistent_start(&mut extended, schedule, guess.as_deref(), &k0)
        .map_err(
        |e| {
            let why = match e {
                SolveError::Singular { .. } => "the servo-constraints' derivatives are not independent there, so the outputs cannot move as the reference does".to_owned(),
                SolveError::NoConvergence { residual_norm, iterations, .. } => format!(
                    "no state meets the servo-constraints and their derivatives (residual {residual_norm:.3e} after {iterations} iterations)"
                ),
                other => other.to_string(),
            };
            format!("error: {moving_at}, and no consistent start meets it: {why}")
        },
    )?;
    if kind == FormulationKind::Extended {
        return Ok(Some(start));
    }
    let mut w0 = vec![0.0; dae.dimension()];
    servo_runtime::transfer_state(&extended, &start, dae, &mut w0)
        .map_err(|e| format!("error: the consistent start of `{}`: {e}", model.name()))?;
    Ok(Some(w0))
}

/// The analysis' equilibrium (by name) as a first guess of a form's unknowns, zero for those
/// it does not hold (the velocities, a form's own unknowns): the static start's Newton
/// homotopy then stays on that branch of the geometry, so the solve starts where `servo
/// analyze` says the system rests.
fn rest_guess(rest: &[(String, f64)], unknowns: &[String]) -> Vec<f64> {
    unknowns
        .iter()
        .map(|u| {
            rest.iter()
                .find(|(name, _)| name == u)
                .map_or(0.0, |(_, v)| *v)
        })
        .collect()
}

/// Every reference and the derivatives the formulation reads are finite at every time of the
/// grid: a reference that is not (`1/t` from t = 0, `ln(t - 1)`) is refused before anything
/// is integrated or written.
pub(crate) fn check_finite(
    specs: &[reference::Spec],
    trajectories: &[Reference],
    orders: &[usize],
    schedule: &Schedule,
) -> Result<(), String> {
    for ((spec, tr), d) in specs.iter().zip(trajectories).zip(orders) {
        let mut out = vec![0.0; d + 1];
        for i in 0..=schedule.steps {
            let t = schedule.time(i);
            tr.derivatives(t, &mut out);
            if let Some(j) = out.iter().position(|v| !v.is_finite()) {
                return Err(not_finite(spec, j, t));
            }
        }
    }
    Ok(())
}

/// The error for a reference whose derivative of order `j` (0: its value) is not finite at
/// `t`.
fn not_finite(spec: &reference::Spec, j: usize, t: f64) -> String {
    let what = if j == 0 {
        "its value".to_owned()
    } else {
        format!("its derivative of order {j}")
    };
    format!(
        "error: `--traj {}`: {what} is not finite at t = {}",
        spec.spec,
        time(t)
    )
}

/// The CSV columns of DESIGN.md, read from a solution row through the compiled formulation.
pub(crate) struct Table<'a> {
    compiled: &'a Compiled,
}

impl<'a> Table<'a> {
    pub(crate) fn new(compiled: &'a Compiled) -> Table<'a> {
        Table { compiled }
    }

    /// The header line. The columns after the model's variables are the names the DSL
    /// reserves for them ([`servo_model::SOLVE_COLUMNS`]), so no model can repeat one.
    pub(crate) fn header(&self, condition: bool) -> String {
        let [iterations, residual, kappa] = servo_model::SOLVE_COLUMNS;
        let mut names = vec!["t"];
        names.extend(self.compiled.variables.iter().map(|(n, _)| n.as_str()));
        names.extend([iterations, residual]);
        if condition {
            names.push(kappa);
        }
        let mut s = names.join(",");
        s.push('\n');
        s
    }

    /// One row: `variables` from [`Compiled::eval_variables`].
    pub(crate) fn row(
        &self,
        out: &mut String,
        t: f64,
        variables: &[f64],
        iterations: usize,
        residual: f64,
        kappa: Option<f64>,
    ) {
        let _ = write!(out, "{}", number(t));
        for &v in variables {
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
pub(crate) fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Feed the computed input into the forward model and report how closely the outputs
/// follow z_d (seed Sect. 3.3: a DAE solver may return a wrong solution without notice);
/// the failed check's message, if the tracking error is above its tolerance somewhere or
/// the simulation stopped.
fn verify(
    model: &Model,
    table: &crate::simulate::Csv,
    trajectories: &[Reference],
    mut check: TrackingCheck,
) -> Result<Option<String>, String> {
    let (sim, error) = crate::forward::simulate_table(
        model,
        table,
        "the solution",
        4,
        crate::forward::Interpolation::Cubic,
    )?;
    let mut zd = [0.0];
    let outputs = model.output_names();
    let mut references = vec![Vec::new(); outputs.len()];
    for (tk, _, z) in &sim.rows {
        for (i, (zi, tr)) in z.iter().zip(trajectories).enumerate() {
            tr.derivatives(*tk, &mut zd);
            references[i].push(zd[0]);
            check.see(i, *tk, zi - zd[0]);
        }
    }
    let (worst, at, t) = check.largest();
    crate::api::record(|c| c.tracking_error = Some(worst));
    let tracks = format!(
        "tracks z_d within {worst:.3e} (max over the samples: {} at t = {}; its tolerance {:.3e})",
        outputs.get(at).map(String::as_str).unwrap_or("-"),
        time(t),
        check.tolerance_of(at)
    );
    Ok(match error {
        Some(e) if sim.rows.len() < 2 => {
            eprintln!("verification: {e}");
            Some(format!(
                "the forward simulation of the computed input could not start: {e}"
            ))
        }
        Some(e) => {
            eprintln!("verification: {e} (up to there the forward simulation {tracks})");
            // A simulation that ran off to infinity may have followed an unstable model.
            let unstable = check
                .first_failure()
                .and_then(|t| {
                    let at = format!(
                        "at t = {}, where it first missed z_d by more than its tolerance",
                        time(t)
                    );
                    instability(model, table, &sim, t, &at)
                })
                .unwrap_or_default();
            Some(format!(
                "the forward simulation of the computed input stopped: {e}; up to there it {tracks}{unstable}"
            ))
        }
        None => {
            eprintln!("verification: the forward simulation of the computed input {tracks}");
            check.failure(&outputs, &references).map(|failure| {
                let unstable = check
                    .first_failure()
                    .and_then(|t| instability(model, table, &sim, t, "there"))
                    .unwrap_or_default();
                failure + &unstable
            })
        }
    })
}

/// Growth by more than e^GROWTH over the run makes the tracking check a test of the model's
/// instability rather than of the inverse model (e^4.6 ≈ 100).
const GROWTH: f64 = 4.6;

/// "; linearized `at`, the model is unstable …" when the forward model linearized at the
/// simulated state at `t` has an eigenvalue whose growth over the run exceeds e^[`GROWTH`]:
/// open loop, the simulation then drifts off z_d from any small deviation (rounding, the
/// solver's error in the input), however accurate the inverse model is.
fn instability(
    model: &Model,
    table: &crate::simulate::Csv,
    sim: &crate::forward::Simulation,
    t: f64,
    at: &str,
) -> Option<String> {
    let rows = &sim.rows;
    let i = rows.iter().position(|(tk, _, _)| *tk == t)?;
    // ẇ by the difference to a neighbouring sample (the Jacobians of a nonlinear model
    // depend on it, and only to first order).
    let (a, b) = if i > 0 { (i - 1, i) } else { (0, 1) };
    let ((ta, wa, _), (tb, wb, _)) = (rows.get(a)?, rows.get(b)?);
    let h = tb - ta;
    let wdot: Vec<f64> = wb.iter().zip(wa).map(|(y, x)| (y - x) / h).collect();
    let row = table.rows.get(i)?;
    let u: Vec<f64> = model
        .names(model.inputs())
        .iter()
        .map(|name| table.column(name).map(|c| row[c]))
        .collect::<Option<_>>()?;
    let rate = crate::forward::fastest_growth(model, t, &rows[i].1, &wdot, &u, h)?;
    // The whole run's length, also where the simulation stopped before its end.
    let tcol = table.column("t")?;
    let span = table.rows.last()?[tcol] - table.rows.first()?[tcol];
    (rate * span > GROWTH).then(|| {
        format!(
            "; linearized {at}, the model is unstable (an eigenvalue with real part {rate:.3} 1/s): open loop, every deviation (rounding, the solver's error in the input) grows like e^({rate:.3} t), so over this run the check measures that growth more than the inverse model (a shorter run or a smaller --dt makes it smaller; --no-verify skips the check)"
        )
    })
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
    trajectories: &[Reference],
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

#[cfg(test)]
mod tests {
    use super::NEWTON_RESIDUAL_FACTOR;

    /// The Newton residual check is one of the checks docs/cli.md lists (exit status 3), with
    /// the factor the code uses.
    #[test]
    fn the_newton_residual_check_is_documented_with_the_checks() {
        let doc = include_str!("../../docs/cli.md");
        let start = doc
            .find("### The summary and the checks")
            .expect("the section");
        let section = &doc[start..];
        let section = &section[..section[4..].find("\n### ").map_or(section.len(), |e| e + 4)];
        assert!(
            section.contains("**The Newton residual check**"),
            "{section}"
        );
        let factor = format!("within {NEWTON_RESIDUAL_FACTOR:e} times the Newton tolerance");
        assert!(section.contains(&factor), "no `{factor}` in the checks");
    }
}
