//! MIMO cases the seed does not tabulate, derived by hand: a mixed realization with a
//! vector relative degree, and a singular decoupling matrix where the index still comes out.

use std::collections::HashMap;

use servo_model::{Realization, analyze, compile_source};

fn analysis(src: &str) -> servo_model::Analysis {
    let models = compile_source(src, &HashMap::new())
        .unwrap_or_else(|d| panic!("{}", d.render("test", src)));
    analyze(&models[0]).expect("analysis")
}

/// Three unit masses in a free chain (springs k between neighbours), F1 on mass 1, F2 on
/// mass 3, outputs z1 = x1 and z2 = x2. By hand: P = H M⁻¹ B = [[1/m, 0], [0, 0]] (rank 1,
/// mixed); z1'' carries F1 (r1 = 2); z2'' = k(x1 − 2x2 + x3)/m, so z2'''' carries
/// k(F1 + F2)/m² (r2 = 4). The decoupling matrix [[1/m, 0], [k/m², k/m²]] is regular:
/// r = (2, 4), index max r + 1 = 5, internal dynamics 6 − 6 = 0.
#[test]
fn mixed_realization_with_a_vector_relative_degree() {
    let a = analysis(
        r#"
model ThreeMasses {
    parameters { m = 1, k = 5 }
    coordinates { x1, x2, x3 }
    inputs { F1, F2 }
    kinetic_energy = m/2*der(x1)^2 + m/2*der(x2)^2 + m/2*der(x3)^2;
    potential_energy = k/2*(x2 - x1)^2 + k/2*(x3 - x2)^2;
    generalized_forces { x1 = F1, x3 = F2 }
    outputs { z1 = x1, z2 = x2 }
}
"#,
    );
    assert_eq!(a.p_rank, 1);
    assert_eq!(a.realization, Realization::Mixed);
    assert_eq!(servo_model::report::p_entries(&a), [["1", "0"], ["0", "0"]]);
    assert_eq!(a.relative_degree, Some(vec![2, 4]));
    assert_eq!(a.dae_index, 5);
    assert_eq!(a.internal_dynamics_dim, 0);
    assert!(a.flat);
}

/// w1' = u1, w2' = w3, w3' = u2, outputs z1 = w1 and z2 = w1 + w2. Both outputs have
/// relative degree 1 with the same row [1, 0]: the decoupling matrix is singular, so there is
/// no vector relative degree. By hand the inverse is u1 = z1', w3 = z2' − z1',
/// u2 = z2'' − z1'': u̇2 needs z''' , so the index is 3, and every state is fixed by the
/// outputs (internal dynamics 0).
#[test]
fn singular_decoupling_matrix_still_has_an_index() {
    let a = analysis(
        r#"
model Singular {
    states { w1, w2, w3 }
    inputs { u1, u2 }
    dynamics { der(w1) = u1, der(w2) = w3, der(w3) = u2 }
    outputs { z1 = w1, z2 = w1 + w2 }
}
"#,
    );
    assert_eq!(a.relative_degree, None);
    assert_eq!(a.dae_index, 3);
    assert_eq!(a.internal_dynamics_dim, 0);
    assert!(
        servo_model::report::verdict(&a).contains("DAE index 3"),
        "{}",
        servo_model::report::verdict(&a)
    );
}

/// The planar overhead crane with the load position as outputs, in redundant coordinates
/// (models/crane.servo) and in minimal coordinates (trolley xc, rope length l, angle th).
/// By hand: the rope force acts on the load along the rope only, so P has rank 1 (mixed
/// realization) and the decoupling matrix is singular (no vector relative degree). The load
/// position is a flat output (Blajer & Kołodziejczyk): the inverse is algebraic and needs
/// z⁽⁴⁾, so the index is 5 — the value a rank test at inconsistent random points
/// underestimates as 4. Both coordinate choices must agree.
#[test]
fn crane_is_mixed_flat_and_of_index_5_in_both_coordinates() {
    let redundant = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/crane.servo"
    ))
    .expect("models/crane.servo");
    let minimal = r#"
model CraneMinimal {
    parameters { mc = 10, J = 1, mL = 2, g = 9.81 }
    coordinates { xc, l, th }
    inputs { F1, F2 }
    let xL = xc + l*sin(th);
    let yL = -l*cos(th);
    kinetic_energy = mc/2*der(xc)^2 + J/2*der(l)^2
        + mL/2*((der(xc) + der(l)*sin(th) + l*cos(th)*der(th))^2 + (-der(l)*cos(th) + l*sin(th)*der(th))^2);
    potential_energy = mL*g*yL;
    generalized_forces { xc = F1, l = F2 }
    outputs { zx = xL, zy = yL }
}
"#;
    for (what, src) in [("redundant", redundant.as_str()), ("minimal", minimal)] {
        let a = analysis(src);
        assert_eq!(a.p_rank, 1, "{what}");
        assert_eq!(a.realization, Realization::Mixed, "{what}");
        assert_eq!(a.relative_degree, None, "{what}");
        assert_eq!(a.dae_index, 5, "{what}");
        assert_eq!(a.internal_dynamics_dim, 0, "{what}");
        // The load hangs below the trolley: rope force mL g, winch force mL g (sign by
        // orientation), no trolley force.
        let value = |name: &str| {
            servo_model::report::equilibrium(&a)
                .iter()
                .find(|(n, _)| n.as_str() == name)
                .map(|(_, v)| *v)
        };
        assert!(
            value("F1").is_some_and(|f| f.abs() < 1e-9),
            "{what}: {:?}",
            servo_model::report::equilibrium(&a)
        );
        assert!(
            value("F2").is_some_and(|f| (f.abs() - 2.0 * 9.81).abs() < 1e-9),
            "{what}: {:?}",
            servo_model::report::equilibrium(&a)
        );
    }
}

/// Inputs whose columns are linearly dependent are never all determined, in the mechanics and
/// in the first-order dynamics: the analysis and the extended form (which reduces the index
/// itself) both say so, with the rank and the combinations that act. Here u1 and u2 drive
/// the states only as u1 + 2 u2 (the rows (1, 2) and (2, 4) of ∂f/∂u), the force F the mass.
#[test]
fn dependent_inputs_are_named_with_the_combinations_that_act() {
    let src = r#"
model Lagged {
    coordinates { x }
    states { w1, w2 }
    inputs { F, u1, u2 }
    mass_matrix { [1] }
    forces { -x + w1 + w2 }
    input_matrix { [1, 0, 0] }
    dynamics { der(w1) = -w1 + u1 + 2*u2, der(w2) = -w2 + 2*u1 + 4*u2 }
    outputs { z1 = x, z2 = w1, z3 = w2 }
}
"#;
    let models = compile_source(src, &HashMap::new())
        .unwrap_or_else(|d| panic!("{}", d.render("test", src)));
    let expected = servo_model::AnalysisError::DependentInputs {
        rank: 2,
        inputs: 3,
        acting: vec!["F".to_owned(), "u1 + 2*u2".to_owned()],
        with_dynamics: true,
    };
    let e = analyze(&models[0]).expect_err("dependent inputs");
    assert_eq!(e, expected, "{e}");
    assert!(
        e.to_string()
            .contains("rank 2 < 3 inputs (only F and u1 + 2*u2 act"),
        "{e}"
    );
    match servo_model::formulate(&models[0], servo_model::FormulationKind::Extended) {
        Err(servo_model::FormulationError::Analysis(e)) => assert_eq!(e, expected, "{e}"),
        other => panic!("expected the analysis error, got {:?}", other.err()),
    }
}
