"""Pinocchio's own closed-chain dynamics: ``pin.constraintDynamics`` on the open chain.

The independent reference of the library: the plant integrates it, and the
tests and benchmarks compare the W-projection with it. The constraint models
are built from the robot's loop declaration, the same one the projection
uses: a ``3d`` loop is a ``CONTACT_3D`` between its two frames
(``LOCAL_WORLD_ALIGNED``: the origins coincide, rotation free), a ``6d`` loop
a ``CONTACT_6D`` (``LOCAL``). A planar loop written as a 3-D or 6-D
constraint has redundant rows; the proximal iterations of
``constraintDynamics`` (``mu > 0``) solve the rank-deficient KKT system
exactly (agreement with the projection: about 1e-14 relative).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planar_pm.core.robot import ParallelRobot


class ConstrainedDynamics:
    """``qdd = constraintDynamics(q, v, tau)`` of ``robot``'s closed chain.

    Args:
        robot: The robot (its Pinocchio model and loop declaration).
        baumgarte: ``(Kp, Kd)`` drift stabilisation [1/s^2, 1/s].
        accuracy: Proximal solver accuracy.
        mu: Proximal regularisation, > 0 for the redundant rows.
        max_iter: Proximal iterations at most.
    """

    def __init__(
        self,
        robot: ParallelRobot,
        baumgarte: tuple[float, float] = (0.0, 0.0),
        accuracy: float = 1e-15,
        mu: float = 1e-10,
        max_iter: int = 100,
    ) -> None:
        if not isinstance(robot, ParallelRobot):
            from planar_pm.errors import InvalidInputError

            raise InvalidInputError("robot", robot, "expected a planar_pm robot")
        model = robot.model
        self.robot = robot
        self.model = model
        self.data = model.createData()
        self.models = pin.StdVec_RigidConstraintModel()
        for loop in robot.declaration.loops:
            fa = model.frames[model.getFrameId(loop.frame_a)]
            fb = model.frames[model.getFrameId(loop.frame_b)]
            if loop.type == "3d":
                kind, ref = pin.ContactType.CONTACT_3D, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            else:
                kind, ref = pin.ContactType.CONTACT_6D, pin.ReferenceFrame.LOCAL
            cm = pin.RigidConstraintModel(
                kind, model, fa.parentJoint, fa.placement, fb.parentJoint, fb.placement, ref
            )
            cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(*baumgarte))
            self.models.append(cm)
        self.datas = pin.StdVec_RigidConstraintData()
        for cm in self.models:
            self.datas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.models, self.datas)
        self.prox = pin.ProximalSettings(accuracy, mu, max_iter)

    def __call__(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``qdd`` (nv,) for ``q``, ``v``, ``tau`` in Pinocchio's order (a new array).

        Args:
            q: Full configuration (nq,), Pinocchio order [rad or m].
            v: Full velocity (nv,) [rad/s or m/s].
            tau: Joint efforts (nv,) [N m or N] (zero at the passive joints
                for an actuated robot).
        """
        # constraintDynamics returns a view of data.ddq, overwritten by the next
        # call: copy, or e.g. every RK4 stage would see the last one's result.
        return pin.constraintDynamics(
            self.model, self.data, q, v, tau, self.models, self.datas, self.prox
        ).copy()

    def active(self, q: np.ndarray, qd: np.ndarray, tau_a: np.ndarray) -> np.ndarray:
        """``qdd`` (nv,) for a state and actuated efforts ``tau_a`` (n_a,).

        The state and the result in the robot's own order
        (:meth:`planar_pm.ParallelRobot.from_pinocchio`: the 3-RRR's paper
        order ``[q_a, q_p, X]``, every other robot's Pinocchio order).

        Args:
            q: Full configuration (nq,) [rad or m], in that order.
            qd: Full velocity (nv,) [rad/s or m/s], in that order.
            tau_a: Actuated efforts (n_a,) [N m or N].
        """
        from planar_pm._checks import as_vector

        robot = self.robot
        tau = robot.actuated_vector(tau_a)
        qv, qdv = as_vector(q, robot.nq, "q"), as_vector(qd, robot.nv, "qd")
        return robot.from_pinocchio(self(robot.to_pinocchio(qv), robot.to_pinocchio(qdv), tau))
