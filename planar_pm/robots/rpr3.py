"""The "3-RPR" kind: a planar parallel manipulator with three prismatic actuators.

Data and conventions follow ``shared/robots.md``. Base and platform are those
of the paper's 3-RRR robot: base joints ``A_i``, a platform with centre ``P``,
attachment points ``C_i = P + l3 e(phi + psi_i)``, ``e(a) = (cos a, sin a)``.
Leg ``i`` (1-based in names) is ``A_i -> C_i``: a passive revolute at ``A_i``
turns the *cylinder*, an actuated prismatic joint slides the *piston* along
the leg axis, and a passive revolute at ``C_i`` joins the piston to the
platform. The actuated coordinate is the leg length ``rho_i = |A_i C_i|``.

As for the 3-RRR (:mod:`planar_pm.robots.rrr3.urdf`), the closed chain is cut at the
platform joints ``C_i``; what is left is a tree URDF can describe:

=========================  ==========  ===========================================
name                       kind        what
=========================  ==========  ===========================================
``leg{i}_base``            joint       passive revolute at ``A_i``, angle
                                       ``alpha_i``: the leg direction from +x
``leg{i}_cylinder``        link        turns about ``A_i``; x axis = leg axis
``leg{i}_slider``          joint       actuated prismatic along the cylinder's x
                                       axis, ``rho_i = |A_i C_i|`` [m]
``leg{i}_piston``          link        slides on it; its origin is at ``C_i``
``leg{i}_tip``             frame       the piston origin, the leg's side of ``C_i``
``platform_x/y/phi``       joints      the platform pose ``X = (x_P, y_P, phi)``
``platform``               link        the platform body, origin at ``P``
``platform_c{i}``          frame       ``C_i`` on the platform
=========================  ==========  ===========================================

The loop closures (Gepetto's example-parallel-robots YAML, plus the keys of
planar_pm under ``planar_pm:``) go to a YAML file beside the URDF, same stem.
The checked-in ``urdf/planar_3rpr.urdf`` and ``urdf/planar_3rpr.yaml`` must
equal what :func:`generate_urdf_text` and :func:`loops_yaml_text` give for
:meth:`RPR3Params.default` (a test checks it). The plane is horizontal: no
gravity key, Pinocchio's default gravity along -z does no work.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy

from planar_pm._checks import input_rows, param_array, positive_parameter
from planar_pm.core.defaults import KindDefaults
from planar_pm.core.loops import LoopDeclaration
from planar_pm.errors import (
    InvalidInputError,
    InvalidParametersError,
    UnreachablePoseError,
)
from planar_pm.robots._kind import KindRobot, declaration, replace_params
from planar_pm.robots._urdf import (
    _BASE_RADIUS,
    _JOINT_RADIUS,
    _PLATE_THICKNESS,
    TRAVEL_LIMIT,
    URDF_DIR,
    _fixed,
    _planar_inertial,
    _prismatic,
    _revolute,
    disc,
    material,
    tube,
    urdf_text,
    write_pair,
)

#: Name of the kind, as written in the YAML (``planar_pm: kind:``).
KIND = "3-RPR"
ROBOT_NAME = "planar_3rpr"
BASE_LINK = "base"
#: The checked-in URDF of the default 3-RPR, and its loop file beside it.
URDF_PATH = URDF_DIR / "planar_3rpr.urdf"
YAML_PATH = URDF_PATH.with_suffix(".yaml")

#: Actuated joints, in ``q_a = (rho_1, rho_2, rho_3)`` order.
ACTIVE_JOINTS = ("leg1_slider", "leg2_slider", "leg3_slider")
#: Passive base revolutes, angles ``alpha_i`` (see :func:`passive_coordinates`).
PASSIVE_JOINTS = ("leg1_base", "leg2_base", "leg3_base")
PLATFORM_JOINTS = ("platform_x", "platform_y", "platform_phi")
#: Every movable joint of the URDF, in the file's order.
JOINT_NAMES = (
    "leg1_base",
    "leg1_slider",
    "leg2_base",
    "leg2_slider",
    "leg3_base",
    "leg3_slider",
) + PLATFORM_JOINTS
#: Frames that close the three loops, on the leg side of ``C_i``.
TIP_FRAMES = ("leg1_tip", "leg2_tip", "leg3_tip")
#: Frames that close the three loops, on the platform side of ``C_i``.
PLATFORM_FRAMES = ("platform_c1", "platform_c2", "platform_c3")
LOOPS = tuple(zip(TIP_FRAMES, PLATFORM_FRAMES))
#: Constraint type of each loop (Gepetto's ``type``), position only, since the
#: revolute at ``C_i`` leaves the rotation free.
LOOP_TYPE = "3d"
TASK_FRAME = "platform"
TASK_COORDINATES = ("x", "y", "phi")
#: Home pose ``(x_P, y_P, phi)`` [m, m, rad], with ``P`` at the base centroid
#: and ``phi = pi/2`` (``phi = 0`` and ``pi`` are parallel singularities).
HOME = (0.5, math.sqrt(3.0) / 6.0, math.pi / 2.0)

# Visual only [m]: the barrel of the cylinder runs from A_i along the leg, the
# piston rod ends at C_i and is centred on its centre of mass.
_BARREL_LENGTH = 0.5
_BARREL_RADIUS = 0.025
_ROD_LENGTH = 0.5
_ROD_RADIUS = 0.012
_COLORS = {
    "base": (0.35, 0.35, 0.38, 1.0),
    "cylinder": (0.20, 0.45, 0.80, 1.0),
    "piston": (0.85, 0.45, 0.10, 1.0),  # the actuated part
    "platform": (0.25, 0.65, 0.30, 1.0),
}


@dataclass(frozen=True)
class RPR3Params:
    """Geometry, inertia and stroke of a 3-RPR planar parallel manipulator.

    The same values serve the three legs (scalars), except the base points and
    the attachment angles. Centres of mass lie on the leg axis; inertias are
    about the centre of mass, normal to the plane. Validated on construction.

    Attributes:
        base: Base joints ``A_i`` [m], three ``(x, y)`` pairs.
        l3: Distance from the platform centre ``P`` to each ``C_i`` [m].
        psi: Angles of ``C_i`` in the platform frame [rad], three:
            ``C_i = P + l3 (cos(phi + psi_i), sin(phi + psi_i))``.
        mp: Mass of the platform [kg], centre of mass at ``P``.
        Ip: Moment of inertia of the platform about ``P`` [kg m^2].
        cylinder_mass: Mass of each cylinder [kg].
        cylinder_com: Distance from ``A_i`` to the cylinder's centre of mass,
            along the leg [m], >= 0.
        cylinder_inertia: Moment of inertia of each cylinder about its
            centre of mass [kg m^2].
        piston_mass: Mass of each piston [kg].
        piston_com: Distance from ``C_i`` back (towards ``A_i``) to the
            piston's centre of mass [m], >= 0: it lies ``rho_i - piston_com``
            from ``A_i``.
        piston_inertia: Moment of inertia of each piston about its centre of
            mass [kg m^2].
        stroke_min: Shortest leg length ``rho_i`` [m] (a workspace condition).
        stroke_max: Longest leg length ``rho_i`` [m], > ``stroke_min``.
        home: Home pose ``(x_P, y_P, phi)`` [m, m, rad].
    """

    base: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    l3: float
    psi: tuple[float, float, float]
    mp: float
    Ip: float
    cylinder_mass: float
    cylinder_com: float
    cylinder_inertia: float
    piston_mass: float
    piston_com: float
    piston_inertia: float
    stroke_min: float
    stroke_max: float
    home: tuple[float, float, float]

    def __post_init__(self) -> None:
        """Convert to floats and tuples, and validate every field."""
        base = param_array("base", self.base, (3, 2))
        object.__setattr__(self, "base", tuple((float(x), float(y)) for x, y in base))
        for name in ("psi", "home"):
            value = param_array(name, getattr(self, name), (3,))
            object.__setattr__(self, name, tuple(float(v) for v in value))
        positive = (
            "l3",
            "mp",
            "Ip",
            "cylinder_mass",
            "cylinder_inertia",
            "piston_mass",
            "piston_inertia",
            "stroke_min",
            "stroke_max",
        )
        for name in positive:
            object.__setattr__(self, name, positive_parameter(name, getattr(self, name)))
        for name in ("cylinder_com", "piston_com"):
            com = positive_parameter(name, getattr(self, name), allow_zero=True)
            object.__setattr__(self, name, com)
        if self.stroke_max <= self.stroke_min:
            raise InvalidParametersError(
                "stroke_max",
                self.stroke_max,
                f"must exceed stroke_min = {self.stroke_min} m",
            )

    @classmethod
    def default(cls) -> RPR3Params:
        """The 3-RPR of ``shared/robots.md``.

        Base and platform of the paper's 3-RRR: A1 = (0, 0), A2 = (1, 0),
        A3 = (0.5, sqrt(3)/2) m, l3 = 0.2 m, psi = (7 pi/6, 11 pi/6, pi/2),
        mp = 3.84 kg, Ip = 0.065 kg m^2; cylinders 2.0 kg, centre of mass
        0.15 m from A_i, 0.02 kg m^2; pistons 1.0 kg, centre of mass 0.25 m
        behind C_i, 0.01 kg m^2; stroke 0.2 .. 1.0 m; home at the base
        centroid with phi = pi/2.
        """
        return cls(
            base=((0.0, 0.0), (1.0, 0.0), (0.5, math.sqrt(3.0) / 2.0)),
            l3=0.2,
            psi=(7.0 * math.pi / 6.0, 11.0 * math.pi / 6.0, math.pi / 2.0),
            mp=3.84,
            Ip=0.065,
            cylinder_mass=2.0,
            cylinder_com=0.15,
            cylinder_inertia=0.02,
            piston_mass=1.0,
            piston_com=0.25,
            piston_inertia=0.01,
            stroke_min=0.2,
            stroke_max=1.0,
            home=HOME,
        )

    def replace(self, **changes: Any) -> RPR3Params:
        """Return a copy with some fields changed (validated again).

        Args:
            changes: New values by field name.
        """
        return replace_params(self, **changes)

    @property
    def total_mass(self) -> float:
        """Mass of the whole robot [kg]."""
        return 3.0 * (self.cylinder_mass + self.piston_mass) + self.mp

    def with_payload(self, mass: float, inertia: float = 0.0) -> RPR3Params:
        """A copy with a payload at the platform centre ``P``.

        Args:
            mass: Payload mass [kg], >= 0, added to ``mp``.
            inertia: Payload moment of inertia about ``P`` [kg m^2], >= 0,
                added to ``Ip``.
        """
        from planar_pm._checks import as_number

        mass, inertia = as_number(mass, "mass"), as_number(inertia, "inertia")
        for name, v in (("mass", mass), ("inertia", inertia)):
            if v < 0.0:
                raise InvalidParametersError(name, v, "payload must be >= 0 and finite")
        return self.replace(mp=self.mp + mass, Ip=self.Ip + inertia)

    def with_scaled_masses(self, factor: float) -> RPR3Params:
        """A copy with the cylinders' and pistons' masses and inertias times ``factor``.

        The platform is unchanged.

        Args:
            factor: The scale, > 0.
        """
        from planar_pm._checks import as_number

        factor = as_number(factor, "factor", minimum=0.0, strict=True)
        return self.replace(
            cylinder_mass=factor * self.cylinder_mass,
            cylinder_inertia=factor * self.cylinder_inertia,
            piston_mass=factor * self.piston_mass,
            piston_inertia=factor * self.piston_inertia,
        )


# -- kinematics ----------------------------------------------------------------


def _poses(X: object, name: str = "X") -> np.ndarray:
    """``X`` as a finite (N, 3) float array."""
    return input_rows(X, 3, name)


def _pose(X: object) -> np.ndarray:
    """``X`` as a finite (3,) float array."""
    return input_rows(X, 3, "X", single=True)[0]


def _check_modes(modes: object) -> None:
    """The 3-RPR has one branch per leg: ``modes`` is ``None`` or three +1."""
    if modes is None:
        return
    try:
        arr = np.array(modes, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if arr.shape != (3,) or not np.all(arr == 1.0):
        raise InvalidInputError(
            "modes",
            modes,
            f"a 3-RPR leg has a single branch: expected None or (1, 1, 1), got {modes!r}",
        )


def attachment_points_batch(params: RPR3Params, X: object) -> np.ndarray:
    """Platform points ``C_i`` for N poses.

    Args:
        params: The robot.
        X: Poses ``(x_P, y_P, phi)`` [m, m, rad], shape (N, 3).

    Returns:
        ``C_i`` [m], shape (N, 3, 2).
    """
    X = _poses(X)
    angles = X[:, 2:3] + np.array(params.psi)[None, :]
    return X[:, None, :2] + params.l3 * np.stack([np.cos(angles), np.sin(angles)], axis=-1)


def attachment_points(params: RPR3Params, X: object) -> np.ndarray:
    """Platform points ``C_i`` [m], shape (3, 2), at one pose.

    Args:
        params: The robot.
        X: Pose ``(x_P, y_P, phi)`` [m, m, rad], shape (3,).
    """
    return attachment_points_batch(params, _pose(X)[None, :])[0]


def _legs_batch(params: RPR3Params, X: object) -> tuple[np.ndarray, np.ndarray]:
    """Leg lengths and directions (N, 3), NaN where out of stroke."""
    d = attachment_points_batch(params, X) - np.array(params.base)[None, :, :]
    rho = np.hypot(d[..., 0], d[..., 1])
    alpha = np.arctan2(d[..., 1], d[..., 0])
    out = ~((rho >= params.stroke_min) & (rho <= params.stroke_max))
    rho[out] = np.nan
    alpha[out] = np.nan
    return rho, alpha


def inverse_kinematics_batch(params: RPR3Params, X: object, modes: object = None) -> np.ndarray:
    """Leg lengths ``rho_i = |A_i C_i|`` for N poses (closed form, one branch).

    Args:
        params: The robot.
        X: Poses ``(x_P, y_P, phi)`` [m, m, rad], shape (N, 3).
        modes: ``None`` or ``(1, 1, 1)``: a 3-RPR leg has one branch only.

    Returns:
        ``q_a = (rho_1, rho_2, rho_3)`` [m], shape (N, 3); NaN for a leg whose
        length lies outside ``[stroke_min, stroke_max]`` (the caller raises).
    """
    _check_modes(modes)
    return _legs_batch(params, X)[0]


def inverse_kinematics(params: RPR3Params, X: object, modes: object = None) -> np.ndarray:
    """Leg lengths ``q_a = (rho_1, rho_2, rho_3)`` [m] at pose ``X`` (closed form).

    Args:
        params: The robot.
        X: Pose ``(x_P, y_P, phi)`` [m, m, rad], shape (3,).
        modes: ``None`` or ``(1, 1, 1)``: a 3-RPR leg has one branch only.

    Returns:
        Shape (3,); NaN for a leg out of stroke ``[stroke_min, stroke_max]``.
    """
    return inverse_kinematics_batch(params, _pose(X)[None, :], modes)[0]


def passive_coordinates_batch(params: RPR3Params, X: object, modes: object = None) -> np.ndarray:
    """Base joint angles ``alpha_i`` for N poses.

    Args:
        params: The robot.
        X: Poses ``(x_P, y_P, phi)`` [m, m, rad], shape (N, 3).
        modes: ``None`` or ``(1, 1, 1)``.

    Returns:
        ``alpha_i = atan2(C_i - A_i)`` [rad] in ``(-pi, pi]``, the absolute leg
        directions (the joints' origins do not rotate), shape (N, 3), in
        :data:`PASSIVE_JOINTS` order; NaN for a leg out of stroke.
    """
    _check_modes(modes)
    return _legs_batch(params, X)[1]


def passive_coordinates(params: RPR3Params, X: object, modes: object = None) -> np.ndarray:
    """Base joint angles ``alpha_i`` [rad], shape (3,), at one pose.

    See :func:`passive_coordinates_batch`.

    Args:
        params: The robot.
        X: Pose ``(x_P, y_P, phi)`` [m, m, rad], shape (3,).
        modes: ``None`` or ``(1, 1, 1)``.
    """
    return passive_coordinates_batch(params, _pose(X)[None, :], modes)[0]


def joint_configuration(params: RPR3Params, X: object, modes: object = None) -> dict[str, float]:
    """Value of every movable joint of the URDF at the assembled pose ``X``.

    Args:
        params: The robot.
        X: Pose ``(x_P, y_P, phi)`` [m, m, rad], shape (3,).
        modes: ``None`` or ``(1, 1, 1)``.

    Returns:
        The value of each joint of :data:`JOINT_NAMES` by name, a dict with
        ``leg{i}_base`` = ``alpha_i`` [rad], ``leg{i}_slider`` = ``rho_i``
        [m], the platform joints = ``X`` itself. NaN for the joints of a leg
        out of stroke.
    """
    X = _pose(X)
    _check_modes(modes)
    rho, alpha = (v[0] for v in _legs_batch(params, X[None, :]))
    values: dict[str, float] = {}
    for i in range(3):
        values[PASSIVE_JOINTS[i]] = float(alpha[i])
        values[ACTIVE_JOINTS[i]] = float(rho[i])
    for name, v in zip(PLATFORM_JOINTS, X):
        values[name] = float(v)
    return {name: values[name] for name in JOINT_NAMES}


# -- URDF ----------------------------------------------------------------------


def _material(name: str) -> yourdfpy.Material:
    return material(name, _COLORS[name])


def _disc(
    name: str, xyz: tuple[float, float, float], radius: float, length: float, mat: str
) -> yourdfpy.Visual:
    return disc(name, xyz, radius, length, _material(mat))


def _tube(name: str, start: float, length: float, radius: float, mat: str) -> yourdfpy.Visual:
    return tube(name, start, length, radius, _material(mat))


def build_urdf(params: RPR3Params) -> yourdfpy.URDF:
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
                _disc(f"base_a{i + 1}", (x, y, -0.02), _BASE_RADIUS, 0.02, "base")
                for i, (x, y) in enumerate(params.base)
            ],
        )
    ]
    joints = []
    for i in range(3):
        leg = f"leg{i + 1}"
        cylinder, piston, tip = f"{leg}_cylinder", f"{leg}_piston", TIP_FRAMES[i]
        ax, ay = params.base[i]
        links += [
            yourdfpy.Link(
                name=cylinder,
                inertial=_planar_inertial(
                    params.cylinder_mass, params.cylinder_inertia, params.cylinder_com
                ),
                visuals=[
                    _tube(f"{cylinder}_barrel", 0.0, _BARREL_LENGTH, _BARREL_RADIUS, "cylinder"),
                    _disc(f"{cylinder}_joint", (0.0, 0.0, 0.0), _JOINT_RADIUS, 0.02, "cylinder"),
                ],
            ),
            yourdfpy.Link(
                name=piston,
                inertial=_planar_inertial(
                    params.piston_mass, params.piston_inertia, -params.piston_com
                ),
                visuals=[
                    _tube(f"{piston}_rod", -_ROD_LENGTH, _ROD_LENGTH, _ROD_RADIUS, "piston"),
                    _disc(f"{piston}_joint", (0.0, 0.0, 0.0), _JOINT_RADIUS, 0.02, "piston"),
                ],
            ),
            yourdfpy.Link(name=tip),
        ]
        joints += [
            _revolute(PASSIVE_JOINTS[i], BASE_LINK, cylinder, (ax, ay, 0.0)),
            _prismatic(
                ACTIVE_JOINTS[i],
                cylinder,
                piston,
                (1.0, 0.0, 0.0),
                params.stroke_min,
                params.stroke_max,
            ),
            _fixed(f"{tip}_joint", piston, tip, (0.0, 0.0, 0.0)),
        ]
    links += [
        yourdfpy.Link(name="platform_x_slider"),
        yourdfpy.Link(name="platform_y_slider"),
        yourdfpy.Link(
            name="platform",
            inertial=_planar_inertial(params.mp, params.Ip, 0.0),
            visuals=[
                _disc("platform_plate", (0.0, 0.0, 0.0), params.l3, _PLATE_THICKNESS, "platform")
            ],
        ),
    ]
    joints += [
        _prismatic(
            "platform_x",
            BASE_LINK,
            "platform_x_slider",
            (1.0, 0.0, 0.0),
            -TRAVEL_LIMIT,
            TRAVEL_LIMIT,
        ),
        _prismatic(
            "platform_y",
            "platform_x_slider",
            "platform_y_slider",
            (0.0, 1.0, 0.0),
            -TRAVEL_LIMIT,
            TRAVEL_LIMIT,
        ),
        _revolute("platform_phi", "platform_y_slider", "platform", (0.0, 0.0, 0.0)),
    ]
    for i in range(3):
        frame, a = PLATFORM_FRAMES[i], params.psi[i]
        links.append(yourdfpy.Link(name=frame))
        joints.append(
            _fixed(
                f"{frame}_joint",
                "platform",
                frame,
                (params.l3 * math.cos(a), params.l3 * math.sin(a), 0.0),
            )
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


def generate_urdf_text(params: RPR3Params) -> str:
    """The URDF text for ``params``, as :func:`write_files` writes it.

    Args:
        params: The robot.
    """
    return urdf_text(
        build_urdf(params),
        (
            " Generated by planar_pm.robots.rpr3.write_files from "
            "planar_pm.robots.rpr3.RPR3Params. The equivalent open chain of a 3-RPR "
            "planar parallel manipulator: loops cut at C1..C3 (frames leg{i}_tip and "
            "platform_c{i}), closed in the YAML file of the same name. "
        ),
    )


def loop_declaration(params: RPR3Params) -> LoopDeclaration:
    """The loops of ``params``: ``leg{i}_tip`` = ``platform_c{i}`` (3d), the sliders actuated.

    Args:
        params: The robot.
    """
    return declaration(
        params,
        loops=LOOPS,
        loop_type=LOOP_TYPE,
        actuated=ACTIVE_JOINTS,
        task_frame=TASK_FRAME,
        task_coordinates=TASK_COORDINATES,
        kind=KIND,
        joint_configuration=joint_configuration,
    )


def loops_yaml_text(params: RPR3Params) -> str:
    """The loop file of ``params``, as :func:`write_files` writes it.

    Gepetto's example-parallel-robots keys (``closed_loop``, ``type``,
    ``name_mot``, and the empty ``joint_name`` / ``joint_type`` its loader
    reads), then planar_pm's own under ``planar_pm:``.

    Args:
        params: The robot.
    """
    return loop_declaration(params).to_yaml(
        f"Generated by planar_pm.robots.rpr3.write_files: the loop closures of the {KIND} URDF\n"
        "of the same name (format of Gepetto's example-parallel-robots; planar_pm's keys\n"
        "under planar_pm)."
    )


def write_files(params: RPR3Params, urdf_path: str | Path) -> tuple[Path, Path]:
    """Write the URDF of ``params`` and its loop YAML beside it (same stem), atomically.

    Args:
        params: The robot.
        urdf_path: The URDF file to write; the loop file is the same path
            with the suffix ``.yaml``.

    Returns:
        The paths of the URDF and of the YAML written.
    """
    return write_pair(urdf_path, generate_urdf_text(params), loops_yaml_text(params))


_TWO_PI = 2.0 * math.pi

# -- the robot kind --------------------------------------------------------------


class RPR3Robot(KindRobot):
    """The 3-RPR on the generic core: closed-form inverse kinematics, scalar FK.

    The direct problem has up to six solutions and no closed form; forward
    kinematics is Newton's method on ``|C_i(X) - A_i| = rho_i`` in scalar math
    (the 3-RRR's :func:`planar_pm.robots.rrr3.kinematics.newton_fk` with the elbows at
    the base points and ``l2 = rho_i``), from the guess's platform pose, so
    it converges to the assembly mode of the guess as the core's Newton
    method would, at a tenth of its cost. Efforts are leg forces [N],
    actuated coordinates leg lengths [m].

    Args:
        params: :class:`RPR3Params` (default: ``RPR3Params.default()``).
    """

    #: The kind's name, :data:`KIND`.
    kind = KIND
    params_type = RPR3Params
    #: Name of the Pinocchio model.
    robot_name = ROBOT_NAME
    #: This module, :mod:`planar_pm.robots.rpr3`, with the URDF and loop-file writers.
    #:
    #: :meta hide-value:
    module = sys.modules[__name__]

    def __init__(self, params: Any = None) -> None:
        super().__init__(params)
        q = self._joint_q
        self._platform_q = [q[n] for n in PLATFORM_JOINTS]
        self._alpha_q = [q[n] for n in PASSIVE_JOINTS]
        p = self.params
        self._legs0 = [(ax, ay, p.l3, psi) for (ax, ay), psi in zip(p.base, p.psi)]

    def _fk_closed_form(self, q_a: np.ndarray, q_guess: np.ndarray) -> np.ndarray:
        from planar_pm.errors import AssemblyError
        from planar_pm.robots.rrr3.kinematics import FK_TOL, newton_fk

        rho = q_a.tolist()
        legs = tuple((ax, ay, 0.0, r, l3, psi) for (ax, ay, l3, psi), r in zip(self._legs0, rho))
        g = q_guess.tolist()
        ix, iy, iphi = self._platform_q
        x, y, phi, alpha, res, it, reason = newton_fk(
            legs, [0.0, 0.0, 0.0], g[ix], g[iy], g[iphi], FK_TOL, 50
        )
        if reason != "converged":
            raise AssemblyError(q_a, q_guess, np.array([x, y, phi]), res, it, reason)
        q = q_guess.copy()
        q[self.active_index] = q_a
        q[ix], q[iy], q[iphi] = x, y, phi
        for k, a in zip(self._alpha_q, alpha):
            # alpha_i = atan2(C_i - A_i), shifted by 2 pi k to the guess's
            q[k] = a + _TWO_PI * round((g[k] - a) / _TWO_PI)
        return q

    # -- every solution (planar_pm.core.analysis) ---------------------------------------

    def _platform_points(self) -> np.ndarray:
        p = self.params
        return np.array([[p.l3 * math.cos(a), p.l3 * math.sin(a)] for a in p.psi])

    def _configuration_at(self, q_a: np.ndarray, X: Any) -> np.ndarray:
        """The full configuration of an assembled pose: leg directions from ``C_i - A_i``."""
        q = np.zeros(self.nq)
        q[self.active_index] = q_a
        q[self._platform_q] = X
        C = attachment_points(self.params, np.array(X)) - np.array(self.params.base)
        q[self._alpha_q] = np.arctan2(C[:, 1], C[:, 0])
        return q

    def _assembly_candidates(self, q_a: np.ndarray, data: Any) -> list[np.ndarray]:
        """The roots of the eliminant (:func:`planar_pm.core.analysis.planar_platform_direct`).

        The base pivots are the fixed points, the leg lengths the distances.
        """
        from planar_pm.core.analysis import planar_platform_direct

        poses = planar_platform_direct(np.array(self.params.base), self._platform_points(), q_a)
        return [self._configuration_at(q_a, X) for X in poses]

    def _working_candidates(self, X: np.ndarray, data: Any) -> list[np.ndarray]:
        """The one branch of the closed form (none out of the strokes)."""
        try:
            return [self._ik_closed_form(X, None)]
        except UnreachablePoseError:
            return []

    def _ik_batch(self, X: np.ndarray, modes: object) -> np.ndarray:
        """Full configurations (N, nq) of poses (N, 3), closed form; NaN rows out of stroke."""
        rho = inverse_kinematics_batch(self.params, X, modes)
        Q = np.full((X.shape[0], self.nq), np.nan)
        Q[:, self.active_index] = rho
        Q[:, self._alpha_q] = passive_coordinates_batch(self.params, X, modes)
        Q[:, self._platform_q] = X
        Q[np.isnan(rho).any(axis=1)] = np.nan
        return Q

    @property
    def characteristic_length(self) -> float:
        """The platform's radius ``l3`` [m] (turns ``phi`` into a length in the maps)."""
        return float(self.params.l3)

    def _mode_labels(self, q: np.ndarray, data: Any) -> tuple[tuple[int, ...], int]:
        """One branch per leg (``(1, 1, 1)``, 0 for a leg of zero length); assembly: det sign."""
        _, assembly = super()._mode_labels(q, data)
        return tuple(int(r > 0.0) for r in q[self.active_index]), assembly

    @property
    def defaults(self) -> KindDefaults:
        """The paper's gains; friction 0.75 N + 0.6 N s/m per leg; RBF centres in metres.

        The friction keeps the paper's ratio of friction to actuated inertia
        (0.5 N m, 0.4 N m s/rad against ``M_a`` of about 2.3 kg m^2 on the
        3-RRR; ``M_a`` is about 3.4 kg here). The RBF grid spans +-5 mm and
        +-5 mm/s (the joint errors are millimetres), width 2.5 mm.
        """
        from planar_pm.sim.trajectory import Circle

        x, y, phi = self.params.home
        return KindDefaults(
            Kp=50.0,
            Kv=25.0,
            sigma=0.1,
            mu=0.0015,
            eta=0.01,
            w0=0.01,
            rbf_width=0.0025,
            rbf_grid=(-0.005, -0.0025, 0.0, 0.0025, 0.005),
            friction=(0.75, 0.6, 0.0),
            start=(x + 0.05 + 0.002, y - 0.002, phi),
            demo=Circle(center=(x, y), radius=0.05, omega=math.pi / 3.0, phi=phi),
            demo_duration=8.0,
        )

    def _pose_program(self, modes: object = None) -> np.ndarray:
        """The closed form for the compiled core: per leg an RP leg within its stroke.

        Args:
            modes: ``None`` or ``(1, 1, 1)``: a 3-RPR leg has one branch only.
        """
        _check_modes(modes)
        q, p = self._joint_q, self.params
        rows = [[0.0] * 9 + [q[n] for n in PLATFORM_JOINTS]]
        for i, ((ax, ay), psi) in enumerate(zip(p.base, p.psi)):
            rows.append(
                [2.0, ax, ay, p.l3, psi, p.stroke_min, p.stroke_max, 0.0, 0.0]
                + [q[PASSIVE_JOINTS[i]], q[ACTIVE_JOINTS[i]], 0.0]
            )
        return np.array(rows, dtype=float)

    def _ik_closed_form(self, X: np.ndarray, modes: object) -> np.ndarray:
        values = joint_configuration(self.params, X, modes)
        rho = np.array([values[n] for n in ACTIVE_JOINTS])
        bad = np.isnan(rho)
        if bad.any():
            d = attachment_points(self.params, X) - np.array(self.params.base)
            dist = np.hypot(d[:, 0], d[:, 1])
            legs = [int(i) for i in np.flatnonzero(bad)]
            reach = (self.params.stroke_min, self.params.stroke_max)
            raise UnreachablePoseError(X, legs[0], dist[legs[0]], reach, legs)
        return self.configuration_from_values(values)
