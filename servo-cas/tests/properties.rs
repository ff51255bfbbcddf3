//! Property tests of the CAS against an independent reference.
//!
//! Each case is a random expression tree [`Ast`] over the symbols `x`, `y`, `z`: small
//! integer and rational constants, `+ - * /`, integer powers `-3..=4`, `sqrt(a^2 + 1)`,
//! `sin`, `cos`, `exp` of bounded arguments (`sin a`, `cos a`, `a/sqrt(a^2 + 1)`, a leaf),
//! and `ln(a^2 + 1)` — so every function is defined wherever its argument is finite. The
//! tree is built into a [`Cas`] through the public constructors (`add2`, `sub`, `mul2`,
//! `div`, `powi`, `sqrt`, `sin`, `cos`, `func`), and *also* evaluated directly in `f64` by
//! [`Ast::eval`], which is plain floating-point arithmetic on the tree and never calls the
//! CAS. That direct evaluation is the source of every expected value below.
//!
//! Properties (256 cases each, `PROPTEST_CASES` overrides; 4 random points in `[-2, 2]^3` per
//! case where values are compared):
//!
//! a. `canonical_form_preserves_value`: the canonical expression the constructors built
//!    (flattening, collecting terms and bases, folding constants, exact radicals, ...)
//!    evaluates (`Cas::eval`) to the reference value within `1e-9 * (1 + |ref|)`.
//! b. `simplify_and_expand_preserve_value`: the same for `Cas::simplify(e)`,
//!    `Cas::expand(e)` (whenever it returns `Ok`; a small term limit keeps debug runs fast)
//!    and `simplify(expand(e))` (the zero test's pipeline), against the same reference.
//! c. `derivative_matches_finite_difference`: `Cas::diff(e, x)` evaluated at the point
//!    agrees with the central difference `(f(x+h) - f(x-h)) / 2h`, `h = 1e-5`, of the
//!    reference `f`, within `1e-5 * (1 + |d| + |f|)` (the reasoning is at
//!    [`FD_TOLERANCE`]).
//! d. `program_matches_eval`: the CSE straight-line program compiled from `[e, de/dx]`
//!    gives the same values as `Cas::eval` (relative `1e-12 * (1 + |v|)`, or both NaN).
//!    Here the expected value is `Cas::eval` itself: the property is that two evaluators of
//!    the same DAG agree.
//! e. `print_parse_round_trip`: `parse(print(e)) == e` (id equality) for `e`, its
//!    simplification, expansion and derivative; printing twice is identical, and the text
//!    parsed into a fresh arena prints to the same text (creation history does not matter).
//!    **Currently fails**: see `regression_print_parse_coefficient_times_sum`.
//! e'. `print_parse_preserves_value`: the weaker half of e that holds today — the parsed text
//!    evaluates to the reference value (as in a), and parsing the text into the same arena or
//!    into a fresh one prints identically.
//!
//! Which points are skipped, and why. A point is skipped (not compared) when the reference
//! is non-finite or `|ref| > 1e6`, and also when the comparison would be ill-conditioned:
//! the reference and the CAS expression each get a first-order rounding error bound
//! (`Ast::eval`'s `err`, [`eval_error_bound`] for a CAS expression), and if the bounds exceed
//! a fraction of the tolerance (1% in a, b and e'; 10% in c and d, where d has only the CAS
//! form's bound), float rounding alone — of the reference or of the (legitimately different,
//! e.g. expanded) CAS form — could exceed the tolerance, so a mismatch would say nothing
//! about the CAS. The bound looks only at the conditioning of each form, never at the
//! difference being tested; a NaN from the CAS is never skipped.
//! Each property prints its counts (checked / skipped) to stderr (`--nocapture`).
//!
//! Counterexamples found by these properties are pinned as plain `#[test]`s at the end of the
//! file (`regression_*`), with the expected value derived by hand.

use std::cell::Cell;
use std::collections::HashMap;
use std::fmt;
use std::time::Instant;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestCaseResult, TestRunner};
use servo_cas::{Cas, CasError, ExprId, Func, Node, Program, Symbol};

// ---- the reference expression tree ---------------------------------------------------------

/// A random expression, evaluated directly (the reference) and built into the CAS.
#[derive(Clone)]
enum Ast {
    /// `x`, `y` or `z`.
    Var(usize),
    Int(i64),
    /// `p/q`.
    Rat(i64, i64),
    Add(Box<Ast>, Box<Ast>),
    Sub(Box<Ast>, Box<Ast>),
    Mul(Box<Ast>, Box<Ast>),
    Div(Box<Ast>, Box<Ast>),
    PowI(Box<Ast>, i64),
    /// `sqrt(a^2 + 1)`.
    SqrtSq1(Box<Ast>),
    Sin(Box<Ast>),
    Cos(Box<Ast>),
    /// `exp(a)`; the strategy only wraps bounded arguments.
    Exp(Box<Ast>),
    /// `ln(a^2 + 1)`.
    LnSq1(Box<Ast>),
}

const NAMES: [&str; 3] = ["x", "y", "z"];

/// Infix, fully parenthesised: what proptest prints for a counterexample.
impl fmt::Debug for Ast {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ast::Var(i) => write!(f, "{}", NAMES[*i]),
            Ast::Int(n) if *n < 0 => write!(f, "({n})"),
            Ast::Int(n) => write!(f, "{n}"),
            Ast::Rat(p, q) => write!(f, "({p}/{q})"),
            Ast::Add(a, b) => write!(f, "({a:?} + {b:?})"),
            Ast::Sub(a, b) => write!(f, "({a:?} - {b:?})"),
            Ast::Mul(a, b) => write!(f, "({a:?} * {b:?})"),
            Ast::Div(a, b) => write!(f, "({a:?} / {b:?})"),
            Ast::PowI(a, n) => write!(f, "({a:?})^({n})"),
            Ast::SqrtSq1(a) => write!(f, "sqrt(({a:?})^2 + 1)"),
            Ast::Sin(a) => write!(f, "sin({a:?})"),
            Ast::Cos(a) => write!(f, "cos({a:?})"),
            Ast::Exp(a) => write!(f, "exp({a:?})"),
            Ast::LnSq1(a) => write!(f, "ln(({a:?})^2 + 1)"),
        }
    }
}

/// A reference value and a first-order bound on its rounding error.
#[derive(Clone, Copy, Debug)]
struct Val {
    v: f64,
    err: f64,
}

const EPS: f64 = f64::EPSILON;

impl Ast {
    /// The value at `p = [x, y, z]`, by direct `f64` arithmetic on the tree (the reference),
    /// with a running bound on the accumulated rounding error.
    fn eval(&self, p: [f64; 3]) -> Val {
        let val = |v: f64, err: f64| Val { v, err };
        match self {
            Ast::Var(i) => val(p[*i], 0.0),
            Ast::Int(n) => val(*n as f64, 0.0),
            Ast::Rat(a, b) => {
                let v = *a as f64 / *b as f64;
                val(v, EPS * v.abs())
            }
            Ast::Add(a, b) | Ast::Sub(a, b) => {
                let (a, b) = (a.eval(p), b.eval(p));
                let v = if matches!(self, Ast::Add(..)) {
                    a.v + b.v
                } else {
                    a.v - b.v
                };
                val(v, a.err + b.err + EPS * v.abs())
            }
            Ast::Mul(a, b) => {
                let (a, b) = (a.eval(p), b.eval(p));
                let v = a.v * b.v;
                val(v, b.v.abs() * a.err + a.v.abs() * b.err + EPS * v.abs())
            }
            Ast::Div(a, b) => {
                let (a, b) = (a.eval(p), b.eval(p));
                let v = a.v / b.v;
                val(v, (a.err + v.abs() * b.err) / b.v.abs() + EPS * v.abs())
            }
            Ast::PowI(a, n) => {
                let a = a.eval(p);
                let n32 = i32::try_from(*n).expect("small exponent");
                let v = a.v.powi(n32);
                let k = n.unsigned_abs() as f64;
                let dv = k * a.v.abs().powi(n32 - 1);
                val(v, dv * a.err + k * EPS * v.abs())
            }
            Ast::SqrtSq1(a) => {
                let a = a.eval(p);
                let v = (a.v * a.v + 1.0).sqrt();
                val(v, a.v.abs() / v * a.err + 2.0 * EPS * v)
            }
            Ast::Sin(a) => {
                let a = a.eval(p);
                let v = a.v.sin();
                val(v, a.v.cos().abs() * a.err + EPS)
            }
            Ast::Cos(a) => {
                let a = a.eval(p);
                let v = a.v.cos();
                val(v, a.v.sin().abs() * a.err + EPS)
            }
            Ast::Exp(a) => {
                let a = a.eval(p);
                let v = a.v.exp();
                val(v, v * a.err + EPS * v)
            }
            Ast::LnSq1(a) => {
                let a = a.eval(p);
                let v = (a.v * a.v).ln_1p();
                val(v, 2.0 * a.v.abs() / (1.0 + a.v * a.v) * a.err + 2.0 * EPS)
            }
        }
    }

    /// The same tree, built with the CAS constructors.
    fn build(&self, cas: &mut Cas, vars: &[ExprId; 3]) -> ExprId {
        match self {
            Ast::Var(i) => vars[*i],
            Ast::Int(n) => cas.int(*n),
            Ast::Rat(p, q) => cas.rational(*p, *q),
            Ast::Add(a, b) => {
                let (a, b) = (a.build(cas, vars), b.build(cas, vars));
                cas.add2(a, b)
            }
            Ast::Sub(a, b) => {
                let (a, b) = (a.build(cas, vars), b.build(cas, vars));
                cas.sub(a, b)
            }
            Ast::Mul(a, b) => {
                let (a, b) = (a.build(cas, vars), b.build(cas, vars));
                cas.mul2(a, b)
            }
            Ast::Div(a, b) => {
                let (a, b) = (a.build(cas, vars), b.build(cas, vars));
                cas.div(a, b)
            }
            Ast::PowI(a, n) => {
                let a = a.build(cas, vars);
                cas.powi(a, *n)
            }
            Ast::SqrtSq1(a) => {
                let s = square_plus_one(cas, a, vars);
                cas.sqrt(s)
            }
            Ast::Sin(a) => {
                let a = a.build(cas, vars);
                cas.sin(a)
            }
            Ast::Cos(a) => {
                let a = a.build(cas, vars);
                cas.cos(a)
            }
            Ast::Exp(a) => {
                let a = a.build(cas, vars);
                cas.func(Func::Exp, a)
            }
            Ast::LnSq1(a) => {
                let s = square_plus_one(cas, a, vars);
                cas.func(Func::Ln, s)
            }
        }
    }
}

/// `a^2 + 1` in the CAS.
fn square_plus_one(cas: &mut Cas, a: &Ast, vars: &[ExprId; 3]) -> ExprId {
    let a = a.build(cas, vars);
    let a2 = cas.powi(a, 2);
    let one = cas.one();
    cas.add2(a2, one)
}

fn bx(a: Ast) -> Box<Ast> {
    Box::new(a)
}

fn leaf() -> impl Strategy<Value = Ast> {
    prop_oneof![
        4 => (0usize..3).prop_map(Ast::Var),
        2 => (-3i64..=3).prop_map(Ast::Int),
        1 => (-5i64..=5, 2i64..=5).prop_map(|(p, q)| Ast::Rat(p, q)),
    ]
}

/// Random trees: depth at most 5 levels of recursion, about 40 nodes.
fn ast() -> impl Strategy<Value = Ast> {
    leaf().prop_recursive(5, 40, 1, |inner| {
        let bounded = prop_oneof![
            inner.clone().prop_map(|a| Ast::Sin(bx(a))),
            inner.clone().prop_map(|a| Ast::Cos(bx(a))),
            inner
                .clone()
                .prop_map(|a| Ast::Div(bx(a.clone()), bx(Ast::SqrtSq1(bx(a))))),
            leaf(),
        ];
        prop_oneof![
            3 => (inner.clone(), inner.clone()).prop_map(|(a, b)| Ast::Add(bx(a), bx(b))),
            2 => (inner.clone(), inner.clone()).prop_map(|(a, b)| Ast::Sub(bx(a), bx(b))),
            3 => (inner.clone(), inner.clone()).prop_map(|(a, b)| Ast::Mul(bx(a), bx(b))),
            2 => (inner.clone(), inner.clone()).prop_map(|(a, b)| Ast::Div(bx(a), bx(b))),
            2 => (inner.clone(), -3i64..=4).prop_map(|(a, n)| Ast::PowI(bx(a), n)),
            1 => inner.clone().prop_map(|a| Ast::SqrtSq1(bx(a))),
            1 => inner.clone().prop_map(|a| Ast::Sin(bx(a))),
            1 => inner.clone().prop_map(|a| Ast::Cos(bx(a))),
            1 => bounded.prop_map(|a| Ast::Exp(bx(a))),
            1 => inner.prop_map(|a| Ast::LnSq1(bx(a))),
        ]
    })
}

/// Evaluation points in `[-2, 2]^3`.
fn points() -> impl Strategy<Value = Vec<[f64; 3]>> {
    prop::collection::vec(prop::array::uniform3(-2.0f64..=2.0), 4)
}

// ---- evaluating CAS expressions ------------------------------------------------------------

/// The arena with `x`, `y`, `z` and their symbol expressions.
fn arena() -> (Cas, [Symbol; 3], [ExprId; 3]) {
    let mut cas = Cas::new();
    let syms = NAMES.map(|n| cas.symbol(n));
    let vars = syms.map(|s| cas.sym_expr(s));
    (cas, syms, vars)
}

fn bindings(syms: &[Symbol; 3], p: [f64; 3]) -> HashMap<Symbol, f64> {
    syms.iter().copied().zip(p).collect()
}

fn cas_eval(cas: &Cas, e: ExprId, syms: &[Symbol; 3], p: [f64; 3]) -> f64 {
    cas.eval(e, &bindings(syms, p))
        .expect("every symbol is bound")
}

/// A first-order bound on the rounding error of evaluating the CAS expression `e` at `p` in
/// `f64` (the conditioning of this particular form; it is not the value under test). Walks
/// the DAG with the public node API and mirrors `Cas::eval`'s operations.
fn eval_error_bound(cas: &Cas, e: ExprId, syms: &[Symbol; 3], p: [f64; 3]) -> f64 {
    let mut val: HashMap<ExprId, (f64, f64)> = HashMap::new();
    for n in cas.topological_order(&[e]) {
        let ve = match cas.node(n) {
            Node::Num(r) => {
                let v = servo_cas::number::to_f64(r);
                (v, EPS * v.abs())
            }
            Node::Pi => (std::f64::consts::PI, EPS * std::f64::consts::PI),
            Node::Sym(s) => (p[syms.iter().position(|t| t == s).expect("x, y or z")], 0.0),
            Node::Undefined => (f64::NAN, f64::NAN),
            Node::Add(xs) => {
                let v: f64 = xs.iter().map(|x| val[x].0).sum();
                let abs: f64 = xs.iter().map(|x| val[x].0.abs()).sum();
                let err: f64 = xs.iter().map(|x| val[x].1).sum();
                (v, err + EPS * (xs.len() - 1) as f64 * abs)
            }
            Node::Mul(xs) => {
                let v: f64 = xs.iter().map(|x| val[x].0).product();
                let mut err = EPS * (xs.len() - 1) as f64 * v.abs();
                for (i, x) in xs.iter().enumerate() {
                    let others: f64 = xs
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != i)
                        .map(|(_, y)| val[y].0.abs())
                        .product();
                    err += val[x].1 * others;
                }
                (v, err)
            }
            Node::Pow(b, x) => {
                let ((bv, be), (xv, xe)) = (val[b], val[x]);
                let k = cas.as_integer(*x).and_then(|n| i32::try_from(n).ok());
                let v = match k {
                    Some(k) => bv.powi(k),
                    None if xv == 0.5 => bv.sqrt(),
                    None => bv.powf(xv),
                };
                let dbase = (xv * bv.abs().powf(xv - 1.0)).abs();
                let dexp = if xe == 0.0 {
                    0.0
                } else {
                    (v * bv.abs().ln()).abs() * xe
                };
                (v, dbase * be + dexp + EPS * (1.0 + xv.abs()) * v.abs())
            }
            Node::Func(f, x) => {
                let (xv, xe) = val[x];
                let v = f.apply(xv);
                let slope = match f {
                    Func::Sin => xv.cos().abs(),
                    Func::Cos => xv.sin().abs(),
                    Func::Tan => 1.0 + v * v,
                    Func::Exp => v.abs(),
                    Func::Ln => 1.0 / xv.abs(),
                    Func::Abs => 1.0,
                };
                (v, slope * xe + EPS * v.abs().max(1.0))
            }
        };
        val.insert(n, ve);
    }
    val[&e].1
}

// ---- running a property --------------------------------------------------------------------

/// Counts of what a property compared and skipped.
#[derive(Default)]
struct Stats {
    cases: Cell<usize>,
    checked: Cell<usize>,
    skip_nonfinite: Cell<usize>,
    skip_large: Cell<usize>,
    skip_conditioning: Cell<usize>,
    other: Cell<usize>,
}

fn bump(c: &Cell<usize>) {
    c.set(c.get() + 1);
}

impl fmt::Display for Stats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} cases, {} comparisons; skipped: {} non-finite, {} large, {} ill-conditioned; \
             {} other (see the property)",
            self.cases.get(),
            self.checked.get(),
            self.skip_nonfinite.get(),
            self.skip_large.get(),
            self.skip_conditioning.get(),
            self.other.get()
        )
    }
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256)
}

/// Run a property over `strategy`, print its counts, panic with the minimal counterexample.
fn run<S>(name: &str, strategy: S, test: impl Fn(S::Value, &Stats) -> TestCaseResult)
where
    S: Strategy,
    S::Value: fmt::Debug,
{
    let config = Config {
        cases: cases(),
        failure_persistence: None,
        // Random trees shrink slowly; allow enough steps to reach a readable counterexample,
        // but bound the time a failing property spends shrinking.
        max_shrink_iters: 20_000,
        max_shrink_time: 4_000,
        // Non-finite samples are rejected (about a third of them); allow that at any count.
        max_global_rejects: cases(),
        ..Config::default()
    };
    // A fixed seed: CI runs are reproducible (set PROPTEST_CASES to explore more cases).
    let mut runner = TestRunner::new_with_rng(
        config,
        proptest::test_runner::TestRng::deterministic_rng(
            proptest::test_runner::RngAlgorithm::ChaCha,
        ),
    );
    let stats = Stats::default();
    let start = Instant::now();
    let result = runner.run(&strategy, |v| {
        bump(&stats.cases);
        test(v, &stats)
    });
    eprintln!("{name}: {stats}; {:.2?}", start.elapsed());
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

/// The tolerance of properties a, b and e'.
fn value_tolerance(reference: f64) -> f64 {
    1e-9 * (1.0 + reference.abs())
}

/// Compare one CAS form against the reference at `p` (properties a, b and e'), unless the
/// point is ill-conditioned (counted as skipped).
#[allow(clippy::too_many_arguments)]
fn check_value(
    cas: &Cas,
    what: &str,
    e: ExprId,
    ast: &Ast,
    syms: &[Symbol; 3],
    p: [f64; 3],
    reference: Val,
    stats: &Stats,
) -> TestCaseResult {
    let tol = value_tolerance(reference.v);
    let got = cas_eval(cas, e, syms, p);
    let bound = eval_error_bound(cas, e, syms, p);
    // NaN `got`/`bound` compare false here, so a NaN from the CAS is always checked.
    if reference.err + bound > 1e-2 * tol {
        bump(&stats.skip_conditioning);
        return Ok(());
    }
    bump(&stats.checked);
    prop_assert!(
        (got - reference.v).abs() <= tol,
        "{what} changed the value at {p:?}: CAS {got:e}, reference {:e} (|diff| {:e} > tol \
         {tol:e})\n  ast: {ast:?}\n  CAS: {}",
        reference.v,
        (got - reference.v).abs(),
        cas.print(e)
    );
    Ok(())
}

/// The reference at `p`, or `None` (counted) if the point is skipped: non-finite or
/// `|value| > limit`.
fn reference_at(ast: &Ast, p: [f64; 3], limit: f64, stats: &Stats) -> Option<Val> {
    let r = ast.eval(p);
    if !r.v.is_finite() || !r.err.is_finite() {
        bump(&stats.skip_nonfinite);
        return None;
    }
    if r.v.abs() > limit {
        bump(&stats.skip_large);
        return None;
    }
    Some(r)
}

// ---- a. construction -----------------------------------------------------------------------

#[test]
fn canonical_form_preserves_value() {
    run(
        "a. canonical form",
        (ast(), points()),
        |(ast, pts), stats| {
            let (mut cas, syms, vars) = arena();
            let e = ast.build(&mut cas, &vars);
            let mut compared = false;
            for p in pts {
                let Some(r) = reference_at(&ast, p, 1e6, stats) else {
                    continue;
                };
                check_value(&cas, "construction", e, &ast, &syms, p, r, stats)?;
                compared = true;
            }
            prop_assume!(compared, "no usable point");
            Ok(())
        },
    );
}

// ---- b. simplify and expand ----------------------------------------------------------------

/// The term limit for `expand` in property b: the default (200 000) is reachable by nested
/// powers of sums in the generated trees and takes seconds in a debug build; with a smaller
/// limit `expand_limited` returns `Err(ExpressionSwell)` sooner, and such cases only check
/// `simplify`.
const EXPAND_LIMIT: usize = 2_000;

#[test]
fn simplify_and_expand_preserve_value() {
    run(
        "b. simplify/expand",
        (ast(), points()),
        |(ast, pts), stats| {
            let (mut cas, syms, vars) = arena();
            let e = ast.build(&mut cas, &vars);
            let s = cas.simplify(e);
            let mut forms = vec![("simplify", s)];
            match cas.expand_limited(e, EXPAND_LIMIT) {
                Ok(x) => {
                    let sx = cas.simplify(x);
                    forms.push(("expand", x));
                    forms.push(("simplify(expand)", sx));
                }
                Err(CasError::ExpressionSwell { .. }) => bump(&stats.other),
                Err(err) => {
                    return Err(TestCaseError::fail(format!("expand failed: {err}")));
                }
            }
            let mut compared = false;
            for p in pts {
                let Some(r) = reference_at(&ast, p, 1e6, stats) else {
                    continue;
                };
                for (what, f) in &forms {
                    check_value(&cas, what, *f, &ast, &syms, p, r, stats)?;
                }
                compared = true;
            }
            prop_assume!(compared, "no usable point");
            Ok(())
        },
    );
}

// ---- c. derivative -------------------------------------------------------------------------

/// The finite-difference step.
const H: f64 = 1e-5;

/// Property c's tolerance, `|d - fd| <= FD_TOLERANCE * (1 + |d| + |f|)`. The central
/// difference has truncation error `h^2/6 * f'''(ξ) ≈ 1.7e-11 * |f'''|` and rounding error
/// `≈ eps * |f| / h ≈ 2e-11 * |f|`; `1e-5` leaves five orders of magnitude for moderate
/// `f'''`. Where `f'''` is *not* moderate (e.g. `sin(x^16)`), the truncation error is
/// estimated from the difference of the `h` and `2h` quotients (`fd(2h) - fd(h) ≈ h^2/2 *
/// f'''`, three times the truncation error of `fd(h)`), and the point is skipped when that
/// estimate, or the reference's own rounding bound divided by `h`, exceeds a tenth of the
/// tolerance.
const FD_TOLERANCE: f64 = 1e-5;

#[test]
fn derivative_matches_finite_difference() {
    run(
        "c. d/dx vs finite difference",
        (ast(), points()),
        |(ast, pts), stats| {
            let (mut cas, syms, vars) = arena();
            let e = ast.build(&mut cas, &vars);
            let de = cas.diff(e, syms[0]);
            let mut compared = false;
            'points: for p in pts {
                let at = |dx: f64| ast.eval([p[0] + dx, p[1], p[2]]);
                let samples = [at(-2.0 * H), at(-H), at(0.0), at(H), at(2.0 * H)];
                for s in &samples {
                    if !s.v.is_finite() || !s.err.is_finite() {
                        bump(&stats.skip_nonfinite);
                        continue 'points;
                    }
                    if s.v.abs() > 1e4 {
                        bump(&stats.skip_large);
                        continue 'points;
                    }
                }
                let f = samples[2].v;
                let fd = (samples[3].v - samples[1].v) / (2.0 * H);
                let fd2 = (samples[4].v - samples[0].v) / (4.0 * H);
                let d = cas_eval(&cas, de, &syms, p);
                let tol = FD_TOLERANCE * (1.0 + d.abs() + f.abs());
                let truncation = (fd2 - fd).abs() / 3.0;
                let rounding = samples.iter().map(|s| s.err).fold(0.0, f64::max) / H;
                let d_rounding = eval_error_bound(&cas, de, &syms, p);
                // The truncation estimate aliases where the function oscillates on a scale
                // below H (e.g. cos(1/x^3) near 0): there the derivative itself changes by a
                // large fraction across the stencil, and no difference quotient resolves it.
                let unresolved = [-2.0 * H, 2.0 * H].iter().any(|dx| {
                    let q = cas_eval(&cas, de, &syms, [p[0] + dx, p[1], p[2]]);
                    (q - d).abs() > 1e-2 * (1.0 + d.abs())
                });
                // NaN `d` makes `tol` NaN and these comparisons false: never skipped.
                if truncation + rounding > 0.1 * tol || d_rounding > 0.1 * tol || unresolved {
                    bump(&stats.skip_conditioning);
                    continue;
                }
                bump(&stats.checked);
                compared = true;
                prop_assert!(
                    (d - fd).abs() <= tol,
                    "d/dx at {p:?}: CAS {d:e}, central difference {fd:e} (|diff| {:e} > tol \
                     {tol:e}; f = {f:e})\n  ast: {ast:?}\n  e: {}\n  de/dx: {}",
                    (d - fd).abs(),
                    cas.print(e),
                    cas.print(de)
                );
            }
            prop_assume!(compared, "no usable point");
            Ok(())
        },
    );
}

// ---- d. CSE program ------------------------------------------------------------------------

#[test]
fn program_matches_eval() {
    run(
        "d. program vs eval",
        (ast(), points()),
        |(ast, pts), stats| {
            let (mut cas, syms, vars) = arena();
            let e = ast.build(&mut cas, &vars);
            let de = cas.diff(e, syms[0]);
            let program = match Program::compile(&mut cas, &syms, &[e, de]) {
                Ok(p) => p,
                Err(CasError::Undefined) => {
                    // Only an undefined node (e.g. `1/(x - x)`) may refuse to compile.
                    prop_assert!(
                        cas.is_undefined(e) || cas.is_undefined(de),
                        "compile refused a defined expression: {}",
                        cas.print(e)
                    );
                    bump(&stats.other);
                    return Ok(());
                }
                Err(err) => {
                    return Err(TestCaseError::fail(format!(
                        "compile failed: {err}\n  e: {}",
                        cas.print(e)
                    )));
                }
            };
            for p in pts {
                let got = program.eval(&p);
                prop_assert_eq!(got.len(), 2);
                for (k, root) in [e, de].into_iter().enumerate() {
                    let want = cas_eval(&cas, root, &syms, p);
                    let (g, w) = (got[k], want);
                    if g.is_nan() && w.is_nan() || g == w {
                        bump(&stats.checked);
                        continue;
                    }
                    let tol = 1e-12 * (1.0 + w.abs());
                    // Two evaluation orders of one sum differ by up to eps * sum|terms|;
                    // skip points where that alone could exceed the tolerance.
                    let bound = eval_error_bound(&cas, root, &syms, p);
                    if bound > 1e-1 * tol {
                        bump(&stats.skip_conditioning);
                        continue;
                    }
                    bump(&stats.checked);
                    prop_assert!(
                        (g - w).abs() <= tol,
                        "output {k} at {p:?}: program {g:e}, eval {w:e}\n  ast: {ast:?}\n  \
                         expr: {}",
                        cas.print(root)
                    );
                }
            }
            Ok(())
        },
    );
}

// ---- e. printing and parsing ---------------------------------------------------------------

#[test]
fn print_parse_round_trip() {
    run("e. print/parse", ast(), |ast, stats| {
        let (mut cas, syms, vars) = arena();
        let e = ast.build(&mut cas, &vars);
        let mut forms = vec![("e", e), ("simplify", cas.simplify(e))];
        if let Ok(x) = cas.expand_limited(e, EXPAND_LIMIT) {
            forms.push(("expand", x));
        }
        forms.push(("d/dx", cas.diff(e, syms[0])));
        for (what, f) in forms {
            let text = cas.print(f);
            prop_assert_eq!(&text, &cas.print(f), "printing twice differs");
            let back = cas.parse(&text);
            prop_assert!(
                back == Ok(f),
                "{what}: parse(print(e)) != e\n  ast: {ast:?}\n  printed: {text}\n  parsed: {}",
                match &back {
                    Ok(b) => cas.print(*b),
                    Err(err) => format!("error {err}"),
                }
            );
            // A fresh arena (different creation history) prints the same text.
            let mut fresh = Cas::new();
            let g = fresh.parse(&text);
            prop_assert!(g.is_ok(), "fresh parse failed: {text}");
            let again = fresh.print(g.unwrap_or_else(|_| fresh.zero()));
            prop_assert_eq!(&again, &text, "a fresh arena prints differently");
            bump(&stats.checked);
        }
        Ok(())
    });
}

#[test]
fn print_parse_preserves_value() {
    run(
        "e'. print/parse value",
        (ast(), points()),
        |(ast, pts), stats| {
            let (mut cas, syms, vars) = arena();
            let e = ast.build(&mut cas, &vars);
            let text = cas.print(e);
            let back = match cas.parse(&text) {
                Ok(b) => b,
                Err(err) => {
                    return Err(TestCaseError::fail(format!("cannot parse {text:?}: {err}")));
                }
            };
            let mut fresh = Cas::new();
            let g = fresh
                .parse(&text)
                .map_err(|err| TestCaseError::fail(err.to_string()))?;
            prop_assert_eq!(
                fresh.print(g),
                cas.print(back),
                "the same text parses differently in a fresh arena"
            );
            let mut compared = false;
            for p in pts {
                let Some(r) = reference_at(&ast, p, 1e6, stats) else {
                    continue;
                };
                check_value(&cas, "print/parse", back, &ast, &syms, p, r, stats)?;
                compared = true;
            }
            prop_assume!(compared, "no usable point");
            Ok(())
        },
    );
}

// ---- regressions: minimal counterexamples, expected values by hand --------------------------

/// Found by property e. A product of a rational coefficient, a sum and another factor,
/// `2 * ((z + 1)/x)`, was interned as `Mul[2, x^-1, z + 1]` and printed `2*(z + 1)/x`; the
/// parser read that left to right, `2*(z + 1)` first, which the canonical form distributes to
/// `2*z + 2`, so it returned the different node `Mul[x^-1, 2*z + 2]`, printed `(2*z + 2)/x`.
/// The same happened with a negative sign (`-(x + 1)/y`) and with a coefficient's denominator
/// joined to a sum in the printed denominator (`1/(2*(z - 1))`, parsed as `1/(2*z - 2)`).
/// The module docs of the printer promise `parse(print(e)) == e`. Fixed by distributing every coefficient into a sum factor.
#[test]
fn regression_print_parse_coefficient_times_sum() {
    let (mut cas, _, [x, y, z]) = arena();
    let one = cas.one();
    let two = cas.int(2);
    let half = cas.rational(1, 2);
    let z1 = cas.add2(z, one);
    let x1 = cas.add2(x, one);
    let zm1 = cas.sub(z, one);
    let q = cas.div(z1, x);
    let a = cas.mul2(two, q); // 2*(z + 1)/x
    let q = cas.div(x1, y);
    let b = cas.neg(q); // -(x + 1)/y
    let c = cas.div(half, zm1); // 1/(2*(z - 1))
    let mut failures = Vec::new();
    for e in [a, b, c] {
        let text = cas.print(e);
        let back = cas.parse(&text).expect("printed text parses");
        if back != e {
            failures.push(format!("{text}  parses as  {}", cas.print(back)));
        }
    }
    assert!(
        failures.is_empty(),
        "parse(print(e)) != e:\n  {}",
        failures.join("\n  ")
    );
}

/// The root cause of the failure above: a coefficient was distributed over a sum only when
/// the sum was the product's single other factor, so the canonical form of a product depended on
/// how it was associated. By hand, `2*((z + 1)/x) = (2*(z + 1))/x`, so the ids should be
/// equal and their difference should fold to 0 like `a - (a + b) = -b` does. Fixed: every
/// coefficient is distributed into a sum factor, and like-term collection takes the sum's
/// content back out.
#[test]
fn regression_product_canonical_form_is_associative() {
    let (mut cas, _, [x, _, z]) = arena();
    let one = cas.one();
    let two = cas.int(2);
    let z1 = cas.add2(z, one);
    let q = cas.div(z1, x);
    let left = cas.mul2(two, q); // 2 * ((z + 1) / x)
    let t = cas.mul2(two, z1);
    let right = cas.div(t, x); // (2 * (z + 1)) / x
    let diff = cas.sub(left, right);
    assert!(
        left == right && diff == cas.zero(),
        "2*((z + 1)/x) = {} but (2*(z + 1))/x = {}; their difference is {}",
        cas.print(left),
        cas.print(right),
        cas.print(diff)
    );
}
