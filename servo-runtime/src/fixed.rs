//! Implicit Euler on fixed-size arrays: the real-time path for small models.
//!
//! [`FixedEuler`] takes the model's sizes as const parameters (the generated `N` and `KNOWN`),
//! so every loop has a compile-time bound, the state, Jacobians and factors live in the
//! integrator itself (no buffers to lend, nothing to split per step), and the step is the
//! work a hand-written solver does: for a model with constant Jacobians, the Newton matrix
//! factored once per step size, one forward and back substitution per update, and the
//! acceptance test's row terms `|J_rc|` kept from the factorization.
//!
//! It is the general [`crate::Integrator`]'s implicit Euler, not a second method: the same
//! first iterate, Newton matrix, scaling, pivots, update and acceptance test (the runtime's one
//! Newton iteration, `newton.rs`), in the same floating-point operations, so both produce the
//! same states to the last bit (`models/tests/fixed_euler.rs`). It covers implicit Euler and
//! linear implicit Euler with the dense LU; BDF, Radau IIA, the sparse LU of large models and
//! the dummy derivatives of the extended form stay with [`crate::Integrator`].

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

use crate::dae::Dae;
use crate::integrator::{
    BDF, EXTRAPOLATION, Method, NewtonOptions, SolveError, StepStats, index_weights,
};
use crate::linalg::{Singular, equilibrate_rows_inline, lu_factor_inline};
use crate::newton::{self, Limits, NanMax, System, max_abs, weighted};

/// Implicit Euler (or linear implicit Euler) over a [`Dae`] with `N` unknowns and `K` known
/// signals, on arrays it owns. A failed step leaves it at its last good state.
///
/// With a generated model, `FixedEuler::<_, { CarOriginal::N }, { CarOriginal::KNOWN }>`; the
/// runtime guide (`docs/runtime.md`, "The fastest loop") has a whole loop.
pub struct FixedEuler<D: Dae, const N: usize, const K: usize> {
    /// The model.
    pub dae: D,
    /// Newton's limits.
    pub options: NewtonOptions,
    /// Exactly one Newton update per step (linear implicit Euler).
    linear: bool,
    /// The Jacobians do not depend on the iterate (read once from the model).
    constant: bool,
    t: f64,
    steps: usize,
    /// The accepted state w_n and the one before it, w_{n−1} (kept for the first iterate of
    /// nonlinear models only).
    w: [f64; N],
    previous: [f64; N],
    /// ẇ of the last accepted step.
    wdot: [f64; N],
    known: [f64; K],
    /// The step's iterate, its ẇ, `β = α₁ w_n` and its residual: the step's own until it
    /// is accepted.
    trial: [f64; N],
    trial_wdot: [f64; N],
    beta: [f64; N],
    f: [f64; N],
    /// The Jacobians of the last factorization.
    dw: [[f64; N]; N],
    dwdot: [[f64; N]; N],
    /// `|∂F/∂w + ∂F/∂ẇ / Δt|` of the last factorization: the acceptance test's row terms.
    abs_newton: [[f64; N]; N],
    /// The LU factors of the scaled Newton matrix, its row swaps, and the row order they
    /// amount to (row r of the factors is row `order[r]` of the matrix).
    lu: [[f64; N]; N],
    pivots: [usize; N],
    order: [usize; N],
    /// The step size the stored factors belong to (constant Jacobians only; NaN: none).
    factored_dt: f64,
    /// The Newton norm's weights and the column scales, and the step size they are for.
    weights: [f64; N],
    col_scale: [f64; N],
    weights_dt: f64,
    row_scale: [f64; N],
}

impl<D: Dae, const N: usize, const K: usize> FixedEuler<D, N, K> {
    /// Start at `t0` with the state `w0` (use [`crate::consistent_initial_values`] for it).
    /// Errors if the model's sizes are not `N` and `K`, if it has dummy derivatives (the
    /// extended form: use [`crate::Integrator`]) or if `method` is not (linear) implicit
    /// Euler.
    pub fn new(
        dae: D,
        method: Method,
        options: NewtonOptions,
        t0: f64,
        w0: [f64; N],
    ) -> Result<FixedEuler<D, N, K>, SolveError> {
        if dae.dimension() != N || dae.known_len() != K {
            return Err(SolveError::BadArgument(
                "the model's sizes are not the integrator's N and K",
            ));
        }
        if dae.dummy_derivatives().is_some() {
            return Err(SolveError::BadArgument(
                "forms with dummy derivatives need the general Integrator",
            ));
        }
        let linear = match method {
            Method::ImplicitEuler => false,
            Method::LinearImplicitEuler => true,
            _ => {
                return Err(SolveError::BadArgument(
                    "FixedEuler is implicit Euler or linear implicit Euler",
                ));
            }
        };
        let constant = dae.jacobian_is_constant();
        Ok(FixedEuler {
            dae,
            options,
            linear,
            constant,
            t: t0,
            steps: 0,
            w: w0,
            previous: w0,
            wdot: [0.0; N],
            known: [0.0; K],
            trial: [0.0; N],
            trial_wdot: [0.0; N],
            beta: [0.0; N],
            f: [0.0; N],
            dw: [[0.0; N]; N],
            dwdot: [[0.0; N]; N],
            abs_newton: [[0.0; N]; N],
            lu: [[0.0; N]; N],
            pivots: [0; N],
            order: [0; N],
            factored_dt: f64::NAN,
            weights: [1.0; N],
            col_scale: [1.0; N],
            weights_dt: f64::NAN,
            row_scale: [1.0; N],
        })
    }

    /// The current state.
    pub fn state(&self) -> &[f64; N] {
        &self.w
    }

    /// ẇ of the last accepted step (zero before the first).
    pub fn state_derivative(&self) -> &[f64; N] {
        &self.wdot
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Accepted steps so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Advance by `dt` with the known signals `k` at the new time. On error the state and
    /// time are unchanged.
    pub fn step(&mut self, dt: f64, k: &[f64; K]) -> Result<StepStats, SolveError> {
        self.step_with(dt, |_, out| out.copy_from_slice(k))
    }

    /// [`FixedEuler::step`] with `known(t, k)` filling the known signals at the new time.
    pub fn step_with<F: FnOnce(f64, &mut [f64; K])>(
        &mut self,
        dt: f64,
        known: F,
    ) -> Result<StepStats, SolveError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SolveError::BadArgument(
                "the step size must be positive and finite",
            ));
        }
        if dt != self.weights_dt {
            index_weights(
                self.dae.unknown_indices(),
                dt,
                &mut self.weights,
                &mut self.col_scale,
            );
            self.weights_dt = dt;
        }
        let t = self.t + dt;
        known(t, &mut self.known);
        let [alpha0, alpha1, ..] = BDF[0];
        // The first iterate: w_n, or for nonlinear models after the first step the line
        // through w_{n−1} and w_n (an affine system's update does not depend on it).
        let extrapolate = !(self.constant || self.linear) && self.steps > 0;
        for i in 0..N {
            let mut b = 0.0;
            b += alpha1 * self.w[i];
            self.beta[i] = b;
            let mut guess = 0.0;
            if extrapolate {
                let [c0, c1, ..] = EXTRAPOLATION[1];
                guess += c0 * self.w[i];
                guess += c1 * self.previous[i];
            } else {
                guess += EXTRAPOLATION[0][0] * self.w[i];
            }
            self.trial[i] = guess;
            self.trial_wdot[i] = (alpha0 * guess + b) / dt;
        }
        self.dae
            .residual(t, &self.trial, &self.trial_wdot, &self.known, &mut self.f);
        let reuse = self.constant && self.factored_dt == dt;
        let limits = Limits {
            max_iterations: self.options.max_iterations,
            tolerance: self.options.tolerance,
            single: self.linear,
            damped: false,
        };
        let step = self.steps + 1;
        let mut system = Stage {
            e: self,
            t,
            dt,
            scale: alpha0 / dt,
            alpha0,
            reuse,
        };
        let stats = newton::solve(&mut system, limits, step, t)?;
        // The state before is read only by the extrapolation of nonlinear models.
        if !(self.constant || self.linear) {
            self.previous = self.w;
        }
        self.w = self.trial;
        self.wdot = self.trial_wdot;
        self.t = t;
        self.steps = step;
        Ok(stats)
    }
}

/// One implicit-Euler step's system `F(t, w, (α₀ w + β)/Δt, k) = 0` in w, on the
/// integrator's arrays.
struct Stage<'e, D: Dae, const N: usize, const K: usize> {
    e: &'e mut FixedEuler<D, N, K>,
    t: f64,
    dt: f64,
    /// α₀/Δt.
    scale: f64,
    alpha0: f64,
    /// The stored factors are this step's.
    reuse: bool,
}

impl<D: Dae, const N: usize, const K: usize> System for Stage<'_, D, N, K> {
    #[inline]
    fn factor(&mut self, first: bool) -> Result<(), Singular> {
        let e = &mut *self.e;
        if self.reuse || (!first && e.constant) {
            return Ok(());
        }
        e.dae.jacobians(
            self.t,
            &e.trial,
            &e.trial_wdot,
            &e.known,
            e.dw.as_flattened_mut(),
            e.dwdot.as_flattened_mut(),
        );
        for r in 0..N {
            for c in 0..N {
                let j = e.dw[r][c] + self.scale * e.dwdot[r][c];
                e.abs_newton[r][c] = j.abs();
                e.lu[r][c] = j * e.col_scale[c];
            }
        }
        equilibrate_rows_inline(e.lu.as_flattened_mut(), N, &mut e.row_scale);
        if let Err(err) = lu_factor_inline(e.lu.as_flattened_mut(), N, &mut e.pivots) {
            e.factored_dt = f64::NAN;
            return Err(err);
        }
        // The swaps applied in turn to the row indices: where each row of the factors came
        // from (the swaps' composition, so a solve reads its right-hand side in that order
        // instead of swapping it).
        for (i, o) in e.order.iter_mut().enumerate() {
            *o = i;
        }
        for k in 0..N {
            e.order.swap(k, e.pivots[k].min(N - 1));
        }
        e.factored_dt = if e.constant { self.dt } else { f64::NAN };
        Ok(())
    }

    #[inline]
    fn update(&mut self) -> f64 {
        let e = &mut *self.e;
        let mut rhs = [0.0; N];
        for i in 0..N {
            rhs[i] = -e.f[i] * e.row_scale[i];
        }
        let dx = lu_solve_array(&e.lu, &e.order, &rhs);
        let mut norm = NanMax::new();
        for i in 0..N {
            let d = dx[i] * e.col_scale[i];
            e.trial[i] += d;
            e.trial_wdot[i] = (self.alpha0 * e.trial[i] + e.beta[i]) / self.dt;
            norm.push(weighted(d, e.trial[i], e.weights[i]));
        }
        e.dae
            .residual(self.t, &e.trial, &e.trial_wdot, &e.known, &mut e.f);
        norm.get()
    }

    #[inline]
    fn residual_norm(&self) -> f64 {
        max_abs(&self.e.f)
    }

    #[inline]
    fn backward_ok(&mut self, tol: f64) -> bool {
        let e = &*self.e;
        (0..N).all(|r| {
            // The bound is at least tol: a row within it needs no sum (a NaN goes on and fails).
            if e.f[r].abs() <= tol {
                return true;
            }
            let row: f64 = (0..N)
                .map(|c| e.abs_newton[r][c] * (1.0 + e.trial[c].abs()))
                .sum();
            e.f[r].abs() <= tol * (1.0 + row)
        })
    }
}

/// `A⁻¹ b` from the factors of [`crate::linalg::lu_factor`] and their row order: the operations of
/// [`crate::linalg::lu_solve`] in the same order, with every bound known and the row swaps
/// read through `order`.
#[inline]
fn lu_solve_array<const N: usize>(
    lu: &[[f64; N]; N],
    order: &[usize; N],
    b: &[f64; N],
) -> [f64; N] {
    let mut x = [0.0; N];
    for r in 0..N {
        let mut s = b[order[r]];
        for c in 0..r {
            s -= lu[r][c] * x[c];
        }
        x[r] = s;
    }
    for r in (0..N).rev() {
        let mut s = x[r];
        for c in r + 1..N {
            s -= lu[r][c] * x[c];
        }
        x[r] = s / lu[r][r];
    }
    x
}
