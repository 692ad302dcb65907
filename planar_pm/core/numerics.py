"""Leaf numerics of the core: tolerances, angle wrapping, conditioning, joint limits.

The bottom of the core's import graph (``make lint`` checks the layers): it
imports numpy only, so that kinematics, analysis, maps, the compiled back
end and the robot facade can all share these without importing each other.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

#: One turn [rad].
TWO_PI = 2.0 * math.pi
#: Default closure tolerance of the Newton solves [m, rad], on the max-norm of
#: the kept closure rows (every row is checked to ``max(FLOOR_TOL, tol)`` at the end).
FK_TOL = 1e-14
#: Residual accepted when Newton stalls at the rounding floor [m, rad].
FLOOR_TOL = 1e-11
#: Largest closure tolerance a solve accepts [m, rad]; a looser one assembles nothing.
MAX_TOL = 1e-6
#: Default thresholds of :meth:`planar_pm.ParallelRobot.check_singularity_margins`, for
#: both margins. On the 3-RRR (2000 random poses) the parallel margin is about
#: 0.48 times the 3-RRR's own measure (5-95 %: 0.41-0.54), so 0.02 sits where
#: its 0.05 does; the serial margin is about 0.20 times ``min |sin q_p|``
#: (0.13-0.52), so on the serial side 0.02 is stricter than the 3-RRR's 0.05.
SINGULAR_THRESHOLD = 0.02
#: Joint limits are met to this [rad or m] (:func:`within_limits`).
LIMIT_TOL = 1e-12


def wrap_angle(x: Any) -> Any:
    """``x`` wrapped into ``[-pi, pi)`` [rad] (a float or an array).

    Args:
        x: Angles [rad].
    """
    return (x + math.pi) % TWO_PI - math.pi


def inverse_condition(A: np.ndarray) -> float:
    """Inverse condition number of ``A`` with its columns scaled to unit norm, in [0, 1].

    1 for an empty matrix; 0 when a column is zero.

    Args:
        A: A matrix (m, n).
    """
    if A.size == 0:
        return 1.0
    n = np.linalg.norm(A, axis=0)
    if not np.all(n > 0):
        return 0.0
    s = np.linalg.svd(A / n, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def inverse_condition_batch(A: np.ndarray) -> np.ndarray:
    """:func:`inverse_condition` of a stack of matrices (N, m, n), one SVD call.

    Args:
        A: Matrices (N, m, n).

    Returns:
        The inverse condition numbers (N,).
    """
    if A.shape[-1] == 0:
        return np.ones(A.shape[0])
    n = np.linalg.norm(A, axis=-2)
    ok = (n > 0).all(axis=-1)
    scaled = A / np.where(n > 0, n, 1.0)[:, None, :]
    s = np.linalg.svd(scaled, compute_uv=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(s[:, 0] > 0, s[:, -1] / s[:, 0], 0.0)
    return np.where(ok, out, 0.0)


#: The relative margin above its threshold that :func:`clears_inverse_condition`
#: proves (the compiled core's ``motion_batch`` screens with the same).
SCREEN_MARGIN = 1e-6


def clears_inverse_condition(A: np.ndarray, threshold: float) -> np.ndarray:
    r"""Where a certificate proves ``s_min(A) / s_max(A) > threshold (1 + SCREEN_MARGIN)``.

    For square matrices (N, n, n), without a singular value decomposition:
    with :math:`B = A^T A` and Gershgorin's bound :math:`U \ge
    \lambda_{max}(B) = s_{max}^2` (the largest absolute row sum of ``B``),
    :math:`B - r^2 U I` positive definite proves :math:`s_{min}^2 >
    r^2 s_{max}^2`, ``r = threshold (1 + SCREEN_MARGIN)``. Definiteness by
    :math:`L D L^T` without pivoting (every pivot positive), which is
    backward stable for it: success proves it for a matrix within about
    :math:`n^2 \epsilon |B|` of ``B``, far inside the margin. False where it
    proves nothing (the caller computes the measure there, e.g. by
    :func:`inverse_condition_batch`); never True where the measure is below
    the threshold. Not finite rows: False.

    Args:
        A: Square matrices (N, n, n).
        threshold: The measure's threshold, > 0.

    Returns:
        The rows proved above ``threshold (1 + SCREEN_MARGIN)``, (N,) bool.
    """
    A = np.asarray(A, dtype=float)
    return clears_inverse_condition_stacked(np.ascontiguousarray(np.moveaxis(A, 0, -1)), threshold)


def clears_inverse_condition_stacked(At: np.ndarray, threshold: float) -> np.ndarray:
    """:func:`clears_inverse_condition` of matrices stacked samples last: ``At[i, j] = A[:, i, j]``.

    The same certificate on the same numbers, for a caller that builds its
    matrices entry by entry as contiguous rows (no transposition).

    Args:
        At: Square matrices (n, n, N), each entry's samples contiguous.
        threshold: The measure's threshold, > 0.

    Returns:
        The samples proved above ``threshold (1 + SCREEN_MARGIN)``, (N,) bool.
    """
    n = At.shape[0]
    r = threshold * (1.0 + SCREEN_MARGIN)
    with np.errstate(all="ignore"):
        B = [[np.zeros(0)] * n for _ in range(n)]
        for i in range(n):
            for j in range(i, n):
                b = At[0, i] * At[0, j]
                for k in range(1, n):
                    b += At[k, i] * At[k, j]
                B[i][j] = B[j][i] = b
        bound = np.zeros(At.shape[-1])  # Gershgorin's: the largest absolute row sum
        for row in B:
            np.maximum(bound, sum(np.abs(b) for b in row), out=bound)
        shift = r * r * bound
        ok = np.isfinite(shift)
        L = [[np.zeros(0)] * n for _ in range(n)]
        D: list[np.ndarray] = []
        for j in range(n):
            dj = B[j][j] - shift
            for k in range(j):
                dj = dj - L[j][k] * L[j][k] * D[k]
            ok &= dj > 0.0
            D.append(dj)
            for i in range(j + 1, n):
                x = B[i][j]
                for k in range(j):
                    x = x - L[i][k] * L[j][k] * D[k]
                L[i][j] = x / dj
    return ok


def within_limits(
    lower: np.ndarray, upper: np.ndarray, revolute: Iterable[int], Q: np.ndarray
) -> np.ndarray:
    """Rows (N,) of ``Q`` inside the position limits ``lower``, ``upper``.

    Prismatic joints always (the 3-RPR's strokes); revolute ones only where
    the limits span less than a turn (wider ones are no limit once angles
    are wrapped). Limits are met to :data:`LIMIT_TOL`; infinite or empty
    ranges are no limit.

    Args:
        lower: Lower position limits (nq,) [rad or m] (a ``pin.Model``'s).
        upper: Upper position limits (nq,) [rad or m].
        revolute: Indices of the revolute coordinates in the configuration.
        Q: Configurations (N, nq) [rad or m].
    """
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    ok = np.ones(Q.shape[0], dtype=bool)
    with np.errstate(invalid="ignore"):
        for i in limited_coordinates(lo, hi, revolute):
            ok &= (Q[:, i] >= lo[i] - LIMIT_TOL) & (Q[:, i] <= hi[i] + LIMIT_TOL)
    return ok


def limited_coordinates(lower: np.ndarray, upper: np.ndarray, revolute: Iterable[int]) -> list[int]:
    """The coordinates that :func:`within_limits` holds to their ranges.

    Args:
        lower: Lower position limits (nq,) [rad or m].
        upper: Upper position limits (nq,) [rad or m].
        revolute: Indices of the revolute coordinates.
    """
    lo = [float(x) for x in np.asarray(lower, dtype=float)]  # Python floats: a span of
    hi = [float(x) for x in np.asarray(upper, dtype=float)]  # +-1.8e308 is inf, silently
    rev = set(revolute)
    return [
        i
        for i in range(len(lo))
        if math.isfinite(lo[i])
        and math.isfinite(hi[i])
        and hi[i] > lo[i]
        and not (i in rev and hi[i] - lo[i] >= TWO_PI)
    ]
