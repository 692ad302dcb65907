"""Joint friction: Coulomb plus viscous, as the paper's eq. 63.

The paper puts friction at the active joints only (eq. 63, in the plant);
``F_o`` of eq. 17 then has zeros in its passive and platform entries and
``F_a = W^T F_o`` (eq. 27) is the active-joint friction itself. The rigid
model of :meth:`planar_pm.ParallelRobot.inverse_dynamics` is frictionless; friction is
this separate, named model that the caller or the plant adds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planar_pm._checks import finite_result, positive_parameter
from planar_pm.errors import InvalidInputError


@dataclass(frozen=True)
class Friction:
    r"""Coulomb + viscous friction torque at the active joints (eq. 63).

    .. math::

        F_{ai} = f_c \, \mathrm{sgn}(\dot q_{ai}) + f_v \, \dot q_{ai}

    ``sgn`` is the exact sign when ``smoothing == 0`` (the text), else the
    saturation ``clip(qd / smoothing, -1, 1)`` (the authors' Simulink model,
    width 0.01 rad/s), which keeps a fixed-step integrator from chattering.

    Attributes:
        coulomb: Coulomb level ``f_c`` [N m], >= 0.
        viscous: Viscous coefficient ``f_v`` [N m s/rad], >= 0.
        smoothing: Width of the saturation replacing ``sgn`` [rad/s], >= 0.
    """

    coulomb: float = 0.5
    viscous: float = 0.4
    smoothing: float = 0.0

    def __post_init__(self) -> None:
        """Validate the coefficients."""
        for name in ("coulomb", "viscous", "smoothing"):
            v = positive_parameter(name, getattr(self, name), allow_zero=True)
            object.__setattr__(self, name, v)

    @classmethod
    def paper(cls) -> Friction:
        """Eq. 63 as printed: ``0.5 sgn(qd) + 0.4 qd``, exact sign."""
        return cls(0.5, 0.4, 0.0)

    @classmethod
    def authors(cls) -> Friction:
        """The authors' model (paper-notes.md): ``0.4 sat(qd / 0.01) + 0.5 qd``."""
        return cls(0.4, 0.5, 0.01)

    @classmethod
    def none(cls) -> Friction:
        """No friction."""
        return cls(0.0, 0.0, 0.0)

    def scalar(self, qd: float) -> float:
        """Friction torque [N m] of one joint at rate ``qd`` [rad/s] (the law itself).

        Args:
            qd: Joint rate [rad/s] (or [m/s] for a prismatic joint, the
                effort then in N).
        """
        if self.smoothing > 0.0:
            s = qd / self.smoothing
            s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
        else:
            s = 1.0 if qd > 0.0 else (-1.0 if qd < 0.0 else 0.0)
        return self.coulomb * s + self.viscous * qd

    def torque(self, qd_a: np.ndarray) -> np.ndarray:
        """Friction ``F_a`` (n_a,) [N m or N] at joint rates ``qd_a`` [rad/s or m/s].

        Args:
            qd_a: Actuated joint rates (n_a,) [rad/s or m/s], finite.
        """
        try:
            qd = np.asarray(qd_a, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InvalidInputError("qd_a", qd_a, "not numeric") from None
        if not np.isfinite(qd).all():
            raise InvalidInputError("qd_a", qd_a, "must be finite")
        tau = np.array([self.scalar(w) for w in qd.tolist()])
        return finite_result(tau, "Friction.torque", qd_a=qd)

    def open_chain(self, qd_a: np.ndarray) -> np.ndarray:
        """``F_o`` of eq. 17 for the 3-RRR (9,), paper order: friction at the active joints only.

        Args:
            qd_a: Active joint rates (3,) [rad/s]; the result has three times
                as many entries, zero past the first ``len(qd_a)``.
        """
        qd = np.asarray(qd_a, dtype=float)
        out = np.zeros(3 * qd.size)
        out[: qd.size] = self.torque(qd)
        return out

    def power(self, qd_a: np.ndarray) -> float:
        """Power dissipated, ``F_a . qd_a`` [W], >= 0.

        Args:
            qd_a: Actuated joint rates (n_a,) [rad/s or m/s].
        """
        qd = np.asarray(qd_a, dtype=float)
        return finite_result(float(self.torque(qd) @ qd), "Friction.power", qd_a=qd)
