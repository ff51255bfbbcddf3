//! Time per implicit-Euler step of the generated inverse models, of the same formulations
//! through the run-time tape, of a hand-written mass-on-car on the runtime, and of a solver
//! written entirely by hand (`/hand_solver`: model and loop, no servo-runtime), the
//! reference the runtime's step is measured against.
//!
//! `cargo run --release -p models --example step_timing [-- [--reps N] [--exact] [FILTER ...]]`
//!
//! Every case is a whole run of 1000 implicit-Euler steps (Δt = 0.01, Newton ≤ 10 iterations,
//! tolerance 1e-10: [`NewtonOptions::default`]) of `Integrator::step_with` with a smoothstep
//! reference. Every case gets 3 warm-up runs; then `--reps` (default 31) rounds each time one
//! run of every case, so the repetitions of a case are spread over the whole measurement
//! (a transient disturbance of the machine spoils a few repetitions of many cases, which the
//! median discards) and every ratio (generated / hand-written, tape / generated) compares
//! cases measured in the same rounds.
//! The consistent initial values (the static equilibrium at z_d(0), seed Sect. 3.3) are
//! computed in every run but timed separately: they are not in `ns_per_step`.
//!
//! Prints on stdout, one line per case,
//! `<model>/<formulation>[/tape|/hand] ns_per_step=<median> newton_iters_per_step=<mean>`
//! (`ns_per_step` is the median over the timed runs of run time / 1000), or
//! `<name> failed: <error>`; then `mass_on_car/original generated/hand ratio=<r>` and the
//! log–log least-squares slope of `ns_per_step` against f of each collocated-chain family
//! (`chain_collocated/original slope=<value>`). On stderr: the spread (min, max) of every
//! case, the median time of its consistent initialization, of one residual evaluation and of
//! one evaluation of the reference (the parts of a step outside the integrator), whether the
//! Newton matrix was factored sparse or dense (`Integrator::used_sparse_lu`), the time to build
//! each tape, and the check of the hand-written model against the generated one.
//!
//! FILTER arguments keep only the cases whose name contains one of them
//! (e.g. `-- chain_collocated`); with `--exact`, only the cases named exactly (and the checks
//! only where their case is named): `benches/callgrind.sh` counts instructions per step that
//! way.
//!
//! Cases (trajectories after the seed's): the mass-on-car in minimal coordinates (original,
//! projected, substituted) and in redundant coordinates (original, substituted), z_d from 0.5
//! to 2.5 m in 10 s, s = 4; the extended mass-on-car at alpha = pi/4, d1 = d2 = 1 (original,
//! projected, substituted), 1 → 4 m in 15 s, s = 3; the chain f = 2, 4 (original, projected,
//! substituted), 0 → 2 m in 15 s, s = 2f; the damped chain with the output at the driven mass
//! (`chain_collocated.servo`, index 3 for every f) for f = 2, 4, 8, 16, 32, 64 (original,
//! projected, substituted), 0 → 2 m in 15 s, s = 2 (f = 32 and 64 only in `--release`
//! builds); the crane (`crane.servo`, nonlinear with a geometric constraint: original and
//! substituted), the load (0, −4) → (1, −3) m in 6 s, s = 6, from the hanging rope
//! (`servo_seed::experiments::crane`); the two-link arm with a passive spring joint, written
//! with bodies, its driven joint as the output (`docs/examples/passive_arm_joint.servo`,
//! projected), 0.3 → 1.3 rad in 2 s, s = 4. Each through the generated type and through the tape;
//! the mass-on-car's original
//! form also by hand (`/hand`, cos α computed once; `/hand_cos`, cos α on every call like the
//! generated code), on the same `Integrator`.
//!
//! `mass_on_car/original/hand_solver` is implicit Euler on the same equations with fixed-size
//! arrays, z_d by Horner, the constant Newton matrix factored once and the runtime's default
//! convergence decision (see [`HandSolver`]); `generated/hand_solver ratio=` compares it with
//! the generated model on the runtime. Its final state differs from the runtime's by about
//! 3e-6 in F (printed on stderr): the two compute the same implicit-Euler solution with
//! different rounding (LU order and scaling, the reference polynomial), which the index-5
//! form amplifies by about 1/Δt⁴.

use std::collections::HashMap;
use std::f64::consts::FRAC_PI_4;
use std::hint::black_box;
use std::time::Instant;

use models::{Chain, ChainCollocated, Crane, MassOnCar, MassOnCarExtended, MassOnCarRedundant};
use servo_model::FormulationKind;
use servo_runtime::tape::TapeDae;
use servo_runtime::{
    Buffers, Dae, FixedEuler, Integrator, Method, NewtonOptions, PreparedSmoothstep, Smoothstep,
    Sparsity, Trajectory, consistent_initial_values,
};
use servo_seed::experiments::crane;

// Sizes beyond the library's defaults (f = 2), from the same files (relative to the models
// crate).
servo_derive::servo_model!(file = "chain.servo", const f = 4, name = ChainF4);
// The two-link arm (bodies, nonlinear) with its driven joint as the output (minimum phase).
servo_derive::servo_model!(file = "../docs/examples/passive_arm_joint.servo");
servo_derive::servo_model!(file = "chain_collocated.servo", const f = 4, name = ChainCollocatedF4);
servo_derive::servo_model!(file = "chain_collocated.servo", const f = 8, name = ChainCollocatedF8);
servo_derive::servo_model!(file = "chain_collocated.servo", const f = 16, name = ChainCollocatedF16);
// f = 32 and 64 only in optimized builds: their expansion takes about 4 s and 80 s with the
// release-built macro (BENCHMARKS.md), and far longer with the unoptimized one that
// `cargo check`, `cargo clippy` and `cargo test` build, which compile every example. A cfg'd-out
// macro call is not expanded.
#[cfg(not(debug_assertions))]
servo_derive::servo_model!(file = "chain_collocated.servo", const f = 32, name = ChainCollocatedF32);
#[cfg(not(debug_assertions))]
servo_derive::servo_model!(file = "chain_collocated.servo", const f = 64, name = ChainCollocatedF64);

const STEPS: usize = 1000;
const DT: f64 = 0.01;
const WARMUP: usize = 3;
const DEFAULT_REPS: usize = 31;

/// The model files, for the tape (the same text the macro reads).
fn source(file: &str) -> &'static str {
    match file {
        "mass_on_car.servo" => include_str!("../mass_on_car.servo"),
        "mass_on_car_redundant.servo" => include_str!("../mass_on_car_redundant.servo"),
        "mass_on_car_extended.servo" => include_str!("../mass_on_car_extended.servo"),
        "chain.servo" => include_str!("../chain.servo"),
        "chain_collocated.servo" => include_str!("../chain_collocated.servo"),
        "crane.servo" => include_str!("../crane.servo"),
        "passive_arm_joint.servo" => include_str!("../../docs/examples/passive_arm_joint.servo"),
        _ => panic!("no source for {file}"),
    }
}

// ---------------------------------------------------------------------------------------
// The hand-written reference.
// ---------------------------------------------------------------------------------------

/// The mass-on-car in minimal coordinates, original formulation (seed Eqs. 4.2–4.5), written
/// by hand in the conventions of `servo-model/src/formulation.rs`: unknowns
/// w = [x1, s1, v1, vs, F], k = [z_d],
///
/// - F1 = ẋ1 − v1,
/// - F2 = ṡ1 − vs,
/// - F3 = (m1 + m2) v̇1 + m2 cos α v̇s − F,
/// - F4 = m2 cos α v̇1 + m2 v̇s + d vs + k s1,
/// - F5 = x1 + s1 cos α − z_d.
///
/// With `COS_PER_CALL = false`, cos α is computed once at construction (as one would write it
/// by hand); with `true`, on every call, like the generated code (which evaluates
/// parameter-only subexpressions per call).
#[derive(Debug, Clone, Copy)]
struct HandMassOnCar<const COS_PER_CALL: bool> {
    m1: f64,
    m2: f64,
    k: f64,
    d: f64,
    alpha: f64,
    cos_alpha: f64,
}

const HAND_DIFFERENTIAL: [bool; 5] = [true, true, true, true, false];
const HAND_NAMES: [&str; 5] = ["x1", "s1", "der(x1)", "der(s1)", "F"];
// Row-major, as `Formulation::pattern` (d is a parameter, so (3, 3) is structural).
const HAND_DW: [(u16, u16); 7] = [(0, 2), (1, 3), (2, 4), (3, 1), (3, 3), (4, 0), (4, 1)];
const HAND_DWDOT: [(u16, u16); 6] = [(0, 0), (1, 1), (2, 2), (2, 3), (3, 2), (3, 3)];

impl<const COS_PER_CALL: bool> HandMassOnCar<COS_PER_CALL> {
    /// Seed Table 2: m1 = m2 = 1, k = 5, d = 0, alpha = 0.
    fn table2() -> Self {
        let alpha = 0.0f64;
        HandMassOnCar {
            m1: 1.0,
            m2: 1.0,
            k: 5.0,
            d: 0.0,
            alpha,
            cos_alpha: alpha.cos(),
        }
    }

    #[inline]
    fn c(&self) -> f64 {
        if COS_PER_CALL {
            servo_runtime::math::cos(self.alpha)
        } else {
            self.cos_alpha
        }
    }
}

impl<const COS_PER_CALL: bool> Dae for HandMassOnCar<COS_PER_CALL> {
    fn dimension(&self) -> usize {
        5
    }
    fn known_len(&self) -> usize {
        1
    }
    fn kind(&self) -> FormulationKind {
        FormulationKind::Original
    }
    fn differential(&self) -> &[bool] {
        &HAND_DIFFERENTIAL
    }
    fn unknown_name(&self, i: usize) -> &str {
        HAND_NAMES[i]
    }
    fn reference_orders(&self) -> &[usize] {
        &[0]
    }
    fn jacobian_is_constant(&self) -> bool {
        true
    }
    fn sparsity(&self) -> Sparsity<'_> {
        Sparsity {
            dw: &HAND_DW,
            dwdot: &HAND_DWDOT,
        }
    }
    fn residual(&mut self, _t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]) {
        let (m1, m2, c) = (self.m1, self.m2, self.c());
        let (x1, s1, v1, vs, force) = (w[0], w[1], w[2], w[3], w[4]);
        f[0] = wdot[0] - v1;
        f[1] = wdot[1] - vs;
        f[2] = (m1 + m2) * wdot[2] + m2 * c * wdot[3] - force;
        f[3] = m2 * c * wdot[2] + m2 * wdot[3] + self.d * vs + self.k * s1;
        f[4] = x1 + s1 * c - k[0];
    }
    fn jacobians(
        &mut self,
        _t: f64,
        _w: &[f64],
        _wdot: &[f64],
        _k: &[f64],
        dw: &mut [f64],
        dwdot: &mut [f64],
    ) {
        let (m1, m2, c) = (self.m1, self.m2, self.c());
        dw[..25].fill(0.0);
        dwdot[..25].fill(0.0);
        // ∂F/∂w
        dw[2] = -1.0; // F1 / v1
        dw[5 + 3] = -1.0; // F2 / vs
        dw[2 * 5 + 4] = -1.0; // F3 / F
        dw[3 * 5 + 1] = self.k; // F4 / s1
        dw[3 * 5 + 3] = self.d; // F4 / vs
        dw[4 * 5] = 1.0; // F5 / x1
        dw[4 * 5 + 1] = c; // F5 / s1
        // ∂F/∂ẇ
        dwdot[0] = 1.0;
        dwdot[5 + 1] = 1.0;
        dwdot[2 * 5 + 2] = m1 + m2;
        dwdot[2 * 5 + 3] = m2 * c;
        dwdot[3 * 5 + 2] = m2 * c;
        dwdot[3 * 5 + 3] = m2;
    }
}

/// The hand-written model against the generated one: residuals and Jacobians at a few
/// pseudo-random points, and the states after a whole run. Returns the largest deviations.
fn check_hand() -> Result<(f64, f64), String> {
    let mut generated = MassOnCar::default().original();
    let mut hand = HandMassOnCar::<false>::table2();
    let mut seed: u64 = 7;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let w: Vec<f64> = (0..5).map(|_| next()).collect();
        let wd: Vec<f64> = (0..5).map(|_| next()).collect();
        let k = [next()];
        let (mut f1, mut f2) = ([0.0; 5], [0.0; 5]);
        generated.residual(0.3, &w, &wd, &k, &mut f1);
        hand.residual(0.3, &w, &wd, &k, &mut f2);
        let (mut a1, mut b1, mut a2, mut b2) = ([0.0; 25], [0.0; 25], [0.0; 25], [0.0; 25]);
        generated.jacobians(0.3, &w, &wd, &k, &mut a1, &mut b1);
        hand.jacobians(0.3, &w, &wd, &k, &mut a2, &mut b2);
        for (x, y) in f1
            .iter()
            .chain(&a1)
            .chain(&b1)
            .zip(f2.iter().chain(&a2).chain(&b2))
        {
            worst = worst.max((x - y).abs());
        }
    }
    if generated.sparsity() != hand.sparsity() {
        return Err("the hand-written sparsity differs from the generated one".into());
    }
    let traj = Smoothstep::new(0.5, 2.5, 0.0, 10.0, 4).map_err(|e| e.to_string())?;
    let mut a = DaeCase::new("generated", generated, traj);
    let mut b = DaeCase::new("hand", hand, traj);
    a.run()?;
    b.run()?;
    let states = a
        .w_end
        .iter()
        .zip(&b.w_end)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    Ok((worst, states))
}

// ---------------------------------------------------------------------------------------
// The hand-written solver: model and loop by hand, no servo-runtime.
// ---------------------------------------------------------------------------------------

/// Implicit Euler on the mass-on-car's original form (the same equations as
/// [`HandMassOnCar`], seed Table 2), written as an embedded engineer would: fixed-size arrays,
/// z_d by Horner, the constant Newton matrix factored once, and the runtime's default
/// convergence decision (`servo-runtime/src/newton.rs`): after each update, accept when the
/// rate estimate θ/(1−θ)‖Δ‖ (the first update: ‖Δ‖) is within 1e-10 in the weighted norm
/// max_j Δt^(k_j−1)|Δ_j|/(1+|w_j|) (indices k = 1, 1, 2, 2, 3, as the compiler derives), or
/// when the residual is at the rounding level, |F_r| ≤ 16ε(1 + Σ_c |J_rc|(1 + |w_c|)).
///
/// With `reference` set (`/hand_solver/servo_reference`), z_d comes from servo's prepared
/// smoothstep instead of the monomial: the same solver with the runtime's reference, so the
/// difference to `/fixed` is the step's own overhead.
///
/// With `RECIPROCAL` (`/hand_solver/reciprocal_pivots`), the factors keep the pivots'
/// reciprocals and the back substitution multiplies, as servo's LU does since 941d012: the
/// same trick in the hand-written solver, to show how much of servo's gain over the
/// textbook LU of `/hand_solver` is that trick (a separate instance, so the textbook
/// solver's code is what it was).
struct HandSolver<const RECIPROCAL: bool = false> {
    name: String,
    w_end: [f64; 5],
    reference: Option<PreparedSmoothstep>,
}

/// z_d = 0.5 + 2 p₄(t/10), p₄(τ) = τ⁵(126 − 420τ + 540τ² − 315τ³ + 70τ⁴), τ clamped.
#[inline]
fn hand_reference(t: f64) -> f64 {
    let tau = (t * 0.1).clamp(0.0, 1.0);
    let t2 = tau * tau;
    let p = t2 * t2 * tau * (126.0 + tau * (-420.0 + tau * (540.0 + tau * (-315.0 + 70.0 * tau))));
    0.5 + 2.0 * p
}

/// The residual of the implicit-Euler step from `wn` to `w` (ẇ = (w − wn)/h) at z_d = `zd`.
#[inline]
fn hand_residual(w: &[f64; 5], wn: &[f64; 5], inv_h: f64, zd: f64, g: &mut [f64; 5]) {
    // m1 = m2 = 1, k = 5, d = 0, cos α = 1.
    let (a, b) = ((w[2] - wn[2]) * inv_h, (w[3] - wn[3]) * inv_h);
    g[0] = (w[0] - wn[0]) * inv_h - w[2];
    g[1] = (w[1] - wn[1]) * inv_h - w[3];
    g[2] = 2.0 * a + b - w[4];
    g[3] = a + b + 5.0 * w[1];
    g[4] = w[0] + w[1] - zd;
}

/// LU with partial pivoting of a 5 × 5 matrix, in place; the row permutation in `perm`.
fn hand_factor(a: &mut [[f64; 5]; 5], perm: &mut [usize; 5]) {
    for (i, p) in perm.iter_mut().enumerate() {
        *p = i;
    }
    for c in 0..5 {
        let pivot = (c..5)
            .max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))
            .unwrap_or(c);
        a.swap(c, pivot);
        perm.swap(c, pivot);
        let pivot_row = a[c];
        for row in a.iter_mut().skip(c + 1) {
            let l = row[c] / pivot_row[c];
            row[c] = l;
            for (x, p) in row.iter_mut().zip(&pivot_row).skip(c + 1) {
                *x -= l * p;
            }
        }
    }
}

/// x = A⁻¹ b from [`hand_factor`]'s factors (with `RECIPROCAL`, factors whose diagonal
/// holds the pivots' reciprocals).
#[inline]
fn hand_solve<const RECIPROCAL: bool>(
    lu: &[[f64; 5]; 5],
    perm: &[usize; 5],
    b: &[f64; 5],
    x: &mut [f64; 5],
) {
    for r in 0..5 {
        let mut v = b[perm[r]];
        for c in 0..r {
            v -= lu[r][c] * x[c];
        }
        x[r] = v;
    }
    for r in (0..5).rev() {
        let mut v = x[r];
        for c in r + 1..5 {
            v -= lu[r][c] * x[c];
        }
        x[r] = if RECIPROCAL {
            v * lu[r][r]
        } else {
            v / lu[r][r]
        };
    }
}

impl<const RECIPROCAL: bool> Case for HandSolver<RECIPROCAL> {
    fn name(&self) -> &str {
        &self.name
    }

    fn run(&mut self) -> Result<Run, String> {
        // The static equilibrium at z_d(0) = 0.5, by hand: at rest k s1 = 0, so s1 = 0,
        // x1 = 0.5, F = 0.
        let start = Instant::now();
        let mut w = black_box([hand_reference(0.0), 0.0, 0.0, 0.0, 0.0]);
        let init_ns = start.elapsed().as_nanos() as f64;
        let h = black_box(DT);
        let start = Instant::now();
        let inv_h = 1.0 / h;
        // J = ∂F/∂w + ∂F/∂ẇ / h (rows as in hand_residual, columns x1, s1, v1, vs, F).
        let j = [
            [inv_h, 0.0, -1.0, 0.0, 0.0],
            [0.0, inv_h, 0.0, -1.0, 0.0],
            [0.0, 0.0, 2.0 * inv_h, inv_h, -1.0],
            [0.0, 5.0, inv_h, inv_h, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0],
        ];
        let mut lu = j;
        let mut perm = [0; 5];
        hand_factor(&mut lu, &mut perm);
        if RECIPROCAL {
            for (r, row) in lu.iter_mut().enumerate() {
                row[r] = 1.0 / row[r];
            }
        }
        let abs_j = j.map(|row| row.map(f64::abs));
        let weights = [1.0, 1.0, h, h, h * h];
        let tolerance = 1e-10;
        let rounding = 16.0 * f64::EPSILON;
        let (mut g, mut dx) = ([0.0; 5], [0.0; 5]);
        let mut iterations = 0;
        for step in 1..=STEPS {
            let zd = match &self.reference {
                None => hand_reference(step as f64 * h),
                Some(traj) => {
                    let mut zd = [0.0];
                    traj.derivatives(step as f64 * h, &mut zd);
                    zd[0]
                }
            };
            let wn = w;
            hand_residual(&w, &wn, inv_h, zd, &mut g);
            let mut previous = f64::INFINITY;
            let mut converged = false;
            for _ in 0..10 {
                hand_solve::<RECIPROCAL>(&lu, &perm, &g, &mut dx);
                let mut norm = 0.0f64;
                for i in 0..5 {
                    w[i] -= dx[i];
                    norm = norm.max(weights[i] * dx[i].abs() / (1.0 + w[i].abs()));
                }
                iterations += 1;
                hand_residual(&w, &wn, inv_h, zd, &mut g);
                if !norm.is_finite() || g.iter().any(|v| !v.is_finite()) {
                    return Err(format!("step {step}: not finite"));
                }
                let estimate = if previous.is_infinite() {
                    norm
                } else if norm < previous {
                    let theta = norm / previous;
                    theta / (1.0 - theta) * norm
                } else {
                    f64::INFINITY
                };
                let at_rounding = (0..5).all(|r| {
                    g[r].abs() <= rounding
                        || g[r].abs()
                            <= rounding
                                * (1.0
                                    + (0..5)
                                        .map(|c| abs_j[r][c] * (1.0 + w[c].abs()))
                                        .sum::<f64>())
                });
                if norm == 0.0 || estimate <= tolerance || at_rounding {
                    converged = true;
                    break;
                }
                previous = norm;
            }
            if !converged {
                return Err(format!("step {step}: no convergence in 10 iterations"));
            }
        }
        let elapsed = start.elapsed().as_nanos() as f64;
        black_box(&w);
        self.w_end = w;
        Ok(Run {
            init_ns,
            step_ns: elapsed / STEPS as f64,
            iterations,
            sparse_lu: false,
        })
    }
}

/// The hand-written solver's state after [`STEPS`] steps against the generated model's on
/// the runtime: the largest |difference|.
fn check_hand_solver() -> Result<f64, String> {
    let traj = Smoothstep::new(0.5, 2.5, 0.0, 10.0, 4).map_err(|e| e.to_string())?;
    let mut generated = DaeCase::new("generated", MassOnCar::default().original(), traj);
    let mut hand = HandSolver::<false> {
        name: "hand_solver".into(),
        w_end: [0.0; 5],
        reference: None,
    };
    generated.run()?;
    hand.run()?;
    Ok(generated
        .w_end
        .iter()
        .zip(&hand.w_end)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs())))
}

// ---------------------------------------------------------------------------------------
// Runs and their statistics.
// ---------------------------------------------------------------------------------------

/// One whole run.
#[derive(Debug, Clone, Copy)]
struct Run {
    /// Consistent initial values, ns.
    init_ns: f64,
    /// The 1000 steps, ns per step.
    step_ns: f64,
    /// Newton iterations of the 1000 steps.
    iterations: usize,
    /// Whether the last step factored the Newton matrix along the model's sparse plan.
    sparse_lu: bool,
}

trait Case {
    fn name(&self) -> &str;
    fn run(&mut self) -> Result<Run, String>;
    /// The parts of a step outside the integrator: ns per residual evaluation (at the last
    /// run's final state) and ns per evaluation of the known signals (the reference).
    fn parts(&mut self) -> Option<(f64, f64)> {
        None
    }
}

/// A DAE with its reference and its buffers (allocated once, outside the timed region).
struct DaeCase<D> {
    name: String,
    dae: D,
    /// One reference per output, prepared once (`Smoothstep::prepare`).
    trajs: Vec<PreparedSmoothstep>,
    /// The consistent initialization's guess by unknown name (`None`: zero).
    guess: Option<fn(&str) -> f64>,
    orders: Vec<usize>,
    real: Vec<f64>,
    pivots: Vec<usize>,
    k: Vec<f64>,
    w: Vec<f64>,
    w_end: Vec<f64>,
}

impl<D: Dae + Clone> DaeCase<D> {
    fn new(name: impl Into<String>, dae: D, traj: Smoothstep) -> DaeCase<D> {
        DaeCase::with(name, dae, vec![traj], None)
    }

    /// A case with a reference per output and a guess for the consistent initialization.
    fn with(
        name: impl Into<String>,
        dae: D,
        trajs: Vec<Smoothstep>,
        guess: Option<fn(&str) -> f64>,
    ) -> DaeCase<D> {
        let n = dae.dimension();
        let kn = dae.known_len();
        DaeCase {
            name: name.into(),
            orders: dae.reference_orders().to_vec(),
            real: vec![0.0; Buffers::real_len(n, kn)],
            pivots: vec![0; Buffers::pivots_len(n)],
            k: vec![0.0; kn],
            w: vec![0.0; n],
            w_end: vec![0.0; n],
            dae,
            trajs: trajs.iter().map(Smoothstep::prepare).collect(),
            guess,
        }
    }

    /// The consistent initial values at t = 0 into `self.w` (from the guess), for `dae`.
    fn initial_values(&mut self, dae: &mut D) -> Result<(), String> {
        if self.orders.iter().map(|d| d + 1).sum::<usize>() != self.k.len()
            || self.orders.len() != self.trajs.len()
        {
            return Err("the known signals are not one trajectory per output".into());
        }
        fill_known(&self.trajs, &self.orders, 0.0, &mut self.k);
        for (i, w) in self.w.iter_mut().enumerate() {
            *w = self.guess.map_or(0.0, |g| g(dae.unknown_name(i)));
        }
        consistent_initial_values(
            dae,
            0.0,
            &self.k,
            &mut self.w,
            &mut Buffers {
                real: &mut self.real,
                pivots: &mut self.pivots,
            },
            NewtonOptions::default(),
        )
        .map(|_| ())
        .map_err(|e| format!("consistent initial values: {e}"))
    }
}

/// The known signals at `t`: per output, z_d and its derivatives up to the formulation's
/// order.
#[inline]
fn fill_known(trajs: &[PreparedSmoothstep], orders: &[usize], t: f64, k: &mut [f64]) {
    servo_runtime::reference_signals(trajs, orders, t, k);
}

impl<D: Dae + Clone> Case for DaeCase<D> {
    fn name(&self) -> &str {
        &self.name
    }

    fn run(&mut self) -> Result<Run, String> {
        let mut dae = self.dae.clone();
        let options = NewtonOptions::default();
        let start = Instant::now();
        self.initial_values(&mut dae)?;
        let init_ns = start.elapsed().as_nanos() as f64;
        let mut integrator = Integrator::new(
            dae,
            Method::ImplicitEuler,
            options,
            0.0,
            &self.w,
            Buffers {
                real: &mut self.real,
                pivots: &mut self.pivots,
            },
        )
        .map_err(|e| e.to_string())?;
        let (trajs, orders) = (&self.trajs[..], &self.orders[..]);
        let mut iterations = 0;
        let start = Instant::now();
        for _ in 0..STEPS {
            let stats = integrator
                .step_with(black_box(DT), |t, out| fill_known(trajs, orders, t, out))
                .map_err(|e| e.to_string())?;
            iterations += stats.iterations;
        }
        let elapsed = start.elapsed().as_nanos() as f64;
        black_box(integrator.state());
        self.w_end.copy_from_slice(integrator.state());
        Ok(Run {
            init_ns,
            step_ns: elapsed / STEPS as f64,
            iterations,
            sparse_lu: integrator.used_sparse_lu(),
        })
    }

    fn parts(&mut self) -> Option<(f64, f64)> {
        let mut dae = self.dae.clone();
        let n = self.w_end.len();
        let (wdot, mut f, mut k) = (vec![0.0; n], vec![0.0; n], self.k.clone());
        let (mut residual, mut reference) = (Vec::new(), Vec::new());
        for _ in 0..5 {
            let start = Instant::now();
            for i in 0..STEPS {
                fill_known(&self.trajs, &self.orders, black_box(i as f64 * DT), &mut k);
                black_box(&mut k);
            }
            reference.push(start.elapsed().as_nanos() as f64 / STEPS as f64);
            fill_known(&self.trajs, &self.orders, 5.0, &mut k);
            let start = Instant::now();
            for _ in 0..STEPS {
                dae.residual(
                    black_box(5.0),
                    black_box(&self.w_end),
                    black_box(&wdot),
                    black_box(&k),
                    &mut f,
                );
                black_box(&mut f);
            }
            residual.push(start.elapsed().as_nanos() as f64 / STEPS as f64);
        }
        Some((median(&mut residual), median(&mut reference)))
    }
}

/// A generated model on [`FixedEuler`] (arrays sized at compile time), with the same
/// reference and initial values as its [`DaeCase`]; its `M` references in an array, as the
/// runtime guide's loop has them (`docs/runtime.md`, "The fastest loop").
struct FixedCase<D, const N: usize, const K: usize, const M: usize> {
    case: DaeCase<D>,
}

impl<D: Dae + Clone, const N: usize, const K: usize, const M: usize> FixedCase<D, N, K, M> {
    fn new(
        name: impl Into<String>,
        dae: D,
        trajs: Vec<Smoothstep>,
        guess: Option<fn(&str) -> f64>,
    ) -> Self {
        FixedCase {
            case: DaeCase::with(name, dae, trajs, guess),
        }
    }
}

/// The timed loop of a [`FixedCase`], kept out of line so that `benches/callgrind.sh` can
/// count it: [`STEPS`] steps with the reference evaluated in each. Returns the Newton
/// iterations.
#[inline(never)]
fn fixed_steps<D: Dae, const N: usize, const K: usize, const M: usize>(
    euler: &mut FixedEuler<D, N, K>,
    trajs: &[PreparedSmoothstep; M],
    orders: &[usize; M],
) -> Result<usize, String> {
    let mut iterations = 0;
    for _ in 0..STEPS {
        let stats = euler
            .step_with(black_box(DT), |t, out| fill_known(trajs, orders, t, out))
            .map_err(|e| e.to_string())?;
        iterations += stats.iterations;
    }
    Ok(iterations)
}

impl<D: Dae + Clone, const N: usize, const K: usize, const M: usize> Case
    for FixedCase<D, N, K, M>
{
    fn name(&self) -> &str {
        &self.case.name
    }

    fn run(&mut self) -> Result<Run, String> {
        let c = &mut self.case;
        let mut dae = c.dae.clone();
        let start = Instant::now();
        c.initial_values(&mut dae)?;
        let init_ns = start.elapsed().as_nanos() as f64;
        let w0: [f64; N] = c.w[..]
            .try_into()
            .map_err(|_| "N is not the model's size")?;
        let mut euler = FixedEuler::<D, N, K>::new(
            dae,
            Method::ImplicitEuler,
            NewtonOptions::default(),
            0.0,
            w0,
        )
        .map_err(|e| e.to_string())?;
        let (Ok(trajs), Ok(orders)) = (
            <&[PreparedSmoothstep; M]>::try_from(&c.trajs[..]),
            <&[usize; M]>::try_from(&c.orders[..]),
        ) else {
            return Err("M is not the number of references".into());
        };
        let start = Instant::now();
        let iterations = fixed_steps(&mut euler, trajs, orders)?;
        let elapsed = start.elapsed().as_nanos() as f64;
        black_box(euler.state());
        c.w_end.copy_from_slice(euler.state());
        Ok(Run {
            init_ns,
            step_ns: elapsed / STEPS as f64,
            iterations,
            sparse_lu: false,
        })
    }

    fn parts(&mut self) -> Option<(f64, f64)> {
        self.case.parts()
    }
}

/// A case that could not be set up (e.g. a tape that failed to build).
struct Broken {
    name: String,
    error: String,
}

impl Case for Broken {
    fn name(&self) -> &str {
        &self.name
    }
    fn run(&mut self) -> Result<Run, String> {
        Err(self.error.clone())
    }
}

/// The summary of one case.
#[derive(Debug, Clone)]
struct Stats {
    name: String,
    ns_per_step: f64,
    min: f64,
    max: f64,
    init_ns: f64,
    iters_per_step: f64,
    residual_ns: f64,
    reference_ns: f64,
    sparse_lu: bool,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Warm up every case, then time `reps` rounds, each of one run of every case: the
/// repetitions of a case are spread over the whole measurement, so a disturbance of the
/// machine (other builds on 2 cores) spoils a few repetitions of many cases, which the median
/// discards, rather than all repetitions of one case.
fn measure(cases: &mut [Box<dyn Case>], reps: usize) -> Vec<Result<Stats, String>> {
    let mut failed: Vec<Option<String>> = vec![None; cases.len()];
    for (c, fail) in cases.iter_mut().zip(failed.iter_mut()) {
        for _ in 0..WARMUP {
            if let Err(e) = c.run() {
                *fail = Some(e);
                break;
            }
        }
    }
    let mut runs: Vec<Vec<Run>> = vec![Vec::with_capacity(reps); cases.len()];
    for _ in 0..reps {
        for ((c, fail), r) in cases.iter_mut().zip(failed.iter_mut()).zip(runs.iter_mut()) {
            if fail.is_some() {
                continue;
            }
            match c.run() {
                Ok(run) => r.push(run),
                Err(e) => *fail = Some(e),
            }
        }
    }
    cases
        .iter_mut()
        .zip(failed)
        .zip(runs)
        .map(|((c, fail), runs)| {
            if let Some(e) = fail {
                return Err(e);
            }
            let mut step: Vec<f64> = runs.iter().map(|r| r.step_ns).collect();
            let mut init: Vec<f64> = runs.iter().map(|r| r.init_ns).collect();
            let iterations: usize = runs.iter().map(|r| r.iterations).sum();
            let ns_per_step = median(&mut step);
            let (residual_ns, reference_ns) = c.parts().unwrap_or((f64::NAN, f64::NAN));
            Ok(Stats {
                name: c.name().to_owned(),
                ns_per_step,
                min: step[0],
                max: step[step.len() - 1],
                init_ns: median(&mut init),
                iters_per_step: iterations as f64 / (runs.len() * STEPS) as f64,
                residual_ns,
                reference_ns,
                sparse_lu: runs.iter().all(|r| r.sparse_lu),
            })
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// The cases.
// ---------------------------------------------------------------------------------------

/// The run-time tape of `file` (with `consts` sizes and `params` overrides, exact constant
/// expressions) in formulation `kind`, as the CLI builds it (servo-cli/src/solve.rs).
fn tape(
    file: &str,
    consts: &[(&str, i64)],
    params: &[(&str, &str)],
    kind: FormulationKind,
) -> Result<TapeDae, String> {
    let src = source(file);
    let sizes: HashMap<String, i64> = consts.iter().map(|(n, v)| (n.to_string(), *v)).collect();
    let mut models = servo_model::compile_source(src, &sizes).map_err(|d| d.render(file, src))?;
    if models.len() != 1 {
        return Err(format!("{file}: expected one model"));
    }
    let model = models
        .remove(0)
        .with_parameters(params)
        .map_err(|e| format!("{file}: {e}"))?;
    servo_model::tape(&model, kind).map_err(|e| e.to_string())
}

/// One model and formulation: the generated type, the tape of the same file (built when the
/// case is wanted), and optional extra cases (the hand-written model).
struct Group {
    name: String,
    generated: Box<dyn Case>,
    tape: Box<dyn FnOnce() -> Result<TapeDae, String>>,
    trajs: Vec<Smoothstep>,
    guess: Option<fn(&str) -> f64>,
    extra: Vec<Box<dyn Case>>,
}

fn group<D: Dae + Clone + 'static>(
    name: &str,
    dae: D,
    traj: Smoothstep,
    tape_of: impl FnOnce() -> Result<TapeDae, String> + 'static,
) -> Group {
    group_with(name, dae, vec![traj], None, tape_of)
}

/// [`group`] with a reference per output and a guess for the consistent initialization.
fn group_with<D: Dae + Clone + 'static>(
    name: &str,
    dae: D,
    trajs: Vec<Smoothstep>,
    guess: Option<fn(&str) -> f64>,
    tape_of: impl FnOnce() -> Result<TapeDae, String> + 'static,
) -> Group {
    Group {
        name: name.to_owned(),
        generated: Box::new(DaeCase::with(name, dae, trajs.clone(), guess)),
        tape: Box::new(tape_of),
        trajs,
        guess,
        extra: Vec::new(),
    }
}

fn smoothstep(z0: f64, z1: f64, tf: f64, s: usize) -> Smoothstep {
    Smoothstep::new(z0, z1, 0.0, tf, s).expect("a valid smoothstep")
}

/// The form and the suffix of its case name.
const FORMS: [(FormulationKind, &str); 3] = [
    (FormulationKind::Original, "original"),
    (FormulationKind::Projected, "projected"),
    (FormulationKind::Substituted, "substituted"),
];

/// Every group, in print order. The formulation types are chosen by a macro, since each
/// (model, formulation) is its own type.
fn groups() -> Vec<Group> {
    let mut out = Vec::new();
    // Mass-on-car, minimal coordinates (Table 2 defaults), 0.5 → 2.5 m in 10 s, s = 4.
    let moc = smoothstep(0.5, 2.5, 10.0, 4);
    let p = MassOnCar::default();
    for (kind, form) in FORMS {
        let name = format!("mass_on_car/{form}");
        let t = move || tape("mass_on_car.servo", &[], &[], kind);
        let mut g = match kind {
            FormulationKind::Original => group(&name, p.original(), moc, t),
            FormulationKind::Projected => group(&name, p.projected(), moc, t),
            _ => group(&name, p.substituted(), moc, t),
        };
        if kind == FormulationKind::Original {
            g.extra.push(Box::new(DaeCase::new(
                format!("{name}/hand"),
                HandMassOnCar::<false>::table2(),
                moc,
            )));
            g.extra.push(Box::new(DaeCase::new(
                format!("{name}/hand_cos"),
                HandMassOnCar::<true>::table2(),
                moc,
            )));
            g.extra.push(Box::new(HandSolver::<false> {
                name: format!("{name}/hand_solver"),
                w_end: [0.0; 5],
                reference: None,
            }));
            g.extra.push(Box::new(HandSolver::<false> {
                name: format!("{name}/hand_solver/servo_reference"),
                w_end: [0.0; 5],
                reference: Some(moc.prepare()),
            }));
            g.extra.push(Box::new(HandSolver::<true> {
                name: format!("{name}/hand_solver/reciprocal_pivots"),
                w_end: [0.0; 5],
                reference: None,
            }));
            g.extra.push(Box::new(FixedCase::<
                _,
                { models::MassOnCarOriginal::N },
                { models::MassOnCarOriginal::KNOWN },
                { models::MassOnCarOriginal::REFERENCE_ORDERS.len() },
            >::new(
                format!("{name}/fixed"),
                p.original(),
                vec![moc],
                None,
            )));
        }
        out.push(g);
    }
    // Redundant coordinates: original and substituted (projection does not apply with a
    // geometric constraint).
    let p = MassOnCarRedundant::default();
    for (kind, form) in [FORMS[0], FORMS[2]] {
        let name = format!("mass_on_car_redundant/{form}");
        let t = move || tape("mass_on_car_redundant.servo", &[], &[], kind);
        out.push(match kind {
            FormulationKind::Original => group(&name, p.original(), moc, t),
            _ => group(&name, p.substituted(), moc, t),
        });
    }
    // Extended mass-on-car, alpha = pi/4, d1 = d2 = 1; 1 → 4 m in 15 s, s = 3.
    let ext = smoothstep(1.0, 4.0, 15.0, 3);
    let p = MassOnCarExtended {
        alpha: FRAC_PI_4,
        d1: 1.0,
        d2: 1.0,
        ..MassOnCarExtended::default()
    };
    for (kind, form) in FORMS {
        let name = format!("mass_on_car_extended/{form}");
        let params = [("alpha", "pi/4"), ("d1", "1"), ("d2", "1")];
        let t = move || tape("mass_on_car_extended.servo", &[], &params, kind);
        out.push(match kind {
            FormulationKind::Original => group(&name, p.original(), ext, t),
            FormulationKind::Projected => group(&name, p.projected(), ext, t),
            _ => group(&name, p.substituted(), ext, t),
        });
    }
    // The chain (output at the first mass), 0 → 2 m in 15 s, s = 2f (the relative degree).
    macro_rules! sized {
        ($out:ident, $prefix:literal, $file:literal, $f:literal, $s:expr, $ty:ty) => {{
            let traj = smoothstep(0.0, 2.0, 15.0, $s);
            let p = <$ty>::default();
            for (kind, form) in FORMS {
                let name = format!("{}_f{}/{form}", $prefix, $f);
                let t = move || tape($file, &[("f", $f)], &[], kind);
                $out.push(match kind {
                    FormulationKind::Original => group(&name, p.original(), traj, t),
                    FormulationKind::Projected => group(&name, p.projected(), traj, t),
                    _ => group(&name, p.substituted(), traj, t),
                });
            }
        }};
    }
    sized!(out, "chain", "chain.servo", 2, 4, Chain);
    sized!(out, "chain", "chain.servo", 4, 8, ChainF4);
    // The collocated chain, 0 → 2 m in 15 s, s = 2 (r = 2 for every f).
    macro_rules! collocated {
        ($f:literal, $ty:ty) => {
            sized!(
                out,
                "chain_collocated",
                "chain_collocated.servo",
                $f,
                2,
                $ty
            )
        };
    }
    collocated!(2, ChainCollocated);
    collocated!(4, ChainCollocatedF4);
    collocated!(8, ChainCollocatedF8);
    collocated!(16, ChainCollocatedF16);
    #[cfg(not(debug_assertions))]
    {
        collocated!(32, ChainCollocatedF32);
        collocated!(64, ChainCollocatedF64);
    }
    #[cfg(debug_assertions)]
    eprintln!("# chain_collocated f = 32, 64: only in --release builds");
    // The crane (nonlinear, a geometric constraint): the load (0, −4) → (1, −3) m in 6 s,
    // s = 6 (servo_seed's SLOW motion), the consistent initialization from the hanging rope.
    let trajs = crane::SLOW.trajectories().to_vec();
    let guess = Some(crane::initial_guess as fn(&str) -> f64);
    let p = Crane::default();
    for (kind, form) in [FORMS[0], FORMS[2]] {
        let name = format!("crane/{form}");
        let t = move || tape("crane.servo", &[], &[], kind);
        let mut g = match kind {
            FormulationKind::Original => group_with(&name, p.original(), trajs.clone(), guess, t),
            _ => group_with(&name, p.substituted(), trajs.clone(), guess, t),
        };
        let fixed = format!("{name}/fixed");
        g.extra.push(match kind {
            FormulationKind::Original => Box::new(FixedCase::<
                _,
                { models::CraneOriginal::N },
                { models::CraneOriginal::KNOWN },
                { models::CraneOriginal::REFERENCE_ORDERS.len() },
            >::new(
                fixed, p.original(), trajs.clone(), guess
            )),
            _ => Box::new(FixedCase::<
                _,
                { models::CraneSubstituted::N },
                { models::CraneSubstituted::KNOWN },
                { models::CraneSubstituted::REFERENCE_ORDERS.len() },
            >::new(
                fixed, p.substituted(), trajs.clone(), guess
            )),
        });
        out.push(g);
    }
    // The two-link arm with a passive spring joint (written with bodies), its driven joint
    // 0.3 → 1.3 rad in 2 s (s = 4), projected: nonlinear, its Jacobians evaluated and
    // factored at every iteration.
    let arm = vec![smoothstep(0.3, 1.3, 2.0, 4)];
    let p = PassiveArmJoint::default();
    let t = move || {
        tape(
            "passive_arm_joint.servo",
            &[],
            &[],
            FormulationKind::Projected,
        )
    };
    let mut g = group_with("arm/projected", p.projected(), arm.clone(), None, t);
    g.extra.push(Box::new(FixedCase::<
        _,
        { PassiveArmJointProjected::N },
        { PassiveArmJointProjected::KNOWN },
        { PassiveArmJointProjected::REFERENCE_ORDERS.len() },
    >::new(
        "arm/projected/fixed", p.projected(), arm, None
    )));
    out.push(g);
    out
}

/// Least-squares slope of ln y against ln x.
fn loglog_slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x.ln(), b + y.ln()));
    let (mx, my) = (sx / n, sy / n);
    let (mut num, mut den) = (0.0, 0.0);
    for (x, y) in points {
        num += (x.ln() - mx) * (y.ln() - my);
        den += (x.ln() - mx) * (x.ln() - mx);
    }
    num / den
}

fn main() {
    let mut reps = DEFAULT_REPS;
    let mut exact = false;
    let mut filters: Vec<String> = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--exact" {
            exact = true;
        } else if a == "--reps" {
            reps = match args.next().and_then(|v| v.parse().ok()) {
                Some(r) if r >= 1 => r,
                _ => {
                    eprintln!("error: --reps takes a positive integer");
                    std::process::exit(2);
                }
            };
        } else {
            filters.push(a);
        }
    }
    let wanted = |name: &str| {
        filters.is_empty()
            || filters
                .iter()
                .any(|f| if exact { name == f } else { name.contains(f) })
    };

    eprintln!(
        "# {STEPS} implicit-Euler steps per run, dt = {DT}, Newton <= 10 iterations (tol 1e-10); \
         {WARMUP} warm-up runs, then {reps} rounds of one timed run of every case"
    );
    if wanted("mass_on_car/original/hand") {
        match check_hand() {
            Ok((at_points, after_run)) => eprintln!(
                "# check: hand-written vs generated mass_on_car/original: max |difference| of F \
                 and Jacobians at 20 points {at_points:.1e}, of the states after {STEPS} steps \
                 {after_run:.1e}"
            ),
            Err(e) => eprintln!("# check: hand-written vs generated failed: {e}"),
        }
    }

    if wanted("mass_on_car/original/hand_solver") {
        match check_hand_solver() {
            Ok(d) => eprintln!(
                "# check: hand_solver vs generated mass_on_car/original on the runtime: max \
                 |difference| of the states after {STEPS} steps {d:.1e}"
            ),
            Err(e) => eprintln!("# check: hand_solver vs generated failed: {e}"),
        }
    }

    // Every case first (the tapes are built here), then all of them measured together.
    let mut cases: Vec<Box<dyn Case>> = Vec::new();
    for g in groups() {
        let tape_name = format!("{}/tape", g.name);
        if wanted(&g.name) {
            cases.push(g.generated);
        }
        if wanted(&tape_name) {
            let start = Instant::now();
            match (g.tape)() {
                Ok(t) => {
                    eprintln!(
                        "# {tape_name}: formulated and built in {:.1} ms \
                         ({} residual and {} Jacobian instructions)",
                        start.elapsed().as_secs_f64() * 1e3,
                        t.residual.instrs.len(),
                        t.jacobian.instrs.len()
                    );
                    cases.push(Box::new(DaeCase::with(
                        tape_name.clone(),
                        t,
                        g.trajs.clone(),
                        g.guess,
                    )));
                }
                Err(e) => cases.push(Box::new(Broken {
                    name: tape_name.clone(),
                    error: format!("building the tape: {e}"),
                })),
            }
        }
        cases.extend(g.extra.into_iter().filter(|c| wanted(c.name())));
    }
    let names: Vec<String> = cases.iter().map(|c| c.name().to_owned()).collect();
    let mut results: Vec<Stats> = Vec::new();
    for (name, r) in names.iter().zip(measure(&mut cases, reps)) {
        match r {
            Ok(s) => {
                println!(
                    "{} ns_per_step={:.1} newton_iters_per_step={:.3}",
                    s.name, s.ns_per_step, s.iters_per_step
                );
                eprintln!(
                    "#   {}: min {:.1} max {:.1} ns/step; consistent initial values {:.0} ns; \
                     one residual {:.1} ns, one reference evaluation {:.1} ns; {} LU",
                    s.name,
                    s.min,
                    s.max,
                    s.init_ns,
                    s.residual_ns,
                    s.reference_ns,
                    if s.sparse_lu { "sparse" } else { "dense" }
                );
                results.push(s);
            }
            Err(e) => println!("{name} failed: {e}"),
        }
    }

    let get = |name: &str| results.iter().find(|s| s.name == name);
    if let (Some(g), Some(h)) = (
        get("mass_on_car/original"),
        get("mass_on_car/original/hand"),
    ) {
        println!(
            "mass_on_car/original generated/hand ratio={:.3}",
            g.ns_per_step / h.ns_per_step
        );
    }
    if let (Some(g), Some(h)) = (
        get("mass_on_car/original"),
        get("mass_on_car/original/hand_cos"),
    ) {
        println!(
            "mass_on_car/original generated/hand_cos ratio={:.3}",
            g.ns_per_step / h.ns_per_step
        );
    }
    if let (Some(g), Some(h)) = (
        get("mass_on_car/original"),
        get("mass_on_car/original/hand_solver"),
    ) {
        println!(
            "mass_on_car/original generated/hand_solver ratio={:.3}",
            g.ns_per_step / h.ns_per_step
        );
    }
    if let (Some(g), Some(h)) = (
        get("mass_on_car/original/fixed"),
        get("mass_on_car/original/hand_solver"),
    ) {
        println!(
            "mass_on_car/original fixed/hand_solver ratio={:.3}",
            g.ns_per_step / h.ns_per_step
        );
    }
    if let (Some(g), Some(h)) = (
        get("mass_on_car/original/fixed"),
        get("mass_on_car/original/hand_solver/servo_reference"),
    ) {
        println!(
            "mass_on_car/original fixed/hand_solver_servo_reference ratio={:.3}",
            g.ns_per_step / h.ns_per_step
        );
    }
    if let (Some(g), Some(h)) = (
        get("mass_on_car/original/fixed"),
        get("mass_on_car/original/hand_solver/reciprocal_pivots"),
    ) {
        println!(
            "mass_on_car/original fixed/hand_solver_reciprocal_pivots ratio={:.3}",
            g.ns_per_step / h.ns_per_step
        );
    }
    for (_, form) in FORMS {
        for suffix in ["", "/tape"] {
            let points: Vec<(f64, f64)> = [2, 4, 8, 16, 32, 64]
                .iter()
                .filter_map(|f| {
                    get(&format!("chain_collocated_f{f}/{form}{suffix}"))
                        .map(|s| (*f as f64, s.ns_per_step))
                })
                .collect();
            if points.len() >= 2 {
                let sizes: Vec<String> = points.iter().map(|(f, _)| f.to_string()).collect();
                if points.len() < 6 {
                    eprintln!(
                        "# chain_collocated/{form}{suffix}: slope over f = {} only",
                        sizes.join(", ")
                    );
                }
                println!(
                    "chain_collocated/{form}{suffix} slope={:.3}",
                    loglog_slope(&points)
                );
            }
        }
    }
}
