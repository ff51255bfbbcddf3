//! Coefficient vectors: `c[j]` multiplies z^(j) (a linear differential operator in D = d/dt,
//! as the flat inverses of Eqs. 4.7 and 4.70–4.74 are) or s^j (a polynomial, as the
//! denominators of the transfer functions Eqs. 4.68, 4.69 are).

use crate::rational::Scalar;

/// a + b.
pub fn add<T: Scalar>(a: &[T], b: &[T]) -> Vec<T> {
    let n = a.len().max(b.len());
    (0..n)
        .map(|j| a.get(j).copied().unwrap_or(T::zero()) + b.get(j).copied().unwrap_or(T::zero()))
        .collect()
}

/// a − b.
pub fn sub<T: Scalar>(a: &[T], b: &[T]) -> Vec<T> {
    add(a, &scale(b, -T::one()))
}

/// c a.
pub fn scale<T: Scalar>(a: &[T], c: T) -> Vec<T> {
    a.iter().map(|x| c * *x).collect()
}

/// D^p a (s^p a): every coefficient moves up p places.
pub fn shift<T: Scalar>(a: &[T], p: usize) -> Vec<T> {
    let mut out = vec![T::zero(); p];
    out.extend_from_slice(a);
    out
}

/// a b.
pub fn mul<T: Scalar>(a: &[T], b: &[T]) -> Vec<T> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![T::zero(); a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] = out[i + j] + *x * *y;
        }
    }
    out
}

/// Without trailing zero coefficients (the zero polynomial becomes empty).
pub fn trim<T: Scalar>(a: &[T]) -> Vec<T> {
    let mut v = a.to_vec();
    while v.last().is_some_and(|x| *x == T::zero()) {
        v.pop();
    }
    v
}

/// Every coefficient rounded to f64.
pub fn to_f64s<T: Scalar>(a: &[T]) -> Vec<f64> {
    a.iter().map(|x| x.to_f64()).collect()
}

/// Σ_j c_j d[j + shift]: the operator applied to z, with `d[i]` = z^(i) (shift = 1 gives
/// the time derivative of the combination).
pub fn apply(c: &[f64], d: &[f64], shift: usize) -> f64 {
    c.iter().enumerate().map(|(j, cj)| cj * d[j + shift]).sum()
}

/// Σ_j c_j s^j (Horner).
pub fn at(c: &[f64], s: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, cj| acc * s + cj)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rational::Q;

    #[test]
    fn polynomial_arithmetic() {
        let q = Q::int;
        let (a, b) = ([q(1), q(2)], [q(3), q(0), q(1)]); // 1 + 2s, 3 + s²
        assert_eq!(add(&a, &b), [q(4), q(2), q(1)]);
        assert_eq!(sub(&a, &b), [q(-2), q(2), q(-1)]);
        assert_eq!(mul(&a, &b), [q(3), q(6), q(1), q(2)]);
        assert_eq!(shift(&a, 2), [q(0), q(0), q(1), q(2)]);
        assert_eq!(trim(&[q(1), q(0), q(0)]), [q(1)]);
        assert!(trim(&[q(0)]).is_empty());
        assert_eq!(at(&[3.0, 0.0, 1.0], 2.0), 7.0);
        // 3 z + z̈ at z = 2, ż = 5, z̈ = 7, z⃛ = 11; its derivative 3 ż + z⃛.
        assert_eq!(apply(&[3.0, 0.0, 1.0], &[2.0, 5.0, 7.0, 11.0], 0), 13.0);
        assert_eq!(apply(&[3.0, 0.0, 1.0], &[2.0, 5.0, 7.0, 11.0], 1), 26.0);
    }
}
