//! The zeros of the linearization (the zero-dynamics eigenvalues, seed Sect. 3.1), their
//! certification, and the classification of a non-minimum-phase model.
//!
//! Zeros are the roots of the zero polynomial ([`super::linearize`]); a root whose real
//! part's sign is within rounding error is flagged, so "minimum phase" is never decided on
//! noise. With relative degree 2 in every output the zero dynamics is a plain eigenproblem
//! of the linearization instead, accurate where the roots of a degree-126 polynomial (the
//! 64-mass collocated chain) are not.

use std::collections::HashMap;

use nalgebra::DMatrix;
use servo_cas::{Cas, ExprId, Symbol};

use crate::mechanics::applied_forces;
use crate::model::Model;

/// The eigenvalues of `m` as (re, im), by a Schur decomposition with an iteration limit:
/// NaN where it does not converge or `m` is not finite. (`complex_eigenvalues` iterates
/// without a limit and never returned on a zero-dynamics matrix found by the random-model
/// generator, tests/random_model_regressions.rs.)
fn eigenvalues(m: DMatrix<f64>) -> Vec<[f64; 2]> {
    let n = m.nrows();
    if m.iter().any(|x| !x.is_finite()) {
        return vec![[f64::NAN, f64::NAN]; n];
    }
    match nalgebra::linalg::Schur::try_new(m, f64::EPSILON, 100 * n.max(1) + 1000) {
        Some(schur) => schur
            .complex_eigenvalues()
            .iter()
            .map(|z| [z.re, z.im])
            .collect(),
        None => vec![[f64::NAN, f64::NAN]; n],
    }
}

/// Roots of `Σ c_k s^k` by the eigenvalues of the companion matrix, sorted.
pub(super) fn polynomial_roots(coeffs: &[f64]) -> Vec<[f64; 2]> {
    let mut c = coeffs.to_vec();
    while c.last().is_some_and(|x| *x == 0.0) {
        c.pop();
    }
    if c.iter().any(|x| !x.is_finite()) {
        return Vec::new();
    }
    let deg = c.len().saturating_sub(1);
    if deg == 0 {
        return Vec::new();
    }
    let lead = c[deg];
    let mut comp = DMatrix::zeros(deg, deg);
    for i in 1..deg {
        comp[(i, i - 1)] = 1.0;
    }
    for i in 0..deg {
        comp[(i, deg - 1)] = -c[i] / lead;
    }
    let mut roots = eigenvalues(comp);
    roots.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    roots
}

/// A zero counts as in the open left half-plane when Re z < −MARGIN (1 + |z|).
pub const MARGIN: f64 = 1e-9;

/// The roots whose real part's sign is in doubt, with the error estimate. With δ the
/// residual |p(z)| (at least its rounding level ε Σ|c_k||z|^k) and t_m the Taylor
/// coefficients of p at z, some root of p lies within (C(n, m) δ / |t_m|)^(1/m) of z for
/// every m = 1 … n (t_m / t_0 is an elementary symmetric function of the reciprocal
/// distances h_i, so |t_m / t_0| ≤ C(n, m) / min|h_i|^m); the smallest is the estimate.
/// Companion-matrix roots of a polynomial with clustered roots can be off by far more than
/// the coefficients' rounding suggests, and this sees it.
pub(super) fn roots_with_uncertain_sign(
    coeffs: &[f64],
    roots: &[[f64; 2]],
) -> Vec<([f64; 2], f64)> {
    use nalgebra::Complex;
    let n = coeffs.len().saturating_sub(1);
    let eps = 4.0 * f64::EPSILON * coeffs.len() as f64;
    let mut out = Vec::new();
    for r in roots {
        let z = Complex::new(r[0], r[1]);
        let floor = eps
            * coeffs
                .iter()
                .rev()
                .fold(0.0, |acc, c| acc * z.norm() + c.abs());
        // Taylor coefficients at z by repeated synthetic division (highest degree first):
        // pass m leaves t_m in the last live slot.
        let mut t: Vec<Complex<f64>> = coeffs.iter().rev().map(|c| Complex::new(*c, 0.0)).collect();
        let mut delta = floor;
        let mut error = f64::INFINITY;
        for m in 0..coeffs.len() {
            let len = t.len() - m;
            for i in 1..len {
                let prev = t[i - 1];
                t[i] += prev * z;
            }
            let tm = t[len - 1].norm();
            if m == 0 {
                delta = delta.max(tm);
            } else if tm > 0.0 {
                error = error.min((binomial(n, m) * delta / tm).powf(1.0 / m as f64));
            }
        }
        // The verdict compares Re z with −τ (`minimum_phase`), so that is the distance
        // the error must stay under.
        let tau = MARGIN * (1.0 + z.norm());
        // (NaN errors count as uncertain.)
        if error.is_nan() || error >= (r[0] + tau).abs() {
            out.push((*r, error));
        }
    }
    out
}

fn binomial(n: usize, m: usize) -> f64 {
    (0..m).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The zero dynamics' eigenvalues when every output has relative degree 2 at the point
/// `env`: no constraints and no first-order states, outputs z = h(y) as many as inputs,
/// and P = C M⁻¹ B invertible (C = ∂h/∂y, B = ∂f/∂u). Holding z = 0 gives
/// u = P⁻¹ C M⁻¹ (K y + D ẏ) and ÿ = −Π M⁻¹ (K y + D ẏ) with Π = I − M⁻¹ B P⁻¹ C, on
/// y = N η with N an orthonormal basis of ker C: η̈ = −Nᵀ Π M⁻¹ (K N η + D N η̇), where
/// K = −∂f/∂y and D = −∂f/∂ẏ. `None` where this does not apply.
pub(super) fn zero_dynamics_relative_degree_two(
    model: &Model,
    cas: &mut Cas,
    env: &HashMap<Symbol, f64>,
) -> Option<Vec<[f64; 2]>> {
    let (n, m) = (model.coordinates().len(), model.inputs().len());
    if !model.constraints().is_empty()
        || !model.states().is_empty()
        || m == 0
        || model.outputs().len() != m
        || m >= n
    {
        return None;
    }
    let mut env = env.clone();
    for v in model.velocities() {
        env.insert(*v, 0.0);
    }
    env.insert(model.time(), 0.0);
    for u in model.inputs() {
        env.entry(*u).or_insert(0.0);
    }
    let value = |cas: &mut Cas, e: ExprId| cas.eval(e, &env).ok().filter(|v| v.is_finite());
    let total = applied_forces(model, cas, &[]);
    let (mut mass, mut k, mut d) = (
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
    );
    let mut b = DMatrix::zeros(n, m);
    let mut c = DMatrix::zeros(m, n);
    for i in 0..n {
        for j in 0..n {
            mass[(i, j)] = value(cas, model.mass_matrix().get(i, j))?;
            let dy = cas.diff(total[i], model.coordinates()[j]);
            k[(i, j)] = -value(cas, dy)?;
            let dv = cas.diff(total[i], model.velocities()[j]);
            d[(i, j)] = -value(cas, dv)?;
        }
        for (l, u) in model.inputs().iter().enumerate() {
            let du = cas.diff(total[i], *u);
            b[(i, l)] = value(cas, du)?;
        }
    }
    for (o, out) in model.outputs().iter().enumerate() {
        // Outputs of velocities or inputs are not of this kind.
        let others = model.velocities().iter().chain(model.inputs());
        for s in others {
            if cas.depends_on(out.expr, *s) {
                return None;
            }
        }
        for j in 0..n {
            let dy = cas.diff(out.expr, model.coordinates()[j]);
            c[(o, j)] = value(cas, dy)?;
        }
    }
    let minv = mass.try_inverse()?;
    let p = &c * &minv * &b;
    let svd = p.clone().svd(false, false);
    let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
    // Singular relative to its factors too: a P that cancels to rounding noise (a tip at
    // the centre of percussion, P = 0 at the point) has no inverse but noise, whose
    // "zero" would be an infinite one of the size 1/ε.
    let factors = c.norm() * minv.norm() * b.norm();
    if smin.is_nan() || smin <= 1e-10 * smax || smin <= 1e-10 * factors {
        return None;
    }
    let pinv = p.try_inverse()?;
    let pi = DMatrix::identity(n, n) - &minv * &b * pinv * &c;
    // ker C: the right singular vectors beyond rank m.
    let full = c.clone().svd(false, true);
    let vt = full.v_t?;
    let mut order: Vec<usize> = (0..full.singular_values.len()).collect();
    order.sort_by(|a, b| full.singular_values[*b].total_cmp(&full.singular_values[*a]));
    // Complete the row space of C to an orthonormal basis of R^n; its complement is ker C.
    let mut basis = DMatrix::zeros(n, n);
    for (r, &i) in order.iter().enumerate().take(m) {
        basis.set_column(r, &vt.row(i).transpose());
    }
    let mut filled = m;
    for e in 0..n {
        if filled == n {
            break;
        }
        let mut v = nalgebra::DVector::zeros(n);
        v[e] = 1.0;
        for q in 0..filled {
            let col = basis.column(q).clone_owned();
            let dot = col.dot(&v);
            v -= col * dot;
        }
        let norm = v.norm();
        if norm > 1e-8 {
            basis.set_column(filled, &(v / norm));
            filled += 1;
        }
    }
    let kernel = basis.columns(m, n - m).clone_owned();
    let a = kernel.transpose() * &pi * &minv;
    let (kz, dz) = (&a * &k * &kernel, &a * &d * &kernel);
    let r = n - m;
    let mut z = DMatrix::zeros(2 * r, 2 * r);
    for i in 0..r {
        z[(i, r + i)] = 1.0;
        for j in 0..r {
            z[(r + i, j)] = -kz[(i, j)];
            z[(r + i, r + j)] = -dz[(i, j)];
        }
    }
    let mut roots = eigenvalues(z);
    roots.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    Some(roots)
}

/// Whether a zero is in the open left half-plane: Re z < −[`MARGIN`] (1 + |z|).
pub fn is_stable(z: [f64; 2]) -> bool {
    z[0] < -MARGIN * (1.0 + z[0].hypot(z[1]))
}

/// Whether a zero is in the open right half-plane: Re z > [`MARGIN`] (1 + |z|).
pub fn is_unstable(z: [f64; 2]) -> bool {
    z[0] > MARGIN * (1.0 + z[0].hypot(z[1]))
}

/// Whether a zero is on the imaginary axis within the tolerance: |Re z| ≤ [`MARGIN`] (1 + |z|)
/// (false for NaN).
pub fn is_on_axis(z: [f64; 2]) -> bool {
    z[0].abs() <= MARGIN * (1.0 + z[0].hypot(z[1]))
}

/// Why a model is not minimum phase: its zeros in the closed right half-plane, split into
/// those with Re z > MARGIN (1 + |z|) (the zero dynamics grows exponentially: the inverse
/// model cannot be integrated forward in time) and those on the imaginary axis within that
/// tolerance (only marginally stable). Both are empty unless `minimum_phase == Some(false)`:
/// nothing is claimed where the analysis left minimum phase undecided.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NonMinimumPhase {
    /// Zeros with positive real part, `[re, im]`, in the analysis' order.
    pub unstable: Vec<[f64; 2]>,
    /// Zeros on the imaginary axis (within the tolerance), slowest first.
    pub marginal: Vec<[f64; 2]>,
}

impl NonMinimumPhase {
    /// The zeros outside the open left half-plane, where the analysis found the outputs not
    /// minimum phase (`minimum_phase == Some(false)`).
    pub fn classify(zeros: &[[f64; 2]], minimum_phase: Option<bool>) -> NonMinimumPhase {
        let mut out = NonMinimumPhase::default();
        if minimum_phase != Some(false) {
            return out;
        }
        for z in zeros {
            if is_unstable(*z) {
                out.unstable.push(*z);
            } else if is_on_axis(*z) {
                out.marginal.push(*z);
            }
        }
        // Slowest first (and −ω before +ω, so conjugates stay adjacent): the real part of
        // these is rounding noise, which orders the analysis' list at random.
        out.marginal.sort_by(|a, b| {
            a[1].abs()
                .total_cmp(&b[1].abs())
                .then(a[1].total_cmp(&b[1]))
        });
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Coefficients (lowest degree first) of Π (s − r).
    fn poly(roots: &[f64]) -> Vec<f64> {
        let mut c = vec![1.0];
        for r in roots {
            let mut next = vec![0.0; c.len() + 1];
            for (k, a) in c.iter().enumerate() {
                next[k + 1] += a;
                next[k] -= a * r;
            }
            c = next;
        }
        c
    }

    #[test]
    fn well_separated_roots_have_a_certain_sign() {
        let c = poly(&[-1.0, -2.0, 3.0]);
        let roots = polynomial_roots(&c);
        assert!(
            roots_with_uncertain_sign(&c, &roots).is_empty(),
            "{roots:?}"
        );
    }

    #[test]
    fn a_root_within_rounding_of_the_axis_is_uncertain() {
        // (s + 1e-3)^8: rounding moves the octuple root by about (1e-15)^(1/8) ≈ 4e-3, more
        // than its distance from the axis, and some computed roots land in the right
        // half-plane. Each of those must be flagged; a computed root farther left than its
        // error is not (the true root −1e-3 is indeed stable).
        let c = poly(&[-1e-3; 8]);
        let roots = polynomial_roots(&c);
        assert!(roots.iter().any(|r| r[0] > 0.0), "{roots:?}");
        let uncertain = roots_with_uncertain_sign(&c, &roots);
        for r in roots.iter().filter(|r| r[0] > -1e-3) {
            assert!(
                uncertain.iter().any(|(u, _)| u == r),
                "{r:?} in {uncertain:?}"
            );
        }
        for (r, e) in &uncertain {
            assert!(*e > 1e-3 && *e < 1e-2, "{r:?}: {e}");
        }
        // On the axis exactly (s² + 5) the verdict is certain: marginal, not stable.
        let c = [5.0, 0.0, 1.0];
        let roots = polynomial_roots(&c);
        assert!(
            roots_with_uncertain_sign(&c, &roots).is_empty(),
            "{roots:?}"
        );
        // A clustered (Wilkinson-like) set far from the axis stays certain in sign even
        // where the individual roots are inaccurate.
        let cluster: Vec<f64> = (1..=12).map(|k| -(k as f64)).collect();
        let c = poly(&cluster);
        let roots = polynomial_roots(&c);
        assert!(roots.iter().all(|r| r[0] < 0.0));
        assert!(roots_with_uncertain_sign(&c, &roots).is_empty());
    }
}
