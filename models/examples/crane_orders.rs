//! The fitted orders of every fixed-step method in the inputs of the crane (beyond the seed:
//! nonlinear, constrained, flat), against its exact inverse (`servo_seed::references::crane`):
//! e_max of F1 and F2 relative to their largest magnitude, per form and method, for the steps
//! of `servo_seed::experiments::crane::STEPS` and Δt = 0.001, and the least-squares slope
//! over the former.
//!
//! `cargo run --release -p models --example crane_orders`
//! (`-- FORM-FILTER` runs only the forms whose label contains the filter).

use servo_model::compile_source;
use servo_runtime::{Dae, Method, Schedule, integrate_from, reference_signals};
use servo_seed::experiments::crane::{
    FORMS, METHODS, STEPS, T_END, initial_guess, order_in_the_inputs, reference, trajectories,
};

/// The relative e_max of (F1, F2), the steps taken, and the largest Newton iteration count;
/// `Err` names a failed step.
fn run(
    src: &str,
    kind: servo_runtime::FormulationKind,
    method: Method,
    dt: f64,
) -> Result<(f64, usize), String> {
    let model = compile_source(src, &Default::default())
        .map_err(|d| d.to_string())?
        .remove(0);
    let compiled = servo_model::compile(&model, kind).map_err(|e| e.to_string())?;
    let dae = servo_model::backend::tape::build(&compiled);
    let (f1, f2) = (
        compiled.unknowns.iter().position(|u| u == "F1").unwrap(),
        compiled.unknowns.iter().position(|u| u == "F2").unwrap(),
    );
    let trajectories = trajectories();
    let orders = compiled.reference_orders.clone();
    let schedule = Schedule::until(method, 0.0, T_END, dt);
    let (mut worst, mut scale) = ([0.0f64; 2], [0.0f64; 2]);
    let mut most = 0;
    let guess: Vec<f64> = (0..dae.dimension())
        .map(|i| initial_guess(dae.unknown_name(i)))
        .collect();
    integrate_from(
        dae,
        &schedule,
        Some(&guess),
        |t, out| reference_signals(&trajectories, &orders, t, out),
        |it, stats| {
            let t = schedule.time(it.steps());
            let exact = reference(t);
            for (i, (col, e)) in [(f1, exact.f1), (f2, exact.f2)].into_iter().enumerate() {
                worst[i] = worst[i].max((it.state()[col] - e).abs());
                scale[i] = scale[i].max(e.abs());
            }
            if let Some(s) = stats {
                most = most.max(s.iterations);
            }
        },
    )
    .map_err(|e| e.to_string())?;
    Ok(((worst[0] / scale[0]).max(worst[1] / scale[1]), most))
}

fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + x.ln() / n, b + y.ln() / n)
    });
    let (num, den) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        let (dx, dy) = (x.ln() - mx, y.ln() - my);
        (a + dx * dy, b + dx * dx)
    });
    num / den
}

fn main() {
    let filter = std::env::args().nth(1).unwrap_or_default();
    println!(
        "| form | method | order | {} | 0.001 | slope | Newton its |",
        STEPS.map(|s| s.to_string()).join(" | ")
    );
    for (file, kind) in FORMS {
        let label = format!("{} / {}", file.path, kind.as_str());
        if !label.contains(&filter) {
            continue;
        }
        for (name, method) in METHODS {
            let order =
                order_in_the_inputs(method, kind == servo_runtime::FormulationKind::Extended);
            let mut cells = Vec::new();
            let mut points = Vec::new();
            let mut its = 0;
            for dt in STEPS.iter().copied().chain([0.001]) {
                match run(file.source, kind, method, dt) {
                    Ok((e, most)) => {
                        cells.push(format!("{e:.2e}"));
                        if dt >= STEPS[STEPS.len() - 1] && e > 0.0 {
                            points.push((dt, e));
                        }
                        its = its.max(most);
                    }
                    Err(e) => cells.push(format!(
                        "fails ({})",
                        e.chars().take(40).collect::<String>()
                    )),
                }
            }
            let fitted = if points.len() >= 2 {
                format!("{:.2}", slope(&points))
            } else {
                "-".into()
            };
            println!(
                "| {label} | {name} | {order} | {} | {fitted} | {its} |",
                cells.join(" | ")
            );
        }
    }
}
