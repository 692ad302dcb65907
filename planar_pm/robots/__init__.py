"""Robot kinds: a short definition each over the generic core (:mod:`planar_pm.core`).

Shipped kinds, by the names :func:`planar_pm.load_robot` takes:

* ``"3-RRR"``: the paper's robot (:class:`planar_pm.RRR3Robot`, modules
  ``params``, ``urdf``, ``kinematics``, ``analytic`` and ``robot``);
* ``"3-RPR"``: prismatic actuators (:mod:`planar_pm.robots.rpr3`);
* ``"five-bar"``: RR-RR, 2 DOF, in a vertical plane (:mod:`planar_pm.robots.five_bar`).

Adding a kind is one new module (the guide's "Adding a kind"): a frozen
parameter dataclass with ``default()``, ``generate_urdf_text(params)``,
``loops_yaml_text(params)``, ``write_files(params, path)``,
``joint_configuration(params, X)`` and ``URDF_PATH``, and a
``planar_pm.robots._kind.KindRobot`` subclass naming them (``kind``,
``params_type``, ``module``; the recipe is the protocol
``planar_pm.robots._kind.Kind``) with the core's hooks it needs
(:mod:`planar_pm.core.hooks`: ``_ik_closed_form``, ``_pose_program``,
``_fk_closed_form``, ``defaults``, ...); then one line in
:data:`KIND_CLASSES`. The 3-RRR is one entry there like the others.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from planar_pm.core.loops import LoopDeclaration
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import InvalidInputError, InvalidParametersError, MechanismError, UrdfError


def _from_dict(params_type: type, params: Any) -> Any:
    """A kind's parameters from a dict of its fields (a recorded spec), checked."""
    if not isinstance(params, dict):
        return params
    import dataclasses

    names = [f.name for f in dataclasses.fields(params_type)]
    missing = [n for n in names if n not in params]
    unknown = sorted(set(params) - set(names))
    if missing or unknown:
        raise InvalidParametersError(
            "params",
            sorted(params),
            f"a {params_type.__name__} needs every field: missing {missing}, unknown {unknown}. "
            f"Fields: {', '.join(names)}",
        )
    return params_type(**params)


#: Every shipped kind's robot class, by name, as ``"module:Class"`` (imported
#: on first use). Each follows the kinds' recipe (the protocol
#: ``planar_pm.robots._kind.Kind``): the 3-RPR and the five-bar on
#: ``KindRobot``, the paper's 3-RRR on its own constructors. A new kind is
#: one line here.
KIND_CLASSES: dict[str, str] = {
    "3-RRR": "planar_pm.robots.rrr3.robot:RRR3Robot",
    "3-RPR": "planar_pm.robots.rpr3:RPR3Robot",
    "five-bar": "planar_pm.robots.five_bar:FiveBarRobot",
}

#: The kind that the command line and the configuration files default to
#: (the paper's robot).
DEFAULT_KIND = "3-RRR"


def kind_class(name: str) -> Any:
    """The robot class of a shipped kind (it follows the protocol ``planar_pm.robots._kind.Kind``).

    Args:
        name: A key of :data:`KIND_CLASSES`.

    Returns:
        :class:`type`: The class, a subclass of :class:`planar_pm.ParallelRobot`.

    Raises:
        InvalidInputError: An unknown kind.
    """
    if name not in KIND_CLASSES:
        raise InvalidInputError(
            "robot", name, f"unknown robot kind. Available: {', '.join(KIND_CLASSES)}"
        )
    import importlib

    module, cls = KIND_CLASSES[name].split(":")
    return getattr(importlib.import_module(module), cls)


def _kind_constructor(name: str) -> Callable[..., ParallelRobot]:
    def make(params: Any = None) -> ParallelRobot:
        cls = kind_class(name)
        if params is None:
            return cls.default()
        p = _from_dict(cls.params_type, params)
        if not isinstance(p, cls.params_type):
            raise InvalidParametersError(
                "params",
                params,
                f"expected {cls.params_type.__name__} (or a dict of its fields) for a {name} robot",
            )
        return cls.from_params(p)

    make.__name__ = f"load_{name}"
    return make


#: Constructors of the shipped kinds by name, ``KINDS[name](params=None)``.
KINDS: dict[str, Callable[..., ParallelRobot]] = {
    name: _kind_constructor(name) for name in KIND_CLASSES
}


def kind_file_name(name: str) -> str:
    """The file name of a kind's checked-in URDF in ``urdf/`` (its loop file: ``.yaml``).

    Args:
        name: A key of :data:`KIND_CLASSES`.
    """
    return str(kind_class(name).module.URDF_PATH.name)


def write_kind_files(name: str, urdf_path: str | Path, params: Any = None) -> list[Path]:
    """Write a kind's URDF and loop file (and meshes, if it has some) at ``urdf_path``.

    Args:
        name: A key of :data:`KIND_CLASSES`.
        urdf_path: The URDF file to write; the loop file is the same path
            with the suffix ``.yaml``, meshes go beside them.
        params: The kind's parameters (its dataclass); default: the kind's
            own defaults (the paper's for the 3-RRR).

    Returns:
        The files written.
    """
    cls = kind_class(name)
    p = cls.params_type.default() if params is None else params
    return list(cls.module.write_files(p, Path(urdf_path)))


def is_paper_kind(name: object) -> bool:
    """Whether records of kind ``name`` follow the paper's presentation (its circle, ``A0``).

    Records without a kind (``None``) are the paper's, as the first ones were.

    Args:
        name: A kind's name, or ``None``.
    """
    key = DEFAULT_KIND if name is None else str(name)
    return key in KIND_CLASSES and kind_class(key).default_preset == "paper"


def start_label(name: object) -> str:
    """How figures name the start of a run of kind ``name`` (``A0`` for the paper's).

    Args:
        name: A kind's name, or ``None`` (a record without one: the paper's).
    """
    key = DEFAULT_KIND if name is None else str(name)
    return str(kind_class(key).start_label) if key in KIND_CLASSES else "start"


def load_robot(
    name: str | Path, loops: str | Path | None = None, *, params: Any = None
) -> ParallelRobot:
    """A shipped robot kind by name, or any robot from a URDF and its loop file.

    Args:
        name: ``"3-RRR"``, ``"3-RPR"``, ``"five-bar"``, or the path of a URDF
            of the open chain.
        loops: The loop file (YAML) of a URDF; default: the ``.yaml`` of the
            same name beside it. Not for shipped kinds.
        params: A kind's parameters (its dataclass, or a dict of its fields);
            default: the kind's ``default()`` (the paper's for the 3-RRR).

    A URDF whose loop file is the 3-RRR's own (``urdf/planar_3rrr.yaml``) is
    loaded as :class:`planar_pm.RRR3Robot` (its parameters read from the file, the
    paper's fast paths on); any other, a changed 3-RRR declaration included,
    as the generic :class:`planar_pm.ParallelRobot`.

    Raises:
        InvalidInputError: Unknown kind, or ``loops``/``params`` where they do not apply.
        UrdfError: The URDF cannot be read.
        MechanismError: The loop file is missing, bad, or does not fit the model.
    """
    if not isinstance(name, (str, Path)):
        raise InvalidInputError("robot", name, f"expected a kind ({', '.join(KINDS)}) or a path")
    if loops is not None and not isinstance(loops, (str, Path, LoopDeclaration)):
        raise InvalidInputError("loops", loops, "expected a loop file path or a LoopDeclaration")
    key = str(name)
    if key in KINDS:
        if loops is not None:
            raise InvalidInputError("loops", loops, f"the kind {key!r} declares its own loops")
        return KINDS[key](params)
    path = Path(key)
    if path.suffix.lower() != ".urdf" and not path.is_file():
        raise InvalidInputError(
            "robot", key, f"unknown robot kind. Available: {', '.join(KINDS)}, or a .urdf file"
        )
    if params is not None:
        raise InvalidInputError("params", params, "parameters apply to shipped kinds only")
    if not path.is_file():
        raise UrdfError(str(path), "no such file")
    if isinstance(loops, LoopDeclaration):
        decl = loops
    else:
        loop_path = Path(loops) if loops is not None else path.with_suffix(".yaml")
        if loops is None and not loop_path.is_file():
            raise MechanismError(
                str(loop_path),
                f"no loop file given for {path} and none beside it (pass loops=PATH.yaml)",
            )
        decl = LoopDeclaration.from_yaml(loop_path)
    if decl.kind in KIND_CLASSES:  # a kind's own files may load as that kind
        own = kind_class(decl.kind).from_own_files(path, decl)
        if own is not None:
            return own
    return ParallelRobot.from_urdf(path, decl)


def robot_from_spec(spec: dict[str, Any]) -> ParallelRobot:
    """Rebuild a robot from :meth:`planar_pm.ParallelRobot.spec` (e.g. a result's record).

    A shipped kind from its parameters; a robot from files from its recorded
    URDF and loop texts (from the URDF file itself while it exists unchanged,
    so that its meshes are found).

    Args:
        spec: The record: ``kind`` and ``params`` for a shipped kind, or
            ``urdf`` and ``loops`` (texts) and optionally ``urdf_path`` and
            ``name`` for a robot from files.

    Raises:
        InvalidInputError: A spec that names no known kind and carries no URDF.
    """
    if not isinstance(spec, dict):
        raise InvalidInputError("spec", spec, "expected a robot record (a dict)")
    kind = spec.get("kind")
    if kind in KINDS and "params" in spec:
        return KINDS[kind](spec["params"])
    if spec.get("urdf") and spec.get("loops"):
        if not isinstance(spec["urdf"], str) or not isinstance(spec["loops"], str):
            raise InvalidInputError("spec", spec, "urdf and loops must be texts")
        decl = LoopDeclaration.from_yaml_text(spec["loops"], source="<recorded loops>")
        up = spec.get("urdf_path")
        path = Path(up) if isinstance(up, str) and up else None
        if path is not None and path.is_file() and path.read_text(encoding="utf-8") == spec["urdf"]:
            return ParallelRobot.from_urdf(path, decl)  # the same file: its meshes resolve
        return ParallelRobot.from_urdf_text(spec["urdf"], decl, name=spec.get("name"))
    raise InvalidInputError(
        "spec", spec, "a robot record needs a known kind with params, or urdf and loops texts"
    )


__all__ = [
    "DEFAULT_KIND",
    "KINDS",
    "KIND_CLASSES",
    "kind_class",
    "is_paper_kind",
    "kind_file_name",
    "load_robot",
    "robot_from_spec",
    "start_label",
    "write_kind_files",
]
