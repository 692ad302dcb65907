"""Synchronized computed torque control (the paper's eqs. 31-36 and 61)."""

from __future__ import annotations

from typing import Any

import numpy as np

from planar_pm._checks import positive_parameter as positive
from planar_pm.control._computed_torque import ComputedTorque
from planar_pm.control.base import CompiledLaw, law_arrays
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError
from planar_pm.sim.trajectory import ReferenceSample

_RING: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _ring(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the next and previous joint on the ring of ``n`` joints."""
    if n not in _RING:
        k = np.arange(n)
        _RING[n] = ((k + 1) % n, (k - 1) % n)
    return _RING[n]


def sync_errors(e: np.ndarray) -> np.ndarray:
    """Synchronization errors, eq. 33, on the ring of the n joints: ``eps_i = e_i - e_{i+1}``.

    For three joints ``(e1 - e2, e2 - e3, e3 - e1)`` as printed; for two,
    ``(e1 - e2, e2 - e1)``; the last joint's successor is the first.

    Args:
        e: Tracking errors ``e = q_da - q_a`` (eq. 31), (..., n) [rad or m]
            (or their rates); the ring runs over the last axis.
    """
    return e - e[..., _ring(e.shape[-1])[0]]


def coupling(eps: np.ndarray) -> np.ndarray:
    """``Delta epsilon`` of eqs. 34-36 on the ring: ``eps_i - eps_{i-1}``.

    For three joints ``(eps1 - eps3, eps2 - eps1, eps3 - eps2)`` as printed.

    Args:
        eps: Synchronization errors of :func:`sync_errors` (..., n) [rad or m]
            (or their rates); the ring runs over the last axis.
    """
    return eps - eps[..., _ring(eps.shape[-1])[1]]


class SCTC(ComputedTorque):
    r"""Synchronized computed torque control, eqs. 31-36 and 61.

    With ``e = q_da - q_a`` (eq. 31), ``eps`` the synchronization errors
    (eq. 33) and ``Delta eps = (eps1 - eps3, eps2 - eps1, eps3 - eps2)``:

    .. math::

        e^* = e + \sigma \int_0^t \Delta\varepsilon\, dw \ \text{(34)},\quad
        \dot q^r_{da} = \dot q_{da} + \sigma \Delta\varepsilon \ \text{(35)},\quad
        \ddot q^r_{da} = \ddot q_{da} + \sigma \Delta\dot\varepsilon \ \text{(36)},

    .. math::

        \tau_a = \hat M_a (\ddot q^r_{da} + K_v \dot e^* + K_p e^*) + \hat C_a \dot q_a
        + \hat g_a \ \text{(61)},\qquad \dot e^* = \dot e + \sigma \Delta\varepsilon.

    ``g_a`` is the nominal model's projected gravity, zero for the paper's
    horizontal 3-RRR (eq. 61 has no such term), as in :class:`planar_pm.CTC`.

    Eq. 61 prints ``q'_da`` where the reference acceleration of eq. 36 is
    meant (erratum E11). The integral of eq. 34 is a state advanced once per
    period by forward Euler: ``e*`` at ``t_k`` uses the sum of ``Delta eps dt``
    over the periods before ``t_k``.

    Args:
        robot: The controller's nominal robot.
        Kp: Proportional gain (default: the robot kind's; the paper's 50).
        Kv: Derivative gain (default: the kind's; the paper's 25).
        sigma: Coupling gain ``sigma`` [1/s], >= 0 (default: the kind's; the paper's 0.1).
        dt: Sampling period [s].
    """

    name = "sctc"

    def __init__(
        self,
        robot: ParallelRobot,
        Kp: object = None,
        Kv: object = None,
        sigma: float | None = None,
        dt: float = 1e-3,
    ) -> None:
        super().__init__(robot, Kp, Kv, dt)
        self.sigma = positive("sigma", robot.defaults.sigma if sigma is None else sigma, True)
        self.reset()

    def settings(self) -> dict[str, object]:
        """CTC's, and ``sigma``."""
        return {**super().settings(), "sigma": self.sigma}

    def reset(self) -> None:
        """Zero the integral of eq. 34."""
        super().reset()
        self._integral = np.zeros(self.n)
        self.e_star = np.zeros(self.n)
        self.e_star_dot = np.zeros(self.n)
        self.eps = np.zeros(self.n)

    def coupled_errors(
        self, q_a: np.ndarray, qd_a: np.ndarray, ref: ReferenceSample | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(e*, e*dot, qdd_r)`` at this period; advances the integral state.

        ``e*`` of eq. 34 (with the integral up to the previous period),
        ``e*dot = edot + sigma Delta eps`` and ``qdd_r`` of eq. 36, each (n_a,).
        The integral then advances by ``Delta eps dt`` (forward Euler).

        Args:
            q_a: Measured actuated coordinates (n_a,) [rad or m].
            qd_a: Measured actuated rates (n_a,) [rad/s or m/s].
            ref: The reference of this period; required (``None`` raises
                :class:`planar_pm.InvalidInputError`).
        """
        if ref is None:
            raise InvalidInputError("ref", ref, f"{type(self).__name__} needs a reference")
        e = ref.q - q_a
        e_dot = ref.qd - qd_a
        eps = sync_errors(e)
        d_eps = coupling(eps)
        d_eps_dot = coupling(sync_errors(e_dot))
        s = self.sigma
        e_star = e + s * self._integral
        e_star_dot = e_dot + s * d_eps
        qdd_r = ref.qdd + s * d_eps_dot
        self._integral = self._integral + d_eps * self.dt
        self.e_star, self.e_star_dot, self.eps = e_star, e_star_dot, eps
        return e_star, e_star_dot, qdd_r

    def step(
        self, t: float, q_a: np.ndarray, qd_a: np.ndarray, ref: ReferenceSample | None
    ) -> np.ndarray:
        """Eq. 61 at the measured ``(q_a, qd_a)``.

        Args:
            t: Time [s]; not read (the reference carries the time).
            q_a: Measured actuated coordinates (n_a,) [rad or m].
            qd_a: Measured actuated rates (n_a,) [rad/s or m/s].
            ref: The reference at ``t``; required.
        """
        e_star, e_star_dot, qdd_r = self.coupled_errors(q_a, qd_a, ref)
        return self.torque(q_a, qd_a, qdd_r + self.Kv * e_star_dot + self.Kp * e_star)

    def signals(self) -> dict[str, np.ndarray]:
        """``e_star``, ``e_star_dot`` (eq. 34) and ``eps`` (eq. 33), each (n_a,)."""
        return {"e_star": self.e_star, "e_star_dot": self.e_star_dot, "eps": self.eps}

    def _law_params(self) -> dict[str, np.ndarray]:
        """SCTC's parameters for the compiled law."""
        params = self._law_common()[0]
        params.update(law_arrays(Kp=self.Kp, Kv=self.Kv, sigma=self.sigma))
        return params

    def _law_state(self) -> dict[str, np.ndarray]:
        """The compiled law's state: the tracked configurations, the integral, the errors."""
        state = self._law_common()[1]
        state.update(
            law_arrays(
                integral=self._integral,
                e_star=self.e_star,
                e_star_dot=self.e_star_dot,
                eps=self.eps,
            )
        )
        return state

    def _compiled_law(self, table: Any) -> CompiledLaw | None:
        """Eqs. 31-36 and 61 in C++ (``csrc/closed_loop.hpp``)."""
        chain = self._law_chain() if self._own(SCTC, *self._LAW_METHODS) else None
        if chain is None:
            return None
        n = (self.n,)
        signals = (("e_star", n), ("e_star_dot", n), ("eps", n))
        return CompiledLaw(1, chain, self._law_params(), self._law_state(), signals)

    def _load_law_state(self, state: dict[str, np.ndarray], law: CompiledLaw, row: int) -> None:
        """The tracked configurations, the integral and the last errors."""
        self._load_common(state)
        self._integral = state["integral"].reshape(-1).copy()
        self.e_star = state["e_star"].reshape(-1).copy()
        self.e_star_dot = state["e_star_dot"].reshape(-1).copy()
        self.eps = state["eps"].reshape(-1).copy()
