"""The actuated motion of a task motion: per sample configuration, velocity and acceleration.

:meth:`planar_pm.ParallelRobot.joint_motion` delegates here: the kind's
closed form (or Newton from the previous sample) for the configuration,
then ``[G; J_X] v = [0; Xdot]`` and ``[G; J_X] a = [-Gdot v; Xddot - Jdot_X
v]``, and with the path check the singularity margins of every sample.

Where the compiled core runs (:mod:`planar_pm.core.compiled`) on the planar
kernel and the kind has a closed form for it (its ``_pose_program``), one
compiled pass does it all (:func:`program_pass`): every sample's
configuration by the closed form, its motion with ``[G; J_X]`` solved block
by block, the screened margins, the revolute coordinates unwrapped; a run
keeps every few samples' exact margins for its path check
(:func:`checked_motion`, :class:`PathSamples`). Otherwise, or where the pass
refuses a sample, the configurations come first, each revolute coordinate
unwrapped along the path by whole turns at once (:func:`path_configurations`), then the
per-sample part of every sample in one call of the compiled
``motion_batch``, which also screens the margins: a sample whose margins it
proves above the threshold needs no singular value decomposition, the others
get their exact value. The samples it refuses go through the Python path
(:func:`sample_motion`, the reference loop's own body), and every margin near
or below the threshold is decided again on the Python path's own matrices, so
that the errors, their first failing sample and the margin they report are
the reference's.
``PLANAR_PM_BACKEND=python`` or ``data.compiled = False`` runs the reference
loop, :func:`reference_motion`.
"""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from planar_pm._checks import finite_result
from planar_pm.core import compiled
from planar_pm.core.numerics import SINGULAR_THRESHOLD, TWO_PI, inverse_condition_batch
from planar_pm.errors import (
    InvalidInputError,
    ReferencePathError,
    SingularConfigurationError,
    UnreachablePoseError,
)

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: A compiled margin below ``threshold (1 + SCREEN_SLACK)`` is decided again on the
#: Python path's matrices (the compiled screen clears margins above ``threshold (1 +
#: 1e-6)``; its exact values differ from numpy's by about 1e-15).
SCREEN_SLACK = 1e-9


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
    """The body of :meth:`planar_pm.ParallelRobot.joint_motion`.

    Args:
        robot: The robot (:class:`planar_pm.ParallelRobot`, with a task frame).
        times: Sample times (N,) [s] (for the error messages).
        X: Task poses (N, task_dim).
        Xd: Task velocities (N, task_dim).
        Xdd: Task accelerations (N, task_dim).
        modes: Working mode, as :meth:`planar_pm.ParallelRobot.joint_motion` takes it.
        check: Raise :class:`planar_pm.ReferencePathError` at the first sample out
            of reach or too near a singularity.

    Returns:
        ``(q_a, qd_a, qdd_a)``, each (N, n_a); NaN rows where a sample is out of
        reach (without ``check``) or ``[G; J_X]`` is singular.
    """
    times, X, Xd, Xdd = checked_inputs(robot, times, X, Xd, Xdd)
    cc = robot._compiled_chain(robot._data)
    if cc is None:
        return reference_motion(robot, times, X, Xd, Xdd, modes, check=check)
    return _compiled_motion(robot, cc, times, X, Xd, Xdd, modes, check)[:3]


def checked_inputs(
    robot: Any, times: object, X: object, Xd: object, Xdd: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`joint_motion`'s arguments as float arrays, checked.

    Args:
        robot: The robot (with a task frame).
        times: Sample times (N,) [s].
        X: Task poses (N, task_dim).
        Xd: Task velocities (N, task_dim).
        Xdd: Task accelerations (N, task_dim).

    Returns:
        ``(times, X, Xd, Xdd)`` as float arrays.

    Raises:
        InvalidInputError: ``X``, ``Xd`` or ``Xdd`` not finite numbers (N, task_dim).
    """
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
    return times, arrays[0], arrays[1], arrays[2]


def checked_motion(
    robot: Any,
    times: np.ndarray,
    X: np.ndarray,
    Xd: np.ndarray,
    Xdd: np.ndarray,
    modes: object,
    stride: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, PathSamples | None]:
    """:func:`joint_motion` with ``check``, and the pass's every ``stride``-th sample.

    What :func:`planar_pm.simulate` tabulates: the motion as
    :func:`joint_motion` gives it, and where the compiled reference pass ran
    (:func:`program_pass`) its samples ``0, stride, 2 stride, ...`` with their
    exact margins, for the run's path check (:func:`planar_pm.core.maps.path_check_of`);
    ``None`` elsewhere (the path check computes its own).

    Args:
        robot: The robot (with a task frame).
        times: Sample times (N,) [s].
        X: Task poses (N, task_dim), finite.
        Xd: Task velocities (N, task_dim), finite.
        Xdd: Task accelerations (N, task_dim), finite.
        modes: Working mode, as :func:`joint_motion`.
        stride: Every how many samples the path check looks (>= 1).

    Returns:
        ``(q_a, qd_a, qdd_a, samples)``.
    """
    times, X, Xd, Xdd = checked_inputs(robot, times, X, Xd, Xdd)
    cc = robot._compiled_chain(robot._data)
    if cc is None:
        return (*reference_motion(robot, times, X, Xd, Xdd, modes, check=True), None)
    return _compiled_motion(robot, cc, times, X, Xd, Xdd, modes, True, stride)


class PathSamples(NamedTuple):
    """Every ``stride``-th sample of a compiled reference pass (:func:`program_pass`)."""

    #: The samples' indices (K,), ``0, stride, ...``.
    rows: np.ndarray
    #: Their configurations (K, nq), unwrapped as the pass's.
    Q: np.ndarray
    #: Their exact parallel margins (K,) (``G_u``'s inverse condition).
    parallel: np.ndarray
    #: Their exact serial margins (K,) (``[G; J_X]``'s).
    serial: np.ndarray
    #: ``det G_u`` with unit columns (K,) (the assembly labels' sign).
    det: np.ndarray

    @classmethod
    def every(cls, stride: int, Q: np.ndarray, margins: np.ndarray, det: np.ndarray) -> PathSamples:
        """Rows ``0, stride, ...`` of a pass's results (``reference_batch``'s).

        Args:
            stride: Every how many samples (>= 1).
            Q: The pass's configurations (N, nq).
            margins: Its margins (N, 2), exact at those rows.
            det: Its ``det G_u`` (N,), at those rows.
        """
        k = np.arange(0, len(Q), stride)
        return cls(k, Q[k], margins[k, 0], margins[k, 1], det[k])


def program_pass(
    robot: Any,
    cc: Any,
    X: np.ndarray,
    Xd: np.ndarray,
    Xdd: np.ndarray,
    modes: object,
    *,
    unwrap: bool,
    threshold: float,
    stride: int,
) -> tuple[np.ndarray, ...] | None:
    """The compiled reference pass: per sample the kind's closed form, then its motion.

    ``cc.reference_batch`` with the kind's program in ``modes`` (the robot's
    ``_pose_program`` hook): every sample's
    configuration, with ``unwrap`` each revolute coordinate next to the
    previous sample's (:func:`unwrap`, the reference loop's rule), its motion
    as ``motion_batch``'s and its margins screened against ``threshold`` (< 0:
    none), exact at every ``stride``-th sample. ``None`` where it does not run
    (no program, a chain or task off the planar kernel) or where it refuses a
    sample (out of reach, singular, not finite): the caller's path then
    decides, with its errors.

    Args:
        robot: The robot (with a task frame).
        cc: Its compiled chain.
        X: Task poses (N, task_dim), finite.
        Xd: Task velocities (N, task_dim), finite.
        Xdd: Task accelerations (N, task_dim), finite.
        modes: Working mode, the kind's own form.
        unwrap: Unwrap the revolute coordinates along the path.
        threshold: The margins' screen (``SINGULAR_THRESHOLD``; < 0: no margins).
        stride: Exact margins and ``det G_u`` at every ``stride``-th sample.

    Returns:
        ``(Q, qd_a, qdd_a, margins, det)`` as ``reference_batch`` gives them, or ``None``.
    """
    rows = [int(r) for r in robot._task_rows]
    if not cc.planar or any(r not in (0, 1, 5) for r in rows) or not len(X):
        return None
    program = robot._pose_program(modes)
    if program is None or not len(program):
        return None
    Q, qd, qdd, margins, det, status = cc.reference_batch(
        X,
        Xd,
        Xdd,
        np.asarray(program, dtype=float).reshape(-1, 12),
        int(robot._task_id),
        rows,
        unwrap,
        [int(i) for i in robot._revolute_indices],
        threshold,
        stride,
        _threads(),
    )
    if (status == compiled.BUSY).any():
        raise compiled.busy(robot._data)
    if status.any():
        return None
    return Q, qd, qdd, margins, det


def reference_motion(
    robot: Any,
    times: np.ndarray,
    X: np.ndarray,
    Xd: np.ndarray,
    Xdd: np.ndarray,
    modes: object = None,
    *,
    check: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Python path of :func:`joint_motion` (checked arrays), one sample after another.

    Per sample the configuration (:func:`sample_configuration`) and the
    motion (:func:`sample_motion`); with ``check`` the margins of every
    sample before the first one out of reach in one batched SVD
    (:func:`check_margins`).

    Args:
        robot: The robot (with a task frame).
        times: Sample times (N,) [s].
        X: Task poses (N, task_dim), finite.
        Xd: Task velocities (N, task_dim), finite.
        Xdd: Task accelerations (N, task_dim), finite.
        modes: Working mode, as :func:`joint_motion`.
        check: As :func:`joint_motion`.

    Returns:
        ``(q_a, qd_a, qdd_a)``, each (N, n_a), as :func:`joint_motion`.
    """
    n = len(times)
    out = [np.full((n, robot.n_active), np.nan) for _ in range(3)]
    d = robot._data.pin
    q_prev: np.ndarray | None = None
    ia, iu = robot.active_index, robot.dependent_index
    G_u = np.empty((n, len(iu), len(iu)))
    GJ = np.empty((n, robot.nv, robot.nv))
    failed = n  # the first sample out of reach
    unreachable: UnreachablePoseError | None = None
    Qb = robot._ik_batch(X, modes)  # a kind's closed form for every sample at once, or None
    for k in range(n):
        try:
            q = sample_configuration(robot, X[k], None if Qb is None else Qb[k], modes, q_prev)
        except UnreachablePoseError as exc:
            if check:  # a singularity before it is the first failure, if any
                unreachable = exc
                failed = k
                break
            failed = min(failed, k)
            continue
        q_prev = q
        G_u[k], GJ[k], v, a = sample_motion(robot, d, q, X[k], Xd[k], Xdd[k])
        if v is None or a is None:  # [G; J_X] singular: no motion, a zero serial margin
            continue
        out[0][k], out[1][k], out[2][k] = q.take(ia), v.take(ia), a.take(ia)
    if check:
        check_margins(robot, times, X, G_u[:failed], GJ[:failed])
        if unreachable is not None:
            raise ReferencePathError(float(times[failed]), X[failed], unreachable) from None
    return out[0], out[1], out[2]


def sample_configuration(
    robot: Any, X: np.ndarray, q_batch: np.ndarray | None, modes: object, q_prev: np.ndarray | None
) -> np.ndarray:
    """One sample's configuration (nq,), as the reference loop makes it.

    The batched closed form's row ``q_batch`` where it is finite, else the
    kind's single closed form (which raises the pose's error); without a
    closed form Newton's method (:meth:`planar_pm.ParallelRobot.pose_configuration`),
    from ``q_prev`` when there is one. A closed form's result is unwrapped
    next to ``q_prev`` (:func:`unwrap`).

    Args:
        robot: The robot (with a task frame).
        X: The task pose (task_dim,).
        q_batch: Its row of the kind's batched closed form (nq,), or ``None``.
        modes: Working mode, as :func:`joint_motion`.
        q_prev: The previous sample's configuration (nq,), or ``None``.

    Returns:
        The configuration (nq,), Pinocchio order.

    Raises:
        UnreachablePoseError: ``X`` is out of reach.
    """
    if q_batch is not None and np.isfinite(q_batch).all():
        q = q_batch.copy()
    else:  # no batch, or out of reach: the single closed form raises its error
        q = robot._ik_closed_form(X, modes)  # None: no closed form
    if q is None and q_prev is None:
        return robot.pose_configuration(X, modes, check=False)
    if q is None:
        return robot.pose_configuration(X, q_guess=q_prev, check=False)
    if q_prev is not None:
        return unwrap(robot, q, q_prev)
    return q


def sample_motion(
    robot: Any, d: pin.Data, q: np.ndarray, X: np.ndarray, Xd: np.ndarray, Xdd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """One sample's motion on the Python path: ``(G_u, [G; J_X], v, a)``.

    ``v`` from ``[G; J_X] v = [0; Xdot]``, ``a`` from ``[G; J_X] a = [-drift;
    Xddot - Jdot_X v]`` (the drift ``Gdot v`` of the kept closure rows and
    ``Jdot_X v`` the task frame's classical acceleration at zero joint
    accelerations). Where ``[G; J_X]`` is singular, ``v`` and ``a`` are
    ``None`` and the second matrix zero (its margin 0).

    Args:
        robot: The robot (with a task frame).
        d: The ``pin.Data`` to compute on.
        q: The configuration (nq,), loops closed.
        X: The task pose (task_dim,) (for the error message).
        Xd: The task velocity (task_dim,).
        Xdd: The task acceleration (task_dim,).

    Returns:
        ``G_u`` (n_u, n_u), ``[G; J_X]`` (nv, nv), ``v`` and ``a`` (nv,) or ``None``.

    Raises:
        InputOverflowError: ``a`` is not finite.
    """
    model = robot.model
    G = robot.closure.jacobian(d, q)
    J = np.vstack((G, robot._task_jacobian_from_data(d)))
    G_u = G[:, robot.dependent_index]
    try:
        v = np.linalg.solve(J, np.concatenate((np.zeros(robot.closure.rank), Xd)))
    except np.linalg.LinAlgError:
        return G_u, np.zeros_like(J), None, None
    drift = robot.closure.drift(d, q, v)
    pin.forwardKinematics(model, d, q, v, np.zeros(model.nv))
    acc = pin.getFrameClassicalAcceleration(model, d, robot._task_id, _LWA)
    jd = np.concatenate((acc.linear, acc.angular))[robot._task_rows]
    a = np.linalg.solve(J, np.concatenate((-drift, Xdd - jd)))
    finite_result(a, "joint_motion", X=X, Xd=Xd, Xdd=Xdd)  # NaN: unreachable only
    return G_u, J, v, a


def check_margins(
    robot: Any, times: np.ndarray, X: np.ndarray, G_u: np.ndarray, GJ: np.ndarray
) -> None:
    """Raise :class:`planar_pm.ReferencePathError` at the first sample too near a singularity.

    The measures of :meth:`planar_pm.ParallelRobot.check_singularity_margins`, batched.

    Args:
        robot: The robot.
        times: Sample times (N,) [s].
        X: Task poses (N, task_dim).
        G_u: The samples' ``G_u`` (K, n_u, n_u), K <= N.
        GJ: The samples' ``[G; J_X]`` (K, nv, nv).
    """
    if not len(G_u):
        return
    par = inverse_condition_batch(G_u)
    ser = inverse_condition_batch(GJ)
    bad = np.flatnonzero((par < SINGULAR_THRESHOLD) | (ser < SINGULAR_THRESHOLD))
    if bad.size:
        k = int(bad[0])
        _raise_singular(times, X, k, float(par[k]), float(ser[k]))


def _raise_singular(times: np.ndarray, X: np.ndarray, k: int, par: float, ser: float) -> None:
    """:func:`check_margins`' error at sample ``k`` with its margins ``par``, ``ser``."""
    kind, m = ("parallel", par) if par < SINGULAR_THRESHOLD else ("serial", ser)
    exc = SingularConfigurationError(kind, float(m), SINGULAR_THRESHOLD)
    raise ReferencePathError(float(times[k]), X[k], exc)


def unwrap(robot: Any, q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``q`` with each revolute coordinate shifted by ``2 pi k`` nearest to ``ref``.

    Args:
        robot: The robot (its revolute coordinates).
        q: A configuration (nq,).
        ref: The configuration to stay next to (nq,).

    Returns:
        The shifted configuration (nq,).
    """
    out = q.copy()
    for i in robot._revolute_indices:
        out[i] += TWO_PI * round((ref[i] - q[i]) / TWO_PI)
    return out


def unwrap_path(robot: Any, Q: np.ndarray, ref: np.ndarray | None) -> np.ndarray:
    """:func:`unwrap` along consecutive configurations (K, nq) at once, to the same bits.

    Row ``k`` unwrapped next to row ``k - 1`` as unwrapped (the first next
    to ``ref``; with ``ref`` ``None`` as it is). Where no coordinate moves
    by 0.4 turn from one row to the next, every row keeps the first row's
    turns; otherwise the turns of each row are the cumulated turns between
    raw rows, checked against :func:`unwrap`'s own rule on the rows before,
    and where the check fails (two samples half a turn apart, rounded to
    even), one row after another as :func:`unwrap` does.

    Args:
        robot: The robot (its revolute coordinates).
        Q: Configurations (K, nq), a path's consecutive samples.
        ref: The configuration before the first (nq,), or ``None``.

    Returns:
        The unwrapped configurations (K, nq).
    """
    out = Q.copy()
    idx = list(robot._revolute_indices)
    if not idx or not len(Q):
        return out
    R = Q[:, idx]
    first = np.zeros(len(idx)) if ref is None else np.round((ref[idx] - R[0]) / TWO_PI)
    exact = True
    small = np.abs(R).max() < 1e9 and np.abs(first).max() < 1e8
    if small and np.abs(np.diff(R, axis=0)).max(initial=0.0) <= 0.8 * np.pi:
        # no step of even 0.4 turn: every row keeps the first row's turns (the rounded
        # ratio is within 1e-6 of a whole number plus at most 0.4, far from a half)
        U = R + TWO_PI * first
    else:
        steps = np.empty_like(R)
        steps[0] = first
        steps[1:] = np.round((R[:-1] - R[1:]) / TWO_PI)
        turns = np.cumsum(steps, axis=0)
        U = R + TWO_PI * turns
        exact = bool((np.round((U[:-1] - R[1:]) / TWO_PI) == turns[1:]).all())
    if exact:
        if ref is None:
            U[0] = R[0]
        out[:, idx] = U
        return out
    prev = ref
    for k in range(len(Q)):  # the rule at half a turn: one row at a time
        out[k] = Q[k] if prev is None else unwrap(robot, Q[k], prev)
        prev = out[k]
    return out


def path_configurations(
    robot: Any, X: np.ndarray, modes: object, check: bool
) -> tuple[np.ndarray, int, UnreachablePoseError | None]:
    """The configurations of :func:`reference_motion`'s samples, batched where they can be.

    Runs of samples that the kind's batched closed form reaches are
    unwrapped at once (:func:`unwrap_path`); every other sample as the
    reference loop takes it (:func:`sample_configuration`).

    Args:
        robot: The robot (with a task frame).
        X: Task poses (N, task_dim), finite.
        modes: Working mode, as :func:`joint_motion`.
        check: Stop at the first sample out of reach.

    Returns:
        The configurations (N, nq) (NaN rows out of reach, and with ``check``
        from the first such sample on), the first sample out of reach (N if
        none) and, with ``check``, its error.
    """
    n = len(X)
    Qb = robot._ik_batch(X, modes)
    fin = np.isfinite(Qb).all(axis=1) if Qb is not None else np.zeros(n, dtype=bool)
    if Qb is not None and fin.all():  # every sample in reach: one run
        return unwrap_path(robot, Qb, None), n, None
    Q = np.full((n, robot.nq), np.nan)
    q_prev: np.ndarray | None = None
    failed = n
    k = 0
    while k < n:
        if fin[k]:
            stop = k + int(np.argmin(fin[k:])) if not fin[k:].all() else n
            Q[k:stop] = unwrap_path(robot, Qb[k:stop], q_prev)
            q_prev = Q[stop - 1]
            k = stop
            continue
        try:
            q = sample_configuration(robot, X[k], None if Qb is None else Qb[k], modes, q_prev)
        except UnreachablePoseError as exc:
            if check:
                return Q, k, exc
            failed = min(failed, k)
            k += 1
            continue
        Q[k] = q_prev = q
        k += 1
    return Q, failed, None


def _threads() -> int:
    """Threads of the compiled batch: one per core this process may use (0: the core's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not on Linux
        return 0


def _compiled_motion(
    robot: Any,
    cc: Any,
    times: np.ndarray,
    X: np.ndarray,
    Xd: np.ndarray,
    Xdd: np.ndarray,
    modes: object,
    check: bool,
    stride: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, PathSamples | None]:
    """:func:`reference_motion`'s results and errors through the compiled core.

    The kind's program first (:func:`program_pass`, every sample in one call);
    where it does not run or refuses a sample, the configurations here
    (:func:`path_configurations`) and ``motion_batch``. With ``stride`` the
    fourth result is the pass's :class:`PathSamples` (``None`` without the pass).
    """
    n = len(times)
    data = robot._data
    d = data.pin
    ia = robot.active_index
    threshold = SINGULAR_THRESHOLD if check else -1.0
    done_pass = program_pass(
        robot, cc, X, Xd, Xdd, modes, unwrap=True, threshold=threshold, stride=stride or n
    )
    if done_pass is not None:
        Q, qd, qdd, margins, det = done_pass
        if check:
            decide_margins(robot, d, times, X, Q, margins[:, 0], margins[:, 1], {})
        samples = PathSamples.every(stride, Q, margins, det) if stride else None
        return Q[:, ia], qd, qdd, samples
    out = [np.full((n, robot.n_active), np.nan) for _ in range(3)]
    Q, failed, unreachable = path_configurations(robot, X, modes, check)
    stop = failed if check else n
    rows = np.flatnonzero(np.isfinite(Q[:stop]).all(axis=1))
    every = len(rows) == n  # every sample reached: the arrays themselves, no copies
    qd, qdd, margins, status = cc.motion_batch(
        Q if every else Q[rows],
        Xd if every else Xd[rows],
        Xdd if every else Xdd[rows],
        int(robot._task_id),
        [int(r) for r in robot._task_rows],
        SINGULAR_THRESHOLD if check else -1.0,
        _threads(),
    )
    if (status == compiled.BUSY).any():
        raise compiled.busy(data)
    done = status == 0
    k_ok = rows[done]
    out[0][k_ok] = Q[np.ix_(k_ok, ia)]
    out[1][k_ok], out[2][k_ok] = qd[done], qdd[done]
    par = np.full(n, np.inf)
    ser = np.full(n, np.inf)
    par[rows], ser[rows] = margins[:, 0], margins[:, 1]
    matrices: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for k in rows[~done].tolist():  # refused rows, in order: the Python path and its errors
        G_u, GJ, v, a = sample_motion(robot, d, Q[k], X[k], Xd[k], Xdd[k])
        matrices[k] = (G_u, GJ)
        par[k], ser[k] = inverse_condition_batch(G_u[None])[0], inverse_condition_batch(GJ[None])[0]
        if v is not None and a is not None:
            out[0][k], out[1][k], out[2][k] = Q[k].take(ia), v.take(ia), a.take(ia)
    if check:
        decide_margins(robot, d, times, X, Q, par, ser, matrices)
        if unreachable is not None:
            raise ReferencePathError(float(times[failed]), X[failed], unreachable) from None
    return out[0], out[1], out[2], None


def decide_margins(
    robot: Any,
    d: pin.Data,
    times: np.ndarray,
    X: np.ndarray,
    Q: np.ndarray,
    par: np.ndarray,
    ser: np.ndarray,
    matrices: dict[int, tuple[np.ndarray, np.ndarray]],
) -> None:
    """Raise at the first sample whose compiled margins the Python path's matrices confirm low.

    Every sample whose compiled margin ``par`` or ``ser`` (N,) lies below
    ``SINGULAR_THRESHOLD (1 + SCREEN_SLACK)`` is decided again on ``G_u`` and
    ``[G; J_X]`` as :func:`sample_motion` makes them at ``Q[k]`` (``matrices``:
    those made already, by sample), so that the error, its sample and its
    margin are the reference's.

    Args:
        robot: The robot (with a task frame).
        d: The ``pin.Data`` to compute on.
        times: Sample times (N,) [s] (for the error).
        X: Task poses (N, task_dim) (for the error).
        Q: The samples' configurations (N, nq).
        par: Their compiled parallel margins (N,).
        ser: Their compiled serial margins (N,).
        matrices: ``(G_u, [G; J_X])`` by sample, those made already (filled here).

    Raises:
        ReferencePathError: At the first sample below the threshold.
    """
    near = SINGULAR_THRESHOLD * (1.0 + SCREEN_SLACK)
    for k in np.flatnonzero((par < near) | (ser < near)).tolist():  # the reference decides
        if k not in matrices:
            matrices[k] = _sample_matrices(robot, d, Q[k])
        G_u, GJ = matrices[k]
        p = float(inverse_condition_batch(G_u[None])[0])
        s = float(inverse_condition_batch(GJ[None])[0])
        if p < SINGULAR_THRESHOLD or s < SINGULAR_THRESHOLD:
            _raise_singular(times, X, k, p, s)


def _sample_matrices(robot: Any, d: pin.Data, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``G_u`` and ``[G; J_X]`` at ``q``, as :func:`sample_motion` makes them."""
    G = robot.closure.jacobian(d, q)
    return G[:, robot.dependent_index], np.vstack((G, robot._task_jacobian_from_data(d)))
