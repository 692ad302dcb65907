"""The "five-bar" kind: an RR-RR linkage, 2 DOF, standing in a vertical plane.

Data and conventions follow ``shared/robots.md``. Two actuated revolutes at the
base points ``A_1``, ``A_2`` turn the proximal links ``A_i B_i`` (absolute
angles ``theta_i`` from +x); passive revolutes at the elbows ``B_i`` carry the
distal links ``B_i E``, which meet at the end point ``E``, a passive revolute.
Gravity acts along the mechanism plane's -y axis.

The closed chain is cut at ``E``; what is left is a tree of two serial legs:

=========================  ==========  ===========================================
name                       kind        what
=========================  ==========  ===========================================
``leg{i}_active``          joint       actuated revolute at ``A_i``, absolute
                                       angle ``theta_i`` from +x
``leg{i}_proximal``        link        ``A_i B_i``, x axis along it
``leg{i}_passive``         joint       passive revolute at ``B_i``, angle
                                       ``beta_i`` relative to the proximal link
``leg{i}_distal``          link        ``B_i E``, x axis along it
``leg{i}_tip``             frame       end of the distal link, leg ``i``'s ``E``
=========================  ==========  ===========================================

The mechanism stays in the URDF's xy plane; its gravity ``(0, -9.81, 0)``
m/s^2 is declared in the loop YAML (key ``planar_pm: gravity:``), from which
the model's gravity must be set (Pinocchio's default is -9.81 along z, which
does no work here). The checked-in ``urdf/five_bar.urdf`` and
``urdf/five_bar.yaml`` must equal what :func:`generate_urdf_text` and
:func:`loops_yaml_text` give for :meth:`FiveBarParams.default` (a test checks
it).

Modes. The working mode of leg ``i`` is ``+1`` for the elbow *out*: ``B_1``
left of the line ``A_1 -> E`` (``cross(E - A_1, B_1 - A_1) > 0``), ``B_2``
right of ``A_2 -> E`` (``cross(E - A_2, B_2 - A_2) < 0``); ``-1`` is the elbow
*in*, on the other side of that line. ``(+1, +1)`` is robots.md's "elbows
out". The assembly mode is ``+1`` for ``E`` left of the directed line
``B_1 -> B_2`` (``cross(E - B_1, E - B_2) > 0``: ``E`` above ``B_1 B_2`` when
``B_1`` is left of ``B_2``), ``-1`` for the mirror image.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yourdfpy

from planar_pm._checks import input_rows, param_array, parameter_between, positive_parameter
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
    _LINK_RADIUS,
    URDF_DIR,
    _fixed,
    _origin,
    _planar_inertial,
    _revolute,
    disc,
    material,
    urdf_text,
    write_pair,
)

#: Name of the kind, as written in the YAML (``planar_pm: kind:``).
KIND = "five-bar"
ROBOT_NAME = "five_bar"
BASE_LINK = "base"
#: The checked-in URDF of the default five-bar, and its loop file beside it.
URDF_PATH = URDF_DIR / "five_bar.urdf"
YAML_PATH = URDF_PATH.with_suffix(".yaml")

#: Actuated joints, in ``q_a = (theta_1, theta_2)`` order.
ACTIVE_JOINTS = ("leg1_active", "leg2_active")
#: Passive elbow revolutes, angles ``beta_i`` (see :func:`passive_coordinates`).
PASSIVE_JOINTS = ("leg1_passive", "leg2_passive")
#: Every movable joint of the URDF, in the file's order.
JOINT_NAMES = ("leg1_active", "leg1_passive", "leg2_active", "leg2_passive")
#: The two frames that close the loop at ``E``.
TIP_FRAMES = ("leg1_tip", "leg2_tip")
LOOPS = (TIP_FRAMES,)
#: Constraint type of the loop (Gepetto's ``type``), position only, since the
#: revolute at ``E`` leaves the rotation free.
LOOP_TYPE = "3d"
TASK_FRAME = "leg1_tip"
TASK_COORDINATES = ("x", "y")
#: Home pose ``E = (x_E, y_E)`` [m].
HOME = (0.125, 0.30)
#: Gravity of the default robot [m/s^2], in the mechanism (URDF xy) plane.
GRAVITY = (0.0, -9.81, 0.0)
#: Working modes ``(+1, +1)``, both elbows out.
ELBOWS_OUT = (1, 1)

_EFFECTOR_RADIUS = 0.02  # [m], visual only
_COLORS = {
    "base": (0.35, 0.35, 0.38, 1.0),
    "proximal": (0.85, 0.45, 0.10, 1.0),  # the actuated links
    "distal": (0.20, 0.45, 0.80, 1.0),
    "effector": (0.25, 0.65, 0.30, 1.0),
}


@dataclass(frozen=True)
class FiveBarParams:
    """Geometry, inertia and gravity of an RR-RR five-bar linkage.

    Both legs share the link values (scalars); the base points differ.
    Centres of mass lie on the link axes; inertias are about the centre of
    mass, normal to the plane. Validated on construction.

    Attributes:
        base: Base joints ``A_1``, ``A_2`` [m], two ``(x, y)`` pairs.
        l1: Length of the proximal links ``A_i B_i`` [m].
        l2: Length of the distal links ``B_i E`` [m].
        lc1: Distance from ``A_i`` to the proximal link's centre of mass [m].
        lc2: Distance from ``B_i`` to the distal link's centre of mass [m].
        m1: Mass of each proximal link [kg].
        m2: Mass of each distal link [kg].
        I1: Moment of inertia of a proximal link about its centre of mass
            [kg m^2].
        I2: Moment of inertia of a distal link about its centre of mass
            [kg m^2].
        gravity: Gravity vector in the URDF frame [m/s^2], three values; the
            mechanism plane is xy, so ``(0, -9.81, 0)`` stands it upright.
        home: Home pose ``E = (x_E, y_E)`` [m].
    """

    base: tuple[tuple[float, float], tuple[float, float]]
    l1: float
    l2: float
    lc1: float
    lc2: float
    m1: float
    m2: float
    I1: float
    I2: float
    gravity: tuple[float, float, float]
    home: tuple[float, float]

    def __post_init__(self) -> None:
        """Convert to floats and tuples, and validate every field."""
        base = param_array("base", self.base, (2, 2))
        object.__setattr__(self, "base", tuple((float(x), float(y)) for x, y in base))
        for name, size in (("gravity", 3), ("home", 2)):
            value = param_array(name, getattr(self, name), (size,))
            object.__setattr__(self, name, tuple(float(v) for v in value))
        positive = ("l1", "l2", "m1", "m2", "I1", "I2")
        for name in positive:
            object.__setattr__(self, name, positive_parameter(name, getattr(self, name)))
        for lc, link in (("lc1", "l1"), ("lc2", "l2")):
            length = getattr(self, link)
            com = parameter_between(
                lc, getattr(self, lc), 0.0, length, f"0 <= {lc} <= {link} = {length}"
            )
            object.__setattr__(self, lc, com)
        if self.base[0] == self.base[1]:
            raise InvalidParametersError("base", self.base, "the two base points coincide")

    @classmethod
    def default(cls) -> FiveBarParams:
        """The five-bar of ``shared/robots.md``.

        A1 = (0, 0), A2 = (0.25, 0) m; proximal links 0.20 m, centre of mass
        0.10 m from A_i, 0.40 kg, 0.002 kg m^2; distal links 0.30 m, centre
        of mass 0.15 m from B_i, 0.30 kg, 0.003 kg m^2; gravity 9.81 m/s^2
        along -y; home E = (0.125, 0.30) m.
        """
        return cls(
            base=((0.0, 0.0), (0.25, 0.0)),
            l1=0.20,
            l2=0.30,
            lc1=0.10,
            lc2=0.15,
            m1=0.40,
            m2=0.30,
            I1=0.002,
            I2=0.003,
            gravity=GRAVITY,
            home=HOME,
        )

    def replace(self, **changes: Any) -> FiveBarParams:
        """Return a copy with some fields changed (validated again).

        Args:
            changes: New values by field name.
        """
        return replace_params(self, **changes)

    @property
    def total_mass(self) -> float:
        """Mass of the whole linkage [kg]."""
        return 2.0 * (self.m1 + self.m2)

    def with_scaled_masses(self, factor: float) -> FiveBarParams:
        """A copy with every link's mass and inertia times ``factor``.

        Args:
            factor: The scale, > 0.
        """
        from planar_pm._checks import as_number

        factor = as_number(factor, "factor", minimum=0.0, strict=True)
        return self.replace(
            m1=factor * self.m1, m2=factor * self.m2, I1=factor * self.I1, I2=factor * self.I2
        )


# -- kinematics ----------------------------------------------------------------


def _rows(value: object, name: str) -> np.ndarray:
    """``value`` as a finite (N, 2) float array."""
    return input_rows(value, 2, name)


def _row(value: object, name: str) -> np.ndarray:
    """``value`` as a finite (1, 2) float array."""
    return input_rows(value, 2, name, single=True)


def _modes(modes: object) -> np.ndarray:
    """Working modes as a (2,) float array of +1 / -1; ``None`` is elbows out."""
    if modes is None:
        return np.array(ELBOWS_OUT, dtype=float)
    try:
        arr = np.array(modes, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if arr.shape != (2,) or not np.all((arr == 1.0) | (arr == -1.0)):
        raise InvalidInputError(
            "modes",
            modes,
            f"expected two of +1 (elbow out) or -1 (elbow in), got {modes!r}",
        )
    return arr


def _assembly(assembly: int) -> float:
    if isinstance(assembly, bool) or assembly not in (1, -1):
        raise InvalidInputError(
            "assembly",
            assembly,
            f"expected +1 (E left of B1 -> B2) or -1 (the mirror), got {assembly!r}",
        )
    return float(assembly)


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles in ``(-pi, pi]``."""
    return math.pi - np.mod(math.pi - angle, 2.0 * math.pi)


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def elbow_points_batch(params: FiveBarParams, q_a: object) -> np.ndarray:
    """Elbows ``B_i = A_i + l1 (cos theta_i, sin theta_i)`` [m], shape (N, 2, 2).

    Args:
        params: The linkage.
        q_a: Actuated angles ``(theta_1, theta_2)`` [rad], shape (N, 2).
    """
    q_a = _rows(q_a, "q_a")
    return np.array(params.base)[None, :, :] + params.l1 * np.stack(
        [np.cos(q_a), np.sin(q_a)], axis=-1
    )


def elbow_points(params: FiveBarParams, q_a: object) -> np.ndarray:
    """Elbows ``B_i`` [m], shape (2, 2), for one actuated configuration.

    Args:
        params: The linkage.
        q_a: Actuated angles ``(theta_1, theta_2)`` [rad], shape (2,).
    """
    return elbow_points_batch(params, _row(q_a, "q_a"))[0]


def inverse_kinematics_batch(params: FiveBarParams, X: object, modes: object = None) -> np.ndarray:
    """Actuated angles for N end points (closed form).

    Args:
        params: The linkage.
        X: End points ``E = (x_E, y_E)`` [m], shape (N, 2).
        modes: Working modes, two of +1 (elbow out) / -1 (elbow in);
            ``None`` is elbows out ``(+1, +1)``.

    Returns:
        ``q_a = (theta_1, theta_2)`` [rad] in ``(-pi, pi]``, shape (N, 2);
        NaN for a leg that cannot reach ``E`` (the caller raises).
    """
    E = _rows(X, "X")
    # Leg 1's elbow turns counter-clockwise from A_1 -> E for "out", leg 2's clockwise.
    side = _modes(modes) * np.array([1.0, -1.0])
    d = E[:, None, :] - np.array(params.base)[None, :, :]
    r = np.hypot(d[..., 0], d[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        c = (params.l1**2 + r**2 - params.l2**2) / (2.0 * params.l1 * r)
    reach = (r > 0.0) & (np.abs(c) <= 1.0 + 1e-12)  # a leg stretched or folded, to rounding
    gamma = np.arccos(np.where(reach, np.clip(c, -1.0, 1.0), 1.0))
    theta = _wrap(np.arctan2(d[..., 1], d[..., 0]) + side[None, :] * gamma)
    return np.where(reach, theta, np.nan)


def inverse_kinematics(params: FiveBarParams, X: object, modes: object = None) -> np.ndarray:
    """Actuated angles ``q_a = (theta_1, theta_2)`` [rad] for the end point ``X``.

    Args:
        params: The linkage.
        X: End point ``E = (x_E, y_E)`` [m], shape (2,).
        modes: Working modes (see :func:`inverse_kinematics_batch`).

    Returns:
        Shape (2,); NaN for a leg that cannot reach ``E``.
    """
    return inverse_kinematics_batch(params, _row(X, "X"), modes)[0]


def forward_kinematics_batch(params: FiveBarParams, q_a: object, assembly: int = 1) -> np.ndarray:
    """End points for N actuated configurations (closed form, circle intersection).

    Args:
        params: The linkage.
        q_a: Actuated angles ``(theta_1, theta_2)`` [rad], shape (N, 2).
        assembly: +1 for ``E`` left of the directed line ``B_1 -> B_2``
            (``cross(E - B_1, E - B_2) > 0``, ``E`` above ``B_1 B_2`` with the
            elbows out), -1 for the mirror solution.

    Returns:
        ``E`` [m], shape (N, 2); NaN where the chain does not assemble
        (``|B_1 B_2| > 2 l2`` or ``B_1 = B_2``).
    """
    sign = _assembly(assembly)
    B = elbow_points_batch(params, q_a)
    u = B[:, 1] - B[:, 0]
    d = np.hypot(u[:, 0], u[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        h2 = params.l2**2 - (d / 2.0) ** 2
        ok = (d > 0.0) & (h2 >= 0.0)
        h_over_d = np.sqrt(np.where(ok, h2, 0.0)) / np.where(ok, d, 1.0)
    normal = np.stack([-u[:, 1], u[:, 0]], axis=-1)
    E = B[:, 0] + 0.5 * u + sign * h_over_d[:, None] * normal
    return np.where(ok[:, None], E, np.nan)


def forward_kinematics(params: FiveBarParams, q_a: object, assembly: int = 1) -> np.ndarray:
    """End point ``E`` [m], shape (2,), for one actuated configuration.

    See :func:`forward_kinematics_batch`; NaN if the chain does not assemble.

    Args:
        params: The linkage.
        q_a: Actuated angles ``(theta_1, theta_2)`` [rad], shape (2,).
        assembly: Assembly mode, +1 or -1 (see :func:`forward_kinematics_batch`).
    """
    return forward_kinematics_batch(params, _row(q_a, "q_a"), assembly)[0]


def working_modes(params: FiveBarParams, X: object, q_a: object) -> np.ndarray:
    """Working modes (2,) of an assembled configuration: +1 out, -1 in, 0 on the line.

    Args:
        params: The linkage.
        X: End point ``E`` [m], shape (2,).
        q_a: Actuated angles [rad], shape (2,).
    """
    E = _row(X, "X")[0]
    A, B = np.array(params.base), elbow_points(params, q_a)
    cross = _cross(E[None, :] - A, B - A) * np.array([1.0, -1.0])
    return np.sign(cross)


def assembly_mode(params: FiveBarParams, X: object, q_a: object) -> int:
    """Assembly mode of a configuration: sign of ``cross(E - B_1, E - B_2)`` (0 if flat).

    Args:
        params: The linkage.
        X: End point ``E`` [m], shape (2,).
        q_a: Actuated angles [rad], shape (2,).
    """
    E = _row(X, "X")[0]
    B = elbow_points(params, q_a)
    return int(np.sign(_cross(E - B[0], E - B[1])))


def passive_coordinates_batch(params: FiveBarParams, X: object, modes: object = None) -> np.ndarray:
    """Elbow angles ``beta_i`` for N end points, with the legs in ``modes``.

    Args:
        params: The linkage.
        X: End points ``E`` [m], shape (N, 2).
        modes: Working modes (see :func:`inverse_kinematics_batch`).

    Returns:
        ``beta_i`` [rad] in ``(-pi, pi]``, the angle of ``B_i E`` relative to
        ``A_i B_i``, shape (N, 2), in :data:`PASSIVE_JOINTS` order; NaN for a
        leg that cannot reach.
    """
    E = _rows(X, "X")
    theta = inverse_kinematics_batch(params, E, modes)
    B = elbow_points_batch(params, np.nan_to_num(theta))
    d = E[:, None, :] - B
    beta = _wrap(np.arctan2(d[..., 1], d[..., 0]) - theta)
    return np.where(np.isnan(theta), np.nan, beta)


def passive_coordinates(params: FiveBarParams, X: object, modes: object = None) -> np.ndarray:
    """Elbow angles ``beta_i`` [rad], shape (2,), at one end point.

    See :func:`passive_coordinates_batch`.

    Args:
        params: The linkage.
        X: End point ``E = (x_E, y_E)`` [m], shape (2,).
        modes: Working modes (see :func:`inverse_kinematics_batch`).
    """
    return passive_coordinates_batch(params, _row(X, "X"), modes)[0]


def joint_configuration(params: FiveBarParams, X: object, modes: object = None) -> dict[str, float]:
    """Value of every movable joint of the URDF at the end point ``X``.

    Args:
        params: The linkage.
        X: End point ``E = (x_E, y_E)`` [m], shape (2,).
        modes: Working modes (see :func:`inverse_kinematics_batch`).

    Returns:
        The angle [rad] of each joint of :data:`JOINT_NAMES` by name, a dict
        with ``leg{i}_active`` = ``theta_i``, ``leg{i}_passive`` = ``beta_i``;
        NaN for the joints of a leg that cannot reach.
    """
    E = _row(X, "X")
    theta = inverse_kinematics_batch(params, E, modes)[0]
    beta = passive_coordinates_batch(params, E, modes)[0]
    values = {ACTIVE_JOINTS[i]: float(theta[i]) for i in range(2)}
    values.update({PASSIVE_JOINTS[i]: float(beta[i]) for i in range(2)})
    return {name: values[name] for name in JOINT_NAMES}


# -- URDF ----------------------------------------------------------------------


def _material(name: str) -> yourdfpy.Material:
    return material(name, _COLORS[name])


def _disc(
    name: str, xyz: tuple[float, float, float], radius: float, length: float, mat: str
) -> yourdfpy.Visual:
    return disc(name, xyz, radius, length, _material(mat))


def _rod(name: str, length: float, material: str) -> list[yourdfpy.Visual]:
    """A cylinder along the link's x axis from its origin, and a disc marking its joint."""
    return [
        yourdfpy.Visual(
            name=f"{name}_rod",
            origin=_origin((length / 2.0, 0.0, 0.0), (0.0, math.pi / 2.0, 0.0)),
            geometry=yourdfpy.Geometry(
                cylinder=yourdfpy.Cylinder(radius=_LINK_RADIUS, length=length)
            ),
            material=_material(material),
        ),
        _disc(f"{name}_joint", (0.0, 0.0, 0.0), _JOINT_RADIUS, 0.02, material),
    ]


def build_urdf(params: FiveBarParams) -> yourdfpy.URDF:
    """The equivalent open chain of ``params`` as a yourdfpy URDF object.

    Args:
        params: The linkage.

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
    for i in range(2):
        leg = f"leg{i + 1}"
        proximal, distal, tip = f"{leg}_proximal", f"{leg}_distal", TIP_FRAMES[i]
        ax, ay = params.base[i]
        distal_visuals = _rod(distal, params.l2, "distal")
        if i == 0:  # the end point E, drawn once
            distal_visuals.append(
                _disc(
                    f"{distal}_effector", (params.l2, 0.0, 0.0), _EFFECTOR_RADIUS, 0.03, "effector"
                )
            )
        links += [
            yourdfpy.Link(
                name=proximal,
                inertial=_planar_inertial(params.m1, params.I1, params.lc1),
                visuals=_rod(proximal, params.l1, "proximal"),
            ),
            yourdfpy.Link(
                name=distal,
                inertial=_planar_inertial(params.m2, params.I2, params.lc2),
                visuals=distal_visuals,
            ),
            yourdfpy.Link(name=tip),
        ]
        joints += [
            _revolute(ACTIVE_JOINTS[i], BASE_LINK, proximal, (ax, ay, 0.0)),
            _revolute(PASSIVE_JOINTS[i], proximal, distal, (params.l1, 0.0, 0.0)),
            _fixed(f"{tip}_joint", distal, tip, (params.l2, 0.0, 0.0)),
        ]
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


def generate_urdf_text(params: FiveBarParams) -> str:
    """The URDF text for ``params``, as :func:`write_files` writes it.

    Args:
        params: The linkage.
    """
    gx, gy, gz = params.gravity
    return urdf_text(
        build_urdf(params),
        (
            " Generated by planar_pm.robots.five_bar.write_files from "
            "planar_pm.robots.five_bar.FiveBarParams. The equivalent open chain of an "
            "RR-RR five-bar linkage in the xy plane: loop cut at E (frames leg1_tip and "
            "leg2_tip), closed in the YAML file of the same name, which also declares the "
            f"gravity ({gx:g}, {gy:g}, {gz:g}) m/s^2. "
        ),
    )


def loop_declaration(params: FiveBarParams) -> LoopDeclaration:
    """The loop of ``params``: ``leg1_tip`` = ``leg2_tip`` at E (3d), gravity in the plane.

    Args:
        params: The linkage.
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
        gravity=tuple(params.gravity),
    )


def loops_yaml_text(params: FiveBarParams) -> str:
    """The loop file of ``params``, as :func:`write_files` writes it.

    Gepetto's example-parallel-robots keys (``closed_loop``, ``type``,
    ``name_mot``, and the empty ``joint_name`` / ``joint_type`` its loader
    reads), then planar_pm's own under ``planar_pm:``, gravity included.

    Args:
        params: The linkage.
    """
    return loop_declaration(params).to_yaml(
        f"Generated by planar_pm.robots.five_bar.write_files: the loop closure and gravity of\n"
        f"the {KIND} URDF of the same name (format of Gepetto's example-parallel-robots;\n"
        "planar_pm's keys under planar_pm)."
    )


def write_files(params: FiveBarParams, urdf_path: str | Path) -> tuple[Path, Path]:
    """Write the URDF of ``params`` and its loop YAML beside it (same stem), atomically.

    Args:
        params: The linkage.
        urdf_path: The URDF file to write; the loop file is the same path
            with the suffix ``.yaml``.

    Returns:
        The paths of the URDF and of the YAML written.
    """
    return write_pair(urdf_path, generate_urdf_text(params), loops_yaml_text(params))


_TWO_PI = 2.0 * math.pi

# -- the robot kind --------------------------------------------------------------


class FiveBarRobot(KindRobot):
    """The five-bar on the generic core, with closed-form inverse and forward kinematics.

    Vertical plane: gravity ``(0, -9.81, 0)`` from the loop file. Forward
    kinematics (circle intersection) gives both assembly modes and keeps the
    one nearest to the guess, so that it follows a motion as Newton would.

    Args:
        params: :class:`FiveBarParams` (default: ``FiveBarParams.default()``).
    """

    #: The kind's name, :data:`KIND`.
    kind = KIND
    params_type = FiveBarParams
    #: Name of the Pinocchio model.
    robot_name = ROBOT_NAME
    #: This module, :mod:`planar_pm.robots.five_bar`, with the URDF and loop-file writers.
    #:
    #: :meta hide-value:
    module = sys.modules[__name__]

    def __init__(self, params: Any = None) -> None:
        super().__init__(params)
        self._passive_q = tuple(self._joint_q[n] for n in PASSIVE_JOINTS)

    @property
    def defaults(self) -> KindDefaults:
        """The paper's gains and RBF grid; friction 5 mN m + 4 mN m s/rad; a circle about home.

        The friction keeps the paper's ratio of friction to actuated inertia
        (0.5 N m against ``M_a`` of about 2.3 kg m^2 on the 3-RRR; ``M_a`` is
        about 0.025 kg m^2 here).
        """
        from planar_pm.sim.trajectory import Circle

        x, y = self.params.home
        return KindDefaults(
            friction=(0.005, 0.004, 0.0),
            start=(x + 0.04 + 0.002, y - 0.002),
            demo=Circle(center=(x, y), radius=0.04, omega=math.pi / 2.0, phi=None),
            demo_duration=8.0,
        )

    # -- every solution (planar_pm.core.analysis) ---------------------------------------

    _exact_method = "closed form"

    def _configuration_at(self, q_a: np.ndarray, E: np.ndarray) -> np.ndarray:
        """The configuration with the end point at ``E``: ``beta_i = atan2(E - B_i) - theta_i``."""
        B = elbow_points(self.params, q_a)
        d = E[None, :] - B
        q = np.zeros(self.nq)
        q[self.active_index] = q_a
        q[list(self._passive_q)] = _wrap(np.arctan2(d[:, 1], d[:, 0]) - q_a)
        return q

    def _assembly_candidates(self, q_a: np.ndarray, data: Any) -> list[np.ndarray]:
        """Both circle intersections; where the circles touch (to rounding), the point twice.

        Raises:
            ContinuumError: The elbows coincide (to 1e-9 m): the end point
                may be anywhere on a circle about them.
        """
        from planar_pm.core.analysis import ContinuumError

        l2 = self.params.l2
        B = elbow_points(self.params, q_a)
        u = B[1] - B[0]
        dist = float(np.hypot(u[0], u[1]))
        if dist <= 1e-9:
            raise ContinuumError(
                q_a,
                f"the elbows coincide: E is anywhere on the circle of radius {l2:g} m about them",
            )
        h2 = l2 * l2 - 0.25 * dist * dist
        if h2 < -1e-12 * l2 * l2:
            return []
        h = math.sqrt(max(h2, 0.0))
        n = np.array([-u[1], u[0]]) / dist
        mid = B[0] + 0.5 * u
        return [self._configuration_at(q_a, mid + s * h * n) for s in (1.0, -1.0)]

    def _working_candidates(self, X: np.ndarray, data: Any) -> list[np.ndarray]:
        """The closed form in each of the four working modes that reaches ``X``."""
        out = []
        for modes in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            try:
                out.append(self._ik_closed_form(X, modes))
            except UnreachablePoseError:
                pass
        return out

    def _ik_batch(self, X: np.ndarray, modes: object) -> np.ndarray:
        """Full configurations (N, nq) of end points (N, 2), closed form; NaN rows out of reach."""
        theta = inverse_kinematics_batch(self.params, X, modes)
        Q = np.full((X.shape[0], self.nq), np.nan)
        Q[:, self.active_index] = theta
        Q[:, list(self._passive_q)] = passive_coordinates_batch(self.params, X, modes)
        Q[np.isnan(theta).any(axis=1)] = np.nan
        return Q

    def _labels_batch(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Working labels (N, 2) and assembly labels (N,) of configurations (N, nq).

        Signs of the normalised cross products (sines of the angles): 0 within
        :data:`planar_pm.core.analysis.LABEL_TOL` of a singularity.
        """
        from planar_pm.core.analysis import LABEL_TOL

        qa = Q[:, self.active_index]
        beta = Q[:, list(self._passive_q)]
        B = elbow_points_batch(self.params, qa)
        a = qa[:, 0] + beta[:, 0]
        E = B[:, 0] + self.params.l2 * np.stack([np.cos(a), np.sin(a)], axis=-1)
        A = np.array(self.params.base)[None]
        u, v = E[:, None, :] - A, B - A
        with np.errstate(invalid="ignore", divide="ignore"):
            s = _cross(u, v) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1))
            s *= np.array([1.0, -1.0])
            c = _cross(E - B[:, 0], E - B[:, 1]) / self.params.l2**2
        w = np.where(np.abs(s) <= LABEL_TOL, 0, np.sign(s)).astype(int)
        return w, np.where(np.abs(c) <= LABEL_TOL, 0, np.sign(c)).astype(int)

    def _mode_labels(self, q: np.ndarray, data: Any) -> tuple[tuple[int, ...], int]:
        """Elbows (+1 out, -1 in, 0 on the line) and the assembly side of ``B1 -> B2``."""
        w, a = self._labels_batch(q[None, :])
        return tuple(int(v) for v in w[0]), int(a[0])

    def _assembly_labels(self, Q: np.ndarray, parallel_det: np.ndarray) -> np.ndarray:
        """The five-bar's own assembly labels (``E`` left of ``B1 -> B2``: +1)."""
        return self._labels_batch(Q)[1]

    def _fk_closed_form(self, q_a: np.ndarray, q_guess: np.ndarray) -> np.ndarray:
        """Both circle intersections (scalar math), the one nearest to ``q_guess``.

        The same construction as :func:`forward_kinematics_batch`; the passive
        angles ``beta_i = atan2(E - B_i) - theta_i`` are shifted by ``2 pi k`` to
        the guess's, so that a motion stays continuous.
        """
        from planar_pm.errors import AssemblyError

        p = self.params
        t1, t2 = q_a.tolist()
        (a1x, a1y), (a2x, a2y) = p.base
        b1x, b1y = a1x + p.l1 * math.cos(t1), a1y + p.l1 * math.sin(t1)
        b2x, b2y = a2x + p.l1 * math.cos(t2), a2y + p.l1 * math.sin(t2)
        ux, uy = b2x - b1x, b2y - b1y
        d2 = ux * ux + uy * uy
        h2 = p.l2 * p.l2 - 0.25 * d2
        if d2 == 0.0 or h2 < 0.0:
            gap = math.sqrt(d2) - 2.0 * p.l2
            why = (
                "the elbows coincide (E anywhere on a circle)"
                if d2 == 0.0
                else f"the elbows are {gap:.3g} m farther apart than 2 l2"
            )
            raise AssemblyError(q_a, q_guess, np.full(2, np.nan), abs(gap), 0, why)
        k = math.sqrt(h2 / d2)
        g = q_guess.tolist()
        i1, i2 = self._passive_q
        best: tuple[float, float, float] | None = None
        for sign in (1.0, -1.0):
            ex = b1x + 0.5 * ux - sign * k * uy
            ey = b1y + 0.5 * uy + sign * k * ux
            be1 = math.atan2(ey - b1y, ex - b1x) - t1
            be2 = math.atan2(ey - b2y, ex - b2x) - t2
            be1 += _TWO_PI * round((g[i1] - be1) / _TWO_PI)
            be2 += _TWO_PI * round((g[i2] - be2) / _TWO_PI)
            dist = max(abs(be1 - g[i1]), abs(be2 - g[i2]))
            if best is None or dist < best[0]:
                best = (dist, be1, be2)
        assert best is not None
        q = q_guess.copy()
        q[self.active_index] = q_a
        q[i1], q[i2] = best[1], best[2]
        return q

    def _pose_program(self, modes: object = None) -> np.ndarray:
        """The closed form for the compiled core: per leg an RR dyad in its mode.

        For elbows out leg 1's elbow turns counter-clockwise from ``A_1 ->
        E``, leg 2's clockwise (:func:`inverse_kinematics_batch`); both angles
        wrapped into ``(-pi, pi]``, the elbow's from ``atan2(E - B_i)``.

        Args:
            modes: Two of +1 (elbow out) / -1 (elbow in); default elbows out.
        """
        q, p, modes_ = self._joint_q, self.params, _modes(modes)
        rows = []
        for i, ((ax, ay), side) in enumerate(zip(p.base, (1.0, -1.0))):
            rows.append(
                [1.0, ax, ay, 0.0, 0.0, p.l1, p.l2, float(modes_[i]) * side, 3.0]
                + [q[ACTIVE_JOINTS[i]], q[PASSIVE_JOINTS[i]], 0.0]
            )
        return np.array(rows, dtype=float)

    def _ik_closed_form(self, X: np.ndarray, modes: object) -> np.ndarray:
        values = joint_configuration(self.params, X, modes)
        theta = np.array([values[n] for n in ACTIVE_JOINTS])
        bad = np.isnan(theta)
        if bad.any():
            d = X[None, :] - np.array(self.params.base)
            dist = np.hypot(d[:, 0], d[:, 1])
            legs = [int(i) for i in np.flatnonzero(bad)]
            reach = (abs(self.params.l1 - self.params.l2), self.params.l1 + self.params.l2)
            raise UnreachablePoseError(X, legs[0], dist[legs[0]], reach, legs)
        return self.configuration_from_values(values)
