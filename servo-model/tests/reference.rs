//! Reference expressions (`--traj z=EXPR`) against derivatives by hand: a sine, smoothsteps
//! alone and summed (bit for bit the runtime's), a product by the product rule, and every bad
//! reference a clear error.

use servo_model::ExpressionReference;
use servo_runtime::{Smoothstep, Trajectory};

fn derivatives(text: &str, order: usize, t: f64) -> Vec<f64> {
    let r = ExpressionReference::compile(text, order).unwrap_or_else(|e| panic!("{text}: {e}"));
    let mut out = vec![0.0; order + 1];
    r.derivatives(t, &mut out);
    out
}

/// d^j/dt^j 0.2 sin(2πt) = 0.2 (2π)^j sin(2πt + jπ/2).
#[test]
fn a_sine_has_its_derivatives() {
    let w = 2.0 * std::f64::consts::PI;
    for t in [0.0, 0.13, 0.71, 2.4] {
        let d = derivatives("0.2*sin(2*pi*t)", 4, t);
        for (j, v) in d.iter().enumerate() {
            let exact =
                0.2 * w.powi(j as i32) * (w * t + j as f64 * std::f64::consts::FRAC_PI_2).sin();
            assert!(
                (v - exact).abs() <= 1e-12 * (1.0 + exact.abs()),
                "t = {t}, j = {j}: {v} vs {exact}"
            );
        }
    }
}

/// A smoothstep alone is the runtime's, bit for bit, and a sum of two (a motion out and back)
/// is the sum of theirs.
#[test]
fn smoothsteps_are_the_runtimes() {
    let a = Smoothstep::new(0.0, 1.0, 0.0, 2.0, 4).unwrap();
    let b = Smoothstep::new(0.0, -1.0, 5.0, 7.0, 4).unwrap();
    for t in [-1.0, 0.0, 0.5, 1.7, 3.0, 5.5, 6.9, 8.0] {
        let (mut da, mut db) = ([0.0; 5], [0.0; 5]);
        a.derivatives(t, &mut da);
        b.derivatives(t, &mut db);
        let alone = derivatives("smoothstep(0,1,0,2,4)", 4, t);
        for j in 0..5 {
            assert_eq!(alone[j].to_bits(), da[j].to_bits(), "t = {t}, j = {j}");
        }
        let sum = derivatives("smoothstep(0,1,0,2,4) + smoothstep(0,-1,5,7,4)", 4, t);
        for j in 0..5 {
            assert!(
                (sum[j] - (da[j] + db[j])).abs() <= 1e-15 * (1.0 + da[j].abs() + db[j].abs()),
                "t = {t}, j = {j}"
            );
        }
    }
}

/// (t² σ)' = 2tσ + t²σ', (t² σ)'' = 2σ + 4tσ' + t²σ'' with σ a smoothstep.
#[test]
fn a_product_follows_the_product_rule() {
    let s = Smoothstep::new(0.0, 1.0, 0.0, 2.0, 3).unwrap();
    for t in [0.3, 1.0, 1.6] {
        let mut sd = [0.0; 3];
        s.derivatives(t, &mut sd);
        let d = derivatives("t^2*smoothstep(0,1,0,2,3)", 2, t);
        let exact = [
            t * t * sd[0],
            2.0 * t * sd[0] + t * t * sd[1],
            2.0 * sd[0] + 4.0 * t * sd[1] + t * t * sd[2],
        ];
        for j in 0..3 {
            assert!(
                (d[j] - exact[j]).abs() <= 1e-13 * (1.0 + exact[j].abs()),
                "t = {t}, j = {j}: {} vs {}",
                d[j],
                exact[j]
            );
        }
    }
    // Orders past the compiled one are NaN, not a guess.
    let r = ExpressionReference::compile("t", 1).unwrap();
    let mut out = [0.0; 3];
    r.derivatives(2.0, &mut out);
    assert_eq!(&out[..2], &[2.0, 1.0]);
    assert!(out[2].is_nan());
}

#[test]
fn bad_references_are_clear_errors() {
    for (text, expected) in [
        ("0.2*sin(2*pi*", "is never closed"),
        ("0.2*sin(2*pi*t) +", "expected an expression"),
        ("x + t", "unknown name `x`"),
        ("smoothstep(0,1,0,2)", "smoothstep takes 5 arguments"),
        ("smoothstep(0,1,t,2,4)", "constants"),
        ("smoothstep(0,1,0,2,2.5)", "must be an integer"),
        ("smoothstep(0,1,2,0,4)", "tf > t0"),
        ("foo(t)", "unknown function `foo`"),
        ("sum(i in 1..=3, t)", "`sum(...)` is not available"),
        ("der(t)", "unknown function `der`"),
    ] {
        let e = ExpressionReference::compile(text, 2).expect_err(text);
        assert!(e.message.contains(expected), "{text}: {}", e.message);
        assert!(
            e.message.starts_with("column "),
            "{text}: the column: {}",
            e.message
        );
    }
}

/// The continuity a reference has: a smoothstep's s (the smallest of several), none for an
/// analytic expression, 0 with a kink.
#[test]
fn smoothness_is_that_of_the_roughest_part() {
    let s = |text: &str| ExpressionReference::compile(text, 1).unwrap().smoothness();
    assert_eq!(s("smoothstep(0,1,0,2,4) + smoothstep(0,-1,5,7,2)"), Some(2));
    assert_eq!(s("0.2*sin(2*pi*t)"), None);
    assert_eq!(s("abs(t - 1)"), Some(0));
    assert_eq!(s("abs(-2) * t"), None);
}

/// A lone smoothstep is recognised as one (a host evaluates it directly), with the arguments
/// as written; anything around it makes an expression.
#[test]
fn a_lone_smoothstep_is_recognised() {
    let r = ExpressionReference::compile("smoothstep(0.5, 2.5, 0, 10, 4)", 4).unwrap();
    assert_eq!(
        r.as_smoothstep(),
        Some(&Smoothstep::new(0.5, 2.5, 0.0, 10.0, 4).unwrap())
    );
    let r = ExpressionReference::compile("smoothstep(0, pi/2, 0, 1, 1)", 1).unwrap();
    assert_eq!(
        r.as_smoothstep().map(|s| s.z1),
        Some(std::f64::consts::FRAC_PI_2)
    );
    for text in [
        "2*smoothstep(0,1,0,1,4)",
        "smoothstep(0,1,0,1,4) + smoothstep(0,1,2,3,4)",
        "t",
    ] {
        assert_eq!(
            ExpressionReference::compile(text, 1)
                .unwrap()
                .as_smoothstep(),
            None,
            "{text}"
        );
    }
}
