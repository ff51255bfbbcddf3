//! The experiments of servo-seed take the model files where its references are computed:
//! the parameters the compiler sees (the files' defaults, with an experiment's parameter
//! values) are those the analytic references are evaluated at (Tables 2, 3 and 5, case 2
//! of Sect. 4.2). The references themselves never see the model files' numbers, so this is
//! what ties the two together.

use std::collections::HashMap;

use servo_seed::experiments::{
    CHAIN, MASS_ON_CAR, MASS_ON_CAR_EXTENDED, MASS_ON_CAR_REDUNDANT, ModelFile, chain, extended,
    mass_on_car,
};

/// The parameter values of `file` (with `consts`) at `values`, numerically.
fn parameters(
    file: ModelFile,
    consts: &[(&str, i64)],
    values: &[(&str, &str)],
) -> HashMap<String, f64> {
    let consts: HashMap<String, i64> = consts.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let mut models = servo_model::compile_source(file.source, &consts)
        .unwrap_or_else(|d| panic!("{}", d.render(file.path, file.source)));
    let model = models
        .remove(0)
        .with_parameters(values)
        .unwrap_or_else(|e| panic!("{}: {e}", file.path));
    model
        .parameters()
        .iter()
        .map(|p| {
            let v = model
                .cas()
                .eval_constant(p.value)
                .unwrap_or_else(|| panic!("{}: {} is not a constant", file.path, p.name));
            (p.name.clone(), v)
        })
        .collect()
}

fn check(what: &str, got: &HashMap<String, f64>, expected: &[(&str, f64)]) {
    for (name, value) in expected {
        let g = got
            .get(*name)
            .unwrap_or_else(|| panic!("{what}: no parameter {name}"));
        assert!(
            (g - value).abs() <= 1e-15 * value.abs(),
            "{what}: {name} = {g}, the reference takes {value}"
        );
    }
}

#[test]
fn table_2_is_the_mass_on_car_files_defaults() {
    let p = mass_on_car::TABLE_2;
    for file in [MASS_ON_CAR, MASS_ON_CAR_REDUNDANT] {
        check(
            file.path,
            &parameters(file, &[], &[]),
            // Eq. 4.7 is the flat case, α = 0.
            &[
                ("m1", p.m1),
                ("m2", p.m2),
                ("k", p.k),
                ("d", p.d),
                ("alpha", 0.0),
            ],
        );
    }
}

#[test]
fn table_3_and_case_2_are_the_extended_files_parameters() {
    for (what, values, p) in [
        ("Table 3", &[][..], extended::TABLE_3),
        ("case 2", &extended::CASE_2_VALUES[..], extended::CASE_2),
    ] {
        check(
            what,
            &parameters(MASS_ON_CAR_EXTENDED, &[], values),
            &[
                ("m1", p.m1),
                ("m2", p.m2),
                ("m3", p.m3),
                ("k1", p.k1),
                ("k2", p.k2),
                ("d1", p.d1),
                ("d2", p.d2),
                ("alpha", p.alpha),
            ],
        );
    }
}

#[test]
fn table_5_is_the_chain_files_defaults() {
    let p = chain::TABLE_5;
    for f in chain::LONG_CHAIN_MASSES {
        check(
            &format!("chain f = {f}"),
            &parameters(CHAIN, &[("f", f as i64)], &[]),
            &[
                ("m", p.m.to_f64()),
                ("k", p.k.to_f64()),
                ("d", p.d.to_f64()),
            ],
        );
    }
}
