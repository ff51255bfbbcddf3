//! Sect. 4.2: the extended mass-on-car (Table 3), its zero dynamics (Fig. 8) and case 2 at
//! α = 45° with damping (Figs. 9–11).

use std::f64::consts::FRAC_PI_4;
use std::ops::RangeInclusive;

use servo_runtime::{FormulationKind, Method, Smoothstep};

use super::Solve;
use crate::references::extended::{InternalSample, Parameters, internal_reference};

/// Table 3 with d1 = d2 = 0 and α = 0 (the model file's defaults).
pub const TABLE_3: Parameters = Parameters {
    m1: 1.0,
    m2: 1.0,
    m3: 2.0,
    k1: 5.0,
    k2: 5.0,
    d1: 0.0,
    d2: 0.0,
    alpha: 0.0,
};

/// Case 2 of Figs. 9–11: Table 3 with d1 = d2 = 1 N s/m at α = 45°.
pub const CASE_2: Parameters = Parameters {
    d1: 1.0,
    d2: 1.0,
    alpha: FRAC_PI_4,
    ..TABLE_3
};

/// [`CASE_2`] as parameter values of the model file (exact constants; the others keep
/// their defaults, [`TABLE_3`]).
pub const CASE_2_VALUES: [(&str, &str); 3] = [("alpha", "pi/4"), ("d1", "1"), ("d2", "1")];

/// The end of the runs of Figs. 9–11 (s): the transition time t_f of [`trajectory`].
pub const T_END: f64 = 15.0;

/// z_d from 1 to 4 m in 15 s (Fig. 9): smoothstep with s = 3 = r.
pub fn trajectory() -> Smoothstep {
    Smoothstep {
        z0: 1.0,
        z1: 4.0,
        t0: 0.0,
        tf: T_END,
        s: 3,
    }
}

/// Figs. 9 and 10: the original form (Eqs. 4.22, 4.23, 4.25) by implicit Euler at
/// Δt = 0.01 s.
pub const FIG_9: Solve = Solve {
    kind: FormulationKind::Original,
    method: Method::ImplicitEuler,
    dt: 0.01,
};

/// Fig. 11: the same at Δt = 0.1 s, where implicit Euler's error shows.
pub const FIG_11: Solve = Solve { dt: 0.1, ..FIG_9 };

/// The step of the RK4 reference of Eq. 4.37 (Figs. 10, 11) (s).
pub const REFERENCE_STEP: f64 = 1e-3;

/// The reference of Figs. 10 and 11: Eq. 4.37 at [`CASE_2`] driven by [`trajectory`]'s z̈_d,
/// by RK4 with [`REFERENCE_STEP`] up to `t_end`.
pub fn reference(t_end: f64) -> Vec<InternalSample> {
    internal_reference(&CASE_2, &trajectory(), REFERENCE_STEP, t_end)
}

/// Fig. 8: the angles of the root locus (degrees), at d1 = 1.
pub const FIG_8_DEGREES: RangeInclusive<u32> = 5..=89;

/// Fig. 8: d1 (an exact constant).
pub const FIG_8_D1: &str = "1";

/// Fig. 8: the values of d2 (label, exact constant): lightly damped, the limit
/// d̂2 = 2 √(k2 m3) sin α at 45° (Sect. 4.2), strongly damped.
pub const FIG_8_D2: [(&str, &str); 3] = [
    ("d2 = 1", "1"),
    (
        "d2 = d̂2 = 2 sqrt(k2 m3) sin 45° ≈ 4.47",
        "2*sqrt(10)*sin(pi/4)",
    ),
    ("d2 = 6", "6"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_trajectory_is_a_valid_smoothstep() {
        let s = trajectory();
        assert_eq!(Smoothstep::new(s.z0, s.z1, s.t0, s.tf, s.s), Ok(s));
    }

    /// d̂2 = 2 √(k2 m3) sin 45° at Table 3 is 2 √10 sin(π/4) = √20 ≈ 4.47.
    #[test]
    fn fig_8_limit_damping() {
        let d_hat = 2.0 * (TABLE_3.k2 * TABLE_3.m3).sqrt() * FRAC_PI_4.sin();
        assert!((d_hat - 20f64.sqrt()).abs() < 1e-14);
        assert!((d_hat - 4.47).abs() < 0.005);
    }
}
