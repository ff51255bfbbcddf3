//! The one Newton iteration of the runtime: every method's step (implicit Euler, linear
//! implicit Euler and BDF on `w_{n+1}`, Radau IIA on its stage derivatives) and the
//! consistent initialization solve their nonlinear system through [`solve`], so they share
//! the iteration and its acceptance test.
//!
//! **The acceptance test.** An absolute residual test alone can accept the initial guess
//! without any update, and index-5 forms amplify that O(tol) error by about 1/Δt⁴. So every
//! solve makes at least one update, and an iterate is accepted when either
//! - the scaled update is small: `max_i |Δx_i| / (tol · (1 + |x_i|)) ≤ 1`, or
//! - the residual passes a backward-error test, `|G_r| ≤ tol · (1 + Σ_c |J_rc| (1 + |x_c|))`
//!   for every row r: G is no larger than what a relative perturbation `tol` of the iterate
//!   would produce, whatever the scaling of the rows.
//!
//! A NaN anywhere (residual, update) is a [`SolveError::NonFinite`], never "converged".

use crate::integrator::{SolveError, StepStats};
use crate::linalg::Singular;

/// A nonlinear system `G(x) = 0` set up for Newton's method at some iterate: the part each
/// method provides.
pub(crate) trait System {
    /// Form and factor the Newton matrix at the current iterate. `first` is the first
    /// iteration of this solve; a system with a constant matrix may keep its factors after it.
    fn factor(&mut self, first: bool) -> Result<(), Singular>;

    /// One update: `Δx = −J⁻¹ G(x)`, `x ← x + Δx`, and G evaluated at the new iterate.
    /// Returns the scaled update `max_i |Δx_i| / (tol (1 + |x_i|))` (NaN-propagating).
    fn update(&mut self, tol: f64) -> f64;

    /// `max_r |G_r|` at the current iterate (NaN if any entry is NaN).
    fn residual_norm(&self) -> f64;

    /// The backward-error test at the current iterate (see the module documentation), with
    /// the Newton matrix of the last factorization.
    fn backward_ok(&mut self, tol: f64) -> bool;
}

/// How far a solve may go.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Limits {
    /// Updates at most.
    pub(crate) max_iterations: usize,
    /// The tolerance of both tests.
    pub(crate) tolerance: f64,
    /// Exactly one update, accepted whatever the tests say (linear implicit Euler).
    pub(crate) single: bool,
}

/// Newton's method on `system`, whose residual at the starting iterate is already evaluated;
/// `step` and `t` name the step in errors.
pub(crate) fn solve<S: System>(
    system: &mut S,
    limits: Limits,
    step: usize,
    t: f64,
) -> Result<StepStats, SolveError> {
    let mut stats = StepStats::default();
    loop {
        system
            .factor(stats.iterations == 0)
            .map_err(|e| singular(e, step, t))?;
        let scaled_update = system.update(limits.tolerance);
        stats.iterations += 1;
        let residual_norm = system.residual_norm();
        if !residual_norm.is_finite() || !scaled_update.is_finite() {
            return Err(SolveError::NonFinite { step, t });
        }
        stats.residual_norm = residual_norm;
        stats.scaled_update = scaled_update;
        if limits.single || scaled_update <= 1.0 || system.backward_ok(limits.tolerance) {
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
    }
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
pub(crate) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| nan_max(m, x.abs()))
}

/// `a.max(b)`, but NaN if either is NaN.
#[inline]
pub(crate) fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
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
    /// Newton's method by hand (1.5, 17/12, 577/408, 665857/470832), the fourth accepted by
    /// the backward-error test (x² − 2 = 4.5e-12 ≤ tol (1 + 2x (1 + x)) = 7.8e-12 at
    /// tol = 1e-12), while its update, 2.1e-6, is far above the update test's tol (1 + x).
    struct Square {
        x: f64,
        g: f64,
        j: f64,
        factored: usize,
    }

    impl System for Square {
        fn factor(&mut self, _first: bool) -> Result<(), Singular> {
            self.j = 2.0 * self.x;
            self.factored += 1;
            Ok(())
        }
        fn update(&mut self, tol: f64) -> f64 {
            let dx = -self.g / self.j;
            self.x += dx;
            self.g = self.x * self.x - 2.0;
            dx.abs() / (tol * (1.0 + self.x.abs()))
        }
        fn residual_norm(&self) -> f64 {
            self.g.abs()
        }
        fn backward_ok(&mut self, tol: f64) -> bool {
            backward_ok_dense(&[self.g], &[self.j], None, &[self.x], tol)
        }
    }

    fn limits(max_iterations: usize) -> Limits {
        Limits {
            max_iterations,
            tolerance: 1e-12,
            single: false,
        }
    }

    #[test]
    fn converges_like_newton_by_hand() {
        let mut s = Square {
            x: 1.0,
            g: -1.0,
            j: 0.0,
            factored: 0,
        };
        let stats = solve(&mut s, limits(10), 1, 0.0).unwrap();
        assert_eq!(stats.iterations, 4, "{stats:?}");
        assert_eq!(s.factored, 4);
        assert!((s.x - 665_857.0 / 470_832.0).abs() < 1e-15, "{}", s.x);
        assert!(stats.scaled_update > 1.0, "{stats:?}");
    }

    #[test]
    fn stops_at_the_iteration_limit_with_the_residual_reached() {
        let mut s = Square {
            x: 1.0,
            g: -1.0,
            j: 0.0,
            factored: 0,
        };
        let e = solve(&mut s, limits(2), 7, 0.5).unwrap_err();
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

    #[test]
    fn a_nan_residual_is_non_finite_not_converged() {
        let mut s = Square {
            x: f64::NAN,
            g: f64::NAN,
            j: 0.0,
            factored: 0,
        };
        let e = solve(&mut s, limits(10), 3, 1.0).unwrap_err();
        assert!(matches!(e, SolveError::NonFinite { step: 3, .. }), "{e:?}");
    }

    #[test]
    fn a_single_update_is_accepted_whatever_the_tests() {
        let mut s = Square {
            x: 1.0,
            g: -1.0,
            j: 0.0,
            factored: 0,
        };
        let stats = solve(
            &mut s,
            Limits {
                single: true,
                ..limits(10)
            },
            1,
            0.0,
        )
        .unwrap();
        assert_eq!(stats.iterations, 1);
        assert_eq!(s.x, 1.5);
    }
}
