//! Expression growth of a Lagrangian derivation with the number of degrees of freedom `f`.
//!
//! Two models, each for f in {4, 16, 64}:
//!
//! - `chain`: the f-mass spring-damper chain of the seed (Sect. 4.3), coordinates `x[i]`,
//!   velocities `der(x[i])`, parameters `m`, `k`, `d`; the first mass is tied to the wall.
//! - `pendulum`: the f-link planar pendulum chain, angles `th[i]`, rates `der(th[i])`,
//!   parameters `m`, `l`, `g`; link velocities come from `Cas::diff` of the positions.
//!
//! The *derivation* is what the model compiler does with the energies: the mass matrix
//! `M_ij = ∂²T/∂v_i∂v_j` and the forces
//! `q_i = -∂V/∂y_i - ∂D/∂v_i - Σ_j ∂²T/∂v_i∂y_j v_j + ∂T/∂y_i` (Lagrange's equations).
//! Criterion times the derivation alone: every iteration gets a fresh `Cas` holding only the
//! model (T, V, D, and for the pendulum the memoised position derivatives its velocities were
//! built from), built outside the timed region, so the memo tables of an earlier iteration
//! cannot make it free.
//!
//! Before the timings, one line per case reports the size of the outputs (all f² entries
//! `M_ij` and the f forces `q_i`) as trees (`Cas::tree_size`) and as a DAG (`Cas::dag_size`),
//! the length of the compiled straight-line program (`Program::compile` over coordinates,
//! velocities and parameters), and the median derivation time of [`REPORT_RUNS`] runs.
//!
//! Run with `cargo bench -p servo-cas --bench expression_growth` (about 2.5 minutes on two
//! cores, most of it the f = 64 pendulum). `-- --list` skips the report.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BatchSize, BenchmarkId, Criterion, SamplingMode, criterion_group};
use servo_cas::{Cas, ExprId, Program, Symbol};

/// The numbers of degrees of freedom.
const SIZES: [usize; 3] = [4, 16, 64];

/// Runs per case behind the reported median.
const REPORT_RUNS: usize = 5;

/// A model ready for the derivation: its arena, energies and symbols.
struct Model {
    cas: Cas,
    /// Generalised coordinates `y_i`.
    coords: Vec<Symbol>,
    /// Generalised velocities `v_i = der(y_i)`.
    vels: Vec<Symbol>,
    /// Parameters.
    params: Vec<Symbol>,
    /// Kinetic energy.
    t: ExprId,
    /// Potential energy.
    v: ExprId,
    /// Rayleigh dissipation function (0 without damping).
    d: ExprId,
}

impl Model {
    /// Every symbol the outputs may contain: coordinates, velocities, parameters.
    fn inputs(&self) -> Vec<Symbol> {
        let mut s = self.coords.clone();
        s.extend_from_slice(&self.vels);
        s.extend_from_slice(&self.params);
        s
    }
}

#[derive(Clone, Copy, Debug)]
enum Kind {
    Chain,
    Pendulum,
}

impl Kind {
    const ALL: [Kind; 2] = [Kind::Chain, Kind::Pendulum];

    fn name(self) -> &'static str {
        match self {
            Kind::Chain => "chain",
            Kind::Pendulum => "pendulum",
        }
    }

    fn build(self, f: usize) -> Model {
        match self {
            Kind::Chain => chain(f),
            Kind::Pendulum => pendulum(f),
        }
    }
}

/// `c * x^2` with `c` the rational `p/q` times `factor`.
fn scaled_square(cas: &mut Cas, p: i64, q: i64, factor: ExprId, x: ExprId) -> ExprId {
    let c = cas.rational(p, q);
    let x2 = cas.powi(x, 2);
    cas.mul(&[c, factor, x2])
}

/// The f-mass spring-damper chain (seed, Sect. 4.3), all masses, springs and dampers equal.
fn chain(f: usize) -> Model {
    let mut cas = Cas::new();
    let xs: Vec<ExprId> = (1..=f).map(|i| cas.sym(&format!("x[{i}]"))).collect();
    let vs: Vec<ExprId> = (1..=f).map(|i| cas.sym(&format!("der(x[{i}])"))).collect();
    let m = cas.sym("m");
    let k = cas.sym("k");
    let d = cas.sym("d");

    let t_terms: Vec<ExprId> = vs
        .iter()
        .map(|&v| scaled_square(&mut cas, 1, 2, m, v))
        .collect();
    let t = cas.add(&t_terms);

    let mut v_terms = vec![scaled_square(&mut cas, 1, 2, k, xs[0])];
    let mut d_terms = vec![scaled_square(&mut cas, 1, 2, d, vs[0])];
    for i in 1..f {
        let dx = cas.sub(xs[i], xs[i - 1]);
        v_terms.push(scaled_square(&mut cas, 1, 2, k, dx));
        let dv = cas.sub(vs[i], vs[i - 1]);
        d_terms.push(scaled_square(&mut cas, 1, 2, d, dv));
    }
    let v = cas.add(&v_terms);
    let dd = cas.add(&d_terms);

    let symbols = |cas: &Cas, es: &[ExprId]| -> Vec<Symbol> {
        es.iter()
            .map(|e| cas.as_symbol(*e).expect("symbol"))
            .collect()
    };
    Model {
        coords: symbols(&cas, &xs),
        vels: symbols(&cas, &vs),
        params: symbols(&cas, &[m, k, d]),
        t,
        v,
        d: dd,
        cas,
    }
}

/// The f-link planar pendulum chain, equal point masses `m` at the ends of massless links of
/// length `l`, gravity `g` along -y.
fn pendulum(f: usize) -> Model {
    let mut cas = Cas::new();
    let ths: Vec<ExprId> = (1..=f).map(|i| cas.sym(&format!("th[{i}]"))).collect();
    let ws: Vec<ExprId> = (1..=f).map(|i| cas.sym(&format!("der(th[{i}])"))).collect();
    let m = cas.sym("m");
    let l = cas.sym("l");
    let g = cas.sym("g");
    let coords: Vec<Symbol> = ths
        .iter()
        .map(|e| cas.as_symbol(*e).expect("symbol"))
        .collect();
    let vels: Vec<Symbol> = ws
        .iter()
        .map(|e| cas.as_symbol(*e).expect("symbol"))
        .collect();
    let params: Vec<Symbol> = [m, l, g]
        .iter()
        .map(|e| cas.as_symbol(*e).expect("symbol"))
        .collect();

    // Positions of the masses, x_j = Σ_{i≤j} l sin(th_i), y_j = -Σ_{i≤j} l cos(th_i).
    let (mut xj, mut yj) = (Vec::with_capacity(f), Vec::with_capacity(f));
    let (mut xs_terms, mut ys_terms) = (Vec::new(), Vec::new());
    for &th in &ths {
        let s = cas.sin(th);
        xs_terms.push(cas.mul2(l, s));
        let c = cas.cos(th);
        let lc = cas.mul2(l, c);
        ys_terms.push(cas.neg(lc));
        xj.push(cas.add(&xs_terms));
        yj.push(cas.add(&ys_terms));
    }

    // Velocities by the chain rule, xdot_j = Σ_i ∂x_j/∂th_i der(th_i); then the energies.
    let half = cas.rational(1, 2);
    let mut t_terms = Vec::with_capacity(f);
    let mut v_terms = Vec::with_capacity(f);
    for j in 0..f {
        let mut xdot = Vec::with_capacity(f);
        let mut ydot = Vec::with_capacity(f);
        for (i, &th) in coords.iter().enumerate() {
            let dx = cas.diff(xj[j], th);
            xdot.push(cas.mul2(dx, ws[i]));
            let dy = cas.diff(yj[j], th);
            ydot.push(cas.mul2(dy, ws[i]));
        }
        let xdot = cas.add(&xdot);
        let ydot = cas.add(&ydot);
        let x2 = cas.powi(xdot, 2);
        let y2 = cas.powi(ydot, 2);
        let speed2 = cas.add2(x2, y2);
        t_terms.push(cas.mul(&[half, m, speed2]));
        v_terms.push(cas.mul(&[m, g, yj[j]]));
    }
    let t = cas.add(&t_terms);
    let v = cas.add(&v_terms);
    let d = cas.zero();
    Model {
        cas,
        coords,
        vels,
        params,
        t,
        v,
        d,
    }
}

/// The mass matrix (row-major, all f² entries) and the forces, in the model's arena.
fn derive(model: &mut Model) -> (Vec<ExprId>, Vec<ExprId>) {
    let n = model.coords.len();
    let cas = &mut model.cas;
    let vel_exprs: Vec<ExprId> = model.vels.iter().map(|s| cas.sym_expr(*s)).collect();
    let mut mass = Vec::with_capacity(n * n);
    let mut forces = Vec::with_capacity(n);
    for i in 0..n {
        let t_v = cas.diff(model.t, model.vels[i]);
        for &vj in &model.vels {
            mass.push(cas.diff(t_v, vj));
        }
        // -∂V/∂y_i - ∂D/∂v_i - Σ_j ∂²T/∂v_i∂y_j v_j + ∂T/∂y_i
        let mut terms = Vec::with_capacity(n + 3);
        let v_y = cas.diff(model.v, model.coords[i]);
        terms.push(cas.neg(v_y));
        let d_v = cas.diff(model.d, model.vels[i]);
        terms.push(cas.neg(d_v));
        for (j, &yj) in model.coords.iter().enumerate() {
            let t_vy = cas.diff(t_v, yj);
            let gyro = cas.mul2(t_vy, vel_exprs[j]);
            terms.push(cas.neg(gyro));
        }
        terms.push(cas.diff(model.t, model.coords[i]));
        forces.push(cas.add(&terms));
    }
    (mass, forces)
}

/// Build the model, then run and time the derivation alone.
fn timed_derivation(kind: Kind, f: usize) -> (Model, Vec<ExprId>, Duration) {
    let mut model = kind.build(f);
    let start = Instant::now();
    let (mut outputs, forces) = derive(&mut model);
    let elapsed = start.elapsed();
    outputs.extend(forces);
    (model, outputs, elapsed)
}

/// Print one line per case: sizes of the outputs and the median derivation time.
fn report() {
    for kind in Kind::ALL {
        for f in SIZES {
            let mut times = Vec::with_capacity(REPORT_RUNS);
            let mut last = None;
            for _ in 0..REPORT_RUNS {
                let (model, outputs, elapsed) = timed_derivation(kind, f);
                times.push(elapsed);
                last = Some((model, outputs));
            }
            times.sort();
            let median = times[REPORT_RUNS / 2];
            let (mut model, outputs) = last.expect("at least one run");
            let tree = model.cas.tree_size(&outputs);
            let dag = model.cas.dag_size(&outputs);
            let inputs = model.inputs();
            let program = Program::compile(&mut model.cas, &inputs, &outputs)
                .expect("the outputs compile over coordinates, velocities and parameters");
            println!(
                "model={} f={f} tree_nodes={tree} dag_nodes={dag} program_instructions={} \
                 derivation_ms={:.3}",
                kind.name(),
                program.len(),
                median.as_secs_f64() * 1e3,
            );
        }
    }
}

fn expression_growth(c: &mut Criterion) {
    for kind in Kind::ALL {
        let mut group = c.benchmark_group(kind.name());
        // Every case takes 0.2 ms or more, so the same iteration count per sample (flat
        // sampling) fits the default 5 s; linear sampling would overrun it from about 1 ms.
        group.sampling_mode(SamplingMode::Flat);
        for f in SIZES {
            if matches!(kind, Kind::Pendulum) && f >= 64 {
                // About 2.3 s per derivation on the reference machine: ten samples of two
                // iterations each (about 50 s) instead of 100 samples.
                group
                    .sample_size(10)
                    .warm_up_time(Duration::from_secs(1))
                    .measurement_time(Duration::from_secs(30));
            }
            group.bench_with_input(BenchmarkId::from_parameter(f), &f, |b, &f| {
                b.iter_batched(
                    || kind.build(f),
                    |mut model| {
                        let outputs = derive(&mut model);
                        black_box(&outputs);
                        (model, outputs)
                    },
                    BatchSize::LargeInput,
                );
            });
        }
        group.finish();
    }
}

criterion_group!(benches, expression_growth);

fn main() {
    if !std::env::args().any(|a| a == "--list") {
        report();
    }
    benches();
    Criterion::default().configure_from_args().final_summary();
}
