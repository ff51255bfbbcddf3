//! The analysis against the seed paper (`/work/shared/seed/000_a3fd831fc56dadee.txt`,
//! Sects. 3–4): Tables 1 and 4, Eq. 4.6, the transfer functions Eqs. 4.34, 4.49, 4.68, 4.69,
//! the zero-dynamics eigenvalues Eqs. 4.33, 4.38, 4.48, the chain rule r = 2f − n_d
//! (Sect. 4.3), the actuator models (Sect. 4.4) and the collocated chain.
//!
//! Every expected value is taken from the seed's equations or derived by hand (the
//! derivations are in the comments next to the tables, and for Tables 1 and 4, which
//! servo-seed records as data for `servo paper` and these tests alike, next to
//! `servo_seed::experiments::{TABLE_1, TABLE_4}`); none was read off the code.
//! Table-driven checks collect every mismatch before failing, so one run shows them all.

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use servo_model::analysis::{coupling_matrix, transfer_function};
use servo_model::{Analysis, Model, Realization, analyze, compile_source};
use servo_seed::experiments::{StructureCase, TABLE_1, TABLE_4};
use servo_seed::rational::Q;

// ---- helpers ------------------------------------------------------------------------------

/// Compile `src` (one model) with `consts` overriding `const` sizes.
fn compile(src: &str, file: &str, consts: &[(&str, i64)]) -> Model {
    let consts: HashMap<String, i64> = consts.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let mut models =
        compile_source(src, &consts).unwrap_or_else(|d| panic!("{}", d.render(file, src)));
    assert_eq!(models.len(), 1, "{file}: expected one model");
    models.remove(0)
}

/// `models/NAME.servo`, compiled with `consts`.
fn model_file(name: &str, consts: &[(&str, i64)]) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(format!("{name}.servo"));
    let src = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    compile(&src, &format!("models/{name}.servo"), consts)
}

/// The model at the parameter values `pairs` (`name = exact constant`, e.g.
/// `("alpha", "pi/4")`), the others at their defaults.
fn at(model: &Model, pairs: &[(&str, &str)]) -> Model {
    model
        .with_parameters(pairs)
        .unwrap_or_else(|e| panic!("{} at {pairs:?}: {e}", model.name()))
}

/// The analysis at the defaults with `pairs` overriding some parameters.
fn analysis(model: &Model, pairs: &[(&str, &str)]) -> Analysis {
    analyze(&at(model, pairs))
        .unwrap_or_else(|e| panic!("{} at {pairs:?}: analysis failed: {e}", model.name()))
}

/// Collects mismatches of a table so that one run reports all of them.
#[derive(Default)]
struct Checks(Vec<String>);

impl Checks {
    fn eq<T: PartialEq + std::fmt::Debug>(&mut self, what: &str, got: T, expected: T) {
        if got != expected {
            self.0
                .push(format!("{what}: got {got:?}, expected {expected:?}"));
        }
    }
    fn check(&mut self, what: &str, ok: bool, detail: String) {
        if !ok {
            self.0.push(format!("{what}: {detail}"));
        }
    }
    fn finish(self, table: &str) {
        assert!(
            self.0.is_empty(),
            "{table}: {} mismatch(es):\n  {}",
            self.0.len(),
            self.0.join("\n  ")
        );
    }
}

/// One row of a structural table (Tables 1 and 4, the chain, the actuators).
#[derive(Debug, Clone, Copy)]
struct Row {
    p_rank: usize,
    realization: Realization,
    r: usize,
    index: usize,
    internal: usize,
}

impl Row {
    /// A row of the seed's Table 1 or 4: P has rank 1 unless it is 0.
    fn seed(c: &StructureCase) -> Row {
        Row {
            p_rank: usize::from(c.p != "0"),
            realization: c.realization,
            r: c.relative_degree,
            index: c.index,
            internal: c.internal.unwrap_or(0),
        }
    }
    fn check(&self, c: &mut Checks, what: &str, a: &Analysis) {
        c.eq(&format!("{what}: P rank"), a.p_rank, self.p_rank);
        c.eq(
            &format!("{what}: realization"),
            a.realization,
            self.realization,
        );
        self.check_degrees(c, what, a);
    }
    /// Everything but P (first-order models have no meaningful mechanical P).
    fn check_degrees(&self, c: &mut Checks, what: &str, a: &Analysis) {
        c.eq(
            &format!("{what}: relative degree"),
            a.relative_degree.clone(),
            Some(vec![self.r]),
        );
        c.eq(&format!("{what}: DAE index"), a.dae_index, self.index);
        c.eq(
            &format!("{what}: internal dynamics dimension"),
            a.internal_dynamics_dim,
            self.internal,
        );
        c.eq(&format!("{what}: flat"), a.flat, self.internal == 0);
        // None of the seed's cases has a rank loss at the equilibrium or a disagreement
        // between the index and the relative degree, or between the zeros and the internal
        // dimension: the analysis must not warn.
        c.eq(&format!("{what}: warnings"), a.warnings.clone(), Vec::new());
        if self.internal == 0 {
            c.eq(&format!("{what}: minimum_phase"), a.minimum_phase, None);
        }
    }
}

/// Compare eigenvalue lists as multisets: every expected `[re, im]` is matched to the
/// nearest unused computed one, within `tol · max(1, |λ|)`.
fn check_eigenvalues(
    c: &mut Checks,
    what: &str,
    got: &[[f64; 2]],
    expected: &[[f64; 2]],
    tol: f64,
) {
    if got.len() != expected.len() {
        c.0.push(format!(
            "{what}: {} eigenvalues {got:?}, expected {} {expected:?}",
            got.len(),
            expected.len()
        ));
        return;
    }
    let mut used = vec![false; got.len()];
    for e in expected {
        let best = got
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .map(|(i, g)| (i, (g[0] - e[0]).hypot(g[1] - e[1])))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match best {
            Some((i, dist)) if dist <= tol * 1f64.max(e[0].hypot(e[1])) => used[i] = true,
            _ => {
                c.0.push(format!(
                    "{what}: expected eigenvalue {e:?} not found within {tol:e} (relative) in {got:?}; all expected {expected:?}"
                ));
                return;
            }
        }
    }
    // The documented order: by real part, then imaginary part.
    let sorted = got
        .windows(2)
        .all(|w| w[0][0] < w[1][0] || (w[0][0] == w[1][0] && w[0][1] <= w[1][1]));
    c.check(
        &format!("{what}: eigenvalue order"),
        sorted,
        format!("{got:?} not sorted by (re, im)"),
    );
}

/// Roots of m s² + d s + k as [re, im] (the closed forms Eqs. 4.33, 4.38).
fn quadratic_roots(m: f64, d: f64, k: f64) -> [[f64; 2]; 2] {
    let disc = d * d - 4.0 * k * m;
    if disc >= 0.0 {
        let r = disc.sqrt();
        [[-(d + r) / (2.0 * m), 0.0], [-(d - r) / (2.0 * m), 0.0]]
    } else {
        let r = (-disc).sqrt() / (2.0 * m);
        [[-d / (2.0 * m), -r], [-d / (2.0 * m), r]]
    }
}

/// G(s) of a transfer function against a reference `num_ref / den_ref` (text in the model's
/// symbols and `s`), by cross-multiplication, since G is only defined up to a common factor.
/// Also checks the pole excess deg(den) − deg(num), which a common factor does not change.
fn check_transfer_function(
    model: &Model,
    subst: &[(&str, &str)],
    num_ref: &str,
    den_ref: &str,
    pole_excess: usize,
    what: &str,
) {
    let fixed: Vec<&str> = subst.iter().map(|(n, _)| *n).collect();
    let mut tf = transfer_function(&at(model, subst), &fixed)
        .unwrap_or_else(|e| panic!("{what}: transfer function: {e}"));
    let shown = servo_model::report::transfer_function(&tf);
    let (num, den) = tf.polynomials();
    // A vanishing numerator and denominator would pass the cross-multiplication trivially.
    assert!(
        !tf.cas.is_zero(num) && !tf.cas.is_zero(den),
        "{what}: degenerate G(s) = {shown}"
    );
    let nr = tf.parse(num_ref).expect("reference numerator parses");
    let dr = tf.parse(den_ref).expect("reference denominator parses");
    let cas = &mut tf.cas;
    let lhs = cas.mul2(num, dr);
    let rhs = cas.mul2(nr, den);
    let diff = cas.sub(lhs, rhs);
    let diff = cas.expand(diff).expect("expand the cross-multiplication");
    assert!(
        cas.is_zero(diff),
        "{what}: G(s) = {shown} is not ({num_ref}) / ({den_ref}); num·den_ref − num_ref·den = {}",
        cas.print(diff)
    );
    let excess = tf.denominator.len() as i64 - tf.numerator.len() as i64;
    assert_eq!(
        excess, pole_excess as i64,
        "{what}: pole excess of G(s) = {shown} (Eq. 3.12: r = n_p − n_z)"
    );
}

// ---- 1. Table 1: mass-on-car ---------------------------------------------------------------

/// Table 1 (seed Sect. 4.1, `servo_seed::experiments::TABLE_1`, with its derivation by
/// hand) in minimal coordinates (Eqs. 4.2–4.5) and in redundant coordinates (Eqs. 4.8–4.17,
/// one geometric constraint).
///
/// P at the equilibrium is Eq. 4.6 with Table 2 (m1 = m2 = 1). The redundant model's
/// constrained P is the same (the multiplier eliminated from C_g ẍ = 0 gives
/// λ = sinα m2 F/(m1 + m2 sin²α) and ẍ2 = sin²α F/(m1 + m2 sin²α)); its constraint is
/// written to hold at 90° too.
#[test]
fn table_1_mass_on_car() {
    let mut c = Checks::default();
    for file in ["mass_on_car", "mass_on_car_redundant"] {
        let model = model_file(file, &[]);
        for case in TABLE_1 {
            let (alpha, d) = (case.alpha, case.d);
            let p = Q::parse(case.p).expect("an exact P").to_f64();
            let what = format!(
                "Table 1 case {}, {} (alpha = {alpha}, d = {d}), {file}",
                case.case, case.damping
            );
            let a = analysis(&model, &[("alpha", alpha), ("d", d)]);
            Row::seed(&case).check(&mut c, &what, &a);
            let got_p = a.p_numeric.first().and_then(|r| r.first()).copied();
            c.check(
                &format!("{what}: P at the equilibrium (Eq. 4.6)"),
                got_p.is_some_and(|g| (g - p).abs() < 1e-12),
                format!("got {:?}, expected [[{p}]]", a.p_numeric),
            );
            let multipliers = if file == "mass_on_car" { 0 } else { 1 };
            c.eq(
                &format!("{what}: multipliers"),
                a.model.multipliers().len(),
                multipliers,
            );
        }
    }
    c.finish("Table 1");
}

// ---- 2. Eq. 4.6 symbolically ---------------------------------------------------------------

/// Eq. 4.6: P = sin²α/(m1 + m2 sin²α) with every parameter symbolic, for the minimal model
/// and (hand derivation in `table_1_mass_on_car`) the constrained P of the redundant one.
/// Sect. 4.2: P = 0 for every α in the extended mass-on-car (by hand: rows 2 and 3 of
/// M x = e1 give (m2 + m3 sin²α)(x1 + x2) = 0 and x3 = −cosα (x1 + x2), so H x = 0).
#[test]
fn eq_4_6_coupling_matrix_symbolic() {
    for file in ["mass_on_car", "mass_on_car_redundant"] {
        let model = model_file(file, &[]);
        let mut cas = model.cas().clone();
        let p = coupling_matrix(&model, &mut cas).expect("P");
        assert_eq!((p.rows(), p.cols()), (1, 1), "{file}: P is 1×1");
        let expected = cas.parse("sin(alpha)^2/(m1 + m2*sin(alpha)^2)").unwrap();
        let got = p.get(0, 0);
        assert!(
            cas.equivalent(got, expected),
            "Eq. 4.6, {file}: P = {} is not sin(alpha)^2/(m1 + m2*sin(alpha)^2)",
            cas.print(got)
        );
    }

    let model = model_file("mass_on_car_extended", &[]);
    let mut cas = model.cas().clone();
    let p = coupling_matrix(&model, &mut cas).expect("P");
    let e = p.get(0, 0);
    assert!(
        cas.is_zero(e),
        "Sect. 4.2: P of the extended mass-on-car with symbolic alpha is {}, expected 0",
        cas.print(e)
    );
    for alpha in ["pi/2", "pi/4", "0"] {
        let at = at(&model, &[("alpha", alpha)]).at_parameter_values();
        let mut cas = at.cas().clone();
        let p = coupling_matrix(&at, &mut cas).expect("P");
        let e = p.get(0, 0);
        assert!(
            cas.is_zero(e),
            "Sect. 4.2: P of the extended mass-on-car at alpha = {alpha} is {}, expected 0",
            cas.print(e)
        );
    }
}

// ---- 3. Table 4: extended mass-on-car ------------------------------------------------------

/// Table 4 (seed Sect. 4.2, `servo_seed::experiments::TABLE_4`, with its derivation by
/// hand), P = 0 throughout (tangential), internal dimension 2n − r = 6 − r, index r + 1.
/// The seed's rows give the internal dimension 3, 2, 3, 2, 2, "flat": the table itself is
/// checked against them and against 2n − r, so that a typo in it cannot hide.
#[test]
fn table_4_extended_mass_on_car() {
    let seed_internal = [3, 2, 3, 2, 2, 0];
    let model = model_file("mass_on_car_extended", &[]);
    let mut c = Checks::default();
    for (case, internal) in TABLE_4.into_iter().zip(seed_internal) {
        let row = Row::seed(&case);
        let (alpha, d) = (case.alpha, case.d);
        let what = format!(
            "Table 4 case {}, {} (alpha = {alpha}, d1 = d2 = {d})",
            case.case, case.damping
        );
        assert_eq!(row.internal, internal, "{what}: the table itself");
        assert_eq!(row.internal, 6 - row.r, "{what}: the table itself, 2n − r");
        let a = analysis(&model, &[("alpha", alpha), ("d1", d), ("d2", d)]);
        row.check(&mut c, &what, &a);
    }
    c.finish("Table 4");
}

// ---- 4. transfer functions -----------------------------------------------------------------

/// The 2-mass chain of Eq. 4.66 (wall spring/damper k1, d1; k2, d2 between the masses; F on
/// mass 2; z = x1) in energy form, with distinct defaults.
const TWO_MASS_CHAIN: &str = r#"
/// Eq. 4.66: two masses, wall link (k1, d1), link (k2, d2), F on mass 2, z = x1.
model TwoMassChain {
    parameters { m1 = 1.0, m2 = 2.0, k1 = 3.0, k2 = 5.0, d1 = 0.5, d2 = 0.7 }
    coordinates { x1, x2 }
    inputs { F }
    kinetic_energy   = m1 / 2 * der(x1)^2 + m2 / 2 * der(x2)^2;
    potential_energy = k1 / 2 * x1^2 + k2 / 2 * (x2 - x1)^2;
    dissipation      = d1 / 2 * der(x1)^2 + d2 / 2 * (der(x2) - der(x1))^2;
    generalized_forces { x2 = F }
    outputs { z = x1 }
}
"#;

/// Eqs. 4.34, 4.49, 4.68, 4.69 with the parameters symbolic.
///
/// Hand derivations (absolute positions X, K_i = k_i + d_i s):
/// - 90° (Eq. 4.34): body 3 moves horizontally with body 2, so bodies 1, 2 are masses m1 and
///   m2 + m3 joined by K1: G = K1/(m1(m2+m3) s⁴ + (m1+m2+m3) K1 s²), which is the seed's
///   a4 = m1m2 + m1m3, a3 = d1(m1+m2+m3), a2 = k1(m1+m2+m3). The code's G keeps the decoupled
///   factor m3 s² + d2 s + k2 of body 3 in numerator and denominator (pole excess 6 − 3 = 3).
/// - 0° (Eq. 4.49): with X3 = 1, X2 = (m3 s² + K2)/K2, F = s²(m1X1 + m2X2 + m3X3) gives
///   den = m1m2m3 s⁶ + ((m1+m2)m3 K1 + m1(m2+m3) K2) s⁴ + (m1+m2+m3) K1K2 s², whose
///   expansion is the seed's a6 … a2 term by term.
/// - Eq. 4.68: with X1 = 1, X2 = (m1 s² + K1 + K2)/K2 and K2 F = (m2 s² + K2)(m1 s² + K1 + K2)
///   − K2², so den = m1m2 s⁴ + (m2K1 + m2K2 + m1K2) s² + K1K2: the s³ coefficient is the
///   seed's a3 (Eq. 4.68 prints `a_2 s^3`, a typo); Eq. 4.69 is d1 = d2 = 0.
#[test]
fn transfer_functions_symbolic() {
    let extended = model_file("mass_on_car_extended", &[]);
    check_transfer_function(
        &extended,
        &[("alpha", "pi/2")],
        "k1 + d1*s",
        "(m1*m2 + m1*m3)*s^4 + (d1*m1 + d1*m2 + d1*m3)*s^3 + (k1*m1 + k1*m2 + k1*m3)*s^2",
        3,
        "Eq. 4.34 (extended mass-on-car, alpha = 90°)",
    );
    check_transfer_function(
        &extended,
        &[("alpha", "0")],
        "(k1 + d1*s)*(k2 + d2*s)",
        "m1*m2*m3*s^6 \
         + (d1*m1*m3 + d2*m1*m2 + d1*m2*m3 + d2*m1*m3)*s^5 \
         + (d1*d2*m1 + d1*d2*m2 + d1*d2*m3 + k1*m1*m3 + k2*m1*m2 + k1*m2*m3 + k2*m1*m3)*s^4 \
         + (d1*k2*m1 + d2*k1*m1 + d1*k2*m2 + d2*k1*m2 + d1*k2*m3 + d2*k1*m3)*s^3 \
         + (k1*k2*m1 + k1*k2*m2 + k1*k2*m3)*s^2",
        4,
        "Eq. 4.49 (extended mass-on-car, alpha = 0°)",
    );

    let chain = compile(TWO_MASS_CHAIN, "TwoMassChain", &[]);
    let a4 = "m1*m2";
    let a3 = "(m1*d2 + m2*d1 + m2*d2)";
    let a2 = "(m1*k2 + m2*k1 + m2*k2 + d1*d2)";
    let a1 = "(d1*k2 + d2*k1)";
    let a0 = "k1*k2";
    check_transfer_function(
        &chain,
        &[],
        "k2 + d2*s",
        &format!("{a4}*s^4 + {a3}*s^3 + {a2}*s^2 + {a1}*s + {a0}"),
        3,
        "Eq. 4.68 (2-mass chain, read with a_3 s^3)",
    );
    // Eq. 4.68 as printed, with a_2 in front of s^3, is not the transfer function.
    {
        let mut tf = transfer_function(&chain, &[]).expect("G(s)");
        let (num, den) = tf.polynomials();
        let nr = tf.parse("k2 + d2*s").unwrap();
        let printed = format!("{a4}*s^4 + {a2}*s^3 + {a2}*s^2 + {a1}*s + {a0}");
        let dr = tf.parse(&printed).unwrap();
        let cas = &mut tf.cas;
        let lhs = cas.mul2(num, dr);
        let rhs = cas.mul2(nr, den);
        let diff = cas.sub(lhs, rhs);
        let diff = cas.expand(diff).unwrap();
        assert!(
            !cas.is_zero(diff),
            "Eq. 4.68 as printed (a_2 s^3) unexpectedly matches G(s)"
        );
    }
    check_transfer_function(
        &chain,
        &[("d1", "0"), ("d2", "0")],
        "k2",
        "m1*m2*s^4 + (m1*k2 + m2*k1 + m2*k2)*s^2 + k1*k2",
        4,
        "Eq. 4.69 (2-mass chain, d1 = d2 = 0)",
    );
}

// ---- 5. zero-dynamics eigenvalues ----------------------------------------------------------

/// Eq. 4.33 (A_1, 90°), Eq. 4.38 (A_2, 45°, a sweep of d2 through d̂2 = 2√(k2 m3) sin α)
/// and Eq. 4.48 (A_3, 0°), with Table 3 (m1 = m2 = 1, m3 = 2, k1 = k2 = 5) and d1 = 1.
///
/// Check of A_2 by hand from Eq. 4.23 (re-derived, agrees with Eq. 4.28): z'' = −(m3 sin²α
/// F1 + m2 cosα F2)/(m3(m2 + m3 sin²α)), so z ≡ 0 gives F1 = −m2 cosα F2/(m3 sin²α), and
/// then s2'' = −F2/(m3 sin²α): m3 sin²α s2'' + d2 s2' + k2 s2 = 0, with d1 s1' + k1 s1 = F1
/// adding −k1/d1. At 45°, m3 sin²α = 1 and d̂2 = 2√5.
///
/// A double root (d2 = d̂2; and −k1/d1 = −k2/d2 = −5 in A_3 with d1 = d2 = 1) is
/// ill-conditioned: a rounding-size change of the coefficients moves it by about √ε, so
/// those cases get 1e-6 instead of 1e-8.
#[test]
fn zero_dynamics_eigenvalues() {
    let (m3, k1, k2, d1) = (2.0, 5.0, 5.0, 1.0);
    let model = model_file("mass_on_car_extended", &[]);
    let mut c = Checks::default();

    // Eq. 4.33: alpha = 90°, d1 = d2 = 1.
    let a = analysis(&model, &[("alpha", "pi/2"), ("d1", "1"), ("d2", "1")]);
    let [p, q] = quadratic_roots(m3, 1.0, k2);
    let expected = [[-k1 / d1, 0.0], p, q];
    check_eigenvalues(
        &mut c,
        "Eq. 4.33 (alpha = 90°, d1 = d2 = 1)",
        &a.zero_dynamics_eigenvalues,
        &expected,
        1e-8,
    );
    c.eq("Eq. 4.33: minimum phase", a.minimum_phase, Some(true));

    // Eq. 4.38: alpha = 45°, d1 = 1, d2 swept.
    let sin2 = 0.5;
    let d_hat = 2.0 * (k2 * m3).sqrt() * std::f64::consts::FRAC_1_SQRT_2;
    let sweep: [(&str, f64, f64); 5] = [
        ("0.2", 0.2, 1e-8),
        ("1", 1.0, 1e-8),
        ("2*sqrt(5*2)*sin(pi/4)", d_hat, 1e-6),
        ("5", 5.0, 1e-8),
        ("10", 10.0, 1e-8),
    ];
    for (text, d2, tol) in sweep {
        let a = analysis(&model, &[("alpha", "pi/4"), ("d1", "1"), ("d2", text)]);
        let [p, q] = quadratic_roots(m3 * sin2, d2, k2);
        let expected = [[-k1 / d1, 0.0], p, q];
        let what = format!("Eq. 4.38 (alpha = 45°, d1 = 1, d2 = {text})");
        check_eigenvalues(&mut c, &what, &a.zero_dynamics_eigenvalues, &expected, tol);
        c.eq(
            &format!("{what}: minimum phase"),
            a.minimum_phase,
            Some(true),
        );
        c.eq(
            &format!("{what}: internal dimension"),
            a.internal_dynamics_dim,
            3,
        );
    }

    // Eq. 4.48: alpha = 0°, eigenvalues −k1/d1 and −k2/d2 (the diagonal of A_3).
    for (d2_text, d2, tol) in [("1", 1.0, 1e-6), ("2", 2.0, 1e-8)] {
        let a = analysis(&model, &[("alpha", "0"), ("d1", "1"), ("d2", d2_text)]);
        let expected = [[-k1 / d1, 0.0], [-k2 / d2, 0.0]];
        let what = format!("Eq. 4.48 (alpha = 0°, d1 = 1, d2 = {d2_text})");
        check_eigenvalues(&mut c, &what, &a.zero_dynamics_eigenvalues, &expected, tol);
        c.eq(
            &format!("{what}: minimum phase"),
            a.minimum_phase,
            Some(true),
        );
    }
    c.finish("zero-dynamics eigenvalues");
}

// ---- 6. the chain, r = 2f − n_d ------------------------------------------------------------

/// The chain of Sect. 4.3 (Eqs. 4.54–4.61) with one damping parameter per link: d1 (wall to
/// mass 1) and d_i between masses i−1 and i; m and k of Table 5.
fn chain_with_dampers(f: usize, damping: &[String]) -> String {
    let params: Vec<String> = damping
        .iter()
        .enumerate()
        .map(|(i, v)| format!("d{} = {v}", i + 1))
        .collect();
    let mut dissipation = vec!["d1 / 2 * der(x[1])^2".to_owned()];
    for i in 2..=f {
        dissipation.push(format!("d{i} / 2 * (der(x[{i}]) - der(x[{}]))^2", i - 1));
    }
    format!(
        "model DampedChain {{
    const f = {f};
    parameters {{ m = 1.0, k = 5.0, {} }}
    coordinates {{ x[f] }}
    inputs {{ F }}
    kinetic_energy   = sum(i in 1..=f, m / 2 * der(x[i])^2);
    potential_energy = k / 2 * x[1]^2 + sum(i in 2..=f, k / 2 * (x[i] - x[i-1])^2);
    dissipation      = {};
    generalized_forces {{ x[f] = F }}
    outputs {{ z = x[1] }}
}}",
        params.join(", "),
        dissipation.join(" + ")
    )
}

/// Sect. 4.3: r = 2f − n_d, n_d the number of dampers d_i ≠ 0 for i = 2 … f (d1 does not
/// count: it is not between F and z = x1); index r + 1; each such damper adds one
/// first-order zero −k_i/d_i (the numerator is Π (k_i + d_i s)), so the internal dimension
/// is n_d (f − 1 for the fully damped chain). By hand for f = 2: x1'' = (−K1 x1 +
/// K2(x2 − x1))/m1 contains d2 x2', so with d2 ≠ 0 F appears in x1''' (r = 3), else in
/// x1⁗ (r = 4). Also models/chain.servo for f = 1 … 6 (d = 0: r = 2f; d = 1: r = f + 1).
#[test]
fn chain_relative_degree_2f_minus_nd() {
    let mut c = Checks::default();
    for f in 1..=6usize {
        let mut patterns: BTreeSet<Vec<u8>> = BTreeSet::new();
        patterns.insert(vec![0; f]); // no dampers
        patterns.insert(vec![1; f]); // all dampers
        let mut v = vec![1; f];
        v[0] = 0;
        patterns.insert(v); // all but d1
        let mut v = vec![0; f];
        v[0] = 1;
        patterns.insert(v); // only d1
        if f >= 2 {
            let mut v = vec![0; f];
            v[f - 1] = 1;
            patterns.insert(v); // only d_f
            let mut v = vec![0; f];
            v[1] = 1;
            patterns.insert(v); // only d2
            let mut v: Vec<u8> = (1..=f).map(|i| u8::from(i % 2 == 0)).collect();
            v[0] = 1;
            patterns.insert(v); // d1 and every even i
        }
        let names: Vec<String> = (1..=f).map(|i| format!("d{i}")).collect();
        let defaults: Vec<String> = vec!["0.0".to_owned(); f];
        let src = chain_with_dampers(f, &defaults);
        let model = compile(&src, &format!("DampedChain f={f}"), &[]);
        for pattern in patterns {
            let texts: Vec<String> = pattern.iter().map(|d| d.to_string()).collect();
            let pairs: Vec<(&str, &str)> = names
                .iter()
                .map(String::as_str)
                .zip(texts.iter().map(String::as_str))
                .collect();
            let n_d = pattern[1..].iter().filter(|d| **d != 0).count();
            let r = 2 * f - n_d;
            // P = H M⁻¹ B = e1ᵀ M⁻¹ e_f = 0 for f > 1 (M diagonal); 1/m for f = 1, where the
            // output is the driven mass.
            let row = Row {
                p_rank: usize::from(f == 1),
                realization: if f == 1 {
                    Realization::Orthogonal
                } else {
                    Realization::Tangential
                },
                r,
                index: r + 1,
                internal: n_d,
            };
            let a = analysis(&model, &pairs);
            row.check(
                &mut c,
                &format!("Sect. 4.3 chain f = {f}, dampers d1..d{f} = {pattern:?} (n_d = {n_d})"),
                &a,
            );
        }
    }

    // The zeros themselves: f = 4 with d_i = i, so −k/d_i = −5/2, −5/3, −5/4 are distinct.
    {
        let damping: Vec<String> = (1..=4).map(|i| format!("{i}.0")).collect();
        let src = chain_with_dampers(4, &damping);
        let model = compile(&src, "DampedChain f=4", &[]);
        let a = analysis(&model, &[]);
        let expected: Vec<[f64; 2]> = (2..=4).map(|i| [-5.0 / i as f64, 0.0]).collect();
        check_eigenvalues(
            &mut c,
            "Sect. 4.3 chain f = 4, d_i = i: zeros −k_i/d_i",
            &a.zero_dynamics_eigenvalues,
            &expected,
            1e-8,
        );
        c.eq(
            "Sect. 4.3 chain f = 4, d_i = i: minimum phase",
            a.minimum_phase,
            Some(true),
        );
    }

    // models/chain.servo through the const override.
    for f in 1..=6usize {
        let model = model_file("chain", &[("f", f as i64)]);
        let tang = |r, internal| Row {
            p_rank: usize::from(f == 1),
            realization: if f == 1 {
                Realization::Orthogonal
            } else {
                Realization::Tangential
            },
            r,
            index: r + 1,
            internal,
        };
        let a = analysis(&model, &[]);
        tang(2 * f, 0).check(
            &mut c,
            &format!("models/chain.servo f = {f}, d = 0 (r = 2f, index 2f + 1)"),
            &a,
        );
        let a = analysis(&model, &[("d", "1")]);
        tang(f + 1, f - 1).check(
            &mut c,
            &format!("models/chain.servo f = {f}, d = 1 (r = f + 1, internal f − 1)"),
            &a,
        );
    }
    c.finish("Sect. 4.3 chain");
}

// ---- 7. actuator models --------------------------------------------------------------------

/// Sect. 4.4: force input r = 2 (Eq. 4.79, index 3); velocity actuator of order 0
/// (Eq. 4.81) r = 1, order 1 (Eqs. 4.83–4.86, u_s = τ z'' + z') r = 2, order 2 r = 3; none
/// has internal dynamics (n_p = r), and for these ODE models the index is r + 1 (Sect. 3.1).
///
/// Eq. 4.87 as printed (the lag on x1 itself) has r = 2, not the r = 3 the text states: the
/// model file puts the lag on the velocity, as the text means; the literal reading is checked
/// too, to document the inconsistency.
#[test]
fn actuator_models() {
    let mut c = Checks::default();
    let row = |r| Row {
        p_rank: 1,
        realization: Realization::Orthogonal,
        r,
        index: r + 1,
        internal: 0,
    };
    let force = model_file("actuator_force", &[]);
    let a = analysis(&force, &[]);
    row(2).check(&mut c, "Eq. 4.79 force actuator", &a);
    for (file, r, eq) in [
        ("actuator_velocity0", 1, "Eq. 4.81"),
        ("actuator_velocity1", 2, "Eq. 4.83"),
        ("actuator_velocity2", 3, "Eq. 4.87 (lag on the velocity)"),
    ] {
        let model = model_file(file, &[]);
        let a = analysis(&model, &[]);
        row(r).check_degrees(&mut c, &format!("{eq}, models/{file}.servo"), &a);
    }
    let literal = r#"
model Eq487Literal {
    parameters { K = 1.0, omega_n = 10.0, zeta = 0.7 }
    states { x1, w }
    inputs { u_s }
    dynamics {
        der(x1) = w,
        der(w)  = K * omega_n^2 * u_s - 2 * zeta * omega_n * w - omega_n^2 * x1,
    }
    outputs { z = x1 }
}
"#;
    let model = compile(literal, "Eq487Literal", &[]);
    let a = analysis(&model, &[]);
    row(2).check_degrees(&mut c, "Eq. 4.87 as printed (lag on x1)", &a);
    c.finish("Sect. 4.4 actuators");
}

// ---- 8. collocated chain -------------------------------------------------------------------

/// The chain with z = x_f (models/chain_collocated.servo): P = 1/m (orthogonal), r = 2,
/// index 3, internal 2f − 2. By hand, the zero dynamics (x_f ≡ 0) is the chain of masses
/// 1 … f−1 between the wall and the held mass f: M s² + D s + K with K = k T, D = d T,
/// T = tridiag(−1, 2, −1) of size f − 1, whose eigenvalues are μ_j = 2 − 2cos(jπ/f),
/// j = 1 … f−1. Each mode gives m s² + d μ_j s + k μ_j = 0: with m = 1, k = 5, d = 0.1 all
/// roots are complex with real part −d μ_j/2 < 0 (minimum phase).
#[test]
fn collocated_chain() {
    let (m, k, d) = (1.0, 5.0, 0.1);
    let mut c = Checks::default();
    // f = 32 and 64: the companion-matrix roots of the degree-62 and degree-126 zero
    // polynomials were wrong here (f = 32 came out "not minimum phase").
    for f in [2usize, 4, 8, 32, 64] {
        let model = model_file("chain_collocated", &[("f", f as i64)]);
        let a = analysis(&model, &[]);
        let what = format!("collocated chain f = {f}");
        Row {
            p_rank: 1,
            realization: Realization::Orthogonal,
            r: 2,
            index: 3,
            internal: 2 * f - 2,
        }
        .check(&mut c, &what, &a);
        c.check(
            &format!("{what}: P = 1/m"),
            a.p_numeric
                .first()
                .and_then(|r| r.first())
                .is_some_and(|p| (p - 1.0 / m).abs() < 1e-12),
            format!("got {:?}", a.p_numeric),
        );
        c.eq(
            &format!("{what}: minimum phase"),
            a.minimum_phase,
            Some(true),
        );
        let mut expected = Vec::new();
        for j in 1..f {
            let mu = 2.0 - 2.0 * (j as f64 * std::f64::consts::PI / f as f64).cos();
            expected.extend(quadratic_roots(m, d * mu, k * mu));
        }
        check_eigenvalues(
            &mut c,
            &format!("{what}: zeros of m s² + d μ_j s + k μ_j"),
            &a.zero_dynamics_eigenvalues,
            &expected,
            1e-7,
        );
    }
    c.finish("collocated chain");
}
