//! Stable inversion: the bounded, non-causal inverse of an output whose zero dynamics are
//! unstable (Devasia, Chen & Paden; for servo-constraints a boundary value problem, Seifried
//! and co-workers).
//!
//! Integrating such an inverse model forward lets the internal dynamics' unstable part grow
//! without bound. The bounded inverse instead starts before the motion (pre-actuation) and
//! settles after it (post-actuation): on a window [t_s, t_e] around the motion, the internal
//! state's deviation from the static equilibrium has no stable part at t_s (what remains
//! there came from the unstable modes, which vanish backward in time) and no unstable part at
//! t_e (the stable modes vanish forward). That is a boundary value problem for the
//! servo-constraint DAE, solved here on the index-1 extended form, discretized by implicit
//! Euler on the window's grid, all steps at once by Newton's method:
//!
//! - at t_s: the algebraic rows (hidden constraints and the rows fixing u and λ) and the
//!   stable-part condition, with the dummy slots at zero (they are read at no earlier time);
//! - at each step k: the implicit-Euler residual F(t_k, w_k, (w_k − w_{k−1})/Δt, k_k) = 0,
//!   with the compiler's pick of dummy derivatives;
//! - at t_e: the unstable-part condition.
//!
//! The Newton matrix is block bidiagonal (one block row per step), solved by banded LU
//! ([`BandMatrix`]) at a cost linear in the number of steps.
//!
//! The stable and unstable parts come from the zero dynamics linearized at each end's static
//! equilibrium: the extended form's differential unknowns x move on the hidden constraints
//! H(x) = 0, a manifold of the internal dynamics' dimension d parametrized near the
//! equilibrium by the unknowns not picked as dummies, ξ; there the linearized flow is
//! ξ̇ = Q ξ, and the spectral projectors of Q onto its stable and unstable invariant subspaces
//! are (I ∓ sign Q)/2, the matrix sign function by Newton's iteration (scaled). A zero on
//! or near the imaginary axis leaves no bounded inverse, and the iteration says so.

// Matrix code indexes rows and columns together.
#![allow(clippy::needless_range_loop)]

extern crate alloc;

use alloc::vec;
use alloc::vec::Vec;

use crate::band::BandMatrix;
use crate::dae::Dae;
use crate::integrator::{Buffers, NewtonOptions, SolveError, consistent_initial_values};
use crate::linalg::{lu_factor, lu_solve};
use crate::run::{Schedule, static_equilibrium};
use crate::start::at_rest;

/// The time grid of the window: `steps` steps of `dt` from `t_start`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// The window's start t0 − pre.
    pub t_start: f64,
    /// The step.
    pub dt: f64,
    /// The number of steps.
    pub steps: usize,
}

impl Window {
    /// The time of grid point `i`.
    pub fn time(&self, i: usize) -> f64 {
        self.t_start + i as f64 * self.dt
    }
}

/// Why a stable inversion failed.
#[derive(Debug, Clone, PartialEq)]
pub enum InversionError {
    /// The DAE is not an extended form (no dummy derivatives), or its structure does not fit.
    NotExtended(&'static str),
    /// The static equilibrium at an end of the window.
    Equilibrium {
        /// The end's time.
        t: f64,
        /// The initialization's error.
        error: SolveError,
    },
    /// The zero dynamics at an end have an eigenvalue on or near the imaginary axis: no
    /// bounded inverse separates into stable and unstable parts.
    ImaginaryAxis {
        /// The end's time.
        t: f64,
    },
    /// A linear system on the way is singular.
    Singular(&'static str),
    /// Newton's method over the window did not converge.
    NoConvergence {
        /// Iterations made.
        iterations: usize,
        /// The largest residual left.
        residual_norm: f64,
    },
    /// A residual or Jacobian is not finite.
    NonFinite,
    /// A window of no steps, or a step that is not positive and finite.
    BadWindow,
}

impl core::fmt::Display for InversionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            InversionError::NotExtended(why) => write!(f, "not an extended form: {why}"),
            InversionError::Equilibrium { t, error } => {
                write!(f, "no static equilibrium at t = {t}: {error}")
            }
            InversionError::ImaginaryAxis { t } => write!(
                f,
                "the zero dynamics at the equilibrium at t = {t} have an eigenvalue on the imaginary axis: no bounded inverse exists"
            ),
            InversionError::Singular(what) => write!(f, "{what} is singular"),
            InversionError::NoConvergence {
                iterations,
                residual_norm,
            } => write!(
                f,
                "Newton's method over the window did not converge in {iterations} iterations (largest residual {residual_norm:.3e})"
            ),
            InversionError::NonFinite => write!(f, "a residual or Jacobian is not finite"),
            InversionError::BadWindow => {
                write!(f, "the window needs at least one step of positive length")
            }
        }
    }
}

/// The bounded inverse on the window's grid.
#[derive(Debug, Clone)]
pub struct InverseTrajectory {
    /// The DAE's dimension n.
    pub dimension: usize,
    /// The states, one row of n per grid point (steps + 1 rows).
    pub states: Vec<f64>,
    /// Per grid point: max |F_i| of its rows (the step's residual; at t_s the algebraic rows').
    pub residual_norms: Vec<f64>,
    /// Newton iterations over the whole window.
    pub iterations: usize,
    /// The dimensions of the stable and unstable parts (at the start's equilibrium).
    pub stable: usize,
    /// See `stable`.
    pub unstable: usize,
}

impl InverseTrajectory {
    /// The state at grid point `i`.
    pub fn state(&self, i: usize) -> &[f64] {
        &self.states[i * self.dimension..(i + 1) * self.dimension]
    }
}

/// Newton iterations over the window before giving up.
const MAX_ITERATIONS: usize = 50;

/// The extended form's structure: which unknowns and rows play which part.
struct Structure {
    n: usize,
    hidden: Vec<usize>,
    /// Rows that read derivatives (kinematics, motion, first-order dynamics).
    differential_rows: Vec<usize>,
    /// Algebraic rows that are not hidden constraints (they fix μ).
    last_rows: Vec<usize>,
    candidates: Vec<usize>,
    slots: Vec<usize>,
    /// The candidate each slot stands for (the compiler's pick).
    picks: Vec<usize>,
    /// The candidates not picked: the coordinates ξ of the internal dynamics.
    free: Vec<usize>,
    /// Inputs and multipliers.
    mu: Vec<usize>,
}

impl Structure {
    fn of<D: Dae>(dae: &D) -> Result<Structure, InversionError> {
        let n = dae.dimension();
        let d = dae
            .dummy_derivatives()
            .ok_or(InversionError::NotExtended("it has no dummy derivatives"))?;
        let to = |v: &[u16]| v.iter().map(|&i| usize::from(i)).collect::<Vec<usize>>();
        let (hidden, candidates, slots, picks) =
            (to(d.hidden), to(d.candidates), to(d.slots), to(d.initial));
        if picks.len() != slots.len()
            || hidden.len() != slots.len()
            || !picks.iter().all(|p| candidates.contains(p))
            || hidden
                .iter()
                .chain(&candidates)
                .chain(&slots)
                .any(|&i| i >= n)
        {
            return Err(InversionError::NotExtended(
                "its dummy derivatives do not fit it",
            ));
        }
        let mut reads_derivative = vec![false; n];
        for &(r, _) in dae.sparsity().dwdot {
            if let Some(x) = reads_derivative.get_mut(usize::from(r)) {
                *x = true;
            }
        }
        let differential_rows: Vec<usize> = (0..n).filter(|&r| reads_derivative[r]).collect();
        let last_rows: Vec<usize> = (0..n)
            .filter(|&r| !reads_derivative[r] && !hidden.contains(&r))
            .collect();
        let free: Vec<usize> = candidates
            .iter()
            .copied()
            .filter(|c| !picks.contains(c))
            .collect();
        let mu: Vec<usize> = (0..n)
            .filter(|i| !candidates.contains(i) && !slots.contains(i))
            .collect();
        if differential_rows.len() != candidates.len() || last_rows.len() != mu.len() {
            return Err(InversionError::NotExtended(
                "its rows do not split into differential, hidden and last rows",
            ));
        }
        Ok(Structure {
            n,
            hidden,
            differential_rows,
            last_rows,
            candidates,
            slots,
            picks,
            free,
            mu,
        })
    }

    fn d(&self) -> usize {
        self.free.len()
    }
}

/// `sign · m[rows, cols]` of the row-major n × n matrix `m`, row-major.
fn submatrix(m: &[f64], n: usize, rows: &[usize], cols: &[usize], sign: f64) -> Vec<f64> {
    rows.iter()
        .flat_map(|&r| cols.iter().map(move |&c| sign * m[r * n + c]))
        .collect()
}

/// A dense row-major solve `A X = B` (A k×k, B k×m) in place into B.
fn solve_dense(
    a: &mut [f64],
    k: usize,
    b: &mut [f64],
    m: usize,
    what: &'static str,
) -> Result<(), InversionError> {
    if k == 0 {
        return Ok(());
    }
    let mut piv = vec![0; k];
    lu_factor(a, k, &mut piv).map_err(|_| InversionError::Singular(what))?;
    let mut col = vec![0.0; k];
    for j in 0..m {
        for i in 0..k {
            col[i] = b[i * m + j];
        }
        lu_solve(a, k, &piv, &mut col);
        for i in 0..k {
            b[i * m + j] = col[i];
        }
    }
    Ok(())
}

/// Q of ξ̇ = Q ξ, the zero dynamics linearized at the equilibrium `w` (reference at rest,
/// `k`), d × d row-major.
fn zero_dynamics<D: Dae>(
    dae: &mut D,
    s: &Structure,
    t: f64,
    w: &[f64],
    k: &[f64],
) -> Result<Vec<f64>, InversionError> {
    let n = s.n;
    let (mut dw, mut dwdot) = (vec![0.0; n * n], vec![0.0; n * n]);
    let zero = vec![0.0; n];
    dae.jacobians(t, w, &zero, k, &mut dw, &mut dwdot);
    if dw.iter().chain(&dwdot).any(|v| !v.is_finite()) {
        return Err(InversionError::NonFinite);
    }
    let (nc, nm, nh, d) = (s.candidates.len(), s.mu.len(), s.hidden.len(), s.d());
    // δμ = −L_μ⁻¹ L_x δx.
    let mut l_mu = submatrix(&dw, n, &s.last_rows, &s.mu, 1.0);
    let mut mu_x = submatrix(&dw, n, &s.last_rows, &s.candidates, -1.0);
    solve_dense(
        &mut l_mu,
        nm,
        &mut mu_x,
        nc,
        "the rows fixing the inputs and multipliers",
    )?;
    // δẋ = Ã δx, E Ã = −(J_x + J_μ (∂μ/∂x)).
    let mut e = submatrix(&dwdot, n, &s.differential_rows, &s.candidates, 1.0);
    let mut a = vec![0.0; nc * nc];
    for (i, &r) in s.differential_rows.iter().enumerate() {
        for (j, &c) in s.candidates.iter().enumerate() {
            let mut v = dw[r * n + c];
            for (q, &m) in s.mu.iter().enumerate() {
                v += dw[r * n + m] * mu_x[q * nc + j];
            }
            a[i * nc + j] = -v;
        }
    }
    solve_dense(&mut e, nc, &mut a, nc, "the derivative part of the motion")?;
    // The manifold H = 0: δx_pick = T δξ, T = −H_pick⁻¹ H_free.
    let pos = |c: usize| s.candidates.iter().position(|&x| x == c).unwrap_or(0);
    let mut h_pick = submatrix(&dw, n, &s.hidden, &s.picks, 1.0);
    let mut tmat = submatrix(&dw, n, &s.hidden, &s.free, -1.0);
    solve_dense(
        &mut h_pick,
        nh,
        &mut tmat,
        d,
        "the hidden constraints in the dummy derivatives",
    )?;
    // Q = (Ã N)[free], N = [I; T] in (free; pick) order.
    let mut q = vec![0.0; d * d];
    for (i, &fi) in s.free.iter().enumerate() {
        let row = pos(fi);
        for j in 0..d {
            let mut v = a[row * nc + pos(s.free[j])];
            for (p, &pc) in s.picks.iter().enumerate() {
                v += a[row * nc + pos(pc)] * tmat[p * d + j];
            }
            q[i * d + j] = v;
        }
    }
    Ok(q)
}

/// sign(Q) by the scaled Newton iteration Z ← (cZ + (cZ)⁻¹)/2, c = |det Z|^(−1/d); `None`
/// when it does not converge (an eigenvalue on or near the imaginary axis).
fn matrix_sign(q: &[f64], d: usize) -> Option<Vec<f64>> {
    let mut z = q.to_vec();
    let mut inv = vec![0.0; d * d];
    let mut lu = vec![0.0; d * d];
    let mut piv = vec![0; d];
    for _ in 0..100 {
        lu.copy_from_slice(&z);
        lu_factor(&mut lu, d, &mut piv).ok()?;
        // The factors hold the pivots' reciprocals.
        let mut log_det = 0.0;
        for i in 0..d {
            log_det -= libm::log(lu[i * d + i].abs());
        }
        let c = libm::exp(-log_det / d as f64);
        for j in 0..d {
            let mut col = vec![0.0; d];
            col[j] = 1.0;
            lu_solve(&lu, d, &piv, &mut col);
            for i in 0..d {
                inv[i * d + j] = col[i];
            }
        }
        let mut change = 0.0f64;
        let mut size = 0.0f64;
        for i in 0..d * d {
            let next = 0.5 * (c * z[i] + inv[i] / c);
            change = change.max((next - z[i]).abs());
            size = size.max(next.abs());
            z[i] = next;
        }
        if !change.is_finite() {
            return None;
        }
        if change <= 1e-13 * size {
            return Some(z);
        }
    }
    None
}

/// Rows spanning the row space of `p` (d × d) by Gauss–Jordan elimination with complete
/// pivoting; `rank` rows are expected (the projector's trace).
fn row_basis(p: &[f64], d: usize, rank: usize) -> Option<Vec<f64>> {
    let mut m = p.to_vec();
    let mut rows = Vec::new();
    let mut used_rows = vec![false; d];
    let mut used_cols = vec![false; d];
    let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1.0);
    for _ in 0..rank {
        let mut best = (0.0, 0, 0);
        for r in (0..d).filter(|&r| !used_rows[r]) {
            for c in (0..d).filter(|&c| !used_cols[c]) {
                if m[r * d + c].abs() > best.0 {
                    best = (m[r * d + c].abs(), r, c);
                }
            }
        }
        let (v, r, c) = best;
        if v.is_nan() || v <= 1e-8 * scale {
            return None;
        }
        used_rows[r] = true;
        used_cols[c] = true;
        let pivot = m[r * d + c];
        for i in (0..d).filter(|&i| i != r) {
            let f = m[i * d + c] / pivot;
            if f != 0.0 {
                for j in 0..d {
                    m[i * d + j] -= f * m[r * d + j];
                }
            }
        }
        rows.extend((0..d).map(|j| m[r * d + j] / pivot));
    }
    Some(rows)
}

/// The boundary rows at an equilibrium: rows R (count × d) with R ξ = 0 ⟺ ξ has no stable
/// part (`stable` = true: the start's condition) or no unstable part (the end's); and the
/// dimensions (stable, unstable).
fn boundary_rows<D: Dae>(
    dae: &mut D,
    s: &Structure,
    t: f64,
    w: &[f64],
    k: &[f64],
    stable: bool,
) -> Result<(Vec<f64>, usize, usize), InversionError> {
    let d = s.d();
    if d == 0 {
        return Ok((Vec::new(), 0, 0));
    }
    let q = zero_dynamics(dae, s, t, w, k)?;
    let sign = matrix_sign(&q, d).ok_or(InversionError::ImaginaryAxis { t })?;
    // P_s = (I − S)/2 projects onto the stable subspace along the unstable one.
    let mut p = vec![0.0; d * d];
    let mut trace = 0.0;
    for i in 0..d {
        for j in 0..d {
            let identity = if i == j { 1.0 } else { 0.0 };
            let s_ij = sign[i * d + j];
            p[i * d + j] = 0.5
                * if stable {
                    identity - s_ij
                } else {
                    identity + s_ij
                };
        }
        trace += p[i * d + i];
    }
    let count = libm::round(trace) as usize;
    if (trace - count as f64).abs() > 1e-6 {
        return Err(InversionError::ImaginaryAxis { t });
    }
    let rows = row_basis(&p, d, count).ok_or(InversionError::ImaginaryAxis { t })?;
    let (n_s, n_u) = if stable {
        (count, d - count)
    } else {
        (d - count, count)
    };
    Ok((rows, n_s, n_u))
}

/// The bounded inverse of the extended form `dae` on `window`: `known(t, k)` gives the
/// reference and its derivatives (at rest at both ends of the window, as a motion that has
/// not begun and has ended). See the module documentation for the problem solved.
pub fn stable_inversion<D: Dae, K: FnMut(f64, &mut [f64])>(
    dae: &mut D,
    window: &Window,
    mut known: K,
    options: NewtonOptions,
) -> Result<InverseTrajectory, InversionError> {
    if window.steps == 0
        || !(window.dt > 0.0 && window.dt.is_finite())
        || !window.t_start.is_finite()
    {
        return Err(InversionError::BadWindow);
    }
    let s = Structure::of(dae)?;
    let (n, kn, steps, h) = (s.n, dae.known_len(), window.steps, window.dt);
    let orders = dae.reference_orders().to_vec();
    let points = steps + 1;
    let mut ks = vec![0.0; points * kn];
    for i in 0..points {
        known(window.time(i), &mut ks[i * kn..(i + 1) * kn]);
    }
    let k_at = |i: usize| i * kn..(i + 1) * kn;
    // The equilibria at both ends (the reference held), and the guess: the static
    // equilibrium along the reference, by continuation.
    let schedule = |t0: f64| Schedule {
        method: crate::integrator::Method::ImplicitEuler,
        options,
        t0,
        dt: h,
        steps,
    };
    let mut rest = ks[k_at(0)].to_vec();
    at_rest(&orders, &mut rest);
    let t_s = window.time(0);
    let eq_start = static_equilibrium(dae, &schedule(t_s), None, &rest)
        .map_err(|error| InversionError::Equilibrium { t: t_s, error })?;
    let t_e = window.time(steps);
    let mut rest_end = ks[k_at(steps)].to_vec();
    at_rest(&orders, &mut rest_end);
    let eq_end = static_equilibrium(dae, &schedule(t_e), Some(&eq_start), &rest_end)
        .map_err(|error| InversionError::Equilibrium { t: t_e, error })?;
    let (start_rows, n_s, n_u) = boundary_rows(dae, &s, t_s, &eq_start, &rest, true)?;
    let (end_rows, _, n_u_end) = boundary_rows(dae, &s, t_e, &eq_end, &rest_end, false)?;
    if n_u_end != n_u {
        return Err(InversionError::ImaginaryAxis { t: t_e });
    }
    let mut w = vec![0.0; points * n];
    {
        let mut real = vec![0.0; Buffers::real_len(n, kn)];
        let mut pivots = vec![0; Buffers::pivots_len(n)];
        let mut last = eq_start.clone();
        let mut k_rest = vec![0.0; kn];
        for i in 0..points {
            k_rest.copy_from_slice(&ks[k_at(i)]);
            at_rest(&orders, &mut k_rest);
            let mut guess = last.clone();
            let mut buffers = Buffers {
                real: &mut real,
                pivots: &mut pivots,
            };
            if consistent_initial_values(
                dae,
                window.time(i),
                &k_rest,
                &mut guess,
                &mut buffers,
                options,
            )
            .is_ok()
            {
                last = guess;
            }
            w[i * n..(i + 1) * n].copy_from_slice(&last);
        }
    }
    for i in 0..points {
        for &slot in &s.slots {
            w[i * n + slot] = 0.0;
        }
    }
    // Rows: block 0 (n − n_u rows on w_0), step k (n rows on w_{k−1}, w_k), the end (n_u).
    let rows_total = points * n;
    let (kl, ku) = (2 * n, 2 * n);
    let mut band = BandMatrix::zeros(rows_total, kl, ku);
    let mut g = vec![0.0; rows_total];
    let (mut dw, mut dwdot) = (vec![0.0; n * n], vec![0.0; n * n]);
    let mut f = vec![0.0; n];
    let mut wdot = vec![0.0; n];
    let mut norms = vec![0.0; points];
    let algebraic: Vec<usize> = s.hidden.iter().chain(&s.last_rows).copied().collect();
    let first_rows = n - n_u;
    let mut assemble = |dae: &mut D,
                        w: &[f64],
                        band: Option<&mut BandMatrix>,
                        g: &mut [f64],
                        norms: &mut [f64]|
     -> Result<(), InversionError> {
        let mut band = band;
        if let Some(b) = band.as_deref_mut() {
            b.clear();
        }
        // Block 0.
        let w0 = &w[..n];
        wdot.fill(0.0);
        dae.residual(t_s, w0, &wdot, &ks[k_at(0)], &mut f);
        let mut row = 0;
        let mut worst = 0.0f64;
        for &r in &algebraic {
            g[row] = f[r];
            worst = worst.max(f[r].abs());
            row += 1;
        }
        norms[0] = worst;
        if let Some(b) = band.as_deref_mut() {
            dae.jacobians(t_s, w0, &wdot, &ks[k_at(0)], &mut dw, &mut dwdot);
            for (i, &r) in algebraic.iter().enumerate() {
                for c in 0..n {
                    let v = dw[r * n + c];
                    if v != 0.0 {
                        b.add(i, c, v);
                    }
                }
            }
        }
        for i in 0..n_s {
            let mut v = 0.0;
            for (j, &c) in s.free.iter().enumerate() {
                let coefficient = start_rows[i * s.d() + j];
                v += coefficient * (w0[c] - eq_start[c]);
                if let Some(b) = band.as_deref_mut() {
                    b.add(row, c, coefficient);
                }
            }
            g[row] = v;
            row += 1;
        }
        for &slot in &s.slots {
            g[row] = w0[slot];
            if let Some(b) = band.as_deref_mut() {
                b.add(row, slot, 1.0);
            }
            row += 1;
        }
        debug_assert_eq!(row, first_rows);
        // The steps.
        for k in 1..points {
            let (prev, now) = (&w[(k - 1) * n..k * n], &w[k * n..(k + 1) * n]);
            for i in 0..n {
                wdot[i] = (now[i] - prev[i]) / h;
            }
            for (&slot, &pick) in s.slots.iter().zip(&s.picks) {
                wdot[pick] = now[slot];
            }
            let t = window.time(k);
            dae.residual(t, now, &wdot, &ks[k_at(k)], &mut f);
            let base = first_rows + (k - 1) * n;
            let mut worst = 0.0f64;
            for i in 0..n {
                g[base + i] = f[i];
                worst = worst.max(f[i].abs());
            }
            norms[k] = worst;
            if let Some(b) = band.as_deref_mut() {
                dae.jacobians(t, now, &wdot, &ks[k_at(k)], &mut dw, &mut dwdot);
                for r in 0..n {
                    for c in 0..n {
                        let mut v_now = dw[r * n + c];
                        let mut v_prev = 0.0;
                        let e = dwdot[r * n + c];
                        if e != 0.0 {
                            match s.picks.iter().position(|&p| p == c) {
                                Some(j) => b.add(base + r, k * n + s.slots[j], e),
                                None => {
                                    v_now += e / h;
                                    v_prev = -e / h;
                                }
                            }
                        }
                        if v_now != 0.0 {
                            b.add(base + r, k * n + c, v_now);
                        }
                        if v_prev != 0.0 {
                            b.add(base + r, (k - 1) * n + c, v_prev);
                        }
                    }
                }
            }
        }
        // The end.
        let wn = &w[steps * n..];
        let base = first_rows + steps * n;
        for i in 0..n_u {
            let mut v = 0.0;
            for (j, &c) in s.free.iter().enumerate() {
                let coefficient = end_rows[i * s.d() + j];
                v += coefficient * (wn[c] - eq_end[c]);
                if let Some(b) = band.as_deref_mut() {
                    b.add(base + i, steps * n + c, coefficient);
                }
            }
            g[base + i] = v;
        }
        if g.iter().any(|v| !v.is_finite()) {
            return Err(InversionError::NonFinite);
        }
        Ok(())
    };
    let max_abs = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut dx = vec![0.0; rows_total];
    let mut trial = w.clone();
    let mut g_trial = vec![0.0; rows_total];
    let mut norms_trial = vec![0.0; points];
    let mut iterations = 0;
    assemble(dae, &w, Some(&mut band), &mut g, &mut norms)?;
    loop {
        if iterations == MAX_ITERATIONS {
            return Err(InversionError::NoConvergence {
                iterations,
                residual_norm: max_abs(&g),
            });
        }
        iterations += 1;
        band.factor()
            .map_err(|_| InversionError::Singular("the Newton matrix over the window"))?;
        for (d, v) in dx.iter_mut().zip(&g) {
            *d = -v;
        }
        band.solve(&mut dx);
        // Damped: halve the update until the residual does not grow (nonlinear models far
        // from the quasi-static guess).
        let before = max_abs(&g);
        let mut step = 1.0;
        let mut update = 0.0f64;
        for _ in 0..30 {
            update = 0.0;
            for i in 0..rows_total {
                trial[i] = w[i] + step * dx[i];
                update = update.max((step * dx[i]).abs() / (1.0 + trial[i].abs()));
            }
            assemble(dae, &trial, None, &mut g_trial, &mut norms_trial)?;
            if max_abs(&g_trial) <= before.max(1e-300) * (1.0 + 1e-9) || update <= options.tolerance
            {
                break;
            }
            step *= 0.5;
        }
        core::mem::swap(&mut w, &mut trial);
        if update.is_nan() {
            return Err(InversionError::NonFinite);
        }
        if update <= options.tolerance {
            assemble(dae, &w, None, &mut g, &mut norms)?;
            break;
        }
        assemble(dae, &w, Some(&mut band), &mut g, &mut norms)?;
    }
    Ok(InverseTrajectory {
        dimension: n,
        states: w,
        residual_norms: norms,
        iterations,
        stable: n_s,
        unstable: n_u,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Q with eigenvalues 5 and −1 (λ² − 4λ − 5): sign(Q) is the line through (5, 1) and
    /// (−1, −1) evaluated at Q, (Q − 2I)/3; the stable projector's row space is one row.
    #[test]
    fn the_sign_function_splits_the_spectrum() {
        let q = [0.0, 1.0, 5.0, 4.0];
        let s = matrix_sign(&q, 2).unwrap();
        let expected = [-2.0 / 3.0, 1.0 / 3.0, 5.0 / 3.0, 2.0 / 3.0];
        for (a, e) in s.iter().zip(&expected) {
            assert!((a - e).abs() < 1e-12, "{s:?}");
        }
        // P_s = (I − S)/2 annihilates the unstable eigenvector (1, 5).
        let p: Vec<f64> = (0..4)
            .map(|i| 0.5 * (if i % 3 == 0 { 1.0 } else { 0.0 } - s[i]))
            .collect();
        let rows = row_basis(&p, 2, 1).unwrap();
        assert!((rows[0] * 1.0 + rows[1] * 5.0).abs() < 1e-12, "{rows:?}");
    }

    /// A centre (eigenvalues ±i) has no sign.
    #[test]
    fn an_imaginary_pair_has_no_split() {
        assert!(matrix_sign(&[0.0, 1.0, -1.0, 0.0], 2).is_none());
    }
}
