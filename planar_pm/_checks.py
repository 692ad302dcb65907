"""Input conversion and validation shared by the public API (internal): the one module.

The policy: an argument of a call that is not a number, has the wrong shape
or lies out of range raises :class:`planar_pm.InvalidInputError` naming it
(NaN or infinity in an array: :class:`planar_pm.NonFiniteInputError`); a
parameter of a model (a robot's, a controller's, a plant's) raises
:class:`planar_pm.InvalidParametersError` (:func:`as_number`); a finite input
whose result overflows raises :class:`planar_pm.InputOverflowError`
(:func:`finite_result`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planar_pm.errors import (
    InputOverflowError,
    InvalidInputError,
    InvalidParametersError,
    NonFiniteInputError,
)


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


# -- numbers of a call (InvalidInputError; parameters of a model: as_number) ---------


def finite_number(name: str, value: object) -> float:
    """``value`` as a finite float (not a bool), or :class:`InvalidInputError` naming it.

    Args:
        name: The argument's name, for the message.
        value: The value given.
    """
    if isinstance(value, bool):
        raise InvalidInputError(name, value, "expected a number")
    try:
        f = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "expected a number") from None
    if not math.isfinite(f):
        raise InvalidInputError(name, value, "must be finite")
    return f


def positive_number(name: str, value: object, allow_zero: bool = False) -> float:
    """A finite number > 0 (or >= 0), or :class:`InvalidInputError` naming it.

    Args:
        name: The argument's name, for the message.
        value: The value given.
        allow_zero: Take 0 too.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidInputError(name, value, "expected a number")
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise InvalidInputError(name, value, "expected a finite number > 0")
    return v


def tolerance(value: object, maximum: float) -> float:
    """A solver tolerance in ``(0, maximum]`` [m, rad], or :class:`InvalidInputError`.

    Args:
        value: The tolerance given (``tol``).
        maximum: The loosest one accepted
            (:data:`planar_pm.core.numerics.MAX_TOL`).
    """
    tol = positive_number("tol", value)
    if tol > maximum:
        raise InvalidInputError(
            "tol", value, f"a closure tolerance above {maximum:g} assembles nothing: use <= it"
        )
    return tol


def count(name: str, value: object) -> int:
    """An integer >= 1, or :class:`InvalidInputError` naming it.

    Args:
        name: The argument's name, for the message.
        value: The value given.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise InvalidInputError(name, value, "expected an integer >= 1")
    return int(value)


def starts_and_seed(starts: object, seed: object) -> tuple[int, int]:
    """``starts`` (1 to 100 000) and ``seed`` (an integer >= 0) of the multi-start methods.

    Args:
        starts: How many random starts.
        seed: The random generator's seed.
    """
    n = count("starts", starts)
    if n > 100_000:
        raise InvalidInputError("starts", starts, "expected at most 100000")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError("seed", seed, "expected an integer >= 0")
    return n, int(seed)


# -- parameters of a robot kind or a controller (InvalidParametersError) ------------


def param_number(name: str, value: Any) -> float:
    """A parameter as a float, or :class:`InvalidParametersError` naming it (no bool, no text)."""
    if isinstance(value, (bool, str, bytes)):
        raise InvalidParametersError(name, value, "expected a number")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidParametersError(name, value, "expected a number") from None


def param_array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A parameter as a finite float array of ``shape``."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.full(1, np.nan)
    if arr.shape != shape:
        raise InvalidParametersError(name, value, f"expected shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise InvalidParametersError(name, value, "must be finite")
    return arr


def input_rows(value: object, width: int, name: str, single: bool = False) -> np.ndarray:
    """An input as a finite (N, width) float array.

    With ``single`` the input must be one (width,) vector, returned as (1, width).
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(name, value, f"not numeric ({exc})") from None
    if single:
        if arr.shape != (width,):
            raise InvalidInputError(name, value, f"expected shape ({width},), got {arr.shape}")
        arr = arr[None, :]
    elif arr.ndim != 2 or arr.shape[1] != width:
        raise InvalidInputError(name, value, f"expected shape (N, {width}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise NonFiniteInputError(name, arr)
    return arr


def gain(name: str, value: object, n: int = 3) -> np.ndarray:
    """A positive diagonal gain: a number or ``n``, as an (n,) array."""
    if isinstance(value, bool):
        raise InvalidParametersError(name, value, f"expected a number or {n} numbers")
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise InvalidParametersError(name, value, f"expected a number or {n} numbers") from None
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise InvalidParametersError(name, value, "gains must be > 0 and finite")
    return arr


def positive_parameter(name: str, value: float, allow_zero: bool = False, what: str = "") -> float:
    """A positive (or, with ``allow_zero``, non-negative) finite parameter as a float.

    Args:
        name: The parameter's name.
        value: Its value.
        allow_zero: Accept zero.
        what: What it is, to begin the message with (``"sampling period"``).
    """
    v = param_number(name, value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "positive"
        lead = f"{what} " if what else ""
        raise InvalidParametersError(name, value, f"{lead}must be {bound} and finite, got {v}")
    return v


def parameter_between(name: str, value: float, lo: float, hi: float, bounds: str) -> float:
    """A finite parameter in ``[lo, hi]`` as a float; ``bounds`` says them in the message.

    Args:
        name: The parameter's name.
        value: Its value.
        lo: The least value allowed.
        hi: The largest value allowed.
        bounds: The bounds in words, e.g. ``"0 <= lc1 <= l1 = 0.4"``.
    """
    v = param_number(name, value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise InvalidParametersError(name, value, f"must satisfy {bounds}, got {v}")
    return v
