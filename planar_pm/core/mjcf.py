r"""MJCF export: any robot of the core as a MuJoCo model (``<mujoco>`` XML text).

:meth:`planar_pm.ParallelRobot.mjcf_text` and
:meth:`planar_pm.ParallelRobot.write_mjcf` (and ``planar-pm mjcf``) delegate
here. The text is written from the robot's Pinocchio model
(:attr:`planar_pm.ParallelRobot.model`), joint by joint, so that it is the
open chain the library computes with and nothing else:

* **Bodies.** A root body for the URDF's root link (no joint: welded to the
  world), then one body per Pinocchio joint at the joint's placement in its
  parent, with that joint's inertia (mass, centre of mass, full inertia
  matrix at the centre of mass: ``<inertial fullinertia>``; a link fixed to
  it is merged in, as Pinocchio does). ``inertiafromgeom="false"``: geoms
  never add mass. MuJoCo refuses massless moving bodies, so a massless joint
  whose one child sits at the identity placement (a 3-RRR's or 3-RPR's
  platform sliders ``x``, ``y``) is merged into that child: one body carrying
  the joints in Pinocchio's order (``slide x, slide y, hinge z``), which is
  exactly Pinocchio's chain since the placements between them are the
  identity. A massless body that cannot be merged (a child elsewhere, a site
  or a visual on it) is refused unless ``bound_mass`` and ``bound_inertia``
  are given (MuJoCo's ``compiler/boundmass``, ``boundinertia``: a change of
  the dynamics by that much, read back alike by Pinocchio).
* **Joints.** ``RX``/``RY``/``RZ`` and unaligned revolute joints as
  ``hinge``, ``PX``/``PY``/``PZ`` and unaligned prismatic joints as
  ``slide``, each with its axis, at the body's origin; the URDF's position
  limits as ``range`` (when finite). Any other one-coordinate joint (helical)
  has no MJCF mapping and is refused. Bodies come in Pinocchio's
  depth-first order, so ``qpos``/``qvel`` are in Pinocchio's order
  (``qpos[k]`` is ``q[k]``); a model whose joint numbering is not
  depth-first is refused.
* **Loops.** Each ``3d`` loop is a ``<connect site1 site2>`` equality, each
  ``6d`` loop a ``<weld site1 site2>``, between sites at the declaration's
  two frames (both explicit: with ``body1``/``anchor`` MuJoCo would infer the
  second point at ``qpos0``, which is not an assembled configuration). The
  task frame gets a site too.
* **Motors.** A ``motor`` (gear 1) on each actuated joint, in ``q_a`` order
  (``ctrl`` is ``tau_a``), with ``ctrlrange`` and ``forcerange`` ``+-`` the
  URDF's effort limit when it is positive and finite. The URDF's velocity
  limits have no MuJoCo counterpart and are not written.
* **Friction.** The plant's friction law (:class:`planar_pm.Friction`, eq.
  63: ``F = f_c sgn(qd) + f_v qd``) at the actuated joints: ``f_v`` as the
  joint's ``damping`` (exact: a force linear in the rate, evaluated at every
  RK4 stage as the plant's), ``f_c`` as ``frictionloss``. MuJoCo's
  frictionloss is a soft dry-friction *constraint* (solved with the other
  constraints, regularised by ``solreffriction``/``solimpfriction``), not
  eq. 63's exact ``sgn``: close, not identical; and the plant's
  ``smoothing`` (a saturation replacing ``sgn``) has no counterpart.
  Default: the kind's ``robot.defaults.friction``.
* **Visuals.** The geometries of
  :attr:`planar_pm.ParallelRobot.visual_model` (none for a robot built from
  a bare ``pin.Model``) as geoms that change nothing: ``contype="0"
  conaffinity="0"`` (no contact), their own ``group`` (2 by default),
  ``mass="0"`` (and inertias never from geoms). Cylinders, boxes, spheres,
  capsules and ellipsoids as MuJoCo primitives; meshes as ``<asset><mesh>``:
  a mesh file MuJoCo reads (binary STL, OBJ, MSH) by its absolute path, any
  other (an ASCII STL, a COLLADA file, or any mesh of a robot with no URDF
  file, whose meshes live in a temporary folder) inline from the triangles
  Pinocchio loaded (``vertex``/``face``, scale applied).
* **Options.** Pinocchio's gravity; ``timestep`` 1 ms, ``RK4``, the
  ``Newton`` solver at ``tolerance`` 1e-10 with up to 100 iterations.

Constraint softness: MuJoCo's equality constraints are soft. With
``solref = (2 dt, 1)`` (time constant ``2 dt``, the smallest MuJoCo accepts
at step ``dt``, critically damped) and ``solimp = (0.9999, 0.9999, 0.001)``
(the largest impedance it allows), what remains is its regularisation
``R = (1 - d) / d * A_ii`` with ``d = 0.9999``: the constraint forces, and
so the accelerations, are off by about ``(1 - d) / d = 1e-4`` relative at an
assembled state. Measured (``tests/test_mjcf.py``, the guide page "MuJoCo
and Gymnasium"): MuJoCo's actuated accelerations agree with
:meth:`planar_pm.State.forward_dynamics` to a few times 1e-4 relative on
every shipped kind, and the error scales with ``1 - d``.

Pinocchio reads the file back (``pin.buildModelAndLegacyConstraintsFromMJCF``)
into the same open chain (a merged body's joints as one composite joint with
the same coordinates) and the loops as ``RigidConstraintModel``\ s.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from planar_pm._io import write_text
from planar_pm.errors import InvalidInputError, PlanarPMError

if TYPE_CHECKING:
    from planar_pm.core.robot import ParallelRobot

#: Default ``solimp`` of the loop equalities: ``(dmin, dmax, width)`` (see the module docstring).
SOLIMP = (0.9999, 0.9999, 0.001)
#: MuJoCo's integrators (``option/integrator``).
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: MuJoCo's constraint solvers (``option/solver``).
SOLVERS = ("PGS", "CG", "Newton")
#: Mesh file types MuJoCo reads itself (others are written inline).
MESH_FILES = (".stl", ".obj", ".msh")
_MINVAL = 1e-15  # MuJoCo's mjMINVAL: the smallest mass and principal inertia of a moving body
_HINGE = {"RX": (1.0, 0.0, 0.0), "RY": (0.0, 1.0, 0.0), "RZ": (0.0, 0.0, 1.0)}
_SLIDE = {"PX": (1.0, 0.0, 0.0), "PY": (0.0, 1.0, 0.0), "PZ": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class MjcfOptions:
    """The settings of an MJCF export, validated (the keywords of :func:`mjcf_text`).

    Attributes:
        friction: The actuated joints' friction: ``"kind"`` (default: the
            kind's ``robot.defaults.friction``), ``None`` (none), a
            :class:`planar_pm.Friction` (or anything with ``coulomb`` and
            ``viscous``), a tuple ``(coulomb, viscous[, smoothing])``, or a
            sequence of one of those per actuated joint [N m, N m s/rad for
            revolute joints; N, N s/m for prismatic ones]. ``smoothing`` is
            ignored (no counterpart).
        visuals: Write the visual geometries.
        visual_group: The geoms' ``group`` (0 to 5).
        timestep: ``option/timestep`` [s], > 0.
        integrator: One of :data:`INTEGRATORS`.
        solver: One of :data:`SOLVERS`.
        iterations: The solver's iterations at most, >= 1.
        tolerance: The solver's tolerance, >= 0.
        solref: ``(timeconst [s], dampratio)`` of the loop equalities;
            ``None``: ``(2 * timestep, 1)``.
        solimp: ``(dmin, dmax, width[, midpoint, power])`` of the loop
            equalities, ``0 < dmin, dmax < 1``.
        limits: Write the joint ranges and the motors' control and force ranges.
        keyframe: Write a ``<keyframe>`` ``home`` at an assembled configuration
            (the kind's start pose, else the robot's home ``q_a`` assembled):
            MuJoCo's own ``qpos0`` (every joint at zero) leaves the loops
            open, so start from ``mujoco.mj_resetDataKeyframe(m, d, 0)``.
        bound_mass: MuJoCo's ``compiler/boundmass`` [kg], >= 0 (0: none).
        bound_inertia: MuJoCo's ``compiler/boundinertia`` [kg m^2], >= 0.
        name: The model's name (default: the robot's name).
    """

    friction: Any = "kind"
    visuals: bool = True
    visual_group: int = 2
    timestep: float = 1e-3
    integrator: str = "RK4"
    solver: str = "Newton"
    iterations: int = 100
    tolerance: float = 1e-10
    solref: tuple[float, float] | None = None
    solimp: tuple[float, ...] = SOLIMP
    limits: bool = True
    keyframe: bool = True
    bound_mass: float = 0.0
    bound_inertia: float = 0.0
    name: str | None = None

    def __post_init__(self) -> None:
        """Validate every setting (friction against the robot, later)."""
        for key in ("visuals", "limits", "keyframe"):
            if not isinstance(getattr(self, key), bool):
                raise InvalidInputError(key, getattr(self, key), "expected True or False")
        group = self.visual_group
        if isinstance(group, bool) or not isinstance(group, int) or not 0 <= group <= 5:
            raise InvalidInputError("visual_group", group, "expected an integer in [0, 5]")
        _set(self, "timestep", _number("timestep", self.timestep, positive=True))
        for key, choices in (("integrator", INTEGRATORS), ("solver", SOLVERS)):
            if getattr(self, key) not in choices:
                raise InvalidInputError(
                    key, getattr(self, key), f"expected one of {', '.join(choices)}"
                )
        its = self.iterations
        if isinstance(its, bool) or not isinstance(its, int) or its < 1:
            raise InvalidInputError("iterations", its, "expected an integer >= 1")
        for key in ("tolerance", "bound_mass", "bound_inertia"):
            _set(self, key, _number(key, getattr(self, key)))
        if self.solref is not None:
            ref = _numbers("solref", self.solref, (2,))
            if ref[0] <= 0.0 or ref[1] <= 0.0:
                raise InvalidInputError(
                    "solref", self.solref, "expected (timeconst > 0, dampratio > 0)"
                )
            _set(self, "solref", ref)
        imp = _numbers("solimp", self.solimp, (3, 5))
        if not (0.0 < imp[0] < 1.0 and 0.0 < imp[1] < 1.0 and imp[2] >= 0.0):
            raise InvalidInputError(
                "solimp", self.solimp, "expected 0 < dmin < 1, 0 < dmax < 1 and width >= 0"
            )
        _set(self, "solimp", imp)
        if self.name is not None and (not isinstance(self.name, str) or not self.name.strip()):
            raise InvalidInputError("name", self.name, "expected a non-empty string")

    @classmethod
    def of(cls, options: dict[str, Any]) -> MjcfOptions:
        """The options of the keywords ``options``.

        Raises:
            InvalidInputError: An unknown keyword (the message lists the known
                ones), or a value out of its set.
        """
        known = [f.name for f in fields(cls)]
        for key in options:
            if key not in known:
                raise InvalidInputError(
                    "option", key, f"unknown MJCF option {key!r}. Available: {', '.join(known)}"
                )
        return cls(**options)

    @property
    def equality_solref(self) -> tuple[float, float]:
        """The ``solref`` written: the given one, or ``(2 * timestep, 1)``."""
        return self.solref if self.solref is not None else (2.0 * self.timestep, 1.0)


def _set(obj: object, key: str, value: object) -> None:
    object.__setattr__(obj, key, value)


def _number(name: str, value: object, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidInputError(name, value, "expected a number")
    x = float(value)
    if not math.isfinite(x) or x < 0.0 or (positive and x == 0.0):
        raise InvalidInputError(
            name, value, f"expected a finite number {'>' if positive else '>='} 0"
        )
    return x


def _numbers(name: str, value: object, sizes: tuple[int, ...]) -> tuple[float, ...]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.ndim != 1 or arr.size not in sizes or not np.all(np.isfinite(arr)):
        n = " or ".join(str(s) for s in sizes)
        raise InvalidInputError(name, value, f"expected {n} finite numbers")
    return tuple(float(x) for x in arr)


def _frictions(robot: ParallelRobot, spec: object) -> list[tuple[float, float]]:
    """``(coulomb, viscous)`` per actuated joint, from :attr:`MjcfOptions.friction`."""
    n = robot.n_active

    def one(law: object) -> tuple[float, float] | None:
        if hasattr(law, "coulomb") and hasattr(law, "viscous"):
            c, v = law.coulomb, law.viscous
        elif isinstance(law, (tuple, list)) and len(law) in (2, 3):
            c, v = law[0], law[1]
        else:
            return None
        try:
            return _number("friction", c), _number("friction", v)
        except InvalidInputError:
            return None

    if isinstance(spec, str) and spec == "kind":
        law = one(robot.defaults.friction)
        laws = [law] * n
    elif spec is None:
        laws = [(0.0, 0.0)] * n
    elif (law := one(spec)) is not None:
        laws = [law] * n
    elif isinstance(spec, Sequence) and not isinstance(spec, str) and len(spec) == n:
        laws = [one(x) for x in spec]
    else:
        laws = [None]
    if any(law is None for law in laws):
        raise InvalidInputError(
            "friction",
            spec,
            '"kind", None, a Friction or (coulomb, viscous[, smoothing]) with finite '
            f"coefficients >= 0, or {n} of them (one per actuated joint)",
        )
    return [law for law in laws if law is not None]


# -- the text -----------------------------------------------------------------------------


def _fmt(values: object) -> str:
    return " ".join(repr(float(x)) for x in np.asarray(values, dtype=float).ravel())


def _place(el: ET.Element, M: pin.SE3) -> None:
    """``pos`` (and ``quat`` ``w x y z`` unless the rotation is the identity) of ``M``."""
    el.set("pos", _fmt(M.translation))
    if not np.array_equal(M.rotation, np.eye(3)):
        qu = pin.Quaternion(M.rotation)
        qu.normalize()
        el.set("quat", _fmt([qu.w, qu.x, qu.y, qu.z]))


def _short(model: pin.Model, j: int) -> str:
    return model.joints[j].shortname().replace("JointModel", "")


def _joint(model: pin.Model, j: int) -> tuple[str, tuple[float, ...]]:
    """MuJoCo's ``(type, axis)`` of Pinocchio joint ``j``."""
    short = _short(model, j)
    if short in _HINGE:
        return "hinge", _HINGE[short]
    if short in _SLIDE:
        return "slide", _SLIDE[short]
    if short in ("RevoluteUnaligned", "PrismaticUnaligned"):
        axis = np.asarray(model.joints[j].extract().axis, dtype=float)
        return ("hinge" if short[0] == "R" else "slide"), tuple(float(a) for a in axis)
    raise InvalidInputError(
        "robot",
        model.names[j],
        f"joint {model.names[j]!r} is a {model.joints[j].shortname()}, which has no MJCF "
        "mapping: MuJoCo's hinge and slide take revolute (RX, RY, RZ, unaligned) and "
        "prismatic (PX, PY, PZ, unaligned) joints only",
    )


def _link_name(model: pin.Model, j: int) -> str:
    """The URDF link carried by joint ``j`` (its BODY frame at the joint), else the joint's name."""
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == j and f.placement.isIdentity():
            return str(f.name)
    return "base" if j == 0 else str(model.names[j])


def _massless(Y: pin.Inertia) -> bool:
    return bool(Y.mass == 0.0 and not np.any(Y.inertia))


def _readable_mesh(path: str, robot: ParallelRobot) -> bool:
    """Whether MuJoCo reads the mesh file ``path`` and it outlives the robot.

    A robot with no URDF file (built from text or parameters) wrote its
    meshes into a temporary folder of its own: those are written inline.
    """
    p = Path(path)
    if robot.urdf_path is None or p.suffix.lower() not in MESH_FILES or not p.is_file():
        return False
    if p.suffix.lower() == ".stl":  # MuJoCo reads binary STL only
        with p.open("rb") as fh:
            head = fh.read(84)
        n = int.from_bytes(head[80:84], "little") if len(head) == 84 else -1
        return p.stat().st_size == 84 + 50 * n
    return True


def _geom(
    g: pin.GeometryObject, robot: ParallelRobot, group: int, assets: ET.Element
) -> ET.Element:
    """The ``<geom>`` of one visual (and its ``<mesh>`` asset)."""
    geo = g.geometry
    kind = type(geo).__name__
    el = ET.Element("geom", name=g.name)
    if kind == "Cylinder":
        el.set("type", "cylinder")
        el.set("size", _fmt([geo.radius, geo.halfLength]))
    elif kind == "Capsule":
        el.set("type", "capsule")
        el.set("size", _fmt([geo.radius, geo.halfLength]))
    elif kind == "Box":
        el.set("type", "box")
        el.set("size", _fmt(geo.halfSide))
    elif kind == "Sphere":
        el.set("type", "sphere")
        el.set("size", _fmt([geo.radius]))
    elif kind == "Ellipsoid":
        el.set("type", "ellipsoid")
        el.set("size", _fmt(geo.radii))
    elif kind.startswith("BVHModel"):
        mesh = ET.SubElement(assets, "mesh", name=f"{g.name}_mesh")
        path = str(g.meshPath)
        if _readable_mesh(path, robot):
            mesh.set("file", str(Path(path).resolve()))
            scale = np.asarray(g.meshScale, dtype=float)
            if not np.array_equal(scale, np.ones(3)):
                mesh.set("scale", _fmt(scale))
        else:  # the triangles Pinocchio loaded (scaled already)
            vertices = np.asarray(geo.vertices(), dtype=float)
            tris = [geo.tri_indices(i) for i in range(geo.num_tris)]
            faces = [[int(t[k]) for k in range(3)] for t in tris]
            if not len(vertices) or not faces:
                raise InvalidInputError("visuals", g.name, f"visual {g.name!r}: an empty mesh")
            mesh.set("vertex", _fmt(vertices))
            mesh.set("face", " ".join(str(i) for f in faces for i in f))
        mesh.set("inertia", "shell")  # visuals only: never fails on a flat mesh
        el.set("type", "mesh")
        el.set("mesh", mesh.get("name", ""))
    else:
        raise InvalidInputError(
            "visuals",
            g.name,
            f"visual {g.name!r} is a {kind}, which has no MJCF geom here (cylinder, capsule, "
            "box, sphere, ellipsoid, mesh); export with visuals=False",
        )
    _place(el, g.placement)
    el.set("rgba", " ".join(f"{float(c):.6g}" for c in g.meshColor))  # float32 colours
    el.set("contype", "0")
    el.set("conaffinity", "0")
    el.set("group", str(group))
    el.set("mass", "0")
    return el


def _inertial(body: ET.Element, Y: pin.Inertia) -> None:
    """``<inertial>``: mass, centre of mass and the inertia at it, in the body's frame."""
    J = Y.inertia  # at the centre of mass [kg m^2]
    el = ET.SubElement(body, "inertial", pos=_fmt(Y.lever), mass=repr(float(Y.mass)))
    if np.array_equal(J, np.diag(np.diag(J))):  # MuJoCo's fullinertia must be definite
        el.set("diaginertia", _fmt(np.diag(J)))
    else:
        el.set("fullinertia", _fmt([J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]))


def _check_inertia(name: str, Y: pin.Inertia, opts: MjcfOptions) -> None:
    """What MuJoCo's compiler asks of a moving body, checked first for a clear message."""
    mass = max(float(Y.mass), opts.bound_mass)
    moments = np.maximum(np.linalg.eigvalsh(Y.inertia), opts.bound_inertia)
    if mass < _MINVAL or moments.min() < _MINVAL:
        raise InvalidInputError(
            "robot",
            name,
            f"body {name!r} moves but has no mass or a zero principal inertia, which MuJoCo "
            "refuses (and it cannot be merged into its child: a massless joint merges only "
            "into its one child at the identity placement, with no site or visual on it); "
            "give its link a mass and inertia, or export with bound_mass and bound_inertia",
        )
    a, b, c = np.sort(moments)
    if a + b < c * (1.0 - 1e-12):
        raise InvalidInputError(
            "robot",
            name,
            f"body {name!r}: principal inertias {a:.6g}, {b:.6g}, {c:.6g} kg m^2 break the "
            "triangle inequality A + B >= C, which MuJoCo requires of a physical body; give "
            "its link a full (physical) inertia in the URDF",
        )


def mjcf_text(robot: ParallelRobot, **options: Any) -> str:
    """The MJCF text of ``robot`` (the body of :meth:`planar_pm.ParallelRobot.mjcf_text`).

    See the module docstring for what is written and how.

    Args:
        robot: Any robot of the core (:class:`planar_pm.ParallelRobot`).
        **options: The settings of :class:`MjcfOptions` (friction, visuals,
            timestep, integrator, solver, iterations, tolerance, solref,
            solimp, limits, keyframe, bound_mass, bound_inertia, name).

    Raises:
        InvalidInputError: An unknown option or a bad value; a joint with no
            MJCF mapping; a massless moving body that cannot be merged; an
            inertia MuJoCo refuses; a visual with no MJCF geom; a joint
            numbering that is not depth-first.
    """
    opts = MjcfOptions.of(options)
    frictions = _frictions(robot, opts.friction)
    model = robot.model
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    order: list[int] = []
    stack = list(reversed(children[0]))
    while stack:  # depth first, children in index order: MuJoCo's qpos order
        j = stack.pop()
        order.append(j)
        stack += reversed(children[j])
    if order != list(range(1, model.njoints)) or model.nq != model.nv:
        raise InvalidInputError(
            "robot",
            robot.name,
            "its joints are not numbered depth first (as a URDF gives them): MuJoCo's qpos "
            "would not be in Pinocchio's order",
        )
    for j in range(1, model.njoints):
        _joint(model, j)  # every joint maps, or the error names it
    # what hangs on each joint: sites (loop and task frames) and visuals
    sites: dict[int, dict[str, pin.SE3]] = {j: {} for j in range(model.njoints)}
    frames = [f for lp in robot.declaration.loops for f in (lp.frame_a, lp.frame_b)]
    if robot.declaration.task_frame is not None:
        frames.append(robot.declaration.task_frame)
    for name in dict.fromkeys(frames):
        f = model.frames[model.getFrameId(name)]
        sites[f.parentJoint][name] = f.placement
    visuals: dict[int, list[pin.GeometryObject]] = {j: [] for j in range(model.njoints)}
    if opts.visuals and (robot.urdf_path is not None or robot.urdf_text):
        try:
            geometries = robot.visual_model.geometryObjects
        except (ValueError, RuntimeError) as exc:  # Pinocchio's: a mesh it cannot read
            raise InvalidInputError(
                "visuals",
                robot.name,
                f"Pinocchio cannot load the URDF's visuals ({exc}); export with visuals=False",
            ) from exc
        for g in geometries:
            visuals[g.parentJoint].append(g)
    merged_into: dict[int, int] = {}
    for j in range(1, model.njoints):
        kids = children[j]
        if (
            _massless(model.inertias[j])
            and len(kids) == 1
            and model.jointPlacements[kids[0]].isIdentity()
            and not sites[j]
            and not visuals[j]
        ):
            merged_into[j] = kids[0]
    active = dict(zip(robot.active_joints, frictions))

    root = ET.Element("mujoco", model=opts.name or robot.name)
    compiler = ET.SubElement(
        root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false"
    )
    if opts.bound_mass > 0.0:
        compiler.set("boundmass", repr(opts.bound_mass))
    if opts.bound_inertia > 0.0:
        compiler.set("boundinertia", repr(opts.bound_inertia))
    ET.SubElement(
        root,
        "option",
        timestep=repr(opts.timestep),
        integrator=opts.integrator,
        solver=opts.solver,
        iterations=str(opts.iterations),
        tolerance=repr(opts.tolerance),
        gravity=_fmt(model.gravity.linear),
    )
    assets = ET.Element("asset")
    world = ET.SubElement(root, "worldbody")

    def site_elements(body: ET.Element, j: int) -> None:
        for name, M in sites[j].items():
            el = ET.SubElement(body, "site", name=name)
            _place(el, M)

    def geom_elements(body: ET.Element, j: int) -> None:
        for g in visuals[j]:
            body.append(_geom(g, robot, opts.visual_group, assets))

    def body_element(parent: ET.Element, j: int) -> None:
        chain = [j]
        while chain[-1] in merged_into:
            chain.append(merged_into[chain[-1]])
        last = chain[-1]
        name = _link_name(model, last)
        body = ET.SubElement(parent, "body", name=name)
        _place(body, model.jointPlacements[j])
        Y = model.inertias[last]
        _check_inertia(name, Y, opts)
        _inertial(body, Y)
        for k in chain:
            kind, axis = _joint(model, k)
            jn = str(model.names[k])
            el = ET.SubElement(body, "joint", name=jn, type=kind, axis=_fmt(axis))
            iq = model.joints[k].idx_q
            lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            if opts.limits and math.isfinite(lo) and math.isfinite(hi) and lo < hi:
                el.set("range", _fmt([lo, hi]))
            if jn in active:
                coulomb, viscous = active[jn]
                if viscous > 0.0:
                    el.set("damping", repr(viscous))
                if coulomb > 0.0:
                    el.set("frictionloss", repr(coulomb))
        site_elements(body, last)
        geom_elements(body, last)
        for k in children[last]:
            body_element(body, k)

    base = ET.SubElement(world, "body", name=_link_name(model, 0))
    _inertial(base, model.inertias[0])
    site_elements(base, 0)
    geom_elements(base, 0)
    for j in children[0]:
        body_element(base, j)
    if len(assets):
        root.insert(2, assets)
    equality = ET.SubElement(root, "equality")
    for i, lp in enumerate(robot.declaration.loops):
        ET.SubElement(
            equality,
            "connect" if lp.type == "3d" else "weld",
            name=f"loop{i + 1}",
            site1=lp.frame_a,
            site2=lp.frame_b,
            solref=_fmt(opts.equality_solref),
            solimp=_fmt(opts.solimp),
        )
    if opts.keyframe:
        q_home = _assembled_home(robot)
        if q_home is not None:
            keys = ET.SubElement(root, "keyframe")
            ET.SubElement(keys, "key", name="home", qpos=_fmt(q_home))
    actuator = ET.SubElement(root, "actuator")
    for jn in robot.active_joints:
        el = ET.SubElement(actuator, "motor", name=jn, joint=jn, gear="1")
        effort = float(model.effortLimit[model.joints[model.getJointId(jn)].idx_v])
        if opts.limits and math.isfinite(effort) and effort > 0.0:
            el.set("ctrlrange", _fmt([-effort, effort]))
            el.set("forcerange", _fmt([-effort, effort]))
    ET.indent(root, space="  ")
    what = repr(robot).replace("--", "- -")  # a comment holds no "--"
    comment = (
        f"<!-- Written by planar_pm (planar_pm.core.mjcf) from {what}: the open chain, "
        "its loops as equalities between sites, motors on the actuated joints; qpos and "
        "qvel in Pinocchio's order, ctrl in the order of q_a. -->\n"
    )
    return comment + ET.tostring(root, encoding="unicode") + "\n"


def _assembled_home(robot: ParallelRobot) -> np.ndarray | None:
    """An assembled configuration for the keyframe (``None``: none found).

    The kind's start pose's, else the home configuration's ``q_a`` with the
    loops closed from there.
    """
    start = robot.defaults.start
    if start is not None and robot.has_task:
        try:
            return np.asarray(robot.start_configuration(start), dtype=float)
        except PlanarPMError:
            pass
    home = np.asarray(robot.home_configuration, dtype=float)
    try:  # the home configuration's actuated coordinates, the loops closed from there
        return np.asarray(
            robot.full_configuration(home[robot.active_index], q_guess=home), dtype=float
        )
    except PlanarPMError:
        return None


def write_mjcf(robot: ParallelRobot, path: str | Path, **options: Any) -> Path:
    """Write :func:`mjcf_text` to ``path`` atomically.

    The body of :meth:`planar_pm.ParallelRobot.write_mjcf`.

    Args:
        robot: Any robot of the core.
        path: The file to write (``.xml``); its folder is made if absent.
        **options: As :func:`mjcf_text`.

    Returns:
        The path written.

    Raises:
        InvalidInputError: ``path`` is not a path, or as :func:`mjcf_text`.
    """
    if not isinstance(path, (str, Path)) or not str(path):
        raise InvalidInputError("path", path, "expected the path of the MJCF file to write")
    if Path(path).is_dir():
        raise InvalidInputError("path", str(path), "is a folder: give a file name")
    text = mjcf_text(robot, **options)
    return write_text(path, text)
