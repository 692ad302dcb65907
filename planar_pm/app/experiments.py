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
numbers of a table, :func:`markdown_table` and :func:`write_csv` print them.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planar_pm.control import ASCTC, CTC, SCTC, Controller
from planar_pm.control._computed_torque import ComputedTorque
from planar_pm.errors import InvalidInputError
from planar_pm.robots.rrr3.params import RobotParams
from planar_pm.robots.rrr3.robot import Robot
from planar_pm.sim.friction import Friction
from planar_pm.sim.plant import Plant, StepDisturbance
from planar_pm.sim.simulation import SimResult, simulate
from planar_pm.sim.trajectory import Circle

#: The paper's starting point of the platform, A0 [m].
A0 = (0.528, 0.368)
CONTROLLERS: dict[str, type[ComputedTorque]] = {"ctc": CTC, "sctc": SCTC, "asctc": ASCTC}


@dataclass(frozen=True)
class Preset:
    """Everything that defines one run of the comparison.

    Attributes:
        name: Short name.
        description: One line for tables and figure titles.
        trajectory: The platform reference.
        duration: Run length [s].
        friction: Plant friction at the active joints.
        disturbance: ``d_a(t)`` in the plant, or None.
        plant_params: The true robot.
        model_params: The controllers' nominal robot.
        controller_kwargs: Extra arguments per controller name.
        dt: Controller period [s].
        sim_dt: Plant step [s].
        torque_limit: Plant torque saturation [N m], or None.
        start: Start pose; default ``A0`` at the trajectory's orientation.
    """

    name: str
    description: str
    trajectory: Circle
    duration: float = 20.0
    friction: Friction = field(default_factory=Friction.paper)
    disturbance: Callable[[float], np.ndarray] | None = None
    plant_params: RobotParams = field(default_factory=RobotParams.paper)
    model_params: RobotParams = field(default_factory=RobotParams.paper)
    controller_kwargs: dict[str, dict[str, Any]] = field(default_factory=dict)
    dt: float = 1e-3
    sim_dt: float = 1e-3
    torque_limit: float | None = None
    start: tuple[float, float, float] | None = None

    @property
    def X0(self) -> np.ndarray:
        """Start pose: ``start``, or ``A0`` at the trajectory's orientation."""
        if self.start is not None:
            return np.array(self.start, dtype=float)
        return np.array([A0[0], A0[1], self.trajectory.phi])

    @property
    def period(self) -> float:
        """One lap of the circle [s]."""
        return 2.0 * math.pi / abs(self.trajectory.omega)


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
        plant_params=RobotParams.paper().with_scaled_links(1.2).with_payload(2.0, 0.02),
        controller_kwargs={"asctc": {"mu": 2000.0, "eta": 2000.0}},
    )
    return {p.name: p for p in (paper, authors, model_error)}


def preset(name: str) -> Preset:
    """A preset by name; the error lists the choices."""
    all_presets = presets()
    if name not in all_presets:
        raise InvalidInputError(
            "preset", name, f"unknown preset. Available: {', '.join(all_presets)}"
        )
    return all_presets[name]


def make_controller(name: str, robot: Robot, dt: float, **kwargs: Any) -> Controller:
    """A controller by name (``ctc``, ``sctc``, ``asctc``) on the nominal ``robot``."""
    if name not in CONTROLLERS:
        raise InvalidInputError(
            "controller", name, f"unknown controller. Available: {', '.join(CONTROLLERS)}"
        )
    return CONTROLLERS[name](robot, dt=dt, **kwargs)


def run(
    p: Preset,
    controllers: Sequence[str] = ("ctc", "sctc", "asctc"),
    *,
    progress: bool | None = None,
) -> dict[str, SimResult]:
    """Simulate ``p`` with each controller; results by controller name."""
    model = Robot.from_params(p.model_params)
    true = Robot.from_params(p.plant_params)
    out = {}
    for name in controllers:
        ctl = make_controller(name, model, p.dt, **p.controller_kwargs.get(name, {}))
        plant = Plant(
            true, friction=p.friction, disturbance=p.disturbance, torque_limit=p.torque_limit
        )
        out[name] = simulate(
            plant,
            ctl,
            p.trajectory,
            p.duration,
            X0=p.X0,
            sim_dt=p.sim_dt,
            progress=progress,
            meta={"preset": p.name, "description": p.description, **_kwargs_meta(p, name)},
        )
    return out


def _kwargs_meta(p: Preset, name: str) -> dict[str, Any]:
    kw = p.controller_kwargs.get(name, {})
    return {"controller_kwargs": {k: float(v) for k, v in kw.items()}}


@dataclass(frozen=True)
class Metrics:
    """Error figures of one run over a time window (SI units in the fields).

    Attributes:
        controller: Name.
        window: ``"all"`` or ``"after first period"``.
        joint_rms, joint_max: Per joint (3,) [rad].
        xy_rms, xy_max: ``(x, y)`` platform errors (2,) [m].
        phi_rms, phi_max: Orientation error [rad].
        sync_rms: Synchronization errors (3,) [rad], eq. 33.
        tau_rms: Torques (3,) [N m].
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


def metrics(result: SimResult, t_from: float = 0.0, window: str = "all") -> Metrics:
    """The errors of ``result`` from ``t_from`` on."""
    k = result.t >= t_from - 1e-12

    def rms(a: np.ndarray) -> np.ndarray:
        return np.sqrt(np.mean(a[k] ** 2, axis=0))

    def mx(a: np.ndarray) -> np.ndarray:
        return np.max(np.abs(a[k]), axis=0)

    ex = result.X_error
    return Metrics(
        result.controller,
        window,
        rms(result.e),
        mx(result.e),
        rms(ex[:, :2]),
        mx(ex[:, :2]),
        float(rms(ex[:, 2:3])[0]),
        float(mx(ex[:, 2:3])[0]),
        rms(result.sync),
        rms(result.tau),
    )


def all_metrics(results: dict[str, SimResult], period: float) -> list[Metrics]:
    """Whole run, then after the first period (for runs longer than it), per controller."""
    rows = [metrics(r, 0.0, "all") for r in results.values()]
    rows += [
        metrics(r, period, "after first period")
        for r in results.values()
        if len(r) and r.t[-1] > period
    ]
    return rows


HEADER = [
    "controller",
    "window",
    "joint RMS e1/e2/e3 [mrad]",
    "joint max [mrad]",
    "x, y RMS [mm]",
    "x, y max [mm]",
    "phi RMS [mrad]",
    "sync RMS [mrad]",
]


def _row(m: Metrics) -> list[str]:
    def f(a: np.ndarray, s: float) -> str:
        return " / ".join(f"{s * v:.3f}" for v in np.atleast_1d(a))

    return [
        m.controller.upper(),
        m.window,
        f(m.joint_rms, 1e3),
        f(m.joint_max, 1e3),
        f(m.xy_rms, 1e3),
        f(m.xy_max, 1e3),
        f"{1e3 * m.phi_rms:.3f}",
        f(m.sync_rms, 1e3),
    ]


def markdown_table(rows: list[Metrics]) -> str:
    """The metrics as a markdown table (mrad, mm)."""
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(_row(m)) + " |" for m in rows]
    return "\n".join(lines)


def csv_text(rows: list[Metrics]) -> str:
    """The metrics as CSV, one column per number, SI units."""
    buf = io.StringIO()
    w = csv.writer(buf)
    cols = ["controller", "window"]
    cols += [f"joint{i}_rms_rad" for i in (1, 2, 3)] + [f"joint{i}_max_rad" for i in (1, 2, 3)]
    cols += ["x_rms_m", "y_rms_m", "x_max_m", "y_max_m", "phi_rms_rad", "phi_max_rad"]
    cols += [f"sync{i}_rms_rad" for i in (1, 2, 3)] + [f"tau{i}_rms_Nm" for i in (1, 2, 3)]
    w.writerow(cols)
    for m in rows:
        w.writerow(
            [m.controller, m.window]
            + [f"{v:.9g}" for v in (*m.joint_rms, *m.joint_max, *m.xy_rms, *m.xy_max)]
            + [f"{m.phi_rms:.9g}", f"{m.phi_max:.9g}"]
            + [f"{v:.9g}" for v in (*m.sync_rms, *m.tau_rms)]
        )
    return buf.getvalue()
