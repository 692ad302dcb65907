"""The paper's 3-RRR: a robot kind over the generic core, with the paper-order API.

:class:`planar_pm.RRR3Robot` is :class:`planar_pm.ParallelRobot` for the URDF of
:mod:`planar_pm.robots.rrr3.urdf` with its three loops (``leg{i}_tip`` = ``platform_c{i}``,
3d) and task frame ``platform`` (``X = (x_P, y_P, phi)``). The generic core
does the closure, the W-projection and the dynamics; this kind adds

* closed-form fast paths: inverse kinematics (eq. 5, both elbow branches),
  the scalar Newton forward kinematics on eq. 1, and the reference motion
  from the corrected formulas (:class:`planar_pm.AnalyticModel`);
* the paper's order ``q = [q_a, q_p, X]`` for its helpers (one explicit map,
  :attr:`planar_pm.RRR3Robot.pinocchio_index`, built from joint names), the paper's
  Jacobians (from Pinocchio frames and from the formulas), its singularity
  measures and workspace check.

Helpers that take or return 9-vectors use the paper's order; the generic
methods inherited from the core (:meth:`~planar_pm.ParallelRobot.state`,
:meth:`~planar_pm.ParallelRobot.full_configuration`,
:meth:`~planar_pm.ParallelRobot.pose_configuration`,
:meth:`~planar_pm.ParallelRobot.task_pose`,
:meth:`~planar_pm.ParallelRobot.loop_residual`, ...) use
Pinocchio's order, and take a full configuration only as ``q_guess=``/``q``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, ClassVar, Literal

import numpy as np
import pinocchio as pin

from planar_pm._checks import as_modes, as_vector, count, finite_result, tolerance
from planar_pm._io import read_text
from planar_pm.core.defaults import KindDefaults
from planar_pm.core.dynamics import ActiveDynamics
from planar_pm.core.loops import LoopDeclaration
from planar_pm.core.robot import ParallelRobot, build_model
from planar_pm.core.state import RobotData, SingularityMargins
from planar_pm.errors import (
    AssemblyError,
    InvalidInputError,
    MechanismError,
    ReferencePathError,
    SingularConfigurationError,
    UnreachablePoseError,
    UrdfError,
)
from planar_pm.robots.rrr3 import kinematics
from planar_pm.robots.rrr3 import urdf as _urdf_module
from planar_pm.robots.rrr3.analytic import AnalyticModel, KinematicJacobians
from planar_pm.robots.rrr3.params import RRR3Params
from planar_pm.robots.rrr3.urdf import (
    LOOPS,
    PAPER_JOINT_ORDER,
    PAPER_URDF,
    PLATFORM_FRAMES,
    TIP_FRAMES,
    generate_platform_mesh_text,
    generate_urdf_text,
    read_params,
)

#: The generic methods the 3-RRR gives in the paper's form (its order ``[q_a,
#: q_p, X]``, its workspace test, its Newton on the platform pose), beside the
#: core's hooks (:mod:`planar_pm.core.hooks`): the paper's API, kept as the
#: paper writes it. Every other generic method is the core's own.
PAPER_FORM = ("forward_kinematics", "inverse_kinematics", "in_workspace", "active_dynamics")

#: Default threshold on ``|sin q_p|`` below which a leg is serial-singular.
SERIAL_THRESHOLD = 0.05
#: Default threshold on the inverse condition number of the scaled ``J_z1``.
PARALLEL_THRESHOLD = 0.05
#: ``|sin q_p|`` below which ``J_oz = J_o^-1 J_z1`` is numerically meaningless:
#: ``q_p`` from ``acos`` near +-1 is only accurate to ~sqrt(eps) = 1.5e-8.
NUMERICAL_SINGULARITY = 1e-6

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class SingularityMeasures:
    """How far a configuration is from the two kinds of singularity.

    Attributes:
        serial: ``|sin q_pi|`` per leg, (3,), in [0, 1]. ``J_o = diag(l1 sin
            q_p)`` (eq. 10) is singular when a leg is stretched or folded
            (``q_p = 0`` or ``pi``): there ``J_oz`` (eq. 13) blows up.
        parallel: Inverse condition number of ``J_z1`` (eq. 9) with its
            third column divided by the mean platform radius, so that all
            columns are dimensionless; in [0, 1], 0 where the platform gains
            a degree of freedom and forward kinematics (Newton on ``J_z1``)
            fails.
        det_J_o: ``det J_o`` [m^3].
        det_J_z1: ``det J_z1`` [m].
    """

    serial: np.ndarray
    parallel: float
    det_J_o: float
    det_J_z1: float


class RRR3Robot(ParallelRobot):
    """The paper's 3-RRR planar parallel manipulator (robot kind ``"3-RRR"``).

    Build one with :meth:`paper`, :meth:`from_urdf`, :meth:`from_params` or
    ``planar_pm.load_robot("3-RRR")``.

    Attributes:
        model: The Pinocchio model of the equivalent open chain (9 DOF).
        params: The parameters read from the same URDF.
        geometry: The kinematic parameters as numpy arrays.
        urdf_path: The URDF file, or ``None`` for :meth:`from_params`.
        pinocchio_index: ``pinocchio_index[k]`` is the Pinocchio index (in
            ``q`` and ``v``) of paper coordinate ``k`` of ``[q_a, q_p, X]``.

    Args:
        model: The Pinocchio model built from the URDF of ``params``; its
            structure (the nine joints, the cut frames) is checked.
        params: The parameters of that URDF.
        urdf_path: The URDF file, if the model was read from one.
        urdf_text: The URDF's text (recorded in results, used for visuals);
            default: read from ``urdf_path``.

    Raises:
        UrdfError: The model lacks the expected joints or frames.
    """

    kind = "3-RRR"
    #: The kind's parameters and files (:class:`planar_pm.robots._kind.Kind`).
    params_type: ClassVar[Any] = RRR3Params
    module: ClassVar[ModuleType] = _urdf_module
    #: Its comparison is the paper's (Figures 5-8 on the circle of eq. 62).
    default_preset: ClassVar[str] = "paper"
    #: The paper's name of the start pose.
    start_label: ClassVar[str] = "A0"

    def __init__(
        self,
        model: pin.Model,
        params: RRR3Params,
        *,
        urdf_path: Path | None = None,
        urdf_text: str | None = None,
    ) -> None:
        """Wrap a Pinocchio ``model`` built from the URDF of ``params``.

        Prefer the constructors :meth:`paper`, :meth:`from_urdf`,
        :meth:`from_params`; this one checks the model's structure.

        Raises:
            UrdfError: The model lacks the expected joints or frames.
        """
        source = str(urdf_path) if urdf_path is not None else "<generated>"
        names = list(model.names)[1:]
        missing = [n for n in PAPER_JOINT_ORDER if not model.existJointName(n)]
        if missing or model.nq != 9 or model.nv != 9:
            raise UrdfError(
                source,
                "expected exactly the 9 one-coordinate joints "
                + ", ".join(PAPER_JOINT_ORDER)
                + f" (Pinocchio found nq = {model.nq}, nv = {model.nv})",
                missing=missing,
                found=names,
            )
        index = []
        for name in PAPER_JOINT_ORDER:
            joint = model.joints[model.getJointId(name)]
            if joint.nq != 1 or joint.nv != 1:
                raise UrdfError(
                    source,
                    f"joint {name!r} must have one coordinate (a 'revolute' or "
                    f"'prismatic' joint), Pinocchio gives {joint.shortname()} with "
                    f"nq = {joint.nq}",
                )
            index.append(joint.idx_q)
        frames = [f.name for f in model.frames]
        missing = [f for f in TIP_FRAMES + PLATFORM_FRAMES if not model.existFrame(f)]
        if missing:
            raise UrdfError(source, "missing expected frames", missing=missing, found=frames)
        if urdf_text is None and urdf_path is not None:
            urdf_text = read_text(urdf_path, lambda why: UrdfError(str(urdf_path), why))
        try:
            super().__init__(
                model,
                dataclasses.replace(LOOPS, source=source),
                name="planar_3rrr",
                urdf_text=urdf_text,
                urdf_path=urdf_path,
            )
        except MechanismError as exc:  # pragma: no cover - the structure checks above
            raise UrdfError(source, str(exc)) from exc
        self.params = params
        self.geometry = kinematics.Geometry.of(params)
        #: The paper's closed-form model of the same parameters (reference path).
        self.analytic = AnalyticModel(params)
        self.pinocchio_index = np.array(index, dtype=int)
        self.pinocchio_index.setflags(write=False)
        self._pdata = model.createData()
        self._tip_ids = [model.getFrameId(f) for f in TIP_FRAMES]
        self._c_ids = [model.getFrameId(f) for f in PLATFORM_FRAMES]
        self._active_ids = [model.getJointId(n) for n in PAPER_JOINT_ORDER[:3]]
        #: inverse map: paper coordinate held at each Pinocchio index
        self._paper_of_pin = [int(k) for k in np.argsort(self.pinocchio_index)]
        self._ix = self.pinocchio_index[6:].copy()
        A = self.geometry.A
        self._home_pose = np.array([A[:, 0].mean(), A[:, 1].mean(), 0.0])

    # -- construction ------------------------------------------------------

    @classmethod
    def paper(cls) -> RRR3Robot:
        """The paper's robot, from the checked-in ``urdf/planar_3rrr.urdf``.

        Outside a source checkout (a wheel does not carry ``urdf/``) the same
        URDF is generated in memory from :meth:`RRR3Params.paper`.
        """
        if not PAPER_URDF.is_file():
            return cls.from_params(RRR3Params.paper())
        return cls.from_urdf(PAPER_URDF)

    @classmethod
    def from_urdf(cls, path: str | Path, loops: object = None) -> RRR3Robot:
        """Load a URDF of the equivalent open chain (see :mod:`planar_pm.robots.rrr3.urdf`).

        Args:
            path: The URDF file; its parameters are read by
                :func:`planar_pm.robots.rrr3.urdf.read_params`.
            loops: Must be ``None``: the loops are the 3-RRR's own (for other
                robots use :func:`planar_pm.load_robot` with a loop file).

        Raises:
            InvalidInputError: ``loops`` given.
            UrdfError: Unreadable file, or expected joints or frames missing.
            InvalidParametersError: The file's values make no valid robot.
        """
        if loops is not None:
            raise InvalidInputError(
                "loops", loops, "the 3-RRR declares its own loops; use planar_pm.load_robot"
            )
        path = Path(path).resolve()
        params = read_params(path)
        model = build_model(lambda: pin.buildModelFromUrdf(str(path)), str(path))
        return cls(model, params, urdf_path=path)

    @classmethod
    def default(cls) -> RRR3Robot:
        """The kind's default robot: :meth:`paper`."""
        return cls.paper()

    @classmethod
    def from_own_files(cls, path: Path, declaration: LoopDeclaration) -> RRR3Robot | None:
        """A URDF whose loop file is the 3-RRR's own: :meth:`from_urdf` (the paper's fast paths).

        Any other declaration (a changed 3-RRR's too) loads as the generic
        robot: ``None``.

        Args:
            path: The URDF.
            declaration: Its loop declaration.
        """
        if dataclasses.replace(declaration, source=LOOPS.source) == LOOPS:
            return cls.from_urdf(path)
        return None

    @classmethod
    def from_params(cls, params: RRR3Params) -> RRR3Robot:
        """Build the robot of ``params`` without a file (URDF generated in memory).

        Use it for model error: the plant's true robot and the controller's
        nominal one are two parameter sets.

        Args:
            params: The robot's parameters.
        """
        if not isinstance(params, RRR3Params):
            raise InvalidInputError("params", params, "expected planar_pm.RRR3Params")
        text = generate_urdf_text(params)
        model = pin.buildModelFromXML(text)
        return cls(model, params, urdf_text=text)

    def __repr__(self) -> str:
        src = self.urdf_path.name if self.urdf_path is not None else "generated"
        return f"RRR3Robot({src}, mp={self.params.mp:g} kg, nq={self.model.nq})"

    def spec(self) -> dict[str, Any]:
        """The record of :func:`planar_pm.robot_from_spec`: kind and parameters."""
        return {"kind": self.kind, "params": dataclasses.asdict(self.params)}

    def _write_assets(self, directory: Path) -> None:
        mesh = directory / "meshes" / "platform.stl"
        mesh.parent.mkdir(parents=True, exist_ok=True)
        mesh.write_text(generate_platform_mesh_text(self.params))

    @property
    def defaults(self) -> KindDefaults:
        """The paper's settings (Kp = 50, Kv = 25, sigma = 0.1, ..., the friction of eq. 63)."""
        from planar_pm.sim.trajectory import Circle

        return KindDefaults(
            friction=(0.5, 0.4, 0.0),
            start=(0.528, 0.368, float(np.pi / 2)),
            demo=Circle.paper(),
            demo_duration=20.0,
        )

    @property
    def home_pose(self) -> np.ndarray:
        """The default guess of :meth:`forward_kinematics`, the base centroid with ``phi = 0``."""
        return self._home_pose

    @property
    def home_configuration(self) -> np.ndarray:
        """:attr:`home_pose` in the platform coordinates, zero elsewhere (nq,)."""
        q = np.zeros(9)
        q[self._ix] = self._home_pose
        return q

    # -- coordinate maps -----------------------------------------------------

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """Paper order ``[q_a, q_p, X]`` (9,) to Pinocchio's ``q`` (or ``v``).

        Args:
            q: A configuration (or velocity) (9,) in the paper's order.
        """
        out = np.empty(9)
        out[self.pinocchio_index] = q
        return out

    def from_pinocchio(self, q_pin: np.ndarray) -> np.ndarray:
        """Pinocchio's ``q`` (or ``v``) to the paper order ``[q_a, q_p, X]``.

        Args:
            q_pin: A configuration (or velocity) (9,) in Pinocchio's order.
        """
        return np.asarray(q_pin)[self.pinocchio_index]

    def start_configuration(self, X: object, modes: object = None) -> np.ndarray:
        """The configuration a run starts in at ``X``: :meth:`check_pose` (the paper's thresholds).

        Args:
            X: Platform pose (3,) [m, m, rad].
            modes: Elbow branch per leg, three of ``+1`` (the paper's working
                mode, eq. 5, the default) or ``-1``.

        Raises:
            UnreachablePoseError: A leg cannot reach.
            SingularConfigurationError: Too near a singularity.
        """
        return self.to_pinocchio(self.check_pose(X, modes))

    def _modes(self, modes: object) -> object:
        return None if modes is None else as_modes(modes)

    def _configuration_at(self, q_a: np.ndarray, X: np.ndarray) -> np.ndarray:
        """``[q_a, q_p, X]`` with the elbows of eq. 2 (:meth:`passive_angles`), Pinocchio order."""
        return self.to_pinocchio(np.r_[q_a, self.passive_angles(q_a, X), X])

    def report(self, samples: int = 61) -> Iterator[str]:
        """The paper's robot for ``planar-pm info``: its parameters and its numbers.

        Table 1's parameters; the round trip IK (eq. 5) -> FK (Newton on eq.
        1) at ``A0``; the forward kinematics of the authors' initial angles;
        along the paper's circle (eq. 62) the closure residual and the least
        singularity measures.

        Args:
            samples: Points along the circle (6 s).
        """
        import time

        from planar_pm.sim.trajectory import Circle

        yield f"planar_pm: {self!r}  (URDF: {self.urdf_path})"
        yield f"  hot path: {self.hot_path}"
        yield "\nParameters"
        rows = self.params.table()
        w = [max(len(r[k]) for r in rows) for k in range(4)]
        for r in rows:
            yield f"  {r[0]:<{w[0]}}  {r[2]:>{w[2]}} {r[3]:<{w[3]}}  {r[1]}"
        yield "\nKinematics round trip (IK eq. 5 -> FK Newton on eq. 1)"
        X = np.array([0.528, 0.368, np.pi / 2])
        q_a = self.inverse_kinematics(X)
        X2 = self.forward_kinematics(q_a, guess=X + 0.01)
        q = self.configuration(q_a, guess=X)
        yield f"  A0 pose X       = {np.array2string(X, precision=6)}  [m, m, rad]"
        yield f"  IK  q_a         = {np.array2string(q_a, precision=6)}  [rad]"
        yield f"  FK  X           = {np.array2string(X2, precision=6)}"
        yield f"  |X_FK - X|      = {np.abs(X2 - X).max():.2e}"
        yield f"  passive q_p     = {np.array2string(q[3:6], precision=6)}  [rad]"
        authors = self.forward_kinematics([2.1636, 4.02, 0.5])
        yield (
            f"  FK of the authors' initial angles (2.1636, 4.02, 0.5) = "
            f"{np.array2string(authors, precision=4)}  (paper: A0 = (0.528, 0.368))"
        )
        yield (f"\nLoop closure along the paper's circle (eq. 62), {samples} samples over 6 s")
        t = np.linspace(0.0, 6.0, samples)
        start = time.perf_counter()
        res, serial, parallel = [], [], []
        guess = None
        for Xt in Circle.paper().position(t):
            q = self.configuration(
                self.inverse_kinematics(Xt), guess=Xt if guess is None else guess
            )
            guess = q[6:9]
            res.append(np.abs(self.loop_closure_residual(q)).max())
            m = self.singularity_measures(q)
            serial.append(m.serial.min())
            parallel.append(m.parallel)
        elapsed = time.perf_counter() - start
        yield f"  max |tip_i - C_i| (Pinocchio frames)  = {max(res):.2e} m"
        yield f"  min |sin q_p| (serial margin)         = {min(serial):.3f}"
        yield f"  min 1/cond(J_z1) (parallel margin)    = {min(parallel):.3f}"
        yield (f"  {1e6 * elapsed / len(t):.0f} us per sample (IK + FK + residual + measures)")

    # -- closed-form fast paths of the generic core ----------------------------

    def _assemble(
        self,
        qa: np.ndarray,
        guess: object,
        q_guess: object,
        data: RobotData,
        tol: float = kinematics.FK_TOL,
        max_iter: int = 50,
    ) -> np.ndarray:
        """Scalar Newton on eq. 1 (:func:`planar_pm.robots.rrr3.kinematics.newton_fk`).

        It starts from the guess's platform pose: ``guess``, or the platform
        coordinates of ``q_guess``.
        """
        if q_guess is not None:
            if guess is not None:
                raise InvalidInputError("guess", guess, "give guess= or q_guess=, not both")
            g = as_vector(q_guess, 9, "q_guess").take(self._ix)
        else:
            g = self._home_pose if guess is None else as_vector(guess, 3, "guess")
        return self._newton_pin(qa, g, tol, max_iter)[0]

    # -- every solution (planar_pm.core.analysis) ---------------------------------------

    def _assembly_candidates(self, q_a: np.ndarray, data: RobotData) -> list[np.ndarray]:
        """The roots of the eliminant with the elbows as fixed points and ``l2`` as distances.

        At fixed ``q_a`` each leg holds its platform point at ``l2_i`` from its
        elbow ``B_i``: the 3-RPR's direct problem
        (:func:`planar_pm.core.analysis.planar_platform_direct`), six real
        solutions at most.
        """
        from planar_pm.core.analysis import planar_platform_direct

        g = self.geometry
        B = kinematics.elbow_points(g, q_a)
        c = np.column_stack((g.l3 * np.cos(g.psi), g.l3 * np.sin(g.psi)))
        out = []
        for X in planar_platform_direct(B, c, g.l2):
            Xv = np.array(X)
            q_p = kinematics.passive_angles(g, q_a, Xv)
            out.append(self.to_pinocchio(np.concatenate((q_a, q_p, Xv))))
        return out

    def _working_candidates(self, X: np.ndarray, data: RobotData) -> list[np.ndarray]:
        """The closed form (eq. 5, corrected) in each of the eight elbow branches."""
        from planar_pm.core.analysis import leg_branches

        out = []
        for modes in leg_branches(3):
            q_a, q_p = self._ik(X, np.array(modes, dtype=float))
            if np.isfinite(q_a).all():
                out.append(self.to_pinocchio(np.concatenate((q_a, q_p, X))))
        return out

    def _ik_batch(self, X: np.ndarray, modes: object) -> np.ndarray:
        """Full configurations (N, 9), Pinocchio order, of poses (N, 3); NaN rows out of reach."""
        q_a, q_p = kinematics.inverse_kinematics_batch(self.geometry, X, as_modes(modes))
        Q = np.empty((X.shape[0], 9))
        Q[:, self.pinocchio_index] = np.concatenate((q_a, q_p, X), axis=1)
        Q[np.isnan(q_a).any(axis=1)] = np.nan
        return Q

    @property
    def characteristic_length(self) -> float:
        """The platform's mean radius ``l3`` [m] (turns ``phi`` into a length in the maps)."""
        return float(self.geometry.l3.mean())

    def _mode_labels(self, q: np.ndarray, data: RobotData) -> tuple[tuple[int, ...], int]:
        """Elbow branch per leg, ``s_i = -sign(q_pi)`` (eq. 5: +1 has ``q_p`` in ``(-pi, 0)``)."""
        _, assembly = super()._mode_labels(q, data)
        q_p = np.asarray(q)[self.pinocchio_index[3:6]]
        s = np.sin(q_p)
        from planar_pm.core.analysis import LABEL_TOL

        labels = tuple(0 if abs(v) <= LABEL_TOL else (1 if v < 0 else -1) for v in s.tolist())
        return labels, assembly

    def _pose_program(self, modes: object = None) -> np.ndarray:
        """Eq. 5 (corrected) for the compiled core: per leg an RR dyad in its mode.

        Each leg's first link at ``atan2(C_i - A_i) + s_i acos(...)`` (not
        wrapped, as :func:`planar_pm.robots.rrr3.kinematics.inverse_kinematics`),
        its elbow ``-s_i (pi - acos(...))``; the platform coordinates the pose.

        Args:
            modes: Elbow branch ``s_i`` per leg, three of +1 / -1 (default
                the paper's, eq. 5).
        """
        s = as_modes(modes)
        pin_of = self.pinocchio_index  # paper coordinate k at Pinocchio index pin_of[k]
        rows = [[0.0] * 9 + [pin_of[6], pin_of[7], pin_of[8]]]
        for i, (ax, ay, l1, l2, l3, psi) in enumerate(self.geometry.legs):
            rows.append([1.0, ax, ay, l3, psi, l1, l2, s[i], 0.0, pin_of[i], pin_of[3 + i], 0.0])
        return np.array(rows, dtype=float)

    def _ik_closed_form(self, X: np.ndarray, modes: object) -> np.ndarray:
        q_a, q_p = self._ik(X, as_modes(modes))
        return self.to_pinocchio(np.concatenate((q_a, q_p, X)))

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
        """The reference motion by the corrected formulas, vectorised.

        ``q_da`` by eq. 5, ``qd_da = J_oz Xdot`` (eq. 12), ``qdd_da = J_oz
        Xddot + Jdot_oz Xdot`` (:meth:`planar_pm.AnalyticModel.joint_motion`);
        the path check compares the :class:`planar_pm.SingularityMeasures` of
        every sample with the default thresholds
        :data:`~planar_pm.robots.rrr3.robot.SERIAL_THRESHOLD` and
        :data:`~planar_pm.robots.rrr3.robot.PARALLEL_THRESHOLD`.

        Args:
            times: Sample times (N,) [s] (for the path check's error).
            X: Platform poses (N, 3) [m, m, rad].
            Xd: Platform velocities (N, 3) [m/s, m/s, rad/s].
            Xdd: Platform accelerations (N, 3) [m/s^2, m/s^2, rad/s^2].
            modes: Elbow branch per leg, three of ``+1`` (the paper's working
                mode, eq. 5, the default) or ``-1``.
            check: Raise :class:`planar_pm.ReferencePathError` at the first
                sample out of reach or too near a singularity.

        Returns:
            ``(q_da, qd_da, qdd_da)``, each (N, 3) [rad, rad/s, rad/s^2].
        """
        m = as_modes(modes)
        q = self.analytic.configurations(X, m)
        jac = self.analytic._jacobians(q, frozenset())  # once, for the check and the motion
        if check:
            self._check_path(times, X, q, m, jac[0])
        out = self.analytic._joint_motion(q, np.atleast_2d(Xd), np.atleast_2d(Xdd), jac)
        reached = np.isfinite(q).all(axis=-1)  # NaN rows: out of reach, by design
        for part in out:
            finite_result(part[reached], "joint_motion", Xd=Xd, Xdd=Xdd)
        return out

    def _checked_motion(
        self,
        times: np.ndarray,
        X: np.ndarray,
        Xd: np.ndarray,
        Xdd: np.ndarray,
        modes: object,
        stride: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Any]:
        """:meth:`joint_motion` with ``check`` through the compiled reference pass.

        The configurations by eq. 5 (corrected) in C++ (:meth:`_pose_program`,
        the same formula as :meth:`joint_motion`'s, not unwrapped), ``qd_da``
        and ``qdd_da`` by the generic motion (equal to eqs. 12 and its
        derivative to rounding), the path check of :meth:`joint_motion` on
        the paper's measures of every sample (the parallel one screened as
        there, :meth:`planar_pm.AnalyticModel._parallel_screened`), and the
        samples the run's path check reads (:class:`planar_pm.core.motion.PathSamples`). Where the
        pass does not run or refuses a sample, :meth:`joint_motion` itself
        and ``None``.

        Args:
            times: Sample times (N,) [s].
            X: Platform poses (N, 3) [m, m, rad].
            Xd: Platform velocities (N, 3) [m/s, m/s, rad/s].
            Xdd: Platform accelerations (N, 3) [m/s^2, m/s^2, rad/s^2].
            modes: Elbow branch per leg, as :meth:`joint_motion`.
            stride: Every how many samples the path check looks (>= 1).
        """
        from planar_pm.core import motion

        times, X, Xd, Xdd = motion.checked_inputs(self, times, X, Xd, Xdd)
        m = as_modes(modes)
        cc = self._compiled_chain(self._data)
        done = None
        if cc is not None:
            done = motion.program_pass(
                self, cc, X, Xd, Xdd, m, unwrap=False, threshold=-1.0, stride=stride
            )
        if done is None:
            return (*self.joint_motion(times, X, Xd, Xdd, modes, check=True), None)
        Q, qd_a, qdd_a, margins, det = done
        q = Q[:, self.pinocchio_index]  # paper order
        self._check_path(times, X, q, m)
        return q[:, 0:3], qd_a, qdd_a, motion.PathSamples.every(stride, Q, margins, det)

    def _check_path(
        self,
        times: np.ndarray,
        X: np.ndarray,
        q: np.ndarray,
        modes: np.ndarray,
        J_z1: np.ndarray | None = None,
    ) -> None:
        """The first sample out of reach or below a threshold raises, as :meth:`check_pose`.

        The parallel measure screened (an SVD only where a certificate cannot
        clear the threshold, :meth:`planar_pm.AnalyticModel._parallel_screened`),
        so that the first failing sample is the unscreened measure's; the
        measures with the samples last (contiguous rows); ``J_z1`` (N, 3, 3)
        where computed already, else from ``q``.
        """
        qt = np.ascontiguousarray(q.T)
        bad_rows = np.flatnonzero(np.isnan(qt[:6]).any(axis=0))
        an = self.analytic
        with np.errstate(invalid="ignore"):
            serial = np.abs(np.sin(qt[3:6])).min(axis=0)
            Jt = an._jz1_stacked(qt) if J_z1 is None else np.moveaxis(J_z1, 0, -1).copy()
            parallel = an._screened_stacked(Jt, PARALLEL_THRESHOLD)
            singular = np.flatnonzero((serial < SERIAL_THRESHOLD) | (parallel < PARALLEL_THRESHOLD))
        first = min(
            bad_rows[0] if bad_rows.size else len(times),
            singular[0] if singular.size else len(times),
        )
        if first == len(times):
            return
        k = int(first)
        try:
            self.check_pose(X[k], modes)
        except (UnreachablePoseError, SingularConfigurationError) as exc:
            raise ReferencePathError(times[k], X[k], exc) from exc
        raise ReferencePathError(  # pragma: no cover - the two checks agree
            times[k], X[k], SingularConfigurationError("parallel", float(parallel[k]), 0.0)
        )

    def _residual_and_pose(self, q: np.ndarray, data: RobotData) -> tuple[float, np.ndarray]:
        """Closed forms: the residual and the pose without a forward kinematics pass.

        :func:`planar_pm.robots.rrr3.kinematics.loop_residual` (the x, y rows; z is zero in
        the plane) and the platform joints themselves.
        """
        return kinematics.loop_residual(self.geometry, q.take(self.pinocchio_index)), q.take(
            self._ix
        )

    def _task_poses(self, Q: np.ndarray, data: RobotData) -> np.ndarray:
        """The platform joints themselves, as :meth:`_residual_and_pose`, every row at once."""
        return Q.take(self._ix, axis=1)

    # -- inverse kinematics ---------------------------------------------------

    def _unreachable(self, X: np.ndarray, bad: np.ndarray) -> UnreachablePoseError:
        r = kinematics.leg_distances(self.geometry, X)
        inner, outer = self.geometry.reach
        legs = [int(i) for i in np.flatnonzero(bad)]
        leg = legs[0]
        return UnreachablePoseError(X, leg, r[leg], (inner[leg], outer[leg]), legs)

    def inverse_kinematics(
        self,
        X: object,
        modes: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """Active joint angles for a platform pose (eq. 5, corrected).

        Args:
            X: Platform pose ``(x_P, y_P, phi)`` [m, m, rad].
            modes: Elbow branch per leg, three of ``+1`` (the paper's working
                mode, eq. 5, the default) or ``-1`` (the other branch).
            q_guess: Instead of ``modes``: Newton's method from this full
                configuration (Pinocchio order), the generic path.
            data: Scratch of the generic path (the closed form needs none).

        Returns:
            ``q_a`` (3,) [rad], each in ``(-pi, 2 pi]`` on the ``+1`` branch,
            in ``(-2 pi, pi]`` on the ``-1`` branch.

        Raises:
            UnreachablePoseError: A leg cannot reach its attachment point.
        """
        if q_guess is not None:
            return super().inverse_kinematics(X, modes, q_guess=q_guess, data=data)
        q_a, _ = self._ik(as_vector(X, 3, "X"), as_modes(modes))
        return q_a

    def _ik(self, X: np.ndarray, modes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q_a, q_p = kinematics.inverse_kinematics(self.geometry, X, modes)
        bad = np.isnan(q_a)
        if bad.any():
            raise self._unreachable(X, bad)
        return q_a, q_p

    def configuration_from_pose(self, X: object, modes: object = None) -> np.ndarray:
        """The 9 open-chain coordinates ``[q_a, q_p, X]`` of a platform pose.

        ``q_p`` follows eq. 2, corrected: ``acos(...) - pi`` for the paper's
        mode, ``pi - acos(...)`` (the printed eq. 2) for the other branch.

        Args:
            X: Platform pose ``(x_P, y_P, phi)`` [m, m, rad].
            modes: Elbow branch per leg, three of ``+1`` (the paper's working
                mode, eq. 5, the default) or ``-1``.

        Returns:
            ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].

        Raises:
            UnreachablePoseError: A leg cannot reach its attachment point.
        """
        Xv = as_vector(X, 3, "X")
        q_a, q_p = self._ik(Xv, as_modes(modes))
        return np.concatenate((q_a, q_p, Xv))

    def passive_angles(self, q_a: object, X: object) -> np.ndarray:
        """Elbow angles ``q_p`` (3,) [rad] of an assembled ``(q_a, X)``.

        The general form of eq. 2, ``atan2(C_i - B_i) - q_ai`` wrapped to
        ``[-pi, pi)``, valid on either branch.

        Args:
            q_a: Active joint angles (3,) [rad].
            X: Platform pose (3,) [m, m, rad], assembled with ``q_a``.
        """
        return kinematics.passive_angles(
            self.geometry, as_vector(q_a, 3, "q_a"), as_vector(X, 3, "X")
        )

    # -- forward kinematics ---------------------------------------------------

    def forward_kinematics(
        self,
        q_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        tol: float = kinematics.FK_TOL,
        max_iter: int = 50,
        data: RobotData | None = None,
    ) -> np.ndarray:
        """Platform pose for given active angles: Newton on eq. 1 (scalar; ``data`` unused).

        Args:
            q_a: Active joint angles (3,) [rad].
            guess: Platform pose to start from (3,); Newton converges to the
                assembly mode nearest to it, so pass the previous pose to follow
                a motion. Default: :attr:`home_pose`.
            q_guess: Instead of ``guess``: a full configuration (Pinocchio
                order) whose platform coordinates are the start.
            tol: Loop-closure tolerance on ``| |C_i - B_i| - l2 |`` [m].
            max_iter: Newton iteration limit.
            data: Unused (the scalar Newton needs no scratch); for the
                generic signature.

        Returns:
            ``X`` (3,) [m, m, rad] with the loop closed to ``tol``.

        Raises:
            AssemblyError: Newton did not converge (no assembly near ``guess``,
                or a parallel singularity).
        """
        from planar_pm.core.numerics import MAX_TOL

        qa = as_vector(q_a, 3, "q_a")
        tol, max_iter = tolerance(tol, MAX_TOL), count("max_iter", max_iter)
        if q_guess is not None:
            if guess is not None:
                raise InvalidInputError("guess", guess, "give guess= or q_guess=, not both")
            g = as_vector(q_guess, 9, "q_guess").take(self._ix)
        else:
            g = self.home_pose if guess is None else as_vector(guess, 3, "guess")
        result = kinematics.solve_forward_kinematics(self.geometry, qa, g, tol, max_iter)
        if not result.converged:
            raise AssemblyError(qa, g, result.X, result.residual, result.iterations, result.reason)
        return result.X

    def configuration(
        self, q_a: object, guess: object = None, *, q_guess: object = None
    ) -> np.ndarray:
        """The 9 coordinates ``[q_a, q_p, X]`` of the chain assembled at ``q_a``.

        ``X`` by :meth:`forward_kinematics` (from ``guess``, a platform pose,
        or ``q_guess``, a full configuration in Pinocchio's order), ``q_p`` by
        :meth:`passive_angles`. (:meth:`planar_pm.ParallelRobot.full_configuration`
        gives the same in Pinocchio's order.)

        Args:
            q_a: Active joint angles (3,) [rad].
            guess: Platform pose to start forward kinematics from (3,).
            q_guess: Instead of ``guess``: a full configuration, Pinocchio's order.
        """
        q_pin = self.full_configuration(q_a, guess, q_guess=q_guess)
        return self.from_pinocchio(q_pin)

    # -- Pinocchio frames ------------------------------------------------------

    def _pin_q(self, q: object) -> np.ndarray:
        return self.to_pinocchio(as_vector(q, 9, "q"))

    def frame_positions(self, q: object) -> tuple[np.ndarray, np.ndarray]:
        """Positions of the cut frames from Pinocchio's forward kinematics.

        Args:
            q: Configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].

        Returns:
            The pair ``(tips, attachments)``, each (3, 2) [m], of the frames
            ``leg{i}_tip`` (the end of leg ``i``) and ``platform_c{i}``
            (``C_i`` on the platform).
        """
        pin.framesForwardKinematics(self.model, self._pdata, self._pin_q(q))
        oMf = self._pdata.oMf
        tips = np.array([oMf[f].translation[:2] for f in self._tip_ids])
        cs = np.array([oMf[f].translation[:2] for f in self._c_ids])
        return tips, cs

    def loop_closure_residual(self, q: object) -> np.ndarray:
        """The 6 loop-closure equations: ``tip_i - C_i`` in x, y, from Pinocchio.

        Ordered ``[leg1 x, leg1 y, leg2 x, ...]`` [m]; zero when assembled.
        (:meth:`planar_pm.ParallelRobot.loop_residual` gives all 9 rows, z
        included, in Pinocchio's order.)

        Args:
            q: Configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
        """
        tips, cs = self.frame_positions(q)
        return (tips - cs).reshape(6)

    def constraint_jacobian(self, q: object) -> np.ndarray:
        """Jacobian (6, 9) of :meth:`loop_closure_residual` in the paper order.

        The generic core's independent closure rows
        (:meth:`planar_pm.ParallelRobot.closure_jacobian`: ``d(tip_i - C_i)/dq``
        in x and y from Pinocchio frame Jacobians), with the columns in the
        paper's order.

        Args:
            q: Configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
        """
        return self.closure_jacobian(self._pin_q(q))[:, self.pinocchio_index]

    def _frame_jacobians(self, q_pin: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        model, data = self.model, self._pdata
        pin.computeJointJacobians(model, data, q_pin)
        pin.updateFramePlacements(model, data)
        idx = self.pinocchio_index
        tips = [pin.getFrameJacobian(model, data, f, _LWA)[:2, idx] for f in self._tip_ids]
        cs = [pin.getFrameJacobian(model, data, f, _LWA)[:2, idx] for f in self._c_ids]
        return tips, cs

    # -- Jacobians ---------------------------------------------------------------

    def jacobians(
        self, q: object, *, source: Literal["pinocchio", "analytic"] = "pinocchio"
    ) -> KinematicJacobians:
        """The paper's Jacobians ``J_z1, J_o, J_oz, J_z2, J_p, J_pz`` at ``q``.

        ``source="analytic"``: the corrected formulas of eqs. 9-13 and 20-23
        (:meth:`planar_pm.AnalyticModel.kinematic_jacobians`). ``"pinocchio"``: the
        same quantities from Pinocchio frame Jacobians, with no hand-derived
        formula: with ``u_i`` the unit vector along link 2 (from the column
        ``d tip_i / d q_pi`` turned by -90 deg) and ``r_i = tip_i - A_i``,

        * ``J_o,ii = u_i . d tip_i/d q_ai``, ``J_z1[i] = u_i^T d C_i/dX``
          (eliminating ``qd_p`` from the loop's velocity equation);
        * ``J_p,ii = r_i . d tip_i/d q_pi``, ``J_z2[i] = r_i^T d C_i/dX``
          (eliminating ``qd_a``: ``r_i . d tip_i/d q_ai = 0``).

        Args:
            q: Assembled configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            source: ``"pinocchio"`` (default) or ``"analytic"``.

        Raises:
            SingularConfigurationError: A leg is at a serial singularity
                (``|sin q_p| <``
                :data:`~planar_pm.robots.rrr3.robot.NUMERICAL_SINGULARITY`),
                where ``J_oz`` does not exist or is not accurate.
            InvalidInputError: Unknown ``source``.
        """
        qv = as_vector(q, 9, "q")
        if source == "analytic":
            jac = self.analytic.kinematic_jacobians(qv)
        elif source == "pinocchio":
            jac = self._pinocchio_jacobians(qv)
        else:
            raise InvalidInputError("source", source, "expected 'pinocchio' or 'analytic'")
        s = np.abs(np.sin(qv[3:6]))
        leg = int(np.argmin(s))
        if s[leg] < NUMERICAL_SINGULARITY:
            raise SingularConfigurationError("serial", s[leg], NUMERICAL_SINGULARITY, leg=leg, q=qv)
        return jac

    def _pinocchio_jacobians(self, q: np.ndarray) -> KinematicJacobians:
        q_pin = self.to_pinocchio(q)
        tips, cs = self._frame_jacobians(q_pin)
        data = self._pdata
        J_z1, J_z2 = np.empty((3, 3)), np.empty((3, 3))
        d_o, d_p = np.empty(3), np.empty(3)
        for i in range(3):
            dtip_dqp = tips[i][:, 3 + i]
            n = np.hypot(dtip_dqp[0], dtip_dqp[1])
            u = np.array([dtip_dqp[1], -dtip_dqp[0]]) / n
            r = (
                data.oMf[self._tip_ids[i]].translation[:2]
                - data.oMi[self._active_ids[i]].translation[:2]
            )
            d_o[i] = u @ tips[i][:, i]
            J_z1[i] = u @ cs[i][:, 6:9]
            d_p[i] = r @ dtip_dqp
            J_z2[i] = r @ cs[i][:, 6:9]
        with np.errstate(divide="ignore", invalid="ignore"):
            J_oz = J_z1 / d_o[:, None]
            J_pz = J_z2 / d_p[:, None]
        return KinematicJacobians(
            J_z1=J_z1, J_o=np.diag(d_o), J_oz=J_oz, J_z2=J_z2, J_p=np.diag(d_p), J_pz=J_pz
        )

    def jacobian_oz_rate(self, q: object, Xdot: object) -> np.ndarray:
        """``d J_oz / dt`` (3, 3) at ``q`` moving with platform velocity ``Xdot``.

        See :meth:`planar_pm.AnalyticModel.jacobian_oz_rate`; ``qdd_a = J_oz Xddot
        + Jdot_oz Xdot``.

        Args:
            q: Assembled configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            Xdot: Platform velocity (3,) [m/s, m/s, rad/s].

        Raises:
            SingularConfigurationError: A leg's ``|sin q_p|`` below
                :data:`~planar_pm.robots.rrr3.robot.SERIAL_THRESHOLD`, or a
                parallel measure of exactly 0.
        """
        qv = as_vector(q, 9, "q")
        self.check_singularity(qv, parallel_threshold=0.0)
        return self.analytic.jacobian_oz_rate(qv, as_vector(Xdot, 3, "Xdot"))

    # -- singularities and workspace ---------------------------------------------

    def singularity_measures(self, q: object) -> SingularityMeasures:
        """Distances from serial and parallel singularity at ``q`` (9,).

        The parallel measure is :meth:`planar_pm.AnalyticModel.parallel_measure`
        (the one used to check reference paths), at one configuration.

        Args:
            q: Configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
        """
        qv = as_vector(q, 9, "q")
        jac = self.analytic.kinematic_jacobians(qv)
        return SingularityMeasures(
            serial=np.abs(np.sin(qv[3:6])),
            parallel=float(self.analytic.parallel_measure(qv[None, :])[0]),
            det_J_o=float(np.prod(np.diag(jac.J_o))),
            det_J_z1=float(np.linalg.det(jac.J_z1)),
        )

    def singularity_margins(
        self, q: np.ndarray, *, data: RobotData | None = None
    ) -> SingularityMargins:
        """The generic margins at ``q`` (Pinocchio order) and the paper's measures with them.

        :attr:`planar_pm.SingularityMargins.kind` holds
        :meth:`singularity_measures` of the same configuration.

        Args:
            q: Full configuration (9,), Pinocchio order [rad, m].
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`planar_pm.ParallelRobot.create_data`) to compute on;
                default the robot's own.
        """
        m = super().singularity_margins(q, data=data)
        paper = self.singularity_measures(self.from_pinocchio(as_vector(q, 9, "q")))
        return dataclasses.replace(m, kind=paper)

    def check_singularity(
        self,
        q: object,
        *,
        serial_threshold: float = SERIAL_THRESHOLD,
        parallel_threshold: float = PARALLEL_THRESHOLD,
    ) -> SingularityMeasures:
        """Raise if ``q`` is too near a singularity; else return the measures.

        Args:
            q: Configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            serial_threshold: Least ``|sin q_pi|`` of any leg.
            parallel_threshold: Least parallel measure
                (:attr:`planar_pm.SingularityMeasures.parallel`).

        Raises:
            SingularConfigurationError: ``|sin q_pi| < serial_threshold`` for a
                leg, or the parallel measure ``< parallel_threshold``.
        """
        qv = as_vector(q, 9, "q")
        m = self.singularity_measures(qv)
        leg = int(np.argmin(m.serial))
        if m.serial[leg] < serial_threshold or m.serial[leg] == 0.0:
            raise SingularConfigurationError(
                "serial", m.serial[leg], serial_threshold, leg=leg, q=qv
            )
        if m.parallel < parallel_threshold or m.parallel == 0.0:
            raise SingularConfigurationError("parallel", m.parallel, parallel_threshold, q=qv)
        return m

    def reach_margin(self, X: object) -> np.ndarray:
        """Per leg, how far ``|A_i C_i|`` lies inside ``[|l1 - l2|, l1 + l2]`` [m].

        Negative for a leg that cannot reach.

        Args:
            X: Platform pose (3,) [m, m, rad].

        Returns:
            The margins (3,) [m], from
            :func:`planar_pm.robots.rrr3.kinematics.reach_margin`.
        """
        return kinematics.reach_margin(self.geometry, as_vector(X, 3, "X"))

    def check_pose(
        self,
        X: object,
        modes: object = None,
        *,
        serial_threshold: float = SERIAL_THRESHOLD,
        parallel_threshold: float = PARALLEL_THRESHOLD,
    ) -> np.ndarray:
        """Workspace check: reachable and away from singularities.

        Args:
            X: Platform pose (3,) [m, m, rad].
            modes: Elbow branch per leg, three of ``+1`` (the paper's working
                mode, eq. 5, the default) or ``-1``.
            serial_threshold: Least ``|sin q_pi|`` of any leg.
            parallel_threshold: Least parallel measure
                (:attr:`planar_pm.SingularityMeasures.parallel`).

        Returns:
            The configuration ``[q_a, q_p, X]`` (9,).

        Raises:
            UnreachablePoseError: A leg cannot reach.
            SingularConfigurationError: Too near a singularity.
        """
        q = self.configuration_from_pose(X, modes)
        self.check_singularity(
            q, serial_threshold=serial_threshold, parallel_threshold=parallel_threshold
        )
        return q

    def in_workspace(
        self,
        X: object,
        modes: object = None,
        *,
        data: RobotData | None = None,
        **thresholds: float,
    ) -> bool:
        """Whether :meth:`check_pose` passes (no exception), as a bool (closed forms, no data).

        Args:
            X: Platform pose (3,) [m, m, rad].
            modes: Elbow branch per leg (as :meth:`check_pose`).
            data: Unused (the closed forms need no scratch); for the generic
                signature.
            thresholds: ``serial_threshold`` and ``parallel_threshold`` of
                :meth:`check_pose`.
        """
        try:
            self.check_pose(X, modes, **thresholds)
        except (UnreachablePoseError, SingularConfigurationError):
            return False
        return True

    # -- closed-chain state (paper order) ----------------------------------------

    def _assemble_pin(self, qa: np.ndarray, guess: object) -> tuple[np.ndarray, np.ndarray]:
        """FK and passive angles; returns (q in Pinocchio order, X)."""
        g = self.home_pose if guess is None else as_vector(guess, 3, "guess")
        return self._newton_pin(qa, g, kinematics.FK_TOL, 50)

    def _newton_pin(
        self, qa: np.ndarray, g: np.ndarray, tol: float, max_iter: int
    ) -> tuple[np.ndarray, np.ndarray]:
        qa_l = qa.tolist()
        gx, gy, gphi = g.tolist()
        x, y, phi, q_p, res, it, reason = kinematics.newton_fk(
            self.geometry.legs, qa_l, gx, gy, gphi, tol, max_iter
        )
        if reason != "converged":
            raise AssemblyError(qa, g, np.array([x, y, phi]), res, it, reason)
        paper = qa_l + q_p + [x, y, phi]
        q_pin = np.array([paper[k] for k in self._paper_of_pin])
        return q_pin, np.array([x, y, phi])

    def assemble(
        self, q_a: object, qd_a: object = None, guess: object = None, *, q_guess: object = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The open-chain state ``(q, qd)`` (9,) each, paper order, of ``(q_a, qd_a)``.

        ``q`` by :meth:`configuration` (FK from ``guess`` or ``q_guess``),
        ``qd = W qd_a`` (eq. 25), zero when ``qd_a`` is None.
        (:meth:`planar_pm.ParallelRobot.state` gives the same as a
        :class:`planar_pm.State`, in Pinocchio's order.)

        Args:
            q_a: Active joint angles (3,) [rad].
            qd_a: Active joint rates (3,) [rad/s], or ``None``.
            guess: Platform pose to start forward kinematics from (3,).
            q_guess: Instead of ``guess``: a full configuration, Pinocchio's order.
        """
        qa = as_vector(q_a, 3, "q_a")
        if qd_a is None:
            q_pin = self.full_configuration(qa, guess, q_guess=q_guess)
            return self.from_pinocchio(q_pin), np.zeros(9)
        st = self.state(qa, qd_a, guess, q_guess=q_guess)
        assert st.v is not None
        return self.from_pinocchio(st.q), self.from_pinocchio(st.v)

    def velocity_map(self, q: object) -> np.ndarray:
        """``W = [I; dq_p/dq_a; dX/dq_a]`` (9, 3) at an assembled ``q`` (eq. 19).

        The null-space map of the constraint Jacobian from Pinocchio frames:
        ``G W = 0`` (:attr:`planar_pm.State.W`), rows in the paper order.

        Args:
            q: Assembled configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].

        Raises:
            SingularConfigurationError: At a parallel singularity.
        """
        return self._state_paper(q).W[self.pinocchio_index]

    def velocity_map_rate(self, q: object, qd_a: object) -> np.ndarray:
        """``Wdot`` (9, 3) at an assembled ``q`` moving with ``qd_a``.

        From ``d/dt (G W) = 0``: ``G_u Wdot_u = -Gdot W``.

        Args:
            q: Assembled configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            qd_a: Active joint rates (3,) [rad/s].
        """
        return self._state_paper(q, qd_a).Wdot[self.pinocchio_index]

    def constraint_drift(self, q: object, qd: object) -> np.ndarray:
        """``Gdot qd`` (6,) [m/s^2]: loop-closure acceleration at zero ``qdd``.

        From Pinocchio frame classical accelerations; ``G qdd + Gdot qd = 0``
        on the constraint manifold.

        Args:
            q: Configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            qd: Its rate (9,), paper order [rad/s x 6, m/s, m/s, rad/s].
        """
        return self.closure.drift(
            self._data.pin, self._pin_q(q), self.to_pinocchio(as_vector(qd, 9, "qd"))
        )

    def _state_paper(self, q: object, qd_a: object = None, data: RobotData | None = None):  # noqa: ANN202
        """The generic state at a paper-order configuration (not re-checked for closure)."""
        from planar_pm.core.state import State

        data = data or self._data
        q_pin = self._pin_q(q)
        qda = None if qd_a is None else as_vector(qd_a, 3, "qd_a")
        f = self.closure.factor(self.closure.jacobian(data.pin, q_pin))
        return State(self, data, q_pin, qda, f)

    # -- dynamics ------------------------------------------------------------------

    def open_chain_dynamics(self, q: object, qd: object) -> tuple[np.ndarray, np.ndarray]:
        """``(M_o, C_o)`` (9, 9) each, paper order (eq. 14): CRBA and Coriolis matrix.

        ``C_o`` is Pinocchio's ``computeCoriolisMatrix``, the Christoffel form
        for which ``Mdot_o - 2 C_o`` is skew-symmetric.

        Args:
            q: Configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            qd: Its rate (9,), paper order [rad/s x 6, m/s, m/s, rad/s].
        """
        q_pin = self._pin_q(q)
        v = self.to_pinocchio(as_vector(qd, 9, "qd"))
        data = self._data.pin
        M = pin.crba(self.model, data, q_pin)
        C = pin.computeCoriolisMatrix(self.model, data, q_pin, v)
        ix = np.ix_(self.pinocchio_index, self.pinocchio_index)
        return M[ix].copy(), C[ix].copy()

    def active_dynamics(
        self,
        q_a: object,
        qd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
        data: RobotData | None = None,
    ) -> ActiveDynamics:
        """``M_a``, ``C_a``, ``W``, ``Wdot`` at the state ``(q_a, qd_a)`` (eq. 27), paper order.

        Args:
            q_a: Active joint angles (3,) [rad].
            qd_a: Active joint rates (3,) [rad/s].
            guess: Platform pose to start forward kinematics from (3,); pass
                the previous pose to stay on one assembly mode.
            q_guess: Instead of ``guess``: a full configuration, Pinocchio's order.
            data: Per-user scratch (:class:`planar_pm.RobotData`, from
                :meth:`planar_pm.ParallelRobot.create_data`) to compute on;
                default the robot's own.

        Raises:
            AssemblyError: The chain does not close at ``q_a``.
            SingularConfigurationError: At a parallel singularity.
        """
        d = self._data if data is None else self._d(data)
        out = ActiveDynamics._compiled(  # the compiled core: one call
            self, q_a, qd_a, guess, q_guess, d, self.pinocchio_index, kinematics.FK_TOL
        )
        if out is not None:
            return out
        st = self.state(q_a, qd_a, guess, q_guess=q_guess, data=d)
        return ActiveDynamics.of(st, self.pinocchio_index)

    def projected_dynamics(self, q: object, qd_a: object) -> ActiveDynamics:
        """:meth:`active_dynamics` at an already assembled ``q`` (9,), paper order.

        Skips forward kinematics; the loop closure of ``q`` is the caller's
        responsibility (a plant integrating all 9 coordinates has it).

        Args:
            q: Assembled configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            qd_a: Active joint rates (3,) [rad/s].
        """
        return ActiveDynamics.of(self._state_paper(q, qd_a), self.pinocchio_index)

    def inverse_dynamics_and_pose(
        self,
        q_a: object,
        qd_a: object,
        qdd_a: object,
        guess: object = None,
        *,
        q_guess: object = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`planar_pm.ParallelRobot.inverse_dynamics`, also returning the platform pose.

        For loops that track the assembly mode: pass the returned ``X`` (or an
        extrapolation of it) as the next ``guess``.

        Args:
            q_a: Active joint angles (3,) [rad].
            qd_a: Active joint rates (3,) [rad/s].
            qdd_a: Active joint accelerations (3,) [rad/s^2].
            guess: Platform pose to start forward kinematics from (3,).
            q_guess: Instead of ``guess``: a full configuration, Pinocchio's order.

        Returns:
            ``(tau_a, X)``, (3,) [N m] and (3,) [m, m, rad].
        """
        tau, q = self.inverse_dynamics_and_configuration(q_a, qd_a, qdd_a, guess, q_guess=q_guess)
        return tau, q.take(self._ix)

    def projected_inverse_dynamics(self, q: object, qd_a: object, qdd_a: object) -> np.ndarray:
        """:meth:`planar_pm.ParallelRobot.inverse_dynamics` at an assembled ``q``, paper order.

        Skips forward kinematics, as :meth:`projected_dynamics`.

        Args:
            q: Assembled configuration ``[q_a, q_p, X]`` (9,), paper order [rad x 6, m, m, rad].
            qd_a: Active joint rates (3,) [rad/s].
            qdd_a: Active joint accelerations (3,) [rad/s^2].

        Returns:
            ``tau_a`` (3,) [N m].
        """
        data = self._data
        q_pin = self._pin_q(q)
        qda = as_vector(qd_a, 3, "qd_a")
        f = self.closure.factor(self.closure.jacobian(data.pin, q_pin))
        v = data.v
        v[self.active_index] = qda
        v[self.dependent_index] = f.dependent_velocity(qda)
        qdda = as_vector(qdd_a, 3, "qdd_a")
        tau = self._projected_rnea(data, q_pin, v, f, qdda)
        return finite_result(tau, "inverse_dynamics", qd_a=qda, qdd_a=qdda)

    def kinetic_energy(
        self, q_a: object, qd_a: object, guess: object = None, *, q_guess: object = None
    ) -> float:
        """``T = qd_a^T M_a qd_a / 2`` [J] of the closed chain.

        Args:
            q_a: Active joint angles (3,) [rad].
            qd_a: Active joint rates (3,) [rad/s].
            guess: Platform pose to start forward kinematics from (3,).
            q_guess: Instead of ``guess``: a full configuration, Pinocchio's order.
        """
        return self.active_dynamics(q_a, qd_a, guess, q_guess=q_guess).kinetic_energy
