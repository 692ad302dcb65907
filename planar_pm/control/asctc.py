"""The adaptive synchronized computed torque controller (the paper's eqs. 37-55)."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import solve_continuous_lyapunov

from planar_pm._checks import positive_parameter as positive
from planar_pm.control.base import CompiledLaw, law_arrays
from planar_pm.control.rbf import RBFBank, grid_centers
from planar_pm.control.sctc import SCTC
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidParametersError
from planar_pm.sim.trajectory import ReferenceSample


def lyapunov_P(kp: float, kv: float, Q: np.ndarray) -> np.ndarray:
    """``P`` of eq. 55, ``A^T P + P A = -Q`` with ``A = [[0, 1], [-kp, -kv]]``.

    Solved by ``scipy.linalg.solve_continuous_lyapunov`` (which solves
    ``a X + X a^H = q``, so ``a = A^T``, ``q = -Q``).

    Args:
        kp: Proportional gain of the joint [1/s^2].
        kv: Derivative gain of the joint [1/s].
        Q: ``Q_i`` (2, 2), symmetric positive definite.

    Returns:
        ``P_i`` (2, 2), symmetric (positive definite for ``kp, kv > 0``).
    """
    A = np.array([[0.0, 1.0], [-kp, -kv]])
    return solve_continuous_lyapunov(A.T, -Q)


class ASCTC(SCTC):
    r"""Adaptive SCTC with RBF networks and error compensators, eqs. 37-55.

    .. math::

        \tau_a = \hat M_a (\ddot q^r_{da} + K_v \dot e^* + K_p e^*) + \hat C_a \dot q_a
                 + \hat g_a + \tau_{cp} + \tau_{er} \ \text{(37)},\quad
        \tau_{cp} = \hat M_a \hat\rho \ \text{(40)},\quad
        \tau_{er} = \hat M_a \hat\vartheta \ \text{(51)},

    ``g_a`` is the nominal model's projected gravity (zero for the paper's
    horizontal 3-RRR; eq. 37 has no such term), as in :class:`planar_pm.CTC`;
    ``rho_hat_i = W_i^T R_i(x_i)`` with ``x_i = [e*_i, e*dot_i]`` (eqs. 42, 45)
    from a ``planar_pm.control.RBFBank``, and the adaptation laws (eqs. 48-49)

    .. math::

        \dot{\hat W}_i = \mu_i X_i^T P_i B_i R_i(x_i),\qquad
        \dot{\hat\vartheta}_i = \eta_i X_i^T P_i B_i,

    ``X_i = [e*_i, e*dot_i]^T``, ``B_i = [0, 1]^T``, ``P_i`` from the Lyapunov
    equation (55). The weights and ``theta_hat`` advance once per period by
    forward Euler, after the torque of the period is computed with the old
    values. Since ``tau_cp + tau_er = M_a (rho_hat + theta_hat)``, the whole law
    is one projected inverse dynamics call with ``u = qdd_r + Kv e*dot + Kp
    e* + rho_hat + theta_hat``.

    The stability proof holds for ``V = 1/2 sum X^T P X + ...`` (erratum E12:
    with the printed ``V`` of eq. 56 the cross terms of eq. 58 carry a factor
    2 that the laws do not cancel); the laws are unchanged.

    Args:
        robot: The controller's nominal robot. One network and one error
            compensator per actuated joint, as the paper has per joint.
        Kp, Kv, sigma: As :class:`SCTC` (paper: 50, 25, 0.1).
        mu: Learning rate of the weights, a number or one per joint
            (default: the kind's; the paper's 0.0015).
        eta: Learning rate of the error compensators (paper: 0.01).
        w0: Initial weights (paper: 0.01).
        width: RBF width ``m`` of eq. 41, in the actuated coordinates' units
            (not in the paper; default the kind's: 0.25, the grid spacing,
            for the paper's robot).
        centers: RBF centres (L, 2); default the kind's 5x5 grid (the
            paper's for the 3-RRR).
        Q: ``Q_i`` of eq. 55 (2, 2), positive definite (default identity).
        dt: Sampling period [s].
    """

    name = "asctc"

    def __init__(
        self,
        robot: ParallelRobot,
        Kp: object = None,
        Kv: object = None,
        sigma: float | None = None,
        mu: object = None,
        eta: object = None,
        w0: float | None = None,
        width: float | None = None,
        centers: np.ndarray | None = None,
        Q: np.ndarray | None = None,
        dt: float = 1e-3,
    ) -> None:
        if not isinstance(robot, ParallelRobot):
            raise InvalidParametersError("robot", robot, "expected a planar_pm robot")
        d = robot.defaults
        n = robot.n_active
        from planar_pm._checks import as_number

        if w0 is not None:
            w0 = as_number(w0, "w0")
        self.rbf = RBFBank(
            centers=grid_centers(d.rbf_grid) if centers is None else centers,
            width=d.rbf_width if width is None else width,
            n=n,
            w0=d.w0 if w0 is None else w0,
        )
        w0 = self.rbf.w0
        super().__init__(robot, Kp, Kv, sigma, dt)
        mu = d.mu if mu is None else mu
        eta = d.eta if eta is None else eta
        try:
            self.mu = np.broadcast_to(np.asarray(mu, dtype=float), (n,)).copy()
            self.eta = np.broadcast_to(np.asarray(eta, dtype=float), (n,)).copy()
        except (TypeError, ValueError):
            raise InvalidParametersError(
                "mu/eta", (mu, eta), f"expected a number or {n} numbers"
            ) from None
        for name, v in (("mu", self.mu), ("eta", self.eta)):
            if not (np.isfinite(v).all() and (v >= 0).all()):
                raise InvalidParametersError(name, v, "learning rates must be >= 0 and finite")
        Qm = np.eye(2) if Q is None else np.asarray(Q, dtype=float)
        if Qm.shape != (2, 2) or not np.allclose(Qm, Qm.T) or np.linalg.eigvalsh(Qm).min() <= 0:
            raise InvalidParametersError("Q", Q, "expected a symmetric positive definite 2x2")
        self.Q = Qm
        self.P = np.array([lyapunov_P(self.Kp[i], self.Kv[i], Qm) for i in range(n)])
        #: ``P_i B_i`` (n, 2): the second column of each ``P_i``.
        self._PB = self.P[:, :, 1].copy()
        positive("w0", abs(w0), allow_zero=True)

    def settings(self) -> dict[str, object]:
        """SCTC's, and the learning rates, initial weights, RBF width and centres, ``Q``."""
        return {
            **super().settings(),
            "mu": self.mu.tolist(),
            "eta": self.eta.tolist(),
            "w0": self.rbf.w0,
            "width": self.rbf.width,
            "centers": self.rbf.centers.tolist(),
            "Q": self.Q.tolist(),
        }

    def reset(self) -> None:
        """Integral, weights and compensators back to their initial values."""
        super().reset()
        self.rbf.reset()
        self.theta_hat = np.zeros(self.n)
        self.rho_hat = np.zeros(self.n)
        self.s = np.zeros(self.n)

    def step(
        self, t: float, q_a: np.ndarray, qd_a: np.ndarray, ref: ReferenceSample | None
    ) -> np.ndarray:
        """Eq. 37 at the measured state, then one Euler step of eqs. 48-49.

        Args:
            t: Time [s]; not read (the reference carries the time).
            q_a: Measured actuated coordinates (n_a,) [rad or m].
            qd_a: Measured actuated rates (n_a,) [rad/s or m/s].
            ref: The reference at ``t``; required.
        """
        e_star, e_star_dot, qdd_r = self.coupled_errors(q_a, qd_a, ref)
        x = np.column_stack((e_star, e_star_dot))
        R = self.rbf.basis(x)
        rho_hat = self.rbf.output(x, R)
        u = qdd_r + self.Kv * e_star_dot + self.Kp * e_star + rho_hat + self.theta_hat
        tau = self.torque(q_a, qd_a, u)
        # X_i^T P_i B_i, the common factor of eqs. 48-49
        s = (x * self._PB).sum(axis=1)
        self.rbf.weights = self.rbf.weights + self.dt * (self.mu * s)[:, None] * R
        self.theta_hat = self.theta_hat + self.dt * self.eta * s
        self.rho_hat, self.s = rho_hat, s
        return tau

    def signals(self) -> dict[str, np.ndarray]:
        """SCTC's, plus ``weights`` (n, L), ``rho_hat``, ``theta_hat``, ``XPB`` (n,)."""
        out = super().signals()
        out.update(
            weights=self.rbf.weights,
            rho_hat=self.rho_hat,
            theta_hat=self.theta_hat,
            XPB=self.s,
        )
        return out

    def _compiled_law(self, table: Any) -> CompiledLaw | None:
        """Eqs. 37-55 in C++ (``csrc/closed_loop.hpp``): SCTC's, the networks, the laws."""
        plain = self._own(ASCTC, *self._LAW_METHODS) and type(self.rbf) is RBFBank
        chain = self._law_chain() if plain and self.rbf.centers.shape[1] == 2 else None
        if chain is None:
            return None
        params = self._law_params()
        rbf = self.rbf
        params.update(
            law_arrays(
                centers=rbf.centers, k=rbf._k, c2=rbf._c2, mu=self.mu, eta=self.eta, PB=self._PB
            )
        )
        n = (self.n,)
        signals = (
            ("e_star", n),
            ("e_star_dot", n),
            ("eps", n),
            ("weights", (self.n, rbf.size)),
            ("rho_hat", n),
            ("theta_hat", n),
            ("XPB", n),
        )
        return CompiledLaw(2, chain, params, self._law_state(), signals)

    def _law_state(self) -> dict[str, np.ndarray]:
        """SCTC's state, the weights, the compensators and ``X^T P B``."""
        state = super()._law_state()
        state.update(
            law_arrays(
                weights=self.rbf.weights,
                theta_hat=self.theta_hat,
                rho_hat=self.rho_hat,
                s=self.s,
            )
        )
        return state

    def _load_law_state(self, state: dict[str, np.ndarray], law: CompiledLaw, row: int) -> None:
        """SCTC's, the weights, the compensators and ``X^T P B``."""
        super()._load_law_state(state, law, row)
        self.rbf.weights = state["weights"].reshape(self.rbf.weights.shape).copy()
        self.theta_hat = state["theta_hat"].reshape(-1).copy()
        self.rho_hat = state["rho_hat"].reshape(-1).copy()
        self.s = state["s"].reshape(-1).copy()
