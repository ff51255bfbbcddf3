//! Every slow or crashing input the front-end fuzzer (`tests/fuzz_front_end.rs`,
//! `examples/fuzz_front_end.rs`) found, kept: each must give the specific error (at its
//! line:column) or compile, quickly, and never panic. The `.servo` files in
//! `fuzz_regressions/` are the fuzzer's inputs as it saved them (one line, tokens joined by
//! spaces); the name of the input is in each test's comment.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use servo_cas::CasError;
use servo_model::{AnalysisError, Model, analyze, compile_source};

/// Generous for a debug build under load; in release every one of these takes milliseconds.
const BOUND: Duration = Duration::from_secs(20);

fn compile(src: &str, consts: &[(&str, i64)]) -> Result<Vec<Model>, Vec<(usize, usize, String)>> {
    let consts: HashMap<String, i64> = consts.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let start = Instant::now();
    let r = compile_source(src, &consts).map_err(|diags| {
        assert!(!diags.is_empty());
        let _ = diags.render("fuzz.servo", src);
        diags
            .iter()
            .map(|d| {
                let (l, c) = d.line_column();
                (l, c, d.message.clone())
            })
            .collect()
    });
    assert!(
        start.elapsed() < BOUND,
        "took {:?} (bound {BOUND:?})",
        start.elapsed()
    );
    r
}

/// Exactly one error, at `(line, column)`, containing every fragment.
fn one_error(src: &str, consts: &[(&str, i64)], line: usize, column: usize, fragments: &[&str]) {
    let errors = match compile(src, consts) {
        Ok(_) => panic!("expected an error, but it compiled"),
        Err(e) => e,
    };
    assert_eq!(errors.len(), 1, "expected one error, got {errors:#?}");
    let (l, c, msg) = &errors[0];
    assert_eq!((*l, *c), (line, column), "at {l}:{c}: {msg}");
    for f in fragments {
        assert!(msg.contains(f), "`{msg}` lacks `{f}`");
    }
}

/// Every error of `src`; panics if it compiles.
fn errors_of(src: &str, consts: &[(&str, i64)]) -> Vec<(usize, usize, String)> {
    match compile(src, consts) {
        Ok(_) => panic!("expected errors, but it compiled"),
        Err(e) => e,
    }
}

fn compiles(src: &str, consts: &[(&str, i64)]) -> Vec<Model> {
    match compile(src, consts) {
        Ok(m) => m,
        Err(e) => panic!("expected success, got {e:#?}"),
    }
}

fn oscillator(kinetic: &str, potential: &str) -> String {
    format!(
        "model M {{ parameters {{ m = 1, k = 2 }} coordinates {{ x }} inputs {{ F }}\n\
         kinetic_energy = {kinetic};\n\
         potential_energy = {potential};\n\
         generalized_forces {{ x = F }} outputs {{ z = x }} }}"
    )
}

// ---- sizes: hangs of minutes before the dimension limit ------------------------------------

/// `hang-mutations-1-2051` (seed 1): `--const f=10000` on the collocated chain ran for
/// minutes (10⁸ second derivatives in the energy form, then the analysis); now refused at
/// the size of `x[f]`.
#[test]
fn chain_with_ten_thousand_masses_is_refused() {
    let src = include_str!("fuzz_regressions/chain_collocated_f10000.servo");
    one_error(
        src,
        &[("f", 10_000)],
        1,
        100,
        &["`x` makes 10000 coordinates and states", "more than the 64"],
    );
}

/// `slow-mutations-1-692` (seed 1): `--const f=100` on the chain analysed in 4.6 s (f = 200:
/// 90 s).
#[test]
fn chain_with_a_hundred_masses_is_refused() {
    let src = include_str!("fuzz_regressions/chain_f100.servo");
    one_error(
        src,
        &[("f", 100)],
        1,
        90,
        &["`x` makes 100 coordinates and states", "more than the 64"],
    );
}

/// The limit itself: 64 coordinates compile, 65 do not; the inputs have the same limit, and
/// states count with the coordinates.
#[test]
fn dimension_limit_is_sixty_four() {
    let chain = include_str!("fuzz_regressions/chain_f100.servo");
    let models = compiles(chain, &[("f", 64)]);
    assert_eq!(models[0].coordinates().len(), 64);
    one_error(chain, &[("f", 65)], 1, 90, &["`x` makes 65 coordinates"]);
    let src = "model M { coordinates { x } inputs { F[65] } mass_matrix { [1] } forces { 0 } input_matrix { [1] } outputs { z = x } }";
    one_error(
        src,
        &[],
        1,
        40,
        &["`F` makes 65 inputs", "more than the 64"],
    );
    // (The model is otherwise incomplete: only the first error is the limit's.)
    let src = "model M { coordinates { x[40] } states { w[25] } inputs { F } }";
    let errors = errors_of(src, &[]);
    assert_eq!((errors[0].0, errors[0].1), (1, 44), "{errors:#?}");
    assert!(errors[0].2.contains("`w` makes 65 coordinates and states"));
}

// ---- expression swell ------------------------------------------------------------------------

/// `slow-mutations-1-4631` (seed 1): the chain's potential with `(x[i] - x[i-1])^1_000`
/// analysed in 28 s (the CAS expands the binomial with 300-digit coefficients inside
/// `constrained_solve`); now the exponent is refused.
#[test]
fn power_of_a_thousand_is_refused() {
    let src = include_str!("fuzz_regressions/chain_power_1000.servo");
    one_error(
        src,
        &[],
        1,
        277,
        &["the exponent 1000 is too large", "-100..=100"],
    );
}

/// Exponents up to 100 (and any exponent of a constant) are fine.
#[test]
fn power_of_a_hundred_compiles() {
    compiles(
        &oscillator("m/2*der(x)^2", "k/2*x^100 + x^-100 + 2^1000"),
        &[],
    );
    one_error(
        &oscillator("m/2*der(x)^2", "k/2*(x+1)^-101"),
        &[],
        3,
        30,
        &["the exponent -101 is too large"],
    );
}

/// `slow-mutations-1-48156`, `-285458` (seed 1, the long run): `m1 = 1e10000`, a parameter of
/// ten thousand digits, took 3–6 s in the analysis (big-integer arithmetic); numbers are now
/// limited to what an f64 can hold.
#[test]
fn huge_numbers_are_refused() {
    let src = include_str!("fuzz_regressions/redundant_mass_1e10000.servo");
    one_error(
        src,
        &[],
        1,
        46,
        &["the number `1e10000` is out of range", "at most 1e308"],
    );
    let src = include_str!("fuzz_regressions/chain_mass_1e10000.servo");
    one_error(src, &[], 1, 46, &["the number `1e10000` is out of range"]);
    // `slow-mutations-1-697024`: 21 s in the analysis with `--const f=6`.
    let src = include_str!("fuzz_regressions/chain_damping_46e-9386.servo");
    let errors = errors_of(src, &[("f", 6)]);
    assert_eq!(errors.len(), 1, "{errors:#?}");
    assert!(
        errors[0]
            .2
            .contains("the number `46e-9386` is out of range")
    );
    for (v, ok) in [
        ("1e308", true),
        ("1e-308", true),
        ("0", true),
        ("0e999", true),
        ("1.8e308", false),
        ("1e999", false),
        ("1e-309", false),
        ("46e-9386", false),
    ] {
        let src = oscillator(&format!("{v}*der(x)^2 + der(x)^2"), "x^2");
        assert_eq!(compile(&src, &[]).is_ok(), ok, "{v}");
    }
}

/// Nested sums multiply: 10⁶ terms are refused by the model's budget of 4160 (each sum
/// alone is within its 10 000), once, not once per sum.
#[test]
fn nested_sums_are_bounded() {
    let src = oscillator(
        "m/2*der(x)^2 + sum(i in 1..=1000, sum(j in 1..=1000, x^2)) + sum(i in 1..=1000, x)",
        "x^2",
    );
    one_error(&src, &[], 2, 52, &["more than 4160 terms in all"]);
    // A double sum over 64 × 64 is fine.
    compiles(
        &oscillator(
            "m/2*der(x)^2 + sum(i in 1..=64, sum(j in 1..=64, i*j*x^2))",
            "x^2",
        ),
        &[],
    );
}

/// `hang-grammar-14-31315`, `-60186`, `-61407` (seed 14, rejected models): a single
/// `sum(i in 2..=10000, der(x) / i)` took minutes to lower, the exact harmonic-like
/// coefficient growing to thousands of digits (in `Cas::add`); now over the budget.
#[test]
fn long_sums_with_fractional_coefficients_are_refused() {
    let src = oscillator("m/2*der(x)^2 + sum(i in 1..=10000, x/i)", "x^2");
    one_error(&src, &[], 2, 33, &["more than 4160 terms in all"]);
    let src = oscillator("m/2*der(x)^2 + sum(i in 1..=1000, x/i)", "x^2");
    compiles(&src, &[]);
}

/// `sum(i in 1..=1000000000, ...)`: the existing per-sum limit.
#[test]
fn sum_over_a_billion_is_refused() {
    let src = oscillator("m/2*der(x)^2 + sum(i in 1..=1000000000, x)", "x^2");
    one_error(
        &src,
        &[],
        2,
        33,
        &["`sum` over 1..=1000000000", "more than 10000 terms"],
    );
}

// ---- depth: stack overflows before the height limit ------------------------------------------

/// A sum of 200 000 terms written out (`x + x + ... + x`) overflowed the stack (the lowering
/// recursed down the left-deep tree, 8 MB in release); now more than 1000 operators in a row
/// are refused at the operator that crosses the limit (the 1001st).
#[test]
fn long_operator_chains_are_refused() {
    let chain = vec!["x"; 200_000].join(" + ");
    let src = oscillator("m/2*der(x)^2", &chain);
    one_error(
        &src,
        &[],
        3,
        4 * 1001 + 18, // the 1001st `+`
        &["expression too long: more than 1000 operators in a row"],
    );
    let chain = vec!["x"; 5000].join("*");
    one_error(
        &oscillator("m/2*der(x)^2", &chain),
        &[],
        3,
        2 * 1001 + 19, // the 1001st `*`
        &["expression too long"],
    );
}

/// The longest chain allowed lowers on a test thread's 2 MB stack in a debug build: 999
/// terms `x^2` (height 2 each) joined by 998 `-`, plus one `+ 1`, is a tree of height 1001
/// (1000 operators along its spine).
#[test]
fn longest_allowed_chain_compiles() {
    let chain = vec!["x^2"; 999].join(" - ");
    let src = oscillator("m/2*der(x)^2", &format!("({chain}) + 1"));
    compiles(&src, &[]);
    // Inside the deepest parentheses allowed.
    let nested = format!("{}{chain}{}", "(".repeat(100), ")".repeat(100));
    compiles(&oscillator("m/2*der(x)^2", &nested), &[]);
}

/// 10 000 `(`, `-`, `sin(`, and an exponent tower `x^x^...^x`: the parser's depth limit.
#[test]
fn deep_nesting_is_refused() {
    for deep in [
        format!("{}x{}", "(".repeat(10_000), ")".repeat(10_000)),
        format!("{}x", "-".repeat(10_000)),
        format!("{}x{}", "sin(".repeat(10_000), ")".repeat(10_000)),
        vec!["x"; 10_000].join("^"),
        format!("{}1{}", "sum(i in 1..=1, ".repeat(200), ")".repeat(200)),
    ] {
        let src = oscillator("m/2*der(x)^2", &deep);
        let errors = errors_of(&src, &[]);
        assert_eq!(errors.len(), 1, "{errors:#?}");
        assert!(
            errors[0].2.contains("nested deeper than 128 levels"),
            "{errors:#?}"
        );
    }
    // Unclosed: a tokenizer error.
    let src = oscillator("m/2*der(x)^2", &"(".repeat(10_000));
    let errors = errors_of(&src, &[]);
    assert!(errors[0].2.contains("cannot tokenize"), "{errors:#?}");
}

/// Names of 100 000 characters: "did you mean" compared them by edit distance, 10¹⁰ steps
/// for two such names; now names over 64 characters get no hint.
#[test]
fn long_names_get_no_hint_and_no_delay() {
    let a = "a".repeat(100_000);
    let b = format!("{}b", "a".repeat(99_999));
    let src = format!(
        "model M {{ parameters {{ {a} = 1 }} coordinates {{ x }} inputs {{ F }} kinetic_energy = {b}*der(x)^2; generalized_forces {{ x = F }} outputs {{ z = x }} }}"
    );
    let start = Instant::now();
    let errors = errors_of(&src, &[]);
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(errors.len(), 1);
    assert!(errors[0].2.starts_with("unknown name `aaaa"));
    assert!(!errors[0].2.contains("did you mean"));
    // Short names keep their hints.
    let src = oscillator("mm/2*der(x)^2", "x^2");
    let errors = errors_of(&src, &[]);
    assert!(errors[0].2.contains("did you mean `m`?"), "{errors:#?}");
}

// ---- found by the fuzzer, root cause outside the front end -------------------------------

/// Analyse the single model of `src` on another thread; `None` if it has not finished after
/// `limit` (the thread is left running: these are infinite loops).
fn analysis_time(src: &str, consts: &[(&str, i64)], limit: Duration) -> Option<Duration> {
    let models = compiles(src, consts);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let start = Instant::now();
        let _ = analyze(&models[0]);
        let _ = tx.send(start.elapsed());
    });
    rx.recv_timeout(limit).ok()
}

/// `hang-tokens-5-1824` (and `-1869`, `grammar-105-366`): a state with constant or
/// time-driven dynamics (`der(w) = t`, `der(w) = 8`) has no equilibrium; the analysis never
/// returns: `analyze_at` → `Matrix::complex_eigenvalues` → nalgebra's `Schur::do_decompose`
/// looped forever. Fixed by `Schur::try_new` with an iteration limit (`analysis.rs`,
/// `eigenvalues`). One grammar input in about 500.
#[test]
fn analysis_of_states_without_equilibrium_terminates() {
    // The fuzzer's input, and a reduction of it (a constant force on `x` from
    // `potential_energy = x`, and `der(w) = 0`).
    for src in [
        include_str!("fuzz_regressions/states_without_equilibrium.servo"),
        include_str!("fuzz_regressions/states_without_equilibrium_minimal.servo"),
    ] {
        let t = analysis_time(src, &[], Duration::from_secs(20));
        assert!(t.is_some(), "the analysis did not finish within 20 s");
    }
}

/// The analysis of the single model of `src` at a work budget of `limit` ends in
/// `CasError::TooLarge` at most one CAS operation past the budget. Every loop checks it, and
/// `Cas::diff` checks it at every node. One operation reads only expressions that earlier,
/// charged work built, so the work stays below twice the budget. Before the per-node check
/// it was 5.8 times the budget. Run on another thread with a generous wall-clock guard, so a
/// regression fails instead of hanging.
fn stops_at_the_budget(src: &str, consts: &[(&str, i64)], limit: u64) {
    let mut models = compiles(src, consts);
    models[0] = models[0].with_work_limit(limit);
    let (tx, rx) = std::sync::mpsc::channel();
    let model = models.remove(0);
    std::thread::spawn(move || {
        let _ = tx.send(analyze(&model));
    });
    match rx.recv_timeout(Duration::from_secs(120)) {
        Ok(Err(AnalysisError::Cas(CasError::TooLarge { work, limit: l, .. }))) => {
            assert_eq!(l, limit);
            assert!(
                work < 2 * limit,
                "{work} units of work at a budget of {limit}"
            );
        }
        Ok(other) => panic!("expected TooLarge, got {other:?}"),
        Err(_) => panic!("the analysis did not finish within 120 s"),
    }
}

/// `slow-mutations-1-671230`: the crane with `potential_energy = mL * g ^ yL` (an
/// exponential of a coordinate) and `der(xL) * 2` for `der(xL)^2`: the analysis took 19 s
/// (release) before the CAS work budget, then 6 s ending in `TooLarge` at 1.5 times the
/// budget: the eight time derivatives of the outputs in the relative degree swell, and the
/// budget was checked only between two of them. Now it stops one operation past the budget
/// (RELIABILITY.md gives the time this takes at the default budget).
#[test]
fn analysis_of_an_exponential_potential_stops_at_the_budget() {
    let src = include_str!("fuzz_regressions/crane_exponential_potential.servo");
    stops_at_the_budget(src, &[], servo_cas::DEFAULT_WORK_LIMIT / 20);
}

/// `hang-mutations-11-33388` and `-132315` (seed 11, `--const f=6`): the chain of 6 with
/// `(x[i] - x[i-1])^0.5` (a square root) or `k / 2 ^ (x[i] - x[i-1])^2` (an exponential) in
/// the potential: the analysis ran for minutes in `vector_relative_degree` → `Flow::ddt` →
/// `Cas::diff` on ever larger expressions (twelve time derivatives of the output). With the
/// budget checked between two derivatives it stopped after 25 s at 5.8 times the budget; now
/// one operation past it (4 s in release at the default budget).
#[test]
fn relative_degree_of_non_polynomial_potentials_stops_at_the_budget() {
    for src in [
        include_str!("fuzz_regressions/chain_sqrt_potential.servo"),
        include_str!("fuzz_regressions/chain_exponential_potential.servo"),
    ] {
        stops_at_the_budget(src, &[("f", 6)], servo_cas::DEFAULT_WORK_LIMIT / 20);
    }
}

/// proc-macro2 with `span-locations` (the workspace enables it) appends every parsed text to
/// a thread-local source map with u32 offsets that is never freed: in one thread, after
/// about 4 GiB of source text, offsets wrap and every span lookup
/// (`Diagnostic::line_column`, `render`) panics with "assertion failed:
/// file.span_within(span)" (proc-macro2 1.0.107, src/fallback.rs:490). The first long fuzz
/// run hit it at input 688 941 and then 3669 times. The CLI and the macro parse a few
/// sources per process, so only long-running hosts are affected; they must call
/// `proc_macro2::extra::invalidate_current_thread_spans()` between compilations (as the
/// fuzzer now does). This test needs 4 GiB of tokenizing and 4 GiB of memory (minutes).
#[test]
#[ignore = "4 GiB of source text in one thread (minutes, 4 GiB of memory); proc-macro2 span-locations limit"]
fn source_positions_survive_four_gibibytes_of_input() {
    let filler = format!("// {}\n", "x".repeat(1 << 20));
    let src = format!("{}model M {{ oops }}", filler.repeat(64));
    for _ in 0..70 {
        let errors = errors_of(&src, &[]);
        assert!(errors[0].2.contains("unknown section `oops`"));
    }
}
