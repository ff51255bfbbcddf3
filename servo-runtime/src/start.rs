//! Consistent initial values for a reference that is already moving at t0.
//!
//! The static equilibrium of [`consistent_initial_values`](crate::consistent_initial_values)
//! is consistent only with a reference at rest: with ż_d(t0) ≠ 0 the servo-constraint's
//! derivative ż(y, v) = ż_d already fails, and the first steps carry the mismatch (a torque of
//! +2.68 where −0.22 is right, on a two-link arm). A consistent start satisfies the
//! servo-constraints *and* their hidden derivatives, which only the extended form
//! ([`FormulationKind::Extended`](crate::FormulationKind)) carries as equations of its own:
//! its hidden rows H(t, y, v, w, k) = 0 (geometric and servo-constraints and every μ-free
//! derivative of them, with z_d^(k)(t0) from `k`) and its last rows L(t, y, v, w, μ, k) = 0,
//! which fix the inputs and multipliers μ.
//!
//! [`moving_start`] starts from the static equilibrium and
//! 1. moves the differential unknowns x = (y, v, w) onto H = 0 by Gauss–Newton with
//!    minimum-norm updates `Δx = −Jᵀ(J Jᵀ)⁻¹ H`, J = ∂H/∂x: for a flat output H fixes x
//!    (J is square); otherwise the internal dynamics' part of x, which no reference fixes,
//!    stays as close to the equilibrium as the constraints allow (each update is the
//!    shortest one that removes the linearized residual);
//! 2. solves the remaining rows (kinematics, motion, first-order dynamics, L) for μ and ẋ
//!    with x fixed, and sets each dummy slot to the derivative it stands for.
//!
//! [`transfer_state`] then gives any other form its start: every form's unknowns are among
//! the extended form's (y, v, λ, w, u), by name.

use crate::dae::Dae;
use crate::integrator::{Buffers, NewtonOptions, SolveError};
use crate::linalg::{lu_factor, lu_solve};
use crate::newton::{NanMax, singular};

/// Gauss–Newton updates (each with up to 40 halvings) before the hidden
/// constraints count as unreachable.
pub const MAX_START_ITERATIONS: usize = 100;

/// Halvings of one update that must reduce the hidden constraints' residual.
const MAX_HALVINGS: usize = 40;

/// Whether every reference derivative in `k` is zero (layout of
/// [`Dae::reference_orders`]: per output z_d, ż_d, …, z_d^(d)): then the static equilibrium is
/// the consistent start.
pub fn is_at_rest(orders: &[usize], k: &[f64]) -> bool {
    let mut at = 0;
    for &d in orders {
        if k.get(at + 1..at + 1 + d)
            .is_some_and(|s| s.iter().any(|&v| v != 0.0))
        {
            return false;
        }
        at += d + 1;
    }
    true
}

/// Zero every reference derivative of `k` (layout of [`is_at_rest`]), keeping z_d: the known
/// signals of the reference held at its value, for the static equilibrium at z_d(t0).
pub fn at_rest(orders: &[usize], k: &mut [f64]) {
    let mut at = 0;
    for &d in orders {
        if let Some(s) = k.get_mut(at + 1..at + 1 + d) {
            s.fill(0.0);
        }
        at += d + 1;
    }
}

/// The consistent start of the extended form `dae` at `t0` for the known signals `k0` (the
/// reference and its derivatives there), into `w`, which holds a consistent state *at rest*
/// on entry: the static equilibrium at z_d(t0), from
/// [`consistent_initial_values`](crate::consistent_initial_values) with [`at_rest`] signals.
/// Returns the Newton iterations made (0 when `k0` is at rest: the equilibrium is the start).
///
/// Errors:
/// - [`SolveError::Singular`] (step 0): the hidden constraints do not fix the reference's
///   derivatives at this configuration (an output that cannot move in some direction there,
///   e.g. z = sin q at q = π/2 with ż_d ≠ 0), or the last rows do not fix μ;
/// - [`SolveError::NoConvergence`] (step 0): no state within [`MAX_START_ITERATIONS`]
///   updates meets the hidden constraints (no consistent state meets the reference's
///   initial derivatives);
/// - [`SolveError::BadArgument`]: `dae` has no dummy derivatives (not the extended form), or
///   a length does not fit.
///
/// On error `w` is the state the iteration reached, not the equilibrium.
pub fn moving_start<D: Dae>(
    dae: &mut D,
    t0: f64,
    k0: &[f64],
    w: &mut [f64],
    buffers: &mut Buffers<'_>,
    options: NewtonOptions,
) -> Result<usize, SolveError> {
    let n = dae.dimension();
    if w.len() != n
        || k0.len() != dae.known_len()
        || buffers.real.len() < Buffers::real_len(n, dae.known_len())
        || buffers.pivots.len() < Buffers::pivots_len(n)
    {
        return Err(SolveError::BadArgument(
            "state, known-signal or buffer length does not fit the DAE",
        ));
    }
    let Some(d) = dae.dummy_derivatives() else {
        return Err(SolveError::BadArgument(
            "a moving start needs the hidden constraints of the extended form",
        ));
    };
    if is_at_rest(dae.reference_orders(), k0) {
        return Ok(0);
    }
    let (nh, nc) = (d.hidden.len(), d.candidates.len());
    let fits = nh <= nc
        && d.slots.len() == nh
        && d.hidden
            .iter()
            .chain(d.candidates)
            .chain(d.slots)
            .all(|&i| usize::from(i) < n);
    if !fits {
        return Err(SolveError::BadArgument(
            "the dummy derivatives do not fit the DAE",
        ));
    }
    // Index lists in the pivot buffer: hidden rows, candidates, the other rows, μ, pivots.
    let (hidden, rest) = buffers.pivots.split_at_mut(nh);
    let (cand, rest) = rest.split_at_mut(nc);
    let (rows, rest) = rest.split_at_mut(n - nh);
    let (mu, rest) = rest.split_at_mut(n - nh - nc);
    let piv = &mut rest[..n];
    for (h, &i) in hidden.iter_mut().zip(d.hidden) {
        *h = usize::from(i);
    }
    for (c, &i) in cand.iter_mut().zip(d.candidates) {
        *c = usize::from(i);
    }
    let (mut r_at, mut m_at) = (0, 0);
    for i in 0..n {
        if !hidden.contains(&i) {
            rows[r_at] = i;
            r_at += 1;
        }
        if !cand.contains(&i) && !d.slots.contains(&(i as u16)) {
            if m_at == mu.len() {
                return Err(SolveError::BadArgument(
                    "the dummy derivatives do not fit the DAE",
                ));
            }
            mu[m_at] = i;
            m_at += 1;
        }
    }
    if m_at != mu.len() {
        return Err(SolveError::BadArgument(
            "the dummy derivatives do not fit the DAE",
        ));
    }
    let nn = n * n;
    let (wdot, rest) = buffers.real.split_at_mut(n);
    let (f, rest) = rest.split_at_mut(n);
    let (dx, rest) = rest.split_at_mut(n);
    let (origin, rest) = rest.split_at_mut(n);
    let (y, rest) = rest.split_at_mut(n);
    let (dw, rest) = rest.split_at_mut(nn);
    let (dwdot, rest) = rest.split_at_mut(nn);
    let a = &mut rest[..nn];
    wdot.fill(0.0);
    let mut iterations = 0;

    // 1. x onto H = 0 (H reads no derivative, so ẇ = 0 here).
    dae.residual(t0, w, wdot, k0, f);
    let mut norm = hidden_norm(f, hidden);
    loop {
        dae.jacobians(t0, w, wdot, k0, dw, dwdot);
        let j = |r: usize, c: usize| dw[hidden[r] * n + cand[c]];
        let converged = (0..nh).all(|r| {
            let scale: f64 = (0..nc)
                .map(|c| j(r, c).abs() * (1.0 + w[cand[c]].abs()))
                .sum();
            f[hidden[r]].abs() <= options.tolerance * (1.0 + scale)
        });
        if converged {
            break;
        }
        if norm.is_nan() {
            return Err(SolveError::NonFinite { step: 0, t: t0 });
        }
        if iterations == MAX_START_ITERATIONS {
            return Err(SolveError::NoConvergence {
                step: 0,
                t: t0,
                iterations,
                residual_norm: norm,
            });
        }
        iterations += 1;
        // (J Jᵀ) y = −H, Δx = Jᵀ y.
        for r in 0..nh {
            for s in 0..nh {
                a[r * nh + s] = (0..nc).map(|c| j(r, c) * j(s, c)).sum();
            }
        }
        for r in 0..nh {
            y[r] = -f[hidden[r]];
        }
        lu_factor(&mut a[..nh * nh], nh, &mut piv[..nh]).map_err(|e| singular(e, 0, t0))?;
        lu_solve(&a[..nh * nh], nh, &piv[..nh], &mut y[..nh]);
        for c in 0..nc {
            dx[c] = (0..nh).map(|r| j(r, c) * y[r]).sum();
            origin[c] = w[cand[c]];
        }
        // The update, halved until the residual decreases.
        let mut step = 1.0;
        let mut halvings = 0;
        loop {
            for c in 0..nc {
                w[cand[c]] = origin[c] + step * dx[c];
            }
            dae.residual(t0, w, wdot, k0, f);
            let trial = hidden_norm(f, hidden);
            if trial < norm {
                norm = trial;
                break;
            }
            if halvings == MAX_HALVINGS {
                for c in 0..nc {
                    w[cand[c]] = origin[c];
                }
                return Err(SolveError::NoConvergence {
                    step: 0,
                    t: t0,
                    iterations,
                    residual_norm: norm,
                });
            }
            step *= 0.5;
            halvings += 1;
        }
    }

    // 2. μ and ẋ from the other rows, x fixed: G(μ, ẋ) = F_rows(t0, w, ẇ, k0).
    let m = n - nh;
    let mut newton = 0;
    loop {
        dae.residual(t0, w, wdot, k0, f);
        dae.jacobians(t0, w, wdot, k0, dw, dwdot);
        let column = |r: usize, c: usize| {
            if c < mu.len() {
                dw[rows[r] * n + mu[c]]
            } else {
                dwdot[rows[r] * n + cand[c - mu.len()]]
            }
        };
        let value = |c: usize| {
            if c < mu.len() {
                w[mu[c]]
            } else {
                wdot[cand[c - mu.len()]]
            }
        };
        let converged = newton > 0
            && (0..m).all(|r| {
                let scale: f64 = (0..m)
                    .map(|c| column(r, c).abs() * (1.0 + value(c).abs()))
                    .sum();
                f[rows[r]].abs() <= options.tolerance * (1.0 + scale)
            });
        if converged {
            break;
        }
        if newton == options.max_iterations.max(2) {
            return Err(SolveError::NoConvergence {
                step: 0,
                t: t0,
                iterations: iterations + newton,
                residual_norm: rows_norm(f, rows),
            });
        }
        newton += 1;
        for r in 0..m {
            for c in 0..m {
                a[r * m + c] = column(r, c);
            }
            dx[r] = -f[rows[r]];
        }
        lu_factor(&mut a[..m * m], m, &mut piv[..m]).map_err(|e| singular(e, 0, t0))?;
        lu_solve(&a[..m * m], m, &piv[..m], &mut dx[..m]);
        let mut update = NanMax::new();
        for c in 0..m {
            let v = if c < mu.len() {
                &mut w[mu[c]]
            } else {
                &mut wdot[cand[c - mu.len()]]
            };
            *v += dx[c];
            update.push(dx[c].abs() / (1.0 + v.abs()));
        }
        if update.get().is_nan() {
            return Err(SolveError::NonFinite { step: 0, t: t0 });
        }
    }
    // Each slot holds the derivative of its first pick (a guess: slots are algebraic).
    let d = dae.dummy_derivatives().ok_or(SolveError::BadArgument(
        "a moving start needs the hidden constraints of the extended form",
    ))?;
    if d.initial.len() == nh {
        for (&slot, &pick) in d.slots.iter().zip(d.initial) {
            w[usize::from(slot)] = wdot[usize::from(pick)];
        }
    }
    Ok(iterations + newton)
}

fn hidden_norm(f: &[f64], hidden: &[usize]) -> f64 {
    rows_norm(f, hidden)
}

fn rows_norm(f: &[f64], rows: &[usize]) -> f64 {
    let mut m = NanMax::new();
    for &r in rows {
        m.push(f[r].abs());
    }
    m.get()
}

/// Copy a start from one form to another by unknown name: every unknown of `to` takes the
/// value of the unknown of `from` of the same name (the extended form's start to the
/// original, projected or substituted form of the same model). `BadArgument` when an
/// unknown of `to` has no namesake in `from` or a length does not fit.
pub fn transfer_state<F: Dae, T: Dae>(
    from: &F,
    w_from: &[f64],
    to: &T,
    w_to: &mut [f64],
) -> Result<(), SolveError> {
    if w_from.len() != from.dimension() || w_to.len() != to.dimension() {
        return Err(SolveError::BadArgument(
            "a state's length does not fit its DAE",
        ));
    }
    for (i, slot) in w_to.iter_mut().enumerate() {
        let name = to.unknown_name(i);
        let j = (0..from.dimension())
            .find(|&j| from.unknown_name(j) == name)
            .ok_or(SolveError::BadArgument(
                "an unknown of the target form has no namesake in the source form",
            ))?;
        *slot = w_from[j];
    }
    Ok(())
}
