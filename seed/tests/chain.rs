//! The references of the undamped f-mass chain (`references::chain`) checked by independent
//! methods, f = 2 … 10 (the compiler itself is checked against them in models/tests):
//!
//! 1. the recursive elimination (Eqs. 4.70–4.74) against 1/G(s), exactly: the operator of F
//!    equals D_f(d/dt)/k^{f−1} coefficient by coefficient, D_f = det(M s² + K) by the
//!    bottom-up continuant, and both equal the closed form Σ_j C(f+j, 2j) k^{f−j} m^j s^{2j};
//!    for equal (Table 5) and for distinct masses and springs;
//! 2. the values in time at a few t, the statics at both ends, ẋ against a difference
//!    quotient of x;
//! 3. the equations of motion from the model's energies (M, K by polarization of T and V),
//!    exactly: every row of M ẍ + K x − e_f F vanishes as an operator on z_d;
//! 4. G(s) numerically (Gaussian elimination on M s² + K) at a few real s;
//! 5. a forward simulation: RK4 on M ẍ + K x = e_f F_analytic(t) from rest reproduces
//!    x_1 = z_d and the reference x_i, ẋ_i;
//! 6. the elimination in f64 against Eq. 4.74 for f = 2 by hand, Eq. 4.69, and the hand forms
//!    for f = 3, 4 of the module comment;
//! 7. the damped chain: the continuant against the closed form and Eq. 4.68, and a forward
//!    simulation with the analytic damped F.
//!
//! `cargo test -p servo-seed --test chain -- --nocapture` prints D_f and the errors.

#![allow(clippy::needless_range_loop)]

use servo_runtime::{Smoothstep, Trajectory};
use servo_seed::experiments::chain::{T_END, TABLE_5, reference, trajectory};
use servo_seed::poly;
use servo_seed::rational::Q;
use servo_seed::references::chain::*;

const FS: std::ops::RangeInclusive<usize> = 2..=10;

fn q(n: i128) -> Q {
    Q::int(n)
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1.0)
}

/// Distinct masses and springs, so that a swapped index shows: integers for any f, and
/// rationals (tenths) for small f.
fn distinct(f: usize, rational: bool) -> (Vec<Q>, Vec<Q>) {
    if rational {
        (
            (0..f).map(|i| Q::new(8 + 3 * i as i128, 10)).collect(),
            (0..f).map(|i| Q::new(60 - 7 * i as i128, 10)).collect(),
        )
    } else {
        (
            (0..f).map(|i| q(1 + (i as i128 * 2) % 3)).collect(),
            (0..f).map(|i| q(2 + (i as i128 * 5) % 6)).collect(),
        )
    }
}

fn polynomial_text(c: &[Q]) -> String {
    let mut terms = Vec::new();
    for (j, cj) in c.iter().enumerate().rev() {
        if cj.is_zero() {
            continue;
        }
        terms.push(match j {
            0 => format!("{cj}"),
            _ if *cj == q(1) => format!("s^{j}"),
            _ => format!("{cj} s^{j}"),
        });
    }
    terms.join(" + ")
}

#[test]
fn elimination_equals_one_over_g_exactly() {
    eprintln!("D_f(s) = det(M s² + K), m = 1, k = 5; G(s) = 5^(f−1) / D_f(s):");
    for f in FS {
        let (m, k) = (vec![TABLE_5.m; f], vec![TABLE_5.k; f]);
        let inv = elimination(&m, &k);
        let den = pole_polynomial(&m, &k);
        eprintln!("  D_{f} = {}", polynomial_text(&den));

        // Shapes: x_i of order 2(i − 1), F of order 2f (relative degree 2f), even powers only.
        for (i, xi) in inv.x.iter().enumerate() {
            assert_eq!(
                xi.len(),
                2 * i + 1,
                "f = {f}: x_{} has order {}",
                i + 1,
                2 * i
            );
            assert_eq!(xi[0], q(i as i128 + 1), "f = {f}: statics x_i = i z");
            assert_ne!(*xi.last().unwrap(), q(0));
        }
        assert_eq!(inv.force.len(), 2 * f + 1);
        assert_eq!(den.len(), 2 * f + 1, "deg D_f = 2f");
        for j in (1..=2 * f).step_by(2) {
            assert!(inv.force[j].is_zero() && den[j].is_zero(), "odd power {j}");
        }
        // Method 1 = method 2, coefficient by coefficient.
        assert_eq!(inv.force, force_from_transfer_function(&m, &k), "f = {f}");
        assert_eq!(zero_polynomial(&k), TABLE_5.k.pow(f as u32 - 1));
        // Both = the closed form; leading coefficient m^f / k^{f−1}, constant k.
        assert_eq!(
            den,
            closed_form(f, TABLE_5.m, TABLE_5.k),
            "f = {f}: closed form"
        );
        assert_eq!(
            inv.force[2 * f],
            TABLE_5.m.pow(f as u32) / TABLE_5.k.pow(f as u32 - 1)
        );
        assert_eq!(inv.force[0], TABLE_5.k);

        // Distinct parameters: integers for every f, tenths up to f = 6.
        for rational in [false, true] {
            if rational && f > 6 {
                continue;
            }
            let (m, k) = distinct(f, rational);
            let inv = elimination(&m, &k);
            assert_eq!(
                inv.force,
                force_from_transfer_function(&m, &k),
                "f = {f}, distinct (rational: {rational}) m = {m:?}, k = {k:?}"
            );
            // det M = Π m_i leads; det K = Π k_i (statics: F = k_1 z) ends.
            let den = pole_polynomial(&m, &k);
            assert_eq!(den[2 * f], m.iter().fold(q(1), |r, x| r * *x));
            assert_eq!(den[0], k.iter().fold(q(1), |r, x| r * *x));
        }
    }
    // Eq. 4.69 with distinct parameters: m1 m2 s⁴ + (m1 k2 + m2 k1 + m2 k2) s² + k1 k2.
    let (m1, m2, k1, k2) = (Q::new(13, 10), Q::new(7, 10), q(4), Q::new(13, 2));
    let den = pole_polynomial(&[m1, m2], &[k1, k2]);
    assert_eq!(
        den,
        [k1 * k2, q(0), m1 * k2 + m2 * k1 + m2 * k2, q(0), m1 * m2]
    );
}

#[test]
fn equations_of_motion_from_the_energies_hold_exactly() {
    for f in FS {
        for (m, k) in [
            (vec![TABLE_5.m; f], vec![TABLE_5.k; f]),
            distinct(f, false),
            distinct(f.min(6), true),
        ] {
            let f = m.len();
            let (mm, kk) = energies(&m, &k);
            // The model file's energies give M = diag(m_i) and the tridiagonal K.
            for r in 0..f {
                for c in 0..f {
                    let m_rc = if r == c { m[r] } else { q(0) };
                    let k_rc = if r == c {
                        k[r] + if r + 1 < f { k[r + 1] } else { q(0) }
                    } else if c == r + 1 {
                        -k[c]
                    } else if r == c + 1 {
                        -k[r]
                    } else {
                        q(0)
                    };
                    assert_eq!(mm[r][c], m_rc, "f = {f}: M[{r}][{c}]");
                    assert_eq!(kk[r][c], k_rc, "f = {f}: K[{r}][{c}]");
                }
            }
            let inv = elimination(&m, &k);
            for (r, row) in eom_residuals(&m, &k, &inv).iter().enumerate() {
                assert!(
                    poly::trim(row).is_empty(),
                    "f = {f}: row {} of M ẍ + K x − e_f F = {row:?}",
                    r + 1
                );
            }
            // The f64 recursion rounds the exact one.
            let mf: Vec<f64> = poly::to_f64s(&m);
            let kf: Vec<f64> = poly::to_f64s(&k);
            let inv64 = elimination(&mf, &kf);
            for (a, b) in inv64.force.iter().zip(poly::to_f64s(&inv.force)) {
                assert!(close(*a, b, 1e-13), "f = {f}: f64 {a} vs exact {b}");
            }
        }
    }
}

#[test]
fn values_in_time() {
    let ts = [0.0, 0.7, 2.9, 6.1, 7.5, 10.3, 13.8, 15.0];
    for f in FS {
        for s in [2 * f, 2 * f + 3] {
            let r = Reference::new(f, TABLE_5.m, TABLE_5.k, Smoothstep { s, ..trajectory(f) });
            // Method 2 in f64: F = D_f(d/dt) z_d / k^{f−1}.
            let den = poly::to_f64s(&pole_polynomial(&vec![TABLE_5.m; f], &vec![TABLE_5.k; f]));
            let scale = (TABLE_5.k.to_f64()).powi(f as i32 - 1);
            let mut f_max: f64 = 0.0;
            for &t in &ts {
                let d = r.derivatives(t);
                let a = r.at(t);
                let b = poly::apply(&den, &d, 0) / scale;
                assert!(
                    close(a.force, b, 1e-13),
                    "f = {f}, s = {s}, t = {t}: F = {} vs D_f(d/dt) z / k^(f−1) = {b}",
                    a.force
                );
                assert_eq!(a.x[0], d[0], "x_1 = z_d");
                assert_eq!(a.v[0], d[1], "ẋ_1 = ż_d");
                f_max = f_max.max(a.force.abs());
                // ẋ against a fourth-order central difference of x (checks the derivative
                // shift).
                if t > 0.0 && t < 15.0 {
                    let h = 1e-3;
                    let x = |dt: f64| r.at(t + dt).x;
                    let (p2, p1, m1, m2) = (x(2.0 * h), x(h), x(-h), x(-2.0 * h));
                    for i in 0..f {
                        let fd = (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * h);
                        assert!(
                            (fd - a.v[i]).abs() <= 1e-6 * (1.0 + a.v[i].abs()),
                            "f = {f}, t = {t}: ẋ_{} = {} vs difference {fd}",
                            i + 1,
                            a.v[i]
                        );
                    }
                }
            }
            // At rest at both ends: x_i = i z, ẋ = 0, F = k z (the wall spring holds the
            // whole chain: k (x_f − x_{f−1}) = k z).
            for (t, z) in [(0.0, r.traj.z0), (T_END, r.traj.z1)] {
                let a = r.at(t);
                for i in 0..f {
                    assert!(
                        close(a.x[i], (i + 1) as f64 * z, 1e-13),
                        "f = {f}, x_{}",
                        i + 1
                    );
                    assert_eq!(a.v[i], 0.0);
                }
                assert!(close(a.force, TABLE_5.k.to_f64() * z, 1e-13));
            }
            if s == 2 * f {
                // On a fine grid: the largest input and the largest x_f (≈ 2f at the end).
                let grid = (0..=1500).map(|n| r.at(n as f64 * 0.01));
                let (fm, xm) = grid.fold((0.0f64, 0.0f64), |(fm, xm), a| {
                    (fm.max(a.force.abs()), xm.max(a.x[f - 1].abs()))
                });
                eprintln!(
                    "f = {f:2}, s = {s:2}: max_t |F| = {fm:.6} N, max_t |x_f| = {xm:.6} m \
                     (sample times: {f_max:.6} N)"
                );
            }
        }
    }
}

#[test]
fn one_over_g_numerically() {
    for f in FS {
        for (m, k) in [(vec![TABLE_5.m; f], vec![TABLE_5.k; f]), distinct(f, false)] {
            let inv = elimination(&m, &k);
            let (mf, kf) = (poly::to_f64s(&m), poly::to_f64s(&k));
            let c = poly::to_f64s(&inv.force);
            for s in [0.0, 0.4, 1.1, 2.7, 5.0] {
                let g = transfer_function_at(&mf, &kf, s);
                assert!(
                    close(poly::at(&c, s), 1.0 / g, 1e-11),
                    "f = {f}, s = {s}: {} vs 1/G = {}",
                    poly::at(&c, s),
                    1.0 / g
                );
            }
        }
    }
}

/// RK4 on M ẍ = e_f F(t) − K x (M, K from the energies) with the analytic F, from rest.
#[test]
fn forward_simulation_reproduces_the_reference() {
    let h = 2e-3;
    let steps = (T_END / h).round() as usize;
    for f in FS {
        let r = reference(f);
        let (mm, kk) = energies(&vec![TABLE_5.m; f], &vec![TABLE_5.k; f]);
        let minv: Vec<f64> = (0..f).map(|i| 1.0 / mm[i][i].to_f64()).collect();
        let kk: Vec<Vec<f64>> = kk.iter().map(|row| poly::to_f64s(row)).collect();
        let rhs = |t: f64, y: &[f64]| -> Vec<f64> {
            // y = [x, v]
            let force = r.force_at(t);
            let mut out = vec![0.0; 2 * f];
            for i in 0..f {
                out[i] = y[f + i];
                let mut a = if i == f - 1 { force } else { 0.0 };
                for c in 0..f {
                    a -= kk[i][c] * y[c];
                }
                out[f + i] = minv[i] * a;
            }
            out
        };
        let mut y = vec![0.0; 2 * f];
        let (mut ex, mut ev) = (0.0f64, 0.0f64);
        for n in 0..steps {
            let t = n as f64 * h;
            let k1 = rhs(t, &y);
            let y2: Vec<f64> = (0..2 * f).map(|i| y[i] + 0.5 * h * k1[i]).collect();
            let k2 = rhs(t + 0.5 * h, &y2);
            let y3: Vec<f64> = (0..2 * f).map(|i| y[i] + 0.5 * h * k2[i]).collect();
            let k3 = rhs(t + 0.5 * h, &y3);
            let y4: Vec<f64> = (0..2 * f).map(|i| y[i] + h * k3[i]).collect();
            let k4 = rhs(t + h, &y4);
            for i in 0..2 * f {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            let a = r.at(t + h);
            for i in 0..f {
                ex = ex.max((y[i] - a.x[i]).abs());
                ev = ev.max((y[f + i] - a.v[i]).abs());
            }
        }
        eprintln!(
            "f = {f:2}: RK4 h = {h}: max |x − x_ref| = {ex:.2e} m, max |ẋ − ẋ_ref| = {ev:.2e} m/s"
        );
        // x reaches 2f m; RK4's error at h = 2e-3 is far below 1e-8 of it.
        assert!(ex <= 1e-8 && ev <= 1e-8, "f = {f}: {ex:e}, {ev:e}");
    }
}

// ---- the damped chain (d > 0, not flat: the reference for measuring orders) ---------------

#[test]
fn damped_pole_polynomial_closed_form_and_eq_4_68() {
    for f in FS {
        for (m, d, k) in [(q(1), q(1), q(5)), (q(2), Q::new(1, 2), q(3))] {
            let den = pole_polynomial_damped(&vec![m; f], &vec![d; f], &vec![k; f]);
            assert_eq!(
                den,
                closed_form_damped(f, m, d, k),
                "f = {f}, m = {m}, d = {d}, k = {k}"
            );
        }
        // d = 0 is the undamped D_f.
        let den0 = pole_polynomial_damped(&vec![TABLE_5.m; f], &vec![q(0); f], &vec![TABLE_5.k; f]);
        assert_eq!(
            den0,
            pole_polynomial(&vec![TABLE_5.m; f], &vec![TABLE_5.k; f])
        );
    }
    // Eq. 4.68 (read with a_3 s^3; see servo-model/tests/analysis_seed.rs).
    let (m1, m2, d1, d2, k1, k2) = (
        Q::new(13, 10),
        Q::new(7, 10),
        Q::new(1, 3),
        q(2),
        q(4),
        q(6),
    );
    let den = pole_polynomial_damped(&[m1, m2], &[d1, d2], &[k1, k2]);
    assert_eq!(
        den,
        [
            k1 * k2,
            d1 * k2 + d2 * k1,
            m1 * k2 + m2 * k1 + m2 * k2 + d1 * d2,
            m1 * d2 + m2 * d1 + m2 * d2,
            m1 * m2
        ]
    );
}

/// RK4 on M ẍ + D ẋ + K x = e_f F(t) with the analytic damped F from rest: x_1 = z_d.
#[test]
fn damped_forward_simulation_reproduces_z() {
    let (m, d, k) = (1.0, 1.0, 5.0);
    let h = 5e-3;
    let steps = (T_END / h).round() as usize;
    for f in 2..=5 {
        let traj = trajectory(f);
        let (_, kk) = energies(&vec![TABLE_5.m; f], &vec![TABLE_5.k; f]);
        let kk: Vec<Vec<f64>> = kk.iter().map(|row| poly::to_f64s(row)).collect(); // k T
        let rhs = |t: f64, y: &[f64]| -> Vec<f64> {
            let force = damped_force(f, m, d, k, &traj, t);
            let mut out = vec![0.0; 2 * f];
            for i in 0..f {
                out[i] = y[f + i];
                let mut acc = if i == f - 1 { force } else { 0.0 };
                for c in 0..f {
                    acc -= kk[i][c] * (y[c] + d / k * y[f + c]); // K x + (d/k) K ẋ
                }
                out[f + i] = acc / m;
            }
            out
        };
        let mut y = vec![0.0; 2 * f];
        let mut ez = 0.0f64;
        let mut zd = vec![0.0; 2];
        for n in 0..steps {
            let t = n as f64 * h;
            let k1 = rhs(t, &y);
            let y2: Vec<f64> = (0..2 * f).map(|i| y[i] + 0.5 * h * k1[i]).collect();
            let k2 = rhs(t + 0.5 * h, &y2);
            let y3: Vec<f64> = (0..2 * f).map(|i| y[i] + 0.5 * h * k2[i]).collect();
            let k3 = rhs(t + 0.5 * h, &y3);
            let y4: Vec<f64> = (0..2 * f).map(|i| y[i] + h * k3[i]).collect();
            let k4 = rhs(t + h, &y4);
            for i in 0..2 * f {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            traj.derivatives(t + h, &mut zd);
            ez = ez.max((y[0] - zd[0]).abs()).max((y[f] - zd[1]).abs());
        }
        // Not flat: at t_f the internal dynamics have not come to rest, F(t_f) ≠ k z_d(t_f).
        let f_end = damped_force(f, m, d, k, &traj, T_END);
        eprintln!(
            "damped f = {f}: RK4 h = {h}: max |x_1 − z_d|, |ẋ_1 − ż_d| = {ez:.2e}; F(15 s) − k z = {:.3e} N",
            f_end - k * traj.z1
        );
        assert!(ez <= 1e-9, "f = {f}: {ez:e}");
    }
}

#[test]
fn f64_elimination_matches_eq_4_74_the_hand_forms_and_the_transfer_function() {
    // Eq. 4.74 for f = 2 with distinct parameters (so that a swapped index shows):
    // F = m1 m2/k2 z⁗ + (k1 + k2) m2/k2 ẍ1 − k2 (x1 − x2), x2 from Eq. 4.71.
    let (m1, m2, k1, k2) = (1.3, 0.7, 4.0, 6.5);
    let inv = elimination(&[m1, m2], &[k1, k2]);
    let (x, force) = (inv.x, inv.force);
    for d in [[0.3, 0.0, -1.2, 0.0, 2.5], [1.7, 0.0, 0.4, 0.0, -0.9]] {
        let (z, zdd, z4) = (d[0], d[2], d[4]);
        let x2 = (m1 * zdd + (k1 + k2) * z) / k2; // Eq. 4.71
        assert!(
            close(poly::apply(&x[1], &d, 0), x2, 1e-14),
            "x2 against Eq. 4.71"
        );
        let eq_4_74 = m1 * m2 / k2 * z4 + (k1 + k2) * m2 / k2 * zdd - k2 * (z - x2);
        assert!(
            close(poly::apply(&force, &d, 0), eq_4_74, 1e-14),
            "F against Eq. 4.74"
        );
    }
    // k2 F is the denominator of Eq. 4.69: m1 m2 s⁴ + (m1 k2 + m2 k1 + m2 k2) s² + k1 k2.
    let den = [k1 * k2, m1 * k2 + m2 * k1 + m2 * k2, m1 * m2];
    for j in 0..3 {
        assert!(
            close(k2 * force[2 * j], den[j], 1e-14),
            "Eq. 4.69, s^{}",
            2 * j
        );
    }

    // Equal parameters (Table 5): the hand forms of the module comment.
    let (m, k) = (TABLE_5.m.to_f64(), TABLE_5.k.to_f64());
    let a = m / k;
    let inv = elimination_equal(2, m, k);
    let (x, force) = (inv.x, inv.force);
    assert_eq!(x[1].len(), 3);
    assert!(close(x[1][0], 2.0, 1e-15) && x[1][1] == 0.0 && close(x[1][2], a, 1e-15));
    let hand_f2 = [k * k, 3.0 * k * m, m * m]; // (m² s⁴ + 3km s² + k²) / k
    for j in 0..3 {
        assert!(
            close(force[2 * j], hand_f2[j] / k, 1e-15),
            "f = 2, s^{}",
            2 * j
        );
    }
    let hand_last = [
        vec![3.0, 4.0 * a, a * a],
        vec![4.0, 10.0 * a, 6.0 * a * a, a * a * a],
    ];
    for (f, last) in [(3usize, &hand_last[0]), (4, &hand_last[1])] {
        let inv = elimination_equal(f, m, k);
        let (x, force) = (inv.x, inv.force);
        assert_eq!(x[f - 1].len(), 2 * last.len() - 1);
        for j in 0..last.len() {
            assert!(
                close(x[f - 1][2 * j], last[j], 1e-14),
                "f = {f}: x_f, s^{}",
                2 * j
            );
        }
        assert_eq!(
            force.len(),
            2 * f + 1,
            "F has z … z^(2f): relative degree 2f"
        );
        for j in 0..=f {
            let hand = k * binomial((f + j) as u64, 2 * j as u64) as f64 * a.powi(j as i32);
            assert!(close(force[2 * j], hand, 1e-14), "f = {f}: F, s^{}", 2 * j);
        }
        // Statics: x_i = i z (mass 2 travels twice the distance of mass 1, Fig. 13).
        for (i, xi) in x.iter().enumerate() {
            assert!(close(xi[0], (i + 1) as f64, 1e-14));
        }
    }

    // F = G(s)⁻¹ z: the coefficient polynomial of F at s equals 1/G(s), for equal and for
    // distinct parameters.
    for f in 2..=4 {
        let distinct_m: Vec<f64> = (0..f).map(|i| 0.8 + 0.3 * i as f64).collect();
        let distinct_k: Vec<f64> = (0..f).map(|i| 6.0 - 0.7 * i as f64).collect();
        for (m, k) in [(vec![m; f], vec![k; f]), (distinct_m, distinct_k)] {
            let force = elimination(&m, &k).force;
            for s in [0.0, 0.4, 1.1, 2.7] {
                let g = transfer_function_at(&m, &k, s);
                assert!(
                    close(poly::at(&force, s), 1.0 / g, 1e-12),
                    "f = {f}, s = {s}: {} vs 1/G = {}",
                    poly::at(&force, s),
                    1.0 / g
                );
            }
        }
    }
}
