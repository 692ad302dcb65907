"""The simulation loop and its result.

:func:`planar_pm.simulate` runs a :class:`planar_pm.Controller` on a
:class:`planar_pm.Plant`: the controller samples ``(q_a, qd_a)`` every ``dt``
and its torque is held (zero-order hold) while the plant is integrated with
``sim_dt`` steps in between. :class:`planar_pm.SimResult` holds the record, computes the
paper's error signals and saves to ``.npz``.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import sys
import time
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planar_pm._checks import as_vector, positive_parameter
from planar_pm._io import atomic_path
from planar_pm.control.base import Controller
from planar_pm.core import maps
from planar_pm.errors import (
    InvalidInputError,
    InvalidParametersError,
    PlanarPMError,
    ResultFileError,
    SimulationError,
)
from planar_pm.sim.plant import Plant
from planar_pm.sim.trajectory import JointReference, Trajectory

FORMAT = "planar_pm.SimResult/1"
#: The most controller periods of one run, 1e8 (28 hours at 1 kHz, ~20 GB recorded).
MAX_PERIODS = 100_000_000
_ARRAYS = (
    "t",
    "q_a",
    "qd_a",
    "X",
    "tau",
    "tau_applied",
    "q_ref",
    "qd_ref",
    "qdd_ref",
    "X_ref",
    "residual",
)


@dataclass
class SimResult:
    """The record of a run, one row per control period.

    Attributes:
        t: Times [s] (N,).
        q_a: Measured actuated coordinates (N, n_a) [rad or m].
        qd_a: Measured actuated rates (N, n_a) [rad/s or m/s].
        X: True task pose (N, task_dim) (3-RRR: ``(x_P, y_P, phi)``).
        tau: Commanded effort held over ``[t_k, t_k+1)`` (N, n_a) [N m or N].
        tau_applied: After the plant's effort limits (N, n_a) [N m or N].
        q_ref: Joint reference ``q_da`` (N, n_a) [rad or m]; NaN in open loop.
        qd_ref: Its rate ``qd_da`` (N, n_a); NaN in open loop.
        qdd_ref: Its acceleration ``qdd_da`` (N, n_a); NaN in open loop.
        X_ref: Task reference (N, task_dim); NaN in open loop.
        residual: Loop-closure residual of the plant (N,) [m].
        signals: Controller signals by name, arrays with N rows.
        meta: Run description (controller, dt, sim_dt, the plant's robot as
            ``meta["robot"]``, ...), JSON-serialisable.
        status: ``"completed"``, ``"interrupted"`` (Ctrl-C) or ``"failed"``.
        message: Why a run stopped early.
    """

    t: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    X: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    X_ref: np.ndarray
    residual: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    status: str = "completed"
    message: str = ""

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def e(self) -> np.ndarray:
        """Tracking errors ``e = q_da - q_a`` (eq. 31), (N, n_a) [rad or m]."""
        return self.q_ref - self.q_a

    @property
    def e_dot(self) -> np.ndarray:
        """Error rates ``qd_da - qd_a``, (N, n_a)."""
        return self.qd_ref - self.qd_a

    @property
    def sync(self) -> np.ndarray:
        """Synchronization errors ``e_i - e_{i+1}`` on the ring (eq. 33), (N, n_a)."""
        e = self.e
        return e - np.roll(e, -1, axis=1)

    @property
    def robot_spec(self) -> dict[str, Any] | None:
        """The plant's robot as recorded (:func:`planar_pm.robot_from_spec`), or ``None``."""
        spec = self.meta.get("robot")
        return spec if isinstance(spec, dict) else None

    def robot(self) -> Any:
        """The plant's robot rebuilt from :attr:`robot_spec`.

        Returns:
            planar_pm.ParallelRobot: The robot (:func:`planar_pm.robot_from_spec`).

        Raises:
            ResultFileError: The result records no robot (written before 0.2).
        """
        from planar_pm.robots import robot_from_spec

        spec = self.robot_spec
        if spec is None:
            raise ResultFileError("<result>", "it records no robot")
        return robot_from_spec(spec)

    @property
    def X_error(self) -> np.ndarray:
        """Task error ``X_ref - X`` (N, task_dim), for the 3-RRR in [m, m, rad]."""
        return self.X_ref - self.X

    @property
    def controller(self) -> str:
        """The controller's name."""
        return str(self.meta.get("controller", "?"))

    def save(self, path: str | Path) -> Path:
        """Write to ``.npz``, atomically (temporary file, then rename).

        Args:
            path: The file to write (``.npz``).

        Returns:
            ``path``, as a :class:`~pathlib.Path`.
        """
        path = Path(path)
        arrays = {k: getattr(self, k) for k in _ARRAYS}
        arrays.update({f"signal/{k}": v for k, v in self.signals.items()})
        header = {
            "format": FORMAT,
            "meta": self.meta,
            "status": self.status,
            "message": self.message,
        }
        arrays["header"] = np.array(json.dumps(header))
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SimResult:
        """Read a file written by :meth:`save`.

        Args:
            path: The ``.npz`` file.

        Raises:
            ResultFileError: Missing, a folder, unreadable (no permission),
                empty, truncated, not a zip archive, or a zip or ``.npz``
                that is not a SimResult (no header, a header that is not
                this format's, arrays missing, of the wrong shape or not
                numbers).
        """
        if not isinstance(path, (str, Path)):
            raise InvalidInputError("path", path, "expected a file path")
        path = Path(path)
        if path.is_dir():
            raise ResultFileError(str(path), "a folder, not a file")
        if not path.is_file():
            raise ResultFileError(str(path), "no such file")
        try:
            with open(path, "rb") as f:
                empty = not f.read(1)
        except OSError as exc:
            raise ResultFileError(str(path), f"cannot be read: {exc.strerror or exc}") from None
        if empty:
            raise ResultFileError(str(path), "an empty file")
        if not zipfile.is_zipfile(path):
            raise ResultFileError(str(path), "unreadable: not a .npz (zip) archive")
        try:
            with np.load(path, allow_pickle=False) as npz:
                data = {k: npz[k] for k in npz.files}
        except Exception as exc:  # zipfile, OSError, ValueError: all mean unreadable
            raise ResultFileError(str(path), f"unreadable: {exc}") from None
        # a zip's members that are not .npy files come back as bytes
        odd = sorted(k for k, v in data.items() if not isinstance(v, np.ndarray))
        if odd:
            raise ResultFileError(str(path), f"members that are not arrays: {odd[:5]}")
        if "header" not in data:
            raise ResultFileError(str(path), "no header")
        if data["header"].shape != () or data["header"].dtype.kind != "U":
            raise ResultFileError(str(path), "bad header: not one string")
        try:
            header = json.loads(str(data["header"]))
        except json.JSONDecodeError as exc:
            raise ResultFileError(str(path), f"bad header: {exc}") from None
        if not isinstance(header, dict):
            raise ResultFileError(str(path), "bad header: not a JSON object")
        if header.get("format") != FORMAT:
            raise ResultFileError(
                str(path), f"format {header.get('format')!r}, expected {FORMAT!r}"
            )
        missing = [k for k in _ARRAYS if k not in data]
        if missing:
            raise ResultFileError(str(path), f"missing arrays {missing}")
        not_numbers = sorted(
            k for k, v in data.items() if k != "header" and v.dtype.kind not in "fiub"
        )
        if not_numbers:
            raise ResultFileError(str(path), f"arrays that are not numbers: {not_numbers[:5]}")
        if data["t"].ndim != 1:
            raise ResultFileError(str(path), f"array 't' has shape {data['t'].shape}, not (N,)")
        n = data["t"].shape[0]
        meta = header.get("meta", {})
        if not isinstance(meta, dict):
            raise ResultFileError(str(path), "bad header: 'meta' is not a JSON object")
        for key in ("actuated_joints", "task_coordinates"):
            if not isinstance(meta.get(key, []), list):
                raise ResultFileError(str(path), f"bad header: meta {key!r} is not a list")
        for key in ("status", "message"):
            if not isinstance(header.get(key, ""), str):
                raise ResultFileError(str(path), f"bad header: {key!r} is not a string")
        n_a = len(meta.get("actuated_joints", [None] * 3))
        m = len(meta.get("task_coordinates", [None] * 3))
        for k in _ARRAYS:
            want = (n,) if k in ("t", "residual") else (n, m if k in ("X", "X_ref") else n_a)
            if data[k].shape != want:
                raise ResultFileError(
                    str(path), f"array {k!r} has shape {data[k].shape}, expected {want}"
                )
        signals = {k[len("signal/") :]: v for k, v in data.items() if k.startswith("signal/")}
        return cls(
            **{k: data[k] for k in _ARRAYS},
            signals=signals,
            meta=meta,
            status=header.get("status", "completed"),
            message=header.get("message", ""),
        )


class _Recorder:
    """Preallocated arrays for ``n`` rows; truncated to what was filled."""

    def __init__(self, n: int, n_active: int = 3, task_dim: int = 3) -> None:
        self.n = n
        self.k = 0
        width = {"X": task_dim, "X_ref": task_dim}
        self.a: dict[str, np.ndarray] = {
            k: np.full((n, width.get(k, n_active)), np.nan)
            for k in _ARRAYS
            if k not in ("t", "residual")
        }
        self.a["t"] = np.full(n, np.nan)
        self.a["residual"] = np.full(n, np.nan)
        self.signals: dict[str, np.ndarray] = {}

    def signal(self, name: str, value: np.ndarray) -> None:
        arr = self.signals.get(name)
        if arr is None:
            value = np.asarray(value, dtype=float)
            arr = self.signals[name] = np.full((self.n, *value.shape), np.nan)
        arr[self.k] = value

    def result(self, meta: dict[str, Any], status: str, message: str) -> SimResult:
        k = self.k
        arrays = {name: v[:k].copy() for name, v in self.a.items()}
        return SimResult(
            **arrays,
            signals={name: v[:k].copy() for name, v in self.signals.items()},
            meta=meta,
            status=status,
            message=message,
        )


def simulate(
    plant: Plant,
    controller: Controller,
    reference: JointReference | Trajectory | None,
    duration: float,
    X0: object = None,
    Xdot0: object = None,
    sim_dt: float | None = None,
    *,
    progress: bool | None = None,
    meta: dict[str, Any] | None = None,
) -> SimResult:
    """Run ``controller`` on ``plant`` for ``duration`` seconds.

    Args:
        plant: The closed-chain plant (its own, true robot).
        controller: Sampled every ``controller.dt``; torque held in between.
        reference: A :class:`JointReference`, or a task-space trajectory (an
            object with ``position/velocity/acceleration`` or a callable ``t ->
            X``; then mapped to joints with the controller's ``robot`` if it
            has one, else the plant's), or ``None`` for open loop. The whole
            path is checked for reachability and singularity margins before
            the run. The plant starts in the reference's working mode.
        duration: Run length [s]; ``round(duration / dt)`` periods.
        X0: Initial task pose (default: the reference's pose at ``t = 0``);
            the plant starts assembled there.
        Xdot0: Initial task velocity (default: at rest).
        sim_dt: Plant step [s]; must divide ``controller.dt`` (default: equal).
        progress: Show a progress bar (tqdm) on runs longer than a second;
            ``None``: when stderr is a terminal.
        meta: Extra entries for :attr:`SimResult.meta`.

    Returns:
        The record. A Ctrl-C returns what was computed, with status
        ``"interrupted"``.

    Raises:
        ReferencePathError: The reference leaves the workspace.
        InvalidInputError: ``reference=None`` for a controller that needs one
            (:attr:`planar_pm.Controller.needs_reference`: CTC, SCTC, ASCTC),
            or a bad plant, controller or ``meta``.
        SimulationError: Anything that stopped the run once it had started
            (it diverged, the plant came apart, the controller raised its own
            exception, which is the ``__cause__``); its ``result`` holds what
            was computed up to there, with status ``"failed"``.
    """
    run = _prepare(plant, controller, reference, duration, X0, Xdot0, sim_dt, progress, meta)
    return _execute(run)


@dataclass
class _Run:
    """A run set up by :func:`_prepare`: what :func:`_execute` needs."""

    plant: Plant
    controller: Controller
    table: Any
    info: dict[str, Any]
    n: int
    sub: int
    h: float
    dt: float
    times: np.ndarray
    progress: bool | None
    rec: _Recorder = field(init=False)

    def __post_init__(self) -> None:
        robot = self.plant.robot
        self.rec = _Recorder(self.n + 1, robot.n_active, robot.task_dim)


def _prepare(
    plant: Plant,
    controller: Controller,
    reference: JointReference | Trajectory | None,
    duration: float,
    X0: object,
    Xdot0: object,
    sim_dt: float | None,
    progress: bool | None,
    meta: dict[str, Any] | None,
    memo: dict[Any, Any] | None = None,
) -> _Run:
    """:func:`simulate`'s checks and set-up: the reference table, the start, the record's header.

    ``memo`` (:func:`simulate_many`'s): the reference tables and path checks
    already made in this batch, by :func:`_table_key`; a run whose reference
    is one of them takes it (the same numbers: the same robot object, the
    same path, the same grid).
    """
    if not isinstance(plant, Plant):
        raise InvalidInputError("plant", plant, "expected a planar_pm.Plant")
    if not isinstance(controller, Controller):
        raise InvalidInputError("controller", controller, "expected a planar_pm.Controller")
    dt = controller.dt
    robot = plant.robot
    duration = positive_parameter("duration", duration, what="the run's duration [s]")
    h = dt if sim_dt is None else float(sim_dt)
    sub = int(round(dt / h)) if h > 0 else 0
    if sub < 1 or abs(sub * h - dt) > 1e-9 * dt:
        raise InvalidParametersError("sim_dt", sim_dt, f"must divide the controller period {dt}")
    periods = duration / dt  # finite numbers, but their ratio may overflow (1e308 / 1e-3)
    if not math.isfinite(periods) or periods > MAX_PERIODS + 0.5:
        raise InvalidParametersError(
            "duration",
            duration,
            f"{periods:.3g} controller periods of {dt} s is more than {MAX_PERIODS}: split the run",
        )
    n = int(round(periods))
    if n < 1:
        raise InvalidParametersError(
            "duration", duration, f"shorter than one controller period ({dt} s): nothing to run"
        )
    if meta is not None and not isinstance(meta, dict):
        raise InvalidInputError("meta", meta, "expected a dict of extra record entries")
    times = dt * np.arange(n + 1)

    table = None
    modes = None
    path_check: dict[str, Any] | None = None
    if reference is not None:
        if not isinstance(reference, JointReference):
            ref_robot = getattr(controller, "robot", robot)
            reference = JointReference(ref_robot, reference)
        modes = reference.modes
        key = _table_key(reference, n, dt) if memo is not None else None
        if key is not None and key in memo:  # type: ignore[operator]
            table, path_check = memo[key]  # type: ignore[index]
            path_check = copy.deepcopy(path_check)
        else:
            if type(reference).tabulate is JointReference.tabulate:  # the pass's samples too
                table = reference.tabulate(times, check=True, path_stride=_path_stride(len(times)))
            else:  # a subclass's own tabulation (its own signature)
                table = reference.tabulate(times, check=True)
            path_check = _path_check(reference.robot, times, table, modes)
            if key is not None:
                memo[key] = (table, copy.deepcopy(path_check))  # type: ignore[index]
        if X0 is None:
            X0 = table.X[0]
    elif getattr(controller, "needs_reference", False):
        raise InvalidInputError(
            "reference", reference, f"{controller.name} tracks a reference: give a trajectory"
        )
    if X0 is None:
        raise InvalidParametersError("X0", X0, "give an initial pose for an open-loop run")
    plant.reset(as_vector(X0, robot.task_dim, "X0"), Xdot0, modes)
    controller.reset()
    controller.initialize(plant.q.copy())
    info: dict[str, Any] = {
        "controller": controller.name,
        "dt": dt,
        "sim_dt": h,
        "duration": n * dt,
        "X0": [float(x) for x in np.asarray(X0, dtype=float)],
        "path_check": path_check,
        "friction": {
            "coulomb": plant.friction.coulomb,
            "viscous": plant.friction.viscous,
            "smoothing": plant.friction.smoothing,
        },
        "frictions": [
            {"coulomb": f.coulomb, "viscous": f.viscous, "smoothing": f.smoothing}
            for f in plant.frictions
        ],
        "robot": json.loads(json.dumps(robot.spec())),
        "controller_settings": _jsonable(controller.settings()),
        "plant": _jsonable(
            {
                "torque_limit": plant.torque_limit,
                "baumgarte": plant.baumgarte,
                "project_tol": plant.project_tol,
                "residual_tol": plant.residual_tol,
                "disturbance": _describe(plant.disturbance),
            }
        ),
        "reference": _describe(reference.trajectory) if reference is not None else None,
        "modes": _jsonable(modes),
        "robot_kind": robot.kind,
        "task_coordinates": list(robot.task_coordinates),
        "actuated_joints": list(robot.active_joints),
        "actuated_units": list(robot.actuated_units),
        "effort_units": list(robot.effort_units),
    }
    if hasattr(robot, "params") and hasattr(robot.params, "mp"):
        info["plant_mp"] = robot.params.mp
    info.update(meta or {})

    return _Run(plant, controller, table, info, n, sub, h, dt, times, progress)


def _bad_effort(tau: object, n_a: int, t: float) -> SimulationError:
    """The error of a controller's step that returned ``tau``, not ``n_a`` finite efforts."""
    return SimulationError(
        f"controller returned {tau!r} at t = {t:.6g} s: expected {n_a} finite efforts, "
        f"shape ({n_a},)",
        t=t,
    )


def _table_key(reference: JointReference, n: int, dt: float) -> Any:
    """What a reference table depends on, or ``None`` where a path is not known to be the same.

    The robot object itself (its kinematics), the working mode, the grid,
    and the trajectory: the same object, or an equal one of a frozen
    dataclass (the shipped trajectories; value equality is what defines
    them).
    """
    tr = reference.trajectory
    if dataclasses.is_dataclass(tr) and getattr(type(tr), "__dataclass_params__").frozen:
        try:
            hash(tr)
        except TypeError:
            return None
        path: Any = (type(tr), tr)
    else:
        path = ("object", id(tr))
    try:
        modes = repr(reference.modes)
    except Exception:  # pragma: no cover - a kind's mode object without a repr
        return None
    return (id(reference.robot), path, modes, n, float(dt))


def _execute(run: _Run) -> SimResult:
    """:func:`simulate`'s loop on a prepared run: in C++ with a built-in law, else its steps."""
    plant, controller, table, info = run.plant, run.controller, run.table, run.info
    n, sub, h, dt, times, rec = run.n, run.sub, run.h, run.dt, run.times, run.rec
    robot = plant.robot
    n_a = robot.n_active
    a = rec.a
    bar = _progress(run.progress, n)
    start = time.perf_counter()
    status, message = "completed", ""
    stepper = _compiled_loop(plant)
    law = controller._compiled_law(table) if stepper is not None else None
    info["loop"] = "compiled law" if law is not None else ("compiled" if stepper else "python")
    try:
        if law is not None:  # the whole loop in C++: plant, law, hold, record
            bound = _BoundLaw(stepper, law, run, bar)
            try:
                code = bound.loop.run()
            finally:
                bound.finish()
            bound.check(code)
        elif stepper is not None:  # the same loop in C++ around the Python controller
            _run_compiled(stepper, plant, controller, table, rec, n, sub, h, times, bar)
        for k in range(n + 1) if stepper is None else ():
            t = float(times[k])
            q_a, qd_a = plant.measure()
            X = plant.pose()  # the true pose at the measurement
            ref = table.sample(k) if table is not None else None
            tau = np.asarray(controller.step(t, q_a, qd_a, ref), dtype=float)
            if tau.shape != (n_a,) or not math.isfinite(sum(tau.tolist())):
                raise _bad_effort(tau, n_a, t)
            rec.k = k
            a["t"][k] = t
            a["q_a"][k] = q_a
            a["qd_a"][k] = qd_a
            a["X"][k] = X
            a["tau"][k] = tau
            a["tau_applied"][k] = plant.applied_torque(tau)
            a["residual"][k] = plant.last_residual
            if ref is not None:
                a["q_ref"][k], a["qd_ref"][k], a["qdd_ref"][k] = ref.q, ref.qd, ref.qdd
                a["X_ref"][k] = ref.X
            for name, value in controller.signals().items():
                rec.signal(name, value)
            rec.k = k + 1
            if k < n:
                for _ in range(sub):
                    plant.step(tau, h)
            if bar is not None and k and k % 100 == 0:
                bar.update(100)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t = {rec.k * dt:.6g} s"
    except Exception as exc:  # a user's controller may raise anything: keep the run
        info["wall_time"] = time.perf_counter() - start
        info["projections"] = plant.projections
        what = str(exc) if isinstance(exc, PlanarPMError) else f"{type(exc).__name__}: {exc}"
        result = rec.result(info, "failed", what)
        raise SimulationError(
            f"simulation stopped at t = {rec.k * dt:.6g} s: {what}", result=result, t=rec.k * dt
        ) from exc
    finally:
        if bar is not None:
            bar.close()
    info["wall_time"] = time.perf_counter() - start
    info["projections"] = plant.projections
    return rec.result(info, status, message)


#: The keys of a run of :func:`planar_pm.simulate_many`: :func:`planar_pm.simulate`'s arguments.
RUN_KEYS = ("plant", "controller", "reference", "duration", "X0", "Xdot0", "sim_dt", "meta")


def simulate_many(runs: Sequence[Mapping[str, Any]], *, threads: int = 0) -> list[SimResult]:
    """Run many independent simulations at once, the built-in controllers' in C++ threads.

    Each run is what :func:`simulate` would do with the same arguments, and
    its record equals :func:`simulate`'s (the tests hold them equal). The
    runs whose controller is a built-in one (CTC, SCTC, ASCTC, LQR,
    Slotine-Li) on a compiled plant run on ``threads`` threads with the GIL
    released (``csrc/closed_loop.hpp``); the others run one after another on
    the calling thread, as :func:`simulate` runs them.

    Args:
        runs: One mapping per run with :func:`simulate`'s arguments by name
            (:data:`planar_pm.sim.simulation.RUN_KEYS`: ``plant``, ``controller`` and ``duration``
            required, ``reference``, ``X0``, ``Xdot0``, ``sim_dt``, ``meta``
            optional). The runs share nothing: each has its own plant and
            controller objects.
        threads: Threads for the compiled runs (``0``: one per core).

    Returns:
        One :class:`SimResult` per run, in order. A run that stops early (it
        diverged, the plant came apart, its controller raised) gives its
        partial record with status ``"failed"`` and the reason as its
        message, rather than an exception; a Ctrl-C stops every run and
        returns what was computed (status ``"interrupted"``; the runs not
        started have no rows). Each record's ``meta["wall_time"]`` is the
        batch's wall time shared equally among its compiled runs.

    Raises:
        InvalidInputError: A run that is not a mapping of those keys, a
            missing key, or two runs sharing a plant or a controller.
        ReferencePathError: A run's reference leaves the workspace (as
            :func:`simulate`, before any run starts).
    """
    if isinstance(runs, Mapping) or not isinstance(runs, Sequence):
        raise InvalidInputError("runs", runs, "expected a sequence of mappings, one per run")
    threads = _threads(threads)
    seen: dict[int, int] = {}
    prepared = []
    memo: dict[Any, Any] = {}  # the batch's reference tables: runs on one path share one
    for i, spec in enumerate(runs):
        if not isinstance(spec, Mapping):
            raise InvalidInputError(
                f"runs[{i}]", spec, "expected a mapping of simulate's arguments"
            )
        unknown = sorted(set(spec) - set(RUN_KEYS))
        missing = [k for k in ("plant", "controller", "duration") if k not in spec]
        if unknown or missing:
            what = f"unknown keys {unknown}" if unknown else f"missing {missing}"
            raise InvalidInputError(f"runs[{i}]", dict(spec), f"{what}; the keys are {RUN_KEYS}")
        for key in ("plant", "controller"):
            j = seen.setdefault(id(spec[key]), i)
            if j != i:
                raise InvalidInputError(
                    f"runs[{i}]", spec[key], f"its {key} is also run {j}'s: give each run its own"
                )
        prepared.append(
            _prepare(
                spec["plant"],
                spec["controller"],
                spec.get("reference"),
                spec["duration"],
                spec.get("X0"),
                spec.get("Xdot0"),
                spec.get("sim_dt"),
                False,
                spec.get("meta"),
                memo,
            )
        )
    return _execute_many(prepared, threads)


def _threads(threads: object) -> int:
    """A thread count: an int >= 0 (0: one per core)."""
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 0:
        raise InvalidParametersError("threads", threads, "expected an integer >= 0 (0: every core)")
    return int(threads)


def _execute_many(prepared: list[_Run], threads: int) -> list[SimResult]:
    """:func:`simulate_many`'s runs: the compiled ones on threads, then the others in turn."""
    from planar_pm.core import compiled

    results: list[SimResult | None] = [None] * len(prepared)
    bound: dict[int, _BoundLaw] = {}
    for i, run in enumerate(prepared):
        stepper = _compiled_loop(run.plant)
        law = run.controller._compiled_law(run.table) if stepper is not None else None
        if law is not None:
            run.info["loop"] = "compiled law"
            bound[i] = _BoundLaw(stepper, law, run, None)
    start = time.perf_counter()
    interrupted = False
    try:
        if bound:
            compiled.run_many([b.loop for b in bound.values()], threads)
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - start
    width = min(threads or (os.cpu_count() or 1), len(bound)) if bound else 1
    for i, b in bound.items():
        b.finish()
        run = b.run
        run.info["wall_time"] = wall * width / len(bound)
        run.info["projections"] = run.plant.projections
        code = b.loop.status
        if code == 0:
            results[i] = run.rec.result(run.info, "completed", "")
        elif code in (3, -1):
            at = f"interrupted at t = {run.rec.k * run.dt:.6g} s"
            results[i] = run.rec.result(run.info, "interrupted", at)
        else:
            try:
                b.check(code)
            except Exception as exc:  # a controller's own exception, as in simulate
                what = (
                    str(exc) if isinstance(exc, PlanarPMError) else f"{type(exc).__name__}: {exc}"
                )
                results[i] = run.rec.result(run.info, "failed", what)
            else:
                results[i] = run.rec.result(run.info, "completed", "")
    for i, run in enumerate(prepared):
        if i in bound:
            continue
        if interrupted:
            results[i] = run.rec.result(run.info, "interrupted", "interrupted before it started")
            continue
        try:
            results[i] = _execute(run)
        except SimulationError as exc:
            results[i] = exc.result if isinstance(exc.result, SimResult) else None
        interrupted = results[i] is not None and results[i].status == "interrupted"  # type: ignore[union-attr]
    return results  # type: ignore[return-value]


def _compiled_loop(plant: Plant) -> Any:
    """The plant's compiled stepper when the loop can run in C++, else ``None``.

    It can when the plant's step is the compiled one and a subclass changes
    none of what the loop calls (a sensor model in ``measure``, another
    ``step``): then the Python loop below runs, with the same numbers.
    """
    stepper = plant._fast_stepper()
    if stepper is None:
        return None
    cls, own = type(plant), vars(plant)
    for name in (
        "step",
        "measure",
        "applied_torque",
        "pose",
        "residual",
        "_project",
        "acceleration",
    ):
        if getattr(cls, name) is not getattr(Plant, name) or name in own:
            return None  # a subclass's or the instance's own: the Python loop calls it
    return stepper


def _run_compiled(
    stepper: Any,
    plant: Plant,
    controller: Controller,
    table: Any,
    rec: _Recorder,
    n: int,
    sub: int,
    h: float,
    times: np.ndarray,
    bar: Any,
) -> None:
    """:func:`simulate`'s loop with the plant, its checks and the record in C++.

    Row ``k`` as in the Python loop: the measured state, the controller's
    effort (Python, through ``period``), the applied effort and the residual
    after the last step; then ``sub`` RK4 steps, each checked (projection
    above ``project_tol``, through ``project``; an error above
    ``residual_tol``). The task poses and the reference columns are filled
    afterwards from the recorded configurations and the table, for every
    complete row, also when the run stops early. The residual is the frames'
    (planar_pm.core.closure), which for the 3-RRR differs from its closed
    form by rounding only.
    """
    robot = plant.robot
    a = rec.a
    n_a = robot.n_active
    QA, QDA, TAU, TAUAP, RES = a["q_a"], a["qd_a"], a["tau"], a["tau_applied"], a["residual"]
    Q = np.empty((n + 1, robot.nq))
    q, v = plant.q.copy(), plant.v.copy()  # the plant's state, updated in place by the loop
    progress = np.array([0.0, plant.t])
    tl = times.tolist()
    step, signals = controller.step, controller.signals
    sample = table.sample if table is not None else None

    def period(k: int) -> None:
        t = tl[k]
        # the plant as the Python loop leaves it for the controller: its own arrays
        # of this state, its time, the last step's effort, the pose to recompute
        qk, vk = q.copy(), v.copy()
        plant.q, plant.v, plant.t = qk, vk, float(progress[1])
        plant._pose_of = None
        if k:
            plant.last_applied = TAUAP[min(k, n) - 1].copy()
        ref = sample(k) if sample is not None else None
        tau = np.asarray(step(t, QA[k].copy(), QDA[k].copy(), ref), dtype=float)
        if tau.shape != (n_a,) or not math.isfinite(sum(tau.tolist())):
            raise _bad_effort(tau, n_a, t)
        if plant.q is not qk or plant.v is not vk:  # the controller moved the plant
            q[:] = plant.q
            v[:] = plant.v
        TAU[k] = tau
        rec.k = k
        for name, value in signals().items():
            rec.signal(name, value)
        if bar is not None and k and k % 100 == 0:
            bar.update(100)

    def project() -> None:
        plant.q, plant.v, plant.t = q.copy(), v.copy(), float(progress[1])
        plant._project()
        plant.projections += 1
        q[:] = plant.q
        v[:] = plant.v

    limit = plant.torque_limit if plant.torque_limit is not None else np.zeros(0)
    status, res_now = 0, 0.0
    try:
        status, _, _ = stepper.run(
            period, project, n, sub, h, q, v, progress, Q, QA, QDA, TAU, TAUAP, RES,
            limit, plant.project_tol, plant.residual_tol, plant.last_residual,
        )  # fmt: skip
    finally:
        k = rec.k = int(progress[0])
        plant.q, plant.v, plant.t = q, v, float(progress[1])
        a["t"][:k] = times[:k]
        a["X"][:k] = robot._task_poses(Q[:k], plant._rdata)
        if table is not None:
            a["q_ref"][:k], a["qd_ref"][:k], a["qdd_ref"][:k] = (
                table.q[:k],
                table.qd[:k],
                table.qdd[:k],
            )
            a["X_ref"][:k] = table.X[:k]
        if min(k, n):  # the effort of the last row that stepped (row n does not)
            plant.last_applied = TAUAP[min(k, n) - 1].copy()
        res_now = plant.residual()  # and the plant's pose
        if status == 0:
            plant.last_residual = float(stepper.residual(q))  # as the compiled step's
    if status == 1:
        t = plant.t + h
        raise SimulationError(f"non-finite plant state at t = {t:.6g} s", t=t)
    if status == 2:  # the plant's own residual in the message, as the Python loop's
        raise SimulationError(
            f"loop-closure residual {res_now:.3g} m exceeds {plant.residual_tol:.3g} m "
            f"at t = {plant.t:.6g} s",
            t=plant.t,
        )


class _BoundLaw:
    """A run's compiled closed loop (``csrc/closed_loop.hpp``) bound to its record.

    Row ``k`` as in :func:`_run_compiled`, with the law's effort and signals
    computed in C++ as well; a period the law cannot compute (the nominal
    model does not assemble, a singularity) goes to the Python controller
    (``fallback``), which raises the library's error with every detail, or
    computes it (then the loop goes on in C++). After the run (or its stop)
    the controller takes the law's state, so it is left as its own steps
    would have left it.
    """

    def __init__(self, stepper: Any, law: Any, run: _Run, bar: Any) -> None:
        from planar_pm.core import compiled

        plant, controller, table, rec, n = run.plant, run.controller, run.table, run.rec, run.n
        robot = plant.robot
        n_a = robot.n_active
        a = rec.a
        self.run, self.law, self.bar = run, law, bar
        self.Q = np.empty((n + 1, robot.nq))
        self.q, self.v = plant.q.copy(), plant.v.copy()  # the plant's state, updated in place
        self.progress = np.array([0.0, plant.t])
        sizes = [int(np.prod(shape)) for _, shape in law.signals]
        self.SIG = np.full((n + 1, sum(sizes)), np.nan)
        self.layout = []
        c = 0
        for (name, shape), size in zip(law.signals, sizes):
            self.layout.append((name, shape, c, c + size))
            c += size
        # every array the loop writes or reads stays referenced here until the run ends
        if table is not None:
            self.REF = np.hstack((table.q, table.qd, table.qdd))
        else:
            self.REF = np.empty((0, 3 * n_a))
        self.loop = compiled.closed_loop(stepper, law.chain, law.kind, law.params)
        self.loop.set_state(law.state)
        tl = run.times.tolist()
        TAU, QA, QDA = a["tau"], a["q_a"], a["qd_a"]
        q, v, progress, SIG = self.q, self.v, self.progress, self.SIG

        self.error: BaseException | None = None  # what a Python callback raised

        def fallback(k: int) -> None:
            try:
                step(k)
            except BaseException as exc:
                self.error = exc
                raise

        def step(k: int) -> None:
            controller._load_law_state(self.loop.state(), law, k - 1)
            t = tl[k]
            plant.q, plant.v, plant.t = q.copy(), v.copy(), float(progress[1])
            plant._pose_of = None
            ref = table.sample(k) if table is not None else None
            tau = np.asarray(controller.step(t, QA[k].copy(), QDA[k].copy(), ref), dtype=float)
            if tau.shape != (n_a,) or not math.isfinite(sum(tau.tolist())):
                raise _bad_effort(tau, n_a, t)
            TAU[k] = tau
            values = controller.signals()
            for name, _, c0, c1 in self.layout:
                SIG[k, c0:c1] = np.asarray(values[name], dtype=float).reshape(-1)
            self.loop.set_state(controller._law_state())  # type: ignore[attr-defined]

        def project() -> None:
            plant.q, plant.v, plant.t = q.copy(), v.copy(), float(progress[1])
            try:
                plant._project()
            except BaseException as exc:
                self.error = exc
                raise
            plant.projections += 1
            q[:] = plant.q
            v[:] = plant.v

        self.ticked: int = 0

        def tick(k: int) -> None:
            bar.update(k - self.ticked)
            self.ticked = k

        limit = plant.torque_limit if plant.torque_limit is not None else np.zeros(0)
        self.loop.bind(
            n, run.sub, run.h, q, v, progress, self.Q, QA, QDA, TAU, a["tau_applied"],
            a["residual"], self.REF, SIG, limit, plant.project_tol, plant.residual_tol,
            plant.last_residual, fallback, project, tick if bar is not None else None,
        )  # fmt: skip

    def finish(self) -> None:
        """The record's rows so far, the plant's and the controller's state after them."""
        run, law = self.run, self.law
        plant, controller, table, rec = run.plant, run.controller, run.table, run.rec
        robot = plant.robot
        a = rec.a
        self.loop.release()  # the callbacks (they refer to this object: no cycle through C++)
        plant.projections += self.loop.projections  # those in C++ (the others counted already)
        k = rec.k = int(self.progress[0])
        controller._load_law_state(self.loop.state(), law, k - 1)
        for name, shape, c0, c1 in self.layout if k else ():  # as recorded from row 0 on
            rec.signals[name] = self.SIG[:, c0:c1].reshape(run.n + 1, *shape)
        plant.q, plant.v, plant.t = self.q, self.v, float(self.progress[1])
        a["t"][:k] = run.times[:k]
        a["X"][:k] = robot._task_poses(self.Q[:k], plant._rdata)
        if table is not None:
            a["q_ref"][:k], a["qd_ref"][:k], a["qdd_ref"][:k] = (
                table.q[:k],
                table.qd[:k],
                table.qdd[:k],
            )
            a["X_ref"][:k] = table.X[:k]
        if min(k, run.n):  # the effort of the last row that stepped (row n does not)
            plant.last_applied = a["tau_applied"][min(k, run.n) - 1].copy()
        self.res_now = plant.residual()  # and the plant's pose
        if self.loop.status == 0:
            plant.last_residual = float(self.loop.residual)  # as the compiled step's

    def check(self, code: int) -> None:
        """Raise the :class:`planar_pm.SimulationError` of a run's stop (status ``code``)."""
        plant, rec = self.run.plant, self.run.rec
        if code == 1:
            t = plant.t + self.run.h
            raise SimulationError(f"non-finite plant state at t = {t:.6g} s", t=t)
        if code == 2:  # the plant's own residual in the message, as the Python loop's
            raise SimulationError(
                f"loop-closure residual {self.res_now:.3g} m exceeds {plant.residual_tol:.3g} m "
                f"at t = {plant.t:.6g} s",
                t=plant.t,
            )
        if code == 4:
            k = rec.k
            t = float(self.run.times[k])
            tau = rec.a["tau"][k]
            raise _bad_effort(tau, len(tau), t)
        if code == 5 and self.error is not None:  # many runs: a callback's exception, kept
            raise self.error
        if code not in (0, 3, -1):
            raise SimulationError(f"the compiled loop stopped: {self.loop.message}", t=plant.t)


def _jsonable(value: Any) -> Any:
    """``value`` with arrays and tuples as lists, other objects by ``repr`` (for JSON)."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return repr(value)


def _describe(obj: Any) -> Any:
    """A dataclass by its type and fields, anything else by ``repr``."""
    import dataclasses

    if obj is None:
        return None
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"type": type(obj).__name__, **_jsonable(dataclasses.asdict(obj))}
    return repr(obj)


def _progress(progress: bool | None, n: int) -> Any:
    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    from tqdm import tqdm

    return tqdm(total=n, unit="step", delay=1.0, leave=False, file=sys.stderr)


def _path_stride(n: int) -> int:
    """Every how many of ``n`` samples a run's path check looks (at most 501 samples)."""
    return max(1, -(-n // 501))


def _path_check(robot: Any, times: np.ndarray, table: Any, modes: object) -> dict[str, Any]:
    """The reference path's singularity margins and assembly mode (at most 501 samples).

    :meth:`planar_pm.ParallelRobot.check_path` on every :func:`_path_stride`-th
    sample; where the compiled reference pass made the table, on the samples
    it kept (:attr:`planar_pm.ReferenceTable.path_samples`: the same
    configurations, margins exact) without computing them again. The run
    refuses a path out of reach or too near a singularity before this (the
    table's check).
    """
    stride = _path_stride(len(times))
    ps = getattr(table, "path_samples", None)
    if ps is not None:
        k = ps.rows
        chk = maps.path_check_of(robot, times[k], table.X[k], ps.Q, ps.parallel, ps.serial, ps.det)
    else:
        chk = robot.check_path(table.X[::stride], times[::stride], modes)
    par, t_par = chk.worst("parallel")
    ser, t_ser = chk.worst("serial")
    return {
        "ok": chk.ok,
        "stays_in_mode": chk.stays_in_mode,
        "parallel_min": par,
        "parallel_min_t": t_par,
        "serial_min": ser,
        "serial_min_t": t_ser,
        "assembly_mode": chk.start_mode,
        "assembly_modes": chk.n_assembly_modes,
        "samples": len(chk.times),
    }
