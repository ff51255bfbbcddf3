//! Print the implicit-Euler Newton matrix `∂F/∂w + (1/Δt) ∂F/∂ẇ` of each formulation of a
//! model, with the unknowns and equations in order, to hold against seed Eqs. 4.76–4.78:
//! `cargo run -p servo-model --example newton_matrix -- models/chain.servo`.
use std::collections::HashMap;

fn main() {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: newton_matrix FILE.servo");
        std::process::exit(2);
    };
    let src = match std::fs::read_to_string(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("cannot read {path}: {e}");
            std::process::exit(1);
        }
    };
    let models = match servo_model::compile_source(&src, &HashMap::new()) {
        Ok(m) => m,
        Err(d) => {
            eprint!("{}", d.render(&path, &src));
            std::process::exit(1);
        }
    };
    for model in models {
        let (forms, missing) = servo_model::available(&model);
        for f in forms {
            print!("{}", f.describe());
        }
        for (k, why) in missing {
            println!("{} / {}: {why}\n", model.name(), k.as_str());
        }
    }
}
