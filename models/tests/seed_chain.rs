//! Seed Sect. 4.3 (Table 5, Fig. 14): the undamped chain of f = 2, 3, 4 masses (m = 1 kg,
//! k = 5 N/m, d = 0), z_d from 0 to 2 m in 15 s (smoothstep with s = 2f, the relative degree),
//! solved by implicit Euler in the original, projected and substituted forms, against the
//! analytic inverse of servo-seed (`servo_seed::experiments::chain::reference`: the recursive
//! elimination of Eqs. 4.70–4.73, derived independently of the compiler and checked against
//! Eq. 4.74 for f = 2, the hand forms for f = 3, 4 and 1/G(s) in seed/tests/chain.rs). The
//! experiment (masses, forms, step sizes) is `servo_seed::experiments::chain`'s Fig. 14, the
//! one `servo paper` runs.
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

use std::collections::HashMap;
use std::time::Instant;

use servo_model::FormulationKind;
use servo_runtime::tape::TapeDae;
use servo_runtime::{Dae, Method, Schedule, Trajectory, integrate};
use servo_seed::experiments::CHAIN;
use servo_seed::experiments::chain::{
    FIG_14_FORMULATIONS, FIG_14_MASSES, FIG_14_STEPS as STEPS, T_END, reference,
};
use servo_seed::poly::apply;

// ---------------------------------------------------------------------------------------
// The inverse model solved by implicit Euler.

/// The tape of the chain of `f` masses (models/chain.servo with `--const f=...`).
fn chain_tape(f: usize, kind: FormulationKind) -> TapeDae {
    let consts: HashMap<String, i64> = [("f".to_string(), f as i64)].into();
    let mut models = servo_model::compile_source(CHAIN.source, &consts)
        .unwrap_or_else(|d| panic!("{}", d.render(CHAIN.path, CHAIN.source)));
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
    let reference = reference(f);
    let (traj, force) = (reference.traj, &reference.force);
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
            let err = (it.state()[u] - apply(force, &d, 0)).abs();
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
            eprint!("{:>3} {:>12}", FIG_14_MASSES[fi], kinds[ki].as_str());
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
    let kinds = FIG_14_FORMULATIONS.map(|(kind, _)| kind);
    // table[f − 2][kind][step]; the original form down to Δt = 0.01, the reduced ones to 0.005.
    let mut table: Vec<Vec<Vec<Solved>>> = Vec::new();
    for f in FIG_14_MASSES {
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
                        FIG_14_MASSES[fi],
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
                FIG_14_MASSES[fi],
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
                FIG_14_MASSES[fi],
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
                FIG_14_MASSES[fi],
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
                    FIG_14_MASSES[fi],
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
                        FIG_14_MASSES[fi],
                        STEPS[si],
                        kinds[ki].as_str()
                    );
                }
            }
        }
    }
    eprintln!("elapsed {:.2?}", started.elapsed());
}
