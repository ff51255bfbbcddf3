use std::collections::HashMap;
fn main() {
    for path in std::env::args().skip(1) {
        let src = std::fs::read_to_string(&path).unwrap();
        match servo_model::compile_source(&src, &HashMap::new()) {
            Err(d) => println!("{}", d.render(&path, &src)),
            Ok(ms) => {
                for m in ms {
                    println!("== {} {:?}", m.name, m.form);
                    let n = m.coordinates.len();
                    for i in 0..n {
                        let row: Vec<String> = m
                            .mass_matrix
                            .row(i)
                            .iter()
                            .map(|e| m.cas.print(*e))
                            .collect();
                        let b: Vec<String> = m
                            .input_matrix
                            .row(i)
                            .iter()
                            .map(|e| m.cas.print(*e))
                            .collect();
                        println!(
                            "  M[{i}] = {row:?}  q = {}  B = {b:?}",
                            m.cas.print(m.forces[i])
                        );
                    }
                    for c in &m.constraints {
                        println!("  c_g = {}", m.cas.print(*c));
                    }
                    for (w, f) in m.states.iter().zip(&m.dynamics) {
                        println!("  der({}) = {}", m.name_of(*w), m.cas.print(*f));
                    }
                    for o in &m.outputs {
                        println!("  {} = {}", o.name, m.cas.print(o.expr));
                    }
                }
            }
        }
    }
}
