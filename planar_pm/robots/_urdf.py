"""URDF writing shared by the robot kinds (yourdfpy data model, no string pasting).

Every kind writes its open chain with these: planar joints in the plane
``z = 0``, flat inertials, primitive visuals, and the text with a header
comment, pretty-printed by lxml. The loop files are written by
:meth:`planar_pm.core.LoopDeclaration.to_yaml`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yourdfpy

from planar_pm._generated import round_float_tokens
from planar_pm._io import write_text

#: Directory of the checked-in URDFs and loop files of the shipped kinds.
URDF_DIR = Path(__file__).resolve().parents[2] / "urdf"

#: Angle limits written for the revolute joints [rad]. Pinocchio does not
#: enforce them in dynamics; they only keep viewers and checkers happy.
ANGLE_LIMIT = 4.0 * math.pi
#: Travel limits of the platform's prismatic joints [m].
TRAVEL_LIMIT = 10.0

_LINK_RADIUS = 0.015  # [m], visual only
_JOINT_RADIUS = 0.025
_BASE_RADIUS = 0.04
_PLATE_THICKNESS = 0.01


def _origin(
    xyz: tuple[float, float, float], rpy: tuple[float, float, float] = (0, 0, 0)
) -> np.ndarray:
    """Homogeneous 4x4 transform from translation and roll-pitch-yaw."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


def _planar_inertial(mass: float, izz: float, com_x: float) -> yourdfpy.Inertial:
    """Inertial of a flat body in the plane, centre of mass on its x axis.

    Only ``izz`` acts in planar motion; ``ixx = iyy = izz / 2`` (a thin plate in
    the xy plane) makes the tensor physically valid without affecting it.
    """
    return yourdfpy.Inertial(
        origin=_origin((com_x, 0.0, 0.0)),
        mass=mass,
        inertia=np.diag([izz / 2.0, izz / 2.0, izz]),
    )


def _revolute(
    name: str, parent: str, child: str, xyz: tuple[float, float, float]
) -> yourdfpy.Joint:
    return yourdfpy.Joint(
        name=name,
        type="revolute",
        parent=parent,
        child=child,
        origin=_origin(xyz),
        axis=np.array([0.0, 0.0, 1.0]),
        limit=yourdfpy.Limit(effort=1e3, velocity=1e2, lower=-ANGLE_LIMIT, upper=ANGLE_LIMIT),
    )


def _fixed(name: str, parent: str, child: str, xyz: tuple[float, float, float]) -> yourdfpy.Joint:
    return yourdfpy.Joint(name=name, type="fixed", parent=parent, child=child, origin=_origin(xyz))


def _prismatic(
    name: str,
    parent: str,
    child: str,
    axis: tuple[float, float, float],
    lower: float,
    upper: float,
) -> yourdfpy.Joint:
    """A prismatic joint with its origin at the parent's origin."""
    return yourdfpy.Joint(
        name=name,
        type="prismatic",
        parent=parent,
        child=child,
        origin=_origin((0.0, 0.0, 0.0)),
        axis=np.array(axis),
        limit=yourdfpy.Limit(effort=1e3, velocity=1e2, lower=lower, upper=upper),
    )


def material(name: str, rgba: tuple[float, float, float, float]) -> yourdfpy.Material:
    """A named colour."""
    return yourdfpy.Material(name=name, color=yourdfpy.Color(rgba=np.array(rgba)))


def disc(
    name: str,
    xyz: tuple[float, float, float],
    radius: float,
    length: float,
    mat: yourdfpy.Material,
) -> yourdfpy.Visual:
    """A cylinder along z (a disc in the plane) centred at ``xyz``."""
    return yourdfpy.Visual(
        name=name,
        origin=_origin(xyz),
        geometry=yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=radius, length=length)),
        material=mat,
    )


def tube(
    name: str, start: float, length: float, radius: float, mat: yourdfpy.Material
) -> yourdfpy.Visual:
    """A cylinder along the link's x axis from ``x = start`` over ``length``."""
    return yourdfpy.Visual(
        name=name,
        origin=_origin((start + length / 2.0, 0.0, 0.0), (0.0, math.pi / 2.0, 0.0)),
        geometry=yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=radius, length=length)),
        material=mat,
    )


# Attributes that hold names, not numbers.
_NAME_ATTRIBUTES = frozenset({"name", "filename", "link", "joint", "type", "parent", "child"})


def urdf_text(urdf: yourdfpy.URDF, header: str) -> str:
    """The URDF's XML with ``header`` as a leading comment, pretty-printed.

    Every number in an attribute is rounded to
    :data:`planar_pm._generated.FILE_DIGITS` significant digits, so that the
    text is the same on every CPU (:mod:`planar_pm._generated`).
    """
    from lxml import etree

    tree = urdf.write_xml()
    for element in tree.getroot().iter():
        for key, value in element.attrib.items():
            if key not in _NAME_ATTRIBUTES:
                element.set(key, round_float_tokens(value))
    tree.getroot().addprevious(etree.Comment(header))
    data = etree.tostring(tree, xml_declaration=True, encoding="utf-8", pretty_print=True)
    return data.decode("utf-8")


def write_pair(urdf_path: str | Path, urdf: str, loops: str) -> tuple[Path, Path]:
    """Write a URDF and its loop file (same stem, ``.yaml``) atomically."""
    urdf_path = Path(urdf_path)
    yaml_path = urdf_path.with_suffix(".yaml")
    write_text(urdf_path, urdf)
    write_text(yaml_path, loops)
    return urdf_path, yaml_path
