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
from planar_pm.core.state import RobotData
from planar_pm.errors import AssemblyError, InvalidInputError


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
