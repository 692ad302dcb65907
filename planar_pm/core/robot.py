r"""A closed-chain robot: the Pinocchio model of its open chain plus its loops.

:class:`planar_pm.ParallelRobot` is the generic core. It holds the
immutable mechanism: the ``pin.Model`` of the equivalent open chain (from a
URDF), the loop declaration (:class:`planar_pm.LoopDeclaration`), the
actuated and dependent index sets, the independent closure rows and the task
frame. Everything a computation scribbles on lives in a
:class:`planar_pm.RobotData` (the ``pin.Data`` and buffers), one per user: a
controller and a plant of the same robot never share one. Methods that take
``data=None`` use the robot's own.

One step of a controller or a plant goes through one :class:`planar_pm.State`: the
configuration assembled once (forward kinematics), the closure factored once
(LU of ``G_u``), and from it ``W``, ``Wdot``, ``M_a``, ``C_a``, ``g_a``, the
inverse and forward dynamics (paper eqs. 14-27, generic):

.. math::

    M_a = W^T M_o W,\quad C_a = W^T M_o \dot W + W^T C_o W,\quad g_a = W^T g_o,
    \qquad M_a \ddot q_a + C_a \dot q_a + g_a = \tau_a .

Coordinates: full configurations are in Pinocchio's order (``nq`` entries;
every joint has one coordinate, so ``nq == nv``), ``q_a`` in the order of
the declared motors, task poses in the declared task coordinates. Every
function that takes a guess accepts ``guess=`` a task pose or ``q_guess=`` a
full configuration (the only way for robots with no task frame).

A robot kind (:mod:`planar_pm.robots`) subclasses this class and may
override its hooks (:mod:`planar_pm.core.hooks`: closed-form fast paths
such as ``_fk_closed_form``, ``_ik_closed_form`` and ``_pose_program``, its
own coordinate order, :attr:`planar_pm.ParallelRobot.defaults`).

This module is the facade: the public methods with their documentation,
the generic versions of the hooks, and the compiled dispatch of the hot
calls (inverse and forward dynamics, assembly), inlined because a helper
call costs a tenth of a 4 us call. The work lives below it: the checked
structure in :mod:`planar_pm.core.mechanism`, the Newton solves in
``planar_pm.core.kinematics`` (on :mod:`planar_pm.core.solvers`), the
motion of a task path in ``planar_pm.core.motion``, batches in
``planar_pm.core.batch``, ``planar-pm info`` in ``planar_pm.core.reports``,
modes in :mod:`planar_pm.core.analysis`, maps in :mod:`planar_pm.core.maps`,
one instant in :mod:`planar_pm.core.state`. It stays over 800 lines for
its public API's documentation: over 700 of its lines are the docstrings of
the 60 methods users call.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import (
    as_vector,
    count,
    finite_result,
    input_rows,
    positive_number,
    starts_and_seed,
    tolerance,
)
from planar_pm._io import read_text
from planar_pm.core import batch, compiled, derivatives, kinematics, motion, reports
from planar_pm.core import regressor as regression
from planar_pm.core.closure import (
    Factor,
)
from planar_pm.core.defaults import KindDefaults
from planar_pm.core.derivatives import (
    ForwardDynamicsDerivatives,
    ForwardDynamicsDerivativesBatch,
    InverseDynamicsDerivatives,
    InverseDynamicsDerivativesBatch,
    LinearModel,
)
from planar_pm.core.dynamics import ActiveDynamics, flat_layout
from planar_pm.core.loops import LoopDeclaration
from planar_pm.core.mechanism import Mechanism
from planar_pm.core.numerics import (
    FK_TOL,
    LIMIT_TOL,
    MAX_TOL,
    SINGULAR_THRESHOLD,
    inverse_condition,
    limited_coordinates,
    within_limits,
)
from planar_pm.core.regressor import BaseParameters
from planar_pm.core.state import RobotData, SingularityMargins, State
from planar_pm.errors import (
    AssemblyError,
    InvalidInputError,
    SingularConfigurationError,
    UnreachablePoseError,
    UrdfError,
)

if TYPE_CHECKING:
    from planar_pm.core.analysis import Solutions
    from planar_pm.core.maps import OrientationWorkspace, PathCheck, WorkspaceMap

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ParallelRobot:
    """A planar closed-chain robot on a Pinocchio model (the generic core).

    Build one with :func:`planar_pm.load_robot` (a shipped kind, or a URDF
    plus a loop file), :meth:`from_urdf` or :meth:`from_urdf_text`.

    Args:
        model: Pinocchio model of the equivalent open chain (its gravity is
            set from ``loops.gravity`` when given).
        loops: The loop declaration.
        name: A name for messages and records.
        urdf_text: The URDF's text (recorded in results, used for visuals).
        urdf_path: The URDF file, if any (meshes are found beside it).

    Raises:
        MechanismError: A declared frame or joint is missing, a joint has more
            than one coordinate, or the mobility differs from the number of
            actuated joints.

    Attributes:
        model: The open chain's ``pin.Model``.
        declaration: The :class:`planar_pm.LoopDeclaration`.
        n_active: Number of actuated joints.
        active_joints: Their names, in ``q_a`` order.
        active_index: Their Pinocchio ``v`` (and ``q``) indices.
        dependent_index: The other indices, ascending.
        task_coordinates: The task's coordinate names (empty without a task).
        closure: The :class:`planar_pm.core.closure.Closure` (independent rows).
    """

    #: Name of the robot kind (``"urdf"`` for a robot loaded from files).
    kind = "urdf"

    def __init__(
        self,
        model: pin.Model,
        loops: LoopDeclaration,
        *,
        name: str | None = None,
        urdf_text: str | None = None,
        urdf_path: Path | None = None,
    ) -> None:
        self.model = model
        self.declaration = loops
        self.name = name or model.name or "robot"
        self.urdf_text = urdf_text
        self.urdf_path = urdf_path
        mech = Mechanism.of(model, loops)
        #: The checked structure (:class:`planar_pm.core.mechanism.Mechanism`).
        self.mechanism = mech
        self.n_active = mech.n_active
        self.active_joints = mech.active_joints
        self.active_index = mech.active_index
        self.dependent_index = mech.dependent_index
        self.mobility = mech.mobility
        self.loop_frames = mech.loop_frames
        self.closure = mech.closure
        self.task_coordinates = mech.task_coordinates
        self.task_dim = mech.task_dim
        #: Per actuated joint, whether it is prismatic (units m and N) or revolute.
        self.prismatic = mech.prismatic
        self._task_id = mech.task_id
        self._task_rows = mech.task_rows
        self._q_home = mech.home_q
        self._revolute_indices = mech.revolute_indices
        self._data = RobotData(model)
        self._visual_model: pin.GeometryModel | None = None
        self._tmpdir: tempfile.TemporaryDirectory[str] | None = None
        self._kept_defaults: KindDefaults | None = None

    # -- construction ------------------------------------------------------------

    @classmethod
    def from_urdf(cls, urdf: str | Path, loops: str | Path | LoopDeclaration) -> ParallelRobot:
        """Load a URDF of the open chain and its loop file (YAML).

        Args:
            urdf: Path of the URDF file of the equivalent open chain (its
                meshes are found beside it).
            loops: Path of the loop file (YAML, see :mod:`planar_pm.core.loops`),
                or a :class:`planar_pm.LoopDeclaration`.

        Raises:
            InvalidInputError: ``urdf`` is not a path, or ``loops`` neither a
                path nor a declaration.
            UrdfError: No such file, not a URDF, or Pinocchio cannot build a
                model from it.
            MechanismError: The loop file is bad or does not fit the model.
        """
        if not isinstance(urdf, (str, Path)):
            raise InvalidInputError("urdf", urdf, "expected a path")
        path = Path(urdf).resolve()
        if not path.is_file():
            raise UrdfError(str(path), "no such file")
        if isinstance(loops, LoopDeclaration):
            decl = loops
        elif isinstance(loops, (str, Path)):
            decl = LoopDeclaration.from_yaml(loops)
        else:
            raise InvalidInputError(
                "loops", loops, "expected a loop file path or a LoopDeclaration"
            )
        text = read_text(path, lambda why: UrdfError(str(path), why))
        _check_urdf_xml(text, str(path))
        model = build_model(lambda: pin.buildModelFromUrdf(str(path)), str(path))
        return cls(model, decl, urdf_text=text, urdf_path=path)

    @classmethod
    def from_urdf_text(
        cls, text: str, loops: LoopDeclaration | str, *, name: str | None = None
    ) -> ParallelRobot:
        """Build from URDF text and a loop declaration (object or YAML text).

        Args:
            text: The URDF's text (the equivalent open chain).
            loops: A :class:`planar_pm.LoopDeclaration`, or the text of a loop
                file (YAML).
            name: A name for messages and records (default: the model's name,
                else ``"robot"``).

        Raises:
            InvalidInputError: ``text`` is not a string, or ``loops`` neither a
                declaration nor a string.
            UrdfError: Not a URDF, or Pinocchio cannot build a model from it.
            MechanismError: The loop text is bad or does not fit the model.
        """
        if isinstance(loops, LoopDeclaration):
            decl = loops
        elif isinstance(loops, str):
            decl = LoopDeclaration.from_yaml_text(loops)
        else:
            raise InvalidInputError("loops", loops, "expected loop YAML text or a LoopDeclaration")
        if not isinstance(text, str):
            raise InvalidInputError("text", text, "expected the URDF's text")
        _check_urdf_xml(text, "<text>")
        model = build_model(lambda: pin.buildModelFromXML(text), "<text>")
        return cls(model, decl, name=name, urdf_text=text)

    def __repr__(self) -> str:
        task = ", ".join(self.task_coordinates) or "none"
        return (
            f"{type(self).__name__}({self.name!r}, kind={self.kind!r}, nq={self.model.nq}, "
            f"actuated={list(self.active_joints)}, task=({task}))"
        )

    # -- sizes, data, records ------------------------------------------------------

    @property
    def nq(self) -> int:
        """Number of configuration coordinates of the open chain."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (equal to ``nq``)."""
        return int(self.model.nv)

    @property
    def has_task(self) -> bool:
        """Whether the robot declares a task frame."""
        return self._task_id is not None

    @property
    def defaults(self) -> KindDefaults:
        """Settings that fit this robot (gains, friction, RBF centres, demo).

        A robot made from another by :meth:`with_inertial_parameters` or
        :meth:`with_payload` keeps the other's (the same chain, other masses).
        """
        kept = getattr(self, "_kept_defaults", None)
        return KindDefaults() if kept is None else kept

    @property
    def home_pose(self) -> np.ndarray:
        """A task pose inside the workspace (the declaration's ``home``)."""
        if self.declaration.home is None:
            if not self.has_task:
                raise InvalidInputError("home_pose", None, f"{self.name} has no task frame")
            q0 = self.home_configuration
            try:  # the home configuration's actuated joints, assembled
                q = self.full_configuration(q0.take(self.active_index), q_guess=q0)
            except AssemblyError as exc:
                raise InvalidInputError(
                    "home_pose",
                    None,
                    f"{self.name}: the home configuration does not assemble ({exc}); "
                    "declare planar_pm.home or planar_pm.home_configuration",
                ) from exc
            return self.task_pose(q)
        return np.array(self.declaration.home, dtype=float)

    @property
    def home_configuration(self) -> np.ndarray:
        """Start of Newton's methods (nq,) [rad or m], the declaration's or zero."""
        return self._q_home.copy()

    # -- the robot's own coordinate order, start and modes (hooks, core.hooks) ----

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """A configuration (or velocity) in the robot's own order to Pinocchio's.

        The same order (a copy) for every robot but a kind with an order of
        its own (the 3-RRR's paper order ``[q_a, q_p, X]``).

        Args:
            q: A configuration (nq,) or velocity (nv,), the robot's order.
        """
        return np.array(q, dtype=float)

    def from_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """A configuration (or velocity) in Pinocchio's order to the robot's own.

        Args:
            q: A configuration (nq,) or velocity (nv,), Pinocchio's order.
        """
        return np.array(q, dtype=float)

    def start_configuration(self, X: object, modes: object = None) -> np.ndarray:
        """The configuration (nq,), Pinocchio order, a run starts in at task pose ``X``.

        :meth:`pose_configuration` in working mode ``modes``, checked against
        the singularity thresholds (a kind may check its own way: the
        3-RRR's workspace check and the paper's thresholds).

        Args:
            X: Task pose (task_dim,) [m, rad].
            modes: Working mode, as the kind defines it (``None``: its default).

        Raises:
            UnreachablePoseError: ``X`` is out of reach.
            SingularConfigurationError: Too near a singularity.
        """
        return self.pose_configuration(X, modes)

    def _modes(self, modes: object) -> object:
        """A working mode in the kind's own form, checked (``None`` stays ``None``)."""
        return modes

    def _configuration_at(self, q_a: np.ndarray, X: np.ndarray) -> np.ndarray | None:
        """A kind's configuration of an assembled ``(q_a, X)`` in closed form, or None."""
        return None

    @property
    def hot_path(self) -> str:
        """Which path runs this robot's dynamics, in words (:mod:`planar_pm.core.compiled`)."""
        if compiled.BACKEND == "compiled" and self._compiled_chain(self.create_data()) is None:
            return "python (the compiled core does not take this robot)"
        return compiled.describe()

    def report(self, samples: int = 61) -> Iterator[str]:
        """A summary of the robot for ``planar-pm info``, line by line, with checks that run.

        Structure, loops and task; an inverse-forward kinematics round trip
        from the start pose; the holding effort; and along the demo path the
        largest closure residual and the least singularity margins. A kind
        may add its own (the 3-RRR: the paper's parameters and numbers).

        Args:
            samples: Points along the demo path.
        """
        return reports.report(self, samples)

    def base_points(self) -> np.ndarray:
        """World ``(x, y)`` [m] of the mechanism's joints on the ground, (k, 2), in joint order.

        Every joint whose parent is the ground, except massless prismatic
        ones (a platform's virtual ``x``/``y`` sliders are no base joints of
        the mechanism). Ground joints do not move: their placements say
        where they are.
        """
        m = self.model
        pts = [
            m.jointPlacements[j].translation[:2]
            for j in range(1, m.njoints)
            if m.parents[j] == 0
            and not (m.inertias[j].mass == 0.0 and "P" in m.joints[j].shortname()[10:12])
        ]
        return np.array(pts, dtype=float).reshape(-1, 2)

    def create_data(self) -> RobotData:
        """New scratch for one user (a controller, a plant, a thread)."""
        return RobotData(self.model)

    def _d(self, data: object) -> RobotData:
        """``data`` checked to be this robot's scratch; ``None``: the robot's own.

        The robot's own scratch is shared by every call that passes no
        ``data``: two threads using one robot must each pass their own.
        """
        if data is None:
            return self._data
        own = self._data
        if not isinstance(data, RobotData):
            raise InvalidInputError("data", data, "expected a RobotData (robot.create_data())")
        if data.njoints != own.njoints or data.nv != own.nv:
            raise InvalidInputError("data", data, "a RobotData of another robot")
        return data

    def spec(self) -> dict[str, Any]:
        """A JSON-serialisable record from which :func:`planar_pm.robot_from_spec` rebuilds it."""
        return {
            "kind": self.kind,
            "name": self.name,
            "urdf": self.urdf_text,
            "urdf_path": None if self.urdf_path is None else str(self.urdf_path),
            "loops": self.declaration.to_yaml(),
        }

    @property
    def actuated_units(self) -> tuple[str, ...]:
        """Unit of each actuated coordinate, ``"m"`` (prismatic) or ``"rad"``."""
        return tuple("m" if p else "rad" for p in self.prismatic)

    @property
    def effort_units(self) -> tuple[str, ...]:
        """Unit of each actuated effort, ``"N"`` (prismatic) or ``"N m"``."""
        return tuple("N" if p else "N m" for p in self.prismatic)

    def active_coordinates(self, q: np.ndarray) -> np.ndarray:
        """``q_a`` (n_a,) of a full configuration or velocity (Pinocchio order).

        Args:
            q: Full configuration (nq,) [rad or m] or velocity (nv,)
                [rad/s or m/s], Pinocchio order.
        """
        return as_vector(q, self.nq, "q").take(self.active_index)

    def actuated_vector(self, tau_a: np.ndarray) -> np.ndarray:
        """A full (nv,) vector with ``tau_a`` at the actuated joints, zero elsewhere.

        Args:
            tau_a: Actuated values (n_a,), e.g. efforts [N m or N].
        """
        out = np.zeros(self.nv)
        out[self.active_index] = as_vector(tau_a, self.n_active, "tau_a")
        return out

    @property
    def visual_model(self) -> pin.GeometryModel:
        """The URDF's visual geometry (``pin.buildGeomFromUrdf``), built on first use."""
        if self._visual_model is None:
            if self.urdf_path is not None:
                self._visual_model = pin.buildGeomFromUrdf(
                    self.model,
                    str(self.urdf_path),
                    pin.GeometryType.VISUAL,
                    package_dirs=[str(self.urdf_path.parent)],
                )
            else:
                self._tmpdir = tempfile.TemporaryDirectory(prefix="planar_pm_")
                self._write_assets(Path(self._tmpdir.name))
                self._visual_model = pin.buildGeomFromUrdfString(
                    self.model,
                    self.urdf_text or "",
                    pin.GeometryType.VISUAL,
                    package_dirs=[self._tmpdir.name],
                )
        return self._visual_model

    def _write_assets(self, directory: Path) -> None:
        """Write the meshes a generated URDF refers to (kinds that have some)."""

    def mjcf_text(self, **options: Any) -> str:
        """The robot as a MuJoCo model: MJCF text (see :mod:`planar_pm.core.mjcf`).

        The open chain's bodies with the same inertias, its joints as hinges
        and slides (``qpos``/``qvel`` in Pinocchio's order), the loops as
        ``<connect>`` (3d) or ``<weld>`` (6d) equalities between sites,
        motors on the actuated joints (``ctrl`` is ``tau_a``) with the URDF's
        limits, the friction as ``damping`` and ``frictionloss``, the visuals
        as non-colliding massless geoms, the gravity. MuJoCo's constraints are
        soft: its accelerations agree with :meth:`forward_dynamics` to about
        1e-4 relative (the guide page "MuJoCo and Gymnasium").

        Args:
            **options: The settings of :class:`planar_pm.core.mjcf.MjcfOptions`:
                ``friction`` (default ``"kind"``: :attr:`defaults`' friction;
                ``None``: none), ``visuals``, ``visual_group``, ``timestep``
                [s], ``integrator``, ``solver``, ``iterations``, ``tolerance``,
                ``solref``, ``solimp``, ``limits``, ``keyframe`` (a ``home``
                key at an assembled configuration, default on: MuJoCo's
                ``qpos0`` leaves the loops open), ``bound_mass`` [kg],
                ``bound_inertia`` [kg m^2], ``name``.

        Raises:
            InvalidInputError: An unknown option or a bad value, or a robot
                that has no MJCF form (a joint with no MuJoCo counterpart, a
                massless body that cannot be merged, an inertia MuJoCo refuses).
        """
        from planar_pm.core import mjcf

        return mjcf.mjcf_text(self, **options)

    def write_mjcf(self, path: str | Path, **options: Any) -> Path:
        """Write :meth:`mjcf_text` to ``path`` (atomically); returns the path.

        Args:
            path: The MJCF file to write (``.xml``); its folder is made if absent.
            **options: As :meth:`mjcf_text`.

        Raises:
            InvalidInputError: As :meth:`mjcf_text`, or ``path`` is not a path.
        """
        from planar_pm.core import mjcf

        return mjcf.write_mjcf(self, path, **options)

    # -- task frame ---------------------------------------------------------------

    def _need_task(self) -> None:
        if self._task_id is None:
            raise InvalidInputError(
                "task", None, f"{self.name} declares no task frame (planar_pm.task_frame)"
            )

    def task_pose(self, q: np.ndarray, *, data: RobotData | None = None) -> np.ndarray:
        """The task pose (task_dim,) of a full configuration ``q`` (Pinocchio order).

        ``x``, ``y``: the task frame's origin in world coordinates [m];
        ``phi``: its rotation about the world z axis, ``atan2(R_10, R_00)`` [rad].

        Args:
            q: Full configuration (nq,) [rad or m] (loops closed or not).
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
        """
        self._need_task()
        d = self._d(data).pin
        qv = as_vector(q, self.nq, "q")
        pin.framesForwardKinematics(self.model, d, qv)
        return self._task_from_data(d)

    def _task_from_data(self, d: pin.Data) -> np.ndarray:
        M = d.oMf[self._task_id]
        out = []
        for c in self.task_coordinates:
            if c == "x":
                out.append(M.translation[0])
            elif c == "y":
                out.append(M.translation[1])
            else:
                out.append(math.atan2(M.rotation[1, 0], M.rotation[0, 0]))
        return np.array(out, dtype=float)

    def _task_jacobian_from_data(self, d: pin.Data) -> np.ndarray:
        """Rows of the task frame's LWA Jacobian; needs computeJointJacobians."""
        J = pin.getFrameJacobian(self.model, d, self._task_id, _LWA)
        return J[self._task_rows]

    def task_jacobian(self, q: np.ndarray, *, data: RobotData | None = None) -> np.ndarray:
        """``dX/dq`` (task_dim, nv) of the open chain at ``q`` (no closure applied).

        Rows of the task frame's ``LOCAL_WORLD_ALIGNED`` Jacobian.

        Args:
            q: Full configuration (nq,), Pinocchio order [rad or m].
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
        """
        self._need_task()
        d = self._d(data).pin
        pin.computeJointJacobians(self.model, d, as_vector(q, self.nq, "q"))
        return self._task_jacobian_from_data(d)

    # -- closure --------------------------------------------------------------------

    def loop_residual(self, q: np.ndarray, *, data: RobotData | None = None) -> np.ndarray:
        """All rows of the closure residual at ``q`` (Pinocchio order) [m, rad].

        3 rows per 3d loop (``p_A - p_B``), 6 per 6d loop (``log6``); zero when
        assembled.

        Args:
            q: Full configuration (nq,), Pinocchio order [rad or m].
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
        """
        d = self._d(data).pin
        return self.closure.residual(d, as_vector(q, self.nq, "q"))

    def _residual_and_pose(self, q: np.ndarray, data: RobotData) -> tuple[float, np.ndarray]:
        """Max-norm of the full closure residual and the task pose (empty without a task).

        One forward kinematics for both: the plant's per-step check. A kind
        may override it with closed forms.
        """
        d = data.pin
        pin.framesForwardKinematics(self.model, d, q)
        res = self.closure.residual_from_data(d)
        worst = float(np.abs(res).max()) if res.size else 0.0
        return worst, (self._task_from_data(d) if self._task_id is not None else np.zeros(0))

    def _task_poses(self, Q: np.ndarray, data: RobotData) -> np.ndarray:
        """The task poses (N, task_dim) of configurations (N, nq): the plant's pose, row by row.

        On the compiled core in one call (Pinocchio's forward kinematics per row,
        as :meth:`_task_from_data`), else row by row here.
        """
        cc = data.compiled if data.compiled is not None else self._compiled_chain(data)
        if cc and len(Q) and self._task_id is not None:
            X, status = cc.task_poses(np.ascontiguousarray(Q, dtype=float))
            if status == 0:
                return X
        out = np.empty((len(Q), self.task_dim))
        for k, q in enumerate(Q):
            out[k] = self._residual_and_pose(q, data)[1]
        return out

    def closure_jacobian(self, q: np.ndarray, *, data: RobotData | None = None) -> np.ndarray:
        """``G`` (rank, nv): the independent rows of the closure Jacobian at ``q``.

        Args:
            q: Full configuration (nq,), Pinocchio order [rad or m].
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
        """
        d = self._d(data).pin
        return self.closure.jacobian(d, as_vector(q, self.nq, "q"))

    # -- forward kinematics -----------------------------------------------------------

    def _fk_closed_form(self, q_a: np.ndarray, q_guess: np.ndarray) -> np.ndarray | None:
        """A kind's closed-form forward kinematics: full q near ``q_guess``, or None."""
        return None

    def _start(self, guess: object, q_guess: object, data: RobotData | None = None) -> np.ndarray:
        """A full configuration to start Newton from (``guess`` a task pose)."""
        if q_guess is not None:
            if guess is not None:
                raise InvalidInputError("guess", guess, "give guess= or q_guess=, not both")
            return as_vector(q_guess, self.nq, "q_guess")
        if guess is None:
            return self.home_configuration
        self._need_task()
        X = as_vector(guess, self.task_dim, "guess")
        try:
            return self.pose_configuration(X, check=False, data=data)
        except UnreachablePoseError:
            return self.home_configuration

    def full_configuration(
        self,
        q_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        tol: float = FK_TOL,
        max_iter: int = 50,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """The assembled configuration (nq,), Pinocchio order, at ``q_a``.

        Newton's method on the independent closure rows with ``q_a`` fixed
        (unknowns: the dependent coordinates), from ``q_guess`` or from the
        configuration of the task pose ``guess``, each step halved until the
        residual falls: it converges to the assembly mode of the guess. A
        kind's closed form is used when it has one.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            guess: A task pose (task_dim,) [m, rad] to start from: Newton
                starts at its configuration (:meth:`pose_configuration`,
                unchecked; the home configuration if it is out of reach).
            q_guess: Instead of ``guess``, a full configuration (nq,),
                Pinocchio order, to start from; with neither, the
                :attr:`home_configuration`.
            tol: Closure tolerance [m, rad], max-norm of the kept rows, in
                ``(0, MAX_TOL]`` (a kind's closed form needs none).
            max_iter: Newton iteration limit, >= 1.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Raises:
            InvalidInputError: A bad argument, or both ``guess`` and ``q_guess``.
            AssemblyError: No convergence (no assembly near the guess, or a
                parallel singularity); also when the full residual (every row,
                the removed ones too) is not closed.
        """
        qa = as_vector(q_a, self.n_active, "q_a")
        tol, max_iter = tolerance(tol, MAX_TOL), count("max_iter", max_iter)
        d = self._d(data)
        if tol == FK_TOL and max_iter == 50:  # the compiled core's (the default)
            return self._assembled(qa, guess, q_guess, d)
        return self._assemble(qa, guess, q_guess, d, tol, max_iter)

    def _assemble(
        self,
        qa: np.ndarray,
        guess: object,
        q_guess: object,
        data: RobotData,
        tol: float = FK_TOL,
        max_iter: int = 50,
    ) -> np.ndarray:
        """:meth:`full_configuration` of a checked ``qa`` (a kind may override it)."""
        q0 = self._start(guess, q_guess, data)
        q0[self.active_index] = qa
        q = self._fk_closed_form(qa, q0)
        if q is not None:
            return q
        return kinematics.newton_fk(self, qa, q0, tol, max_iter, data)

    def forward_kinematics(
        self,
        q_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        tol: float = FK_TOL,
        max_iter: int = 50,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """The task pose (task_dim,) [m, rad] of the chain assembled at ``q_a``.

        See :meth:`full_configuration` for the guesses and the errors.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            guess: Task pose to start from, as :meth:`full_configuration`.
            q_guess: Full configuration to start from, as
                :meth:`full_configuration`.
            tol: Closure tolerance [m, rad], as :meth:`full_configuration`.
            max_iter: Newton iteration limit, as :meth:`full_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
        """
        self._need_task()
        q = self.full_configuration(
            q_a, guess, q_guess=q_guess, tol=tol, max_iter=max_iter, data=data
        )
        return self.task_pose(q, data=data)

    # -- inverse kinematics ---------------------------------------------------------

    def _ik_closed_form(self, X: np.ndarray, modes: object) -> np.ndarray | None:
        """A kind's closed-form inverse kinematics: full q, or None (no closed form).

        Raises:
            UnreachablePoseError: ``X`` is out of reach.
        """
        return None

    def pose_configuration(
        self,
        X: object,
        modes: object = None,
        *,
        q_guess: object = None,
        check: bool = True,
        tol: float = FK_TOL,
        max_iter: int = 50,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """The full configuration (nq,), Pinocchio order, at task pose ``X``.

        The kind's closed form in working mode ``modes`` when it has one and
        no ``q_guess`` is given; else Newton's method on ``[closure; task(q) -
        X] = 0`` over all coordinates from ``q_guess`` (default the home
        configuration), which converges to the working mode of the guess.

        Args:
            X: Task pose (task_dim,) [m, rad].
            modes: Working mode, as the kind defines it (closed form only;
                ``None``: the kind's default).
            q_guess: Start of Newton's method (nq,), Pinocchio order; not
                with ``modes``.
            check: Raise when the result is too near a singularity
                (:meth:`check_singularity_margins` thresholds).
            tol: Closure and task tolerance of Newton's method [m, rad], in
                ``(0, MAX_TOL]``.
            max_iter: Newton iteration limit, >= 1.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Raises:
            InvalidInputError: A bad argument; ``modes`` with ``q_guess``, or
                for a robot without a closed form.
            UnreachablePoseError: No solution (closed form), or Newton failed.
            SingularConfigurationError: ``check`` and too near a singularity.
        """
        self._need_task()
        Xv = as_vector(X, self.task_dim, "X")
        tol, max_iter = tolerance(tol, MAX_TOL), count("max_iter", max_iter)
        q = None
        if q_guess is None:
            q = self._ik_closed_form(Xv, modes)
        elif modes is not None:
            raise InvalidInputError("modes", modes, "give modes= or q_guess=, not both")
        if q is None and modes is not None:
            raise InvalidInputError(
                "modes", modes, f"{self.name} has no closed-form inverse kinematics: give q_guess="
            )
        if q is None:
            q0 = (
                self.home_configuration
                if q_guess is None
                else as_vector(q_guess, self.nq, "q_guess")
            )
            q = kinematics.newton_ik(self, Xv, q0, tol, max_iter, self._d(data))
            self._inside_limits(Xv, q)
        if check:
            self.check_singularity_margins(q, data=data)
        return q

    def _inside_limits(self, X: np.ndarray, q: np.ndarray) -> None:
        """Newton's solution ``q`` inside the URDF's position limits, as :meth:`within_limits`.

        Raises:
            UnreachablePoseError: The first coordinate outside its range (a
                prismatic joint beyond its stroke), named.
        """
        m = self.model
        lo, hi = m.lowerPositionLimit, m.upperPositionLimit
        for i in limited_coordinates(lo, hi, self._revolute_indices):
            if not lo[i] - LIMIT_TOL <= q[i] <= hi[i] + LIMIT_TOL:
                j = next(
                    j for j in range(1, m.njoints) if m.idx_qs[j] <= i < m.idx_qs[j] + m.nqs[j]
                )
                raise UnreachablePoseError(
                    X,
                    None,
                    reason=f"inverse kinematics (Newton) puts joint {m.names[j]} at {q[i]:.6g}, "
                    f"outside its range [{lo[i]:.6g}, {hi[i]:.6g}] (the URDF's limits)",
                )

    def inverse_kinematics(
        self,
        X: object,
        modes: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """Actuated coordinates (n_a,) [rad or m] at task pose ``X``.

        See :meth:`pose_configuration` (no singularity check here).

        Args:
            X: Task pose (task_dim,) [m, rad].
            modes: Working mode, as :meth:`pose_configuration`.
            q_guess: Start of Newton's method (nq,), as :meth:`pose_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
        """
        q = self.pose_configuration(X, modes, q_guess=q_guess, check=False, data=data)
        return q.take(self.active_index)

    # -- every solution: assembly and working modes ----------------------------------------

    def _assembly_candidates(self, q_a: np.ndarray, data: RobotData) -> list[np.ndarray] | None:
        """A kind's exact candidates for :meth:`assembly_modes` (full q's), or None."""
        return None

    def _working_candidates(self, X: np.ndarray, data: RobotData) -> list[np.ndarray] | None:
        """A kind's exact candidates for :meth:`working_modes` (full q's), or None."""
        return None

    def _mode_labels(self, q: np.ndarray, data: RobotData) -> tuple[tuple[int, ...], int]:
        """``(working-mode label, assembly label)`` of an assembled ``q``.

        Generic: no working-mode label, the sign of the parallel determinant.
        """
        from planar_pm.core.analysis import parallel_determinant

        det = parallel_determinant(self, q, data)
        return (), int(self._assembly_labels(q[None, :], np.array([det]))[0])

    def _assembly_labels(self, Q: np.ndarray, parallel_det: np.ndarray) -> np.ndarray:
        """Assembly labels (N,) of configurations (N, nq) with their parallel determinants.

        Generic: the determinant's sign, 0 within
        :data:`planar_pm.core.analysis.LABEL_TOL`; a kind may have its own.
        """
        from planar_pm.core.analysis import LABEL_TOL

        return np.where(np.abs(parallel_det) <= LABEL_TOL, 0, np.sign(parallel_det)).astype(int)

    def assembly_modes(
        self,
        q_a: object,
        *,
        starts: int = 256,
        seed: int = 0,
        data: RobotData | None = None,
    ) -> Solutions:
        """Every real configuration of the chain at ``q_a`` (forward kinematics, all solutions).

        The kind's exact method (the 3-RRR's and 3-RPR's degree-10 eliminant,
        at most six real roots; the five-bar's two circle intersections),
        else Newton's method from ``starts`` random dependent coordinates
        (seeded; probabilistic). Every solution closes every loop to
        :data:`planar_pm.core.analysis.SOLUTION_TOL` and keeps ``q_a``; two
        modes merging at a parallel singularity are one solution of
        multiplicity 2. Sorted by task pose (orientation first); see
        :mod:`planar_pm.core.analysis`.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            starts: Random starts of the generic method (1 to 100 000).
            seed: Their seed, an integer >= 0.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Returns:
            :class:`planar_pm.Solutions`, empty where the chain
            does not close. Solutions outside the URDF's position limits (the
            3-RPR's strokes) are left out; where a curve of solutions passes
            (the five-bar with coincident elbows, a 3-RRR with parallel
            distal links and its elbow triangle congruent to its platform),
            ``continuum`` says where.
        """
        from planar_pm.core import analysis

        qa = as_vector(q_a, self.n_active, "q_a")
        starts, seed = starts_and_seed(starts, seed)
        d = self._d(data)
        try:
            cands = self._assembly_candidates(qa, d)
        except analysis.ContinuumError as exc:
            return analysis.Solutions((), "assembly", self._exact_method, qa.copy(), exc.why)
        method = "multi-start" if cands is None else self._exact_method
        if cands is None:
            cands = analysis.multistart_assembly(self, qa, starts, seed, d)
        return analysis.finish(self, cands, qa, "assembly", method, d)

    def working_modes(
        self,
        X: object,
        *,
        starts: int = 256,
        seed: int = 0,
        data: RobotData | None = None,
    ) -> Solutions:
        """Every configuration at task pose ``X`` (inverse kinematics, all solutions).

        The kind's closed form in every working mode (3-RRR: up to 8,
        five-bar: up to 4, 3-RPR: 1), else Newton's method on ``[closure;
        task - X]`` from ``starts`` random configurations. Two branches of a
        leg meeting at its serial singularity are one solution of
        multiplicity 2. See :meth:`assembly_modes` for the rest.

        Args:
            X: Task pose (task_dim,) [m, rad].
            starts: Random starts of the generic method (1 to 100 000).
            seed: Their seed, an integer >= 0.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Returns:
            :class:`planar_pm.Solutions`, empty where the pose is out of reach.
        """
        from planar_pm.core import analysis

        self._need_task()
        Xv = as_vector(X, self.task_dim, "X")
        starts, seed = starts_and_seed(starts, seed)
        d = self._d(data)
        cands = self._working_candidates(Xv, d)
        method = "multi-start" if cands is None else "closed form"
        if cands is None:
            cands = analysis.multistart_working(self, Xv, starts, seed, d)
        return analysis.finish(self, cands, Xv, "working", method, d)

    def _ik_batch(self, X: np.ndarray, modes: object) -> np.ndarray | None:
        """A kind's batched closed-form inverse kinematics: (N, nq) with NaN rows, or None."""
        return None

    @property
    def characteristic_length(self) -> float:
        """Length [m] that makes the task orientation commensurate with positions.

        The maps' condition number uses ``d(x, y, L phi)``. Generic: the
        mean distance at the home configuration from the task frame to the
        loop frames carried by the same body (a platform's radius), else 1 m.
        """
        if "phi" not in self.task_coordinates or self._task_id is None:
            return 1.0
        d = self.model.createData()
        pin.framesForwardKinematics(self.model, d, self.home_configuration)
        body = self.model.frames[self._task_id].parentJoint
        p0 = d.oMf[self._task_id].translation
        dist = [
            float(np.linalg.norm(d.oMf[f].translation[:2] - p0[:2]))
            for lf in self.loop_frames
            for f in (lf.a, lf.b)
            if self.model.frames[f].parentJoint == body
        ]
        dist = [x for x in dist if x > 1e-9]
        return float(np.mean(dist)) if dist else 1.0

    def workspace(
        self,
        phi: float | None = None,
        modes: object = None,
        *,
        resolution: int = 400,
        bounds: tuple[float, float, float, float] | None = None,
        dynamic: bool = False,
    ) -> WorkspaceMap:
        """Reachability, singularity and performance maps of one orientation and working mode.

        See :func:`planar_pm.core.maps.workspace`; draw them with
        :func:`planar_pm.viz.maps.plot_workspace`.

        Args:
            phi: Orientation [rad] for 3-DOF robots (default: the home pose's).
            modes: Working mode, as the kind's inverse kinematics takes it; for a
                robot from files, a start configuration ``q`` (nq,).
            resolution: Grid points per axis (8 to 4000).
            bounds: ``(x0, x1, y0, y1)`` [m]; default
                :func:`planar_pm.core.maps.default_bounds`.
            dynamic: Also the effort map (``M_o`` per point: slower).

        Returns:
            The :class:`planar_pm.WorkspaceMap`.
        """
        from planar_pm.core import maps

        return maps.workspace(
            self, phi, modes, resolution=resolution, bounds=bounds, dynamic=dynamic
        )

    def orientation_workspace(
        self,
        phi_range: tuple[float, float],
        modes: object = None,
        *,
        n_phi: int = 19,
        resolution: int = 200,
        bounds: tuple[float, float, float, float] | None = None,
    ) -> OrientationWorkspace:
        """Total and maximal workspaces over an orientation range.

        See :func:`planar_pm.core.maps.orientation_workspace`.

        Args:
            phi_range: ``(phi_min, phi_max)`` [rad], inclusive.
            modes: Working mode (or start configuration), as :meth:`workspace`.
            n_phi: Orientations sampled, >= 1.
            resolution: Grid points per axis (8 to 4000).
            bounds: ``(x0, x1, y0, y1)`` [m]; default the union of the
                :func:`planar_pm.core.maps.default_bounds` of ``phi_min``, the
                middle and ``phi_max``.

        Returns:
            The :class:`planar_pm.OrientationWorkspace`.
        """
        from planar_pm.core import maps

        return maps.orientation_workspace(
            self, phi_range, modes, n_phi=n_phi, resolution=resolution, bounds=bounds
        )

    def check_path(
        self,
        X: object,
        times: object = None,
        modes: object = None,
        *,
        threshold: float | None = None,
    ) -> PathCheck:
        """Singularity margins and assembly mode along a task path.

        See :func:`planar_pm.core.maps.check_path`.

        Args:
            X: Task poses (N, task_dim) [m, rad], or a
                :class:`planar_pm.Trajectory` (any object with a
                ``position(t)`` method), sampled at ``times``.
            times: Sample times (N,) [s]; default ``0, 1, ...`` (required with
                a trajectory).
            modes: Working mode (or start configuration), as :meth:`workspace`.
            threshold: Margin below which a sample is too near a singularity
                (default :data:`planar_pm.core.numerics.SINGULAR_THRESHOLD`).

        Returns:
            The :class:`planar_pm.PathCheck`.
        """
        from planar_pm.core import maps

        return maps.check_path(self, X, times, modes, threshold=threshold)

    #: How a kind's :meth:`_assembly_candidates` finds them (for the record).
    _exact_method = "polynomial"

    # -- velocities and motion ----------------------------------------------------------

    def actuated_task_jacobian(self, q: np.ndarray, *, data: RobotData | None = None) -> np.ndarray:
        """``dX/dq_a`` (task_dim, n_a) of the closed chain at an assembled ``q``: ``J_X W``.

        The task Jacobian in the actuated coordinates; :meth:`task_jacobian`
        is the open chain's ``J_X = dX/dq``, and ``W = dq/dq_a``
        (:attr:`planar_pm.State.W`) the velocity map between them.

        Args:
            q: Full configuration (nq,), Pinocchio order, loops closed
                (:meth:`state_at` checks it) [rad or m].
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Raises:
            AssemblyError: ``q`` does not close the loops.
            SingularConfigurationError: At a parallel singularity.
        """
        st = self.state_at(q, data=data)
        return self._task_jacobian_from_data(st.data.pin) @ st.W

    def joint_motion(
        self,
        times: np.ndarray,
        X: np.ndarray,
        Xd: np.ndarray,
        Xdd: np.ndarray,
        modes: object = None,
        *,
        check: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Actuated motion ``(q_a, qd_a, qdd_a)`` (N, n_a) of a task motion (N, task_dim).

        Per sample: the configuration by the kind's closed form or Newton from
        the previous sample (so that the working mode is kept), then ``[G;
        J_X] v = [0; Xdot]`` and ``[G; J_X] a = [-Gdot v; Xddot - Jdot_X v]``,
        whose actuated rows are ``qd_a`` and ``qdd_a``. With ``check`` the
        singularity margins of every sample are computed at the end in one
        batched SVD.

        Args:
            times: Sample times (N,) [s] (for the error messages).
            X: Task poses (N, task_dim).
            Xd: Task velocities (N, task_dim).
            Xdd: Task accelerations (N, task_dim).
            modes: Working mode (the kind's closed form, every sample, each
                revolute coordinate kept continuous); without a closed form,
                later samples start Newton from the previous configuration.
            check: Raise :class:`planar_pm.ReferencePathError` at the first time
                the path is out of reach or too near a singularity.
        """
        return motion.joint_motion(self, times, X, Xd, Xdd, modes, check=check)

    def _checked_motion(
        self,
        times: np.ndarray,
        X: np.ndarray,
        Xd: np.ndarray,
        Xdd: np.ndarray,
        modes: object,
        stride: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, motion.PathSamples | None]:
        """:meth:`joint_motion` with ``check``, and the samples a run's path check reads.

        :func:`planar_pm.core.motion.checked_motion`: where the compiled
        reference pass runs, its samples ``0, stride, ...`` with their exact
        margins (:class:`planar_pm.core.motion.PathSamples`), else ``None``.
        A class with its own :meth:`joint_motion` and not this gets its
        :meth:`joint_motion` and ``None``.

        Args:
            times: Sample times (N,) [s].
            X: Task poses (N, task_dim).
            Xd: Task velocities (N, task_dim).
            Xdd: Task accelerations (N, task_dim).
            modes: Working mode, as :meth:`joint_motion`.
            stride: Every how many samples the path check looks (>= 1).
        """
        if type(self).joint_motion is not ParallelRobot.joint_motion:
            return (*self.joint_motion(times, X, Xd, Xdd, modes, check=True), None)
        return motion.checked_motion(self, times, X, Xd, Xdd, modes, stride)

    # -- singularities ----------------------------------------------------------------------

    def singularity_margins(
        self, q: np.ndarray, *, data: RobotData | None = None
    ) -> SingularityMargins:
        """:class:`planar_pm.SingularityMargins` at a full configuration ``q`` (Pinocchio order).

        Args:
            q: Full configuration (nq,), Pinocchio order [rad or m].
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
        """
        d = self._d(data).pin
        qv = as_vector(q, self.nq, "q")
        G = self.closure.jacobian(d, qv)
        par = inverse_condition(G[:, self.dependent_index])
        ser = None
        if self.has_task:
            ser = inverse_condition(np.vstack((G, self._task_jacobian_from_data(d))))
        return SingularityMargins(par, ser)

    def check_singularity_margins(
        self,
        q: np.ndarray,
        *,
        serial_threshold: float = SINGULAR_THRESHOLD,
        parallel_threshold: float = SINGULAR_THRESHOLD,
        data: RobotData | None = None,
    ) -> SingularityMargins:
        """Raise if ``q`` is too near a singularity; else return the margins.

        Args:
            q: Full configuration (nq,), Pinocchio order [rad or m].
            serial_threshold: Smallest serial margin accepted, >= 0.
            parallel_threshold: Smallest parallel margin accepted, >= 0.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Returns:
            The :class:`planar_pm.SingularityMargins` at ``q``.

        Raises:
            SingularConfigurationError: A margin below its threshold, or zero.
        """
        serial_threshold = positive_number("serial_threshold", serial_threshold, allow_zero=True)
        parallel_threshold = positive_number(
            "parallel_threshold", parallel_threshold, allow_zero=True
        )
        m = self.singularity_margins(q, data=data)
        if m.serial is not None and (m.serial < serial_threshold or m.serial == 0.0):
            raise SingularConfigurationError("serial", m.serial, serial_threshold, q=q)
        if m.parallel < parallel_threshold or m.parallel == 0.0:
            raise SingularConfigurationError("parallel", m.parallel, parallel_threshold, q=q)
        return m

    def within_limits(self, Q: object) -> np.ndarray:
        """Which configurations lie inside the URDF's position limits (N,) bool.

        Prismatic joints always (the 3-RPR's strokes); revolute ones only
        where the limits span less than a turn
        (:func:`planar_pm.core.numerics.within_limits`).

        Args:
            Q: Configurations (N, nq) or one (nq,), Pinocchio order [rad or m].
        """
        arr = np.atleast_2d(np.asarray(Q, dtype=float))
        if arr.ndim != 2 or arr.shape[1] != self.nq:
            raise InvalidInputError("Q", Q, f"expected (N, {self.nq}) configurations")
        m = self.model
        return within_limits(
            m.lowerPositionLimit, m.upperPositionLimit, self._revolute_indices, arr
        )

    def in_workspace(
        self,
        X: object,
        modes: object = None,
        *,
        data: RobotData | None = None,
        **thresholds: float,
    ) -> bool:
        """Whether ``X`` is reachable (in ``modes``) and clear of singularities.

        Args:
            X: Task pose (task_dim,) [m, rad].
            modes: Working mode, as :meth:`pose_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
            **thresholds: ``serial_threshold``, ``parallel_threshold`` of
                :meth:`check_singularity_margins`.
        """
        try:
            q = self.pose_configuration(X, modes, check=False, data=data)
            self.check_singularity_margins(q, data=data, **thresholds)
        except (UnreachablePoseError, SingularConfigurationError):
            return False
        return True

    # -- states and dynamics ------------------------------------------------------------------

    def state(
        self,
        q_a: object,
        qd_a: object = None,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> State:
        """The :class:`planar_pm.State` at ``(q_a, qd_a)``: assembled from the guess, factored once.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s], or ``None`` for a
                configuration only.
            guess: A task pose (task_dim,) to assemble from, as
                :meth:`full_configuration`.
            q_guess: Instead of ``guess``, a full configuration (nq,) to
                assemble from, as :meth:`full_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Raises:
            AssemblyError: The chain does not close near the guess.
            SingularConfigurationError: At a parallel singularity.
        """
        qa = as_vector(q_a, self.n_active, "q_a")
        qda = None if qd_a is None else as_vector(qd_a, self.n_active, "qd_a")
        return self._state(qa, qda, guess, q_guess, self._d(data))

    def _state(
        self,
        qa: np.ndarray,
        qda: np.ndarray | None,
        guess: object,
        q_guess: object,
        data: RobotData,
    ) -> State:
        q = self._assembled(qa, guess, q_guess, data)
        G = self.closure.jacobian(data.pin, q)
        return State(self, data, q, qda, self.closure.factor(G))

    def state_at(
        self,
        q: object,
        qd_a: object = None,
        *,
        data: RobotData | None = None,
        tol: float | None = 1e-9,
    ) -> State:
        """The :class:`planar_pm.State` at an assembled full configuration ``q`` (Pinocchio order).

        Args:
            q: Full configuration (nq,), loops closed [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s], or ``None`` for a
                configuration only.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
            tol: Closure tolerance checked first [m, rad]; ``None`` skips the
                check (a plant integrating every coordinate keeps the loops
                closed itself).

        Raises:
            AssemblyError: ``q`` does not close the loops to ``tol``.
            SingularConfigurationError: At a parallel singularity.
        """
        data = self._d(data)
        qv = as_vector(q, self.nq, "q")
        if tol is not None:
            tol = positive_number("tol", tol)
            res = self.closure.residual(data.pin, qv)
            worst = float(np.abs(res).max()) if res.size else 0.0
            if worst > tol:
                raise AssemblyError(
                    qv.take(self.active_index), qv, qv, worst, 0, f"q is not assembled (> {tol:g})"
                )
        qda = None if qd_a is None else as_vector(qd_a, self.n_active, "qd_a")
        return State(self, data, qv, qda, self.closure.factor(self.closure.jacobian(data.pin, qv)))

    def inverse_dynamics(
        self,
        q_a: object,
        qd_a: object,
        qdd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """``tau_a = M_a qdd_a + C_a qd_a + g_a`` (n_a,) [N m or N], frictionless.

        See :meth:`State.inverse_dynamics`.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            qdd_a: Actuated accelerations (n_a,) [rad/s^2 or m/s^2].
            guess: A task pose (task_dim,) to assemble from, as
                :meth:`full_configuration`.
            q_guess: Instead of ``guess``, a full configuration (nq,) to
                assemble from, as :meth:`full_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Raises:
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity.
        """
        return self.inverse_dynamics_and_configuration(
            q_a, qd_a, qdd_a, guess, q_guess=q_guess, data=data
        )[0]

    def inverse_dynamics_batch(
        self,
        Q: object,
        qd_a: object,
        qdd_a: object,
        *,
        tol: float | None = 1e-9,
        data: RobotData | None = None,
        threads: int | None = None,
    ) -> np.ndarray:
        """``tau_a`` (N, n_a) of N assembled states at once (:meth:`State.inverse_dynamics`).

        The compiled core loops over the rows in C++, on every core; the
        Python path (the reference) builds a :meth:`state_at` per row.

        Args:
            Q: Full configurations (N, nq), Pinocchio order, loops closed
                [rad or m].
            qd_a: Actuated rates (N, n_a) [rad/s or m/s].
            qdd_a: Actuated accelerations (N, n_a) [rad/s^2 or m/s^2].
            tol: Closure tolerance checked on every row first [m, rad];
                ``None`` skips the check.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
            threads: Threads of the compiled core (default: one per core;
                batches under 64 rows per thread use fewer).

        Raises:
            AssemblyError: A row does not close the loops to ``tol``.
            SingularConfigurationError: A row is at a parallel singularity.
        """
        return batch.run_batch(
            self, "inverse_dynamics", Q, qd_a, qdd_a, "qdd_a", tol, data, threads
        )

    def forward_dynamics_batch(
        self,
        Q: object,
        qd_a: object,
        tau_a: object,
        *,
        tol: float | None = 1e-9,
        data: RobotData | None = None,
        threads: int | None = None,
    ) -> np.ndarray:
        """``qdd_a`` (N, n_a) of N assembled states at once (:meth:`State.forward_dynamics`).

        ``qdd_a = M_a^-1 (tau_a - C_a qd_a - g_a)`` per row, frictionless;
        arguments as :meth:`inverse_dynamics_batch`, with the efforts
        ``tau_a`` in place of the accelerations.

        Args:
            Q: Full configurations (N, nq), Pinocchio order, loops closed
                [rad or m].
            qd_a: Actuated rates (N, n_a) [rad/s or m/s].
            tau_a: Actuated efforts (N, n_a) [N m or N].
            tol: Closure tolerance checked on every row first [m, rad];
                ``None`` skips the check.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
            threads: Threads of the compiled core (default: one per core;
                batches under 64 rows per thread use fewer).

        Raises:
            AssemblyError: A row does not close the loops to ``tol``.
            SingularConfigurationError: A row is at a parallel singularity,
                or its ``M_a`` is singular.
        """
        return batch.run_batch(
            self, "forward_dynamics", Q, qd_a, tau_a, "tau_a", tol, data, threads
        )

    def inverse_dynamics_and_configuration(
        self,
        q_a: object,
        qd_a: object,
        qdd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`inverse_dynamics` and the full configuration it assembled.

        For loops that track the assembly mode: pass the configuration (or an
        extrapolation of it) as the next ``q_guess``.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            qdd_a: Actuated accelerations (n_a,) [rad/s^2 or m/s^2].
            guess: A task pose (task_dim,) to assemble from, as
                :meth:`full_configuration`.
            q_guess: Instead of ``guess``, a full configuration (nq,) to
                assemble from, as :meth:`full_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Returns:
            The efforts ``tau_a`` (n_a,) [N m or N] and the assembled full
            configuration ``q`` (nq,), Pinocchio order, as a pair.

        Raises:
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity.
        """
        d = self._data if data is None else self._d(data)
        cc = d.compiled
        if cc is None:
            cc = self._compiled_chain(d)
        if cc and (guess is None or q_guess is None):
            # The compiled core: assembly from the guess (a configuration, or a task
            # pose made one in C++) and the projection, one call. Inlined, as in
            # forward_dynamics: a shared helper costs one more Python frame, 0.09 us
            # of a 3.7 us call (the controllers' call).
            if guess is None:
                g, pose = (self._compiled_home if q_guess is None else q_guess), False
            else:
                g, pose = guess, True
            tau_c = np.empty(self.n_active)
            q_c = np.empty(self.nq)
            try:  # it checks sizes and finiteness itself (status 5)
                status = cc.inverse_dynamics(q_a, qd_a, qdd_a, g, FK_TOL, 50, tau_c, q_c, pose)
            except TypeError:  # not float arrays (lists, ...): checked, converted, again
                n = self.n_active
                status = cc.inverse_dynamics(
                    as_vector(q_a, n, "q_a"),
                    as_vector(qd_a, n, "qd_a"),
                    as_vector(qdd_a, n, "qdd_a"),
                    self._guess_vector(g, pose),
                    FK_TOL,
                    50,
                    tau_c,
                    q_c,
                    pose,
                )
            if status == 0:
                return tau_c, q_c
            if status == _BUSY:
                raise _busy(d)
            # else the Python path below raises the library's error
        n = self.n_active
        qa = as_vector(q_a, n, "q_a")
        qda = as_vector(qd_a, n, "qd_a")
        qdda = as_vector(qdd_a, n, "qdd_a")
        data = d
        # the State's computation, inlined: this is every controller's one call per step
        q = self._assemble(qa, guess, q_guess, data)
        closure = self.closure
        f = closure.factor(closure.jacobian(data.pin, q))
        v = data.v
        v[self.active_index] = qda
        v[self.dependent_index] = f.dependent_velocity(qda)
        tau = self._projected_rnea(data, q, v, f, qdda)
        return finite_result(tau, "inverse_dynamics", qd_a=qda, qdd_a=qdda), q

    def _compiled_chain(self, data: RobotData) -> Any:
        """``data``'s compiled closed chain, made on first use; ``None``: the Python path."""
        cc = data.compiled
        if cc is None:
            cc = data.compiled = compiled.closed_chain(self) or False
            if cc and not hasattr(self, "_compiled_home"):
                #: the start of a compiled call without a guess (:meth:`_start`'s)
                self._compiled_home = self.home_configuration
                #: where active_dynamics' compiled call puts each array
                self._compiled_layout = flat_layout(self.nq, self.nv, self.n_active)
        return cc or None

    def _guess_vector(self, g: object, pose: bool) -> np.ndarray:
        """A compiled call's guess, checked: a task pose or a full configuration."""
        if pose:
            self._need_task()
            return as_vector(g, self.task_dim, "guess")
        return as_vector(g, self.nq, "q_guess")

    def _pose_program(self, modes: object = None) -> np.ndarray | None:
        """How the compiled core makes a task pose a configuration in working mode ``modes``.

        The Python path's :meth:`_start` takes :meth:`pose_configuration`
        (unchecked): a kind's closed form in its default working mode, or
        Levenberg-Marquardt from the home configuration
        (:func:`planar_pm.core.kinematics.newton_ik`).
        The compiled core does the same in C++: a kind returns its closed
        form as a program of legs (rows of 12 numbers, the types of
        ``csrc/closed_chain.cpp``'s ``set_pose_start``: the platform's own
        coordinates, an RR dyad, an RP leg); the generic robot an empty
        program (Levenberg-Marquardt). ``None``: no compiled pose start (no
        task frame, ``nq != nv``, or a kind's closed form without a
        program), so a ``guess`` runs the Python path. A kind's program in
        ``modes`` (its own form, :meth:`_modes`; ``None`` its default) is also
        the configuration of every sample of the compiled reference pass
        (:func:`planar_pm.core.motion.joint_motion`), which the tests hold
        equal to :meth:`_ik_batch` in every mode.

        Args:
            modes: The working mode, as :meth:`_ik_closed_form` takes it.
        """
        if self._task_id is None or self.nq != self.nv:
            return None
        if type(self)._ik_closed_form is not ParallelRobot._ik_closed_form:
            return None  # a closed form the compiled core does not know
        return np.empty((0, 12))

    def _assembled(
        self, qa: np.ndarray, guess: object, q_guess: object, data: RobotData
    ) -> np.ndarray:
        """:meth:`_assemble` at the default tolerance, on the compiled core where it runs."""
        cc = data.compiled
        if cc is None:
            cc = self._compiled_chain(data)
        if cc and (guess is None or q_guess is None):
            if guess is None:
                g, pose = (self._compiled_home if q_guess is None else q_guess), False
            else:
                g, pose = guess, True
            q_c = np.empty(self.nq)
            status = cc.assemble(qa, self._guess_vector(g, pose), FK_TOL, 50, q_c, pose)
            if status == 0:
                return q_c
            if status == _BUSY:
                raise _busy(data)
        return self._assemble(qa, guess, q_guess, data)

    @property
    def has_own_assembly(self) -> bool:
        """Whether this robot's kind assembles by a method of its own.

        True where a kind overrides forward kinematics (a closed form, the
        3-RRR's Newton on the platform pose): the compiled core then runs its
        Newton method only from starts near closing the loops
        (:data:`planar_pm.core.compiled.FAR`), so that both paths reach the
        kind's assembly mode.
        """
        cls = type(self)
        return (
            cls._assemble is not ParallelRobot._assemble
            or cls._fk_closed_form is not ParallelRobot._fk_closed_form
        )

    def _projected_rnea(
        self, data: RobotData, q: np.ndarray, v: np.ndarray, f: Factor, qdd_a: np.ndarray
    ) -> np.ndarray:
        """``W^T rnea(q, v, W qdd_a + Wdot qd_a)``, one LU (:meth:`State.inverse_dynamics`)."""
        ia, iu = self.active_index, self.dependent_index
        a = data.a
        a[ia] = qdd_a
        a[iu] = 0.0
        a[iu] = f.solve(-self.closure.drift(data.pin, q, v, a))
        tau = pin.rnea(self.model, data.pin, q, v, a)
        lam = f.solve_transposed(tau.take(iu))
        return tau.take(ia) - f.Ga.T @ lam

    def forward_dynamics(
        self,
        q_a: object,
        qd_a: object,
        tau_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """``qdd_a = M_a^-1 (tau_a - C_a qd_a - g_a)`` (n_a,) [rad/s^2 or m/s^2], frictionless.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            tau_a: Actuated efforts (n_a,) [N m or N].
            guess: A task pose (task_dim,) to assemble from, as
                :meth:`full_configuration`.
            q_guess: Instead of ``guess``, a full configuration (nq,) to
                assemble from, as :meth:`full_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Raises:
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity, or where
                ``M_a`` is singular.
        """
        d = self._data if data is None else self._d(data)
        cc = d.compiled
        if cc is None:
            cc = self._compiled_chain(d)
        if cc and (guess is None or q_guess is None):  # compiled; on a failure Python raises
            if guess is None:
                g, pose = (self._compiled_home if q_guess is None else q_guess), False
            else:
                g, pose = guess, True
            qdd = np.empty(self.n_active)
            q_c = np.empty(self.nq)
            try:
                status = cc.forward_dynamics(q_a, qd_a, tau_a, g, FK_TOL, 50, qdd, q_c, pose)
            except TypeError:  # not float arrays (lists, ...): checked, converted, again
                n = self.n_active
                status = cc.forward_dynamics(
                    as_vector(q_a, n, "q_a"),
                    as_vector(qd_a, n, "qd_a"),
                    as_vector(tau_a, n, "tau_a"),
                    self._guess_vector(g, pose),
                    FK_TOL,
                    50,
                    qdd,
                    q_c,
                    pose,
                )
            if status == 0:
                return qdd
            if status == _BUSY:
                raise _busy(d)
        st = self.state(q_a, qd_a, guess, q_guess=q_guess, data=data)
        return st.forward_dynamics(as_vector(tau_a, self.n_active, "tau_a"))

    def inverse_dynamics_derivatives(
        self,
        q_a: object,
        qd_a: object,
        qdd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> InverseDynamicsDerivatives:
        """``tau_a`` and its exact Jacobians in the actuated coordinates, along the loops.

        Moving ``q_a`` moves the dependent coordinates with it (assembly),
        ``qd_a`` moves every joint rate through ``W``, and the acceleration
        keeps the loops closed (:mod:`planar_pm.core.derivatives`: from
        Pinocchio's RNEA and frame-acceleration derivatives, no finite
        differences).

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            qdd_a: Actuated accelerations (n_a,) [rad/s^2 or m/s^2].
            guess: A task pose (task_dim,) to assemble from, as
                :meth:`full_configuration`.
            q_guess: Instead of ``guess``, a full configuration (nq,) to
                assemble from, as :meth:`full_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Returns:
            :class:`planar_pm.InverseDynamicsDerivatives`: ``tau_a``, the
            assembled ``q``, ``dtau_dq``, ``dtau_dqd`` and ``dtau_dqdd``
            (``M_a``).

        Raises:
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity.
        """
        d = self._data if data is None else self._d(data)
        out = self._compiled_derivatives(False, q_a, qd_a, qdd_a, guess, q_guess, d)
        if out is not None:
            return out
        st = self.state(q_a, qd_a, guess, q_guess=q_guess, data=d)
        qdda = as_vector(qdd_a, self.n_active, "qdd_a")
        return derivatives.inverse_dynamics_derivatives(self, st, qdda)

    def forward_dynamics_derivatives(
        self,
        q_a: object,
        qd_a: object,
        tau_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> ForwardDynamicsDerivatives:
        """``qdd_a`` and its exact Jacobians in the actuated coordinates, along the loops.

        ``dqdd_dtau = M_a^-1``, ``dqdd_dq = -M_a^-1 dtau_dq`` and ``dqdd_dqd =
        -M_a^-1 dtau_dqd`` at the accelerations ``tau_a`` gives
        (:meth:`inverse_dynamics_derivatives`), frictionless.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            tau_a: Actuated efforts (n_a,) [N m or N].
            guess: A task pose (task_dim,) to assemble from, as
                :meth:`full_configuration`.
            q_guess: Instead of ``guess``, a full configuration (nq,) to
                assemble from, as :meth:`full_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Returns:
            :class:`planar_pm.ForwardDynamicsDerivatives`: ``qdd_a``, the
            assembled ``q`` (the next ``q_guess`` along a trajectory),
            ``dqdd_dq``, ``dqdd_dqd`` and ``dqdd_dtau``.

        Raises:
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity, or where
                ``M_a`` is singular.
        """
        d = self._data if data is None else self._d(data)
        out = self._compiled_derivatives(True, q_a, qd_a, tau_a, guess, q_guess, d)
        if out is not None:
            return out
        st = self.state(q_a, qd_a, guess, q_guess=q_guess, data=d)
        taua = as_vector(tau_a, self.n_active, "tau_a")
        return derivatives.forward_dynamics_derivatives(self, st, taua)

    def inverse_dynamics_derivatives_batch(
        self,
        q_a: object,
        qd_a: object,
        qdd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
        threads: int | None = None,
    ) -> InverseDynamicsDerivativesBatch:
        """:meth:`inverse_dynamics_derivatives` of N states at once, stacked.

        Each row is assembled at its ``q_a`` from the start given (one for
        every row, or one per row), as the single call would be, and its
        rows equal N single calls. The compiled core shares the rows among
        threads; a row it refuses goes through the single call, and a row
        that fails there (no assembly, a singularity) is NaN with ``ok``
        false instead of raising. For speed give starts near the rows (a
        trajectory's previous configurations): for a kind with its own
        forward kinematics, a row whose start leaves the loops open by more
        than :data:`planar_pm.core.compiled.FAR` of the robot's extent is
        assembled by the kind's method on the Python path, as in the single
        call.

        Args:
            q_a: Actuated coordinates (N, n_a) [rad or m].
            qd_a: Actuated rates (N, n_a) [rad/s or m/s].
            qdd_a: Actuated accelerations (N, n_a) [rad/s^2 or m/s^2].
            guess: Task poses to assemble from, (task_dim,) for every row or
                (N, task_dim), as :meth:`full_configuration`.
            q_guess: Instead of ``guess``, full configurations (nq,) or (N, nq).
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
            threads: Threads of the compiled core (default: one per core;
                batches under 64 rows per thread use fewer).

        Returns:
            The stacked record
            (:class:`planar_pm.core.derivatives.InverseDynamicsDerivativesBatch`):
            ``tau_a`` (N, n_a), ``q`` (N, nq), ``dtau_dq``, ``dtau_dqd``, ``dtau_dqdd``
            (N, n_a, n_a) and ``ok`` (N,).

        Raises:
            InvalidInputError: A bad argument (shapes, non-finite values, both
                guesses).
        """
        return InverseDynamicsDerivativesBatch(
            *batch.run_derivatives_batch(
                self, False, q_a, qd_a, qdd_a, guess, q_guess, data, threads
            )
        )

    def forward_dynamics_derivatives_batch(
        self,
        q_a: object,
        qd_a: object,
        tau_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
        threads: int | None = None,
    ) -> ForwardDynamicsDerivativesBatch:
        """:meth:`forward_dynamics_derivatives` of N states at once, stacked.

        As :meth:`inverse_dynamics_derivatives_batch`, with the efforts
        ``tau_a`` in place of the accelerations; a row where ``M_a`` is
        singular is NaN with ``ok`` false too.

        Args:
            q_a: Actuated coordinates (N, n_a) [rad or m].
            qd_a: Actuated rates (N, n_a) [rad/s or m/s].
            tau_a: Actuated efforts (N, n_a) [N m or N].
            guess: Task poses to assemble from, (task_dim,) for every row or
                (N, task_dim), as :meth:`full_configuration`.
            q_guess: Instead of ``guess``, full configurations (nq,) or (N, nq).
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.
            threads: Threads of the compiled core (default: one per core;
                batches under 64 rows per thread use fewer).

        Returns:
            The stacked record
            (:class:`planar_pm.core.derivatives.ForwardDynamicsDerivativesBatch`):
            ``qdd_a`` (N, n_a), ``q`` (N, nq), ``dqdd_dq``, ``dqdd_dqd``, ``dqdd_dtau``
            (N, n_a, n_a) and ``ok`` (N,).

        Raises:
            InvalidInputError: A bad argument (shapes, non-finite values, both
                guesses).
        """
        return ForwardDynamicsDerivativesBatch(
            *batch.run_derivatives_batch(
                self, True, q_a, qd_a, tau_a, guess, q_guess, data, threads
            )
        )

    def linearize(
        self,
        q_a: object,
        qd_a: object,
        tau_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        friction: Any = None,
        dt: float | None = None,
        data: RobotData | None = None,
    ) -> LinearModel:
        """The linear model of ``x = (q_a, qd_a)``, ``u = tau_a`` about an operating point.

        ``A = [[0, I], [dqdd_dq, dqdd_dqd]]``, ``B = [[0], [M_a^-1]]`` from
        :meth:`forward_dynamics_derivatives` (exact, along the loops), at the
        net efforts ``tau_a - F(qd_a)`` when a friction law is given (its
        viscous part in ``A``); with ``dt`` the zero-order-hold
        discretisation (:class:`planar_pm.LinearModel`).

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            tau_a: Actuated efforts (n_a,) [N m or N] (at an equilibrium, the
                holding efforts: :meth:`inverse_dynamics` at zero rate and
                acceleration).
            guess: A task pose (task_dim,) to assemble from.
            q_guess: Instead of ``guess``, a full configuration (nq,).
            friction: A :class:`planar_pm.Friction`, or ``None``.
            dt: Sampling period [s] of a discrete model, or ``None``.
            data: Per-user scratch (:class:`planar_pm.RobotData`); default the
                robot's own.

        Raises:
            InvalidInputError: A bad argument.
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity.
        """
        n = self.n_active
        qa = as_vector(q_a, n, "q_a")
        qda = as_vector(qd_a, n, "qd_a")
        taua = as_vector(tau_a, n, "tau_a")
        if dt is not None:
            dt = positive_number("dt", dt)
        net = taua if friction is None else taua - friction.torque(qda)
        fdd = self.forward_dynamics_derivatives(qa, qda, net, guess, q_guess=q_guess, data=data)
        return derivatives.linear_model(fdd, qa, qda, taua, friction, dt)

    def _compiled_derivatives(
        self,
        forward: bool,
        q_a: object,
        qd_a: object,
        third: object,
        guess: object,
        q_guess: object,
        data: RobotData,
    ) -> Any:
        """The compiled core's forward or inverse dynamics derivatives (their record), or ``None``.

        ``None``: the Python path (not compiled, both guesses, or a failure,
        whose error the Python path raises).
        """
        cc = data.compiled
        if cc is None:
            cc = self._compiled_chain(data)
        if not cc or (guess is not None and q_guess is not None):
            return None
        if guess is None:
            g, pose = (self._compiled_home if q_guess is None else q_guess), False
        else:
            g, pose = guess, True
        sizes: tuple[int, int, int] | None = self.__dict__.get("_derivative_sizes")
        if sizes is None:  # the sizes of a compiled derivative call's result (n_a, nq, all)
            na, nq = self.n_active, self.nq
            sizes = self.__dict__["_derivative_sizes"] = (na, nq, na + nq + 3 * na * na)
        na, nq, size = sizes
        out = np.empty(size)
        call = cc.forward_dynamics_derivatives if forward else cc.inverse_dynamics_derivatives
        try:
            status = call(q_a, qd_a, third, g, FK_TOL, 50, out, pose)
        except TypeError:  # not float arrays: the Python path checks and converts
            return None
        if status:
            if status == _BUSY:
                raise _busy(data)
            return None
        return derivatives.from_buffer(forward, out, na, nq)

    def active_dynamics(
        self,
        q_a: object,
        qd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> ActiveDynamics:
        """Every matrix of the closed chain's dynamics at ``(q_a, qd_a)`` (paper eq. 27), one call.

        ``M_a = W^T M_o W``, ``C_a = W^T M_o Wdot + W^T C_o W``, ``g_a = W^T
        g_o``, with ``W`` and ``Wdot`` and the open chain's ``M_o`` and
        ``C_o`` (Christoffel), rows in Pinocchio's order
        (:class:`planar_pm.ActiveDynamics`). On the compiled core, assembly
        and matrices are one call whichever guess is given.

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            guess: A task pose (task_dim,) to assemble from, as
                :meth:`full_configuration`.
            q_guess: Instead of ``guess``, a full configuration (nq,) to
                assemble from, as :meth:`full_configuration`.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Raises:
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity.
        """
        d = self._data if data is None else self._d(data)
        out = ActiveDynamics._compiled(self, q_a, qd_a, guess, q_guess, d, None, FK_TOL)
        if out is not None:
            return out
        return ActiveDynamics.of(self.state(q_a, qd_a, guess, q_guess=q_guess, data=d))

    def project_state(
        self, q: np.ndarray, v: np.ndarray, *, data: RobotData | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Project a state (Pinocchio order) onto the constraint manifold.

        Keeps ``q_a`` and ``qd_a``; the dependent coordinates by forward
        kinematics from ``q``, their rates by ``W qd_a``. For integrators
        (the plant) that let the loops drift by rounding.

        Args:
            q: Full configuration (nq,), Pinocchio order [rad or m], near the
                constraint manifold.
            v: Full velocity (nv,), Pinocchio order [rad/s or m/s].
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`create_data`) to compute on; default the robot's own.

        Returns:
            The projected configuration (nq,) and velocity (nv,), as a pair.

        Raises:
            AssemblyError: The chain does not close near ``q``.
            SingularConfigurationError: At a parallel singularity.
        """
        data = self._d(data)
        qv, vv = as_vector(q, self.nq, "q"), as_vector(v, self.nv, "v")
        st = self.state(
            qv.take(self.active_index), vv.take(self.active_index), q_guess=qv, data=data
        )
        assert st.v is not None
        return st.q, st.v

    # -- linear in the inertial parameters (planar_pm.core.regressor) ---------------------

    def inertial_parameters(self) -> np.ndarray:
        """The open chain's standard parameters (10 nb,), Pinocchio's order.

        Per body (named by its joint, :meth:`parameter_names`): ``m, m c_x,
        m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz`` [kg, kg m, kg m^2],
        the inertia about the joint frame's origin, in its axes; so that
        ``regressor(...) @ inertial_parameters()`` is :meth:`inverse_dynamics`.
        """
        return regression.inertial_parameters(self.model)

    def parameter_names(
        self, *, friction: bool = False, armature: bool = False, offset: bool = False
    ) -> tuple[str, ...]:
        """Names of :meth:`regressor`'s columns (``<joint>.m``, ..., ``<joint>.fv``, ...).

        Args:
            friction: With the viscous (``.fv``) and Coulomb (``.fc``) columns.
            armature: With the armature columns (``.Ia``).
            offset: With the effort offset columns (``.tau0``).
        """
        return regression.parameter_names(self, friction=friction, armature=armature, offset=offset)

    def regressor(
        self,
        q_a: object,
        qd_a: object,
        qdd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        friction: bool = False,
        armature: bool = False,
        offset: bool = False,
        smoothing: float = 0.0,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """``Y_a`` (n_a, p): the efforts linear in the parameters, ``Y_a theta = tau_a``.

        ``W^T`` times Pinocchio's ``computeJointTorqueRegressor`` at the
        closed chain's velocity and acceleration
        (:mod:`planar_pm.core.regressor`); optional actuator columns after
        the ``10 nb`` inertial ones (viscous ``qd_j``, Coulomb ``s(qd_j)``,
        armature ``qdd_j``, offset ``1``, per actuated joint, in the order of
        :meth:`parameter_names`).

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            qdd_a: Actuated accelerations (n_a,) [rad/s^2 or m/s^2].
            guess: A task pose (task_dim,) to assemble from.
            q_guess: Instead of ``guess``, a full configuration (nq,).
            friction: Add the viscous and Coulomb columns.
            armature: Add the armature columns.
            offset: Add the offset columns.
            smoothing: The Coulomb column's band [rad/s or m/s] (0: the sign;
                as :class:`planar_pm.Friction`).
            data: Per-user scratch (:class:`planar_pm.RobotData`); default the
                robot's own.

        Raises:
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity.
        """
        n = self.n_active
        st = self.state(q_a, qd_a, guess, q_guess=q_guess, data=data)
        qdd = as_vector(qdd_a, n, "qdd_a")
        Y = regression.regressor(self, st, qdd)
        if friction or armature or offset:
            assert st.qd_a is not None
            extra = regression.actuator_columns(
                st.qd_a,
                qdd,
                friction=friction,
                armature=armature,
                offset=offset,
                smoothing=positive_number("smoothing", smoothing, allow_zero=True),
            )
            Y = np.hstack((Y, extra))
        return Y

    def slotine_li_regressor(
        self,
        q_a: object,
        qd_a: object,
        v_r: object,
        a_r: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """``Y_a(q, qd_a, v_r, a_r)`` (n_a, 10 nb): ``Y_a theta = M_a a_r + C_a v_r + g_a``.

        The Slotine-Li form of adaptive control: ``C_a`` the core's at
        ``qd_a`` (Christoffel ``C_o``, ``Wdot`` at ``qd_a``), applied to a
        reference rate ``v_r`` (:mod:`planar_pm.core.regressor`).

        Args:
            q_a: Actuated coordinates (n_a,) [rad or m].
            qd_a: Actuated rates (n_a,) [rad/s or m/s].
            v_r: Reference rates (n_a,) [rad/s or m/s].
            a_r: Reference accelerations (n_a,) [rad/s^2 or m/s^2].
            guess: A task pose (task_dim,) to assemble from.
            q_guess: Instead of ``guess``, a full configuration (nq,).
            data: Per-user scratch (:class:`planar_pm.RobotData`); default the
                robot's own.
        """
        n = self.n_active
        st = self.state(q_a, qd_a, guess, q_guess=q_guess, data=data)
        return regression.slotine_li_regressor(
            self, st, as_vector(v_r, n, "v_r"), as_vector(a_r, n, "a_r")
        )

    def regressor_batch(
        self,
        q_a: object,
        qd_a: object,
        qdd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        friction: bool = False,
        armature: bool = False,
        offset: bool = False,
        smoothing: float = 0.0,
        data: RobotData | None = None,
        python_path: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`regressor` at N samples of a trajectory: ``Y`` (N, n_a, p) and ``q`` (N, nq).

        Each sample assembles from the one before (the first from ``guess``
        or ``q_guess``), so a log stays in its assembly mode; on the compiled
        core the regressors then run in C++ threads (equal to the Python path
        to 1e-12).

        Args:
            q_a: Actuated coordinates (N, n_a).
            qd_a: Actuated rates (N, n_a).
            qdd_a: Actuated accelerations (N, n_a).
            guess: A task pose to assemble the first sample from.
            q_guess: Instead of ``guess``, a full configuration (nq,).
            friction: Add the viscous and Coulomb columns.
            armature: Add the armature columns.
            offset: Add the offset columns.
            smoothing: The Coulomb column's band [rad/s or m/s].
            data: Per-user scratch; default the robot's own.
            python_path: Run the Python reference path (the tests compare).
        """
        n = self.n_active
        Q = input_rows(q_a, n, "q_a")
        QD = input_rows(qd_a, n, "qd_a")
        QDD = input_rows(qdd_a, n, "qdd_a")
        if not len(Q) == len(QD) == len(QDD):
            raise InvalidInputError(
                "qd_a", QD, f"expected as many rows as q_a ({len(Q)}), qd_a and qdd_a"
            )
        sm = positive_number("smoothing", smoothing, allow_zero=True)
        p = len(self.parameter_names(friction=friction, armature=armature, offset=offset))
        Y = np.empty((len(Q), n, p))
        q = np.empty((len(Q), self.nq))
        d = self._d(data)
        nb = 10 * (self.model.njoints - 1)
        cc = self._compiled_chain(d) if python_path is False else None
        if cc is not None:  # assembled one after the other, the regressors in C++ threads
            for k in range(len(Q)):
                first = k == 0
                q[k] = self.full_configuration(
                    Q[k],
                    guess if first else None,
                    q_guess=q_guess if first else q[k - 1],
                    data=d,
                )
            out, status = cc.regressor_batch(q, QD, QDD, -1.0, 0)
            if not status.any():
                Y[:, :, :nb] = out.reshape(len(Q), n, nb)
                for k in range(len(Q)):
                    Y[k, :, nb:] = regression.actuator_columns(
                        QD[k],
                        QDD[k],
                        friction=friction,
                        armature=armature,
                        offset=offset,
                        smoothing=sm,
                    )
                return Y, q
        for k in range(len(Q)):  # the Python path (the reference), and the compiled one's faults
            first = k == 0
            st = self.state(
                Q[k],
                QD[k],
                guess if first else None,
                q_guess=q_guess if first else q[k - 1],
                data=d,
            )
            q[k] = st.q
            Y[k, :, :nb] = regression.regressor(self, st, QDD[k])
            Y[k, :, nb:] = regression.actuator_columns(
                QD[k], QDD[k], friction=friction, armature=armature, offset=offset, smoothing=sm
            )
        return Y, q

    def base_parameters(
        self,
        *,
        friction: bool = False,
        armature: bool = False,
        offset: bool = False,
        samples: int = 60,
        seed: int = 0,
        spread: float = 0.25,
    ) -> BaseParameters:
        """The identifiable combinations of the parameters (a ``BaseParameters``).

        :class:`planar_pm.core.regressor.BaseParameters`, found numerically
        (:func:`planar_pm.core.regressor.base_parameters`) from regressors stacked
        at ``samples`` random assembled states: actuated coordinates within
        ``spread`` of the home pose's (rad, or ``spread / 5`` m for a
        prismatic joint), rates and accelerations standard normal; states
        that do not assemble or come within 0.05 of a singularity are
        drawn again.

        Args:
            friction: With the viscous and Coulomb columns.
            armature: With the armature columns.
            offset: With the offset columns.
            samples: The number of states.
            seed: The random generator's seed.
            spread: Half-width of the actuated coordinates' box [rad].
        """
        Y, got = regression.random_stack(
            self, samples, seed, spread, friction=friction, armature=armature, offset=offset
        )
        names = self.parameter_names(friction=friction, armature=armature, offset=offset)
        return regression.base_parameters(Y, names, got)

    def with_inertial_parameters(self, theta: object, *, name: str | None = None) -> ParallelRobot:
        """The same chain with other inertias: its URDF rewritten (a robot from files).

        Each body's ten parameters (:meth:`inertial_parameters`' order) go
        into the URDF link its joint carries; links fixed to that one lose
        theirs (Pinocchio merges them into the same body). The loops, the
        task, the visuals and the joint limits stay; so do the spec (a saved
        result or a study rebuilds this robot, not the first one). A kind's
        own closed forms do not carry over: the new robot is generic, with the
        kind's defaults, home pose and home configuration written into its
        loop declaration (so that it starts in the kind's default working
        mode).

        Args:
            theta: Standard parameters (10 nb,).
            name: The new robot's name (default: this one's).

        Raises:
            InvalidInputError: Another size, non-finite values, or a robot
                without URDF text.
        """
        from lxml import etree

        nb = self.model.njoints - 1
        th = as_vector(theta, 10 * nb, "theta")
        if self.urdf_text is None:
            raise InvalidInputError("robot", self, "a robot without URDF text: nothing to rewrite")
        root = etree.fromstring(self.urdf_text.encode("utf-8"))
        joints = {j.get("name"): j for j in root.iter("joint")}
        links = {lk.get("name"): lk for lk in root.iter("link")}
        children: dict[str, list[str]] = {}
        for j in joints.values():
            if j.get("type") == "fixed":
                children.setdefault(j.find("parent").get("link"), []).append(
                    j.find("child").get("link")
                )
        m = self.model
        for i in range(1, m.njoints):
            link = links[joints[m.names[i]].find("child").get("link")]
            stack = list(children.get(link.get("name"), []))
            while stack:  # links fixed to the body: their inertia is now the body's
                fixed = stack.pop()
                for old in links[fixed].findall("inertial"):
                    links[fixed].remove(old)
                stack += children.get(fixed, [])
            body = th[10 * (i - 1) : 10 * i]
            if body[0] != 0.0:
                inertia = pin.Inertia.FromDynamicParameters(body.copy())
                mass, lever, Ic = inertia.mass, inertia.lever, inertia.inertia
            else:  # massless: no centre; the inertia about the origin as it is
                mass, lever = 0.0, np.zeros(3)
                ixx, ixy, iyy, ixz, iyz, izz = body[4:]
                Ic = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            for old in link.findall("inertial"):
                link.remove(old)
            el = etree.SubElement(link, "inertial")
            etree.SubElement(el, "origin", xyz=" ".join(f"{x:.17g}" for x in lever))
            etree.SubElement(el, "mass", value=f"{mass:.17g}")
            etree.SubElement(
                el,
                "inertia",
                **{
                    k: f"{Ic[a, b]:.17g}"
                    for k, (a, b) in {
                        "ixx": (0, 0),
                        "ixy": (0, 1),
                        "ixz": (0, 2),
                        "iyy": (1, 1),
                        "iyz": (1, 2),
                        "izz": (2, 2),
                    }.items()
                },
            )
        text = etree.tostring(root, encoding="unicode")
        decl = self.declaration
        if self.has_task and (decl.home is None or not decl.home_configuration):
            # a kind's home in its own hooks: written down, so that the new robot starts
            # (and its inverse kinematics converges) in the kind's default working mode
            import dataclasses

            X = self.home_pose
            q = self.pose_configuration(X)
            names = [m.names[i] for i in range(1, m.njoints)]
            decl = dataclasses.replace(
                decl,
                home=tuple(float(x) for x in X) if decl.home is None else decl.home,
                home_configuration=decl.home_configuration
                or {nm: float(q[m.joints[m.getJointId(nm)].idx_q]) for nm in names},
            )
        new = ParallelRobot.from_urdf_text(text, decl, name=name or self.name)
        new._kept_defaults = self.defaults  # the same chain: the same gains and demo
        return new

    def with_payload(
        self, mass: float, inertia: float = 0.0, *, offset: object = (0.0, 0.0, 0.0)
    ) -> ParallelRobot:
        """The same chain carrying a payload at its task frame (platform or end effector).

        A rigid body of ``mass`` with its centre at the task frame (moved by
        ``offset`` in that frame's axes) and moment of inertia ``inertia``
        about its centre, about the plane's normal ``z``, added to the body
        that carries the task frame (:meth:`with_inertial_parameters`: the
        result is a robot from files). Kinds with a platform also take a
        payload in their parameters (``params.with_payload``), which keeps
        the kind.

        Args:
            mass: Payload mass [kg], >= 0.
            inertia: Its moment of inertia about its centre [kg m^2], >= 0.
            offset: Its centre in the task frame [m] (3 numbers).

        Raises:
            InvalidInputError: A robot without a task frame, or bad values.
        """
        mass = positive_number("mass", mass, allow_zero=True)
        inertia = positive_number("inertia", inertia, allow_zero=True)
        off = as_vector(offset, 3, "offset")
        if self._task_id is None:
            raise InvalidInputError("robot", self, "no task frame to carry a payload")
        frame = self.model.frames[self._task_id]
        c = frame.placement.act(off)  # the payload's centre in its joint's frame
        body = pin.Inertia(mass, c, np.diag([0.0, 0.0, inertia]))
        theta = self.inertial_parameters()
        i = int(frame.parentJoint)
        theta[10 * (i - 1) : 10 * i] += body.toDynamicParameters()
        return self.with_inertial_parameters(theta, name=f"{self.name} + {mass:g} kg")


def _check_urdf_xml(text: str, source: str) -> None:
    """Raise :class:`planar_pm.UrdfError` unless ``text`` is XML with a ``<robot>`` root.

    Checked before Pinocchio, whose parser prints to stderr and says only
    that the file "does not contain a valid URDF model".
    """
    from lxml import etree

    try:
        root = etree.fromstring(text.encode("utf-8"))
    except etree.XMLSyntaxError as exc:
        raise UrdfError(source, f"not XML: {exc}") from None
    if root.tag != "robot":
        raise UrdfError(source, f"not a URDF: the root element is <{root.tag}>, not <robot>")
    for link in root.iter("link"):  # what urdfdom takes without a word: a body of no physics
        name = link.get("name")
        mass = link.find("inertial/mass")
        if mass is not None:
            try:
                m = float(mass.get("value", ""))
            except ValueError:
                continue  # not a number: urdfdom says so (build_model)
            if not (math.isfinite(m) and m >= 0.0):
                raise UrdfError(source, f"link {name}: mass {mass.get('value')} is not >= 0")
        inertia = link.find("inertial/inertia")
        if inertia is not None:
            try:
                v = [float(inertia.get(k, "")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")]
            except ValueError:
                continue
            Ib = np.array([[v[0], v[1], v[2]], [v[1], v[3], v[4]], [v[2], v[4], v[5]]])
            ev = np.linalg.eigvalsh(Ib) if np.isfinite(Ib).all() else np.full(3, np.nan)
            if not (np.isfinite(ev).all() and ev[0] >= -1e-12 * max(1.0, abs(ev[-1]))):
                raise UrdfError(
                    source,
                    f"link {name}: its inertia is not positive semi-definite "
                    f"(eigenvalues {', '.join(f'{e:.3g}' for e in ev)} kg m^2)",
                )


def build_model(build: Callable[[], pin.Model], source: str) -> pin.Model:
    """``build()`` (Pinocchio's URDF parser), with what the parser prints read.

    urdfdom reports what it cannot read on file descriptor 2 (a mass that
    is not a number, an origin of two numbers) and may still build a model
    without it (the link then has no inertia): every ``Error:`` line it
    prints makes a :class:`planar_pm.UrdfError` that quotes them, whether
    the model builds or not; what else it prints passes through to stderr.

    Args:
        build: Builds the model (``pin.buildModelFromUrdf`` or ``...FromXML``).
        source: The file (or ``"<text>"``) for the error.

    Raises:
        UrdfError: The parser reports an error, or Pinocchio cannot build a model.
    """
    failure: Exception | None = None
    model = None
    with tempfile.TemporaryFile() as tmp:
        try:
            saved: int | None = os.dup(2)
        except OSError:  # no stderr to read
            saved = None
        if saved is not None:
            sys.stderr.flush()
            os.dup2(tmp.fileno(), 2)
        try:
            model = build()
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError
            failure = exc
        finally:
            if saved is not None:
                os.dup2(saved, 2)
                os.close(saved)
        tmp.seek(0)
        text = tmp.read().decode("utf-8", "replace")
    errors = [ln.split(":", 1)[1].strip() for ln in text.splitlines() if ln.startswith("Error:")]
    if failure is not None or errors or model is None:
        what = (
            "Pinocchio cannot build a model" if failure is not None else "the URDF parser reports"
        )
        raise UrdfError(source, f"{what}: {'; '.join(errors) or failure}") from failure
    if text:
        sys.stderr.write(text)
    return model


#: The status of a compiled call whose chain another thread is using.
_BUSY = compiled.BUSY


def _busy(data: RobotData) -> Exception:
    return compiled.busy(data)
