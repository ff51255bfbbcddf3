//! `FixedEuler` (implicit Euler on arrays sized at compile time) against the general
//! `Integrator`: the same states, ẇ and Newton statistics to the last bit at every step, on
//! a linear model (the Newton matrix factored once) and on the nonlinear crane (factored at
//! every iteration, the first iterate extrapolated); its accuracy against the seed's exact
//! input (Eq. 4.7); and its errors, which leave it at its last good state.

use models::{Crane, MassOnCar};
use servo_runtime::{
    Buffers, Dae, FixedEuler, Integrator, Method, NewtonOptions, PreparedSmoothstep, SolveError,
    consistent_initial_values, reference_signals,
};
use servo_seed::experiments::{crane, mass_on_car};

/// The consistent initial values of `dae` at t = 0 along `trajs`, from `guess`.
fn initial_values<D: Dae>(
    dae: &mut D,
    trajs: &[PreparedSmoothstep],
    guess: fn(&str) -> f64,
) -> Vec<f64> {
    let (n, kn) = (dae.dimension(), dae.known_len());
    let mut k = vec![0.0; kn];
    reference_signals(trajs, dae.reference_orders(), 0.0, &mut k);
    let mut w: Vec<f64> = (0..n).map(|i| guess(dae.unknown_name(i))).collect();
    let (mut real, mut pivots) = (
        vec![0.0; Buffers::real_len(n, kn)],
        vec![0; Buffers::pivots_len(n)],
    );
    consistent_initial_values(
        dae,
        0.0,
        &k,
        &mut w,
        &mut Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
        NewtonOptions::default(),
    )
    .unwrap();
    w
}

/// `steps` steps of `method` at `dt` on both integrators from the same consistent start,
/// compared bit for bit after every step. Returns the number of Newton iterations.
fn same_steps<D: Dae + Clone, const N: usize, const K: usize>(
    mut dae: D,
    trajs: &[PreparedSmoothstep],
    guess: fn(&str) -> f64,
    method: Method,
    dt: f64,
    steps: usize,
) -> usize {
    let w0 = initial_values(&mut dae, trajs, guess);
    let (n, kn) = (dae.dimension(), dae.known_len());
    let orders = dae.reference_orders().to_vec();
    let options = NewtonOptions::default();
    let (mut real, mut pivots) = (
        vec![0.0; Buffers::real_len(n, kn)],
        vec![0; Buffers::pivots_len(n)],
    );
    let mut general = Integrator::new(
        dae.clone(),
        method,
        options,
        0.0,
        &w0,
        Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
    )
    .unwrap();
    let mut fixed =
        FixedEuler::<D, N, K>::new(dae, method, options, 0.0, w0.clone().try_into().unwrap())
            .unwrap();
    let mut iterations = 0;
    for step in 1..=steps {
        let a = general
            .step_with(dt, |t, k| reference_signals(trajs, &orders, t, k))
            .unwrap();
        let b = fixed
            .step_with(dt, |t, k| reference_signals(trajs, &orders, t, k))
            .unwrap();
        assert_eq!(a, b, "step {step}: Newton statistics");
        assert_eq!(general.time().to_bits(), fixed.time().to_bits());
        for (i, (x, y)) in general.state().iter().zip(fixed.state()).enumerate() {
            assert_eq!(
                x.to_bits(),
                y.to_bits(),
                "step {step}, unknown {i}: {x} vs {y}"
            );
        }
        iterations += b.iterations;
    }
    assert_eq!(fixed.steps(), steps);
    iterations
}

fn zero(_: &str) -> f64 {
    0.0
}

#[test]
fn linear_model_matches_the_general_integrator_to_the_bit() {
    let traj = [mass_on_car::trajectory().prepare()];
    let dae = MassOnCar::default().original();
    for method in [Method::ImplicitEuler, Method::LinearImplicitEuler] {
        let iterations = same_steps::<_, 5, 1>(dae, &traj, zero, method, 0.01, 1000);
        // An affine system: one update per step (the residual is then at rounding level).
        assert_eq!(iterations, 1000);
    }
    // The projected form reads z_d, ż_d, z̈_d.
    let dae = MassOnCar::default().projected();
    same_steps::<_, 5, 3>(dae, &traj, zero, Method::ImplicitEuler, 0.01, 1000);
}

#[test]
fn nonlinear_crane_matches_the_general_integrator_to_the_bit() {
    let trajs = crane::SLOW.trajectories().map(|t| t.prepare());
    let crane = Crane::default();
    let iterations = same_steps::<_, { models::CraneOriginal::N }, { models::CraneOriginal::KNOWN }>(
        crane.original(),
        &trajs,
        crane::initial_guess,
        Method::ImplicitEuler,
        0.01,
        600,
    );
    // The Jacobian changes along the motion: Newton takes more than one update at some
    // steps, so the extrapolated first iterate and the refactoring are both exercised.
    assert!(iterations > 600, "{iterations} iterations");
    same_steps::<_, { models::CraneSubstituted::N }, { models::CraneSubstituted::KNOWN }>(
        crane.substituted(),
        &trajs,
        crane::initial_guess,
        Method::ImplicitEuler,
        0.005,
        1200,
    );
    same_steps::<_, { models::CraneSubstituted::N }, { models::CraneSubstituted::KNOWN }>(
        crane.substituted(),
        &trajs,
        crane::initial_guess,
        Method::LinearImplicitEuler,
        0.01,
        600,
    );
}

/// The largest |F − F_exact| (Eq. 4.7) over the seed's motion at step `dt`.
fn input_error(dt: f64) -> f64 {
    let plain = mass_on_car::trajectory();
    let traj = [plain.prepare()];
    let mut dae = MassOnCar::default().original();
    let w0 = initial_values(&mut dae, &traj, zero);
    let mut euler = FixedEuler::<_, 5, 1>::new(
        dae,
        Method::ImplicitEuler,
        NewtonOptions::default(),
        0.0,
        w0.try_into().unwrap(),
    )
    .unwrap();
    let steps = (mass_on_car::T_END / dt).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        let mut k = [0.0];
        reference_signals(&traj, &[0], euler.time() + dt, &mut k);
        euler.step(dt, &k).unwrap();
        let exact = mass_on_car::exact_input(&plain, euler.time());
        worst = worst.max((euler.state()[4] - exact).abs());
    }
    worst
}

/// Implicit Euler is first order in the input of the index-3 original form: halving Δt
/// halves the error against the exact input.
#[test]
fn the_input_converges_with_order_one_to_the_exact_input() {
    let errors: Vec<f64> = [0.02, 0.01, 0.005].into_iter().map(input_error).collect();
    for pair in errors.windows(2) {
        let order = (pair[0] / pair[1]).log2();
        assert!(
            (order - 1.0).abs() < 0.15,
            "errors {errors:?}, order {order}"
        );
    }
}

fn bad<T>(r: Result<T, SolveError>) -> bool {
    matches!(r, Err(SolveError::BadArgument(_)))
}

#[test]
fn wrong_uses_are_refused() {
    let dae = MassOnCar::default().original();
    let w0 = [0.5, 0.0, 0.0, 0.0, 0.0];
    let options = NewtonOptions::default();
    // Sizes that are not the model's.
    assert!(bad(FixedEuler::<_, 5, 3>::new(
        dae,
        Method::ImplicitEuler,
        options,
        0.0,
        w0
    )));
    assert!(bad(FixedEuler::<_, 4, 1>::new(
        dae,
        Method::ImplicitEuler,
        options,
        0.0,
        [0.0; 4]
    )));
    // A start that is not finite.
    for (t0, bad_w0) in [(0.0, [f64::NAN, 0.0, 0.0, 0.0, 0.0]), (f64::INFINITY, w0)] {
        assert!(bad(FixedEuler::<_, 5, 1>::new(
            dae,
            Method::ImplicitEuler,
            options,
            t0,
            bad_w0
        )));
    }
    // Methods other than (linear) implicit Euler.
    for method in [Method::Bdf(2), Method::RadauIIA(3)] {
        assert!(bad(FixedEuler::<_, 5, 1>::new(
            dae, method, options, 0.0, w0
        )));
    }
    // The extended form picks dummy derivatives at run time: the general Integrator's job.
    let extended = MassOnCar::default()
        .extended()
        .expect("the mass-on-car has an index-1 form");
    assert!(extended.dummy_derivatives().is_some());
    let n = extended.dimension();
    assert_eq!(n, models::MassOnCarIndex1::N);
    assert!(bad(FixedEuler::<
        _,
        { models::MassOnCarIndex1::N },
        { models::MassOnCarIndex1::KNOWN },
    >::new(
        extended,
        Method::ImplicitEuler,
        options,
        0.0,
        [0.0; models::MassOnCarIndex1::N]
    )));
}

#[test]
fn a_failed_step_leaves_the_last_good_state() {
    let traj = [mass_on_car::trajectory().prepare()];
    let mut dae = MassOnCar::default().original();
    let w0: [f64; 5] = initial_values(&mut dae, &traj, zero).try_into().unwrap();
    let options = NewtonOptions::default();
    let mut euler =
        FixedEuler::<_, 5, 1>::new(dae, Method::ImplicitEuler, options, 0.0, w0).unwrap();
    let mut twin =
        FixedEuler::<_, 5, 1>::new(dae, Method::ImplicitEuler, options, 0.0, w0).unwrap();
    let k = |t: f64| {
        let mut k = [0.0];
        reference_signals(&traj, &[0], t, &mut k);
        k
    };
    for _ in 0..10 {
        euler.step(0.01, &k(euler.time() + 0.01)).unwrap();
        twin.step(0.01, &k(twin.time() + 0.01)).unwrap();
    }
    let (state, time) = (*euler.state(), euler.time());
    // Bad step sizes and a non-finite reference: errors, nothing changed.
    for dt in [0.0, -0.01, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            euler.step(dt, &k(1.0)),
            Err(SolveError::BadArgument(_))
        ));
    }
    assert!(matches!(
        euler.step(0.01, &[f64::NAN]),
        Err(SolveError::NonFinite { step: 11, .. })
    ));
    assert_eq!(euler.state(), &state);
    assert_eq!(euler.time(), time);
    assert_eq!(euler.steps(), 10);
    // It goes on exactly as one that never failed.
    for _ in 0..10 {
        euler.step(0.01, &k(euler.time() + 0.01)).unwrap();
        twin.step(0.01, &k(twin.time() + 0.01)).unwrap();
        assert_eq!(euler.state(), twin.state());
    }
}
