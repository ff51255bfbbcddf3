//! The state-variable filter of DESIGN.md ("Trajectories") for references that arrive as
//! samples: (τs + 1)^−(r+1) driven by the samples joined linearly (first-order hold), which
//! gives z_d and its first r derivatives causally, as an online reference needs them.
//!
//! The filter is a chain of m = r + 1 first-order lags, τ ẋᵢ = x_{i−1} − xᵢ with x₀ = u and
//! z_d = x_m. Its matrix is one Jordan block, A = (N − I)/τ (N the shift), so
//! e^{At} = e^{−t/τ} Σ_d (t/τ)^d N^d / d!: over an interval of length δ (a = δ/τ) with u going
//! linearly from u₀ to u₁, exactly,
//!
//!   x(δ) = Φ x(0) + (Γ₀ − Γ₁) u₀ + Γ₁ u₁,   Φ_{i,i−d} = e^{−a} a^d / d!,
//!   Γ₀,ᵢ = P(i, a),   Γ₁,ᵢ = P(i, a) − (i/a) P(i + 1, a),
//!
//! P(i, a) = e^{−a} Σ_{k≥i} a^k/k! the regularized lower incomplete gamma function (the CDF of
//! the Erlang distribution). The output's derivatives are differences of the states:
//! z_d^(j) = τ^−j Σ_k C(j, k) (−1)^(j−k) x_{m−k} for j ≤ r. So the filter's output does not
//! depend on a step size, and a reference is read at any time inside an interval.
//!
//! No allocation: the state and the coefficients are arrays of [`StateVariableFilter::MAX_ORDER`]
//! + 1 entries.

/// Why a filter cannot be built or fed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FilterError {
    /// The order is above [`StateVariableFilter::MAX_ORDER`].
    OrderTooHigh,
    /// τ or the sample interval is not positive and finite.
    BadTime,
    /// A sample is not finite.
    NonFiniteSample,
    /// The time asked for is before the current sample or past the next one.
    OutsideInterval,
}

impl core::fmt::Display for FilterError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FilterError::OrderTooHigh => write!(
                f,
                "the filter gives derivatives up to order {} at most",
                StateVariableFilter::MAX_ORDER
            ),
            FilterError::BadTime => {
                write!(
                    f,
                    "the filter's τ and sample interval must be positive and finite"
                )
            }
            FilterError::NonFiniteSample => write!(f, "a sample is not finite"),
            FilterError::OutsideInterval => {
                write!(
                    f,
                    "the time is outside the interval between the last two samples"
                )
            }
        }
    }
}

const CAP: usize = StateVariableFilter::MAX_ORDER + 1;

/// (τs + 1)^−(r+1) on samples at a fixed interval, with a first-order hold: push each sample
/// as it arrives, read z_d and its first r derivatives at the last sample or anywhere before
/// the next one.
#[derive(Debug, Clone)]
pub struct StateVariableFilter {
    /// r: the highest derivative given; the filter has r + 1 states.
    order: usize,
    tau: f64,
    interval: f64,
    /// The states x₁ … x_m (index 0 is x₁).
    x: [f64; CAP],
    /// The coefficients over one whole interval: Φ's diagonals, Γ₀, Γ₁.
    phi: [f64; CAP],
    gamma0: [f64; CAP],
    gamma1: [f64; CAP],
    /// The last sample and its time.
    u: f64,
    t: f64,
}

impl StateVariableFilter {
    /// The highest derivative order the filter gives.
    pub const MAX_ORDER: usize = 64;

    /// A filter giving z_d and its derivatives up to `order` (the output's relative degree
    /// r: r + 1 lags), with time constant `tau`, for samples every `interval`; at rest at the
    /// first sample `u0` at time `t0`.
    pub fn new(
        order: usize,
        tau: f64,
        interval: f64,
        t0: f64,
        u0: f64,
    ) -> Result<StateVariableFilter, FilterError> {
        if order > Self::MAX_ORDER {
            return Err(FilterError::OrderTooHigh);
        }
        if !(tau > 0.0
            && tau.is_finite()
            && interval > 0.0
            && interval.is_finite()
            && t0.is_finite())
        {
            return Err(FilterError::BadTime);
        }
        if !u0.is_finite() {
            return Err(FilterError::NonFiniteSample);
        }
        let m = order + 1;
        let mut f = StateVariableFilter {
            order,
            tau,
            interval,
            x: [0.0; CAP],
            phi: [0.0; CAP],
            gamma0: [0.0; CAP],
            gamma1: [0.0; CAP],
            u: u0,
            t: t0,
        };
        f.x[..m].fill(u0);
        coefficients(m, interval / tau, &mut f.phi, &mut f.gamma0, &mut f.gamma1);
        Ok(f)
    }

    /// The highest derivative it gives.
    pub fn order(&self) -> usize {
        self.order
    }

    /// The time of the last sample.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The states x₁ … x_{r+1} at the last sample: with [`Self::resume`], a filter run once
    /// over a recorded signal is read anywhere later without running it again.
    pub fn state(&self) -> &[f64] {
        &self.x[..self.order + 1]
    }

    /// Continue from `state` (from [`Self::state`]) at the sample `u` at time `t`.
    /// `BadTime` when `t` is not finite or `state` does not have r + 1 entries.
    pub fn resume(&mut self, t: f64, u: f64, state: &[f64]) -> Result<(), FilterError> {
        let m = self.order + 1;
        if !t.is_finite() || state.len() != m {
            return Err(FilterError::BadTime);
        }
        if !u.is_finite() || state.iter().any(|x| !x.is_finite()) {
            return Err(FilterError::NonFiniteSample);
        }
        self.x[..m].copy_from_slice(state);
        self.u = u;
        self.t = t;
        Ok(())
    }

    /// The next sample, one interval after the last: the filter advances to it.
    pub fn push(&mut self, u: f64) -> Result<(), FilterError> {
        if !u.is_finite() {
            return Err(FilterError::NonFiniteSample);
        }
        let m = self.order + 1;
        let mut next = [0.0; CAP];
        advance(
            m,
            &self.x,
            &self.phi,
            &self.gamma0,
            &self.gamma1,
            self.u,
            u,
            &mut next,
        );
        self.x = next;
        self.u = u;
        self.t += self.interval;
        Ok(())
    }

    /// `out[j] = z_d^(j)` at the last sample, `j ≤ order` (entries past it are left alone).
    pub fn derivatives(&self, out: &mut [f64]) {
        output_derivatives(self.order, self.tau, &self.x, out);
    }

    /// `out[j] = z_d^(j)` at time `t` between the last sample and the next one, `next`
    /// (which the first-order hold needs), without advancing.
    pub fn derivatives_at(&self, t: f64, next: f64, out: &mut [f64]) -> Result<(), FilterError> {
        let delta = t - self.t;
        if !(delta >= 0.0 && delta <= self.interval * (1.0 + 1e-12)) {
            return Err(FilterError::OutsideInterval);
        }
        if !next.is_finite() {
            return Err(FilterError::NonFiniteSample);
        }
        if delta == 0.0 {
            self.derivatives(out);
            return Ok(());
        }
        let m = self.order + 1;
        let (mut phi, mut g0, mut g1) = ([0.0; CAP], [0.0; CAP], [0.0; CAP]);
        coefficients(m, delta / self.tau, &mut phi, &mut g0, &mut g1);
        // The hold's value at t: u goes from the last sample to `next` over the interval.
        let u_t = self.u + (next - self.u) * (delta / self.interval);
        let mut x = [0.0; CAP];
        advance(m, &self.x, &phi, &g0, &g1, self.u, u_t, &mut x);
        output_derivatives(self.order, self.tau, &x, out);
        Ok(())
    }
}

impl StateVariableFilter {
    /// `out[j] = z_d^(j)` at any time `t` at or after the last sample, with the input held at
    /// the last sample from then on (a signal that has come to rest): the filter settles
    /// toward it. `OutsideInterval` for a time before the last sample.
    pub fn derivatives_held(&self, t: f64, out: &mut [f64]) -> Result<(), FilterError> {
        let delta = t - self.t;
        if !(delta >= 0.0 && delta.is_finite()) {
            return Err(FilterError::OutsideInterval);
        }
        let m = self.order + 1;
        let (mut phi, mut g0, mut g1) = ([0.0; CAP], [0.0; CAP], [0.0; CAP]);
        coefficients(m, delta / self.tau, &mut phi, &mut g0, &mut g1);
        let mut x = [0.0; CAP];
        advance(m, &self.x, &phi, &g0, &g1, self.u, self.u, &mut x);
        output_derivatives(self.order, self.tau, &x, out);
        Ok(())
    }
}

/// Φ's diagonals φ_d = e^{−a} a^d/d!, and Γ₀, Γ₁ for m lags over a = δ/τ.
fn coefficients(m: usize, a: f64, phi: &mut [f64; CAP], g0: &mut [f64; CAP], g1: &mut [f64; CAP]) {
    let e = libm::exp(-a);
    let mut term = e;
    for (d, p) in phi.iter_mut().enumerate().take(m) {
        if d > 0 {
            term *= a / d as f64;
        }
        *p = term;
    }
    for i in 1..=m {
        let (p_i, p_next) = (erlang_cdf(i, a), erlang_cdf(i + 1, a));
        g0[i - 1] = p_i;
        g1[i - 1] = p_i - i as f64 / a * p_next;
    }
}

/// P(i, a) = e^{−a} Σ_{k≥i} a^k/k! (all terms positive: no cancellation) where the series
/// converges quickly (a below i + 40), 1 − e^{−a} Σ_{k<i} a^k/k! otherwise (then P is near 1).
fn erlang_cdf(i: usize, a: f64) -> f64 {
    if a < i as f64 + 40.0 {
        // The first term e^{−a} a^i / i!, then the ratio a/(k+1).
        let mut term = libm::exp(-a);
        for k in 1..=i {
            term *= a / k as f64;
        }
        let mut sum = 0.0;
        let mut k = i;
        while term > f64::EPSILON * sum * 0.25 || sum == 0.0 {
            sum += term;
            k += 1;
            term *= a / k as f64;
            if k > i + 2000 || term == 0.0 {
                break;
            }
        }
        sum
    } else {
        let mut term = libm::exp(-a);
        let mut sum = 0.0;
        for k in 0..i {
            if k > 0 {
                term *= a / k as f64;
            }
            sum += term;
        }
        1.0 - sum
    }
}

/// `next = Φ x + (Γ₀ − Γ₁) u₀ + Γ₁ u₁` for m lags.
#[allow(clippy::too_many_arguments)]
fn advance(
    m: usize,
    x: &[f64; CAP],
    phi: &[f64; CAP],
    g0: &[f64; CAP],
    g1: &[f64; CAP],
    u0: f64,
    u1: f64,
    next: &mut [f64; CAP],
) {
    for i in 0..m {
        let mut v = (g0[i] - g1[i]) * u0 + g1[i] * u1;
        for j in 0..=i {
            v += phi[i - j] * x[j];
        }
        next[i] = v;
    }
}

/// z_d^(j) = τ^−j Σ_k C(j, k) (−1)^(j−k) x_{m−k}, j ≤ order (m = order + 1).
fn output_derivatives(order: usize, tau: f64, x: &[f64; CAP], out: &mut [f64]) {
    let m = order + 1;
    let mut scale = 1.0;
    for (j, o) in out.iter_mut().enumerate().take(order + 1) {
        let mut binomial = 1.0;
        let mut sum = 0.0;
        for k in 0..=j {
            let sign = if (j - k) % 2 == 0 { 1.0 } else { -1.0 };
            sum += sign * binomial * x[m - 1 - k];
            binomial = binomial * (j - k) as f64 / (k + 1) as f64;
        }
        *o = sum * scale;
        scale /= tau;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// P(m, x) for the unit step, by its closed form 1 − e^{−x} Σ_{k<m} x^k/k! (exact in the
    /// test's own arithmetic).
    fn step_response(m: usize, x: f64) -> f64 {
        let mut term = 1.0;
        let mut sum = 0.0;
        for k in 0..m {
            if k > 0 {
                term *= x / k as f64;
            }
            sum += term;
        }
        1.0 - (-x).exp() * sum
    }

    /// A filter resumed from a saved state reads exactly what the running one reads, at the
    /// sample and inside the next interval; a state of the wrong length is refused.
    #[test]
    fn a_resumed_filter_reads_as_the_running_one() {
        let samples = [0.0, 0.3, 1.1, 0.7, -0.2, 0.4];
        let times = [1.03, 1.034, 1.04];
        let mut running = StateVariableFilter::new(3, 0.04, 0.01, 1.0, samples[0]).unwrap();
        let mut saved = [0.0; 4];
        let mut expected = [[0.0; 4]; 3];
        for (i, &u) in samples.iter().enumerate().skip(1) {
            running.push(u).unwrap();
            if i == 3 {
                saved.copy_from_slice(running.state());
                for (t, e) in times.iter().zip(&mut expected) {
                    running.derivatives_at(*t, samples[4], e).unwrap();
                }
            }
        }
        // Two samples later, resumed at sample 3.
        let mut resumed = running.clone();
        resumed.resume(1.03, samples[3], &saved).unwrap();
        let mut got = [0.0; 4];
        for (t, e) in times.iter().zip(&expected) {
            resumed.derivatives_at(*t, samples[4], &mut got).unwrap();
            assert_eq!(&got, e, "t = {t}");
        }
        assert_eq!(
            resumed.resume(1.0, 0.0, &saved[..3]),
            Err(FilterError::BadTime)
        );
    }

    /// Held after the last sample, the filter is what pushing the last sample again gives,
    /// and it settles to that value.
    #[test]
    fn a_held_input_continues_as_repeated_samples() {
        let mut f = StateVariableFilter::new(2, 0.05, 0.01, 0.0, 0.0).unwrap();
        for u in [0.2, 0.7, 1.0] {
            f.push(u).unwrap();
        }
        let held = f.clone();
        let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
        for k in 1..=30 {
            f.push(1.0).unwrap();
            held.derivatives_held(0.03 + k as f64 * 0.01, &mut a)
                .unwrap();
            f.derivatives(&mut b);
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-12 * (1.0 + y.abs()), "{a:?} {b:?}");
            }
        }
        held.derivatives_held(10.0, &mut a).unwrap();
        assert!((a[0] - 1.0).abs() < 1e-12 && a[1].abs() < 1e-12, "{a:?}");
        assert_eq!(
            held.derivatives_held(0.0, &mut a),
            Err(FilterError::OutsideInterval)
        );
    }

    /// At rest at a value, a constant input keeps it there: z_d is the value, every
    /// derivative zero.
    #[test]
    fn the_state_stays_at_rest_under_a_constant_input() {
        let mut f = StateVariableFilter::new(4, 0.05, 0.01, 0.0, 2.5).unwrap();
        let mut d = [0.0; 5];
        for _ in 0..100 {
            f.push(2.5).unwrap();
            f.derivatives(&mut d);
            assert!((d[0] - 2.5).abs() < 1e-14, "{d:?}");
            for v in &d[1..] {
                assert!(v.abs() < 1e-9, "{d:?}");
            }
        }
    }

    /// The ramp u = t from rest at 0 (exact for a first-order hold: the samples of a line are
    /// the line): the response of m lags is, by Laplace transforms (1/s² · (τs + 1)^−m),
    /// y(t) = t − mτ + τ Σ_{k<m} (m − k) e^{−x} x^k/k!, x = t/τ, and ẏ = P(m, x) (the step
    /// response): both at every sample.
    #[test]
    fn a_ramp_is_followed_exactly() {
        let (tau, h) = (0.2, 0.05);
        for r in [0usize, 1, 3, 6] {
            let m = r + 1;
            let mut f = StateVariableFilter::new(r, tau, h, 0.0, 0.0).unwrap();
            let mut d = [0.0; 8];
            for n in 1..=200 {
                let t = n as f64 * h;
                f.push(t).unwrap();
                f.derivatives(&mut d);
                let x = t / tau;
                let mut term = (-x).exp();
                let mut tail = 0.0;
                for k in 0..m {
                    if k > 0 {
                        term *= x / k as f64;
                    }
                    tail += (m - k) as f64 * term;
                }
                let y = t - m as f64 * tau + tau * tail;
                assert!(
                    (d[0] - y).abs() < 1e-12 * (1.0 + y.abs()),
                    "r = {r}, t = {t}: {} vs {y}",
                    d[0]
                );
                if r >= 1 {
                    let dy = step_response(m, x);
                    assert!(
                        (d[1] - dy).abs() < 1e-11,
                        "r = {r}, t = {t}: {} vs {dy}",
                        d[1]
                    );
                }
            }
        }
    }

    /// Between samples the filter reads the same values as a filter whose samples fall there:
    /// a ramp sampled every h read at t + h/2 equals the ramp sampled every h/2 at that time.
    #[test]
    fn inside_an_interval_it_reads_what_finer_samples_give() {
        let (tau, h) = (0.1, 0.02);
        let mut coarse = StateVariableFilter::new(3, tau, h, 0.0, 0.0).unwrap();
        let mut fine = StateVariableFilter::new(3, tau, h / 2.0, 0.0, 0.0).unwrap();
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        let u = |t: f64| 0.3 * t;
        for n in 0..50 {
            let t = n as f64 * h;
            coarse
                .derivatives_at(t + h / 2.0, u(t + h), &mut a)
                .unwrap();
            fine.push(u(t + h / 2.0)).unwrap();
            fine.derivatives(&mut b);
            for j in 0..4 {
                assert!(
                    (a[j] - b[j]).abs() < 1e-11 * (1.0 + b[j].abs()),
                    "t = {t}, j = {j}: {a:?} vs {b:?}"
                );
            }
            coarse.push(u(t + h)).unwrap();
            fine.push(u(t + h)).unwrap();
        }
    }

    #[test]
    fn bad_uses_are_errors() {
        assert_eq!(
            StateVariableFilter::new(65, 0.1, 0.01, 0.0, 0.0).unwrap_err(),
            FilterError::OrderTooHigh
        );
        for (tau, h) in [
            (0.0, 0.01),
            (0.1, -1.0),
            (f64::NAN, 0.01),
            (0.1, f64::INFINITY),
        ] {
            assert_eq!(
                StateVariableFilter::new(2, tau, h, 0.0, 0.0).unwrap_err(),
                FilterError::BadTime
            );
        }
        let mut f = StateVariableFilter::new(2, 0.1, 0.01, 0.0, 0.0).unwrap();
        assert_eq!(f.push(f64::NAN).unwrap_err(), FilterError::NonFiniteSample);
        assert_eq!(f.time(), 0.0, "nothing changed");
        let mut d = [0.0; 3];
        assert_eq!(
            f.derivatives_at(0.02, 1.0, &mut d).unwrap_err(),
            FilterError::OutsideInterval
        );
        assert_eq!(
            f.derivatives_at(-0.001, 1.0, &mut d).unwrap_err(),
            FilterError::OutsideInterval
        );
    }
}
