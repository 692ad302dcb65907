"""planar_pm: model-based control of planar parallel manipulators on Pinocchio."""

from planar_pm.analytic import AnalyticDynamics, AnalyticModel, KinematicJacobians
from planar_pm.constrained import ConstrainedDynamics
from planar_pm.controllers import ASCTC, CTC, SCTC, Controller, OpenLoop
from planar_pm.core import (
    KindDefaults,
    LoopDeclaration,
    ParallelRobot,
    RobotData,
    SingularityMargins,
    State,
)
from planar_pm.dynamics import ActiveDynamics
from planar_pm.errors import (
    AssemblyError,
    ConfigError,
    InvalidInputError,
    InvalidParametersError,
    MechanismError,
    NonFiniteInputError,
    PlanarPMError,
    ReferencePathError,
    ResultFileError,
    SimulationError,
    SingularConfigurationError,
    UnreachablePoseError,
    UrdfError,
)
from planar_pm.friction import Friction
from planar_pm.params import RobotParams
from planar_pm.plant import ConstantDisturbance, Plant, StepDisturbance
from planar_pm.robot import Robot, SingularityMeasures
from planar_pm.robots import load_robot, robot_from_spec
from planar_pm.simulation import SimResult, simulate
from planar_pm.trajectory import (
    Circle,
    FunctionTrajectory,
    JointReference,
    Line,
    Quintic,
    ReferenceSample,
    ReferenceTable,
    Trajectory,
)

__version__ = "0.2.0.dev0"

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
    "Friction",
    "FunctionTrajectory",
    "InvalidInputError",
    "InvalidParametersError",
    "JointReference",
    "KindDefaults",
    "KinematicJacobians",
    "Line",
    "LoopDeclaration",
    "MechanismError",
    "NonFiniteInputError",
    "OpenLoop",
    "ParallelRobot",
    "PlanarPMError",
    "Plant",
    "Quintic",
    "ReferencePathError",
    "ReferenceSample",
    "ReferenceTable",
    "ResultFileError",
    "Robot",
    "RobotData",
    "RobotParams",
    "SCTC",
    "SimResult",
    "SimulationError",
    "SingularConfigurationError",
    "SingularityMargins",
    "SingularityMeasures",
    "State",
    "StepDisturbance",
    "Trajectory",
    "UnreachablePoseError",
    "UrdfError",
    "__version__",
    "load_robot",
    "robot_from_spec",
    "simulate",
]
