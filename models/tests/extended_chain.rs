//! Issue 8: the undamped f-mass chain (models/chain.servo, m = 1 kg, k = 5 N/m, d = 0; the
//! original inverse model has index 2f + 1, up to 21) in the `extended` formulation (index 1
//! by minimal extension), f = 2 … 10, solved at Δt = 0.01 s by BDF5 and 3-stage Radau IIA,
//! against the analytic flat inverse of servo-seed (`servo_seed::experiments::chain::
//! reference`, the elimination of Eqs. 4.70–4.74, checked against 1/G(s) in
//! seed/tests/chain.rs): the long-chain experiment of `servo paper`.
//!
//! The reference is the seed's (Sect. 4.3): z_d from 0 to 2 m in 15 s, smoothstep with
//! s = 2f (F continuous); the run covers the whole transition, 0 ≤ t ≤ 15 s, where z_d is one
//! polynomial, so every method can reach its full order. The error is relative:
//!   e_max = max_n |F(t_n) − F_analytic(t_n)| / max_n |F_analytic(t_n)|,  t_n = n Δt,
//! and the bound of issue 8 is e_max ≤ 1e-6 for the best method at every f. Measured
//! (debug build, 20 s): 2e-14 at f = 2 growing to 1.3e-9 (BDF5) and 1.4e-9 (Radau IIA) at
//! f = 10; the two methods differ from each other by as much as from the reference, while
//! the reference evaluated two ways agrees to 7e-14, so this is the solvers' rounding.
//!
//! Orders. The undamped chain is flat: in the extended form every unknown is algebraic, F
//! is exact to rounding at every Δt and shows no order
//! (`extended_flat_chain_f3_is_exact_at_every_step`). The orders are measured on the damped
//! chain instead (d = 1, f = 3: two differential unknowns for the internal dynamics), against
//! the exact `servo_seed::references::chain::damped_force` (`extended_damped_chain_orders_f3`).
//!
//! The harness itself is exercised on an existing form by
//! `harness_reproduces_implicit_euler_on_the_substituted_form`.
//!
//! `cargo test -p models --test extended_chain -- --nocapture` prints the table and the
//! measured orders (BDF2 … BDF5 and Radau IIA with 2 and 3 stages, Δt halving).

#![allow(clippy::needless_range_loop)]

use std::collections::HashMap;
use std::time::Instant;

use servo_model::FormulationKind;
use servo_runtime::tape::TapeDae;
use servo_runtime::{Dae, Method, Schedule, Smoothstep, Trajectory, integrate};
use servo_seed::experiments::CHAIN;
use servo_seed::experiments::chain::{
    LONG_CHAIN_DT as DT, LONG_CHAIN_MASSES, T_END, TABLE_5, reference, trajectory,
};
use servo_seed::references::chain::{Reference, damped_force};

/// Issue 8's bound.
const BOUND: f64 = 1e-6;

/// models/chain.servo with `const f`, in form `kind`, as a run-time tape.
fn chain_tape(f: usize, kind: FormulationKind) -> Result<TapeDae, String> {
    chain_tape_damped(f, kind, None)
}

/// The same with the damper default `d = 0.0` of the file replaced by `d`.
fn chain_tape_damped(f: usize, kind: FormulationKind, d: Option<&str>) -> Result<TapeDae, String> {
    let path = CHAIN.path;
    let mut src = CHAIN.source.to_owned();
    if let Some(d) = d {
        assert!(
            src.contains("d = 0.0"),
            "chain.servo: the damper default moved"
        );
        src = src.replace("d = 0.0", &format!("d = {d}"));
    }
    let consts: HashMap<String, i64> = [("f".to_string(), f as i64)].into();
    let mut models =
        servo_model::compile_source(&src, &consts).map_err(|d| d.render(path, &src))?;
    servo_model::tape(&models.remove(0), kind).map_err(|e| e.to_string())
}

fn method_name(m: Method) -> String {
    match m {
        Method::ImplicitEuler => "implicit Euler".into(),
        Method::LinearImplicitEuler => "linear implicit Euler".into(),
        Method::Bdf(k) => format!("BDF{k}"),
        Method::RadauIIA(s) => format!("Radau IIA {s}-stage"),
    }
}

/// The classical order (Radau IIA: 2s − 1, also for the algebraic components of an index-1
/// DAE, the method being stiffly accurate).
fn method_order(m: Method) -> f64 {
    match m {
        Method::ImplicitEuler | Method::LinearImplicitEuler => 1.0,
        Method::Bdf(k) => k as f64,
        Method::RadauIIA(s) => (2 * s - 1) as f64,
    }
}

/// One solve.
#[derive(Debug, Clone)]
struct Outcome {
    /// max_n |F − F_analytic|.
    e_abs: f64,
    /// max_n |F_analytic|.
    f_max: f64,
    /// Steps taken.
    steps: usize,
}

impl Outcome {
    fn e_rel(&self) -> f64 {
        self.e_abs / self.f_max
    }
}

/// Solve the inverse model `dae` of the f-mass chain from the static equilibrium at t = 0
/// to T_END with fixed step `dt`; the error of the unknown `F` at every t_n (t_0 included)
/// against the analytic reference. Errors name the failing step.
fn run(dae: TapeDae, r: &Reference, method: Method, dt: f64) -> Result<Outcome, String> {
    assert!(
        dae.known_len() <= 2 * r.f + 1,
        "known signals: {}",
        dae.known_len()
    );
    run_against(dae, &r.traj, &|t| r.force_at(t), method, dt)
}

/// [`run`] against any reference input `exact(t)` along `traj`.
fn run_against(
    dae: TapeDae,
    traj: &Smoothstep,
    exact: &dyn Fn(f64) -> f64,
    method: Method,
    dt: f64,
) -> Result<Outcome, String> {
    let n = dae.dimension();
    let kn = dae.known_len();
    // The known signals are z_d, z_d', …, z_d^(kn−1) (formulation.rs conventions).
    assert!(kn >= 1, "known signals: {kn}");
    let u = (0..n)
        .find(|&i| dae.unknown_name(i) == "F")
        .ok_or("no unknown named F")?;
    let schedule = Schedule::until(method, 0.0, T_END, dt);
    // max |F − exact| and max |exact| over the initial values and every step.
    let (mut e_abs, mut f_max, mut non_finite) = (0.0f64, 0.0f64, None);
    let solved = integrate(
        dae,
        &schedule,
        |t, out| traj.derivatives(t, out),
        |it, _| {
            let fe = exact(schedule.time(it.steps()));
            let err = (it.state()[u] - fe).abs();
            if !err.is_finite() {
                non_finite.get_or_insert(it.steps());
            }
            e_abs = e_abs.max(err);
            f_max = f_max.max(fe.abs());
        },
    );
    if let Some(i) = non_finite {
        return Err(format!("non-finite F at step {i}"));
    }
    solved.map_err(|e| match e.step() {
        Some(0) => format!("initial values: {e}"),
        _ => e.to_string(),
    })?;
    let steps = schedule.steps;
    Ok(Outcome {
        e_abs,
        f_max,
        steps,
    })
}

fn slope(e1: f64, e2: f64, dt1: f64, dt2: f64) -> f64 {
    (e1 / e2).ln() / (dt1 / dt2).ln()
}

/// The harness on a form that exists today: implicit Euler on the substituted f = 2 chain
/// is first order (seed Fig. 14), so e_max halves with Δt. BDF2 is printed, not asserted:
/// on this higher-index form it drops to first order too (measured 0.97), the order
/// reduction the extended form is there to remove.
#[test]
fn harness_reproduces_implicit_euler_on_the_substituted_form() {
    let f = 2;
    let r = reference(f);
    let tape = chain_tape(f, FormulationKind::Substituted).expect("substituted f = 2");
    for (method, lo, hi) in [
        (Method::ImplicitEuler, 0.8, 1.2),
        (Method::Bdf(2), 0.0, 9.0),
    ] {
        let a = run(tape.clone(), &r, method, 0.02).expect("Δt = 0.02");
        let b = run(tape.clone(), &r, method, 0.01).expect("Δt = 0.01");
        let p = slope(a.e_abs, b.e_abs, 0.02, 0.01);
        eprintln!(
            "harness check, substituted f = 2, {}: e_max = {:.3e} N, {:.3e} N at Δt = 0.02, 0.01 (max|F| = {:.4} N), order {p:.2}",
            method_name(method),
            a.e_abs,
            b.e_abs,
            b.f_max
        );
        assert!(b.steps == 1500 && b.f_max > 9.9, "{b:?}");
        assert!((lo..=hi).contains(&p), "{}: order {p}", method_name(method));
    }
}

/// Issue 8's table: f = 2 … 10 at Δt = 0.01, the best of BDF5 and Radau IIA (3 stages)
/// within e_max ≤ 1e-6.
#[test]
fn extended_chain_f2_to_10_at_dt_0_01() {
    let kind = FormulationKind::Extended;
    let started = Instant::now();
    let methods = [Method::Bdf(5), Method::RadauIIA(3)];
    eprintln!(
        "\nissue 8: the undamped f-mass chain, {} form, Δt = {DT} s, 0 ≤ t ≤ {T_END} s, \
         smoothstep s = 2f;\ne_max = max_t |F − F_analytic| / max_t |F_analytic|",
        kind.as_str()
    );
    eprintln!(
        "{:>3} {:>6} {:>4} {:>20} {:>12} {:>12} {:>9}",
        "f", "index", "N", "method", "e_max (rel)", "|F−F_a| [N]", "time"
    );
    let mut failures = Vec::new();
    for f in LONG_CHAIN_MASSES {
        let r = reference(f);
        let t_build = Instant::now();
        let tape = chain_tape(f, kind).unwrap_or_else(|e| panic!("f = {f}: {e}"));
        let build = t_build.elapsed();
        let n = tape.dimension();
        let mut best = f64::INFINITY;
        for &m in &methods {
            let t0 = Instant::now();
            match run(tape.clone(), &r, m, DT) {
                Ok(o) => {
                    best = best.min(o.e_rel());
                    eprintln!(
                        "{f:>3} {:>6} {n:>4} {:>20} {:>12.3e} {:>12.3e} {:>9.2?}",
                        2 * f + 1,
                        method_name(m),
                        o.e_rel(),
                        o.e_abs,
                        t0.elapsed()
                    );
                }
                Err(e) => eprintln!(
                    "{f:>3} {:>6} {n:>4} {:>20} {:>12} {e}",
                    2 * f + 1,
                    method_name(m),
                    "failed"
                ),
            }
        }
        eprintln!("    (formulation and tape: {build:.2?})");
        if best.is_nan() || best > BOUND {
            failures.push(format!("f = {f}: best e_max = {best:e}"));
        }
    }
    eprintln!("elapsed {:.2?}", started.elapsed());
    assert!(
        failures.is_empty(),
        "relative e_max above {BOUND:e}: {failures:?}"
    );
}

const ORDER_METHODS: [Method; 6] = [
    Method::Bdf(2),
    Method::Bdf(3),
    Method::Bdf(4),
    Method::Bdf(5),
    Method::RadauIIA(2),
    Method::RadauIIA(3),
];
/// Δt halving; every step divides t_end = 15 s.
const FLAT_STEPS: [f64; 4] = [0.04, 0.02, 0.01, 0.005];
const DAMPED_STEPS: [f64; 5] = [0.12, 0.06, 0.03, 0.015, 0.0075];

/// Relative e_max per method (rows, [`ORDER_METHODS`]) and step (`steps`), printed
/// with the slopes log(e1/e2)/log(Δt1/Δt2) between consecutive steps (in parentheses where
/// an error is at the rounding floor `floor`).
fn order_table(
    title: &str,
    tape: &TapeDae,
    traj: &Smoothstep,
    exact: &dyn Fn(f64) -> f64,
    steps: &[f64],
    floor: f64,
) -> Vec<Vec<f64>> {
    eprintln!("\n{title}, relative e_max of F at Δt = {steps:?}");
    let mut table = Vec::new();
    for &m in &ORDER_METHODS {
        let e: Vec<f64> = steps
            .iter()
            .map(|&dt| match run_against(tape.clone(), traj, exact, m, dt) {
                Ok(o) => o.e_rel(),
                Err(err) => {
                    eprintln!("  {} Δt = {dt}: {err}", method_name(m));
                    f64::INFINITY
                }
            })
            .collect();
        let ss: Vec<String> = (1..e.len())
            .map(|i| {
                let s = slope(e[i - 1], e[i], steps[i - 1], steps[i]);
                if e[i - 1] > floor && e[i] > floor {
                    format!("{s:5.2}")
                } else {
                    format!("({s:.2})")
                }
            })
            .collect();
        let es: Vec<String> = e.iter().map(|x| format!("{x:.2e}")).collect();
        eprintln!(
            "  {:>20} (order {}): e_max {}  slopes {}",
            method_name(m),
            method_order(m),
            es.join(" "),
            ss.join(" ")
        );
        table.push(e);
    }
    eprintln!("  (slopes in parentheses: an error at the rounding floor {floor:e}, not asserted)");
    table
}

/// The undamped chain is flat: in the extended form every unknown is algebraic (x, ẋ and
/// F are fixed by the hidden constraints and the last equation through z_d … z_d^(2f); the
/// f = 3 form has 13 unknowns, none differential), so F comes out exact to rounding at every
/// step size and for every method, and shows no order. Asserted: relative e_max ≤ 1e-12.
#[test]
fn extended_flat_chain_f3_is_exact_at_every_step() {
    let kind = FormulationKind::Extended;
    let f = 3;
    let r = reference(f);
    let tape = chain_tape(f, kind).expect("f = 3");
    let differential = tape.differential().iter().filter(|d| **d).count();
    eprintln!(
        "extended form, undamped f = {f}: {} unknowns, {differential} differential",
        tape.dimension()
    );
    let table = order_table(
        &format!("{} form, undamped chain f = {f} (flat)", kind.as_str()),
        &tape,
        &r.traj,
        &|t| r.force_at(t),
        &FLAT_STEPS,
        1e-11,
    );
    for (m, row) in ORDER_METHODS.iter().zip(&table) {
        for (dt, e) in FLAT_STEPS.iter().zip(row) {
            assert!(*e <= 1e-12, "{} Δt = {dt}: e_max = {e:e}", method_name(*m));
        }
    }
}

/// Measured orders on the damped f = 3 chain (d = 1 Ns/m: relative degree f + 1 = 4, the
/// internal dynamics (D + k/d)² of the two zeros at −5, so the extended form keeps two
/// differential unknowns), against the exact inverse `servo_seed`'s `damped_force`
/// (checked in seed/tests/chain.rs by a forward simulation), z_d as in the table
/// (s = 2f = 6). Asserted, on the pairs of steps with both errors above rounding (relative
/// 1e-12; the floor measured is about 3e-14): the full order within 0.5 on the finest such
/// pair (the asymptotic order; BDF5 approaches 5 from below: 3.4, 4.3, 4.6 from Δt = 0.12
/// down), and no slope below the order minus 1.75 on any.
#[test]
fn extended_damped_chain_orders_f3() {
    let kind = FormulationKind::Extended;
    let f = 3;
    let (m, d, k) = (TABLE_5.m.to_f64(), 1.0, TABLE_5.k.to_f64());
    let traj = trajectory(f);
    let tape = chain_tape_damped(f, kind, Some("1.0")).expect("damped f = 3");
    let differential = tape.differential().iter().filter(|x| **x).count();
    eprintln!(
        "extended form, damped f = {f}: {} unknowns, {differential} differential",
        tape.dimension()
    );
    let exact = |t: f64| damped_force(f, m, d, k, &traj, t);
    let floor = 1e-12;
    let table = order_table(
        &format!(
            "measured orders, {} form, damped chain f = {f}, d = {d}",
            kind.as_str()
        ),
        &tape,
        &traj,
        &exact,
        &DAMPED_STEPS,
        floor,
    );
    let mut bad = Vec::new();
    for (m, e) in ORDER_METHODS.iter().zip(&table) {
        if e.iter().any(|x| !x.is_finite()) {
            bad.push(format!("{}: a run failed", method_name(*m)));
            continue;
        }
        let p = method_order(*m);
        let valid: Vec<(usize, f64)> = (1..e.len())
            .filter(|&i| e[i - 1] > floor && e[i] > floor)
            .map(|i| {
                (
                    i,
                    slope(e[i - 1], e[i], DAMPED_STEPS[i - 1], DAMPED_STEPS[i]),
                )
            })
            .collect();
        let Some(&(i_last, s_last)) = valid.last() else {
            bad.push(format!(
                "{}: no pair of steps above rounding",
                method_name(*m)
            ));
            continue;
        };
        if s_last < p - 0.5 {
            bad.push(format!(
                "{}: slope {s_last:.2} between Δt = {} and {} (finest above rounding)",
                method_name(*m),
                DAMPED_STEPS[i_last - 1],
                DAMPED_STEPS[i_last]
            ));
        }
        for &(i, s) in &valid {
            if s < p - 1.75 {
                bad.push(format!(
                    "{}: slope {s:.2} between Δt = {} and {}",
                    method_name(*m),
                    DAMPED_STEPS[i - 1],
                    DAMPED_STEPS[i]
                ));
            }
        }
    }
    assert!(bad.is_empty(), "below the method's order: {bad:?}");
}

/// Issue 16: long chains, f = 16 … 32 (index up to 65; the hidden constraints' Jacobian is a
/// Krylov matrix of condition ≈ 1e22 at f = 32, made orthogonal exactly at compile time),
/// BDF5 at Δt = 0.01 against the exact elimination along smoothstep s = 2f. Measured
/// (release): 2.6e-11, 3.5e-11, 4.4e-11, 6.2e-11; the bound is issue 16's 1e-6.
#[test]
fn extended_long_chains_f16_to_32() {
    let mut failures = Vec::new();
    for f in [16, 20, 24, 32] {
        let r = reference(f);
        let tape =
            chain_tape(f, FormulationKind::Extended).unwrap_or_else(|e| panic!("f = {f}: {e}"));
        match run(tape, &r, Method::Bdf(5), DT) {
            Ok(o) => {
                eprintln!(
                    "f = {f}: relative e_max {:.3e} (max|F| = {:.3e} N)",
                    o.e_rel(),
                    o.f_max
                );
                if o.e_rel().is_nan() || o.e_rel() > BOUND {
                    failures.push(format!("f = {f}: {:e}", o.e_rel()));
                }
            }
            Err(e) => failures.push(format!("f = {f}: {e}")),
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
