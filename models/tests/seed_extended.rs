//! Seed Sect. 4.2, case 2 (Figs. 9–11): the extended mass-on-car with alpha = 45°,
//! d1 = d2 = 1 Ns/m and the masses and springs of Table 3 (m1 = m2 = 1, m3 = 2 kg,
//! k1 = k2 = 5 N/m); z_d from 1 to 4 m in 15 s, smoothstep with s = 3 (r = 3): the
//! experiment `servo_seed::experiments::extended` defines for `servo paper`.
//!
//! The inverse model (original form, Eqs. 4.22, 4.23, 4.25) is solved by implicit Euler at
//! Δt = 0.01 and 0.1 s, and its internal states s1, s2 are held against the internal dynamics
//! Eq. 4.37, η = [s1, s2, ṡ2], η̇ = A_2 η + f(z̈), integrated by classical RK4 at 1e-3 s and
//! driven by the exact z̈_d (Figs. 10, 11): servo-seed's
//! `references::extended::internal_reference`, derived independently of the compiler (its
//! rows of Eq. 4.36 are checked against Eq. 4.23 there). Then the computed input F drives the
//! forward model (Fig. 9).
//!
//! The error expected of implicit Euler. The discrete inverse model is implicit Euler on
//! Eq. 4.37 driven by the second backward difference of z_d, so its global error is
//! e = Δt E + O(Δt²), where the leading coefficient E (`InternalSample::lead`, derived in
//! servo-seed and checked there against implicit Euler on Eq. 4.37 itself) is integrated next
//! to the reference; the tolerance at Δt = 0.01 is then the O(Δt²) remainder:
//! |e − Δt E| ≤ 0.1 · max |Δt E| (10 %, Δt E being the leading term and the remainder one
//! order of Δt = 0.01 smaller).
//!
//! Run with `cargo test -p models --test seed_extended -- --nocapture` for the numbers.

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use models::{MassOnCarExtended, MassOnCarExtendedForward, MassOnCarExtendedOriginal};
use servo_runtime::{
    Buffers, Dae, Integrator, Method, NewtonOptions, Sampled, Schedule, Smoothstep, Trajectory,
    integrate,
};
use servo_seed::experiments::MASS_ON_CAR_EXTENDED;
use servo_seed::experiments::extended::{CASE_2, CASE_2_VALUES, REFERENCE_STEP, trajectory};
use servo_seed::references::extended::{InternalSample, internal_reference};

/// 5 s past the transition of z_d (the experiment's runs end with it, at 15 s), so that the
/// decay of the internal dynamics after it is checked too.
const T_END: f64 = 20.0;
const H_REF: f64 = REFERENCE_STEP;

/// The generated model at case 2.
fn model() -> MassOnCarExtended {
    let p = CASE_2;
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

/// The RK4 reference of Eq. 4.37 on [0, T_END] at H_REF: per reference step, η and the
/// leading error coefficient E of implicit Euler.
fn reference() -> Vec<InternalSample> {
    reference_for(&trajectory())
}

/// [`reference`] for another trajectory.
fn reference_for(traj: &Smoothstep) -> Vec<InternalSample> {
    internal_reference(&CASE_2, traj, H_REF, T_END)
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
    reference: &[InternalSample],
) -> ([f64; 2], [f64; 2], [f64; 2]) {
    let names = MassOnCarExtendedOriginal::UNKNOWNS;
    let cols = [index_of(&names, "s1"), index_of(&names, "s2")];
    let stride = (dt / H_REF).round() as usize;
    let (mut err, mut rem, mut lead) = ([0.0f64; 2], [0.0f64; 2], [0.0f64; 2]);
    for (n, w) in states.iter().enumerate() {
        let InternalSample { eta, lead: e, .. } = reference[n * stride];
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
    let max_s = [0, 1].map(|r| reference.iter().fold(0.0f64, |m, x| m.max(x.eta[r].abs())));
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
            let z = w[x1] + w[s1] + w[s2] * CASE_2.alpha.cos();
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
    let src = MASS_ON_CAR_EXTENDED.source;
    let mut models = servo_model::compile_source(src, &Default::default()).expect("compiles");
    let model = models
        .remove(0)
        .with_parameters(&CASE_2_VALUES)
        .expect("parameter values");
    servo_model::tape(&model, servo_model::FormulationKind::Extended).expect("the extended tape")
}

/// max_n |s_i − s_i,ref| (i = 1, 2) of the extended form under `method` at step `dt`.
fn extended_errors(
    method: Method,
    dt: f64,
    traj: &Smoothstep,
    reference: &[InternalSample],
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
                let eta = reference[it.steps() * stride].eta;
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
    let traj = Smoothstep {
        s: 8,
        ..trajectory()
    };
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
