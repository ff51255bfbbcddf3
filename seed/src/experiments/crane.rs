//! Beyond the seed: the planar overhead crane, nonlinear and constrained, in redundant
//! coordinates (`models/crane.servo`: a geometric constraint, so no projected form) and in
//! minimal coordinates (`models/large/crane_minimal.servo`: the same crane, every form). Both are
//! flat with respect to the load position; [`reference`] is their common exact inverse.

use servo_runtime::{FormulationKind, Method, Smoothstep, Trajectory};

use super::{CRANE, CRANE_MINIMAL, ModelFile};
use crate::references::crane::{Inverse, Parameters, flat_inverse};

/// The defaults of both crane files: mc = 10 kg, J = 1, mL = 2 kg, g = 9.81 m/s².
pub const PARAMETERS: Parameters = Parameters {
    mc: 10.0,
    j: 1.0,
    ml: 2.0,
    g: 9.81,
};

/// The end of every run (s): the transition time of [`trajectories`].
pub const T_END: f64 = 2.0;

/// The load from (0, −4) to (1, −3) in 2 s (the rope shortens by about 1 m while the load
/// moves 1 m sideways), smoothsteps with s = 10.
///
/// Why these: a method's error in the input of an index-3 form is C Δt^p, and rounding adds
/// about ε |x| (Σ|α_j|)² / Δt² (two numerical derivatives of positions known to ε |x|; 7e-7
/// of F1 for BDF5 at Δt = 0.001, with `crane_orders`): a motion as fast as this one keeps the
/// error of BDF5 above that floor down to Δt = 0.0025, where a 6 s motion falls below it
/// already at 0.005. And BDF-k's error in the first steps is of the size of z_d's derivatives
/// of orders up to about k + 4 at t0: a smoothstep with s = 6 (z_d⁽⁷⁾ jumps at t0) limits
/// BDF4 and BDF5 to order 3 there, s = 10 does not.
pub fn trajectories() -> [Smoothstep; 2] {
    let step = |z0, z1| Smoothstep {
        z0,
        z1,
        t0: 0.0,
        tf: T_END,
        s: 10,
    };
    [step(0.0, 1.0), step(-4.0, -3.0)]
}

/// A guess for the consistent initialization by unknown name: the exact state and inputs
/// at t0 (the rope of positive length, the load below the trolley; the static equilibrium
/// has a mirrored solution with l < 0, where F2 changes sign), zero for every other unknown
/// (velocities, dummy derivatives).
pub fn initial_guess(name: &str) -> f64 {
    let e = reference(0.0);
    let [x, y] = trajectories();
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

/// The exact inverse along [`trajectories`] at `t`.
pub fn reference(t: f64) -> Inverse {
    let [x, y] = trajectories();
    let (mut zx, mut zy) = ([0.0; 5], [0.0; 5]);
    x.derivatives(t, &mut zx);
    y.derivatives(t, &mut zy);
    flat_inverse(&PARAMETERS, &zx, &zy)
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
