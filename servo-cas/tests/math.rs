//! Table-driven math tests, written as readable strings. Every expected value is derived by
//! hand (or is a textbook identity), never produced by the code under test.

use std::collections::HashMap;

use servo_cas::{Cas, CasError, ExprId, Matrix, Program, ZeroTest};

fn parse(cas: &mut Cas, s: &str) -> ExprId {
    cas.parse(s)
        .unwrap_or_else(|e| panic!("cannot parse {s:?}: {e}"))
}

/// `input` and `expected` are the same canonical expression (after `simplify`).
fn check_simplify(cases: &[(&str, &str)]) {
    let mut cas = Cas::new();
    for (input, expected) in cases {
        let a = parse(&mut cas, input);
        let a = cas.simplify(a);
        let b = parse(&mut cas, expected);
        assert_eq!(
            a,
            b,
            "simplify({input}) = {}, expected {expected}",
            cas.print(a)
        );
    }
}

/// The printed canonical form of `input` is exactly `expected`.
fn check_print(cases: &[(&str, &str)]) {
    let mut cas = Cas::new();
    for (input, expected) in cases {
        let e = parse(&mut cas, input);
        assert_eq!(cas.print(e), *expected, "print of {input}");
    }
}

fn matrix(cas: &mut Cas, rows: &[&[&str]]) -> Matrix {
    let rows = rows
        .iter()
        .map(|r| r.iter().map(|s| parse(cas, s)).collect())
        .collect();
    Matrix::from_rows(rows).unwrap()
}

#[test]
fn canonical_form() {
    check_simplify(&[
        ("x + x", "2*x"),
        ("x*x*x", "x^3"),
        ("x^0", "1"),
        ("x^1", "x"),
        ("0*x*sin(y)", "0"),
        ("2*(x + y) - 2*y", "2*x"),
        ("a - (a + b)", "-b"),
        ("(x*y)^2/x", "x*y^2"),
        ("3/6", "1/2"),
        ("2^10", "1024"),
        ("(2/3)^-2", "9/4"),
        ("sqrt(8)", "2*sqrt(2)"),
        ("1/sqrt(2)", "sqrt(2)/2"),
        ("sqrt(2)*sqrt(2)", "2"),
        ("sqrt(12)", "2*sqrt(3)"),
        ("sqrt(4/9)", "2/3"),
        ("8^(2/3)", "4"),
        ("(-8)^(1/3)", "-2"),
        ("x^(1/3)*x^(2/3)", "x"),
        ("(x^2)^(1/2)", "abs(x)"),
        ("(x^3)^2", "x^6"),
        ("exp(ln(x))", "x"),
        ("ln(exp(x + 1))", "x + 1"),
        ("exp(x)^2", "exp(2*x)"),
        ("abs(-3*x)", "3*abs(x)"),
        ("abs(abs(x))", "abs(x)"),
        ("sin(-x)", "-sin(x)"),
        ("cos(-x)", "cos(x)"),
        ("tan(-x)", "-tan(x)"),
        ("cos(x - y) - cos(y - x)", "0"),
        ("sin(x - y) + sin(y - x)", "0"),
        ("0.5*m*v^2", "m*v^2/2"),
        ("1e-3*k", "k/1000"),
        // A sum under an integer power is one node whatever its sign or content.
        ("1/(1 - x) + 1/(x - 1)", "0"),
        ("(2*x + 2)^-1", "1/(2*(x + 1))"),
        ("x/3/((x - 1)*(1/(2*x) + y))", "2*x/(3*(x - 1)*(1/x + 2*y))"),
    ]);
}

/// Printing then parsing gives back the same node, also for sums in denominators.
#[test]
fn print_parse_round_trip_of_denominator_sums() {
    let mut cas = Cas::new();
    for text in [
        "x/3/((x - 1)*(1/(2*x) + y))",
        "x^2/((x - 1)*(x - y/x^2)) + x^2/(x - y/x^2)",
        "-1/((1 - x)*y)",
    ] {
        let e = parse(&mut cas, text);
        let printed = cas.print(e);
        assert_eq!(parse(&mut cas, &printed), e, "{text} printed as {printed}");
    }
}

#[test]
fn pythagorean_identity() {
    check_simplify(&[
        ("sin(a)^2 + cos(a)^2", "1"),
        ("m2*sin(a)^2 + m2*cos(a)^2 + m1", "m1 + m2"),
        ("m2 - m2*cos(a)^2", "m2*sin(a)^2"),
        ("1 - sin(a)^2", "cos(a)^2"),
        ("3*x*sin(a+b)^2 + 3*x*cos(a+b)^2", "3*x"),
        // different arguments do not combine
        ("sin(a)^2 + cos(b)^2", "sin(a)^2 + cos(b)^2"),
        // nested: the inner sum simplifies first
        ("sqrt(sin(a)^2 + cos(a)^2 + 3)", "2"),
    ]);
}

/// The trigonometric canonical form: angle sums expanded by the addition formulas, sin² →
/// 1 − cos². Expected forms by hand (the identities are the textbook ones).
#[test]
fn trigonometric_canonical_form() {
    let mut cas = Cas::new();
    let cases = [
        // The two-link arm's M₁₂: sin a sin(a + b) + cos a cos(a + b) = cos b.
        ("sin(a)*sin(a + b) + cos(a)*cos(a + b)", "cos(b)"),
        (
            "l1*l2*(sin(a)*sin(a + b) + cos(a)*cos(a + b)) + J",
            "l1*l2*cos(b) + J",
        ),
        ("sin(a + b)^2 + cos(a + b)^2", "1"),
        ("sin(2*a) - 2*sin(a)*cos(a)", "0"),
        // cos 2a = 1 − 2 sin²a = 2 cos²a − 1: one canonical form for both.
        ("1 - 2*sin(a)^2", "2*cos(a)^2 - 1"),
        ("cos(2*a)", "2*cos(a)^2 - 1"),
        ("cos(a - b)", "cos(a)*cos(b) + sin(a)*sin(b)"),
        ("sin(a)^3", "sin(a) - sin(a)*cos(a)^2"),
        // Without trigonometry: unchanged.
        ("x^2 + 2*x*y", "x^2 + 2*x*y"),
    ];
    for (input, expected) in cases {
        let e = parse(&mut cas, input);
        let got = cas.reduce_trig(e).unwrap();
        let want = parse(&mut cas, expected);
        assert_eq!(
            got,
            want,
            "reduce_trig({input}) = {}, expected {expected}",
            cas.print(got)
        );
    }
}

#[test]
fn sums_over_one_denominator() {
    let mut cas = Cas::new();
    for (input, expected) in [
        // By hand: (−280 + 200 cos b + 140)/d.
        (
            "-280/(100*cos(b)^2 - 189) + (200*cos(b) + 140)/(100*cos(b)^2 - 189)",
            "(200*cos(b) - 140)/(100*cos(b)^2 - 189)",
        ),
        ("a/(x*y) + b/(x*y)", "(a + b)/(x*y)"),
        // Different denominators, or none: unchanged.
        ("a/x + b/y", "a/x + b/y"),
        ("a + b", "a + b"),
    ] {
        let e = parse(&mut cas, input);
        let got = cas.over_common_denominator(e);
        let want = parse(&mut cas, expected);
        assert_eq!(got, want, "{input}: {}", cas.print(got));
    }
}

#[test]
fn exact_trigonometry() {
    let r2 = "sqrt(2)/2";
    let r3 = "sqrt(3)/2";
    let table: Vec<(String, &str)> = vec![
        ("sin(0)".into(), "0"),
        ("cos(0)".into(), "1"),
        ("sin(pi/6)".into(), "1/2"),
        ("cos(pi/6)".into(), r3),
        ("sin(pi/4)".into(), r2),
        ("cos(pi/4)".into(), r2),
        ("sin(pi/3)".into(), r3),
        ("cos(pi/3)".into(), "1/2"),
        ("sin(pi/2)".into(), "1"),
        ("cos(pi/2)".into(), "0"),
        ("sin(pi)".into(), "0"),
        ("cos(pi)".into(), "-1"),
        ("sin(3*pi/2)".into(), "-1"),
        ("cos(2*pi)".into(), "1"),
        ("sin(5*pi/6)".into(), "1/2"),
        ("cos(2*pi/3)".into(), "-1/2"),
        ("sin(7*pi/6)".into(), "-1/2"),
        ("cos(5*pi/4)".into(), "-sqrt(2)/2"),
        ("sin(-pi/4)".into(), "-sqrt(2)/2"),
        ("cos(-pi/3)".into(), "1/2"),
        ("sin(-pi/2)".into(), "-1"),
        ("sin(13*pi/6)".into(), "1/2"),
        ("tan(pi/4)".into(), "1"),
        ("tan(pi/6)".into(), "sqrt(3)/3"),
        ("tan(pi/3)".into(), "sqrt(3)"),
        ("tan(-pi/4)".into(), "-1"),
        ("tan(pi)".into(), "0"),
        ("cos(pi/4)^2".into(), "1/2"),
    ];
    let cases: Vec<(&str, &str)> = table.iter().map(|(a, b)| (a.as_str(), *b)).collect();
    check_simplify(&cases);
    let mut cas = Cas::new();
    for undefined in [
        "tan(pi/2)",
        "tan(-3*pi/2)",
        "1/0",
        "ln(0)",
        "0^-1",
        "x + 1/0",
    ] {
        let e = parse(&mut cas, undefined);
        assert!(cas.is_undefined(e), "{undefined} should be undefined");
    }
    // The seed's Table 1 hinges on this: with alpha = pi/2 the output coupling vanishes.
    let z = parse(&mut cas, "x1 + s1*cos(alpha)");
    let alpha = cas.symbol("alpha");
    let x1 = cas.sym("x1");
    let half_pi = parse(&mut cas, "pi/2");
    let at = cas.partial_eval(z, &HashMap::from([(alpha, half_pi)]));
    assert_eq!(at, x1);
}

#[test]
fn printing_reads_like_math() {
    check_print(&[
        ("m1 + m2*cos(alpha)^2", "m1 + m2*cos(alpha)^2"),
        ("cos(alpha)^2*m2 + m1", "m1 + m2*cos(alpha)^2"),
        ("-(k*s1 + d*der(s1))", "-d*der(s1) - k*s1"),
        ("-x^2", "-x^2"),
        ("x/(a + b)", "x/(a + b)"),
        ("1/(2*x)", "1/(2*x)"),
        ("3*x/2 - y", "3*x/2 - y"),
        ("x^-2", "1/x^2"),
        ("(x + 1)*(x - 1)", "(x - 1)*(x + 1)"),
        ("x[10] + x[2] + x[1]", "x[1] + x[2] + x[10]"),
        ("x^(1/3)", "x^(1/3)"),
        ("sqrt(x + 1)", "sqrt(x + 1)"),
        ("1/sqrt(x)", "1/sqrt(x)"),
        ("(1/2)^x", "(1/2)^x"),
        ("2 + x", "x + 2"),
        ("x^2 + x + x*y + y", "x + x*y + x^2 + y"),
    ]);
}

#[test]
fn differentiation() {
    let cases: &[(&str, &str, &str)] = &[
        ("x^3", "x", "3*x^2"),
        ("m/2*v^2", "v", "m*v"),
        ("sin(x)*cos(x)", "x", "cos(x)^2 - sin(x)^2"),
        ("exp(2*x)", "x", "2*exp(2*x)"),
        ("ln(x^2 + 1)", "x", "2*x/(x^2 + 1)"),
        ("sqrt(x)", "x", "1/(2*sqrt(x))"),
        ("1/x", "x", "-1/x^2"),
        ("tan(x)", "x", "1 + tan(x)^2"),
        ("abs(x)", "x", "x/abs(x)"),
        ("x^y", "y", "x^y*ln(x)"),
        ("x^y", "x", "y*x^(y - 1)"),
        ("k/2*(x2 - x1)^2", "x1", "-k*(x2 - x1)"),
        ("a*y + b", "x", "0"),
        ("cos(alpha)*s1 + x1", "s1", "cos(alpha)"),
    ];
    let mut cas = Cas::new();
    for (e, var, expected) in cases {
        let e = parse(&mut cas, e);
        let s = cas.symbol(var);
        let d = cas.diff(e, s);
        let want = parse(&mut cas, expected);
        assert!(
            cas.equivalent(d, want),
            "d/d{var} = {}, expected {expected}",
            cas.print(d)
        );
    }
    // memoised: the same id comes back, and the second call does no new work
    let e = parse(&mut cas, "sin(x)^5*exp(x)");
    let x = cas.symbol("x");
    let d1 = cas.diff(e, x);
    let before = cas.len();
    let d2 = cas.diff(e, x);
    assert_eq!(d1, d2);
    assert_eq!(cas.len(), before);
}

#[test]
fn expansion() {
    let mut cas = Cas::new();
    for (input, expected) in [
        ("(x + 1)^3", "x^3 + 3*x^2 + 3*x + 1"),
        ("(a + b)*(a - b)", "a^2 - b^2"),
        ("(x + y)^2 - x^2 - y^2", "2*x*y"),
        ("sin(x*(y + 1))", "sin(x*y + x)"),
        (
            "(k1 + d1*s)*(k2 + d2*s)",
            "d1*d2*s^2 + d1*k2*s + d2*k1*s + k1*k2",
        ),
    ] {
        let e = parse(&mut cas, input);
        let x = cas.expand(e).unwrap();
        let want = parse(&mut cas, expected);
        assert_eq!(x, want, "expand({input}) = {}", cas.print(x));
    }
    let big = parse(&mut cas, "(a + b + c + d + e + f + g + h)^12");
    assert!(matches!(
        cas.expand_limited(big, 1000),
        Err(CasError::ExpressionSwell { .. })
    ));
}

#[test]
fn zero_testing() {
    let mut cas = Cas::new();
    let cases = [
        ("(x + 1)^2 - x^2 - 2*x - 1", ZeroTest::Zero),
        ("m2*sin(a)^2 + m2*cos(a)^2 - m2", ZeroTest::Zero),
        // The simplifier does not know these; the numeric stage does.
        ("sin(2*x) - 2*sin(x)*cos(x)", ZeroTest::NumericallyZero),
        ("sqrt(x^2*y^2) - abs(x)*abs(y)", ZeroTest::NumericallyZero),
        ("exp(x + y) - exp(x)*exp(y)", ZeroTest::NumericallyZero),
        ("x - y", ZeroTest::NonZero),
        // zero for positive x only: both signs are sampled
        ("abs(x) - x", ZeroTest::NonZero),
        ("1e-12*x", ZeroTest::NonZero),
        ("3", ZeroTest::NonZero),
    ];
    for (input, expected) in cases {
        let e = parse(&mut cas, input);
        assert_eq!(cas.zero_test(e), expected, "zero_test({input})");
    }
}

#[test]
fn determinants() {
    let mut cas = Cas::new();
    let cases: &[(&[&[&str]], &str)] = &[
        (&[&["a", "b"], &["c", "d"]], "a*d - b*c"),
        (
            &[&["a", "b", "c"], &["d", "e", "f"], &["g", "h", "i"]],
            "a*e*i - a*f*h - b*d*i + b*f*g + c*d*h - c*e*g",
        ),
        // mass-on-car (Eq. 4.3): det M = m2*(m1 + m2*sin(alpha)^2)
        (
            &[&["m1 + m2", "m2*cos(alpha)"], &["m2*cos(alpha)", "m2"]],
            "m1*m2 + m2^2*sin(alpha)^2",
        ),
        // needs a row swap: the sign flips
        (&[&["0", "1"], &["1", "0"]], "-1"),
        (
            &[&["0", "0", "1"], &["0", "1", "0"], &["1", "0", "0"]],
            "-1",
        ),
        // singular
        (&[&["x", "2*x"], &["y", "2*y"]], "0"),
        (&[&["1", "2", "3"], &["4", "5", "6"], &["7", "8", "9"]], "0"),
        // extended mass-on-car mass matrix (Eq. 4.23) at alpha = 0 (hand expansion):
        // det = m1*m2*m3
        (
            &[
                &["m1 + m2 + m3", "m2 + m3", "m3"],
                &["m2 + m3", "m2 + m3", "m3"],
                &["m3", "m3", "m3"],
            ],
            "m1*m2*m3",
        ),
    ];
    for (rows, expected) in cases {
        let m = matrix(&mut cas, rows);
        let d = cas.det(&m).unwrap();
        let want = parse(&mut cas, expected);
        assert!(
            cas.equivalent(d, want),
            "det = {}, expected {expected}",
            cas.print(d)
        );
    }
    let rect = matrix(&mut cas, &[&["1", "2"]]);
    assert!(matches!(cas.det(&rect), Err(CasError::Shape { .. })));
}

#[test]
fn linear_solve() {
    let mut cas = Cas::new();
    // The mass-on-car: M^-1 B by solve, then P = H M^-1 B (seed Eq. 4.6).
    let m = matrix(
        &mut cas,
        &[&["m1 + m2", "m2*cos(alpha)"], &["m2*cos(alpha)", "m2"]],
    );
    let b = matrix(&mut cas, &[&["1"], &["0"]]);
    let x = cas.solve(&m, &b).unwrap();
    let want0 = parse(&mut cas, "1/(m1 + m2*sin(alpha)^2)");
    let want1 = parse(&mut cas, "-cos(alpha)/(m1 + m2*sin(alpha)^2)");
    assert!(
        cas.equivalent(x.get(0, 0), want0),
        "{}",
        cas.print(x.get(0, 0))
    );
    assert!(
        cas.equivalent(x.get(1, 0), want1),
        "{}",
        cas.print(x.get(1, 0))
    );
    let h = matrix(&mut cas, &[&["1", "cos(alpha)"]]);
    let (xf, d) = cas.solve_fraction_free(&m, &b).unwrap();
    let hx = cas.mat_mul(&h, &xf).unwrap();
    let p = cas.cancel_content(hx.get(0, 0), d);
    let p = cas.simplify(p);
    assert_eq!(cas.print(p), "sin(alpha)^2/(m1 + m2*sin(alpha)^2)");

    // A numeric system with a pivot swap: x + y + z = 6, 2y + 5z = -4, 2x + 5y - z = 27
    // has the solution (5, 3, -2).
    let a = matrix(
        &mut cas,
        &[&["0", "2", "5"], &["1", "1", "1"], &["2", "5", "-1"]],
    );
    let rhs = matrix(&mut cas, &[&["-4"], &["6"], &["27"]]);
    let x = cas.solve(&a, &rhs).unwrap();
    let got: Vec<String> = x.column(0).iter().map(|e| cas.print(*e)).collect();
    assert_eq!(got, ["5", "3", "-2"]);

    // Several right-hand sides at once: A X = I gives the inverse of [[2, 1], [1, 1]].
    let a = matrix(&mut cas, &[&["2", "1"], &["1", "1"]]);
    let id = matrix(&mut cas, &[&["1", "0"], &["0", "1"]]);
    let inv = cas.solve(&a, &id).unwrap();
    let got: Vec<String> = inv.entries().iter().map(|e| cas.print(*e)).collect();
    assert_eq!(got, ["1", "-1", "-1", "2"]);

    let singular = matrix(&mut cas, &[&["x", "2*x"], &["y", "2*y"]]);
    let rhs = matrix(&mut cas, &[&["1"], &["1"]]);
    assert!(matches!(
        cas.solve(&singular, &rhs),
        Err(CasError::Singular { column: 1 })
    ));
}

#[test]
fn ranks() {
    let mut cas = Cas::new();
    let cases: &[(&[&[&str]], usize)] = &[
        (&[&["1", "cos(alpha)"]], 1),
        (&[&["0", "0"]], 0),
        (&[&["x", "2*x"], &["y", "2*y"]], 1),
        (&[&["sin(a)^2", "1"], &["1 - cos(a)^2", "1"]], 1),
        (&[&["sin(2*a)", "1"], &["2*sin(a)*cos(a)", "1"]], 1),
        (&[&["1", "2", "3"], &["4", "5", "6"], &["7", "8", "9"]], 2),
        (&[&["a", "b"], &["c", "d"]], 2),
    ];
    for (rows, expected) in cases {
        let m = matrix(&mut cas, rows);
        assert_eq!(cas.rank(&m), *expected, "rank of {rows:?}");
    }
    // P of the mass-on-car, rank at parameter values: 0 at alpha = 0, 1 at alpha = pi/4.
    let p = matrix(&mut cas, &[&["sin(alpha)^2/(m1 + m2*sin(alpha)^2)"]]);
    let alpha = cas.symbol("alpha");
    for (value, rank) in [("0", 0), ("pi/4", 1), ("pi/2", 1)] {
        let v = parse(&mut cas, value);
        assert_eq!(
            cas.rank_at(&p, &HashMap::from([(alpha, v)])),
            rank,
            "alpha = {value}"
        );
    }
}

#[test]
fn null_spaces() {
    let mut cas = Cas::new();
    // H of the mass-on-car (Eq. 4.4): G = [-cos(alpha), 1] spans H G = 0.
    let h = matrix(&mut cas, &[&["1", "cos(alpha)"]]);
    let g = cas.null_space(&h);
    let got: Vec<String> = g.entries().iter().map(|e| cas.print(*e)).collect();
    assert_eq!(got, ["-cos(alpha)", "1"]);
    // Redundant coordinates (Eq. 4.17): H = [0 1 0], G = [e1, e3].
    let h = matrix(&mut cas, &[&["0", "1", "0"]]);
    let g = cas.null_space(&h);
    assert_eq!((g.rows(), g.cols()), (3, 2));
    let got: Vec<String> = g.entries().iter().map(|e| cas.print(*e)).collect();
    assert_eq!(got, ["1", "0", "0", "0", "0", "1"]);
    // A general 2x3: every basis vector is annihilated and the dimension is 3 - rank.
    let a = matrix(&mut cas, &[&["a", "b", "c"], &["d", "e", "f"]]);
    let g = cas.null_space(&a);
    assert_eq!((g.rows(), g.cols()), (3, 1));
    let ag = cas.mat_mul(&a, &g).unwrap();
    for e in ag.entries() {
        assert!(cas.is_zero(*e), "A G has entry {}", cas.print(*e));
    }
    // The cross product of the rows, up to a scalar: (b f - c e, c d - a f, a e - b d).
    let cross = [
        parse(&mut cas, "b*f - c*e"),
        parse(&mut cas, "c*d - a*f"),
        parse(&mut cas, "a*e - b*d"),
    ];
    let ratio = cas.div(g.get(0, 0), cross[0]);
    for (i, c) in cross.iter().enumerate() {
        let scaled = cas.mul2(ratio, *c);
        assert!(cas.equivalent(g.get(i, 0), scaled));
    }
    // Full column rank: an empty basis.
    let a = matrix(&mut cas, &[&["1", "0"], &["0", "1"]]);
    assert_eq!(cas.null_space(&a).cols(), 0);
}

#[test]
fn univariate_polynomials() {
    let mut cas = Cas::new();
    // Eq. 4.68's denominator for f = 2 (a_3 s^3 where the seed prints a_2 s^3), expanded:
    let e = parse(
        &mut cas,
        "(m1*s^2 + (d1 + d2)*s + k1 + k2)*(m2*s^2 + d2*s + k2) - (d2*s + k2)^2",
    );
    let s = cas.symbol("s");
    let p = cas.univariate(e, s).unwrap();
    assert_eq!(p.degree(), Some(4));
    let want = [
        "k1*k2",
        "d1*k2 + d2*k1",
        "m1*k2 + m2*k1 + m2*k2 + d1*d2",
        "m1*d2 + m2*d1 + m2*d2",
        "m1*m2",
    ];
    for (k, w) in want.iter().enumerate() {
        let w = parse(&mut cas, w);
        assert!(
            cas.equivalent(p.coeffs[k], w),
            "a_{k} = {}",
            cas.print(p.coeffs[k])
        );
    }
    assert_eq!(p.leading_coefficient(), Some(parse(&mut cas, "m1*m2")));
    // cancellation of the leading term: degree drops
    let e = parse(&mut cas, "(s + 1)^2 - s^2");
    assert_eq!(cas.univariate(e, s).unwrap().degree(), Some(1));
    let e = parse(&mut cas, "0*s");
    assert_eq!(cas.univariate(e, s).unwrap().degree(), None);
    let e = parse(&mut cas, "sin(s) + 1");
    assert!(matches!(
        cas.univariate(e, s),
        Err(CasError::NotPolynomial { .. })
    ));
    let e = parse(&mut cas, "1/s");
    assert!(matches!(
        cas.univariate(e, s),
        Err(CasError::NotPolynomial { .. })
    ));
}

#[test]
fn straight_line_program() {
    let mut cas = Cas::new();
    let e1 = parse(&mut cas, "sin(x)*y + sin(x)^2");
    let e2 = parse(&mut cas, "sin(x)*y - 1/(x + y)");
    let (x, y) = (cas.symbol("x"), cas.symbol("y"));
    let prog = Program::compile(&mut cas, &[x, y], &[e1, e2]).unwrap();
    // sin(x) is computed once (shared), whatever the instruction count.
    let sines = prog
        .instructions
        .iter()
        .filter(|op| matches!(op, servo_cas::Op::Func(servo_cas::Func::Sin, _)))
        .count();
    assert_eq!(sines, 1);
    let (xv, yv) = (0.7_f64, -1.3_f64);
    let out = prog.eval(&[xv, yv]);
    assert!((out[0] - (xv.sin() * yv + xv.sin().powi(2))).abs() < 1e-15);
    assert!((out[1] - (xv.sin() * yv - 1.0 / (xv + yv))).abs() < 1e-15);
    // No dead instructions: `a - b*c` reads `b*c`, so `-b*c` gets no instruction of its own.
    let e = parse(&mut cas, "a - b*c");
    let abc: Vec<_> = ["a", "b", "c"].iter().map(|s| cas.symbol(s)).collect();
    let prog = Program::compile(&mut cas, &abc, &[e]).unwrap();
    assert_eq!(prog.len(), 2, "{:?}", prog.instructions);
    assert_eq!(prog.eval(&[1.0, 2.0, 3.0]), [-5.0]);
    // A term and its negation (distinct canonical products: l*(2*u - 2*v) and
    // l*(-2*u + 2*v)) are computed once: the crane's residual, whose rows 5 and 7 read
    // λ(2x_L − 2x_c) with opposite signs. By hand: one difference (2u − 2v: two scalings and
    // a sum), one product with l, and the two outer sums: 6 instructions, not 10.
    let e1 = parse(&mut cas, "p + l*(2*u - 2*v)");
    let e2 = parse(&mut cas, "q + l*(-2*u + 2*v)");
    let vars: Vec<_> = ["p", "q", "l", "u", "v"]
        .iter()
        .map(|s| cas.symbol(s))
        .collect();
    let prog = Program::compile(&mut cas, &vars, &[e1, e2]).unwrap();
    assert_eq!(prog.len(), 6, "{:?}", prog.instructions);
    let (p, q, l, u, v) = (0.3, -1.1, 2.5, 0.7, -0.4);
    let out = prog.eval(&[p, q, l, u, v]);
    assert_eq!(out[0], p + l * (2.0 * u - 2.0 * v));
    assert_eq!(out[1], q + l * (-2.0 * u + 2.0 * v));
    // A sum of 100 terms is split: no instruction is wider than MAX_WIDTH.
    let wide = (1..=100)
        .map(|i| format!("x^{i}"))
        .collect::<Vec<_>>()
        .join(" + ");
    let w = parse(&mut cas, &wide);
    let prog = Program::compile(&mut cas, &[x], &[w]).unwrap();
    for op in &prog.instructions {
        let width = match op {
            servo_cas::Op::Sum { plus, minus } => plus.len() + minus.len(),
            servo_cas::Op::Product { numer, denom } => numer.len() + denom.len(),
            _ => 1,
        };
        assert!(width <= Program::MAX_WIDTH);
    }
    let v = prog.eval(&[0.5])[0];
    let exact: f64 = (1..=100).map(|i| 0.5f64.powi(i)).sum();
    assert!((v - exact).abs() < 1e-15);
    // An unknown symbol is an error, not a panic.
    let z = parse(&mut cas, "z + 1");
    assert!(
        matches!(Program::compile(&mut cas, &[x], &[z]), Err(CasError::UnboundSymbol(s)) if s == "z")
    );
    let u = parse(&mut cas, "1/0");
    assert!(matches!(
        Program::compile(&mut cas, &[x], &[u]),
        Err(CasError::Undefined)
    ));
}

/// The worked example of servo-cas/README.md: differentiate a Lagrangian, solve for the
/// accelerations, and compile the result into a straight-line program.
#[test]
fn readme_worked_example() {
    let mut cas = Cas::new();
    // Mass-on-car (seed Eqs. 4.2-4.3) from its energies.
    let t = cas
        .parse("(m1 + m2)/2*v1^2 + m2*cos(alpha)*v1*v2 + m2/2*v2^2")
        .unwrap();
    let (v1, v2) = (cas.symbol("v1"), cas.symbol("v2"));
    // Mass matrix M = ∂²T/∂v∂v.
    let mut rows = Vec::new();
    for a in [v1, v2] {
        let da = cas.diff(t, a);
        rows.push(vec![cas.diff(da, v1), cas.diff(da, v2)]);
    }
    let m = Matrix::from_rows(rows).unwrap();
    assert_eq!(cas.print(m.get(0, 1)), "m2*cos(alpha)");
    // Accelerations under a unit force on the car: M a = B, by fraction-free solve.
    let b = Matrix::from_rows(vec![vec![cas.one()], vec![cas.zero()]]).unwrap();
    let a = cas.solve(&m, &b).unwrap();
    assert_eq!(cas.print(a.get(0, 0)), "1/(m1 + m2 - m2*cos(alpha)^2)");
    let a0 = cas.simplify(a.get(0, 0));
    assert_eq!(cas.print(a0), "1/(m1 + m2*sin(alpha)^2)");
    // Compile both accelerations into one straight-line program and evaluate it.
    let syms: Vec<_> = ["m1", "m2", "alpha"]
        .iter()
        .map(|s| cas.symbol(s))
        .collect();
    let prog = Program::compile(&mut cas, &syms, &[a0, a.get(1, 0)]).unwrap();
    let out = prog.eval(&[1.0, 1.0, std::f64::consts::FRAC_PI_2]);
    assert!((out[0] - 0.5).abs() < 1e-15 && out[1].abs() < 1e-15);
}
