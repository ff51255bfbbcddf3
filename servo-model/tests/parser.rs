//! The DSL parser on DESIGN.md's examples, and its errors: message and line:column.

use servo_model::front::ast::{BinOp, ExprKind, SectionKind};
use servo_model::parse_source;

const MASS_ON_CAR: &str = r#"
/// Mass-on-car in minimal coordinates (seed Sect. 4.1, Eqs. 4.2–4.5).
model MassOnCar {
    parameters { m1 = 1.0, m2 = 1.0, k = 5.0, d = 0.0, alpha = 0.0 }
    coordinates { x1, s1 }
    inputs { F }
    mass_matrix {
        [m1 + m2,         m2 * cos(alpha)],
        [m2 * cos(alpha), m2             ],
    }
    forces { 0, -(k * s1 + d * der(s1)) }
    input_matrix { [1], [0] }
    outputs { z = x1 + s1 * cos(alpha) }
}
"#;

const CHAIN: &str = r#"
model Chain {
    const f = 2;
    parameters { m = 1.0, k = 5.0, d = 0.0 }
    coordinates { x[f] }
    inputs { F }
    kinetic_energy   = sum(i in 1..=f, m / 2 * der(x[i])^2);
    potential_energy = k / 2 * x[1]^2 + sum(i in 2..=f, k / 2 * (x[i] - x[i-1])^2);
    dissipation      = d / 2 * der(x[1])^2 + sum(i in 2..=f, d / 2 * (der(x[i]) - der(x[i-1]))^2);
    generalized_forces { x[f] = F }
    outputs { z = x[1] }
}
"#;

#[test]
fn design_examples_parse() {
    let models = parse_source(MASS_ON_CAR).unwrap();
    assert_eq!(models.len(), 1);
    let m = &models[0];
    assert_eq!(m.name, "MassOnCar");
    assert_eq!(
        m.doc,
        ["Mass-on-car in minimal coordinates (seed Sect. 4.1, Eqs. 4.2–4.5)."]
    );
    let kinds: Vec<&str> = m.sections.iter().map(|s| s.kind.keyword()).collect();
    assert_eq!(
        kinds,
        [
            "parameters",
            "coordinates",
            "inputs",
            "mass_matrix",
            "forces",
            "input_matrix",
            "outputs"
        ]
    );
    match &m.sections[0].kind {
        SectionKind::Parameters(ps) => {
            let names: Vec<String> = ps.iter().map(|b| b.name.to_string()).collect();
            assert_eq!(names, ["m1", "m2", "k", "d", "alpha"]);
            assert!(
                matches!(&ps[2].value.kind, ExprKind::Number(r) if *r == servo_cas::number::int(5))
            );
        }
        other => panic!("{other:?}"),
    }
    match &m.sections[3].kind {
        SectionKind::MassMatrix(rows) => {
            assert_eq!(rows.len(), 2);
            assert!(rows.iter().all(|r| r.entries.len() == 2));
        }
        other => panic!("{other:?}"),
    }

    let chain = &parse_source(CHAIN).unwrap()[0];
    let kinds: Vec<&str> = chain.sections.iter().map(|s| s.kind.keyword()).collect();
    assert_eq!(
        kinds,
        [
            "const",
            "parameters",
            "coordinates",
            "inputs",
            "kinetic_energy",
            "potential_energy",
            "dissipation",
            "generalized_forces",
            "outputs"
        ]
    );
    match &chain.sections[4].kind {
        SectionKind::KineticEnergy(e) => match &e.kind {
            ExprKind::Sum { var, body, .. } => {
                assert_eq!(var, "i");
                // m / 2 * der(x[i])^2 : ((m / 2) * (der(x[i]) ^ 2))
                let ExprKind::Binary {
                    op: BinOp::Mul,
                    rhs,
                    ..
                } = &body.kind
                else {
                    panic!("{body:?}")
                };
                assert!(matches!(rhs.kind, ExprKind::Binary { op: BinOp::Pow, .. }));
            }
            other => panic!("{other:?}"),
        },
        other => panic!("{other:?}"),
    }
}

#[test]
fn power_binds_tighter_than_unary_minus() {
    let src = "model M { let a = -x^2; let b = 2^-3; let c = x^y^z; }";
    let m = &parse_source(src).unwrap()[0];
    let SectionKind::Let(a) = &m.sections[0].kind else {
        panic!()
    };
    let ExprKind::Neg(inner) = &a.value.kind else {
        panic!("{:?}", a.value)
    };
    assert!(matches!(
        inner.kind,
        ExprKind::Binary { op: BinOp::Pow, .. }
    ));
    let SectionKind::Let(b) = &m.sections[1].kind else {
        panic!()
    };
    let ExprKind::Binary {
        op: BinOp::Pow,
        rhs,
        ..
    } = &b.value.kind
    else {
        panic!()
    };
    assert!(matches!(rhs.kind, ExprKind::Neg(_)));
    // right-associative: x^(y^z)
    let SectionKind::Let(c) = &m.sections[2].kind else {
        panic!()
    };
    let ExprKind::Binary {
        op: BinOp::Pow,
        lhs,
        rhs,
    } = &c.value.kind
    else {
        panic!()
    };
    assert!(matches!(lhs.kind, ExprKind::Name(_)));
    assert!(matches!(rhs.kind, ExprKind::Binary { op: BinOp::Pow, .. }));
}

/// `(source, [(line, column, message fragment)])`: every error, in order.
fn check_errors(src: &str, expected: &[(usize, usize, &str)]) {
    let errs = parse_source(src).expect_err("should fail");
    let got: Vec<(usize, usize, String)> = errs
        .iter()
        .map(|d| {
            let (l, c) = d.line_column();
            (l, c, d.message.clone())
        })
        .collect();
    assert_eq!(got.len(), expected.len(), "errors: {got:#?}");
    for ((l, c, m), (el, ec, em)) in got.iter().zip(expected) {
        assert_eq!((l, c), (el, ec), "position of `{m}`");
        assert!(m.contains(em), "message `{m}` should contain `{em}`");
    }
}

#[test]
fn syntax_errors_have_positions_and_say_what_was_expected() {
    check_errors(
        "model M {\n    parameters { m1 = , k = 5 }\n}",
        &[(2, 23, "expected an expression")],
    );
    check_errors(
        "model M {\n    coordinates { x1 s1 }\n}",
        &[(2, 22, "expected `,` between items, found `s1`")],
    );
    check_errors(
        "model M {\n    kinetic_energy = m*v^2\n}",
        &[(3, 1, "expected `;` after the `kinetic_energy` expression")],
    );
    check_errors(
        "model M {\n    paramters { m = 1 }\n}",
        &[(
            2,
            5,
            "unknown section `paramters` (did you mean `parameters`?)",
        )],
    );
    check_errors(
        "modl M { }",
        &[(1, 1, "expected `model Name { ... }`, found `modl`")],
    );
    check_errors("model { }", &[(1, 7, "expected the model's name")]);
    check_errors(
        "model M {\n  let a = sum(i in 1..f, x[i]);\n}",
        &[(2, 21, "expected `..=`")],
    );
    check_errors(
        "model M {\n  let a = 1.0f64;\n}",
        &[(2, 11, "malformed number `1.0f64`")],
    );
    check_errors(
        "model M {\n  let a = \"x\";\n}",
        &[(2, 11, "expected a number, found the literal")],
    );
    check_errors(
        "model M {\n  let a = x[];\n}",
        &[(2, 12, "expected an index")],
    );
    check_errors(
        "model M {\n  let a = (x + ) * 2;\n}",
        &[(2, 16, "expected an expression")],
    );
    check_errors("", &[(1, 1, "found an empty input")]);
}

#[test]
fn all_errors_are_reported_not_only_the_first() {
    let src = "model M {\n    parameters { m = , k = 5 * }\n    coordinates { x y }\n    outputs { z x1 }\n}";
    check_errors(
        src,
        &[
            (2, 22, "expected an expression"),
            (2, 32, "expected an expression"),
            (3, 21, "expected `,` between items"),
            (4, 17, "expected `=` after `z`"),
        ],
    );
}

#[test]
fn errors_render_with_the_source_line() {
    let src = "model M {\n    coordinates { x1 s1 }\n}";
    let errs = parse_source(src).unwrap_err();
    let text = errs.render("m.servo", src);
    assert_eq!(
        text,
        "m.servo:2:22: error: expected `,` between items, found `s1`\n  |     coordinates { x1 s1 }\n  |                      ^^\n"
    );
}

/// A line indented by tabs: the caret line repeats the tabs before the token, so the caret
/// stands under it whatever width the terminal gives a tab (with spaces it stood seven
/// columns left of it at a tab width of 8).
#[test]
fn the_caret_stands_under_the_token_after_tabs() {
    let src = "model M {\n\t\tcoordinates { x1 s1 }\n}";
    let errs = parse_source(src).unwrap_err();
    let text = errs.render("m.servo", src);
    assert_eq!(
        text,
        "m.servo:2:20: error: expected `,` between items, found `s1`\n  | \t\tcoordinates { x1 s1 }\n  | \t\t                 ^^\n"
    );
}

#[test]
fn deep_nesting_is_an_error_not_a_stack_overflow() {
    let src = format!(
        "model M {{ let a = {}x{}; }}",
        "(".repeat(1000),
        ")".repeat(1000)
    );
    let errs = parse_source(&src).unwrap_err();
    assert!(errs.iter().any(|d| d.message.contains("nested deeper")));
}

#[test]
fn several_models_in_one_file() {
    let src = format!("{MASS_ON_CAR}\n{CHAIN}");
    let models = parse_source(&src).unwrap();
    let names: Vec<String> = models.iter().map(|m| m.name.to_string()).collect();
    assert_eq!(names, ["MassOnCar", "Chain"]);
}
