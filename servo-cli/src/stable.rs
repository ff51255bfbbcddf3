//! `servo solve --stable-inversion [--preactuation T] [--postactuation T]` (DESIGN.md): the
//! bounded, non-causal inverse of a non-minimum-phase output by the boundary value problem
//! of `servo_runtime::inversion`, on the extended form over the window
//! [t0 − pre, t_end + post], written as the CSV of a solve starting at t0 − pre.

use servo_model::{FormulationKind, Model, report};
use servo_runtime::{Dae, NewtonOptions, Schedule, Window, reference_signals, stable_inversion};

use crate::Failure;
use crate::checks::{ConstraintMonitor, time};
use crate::reference::{self, Reference};
use crate::solve::{
    Args, RowWriter, Table, check_finite, check_written, conclude, largest_constraint, number,
};

/// The most numbers the window's Newton matrix may hold (800 MB).
const MAX_BAND: f64 = 1e8;

/// The neglected tail's size the default windows aim at, relative to the input's range.
pub const TAIL: f64 = 1e-6;

/// Whether stable inversion applies to these outputs, from the analysis at the solve's
/// parameters: `Ok(None)` when it is not needed (minimum phase, or no internal dynamics: the
/// causal solve is bounded), `Ok(Some(zeros))` when it applies, an error when no bounded
/// inverse exists (a zero on the imaginary axis) or the zeros are unknown.
pub fn applies(
    analysis: &Result<servo_model::Analysis, servo_model::AnalysisError>,
) -> Result<Option<Vec<[f64; 2]>>, String> {
    let a = match analysis {
        Ok(a) => a,
        Err(e) => {
            return Err(format!(
                "error: --stable-inversion needs the zero dynamics, but the analysis failed: {e}"
            ));
        }
    };
    let nmp = a.non_minimum_phase();
    if !nmp.marginal.is_empty() {
        return Err(format!(
            "error: --stable-inversion: zero{} {} of `{}` on the imaginary axis: no bounded inverse exists (the internal dynamics neither decays forward nor backward in time)",
            if nmp.marginal.len() == 1 { "" } else { "s" },
            report::format_zeros(&nmp.marginal),
            a.model.name()
        ));
    }
    if a.internal_dynamics_dim == 0 || nmp.unstable.is_empty() {
        let why = if a.internal_dynamics_dim == 0 {
            "the outputs leave no internal dynamics".to_owned()
        } else if a.minimum_phase == Some(true) {
            "the outputs are minimum phase (every zero in the open left half-plane)".to_owned()
        } else {
            "no zero has a positive real part".to_owned()
        };
        eprintln!(
            "note: --stable-inversion is not needed for `{}`: {why}, so the causal solve is bounded; solving causally",
            a.model.name()
        );
        return Ok(None);
    }
    Ok(Some(a.zero_dynamics_eigenvalues.clone()))
}

/// The window's length on one side: given, or the default that makes e^(−σ T) ≤ [`TAIL`] for
/// the slowest zero on that side (σ its distance from the imaginary axis); a given length
/// whose tail is above the checks' tolerance is refused, naming the zero.
fn side(
    given: Option<f64>,
    option: &str,
    zeros: &[[f64; 2]],
    kind: &str,
    tolerance: f64,
) -> Result<f64, String> {
    let slowest = zeros
        .iter()
        .copied()
        .min_by(|a, b| a[0].abs().total_cmp(&b[0].abs()));
    let default = slowest.map_or(0.0, |z| -TAIL.ln() / z[0].abs());
    let Some(t) = given else {
        return Ok(default);
    };
    if !(t >= 0.0 && t.is_finite()) {
        return Err(format!(
            "error: `{option} {}`: the window's length must be a finite number ≥ 0",
            number(t)
        ));
    }
    if let Some(z) = slowest {
        let tail = (-z[0].abs() * t).exp();
        if tail > tolerance {
            return Err(format!(
                "error: `{option} {shown}` is too short for the {kind} zero {}: the inverse {} e^(−{:.6}·{shown}) = {tail:.3e} of its motion away from rest there, above the checks' tolerance {tolerance:e} (a plant at rest cannot follow it); the default {default:.6} makes that {TAIL:e}",
                report::format_zeros(&[z]),
                if kind == "unstable" { "starts" } else { "ends" },
                z[0].abs(),
                shown = number(t)
            ));
        }
    }
    Ok(t)
}

/// Solve by stable inversion and write the result as `solve` does.
#[allow(clippy::too_many_arguments)]
pub fn solve(
    args: &Args,
    model: &Model,
    specs: &[reference::Spec],
    zeros: &[[f64; 2]],
    t0: f64,
    t_end: f64,
) -> Result<(), Failure> {
    if args.method != "implicit-euler" {
        return Err(format!(
            "error: --stable-inversion solves its boundary value problem by implicit Euler; `--method {}` is not available with it",
            args.method
        )
        .into());
    }
    if let Some(other) = args.formulation.as_deref().filter(|f| *f != "extended") {
        return Err(format!(
            "error: --stable-inversion solves the extended (index-1) form; `--formulation {other}` is not available with it"
        )
        .into());
    }
    if args.condition {
        return Err(
            "error: --condition reports the Newton matrix of each step, which --stable-inversion does not have (one Newton matrix spans the window)"
                .to_owned()
                .into(),
        );
    }
    let unstable: Vec<[f64; 2]> = zeros.iter().copied().filter(|z| z[0] > 0.0).collect();
    let stable: Vec<[f64; 2]> = zeros.iter().copied().filter(|z| z[0] < 0.0).collect();
    let pre = side(
        args.preactuation,
        "--preactuation",
        &unstable,
        "unstable",
        args.verify_tol,
    )?;
    let post = side(
        args.postactuation,
        "--postactuation",
        &stable,
        "stable",
        args.verify_tol,
    )?;
    let dt = args.dt;
    let before = (pre / dt - 1e-9).ceil().max(0.0);
    let after = (post / dt - 1e-9).ceil().max(0.0);
    let (motion, on_grid) = crate::solve::grid_steps(t0, t_end, dt);
    if !on_grid {
        eprintln!(
            "warning: dt = {} does not divide the run from t = {} to {}: the motion's part ends at t = {}",
            number(dt),
            number(t0),
            number(t_end),
            time(t0 + motion as f64 * dt)
        );
    }
    let total = before + motion as f64 + after;
    if !(total.is_finite() && total <= crate::solve::MAX_STEPS as f64) {
        return Err(format!(
            "error: the window of {total:.3e} steps (pre-actuation {}, post-actuation {}, dt = {}) is above the limit of {} steps: take a larger step or a shorter window",
            number(pre),
            number(post),
            number(dt),
            crate::solve::MAX_STEPS
        )
        .into());
    }
    let (before, after) = (before as usize, after as usize);
    let steps = before + motion + after;
    let t_start = t0 - before as f64 * dt;
    let grid = |i: usize| t0 + (i as f64 - before as f64) * dt;

    let compiled = servo_model::compile(model, FormulationKind::Extended)
        .map_err(|e| format!("error: --stable-inversion needs the extended form: {e}"))?;
    let mut dae = servo_model::backend::tape::build(&compiled);
    // The window's banded Newton matrix: (steps + 1) n rows of 6n + 1 numbers.
    let n = dae.dimension();
    let band = (steps as f64 + 1.0) * n as f64 * (6 * n + 1) as f64;
    if band > MAX_BAND {
        return Err(format!(
            "error: the window's Newton matrix would hold {band:.3e} numbers ({} steps, {n} unknowns), above the limit of {MAX_BAND:e}: take a larger step or a shorter window",
            steps + 1
        )
        .into());
    }
    let orders = compiled.reference_orders.clone();
    let trajectories = specs
        .iter()
        .zip(&orders)
        .map(|(s, d)| reference::compile(s, *d))
        .collect::<Result<Vec<Reference>, String>>()?;
    let schedule = Schedule {
        method: servo_runtime::Method::ImplicitEuler,
        options: NewtonOptions::default(),
        t0: t_start,
        dt,
        steps,
    };
    check_finite(specs, &trajectories, &orders, &schedule)?;
    // The boundary conditions are those of rest: a reference still moving at an end of the
    // window makes them approximate there.
    let mut k_end = vec![0.0; dae.known_len()];
    for (t, end) in [(t_start, "start"), (grid(steps), "end")] {
        reference_signals(&trajectories, &orders, t, &mut k_end);
        if !servo_runtime::is_at_rest(&orders, &k_end) {
            eprintln!(
                "warning: the reference is still moving at the window's {end} (t = {}): the boundary conditions there are those of rest, so the bounded inverse is approximate near it (let the reference rest outside its motion, e.g. by smoothsteps)",
                time(t)
            );
        }
    }
    let options = NewtonOptions {
        max_iterations: args.newton_max_iter,
        tolerance: args.newton_tol,
    };
    let window = Window { t_start, dt, steps };
    let solution = stable_inversion(
        &mut dae,
        &window,
        |t, k| reference_signals(&trajectories, &orders, t, k),
        options,
    )
    .map_err(|e| {
        format!(
            "error: the stable inversion of `{}` failed: {e}; nothing was written",
            model.name()
        )
    })?;

    let table = Table::new(&compiled);
    let mut csv = RowWriter::open(args, table.header(false))?;
    let mut monitor = ConstraintMonitor::new(&compiled);
    let mut k = vec![0.0; dae.known_len()];
    let z_d_at = crate::solve::z_d_positions(&orders);
    let mut z_d = vec![0.0; orders.len()];
    let (mut worst, mut worst_at) = (0.0f64, t_start);
    for i in 0..=steps {
        let t = grid(i);
        reference_signals(&trajectories, &orders, t, &mut k);
        let variables = compiled.eval_variables(t, solution.state(i), &k);
        for (zi, &at) in z_d.iter_mut().zip(&z_d_at) {
            *zi = k[at];
        }
        monitor.record(t, &variables, &z_d);
        let residual = solution.residual_norms[i];
        if residual > worst || residual.is_nan() {
            (worst, worst_at) = (residual, t);
        }
        let iterations = if i == 0 { 0 } else { solution.iterations };
        table.row(csv.line(), t, &variables, iterations, residual, None);
        csv.push();
    }
    let written = csv.finish()?;
    let constraints = monitor.report(args.verify_tol);
    let failures = check_written(args, model, &written, &constraints, &trajectories)?;
    crate::api::record(|c| {
        c.newton_residual = Some(worst);
        c.constraint_residual = Some(constraints.largest.as_ref().map_or(0.0, |l| l.0));
    });
    eprintln!(
        "{} / extended, stable inversion: window t = {} to {} (pre-actuation {}, post-actuation {}; {} stable and {} unstable part{} of the internal dynamics), {steps} steps of implicit-euler with dt = {dt}, solved together in {} Newton iterations; largest constraint residual {}; largest residual {worst:.3e} (at t = {})",
        model.name(),
        time(t_start),
        time(grid(steps)),
        time(before as f64 * dt),
        time(after as f64 * dt),
        solution.stable,
        solution.unstable,
        if solution.unstable == 1 { "" } else { "s" },
        solution.iterations,
        largest_constraint(&constraints),
        time(worst_at),
    );
    conclude(args, &failures, steps + 1)
}
