"""Controllers of the actuated joints (one class per file).

:data:`CONTROLLERS` is the one list of the paper's controllers by name (the
CLI, the configuration, the experiments and the figures read it), and
:func:`controller_parameters` the keyword parameters each takes.
"""

import inspect

from planar_pm.control.asctc import ASCTC, lyapunov_P
from planar_pm.control.base import Controller, OpenLoop
from planar_pm.control.ctc import CTC
from planar_pm.control.rbf import RBFBank, grid_centers
from planar_pm.control.sctc import SCTC, coupling, sync_errors

#: The paper's controllers by name, in the paper's order.
CONTROLLERS: dict[str, type[Controller]] = {"ctc": CTC, "sctc": SCTC, "asctc": ASCTC}


def controller_parameters(name: str) -> tuple[str, ...]:
    """The keyword parameters of controller ``name`` (without ``robot`` and ``dt``)."""
    sig = inspect.signature(CONTROLLERS[name].__init__)
    return tuple(p for p in sig.parameters if p not in ("self", "robot", "dt"))


__all__ = [
    "ASCTC",
    "CONTROLLERS",
    "CTC",
    "Controller",
    "OpenLoop",
    "RBFBank",
    "SCTC",
    "controller_parameters",
    "coupling",
    "grid_centers",
    "lyapunov_P",
    "sync_errors",
]
