//! Fixed-step integration of a [`Dae`] for real time: implicit Euler (seed Eqs. 3.27–3.32),
//! linear implicit Euler (one Newton iteration), BDF2–BDF5 (started by 3-stage Radau IIA
//! steps, so the history has the accuracy of the method), Radau IIA with 2 and 3 stages,
//! and consistent initial values by the static equilibrium (Sect. 3.3).
//!
//! Every method's step and the consistent initialization solve their nonlinear system with
//! the one Newton iteration of the runtime (`newton.rs`: one loop, one acceptance test, both
//! documented in [`NewtonOptions`]); this module sets the systems up: `OneStage` for implicit
//! Euler and BDF, `Stages` for Radau IIA, `Equilibrium` for the initial values.
//!
//! **No allocation, no panic.** All buffers are borrowed from the caller ([`Buffers`]), so
//! generated models run from stack arrays; failures are [`SolveError`] values naming the step,
//! and a failed step leaves the integrator at its last good state.

// Index loops read like the linear algebra they implement.
#![allow(clippy::needless_range_loop)]

use crate::dae::Dae;
use crate::linalg::{Singular, lu_factor, lu_solve, sparse_lu_factor, sparse_lu_solve};
use crate::newton::{self, Limits, System, max_abs, nan_max};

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
///
/// Every step (and the consistent initialization) makes at least one Newton update, and an
/// iterate is accepted when either the scaled update is small,
/// `max_i |Δw_i| / (tol (1 + |w_i|)) ≤ 1`, or the residual passes a backward-error test,
/// `|F_r| ≤ tol (1 + Σ_c |J_rc| (1 + |w_c|))` for every row (F is no larger than what a
/// relative perturbation `tol` of w produces, whatever the scaling of the rows). A NaN is never
/// accepted.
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
        let constant = self.dae.jacobian_is_constant();
        let stored = self
            .factored
            .filter(|(h, a0, _)| *h == dt && *a0 == alpha[0]);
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
        let mut system = OneStage {
            dae: &mut self.dae,
            t,
            dt,
            alpha0: alpha[0],
            scale: alpha[0] / dt,
            constant,
            reuse: constant && stored.is_some(),
            sparse: stored.is_some_and(|(_, _, sp)| sp),
            known: kvec,
            trial,
            wdot,
            beta,
            f,
            dx,
            work,
            row_sums,
            dw,
            dwdot,
            jac,
            lu_vals,
            pivots: self.pivots,
            factored: &mut self.factored,
            last_sparse: &mut self.last_sparse,
        };
        let limits = Limits {
            max_iterations: self.options.max_iterations,
            tolerance: self.options.tolerance,
            single: self.method == Method::LinearImplicitEuler,
        };
        newton::solve(&mut system, limits, step, t)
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
        let wk = split(self.real, n, kn);
        for i in 0..s {
            known(self.t + c[i] * dt, &mut wk.known[i * kn..(i + 1) * kn]);
        }
        // Start from K = 0 (the state held), stage values W_i = w.
        for v in wk.kdot[..s * n].iter_mut() {
            *v = 0.0;
        }
        let mut system = Stages {
            dae: &mut self.dae,
            t: self.t,
            dt,
            s,
            n,
            kn,
            c,
            a,
            w: wk.w,
            stage: wk.stage,
            kdot: wk.kdot,
            known: wk.known,
            g: wk.g,
            dx: wk.dx,
            dw: wk.dw,
            dwdot: wk.dwdot,
            jac: wk.jac,
            pivots: self.pivots,
        };
        system.stage_values();
        system.residuals();
        let limits = Limits {
            max_iterations: self.options.max_iterations,
            tolerance: self.options.tolerance,
            single: false,
        };
        let stats = newton::solve(&mut system, limits, step, t_end)?;
        // Stiffly accurate: the new state is the last stage value.
        wk.stage.copy_within((s - 1) * n..s * n, 0);
        Ok(stats)
    }
}

/// The system of one implicit-Euler or BDF step, `F(t, w, (α₀ w + β)/Δt, k) = 0` in w, with
/// the Newton matrix `∂F/∂w + (α₀/Δt) ∂F/∂ẇ` factored densely or along the model's sparse
/// plan, and kept across steps when the Jacobians are constant.
struct OneStage<'s, D: Dae> {
    dae: &'s mut D,
    t: f64,
    dt: f64,
    alpha0: f64,
    /// α₀/Δt.
    scale: f64,
    /// The Jacobians do not depend on the iterate.
    constant: bool,
    /// The stored factorization is this step's (constant Jacobians, same Δt and α₀).
    reuse: bool,
    /// The current factorization is the sparse one.
    sparse: bool,
    known: &'s [f64],
    trial: &'s mut [f64],
    wdot: &'s mut [f64],
    beta: &'s [f64],
    f: &'s mut [f64],
    dx: &'s mut [f64],
    work: &'s mut [f64],
    row_sums: &'s mut [f64],
    dw: &'s mut [f64],
    dwdot: &'s mut [f64],
    jac: &'s mut [f64],
    lu_vals: &'s mut [f64],
    pivots: &'s mut [usize],
    factored: &'s mut Option<(f64, f64, bool)>,
    last_sparse: &'s mut bool,
}

impl<D: Dae> System for OneStage<'_, D> {
    fn factor(&mut self, first: bool) -> Result<(), Singular> {
        // Formed at the first iterate, then at every iterate unless the Jacobians are
        // constant; not at all when this step's factors are stored.
        if self.reuse || (!first && self.constant) {
            return Ok(());
        }
        let n = self.trial.len();
        let (t, scale) = (self.t, self.scale);
        self.sparse = false;
        if self.dae.sparse_plan().is_some()
            && self
                .dae
                .jacobian_values(t, self.trial, self.wdot, self.known, self.dw, self.dwdot)
            && let Some(plan) = self.dae.sparse_plan()
        {
            let vals = &mut self.lu_vals[..plan.nnz()];
            vals.iter_mut().for_each(|x| *x = 0.0);
            for (e, p) in plan.dw_pos.iter().enumerate() {
                vals[*p as usize] += self.dw[e];
            }
            for (e, p) in plan.dwdot_pos.iter().enumerate() {
                vals[*p as usize] += scale * self.dwdot[e];
            }
            // A small pivot under the static order: fall back to dense LU.
            self.sparse = sparse_lu_factor(&plan, vals).is_ok();
        }
        if !self.sparse {
            self.dae
                .jacobians(t, self.trial, self.wdot, self.known, self.dw, self.dwdot);
            for i in 0..n * n {
                self.jac[i] = self.dw[i] + scale * self.dwdot[i];
            }
            if let Err(e) = lu_factor(self.jac, n, self.pivots) {
                *self.factored = None;
                return Err(e);
            }
        }
        *self.factored = if self.constant {
            Some((self.dt, self.alpha0, self.sparse))
        } else {
            None
        };
        *self.last_sparse = self.sparse;
        Ok(())
    }

    fn update(&mut self, tol: f64) -> f64 {
        let n = self.trial.len();
        for i in 0..n {
            self.dx[i] = -self.f[i];
        }
        match (self.sparse, self.dae.sparse_plan()) {
            (true, Some(plan)) => {
                sparse_lu_solve(&plan, &self.lu_vals[..plan.nnz()], self.dx, self.work)
            }
            _ => lu_solve(self.jac, n, self.pivots, self.dx),
        }
        let mut scaled_update: f64 = 0.0;
        for i in 0..n {
            self.trial[i] += self.dx[i];
            self.wdot[i] = (self.alpha0 * self.trial[i] + self.beta[i]) / self.dt;
            scaled_update = nan_max(
                scaled_update,
                self.dx[i].abs() / (tol * (1.0 + self.trial[i].abs())),
            );
        }
        self.dae
            .residual(self.t, self.trial, self.wdot, self.known, self.f);
        scaled_update
    }

    fn residual_norm(&self) -> f64 {
        max_abs(self.f)
    }

    fn backward_ok(&mut self, tol: f64) -> bool {
        if !self.sparse {
            return newton::backward_ok_dense(
                self.f,
                self.dw,
                Some((self.dwdot, self.scale)),
                self.trial,
                tol,
            );
        }
        // Row sums of |J| (1 + |w|) from the pattern values.
        let n = self.trial.len();
        let row_sums = &mut *self.row_sums;
        row_sums.iter_mut().for_each(|x| *x = 0.0);
        let sp = self.dae.sparsity();
        for (e, (r, c)) in sp.dw.iter().enumerate() {
            row_sums[*r as usize] += self.dw[e].abs() * (1.0 + self.trial[*c as usize].abs());
        }
        for (e, (r, c)) in sp.dwdot.iter().enumerate() {
            row_sums[*r as usize] +=
                (self.scale * self.dwdot[e]).abs() * (1.0 + self.trial[*c as usize].abs());
        }
        (0..n).all(|r| self.f[r].abs() <= tol * (1.0 + row_sums[r]))
    }
}

/// The stage system of one s-stage Radau IIA step, in the stage derivatives K:
/// `F(t + c_i h, w + h Σ_j a_ij K_j, K_i) = 0`, with the full stage Jacobian (block (i, j) =
/// h a_ij ∂F/∂w(i) + δ_ij ∂F/∂ẇ(i)) formed and factored every iteration.
struct Stages<'s, D: Dae> {
    dae: &'s mut D,
    /// The step's start time.
    t: f64,
    dt: f64,
    s: usize,
    n: usize,
    kn: usize,
    c: [f64; 3],
    a: [[f64; 3]; 3],
    w: &'s [f64],
    stage: &'s mut [f64],
    kdot: &'s mut [f64],
    known: &'s [f64],
    g: &'s mut [f64],
    dx: &'s mut [f64],
    dw: &'s mut [f64],
    dwdot: &'s mut [f64],
    jac: &'s mut [f64],
    pivots: &'s mut [usize],
}

impl<D: Dae> Stages<'_, D> {
    /// The stage values `W_i = w + h Σ_j a_ij K_j`.
    fn stage_values(&mut self) {
        let (s, n) = (self.s, self.n);
        for i in 0..s {
            for q in 0..n {
                let mut x = self.w[q];
                for j in 0..s {
                    x += self.dt * self.a[i][j] * self.kdot[j * n + q];
                }
                self.stage[i * n + q] = x;
            }
        }
    }

    /// The residuals of every stage into `g`.
    fn residuals(&mut self) {
        let (n, kn) = (self.n, self.kn);
        for i in 0..self.s {
            self.dae.residual(
                self.t + self.c[i] * self.dt,
                &self.stage[i * n..(i + 1) * n],
                &self.kdot[i * n..(i + 1) * n],
                &self.known[i * kn..(i + 1) * kn],
                &mut self.g[i * n..(i + 1) * n],
            );
        }
    }
}

impl<D: Dae> System for Stages<'_, D> {
    fn factor(&mut self, _first: bool) -> Result<(), Singular> {
        let (s, n, kn, dt) = (self.s, self.n, self.kn, self.dt);
        let m = s * n;
        for i in 0..s {
            let (dwi, dwdi) = (
                &mut self.dw[i * n * n..(i + 1) * n * n],
                &mut self.dwdot[i * n * n..(i + 1) * n * n],
            );
            self.dae.jacobians(
                self.t + self.c[i] * dt,
                &self.stage[i * n..(i + 1) * n],
                &self.kdot[i * n..(i + 1) * n],
                &self.known[i * kn..(i + 1) * kn],
                dwi,
                dwdi,
            );
            for j in 0..s {
                for r in 0..n {
                    for q in 0..n {
                        let mut v = dt * self.a[i][j] * dwi[r * n + q];
                        if i == j {
                            v += dwdi[r * n + q];
                        }
                        self.jac[(i * n + r) * m + j * n + q] = v;
                    }
                }
            }
        }
        lu_factor(&mut self.jac[..m * m], m, self.pivots)
    }

    fn update(&mut self, tol: f64) -> f64 {
        let (s, n) = (self.s, self.n);
        let m = s * n;
        for i in 0..m {
            self.dx[i] = -self.g[i];
        }
        lu_solve(&self.jac[..m * m], m, self.pivots, &mut self.dx[..m]);
        for i in 0..m {
            self.kdot[i] += self.dx[i];
        }
        self.stage_values();
        // The update of the stage values, h Σ a_ij ΔK_j, scaled like a state update.
        let mut scaled_update: f64 = 0.0;
        for i in 0..s {
            for q in 0..n {
                let mut d = 0.0;
                for j in 0..s {
                    d += self.dt * self.a[i][j] * self.dx[j * n + q];
                }
                let x = self.stage[i * n + q];
                scaled_update = nan_max(scaled_update, d.abs() / (tol * (1.0 + x.abs())));
            }
        }
        self.residuals();
        scaled_update
    }

    fn residual_norm(&self) -> f64 {
        max_abs(&self.g[..self.s * self.n])
    }

    /// Per stage, with that stage's rows of the stage system (the LU overwrote `jac`, so
    /// they are formed again from `dw`, `dwdot`).
    fn backward_ok(&mut self, tol: f64) -> bool {
        let (s, n, dt) = (self.s, self.n, self.dt);
        (0..s).all(|i| {
            (0..n).all(|r| {
                let mut row = 0.0;
                for j in 0..s {
                    for q in 0..n {
                        let mut v = dt * self.a[i][j] * self.dw[i * n * n + r * n + q];
                        if i == j {
                            v += self.dwdot[i * n * n + r * n + q];
                        }
                        row += v.abs() * (1.0 + self.stage[j * n + q].abs());
                    }
                }
                self.g[i * n + r].abs() <= tol * (1.0 + row)
            })
        })
    }
}

/// The static equilibrium `F(t0, w, 0, k0) = 0` in w (seed Sect. 3.3), with the Newton
/// matrix ∂F/∂w.
struct Equilibrium<'s, D: Dae> {
    dae: &'s mut D,
    t0: f64,
    known: &'s [f64],
    w: &'s mut [f64],
    zero: &'s [f64],
    f: &'s mut [f64],
    dx: &'s mut [f64],
    dw: &'s mut [f64],
    dwdot: &'s mut [f64],
    lu: &'s mut [f64],
    pivots: &'s mut [usize],
}

impl<D: Dae> System for Equilibrium<'_, D> {
    fn factor(&mut self, _first: bool) -> Result<(), Singular> {
        let n = self.w.len();
        self.dae
            .jacobians(self.t0, self.w, self.zero, self.known, self.dw, self.dwdot);
        self.lu.copy_from_slice(self.dw);
        lu_factor(self.lu, n, self.pivots)
    }

    fn update(&mut self, tol: f64) -> f64 {
        let n = self.w.len();
        for i in 0..n {
            self.dx[i] = -self.f[i];
        }
        lu_solve(self.lu, n, self.pivots, self.dx);
        let mut scaled: f64 = 0.0;
        for i in 0..n {
            self.w[i] += self.dx[i];
            scaled = nan_max(scaled, self.dx[i].abs() / (tol * (1.0 + self.w[i].abs())));
        }
        self.dae
            .residual(self.t0, self.w, self.zero, self.known, self.f);
        scaled
    }

    fn residual_norm(&self) -> f64 {
        max_abs(self.f)
    }

    fn backward_ok(&mut self, tol: f64) -> bool {
        newton::backward_ok_dense(self.f, self.dw, None, self.w, tol)
    }
}

/// Consistent initial values (seed Sect. 3.3): the static equilibrium `F(t0, w, 0, k0) = 0`
/// by Newton's method from `w` (the initial guess, overwritten with the solution), with the
/// integrator's iteration and acceptance test (at least 50 iterations allowed: the guess
/// may be far). Uses the same buffers as the integrator. Returns the iterations made.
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
    let (dwdot, rest) = rest.split_at_mut(nn);
    let lu = &mut rest[..nn];
    zero.iter_mut().for_each(|x| *x = 0.0);
    dae.residual(t0, w, zero, k0, f);
    let mut system = Equilibrium {
        dae,
        t0,
        known: k0,
        w,
        zero,
        f,
        dx,
        dw,
        dwdot,
        lu,
        pivots: buffers.pivots,
    };
    let limits = Limits {
        max_iterations: options.max_iterations.max(50),
        tolerance: options.tolerance,
        single: false,
    };
    newton::solve(&mut system, limits, 0, t0).map(|stats| stats.iterations)
}
