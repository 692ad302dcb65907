"""What the shipped robot kinds share: a robot built from a parameter object.

A kind is a short module: a frozen parameter dataclass, a URDF and loop-file
writer, optional closed-form kinematics, and a :class:`KindRobot` subclass
naming them. :class:`KindRobot` turns the parameters into the URDF text and
the loop declaration, hands both to the generic core, and maps the kind's
closed forms (joint values by name) onto full configurations.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from planar_pm.core.loops import Loop, LoopDeclaration
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError, InvalidParametersError

TWO_PI = 2.0 * np.pi


# -- what the kinds share besides validation (planar_pm._checks) --------------------


def replace_params(params: Any, **changes: Any) -> Any:
    """A copy of a parameter dataclass with fields changed (validated again)."""
    try:
        return dataclasses.replace(params, **changes)
    except TypeError as exc:
        names = ", ".join(f.name for f in dataclasses.fields(params))
        raise InvalidParametersError(
            "changes", sorted(changes), f"{exc}. Available: {names}"
        ) from None


@runtime_checkable
class KindModule(Protocol):
    """What a kind's module gives (the 3-RRR's is :mod:`planar_pm.robots.rrr3.urdf`).

    Attributes:
        URDF_PATH: The kind's checked-in URDF (``urdf/<name>.urdf``).
    """

    URDF_PATH: Path

    def generate_urdf_text(self, params: Any) -> str:
        """The URDF text of ``params``."""

    def loops_yaml_text(self, params: Any) -> str:
        """The loop file of ``params``."""

    def write_files(self, params: Any, urdf_path: str | Path) -> tuple[Path, ...]:
        """Write the URDF, its loop file (and any meshes); the paths written."""


@runtime_checkable
class Kind(Protocol):
    """A shipped kind as :mod:`planar_pm.robots` sees it: a robot class with these.

    :class:`KindRobot` gives every one of them from ``kind``,
    ``params_type`` and ``module``; the paper's :class:`planar_pm.RRR3Robot`
    implements them over its own constructors. Nothing outside
    :mod:`planar_pm.robots` asks which kind a robot is: it reads these
    attributes (and the core's hooks, :class:`planar_pm.core.hooks.Hooks`).

    Attributes:
        kind: The name :func:`planar_pm.load_robot` takes.
        params_type: The frozen parameter dataclass, with ``default()``.
        module: The kind's files (:class:`KindModule`).
        default_preset: The experiment preset the CLI and the configuration
            files start from: ``"paper"`` for the kind whose comparison is
            the paper's (Figures 5-8 on its circle), ``"demo"`` for the
            others (their demo path, :attr:`planar_pm.KindDefaults.demo`).
        start_label: How figures name the start of a run (``"A0"`` for the
            paper's).
    """

    kind: str
    params_type: Any
    module: Any
    default_preset: str
    start_label: str

    @classmethod
    def default(cls) -> ParallelRobot:
        """The kind's robot with its default parameters."""

    @classmethod
    def from_params(cls, params: Any) -> ParallelRobot:
        """The kind's robot with ``params`` (an instance of :attr:`params_type`)."""

    @classmethod
    def from_own_files(cls, path: Path, declaration: LoopDeclaration) -> ParallelRobot | None:
        """The kind's robot for a URDF whose loop file is the kind's own, or ``None``."""


def declaration(
    params: Any,
    *,
    loops: tuple[tuple[str, str], ...],
    loop_type: str,
    actuated: tuple[str, ...],
    task_frame: str,
    task_coordinates: tuple[str, ...],
    kind: str,
    joint_configuration: Callable[[Any, Any], dict[str, float]],
    **extra: Any,
) -> LoopDeclaration:
    """A kind's loop declaration, with the home pose and every joint there.

    ``home_configuration`` holds every joint at ``params.home`` in the
    kind's default working mode: the start of the generic Newton methods
    when the files are loaded by path (without it they start from zero, and
    reach negative leg lengths or another working mode).

    Args:
        params: The kind's parameters (with ``home``).
        loops: The cut frames, ``(frame_a, frame_b)`` per loop.
        loop_type: ``"3d"`` or ``"6d"``.
        actuated: The actuated joints.
        task_frame: The task frame.
        task_coordinates: Its coordinates (``x``, ``y``, ``phi``).
        kind: The kind's name.
        joint_configuration: ``(params, X) -> {joint: value}``, the kind's
            closed form.
        **extra: More :class:`planar_pm.LoopDeclaration` fields (gravity).
    """
    return LoopDeclaration(
        loops=tuple(Loop(a, b, loop_type) for a, b in loops),
        actuated=actuated,
        task_frame=task_frame,
        task_coordinates=task_coordinates,
        home=tuple(params.home),
        home_configuration={
            k: float(v) for k, v in joint_configuration(params, params.home).items()
        },
        kind=kind,
        **extra,
    )


class KindRobot(ParallelRobot):
    """A shipped kind's robot, from its parameters (a frozen dataclass).

    Subclasses set :attr:`kind`, :attr:`params_type` and :attr:`module`
    (the kind's module, with ``generate_urdf_text(params)``,
    ``loops_yaml_text(params)`` and ``joint_configuration(params, X)``), and
    optionally the closed-form hooks of the core and :attr:`defaults`.

    Args:
        params: The kind's parameters (default: its ``default()``).
    """

    params_type: ClassVar[Any]
    module: ClassVar[ModuleType]
    params: Any
    robot_name: ClassVar[str] = "robot"
    #: The preset of the CLI and the configuration files (:class:`Kind`).
    default_preset: ClassVar[str] = "demo"
    #: How figures name the start of a run.
    start_label: ClassVar[str] = "start"

    @classmethod
    def default(cls) -> KindRobot:
        """The kind's robot with its default parameters."""
        return cls()

    @classmethod
    def from_params(cls, params: Any) -> KindRobot:
        """The kind's robot with ``params`` (checked to be :attr:`params_type`).

        Args:
            params: The kind's parameters.
        """
        return cls(params)

    @classmethod
    def from_own_files(cls, path: Path, declaration: LoopDeclaration) -> KindRobot | None:
        """``None``: a kind's files load as the generic robot (the same model and loops).

        Args:
            path: The URDF.
            declaration: Its loop declaration.
        """
        return None

    def __init__(self, params: Any = None) -> None:
        p = self.params_type.default() if params is None else params
        if not isinstance(p, self.params_type):
            raise InvalidParametersError(
                "params", params, f"expected {self.params_type.__name__} for a {self.kind} robot"
            )
        text = self.module.generate_urdf_text(p)
        decl = LoopDeclaration.from_yaml_text(
            self.module.loops_yaml_text(p), source=f"<{self.kind}>"
        )
        super().__init__(pin.buildModelFromXML(text), decl, name=self.robot_name, urdf_text=text)
        self.params = p
        m = self.model
        self._joint_q = {m.names[j]: m.joints[j].idx_q for j in range(1, m.njoints)}
        self._revolute_q = [
            m.joints[j].idx_q
            for j in range(1, m.njoints)
            if "R" in m.joints[j].shortname().replace("JointModel", "")[:2]
        ]

    @property
    def home_configuration(self) -> np.ndarray:
        """The configuration at the parameters' home pose (nq,), default working mode."""
        return self.configuration_from_values(
            self.module.joint_configuration(self.params, self.params.home)
        )

    # -- records --------------------------------------------------------------------

    def spec(self) -> dict[str, Any]:
        """Kind and parameters (:func:`planar_pm.robot_from_spec` rebuilds the robot)."""
        return {"kind": self.kind, "params": dataclasses.asdict(self.params)}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.kind!r}, nq={self.nq}, n_active={self.n_active})"

    # -- helpers for the closed forms ---------------------------------------------------

    def configuration_from_values(self, values: dict[str, float]) -> np.ndarray:
        """A full configuration (nq,) from joint values by name (missing: 0)."""
        if not isinstance(values, dict):
            raise InvalidInputError("values", values, "expected {joint name: value}")
        q = np.zeros(self.nq)
        for name, v in values.items():
            if name not in self._joint_q:
                raise InvalidInputError(
                    "values", name, f"no joint {name!r}. Available: {', '.join(self._joint_q)}"
                )
            q[self._joint_q[name]] = v
        return q

    def _near(self, q: np.ndarray, q_guess: np.ndarray) -> np.ndarray:
        """``q`` with every revolute coordinate shifted by 2 pi k nearest to ``q_guess``."""
        out = q.copy()
        for idx in self._revolute_q:
            out[idx] += TWO_PI * np.round((q_guess[idx] - q[idx]) / TWO_PI)
        return out
