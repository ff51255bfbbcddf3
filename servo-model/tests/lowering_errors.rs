//! Bad input to the DSL front end (DESIGN.md, "The DSL"): every error class is a
//! diagnostic (never a panic) that says what is wrong and what would be right, at the exact
//! line:column of the offending token. Every source starts with a newline, so the `model`
//! line is line 2; columns are 1-based and counted by hand.

use std::collections::HashMap;
use std::path::Path;

use servo_model::compile_source;

/// Every error of compiling `src` with the `--const` overrides `consts`, as
/// `(line, column, message)`, in the order reported.
fn errors_with(src: &str, consts: &[(&str, i64)]) -> Vec<(usize, usize, String)> {
    let consts: HashMap<String, i64> = consts.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    match compile_source(src, &consts) {
        Ok(models) => panic!(
            "expected errors, but {} model(s) compiled from:\n{src}",
            models.len()
        ),
        Err(diags) => {
            assert!(!diags.is_empty(), "Err with no diagnostics");
            // Rendering must not panic either.
            let _ = diags.render("test.servo", src);
            diags
                .iter()
                .map(|d| {
                    let (line, column) = d.line_column();
                    (line, column, d.message.clone())
                })
                .collect()
        }
    }
}

/// Asserts the exact list of errors: each at `(line, column)`, its message containing every
/// fragment (what is wrong and what would be right).
fn check_with(src: &str, consts: &[(&str, i64)], expected: &[(usize, usize, &[&str])]) {
    let got = errors_with(src, consts);
    assert_eq!(
        got.len(),
        expected.len(),
        "expected {} error(s), got:\n{got:#?}",
        expected.len()
    );
    for ((line, column, message), (el, ec, fragments)) in got.iter().zip(expected) {
        assert_eq!(
            (*line, *column),
            (*el, *ec),
            "position of `{message}` (all errors: {got:#?})"
        );
        for f in *fragments {
            assert!(
                message.contains(f),
                "message `{message}` should contain `{f}`"
            );
        }
    }
}

fn check(src: &str, expected: &[(usize, usize, &[&str])]) {
    check_with(src, &[], expected);
}

// ---- the error classes of DESIGN.md ---------------------------------------------------------

#[test]
fn unknown_name_with_a_hint() {
    let src = r#"
model M {
    parameters { m = 1.0 }
    coordinates { x }
    inputs { F }
    kinetic_energy = mm / 2 * der(x)^2;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(6, 22, &["unknown name `mm`", "(did you mean `m`?)"])],
    );
}

/// `yy` is two edits from every one- or two-letter name: a hint would be a guess (the
/// alphabetically first of `F`, `t`, `x`, `z`), so there should be none.
#[test]

fn unknown_short_name_gets_no_far_fetched_hint() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    potential_energy = yy^2;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(src, &[(6, 24, &["unknown name `yy`"])]);
    let got = errors_with(src, &[]);
    assert!(
        !got[0].2.contains("did you mean"),
        "no hint expected: {}",
        got[0].2
    );
}

#[test]
fn duplicate_name() {
    let src = r#"
model M {
    parameters { m = 1.0 }
    coordinates { x, m }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(src, &[(4, 22, &["duplicate name `m`", "already declared"])]);
}

#[test]
fn wrong_matrix_shape() {
    // A row of the mass matrix too short.
    let src = r#"
model M {
    coordinates { x1, x2 }
    inputs { F }
    mass_matrix {
        [1, 0],
        [0],
    }
    forces { 0, 0 }
    input_matrix { [1], [0] }
    outputs { z = x1 }
}
"#;
    check(
        src,
        &[(
            7,
            9,
            &["row 2 of `mass_matrix`", "expected 2 (one per coordinate)"],
        )],
    );

    // Too many forces and too few rows of the input matrix.
    let src = r#"
model M {
    coordinates { x1, x2 }
    inputs { F }
    mass_matrix { [1, 0], [0, 1] }
    forces { 0, 0, 0 }
    input_matrix { [1] }
    outputs { z = x1 }
}
"#;
    check(
        src,
        &[
            (
                6,
                5,
                &["`forces` has 3 entries", "expected 2 (one per coordinate)"],
            ),
            (
                7,
                5,
                &[
                    "`input_matrix` has 1 row",
                    "expected 2 (one per coordinate)",
                ],
            ),
        ],
    );

    // A row of the input matrix with an entry per input, and two entries for one input.
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    mass_matrix { [1] }
    forces { -x }
    input_matrix { [1, 0] }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(
            7,
            20,
            &["row 1 of `input_matrix`", "expected 1 (one per input)"],
        )],
    );
}

/// The dissipation line is `    dissipation = d / 2 * der(ARG)^2;`: `ARG` starts at 7:31.
const DER_OF: &str = r#"
model M {
    parameters { m = 1.0, d = 0.5 }
    coordinates { x }
    inputs { F }
    kinetic_energy = m / 2 * der(x)^2;
    dissipation = d / 2 * der(ARG)^2;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;

#[test]
fn der_of_something_that_is_not_a_coordinate() {
    check(
        &DER_OF.replace("ARG", "m"),
        &[(
            7,
            31,
            &[
                "the argument of `der` must be a coordinate",
                "`m` is not one",
            ],
        )],
    );
    check(
        &DER_OF.replace("ARG", "F"),
        &[(
            7,
            31,
            &["`der` applies to coordinates only", "`F` is not one"],
        )],
    );
    check(
        &DER_OF.replace("ARG", "2 * x"),
        &[(
            7,
            31,
            &[
                "the argument of `der` must be a coordinate",
                "`x1` or `x[i]`",
            ],
        )],
    );
}

#[test]
fn der_of_a_state() {
    let src = r#"
model M {
    states { w }
    inputs { u }
    dynamics { der(w) = -der(w) + u }
    outputs { z = w }
}
"#;
    check(
        src,
        &[(
            5,
            30,
            &[
                "`w` is a state",
                "its derivative is defined in `dynamics`",
                "`der` applies to coordinates only",
            ],
        )],
    );
}

#[test]
fn input_entering_nonlinearly() {
    // Energy form: in a generalized force.
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    generalized_forces { x = F^2 }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(
            6,
            30,
            &[
                "the input `F` enters a generalized force nonlinearly",
                "inputs must enter linearly (as B(y) u)",
            ],
        )],
    );

    // First-order states: in a state's dynamics.
    let src = r#"
model M {
    states { w }
    inputs { u }
    dynamics { der(w) = sin(u) }
    outputs { z = w }
}
"#;
    check(
        src,
        &[(
            5,
            29,
            &[
                "the input `u` enters a state's dynamics nonlinearly",
                "inputs must enter linearly",
            ],
        )],
    );

    // Explicit form: inputs belong in `input_matrix`, not in `forces`.
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    mass_matrix { [1] }
    forces { -x + F^2 }
    input_matrix { [1] }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(
            6,
            19,
            &[
                "the forces",
                "inputs enter through `input_matrix`",
                "may not depend on an input (`F` here)",
            ],
        )],
    );
}

/// B(y) (Eq. 2.2, and the invariant of `Model`: B depends on y only): in the energy form the
/// coefficient of an input in a generalized force may depend on the coordinates only, as
/// `input_matrix` entries may in the explicit form.
#[test]

fn input_coefficient_depending_on_a_velocity() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    generalized_forces { x = der(x) * F }
    outputs { z = x }
}
"#;
    check(src, &[(6, 30, &["`F`", "velocity", "B(y)"])]);
}

#[test]
fn outputs_not_as_many_as_inputs() {
    let src = r#"
model M {
    coordinates { x1, x2 }
    inputs { F }
    kinetic_energy = der(x1)^2 / 2 + der(x2)^2 / 2;
    generalized_forces { x1 = F }
    outputs { z1 = x1, z2 = x2 }
}
"#;
    check(
        src,
        &[(
            7,
            5,
            &["2 output(s) for 1 input(s)", "as many outputs as inputs"],
        )],
    );
}

#[test]
fn output_depending_on_a_velocity() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    generalized_forces { x = F }
    outputs { z = x + der(x) }
}
"#;
    check(
        src,
        &[(
            7,
            23,
            &[
                "an output",
                "functions of the coordinates",
                "may not depend on a velocity (`der(x)` here)",
            ],
        )],
    );
}

#[test]
fn explicit_and_energy_form_mixed() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    mass_matrix { [1] }
    forces { -x }
    input_matrix { [1] }
    potential_energy = x^2 / 2;
    outputs { z = x }
}
"#;
    check(
        src,
        &[(
            8,
            5,
            &[
                "`mass_matrix` (explicit form)",
                "`potential_energy` (energy form)",
                "cannot be mixed",
            ],
        )],
    );
}

#[test]
fn constant_division_by_zero() {
    // In a parameter's value.
    let src = r#"
model M {
    parameters { m = 1.0, k = 5 / 0 }
    coordinates { x }
    inputs { F }
    kinetic_energy = m / 2 * der(x)^2;
    potential_energy = k / 2 * x^2;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(3, 35, &["division by zero in a constant expression"])],
    );

    // In an equation.
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    potential_energy = x^2 / 0;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(
            6,
            30,
            &["division by zero", "the divisor is the constant 0"],
        )],
    );

    // In a `const` (unused here: a used invalid const is `invalid_const_is_reported_once`).
    let src = r#"
model M {
    const f = 4 / 0;
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(3, 19, &["division by zero in an integer expression"])],
    );
}

#[test]
fn index_out_of_range() {
    let src = r#"
model M {
    const f = 2;
    coordinates { x[f] }
    inputs { F }
    kinetic_energy = sum(i in 1..=f, der(x[i])^2 / 2);
    potential_energy = sum(i in 1..=f, (x[i] - x[i-1])^2);
    generalized_forces { x[f + 1] = F }
    outputs { z = x[1] }
}
"#;
    check(
        src,
        &[
            (7, 50, &["index 0 out of range", "`x` has indices 1..=2"]),
            (8, 28, &["index 3 out of range", "`x` has indices 1..=2"]),
        ],
    );
}

#[test]
fn syntax_error() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(
            6,
            5,
            &[
                "expected `;` after the `kinetic_energy` expression",
                "found `generalized_forces`",
            ],
        )],
    );
}

// ---- more ------------------------------------------------------------------------------------

#[test]
fn unknown_function_with_a_hint() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    potential_energy = 1 - coss(x);
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(
            6,
            28,
            &[
                "unknown function `coss`",
                "(did you mean `cos`?)",
                "sin, cos, tan, exp, ln, sqrt, abs",
            ],
        )],
    );
}

#[test]
fn let_cycle() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    let a = 2 * a + x;
    kinetic_energy = der(x)^2 / 2;
    potential_energy = a^2;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(src, &[(5, 9, &["`let a` refers to itself", "cycle"])]);
}

/// `a` refers to `b`, not to itself: the message should name the cycle.
#[test]

fn let_cycle_through_two_lets_names_the_cycle() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    let a = b + x;
    let b = 2 * a;
    kinetic_energy = der(x)^2 / 2;
    potential_energy = a^2;
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(src, &[(5, 9, &["cycle", "`let a`", "`b`"])]);
}

const CHAIN: &str = r#"
model M {
    const f = 2;
    coordinates { x[f] }
    inputs { F }
    kinetic_energy = sum(i in 1..=f, der(x[i])^2 / 2);
    generalized_forces { x[f] = F }
    outputs { z = x[1] }
}
"#;

#[test]
fn const_override_naming_no_const() {
    check_with(
        CHAIN,
        &[("g", 3)],
        &[(
            2,
            7,
            &[
                "`--const g=…` names no `const` of model `M`",
                "its consts are f",
            ],
        )],
    );
    // The right name is fine and takes effect.
    let consts = HashMap::from([("f".to_owned(), 3)]);
    let models = compile_source(CHAIN, &consts).expect("--const f=3 compiles");
    assert_eq!(models[0].coordinates().len(), 3);
}

#[test]
fn section_repeated() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    potential_energy = x^2 / 2;
    generalized_forces { x = F }
    potential_energy = x^2;
    outputs { z = x }
}
"#;
    check(
        src,
        &[(
            8,
            5,
            &[
                "duplicate section `potential_energy`",
                "each section may appear at most once",
            ],
        )],
    );
}

/// The generalized-forces line is `    generalized_forces { LHS = F }`: `LHS` starts at 7:26.
const GENERALIZED_FORCE_ON: &str = r#"
model M {
    parameters { k = 1.0 }
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    generalized_forces { LHS = F }
    outputs { z = x }
}
"#;

#[test]
fn generalized_force_on_a_non_coordinate() {
    check(
        &GENERALIZED_FORCE_ON.replace("LHS", "k"),
        &[(
            7,
            26,
            &[
                "the left side of a generalized force must be a coordinate",
                "`k` is not one",
            ],
        )],
    );
    check(
        &GENERALIZED_FORCE_ON.replace("LHS", "F"),
        &[(
            7,
            26,
            &[
                "the left side of a generalized force must be a coordinate",
                "`F` is not one",
            ],
        )],
    );
}

#[test]
fn constraint_depending_on_a_velocity() {
    let src = r#"
model M {
    coordinates { x1, x2 }
    inputs { F }
    kinetic_energy = der(x1)^2 / 2 + der(x2)^2 / 2;
    generalized_forces { x1 = F }
    constraints { x1 - der(x2) }
    outputs { z = x2 }
}
"#;
    check(
        src,
        &[(
            7,
            24,
            &[
                "a geometric constraint (holonomic, c_g(y) = 0)",
                "may not depend on a velocity (`der(x2)` here)",
            ],
        )],
    );
}

/// The offending token is the declaration of the state that has no equation.
#[test]

fn missing_dynamics_for_a_state() {
    let src = r#"
model M {
    states { x1, w }
    inputs { u }
    dynamics { der(x1) = w }
    outputs { z = x1 }
}
"#;
    check(
        src,
        &[(3, 18, &["no `der(w) = ...` in `dynamics`", "state(s) w"])],
    );
}

/// An error in one dynamics equation must not hide that another state has none (and must
/// not make the state of the erroneous equation count as missing).
#[test]

fn missing_dynamics_reported_alongside_another_error() {
    let src = r#"
model M {
    states { x1, w }
    inputs { u }
    dynamics { der(x1) = w + q }
    outputs { z = x1 }
}
"#;
    check(
        src,
        &[
            (5, 30, &["unknown name `q`"]),
            (3, 18, &["no `der(w) = ...` in `dynamics`", "state(s) w"]),
        ],
    );
    let got = errors_with(src, &[]);
    assert!(
        !got.iter().any(|(_, _, m)| m.contains("x1")),
        "x1 has an equation: {got:#?}"
    );
}

#[test]
fn sum_range_too_large() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    potential_energy = sum(i in 1..=20000, x^2 / i);
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(
        src,
        &[(6, 24, &["`sum` over 1..=20000", "more than 10000 terms"])],
    );
}

#[test]

fn huge_sum_range_is_an_error_not_a_panic() {
    let src = r#"
model M {
    coordinates { x }
    inputs { F }
    kinetic_energy = der(x)^2 / 2;
    potential_energy = sum(i in -5000000000000000000..=5000000000000000000, x^2);
    generalized_forces { x = F }
    outputs { z = x }
}
"#;
    check(src, &[(6, 24, &["`sum` over", "more than 10000 terms"])]);
}

/// The generalized-forces line is `    generalized_forces { x[IDX] = F }`: `IDX` starts at 8:28.
const INDEX: &str = r#"
model M {
    const f = 3;
    parameters { m = 1.0 }
    coordinates { x[f] }
    inputs { F }
    kinetic_energy = sum(i in 1..=f, m / 2 * der(x[i])^2);
    generalized_forces { x[IDX] = F }
    outputs { z = x[1] }
}
"#;

#[test]
fn index_expression_not_an_integer() {
    check(
        &INDEX.replace("IDX", "f / 2"),
        &[(8, 28, &["3/2 is not an integer"])],
    );
    check(
        &INDEX.replace("IDX", "m"),
        &[(
            8,
            28,
            &[
                "`m` is not an integer constant",
                "indices use `const`s, numbers and summation variables",
            ],
        )],
    );
}

/// The user wrote `1.5`; the message should quote that, not the rational `3/2`.
#[test]

fn non_integer_index_literal_is_quoted_as_written() {
    check(
        &INDEX.replace("IDX", "1.5"),
        &[(8, 28, &["expected an integer", "`1.5`"])],
    );
}

#[test]

fn integer_overflow_is_an_error_not_a_panic() {
    // `-(i64::MIN)`: the error points at the `-` (8:28).
    check(
        &INDEX.replace("IDX", "-(0 - 9223372036854775807 - 1)"),
        &[(8, 28, &["integer overflow"])],
    );
    // `i64::MIN / -1`: the error points at the start of the division (8:29, inside the
    // parentheses, where every binary expression's span starts).
    check(
        &INDEX.replace("IDX", "(0 - 9223372036854775807 - 1) / -1"),
        &[(8, 29, &["integer overflow"])],
    );
}

/// A `const` out of range is one mistake: one error, not a cascade of "unknown name `f`" at
/// every use.
#[test]

fn invalid_const_is_reported_once() {
    let src = r#"
model M {
    const f = 100000;
    coordinates { x[f] }
    inputs { F }
    kinetic_energy = sum(i in 1..=f, der(x[i])^2 / 2);
    generalized_forces { x[f] = F }
    outputs { z = x[1] }
}
"#;
    check(
        src,
        &[(
            3,
            15,
            &["`const f` is 100000", "sizes must lie in 0..=10000"],
        )],
    );
}

// ---- all errors, and the good models --------------------------------------------------------

#[test]
fn three_mistakes_in_three_sections_are_all_reported() {
    let src = r#"
model M {
    parameters { m = 1.0, k = 5 / 0 }
    coordinates { x }
    inputs { F }
    kinetic_energy = m / 2 * der(x)^2;
    potential_energy = k / 2 * x^2;
    generalized_forces { x = F^2 }
    outputs { z = der(x) }
}
"#;
    check(
        src,
        &[
            (3, 35, &["division by zero in a constant expression"]),
            (
                8,
                30,
                &["the input `F` enters a generalized force nonlinearly"],
            ),
            (
                9,
                19,
                &["an output", "may not depend on a velocity (`der(x)` here)"],
            ),
        ],
    );
}

#[test]
fn every_model_file_compiles() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "servo"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no .servo files in {}", dir.display());
    let mut failures = Vec::new();
    for path in &files {
        let file = format!("models/{}", path.file_name().unwrap().to_string_lossy());
        let src = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        match compile_source(&src, &HashMap::new()) {
            Ok(models) if models.len() == 1 => {}
            Ok(models) => failures.push(format!(
                "{file}: expected exactly one model, found {}",
                models.len()
            )),
            Err(diags) => failures.push(diags.render(&file, &src)),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} model files failed:\n{}",
        failures.len(),
        files.len(),
        failures.join("\n")
    );
}
