"""Pinocchio's own closed-chain dynamics: ``pin.constraintDynamics`` on the open chain.

The independent reference of the library: the plant integrates it, and the
tests and benchmarks compare the W-projection with it. Each loop is closed
by a 3-D point constraint ``tip_i = C_i`` between the frames ``leg{i}_tip``
and ``platform_c{i}`` (a revolute joint about z leaves the rotation free).
In the plane the three z rows are redundant; the proximal iterations of
``constraintDynamics`` (``mu > 0``) solve the rank-deficient KKT system
exactly (agreement with the projection: 5e-15 relative).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planar_pm.robot import Robot
from planar_pm.urdf import PLATFORM_FRAMES, TIP_FRAMES


class ConstrainedDynamics:
    """``qdd = constraintDynamics(q, v, tau)`` of ``robot``'s closed chain.

    Args:
        robot: The robot (its Pinocchio model and cut frames).
        baumgarte: ``(Kp, Kd)`` drift stabilisation [1/s^2, 1/s].
        accuracy: Proximal solver accuracy.
        mu: Proximal regularisation, > 0 for the redundant z rows.
        max_iter: Proximal iterations at most.
    """

    def __init__(
        self,
        robot: Robot,
        baumgarte: tuple[float, float] = (0.0, 0.0),
        accuracy: float = 1e-15,
        mu: float = 1e-10,
        max_iter: int = 100,
    ) -> None:
        model = robot.model
        self.robot = robot
        self.model = model
        self.data = model.createData()
        self.models = pin.StdVec_RigidConstraintModel()
        for tip, c in zip(TIP_FRAMES, PLATFORM_FRAMES):
            ft, fc = model.frames[model.getFrameId(tip)], model.frames[model.getFrameId(c)]
            cm = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_3D,
                model,
                ft.parentJoint,
                ft.placement,
                fc.parentJoint,
                fc.placement,
                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
            )
            cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(*baumgarte))
            self.models.append(cm)
        self.datas = pin.StdVec_RigidConstraintData()
        for cm in self.models:
            self.datas.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.models, self.datas)
        self.prox = pin.ProximalSettings(accuracy, mu, max_iter)

    def __call__(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``qdd`` (nv,) for ``q``, ``v``, ``tau`` in Pinocchio's order (a new array)."""
        # constraintDynamics returns a view of data.ddq, overwritten by the next
        # call: copy, or e.g. every RK4 stage would see the last one's result.
        return pin.constraintDynamics(
            self.model, self.data, q, v, tau, self.models, self.datas, self.prox
        ).copy()

    def active(self, q: np.ndarray, qd: np.ndarray, tau_a: np.ndarray) -> np.ndarray:
        """``qdd`` (9,), paper order, for a paper-order state and active torques (3,)."""
        robot = self.robot
        tau = np.zeros(self.model.nv)
        tau[robot.pinocchio_index[:3]] = tau_a
        return robot.from_pinocchio(self(robot.to_pinocchio(q), robot.to_pinocchio(qd), tau))
