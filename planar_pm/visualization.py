"""Alias of :mod:`planar_pm.viz.visualization`.

The module moved there; this name keeps working.
"""

import importlib
import sys

sys.modules[__name__] = importlib.import_module("planar_pm.viz.visualization")
