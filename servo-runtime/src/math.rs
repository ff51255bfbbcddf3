//! The elementary functions generated code calls, through libm so they exist without `std`.

/// `sin x`.
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// `cos x`.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// `(sin x, cos x)` with one argument reduction: to the bit the values of [`sin`] and
/// [`cos`] (the same kernels on the same reduced argument), for code that needs both.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// `tan x`.
#[inline]
pub fn tan(x: f64) -> f64 {
    libm::tan(x)
}

/// `eˣ`.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// `ln x`.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// `√x`.
#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

/// `|x|`.
#[inline]
pub fn abs(x: f64) -> f64 {
    libm::fabs(x)
}

/// `xʸ`.
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// `xⁿ` for an integer n, by repeated squaring (exact for the small powers models use).
#[inline]
pub fn powi(x: f64, n: i32) -> f64 {
    let mut base = if n < 0 { 1.0 / x } else { x };
    let mut e = n.unsigned_abs();
    let mut acc = 1.0;
    while e > 0 {
        if e & 1 == 1 {
            acc *= base;
        }
        base *= base;
        e >>= 1;
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_is_sin_and_cos_to_the_bit() {
        // Every branch of the kernels: tiny arguments (both thresholds), |x| ≤ π/4, the
        // medium and large argument reductions, the quadrants, signed zeros, non-finite.
        let mut xs = vec![
            0.0,
            -0.0,
            1e-300,
            2f64.powi(-27),
            1.1 * 2f64.powi(-27),
            2f64.powi(-26),
            0.785,
            core::f64::consts::FRAC_PI_4,
            1.0,
            3.0,
            -7.5,
            1e5,
            1e22,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut seed: u64 = 3;
        for _ in 0..20_000 {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            // Magnitudes from 2^-40 to 2^40, both signs.
            let unit = (seed >> 11) as f64 / (1u64 << 53) as f64;
            let exponent = ((seed >> 3) % 81) as i32 - 40;
            let sign = if seed & 1 == 1 { -1.0 } else { 1.0 };
            xs.push(sign * (1.0 + unit) * 2f64.powi(exponent));
        }
        for x in xs {
            let (s, c) = sin_cos(x);
            assert_eq!(s.to_bits(), sin(x).to_bits(), "sin({x:e})");
            assert_eq!(c.to_bits(), cos(x).to_bits(), "cos({x:e})");
        }
    }
}
