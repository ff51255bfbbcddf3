//! A structured generator of random valid models (DESIGN.md grammar) and the pipeline that
//! pushes one through compile → analyse → every formulation → tape → evaluation (with a
//! finite-difference check of the tape Jacobians) → a short solve. Shared by the CI smoke
//! test (tests/random_models.rs), the regressions (tests/random_model_regressions.rs) and
//! the long run (examples/random_models.rs).
//!
//! Expected outcome of every stage: `Ok` or a clean `Err`; a panic is a bug, and so is a
//! tape Jacobian that disagrees with finite differences of the tape residual.

#![allow(dead_code)]
// Index loops build the matrices row by row.
#![allow(clippy::needless_range_loop)]

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use servo_model::FormulationKind;
use servo_runtime::{
    Buffers, Dae, Integrator, Method, NewtonOptions, Smoothstep, consistent_initial_values,
    reference_signals,
};

#[path = "splitmix.rs"]
mod splitmix;

/// SplitMix64: small, deterministic, no dependency.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub fn next_u64(&mut self) -> u64 {
        splitmix::next(&mut self.0)
    }
    /// Uniform in `lo..=hi`.
    pub fn range(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next_u64() % (hi - lo + 1) as u64) as usize
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A decimal literal in [lo, hi] with two digits (exact rational in the DSL).
    pub fn decimal(&mut self, lo: f64, hi: f64) -> String {
        let v = lo + (hi - lo) * self.unit();
        format!("{:.2}", v)
    }
    pub fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.range(0, v.len() - 1)]
    }
}

/// The families of the generator.
pub const FAMILIES: [&str; 7] = [
    "chain_energy",
    "chain_explicit",
    "cart_pendulum",
    "incline",
    "redundant",
    "states",
    "actuated_chain",
];

/// A random model: (family, source).
pub fn generate(rng: &mut Rng) -> (&'static str, String) {
    let family = *rng.pick(&FAMILIES);
    let src = match family {
        "chain_energy" => chain_energy(rng),
        "chain_explicit" => chain_explicit(rng),
        "cart_pendulum" => cart_pendulum(rng),
        "incline" => incline(rng),
        "redundant" => redundant(rng),
        "states" => states(rng),
        _ => actuated_chain(rng),
    };
    (family, src)
}

struct Params(Vec<(String, String)>);

impl Params {
    fn add(&mut self, name: &str, value: String) -> String {
        self.0.push((name.to_string(), value));
        name.to_string()
    }
    fn render(&self) -> String {
        let v: Vec<String> = self.0.iter().map(|(n, v)| format!("{n} = {v}")).collect();
        format!("    parameters {{ {} }}\n", v.join(", "))
    }
}

/// `p` distinct indices out of `0..n`.
fn distinct(rng: &mut Rng, n: usize, p: usize) -> Vec<usize> {
    let mut all: Vec<usize> = (0..n).collect();
    for i in 0..n {
        let j = rng.range(i, n - 1);
        all.swap(i, j);
    }
    all.truncate(p);
    all
}

/// An output function of the coordinates `names`: a coordinate, a combination, or a
/// (mildly) nonlinear combination. `primary` is the coordinate it is built around.
fn output_expr(rng: &mut Rng, names: &[String], primary: usize, params: &mut Params) -> String {
    let x = &names[primary];
    match rng.range(0, 5) {
        0..=2 => x.clone(),
        3 => {
            let other = &names[rng.range(0, names.len() - 1)];
            let c = params.add(&format!("c{}", params.0.len()), rng.decimal(0.1, 1.5));
            if other == x {
                format!("{c} * {x}")
            } else {
                format!("{x} + {c} * {other}")
            }
        }
        4 => {
            let other = &names[rng.range(0, names.len() - 1)];
            format!("{x} - 0.5 * {other} + 0.25 * {x}")
        }
        _ => {
            let other = &names[rng.range(0, names.len() - 1)];
            format!("{x} + 0.1 * sin({other})")
        }
    }
}

fn outputs_section(exprs: &[String]) -> String {
    let v: Vec<String> = exprs
        .iter()
        .enumerate()
        .map(|(i, e)| format!("z{} = {e}", i + 1))
        .collect();
    format!("    outputs {{ {} }}\n", v.join(", "))
}

fn inputs_section(p: usize) -> String {
    let v: Vec<String> = (1..=p).map(|i| format!("u{i}")).collect();
    format!("    inputs {{ {} }}\n", v.join(", "))
}

/// A chain of 1..8 masses in energy form, with springs (some nonlinear), dampers, an
/// optional wall and inputs at random masses.
fn chain_energy(rng: &mut Rng) -> String {
    let n = rng.range(1, 8);
    let mut pr = Params(Vec::new());
    let names: Vec<String> = (1..=n).map(|i| format!("x{i}")).collect();
    let mut t = Vec::new();
    let mut v = Vec::new();
    let mut d = Vec::new();
    for (i, x) in names.iter().enumerate() {
        let m = pr.add(&format!("m{}", i + 1), rng.decimal(0.5, 3.0));
        t.push(format!("{m} / 2 * der({x})^2"));
        let k = pr.add(&format!("k{}", i + 1), rng.decimal(0.5, 10.0));
        let rel = if i == 0 {
            x.clone()
        } else {
            format!("({x} - {})", names[i - 1])
        };
        if i > 0 || rng.chance(0.8) {
            v.push(format!("{k} / 2 * {rel}^2"));
            if rng.chance(0.2) {
                v.push(format!("{k} / 40 * {rel}^4"));
            }
        }
        if rng.chance(0.5) {
            let dd = pr.add(&format!("d{}", i + 1), rng.decimal(0.0, 1.0));
            let drel = if i == 0 {
                format!("der({x})")
            } else {
                format!("(der({x}) - der({}))", names[i - 1])
            };
            d.push(format!("{dd} / 2 * {drel}^2"));
        }
    }
    if v.is_empty() {
        v.push("0".into());
    }
    let p = rng.range(1, n.min(3));
    let at = distinct(rng, n, p);
    let forces: Vec<String> = at
        .iter()
        .enumerate()
        .map(|(j, &i)| format!("{} = u{}", names[i], j + 1))
        .collect();
    let outs_at = distinct(rng, n, p);
    let outs: Vec<String> = outs_at
        .iter()
        .map(|&i| output_expr(rng, &names, i, &mut pr))
        .collect();
    let mut s = String::from("model ChainEnergy {\n");
    s += &pr.render();
    let _ = writeln!(s, "    coordinates {{ {} }}", names.join(", "));
    s += &inputs_section(p);
    let _ = writeln!(s, "    kinetic_energy = {};", t.join(" + "));
    let _ = writeln!(s, "    potential_energy = {};", v.join(" + "));
    if !d.is_empty() {
        let _ = writeln!(s, "    dissipation = {};", d.join(" + "));
    }
    let _ = writeln!(s, "    generalized_forces {{ {} }}", forces.join(", "));
    s += &outputs_section(&outs);
    s += "}\n";
    s
}

/// The chain of the DSL's `const` / `x[f]` / `sum` form, or an explicit mass matrix form.
fn chain_explicit(rng: &mut Rng) -> String {
    let n = rng.range(1, 8);
    if rng.chance(0.4) {
        // The indexed form of models/chain.servo.
        let out = rng.range(1, n);
        let at = rng.range(1, n);
        let (m, k, d) = (
            rng.decimal(0.5, 3.0),
            rng.decimal(0.5, 10.0),
            rng.decimal(0.0, 0.5),
        );
        return format!(
            "model Chain {{\n    const f = {n};\n    parameters {{ m = {m}, k = {k}, d = {d} }}\n    coordinates {{ x[f] }}\n    inputs {{ F }}\n    kinetic_energy = sum(i in 1..=f, m / 2 * der(x[i])^2);\n    potential_energy = k / 2 * x[1]^2 + sum(i in 2..=f, k / 2 * (x[i] - x[i-1])^2);\n    dissipation = d / 2 * der(x[1])^2 + sum(i in 2..=f, d / 2 * (der(x[i]) - der(x[i-1]))^2);\n    generalized_forces {{ x[{at}] = F }}\n    outputs {{ z = x[{out}] }}\n}}\n"
        );
    }
    let mut pr = Params(Vec::new());
    let names: Vec<String> = (1..=n).map(|i| format!("q{i}")).collect();
    // M: diagonal masses plus an optional coupling (positive definite: |c| < 1/2 min m).
    let masses: Vec<String> = (0..n)
        .map(|i| pr.add(&format!("m{}", i + 1), rng.decimal(1.0, 3.0)))
        .collect();
    let coupling = n > 1 && rng.chance(0.5);
    let alpha = if coupling {
        Some(pr.add("alpha", rng.decimal(0.0, 1.5)))
    } else {
        None
    };
    let mut rows = Vec::new();
    for i in 0..n {
        let mut r = Vec::new();
        for j in 0..n {
            if i == j {
                r.push(masses[i].clone());
            } else if let (Some(a), true) = (&alpha, i.abs_diff(j) == 1) {
                r.push(format!("0.3 * cos({a})"));
            } else {
                r.push("0".into());
            }
        }
        rows.push(format!("[{}]", r.join(", ")));
    }
    let mut q = Vec::new();
    for i in 0..n {
        let k = pr.add(&format!("k{}", i + 1), rng.decimal(0.5, 10.0));
        let mut f = format!("-{k} * {}", names[i]);
        if i > 0 {
            f += &format!(" + {k} * {}", names[i - 1]);
        }
        if rng.chance(0.3) {
            let dd = pr.add(&format!("d{}", i + 1), rng.decimal(0.0, 1.0));
            f += &format!(" - {dd} * der({})", names[i]);
        }
        if rng.chance(0.15) {
            f += &format!(" - 0.1 * sin({})", names[i]);
        }
        q.push(f);
    }
    let p = rng.range(1, n.min(3));
    let at = distinct(rng, n, p);
    let mut b = Vec::new();
    for i in 0..n {
        let r: Vec<String> = (0..p)
            .map(|j| {
                if at[j] == i {
                    "1".to_string()
                } else {
                    "0".to_string()
                }
            })
            .collect();
        b.push(format!("[{}]", r.join(", ")));
    }
    let outs_at = distinct(rng, n, p);
    let outs: Vec<String> = outs_at
        .iter()
        .map(|&i| output_expr(rng, &names, i, &mut pr))
        .collect();
    let mut s = String::from("model ChainExplicit {\n");
    s += &pr.render();
    let _ = writeln!(s, "    coordinates {{ {} }}", names.join(", "));
    s += &inputs_section(p);
    let _ = writeln!(s, "    mass_matrix {{ {} }}", rows.join(", "));
    let _ = writeln!(s, "    forces {{ {} }}", q.join(", "));
    let _ = writeln!(s, "    input_matrix {{ {} }}", b.join(", "));
    s += &outputs_section(&outs);
    s += "}\n";
    s
}

/// A cart with a chain of 1..3 pendulum links (minimal coordinates, nested trig in T).
fn cart_pendulum(rng: &mut Rng) -> String {
    // Three links are rare: their symbolic elimination nearly always spends the CAS work
    // budget (a clean `TooLarge`, but seconds per model).
    let links = if rng.chance(0.05) { 3 } else { rng.range(1, 2) };
    let mut pr = Params(Vec::new());
    let mc = pr.add("mc", rng.decimal(0.5, 5.0));
    let g = pr.add("g", "9.81".into());
    let mut names = vec!["xc".to_string()];
    for i in 1..=links {
        names.push(format!("phi{i}"));
    }
    // Position of link tip i: x = xc + Σ l_j sin(phi_j), y = -Σ l_j cos(phi_j).
    let mut lets = String::new();
    let mut t = vec![format!("{mc} / 2 * der(xc)^2")];
    let mut v = Vec::new();
    let mut vx = "der(xc)".to_string();
    let mut vy = "0".to_string();
    let mut px = "xc".to_string();
    let mut py = "0".to_string();
    for i in 1..=links {
        let m = pr.add(&format!("m{i}"), rng.decimal(0.2, 2.0));
        let l = pr.add(&format!("l{i}"), rng.decimal(0.3, 1.5));
        vx = format!("{vx} + {l} * cos(phi{i}) * der(phi{i})");
        vy = format!("{vy} + {l} * sin(phi{i}) * der(phi{i})");
        px = format!("{px} + {l} * sin(phi{i})");
        py = format!("{py} - {l} * cos(phi{i})");
        let _ = writeln!(lets, "    let vx{i} = {vx};\n    let vy{i} = {vy};");
        t.push(format!("{m} / 2 * (vx{i}^2 + vy{i}^2)"));
        v.push(format!("{m} * {g} * ({py})"));
    }
    let mut d = Vec::new();
    if rng.chance(0.5) {
        let dd = pr.add("dc", rng.decimal(0.0, 1.0));
        d.push(format!("{dd} / 2 * der(xc)^2"));
    }
    if rng.chance(0.3) {
        let dd = pr.add("dp", rng.decimal(0.0, 0.5));
        d.push(format!("{dd} / 2 * der(phi1)^2"));
    }
    let two_inputs = links >= 1 && rng.chance(0.3);
    let (p, forces) = if two_inputs {
        (2, "xc = u1, phi1 = u2".to_string())
    } else {
        (1, "xc = u1".to_string())
    };
    let mut outs = vec![match rng.range(0, 2) {
        0 => "xc".to_string(),
        1 => px.clone(),
        _ => output_expr(rng, &names, 0, &mut pr),
    }];
    if p == 2 {
        outs.push("phi1".into());
    }
    let mut s = String::from("model CartPendulum {\n");
    s += &pr.render();
    let _ = writeln!(s, "    coordinates {{ {} }}", names.join(", "));
    s += &inputs_section(p);
    s += &lets;
    let _ = writeln!(s, "    kinetic_energy = {};", t.join(" + "));
    let _ = writeln!(s, "    potential_energy = {};", v.join(" + "));
    if !d.is_empty() {
        let _ = writeln!(s, "    dissipation = {};", d.join(" + "));
    }
    let _ = writeln!(s, "    generalized_forces {{ {forces} }}");
    s += &outputs_section(&outs);
    s += "}\n";
    s
}

/// A car with 1..4 bodies on inclines of random angle (cos/sin of parameters), the
/// mass-on-car of seed Sect. 4.1 extended.
fn incline(rng: &mut Rng) -> String {
    let bodies = rng.range(1, 4);
    let mut pr = Params(Vec::new());
    let m0 = pr.add("m0", rng.decimal(0.5, 3.0));
    let mut names = vec!["x0".to_string()];
    let mut t = vec![format!("{m0} / 2 * der(x0)^2")];
    let mut v = Vec::new();
    let mut d = Vec::new();
    let mut lets = String::new();
    let mut vx = "der(x0)".to_string();
    let mut vy = "0".to_string();
    let mut pos = "x0".to_string();
    for i in 1..=bodies {
        let s = format!("s{i}");
        names.push(s.clone());
        let m = pr.add(&format!("m{i}"), rng.decimal(0.5, 3.0));
        let k = pr.add(&format!("k{i}"), rng.decimal(0.5, 10.0));
        let a = pr.add(&format!("a{i}"), rng.decimal(0.0, 1.4));
        vx = format!("{vx} + der({s}) * cos({a})");
        vy = format!("{vy} + der({s}) * sin({a})");
        pos = format!("{pos} + {s} * cos({a})");
        let _ = writeln!(lets, "    let vx{i} = {vx};\n    let vy{i} = {vy};");
        t.push(format!("{m} / 2 * (vx{i}^2 + vy{i}^2)"));
        v.push(format!("{k} / 2 * {s}^2"));
        if rng.chance(0.5) {
            let dd = pr.add(&format!("d{i}"), rng.decimal(0.0, 1.0));
            d.push(format!("{dd} / 2 * der({s})^2"));
        }
    }
    let out = match rng.range(0, 2) {
        0 => pos,
        1 => "x0".to_string(),
        _ => output_expr(rng, &names, 0, &mut pr),
    };
    let mut s = String::from("model Incline {\n");
    s += &pr.render();
    let _ = writeln!(s, "    coordinates {{ {} }}", names.join(", "));
    s += &inputs_section(1);
    s += &lets;
    let _ = writeln!(s, "    kinetic_energy = {};", t.join(" + "));
    let _ = writeln!(s, "    potential_energy = {};", v.join(" + "));
    if !d.is_empty() {
        let _ = writeln!(s, "    dissipation = {};", d.join(" + "));
    }
    s += "    generalized_forces { x0 = u1 }\n";
    s += &outputs_section(&[out]);
    s += "}\n";
    s
}

/// Redundant coordinates with geometric constraints: a cart with a point-mass pendulum in
/// (x, y) (rope of fixed length), a crane with a winch, or a mass on an incline.
fn redundant(rng: &mut Rng) -> String {
    let mut pr = Params(Vec::new());
    match rng.range(0, 2) {
        0 => {
            let mc = pr.add("mc", rng.decimal(0.5, 5.0));
            let m = pr.add("m", rng.decimal(0.2, 2.0));
            let l = pr.add("l", rng.decimal(0.5, 2.0));
            let g = pr.add("g", "9.81".into());
            let k = pr.add("k", rng.decimal(0.0, 5.0));
            let out = match rng.range(0, 2) {
                0 => "xc",
                1 => "xp",
                _ => "xp + 0.5 * xc",
            };
            let mut s = String::from("model CartRope {\n");
            s += &pr.render();
            s += "    coordinates { xc, xp, yp }\n    inputs { u1 }\n";
            let _ = writeln!(
                s,
                "    kinetic_energy = {mc} / 2 * der(xc)^2 + {m} / 2 * (der(xp)^2 + der(yp)^2);"
            );
            let _ = writeln!(s, "    potential_energy = {m} * {g} * yp + {k} / 2 * xc^2;");
            s += "    generalized_forces { xc = u1 }\n";
            let _ = writeln!(s, "    constraints {{ (xp - xc)^2 + yp^2 - {l}^2 }}");
            let _ = writeln!(s, "    outputs {{ z1 = {out} }}");
            s += "}\n";
            s
        }
        1 => {
            let mc = pr.add("mc", rng.decimal(1.0, 10.0));
            let j = pr.add("J", rng.decimal(0.2, 2.0));
            let ml = pr.add("mL", rng.decimal(0.5, 3.0));
            let g = pr.add("g", "9.81".into());
            let mut s = String::from("model Crane {\n");
            s += &pr.render();
            s += "    coordinates { xc, l, xL, yL }\n    inputs { F1, F2 }\n";
            let _ = writeln!(
                s,
                "    kinetic_energy = {mc}/2*der(xc)^2 + {j}/2*der(l)^2 + {ml}/2*(der(xL)^2 + der(yL)^2);"
            );
            let _ = writeln!(s, "    potential_energy = {ml}*{g}*yL;");
            s += "    generalized_forces { xc = F1, l = F2 }\n";
            s += "    constraints { (xL - xc)^2 + yL^2 - l^2 }\n";
            let outs = if rng.chance(0.5) {
                "zx = xL, zy = yL"
            } else {
                "zx = xL + 0.5 * xc, zy = yL"
            };
            let _ = writeln!(s, "    outputs {{ {outs} }}");
            s += "}\n";
            s
        }
        _ => {
            let m1 = pr.add("m1", rng.decimal(0.5, 3.0));
            let m2 = pr.add("m2", rng.decimal(0.5, 3.0));
            let k = pr.add("k", rng.decimal(0.5, 10.0));
            let d = pr.add("d", rng.decimal(0.0, 1.0));
            let a = pr.add("alpha", rng.decimal(0.0, 1.4));
            let g = pr.add("g", "9.81".into());
            let mut s = String::from("model InclineRedundant {\n");
            s += &pr.render();
            s += "    coordinates { x1, x2, y2 }\n    inputs { F }\n";
            let _ = writeln!(s, "    let s1 = (x2 - x1) * cos({a}) + y2 * sin({a});");
            let _ = writeln!(
                s,
                "    let ds1 = (der(x2) - der(x1)) * cos({a}) + der(y2) * sin({a});"
            );
            let _ = writeln!(
                s,
                "    kinetic_energy = {m1} / 2 * der(x1)^2 + {m2} / 2 * (der(x2)^2 + der(y2)^2);"
            );
            let _ = writeln!(
                s,
                "    potential_energy = {k} / 2 * s1^2 - {m2} * {g} * sin({a}) * s1 + {m2} * {g} * y2;"
            );
            let _ = writeln!(s, "    dissipation = {d} / 2 * ds1^2;");
            s += "    generalized_forces { x1 = F }\n";
            let _ = writeln!(
                s,
                "    constraints {{ (x2 - x1) * sin({a}) - y2 * cos({a}) }}"
            );
            let out = *rng.pick(&["x2", "x1", "x1 + 0.5 * x2"]);
            let _ = writeln!(s, "    outputs {{ z = {out} }}");
            s += "}\n";
            s
        }
    }
}

/// First-order states only: integrator chains of random length, lags, mild nonlinearity.
fn states(rng: &mut Rng) -> String {
    let n = rng.range(1, 8);
    let mut pr = Params(Vec::new());
    let names: Vec<String> = (1..=n).map(|i| format!("w{i}")).collect();
    let p = rng.range(1, n.min(2));
    // Split the states into p chains; the last state of chain j gets input j.
    let mut ends = distinct(rng, n - 1, p - 1.min(n - 1));
    ends.truncate(p - 1);
    ends.push(n - 1);
    ends.sort_unstable();
    ends.dedup();
    let p = ends.len();
    let mut dyns = Vec::new();
    let mut chain = 0;
    for i in 0..n {
        let a = pr.add(&format!("a{}", i + 1), rng.decimal(0.0, 2.0));
        let mut e = format!("-{a} * {}", names[i]);
        if rng.chance(0.2) {
            e += &format!(" + 0.1 * cos({})", names[i]);
        }
        if ends[chain] == i {
            let b = pr.add(&format!("b{}", i + 1), rng.decimal(0.5, 2.0));
            e += &format!(" + {b} * u{}", chain + 1);
            chain += 1;
        } else {
            e += &format!(" + {}", names[i + 1]);
        }
        dyns.push(format!("der({}) = {e}", names[i]));
    }
    // Outputs: the first state of each chain (or a combination).
    let mut starts = vec![0];
    for e in &ends[..p - 1] {
        starts.push(e + 1);
    }
    let outs: Vec<String> = starts
        .iter()
        .map(|&i| output_expr(rng, &names, i, &mut pr))
        .collect();
    let mut s = String::from("model States {\n");
    s += &pr.render();
    let _ = writeln!(s, "    states {{ {} }}", names.join(", "));
    s += &inputs_section(p);
    let _ = writeln!(s, "    dynamics {{ {} }}", dyns.join(", "));
    s += &outputs_section(&outs);
    s += "}\n";
    s
}

/// A chain of masses driven through a first-order actuator state (seed Sect. 4.4): the
/// actuator position w follows u with a lag, a spring couples it to the first mass.
fn actuated_chain(rng: &mut Rng) -> String {
    let n = rng.range(1, 6);
    let mut pr = Params(Vec::new());
    let tau = pr.add("tau", rng.decimal(0.05, 1.0));
    let ka = pr.add("ka", rng.decimal(1.0, 10.0));
    let names: Vec<String> = (1..=n).map(|i| format!("x{i}")).collect();
    let mut t = Vec::new();
    let mut v = vec![format!("{ka} / 2 * (x1 - w)^2")];
    for (i, x) in names.iter().enumerate() {
        let m = pr.add(&format!("m{}", i + 1), rng.decimal(0.5, 3.0));
        t.push(format!("{m} / 2 * der({x})^2"));
        if i > 0 {
            let k = pr.add(&format!("k{}", i + 1), rng.decimal(0.5, 10.0));
            v.push(format!("{k} / 2 * ({x} - {})^2", names[i - 1]));
        }
    }
    let primary = rng.range(0, n - 1);
    let out = output_expr(rng, &names, primary, &mut pr);
    let mut s = String::from("model ActuatedChain {\n");
    s += &pr.render();
    let _ = writeln!(s, "    coordinates {{ {} }}", names.join(", "));
    s += "    states { w }\n    inputs { u1 }\n";
    let _ = writeln!(s, "    kinetic_energy = {};", t.join(" + "));
    let _ = writeln!(s, "    potential_energy = {};", v.join(" + "));
    let _ = writeln!(s, "    dynamics {{ der(w) = (u1 - w) / {tau} }}");
    s += &outputs_section(&[out]);
    s += "}\n";
    s
}

// ---- the pipeline ---------------------------------------------------------------------

/// What happened to one model, stage by stage. Counters are keyed by a short label
/// (`stage:outcome`), so the long run can sum them.
#[derive(Debug, Default, Clone)]
pub struct Outcome {
    pub counts: BTreeMap<String, usize>,
    /// A bug: a panic (message, location) or a Jacobian mismatch.
    pub failures: Vec<String>,
    pub elapsed: Duration,
}

impl Outcome {
    fn count(&mut self, key: impl Into<String>) {
        let key = key.into();
        if std::env::var_os("SERVO_RANDOM_TRACE").is_some() {
            eprintln!("[trace] {key}");
        }
        *self.counts.entry(key).or_default() += 1;
    }
}

/// The variant name of an error's Debug form (`Cas(ExpressionSwell { .. })` →
/// `Cas(ExpressionSwell)`).
pub fn variant(debug: &str) -> String {
    let mut out = String::new();
    let mut rest = debug;
    loop {
        let cut = rest.find(['(', ' ', '{', '"']).unwrap_or(rest.len());
        out.push_str(&rest[..cut]);
        if rest[cut..].starts_with('(') {
            let inner = &rest[cut + 1..];
            if inner.starts_with(|c: char| c.is_ascii_uppercase()) {
                out.push('(');
                rest = inner;
                continue;
            }
        }
        break;
    }
    let opens = out.matches('(').count();
    for _ in 0..opens {
        out.push(')');
    }
    out
}

static PANIC: Mutex<Option<String>> = Mutex::new(None);

/// The CAS work budget given to every model (0: the default,
/// `servo_cas::DEFAULT_WORK_LIMIT`). The debug-build smoke test lowers it to stay fast.
pub static WORK_LIMIT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Whether to also call `servo_model::available` (every formulation a second time) and
/// compare it with `formulate`; the debug smoke test skips it.
pub static CHECK_AVAILABLE: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(true);

/// Install a panic hook that records the message, location and backtrace instead of
/// printing them (call once).
pub fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let bt = std::backtrace::Backtrace::force_capture();
        let msg = format!("{info}\n{bt}");
        if let Ok(mut p) = PANIC.lock() {
            *p = Some(msg);
        }
    }));
}

/// Run `f`, turning a panic into `Err(message)`.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|e| {
        let hooked = PANIC.lock().ok().and_then(|mut p| p.take());
        hooked.unwrap_or_else(|| {
            e.downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| e.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "panic".into())
        })
    })
}

/// The whole pipeline for one source; `seed` drives the random evaluation points.
pub fn run(src: &str, seed: u64) -> Outcome {
    let start = Instant::now();
    let mut out = Outcome::default();
    let mut rng = Rng::new(seed ^ 0xA5A5);
    match guarded(|| pipeline(src, &mut rng, &mut out)) {
        Ok(()) => {}
        Err(msg) => {
            out.count("panic");
            out.failures.push(format!("panic: {msg}"));
        }
    }
    out.elapsed = start.elapsed();
    out
}

fn pipeline(src: &str, rng: &mut Rng, out: &mut Outcome) {
    let models = match servo_model::compile_source(src, &HashMap::new()) {
        Ok(m) => m,
        Err(d) => {
            out.count("compile:err");
            out.failures
                .push(format!("generator produced an invalid model: {d:?}"));
            return;
        }
    };
    out.count("compile:ok");
    for mut model in models {
        let limit = WORK_LIMIT.load(std::sync::atomic::Ordering::Relaxed);
        if limit > 0 {
            model = model.with_work_limit(limit);
        }
        match servo_model::analyze(&model) {
            Ok(_) => out.count("analyze:ok"),
            Err(e) => out.count(format!("analyze:err:{}", variant(&format!("{e:?}")))),
        }
        let mut built = Vec::new();
        for kind in FormulationKind::ALL {
            match servo_model::formulate(&model, kind) {
                Ok(f) => {
                    out.count(format!("formulate:{}:ok", kind.as_str()));
                    built.push(f);
                }
                Err(e) => out.count(format!(
                    "formulate:{}:err:{}",
                    kind.as_str(),
                    variant(&format!("{e:?}"))
                )),
            }
        }
        if CHECK_AVAILABLE.load(std::sync::atomic::Ordering::Relaxed) {
            let (ok, _not) = servo_model::available(&model);
            let a: Vec<FormulationKind> = ok.iter().map(|f| f.kind).collect();
            let b: Vec<FormulationKind> = built.iter().map(|f| f.kind).collect();
            if a != b {
                out.failures
                    .push(format!("available() gives {a:?}, formulate() gives {b:?}"));
            }
        }
        for f in &built {
            let kind = f.kind.as_str();
            let mut dae = match servo_model::Compiled::new(f.clone())
                .map(|c| servo_model::backend::tape::build(&c))
            {
                Ok(d) => {
                    out.count(format!("tape:{kind}:ok"));
                    d
                }
                Err(e) => {
                    out.count(format!("tape:{kind}:err:{}", variant(&format!("{e:?}"))));
                    continue;
                }
            };
            if let Some(m) = check_jacobians(&mut dae, rng) {
                out.count(format!("fd:{kind}:mismatch"));
                out.failures.push(format!("{kind}: {m}"));
            } else {
                out.count(format!("fd:{kind}:ok"));
            }
            for (mname, method) in [("ie", Method::ImplicitEuler), ("bdf2", Method::Bdf(2))] {
                match solve(&mut dae, method, rng) {
                    Ok(()) => out.count(format!("solve:{kind}:{mname}:ok")),
                    Err(e) => out.count(format!("solve:{kind}:{mname}:err:{e}")),
                }
            }
        }
    }
}

/// Central differences of the tape residual against the tape Jacobians at random points;
/// `Some(description)` on a mismatch.
fn check_jacobians<D: Dae>(dae: &mut D, rng: &mut Rng) -> Option<String> {
    let n = dae.dimension();
    let kn = dae.known_len();
    for _ in 0..2 {
        let w: Vec<f64> = (0..n).map(|_| rng.unit() - 0.5).collect();
        let wd: Vec<f64> = (0..n).map(|_| rng.unit() - 0.5).collect();
        let k: Vec<f64> = (0..kn).map(|_| rng.unit() - 0.5).collect();
        let t = rng.unit();
        let mut dw = vec![0.0; n * n];
        let mut dwd = vec![0.0; n * n];
        dae.jacobians(t, &w, &wd, &k, &mut dw, &mut dwd);
        let mut f0 = vec![0.0; n];
        dae.residual(t, &w, &wd, &k, &mut f0);
        if f0.iter().chain(&dw).chain(&dwd).any(|x| !x.is_finite()) {
            // Possible at a random point (a singular denominator); not a mismatch.
            continue;
        }
        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
        for (which, jac) in [(0, &dw), (1, &dwd)] {
            for c in 0..n {
                let h = 1e-6;
                let (mut wp, mut wm) = (w.clone(), w.clone());
                let (mut dp, mut dm) = (wd.clone(), wd.clone());
                if which == 0 {
                    wp[c] += h;
                    wm[c] -= h;
                } else {
                    dp[c] += h;
                    dm[c] -= h;
                }
                dae.residual(t, &wp, &dp, &k, &mut fp);
                dae.residual(t, &wm, &dm, &k, &mut fm);
                for r in 0..n {
                    let fd = (fp[r] - fm[r]) / (2.0 * h);
                    let an = jac[r * n + c];
                    let scale = 1.0 + an.abs() + f0[r].abs();
                    if (fd - an).abs() > 1e-4 * scale {
                        return Some(format!(
                            "{} [{r}][{c}] tape {an} vs finite differences {fd}",
                            if which == 0 { "dF/dw" } else { "dF/dwdot" }
                        ));
                    }
                }
            }
        }
    }
    None
}

/// 20 steps at Δt = 0.01 from consistent initial values, a smoothstep reference per output
/// (inputs 0 for the forward model). The error is a short label.
fn solve<D: Dae + Clone>(dae: &mut D, method: Method, rng: &mut Rng) -> Result<(), String> {
    let n = dae.dimension();
    let kn = dae.known_len();
    let orders = dae.reference_orders().to_vec();
    let trajectories: Vec<Smoothstep> = orders
        .iter()
        .map(|&o| {
            let z1 = 0.05 + 0.3 * rng.unit();
            Smoothstep::new(0.0, z1, 0.0, 0.2, o.clamp(1, Smoothstep::MAX_S))
                .map_err(|e| format!("trajectory {e}"))
        })
        .collect::<Result<_, _>>()?;
    let known = |t: f64, k: &mut [f64]| {
        if trajectories.is_empty() {
            k.iter_mut().for_each(|x| *x = 0.0);
            return;
        }
        reference_signals(&trajectories, &orders, t, k);
    };
    let mut real = vec![0.0; Buffers::real_len(n, kn)];
    let mut pivots = vec![0; Buffers::pivots_len(n)];
    let options = NewtonOptions::default();
    let mut k = vec![0.0; kn];
    known(0.0, &mut k);
    let mut w = vec![0.0; n];
    let mut init = Err(servo_runtime::SolveError::BadArgument("none"));
    for guess in 0..2 {
        w.iter_mut().for_each(|x| *x = guess as f64);
        init = consistent_initial_values(
            dae,
            0.0,
            &k,
            &mut w,
            &mut Buffers {
                real: &mut real,
                pivots: &mut pivots,
            },
            options,
        );
        if init.is_ok() {
            break;
        }
    }
    init.map_err(|e| format!("init:{}", variant(&format!("{e:?}"))))?;
    let mut it = Integrator::new(
        dae.clone(),
        method,
        options,
        0.0,
        &w,
        Buffers {
            real: &mut real,
            pivots: &mut pivots,
        },
    )
    .map_err(|e| format!("new:{}", variant(&format!("{e:?}"))))?;
    for _ in 0..20 {
        let before_t = it.time();
        let before_steps = it.steps();
        let before: Vec<f64> = it.state().to_vec();
        if let Err(e) = it.step_with(0.01, known) {
            // The documented guarantee: a failed step leaves the integrator where it was.
            if it.time() != before_t || it.steps() != before_steps || it.state() != &before[..] {
                panic!("a failed step moved the integrator: {e}");
            }
            return Err(format!("step:{}", variant(&format!("{e:?}"))));
        }
        if it.state().iter().any(|x| !x.is_finite()) {
            panic!("an accepted step has a non-finite state");
        }
    }
    Ok(())
}
