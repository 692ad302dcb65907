r"""Loop closure from Pinocchio frames, and the projection W onto the active joints.

The three loops are closed by six equations, ``tip_i(q) - C_i(q) = 0`` in x
and y (:mod:`planar_pm.urdf` names the two frames of each cut). Their
Jacobian ``G`` (6x9) and drift ``Gdot qdot`` come from Pinocchio frame
Jacobians and frame classical accelerations. With the coordinates split into
active ``q_a`` and dependent ``u = (q_p, X)``,

.. math::

    G_u \dot u = -G_a \dot q_a \;\Rightarrow\;
    W = \begin{bmatrix} I \\ -G_u^{-1} G_a \end{bmatrix},\qquad
    \dot W = \begin{bmatrix} 0 \\ -G_u^{-1} \dot G W \end{bmatrix},

which is the paper's eq. 19 (``W = [I; dq_p/dq_a; dX/dq_a]``) computed with no
hand-derived formula, and ``Wdot`` (needed in eq. 26, not given in the paper)
from differentiating ``G W = 0``. ``G_u`` is 6x6 and factorised once per
configuration by LAPACK ``dgetrf`` (numpy's ``solve`` costs more than the
whole of Pinocchio's ``constraintDynamics`` on this size).

Everything here works in *Pinocchio's* coordinate order, to avoid permuting
in the inner loop; :class:`planar_pm.Robot` converts at its public surface.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from planar_pm.errors import SingularConfigurationError

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_getrf = lapack.dgetrf
_getrs = lapack.dgetrs

#: Smallest ``|U_kk| / max |U_kk|`` of the LU factors of ``G_u`` accepted: below
#: it the platform is (numerically) at a parallel singularity, where ``W``
#: does not exist. The physical margin is :attr:`SingularityMeasures.parallel`.
LU_PIVOT_RATIO = 1e-10


class LoopClosure:
    """Constraint Jacobian, drift and velocity map of the three cut loops.

    Args:
        model: Pinocchio model of the open chain.
        tip_ids: Frame ids of ``leg{i}_tip``.
        c_ids: Frame ids of ``platform_c{i}``.
        active: Pinocchio indices of ``q_a`` (3,).
        dependent: Pinocchio indices of ``(q_p, X)`` (6,).
    """

    def __init__(
        self,
        model: pin.Model,
        tip_ids: list[int],
        c_ids: list[int],
        active: np.ndarray,
        dependent: np.ndarray,
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.tip_ids = list(tip_ids)
        self.c_ids = list(c_ids)
        self.active = np.array(active)
        self.dependent = np.array(dependent)
        self._G = np.empty((6, model.nv))
        self._zero = np.zeros(model.nv)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """``G = d(tip_i - C_i)/dq`` (6, nv), rows ``[leg1 x, leg1 y, leg2 x, ...]``."""
        model, data, G = self.model, self.data, self._G
        pin.computeJointJacobians(model, data, q)
        for i in range(3):
            Jt = pin.getFrameJacobian(model, data, self.tip_ids[i], _LWA)
            Jc = pin.getFrameJacobian(model, data, self.c_ids[i], _LWA)
            np.subtract(Jt[:2], Jc[:2], out=G[2 * i : 2 * i + 2])
        return G.copy()

    def drift(self, q: np.ndarray, v: np.ndarray, a: np.ndarray | None = None) -> np.ndarray:
        """``G a + Gdot v`` (6,): classical accelerations of ``tip_i - C_i``.

        With ``a = None`` (zero acceleration) this is the drift ``Gdot v``.
        """
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v, self._zero if a is None else a)
        out = np.empty(6)
        for i in range(3):
            at = pin.getFrameClassicalAcceleration(model, data, self.tip_ids[i], _LWA).linear
            ac = pin.getFrameClassicalAcceleration(model, data, self.c_ids[i], _LWA).linear
            out[2 * i] = at[0] - ac[0]
            out[2 * i + 1] = at[1] - ac[1]
        return out

    def jacobian_rate(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``Gdot`` (6, nv) from Pinocchio's frame Jacobian time variations."""
        model, data = self.model, self.data
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        out = np.empty((6, model.nv))
        for i in range(3):
            dt = pin.getFrameJacobianTimeVariation(model, data, self.tip_ids[i], _LWA)
            dc = pin.getFrameJacobianTimeVariation(model, data, self.c_ids[i], _LWA)
            np.subtract(dt[:2], dc[:2], out=out[2 * i : 2 * i + 2])
        return out

    def factor(self, G: np.ndarray) -> Factor:
        """LU factors of ``G_u``, raising at a parallel singularity."""
        lu, piv, info = _getrf(G.take(self.dependent, axis=1), overwrite_a=1)
        d = [abs(x) for x in lu.diagonal().tolist()]
        top = max(d)
        ratio = min(d) / top if top > 0.0 else 0.0
        if info != 0 or ratio < LU_PIVOT_RATIO:
            raise SingularConfigurationError("parallel", ratio, LU_PIVOT_RATIO)
        return Factor(lu, piv, G.take(self.active, axis=1))


class Factor:
    """``G_u = P L U`` and ``G_a`` at one configuration, with the solves on them."""

    __slots__ = ("lu", "piv", "Ga")

    def __init__(self, lu: np.ndarray, piv: np.ndarray, Ga: np.ndarray) -> None:
        self.lu, self.piv, self.Ga = lu, piv, Ga

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``G_u^-1 rhs`` for rhs (6,) or (6, k)."""
        return _getrs(self.lu, self.piv, rhs)[0]

    def solve_transposed(self, rhs: np.ndarray) -> np.ndarray:
        """``G_u^-T rhs`` for rhs (6,)."""
        return _getrs(self.lu, self.piv, rhs, trans=1)[0]

    def dependent_velocity(self, qd_a: np.ndarray) -> np.ndarray:
        """``u_dot = -G_u^-1 G_a qd_a`` (6,)."""
        return _getrs(self.lu, self.piv, -(self.Ga @ qd_a))[0]

    def W_dependent(self) -> np.ndarray:
        """Lower block of ``W``: ``-G_u^-1 G_a`` (6, 3)."""
        return _getrs(self.lu, self.piv, -self.Ga)[0]
