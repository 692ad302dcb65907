r"""Batched planar kinematics of an open chain: N configurations in one numpy pass.

The analysis (:mod:`planar_pm.core.analysis`) evaluates a robot at every
point of a grid (a 400 x 400 map is 160 000 configurations). One Pinocchio
call per point costs 10-20 us of Python overhead, so a map would take
seconds before any work is done. A *planar* chain, every revolute axis along
the world normal and every prismatic axis in the plane, has a kinematics of
2-D rigid motions, which vectorises over the points:

.. math::

    T_j = T_{\lambda(j)}\, P_j\, M_j(q_j), \qquad
    J_{f,k} = \begin{cases}
        \omega_k \,(-(p_f - o_k)_y,\ (p_f - o_k)_x,\ 1) & k \text{ revolute} \\
        (R_k a_k,\ 0) & k \text{ prismatic}
    \end{cases}

for every joint ``k`` supporting frame ``f`` (``LOCAL_WORLD_ALIGNED`` rows
``x, y, yaw``; ``omega_k = +-1`` the axis' sign along the world normal,
``R_k`` the joint's 2-D rotation, possibly a reflection when a placement
turns the plane over). :class:`PlanarChain` builds these from the
``pin.Model`` itself (placements, motion subspaces), so any URDF that
passes :meth:`PlanarChain.of` is served, and the tests check it against
Pinocchio's frame placements and Jacobians point by point.

Loops: only ``3d`` loops (a revolute cut), whose kept closure rows are ``x``
and ``y`` of ``p_A - p_B``. A chain that is not planar gets ``None`` from
:meth:`PlanarChain.of`, a robot with a ``6d`` loop (or a kept ``z`` row) from
:func:`planar_pm.core.analysis.planar_chain`, and the analysis falls back to
one Pinocchio call per point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

_TOL = 1e-12


@dataclass(frozen=True)
class _Joint:
    parent: int  # index into the joint list (-1 for the universe)
    R0: np.ndarray  # (2, 2) rotation (or reflection) of the placement in the parent
    t0: np.ndarray  # (2,) translation of the placement
    revolute: bool
    sign: float  # revolute: +-1 about the local z; prismatic: unused
    axis: np.ndarray  # prismatic: (2,) local axis; revolute: zeros


class PlanarChain:
    """Frame placements and ``LOCAL_WORLD_ALIGNED`` Jacobians of a planar chain, batched.

    Build with :meth:`of` (``None`` if the model is not planar).

    Args:
        model: The open chain.
        joints (list): Its joints as planar data, one per joint in Pinocchio's
            order (private records, made by :meth:`of`).
    """

    def __init__(self, model: pin.Model, joints: list[_Joint]) -> None:
        self.model = model
        self.nv = model.nv
        self._joints = joints
        self._vidx = [model.joints[j].idx_v for j in range(1, model.njoints)]
        #: for each joint (list index), the list indices of its supporting joints
        self._support = [
            [k - 1 for k in model.supports[j] if k > 0] for j in range(1, model.njoints)
        ]

    @classmethod
    def of(cls, model: pin.Model) -> PlanarChain | None:
        """The planar chain of ``model``, or ``None`` if some joint or placement is not planar.

        Args:
            model: Pinocchio model of the open chain; planar when every joint
                has one coordinate (revolute about the normal, or prismatic in
                the plane) and every joint and frame placement keeps the plane.
        """
        joints, _ = cls._planar_joints(model)
        return None if joints is None else cls(model, joints)

    @staticmethod
    def not_planar(model: pin.Model) -> str | None:
        """Why ``model`` is not a planar chain, in words (the first joint or frame), else ``None``.

        Args:
            model: Pinocchio model of the open chain.
        """
        return PlanarChain._planar_joints(model)[1]

    @staticmethod
    def _planar_joints(model: pin.Model) -> tuple[list[_Joint] | None, str | None]:
        """:meth:`of`'s joints, or ``None`` and the first reason the chain is not planar."""
        joints = []
        q0 = np.zeros(model.nq)
        for j in range(1, model.njoints):
            jm, name = model.joints[j], model.names[j]
            if jm.nq != 1 or jm.nv != 1:
                return None, f"joint {name} has {jm.nq} coordinates"
            R0, t0 = _planar_placement(model.jointPlacements[j])
            if R0 is None:
                return None, f"joint {name}'s placement tilts the plane (its origin's rpy)"
            jd = jm.createData()
            jm.calc(jd, q0)
            S = np.asarray(jd.S).reshape(6)
            lin, ang = S[:3], S[3:]
            axis = "(" + ", ".join(f"{x:.3g}" for x in (ang if np.any(ang) else lin)) + ")"
            if np.allclose(lin, 0.0, atol=_TOL) and np.allclose(ang[:2], 0.0, atol=_TOL):
                if abs(abs(ang[2]) - 1.0) > _TOL:
                    return None, f"revolute joint {name}'s axis {axis} is not a unit z"
                joints.append(
                    _Joint(model.parents[j] - 1, R0, t0, True, float(np.sign(ang[2])), np.zeros(2))
                )
            elif np.allclose(ang, 0.0, atol=_TOL) and abs(lin[2]) <= _TOL:
                if abs(np.hypot(lin[0], lin[1]) - 1.0) > 1e-9:
                    return None, f"prismatic joint {name}'s axis {axis} is not a unit vector"
                joints.append(_Joint(model.parents[j] - 1, R0, t0, False, 0.0, lin[:2].copy()))
            elif np.allclose(lin, 0.0, atol=_TOL):
                return None, f"revolute joint {name}'s axis {axis} is not along z"
            else:
                return None, f"prismatic joint {name}'s axis {axis} leaves the xy plane"
        for f in model.frames:
            if _planar_placement(f.placement)[0] is None:
                return None, f"frame {f.name}'s placement tilts the plane"
        return joints, None

    # -- batched forward kinematics -------------------------------------------------

    def joint_placements(self, Q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """World 2-D placements of every joint: rotations (N, 2, 2) and origins (N, 2).

        Args:
            Q: Configurations (N, nq), Pinocchio order.
        """
        N = Q.shape[0]
        Rs: list[np.ndarray] = []
        ts: list[np.ndarray] = []
        for jl, jt in enumerate(self._joints):
            if jt.parent < 0:
                Rp = np.broadcast_to(jt.R0, (N, 2, 2))
                tp = np.broadcast_to(jt.t0, (N, 2))
            else:
                Rpar, tpar = Rs[jt.parent], ts[jt.parent]
                Rp = Rpar @ jt.R0
                tp = tpar + Rpar @ jt.t0
            qj = Q[:, self._vidx[jl]]
            if jt.revolute:
                c, s = np.cos(qj), jt.sign * np.sin(qj)
                R = np.empty((N, 2, 2))
                R[:, :, 0] = Rp[:, :, 0] * c[:, None] + Rp[:, :, 1] * s[:, None]
                R[:, :, 1] = Rp[:, :, 1] * c[:, None] - Rp[:, :, 0] * s[:, None]
                t = np.array(tp, copy=True)
            else:
                R = np.array(Rp, copy=True)
                t = tp + (Rp @ jt.axis) * qj[:, None]
            Rs.append(R)
            ts.append(t)
        return Rs, ts

    def frames(
        self, Q: np.ndarray, frame_ids: list[int], placements: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Origins (N, k, 2) [m] and yaw angles (N, k) [rad] of frames (ids of ``model.frames``).

        Args:
            Q: Configurations (N, nq), Pinocchio order [rad or m].
            frame_ids: The ``k`` frame ids.
            placements: The joint placements of ``Q`` if already computed
                (:meth:`joint_placements`), else ``None``.
        """
        Rs, ts = self.joint_placements(Q) if placements is None else placements
        N = Q.shape[0]
        pos = np.empty((N, len(frame_ids), 2))
        yaw = np.empty((N, len(frame_ids)))
        for i, fid in enumerate(frame_ids):
            fr = self.model.frames[fid]
            Rf, tf = _planar_placement(fr.placement)
            assert Rf is not None  # checked by of()
            jl = fr.parentJoint - 1
            if jl < 0:
                pos[:, i] = tf
                yaw[:, i] = np.arctan2(Rf[1, 0], Rf[0, 0])
                continue
            R = Rs[jl] @ Rf
            pos[:, i] = ts[jl] + Rs[jl] @ tf
            yaw[:, i] = np.arctan2(R[:, 1, 0], R[:, 0, 0])
        return pos, yaw

    def jacobians(
        self, Q: np.ndarray, frame_ids: list[int], placements: tuple | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Frame origins, yaws and Jacobians (N, k, 3, nv), rows ``x, y, yaw`` (LWA).

        Args:
            Q: Configurations (N, nq), Pinocchio order [rad or m].
            frame_ids: The ``k`` frame ids (of ``model.frames``).
            placements: The joint placements of ``Q`` if already computed
                (:meth:`joint_placements`), else ``None``.

        Returns:
            The origins (N, k, 2) [m], the yaws (N, k) [rad] and the
            ``LOCAL_WORLD_ALIGNED`` Jacobians (N, k, 3, nv) of the frames.
        """
        pl = self.joint_placements(Q) if placements is None else placements
        Rs, ts = pl
        pos, yaw = self.frames(Q, frame_ids, pl)
        N = Q.shape[0]
        J = np.zeros((N, len(frame_ids), 3, self.nv))
        for i, fid in enumerate(frame_ids):
            jl = self.model.frames[fid].parentJoint - 1
            if jl < 0:
                continue
            p = pos[:, i]
            for k in self._support[jl]:
                jt, col = self._joints[k], self._vidx[k]
                Rk = Rs[k]
                if jt.revolute:
                    w = jt.sign * (Rk[:, 0, 0] * Rk[:, 1, 1] - Rk[:, 0, 1] * Rk[:, 1, 0])
                    d = p - ts[k]
                    J[:, i, 0, col] = -w * d[:, 1]
                    J[:, i, 1, col] = w * d[:, 0]
                    J[:, i, 2, col] = w
                else:
                    J[:, i, :2, col] = Rk @ jt.axis
        return pos, yaw, J

    def mass_matrix(self, Q: np.ndarray) -> np.ndarray:
        """Joint-space inertia (N, nv, nv): ``sum_b m_b J_cb^T J_cb + I_zz,b J_wb^T J_wb``.

        For planar motion the kinetic energy of a body is that of its mass at
        the centre of mass plus its inertia about the plane normal, so this
        is the matrix Pinocchio's CRBA gives (the tests compare them).

        Args:
            Q: Configurations (N, nq), Pinocchio order [rad or m].
        """
        Rs, ts = self.joint_placements(Q)
        N = Q.shape[0]
        M = np.zeros((N, self.nv, self.nv))
        for jl in range(len(self._joints)):
            inertia = self.model.inertias[jl + 1]
            m = float(inertia.mass)
            izz = float(np.asarray(inertia.inertia)[2, 2])
            if m == 0.0 and izz == 0.0:
                continue
            c = ts[jl] + Rs[jl] @ np.asarray(inertia.lever)[:2]
            cols = [self._vidx[k] for k in self._support[jl]]
            Jl = np.zeros((N, 2, len(cols)))
            Jw = np.zeros((N, len(cols)))
            for n, k in enumerate(self._support[jl]):
                jt, Rk = self._joints[k], Rs[k]
                if jt.revolute:
                    w = jt.sign * (Rk[:, 0, 0] * Rk[:, 1, 1] - Rk[:, 0, 1] * Rk[:, 1, 0])
                    d = c - ts[k]
                    Jl[:, 0, n], Jl[:, 1, n], Jw[:, n] = -w * d[:, 1], w * d[:, 0], w
                else:
                    Jl[:, :, n] = Rk @ jt.axis
            blk = m * np.einsum("nki,nkj->nij", Jl, Jl) + izz * Jw[:, :, None] * Jw[:, None, :]
            ix = np.ix_(cols, cols)
            M[:, ix[0], ix[1]] += blk
        return M


def _planar_placement(M: pin.SE3) -> tuple[np.ndarray | None, np.ndarray]:
    """The 2-D part ``(R, t)`` of a placement that keeps the plane, else ``(None, t)``."""
    R = np.asarray(M.rotation)
    t = np.asarray(M.translation)[:2].copy()
    if abs(abs(R[2, 2]) - 1.0) > _TOL or np.abs(R[2, :2]).max() > _TOL:
        return None, t
    return R[:2, :2].copy(), t
