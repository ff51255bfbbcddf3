//! The long run of the random valid-model generator (issue 9, reliability).
//!
//! ```sh
//! cargo run --release -p servo-model --example random_models -- --models 10000 --seed 1
//! ```
//!
//! Prints the models run, the outcome counts per stage (compiled, analysed, formulations
//! built per kind, tapes, finite-difference checks, solves, clean errors by kind), the
//! panics and other failures, and the maximum and p99.9 time per model. Every failing
//! model is saved to `random_model_failures/<seed>-<i>.servo` (with its failure in a
//! comment). A watchdog saves the model and exits with status 3 when one takes longer
//! than `--hang-seconds` (default 60). Single-threaded (the watchdog only sleeps).
//!
//! Each saved model's first line names its run seed; `--file F --seed <run seed>` reruns
//! that one model stage by stage (the harness draws parameters and trajectories from it).

#[path = "../tests/support/random_models.rs"]
mod random_models;

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use random_models::{Rng, generate, install_panic_hook, run};

fn main() {
    let mut models = 1000usize;
    let mut seed = 1u64;
    let mut hang = 60u64;
    let mut dir = String::from("random_model_failures");
    let mut file = None;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < args.len() {
        let v = args.get(i + 1).cloned().unwrap_or_default();
        match args[i].as_str() {
            "--models" => models = v.parse().expect("--models N"),
            "--seed" => seed = v.parse().expect("--seed S"),
            "--hang-seconds" => hang = v.parse().expect("--hang-seconds T"),
            "--out" => dir = v,
            "--file" => file = Some(v),
            // The CAS work budget per stage (default servo_cas::DEFAULT_WORK_LIMIT).
            "--work-limit" => random_models::WORK_LIMIT.store(
                v.parse().expect("--work-limit N"),
                std::sync::atomic::Ordering::Relaxed,
            ),
            other => {
                eprintln!(
                    "unknown argument `{other}`: --models N --seed S [--hang-seconds T] [--out DIR] [--work-limit N] | --file F [--seed RUN_SEED]"
                );
                std::process::exit(2);
            }
        }
        i += 2;
    }
    install_panic_hook();
    if let Some(path) = file {
        // One model from a file, stage by stage (set SERVO_RANDOM_TRACE=1 for the trace).
        let src = std::fs::read_to_string(&path).expect("readable model file");
        let out = run(&src, seed);
        println!("{:#?}", out);
        return;
    }

    // Watchdog: the start and source of the model in flight (`None` between two models).
    let in_flight: Arc<Mutex<Option<(Instant, String)>>> = Arc::new(Mutex::new(None));
    {
        let (in_flight, dir) = (in_flight.clone(), dir.clone());
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_millis(500));
                let hung = match in_flight.lock() {
                    Ok(slot) => slot
                        .as_ref()
                        .filter(|(start, _)| start.elapsed() > Duration::from_secs(hang))
                        .map(|(_, src)| src.clone()),
                    Err(_) => None,
                };
                if let Some(src) = hung {
                    let _ = std::fs::create_dir_all(&dir);
                    let path = format!("{dir}/hang-{seed}.servo");
                    let _ = std::fs::write(&path, &src);
                    eprintln!("HANG: a model ran over {hang} s; saved to {path}:\n{src}");
                    std::process::exit(3);
                }
            }
        });
    }

    let mut totals: BTreeMap<String, usize> = BTreeMap::new();
    let mut families: BTreeMap<&str, usize> = BTreeMap::new();
    let mut times = Vec::with_capacity(models);
    let mut failures = 0usize;
    let mut slowest = (Duration::ZERO, String::new());
    let t_all = Instant::now();
    let mut rng = Rng::new(seed);
    for i in 0..models {
        let (family, src) = generate(&mut rng);
        *families.entry(family).or_default() += 1;
        // The harness's own seed for this model: `--file F --seed <run seed>` reruns it.
        let run_seed = seed.wrapping_mul(1_000_003).wrapping_add(i as u64);
        if let Ok(mut slot) = in_flight.lock() {
            let header = format!("// model {i} of seed {seed} ({family}), run seed {run_seed}");
            *slot = Some((Instant::now(), format!("{header}\n{src}")));
        }
        let out = run(&src, run_seed);
        if let Ok(mut slot) = in_flight.lock() {
            *slot = None;
        }
        for (k, v) in &out.counts {
            *totals.entry(k.clone()).or_default() += v;
        }
        times.push(out.elapsed);
        if out.elapsed > slowest.0 {
            slowest = (out.elapsed, src.clone());
        }
        if !out.failures.is_empty() {
            failures += 1;
            let _ = std::fs::create_dir_all(&dir);
            let path = format!("{dir}/{seed}-{i}.servo");
            let mut text = format!("// model {i} of seed {seed} ({family}), run seed {run_seed}\n");
            for f in &out.failures {
                for line in f.lines() {
                    text += &format!("// {line}\n");
                }
            }
            text += &src;
            let _ = std::fs::write(&path, text);
            eprintln!(
                "model {i} ({family}) failed, saved to {path}: {}",
                out.failures[0].lines().next().unwrap_or("")
            );
        }
        if (i + 1) % 250 == 0 && i + 1 < models {
            // A partial summary, so that an interrupted run still reports what ran.
            println!("---- partial: after {} models", i + 1);
            summary(i + 1, seed, t_all, &families, failures, &totals, &times);
        }
    }
    summary(models, seed, t_all, &families, failures, &totals, &times);
    println!("slowest model ({:?}):\n{}", slowest.0, slowest.1);
}

fn summary(
    models: usize,
    seed: u64,
    t_all: Instant,
    families: &BTreeMap<&str, usize>,
    failures: usize,
    totals: &BTreeMap<String, usize>,
    times: &[Duration],
) {
    let mut times = times.to_vec();
    times.sort();
    let p = |q: f64| times[((times.len() as f64 * q).ceil() as usize).clamp(1, times.len()) - 1];
    println!(
        "random valid models: {models} run (seed {seed}) in {:.1} s",
        t_all.elapsed().as_secs_f64()
    );
    println!("families: {families:?}");
    println!("models with a failure (panic, FD mismatch, invalid model): {failures}");
    println!("panics: {}", totals.get("panic").copied().unwrap_or(0));
    if !times.is_empty() {
        println!(
            "time per model: median {:?}, p99 {:?}, p99.9 {:?}, max {:?}",
            p(0.5),
            p(0.99),
            p(0.999),
            times[times.len() - 1]
        );
    }
    println!("per-stage outcomes:");
    for (k, v) in totals {
        println!("  {k:<60} {v}");
    }
}
