//! A step never allocates: a counting global allocator over 1000 implicit-Euler steps of a
//! generated model (buffers on the stack). Only the test's own thread is counted: the test
//! harness's main thread allocates now and then while it waits (on a loaded machine), which
//! says nothing about the steps.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use models::Chain;
use servo_runtime::{Buffers, Integrator, Method, NewtonOptions, Smoothstep, Trajectory};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations count (a const initializer: reading it allocates
    /// nothing, so the allocator may).
    static COUNTED: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn thousand_steps_allocate_nothing() {
    const N: usize = 5;
    let mut real = [0.0; Buffers::real_len(N, 1)];
    let mut pivots = [0usize; Buffers::pivots_len(N)];
    let traj = Smoothstep::new(0.0, 2.0, 0.0, 15.0, 4).unwrap();
    let w0 = [0.0; N];
    let mut it = Integrator::new(
        Chain::default().original(),
        Method::ImplicitEuler,
        NewtonOptions::default(),
        0.0,
        &w0,
        Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
    )
    .unwrap();
    let mut k = [0.0; 1];
    COUNTED.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for i in 1..=1000 {
        traj.derivatives(i as f64 * 0.01, &mut k);
        it.step(0.01, &k).unwrap();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(false));
    assert_eq!(after - before, 0, "allocations during 1000 steps");
    assert!(it.state()[0] > 0.0);
}

/// The same on `FixedEuler`, with the nonlinear crane (Jacobians evaluated and factored at
/// every iteration) and a prepared reference.
#[test]
fn thousand_fixed_size_steps_allocate_nothing() {
    use models::{Crane, CraneSubstituted};
    use servo_runtime::{FixedEuler, reference_signals};
    use servo_seed::experiments::crane;
    let trajs = crane::SLOW.trajectories().map(|t| t.prepare());
    let dae = Crane::default().substituted();
    let w0: [f64; CraneSubstituted::N] =
        core::array::from_fn(|i| crane::initial_guess(CraneSubstituted::UNKNOWNS[i]));
    let mut euler = FixedEuler::<_, { CraneSubstituted::N }, { CraneSubstituted::KNOWN }>::new(
        dae,
        Method::ImplicitEuler,
        NewtonOptions::default(),
        0.0,
        w0,
    )
    .unwrap();
    let orders = CraneSubstituted::REFERENCE_ORDERS;
    COUNTED.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut iterations = 0;
    for _ in 0..1000 {
        let stats = euler
            .step_with(0.005, |t, k| reference_signals(&trajs, orders, t, k))
            .unwrap();
        iterations += stats.iterations;
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(false));
    assert_eq!(after - before, 0, "allocations during 1000 steps");
    assert!(
        iterations > 1000,
        "the crane is nonlinear: {iterations} iterations"
    );
}

/// A reference that arrives sample by sample: each sample pushed through the state-variable
/// filter, its z_d, ż_d, z̈_d driving the projected mass-on-car on FixedEuler; nothing
/// allocates.
#[test]
fn an_online_reference_through_the_filter_allocates_nothing() {
    use models::{MassOnCar, MassOnCarProjected};
    use servo_runtime::{FixedEuler, StateVariableFilter};
    let dt = 0.01;
    // The projected form reads z_d up to its second derivative; the filter gives r = 4.
    let mut filter = StateVariableFilter::new(4, 5.0 * dt, dt, 0.0, 0.5).unwrap();
    let mut euler = FixedEuler::<_, { MassOnCarProjected::N }, { MassOnCarProjected::KNOWN }>::new(
        MassOnCar::default().projected(),
        Method::ImplicitEuler,
        NewtonOptions::default(),
        0.0,
        [0.5, 0.0, 0.0, 0.0, 0.0],
    )
    .unwrap();
    let sample = |t: f64| 0.5 + 0.25 * (1.0 - (-t).exp());
    let mut derivatives = [0.0; 5];
    COUNTED.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for i in 1..=1000 {
        filter.push(sample(i as f64 * dt)).unwrap();
        filter.derivatives(&mut derivatives);
        let k = [derivatives[0], derivatives[1], derivatives[2]];
        euler.step(dt, &k).unwrap();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(false));
    assert_eq!(after - before, 0, "allocations during 1000 filtered steps");
    assert!(euler.state()[MassOnCarProjected::F].is_finite());
}

/// A consistent start for a moving reference on the stack: the static equilibrium, the
/// extended form's `moving_start`, the transfer to the projected form; nothing allocates.
#[test]
fn a_moving_start_allocates_nothing() {
    use models::{MassOnCar, MassOnCarIndex1, MassOnCarProjected};
    use servo_runtime::{
        Dae, at_rest, consistent_initial_values, moving_start, reference_signals, transfer_state,
    };
    const N: usize = MassOnCarIndex1::N;
    const K: usize = MassOnCarIndex1::KNOWN;
    let mut real = [0.0; Buffers::real_len(N, K)];
    let mut pivots = [0usize; Buffers::pivots_len(N)];
    let mut extended = MassOnCar::default().extended().unwrap();
    let projected = MassOnCar::default().projected();
    let sine = Sine(0.2, 2.0 * core::f64::consts::PI);
    let (mut k0, mut rest) = ([0.0; K], [0.0; K]);
    let (mut w, mut w0) = ([0.0; N], [0.0; MassOnCarProjected::N]);
    let options = NewtonOptions::default();
    COUNTED.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    reference_signals(&[sine], MassOnCarIndex1::REFERENCE_ORDERS, 0.0, &mut k0);
    rest.copy_from_slice(&k0);
    at_rest(extended.reference_orders(), &mut rest);
    let mut buffers = Buffers {
        real: &mut real,
        pivots: &mut pivots,
    };
    consistent_initial_values(&mut extended, 0.0, &rest, &mut w, &mut buffers, options).unwrap();
    let iterations = moving_start(&mut extended, 0.0, &k0, &mut w, &mut buffers, options).unwrap();
    transfer_state(&extended, &w, &projected, &mut w0).unwrap();
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(false));
    assert_eq!(after - before, 0, "allocations during the start");
    assert!(iterations > 0, "the reference moves: the start moved");
}

/// z_d = a sin(ωt).
struct Sine(f64, f64);

impl Trajectory for Sine {
    fn derivatives(&self, t: f64, out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.0
                * self.1.powi(j as i32)
                * (self.1 * t + j as f64 * core::f64::consts::FRAC_PI_2).sin();
        }
    }
}
