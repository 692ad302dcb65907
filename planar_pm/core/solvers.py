"""The core's Newton methods: one Newton with step halving, one Levenberg-Marquardt.

Both solve ``r(x) = 0`` over some coordinates ``x[cols]`` of a start ``x``
and return a small record (:class:`Solution`); the caller supplies the
residual and its Jacobian as functions (closures over a Pinocchio ``Data``):
``evaluate(x)`` gives the merit (a max-norm, possibly over more rows than
are solved) and the rows solved, and ``jacobian(x)`` their Jacobian, called
right after ``evaluate(x)`` so that it may read what that evaluation left
in the ``Data``. Assembly (forward kinematics over the dependent
coordinates), inverse kinematics and the modes' polishing all run on these
two; the compiled core (``csrc/closed_chain.cpp``) repeats them step for
step. The batched Newton of many configurations at once is
:func:`planar_pm.core.analysis.batched_newton`; the paper's scalar Newton on
the 3-RRR's platform pose is the kind's own
(:func:`planar_pm.robots.rrr3.kinematics.newton_fk`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack

_gesv = lapack.get_lapack_funcs("gesv", dtype=np.float64)

#: ``evaluate(x) -> (merit, rows)``.
Evaluate = Callable[[np.ndarray], tuple[float, np.ndarray]]
#: ``jacobian(x) -> d rows / dx`` (rows, len(x)), right after ``evaluate(x)``.
Jacobian = Callable[[np.ndarray], np.ndarray]

#: Why a solve stopped when it did not converge.
SINGULAR = "singular Jacobian"
NO_DESCENT = "no descent along the Newton step"
NO_DAMPED_DESCENT = "no descent (a singularity, or no solution near the guess)"
LIMIT = "iteration limit reached"


@dataclass(frozen=True)
class Solution:
    """The outcome of a solve.

    Attributes:
        x: The last iterate (a new array).
        residual: The merit (max-norm) at ``x``.
        iterations: Steps taken.
        reason: ``"converged"``, or why it stopped.
    """

    x: np.ndarray
    residual: float
    iterations: int
    reason: str

    @property
    def converged(self) -> bool:
        """Whether the merit reached the tolerance."""
        return self.reason == "converged"


def newton(
    evaluate: Evaluate,
    jacobian: Jacobian,
    x: np.ndarray,
    cols: np.ndarray,
    tol: float,
    max_iter: int,
    floor: float,
    halvings: int = 30,
) -> Solution:
    """Newton's method on square rows over ``x[cols]``, each step halved until the merit falls.

    The step solves ``J[:, cols] dx = r`` (LU with partial pivoting); it is
    halved up to ``halvings`` times until the merit falls or reaches
    ``tol``. A stop short of ``tol`` (no descent, the iteration limit) with
    the merit at most ``floor`` (the rounding floor) counts as converged; a
    singular ``J`` never does.

    Args:
        evaluate: ``x -> (merit, rows)``.
        jacobian: ``x -> J`` (rows, len(x)), after ``evaluate(x)``.
        x: The start (not modified).
        cols: The coordinates solved for (as many as rows).
        tol: Tolerance on the merit.
        max_iter: Iteration limit.
        floor: The merit below which any stop but a singular one converged.
        halvings: The most halvings of one step.
    """
    q = x.copy()
    res, r = evaluate(q)
    it, reason = 0, LIMIT
    while True:
        if res <= tol:
            reason = "converged"
            break
        if it == max_iter:
            break
        J = jacobian(q)
        _, _, step, info = _gesv(J[:, cols], r)
        if info != 0:
            reason = SINGULAR
            break
        t = 1.0
        for _ in range(halvings):
            qn = q.copy()
            qn[cols] -= t * step
            res_n, r_n = evaluate(qn)
            if res_n < res or res_n <= tol:
                break
            t *= 0.5
        else:
            reason = NO_DESCENT
            break
        q, res, r = qn, res_n, r_n
        it += 1
    if reason not in ("converged", SINGULAR) and res <= floor:
        reason = "converged"
    return Solution(q, res, it, reason)


def levenberg_marquardt(
    evaluate: Evaluate,
    jacobian: Jacobian,
    x: np.ndarray,
    cols: np.ndarray,
    tol: float,
    max_iter: int,
    trials: int = 40,
    accept_at_tol: bool = True,
) -> Solution:
    """Damped Newton on ``r(x) = 0`` over ``x[cols]``: ``(J^T J + mu s I) dx = J^T r``.

    ``s`` is the largest diagonal entry of ``J^T J``; ``mu`` starts
    negligible (1e-12: Newton's step, quadratic convergence at a simple
    root), grows tenfold when a step does not lower ``|r|^2`` and falls
    tenfold (to 1e-15 at least) when one does, so that from a poor start or
    at a double root (two modes merging, ``J`` singular) it still descends.
    It stops at ``tol``, at ``max_iter`` steps, or after ``trials`` damped
    tries without descent; a merit that is not finite stops it at once.

    Args:
        evaluate: ``x -> (merit, rows)``.
        jacobian: ``x -> J`` (rows, len(x)), after ``evaluate(x)``.
        x: The start (not modified).
        cols: The coordinates solved for.
        tol: Tolerance on the merit.
        max_iter: Iteration limit.
        trials: Damped tries per step.
        accept_at_tol: Also accept a step whose merit reaches ``tol``
            though ``|r|^2`` does not fall (a merit over more rows than the
            solved ones).
    """
    q = x.copy()
    res, r = evaluate(q)
    it, reason, mu = 0, LIMIT, 1e-12
    eye = np.eye(len(cols))
    while res > tol and it < max_iter and math.isfinite(res):
        A = jacobian(q)[:, cols]
        H, g = A.T @ A, A.T @ r
        scale = max(float(np.max(np.diag(H))), 1e-300) if H.size else 1.0
        norm = float(r @ r)
        for _ in range(trials):
            try:
                step = np.linalg.solve(H + (mu * scale) * eye, g)
            except np.linalg.LinAlgError:
                mu *= 10.0
                continue
            qn = q.copy()
            qn[cols] -= step
            res_n, r_n = evaluate(qn)
            if float(r_n @ r_n) < norm or (accept_at_tol and res_n <= tol):
                mu = max(mu / 10.0, 1e-15)
                break
            mu *= 10.0
        else:
            reason = NO_DAMPED_DESCENT
            break
        q, res, r = qn, res_n, r_n
        it += 1
    if res <= tol:
        reason = "converged"
    return Solution(q, res, it, reason)
