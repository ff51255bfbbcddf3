use std::collections::HashMap;
fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut params: Vec<(String, String)> = Vec::new();
    args.retain(|a| {
        if let Some((k, v)) = a.split_once('=') {
            params.push((k.into(), v.into()));
            false
        } else {
            true
        }
    });
    for path in args {
        let src = std::fs::read_to_string(&path).unwrap();
        let ms = match servo_model::compile_source(&src, &HashMap::new()) {
            Err(d) => {
                println!("{}", d.render(&path, &src));
                continue;
            }
            Ok(ms) => ms,
        };
        for mut m in ms {
            let mut ov = HashMap::new();
            for (k, v) in &params {
                if let Some(p) = m.parameter(k).map(|p| p.symbol) {
                    let e = servo_model::constant_value(&mut m.cas, v).unwrap();
                    ov.insert(p, e);
                }
            }
            let t = std::time::Instant::now();
            match servo_model::analyze(&m, &ov) {
                Err(e) => println!("{}: error {e}", m.name),
                Ok(a) => println!(
                    "{} P={:?} Pn={:?} rank={} {} r={:?} index={} internal={} zeros={:?} mp={:?}\n   G={:?}\n   {}\n   warn={:?} ({:.1?})",
                    a.model,
                    a.p,
                    a.p_numeric,
                    a.p_rank,
                    a.realization.as_str(),
                    a.relative_degree,
                    a.dae_index,
                    a.internal_dynamics_dim,
                    a.zero_dynamics_eigenvalues,
                    a.minimum_phase,
                    a.transfer_function,
                    a.verdict(),
                    a.warnings,
                    t.elapsed()
                ),
            }
        }
    }
}
