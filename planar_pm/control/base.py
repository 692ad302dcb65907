"""The controller interface, and an open-loop controller."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planar_pm._checks import positive_parameter
from planar_pm.sim.trajectory import ReferenceSample


@dataclass
class CompiledLaw:
    """A built-in controller's compiled form for one run (``csrc/closed_loop.hpp``).

    :func:`planar_pm.simulate` runs the whole loop in C++ when the controller
    gives one (its ``_compiled_law``); the Python class stays the reference,
    equal to 1e-12.

    Attributes:
        kind: The law (``LawKind``: 0 CTC, 1 SCTC, 2 ASCTC, 3 LQR, 4 Slotine-Li).
        chain: The nominal robot's compiled chain the law calls (the
            controller's own), or ``None`` for a law that calls none.
        params: The law's parameters by name, float arrays.
        state: Its state by name (the controller's attributes), float arrays.
        signals: ``(name, shape)`` of each recorded signal, in the order of
            the controller's :meth:`planar_pm.Controller.signals`.
        rows: Per-row data the law was tabulated with (an LQR's schedule),
            for the controller's ``_load_law_state``.
    """

    kind: int
    chain: Any
    params: dict[str, np.ndarray]
    state: dict[str, np.ndarray]
    signals: tuple[tuple[str, tuple[int, ...]], ...]
    rows: Any = field(default=None)


#: The methods a compiled law stands for (:meth:`Controller._own` checks them).
_LAW_NAMES = ("step", "torque", "guess", "signals", "coupled_errors", "_gain")


def law_arrays(**values: object) -> dict[str, np.ndarray]:
    """Values as 2-D float arrays (the compiled law's parameters and state).

    Args:
        values: Numbers, vectors or matrices by name.
    """
    return {k: np.atleast_2d(np.asarray(v, dtype=float)) for k, v in values.items()}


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

    def _compiled_law(self, table: Any) -> CompiledLaw | None:
        """This controller's compiled law for a run on ``table``, or ``None`` (Python steps).

        Called by :func:`planar_pm.simulate` after :meth:`reset` and
        :meth:`initialize`. The built-in controllers give theirs when the
        instance is of their own class with nothing of it replaced; any
        other controller runs its :meth:`step` from the loop.

        Args:
            table: The run's :class:`planar_pm.ReferenceTable` (``None`` in open loop).
        """
        return None

    def _load_law_state(self, state: dict[str, np.ndarray], law: CompiledLaw, row: int) -> None:
        """Take the compiled law's state (after a run, or before a Python step).

        Args:
            state: The law's state by name (``ClosedLoop.state()``).
            law: The law it came from.
            row: The last row the law stepped (-1: none).
        """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Remember the class's methods as defined (a compiled law needs them unpatched)."""
        super().__init_subclass__(**kwargs)
        cls._as_defined = {n: getattr(cls, n, None) for n in _LAW_NAMES}  # type: ignore[attr-defined]

    def _own(self, cls: type, *names: str) -> bool:
        """Whether this instance is a plain ``cls``: its class, nothing in ``names`` replaced.

        Replaced on the instance, or on the class after its definition (a
        test's monkeypatch): then its compiled law would not be what runs.
        """
        if type(self) is not cls:
            return False
        defined = getattr(cls, "_as_defined", {})
        return all(
            n not in vars(self) and getattr(cls, n, None) is defined.get(n, object()) for n in names
        )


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
