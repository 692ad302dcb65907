r"""Exact derivatives of the closed chain's dynamics in its actuated coordinates.

The Python reference path of :meth:`planar_pm.ParallelRobot.inverse_dynamics_derivatives`
and :meth:`~planar_pm.ParallelRobot.forward_dynamics_derivatives`, from
Pinocchio's derivatives of the open chain (``computeRNEADerivatives``) and of
the cut frames' accelerations (``computeForwardKinematicsDerivatives``),
along the constraint manifold:

* the configuration follows the actuated coordinates, ``dq/dq_a = W``;
* the velocity ``v = W(q) qd_a`` moves with both: ``dv/dqd_a = W`` and
  ``dv/dq_a = Wdot`` (the same matrix as the velocity's time derivative:
  ``W = dq/dq_a`` is a Jacobian, so ``dW_k/dq_a,j = dW_j/dq_a,k``);
* the acceleration ``a`` keeps the loops closed, ``c(q, v, a) = G a + Gdot v
  = 0`` with ``a_a = qdd_a``: its dependent part moves by ``G_u da_u = -(dc/dq
  dq + dc/dv dv)``, ``dc/dq`` and ``dc/dv`` from the frames' classical
  accelerations (a ``3d`` loop) or from their spatial accelerations in
  ``LOCAL``, ``c = a_B - Ad(M_BA) a_A`` (a ``6d`` loop, exact on the
  manifold: ``_spatial_partials``);
* ``tau_a = W^T tau_o(q, v, a)`` (paper eq. 27), so ``dtau_a/dq_a,j =
  (dW/dq_a,j)^T tau_o + W^T dtau_o``, where ``dW/dq_a,j`` is ``Wdot`` taken
  along ``W e_j`` (``G_u dW_u = -Gdot(W e_j) W``).

.. math::

    \frac{\partial \tau_a}{\partial \ddot q_a} = W^T M_o W = M_a,\qquad
    \frac{\partial \tau_a}{\partial \dot q_a} = W^T\Big(\frac{\partial \tau_o}{\partial v} W
        + M_o \frac{\partial a}{\partial \dot q_a}\Big),\qquad
    \frac{\partial \tau_a}{\partial q_a} = \Big[\frac{\partial W}{\partial q_{a,j}}^T \tau_o\Big]_j
        + W^T\Big(\frac{\partial \tau_o}{\partial q} W + \frac{\partial \tau_o}{\partial v}
        \dot W + M_o \frac{\partial a}{\partial q_a}\Big).

The forward dynamics' follow from the inverse's at the accelerations they
give: ``dqdd_a/dtau_a = M_a^-1``, ``dqdd_a/dq_a = -M_a^-1 dtau_a/dq_a``,
``dqdd_a/dqd_a = -M_a^-1 dtau_a/dqd_a``.

The compiled core (``csrc/closed_chain.cpp``) computes the same numbers
(equal to 1e-12, tests/test_derivatives.py) more cheaply, with two
identities of the closed chain: ``tau_o = S^T tau_a + G^T lambda`` gives
``(dW/dq_a,j)^T tau_o = -(Gdot(W e_j) W)^T lambda`` (``lambda = G_u^-T
tau_o,u``, one solve instead of one per column), and along ``qd_a`` (a
direction tangent to the manifold) the dependent accelerations move by
``2 Wdot`` (the closure's quadratic form is symmetric there). On its planar
kernel the partials are forward-mode tangents of the 2-D recursions, one
pass per actuated coordinate and direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import finite_result
from planar_pm.core.state import State

_LOCAL = pin.ReferenceFrame.LOCAL


@dataclass(frozen=True)
class InverseDynamicsDerivatives:
    """``tau_a`` and its Jacobians at one state, along the constraint manifold.

    Attributes:
        tau_a: Actuated efforts (n_a,) [N m or N].
        q: The assembled configuration (nq,), Pinocchio order (pass it on as
            the next ``q_guess`` along a trajectory).
        dtau_dq: ``dtau_a/dq_a`` (n_a, n_a).
        dtau_dqd: ``dtau_a/dqd_a`` (n_a, n_a).
        dtau_dqdd: ``dtau_a/dqdd_a`` (n_a, n_a), which is ``M_a``.
    """

    tau_a: np.ndarray
    q: np.ndarray
    dtau_dq: np.ndarray
    dtau_dqd: np.ndarray
    dtau_dqdd: np.ndarray


@dataclass(frozen=True)
class ForwardDynamicsDerivatives:
    """``qdd_a`` and its Jacobians at one state, along the constraint manifold.

    Attributes:
        qdd_a: Actuated accelerations (n_a,) [rad/s^2 or m/s^2], frictionless.
        q: The assembled configuration (nq,), Pinocchio order.
        dqdd_dq: ``dqdd_a/dq_a`` (n_a, n_a).
        dqdd_dqd: ``dqdd_a/dqd_a`` (n_a, n_a).
        dqdd_dtau: ``dqdd_a/dtau_a`` (n_a, n_a), which is ``M_a^-1``.
    """

    qdd_a: np.ndarray
    q: np.ndarray
    dqdd_dq: np.ndarray
    dqdd_dqd: np.ndarray
    dqdd_dtau: np.ndarray


@dataclass(frozen=True)
class InverseDynamicsDerivativesBatch:
    """:class:`planar_pm.InverseDynamicsDerivatives` of N states, stacked.

    Made by :meth:`planar_pm.ParallelRobot.inverse_dynamics_derivatives_batch`.
    A row that failed (no assembly, a singularity) is NaN, its ``ok`` false.

    Attributes:
        tau_a: Actuated efforts (N, n_a) [N m or N].
        q: The assembled configurations (N, nq), Pinocchio order.
        dtau_dq: ``dtau_a/dq_a`` (N, n_a, n_a).
        dtau_dqd: ``dtau_a/dqd_a`` (N, n_a, n_a).
        dtau_dqdd: ``dtau_a/dqdd_a`` (N, n_a, n_a), ``M_a`` per row.
        ok: Which rows were computed (N,) bool.
    """

    tau_a: np.ndarray
    q: np.ndarray
    dtau_dq: np.ndarray
    dtau_dqd: np.ndarray
    dtau_dqdd: np.ndarray
    ok: np.ndarray

    def row(self, k: int) -> InverseDynamicsDerivatives:
        """Row ``k`` as the single call's record (views, no copies).

        Args:
            k: Row index.
        """
        return InverseDynamicsDerivatives(
            self.tau_a[k], self.q[k], self.dtau_dq[k], self.dtau_dqd[k], self.dtau_dqdd[k]
        )


@dataclass(frozen=True)
class ForwardDynamicsDerivativesBatch:
    """:class:`planar_pm.ForwardDynamicsDerivatives` of N states, stacked.

    Made by :meth:`planar_pm.ParallelRobot.forward_dynamics_derivatives_batch`.
    A row that failed (no assembly, a singularity) is NaN, its ``ok`` false.

    Attributes:
        qdd_a: Actuated accelerations (N, n_a) [rad/s^2 or m/s^2], frictionless.
        q: The assembled configurations (N, nq), Pinocchio order.
        dqdd_dq: ``dqdd_a/dq_a`` (N, n_a, n_a).
        dqdd_dqd: ``dqdd_a/dqd_a`` (N, n_a, n_a).
        dqdd_dtau: ``dqdd_a/dtau_a`` (N, n_a, n_a), ``M_a^-1`` per row.
        ok: Which rows were computed (N,) bool.
    """

    qdd_a: np.ndarray
    q: np.ndarray
    dqdd_dq: np.ndarray
    dqdd_dqd: np.ndarray
    dqdd_dtau: np.ndarray
    ok: np.ndarray

    def row(self, k: int) -> ForwardDynamicsDerivatives:
        """Row ``k`` as the single call's record (views, no copies).

        Args:
            k: Row index.
        """
        return ForwardDynamicsDerivatives(
            self.qdd_a[k], self.q[k], self.dqdd_dq[k], self.dqdd_dqd[k], self.dqdd_dtau[k]
        )


def from_buffer(forward: bool, out: np.ndarray, na: int, nq: int) -> Any:
    """The record of a compiled call's flat result ``out`` (views of it, no copies).

    ``out`` is ``(first (n_a), q (nq), three (n_a, n_a) row-major)``: a
    :class:`planar_pm.ForwardDynamicsDerivatives` or an
    :class:`planar_pm.InverseDynamicsDerivatives`.
    The hot path's constructor: the generated ``__init__`` of a frozen
    dataclass sets each field through ``object.__setattr__``; here the
    instance's ``__dict__`` is filled directly (the same instance).

    Args:
        forward: The forward dynamics' record, else the inverse's.
        out: The flat result (n_a + nq + 3 n_a^2,).
        na: Number of actuated coordinates.
        nq: Size of the configuration.
    """
    m = out[na + nq :].reshape(3, na, na)
    if forward:
        obj = object.__new__(ForwardDynamicsDerivatives)
        d = obj.__dict__
        d["qdd_a"] = out[:na]
        d["q"] = out[na : na + nq]
        d["dqdd_dq"] = m[0]
        d["dqdd_dqd"] = m[1]
        d["dqdd_dtau"] = m[2]
        return obj
    inv = object.__new__(InverseDynamicsDerivatives)
    d = inv.__dict__
    d["tau_a"] = out[:na]
    d["q"] = out[na : na + nq]
    d["dtau_dq"] = m[0]
    d["dtau_dqd"] = m[1]
    d["dtau_dqdd"] = m[2]
    return inv


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _classical_partials(
    model: pin.Model, data: pin.Data, frame: int
) -> tuple[np.ndarray, np.ndarray]:
    """``d/dq`` and ``d/dv`` (3, nv) of a frame origin's classical acceleration, world axes.

    From the body's spatial velocity ``(v_o, w)`` and acceleration ``(a_o,
    alpha)`` in WORLD (at the world's origin, whose derivatives are those of
    fixed axes and a fixed point): the point ``p`` has ``v_p = v_o + w x p``
    and ``a_p = a_o + alpha x p + w x v_p``. (Pinocchio's LOCAL_WORLD_ALIGNED
    ``dq`` partials hold the point fixed: they miss the ``dp/dq`` terms.)
    Needs ``computeForwardKinematicsDerivatives`` on ``data``.
    """
    dv_dq, da_dq, da_dv, J = pin.getFrameAccelerationDerivatives(
        model, data, frame, pin.ReferenceFrame.WORLD
    )
    pin.updateFramePlacement(model, data, frame)
    p = data.oMf[frame].translation
    vel = pin.getFrameVelocity(model, data, frame, pin.ReferenceFrame.WORLD)
    acc = pin.getFrameAcceleration(model, data, frame, pin.ReferenceFrame.WORLD)
    w, alpha = vel.angular, acc.angular
    v_p = vel.linear + np.cross(w, p)
    J_p = J[:3] - _skew(p) @ J[3:]  # the point's velocity Jacobian
    P, Wx, V, A = _skew(p), _skew(w), _skew(v_p), _skew(alpha)
    dvp_dq = dv_dq[:3] - P @ dv_dq[3:] + Wx @ J_p
    dq = da_dq[:3] - P @ da_dq[3:] + A @ J_p - V @ dv_dq[3:] + Wx @ dvp_dq
    dv = da_dv[:3] - P @ da_dv[3:] - V @ J[3:] + Wx @ J_p
    return dq, dv


def _spatial_partials(
    model: pin.Model, data: pin.Data, lf: Any, sel: Any
) -> tuple[np.ndarray, np.ndarray]:
    """A 6d loop's kept rows of ``d/dq`` and ``d/dv`` of ``psi = a_B - Ad(M_BA) a_A``.

    ``psi`` is the drift's expression (spatial accelerations, ``LOCAL``;
    :meth:`planar_pm.core.closure.Closure.drift`). The variation of
    ``Ad(M_BA)`` itself, ``((J_A - J_B) dq) x Ad(M_BA) a_A`` on the manifold,
    vanishes along its tangent (``G W = 0``), the only directions the ``q``
    partials are taken in. Needs ``computeForwardKinematicsDerivatives`` and
    the frame placements on ``data``.
    """
    _, aq_a, av_a, _ = pin.getFrameAccelerationDerivatives(model, data, lf.a, _LOCAL)
    _, aq_b, av_b, _ = pin.getFrameAccelerationDerivatives(model, data, lf.b, _LOCAL)
    Ad = data.oMf[lf.a].actInv(data.oMf[lf.b]).inverse().toActionMatrix()
    return (aq_b - Ad @ aq_a)[sel], (av_b - Ad @ av_a)[sel]


def _constraint_partials(robot: Any, data: pin.Data, q, v, a) -> tuple[np.ndarray, np.ndarray]:
    """``dc/dq`` and ``dc/dv`` (rank, nv) of the kept closure accelerations ``c = G a + Gdot v``.

    3d loops: the cut frames' classical accelerations (world axes); 6d loops:
    ``a_B - Ad(M_BA) a_A`` (``_spatial_partials``).
    """
    closure, model = robot.closure, robot.model
    pin.computeForwardKinematicsDerivatives(model, data, q, v, a)
    dc_dq = np.empty((closure.rank, model.nv))
    dc_dv = np.empty((closure.rank, model.nv))
    for fa, fb, i0, i1, sel in closure._plan3:
        qa_, va_ = _classical_partials(model, data, fa)
        qb_, vb_ = _classical_partials(model, data, fb)
        dc_dq[i0:i1] = (qa_ - qb_)[sel]
        dc_dv[i0:i1] = (va_ - vb_)[sel]
    if closure._plan6:
        pin.updateFramePlacements(model, data)
        for lf, i0, i1, sel in closure._plan6:
            dc_dq[i0:i1], dc_dv[i0:i1] = _spatial_partials(model, data, lf, sel)
    return dc_dq, dc_dv


def inverse_dynamics_derivatives(
    robot: Any, st: State, qdd_a: np.ndarray
) -> InverseDynamicsDerivatives:
    """The derivatives of :meth:`planar_pm.State.inverse_dynamics` at ``st`` and ``qdd_a``.

    Args:
        robot: The robot.
        st: The state (assembled, with its velocity).
        qdd_a: Actuated accelerations (n_a,) [rad/s^2 or m/s^2], checked.
    """
    model, closure, data = robot.model, robot.closure, st.data
    d = data.pin
    ia, iu = robot.active_index, robot.dependent_index
    q, v, f = st.q, st._need_v(), st.factor
    W, Wd = st.W, st.Wdot
    # the acceleration on the manifold: a_a = qdd_a, G_u a_u = -(G_a qdd_a + Gdot v)
    a = np.zeros(model.nv)
    a[ia] = qdd_a
    a[iu] = f.solve(-closure.drift(d, q, v, a))
    # dW/dq_a,j: Wdot along W e_j (before the derivative passes reuse the data)
    GdW = [closure.jacobian_rate_times(d, q, W[:, j], W) for j in range(robot.n_active)]
    dW = [np.zeros((model.nv, robot.n_active)) for _ in GdW]
    for D, g in zip(dW, GdW):
        D[ia] = 0.0
        D[iu] = f.solve(-g)
    dc_dq, dc_dv = _constraint_partials(robot, d, q, v, a)
    tau_o = pin.rnea(model, d, q, v, a).copy()
    dtau_dq, dtau_dv, M = (np.array(x) for x in pin.computeRNEADerivatives(model, d, q, v, a))
    M = np.triu(M) + np.triu(M, 1).T

    def accel(rhs: np.ndarray) -> np.ndarray:
        out = np.zeros((model.nv, rhs.shape[1]))
        out[iu] = f.solve(-rhs)
        return out

    # q_a: dq = W, dv = Wdot, da from the closure accelerations
    dA_q = accel(dc_dq @ W + dc_dv @ Wd)
    d_q = W.T @ (dtau_dq @ W + dtau_dv @ Wd + M @ dA_q)
    d_q += np.column_stack([D.T @ tau_o for D in dW])
    # qd_a: dv = W
    dA_v = accel(dc_dv @ W)
    d_v = W.T @ (dtau_dv @ W + M @ dA_v)
    M_a = W.T @ M @ W
    tau_a = W.T @ tau_o
    finite_result(d_q, "inverse_dynamics_derivatives", qd_a=st.qd_a, qdd_a=qdd_a)
    return InverseDynamicsDerivatives(tau_a, q.copy(), d_q, d_v, M_a)


def forward_dynamics_derivatives(
    robot: Any, st: State, tau_a: np.ndarray
) -> ForwardDynamicsDerivatives:
    """The derivatives of :meth:`planar_pm.State.forward_dynamics` at ``st`` and ``tau_a``.

    Args:
        robot: The robot.
        st: The state (assembled, with its velocity).
        tau_a: Actuated efforts (n_a,) [N m or N], checked.
    """
    qdd = st.forward_dynamics(tau_a)
    idd = inverse_dynamics_derivatives(robot, st, qdd)
    Minv = np.linalg.inv(idd.dtau_dqdd)
    return ForwardDynamicsDerivatives(qdd, idd.q, -Minv @ idd.dtau_dq, -Minv @ idd.dtau_dqd, Minv)


@dataclass(frozen=True)
class LinearModel:
    """The dynamics linearised about an operating point: ``x = (q_a, qd_a)``, ``u = tau_a``.

    Continuous (``dt is None``): ``dx/dt ~ xdot0 + A (x - x0) + B (u - u0)``.
    Discrete (zero-order hold over ``dt``), about an equilibrium (``xdot0 =
    0``): ``x[k+1] - x0 ~ A (x[k] - x0) + B (u[k] - u0)``, with ``A =
    e^(A_c dt)`` and ``B = int_0^dt e^(A_c s) ds B_c``.

    Attributes:
        A: State matrix (2 n_a, 2 n_a).
        B: Input matrix (2 n_a, n_a).
        x0: The operating state ``(q_a, qd_a)`` (2 n_a,).
        u0: The operating efforts (n_a,) [N m or N].
        xdot0: ``(qd_a, qdd_a)`` at the operating point (2 n_a,), with the
            friction when one is given (zero at an equilibrium).
        q: The assembled configuration (nq,), Pinocchio order.
        dt: The sampling period [s], or ``None`` for the continuous model.
    """

    A: np.ndarray
    B: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    xdot0: np.ndarray
    q: np.ndarray
    dt: float | None


def linear_model(
    fdd: ForwardDynamicsDerivatives,
    q_a: np.ndarray,
    qd_a: np.ndarray,
    tau_a: np.ndarray,
    friction: Any = None,
    dt: float | None = None,
) -> LinearModel:
    """``A``, ``B`` from the forward dynamics' derivatives (at ``tau_a - F(qd_a)``).

    With ``friction`` (a :class:`planar_pm.Friction`), its viscous part enters
    ``A`` (``dqdd/dqd_a -= M_a^-1 viscous``); its Coulomb part is in the
    operating point only (its derivative is zero away from ``qd = 0``, and
    with smoothing the linear model holds only inside the smoothing band).

    Args:
        fdd: :meth:`planar_pm.ParallelRobot.forward_dynamics_derivatives` at
            the net efforts (``tau_a`` minus the friction).
        q_a: The operating coordinates (n_a,).
        qd_a: The operating rates (n_a,).
        tau_a: The operating efforts (n_a,), before friction.
        friction: A friction law, or ``None``.
        dt: Sampling period of a zero-order-hold discretisation [s], or
            ``None``.
    """
    from scipy.linalg import expm

    n = len(qd_a)
    dqd = fdd.dqdd_dqd.copy()
    if friction is not None:
        dqd -= fdd.dqdd_dtau * float(friction.viscous)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [fdd.dqdd_dq, dqd]])
    B = np.vstack([np.zeros((n, n)), fdd.dqdd_dtau])
    if dt is not None:  # zero-order hold: the exponential of [[A, B], [0, 0]] dt
        big = np.zeros((3 * n, 3 * n))
        big[: 2 * n, : 2 * n] = A * dt
        big[: 2 * n, 2 * n :] = B * dt
        E = expm(big)
        A, B = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n :]
    return LinearModel(
        A,
        B,
        np.concatenate((q_a, qd_a)),
        np.array(tau_a, dtype=float),
        np.concatenate((qd_a, fdd.qdd_a)),
        fdd.q,
        dt,
    )
