r"""Workspace, singularity and performance maps, and the check of a task path.

:func:`workspace` evaluates a robot at every point of a grid of the task
plane, for one orientation and one working mode, in batches: the kind's
closed-form inverse kinematics (or Newton's method on all points at once,
:func:`planar_pm.core.analysis.batched_newton`) and the closure and task
Jacobians of :class:`planar_pm.core.planar.PlanarChain`. Per point:

* ``reachable`` and the configuration ``q``;
* ``parallel``: ``det G_u`` with unit-norm columns, in [-1, 1]; zero on the
  parallel (Type 2) singularities, its sign the assembly label;
* ``serial``: ``det [G; J_X]`` with unit-norm columns; zero on the serial
  (Type 1) singularities. In one working mode a leg reaches its serial
  singularity (stretched or folded) where it leaves the reachable set, so
  for the RRR legs the serial locus is the boundary of ``reachable``;
* ``condition``: the inverse condition number of ``K = d q_a / d(x, y, L
  phi)`` in [0, 1], dimensionally homogeneous with the characteristic
  length ``L`` (:attr:`planar_pm.ParallelRobot.characteristic_length`, the
  platform's radius for the shipped kinds; the rows of ``K`` share one unit);
* ``effort`` (``dynamic=True``): the largest actuator effort for a unit task
  acceleration at rest, ``sigma_max(W^T M_o V D^-1)`` [N m or N per m/s^2],
  ``W = dq/dq_a``, ``V = dq/dX`` and ``D = diag(1, 1, L)`` (at rest and
  gravity aside, ``tau_a = W^T M_o V Xddot``); large where the robot is weak. ``M_o`` of a
  planar chain is ``sum m J_c^T J_c + I_zz J_w^T J_w`` over its bodies,
  batched (checked against CRBA in the tests).

The singularity loci are the zero contours of ``parallel`` and ``serial``
(contourpy, matplotlib's contouring library), and the *singularity-free
region* around the home pose is the connected set of reachable points where
both determinants keep their home signs; its largest disc about home is
reported. :func:`check_path` computes, along a task path, the margins of
:class:`planar_pm.SingularityMargins` (the same numbers as the pointwise
method) and the assembly label it stays in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import finite_number
from planar_pm.core import analysis
from planar_pm.core.numerics import SINGULAR_THRESHOLD, inverse_condition_batch, wrap_angle
from planar_pm.errors import InvalidInputError, UnreachablePoseError

if TYPE_CHECKING:
    from planar_pm.core.robot import ParallelRobot


@dataclass(frozen=True)
class WorkspaceMap:
    """The maps of one orientation and working mode on a grid (arrays (ny, nx)).

    Attributes:
        robot: The robot's name.
        x: Grid axis (nx,) [m].
        y: Grid axis (ny,) [m].
        phi: The orientation [rad], ``None`` for a 2-DOF robot.
        modes: The working mode asked for (``None``: the kind's default).
        reachable: Inverse kinematics has a solution in that mode.
        q: Configurations (ny, nx, nq), Pinocchio order; NaN where unreachable.
        parallel: Signed parallel determinant (NaN unreachable).
        serial: Signed serial determinant (NaN unreachable).
        condition: Inverse condition number of the homogeneous ``K``.
        length: The characteristic length ``L`` [m].
        effort: Largest effort per unit task acceleration, or ``None``.
        home: The home pose (task_dim,).
        free: The singularity-free region around home (bool).
        free_radius: Radius of the largest disc about home inside ``free`` [m].
        effort_unit: Unit of ``effort``.
        extra: Further results by name (none yet:
            :func:`planar_pm.core.maps.workspace` leaves it empty).
    """

    robot: str
    x: np.ndarray
    y: np.ndarray
    phi: float | None
    modes: Any
    reachable: np.ndarray
    q: np.ndarray
    parallel: np.ndarray
    serial: np.ndarray
    condition: np.ndarray
    length: float
    effort: np.ndarray | None
    home: np.ndarray
    free: np.ndarray
    free_radius: float
    effort_unit: str = "N m/(m/s^2)"
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def step(self) -> float:
        """Grid step [m] (the larger of the two axes')."""
        return float(max(np.diff(self.x[:2])[0], np.diff(self.y[:2])[0]))

    @property
    def reachable_area(self) -> float:
        """Area of the reachable set [m^2] (cell count times cell area)."""
        return float(self.reachable.sum() * np.diff(self.x[:2])[0] * np.diff(self.y[:2])[0])

    @property
    def free_area(self) -> float:
        """Area of the singularity-free region around home [m^2]."""
        return float(self.free.sum() * np.diff(self.x[:2])[0] * np.diff(self.y[:2])[0])

    def curves(self, which: str = "parallel") -> list[np.ndarray]:
        """The singularity locus ``which`` (``"parallel"`` or ``"serial"``): polylines (k, 2) [m].

        Zero contours of the determinant inside the reachable set.

        Args:
            which: ``"parallel"`` or ``"serial"``.
        """
        if which not in ("parallel", "serial"):
            raise InvalidInputError("which", which, "expected 'parallel' or 'serial'")
        return _contour(self.x, self.y, getattr(self, which), 0.0)

    def boundary(self) -> list[np.ndarray]:
        """The boundary of the reachable set: polylines (k, 2) [m]."""
        return _contour(self.x, self.y, self.reachable.astype(float), 0.5)

    def at(self, X: object) -> dict[str, float]:
        """The maps' values at the grid point nearest to the task pose ``X`` (its x, y).

        Args:
            X: A task pose (x, y, ...) [m, rad]; only ``x`` and ``y`` are read.

        Returns:
            The grid point's ``x``, ``y`` and its ``reachable``, ``parallel``,
            ``serial``, ``condition`` (and ``effort``) values, by name.
        """
        Xv = _float_array("X", X).reshape(-1)
        if Xv.size < 2 or not np.isfinite(Xv[:2]).all():
            raise InvalidInputError("X", X, "expected a task pose (x, y, ...)")
        j = int(np.abs(self.x - Xv[0]).argmin())
        i = int(np.abs(self.y - Xv[1]).argmin())
        out = {
            "x": float(self.x[j]),
            "y": float(self.y[i]),
            "reachable": bool(self.reachable[i, j]),
            "parallel": float(self.parallel[i, j]),
            "serial": float(self.serial[i, j]),
            "condition": float(self.condition[i, j]),
        }
        if self.effort is not None:
            out["effort"] = float(self.effort[i, j])
        return out

    def save(self, path: str | Path) -> Path:
        """Write the arrays and settings to an ``.npz`` file (atomically).

        Args:
            path: The file to write, exactly (no suffix is added); its folder
                is created if missing.

        Returns:
            The path written, as a :class:`pathlib.Path`.
        """
        p = Path(path)
        arrays = {
            "x": self.x,
            "y": self.y,
            "reachable": self.reachable,
            "q": self.q,
            "parallel": self.parallel,
            "serial": self.serial,
            "condition": self.condition,
            "free": self.free,
            "home": self.home,
            "phi": np.array(np.nan if self.phi is None else self.phi),
            "length": np.array(self.length),
            "free_radius": np.array(self.free_radius),
            "modes": np.array([] if self.modes is None else np.asarray(self.modes, dtype=float)),
            "robot": np.array(self.robot),
        }
        if self.effort is not None:
            arrays["effort"] = self.effort
        from planar_pm._io import atomic_path

        with atomic_path(p, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)  # type: ignore[arg-type]
        return p


def _contour(x: np.ndarray, y: np.ndarray, z: np.ndarray, level: float) -> list[np.ndarray]:
    """Level lines of ``z``, without pieces shorter than 3 grid steps.

    Where a curve meets the boundary a determinant near zero changes sign
    from cell to cell: those fragments are grid noise.
    """
    import contourpy

    zm = np.ma.masked_invalid(z)
    if zm.count() == 0:
        return []
    gen = contourpy.contour_generator(x, y, zm, line_type=contourpy.LineType.Separate)
    step = max(float(x[1] - x[0]), float(y[1] - y[0]))
    out = []
    for line in gen.lines(level):
        pts = np.asarray(line)
        if len(pts) > 1 and np.hypot(*np.diff(pts, axis=0).T).sum() >= 3.0 * step:
            out.append(pts)
    return out


# -- evaluation on N poses ------------------------------------------------------------------


def configurations(
    robot: ParallelRobot,
    X: np.ndarray,
    modes: object = None,
    grid: tuple[int, int] | None = None,
) -> np.ndarray:
    """Full configurations (N, nq) of task poses (N, task_dim); NaN rows where unreachable.

    The kind's batched closed form in working mode ``modes``. Without one
    (a robot from files), ``modes`` is a start configuration (nq,) (default
    the home configuration) and the poses are solved by Newton's method,
    batched: on a ``grid`` (ny, nx) by continuation, wave after wave from the
    grid point nearest to the start's pose, each point from a solved
    neighbour (so that the map keeps the start's working mode and shows the
    region connected to it); otherwise every pose from the start.

    Args:
        robot: The robot.
        X: Task poses (N, task_dim) [m, rad]; on a ``grid``, row-major
            (``k = i nx + j`` for row ``i``, column ``j``).
        modes: Working mode of the kind's closed form, or a start
            configuration (nq,) (:func:`start_configuration`).
        grid: ``(ny, nx)`` when ``X`` is a grid, for the continuation.
    """
    Q = robot._ik_batch(X, modes)
    if Q is not None:
        return Q
    start = start_configuration(robot, modes)
    chain = analysis.planar_chain(robot)
    if grid is not None:
        Q = _march(robot, chain, X, start, grid)
    else:
        Q = _solve_from(robot, chain, X, np.tile(start, (X.shape[0], 1)))
    Q[~robot.within_limits(Q)] = np.nan
    return Q


def start_configuration(robot: ParallelRobot, modes: object) -> np.ndarray:
    """The start of a robot without closed forms: ``modes`` (a q), or the home pose's q.

    The home pose's configuration: of its working modes
    (:meth:`planar_pm.ParallelRobot.working_modes`, inside the position
    limits), the one nearest to the home configuration (the declaration's,
    or zero).

    Args:
        robot: The robot.
        modes: A start configuration (nq,), Pinocchio order, or ``None``.

    Raises:
        InvalidInputError: ``modes`` is not a configuration (nq,), or the robot
            has no home pose to start from.
    """
    if modes is not None:
        try:
            start = np.array(modes, dtype=float)
        except (TypeError, ValueError):
            start = np.full(1, np.nan)
        if start.shape != (robot.nq,) or not np.isfinite(start).all():
            raise InvalidInputError(
                "modes",
                modes,
                f"{robot.name} has no working-mode labels: give a start configuration q "
                f"({robot.nq},), Pinocchio order",
            )
        return start
    try:
        X0 = robot.home_pose
        sols = robot.working_modes(X0)
        if not len(sols):
            raise UnreachablePoseError(
                X0, None, reason="no configuration at the home pose within the joint limits"
            )
        q0 = robot.home_configuration
        return min(sols, key=lambda s: analysis._wrapped_gap(robot, s.q, q0)).q.copy()
    except (InvalidInputError, UnreachablePoseError) as exc:
        raise InvalidInputError(
            "modes",
            None,
            f"{robot.name}: no home pose to start from ({exc}); give modes= a start "
            f"configuration q ({robot.nq},), or declare planar_pm.home in the loop file",
        ) from None


def _solve_from(
    robot: ParallelRobot, chain: Any, X: np.ndarray, Q0: np.ndarray, iterations: int = 60
) -> np.ndarray:
    """Newton on ``[closure; task - X]`` from ``Q0`` (N, nq); NaN rows where it fails."""
    if chain is None:
        out = np.full(Q0.shape, np.nan)
        for k, Xk in enumerate(X):
            q, res1 = analysis.polish_working(robot, Xk, Q0[k], robot._data, max_iter=iterations)
            if res1 <= 1e-10:
                out[k] = q
        return out
    Qn, res = analysis.batched_newton(robot, chain, Q0, np.arange(robot.nv), X, iterations)
    Qn[~(res <= 1e-10)] = np.nan
    return Qn


def _march(
    robot: ParallelRobot, chain: Any, X: np.ndarray, start: np.ndarray, grid: tuple[int, int]
) -> np.ndarray:
    """Continuation over a grid of poses (ny * nx, task_dim), see :func:`configurations`."""
    ny, nx = grid
    N = X.shape[0]
    out = np.full((N, robot.nq), np.nan)
    d = robot._data.pin
    pin.framesForwardKinematics(robot.model, d, start)
    X0 = robot._task_from_data(d)
    gx, gy = X[:, 0].reshape(ny, nx), X[:, 1].reshape(ny, nx)
    seed = int(np.argmin(np.hypot(gx - X0[0], gy - X0[1]).ravel()))
    q0 = _solve_from(robot, chain, X[seed : seed + 1], start[None, :])[0]
    if not np.isfinite(q0).all():
        return out
    out[seed] = q0
    done = np.zeros(N, dtype=bool)
    done[seed] = True
    tries = np.zeros(N, dtype=int)
    front = [seed]
    idx = robot._revolute_indices
    while front:
        cand, parent = [], []
        seen = set()
        for k in front:
            i, j = divmod(k, nx)
            for ii, jj in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1)):
                n = ii * nx + jj
                if 0 <= ii < ny and 0 <= jj < nx and not done[n] and n not in seen:
                    if tries[n] < 4:  # once from each neighbour at most
                        seen.add(n)
                        cand.append(n)
                        parent.append(k)
        if not cand:
            break
        c, pa = np.array(cand), np.array(parent)
        tries[c] += 1
        Qn = _solve_from(robot, chain, X[c], out[pa], iterations=20)
        jump = Qn - out[pa]
        jump[:, idx] = wrap_angle(jump[:, idx])
        good = np.isfinite(Qn).all(axis=1) & (np.abs(jump).max(axis=1) <= 0.5)
        out[c[good]] = Qn[good]
        done[c[good]] = True
        front = c[good].tolist()
    return out


def measures(
    robot: ParallelRobot, Q: np.ndarray, *, dynamic: bool = False, margins: bool = False
) -> dict[str, np.ndarray]:
    """Singularity and performance measures of configurations (N, nq) (finite rows only).

    Returns ``parallel``, ``serial`` (signed unit determinants),
    ``condition`` and, on request, ``effort`` and the margins
    ``parallel_margin``, ``serial_margin`` of :class:`planar_pm.SingularityMargins`.

    Args:
        robot: The robot (with a task frame).
        Q: Configurations (N, nq), Pinocchio order, loops closed, all finite.
        dynamic: Also ``effort`` (N,), the largest effort per unit task
            acceleration (see the module docstring).
        margins: Also ``parallel_margin`` and ``serial_margin`` (N,).

    Returns:
        The measures by name, arrays (N,).
    """
    N = Q.shape[0]
    chain = analysis.planar_chain(robot)
    ia, iu = robot.active_index, robot.dependent_index
    G, GJ = _jacobians(robot, chain, Q)
    out: dict[str, np.ndarray] = {
        "parallel": analysis._unit_det(G[:, :, iu]),
        "serial": analysis._unit_det(GJ),
    }
    L = robot.characteristic_length
    scale = np.array([L if c == "phi" else 1.0 for c in robot.task_coordinates])
    m = robot.task_dim
    rhs = np.zeros((robot.nv, m))
    rhs[robot.closure.rank :] = np.eye(m)
    with np.errstate(all="ignore"):
        ok = np.abs(out["serial"]) > 1e-13
        V = np.full((N, robot.nv, m), np.nan)
        if ok.any():
            V[ok] = np.linalg.solve(GJ[ok], np.broadcast_to(rhs, (int(ok.sum()), robot.nv, m)))
        K = V[:, ia, :] / scale  # d q_a / d(x, y, L phi)
        s = np.full((N, m), np.nan)
        fin = np.isfinite(K).all(axis=(1, 2))
        s[fin] = np.linalg.svd(K[fin], compute_uv=False)
        out["condition"] = np.where(s[:, 0] > 0, s[:, -1] / s[:, 0], 0.0)
        if dynamic:
            M = chain.mass_matrix(Q) if chain is not None else _crba(robot, Q)
            Kd = V[:, ia, :]
            inner = np.einsum("nvi,nvw,nwj->nij", V, M, V) / scale[None, None, :]
            E = np.full((N, m, m), np.nan)
            good = fin & (np.abs(out["parallel"]) > 1e-13)
            if good.any():
                E[good] = np.linalg.solve(np.transpose(Kd[good], (0, 2, 1)), inner[good])
            sv = np.full(N, np.nan)
            fe = np.isfinite(E).all(axis=(1, 2))
            sv[fe] = np.linalg.svd(E[fe], compute_uv=False)[:, 0]
            out["effort"] = sv
    if margins:
        out["parallel_margin"] = inverse_condition_batch(G[:, :, iu])
        out["serial_margin"] = inverse_condition_batch(GJ)
    return out


def _jacobians(robot: ParallelRobot, chain: Any, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``G`` (N, rank, nv) and ``[G; J_X]`` (N, nv, nv) at configurations (N, nq).

    Batched on a planar chain (:meth:`planar_pm.core.planar.PlanarChain.jacobians`),
    else one configuration after another on Pinocchio.
    """
    if chain is not None:
        frames, rows = analysis._closure_plan(robot)
        trow = [{"x": 0, "y": 1, "phi": 2}[c] for c in robot.task_coordinates]
        pos, _, J = chain.jacobians(Q, [*frames, int(robot._task_id or 0)])
        _, G = analysis._closure_rows(pos, J, rows)
        return G, np.concatenate((G, J[:, -1][:, trow]), axis=1)
    N = Q.shape[0]
    G = np.empty((N, robot.closure.rank, robot.nv))
    GJ = np.empty((N, robot.nv, robot.nv))
    d = robot._data.pin
    for k in range(N):
        G[k] = robot.closure.jacobian(d, Q[k])
        GJ[k] = np.vstack((G[k], robot._task_jacobian_from_data(d)))
    return G, GJ


def _path_margins(robot: ParallelRobot, Q: np.ndarray) -> tuple[np.ndarray, ...]:
    """What :func:`check_path` takes of :func:`measures`, to the same bits, and no more.

    The parallel determinant (for the assembly labels) and the two margins of
    :class:`planar_pm.SingularityMargins` at configurations (N, nq), without
    the serial determinant, the condition number and their solves.
    """
    G, GJ = _jacobians(robot, analysis.planar_chain(robot), Q)
    G_u = G[:, :, robot.dependent_index]
    return analysis._unit_det(G_u), inverse_condition_batch(G_u), inverse_condition_batch(GJ)


def _crba(robot: ParallelRobot, Q: np.ndarray) -> np.ndarray:
    d = robot.model.createData()
    return np.array([pin.crba(robot.model, d, q).copy() for q in Q])


# -- the maps -------------------------------------------------------------------------------


def default_bounds(robot: ParallelRobot, phi: float | None, modes: object) -> tuple[float, ...]:
    """A box (x0, x1, y0, y1) [m] around the reachable set of ``phi`` and ``modes``.

    A coarse pass (80 x 80) over the home pose +- twice the mechanism's size,
    then the reachable points' bounding box, padded by 5 %.

    Args:
        robot: The robot.
        phi: Orientation [rad] (3-DOF robots), or ``None``.
        modes: Working mode, as :func:`workspace`.
    """
    size = analysis._chain_size(robot)
    hx, hy = _home(robot, modes)[:2]
    xs = np.linspace(hx - 2.0 * size, hx + 2.0 * size, 80)
    ys = np.linspace(hy - 2.0 * size, hy + 2.0 * size, 80)
    Q = configurations(robot, _grid_poses(robot, xs, ys, phi), modes, grid=(80, 80))
    ok = np.isfinite(Q).all(axis=1).reshape(80, 80)
    if not ok.any():
        return (hx - size, hx + size, hy - size, hy + size)
    iy, ix = np.nonzero(ok)
    step = xs[1] - xs[0]
    x0, x1 = xs[ix.min()] - step, xs[ix.max()] + step
    y0, y1 = ys[iy.min()] - step, ys[iy.max()] + step
    pad = 0.05 * max(x1 - x0, y1 - y0)
    return (x0 - pad, x1 + pad, y0 - pad, y1 + pad)


def _grid_poses(
    robot: ParallelRobot, xs: np.ndarray, ys: np.ndarray, phi: float | None
) -> np.ndarray:
    gx, gy = np.meshgrid(xs, ys)
    cols = {"x": gx.ravel(), "y": gy.ravel()}
    if "phi" in robot.task_coordinates:
        cols["phi"] = np.full(gx.size, 0.0 if phi is None else phi)
    return np.column_stack([cols[c] for c in robot.task_coordinates])


def workspace(
    robot: ParallelRobot,
    phi: float | None = None,
    modes: object = None,
    *,
    resolution: int = 400,
    bounds: tuple[float, float, float, float] | None = None,
    dynamic: bool = False,
) -> WorkspaceMap:
    """The maps of ``robot`` at orientation ``phi`` in working mode ``modes``.

    Args:
        robot: The robot (its task must have ``x`` and ``y``).
        phi: Orientation [rad] for 3-DOF robots (default: the home pose's).
        modes: Working mode, as the kind's inverse kinematics takes it; for a
            robot from files, a start configuration ``q`` (nq,) (default: its
            home pose's, :func:`start_configuration`).
        resolution: Grid points per axis (8 to 4000).
        bounds: ``(x0, x1, y0, y1)`` [m]; default :func:`default_bounds`.
        dynamic: Also the effort map (``M_o`` per point: slower).
    """
    robot._need_task()
    if robot.task_coordinates[:2] != ("x", "y"):
        raise InvalidInputError(
            "robot", robot.name, "maps need task coordinates starting with x, y"
        )
    resolution = _resolution(resolution)
    if not isinstance(dynamic, (bool, np.bool_)):
        raise InvalidInputError("dynamic", dynamic, "expected True or False")
    has_phi = "phi" in robot.task_coordinates
    if has_phi:
        phi = float(_home(robot, modes)[2]) if phi is None else finite_number("phi", phi)
    elif phi is not None:
        raise InvalidInputError("phi", phi, f"{robot.name} has no orientation coordinate")
    if bounds is not None:
        _bounds(bounds)  # before the coarse pass
    b = _bounds(default_bounds(robot, phi, modes) if bounds is None else bounds)
    xs = np.linspace(b[0], b[1], resolution)
    ys = np.linspace(b[2], b[3], resolution)
    Xg = _grid_poses(robot, xs, ys, phi)
    Q = configurations(robot, Xg, modes, grid=(resolution, resolution))
    ok = np.isfinite(Q).all(axis=1)
    shape = (resolution, resolution)
    vals = measures(robot, Q[ok], dynamic=dynamic)
    full = {}
    for k, v in vals.items():
        a = np.full(Xg.shape[0], np.nan)
        a[ok] = v
        full[k] = a.reshape(shape)
    reach = ok.reshape(shape)
    home = _home(robot, modes)
    free, radius = _free_region(xs, ys, reach, full["parallel"], full["serial"], home)
    prismatic = all(robot.prismatic)
    return WorkspaceMap(
        robot=robot.name,
        x=xs,
        y=ys,
        phi=phi,
        modes=modes,
        reachable=reach,
        q=Q.reshape(resolution, resolution, robot.nq),
        parallel=full["parallel"],
        serial=full["serial"],
        condition=full["condition"],
        length=robot.characteristic_length,
        effort=full.get("effort"),
        home=home,
        free=free,
        free_radius=radius,
        effort_unit="N/(m/s^2)" if prismatic else "N m/(m/s^2)",
    )


def _home(robot: ParallelRobot, modes: object) -> np.ndarray:
    """The home pose; for a robot without one, the task pose of the start ``modes`` (nq,)."""
    try:
        return np.array(robot.home_pose, dtype=float)
    except InvalidInputError:
        return robot.task_pose(start_configuration(robot, modes))


def _resolution(resolution: object) -> int:
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)):
        raise InvalidInputError("resolution", resolution, "expected an integer, 8 to 4000")
    if resolution < 8 or resolution > 4000:
        raise InvalidInputError("resolution", resolution, "expected 8 <= resolution <= 4000")
    return int(resolution)


def _bounds(bounds: object) -> np.ndarray:
    b = _float_array("bounds", bounds)
    if b.shape != (4,) or not np.isfinite(b).all() or b[1] <= b[0] or b[3] <= b[2]:
        raise InvalidInputError(
            "bounds", bounds, "expected finite (x0, x1, y0, y1), x0 < x1, y0 < y1"
        )
    return b


def _free_region(
    xs: np.ndarray,
    ys: np.ndarray,
    reach: np.ndarray,
    par: np.ndarray,
    ser: np.ndarray,
    home: np.ndarray,
) -> tuple[np.ndarray, float]:
    """The connected set of reachable points with home's determinant signs, and its disc."""
    from scipy import ndimage

    j = int(np.abs(xs - home[0]).argmin())
    i = int(np.abs(ys - home[1]).argmin())
    inside = xs[0] <= home[0] <= xs[-1] and ys[0] <= home[1] <= ys[-1]
    if not inside or not reach[i, j]:
        return np.zeros_like(reach), 0.0
    sp, ss = np.sign(par[i, j]), np.sign(ser[i, j])
    with np.errstate(invalid="ignore"):
        cand = reach & (np.sign(par) == sp) & (np.sign(ser) == ss)
    labels, _ = ndimage.label(cand)
    free = labels == labels[i, j]
    gx, gy = np.meshgrid(xs, ys)
    d = np.hypot(gx - home[0], gy - home[1])
    outside = d[~free]
    edge = min(home[0] - xs[0], xs[-1] - home[0], home[1] - ys[0], ys[-1] - home[1])
    radius = float(min(outside.min() if outside.size else np.inf, edge))
    return free, radius


@dataclass(frozen=True)
class OrientationWorkspace:
    """Positions reachable over a range of orientations (3-DOF robots).

    Attributes:
        x: Grid axis (nx,) [m].
        y: Grid axis (ny,) [m].
        phis: The orientations sampled [rad].
        fraction: Share of the sampled orientations reachable at each point.
        total: Reachable at every sampled orientation (the total orientation
            workspace of the range).
        maximal: Reachable at some sampled orientation (the maximal workspace).
    """

    x: np.ndarray
    y: np.ndarray
    phis: np.ndarray
    fraction: np.ndarray
    total: np.ndarray
    maximal: np.ndarray


def orientation_workspace(
    robot: ParallelRobot,
    phi_range: tuple[float, float],
    modes: object = None,
    *,
    n_phi: int = 19,
    resolution: int = 200,
    bounds: tuple[float, float, float, float] | None = None,
) -> OrientationWorkspace:
    """Reachability over ``n_phi`` orientations in ``phi_range`` (inclusive) [rad].

    The constant-orientation workspace is :func:`workspace` at one ``phi``;
    this gives the *total orientation* workspace (positions reachable with
    every orientation of the range) and the *maximal* one (with some).

    Args:
        robot: The robot (3-DOF, with ``phi``).
        phi_range: ``(phi_min, phi_max)`` [rad], ``phi_min <= phi_max``.
        modes: Working mode, as :func:`workspace`.
        n_phi: Orientations sampled, >= 1.
        resolution: Grid points per axis (8 to 4000).
        bounds: ``(x0, x1, y0, y1)`` [m]; default the union of the
            :func:`default_bounds` of ``phi_min``, the middle and ``phi_max``.
    """
    if "phi" not in robot.task_coordinates:
        raise InvalidInputError("phi_range", phi_range, f"{robot.name} has no orientation")
    try:
        lo, hi = (finite_number("phi_range", v) for v in phi_range)
    except (TypeError, ValueError):
        raise InvalidInputError("phi_range", phi_range, "expected (phi_min, phi_max)") from None
    if hi < lo:
        raise InvalidInputError("phi_range", phi_range, "expected phi_min <= phi_max")
    if isinstance(n_phi, bool) or not isinstance(n_phi, (int, np.integer)) or n_phi < 1:
        raise InvalidInputError("n_phi", n_phi, "expected an integer >= 1")
    phis = np.linspace(lo, hi, int(n_phi))
    resolution = _resolution(resolution)
    if bounds is None:
        boxes = np.array([default_bounds(robot, p, modes) for p in (lo, 0.5 * (lo + hi), hi)])
        bounds = (boxes[:, 0].min(), boxes[:, 1].max(), boxes[:, 2].min(), boxes[:, 3].max())
    b = _bounds(bounds)
    xs = np.linspace(b[0], b[1], resolution)
    ys = np.linspace(b[2], b[3], resolution)
    count = np.zeros(resolution * resolution)
    for p in phis:
        Q = configurations(
            robot, _grid_poses(robot, xs, ys, float(p)), modes, grid=(resolution, resolution)
        )
        count += np.isfinite(Q).all(axis=1)
    shape = (resolution, resolution)
    frac = (count / len(phis)).reshape(shape)
    return OrientationWorkspace(xs, ys, phis, frac, frac >= 1.0, frac > 0.0)


# -- the check of a task path -------------------------------------------------------------------


@dataclass(frozen=True)
class PathCheck:
    """Margins to the singularities along a task path, and the assembly mode it stays in.

    Attributes:
        times: Sample times (N,) [s].
        X: Task poses (N, task_dim).
        reachable: Inverse kinematics has a solution in the working mode (N,).
        parallel: Parallel margin of :class:`planar_pm.SingularityMargins` (N,).
        serial: Serial margin (N,).
        assembly: The assembly label (N,) (:attr:`KinematicSolution.assembly_mode`:
            the parallel determinant's sign, the five-bar's own side); 0
            where unreachable or singular.
        start_mode: Index of the start among ``assembly_modes(q_a(t0))``
            (sorted), -1 if unreachable.
        n_assembly_modes: How many assembly modes the start's ``q_a`` has.
        threshold: Margin below which a sample is too near a singularity.
    """

    times: np.ndarray
    X: np.ndarray
    reachable: np.ndarray
    parallel: np.ndarray
    serial: np.ndarray
    assembly: np.ndarray
    start_mode: int
    n_assembly_modes: int
    threshold: float

    @property
    def stays_in_mode(self) -> bool:
        """Whether the assembly label is the same at every reachable sample."""
        a = self.assembly[self.reachable]
        return bool(a.size) and bool((a == a[0]).all())

    @property
    def ok(self) -> bool:
        """Reachable everywhere, both margins above the threshold, one assembly mode."""
        return (
            bool(self.reachable.all())
            and float(np.nanmin(self.parallel)) >= self.threshold
            and float(np.nanmin(self.serial)) >= self.threshold
            and self.stays_in_mode
        )

    def worst(self, which: str) -> tuple[float, float]:
        """``(smallest margin, its time)`` of ``"parallel"`` or ``"serial"``.

        Args:
            which: ``"parallel"`` or ``"serial"``.

        Returns:
            The smallest margin over the reachable samples and its time [s];
            NaN, NaN if no sample is reachable.
        """
        m = getattr(self, which)
        if not np.isfinite(m).any():
            return math.nan, math.nan
        k = int(np.nanargmin(m))
        return float(m[k]), float(self.times[k])

    def summary(self) -> str:
        """A few lines for a terminal."""
        n = len(self.times)
        lines = [f"path: {n} samples over {self.times[-1] - self.times[0]:.3g} s"]
        bad = np.flatnonzero(~self.reachable)
        if bad.size:
            lines.append(
                f"  unreachable at {bad.size} samples, first t = {self.times[bad[0]]:.4g} s"
            )
        for which in ("parallel", "serial"):
            m, t = self.worst(which)
            if math.isnan(m):
                lines.append(f"  {which} margin: no reachable sample")
                continue
            flag = "" if m >= self.threshold else f"  BELOW the threshold {self.threshold:g}"
            lines.append(f"  {which} margin: min {m:.4g} at t = {t:.4g} s{flag}")
        if self.start_mode >= 0:
            lines.append(
                f"  assembly mode: starts in {self.start_mode + 1} of {self.n_assembly_modes}"
                f" (label {int(self.assembly[self.reachable][0]):+d}), "
                + (
                    "stays in it"
                    if self.stays_in_mode
                    else "CHANGES (crosses a parallel singularity)"
                )
            )
        lines.append("  ok" if self.ok else "  NOT ok")
        return "\n".join(lines)


def check_path(
    robot: ParallelRobot,
    X: object,
    times: object = None,
    modes: object = None,
    *,
    threshold: float | None = None,
) -> PathCheck:
    """Check a task path (N, task_dim) sampled at ``times`` (default 0, 1, ...).

    A :class:`planar_pm.Trajectory` may be given with ``times`` (N,): it is
    sampled there. See :class:`planar_pm.PathCheck`.

    Args:
        robot: The robot (with a task frame).
        X: Task poses (N, task_dim) [m, rad] (one pose (task_dim,) is a
            path of one sample), or a :class:`planar_pm.Trajectory`.
        times: Sample times (N,) [s]; default ``0, 1, ...``; required with a
            trajectory.
        modes: Working mode of the kind's closed form, or a start
            configuration (nq,) (:func:`start_configuration`).
        threshold: Margin below which a sample is too near a singularity
            (default :data:`planar_pm.core.numerics.SINGULAR_THRESHOLD`).
    """
    robot._need_task()
    if hasattr(X, "position"):
        if times is None:
            raise InvalidInputError("times", None, "give the sample times of the trajectory")
        t = _float_array("times", times).reshape(-1)
        Xa = np.asarray(X.position(t), dtype=float).reshape(len(t), -1)
    else:
        try:
            Xa = np.array(X, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInputError("X", X, "expected task poses (N, task_dim)") from None
        if Xa.ndim == 1 and Xa.size == robot.task_dim:
            Xa = Xa[None, :]
        if Xa.ndim != 2:
            raise InvalidInputError("X", X, f"expected task poses (N, {robot.task_dim})")
        t = np.arange(len(Xa), dtype=float) if times is None else _float_array("times", times)
    if Xa.ndim != 2 or Xa.shape[1] != robot.task_dim or not len(Xa):
        raise InvalidInputError("X", X, f"expected task poses (N, {robot.task_dim})")
    if t.shape != (len(Xa),) or not np.isfinite(t).all() or not np.isfinite(Xa).all():
        raise InvalidInputError("times", times, f"expected {len(Xa)} finite times and poses")
    thr = SINGULAR_THRESHOLD if threshold is None else finite_number("threshold", threshold)
    Q = _path_configurations(robot, Xa, modes)
    ok = np.isfinite(Q).all(axis=1)
    par = np.full(len(Xa), np.nan)
    ser = np.full(len(Xa), np.nan)
    det = np.full(len(Xa), np.nan)
    if ok.any():
        det[ok], par[ok], ser[ok] = _path_margins(robot, Q[ok])
    return path_check_of(robot, t, Xa, Q, par, ser, det, thr)


def path_check_of(
    robot: ParallelRobot,
    t: np.ndarray,
    X: np.ndarray,
    Q: np.ndarray,
    par: np.ndarray,
    ser: np.ndarray,
    det: np.ndarray,
    threshold: float = SINGULAR_THRESHOLD,
) -> PathCheck:
    """The :class:`planar_pm.PathCheck` of samples whose configurations and margins are known.

    :func:`check_path` after its configurations and margins; a run's path
    check (:func:`planar_pm.simulate`) gives the compiled reference pass's
    (:class:`planar_pm.core.motion.PathSamples`): the assembly labels, and
    every assembly mode at the first sample in reach.

    Args:
        robot: The robot (with a task frame).
        t: Sample times (N,) [s].
        X: Task poses (N, task_dim).
        Q: Configurations (N, nq), NaN rows out of reach.
        par: Parallel margins (N,) (``G_u``'s inverse condition).
        ser: Serial margins (N,) (``[G; J_X]``'s).
        det: ``det G_u`` with unit columns (N,).
        threshold: Margin below which a sample is too near a singularity.
    """
    ok = np.isfinite(Q).all(axis=1)
    par = np.where(ok, par, np.nan)
    ser = np.where(ok, ser, np.nan)
    asm = np.zeros(len(X), dtype=int)
    start, count = -1, 0
    if ok.any():
        asm[ok] = robot._assembly_labels(Q[ok], det[ok])
        k0 = int(np.flatnonzero(ok)[0])
        sols = robot.assembly_modes(Q[k0][robot.active_index])
        count = len(sols)
        for k, s in enumerate(sols):
            if analysis._wrapped_gap(robot, s.q, Q[k0]) <= 1e-6:
                start = k
    return PathCheck(t, X, ok, par, ser, asm, start, count, threshold)


def _float_array(name: str, value: object) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "expected numbers") from None


def _path_configurations(robot: ParallelRobot, X: np.ndarray, modes: object) -> np.ndarray:
    """Configurations along a path: batched closed form, else Newton from the previous sample."""
    Q = robot._ik_batch(X, modes)
    if Q is not None:
        return Q
    out = np.full((len(X), robot.nq), np.nan)
    prev = start_configuration(robot, modes)
    for k, Xk in enumerate(X):
        try:
            q = robot.pose_configuration(Xk, q_guess=prev, check=False)
        except UnreachablePoseError:
            continue
        out[k] = prev = q
    return out
