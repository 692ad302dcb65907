"""Exceptions raised by planar_pm.

Every error the library raises on purpose derives from :class:`PlanarPMError`,
so ``except planar_pm.PlanarPMError`` catches them all. Each subclass carries,
as attributes, the data needed to debug the failure (which leg, which pose, by
how much), and its message says the same in words.

Errors that come from bad *input* also derive from :class:`ValueError`, so
code written against the usual Python convention keeps working.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def _fmt(x: object) -> str:
    """Format a vector or scalar compactly for an error message."""
    arr = np.asarray(x, dtype=float) if not isinstance(x, str) else None
    if arr is None:
        return str(x)
    if arr.ndim == 0:
        return f"{float(arr):.6g}"
    text = np.array2string(
        arr,
        separator=", ",
        max_line_width=200,
        formatter={"float_kind": lambda v: f"{v:.6g}"},
    )
    return text.replace("\n", "")


class PlanarPMError(Exception):
    """Root of every exception raised by planar_pm."""


class InvalidParametersError(PlanarPMError, ValueError):
    """Robot (or model) parameters that do not describe a valid robot.

    Attributes:
        field: Name of the offending parameter.
        value: The value given.

    Args:
        reason: Why the value is invalid, in words; it ends the message.
            The other arguments are the attributes above.
    """

    def __init__(self, field: str, value: object, reason: str) -> None:
        self.field = field
        self.value = value
        shown = _fmt(value) if isinstance(value, np.ndarray) else repr(value)
        super().__init__(f"invalid parameter {field!r} = {shown}: {reason}")


class InvalidInputError(PlanarPMError, ValueError):
    """An argument of the wrong shape, type or choice.

    Attributes:
        name: Name of the argument.
        value: The value given (possibly converted to an array).

    Args:
        reason: What is wrong with the argument, in words; it ends the message.
            The other arguments are the attributes above.
    """

    def __init__(self, name: str, value: object, reason: str) -> None:
        self.name = name
        self.value = value
        super().__init__(f"invalid {name}: {reason}")


class NonFiniteInputError(InvalidInputError):
    """An argument holding NaN or infinity.

    Attributes:
        name: Name of the argument.
        value: The value given, as an array.
        indices: Indices of the non-finite entries.
    """

    def __init__(self, name: str, value: np.ndarray) -> None:
        self.indices = tuple(int(i) for i in np.flatnonzero(~np.isfinite(value)))
        super().__init__(
            name,
            value,
            f"non-finite entries at indices {list(self.indices)} in {_fmt(value)}",
        )


class InputOverflowError(InvalidInputError):
    """Finite input too large for the computation: its result overflows.

    Raised instead of returning NaN or infinity, e.g. for
    ``robot.inverse_dynamics(q_a, [1e200, 0, 0], ...)``, whose velocity
    products exceed the float range.

    Attributes:
        name: The argument blamed: the largest in magnitude of ``sizes``.
        value: Its value.
        call: The computation whose result was not finite.
        sizes: Largest magnitude of each argument, by name.

    Args:
        call: See the attributes.
        inputs: The arguments of the call, by name (arrays or numbers).
    """

    def __init__(self, call: str, inputs: dict[str, object]) -> None:
        self.call = call
        self.sizes: dict[str, float] = {}
        for key, val in inputs.items():
            arr = np.abs(np.asarray(val, dtype=float))
            self.sizes[key] = float(arr.max()) if arr.size else 0.0
        name = max(self.sizes, key=lambda k: self.sizes[k]) if self.sizes else "input"
        listed = ", ".join(f"{k} {v:.3g}" for k, v in self.sizes.items())
        super().__init__(
            name,
            inputs.get(name),
            f"too large: {call} overflows (its result is not finite) for this finite input; "
            f"largest magnitudes: {listed}",
        )


class UnreachablePoseError(PlanarPMError):
    """A task pose that the robot cannot reach.

    For the 3-RRR (closed-form inverse kinematics) the error names the leg and
    its reach; for a robot solved by Newton's method it says why the solve
    failed and ``leg`` is ``None``.

    Attributes:
        pose: The task pose (3-RRR: ``(x_P, y_P, phi)`` [m, m, rad]).
        leg: Index (0-based) of the first leg that cannot reach it, or ``None``.
        distance: Distance ``|A_i C_i|`` of that leg [m] (NaN when unknown).
        reach: The reachable interval of that leg [m] (NaN when unknown).
        excess: How far the distance lies outside the interval [m] (NaN when unknown).
        legs: Indices of all the legs that cannot reach it.
        reason: The failure in words.
    """

    def __init__(
        self,
        pose: np.ndarray,
        leg: int | None,
        distance: float = float("nan"),
        reach: tuple[float, float] = (float("nan"), float("nan")),
        legs: Sequence[int] = (),
        reason: str | None = None,
    ) -> None:
        self.pose = np.array(pose, dtype=float)
        self.leg = None if leg is None else int(leg)
        self.distance = float(distance)
        self.reach = (float(reach[0]), float(reach[1]))
        self.excess = float(max(reach[0] - distance, distance - reach[1]))
        self.legs = tuple(int(i) for i in legs)
        if reason is None and self.leg is not None:
            side = "too far" if distance > reach[1] else "too close"
            others = [i + 1 for i in self.legs if i != self.leg]
            reason = (
                f"leg {self.leg + 1} has |A C| = {distance:.6g} m, {side} by "
                f"{self.excess:.3g} m for its reach [{reach[0]:.6g}, {reach[1]:.6g}] m"
                + (f" (out of reach too: leg{'s' * (len(others) > 1)} " if others else "")
                + (", ".join(map(str, others)) + ")" if others else "")
            )
        self.reason = reason or "no inverse kinematic solution"
        super().__init__(f"pose {_fmt(self.pose)} is unreachable: {self.reason}")


class SingularConfigurationError(PlanarPMError):
    """A configuration at or too near a kinematic singularity.

    Attributes:
        kind: ``"serial"`` (a leg stretched or folded: ``J_o`` singular,
            paper eq. 10) or ``"parallel"`` (``J_z1`` singular, eq. 9).
        measure: The singularity measure found (see
            :class:`planar_pm.SingularityMeasures`).
        threshold: The threshold it fell below.
        leg: For ``"serial"``, the index of the leg; ``None`` otherwise.
        q: The configuration, if known: for the 3-RRR's paper-order helpers
            ``[q_a, q_p, X]``; from the generic core, Pinocchio's order.
    """

    def __init__(
        self,
        kind: str,
        measure: float,
        threshold: float,
        leg: int | None = None,
        q: np.ndarray | None = None,
    ) -> None:
        self.kind = kind
        self.measure = float(measure)
        self.threshold = float(threshold)
        self.leg = leg
        self.q = None if q is None else np.array(q, dtype=float)
        where = f" at leg {leg + 1}" if leg is not None else ""
        at = f" (q = {_fmt(self.q)})" if self.q is not None else ""
        super().__init__(
            f"{kind} singularity{where}: measure {self.measure:.3g} is below "
            f"the threshold {self.threshold:.3g}{at}"
        )


class AssemblyError(PlanarPMError):
    """Forward kinematics that does not assemble the closed chain.

    Attributes:
        q_a: The active joint angles [rad].
        guess: The initial platform pose of the Newton iteration.
        pose: The last iterate of the platform pose.
        residual: Max-norm of the loop-closure residual at the last iterate [m].
        iterations: Newton iterations done.

    Args:
        reason: Why the iteration stopped, in words (part of the message).
            The other arguments are the attributes above.
    """

    def __init__(
        self,
        q_a: np.ndarray,
        guess: np.ndarray,
        pose: np.ndarray,
        residual: float,
        iterations: int,
        reason: str,
    ) -> None:
        self.q_a = np.array(q_a, dtype=float)
        self.guess = np.array(guess, dtype=float)
        self.pose = np.array(pose, dtype=float)
        self.residual = float(residual)
        self.iterations = int(iterations)
        super().__init__(
            f"forward kinematics does not assemble for q_a = {_fmt(self.q_a)} "
            f"from guess {_fmt(self.guess)}: {reason} after {iterations} "
            f"iterations (residual {self.residual:.3g} m at {_fmt(self.pose)})"
        )


class UrdfError(PlanarPMError):
    """A URDF that cannot be read or lacks what planar_pm needs.

    Attributes:
        path: The URDF file.
        missing: Names expected but not found.
        found: Names found (joints or frames, as the message says).

    Args:
        reason: What is wrong with the file, in words (part of the message).
            The other arguments are the attributes above.
    """

    def __init__(
        self,
        path: str,
        reason: str,
        missing: Sequence[str] = (),
        found: Sequence[str] = (),
    ) -> None:
        self.path = str(path)
        self.missing = tuple(missing)
        self.found = tuple(found)
        msg = f"URDF {self.path}: {reason}"
        if self.missing:
            msg += f"; missing: {', '.join(self.missing)}"
        if self.found:
            msg += f"; found: {', '.join(self.found)}"
        super().__init__(msg)


class MechanismError(PlanarPMError, ValueError):
    """A URDF plus loop declaration that does not make a usable closed chain.

    Raised when the robot is loaded, never later: a frame or joint the
    declaration names that the model lacks, a mobility (``nv`` minus the rank
    of the loop-closure constraints) that differs from the number of actuated
    joints, a malformed loop file.

    Attributes:
        source: The loop declaration (file path or ``"<memory>"``).
        missing: Names declared but not found in the model.
        found: Names available in the model (for the message).
        mobility: ``nv - rank`` of the closure constraints, when computed.
        n_actuated: The number of declared actuated joints, when known.

    Args:
        reason: What is wrong with the mechanism, in words (part of the message).
            The other arguments are the attributes above.
    """

    def __init__(
        self,
        source: str,
        reason: str,
        missing: Sequence[str] = (),
        found: Sequence[str] = (),
        mobility: int | None = None,
        n_actuated: int | None = None,
    ) -> None:
        self.source = str(source)
        self.missing = tuple(missing)
        self.found = tuple(found)
        self.mobility = mobility
        self.n_actuated = n_actuated
        msg = f"{self.source}: {reason}"
        if self.missing:
            msg += f"; missing: {', '.join(self.missing)}"
        if self.found:
            msg += f". Available: {', '.join(self.found)}"
        super().__init__(msg)


class ReferencePathError(PlanarPMError):
    """A reference trajectory that leaves the workspace or nears a singularity.

    The message names the pose where the cause does not (a singularity
    without its configuration).

    Attributes:
        t: The first time [s] at which the path fails.
        pose: The platform pose there.
        leg: The leg concerned (0-based), or ``None``: a parallel singularity,
            and a serial one where the kind's measure is the whole chain's
            (``[G; J_X]``: every kind but the 3-RRR, whose legs are serial
            chains with their own measure).
        cause: The underlying error (unreachable or singular).
    """

    def __init__(self, t: float, pose: np.ndarray, cause: PlanarPMError) -> None:
        self.t = float(t)
        self.pose = np.array(pose, dtype=float)
        self.leg = getattr(cause, "leg", None)
        self.cause = cause
        where = f", leg {self.leg + 1}" if self.leg is not None else ""
        named = isinstance(cause, UnreachablePoseError) or getattr(cause, "q", None) is not None
        at = "" if named else f" (pose {_fmt(self.pose)})"
        super().__init__(f"reference path fails at t = {self.t:.6g} s{where}: {cause}{at}")


class SimulationError(PlanarPMError):
    """A simulation that diverged or could not go on.

    Attributes:
        result: What was computed up to the failure (a
            :class:`planar_pm.SimResult`), when raised by :func:`planar_pm.simulate`.
        t: Time of the failure [s], if known.

    Args:
        message: The error message.
            The other arguments are the attributes above.
    """

    def __init__(self, message: str, result: object = None, t: float | None = None) -> None:
        self.result = result
        self.t = t
        super().__init__(message)


class ResultFileError(PlanarPMError):
    """A file that is not a readable :class:`planar_pm.SimResult`.

    Attributes:
        path: The file.

    Args:
        reason: Why the file cannot be read, in words (part of the message).
            ``path`` is the attribute above.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = str(path)
        super().__init__(f"{self.path}: not a planar_pm SimResult ({reason})")


class ConfigError(PlanarPMError, ValueError):
    """A run configuration (TOML file or ``--set`` flag) that cannot be used.

    Attributes:
        key: The dotted key concerned (empty when the whole file is bad).
        source: The file or ``"--set"``.

    Args:
        reason: What is wrong with the value, in words; it ends the message.
            The other arguments are the attributes above.
    """

    def __init__(self, key: str, source: str, reason: str) -> None:
        self.key = key
        self.source = source
        where = f"{source}: " if source else ""
        what = f"key {key!r}: " if key else ""
        super().__init__(f"{where}{what}{reason}")


class PlanningError(PlanarPMError):
    """An optimal-control solve (:func:`planar_pm.ocp.plan_motion`) that did not converge.

    Attributes:
        plan: The solver's last iterate (a :class:`planar_pm.ocp.MotionPlan`),
            to look at why.

    Args:
        message: The error message.
            ``plan`` is the attribute above.
    """

    def __init__(self, message: str, plan: object = None) -> None:
        self.plan = plan
        super().__init__(message)
