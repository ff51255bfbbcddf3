"""servo from Python: inverse models of underactuated mechanical systems by servo-constraints.

A model is declared in servo's DSL (a ``.servo`` file, or the same text as a string). From it
servo derives the analysis (P = H M⁻¹ B, realization, relative degree, DAE index, internal and
zero dynamics) and the inverse model: the input u_d that makes the outputs follow z_d(t).

>>> import servo
>>> car = servo.Model.load("models/mass_on_car.servo")
>>> car.analyze()["dae_index"]
5
>>> run = car.solve({"z": "smoothstep(0.5,2.5,0,10,4)"}, dt=0.01, formulation="projected")
>>> run["F"].shape, run["F"].dtype
((1001,), dtype('float64'))

The computations are the ``servo`` command line's (docs/cli.md), run in-process: the same
results to the last printed digit, the same messages. Notes and warnings go to stderr, as the
CLI's do; failures are exceptions carrying the CLI's message.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import warnings
from typing import Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _servo

__all__ = ["Model", "Solution", "ServoError", "ModelError", "CheckFailed"]

Reference = Union[str, Tuple[Sequence[float], Sequence[float]]]


class ServoError(Exception):
    """A command failed: bad input or a failed step. ``message`` is the CLI's text."""

    def __init__(self, message: str, status: int = 1) -> None:
        super().__init__(message)
        self.message = message
        self.status = status


class ModelError(ServoError, ValueError):
    """The model's text does not compile. The message names the line and column
    (``NAME:LINE:COLUMN: error: …``, with the source line and a caret)."""


class CheckFailed(UserWarning):
    """A solve finished, but one of its checks failed (the CLI's exit status 3): a constraint
    residual or the forward simulation's tracking error above its tolerance."""


_POSITION = re.compile(r"^.+:\d+:\d+: error: ", re.MULTILINE)


def _raise(status: int, message: str) -> None:
    message = message.rstrip("\n")
    if status == 2:
        raise ValueError(message)
    if _POSITION.search(message):
        raise ModelError(message, status)
    raise ServoError(message, status)


class Solution:
    """The rows a command wrote, by column name (the CSV of DESIGN.md): ``t``, the
    coordinates, the velocities ``der(x)``, the inputs, the multipliers, ``newton_iterations``
    and ``residual_norm`` for a solve. Each column is a 1-D float64 numpy array, one entry per
    row.

    ``checks_passed`` is False when the command finished but a check failed (the CLI's exit
    status 3); ``failures`` then says which, where and by how much.
    """

    def __init__(
        self,
        columns: Dict[str, np.ndarray],
        failures: List[str],
        checks: Optional[Dict[str, Optional[float]]] = None,
    ) -> None:
        self.columns = columns
        self.failures = failures
        #: The figures of the CLI's summary: ``constraint_residual`` (the largest servo- or
        #: geometric constraint residual over the rows), ``newton_residual`` (the largest of
        #: an accepted step), ``tracking_error`` (the forward simulation's largest |z − z_d|;
        #: None with ``verify=False``).
        self.checks = checks or {}

    @property
    def checks_passed(self) -> bool:
        return not self.failures

    @property
    def names(self) -> List[str]:
        """The column names, in the CSV's order."""
        return list(self.columns)

    @property
    def t(self) -> np.ndarray:
        """The time column."""
        return self.columns["t"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        state = "checks passed" if self.checks_passed else f"{len(self.failures)} check(s) failed"
        return f"Solution({len(self)} rows, columns {self.names}, {state})"


def _number(v: float) -> str:
    return repr(float(v))


class Model:
    """A model of a ``.servo`` file or source text, at given parameters and sizes.

    Use :meth:`Model.load`. The object holds no state besides what it was loaded with; every
    method runs the pipeline anew.
    """

    def __init__(
        self,
        path: Optional[str],
        source: Optional[str],
        params: Mapping[str, Union[str, float]],
        consts: Mapping[str, int],
        model: Optional[str],
    ) -> None:
        self._path = path
        self._source = source
        self._params = {k: str(v) for k, v in params.items()}
        self._consts = {k: int(v) for k, v in consts.items()}
        self._model = model
        # Fail early, with the CLI's message, on a model that does not compile (a model the
        # analysis refuses may still be simulated or emitted: that error waits for analyze).
        try:
            self._call("analyze", [])
        except ServoError as e:
            if "cannot analyse model" not in e.message:
                raise

    @classmethod
    def load(
        cls,
        path_or_source: Union[str, "os.PathLike[str]"],
        params: Optional[Mapping[str, Union[str, float]]] = None,
        consts: Optional[Mapping[str, int]] = None,
        model: Optional[str] = None,
    ) -> "Model":
        """Load a model from a ``.servo`` file, or from its text.

        ``params`` overrides parameter values (``{"alpha": "pi/4"}``; numbers or the DSL's
        constant expressions), ``consts`` structural sizes (``{"f": 4}``), ``model`` chooses
        one model of a file that declares several. Raises :class:`ModelError` (with line and
        column) when the text does not compile.
        """
        text = os.fspath(path_or_source)
        if "\n" not in text and os.path.isfile(text):
            return cls(text, None, params or {}, consts or {}, model)
        return cls(None, text, params or {}, consts or {}, model)

    def _options(self) -> List[str]:
        out: List[str] = []
        if self._model is not None:
            out += ["--model", self._model]
        for k, v in self._params.items():
            out += ["--param", f"{k}={v}"]
        for k, v in self._consts.items():
            out += ["--const", f"{k}={v}"]
        return out

    def _call(self, command: str, options: List[str]) -> Tuple[int, str, str, dict]:
        name = self._path if self._path is not None else "<source>"
        status, message, output, checks = _servo.run(
            command, name, self._source, options + self._options()
        )
        if status not in (0, 3):
            _raise(status, message)
        names = ("constraint_residual", "newton_residual", "tracking_error")
        return status, message, output, dict(zip(names, checks))

    def analyze(self) -> dict:
        """The analysis at these parameters, as the dict of ``servo analyze --json``
        (DESIGN.md's keys: ``P``, ``P_rank``, ``realization``, ``relative_degree``,
        ``dae_index``, ``internal_dynamics_dim``, ``zero_dynamics_eigenvalues``, …)."""
        import json

        output = self._call("analyze", ["--json"])[2]
        return json.loads(output)

    def report(self) -> str:
        """The readable analysis report of ``servo analyze``."""
        return self._call("analyze", [])[2]

    def codegen(self) -> str:
        """The Rust code ``servo_model!`` generates for the model (``servo codegen``)."""
        return self._call("codegen", [])[2]

    def solve(
        self,
        traj: Mapping[str, Reference],
        dt: float,
        formulation: Optional[str] = None,
        method: str = "implicit-euler",
        t_end: Optional[float] = None,
        stable_inversion: bool = False,
        preactuation: Optional[float] = None,
        postactuation: Optional[float] = None,
        newton_tol: Optional[float] = None,
        newton_max_iter: Optional[int] = None,
        verify: bool = True,
        verify_tol: Optional[float] = None,
        filter_tau: Optional[float] = None,
    ) -> Solution:
        """Solve the inverse model (``servo solve``): the input that makes each output follow
        its reference.

        ``traj`` maps each output to its reference: an expression in ``t`` of the DSL
        (``"smoothstep(0.5,2.5,0,10,4)"``, ``"0.2*sin(2*pi*t)"``), or samples ``(t, z)`` as
        two arrays, which pass through the state-variable filter of order r + 1
        (``filter_tau``, default 5 sample intervals). ``formulation`` is ``original``
        (default), ``projected``, ``substituted`` or ``extended``; ``method``
        ``implicit-euler``, ``linear-implicit-euler``, ``bdf2`` … ``bdf5``, ``radau3``,
        ``radau5``. ``stable_inversion`` computes the bounded, non-causal inverse of a
        non-minimum-phase output (its window from ``preactuation``, ``postactuation``, by
        default from the zeros). ``verify`` runs the forward simulation of the computed input.

        Raises :class:`ServoError` for bad input or a failed step. A finished solve whose
        checks fail returns its :class:`Solution` with ``checks_passed`` False and warns
        (:class:`CheckFailed`).
        """
        options: List[str] = [f"--dt={_number(dt)}", f"--method={method}"]
        if formulation is not None:
            options += ["--formulation", formulation]
        if t_end is not None:
            options += [f"--t-end={_number(t_end)}"]
        if stable_inversion:
            options.append("--stable-inversion")
        if preactuation is not None:
            options += [f"--preactuation={_number(preactuation)}"]
        if postactuation is not None:
            options += [f"--postactuation={_number(postactuation)}"]
        if newton_tol is not None:
            options += [f"--newton-tol={_number(newton_tol)}"]
        if newton_max_iter is not None:
            options += ["--newton-max-iter", str(int(newton_max_iter))]
        if not verify:
            options.append("--no-verify")
        if verify_tol is not None:
            options += [f"--verify-tol={_number(verify_tol)}"]
        if filter_tau is not None:
            options += [f"--filter-tau={_number(filter_tau)}"]
        scratch = tempfile.mkdtemp(prefix="servo-py-")
        try:
            for output, reference in traj.items():
                if isinstance(reference, str):
                    options += ["--traj", f"{output}={reference}"]
                    continue
                times, values = (np.asarray(a, dtype=np.float64).ravel() for a in reference)
                if times.shape != values.shape:
                    raise ValueError(
                        f"the samples of `{output}`: {times.size} times for {values.size} values"
                    )
                path = os.path.join(scratch, f"{len(options)}.csv")
                with open(path, "w") as f:
                    f.write(f"t,{output}\n")
                    for a, b in zip(times, values):
                        f.write(f"{_number(a)},{_number(b)}\n")
                options += ["--traj", f"{output}=@{path}"]
            status, message, output, checks = self._call("solve", options)
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
        return self._solution(status, message, output, checks)

    def simulate(
        self,
        t: Sequence[float],
        inputs: Mapping[str, Sequence[float]],
        initial: Optional[Mapping[str, float]] = None,
        substeps: int = 4,
    ) -> Solution:
        """Simulate the forward model under the inputs sampled at ``t`` (``servo simulate``):
        ``inputs`` maps every input of the model to an array of the length of ``t``;
        ``initial`` gives the state at ``t[0]`` by name (coordinates, velocities ``der(x)``,
        first-order states; zero where not given), e.g. a solve's first row. The columns are
        ``t``, the coordinates, velocities and states, and the outputs."""
        times = np.asarray(t, dtype=np.float64).ravel()
        names = list(inputs) + [n for n in (initial or {}) if n not in inputs]
        columns = [np.asarray(inputs[n], dtype=np.float64).ravel() for n in inputs]
        columns += [np.full(times.shape, float(initial[n])) for n in names[len(inputs):]]
        for n, c in zip(names, columns):
            if c.shape != times.shape:
                raise ValueError(f"input `{n}`: {c.size} values for {times.size} times")
        scratch = tempfile.mkdtemp(prefix="servo-py-")
        try:
            path = os.path.join(scratch, "inputs.csv")
            with open(path, "w") as f:
                f.write(",".join(["t"] + names) + "\n")
                for i in range(times.size):
                    f.write(",".join(_number(v) for v in [times[i]] + [c[i] for c in columns]) + "\n")
            status, message, output, _ = self._call(
                "simulate", ["--inputs", path, "--substeps", str(int(substeps))]
            )
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
        return self._solution(status, message, output, {})

    @staticmethod
    def _solution(status: int, message: str, output: str, checks: dict) -> Solution:
        failures = [
            line[len("error: check failed: "):]
            for line in message.splitlines()
            if line.startswith("error: check failed: ")
        ]
        if status == 3:
            warnings.warn(message.rstrip("\n"), CheckFailed, stacklevel=3)
        return Solution(dict(_servo.columns(output)), failures, checks)

    def __repr__(self) -> str:
        where = self._path if self._path is not None else "<source>"
        return f"Model({where!r}, params={self._params}, consts={self._consts})"
