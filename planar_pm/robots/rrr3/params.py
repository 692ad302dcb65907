"""Parameters of a 3-RRR planar parallel manipulator.

One frozen dataclass, :class:`RRR3Params`, holds everything the URDF, the
Pinocchio model and the paper's closed-form formulas need: the geometry of
the base and platform (not given in the paper's text; see
``shared/paper-notes.md``) and the inertial parameters of Table 1.

Leg ``i`` (0-based here, 1-based in the paper and in names such as
``leg1_active``) is the serial chain ``A_i -> B_i -> C_i``: an active revolute
joint at the base point ``A_i``, link 1 of length ``l1`` to the elbow ``B_i``,
a passive revolute joint, link 2 of length ``l2`` to the attachment point
``C_i = P + l3 e(phi + psi_i)`` on the platform, ``e(a) = (cos a, sin a)``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from planar_pm.errors import InvalidParametersError

Triple = tuple[float, float, float]

_PER_LEG = ("l1", "l2", "lc1", "lc2", "m1", "m2", "I1", "I2", "l3", "psi")


def _same(value: float) -> Triple:
    """The same value for the three legs."""
    return (value, value, value)


def _triple(name: str, value: Any) -> Triple:
    """Broadcast a scalar to three legs, or check a sequence has three."""
    if isinstance(value, (int, float, np.floating, np.integer)):
        v = float(value)
        return (v, v, v)
    try:
        items = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise InvalidParametersError(
            name, value, "expected a number or three numbers, one per leg"
        ) from None
    if len(items) != 3:
        raise InvalidParametersError(
            name, value, f"expected three values, one per leg, got {len(items)}"
        )
    return (items[0], items[1], items[2])


@dataclass(frozen=True)
class RRR3Params:
    """Geometry and inertia of a 3-RRR planar parallel manipulator.

    Per-leg parameters are triples (leg 1, 2, 3); a single number given to
    the constructor is used for all three legs. Centres of mass lie on the
    link axes; inertias are about the centre of mass and normal to the plane.
    All values are validated on construction.

    Attributes:
        base: Base joint positions ``A_i`` [m], three ``(x, y)`` pairs.
        l1: Length of link 1 (``A_i B_i``) [m].
        l2: Length of link 2 (``B_i C_i``) [m].
        lc1: Distance from ``A_i`` to the centre of mass of link 1 [m].
        lc2: Distance from ``B_i`` to the centre of mass of link 2 [m].
        m1: Mass of link 1 [kg] (paper: ``m_i1``).
        m2: Mass of link 2 [kg] (paper: ``m_i2``).
        I1: Moment of inertia of link 1 about its centre of mass [kg m^2].
        I2: Moment of inertia of link 2 about its centre of mass [kg m^2].
        l3: Distance from the platform centre ``P`` to ``C_i`` [m].
        psi: Angle of ``C_i`` in the platform frame [rad]:
            ``C_i = P + l3 (cos(phi + psi_i), sin(phi + psi_i))``.
        mp: Mass of the platform [kg], centre of mass at ``P``.
        Ip: Moment of inertia of the platform about ``P`` [kg m^2].
    """

    base: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    l1: Triple
    l2: Triple
    lc1: Triple
    lc2: Triple
    m1: Triple
    m2: Triple
    I1: Triple
    I2: Triple
    l3: Triple
    psi: Triple
    mp: float
    Ip: float

    def __post_init__(self) -> None:
        """Normalise per-leg values to triples and validate everything."""
        for name in _PER_LEG:
            object.__setattr__(self, name, _triple(name, getattr(self, name)))
        try:
            base = np.array(self.base, dtype=float)
        except (TypeError, ValueError):
            base = np.full(1, np.nan)
        if base.shape != (3, 2):
            raise InvalidParametersError(
                "base", self.base, "expected three (x, y) base points A_i [m]"
            )
        if not np.isfinite(base).all():
            raise InvalidParametersError("base", self.base, "base points must be finite")
        object.__setattr__(self, "base", tuple((float(x), float(y)) for x, y in base))
        for name in ("mp", "Ip"):
            value = getattr(self, name)
            try:
                object.__setattr__(self, name, float(value))
            except (TypeError, ValueError):
                raise InvalidParametersError(name, value, "expected a number") from None
        for name in ("l1", "l2", "l3", "m1", "m2", "I1", "I2", "mp", "Ip"):
            values = getattr(self, name)
            for leg, v in enumerate(np.atleast_1d(values)):
                if not (math.isfinite(v) and v > 0.0):
                    where = f" (leg {leg + 1})" if name in _PER_LEG else ""
                    raise InvalidParametersError(
                        name, values, f"must be positive and finite{where}, got {v}"
                    )
        for lc, link in (("lc1", "l1"), ("lc2", "l2")):
            for leg in range(3):
                c, length = getattr(self, lc)[leg], getattr(self, link)[leg]
                if not (math.isfinite(c) and 0.0 <= c <= length):
                    raise InvalidParametersError(
                        lc,
                        getattr(self, lc),
                        f"must satisfy 0 <= {lc} <= {link} (leg {leg + 1}: "
                        f"{lc} = {c}, {link} = {length})",
                    )
        for leg, v in enumerate(self.psi):
            if not math.isfinite(v):
                raise InvalidParametersError("psi", self.psi, f"must be finite (leg {leg + 1})")
        for i in range(3):
            for j in range(i + 1, 3):
                d = math.dist(base[i], base[j])
                if d < 1e-9:
                    raise InvalidParametersError(
                        "base", self.base, f"base points A{i + 1} and A{j + 1} coincide"
                    )
                # C_i and C_j lie within l3_i + l3_j of each other on one platform
                reach = sum(self.l1[k] + self.l2[k] + self.l3[k] for k in (i, j))
                if d > reach:
                    raise InvalidParametersError(
                        "l1",
                        self.l1,
                        f"legs {i + 1} and {j + 1} can never hold one platform: their bases "
                        f"are {d:.6g} m apart, more than l1 + l2 + l3 of both ({reach:.6g} m)",
                    )

    @classmethod
    def default(cls) -> RRR3Params:
        """The kinds' default parameters: :meth:`paper`."""
        return cls.paper()

    @classmethod
    def paper(cls) -> RRR3Params:
        """Table 1 of the paper plus the geometry of ``shared/paper-notes.md``.

        Base joints A1 = (0, 0), A2 = (1, 0), A3 = (0.5, sqrt(3)/2) m;
        attachments at l3 = 0.2 m, psi = (7 pi/6, 11 pi/6, pi/2).
        """
        return cls(
            base=((0.0, 0.0), (1.0, 0.0), (0.5, math.sqrt(3.0) / 2.0)),
            l1=_same(0.4),
            l2=_same(0.6),
            lc1=_same(0.2),
            lc2=_same(0.3),
            m1=_same(5.12),
            m2=_same(7.39),
            I1=_same(91e-3),
            I2=_same(267e-3),
            l3=_same(0.2),
            psi=(7 * math.pi / 6, 11 * math.pi / 6, math.pi / 2),
            mp=3.84,
            Ip=65e-3,
        )

    def replace(self, **changes: Any) -> RRR3Params:
        """Return a copy with some fields changed (validated again).

        Args:
            changes: New values by field name.
        """
        try:
            return dataclasses.replace(self, **changes)
        except TypeError as exc:
            names = ", ".join(f.name for f in dataclasses.fields(self))
            raise InvalidParametersError(
                "changes", sorted(changes), f"{exc}. Available: {names}"
            ) from None

    def with_payload(self, mass: float, inertia: float = 0.0) -> RRR3Params:
        """Return a copy with a payload fixed at the platform centre ``P``.

        Args:
            mass: Payload mass [kg], >= 0.
            inertia: Payload moment of inertia about ``P`` [kg m^2], >= 0.
        """
        from planar_pm._checks import as_number

        mass, inertia = as_number(mass, "mass"), as_number(inertia, "inertia")
        for name, v in (("mass", mass), ("inertia", inertia)):
            if v < 0.0:
                raise InvalidParametersError(name, v, "payload must be >= 0 and finite")
        return self.replace(mp=self.mp + mass, Ip=self.Ip + inertia)

    def with_scaled_masses(self, factor: float) -> RRR3Params:
        """Return a copy with every link's mass and inertia times ``factor`` (> 0).

        Lengths and centres of mass are unchanged (the platform too).

        A simple model error: the plant's links heavier (or lighter) than the
        controller's model.

        Args:
            factor: The scale, > 0.
        """
        from planar_pm._checks import as_number

        factor = as_number(factor, "factor", minimum=0.0, strict=True)
        return self.replace(
            m1=tuple(factor * m for m in self.m1),
            m2=tuple(factor * m for m in self.m2),
            I1=tuple(factor * i for i in self.I1),
            I2=tuple(factor * i for i in self.I2),
        )

    # -- numpy views used by the kinematics (computed once) ---------------

    @cached_property
    def base_array(self) -> np.ndarray:
        """Base points ``A_i`` as a (3, 2) array [m]."""
        return np.array(self.base, dtype=float)

    def array(self, name: str) -> np.ndarray:
        """A per-leg parameter as a (3,) float array (e.g. ``array("l1")``).

        Args:
            name: The field, one of ``l1``, ``l2``, ``lc1``, ``lc2``, ``m1``,
                ``m2``, ``I1``, ``I2``, ``l3``, ``psi``.
        """
        if name not in _PER_LEG:
            raise InvalidParametersError(
                "name", name, f"not a per-leg parameter. Available: {', '.join(_PER_LEG)}"
            )
        return np.array(getattr(self, name), dtype=float)

    def is_symmetric(self) -> bool:
        """True when the three legs and attachment radii are identical."""
        return all(len(set(getattr(self, n))) == 1 for n in _PER_LEG if n != "psi")

    def table(self) -> list[tuple[str, str, str, str]]:
        """Rows ``(symbol, description, value, unit)`` for printing."""

        def leg(name: str) -> str:
            v = getattr(self, name)
            return f"{v[0]:g}" if len(set(v)) == 1 else ", ".join(f"{x:g}" for x in v)

        return [
            ("l1", "length of link 1 (A_i B_i)", leg("l1"), "m"),
            ("l2", "length of link 2 (B_i C_i)", leg("l2"), "m"),
            ("l3", "platform radius (P C_i)", leg("l3"), "m"),
            ("lc1", "A_i to centre of mass of link 1", leg("lc1"), "m"),
            ("lc2", "B_i to centre of mass of link 2", leg("lc2"), "m"),
            ("m1", "mass of link 1", leg("m1"), "kg"),
            ("m2", "mass of link 2", leg("m2"), "kg"),
            ("mp", "mass of the platform", f"{self.mp:g}", "kg"),
            ("I1", "inertia of link 1 about its centre of mass", leg("I1"), "kg m^2"),
            ("I2", "inertia of link 2 about its centre of mass", leg("I2"), "kg m^2"),
            ("Ip", "inertia of the platform about P", f"{self.Ip:g}", "kg m^2"),
            (
                "A_i",
                "base joints",
                "; ".join(f"({x:.4g}, {y:.4g})" for x, y in self.base),
                "m",
            ),
            (
                "psi",
                "attachment angles",
                ", ".join(f"{math.degrees(p):.4g}" for p in self.psi),
                "deg",
            ),
        ]
