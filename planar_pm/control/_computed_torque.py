"""What the three computed-torque laws share (internal).

Every law of the paper has the form ``tau_a = M_a u + C_a qd_a`` with the
controller's *nominal* model: CTC (eq. 60) with ``u = qdd_da + Kv edot + Kp
e``, SCTC (eq. 61) and ASCTC (eq. 37, where ``tau_cp + tau_er = M_a (rho_hat
+ theta_hat)``) with their own ``u``. So one call of the projected inverse
dynamics of the nominal robot (:meth:`planar_pm.State.inverse_dynamics`)
gives the effort, without forming ``M_a`` or ``C_a``, for any robot.

The controller measures ``q_a`` only; it closes the loops itself by forward
kinematics of the nominal robot, starting from a linear extrapolation of its
last two full configurations (one control period ahead), which keeps Newton
to one or two steps and on the assembly mode of the start. It computes on
its own :class:`planar_pm.RobotData`, never the plant's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planar_pm._checks import gain
from planar_pm.control.base import Controller, law_arrays
from planar_pm.core.numerics import FK_TOL
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidParametersError


class ComputedTorque(Controller):
    """Base of CTC, SCTC and ASCTC: the nominal robot, gains, configuration tracking.

    Args:
        robot: The controller's nominal robot (any :class:`planar_pm.ParallelRobot`).
        Kp, Kv: Gains, a number or one per actuated joint; ``None``: the
            robot kind's default (:attr:`planar_pm.ParallelRobot.defaults`).
        dt: Sampling period [s].
    """

    needs_reference = True

    def __init__(self, robot: ParallelRobot, Kp: object, Kv: object, dt: float) -> None:
        super().__init__(dt)
        if not isinstance(robot, ParallelRobot):
            raise InvalidParametersError("robot", robot, "expected a planar_pm robot")
        self.robot = robot
        self.n = robot.n_active
        d = robot.defaults
        self.Kp = gain("Kp", d.Kp if Kp is None else Kp, self.n)
        self.Kv = gain("Kv", d.Kv if Kv is None else Kv, self.n)
        self._data = robot.create_data()
        self._q1: np.ndarray | None = None
        self._q2: np.ndarray | None = None

    def settings(self) -> dict[str, object]:
        """Class, ``dt`` and the gains."""
        return {**super().settings(), "Kp": self.Kp.tolist(), "Kv": self.Kv.tolist()}

    def reset(self) -> None:
        """Forget the tracked configurations."""
        self._q1 = self._q2 = None

    def initialize(self, q0: np.ndarray) -> None:
        """Start forward kinematics from the plant's configuration (its assembly mode).

        Ignored when ``q0`` does not fit the nominal robot (another structure).
        """
        q = np.asarray(q0, dtype=float)
        if q.shape == (self.robot.nq,) and np.isfinite(q).all():
            self._q1, self._q2 = q.copy(), None

    def guess(self) -> np.ndarray | None:
        """Where forward kinematics starts: the last configuration, extrapolated one period."""
        if self._q1 is None:
            return None
        if self._q2 is None:
            return self._q1
        return 2.0 * self._q1 - self._q2

    #: What a subclass's compiled law must not find replaced on the instance.
    _LAW_METHODS = ("step", "torque", "guess", "signals", "coupled_errors")

    def _law_chain(self) -> Any:
        """The nominal robot's compiled chain of this controller's data, or ``None``."""
        return self.robot._compiled_chain(self._data)

    def _law_common(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The parameters and state every computed-torque law shares (the guess's)."""
        r = self.robot
        nq = r.nq
        params = law_arrays(
            dt=self.dt,
            tol=FK_TOL,
            max_iter=50,
            home=getattr(r, "_compiled_home", r.home_configuration),
        )
        state = law_arrays(
            has=[self._q1 is not None, self._q2 is not None],
            q1=self._q1 if self._q1 is not None else np.zeros(nq),
            q2=self._q2 if self._q2 is not None else np.zeros(nq),
        )
        return params, state

    def _load_common(self, state: dict[str, np.ndarray]) -> None:
        """The tracked configurations from a compiled law's state."""
        has = state["has"].reshape(-1)
        self._q1 = state["q1"].reshape(-1).copy() if has[0] else None
        self._q2 = state["q2"].reshape(-1).copy() if has[1] else None

    def torque(self, q_a: np.ndarray, qd_a: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``M_a u + C_a qd_a + g_a`` of the nominal model at the measured state."""
        tau, q = self.robot.inverse_dynamics_and_configuration(
            q_a, qd_a, u, q_guess=self.guess(), data=self._data
        )
        self._q2, self._q1 = self._q1, q
        return tau
