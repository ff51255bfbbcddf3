//! Newton matrices `J = ∂F/∂w + h ∂F/∂ẇ` (h = 1/Δt, implicit Euler, seed Eq. 3.32) of the
//! inverse-model formulations, held against the seed paper
//! (`/work/shared/seed/000_a3fd831fc56dadee.txt`): Eqs. 4.76–4.78 for the chain with f = 2
//! (Sect. 4.3, Table 5) and a hand derivation from Eqs. 4.2–4.5 for the mass-on-car (Sect. 4.1).
//!
//! # What is tested
//!
//! * insta snapshots of `describe(...)` (unknowns, known signals, residual F, J) for the chain
//!   f = 2 (original, projected, substituted), the mass-on-car in minimal coordinates
//!   (original, projected, substituted) and in redundant coordinates (original, substituted;
//!   the projection does not apply with a geometric constraint). Parameters stay symbolic, so
//!   the snapshots show J for every m, k, d (and alpha); the seed's matrices are the d = 0
//!   case.
//! * Numerically, at m = 1, k = 5, d = 0, Δt = 0.01 (Table 5) and at a second point
//!   (m = 2, k = 3, Δt = 0.05, where the row scalings by m become visible): there are a row
//!   permutation P, a column permutation Q and a nonzero diagonal D with `D P J_ours Q =
//!   J_seed` for Eqs. 4.76, 4.77, 4.78. Q is fixed by the meaning of the variables (the
//!   seed's order is [x1, x2, v1, v2, F] for 4.76/4.77 and [x2, v2, F] for 4.78); P and D are
//!   searched (every seed row must be a nonzero multiple of a distinct row of ours), and the
//!   P and D found are then compared with the ones the conventions below predict.
//!   A separate test perturbs every entry of the transcribed seed matrices and checks that the
//!   comparison then fails (except where the perturbation is itself a row scaling).
//! * The mass-on-car (minimal coordinates, original form) against a 5×5 J written by hand
//!   from Eqs. 4.2–4.5 in our conventions, at Table 2 with alpha = 0, d = 0, and at a generic
//!   point (alpha ≠ 0, d ≠ 0, m1 ≠ m2) where no entry vanishes by accident.
//!
//! # Our conventions (`servo-model/src/formulation.rs`)
//!
//! * Unknowns w: coordinates y, velocities v (named `der(y)`), multipliers λ, first-order
//!   states, inputs u. Chain f = 2: `[x[1], x[2], der(x[1]), der(x[2]), F]` = the seed's
//!   `[x1, x2, v1, v2, F]`; substituted: `[x[2], der(x[2]), F]` = the seed's `[x2, v2, F]`.
//!   The column order is the seed's, so Q = I for the chain; the test still matches columns
//!   by name.
//! * Rows: kinematics `ẏ − v`; equations of motion `M v̇ − q − C_gᵀλ − B u` (M-scaled);
//!   first-order dynamics; geometric constraints `c_g`; servo-constraints `z − z_d`.
//!   Projected (Eqs. 3.16–3.19): kinematics, `Gᵀ(M v̇ − q − B u)`, `H M⁻¹(q + B u) + Ḣ v − z̈_d`,
//!   `z − z_d`. Substituted (Sect. 3.2.3): kinematics of the remaining coordinates, then the
//!   equations of motion (and `c_g`) with the replaced coordinate, its velocity and
//!   acceleration written as `z_d`, `z_d'`, `z_d''`; the servo-constraint is dropped.
//! * `describe` prints 1/Δt as the symbol `1/dt` (a name no DSL identifier can take, so it
//!   cannot merge with a parameter such as the height `h` of Eq. 4.11). Below, `h` stands
//!   for 1/Δt; the numeric checks use their own symbol for it.
//!
//! # Reading the snapshots against Eqs. 4.76–4.78 (chain f = 2, d = 0)
//!
//! * Eq. 4.76 (original) has M⁻¹-scaled rows `v̇ − M⁻¹(−K y + B F)`; ours are M-scaled like
//!   Eq. 4.77, so our rows 3 and 4 are m times the seed's: ours `[2k, −k, h m, 0, 0]`,
//!   `[−k, k, 0, h m, −1]` vs the seed's `[2k/m, −k/m, h, 0, 0]`, `[−k/m, k/m, 0, h, −1/m]`.
//!   Our servo row is `z − z_d` → `[1, 0, 0, 0, 0]`; the seed's row 5 is `[−1, 0, 0, 0, 0]`
//!   (it differs by −1). Rows 1 and 2 are equal.
//! * Eq. 4.77 (projected): the seed's rows 1, 2 (`v − ẏ`), 3 (the Gᵀ row, G = [0, 1]ᵀ) and 5
//!   (`z_d − z`) are −1 times ours; row 4 (`H M⁻¹(q + B F) − z̈_d` → `[−2k/m, k/m, 0, 0, 0]`)
//!   is equal.
//! * Eq. 4.78 (substituted): the seed's row 1 (`v2 − ẋ2`) is −1 times ours; rows 2 and 3
//!   are equal. Eq. 4.75 prints `ż_d`, `ẋ2` in the mass term where `z̈_d`, `ẍ2` are meant
//!   (its J, Eq. 4.78, has `m/Δt` in the v2 column, i.e. it differentiates `m v̇2`); ours
//!   carries `m*z_d''` and `dot(der(x[2]))*m`.
//! * With d ≠ 0 our J carries the damping entries (`2*d + h*m`, `-d`, …) that the seed's
//!   undamped matrices do not show.

use std::collections::HashMap;
use std::path::Path;

use servo_cas::Symbol;
use servo_model::{
    Formulation, FormulationError, FormulationKind, Model, compile_source, formulate,
};

// ---- helpers ------------------------------------------------------------------------------

/// `models/NAME.servo`, compiled with `consts` overriding `const` sizes.
fn model_file(name: &str, consts: &[(&str, i64)]) -> Model {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../models")
        .join(format!("{name}.servo"));
    let src = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let consts: HashMap<String, i64> = consts.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let mut models = compile_source(&src, &consts)
        .unwrap_or_else(|d| panic!("{}", d.render(&format!("models/{name}.servo"), &src)));
    assert_eq!(models.len(), 1, "models/{name}.servo: expected one model");
    models.remove(0)
}

/// The chain of the seed's Eqs. 4.75–4.78: f = 2 (pinned, whatever the file's default).
fn chain_f2() -> Model {
    model_file("chain", &[("f", 2)])
}

fn formulation(model: &Model, kind: FormulationKind) -> Formulation {
    formulate(model, kind).unwrap_or_else(|e| panic!("{} / {kind:?}: {e}", model.name()))
}

/// Snapshot `describe(model, kind)` under `name`, with `description` in the .snap header.
fn snapshot(model: &Model, kind: FormulationKind, name: &str, description: &str) {
    let text = formulation(model, kind).describe();
    let mut settings = insta::Settings::clone_current();
    settings.set_description(description);
    settings.set_omit_expression(true);
    settings.bind(|| insta::assert_snapshot!(name, text));
}

/// Our J evaluated at `params` (the others at their defaults) and 1/Δt = 1/`dt`, with the
/// unknowns' names (the column labels).
fn numeric_newton(
    model: &Model,
    f: &Formulation,
    params: &[(&str, f64)],
    dt: f64,
) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut f = f.clone();
    // Not "h": the redundant mass-on-car has a parameter of that name.
    let inv_dt_name = "newton_test_inv_dt";
    let j = f.newton_matrix(inv_dt_name);
    let inv_dt: Symbol = f.cas.symbol(inv_dt_name);
    let mut values: HashMap<Symbol, f64> = model
        .parameters()
        .iter()
        .map(|p| {
            let v = model
                .cas()
                .eval_constant(p.value)
                .unwrap_or_else(|| panic!("parameter `{}` has no constant value", p.name));
            (p.symbol, v)
        })
        .collect();
    for (name, v) in params {
        let p = model
            .parameter(name)
            .unwrap_or_else(|| panic!("{}: no parameter `{name}`", model.name()));
        values.insert(p.symbol, *v);
    }
    values.insert(inv_dt, 1.0 / dt);
    let rows = (0..j.rows())
        .map(|r| {
            (0..j.cols())
                .map(|c| {
                    f.cas.eval(j.get(r, c), &values).unwrap_or_else(|e| {
                        panic!(
                            "J[{r}][{c}] = {} does not evaluate: {e}",
                            f.cas.print(j.get(r, c))
                        )
                    })
                })
                .collect()
        })
        .collect();
    (f.names(&f.unknowns), rows)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

fn show(m: &[Vec<f64>]) -> String {
    m.iter()
        .map(|r| {
            let cells: Vec<String> = r.iter().map(|x| format!("{x:>9.4}")).collect();
            format!("  [{} ]", cells.join(""))
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// For each seed row i, `(our row, d_i)` with `seed[i] = d_i · ours[our row] Q`, each of our
/// rows used once and every `d_i` nonzero: that is, `D P J_ours Q = J_seed`. Q maps the
/// seed's variable order `seed_vars` onto our unknowns `our_vars` by name. An error if no
/// such P, D exist.
fn match_rows(
    our_vars: &[String],
    ours: &[Vec<f64>],
    seed_vars: &[&str],
    seed: &[Vec<f64>],
) -> Result<Vec<(usize, f64)>, String> {
    let n = seed_vars.len();
    if our_vars.len() != n || ours.len() != n || seed.len() != n {
        return Err(format!(
            "sizes differ: ours {} unknowns × {} rows, the seed's {} variables × {} rows",
            our_vars.len(),
            ours.len(),
            n,
            seed.len()
        ));
    }
    // Q: column j of the seed is our column q[j].
    let mut q = Vec::with_capacity(n);
    for v in seed_vars {
        match our_vars.iter().position(|o| o == v) {
            Some(c) if !q.contains(&c) => q.push(c),
            _ => {
                return Err(format!(
                    "seed variable `{v}` is not one of ours {our_vars:?}"
                ));
            }
        }
    }
    let oq: Vec<Vec<f64>> = ours
        .iter()
        .map(|r| q.iter().map(|&c| r[c]).collect())
        .collect();
    // scale[i][r] = Some(d) if seed row i = d · our row r (d ≠ 0).
    let scale: Vec<Vec<Option<f64>>> = seed
        .iter()
        .map(|s| {
            oq.iter()
                .map(|o| {
                    let p = (0..n).max_by(|&a, &b| o[a].abs().total_cmp(&o[b].abs()))?;
                    if o[p] == 0.0 {
                        return None; // a zero row of ours is no multiple of anything nonzero
                    }
                    let d = s[p] / o[p];
                    let ok = d != 0.0 && (0..n).all(|j| close(d * o[j], s[j]));
                    ok.then_some(d)
                })
                .collect()
        })
        .collect();
    // Assign distinct rows by backtracking (n ≤ 5).
    fn assign(
        i: usize,
        scale: &[Vec<Option<f64>>],
        used: &mut Vec<bool>,
        out: &mut Vec<(usize, f64)>,
    ) -> bool {
        if i == scale.len() {
            return true;
        }
        for r in 0..used.len() {
            if let (false, Some(d)) = (used[r], scale[i][r]) {
                used[r] = true;
                out.push((r, d));
                if assign(i + 1, scale, used, out) {
                    return true;
                }
                out.pop();
                used[r] = false;
            }
        }
        false
    }
    let mut out = Vec::new();
    if assign(0, &scale, &mut vec![false; n], &mut out) {
        Ok(out)
    } else {
        let unmatched: Vec<usize> = (0..n)
            .filter(|&i| scale[i].iter().all(Option::is_none))
            .map(|i| i + 1)
            .collect();
        Err(format!(
            "no row permutation and scaling: seed rows {unmatched:?} (1-based) are no multiple \
             of any row of ours (if empty, the candidates clash)\nours, columns in the seed's \
             order {seed_vars:?}:\n{}\nseed:\n{}",
            show(&oq),
            show(seed)
        ))
    }
}

// ---- the seed's matrices, transcribed by hand from Eqs. 4.76–4.78 ---------------------------

/// The seed's variable order for Eqs. 4.76/4.77, [x1, x2, v1, v2, F], in our names.
const SEED_VARS_5: [&str; 5] = ["x[1]", "x[2]", "der(x[1])", "der(x[2])", "F"];
/// The seed's variable order for Eq. 4.78, [x2, v2, F], in our names.
const SEED_VARS_3: [&str; 3] = ["x[2]", "der(x[2])", "F"];

/// Eq. 4.76, `J_orig`, with h = 1/Δt.
fn seed_4_76(m: f64, k: f64, h: f64) -> Vec<Vec<f64>> {
    vec![
        vec![h, 0.0, -1.0, 0.0, 0.0],
        vec![0.0, h, 0.0, -1.0, 0.0],
        vec![2.0 * k / m, -k / m, h, 0.0, 0.0],
        vec![-k / m, k / m, 0.0, h, -1.0 / m],
        vec![-1.0, 0.0, 0.0, 0.0, 0.0],
    ]
}

/// Eq. 4.77, `J_proj`.
fn seed_4_77(m: f64, k: f64, h: f64) -> Vec<Vec<f64>> {
    vec![
        vec![-h, 0.0, 1.0, 0.0, 0.0],
        vec![0.0, -h, 0.0, 1.0, 0.0],
        vec![k, -k, 0.0, -m * h, 1.0],
        vec![-2.0 * k / m, k / m, 0.0, 0.0, 0.0],
        vec![-1.0, 0.0, 0.0, 0.0, 0.0],
    ]
}

/// Eq. 4.78, `J_subs`.
fn seed_4_78(m: f64, k: f64, h: f64) -> Vec<Vec<f64>> {
    vec![vec![-h, 1.0, 0.0], vec![-k, 0.0, 0.0], vec![k, m * h, -1.0]]
}

/// The chain's J in `kind` at m, k, d = 0, Δt held against `seed` (variables `seed_vars`):
/// returns the (P, D) found.
fn chain_against_seed(
    kind: FormulationKind,
    m: f64,
    k: f64,
    dt: f64,
    seed_vars: &[&str],
    seed: &[Vec<f64>],
) -> Vec<(usize, f64)> {
    let model = chain_f2();
    let f = formulation(&model, kind);
    let (vars, ours) = numeric_newton(&model, &f, &[("m", m), ("k", k), ("d", 0.0)], dt);
    match_rows(&vars, &ours, seed_vars, seed)
        .unwrap_or_else(|e| panic!("chain f = 2 / {kind:?} at m = {m}, k = {k}, dt = {dt}: {e}"))
}

/// The matching found equals `expected` (our row, 0-based, and d_i, per seed row).
fn assert_matching(what: &str, found: &[(usize, f64)], expected: &[(usize, f64)]) {
    let same = found.len() == expected.len()
        && found
            .iter()
            .zip(expected)
            .all(|(a, b)| a.0 == b.0 && close(a.1, b.1));
    assert!(
        same,
        "{what}: seed row i = d_i · our row p(i); found (p, d) = {found:?}, the conventions \
         predict {expected:?}"
    );
}

// ---- snapshots ------------------------------------------------------------------------------

#[test]
fn snapshot_chain_f2_original() {
    snapshot(
        &chain_f2(),
        FormulationKind::Original,
        "chain_f2_original",
        "Chain f = 2, original (Eqs. 4.54, 4.55, 4.62). Compare J with seed Eq. 4.76 at d = 0: \
         rows 3, 4 are M-scaled here (m × the seed's M⁻¹-scaled rows); row 5 is z − z_d (the \
         seed's is −1 × it).",
    );
}

#[test]
fn snapshot_chain_f2_projected() {
    snapshot(
        &chain_f2(),
        FormulationKind::Projected,
        "chain_f2_projected",
        "Chain f = 2, projected (Eqs. 3.16–3.19, G = [0, 1]ᵀ). Compare J with seed Eq. 4.77 at \
         d = 0: the seed's rows 1, 2, 3, 5 are −1 × ours, row 4 is equal.",
    );
}

#[test]
fn snapshot_chain_f2_substituted() {
    snapshot(
        &chain_f2(),
        FormulationKind::Substituted,
        "chain_f2_substituted",
        "Chain f = 2, substituted (Eq. 4.75 with z̈_d, ẍ2 in the mass term; x[1] replaced by \
         z_d). Compare J with seed Eq. 4.78 at d = 0: the seed's row 1 is −1 × ours, rows 2, 3 \
         are equal.",
    );
}

#[test]
fn snapshot_mass_on_car_original() {
    snapshot(
        &model_file("mass_on_car", &[]),
        FormulationKind::Original,
        "mass_on_car_original",
        "Mass-on-car, minimal coordinates, original (Eqs. 4.2, 4.3, 4.5), parameters symbolic \
         (defaults alpha = 0, d = 0).",
    );
}

#[test]
fn snapshot_mass_on_car_projected() {
    snapshot(
        &model_file("mass_on_car", &[]),
        FormulationKind::Projected,
        "mass_on_car_projected",
        "Mass-on-car, minimal coordinates, projected (Eqs. 3.16–3.19 applied to Eqs. 4.2–4.5; \
         H = [1, cos(alpha)], G = [−cos(alpha), 1]ᵀ). F enters the H M⁻¹ row with \
         P = sin²(alpha)/(m1 + m2 sin²(alpha)) (Eq. 4.6), zero at alpha = 0.",
    );
}

#[test]
fn snapshot_mass_on_car_substituted() {
    snapshot(
        &model_file("mass_on_car", &[]),
        FormulationKind::Substituted,
        "mass_on_car_substituted",
        "Mass-on-car, minimal coordinates, substituted: x1 = z_d − s1 cos(alpha) (the \
         coordinate change of Sect. 3.2.2), servo-constraint dropped.",
    );
}

#[test]
fn snapshot_mass_on_car_redundant_original() {
    snapshot(
        &model_file("mass_on_car_redundant", &[]),
        FormulationKind::Original,
        "mass_on_car_redundant_original",
        "Mass-on-car, redundant coordinates, original (Eqs. 4.9–4.11, 4.16; c_g = cos(alpha) × \
         Eq. 4.11). NB: the parameter h (height, Eq. 4.11) appears in F; the h in J is 1/dt.",
    );
}

#[test]
fn snapshot_mass_on_car_redundant_substituted() {
    snapshot(
        &model_file("mass_on_car_redundant", &[]),
        FormulationKind::Substituted,
        "mass_on_car_redundant_substituted",
        "Mass-on-car, redundant coordinates, substituted (Eqs. 4.18–4.19: x2 = z_d). NB: the \
         parameter h (height) appears in F; the h in J is 1/dt.",
    );
}

#[test]
fn mass_on_car_redundant_has_no_projected_form() {
    let model = model_file("mass_on_car_redundant", &[]);
    let r = formulate(&model, FormulationKind::Projected);
    assert!(
        matches!(r, Err(FormulationError::NotApplicable(_))),
        "expected NotApplicable (Eqs. 3.16–3.19 are for minimal coordinates), got {r:?}"
    );
}

// ---- Eqs. 4.76–4.78, numerically ------------------------------------------------------------

/// (m, k, Δt): Table 5 with the seed's Δt = 0.01, and a point where m ≠ 1 makes the M vs
/// M⁻¹ row scaling visible.
const POINTS: [(f64, f64, f64); 2] = [(1.0, 5.0, 0.01), (2.0, 3.0, 0.05)];

#[test]
fn chain_original_is_seed_eq_4_76() {
    for (m, k, dt) in POINTS {
        let found = chain_against_seed(
            FormulationKind::Original,
            m,
            k,
            dt,
            &SEED_VARS_5,
            &seed_4_76(m, k, 1.0 / dt),
        );
        // Rows in the same order; rows 3, 4 M⁻¹-scaled in the seed; servo row negated.
        let expected = [(0, 1.0), (1, 1.0), (2, 1.0 / m), (3, 1.0 / m), (4, -1.0)];
        assert_matching(&format!("Eq. 4.76 at m = {m}"), &found, &expected);
    }
}

#[test]
fn chain_projected_is_seed_eq_4_77() {
    for (m, k, dt) in POINTS {
        let found = chain_against_seed(
            FormulationKind::Projected,
            m,
            k,
            dt,
            &SEED_VARS_5,
            &seed_4_77(m, k, 1.0 / dt),
        );
        // Same row order; the seed's rows 1, 2, 3, 5 negated, the H M⁻¹ row equal.
        let expected = [(0, -1.0), (1, -1.0), (2, -1.0), (3, 1.0), (4, -1.0)];
        assert_matching(&format!("Eq. 4.77 at m = {m}"), &found, &expected);
    }
}

#[test]
fn chain_substituted_is_seed_eq_4_78() {
    for (m, k, dt) in POINTS {
        let found = chain_against_seed(
            FormulationKind::Substituted,
            m,
            k,
            dt,
            &SEED_VARS_3,
            &seed_4_78(m, k, 1.0 / dt),
        );
        // Same row order; the seed's kinematic row negated.
        let expected = [(0, -1.0), (1, 1.0), (2, 1.0)];
        assert_matching(&format!("Eq. 4.78 at m = {m}"), &found, &expected);
    }
}

/// The comparison is not vacuous: changing any one entry of a transcribed seed matrix makes
/// it fail, except changing the only nonzero entry of a row, which is a row scaling (a change
/// the comparison accepts by design; the expected D in the tests above pins those rows).
#[test]
fn comparison_rejects_perturbed_seed_matrices() {
    let (m, k, dt) = POINTS[0];
    let h = 1.0 / dt;
    type Case<'a> = (FormulationKind, &'a [&'a str], Vec<Vec<f64>>);
    let cases: [Case; 3] = [
        (FormulationKind::Original, &SEED_VARS_5, seed_4_76(m, k, h)),
        (FormulationKind::Projected, &SEED_VARS_5, seed_4_77(m, k, h)),
        (
            FormulationKind::Substituted,
            &SEED_VARS_3,
            seed_4_78(m, k, h),
        ),
    ];
    let mut wrong = Vec::new();
    for (kind, vars, seed) in cases {
        let model = chain_f2();
        let f = formulation(&model, kind);
        let (names, ours) = numeric_newton(&model, &f, &[("m", m), ("k", k), ("d", 0.0)], dt);
        assert!(
            match_rows(&names, &ours, vars, &seed).is_ok(),
            "{kind:?}: unperturbed"
        );
        for i in 0..seed.len() {
            for j in 0..seed.len() {
                let mut bad = seed.clone();
                bad[i][j] += 0.37;
                let only_nonzero =
                    seed[i][j] != 0.0 && seed[i].iter().filter(|x| **x != 0.0).count() == 1;
                let accepted = match_rows(&names, &ours, vars, &bad).is_ok();
                if accepted != only_nonzero {
                    wrong.push(format!(
                        "{kind:?}: seed entry ({}, {}) + 0.37 accepted = {accepted}",
                        i + 1,
                        j + 1
                    ));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

// ---- mass-on-car by hand --------------------------------------------------------------------

/// J of the mass-on-car, minimal coordinates, original form, derived by hand in our
/// conventions from Eqs. 4.2–4.5. w = [x1, s1, v1, vs] (v = der(·)), F; with
/// c = cos(alpha):
///   F1 = ẋ1 − v1                                 → [h, 0, −1, 0, 0]
///   F2 = ṡ1 − vs                                 → [0, h, 0, −1, 0]
///   F3 = (m1 + m2) v̇1 + m2 c v̇s − F             → [0, 0, h(m1 + m2), h m2 c, −1]
///   F4 = m2 c v̇1 + m2 v̇s + k s1 + d vs          → [0, k, h m2 c, h m2 + d, 0]
///   F5 = x1 + s1 c − z_d                          → [1, c, 0, 0, 0]
/// (rows 3, 4: Eq. 4.3 as M v̇ − q − B F with q = −[0, k s1 + d ṡ1], B = [1, 0]ᵀ).
fn hand_mass_on_car(m1: f64, m2: f64, k: f64, d: f64, alpha: f64, h: f64) -> Vec<Vec<f64>> {
    let c = alpha.cos();
    vec![
        vec![h, 0.0, -1.0, 0.0, 0.0],
        vec![0.0, h, 0.0, -1.0, 0.0],
        vec![0.0, 0.0, h * (m1 + m2), h * m2 * c, -1.0],
        vec![0.0, k, h * m2 * c, h * m2 + d, 0.0],
        vec![1.0, c, 0.0, 0.0, 0.0],
    ]
}

#[test]
fn mass_on_car_original_by_hand() {
    // Table 2 with alpha = 0, d = 0 and the seed's Δt = 0.01; then a generic point.
    let points = [
        (1.0, 1.0, 5.0, 0.0, 0.0, 0.01),
        (1.5, 0.7, 5.0, 0.3, 0.4, 0.01),
    ];
    for (m1, m2, k, d, alpha, dt) in points {
        let model = model_file("mass_on_car", &[]);
        let f = formulation(&model, FormulationKind::Original);
        let params = [("m1", m1), ("m2", m2), ("k", k), ("d", d), ("alpha", alpha)];
        let (names, ours) = numeric_newton(&model, &f, &params, dt);
        assert_eq!(names, ["x1", "s1", "der(x1)", "der(s1)", "F"]);
        let hand = hand_mass_on_car(m1, m2, k, d, alpha, 1.0 / dt);
        let same = ours
            .iter()
            .flatten()
            .zip(hand.iter().flatten())
            .all(|(a, b)| close(*a, *b));
        assert!(
            same,
            "mass-on-car at {params:?}, dt = {dt}:\nours:\n{}\nby hand:\n{}",
            show(&ours),
            show(&hand)
        );
    }
}

/// The two-link arm of `models/passive_arm.servo`, written with bodies: its mass matrix as a
/// person reads it. By hand (lc = l/2): M₁₁ = m₁l₁²/4 + m₂(l₁² + l₂²/4 + l₁l₂ cos b) + J₁ + J₂,
/// M₁₂ = M₂₁ = m₂(l₂²/4 + l₁l₂/2 cos b) + J₂, M₂₂ = m₂l₂²/4 + J₂: `cos(b)`, not products of
/// sines and cosines of a and a + b.
#[test]
fn snapshot_passive_arm_mass_matrix() {
    let model = model_file("passive_arm", &[]);
    let m = model.mass_matrix();
    let mut text = String::new();
    for i in 0..m.rows() {
        for j in 0..m.cols() {
            text.push_str(&format!(
                "M[{}][{}] = {}\n",
                i + 1,
                j + 1,
                model.cas().print(m.get(i, j))
            ));
        }
    }
    let mut settings = insta::Settings::clone_current();
    settings.set_description(
        "Passive arm (bodies): M₁₁ = m1 l1²/4 + m2 (l1² + l2²/4 + l1 l2 cos b) + J1 + J2, \
         M₁₂ = m2 (l2²/4 + l1 l2/2 cos b) + J2, M₂₂ = m2 l2²/4 + J2 (hand derivation, lc = l/2).",
    );
    settings.set_omit_expression(true);
    settings.bind(|| insta::assert_snapshot!("passive_arm_mass_matrix", text));
}

#[test]
fn snapshot_passive_arm_original() {
    snapshot(
        &model_file("passive_arm", &[]),
        FormulationKind::Original,
        "passive_arm_original",
        "Passive arm (bodies), original form: the equations of motion carry M with cos(b) (see \
         passive_arm_mass_matrix), the Coriolis terms in sin(b), gravity in cos(a), cos(a + b) \
         expanded, the spring k b and damper d der(b) on joint 2, and z − z_d.",
    );
}
