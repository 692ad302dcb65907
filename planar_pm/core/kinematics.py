"""The core's two kinematic solves on a robot: assembly and inverse kinematics by Newton.

:meth:`planar_pm.ParallelRobot.full_configuration` (where a kind has no
closed form) runs :func:`newton_fk`, and
:meth:`~planar_pm.ParallelRobot.pose_configuration` :func:`newton_ik`;
both on :mod:`planar_pm.core.solvers`, with the robot's closure and task
frame as the residual. The compiled core (``csrc/closed_chain.cpp``)
repeats them step for step.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm.core import solvers
from planar_pm.core.numerics import FLOOR_TOL, wrap_angle
from planar_pm.core.state import RobotData
from planar_pm.errors import AssemblyError, UnreachablePoseError


def newton_fk(
    robot: Any, qa: np.ndarray, q: np.ndarray, tol: float, max_iter: int, data: RobotData
) -> np.ndarray:
    """Newton on the independent closure rows over the dependent coordinates.

    The merit is the max-norm of those rows; every row (the removed ones
    too) is checked once at the end, so a row selection that stopped
    holding would be an error, not a wrong answer.
    """
    model, d, closure = robot.model, data.pin, robot.closure
    fk = pin.framesForwardKinematics
    start = q

    def evaluate(x: np.ndarray) -> tuple[float, np.ndarray]:
        fk(model, d, x)
        r = closure.selected_residual(d)
        return (float(np.abs(r).max()) if r.size else 0.0), r

    sol = solvers.newton(
        evaluate,
        lambda x: closure.jacobian(d, x),
        q,
        robot.dependent_index,
        tol,
        max_iter,
        FLOOR_TOL,
    )
    q, res, it = sol.x, sol.residual, sol.iterations
    reason = "singular closure Jacobian G_u" if sol.reason == solvers.SINGULAR else sol.reason
    if reason == "converged":
        fk(model, d, q)
        full = closure.residual_from_data(d)
        worst = float(np.abs(full).max()) if full.size else 0.0
        if worst > max(FLOOR_TOL, tol):
            reason = f"a removed closure row is not closed (residual {worst:.3g})"
            res = worst
    if reason != "converged":
        fk(model, d, q)
        X = robot._task_from_data(d) if robot.has_task else q
        raise AssemblyError(qa, start, X, res, it, reason)
    return q


def newton_ik(
    robot: Any, X: np.ndarray, q: np.ndarray, tol: float, max_iter: int, data: RobotData
) -> np.ndarray:
    """Newton on ``[closure rows; task(q) - X] = 0`` over all coordinates.

    Each step solves ``(J^T J + lambda I) dq = J^T r`` with ``lambda``
    (Levenberg-Marquardt) starting negligible, so that near a solution it
    is Newton's step and converges quadratically, and growing tenfold
    whenever a step does not reduce ``|r|``: from a poor start (a
    singular configuration such as all joints at zero) it still descends.
    """
    model, d, closure = robot.model, data.pin, robot.closure
    phi = [k for k, c in enumerate(robot.task_coordinates) if c == "phi"]

    def evaluate(qq: np.ndarray) -> tuple[float, np.ndarray]:
        pin.framesForwardKinematics(model, d, qq)
        full = closure.residual_from_data(d)
        e = robot._task_from_data(d) - X
        for k in phi:
            e[k] = wrap_angle(e[k])
        both = np.concatenate((full, e))
        return float(np.abs(both).max()), np.concatenate((closure.selected_residual(d), e))

    def jacobian(qq: np.ndarray) -> np.ndarray:
        G = closure.jacobian(d, qq)
        return np.vstack((G, robot._task_jacobian_from_data(d)))

    sol = solvers.levenberg_marquardt(
        evaluate, jacobian, q, np.arange(robot.nv), tol, max_iter, trials=40
    )
    q, res, it, reason = sol.x, sol.residual, sol.iterations, sol.reason
    if res > max(tol, FLOOR_TOL):
        raise UnreachablePoseError(
            X,
            None,
            reason=f"inverse kinematics (Newton) failed: {reason} after {it} iterations, "
            f"residual {res:.3g}",
        )
    return q
