//! Fixed-step integration of a [`Dae`] for real time: implicit Euler (seed Eqs. 3.27–3.32),
//! linear implicit Euler (one Newton iteration), BDF2–BDF5 (started by 3-stage Radau IIA
//! steps, so the history has the accuracy of the method), Radau IIA with 2 and 3 stages,
//! and consistent initial values by the static equilibrium (Sect. 3.3).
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
use crate::linalg::{Singular, lu_factor, lu_solve, sparse_lu_factor, sparse_lu_solve};

/// Which fixed-step method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Implicit Euler with Newton's method.
    ImplicitEuler,
    /// Implicit Euler with exactly one Newton iteration per step.
    LinearImplicitEuler,
    /// Backward differentiation formula of order 2 to 5 (fixed step). The first `k − 1`
    /// steps are 3-stage Radau IIA steps, so the start values are accurate to the order.
    Bdf(u8),
    /// Radau IIA with 2 (classical order 3) or 3 stages (order 5).
    RadauIIA(u8),
}

impl Method {
    /// The CLI names of DESIGN.md: `implicit-euler`, `linear-implicit-euler`, `bdf2`…`bdf5`,
    /// `radau3` (2 stages), `radau5` (3 stages).
    pub fn from_name(name: &str) -> Option<Method> {
        Some(match name {
            "implicit-euler" => Method::ImplicitEuler,
            "linear-implicit-euler" => Method::LinearImplicitEuler,
            "bdf2" => Method::Bdf(2),
            "bdf3" => Method::Bdf(3),
            "bdf4" => Method::Bdf(4),
            "bdf5" => Method::Bdf(5),
            "radau3" => Method::RadauIIA(2),
            "radau5" => Method::RadauIIA(3),
            _ => return None,
        })
    }
}

/// BDF coefficients α₀ … α_k of `ẇ_{n+1} ≈ (1/h) Σ α_j w_{n+1−j}`.
const BDF: [[f64; 6]; 5] = [
    [1.0, -1.0, 0.0, 0.0, 0.0, 0.0],
    [1.5, -2.0, 0.5, 0.0, 0.0, 0.0],
    [11.0 / 6.0, -3.0, 1.5, -1.0 / 3.0, 0.0, 0.0],
    [25.0 / 12.0, -4.0, 3.0, -4.0 / 3.0, 0.25, 0.0],
    [137.0 / 60.0, -5.0, 5.0, -10.0 / 3.0, 1.25, -0.2],
];

/// Radau IIA: (c, A) for s = 2, 3 (b is the last row of A: stiffly accurate).
fn radau(s: usize) -> ([f64; 3], [[f64; 3]; 3]) {
    if s == 2 {
        (
            [1.0 / 3.0, 1.0, 0.0],
            [[5.0 / 12.0, -1.0 / 12.0, 0.0], [0.75, 0.25, 0.0], [0.0; 3]],
        )
    } else {
        let r = libm::sqrt(6.0);
        (
            [(4.0 - r) / 10.0, (4.0 + r) / 10.0, 1.0],
            [
                [
                    (88.0 - 7.0 * r) / 360.0,
                    (296.0 - 169.0 * r) / 1800.0,
                    (-2.0 + 3.0 * r) / 225.0,
                ],
                [
                    (296.0 + 169.0 * r) / 1800.0,
                    (88.0 + 7.0 * r) / 360.0,
                    (-2.0 - 3.0 * r) / 225.0,
                ],
                [(16.0 - r) / 36.0, (16.0 + r) / 36.0, 1.0 / 9.0],
            ],
        )
    }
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
    /// `max |F_i|` at the accepted iterate (all stages for Radau IIA).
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

impl SolveError {
    /// The step it happened in (0: the initialization); `None` for a bad argument.
    pub fn step(&self) -> Option<usize> {
        match *self {
            SolveError::NoConvergence { step, .. }
            | SolveError::Singular { step, .. }
            | SolveError::NonFinite { step, .. } => Some(step),
            SolveError::BadArgument(_) => None,
        }
    }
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

/// Caller-owned storage: `real.len() ≥ Buffers::real_len(n, k)`,
/// `pivots.len() ≥ Buffers::pivots_len(n)` for N = n unknowns and k known signals.
#[derive(Debug)]
pub struct Buffers<'a> {
    /// Reals.
    pub real: &'a mut [f64],
    /// Row swaps of the LU factorization.
    pub pivots: &'a mut [usize],
}

impl Buffers<'_> {
    /// Reals needed for n unknowns and k known signals (every method).
    pub const fn real_len(n: usize, k: usize) -> usize {
        // w, history (5), stage values, stage derivatives, updates, residuals (3 each),
        // ∂F/∂w and ∂F/∂ẇ per stage (3 each), the stage system (9), known signals (3).
        n + 5 * n + 12 * n + 6 * n * n + 9 * n * n + 3 * k
    }

    /// Pivots needed for n unknowns.
    pub const fn pivots_len(n: usize) -> usize {
        3 * n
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
    kn: usize,
    real: &'a mut [f64],
    pivots: &'a mut [usize],
    /// The step size and α₀ the stored factorization belongs to (constant Jacobians only),
    /// and whether it is the sparse one.
    factored: Option<(f64, f64, bool)>,
    /// Whether the last one-stage step's Jacobians are stored as pattern values (sparse).
    last_sparse: bool,
    /// α₀/Δt of the last accepted one-stage (Euler, BDF) step: its Newton matrix is
    /// `∂F/∂w + scale ∂F/∂ẇ`, with the Jacobians of the last iterate still in the buffer.
    last_scale: Option<f64>,
}

/// Views of the real buffer.
struct Work<'b> {
    w: &'b mut [f64],
    history: &'b mut [f64],
    stage: &'b mut [f64],
    kdot: &'b mut [f64],
    dx: &'b mut [f64],
    g: &'b mut [f64],
    dw: &'b mut [f64],
    dwdot: &'b mut [f64],
    jac: &'b mut [f64],
    known: &'b mut [f64],
}

fn split<'b>(real: &'b mut [f64], n: usize, kn: usize) -> Work<'b> {
    let (w, r) = real.split_at_mut(n);
    let (history, r) = r.split_at_mut(5 * n);
    let (stage, r) = r.split_at_mut(3 * n);
    let (kdot, r) = r.split_at_mut(3 * n);
    let (dx, r) = r.split_at_mut(3 * n);
    let (g, r) = r.split_at_mut(3 * n);
    let (dw, r) = r.split_at_mut(3 * n * n);
    let (dwdot, r) = r.split_at_mut(3 * n * n);
    let (jac, r) = r.split_at_mut(9 * n * n);
    let known = &mut r[..3 * kn];
    Work {
        w,
        history,
        stage,
        kdot,
        dx,
        g,
        dw,
        dwdot,
        jac,
        known,
    }
}

/// `max |v_i|`, NaN if any entry is NaN (`f64::max` would drop it, and a NaN residual
/// would then pass the convergence test).
fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| nan_max(m, x.abs()))
}

/// `a.max(b)`, but NaN if either is NaN.
#[inline]
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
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
        let kn = dae.known_len();
        if w0.len() != n
            || buffers.real.len() < Buffers::real_len(n, kn)
            || buffers.pivots.len() < Buffers::pivots_len(n)
        {
            return Err(SolveError::BadArgument(
                "state or buffer length does not fit the DAE",
            ));
        }
        match method {
            Method::Bdf(k) if !(2..=5).contains(&k) => {
                return Err(SolveError::BadArgument("BDF orders are 2 to 5"));
            }
            Method::RadauIIA(s) if !(2..=3).contains(&s) => {
                return Err(SolveError::BadArgument("Radau IIA has 2 or 3 stages here"));
            }
            _ => {}
        }
        let real = buffers.real;
        real[..n].copy_from_slice(w0);
        real[n..2 * n].copy_from_slice(w0);
        Ok(Integrator {
            dae,
            method,
            options,
            t: t0,
            steps: 0,
            n,
            kn,
            real,
            pivots: buffers.pivots,
            factored: None,
            last_scale: None,
            last_sparse: false,
        })
    }

    /// The current (last accepted) state.
    pub fn state(&self) -> &[f64] {
        &self.real[..self.n]
    }

    /// The current time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Steps accepted so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Whether the last implicit-Euler or BDF step factored the Newton matrix along the
    /// model's sparse plan (false: dense LU, because there is no plan or a pivot was small).
    pub fn used_sparse_lu(&self) -> bool {
        self.last_sparse
    }

    /// The Newton matrix `∂F/∂w + (α₀/Δt) ∂F/∂ẇ` of the last accepted implicit-Euler or BDF
    /// step, at its last iterate, row-major into `out` (N²): for the condition number of
    /// seed Fig. 15. `false` (and `out` untouched) after a Radau IIA step or before any step.
    pub fn newton_matrix(&self, out: &mut [f64]) -> bool {
        let (n, kn) = (self.n, self.kn);
        let Some(scale) = self.last_scale else {
            return false;
        };
        if out.len() < n * n {
            return false;
        }
        // Read-only view of the buffer layout of `split`.
        let dw_at = n + 5 * n + 12 * n;
        let dwdot_at = dw_at + 3 * n * n;
        let _ = kn;
        if self.last_sparse {
            // The Jacobians are stored as pattern values.
            out[..n * n].iter_mut().for_each(|x| *x = 0.0);
            let sp = self.dae.sparsity();
            for (e, (r, c)) in sp.dw.iter().enumerate() {
                out[*r as usize * n + *c as usize] += self.real[dw_at + e];
            }
            for (e, (r, c)) in sp.dwdot.iter().enumerate() {
                out[*r as usize * n + *c as usize] += scale * self.real[dwdot_at + e];
            }
            return true;
        }
        for i in 0..n * n {
            out[i] = self.real[dw_at + i] + scale * self.real[dwdot_at + i];
        }
        true
    }

    /// Advance by `dt`; `known(t, k)` fills the known signals at any time inside the step
    /// (Radau IIA evaluates them at its stage times). On error the state and time are
    /// unchanged.
    pub fn step_with<K: FnMut(f64, &mut [f64])>(
        &mut self,
        dt: f64,
        mut known: K,
    ) -> Result<StepStats, SolveError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SolveError::BadArgument(
                "the step size must be positive and finite",
            ));
        }
        let step = self.steps + 1;
        self.last_scale = None;
        let stats = match self.method {
            Method::ImplicitEuler | Method::LinearImplicitEuler => {
                let st = self.multistep(dt, 1, &mut known)?;
                self.last_scale = Some(BDF[0][0] / dt);
                st
            }
            Method::Bdf(k) => {
                let k = k as usize;
                if step < k {
                    self.radau_step(dt, 3, &mut known)?
                } else {
                    let st = self.multistep(dt, k, &mut known)?;
                    self.last_scale = Some(BDF[k - 1][0] / dt);
                    st
                }
            }
            Method::RadauIIA(s) => self.radau_step(dt, s as usize, &mut known)?,
        };
        // Accept: shift the history (newest first) and move time.
        let n = self.n;
        let wk = split(self.real, n, self.kn);
        wk.history.copy_within(0..4 * n, n);
        wk.history[..n].copy_from_slice(&wk.stage[..n]);
        wk.w.copy_from_slice(&wk.stage[..n]);
        self.t += dt;
        self.steps = step;
        Ok(stats)
    }

    /// [`Integrator::step_with`] with the known signals `k` at the new time, for the methods
    /// that evaluate them only there (implicit Euler, linear implicit Euler, BDF after its
    /// start-up).
    pub fn step(&mut self, dt: f64, k: &[f64]) -> Result<StepStats, SolveError> {
        if k.len() != self.kn {
            return Err(SolveError::BadArgument(
                "known-signal length does not fit the DAE",
            ));
        }
        let needs_stages = match self.method {
            Method::RadauIIA(_) => true,
            Method::Bdf(order) => self.steps + 1 < order as usize,
            _ => false,
        };
        if needs_stages {
            return Err(SolveError::BadArgument(
                "this method evaluates the reference inside the step: use step_with",
            ));
        }
        self.step_with(dt, |_, out| out.copy_from_slice(k))
    }

    /// One BDF-k step (k = 1 is implicit Euler): unknown `w_{n+1}`, left in `stage[..n]`.
    fn multistep<K: FnMut(f64, &mut [f64])>(
        &mut self,
        dt: f64,
        order: usize,
        known: &mut K,
    ) -> Result<StepStats, SolveError> {
        let (n, kn) = (self.n, self.kn);
        let step = self.steps + 1;
        let t = self.t + dt;
        let alpha = &BDF[order - 1];
        let tol = self.options.tolerance;
        let constant = self.dae.jacobian_is_constant();
        let stored = self
            .factored
            .filter(|(h, a0, _)| *h == dt && *a0 == alpha[0]);
        let reuse = constant && stored.is_some();
        let mut sparse = stored.is_some_and(|(_, _, sp)| sp);
        let scale = alpha[0] / dt;
        let wk = split(self.real, n, kn);
        let kvec = &mut wk.known[..kn];
        known(t, kvec);
        // β = Σ_{j≥1} α_j w_{n+1−j}, in dx[n..2n]; the iterate in stage[..n]; ẇ in kdot[..n].
        let (dx, rest) = wk.dx.split_at_mut(n);
        let (beta, rest) = rest.split_at_mut(n);
        let work = &mut rest[..n];
        let (trial, wdot) = (&mut wk.stage[..n], &mut wk.kdot[..n]);
        for i in 0..n {
            let mut b = 0.0;
            for j in 1..=order {
                b += alpha[j] * wk.history[(j - 1) * n + i];
            }
            beta[i] = b;
            trial[i] = wk.w[i];
            wdot[i] = (alpha[0] * trial[i] + b) / dt;
        }
        let (f, rest) = wk.g.split_at_mut(n);
        let row_sums = &mut rest[..n];
        // Dense path: dw, dwdot, jac (n² each). Sparse path: the pattern values in dw, dwdot,
        // the LU values in the second n² block of jac.
        let (dw, dwdot) = (&mut wk.dw[..n * n], &mut wk.dwdot[..n * n]);
        let (jac, lu_vals) = wk.jac.split_at_mut(n * n);
        self.dae.residual(t, trial, wdot, kvec, f);
        let mut stats = StepStats::default();
        loop {
            let fresh = !reuse && (stats.iterations == 0 || !constant);
            if fresh {
                sparse = false;
                if self.dae.sparse_plan().is_some()
                    && self.dae.jacobian_values(t, trial, wdot, kvec, dw, dwdot)
                    && let Some(plan) = self.dae.sparse_plan()
                {
                    let vals = &mut lu_vals[..plan.nnz()];
                    vals.iter_mut().for_each(|x| *x = 0.0);
                    for (e, p) in plan.dw_pos.iter().enumerate() {
                        vals[*p as usize] += dw[e];
                    }
                    for (e, p) in plan.dwdot_pos.iter().enumerate() {
                        vals[*p as usize] += scale * dwdot[e];
                    }
                    // A small pivot under the static order: fall back to dense LU.
                    sparse = sparse_lu_factor(&plan, vals).is_ok();
                }
                if !sparse {
                    self.dae.jacobians(t, trial, wdot, kvec, dw, dwdot);
                    for i in 0..n * n {
                        jac[i] = dw[i] + scale * dwdot[i];
                    }
                    if let Err(e) = lu_factor(jac, n, self.pivots) {
                        self.factored = None;
                        return Err(singular(e, step, t));
                    }
                }
                self.factored = if constant {
                    Some((dt, alpha[0], sparse))
                } else {
                    None
                };
                self.last_sparse = sparse;
            }
            for i in 0..n {
                dx[i] = -f[i];
            }
            match (sparse, self.dae.sparse_plan()) {
                (true, Some(plan)) => sparse_lu_solve(&plan, &lu_vals[..plan.nnz()], dx, work),
                _ => lu_solve(jac, n, self.pivots, dx),
            }
            let mut scaled_update: f64 = 0.0;
            for i in 0..n {
                trial[i] += dx[i];
                wdot[i] = (alpha[0] * trial[i] + beta[i]) / dt;
                scaled_update =
                    nan_max(scaled_update, dx[i].abs() / (tol * (1.0 + trial[i].abs())));
            }
            stats.iterations += 1;
            self.dae.residual(t, trial, wdot, kvec, f);
            let residual_norm = max_abs(f);
            if !residual_norm.is_finite() || !scaled_update.is_finite() {
                return Err(SolveError::NonFinite { step, t });
            }
            stats.residual_norm = residual_norm;
            stats.scaled_update = scaled_update;
            let converged = scaled_update <= 1.0 || {
                if sparse {
                    // Row sums of |J| (1 + |w|) from the pattern values.
                    row_sums.iter_mut().for_each(|x| *x = 0.0);
                    let sp = self.dae.sparsity();
                    for (e, (r, c)) in sp.dw.iter().enumerate() {
                        row_sums[*r as usize] += dw[e].abs() * (1.0 + trial[*c as usize].abs());
                    }
                    for (e, (r, c)) in sp.dwdot.iter().enumerate() {
                        row_sums[*r as usize] +=
                            (scale * dwdot[e]).abs() * (1.0 + trial[*c as usize].abs());
                    }
                    (0..n).all(|r| f[r].abs() <= tol * (1.0 + row_sums[r]))
                } else {
                    backward_ok(f, dw, dwdot, scale, trial, n, tol)
                }
            };
            if self.method == Method::LinearImplicitEuler || converged {
                return Ok(stats);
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
    }

    /// One s-stage Radau IIA step: unknown stage derivatives K_i with
    /// `F(t + c_i h, w + h Σ_j a_ij K_j, K_i) = 0`; the new state (the last stage value) is
    /// left in `stage[..n]`.
    fn radau_step<K: FnMut(f64, &mut [f64])>(
        &mut self,
        dt: f64,
        s: usize,
        known: &mut K,
    ) -> Result<StepStats, SolveError> {
        let (n, kn) = (self.n, self.kn);
        let step = self.steps + 1;
        let t_end = self.t + dt;
        let (c, a) = radau(s);
        let tol = self.options.tolerance;
        let m = s * n;
        let wk = split(self.real, n, kn);
        for i in 0..s {
            known(self.t + c[i] * dt, &mut wk.known[i * kn..(i + 1) * kn]);
        }
        // Start from K = 0 (the state held), stage values W_i = w.
        for v in wk.kdot[..m].iter_mut() {
            *v = 0.0;
        }
        let stage_values = |w: &[f64], kdot: &[f64], out: &mut [f64]| {
            for i in 0..s {
                for q in 0..n {
                    let mut x = w[q];
                    for j in 0..s {
                        x += dt * a[i][j] * kdot[j * n + q];
                    }
                    out[i * n + q] = x;
                }
            }
        };
        stage_values(wk.w, wk.kdot, wk.stage);
        let mut stats = StepStats::default();
        let residuals = |dae: &mut D, stage: &[f64], kdot: &[f64], known: &[f64], g: &mut [f64]| {
            for i in 0..s {
                dae.residual(
                    self.t + c[i] * dt,
                    &stage[i * n..(i + 1) * n],
                    &kdot[i * n..(i + 1) * n],
                    &known[i * kn..(i + 1) * kn],
                    &mut g[i * n..(i + 1) * n],
                );
            }
        };
        residuals(&mut self.dae, wk.stage, wk.kdot, wk.known, wk.g);
        loop {
            // The stage system's Jacobian: block (i, j) = h a_ij ∂F/∂w(i) + δ_ij ∂F/∂ẇ(i).
            for i in 0..s {
                let (dwi, dwdi) = (
                    &mut wk.dw[i * n * n..(i + 1) * n * n],
                    &mut wk.dwdot[i * n * n..(i + 1) * n * n],
                );
                self.dae.jacobians(
                    self.t + c[i] * dt,
                    &wk.stage[i * n..(i + 1) * n],
                    &wk.kdot[i * n..(i + 1) * n],
                    &wk.known[i * kn..(i + 1) * kn],
                    dwi,
                    dwdi,
                );
                for j in 0..s {
                    for r in 0..n {
                        for q in 0..n {
                            let mut v = dt * a[i][j] * dwi[r * n + q];
                            if i == j {
                                v += dwdi[r * n + q];
                            }
                            wk.jac[(i * n + r) * m + j * n + q] = v;
                        }
                    }
                }
            }
            if let Err(e) = lu_factor(&mut wk.jac[..m * m], m, self.pivots) {
                return Err(singular(e, step, t_end));
            }
            for i in 0..m {
                wk.dx[i] = -wk.g[i];
            }
            lu_solve(&wk.jac[..m * m], m, self.pivots, &mut wk.dx[..m]);
            for i in 0..m {
                wk.kdot[i] += wk.dx[i];
            }
            stage_values(wk.w, wk.kdot, wk.stage);
            // The update of the stage values, h Σ a_ij ΔK_j, scaled like a state update.
            let mut scaled_update: f64 = 0.0;
            for i in 0..s {
                for q in 0..n {
                    let mut d = 0.0;
                    for j in 0..s {
                        d += dt * a[i][j] * wk.dx[j * n + q];
                    }
                    let x = wk.stage[i * n + q];
                    scaled_update = nan_max(scaled_update, d.abs() / (tol * (1.0 + x.abs())));
                }
            }
            stats.iterations += 1;
            residuals(&mut self.dae, wk.stage, wk.kdot, wk.known, wk.g);
            let residual_norm = max_abs(&wk.g[..m]);
            if !residual_norm.is_finite() || !scaled_update.is_finite() {
                return Err(SolveError::NonFinite { step, t: t_end });
            }
            stats.residual_norm = residual_norm;
            stats.scaled_update = scaled_update;
            // The backward-error test per stage, with that stage's Jacobian rows of the
            // stage system (block row i of `jac` was overwritten by the LU, so use dw, dwdot
            // with the diagonal block's weights).
            let backward = (0..s).all(|i| {
                (0..n).all(|r| {
                    let mut row = 0.0;
                    for j in 0..s {
                        for q in 0..n {
                            let mut v = dt * a[i][j] * wk.dw[i * n * n + r * n + q];
                            if i == j {
                                v += wk.dwdot[i * n * n + r * n + q];
                            }
                            row += v.abs() * (1.0 + wk.stage[j * n + q].abs());
                        }
                    }
                    wk.g[i * n + r].abs() <= tol * (1.0 + row)
                })
            });
            if scaled_update <= 1.0 || backward {
                break;
            }
            if stats.iterations >= self.options.max_iterations {
                return Err(SolveError::NoConvergence {
                    step,
                    t: t_end,
                    iterations: stats.iterations,
                    residual_norm,
                });
            }
        }
        // Stiffly accurate: the new state is the last stage value.
        wk.stage.copy_within((s - 1) * n..s * n, 0);
        Ok(stats)
    }
}

fn singular(e: Singular, step: usize, t: f64) -> SolveError {
    match e {
        Singular::Pivot { column, .. } => SolveError::Singular { step, t, column },
        Singular::NonFinite => SolveError::NonFinite { step, t },
    }
}

/// The backward-error residual test: `|F_r| ≤ tol (1 + Σ_c |J_rc| (1 + |w_c|))` for every row,
/// with `J = ∂F/∂w + scale ∂F/∂ẇ`.
fn backward_ok(
    f: &[f64],
    dw: &[f64],
    dwdot: &[f64],
    scale: f64,
    w: &[f64],
    n: usize,
    tol: f64,
) -> bool {
    (0..n).all(|r| {
        let row: f64 = (0..n)
            .map(|c| (dw[r * n + c] + scale * dwdot[r * n + c]).abs() * (1.0 + w[c].abs()))
            .sum();
        f[r].abs() <= tol * (1.0 + row)
    })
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
    if w.len() != n
        || buffers.real.len() < Buffers::real_len(n, dae.known_len())
        || buffers.pivots.len() < Buffers::pivots_len(n)
    {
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
            scaled = nan_max(scaled, dx[i].abs() / (tol * (1.0 + w[i].abs())));
        }
        dae.residual(t0, w, zero, k0, f);
        let residual = max_abs(f);
        if !residual.is_finite() || !scaled.is_finite() {
            return Err(SolveError::NonFinite { step: 0, t: t0 });
        }
        if scaled <= 1.0 || residual <= tol * tol {
            return Ok(iteration);
        }
    }
    let residual = max_abs(f);
    Err(SolveError::NoConvergence {
        step: 0,
        t: t0,
        iterations: limit,
        residual_norm: residual,
    })
}
