"""Conventional computed torque control (the paper's eq. 60)."""

from __future__ import annotations

from typing import Any

import numpy as np

from planar_pm.control._computed_torque import ComputedTorque
from planar_pm.control.base import CompiledLaw, law_arrays
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError
from planar_pm.sim.trajectory import ReferenceSample


class CTC(ComputedTorque):
    r"""Computed torque control, eq. 60.

    .. math::

        \tau_a = \hat M_a (\ddot q_{da} + K_v \dot e + K_p e) + \hat C_a \dot q_a + \hat g_a,
        \qquad e = q_{da} - q_a \ \text{(eq. 31)}

    with the nominal model's ``M_a``, ``C_a`` (eq. 27) and ``g_a`` at the
    measured state. The paper's robot is horizontal and eq. 60 has no
    gravity term; ``g_a`` (zero for the 3-RRR) is the projected gravity of a
    robot that stands in a vertical plane, such as the five-bar.

    Args:
        robot: The controller's nominal robot.
        Kp: Proportional gain [1/s^2], a number or one per actuated joint
            (default: the robot kind's; the paper's 50).
        Kv: Derivative gain [1/s] (default: the kind's; the paper's 25).
        dt: Sampling period [s].
    """

    name = "ctc"

    def __init__(
        self, robot: ParallelRobot, Kp: object = None, Kv: object = None, dt: float = 1e-3
    ) -> None:
        super().__init__(robot, Kp, Kv, dt)
        self._e = np.zeros(self.n)

    def step(
        self, t: float, q_a: np.ndarray, qd_a: np.ndarray, ref: ReferenceSample | None
    ) -> np.ndarray:
        """Eq. 60 at the measured ``(q_a, qd_a)``.

        Args:
            t: Time [s]; not read (the reference carries the time).
            q_a: Measured actuated coordinates (n_a,) [rad or m].
            qd_a: Measured actuated rates (n_a,) [rad/s or m/s].
            ref: The reference at ``t``; required (``None`` raises
                :class:`planar_pm.InvalidInputError`).
        """
        if ref is None:
            raise InvalidInputError("ref", ref, "CTC needs a reference")
        e = ref.q - q_a
        u = ref.qdd + self.Kv * (ref.qd - qd_a) + self.Kp * e
        self._e = e
        return self.torque(q_a, qd_a, u)

    def signals(self) -> dict[str, np.ndarray]:
        """``e``: the tracking error used (n_a,)."""
        return {"e": self._e}

    def _compiled_law(self, table: Any) -> CompiledLaw | None:
        """Eq. 60 in C++ (``csrc/closed_loop.hpp``), on this controller's compiled chain."""
        chain = self._law_chain() if self._own(CTC, *self._LAW_METHODS) else None
        if chain is None:
            return None
        params, _ = self._law_common()
        params.update(law_arrays(Kp=self.Kp, Kv=self.Kv))
        return CompiledLaw(0, chain, params, self._law_state(), (("e", (self.n,)),))

    def _law_state(self) -> dict[str, np.ndarray]:
        """The compiled law's state: the tracked configurations and ``e``."""
        state = self._law_common()[1]
        state.update(law_arrays(e=self._e))
        return state

    def _load_law_state(self, state: dict[str, np.ndarray], law: CompiledLaw, row: int) -> None:
        """The tracked configurations and ``e``."""
        self._load_common(state)
        self._e = state["e"].reshape(-1).copy()
