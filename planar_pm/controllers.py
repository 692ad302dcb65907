"""Alias of :mod:`planar_pm.control`: the package moved there; this name keeps working.

Submodules (``planar_pm.controllers.sctc`` ...) resolve to those of
:mod:`planar_pm.control`.
"""

import importlib
import sys

_pkg = importlib.import_module("planar_pm.control")
for _name in ("asctc", "base", "ctc", "rbf", "sctc", "_computed_torque"):
    sys.modules[f"{__name__}.{_name}"] = importlib.import_module(f"planar_pm.control.{_name}")
sys.modules[__name__] = _pkg
