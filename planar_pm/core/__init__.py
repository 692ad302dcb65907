"""The generic closed-chain core: loops, closure, kinematics, dynamics.

Its public classes are re-exported by :mod:`planar_pm` and documented under
that path (:class:`planar_pm.ParallelRobot`, :class:`planar_pm.RobotData`,
:class:`planar_pm.State`, :class:`planar_pm.LoopDeclaration`, ...). The modules:

* :mod:`planar_pm.core.loops`: the loop declaration (the YAML loop file);
* :mod:`planar_pm.core.closure`: closure residual, Jacobian, drift and ``W``;
* :mod:`planar_pm.core.robot`: the robot, its per-user scratch and the state
  of one instant (kinematics, singularity margins, projected dynamics);
* :mod:`planar_pm.core.dynamics`: the projected dynamics as one result;
* :mod:`planar_pm.core.constrained`: Pinocchio's ``constraintDynamics``, the
  independent reference;
* :mod:`planar_pm.core.analysis`: every assembly and working mode;
* :mod:`planar_pm.core.maps`: workspace and singularity maps, path checks;
* :mod:`planar_pm.core.planar`: batched kinematics of planar chains;
* :mod:`planar_pm.core.compiled`: the compiled core, or why the Python path runs.
"""

from planar_pm.core.closure import Closure, Factor
from planar_pm.core.defaults import KindDefaults
from planar_pm.core.loops import Loop, LoopDeclaration
from planar_pm.core.robot import ParallelRobot
from planar_pm.core.state import RobotData, SingularityMargins, State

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
