r"""Excitation trajectories: a Fourier series per actuated joint, optimised for identification.

Swevers' periodic excitation: each actuated coordinate is a finite Fourier
series of base frequency ``omega_f = 2 pi / duration``,

.. math::

    q_j(t) = q_{j,0} + \sum_{l=1}^{H} \frac{a_{jl}}{\omega_f l} \sin(\omega_f l t)
        - \frac{b_{jl}}{\omega_f l} \cos(\omega_f l t),

so it starts and ends at the same state. Starting and ending at rest, with
zero acceleration, fixes ``a_{j1} = -sum_{l>1} a_{jl}`` (``qd(0) = 0``),
``b_{j1} = -sum_{l>1} l b_{jl}`` (``qdd(0) = 0``) and ``q_{j,0}`` (``q(0) =
q_start``). The free coefficients are chosen by scipy's SLSQP to minimise
the condition number of the base regressor stacked along the path, subject
to, at every sample: the chain assembling with its singularity margins
above ``margin``, the joint limits of the URDF, ``|qd_j| <= velocity_limit``
and ``|tau_j| <= torque_limit`` (the nominal model's efforts), each
tightened by a safety band (0.02 on the margin and the joint limits, 5 %
on the others). The
result is checked against the bounds themselves on a grid ten times finer
(:meth:`Excitation.check`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planar_pm._checks import as_number, positive_parameter
from planar_pm.core import regressor as reg
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import (
    AssemblyError,
    InvalidInputError,
    SingularConfigurationError,
)
from planar_pm.sim.trajectory import JointReference, ReferenceTable


class Excitation:
    """A Fourier excitation of the actuated joints, at rest at both ends.

    Also a task trajectory (:meth:`position`, :meth:`velocity`,
    :meth:`acceleration`), for :func:`planar_pm.simulate`.

    Args:
        robot: The robot it is for.
        duration: Its period and length [s].
        q_start: Where it starts and ends (n_a,).
        a: Sine coefficients (n_a, H) [rad/s or m/s].
        b: Cosine coefficients (n_a, H).
        condition: The condition number of the stacked base regressor at the
            optimisation's samples.
        converged: Whether SLSQP met its tolerance.
        limits: The bounds it was planned for.
    """

    def __init__(
        self,
        robot: ParallelRobot,
        duration: float,
        q_start: np.ndarray,
        a: np.ndarray,
        b: np.ndarray,
        condition: float,
        converged: bool,
        limits: dict[str, Any],
    ) -> None:
        self.robot, self.duration, self.q_start = robot, float(duration), q_start
        self.a, self.b, self.condition, self.converged = a, b, float(condition), converged
        self.limits = limits

    def __repr__(self) -> str:
        return (
            f"Excitation({self.robot.name!r}, {self.duration:g} s, {self.harmonics} harmonics, "
            f"condition {self.condition:.3g})"
        )

    @property
    def harmonics(self) -> int:
        """``H``, the number of harmonics."""
        return int(self.a.shape[1])

    def joint_motion(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q_a``, ``qd_a``, ``qdd_a`` at times ``t`` ((N, n_a) each; at rest outside [0, T]).

        Args:
            t: Time [s], a number or an array (N,).
        """
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(ts, 0.0, self.duration)
        w = 2.0 * math.pi / self.duration
        ll = np.arange(1, self.harmonics + 1)
        ph = w * np.outer(tc, ll)  # (N, H)
        s, c = np.sin(ph), np.cos(ph)
        q0 = self.q_start + (self.b / (w * ll)).sum(axis=1)
        q = q0 + s @ (self.a / (w * ll)).T - c @ (self.b / (w * ll)).T
        qd = c @ self.a.T + s @ self.b.T
        qdd = -(s * w * ll) @ self.a.T + (c * w * ll) @ self.b.T
        outside = (ts < 0.0) | (ts > self.duration)
        qd[outside] = 0.0
        qdd[outside] = 0.0
        return q, qd, qdd

    def _poses(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q_a, qd_a, _ = self.joint_motion(t)
        r = self.robot
        q = r.pose_configuration(r.home_pose)
        X = np.empty((len(t), r.task_dim))
        Xd = np.empty((len(t), r.task_dim))
        for k in range(len(t)):
            q = r.full_configuration(q_a[k], q_guess=q)
            X[k] = r.task_pose(q)
            Xd[k] = r.actuated_task_jacobian(q) @ qd_a[k]
        return X, Xd

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """The task pose along the excitation (forward kinematics), so that it is a trajectory.

        With :meth:`velocity` and :meth:`acceleration`, an
        :class:`planar_pm.Trajectory` the controllers track and
        :func:`planar_pm.simulate` takes (robots with a task frame).

        Args:
            t: Time [s], a number or an array (N,).
        """
        ts = np.asarray(t, dtype=float)
        X = self._poses(ts.reshape(-1))[0]
        return X[0] if ts.ndim == 0 else X

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot = J_X W qd_a``.

        Args:
            t: Time [s], a number or an array (N,).
        """
        ts = np.asarray(t, dtype=float)
        Xd = self._poses(ts.reshape(-1))[1]
        return Xd[0] if ts.ndim == 0 else Xd

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot`` by central differences of :meth:`velocity` (step 1e-5 s).

        Args:
            t: Time [s], a number or an array (N,).
        """
        ts = np.asarray(t, dtype=float)
        h = 1e-5
        flat = ts.reshape(-1)
        A = (self._poses(flat + h)[1] - self._poses(flat - h)[1]) / (2.0 * h)
        outside = (flat < 0.0) | (flat > self.duration)
        A[outside] = 0.0
        return A[0] if ts.ndim == 0 else A

    def reference(self) -> JointReference:
        """The excitation as the controllers' joint reference, for :func:`planar_pm.simulate`.

        Its actuated coordinates are the Fourier series itself (continuous:
        not the task pose's inverse kinematics, which would wrap a revolute
        joint at pi), its task poses their forward kinematics.
        """
        return _ExcitationReference(self)

    def check(self, samples: int | None = None) -> dict[str, float]:
        """The path's worst margin, rate and effort on a fine grid, after checking its bounds.

        Args:
            samples: Grid points (default ten per optimisation sample, at
                least 4001).

        Raises:
            InvalidInputError: The path does not assemble, or leaves a bound
                (the message says which and where).
        """
        n = samples or max(4001, 10 * int(self.limits["samples"]))
        t = np.linspace(0.0, self.duration, n)
        return _evaluate(self.robot, self, t, self.limits, strict=True)

    def table(self, dt: float) -> dict[str, np.ndarray]:
        """The motion every ``dt`` over ``[0, duration]``: ``t``, ``q_a``, ``qd_a``, ``qdd_a``.

        Args:
            dt: Sampling period [s].
        """
        dt = positive_parameter("dt", dt)
        t = dt * np.arange(int(round(self.duration / dt)) + 1)
        q, qd, qdd = self.joint_motion(t)
        return {"t": t, "q_a": q, "qd_a": qd, "qdd_a": qdd}


def _evaluate(
    robot: ParallelRobot, ex: Any, t: np.ndarray, limits: dict[str, Any], strict: bool
) -> dict[str, Any]:
    """Per-sample slacks of the bounds (>= 0 inside) and the stacked base regressor along ``ex``.

    ``slack``: for every sample, the margin above ``margin``, ``v_lim -+
    qd_j``, ``tau_lim -+ tau_j`` and the distances to the joint limits
    (a smooth constraint vector for SLSQP); ``-1`` everywhere when a sample
    does not assemble. With ``strict``, raise at the first violation.
    """
    q_a, qd_a, qdd_a = ex.joint_motion(t)
    data = robot.create_data()
    q = robot.pose_configuration(robot.home_pose) if robot.has_task else robot.home_configuration
    n = robot.n_active
    margins = np.empty(len(t))
    taus = np.empty((len(t), n))
    rows = []
    base = limits["_base"]
    for k in range(len(t)):
        try:
            st = robot.state(q_a[k], qd_a[k], q_guess=q, data=data)
        except (AssemblyError, SingularConfigurationError) as exc:
            if strict:
                raise InvalidInputError("excitation", None, f"at t = {t[k]:.4g} s: {exc}") from exc
            return {"slack": None, "Y": None}
        q = st.q
        m = robot.singularity_margins(q, data=data)
        margins[k] = min(m.parallel, m.serial if m.serial is not None else 1.0)
        taus[k] = st.inverse_dynamics(qdd_a[k])
        if base is not None:
            Y = reg.regressor(robot, st, qdd_a[k])
            extra = reg.actuator_columns(
                qd_a[k], qdd_a[k], friction=limits["_friction"], armature=False, offset=False
            )
            rows.append(base.base_regressor(np.hstack((Y, extra))))
    vl, tl = limits["velocity_limit"], limits["torque_limit"]
    parts = {
        "margin": margins - limits["margin"],
        "velocity": np.concatenate(((vl - qd_a).ravel(), (vl + qd_a).ravel())),
        "torque": np.concatenate(((tl - taus).ravel(), (tl + taus).ravel())) if tl else np.ones(1),
    }
    lo, hi = limits["_lower"], limits["_upper"]
    if lo is not None:
        fin = np.isfinite(lo)
        parts["limits"] = np.concatenate(((q_a - lo)[:, fin].ravel(), (hi - q_a)[:, fin].ravel()))
    if strict:
        for key, v in parts.items():
            if v.size and v.min() < -1e-9:
                raise InvalidInputError(
                    "excitation", None, f"the path violates its {key} bound by {-v.min():.3g}"
                )
        return {
            "worst_margin": float(margins.min()),
            "worst_velocity": float(np.abs(qd_a).max()),
            "worst_torque": float(np.abs(taus).max()),
        }
    return {"slack": np.concatenate(list(parts.values())), "Y": np.vstack(rows) if rows else None}


def excitation_trajectory(
    robot: ParallelRobot,
    duration: float,
    *,
    harmonics: int = 4,
    samples: int = 60,
    margin: float = 0.05,
    velocity_limit: float = 2.0,
    torque_limit: float | None = None,
    amplitude: float = 0.15,
    friction: bool = True,
    q_start: object = None,
    seed: int = 0,
    max_iter: int = 60,
) -> Excitation:
    """An excitation of ``robot`` for identification: optimised Fourier series (module docstring).

    Args:
        robot: Any :class:`planar_pm.ParallelRobot`.
        duration: Period and length [s].
        harmonics: ``H`` per joint (at least 2).
        samples: Times along the path where the condition number and the
            bounds are evaluated.
        margin: The smallest singularity margin allowed.
        velocity_limit: ``|qd_j|`` bound [rad/s or m/s].
        torque_limit: ``|tau_j|`` bound of the nominal model [N m or N], or
            ``None``.
        amplitude: Size of the random start's coefficients [rad/s].
        friction: Count the friction columns in the condition number.
        q_start: Start and end coordinates (n_a,); default the home pose's.
        seed: Seed of the random start.
        max_iter: SLSQP iterations at most.

    Raises:
        InvalidInputError: No feasible excitation was found (the check of
            the result on the fine grid failed).
    """
    from scipy.optimize import minimize

    if not isinstance(robot, ParallelRobot):
        raise InvalidInputError("robot", robot, "expected a planar_pm robot")
    duration = positive_parameter("duration", duration, what="the excitation's period [s]")
    H = int(as_number(harmonics, "harmonics", minimum=2.0))
    N = int(as_number(samples, "samples", minimum=10.0))
    n = robot.n_active
    if q_start is None:
        q0 = (
            robot.pose_configuration(robot.home_pose)
            if robot.has_task
            else robot.home_configuration
        )
        qs = q0[robot.active_index]
    else:
        qs = np.asarray(q_start, dtype=float).reshape(n)
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    lo_a, hi_a = lo[robot.active_index], hi[robot.active_index]
    finite = np.isfinite(lo_a) & np.isfinite(hi_a) & (hi_a - lo_a < 1e6)
    limits: dict[str, Any] = {
        "margin": float(margin),
        "velocity_limit": positive_parameter("velocity_limit", velocity_limit),
        "torque_limit": None
        if torque_limit is None
        else positive_parameter("torque_limit", torque_limit),
        "samples": N,
        "_lower": np.where(finite, lo_a, -np.inf) if finite.any() else None,
        "_upper": np.where(finite, hi_a, np.inf) if finite.any() else None,
    }
    base = robot.base_parameters(friction=friction, seed=seed)
    limits["_base"] = base
    limits["_friction"] = bool(friction)
    t = np.linspace(0.0, duration, N)
    rng = np.random.default_rng(seed)
    # planned inside the bounds by a safety band, so that the fine grid between the
    # samples stays inside the true ones
    planned = {
        **limits,
        "margin": limits["margin"] + 0.02,
        "velocity_limit": 0.95 * limits["velocity_limit"],
        "torque_limit": None if torque_limit is None else 0.95 * limits["torque_limit"],
        "_lower": None if limits["_lower"] is None else limits["_lower"] + 0.02,
        "_upper": None if limits["_upper"] is None else limits["_upper"] - 0.02,
    }

    def build(z: np.ndarray) -> Excitation:
        A = np.zeros((n, H))
        B = np.zeros((n, H))
        zz = z.reshape(2, n, H - 1)
        A[:, 1:], B[:, 1:] = zz[0], zz[1]
        ll = np.arange(2, H + 1)
        A[:, 0] = -A[:, 1:].sum(axis=1)
        B[:, 0] = -(B[:, 1:] * ll).sum(axis=1)
        return Excitation(robot, duration, qs, A, B, np.inf, False, limits)

    cache: dict[bytes, dict[str, Any]] = {}

    def evaluate(z: np.ndarray) -> dict[str, Any]:
        key = z.tobytes()
        if key not in cache:
            cache[key] = _evaluate(robot, build(z), t, planned, strict=False)
        return cache[key]

    def cost(z: np.ndarray) -> float:
        Y = evaluate(z)["Y"]
        if Y is None:
            return 1e6
        Ys = Y / np.maximum(np.linalg.norm(Y, axis=0), 1e-300)
        return float(np.log(np.linalg.cond(Ys)))

    width = len(evaluate(np.zeros(2 * n * (H - 1)))["slack"])

    def cons(z: np.ndarray) -> np.ndarray:
        slack = evaluate(z)["slack"]
        return np.full(width, -1.0) if slack is None else slack

    def feasible(z: np.ndarray) -> bool:
        return bool((cons(z) >= 0.0).all())

    rest = cons(np.zeros(2 * n * (H - 1)))
    if (rest < 0.0).any():
        raise InvalidInputError(
            "q_start",
            qs,
            "the start itself is outside the planned bounds (its singularity margin within "
            f"{limits['margin']:g} + 0.02, or a joint limit): start elsewhere or lower margin",
        )
    z0 = amplitude * rng.standard_normal(2 * n * (H - 1)) / np.sqrt(H)
    # shrink the start until it is feasible
    for _ in range(20):
        if feasible(z0):
            break
        z0 *= 0.5
    sol = minimize(
        cost,
        z0,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": cons}],
        options={"maxiter": int(max_iter), "ftol": 1e-4},
    )
    z = sol.x
    if not feasible(z):  # back along the segment to the feasible start, by bisection
        lo_, hi_ = 0.0, 1.0
        for _ in range(30):
            mid = 0.5 * (lo_ + hi_)
            lo_, hi_ = (mid, hi_) if feasible(z0 + mid * (sol.x - z0)) else (lo_, mid)
        z = z0 + lo_ * (sol.x - z0)
    ex = build(z)
    Y = evaluate(z)["Y"]
    cond = float(np.linalg.cond(Y)) if Y is not None else float("inf")
    kept = {**limits, "_base": None}
    if float(np.abs(ex.joint_motion(t)[1]).max()) < 0.01 * limits["velocity_limit"]:
        raise InvalidInputError(
            "excitation",
            None,
            "no excitation found inside the bounds (the optimiser stayed at rest): "
            "relax the margin or the limits, or change the seed",
        )
    result = Excitation(robot, duration, qs, ex.a, ex.b, cond, bool(sol.success), kept)
    try:
        result.check()
    except InvalidInputError:  # between the samples: back towards the start on the fine grid
        lo_, hi_ = 0.0, 1.0
        for _ in range(12):
            mid = 0.5 * (lo_ + hi_)
            trial = build(z0 + mid * (z - z0))
            trial = Excitation(robot, duration, qs, trial.a, trial.b, cond, False, kept)
            try:
                trial.check()
                lo_ = mid
            except InvalidInputError:
                hi_ = mid
        ex = build(z0 + lo_ * (z - z0))
        Y = evaluate(z0 + lo_ * (z - z0))["Y"]
        cond = float(np.linalg.cond(Y)) if Y is not None else float("inf")
        result = Excitation(robot, duration, qs, ex.a, ex.b, cond, False, kept)
        result.check()
    return result


class _ExcitationReference(JointReference):
    """A :class:`planar_pm.JointReference` whose joints come from an :class:`Excitation`."""

    def __init__(self, excitation: Excitation) -> None:
        super().__init__(excitation.robot, excitation)
        self.excitation = excitation

    def tabulate(
        self, times: np.ndarray, *, check: bool = False, path_stride: int | None = None
    ) -> ReferenceTable:
        """The excitation on a grid of times (its bounds were checked when it was made).

        Args:
            times: (N,) [s].
            check: Check the bounds again on this grid.
            path_stride: Unused (no reference pass: the joints are the excitation's;
                the run's path check computes its own samples).
        """
        ex = self.excitation
        ts = np.asarray(times, dtype=float).reshape(-1)
        if check:
            _evaluate(ex.robot, ex, ts, {**ex.limits, "_base": None}, strict=True)
        q, qd, qdd = ex.joint_motion(ts)
        X, Xd = ex._poses(ts)
        return ReferenceTable(ts, q, qd, qdd, X, Xd, ex.acceleration(ts))
