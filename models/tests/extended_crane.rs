//! The crane in the extended (index-1) form, from a vertical rope (issue 16).
//!
//! - `models/crane.servo` with the load position as outputs is flat: its minimal extension
//!   fixes every unknown algebraically (all eight differential unknowns are dummies), so
//!   every method must give the exact inverse at every step size: against the hand-derived
//!   flat inverse of `servo_seed::references::crane`, from the rope hanging vertical at rest
//!   (where the rows chosen at a generic point made the form singular).
//! - The same crane with the trolley position and the rope length as outputs: the load
//!   swings freely (internal dynamics of dimension 2), the rope and its derivative are the
//!   hidden constraints that must fix one of the load's coordinates and one of its velocities,
//!   and which one changes as the rope swings past 45°: the dummy derivatives are picked
//!   again during the run. A violent trolley move swings the load over the horizontal; the run
//!   must switch picks, keep the rope exact, and converge with the method's order (two step
//!   sizes), and two methods must agree.

use servo_model::{FormulationKind, compile_source};
use servo_runtime::{Method, Schedule, Smoothstep, integrate, reference_signals};
use servo_seed::experiments::CRANE;
use servo_seed::experiments::crane::FAST;

/// The largest error of (F1, F2) relative to their largest magnitude along the study's
/// trajectory, solved by `method` at `dt` in the extended form.
fn flat_crane_error(method: Method, dt: f64) -> f64 {
    let model = compile_source(CRANE.source, &Default::default())
        .unwrap()
        .remove(0);
    let compiled = servo_model::compile(&model, FormulationKind::Extended).unwrap();
    let dae = servo_model::backend::tape::build(&compiled);
    FAST.input_error(dae, &compiled.reference_orders, method, dt)
        .unwrap()
}

#[test]
fn the_flat_crane_is_exact_from_a_vertical_rope() {
    for method in [
        Method::ImplicitEuler,
        Method::Bdf(2),
        Method::Bdf(5),
        Method::RadauIIA(2),
        Method::RadauIIA(3),
    ] {
        for dt in [0.02, 0.005] {
            let e = flat_crane_error(method, dt);
            assert!(e < 1e-10, "{method:?} at Δt = {dt}: relative error {e:e}");
        }
    }
}

/// `models/crane.servo` with the outputs on the actuated coordinates, and y pointing down
/// (the load hangs at yL = +l), so that the static equilibrium found from the generic
/// guesses is the hanging one.
const SWINGING: &str = "
model CraneSwing {
    parameters { mc = 10, J = 1, mL = 2, g = 9.81 }
    coordinates { xc, l, xL, yL }
    inputs { F1, F2 }
    kinetic_energy = mc/2*der(xc)^2 + J/2*der(l)^2 + mL/2*(der(xL)^2 + der(yL)^2);
    potential_energy = -mL*g*yL;
    generalized_forces { xc = F1, l = F2 }
    constraints { (xL - xc)^2 + yL^2 - l^2 }
    outputs { zc = xc, zl = l }
}";

struct Swing {
    /// Per step: t, xL, yL.
    load: Vec<(f64, f64, f64)>,
    /// max |(xL − xc)² + yL² − l²|.
    rope: f64,
    /// The largest angle of the rope from the vertical (degrees).
    angle: f64,
    switches: usize,
}

/// The trolley 4.6 m in 0.6 s (smoothstep, s = 4), the rope held at 4 m, until t = 3 s: the
/// load swings out to about 100° from the vertical and back through it.
fn swing(method: Method, dt: f64) -> Swing {
    let model = compile_source(SWINGING, &Default::default())
        .unwrap()
        .remove(0);
    let compiled = servo_model::compile(&model, FormulationKind::Extended).unwrap();
    let dae = servo_model::backend::tape::build(&compiled);
    let at = |name: &str| compiled.unknowns.iter().position(|u| u == name).unwrap();
    let (xc, l, xl, yl) = (at("xc"), at("l"), at("xL"), at("yL"));
    let step = |z0, z1, tf| Smoothstep {
        z0,
        z1,
        t0: 0.0,
        tf,
        s: 4,
    };
    let trajectories = [step(0.0, 4.6, 0.6), step(4.0, 4.0, 0.6)];
    let orders = compiled.reference_orders.clone();
    let schedule = Schedule::until(method, 0.0, 3.0, dt);
    let mut run = Swing {
        load: Vec::new(),
        rope: 0.0,
        angle: 0.0,
        switches: 0,
    };
    integrate(
        dae,
        &schedule,
        |t, out| reference_signals(&trajectories, &orders, t, out),
        |it, _| {
            let w = it.state();
            let dx = w[xl] - w[xc];
            run.rope = run.rope.max((dx * dx + w[yl] * w[yl] - w[l] * w[l]).abs());
            run.angle = run.angle.max(dx.atan2(w[yl]).to_degrees().abs());
            run.load.push((it.time(), w[xl], w[yl]));
            run.switches = it.dummy_switches();
        },
    )
    .unwrap();
    run
}

/// The largest distance between the load positions of two runs at their common times
/// (`fine` has `stride` times the steps).
fn distance(coarse: &Swing, fine: &Swing, stride: usize) -> f64 {
    coarse
        .load
        .iter()
        .zip(fine.load.iter().step_by(stride))
        .map(|(a, b)| {
            assert!((a.0 - b.0).abs() < 1e-12);
            (a.1 - b.1).hypot(a.2 - b.2)
        })
        .fold(0.0, f64::max)
}

#[test]
fn a_swinging_load_is_followed_by_new_dummy_picks() {
    let mut finest = Vec::new();
    for (method, order) in [(Method::RadauIIA(3), 5.0), (Method::Bdf(4), 4.0)] {
        let runs: Vec<Swing> = [0.004, 0.002, 0.001]
            .iter()
            .map(|dt| swing(method, *dt))
            .collect();
        for r in &runs {
            assert!(
                r.angle > 90.0,
                "{method:?}: the load swung only {:.0}°",
                r.angle
            );
            assert!(r.switches >= 2, "{method:?}: {} switches", r.switches);
            assert!(r.rope < 1e-9, "{method:?}: rope residual {:e}", r.rope);
        }
        // Differences of successive halvings shrink by 2^order.
        let (d1, d2) = (
            distance(&runs[0], &runs[1], 2),
            distance(&runs[1], &runs[2], 2),
        );
        let fitted = (d1 / d2).log2();
        eprintln!(
            "{method:?}: swung to {:.0}°, {} switches, rope residual {:e}, halving differences {d1:e}, {d2:e}: order {fitted:.2}",
            runs[2].angle, runs[2].switches, runs[2].rope
        );
        assert!(
            (fitted - order).abs() < 0.5,
            "{method:?}: order {fitted:.2} ({d1:e}, {d2:e})"
        );
        finest.push(runs.into_iter().next_back().unwrap());
    }
    let agreement = distance(&finest[0], &finest[1], 1);
    eprintln!("Radau IIA and BDF4 at Δt = 0.001 differ by {agreement:e} m");
    assert!(
        agreement < 1e-6,
        "Radau IIA and BDF4 differ by {agreement:e} m"
    );
}
