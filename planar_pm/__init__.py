"""planar_pm: model-based control of planar parallel manipulators on Pinocchio.

Every public name is importable from here (``import planar_pm as pp``):

* robots: :func:`planar_pm.load_robot` (a kind's name, or a URDF and its
  loop file), :class:`planar_pm.ParallelRobot` (the generic closed chain),
  :class:`planar_pm.RRR3Robot` (the paper's 3-RRR), their :class:`planar_pm.State`
  and :class:`planar_pm.ActiveDynamics` (``M_a``, ``C_a``, ``g_a``, ``W``;
  paper eqs. 14-27);
* controllers: :class:`planar_pm.CTC` (eq. 60), :class:`planar_pm.SCTC`
  (eqs. 31-36, 61), :class:`planar_pm.ASCTC` (eqs. 37-55),
  :class:`planar_pm.LQR` (on the exact linear model), the base
  :class:`planar_pm.Controller`;
* simulation: :class:`planar_pm.Plant`, :class:`planar_pm.Friction` (eq. 63),
  the trajectories (:class:`planar_pm.Circle`, ...), :func:`planar_pm.simulate`
  and its :class:`planar_pm.SimResult`;
* kinematic analysis: :class:`planar_pm.Solutions`,
  :class:`planar_pm.WorkspaceMap`, :class:`planar_pm.PathCheck`;
* errors: everything raised derives from :class:`planar_pm.PlanarPMError`.

The subpackages (``pp.core``, ``pp.robots``, ``pp.control``, ``pp.sim``,
``pp.viz``, ``pp.study``, ``pp.app``) import on first use.
"""

from planar_pm.control import ASCTC, CTC, LQR, SCTC, Controller, OpenLoop, SlotineLi
from planar_pm.core import (
    KindDefaults,
    LoopDeclaration,
    ParallelRobot,
    RobotData,
    SingularityMargins,
    State,
)
from planar_pm.core.analysis import KinematicSolution, Solutions
from planar_pm.core.constrained import ConstrainedDynamics
from planar_pm.core.derivatives import (
    ForwardDynamicsDerivatives,
    ForwardDynamicsDerivativesBatch,
    InverseDynamicsDerivatives,
    InverseDynamicsDerivativesBatch,
    LinearModel,
)
from planar_pm.core.dynamics import ActiveDynamics
from planar_pm.core.maps import OrientationWorkspace, PathCheck, WorkspaceMap
from planar_pm.errors import (
    AssemblyError,
    ConfigError,
    InputOverflowError,
    InvalidInputError,
    InvalidParametersError,
    MechanismError,
    NonFiniteInputError,
    PlanarPMError,
    PlanningError,
    ReferencePathError,
    ResultFileError,
    SimulationError,
    SingularConfigurationError,
    UnreachablePoseError,
    UrdfError,
)
from planar_pm.robots import load_robot, robot_from_spec
from planar_pm.robots.rrr3.analytic import AnalyticDynamics, AnalyticModel, KinematicJacobians
from planar_pm.robots.rrr3.params import RRR3Params
from planar_pm.robots.rrr3.robot import RRR3Robot, SingularityMeasures
from planar_pm.sim.friction import Friction
from planar_pm.sim.plant import ConstantDisturbance, Plant, StepDisturbance
from planar_pm.sim.simulation import SimResult, simulate, simulate_many
from planar_pm.sim.trajectory import (
    Circle,
    FunctionTrajectory,
    Hold,
    JointReference,
    Line,
    Quintic,
    ReferenceSample,
    ReferenceTable,
    Trajectory,
)

__version__ = "0.2.0.dev0"

#: Subpackages and modules that ``planar_pm.<name>`` imports on first use
#: (``pp.study.load_rows(...)`` without ``import planar_pm.study``).
_LAZY = ("app", "control", "core", "ident", "ocp", "robots", "sim", "study", "viz")


def __getattr__(name: str) -> object:
    """Resolve the lazily imported subpackages (PEP 562).

    Args:
        name: The attribute asked for.
    """
    if name in _LAZY:
        import importlib

        return importlib.import_module(f"planar_pm.{name}")
    raise AttributeError(f"module 'planar_pm' has no attribute {name!r}")


__all__ = [
    "ASCTC",
    "ActiveDynamics",
    "AnalyticDynamics",
    "AnalyticModel",
    "AssemblyError",
    "CTC",
    "Circle",
    "ConfigError",
    "ConstantDisturbance",
    "ConstrainedDynamics",
    "Controller",
    "ForwardDynamicsDerivatives",
    "ForwardDynamicsDerivativesBatch",
    "Friction",
    "FunctionTrajectory",
    "Hold",
    "InputOverflowError",
    "InvalidInputError",
    "InvalidParametersError",
    "InverseDynamicsDerivatives",
    "InverseDynamicsDerivativesBatch",
    "JointReference",
    "KindDefaults",
    "KinematicJacobians",
    "KinematicSolution",
    "LQR",
    "Line",
    "LinearModel",
    "LoopDeclaration",
    "MechanismError",
    "NonFiniteInputError",
    "OpenLoop",
    "OrientationWorkspace",
    "ParallelRobot",
    "PathCheck",
    "PlanarPMError",
    "PlanningError",
    "Plant",
    "Quintic",
    "RRR3Params",
    "RRR3Robot",
    "ReferencePathError",
    "ReferenceSample",
    "ReferenceTable",
    "ResultFileError",
    "RobotData",
    "SCTC",
    "SimResult",
    "SimulationError",
    "SingularConfigurationError",
    "SingularityMargins",
    "SingularityMeasures",
    "SlotineLi",
    "Solutions",
    "State",
    "StepDisturbance",
    "Trajectory",
    "UnreachablePoseError",
    "UrdfError",
    "WorkspaceMap",
    "__version__",
    "load_robot",
    "robot_from_spec",
    "simulate",
    "simulate_many",
]
