"""Numbers in generated files: the same text on every CPU, and how to compare two.

numpy (and the C library, and OpenBLAS) pick their floating-point kernels by
CPU, so the last bits of a computed number differ from one machine to the
next: ``cos``, ``arccos`` and ``arctan2`` of numpy on an AVX-512 machine and
on one without can give ``-1.7753447316754487`` and ``-1.7753447316754478``
for the same angle. A generated file that is checked in (the kinds' URDFs,
loop files and meshes) must not depend on those bits, so every computed
float is written rounded to :data:`FILE_DIGITS` significant digits, and a
number smaller in magnitude than :data:`FILE_ZERO` (the rounding noise of a
zero, e.g. ``0.2 * cos(pi / 2) = 1.2e-17``) is written as ``0.0``.

Rounding cannot rule out that a last digit flips (a number can lie within
one unit in the last place of a rounding boundary), so
:func:`generated_text_differences` compares a file with its regeneration
number by number, to one unit of the last digit written, and everything
else as text.

Fourteen digits: the geometry the files describe is then exact to 5e-15
relative, so that a kind's closed forms (computed from its exact
parameters) and its Pinocchio model (built from the rounded text) agree to
1e-12 after the amplification of the dynamics (twelve digits left 4e-13 in
the 3-RRR's base point A3 and up to 3e-11 relative in the 3-RPR's compiled
dynamics against its closed-form assembly). A number that differs by one
unit in the last place between two CPUs flips its 14th digit with a
probability of about 1e-2 to 1e-3.
"""

from __future__ import annotations

import math
import re

#: Significant digits of a computed float written into a generated file
#: (why fourteen: the module's docstring).
FILE_DIGITS = 14
#: Magnitude below which a computed float is written as ``0.0``.
FILE_ZERO = 1e-15

# A decimal float with a point or an exponent, not inside a name or a version
# ("leg1_tip", "0.2.0" and integers are text).
_FLOAT = re.compile(r"(?<![\w.+-])[-+]?(?:\d+\.\d*|\.\d+|\d+(?=[eE]))(?:[eE][-+]?\d+)?(?![\w.])")


def format_float(value: float, digits: int = FILE_DIGITS) -> str:
    """``value`` rounded to ``digits`` significant digits, as the shortest text.

    The text reads back as a float with a point or an exponent with a
    mantissa point (``1.0e-05``: YAML 1.1 reads ``1e-05`` as a string);
    ``-0.0`` and magnitudes below :data:`FILE_ZERO` are ``0.0``.

    Args:
        value: A finite float.
        digits: Significant digits to keep.
    """
    x = float(value)
    if not math.isfinite(x):
        return repr(x)
    if abs(x) < FILE_ZERO:
        return "0.0"
    text = repr(float(f"{x:.{digits}g}"))
    if "e" in text and "." not in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def round_float_tokens(text: str, digits: int = FILE_DIGITS) -> str:
    """``text`` with every decimal float in it rounded by :func:`format_float`.

    Integers, names with digits (``leg1``) and dotted versions stay as they
    are.

    Args:
        text: Text with numbers, e.g. ``"0.17320508075688779 -0.1 0"``.
        digits: Significant digits to keep.
    """
    return _FLOAT.sub(lambda m: format_float(float(m.group()), digits), text)


def _last_digit_unit(token: str) -> float:
    """One unit of the last digit written in ``token`` (``"1.25e-3"`` -> 1e-5)."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def generated_text_differences(actual: str, expected: str, limit: int = 5) -> list[str]:
    """How ``actual`` differs from ``expected`` beyond one unit of the last digit.

    The texts are split into decimal floats and the text between them; the
    text must be equal, the floats may differ by one unit of the last digit
    written in either (a rounding boundary, see the module's docstring).

    Args:
        actual: A file's text, e.g. the checked-in one.
        expected: The text to compare with, e.g. its regeneration.
        limit: Stop after this many differences.

    Returns:
        Up to ``limit`` messages, each with its line number; empty when the
        texts agree.
    """
    out: list[str] = []
    a_lines, e_lines = actual.splitlines(), expected.splitlines()
    if len(a_lines) != len(e_lines):
        out.append(f"{len(a_lines)} lines, expected {len(e_lines)}")
    for n, (a, e) in enumerate(zip(a_lines, e_lines), start=1):
        if a == e:
            continue
        a_num, e_num = _FLOAT.findall(a), _FLOAT.findall(e)
        if _FLOAT.split(a) != _FLOAT.split(e) or len(a_num) != len(e_num):
            out.append(f"line {n}: {a!r} != {e!r}")
        else:
            for x, y in zip(a_num, e_num):
                a_, e_ = float(x), float(y)  # one unit, and the binary rounding of both
                tol = max(_last_digit_unit(x), _last_digit_unit(y))
                if abs(a_ - e_) > tol + 2.0 * math.ulp(max(abs(a_), abs(e_))):
                    out.append(f"line {n}: {x} != {y} (more than one last digit, {tol:.0e})")
                    break
        if len(out) >= limit:
            break
    return out[:limit]


def digits_beyond(text: str, digits: int = FILE_DIGITS) -> list[str]:
    """The floats in ``text`` written with more than ``digits`` significant digits.

    Args:
        text: A generated file's text.
        digits: The most significant digits allowed.
    """
    long = []
    for token in _FLOAT.findall(text):
        mantissa = token.lower().partition("e")[0].lstrip("+-").replace(".", "").lstrip("0")
        if len(mantissa.rstrip("0") or "0") > digits:
            long.append(token)
    return long
