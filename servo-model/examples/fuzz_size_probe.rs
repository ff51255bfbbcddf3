//! Times lowering and analysis of the chain at growing sizes (how the front end's size limits
//! were chosen): `cargo run --release -p servo-model --example fuzz_size_probe -- FILE f...` (`-`: the model's own sizes).
use std::collections::HashMap;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let src = std::fs::read_to_string(&args[0]).expect("a model file");
    for f in &args[1..] {
        // `-`: no override.
        let consts: HashMap<String, i64> = match f.parse::<i64>() {
            Ok(f) => [("f".to_string(), f)].into(),
            Err(_) => HashMap::new(),
        };
        let t0 = Instant::now();
        let models = servo_model::compile_source(&src, &consts);
        let t1 = t0.elapsed();
        match models {
            Err(d) => println!("f = {f}: lower {:.3} s, error: {d}", t1.as_secs_f64()),
            Ok(models) => {
                let t2 = Instant::now();
                let a = servo_model::analyze(&models[0]);
                println!(
                    "f = {f}: lower {:.3} s, analyze {:.3} s ({})",
                    t1.as_secs_f64(),
                    t2.elapsed().as_secs_f64(),
                    if a.is_ok() { "ok" } else { "error" }
                );
            }
        }
    }
}
