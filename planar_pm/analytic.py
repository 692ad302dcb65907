"""The paper's hand-derived formulas, as printed and corrected.

This module is the *reference path* beside the Pinocchio one: the kinematic
Jacobians of eqs. 8-13 and 19-23 written out in numpy. Each function takes
``printed``: ``False`` (default) gives the corrected formula, ``True`` the
formula exactly as printed, so that tests and benchmarks can show each
erratum. The errata table is ``docs/errata.md``; in short:

* E1 (eqs. 1, 6, 7, 11, 23): the print is written for ``C_i = P - l3 e(phi +
  psi_i)`` while eqs. 3-4 use ``+ l3``; with ``+ l3`` (the convention of this
  library and of the authors' model) ``cz1`` and ``cz2`` change sign.
* E5 (eq. 23): ``az2``, ``bz2`` use ``l2``, not ``l_c2``; ``dz2 = -l1 l2 sin
  q_p``, not ``-l_c1 l_c2 sin q_p``.
* E6 (eq. 19): ``dq_p/dq_a = J_pz J_oz^-1``, not ``J_oz^-1 J_pz``.

Coordinates follow the paper: ``q = [q_a, q_p, X]`` (9,), see
:mod:`planar_pm.kinematics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planar_pm.kinematics import Geometry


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
    def dqp_dqa(self) -> np.ndarray:
        """``dq_p/dq_a = J_pz J_oz^-1`` (eq. 19 corrected, middle block of W)."""
        return self.J_pz @ self.dX_dqa

    @property
    def W(self) -> np.ndarray:
        """``W = [I; dq_p/dq_a; dX/dq_a]`` (eq. 19, corrected), (9, 3)."""
        dX = self.dX_dqa
        return np.vstack((np.eye(3), self.J_pz @ dX, dX))


def kinematic_jacobians(
    geom: Geometry, q: np.ndarray, *, printed: bool = False
) -> KinematicJacobians:
    """The Jacobians of eqs. 9-13 and 20-23 at ``q`` (9,), paper order.

    Args:
        geom: Robot geometry.
        q: Open-chain coordinates ``[q_a, q_p, X]`` of an assembled pose.
        printed: Use the formulas exactly as printed (errata E1 and E5).

    Returns:
        The six Jacobians. ``J_oz`` and ``J_pz`` hold inf/nan at a serial
        singularity (``sin q_p = 0``); :class:`planar_pm.Robot` checks first.
    """
    q_a, q_p, X = q[0:3], q[3:6], q[6:9]
    l1, l2, l3, psi = geom.l1, geom.l2, geom.l3, geom.psi
    th = q_a + q_p
    a_th = th - X[2] - psi  # angle of link 2 relative to the attachment direction
    a_1 = q_a - X[2] - psi
    s_p = np.sin(q_p)
    J_z1 = np.column_stack((np.cos(th), np.sin(th), l3 * np.sin(a_th)))
    if printed:
        J_z1[:, 2] = -J_z1[:, 2]  # E1: printed for C = P - l3 e(phi + psi)
        lc1, lc2 = geom.lc1, geom.lc2
        J_z2 = np.column_stack(
            (
                l1 * np.cos(q_a) + lc2 * np.cos(th),  # E5: lc2 in place of l2
                l1 * np.sin(q_a) + lc2 * np.sin(th),
                l2 * l3 * np.sin(-a_th) + l1 * l3 * np.sin(-a_1),  # E1: sign
            )
        )
        d_p = -lc1 * lc2 * s_p  # E5: lc1 lc2 in place of l1 l2
    else:
        J_z2 = np.column_stack(
            (
                l1 * np.cos(q_a) + l2 * np.cos(th),
                l1 * np.sin(q_a) + l2 * np.sin(th),
                l3 * (l1 * np.sin(a_1) + l2 * np.sin(a_th)),
            )
        )
        d_p = -l1 * l2 * s_p
    d_o = l1 * s_p
    with np.errstate(divide="ignore", invalid="ignore"):
        J_oz = J_z1 / d_o[:, None]
        J_pz = J_z2 / d_p[:, None]
    return KinematicJacobians(
        J_z1=J_z1, J_o=np.diag(d_o), J_oz=J_oz, J_z2=J_z2, J_p=np.diag(d_p), J_pz=J_pz
    )


def printed_W(jac: KinematicJacobians) -> np.ndarray:
    """``W`` with the product order as printed in eq. 19: ``J_oz^-1 J_pz`` (E6)."""
    dX = np.linalg.inv(jac.J_oz)
    return np.vstack((np.eye(3), dX @ jac.J_pz, dX))


def jacobian_oz_rate(geom: Geometry, q: np.ndarray, Xdot: np.ndarray) -> np.ndarray:
    r"""Time derivative of ``J_oz`` (eq. 13) along a platform velocity, (3, 3).

    Needed for joint accelerations, ``qdd_a = J_oz Xddot + Jdot_oz Xdot``.
    With ``theta = q_a + q_p``, ``thetadot = (J_oz + J_pz) Xdot``:

    .. math::

        \dot J_{oz} = J_o^{-1} (\dot J_{z1} - \dot J_o J_{oz}),\quad
        \dot J_{z1,i} = [-\sin\theta_i \dot\theta_i,\ \cos\theta_i
        \dot\theta_i,\ l_3 \cos(\theta_i - \phi - \psi_i)(\dot\theta_i -
        \dot\phi)],\quad \dot J_{o,ii} = l_1 \cos q_{pi}\, \dot q_{pi}.

    This is not in the paper (it differentiates eq. 12 once more).
    """
    jac = kinematic_jacobians(geom, q)
    q_a, q_p, X = q[0:3], q[3:6], q[6:9]
    qd_a = jac.J_oz @ Xdot
    qd_p = jac.J_pz @ Xdot
    th = q_a + q_p
    thd = qd_a + qd_p
    Jz1_dot = np.column_stack(
        (
            -np.sin(th) * thd,
            np.cos(th) * thd,
            geom.l3 * np.cos(th - X[2] - geom.psi) * (thd - Xdot[2]),
        )
    )
    Jo_dot = geom.l1 * np.cos(q_p) * qd_p
    d_o = geom.l1 * np.sin(q_p)
    return (Jz1_dot - Jo_dot[:, None] * jac.J_oz) / d_o[:, None]
