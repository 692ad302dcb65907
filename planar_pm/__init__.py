"""planar_pm: model-based control of 3-RRR planar parallel manipulators."""

from planar_pm.analytic import AnalyticDynamics, AnalyticModel, KinematicJacobians
from planar_pm.dynamics import ActiveDynamics
from planar_pm.errors import (
    AssemblyError,
    InvalidInputError,
    InvalidParametersError,
    NonFiniteInputError,
    PlanarPMError,
    SingularConfigurationError,
    UnreachablePoseError,
    UrdfError,
)
from planar_pm.friction import Friction
from planar_pm.params import RobotParams
from planar_pm.robot import Robot, SingularityMeasures

__version__ = "0.1.0"

__all__ = [
    "ActiveDynamics",
    "AnalyticDynamics",
    "AnalyticModel",
    "AssemblyError",
    "Friction",
    "InvalidInputError",
    "InvalidParametersError",
    "KinematicJacobians",
    "NonFiniteInputError",
    "PlanarPMError",
    "Robot",
    "RobotParams",
    "SingularConfigurationError",
    "SingularityMeasures",
    "UnreachablePoseError",
    "UrdfError",
    "__version__",
]
