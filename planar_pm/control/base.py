"""The controller interface, and an open-loop controller."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from planar_pm._checks import positive_parameter
from planar_pm.sim.trajectory import ReferenceSample


class Controller(ABC):
    """A discrete-time controller of the active joints.

    :func:`planar_pm.simulate` calls :meth:`step` once per sampling period
    ``dt`` with what a real controller would measure, ``q_a`` and ``qd_a``,
    and holds the returned torque until the next call (zero-order hold).
    Internal states (integrals, weights) advance once per call.

    Args:
        dt: Sampling period [s], > 0 (default 1 ms).
    """

    #: Short name used in results, tables and figures.
    name = "controller"
    #: Whether :meth:`step` needs a reference: then :func:`planar_pm.simulate`
    #: refuses ``reference=None`` before the run, with an
    #: :class:`planar_pm.InvalidInputError`, rather than failing at ``t = 0``.
    needs_reference = False

    def __init__(self, dt: float = 1e-3) -> None:
        self.dt = positive_parameter("dt", dt, what="sampling period")

    def reset(self) -> None:
        """Forget internal states before a new run."""

    def initialize(self, q0: np.ndarray) -> None:
        """Told the plant's full configuration at the start of a run (after :meth:`reset`).

        A controller that closes the loops itself (forward kinematics of its
        nominal robot) starts from it, and so in the plant's assembly mode; a
        real controller knows how its robot was assembled. Default: ignored.

        Args:
            q0: The plant's full configuration at the start (nq,), in
                Pinocchio's order [rad or m].
        """

    @abstractmethod
    def step(
        self, t: float, q_a: np.ndarray, qd_a: np.ndarray, ref: ReferenceSample | None
    ) -> np.ndarray:
        """The effort ``tau_a`` (n_a,) [N m or N] for the next period.

        Args:
            t: Time [s].
            q_a: Measured actuated coordinates (n_a,) [rad or m].
            qd_a: Measured actuated rates (n_a,) [rad/s or m/s].
            ref: The reference at ``t``, or ``None`` for open-loop runs.

        Returns:
            The effort ``tau_a`` (n_a,) [N m or N], held for one period.
        """

    def signals(self) -> dict[str, np.ndarray]:
        """Internal signals after the last :meth:`step`, to be recorded (may be empty)."""
        return {}

    def settings(self) -> dict[str, object]:
        """The controller's parameters, JSON-serialisable, for the run's record.

        :func:`planar_pm.simulate` stores it as ``meta["controller_settings"]``;
        a controller of your own may extend it (the default: class and ``dt``).
        """
        return {"class": type(self).__name__, "dt": self.dt}


class OpenLoop(Controller):
    """Open-loop efforts: a constant (n_a,), a function of time ``tau(t)``, or zero.

    Args:
        torque: (n_a,) [N m or N], a callable ``t -> (n_a,)``, or ``None``
            for zero effort at every actuated joint.
        dt: Sampling period [s].
    """

    name = "open_loop"

    def __init__(
        self,
        torque: Callable[[float], np.ndarray] | tuple[float, ...] | None = None,
        dt: float = 1e-3,
    ) -> None:
        super().__init__(dt)
        self.torque = torque

    def step(
        self, t: float, q_a: np.ndarray, qd_a: np.ndarray, ref: ReferenceSample | None
    ) -> np.ndarray:
        """``tau(t)``: the constant, the function's value at ``t``, or zeros.

        Args:
            t: Time [s].
            q_a: Measured actuated coordinates (n_a,) [rad or m]; only its
                length is read (the size of the zero effort).
            qd_a: Measured actuated rates (n_a,) [rad/s or m/s]; not read.
            ref: The reference; not read.
        """
        if self.torque is None:
            return np.zeros(len(q_a))
        if callable(self.torque):
            return np.asarray(self.torque(t), dtype=float)
        return np.array(self.torque, dtype=float)

    def settings(self) -> dict[str, object]:
        """The constant effort, or the callable's name."""
        tau = self.torque
        shown = getattr(tau, "__name__", repr(tau)) if callable(tau) else tau
        return {"class": type(self).__name__, "dt": self.dt, "torque": shown}
