r"""Loop closure from Pinocchio frames: residual, constraint Jacobian, drift, W.

Each declared loop joins two frames ``A`` and ``B`` of the open chain. A
``3d`` loop (a revolute cut) asks their origins to coincide,
``phi = p_A - p_B = 0`` (world frame), a ``6d`` loop (a cut through a rigid
body) the whole frames, ``phi = log6(oM_A^{-1} oM_B) = 0``. Their Jacobians
come from Pinocchio frame Jacobians:

* 3d: ``G = J_A[:3] - J_B[:3]`` (``LOCAL_WORLD_ALIGNED``), drift ``Gdot v`` =
  difference of the frames' classical accelerations;
* 6d: ``G = Jlog6(M_AB) (J_B - Ad(M_BA) J_A)`` (``LOCAL``), drift on the
  constraint manifold = ``a_B - Ad(M_BA) a_A`` (spatial accelerations, LOCAL).

A planar loop written as a 3-D or 6-D constraint has rows that vanish
identically (z; roll, pitch). The rows kept are chosen once per robot by a
rank-revealing QR with column pivoting of ``G^T`` at random configurations
(:func:`independent_rows`); forward kinematics checks the full residual, all
rows, at every solve. With the coordinates split into actuated ``q_a`` and
dependent ``u``,

.. math::

    G_u \dot u = -G_a \dot q_a \;\Rightarrow\;
    W = \begin{bmatrix} I \\ -G_u^{-1} G_a \end{bmatrix},\qquad
    \dot W = \begin{bmatrix} 0 \\ -G_u^{-1} \dot G W \end{bmatrix}

(the paper's eq. 19 for the 3-RRR, generic here). ``G_u`` is square (the
mobility equals the number of actuated joints) and factorised once per
configuration by LAPACK ``dgetrf``; all solves reuse the factors.

Everything here works in Pinocchio's coordinate order, on a ``pin.Data``
the caller owns (no state of its own beyond read-only indices).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack, qr

from planar_pm.errors import SingularConfigurationError

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOCAL = pin.ReferenceFrame.LOCAL
_getrf = lapack.dgetrf
_getrs = lapack.dgetrs

#: Smallest ``|U_kk| / max |U_kk|`` of the LU factors of ``G_u`` accepted; below
#: it the robot is (numerically) at a parallel singularity, where ``W`` does
#: not exist.
LU_PIVOT_RATIO = 1e-10
#: Relative size of a pivot of the rank-revealing QR below which a row is
#: redundant.
RANK_TOL = 1e-9


@dataclass(frozen=True)
class LoopFrames:
    """A loop resolved against the model: frame ids and the rows it keeps.

    Attributes:
        a: Frame id (in ``model.frames``) of the loop's first frame.
        b: Frame id of its second frame.
        type: ``"3d"`` or ``"6d"``.
        rows: Rows of this loop's constraint that are kept (in 0..2 or 0..5).
    """

    a: int
    b: int
    type: str
    rows: tuple[int, ...]


def full_jacobian(model: pin.Model, data: pin.Data, loops: list[LoopFrames]) -> np.ndarray:
    """All rows (3 per 3d loop, 6 per 6d loop) of the constraint Jacobian (rows, nv).

    Needs ``computeJointJacobians`` and ``updateFramePlacements`` done on ``data``.

    Args:
        model: Pinocchio model of the open chain.
        data: Its ``pin.Data``.
        loops: The loops resolved against the model (:class:`LoopFrames`).
    """
    blocks = []
    for lf in loops:
        if lf.type == "3d":
            Ja = pin.getFrameJacobian(model, data, lf.a, _LWA)[:3]
            Jb = pin.getFrameJacobian(model, data, lf.b, _LWA)[:3]
            blocks.append(Ja - Jb)
        else:
            blocks.append(_jacobian_6d(model, data, lf))
    return np.vstack(blocks) if blocks else np.zeros((0, model.nv))


def _jacobian_6d(model: pin.Model, data: pin.Data, lf: LoopFrames) -> np.ndarray:
    oMa, oMb = data.oMf[lf.a], data.oMf[lf.b]
    M_ab = oMa.actInv(oMb)
    Ja = pin.getFrameJacobian(model, data, lf.a, _LOCAL)
    Jb = pin.getFrameJacobian(model, data, lf.b, _LOCAL)
    return pin.Jlog6(M_ab) @ (Jb - M_ab.inverse().toActionMatrix() @ Ja)


def full_residual(data: pin.Data, loops: list[LoopFrames]) -> np.ndarray:
    """All rows of the closure residual [m, rad]; needs frame placements on ``data``.

    Args:
        data: The model's ``pin.Data``.
        loops: The loops resolved against the model (:class:`LoopFrames`).
    """
    out = []
    for lf in loops:
        oMa, oMb = data.oMf[lf.a], data.oMf[lf.b]
        if lf.type == "3d":
            out.append(oMa.translation - oMb.translation)
        else:
            out.append(pin.log6(oMa.actInv(oMb)).vector)
    return np.concatenate(out) if out else np.zeros(0)


def dependent_rank(
    model: pin.Model,
    loops: list[LoopFrames],
    rows: list[tuple[int, ...]],
    dependent: np.ndarray,
    seed: int = 0,
    samples: int = 4,
) -> tuple[int, list[int]]:
    """The largest rank of ``G_u`` (kept rows, dependent columns) at random configurations.

    Args:
        model: Pinocchio model of the open chain.
        loops: The loops resolved against the model (:class:`LoopFrames`).
        rows: The rows each loop keeps (from :func:`independent_rows`).
        dependent: The dependent ``v`` indices (the columns of ``G_u``).
        seed: Seed of the random configurations (uniform in ``[-1, 1]`` per
            coordinate).
        samples: Number of random configurations.

    Returns:
        The rank, and the list of the dependent ``v`` indices whose column
        of ``G`` vanished at every sample (joints in no loop), as a pair.
    """
    data = model.createData()
    rng = np.random.default_rng(seed)
    best, zero = 0, np.ones(len(dependent), dtype=bool)
    keep = []
    start = 0
    for lf, r in zip(loops, rows):
        keep += [start + k for k in r]
        start += 3 if lf.type == "3d" else 6
    for _ in range(samples):
        q = rng.uniform(-1.0, 1.0, model.nq)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        G = full_jacobian(model, data, loops)[keep][:, dependent]
        if G.size:
            zero &= ~(np.abs(G) > 0).any(axis=0)
            best = max(best, int(np.linalg.matrix_rank(G, tol=RANK_TOL * np.abs(G).max())))
    return best, [int(dependent[k]) for k in np.flatnonzero(zero)]


def independent_rows(
    model: pin.Model, loops: list[LoopFrames], seed: int = 0, samples: int = 4
) -> tuple[list[tuple[int, ...]], int]:
    """Rows of each loop to keep, and the rank, by QR with column pivoting of ``G^T``.

    ``G`` (all rows) is evaluated at ``samples`` random configurations
    (uniform in ``[-1, 1]`` per coordinate, seeded); the rank is the largest
    found, and the rows are those QR pivots first at the configuration that
    reaches it. Rows of a planar loop that vanish identically are never
    chosen. This is right for planar mechanisms, whose constraint rank off
    the closure manifold is the one on it; a spatial mechanism whose rank
    drops on the manifold (a spherical linkage) is beyond this toolkit.

    Args:
        model: Pinocchio model of the open chain.
        loops: The loops resolved against the model (:class:`LoopFrames`;
            their ``rows`` are not read).
        seed: Seed of the random configurations.
        samples: Number of random configurations.

    Returns:
        The rows each loop keeps (a tuple of row indices per loop) and the
        rank, as a pair.
    """
    data = model.createData()
    rng = np.random.default_rng(seed)
    best: tuple[int, np.ndarray] | None = None
    for _ in range(samples):
        q = rng.uniform(-1.0, 1.0, model.nq)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        G = full_jacobian(model, data, loops)
        if G.shape[0] == 0:
            return [() for _ in loops], 0
        _, R, piv = qr(G.T, pivoting=True, mode="economic")
        d = np.abs(np.diag(R))
        rank = int((d > RANK_TOL * max(d[0], 1e-300)).sum()) if d.size else 0
        if best is None or rank > best[0]:
            best = (rank, np.sort(piv[:rank]))
    assert best is not None
    rank, keep = best
    rows: list[tuple[int, ...]] = []
    start = 0
    for lf in loops:
        n = 3 if lf.type == "3d" else 6
        rows.append(tuple(int(k - start) for k in keep if start <= k < start + n))
        start += n
    return rows, rank


class Closure:
    """Residual, Jacobian and drift of the independent closure rows.

    The ``data`` argument of every method is a ``pin.Data`` of ``model`` (the
    ``pin`` of a :class:`planar_pm.RobotData`), on which the method runs
    Pinocchio's algorithms.

    Args:
        model: Pinocchio model of the open chain.
        loops: The loops with the rows to keep (:func:`independent_rows`).
        active: Pinocchio ``v`` indices of the actuated joints, in ``q_a`` order.
        dependent: The other ``v`` indices, ascending.
    """

    def __init__(
        self,
        model: pin.Model,
        loops: list[LoopFrames],
        active: np.ndarray,
        dependent: np.ndarray,
    ) -> None:
        self.model = model
        self.loops = list(loops)
        self.active = np.array(active, dtype=int)
        self.dependent = np.array(dependent, dtype=int)
        self.rank = sum(len(lf.rows) for lf in loops)
        self.n_rows = sum(3 if lf.type == "3d" else 6 for lf in loops)
        #: Per loop (loop, first row, end row, row slice or index list) into the
        #: independent rows; loops that keep no row are left out.
        self._plan = []
        k = 0
        for lf in self.loops:
            r = lf.rows
            if not r:
                continue
            contiguous = list(r) == list(range(r[0], r[0] + len(r)))
            sel: slice | list[int] = slice(r[0], r[-1] + 1) if contiguous else list(r)
            self._plan.append((lf, k, k + len(r), sel))
            k += len(r)
        #: The same for the 3d loops, as plain tuples (the hot path).
        self._plan3 = [
            (lf.a, lf.b, i0, i1, sel) for lf, i0, i1, sel in self._plan if lf.type == "3d"
        ]
        self._plan6 = [(lf, i0, i1, sel) for lf, i0, i1, sel in self._plan if lf.type == "6d"]
        self._zero = np.zeros(model.nv)

    def jacobian(self, data: pin.Data, q: np.ndarray) -> np.ndarray:
        """``G`` (rank, nv): the independent rows, at ``q``.

        Runs ``computeJointJacobians`` (which also places the joints) and,
        with a 6d loop, ``updateFramePlacements`` on ``data``.

        Args:
            data: The model's ``pin.Data``.
            q: Full configuration (nq,), Pinocchio order [rad or m].
        """
        model = self.model
        pin.computeJointJacobians(model, data, q)
        G = np.empty((self.rank, model.nv))
        jac = pin.getFrameJacobian
        for a, b, i0, i1, sel in self._plan3:
            np.subtract(
                jac(model, data, a, _LWA)[sel], jac(model, data, b, _LWA)[sel], out=G[i0:i1]
            )
        if self._plan6:
            pin.updateFramePlacements(model, data)
            for lf, i0, i1, sel in self._plan6:
                G[i0:i1] = _jacobian_6d(model, data, lf)[sel]
        return G

    def drift(
        self, data: pin.Data, q: np.ndarray, v: np.ndarray, a: np.ndarray | None = None
    ) -> np.ndarray:
        """``G a + Gdot v`` (rank,): closure accelerations (``a = None``: the drift).

        Exact for 3d loops everywhere, for 6d loops on the constraint manifold
        (``v`` consistent with the closure), where it is used.

        Args:
            data: The model's ``pin.Data``.
            q: Full configuration (nq,), Pinocchio order [rad or m].
            v: Full velocity (nv,) [rad/s or m/s].
            a: Full acceleration (nv,) [rad/s^2 or m/s^2], or ``None`` (zero).
        """
        model = self.model
        pin.forwardKinematics(model, data, q, v, self._zero if a is None else a)
        out = np.empty(self.rank)
        acc = pin.getFrameClassicalAcceleration
        for fa, fb, i0, i1, sel in self._plan3:
            out[i0:i1] = (acc(model, data, fa, _LWA).linear - acc(model, data, fb, _LWA).linear)[
                sel
            ]
        if self._plan6:
            pin.updateFramePlacements(model, data)
            for lf, i0, i1, sel in self._plan6:
                M_ab = data.oMf[lf.a].actInv(data.oMf[lf.b])
                aa = pin.getFrameAcceleration(model, data, lf.a, _LOCAL)
                ab = pin.getFrameAcceleration(model, data, lf.b, _LOCAL)
                out[i0:i1] = (ab - M_ab.actInv(aa)).vector[sel]
        return out

    def residual(self, data: pin.Data, q: np.ndarray) -> np.ndarray:
        """All rows of the closure residual (nothing removed) at ``q`` [m, rad].

        Args:
            data: The model's ``pin.Data`` (its frame placements are updated).
            q: Full configuration (nq,), Pinocchio order [rad or m].
        """
        pin.framesForwardKinematics(self.model, data, q)
        return full_residual(data, self.loops)

    def residual_from_data(self, data: pin.Data) -> np.ndarray:
        """All rows of the closure residual [m, rad]; needs frame placements on ``data``.

        Args:
            data: The model's ``pin.Data``, its frame placements up to date.
        """
        return full_residual(data, self.loops)

    def jacobian_rate_times(
        self, data: pin.Data, q: np.ndarray, v: np.ndarray, W: np.ndarray
    ) -> np.ndarray:
        """``Gdot W`` (rank, k) along ``v``, for ``W`` whose columns satisfy ``G w = 0``.

        3d loops only: from Pinocchio's frame Jacobian time variations. With a
        6d loop: by polarisation of the drift, which is the quadratic form
        ``H(v, v)`` of the constraint's Hessian: ``Gdot(v) w = H(v, w) =
        (drift(v + w) - drift(v - w)) / 4``, exact for ``v``, ``w`` tangent to the
        constraint manifold.

        Args:
            data: The model's ``pin.Data``.
            q: Full configuration (nq,), Pinocchio order [rad or m].
            v: Full velocity (nv,) [rad/s or m/s], tangent to the manifold.
            W: Matrix (nv, k) whose columns ``w`` satisfy ``G w = 0``.
        """
        model = self.model
        if all(lf.type == "3d" for lf in self.loops):
            pin.computeJointJacobiansTimeVariation(model, data, q, v)
            out = np.empty((self.rank, model.nv))
            for fa, fb, i0, i1, sel in self._plan3:
                da = pin.getFrameJacobianTimeVariation(model, data, fa, _LWA)
                db = pin.getFrameJacobianTimeVariation(model, data, fb, _LWA)
                np.subtract(da[sel], db[sel], out=out[i0:i1])
            return out @ W
        cols = [0.25 * (self.drift(data, q, v + w) - self.drift(data, q, v - w)) for w in W.T]
        return np.column_stack(cols) if cols else np.zeros((self.rank, 0))

    def selected_residual(self, data: pin.Data) -> np.ndarray:
        """The independent rows (rank,) of the residual [m, rad], from the frame placements.

        Args:
            data: The model's ``pin.Data``, its frame placements up to date.
        """
        out = np.empty(self.rank)
        oMf = data.oMf
        for fa, fb, i0, i1, sel in self._plan3:
            out[i0:i1] = (oMf[fa].translation - oMf[fb].translation)[sel]
        for lf, i0, i1, sel in self._plan6:
            out[i0:i1] = pin.log6(oMf[lf.a].actInv(oMf[lf.b])).vector[sel]
        return out

    def factor(self, G: np.ndarray) -> Factor:
        """LU factors of ``G_u`` (and ``G_a`` kept beside them).

        Args:
            G: The independent closure rows (rank, nv) at a configuration
                (:meth:`jacobian`).

        Raises:
            SingularConfigurationError: At a parallel singularity (a pivot
                ratio below :data:`LU_PIVOT_RATIO`).
        """
        lu, piv, info = _getrf(G.take(self.dependent, axis=1), overwrite_a=1)
        d = [abs(x) for x in lu.diagonal().tolist()]
        top = max(d) if d else 1.0
        ratio = min(d) / top if d and top > 0.0 else (1.0 if not d else 0.0)
        if info != 0 or ratio < LU_PIVOT_RATIO:
            raise SingularConfigurationError("parallel", ratio, LU_PIVOT_RATIO)
        return Factor(lu, piv, G.take(self.active, axis=1))


class Factor:
    """``G_u = P L U`` and ``G_a`` at one configuration, with the solves on them.

    Made by :meth:`Closure.factor`.

    Args:
        lu: LAPACK ``dgetrf``'s packed ``L`` and ``U`` of ``G_u`` (n_u, n_u).
        piv: Its pivot indices (n_u,).
        Ga: The actuated columns ``G_a`` (n_u, n_a).
    """

    __slots__ = ("lu", "piv", "Ga")

    def __init__(self, lu: np.ndarray, piv: np.ndarray, Ga: np.ndarray) -> None:
        self.lu, self.piv, self.Ga = lu, piv, Ga

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``G_u^-1 rhs`` for rhs (n_u,) or (n_u, k).

        A matrix is solved column by column: OpenBLAS's ``dgetrs`` with
        several right-hand sides splits them over threads whatever their
        size, which on a loaded machine costs far more than one call per
        column (measurements in ``benchmarks/README.md``).

        Args:
            rhs: Right-hand side (n_u,) or (n_u, k).
        """
        if rhs.shape[0] == 0:
            return rhs.copy()
        if rhs.ndim == 1:
            return _getrs(self.lu, self.piv, rhs)[0]
        out = np.empty(rhs.shape)
        for j in range(rhs.shape[1]):
            out[:, j] = _getrs(self.lu, self.piv, rhs[:, j])[0]
        return out

    def solve_transposed(self, rhs: np.ndarray) -> np.ndarray:
        """``G_u^-T rhs`` for rhs (n_u,).

        Args:
            rhs: Right-hand side (n_u,).
        """
        if rhs.shape[0] == 0:
            return rhs.copy()
        return _getrs(self.lu, self.piv, rhs, trans=1)[0]

    def dependent_velocity(self, qd_a: np.ndarray) -> np.ndarray:
        """``u_dot = -G_u^-1 G_a qd_a`` (n_u,), the dependent rates [rad/s or m/s].

        Args:
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
        """
        return self.solve(-(self.Ga @ qd_a))

    def W_dependent(self) -> np.ndarray:
        """Lower block of ``W``: ``-G_u^-1 G_a`` (n_u, n_a)."""
        return self.solve(-self.Ga)
