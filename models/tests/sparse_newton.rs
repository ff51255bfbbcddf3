//! The sparse Newton solve (compile-time plan, static pivots, dense fallback) gives the same
//! solution as dense LU with partial pivoting, for generated code and the tape.

use std::collections::HashMap;

use servo_runtime::{
    Buffers, Dae, FormulationKind, Integrator, Method, NewtonOptions, Smoothstep, Sparsity,
    Trajectory,
};

servo_derive::servo_model!(file = "chain_collocated.servo", const f = 16, name = Collocated16);

/// A DAE with the sparse path switched off (everything else delegated).
struct Dense<D: Dae>(D);

impl<D: Dae> Dae for Dense<D> {
    fn dimension(&self) -> usize {
        self.0.dimension()
    }
    fn known_len(&self) -> usize {
        self.0.known_len()
    }
    fn kind(&self) -> FormulationKind {
        self.0.kind()
    }
    fn differential(&self) -> &[bool] {
        self.0.differential()
    }
    fn unknown_name(&self, i: usize) -> &str {
        self.0.unknown_name(i)
    }
    fn reference_orders(&self) -> &[usize] {
        self.0.reference_orders()
    }
    fn jacobian_is_constant(&self) -> bool {
        self.0.jacobian_is_constant()
    }
    fn sparsity(&self) -> Sparsity<'_> {
        self.0.sparsity()
    }
    fn residual(&mut self, t: f64, w: &[f64], wd: &[f64], k: &[f64], f: &mut [f64]) {
        self.0.residual(t, w, wd, k, f)
    }
    fn jacobians(
        &mut self,
        t: f64,
        w: &[f64],
        wd: &[f64],
        k: &[f64],
        a: &mut [f64],
        b: &mut [f64],
    ) {
        self.0.jacobians(t, w, wd, k, a, b)
    }
}

fn run<D: Dae>(dae: D, expect_sparse: bool) -> Vec<f64> {
    let n = dae.dimension();
    let traj = Smoothstep::new(0.0, 2.0, 0.0, 5.0, 2).unwrap();
    let mut real = vec![0.0; Buffers::real_len(n, dae.known_len())];
    let mut piv = vec![0; Buffers::pivots_len(n)];
    let w0 = vec![0.0; n];
    let mut it = Integrator::new(
        dae,
        Method::ImplicitEuler,
        NewtonOptions::default(),
        0.0,
        &w0,
        Buffers {
            real: &mut real,
            pivots: &mut piv,
        },
    )
    .unwrap();
    for _ in 0..300 {
        it.step_with(0.01, |t, k| traj.derivatives(t, k)).unwrap();
        assert_eq!(it.used_sparse_lu(), expect_sparse);
    }
    it.state().to_vec()
}

#[test]
fn sparse_and_dense_newton_agree() {
    const { assert!(Collocated16Original::N >= 16) };
    let sparse = run(Collocated16::default().original(), true);
    let dense = run(Dense(Collocated16::default().original()), false);
    // The tape has the same plan.
    let src = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/chain_collocated.servo"
    ))
    .unwrap();
    let model = servo_model::compile_source(&src, &HashMap::from([("f".to_owned(), 16)]))
        .unwrap()
        .remove(0);
    let tape = run(
        servo_model::tape(&model, servo_model::FormulationKind::Original).unwrap(),
        true,
    );
    let scale = dense.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for i in 0..dense.len() {
        assert!(
            (sparse[i] - dense[i]).abs() <= 1e-9 * scale,
            "w[{i}]: sparse {} dense {}",
            sparse[i],
            dense[i]
        );
        assert!(
            (tape[i] - dense[i]).abs() <= 1e-9 * scale,
            "w[{i}]: tape {} dense {}",
            tape[i],
            dense[i]
        );
    }
}
