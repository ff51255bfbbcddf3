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
//! nanoseconds per unit over the stages that stopped. RELIABILITY.md quotes these figures
//! for its time bound per input.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use servo_cas::CasError;
use servo_model::{AnalysisError, FormulationError, Kind, Model};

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

fn stages(model: &mut Model) -> Vec<Stage> {
    let mut out = Vec::new();
    let none = HashMap::new();
    let (r, time) = timed(|| servo_model::analyze(model, &none));
    out.push(Stage {
        name: "analyze".into(),
        work: r.as_ref().err().and_then(analysis_work),
        outcome: r.map(|_| "ok".into()).unwrap_or_else(|e| short(&e)),
        time,
    });
    let (r, time) = timed(|| servo_model::relative_degree(model, &none));
    out.push(Stage {
        name: "relative_degree".into(),
        work: r.as_ref().err().and_then(analysis_work),
        outcome: r.map(|_| "ok".into()).unwrap_or_else(|e| short(&e)),
        time,
    });
    for kind in Kind::ALL {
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
            let (r, time) = timed(|| servo_model::tape::build(model, &f, &none));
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
        model.cas.set_work_limit(limit);
        println!("\n{name}: compiled in {compile_time:.2?}");
        let mut total = compile_time;
        for s in stages(&mut model) {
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
}
