r"""One instant of a closed chain, and the scratch a user computes on.

:class:`planar_pm.State` is the closed chain at one instant: the
configuration assembled once (forward kinematics), the closure factored once
(LU of ``G_u``), and from it ``W``, ``Wdot``, ``M_a``, ``C_a``, ``g_a``, the
inverse and forward dynamics (paper eqs. 14-27, generic). It is built by
:meth:`planar_pm.ParallelRobot.state` and
:meth:`planar_pm.ParallelRobot.state_at`, and computes on a
:class:`planar_pm.RobotData` (the ``pin.Data`` and buffers of one user).
:class:`planar_pm.SingularityMargins` is the generic measure of how far a
configuration is from the two kinds of singularity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from planar_pm._checks import as_vector, finite_result
from planar_pm.core.closure import Factor
from planar_pm.core.dynamics import ActiveDynamics
from planar_pm.errors import InvalidInputError, SingularConfigurationError

if TYPE_CHECKING:
    from planar_pm.core.robot import ParallelRobot

_potrf = lapack.dpotrf
_potrs = lapack.dpotrs


@dataclass(frozen=True)
class SingularityMargins:
    """How far a configuration is from the two kinds of singularity (generic).

    Attributes:
        parallel: Inverse condition number of ``G_u`` (the closure Jacobian's
            dependent block, columns scaled to unit norm), in [0, 1]; 0 where
            the dependent joints gain a motion with the actuators locked
            (Type 2: ``W`` does not exist).
        serial: For robots with a task frame, the inverse condition number of
            ``[G; J_X]`` (columns scaled to unit norm), 0 where the chain can
            move with the task pose fixed (Type 1: a leg's Jacobian drops rank
            and inverse kinematics degenerates); ``None`` without a task frame.
        kind: A kind's own measures at the same configuration, where it
            defines some (the 3-RRR's :class:`planar_pm.SingularityMeasures`,
            the paper's ``|sin q_p|`` per leg and ``1/cond(J_z1)``, with its
            own thresholds in :meth:`planar_pm.RRR3Robot.check_singularity`);
            ``None`` for the others. One record for every robot: the paper's
            measures are one more measure, not a second concept.
    """

    parallel: float
    serial: float | None
    kind: Any = None


class RobotData:
    """Per-user scratch of a :class:`planar_pm.ParallelRobot`: ``pin.Data`` and buffers.

    Make one with :meth:`planar_pm.ParallelRobot.create_data`. Never share one
    between two users (a controller and a plant, two threads).

    Args:
        model: The robot's ``pin.Model`` (its open chain).
    """

    __slots__ = ("pin", "v", "a", "tau", "compiled", "compiled_order", "njoints", "nv")

    def __init__(self, model: pin.Model) -> None:
        #: The ``pin.Data`` of the model, on which every algorithm runs.
        self.pin = model.createData()
        #: The model's joint count, checked by the robot's calls (cheaper than asking ``pin``).
        self.njoints: int = model.njoints
        #: The model's ``nv``, checked with ``njoints``.
        self.nv: int = model.nv
        #: Buffers (nv,) of a velocity, an acceleration and an effort, overwritten by
        #: the calls that use them.
        self.v = np.zeros(model.nv)
        self.a = np.zeros(model.nv)
        self.tau = np.zeros(model.nv)
        #: This user's compiled closed chain (:mod:`planar_pm.core.compiled`),
        #: made on first use; ``False`` for the Python path.
        self.compiled: Any = None
        #: The compiled chain and the output order last set on it, as a pair
        #: ``(chain, index)`` (``ActiveDynamics._compiled``).
        self.compiled_order: Any = None


class State:
    """The closed chain at one instant, assembled and factored once.

    Build it with :meth:`planar_pm.ParallelRobot.state` (from ``q_a``) or
    :meth:`planar_pm.ParallelRobot.state_at` (from a full configuration).
    Everything else is computed on demand from the same factors.

    Attributes:
        robot: The robot.
        data: The per-user scratch (:class:`planar_pm.RobotData`) it computes on.
        q: Full configuration (nq,), Pinocchio order, loops closed [rad or m].
        qd_a: Actuated rates (n_a,) [rad/s or m/s], or ``None``.
        v: Full velocity ``W qd_a`` (nv,) [rad/s or m/s], or ``None``.
        factor: LU factors of ``G_u`` at ``q`` (a
            :class:`planar_pm.core.closure.Factor`).
    """

    __slots__ = ("robot", "data", "q", "qd_a", "v", "factor", "_W", "_Wdot", "_M")

    def __init__(
        self,
        robot: ParallelRobot,
        data: RobotData,
        q: np.ndarray,
        qd_a: np.ndarray | None,
        factor: Factor,
    ) -> None:
        self.robot, self.data, self.q, self.qd_a, self.factor = robot, data, q, qd_a, factor
        self._W: np.ndarray | None = None
        self._Wdot: np.ndarray | None = None
        self._M: np.ndarray | None = None
        if qd_a is None:
            self.v = None
        else:
            v = np.empty(robot.nv)
            v[robot.active_index] = qd_a
            v[robot.dependent_index] = factor.dependent_velocity(qd_a)
            self.v = v

    def _need_v(self) -> np.ndarray:
        if self.v is None:
            raise InvalidInputError("qd_a", None, "this state has no velocity (give qd_a)")
        return self.v

    @property
    def q_a(self) -> np.ndarray:
        """Actuated coordinates (n_a,) [rad or m]."""
        return self.q.take(self.robot.active_index)

    @property
    def X(self) -> np.ndarray:
        """Task pose (task_dim,) [m, rad] (robots with a task frame)."""
        return self.robot.task_pose(self.q, data=self.data)

    @property
    def W(self) -> np.ndarray:
        """``W = dq/dq_a`` (nv, n_a), so that ``v = W qd_a`` (eq. 19, generic)."""
        if self._W is None:
            r = self.robot
            W = np.zeros((r.nv, r.n_active))
            W[r.active_index, np.arange(r.n_active)] = 1.0
            W[r.dependent_index] = self.factor.W_dependent()
            self._W = W
        return self._W

    @property
    def Wdot(self) -> np.ndarray:
        """``dW/dt`` (nv, n_a) along ``v``, from ``G_u Wdot_u = -Gdot W`` column by column.

        Column ``j`` of ``Gdot W`` is the closure drift along ``W e_j`` at ``v``
        (``d/dt (G W) = 0``); it comes from Pinocchio's frame Jacobian time
        variations.
        """
        if self._Wdot is None:
            r = self.robot
            v = self._need_v()
            GdW = r.closure.jacobian_rate_times(self.data.pin, self.q, v, self.W)
            Wd = np.zeros((r.nv, r.n_active))
            Wd[r.dependent_index] = self.factor.solve(-GdW)
            self._Wdot = finite_result(Wd, "Wdot", qd_a=self.qd_a)
        return self._Wdot

    @property
    def M_o(self) -> np.ndarray:
        """Open-chain inertia matrix (nv, nv) by CRBA (eq. 15)."""
        if self._M is None:
            r = self.robot
            self._M = pin.crba(r.model, self.data.pin, self.q).copy()
        return self._M

    @property
    def M(self) -> np.ndarray:
        """``M_a = W^T M_o W`` (n_a, n_a) (eq. 27)."""
        W = self.W
        return W.T @ self.M_o @ W

    @property
    def C(self) -> np.ndarray:
        """``C_a = W^T M_o Wdot + W^T C_o W`` (n_a, n_a) (eq. 27), ``Mdot_a - 2 C_a`` skew.

        ``C_o`` is Pinocchio's ``computeCoriolisMatrix`` (Christoffel form).
        """
        r, W = self.robot, self.W
        C_o = pin.computeCoriolisMatrix(r.model, self.data.pin, self.q, self._need_v())
        return finite_result((self.M_o @ W).T @ self.Wdot + W.T @ (C_o @ W), "C_a", qd_a=self.qd_a)

    @property
    def g(self) -> np.ndarray:
        """``g_a = W^T g_o`` (n_a,), the holding effort at rest [N m or N]."""
        r = self.robot
        return self.W.T @ pin.computeGeneralizedGravity(r.model, self.data.pin, self.q)

    def inverse_dynamics(self, qdd_a: np.ndarray) -> np.ndarray:
        """``tau_a = M_a qdd_a + C_a qd_a + g_a`` (n_a,), without forming ``M_a``.

        ``qdd = W qdd_a + Wdot qd_a`` (eqs. 25-26) comes from the closure
        drift of a trial ``[qdd_a; 0]`` and ``tau_a = W^T rnea(q, v, qdd)``
        (eqs. 18, 24), ``W^T`` applied as ``tau_oa - G_a^T G_u^-T tau_ou``: the
        one LU factorisation serves every solve.

        Args:
            qdd_a: Actuated accelerations (n_a,) [rad/s^2 or m/s^2].
        """
        r = self.robot
        qdd = as_vector(qdd_a, r.n_active, "qdd_a")
        tau = r._projected_rnea(self.data, self.q, self._need_v(), self.factor, qdd)
        return finite_result(tau, "inverse_dynamics", qd_a=self.qd_a, qdd_a=qdd)

    def bias(self) -> np.ndarray:
        """``C_a qd_a + g_a`` (n_a,): the effort at zero actuated acceleration."""
        r, f, data = self.robot, self.factor, self.data
        v = self._need_v()
        a = data.a
        a[r.active_index] = 0.0
        a[r.dependent_index] = 0.0
        a[r.dependent_index] = f.solve(-r.closure.drift(data.pin, self.q, v))
        tau = pin.rnea(r.model, data.pin, self.q, v, a)
        return finite_result(self.W.T @ tau, "bias", qd_a=self.qd_a)

    def forward_dynamics(self, tau_a: np.ndarray) -> np.ndarray:
        """``qdd_a = M_a^-1 (tau_a - C_a qd_a - g_a)`` (n_a,) [rad/s^2 or m/s^2], frictionless.

        Args:
            tau_a: Actuated efforts (n_a,) [N m or N].

        Raises:
            SingularConfigurationError: ``M_a`` numerically singular.
        """
        tau = as_vector(tau_a, self.robot.n_active, "tau_a")
        c, info = _potrf(self.M, lower=0)
        d = np.abs(np.diag(c))
        ratio = float((d.min() / d.max()) ** 2) if info == 0 and d.max() > 0 else 0.0
        if ratio <= 1e-12:  # ~ 1 / cond(M_a), from the Cholesky factor's diagonal
            raise SingularConfigurationError("serial", ratio, 1e-12, q=self.q)
        qdd = _potrs(c, tau - self.bias(), lower=0)[0]
        return finite_result(qdd, "forward_dynamics", qd_a=self.qd_a, tau_a=tau)

    def kinetic_energy(self) -> float:
        """``T = v^T M_o v / 2`` [J]."""
        v = self._need_v()
        return finite_result(0.5 * float(v @ self.M_o @ v), "kinetic_energy", qd_a=self.qd_a)

    def potential_energy(self) -> float:
        """Gravitational potential energy of the open chain [J] (Pinocchio's)."""
        r = self.robot
        return float(pin.computePotentialEnergy(r.model, self.data.pin, self.q))

    def dynamics(self) -> ActiveDynamics:
        """``M_a``, ``C_a``, ``g_a``, ``W``, ``Wdot`` as one :class:`planar_pm.ActiveDynamics`."""
        return ActiveDynamics.of(self)

    def singularity_margins(self) -> SingularityMargins:
        """:class:`SingularityMargins` at this configuration."""
        return self.robot.singularity_margins(self.q, data=self.data)
