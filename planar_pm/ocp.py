r"""Optimal control of the closed chain with Crocoddyl, in its actuated coordinates.

Crocoddyl's closed-loop contact models are unmerged, and its multibody
states live in a tree's full coordinates; here the closed chain is one
Crocoddyl *differential action model* in the coordinates its controllers
use: the state ``x = (q_a, qd_a)`` (a ``crocoddyl.StateVector``), the
control ``u = tau_a``, the dynamics ``qdd_a = M_a^-1 (tau_a - F(qd_a) - C_a
qd_a - g_a)`` (paper eq. 27, with the friction of eq. 63 on request) and its
exact derivatives (:meth:`planar_pm.ParallelRobot.forward_dynamics_derivatives`,
along the loops). Any robot the core loads.

Cost terms (each ``0.5 w ||r||^2`` of a residual ``r``, Gauss-Newton
Hessians, Crocoddyl's convention):

* :class:`TaskPoseCost`: the task pose's distance to a target (``r = X(q) -
  X_ref``, its Jacobian ``J_X W``);
* :class:`StateCost`: ``(q_a, qd_a)`` to a reference, per-coordinate weights
  (a joint reference, the rest at the end);
* :class:`TorqueCost`: effort regularisation, ``r = tau_a - tau_ref``;
* :class:`SingularityMarginCost`: a one-sided barrier ``r = max(0, m_0 -
  m(q))`` on the parallel and serial margins
  (:meth:`planar_pm.ParallelRobot.singularity_margins`): zero, with zero
  derivatives, while both margins stay above ``m_0``; below it, the
  gradient by central differences along the manifold (the inverse
  condition numbers have no cheap closed form).

Effort limits go to Box-FDDP (``u_lb``, ``u_ub``). :func:`plan_motion`
plans a point-to-point motion with them and returns a :class:`MotionPlan`
whose :meth:`MotionPlan.trajectory` the controllers track. Needs the ``ocp``
extra (``pip install 'planar_pm[ocp]'``, Crocoddyl 3.2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from planar_pm._checks import as_number, as_vector, positive_parameter
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import (
    InvalidInputError,
    InvalidParametersError,
    PlanarPMError,
    PlanningError,
)


def _crocoddyl() -> Any:
    try:
        import crocoddyl
    except ImportError as exc:  # pragma: no cover - the ocp extra is installed by make install
        why = f"Crocoddyl is not installed (pip install 'planar_pm[ocp]'): {exc}"
        raise InvalidInputError("crocoddyl", None, why) from exc
    return crocoddyl


# -- cost terms -----------------------------------------------------------------------------


class CostPoint:
    """What a cost term reads at one ``(x, u)``: the state, the control, the assembled ``q``.

    Args:
        robot: The robot.
        data: Its :class:`planar_pm.RobotData` to compute on.
        q: The assembled configuration (nq,), Pinocchio order.
        x: The state ``(q_a, qd_a)`` (2 n_a,).
        u: The control ``tau_a`` (n_a,), or ``None`` at a terminal node.
    """

    __slots__ = ("robot", "data", "q", "q_a", "qd_a", "u", "_JX")

    def __init__(self, robot: ParallelRobot, data: Any, q: np.ndarray, x: np.ndarray, u: Any):
        n = robot.n_active
        self.robot, self.data, self.q = robot, data, q
        self.q_a, self.qd_a, self.u = x[:n], x[n:], u
        self._JX: np.ndarray | None = None

    def task_jacobian(self) -> np.ndarray:
        """``dX/dq_a = J_X W`` (task_dim, n_a) at ``q``, computed once."""
        if self._JX is None:
            self._JX = self.robot.actuated_task_jacobian(self.q, data=self.data)
        return self._JX


class CostTerm:
    """A cost ``0.5 ||r||^2_w`` of a residual ``r(x, u)``; subclasses give ``r`` and its Jacobians.

    Args:
        weight: Weight ``w`` > 0, a number or one per residual entry.
    """

    #: Whether the residual reads the control (a terminal node has none).
    uses_control = False

    def __init__(self, weight: object) -> None:
        w = np.asarray(weight, dtype=float)
        if not np.isfinite(w).all() or (w < 0).any():
            raise InvalidParametersError("weight", weight, "weights must be finite and >= 0")
        self.weight = w

    def residual(self, p: CostPoint) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``r``, ``dr/dx`` (nr, 2 n_a) and ``dr/du`` (nr, n_a); ``None`` for a zero block.

        Args:
            p: The point (configuration, state, control).
        """
        raise NotImplementedError

    def describe(self) -> dict[str, object]:
        """The term's class and settings, JSON-serialisable."""
        return {"class": type(self).__name__, "weight": self.weight.tolist()}


class TaskPoseCost(CostTerm):
    """The task pose's distance to ``X_ref``: ``r = X(q) - X_ref`` (an angle wrapped to pi).

    Args:
        X_ref: The target pose (task_dim,) [m, rad].
        weight: A number or one per task coordinate.
    """

    def __init__(self, X_ref: object, weight: object = 1.0) -> None:
        super().__init__(weight)
        self.X_ref = np.asarray(X_ref, dtype=float)

    def residual(self, p: CostPoint) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``X(q) - X_ref`` and ``[J_X W, 0]``.

        Args:
            p: The point.
        """
        r = p.robot.task_pose(p.q, data=p.data) - self.X_ref
        if "phi" in p.robot.task_coordinates:
            k = p.robot.task_coordinates.index("phi")
            r[k] = math.remainder(r[k], 2.0 * math.pi)
        n = p.robot.n_active
        J = np.zeros((r.size, 2 * n))
        J[:, :n] = p.task_jacobian()
        return r, J, None

    def describe(self) -> dict[str, object]:
        """Class, weight and target."""
        return {**super().describe(), "X_ref": self.X_ref.tolist()}


class StateCost(CostTerm):
    """``(q_a, qd_a)`` to a reference: ``r = x - x_ref``.

    Args:
        x_ref: The reference state (2 n_a,) (``qd_a = 0`` for rest).
        weight: A number or ``2 n_a`` numbers (zero leaves a coordinate free).
    """

    def __init__(self, x_ref: object, weight: object = 1.0) -> None:
        super().__init__(weight)
        self.x_ref = np.asarray(x_ref, dtype=float)

    def residual(self, p: CostPoint) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``x - x_ref`` and the identity.

        Args:
            p: The point.
        """
        x = np.concatenate((p.q_a, p.qd_a))
        return x - self.x_ref, np.eye(x.size), None

    def describe(self) -> dict[str, object]:
        """Class, weight and reference."""
        return {**super().describe(), "x_ref": self.x_ref.tolist()}


class TorqueCost(CostTerm):
    """Effort regularisation: ``r = tau_a - tau_ref``.

    Args:
        weight: A number or one per actuated joint.
        tau_ref: The reference effort (n_a,), default zero.
    """

    uses_control = True

    def __init__(self, weight: object = 1.0, tau_ref: object = None) -> None:
        super().__init__(weight)
        self.tau_ref = None if tau_ref is None else np.asarray(tau_ref, dtype=float)

    def residual(self, p: CostPoint) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``tau_a - tau_ref`` and the identity in ``u``.

        Args:
            p: The point.
        """
        u = np.asarray(p.u, dtype=float)
        r = u if self.tau_ref is None else u - self.tau_ref
        return r, None, np.eye(u.size)


class SingularityMarginCost(CostTerm):
    """A barrier that keeps the margins above ``threshold``: ``r = max(0, m_0 - m(q))``.

    Two entries: the parallel margin and the serial one (zero for a robot
    without a task frame). Below the threshold the Jacobian is taken by
    central differences of the margins along the manifold (step ``h`` in
    ``q_a``, re-assembled from the point's configuration).

    Args:
        threshold: ``m_0`` in (0, 1].
        weight: A number or two.
        h: Difference step in the actuated coordinates [rad or m].
    """

    def __init__(self, threshold: float = 0.05, weight: object = 1e3, h: float = 1e-6) -> None:
        super().__init__(weight)
        self.threshold = as_number(threshold, "threshold", minimum=0.0, strict=True)
        self.h = positive_parameter("h", h)

    def _margins(self, p: CostPoint, q: np.ndarray) -> np.ndarray:
        # the generic margins only (a kind's own measures are not read here)
        m = ParallelRobot.singularity_margins(p.robot, q, data=p.data)
        return np.array([m.parallel, 1.0 if m.serial is None else m.serial])

    def residual(self, p: CostPoint) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """The two barrier entries and, below the threshold, their differences.

        Args:
            p: The point.
        """
        m = self._margins(p, p.q)
        r = np.maximum(0.0, self.threshold - m)
        n = p.robot.n_active
        if not r.any():
            return r, None, None
        J = np.zeros((2, 2 * n))
        for j in range(n):
            cols = []
            for s in (1.0, -1.0):
                qa = p.q_a.copy()
                qa[j] += s * self.h
                q = p.robot.full_configuration(qa, q_guess=p.q, data=p.data)
                cols.append(self._margins(p, q))
            J[:, j] = -(cols[0] - cols[1]) / (2.0 * self.h) * (r > 0)
        return r, J, None

    def describe(self) -> dict[str, object]:
        """Class, weight and threshold."""
        return {**super().describe(), "threshold": self.threshold}


# -- the differential action model ----------------------------------------------------------


def _friction_slope(friction: Any, qd: np.ndarray) -> np.ndarray:
    """``dF/dqd`` per joint: the viscous part, and the Coulomb part inside its smoothing band."""
    slope = np.full(qd.size, float(friction.viscous))
    if friction.smoothing > 0.0:
        inside = np.abs(qd) < friction.smoothing
        slope[inside] += friction.coulomb / friction.smoothing
    return slope


def action_model(
    robot: ParallelRobot,
    costs: list[CostTerm],
    *,
    friction: Any = None,
    torque_limit: object = None,
) -> Any:
    """A Crocoddyl differential action model of the closed chain, in actuated coordinates.

    ``calc`` gives ``qdd_a`` (frictionless, or with ``friction``'s law)
    and the cost; ``calcDiff`` the exact ``Fx = [dqdd/dq_a, dqdd/dqd_a]``,
    ``Fu = M_a^-1`` and the costs' Gauss-Newton derivatives. Each data
    carries the last assembled configuration and starts the next assembly
    from it (one assembly mode along a trajectory). Wrap it in
    ``crocoddyl.IntegratedActionModelRK`` or ``...Euler``.

    Args:
        robot: Any :class:`planar_pm.ParallelRobot`.
        costs: The cost terms (:class:`CostTerm`), summed.
        friction: A :class:`planar_pm.Friction` at every actuated joint, or
            ``None``.
        torque_limit: ``|tau_a| <= limit`` (a number or one per joint) as the
            model's ``u_lb``, ``u_ub`` (Box-FDDP reads them), or ``None``.
    """
    croc = _crocoddyl()
    if not isinstance(robot, ParallelRobot):
        raise InvalidInputError("robot", robot, "expected a planar_pm robot")
    for c in costs:
        if not isinstance(c, CostTerm):
            raise InvalidInputError("costs", c, "expected planar_pm.ocp cost terms")
    n = robot.n_active

    shared = robot.create_data()  # one scratch: the solve calls the nodes one at a time

    class _Data(croc.DifferentialActionDataAbstract):  # type: ignore[name-defined]
        def __init__(self, model: Any) -> None:
            croc.DifferentialActionDataAbstract.__init__(self, model)
            self.robot_data = shared
            self.q: np.ndarray | None = None  # this node's last configuration

    class ClosedChainAction(croc.DifferentialActionModelAbstract):  # type: ignore[name-defined]
        def __init__(self) -> None:
            croc.DifferentialActionModelAbstract.__init__(self, croc.StateVector(2 * n), n, 0)
            self.robot, self.costs, self.friction = robot, list(costs), friction
            lim = _torque_limits(torque_limit, n)
            if lim is not None:
                self.u_lb, self.u_ub = -lim, lim

        def createData(self) -> Any:  # noqa: N802 - Crocoddyl's name
            return _Data(self)

        def _assemble(self, data: Any, x: np.ndarray) -> np.ndarray:
            q = robot.full_configuration(x[:n], q_guess=data.q, data=data.robot_data)
            data.q = q
            return q

        def _net(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
            return u if self.friction is None else u - self.friction.torque(x[n:])

        def calc(self, data: Any, x: np.ndarray, u: np.ndarray | None = None) -> None:
            x = np.asarray(x, dtype=float)
            q = self._assemble(data, x)
            if u is not None:
                u = np.asarray(u, dtype=float)
                data.xout = robot.forward_dynamics(
                    x[:n], x[n:], self._net(x, u), q_guess=q, data=data.robot_data
                )
            p = CostPoint(robot, data.robot_data, q, x, u)
            cost = 0.0
            for c in self.costs:
                if c.uses_control and u is None:
                    continue
                r = c.residual(p)[0]
                cost += 0.5 * float(np.sum(c.weight * r * r))
            data.cost = cost

        def calcDiff(  # noqa: N802 - Crocoddyl's name
            self, data: Any, x: np.ndarray, u: np.ndarray | None = None
        ) -> None:
            x = np.asarray(x, dtype=float)
            q = self._assemble(data, x)
            Lx, Lxx = np.zeros(2 * n), np.zeros((2 * n, 2 * n))
            Lu, Luu, Lxu = np.zeros(n), np.zeros((n, n)), np.zeros((2 * n, n))
            if u is not None:
                u = np.asarray(u, dtype=float)
                D = robot.forward_dynamics_derivatives(
                    x[:n], x[n:], self._net(x, u), q_guess=q, data=data.robot_data
                )
                dqd = D.dqdd_dqd
                if self.friction is not None:
                    dqd = dqd - D.dqdd_dtau * _friction_slope(self.friction, x[n:])
                data.Fx = np.hstack((D.dqdd_dq, dqd))
                data.Fu = D.dqdd_dtau
            p = CostPoint(robot, data.robot_data, q, x, u)
            for c in self.costs:
                if c.uses_control and u is None:
                    continue
                r, Jx, Ju = c.residual(p)
                wr = c.weight * r
                if Jx is not None:
                    WJx = (c.weight * Jx.T).T if c.weight.ndim else c.weight * Jx
                    Lx += Jx.T @ wr
                    Lxx += Jx.T @ WJx
                if Ju is not None:
                    WJu = (c.weight * Ju.T).T if c.weight.ndim else c.weight * Ju
                    Lu += Ju.T @ wr
                    Luu += Ju.T @ WJu
                    if Jx is not None:
                        Lxu += Jx.T @ WJu
            data.Lx, data.Lxx = Lx, Lxx
            if u is not None:
                data.Lu, data.Luu, data.Lxu = Lu, Luu, Lxu

    return ClosedChainAction()


# -- point-to-point motion planning ---------------------------------------------------------


@dataclass(frozen=True)
class MotionPlan:
    """An optimal motion: the nodes of the solved problem and how the solve went.

    Attributes:
        t: Node times (N+1,) [s].
        q_a: Actuated coordinates at the nodes (N+1, n_a).
        qd_a: Actuated rates at the nodes (N+1, n_a).
        tau: Efforts, held over each interval (N, n_a) [N m or N].
        X: Task poses at the nodes (N+1, task_dim).
        Xd: Task velocities at the nodes (N+1, task_dim), ``J_X W qd_a``.
        q: Assembled configurations at the nodes (N+1, nq), Pinocchio order.
        cost: The optimal cost.
        iterations: The solver's iterations.
        converged: Whether the solver met its stopping criterion.
        solver: ``"FDDP"`` or ``"BoxFDDP"`` (with effort limits).
        integrator: ``"rk4"`` or ``"euler"``.
        settings: The problem's weights and options, JSON-serialisable.
    """

    t: np.ndarray
    q_a: np.ndarray
    qd_a: np.ndarray
    tau: np.ndarray
    X: np.ndarray
    Xd: np.ndarray
    q: np.ndarray
    cost: float
    iterations: int
    converged: bool
    solver: str
    integrator: str
    settings: dict[str, Any]

    @property
    def dt(self) -> float:
        """The node interval [s]."""
        return float(self.t[1] - self.t[0])

    def torque_rms(self) -> np.ndarray:
        """RMS effort per joint over the motion (n_a,) (each interval held, equal lengths)."""
        return np.sqrt((self.tau**2).mean(axis=0))

    def torque_peak(self) -> np.ndarray:
        """Largest absolute effort per joint (n_a,)."""
        return np.abs(self.tau).max(axis=0)

    def effort_at(self, t: float) -> np.ndarray:
        """The planned effort held at time ``t`` (zero-order hold; the last after the end).

        Args:
            t: Time [s].
        """
        k = min(max(int(math.floor(t / self.dt + 1e-9)), 0), len(self.tau) - 1)
        return self.tau[k].copy()

    def trajectory(self) -> PlannedTrajectory:
        """The plan as a task trajectory the controllers track (a :class:`PlannedTrajectory`)."""
        return PlannedTrajectory(self)


class PlannedTrajectory:
    """A :class:`MotionPlan`'s task poses as a trajectory: cubic Hermite between its nodes.

    Positions and velocities are the plan's at the nodes (``Xdot = J_X W
    qd_a``), accelerations the spline's (piecewise linear); at rest before
    ``t = 0`` and after the end. A :class:`planar_pm.Trajectory` for
    :func:`planar_pm.simulate` and the controllers.

    Args:
        plan: The plan.
    """

    def __init__(self, plan: MotionPlan) -> None:
        from scipy.interpolate import CubicHermiteSpline

        self.plan = plan
        self._spline = CubicHermiteSpline(plan.t, plan.X, plan.Xd, axis=0)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        self._end = float(plan.t[-1])

    def __repr__(self) -> str:
        return f"PlannedTrajectory({len(self.plan.t) - 1} intervals, {self._end:g} s)"

    def _clip(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ts = np.asarray(t, dtype=float)
        return np.clip(ts, 0.0, self._end), (ts < 0.0) | (ts > self._end)

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``X(t)``.

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        return self._spline(self._clip(t)[0])

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Xdot(t)`` (zero outside the plan).

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        tc, out = self._clip(t)
        v = self._d1(tc)
        v[out] = 0.0
        return v

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Xddot(t)`` (zero outside the plan).

        Args:
            t: Time [s], a number or an array (N,) (then one row per time).
        """
        tc, out = self._clip(t)
        a = self._d2(tc)
        a[out] = 0.0
        return a


def _torque_limits(torque_limit: object, n: int) -> np.ndarray | None:
    """``torque_limit`` as ``n`` limits (a number: the same for every joint), or ``None``.

    Raises:
        InvalidParametersError: Not a number or ``n`` numbers, each > 0 and finite.
    """
    if torque_limit is None:
        return None
    try:
        lim = np.asarray(torque_limit, dtype=float)
    except (TypeError, ValueError):
        lim = np.full(1, np.nan)
    if lim.ndim > 1 or lim.size not in (1, n):
        raise InvalidParametersError(
            "torque_limit", torque_limit, f"expected a number or {n} (one per actuated joint)"
        )
    lim = np.broadcast_to(lim.reshape(-1), (n,)).copy()
    if not (np.isfinite(lim).all() and (lim > 0).all()):
        raise InvalidParametersError("torque_limit", torque_limit, "limits must be > 0 and finite")
    return lim


def plan_motion(
    robot: ParallelRobot,
    X_start: object,
    X_goal: object,
    duration: float,
    *,
    dt: float = 0.01,
    torque_weight: float = 1.0,
    rate_weight: float = 1e-2,
    goal_weight: float = 1e8,
    rest_weight: float = 1e4,
    margin: float | None = 0.05,
    margin_weight: float = 1e4,
    torque_limit: object = None,
    friction: Any = None,
    integrator: str = "rk4",
    max_iter: int = 100,
    modes: object = None,
) -> MotionPlan:
    """Plan a motion from rest at ``X_start`` to rest at ``X_goal`` in ``duration``, least effort.

    The problem (Crocoddyl, :func:`action_model`, ``N = duration / dt``
    intervals): running cost ``0.5 (w_tau ||tau_a||^2 + w_rate ||qd_a||^2)``
    and the :class:`SingularityMarginCost` (``margin=None``: off),
    integrated over each interval; terminal cost ``0.5 (w_goal ||X -
    X_goal||^2 + w_rest ||qd_a||^2)``. FDDP, or Box-FDDP with
    ``torque_limit``, warm-started on the quintic path between the poses
    (:class:`planar_pm.Quintic`) and the efforts of its inverse dynamics.

    Args:
        robot: Any :class:`planar_pm.ParallelRobot` with a task frame.
        X_start: Start pose (task_dim,), at rest.
        X_goal: Goal pose (task_dim,), reached at rest.
        duration: Travel time [s].
        dt: Node interval [s] (``duration / dt`` rounded to whole intervals).
        torque_weight: ``w_tau`` [1/(N m)^2].
        rate_weight: ``w_rate`` on the actuated rates along the way.
        goal_weight: ``w_goal`` on the final pose error.
        rest_weight: ``w_rest`` on the final rates.
        margin: The singularity margins' threshold ``m_0``, or ``None``.
        margin_weight: The barrier's weight.
        torque_limit: ``|tau_a| <= limit`` (Box-FDDP), or ``None``.
        friction: A :class:`planar_pm.Friction` in the model, or ``None``.
        integrator: ``"rk4"`` (default) or ``"euler"`` (Crocoddyl's
            semi-implicit Euler).
        max_iter: Solver iterations at most.
        modes: Working mode of the start and the warm start, as
            :meth:`planar_pm.ParallelRobot.pose_configuration`.

    Returns:
        The :class:`MotionPlan`.

    Raises:
        InvalidInputError: Bad arguments, or Crocoddyl missing.
        ReferencePathError: The warm start's quintic path leaves the workspace.
        InvalidParametersError: A bad weight, ``dt``, ``integrator`` or
            ``torque_limit`` (a number or one per actuated joint, > 0).
        PlanningError: The solver did not converge in ``max_iter``, or a step
            of it failed (a trial state where the chain does not assemble):
            its ``plan`` is the last iterate (``None`` where that does not
            assemble either), the step's error the ``__cause__``.
    """
    croc = _crocoddyl()
    from planar_pm.sim.trajectory import JointReference, Quintic

    if not isinstance(robot, ParallelRobot) or not robot.has_task:
        raise InvalidInputError("robot", robot, "expected a planar_pm robot with a task frame")
    m = robot.task_dim
    Xs = as_vector(X_start, m, "X_start")
    Xg = as_vector(X_goal, m, "X_goal")
    duration = positive_parameter("duration", duration, what="the motion's duration [s]")
    dt = positive_parameter("dt", dt, what="the node interval [s]")
    N = int(round(duration / dt))
    if N < 2:
        raise InvalidParametersError("dt", dt, f"fewer than two intervals in {duration} s")
    dt = duration / N
    if integrator not in ("rk4", "euler"):
        raise InvalidParametersError("integrator", integrator, "expected 'rk4' or 'euler'")
    max_iter = int(as_number(max_iter, "max_iter", minimum=1.0))
    n = robot.n_active
    lim = _torque_limits(torque_limit, n)
    weights = {
        "torque_weight": torque_weight,
        "rate_weight": rate_weight,
        "goal_weight": goal_weight,
        "rest_weight": rest_weight,
        "margin_weight": margin_weight,
    }
    for key, value in weights.items():
        as_number(value, key, minimum=0.0)

    # the warm start: the quintic path and its inverse dynamics
    ref = JointReference(robot, Quintic(tuple(Xs), tuple(Xg), duration), modes)
    t = dt * np.arange(N + 1)
    table = ref.tabulate(t, check=True)
    q_prev = robot.pose_configuration(Xs, modes)
    tau0 = []
    for k in range(N):
        tau, q_prev = robot.inverse_dynamics_and_configuration(
            table.q[k], table.qd[k], table.qdd[k], q_guess=q_prev
        )
        tau0.append(tau)

    running: list[CostTerm] = [
        TorqueCost(torque_weight),
        StateCost(np.zeros(2 * n), np.r_[np.zeros(n), np.full(n, rate_weight)]),
    ]
    if margin is not None:
        running.append(SingularityMarginCost(margin, margin_weight))
    terminal: list[CostTerm] = [
        TaskPoseCost(Xg, goal_weight),
        StateCost(np.zeros(2 * n), np.r_[np.zeros(n), np.full(n, rest_weight)]),
    ]
    dam = action_model(robot, running, friction=friction, torque_limit=torque_limit)
    dam_T = action_model(robot, terminal, friction=friction)

    def integrated(model: Any, h: float) -> Any:
        if integrator == "rk4":
            return croc.IntegratedActionModelRK(model, croc.RKType.four, h)
        return croc.IntegratedActionModelEuler(model, h)

    x0 = np.concatenate((table.q[0], np.zeros(n)))
    problem = croc.ShootingProblem(x0, [integrated(dam, dt)] * N, integrated(dam_T, 0.0))
    boxed = lim is not None
    solver = croc.SolverBoxFDDP(problem) if boxed else croc.SolverFDDP(problem)
    xs = [np.concatenate((table.q[k], table.qd[k])) for k in range(N + 1)]
    us = [np.asarray(tau0[k], dtype=float) for k in range(N)]
    if lim is not None:
        us = [np.clip(u, -lim, lim) for u in us]
    settings: dict[str, Any] = {
        **{key: float(value) for key, value in weights.items()},
        "margin": margin,
        "torque_limit": None if lim is None else lim.tolist(),
        "X_start": Xs.tolist(),
        "X_goal": Xg.tolist(),
        "duration": duration,
        "dt": dt,
        "max_iter": max_iter,
    }

    def iterate(converged: bool) -> MotionPlan:
        """The solver's current iterate as a plan."""
        XS, US = np.array(solver.xs), np.array(solver.us)
        q = np.empty((N + 1, robot.nq))
        X = np.empty((N + 1, m))
        Xd = np.empty((N + 1, m))
        q_prev = robot.pose_configuration(Xs, modes)
        for k in range(N + 1):
            q_prev = q[k] = robot.full_configuration(XS[k, :n], q_guess=q_prev)
            X[k] = robot.task_pose(q[k])
            Xd[k] = robot.actuated_task_jacobian(q[k]) @ XS[k, n:]
        return MotionPlan(
            t=t,
            q_a=XS[:, :n],
            qd_a=XS[:, n:],
            tau=US,
            X=X,
            Xd=Xd,
            q=q,
            cost=float(solver.cost),
            iterations=int(solver.iter),
            converged=converged,
            solver="BoxFDDP" if boxed else "FDDP",
            integrator=integrator,
            settings=settings,
        )

    try:
        converged = bool(solver.solve(xs, us, max_iter, False))
    except PlanarPMError as exc:  # a trial step the chain does not assemble in, say
        try:
            last: MotionPlan | None = iterate(False)
        except PlanarPMError:
            last = None
        raise PlanningError(
            f"the solver's step at iteration {solver.iter} failed ({type(exc).__name__}: "
            f"{exc}): a looser torque_limit, a longer duration or a smaller dt",
            last,
        ) from exc
    plan = iterate(converged)
    if not converged:
        raise PlanningError(
            f"the solver did not converge in {max_iter} iterations (cost {solver.cost:.6g}, "
            f"stop {solver.stop:.3g}): raise max_iter, or relax the weights",
            plan,
        )
    return plan
