//! The two-degree-of-freedom structure of seed Fig. 1 on the mass-on-car (Table 2, flat case):
//! servo-constraint feedforward `u_ffw` with its reference states `x_d` from the inverse model,
//! plus a linear state feedback (discrete LQR from the linearization, the Riccati equation
//! solved with nalgebra) on a simulated plant whose masses are 10 % too heavy and which starts
//! 5 cm off. Prints the tracking error of feedforward only, feedback only and both, and writes
//! `results/two_dof.svg`:
//!
//! `cargo run --release -p models --example two_dof`
use models::MassOnCar;
use nalgebra::{DMatrix, DVector};
use plotters::prelude::*;
use servo_runtime::{
    Buffers, Dae, Integrator, Method, NewtonOptions, Schedule, Smoothstep, Trajectory, integrate,
};

const DT: f64 = 0.01;
const T_END: f64 = 14.0;

fn main() -> Result<(), String> {
    let reference = Smoothstep::new(0.5, 2.5, 0.0, 10.0, 4).map_err(|e| e.to_string())?;
    let (xd, uffw) = inverse_model(&reference)?;
    let k = lqr_gain()?;
    println!("LQR gain K = {:?} (state x1, s1, v1, v_s)", k.as_slice());
    let cases = [
        ("feedforward only", true, false),
        ("feedback only", false, true),
        ("feedforward + feedback", true, true),
    ];
    let mut curves = Vec::new();
    for (name, ffw, fb) in cases {
        let err = closed_loop(&reference, &xd, &uffw, &k, ffw, fb)?;
        let max = err.iter().map(|(_, e)| e.abs()).fold(0.0, f64::max);
        let rms = (err.iter().map(|(_, e)| e * e).sum::<f64>() / err.len() as f64).sqrt();
        println!("{name:24} max |z - z_d| = {max:.4} m   rms = {rms:.4} m");
        curves.push((name, err));
    }
    plot(&curves)
}

/// u_ffw and x_d = (x1, s1, v1, v_s) at the control instants, from the projected form.
fn inverse_model(reference: &Smoothstep) -> Result<(Vec<[f64; 4]>, Vec<f64>), String> {
    let dae = MassOnCar::default().projected();
    let schedule = Schedule::until(Method::ImplicitEuler, 0.0, T_END, DT);
    let (mut xd, mut u) = (Vec::new(), Vec::new());
    integrate(
        dae,
        &schedule,
        |t, out| reference.derivatives(t, out),
        |it, _| {
            let s = it.state();
            xd.push([s[0], s[1], s[2], s[3]]);
            u.push(s[4]);
        },
    )
    .map_err(|e| e.to_string())?;
    Ok((xd, u))
}

/// The nominal linearization from the generated forward model, `F(w, ẇ, u) = 0` with
/// w = (x1, s1, v1, v_s): A = −(∂F/∂ẇ)⁻¹ ∂F/∂w, B = −(∂F/∂ẇ)⁻¹ ∂F/∂u (∂F/∂u by a central
/// difference; the model is linear, so it is exact up to rounding). Then discretized with the
/// control step and the discrete Riccati equation iterated to convergence.
fn lqr_gain() -> Result<DVector<f64>, String> {
    let mut fwd = MassOnCar::default().forward();
    let n = fwd.dimension();
    let (w, wd) = (vec![0.0; n], vec![0.0; n]);
    let (mut dw, mut dwd) = (vec![0.0; n * n], vec![0.0; n * n]);
    fwd.jacobians(0.0, &w, &wd, &[0.0], &mut dw, &mut dwd);
    let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
    fwd.residual(0.0, &w, &wd, &[1e-3], &mut fp);
    fwd.residual(0.0, &w, &wd, &[-1e-3], &mut fm);
    let e = DMatrix::from_row_slice(n, n, &dwd);
    let e_inv = e.try_inverse().ok_or("∂F/∂ẇ is singular")?;
    let a = -&e_inv * DMatrix::from_row_slice(n, n, &dw);
    let fu = DVector::from_iterator(n, fp.iter().zip(&fm).map(|(p, m)| (p - m) / 2e-3));
    let b = -&e_inv * fu;
    // Zero-order-hold discretization by the series of exp(A Δt).
    let (mut ad, mut bd) = (DMatrix::identity(n, n), DMatrix::zeros(n, 1));
    let mut term = DMatrix::identity(n, n);
    for j in 1..30 {
        bd += &term * DT / j as f64 * &b;
        term = &term * &a * DT / j as f64;
        ad += &term;
    }
    let q = DMatrix::from_diagonal(&DVector::from_vec(vec![100.0, 100.0, 10.0, 10.0]));
    let r = 1.0;
    let mut p = q.clone();
    for _ in 0..100_000 {
        let s = r + (bd.transpose() * &p * &bd)[(0, 0)];
        let g = bd.transpose() * &p * &ad / s;
        let next = &q + ad.transpose() * &p * &ad - ad.transpose() * &p * &bd * &g;
        let change = (&next - &p).abs().max();
        p = next;
        if change < 1e-12 * p.abs().max() {
            let s = r + (bd.transpose() * &p * &bd)[(0, 0)];
            let k = bd.transpose() * &p * &ad / s;
            return Ok(DVector::from_row_slice(k.as_slice()));
        }
    }
    Err("the Riccati iteration did not converge".into())
}

/// z − z_d of the perturbed plant (masses × 1.1, x1 offset by 5 cm) under
/// u = [u_ffw] + [K (x_d − x)], the input held over each control step.
fn closed_loop(
    reference: &Smoothstep,
    xd: &[[f64; 4]],
    uffw: &[f64],
    k: &DVector<f64>,
    ffw: bool,
    fb: bool,
) -> Result<Vec<(f64, f64)>, String> {
    let nominal = MassOnCar::default();
    let plant = MassOnCar {
        m1: 1.1 * nominal.m1,
        m2: 1.1 * nominal.m2,
        ..nominal
    }
    .forward();
    let n = plant.dimension();
    let mut real = vec![0.0; Buffers::real_len(n, 1)];
    let mut pivots = vec![0; Buffers::pivots_len(n)];
    let w0 = [0.55, 0.0, 0.0, 0.0];
    let opts = NewtonOptions {
        max_iterations: 20,
        tolerance: 1e-12,
    };
    let mut it = Integrator::new(
        plant,
        Method::RadauIIA(3),
        opts,
        0.0,
        &w0,
        Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
    )
    .map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    let mut zd = [0.0];
    for i in 0..uffw.len() - 1 {
        let x = it.state();
        let t = i as f64 * DT;
        reference.derivatives(t, &mut zd);
        out.push((t, x[0] + x[1] - zd[0])); // z = x1 + s1 cos(0)
        let mut u = if ffw { uffw[i + 1] } else { 0.0 };
        if fb {
            u += (0..4).map(|j| k[j] * (xd[i][j] - x[j])).sum::<f64>();
        }
        for _ in 0..5 {
            it.step_with(DT / 5.0, |_, out| out[0] = u)
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(out)
}

fn plot(curves: &[(&str, Vec<(f64, f64)>)]) -> Result<(), String> {
    std::fs::create_dir_all("results").map_err(|e| e.to_string())?;
    let path = "results/two_dof.svg";
    let root = SVGBackend::new(path, (900, 520)).into_drawing_area();
    let fail = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let ymax = curves
        .iter()
        .flat_map(|(_, c)| c.iter().map(|p| p.1.abs()))
        .fold(0.0, f64::max)
        * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Two-degree-of-freedom control: tracking error, masses +10 %, start 5 cm off",
            ("sans-serif", 18),
        )
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..T_END, -ymax..ymax)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("z − z_d [m]")
        .y_label_formatter(&|v| {
            if v.abs() < 1e-12 {
                "0".into()
            } else {
                format!("{v:.2}")
            }
        })
        .draw()
        .map_err(|e| fail(&e))?;
    let colors = [
        RGBColor(214, 39, 40),
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
    ];
    for ((name, c), color) in curves.iter().zip(colors) {
        chart
            .draw_series(LineSeries::new(c.iter().copied(), color.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    println!("wrote {path}");
    Ok(())
}
