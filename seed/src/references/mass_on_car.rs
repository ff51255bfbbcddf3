//! The mass-on-car (Sect. 4.1, Eqs. 4.2–4.5) in its differentially flat case, α = 0 and
//! d = 0: the analytic inverse Eq. 4.7.
//!
//! By hand from Eq. 4.3 at α = 0, d = 0 (M = [[m1 + m2, m2], [m2, m2]], forces
//! [0, −k s1], B = [1, 0]) with the output z = x1 + s1 (Eq. 4.4): row 2 is
//! m2 (ẍ1 + s̈1) = m2 z̈ = −k s1, so s1 = −m2 z̈/k and x1 = z − s1; row 1 is
//! (m1 + m2) ẍ1 + m2 s̈1 = F, so F = (m1 + m2) z̈ − m1 s̈1 = (m1 + m2) z̈ + (m1 m2/k) z⁽⁴⁾.
//! At α = 0 the mass-on-car is the free 2-mass chain (no wall spring) driven at the car and
//! observed at mass 2, which the tests check against the chain's elimination
//! ([`crate::references::chain::elimination`] with masses [m2, m1] and springs [0, k]).

/// The parameters of Table 2 (m1 the car, m2 the mass on it, the spring k and damper d).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    /// m1 (kg).
    pub m1: f64,
    /// m2 (kg).
    pub m2: f64,
    /// k (N/m).
    pub k: f64,
    /// d (N s/m); Eq. 4.7 holds for d = 0.
    pub d: f64,
}

/// Eq. 4.7, F_exact = (m1 + m2) z̈_d + (m1 m2 / k) z_d⁽⁴⁾, from `d` = [z_d, ż_d, …, z_d⁽⁴⁾]
/// (α = 0; panics unless p.d = 0, where the inverse is not flat). Evaluated as
/// (m1 + m2) z̈_d + m1 m2 z_d⁽⁴⁾ / k.
pub fn flat_input(p: &Parameters, d: &[f64]) -> f64 {
    assert!(p.d == 0.0, "Eq. 4.7 is the undamped (flat) case");
    (p.m1 + p.m2) * d[2] + p.m1 * p.m2 * d[4] / p.k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poly;
    use crate::rational::Q;
    use crate::references::chain;

    const P: Parameters = Parameters {
        m1: 1.3,
        m2: 0.7,
        k: 6.5,
        d: 0.0,
    };

    /// Eq. 4.7 against Eq. 4.3 at α = 0, d = 0 written out with the operators of the module
    /// comment: s1 = −m2 z̈/k, x1 = z − s1.
    #[test]
    fn eq_4_7_solves_eq_4_3() {
        for d in [[0.3, -0.4, -1.2, 0.8, 2.5], [1.7, 0.2, 0.4, -0.6, -0.9]] {
            let (s1, s1dd) = (-P.m2 * d[2] / P.k, -P.m2 * d[4] / P.k);
            let x1dd = d[2] - s1dd;
            let f = flat_input(&P, &d);
            // Row 1: (m1 + m2) ẍ1 + m2 s̈1 = F; row 2: m2 ẍ1 + m2 s̈1 = −k s1.
            let row1 = (P.m1 + P.m2) * x1dd + P.m2 * s1dd - f;
            let row2 = P.m2 * x1dd + P.m2 * s1dd + P.k * s1;
            assert!(
                row1.abs() < 1e-13 && row2.abs() < 1e-13,
                "{row1:e}, {row2:e}"
            );
        }
    }

    /// At α = 0 the mass-on-car is a 2-mass chain without the wall spring: chain mass 1 is
    /// the observed mass m2, chain mass 2 the driven car m1, k_1 = 0, k_2 = k. The chain's
    /// elimination (Eqs. 4.70–4.74) gives Eq. 4.7 exactly.
    #[test]
    fn eq_4_7_is_the_chain_elimination_without_the_wall_spring() {
        let (m1, m2, k) = (Q::new(13, 10), Q::new(7, 10), Q::new(13, 2));
        let inv = chain::elimination(&[m2, m1], &[Q::int(0), k]);
        let zero = Q::int(0);
        assert_eq!(inv.force, [zero, zero, m1 + m2, zero, m1 * m2 / k]);
        // x_2 (the car) = z + (m2/k) z̈ = z − s1.
        assert_eq!(inv.x[1], [Q::int(1), zero, m2 / k]);
        // And in f64 at Table 2 (m1 = m2 = 1, k = 5): flat_input is the operator applied.
        let p = Parameters {
            m1: 1.0,
            m2: 1.0,
            k: 5.0,
            d: 0.0,
        };
        let c = poly::to_f64s(&chain::elimination(&[Q::int(1); 2], &[Q::int(0), Q::int(5)]).force);
        let d = [0.5, 0.1, -0.7, 0.3, 2.2];
        let (a, b) = (flat_input(&p, &d), poly::apply(&c, &d, 0));
        assert!((a - b).abs() <= 1e-15 * a.abs(), "{a} vs {b}");
    }
}
