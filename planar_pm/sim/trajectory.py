"""Reference trajectories: task space with analytic derivatives, and joint space.

A task-space trajectory is any object with ``position(t)``, ``velocity(t)``
and ``acceleration(t)`` returning the task pose (the robot's task
coordinates: ``(x_P, y_P, phi)`` for a platform, ``(x, y)`` for a point) and
its derivatives (:class:`Trajectory`). Each method accepts a time [s] or an
array of times (then returns one row per time). A plain callable ``t ->
X`` written for a scalar ``t`` works too (:class:`FunctionTrajectory`): the
library differentiates it numerically.

:class:`JointReference` turns one into the actuated-joint reference of the
controllers with the robot's own kinematics
(:meth:`planar_pm.ParallelRobot.joint_motion`): for the 3-RRR ``q_da`` by
inverse kinematics (eq. 5), ``qd_da = J_oz Xdot`` (eq. 12) and ``qdd_da =
J_oz Xddot + Jdot_oz Xdot`` (eq. 12 differentiated); for any robot the same
from its closure and task Jacobians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, NamedTuple, Protocol, runtime_checkable

import numpy as np

from planar_pm._checks import as_number, as_vector, finite_result, positive_parameter
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError, InvalidParametersError

if TYPE_CHECKING:
    from planar_pm.core.motion import PathSamples


@runtime_checkable
class Trajectory(Protocol):
    """A task trajectory ``X(t)`` with its first two derivatives."""

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``, (m,) or (N, m) in the robot's task coordinates (m = task_dim).

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ...

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)``, (m,) or (N, m).

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ...

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t)``, (m,) or (N, m).

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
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
    ``phi`` constant; with ``phi = None`` a circle of a point, ``(x, y)``
    only (a robot whose task is a point, e.g. the five-bar).

    Attributes:
        center: ``(cx, cy)`` [m].
        radius: ``r`` [m], > 0.
        omega: Angular rate [rad/s].
        phi: Platform orientation [rad], or ``None`` for a 2-D task.
        phase: Angle at ``t = 0`` [rad].
    """

    center: tuple[float, float] = (0.49, 0.37)
    radius: float = 0.03
    omega: float = math.pi / 3.0
    phi: float | None = math.pi / 2.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        """Validate."""
        try:
            c = np.asarray(self.center, dtype=float)
        except (TypeError, ValueError):
            c = np.full(1, np.nan)
        if c.shape != (2,) or not np.isfinite(c).all():
            raise InvalidParametersError("center", self.center, "expected a finite (x, y)")
        as_number(self.radius, "radius", minimum=0.0, strict=True)
        for name in ("omega", "phi", "phase"):
            if name == "phi" and self.phi is None:
                continue
            as_number(getattr(self, name), name)

    @classmethod
    def paper(cls) -> Circle:
        """Eq. 62: centre (0.49, 0.37) m, radius 0.03 m, omega pi/3 rad/s, phi pi/2."""
        return cls()

    @classmethod
    def authors(cls) -> Circle:
        """The authors' model (paper-notes.md): as eq. 62 with ``phi = pi/12``."""
        return cls(phi=math.pi / 12.0)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ts, scalar = _times(t)
        a = self.omega * ts + self.phase
        cols = [self.center[0] + self.radius * np.cos(a), self.center[1] + self.radius * np.sin(a)]
        if self.phi is not None:
            cols.append(np.full_like(ts, self.phi))
        return _out(cols, scalar)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ts, scalar = _times(t)
        a = self.omega * ts + self.phase
        rw = self.radius * self.omega
        cols = [-rw * np.sin(a), rw * np.cos(a)]
        return _out(cols + ([np.zeros_like(ts)] if self.phi is not None else []), scalar)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ts, scalar = _times(t)
        a = self.omega * ts + self.phase
        rw2 = self.radius * self.omega**2
        cols = [-rw2 * np.cos(a), -rw2 * np.sin(a)]
        return _out(cols + ([np.zeros_like(ts)] if self.phi is not None else []), scalar)

    def _states(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The three methods' rows at ``ts`` (N,) from one sine and cosine: the same numbers."""
        a = self.omega * ts + self.phase
        c, s = np.cos(a), np.sin(a)
        rw, rw2 = self.radius * self.omega, self.radius * self.omega**2
        X = [self.center[0] + self.radius * c, self.center[1] + self.radius * s]
        Xd, Xdd = [-rw * s, rw * c], [-rw2 * c, -rw2 * s]
        if self.phi is not None:
            X.append(np.full_like(ts, self.phi))
            Xd.append(np.zeros_like(ts))
            Xdd.append(np.zeros_like(ts))
        return np.stack(X, axis=-1), np.stack(Xd, axis=-1), np.stack(Xdd, axis=-1)


def _pose_pair(start: object, end: object, duration: float) -> tuple[np.ndarray, np.ndarray]:
    n = int(np.size(np.asarray(start, dtype=object)))
    if n not in (2, 3):
        raise InvalidParametersError("start", start, "expected a task pose of 2 or 3 numbers")
    a, b = as_vector(start, n, "start"), as_vector(end, n, "end")
    as_number(duration, "duration", minimum=0.0, strict=True)
    return a, b


@dataclass(frozen=True)
class _Move:
    """A move from ``start`` to ``end`` in ``duration`` seconds from ``t0``."""

    start: tuple[float, ...]
    end: tuple[float, ...]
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
        start: Pose at ``t <= t0`` (2 or 3 numbers).
        end: Pose at ``t >= t0 + duration``, as many numbers.
        duration: Travel time [s], > 0.
        t0: Start time [s].
    """

    def _s(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        ts, scalar = _times(t)
        return np.clip((ts - self.t0) / self.duration, 0.0, 1.0), ts, scalar

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        s, _, scalar = self._s(t)
        a, b = np.array(self.start), np.array(self.end)
        out = finite_result(a + s[:, None] * (b - a), "Line.position", start=a, end=b)
        return out[0] if scalar else out

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)`` (constant while moving).

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        _, ts, scalar = self._s(t)
        moving = ((ts >= self.t0) & (ts < self.t0 + self.duration)).astype(float)
        rate = (np.array(self.end) - np.array(self.start)) / self.duration
        out = finite_result(
            moving[:, None] * rate, "Line.velocity", duration=self.duration, end=rate
        )
        return out[0] if scalar else out

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t) = 0``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ts, scalar = _times(t)
        out = np.zeros((ts.size, len(self.start)))
        return out[0] if scalar else out


@dataclass(frozen=True)
class Quintic(_Move):
    """A point-to-point move with a quintic time law (rest to rest).

    ``X = start + (end - start) s(tau)``, ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``,
    ``tau = (t - t0) / duration`` clipped to [0, 1]: zero velocity and
    acceleration at both ends.

    Attributes:
        start: Pose at ``t <= t0`` (2 or 3 numbers).
        end: Pose at ``t >= t0 + duration``, as many numbers.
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
        call = ("position", "velocity", "acceleration")[order]
        return finite_result(out, f"Quintic.{call}", t=ts, duration=T, end=d), scalar

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        out, scalar = self._law(t, 0)
        return out[0] if scalar else out

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        out, scalar = self._law(t, 1)
        return out[0] if scalar else out

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        out, scalar = self._law(t, 2)
        return out[0] if scalar else out


@dataclass(frozen=True)
class Hold:
    """A task pose held still: the reference of a regulation task.

    Attributes:
        pose: The pose, at every time (2 or 3 numbers: ``(x, y)`` or ``(x,
            y, phi)``).
    """

    pose: tuple[float, ...]

    def __post_init__(self) -> None:
        """Validate."""
        _pose_pair(self.pose, self.pose, 1.0)

    def _rows(self, t: float | np.ndarray, value: np.ndarray) -> np.ndarray:
        ts, scalar = _times(t)
        out = np.broadcast_to(value, (ts.size, value.size)).copy()
        return out[0] if scalar else out

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t) = pose``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        return self._rows(t, np.asarray(self.pose, dtype=float))

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Zero.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        return self._rows(t, np.zeros(len(self.pose)))

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """Zero.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        return self._rows(t, np.zeros(len(self.pose)))


class ReferenceSample(NamedTuple):
    """The reference at one time: active joints and platform (a named tuple: cheap).

    Its fields, in order: ``(t, q, qd, qdd, X, Xd, Xdd)``.
    """

    #: Time [s].
    t: float
    #: ``q_da`` (n_a,) [rad or m].
    q: np.ndarray
    #: ``qd_da`` (n_a,) [rad/s or m/s].
    qd: np.ndarray
    #: ``qdd_da`` (n_a,) [rad/s^2 or m/s^2].
    qdd: np.ndarray
    #: Task pose (task_dim,), e.g. ``(x_P, y_P, phi)`` [m, m, rad].
    X: np.ndarray
    #: Task velocity (task_dim,).
    Xd: np.ndarray
    #: Task acceleration (task_dim,).
    Xdd: np.ndarray


@dataclass(frozen=True)
class ReferenceTable:
    """A :class:`JointReference` evaluated on a time grid, one row per time.

    Attributes:
        t: Times (N,) [s].
        q: ``q_da`` (N, n_a) [rad or m].
        qd: ``qd_da`` (N, n_a) [rad/s or m/s].
        qdd: ``qdd_da`` (N, n_a) [rad/s^2 or m/s^2].
        X: Task poses (N, task_dim).
        Xd: Task velocities (N, task_dim).
        Xdd: Task accelerations (N, task_dim).
        path_samples: What the compiled reference pass kept for the run's path
            check (a :class:`planar_pm.core.motion.PathSamples`, with
            ``tabulate(..., path_stride=...)``), else ``None``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    X: np.ndarray
    Xd: np.ndarray
    Xdd: np.ndarray
    path_samples: PathSamples | None = field(default=None, repr=False, compare=False)

    def sample(self, k: int) -> ReferenceSample:
        """Row ``k`` as a :class:`ReferenceSample`.

        Args:
            k: Row index (0-based; negative counts from the end).
        """
        return ReferenceSample(
            float(self.t[k]), self.q[k], self.qd[k], self.qdd[k], self.X[k], self.Xd[k], self.Xdd[k]
        )


class FunctionTrajectory:
    r"""A task trajectory from a plain function ``t -> X`` of a scalar time.

    ``position(t)`` calls ``f`` once per time. The derivatives are central
    differences of fourth order on five points, step ``h``:

    .. math::

        \dot X \approx \frac{-X_{+2} + 8 X_{+1} - 8 X_{-1} + X_{-2}}{12 h},\qquad
        \ddot X \approx \frac{-X_{+2} + 16 X_{+1} - 30 X_0 + 16 X_{-1} - X_{-2}}{12 h^2}.

    Their truncation errors are ``h^4 X^(5) / 30`` and ``h^4 X^(6) / 90``, the
    rounding errors about ``eps |X| / h`` and ``eps |X| / h^2``: with the
    default ``h = 2e-3`` s, on the paper's circle (eq. 62), 6e-14 m/s in the
    velocity and 7e-11 m/s^2 in the acceleration
    (``tests/test_trajectory.py`` measures it).

    Where ``f`` cannot be evaluated at a point of that stencil (it raises,
    or gives a pose that is not finite: a path defined from ``t = 0`` on,
    at its first times), the one-sided differences of the same order on the
    side where it can, ``X_0 ... X_{+5}`` (or ``X_0 ... X_{-5}``):

    .. math::

        \dot X \approx \pm\frac{-25 X_0 + 48 X_{\pm1} - 36 X_{\pm2} + 16 X_{\pm3}
        - 3 X_{\pm4}}{12 h},\qquad
        \ddot X \approx \frac{45 X_0 - 154 X_{\pm1} + 214 X_{\pm2} - 156 X_{\pm3}
        + 61 X_{\pm4} - 10 X_{\pm5}}{12 h^2},

    with errors about ten times the central ones (4e-13 m/s and 7e-10 m/s^2
    on the paper's circle). A trajectory with exact derivatives
    should subclass :class:`Trajectory`'s protocol instead.

    Args:
        f: ``t -> X`` for a float ``t`` [s], returning the task pose.
        h: Difference step [s], > 0.
    """

    def __init__(self, f: object, h: float = 2e-3) -> None:
        if not callable(f):
            raise InvalidInputError("trajectory", f, "expected a callable t -> X")
        self.f = f
        self.h = positive_parameter("h", h, what="difference step")

    def __repr__(self) -> str:
        """``FunctionTrajectory(module.name, h=...)``: what a result's ``meta`` records."""
        f = self.f
        name = getattr(f, "__qualname__", None) or type(f).__qualname__
        module = getattr(f, "__module__", None) or type(f).__module__
        return f"FunctionTrajectory({module}.{name}, h={self.h:g})"

    def _call(self, t: float) -> np.ndarray:
        """``f(t)`` as a flat float array; its errors as :class:`InvalidInputError`."""
        try:
            out = self.f(t)
        except Exception as exc:
            raise InvalidInputError(
                "trajectory", self.f, f"f(t) fails at t = {t:.9g} s: {type(exc).__name__}: {exc}"
            ) from exc
        try:
            return np.asarray(out, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                "trajectory", self.f, f"f(t) at t = {t:.9g} s is not a pose: {out!r}"
            ) from exc

    def _eval(self, ts: np.ndarray, m: int | None = None) -> np.ndarray:
        """``f`` at every time (N, m); given the pose size ``m``, a failing time's row is NaN."""
        rows: list[np.ndarray | None] = []
        for t in ts.tolist():
            try:
                rows.append(self._call(t))
            except InvalidInputError:
                if m is None:
                    raise
                rows.append(None)
        sizes = {r.shape for r in rows if r is not None} | ({(m,)} if m is not None else set())
        if len(sizes) > 1:
            raise InvalidInputError("trajectory", self.f, "f(t) returns poses of varying size")
        if not sizes:  # no times
            return np.zeros((0, 0))
        k = sizes.pop()[0]
        nan = np.full(k, np.nan)
        return np.array([nan if r is None else r for r in rows]).reshape(len(rows), k)

    def _states(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times ``ts`` (N,): ``f`` five times a time.

        What the three methods return (each of them calls this). Central
        differences where the stencil evaluates, one-sided (forward first)
        at the times where it does not.
        """
        h = self.h
        X = self._eval(ts)
        m = X.shape[1] if X.size else None
        with np.errstate(all="ignore"):  # f at times not asked for: its warnings there are ours
            p2, p1, m1, m2 = (self._eval(ts + k * h, m) for k in (2, 1, -1, -2))
        with np.errstate(all="ignore"):  # NaN rows where f fails: replaced below
            Xd = (-p2 + 8.0 * p1 - 8.0 * m1 + m2) / (12.0 * h)
            Xdd = (-p2 + 16.0 * p1 - 30.0 * X + 16.0 * m1 - m2) / (12.0 * h * h)
        off = ~np.isfinite(np.stack((p2, p1, m1, m2))).all(axis=(0, 2))
        for i in np.flatnonzero(off & np.isfinite(X).all(axis=1)):
            Xd[i], Xdd[i] = self._one_sided(float(ts[i]), X[i])
        return X, Xd, Xdd

    def _one_sided(self, t: float, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The one-sided differences at ``t`` (class docstring), forward else backward."""
        h = self.h
        for side in (1.0, -1.0):
            with np.errstate(all="ignore"):
                P = self._eval(np.array([t + side * k * h for k in range(1, 6)]), x0.size)
            if np.isfinite(P).all():
                d = (-25.0 * x0 + 48.0 * P[0] - 36.0 * P[1] + 16.0 * P[2] - 3.0 * P[3]) / (12.0 * h)
                dd = (
                    45.0 * x0
                    - 154.0 * P[0]
                    + 214.0 * P[1]
                    - 156.0 * P[2]
                    + 61.0 * P[3]
                    - 10.0 * P[4]
                ) / (12.0 * h * h)
                return side * d, dd
        cause = None
        for k in (2, 1, -1, -2):  # neither side: the central stencil's first failure
            try:
                self._call(t + k * h)
            except InvalidInputError as exc:
                cause = exc
                break
        raise InvalidInputError(
            "trajectory",
            self.f,
            f"its derivatives at t = {t:.9g} s need f on t +- 2h or on one side to t +- 5h "
            f"(h = {h:g} s), and it fails or is not finite on both sides"
            + (f" ({cause.args[0].removeprefix('invalid trajectory: ')})" if cause else ""),
        ) from cause

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ts, scalar = _times(t)
        out = self._eval(ts)
        return out[0] if scalar else out

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)`` by the five-point differences (central where ``f`` allows).

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ts, scalar = _times(t)
        out = self._states(ts)[1]
        return out[0] if scalar else out

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t)`` by the five-point differences (central where ``f`` allows).

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        ts, scalar = _times(t)
        out = self._states(ts)[2]
        return out[0] if scalar else out


def as_trajectory(trajectory: object) -> Trajectory:
    """``trajectory`` itself if it has the three methods, else a :class:`FunctionTrajectory`.

    Args:
        trajectory: An object with ``position``, ``velocity`` and
            ``acceleration`` (a :class:`Trajectory`), or a callable ``t -> X``.

    Raises:
        InvalidInputError: Neither.
    """
    if all(
        callable(getattr(trajectory, n, None)) for n in ("position", "velocity", "acceleration")
    ):
        return trajectory  # type: ignore[return-value]
    if callable(trajectory):
        return FunctionTrajectory(trajectory)
    raise InvalidInputError(
        "trajectory",
        trajectory,
        "expected an object with position(t), velocity(t) and acceleration(t), or a "
        "callable t -> X",
    )


def _states(
    tr: object, times: np.ndarray, m: int, coords: tuple[str, ...]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``tr``'s position, velocity and acceleration at ``times`` (N,), each (N, m).

    A shipped trajectory's ``_states`` (all three at once: the same numbers
    with less work) where its class's three methods are the ones beside it
    and it gives (N, m) arrays (its own :class:`planar_pm.InvalidInputError`
    raised as it is, not evaluated again); otherwise, or where it raises
    another error, each method by :func:`_evaluate` (with its errors).
    """
    names = ("position", "velocity", "acceleration")
    owner = next((c for c in type(tr).__mro__ if "_states" in vars(c)), None)
    if owner is not None and all(getattr(type(tr), n) is getattr(owner, n) for n in names):
        try:
            with np.errstate(all="ignore"):
                out = tuple(np.asarray(a, dtype=float) for a in tr._states(times))  # type: ignore[attr-defined]
            if len(out) == 3 and all(a.shape == (len(times), m) for a in out):
                return out[0], out[1], out[2]
        except InvalidInputError:  # the trajectory's own error (a FunctionTrajectory's f)
            raise
        except Exception:  # the methods one by one below, with their errors
            pass
    X, Xd, Xdd = (_evaluate(tr, name, times, m, coords) for name in names)
    return X, Xd, Xdd


def _evaluate(
    tr: object, name: str, times: np.ndarray, m: int, coords: tuple[str, ...]
) -> np.ndarray:
    """``tr.name(times)`` as (N, m): vectorised, else one scalar time at a time.

    A trajectory written for a scalar ``t`` (the natural way), or one that
    returns the same pose for an array of times, is evaluated per time.
    """
    fn = getattr(tr, name)
    try:
        with np.errstate(all="ignore"):
            out = np.asarray(fn(times), dtype=float)
        if out.shape == (len(times), m):
            return out
    except Exception:  # a trajectory for a scalar t only: evaluated per time below
        pass
    rows = []
    for t in times.tolist():
        try:
            row = np.asarray(fn(t), dtype=float).reshape(-1)
        except InvalidInputError:  # the trajectory's own error (a FunctionTrajectory's f)
            raise
        except Exception as exc:
            raise InvalidInputError(
                "trajectory", tr, f"{name}(t) fails at t = {t:.9g} s: {type(exc).__name__}: {exc}"
            ) from exc
        if row.shape != (m,):
            raise InvalidInputError(
                "trajectory",
                tr,
                f"{name}(t) gives {row.shape} at t = {t:.6g} s; the robot's task is "
                f"({', '.join(coords)}): {m} numbers",
            )
        rows.append(row)
    return np.array(rows).reshape(len(times), m)


class JointReference:
    """The actuated-joint reference of a task-space trajectory.

    ``ref(t)`` gives a :class:`ReferenceSample`: ``q_da``, ``qd_da``,
    ``qdd_da`` by :meth:`planar_pm.ParallelRobot.joint_motion` of ``robot``
    (the controller's nominal model): for the 3-RRR the closed-form inverse
    kinematics (eq. 5), ``qd_da = J_oz Xdot`` (eq. 12), ``qdd_da = J_oz Xddot
    + Jdot_oz Xdot``.

    Args:
        robot: Whose kinematics map the trajectory to joints.
        trajectory: Any :class:`Trajectory`, or a callable ``t -> X``.
        modes: Working mode (the kind's convention; the 3-RRR: one of +1 /
            -1 per leg, default the paper's, eq. 5). The plant starts in it.
    """

    def __init__(self, robot: ParallelRobot, trajectory: object, modes: object = None) -> None:
        if not isinstance(robot, ParallelRobot):
            raise InvalidInputError("robot", robot, "expected a planar_pm robot")
        if not robot.has_task:
            raise InvalidInputError(
                "robot", robot, "a task trajectory needs a robot with a task frame"
            )
        self.robot = robot
        self.trajectory = as_trajectory(trajectory)
        self.modes = robot._modes(modes)  # the kind's own form, checked

    def __call__(self, t: float) -> ReferenceSample:
        """The reference at time ``t`` [s]."""
        return self.tabulate(np.array([float(t)])).sample(0)

    def tabulate(
        self, times: np.ndarray, *, check: bool = False, path_stride: int | None = None
    ) -> ReferenceTable:
        """The reference on a grid of times, vectorised where the robot's kind allows.

        Args:
            times: (N,) [s].
            check: Raise :class:`planar_pm.ReferencePathError` at the first time the
                path is unreachable or too near a singularity.
            path_stride: With ``check``, keep every ``path_stride``-th sample of the
                compiled reference pass for the run's path check
                (:attr:`ReferenceTable.path_samples`, where the pass ran).
        """
        times = np.asarray(times, dtype=float).reshape(-1)
        tr = self.trajectory
        m = self.robot.task_dim
        X, Xd, Xdd = _states(tr, times, m, self.robot.task_coordinates)
        for name, arr in (("position", X), ("velocity", Xd), ("acceleration", Xdd)):
            bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
            if bad.size:
                k = int(bad[0])
                raise InvalidInputError(
                    "trajectory", tr, f"{name}(t) is not finite at t = {times[k]:.6g} s: {arr[k]}"
                )
        if check and path_stride is not None:
            q_a, qd_a, qdd_a, samples = self.robot._checked_motion(
                times, X, Xd, Xdd, self.modes, path_stride
            )
            return ReferenceTable(times, q_a, qd_a, qdd_a, X, Xd, Xdd, samples)
        q_a, qd_a, qdd_a = self.robot.joint_motion(times, X, Xd, Xdd, self.modes, check=check)
        return ReferenceTable(times, q_a, qd_a, qdd_a, X, Xd, Xdd)

    def check(self, duration: float, dt: float = 1e-3, t0: float = 0.0) -> None:
        """Check the path on ``[t0, t0 + duration]`` every ``dt``.

        Args:
            duration: Length of the span [s], > 0.
            dt: Sampling period [s], > 0.
            t0: Start of the span [s].

        Raises:
            ReferencePathError: With the first failing time, pose and leg.
        """
        duration = as_number(duration, "duration", minimum=0.0, strict=True)
        dt = as_number(dt, "dt", minimum=0.0, strict=True)
        n = int(round(duration / dt))
        if n > 100_000_000:
            raise InvalidParametersError("duration", duration, f"{n} samples: check a shorter span")
        self.tabulate(as_number(t0, "t0") + dt * np.arange(n + 1), check=True)
