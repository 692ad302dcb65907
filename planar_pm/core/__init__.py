"""The generic closed-chain core: loops, closure, kinematics, dynamics."""

from planar_pm.core.closure import Closure, Factor
from planar_pm.core.loops import Loop, LoopDeclaration
from planar_pm.core.robot import (
    KindDefaults,
    ParallelRobot,
    RobotData,
    SingularityMargins,
    State,
)

__all__ = [
    "Closure",
    "Factor",
    "KindDefaults",
    "Loop",
    "LoopDeclaration",
    "ParallelRobot",
    "RobotData",
    "SingularityMargins",
    "State",
]
