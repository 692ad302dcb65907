"""The loop declaration of a closed-chain robot: which frames close which loops.

A URDF can only describe a tree: the *equivalent open chain* of a parallel
robot, its loops virtually cut. The cut is declared beside it in the YAML
format of Gepetto's toolbox-parallel-robots / example-parallel-robots, the
one convention the ecosystem has for loops::

    closed_loop: [[leg1_tip, platform_c1], [leg2_tip, platform_c2]]
    type: [3d, 3d]                 # 3d: the two frames' origins coincide
                                   #     (a revolute cut); 6d: the frames
                                   #     coincide (a cut through a rigid body)
    name_mot: [leg1_active, leg2_active]   # actuated joints, in q_a order

Their loader reads only these three keys. What planar_pm needs beyond them
sits under one extra key that it ignores::

    planar_pm:
      kind: 3-RRR                  # a shipped robot kind (informative)
      task_frame: platform         # the frame whose pose is the task
      task_coordinates: [x, y, phi]   # any of x, y (origin, world axes) and
                                      # phi (rotation about world z), in order
      gravity: [0.0, -9.81, 0.0]   # [m/s^2], world frame; default Pinocchio's
                                   # (0, 0, -9.81): a horizontal plane
      home: [0.5, 0.2887, 1.5708]  # a task pose inside the workspace
      home_configuration: {leg1_active: 0.3, ...}   # joint values [rad, m]:
                                   # a start for Newton's methods (robots
                                   # with no closed form), default all zero

:class:`planar_pm.LoopDeclaration` is the parsed, validated, immutable
form; :meth:`planar_pm.LoopDeclaration.to_yaml` writes it back.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from planar_pm._generated import format_float
from planar_pm._io import read_text
from planar_pm.errors import MechanismError

#: The loop types, ``3d`` (point coincidence) and ``6d`` (frame coincidence).
LOOP_TYPES = ("3d", "6d")
_YAML11_WORDS = {"y", "n", "yes", "no", "on", "off", "true", "false", "null", "~"}

#: Task coordinates a planar task frame may declare.
TASK_COORDINATES = ("x", "y", "phi")


@dataclass(frozen=True)
class Loop:
    """One cut loop: two frames that coincide when the chain is assembled.

    Attributes:
        frame_a: First frame (the constraint's ``joint1`` side).
        frame_b: Second frame.
        type: ``"3d"`` (origins coincide) or ``"6d"`` (whole frames coincide).
    """

    frame_a: str
    frame_b: str
    type: str = "3d"

    @property
    def size(self) -> int:
        """Rows of the constraint before redundant ones are removed (3 or 6)."""
        return 3 if self.type == "3d" else 6


@dataclass(frozen=True)
class LoopDeclaration:
    """The loops, actuated joints and task of a closed-chain robot.

    Attributes:
        loops: The cut loops.
        actuated: Actuated joint names, in the order of ``q_a``.
        task_frame: Frame whose pose is the task, or ``None``.
        task_coordinates: Which of ``x``, ``y``, ``phi`` make the task pose.
        gravity: Gravity in the world frame [m/s^2], or ``None`` for
            Pinocchio's default ``(0, 0, -9.81)``.
        home: A task pose inside the workspace, or ``None``.
        home_configuration: Joint values by name (missing joints: 0), a start
            for Newton's methods.
        kind: Name of the shipped robot kind, if any (informative).
        source: Where the declaration was read from (for messages).
    """

    loops: tuple[Loop, ...]
    actuated: tuple[str, ...]
    task_frame: str | None = None
    task_coordinates: tuple[str, ...] = ()
    gravity: tuple[float, float, float] | None = None
    home: tuple[float, ...] | None = None
    home_configuration: dict[str, float] = field(default_factory=dict)
    kind: str | None = None
    source: str = "<memory>"

    def __post_init__(self) -> None:
        """Validate what can be checked without the model."""
        src = self.source
        if not self.actuated:
            raise MechanismError(src, "name_mot: no actuated joint declared")
        if len(set(self.actuated)) != len(self.actuated):
            raise MechanismError(src, f"name_mot: a joint is named twice: {list(self.actuated)}")
        for loop in self.loops:
            if loop.type not in LOOP_TYPES:
                raise MechanismError(
                    src,
                    f"type {loop.type!r} of loop ({loop.frame_a}, {loop.frame_b}) is not one "
                    f"of {', '.join(LOOP_TYPES)}",
                )
        if (self.task_frame is None) != (not self.task_coordinates):
            raise MechanismError(
                src, "planar_pm: give both task_frame and task_coordinates, or neither"
            )
        bad = [c for c in self.task_coordinates if c not in TASK_COORDINATES]
        if bad or len(set(self.task_coordinates)) != len(self.task_coordinates):
            raise MechanismError(
                src,
                f"planar_pm.task_coordinates {list(self.task_coordinates)}: expected distinct "
                f"entries of {', '.join(TASK_COORDINATES)}",
            )
        if self.home is not None and len(self.home) != len(self.task_coordinates):
            raise MechanismError(
                src,
                f"planar_pm.home has {len(self.home)} values, the task has "
                f"{len(self.task_coordinates)} coordinates",
            )

    # -- reading and writing ---------------------------------------------------

    @classmethod
    def from_yaml(cls, path: str | Path) -> LoopDeclaration:
        """Read a loop file.

        Args:
            path: Path of the loop file (YAML, see :mod:`planar_pm.core.loops`).

        Raises:
            MechanismError: Missing or unreadable file, or malformed content.
        """
        if not isinstance(path, (str, Path)):
            raise MechanismError(repr(path), "expected the loop file's path")
        path = Path(path)
        if not path.is_file():
            raise MechanismError(str(path), "no such loop file")
        text = read_text(path, lambda why: MechanismError(str(path), why))
        return cls.from_yaml_text(text, source=str(path))

    @classmethod
    def from_yaml_text(cls, text: str, source: str = "<memory>") -> LoopDeclaration:
        """Parse the text of a loop file (see the module docstring).

        Args:
            text: The loop file's text (YAML).
            source: Where the text comes from, for the messages (recorded as
                :attr:`source`).

        Raises:
            MechanismError: Not YAML, or keys of the wrong shape.
        """
        if not isinstance(text, str):
            raise MechanismError(
                source, f"expected the loop file's text, got {type(text).__name__}"
            )
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise MechanismError(source, f"not valid YAML: {exc}") from None
        if not isinstance(data, dict):
            raise MechanismError(source, "expected a mapping with closed_loop, type, name_mot")
        return cls.from_dict(data, source)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<memory>") -> LoopDeclaration:
        """Build from the parsed mapping of a loop file.

        Args:
            data: The mapping (``closed_loop``, ``type``, ``name_mot`` and the
                optional ``planar_pm`` block), as ``yaml.safe_load`` gives it.
            source: Where the mapping comes from, for the messages (recorded
                as :attr:`source`).

        Raises:
            MechanismError: A key of the wrong shape, an unknown
                ``planar_pm`` key, or a declaration that does not validate.
        """
        if "closed_loop" not in data:
            raise MechanismError(
                source, "closed_loop: missing (one pair of frame names per cut; [] for none)"
            )
        pairs = data.get("closed_loop", [])
        if pairs is None:
            pairs = []
        if not isinstance(pairs, list) or not all(
            isinstance(p, (list, tuple)) and len(p) == 2 and all(isinstance(f, str) for f in p)
            for p in pairs
        ):
            raise MechanismError(
                source, f"closed_loop: expected a list of frame pairs, got {pairs!r}"
            )
        types = data.get("type", ["3d"] * len(pairs))
        if not isinstance(types, list) or len(types) != len(pairs):
            raise MechanismError(
                source, f"type: expected one of {LOOP_TYPES} per loop ({len(pairs)}), got {types!r}"
            )
        loops = tuple(Loop(a, b, str(t).lower()) for (a, b), t in zip(pairs, types))
        mot = data.get("name_mot")
        if not isinstance(mot, list) or not all(isinstance(m, str) for m in mot):
            raise MechanismError(source, f"name_mot: expected a list of joint names, got {mot!r}")
        extra = data.get("planar_pm")
        extra = {} if extra is None else extra
        if not isinstance(extra, dict):
            raise MechanismError(source, f"planar_pm: expected a mapping, got {extra!r}")
        known = {
            "kind",
            "task_frame",
            "task_coordinates",
            "gravity",
            "home",
            "home_configuration",
        }
        unknown = sorted(set(extra) - known)
        if unknown:
            raise MechanismError(
                source, f"planar_pm: unknown keys {unknown}. Known keys: {', '.join(sorted(known))}"
            )

        def numbers(key: str, n: int | None) -> tuple[float, ...] | None:
            v = extra.get(key)
            if v is None:
                return None
            ok = isinstance(v, list) and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in v
            )
            if not ok or (n is not None and len(v) != n):
                want = f"{n} numbers" if n is not None else "a list of numbers"
                raise MechanismError(source, f"planar_pm.{key}: expected {want}, got {v!r}")
            return tuple(float(x) for x in v)

        gravity = numbers("gravity", 3)
        home_q = extra.get("home_configuration")
        home_q = {} if home_q is None else home_q
        if not isinstance(home_q, dict) or not all(
            isinstance(k, str)
            and isinstance(v, (int, float))
            and not isinstance(v, bool)
            and math.isfinite(float(v))
            for k, v in home_q.items()
        ):
            raise MechanismError(
                source, f"planar_pm.home_configuration: expected joint: value, got {home_q!r}"
            )
        for key in ("kind", "task_frame"):
            if extra.get(key) is not None and not isinstance(extra[key], str):
                raise MechanismError(
                    source, f"planar_pm.{key}: expected a name, got {extra[key]!r}"
                )
        coords = extra.get("task_coordinates")
        coords = [] if coords is None else coords
        if not isinstance(coords, list):
            raise MechanismError(
                source, f"planar_pm.task_coordinates: expected a list, got {coords!r}"
            )
        return cls(
            loops=loops,
            actuated=tuple(mot),
            task_frame=extra.get("task_frame"),
            task_coordinates=tuple(str(c) for c in coords),
            gravity=gravity,  # type: ignore[arg-type]
            home=numbers("home", None),
            home_configuration={k: float(v) for k, v in home_q.items()},
            kind=extra.get("kind"),
            source=source,
        )

    def to_dict(self) -> dict[str, Any]:
        """The mapping of a loop file (the inverse of :meth:`from_dict`)."""
        extra: dict[str, Any] = {}
        if self.kind is not None:
            extra["kind"] = self.kind
        if self.task_frame is not None:
            extra["task_frame"] = self.task_frame
            extra["task_coordinates"] = list(self.task_coordinates)
        if self.gravity is not None:
            extra["gravity"] = list(self.gravity)
        if self.home is not None:
            extra["home"] = list(self.home)
        if self.home_configuration:
            extra["home_configuration"] = dict(self.home_configuration)
        out: dict[str, Any] = {
            "closed_loop": [[loop.frame_a, loop.frame_b] for loop in self.loops],
            "type": [loop.type for loop in self.loops],
            "name_mot": list(self.actuated),
        }
        if extra:
            out["planar_pm"] = extra
        return out

    def to_yaml(self, header: str = "") -> str:
        """The loop file's text; ``header`` becomes leading ``#`` comment lines."""
        lines = [f"# {line}".rstrip() for line in header.splitlines()]
        d = self.to_dict()
        body = [
            "closed_loop: " + _flow(d["closed_loop"]),
            "type: " + _flow(d["type"]),
            "name_mot: " + _flow(d["name_mot"]),
            # read (and required) by toolbox-parallel-robots' loader; unused here
            "joint_name: []",
            "joint_type: []",
        ]
        if "planar_pm" in d:
            body.append("planar_pm:")
            for k, v in d["planar_pm"].items():
                body.append(f"  {k}: {_flow(v)}")
        return "\n".join(lines + body) + "\n"


def _flow(value: Any) -> str:
    """A YAML flow-style rendering (lists inline, floats by :func:`format_float`)."""
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_flow(str(k))}: {_flow(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_flow(v) for v in value) + "]"
    if isinstance(value, float):  # 12 digits, the same on every CPU; 1.0e-05, not 1e-05
        return format_float(value)
    if isinstance(value, str):
        return value if _plain(value) else json.dumps(value)  # JSON strings are YAML
    return str(value)


def _plain(s: str) -> bool:
    """Whether ``s`` survives as a plain YAML scalar (a string, unquoted), in flow style too."""
    if not s or any(c in s for c in ",:[]{}#&*!|>'\"%@`?") or s != s.strip():
        return False
    if s.lower() in _YAML11_WORDS:  # booleans and nulls to some YAML 1.1 parsers
        return False
    try:
        return yaml.safe_load(s) == s
    except yaml.YAMLError:
        return False
