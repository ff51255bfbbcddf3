//! Measured convergence orders of every fixed-step method on every formulation of the
//! mass-on-car (flat case, seed Table 2, z_d 0.5 → 2.5 m in 10 s, smoothstep s = 6 so the
//! reference stays smooth for the higher-order methods), against the analytic input of
//! Eq. 4.7. Prints e_max per step size and the fitted slope between the two smallest steps:
//!
//! `cargo run --release -p models --example orders`
use models::MassOnCar;
use servo_runtime::{
    Buffers, Dae, Integrator, Method, NewtonOptions, Smoothstep, Trajectory,
    consistent_initial_values,
};

fn e_max<D: Dae>(
    mut dae: D,
    method: Method,
    order: usize,
    u: usize,
    dt: f64,
    skip: f64,
) -> Result<f64, String> {
    let traj = Smoothstep::new(0.5, 2.5, 0.0, 10.0, 6).map_err(|e| e.to_string())?;
    let n = dae.dimension();
    let mut real = vec![0.0; Buffers::real_len(n, order + 1)];
    let mut piv = vec![0; Buffers::pivots_len(n)];
    let mut k = vec![0.0; order + 1];
    traj.derivatives(0.0, &mut k);
    let mut w = vec![0.0; n];
    let opts = NewtonOptions::default();
    consistent_initial_values(
        &mut dae,
        0.0,
        &k,
        &mut w,
        &mut Buffers {
            real: &mut real,
            pivots: &mut piv,
        },
        opts,
    )
    .map_err(|e| e.to_string())?;
    let mut it = Integrator::new(
        dae,
        method,
        opts,
        0.0,
        &w,
        Buffers {
            real: &mut real,
            pivots: &mut piv,
        },
    )
    .map_err(|e| e.to_string())?;
    let steps = (10.0 / dt).round() as usize;
    let mut worst: f64 = 0.0;
    let mut d = [0.0; 5];
    for i in 1..=steps {
        it.step_with(dt, |t, out| traj.derivatives(t, out))
            .map_err(|e| e.to_string())?;
        traj.derivatives(i as f64 * dt, &mut d);
        let exact = 2.0 * d[2] + d[4] / 5.0;
        if i as f64 * dt >= skip {
            worst = worst.max((it.state()[u] - exact).abs());
        }
    }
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
        for (form, order, u) in [
            ("original", 0, 4),
            ("projected", 2, 4),
            ("substituted", 2, 2),
        ] {
            for (name, m) in methods {
                let errs: Vec<Result<f64, String>> = dts
                    .iter()
                    .map(|dt| match form {
                        "original" => e_max(p.original(), m, order, u, *dt, skip),
                        "projected" => e_max(p.projected(), m, order, u, *dt, skip),
                        _ => e_max(p.substituted(), m, order, u, *dt, skip),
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
