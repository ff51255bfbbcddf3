//! Beyond the seed: the exact bounded, non-causal inverse of the mass-on-car with a lever
//! output (`models/mass_on_car_lever.servo` at its defaults m1 = m2 = 1, k = 5, d = 4, c = 2),
//! derived by hand from its transfer function.
//!
//! G(s) = N(s)/D(s) with N = −s² + 4s + 5 = −(s − 5)(s + 1) and D = s²(s² + 8s + 10) (the
//! model file derives both). Dividing, D = −N (s² + 12s + 63) − (312s + 315), and
//! (312s + 315)/((s − 5)(s + 1)) = 312.5/(s − 5) − 0.5/(s + 1), so
//!
//!   F = D/N · z = −(z̈ + 12ż + 63z) + 312.5 ∫_t^∞ e^(−5(τ−t)) z(τ) dτ + 0.5 ∫_−∞^t e^(−(t−τ)) z(τ) dτ:
//!
//! the stable zero's part causal, the unstable zero's anti-causal (the only bounded solution of
//! ẏ − 5y = z). A constant part of z contributes D(0)/N(0) = 0, so only the motion counts.
//! The integrals are taken by composite Simpson on the motion, the rest in closed form.

/// The unstable zero and the stable one.
pub const ZEROS: [f64; 2] = [5.0, -1.0];

/// p₄(x) = x⁵ (126 − 420x + 540x² − 315x³ + 70x⁴) clamped, and its first two derivatives in x.
fn p4(x: f64) -> [f64; 3] {
    if x <= 0.0 {
        return [0.0; 3];
    }
    if x >= 1.0 {
        return [1.0, 0.0, 0.0];
    }
    [
        x.powi(5) * (126.0 - 420.0 * x + 540.0 * x * x - 315.0 * x.powi(3) + 70.0 * x.powi(4)),
        630.0 * x.powi(4) * (1.0 - x).powi(4),
        2520.0 * x.powi(3) * (1.0 - x).powi(3) * (1.0 - 2.0 * x),
    ]
}

fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, panels: usize) -> f64 {
    if b <= a {
        return 0.0;
    }
    let h = (b - a) / panels as f64;
    let mut s = f(a) + f(b);
    for k in 1..panels {
        s += f(a + k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

/// The exact bounded input F(t) for z_d = smoothstep(z0, z1, t0, tf, 4).
pub fn input(z0: f64, z1: f64, t0: f64, tf: f64, t: f64) -> f64 {
    let (span, rise) = (tf - t0, z1 - z0);
    // The motion m(t) = p₄((t − t0)/span), 0 before t0, 1 after tf.
    let m = |t: f64| p4((t - t0) / span)[0];
    let [v, d, dd] = p4((t - t0) / span);
    let derivative_part = dd / (span * span) + 12.0 * d / span + 63.0 * v;
    // ∫_t^∞ e^(−5(τ−t)) m dτ: the motion's part, then m = 1 from tf on.
    let from = t.max(t0);
    let anti = simpson(
        |tau| (-5.0 * (tau - t)).exp() * m(tau),
        from,
        tf.max(from),
        4000,
    ) + (-5.0 * (tf.max(t) - t)).exp() / 5.0;
    // ∫_−∞^t e^(−(t−τ)) m dτ: m = 0 before t0.
    let causal = simpson(|tau| (-(t - tau)).exp() * m(tau), t0, t.min(tf), 4000)
        + if t > tf { 1.0 - (-(t - tf)).exp() } else { 0.0 };
    rise * (-derivative_part + 312.5 * anti + 0.5 * causal)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Far from the motion the input rests at 0 (D(0) = 0: long before it the anti-causal
    /// part has decayed backward, long after it the causal part forward); it is linear in the
    /// rise and blind to the offset.
    #[test]
    fn it_rests_outside_the_window() {
        assert!(input(0.0, 1.0, 0.0, 2.0, -8.0).abs() < 1e-12);
        assert!(input(0.0, 1.0, 0.0, 2.0, 30.0).abs() < 1e-9);
        // Linear in the rise, blind to the offset.
        let a = input(0.0, 1.0, 0.0, 2.0, 0.7);
        let b = input(3.0, 5.0, 0.0, 2.0, 0.7);
        assert!((b - 2.0 * a).abs() < 1e-12 * a.abs().max(1.0));
    }
}
