"""Controllers of the actuated joints (one class per file).

:data:`CONTROLLERS` is the one list of the built-in controllers by name (the
CLI, the configuration, the experiments, the studies and the figures read
it): the paper's three (:data:`PAPER_CONTROLLERS`, what the paper's
comparison runs), LQR on the exact linear model and Slotine-Li adaptive
control on the closed chain's regressor.
:func:`controller_parameters` gives the keyword parameters each takes.
"""

import inspect

from planar_pm.control.asctc import ASCTC, lyapunov_P
from planar_pm.control.base import Controller, OpenLoop
from planar_pm.control.ctc import CTC
from planar_pm.control.lqr import LQR
from planar_pm.control.rbf import RBFBank, grid_centers
from planar_pm.control.sctc import SCTC, coupling, sync_errors
from planar_pm.control.slotine_li import SlotineLi

#: The built-in controllers by name: the paper's, in its order, then LQR and Slotine-Li.
CONTROLLERS: dict[str, type[Controller]] = {
    "ctc": CTC,
    "sctc": SCTC,
    "asctc": ASCTC,
    "lqr": LQR,
    "slotine_li": SlotineLi,
}

#: The paper's controllers (eqs. 60, 61, 37): what its comparison runs.
PAPER_CONTROLLERS: tuple[str, ...] = ("ctc", "sctc", "asctc")


def controller_parameters(name: str) -> tuple[str, ...]:
    """The keyword parameters of controller ``name`` (without ``robot`` and ``dt``)."""
    sig = inspect.signature(CONTROLLERS[name].__init__)
    return tuple(p for p in sig.parameters if p not in ("self", "robot", "dt"))


__all__ = [
    "ASCTC",
    "CONTROLLERS",
    "CTC",
    "Controller",
    "LQR",
    "OpenLoop",
    "PAPER_CONTROLLERS",
    "RBFBank",
    "SCTC",
    "SlotineLi",
    "controller_parameters",
    "coupling",
    "grid_centers",
    "lyapunov_P",
    "sync_errors",
]
