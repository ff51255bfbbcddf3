"""The Python package against the CLI: the same analysis, the same solutions to the last
printed digit on the seed's models, the same code; errors as exceptions with the CLI's
messages; arrays of the right shapes and dtypes.

The CLI binary is ``$SERVO_BIN`` (``.ci/run`` sets it to the workspace's debug build), else
``target/release/servo`` or ``target/debug/servo`` of the repository.
"""

import json
import os
import subprocess
import warnings

import numpy as np
import pytest

import servo

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def _binary():
    given = os.environ.get("SERVO_BIN")
    if given:
        return given
    for profile in ("release", "debug"):
        path = os.path.join(ROOT, "target", profile, "servo")
        if os.path.exists(path):
            return path
    raise RuntimeError("no servo binary: build it (cargo build -p servo-cli) or set SERVO_BIN")


def cli(*args, check=True):
    """Run the CLI from the repository root: (exit status, stdout, stderr)."""
    p = subprocess.run([_binary(), *args], cwd=ROOT, capture_output=True, text=True)
    if check and p.returncode not in (0, 3):
        raise AssertionError(f"servo {args}: {p.stderr}")
    return p.returncode, p.stdout, p.stderr


def model_path(name):
    return os.path.join(ROOT, "models", name)


SEED = [
    "mass_on_car.servo",
    "mass_on_car_redundant.servo",
    "mass_on_car_extended.servo",
    "chain.servo",
    "actuator_force.servo",
    "actuator_velocity1.servo",
]


@pytest.mark.parametrize("name", SEED)
def test_the_analysis_is_the_cli_json(name):
    ours = servo.Model.load(model_path(name)).analyze()
    _, out, _ = cli("analyze", model_path(name), "--json")
    assert ours == json.loads(out)
    for key in ("P", "P_rank", "realization", "relative_degree", "dae_index",
                "internal_dynamics_dim", "zero_dynamics_eigenvalues", "minimum_phase"):
        assert key in ours


def parse(text):
    lines = text.strip().splitlines()
    header = lines[0].split(",")
    rows = [[float(x) for x in line.split(",")] for line in lines[1:]]
    return header, rows


CASES = [
    ("mass_on_car.servo", "z", "smoothstep(0.5,2.5,0,10,4)", "original", "implicit-euler", {}),
    ("mass_on_car.servo", "z", "smoothstep(0.5,2.5,0,10,4)", "projected", "bdf3", {"alpha": "pi/4", "d": "1"}),
    ("mass_on_car.servo", "z", "smoothstep(0.5,2.5,0,10,4)", "substituted", "radau5", {}),
    ("mass_on_car_extended.servo", "z", "smoothstep(0,1,0,5,6)", "extended", "implicit-euler", {}),
    ("chain.servo", "z", "smoothstep(0,2,0,15,4)", "original", "implicit-euler", {}),
    ("actuator_force.servo", "z", "smoothstep(0,1,0,2,6)", "substituted", "bdf2", {}),
]


@pytest.mark.parametrize("name,output,traj,formulation,method,params", CASES)
def test_solutions_equal_the_cli_to_the_last_digit(name, output, traj, formulation, method, params):
    model = servo.Model.load(model_path(name), params=params)
    ours = model.solve({output: traj}, dt=0.02, formulation=formulation, method=method)
    args = ["solve", model_path(name), "--traj", f"{output}={traj}", "--dt", "0.02",
            "--formulation", formulation, "--method", method]
    for k, v in params.items():
        args += ["--param", f"{k}={v}"]
    status, out, err = cli(*args)
    header, rows = parse(out)
    assert ours.names == header
    # The summary's figures, as printed by the CLI (3 digits).
    summary = [l for l in err.splitlines() if "largest constraint residual" in l][0]
    printed = float(summary.split("largest Newton residual ")[1].split()[0].rstrip(";"))
    assert f"{ours.checks['newton_residual']:.3e}" == f"{printed:.3e}"
    if "tracks z_d within " in err:
        tracked = float(err.split("tracks z_d within ")[1].split()[0])
        assert f"{ours.checks['tracking_error']:.3e}" == f"{tracked:.3e}"
    assert len(ours) == len(rows)
    for j, column in enumerate(header):
        array = ours[column]
        assert array.dtype == np.float64 and array.shape == (len(rows),)
        # Parsed from the same printed text: equal exactly.
        assert [r[j] for r in rows] == array.tolist(), column
    assert ours.checks_passed == (status == 0)


def test_a_model_from_source_text_is_the_file():
    with open(model_path("mass_on_car.servo")) as f:
        text = f.read()
    from_text = servo.Model.load(text).solve({"z": "smoothstep(0,1,0,2,4)"}, dt=0.05, verify=False)
    from_file = servo.Model.load(model_path("mass_on_car.servo")).solve(
        {"z": "smoothstep(0,1,0,2,4)"}, dt=0.05, verify=False
    )
    assert from_text.names == from_file.names
    for c in from_file.names:
        assert np.array_equal(from_text[c], from_file[c])


def test_sampled_arrays_are_the_cli_samples_file(tmp_path):
    t = np.arange(0, 3.0001, 0.01)
    x = np.clip((t - 0.2) / 2, 0, 1)
    z = x**5 * (126 - 420 * x + 540 * x**2 - 315 * x**3 + 70 * x**4)
    model = servo.Model.load(model_path("mass_on_car.servo"))
    ours = model.solve({"z": (t, z)}, dt=0.01, formulation="extended")
    path = tmp_path / "samples.csv"
    path.write_text("t,z\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, z)))
    _, out, _ = cli("solve", model_path("mass_on_car.servo"), "--traj", f"z=@{path}",
                    "--dt", "0.01", "--formulation", "extended")
    header, rows = parse(out)
    assert ours.names == header
    for j, c in enumerate(header):
        assert [r[j] for r in rows] == ours[c].tolist(), c


def test_the_forward_simulation_of_the_computed_input_tracks():
    model = servo.Model.load(model_path("mass_on_car.servo"))
    run = model.solve({"z": "smoothstep(0.5,2.5,0,10,4)"}, dt=0.01, formulation="projected",
                      method="bdf3")
    start = {c: run[c][0] for c in ("x1", "s1", "der(x1)", "der(s1)")}
    sim = model.simulate(run.t, {"F": run["F"]}, initial=start)
    assert "z" in sim and sim["z"].shape == run.t.shape
    assert np.max(np.abs(sim["z"] - (run["x1"] + run["s1"]))) < 1e-2


def test_stable_inversion_starts_before_the_motion():
    model = servo.Model.load(model_path("mass_on_car_lever.servo"))
    run = model.solve({"z": "smoothstep(0,1,0,2,4)"}, dt=0.01, stable_inversion=True)
    assert run.t[0] < -2.7 and run.checks_passed


def test_codegen_is_the_cli_code():
    ours = servo.Model.load(model_path("mass_on_car.servo")).codegen()
    _, out, _ = cli("codegen", model_path("mass_on_car.servo"))
    # The header names the file as given; the code is the same.
    assert ours.split("\n", 1)[1] == out.split("\n", 1)[1]


def test_model_errors_carry_line_and_column():
    with pytest.raises(servo.ModelError) as e:
        servo.Model.load("model M {\n    coordinates { x }\n    inputs { F\n}\n")
    assert e.value.message.startswith("<source>:")
    path = os.path.join(ROOT, "docs", "examples", "errors", "duplicate_model.servo")
    with pytest.raises(servo.ModelError) as e:
        servo.Model.load(path)
    _, _, err = cli("analyze", path, check=False)
    assert e.value.message == err.rstrip("\n")
    assert isinstance(e.value, ValueError)


def test_bad_input_is_a_servo_error_with_the_cli_message():
    model = servo.Model.load(model_path("mass_on_car.servo"))
    with pytest.raises(servo.ServoError) as e:
        model.solve({"w": "smoothstep(0,1,0,2,4)"}, dt=0.01)
    status, _, err = cli("solve", model_path("mass_on_car.servo"), "--traj",
                         "w=smoothstep(0,1,0,2,4)", "--dt", "0.01", check=False)
    assert status == 1 and e.value.message == err.rstrip("\n")
    with pytest.raises(servo.ServoError, match="must be positive"):
        model.solve({"z": "smoothstep(0,1,0,2,4)"}, dt=-1)
    with pytest.raises(servo.ServoError, match="unknown method"):
        model.solve({"z": "smoothstep(0,1,0,2,4)"}, dt=0.01, method="rk4")
    with pytest.raises(servo.ServoError, match="has no parameter"):
        servo.Model.load(model_path("mass_on_car.servo"), params={"q": 1}).analyze()
    with pytest.raises(ValueError, match="3 times for 2 values"):
        model.solve({"z": ([0, 1, 2], [0, 1])}, dt=0.01)


def test_a_failed_check_warns_and_returns_the_rows():
    model = servo.Model.load(model_path("mass_on_car.servo"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = model.solve({"z": "smoothstep(0,1,0,2,4)"}, dt=0.01)
    assert not run.checks_passed
    assert any(issubclass(w.category, servo.CheckFailed) for w in caught)
    assert len(run) == 201 and run.failures and "forward simulation" in run.failures[0]


def test_solves_in_threads_equal_solves_in_turn():
    """The GIL is released during a solve and the package keeps no global state: solves on
    two threads at once give what they give one after the other."""
    import threading

    model = servo.Model.load(model_path("mass_on_car.servo"))
    args = [({"z": "smoothstep(0,1,0,2,4)"}, 0.01), ({"z": "smoothstep(0,2,0,3,5)"}, 0.005)]
    alone = [model.solve(traj, dt=dt, verify=False) for traj, dt in args]
    together = [None, None]

    def work(i):
        traj, dt = args[i]
        together[i] = model.solve(traj, dt=dt, verify=False)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(alone, together):
        assert a.names == b.names
        for c in a.names:
            assert np.array_equal(a[c], b[c])
