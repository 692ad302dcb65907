r"""Every solution of the direct and inverse kinematic problems (assembly and working modes).

:meth:`planar_pm.ParallelRobot.assembly_modes` lists every real
configuration of the closed chain at given actuated joints,
:meth:`planar_pm.ParallelRobot.working_modes` every configuration at a given
task pose. Both go through the same steps:

1. *candidates*: the kind's exact method when it has one (a polynomial for
   the 3-RRR and 3-RPR, circle intersections for the five-bar, every branch
   of the closed-form inverse kinematics), else a dense multi-start Newton
   method, batched over the starts (:func:`multistart_assembly`);
2. *polish*: each candidate is refined by Newton's method on Pinocchio's
   closure rows (least-squares steps, so that a double root at a singularity
   still converges), and kept only if every closure row (and the task, for
   working modes) is met to :data:`SOLUTION_TOL`;
3. *merge*: candidates that land on the same configuration (revolute
   coordinates modulo ``2 pi``) are one solution; with an exact method its
   ``multiplicity`` is the number of candidates merged (two modes meeting at
   a singularity give one solution of multiplicity 2, never two copies),
   with the multi-start method it is 2 where the singularity margin is below
   :data:`MERGE_MARGIN`;
4. *label and sort*: working and assembly labels, singularity margins; the
   solutions are sorted by their task pose, coordinate by coordinate with
   the orientation first (``phi`` in ``(-pi, pi]``, then ``x``, then ``y``).

The direct problem of a 3-RPR-like platform (:func:`planar_platform_direct`):
with ``phi`` fixed, the differences of the three circle equations are linear
in ``P``; Cramer's rule gives ``P = N(phi) / D(phi)`` and the first equation,
multiplied by ``D^2``, a trigonometric polynomial of degree 5 in ``phi``
(``D`` and ``N`` are of degree 2, the circle terms of degree 1). It is
sampled at 16 angles, its Fourier coefficients are exact by the FFT (no
aliasing below degree 8), and its zeros are the roots on the unit circle of
``z^5 F(z)``, a polynomial of degree 10 whose real solutions number at most
six (Gosselin, Sefrioui and Richard's sextic; the four others are spurious,
complex). Real trigonometric polynomials have an even number of zeros with
multiplicity, which the tests check.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterator

import numpy as np
import pinocchio as pin

from planar_pm.core import solvers
from planar_pm.core.numerics import TWO_PI, wrap_angle
from planar_pm.core.planar import PlanarChain

if TYPE_CHECKING:
    from planar_pm.core.robot import ParallelRobot
    from planar_pm.core.state import RobotData

#: Closure (and task) residual every returned solution meets, max-norm [m, rad].
SOLUTION_TOL = 1e-12
#: Two polished solutions closer than this (max-norm over the coordinates,
#: revolute ones modulo 2 pi) are the same one [m, rad].
SAME_TOL = 1e-6
#: Singularity margin below which a multi-start solution counts twice (two
#: modes merged at a singularity).
MERGE_MARGIN = 1e-6
#: A label is 0 (at the singularity) where its sine or normalised determinant
#: is below this: at a double root the coordinates are only good to about
#: sqrt(eps) ~ 1e-8.
LABEL_TOL = 1e-7


class ContinuumError(Exception):
    """Raised by a kind's candidates where the solutions form a continuum (internal).

    :func:`finish` turns it into :attr:`planar_pm.Solutions.continuum`.

    Args:
        given: The actuated coordinates or task pose asked for.
        why: Where and why the solutions form a continuum (the message).
    """

    def __init__(self, given: np.ndarray, why: str) -> None:
        super().__init__(why)
        self.given, self.why = given, why


@dataclass(frozen=True)
class KinematicSolution:
    """One configuration of the closed chain: an assembly mode or a working mode.

    Attributes:
        q: Full configuration (nq,), Pinocchio order, loops closed [rad or m].
        q_a: Actuated coordinates (n_a,) [rad or m].
        X: Task pose (task_dim,) [m, rad], empty without a task frame.
        working_mode: The kind's working-mode label (3-RRR: elbow branch per
            leg, +1 the paper's eq. 5; five-bar: +1 elbow out, -1 in; 3-RPR:
            one branch, ``(1, 1, 1)``); 0 for a leg at its serial
            singularity; ``()`` for a robot without a kind.
        assembly_mode: The assembly label: sign of the parallel determinant
            (:func:`planar_pm.core.analysis.parallel_determinant`) for 3-DOF
            robots and robots from files; the five-bar's own ``+1`` (``E``
            left of ``B1 -> B2``) or ``-1``; 0 at a parallel singularity.
        parallel: Parallel (Type 2) margin, :class:`planar_pm.SingularityMargins`.
        serial: Serial (Type 1) margin, or ``None`` without a task frame.
        multiplicity: 1, or 2 (or more) where modes merge at a singularity.
        residual: Largest closure (and task) residual after polishing [m, rad].
    """

    q: np.ndarray
    q_a: np.ndarray
    X: np.ndarray
    working_mode: tuple[int, ...]
    assembly_mode: int
    parallel: float
    serial: float | None
    multiplicity: int
    residual: float

    @property
    def merged(self) -> bool:
        """Whether two or more modes meet here (a singularity)."""
        return self.multiplicity > 1


@dataclass(frozen=True)
class Solutions:
    """All solutions of one kinematic problem, sorted (see :mod:`planar_pm.core.analysis`).

    Iterate over it, index it, or take the stacked arrays.

    Attributes:
        solutions: The solutions (:class:`planar_pm.KinematicSolution`), sorted.
        problem: ``"assembly"`` (given ``q_a``) or ``"working"`` (given ``X``).
        method: How the candidates were found: ``"polynomial"``,
            ``"closed form"`` or ``"multi-start"`` (probabilistic: more
            starts find more of the rare solutions).
        given: The actuated coordinates or the task pose it was asked for.
        continuum: Empty, or where the solutions form a continuum (the
            five-bar with its elbows on one point: the end point turns on a
            circle; a 3-RRR whose elbow triangle is congruent to its platform,
            the distal links parallel). No list can hold a continuum: its
            points are left out of ``solutions`` and the isolated ones kept.
    """

    solutions: tuple[KinematicSolution, ...]
    problem: str
    method: str
    given: np.ndarray
    continuum: str = ""

    def __len__(self) -> int:
        return len(self.solutions)

    def __iter__(self) -> Iterator[KinematicSolution]:
        return iter(self.solutions)

    def __getitem__(self, k: int) -> KinematicSolution:
        return self.solutions[k]

    @property
    def count(self) -> int:
        """Number of solutions counted with multiplicity (even, generically, for assembly)."""
        return sum(s.multiplicity for s in self.solutions)

    @property
    def q(self) -> np.ndarray:
        """Configurations stacked (k, nq)."""
        n = self.solutions[0].q.size if self.solutions else 0
        return np.array([s.q for s in self.solutions]).reshape(len(self), n)

    @property
    def X(self) -> np.ndarray:
        """Task poses stacked (k, task_dim)."""
        n = self.solutions[0].X.size if self.solutions else 0
        return np.array([s.X for s in self.solutions]).reshape(len(self), n)

    @property
    def merged(self) -> bool:
        """Whether any solution is a merge of modes (the input is at a singularity)."""
        return any(s.merged for s in self.solutions)

    def __repr__(self) -> str:
        extra = f"; and a continuum: {self.continuum}" if self.continuum else ""
        if self.problem == "working":
            tags = ", ".join(f"{s.working_mode}{' x2' if s.merged else ''}" for s in self.solutions)
        else:
            tags = ", ".join(
                f"{s.X.round(4).tolist() if s.X.size else '-'}{' x2' if s.merged else ''}"
                for s in self.solutions
            )
        return f"Solutions({self.problem}, {len(self)} by {self.method}: {tags}{extra})"


# -- the 3-RPR-like direct problem ----------------------------------------------------------


def planar_platform_direct(
    b: np.ndarray, c: np.ndarray, L: np.ndarray
) -> list[tuple[float, float, float]]:
    r"""Every pose ``(x, y, phi)`` with ``|P + R(phi) c_i - b_i| = L_i`` (i = 1..3), unpolished.

    The direct kinematics of a platform held by three distance constraints:
    the 3-RPR (``b_i`` the base pivots, ``L_i`` the leg lengths) and the
    3-RRR at fixed ``q_a`` (``b_i`` the elbows, ``L_i = l2_i``). See the
    module's docstring for the elimination; roots within ``1e-3`` of the
    unit circle are all returned, and the caller polishes and checks them.

    Args:
        b: Fixed points (3, 2) [m].
        c: Platform points in the platform frame (3, 2) [m].
        L: Distances (3,) [m].
    """
    phis = np.arange(16) * (TWO_PI / 16.0)
    F, D, Nx, Ny, _, v1 = _eliminant(b, c, L, phis)
    f = np.fft.fft(F) / 16.0  # f[n] = coefficient of e^{i n phi}, n mod 16
    coeffs = np.array([f[n % 16] for n in range(5, -6, -1)])  # z^10 .. z^0
    scale = np.abs(coeffs).max()
    terms = float(np.max(Nx**2 + Ny**2 + D**2 * (1.0 + (v1 * v1).sum(axis=1) + L[0] ** 2)))
    if scale <= 1e-13 * terms or terms == 0.0:
        raise ContinuumError(
            L, "the eliminant vanishes for every orientation: the platform moves with q_a fixed"
        )
    nz = np.flatnonzero(np.abs(coeffs) > 1e-13 * scale)
    coeffs = coeffs[nz[0] : nz[-1] + 1]
    roots = np.roots(coeffs) if coeffs.size > 1 else np.zeros(0)
    near = roots[np.abs(np.abs(roots) - 1.0) < 1e-3]
    out: list[tuple[float, float, float]] = []
    if not near.size:
        return out
    ph = np.angle(near)
    _, D, Nx, Ny, rows, v1 = _eliminant(b, c, L, ph)
    size = (float(np.abs(b).max()) + float(np.abs(c).max()) + float(np.abs(L).max())) ** 2
    for k, phi in enumerate(ph.tolist()):
        dk = D[k]
        if abs(dk) > 1e-6 * size:
            out.append((Nx[k] / dk, Ny[k] / dk, phi))
            continue
        # D(phi) ~ 0: Cramer's rule is ill-conditioned (a root of D, or a
        # multiple root where the platform may move): candidates from the
        # line of the difference equations and from pairs of circles, all
        # polished and checked by the caller
        a, h = max(((r[0][k], r[1][k]) for r in rows), key=lambda ah: float(ah[0] @ ah[0]))
        na = float(a @ a)
        if na > 1e-24 * size:
            p0 = a * (h / na)  # foot of the line a . P = h
            t = np.array([-a[1], a[0]]) / math.sqrt(na)
            w = p0 + v1[k]  # |p0 + s t + v1|^2 = L1^2
            bq, cq = float(w @ t), float(w @ w) - float(L[0]) ** 2
            if bq * bq >= cq:
                for s_ in (-bq - math.sqrt(bq * bq - cq), -bq + math.sqrt(bq * bq - cq)):
                    P = p0 + s_ * t
                    out.append((float(P[0]), float(P[1]), phi))
        cs, sn = math.cos(phi), math.sin(phi)
        centres = -(np.column_stack((cs * c[:, 0] - sn * c[:, 1], sn * c[:, 0] + cs * c[:, 1])) - b)
        for i, j in ((0, 1), (0, 2)):
            for P in _circle_points(centres[i], float(L[i]), centres[j], float(L[j])):
                out.append((float(P[0]), float(P[1]), phi))
    return out


def _circle_points(c1: np.ndarray, r1: float, c2: np.ndarray, r2: float) -> list[np.ndarray]:
    """Intersections of two circles; two points of the first if they (nearly) coincide."""
    u = c2 - c1
    d = float(np.hypot(u[0], u[1]))
    if d <= 1e-9 * max(r1, 1e-300):
        return [c1 + np.array([r1, 0.0]), c1 + np.array([0.0, r1])]
    x = (d * d + r1 * r1 - r2 * r2) / (2.0 * d)
    h2 = r1 * r1 - x * x
    if h2 < -1e-12 * r1 * r1:
        return []
    h = math.sqrt(max(h2, 0.0))
    e = u / d
    n = np.array([-e[1], e[0]])
    return [c1 + x * e + h * n, c1 + x * e - h * n]


def _eliminant(b: np.ndarray, c: np.ndarray, L: np.ndarray, phis: np.ndarray) -> tuple[Any, ...]:
    """``F(phi) = Nx^2 + Ny^2 + 2 D (N . v_1) + D^2 (|v_1|^2 - L_1^2)`` and its parts."""
    cs, sn = np.cos(phis), np.sin(phis)
    # v_i = R(phi) c_i - b_i, shape (k, 3, 2)
    v = np.empty((phis.size, 3, 2))
    v[:, :, 0] = cs[:, None] * c[:, 0] - sn[:, None] * c[:, 1] - b[:, 0]
    v[:, :, 1] = sn[:, None] * c[:, 0] + cs[:, None] * c[:, 1] - b[:, 1]
    e = (v * v).sum(axis=2) - L**2  # |v_i|^2 - L_i^2
    a2, a3 = 2.0 * (v[:, 1] - v[:, 0]), 2.0 * (v[:, 2] - v[:, 0])
    h2, h3 = -(e[:, 1] - e[:, 0]), -(e[:, 2] - e[:, 0])
    D = a2[:, 0] * a3[:, 1] - a2[:, 1] * a3[:, 0]
    Nx = h2 * a3[:, 1] - h3 * a2[:, 1]
    Ny = a2[:, 0] * h3 - a3[:, 0] * h2
    v1 = v[:, 0]
    F = Nx**2 + Ny**2 + 2.0 * D * (Nx * v1[:, 0] + Ny * v1[:, 1]) + D**2 * e[:, 0]
    return F, D, Nx, Ny, ((a2, h2), (a3, h3)), v1


# -- polish, merge, label ------------------------------------------------------------------


def _wrapped_gap(robot: ParallelRobot, q1: np.ndarray, q2: np.ndarray) -> float:
    d = q1 - q2
    idx = robot._revolute_indices
    d[idx] = wrap_angle(d[idx])
    return float(np.abs(d).max())


def _wrap_revolute(robot: ParallelRobot, q: np.ndarray, keep: np.ndarray | None = None) -> None:
    idx = [i for i in robot._revolute_indices if keep is None or i not in keep]
    q[idx] = math.pi - (math.pi - q[idx]) % TWO_PI


def polish_assembly(
    robot: ParallelRobot, qa: np.ndarray, q: np.ndarray, data: RobotData, max_iter: int = 60
) -> tuple[np.ndarray, float]:
    """Newton on the kept closure rows over the dependent coordinates, ``q_a`` fixed.

    Damped (Levenberg-Marquardt) steps (:func:`planar_pm.core.solvers.levenberg_marquardt`), so
    that a double root at a parallel singularity still converges.

    Args:
        robot: The robot.
        qa: Actuated coordinates (n_a,) [rad or m], kept fixed.
        q: Start configuration (nq,), Pinocchio order (its actuated entries
            are replaced by ``qa``; not modified).
        data: Per-user scratch (:class:`planar_pm.RobotData`) to compute on.
        max_iter: Iteration limit.

    Returns:
        The configuration (nq,) and the max-norm of every closure row there
        [m, rad].
    """
    model, d, closure = robot.model, data.pin, robot.closure

    def evaluate(qq: np.ndarray) -> tuple[float, np.ndarray]:
        pin.framesForwardKinematics(model, d, qq)
        full = closure.residual_from_data(d)
        res = float(np.abs(full).max()) if full.size else 0.0
        return res, closure.selected_residual(d)

    q = q.copy()
    q[robot.active_index] = qa
    return _damped_newton(
        evaluate, lambda x: closure.jacobian(d, x), q, robot.dependent_index, max_iter
    )


def polish_working(
    robot: ParallelRobot, X: np.ndarray, q: np.ndarray, data: RobotData, max_iter: int = 60
) -> tuple[np.ndarray, float]:
    """Newton on ``[closure; task(q) - X]`` over all coordinates.

    Damped (Levenberg-Marquardt) steps (:func:`planar_pm.core.solvers.levenberg_marquardt`), so
    that a double root at a serial singularity still converges; ``phi``
    errors are wrapped to ``[-pi, pi)``.

    Args:
        robot: The robot (with a task frame).
        X: Task pose (task_dim,) [m, rad].
        q: Start configuration (nq,), Pinocchio order (not modified).
        data: Per-user scratch (:class:`planar_pm.RobotData`) to compute on.
        max_iter: Iteration limit.

    Returns:
        The configuration (nq,) and the max-norm of every closure row and
        task error there [m, rad].
    """
    model, d, closure = robot.model, data.pin, robot.closure
    phi = [k for k, cn in enumerate(robot.task_coordinates) if cn == "phi"]

    def evaluate(qq: np.ndarray) -> tuple[float, np.ndarray]:
        pin.framesForwardKinematics(model, d, qq)
        e = robot._task_from_data(d) - X
        for k in phi:
            e[k] = wrap_angle(e[k])
        full = closure.residual_from_data(d)
        res = float(max(np.abs(full).max() if full.size else 0.0, np.abs(e).max()))
        return res, np.concatenate((closure.selected_residual(d), e))

    def jacobian(qq: np.ndarray) -> np.ndarray:
        G = closure.jacobian(d, qq)
        return np.vstack((G, robot._task_jacobian_from_data(d)))

    return _damped_newton(evaluate, jacobian, q, np.arange(robot.nv), max_iter)


def _damped_newton(
    evaluate: solvers.Evaluate,
    jacobian: solvers.Jacobian,
    q: np.ndarray,
    cols: np.ndarray,
    max_iter: int,
) -> tuple[np.ndarray, float]:
    """:func:`planar_pm.core.solvers.levenberg_marquardt` to the rounding floor.

    To 1e-15 (so that a double root, two modes merging, still converges,
    linearly), 16 damped tries per step, a step accepted only where ``|r|``
    falls.
    """
    sol = solvers.levenberg_marquardt(
        evaluate, jacobian, q, cols, 1e-15, max_iter, trials=16, accept_at_tol=False
    )
    return sol.x, sol.residual


def parallel_determinant(robot: ParallelRobot, q: np.ndarray, data: RobotData) -> float:
    """``det`` of ``G_u`` with its columns scaled to unit norm, in [-1, 1] (Hadamard).

    Zero exactly at a parallel (Type 2) singularity; its sign labels the
    assembly modes of 3-DOF robots (it changes where the chain crosses
    such a singularity). Maps trace its zero contour.

    Args:
        robot: The robot.
        q: Full configuration (nq,), Pinocchio order [rad or m].
        data: Per-user scratch (:class:`planar_pm.RobotData`) to compute on.
    """
    G = robot.closure.jacobian(data.pin, q)
    return float(_unit_det(G[:, robot.dependent_index][None])[0])


def serial_determinant(robot: ParallelRobot, q: np.ndarray, data: RobotData) -> float:
    """``det [G; J_X]``, unit-norm columns, in [-1, 1]: 0 at a serial (Type 1) singularity.

    Args:
        robot: The robot (with a task frame).
        q: Full configuration (nq,), Pinocchio order [rad or m].
        data: Per-user scratch (:class:`planar_pm.RobotData`) to compute on.
    """
    G = robot.closure.jacobian(data.pin, q)
    J = np.vstack((G, robot._task_jacobian_from_data(data.pin)))
    return float(_unit_det(J[None])[0])


def _unit_det(A: np.ndarray) -> np.ndarray:
    """Determinants of a stack (N, n, n) with every column scaled to unit norm."""
    if A.shape[-1] == 0:
        return np.ones(A.shape[0])
    n = np.linalg.norm(A, axis=-2)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.linalg.det(A / np.where(n > 0, n, 1.0)[:, None, :])
    return np.where((n > 0).all(axis=-1), out, 0.0)


def finish(
    robot: ParallelRobot,
    candidates: list[np.ndarray],
    given: np.ndarray,
    problem: str,
    method: str,
    data: RobotData,
) -> Solutions:
    """Polish, merge, label and sort candidate configurations (steps 2-4 of the module).

    Solutions outside the URDF's position limits are dropped
    (:meth:`planar_pm.ParallelRobot.within_limits`: the 3-RPR's strokes). A
    singular solution through which a curve of solutions passes (a
    continuum) is not listed; :attr:`planar_pm.Solutions.continuum` says where.

    Args:
        robot: The robot.
        candidates: Candidate full configurations (nq,) each, Pinocchio
            order; non-finite ones are skipped.
        given: The actuated coordinates (n_a,) (``problem="assembly"``) or
            the task pose (task_dim,) (``"working"``).
        problem: ``"assembly"`` or ``"working"``.
        method: How the candidates were found, recorded in the result:
            ``"multi-start"`` (multiplicities from the singularity margin) or
            an exact method's name (multiplicities from the merges).
        data: Per-user scratch (:class:`planar_pm.RobotData`) to compute on.
    """
    exact = method != "multi-start"
    kept: list[tuple[np.ndarray, float, int]] = []
    for q0 in candidates:
        if not np.isfinite(q0).all():
            continue
        if problem == "assembly":
            q, res = polish_assembly(robot, given, q0, data)
        else:
            q, res = polish_working(robot, given, q0, data)
        if res > SOLUTION_TOL or not robot.within_limits(q[None, :])[0]:
            continue
        _wrap_revolute(robot, q, robot.active_index if problem == "assembly" else None)
        for k, (qk, rk, mk) in enumerate(kept):
            if _wrapped_gap(robot, q, qk) <= SAME_TOL:
                kept[k] = (qk, max(rk, res), mk + 1)
                break
        else:
            kept.append((q, res, 1))
    sols = []
    continuum = ""
    for q, res, mult in kept:
        margins = robot.singularity_margins(q, data=data)
        m = margins.parallel if problem == "assembly" else margins.serial
        singular = m is not None and m < MERGE_MARGIN
        X = robot.task_pose(q, data=data) if robot.has_task else np.zeros(0)
        if singular and _on_a_continuum(robot, given, q, problem, data):
            where = X.round(6).tolist() if X.size else q.round(6).tolist()
            continuum = f"a curve of solutions passes through {where}: the " + (
                "chain moves with q_a fixed" if problem == "assembly" else "legs move with X fixed"
            )
            continue
        if not exact:  # two modes merged, unless the partner was found on its own
            alone = all(_wrapped_gap(robot, q, o) > 1e-3 for o, _, _ in kept if o is not q)
            mult = 2 if singular and alone else 1
        working, assembly = robot._mode_labels(q, data)
        sols.append(
            KinematicSolution(
                q=q,
                q_a=q.take(robot.active_index),
                X=X,
                working_mode=working,
                assembly_mode=assembly,
                parallel=margins.parallel,
                serial=margins.serial,
                multiplicity=mult,
                residual=res,
            )
        )
    sols.sort(key=lambda s: _sort_key(robot, s, problem))
    return Solutions(tuple(sols), problem, method, given.copy(), continuum)


def _on_a_continuum(
    robot: ParallelRobot, given: np.ndarray, q: np.ndarray, problem: str, data: RobotData
) -> bool:
    """Whether a singular solution lies on a curve of solutions (not an isolated double root).

    Step 1e-3 along the null direction of ``G_u`` (assembly) or ``[G; J_X]``
    (working) and polish again: on a continuum Newton stays there, about
    the step away; at an isolated double root it comes back or fails.
    """
    G = robot.closure.jacobian(data.pin, q)
    if problem == "assembly":
        cols = robot.dependent_index
        A = G[:, cols]
    else:
        cols = np.arange(robot.nv)
        A = np.vstack((G, robot._task_jacobian_from_data(data.pin)))
    if A.size == 0:
        return False
    n = np.linalg.svd(A)[2][-1]
    delta = 1e-3
    q1 = q.copy()
    q1[cols] += delta * n
    if problem == "assembly":
        q2, res = polish_assembly(robot, given, q1, data)
    else:
        q2, res = polish_working(robot, given, q1, data)
    return res <= SOLUTION_TOL and _wrapped_gap(robot, q2, q) > 0.3 * delta


def _sort_key(robot: ParallelRobot, s: KinematicSolution, problem: str) -> tuple[float, ...]:
    """Assembly: by task pose (orientation first); working: by label (+1 first), then q."""
    if problem == "working" or not s.X.size:
        return tuple([-float(w) for w in s.working_mode] + np.round(s.q, 9).tolist())
    vals = dict(zip(robot.task_coordinates, s.X.tolist()))
    key = []
    if "phi" in vals:
        key.append(round(math.pi - (math.pi - vals.pop("phi")) % TWO_PI, 9))
    key += [round(v, 9) for v in vals.values()]
    return tuple(key)


# -- the generic method: batched multi-start Newton -------------------------------------------


def _dependent_ranges(robot: ParallelRobot, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sampling box of the coordinates ``index``: revolute ``[-pi, pi]``, prismatic by size."""
    model = robot.model
    lo, hi = np.empty(len(index)), np.empty(len(index))
    size = _chain_size(robot)
    for k, i in enumerate(index):
        if i in robot._revolute_indices:
            lo[k], hi[k] = -math.pi, math.pi
        else:
            a, b = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
            if np.isfinite(a) and np.isfinite(b) and 0.0 < b - a <= 4.0 * size:
                lo[k], hi[k] = a, b
            else:
                lo[k], hi[k] = -2.0 * size, 2.0 * size
    return lo, hi


def _chain_size(robot: ParallelRobot) -> float:
    """A length scale of the mechanism: the largest distance between joint origins at home."""
    d = robot.model.createData()
    pin.forwardKinematics(robot.model, d, robot.home_configuration)
    P = np.array([M.translation[:2] for M in d.oMi])
    if len(P) < 2:
        return 1.0
    return max(float(np.abs(P[:, None] - P[None]).max()), 1e-3)


def batched_newton(
    robot: ParallelRobot,
    chain: PlanarChain,
    Q: np.ndarray,
    unknowns: np.ndarray,
    X: np.ndarray | None,
    iterations: int = 40,
) -> tuple[np.ndarray, np.ndarray]:
    """Newton's method on N configurations at once (planar chains, 3d loops).

    Unknowns ``unknowns`` (indices into ``q``), equations the kept closure
    rows (and ``task(q) - X`` rows when ``X`` (N, task_dim) is given), each
    step scaled down to at most 0.5 (rad or m) per coordinate. A row whose
    iterate turns non-finite restarts from zero.

    Args:
        robot: The robot (3d loops only, see :func:`planar_chain`).
        chain: Its batched kinematics (:func:`planar_chain`).
        Q: Start configurations (N, nq), Pinocchio order (not modified).
        unknowns: Indices into ``q`` of the coordinates solved for.
        X: Task poses (N, task_dim) [m, rad] to reach, or ``None`` for the
            closure rows only.
        iterations: Iteration count: at most ``iterations + 1`` evaluations
            of the residual, each followed by a step of the rows not yet
            converged.

    Returns:
        The last iterates (N, nq) and the residual max-norm (N,) [m, rad]
        of each row at the last evaluation (before its last step, for rows
        that did not converge below 1e-14); NaN for a row that turned
        non-finite in the last step.
    """
    Q = Q.copy()
    res = np.full(Q.shape[0], np.inf)
    frames, rows = _closure_plan(robot)
    task_id = robot._task_id
    phi = [k for k, cn in enumerate(robot.task_coordinates) if cn == "phi"]
    trow = [{"x": 0, "y": 1, "phi": 2}[cn] for cn in robot.task_coordinates]
    ids = frames + ([int(task_id)] if X is not None and task_id is not None else [])
    for _ in range(iterations + 1):
        pos, yaw, J = chain.jacobians(Q, ids)
        r, G = _closure_rows(pos, J, rows)
        if X is not None:
            e = np.empty((Q.shape[0], len(trow)))
            for k, t in enumerate(trow):
                e[:, k] = yaw[:, -1] if t == 2 else pos[:, -1, t]
            e -= X
            for k in phi:
                e[:, k] = wrap_angle(e[:, k])
            r = np.concatenate((r, e), axis=1)
            G = np.concatenate((G, J[:, -1][:, trow]), axis=1)
        res = np.abs(r).max(axis=1) if r.shape[1] else np.zeros(Q.shape[0])
        active = res > 1e-14
        if not active.any():
            break
        A = G[:, :, unknowns]
        with np.errstate(all="ignore"):
            try:
                step = np.linalg.solve(A[active], r[active][:, :, None])[:, :, 0]
            except np.linalg.LinAlgError:
                step = np.stack([_safe_solve(a, b) for a, b in zip(A[active], r[active])])
        big = np.abs(step).max(axis=1, initial=0.0)
        step *= np.minimum(1.0, 0.5 / np.where(big > 0, big, 1.0))[:, None]
        sub = Q[active]
        sub[:, unknowns] -= step
        Q[active] = sub
        bad = ~np.isfinite(Q).all(axis=1)
        Q[bad] = 0.0
        res[bad] = np.nan
    return Q, res


def _safe_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return np.full(b.shape, np.nan)


def _closure_plan(robot: ParallelRobot) -> tuple[list[int], list[tuple[int, int, tuple[int, ...]]]]:
    """Frame ids of the loops and, per loop, (index of frame a, of frame b, kept rows)."""
    frames: list[int] = []
    rows = []
    for lf in robot.loop_frames:
        if lf.type != "3d" or any(r > 1 for r in lf.rows):
            raise NotImplementedError("batched kinematics handles 3d loops in the plane only")
        for f in (lf.a, lf.b):
            if f not in frames:
                frames.append(f)
        rows.append((frames.index(lf.a), frames.index(lf.b), lf.rows))
    return frames, rows


def _closure_rows(
    pos: np.ndarray, J: np.ndarray, rows: list[tuple[int, int, tuple[int, ...]]]
) -> tuple[np.ndarray, np.ndarray]:
    """Kept closure residual rows (N, rank) and their Jacobian (N, rank, nv)."""
    rs, Gs = [], []
    for ia, ib, sel in rows:
        s = list(sel)
        rs.append(pos[:, ia, s] - pos[:, ib, s])
        Gs.append(J[:, ia, s] - J[:, ib, s])
    if not rs:
        return np.zeros((pos.shape[0], 0)), np.zeros((pos.shape[0], 0, J.shape[-1]))
    return np.concatenate(rs, axis=1), np.concatenate(Gs, axis=1)


def planar_chain(robot: ParallelRobot) -> PlanarChain | None:
    """The robot's batched planar kinematics, or ``None`` (not planar, or a 6d loop).

    Made once and cached on the robot.

    Args:
        robot: The robot.
    """
    cached = getattr(robot, "_planar_chain", False)
    if cached is not False:
        return cached if isinstance(cached, PlanarChain) else None
    chain = PlanarChain.of(robot.model)
    if chain is not None:
        try:
            _closure_plan(robot)
        except NotImplementedError:
            chain = None
    robot._planar_chain = chain  # type: ignore[attr-defined]
    return chain


def multistart_assembly(
    robot: ParallelRobot, qa: np.ndarray, starts: int, seed: int, data: RobotData
) -> list[np.ndarray]:
    """Converged configurations of Newton's method from ``starts`` random starts at ``qa``.

    The dependent coordinates are drawn uniformly (revolute in ``[-pi, pi]``,
    prismatic within their position limits, else within twice the chain's
    size), the first start is the home configuration; batched
    (:func:`batched_newton`) for planar chains, else one Pinocchio Newton per
    start. Kept: residual <= 1e-9 [m, rad].

    Args:
        robot: The robot.
        qa: Actuated coordinates (n_a,) [rad or m].
        starts: Number of starts.
        seed: Seed of the random starts.
        data: Per-user scratch (:class:`planar_pm.RobotData`) to compute on.
    """
    rng = np.random.default_rng(seed)
    iu = robot.dependent_index
    lo, hi = _dependent_ranges(robot, iu)
    Q = np.tile(robot.home_configuration, (starts, 1))
    Q[:, robot.active_index] = qa
    Q[:, iu] = rng.uniform(lo, hi, (starts, len(iu)))
    Q[0] = robot.home_configuration
    Q[0, robot.active_index] = qa
    chain = planar_chain(robot)
    if chain is not None:
        Qn, res = batched_newton(robot, chain, Q, iu, None)
        return [q for q, r in zip(Qn, res) if r <= 1e-9]
    out = []
    for q0 in Q:  # one Pinocchio Newton per start
        q, res1 = polish_assembly(robot, qa, q0, data, max_iter=60)
        if res1 <= 1e-9:
            out.append(q)
    return out


def multistart_working(
    robot: ParallelRobot, X: np.ndarray, starts: int, seed: int, data: RobotData
) -> list[np.ndarray]:
    """Converged configurations of Newton's method on ``[closure; task - X]`` from random starts.

    Every coordinate is drawn as in :func:`multistart_assembly`, the first
    start is the home configuration. Kept: residual <= 1e-9 [m, rad].

    Args:
        robot: The robot (with a task frame).
        X: Task pose (task_dim,) [m, rad].
        starts: Number of starts.
        seed: Seed of the random starts.
        data: Per-user scratch (:class:`planar_pm.RobotData`) to compute on.
    """
    rng = np.random.default_rng(seed)
    idx = np.arange(robot.nv)
    lo, hi = _dependent_ranges(robot, idx)
    Q = rng.uniform(lo, hi, (starts, robot.nv))
    Q[0] = robot.home_configuration
    chain = planar_chain(robot)
    if chain is not None:
        Qn, res = batched_newton(robot, chain, Q, idx, np.tile(X, (starts, 1)))
        return [q for q, r in zip(Qn, res) if r <= 1e-9]
    out = []
    for q0 in Q:
        q, res1 = polish_working(robot, X, q0, data, max_iter=60)
        if res1 <= 1e-9:
            out.append(q)
    return out


def leg_branches(n_legs: int, branches: tuple[int, ...] = (1, -1)) -> list[tuple[int, ...]]:
    """Every working-mode label of ``n_legs`` legs with ``branches`` each.

    Args:
        n_legs: Number of legs.
        branches: The labels of one leg's branches.

    Returns:
        The labels, one tuple of ``n_legs`` branches each, in
        ``itertools.product`` order.
    """
    return list(itertools.product(branches, repeat=n_legs))
