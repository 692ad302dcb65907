r"""Active-joint dynamics of the closed chain: the result object.

The computation lives in :class:`planar_pm.Robot` (``active_dynamics``,
``inverse_dynamics``, ``forward_dynamics``); this module holds what they
return. The model is the paper's eq. 27,

.. math::

    M_a \ddot q_a + C_a \dot q_a + F_a = \tau_a,\qquad
    M_a = W^T M_o W,\quad C_a = W^T M_o \dot W + W^T C_o W,

with ``M_o`` from Pinocchio's CRBA, ``C_o`` from ``computeCoriolisMatrix``
(the Christoffel form, so that ``Mdot_o - 2 C_o`` is skew and hence
``Mdot_a - 2 C_a`` too: property 2 of the paper) and ``W``, ``Wdot`` from the
loop-closure constraints (:mod:`planar_pm.projection`). Friction ``F_a`` is a
separate model, :class:`planar_pm.Friction`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ActiveDynamics:
    """The closed chain's dynamics projected onto the active joints, at one state.

    Attributes:
        q: Open-chain configuration ``[q_a, q_p, X]`` (9,), loop closed.
        qd: Open-chain velocity ``W qd_a`` (9,).
        qd_a: Active joint rates (3,) [rad/s].
        W: ``[I; dq_p/dq_a; dX/dq_a]`` (9, 3), eq. 19 (corrected).
        Wdot: Its time derivative (9, 3) along ``qd``.
        M: ``M_a = W^T M_o W`` (3, 3) [kg m^2], eq. 27.
        C: ``C_a = W^T M_o Wdot + W^T C_o W`` (3, 3) [kg m^2/s], eq. 27.
    """

    q: np.ndarray
    qd: np.ndarray
    qd_a: np.ndarray
    W: np.ndarray
    Wdot: np.ndarray
    M: np.ndarray
    C: np.ndarray
    _M_o: np.ndarray = field(repr=False)
    _C_o: np.ndarray = field(repr=False)
    _index: np.ndarray = field(repr=False)

    @property
    def bias(self) -> np.ndarray:
        """``C_a qd_a`` (3,) [N m]: Coriolis and centrifugal torques."""
        return self.C @ self.qd_a

    @property
    def M_o(self) -> np.ndarray:
        """Open-chain inertia matrix (9, 9), paper order (eq. 15, by CRBA)."""
        return self._M_o[np.ix_(self._index, self._index)]

    @property
    def C_o(self) -> np.ndarray:
        """Open-chain Coriolis matrix (9, 9), paper order (eq. 16, Christoffel)."""
        return self._C_o[np.ix_(self._index, self._index)]

    @property
    def kinetic_energy(self) -> float:
        """``T = qd_a^T M_a qd_a / 2`` [J]."""
        return 0.5 * float(self.qd_a @ self.M @ self.qd_a)

    def torque(self, qdd_a: np.ndarray) -> np.ndarray:
        """``M_a qdd_a + C_a qd_a`` (3,) [N m] (frictionless eq. 27)."""
        return self.M @ np.asarray(qdd_a, dtype=float) + self.bias
