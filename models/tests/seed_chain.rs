//! Seed Sect. 4.3 (Table 5, Fig. 14): the undamped chain of f = 2, 3, 4 masses (m = 1 kg,
//! k = 5 N/m, d = 0), z_d from 0 to 2 m in 15 s (smoothstep with s = 2f, the relative degree),
//! solved by implicit Euler in the original, projected and substituted forms, against the
//! analytic inverse derived independently of the compiler by the recursive elimination of
//! Eqs. 4.70–4.73 (tests/support/chain_analytic.rs, shared with tests/chain_analytic.rs, which
//! checks it against 1/G(s) for f = 2 … 10, and tests/extended_chain.rs).
//!
//! The derivation. Mass i (1 ≤ i < f): m_i ẍ_i = −k_i (x_i − x_{i−1}) + k_{i+1} (x_{i+1} − x_i)
//! with x_0 ≡ 0 (k_1 is the wall spring); the last mass: m_f ẍ_f = −k_f (x_f − x_{f−1}) + F;
//! the output z = x_1. Solving the equation of mass i for x_{i+1} gives
//!   x_{i+1} = x_i + (m_i ẍ_i + k_i (x_i − x_{i−1})) / k_{i+1}
//! (Eq. 4.71 for i = 1), so by induction every x_i is a polynomial in D² applied to z; the last
//! equation gives F = m_f ẍ_f + k_f (x_f − x_{f−1}), a combination of z, z̈, …, z^(2f)
//! (Eq. 4.74 for f = 2). An operator is a coefficient vector `c`, `c[j]` multiplying z^(j)
//! (only even j occur).
//!
//! By hand, with equal m and k and a = m/k, the recursion gives
//!   f = 2: x_2 = 2 + a D²,                  F/k = 1 + 3a D² + a² D⁴,
//!   f = 3: x_3 = 3 + 4a D² + a² D⁴,         F/k = 1 + 6a D² + 5a² D⁴ + a³ D⁶,
//!   f = 4: x_4 = 4 + 10a D² + 6a² D⁴ + a³ D⁶, F/k = 1 + 10a D² + 15a² D⁴ + 7a³ D⁶ + a⁴ D⁸,
//! i.e. F/k = Σ_j C(f + j, 2j) a^j D^(2j); for f = 2 that is (m² s⁴ + 3km s² + k²)/k, the
//! denominator over the numerator of G(s) in Eq. 4.69 with m_i = m, k_i = k.
//!
//! What the seed reports and this test asserts (Fig. 14): first order for every form and f;
//! e_max ≈ 0.06 N for f = 4 at Δt = 0.1 in the original form; the projected and substituted
//! forms at least as accurate as the original at small steps and solvable wherever it is. The
//! instability at small steps is printed, not asserted: the original f = 4 form (index 9)
//! stops at Δt = 0.01 on its first step with a "singular Newton matrix" (κ ≈ 1e16), and at
//! Δt = 0.02 it still returns, but with a rounding-dominated e_max; the reduced f = 4 forms stop
//! at Δt = 0.005 the same way.
//!
//! Run with `cargo test -p models --test seed_chain -- --nocapture` for the e_max table.

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

#[path = "support/chain_analytic.rs"]
mod chain_analytic;

use std::collections::HashMap;
use std::time::Instant;

use chain_analytic::{
    apply, binomial, elimination, elimination_equal, poly_at, transfer_function_at,
};
use servo_model::FormulationKind;
use servo_runtime::tape::TapeDae;
use servo_runtime::{Dae, Method, Schedule, Smoothstep, Trajectory, integrate};

const M: f64 = 1.0;
const K: f64 = 5.0;
const T_END: f64 = 15.0;
const STEPS: [f64; 5] = [0.1, 0.05, 0.02, 0.01, 0.005];

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn analytic_inverse_matches_eq_4_74_the_hand_forms_and_the_transfer_function() {
    // Eq. 4.74 for f = 2 with distinct parameters (so that a swapped index shows):
    // F = m1 m2/k2 z⁗ + (k1 + k2) m2/k2 ẍ1 − k2 (x1 − x2), x2 from Eq. 4.71.
    let (m1, m2, k1, k2) = (1.3, 0.7, 4.0, 6.5);
    let inv = elimination(&[m1, m2], &[k1, k2]);
    let (x, force) = (inv.x, inv.force);
    for d in [[0.3, 0.0, -1.2, 0.0, 2.5], [1.7, 0.0, 0.4, 0.0, -0.9]] {
        let (z, zdd, z4) = (d[0], d[2], d[4]);
        let x2 = (m1 * zdd + (k1 + k2) * z) / k2; // Eq. 4.71
        assert!(close(apply(&x[1], &d, 0), x2, 1e-14), "x2 against Eq. 4.71");
        let eq_4_74 = m1 * m2 / k2 * z4 + (k1 + k2) * m2 / k2 * zdd - k2 * (z - x2);
        assert!(
            close(apply(&force, &d, 0), eq_4_74, 1e-14),
            "F against Eq. 4.74"
        );
    }
    // k2 F is the denominator of Eq. 4.69: m1 m2 s⁴ + (m1 k2 + m2 k1 + m2 k2) s² + k1 k2.
    let den = [k1 * k2, m1 * k2 + m2 * k1 + m2 * k2, m1 * m2];
    for j in 0..3 {
        assert!(
            close(k2 * force[2 * j], den[j], 1e-14),
            "Eq. 4.69, s^{}",
            2 * j
        );
    }

    // Equal parameters (Table 5): the hand forms of the module comment.
    let a = M / K;
    let inv = elimination_equal(2, M, K);
    let (x, force) = (inv.x, inv.force);
    assert_eq!(x[1].len(), 3);
    assert!(close(x[1][0], 2.0, 1e-15) && x[1][1] == 0.0 && close(x[1][2], a, 1e-15));
    let hand_f2 = [K * K, 3.0 * K * M, M * M]; // (m² s⁴ + 3km s² + k²) / k
    for j in 0..3 {
        assert!(
            close(force[2 * j], hand_f2[j] / K, 1e-15),
            "f = 2, s^{}",
            2 * j
        );
    }
    let hand_last = [
        vec![3.0, 4.0 * a, a * a],
        vec![4.0, 10.0 * a, 6.0 * a * a, a * a * a],
    ];
    for (f, last) in [(3usize, &hand_last[0]), (4, &hand_last[1])] {
        let inv = elimination_equal(f, M, K);
        let (x, force) = (inv.x, inv.force);
        assert_eq!(x[f - 1].len(), 2 * last.len() - 1);
        for j in 0..last.len() {
            assert!(
                close(x[f - 1][2 * j], last[j], 1e-14),
                "f = {f}: x_f, s^{}",
                2 * j
            );
        }
        assert_eq!(
            force.len(),
            2 * f + 1,
            "F has z … z^(2f): relative degree 2f"
        );
        for j in 0..=f {
            let hand = K * binomial((f + j) as u64, 2 * j as u64) as f64 * a.powi(j as i32);
            assert!(close(force[2 * j], hand, 1e-14), "f = {f}: F, s^{}", 2 * j);
        }
        // Statics: x_i = i z (mass 2 travels twice the distance of mass 1, Fig. 13).
        for (i, xi) in x.iter().enumerate() {
            assert!(close(xi[0], (i + 1) as f64, 1e-14));
        }
    }

    // F = G(s)⁻¹ z: the coefficient polynomial of F at s equals 1/G(s), for equal and for
    // distinct parameters.
    for f in 2..=4 {
        let distinct_m: Vec<f64> = (0..f).map(|i| 0.8 + 0.3 * i as f64).collect();
        let distinct_k: Vec<f64> = (0..f).map(|i| 6.0 - 0.7 * i as f64).collect();
        for (m, k) in [(vec![M; f], vec![K; f]), (distinct_m, distinct_k)] {
            let force = elimination(&m, &k).force;
            for s in [0.0, 0.4, 1.1, 2.7] {
                let g = transfer_function_at(&m, &k, s);
                assert!(
                    close(poly_at(&force, s), 1.0 / g, 1e-12),
                    "f = {f}, s = {s}: {} vs 1/G = {}",
                    poly_at(&force, s),
                    1.0 / g
                );
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// The inverse model solved by implicit Euler.

/// The tape of the chain of `f` masses (models/chain.servo with `--const f=...`).
fn chain_tape(f: usize, kind: FormulationKind) -> TapeDae {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/chain.servo");
    let src = std::fs::read_to_string(path).unwrap();
    let consts: HashMap<String, i64> = [("f".to_string(), f as i64)].into();
    let mut models = servo_model::compile_source(&src, &consts)
        .unwrap_or_else(|d| panic!("{}", d.render(path, &src)));
    servo_model::tape(&models.remove(0), kind).unwrap()
}

/// A boxed formulation (generated or tape) behind one type, forwarding [`Dae`].
struct Dyn(Box<dyn Dae>);

impl Dae for Dyn {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn known_len(&self) -> usize {
        self.0.known_len()
    }
    fn kind(&self) -> servo_runtime::FormulationKind {
        self.0.kind()
    }
    fn differential(&self) -> &[bool] {
        self.0.differential()
    }
    fn unknown_name(&self, i: usize) -> &str {
        self.0.unknown_name(i)
    }
    fn reference_orders(&self) -> &[usize] {
        self.0.reference_orders()
    }
    fn jacobian_is_constant(&self) -> bool {
        self.0.jacobian_is_constant()
    }
    fn sparsity(&self) -> servo_runtime::Sparsity<'_> {
        self.0.sparsity()
    }
    fn residual(&mut self, t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]) {
        self.0.residual(t, w, wdot, k, f)
    }
    fn jacobians(
        &mut self,
        t: f64,
        w: &[f64],
        wdot: &[f64],
        k: &[f64],
        dw: &mut [f64],
        dwdot: &mut [f64],
    ) {
        self.0.jacobians(t, w, wdot, k, dw, dwdot)
    }
}

fn boxed(f: usize, kind: FormulationKind) -> Dyn {
    Dyn(if f == 2 {
        // The generated code (the macro on models/chain.servo, f = 2).
        let p = models::Chain::default();
        match kind {
            FormulationKind::Original => Box::new(p.original()),
            FormulationKind::Projected => Box::new(p.projected()),
            FormulationKind::Substituted => Box::new(p.substituted()),
            FormulationKind::Extended => Box::new(p.extended().expect("defaults")),
            FormulationKind::Forward => Box::new(p.forward()),
        }
    } else {
        Box::new(chain_tape(f, kind))
    })
}

/// The outcome of one solve.
#[derive(Debug, Clone)]
enum Run {
    /// e_max over the whole interval.
    Done(f64),
    /// A step failed (the seed's "unstable"): the message and e_max up to there.
    Failed(String, f64),
}

/// A run with the condition number κ_∞ of its Newton matrix.
struct Solved {
    run: Run,
    kappa: f64,
}

impl Solved {
    fn e_max(&self) -> f64 {
        self.run.e_max()
    }
}

impl Run {
    /// e_max, failures counting as infinitely inaccurate.
    fn e_max(&self) -> f64 {
        match self {
            Run::Done(e) => *e,
            Run::Failed(..) => f64::INFINITY,
        }
    }
}

/// e_max = max_t |F(t) − F_exact(t)| (Eq. 4.20) over the steps t_n = n Δt in (0, 15], and
/// κ_∞ of the Newton matrix at the consistent initial values.
fn solve(f: usize, kind: FormulationKind, dt: f64) -> Solved {
    let traj = Smoothstep::new(0.0, 2.0, 0.0, T_END, 2 * f).unwrap();
    let force = elimination_equal(f, M, K).force;
    let dae = boxed(f, kind);
    let kn = dae.known_len();
    let u = (0..dae.dimension())
        .find(|&i| dae.unknown_name(i) == "F")
        .expect("an unknown named F");
    let schedule = Schedule::until(Method::ImplicitEuler, 0.0, T_END, dt);
    let mut d = vec![0.0; 2 * f + 1];
    let (mut w0, mut worst, mut non_finite) = (Vec::new(), 0.0f64, None);
    let solved = integrate(
        dae,
        &schedule,
        |t, out| traj.derivatives(t, out),
        |it, stats| {
            if stats.is_none() {
                w0 = it.state().to_vec();
                return;
            }
            traj.derivatives(schedule.time(it.steps()), &mut d);
            let err = (it.state()[u] - apply(&force, &d, 0)).abs();
            if !err.is_finite() {
                non_finite.get_or_insert(it.steps());
            }
            worst = worst.max(err);
        },
    );
    let run = match (solved, non_finite) {
        (Err(e), _) if e.step() == Some(0) => panic!("statics: {e}"),
        (_, Some(i)) => Run::Failed(format!("non-finite F at step {i}"), worst),
        (Err(e), None) => Run::Failed(e.to_string(), worst),
        (Ok(()), None) => Run::Done(worst),
    };
    let mut k0 = vec![0.0; kn];
    traj.derivatives(0.0, &mut k0);
    let kappa = newton_condition(&mut boxed(f, kind), &w0, &k0, dt);
    Solved { run, kappa }
}

/// κ_∞ = ‖A‖_∞ ‖A⁻¹‖_∞ of the row-major n×n `a`, the inverse by Gauss–Jordan elimination with
/// partial pivoting and no singularity threshold (infinite if a pivot is exactly zero).
fn condition_inf(a: &[f64], n: usize) -> f64 {
    let norm = |m: &[f64]| {
        (0..n)
            .map(|r| (0..n).map(|c| m[r * n + c].abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let mut l = a.to_vec();
    let mut inv: Vec<f64> = (0..n * n)
        .map(|i| if i / n == i % n { 1.0 } else { 0.0 })
        .collect();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| l[i * n + c].abs().total_cmp(&l[j * n + c].abs()))
            .unwrap();
        if l[p * n + c] == 0.0 {
            return f64::INFINITY;
        }
        for q in 0..n {
            l.swap(c * n + q, p * n + q);
            inv.swap(c * n + q, p * n + q);
        }
        let d = l[c * n + c];
        for q in 0..n {
            l[c * n + q] /= d;
            inv[c * n + q] /= d;
        }
        for r in 0..n {
            if r != c {
                let f = l[r * n + c];
                for q in 0..n {
                    l[r * n + q] -= f * l[c * n + q];
                    inv[r * n + q] -= f * inv[c * n + q];
                }
            }
        }
    }
    norm(a) * norm(&inv)
}

/// κ_∞ of the implicit-Euler Newton matrix ∂F/∂w + (1/Δt) ∂F/∂ẇ at the initial state (the
/// chain is linear: the Jacobians are constant).
fn newton_condition(dae: &mut Dyn, w: &[f64], k: &[f64], dt: f64) -> f64 {
    let n = dae.dimension();
    let (mut dw, mut dwdot) = (vec![0.0; n * n], vec![0.0; n * n]);
    dae.jacobians(dt, w, &vec![0.0; n], k, &mut dw, &mut dwdot);
    let j: Vec<f64> = dw.iter().zip(&dwdot).map(|(a, b)| a + b / dt).collect();
    condition_inf(&j, n)
}

fn slope(e1: f64, e2: f64, dt1: f64, dt2: f64) -> f64 {
    (e1 / e2).ln() / (dt1 / dt2).ln()
}

fn print_table(
    title: &str,
    kinds: &[FormulationKind],
    table: &[Vec<Vec<Solved>>],
    cell: impl Fn(&Solved) -> String,
) {
    eprintln!("\n{title}");
    eprint!("{:>3} {:>12}", "f", "form");
    for dt in STEPS {
        eprint!(" {:>12}", format!("Δt = {dt}"));
    }
    eprintln!();
    for (fi, per_kind) in table.iter().enumerate() {
        for (ki, runs) in per_kind.iter().enumerate() {
            eprint!("{:>3} {:>12}", fi + 2, kinds[ki].as_str());
            for r in runs {
                eprint!(" {:>12}", cell(r));
            }
            eprintln!();
        }
    }
}

#[test]
fn implicit_euler_convergence_on_the_chain_fig_14() {
    let started = Instant::now();
    let kinds = [
        FormulationKind::Original,
        FormulationKind::Projected,
        FormulationKind::Substituted,
    ];
    // table[f − 2][kind][step]; the original form down to Δt = 0.01, the reduced ones to 0.005.
    let mut table: Vec<Vec<Vec<Solved>>> = Vec::new();
    for f in 2..=4 {
        let mut per_kind = Vec::new();
        for kind in kinds {
            let runs: Vec<Solved> = STEPS
                .iter()
                .filter(|&&dt| kind != FormulationKind::Original || dt >= 0.01)
                .map(|&dt| solve(f, kind, dt))
                .collect();
            per_kind.push(runs);
        }
        table.push(per_kind);
    }

    print_table(
        "seed Fig. 14: e_max = max_t |F − F_exact| [N], implicit Euler, 0 ≤ t ≤ 15 s",
        &kinds,
        &table,
        |r| match &r.run {
            Run::Done(e) => format!("{e:.3e}"),
            Run::Failed(..) => "failed".into(),
        },
    );
    print_table(
        "condition number κ_∞ of the Newton matrix ∂F/∂w + ∂F/∂ẇ/Δt (cf. seed Fig. 15)",
        &kinds,
        &table,
        |r| format!("{:.1e}", r.kappa),
    );
    for (fi, per_kind) in table.iter().enumerate() {
        for (ki, runs) in per_kind.iter().enumerate() {
            for (si, r) in runs.iter().enumerate() {
                if let Run::Failed(msg, before) = &r.run {
                    eprintln!(
                        "failed: f = {}, {}, Δt = {}: {msg} (e_max before: {before:.3e}, κ_∞ = {:.1e})",
                        fi + 2,
                        kinds[ki].as_str(),
                        STEPS[si],
                        r.kappa
                    );
                }
            }
        }
    }
    eprintln!("fitted slopes log(e1/e2)/log(Δt1/Δt2) between consecutive Δt:");
    let slopes = |runs: &[Solved]| -> Vec<f64> {
        (1..runs.len())
            .map(|i| slope(runs[i - 1].e_max(), runs[i].e_max(), STEPS[i - 1], STEPS[i]))
            .collect()
    };
    for (fi, per_kind) in table.iter().enumerate() {
        for (ki, runs) in per_kind.iter().enumerate() {
            let s: Vec<String> = slopes(runs).iter().map(|s| format!("{s:.2}")).collect();
            eprintln!(
                "  f = {}, {:>11}: {}",
                fi + 2,
                kinds[ki].as_str(),
                s.join("  ")
            );
        }
    }
    let e_f4 = table[2][0][0].e_max();
    eprintln!("f = 4, original, Δt = 0.1: e_max = {e_f4:.4} N (seed: ≈ 0.06 N)");

    // First order where truncation dominates: the two largest steps, every form and f.
    for (fi, per_kind) in table.iter().enumerate() {
        for (ki, runs) in per_kind.iter().enumerate() {
            let s = slopes(runs)[0];
            assert!(
                (0.8..=1.2).contains(&s),
                "f = {}, {}: slope {s} between Δt = 0.1 and 0.05",
                fi + 2,
                kinds[ki].as_str()
            );
        }
    }
    // Where the table shows no rounding at all (f = 2 in every form, f = 3 reduced): first
    // order over the whole range.
    for (fi, ki) in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2)] {
        for s in slopes(&table[fi][ki]) {
            assert!(
                (0.8..=1.2).contains(&s),
                "f = {}, {}: slopes {:?}",
                fi + 2,
                kinds[ki].as_str(),
                slopes(&table[fi][ki])
            );
        }
    }
    // The seed's f = 4 value at Δt = 0.1 (≈ 0.06 N), within a factor 3.
    assert!(
        (0.02..=0.18).contains(&e_f4),
        "f = 4, original, Δt = 0.1: e_max = {e_f4}"
    );
    // Fig. 14's message: the reduced forms are at least as accurate as the original at the
    // small steps (0.02 and 0.01, the smallest the original is run at; a failed original counts
    // as infinitely inaccurate), and they solve every step size the original solves.
    for (fi, per_kind) in table.iter().enumerate() {
        for si in [2, 3] {
            let orig = per_kind[0][si].e_max();
            for ki in [1, 2] {
                let red = per_kind[ki][si].e_max();
                assert!(
                    red <= orig,
                    "f = {}, Δt = {}: {} {red:e} > original {orig:e}",
                    fi + 2,
                    STEPS[si],
                    kinds[ki].as_str()
                );
            }
        }
        for si in 0..per_kind[0].len() {
            if let Run::Done(_) = per_kind[0][si].run {
                for ki in [1, 2] {
                    assert!(
                        matches!(per_kind[ki][si].run, Run::Done(_)),
                        "f = {}, Δt = {}: the original solves, {} fails",
                        fi + 2,
                        STEPS[si],
                        kinds[ki].as_str()
                    );
                }
            }
        }
    }
    eprintln!("elapsed {:.2?}", started.elapsed());
}
