r"""Slotine-Li adaptive control in actuated coordinates, on the closed chain's regressor.

Not the paper's law (its adaptive controller is ASCTC, with RBF networks):
the classical regressor-based one (Slotine and Li 1987), for any robot the
core loads. With the tracking error ``e = q_d - q_a``:

.. math::

    v_r = \dot q_d + \Lambda e,\qquad a_r = \ddot q_d + \Lambda \dot e,\qquad
    s = \dot q_a - v_r,

    \tau_a = Y_a(q, \dot q_a, v_r, a_r)\, \hat\theta - K s,\qquad
    \dot{\hat\theta} = -\Gamma\, Y_a^T s,

with ``Y_a`` the base regressor of
:meth:`planar_pm.ParallelRobot.slotine_li_regressor` (``Y_a theta = M_a a_r
+ C_a v_r + g_a``, ``C_a`` the Christoffel form of ``M_a``: ``C_a(qd) v`` is
symmetric in ``qd`` and ``v``, so it is determined by the base parameters,
and ``Mdot_a - 2 C_a`` is skew) and ``theta_hat`` the base parameters
(:meth:`planar_pm.ParallelRobot.base_parameters`), starting at the nominal
model's. With ``M_a s' + C_a s = -K s + Y_a theta_err`` the function ``V =
s^T M_a s / 2 + theta_err^T Gamma^-1 theta_err / 2`` has ``V' = -s^T K s <=
0``. The update is integrated once per period (explicit Euler) and
projected on a box around the nominal values (each estimate within
``bound`` times its nominal magnitude of it), so that an estimate cannot
leave the physical side (an inertia cannot change sign).

Defaults: ``Lambda = Kp / Kv`` and ``K = Kv M_a`` at the home pose (the
kind's CTC gains: the same error dynamics near the home pose), ``Gamma =
gamma max(|theta_0|)^2 I`` (one rate for every estimate, in the units of the
largest; a scaling per estimate would slow the small inertias' adaptation a
hundredfold).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planar_pm._checks import gain, positive_parameter
from planar_pm.control._computed_torque import ComputedTorque
from planar_pm.control.base import CompiledLaw, law_arrays
from planar_pm.core import regressor as reg
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError
from planar_pm.sim.trajectory import ReferenceSample


class SlotineLi(ComputedTorque):
    r"""Slotine-Li adaptive control on the base regressor (module docstring).

    Args:
        robot: The controller's nominal robot: its structure (the regressor)
            and the start of the estimates.
        Lambda: ``Lambda`` [1/s], a number or one per actuated joint
            (default: the kind's ``Kp / Kv``).
        K: ``K`` [N m s/rad], a number or one per joint (default: the kind's
            ``Kv`` times the diagonal of ``M_a`` at the home pose).
        gamma: Adaptation gain scale (0 freezes the estimates: the
            passivity-based law of the nominal model).
        bound: Box of the projection: each estimate within ``bound |theta_0|``
            of its start ``theta_0`` (plus 1 % of the largest).
        dt: Sampling period [s].
    """

    name = "slotine_li"

    def __init__(
        self,
        robot: ParallelRobot,
        Lambda: object = None,
        K: object = None,
        gamma: float = 1.0,
        bound: float = 1.0,
        dt: float = 1e-3,
    ) -> None:
        super().__init__(robot, None, None, dt)
        n = self.n
        d = robot.defaults
        self.Lambda = gain(
            "Lambda", np.asarray(d.Kp) / np.asarray(d.Kv) if Lambda is None else Lambda, n
        )
        if K is None:
            X = robot.home_pose if robot.has_task else None
            q0 = robot.pose_configuration(X) if X is not None else robot.home_configuration
            Ma = robot.active_dynamics(q0[robot.active_index], np.zeros(n), q_guess=q0).M
            K = np.asarray(d.Kv) * np.diag(Ma)
        self.K = gain("K", K, n)
        self.gamma = positive_parameter("gamma", gamma, allow_zero=True)
        self.bound = positive_parameter("bound", bound)
        self.base = robot.base_parameters()
        self.theta0 = self.base.to_base(robot.inertial_parameters())
        scale = np.abs(self.theta0) + 0.01 * np.abs(self.theta0).max()
        #: ``Gamma`` (r,), a diagonal.
        self.Gamma = self.gamma * np.full(scale.size, scale.max() ** 2)
        self._lo = self.theta0 - self.bound * scale
        self._hi = self.theta0 + self.bound * scale
        #: The current estimates of the base parameters (r,).
        self.theta = self.theta0.copy()
        self._e = np.zeros(n)
        self._s = np.zeros(n)

    def reset(self) -> None:
        """Forget the tracked configurations and restart the estimates at the nominal values."""
        super().reset()
        self.theta = self.theta0.copy()

    def step(
        self, t: float, q_a: np.ndarray, qd_a: np.ndarray, ref: ReferenceSample | None
    ) -> np.ndarray:
        """``Y_a theta_hat - K s``, then one Euler step of the projected adaptation.

        Args:
            t: Time [s]; not read.
            q_a: Measured actuated coordinates (n_a,) [rad or m].
            qd_a: Measured actuated rates (n_a,) [rad/s or m/s].
            ref: The reference at ``t``; required.
        """
        if ref is None:
            raise InvalidInputError("ref", ref, "Slotine-Li tracks a reference")
        e = ref.q - q_a
        ed = ref.qd - qd_a
        v_r = ref.qd + self.Lambda * e
        a_r = ref.qdd + self.Lambda * ed
        s = qd_a - v_r
        r = self.robot
        st = r.state(q_a, qd_a, q_guess=self.guess(), data=self._data)
        self._q2, self._q1 = self._q1, st.q
        Y = self.base.base_regressor(reg.slotine_li_regressor(r, st, v_r, a_r))
        tau = Y @ self.theta - self.K * s
        if self.gamma > 0.0:
            self.theta = np.clip(self.theta - self.dt * self.Gamma * (Y.T @ s), self._lo, self._hi)
        self._e, self._s = e, s
        return tau

    def signals(self) -> dict[str, np.ndarray]:
        """``e`` (tracking error), ``s`` (sliding variable), ``theta`` (the estimates)."""
        return {"e": self._e, "s": self._s, "theta": self.theta.copy()}

    def settings(self) -> dict[str, object]:
        """Class, ``dt``, the gains and the base parameters' names."""
        return {
            "class": type(self).__name__,
            "dt": self.dt,
            "Lambda": self.Lambda.tolist(),
            "K": self.K.tolist(),
            "gamma": self.gamma,
            "bound": self.bound,
            "base_parameters": list(self.base.names),
        }

    def _compiled_law(self, table: Any) -> CompiledLaw | None:
        """The law and its projected adaptation in C++ (``csrc/closed_loop.hpp``).

        The regressor there is this module's: Pinocchio's
        ``computeJointTorqueRegressor`` three times and ``W^T``, at the
        configuration the nominal chain assembles.
        """
        chain = self._law_chain() if self._own(SlotineLi, *self._LAW_METHODS) else None
        if chain is None:
            return None
        params = self._law_common()[0]
        params.update(
            law_arrays(
                Lambda=self.Lambda,
                K=self.K,
                Gamma=self.Gamma,
                lo=self._lo,
                hi=self._hi,
                columns=self.base.columns,
                adapt=self.gamma > 0.0,
            )
        )
        n = (self.n,)
        signals = (("e", n), ("s", n), ("theta", (self.theta.size,)))
        return CompiledLaw(4, chain, params, self._law_state(), signals)

    def _law_state(self) -> dict[str, np.ndarray]:
        """The compiled law's state: the tracked configurations, ``e``, ``s``, the estimates."""
        state = self._law_common()[1]
        state.update(law_arrays(e=self._e, s=self._s, theta=self.theta))
        return state

    def _load_law_state(self, state: dict[str, np.ndarray], law: CompiledLaw, row: int) -> None:
        """The tracked configurations, ``e``, ``s`` and the estimates."""
        self._load_common(state)
        self._e = state["e"].reshape(-1).copy()
        self._s = state["s"].reshape(-1).copy()
        self.theta = state["theta"].reshape(-1).copy()
