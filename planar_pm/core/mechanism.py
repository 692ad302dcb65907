"""A loop declaration on an open chain, checked: indices, closure rows, task frame, joint kinds.

:class:`Mechanism` is what :class:`planar_pm.ParallelRobot` is built on:
the checks of a model against its declaration (every joint one coordinate,
the declared joints and frames present, the mobility equal to the number of
actuated joints, the actuated joints driving the others) and what they
find (the actuated and dependent indices, the independent closure rows,
the task frame's rows, the home configuration, which joints are revolute
or prismatic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planar_pm.core.closure import Closure, LoopFrames, dependent_rank, independent_rows
from planar_pm.core.loops import LoopDeclaration
from planar_pm.core.planar import PlanarChain
from planar_pm.errors import MechanismError

#: The row of each task coordinate in a frame's LOCAL_WORLD_ALIGNED Jacobian.
TASK_ROW = {"x": 0, "y": 1, "phi": 5}


@dataclass(frozen=True, eq=False)
class Mechanism:
    """The checked structure of a closed chain (:meth:`of` builds one).

    Attributes:
        n_active: Number of actuated joints.
        active_joints: Their names, in ``q_a`` order.
        active_index: Their Pinocchio ``v`` (and ``q``) indices (read-only).
        dependent_index: The other indices, ascending (read-only).
        mobility: ``nv`` minus the rank of the closure rows.
        loop_frames: Per loop its frames, type and kept rows.
        closure: The :class:`planar_pm.core.closure.Closure` (independent rows).
        task_coordinates: The task's coordinate names (empty without a task).
        task_dim: Their number.
        task_id: The task frame's id, or ``None``.
        task_rows: The task coordinates' rows in a frame Jacobian.
        home_q: The declaration's home configuration (zero elsewhere).
        prismatic: Per actuated joint, whether it is prismatic.
        revolute_indices: The ``q`` indices of the revolute joints.
    """

    n_active: int
    active_joints: tuple[str, ...]
    active_index: np.ndarray
    dependent_index: np.ndarray
    mobility: int
    loop_frames: list[LoopFrames]
    closure: Closure
    task_coordinates: tuple[str, ...]
    task_dim: int
    task_id: int | None
    task_rows: list[int]
    home_q: np.ndarray
    prismatic: tuple[bool, ...]
    revolute_indices: list[int]

    @classmethod
    def of(cls, model: pin.Model, loops: LoopDeclaration) -> Mechanism:
        """Check ``model`` against ``loops`` and find its structure.

        Sets the model's gravity from ``loops.gravity`` when it is given.

        Args:
            model: Pinocchio model of the equivalent open chain.
            loops: The loop declaration.

        Raises:
            MechanismError: A declared frame or joint is missing, a joint has
                more than one coordinate, the mobility differs from the number
                of actuated joints, or the actuated joints cannot drive the
                chain.
        """
        src = loops.source
        if loops.gravity is not None:
            model.gravity = pin.Motion(np.array(loops.gravity), np.zeros(3))
        joints = list(model.names)[1:]
        for jid in range(1, model.njoints):
            j = model.joints[jid]
            if j.nq != 1 or j.nv != 1:
                raise MechanismError(
                    src,
                    f"joint {model.names[jid]!r} has nq = {j.nq}, nv = {j.nv} ({j.shortname()}); "
                    "every joint must have one coordinate ('revolute' or 'prismatic', not "
                    "'continuous', 'planar' or 'floating')",
                )
        missing = [n for n in loops.actuated if not model.existJointName(n)]
        if missing:
            raise MechanismError(src, "name_mot: joints not in the model", missing, joints)
        frames = [f.name for f in model.frames]
        needed = [f for loop in loops.loops for f in (loop.frame_a, loop.frame_b)]
        if loops.task_frame is not None:
            needed.append(loops.task_frame)
        missing = [f for f in dict.fromkeys(needed) if not model.existFrame(f)]
        if missing:
            raise MechanismError(src, "frames not in the model", missing, frames)
        n_active = len(loops.actuated)
        active_joints = tuple(loops.actuated)
        ia = [model.joints[model.getJointId(n)].idx_v for n in loops.actuated]
        active_index = np.array(ia, dtype=int)
        dependent_index = np.array([k for k in range(model.nv) if k not in set(ia)], dtype=int)
        for arr in (active_index, dependent_index):
            arr.setflags(write=False)
        loop_frames = [
            LoopFrames(model.getFrameId(lp.frame_a), model.getFrameId(lp.frame_b), lp.type, ())
            for lp in loops.loops
        ]
        for i, (lp, lf) in enumerate(zip(loops.loops, loop_frames), start=1):
            body = model.frames[lf.a].parentJoint
            if body == model.frames[lf.b].parentJoint:
                raise MechanismError(
                    src,
                    f"closed_loop {i} ({lp.frame_a}, {lp.frame_b}): both frames are on one "
                    f"body (joint {model.names[body]}'s, fixed joints merged): a cut joins "
                    "two bodies",
                )

        def hint() -> str:
            """Why the chain is not planar, for an error (computed only then)."""
            off = PlanarChain.not_planar(model)
            if off is None:
                return ""
            return (
                f" (and the URDF's chain is not planar: {off}; the core expects revolute axes "
                "along z and prismatic axes in the xy plane)"
            )

        rows, rank = independent_rows(model, loop_frames)
        mobility = model.nv - rank
        if mobility != n_active:
            raise MechanismError(
                src,
                f"the closed chain has {mobility} degrees of freedom (nv = {model.nv} "
                f"minus {rank} independent closure rows of {len(loops.loops)} loops) but "
                f"{n_active} actuated joints ({', '.join(loops.actuated)}); rank at random "
                "configurations, right for planar mechanisms: "
                + (
                    "declare more actuated joints or close more loops"
                    if mobility > n_active
                    else "declare fewer actuated joints, or check the loops (one too many?)"
                )
                + hint(),
                mobility=mobility,
                n_actuated=n_active,
            )
        rank_u, loose = dependent_rank(model, loop_frames, rows, dependent_index)
        if rank_u < len(dependent_index):
            vidx = {model.joints[j].idx_v: model.names[j] for j in range(1, model.njoints)}
            if loose:
                why = "joints in no loop and not actuated: " + ", ".join(vidx[k] for k in loose)
            else:
                why = "the actuated joints do not determine the others (G_u is singular everywhere)"
            raise MechanismError(
                src,
                f"the actuated joints ({', '.join(loops.actuated)}) cannot drive this chain: "
                f"{why}{hint()}",
            )
        loop_frames_kept = [LoopFrames(lf.a, lf.b, lf.type, r) for lf, r in zip(loop_frames, rows)]
        closure = Closure(model, loop_frames_kept, active_index, dependent_index)
        task_coordinates = tuple(loops.task_coordinates)
        task_dim = len(task_coordinates)
        if task_dim not in (0, n_active):
            raise MechanismError(
                src,
                f"planar_pm.task_coordinates {list(task_coordinates)}: {task_dim} "
                f"task coordinates for {n_active} degrees of freedom (they must be equal)",
            )
        task_id = model.getFrameId(loops.task_frame) if loops.task_frame else None
        task_rows = [TASK_ROW[c] for c in task_coordinates]
        q0 = np.zeros(model.nq)
        for jname, value in loops.home_configuration.items():
            if not model.existJointName(jname):
                raise MechanismError(
                    src, "planar_pm.home_configuration: joint not in the model", [jname], joints
                )
            q0[model.joints[model.getJointId(jname)].idx_q] = value
        home_q = q0
        prismatic = []
        for n in active_joints:
            short = model.joints[model.getJointId(n)].shortname()
            prismatic.append(
                "Prismatic" in short or "PX" in short or "PY" in short or "PZ" in short
            )
        prismatic_t = tuple(prismatic)
        revolute_indices = [
            model.joints[j].idx_q
            for j in range(1, model.njoints)
            if "R" in model.joints[j].shortname().replace("JointModel", "")[:2]
        ]
        return cls(
            n_active,
            active_joints,
            active_index,
            dependent_index,
            mobility,
            loop_frames_kept,
            closure,
            task_coordinates,
            task_dim,
            task_id,
            task_rows,
            home_q,
            prismatic_t,
            revolute_indices,
        )
