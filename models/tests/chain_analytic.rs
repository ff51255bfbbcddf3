//! The compiler's transfer function of models/chain.servo against the analytic chain of
//! servo-seed (`servo_seed::references::chain`, Eq. 4.69 generalized to f masses by the
//! continuant of det(M s² + K), whose own checks against the elimination of Eqs. 4.70–4.74
//! and the closed forms are in seed/tests/chain.rs):
//!
//! 1. undamped, f = 2 … 6: G(s) = k^{f−1} / D_f(s), exactly;
//! 2. damped (d = 1), f = 2 … 5: G(s) = (k + d s)^{f−1} / det(M s² + D s + K), exactly.
//!
//! `cargo test -p models --test chain_analytic -- --nocapture` prints the G(s).

use std::collections::HashMap;

use servo_seed::experiments::CHAIN;
use servo_seed::experiments::chain::TABLE_5;
use servo_seed::poly;
use servo_seed::rational::Q;
use servo_seed::references::chain::{closed_form_damped, pole_polynomial};

fn polynomial_text(c: &[Q]) -> String {
    let mut terms = Vec::new();
    for (j, cj) in c.iter().enumerate().rev() {
        if cj.is_zero() {
            continue;
        }
        terms.push(match j {
            0 => format!("{cj}"),
            _ if *cj == Q::int(1) => format!("s^{j}"),
            _ => format!("{cj} s^{j}"),
        });
    }
    terms.join(" + ")
}

/// G(s) from the compiler (servo-model/src/analysis.rs) for the model file at its defaults
/// (m = 1, k = 5, d = 0), f = 2 … 6: num · D_f = k^{f−1} · den, coefficient by coefficient,
/// in exact rationals (G is defined up to a common factor).
#[test]
fn servo_model_transfer_function_agrees() {
    let (path, src) = (CHAIN.path, CHAIN.source);
    for f in 2..=6 {
        let consts: HashMap<String, i64> = [("f".to_string(), f as i64)].into();
        let mut models = servo_model::compile_source(src, &consts)
            .unwrap_or_else(|d| panic!("{}", d.render(path, src)));
        let model = models.remove(0);
        let all: Vec<&str> = model.parameters().iter().map(|p| p.name.as_str()).collect();
        let tf = servo_model::analysis::transfer_function(&model, &all)
            .unwrap_or_else(|e| panic!("f = {f}: transfer function: {e}"));
        let shown = servo_model::report::transfer_function(&tf);
        let exact = |e| -> Q {
            let r = tf
                .cas
                .as_number(e)
                .unwrap_or_else(|| panic!("f = {f}: coefficient {} not a number", tf.cas.print(e)));
            Q::parse(&r.to_string()).unwrap_or_else(|| panic!("f = {f}: cannot read {r}"))
        };
        let num: Vec<Q> = poly::trim(&tf.numerator.iter().map(|e| exact(*e)).collect::<Vec<_>>());
        let den: Vec<Q> = poly::trim(&tf.denominator.iter().map(|e| exact(*e)).collect::<Vec<_>>());
        let d_f = pole_polynomial(&vec![TABLE_5.m; f], &vec![TABLE_5.k; f]);
        let kf1 = TABLE_5.k.pow(f as u32 - 1);
        assert_eq!(num.len(), 1, "f = {f}: G(s) = {shown}: constant numerator");
        assert_eq!(den.len(), 2 * f + 1, "f = {f}: G(s) = {shown}: degree 2f");
        for j in 0..=2 * f {
            assert_eq!(
                num[0] * d_f[j],
                kf1 * den[j],
                "f = {f}: s^{j} of G(s) = {shown} against {} / ({})",
                kf1,
                polynomial_text(&d_f)
            );
        }
        eprintln!("f = {f}: servo_model G(s) = {shown}");
    }
}

/// servo_model's G(s) of models/chain.servo with d = 1: (k + d s)^{f−1} / D_f, exactly.
#[test]
fn damped_servo_model_transfer_function_agrees() {
    assert!(
        CHAIN.source.contains("d = 0.0"),
        "chain.servo: the damper default moved"
    );
    let src = CHAIN.source.replace("d = 0.0", "d = 1.0");
    for f in 2..=5 {
        let consts: HashMap<String, i64> = [("f".to_string(), f as i64)].into();
        let model = servo_model::compile_source(&src, &consts)
            .unwrap()
            .remove(0);
        let all: Vec<&str> = model.parameters().iter().map(|p| p.name.as_str()).collect();
        let tf = servo_model::analysis::transfer_function(&model, &all).unwrap();
        let shown = servo_model::report::transfer_function(&tf);
        let exact = |e| -> Q { Q::parse(&tf.cas.as_number(e).unwrap().to_string()).unwrap() };
        let num: Vec<Q> = tf.numerator.iter().map(|e| exact(*e)).collect();
        let den: Vec<Q> = tf.denominator.iter().map(|e| exact(*e)).collect();
        let mut zeros = vec![Q::int(1)];
        for _ in 1..f {
            zeros = poly::mul(&zeros, &[TABLE_5.k, Q::int(1)]);
        }
        let d_f = closed_form_damped(f, TABLE_5.m, Q::int(1), TABLE_5.k);
        // num / den = zeros / d_f  ⇔  num · d_f = zeros · den.
        assert_eq!(
            poly::trim(&poly::mul(&num, &d_f)),
            poly::trim(&poly::mul(&zeros, &den)),
            "f = {f}: G(s) = {shown}"
        );
        eprintln!("f = {f}, d = 1: servo_model G(s) = {shown}");
    }
}
