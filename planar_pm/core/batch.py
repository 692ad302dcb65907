"""Dynamics of N assembled states at once: the compiled core's batches, or a State per row.

:meth:`planar_pm.ParallelRobot.inverse_dynamics_batch` and
:meth:`~planar_pm.ParallelRobot.forward_dynamics_batch` delegate here: the
arguments checked, the compiled core's ``<method>_batch`` over every row
(it checks the closure of each row itself), and where it refuses a row that
row through the Python path, which raises the library's error; without the
compiled core, a :meth:`~planar_pm.ParallelRobot.state_at` per row.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from planar_pm._checks import positive_number
from planar_pm.core import compiled
from planar_pm.core.numerics import FK_TOL
from planar_pm.core.state import RobotData
from planar_pm.errors import AssemblyError, InvalidInputError, NonFiniteInputError, PlanarPMError


def run_batch(
    robot: Any,
    method: str,
    Q: object,
    qd_a: object,
    third: object,
    name: str,
    tol: float | None,
    data: RobotData | None,
    threads: int | None,
) -> np.ndarray:
    """A batched ``method`` (``"inverse_dynamics"`` or ``"forward_dynamics"``).

    The compiled core's ``<method>_batch`` over every row (it checks the
    closure of each row itself, status 3); where it refuses a row, that
    row through the Python path raises the library's error. Without the
    compiled core, a :meth:`planar_pm.ParallelRobot.state_at` per row.
    """
    Qa, QD, B, d, tol = checked_arguments(robot, Q, qd_a, third, name, tol, data, threads)
    cc = robot._compiled_chain(d)
    if cc is not None:
        out, status = getattr(cc, f"{method}_batch")(
            Qa, QD, B, _tol_or_none(tol), _threads(threads)
        )
        if not status.any():
            return out
        batch_failed(robot, status, Qa, QD, tol, d, lambda st, k: getattr(st, method)(B[k]))
    check_closed(robot, Qa, tol, d)
    out = np.empty((len(Qa), robot.n_active))
    for k in range(len(Qa)):  # the Python path, and the compiled one's errors
        st = robot.state_at(Qa[k], QD[k], data=d, tol=None)
        out[k] = getattr(st, method)(B[k])
    return out


def checked_arguments(
    robot: Any,
    Q: object,
    qd_a: object,
    third: object,
    name: str,
    tol: float | None,
    data: object,
    threads: object,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, RobotData, float | None]:
    """The checked arguments of a batched call (the closure is checked later)."""
    arrays = []
    for nm, value, width in (
        ("Q", Q, robot.nq),
        ("qd_a", qd_a, robot.n_active),
        (name, third, robot.n_active),
    ):
        try:
            a_ = np.array(value, dtype=float, order="C")
        except (TypeError, ValueError):
            raise InvalidInputError(nm, value, "not numeric") from None
        if a_.ndim != 2 or a_.shape[1] != width or not np.isfinite(a_).all():
            raise InvalidInputError(nm, value, f"expected finite (N, {width}), got {a_.shape}")
        arrays.append(a_)
    Qa, A, B = arrays
    if not len(Qa) == len(A) == len(B):
        raise InvalidInputError("qd_a", qd_a, f"Q, qd_a and {name} need as many rows")
    _threads(threads)
    return Qa, A, B, robot._d(data), None if tol is None else positive_number("tol", tol)


def batch_failed(
    robot: Any,
    status: np.ndarray,
    Qa: np.ndarray,
    QD: np.ndarray,
    tol: float | None,
    d: RobotData,
    call: Any,
) -> None:
    """The library's error for the first row the compiled batch refused.

    That row alone through the Python path, which raises; if it does not
    (the compiled core was stricter), the caller runs every row there.
    """
    if (status == compiled.BUSY).any():
        raise compiled.busy(d)
    k = int(np.flatnonzero(status)[0])
    check_closed(robot, Qa[k : k + 1], tol, d, first=k)
    call(robot.state_at(Qa[k], QD[k], data=d, tol=None), k)


def check_closed(
    robot: Any, Qa: np.ndarray, tol: float | None, d: RobotData, first: int = 0
) -> None:
    """:class:`AssemblyError` for the first row of ``Qa`` open by more than ``tol``."""
    if tol is None:
        return
    for k, q in enumerate(Qa):
        res = robot.closure.residual(d.pin, q)
        worst = float(np.abs(res).max()) if res.size else 0.0
        if worst > tol:
            raise AssemblyError(
                q.take(robot.active_index),
                q,
                q,
                worst,
                0,
                f"row {first + k} of Q is not assembled",
            )


def _threads(value: object) -> int:
    """Threads of a compiled batch: ``None`` (one per core this process may use) or an int >= 1."""
    if value is None:
        try:
            return len(os.sched_getaffinity(0))
        except (AttributeError, OSError):  # not on Linux
            return 0  # the compiled core's hardware_concurrency
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInputError("threads", value, "expected None or an integer >= 1")
    return int(value)


def _tol_or_none(tol: float | None) -> float:
    """A batch's closure tolerance for the compiled core (-1: no check)."""
    return -1.0 if tol is None else tol


def run_derivatives_batch(
    robot: Any,
    forward: bool,
    q_a: object,
    qd_a: object,
    third: object,
    guess: object,
    q_guess: object,
    data: RobotData | None,
    threads: int | None,
) -> tuple[np.ndarray, ...]:
    """The derivatives of N states at once (forward or inverse dynamics), stacked.

    Each row assembled from its start (``q_guess``, or the configuration of
    the task pose ``guess``, one for every row or one per row; neither: the
    home configuration), as the single call does. The compiled core's
    ``derivatives_batch`` over every row on ``threads`` threads; a row it
    refuses goes through the single call (which may still succeed on the
    Python path); a row that fails there is NaN with ``ok`` false.

    Args:
        robot: The robot (:class:`planar_pm.ParallelRobot`).
        forward: The forward dynamics' derivatives, else the inverse's.
        q_a: Actuated coordinates (N, n_a) [rad or m].
        qd_a: Actuated rates (N, n_a) [rad/s or m/s].
        third: The efforts ``tau_a`` (forward) or the accelerations
            ``qdd_a`` (inverse), (N, n_a).
        guess: Task poses (task_dim,) or (N, task_dim), or ``None``.
        q_guess: Full configurations (nq,) or (N, nq), or ``None``.
        data: Per-user scratch, or ``None`` (the robot's own).
        threads: Threads of the compiled core, or ``None`` (one per core).

    Returns:
        The fields of the batch record: ``tau_a`` or ``qdd_a`` (N, n_a),
        ``q`` (N, nq), the three Jacobians (N, n_a, n_a) and ``ok`` (N,).
    """
    name = "tau_a" if forward else "qdd_a"
    na, nq = robot.n_active, robot.nq
    QA, QD, B = (
        _rows(nm, value, na) for nm, value in (("q_a", q_a), ("qd_a", qd_a), (name, third))
    )
    n = len(QA)
    if not len(QD) == len(B) == n:
        raise InvalidInputError("qd_a", qd_a, f"q_a, qd_a and {name} need as many rows")
    nt = _threads(threads)
    d = robot._d(data)
    QG = _starts(robot, guess, q_guess, n, d)
    cc = robot._compiled_chain(d)
    size = na + nq + 3 * na * na
    if cc is not None:
        out, status = cc.derivatives_batch(forward, QA, QD, B, QG, FK_TOL, 50, nt)
        if (status == compiled.BUSY).any():
            raise compiled.busy(d)
    else:
        out, status = np.zeros((n, size)), np.full(n, -1)
    ok = np.ones(n, dtype=bool)
    single = robot.forward_dynamics_derivatives if forward else robot.inverse_dynamics_derivatives
    for k in np.flatnonzero(status):  # the single call: the Python path and its errors
        g = QG[0 if len(QG) == 1 else k]
        try:
            rec = single(QA[k], QD[k], B[k], q_guess=g, data=d)
        except PlanarPMError:
            ok[k] = False
            out[k] = np.nan
            continue
        first, q, m1, m2, m3 = (getattr(rec, f) for f in _fields_of(rec))
        out[k] = np.concatenate((first, q, m1.ravel(), m2.ravel(), m3.ravel()))
    m = out[:, na + nq :].reshape(n, 3, na, na)
    return out[:, :na], out[:, na : na + nq], m[:, 0], m[:, 1], m[:, 2], ok


def _fields_of(record: Any) -> list[str]:
    """The field names of a dataclass instance, in order."""
    from dataclasses import fields

    return [f.name for f in fields(record)]


def _rows(name: str, value: object, width: int) -> np.ndarray:
    """``value`` as a finite float array (N, width), or :class:`InvalidInputError`."""
    try:
        a_ = np.array(value, dtype=float, order="C")
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "not numeric") from None
    if a_.ndim != 2 or a_.shape[1] != width:
        raise InvalidInputError(name, value, f"expected (N, {width}), got {a_.shape}")
    if not np.isfinite(a_).all():
        raise NonFiniteInputError(name, a_)
    return a_


def _starts(robot: Any, guess: object, q_guess: object, n: int, d: RobotData) -> np.ndarray:
    """The start configurations (1 or n, nq) of a derivatives batch."""
    if guess is not None and q_guess is not None:
        raise InvalidInputError("guess", guess, "give guess= or q_guess=, not both")
    if q_guess is not None:
        QG = np.array(q_guess, dtype=float, order="C") if _numeric(q_guess) else None
        if QG is None or QG.ndim not in (1, 2) or QG.shape[-1] != robot.nq:
            raise InvalidInputError(
                "q_guess", q_guess, f"expected (nq,) or (N, nq), nq = {robot.nq}"
            )
        QG = QG.reshape(-1, robot.nq)
        if len(QG) not in (1, n) or not np.isfinite(QG).all():
            raise InvalidInputError("q_guess", q_guess, f"expected finite (nq,) or ({n}, nq) rows")
        return QG
    if guess is None:
        return np.array(robot.home_configuration, dtype=float, order="C").reshape(1, -1)
    X = np.array(guess, dtype=float) if _numeric(guess) else None
    if X is None or X.ndim not in (1, 2) or X.shape[-1] != robot.task_dim:
        raise InvalidInputError("guess", guess, "expected (task_dim,) or (N, task_dim) poses")
    X = X.reshape(-1, robot.task_dim)
    if len(X) not in (1, n) or not np.isfinite(X).all():
        raise InvalidInputError(
            "guess", guess, f"expected finite (task_dim,) or ({n}, task_dim) rows"
        )
    return np.array([robot._start(x, None, d) for x in X], dtype=float, order="C")


def _numeric(value: object) -> bool:
    try:
        np.array(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True
