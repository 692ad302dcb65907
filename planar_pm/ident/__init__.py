"""Identification of a robot from its logs: excitation trajectories and parameter estimation.

:func:`~planar_pm.ident.excitation.excitation_trajectory` plans an optimised
Fourier excitation of the actuated joints; :func:`~planar_pm.ident.identify.identify`
estimates the base parameters from times, encoder angles and efforts, by
ordinary, weighted or physically consistent least squares
(:mod:`planar_pm.ident.identify`). The regressor they stand on is the core's
(:mod:`planar_pm.core.regressor`). :func:`~planar_pm.ident.logs.read_log` reads
logs (CSV or ``.npz``, :mod:`planar_pm.ident.logs`), and
:func:`~planar_pm.ident.report.write_report` writes the report of
``planar-pm identify``. The physically consistent method needs
the ``ident`` extra (cvxpy with Clarabel).
"""

from planar_pm.ident.excitation import Excitation, excitation_trajectory
from planar_pm.ident.identify import (
    METHODS,
    Identification,
    Samples,
    identify,
    measured,
    prepare,
    pseudo_inertia,
)
from planar_pm.ident.logs import Log, read_log, write_log
from planar_pm.ident.plant import identify_plant
from planar_pm.ident.report import write_report

__all__ = [
    "METHODS",
    "Excitation",
    "Identification",
    "Log",
    "Samples",
    "excitation_trajectory",
    "identify",
    "identify_plant",
    "measured",
    "prepare",
    "pseudo_inertia",
    "read_log",
    "write_log",
    "write_report",
]
