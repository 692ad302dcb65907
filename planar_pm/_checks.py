"""Input conversion and validation shared by the public API (internal)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planar_pm.errors import InputOverflowError, InvalidInputError, NonFiniteInputError


def as_vector(value: object, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a new finite float array of shape ``(size,)``.

    Raises:
        InvalidInputError: Wrong shape or not numeric.
        NonFiniteInputError: NaN or infinite entries.
    """
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,):
        arr = value.copy()  # fast path: the common case in inner loops
    else:
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(name, value, f"not numeric ({exc})") from None
        if arr.shape != (size,):
            raise InvalidInputError(name, value, f"expected shape ({size},), got {arr.shape}")
    # A sum of finite floats is finite unless it overflows: a cheap first test.
    if not math.isfinite(sum(arr.tolist())) and not np.isfinite(arr).all():
        raise NonFiniteInputError(name, arr)
    return arr


def as_modes(modes: object) -> np.ndarray:
    """Return working modes as an int array of three entries in {+1, -1}.

    ``None`` means the paper's working mode (+1 for every leg, eq. 5).
    """
    if modes is None:
        return np.ones(3)
    try:
        arr = np.array(modes, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if arr.shape != (3,) or not np.all((arr == 1.0) | (arr == -1.0)):
        raise InvalidInputError(
            "modes",
            modes,
            f"expected three of +1 (the paper's elbow branch, eq. 5) or -1 "
            f"(the other branch), got {modes!r}",
        )
    return arr


def as_number(
    value: object, name: str, *, minimum: float | None = None, strict: bool = False
) -> float:
    """``value`` as a finite float (not a bool), at least ``minimum`` (above it if ``strict``).

    Raises:
        InvalidParametersError: Not a finite number, or out of range (the name says which).
    """
    from planar_pm.errors import InvalidParametersError

    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidParametersError(name, value, "expected a number")
    v = float(value)
    if not math.isfinite(v):
        raise InvalidParametersError(name, value, "must be finite")
    if minimum is not None and (v < minimum or (strict and v == minimum)):
        raise InvalidParametersError(name, value, f"must be {'>' if strict else '>='} {minimum:g}")
    return v


def finite_result(value: Any, call: str, **inputs: object) -> Any:
    """``value`` (an array or a float) if it is finite, else :class:`InputOverflowError`.

    For results of finite input (every public numeric call checks its
    input first): a NaN or infinity there means the input overflowed the
    float range, and the error names the largest argument.

    Args:
        value: The result.
        call: The computation, for the message (``"inverse_dynamics"``).
        inputs: The call's arguments, by name.
    """
    if isinstance(value, float):
        if math.isfinite(value):
            return value
    elif value.size <= 64:  # a Python sum of a small array: 0.25 us, numpy's sum 1.3 us
        if math.isfinite(sum(value.ravel().tolist())) or np.isfinite(value).all():
            return value
    elif math.isfinite(value.sum()) or np.isfinite(value).all():  # a sum overflows first
        return value
    raise InputOverflowError(call, inputs)
