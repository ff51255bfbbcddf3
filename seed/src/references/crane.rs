//! The planar overhead crane (`models/crane.servo`, and the same crane in minimal
//! coordinates, `models/large/crane_minimal.servo`): beyond the seed's linear examples, a nonlinear
//! constrained model that is differentially flat with respect to the load position, so its
//! inverse is a formula. Derived here by hand, independently of the compiler.
//!
//! ## The model
//!
//! A trolley of mass mc at xc, driven by F1; a winch of inertia J winding the rope length l,
//! driven by F2; a load of mass mL at (xL, yL) (y upwards) on the rope:
//!   T = mc/2 ẋc² + J/2 l̇² + mL/2 (ẋL² + ẏL²),  V = mL g yL,
//!   c = (xL − xc)² + yL² − l² = 0,  ∇c = (−2(xL − xc), −2l, 2(xL − xc), 2yL),
//! and Lagrange's equations with the multiplier λ (the term ∇c λ) are
//!   mc ẍc = F1 − 2(xL − xc) λ,   J l̈ = F2 − 2 l λ,
//!   mL ẍL = 2(xL − xc) λ,        mL ÿL = −mL g + 2 yL λ.
//!
//! ## The flat inverse
//!
//! With the outputs xL = zx(t), yL = zy(t), the load's two equations give the rope force and
//! the trolley's offset from the load:
//!   2λ = mL (z̈y + g) / zy,   q := xL − xc = mL z̈x / (2λ) = z̈x zy / (z̈y + g),
//! so xc = zx − q and l = √(q² + zy²) (the positive root: the load hangs below the trolley,
//! zy < 0). The actuated equations then give the inputs:
//!   F1 = mc ẍc + 2 q λ = mc (z̈x − q̈) + mL z̈x,
//!   F2 = J l̈ + 2 l λ = J l̈ + l mL (z̈y + g) / zy.
//! q̈ and l̈ need z up to its fourth derivative: with N = z̈x zy, D = z̈y + g (q = N/D),
//!   N' = z⃛x zy + z̈x ży,   N'' = zx⁽⁴⁾ zy + 2 z⃛x ży + z̈x z̈y,   D' = z⃛y,   D'' = zy⁽⁴⁾,
//!   q' = (N' − q D')/D,   q'' = (N'' − 2 q' D' − q D'')/D,
//! and with S = l² = q² + zy²,
//!   S' = 2 q q' + 2 zy ży,   S'' = 2 q'² + 2 q q'' + 2 ży² + 2 zy z̈y,
//!   l' = S'/(2l),   l'' = (S'' − 2 l'²)/(2l).
//! At rest (z̈ = 0) the rope hangs vertical, xc = zx, l = −zy, λ = mL g/(2 zy), F1 = 0 and
//! F2 = 2 l λ = mL g l / zy: with zy = −4, l = 4, mL = 2, F2 = −19.62 N.

/// The crane's parameters (the defaults of `models/crane.servo`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameters {
    /// The trolley's mass mc (kg).
    pub mc: f64,
    /// The winch's inertia J (kg, per unit of rope length).
    pub j: f64,
    /// The load's mass mL (kg).
    pub ml: f64,
    /// Gravity g (m/s²).
    pub g: f64,
}

/// The crane's state and inputs on the flat inverse at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inverse {
    /// Trolley position xc.
    pub xc: f64,
    /// Rope length l.
    pub l: f64,
    /// Trolley velocity ẋc.
    pub vxc: f64,
    /// Rope speed l̇.
    pub vl: f64,
    /// The multiplier λ of the rope constraint c = (xL − xc)² + yL² − l² (the term ∇c λ in
    /// the equations of motion; the rope force is 2 l |λ|).
    pub lambda: f64,
    /// Trolley force F1.
    pub f1: f64,
    /// Winch force F2.
    pub f2: f64,
}

/// The flat inverse from `zx` = [zx, żx, …, zx⁽⁴⁾] and `zy` likewise (zy < 0 and
/// z̈y > −g: the load below the trolley, the rope taut).
pub fn flat_inverse(p: &Parameters, zx: &[f64; 5], zy: &[f64; 5]) -> Inverse {
    let (n, n1, n2) = (
        zx[2] * zy[0],
        zx[3] * zy[0] + zx[2] * zy[1],
        zx[4] * zy[0] + 2.0 * zx[3] * zy[1] + zx[2] * zy[2],
    );
    let (d, d1, d2) = (zy[2] + p.g, zy[3], zy[4]);
    let q = n / d;
    let q1 = (n1 - q * d1) / d;
    let q2 = (n2 - 2.0 * q1 * d1 - q * d2) / d;
    let s = q * q + zy[0] * zy[0];
    let s1 = 2.0 * q * q1 + 2.0 * zy[0] * zy[1];
    let s2 = 2.0 * q1 * q1 + 2.0 * q * q2 + 2.0 * zy[1] * zy[1] + 2.0 * zy[0] * zy[2];
    let l = s.sqrt();
    let l1 = s1 / (2.0 * l);
    let l2 = (s2 - 2.0 * l1 * l1) / (2.0 * l);
    let lambda = p.ml * (zy[2] + p.g) / (2.0 * zy[0]);
    Inverse {
        xc: zx[0] - q,
        l,
        vxc: zx[1] - q1,
        vl: l1,
        lambda,
        f1: p.mc * (zx[2] - q2) + p.ml * zx[2],
        f2: p.j * l2 + 2.0 * l * lambda,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: Parameters = Parameters {
        mc: 10.0,
        j: 1.0,
        ml: 2.0,
        g: 9.81,
    };

    /// z(t) = a polynomial jet at t: [z, ż, …, z⁽⁴⁾] of Σ c_k t^k.
    fn jet(c: &[f64], t: f64) -> [f64; 5] {
        let mut out = [0.0; 5];
        for (j, o) in out.iter_mut().enumerate() {
            for (k, ck) in c.iter().enumerate().skip(j) {
                let falling: f64 = (0..j).map(|i| (k - i) as f64).product();
                *o += ck * falling * t.powi((k - j) as i32);
            }
        }
        out
    }

    #[test]
    fn at_rest_the_rope_hangs_vertical() {
        let inv = flat_inverse(&P, &[0.3, 0.0, 0.0, 0.0, 0.0], &[-4.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!((inv.xc, inv.l, inv.vxc, inv.vl), (0.3, 4.0, 0.0, 0.0));
        assert!((inv.lambda + 2.0 * 9.81 / 8.0).abs() < 1e-15);
        assert_eq!(inv.f1, 0.0);
        assert!((inv.f2 + 19.62).abs() < 1e-13, "{}", inv.f2);
    }

    /// Along a smooth motion, the inverse satisfies the four equations of motion and the rope
    /// constraint, with the derivatives of xc and l taken by central differences of the
    /// inverse itself (a second, numerical derivation).
    #[test]
    fn the_inverse_satisfies_the_equations_of_motion() {
        let cx = [0.1, 0.2, -0.05, 0.03, -0.004, 0.0002];
        let cy = [-4.0, 0.1, 0.02, -0.01, 0.001];
        for &t in &[0.3, 1.1, 2.0] {
            let (zx, zy) = (jet(&cx, t), jet(&cy, t));
            let inv = flat_inverse(&P, &zx, &zy);
            let h = 1e-3;
            let at = |s: f64| flat_inverse(&P, &jet(&cx, s), &jet(&cy, s));
            let (a, b) = (at(t - h), at(t + h));
            let xc_dd = (b.xc - 2.0 * inv.xc + a.xc) / (h * h);
            let l_dd = (b.l - 2.0 * inv.l + a.l) / (h * h);
            let vxc = (b.xc - a.xc) / (2.0 * h);
            let vl = (b.l - a.l) / (2.0 * h);
            assert!((vxc - inv.vxc).abs() < 1e-6, "ẋc {vxc} vs {}", inv.vxc);
            assert!((vl - inv.vl).abs() < 1e-6, "l̇ {vl} vs {}", inv.vl);
            let q = zx[0] - inv.xc;
            let c = q * q + zy[0] * zy[0] - inv.l * inv.l;
            assert!(c.abs() < 1e-12, "constraint {c}");
            let eq = [
                P.mc * xc_dd - (inv.f1 - 2.0 * q * inv.lambda),
                P.j * l_dd - (inv.f2 - 2.0 * inv.l * inv.lambda),
                P.ml * zx[2] - 2.0 * q * inv.lambda,
                P.ml * zy[2] - (-P.ml * P.g + 2.0 * zy[0] * inv.lambda),
            ];
            for (i, e) in eq.iter().enumerate() {
                assert!(e.abs() < 1e-5, "equation {i} at t = {t}: {e}");
            }
        }
    }
}
