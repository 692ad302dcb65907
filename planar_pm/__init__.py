"""planar_pm: model-based control of 3-RRR planar parallel manipulators."""

from planar_pm.analytic import AnalyticDynamics, AnalyticModel, KinematicJacobians
from planar_pm.constrained import ConstrainedDynamics
from planar_pm.controllers import ASCTC, CTC, SCTC, Controller, OpenLoop
from planar_pm.dynamics import ActiveDynamics
from planar_pm.errors import (
    AssemblyError,
    ConfigError,
    InvalidInputError,
    InvalidParametersError,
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
from planar_pm.simulation import SimResult, simulate
from planar_pm.trajectory import (
    Circle,
    JointReference,
    Line,
    Quintic,
    ReferenceSample,
    ReferenceTable,
    Trajectory,
)

__version__ = "0.1.0"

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
    "InvalidInputError",
    "InvalidParametersError",
    "JointReference",
    "KinematicJacobians",
    "Line",
    "NonFiniteInputError",
    "OpenLoop",
    "PlanarPMError",
    "Plant",
    "Quintic",
    "ReferencePathError",
    "ReferenceSample",
    "ReferenceTable",
    "ResultFileError",
    "Robot",
    "RobotParams",
    "SCTC",
    "SimResult",
    "SimulationError",
    "SingularConfigurationError",
    "SingularityMeasures",
    "StepDisturbance",
    "Trajectory",
    "UnreachablePoseError",
    "UrdfError",
    "__version__",
    "simulate",
]
