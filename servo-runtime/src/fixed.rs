//! Implicit Euler on fixed-size arrays: the real-time path for small models.
//!
//! [`FixedEuler`] takes the model's sizes as const parameters (the generated `N` and `KNOWN`),
//! so every loop has a compile-time bound, the state, Jacobians and factors live in the
//! integrator itself (no buffers to lend, nothing to split per step), and the step is the
//! work a hand-written solver does: for a model with constant Jacobians, the Newton matrix
//! factored once per step size with its scales folded into the factors,
//! one forward and back substitution per update, and the acceptance test's row terms
//! `|J_rc|` kept from the factorization.
//!
//! It is the general [`crate::Integrator`]'s implicit Euler, not a second method: the same
//! first iterate, Newton matrix, scaling, pivots, update and acceptance test (the runtime's one
//! Newton iteration, `newton.rs`), in the same floating-point operations up to exact
//! power-of-two scalings, so both produce the same states to the last bit
//! (`models/tests/fixed_euler.rs`). It covers implicit Euler and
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
    /// The step's iterate, its ẇ = (iterate − w_n)/Δt and its residual: the step's own
    /// until it is accepted.
    trial: [f64; N],
    trial_wdot: [f64; N],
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
    /// The Newton norm's weights, the column scales and 1/Δt, and the step size Δt they
    /// are for.
    weights: [f64; N],
    col_scale: [f64; N],
    inv_dt: f64,
    weights_dt: f64,
    row_scale: [f64; N],
    /// The row and column scales are folded into `lu` (see [`fold_scales`]).
    folded: bool,
}

impl<D: Dae, const N: usize, const K: usize> FixedEuler<D, N, K> {
    /// Start at `t0` with the state `w0` (use [`crate::consistent_initial_values`] for it).
    /// Errors if either is not finite, if the model's sizes are not `N` and `K`, if it has
    /// dummy derivatives (the extended form: use [`crate::Integrator`]) or if `method` is not
    /// (linear) implicit Euler.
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
        // A finite start keeps every accepted state finite (the acceptance test refuses a
        // non-finite residual), which the first iterate of `step_with` relies on.
        if !(w0.iter().all(|x| x.is_finite()) && t0.is_finite()) {
            return Err(SolveError::BadArgument(
                "the start time and state must be finite",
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
            inv_dt: f64::NAN,
            weights_dt: f64::NAN,
            row_scale: [1.0; N],
            folded: false,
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
    // Inlined into the caller's loop, the step keeps its state in registers across the call
    // boundary and the closure is inlined too (about 30 instructions a step on the
    // mass-on-car, `benches/callgrind.sh`).
    #[inline(always)]
    pub fn step_with<F: FnOnce(f64, &mut [f64; K])>(
        &mut self,
        dt: f64,
        known: F,
    ) -> Result<StepStats, SolveError> {
        // A step size equal to the last one was checked then.
        if dt != self.weights_dt {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(SolveError::BadArgument(
                    "the step size must be positive and finite",
                ));
            }
            index_weights(
                self.dae.unknown_indices(),
                dt,
                &mut self.weights,
                &mut self.col_scale,
            );
            self.inv_dt = 1.0 / dt;
            self.weights_dt = dt;
        }
        let t = self.t + dt;
        known(t, &mut self.known);
        if self.constant {
            self.first_iterate(false);
            // From w_n, ẇ = (w_n − w_n)/Δt is +0 for a finite w_n, which every state of a
            // model with constant Jacobians is (see `new`).
            self.trial_wdot = [0.0; N];
        } else {
            self.first_iterate(!self.linear && self.steps > 0);
            for i in 0..N {
                self.trial_wdot[i] = (self.trial[i] - self.w[i]) * self.inv_dt;
            }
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

    /// The first iterate: w_n, or with `extrapolate` (nonlinear models after the first step)
    /// the line through w_{n−1} and w_n (an affine system's update does not depend on it),
    /// in the general integrator's operations (implicit Euler's `α₀ w + β` there is
    /// `w − w_n` here, to the bit). Inlined, so the branch on `extrapolate` goes where it is
    /// a constant.
    #[inline(always)]
    fn first_iterate(&mut self, extrapolate: bool) {
        debug_assert!(BDF[0][0] == 1.0 && BDF[0][1] == -1.0 && EXTRAPOLATION[0][0] == 1.0);
        if extrapolate {
            let [c0, c1, ..] = EXTRAPOLATION[1];
            for i in 0..N {
                self.trial[i] = c0 * self.w[i] + c1 * self.previous[i];
            }
        } else {
            self.trial = self.w;
        }
    }

    /// Form and factor the Newton matrix `∂F/∂w + α₀/Δt ∂F/∂ẇ` at the trial iterate. Kept
    /// out of line, with α₀/Δt computed here: inlined into the step, its constant part (a
    /// model with constant Jacobians) was computed on every step before the branch that
    /// skips it, and so was the division when the caller passed it.
    #[inline(never)]
    fn refactor(&mut self, t: f64, dt: f64) -> Result<(), Singular> {
        let scale = BDF[0][0] / dt;
        self.dae.jacobians(
            t,
            &self.trial,
            &self.trial_wdot,
            &self.known,
            self.dw.as_flattened_mut(),
            self.dwdot.as_flattened_mut(),
        );
        for r in 0..N {
            for c in 0..N {
                let j = self.dw[r][c] + scale * self.dwdot[r][c];
                self.abs_newton[r][c] = j.abs();
                self.lu[r][c] = j * self.col_scale[c];
            }
        }
        equilibrate_rows_inline(self.lu.as_flattened_mut(), N, &mut self.row_scale);
        if let Err(err) = lu_factor_inline(self.lu.as_flattened_mut(), N, &mut self.pivots) {
            self.factored_dt = f64::NAN;
            return Err(err);
        }
        row_order(&self.pivots, &mut self.order);
        // Factors kept across steps carry their scales, so an update solves with −F as it
        // is and returns Δw unscaled.
        self.folded = self.constant
            && fold_scales(&mut self.lu, &self.order, &self.row_scale, &self.col_scale);
        self.factored_dt = if self.constant { dt } else { f64::NAN };
        Ok(())
    }
}

/// One implicit-Euler step's system `F(t, w, (α₀ w + β)/Δt, k) = 0` in w, on the
/// integrator's arrays.
struct Stage<'e, D: Dae, const N: usize, const K: usize> {
    e: &'e mut FixedEuler<D, N, K>,
    t: f64,
    dt: f64,
    /// The stored factors are this step's.
    reuse: bool,
}

impl<D: Dae, const N: usize, const K: usize> System for Stage<'_, D, N, K> {
    #[inline]
    fn factor(&mut self, first: bool) -> Result<(), Singular> {
        if self.reuse || (!first && self.e.constant) {
            return Ok(());
        }
        self.e.refactor(self.t, self.dt)
    }

    #[inline]
    fn update(&mut self) -> f64 {
        let e = &mut *self.e;
        // −F as the general integrator negates it (solving with F and subtracting can
        // differ in the sign of an exact zero: x − x is +0 whatever the sign of x).
        let mut rhs = e.f.map(|f| -f);
        if !e.folded {
            for i in 0..N {
                rhs[i] *= e.row_scale[i];
            }
        }
        let mut dx = lu_solve_array(&e.lu, &e.order, &rhs);
        if !e.folded {
            for i in 0..N {
                dx[i] *= e.col_scale[i];
            }
        }
        let mut norm = NanMax::new();
        for i in 0..N {
            let d = dx[i];
            e.trial[i] += d;
            e.trial_wdot[i] = (e.trial[i] - e.w[i]) * e.inv_dt;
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

/// The row swaps of an LU factorization applied in turn to the row indices: where each row of
/// the factors came from (the swaps' composition, so a solve reads its right-hand side in that
/// order instead of swapping it).
fn row_order<const N: usize>(pivots: &[usize; N], order: &mut [usize; N]) {
    for (i, o) in order.iter_mut().enumerate() {
        *o = i;
    }
    for k in 0..N {
        order.swap(k, pivots[k].min(N - 1));
    }
}

/// The factors `L U` of the scaled matrix `R A C` (row r of the factors from row `order[r]`
/// of A, R and C diagonal powers of two) turned into factors of A itself: with `D_r` the row
/// scale of factor row r, `L_rc D_c / D_r` below the diagonal, `U_rc / (D_r C_c)` above it
/// and the reciprocal pivots `D_r C_r / U_rr` on it. A solve with them gives
/// `C (RAC)⁻¹ R b` of the scaled factors in the same
/// operations, each scaled by a power of two, so to the last bit (unless an intermediate
/// value of the solve is subnormal). Leaves `lu` unchanged and returns false where an entry
/// would leave the normal range (the scaling would then not be exact).
fn fold_scales<const N: usize>(
    lu: &mut [[f64; N]; N],
    order: &[usize; N],
    row_scale: &[f64; N],
    col_scale: &[f64; N],
) -> bool {
    let d: [f64; N] = core::array::from_fn(|r| row_scale[order[r]]);
    let exact = |x: f64| x == 0.0 || x.is_normal();
    let mut folded = *lu;
    for r in 0..N {
        for c in 0..N {
            let factor = if c < r {
                d[c] / d[r]
            } else if c == r {
                d[r] * col_scale[c]
            } else {
                1.0 / (d[r] * col_scale[c])
            };
            let v = lu[r][c] * factor;
            if !(factor.is_normal() && exact(lu[r][c]) && exact(v)) {
                return false;
            }
            folded[r][c] = v;
        }
    }
    *lu = folded;
    true
}

/// `A⁻¹ b` from the factors of [`crate::linalg::lu_factor`] and their row order: the operations of
/// [`crate::linalg::lu_solve`] in the same order, with every bound known and the row swaps
/// read through `order`.
#[inline(always)]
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
        x[r] = s * lu[r][r];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scaled factors of `a` with column scales `col` (as `FixedEuler` forms them), their
    /// row scales and row order.
    fn scaled_factors<const N: usize>(
        a: &[[f64; N]; N],
        col: &[f64; N],
    ) -> ([[f64; N]; N], [f64; N], [usize; N]) {
        let mut lu = *a;
        for row in lu.iter_mut() {
            for (x, c) in row.iter_mut().zip(col) {
                *x *= c;
            }
        }
        let mut row_scale = [1.0; N];
        equilibrate_rows_inline(lu.as_flattened_mut(), N, &mut row_scale);
        let mut pivots = [0; N];
        lu_factor_inline(lu.as_flattened_mut(), N, &mut pivots).unwrap();
        let mut order = [0; N];
        row_order(&pivots, &mut order);
        (lu, row_scale, order)
    }

    #[test]
    fn folded_factors_solve_to_the_same_bits_as_scaled_ones() {
        // Rows and columns of very different sizes (an index-3 form's Newton matrix at a
        // small step), so the scales are far from 1.
        let a = [
            [1e4, 0.0, -1.0, 0.0],
            [3.0, 2e4, 0.5, -1.0],
            [0.0, 7e-3, 1e8, 2.0],
            [1.0, 1.0, 0.0, 1e-6],
        ];
        let col = [1.0, 0.5, 2f64.powi(-20), 2f64.powi(-30)];
        let (lu, row_scale, order) = scaled_factors(&a, &col);
        let mut folded = lu;
        assert!(fold_scales(&mut folded, &order, &row_scale, &col));
        let b = [0.3, -1.7, 2.9e3, 4.1e-5];
        let scaled_rhs: [f64; 4] = core::array::from_fn(|i| b[i] * row_scale[i]);
        let x = lu_solve_array(&lu, &order, &scaled_rhs);
        let unscaled: [f64; 4] = core::array::from_fn(|i| x[i] * col[i]);
        let direct = lu_solve_array(&folded, &order, &b);
        assert_eq!(unscaled.map(f64::to_bits), direct.map(f64::to_bits));
        // And it is a solution of A x = b.
        for r in 0..4 {
            let ax: f64 = (0..4).map(|c| a[r][c] * direct[c]).sum();
            assert!((ax - b[r]).abs() <= 1e-12 * (1.0 + b[r].abs()), "row {r}");
        }
    }

    #[test]
    fn factors_that_would_leave_the_normal_range_stay_scaled() {
        // Row scales near 2^-665 and 2^664: L₁₀ D₀/D₁ would underflow.
        let a = [[1e200, 0.0], [1e-200, 1e-200]];
        let col = [1.0, 1.0];
        let (lu, row_scale, order) = scaled_factors(&a, &col);
        let mut folded = lu;
        assert!(!fold_scales(&mut folded, &order, &row_scale, &col));
        assert_eq!(folded, lu);
    }
}
