//! Every `.servo` file in `models/` parses, holds exactly one model, documented with `///`,
//! and the model is named after the file (`mass_on_car_redundant.servo` → `MassOnCarRedundant`);
//! every one compiles through the front end, and a `--const` override takes effect. (The
//! front end's errors are the cases of `docs/examples/errors/`, checked by
//! `servo-cli/tests/dsl_errors.rs`.)

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use servo_model::{compile_source, parse_source};

/// The `.servo` files of `models/`, sorted.
fn model_files() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "servo"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no .servo files in {}", dir.display());
    files
}

/// `mass_on_car_redundant` → `MassOnCarRedundant`, `actuator_velocity0` → `ActuatorVelocity0`.
fn camel_case(stem: &str) -> String {
    stem.split('_')
        .map(|part| {
            let mut chars = part.chars();
            match chars.next() {
                Some(c) => c.to_uppercase().chain(chars).collect(),
                None => String::new(),
            }
        })
        .collect()
}

#[test]
fn camel_case_of_file_names() {
    assert_eq!(camel_case("mass_on_car_redundant"), "MassOnCarRedundant");
    assert_eq!(camel_case("actuator_velocity0"), "ActuatorVelocity0");
    assert_eq!(camel_case("chain"), "Chain");
}

#[test]
fn every_model_file_parses() {
    let files = model_files();
    let mut failures = Vec::new();
    for path in &files {
        let file = format!("models/{}", path.file_name().unwrap().to_string_lossy());
        let source = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let models = match parse_source(&source) {
            Ok(models) => models,
            Err(diags) => {
                failures.push(diags.render(&file, &source));
                continue;
            }
        };
        if models.len() != 1 {
            failures.push(format!(
                "{file}: expected exactly one model, found {}",
                models.len()
            ));
            continue;
        }
        let model = &models[0];
        let stem = path.file_stem().unwrap().to_string_lossy();
        let expected = camel_case(&stem);
        if model.name != expected {
            failures.push(format!(
                "{file}: the model is named `{}`, expected `{expected}` after the file name",
                model.name
            ));
        }
        if model.doc.is_empty() {
            failures.push(format!(
                "{file}: model `{}` has no `///` doc comment",
                model.name
            ));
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

#[test]
fn every_model_file_compiles() {
    let files = model_files();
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

/// `--const f=3` (the file form's `const f = 3`) sizes the chain with three masses. (An
/// override that names no `const` is the error case `const_override_unknown`.)
#[test]
fn a_const_override_takes_effect() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/chain.servo");
    let src = std::fs::read_to_string(&path).expect("models/chain.servo");
    let consts = HashMap::from([("f".to_owned(), 3)]);
    let models = compile_source(&src, &consts).expect("--const f=3 compiles");
    assert_eq!(models[0].coordinates().len(), 3);
    let models = compile_source(&src, &HashMap::new()).expect("the default compiles");
    assert_eq!(models[0].coordinates().len(), 2);
}
