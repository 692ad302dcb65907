"""Closed-form kinematics of the 3-RRR manipulator (paper eqs. 1-7).

Scalar ``math`` for the three legs (numpy's per-call overhead dominates on
3-vectors; these run inside every controller step) and numpy for batches, on
the geometry of :class:`planar_pm.RRR3Params`; the
:class:`planar_pm.RRR3Robot` methods wrap these with input checks and add the
Pinocchio side. Conventions (``shared/design.md``):

* ``q_a``: absolute angles of the first links from the x axis [rad];
* ``q_p``: elbow angles of the second links *relative* to the first [rad];
* ``X = (x_P, y_P, phi)``: platform pose [m, m, rad];
* ``C_i = P + l3_i e(phi + psi_i)``, ``e(a) = (cos a, sin a)``.

Departures from the print (see ``docs/errata.md``):

* eqs. 3-4: ``y_Ci`` is built from ``y_P``, not ``x_P`` (eq. 4 typo);
* eq. 5: ``tan^-1(y/x)`` is ``atan2(y, x)``: leg 2 works in the second
  quadrant, where ``tan^-1`` returns the wrong angle;
* eq. 2: with the working mode of eq. 5 the loop closes for
  ``q_p = acos((l1^2 + l2^2 - r^2) / (2 l1 l2)) - pi``; the printed
  ``pi - acos(...)`` is the elbow of the *other* branch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planar_pm.robots.rrr3.params import RRR3Params

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class Geometry:
    """The kinematic parameters of :class:`planar_pm.RRR3Params` as numpy arrays.

    Attributes:
        A: Base points, (3, 2) [m].
        l1: Link 1 lengths, (3,) [m].
        l2: Link 2 lengths, (3,) [m].
        l3: Platform radii, (3,) [m].
        psi: Attachment angles, (3,) [rad].
        lc1: Centre-of-mass distances of link 1, (3,) [m] (only the printed
            formulas of eq. 23 use them in kinematics).
        lc2: Same for link 2, (3,) [m].
    """

    A: np.ndarray
    l1: np.ndarray
    l2: np.ndarray
    l3: np.ndarray
    psi: np.ndarray
    lc1: np.ndarray
    lc2: np.ndarray
    #: Per leg ``(x_A, y_A, l1, l2, l3, psi)`` as Python floats, for the
    #: scalar loops below (numpy's per-call overhead dominates on 3-vectors).
    legs: tuple[tuple[float, float, float, float, float, float], ...] = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        """Cache the per-leg scalars."""
        legs = tuple(
            (
                float(self.A[i, 0]),
                float(self.A[i, 1]),
                float(self.l1[i]),
                float(self.l2[i]),
                float(self.l3[i]),
                float(self.psi[i]),
            )
            for i in range(3)
        )
        object.__setattr__(self, "legs", legs)

    @classmethod
    def of(cls, params: RRR3Params) -> Geometry:
        """The geometry of ``params``.

        Args:
            params: The robot.
        """
        return cls(
            A=params.base_array.copy(),
            l1=params.array("l1"),
            l2=params.array("l2"),
            l3=params.array("l3"),
            psi=params.array("psi"),
            lc1=params.array("lc1"),
            lc2=params.array("lc2"),
        )

    @property
    def reach(self) -> tuple[np.ndarray, np.ndarray]:
        """Inner and outer radius of each leg's annulus ``|l1 - l2|, l1 + l2`` [m]."""
        return np.abs(self.l1 - self.l2), self.l1 + self.l2


def attachment_points(geom: Geometry, X: np.ndarray) -> np.ndarray:
    """Platform attachment points ``C_i = P + l3 e(phi + psi_i)``, (3, 2) [m].

    Args:
        geom: RRR3Robot geometry.
        X: Platform pose (3,) [m, m, rad].
    """
    a = X[2] + geom.psi
    return np.column_stack((X[0] + geom.l3 * np.cos(a), X[1] + geom.l3 * np.sin(a)))


def elbow_points(geom: Geometry, q_a: np.ndarray) -> np.ndarray:
    """Elbows ``B_i = A_i + l1 e(q_ai)``, (3, 2) [m].

    Args:
        geom: RRR3Robot geometry.
        q_a: Active joint angles (3,) [rad].
    """
    return geom.A + geom.l1[:, None] * np.column_stack((np.cos(q_a), np.sin(q_a)))


def leg_distances(geom: Geometry, X: np.ndarray) -> np.ndarray:
    """Distances ``r_i = |C_i - A_i|`` (eqs. 3-4, with eq. 4 corrected), (3,) [m].

    Args:
        geom: RRR3Robot geometry.
        X: Platform pose (3,) [m, m, rad].
    """
    d = attachment_points(geom, X) - geom.A
    return np.hypot(d[:, 0], d[:, 1])


def reach_margin(geom: Geometry, X: np.ndarray) -> np.ndarray:
    """Signed distance of each ``r_i`` inside its annulus, (3,) [m]; < 0 unreachable.

    ``min(r_i - |l1 - l2|, l1 + l2 - r_i)`` with ``r_i`` of :func:`leg_distances`.

    Args:
        geom: RRR3Robot geometry.
        X: Platform pose (3,) [m, m, rad].
    """
    r = leg_distances(geom, X)
    inner, outer = geom.reach
    return np.minimum(r - inner, outer - r)


def inverse_kinematics(
    geom: Geometry, X: np.ndarray, modes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    r"""Active and passive angles for a platform pose (eqs. 2-5, corrected).

    .. math::

        q_{ai} = \operatorname{atan2}(y_{Ci}, x_{Ci})
                 + s_i \arccos\frac{l_1^2 - l_2^2 + r_i^2}{2 l_1 r_i},
        \qquad
        q_{pi} = -s_i \left(\pi - \arccos\frac{l_1^2 + l_2^2 - r_i^2}{2 l_1 l_2}\right)

    with ``(x_Ci, y_Ci) = C_i - A_i`` and ``s_i = +1`` the paper's working
    mode (eq. 5), ``-1`` the other elbow branch.

    Args:
        geom: RRR3Robot geometry.
        X: Platform pose (3,) [m, m, rad].
        modes: (3,) of +1 / -1.

    Returns:
        ``(q_a, q_p)``, each (3,) [rad]; ``q_a`` in ``(-pi, 2 pi]`` for
        ``s_i = +1``, in ``(-2 pi, pi]`` for ``s_i = -1``; ``q_p`` in ``[-pi, 0]``
        for ``s_i = +1``, in ``[0, pi]`` for ``s_i = -1``. NaN for a leg that
        cannot reach (the caller checks).
    """
    x, y, phi = float(X[0]), float(X[1]), float(X[2])
    q_a = [math.nan] * 3
    q_p = [math.nan] * 3
    for i, (ax, ay, l1, l2, l3, psi) in enumerate(geom.legs):
        a = phi + psi
        dx = x + l3 * math.cos(a) - ax
        dy = y + l3 * math.sin(a) - ay
        r2 = dx * dx + dy * dy
        if r2 == 0.0:
            continue
        r = math.sqrt(r2)
        cos_a = (l1 * l1 - l2 * l2 + r2) / (2.0 * l1 * r)
        cos_b = (l1 * l1 + l2 * l2 - r2) / (2.0 * l1 * l2)
        if abs(cos_a) > 1.0 + 1e-12 or abs(cos_b) > 1.0 + 1e-12:
            continue
        s = float(modes[i])
        q_a[i] = math.atan2(dy, dx) + s * math.acos(max(-1.0, min(1.0, cos_a)))
        q_p[i] = -s * (math.pi - math.acos(max(-1.0, min(1.0, cos_b))))
    return np.array(q_a), np.array(q_p)


def passive_angles(geom: Geometry, q_a: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Elbow angles of an assembled pose, (3,) [rad] in ``[-pi, pi)``.

    ``q_pi = atan2(C_i - B_i) - q_ai`` (the general form of eq. 2; it holds for
    either branch and needs no ``acos``).

    Args:
        geom: RRR3Robot geometry.
        q_a: Active joint angles (3,) [rad].
        X: Platform pose (3,) [m, m, rad], assembled with ``q_a``.
    """
    x, y, phi = float(X[0]), float(X[1]), float(X[2])
    out = [0.0] * 3
    for i, (ax, ay, l1, _, l3, psi) in enumerate(geom.legs):
        qa = float(q_a[i])
        vx = x + l3 * math.cos(phi + psi) - ax - l1 * math.cos(qa)
        vy = y + l3 * math.sin(phi + psi) - ay - l1 * math.sin(qa)
        out[i] = (math.atan2(vy, vx) - qa + math.pi) % TWO_PI - math.pi
    return np.array(out)


def closure_residual(geom: Geometry, q_a: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Loop-closure residual of eq. 1 as distances: ``|C_i - B_i| - l2_i``, (3,) [m].

    Args:
        geom: RRR3Robot geometry.
        q_a: Active joint angles (3,) [rad].
        X: Platform pose (3,) [m, m, rad].
    """
    v = attachment_points(geom, X) - elbow_points(geom, q_a)
    return np.hypot(v[:, 0], v[:, 1]) - geom.l2


@dataclass(frozen=True)
class NewtonResult:
    """Outcome of :func:`solve_forward_kinematics`.

    Attributes:
        X: Last iterate of the platform pose (3,).
        q_p: Elbow angles at ``X``, ``atan2(C_i - B_i) - q_ai`` in ``[-pi, pi)``.
        residual: Max-norm of :func:`closure_residual` at ``X`` [m].
        iterations: Newton steps taken.
        converged: Whether ``residual <= tol``.
        reason: Why it stopped, in words.
    """

    X: np.ndarray
    q_p: np.ndarray
    residual: float
    iterations: int
    converged: bool
    reason: str


#: Reciprocal condition estimate of the Newton matrix below which FK gives up.
_SINGULAR_NEWTON = 1e-12
#: Default loop-closure tolerance of forward kinematics [m]. Rounding puts the
#: residual's floor near 2e-16 m; with Newton's quadratic convergence 1e-14
#: costs at most one step more than 1e-12 and keeps the pose accurate to
#: ~1e-13 even next to a parallel singularity (1e-12 there left pose errors of
#: 3e-11 and relative errors of 1e-9 in qdd_a; benchmarks/bench_dynamics.py).
FK_TOL = 1e-14


def newton_fk(
    legs: tuple[tuple[float, float, float, float, float, float], ...],
    q_a: list[float],
    x: float,
    y: float,
    phi: float,
    tol: float,
    max_iter: int,
) -> tuple[float, float, float, list[float], float, int, str]:
    """Scalar core of :func:`solve_forward_kinematics`.

    Args:
        legs: Per leg ``(x_A, y_A, l1, l2, l3, psi)`` [m, m, m, m, m, rad],
            as :attr:`Geometry.legs`.
        q_a: Active joint angles, three floats [rad].
        x: Start of the platform's ``x_P`` [m].
        y: Start of the platform's ``y_P`` [m].
        phi: Start of the platform's ``phi`` [rad].
        tol: Loop-closure tolerance on ``max_i | |C_i - B_i| - l2_i |`` [m].
        max_iter: Newton iteration limit.

    Returns:
        ``(x, y, phi, q_p, residual, iterations, reason)``; ``reason`` is
        ``"converged"`` on success.
    """
    B = [
        (ax + l1 * math.cos(qa), ay + l1 * math.sin(qa))
        for (ax, ay, l1, *_rest), qa in zip(legs, q_a)
    ]
    geo = [(bx, by, leg[3], leg[4], leg[5]) for (bx, by), leg in zip(B, legs)]

    def evaluate(x: float, y: float, phi: float) -> tuple[float, list[float], list[float]]:
        # residual g_i and rows (u_x, u_y, l3 (u_y cos a - u_x sin a)) of J_z1
        g: list[float] = []
        J: list[float] = []
        V: list[float] = []
        for bx, by, l2, l3, psi in geo:
            a = phi + psi
            ca, sa = math.cos(a), math.sin(a)
            vx = x + l3 * ca - bx
            vy = y + l3 * sa - by
            n = math.hypot(vx, vy)
            g.append(n - l2)
            if n > 0.0:
                ux, uy = vx / n, vy / n
            else:
                ux, uy = 1.0, 0.0
            J += (ux, uy, l3 * (uy * ca - ux * sa))
            V += (vx, vy)
        return max(abs(g[0]), abs(g[1]), abs(g[2])), J + g, V

    res, Jg, V = evaluate(x, y, phi)
    reason = "iteration limit reached"
    it = 0
    while True:
        if res <= tol:
            reason = "converged"
            break
        if it == max_iter:
            break
        a, b, c, d, e, f, h, k, m, g0, g1, g2 = Jg
        c0, c1, c2 = e * m - f * k, f * h - d * m, d * k - e * h
        det = a * c0 + b * c1 + c * c2
        scale = max(abs(a), abs(b), abs(c), abs(d), abs(e), abs(f), abs(h), abs(k), abs(m))
        if not math.isfinite(det) or abs(det) <= _SINGULAR_NEWTON * scale**3:
            reason = "singular Newton matrix J_z1"
            break
        # step = J^-1 g by the adjugate (Cramer's rule)
        sx = (c0 * g0 + (c * k - b * m) * g1 + (b * f - c * e) * g2) / det
        sy = (c1 * g0 + (a * m - c * h) * g1 + (c * d - a * f) * g2) / det
        sp = (c2 * g0 + (b * h - a * k) * g1 + (a * e - b * d) * g2) / det
        t = 1.0
        for _ in range(30):
            xn, yn, pn = x - t * sx, y - t * sy, phi - t * sp
            res_n, Jg_n, V_n = evaluate(xn, yn, pn)
            if res_n < res or res_n <= tol:
                break
            t *= 0.5
        else:
            reason = "no descent along the Newton step"
            break
        x, y, phi, res, Jg, V = xn, yn, pn, res_n, Jg_n, V_n
        it += 1
    q_p = [
        (math.atan2(V[2 * i + 1], V[2 * i]) - q_a[i] + math.pi) % TWO_PI - math.pi for i in range(3)
    ]
    return x, y, phi, q_p, res, it, reason


def solve_forward_kinematics(
    geom: Geometry,
    q_a: np.ndarray,
    guess: np.ndarray,
    tol: float = FK_TOL,
    max_iter: int = 50,
) -> NewtonResult:
    """Newton's method on eq. 1 with ``q_a`` fixed, from ``guess``.

    Unknown ``X``; equations ``g_i(X) = |C_i(X) - B_i| - l2_i = 0``. The
    Jacobian ``dg_i/dX = u_i^T dC_i/dX``, ``u_i`` the unit vector along link
    2, is exactly the paper's ``J_z1`` (eq. 11, corrected), so Newton fails
    where the manipulator is parallel-singular. Each step is halved until the
    residual decreases (at most 30 times), which keeps Newton on the assembly
    branch of ``guess`` and makes it globally safer. The 3x3 solve is written
    out (Cramer's rule) in scalars: on 3-vectors that is several times faster
    than numpy. The elbow angles come with the solution, from its last
    evaluation.

    Args:
        geom: RRR3Robot geometry.
        q_a: Active joint angles (3,) [rad].
        guess: Platform pose to start from (3,) [m, m, rad].
        tol: Loop-closure tolerance on ``max_i | |C_i - B_i| - l2_i |`` [m].
        max_iter: Newton iteration limit.

    Returns:
        The last iterate and why the iteration stopped; it does not raise
        when Newton fails (``converged`` is then ``False``).
    """
    x, y, phi, q_p, res, it, reason = newton_fk(
        geom.legs, q_a.tolist(), float(guess[0]), float(guess[1]), float(guess[2]), tol, max_iter
    )
    return NewtonResult(
        np.array([x, y, phi]), np.array(q_p), res, it, reason == "converged", reason
    )


def inverse_kinematics_batch(
    geom: Geometry, X: np.ndarray, modes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`inverse_kinematics` vectorised over poses ``X`` (N, 3).

    Args:
        geom: RRR3Robot geometry.
        X: Platform poses (N, 3) [m, m, rad].
        modes: Elbow branch per leg, (3,) of +1 / -1 (as
            :func:`inverse_kinematics`).

    Returns:
        ``(q_a, q_p)``, each (N, 3) [rad]; NaN where a leg cannot reach.
    """
    phi = X[:, 2:3] + geom.psi
    dx = X[:, 0:1] + geom.l3 * np.cos(phi) - geom.A[:, 0]
    dy = X[:, 1:2] + geom.l3 * np.sin(phi) - geom.A[:, 1]
    r2 = dx * dx + dy * dy
    l1, l2 = geom.l1, geom.l2
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_a = (l1 * l1 - l2 * l2 + r2) / (2.0 * l1 * np.sqrt(r2))
        cos_b = (l1 * l1 + l2 * l2 - r2) / (2.0 * l1 * l2)
    bad = (np.abs(cos_a) > 1.0 + 1e-12) | (np.abs(cos_b) > 1.0 + 1e-12) | (r2 == 0.0)
    q_a = np.arctan2(dy, dx) + modes * np.arccos(np.clip(cos_a, -1.0, 1.0))
    q_p = -modes * (np.pi - np.arccos(np.clip(cos_b, -1.0, 1.0)))
    q_a[bad] = np.nan
    q_p[bad] = np.nan
    return q_a, q_p


def loop_residual(geom: Geometry, q: np.ndarray) -> float:
    """Max-norm of ``tip_i - C_i`` (6 closure equations) at ``q`` (9,), paper order [m].

    Closed form, scalar: ``tip_i = A_i + l1 e(q_ai) + l2 e(q_ai + q_pi)``,
    ``C_i = P + l3 e(phi + psi_i)``. The same quantity as
    :meth:`planar_pm.RRR3Robot.loop_closure_residual` computes from Pinocchio frames.

    Args:
        geom: RRR3Robot geometry.
        q: Configuration ``[q_a, q_p, X]`` (9,), paper order
            [rad x 6, m, m, rad].
    """
    v = q.tolist()
    x, y, phi = v[6], v[7], v[8]
    worst = 0.0
    for i, (ax, ay, l1, l2, l3, psi) in enumerate(geom.legs):
        qa, th = v[i], v[i] + v[3 + i]
        ex = ax + l1 * math.cos(qa) + l2 * math.cos(th) - x - l3 * math.cos(phi + psi)
        ey = ay + l1 * math.sin(qa) + l2 * math.sin(th) - y - l3 * math.sin(phi + psi)
        worst = max(worst, abs(ex), abs(ey))
    return worst
