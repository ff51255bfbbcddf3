//! The printed form of a large expression is byte-identical across processes and independent
//! of the arena's creation history.
//!
//! The CAS uses `std::collections::HashMap` internally (interning, memo tables, collecting
//! like terms). Its iteration order depends on a per-process random seed, so any output that
//! leaked that order would differ between two runs of the same program. To make that a real
//! threat, the test binary re-executes itself (`std::env::current_exe()`) twice with
//! [`CHILD_ENV`] set and a `--exact` filter selecting [`child_prints_pendulum_lagrangian`];
//! each child derives the Lagrangian and mass matrix of a 6-link planar pendulum chain and
//! prints them between marker lines. The parent asserts that both children (and the parent
//! itself, a third process) print the same, non-trivial text, and that the children really
//! had different hash seeds.
//!
//! Within one process, the child also derives everything a second time in a fresh arena
//! whose symbols are created in reverse order after some unrelated expressions (so every id
//! differs), and asserts the text is the same: creation history must not matter.

use std::collections::hash_map::RandomState;
use std::hash::BuildHasher;
use std::process::Command;

use servo_cas::{Cas, ExprId, Symbol};

/// Set in the child processes.
const CHILD_ENV: &str = "SERVO_CAS_DETERMINISM_CHILD";
/// The child's test function, as the test harness names it.
const CHILD_TEST: &str = "child_prints_pendulum_lagrangian";
const BEGIN: &str = "===== servo-cas determinism: begin =====";
const END: &str = "===== servo-cas determinism: end =====";
const SEED_PROBE: &str = "hash-seed-probe: ";

/// The number of links.
const LINKS: usize = 6;

/// Symbols of the pendulum: angles `th[i]`, rates `der(th[i])`, and `l`, `m`, `g`.
struct Symbols {
    th: Vec<Symbol>,
    dth: Vec<Symbol>,
    l: Symbol,
    m: Symbol,
    g: Symbol,
}

fn th_name(i: usize) -> String {
    format!("th[{}]", i + 1)
}

fn dth_name(i: usize) -> String {
    format!("der(th[{}])", i + 1)
}

/// The symbols, created in natural order or in reverse.
fn symbols(cas: &mut Cas, reverse: bool) -> Symbols {
    let mut names: Vec<String> = (0..LINKS).map(th_name).collect();
    names.extend((0..LINKS).map(dth_name));
    names.extend(["l", "m", "g"].map(String::from));
    if reverse {
        for n in names.iter().rev() {
            cas.symbol(n);
        }
    } else {
        for n in &names {
            cas.symbol(n);
        }
    }
    let get = |cas: &Cas, n: &str| cas.lookup_symbol(n).expect("created above");
    Symbols {
        th: (0..LINKS).map(|i| get(cas, &th_name(i))).collect(),
        dth: (0..LINKS).map(|i| get(cas, &dth_name(i))).collect(),
        l: get(cas, "l"),
        m: get(cas, "m"),
        g: get(cas, "g"),
    }
}

/// Unrelated expressions over the same symbols, so the pendulum's nodes get other ids and the
/// memo tables hold other entries.
fn clutter(cas: &mut Cas) {
    let sources = [
        "der(th[4])*sin(th[2] - th[5]) + m^3/l",
        "(th[1] + g)^5 - cos(th[6])^2*l",
        "sin(th[3])^2 + cos(th[3])^2 + m*l*der(th[2])^2/2",
        "exp(th[5]*g)/(1 + der(th[1])^2) + sqrt(l^2 + 1)",
    ];
    for src in sources {
        let e = cas.parse(src).expect("valid clutter");
        let x = cas.expand(e).expect("small expansion");
        let s = cas.simplify(x);
        for name in ["th[1]", "th[5]", "der(th[2])"] {
            let v = cas.symbol(name);
            let d = cas.diff(s, v);
            let _ = cas.expand(d);
        }
    }
}

/// `expand`, then `simplify`.
fn normal(cas: &mut Cas, e: ExprId) -> ExprId {
    let x = cas.expand(e).expect("pendulum expansions are small");
    cas.simplify(x)
}

/// The Lagrangian `L = T - V` and the mass matrix `M_ij = ∂²T/∂dth_i∂dth_j` of the chain,
/// printed one per line.
fn pendulum_text(cas: &mut Cas, s: &Symbols) -> String {
    let l = cas.sym_expr(s.l);
    let m = cas.sym_expr(s.m);
    let g = cas.sym_expr(s.g);
    let dth: Vec<ExprId> = s.dth.iter().map(|v| cas.sym_expr(*v)).collect();
    let half = cas.rational(1, 2);
    let mut t_terms = Vec::new();
    let mut v_terms = Vec::new();
    let (mut xj, mut yj) = (cas.zero(), cas.zero());
    for j in 0..LINKS {
        // x_j = Σ_{i≤j} l sin(th_i), y_j = -Σ_{i≤j} l cos(th_i)
        let th = cas.sym_expr(s.th[j]);
        let sin = cas.sin(th);
        let cos = cas.cos(th);
        let dx = cas.mul2(l, sin);
        let dy = cas.mul2(l, cos);
        xj = cas.add2(xj, dx);
        yj = cas.sub(yj, dy);
        // velocities by the chain rule: ẋ_j = Σ_i ∂x_j/∂th_i · dth_i
        let mut xdot = Vec::new();
        let mut ydot = Vec::new();
        for (&th_i, &dth_i) in s.th.iter().zip(&dth).take(j + 1) {
            let px = cas.diff(xj, th_i);
            let py = cas.diff(yj, th_i);
            xdot.push(cas.mul2(px, dth_i));
            ydot.push(cas.mul2(py, dth_i));
        }
        let xdot = cas.add(&xdot);
        let ydot = cas.add(&ydot);
        let x2 = cas.powi(xdot, 2);
        let y2 = cas.powi(ydot, 2);
        let v2 = cas.add2(x2, y2);
        t_terms.push(cas.mul(&[half, m, v2]));
        v_terms.push(cas.mul(&[m, g, yj]));
    }
    let t = cas.add(&t_terms);
    let v = cas.add(&v_terms);
    let lagrangian = cas.sub(t, v);
    let lagrangian = normal(cas, lagrangian);
    let mut out = format!("L = {}\n", cas.print(lagrangian));
    for i in 0..LINKS {
        let ti = cas.diff(t, s.dth[i]);
        for j in 0..LINKS {
            let mij = cas.diff(ti, s.dth[j]);
            let mij = normal(cas, mij);
            out.push_str(&format!("M[{}][{}] = {}\n", i + 1, j + 1, cas.print(mij)));
        }
    }
    out
}

/// The text derived in a fresh arena, symbols in natural order.
fn derive() -> String {
    let mut cas = Cas::new();
    let s = symbols(&mut cas, false);
    pendulum_text(&mut cas, &s)
}

/// The text derived in a fresh arena with another creation history.
fn derive_reversed() -> String {
    let mut cas = Cas::new();
    clutter(&mut cas);
    let s = symbols(&mut cas, true);
    clutter(&mut cas);
    pendulum_text(&mut cas, &s)
}

/// The child: asserts creation-history independence in-process, then (as a child) prints the
/// text and a probe of this process's hash seed between markers. Run directly, it is an
/// ordinary in-process test.
#[test]
fn child_prints_pendulum_lagrangian() {
    let a = derive();
    let b = derive_reversed();
    assert_eq!(
        a, b,
        "the printed form depends on the arena's creation history"
    );
    if std::env::var_os(CHILD_ENV).is_some() {
        println!("{SEED_PROBE}{}", RandomState::new().hash_one(0u64));
        println!("{BEGIN}");
        print!("{a}");
        println!("{END}");
    }
}

/// The child's output: the seed probe and the text between the markers.
fn run_child() -> (String, String) {
    let exe = std::env::current_exe().expect("path of the test binary");
    let out = Command::new(exe)
        .args(["--exact", CHILD_TEST, "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, "1")
        .output()
        .expect("run the test binary as a child");
    let stdout = String::from_utf8(out.stdout).expect("UTF-8 output");
    assert!(
        out.status.success(),
        "child failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    // The harness prints `test <name> ... ` on the same line, before the child's output.
    let probe = stdout
        .split_once(SEED_PROBE)
        .and_then(|(_, rest)| rest.lines().next())
        .unwrap_or_else(|| panic!("no seed probe in the child's output:\n{stdout}"))
        .to_owned();
    let start = stdout
        .find(BEGIN)
        .unwrap_or_else(|| panic!("no begin marker in the child's output:\n{stdout}"))
        + BEGIN.len()
        + 1;
    let end = stdout[start..]
        .find(END)
        .unwrap_or_else(|| panic!("no end marker in the child's output:\n{stdout}"))
        + start;
    (probe, stdout[start..end].to_owned())
}

#[test]
fn printed_form_is_identical_across_processes() {
    if std::env::var_os(CHILD_ENV).is_some() {
        return; // never recurse
    }
    let (probe1, text1) = run_child();
    let (probe2, text2) = run_child();
    assert_ne!(
        probe1, probe2,
        "the two children hashed with the same seed, so they do not test hash-order independence"
    );
    assert!(
        text1.len() > 1000,
        "the printed expression is too small to be a test ({} bytes):\n{text1}",
        text1.len()
    );
    assert!(
        text1 == text2,
        "the printed form differs between two processes:\n--- first\n{text1}\n--- second\n{text2}"
    );
    let here = derive();
    assert!(
        here == text1,
        "the parent prints differently from its children:\n--- parent\n{here}\n--- child\n{text1}"
    );
}
