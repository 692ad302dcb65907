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

import functools
import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import finite_result
from planar_pm.core import compiled

if TYPE_CHECKING:
    from planar_pm.core.state import State


#: The fields of :class:`ActiveDynamics` in its flat buffer, in order.
_FIELDS = ("q", "qd", "W", "Wdot", "M_o", "C_o", "M", "C", "g")


@functools.lru_cache(maxsize=64)
def flat_layout(nq: int, nv: int, na: int) -> tuple[tuple[int, int, tuple[int, ...]], ...]:
    """(start, stop, shape) of each array of :class:`ActiveDynamics` in its flat buffer.

    In order ``q``, ``qd``, ``W``, ``Wdot``, ``M_o``, ``C_o``, ``M``, ``C``,
    ``g`` (the compiled core's ``state_dynamics`` writes them so).

    Args:
        nq: Configuration size.
        nv: Velocity size.
        na: Number of actuated joints.
    """
    shapes = ((nq,), (nv,), (nv, na), (nv, na), (nv, nv), (nv, nv), (na, na), (na, na), (na,))
    out, start = [], 0
    for shape in shapes:
        size = math.prod(shape)
        out.append((start, start + size, shape))
        start += size
    return tuple(out)


class ActiveDynamics:
    """The closed chain's dynamics projected onto the active joints, at one state.

    Made by :meth:`planar_pm.ParallelRobot.active_dynamics` and
    :meth:`planar_pm.State.dynamics`. Every array lives in one flat buffer
    (the compiled core fills it in one call); each property (``q``, ``qd``,
    ``W``, ``Wdot``, ``M``, ``C``, ``g``, ``M_o``, ``C_o``) is a view of it,
    made on first access. The order of ``q``: the 3-RRR's
    :meth:`planar_pm.RRR3Robot.active_dynamics` gives the paper order
    ``[q_a, q_p, X]``, every other call Pinocchio's.

    Args:
        buf: The flat buffer (:func:`planar_pm.core.dynamics.flat_layout` says where each array is).
        layout: :func:`planar_pm.core.dynamics.flat_layout` of the robot's sizes.
        qd_a: Actuated rates (n_a,) [rad/s or m/s].
        index: The output order of ``q``'s coordinates (Pinocchio indices),
            or ``None`` for Pinocchio's.

    Attributes:
        qd_a: Actuated rates (n_a,) [rad/s or m/s].
    """

    __slots__ = ("_buf", "_layout", "qd_a", "_index", "_views")

    def __init__(
        self,
        buf: np.ndarray,
        layout: tuple[tuple[int, int, tuple[int, ...]], ...],
        qd_a: np.ndarray,
        index: np.ndarray | None,
    ) -> None:
        self._buf = buf
        self._layout = layout
        self.qd_a = qd_a
        self._index = index  # None: Pinocchio's order
        self._views: list[np.ndarray | None] = [None] * len(_FIELDS)

    def _view(self, k: int) -> np.ndarray:
        v = self._views[k]
        if v is None:
            a, b, shape = self._layout[k]
            v = self._views[k] = self._buf[a:b].reshape(shape)
        return v

    @property
    def q(self) -> np.ndarray:
        """Open-chain configuration (nq,), loop closed, in the record's order (see the class)."""
        return self._view(0)

    @property
    def qd(self) -> np.ndarray:
        """Open-chain velocity ``W qd_a`` (nv,), in the order of ``q``."""
        return self._view(1)

    @property
    def W(self) -> np.ndarray:
        """``dq/dq_a`` (nv, n_a), rows in the order of ``q``."""
        return self._view(2)

    @property
    def Wdot(self) -> np.ndarray:
        """The time derivative of ``W`` (nv, n_a) along ``qd``."""
        return self._view(3)

    @property
    def M(self) -> np.ndarray:
        """``M_a = W^T M_o W`` (n_a, n_a) [kg m^2 or kg], eq. 27."""
        return self._view(6)

    @property
    def C(self) -> np.ndarray:
        """``C_a = W^T M_o Wdot + W^T C_o W`` (n_a, n_a), eq. 27."""
        return self._view(7)

    @property
    def g(self) -> np.ndarray:
        """``g_a = W^T g_o`` (n_a,) [N m or N]; zero for a horizontal robot."""
        return self._view(8)

    def __repr__(self) -> str:
        return f"ActiveDynamics(q={self.q!r}, qd_a={self.qd_a!r}, M={self.M!r}, C={self.C!r})"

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
        v = state._need_v()
        assert state.qd_a is not None
        cc = r._compiled_chain(state.data)
        nv, na = r.nv, r.n_active
        layout = flat_layout(r.nq, nv, na)
        buf = np.empty(layout[-1][1])  # the record's one array, written in place
        q, qd, W, Wd, M, C, M_a, C_a, g = (buf[a:b].reshape(shape) for a, b, shape in layout)
        status = -1 if cc is None else cc.dynamics(state.q, state.qd_a, W, Wd, M, C, M_a, C_a, g)
        if status == compiled.BUSY:
            raise compiled.busy(state.data)
        if status != 0:
            W[...], Wd[...] = state.W, state.Wdot
            M[...] = state.M_o
            C[...] = pin.computeCoriolisMatrix(r.model, state.data.pin, state.q, v)
            MW = M @ W
            M_a[...] = W.T @ MW
            C_a[...] = MW.T @ Wd + W.T @ (C @ W)
            g[...] = W.T @ pin.computeGeneralizedGravity(r.model, state.data.pin, state.q)
            finite_result(C_a, "C_a", qd_a=state.qd_a)
        if index is None:
            q[...], qd[...] = state.q, v
        else:
            index = np.asarray(index)
            q[...], qd[...] = state.q[index], v[index]
            W[...], Wd[...] = W[index], Wd[index]
        return cls(buf, layout, np.array(state.qd_a, dtype=float), index)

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
        layout = robot._compiled_layout
        buf = np.empty(layout[-1][1])  # every output in one array, one argument
        ordered = index is not None
        if index is not None:
            co = data.compiled_order
            if co is None or co[0] is not cc or co[1] is not index:
                cc.set_order([int(i) for i in index])  # rows in ``index``'s order, from C++
                data.compiled_order = (cc, index)
        try:
            status = cc.state_dynamics(q_a, qd_a, g, tol, 50, buf, ordered, pose)
        except TypeError:  # not float arrays: the Python path's checks say what is wrong
            return None
        if status == compiled.BUSY:
            raise compiled.busy(data)
        if status != 0:
            return None
        return cls(buf, layout, np.array(qd_a, dtype=float), index)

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
        M = self._view(4)
        return M.copy() if self._index is None else M[np.ix_(self._index, self._index)]

    @property
    def C_o(self) -> np.ndarray:
        """Open-chain Coriolis matrix (nv, nv), in the order of ``q`` (eq. 16, Christoffel)."""
        C = self._view(5)
        return C.copy() if self._index is None else C[np.ix_(self._index, self._index)]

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
        tau = self.M @ qdd + self.coriolis_effort + self.g
        return finite_result(tau, "torque", qd_a=self.qd_a, qdd_a=qdd)
