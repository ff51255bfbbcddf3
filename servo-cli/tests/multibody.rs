//! Models written with points and bodies solve end to end, and the computed input drives the
//! forward model along z_d (the CLI's forward check, an independent integration of the model
//! with the input given): the rotary pendulum (spatial) in every reduced form, and the
//! two-link arm with its driven joint as the output (minimum phase).

mod support;

use support::servo;

fn solves(file: &str, traj: &str, form: &str, method: &str, dt: &str) {
    let (ok, out, err) = servo(&[
        "solve",
        file,
        "--traj",
        traj,
        "--dt",
        dt,
        "--t-end",
        "3",
        "--formulation",
        form,
        "--method",
        method,
    ]);
    assert!(ok, "{file} / {form}: {err}");
    assert!(
        err.contains(
            "verification: the forward simulation of the computed input tracks z_d within"
        ),
        "{file} / {form}: {err}"
    );
    assert!(out.lines().count() > 100, "{file} / {form}: the CSV");
}

#[test]
fn the_rotary_pendulum_solves_in_every_reduced_form() {
    for form in ["original", "projected", "substituted"] {
        solves(
            "models/rotary_pendulum.servo",
            "z=smoothstep(0,1,0,2,4)",
            form,
            "bdf3",
            "0.005",
        );
    }
}

#[test]
fn the_arm_with_its_joint_as_output_solves() {
    for form in ["original", "projected", "substituted"] {
        solves(
            "docs/examples/passive_arm_joint.servo",
            "z=smoothstep(0.3,1.3,0,2,4)",
            form,
            "bdf3",
            "0.01",
        );
    }
}
