//! Sect. 4.1: the mass-on-car in its flat case (Table 2, α = 0, d = 0; Figs. 4–6), and
//! servo's higher-order methods on it (beyond the seed).

use servo_runtime::{FormulationKind, Method, Smoothstep, Trajectory};

use super::{MASS_ON_CAR, MASS_ON_CAR_REDUNDANT, ModelFile, Solve};
use crate::references::mass_on_car::{Parameters, flat_input};

/// Table 2: m1 = m2 = 1 kg, k = 5 N/m, d = 0 (the model files' defaults, with α = 0).
pub const TABLE_2: Parameters = Parameters {
    m1: 1.0,
    m2: 1.0,
    k: 5.0,
    d: 0.0,
};

/// The end of every run (s): the transition time t_f of [`trajectory`].
pub const T_END: f64 = 10.0;

/// z_d from 0.5 to 2.5 m in 10 s (Fig. 4): smoothstep with s = 4 = r, so F is continuous.
pub fn trajectory() -> Smoothstep {
    smoothstep(4)
}

fn smoothstep(s: usize) -> Smoothstep {
    Smoothstep {
        z0: 0.5,
        z1: 2.5,
        t0: 0.0,
        tf: T_END,
        s,
    }
}

/// F_exact(t) of Eq. 4.7 at Table 2 along `traj` (z_d and its derivatives up to z_d⁽⁴⁾).
pub fn exact_input(traj: &Smoothstep, t: f64) -> f64 {
    let mut d = [0.0; 5];
    traj.derivatives(t, &mut d);
    flat_input(&TABLE_2, &d)
}

/// Fig. 4: the substituted form by implicit Euler at Δt = 0.01 s.
pub const FIG_4: Solve = Solve {
    kind: FormulationKind::Substituted,
    method: Method::ImplicitEuler,
    dt: 0.01,
};

/// A formulation of Fig. 5: the seed's name for it, the model file and the form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Formulation {
    /// The seed's name (ODE, ODE proj, DAE, DAE subs), with the coordinates and the form.
    pub name: &'static str,
    /// Minimal or redundant coordinates.
    pub model: ModelFile,
    /// The form.
    pub kind: FormulationKind,
}

/// Fig. 5: the seed's four formulations and the substituted minimal one (beyond the seed).
pub const FIG_5_FORMULATIONS: [Formulation; 5] = [
    Formulation {
        name: "ODE (minimal, original)",
        model: MASS_ON_CAR,
        kind: FormulationKind::Original,
    },
    Formulation {
        name: "ODE proj (minimal, projected)",
        model: MASS_ON_CAR,
        kind: FormulationKind::Projected,
    },
    Formulation {
        name: "ODE subs (minimal, substituted; beyond the seed)",
        model: MASS_ON_CAR,
        kind: FormulationKind::Substituted,
    },
    Formulation {
        name: "DAE (redundant, original)",
        model: MASS_ON_CAR_REDUNDANT,
        kind: FormulationKind::Original,
    },
    Formulation {
        name: "DAE subs (redundant, substituted)",
        model: MASS_ON_CAR_REDUNDANT,
        kind: FormulationKind::Substituted,
    },
];

/// Fig. 5: the step sizes of e_max = max_t |F − F_exact| (Eq. 4.20), implicit Euler.
pub const FIG_5_STEPS: [f64; 7] = [0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001];

/// Fig. 6: the step at which rounding noise shows in the index-5 redundant DAE and not in
/// its substituted form. The seed sees it from 0.005 s; with servo's Newton test (at least
/// one update, scaled update or backward-error residual) it shows at 0.001 s.
pub const FIG_6_DT: f64 = 0.001;

/// Beyond the seed: z_d as in [`trajectory`] but with s = 6, smooth enough for the
/// higher-order methods.
pub fn higher_order_trajectory() -> Smoothstep {
    smoothstep(6)
}

/// Beyond the seed: the fixed-step methods on the substituted form (index 3).
pub const HIGHER_ORDER_METHODS: [(&str, Method); 7] = [
    ("implicit Euler", Method::ImplicitEuler),
    ("BDF2", Method::Bdf(2)),
    ("BDF3", Method::Bdf(3)),
    ("BDF4", Method::Bdf(4)),
    ("BDF5", Method::Bdf(5)),
    ("Radau IIA, 2 stages", Method::RadauIIA(2)),
    ("Radau IIA, 3 stages", Method::RadauIIA(3)),
];

/// Beyond the seed: the step sizes of the higher-order methods.
pub const HIGHER_ORDER_STEPS: [f64; 3] = [0.04, 0.02, 0.01];

/// Beyond the seed: e_max is taken over t ≥ 1 s, after the methods' start-up layer.
pub const HIGHER_ORDER_FROM: f64 = 1.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trajectories_are_valid_smoothsteps() {
        for s in [trajectory(), higher_order_trajectory()] {
            assert_eq!(Smoothstep::new(s.z0, s.z1, s.t0, s.tf, s.s), Ok(s));
        }
    }
}
