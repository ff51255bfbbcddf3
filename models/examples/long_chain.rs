//! Issue 16 (long chains): the extended form of the undamped f-mass chain, f from the
//! command line, at Δt = 0.01 against the exact elimination (servo-seed, Eq. 4.74).
//!
//! `cargo run --release -p models --example long_chain -- 8 11 12 16 20 24 32`
//! prints per f: compile time, refusal, relative e_max of F (implicit Euler and BDF5), the
//! largest κ₂ of the Newton matrix, and the magnitude of the reference's terms.

use std::collections::HashMap;
use std::time::Instant;

use servo_model::FormulationKind;
use servo_runtime::tape::TapeDae;
use servo_runtime::{Dae, Method, Schedule, Trajectory, integrate};
use servo_seed::experiments::CHAIN;
use servo_seed::experiments::chain::{T_END, reference};

fn run(
    dae: TapeDae,
    r: &servo_seed::references::chain::Reference,
    method: Method,
    dt: f64,
    cond: bool,
) -> (f64, f64, f64, String) {
    let n = dae.dimension();
    let u = (0..n).find(|&i| dae.unknown_name(i) == "F").unwrap();
    let schedule = Schedule::until(method, 0.0, T_END, dt);
    let (mut e_abs, mut f_max, mut kappa) = (0.0f64, 0.0f64, 0.0f64);
    let mut nm = vec![0.0; n * n];
    let traj = r.traj;
    let solved = integrate(
        dae,
        &schedule,
        |t, out| traj.derivatives(t, out),
        |it, stats| {
            let fe = r.force_at(schedule.time(it.steps()));
            let e = (it.state()[u] - fe).abs();
            e_abs = if e.is_finite() {
                e_abs.max(e)
            } else {
                f64::INFINITY
            };
            f_max = f_max.max(fe.abs());
            if cond && stats.is_some() && it.steps() % 100 == 50 && it.newton_matrix(&mut nm) {
                let m = nalgebra::DMatrix::from_row_slice(n, n, &nm);
                let sv = m.singular_values();
                let (a, b) = sv
                    .iter()
                    .fold((0.0f64, f64::INFINITY), |(a, b), v| (a.max(*v), b.min(*v)));
                kappa = kappa.max(a / b);
            }
        },
    );
    let msg = match solved {
        Ok(()) => String::new(),
        Err(e) => e.to_string(),
    };
    (e_abs / f_max, f_max, kappa, msg)
}

fn main() {
    let fs: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let cond = std::env::var("COND").is_ok();
    println!(
        "{:>3} {:>9} {:>5} {:>12} {:>12} {:>10} {:>10} {:>10}",
        "f", "compile", "N", "e_IE", "e_BDF5", "max|F|", "κ(BDF5)", "terms/max|F|"
    );
    for f in fs {
        let r = reference(f);
        // The size of the largest term c_j z_d^(j) of the reference relative to max|F|.
        let mut term = 0.0f64;
        for i in 0..=1500 {
            let d = r.derivatives(i as f64 * 0.01);
            for (c, z) in r.force.iter().zip(&d) {
                term = term.max((c * z).abs());
            }
        }
        extras(f, &r);
        if let Ok(ss) = std::env::var("DERIVS") {
            let ss: usize = ss.parse().unwrap();
            let p = servo_runtime::Smoothstep {
                z0: 0.0,
                z1: 1.0,
                t0: 0.0,
                tf: 1.0,
                s: ss,
            };
            for j in 0..=2 * ss + 1 {
                println!("D {j} {:e}", p.polynomial_derivative(0.3, j));
            }
            return;
        }
        let consts: HashMap<String, i64> = [("f".to_string(), f as i64)].into();
        let t0 = Instant::now();
        let mut models = servo_model::compile_source(CHAIN.source, &consts).unwrap();
        let tape = servo_model::tape(&models.remove(0), FormulationKind::Extended);
        let build = t0.elapsed();
        let tape = match tape {
            Ok(t) => t,
            Err(e) => {
                println!("{f:>3} {build:>9.2?} refused: {e}");
                continue;
            }
        };
        let n = tape.dimension();
        let (e1, _, _, m1) = run(tape.clone(), &r, Method::ImplicitEuler, 0.01, false);
        let (e5, fm, k5, m5) = run(tape.clone(), &r, Method::Bdf(5), 0.01, cond);
        println!(
            "{f:>3} {build:>9.2?} {n:>5} {e1:>12.3e} {e5:>12.3e} {fm:>10.4} {k5:>10.3e} {:>10.3e} {m1} {m5}",
            term / fm
        );
    }
}

/// `EXACT_CSV=dir`: write the exact inverse of each f as a solve-style CSV (for `servo
/// simulate`, the forward check's own floor); `DERIVS=s`: print p_s^(j)(0.3) for j ≤ 2s + 1.
#[allow(dead_code)]
fn extras(f: usize, r: &servo_seed::references::chain::Reference) {
    if let Ok(dir) = std::env::var("EXACT_CSV") {
        use std::fmt::Write as _;
        let mut s = String::from("t");
        for i in 1..=f {
            write!(s, ",x[{i}]").unwrap();
        }
        for i in 1..=f {
            write!(s, ",der(x[{i}])").unwrap();
        }
        s.push_str(",F\n");
        let per: usize = std::env::var("PER")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1);
        for n in 0..=1500 * per {
            let t = n as f64 * 0.01 / per as f64;
            let a = r.at(t);
            write!(s, "{t}").unwrap();
            for x in a.x.iter().chain(&a.v) {
                write!(s, ",{x:e}").unwrap();
            }
            writeln!(s, ",{:e}", a.force).unwrap();
        }
        std::fs::write(format!("{dir}/exact_f{f}.csv"), s).unwrap();
    }
}
