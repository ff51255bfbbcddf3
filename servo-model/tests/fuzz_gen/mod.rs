//! The front-end fuzzer shared by the CI smoke test (`tests/fuzz_front_end.rs`) and the long
//! run (`examples/fuzz_front_end.rs`): a deterministic generator (splitmix64, no external
//! crates) of three categories of input, each pushed through
//! [`servo_model::compile_source`] and, when it compiles, [`servo_model::analyze`] at the
//! default parameters, with panics caught and every input timed.
//!
//! - [`Category::Bytes`]: arbitrary bytes (lossily decoded as UTF-8) or arbitrary characters
//!   biased towards the ones the tokenizer treats specially (quotes, `#`, `/`, `\`, `r`, …).
//! - [`Category::Tokens`]: random sequences of DSL tokens (keywords, identifiers, numbers
//!   incl. huge ones, operators, braces, `..=`, comments), mostly wrapped in
//!   `model M { ... }` so that they get past the first token.
//! - [`Category::Mutations`]: the real models of `models/*.servo`, re-tokenized and mutated
//!   (tokens deleted, duplicated, swapped, replaced; truncation; 10 000 `(`; huge `const`s and
//!   `sum` ranges; exponent towers; long `+` chains; long identifiers), sometimes compiled
//!   with a random `--const` override.
//! - [`Category::Grammar`]: model skeletons (energy form, explicit form with a constraint,
//!   first-order states) whose expressions are random but parse, so that most inputs reach
//!   the lowering and a good part the analysis.

#![allow(dead_code)]

use std::collections::HashMap;
use std::panic::{self, AssertUnwindSafe};
use std::sync::Mutex;
use std::time::{Duration, Instant};

#[path = "../support/splitmix.rs"]
mod splitmix;

/// splitmix64: small, fast, and the same sequence on every platform.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }

    pub fn next_u64(&mut self) -> u64 {
        splitmix::next(&mut self.0)
    }

    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// True with probability `p / 100`.
    pub fn percent(&mut self, p: u32) -> bool {
        self.below(100) < p as usize
    }

    pub fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// The input categories of the brief.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    Bytes,
    Tokens,
    Mutations,
    Grammar,
}

impl Category {
    pub const ALL: [Category; 4] = [
        Category::Bytes,
        Category::Tokens,
        Category::Mutations,
        Category::Grammar,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Category::Bytes => "bytes",
            Category::Tokens => "tokens",
            Category::Mutations => "mutations",
            Category::Grammar => "grammar",
        }
    }

    pub fn parse(s: &str) -> Option<Category> {
        Category::ALL.into_iter().find(|c| c.name() == s)
    }
}

/// One generated input: the source and the `--const` overrides to compile it with.
#[derive(Debug, Clone)]
pub struct Input {
    pub source: String,
    pub consts: HashMap<String, i64>,
}

/// The keywords the tokens are drawn from: `model`, the parser's own section keywords (so a
/// new section is fuzzed without touching this file), then the words inside expressions.
const OTHER_KEYWORDS: &[&str] = &[
    "der", "sum", "in", "pi", "t", "sin", "cos", "tan", "exp", "ln", "sqrt", "abs",
];

/// Keyword `i` of `model`, `servo_model::front::parser::SECTION_KEYWORDS`, `OTHER_KEYWORDS`.
fn keyword(i: usize) -> &'static str {
    let sections = servo_model::front::parser::SECTION_KEYWORDS;
    match i {
        0 => "model",
        i if i <= sections.len() => sections[i - 1],
        i => OTHER_KEYWORDS[i - 1 - sections.len()],
    }
}

fn keyword_count() -> usize {
    1 + servo_model::front::parser::SECTION_KEYWORDS.len() + OTHER_KEYWORDS.len()
}

const IDENTS: &[&str] = &[
    "x", "y", "x1", "s1", "F", "F1", "F2", "z", "w", "m", "k", "d", "f", "i", "j", "alpha", "M",
    "_", "r#x", "self", "fn", "true", "der_x",
];

const NUMBERS: &[&str] = &[
    "0",
    "1",
    "2",
    "-1",
    "0.5",
    "1e999",
    "1e-999",
    "1e9999",
    "1e10000",
    "1e-10001",
    "9e18",
    "9223372036854775807",
    "9223372036854775808",
    "18446744073709551616",
    "340282366920938463463374607431768211457",
    "1.0e308",
    "NaN",
    "inf",
    "1_000",
    "0x10",
    "0b1",
    "1u8",
    "1f64",
    "1.",
    "00000",
    "1e",
    "1E+5",
    "100000",
    "1000000000",
    "4294967296",
    "'a'",
    "\"str\"",
    "b'x'",
    "r\"raw\"",
];

const PUNCT: &[&str] = &[
    "+", "-", "*", "/", "^", "=", "==", "=>", "(", ")", "[", "]", "{", "}", ",", ";", "..=", "..",
    ".", ":", "::", "#", "!", "?", "&", "|", "<", ">", "%", "@", "$", "~",
];

const COMMENTS: &[&str] = &[
    "// a comment\n",
    "/// doc\n",
    "//! inner doc\n",
    "/* block */",
    "/** doc block */",
    "/* unterminated",
    "/* nested /* */ */",
];

fn random_token(rng: &mut Rng) -> String {
    match rng.below(10) {
        0..=2 => keyword(rng.below(keyword_count())).to_string(),
        3..=4 => rng.pick(IDENTS).to_string(),
        5..=6 => rng.pick(NUMBERS).to_string(),
        7..=8 => rng.pick(PUNCT).to_string(),
        _ => match rng.below(4) {
            0 => rng.pick(COMMENTS).to_string(),
            1 => long_ident(rng),
            2 => rng.below(1_000_000).to_string(),
            _ => format!("{}e{}", rng.below(100), rng.below(20_000) as i64 - 10_000),
        },
    }
}

fn long_ident(rng: &mut Rng) -> String {
    let n = [1, 64, 1000, 100_000][rng.below(4)];
    let mut s = String::from("a");
    for _ in 1..n {
        s.push(char::from(b'a' + rng.below(26) as u8));
    }
    s
}

/// Arbitrary bytes, or arbitrary characters biased towards the special ones.
fn gen_bytes(rng: &mut Rng) -> String {
    let len = [0, 1, 8, 64, 512, 4096][rng.below(6)];
    let len = if len == 0 { 0 } else { 1 + rng.below(len) };
    if rng.percent(50) {
        let bytes: Vec<u8> = (0..len).map(|_| rng.next_u64() as u8).collect();
        String::from_utf8_lossy(&bytes).into_owned()
    } else {
        const SPECIAL: &[char] = &[
            '"', '\'', '#', '/', '*', '\\', 'r', 'b', 'c', '(', ')', '[', ']', '{', '}', '.', '=',
            '^', '-', '+', 'e', '0', '1', '9', '_', ' ', '\n', '\t', '\r', '\0', 'é', 'λ', '∂',
            '\u{200b}', '\u{feff}', '\u{202e}', '😀', 'm', 'o', 'd', 'l',
        ];
        (0..len)
            .map(|_| {
                if rng.percent(80) {
                    *rng.pick(SPECIAL)
                } else {
                    char::from_u32(rng.below(0x11_0000) as u32).unwrap_or('?')
                }
            })
            .collect()
    }
}

/// A random expression that parses, over `names`: numbers (odd ones included), the
/// functions, `der`, indexing, `sum`, and every operator, nested up to `depth`.
fn random_expr(rng: &mut Rng, depth: usize, names: &[&str]) -> String {
    if depth == 0 || rng.percent(30) {
        return match rng.below(6) {
            0 => rng.pick(NUMBERS[..20].as_ref()).to_string(),
            1 => rng.below(10).to_string(),
            2 => format!("der({})", rng.pick(&["x", "y", "F", "m", "w", "x[1]"])),
            3 => rng
                .pick(&["pi", "t", "x[1]", "x[2]", "x[0]", "x[3]", "i"])
                .to_string(),
            _ => rng.pick(names).to_string(),
        };
    }
    let d = depth - 1;
    match rng.below(9) {
        0..=3 => format!(
            "{} {} {}",
            random_expr(rng, d, names),
            rng.pick(&["+", "-", "*", "/", "^"]),
            random_expr(rng, d, names)
        ),
        4 => format!("-{}", random_expr(rng, d, names)),
        5 => format!("({})", random_expr(rng, d, names)),
        6 => format!(
            "{}({})",
            rng.pick(&["sin", "cos", "tan", "exp", "ln", "sqrt", "abs", "foo"]),
            random_expr(rng, d, names)
        ),
        7 => format!(
            "sum(i in {}..={}, {})",
            rng.below(3),
            rng.pick(&["0", "1", "2", "f", "10", "10000", "i"]),
            random_expr(rng, d, names)
        ),
        _ => format!(
            "{}^{}",
            rng.pick(names),
            rng.pick(&["2", "-1", "0.5", "100", "101", "x"])
        ),
    }
}

/// A model skeleton whose expressions are random (but parse): reaches lowering and analysis.
fn gen_grammar(rng: &mut Rng) -> String {
    let names = ["x", "y", "m", "k", "F", "w", "s"];
    let e = |rng: &mut Rng| {
        let depth = 1 + rng.below(4);
        random_expr(rng, depth, &names)
    };
    let head = "parameters { m = 1, k = 2 } const f = 2; coordinates { x, y } inputs { F }";
    let body = match rng.below(3) {
        0 => format!(
            "let s = {}; kinetic_energy = m/2*(der(x)^2 + der(y)^2) + {}; potential_energy = {}; \
             generalized_forces {{ x = F * {} }} outputs {{ z = {} }}",
            e(rng),
            e(rng),
            e(rng),
            e(rng),
            e(rng)
        ),
        1 => format!(
            "mass_matrix {{ [m + {}, {}], [{}, m] }} forces {{ {}, {} }} input_matrix {{ [{}], [0] }} \
             constraints {{ {} }} outputs {{ z = {} }}",
            e(rng),
            e(rng),
            e(rng),
            e(rng),
            e(rng),
            e(rng),
            e(rng),
            e(rng)
        ),
        _ => format!(
            "states {{ w }} dynamics {{ der(w) = {} }} kinetic_energy = m/2*der(x)^2 + der(y)^2; \
             potential_energy = {}; generalized_forces {{ y = w * {} , x = F }} outputs {{ z = {} }}",
            e(rng),
            e(rng),
            e(rng),
            e(rng)
        ),
    };
    format!("model G {{ {head} {body} }}")
}

/// Random DSL tokens, mostly inside `model M { ... }`, brackets mostly closed.
fn gen_tokens(rng: &mut Rng) -> String {
    let n = [1, 4, 16, 64, 256][rng.below(5)];
    let n = 1 + rng.below(n);
    let mut toks: Vec<String> = Vec::new();
    let wrap = rng.percent(85);
    if wrap {
        toks.push("model".into());
        toks.push("M".into());
        toks.push("{".into());
    }
    let balance = rng.percent(70);
    for _ in 0..n {
        toks.push(random_token(rng));
    }
    if balance {
        // Rebuild a balanced sequence: drop unmatched closers, close the rest.
        let mut stack: Vec<&str> = Vec::new();
        let mut out: Vec<String> = Vec::new();
        for t in toks {
            match t.as_str() {
                "(" => stack.push(")"),
                "[" => stack.push("]"),
                "{" => stack.push("}"),
                ")" | "]" | "}" => {
                    if stack.last() == Some(&t.as_str()) {
                        stack.pop();
                    } else {
                        continue;
                    }
                }
                _ => {}
            }
            out.push(t);
        }
        while let Some(c) = stack.pop() {
            out.push(c.to_string());
        }
        toks = out;
    } else if wrap {
        toks.push("}".into());
    }
    let sep = if rng.percent(80) { " " } else { "" };
    toks.join(sep)
}

/// A lexical split of a model file: comments dropped, `..=` and numbers kept whole.
pub fn lex(src: &str) -> Vec<String> {
    let chars: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if c == '/' && chars.get(i + 1) == Some(&'/') {
            while i < chars.len() && chars[i] != '\n' {
                i += 1;
            }
        } else if c.is_alphabetic() || c == '_' {
            let s = i;
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push(chars[s..i].iter().collect());
        } else if c.is_ascii_digit() {
            let s = i;
            while i < chars.len()
                && (chars[i].is_ascii_alphanumeric()
                    || (chars[i] == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit)))
            {
                i += 1;
            }
            out.push(chars[s..i].iter().collect());
        } else if c == '.' && chars.get(i + 1) == Some(&'.') && chars.get(i + 2) == Some(&'=') {
            out.push("..=".into());
            i += 3;
        } else {
            out.push(c.to_string());
            i += 1;
        }
    }
    out
}

/// The real models, lexed.
pub fn seed_models() -> Vec<Vec<String>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .expect("models/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "servo"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| lex(&std::fs::read_to_string(p).expect("a model file")))
        .collect()
}

/// An expression fragment that stresses a size or depth limit.
fn stress_fragment(rng: &mut Rng) -> String {
    let n = [10, 100, 129, 1000, 10_000][rng.below(5)];
    match rng.below(9) {
        0 => format!("{}x{}", "(".repeat(n), ")".repeat(n)),
        1 => format!("{}x", "-".repeat(n)),
        2 => vec!["x"; n].join("^"),
        3 => vec!["x"; n].join(" + "),
        4 => vec!["x"; n].join(" * "),
        5 => format!(
            "sum(i in 1..={}, x)",
            [10_000, 10_001, 1_000_000_000, i64::MAX as usize][rng.below(4)]
        ),
        6 => format!("{}x{}", "sin(".repeat(n), ")".repeat(n)),
        7 => format!("(x + 1)^{}", [2, 20, 100, 1000, 100_000][rng.below(5)]),
        _ => format!(
            "{}1{}",
            "sum(i in 1..=10, ".repeat(n.min(20)),
            ")".repeat(n.min(20))
        ),
    }
}

/// A mutated real model.
fn gen_mutation(rng: &mut Rng, seeds: &[Vec<String>]) -> Input {
    let mut toks = rng.pick(seeds).clone();
    let mut consts = HashMap::new();
    let rounds = 1 + rng.below(4);
    for _ in 0..rounds {
        if toks.is_empty() {
            break;
        }
        let i = rng.below(toks.len());
        match rng.below(14) {
            0 => {
                toks.remove(i);
            }
            1 => {
                let t = toks[i].clone();
                toks.insert(i, t);
            }
            2 => {
                let j = rng.below(toks.len());
                toks.swap(i, j);
            }
            3 => toks[i] = random_token(rng),
            4 => toks.truncate(i),
            5 => {
                // Duplicate a span of tokens (e.g. a whole section).
                let len = 1 + rng.below(40.min(toks.len() - i));
                let span: Vec<String> = toks[i..i + len].to_vec();
                let at = rng.below(toks.len() + 1);
                toks.splice(at..at, span);
            }
            6 => {
                // Replace a number by a huge or odd one.
                if let Some(k) = (0..toks.len())
                    .map(|k| (i + k) % toks.len())
                    .find(|k| toks[*k].starts_with(|c: char| c.is_ascii_digit()))
                {
                    toks[k] = rng.pick(NUMBERS).to_string();
                }
            }
            7 => {
                // Replace an expression token by a stress fragment.
                toks[i] = stress_fragment(rng);
            }
            8 => {
                let v = [3, 8, 100, 10_000, 10_001, 100_000][rng.below(6)];
                toks.insert(i, format!("const f = {v};"));
            }
            9 => {
                let v = [-1, 0, 1, 3, 6, 100, 10_000, 10_001, i64::MAX, i64::MIN][rng.below(10)];
                consts.insert("f".to_string(), v);
            }
            10 => toks.insert(i, "(".repeat([10, 1000, 10_000][rng.below(3)])),
            11 => toks[i] = long_ident(rng),
            12 => toks.insert(i, rng.pick(COMMENTS).to_string()),
            _ => {
                // Rename an identifier everywhere it occurs, or one occurrence of it.
                if toks[i].starts_with(|c: char| c.is_alphabetic()) {
                    let new = rng.pick(IDENTS).to_string();
                    if rng.percent(50) {
                        let old = toks[i].clone();
                        for t in toks.iter_mut().filter(|t| **t == old) {
                            *t = new.clone();
                        }
                    } else {
                        toks[i] = new;
                    }
                }
            }
        }
    }
    Input {
        source: toks.join(" "),
        consts,
    }
}

/// The next input of `category`.
pub fn generate(category: Category, rng: &mut Rng, seeds: &[Vec<String>]) -> Input {
    match category {
        Category::Bytes => Input {
            source: gen_bytes(rng),
            consts: HashMap::new(),
        },
        Category::Tokens => Input {
            source: gen_tokens(rng),
            consts: HashMap::new(),
        },
        Category::Mutations => gen_mutation(rng, seeds),
        Category::Grammar => Input {
            source: gen_grammar(rng),
            consts: HashMap::new(),
        },
    }
}

/// What happened to one input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Refused by the parser or the lowering, with diagnostics.
    Rejected,
    /// Compiled; the analysis returned an error.
    AnalysisError,
    /// Compiled and analysed.
    Analysed,
    /// A panic (message in [`Run::panic`]).
    Panic,
}

/// One input's result.
#[derive(Debug, Clone)]
pub struct Run {
    pub outcome: Outcome,
    pub time: Duration,
    /// The panic message, location and backtrace.
    pub panic: Option<String>,
}

static LAST_PANIC: Mutex<Option<String>> = Mutex::new(None);

/// Replace the panic hook by one that records the message, location and a backtrace for
/// [`run_one`] instead of printing them (call once).
pub fn install_panic_hook() {
    panic::set_hook(Box::new(|info| {
        let bt = std::backtrace::Backtrace::force_capture();
        let msg = format!("{info}\n{bt}");
        *LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()) = Some(msg);
    }));
}

/// Compile `input`; analyse every model that compiles; render every diagnostic.
pub fn run_one(input: &Input) -> Run {
    let start = Instant::now();
    let result = panic::catch_unwind(AssertUnwindSafe(|| {
        match servo_model::compile_source(&input.source, &input.consts) {
            Err(diags) => {
                assert!(!diags.is_empty(), "Err(Diagnostics) with no diagnostic");
                let _ = diags.render("fuzz.servo", &input.source);
                for d in diags.iter() {
                    let _ = d.line_column();
                    assert!(!d.message.is_empty(), "a diagnostic with an empty message");
                }
                Outcome::Rejected
            }
            Ok(models) => {
                let mut outcome = Outcome::Analysed;
                for m in &models {
                    if servo_model::analyze(m).is_err() {
                        outcome = Outcome::AnalysisError;
                    }
                }
                outcome
            }
        }
    }));
    let time = start.elapsed();
    // proc-macro2 (with `span-locations`) appends every parsed text to a thread-local source
    // map that is never freed, with u32 offsets: after about 4 GiB of input in one thread
    // (some 690 000 inputs here) the offsets wrap and every later span lookup panics
    // ("assertion failed: file.span_within(span)" in fallback.rs). No span of this input is
    // alive any more, so the map can be emptied.
    proc_macro2::extra::invalidate_current_thread_spans();
    match result {
        Ok(outcome) => Run {
            outcome,
            time,
            panic: None,
        },
        Err(payload) => {
            let recorded = LAST_PANIC.lock().unwrap_or_else(|e| e.into_inner()).take();
            let msg = recorded.unwrap_or_else(|| {
                payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "a panic with a non-string payload".into())
            });
            Run {
                outcome: Outcome::Panic,
                time,
                panic: Some(msg),
            }
        }
    }
}

/// Per-category tallies.
#[derive(Debug, Clone, Default)]
pub struct Stats {
    pub inputs: usize,
    pub rejected: usize,
    pub analysis_errors: usize,
    pub analysed: usize,
    pub panics: usize,
    pub times: Vec<Duration>,
}

impl Stats {
    pub fn record(&mut self, run: &Run) {
        self.inputs += 1;
        match run.outcome {
            Outcome::Rejected => self.rejected += 1,
            Outcome::AnalysisError => self.analysis_errors += 1,
            Outcome::Analysed => self.analysed += 1,
            Outcome::Panic => self.panics += 1,
        }
        self.times.push(run.time);
    }

    /// (max, p99.9, median) time per input.
    pub fn quantiles(&self) -> (Duration, Duration, Duration) {
        if self.times.is_empty() {
            return (Duration::ZERO, Duration::ZERO, Duration::ZERO);
        }
        let mut t = self.times.clone();
        t.sort();
        let q = |p: f64| t[((t.len() - 1) as f64 * p).round() as usize];
        (t[t.len() - 1], q(0.999), q(0.5))
    }

    pub fn over(&self, bound: Duration) -> usize {
        self.times.iter().filter(|t| **t > bound).count()
    }
}
