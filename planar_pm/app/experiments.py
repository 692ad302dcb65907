"""The paper's experiment (Figures 5-8) as named presets, with metrics.

Three presets:

* ``paper``: the text. The circle of eq. 62 (``phi = pi/2``) for 20 s from
  ``A0 = (0.528, 0.368)`` at rest, friction of eq. 63 (``0.5 sgn + 0.4 qd``,
  exact sign) in the plant, exact model, CTC / SCTC / ASCTC with the paper's
  gains and learning rates.
* ``authors``: the authors' Simulink model (``shared/paper-notes.md``): the
  circle at ``phi = pi/12``, friction ``0.4 sat(qd / 0.01) + 0.5 qd``, a
  0.001 N m step disturbance at 0.5 s.
* ``model_error``: where the adaptive terms matter. The plant's robot carries
  a 2 kg, 0.02 kg m^2 payload on the platform and 20 % heavier links than
  the controllers' model; friction as the text; ASCTC with learning rates
  ``mu = eta = 2000`` (the paper's 0.0015 and 0.01 barely move the weights:
  ``X^T P B`` is of order 1e-4).

:func:`run` simulates one preset, :func:`metrics` reduces the results to the
numbers of a table, :func:`markdown_table` and :func:`csv_text` print them.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planar_pm.control import CONTROLLERS, PAPER_CONTROLLERS, Controller
from planar_pm.errors import InvalidInputError, SimulationError
from planar_pm.robots import DEFAULT_KIND, KINDS, is_paper_kind, kind_class, load_robot
from planar_pm.sim.friction import Friction
from planar_pm.sim.plant import Plant, StepDisturbance
from planar_pm.sim.simulation import SimResult, simulate
from planar_pm.sim.trajectory import Circle

#: The paper's starting point of the platform, A0 [m].
A0 = (0.528, 0.368)


def _paper_params() -> Any:
    """The paper's robot parameters (Table 1): the default kind's defaults."""
    return kind_class(DEFAULT_KIND).params_type.default()


@dataclass(frozen=True)
class Preset:
    """Everything that defines one run of the comparison.

    Attributes:
        name: Short name.
        description: One line for tables and figure titles.
        trajectory: The task reference.
        duration: Run length [s].
        friction: Plant friction at the actuated joints.
        disturbance: ``d_a(t)`` in the plant, or None.
        plant_params: The true robot's parameters (the kind's dataclass;
            ``None``: the kind's default).
        model_params: The controllers' nominal robot's parameters.
        plant_payload: ``(mass, inertia)`` of a payload at the true robot's
            task frame, for robots whose parameters carry none (the
            five-bar, robots from files; :meth:`planar_pm.ParallelRobot.with_payload`),
            or ``None``.
        identify_model: Give the controllers the identified model of the plant
            (:func:`planar_pm.ident.plant.identify_plant`) instead of ``model_params``'.
        controller_kwargs: Extra arguments per controller name.
        dt: Controller period [s].
        sim_dt: Plant step [s].
        torque_limit: Plant torque saturation [N m], or None.
        start: Start pose; default ``A0`` at the trajectory's orientation.
        robot: The robot kind (a name of :data:`planar_pm.robots.KINDS`) or a URDF.
        loops: The loop file of a URDF robot.
    """

    name: str
    description: str
    trajectory: Any
    duration: float = 20.0
    friction: Friction = field(default_factory=Friction.paper)
    disturbance: Callable[[float], np.ndarray] | None = None
    plant_params: Any = field(default_factory=lambda: _paper_params())
    model_params: Any = field(default_factory=lambda: _paper_params())
    plant_payload: tuple[float, float] | None = None
    identify_model: bool = False
    controller_kwargs: dict[str, dict[str, Any]] = field(default_factory=dict)
    dt: float = 1e-3
    sim_dt: float = 1e-3
    torque_limit: float | None = None
    start: tuple[float, ...] | None = None
    robot: str = DEFAULT_KIND
    loops: str | None = None

    @property
    def X0(self) -> np.ndarray:
        """The start pose, ``start`` or a default.

        The default for the 3-RRR is ``A0`` at the trajectory's orientation,
        for any other robot the trajectory's pose at ``t = 0``.
        """
        if self.start is not None:
            return np.array(self.start, dtype=float)
        if is_paper_kind(self.robot) and self.loops is None:
            return np.array([A0[0], A0[1], self.trajectory.phi])
        return np.atleast_1d(np.asarray(self.trajectory.position(0.0), dtype=float))

    @property
    def period(self) -> float:
        """One lap of the circle [s]; the whole run for another path."""
        omega = getattr(self.trajectory, "omega", None)
        if not omega:
            return float(self.duration)
        return 2.0 * math.pi / abs(omega)


def presets() -> dict[str, Preset]:
    """The named presets (see the module docstring)."""
    paper = Preset("paper", "the paper's text: eq. 62, friction eq. 63", Circle.paper())
    authors = Preset(
        "authors",
        "the authors' model: phi = pi/12, smoothed friction, 1 mN m step at 0.5 s",
        Circle.authors(),
        friction=Friction.authors(),
        disturbance=StepDisturbance(0.5, (0.001, 0.001, 0.001)),
    )
    model_error = Preset(
        "model_error",
        "model error: +2 kg payload, links +20 %, friction eq. 63; ASCTC mu = eta = 2000",
        Circle.paper(),
        plant_params=_paper_params().with_scaled_masses(1.2).with_payload(2.0, 0.02),
        controller_kwargs={"asctc": {"mu": 2000.0, "eta": 2000.0}},
    )
    return {p.name: p for p in (paper, authors, model_error)}


#: The names of :func:`presets` (the paper's robot).
PRESETS = ("paper", "authors", "model_error")


def preset(name: str) -> Preset:
    """A preset by name; the error lists the choices.

    Args:
        name: One of :data:`PRESETS`.

    Raises:
        InvalidInputError: An unknown name.
    """
    all_presets = presets()
    if name not in all_presets:
        raise InvalidInputError(
            "preset", name, f"unknown preset. Available: {', '.join(all_presets)}"
        )
    return all_presets[name]


def demo_preset(robot: str, loops: str | None = None) -> Preset:
    """The comparison on a robot's demo path, from its defaults.

    The path, start pose, duration and friction of
    :attr:`planar_pm.ParallelRobot.defaults`; exact model; the three
    controllers with the kind's gains. For the 3-RRR this is the preset
    ``paper`` (the kind's defaults are the paper's). ``robot`` may also be a
    URDF (with ``loops``): its defaults have no path and no friction, so the
    run's configuration must give the trajectory.

    Args:
        robot: A shipped kind (a name of :data:`planar_pm.robots.KINDS`) or
            the path of a URDF.
        loops: The loop file of a URDF (default: the ``.yaml`` beside it).

    Raises:
        InvalidInputError: Not a shipped kind nor a URDF file.
    """
    if is_paper_kind(robot) and loops is None:
        return preset("paper")
    r = load_robot(robot, loops)
    if robot not in KINDS:
        return Preset(
            name="demo",
            description=f"{r.name} ({robot})",
            trajectory=None,
            friction=Friction.none(),
            plant_params=None,
            model_params=None,
            start=None,
            robot=robot,
            loops=loops,
        )
    d = r.defaults
    fc, fv, fs = d.friction
    units = "N" if all(r.prismatic) else "N m"
    return Preset(
        name="demo",
        description=f"{robot}: the kind's demo path, friction {fc:g} {units} + {fv:g} viscous",
        trajectory=d.demo,
        duration=d.demo_duration,
        friction=Friction(fc, fv, fs),
        plant_params=r.params,  # type: ignore[attr-defined]
        model_params=r.params,  # type: ignore[attr-defined]
        start=d.start,
        robot=robot,
    )


def make_controller(name: str, robot: Any, dt: float, **kwargs: Any) -> Controller:
    """A controller by name (``ctc``, ``sctc``, ``asctc``, ``lqr``) on the nominal ``robot``.

    Args:
        name: A key of ``planar_pm.control.CONTROLLERS``.
        robot: The controller's nominal robot.
        dt: Sampling period [s].
        kwargs: The controller's own parameters (``Kp``, ``mu``, ...).

    Raises:
        InvalidInputError: An unknown name.
    """
    if name not in CONTROLLERS:
        raise InvalidInputError(
            "controller", name, f"unknown controller. Available: {', '.join(CONTROLLERS)}"
        )
    return CONTROLLERS[name](robot, dt=dt, **kwargs)  # type: ignore[misc]


def run(
    p: Preset,
    controllers: Sequence[str] = PAPER_CONTROLLERS,
    *,
    progress: bool | None = None,
) -> dict[str, SimResult]:
    """Simulate ``p`` with each controller; results by controller name.

    A run interrupted by Ctrl-C ends the comparison: the results so far are
    returned, the last one with status ``"interrupted"``. A run that fails
    raises its :class:`planar_pm.SimulationError`, with every result so far
    (the failed one's partial record included) as its ``results``.

    Args:
        p: The preset.
        controllers: Controller names, run in this order (default the paper's three).
        progress: Show a progress bar per run (see :func:`planar_pm.simulate`).
    """
    out = {}
    robots = _robots(p)
    for name in controllers:
        args = run_arguments(p, name, robots)
        try:
            out[name] = simulate(**args, progress=progress)
        except SimulationError as exc:
            if isinstance(exc.result, SimResult):
                out[name] = exc.result
            exc.results = out  # type: ignore[attr-defined]
            raise
        if out[name].status == "interrupted":
            break
    return out


def _robots(p: Preset, cache: dict[Any, Any] | None = None) -> tuple[Any, Any]:
    """The controllers' nominal robot and the plant's true robot of a preset.

    Args:
        p: The preset.
        cache: Robots already built, by what defines them (a batch of runs
            shares them: building a robot costs about 10 ms); ``None``: none.
    """
    key = None
    if cache is not None:
        key = (p.robot, p.loops, repr(p.model_params), repr(p.plant_params), p.plant_payload)
        if not p.identify_model and key in cache:
            return cache[key]
    if p.robot in KINDS and p.loops is None:
        model = load_robot(p.robot, params=p.model_params)
        true = load_robot(p.robot, params=p.plant_params)
    else:  # a robot from files: no parameters to perturb
        model, true = load_robot(p.robot, p.loops), load_robot(p.robot, p.loops)
    if p.plant_payload is not None and any(p.plant_payload):
        true = true.with_payload(*p.plant_payload)
    if p.identify_model:  # the controllers get the plant's identified model
        from planar_pm.ident import identify_plant

        plant = Plant(true, friction=p.friction, disturbance=p.disturbance)
        model = identify_plant(model, plant).robot()
    elif cache is not None:
        cache[key] = (model, true)
    return model, true


def run_arguments(p: Preset, name: str, robots: tuple[Any, Any] | None = None) -> dict[str, Any]:
    """:func:`planar_pm.simulate`'s arguments for ``p`` with one controller, by name.

    A new plant and controller (the run's own), the trajectory, duration,
    start, plant step and the record's ``meta``: what :func:`run` simulates,
    and what :func:`planar_pm.simulate_many` takes as one run.

    Args:
        p: The preset.
        name: The controller's name (:func:`make_controller`).
        robots: ``(nominal, true)`` robots of the preset (default built here).
    """
    model, true = robots if robots is not None else _robots(p)
    ctl = make_controller(name, model, p.dt, **p.controller_kwargs.get(name, {}))
    plant = Plant(true, friction=p.friction, disturbance=p.disturbance, torque_limit=p.torque_limit)
    return {
        "plant": plant,
        "controller": ctl,
        "reference": p.trajectory,
        "duration": p.duration,
        "X0": p.X0,
        "sim_dt": p.sim_dt,
        "meta": {
            "preset": p.name,
            "description": p.description,
            "controller_robot": model.spec(),
            **_kwargs_meta(p, name),
        },
    }


def _plain(value: Any) -> Any:
    """A controller parameter as JSON: numbers as floats, lists and tables kept."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    try:
        return float(value)
    except (TypeError, ValueError):
        return repr(value)


def _kwargs_meta(p: Preset, name: str) -> dict[str, Any]:
    kw = p.controller_kwargs.get(name, {})
    return {"controller_kwargs": {k: _plain(v) for k, v in kw.items()}}


@dataclass(frozen=True)
class Metrics:
    """Error figures of one run over a time window (SI units in the fields).

    Attributes:
        controller: Name.
        window: ``"all"`` or ``"after first period"``.
        joint_rms: RMS of the joint errors, per actuated joint (n_a,) [rad or m].
        joint_max: Largest joint error, per actuated joint (n_a,) [rad or m].
        xy_rms: RMS of the ``(x, y)`` task errors (2,) [m].
        xy_max: Largest ``(x, y)`` task errors (2,) [m].
        phi_rms: RMS of the orientation error [rad]; NaN for a task without ``phi``.
        phi_max: Largest orientation error [rad]; NaN for a task without ``phi``.
        sync_rms: RMS of the synchronization errors (eq. 33), (n_a,) [rad or m].
        tau_rms: RMS of the efforts (n_a,) [N m or N].
        joint_units: Unit of each joint (``"rad"`` or ``"m"``).
        effort_units: Unit of each effort (``"N m"`` or ``"N"``).
    """

    controller: str
    window: str
    joint_rms: np.ndarray
    joint_max: np.ndarray
    xy_rms: np.ndarray
    xy_max: np.ndarray
    phi_rms: float
    phi_max: float
    sync_rms: np.ndarray
    tau_rms: np.ndarray
    joint_units: tuple[str, ...] = ("rad", "rad", "rad")
    effort_units: tuple[str, ...] = ("N m", "N m", "N m")


def metrics(result: SimResult, t_from: float = 0.0, window: str = "all") -> Metrics:
    """The errors of ``result`` from ``t_from`` on.

    Args:
        result: The record.
        t_from: Start of the window [s].
        window: The window's name in the tables (:attr:`Metrics.window`).
    """
    k = result.t >= t_from - 1e-12

    def rms(a: np.ndarray) -> np.ndarray:
        return np.sqrt(np.mean(a[k] ** 2, axis=0))

    def mx(a: np.ndarray) -> np.ndarray:
        return np.max(np.abs(a[k]), axis=0)

    ex = result.X_error
    coords = list(result.meta.get("task_coordinates", ["x", "y", "phi"]))
    n = result.q_a.shape[1]
    if "phi" in coords:
        j = coords.index("phi")
        phi_rms, phi_max = float(rms(ex[:, j : j + 1])[0]), float(mx(ex[:, j : j + 1])[0])
    else:
        phi_rms = phi_max = float("nan")
    return Metrics(
        result.controller,
        window,
        rms(result.e),
        mx(result.e),
        rms(ex[:, :2]),
        mx(ex[:, :2]),
        phi_rms,
        phi_max,
        rms(result.sync),
        rms(result.tau),
        tuple(result.meta.get("actuated_units", ["rad"] * n)),
        tuple(result.meta.get("effort_units", ["N m"] * n)),
    )


def all_metrics(results: dict[str, SimResult], period: float) -> list[Metrics]:
    """Whole run, then after the first period (for runs longer than it), per controller.

    Args:
        results: The records by controller name (:func:`run`).
        period: Length of the first period [s] (:attr:`Preset.period`).
    """
    rows = [metrics(r, 0.0, "all") for r in results.values()]
    rows += [
        metrics(r, period, "after first period")
        for r in results.values()
        if len(r) and r.t[-1] > period
    ]
    return rows


_MILLI = {"rad": "mrad", "m": "mm"}


def _joint_unit(rows: list[Metrics]) -> str:
    units = {u for m in rows for u in m.joint_units}
    return " or ".join(_MILLI[u] for u in sorted(units)) if units else "mrad"


def header(rows: list[Metrics]) -> list[str]:
    """The columns of :func:`markdown_table` for ``rows`` (units from the rows).

    Args:
        rows: The metrics, one per run and window (:func:`all_metrics`).
    """
    n = max((len(m.joint_rms) for m in rows), default=3)
    u = _joint_unit(rows)
    names = "/".join(f"e{i + 1}" for i in range(n))
    cols = [
        "controller",
        "window",
        f"joint RMS {names} [{u}]",
        f"joint max [{u}]",
        "x, y RMS [mm]",
        "x, y max [mm]",
    ]
    if any(np.isfinite(m.phi_rms) for m in rows):
        cols.append("phi RMS [mrad]")
    return cols + [f"sync RMS [{u}]"]


#: The columns of the paper's tables (the 3-RRR).
HEADER = header([])


def _row(m: Metrics, with_phi: bool = True) -> list[str]:
    def f(a: np.ndarray, s: float) -> str:
        return " / ".join(f"{s * v:.3f}" for v in np.atleast_1d(a))

    cells = [
        m.controller.upper(),
        m.window,
        f(m.joint_rms, 1e3),
        f(m.joint_max, 1e3),
        f(m.xy_rms, 1e3),
        f(m.xy_max, 1e3),
    ]
    if with_phi:
        cells.append(f"{1e3 * m.phi_rms:.3f}")
    return cells + [f(m.sync_rms, 1e3)]


def markdown_table(rows: list[Metrics]) -> str:
    """The metrics as a markdown table (mrad or mm, as each robot's joints).

    Args:
        rows: The metrics, one per run and window (:func:`all_metrics`).
    """
    cols = header(rows)
    with_phi = "phi RMS [mrad]" in cols
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(_row(m, with_phi)) + " |" for m in rows]
    return "\n".join(lines)


def csv_text(rows: list[Metrics]) -> str:
    """The metrics as CSV, one column per number, SI units in the names.

    The units are the first row's.

    Args:
        rows: The metrics, one per run and window (:func:`all_metrics`).
    """
    buf = io.StringIO()
    w = csv.writer(buf)
    first = rows[0] if rows else None
    n = len(first.joint_rms) if first is not None else 3
    ju = [u for u in first.joint_units] if first is not None else ["rad"] * n
    eu = [u.replace(" ", "") for u in first.effort_units] if first is not None else ["Nm"] * n
    cols = ["controller", "window"]
    cols += [f"joint{i + 1}_rms_{ju[i]}" for i in range(n)]
    cols += [f"joint{i + 1}_max_{ju[i]}" for i in range(n)]
    cols += ["x_rms_m", "y_rms_m", "x_max_m", "y_max_m", "phi_rms_rad", "phi_max_rad"]
    cols += [f"sync{i + 1}_rms_{ju[i]}" for i in range(n)]
    cols += [f"tau{i + 1}_rms_{eu[i]}" for i in range(n)]
    w.writerow(cols)
    for m in rows:
        w.writerow(
            [m.controller, m.window]
            + [f"{v:.9g}" for v in (*m.joint_rms, *m.joint_max, *m.xy_rms, *m.xy_max)]
            + [f"{m.phi_rms:.9g}", f"{m.phi_max:.9g}"]
            + [f"{v:.9g}" for v in (*m.sync_rms, *m.tau_rms)]
        )
    return buf.getvalue()
