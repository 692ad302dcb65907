"""The paper's hand-derived model, as printed and corrected.

This module is the *reference path* beside the Pinocchio one: the kinematic
Jacobians of eqs. 8-13 and 19-23, the open-chain dynamics of eqs. 15-16 and
the projection of eq. 27, written out in numpy and vectorised over a batch of
states. Every function takes ``printed``: ``False`` (default) for the
corrected formulas, ``True`` for every formula exactly as printed, or a set of
erratum ids (``{"E7"}``) to apply only those, so that a test can show each
erratum on its own. The table is ``docs/errata.md``; the ids:

* ``E1`` (eqs. 1, 6, 7, 11, 23): written for ``C_i = P - l3 e(phi + psi_i)``
  while eqs. 3-4 use ``+ l3``; with ``+ l3`` ``cz1`` and ``cz2`` change sign.
* ``E5`` (eq. 23): ``az2``, ``bz2`` use ``l2``, not ``l_c2``; ``dz2 = -l1 l2
  sin q_p``, not ``-l_c1 l_c2 sin q_p``.
* ``E6`` (eq. 19): ``dq_p/dq_a = J_pz J_oz^-1``, not ``J_oz^-1 J_pz``.
* ``E7`` (eq. 15): ``alpha_i = m_i1 l_c1^2 + m_i2 l_1^2 + I_i1``, not ``m_i1
  l_c1^2 + m_i1 l_2^2 + I_i1``; ``gamma_i = m_i2 l_1 l_c2``, not ``m_i2 l_c1
  l_c2``.
* ``E8`` (eq. 16): ``mu_i`` and ``rho_i`` are not defined; with the printed
  ``theta_i = -2 gamma_i qd_p sin q_p`` the only completion that gives the
  right ``C_o qd`` is ``mu_i = -gamma_i qd_p sin q_p``, ``rho_i = gamma_i
  qd_a sin q_p`` ("printed" here), and then ``Mdot_a - 2 C_a`` is not skew
  (property 2 fails). The Christoffel choice ``theta_i = -gamma_i s qd_p``,
  ``mu_i = -gamma_i s (qd_a + qd_p)``, ``rho_i = gamma_i s qd_a`` restores it.

Coordinates follow the paper: ``q = [q_a, q_p, X]`` (9,), ``q_p`` relative,
``C_i = P + l3 e(phi + psi_i)`` (see :mod:`planar_pm.robots.rrr3.kinematics`). ``Wdot``
is not in the paper; it is derived here by differentiating eq. 19.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from planar_pm.core.numerics import SCREEN_MARGIN, clears_inverse_condition_stacked
from planar_pm.errors import InvalidInputError, SingularConfigurationError
from planar_pm.robots.rrr3.kinematics import Geometry, inverse_kinematics_batch
from planar_pm.robots.rrr3.params import RRR3Params

#: Errata of the printed model that ``printed`` can switch on, with their equations.
ERRATA = {
    "E1": "eqs. 11, 23: cz1, cz2 written for C_i = P - l3 e(phi + psi_i)",
    "E5": "eq. 23: l_c2 for l2 in az2, bz2; dz2 = -l_c1 l_c2 sin q_p",
    "E6": "eq. 19: dq_p/dq_a = J_oz^-1 J_pz (product order)",
    "E7": "eq. 15: alpha_i with m_i1 l_2^2, gamma_i = m_i2 l_c1 l_c2",
    "E8": "eq. 16: theta_i = -2 gamma_i qd_p sin q_p (non-Christoffel C_o)",
}

Printed = bool | Iterable[str]


def errata_set(printed: Printed) -> frozenset[str]:
    """Normalise ``printed`` (bool or erratum ids) to a set of ids.

    Args:
        printed: ``False`` (or ``None``) for none, ``True`` for every id of
            :data:`ERRATA`, or an iterable of ids (``{"E7"}``).

    Raises:
        InvalidInputError: An id that is not in :data:`ERRATA`.
    """
    if printed is True:
        return frozenset(ERRATA)
    if printed is False or printed is None:
        return frozenset()
    ids = frozenset(printed)
    unknown = ids - set(ERRATA)
    if unknown:
        raise InvalidInputError(
            "printed",
            printed,
            f"unknown errata {sorted(unknown)}. Available: {', '.join(sorted(ERRATA))}",
        )
    return ids


@dataclass(frozen=True)
class KinematicJacobians:
    """The kinematic Jacobians of the paper at one configuration.

    All are 3x3 (row ``i`` belongs to leg ``i``).

    Attributes:
        J_z1: Eq. 9, ``J_z1 Xdot = J_o qd_a`` (eq. 8) [1, 1, m].
        J_o: Eq. 10, diagonal ``l1 sin q_pi`` [m].
        J_oz: Eq. 13, ``J_o^-1 J_z1``: ``qd_a = J_oz Xdot`` (eq. 12) [1/m, 1/m, 1].
        J_z2: Eq. 22, ``J_z2 Xdot = J_p qd_p`` [m, m, m^2].
        J_p: Eq. 21, diagonal ``-l1 l2 sin q_pi`` [m^2].
        J_pz: Eq. 20, ``J_p^-1 J_z2``: ``qd_p = J_pz Xdot``.
    """

    J_z1: np.ndarray
    J_o: np.ndarray
    J_oz: np.ndarray
    J_z2: np.ndarray
    J_p: np.ndarray
    J_pz: np.ndarray

    @property
    def dX_dqa(self) -> np.ndarray:
        """``dX/dq_a = J_oz^-1`` (eq. 19, lower block of W), (3, 3)."""
        return np.linalg.inv(self.J_oz)

    @property
    def W(self) -> np.ndarray:
        """``W = [I; dq_p/dq_a; dX/dq_a]`` (eq. 19, corrected), (9, 3)."""
        dX = self.dX_dqa
        return np.vstack((np.eye(3), self.J_pz @ dX, dX))


@dataclass(frozen=True)
class AnalyticDynamics:
    """Output of :meth:`AnalyticModel.active_dynamics` (arrays may be batched).

    Attributes:
        M: ``M_a`` (..., 3, 3) [kg m^2].
        C: ``C_a`` (..., 3, 3) [kg m^2/s].
        W: ``W`` (..., 9, 3).
        Wdot: ``Wdot`` (..., 9, 3).
        coriolis_effort: ``C_a qd_a`` (..., 3) [N m].
    """

    M: np.ndarray
    C: np.ndarray
    W: np.ndarray
    Wdot: np.ndarray
    coriolis_effort: np.ndarray


def _array(value: object, name: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "not numeric") from None


def _diag_mul(d: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``diag(d) @ A`` for batches: d (N, 3), A (N, 3, k)."""
    return d[..., :, None] * A


def _t(A: np.ndarray) -> np.ndarray:
    return np.swapaxes(A, -1, -2)


class AnalyticModel:
    """The paper's closed-form kinematics and dynamics for one parameter set.

    Args:
        params: RRR3Robot parameters (per-leg values may differ).
    """

    def __init__(self, params: RRR3Params) -> None:
        self.params = params
        self.geometry = Geometry.of(params)
        g = self.geometry
        self._m1, self._m2 = params.array("m1"), params.array("m2")
        self._I1, self._I2 = params.array("I1"), params.array("I2")
        self._lc1, self._lc2 = g.lc1, g.lc2
        self._Mx = np.array([params.mp, params.mp, params.Ip])

    # -- kinematics -------------------------------------------------------------

    def _jacobians(self, q: np.ndarray, errata: frozenset[str]) -> tuple[np.ndarray, ...]:
        g = self.geometry
        l1, l2, l3, psi = g.l1, g.l2, g.l3, g.psi
        q_a, q_p, phi = q[..., 0:3], q[..., 3:6], q[..., 8:9]
        th = q_a + q_p
        a_th = th - phi - psi  # link 2 relative to the attachment direction
        a_1 = q_a - phi - psi
        sgn = -1.0 if "E1" in errata else 1.0
        l2z = g.lc2 if "E5" in errata else l2
        kp = g.lc1 * g.lc2 if "E5" in errata else l1 * l2
        s_p = np.sin(q_p)
        c_th, s_th, s_ath = np.cos(th), np.sin(th), np.sin(a_th)  # each once
        J_z1 = np.stack((c_th, s_th, sgn * l3 * s_ath), axis=-1)
        J_z2 = np.stack(
            (
                l1 * np.cos(q_a) + l2z * c_th,
                l1 * np.sin(q_a) + l2z * s_th,
                sgn * l3 * (l1 * np.sin(a_1) + l2 * s_ath),
            ),
            axis=-1,
        )
        d_o = l1 * s_p
        d_p = -kp * s_p
        with np.errstate(divide="ignore", invalid="ignore"):
            J_oz = J_z1 / d_o[..., None]
            J_pz = J_z2 / d_p[..., None]
        return J_z1, d_o, J_oz, J_z2, d_p, J_pz

    def _jz1(self, q: np.ndarray) -> np.ndarray:
        """:meth:`_jacobians`' ``J_z1`` (N, 3, 3) alone at ``q`` (N, 9), to the bit (eq. 11)."""
        th = q[..., 0:3] + q[..., 3:6]
        a_th = th - q[..., 8:9] - self.geometry.psi
        return np.stack((np.cos(th), np.sin(th), self.geometry.l3 * np.sin(a_th)), axis=-1)

    def _jz1_stacked(self, qt: np.ndarray) -> np.ndarray:
        """:meth:`_jz1` samples last, (3, 3, N), at ``qt`` (9, N) (rows contiguous), to the bit."""
        g = self.geometry
        th = qt[0:3] + qt[3:6]
        a_th = th - qt[8] - g.psi[:, None]
        return np.stack((np.cos(th), np.sin(th), g.l3[:, None] * np.sin(a_th)), axis=1)

    def kinematic_jacobians(self, q: np.ndarray, *, printed: Printed = False) -> KinematicJacobians:
        """The Jacobians of eqs. 9-13 and 20-23 at ``q`` (9,), paper order.

        ``printed`` applies errata E1 and E5 (eqs. 11, 23). ``J_oz`` and
        ``J_pz`` hold inf/nan at a serial singularity (``sin q_p = 0``);
        :class:`planar_pm.RRR3Robot` checks first.

        Args:
            q: Assembled configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            printed: Errata to apply (see the module docstring); only E1 and
                E5 change these Jacobians.
        """
        J_z1, d_o, J_oz, J_z2, d_p, J_pz = self._jacobians(
            np.asarray(q, dtype=float), errata_set(printed)
        )
        return KinematicJacobians(J_z1, np.diag(d_o), J_oz, J_z2, np.diag(d_p), J_pz)

    def _jz1_dot(
        self, q: np.ndarray, thd: np.ndarray, phid: np.ndarray | float, sgn: float = 1.0
    ) -> np.ndarray:
        r"""``dJ_z1/dt`` (..., 3, 3) along a motion: the one derivation of it here.

        With ``theta = q_a + q_p`` and its rate ``thetadot`` (eq. 11 differentiated):
        row ``i`` is ``[-sin theta_i thetadot_i, cos theta_i thetadot_i,
        l3 cos(theta_i - phi - psi_i)(thetadot_i - phidot)]``; ``sgn = -1`` is the
        printed sign of erratum E1.
        """
        g = self.geometry
        th = q[..., 0:3] + q[..., 3:6]
        return np.stack(
            (
                -np.sin(th) * thd,
                np.cos(th) * thd,
                sgn * g.l3 * np.cos(th - q[..., 8:9] - g.psi) * (thd - phid),
            ),
            axis=-1,
        )

    def _W(self, q: np.ndarray, qd_a: np.ndarray | None, errata: frozenset[str]):
        """W and (if qd_a) Wdot, batched, from the paper's Jacobians."""
        g = self.geometry
        l1, l2, l3, psi = g.l1, g.l2, g.l3, g.psi
        J_z1, d_o, J_oz, J_z2, d_p, J_pz = self._jacobians(q, errata)
        WX = np.linalg.inv(J_oz)
        Wp = WX @ J_pz if "E6" in errata else J_pz @ WX
        eye = np.broadcast_to(np.eye(3), WX.shape)
        W = np.concatenate((eye, Wp, WX), axis=-2)
        if qd_a is None:
            return W, Wp, WX, None, None, None
        # Differentiate eq. 19 along qd = W qd_a (not in the paper).
        sgn = -1.0 if "E1" in errata else 1.0
        l2z = g.lc2 if "E5" in errata else l2
        kp = g.lc1 * g.lc2 if "E5" in errata else l1 * l2
        q_a, q_p, phi = q[..., 0:3], q[..., 3:6], q[..., 8:9]
        Xd = (WX @ qd_a[..., None])[..., 0]
        qd_p = (Wp @ qd_a[..., None])[..., 0]
        th = q_a + q_p
        thd = qd_a + qd_p
        phid = Xd[..., 2:3]
        a_th = th - phi - psi
        a_1 = q_a - phi - psi
        Jz1_dot = self._jz1_dot(q, thd, phid, sgn)
        Jz2_dot = np.stack(
            (
                -l1 * np.sin(q_a) * qd_a - l2z * np.sin(th) * thd,
                l1 * np.cos(q_a) * qd_a + l2z * np.cos(th) * thd,
                sgn * l3 * (l1 * np.cos(a_1) * (qd_a - phid) + l2 * np.cos(a_th) * (thd - phid)),
            ),
            axis=-1,
        )
        c_p = np.cos(q_p)
        Joz_dot = (Jz1_dot - (l1 * c_p * qd_p)[..., None] * J_oz) / d_o[..., None]
        Jpz_dot = (Jz2_dot - (-kp * c_p * qd_p)[..., None] * J_pz) / d_p[..., None]
        WX_dot = -WX @ Joz_dot @ WX
        if "E6" in errata:
            Wp_dot = WX_dot @ J_pz + WX @ Jpz_dot
        else:
            Wp_dot = Jpz_dot @ WX + J_pz @ WX_dot
        Wdot = np.concatenate((np.zeros_like(WX), Wp_dot, WX_dot), axis=-2)
        return W, Wp, WX, Wdot, Wp_dot, WX_dot

    def jacobian_oz_rate(self, q: np.ndarray, Xdot: np.ndarray) -> np.ndarray:
        r"""Time derivative of ``J_oz`` (eq. 13) along a platform velocity, (3, 3).

        Needed for joint accelerations, ``qdd_a = J_oz Xddot + Jdot_oz Xdot``.
        With ``theta = q_a + q_p``, ``thetadot = (J_oz + J_pz) Xdot``:

        .. math::

            \dot J_{oz} = J_o^{-1} (\dot J_{z1} - \dot J_o J_{oz}),\quad
            \dot J_{z1,i} = [-\sin\theta_i \dot\theta_i,\ \cos\theta_i
            \dot\theta_i,\ l_3 \cos(\theta_i - \phi - \psi_i)(\dot\theta_i -
            \dot\phi)],\quad \dot J_{o,ii} = l_1 \cos q_{pi}\, \dot q_{pi}.

        This is not in the paper (it differentiates eq. 12 once more).

        Args:
            q: Assembled configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            Xdot: Platform velocity (3,) [m/s, m/s, rad/s].
        """
        geom = self.geometry
        jac = self.kinematic_jacobians(q)
        q_p = q[3:6]
        qd_a = jac.J_oz @ Xdot
        qd_p = jac.J_pz @ Xdot
        Jz1_dot = self._jz1_dot(q, qd_a + qd_p, Xdot[2])
        Jo_dot = geom.l1 * np.cos(q_p) * qd_p
        d_o = geom.l1 * np.sin(q_p)
        return (Jz1_dot - Jo_dot[:, None] * jac.J_oz) / d_o[:, None]

    # -- dynamics ----------------------------------------------------------------

    def _leg_terms(self, q_p: np.ndarray, errata: frozenset[str]) -> tuple[np.ndarray, ...]:
        """alpha, beta, gamma of eq. 15 (E7 printed or corrected)."""
        l1, l2 = self.geometry.l1, self.geometry.l2
        m1, m2, I1, I2, lc1, lc2 = self._m1, self._m2, self._I1, self._I2, self._lc1, self._lc2
        if "E7" in errata:
            alpha = m1 * lc1**2 + m1 * l2**2 + I1
            gamma = m2 * lc1 * lc2
        else:
            alpha = m1 * lc1**2 + m2 * l1**2 + I1
            gamma = m2 * l1 * lc2
        beta = m2 * lc2**2 + I2
        return alpha, beta, gamma * np.ones_like(q_p)

    def _coriolis_terms(
        self, gamma: np.ndarray, q_p: np.ndarray, qd_a: np.ndarray, qd_p: np.ndarray, errata
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """theta, mu, rho of eq. 16 (E8 printed completion, or Christoffel)."""
        gs = gamma * np.sin(q_p)
        if "E8" in errata:
            return -2.0 * gs * qd_p, -gs * qd_p, gs * qd_a
        return -gs * qd_p, -gs * (qd_a + qd_p), gs * qd_a

    def open_chain_dynamics(
        self, q: np.ndarray, qd: np.ndarray, *, printed: Printed = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(M_o, C_o)`` (9, 9) of eqs. 15-16 at ``q``, ``qd`` (9,), paper order.

        Args:
            q: Configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            qd: Its rate (9,) [rad/s x 6, m/s, m/s, rad/s].
            printed: Errata to apply (see the module docstring); E7 changes
                ``M_o`` (and ``C_o`` through ``gamma_i``), E8 ``C_o``.
        """
        errata = errata_set(printed)
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        alpha, beta, gamma = self._leg_terms(q[3:6], errata)
        c = np.cos(q[3:6])
        delta = alpha + beta + 2.0 * gamma * c
        eps = beta + gamma * c
        theta, mu, rho = self._coriolis_terms(gamma, q[3:6], qd[0:3], qd[3:6], errata)
        M = np.zeros((9, 9))
        C = np.zeros((9, 9))
        i = np.arange(3)
        M[i, i], M[i, i + 3], M[i + 3, i], M[i + 3, i + 3] = delta, eps, eps, beta
        M[6:, 6:] = np.diag(self._Mx)
        C[i, i], C[i, i + 3], C[i + 3, i] = theta, mu, rho
        return M, C

    def active_dynamics(
        self,
        q: np.ndarray,
        qd_a: np.ndarray,
        *,
        printed: Printed = False,
        nan_ok: bool = False,
    ) -> AnalyticDynamics:
        """``M_a``, ``C_a`` (eq. 27) from eqs. 15-23, at ``q`` (..., 9), ``qd_a`` (..., 3).

        Vectorised: give ``q`` of shape (N, 9) and ``qd_a`` (N, 3) for a batch.
        ``M_a = W^T M_o W`` and ``C_a = W^T M_o Wdot + W^T C_o W`` are formed
        blockwise (the legs' blocks of eq. 15 are diagonal), never as 9x9.

        Args:
            q: Assembled configurations (9,) or (N, 9), paper order.
            qd_a: Active joint rates (3,) or (N, 3) [rad/s].
            printed: Errata to apply (see the module docstring).
            nan_ok: Return non-finite values at singular states instead of
                raising (for sweeps that filter afterwards).

        Raises:
            SingularConfigurationError: A state where the formulas are not
                finite: ``sin q_p = 0`` (eq. 13 divides by ``l1 sin q_p``) or
                ``J_oz`` singular (parallel singularity).
        """
        errata = errata_set(printed)
        q = _array(q, "q")
        qd_a = _array(qd_a, "qd_a")
        if q.shape[-1:] != (9,):
            raise InvalidInputError(
                "q",
                q,
                f"expected the full configuration [q_a, q_p, X] (9,) or (N, 9), paper order, got "
                f"shape {q.shape}; for (q_a, qd_a) use RRR3Robot.active_dynamics",
            )
        if qd_a.shape != q.shape[:-1] + (3,):
            raise InvalidInputError(
                "qd_a", qd_a, f"expected shape {q.shape[:-1] + (3,)} to go with q {q.shape}"
            )
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return self._active_dynamics(q, qd_a, errata, nan_ok)

    def _active_dynamics(
        self, q: np.ndarray, qd_a: np.ndarray, errata: frozenset[str], nan_ok: bool
    ) -> AnalyticDynamics:
        W, Wp, WX, Wdot, Wp_dot, WX_dot = self._W(q, qd_a, errata)
        q_p = q[..., 3:6]
        alpha, beta, gamma = self._leg_terms(q_p, errata)
        c = np.cos(q_p)
        delta = alpha + beta + 2.0 * gamma * c
        eps = beta + gamma * c
        beta_b = np.broadcast_to(beta, q_p.shape)
        Mx = self._Mx
        eps_Wp = _diag_mul(eps, Wp)
        M_a = (
            _diag_mul(delta, np.broadcast_to(np.eye(3), Wp.shape))
            + eps_Wp
            + _t(eps_Wp)
            + _t(Wp) @ _diag_mul(beta_b, Wp)
            + _t(WX) @ (Mx[:, None] * WX)
        )
        qd_p = (Wp @ qd_a[..., None])[..., 0]
        theta, mu, rho = self._coriolis_terms(gamma, q_p, qd_a, qd_p, errata)
        C_a = (
            _diag_mul(eps, Wp_dot)
            + _t(Wp) @ _diag_mul(beta_b, Wp_dot)
            + _t(WX) @ (Mx[:, None] * WX_dot)
            + _diag_mul(theta, np.broadcast_to(np.eye(3), Wp.shape))
            + _diag_mul(mu, Wp)
            + _t(Wp) @ _diag_mul(rho, np.broadcast_to(np.eye(3), Wp.shape))
        )
        bias = (C_a @ qd_a[..., None])[..., 0]
        if not nan_ok and not (np.isfinite(M_a).all() and np.isfinite(C_a).all()):
            s = np.abs(np.sin(np.atleast_2d(q_p)))
            k, leg = np.unravel_index(int(np.argmin(s)), s.shape)
            if s[k, leg] < 1e-6:
                raise SingularConfigurationError("serial", s[k, leg], 1e-6, leg=int(leg))
            raise SingularConfigurationError("parallel", 0.0, 0.0)
        return AnalyticDynamics(M=M_a, C=C_a, W=W, Wdot=Wdot, coriolis_effort=bias)

    def joint_motion(
        self, q: np.ndarray, Xd: np.ndarray, Xdd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Active-joint motion of a platform motion, vectorised.

        ``qd_a = J_oz Xdot`` (eq. 12) and ``qdd_a = J_oz Xddot + Jdot_oz Xdot``
        (see :meth:`jacobian_oz_rate`), at configurations ``q`` (N, 9).

        Args:
            q: Assembled configurations ``[q_a, q_p, X]`` (N, 9) (or one
                (9,)), paper order [rad x 6, m, m, rad].
            Xd: Platform velocities (N, 3) [m/s, m/s, rad/s].
            Xdd: Platform accelerations (N, 3) [m/s^2, m/s^2, rad/s^2].

        Returns:
            ``(q_a, qd_a, qdd_a)``, each (N, 3) [rad, rad/s, rad/s^2].
        """
        q = np.atleast_2d(q)
        return self._joint_motion(q, np.atleast_2d(Xd), np.atleast_2d(Xdd), None)

    def _joint_motion(
        self, q: np.ndarray, Xd: np.ndarray, Xdd: np.ndarray, jac: tuple[np.ndarray, ...] | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`joint_motion` at 2-D ``q``, with :meth:`_jacobians` at ``q`` given.

        ``jac``: their tuple (``None``: computed here), so that a caller computes them once.
        """
        g = self.geometry
        J_z1, d_o, J_oz, _, _, J_pz = self._jacobians(q, frozenset()) if jac is None else jac
        qd_a = (J_oz @ Xd[..., None])[..., 0]
        qd_p = (J_pz @ Xd[..., None])[..., 0]
        q_a, q_p = q[:, 0:3], q[:, 3:6]
        # (Jdot_z1 Xdot)_i and (Jdot_o qd_a)_i, then Jdot_oz Xdot = J_o^-1 (...)
        jz1 = (self._jz1_dot(q, qd_a + qd_p, Xd[:, 2:3]) @ Xd[..., None])[..., 0]
        jo = g.l1 * np.cos(q_p) * qd_p * qd_a
        qdd_a = (J_oz @ Xdd[..., None])[..., 0] + (jz1 - jo) / d_o
        return q_a.copy(), qd_a, qdd_a

    def parallel_measure(self, q: np.ndarray) -> np.ndarray:
        """Inverse condition number of ``J_z1`` (third column over mean ``l3``), (N,).

        The batched form of :attr:`planar_pm.SingularityMeasures.parallel`;
        NaN where ``J_z1`` is not finite.

        Args:
            q: Configurations ``[q_a, q_p, X]`` (N, 9) (or one (9,)), paper
                order [rad x 6, m, m, rad].
        """
        return self._parallel_screened(np.atleast_2d(q), None)

    def _parallel_screened(
        self, q: np.ndarray, threshold: float | None, J_z1: np.ndarray | None = None
    ) -> np.ndarray:
        """:meth:`parallel_measure` at 2-D ``q``, screened against ``threshold``.

        Where :func:`planar_pm.core.numerics.clears_inverse_condition` proves the
        measure above ``threshold (1 + SCREEN_MARGIN)``, that bound instead of it
        (no SVD there); elsewhere the exact measure, to the bit. ``None``: exact
        everywhere. ``J_z1``: :meth:`_jacobians`' at ``q``, if computed already.
        """
        if J_z1 is None:
            Jt = self._jz1_stacked(np.ascontiguousarray(q.T))
        else:
            Jt = np.ascontiguousarray(np.moveaxis(J_z1, 0, -1))
        return self._screened_stacked(Jt, threshold)

    def _screened_stacked(self, Jt: np.ndarray, threshold: float | None) -> np.ndarray:
        """:meth:`_parallel_screened` of ``J_z1`` samples last (3, 3, N), scaled here in place."""
        Jt[:, 2] /= self.geometry.l3.mean()
        bad = ~np.isfinite(Jt).all(axis=(0, 1))
        if bad.any():
            Jt[:, :, bad] = 0.0
        out = np.full(Jt.shape[-1], np.nan)
        exact = ~bad
        if threshold is not None:
            clear = clears_inverse_condition_stacked(Jt, threshold)
            out[clear] = threshold * (1.0 + SCREEN_MARGIN)
            exact &= ~clear
        if exact.any():
            s = np.linalg.svd(np.moveaxis(Jt[:, :, exact], -1, 0), compute_uv=False)
            with np.errstate(invalid="ignore", divide="ignore"):
                out[exact] = s[:, -1] / s[:, 0]
        return out

    def configurations(self, X: np.ndarray, modes: np.ndarray | None = None) -> np.ndarray:
        """Open-chain configurations (N, 9) of platform poses (N, 3), vectorised IK.

        NaN rows where a leg cannot reach.

        Args:
            X: Platform poses (N, 3) (or one (3,)) [m, m, rad].
            modes: Elbow branch per leg, (3,) of +1 / -1; default ``+1`` (the
                paper's working mode, eq. 5).

        Returns:
            ``[q_a, q_p, X]`` per row (N, 9), paper order.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        m = np.ones(3) if modes is None else np.asarray(modes, dtype=float)
        q_a, q_p = inverse_kinematics_batch(self.geometry, X, m)
        return np.concatenate((q_a, q_p, X), axis=-1)


def printed_W(jac: KinematicJacobians) -> np.ndarray:
    """``W`` with the product order as printed in eq. 19: ``J_oz^-1 J_pz`` (E6).

    Args:
        jac: The Jacobians at one configuration.

    Returns:
        ``[I; J_oz^-1 J_pz; J_oz^-1]`` (9, 3); the corrected form is
        :attr:`planar_pm.KinematicJacobians.W`.
    """
    dX = np.linalg.inv(jac.J_oz)
    return np.vstack((np.eye(3), dX @ jac.J_pz, dX))
