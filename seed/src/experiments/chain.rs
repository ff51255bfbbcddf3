//! Sect. 4.3: the undamped f-mass chain (Table 5; Figs. 13–15), and long chains in the
//! extended form (beyond the seed).

use std::ops::RangeInclusive;

use servo_runtime::{FormulationKind, Method, Smoothstep};

use super::Solve;
use crate::rational::Q;
use crate::references::chain::Reference;

/// Equal masses, springs and dampers of the chain (Sect. 4.3: m_i = m, k_i = k, d_i = d).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    /// m (kg).
    pub m: Q,
    /// k (N/m).
    pub k: Q,
    /// d (N s/m).
    pub d: Q,
}

/// Table 5: m = 1 kg, k = 5 N/m, d = 0 (the model file's defaults).
pub const TABLE_5: Parameters = Parameters {
    m: Q::int(1),
    k: Q::int(5),
    d: Q::int(0),
};

/// The end of every run (s): the transition time t_f of [`trajectory`].
pub const T_END: f64 = 15.0;

/// z_d from 0 to 2 m in 15 s (Fig. 13), smoothstep with s = 2f, the relative degree of
/// the undamped chain, so that F is continuous.
pub fn trajectory(f: usize) -> Smoothstep {
    Smoothstep {
        z0: 0.0,
        z1: 2.0,
        t0: 0.0,
        tf: T_END,
        s: 2 * f,
    }
}

/// The analytic inverse of the f-mass chain at Table 5 along [`trajectory`] (Eq. 4.74
/// generalized to f masses by the elimination of Eqs. 4.70–4.73).
pub fn reference(f: usize) -> Reference {
    Reference::new(f, TABLE_5.m, TABLE_5.k, trajectory(f))
}

/// The DAE index of the chain's forms (Sect. 4.3): 2f + 1 for the original, two less for
/// the projected and the substituted ones (index reduction); 1 for the extended one.
pub fn index(kind: FormulationKind, f: usize) -> usize {
    match kind {
        FormulationKind::Original => 2 * f + 1,
        FormulationKind::Projected | FormulationKind::Substituted => 2 * f - 1,
        FormulationKind::Extended => 1,
        FormulationKind::Forward => 0,
    }
}

/// Fig. 13: f = 2 masses in the original form by implicit Euler at Δt = 0.01 s.
pub const FIG_13: Solve = Solve {
    kind: FormulationKind::Original,
    method: Method::ImplicitEuler,
    dt: 0.01,
};

/// Fig. 13: the number of masses.
pub const FIG_13_MASSES: usize = 2;

/// Figs. 14 and 15: the numbers of masses.
pub const FIG_14_MASSES: [usize; 3] = [2, 3, 4];

/// Figs. 14 and 15: the forms with the seed's labels (orig, proj, subs).
pub const FIG_14_FORMULATIONS: [(FormulationKind, &str); 3] = [
    (FormulationKind::Original, "orig"),
    (FormulationKind::Projected, "proj"),
    (FormulationKind::Substituted, "subs"),
];

/// Figs. 14 and 15: the step sizes, implicit Euler.
pub const FIG_14_STEPS: [f64; 5] = [0.1, 0.05, 0.02, 0.01, 0.005];

/// Beyond the seed: the numbers of masses of the long chains (index 2f + 1 up to 21).
pub const LONG_CHAIN_MASSES: RangeInclusive<usize> = 2..=10;

/// Beyond the seed: the largest f the seed solves (implicit Euler, original form).
pub const SEED_MAX_MASSES: usize = 4;

/// Beyond the seed: the step of the long chains (s).
pub const LONG_CHAIN_DT: f64 = 0.01;

/// Beyond the seed: the methods on the extended (index-1) form of the long chains.
pub const LONG_CHAIN_METHODS: [(&str, Method); 4] = [
    ("implicit Euler", Method::ImplicitEuler),
    ("BDF3", Method::Bdf(3)),
    ("BDF5", Method::Bdf(5)),
    ("Radau IIA, 3 stages", Method::RadauIIA(3)),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trajectories_are_valid_smoothsteps() {
        for f in LONG_CHAIN_MASSES {
            let s = trajectory(f);
            assert_eq!(Smoothstep::new(s.z0, s.z1, s.t0, s.tf, s.s), Ok(s));
        }
    }
}
