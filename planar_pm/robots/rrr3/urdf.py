"""The URDF of the equivalent open chain: write it from parameters, read it back.

The closed chain of the 3-RRR manipulator is cut, virtually, at the three
platform joints C1..C3 (paper, Figure 2). What is left is a tree that URDF can
describe: three two-link legs hanging from the base, and the platform as a
planar body on its own 3-DOF chain ``base -> platform_x (prismatic x) ->
platform_y (prismatic y) -> platform_phi (revolute z)``. The cut is marked by
two frames per loop that coincide when the chain is assembled: ``leg{i}_tip``
at the end of link 2 and ``platform_c{i}`` on the platform.

Names (``i`` = 1, 2, 3):

=========================  ==========  ======================================
name                       kind        what
=========================  ==========  ======================================
``leg{i}_active``          joint       actuated revolute at ``A_i``, angle
                                       ``q_ai`` from the x axis
``leg{i}_passive``         joint       elbow revolute at ``B_i``, angle
                                       ``q_pi`` relative to link 1
``leg{i}_link1/2``         link        the two links of leg ``i``
``leg{i}_tip``             frame       end of link 2, the leg's side of ``C_i``
``platform_x/y/phi``       joints      the platform pose ``X = (x_P, y_P, phi)``
``platform``               link        the platform body, origin at ``P``
``platform_c{i}``          frame       ``C_i`` on the platform
=========================  ==========  ======================================

The file is generated with yourdfpy from :class:`planar_pm.RRR3Params`
(:func:`write_urdf`) and the checked-in ``urdf/planar_3rrr.urdf`` must equal
what :func:`generate_urdf_text` gives for ``RRR3Params.paper()`` (a test
checks it). :func:`read_params` reads the parameters of any URDF that follows
this structure, so editing masses or lengths in the file drives everything.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy

from planar_pm._generated import round_float_tokens
from planar_pm._io import read_text, write_text
from planar_pm.core.loops import Loop, LoopDeclaration
from planar_pm.errors import UrdfError
from planar_pm.robots._urdf import (
    _BASE_RADIUS,
    _JOINT_RADIUS,
    _LINK_RADIUS,
    _PLATE_THICKNESS,
    TRAVEL_LIMIT,
    URDF_DIR,
    _fixed,
    _origin,
    _planar_inertial,
    _revolute,
    material,
    urdf_text,
    write_pair,
)
from planar_pm.robots.rrr3.params import RRR3Params

#: The checked-in URDF of the paper's robot.
PAPER_URDF = URDF_DIR / "planar_3rrr.urdf"
#: Mesh of the platform plate, relative to the URDF's directory.
PLATFORM_MESH = "meshes/platform.stl"

ROBOT_NAME = "planar_3rrr"
BASE_LINK = "base"

#: Joint names, by role, in the paper's coordinate order [q_a, q_p, X].
ACTIVE_JOINTS = ("leg1_active", "leg2_active", "leg3_active")
PASSIVE_JOINTS = ("leg1_passive", "leg2_passive", "leg3_passive")
PLATFORM_JOINTS = ("platform_x", "platform_y", "platform_phi")
PAPER_JOINT_ORDER = ACTIVE_JOINTS + PASSIVE_JOINTS + PLATFORM_JOINTS
#: Frames that close the three loops, on the leg side of ``C_i``.
TIP_FRAMES = ("leg1_tip", "leg2_tip", "leg3_tip")
#: Frames that close the three loops, on the platform side of ``C_i``.
PLATFORM_FRAMES = ("platform_c1", "platform_c2", "platform_c3")


_COLORS = {
    "base": (0.35, 0.35, 0.38, 1.0),
    "link1": (0.85, 0.45, 0.10, 1.0),
    "link2": (0.20, 0.45, 0.80, 1.0),
    "platform": (0.25, 0.65, 0.30, 1.0),
}


def _material(name: str) -> yourdfpy.Material:
    return material(name, _COLORS[name])


def _rod(name: str, length: float, material: str) -> list[yourdfpy.Visual]:
    """A cylinder along the link's x axis and a disc marking its joint."""
    return [
        yourdfpy.Visual(
            name=f"{name}_rod",
            origin=_origin((length / 2.0, 0.0, 0.0), (0.0, math.pi / 2.0, 0.0)),
            geometry=yourdfpy.Geometry(
                cylinder=yourdfpy.Cylinder(radius=_LINK_RADIUS, length=length)
            ),
            material=_material(material),
        ),
        yourdfpy.Visual(
            name=f"{name}_joint",
            origin=_origin((0.0, 0.0, 0.0)),
            geometry=yourdfpy.Geometry(
                cylinder=yourdfpy.Cylinder(radius=_JOINT_RADIUS, length=0.02)
            ),
            material=_material(material),
        ),
    ]


def platform_mesh_vertices(params: RRR3Params) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (6, 3) [m] and faces (8, 3) of the triangular platform plate.

    The plate's corners are the attachment points ``C_i`` in the platform frame.

    Args:
        params: The robot (its ``l3`` and ``psi`` place the corners).

    Returns:
        The pair ``(vertices, faces)``, vertices (6, 3) [m] (the bottom corners
        then the top ones) and faces (8, 3) (vertex indices, counter-clockwise
        seen from outside).
    """
    corners = np.array([[r * math.cos(a), r * math.sin(a)] for r, a in zip(params.l3, params.psi)])
    h = _PLATE_THICKNESS / 2.0
    vertices = np.vstack(
        [np.column_stack([corners, np.full(3, -h)]), np.column_stack([corners, np.full(3, h)])]
    )
    # Orient faces counter-clockwise seen from outside, whatever the corner order.
    (ux, uy), (vx, vy) = corners[1] - corners[0], corners[2] - corners[0]
    ccw = ux * vy - uy * vx > 0
    a, b = (1, 2) if ccw else (2, 1)
    faces = [[0, b, a], [3, 3 + a, 3 + b]]
    for j in range(3):
        k = (j + 1) % 3 if ccw else (j + 2) % 3
        faces += [[j, k, 3 + k], [j, 3 + k, 3 + j]]
    return vertices, np.array(faces)


def generate_platform_mesh_text(params: RRR3Params) -> str:
    """The platform plate as an ASCII STL (the text of ``meshes/platform.stl``), 12 digits.

    Args:
        params: The robot (see :func:`platform_mesh_vertices`).
    """
    import trimesh

    vertices, faces = platform_mesh_vertices(params)
    text = trimesh.Trimesh(vertices=vertices, faces=faces, process=False).export(
        file_type="stl_ascii"
    )
    return round_float_tokens(str(text))  # the same text on every CPU


def build_urdf(params: RRR3Params) -> yourdfpy.URDF:
    """The equivalent open chain of ``params`` as a yourdfpy URDF object.

    Args:
        params: The robot.

    Returns:
        ``yourdfpy.URDF``: The open chain, meshes not loaded.
    """
    links = [
        yourdfpy.Link(
            name=BASE_LINK,
            visuals=[
                yourdfpy.Visual(
                    name=f"base_a{i + 1}",
                    origin=_origin((x, y, -0.02)),
                    geometry=yourdfpy.Geometry(
                        cylinder=yourdfpy.Cylinder(radius=_BASE_RADIUS, length=0.02)
                    ),
                    material=_material("base"),
                )
                for i, (x, y) in enumerate(params.base)
            ],
        )
    ]
    joints = []
    for i in range(3):
        leg = f"leg{i + 1}"
        link1, link2, tip = f"{leg}_link1", f"{leg}_link2", f"{leg}_tip"
        ax, ay = params.base[i]
        links += [
            yourdfpy.Link(
                name=link1,
                inertial=_planar_inertial(params.m1[i], params.I1[i], params.lc1[i]),
                visuals=_rod(link1, params.l1[i], "link1"),
            ),
            yourdfpy.Link(
                name=link2,
                inertial=_planar_inertial(params.m2[i], params.I2[i], params.lc2[i]),
                visuals=_rod(link2, params.l2[i], "link2"),
            ),
            yourdfpy.Link(name=tip),
        ]
        joints += [
            _revolute(ACTIVE_JOINTS[i], BASE_LINK, link1, (ax, ay, 0.0)),
            _revolute(PASSIVE_JOINTS[i], link1, link2, (params.l1[i], 0.0, 0.0)),
            _fixed(f"{tip}_joint", link2, tip, (params.l2[i], 0.0, 0.0)),
        ]
    links += [
        yourdfpy.Link(name="platform_x_slider"),
        yourdfpy.Link(name="platform_y_slider"),
        yourdfpy.Link(
            name="platform",
            inertial=_planar_inertial(params.mp, params.Ip, 0.0),
            visuals=[
                yourdfpy.Visual(
                    name="platform_plate",
                    origin=_origin((0.0, 0.0, 0.0)),
                    geometry=yourdfpy.Geometry(mesh=yourdfpy.Mesh(filename=PLATFORM_MESH)),
                    material=_material("platform"),
                )
            ],
        ),
    ]
    for name, parent, child, axis in (
        ("platform_x", BASE_LINK, "platform_x_slider", (1.0, 0.0, 0.0)),
        ("platform_y", "platform_x_slider", "platform_y_slider", (0.0, 1.0, 0.0)),
    ):
        joints.append(
            yourdfpy.Joint(
                name=name,
                type="prismatic",
                parent=parent,
                child=child,
                origin=_origin((0.0, 0.0, 0.0)),
                axis=np.array(axis),
                limit=yourdfpy.Limit(
                    effort=1e3, velocity=1e2, lower=-TRAVEL_LIMIT, upper=TRAVEL_LIMIT
                ),
            )
        )
    joints.append(_revolute("platform_phi", "platform_y_slider", "platform", (0.0, 0.0, 0.0)))
    for i in range(3):
        frame = PLATFORM_FRAMES[i]
        r, a = params.l3[i], params.psi[i]
        links.append(yourdfpy.Link(name=frame))
        joints.append(
            _fixed(f"{frame}_joint", "platform", frame, (r * math.cos(a), r * math.sin(a), 0.0))
        )
    robot = yourdfpy.Robot(
        name=ROBOT_NAME,
        links=links,
        joints=joints,
        materials=[_material(name) for name in _COLORS],
    )
    return yourdfpy.URDF(
        robot=robot,
        build_scene_graph=False,
        load_meshes=False,
        filename_handler=lambda name: name,
    )


def generate_urdf_text(params: RRR3Params) -> str:
    """The URDF text for ``params``, as :func:`write_urdf` writes it.

    Args:
        params: The robot.
    """
    return urdf_text(
        build_urdf(params),
        " Generated by planar_pm.robots.rrr3.urdf.write_urdf from planar_pm.RRR3Params. "
        "The equivalent open chain of a 3-RRR planar parallel manipulator: "
        "loops cut at C1..C3 (frames leg{i}_tip and platform_c{i}). ",
    )


#: The 3-RRR's loop declaration (its file is ``urdf/planar_3rrr.yaml``).
LOOPS = LoopDeclaration(
    loops=tuple(Loop(t, c, "3d") for t, c in zip(TIP_FRAMES, PLATFORM_FRAMES)),
    actuated=ACTIVE_JOINTS,
    task_frame="platform",
    task_coordinates=("x", "y", "phi"),
    kind="3-RRR",
)


#: The paper's URDF, checked in (as every kind's module has, ``KindModule``).
URDF_PATH = PAPER_URDF


def loops_yaml_text(params: RRR3Params | None = None) -> str:
    """The 3-RRR's loop file (the same for every :class:`planar_pm.RRR3Params`).

    Args:
        params: Any parameters (ignored: the loops are the same for all).
    """
    return LOOPS.to_yaml(
        "Generated by planar_pm.robots.rrr3.urdf.write_urdf: the loop closures of the 3-RRR\n"
        "URDF of the same name (format of Gepetto's example-parallel-robots; planar_pm's\n"
        "keys under planar_pm)."
    )


def write_urdf(params: RRR3Params, path: str | Path) -> Path:
    """Write the URDF of ``params``, its platform mesh and its loop file, atomically.

    The mesh goes to ``meshes/platform.stl`` beside the URDF, the loop file
    to the ``.yaml`` of the same name.

    Args:
        params: The robot.
        path: The URDF file to write.

    Returns:
        The path of the URDF written.
    """
    path = Path(path)
    write_text(path.parent / PLATFORM_MESH, generate_platform_mesh_text(params))
    write_pair(path, generate_urdf_text(params), loops_yaml_text())
    return path


def write_files(params: RRR3Params, urdf_path: str | Path) -> tuple[Path, Path, Path]:
    """:func:`write_urdf`, returning every file written (URDF, loop file, mesh).

    Args:
        params: The robot.
        urdf_path: The URDF file to write.
    """
    path = write_urdf(params, urdf_path)
    return path, path.with_suffix(".yaml"), path.parent / PLATFORM_MESH


def _xy(T: np.ndarray | None) -> tuple[float, float, float]:
    if T is None:
        return (0.0, 0.0, 0.0)
    return (float(T[0, 3]), float(T[1, 3]), float(T[2, 3]))


def _rotation_free(T: np.ndarray | None) -> bool:
    return T is None or bool(np.allclose(T[:3, :3], np.eye(3), atol=1e-12))


def read_params(path: str | Path) -> RRR3Params:
    """Read :class:`planar_pm.RRR3Params` from a URDF of the equivalent open chain.

    The file must have the joints ``leg{i}_active``, ``leg{i}_passive``
    (revolute about z), ``platform_x``, ``platform_y`` (prismatic along x, y),
    ``platform_phi`` (revolute about z), and the links ``leg{i}_tip`` and
    ``platform_c{i}``, each fixed to link 2 of leg ``i`` and to the platform.
    Lengths come from joint origins, masses, centres of mass and ``izz`` from
    the inertials. Everything else in the file (visuals, limits) is ignored.

    Args:
        path: The URDF file.

    Raises:
        UrdfError: The file cannot be parsed or lacks the expected structure.
        InvalidParametersError: The values read do not make a valid robot.
    """
    path = Path(path)
    if not path.is_file():
        raise UrdfError(str(path), "no such file")
    from lxml import etree

    read_text(path, lambda why: UrdfError(str(path), why))  # a folder, binary, not UTF-8
    try:  # XML first: yourdfpy reports a non-XML file as "NoneType" and prints to stderr
        root = etree.parse(str(path)).getroot()
    except (etree.XMLSyntaxError, OSError) as exc:
        raise UrdfError(str(path), f"not XML: {exc}") from None
    if root.tag != "robot":
        raise UrdfError(str(path), f"not a URDF: the root element is <{root.tag}>, not <robot>")
    import contextlib
    import io

    try:
        with contextlib.redirect_stderr(io.StringIO()):
            urdf = yourdfpy.URDF.load(
                str(path), build_scene_graph=False, load_meshes=False, filename_handler=lambda n: n
            )
    except Exception as exc:  # yourdfpy and lxml raise many kinds
        raise UrdfError(str(path), f"cannot parse: {exc}") from exc
    robot = urdf.robot
    joints = {j.name: j for j in robot.joints}
    links = {link.name: link for link in robot.links}
    by_child = {j.child: j for j in robot.joints}

    missing = [n for n in PAPER_JOINT_ORDER if n not in joints]
    if missing:
        raise UrdfError(
            str(path),
            "missing expected joints",
            missing=missing,
            found=sorted(joints),
        )
    missing = [f for f in TIP_FRAMES + PLATFORM_FRAMES if f not in by_child]
    if missing:
        raise UrdfError(
            str(path), "missing expected frames (links)", missing=missing, found=sorted(links)
        )

    def expect(
        joint: yourdfpy.Joint, kind: tuple[str, ...], axis: tuple[float, float, float] | None
    ) -> None:
        if joint.type not in kind:
            raise UrdfError(
                str(path), f"joint {joint.name!r} must be {' or '.join(kind)}, is {joint.type!r}"
            )
        if axis is not None:
            a = np.array([1.0, 0.0, 0.0] if joint.axis is None else joint.axis, dtype=float)
            if not np.allclose(a, axis, atol=1e-12):
                raise UrdfError(
                    str(path), f"joint {joint.name!r} must have axis {axis}, has {tuple(a)}"
                )
        if not _rotation_free(joint.origin):
            raise UrdfError(str(path), f"joint {joint.name!r} origin must not rotate (rpy = 0)")
        if abs(_xy(joint.origin)[2]) > 1e-12:
            raise UrdfError(str(path), f"joint {joint.name!r} origin must lie in the plane z = 0")

    def inertial(link_name: str, along_x: bool = True) -> tuple[float, float, float]:
        link = links.get(link_name)
        if link is None or link.inertial is None or link.inertial.mass is None:
            raise UrdfError(str(path), f"link {link_name!r} has no inertial")
        x, y, z = _xy(link.inertial.origin)
        if abs(y) > 1e-12 or abs(z) > 1e-12 or (not along_x and abs(x) > 1e-12):
            where = "on the link's x axis" if along_x else "at the platform origin P"
            raise UrdfError(
                str(path), f"link {link_name!r}: centre of mass must lie {where}, is at {(x, y, z)}"
            )
        if not _rotation_free(link.inertial.origin):
            raise UrdfError(str(path), f"link {link_name!r}: inertial frame must not rotate")
        inertia = np.zeros((3, 3)) if link.inertial.inertia is None else link.inertial.inertia
        return float(link.inertial.mass), float(inertia[2, 2]), x

    z_axis = (0.0, 0.0, 1.0)
    base: list[tuple[float, float]] = []
    legs: dict[str, list[float]] = {
        k: [] for k in ("l1", "l2", "lc1", "lc2", "m1", "m2", "I1", "I2", "l3", "psi")
    }
    for i in range(3):
        active, passive = joints[ACTIVE_JOINTS[i]], joints[PASSIVE_JOINTS[i]]
        expect(active, ("revolute",), z_axis)
        expect(passive, ("revolute",), z_axis)
        if passive.parent != active.child:
            raise UrdfError(
                str(path),
                f"joint {passive.name!r} must follow {active.name!r} "
                f"(parent {passive.parent!r}, expected {active.child!r})",
            )
        tip = by_child[TIP_FRAMES[i]]
        expect(tip, ("fixed",), None)
        if tip.parent != passive.child:
            raise UrdfError(
                str(path),
                f"frame {TIP_FRAMES[i]!r} must be fixed to {passive.child!r}, "
                f"is fixed to {tip.parent!r}",
            )
        ax, ay, _ = _xy(active.origin)
        bx, by, _ = _xy(passive.origin)
        cx, cy, _ = _xy(tip.origin)
        for name, (x, y) in ((passive.name, (bx, by)), (tip.name, (cx, cy))):
            if abs(y) > 1e-12:
                raise UrdfError(
                    str(path), f"joint {name!r} must lie on its parent's x axis, y = {y}"
                )
        base.append((ax, ay))
        legs["l1"].append(bx)
        legs["l2"].append(cx)
        for suffix, link_name in (("1", active.child), ("2", passive.child)):
            m, izz, c = inertial(link_name)
            legs["m" + suffix].append(m)
            legs["I" + suffix].append(izz)
            legs["lc" + suffix].append(c)
    px, py, pphi = (joints[n] for n in PLATFORM_JOINTS)
    expect(px, ("prismatic",), (1.0, 0.0, 0.0))
    expect(py, ("prismatic",), (0.0, 1.0, 0.0))
    expect(pphi, ("revolute",), z_axis)
    for parent, child in ((px, py), (py, pphi)):
        if child.parent != parent.child:
            raise UrdfError(str(path), f"joint {child.name!r} must follow {parent.name!r}")
    for joint in (px, py, pphi):
        if any(abs(v) > 1e-12 for v in _xy(joint.origin)):
            raise UrdfError(str(path), f"joint {joint.name!r} origin must be at zero")
    mp, Ip, _ = inertial(pphi.child, along_x=False)
    for i in range(3):
        c = by_child[PLATFORM_FRAMES[i]]
        expect(c, ("fixed",), None)
        if c.parent != pphi.child:
            raise UrdfError(
                str(path),
                f"frame {PLATFORM_FRAMES[i]!r} must be fixed to {pphi.child!r}, "
                f"is fixed to {c.parent!r}",
            )
        x, y, _ = _xy(c.origin)
        legs["l3"].append(math.hypot(x, y))
        legs["psi"].append(math.atan2(y, x) % (2.0 * math.pi))
    per_leg: dict[str, Any] = {k: tuple(v) for k, v in legs.items()}
    return RRR3Params(base=tuple(base), mp=mp, Ip=Ip, **per_leg)  # type: ignore[arg-type]
