//! The one Newton iteration of the runtime: every method's step (implicit Euler, linear
//! implicit Euler and BDF on `w_{n+1}`, Radau IIA on its stage derivatives) and the
//! consistent initialization solve their nonlinear system through [`solve`], so they share
//! the iteration and its acceptance test.
//!
//! **The norm.** Updates are measured in `‖Δx‖ = max_j ω_j |Δx_j| / (1 + |x_j|)`, with the
//! weight `ω_j = Δt^(k_j − 1)` of an unknown of index k_j ([`crate::Dae::unknown_indices`];
//! Hairer & Wanner VII.3, VII.8): an error ε in the states of an index-3 form reappears as
//! ε/Δt² in its inputs, so an unweighted test either accepts iterates whose state error,
//! amplified by the index, dominates the input, or demands of the input an accuracy that
//! rounding does not permit (its noise is about ε/Δt² as well).
//!
//! **The test.** Newton converges with the rate `θ_k = ‖Δx_k‖ / ‖Δx_{k−1}‖`; the error left
//! in the iterate after update k is then at most `η_k ‖Δx_k‖`, `η_k = θ_k / (1 − θ_k)`, and
//! an iterate is accepted when that estimate is within the tolerance (the first update,
//! without a rate, when `‖Δx_0‖` itself is). Three more ways to stop:
//! - an iterate whose residual is at the rounding level, `|G_r| ≤ 16 ε (1 + Σ_c |J_rc| (1 +
//!   |x_c|))` for every row r, cannot be improved in floating point (the next update would be
//!   rounding noise), so it is accepted whatever the rate says: this is what a tolerance
//!   below the rounding level of the weighted norm reaches, and how a system affine in its
//!   unknowns (constant Jacobians) stops after its first update; where the linear solve
//!   left more than rounding, the next updates refine it with the same factors;
//! - linear implicit Euler makes exactly one update by definition;
//!
//! Every solve makes at least one update, and a NaN anywhere (residual, update) is a
//! [`SolveError::NonFinite`], never "converged".

use crate::integrator::{SolveError, StepStats};
use crate::linalg::Singular;

/// The backward-error tolerance of an iterate at the rounding level: a residual within 16
/// rounding errors of the row's terms.
pub(crate) const ROUNDING_LEVEL: f64 = 16.0 * f64::EPSILON;

/// A nonlinear system `G(x) = 0` set up for Newton's method at some iterate: the part each
/// method provides.
pub(crate) trait System {
    /// Form and factor the Newton matrix at the current iterate. `first` is the first
    /// iteration of this solve; a system with a constant matrix may keep its factors after it.
    fn factor(&mut self, first: bool) -> Result<(), Singular>;

    /// One update: `Δx = −J⁻¹ G(x)`, `x ← x + Δx`, and G evaluated at the new iterate.
    /// Returns the weighted norm of the update (see the module documentation;
    /// NaN-propagating).
    fn update(&mut self) -> f64;

    /// `max_r |G_r|` at the current iterate (NaN if any entry is NaN).
    fn residual_norm(&self) -> f64;

    /// Whether `|G_r| ≤ tol (1 + Σ_c |J_rc| (1 + |x_c|))` for every row r at the current
    /// iterate, with the Newton matrix of the last factorization.
    fn backward_ok(&mut self, tol: f64) -> bool;

    /// Take back half of the last update (`x ← x − Δx/2`, `Δx ← Δx/2`, G evaluated again);
    /// returns the weighted norm of the halved update. Only systems solved with
    /// [`Limits::damped`] are asked to.
    fn backtrack(&mut self) -> f64 {
        f64::NAN
    }
}

/// How far a solve may go.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Limits {
    /// Updates at most.
    pub(crate) max_iterations: usize,
    /// The bound on the estimated error of the accepted iterate, in the weighted norm.
    pub(crate) tolerance: f64,
    /// Exactly one update, accepted whatever the tests say (linear implicit Euler).
    pub(crate) single: bool,
    /// Halve an update (up to [`BACKTRACKS`] times) while it does not decrease `max |G|`: a
    /// guess far from the solution then stays on its side of the solutions (the consistent
    /// initialization from a generic guess, where a full step can jump to another branch,
    /// e.g. a crane's rope of negative length).
    pub(crate) damped: bool,
}

/// How often a damped update may be halved.
pub(crate) const BACKTRACKS: usize = 12;

/// Newton's method on `system`, whose residual at the starting iterate is already evaluated;
/// `step` and `t` name the step in errors.
#[inline]
pub(crate) fn solve<S: System>(
    system: &mut S,
    limits: Limits,
    step: usize,
    t: f64,
) -> Result<StepStats, SolveError> {
    let mut stats = StepStats::default();
    let mut previous: Option<f64> = None;
    loop {
        system
            .factor(stats.iterations == 0)
            .map_err(|e| singular(e, step, t))?;
        // Only a damped solve compares residuals across an update.
        let before = if limits.damped {
            system.residual_norm()
        } else {
            f64::NAN
        };
        let mut norm = system.update();
        stats.iterations += 1;
        if limits.damped {
            for _ in 0..BACKTRACKS {
                if system.residual_norm() < before || !norm.is_finite() {
                    break;
                }
                norm = system.backtrack();
            }
        }
        let residual_norm = system.residual_norm();
        if !residual_norm.is_finite() || !norm.is_finite() {
            return Err(SolveError::NonFinite { step, t });
        }
        stats.residual_norm = residual_norm;
        stats.update_norm = norm;
        // η_k ‖Δx_k‖, with η_0 = 1; a rate of 1 or more bounds nothing.
        let estimate = match previous {
            None => norm,
            Some(p) if norm < p => {
                let theta = norm / p;
                theta / (1.0 - theta) * norm
            }
            Some(_) => f64::INFINITY,
        };
        if limits.single
            || norm == 0.0
            || estimate <= limits.tolerance
            || system.backward_ok(ROUNDING_LEVEL)
        {
            return Ok(stats);
        }
        if stats.iterations >= limits.max_iterations {
            return Err(SolveError::NoConvergence {
                step,
                t,
                iterations: stats.iterations,
                residual_norm,
            });
        }
        previous = Some(norm);
    }
}

/// The weighted norm's term for one unknown: `ω |Δx| / (1 + |x|)`, NaN-propagating.
#[inline]
pub(crate) fn weighted(dx: f64, x: f64, weight: f64) -> f64 {
    weight * dx.abs() / (1.0 + x.abs())
}

/// A factorization failure as the error of `step` at `t`.
pub(crate) fn singular(e: Singular, step: usize, t: f64) -> SolveError {
    match e {
        Singular::Pivot { column, .. } => SolveError::Singular { step, t, column },
        Singular::NonFinite => SolveError::NonFinite { step, t },
    }
}

/// `max |v_i|`, NaN if any entry is NaN (`f64::max` would drop it, and a NaN residual
/// would then pass the convergence test).
#[inline]
pub(crate) fn max_abs(v: &[f64]) -> f64 {
    let mut m = NanMax::new();
    for x in v {
        m.push(x.abs());
    }
    m.get()
}

/// The largest of non-negative values, NaN if any is NaN, without a branch per value: the
/// maximum by a compare-and-select (which passes over a NaN) beside their sum (which keeps
/// it: a sum of non-negative values is NaN only if one of them is).
#[derive(Debug, Clone, Copy)]
pub(crate) struct NanMax {
    max: f64,
    sum: f64,
}

impl NanMax {
    #[inline]
    pub(crate) fn new() -> NanMax {
        NanMax { max: 0.0, sum: 0.0 }
    }

    /// Take in `v ≥ 0` (or NaN).
    #[inline]
    pub(crate) fn push(&mut self, v: f64) {
        self.max = if v > self.max { v } else { self.max };
        self.sum += v;
    }

    #[inline]
    pub(crate) fn get(self) -> f64 {
        if self.sum.is_nan() {
            f64::NAN
        } else {
            self.max
        }
    }
}

/// The backward-error test for a dense Newton matrix `J = dw + scale · dwdot` (row-major
/// n×n): `|g_r| ≤ tol (1 + Σ_c |J_rc| (1 + |x_c|))` for every row.
pub(crate) fn backward_ok_dense(
    g: &[f64],
    dw: &[f64],
    dwdot: Option<(&[f64], f64)>,
    x: &[f64],
    tol: f64,
) -> bool {
    let n = g.len();
    (0..n).all(|r| {
        // The bound is at least tol: a row within it needs no sum (a NaN goes on and fails).
        if g[r].abs() <= tol {
            return true;
        }
        let row: f64 = (0..n)
            .map(|c| {
                let j = match dwdot {
                    Some((dwdot, scale)) => dw[r * n + c] + scale * dwdot[r * n + c],
                    None => dw[r * n + c],
                };
                j.abs() * (1.0 + x[c].abs())
            })
            .sum();
        g[r].abs() <= tol * (1.0 + row)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x² = 2 from x = 1, the Newton matrix refreshed every iteration: the iterates of
    /// Newton's method by hand, 1.5, 17/12, 577/408, 665857/470832, …, with the weighted
    /// updates |Δx| / (1 + |x|) = 0.2, 0.0345, 1.015e-3, 8.80e-7, 6.6e-13.
    struct Square {
        x: f64,
        g: f64,
        j: f64,
        factored: usize,
    }

    impl Square {
        fn new(x: f64) -> Square {
            Square {
                x,
                g: x * x - 2.0,
                j: 0.0,
                factored: 0,
            }
        }
    }

    impl System for Square {
        fn factor(&mut self, _first: bool) -> Result<(), Singular> {
            self.j = 2.0 * self.x;
            self.factored += 1;
            Ok(())
        }
        fn update(&mut self) -> f64 {
            let dx = -self.g / self.j;
            self.x += dx;
            self.g = self.x * self.x - 2.0;
            weighted(dx, self.x, 1.0)
        }
        fn residual_norm(&self) -> f64 {
            self.g.abs()
        }
        fn backward_ok(&mut self, tol: f64) -> bool {
            backward_ok_dense(&[self.g], &[self.j], None, &[self.x], tol)
        }
    }

    fn limits(max_iterations: usize, tolerance: f64) -> Limits {
        Limits {
            max_iterations,
            tolerance,
            single: false,
            damped: false,
        }
    }

    /// After the fourth update the rate θ = 8.80e-7 / 1.015e-3 = 8.67e-4 bounds the error
    /// left by 8.67e-4 · 8.80e-7 = 7.6e-10: accepted at tol = 1e-9, not at 1e-12, where the
    /// fifth update (6.6e-13, θ ≈ 7.5e-7) is. The residual after the fourth, 4.5e-12, is far
    /// above the rounding level, so that test stays out of the way.
    #[test]
    fn stops_on_the_rate_estimate() {
        let mut s = Square::new(1.0);
        let stats = solve(&mut s, limits(10, 1e-9), 1, 0.0).unwrap();
        assert_eq!((stats.iterations, s.factored), (4, 4), "{stats:?}");
        assert!((s.x - 665_857.0 / 470_832.0).abs() < 1e-15, "{}", s.x);
        assert!((stats.update_norm - 8.797e-7).abs() < 1e-9, "{stats:?}");

        let mut s = Square::new(1.0);
        let stats = solve(&mut s, limits(10, 1e-12), 1, 0.0).unwrap();
        assert_eq!(stats.iterations, 5, "{stats:?}");
        assert!(
            (s.x - core::f64::consts::SQRT_2).abs() <= 2.0 * f64::EPSILON,
            "{}",
            s.x
        );
    }

    /// A tolerance no iterate can meet (zero) is met at the rounding level: the fifth
    /// iterate is √2 to rounding, its residual within a rounding error.
    #[test]
    fn a_tolerance_below_rounding_stops_at_the_rounding_level() {
        let mut s = Square::new(1.0);
        let stats = solve(&mut s, limits(10, 0.0), 1, 0.0).unwrap();
        assert!(stats.iterations <= 6, "{stats:?}");
        assert!(
            (s.x - core::f64::consts::SQRT_2).abs() <= 2.0 * f64::EPSILON,
            "{}",
            s.x
        );
    }

    #[test]
    fn stops_at_the_iteration_limit_with_the_residual_reached() {
        let mut s = Square::new(1.0);
        let e = solve(&mut s, limits(2, 1e-12), 7, 0.5).unwrap_err();
        match e {
            SolveError::NoConvergence {
                step,
                iterations,
                residual_norm,
                ..
            } => {
                assert_eq!((step, iterations), (7, 2));
                // After 1 → 1.5 → 17/12: (17/12)² − 2 = 1/144.
                assert!(
                    (residual_norm - 1.0 / 144.0).abs() < 1e-15,
                    "{residual_norm}"
                );
            }
            e => panic!("{e:?}"),
        }
    }

    /// A rate of one or more bounds nothing: x ↦ x − (x² + 1)/(2x) never converges (no
    /// real root), and the solve runs out of iterations instead of accepting.
    #[test]
    fn a_rate_above_one_is_not_accepted() {
        struct NoRoot(f64, f64);
        impl System for NoRoot {
            fn factor(&mut self, _first: bool) -> Result<(), Singular> {
                Ok(())
            }
            fn update(&mut self) -> f64 {
                let dx = -(self.0 * self.0 + 1.0) / (2.0 * self.0);
                self.0 += dx;
                self.1 = self.0 * self.0 + 1.0;
                weighted(dx, self.0, 1.0)
            }
            fn residual_norm(&self) -> f64 {
                self.1.abs()
            }
            fn backward_ok(&mut self, tol: f64) -> bool {
                backward_ok_dense(&[self.1], &[2.0 * self.0], None, &[self.0], tol)
            }
        }
        let e = solve(&mut NoRoot(0.5, 1.25), limits(10, 1e-3), 1, 0.0).unwrap_err();
        assert!(
            matches!(e, SolveError::NoConvergence { iterations: 10, .. }),
            "{e:?}"
        );
    }

    /// atan x = 0 from x = 1.5: full Newton steps overshoot further each time (1.5 → −1.69
    /// → 2.32 → …), halved steps decrease |atan x| and reach 0.
    #[test]
    fn damping_keeps_a_far_guess_converging() {
        struct Atan {
            x: f64,
            g: f64,
            dx: f64,
        }
        impl System for Atan {
            fn factor(&mut self, _first: bool) -> Result<(), Singular> {
                Ok(())
            }
            fn update(&mut self) -> f64 {
                self.dx = -self.g * (1.0 + self.x * self.x);
                self.x += self.dx;
                self.g = libm::atan(self.x);
                weighted(self.dx, self.x, 1.0)
            }
            fn residual_norm(&self) -> f64 {
                self.g.abs()
            }
            fn backward_ok(&mut self, _tol: f64) -> bool {
                false
            }
            fn backtrack(&mut self) -> f64 {
                self.dx *= 0.5;
                self.x -= self.dx;
                self.g = libm::atan(self.x);
                weighted(self.dx, self.x, 1.0)
            }
        }
        let start = || Atan {
            x: 1.5,
            g: libm::atan(1.5),
            dx: 0.0,
        };
        let mut full = start();
        assert!(solve(&mut full, limits(20, 1e-12), 0, 0.0).is_err());
        let mut damped = start();
        let limits = Limits {
            damped: true,
            ..limits(20, 1e-12)
        };
        solve(&mut damped, limits, 0, 0.0).unwrap();
        assert!(damped.x.abs() < 1e-12, "{}", damped.x);
    }

    #[test]
    fn a_nan_residual_is_non_finite_not_converged() {
        let mut s = Square::new(f64::NAN);
        let e = solve(&mut s, limits(10, 1e-12), 3, 1.0).unwrap_err();
        assert!(matches!(e, SolveError::NonFinite { step: 3, .. }), "{e:?}");
    }

    #[test]
    fn a_single_update_stops_after_one() {
        let mut s = Square::new(1.0);
        let limits = Limits {
            single: true,
            ..limits(10, 1e-12)
        };
        let stats = solve(&mut s, limits, 1, 0.0).unwrap();
        assert_eq!(stats.iterations, 1);
        assert_eq!(s.x, 1.5);
    }

    /// 3x − 1 = 0 from 0: the first update gives the rounded 1/3, whose residual is within
    /// a rounding error, so it is accepted although its update (1/3 / (4/3) = 0.25) is far
    /// above the tolerance.
    #[test]
    fn an_affine_system_stops_after_one_update() {
        struct Linear(f64, f64);
        impl System for Linear {
            fn factor(&mut self, _first: bool) -> Result<(), Singular> {
                Ok(())
            }
            fn update(&mut self) -> f64 {
                let dx = -self.1 / 3.0;
                self.0 += dx;
                self.1 = 3.0 * self.0 - 1.0;
                weighted(dx, self.0, 1.0)
            }
            fn residual_norm(&self) -> f64 {
                self.1.abs()
            }
            fn backward_ok(&mut self, tol: f64) -> bool {
                backward_ok_dense(&[self.1], &[3.0], None, &[self.0], tol)
            }
        }
        let mut s = Linear(0.0, -1.0);
        let stats = solve(&mut s, limits(10, 1e-12), 1, 0.0).unwrap();
        assert_eq!(stats.iterations, 1);
        assert_eq!(s.0, 1.0 / 3.0);
    }
}
