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
    rev = set(revolute)
    with np.errstate(invalid="ignore"):
        for i in range(len(lo)):
            if not (np.isfinite(lo[i]) and np.isfinite(hi[i])) or hi[i] <= lo[i]:
                continue
            if i in rev and hi[i] - lo[i] >= TWO_PI:
                continue
            ok &= (Q[:, i] >= lo[i] - LIMIT_TOL) & (Q[:, i] <= hi[i] + LIMIT_TOL)
    return ok
