"""Deprecated: the loop closure moved to :mod:`planar_pm.core.closure` (generic).

``LU_PIVOT_RATIO`` and ``Factor`` are re-exported; the 3-RRR-only
``LoopClosure`` is gone: :class:`planar_pm.core.closure.Closure` works for any
declared loops, on a caller-owned ``pin.Data``.
"""

from __future__ import annotations

import warnings

from planar_pm.core.closure import LU_PIVOT_RATIO, Factor

warnings.warn(
    "planar_pm.projection is deprecated; use planar_pm.core.closure",
    DeprecationWarning,
    stacklevel=2,
)

__all__ = ["LU_PIVOT_RATIO", "Factor"]
