r"""Active-joint dynamics of the closed chain: the result object.

The computation lives in the generic core (:class:`planar_pm.State`:
``W``, ``Wdot``, ``M_a``, ``C_a``, ``g_a``, inverse and forward dynamics);
this module holds what :meth:`planar_pm.RRR3Robot.active_dynamics` and
:meth:`planar_pm.State.dynamics` return. The model is the paper's eq.
27, with gravity,

.. math::

    M_a \ddot q_a + C_a \dot q_a + g_a + F_a = \tau_a,\qquad
    M_a = W^T M_o W,\quad C_a = W^T M_o \dot W + W^T C_o W,\quad g_a = W^T g_o,

with ``M_o`` from Pinocchio's CRBA, ``C_o`` from ``computeCoriolisMatrix``
(the Christoffel form, so that ``Mdot_o - 2 C_o`` is skew and hence
``Mdot_a - 2 C_a`` too: property 2 of the paper), ``g_o`` from
``computeGeneralizedGravity`` and ``W``, ``Wdot`` from the loop-closure
constraints (:mod:`planar_pm.core.closure`). Friction ``F_a`` is a separate
model, :class:`planar_pm.Friction`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import finite_result
from planar_pm.core import compiled

if TYPE_CHECKING:
    from planar_pm.core.state import State


@dataclass(frozen=True)
class ActiveDynamics:
    """The closed chain's dynamics projected onto the active joints, at one state.

    Attributes:
        q: Open-chain configuration (nq,), loop closed: the 3-RRR's
            :meth:`planar_pm.RRR3Robot.active_dynamics` gives the paper order
            ``[q_a, q_p, X]``, :meth:`planar_pm.State.dynamics` Pinocchio's.
        qd: Open-chain velocity ``W qd_a`` (nv,), same order.
        qd_a: Active joint rates (n_a,) [rad/s or m/s].
        W: ``dq/dq_a`` (nv, n_a), eq. 19 (corrected) for the 3-RRR.
        Wdot: Its time derivative (nv, n_a) along ``qd``.
        M: ``M_a = W^T M_o W`` (n_a, n_a) [kg m^2 or kg], eq. 27.
        C: ``C_a = W^T M_o Wdot + W^T C_o W`` (n_a, n_a), eq. 27.
        g: ``g_a = W^T g_o`` (n_a,) [N m or N]; zero for a horizontal robot.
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
    _index: np.ndarray | None = field(repr=False)  # None: Pinocchio's order
    g: np.ndarray | None = None

    @classmethod
    def of(cls, state: State, index: np.ndarray | None = None) -> ActiveDynamics:
        """The dynamics at a :class:`planar_pm.State`; ``index`` reorders rows.

        ``index[k]`` is the Pinocchio index of output coordinate ``k`` (the
        3-RRR's :attr:`planar_pm.RRR3Robot.pinocchio_index` for the paper order).

        Args:
            state: The state, with its velocity (built with ``qd_a``).
            index: Output order (nv,) of ``q``, ``qd``, the rows of ``W`` and
                ``Wdot`` and both axes of ``M_o`` and ``C_o``; ``None``:
                Pinocchio's.

        Raises:
            InvalidInputError: ``state`` has no velocity, or its data is in
                use by another thread.
        """
        r = state.robot
        idx = np.arange(r.nv) if index is None else np.asarray(index)
        v = state._need_v()
        assert state.qd_a is not None
        cc = r._compiled_chain(state.data)
        nv, na = r.nv, r.n_active
        W, Wd, M, C = np.empty((nv, na)), np.empty((nv, na)), np.empty((nv, nv)), np.empty((nv, nv))
        M_a, C_a, g = np.empty((na, na)), np.empty((na, na)), np.empty(na)
        status = -1 if cc is None else cc.dynamics(state.q, state.qd_a, W, Wd, M, C, M_a, C_a, g)
        if status == compiled.BUSY:
            raise compiled.busy(state.data)
        if status != 0:
            W, Wd = state.W, state.Wdot
            M = state.M_o.copy()
            C = pin.computeCoriolisMatrix(r.model, state.data.pin, state.q, v).copy()
            MW = M @ W
            M_a = W.T @ MW
            C_a = MW.T @ Wd + W.T @ (C @ W)
            g = W.T @ pin.computeGeneralizedGravity(r.model, state.data.pin, state.q)
            finite_result(C_a, "C_a", qd_a=state.qd_a)
        return cls(
            q=state.q[idx],
            qd=v[idx],
            qd_a=state.qd_a,
            W=W[idx],
            Wdot=Wd[idx],
            M=M_a,
            C=C_a,
            _M_o=M,
            _C_o=C,
            _index=idx,
            g=g,
        )

    @classmethod
    def _compiled(
        cls,
        robot: Any,
        q_a: object,
        qd_a: object,
        guess: object,
        q_guess: object,
        data: Any,
        index: np.ndarray | None,
        tol: float,
    ) -> ActiveDynamics | None:
        """Assembly from the guess and every matrix in one compiled call, or ``None``.

        The guess as :meth:`planar_pm.ParallelRobot.full_configuration`'s: a
        task pose ``guess``, a configuration ``q_guess``, or neither. ``None``
        when the compiled core is not in use for ``data``, or it failed (bad
        input, both guesses, no convergence, a singularity): the caller then
        takes the Python path, which raises the library's error.
        """
        cc = data.compiled
        if cc is None:
            cc = robot._compiled_chain(data)
        if not cc or (guess is not None and q_guess is not None):
            return None
        if guess is None:
            g, pose = (robot._compiled_home if q_guess is None else q_guess), False
        else:
            g, pose = guess, True
        nq, nv, na = robot.nq, robot.nv, robot.n_active
        empty = np.empty
        q, v = empty(nq), empty(nv)
        W, Wd, M, C = empty((nv, na)), empty((nv, na)), empty((nv, nv)), empty((nv, nv))
        M_a, C_a, g_a = empty((na, na)), empty((na, na)), empty(na)
        ordered = index is not None
        if index is not None:
            co = data.compiled_order
            if co is None or co[0] is not cc or co[1] is not index:
                cc.set_order([int(i) for i in index])  # rows in ``index``'s order, from C++
                data.compiled_order = (cc, index)
        try:
            status = cc.state_dynamics(
                q_a, qd_a, g, tol, 50, q, v, W, Wd, M, C, M_a, C_a, g_a, ordered, pose
            )
        except TypeError:  # not float arrays: the Python path's checks say what is wrong
            return None
        if status == compiled.BUSY:
            raise compiled.busy(data)
        if status != 0:
            return None
        # The frozen dataclass's __init__ sets its 11 fields one object.__setattr__
        # at a time (1.2 us); filling __dict__ at once is the same record for 0.3 us.
        out = object.__new__(cls)
        out.__dict__.update(
            q=q, qd=v, qd_a=np.array(qd_a, dtype=float), W=W, Wdot=Wd, M=M_a, C=C_a,
            _M_o=M, _C_o=C, _index=index, g=g_a,
        )  # fmt: skip
        return out

    @property
    def coriolis_effort(self) -> np.ndarray:
        """Coriolis and centrifugal efforts ``C_a qd_a`` (n_a,) [N m or N].

        Without gravity: :meth:`planar_pm.State.bias` is ``C_a qd_a + g_a``
        (Pinocchio's nonlinear effects), this is the velocity part alone.
        """
        return finite_result(self.C @ self.qd_a, "C_a qd_a", qd_a=self.qd_a)

    @property
    def M_o(self) -> np.ndarray:
        """Open-chain inertia matrix (nv, nv), in the order of ``q`` (eq. 15, CRBA)."""
        if self._index is None:
            return self._M_o.copy()
        return self._M_o[np.ix_(self._index, self._index)]

    @property
    def C_o(self) -> np.ndarray:
        """Open-chain Coriolis matrix (nv, nv), in the order of ``q`` (eq. 16, Christoffel)."""
        if self._index is None:
            return self._C_o.copy()
        return self._C_o[np.ix_(self._index, self._index)]

    @property
    def kinetic_energy(self) -> float:
        """``T = qd_a^T M_a qd_a / 2`` [J]."""
        T = 0.5 * float(self.qd_a @ self.M @ self.qd_a)
        return finite_result(T, "kinetic_energy", qd_a=self.qd_a)

    def torque(self, qdd_a: np.ndarray) -> np.ndarray:
        """``M_a qdd_a + C_a qd_a + g_a`` (n_a,) [N m or N] (frictionless eq. 27 with gravity).

        Args:
            qdd_a: Actuated accelerations (n_a,) [rad/s^2 or m/s^2].
        """
        qdd = np.asarray(qdd_a, dtype=float)
        tau = self.M @ qdd + self.coriolis_effort
        tau = tau if self.g is None else tau + self.g
        return finite_result(tau, "torque", qd_a=self.qd_a, qdd_a=qdd)
