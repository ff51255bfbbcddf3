//! The order study of issue 16 on the nonlinear crane (`servo_seed::experiments::crane`):
//! every fixed-step method on the crane's reduced forms (index 3: `models/crane.servo`
//! substituted, `models/large/crane_minimal.servo` projected) and its extended form (index
//! 1), against the hand-derived flat inverse, relative e_max of (F1, F2).
//!
//! - Reduced forms: the least-squares slope over Δt = 0.02 … 0.0025 within 0.25 of the
//!   method's order in the input (BDF k: k; s-stage Radau IIA: s − 1 in an index-3
//!   algebraic unknown), and Δt = 0.001 still more accurate than 0.0025 (no rounding floor
//!   reached).
//! - Extended form: the crane is flat, so its index-1 form is algebraic: exact (1e-10) at
//!   every step, starting with the rope vertical.
//!
//! `cargo test --release -p models --test crane_orders -- --nocapture` prints the table that
//! `servo paper` reports (161 runs of up to 2000 steps: 6 s in release).

use servo_model::{FormulationKind, compile_source};
use servo_runtime::Method;
use servo_seed::experiments::CRANE_MINIMAL;
use servo_seed::experiments::crane::{
    FAST, FORMS, METHODS, Motion, SLOW, STEPS, order_in_the_inputs,
};

/// The relative e_max of (F1, F2) along `motion`, or the failed step's error.
fn error(
    compiled: &servo_model::Compiled,
    motion: Motion,
    method: Method,
    dt: f64,
) -> Result<f64, String> {
    let dae = servo_model::backend::tape::build(compiled);
    motion
        .input_error(dae, &compiled.reference_orders, method, dt)
        .map_err(|e| e.to_string())
}

/// The least-squares slope of log e against log Δt.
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

#[test]
fn every_method_has_its_order_on_the_crane() {
    let mut failures = Vec::new();
    println!(
        "| form | method | order | {} | 0.001 | slope |",
        STEPS.map(|s| s.to_string()).join(" | ")
    );
    for (file, kind) in FORMS {
        // The minimal coordinates' substituted form does not exist (an output is not affine
        // in a coordinate of its own), its extended form exceeds the compiler's work budget
        // (trigonometric swell); both are refused, which `servo paper` reports.
        if file == CRANE_MINIMAL && kind != FormulationKind::Projected {
            continue;
        }
        let model = compile_source(file.source, &Default::default())
            .unwrap()
            .remove(0);
        let compiled = servo_model::compile(&model, kind).unwrap();
        let label = format!("{} / {}", file.path, kind.as_str());
        let index1 = kind == FormulationKind::Extended;
        for (name, method) in METHODS {
            let order = order_in_the_inputs(method, index1) as f64;
            let mut points = Vec::new();
            let mut cells = Vec::new();
            for dt in STEPS.iter().copied().chain([0.001]) {
                match error(&compiled, FAST, method, dt) {
                    Ok(e) => {
                        cells.push(format!("{e:.2e}"));
                        points.push((dt, e));
                    }
                    Err(e) => {
                        cells.push("fails".into());
                        failures.push(format!("{label}, {name}, Δt = {dt}: {e}"));
                    }
                }
            }
            if points.len() != STEPS.len() + 1 {
                println!("| {label} | {name} | {order} | {} | - |", cells.join(" | "));
                continue;
            }
            let fitted = slope(&points[..STEPS.len()]);
            println!(
                "| {label} | {name} | {order} | {} | {fitted:.2} |",
                cells.join(" | ")
            );
            if index1 {
                for (dt, e) in &points {
                    if *e > 1e-10 {
                        failures.push(format!("{label}, {name}, Δt = {dt}: {e:e}, not exact"));
                    }
                }
            } else {
                if (fitted - order).abs() > 0.25 {
                    failures.push(format!("{label}, {name}: slope {fitted:.2}, order {order}"));
                }
                let (at_0025, at_001) = (points[STEPS.len() - 1].1, points[STEPS.len()].1);
                if at_001 >= at_0025 {
                    failures.push(format!(
                        "{label}, {name}: Δt = 0.001 ({at_001:e}) no better than 0.0025 ({at_0025:e})"
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// Issue 16's own measurement: the substituted crane along the 6 s motion with s = 6, where
/// BDF3 did not converge (2.6e-3 at Δt = 0.01 and 0.005). BDF2 and BDF3 now have their orders
/// down to Δt = 0.001. BDF4 and BDF5 show about order 3: their error in the first steps grows
/// with z_d's derivatives at t0 up to about order k + 4, and z_d⁽⁷⁾ jumps there; at
/// Δt = 0.001 they meet the rounding floor ε |x| (Σ_j |α_j|)² / Δt² of an index-3 input
/// (printed, not asserted).
#[test]
fn the_issues_motion_converges_at_the_orders_its_smoothness_allows() {
    let model = compile_source(servo_seed::experiments::CRANE.source, &Default::default())
        .unwrap()
        .remove(0);
    let compiled = servo_model::compile(&model, FormulationKind::Substituted).unwrap();
    let steps = [0.02, 0.01, 0.005, 0.0025, 0.001];
    println!("substituted crane, 6 s motion with s = 6: relative e_max of (F1, F2)");
    for (k, asserted) in [(2u8, true), (3, true), (4, false), (5, false)] {
        let errors: Vec<(f64, f64)> = steps
            .iter()
            .map(|dt| (*dt, error(&compiled, SLOW, Method::Bdf(k), *dt).unwrap()))
            .collect();
        let fitted = slope(&errors);
        println!(
            "  BDF{k}: {} (slope {fitted:.2})",
            errors
                .iter()
                .map(|(_, e)| format!("{e:.2e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        if asserted {
            assert!(
                (fitted - f64::from(k)).abs() < 0.25,
                "BDF{k}: slope {fitted:.2} over {errors:?}"
            );
        }
    }
}
