//! The long fuzz run of the front end (parser + lowering + analysis); the CI smoke test is
//! `tests/fuzz_front_end.rs`, over the same generator (`tests/fuzz_gen/mod.rs`).
//!
//! ```sh
//! cargo run --release -p servo-model --example fuzz_front_end -- \
//!     --inputs 1000000 --seed 1 [--category bytes|tokens|mutations|grammar] [--out fuzz-out] [--bound-ms 2000]
//!     [--start 0] [--hang-s 10]
//! ```
//!
//! Prints, per category and in total: inputs run, outcomes, panics, and the max, p99.9 and
//! median time per input; saves every panicking input (and every input over the time bound)
//! to `--out` as `{panic,slow}-<category>-<seed>-<index>.servo` (with the `--const`
//! overrides and the panic message in a `.txt` beside it). A watchdog thread saves the input
//! in flight as `hang-….servo` if it runs for more than `--hang-s` (10 s), prints the figures
//! so far and exits 3 with the index to resume from (`--start I` replays the generator to
//! input I without running the inputs before it). Exits 1 if any input panicked or went over
//! the bound. Single-threaded (one core).

#[path = "../tests/fuzz_gen/mod.rs"]
mod fuzz_gen;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use fuzz_gen::{Category, Input, Rng, Stats};

/// The input being run: since when, its index, its file stem, and the input.
type InFlight = Arc<Mutex<Option<(Instant, usize, String, Input)>>>;

struct Args {
    inputs: usize,
    seed: u64,
    categories: Vec<Category>,
    out: PathBuf,
    bound: Duration,
    start: usize,
    hang: Duration,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        inputs: 10_000,
        seed: 1,
        categories: Category::ALL.to_vec(),
        out: PathBuf::from("fuzz-out"),
        bound: Duration::from_millis(2000),
        start: 0,
        hang: Duration::from_secs(10),
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--inputs" => args.inputs = value()?.parse().map_err(|e| format!("--inputs: {e}"))?,
            "--seed" => args.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--category" => {
                let v = value()?;
                args.categories = vec![Category::parse(&v).ok_or(format!(
                    "--category {v}: expected bytes, tokens, mutations or grammar"
                ))?];
            }
            "--out" => args.out = PathBuf::from(value()?),
            "--bound-ms" => {
                args.bound =
                    Duration::from_millis(value()?.parse().map_err(|e| format!("--bound-ms: {e}"))?)
            }
            "--start" => args.start = value()?.parse().map_err(|e| format!("--start: {e}"))?,
            "--hang-s" => {
                args.hang =
                    Duration::from_secs(value()?.parse().map_err(|e| format!("--hang-s: {e}"))?)
            }
            other => return Err(format!("unknown argument `{other}`")),
        }
    }
    Ok(args)
}

fn save(out: &PathBuf, stem: &str, input: &Input, note: &str) {
    let _ = std::fs::create_dir_all(out);
    let _ = std::fs::write(out.join(format!("{stem}.servo")), &input.source);
    let _ = std::fs::write(
        out.join(format!("{stem}.txt")),
        format!("consts: {:?}\n{note}\n", input.consts),
    );
}

fn ms(d: Duration) -> String {
    format!("{:.3} ms", d.as_secs_f64() * 1e3)
}

fn print_stats(name: &str, s: &Stats, bound: Duration) {
    let (max, p999, median) = s.quantiles();
    println!(
        "{name:<10} inputs {:>8}  rejected {:>8}  analysis-error {:>6}  analysed {:>6}  panics {}  over {} ms: {}  max {}  p99.9 {}  median {}",
        s.inputs,
        s.rejected,
        s.analysis_errors,
        s.analysed,
        s.panics,
        bound.as_millis(),
        s.over(bound),
        ms(max),
        ms(p999),
        ms(median)
    );
}

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    fuzz_gen::install_panic_hook();
    let seeds = fuzz_gen::seed_models();
    let per: Arc<Mutex<Vec<Stats>>> =
        Arc::new(Mutex::new(vec![Stats::default(); args.categories.len()]));
    let total: Arc<Mutex<Stats>> = Arc::new(Mutex::new(Stats::default()));
    let wall = Instant::now();
    // The watchdog: the input in flight and when it started. An input running longer than
    // `--hang-s` cannot be stopped (it is a loop somewhere in the analysis), so the watchdog
    // saves it, prints the figures so far and where to resume (`--start`), and exits 3.
    let in_flight: InFlight = Arc::new(Mutex::new(None));
    {
        let in_flight = Arc::clone(&in_flight);
        let (per, total) = (Arc::clone(&per), Arc::clone(&total));
        let (out, hang, categories, bound, seed) = (
            args.out.clone(),
            args.hang,
            args.categories.clone(),
            args.bound,
            args.seed,
        );
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_millis(200));
                let guard = in_flight.lock().unwrap_or_else(|e| e.into_inner());
                if let Some((start, i, stem, input)) = guard.as_ref()
                    && start.elapsed() > hang
                {
                    eprintln!(
                        "HANG {stem}: over {} s; saved as hang-{stem}.servo",
                        hang.as_secs()
                    );
                    save(&out, &format!("hang-{stem}"), input, "a hang (watchdog)");
                    summary(
                        seed,
                        wall,
                        &categories,
                        &per.lock().unwrap_or_else(|e| e.into_inner()),
                        &total.lock().unwrap_or_else(|e| e.into_inner()),
                        bound,
                    );
                    println!(
                        "stopped by a hang at input {i}: resume with --start {}",
                        i + 1
                    );
                    std::process::exit(3);
                }
            }
        });
    }
    let mut rngs: Vec<Rng> = args
        .categories
        .iter()
        .map(|c| Rng::new(args.seed.wrapping_mul(31).wrapping_add(*c as u64)))
        .collect();
    for i in 0..args.inputs {
        let k = i % args.categories.len();
        let category = args.categories[k];
        let input = fuzz_gen::generate(category, &mut rngs[k], &seeds);
        if i < args.start {
            continue; // replaying the generator up to where a previous run stopped
        }
        let stem = format!("{}-{}-{i}", category.name(), args.seed);
        *in_flight.lock().unwrap_or_else(|e| e.into_inner()) =
            Some((Instant::now(), i, stem.clone(), input.clone()));
        let run = fuzz_gen::run_one(&input);
        *in_flight.lock().unwrap_or_else(|e| e.into_inner()) = None;
        if let Some(msg) = &run.panic {
            let first = msg.lines().next().unwrap_or_default();
            eprintln!("PANIC {stem}: {first}");
            save(&args.out, &format!("panic-{stem}"), &input, msg);
        } else if run.time > args.bound {
            eprintln!("SLOW {stem}: {}", ms(run.time));
            save(
                &args.out,
                &format!("slow-{stem}"),
                &input,
                &format!("took {}", ms(run.time)),
            );
        }
        per.lock().unwrap_or_else(|e| e.into_inner())[k].record(&run);
        total.lock().unwrap_or_else(|e| e.into_inner()).record(&run);
    }
    let per = per.lock().unwrap_or_else(|e| e.into_inner());
    let total = total.lock().unwrap_or_else(|e| e.into_inner());
    summary(args.seed, wall, &args.categories, &per, &total, args.bound);
    if total.panics > 0 || total.over(args.bound) > 0 {
        std::process::exit(1);
    }
}

fn summary(
    seed: u64,
    wall: Instant,
    categories: &[Category],
    per: &[Stats],
    total: &Stats,
    bound: Duration,
) {
    println!(
        "fuzz_front_end: seed {seed}, {} inputs in {:.1} s",
        total.inputs,
        wall.elapsed().as_secs_f64()
    );
    for (c, s) in categories.iter().zip(per) {
        print_stats(c.name(), s, bound);
    }
    print_stats("total", total, bound);
}
