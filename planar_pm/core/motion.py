"""The actuated motion of a task motion: per sample configuration, velocity and acceleration.

:meth:`planar_pm.ParallelRobot.joint_motion` delegates here: the kind's
closed form (or Newton from the previous sample) for the configuration,
then ``[G; J_X] v = [0; Xdot]`` and ``[G; J_X] a = [-Gdot v; Xddot - Jdot_X
v]``, and with the path check the singularity margins of every sample in
one batched SVD.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import finite_result
from planar_pm.core.numerics import SINGULAR_THRESHOLD, TWO_PI, inverse_condition_batch
from planar_pm.errors import (
    InvalidInputError,
    ReferencePathError,
    SingularConfigurationError,
    UnreachablePoseError,
)

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def joint_motion(
    robot: Any,
    times: np.ndarray,
    X: np.ndarray,
    Xd: np.ndarray,
    Xdd: np.ndarray,
    modes: object = None,
    *,
    check: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The body of :meth:`planar_pm.ParallelRobot.joint_motion`."""
    robot._need_task()
    times = np.asarray(times, dtype=float).reshape(-1)
    n = len(times)
    m = robot.task_dim
    arrays = []
    for name, arr in (("X", X), ("Xd", Xd), ("Xdd", Xdd)):
        try:
            a_ = np.asarray(arr, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError(name, arr, "not numeric") from None
        if a_.shape != (n, m) or not np.isfinite(a_).all():
            raise InvalidInputError(name, arr, f"expected finite ({n}, {m}), got {a_.shape}")
        arrays.append(a_)
    X, Xd, Xdd = arrays
    out = [np.full((n, robot.n_active), np.nan) for _ in range(3)]
    data = robot._data
    d = data.pin
    model = robot.model
    q_prev: np.ndarray | None = None
    ia, iu = robot.active_index, robot.dependent_index
    G_u = np.empty((n, len(iu), len(iu)))
    GJ = np.empty((n, robot.nv, robot.nv))
    zero_rows = np.zeros(robot.closure.rank)
    zero_v = np.zeros(model.nv)
    failed = n  # the first sample out of reach
    unreachable: UnreachablePoseError | None = None
    Qb = robot._ik_batch(X, modes)  # a kind's closed form for every sample at once, or None
    for k in range(n):
        try:
            if Qb is not None and np.isfinite(Qb[k]).all():
                q = Qb[k].copy()
            else:  # no batch, or out of reach: the single closed form raises its error
                q = robot._ik_closed_form(X[k], modes)  # None: no closed form
            if q is None and q_prev is None:
                q = robot.pose_configuration(X[k], modes, check=False)
            elif q is None:
                q = robot.pose_configuration(X[k], q_guess=q_prev, check=False)
            elif q_prev is not None:
                q = unwrap(robot, q, q_prev)
        except UnreachablePoseError as exc:
            if check:  # a singularity before it is the first failure, if any
                unreachable = exc
                failed = k
                break
            failed = min(failed, k)
            continue
        q_prev = q
        G = robot.closure.jacobian(d, q)
        J = np.vstack((G, robot._task_jacobian_from_data(d)))
        G_u[k], GJ[k] = G[:, iu], J
        try:
            v = np.linalg.solve(J, np.concatenate((zero_rows, Xd[k])))
        except np.linalg.LinAlgError:
            GJ[k] = 0.0
            continue
        drift = robot.closure.drift(d, q, v)
        pin.forwardKinematics(model, d, q, v, zero_v)
        acc = pin.getFrameClassicalAcceleration(model, d, robot._task_id, _LWA)
        jd = np.concatenate((acc.linear, acc.angular))[robot._task_rows]
        a = np.linalg.solve(J, np.concatenate((-drift, Xdd[k] - jd)))
        finite_result(a, "joint_motion", X=X[k], Xd=Xd[k], Xdd=Xdd[k])  # NaN: unreachable only
        out[0][k], out[1][k], out[2][k] = q.take(ia), v.take(ia), a.take(ia)
    if check:
        check_margins(robot, times, X, G_u[:failed], GJ[:failed])
        if unreachable is not None:
            raise ReferencePathError(float(times[failed]), X[failed], unreachable) from None
    return out[0], out[1], out[2]


def check_margins(
    robot: Any, times: np.ndarray, X: np.ndarray, G_u: np.ndarray, GJ: np.ndarray
) -> None:
    """Raise :class:`planar_pm.ReferencePathError` at the first sample too near a singularity.

    The measures of :meth:`planar_pm.ParallelRobot.check_singularity_margins`, batched.
    """
    if not len(G_u):
        return
    par = inverse_condition_batch(G_u)
    ser = inverse_condition_batch(GJ)
    bad = np.flatnonzero((par < SINGULAR_THRESHOLD) | (ser < SINGULAR_THRESHOLD))
    if bad.size:
        k = int(bad[0])
        kind, m = ("parallel", par[k]) if par[k] < SINGULAR_THRESHOLD else ("serial", ser[k])
        exc = SingularConfigurationError(kind, float(m), SINGULAR_THRESHOLD)
        raise ReferencePathError(float(times[k]), X[k], exc)


def unwrap(robot: Any, q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``q`` with each revolute coordinate shifted by ``2 pi k`` nearest to ``ref``."""
    out = q.copy()
    for i in robot._revolute_indices:
        out[i] += TWO_PI * round((ref[i] - q[i]) / TWO_PI)
    return out
