"""Identification of a robot from its logs: excitation trajectories and parameter estimation.

:func:`~planar_pm.ident.excitation.excitation_trajectory` plans an optimised
Fourier excitation of the actuated joints; :func:`~planar_pm.ident.identify.identify`
estimates the base parameters from times, encoder angles and efforts, by
ordinary, weighted or physically consistent least squares
(:mod:`planar_pm.ident.identify`). The regressor they stand on is the core's
(:mod:`planar_pm.core.regressor`). The physically consistent method needs
the ``ident`` extra (cvxpy with Clarabel).
"""

from planar_pm.ident.excitation import Excitation, excitation_trajectory
from planar_pm.ident.identify import (
    METHODS,
    Identification,
    Samples,
    identify,
    prepare,
    pseudo_inertia,
)

__all__ = [
    "METHODS",
    "Excitation",
    "Identification",
    "Samples",
    "excitation_trajectory",
    "identify",
    "prepare",
    "pseudo_inertia",
]
