//! Fixed-step integration of a [`Dae`] for real time: implicit Euler (seed Eqs. 3.27–3.32)
//! and linear implicit Euler (one Newton iteration), and consistent initial values by the
//! static equilibrium (Sect. 3.3).
//!
//! **Newton's convergence test.** An absolute residual test alone can accept the initial
//! guess without any update, and index-5 forms amplify that O(tol) error by about 1/Δt⁴. So
//! every step makes at least one Newton update, and an iterate is accepted when either
//! - the scaled update is small: `max_i |Δw_i| / (tol · (1 + |w_i|)) ≤ 1`, or
//! - the scaled residual is small: `max_i |F_i| / (tol · (1 + Σ_j |J_ij| (1 + |w_j|))) ≤ 1`,
//!   i.e. F is no larger than what a relative perturbation `tol` of w would produce (a
//!   backward-error test, which is insensitive to how the rows are scaled).
//!
//! **No allocation, no panic.** All buffers are borrowed from the caller ([`Buffers`]), so
//! generated models run from stack arrays; failures are [`SolveError`] values naming the step,
//! and a failed step leaves the integrator at its last good state.

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

use crate::dae::Dae;
use crate::linalg::{Singular, lu_factor, lu_solve};

/// Which fixed-step method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Implicit Euler with Newton's method.
    ImplicitEuler,
    /// Implicit Euler with exactly one Newton iteration per step.
    LinearImplicitEuler,
}

/// Newton's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Iterations per step (the seed uses 10).
    pub max_iterations: usize,
    /// Relative and absolute tolerance of the update and residual tests.
    pub tolerance: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            max_iterations: 10,
            tolerance: 1e-10,
        }
    }
}

/// What one step did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Newton iterations (updates) made.
    pub iterations: usize,
    /// `max |F_i|` at the accepted iterate.
    pub residual_norm: f64,
    /// The scaled update of the last iteration (≤ 1 when that test accepted).
    pub scaled_update: f64,
}

/// Why a step (or the initialization) failed; `step` counts from 1, 0 is the
/// initialization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolveError {
    /// Newton did not meet the tolerance within the iteration limit.
    NoConvergence {
        /// The step.
        step: usize,
        /// Its end time.
        t: f64,
        /// Iterations made.
        iterations: usize,
        /// `max |F_i|` reached.
        residual_norm: f64,
    },
    /// The Newton matrix is singular.
    Singular {
        /// The step.
        step: usize,
        /// Its end time.
        t: f64,
        /// The column without a usable pivot.
        column: usize,
    },
    /// A residual, Jacobian or iterate is not finite.
    NonFinite {
        /// The step.
        step: usize,
        /// Its end time.
        t: f64,
    },
    /// Buffers or arguments of the wrong size, or a non-positive step.
    BadArgument(&'static str),
}

impl core::fmt::Display for SolveError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SolveError::NoConvergence {
                step,
                t,
                iterations,
                residual_norm,
            } => write!(
                f,
                "step {step} (t = {t}): Newton did not converge in {iterations} iterations (residual {residual_norm:e})"
            ),
            SolveError::Singular { step, t, column } => write!(
                f,
                "step {step} (t = {t}): singular Newton matrix (no pivot in column {column})"
            ),
            SolveError::NonFinite { step, t } => {
                write!(
                    f,
                    "step {step} (t = {t}): non-finite values in the residual or the iterate"
                )
            }
            SolveError::BadArgument(s) => write!(f, "bad argument: {s}"),
        }
    }
}

/// Caller-owned storage: `real.len() ≥ Buffers::real_len(n)`, `pivots.len() ≥ n`.
#[derive(Debug)]
pub struct Buffers<'a> {
    /// Reals.
    pub real: &'a mut [f64],
    /// Row swaps of the LU factorization.
    pub pivots: &'a mut [usize],
}

impl Buffers<'_> {
    /// Reals needed for dimension n.
    pub const fn real_len(n: usize) -> usize {
        5 * n + 3 * n * n
    }
}

/// A fixed-step integrator over a DAE.
pub struct Integrator<'a, D: Dae> {
    /// The model.
    pub dae: D,
    /// The method.
    pub method: Method,
    /// Newton's limits.
    pub options: NewtonOptions,
    t: f64,
    steps: usize,
    n: usize,
    real: &'a mut [f64],
    pivots: &'a mut [usize],
    /// The step size the stored factorization belongs to (constant Jacobians only).
    factored: Option<f64>,
}

/// Offsets into the real buffer.
struct Layout {
    n: usize,
}

impl Layout {
    fn w(&self) -> core::ops::Range<usize> {
        0..self.n
    }
}

impl<'a, D: Dae> Integrator<'a, D> {
    /// Start at `t0` with the state `w0` (use [`consistent_initial_values`] for it).
    pub fn new(
        dae: D,
        method: Method,
        options: NewtonOptions,
        t0: f64,
        w0: &[f64],
        buffers: Buffers<'a>,
    ) -> Result<Integrator<'a, D>, SolveError> {
        let n = dae.dimension();
        if w0.len() != n || buffers.real.len() < Buffers::real_len(n) || buffers.pivots.len() < n {
            return Err(SolveError::BadArgument(
                "state or buffer length does not fit the DAE",
            ));
        }
        let real = buffers.real;
        real[..n].copy_from_slice(w0);
        Ok(Integrator {
            dae,
            method,
            options,
            t: t0,
            steps: 0,
            n,
            real,
            pivots: buffers.pivots,
            factored: None,
        })
    }

    /// The current (last accepted) state.
    pub fn state(&self) -> &[f64] {
        &self.real[Layout { n: self.n }.w()]
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Steps accepted so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Advance by `dt` with the known signals `k` at the new time. On error the state and
    /// time are unchanged.
    pub fn step(&mut self, dt: f64, k: &[f64]) -> Result<StepStats, SolveError> {
        let n = self.n;
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SolveError::BadArgument(
                "the step size must be positive and finite",
            ));
        }
        if k.len() != self.dae.known_len() {
            return Err(SolveError::BadArgument(
                "known-signal length does not fit the DAE",
            ));
        }
        let step = self.steps + 1;
        let t = self.t + dt;
        let nn = n * n;
        let (w, rest) = self.real.split_at_mut(n);
        let (trial, rest) = rest.split_at_mut(n);
        let (wdot, rest) = rest.split_at_mut(n);
        let (f, rest) = rest.split_at_mut(n);
        let (dx, rest) = rest.split_at_mut(n);
        let (dw, rest) = rest.split_at_mut(nn);
        let (dwdot, rest) = rest.split_at_mut(nn);
        let jac = &mut rest[..nn];
        trial.copy_from_slice(w);
        for i in 0..n {
            wdot[i] = 0.0;
        }
        self.dae.residual(t, trial, wdot, k, f);
        let tol = self.options.tolerance;
        let reuse = self.dae.jacobian_is_constant() && self.factored == Some(dt);
        let mut stats = StepStats::default();
        loop {
            if !reuse || stats.iterations > 0 && !self.dae.jacobian_is_constant() {
                self.dae.jacobians(t, trial, wdot, k, dw, dwdot);
                for i in 0..nn {
                    jac[i] = dw[i] + dwdot[i] / dt;
                }
                match lu_factor(jac, n, self.pivots) {
                    Ok(()) => {}
                    Err(Singular::Pivot { column, .. }) => {
                        self.factored = None;
                        return Err(SolveError::Singular { step, t, column });
                    }
                    Err(Singular::NonFinite) => {
                        self.factored = None;
                        return Err(SolveError::NonFinite { step, t });
                    }
                }
                self.factored = if self.dae.jacobian_is_constant() {
                    Some(dt)
                } else {
                    None
                };
            }
            for i in 0..n {
                dx[i] = -f[i];
            }
            lu_solve(jac, n, self.pivots, dx);
            let mut scaled_update: f64 = 0.0;
            for i in 0..n {
                trial[i] += dx[i];
                wdot[i] = (trial[i] - w[i]) / dt;
                scaled_update = scaled_update.max(dx[i].abs() / (tol * (1.0 + trial[i].abs())));
            }
            stats.iterations += 1;
            self.dae.residual(t, trial, wdot, k, f);
            let residual_norm = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if !residual_norm.is_finite() || !scaled_update.is_finite() {
                return Err(SolveError::NonFinite { step, t });
            }
            stats.residual_norm = residual_norm;
            stats.scaled_update = scaled_update;
            let converged = scaled_update <= 1.0 || {
                // Backward-error residual test, with the row sums of |J| of the iterate's
                // Jacobian (stored in dw, dwdot).
                let mut ok = true;
                for r in 0..n {
                    let mut row = 0.0;
                    for c in 0..n {
                        row +=
                            (dw[r * n + c] + dwdot[r * n + c] / dt).abs() * (1.0 + trial[c].abs());
                    }
                    if f[r].abs() > tol * (1.0 + row) {
                        ok = false;
                        break;
                    }
                }
                ok
            };
            if self.method == Method::LinearImplicitEuler || converged {
                break;
            }
            if stats.iterations >= self.options.max_iterations {
                return Err(SolveError::NoConvergence {
                    step,
                    t,
                    iterations: stats.iterations,
                    residual_norm,
                });
            }
        }
        w.copy_from_slice(trial);
        self.t = t;
        self.steps = step;
        Ok(stats)
    }
}

/// Consistent initial values (seed Sect. 3.3): the static equilibrium `F(t0, w, 0, k0) = 0`
/// by Newton's method from `w` (the initial guess, overwritten with the solution). Uses the
/// same buffers as the integrator. Returns the iterations made.
pub fn consistent_initial_values<D: Dae>(
    dae: &mut D,
    t0: f64,
    k0: &[f64],
    w: &mut [f64],
    buffers: &mut Buffers<'_>,
    options: NewtonOptions,
) -> Result<usize, SolveError> {
    let n = dae.dimension();
    if w.len() != n || buffers.real.len() < Buffers::real_len(n) || buffers.pivots.len() < n {
        return Err(SolveError::BadArgument(
            "state or buffer length does not fit the DAE",
        ));
    }
    if k0.len() != dae.known_len() {
        return Err(SolveError::BadArgument(
            "known-signal length does not fit the DAE",
        ));
    }
    let nn = n * n;
    let (zero, rest) = buffers.real.split_at_mut(n);
    let (f, rest) = rest.split_at_mut(n);
    let (dx, rest) = rest.split_at_mut(n);
    let (dw, rest) = rest.split_at_mut(nn);
    let dwdot = &mut rest[..nn];
    zero.iter_mut().for_each(|x| *x = 0.0);
    let tol = options.tolerance;
    let limit = options.max_iterations.max(50);
    dae.residual(t0, w, zero, k0, f);
    for iteration in 1..=limit {
        dae.jacobians(t0, w, zero, k0, dw, dwdot);
        if let Err(e) = lu_factor(dw, n, buffers.pivots) {
            return Err(match e {
                Singular::Pivot { column, .. } => SolveError::Singular {
                    step: 0,
                    t: t0,
                    column,
                },
                Singular::NonFinite => SolveError::NonFinite { step: 0, t: t0 },
            });
        }
        for i in 0..n {
            dx[i] = -f[i];
        }
        lu_solve(dw, n, buffers.pivots, dx);
        let mut scaled: f64 = 0.0;
        for i in 0..n {
            w[i] += dx[i];
            scaled = scaled.max(dx[i].abs() / (tol * (1.0 + w[i].abs())));
        }
        dae.residual(t0, w, zero, k0, f);
        let residual = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if !residual.is_finite() || !scaled.is_finite() {
            return Err(SolveError::NonFinite { step: 0, t: t0 });
        }
        if scaled <= 1.0 || residual <= tol * tol {
            return Ok(iteration);
        }
    }
    let residual = f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    Err(SolveError::NoConvergence {
        step: 0,
        t: t0,
        iterations: limit,
        residual_norm: residual,
    })
}
