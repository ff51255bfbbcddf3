//! Differential tests over every model in models/: the generated code, the run-time tape and
//! direct CAS evaluation agree on F, and the generated Jacobians agree with central finite
//! differences of the generated residual, at pseudo-random points.

use std::collections::HashMap;

use models::*;
use servo_model::{FormulationKind, Model};
use servo_runtime::Dae;

/// The extended forms' constructors return `Option` (they exist at the defaults only).
trait Ctor<T> {
    fn make(self) -> T;
}

impl<T: Dae> Ctor<T> for T {
    fn make(self) -> T {
        self
    }
}

impl<T: Dae> Ctor<T> for Option<T> {
    fn make(self) -> T {
        self.expect("the extended form exists at the default parameters")
    }
}

/// The generated type for (model, formulation), by name.
fn generated(model: &str, kind: FormulationKind) -> Option<Box<dyn Dae>> {
    macro_rules! table {
        ($($name:literal => $ty:ident { $($k:ident => $ctor:ident),* })*) => {
            match (model, kind) {
                $($( ($name, FormulationKind::$k) => Some(Box::new(Ctor::make($ty::default().$ctor()))), )*)*
                _ => None,
            }
        };
    }
    table! {
        "MassOnCar" => MassOnCar { Original => original, Projected => projected, Substituted => substituted, Extended => extended, Forward => forward }
        "MassOnCarRedundant" => MassOnCarRedundant { Original => original, Substituted => substituted, Extended => extended, Forward => forward }
        "MassOnCarExtended" => MassOnCarExtended { Original => original, Projected => projected, Substituted => substituted, Extended => extended, Forward => forward }
        "MassOnCarLever" => MassOnCarLever { Original => original, Projected => projected, Substituted => substituted, Extended => extended, Forward => forward }
        "Chain" => Chain { Original => original, Projected => projected, Substituted => substituted, Extended => extended, Forward => forward }
        "ChainCollocated" => ChainCollocated { Original => original, Projected => projected, Substituted => substituted, Extended => extended, Forward => forward }
        "ActuatorForce" => ActuatorForce { Original => original, Projected => projected, Substituted => substituted, Extended => extended, Forward => forward }
        "ActuatorVelocity0" => ActuatorVelocity0 { Original => original, Extended => extended, Forward => forward }
        "ActuatorVelocity1" => ActuatorVelocity1 { Original => original, Extended => extended, Forward => forward }
        "ActuatorVelocity2" => ActuatorVelocity2 { Original => original, Extended => extended, Forward => forward }
        "Crane" => Crane { Original => original, Substituted => substituted, Extended => extended, Forward => forward }
        "PassiveArm" => PassiveArm { Original => original, Projected => projected, Substituted => substituted, Extended => extended, Forward => forward }
        "RotaryPendulum" => RotaryPendulum { Original => original, Projected => projected, Substituted => substituted, Extended => extended, Forward => forward }
    }
}

/// A fixed-seed generator of values in [0.2, 1.2] (away from 0, where `sqrt`, `ln` and
/// divisions by coordinates would be singular).
struct Points(u64);

impl Points {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        0.2 + (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn vec(&mut self, n: usize) -> Vec<f64> {
        (0..n).map(|_| self.next()).collect()
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

fn models() -> Vec<Model> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "servo"))
        .collect();
    paths.sort();
    for p in paths {
        let src = std::fs::read_to_string(&p).unwrap();
        let ms = servo_model::compile_source(&src, &HashMap::new())
            .unwrap_or_else(|d| panic!("{}", d.render(&p.display().to_string(), &src)));
        out.extend(ms);
    }
    out
}

#[test]
fn generated_equals_tape_equals_cas_and_jacobians_equal_finite_differences() {
    let mut checked = 0;
    let mut points = Points(42);
    for model in models() {
        let (forms, _) = servo_model::available(&model);
        for f in forms {
            let what = format!("{} / {}", model.name(), f.kind.as_str());
            let mut gen_dae = generated(model.name(), f.kind)
                .unwrap_or_else(|| panic!("{what}: no generated type in the table"));
            let mut tape = servo_model::Compiled::new(f.clone())
                .map(|c| servo_model::backend::tape::build(&c))
                .unwrap();
            let n = f.dimension();
            assert_eq!(gen_dae.dimension(), n, "{what}");
            assert_eq!(gen_dae.known_len(), f.known.len(), "{what}");
            for _ in 0..3 {
                let t = points.next();
                let (w, wdot, k) = (points.vec(n), points.vec(n), points.vec(f.known.len()));
                let mut fg = vec![0.0; n];
                let mut ft = vec![0.0; n];
                gen_dae.residual(t, &w, &wdot, &k, &mut fg);
                tape.residual(t, &w, &wdot, &k, &mut ft);
                // Direct evaluation of the symbolic residual.
                let mut env: HashMap<servo_cas::Symbol, f64> = HashMap::new();
                for p in model.parameters() {
                    env.insert(p.symbol, model.cas().eval_constant(p.value).unwrap());
                }
                env.insert(model.time(), t);
                for (s, v) in f.unknowns.iter().zip(&w) {
                    env.insert(*s, *v);
                }
                for (s, v) in f.derivatives.iter().zip(&wdot) {
                    env.insert(*s, *v);
                }
                for (s, v) in f.known.iter().zip(&k) {
                    env.insert(*s, *v);
                }
                for i in 0..n {
                    let fc = f.cas.eval(f.residual[i], &env).unwrap();
                    assert!(
                        close(fg[i], ft[i], 1e-12),
                        "{what}: F{i} generated {} tape {}",
                        fg[i],
                        ft[i]
                    );
                    assert!(
                        close(fg[i], fc, 1e-10),
                        "{what}: F{i} generated {} CAS {fc}",
                        fg[i]
                    );
                }
                // Jacobians: generated = tape, and = central differences.
                let (mut dw, mut dwd) = (vec![0.0; n * n], vec![0.0; n * n]);
                let (mut tw, mut twd) = (vec![0.0; n * n], vec![0.0; n * n]);
                gen_dae.jacobians(t, &w, &wdot, &k, &mut dw, &mut dwd);
                tape.jacobians(t, &w, &wdot, &k, &mut tw, &mut twd);
                for i in 0..n * n {
                    assert!(
                        close(dw[i], tw[i], 1e-12) && close(dwd[i], twd[i], 1e-12),
                        "{what}: Jacobian entry {i}"
                    );
                }
                let h = 1e-6;
                for j in 0..n {
                    for (which, jac) in [("dF/dw", &dw), ("dF/dwdot", &dwd)] {
                        let (mut wp, mut wm) = (w.clone(), w.clone());
                        let (mut dp, mut dm) = (wdot.clone(), wdot.clone());
                        if which == "dF/dw" {
                            wp[j] += h;
                            wm[j] -= h;
                        } else {
                            dp[j] += h;
                            dm[j] -= h;
                        }
                        let (mut fp, mut fm) = (vec![0.0; n], vec![0.0; n]);
                        gen_dae.residual(t, &wp, &dp, &k, &mut fp);
                        gen_dae.residual(t, &wm, &dm, &k, &mut fm);
                        for i in 0..n {
                            let fd = (fp[i] - fm[i]) / (2.0 * h);
                            assert!(
                                close(jac[i * n + j], fd, 1e-6),
                                "{what}: {which}[{i},{j}] = {} vs FD {fd}",
                                jac[i * n + j]
                            );
                        }
                    }
                }
                // Entries outside the sparsity pattern are zero.
                let sp = gen_dae.sparsity();
                for i in 0..n {
                    for j in 0..n {
                        if !sp.dw.contains(&(i as u16, j as u16)) {
                            assert_eq!(
                                dw[i * n + j],
                                0.0,
                                "{what}: dF/dw[{i},{j}] outside the pattern"
                            );
                        }
                        if !sp.dwdot.contains(&(i as u16, j as u16)) {
                            assert_eq!(
                                dwd[i * n + j],
                                0.0,
                                "{what}: dF/dwdot[{i},{j}] outside the pattern"
                            );
                        }
                    }
                }
            }
            checked += 1;
        }
    }
    // Every form of every model file: 47 for the 11 models before the multibody ones, and 5
    // each for the passive arm and the rotary pendulum.
    assert_eq!(checked, 57, "formulations checked");
}
