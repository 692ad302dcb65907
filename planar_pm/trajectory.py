"""Reference trajectories: task space with analytic derivatives, and joint space.

A task-space trajectory is any object with ``position(t)``, ``velocity(t)``
and ``acceleration(t)`` returning the platform pose ``X = (x_P, y_P, phi)``
and its derivatives [m, m, rad, /s, /s^2] (:class:`Trajectory`). Each method
accepts a time [s] or an array of times (then returns one row per time).

:class:`JointReference` turns one into the active-joint reference of the
controllers: ``q_da`` by inverse kinematics (eq. 5), ``qd_da = J_oz Xdot``
(eq. 12) and ``qdd_da = J_oz Xddot + Jdot_oz Xdot`` (eq. 12 differentiated).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from planar_pm._checks import as_modes, as_vector
from planar_pm.errors import (
    InvalidInputError,
    InvalidParametersError,
    ReferencePathError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from planar_pm.robot import PARALLEL_THRESHOLD, SERIAL_THRESHOLD, Robot


@runtime_checkable
class Trajectory(Protocol):
    """A platform trajectory ``X(t)`` with its first two derivatives."""

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``, (3,) or (N, 3) [m, m, rad]."""
        ...

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)``, (3,) or (N, 3)."""
        ...

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t)``, (3,) or (N, 3)."""
        ...


def _times(t: float | np.ndarray) -> tuple[np.ndarray, bool]:
    arr = np.asarray(t, dtype=float)
    return arr.reshape(-1), arr.ndim == 0


def _out(cols: list[np.ndarray], scalar: bool) -> np.ndarray:
    out = np.stack(cols, axis=-1)
    return out[0] if scalar else out


@dataclass(frozen=True)
class Circle:
    """A circle at constant orientation (the paper's eq. 62).

    ``x = cx + r cos(omega t + phase)``, ``y = cy + r sin(omega t + phase)``,
    ``phi`` constant.

    Attributes:
        center: ``(cx, cy)`` [m].
        radius: ``r`` [m], > 0.
        omega: Angular rate [rad/s].
        phi: Platform orientation [rad].
        phase: Angle at ``t = 0`` [rad].
    """

    center: tuple[float, float] = (0.49, 0.37)
    radius: float = 0.03
    omega: float = math.pi / 3.0
    phi: float = math.pi / 2.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        """Validate."""
        c = np.asarray(self.center, dtype=float)
        if c.shape != (2,) or not np.isfinite(c).all():
            raise InvalidParametersError("center", self.center, "expected a finite (x, y)")
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise InvalidParametersError("radius", self.radius, "must be > 0 and finite")
        for name in ("omega", "phi", "phase"):
            if not math.isfinite(getattr(self, name)):
                raise InvalidParametersError(name, getattr(self, name), "must be finite")

    @classmethod
    def paper(cls) -> Circle:
        """Eq. 62: centre (0.49, 0.37) m, radius 0.03 m, omega pi/3 rad/s, phi pi/2."""
        return cls()

    @classmethod
    def authors(cls) -> Circle:
        """The authors' model (paper-notes.md): as eq. 62 with ``phi = pi/12``."""
        return cls(phi=math.pi / 12.0)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``."""
        ts, scalar = _times(t)
        a = self.omega * ts + self.phase
        return _out(
            [
                self.center[0] + self.radius * np.cos(a),
                self.center[1] + self.radius * np.sin(a),
                np.full_like(ts, self.phi),
            ],
            scalar,
        )

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)``."""
        ts, scalar = _times(t)
        a = self.omega * ts + self.phase
        rw = self.radius * self.omega
        return _out([-rw * np.sin(a), rw * np.cos(a), np.zeros_like(ts)], scalar)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t)``."""
        ts, scalar = _times(t)
        a = self.omega * ts + self.phase
        rw2 = self.radius * self.omega**2
        return _out([-rw2 * np.cos(a), -rw2 * np.sin(a), np.zeros_like(ts)], scalar)


def _pose_pair(start: object, end: object, duration: float) -> tuple[np.ndarray, np.ndarray]:
    a, b = as_vector(start, 3, "start"), as_vector(end, 3, "end")
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidParametersError("duration", duration, "must be > 0 and finite")
    return a, b


@dataclass(frozen=True)
class _Move:
    """A move from ``start`` to ``end`` in ``duration`` seconds from ``t0``."""

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    duration: float
    t0: float = 0.0

    def __post_init__(self) -> None:
        """Validate."""
        _pose_pair(self.start, self.end, self.duration)


@dataclass(frozen=True)
class Line(_Move):
    """A straight line at constant velocity from ``start`` to ``end``, then rest.

    The velocity jumps at ``t0`` and ``t0 + duration`` (the acceleration is
    zero everywhere else); use :class:`Quintic` for a smooth move.

    Attributes:
        start: Pose at ``t <= t0`` (3,).
        end: Pose at ``t >= t0 + duration`` (3,).
        duration: Travel time [s], > 0.
        t0: Start time [s].
    """

    def _s(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        ts, scalar = _times(t)
        return np.clip((ts - self.t0) / self.duration, 0.0, 1.0), ts, scalar

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``."""
        s, _, scalar = self._s(t)
        a, b = np.array(self.start), np.array(self.end)
        out = a + s[:, None] * (b - a)
        return out[0] if scalar else out

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)`` (constant while moving)."""
        _, ts, scalar = self._s(t)
        moving = ((ts >= self.t0) & (ts < self.t0 + self.duration)).astype(float)
        rate = (np.array(self.end) - np.array(self.start)) / self.duration
        out = moving[:, None] * rate
        return out[0] if scalar else out

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t) = 0``."""
        ts, scalar = _times(t)
        out = np.zeros((ts.size, 3))
        return out[0] if scalar else out


@dataclass(frozen=True)
class Quintic(_Move):
    """A point-to-point move with a quintic time law (rest to rest).

    ``X = start + (end - start) s(tau)``, ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``,
    ``tau = (t - t0) / duration`` clipped to [0, 1]: zero velocity and
    acceleration at both ends.

    Attributes:
        start: Pose at ``t <= t0`` (3,).
        end: Pose at ``t >= t0 + duration`` (3,).
        duration: Move time [s], > 0.
        t0: Start time [s].
    """

    def _law(self, t: float | np.ndarray, order: int) -> tuple[np.ndarray, bool]:
        ts, scalar = _times(t)
        tau = np.clip((ts - self.t0) / self.duration, 0.0, 1.0)
        T = self.duration
        if order == 0:
            s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        elif order == 1:
            s = 30 * tau**2 * (1 - tau) ** 2 / T
        else:
            s = 60 * tau * (1 - tau) * (1 - 2 * tau) / T**2
        d = np.array(self.end) - np.array(self.start)
        out = s[:, None] * d + (np.array(self.start) if order == 0 else 0.0)
        return out, scalar

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``."""
        out, scalar = self._law(t, 0)
        return out[0] if scalar else out

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)``."""
        out, scalar = self._law(t, 1)
        return out[0] if scalar else out

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t)``."""
        out, scalar = self._law(t, 2)
        return out[0] if scalar else out


class ReferenceSample(NamedTuple):
    """The reference at one time: active joints and platform (a named tuple: cheap).

    Attributes:
        t: Time [s].
        q: ``q_da`` (3,) [rad].
        qd: ``qd_da`` (3,) [rad/s].
        qdd: ``qdd_da`` (3,) [rad/s^2].
        X: Platform pose (3,); ``Xd``, ``Xdd`` its derivatives.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    X: np.ndarray
    Xd: np.ndarray
    Xdd: np.ndarray


@dataclass(frozen=True)
class ReferenceTable:
    """A :class:`JointReference` evaluated on a time grid (arrays (N, 3))."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    X: np.ndarray
    Xd: np.ndarray
    Xdd: np.ndarray

    def sample(self, k: int) -> ReferenceSample:
        """Row ``k`` as a :class:`ReferenceSample`."""
        return ReferenceSample(
            float(self.t[k]), self.q[k], self.qd[k], self.qdd[k], self.X[k], self.Xd[k], self.Xdd[k]
        )


class JointReference:
    """The active-joint reference of a task-space trajectory.

    ``ref(t)`` gives a :class:`ReferenceSample`: ``q_da`` by the closed-form
    inverse kinematics (eq. 5), ``qd_da = J_oz Xdot`` (eq. 12), ``qdd_da =
    J_oz Xddot + Jdot_oz Xdot``, all with the kinematics of ``robot`` (the
    controller's nominal model).

    Args:
        robot: Whose kinematics map the trajectory to joints.
        trajectory: Any :class:`Trajectory`.
        modes: Working mode per leg (default: the paper's, eq. 5).
    """

    def __init__(self, robot: Robot, trajectory: Trajectory, modes: object = None) -> None:
        for name in ("position", "velocity", "acceleration"):
            if not callable(getattr(trajectory, name, None)):
                raise InvalidInputError(
                    "trajectory",
                    trajectory,
                    "expected an object with position(t), velocity(t) and acceleration(t)",
                )
        self.robot = robot
        self.trajectory = trajectory
        self.modes = as_modes(modes)

    def __call__(self, t: float) -> ReferenceSample:
        """The reference at time ``t`` [s]."""
        return self.tabulate(np.array([float(t)])).sample(0)

    def tabulate(self, times: np.ndarray, *, check: bool = False) -> ReferenceTable:
        """The reference on a grid of times, vectorised (one IK per row).

        Args:
            times: (N,) [s].
            check: Raise :class:`ReferencePathError` at the first time the path
                is unreachable or too near a singularity (thresholds of
                :meth:`planar_pm.Robot.check_singularity`).
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        tr = self.trajectory
        X = np.atleast_2d(tr.position(times))
        Xd = np.atleast_2d(tr.velocity(times))
        Xdd = np.atleast_2d(tr.acceleration(times))
        model = self.robot.analytic
        q = model.configurations(X, self.modes)
        if check:
            self._check(times, X, q)
        q_a, qd_a, qdd_a = model.joint_motion(q, Xd, Xdd)
        return ReferenceTable(times, q_a, qd_a, qdd_a, X, Xd, Xdd)

    def check(self, duration: float, dt: float = 1e-3, t0: float = 0.0) -> None:
        """Check the path on ``[t0, t0 + duration]`` every ``dt``.

        Raises:
            ReferencePathError: With the first failing time, pose and leg.
        """
        n = int(round(duration / dt))
        self.tabulate(t0 + dt * np.arange(n + 1), check=True)

    def _check(self, times: np.ndarray, X: np.ndarray, q: np.ndarray) -> None:
        robot = self.robot
        bad_rows = np.flatnonzero(np.isnan(q[:, :6]).any(axis=1))
        serial = np.abs(np.sin(q[:, 3:6]))
        with np.errstate(invalid="ignore"):
            parallel = robot.analytic.parallel_measure(q)
            singular = np.flatnonzero(
                (serial.min(axis=1) < SERIAL_THRESHOLD) | (parallel < PARALLEL_THRESHOLD)
            )
        first = min(
            bad_rows[0] if bad_rows.size else len(times),
            singular[0] if singular.size else len(times),
        )
        if first == len(times):
            return
        k = int(first)
        try:
            robot.check_pose(X[k], self.modes)
        except (UnreachablePoseError, SingularConfigurationError) as exc:
            raise ReferencePathError(times[k], X[k], exc) from exc
        raise ReferencePathError(  # pragma: no cover - the two checks agree
            times[k], X[k], SingularConfigurationError("parallel", float(parallel[k]), 0.0)
        )
