//! Implicit Euler on the generated mass-on-car, flat case (seed Table 2: m1 = m2 = 1, k = 5,
//! d = 0, alpha = 0; z_d from 0.5 to 2.5 m in 10 s, smoothstep with s = 4 = r: the Sect. 4.1
//! experiment of `servo_seed::experiments::mass_on_car`), against the analytic inverse
//! F = (m1 + m2) z̈_d + (m1 m2 / k) z_d⁽⁴⁾ (Eq. 4.7, `servo_seed::references::mass_on_car`).

use models::*;
use servo_runtime::{
    Buffers, Dae, Integrator, Method, NewtonOptions, Trajectory, consistent_initial_values,
};
use servo_seed::experiments::mass_on_car::{T_END, exact_input, trajectory};

/// e_max of the input over [0, 10] for `dae` with `order` reference derivatives in k and the
/// input at unknown index `u`.
fn e_max<D: Dae>(mut dae: D, order: usize, u: usize, dt: f64) -> f64 {
    let traj = trajectory();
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
    .expect("initial values");
    let mut it = Integrator::new(
        dae,
        Method::ImplicitEuler,
        opts,
        0.0,
        &w,
        Buffers {
            real: &mut real,
            pivots: &mut piv,
        },
    )
    .unwrap();
    let steps = (T_END / dt).round() as usize;
    let mut worst: f64 = 0.0;
    for i in 1..=steps {
        let t = i as f64 * dt;
        traj.derivatives(t, &mut k);
        it.step(dt, &k).unwrap_or_else(|e| panic!("dt = {dt}: {e}"));
        worst = worst.max((it.state()[u] - exact_input(&traj, t)).abs());
    }
    worst
}

fn slope(e1: f64, e2: f64, dt1: f64, dt2: f64) -> f64 {
    (e1 / e2).ln() / (dt1 / dt2).ln()
}

#[test]
fn implicit_euler_is_first_order_on_every_formulation() {
    let p = MassOnCar::default();
    // (name, e_max at dt = 0.04, 0.02, 0.01)
    let mut rows = Vec::new();
    for dt in [0.04, 0.02, 0.01] {
        rows.push((
            dt,
            e_max(p.original(), 0, 4, dt),
            e_max(p.projected(), 2, 4, dt),
            e_max(p.substituted(), 2, 2, dt),
        ));
    }
    for r in &rows {
        eprintln!(
            "dt = {:5}: original {:.3e}  projected {:.3e}  substituted {:.3e}",
            r.0, r.1, r.2, r.3
        );
    }
    for (which, pick) in [("original", 1), ("projected", 2), ("substituted", 3)] {
        let e: Vec<f64> = rows.iter().map(|r| [r.1, r.2, r.3][pick - 1]).collect();
        let s = slope(e[0], e[1], 0.04, 0.02);
        assert!(
            (0.9..=1.1).contains(&s),
            "{which}: slope {s} between dt = 0.04 and 0.02 ({e:?})"
        );
    }
}

/// The reduced forms stay first order down to Δt = 0.001 (seed Fig. 5: "stable numerical
/// results up to a step size Δt = 0.001 s due to index reduction").
#[test]
fn reduced_forms_stay_first_order_down_to_a_millisecond() {
    let p = MassOnCar::default();
    for (which, e2, e1) in [
        (
            "projected",
            e_max(p.projected(), 2, 4, 0.002),
            e_max(p.projected(), 2, 4, 0.001),
        ),
        (
            "substituted",
            e_max(p.substituted(), 2, 2, 0.002),
            e_max(p.substituted(), 2, 2, 0.001),
        ),
    ] {
        let s = slope(e2, e1, 0.002, 0.001);
        assert!(
            (0.9..=1.1).contains(&s),
            "{which}: slope {s} between dt = 0.002 and 0.001 ({e2:e}, {e1:e})"
        );
    }
}
