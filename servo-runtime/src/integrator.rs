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

use crate::dae::{Dae, DummyDerivatives};
use crate::dummies::{self, NONE, SWITCH_RATIO};
use crate::linalg::{
    Singular, equilibrate_rows, lu_factor, lu_solve, reciprocal_power_of_two, sparse_lu_factor,
    sparse_lu_solve,
};
use crate::newton::{self, Limits, NanMax, System, max_abs, weighted};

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

/// The states kept (w_n … w_{n−4}): as many as BDF-5 and the extrapolation of degree 4 read.
const HISTORY: usize = 5;

/// BDF coefficients α₀ … α_k of `ẇ_{n+1} ≈ (1/h) Σ α_j w_{n+1−j}`.
pub(crate) const BDF: [[f64; 6]; 5] = [
    [1.0, -1.0, 0.0, 0.0, 0.0, 0.0],
    [1.5, -2.0, 0.5, 0.0, 0.0, 0.0],
    [11.0 / 6.0, -3.0, 1.5, -1.0 / 3.0, 0.0, 0.0],
    [25.0 / 12.0, -4.0, 3.0, -4.0 / 3.0, 0.25, 0.0],
    [137.0 / 60.0, -5.0, 5.0, -10.0 / 3.0, 1.25, -0.2],
];

/// The extrapolation to t_{n+1} of the polynomial of degree p through w_n, …, w_{n−p}:
/// `Σ_j (−1)^j C(p+1, j+1) w_{n−j}` (row p).
pub(crate) const EXTRAPOLATION: [[f64; 5]; 5] = [
    [1.0, 0.0, 0.0, 0.0, 0.0],
    [2.0, -1.0, 0.0, 0.0, 0.0],
    [3.0, -3.0, 1.0, 0.0, 0.0],
    [4.0, -6.0, 4.0, -1.0, 0.0],
    [5.0, -10.0, 10.0, -5.0, 1.0],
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
/// Every step (and the consistent initialization) makes at least one Newton update. Updates
/// are measured in the weighted norm `max_j Δt^(k_j − 1) |Δw_j| / (1 + |w_j|)`, k_j the index
/// of unknown j ([`Dae::unknown_indices`]; Δt = 1 for the initialization), and an iterate is
/// accepted when the error the convergence rate leaves in it, `θ/(1 − θ) ‖Δw‖` with
/// `θ = ‖Δw_k‖/‖Δw_{k−1}‖`, is within `tolerance` (the first update: `‖Δw_0‖` itself). An
/// iterate whose residual is at the rounding level (within 16 ε of its row's terms) is
/// accepted, since no update can improve it: so an affine DAE (constant Jacobians) stops
/// after its first update, or refines it with the same factors. A NaN is never accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Iterations per step (the seed uses 10).
    pub max_iterations: usize,
    /// The bound on the estimated error of the accepted iterate, relative and absolute, in
    /// the weighted norm.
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
    /// The weighted norm of the last update (see [`NewtonOptions`]).
    pub update_norm: f64,
    /// The dummy derivatives were picked anew after this step (index-1 forms with a choice
    /// of dummies, see [`crate::DummyDerivatives`]).
    pub dummy_switch: bool,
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
        // ∂F/∂w and ∂F/∂ẇ per stage (3 each), the stage system (9), known signals (3), the
        // weights of the Newton norm and the column scales (1 each), the row scales (3), the
        // last step's derivative (1).
        n + HISTORY * n + 12 * n + 6 * n * n + 9 * n * n + 3 * k + 6 * n
    }

    /// Pivots (and the dummy derivatives' picks) needed for n unknowns.
    pub const fn pivots_len(n: usize) -> usize {
        7 * n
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
    /// The step size the Newton norm's weights and the column scales in the buffer were
    /// computed for (NaN: none yet); they depend on Δt alone.
    weights_dt: f64,
    /// Whether the dummy derivatives have been picked (at the first step).
    picked: bool,
    /// How often the dummy derivatives were picked anew.
    switches: usize,
    /// The number of dummy derivatives (slots), 0 for forms without them.
    slot_count: usize,
    /// Whether there are more candidates than slots (a pick to make and to revise).
    choice: bool,
    /// The history's slot of w_n: the history is a ring of five states, the newest at `head`
    /// and older ones after it, so a step moves `head` back instead of shifting the states.
    head: usize,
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
    /// Per unknown, `Δt^(k − 1)` for its index k.
    weights: &'b mut [f64],
    /// Per unknown, the power of two nearest `1/weight`: the column scale of the Newton
    /// matrix.
    col_scale: &'b mut [f64],
    /// Per row of the Newton matrix (all stages), its equilibrating power of two.
    row_scale: &'b mut [f64],
    /// ẇ of the last accepted step (the picked unknowns' from their slots).
    last_wdot: &'b mut [f64],
}

#[inline]
fn split<'b>(real: &'b mut [f64], n: usize, kn: usize) -> Work<'b> {
    let (w, r) = real.split_at_mut(n);
    let (history, r) = r.split_at_mut(HISTORY * n);
    let (stage, r) = r.split_at_mut(3 * n);
    let (kdot, r) = r.split_at_mut(3 * n);
    let (dx, r) = r.split_at_mut(3 * n);
    let (g, r) = r.split_at_mut(3 * n);
    let (dw, r) = r.split_at_mut(3 * n * n);
    let (dwdot, r) = r.split_at_mut(3 * n * n);
    let (jac, r) = r.split_at_mut(9 * n * n);
    let (known, r) = r.split_at_mut(3 * kn);
    let (weights, r) = r.split_at_mut(n);
    let (col_scale, r) = r.split_at_mut(n);
    let (row_scale, r) = r.split_at_mut(3 * n);
    let last_wdot = &mut r[..n];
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
        weights,
        col_scale,
        row_scale,
        last_wdot,
    }
}

/// Views of the integer buffer: the LU's row swaps (3n), the dummy derivatives' pick (slot →
/// unknown) and its inverse (unknown → slot or [`NONE`]), the picking's column order, the
/// slot unknowns (copied from the DAE, so a step can borrow it mutably).
struct Picks<'b> {
    lu: &'b mut [usize],
    pick: &'b mut [usize],
    slot_of: &'b mut [usize],
    cols: &'b mut [usize],
    slots: &'b mut [usize],
}

#[inline]
fn split_picks(pivots: &mut [usize], n: usize) -> Picks<'_> {
    let (lu, r) = pivots.split_at_mut(3 * n);
    let (pick, r) = r.split_at_mut(n);
    let (slot_of, r) = r.split_at_mut(n);
    let (cols, r) = r.split_at_mut(n);
    Picks {
        lu,
        pick,
        slot_of,
        cols,
        slots: &mut r[..n],
    }
}

/// The dummy derivatives picked for a step: slot j (unknown `slots[j]`) holds the derivative
/// of unknown `pick[j]`, and `slot_of[c]` is c's slot ([`NONE`]: c's derivative is the
/// discretization's). Empty for forms without dummy derivatives.
#[derive(Clone, Copy)]
struct Picked<'s> {
    slots: &'s [usize],
    pick: &'s [usize],
    slot_of: &'s [usize],
}

impl<'s> Picked<'s> {
    const NONE: Picked<'static> = Picked {
        slots: &[],
        pick: &[],
        slot_of: &[],
    };

    /// The pick of `count` slots (0: none) from the integer buffer's views.
    fn new(count: usize, slots: &'s [usize], pick: &'s [usize], slot_of: &'s [usize]) -> Self {
        if count == 0 {
            return Picked::NONE;
        }
        Picked {
            slots: &slots[..count],
            pick: &pick[..count],
            slot_of,
        }
    }

    /// The picked unknowns' derivatives from their slots: `ẇ[pick_j] = w[slot_j]`.
    fn apply(&self, w: &[f64], wdot: &mut [f64]) {
        for (s, p) in self.slots.iter().zip(self.pick) {
            wdot[*p] = w[*s];
        }
    }

    /// Whether unknown c's derivative is the discretization's (c not picked).
    fn discretized(&self, c: usize) -> bool {
        self.slot_of.get(c).is_none_or(|s| *s == NONE)
    }

    /// Which slot j unknown c is (c = `slots[j]`), if it is one.
    fn slot_index(&self, c: usize) -> Option<usize> {
        self.slots.iter().position(|s| *s == c)
    }

    /// `(slot, picked unknown)` pairs.
    fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.slots.iter().copied().zip(self.pick.iter().copied())
    }
}

/// The dummy derivatives' indices are unknowns and rows of an n-dimensional DAE, with one
/// slot per hidden constraint and at least as many candidates.
fn dummy_derivatives_fit(d: &DummyDerivatives<'_>, n: usize) -> bool {
    let inside = |v: &[u16]| v.iter().all(|i| (*i as usize) < n);
    inside(d.candidates)
        && inside(d.hidden)
        && inside(d.slots)
        && d.slots.len() == d.hidden.len()
        && d.hidden.len() <= d.candidates.len()
}

/// `Δt^(k_j − 1)` per unknown j of index k_j into `weights` (all ones without indices), and
/// the column scales of the Newton matrix, powers of two near `1/weight`.
pub(crate) fn index_weights(indices: &[u8], dt: f64, weights: &mut [f64], col_scale: &mut [f64]) {
    for (j, (w, c)) in weights.iter_mut().zip(col_scale.iter_mut()).enumerate() {
        let k = indices.get(j).copied().unwrap_or(1);
        *w = 1.0;
        for _ in 1..k {
            *w *= dt;
        }
        *c = reciprocal_power_of_two(*w);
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
        let (slot_count, choice) = match dae.dummy_derivatives() {
            Some(d) if !dummy_derivatives_fit(&d, n) => {
                return Err(SolveError::BadArgument(
                    "the dummy derivatives do not fit the DAE",
                ));
            }
            Some(d) => (d.slots.len(), d.slots.len() < d.candidates.len()),
            None => (0, false),
        };
        let real = buffers.real;
        real[..n].copy_from_slice(w0);
        real[n..2 * n].copy_from_slice(w0);
        split(real, n, kn).last_wdot.fill(0.0);
        let picks = split_picks(buffers.pivots, n);
        picks.pick.fill(NONE);
        picks.slot_of.fill(NONE);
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
            weights_dt: f64::NAN,
            last_sparse: false,
            picked: false,
            switches: 0,
            slot_count,
            choice,
            head: 0,
        })
    }

    /// The dummy derivatives picked for the next step: per slot of
    /// [`crate::DummyDerivatives::slots`], the unknown whose derivative it holds (empty for
    /// forms without dummy derivatives, and before the first step).
    pub fn dummy_pick(&self) -> &[usize] {
        if self.picked {
            &self.pivots[3 * self.n..3 * self.n + self.slot_count]
        } else {
            &[]
        }
    }

    /// Pick the dummy derivatives at the current state: at the first step the DAE's initial
    /// pick unless it is poor there (see [`pick_best`]), later the best one only when the
    /// current pick's quality has fallen below [`SWITCH_RATIO`] of it. A slot that changes hands starts from its new unknown's
    /// derivative in the last step (and holds it in its history, so the next step's
    /// extrapolation starts there too). Returns whether the pick changed.
    fn repick<K: FnMut(f64, &mut [f64])>(&mut self, known: &mut K) -> bool {
        let (n, kn, t) = (self.n, self.kn, self.t);
        let initial = !self.picked;
        if self.slot_count == 0 || !(initial || self.choice) {
            return false;
        }
        if initial {
            let wk = split(self.real, n, kn);
            let kvec = &mut wk.known[..kn];
            known(t, kvec);
            let (dw, dwdot) = (
                &mut wk.dw[n * n..2 * n * n],
                &mut wk.dwdot[n * n..2 * n * n],
            );
            let work = &mut wk.jac[n * n..2 * n * n];
            let mut pk = split_picks(self.pivots, n);
            pick_best(
                &mut self.dae,
                t,
                wk.w,
                wk.last_wdot,
                kvec,
                dw,
                dwdot,
                work,
                &mut pk,
            );
            return true;
        }
        {
            let wk = split(self.real, n, kn);
            let kvec = &mut wk.known[..kn];
            known(t, kvec);
            let (dw, dwdot) = (
                &mut wk.dw[n * n..2 * n * n],
                &mut wk.dwdot[n * n..2 * n * n],
            );
            self.dae.jacobians(t, wk.w, wk.last_wdot, kvec, dw, dwdot);
        }
        let Some(d) = self.dae.dummy_derivatives() else {
            return false;
        };
        let nh = self.slot_count;
        let wk = split(self.real, n, kn);
        let mut pk = split_picks(self.pivots, n);
        let dw = &wk.dw[n * n..2 * n * n];
        let work = &mut wk.jac[n * n..2 * n * n];
        // The best pick into slot_of (rebuilt below), the current one kept in cols.
        let best = &mut pk.slot_of[..nh];
        let q_best = dummies::best_pick(dw, n, &d, work, pk.cols, best);
        let changed = if q_best > 0.0 {
            let q_now = dummies::pick_quality(dw, n, &d, &pk.pick[..nh], work, pk.cols);
            pk.cols[..nh].copy_from_slice(&pk.pick[..nh]);
            q_now < SWITCH_RATIO * q_best && dummies::reassign(&mut pk.pick[..nh], best)
        } else {
            false
        };
        index_slots(&d, &mut pk);
        if changed {
            for j in 0..nh {
                if pk.pick[j] != pk.cols[j] {
                    let (slot, value) = (pk.slots[j], wk.last_wdot[pk.pick[j]]);
                    wk.w[slot] = value;
                    for h in 0..HISTORY {
                        wk.history[h * n + slot] = value;
                    }
                }
            }
        }
        changed
    }

    /// How often the dummy derivatives were picked anew during the run.
    pub fn dummy_switches(&self) -> usize {
        self.switches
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
        // The picked dummy derivatives: no ∂F/∂ẇ term in their unknowns' columns, theirs in
        // their slots'.
        let pick = &self.pivots[3 * n..3 * n + self.slot_count];
        let slots = &self.pivots[6 * n..6 * n + self.slot_count];
        for (p, slot) in pick.iter().zip(slots) {
            for r in 0..n {
                out[r * n + p] -= scale * self.real[dwdot_at + r * n + p];
                out[r * n + slot] += self.real[dwdot_at + r * n + p];
            }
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
        if dt != self.weights_dt {
            let wk = split(self.real, self.n, self.kn);
            index_weights(self.dae.unknown_indices(), dt, wk.weights, wk.col_scale);
            self.weights_dt = dt;
        }
        if !self.picked {
            self.repick(&mut known);
            self.picked = true;
        }
        let mut stages = None;
        let mut stats = match self.method {
            Method::ImplicitEuler | Method::LinearImplicitEuler => {
                let st = self.multistep(dt, 1, &mut known)?;
                self.last_scale = Some(BDF[0][0] / dt);
                st
            }
            Method::Bdf(k) => {
                let k = k as usize;
                if step < k {
                    stages = Some(3);
                    self.radau_step(dt, 3, &mut known)?
                } else {
                    let st = self.multistep(dt, k, &mut known)?;
                    self.last_scale = Some(BDF[k - 1][0] / dt);
                    st
                }
            }
            Method::RadauIIA(s) => {
                stages = Some(s as usize);
                self.radau_step(dt, s as usize, &mut known)?
            }
        };
        // Accept: the new state into the history's oldest slot, which becomes the newest,
        // and move time; keep the step's ẇ (the last stage's for Radau IIA, the picked
        // unknowns' from their slots).
        let n = self.n;
        let wk = split(self.real, n, self.kn);
        self.head = (self.head + HISTORY - 1) % HISTORY;
        let newest = self.head * n;
        wk.history[newest..newest + n].copy_from_slice(&wk.stage[..n]);
        wk.w.copy_from_slice(&wk.stage[..n]);
        let last = stages.map_or(0, |s| (s - 1) * n);
        wk.last_wdot.copy_from_slice(&wk.kdot[last..last + n]);
        {
            let pk = split_picks(self.pivots, n);
            Picked::new(self.slot_count, pk.slots, pk.pick, pk.slot_of).apply(wk.w, wk.last_wdot);
        }
        self.t += dt;
        self.steps = step;
        if self.repick(&mut known) {
            self.switches += 1;
            self.factored = None;
            stats.dummy_switch = true;
        }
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
        // The first iterate: the polynomial through the last p + 1 states at t_{n+1}, of
        // degree p = min(k, steps, 4) (so nonlinear steps start within O(Δt^(p+1))). Linear
        // implicit Euler is one update from w_n by definition, and an affine system's update
        // does not depend on where it starts.
        let degree = if constant || self.method == Method::LinearImplicitEuler {
            0
        } else {
            order.min(self.steps).min(4)
        };
        let extrapolation = &EXTRAPOLATION[degree];
        // Where w_{n−j} starts in the history ring.
        let back: [usize; HISTORY] = core::array::from_fn(|j| (self.head + j) % HISTORY * n);
        // Both sums start from their first term (not from 0.0, which would turn a −0 into
        // +0): implicit Euler's β is then −w_n and its first iterate w_n, to the bit, which
        // `FixedEuler` uses without the sums.
        let inv_dt = 1.0 / dt;
        for i in 0..n {
            let mut b = alpha[1] * wk.history[back[0] + i];
            for j in 2..=order {
                b += alpha[j] * wk.history[back[j - 1] + i];
            }
            beta[i] = b;
            let mut guess = extrapolation[0] * wk.history[back[0] + i];
            for j in 1..=degree {
                guess += extrapolation[j] * wk.history[back[j] + i];
            }
            trial[i] = guess;
            wdot[i] = (alpha[0] * trial[i] + b) * inv_dt;
        }
        let pk = split_picks(self.pivots, n);
        let picked = Picked::new(self.slot_count, pk.slots, pk.pick, pk.slot_of);
        picked.apply(trial, wdot);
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
            inv_dt,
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
            pivots: pk.lu,
            factored: &mut self.factored,
            last_sparse: &mut self.last_sparse,
            weights: wk.weights,
            col_scale: wk.col_scale,
            row_scale: &mut wk.row_scale[..n],
            picked,
        };
        let limits = Limits {
            max_iterations: self.options.max_iterations,
            tolerance: self.options.tolerance,
            single: self.method == Method::LinearImplicitEuler,
            damped: false,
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
        // The stage system overwrites the stored one-stage factors.
        self.factored = None;
        let wk = split(self.real, n, kn);
        for i in 0..s {
            known(self.t + c[i] * dt, &mut wk.known[i * kn..(i + 1) * kn]);
        }
        // Start from K = 0 (the state held), stage values W_i = w.
        for v in wk.kdot[..s * n].iter_mut() {
            *v = 0.0;
        }
        let constant = self.dae.jacobian_is_constant();
        let pk = split_picks(self.pivots, n);
        let picked = Picked::new(self.slot_count, pk.slots, pk.pick, pk.slot_of);
        let mut system = Stages {
            dae: &mut self.dae,
            constant,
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
            pivots: pk.lu,
            weights: wk.weights,
            col_scale: wk.col_scale,
            row_scale: wk.row_scale,
            picked,
        };
        system.stage_values();
        system.residuals();
        let limits = Limits {
            max_iterations: self.options.max_iterations,
            tolerance: self.options.tolerance,
            single: false,
            damped: false,
        };
        let stats = newton::solve(&mut system, limits, step, t_end)?;
        // Stiffly accurate: the new state is the last stage value.
        wk.stage.copy_within((s - 1) * n..s * n, 0);
        Ok(stats)
    }
}

/// Solve `J x = b` in place from the LU factors of the scaled matrix `R J C` (row scales R,
/// column scales C): `x = C (R J C)⁻¹ R b`.
fn scaled_solve(lu: &[f64], pivots: &[usize], row_scale: &[f64], col_scale: &[f64], b: &mut [f64]) {
    let n = b.len();
    for (x, r) in b.iter_mut().zip(row_scale) {
        *x *= r;
    }
    lu_solve(lu, n, pivots, b);
    // b holds one block per stage, each scaled by the same column scales.
    for block in b.chunks_mut(col_scale.len().max(1)) {
        for (x, c) in block.iter_mut().zip(col_scale) {
            *x *= c;
        }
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
    /// 1/Δt: ẇ = (α₀ w + β) · (1/Δt), a multiply per unknown and update instead of a
    /// division.
    inv_dt: f64,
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
    /// The weights of the Newton norm.
    weights: &'s [f64],
    /// The column and row scales of the dense Newton matrix.
    col_scale: &'s [f64],
    row_scale: &'s mut [f64],
    /// The dummy derivatives picked (their unknowns' ẇ read from the slots).
    picked: Picked<'s>,
}

impl<D: Dae> OneStage<'_, D> {
    /// Entry (r, c) of the Newton matrix `∂F/∂w + (α₀/Δt) ∂F/∂ẇ` with the picked dummy
    /// derivatives: a picked unknown's column has no ∂F/∂ẇ term, and its slot's column
    /// gains it (ẇ_picked = w_slot).
    fn entry(&self, r: usize, c: usize) -> f64 {
        let n = self.trial.len();
        let i = r * n + c;
        let mut v = self.dw[i];
        if self.picked.discretized(c) {
            v += self.scale * self.dwdot[i];
        }
        if let Some(j) = self.picked.slot_index(c) {
            v += self.dwdot[r * n + self.picked.pick[j]];
        }
        v
    }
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
        if self.picked.slots.is_empty()
            && self.dae.sparse_plan().is_some()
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
            if self.picked.slots.is_empty() {
                let rows = self.jac[..n * n]
                    .chunks_exact_mut(n)
                    .zip(self.dw[..n * n].chunks_exact(n))
                    .zip(self.dwdot[..n * n].chunks_exact(n));
                for ((jac, dw), dwdot) in rows {
                    for (((j, a), b), c) in
                        jac.iter_mut().zip(dw).zip(dwdot).zip(self.col_scale.iter())
                    {
                        *j = (a + scale * b) * c;
                    }
                }
            } else {
                for r in 0..n {
                    for c in 0..n {
                        self.jac[r * n + c] = self.entry(r, c) * self.col_scale[c];
                    }
                }
            }
            equilibrate_rows(self.jac, n, self.row_scale);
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

    fn update(&mut self) -> f64 {
        let n = self.trial.len();
        for i in 0..n {
            self.dx[i] = -self.f[i];
        }
        match (self.sparse, self.dae.sparse_plan()) {
            (true, Some(plan)) => {
                sparse_lu_solve(&plan, &self.lu_vals[..plan.nnz()], self.dx, self.work)
            }
            _ => scaled_solve(
                self.jac,
                self.pivots,
                self.row_scale,
                self.col_scale,
                self.dx,
            ),
        }
        let mut norm = NanMax::new();
        for i in 0..n {
            self.trial[i] += self.dx[i];
            self.wdot[i] = (self.alpha0 * self.trial[i] + self.beta[i]) * self.inv_dt;
            norm.push(weighted(self.dx[i], self.trial[i], self.weights[i]));
        }
        self.picked.apply(self.trial, self.wdot);
        self.dae
            .residual(self.t, self.trial, self.wdot, self.known, self.f);
        norm.get()
    }

    fn residual_norm(&self) -> f64 {
        max_abs(self.f)
    }

    fn backward_ok(&mut self, tol: f64) -> bool {
        if !self.picked.slots.is_empty() {
            let n = self.trial.len();
            return (0..n).all(|r| {
                let row: f64 = (0..n)
                    .map(|c| self.entry(r, c).abs() * (1.0 + self.trial[c].abs()))
                    .sum();
                self.f[r].abs() <= tol * (1.0 + row)
            });
        }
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
    /// The Jacobians do not depend on the iterate.
    constant: bool,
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
    /// The weights of the Newton norm, per unknown.
    weights: &'s [f64],
    /// The column scales per unknown (the same in every stage block), the row scales of the
    /// stage system.
    col_scale: &'s [f64],
    row_scale: &'s mut [f64],
    /// The dummy derivatives picked.
    picked: Picked<'s>,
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
            let stage = &self.stage[i * n..(i + 1) * n];
            // ẇ as F reads it: K_i, the picked unknowns' from their slots' stage values (in
            // dx[..n], free outside `update`).
            let wdot = if self.picked.slots.is_empty() {
                &self.kdot[i * n..(i + 1) * n]
            } else {
                let wdot = &mut self.dx[..n];
                wdot.copy_from_slice(&self.kdot[i * n..(i + 1) * n]);
                self.picked.apply(stage, wdot);
                &self.dx[..n]
            };
            self.dae.residual(
                self.t + self.c[i] * self.dt,
                stage,
                wdot,
                &self.known[i * kn..(i + 1) * kn],
                &mut self.g[i * n..(i + 1) * n],
            );
        }
    }

    /// Entry (r, q) of block (i, j) of the stage system, `h a_ij ∂F/∂w(i) + δ_ij ∂F/∂ẇ(i)`,
    /// with the picked dummy derivatives (a picked unknown's ẇ is its slot's stage value,
    /// whose dependence on K_j is h a_ij).
    fn entry(&self, i: usize, j: usize, r: usize, q: usize) -> f64 {
        let n = self.n;
        let (dwi, dwdi) = (
            &self.dw[i * n * n..(i + 1) * n * n],
            &self.dwdot[i * n * n..(i + 1) * n * n],
        );
        let h = self.dt * self.a[i][j];
        let mut v = h * dwi[r * n + q];
        if i == j && self.picked.discretized(q) {
            v += dwdi[r * n + q];
        }
        if let Some(k) = self.picked.slot_index(q) {
            v += h * dwdi[r * n + self.picked.pick[k]];
        }
        v
    }
}

impl<D: Dae> System for Stages<'_, D> {
    fn factor(&mut self, first: bool) -> Result<(), Singular> {
        // Constant Jacobians: the first iteration's factors serve the refinement too.
        if self.constant && !first {
            return Ok(());
        }
        let (s, n, kn, dt) = (self.s, self.n, self.kn, self.dt);
        let m = s * n;
        for i in 0..s {
            let t = self.t + self.c[i] * dt;
            if self.picked.slots.is_empty() {
                self.dae.jacobians(
                    t,
                    &self.stage[i * n..(i + 1) * n],
                    &self.kdot[i * n..(i + 1) * n],
                    &self.known[i * kn..(i + 1) * kn],
                    &mut self.dw[i * n * n..(i + 1) * n * n],
                    &mut self.dwdot[i * n * n..(i + 1) * n * n],
                );
            } else {
                let wdot = &mut self.dx[..n];
                wdot.copy_from_slice(&self.kdot[i * n..(i + 1) * n]);
                self.picked.apply(&self.stage[i * n..(i + 1) * n], wdot);
                self.dae.jacobians(
                    t,
                    &self.stage[i * n..(i + 1) * n],
                    wdot,
                    &self.known[i * kn..(i + 1) * kn],
                    &mut self.dw[i * n * n..(i + 1) * n * n],
                    &mut self.dwdot[i * n * n..(i + 1) * n * n],
                );
            }
            for j in 0..s {
                for r in 0..n {
                    for q in 0..n {
                        let v = self.entry(i, j, r, q);
                        self.jac[(i * n + r) * m + j * n + q] = v * self.col_scale[q];
                    }
                }
            }
        }
        equilibrate_rows(&mut self.jac[..m * m], m, &mut self.row_scale[..m]);
        lu_factor(&mut self.jac[..m * m], m, self.pivots)
    }

    fn update(&mut self) -> f64 {
        let (s, n) = (self.s, self.n);
        let m = s * n;
        for i in 0..m {
            self.dx[i] = -self.g[i];
        }
        scaled_solve(
            &self.jac[..m * m],
            self.pivots,
            &self.row_scale[..m],
            self.col_scale,
            &mut self.dx[..m],
        );
        for i in 0..m {
            self.kdot[i] += self.dx[i];
        }
        self.stage_values();
        // The update of the stage values, h Σ a_ij ΔK_j, weighted like a state update.
        let mut norm = NanMax::new();
        for i in 0..s {
            for q in 0..n {
                let mut d = 0.0;
                for j in 0..s {
                    d += self.dt * self.a[i][j] * self.dx[j * n + q];
                }
                norm.push(weighted(d, self.stage[i * n + q], self.weights[q]));
            }
        }
        self.residuals();
        norm.get()
    }

    fn residual_norm(&self) -> f64 {
        max_abs(&self.g[..self.s * self.n])
    }

    /// Per stage, with that stage's rows of the stage system (the LU overwrote `jac`, so
    /// they are formed again from `dw`, `dwdot`).
    fn backward_ok(&mut self, tol: f64) -> bool {
        let (s, n) = (self.s, self.n);
        (0..s).all(|i| {
            (0..n).all(|r| {
                let mut row = 0.0;
                for j in 0..s {
                    for q in 0..n {
                        let v = self.entry(i, j, r, q);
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
    /// ẇ: zero (at rest), the picked unknowns' from their slots.
    wdot: &'s mut [f64],
    /// The homotopy's shift: the system is `F(t0, w, ẇ, k0) − shift = 0`.
    shift: &'s [f64],
    /// The dummy derivatives picked.
    picked: Picked<'s>,
    /// The Jacobians do not depend on the iterate.
    constant: bool,
    f: &'s mut [f64],
    dx: &'s mut [f64],
    dw: &'s mut [f64],
    dwdot: &'s mut [f64],
    lu: &'s mut [f64],
    pivots: &'s mut [usize],
}

impl<D: Dae> System for Equilibrium<'_, D> {
    fn factor(&mut self, first: bool) -> Result<(), Singular> {
        if self.constant && !first {
            return Ok(());
        }
        let n = self.w.len();
        self.dae
            .jacobians(self.t0, self.w, self.wdot, self.known, self.dw, self.dwdot);
        self.lu.copy_from_slice(self.dw);
        for (slot, p) in self.picked.pairs() {
            for r in 0..n {
                self.lu[r * n + slot] += self.dwdot[r * n + p];
            }
        }
        lu_factor(self.lu, n, self.pivots)
    }

    fn update(&mut self) -> f64 {
        let n = self.w.len();
        for i in 0..n {
            self.dx[i] = -self.f[i];
        }
        lu_solve(self.lu, n, self.pivots, self.dx);
        let mut norm = NanMax::new();
        for i in 0..n {
            self.w[i] += self.dx[i];
            norm.push(weighted(self.dx[i], self.w[i], 1.0));
        }
        self.residual();
        norm.get()
    }

    fn residual_norm(&self) -> f64 {
        max_abs(self.f)
    }

    fn backward_ok(&mut self, tol: f64) -> bool {
        if self.picked.slots.is_empty() {
            return newton::backward_ok_dense(self.f, self.dw, None, self.w, tol);
        }
        let n = self.w.len();
        (0..n).all(|r| {
            let row: f64 = (0..n)
                .map(|c| {
                    let mut v = self.dw[r * n + c];
                    if let Some(j) = self.picked.slot_index(c) {
                        v += self.dwdot[r * n + self.picked.pick[j]];
                    }
                    v.abs() * (1.0 + self.w[c].abs())
                })
                .sum();
            self.f[r].abs() <= tol * (1.0 + row)
        })
    }

    fn backtrack(&mut self) -> f64 {
        let mut norm = NanMax::new();
        for i in 0..self.w.len() {
            self.dx[i] *= 0.5;
            self.w[i] -= self.dx[i];
            norm.push(weighted(self.dx[i], self.w[i], 1.0));
        }
        self.residual();
        norm.get()
    }
}

impl<D: Dae> Equilibrium<'_, D> {
    /// `f ← F(t0, w, ẇ, k0) − shift`, ẇ zero but for the picked unknowns'.
    fn residual(&mut self) {
        self.wdot.fill(0.0);
        self.picked.apply(self.w, self.wdot);
        self.dae
            .residual(self.t0, self.w, self.wdot, self.known, self.f);
        for (f, s) in self.f.iter_mut().zip(self.shift) {
            *f -= s;
        }
    }
}

/// Consistent initial values (seed Sect. 3.3): the static equilibrium `F(t0, w, 0, k0) = 0`
/// from `w` (the initial guess, overwritten with the solution), with the integrator's
/// iteration and acceptance test. Uses the same buffers as the integrator. Returns the Newton
/// iterations made.
///
/// A nonlinear equilibrium usually has several solutions (a crane's rope of length +l or −l),
/// and Newton's method from a far guess may jump to any of them. So it follows the Newton
/// homotopy `F(w) = (1 − s) F(w_guess)` from s = 0 (the guess) to s = 1 in
/// [`HOMOTOPY_STAGES`] stages, each a damped Newton solve from the last: the solution found
/// is the one connected to the guess. Where that path fails (it can fold back at a singular
/// configuration), Newton's method goes from the guess straight to F = 0, undamped (a damped
/// step can stall where the Newton direction is poor). An affine system is solved in one
/// update.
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
    if let Some(d) = dae.dummy_derivatives()
        && !dummy_derivatives_fit(&d, n)
    {
        return Err(SolveError::BadArgument(
            "the dummy derivatives do not fit the DAE",
        ));
    }
    let nn = n * n;
    let (zero, rest) = buffers.real.split_at_mut(n);
    let (f, rest) = rest.split_at_mut(n);
    let (dx, rest) = rest.split_at_mut(n);
    let (f_guess, rest) = rest.split_at_mut(n);
    let (shift, rest) = rest.split_at_mut(n);
    let (guess, rest) = rest.split_at_mut(n);
    let (dw, rest) = rest.split_at_mut(nn);
    let (dwdot, rest) = rest.split_at_mut(nn);
    let lu = &mut rest[..nn];
    zero.iter_mut().for_each(|x| *x = 0.0);
    // F at the guess, with the picked unknowns' ẇ from their slots (picked there).
    let mut picks = split_picks(buffers.pivots, n);
    let count = pick_best(dae, t0, w, zero, k0, dw, dwdot, lu, &mut picks);
    Picked::new(count, picks.slots, picks.pick, picks.slot_of).apply(w, zero);
    dae.residual(t0, w, zero, k0, f_guess);
    guess.copy_from_slice(w);
    let affine = dae.jacobian_is_constant();
    let mut iterations = 0;
    // The homotopy's stages, then (if they fail) the direct solve as one stage.
    let plans: [usize; 2] = [if affine { 1 } else { HOMOTOPY_STAGES }, 1];
    let mut outcome = Ok(0);
    for (attempt, &stages) in plans.iter().enumerate() {
        if attempt == 1 {
            if outcome.is_ok() || affine {
                break;
            }
            w.copy_from_slice(guess);
        }
        outcome = homotopy(
            dae,
            t0,
            k0,
            w,
            stages,
            attempt == 0,
            zero,
            f_guess,
            shift,
            f,
            dx,
            dw,
            dwdot,
            lu,
            &mut picks,
            options,
        );
        if let Ok(its) = outcome {
            iterations += its;
        }
    }
    outcome.map(|_| iterations)
}

/// The first pick of dummy derivatives at (t, w) into `picks`, the slots copied and
/// `slot_of` rebuilt: the DAE's initial pick, unless its quality there is below
/// [`SWITCH_RATIO`] of the best pick's (see `dummies`), then the best. Returns the number of
/// slots (0 for a form without dummy derivatives). `work` holds the picking's matrix
/// (≥ n_h · n_c reals).
#[allow(clippy::too_many_arguments)]
fn pick_best<D: Dae>(
    dae: &mut D,
    t: f64,
    w: &[f64],
    wdot: &[f64],
    k: &[f64],
    dw: &mut [f64],
    dwdot: &mut [f64],
    work: &mut [f64],
    picks: &mut Picks<'_>,
) -> usize {
    let n = w.len();
    if dae.dummy_derivatives().is_none_or(|d| d.slots.is_empty()) {
        return 0;
    }
    dae.jacobians(t, w, wdot, k, dw, dwdot);
    let Some(d) = dae.dummy_derivatives() else {
        return 0;
    };
    let nh = d.slots.len();
    // The best pick into slot_of (rebuilt below); the initial one where it is good enough.
    let best = &mut picks.slot_of[..nh];
    let q_best = dummies::best_pick(dw, n, &d, work, picks.cols, best);
    let initial_fits = d.initial.len() == nh && d.initial.iter().all(|c| d.candidates.contains(c));
    for j in 0..nh {
        picks.pick[j] = if initial_fits {
            d.initial[j] as usize
        } else {
            best[j]
        };
    }
    if initial_fits {
        let q = dummies::pick_quality(dw, n, &d, &picks.pick[..nh], work, picks.cols);
        if q < SWITCH_RATIO * q_best {
            picks.pick[..nh].copy_from_slice(&picks.slot_of[..nh]);
        }
    }
    index_slots(&d, picks);
    nh
}

/// After a pick into `picks.pick`: the DAE's slot unknowns copied into `picks.slots` and
/// `picks.slot_of` (unknown → slot, [`NONE`] for the others) rebuilt from the pick.
fn index_slots(d: &DummyDerivatives<'_>, picks: &mut Picks<'_>) {
    for (j, s) in d.slots.iter().enumerate() {
        picks.slots[j] = *s as usize;
    }
    picks.slot_of.fill(NONE);
    for (j, &p) in picks.pick[..d.slots.len()].iter().enumerate() {
        picks.slot_of[p] = j;
    }
}

/// The Newton homotopy of [`consistent_initial_values`] in `stages` stages (1: Newton's
/// method on F itself), `damped` or not; returns the iterations made.
#[allow(clippy::too_many_arguments)]
fn homotopy<D: Dae>(
    dae: &mut D,
    t0: f64,
    k0: &[f64],
    w: &mut [f64],
    stages: usize,
    damped: bool,
    zero: &mut [f64],
    f_guess: &[f64],
    shift: &mut [f64],
    f: &mut [f64],
    dx: &mut [f64],
    dw: &mut [f64],
    dwdot: &mut [f64],
    lu: &mut [f64],
    picks: &mut Picks<'_>,
    options: NewtonOptions,
) -> Result<usize, SolveError> {
    let dae_constant = dae.jacobian_is_constant();
    let mut iterations = 0;
    // Each stage picks the dummy derivatives where it starts. At rest every slot is zero
    // whatever the pick, so the solution does not depend on it; only the Newton matrix's
    // regularity on the way does.
    for stage in 1..=stages {
        let rest_of_guess = 1.0 - stage as f64 / stages as f64;
        for (s, f0) in shift.iter_mut().zip(f_guess.iter()) {
            *s = rest_of_guess * f0;
        }
        let count = pick_best(dae, t0, w, zero, k0, dw, dwdot, lu, picks);
        let picked = Picked::new(count, picks.slots, picks.pick, picks.slot_of);
        let mut system = Equilibrium {
            dae: &mut *dae,
            t0,
            known: k0,
            w: &mut *w,
            wdot: &mut *zero,
            shift,
            picked,
            constant: dae_constant,
            f: &mut *f,
            dx: &mut *dx,
            dw: &mut *dw,
            dwdot: &mut *dwdot,
            lu: &mut *lu,
            pivots: &mut *picks.lu,
        };
        system.residual();
        let limits = Limits {
            max_iterations: options.max_iterations.max(50),
            // The stages on the way need only stay near the path.
            tolerance: if stage == stages {
                options.tolerance
            } else {
                options.tolerance.max(1e-6)
            },
            single: false,
            damped,
        };
        iterations += newton::solve(&mut system, limits, 0, t0)?.iterations;
    }
    Ok(iterations)
}

/// The stages of the homotopy of [`consistent_initial_values`].
pub const HOMOTOPY_STAGES: usize = 8;
