"""Controllers of the active joints (one class per file)."""

from planar_pm.control.asctc import ASCTC, lyapunov_P
from planar_pm.control.base import Controller, OpenLoop
from planar_pm.control.ctc import CTC
from planar_pm.control.rbf import RBFBank, grid_centers
from planar_pm.control.sctc import SCTC, coupling, sync_errors

__all__ = [
    "ASCTC",
    "CTC",
    "Controller",
    "OpenLoop",
    "RBFBank",
    "SCTC",
    "coupling",
    "grid_centers",
    "lyapunov_P",
    "sync_errors",
]
