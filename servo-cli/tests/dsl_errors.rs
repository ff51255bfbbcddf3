//! Every DSL error case, written once and checked both as a CLI message and as a spanned
//! compile error.
//!
//! The cases are the files of `docs/examples/errors/` (the DSL reference, docs/dsl.md, links
//! them): each is a minimal model whose expected errors are leading comment lines of the file
//! itself, e.g. ``// error 7:22: unknown name `mm` | (did you mean `m`?)`` (the syntax is in
//! `docs/examples/errors/README.md`). For every case this test
//!
//! - runs `servo analyze CASE` (with the case's `--const`s) and holds stderr to exactly the
//!   expected errors, in order, each `CASE:LINE:COL: error: MESSAGE` with the source line and a
//!   caret at COL under it (an analysis error: `error: CASE: cannot analyse model …`), with
//!   exit status 1 and nothing on stdout;
//! - expands the same source in-process with the body of `servo_model!`,
//!   [`servo_model::expand::expand`]: inline (the file's text tokenized by proc-macro2, whose
//!   spans carry lines and columns outside a proc macro too), one `compile_error!` per
//!   expected error, its span starting at LINE:COL; and in the file form
//!   (`file = "CASE", const f = …`), one `compile_error!` at the path literal whose text lists
//!   `CASE:LINE:COL: MESSAGE` and the source line for each expected error. Cases with
//!   `consts:` and sources Rust cannot tokenize (an unbalanced bracket) have no inline form.
//!
//! **To add a case**, add one file, `docs/examples/errors/NAME.servo`, with its `// error
//! LINE:COL: …` lines on top, and link it from the "Errors" section of docs/dsl.md (checked
//! below). Nothing else registers it. Count positions in the file (1-based, the comment lines
//! included) by reading it, not by copying what the compiler prints.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::str::FromStr;

use proc_macro2::{Delimiter, LineColumn, Literal, TokenStream, TokenTree};

/// The directory of the cases, relative to the root of the repository.
const CASES: &str = "docs/examples/errors";

/// The root of the repository.
fn root() -> PathBuf {
    let cli = Path::new(env!("CARGO_MANIFEST_DIR"));
    cli.parent().unwrap_or(cli).to_owned()
}

/// Where the compiler reports an expected error.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// A front-end error: at LINE:COL in the CLI and in the macro.
    Front,
    /// A model the analysis refuses: without a position in the CLI
    /// (`error: FILE: cannot analyse model …`), at the model's name (LINE:COL) in the macro.
    Analysis,
}

/// One `// error LINE:COL: fragment | fragment` line.
#[derive(Debug)]
struct Expected {
    kind: Kind,
    line: usize,
    column: usize,
    /// Text the message contains, or, written `!text`, must not contain.
    fragments: Vec<(bool, String)>,
}

impl Expected {
    fn at(&self) -> String {
        format!("{}:{}", self.line, self.column)
    }

    /// What is wrong with `message` as this error's message, if anything.
    fn check_message(&self, message: &str) -> Option<String> {
        let wrong: Vec<String> = self
            .fragments
            .iter()
            .filter(|(present, f)| message.contains(f.as_str()) != *present)
            .map(|(present, f)| {
                if *present {
                    format!("lacks `{f}`")
                } else {
                    format!("should not contain `{f}`")
                }
            })
            .collect();
        (!wrong.is_empty()).then(|| format!("the message `{message}` {}", wrong.join(" and ")))
    }
}

/// A case file and what its header lines expect.
struct Case {
    /// The path relative to the root, as the CLI is given it and prints it.
    shown: String,
    path: PathBuf,
    source: String,
    consts: Vec<(String, u64)>,
    expected: Vec<Expected>,
}

impl Case {
    /// The source line `line` (1-based), as the error renderings quote it.
    fn source_line(&self, line: usize) -> &str {
        self.source.lines().nth(line.wrapping_sub(1)).unwrap_or("")
    }
}

/// The case in `path`, or what is wrong with its header.
fn read_case(path: &Path) -> Result<Case, String> {
    let name = path.file_name().unwrap().to_string_lossy();
    let shown = format!("{CASES}/{name}");
    let source =
        std::fs::read_to_string(path).map_err(|e| format!("{shown}: cannot read it: {e}"))?;
    let mut consts = Vec::new();
    let mut expected = Vec::new();
    for (i, line) in source.lines().enumerate() {
        let Some(body) = line.strip_prefix("//").filter(|_| !line.starts_with("///")) else {
            break; // the header ends at the first line that is not a `//` comment
        };
        let body = body.trim();
        let bad = |what: &str| format!("{shown}:{}: {what}: `{line}`", i + 1);
        if let Some(list) = body.strip_prefix("consts:") {
            for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                let (k, v) = item
                    .split_once('=')
                    .ok_or_else(|| bad("expected `// consts: NAME=INTEGER, ...`"))?;
                let v = v
                    .trim()
                    .parse::<u64>()
                    .map_err(|_| bad("a const is a non-negative integer"))?;
                consts.push((k.trim().to_owned(), v));
            }
        } else if let Some((kind, rest)) = body
            .strip_prefix("analysis error")
            .map(|r| (Kind::Analysis, r))
            .or_else(|| body.strip_prefix("error").map(|r| (Kind::Front, r)))
        {
            let parsed = (|| {
                let rest = rest.strip_prefix(' ')?;
                let (line_no, rest) = rest.split_once(':')?;
                let (column, rest) = rest.split_once(':')?;
                let fragments: Vec<(bool, String)> = rest
                    .split('|')
                    .map(str::trim)
                    .filter(|f| !f.is_empty())
                    .map(|f| match f.strip_prefix('!') {
                        Some(absent) => (false, absent.trim().to_owned()),
                        None => (true, f.to_owned()),
                    })
                    .collect();
                Some(Expected {
                    kind,
                    line: line_no.trim().parse().ok()?,
                    column: column.trim().parse().ok()?,
                    fragments: (!fragments.is_empty()).then_some(fragments)?,
                })
            })();
            expected.push(
                parsed.ok_or_else(|| {
                    bad("expected `// error LINE:COLUMN: fragment | fragment ...`")
                })?,
            );
        }
    }
    if expected.is_empty() {
        return Err(format!(
            "{shown}: no expected errors: a case starts with `// error LINE:COLUMN: ...` lines \
             ({CASES}/README.md)"
        ));
    }
    if expected.iter().any(|e| e.kind == Kind::Analysis)
        && expected.iter().any(|e| e.kind == Kind::Front)
    {
        return Err(format!(
            "{shown}: a model the front end refuses never reaches the analysis: \
             `analysis error` and `error` lines cannot be mixed"
        ));
    }
    Ok(Case {
        shown,
        path: path.to_owned(),
        source,
        consts,
        expected,
    })
}

fn cases() -> Vec<PathBuf> {
    let dir = root().join(CASES);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "servo"))
        .collect();
    files.sort();
    files
}

// ---- the CLI ---------------------------------------------------------------------------------

/// One error as `servo analyze` prints it: the first line and the `  | ` lines under it.
struct Printed {
    first: String,
    context: Vec<String>,
}

fn printed_errors(stderr: &str) -> Vec<Printed> {
    let mut out: Vec<Printed> = Vec::new();
    for line in stderr.lines() {
        match out.last_mut() {
            Some(last) if line.starts_with("  | ") || line == "  |" => {
                last.context.push(line.to_owned());
            }
            _ => out.push(Printed {
                first: line.to_owned(),
                context: Vec::new(),
            }),
        }
    }
    out
}

/// What is wrong with `printed` as the CLI's rendering of `expected`, if anything.
fn check_printed(case: &Case, expected: &Expected, printed: &Printed) -> Option<String> {
    let first = &printed.first;
    match expected.kind {
        Kind::Front => {
            let prefix = format!("{}:{}: error: ", case.shown, expected.at());
            let Some(message) = first.strip_prefix(&prefix) else {
                return Some(format!("expected `{prefix}…`, found `{first}`"));
            };
            if let Some(wrong) = expected.check_message(message) {
                return Some(wrong);
            }
            let line = case.source_line(expected.line);
            let caret = printed.context.get(1).and_then(|c| c.strip_prefix("  | "));
            // A line longer than the 500 characters an error shows is quoted as a window,
            // `…` for what is cut, with the caret under the same character.
            let full = (format!("  | {line}"), expected.column - 1);
            let (quoted, spaces) = match printed
                .context
                .first()
                .and_then(|q| q.strip_prefix("  | …"))
            {
                Some(window) if line.chars().count() > 500 => {
                    let window = window.strip_suffix('…').unwrap_or(window);
                    match line.find(window).map(|b| line[..b].chars().count()) {
                        Some(start) if window.chars().count() == 500 && start < expected.column => {
                            (printed.context[0].clone(), expected.column - start)
                        }
                        _ => full,
                    }
                }
                _ => full,
            };
            let caret_at_column = caret.is_some_and(|c| {
                let marks = c.trim_start_matches(' ');
                c.chars().count() - marks.chars().count() == spaces
                    && !marks.is_empty()
                    && marks.chars().all(|m| m == '^')
            });
            if printed.context.len() != 2 || printed.context[0] != quoted || !caret_at_column {
                return Some(format!(
                    "`{first}` should be followed by `{quoted}` and a caret at column {}, found:\n{}",
                    expected.column,
                    printed.context.join("\n")
                ));
            }
            None
        }
        Kind::Analysis => {
            let prefix = format!("error: {}: cannot analyse model ", case.shown);
            if !first.starts_with(&prefix) {
                return Some(format!("expected `{prefix}…`, found `{first}`"));
            }
            if !printed.context.is_empty() {
                return Some(format!(
                    "`{first}` has no position, yet is followed by:\n{}",
                    printed.context.join("\n")
                ));
            }
            expected.check_message(first)
        }
    }
}

/// Problems of `servo analyze CASE --const …`.
fn check_cli(case: &Case) -> Vec<String> {
    let mut command = Command::new(env!("CARGO_BIN_EXE_servo"));
    command.arg("analyze").arg(&case.shown).current_dir(root());
    for (k, v) in &case.consts {
        command.arg("--const").arg(format!("{k}={v}"));
    }
    let out = command.output().expect("running servo");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let mut problems = Vec::new();
    if stderr.contains("panicked") {
        problems.push(format!("the CLI panicked:\n{stderr}"));
        return problems;
    }
    if out.status.code() != Some(1) {
        problems.push(format!(
            "the CLI should exit with status 1, not {:?}",
            out.status
        ));
    }
    if !out.stdout.is_empty() {
        problems.push(format!(
            "the CLI printed on stdout:\n{}",
            String::from_utf8_lossy(&out.stdout)
        ));
    }
    let printed = printed_errors(&stderr);
    if printed.len() != case.expected.len() {
        problems.push(format!(
            "the CLI printed {} error(s), expected {}:\n{stderr}",
            printed.len(),
            case.expected.len()
        ));
        return problems;
    }
    for (i, (expected, printed)) in case.expected.iter().zip(&printed).enumerate() {
        if let Some(wrong) = check_printed(case, expected, printed) {
            problems.push(format!("CLI, error {} ({}): {wrong}", i + 1, expected.at()));
        }
    }
    problems
}

// ---- the macro -------------------------------------------------------------------------------

/// The `compile_error!("…")`s of an expansion: where each starts and its message.
fn compile_errors(tokens: TokenStream) -> Vec<(LineColumn, String)> {
    let mut out = Vec::new();
    collect_compile_errors(tokens, &mut out);
    out
}

fn collect_compile_errors(tokens: TokenStream, out: &mut Vec<(LineColumn, String)>) {
    let trees: Vec<TokenTree> = tokens.into_iter().collect();
    for (i, tree) in trees.iter().enumerate() {
        match (tree, trees.get(i + 1), trees.get(i + 2)) {
            (
                TokenTree::Ident(name),
                Some(TokenTree::Punct(bang)),
                Some(TokenTree::Group(args)),
            ) if name == "compile_error"
                && bang.as_char() == '!'
                && args.delimiter() == Delimiter::Parenthesis =>
            {
                let message = match args.stream().into_iter().collect::<Vec<_>>().as_slice() {
                    [TokenTree::Literal(lit)] => unquote(&lit.to_string()),
                    _ => None,
                };
                let message =
                    message.unwrap_or_else(|| format!("<not a string literal: {}>", args.stream()));
                out.push((name.span().start(), message));
            }
            (TokenTree::Group(g), _, _) => collect_compile_errors(g.stream(), out),
            _ => {}
        }
    }
}

/// The value of a string literal as proc-macro2 prints it (`Literal::string` escapes with
/// `char::escape_debug`).
fn unquote(literal: &str) -> Option<String> {
    let body = literal.strip_prefix('"')?.strip_suffix('"')?;
    let mut out = String::new();
    let mut chars = body.chars();
    while let Some(c) = chars.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match chars.next()? {
            'n' => out.push('\n'),
            't' => out.push('\t'),
            'r' => out.push('\r'),
            '0' => out.push('\0'),
            'x' => {
                let hex: String = chars.by_ref().take(2).collect();
                out.push(char::from(u8::from_str_radix(&hex, 16).ok()?));
            }
            'u' => {
                let hex: String = chars
                    .by_ref()
                    .skip_while(|&c| c == '{')
                    .take_while(|&c| c != '}')
                    .collect();
                out.push(char::from_u32(u32::from_str_radix(&hex, 16).ok()?)?);
            }
            other => out.push(other), // `\\`, `\"`, `\'`
        }
    }
    Some(out)
}

/// The expansion of `input`, or the panic's message.
fn expand(input: TokenStream) -> Result<TokenStream, String> {
    catch_unwind(AssertUnwindSafe(|| servo_model::expand::expand(input))).map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
            .unwrap_or_default()
    })
}

/// Problems of `servo_model! { <the file's text> }`.
fn check_inline(case: &Case) -> Vec<String> {
    if !case.consts.is_empty() {
        return Vec::new(); // sizes are given to the file form only
    }
    let Ok(tokens) = TokenStream::from_str(&case.source) else {
        return Vec::new(); // rustc would refuse the invocation before the macro runs
    };
    let errors = match expand(tokens) {
        Ok(out) => compile_errors(out),
        Err(panic) => return vec![format!("the inline macro panicked: {panic}")],
    };
    let shown: Vec<String> = errors
        .iter()
        .map(|(at, m)| format!("{}:{}: {m}", at.line, at.column + 1))
        .collect();
    if errors.len() != case.expected.len() {
        return vec![format!(
            "the inline macro gave {} compile_error!(s), expected {}:\n{}",
            errors.len(),
            case.expected.len(),
            shown.join("\n")
        )];
    }
    let mut problems = Vec::new();
    for (i, (expected, (at, message))) in case.expected.iter().zip(&errors).enumerate() {
        let wrong = if (at.line, at.column + 1) != (expected.line, expected.column) {
            Some(format!("spans {}:{}: {message}", at.line, at.column + 1))
        } else {
            expected.check_message(message)
        };
        if let Some(wrong) = wrong {
            problems.push(format!(
                "inline macro, error {} ({}): {wrong}",
                i + 1,
                expected.at()
            ));
        }
    }
    problems
}

/// Problems of `servo_model!(file = "CASE", const f = …)`.
fn check_file_form(case: &Case) -> Vec<String> {
    let path = case.path.to_string_lossy().into_owned();
    let literal = Literal::string(&path);
    let mut input = format!("file = {literal}");
    for (k, v) in &case.consts {
        input.push_str(&format!(", const {k} = {v}"));
    }
    let input = TokenStream::from_str(&input).expect("the file form's arguments tokenize");
    let literal_at = input.clone().into_iter().nth(2).expect("the path").span();
    let errors = match expand(input) {
        Ok(out) => compile_errors(out),
        Err(panic) => return vec![format!("the file form panicked: {panic}")],
    };
    let mut problems = Vec::new();
    if errors.iter().any(|(at, _)| *at != literal_at.start()) {
        problems.push("the file form's errors should span the path literal".to_owned());
    }
    let messages: Vec<&str> = errors.iter().map(|(_, m)| m.as_str()).collect();
    if case.expected[0].kind == Kind::Analysis {
        // One error per model, at the path literal, without a position in the file.
        if messages.len() != case.expected.len() {
            problems.push(format!(
                "the file form gave {} compile_error!(s), expected {}:\n{}",
                messages.len(),
                case.expected.len(),
                messages.join("\n")
            ));
            return problems;
        }
        for (i, (expected, message)) in case.expected.iter().zip(&messages).enumerate() {
            if let Some(wrong) = expected.check_message(message) {
                problems.push(format!("file form, error {}: {wrong}", i + 1));
            }
        }
        return problems;
    }
    // One error that lists them all: `PATH:LINE:COL: MESSAGE` and `  | SOURCE LINE` each.
    let [message] = messages.as_slice() else {
        problems.push(format!(
            "the file form gave {} compile_error!(s), expected 1 listing every error:\n{}",
            messages.len(),
            messages.join("\n")
        ));
        return problems;
    };
    let lines: Vec<&str> = message.lines().collect();
    if lines.len() != 2 * case.expected.len() {
        problems.push(format!(
            "the file form should list {} error(s), each with its source line, found:\n{message}",
            case.expected.len()
        ));
        return problems;
    }
    for (i, (expected, pair)) in case.expected.iter().zip(lines.chunks(2)).enumerate() {
        let prefix = format!("{path}:{}: ", expected.at());
        let quoted = format!("  | {}", case.source_line(expected.line));
        let wrong = match pair[0].strip_prefix(&prefix) {
            None => Some(format!("expected `{prefix}…`, found `{}`", pair[0])),
            Some(_) if pair[1] != quoted => {
                Some(format!("expected `{quoted}`, found `{}`", pair[1]))
            }
            Some(m) => expected.check_message(m),
        };
        if let Some(wrong) = wrong {
            problems.push(format!(
                "file form, error {} ({}): {wrong}",
                i + 1,
                expected.at()
            ));
        }
    }
    problems
}

// ---- the tests -------------------------------------------------------------------------------

#[test]
fn every_case_gives_its_errors_in_the_cli_and_in_the_macro() {
    let files = cases();
    assert!(!files.is_empty(), "no cases in {CASES}");
    let mut problems = Vec::new();
    for file in &files {
        let case = match read_case(file) {
            Ok(case) => case,
            Err(e) => {
                problems.push(e);
                continue;
            }
        };
        let found: Vec<String> = [
            check_cli(&case),
            check_inline(&case),
            check_file_form(&case),
        ]
        .concat()
        .into_iter()
        .map(|p| format!("{}: {p}", case.shown))
        .collect();
        problems.extend(found);
    }
    assert!(
        problems.is_empty(),
        "{} problem(s) in {} case(s):\n\n{}",
        problems.len(),
        files.len(),
        problems.join("\n\n")
    );
}

/// docs/dsl.md links every case (so users see every error class), and every case it links
/// exists.
#[test]
fn the_dsl_reference_links_every_case() {
    let dsl = std::fs::read_to_string(root().join("docs/dsl.md")).expect("docs/dsl.md");
    let mut problems = Vec::new();
    let names: Vec<String> = cases()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for name in &names {
        if !dsl.contains(&format!("(examples/errors/{name})")) {
            problems.push(format!("docs/dsl.md does not link examples/errors/{name}"));
        }
    }
    for linked in dsl.split("(examples/errors/").skip(1) {
        let name = linked.split(')').next().unwrap_or("");
        if name.ends_with(".servo") && !names.iter().any(|n| n == name) {
            problems.push(format!(
                "docs/dsl.md links examples/errors/{name}, which does not exist"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// The checks themselves: a header that says nothing, or says it wrong, is a failure that
/// names the file.
#[test]
fn a_case_without_expectations_is_refused() {
    let dir = std::env::temp_dir().join(format!("servo-dsl-errors-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let none = write("none.servo", "// Only prose.\nmodel M { }\n");
    let err = read_case(&none).err().expect("refused");
    assert!(
        err.contains("none.servo") && err.contains("no expected errors"),
        "{err}"
    );
    let typo = write("typo.servo", "// error 3: unknown name `q`\nmodel M { }\n");
    let err = read_case(&typo).err().expect("refused");
    assert!(
        err.contains("typo.servo:1") && err.contains("LINE:COLUMN"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_wrong_expectation_is_reported() {
    let case = Case {
        shown: "in_memory.servo".to_owned(),
        path: PathBuf::from("in_memory.servo"),
        source: "model M {\n    coordinates { x }\n    inputs { F }\n    \
                 kinetic_energy = der(x)^2 / 2 + q;\n    generalized_forces { x = F }\n    \
                 outputs { z = x }\n}\n"
            .to_owned(),
        consts: Vec::new(),
        expected: vec![Expected {
            kind: Kind::Front,
            line: 4,
            column: 5,
            fragments: vec![(true, "unknown name `q`".to_owned())],
        }],
    };
    let problems = check_inline(&case);
    assert!(
        problems.len() == 1 && problems[0].contains("spans 4:37: unknown name `q`"),
        "{problems:?}"
    );
}
