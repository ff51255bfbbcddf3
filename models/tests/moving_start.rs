//! A reference already moving at t0, through the runtime API on generated code: the start of
//! the extended form (`moving_start` from the static equilibrium) against the mass-on-car's
//! exact flat inverse, derived by hand, and the projected form started from it by
//! `transfer_state`, first order in Δt from the very first step; the refusals.
//!
//! The mass-on-car at Table 2 (m1 = m2 = 1, k = 5, d = 0, α = 0) is flat in z = x1 + s1:
//! mass 2 obeys m2 (ẍ1 + s̈1) = −k s1, so s1 = −(m2/k) z̈, x1 = z − s1, and the force is
//! F = (m1 + m2) z̈ + (m1 m2 / k) z⁽⁴⁾ (seed Eq. 4.7).

use models::MassOnCar;
use servo_runtime::{
    Buffers, Dae, Integrator, Method, NewtonOptions, SolveError, Trajectory, at_rest,
    consistent_initial_values, is_at_rest, moving_start, reference_signals, transfer_state,
};

/// z_d = A sin(ωt + φ), every derivative exact.
struct Sine {
    amplitude: f64,
    omega: f64,
    phase: f64,
}

impl Trajectory for Sine {
    fn derivatives(&self, t: f64, out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.amplitude
                * self.omega.powi(j as i32)
                * (self.omega * t + self.phase + j as f64 * std::f64::consts::FRAC_PI_2).sin();
        }
    }
}

const SINE: Sine = Sine {
    amplitude: 0.2,
    omega: 2.0 * std::f64::consts::PI,
    phase: 0.3,
};

/// z_d^(j)(t).
fn z(t: f64, j: usize) -> f64 {
    let mut d = [0.0; 5];
    SINE.derivatives(t, &mut d);
    d[j]
}

/// The exact (x1, s1, ẋ1, ṡ1, F) at t.
fn exact(t: f64) -> [f64; 5] {
    let s1 = -z(t, 2) / 5.0;
    let s1_dot = -z(t, 3) / 5.0;
    [
        z(t, 0) - s1,
        s1,
        z(t, 1) - s1_dot,
        s1_dot,
        2.0 * z(t, 2) + z(t, 4) / 5.0,
    ]
}

fn buffers_for<D: Dae>(dae: &D) -> (Vec<f64>, Vec<usize>) {
    let n = dae.dimension();
    (
        vec![0.0; Buffers::real_len(n, dae.known_len())],
        vec![0; Buffers::pivots_len(n)],
    )
}

/// The extended form's consistent start at t = 0: the static equilibrium with the reference
/// held at z_d(0), then `moving_start` onto its derivatives.
fn extended_start() -> (models::MassOnCarIndex1, Vec<f64>) {
    let mut dae = MassOnCar::default().extended().expect("defaults");
    let (mut real, mut pivots) = buffers_for(&dae);
    let mut k0 = vec![0.0; dae.known_len()];
    reference_signals(&[SINE], dae.reference_orders(), 0.0, &mut k0);
    assert!(!is_at_rest(dae.reference_orders(), &k0));
    let mut rest = k0.clone();
    at_rest(dae.reference_orders(), &mut rest);
    assert!(is_at_rest(dae.reference_orders(), &rest));
    let mut w = vec![0.0; dae.dimension()];
    let mut buffers = Buffers {
        real: &mut real,
        pivots: &mut pivots,
    };
    let options = NewtonOptions::default();
    consistent_initial_values(&mut dae, 0.0, &rest, &mut w, &mut buffers, options).unwrap();
    moving_start(&mut dae, 0.0, &k0, &mut w, &mut buffers, options).unwrap();
    (dae, w)
}

fn value<D: Dae>(dae: &D, w: &[f64], name: &str) -> f64 {
    w[(0..dae.dimension())
        .find(|&i| dae.unknown_name(i) == name)
        .unwrap_or_else(|| panic!("no unknown {name}"))]
}

#[test]
fn the_moving_start_is_the_exact_flat_state() {
    let (dae, w) = extended_start();
    let names = ["x1", "s1", "der(x1)", "der(s1)", "F"];
    for (name, expected) in names.iter().zip(exact(0.0)) {
        let got = value(&dae, &w, name);
        assert!(
            (got - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
            "{name}: {got} against {expected}"
        );
    }
    // Every row of the extended DAE holds with the exact derivatives (s̈1 = −z⁽⁴⁾/5,
    // ẍ1 = z̈ − s̈1), and each dummy slot carries the derivative it stands for.
    let mut dae = dae;
    let s1_ddot = -z(0.0, 4) / 5.0;
    let wdot: Vec<f64> = (0..dae.dimension())
        .map(|i| match dae.unknown_name(i) {
            "x1" => exact(0.0)[2],
            "s1" => exact(0.0)[3],
            "der(x1)" => z(0.0, 2) - s1_ddot,
            "der(s1)" => s1_ddot,
            _ => 0.0,
        })
        .collect();
    let d = dae.dummy_derivatives().unwrap();
    let (slots, picks) = (d.slots.to_vec(), d.initial.to_vec());
    assert!(!slots.is_empty());
    for (s, p) in slots.iter().zip(&picks) {
        assert!(
            (w[*s as usize] - wdot[*p as usize]).abs() <= 1e-9 * (1.0 + wdot[*p as usize].abs()),
            "slot {} holds {} for {}",
            dae.unknown_name(*s as usize),
            w[*s as usize],
            wdot[*p as usize]
        );
    }
    let mut k0 = vec![0.0; dae.known_len()];
    reference_signals(&[SINE], dae.reference_orders(), 0.0, &mut k0);
    let mut f = vec![0.0; dae.dimension()];
    dae.residual(0.0, &w, &wdot, &k0, &mut f);
    let worst = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(worst < 1e-9, "residual {worst:e}");
}

/// max |F − F_exact| over the first second of the projected form from the transferred
/// start, from step `from` on.
fn projected_error(method: Method, dt: f64, from: usize) -> f64 {
    let (extended, w_ext) = extended_start();
    let dae = MassOnCar::default().projected();
    let mut w0 = vec![0.0; dae.dimension()];
    transfer_state(&extended, &w_ext, &dae, &mut w0).unwrap();
    let f = (0..dae.dimension())
        .find(|&i| dae.unknown_name(i) == "F")
        .unwrap();
    let orders = dae.reference_orders().to_vec();
    let (mut real, mut pivots) = buffers_for(&dae);
    let mut it = Integrator::new(
        dae,
        method,
        NewtonOptions::default(),
        0.0,
        &w0,
        Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
    )
    .unwrap();
    let steps = (1.0 / dt).round() as usize;
    let mut worst = 0.0f64;
    for i in 1..=steps {
        it.step_with(dt, |t, k| reference_signals(&[SINE], &orders, t, k))
            .unwrap();
        if i >= from {
            worst = worst.max((it.state()[f] - exact(i as f64 * dt)[4]).abs());
        }
    }
    worst
}

/// Radau IIA (order 5 on ODEs) from the very first step; implicit Euler from the second:
/// on this index-3 form its first step differences a velocity whose exact start does not fit
/// its own discretization (for ÿ = u, y = z_d it gives u₁ = z̈_d/2 + O(Δt)), the discrete
/// initial layer of the method, and is first order after it.
#[test]
fn the_projected_form_converges_from_the_start() {
    // Against the amplitude of F (0.2 ω² (ω²/5 − 2) ≈ 46.5).
    for (method, from, tolerance) in [
        (Method::RadauIIA(3), 1, 1e-4),
        (Method::ImplicitEuler, 2, 0.02),
    ] {
        let coarse = projected_error(method, 0.004, from);
        let fine = projected_error(method, 0.002, from);
        let order = (coarse / fine).log2();
        assert!(
            order > 0.9,
            "{method:?}: errors {coarse:e}, {fine:e}: order {order}"
        );
        assert!(fine < tolerance * 46.5, "{method:?}: error {fine:e}");
    }
}

#[test]
fn a_reference_at_rest_keeps_the_equilibrium_and_other_forms_are_refused() {
    let mut dae = MassOnCar::default().extended().expect("defaults");
    let (mut real, mut pivots) = buffers_for(&dae);
    let mut buffers = Buffers {
        real: &mut real,
        pivots: &mut pivots,
    };
    let k0 = vec![0.3; 1]
        .into_iter()
        .chain(std::iter::repeat_n(0.0, dae.known_len() - 1))
        .collect::<Vec<f64>>();
    let mut w = vec![0.0; dae.dimension()];
    let options = NewtonOptions::default();
    consistent_initial_values(&mut dae, 0.0, &k0, &mut w, &mut buffers, options).unwrap();
    let before = w.clone();
    assert_eq!(
        moving_start(&mut dae, 0.0, &k0, &mut w, &mut buffers, options),
        Ok(0)
    );
    assert_eq!(w, before);

    let mut projected = MassOnCar::default().projected();
    let mut k = vec![0.0; projected.known_len()];
    reference_signals(&[SINE], projected.reference_orders(), 0.0, &mut k);
    let mut w = vec![0.0; projected.dimension()];
    assert!(matches!(
        moving_start(&mut projected, 0.0, &k, &mut w, &mut buffers, options),
        Err(SolveError::BadArgument(_))
    ));
    // The extended form has slots the projected one lacks.
    let extended = MassOnCar::default().extended().expect("defaults");
    let mut w_ext = vec![0.0; extended.dimension()];
    assert!(matches!(
        transfer_state(&projected, &w, &extended, &mut w_ext),
        Err(SolveError::BadArgument(_))
    ));
}
