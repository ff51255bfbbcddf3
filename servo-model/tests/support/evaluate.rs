//! Models from source and their expressions at a point, for the tests that hold a model's
//! equations against a hand derivation.

use std::collections::HashMap;

use servo_cas::Symbol;
use servo_model::{Model, compile_source};

/// The one model of `src`.
pub fn model(src: &str) -> Model {
    compile_source(src, &HashMap::new())
        .unwrap_or_else(|d| panic!("{}", d.render("model", src)))
        .remove(0)
}

/// The model of `models/FILE`.
#[allow(dead_code)]
pub fn file_model(file: &str) -> Model {
    let path = format!("{}/../models/{file}", env!("CARGO_MANIFEST_DIR"));
    model(&std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}")))
}

/// The model's CAS values at a point: parameters at their defaults, then `values` by name
/// (coordinates, velocities `der(x)`, `t`).
pub fn point(m: &Model, values: &[(&str, f64)]) -> HashMap<Symbol, f64> {
    let mut at: HashMap<Symbol, f64> = m
        .parameters()
        .iter()
        .zip(m.parameter_numbers())
        .map(|(p, v)| (p.symbol, v))
        .collect();
    let symbols = m
        .coordinates()
        .iter()
        .chain(m.velocities())
        .copied()
        .chain([m.time()]);
    for s in symbols {
        if let Some((_, v)) = values.iter().find(|(n, _)| *n == m.name_of(s)) {
            at.insert(s, *v);
        }
    }
    at
}
