//! A whole fixed-step solve in one call, for hosts with an allocator (the CLI, tests,
//! examples): buffers, consistent initial values, the steps, and every accepted state handed
//! to the caller. Real-time hosts drive [`Integrator`] themselves with their own buffers.

extern crate alloc;

use alloc::vec;
use alloc::vec::Vec;

use crate::dae::Dae;
use crate::integrator::{
    Buffers, Integrator, Method, NewtonOptions, SolveError, StepStats, consistent_initial_values,
};

/// When to step: `steps` steps of `dt` from `t0`, with `method` and Newton `options`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Schedule {
    /// The method.
    pub method: Method,
    /// Newton's iteration limit and tolerance (initialization and steps).
    pub options: NewtonOptions,
    /// The start time, where the consistent initial values are found.
    pub t0: f64,
    /// The step size.
    pub dt: f64,
    /// The number of steps.
    pub steps: usize,
}

impl Schedule {
    /// From `t0` to `t_end` in steps of `dt` (the step count rounded to the nearest
    /// integer, so `t_end` is reached up to rounding when `dt` divides the interval).
    pub fn until(method: Method, t0: f64, t_end: f64, dt: f64) -> Schedule {
        let steps = ((t_end - t0) / dt).round();
        Schedule {
            method,
            options: NewtonOptions::default(),
            t0,
            dt,
            steps: if steps.is_finite() && steps > 0.0 {
                steps as usize
            } else {
                0
            },
        }
    }

    /// The same with other Newton options.
    pub fn with_options(self, options: NewtonOptions) -> Schedule {
        Schedule { options, ..self }
    }

    /// The time after step `i` (`t0` for 0).
    pub fn time(&self, i: usize) -> f64 {
        self.t0 + i as f64 * self.dt
    }
}

/// Storage for [`Buffers`] of n unknowns and kn known signals.
fn owned_buffers(n: usize, kn: usize) -> (Vec<f64>, Vec<usize>) {
    (
        vec![0.0; Buffers::real_len(n, kn)],
        vec![0; Buffers::pivots_len(n)],
    )
}

/// The initial guesses for the static equilibrium, in order: `w = 0`, then all ones, then a
/// fixed pseudo-random point in [0.5, 1.5) where the Jacobian is singular at both (a crane's
/// rope of length 0 at `w = 0`).
fn initial_guess(attempt: usize, w: &mut [f64]) {
    for (i, x) in w.iter_mut().enumerate() {
        *x = match attempt {
            0 => 0.0,
            1 => 1.0,
            _ => 0.5 + ((i as u64).wrapping_mul(2_654_435_761) % 1000) as f64 / 1000.0,
        };
    }
}

/// The consistent initial values at `schedule.t0` into `w`, from `guess` if given, then from
/// each of `initial_guess`'s guesses until one converges; the first attempt's error if none
/// does.
fn from_guesses<D: Dae>(
    dae: &mut D,
    schedule: &Schedule,
    guess: Option<&[f64]>,
    k: &[f64],
    w: &mut [f64],
    buffers: &mut Buffers<'_>,
) -> Result<(), SolveError> {
    let mut first_error = None;
    let given = usize::from(guess.is_some());
    for attempt in 0..3 + given {
        match guess {
            Some(g) if attempt == 0 => {
                if g.len() != w.len() {
                    return Err(SolveError::BadArgument(
                        "the initial guess does not fit the DAE",
                    ));
                }
                w.copy_from_slice(g);
            }
            _ => initial_guess(attempt - given, w),
        }
        match consistent_initial_values(dae, schedule.t0, k, w, buffers, schedule.options) {
            Ok(_) => return Ok(()),
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    Err(first_error.unwrap_or(SolveError::BadArgument("no initial guess")))
}

/// Solve `dae` over `schedule`: consistent initial values at `t0` (Newton from the guesses of
/// `initial_guess`; the first guess's error is returned if all fail), then the steps.
/// `known(t, k)` fills the known signals (the reference and its derivatives) at any time;
/// `visit(integrator, stats)` sees the initial state (`stats` `None`) and each accepted step.
///
/// Errors carry their step (0 for the initialization, see [`SolveError`]); every state before
/// the failure has been visited, so a caller keeps what was solved.
pub fn integrate<D, K, V>(dae: D, schedule: &Schedule, known: K, visit: V) -> Result<(), SolveError>
where
    D: Dae,
    K: FnMut(f64, &mut [f64]),
    V: FnMut(&Integrator<'_, D>, Option<&StepStats>),
{
    integrate_from(dae, schedule, None, known, visit)
}

/// [`integrate`], with the consistent initialization starting from `guess` (one value per
/// unknown) before the generic guesses: a static equilibrium often has several solutions (a
/// crane's rope of length ±l), and the one found is the one connected to the guess.
pub fn integrate_from<D, K, V>(
    mut dae: D,
    schedule: &Schedule,
    guess: Option<&[f64]>,
    mut known: K,
    visit: V,
) -> Result<(), SolveError>
where
    D: Dae,
    K: FnMut(f64, &mut [f64]),
    V: FnMut(&Integrator<'_, D>, Option<&StepStats>),
{
    let n = dae.dimension();
    let mut k: Vec<f64> = vec![0.0; dae.known_len()];
    known(schedule.t0, &mut k);
    let w = static_equilibrium(&mut dae, schedule, guess, &k)?;
    integrate_from_state(dae, schedule, &w[..n], known, visit)
}

/// The static equilibrium of `dae` at `schedule.t0` for the known signals `k` (seed Sect.
/// 3.3): Newton from `guess` if given, then from each of `initial_guess`'s guesses until one
/// converges; the first attempt's error if none does.
pub fn static_equilibrium<D: Dae>(
    dae: &mut D,
    schedule: &Schedule,
    guess: Option<&[f64]>,
    k: &[f64],
) -> Result<Vec<f64>, SolveError> {
    let n = dae.dimension();
    let (mut real, mut pivots) = owned_buffers(n, dae.known_len());
    let mut w = vec![0.0; n];
    from_guesses(
        dae,
        schedule,
        guess,
        k,
        &mut w,
        &mut Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
    )?;
    Ok(w)
}

/// The consistent start of the extended form `extended` at `schedule.t0` for the known
/// signals `k0` there, moving or not: the static equilibrium at z_d(t0) (from `guess`, then
/// the generic guesses), then [`moving_start`](crate::moving_start) onto the reference's
/// derivatives. [`transfer_state`](crate::transfer_state) gives it to another form.
pub fn consistent_start<E: Dae>(
    extended: &mut E,
    schedule: &Schedule,
    guess: Option<&[f64]>,
    k0: &[f64],
) -> Result<Vec<f64>, SolveError> {
    let n = extended.dimension();
    let mut rest = k0.to_vec();
    crate::start::at_rest(extended.reference_orders(), &mut rest);
    let mut w = static_equilibrium(extended, schedule, guess, &rest)?;
    let (mut real, mut pivots) = owned_buffers(n, extended.known_len());
    crate::start::moving_start(
        extended,
        schedule.t0,
        k0,
        &mut w,
        &mut Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
        schedule.options,
    )?;
    Ok(w)
}

/// [`integrate`] from the state `w0` at `schedule.t0` (consistent initial values the caller
/// found, e.g. by [`moving_start`](crate::moving_start)), without an initialization.
pub fn integrate_from_state<D, K, V>(
    dae: D,
    schedule: &Schedule,
    w0: &[f64],
    mut known: K,
    mut visit: V,
) -> Result<(), SolveError>
where
    D: Dae,
    K: FnMut(f64, &mut [f64]),
    V: FnMut(&Integrator<'_, D>, Option<&StepStats>),
{
    let n = dae.dimension();
    let kn = dae.known_len();
    let (mut real, mut pivots) = owned_buffers(n, kn);
    let buffers = Buffers {
        real: &mut real,
        pivots: &mut pivots,
    };
    let mut it = Integrator::new(
        dae,
        schedule.method,
        schedule.options,
        schedule.t0,
        w0,
        buffers,
    )?;
    visit(&it, None);
    for _ in 0..schedule.steps {
        let stats = it.step_with(schedule.dt, &mut known)?;
        visit(&it, Some(&stats));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::dae::{FormulationKind, Sparsity};

    /// ẋ = −x + k, a forward model with the known signal k: its static equilibrium is
    /// x = k(t0), and implicit Euler is x_{n+1} = (x_n + Δt k(t_{n+1})) / (1 + Δt) by hand.
    struct Relax;

    impl Dae for Relax {
        fn dimension(&self) -> usize {
            1
        }
        fn known_len(&self) -> usize {
            1
        }
        fn kind(&self) -> FormulationKind {
            FormulationKind::Forward
        }
        fn differential(&self) -> &[bool] {
            &[true]
        }
        fn unknown_name(&self, _i: usize) -> &str {
            "x"
        }
        fn reference_orders(&self) -> &[usize] {
            &[]
        }
        fn jacobian_is_constant(&self) -> bool {
            true
        }
        fn sparsity(&self) -> Sparsity<'_> {
            Sparsity {
                dw: &[(0, 0)],
                dwdot: &[(0, 0)],
            }
        }
        fn residual(&mut self, _t: f64, w: &[f64], wdot: &[f64], k: &[f64], f: &mut [f64]) {
            f[0] = wdot[0] + w[0] - k[0];
        }
        fn jacobians(
            &mut self,
            _t: f64,
            _w: &[f64],
            _wdot: &[f64],
            _k: &[f64],
            dw: &mut [f64],
            dwdot: &mut [f64],
        ) {
            dw[0] = 1.0;
            dwdot[0] = 1.0;
        }
    }

    #[test]
    fn visits_the_initial_state_and_every_step() {
        let schedule = Schedule::until(Method::ImplicitEuler, 0.0, 1.0, 0.1);
        assert_eq!(schedule.steps, 10);
        let mut seen = Vec::new();
        integrate(
            Relax,
            &schedule,
            |t, k| k[0] = 1.0 + t,
            |it, stats| seen.push((it.steps(), it.time(), it.state()[0], stats.is_some())),
        )
        .unwrap();
        assert_eq!(seen.len(), 11);
        // The static equilibrium at t0: x = k(0) = 1.
        assert_eq!(seen[0], (0, 0.0, 1.0, false));
        let mut x = 1.0;
        for (i, s) in seen.iter().enumerate().skip(1) {
            let t = schedule.time(i);
            x = (x + 0.1 * (1.0 + t)) / 1.1;
            assert_eq!((s.0, s.3), (i, true));
            assert!((s.1 - t).abs() < 1e-15);
            assert!((s.2 - x).abs() < 1e-12, "step {i}: {} vs {x}", s.2);
        }
    }

    #[test]
    fn a_failed_step_is_reported_after_the_states_before_it() {
        let schedule = Schedule::until(Method::ImplicitEuler, 0.0, 1.0, 0.1);
        let mut visited = 0;
        let e = integrate(
            Relax,
            &schedule,
            |t, k| k[0] = if t > 0.45 { f64::NAN } else { 1.0 },
            |_, _| visited += 1,
        )
        .unwrap_err();
        assert!(matches!(e, SolveError::NonFinite { step: 5, .. }), "{e:?}");
        // The initial state and steps 1–4.
        assert_eq!(visited, 5);
    }

    #[test]
    fn initialization_failures_are_step_zero() {
        let schedule = Schedule::until(Method::ImplicitEuler, 0.0, 1.0, 0.1);
        let e = integrate(Relax, &schedule, |_, k| k[0] = f64::NAN, |_, _| {}).unwrap_err();
        assert!(matches!(e, SolveError::NonFinite { step: 0, .. }), "{e:?}");
    }
}
