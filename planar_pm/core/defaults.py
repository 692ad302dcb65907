"""What fits a robot kind: gains, friction, RBF centres and a demo path.

:attr:`planar_pm.ParallelRobot.defaults` returns one; the controllers, the
plant presets and the demos read it. A robot from files gets the generic
defaults; a shipped kind its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class KindDefaults:
    """Settings that fit a robot kind: gains, friction, RBF centres, a demo path.

    Attributes:
        Kp: Computed-torque proportional gain [1/s^2].
        Kv: Computed-torque derivative gain [1/s].
        sigma: SCTC coupling gain [1/s].
        mu: ASCTC learning rate of the RBF weights (``mu_i`` of eq. 48).
        eta: ASCTC learning rate of the error compensators (``eta_i`` of eq. 49).
        w0: ASCTC initial value of every RBF weight.
        rbf_width: RBF width ``m`` of eq. 41, in the actuated coordinates' units.
        rbf_grid: Values of each coordinate of the RBF centres: the centres are
            all their pairs, ``L = len(rbf_grid)^2`` of them (eq. 41).
        friction: ``(coulomb, viscous, smoothing)`` of the plant's
            :class:`planar_pm.Friction`, the same at every actuated joint
            [N m, N m s/rad, rad/s for revolute joints; N, N s/m, m/s for
            prismatic ones].
        start: A start task pose of the demo (task_dim,), or ``None``.
        demo: A task trajectory inside the workspace (an object of
            :mod:`planar_pm.sim.trajectory`), or ``None``.
        demo_duration: Length of the demo run [s].
        extra: Further settings by name, for a kind's own use (the library
            reads none).
    """

    Kp: float = 50.0
    Kv: float = 25.0
    sigma: float = 0.1
    mu: float = 0.0015
    eta: float = 0.01
    w0: float = 0.01
    rbf_width: float = 0.25
    rbf_grid: tuple[float, ...] = (-0.5, -0.25, 0.0, 0.25, 0.5)
    friction: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start: tuple[float, ...] | None = None
    demo: Any = None
    demo_duration: float = 10.0
    extra: dict[str, Any] = field(default_factory=dict)
