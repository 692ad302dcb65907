r"""The closed-chain plant: the *true* robot integrated in all 9 coordinates.

The plant stands in for the paper's SimMechanics model. It shares no dynamics
code with the controllers: the controllers project a nominal model onto the
active joints (:meth:`planar_pm.Robot.inverse_dynamics`), the plant integrates
the open chain of its own robot with Pinocchio's constrained dynamics,

.. math::

    \begin{bmatrix} M_o & G^T \\ G & 0 \\end{bmatrix}
    \begin{bmatrix} \\ddot q \\ -\\lambda \\end{bmatrix} =
    \begin{bmatrix} S^T (\tau_a - F_a(\\dot q_a) - d_a(t)) - h(q, \\dot q) \\
                    -\\dot G \\dot q - K_d G \\dot q - K_p \\phi(q) \\end{bmatrix},

(``pin.constraintDynamics`` with three 3-D point constraints ``tip_i = C_i``,
the redundant z rows handled by its proximal solver), plus friction and a
disturbance at the active joints (the paper's eqs. 28, 63), and optional
torque limits. Integration is fixed-step RK4 with the torque held over the
step.

Drift control: the acceleration-level constraint ``G qdd = -Gdot qd`` is
exact, so RK4 keeps the loops closed to its truncation error; Baumgarte
stabilisation (``Kp``, ``Kd``) inside the constrained dynamics pulls any
drift back, and when the residual still exceeds ``project_tol`` the state is
projected onto the constraint manifold (``q_a``, ``qd_a`` kept; ``X`` and
``q_p`` re-solved by forward kinematics of the true geometry; dependent rates
set to ``W qd_a``). Measured on the paper's robot: over 2 s of free motion the
residual stays at 2e-15 m and the kinetic energy is conserved to 2e-14
relative (``tests/test_plant.py``); the projection, which costs as much as
half a step, is then never triggered.

Step size: the default 1 ms matches the 1 kHz controllers. Against a 10x
finer step (CTC, 2 s, ``benchmarks/bench_simulation.py``) the joint angles
differ by 9e-9 rad with the smoothed friction of the authors' model, and by
1e-5 rad with the exact sign of eq. 63, whose discontinuity at zero velocity
makes any fixed step first order there.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planar_pm import kinematics
from planar_pm._checks import as_vector
from planar_pm.constrained import ConstrainedDynamics
from planar_pm.errors import AssemblyError, InvalidParametersError, SimulationError
from planar_pm.friction import Friction
from planar_pm.robot import Robot

Disturbance = Callable[[float], np.ndarray]


@dataclass(frozen=True)
class StepDisturbance:
    """A constant torque at the active joints switched on at ``t0``.

    The authors' model (paper-notes.md) uses 0.001 N m at t = 0.5 s.

    Attributes:
        t0: Switch-on time [s].
        torque: Torque on each active joint after ``t0`` (3,) [N m].
    """

    t0: float = 0.5
    torque: tuple[float, float, float] = (0.001, 0.001, 0.001)

    def __call__(self, t: float) -> np.ndarray:
        """``d_a(t)`` (3,) [N m]."""
        return np.array(self.torque) if t >= self.t0 else np.zeros(3)


@dataclass(frozen=True)
class ConstantDisturbance:
    """A constant unmodelled torque ``d_a`` (3,) [N m] at the active joints."""

    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __call__(self, t: float) -> np.ndarray:
        """``d_a(t)`` (3,) [N m]."""
        return np.array(self.torque)


class Plant:
    """The closed chain of ``robot`` under torques at its active joints.

    Args:
        robot: The *true* robot (its own parameters; model error is a
            different :class:`planar_pm.RobotParams` than the controller's).
        friction: Active-joint friction (default: none).
        disturbance: ``d_a(t) -> (3,)`` [N m], added to the load (eq. 28).
        torque_limit: Symmetric saturation of the commanded torques [N m],
            a number or three; ``None`` for none.
        baumgarte: ``(Kp, Kd)`` of the Baumgarte stabilisation [1/s^2, 1/s].
        project_tol: Loop-closure residual [m] above which a step ends with a
            projection onto the constraint manifold; ``0`` projects always,
            ``inf`` never.
        residual_tol: Loop-closure residual [m] beyond which :meth:`step`
            raises (the chain came apart).
    """

    def __init__(
        self,
        robot: Robot,
        friction: Friction | None = None,
        disturbance: Disturbance | None = None,
        torque_limit: float | tuple[float, float, float] | None = None,
        baumgarte: tuple[float, float] = (100.0, 20.0),
        project_tol: float = 1e-11,
        residual_tol: float = 1e-6,
    ) -> None:
        self.robot = robot
        self.friction = friction if friction is not None else Friction.none()
        self.disturbance = disturbance
        if torque_limit is None:
            self.torque_limit = None
        else:
            lim = np.broadcast_to(np.asarray(torque_limit, dtype=float), (3,)).copy()
            if not (np.isfinite(lim).all() and (lim > 0).all()):
                raise InvalidParametersError("torque_limit", torque_limit, "must be > 0 and finite")
            self.torque_limit = lim
        kp, kd = (float(b) for b in baumgarte)
        if not (math.isfinite(kp) and math.isfinite(kd) and kp >= 0 and kd >= 0):
            raise InvalidParametersError("baumgarte", baumgarte, "gains must be >= 0 and finite")
        self.baumgarte = (kp, kd)
        self.project_tol = float(project_tol)
        self.residual_tol = float(residual_tol)
        self.projections = 0  # how many steps ended with a projection
        model = robot.model
        self._model = model
        self._dynamics = ConstrainedDynamics(robot, baumgarte=(kp, kd))
        self._data = model.createData()
        self._ia = robot.pinocchio_index[:3].copy()
        self._ia_list = [int(j) for j in self._ia]
        self._iu = robot.pinocchio_index[3:].copy()
        self._ix = robot.pinocchio_index[6:].copy()
        self._tau = np.zeros(model.nv)
        self.q = np.zeros(model.nq)  # Pinocchio order
        self.v = np.zeros(model.nv)
        self.t = 0.0
        self.last_applied = np.zeros(3)

    # -- state -------------------------------------------------------------------

    def reset(self, X0: object, Xdot0: object = (0.0, 0.0, 0.0), modes: object = None) -> None:
        """Assemble the chain at platform pose ``X0`` moving with ``Xdot0``.

        ``q_a`` by inverse kinematics in the working mode ``modes``;
        ``qd_a = J_oz Xdot0`` (eq. 12) and the dependent rates by ``W``.

        Raises:
            UnreachablePoseError: ``X0`` is out of reach.
            SingularConfigurationError: ``X0`` is singular.
        """
        robot = self.robot
        q = robot.check_pose(X0, modes)
        Xd = as_vector(Xdot0, 3, "Xdot0")
        qd_a = robot.jacobians(q, source="analytic").J_oz @ Xd
        self.q = robot.to_pinocchio(q)
        self.v = robot.to_pinocchio(robot.velocity_map(q) @ qd_a)
        self.t = 0.0
        self.projections = 0
        self.last_residual = self.residual()

    @property
    def configuration(self) -> np.ndarray:
        """Open-chain coordinates ``[q_a, q_p, X]`` (9,), paper order."""
        return self.robot.from_pinocchio(self.q)

    @property
    def velocity(self) -> np.ndarray:
        """Open-chain velocity (9,), paper order."""
        return self.robot.from_pinocchio(self.v)

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """What the controller sees: ``(q_a, qd_a)`` [rad, rad/s]."""
        return self.q.take(self._ia), self.v.take(self._ia)

    def pose(self) -> np.ndarray:
        """Platform pose ``X`` (3,) [m, m, rad]."""
        return self.q.take(self._ix)

    def kinetic_energy(self) -> float:
        """``v^T M_o v / 2`` of the open chain [J] (equals ``T`` of the closed chain)."""
        M = pin.crba(self._model, self._data, self.q)
        return 0.5 * float(self.v @ M @ self.v)

    def residual(self) -> float:
        """Max-norm of the loop-closure residual ``tip_i - C_i`` [m] (closed form)."""
        return kinematics.loop_residual(
            self.robot.geometry, self.q.take(self.robot.pinocchio_index)
        )

    # -- dynamics ------------------------------------------------------------------

    def applied_torque(self, tau_a: np.ndarray) -> np.ndarray:
        """The commanded torque after the torque limits (3,) [N m]."""
        if self.torque_limit is None:
            return tau_a
        return np.clip(tau_a, -self.torque_limit, self.torque_limit)

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau_a: np.ndarray, t: float) -> np.ndarray:
        """``qdd`` (nv,), Pinocchio order, of the constrained chain with friction."""
        tau = self._tau
        friction = self.friction.scalar
        d = self.disturbance(t) if self.disturbance is not None else None
        for k, j in enumerate(self._ia_list):
            load = tau_a[k] - friction(v[j])
            tau[j] = load if d is None else load - d[k]
        return self._dynamics(q, v, tau)

    def step(self, tau_a: object, dt: float) -> None:
        """Advance ``dt`` seconds by one RK4 step with ``tau_a`` held (ZOH).

        Raises:
            SimulationError: Non-finite state, or the loop came apart.
        """
        tau = self.applied_torque(as_vector(tau_a, 3, "tau_a"))
        self.last_applied = tau
        q, v, t = self.q, self.v, self.t
        f = self.acceleration
        h = dt
        # Every joint is 1-DOF revolute or prismatic (Robot checks nq == nv ==
        # 9), so the configuration space is Euclidean: q + v dt integrates.
        k1 = f(q, v, tau, t)
        v2 = v + (0.5 * h) * k1
        k2 = f(q + (0.5 * h) * v, v2, tau, t + 0.5 * h)
        v3 = v + (0.5 * h) * k2
        k3 = f(q + (0.5 * h) * v2, v3, tau, t + 0.5 * h)
        v4 = v + h * k3
        k4 = f(q + h * v3, v4, tau, t + h)
        q_new = q + (h / 6.0) * (v + 2.0 * (v2 + v3) + v4)
        v_new = v + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        if not (math.isfinite(q_new.sum()) and math.isfinite(v_new.sum())):
            raise SimulationError(f"non-finite plant state at t = {t + h:.6g} s", t=t + h)
        self.q, self.v, self.t = q_new, v_new, t + h
        res = self.residual()
        if res > self.project_tol:
            self._project()
            self.projections += 1
            res = self.residual()
        if res > self.residual_tol:
            raise SimulationError(
                f"loop-closure residual {res:.3g} m exceeds {self.residual_tol:.3g} m "
                f"at t = {self.t:.6g} s",
                t=self.t,
            )
        self.last_residual = res

    def _project(self) -> None:
        """Back onto the constraint manifold: keep ``q_a``, ``qd_a``; re-solve the rest."""
        try:
            self.q, self.v = self.robot.project_state(self.q, self.v)
        except AssemblyError as exc:
            raise SimulationError(f"plant does not assemble at t = {self.t:.6g} s: {exc}") from exc
