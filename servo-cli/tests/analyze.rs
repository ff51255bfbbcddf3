//! `servo analyze` end to end: the JSON keys of DESIGN.md, the report, and clear errors.

mod support;

use support::{json, scratch, servo};

/// DESIGN.md's example: the mass-on-car at its defaults (alpha = 0, d = 0) is tangential,
/// flat, index 5 (seed Table 1, case 3).
#[test]
fn json_has_design_keys() {
    let v = json(&["analyze", "models/mass_on_car.servo", "--json"]);
    for key in [
        "model",
        "coordinates",
        "inputs",
        "outputs",
        "multipliers",
        "P",
        "P_numeric",
        "P_rank",
        "realization",
        "relative_degree",
        "dae_index",
        "internal_dynamics_dim",
        "flat",
        "zero_dynamics_eigenvalues",
        "minimum_phase",
        "warnings",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(v["model"], "MassOnCar");
    assert_eq!(v["coordinates"], serde_json::json!(["x1", "s1"]));
    assert_eq!(v["P"], serde_json::json!([["0"]]));
    assert_eq!(v["P_rank"], 0);
    assert_eq!(v["realization"], "tangential");
    assert_eq!(v["relative_degree"], serde_json::json!([4]));
    assert_eq!(v["dae_index"], 5);
    assert_eq!(v["internal_dynamics_dim"], 0);
    assert_eq!(v["flat"], true);
    assert_eq!(v["minimum_phase"], serde_json::Value::Null);
}

/// `--param` with exact values: at alpha = pi/4 Eq. 4.6 gives P = (1/2)/(1 + 1/2) = 1/3.
#[test]
fn params_are_exact() {
    let v = json(&[
        "analyze",
        "models/mass_on_car.servo",
        "--param",
        "alpha=pi/4",
        "--param",
        "d=1",
        "--json",
    ]);
    assert_eq!(v["P"], serde_json::json!([["1/3"]]));
    assert_eq!(v["realization"], "orthogonal");
    assert_eq!(v["relative_degree"], serde_json::json!([2]));
    assert_eq!(v["dae_index"], 3);
    assert_eq!(v["internal_dynamics_dim"], 2);
    assert_eq!(v["minimum_phase"], true);
}

/// `--const f=3`: the undamped chain has r = 2f = 6 and index 7 (seed Sect. 4.3).
#[test]
fn const_overrides_sizes() {
    let v = json(&["analyze", "models/chain.servo", "--const", "f=3", "--json"]);
    assert_eq!(
        v["coordinates"],
        serde_json::json!(["x[1]", "x[2]", "x[3]"])
    );
    assert_eq!(v["relative_degree"], serde_json::json!([6]));
    assert_eq!(v["dae_index"], 7);
}

#[test]
fn report_has_the_verdict() {
    let (ok, stdout, _) = servo(&["analyze", "models/mass_on_car.servo"]);
    assert!(ok);
    assert!(
        stdout.contains("tangential realization, flat: the inverse is algebraic; DAE index 5; the reference must be C⁴"),
        "{stdout}"
    );
    assert!(stdout.contains("G(s)"), "{stdout}");
}

#[test]
fn bad_invocations_fail_clearly() {
    let (ok, _, err) = servo(&["analyze", "models/mass_on_car.servo", "--param", "beta=1"]);
    assert!(!ok);
    assert!(
        err.contains("no parameter `beta`") && err.contains("alpha"),
        "{err}"
    );
    let (ok, _, err) = servo(&[
        "analyze",
        "models/mass_on_car.servo",
        "--param",
        "alpha=1/0",
    ]);
    assert!(!ok);
    assert!(err.contains("division by zero"), "{err}");
    let (ok, _, err) = servo(&["analyze", "models/chain.servo", "--const", "f=x"]);
    assert!(!ok);
    assert!(err.contains("not an integer"), "{err}");
    let (ok, _, err) = servo(&["analyze", "models/chain.servo", "--const", "n=3"]);
    assert!(!ok);
    assert!(err.contains("declares no `const n`"), "{err}");
    let (ok, _, err) = servo(&["analyze", "no/such/file.servo"]);
    assert!(!ok);
    assert!(err.contains("cannot read no/such/file.servo"), "{err}");
}

/// Model errors are rendered with file:line:column and a caret.
#[test]
fn model_errors_point_at_the_token() {
    let dir = scratch("model-errors");
    let file = dir.join("bad.servo");
    std::fs::write(&file, "model Bad {\n    coordinates { x }\n    inputs { F }\n    kinetic_energy = m/2*der(x)^2;\n    generalized_forces { x = F }\n    outputs { z = x }\n}\n").unwrap();
    let (ok, _, err) = servo(&["analyze", file.to_str().unwrap()]);
    assert!(!ok);
    assert!(
        err.contains("bad.servo:4:22: error: unknown name `m`"),
        "{err}"
    );
    assert!(err.contains('^'), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// `servo codegen` prints the macro's code, formatted, naming only servo_runtime paths.
#[test]
fn codegen_prints_readable_code() {
    let (ok, stdout, err) = servo(&["codegen", "models/mass_on_car.servo"]);
    assert!(ok, "{err}");
    for expected in [
        "pub struct MassOnCar {",
        "impl ::core::default::Default for MassOnCar",
        "pub const ANALYSIS: ::servo_runtime::ModelAnalysis",
        "impl ::servo_runtime::Dae for MassOnCarOriginal",
        "impl ::servo_runtime::Dae for MassOnCarProjected",
        "impl ::servo_runtime::Dae for MassOnCarSubstituted",
        "impl ::servo_runtime::Dae for MassOnCarForward",
        "let p_alpha: f64 = params.alpha;",
        "let inv0: f64 = self.invariants[0];",
    ] {
        assert!(
            stdout.contains(expected),
            "missing `{expected}` in:\n{stdout}"
        );
    }
    // Every path outside the crate itself goes through servo_runtime or core.
    for line in stdout.lines() {
        if let Some(i) = line.find("::") {
            let before = &line[..i];
            assert!(
                !before.ends_with("std")
                    && !before.ends_with("servo_model")
                    && !before.ends_with("servo_cas"),
                "{line}"
            );
        }
    }
}
