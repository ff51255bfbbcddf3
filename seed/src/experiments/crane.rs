//! Beyond the seed: the planar overhead crane, nonlinear and constrained, in redundant
//! coordinates (`models/crane.servo`: a geometric constraint, so no projected form) and in
//! minimal coordinates (`models/large/crane_minimal.servo`: the same crane, every form). Both are
//! flat with respect to the load position; [`Motion::reference`] is their common exact inverse.

use servo_runtime::{
    Dae, FormulationKind, Method, Schedule, Smoothstep, SolveError, Trajectory, integrate_from,
    reference_signals,
};

use super::{CRANE, CRANE_MINIMAL, ModelFile};
use crate::references::crane::{Inverse, Parameters, flat_inverse};

/// The defaults of both crane files: mc = 10 kg, J = 1, mL = 2 kg, g = 9.81 m/s².
pub const PARAMETERS: Parameters = Parameters {
    mc: 10.0,
    j: 1.0,
    ml: 2.0,
    g: 9.81,
};

/// A motion of the load from (0, −4) to (1, −3) m, from rest (the rope vertical) to rest:
/// smoothsteps of `duration` seconds and smoothness `s` in both coordinates (the rope
/// shortens by about 1 m while the load moves 1 m sideways). Every run ends at the end of the
/// motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// The transition time tf (s), from t0 = 0.
    pub duration: f64,
    /// The smoothstep order.
    pub s: usize,
}

/// The order study's motion: 2 s, s = 10.
///
/// Why: a method's error in the input of an index-3 form is C Δt^p, and rounding adds about
/// ε |x| (Σ_j |α_j|)² / Δt² (two numerical derivatives of positions known to ε |x|); a motion
/// this fast keeps BDF5's error above that floor down to Δt = 0.001 (where [`SLOW`] reaches
/// it, see `models/tests/crane_orders.rs`). And BDF k's error in its first steps grows with
/// z_d's derivatives at t0 of orders up to about k + 4: with s = 6 (z_d⁽⁷⁾ jumps at t0) BDF4
/// and BDF5 fall to order 3 over the whole run, with s = 10 they do not.
pub const FAST: Motion = Motion {
    duration: 2.0,
    s: 10,
};

/// The motion issue 16 measured on: 6 s, s = 6.
pub const SLOW: Motion = Motion {
    duration: 6.0,
    s: 6,
};

impl Motion {
    /// The references of the outputs (zx, zy).
    pub fn trajectories(&self) -> [Smoothstep; 2] {
        let step = |z0, z1| Smoothstep {
            z0,
            z1,
            t0: 0.0,
            tf: self.duration,
            s: self.s,
        };
        [step(0.0, 1.0), step(-4.0, -3.0)]
    }

    /// The exact inverse along the motion at `t`.
    pub fn reference(&self, t: f64) -> Inverse {
        let [x, y] = self.trajectories();
        let (mut zx, mut zy) = ([0.0; 5], [0.0; 5]);
        x.derivatives(t, &mut zx);
        y.derivatives(t, &mut zy);
        flat_inverse(&PARAMETERS, &zx, &zy)
    }

    /// The relative e_max of the inputs of a crane form `dae` (with unknowns `F1`, `F2`, read
    /// `orders` derivatives of each reference) solved by `method` at `dt` along this motion,
    /// against the flat inverse: max over F1 and F2 of max_t |F − F_exact| / max_t |F_exact|.
    /// The consistent initialization starts from [`initial_guess`].
    pub fn input_error<D: Dae>(
        &self,
        dae: D,
        orders: &[usize],
        method: Method,
        dt: f64,
    ) -> Result<f64, SolveError> {
        let column = |name: &str| (0..dae.dimension()).find(|&i| dae.unknown_name(i) == name);
        let (Some(f1), Some(f2)) = (column("F1"), column("F2")) else {
            return Err(SolveError::BadArgument(
                "the form has no unknowns F1 and F2",
            ));
        };
        let guess: Vec<f64> = (0..dae.dimension())
            .map(|i| initial_guess(dae.unknown_name(i)))
            .collect();
        let trajectories = self.trajectories();
        let schedule = Schedule::until(method, 0.0, self.duration, dt);
        let (mut worst, mut scale) = ([0.0f64; 2], [0.0f64; 2]);
        integrate_from(
            dae,
            &schedule,
            Some(&guess),
            |t, out| reference_signals(&trajectories, orders, t, out),
            |it, _| {
                let exact = self.reference(schedule.time(it.steps()));
                for (i, (c, e)) in [(f1, exact.f1), (f2, exact.f2)].into_iter().enumerate() {
                    worst[i] = worst[i].max((it.state()[c] - e).abs());
                    scale[i] = scale[i].max(e.abs());
                }
            },
        )?;
        Ok((worst[0] / scale[0]).max(worst[1] / scale[1]))
    }
}

/// A guess for the consistent initialization by unknown name: the exact state and inputs
/// at t0, at rest with the rope vertical (positive length, the load below the trolley; the
/// static equilibrium has a mirrored solution with l < 0, where F2 changes sign), zero for
/// every other unknown (velocities, dummy derivatives).
pub fn initial_guess(name: &str) -> f64 {
    let e = FAST.reference(0.0);
    let [x, y] = FAST.trajectories();
    let (zx, zy) = (x.z0, y.z0);
    match name {
        "xc" => e.xc,
        "l" => e.l,
        "xL" => zx,
        "yL" => zy,
        "phi" => (zx - e.xc).atan2(-zy),
        "lambda1" => e.lambda,
        "F1" => e.f1,
        "F2" => e.f2,
        _ => 0.0,
    }
}

/// The crane's forms the order study runs, with the order each method has in the inputs
/// there: index 3 for the substituted and projected forms (Radau IIA with s stages drops to
/// s − 1 in an index-3 algebraic variable), index 1 for the extended form.
pub const FORMS: [(ModelFile, FormulationKind); 5] = [
    (CRANE, FormulationKind::Substituted),
    (CRANE_MINIMAL, FormulationKind::Substituted),
    (CRANE_MINIMAL, FormulationKind::Projected),
    (CRANE, FormulationKind::Extended),
    (CRANE_MINIMAL, FormulationKind::Extended),
];

/// The methods of the order study.
pub const METHODS: [(&str, Method); 7] = [
    ("implicit Euler", Method::ImplicitEuler),
    ("BDF2", Method::Bdf(2)),
    ("BDF3", Method::Bdf(3)),
    ("BDF4", Method::Bdf(4)),
    ("BDF5", Method::Bdf(5)),
    ("Radau IIA, 2 stages", Method::RadauIIA(2)),
    ("Radau IIA, 3 stages", Method::RadauIIA(3)),
];

/// The step sizes of the order study (s); the fitted order is the least-squares slope of
/// log e_max against log Δt over them.
pub const STEPS: [f64; 4] = [0.02, 0.01, 0.005, 0.0025];

/// The order of `method` in the inputs of an index-1 (`index1`) or index-3 form.
pub fn order_in_the_inputs(method: Method, index1: bool) -> usize {
    match method {
        Method::ImplicitEuler | Method::LinearImplicitEuler => 1,
        Method::Bdf(k) => k as usize,
        Method::RadauIIA(s) if index1 => 2 * s as usize - 1,
        Method::RadauIIA(s) => s as usize - 1,
    }
}
