//! What the CAS work budget costs in time: every compiler stage of the models that swell
//! (the fuzzer's and the random-model generator's regressions), timed at the default budget.
//!
//! ```sh
//! cargo run --release -p servo-model --example budget_cost [-- --work-limit N]
//! ```
//!
//! Prints, per model and stage (analysis, relative degree, each formulation, each tape), the
//! outcome, the work done when the stage stopped at the budget, the time and the time per
//! unit of work; then the slowest stage, the slowest model (all its stages) and the range of
//! nanoseconds per unit over the stages that stopped. Then what the models of `models/` need:
//! the smallest budget each stage passes with (found by bisection, the work being
//! deterministic), and the compile time of a 64-link pendulum, the largest model within the
//! front end's limits. RELIABILITY.md quotes these figures for its time bound per input.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use servo_cas::CasError;
use servo_model::{AnalysisError, FormulationError, FormulationKind, Model};

/// A model that swells: its name, source and `const` overrides.
struct Case {
    name: &'static str,
    src: &'static str,
    consts: &'static [(&'static str, i64)],
}

const fn case(
    name: &'static str,
    src: &'static str,
    consts: &'static [(&'static str, i64)],
) -> Case {
    Case { name, src, consts }
}

const MODELS: &[Case] = &[
    case(
        "chain_sqrt_potential (f = 6)",
        include_str!("../tests/fuzz_regressions/chain_sqrt_potential.servo"),
        &[("f", 6)],
    ),
    case(
        "chain_exponential_potential (f = 6)",
        include_str!("../tests/fuzz_regressions/chain_exponential_potential.servo"),
        &[("f", 6)],
    ),
    case(
        "crane_exponential_potential",
        include_str!("../tests/fuzz_regressions/crane_exponential_potential.servo"),
        &[],
    ),
    case(
        "three_link_pendulum",
        include_str!("../tests/random_model_regressions/three_link_pendulum.servo"),
        &[],
    ),
    case(
        "chain_with_sine_output",
        include_str!("../tests/random_model_regressions/chain_with_sine_output.servo"),
        &[],
    ),
    case(
        "three_inclines",
        include_str!("../tests/random_model_regressions/three_inclines.servo"),
        &[],
    ),
    case(
        "four_inclines",
        include_str!("../tests/random_model_regressions/four_inclines.servo"),
        &[],
    ),
];

/// The work of a stage that stopped at the budget.
fn stopped(e: &CasError) -> Option<u64> {
    match e {
        CasError::TooLarge { work, .. } => Some(*work),
        _ => None,
    }
}

fn analysis_work(e: &AnalysisError) -> Option<u64> {
    match e {
        AnalysisError::Cas(c) => stopped(c),
        _ => None,
    }
}

struct Stage {
    name: String,
    outcome: String,
    work: Option<u64>,
    time: Duration,
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, Duration) {
    let start = Instant::now();
    let out = f();
    (out, start.elapsed())
}

fn stages(model: &Model) -> Vec<Stage> {
    let mut out = Vec::new();
    let (r, time) = timed(|| servo_model::analyze(model));
    out.push(Stage {
        name: "analyze".into(),
        work: r.as_ref().err().and_then(analysis_work),
        outcome: r.map(|_| "ok".into()).unwrap_or_else(|e| short(&e)),
        time,
    });
    let (r, time) = timed(|| servo_model::relative_degree(model));
    out.push(Stage {
        name: "relative_degree".into(),
        work: r.as_ref().err().and_then(analysis_work),
        outcome: r.map(|_| "ok".into()).unwrap_or_else(|e| short(&e)),
        time,
    });
    for kind in FormulationKind::ALL {
        let (r, time) = timed(|| servo_model::formulate(model, kind));
        let work = match &r {
            Err(FormulationError::Analysis(e)) => analysis_work(e),
            _ => None,
        };
        let outcome = match &r {
            Ok(_) => "ok".into(),
            Err(e) => short(e),
        };
        out.push(Stage {
            name: format!("formulate {}", kind.as_str()),
            outcome,
            work,
            time,
        });
        if let Ok(f) = r {
            let (r, time) = timed(|| servo_model::Compiled::new(f));
            out.push(Stage {
                name: format!("tape {}", kind.as_str()),
                outcome: r.map(|_| "ok".into()).unwrap_or_else(|e| short(&e)),
                work: None,
                time,
            });
        }
    }
    out
}

/// The first line of an error, at most 60 characters.
fn short(e: &dyn std::fmt::Display) -> String {
    let s = e.to_string();
    let line = s.lines().next().unwrap_or("");
    line.chars().take(60).collect()
}

fn main() {
    let mut limit = servo_cas::DEFAULT_WORK_LIMIT;
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.as_slice() {
        [] => {}
        [flag, n] if flag == "--work-limit" => match n.parse() {
            Ok(n) => limit = n,
            Err(e) => {
                eprintln!("--work-limit {n}: {e}");
                std::process::exit(2);
            }
        },
        _ => {
            eprintln!("usage: budget_cost [--work-limit N]");
            std::process::exit(2);
        }
    }
    println!("work budget per stage: {limit} units");
    let mut slowest_stage = (Duration::ZERO, String::new());
    let mut slowest_model = (Duration::ZERO, String::new());
    let mut per_unit: Vec<f64> = Vec::new();
    let mut overshoot: f64 = 0.0;
    for Case { name, src, consts } in MODELS {
        let consts: HashMap<String, i64> =
            consts.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        let (models, compile_time) = timed(|| servo_model::compile_source(src, &consts));
        let mut model = match models {
            Ok(mut m) => m.remove(0),
            Err(e) => {
                eprintln!("{name}: does not compile: {e}");
                std::process::exit(1);
            }
        };
        model = model.with_work_limit(limit);
        println!("\n{name}: compiled in {compile_time:.2?}");
        let mut total = compile_time;
        for s in stages(&model) {
            total += s.time;
            let work = match s.work {
                Some(w) => {
                    let ns = s.time.as_nanos() as f64 / w as f64;
                    per_unit.push(ns);
                    overshoot = overshoot.max(w as f64 / limit as f64 - 1.0);
                    format!("{w:>10} units, {ns:5.0} ns/unit")
                }
                None => String::new(),
            };
            println!(
                "  {:<22} {:>10.2?}  {:<40} {work}",
                s.name, s.time, s.outcome
            );
            if s.time > slowest_stage.0 {
                slowest_stage = (s.time, format!("{name}: {}", s.name));
            }
        }
        println!("  all stages: {total:.2?}");
        if total > slowest_model.0 {
            slowest_model = (total, name.to_string());
        }
    }
    per_unit.sort_by(f64::total_cmp);
    println!(
        "\nslowest stage: {:.2?} ({})",
        slowest_stage.0, slowest_stage.1
    );
    println!(
        "slowest model, all stages: {:.2?} ({})",
        slowest_model.0, slowest_model.1
    );
    if let (Some(lo), Some(hi)) = (per_unit.first(), per_unit.last()) {
        println!(
            "stages stopped at the budget: {}, {lo:.0}–{hi:.0} ns per unit, at most {:.2} % over the budget",
            per_unit.len(),
            overshoot * 100.0
        );
    }
    models_needs();
}

/// The smallest budget `passes` accepts, `None` if not even the default.
fn needed(passes: &dyn Fn(u64) -> bool) -> Option<u64> {
    let (mut lo, mut hi) = (0u64, servo_cas::DEFAULT_WORK_LIMIT);
    if !passes(hi) {
        return None;
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if passes(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// The stages of one model with what each needs: (stage, budget needed). Every trial runs
/// on a fresh copy (the memo tables of an arena that already ran a stage would make it
/// cheaper).
fn needs(model: &Model) -> Vec<(String, Option<u64>)> {
    let at = |limit: u64| model.with_work_limit(limit);
    let mut out = vec![
        (
            "analyze".to_string(),
            needed(&|limit| servo_model::analyze(&at(limit)).is_ok()),
        ),
        (
            "relative_degree".to_string(),
            needed(&|limit| servo_model::relative_degree(&at(limit)).is_ok()),
        ),
    ];
    for kind in FormulationKind::ALL {
        let Ok(form) = servo_model::formulate(model, kind) else {
            continue;
        };
        out.push((
            format!("formulate {}", kind.as_str()),
            needed(&|limit| servo_model::formulate(&at(limit), kind).is_ok()),
        ));
        // The programs compiled from the formulation, as the CLI does.
        out.push((
            format!("tape {}", kind.as_str()),
            needed(&|limit| {
                let mut f = form.clone();
                f.cas.set_work_limit(limit);
                servo_model::Compiled::new(f).is_ok()
            }),
        ));
    }
    out
}

/// The f-link planar pendulum chain (point masses, the first link driven), in the DSL.
fn pendulum_source(f: usize) -> String {
    let mut s = format!(
        "model Pendulum{f} {{\n    parameters {{ m = 1, l = 1, g = 9.81 }}\n    coordinates {{ {} }}\n    inputs {{ u }}\n",
        (1..=f)
            .map(|i| format!("th{i}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for j in 1..=f {
        let terms = |trig: &str| {
            (1..=j)
                .map(|i| format!("l * {trig}(th{i}) * der(th{i})"))
                .collect::<Vec<_>>()
                .join(" + ")
        };
        s += &format!(
            "    let vx{j} = {};\n    let vy{j} = {};\n",
            terms("cos"),
            terms("sin")
        );
    }
    let kinetic: Vec<String> = (1..=f)
        .map(|j| format!("m / 2 * (vx{j}^2 + vy{j}^2)"))
        .collect();
    let potential: Vec<String> = (1..=f)
        .map(|j| {
            let heights: Vec<String> = (1..=j).map(|i| format!("-l * cos(th{i})")).collect();
            format!("m * g * ({})", heights.join(" + "))
        })
        .collect();
    s += &format!(
        "    kinetic_energy = {};\n    potential_energy = {};\n    generalized_forces {{ th1 = u }}\n    outputs {{ z = th1 }}\n}}\n",
        kinetic.join(" + "),
        potential.join(" + ")
    );
    s
}

fn models_needs() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|x| x == "servo"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    println!(
        "\nthe budget the stages of models/ need (default {}):",
        servo_cas::DEFAULT_WORK_LIMIT
    );
    let mut most = (0u64, String::new());
    for path in files {
        let Ok(src) = std::fs::read_to_string(&path) else {
            continue;
        };
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let Ok(models) = servo_model::compile_source(&src, &HashMap::new()) else {
            println!("  {name}: does not compile");
            continue;
        };
        for model in &models {
            let needs = needs(model);
            let (stage, n) = needs
                .iter()
                .filter_map(|(s, n)| n.map(|n| (s.clone(), n)))
                .max_by_key(|(_, n)| *n)
                .unwrap_or_default();
            println!("  {name}: at most {n} units ({stage})");
            if n > most.0 {
                most = (n, format!("{name}, {stage}"));
            }
        }
    }
    println!("most: {} units ({})", most.0, most.1);
    let src = pendulum_source(64);
    let (r, time) = timed(|| servo_model::compile_source(&src, &HashMap::new()));
    println!(
        "64-link pendulum: compiled in {time:.2?} ({})",
        match r {
            Ok(_) => "ok".to_string(),
            Err(e) => short(&e),
        }
    );
}
