"""What the shipped robot kinds share: a robot built from a parameter object.

A kind is a short module: a frozen parameter dataclass, a URDF and loop-file
writer, optional closed-form kinematics, and a :class:`KindRobot` subclass
naming them. :class:`KindRobot` turns the parameters into the URDF text and
the loop declaration, hands both to the generic core, and maps the kind's
closed forms (joint values by name) onto full configurations.
"""

from __future__ import annotations

import dataclasses
from types import ModuleType
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from planar_pm.core.loops import LoopDeclaration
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
