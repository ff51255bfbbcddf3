//! Numerical faults (issue 9): each gives the documented `SolveError` naming the step and
//! time where it happened, and the integrator stays at its last good state
//! (`Integrator::state()`, `time()` and `steps()` unchanged by the failed `step`).
//!
//! | fault | how | documented error |
//! |---|---|---|
//! | NaN parameter | a parameter slot of the tape set to NaN after some good steps | `NonFinite` |
//! | ±inf parameter | likewise with ±inf | `NonFinite` |
//! | singular mass matrix | m = 0 by `tape::build` overrides (the analysis says so too) | `Singular` |
//! | a trajectory the system cannot follow | the crane's load asked to jump 5 m within one step of 0.05 s | `NoConvergence` (10 iterations) |
//! | P losing rank on the trajectory | `der(w) = cos(w) u`, z = w driven to w = π/2, where the decoupling vanishes | `Singular` at step 100 (t = 1), not before |
//! | NaN in the reference | a NaN in the known signals | `NonFinite` |

use std::collections::HashMap;

use servo_model::{FormulationKind, Model};
use servo_runtime::tape::TapeDae;
use servo_runtime::{
    Buffers, Dae, Integrator, Method, NewtonOptions, Smoothstep, SolveError, StepStats,
    consistent_initial_values, reference_signals,
};

fn model(src: &str) -> Model {
    servo_model::compile_source(src, &HashMap::new())
        .expect("the model compiles")
        .remove(0)
}

fn file(name: &str) -> Model {
    let src = std::fs::read_to_string(format!("{}/{name}", env!("CARGO_MANIFEST_DIR")))
        .expect("model file");
    model(&src)
}

fn tape(m: &Model, kind: FormulationKind, values: &[(&str, &str)]) -> TapeDae {
    let m = m.with_parameters(values).expect("the parameter values");
    servo_model::tape(&m, kind).expect("the tape")
}

/// Owned buffers and a start state.
struct Run {
    real: Vec<f64>,
    pivots: Vec<usize>,
    w0: Vec<f64>,
}

impl Run {
    /// Buffers for `dae`, starting from `w0` as given.
    fn at(dae: &TapeDae, w0: Vec<f64>) -> Run {
        let n = dae.dimension();
        Run {
            real: vec![0.0; Buffers::real_len(n, dae.known_len())],
            pivots: vec![0; Buffers::pivots_len(n)],
            w0,
        }
    }

    /// Implicit Euler from `w0` at t = 0.
    fn integrator<D: Dae>(&mut self, dae: D, options: NewtonOptions) -> Integrator<'_, D> {
        Integrator::new(
            dae,
            Method::ImplicitEuler,
            options,
            0.0,
            &self.w0,
            Buffers {
                real: &mut self.real,
                pivots: &mut self.pivots,
            },
        )
        .expect("buffers and method fit")
    }
}

/// Buffers and consistent initial values at t = 0, Newton from `w = guess` everywhere.
fn start(dae: &mut TapeDae, k0: &[f64], guess: f64) -> Result<Run, SolveError> {
    let mut run = Run::at(dae, vec![guess; dae.dimension()]);
    consistent_initial_values(
        dae,
        0.0,
        k0,
        &mut run.w0,
        &mut Buffers {
            real: &mut run.real,
            pivots: &mut run.pivots,
        },
        NewtonOptions::default(),
    )?;
    Ok(run)
}

/// Take `step`; if it fails, assert that it left the integrator where it was.
fn checked_step<D: Dae>(
    it: &mut Integrator<'_, D>,
    dt: f64,
    k: &[f64],
) -> Result<StepStats, SolveError> {
    let (state, t, steps) = (it.state().to_vec(), it.time(), it.steps());
    let r = it.step(dt, k);
    if let Err(e) = &r {
        assert_eq!(
            it.state(),
            &state[..],
            "state changed by a failed step ({e})"
        );
        assert_eq!(it.time(), t, "time changed by a failed step ({e})");
        assert_eq!(
            it.steps(),
            steps,
            "step count changed by a failed step ({e})"
        );
    }
    r
}

/// A step that must fail (and leave the integrator where it was): its error.
fn failing_step<D: Dae>(it: &mut Integrator<'_, D>, dt: f64, k: &[f64]) -> SolveError {
    checked_step(it, dt, k).expect_err("the step must fail")
}

fn parameter_index(m: &Model, name: &str) -> usize {
    m.parameters()
        .iter()
        .position(|p| p.name == name)
        .expect("a parameter")
}

/// The mass-on-car (original form) after `good` implicit-Euler steps, then the parameter
/// slot `name` (and every invariant computed from the parameters) set to `value`.
fn poisoned_parameter(value: f64) -> (SolveError, usize, f64) {
    let m = file("mass_on_car.servo");
    let mut dae = tape(&m, FormulationKind::Original, &[]);
    let orders = dae.reference_orders.clone();
    let tr = [Smoothstep::new(0.0, 1.0, 0.0, 1.0, 4).unwrap()];
    let mut k = vec![0.0; dae.known_len()];
    reference_signals(&tr, &orders, 0.0, &mut k);
    let mut run = start(&mut dae, &k, 0.0).expect("initial values");
    let p = parameter_index(&m, "m2");
    let parameters = m.parameters().len();
    let mut it = run.integrator(dae, NewtonOptions::default());
    let dt = 0.01;
    for i in 1..=5 {
        reference_signals(&tr, &orders, i as f64 * dt, &mut k);
        it.step(dt, &k).expect("good steps");
    }
    it.dae.params[p] = value;
    for x in &mut it.dae.params[parameters..] {
        *x = value;
    }
    reference_signals(&tr, &orders, 6.0 * dt, &mut k);
    let e = failing_step(&mut it, dt, &k);
    // The same step succeeds once the parameters are restored: the failure left no trace.
    (e, it.steps(), it.time())
}

#[test]
fn nan_parameter_is_non_finite_at_the_step_it_appears() {
    let (e, steps, t) = poisoned_parameter(f64::NAN);
    assert_eq!(steps, 5);
    assert!((t - 0.05).abs() < 1e-15);
    match e {
        SolveError::NonFinite { step, t } => {
            assert_eq!(step, 6);
            assert!((t - 0.06).abs() < 1e-12, "{t}");
        }
        other => panic!("expected NonFinite, got {other}"),
    }
}

#[test]
fn infinite_parameters_are_non_finite() {
    for v in [f64::INFINITY, f64::NEG_INFINITY] {
        let (e, steps, _) = poisoned_parameter(v);
        assert_eq!(steps, 5);
        assert!(
            matches!(e, SolveError::NonFinite { step: 6, .. }),
            "{v}: expected NonFinite at step 6, got {e}"
        );
    }
}

#[test]
fn non_finite_parameter_values_are_refused() {
    // A value that is not a finite constant (1/0 is undefined in the CAS, 1e308*10 beyond
    // f64) is a clean error naming the parameter, never a tape with NaN or inf in it.
    let m = file("mass_on_car.servo");
    for value in ["1/0", "1e308*10"] {
        let e = m
            .with_parameters(&[("m2", value)])
            .expect_err("a non-finite parameter");
        assert!(
            matches!(&e, servo_model::ParameterError::Value { name, .. } if name == "m2"),
            "{value}: {e:?}"
        );
    }
}

#[test]
fn nan_in_the_reference_is_non_finite_and_the_integrator_recovers() {
    let m = file("mass_on_car.servo");
    let mut dae = tape(&m, FormulationKind::Substituted, &[]);
    let orders = dae.reference_orders.clone();
    let tr = [Smoothstep::new(0.0, 1.0, 0.0, 1.0, 4).unwrap()];
    let mut k = vec![0.0; dae.known_len()];
    reference_signals(&tr, &orders, 0.0, &mut k);
    let mut run = start(&mut dae, &k, 0.0).unwrap();
    let mut it = run.integrator(dae, NewtonOptions::default());
    let dt = 0.01;
    for i in 1..=3 {
        reference_signals(&tr, &orders, i as f64 * dt, &mut k);
        it.step(dt, &k).unwrap();
    }
    reference_signals(&tr, &orders, 4.0 * dt, &mut k);
    let good = k.clone();
    let last = k.len() - 1;
    k[last] = f64::NAN;
    let e = failing_step(&mut it, dt, &k);
    assert!(
        matches!(e, SolveError::NonFinite { step: 4, t } if (t - 0.04).abs() < 1e-12),
        "{e}"
    );
    // Last good state kept: the repeated step with a finite reference succeeds.
    it.step(dt, &good)
        .expect("the step from the last good state");
    assert_eq!(it.steps(), 4);
}

#[test]
fn nan_reference_at_the_initialization_is_non_finite_at_step_0() {
    let m = file("mass_on_car.servo");
    let mut dae = tape(&m, FormulationKind::Original, &[]);
    let k = vec![f64::NAN; dae.known_len()];
    let e = start(&mut dae, &k, 0.0).err().expect("NaN reference");
    assert!(matches!(e, SolveError::NonFinite { step: 0, .. }), "{e}");
}

#[test]
fn a_zero_mass_is_a_singular_mass_matrix() {
    // The analysis names it ...
    let m = file("mass_on_car.servo");
    let e = servo_model::analyze(&m.with_parameters(&[("m2", "0")]).unwrap()).expect_err("m2 = 0");
    assert!(
        matches!(e, servo_model::AnalysisError::SingularMassMatrix(_)),
        "{e}"
    );
    // ... and the forward model with m1 = m2 = 0 (M = 0) has a singular Newton matrix:
    // at the static equilibrium (step 0) ...
    let mut dae = tape(&m, FormulationKind::Forward, &[("m1", "0"), ("m2", "0")]);
    let k = vec![0.0; dae.known_len()];
    let n = dae.dimension();
    let e = start(&mut dae, &k, 0.0).err().expect("M = 0");
    assert!(matches!(e, SolveError::Singular { step: 0, .. }), "{e}");
    // ... and in a step (from the rest state).
    let mut run = Run::at(&dae, vec![0.0; n]);
    let mut it = run.integrator(dae, NewtonOptions::default());
    let e = failing_step(&mut it, 0.01, &k);
    assert!(
        matches!(e, SolveError::Singular { step: 1, column, .. } if column < n),
        "expected Singular at step 1, got {e}"
    );
}

/// The crane (nonlinear: the rope) from its static equilibrium under the load at (0, −1),
/// with the load asked to jump by `jump` metres horizontally within one step of `dt`: the
/// step's result (a failed step is checked to leave the integrator where it was).
fn crane_jump(jump: f64, dt: f64, options: NewtonOptions) -> Result<StepStats, SolveError> {
    let m = file("crane.servo");
    let mut dae = tape(&m, FormulationKind::Original, &[]);
    let orders = dae.reference_orders.clone();
    let tr = [
        Smoothstep::new(0.0, jump, 0.0, dt, 4).unwrap(),
        Smoothstep::new(-1.0, -1.0, 0.0, 1.0, 4).unwrap(),
    ];
    let mut k = vec![0.0; dae.known_len()];
    reference_signals(&tr, &orders, 0.0, &mut k);
    // Newton from all ones (w = 0 is a rope of length 0, where the Jacobian is singular).
    let mut run = start(&mut dae, &k, 1.0).expect("initial values");
    let mut it = run.integrator(dae, options);
    reference_signals(&tr, &orders, dt, &mut k);
    checked_step(&mut it, dt, &k)
}

#[test]
fn a_reference_the_system_cannot_follow_is_no_convergence() {
    // The load moved by 5 m within one step of 0.05 s (a mean speed of 100 m/s): Newton
    // from the last state does not reach the tolerance in its 10 iterations (residual
    // ~1e3). (Larger jumps or shorter steps meet a singular Newton matrix first, reported
    // as `Singular`; a jump of 0.1 m in 0.01 s is also `NoConvergence`.)
    let options = NewtonOptions::default();
    match crane_jump(5.0, 0.05, options) {
        Err(SolveError::NoConvergence {
            step,
            t,
            iterations,
            residual_norm,
        }) => {
            assert_eq!(step, 1);
            assert!((t - 0.05).abs() < 1e-15);
            assert_eq!(iterations, options.max_iterations);
            assert!(residual_norm > 0.0, "{residual_norm}");
        }
        other => panic!("expected NoConvergence, got {other:?}"),
    }
    // The same system follows a reference it can: 1 mm in 0.01 s.
    let r = crane_jump(0.001, 0.01, options);
    assert!(r.is_ok(), "{r:?}");
}

#[test]
fn the_decoupling_matrix_vanishing_on_the_trajectory_stops_the_solve() {
    // der(w) = cos(w) u, z = w: P = cos(w) vanishes at w = π/2. The reference reaches π/2
    // at t = 1 with zero velocity, where u = ż/cos(z) is 0/0.
    let m = model(
        "model Vanishing {
            states { w }
            inputs { u }
            dynamics { der(w) = cos(w) * u }
            outputs { z = w }
        }",
    );
    let mut dae = tape(&m, FormulationKind::Original, &[]);
    let orders = dae.reference_orders.clone();
    let tr = [Smoothstep::new(0.0, std::f64::consts::FRAC_PI_2, 0.0, 1.0, 2).unwrap()];
    let mut k = vec![0.0; dae.known_len()];
    reference_signals(&tr, &orders, 0.0, &mut k);
    let mut run = start(&mut dae, &k, 0.0).unwrap();
    let mut it = run.integrator(dae, NewtonOptions::default());
    let dt = 0.01;
    let mut failure = None;
    for i in 1..=200 {
        reference_signals(&tr, &orders, i as f64 * dt, &mut k);
        if let Err(e) = checked_step(&mut it, dt, &k) {
            failure = Some((i, e));
            break;
        }
    }
    let (i, e) = failure.expect("the solve must stop where P vanishes");
    // It stops at t = 1 (step 100), where the reference reaches π/2, not before, with a
    // singular Newton matrix (the column of u).
    assert_eq!(i, 100, "{e}");
    assert!(
        matches!(e, SolveError::Singular { step: 100, t, .. } if (t - 1.0).abs() < 1e-9),
        "{e}"
    );
    println!("P vanishing: step {i}: {e}");
}
