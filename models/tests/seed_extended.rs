//! Seed Sect. 4.2, case 2 (Figs. 9–11): the extended mass-on-car with alpha = 45°,
//! d1 = d2 = 1 Ns/m and the masses and springs of Table 3 (m1 = m2 = 1, m3 = 2 kg,
//! k1 = k2 = 5 N/m); z_d from 1 to 4 m in 15 s, smoothstep with s = 3 (r = 3).
//!
//! The inverse model (original form, Eqs. 4.22, 4.23, 4.25) is solved by implicit Euler at
//! Δt = 0.01 and 0.1 s, and its internal states s1, s2 are held against the internal dynamics
//! Eq. 4.37, η = [s1, s2, ṡ2], η̇ = A_2 η + f(z̈), integrated by classical RK4 at 1e-3 s and
//! driven by the exact z̈_d (Figs. 10, 11). Then the computed input F drives the forward
//! model (Fig. 9).
//!
//! f(z̈) from Eq. 4.36 (the z̈ terms of its rows 1 and 3):
//!   f(z̈) = [−(m3/d1 + m2/(d1 sin²α)) z̈, 0, −(cos α / sin²α) z̈].
//! By hand from Eq. 4.28: row 1 is z̈ = −(m3 F_SD,1 sin²α + m2 F_SD,2 cos α)/(m3 (m2 + m3 sin²α)),
//! so F_SD,1 = d1 ṡ1 + k1 s1 = −(m2 + m3 sin²α)/sin²α · z̈ − m2 cos α F_SD,2/(m3 sin²α), i.e.
//!   d1 ṡ1 = −k1 s1 − (m2/sin²α + m3) z̈ − m2 cos α/(m3 sin²α) F_SD,2          (row 1 of 4.36);
//! row 3 is s̈2 = F_SD,1 cos α/(m2 + m3 sin²α) − (m2 + m3) F_SD,2/(m3 (m2 + m3 sin²α)); with
//! F_SD,1 from above the F_SD,2 terms collect to
//!   −F_SD,2 (m2 cos²α + (m2 + m3) sin²α)/(m3 sin²α (m2 + m3 sin²α)) = −F_SD,2/(m3 sin²α),
//! so s̈2 = −F_SD,2/(m3 sin²α) − (cos α/sin²α) z̈                                (row 3 of 4.36).
//! The test also checks these rows numerically against Eq. 4.23 (M v̇ = −[0, F_SD,1, F_SD,2]
//! + [F, 0, 0]) at arbitrary states.
//!
//! The error expected of implicit Euler. The coordinate change of Eq. 4.26 is linear and
//! constant, so the discrete inverse model is implicit Euler on Eq. 4.37, driven not by z̈_d but
//! by the discrete acceleration a_{n+1} = (ż_{n+1} − ż_n)/Δt with z_n = z_d(t_n) (the
//! servo-constraint) and ż_{n+1} = (z_{n+1} − z_n)/Δt: a second backward difference,
//! a_{n+1} = z̈_d(t_{n+1}) − Δt z⃛_d(t_{n+1}) + O(Δt²). Implicit Euler's local error is
//! −(Δt²/2) η̈. So the global error is e = Δt E + O(Δt²) with
//!   Ė = A_2 E + η̈/2 − b z⃛_d,   E(0) = 0,   b = f(1),
//! which the test integrates next to the reference; the tolerance at Δt = 0.01 is then the
//! O(Δt²) remainder: |e − Δt E| ≤ 0.1 · max |Δt E| (10 %, Δt E being the leading term and the
//! remainder one order of Δt = 0.01 smaller).
//!
//! Run with `cargo test -p models --test seed_extended -- --nocapture` for the numbers.

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::FRAC_PI_4;
use std::time::Instant;

use models::{MassOnCarExtended, MassOnCarExtendedForward, MassOnCarExtendedOriginal};
use servo_runtime::{
    Buffers, Dae, Integrator, Method, NewtonOptions, Sampled, Schedule, Smoothstep, Trajectory,
    integrate,
};

const T_END: f64 = 20.0;
const H_REF: f64 = 1e-3;

/// Table 3, case 2.
#[derive(Clone, Copy)]
struct P {
    m1: f64,
    m2: f64,
    m3: f64,
    k1: f64,
    k2: f64,
    d1: f64,
    d2: f64,
    alpha: f64,
}

const CASE2: P = P {
    m1: 1.0,
    m2: 1.0,
    m3: 2.0,
    k1: 5.0,
    k2: 5.0,
    d1: 1.0,
    d2: 1.0,
    alpha: FRAC_PI_4,
};

fn model() -> MassOnCarExtended {
    let p = CASE2;
    MassOnCarExtended {
        m1: p.m1,
        m2: p.m2,
        m3: p.m3,
        k1: p.k1,
        k2: p.k2,
        d1: p.d1,
        d2: p.d2,
        alpha: p.alpha,
    }
}

fn trajectory() -> Smoothstep {
    Smoothstep::new(1.0, 4.0, 0.0, 15.0, 3).unwrap()
}

/// A_2 of Eq. 4.37 and b with f(z̈) = b z̈ (Eq. 4.36).
fn internal_dynamics(p: P) -> ([[f64; 3]; 3], [f64; 3]) {
    let (s2a, ca) = (p.alpha.sin().powi(2), p.alpha.cos());
    let a = [
        [
            -p.k1 / p.d1,
            -p.k2 * p.m2 * ca / (p.d1 * p.m3 * s2a),
            -p.d2 * p.m2 * ca / (p.d1 * p.m3 * s2a),
        ],
        [0.0, 0.0, 1.0],
        [0.0, -p.k2 / (p.m3 * s2a), -p.d2 / (p.m3 * s2a)],
    ];
    let b = [-(p.m3 / p.d1 + p.m2 / (p.d1 * s2a)), 0.0, -ca / s2a];
    (a, b)
}

fn mat_vec(a: &[[f64; 3]; 3], x: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2])
}

/// Solve the 3×3 system `a x = r` (Cramer's rule).
fn solve3(a: [[f64; 3]; 3], r: [f64; 3]) -> [f64; 3] {
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    [0, 1, 2].map(|c| {
        let mut m = a;
        for i in 0..3 {
            m[i][c] = r[i];
        }
        det(m) / d
    })
}

#[test]
fn eq_4_36_follows_from_eq_4_23() {
    let p = CASE2;
    let (a2, b) = internal_dynamics(p);
    let ca = p.alpha.cos();
    // Eq. 4.23.
    let m = [
        [p.m1 + p.m2 + p.m3, p.m2 + p.m3, p.m3 * ca],
        [p.m2 + p.m3, p.m2 + p.m3, p.m3 * ca],
        [p.m3 * ca, p.m3 * ca, p.m3],
    ];
    for (s1, ds1, s2, ds2, force) in [
        (0.3, -0.7, 0.2, 1.1, 2.0),
        (-1.2, 0.4, 0.9, -0.3, -0.8),
        (0.0, 0.0, 0.5, 0.0, 0.0),
    ] {
        let (fsd1, fsd2) = (p.d1 * ds1 + p.k1 * s1, p.d2 * ds2 + p.k2 * s2);
        let vdot = solve3(m, [force, -fsd1, -fsd2]);
        let zdd = vdot[0] + vdot[1] + vdot[2] * ca; // Eq. 4.24 differentiated twice
        let eta = [s1, s2, ds2];
        let rhs = mat_vec(&a2, &eta);
        let etadot = [rhs[0] + b[0] * zdd, rhs[1], rhs[2] + b[2] * zdd];
        let want = [ds1, ds2, vdot[2]];
        for i in 0..3 {
            assert!(
                (etadot[i] - want[i]).abs() < 1e-12,
                "row {i}: Eq. 4.37 gives {}, Eq. 4.23 {}",
                etadot[i],
                want[i]
            );
        }
        // Eq. 4.36 written out (row 1) equals the A_2 form.
        let s2a = p.alpha.sin().powi(2);
        let row1 = -p.m2 * fsd2 * ca / (p.d1 * p.m3 * s2a) - p.k1 / p.d1 * s1
            + (-p.m3 / p.d1 - p.m2 / (p.d1 * s2a)) * zdd;
        assert!((row1 - ds1).abs() < 1e-12);
    }
    // Eq. 4.38: λ = −k1/d1 and −(d2 ± sqrt(d2² − 4 k2 m3 sin²α))/(2 m3 sin²α); A_2 is block
    // triangular, so the characteristic polynomial is (λ − a11)(λ² − a33 λ − a32).
    assert_eq!(a2[0][0], -p.k1 / p.d1);
    let q = p.m3 * p.alpha.sin().powi(2);
    let disc = p.d2 * p.d2 - 4.0 * p.k2 * q; // < 0: lightly damped
    let (re, im) = (-p.d2 / (2.0 * q), (-disc).sqrt() / (2.0 * q));
    // λ² − a33 λ − a32 at λ = re + i im.
    let real = re * re - im * im - a2[2][2] * re - a2[2][1];
    let imag = 2.0 * re * im - a2[2][2] * im;
    assert!(real.abs() < 1e-12 && imag.abs() < 1e-12);
}

/// The RK4 reference on [0, T_END] at H_REF: per reference step, η and the leading error
/// coefficient E of implicit Euler (module comment).
fn reference() -> Vec<([f64; 3], [f64; 3])> {
    reference_for(&trajectory())
}

/// [`reference`] for another trajectory.
fn reference_for(traj: &Smoothstep) -> Vec<([f64; 3], [f64; 3])> {
    let (a, b) = internal_dynamics(CASE2);
    // State [η, E]; the right-hand side with z̈, z⃛ at time t.
    let rhs = |t: f64, x: &[f64; 6]| -> [f64; 6] {
        let mut d = [0.0; 4];
        traj.derivatives(t, &mut d);
        let (zdd, zddd) = (d[2], d[3]);
        let eta = [x[0], x[1], x[2]];
        let e = [x[3], x[4], x[5]];
        let ae = mat_vec(&a, &eta);
        let etadot = [0, 1, 2].map(|i| ae[i] + b[i] * zdd);
        let aed = mat_vec(&a, &etadot);
        let etaddot = [0, 1, 2].map(|i| aed[i] + b[i] * zddd);
        let aee = mat_vec(&a, &e);
        let edot = [0, 1, 2].map(|i| aee[i] + 0.5 * etaddot[i] - b[i] * zddd);
        [etadot[0], etadot[1], etadot[2], edot[0], edot[1], edot[2]]
    };
    let steps = (T_END / H_REF).round() as usize;
    let mut x = [0.0; 6];
    let mut out = Vec::with_capacity(steps + 1);
    out.push(([0.0; 3], [0.0; 3]));
    let h = H_REF;
    for n in 0..steps {
        let t = n as f64 * h;
        let add = |x: &[f64; 6], k: &[f64; 6], c: f64| -> [f64; 6] {
            [0, 1, 2, 3, 4, 5].map(|i| x[i] + c * k[i])
        };
        let k1 = rhs(t, &x);
        let k2 = rhs(t + h / 2.0, &add(&x, &k1, h / 2.0));
        let k3 = rhs(t + h / 2.0, &add(&x, &k2, h / 2.0));
        let k4 = rhs(t + h, &add(&x, &k3, h));
        for i in 0..6 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out.push(([x[0], x[1], x[2]], [x[3], x[4], x[5]]));
    }
    out
}

/// The inverse model by implicit Euler: times, states (rows of the unknowns).
fn inverse(dt: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
    let dae = model().original();
    assert_eq!(dae.known_len(), 1, "original form: k = [z_d]");
    let traj = trajectory();
    // At most 10 Newton iterations per step (the default), as in the seed.
    let schedule = Schedule::until(Method::ImplicitEuler, 0.0, T_END, dt);
    let (mut times, mut states) = (Vec::new(), Vec::new());
    integrate(
        dae,
        &schedule,
        |t, out| traj.derivatives(t, out),
        |it, _| {
            times.push(schedule.time(it.steps()));
            states.push(it.state().to_vec());
        },
    )
    .unwrap_or_else(|e| panic!("Δt = {dt}: {e}"));
    (times, states)
}

fn index_of(names: &[&str], name: &str) -> usize {
    names
        .iter()
        .position(|n| *n == name)
        .unwrap_or_else(|| panic!("no unknown {name} in {names:?}"))
}

/// max_n |s_i(t_n) − s_i,ref(t_n)| and max_n |s_i − s_i,ref − Δt E_i| for s1 and s2, and
/// max |Δt E|.
fn internal_errors(
    dt: f64,
    states: &[Vec<f64>],
    reference: &[([f64; 3], [f64; 3])],
) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let names = MassOnCarExtendedOriginal::UNKNOWNS;
    let cols = [index_of(&names, "s1"), index_of(&names, "s2")];
    let stride = (dt / H_REF).round() as usize;
    let (mut err, mut rem, mut lead) = ([0.0f64; 2], [0.0f64; 2], [0.0f64; 2]);
    for (n, w) in states.iter().enumerate() {
        let (eta, e) = reference[n * stride];
        for (j, (&c, r)) in cols.iter().zip([0, 1]).enumerate() {
            let d = w[c] - eta[r];
            err[j] = err[j].max(d.abs());
            rem[j] = rem[j].max((d - dt * e[r]).abs());
            lead[j] = lead[j].max((dt * e[r]).abs());
        }
    }
    (err, rem, lead)
}

#[test]
fn case_2_internal_dynamics_and_forward_check_figs_9_to_11() {
    let started = Instant::now();
    let reference = reference();
    let max_s = [0, 1].map(|r| reference.iter().fold(0.0f64, |m, x| m.max(x.0[r].abs())));
    eprintln!(
        "\nreference (RK4, h = {H_REF}): max |s1| = {:.4} m, max |s2| = {:.4} m",
        max_s[0], max_s[1]
    );
    let names = MassOnCarExtendedOriginal::UNKNOWNS;
    eprintln!("inverse unknowns {names:?}");

    let mut errors = Vec::new();
    let mut runs = Vec::new();
    for dt in [0.1, 0.02, 0.01] {
        let (times, states) = inverse(dt);
        let (err, rem, lead) = internal_errors(dt, &states, &reference);
        eprintln!(
            "Δt = {dt:5}: max|s1 − ref| = {:.3e}, max|s2 − ref| = {:.3e};  leading term Δt·E: \
             {:.3e}, {:.3e};  remainder |e − Δt·E|: {:.3e}, {:.3e}",
            err[0], err[1], lead[0], lead[1], rem[0], rem[1]
        );
        errors.push((dt, err, rem, lead));
        runs.push((dt, times, states));
    }
    let (e01, e002, e001) = (errors[0].1, errors[1].1, errors[2].1);
    for j in 0..2 {
        let which = ["s1", "s2"][j];
        // Δt = 0.01: the first-order expansion holds to its O(Δt²) remainder.
        let (rem, lead) = (errors[2].2[j], errors[2].3[j]);
        assert!(
            rem <= 0.1 * lead,
            "{which}, Δt = 0.01: |e − Δt·E| = {rem:e} above 10 % of max |Δt·E| = {lead:e}"
        );
        // The remainder is O(Δt²): it drops by about 4 from Δt = 0.02 to 0.01.
        let rem002 = errors[1].2[j];
        assert!(
            rem002 / rem > 3.0,
            "{which}: remainder {rem002:e} at 0.02, {rem:e} at 0.01"
        );
        // …and the error is small against the signal: at most 1 % of max |s|.
        assert!(
            e001[j] <= 0.01 * max_s[j],
            "{which}: error {} at Δt = 0.01",
            e001[j]
        );
        // First order between 0.02 and 0.01.
        let slope = (e002[j] / e001[j]).ln() / 2f64.ln();
        eprintln!(
            "{which}: slope 0.02 → 0.01 = {slope:.3}, error(0.1)/error(0.01) = {:.2}",
            e01[j] / e001[j]
        );
        assert!((0.9..=1.1).contains(&slope), "{which}: slope {slope}");
        // Fig. 11: visibly larger at Δt = 0.1.
        assert!(
            e01[j] > 5.0 * e001[j],
            "{which}: error(0.1) = {} vs error(0.01) = {}",
            e01[j],
            e001[j]
        );
    }

    // Fig. 9: the computed F drives the forward model (3-stage Radau IIA, F linearly
    // interpolated) from the same initial state; z = x1 + s1 + s2 cos(alpha) tracks z_d.
    let inv_names = MassOnCarExtendedOriginal::UNKNOWNS;
    let fwd_names = MassOnCarExtendedForward::UNKNOWNS;
    eprintln!("forward unknowns {fwd_names:?}");
    let traj = trajectory();
    // max |ż_d| = 3 m / 15 s · p_3'(1/2) = 0.2 · 7 · C(6, 3) / 4³ = 0.4375 m/s.
    let max_zdot = 0.2 * 7.0 * 20.0 / 64.0;
    let mut mid = [0.0; 2];
    traj.derivatives(7.5, &mut mid);
    assert!((mid[1] - max_zdot).abs() < 1e-12, "ż_d(7.5) = {}", mid[1]);
    let mut forward = Vec::new();
    for (dt, times, states) in &runs {
        let u = index_of(&inv_names, "F");
        let samples: Vec<f64> = states.iter().map(|w| w[u]).collect();
        let input = Sampled::new(times, &samples, 1).unwrap();
        let dae = model().forward();
        let n = dae.dimension();
        assert_eq!(dae.known_len(), 1, "forward: k = [F]");
        let w0: Vec<f64> = fwd_names
            .iter()
            .map(|name| states[0][index_of(&inv_names, name)])
            .collect();
        let mut real = vec![0.0; Buffers::real_len(n, 1)];
        let mut piv = vec![0; Buffers::pivots_len(n)];
        let bufs = Buffers {
            real: &mut real,
            pivots: &mut piv,
        };
        let (x1, s1, s2) = (
            index_of(&fwd_names, "x1"),
            index_of(&fwd_names, "s1"),
            index_of(&fwd_names, "s2"),
        );
        let mut it = Integrator::new(
            dae,
            Method::RadauIIA(3),
            NewtonOptions::default(),
            0.0,
            &w0,
            bufs,
        )
        .unwrap();
        let mut worst: f64 = 0.0;
        let mut zd = [0.0];
        for i in 1..times.len() {
            it.step_with(*dt, |t, out| input.at(t, out))
                .unwrap_or_else(|e| panic!("forward, Δt = {dt}: {e}"));
            let w = it.state();
            let z = w[x1] + w[s1] + w[s2] * CASE2.alpha.cos();
            traj.derivatives(times[i], &mut zd);
            worst = worst.max((z - zd[0]).abs());
        }
        eprintln!(
            "forward (Radau IIA 3, F from Δt = {dt}): max |z − z_d| = {worst:.3e} m \
             ({:.2} Δt·max|ż_d|)",
            worst / (dt * max_zdot)
        );
        forward.push((*dt, worst));
    }
    // The computed input is first-order accurate, in effect lagging F_exact by O(Δt), so the
    // forward output lags z_d by about that much: |z − z_d| ≤ c Δt max |ż_d| with c = O(1)
    // (c = 2 allowed), halving with Δt.
    let (w002, w001) = (forward[1].1, forward[2].1);
    assert!(
        w001 <= 2.0 * 0.01 * max_zdot,
        "forward from Δt = 0.01: max |z − z_d| = {w001}"
    );
    let slope = (w002 / w001).ln() / 2f64.ln();
    eprintln!("forward: slope 0.02 → 0.01 = {slope:.3}");
    assert!((0.9..=1.1).contains(&slope), "forward: slope {slope}");
    eprintln!("elapsed {:.2?}", started.elapsed());
}

// ---- the extended (index-1) formulation at full order (issue 8) ---------------------------

/// The tape of the extended form at case 2's parameters (the generated
/// `MassOnCarExtendedIndex1` exists at the defaults only, alpha = 0, where the model is flat).
fn extended_case_2() -> servo_runtime::tape::TapeDae {
    let src = include_str!("../mass_on_car_extended.servo");
    let mut models = servo_model::compile_source(src, &Default::default()).expect("compiles");
    let model = models
        .remove(0)
        .with_parameters(&[("d1", "1"), ("d2", "1"), ("alpha", "pi/4")])
        .expect("parameter values");
    servo_model::tape(&model, servo_model::FormulationKind::Extended).expect("the extended tape")
}

/// max_n |s_i − s_i,ref| (i = 1, 2) of the extended form under `method` at step `dt`.
fn extended_errors(
    method: Method,
    dt: f64,
    traj: &Smoothstep,
    reference: &[([f64; 3], [f64; 3])],
) -> [f64; 2] {
    let dae = extended_case_2();
    let names: Vec<String> = (0..dae.dimension())
        .map(|i| dae.unknown_name(i).to_owned())
        .collect();
    let col = |name: &str| names.iter().position(|x| x == name).expect("unknown");
    let cols = [col("s1"), col("s2")];
    let schedule = Schedule::until(method, 0.0, T_END, dt);
    let stride = (dt / H_REF).round() as usize;
    let mut err = [0.0f64; 2];
    integrate(
        dae,
        &schedule,
        |t, out| traj.derivatives(t, out),
        |it, stats| {
            if stats.is_some() {
                let (eta, _) = reference[it.steps() * stride];
                for j in 0..2 {
                    err[j] = err[j].max((it.state()[cols[j]] - eta[j]).abs());
                }
            }
        },
    )
    .unwrap_or_else(|e| panic!("{method:?}, Δt = {dt}: {e}"));
    err
}

/// The extended form of case 2 has index 1, so BDF k and s-stage Radau IIA reach their
/// classical orders k and 2s − 1 on the internal states (against the RK4 reference of
/// Eq. 4.37; the trajectory has s = 8 so η is smooth enough for order 5, and the reference's
/// own error, about h⁴ = 1e-12, stays below the errors measured here).
#[test]
fn extended_form_reaches_full_order_on_the_internal_dynamics() {
    let traj = Smoothstep::new(1.0, 4.0, 0.0, 15.0, 8).unwrap();
    let reference = reference_for(&traj);
    let cases = [
        (Method::ImplicitEuler, 1.0, [0.04, 0.02]),
        (Method::Bdf(2), 2.0, [0.04, 0.02]),
        (Method::Bdf(3), 3.0, [0.04, 0.02]),
        (Method::Bdf(4), 4.0, [0.04, 0.02]),
        (Method::Bdf(5), 5.0, [0.08, 0.04]),
        (Method::RadauIIA(2), 3.0, [0.04, 0.02]),
        (Method::RadauIIA(3), 5.0, [0.16, 0.08]),
    ];
    for (method, order, [h1, h2]) in cases {
        let (e1, e2) = (
            extended_errors(method, h1, &traj, &reference),
            extended_errors(method, h2, &traj, &reference),
        );
        for j in 0..2 {
            let slope = (e1[j] / e2[j]).log2();
            eprintln!(
                "{method:?}: s{} error {:.3e} at Δt = {h1}, {:.3e} at {h2}: order {slope:.2}",
                j + 1,
                e1[j],
                e2[j]
            );
            assert!(
                slope > order - 0.3 && slope < order + 0.6,
                "{method:?}, s{}: observed order {slope:.2}, expected {order}",
                j + 1
            );
        }
    }
}
