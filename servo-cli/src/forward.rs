//! Forward simulation of a model under sampled inputs (3-stage Radau IIA with substeps): the
//! verification of an inverse-model solution (inputs interpolated by cubics), and
//! `servo simulate` (inputs linear between the samples, as documented there).

use std::collections::HashMap;

use servo_model::{FormulationKind, Model};
use servo_runtime::linalg::{equilibrate_rows, reciprocal_power_of_two};
use servo_runtime::{Buffers, Dae, Integrator, Method, NewtonOptions, Sampled};

/// How the input samples are joined between the sample times.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Linear between neighbouring samples (a first-order hold), O(Δt²).
    Linear,
    /// The cubic through the four samples around the interval (the two ends of the interval
    /// and one more on each side, shifted inwards at the ends of the table), O(Δt⁴): the
    /// verification of a solve measures the solver's error, not the hold's.
    Cubic,
}

/// `values` (m per sample, at `times`) at `t` into `out` by the cubic of
/// [`Interpolation::Cubic`]; constant beyond the first and last samples.
fn cubic_at(times: &[f64], values: &[f64], m: usize, t: f64, out: &mut [f64]) {
    let n = times.len();
    let row = |i: usize| &values[i * m..(i + 1) * m];
    if t <= times[0] || n == 1 {
        out.copy_from_slice(row(0));
        return;
    }
    if t >= times[n - 1] {
        out.copy_from_slice(row(n - 1));
        return;
    }
    // The interval [t_i, t_{i+1}] holding t.
    let i = times.partition_point(|&x| x <= t) - 1;
    let nodes = n.min(4);
    let first = i.saturating_sub(1).min(n - nodes);
    out.fill(0.0);
    for a in first..first + nodes {
        let mut weight = 1.0;
        for b in first..first + nodes {
            if b != a {
                weight *= (t - times[b]) / (times[a] - times[b]);
            }
        }
        for (o, v) in out.iter_mut().zip(row(a)) {
            *o += weight * v;
        }
    }
}

/// The simulated trajectory at the sample times.
pub struct Simulation {
    /// Names of the forward unknowns (coordinates, velocities, multipliers, states).
    pub unknown_names: Vec<String>,
    /// Output names.
    pub output_names: Vec<String>,
    /// Per sample: time, unknowns, outputs.
    pub rows: Vec<(f64, Vec<f64>, Vec<f64>)>,
}

/// Simulate `model` from `initial` (values of the forward
/// unknowns, by name; missing ones start at 0) under `inputs` sampled at `times`
/// (`inputs[i]` holds every input at `times[i]`), with `substeps` Radau IIA steps per sample
/// interval, the samples joined by `interpolation`. Stops at the first failed step, returning
/// what was computed and the error.
pub fn simulate(
    model: &Model,
    times: &[f64],
    inputs: &[Vec<f64>],
    initial: &HashMap<String, f64>,
    substeps: usize,
    interpolation: Interpolation,
) -> (Simulation, Option<String>) {
    let compiled = match servo_model::compile(model, FormulationKind::Forward) {
        Ok(c) => c,
        Err(servo_model::PipelineError::Formulation { error, .. }) => {
            return (empty(), Some(format!("the forward model: {error}")));
        }
        Err(e) => return (empty(), Some(e.to_string())),
    };
    let dae = servo_model::backend::tape::build(&compiled);
    let unknown_names = compiled.unknowns.clone();
    let output_names = compiled.output_names.clone();
    let outputs_at = |t: f64, w: &[f64], u: &[f64]| compiled.eval_outputs(t, w, u);
    let m = model.inputs().len();
    let flat: Vec<f64> = inputs.iter().flatten().copied().collect();
    let Some(signal) = Sampled::new(times, &flat, m) else {
        return (
            empty(),
            Some("the input samples must have strictly increasing times".into()),
        );
    };
    let n = dae.dimension();
    let w0: Vec<f64> = unknown_names
        .iter()
        .map(|u| initial.get(u).copied().unwrap_or(0.0))
        .collect();
    let mut sim = Simulation {
        unknown_names,
        output_names,
        rows: Vec::new(),
    };
    let z0 = outputs_at(times[0], &w0, &inputs[0]);
    sim.rows.push((times[0], w0.clone(), z0));
    let mut real = vec![0.0; Buffers::real_len(n, dae.known_len())];
    let mut pivots = vec![0; Buffers::pivots_len(n)];
    let options = NewtonOptions {
        max_iterations: 20,
        tolerance: 1e-12,
    };
    let mut it = match Integrator::new(
        dae,
        Method::RadauIIA(3),
        options,
        times[0],
        &w0,
        Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
    ) {
        Ok(i) => i,
        Err(e) => return (sim, Some(e.to_string())),
    };
    for i in 1..times.len() {
        let h = (times[i] - times[i - 1]) / substeps as f64;
        for _ in 0..substeps {
            let stepped = match interpolation {
                Interpolation::Linear => it.step_with(h, |t, out| signal.at(t, out)),
                Interpolation::Cubic => it.step_with(h, |t, out| cubic_at(times, &flat, m, t, out)),
            };
            if let Err(e) = stepped {
                return (sim, Some(format!("forward simulation, sample {i}: {e}")));
            }
        }
        let w = it.state().to_vec();
        let z = outputs_at(times[i], &w, &inputs[i]);
        sim.rows.push((times[i], w, z));
    }
    (sim, None)
}

/// Eigenvalues ρ of an implicit-Euler step below this magnitude are taken for the
/// constraints' infinite eigenvalues (ρ = 0 exactly; rounding moves the defective ones of an
/// index-3 form to about (ε κ)^(1/3)): a finite eigenvalue s has |ρ| = 1/|1 − h s| above it
/// while |s| is below about 1/(h · 10⁻²).
const INFINITE_EIGENVALUE: f64 = 1e-2;

/// The fastest growth of small deviations from the forward model's motion at `(t, w, ẇ)`
/// under the inputs `u`: the largest real part of the eigenvalues s of its linearization,
/// `(∂F/∂w + s ∂F/∂ẇ) x = 0`. They are found as the eigenvalues ρ = 1/(1 − h s) of one
/// implicit-Euler step of size `h`, Φ = (∂F/∂w + ∂F/∂ẇ/h)⁻¹ ∂F/∂ẇ/h, which maps the
/// constraints' infinite eigenvalues to 0 (dropped, see [`INFINITE_EIGENVALUE`]) and every
/// finite one back by s = (1 − 1/ρ)/h. None when the step's matrix is singular, the
/// eigenvalues do not converge, or the model has no finite eigenvalue.
pub fn fastest_growth(
    model: &Model,
    t: f64,
    w: &[f64],
    wdot: &[f64],
    u: &[f64],
    h: f64,
) -> Option<f64> {
    use nalgebra::DMatrix;
    let compiled = servo_model::compile(model, FormulationKind::Forward).ok()?;
    let mut dae = servo_model::backend::tape::build(&compiled);
    let n = dae.dimension();
    if w.len() != n || wdot.len() != n || u.len() != dae.known_len() || h.is_nan() || h <= 0.0 {
        return None;
    }
    let (mut dw, mut dwdot) = (vec![0.0; n * n], vec![0.0; n * n]);
    dae.jacobians(t, w, wdot, u, &mut dw, &mut dwdot);
    let mut step: Vec<f64> = dw.iter().zip(&dwdot).map(|(a, b)| a + b / h).collect();
    if step.iter().chain(&dwdot).any(|x| !x.is_finite()) {
        return None;
    }
    // Rows, then columns, scaled by powers of two to entries of one size: the step matrix of
    // an index-3 form is as ill-conditioned as 1/h³ without it, and the rounding of its solve
    // would move the infinite eigenvalues' ρ ≈ 0 towards the finite ones. (R A C)⁻¹ (R B C)
    // is C⁻¹ Φ C, with Φ's eigenvalues.
    let mut row_scale = vec![1.0; n];
    equilibrate_rows(&mut step, n, &mut row_scale);
    let mut step = DMatrix::from_row_slice(n, n, &step);
    let mut rhs = DMatrix::from_fn(n, n, |r, c| dwdot[r * n + c] / h * row_scale[r]);
    if rhs.iter().any(|x| !x.is_finite()) {
        return None;
    }
    for c in 0..n {
        let largest = step.column(c).iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let scale = reciprocal_power_of_two(largest);
        step.column_mut(c).scale_mut(scale);
        rhs.column_mut(c).scale_mut(scale);
    }
    let phi = step.lu().solve(&rhs)?;
    let schur = nalgebra::linalg::Schur::try_new(phi, f64::EPSILON, 100 * n + 1000)?;
    schur
        .complex_eigenvalues()
        .iter()
        .filter(|rho| rho.norm() > INFINITE_EIGENVALUE)
        .map(|rho| ((1.0 - 1.0 / rho) / h).re)
        .reduce(f64::max)
}

/// [`simulate`] under the inputs of a CSV table (a `t` column and one column per input), from
/// its first row's state; `shown` names the table in errors.
pub fn simulate_table(
    model: &Model,
    csv: &crate::simulate::Csv,
    shown: &str,
    substeps: usize,
    interpolation: Interpolation,
) -> Result<(Simulation, Option<String>), String> {
    let tcol = csv
        .column("t")
        .ok_or_else(|| format!("error: {shown} has no `t` column"))?;
    let mut icols = Vec::new();
    for u in model.names(model.inputs()) {
        icols.push(
            csv.column(&u)
                .ok_or_else(|| format!("error: {shown} has no column for the input `{u}`"))?,
        );
    }
    if csv.rows.len() < 2 {
        return Err(format!("error: {shown} needs at least two rows"));
    }
    let times: Vec<f64> = csv.rows.iter().map(|r| r[tcol]).collect();
    // Checked before anything is simulated, so a bad table writes nothing.
    for (i, r) in csv.rows.iter().enumerate() {
        let line = i + 2;
        if !r[tcol].is_finite() {
            return Err(format!(
                "error: {shown}:{line}: t = {} is not finite",
                r[tcol]
            ));
        }
        if i > 0 && r[tcol] <= times[i - 1] {
            return Err(format!(
                "error: {shown}:{line}: t = {} does not increase (the row before has t = {})",
                crate::solve::number(r[tcol]),
                crate::solve::number(times[i - 1])
            ));
        }
        for (c, u) in icols.iter().zip(model.names(model.inputs())) {
            if !r[*c].is_finite() {
                return Err(format!(
                    "error: {shown}:{line}: input `{u}` = {} is not finite",
                    r[*c]
                ));
            }
        }
    }
    // The first row starts the forward model: a state that is not a number would start it
    // nowhere, and its first step would fail after a row of NaN was written.
    let mut states = model.names(model.coordinates());
    states.extend(model.names(model.velocities()));
    states.extend(model.names(model.multipliers()));
    states.extend(model.names(model.states()));
    for name in &states {
        if let Some(c) = csv.column(name)
            && !csv.rows[0][c].is_finite()
        {
            return Err(format!(
                "error: {shown}:2: the initial value `{name}` = {} is not finite (the first row is the forward model's initial state)",
                csv.rows[0][c]
            ));
        }
    }
    let inputs: Vec<Vec<f64>> = csv
        .rows
        .iter()
        .map(|r| icols.iter().map(|c| r[*c]).collect())
        .collect();
    let initial: HashMap<String, f64> = csv
        .header
        .iter()
        .cloned()
        .zip(csv.rows[0].iter().copied())
        .collect();
    Ok(simulate(
        model,
        &times,
        &inputs,
        &initial,
        substeps,
        interpolation,
    ))
}

fn empty() -> Simulation {
    Simulation {
        unknown_names: Vec::new(),
        output_names: Vec::new(),
        rows: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::{cubic_at, fastest_growth};

    /// The crane hanging at rest (models/crane.servo, its static equilibrium as the analysis
    /// finds it) does not grow: its finite eigenvalues are the pendulum's ±i√(g/l) and the
    /// free trolley's and winch's zeros. Whatever the step h of the eigenvalue computation,
    /// the rope constraint's infinite eigenvalues (index 3) must not show up as growth.
    #[test]
    fn the_hanging_crane_does_not_grow_at_any_step() {
        let src = include_str!("../../models/crane.servo");
        let model = servo_model::compile_source(src, &Default::default())
            .unwrap()
            .remove(0);
        let analysis = servo_model::analyze(&model).unwrap();
        let at: std::collections::HashMap<String, f64> =
            servo_model::report::equilibrium(&analysis)
                .into_iter()
                .collect();
        let compiled = servo_model::compile(&model, servo_model::FormulationKind::Forward).unwrap();
        let w: Vec<f64> = compiled
            .unknowns
            .iter()
            .map(|name| at.get(name).copied().unwrap_or(0.0))
            .collect();
        let u: Vec<f64> = model
            .names(model.inputs())
            .iter()
            .map(|name| at[name])
            .collect();
        assert!(w.iter().any(|x| *x != 0.0), "{at:?}");
        let wdot = vec![0.0; w.len()];
        for h in [1e-1, 1e-2, 1e-3, 1e-4, 1e-5] {
            let sigma = fastest_growth(&model, 0.0, &w, &wdot, &u, h).unwrap();
            assert!(sigma.abs() < 1e-3, "h = {h}: σ = {sigma}");
        }
    }

    /// A cubic is reproduced exactly on a non-uniform grid, inside and in the end intervals;
    /// outside the samples the end values hold.
    #[test]
    fn the_cubic_reproduces_cubics() {
        let p = |t: f64| 1.0 - 2.0 * t + 0.5 * t * t * t;
        let times = [0.0, 0.3, 0.5, 1.1, 1.2, 2.0];
        let values: Vec<f64> = times.iter().flat_map(|&t| [p(t), -p(t)]).collect();
        for t in [0.01, 0.2, 0.45, 0.8, 1.15, 1.9, 1.99] {
            let mut out = [0.0; 2];
            cubic_at(&times, &values, 2, t, &mut out);
            assert!(
                (out[0] - p(t)).abs() < 1e-13 && (out[1] + p(t)).abs() < 1e-13,
                "{t}"
            );
        }
        let mut out = [0.0; 2];
        cubic_at(&times, &values, 2, 3.0, &mut out);
        assert_eq!(out, [p(2.0), -p(2.0)]);
        // Two samples: the line through them.
        cubic_at(&[0.0, 1.0], &[1.0, 3.0], 1, 0.25, &mut out[..1]);
        assert!((out[0] - 1.5).abs() < 1e-15);
    }
}
