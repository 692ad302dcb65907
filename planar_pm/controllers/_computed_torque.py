"""What the three computed-torque laws share (internal).

Every law of the paper has the form ``tau_a = M_a u + C_a qd_a`` with the
controller's *nominal* model: CTC (eq. 60) with ``u = qdd_da + Kv edot + Kp
e``, SCTC (eq. 61) and ASCTC (eq. 37, where ``tau_cp + tau_er = M_a (rho_hat
+ theta_hat)``) with their own ``u``. So one call of the projected inverse
dynamics, ``robot.projected_inverse_dynamics(q, qd_a, u)``, gives the
torque, without forming ``M_a`` or ``C_a``.

The controller measures ``q_a`` only; it closes the loops itself by forward
kinematics of the nominal robot, starting from a linear extrapolation of its
last two poses (one control period ahead), which keeps Newton to one or two
steps and on the assembly mode of the start.
"""

from __future__ import annotations

import math

import numpy as np

from planar_pm.controllers.base import Controller
from planar_pm.errors import InvalidParametersError
from planar_pm.robot import Robot


def gain(name: str, value: object) -> np.ndarray:
    """A positive diagonal gain: a number or three, as a (3,) array."""
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    except (TypeError, ValueError):
        raise InvalidParametersError(name, value, "expected a number or three numbers") from None
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise InvalidParametersError(name, value, "gains must be > 0 and finite")
    return arr


def positive(name: str, value: float, allow_zero: bool = False) -> float:
    """A positive (or non-negative) finite scalar."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParametersError(name, value, "expected a number") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InvalidParametersError(name, value, "must be > 0 and finite")
    return v


class ComputedTorque(Controller):
    """Base of CTC, SCTC and ASCTC: the nominal robot, gains, pose tracking."""

    def __init__(self, robot: Robot, Kp: object, Kv: object, dt: float) -> None:
        super().__init__(dt)
        if not isinstance(robot, Robot):
            raise InvalidParametersError("robot", robot, "expected a planar_pm.Robot")
        self.robot = robot
        self.Kp = gain("Kp", Kp)
        self.Kv = gain("Kv", Kv)
        self._X1: np.ndarray | None = None
        self._X2: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the tracked poses."""
        self._X1 = self._X2 = None

    def guess(self) -> np.ndarray | None:
        """Where forward kinematics starts: the last pose, extrapolated one period."""
        if self._X1 is None:
            return None
        if self._X2 is None:
            return self._X1
        return 2.0 * self._X1 - self._X2

    def torque(self, q_a: np.ndarray, qd_a: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``M_a u + C_a qd_a`` of the nominal model at the measured state."""
        tau, X = self.robot.inverse_dynamics_and_pose(q_a, qd_a, u, self.guess())
        self._X2, self._X1 = self._X1, X
        return tau
