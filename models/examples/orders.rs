//! Measured convergence orders of every fixed-step method on every formulation of the
//! mass-on-car (flat case, seed Table 2, z_d 0.5 → 2.5 m in 10 s, smoothstep s = 6 so the
//! reference stays smooth for the higher-order methods), against the analytic input of
//! Eq. 4.7. Prints e_max per step size and the fitted slope between the two smallest steps:
//!
//! `cargo run --release -p models --example orders`
use models::MassOnCar;
use servo_runtime::{Dae, Method, Schedule, integrate};
use servo_seed::experiments::mass_on_car::{T_END, exact_input, higher_order_trajectory};

fn e_max<D: Dae>(dae: D, method: Method, u: usize, dt: f64, skip: f64) -> Result<f64, String> {
    let traj = higher_order_trajectory();
    let schedule = Schedule::until(method, 0.0, T_END, dt);
    let mut worst: f64 = 0.0;
    integrate(
        dae,
        &schedule,
        |t, out| servo_runtime::Trajectory::derivatives(&traj, t, out),
        |it, stats| {
            let t = schedule.time(it.steps());
            if stats.is_some() && t >= skip {
                worst = worst.max((it.state()[u] - exact_input(&traj, t)).abs());
            }
        },
    )
    .map_err(|e| e.to_string())?;
    Ok(worst)
}

fn main() {
    let p = MassOnCar::default();
    let dts = [0.08, 0.04, 0.02, 0.01];
    let methods = [
        ("implicit-euler", Method::ImplicitEuler),
        ("bdf2", Method::Bdf(2)),
        ("bdf3", Method::Bdf(3)),
        ("bdf4", Method::Bdf(4)),
        ("bdf5", Method::Bdf(5)),
        ("radau3", Method::RadauIIA(2)),
        ("radau5", Method::RadauIIA(3)),
    ];
    for skip in [0.0, 1.0] {
        println!(
            "mass-on-car, flat case: e_max of F [N] against Eq. 4.7 over t >= {skip} s (dt = {dts:?})"
        );
        // (form, index of the input F among its unknowns)
        for (form, u) in [("original", 4), ("projected", 4), ("substituted", 2)] {
            for (name, m) in methods {
                let errs: Vec<Result<f64, String>> = dts
                    .iter()
                    .map(|dt| match form {
                        "original" => e_max(p.original(), m, u, *dt, skip),
                        "projected" => e_max(p.projected(), m, u, *dt, skip),
                        _ => e_max(p.substituted(), m, u, *dt, skip),
                    })
                    .collect();
                let text: Vec<String> = errs
                    .iter()
                    .map(|e| match e {
                        Ok(v) => format!("{v:.2e}"),
                        Err(_) => "failed".into(),
                    })
                    .collect();
                let slope = match (&errs[errs.len() - 2], &errs[errs.len() - 1]) {
                    (Ok(a), Ok(b)) if *b > 0.0 => format!("{:.2}", (a / b).ln() / 2f64.ln()),
                    _ => "-".into(),
                };
                println!("{form:12} {name:15} {}  slope {slope}", text.join("  "));
            }
        }
    }
}
