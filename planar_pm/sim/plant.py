r"""The closed-chain plant: the *true* robot integrated in all its coordinates.

The plant stands in for the paper's SimMechanics model. The controllers
project a nominal model onto the active joints
(:meth:`planar_pm.ParallelRobot.inverse_dynamics`); the plant integrates the
open chain of its own robot, with its own parameters, under the loops'
constraints,

.. math::

    \begin{bmatrix} M_o & G^T \\ G & 0 \end{bmatrix}
    \begin{bmatrix} \ddot q \\ -\lambda \end{bmatrix} =
    \begin{bmatrix} S^T (\tau_a - F_a(\dot q_a) - d_a(t)) - h(q, \dot q) \\
                    -\dot G \dot q - K_d G \dot q - K_p \phi(q) \end{bmatrix},

plus friction and a disturbance at the actuated joints (the paper's eqs.
28, 63), and optional effort limits. Integration is fixed-step RK4 with the
torque held over the step. Two engines solve the system (``engine=``):

* ``"pinocchio"``: Pinocchio's own constrained dynamics
  (``pin.constraintDynamics`` with the constraint models of the robot's loop
  declaration, :class:`planar_pm.ConstrainedDynamics`; for the 3-RRR three
  3-D point constraints ``tip_i = C_i``, the redundant z rows handled by its
  proximal solver). It shares no code with the controllers' projection,
  which is what makes a simulation a test of it.
* ``"planar"``, for a planar chain with ``3d`` loops (every shipped kind):
  the same system on the planar kernel of the compiled core (2-D
  Newton-Euler), by the null space of ``G``: ``qdd = p + W qdd_a`` with ``p =
  [0; G_u^-1 gamma]``, ``gamma`` the right-hand side above, and ``W^T (M_o
  qdd + h) = tau_a`` (``W^T G^T = 0``): one factorisation of ``G_u`` and one
  of ``M_a`` per stage, about three times cheaper than a
  ``constraintDynamics`` call (``benchmarks/bench_closed_loop.py``). It
  shares the kernel with the controllers' compiled path, so the tests hold it
  equal to ``"pinocchio"`` (1e-12 at every state of a run, on every kind,
  also off the constraint manifold where the Baumgarte terms act: the same
  corrector as Pinocchio's), and the tests against MuJoCo and
  ``constraintDynamics`` run on both. Its Python reference
  (:meth:`planar_pm.Plant.acceleration`) runs the same steps on Pinocchio's
  algorithms.

The default ``"auto"`` takes ``"planar"`` where it applies (a planar chain,
``3d`` loops closing in the plane) and the compiled core runs, and
``"pinocchio"`` elsewhere (without the compiled core, ``constraintDynamics``
is the faster of the two Python paths).

Drift control: the acceleration-level constraint ``G qdd = -Gdot qd`` is
exact, so RK4 keeps the loops closed to its truncation error; Baumgarte
stabilisation (``Kp``, ``Kd``) inside the constrained dynamics pulls any
drift back, and when the residual still exceeds ``project_tol`` the state is
projected onto the constraint manifold (``q_a``, ``qd_a`` kept; the
dependent coordinates re-solved by forward kinematics of the true robot;
their rates set to ``W qd_a``). Measured on the paper's robot: over 2 s of free motion the
residual stays at 2e-15 m and the kinetic energy is conserved to 2e-14
relative (``tests/test_plant.py``); the projection, which costs as much as
half a step, is then never triggered.

Step size: the default 1 ms matches the 1 kHz controllers. Against a 10x
finer step (CTC, 2 s, ``benchmarks/bench_simulation.py``) the joint angles
differ by 9e-9 rad with the smoothed friction of the authors' model, and by
1e-5 rad with the exact sign of eq. 63, whose discontinuity at zero velocity
makes any fixed step first order there.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from planar_pm._checks import as_number, as_vector
from planar_pm.core.constrained import ConstrainedDynamics
from planar_pm.core.numerics import FK_TOL
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import (
    AssemblyError,
    InvalidInputError,
    InvalidParametersError,
    SimulationError,
)
from planar_pm.sim.friction import Friction

Disturbance = Callable[[float], np.ndarray]


@dataclass(frozen=True)
class StepDisturbance:
    """A constant effort at the actuated joints switched on at ``t0``.

    The authors' model (paper-notes.md) uses 0.001 N m at t = 0.5 s.

    Attributes:
        t0: Switch-on time [s].
        torque: Effort on each actuated joint after ``t0`` (n_a,) [N m or N].
    """

    t0: float = 0.5
    torque: tuple[float, ...] = (0.001, 0.001, 0.001)

    def __post_init__(self) -> None:
        """Validate."""
        object.__setattr__(self, "t0", as_number(self.t0, "t0"))
        object.__setattr__(self, "torque", _efforts(self.torque))

    def __call__(self, t: float) -> np.ndarray:
        """``d_a(t)`` (n_a,): :attr:`torque` from ``t0`` on, zero before.

        Args:
            t: Time [s].
        """
        return np.array(self.torque) if t >= self.t0 else np.zeros(len(self.torque))


@dataclass(frozen=True)
class ConstantDisturbance:
    """A constant unmodelled effort ``d_a`` at the actuated joints.

    Attributes:
        torque: Effort on each actuated joint (n_a,) [N m or N].
    """

    torque: tuple[float, ...] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        """Validate."""
        object.__setattr__(self, "torque", _efforts(self.torque))

    def __call__(self, t: float) -> np.ndarray:
        """``d_a(t)`` (n_a,): :attr:`torque` at every time.

        Args:
            t: Time [s]; not read.
        """
        return np.array(self.torque)


def _efforts(value: object) -> tuple[float, ...]:
    """A disturbance's efforts as a tuple of finite floats."""
    try:
        arr = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParametersError(
            "torque", value, "expected one number per actuated joint"
        ) from None
    if arr.size == 0 or not np.isfinite(arr).all():
        raise InvalidParametersError("torque", value, "expected finite numbers, one per joint")
    return tuple(float(x) for x in arr)


#: The plant's engines (:class:`Plant`'s ``engine``).
ENGINES = ("auto", "planar", "pinocchio")


def planar_engine_applies(robot: ParallelRobot) -> str:
    """Why the ``"planar"`` engine does not apply to ``robot``, or ``""`` when it does.

    It needs the planar kernel (:func:`planar_pm.core.compiled.planar_spec`: a
    planar chain, ``3d`` loops keeping ``x, y`` rows) and loops whose frames
    share their height (a constant ``z`` offset would be an inconsistent
    row of Pinocchio's system).

    Args:
        robot: The plant's robot.
    """
    from planar_pm.core import compiled

    spec = robot.__dict__.get("_planar_engine_spec", False)
    if spec is False:
        spec = compiled.planar_spec(robot)
        robot.__dict__["_planar_engine_spec"] = spec
    if spec is None:
        return "not a planar chain with 3d loops in its plane"
    if np.abs(spec[3]).max(initial=0.0) > 1e-12:
        return "a loop's frames at different heights"
    return ""


class Plant:
    """The closed chain of ``robot`` under efforts at its actuated joints.

    Args:
        robot: The *true* robot (its own parameters; model error is a
            different robot than the controller's).
        friction: Actuated-joint friction: one law for every joint, or a
            sequence of one law per actuated joint (default: none); units
            follow each joint (N m or N).
        disturbance (Callable[[float], numpy.ndarray] | None): ``d_a(t) -> (n_a,)``
            [N m or N], added to the load (eq. 28): the effort at the joints is
            ``tau_a - F_a - d_a`` (e.g. :class:`planar_pm.StepDisturbance`);
            ``None`` for none.
        torque_limit: Symmetric saturation of the commanded efforts, a
            number or one per actuated joint; ``None`` for none.
        baumgarte: ``(Kp, Kd)`` of the Baumgarte stabilisation [1/s^2, 1/s].
        project_tol: Loop-closure residual [m] above which a step ends with a
            projection onto the constraint manifold; ``0`` projects always,
            ``inf`` never.
        residual_tol: Loop-closure residual [m] beyond which :meth:`step`
            raises (the chain came apart).
        engine: ``"planar"`` (the planar kernel), ``"pinocchio"``
            (``pin.constraintDynamics``) or ``"auto"`` (the planar kernel
            where it applies and the compiled core runs); see the module
            docstring.

    Raises:
        InvalidParametersError: ``engine="planar"`` for a robot it does not
            apply to, or an unknown engine.
    """

    def __init__(
        self,
        robot: ParallelRobot,
        friction: Friction | Sequence[Friction] | None = None,
        disturbance: Disturbance | None = None,
        torque_limit: float | tuple[float, ...] | None = None,
        baumgarte: tuple[float, float] = (100.0, 20.0),
        project_tol: float = 1e-11,
        residual_tol: float = 1e-6,
        engine: str = "auto",
    ) -> None:
        if not isinstance(robot, ParallelRobot):
            raise InvalidInputError("robot", robot, "expected a planar_pm robot")
        n_a = robot.n_active
        if friction is None:
            laws = [Friction.none()] * n_a
        elif isinstance(friction, Friction):
            laws = [friction] * n_a
        elif (
            isinstance(friction, Sequence)
            and len(friction) == n_a
            and all(isinstance(f, Friction) for f in friction)
        ):
            laws = list(friction)
        else:
            raise InvalidInputError(
                "friction",
                friction,
                f"expected a planar_pm.Friction or {n_a} of them (one per actuated joint)",
            )
        if disturbance is not None and not callable(disturbance):
            raise InvalidInputError("disturbance", disturbance, "expected a callable t -> d_a")
        self.robot = robot
        n = robot.n_active
        self.n_active = n
        #: The friction law of each actuated joint, in ``q_a`` order.
        self.frictions = tuple(laws)
        #: The law of the first joint (all of them when one law was given).
        self.friction = laws[0]
        self.disturbance = disturbance
        if torque_limit is None:
            self.torque_limit = None
        else:
            try:
                lim = np.broadcast_to(np.asarray(torque_limit, dtype=float), (n,)).copy()
            except (TypeError, ValueError):
                raise InvalidParametersError(
                    "torque_limit", torque_limit, f"expected a number or {n}"
                ) from None
            if not (np.isfinite(lim).all() and (lim > 0).all()):
                raise InvalidParametersError("torque_limit", torque_limit, "must be > 0 and finite")
            self.torque_limit = lim
        kp, kd = (float(b) for b in baumgarte)
        if not (math.isfinite(kp) and math.isfinite(kd) and kp >= 0 and kd >= 0):
            raise InvalidParametersError("baumgarte", baumgarte, "gains must be >= 0 and finite")
        self.baumgarte = (kp, kd)
        self.project_tol = float(project_tol)
        self.residual_tol = float(residual_tol)
        if engine not in ENGINES:
            raise InvalidParametersError("engine", engine, f"expected one of {', '.join(ENGINES)}")
        why = planar_engine_applies(robot) if engine != "pinocchio" else "asked for"
        if engine == "auto" and not why:
            from planar_pm.core import compiled

            if compiled.BACKEND != "compiled":
                why = "the Python path"  # constraintDynamics is its faster engine
        if engine == "planar" and why:
            raise InvalidParametersError("engine", engine, f"{robot.name}: {why}")
        #: The engine in use, ``"planar"`` or ``"pinocchio"``.
        self.engine = "pinocchio" if why else "planar"
        self.projections = 0  # how many steps ended with a projection
        model = robot.model
        self._model = model
        self._dynamics = ConstrainedDynamics(robot, baumgarte=(kp, kd))
        self._rdata = robot.create_data()
        self._data = self._rdata.pin
        self._ia = robot.active_index.copy()
        self._ia_list = [int(j) for j in self._ia]
        self._friction_laws = [f.scalar for f in self.frictions]
        self._tau = np.zeros(model.nv)
        #: The compiled RK4 step (planar_pm.core.compiled), or None: the Python one.
        self._stepper = self._compiled_stepper()
        self._stepper_disturbance = self.disturbance  # the law the stepper was built for
        self.q = robot.home_configuration  # Pinocchio order
        self.v = np.zeros(model.nv)
        self.t = 0.0
        self.last_applied = np.zeros(n)
        self.last_residual = 0.0
        self._pose = np.zeros(robot.task_dim)
        self._pose_of: object = None  # the configuration array _pose belongs to

    # -- state -------------------------------------------------------------------

    def reset(
        self,
        X0: object = None,
        Xdot0: object = None,
        modes: object = None,
        *,
        q0: object = None,
        qd_a0: object = None,
    ) -> None:
        """Assemble the chain at task pose ``X0`` moving with ``Xdot0``, or at ``q0``.

        From a task pose: the configuration by inverse kinematics in the
        working mode ``modes`` (checked against singularities), the velocity
        from ``[G; J_X] v = [0; Xdot0]`` (for the 3-RRR ``qd_a = J_oz Xdot0``,
        eq. 12). From ``q0`` (nq,), Pinocchio order: that configuration
        (checked to be assembled), moving with actuated rates ``qd_a0``.

        Args:
            X0: Start task pose (task_dim,), e.g. ``(x_P, y_P, phi)`` [m, m, rad].
            Xdot0: Start task velocity (task_dim,); default zero.
            modes: Working mode for the inverse kinematics of ``X0`` (the
                kind's default when ``None``).
            q0: Instead of ``X0``: a full configuration (nq,), Pinocchio order
                [rad or m], loops closed.
            qd_a0: With ``q0``: actuated rates (n_a,) [rad/s or m/s]; default zero.

        Raises:
            UnreachablePoseError: ``X0`` is out of reach.
            SingularConfigurationError: ``X0`` is singular.
            AssemblyError: ``q0`` does not close the loops.
        """
        robot = self.robot
        if q0 is not None:
            if X0 is not None:
                raise InvalidInputError("X0", X0, "give X0 or q0, not both")
            st = robot.state_at(q0, qd_a0 if qd_a0 is not None else np.zeros(self.n_active))
        else:
            if X0 is None:
                raise InvalidInputError("X0", X0, "give a start pose X0 or a configuration q0")
            q = robot.start_configuration(X0, modes)  # checked the kind's way
            Xd = (
                np.zeros(robot.task_dim)
                if Xdot0 is None
                else as_vector(Xdot0, robot.task_dim, "Xdot0")
            )
            st = robot.state_at(q, np.zeros(self.n_active), data=self._rdata)
            if np.any(Xd != 0.0):
                J = robot.actuated_task_jacobian(q, data=self._rdata)
                qd_a = np.linalg.solve(J, Xd)
                st = robot.state_at(q, qd_a, data=self._rdata)
        assert st.v is not None
        self.q = st.q.copy()
        self.v = st.v.copy()
        self.t = 0.0
        self.projections = 0
        self.last_residual = self.residual()

    @property
    def configuration(self) -> np.ndarray:
        """Open-chain coordinates, for the 3-RRR in the paper's order ``[q_a, q_p, X]``.

        Other robots: Pinocchio's order (a copy of ``q``).
        """
        return self.robot.from_pinocchio(self.q)

    @property
    def velocity(self) -> np.ndarray:
        """Open-chain velocity, ordered as :attr:`configuration`."""
        return self.robot.from_pinocchio(self.v)

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """What the controller sees: ``(q_a, qd_a)``."""
        return self.q.take(self._ia), self.v.take(self._ia)

    def pose(self) -> np.ndarray:
        """Task pose ``X`` (task_dim,); empty for a robot without a task frame."""
        if self._pose_of is not self.q:  # the compiled step checks without it: on demand
            self.residual()
        return self._pose.copy()

    def kinetic_energy(self) -> float:
        """``v^T M_o v / 2`` of the open chain [J] (equals ``T`` of the closed chain)."""
        M = pin.crba(self._model, self._data, self.q)
        return 0.5 * float(self.v @ M @ self.v)

    def potential_energy(self) -> float:
        """Gravitational potential energy [J] (zero change for a horizontal robot)."""
        return float(pin.computePotentialEnergy(self._model, self._data, self.q))

    def residual(self) -> float:
        """Max-norm of the loop-closure residual, every row [m, rad]; updates :meth:`pose`."""
        res, self._pose = self.robot._residual_and_pose(self.q, self._rdata)
        self._pose_of = self.q
        return res

    # -- dynamics ------------------------------------------------------------------

    def applied_torque(self, tau_a: np.ndarray) -> np.ndarray:
        """The commanded effort after the limits (n_a,).

        Args:
            tau_a: Commanded effort (n_a,) [N m or N], clipped to
                ``[-torque_limit, torque_limit]`` (unchanged without a limit).
        """
        if self.torque_limit is None:
            return tau_a
        return np.clip(tau_a, -self.torque_limit, self.torque_limit)

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau_a: np.ndarray, t: float) -> np.ndarray:
        """``qdd`` (nv,), Pinocchio order, of the constrained chain with friction.

        The right-hand side of the RK4 step (the module's equation), with the
        plant's friction and disturbance; a subclass may override it.

        Args:
            q: Full configuration (nq,), Pinocchio order [rad or m].
            v: Full velocity (nv,), Pinocchio order [rad/s or m/s].
            tau_a: Effort at the actuated joints (n_a,) [N m or N], after the
                limits.
            t: Time [s] (the disturbance's argument).
        """
        tau = self._tau
        d = self.disturbance(t) if self.disturbance is not None else None
        for k, j in enumerate(self._ia_list):
            load = tau_a[k] - self._friction_laws[k](v[j])
            tau[j] = load if d is None else load - d[k]
        if self.engine == "planar":
            return self._projected(q, v, tau.take(self._ia))
        return self._dynamics(q, v, tau)

    def _projected(self, q: np.ndarray, v: np.ndarray, tau_a: np.ndarray) -> np.ndarray:
        """The ``"planar"`` engine's ``qdd`` on the Python core: its reference.

        ``gamma = -Gdot v - Kd G v - Kp phi`` on the kept rows, ``p = [0;
        G_u^-1 gamma]``, ``M_a qdd_a = tau_a - W^T RNEA(q, v, p)``, ``qdd = p + W
        qdd_a`` (the module docstring), with Pinocchio's algorithms.
        """
        r, d, model = self.robot, self._data, self._model
        kp, kd = self.baumgarte
        closure = r.closure
        G = closure.jacobian(d, q)
        pin.updateFramePlacements(model, d)
        phi = closure.selected_residual(d)
        drift = closure.drift(d, q, v)
        f = closure.factor(G)
        ia, iu = self._ia, r.dependent_index
        p = np.zeros(model.nv)
        p[iu] = f.solve(-drift - kd * (G @ v) - kp * phi)
        b = pin.rnea(model, d, q, v, p)
        bias = b[ia] - f.Ga.T @ f.solve_transposed(b[iu])
        W = np.zeros((model.nv, len(ia)))
        W[ia, np.arange(len(ia))] = 1.0
        W[iu] = f.W_dependent()
        M = pin.crba(model, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        qdd_a = np.linalg.solve(W.T @ M @ W, tau_a - bias)
        return p + W @ qdd_a

    def _compiled_stepper(self) -> Any:
        """The compiled step of this plant, when the core is built and the laws are known ones.

        Friction is always a :class:`planar_pm.Friction` per joint; the
        disturbance must be ``None``, a :class:`StepDisturbance` or a
        :class:`ConstantDisturbance` (any other callable runs the Python step).
        """
        from planar_pm.core import compiled

        if compiled.BACKEND != "compiled" or type(self).acceleration is not Plant.acceleration:
            return None  # a subclass's own dynamics: the Python step calls it
        d = self.disturbance
        if d is None:
            kind, t0, torque = 0, 0.0, [0.0] * self.n_active
        elif type(d) is StepDisturbance:
            kind, t0, torque = 2, d.t0, list(d.torque)
        elif type(d) is ConstantDisturbance:
            kind, t0, torque = 1, 0.0, list(d.torque)
        else:
            return None
        if len(torque) != self.n_active:
            return None  # the Python step reports the mismatch
        model = self._model
        loops = []
        for loop in self.robot.declaration.loops:
            fa = model.frames[model.getFrameId(loop.frame_a)]
            fb = model.frames[model.getFrameId(loop.frame_b)]
            loops.append(
                (
                    loop.type == "6d",
                    int(fa.parentJoint),
                    fa.placement.homogeneous,
                    int(fb.parentJoint),
                    fb.placement.homogeneous,
                )
            )
        cd = self._dynamics
        stepper = compiled.plant_stepper(
            model,
            loops,
            self.baumgarte,
            (cd.prox.absolute_accuracy, cd.prox.mu, cd.prox.max_iter),
            self._ia_list,
            [(f.coulomb, f.viscous, f.smoothing) for f in self.frictions],
            (kind, float(t0), [float(x) for x in torque]),
        )
        if stepper is not None and self.engine == "planar":
            chain = compiled.closed_chain(self.robot)  # the plant's own: no one else's kernel data
            if chain is None or not chain.planar:
                return None
            # the projection in C++ too, unless the robot's project_state is its own
            own = "project_state" in vars(self.robot)
            stepper.set_chain(chain, FK_TOL, not own)
        return stepper

    def _fast_stepper(self) -> Any:
        """The compiled step for the plant's current laws, or ``None`` (the Python step).

        Rebuilt when :attr:`disturbance` was replaced; ``None`` when the
        instance's ``acceleration`` was patched.
        """
        if self.disturbance is not self._stepper_disturbance:
            self._stepper_disturbance = self.disturbance
            self._stepper = self._compiled_stepper()
        if self._stepper is None or "acceleration" in self.__dict__:
            return None
        return self._stepper

    def step(self, tau_a: object, dt: float) -> None:
        """Advance ``dt`` seconds by one RK4 step with ``tau_a`` held (ZOH).

        Args:
            tau_a: Commanded effort (n_a,) [N m or N]; the limits apply.
            dt: Step [s], > 0.

        Raises:
            SimulationError: Non-finite state, or the loop came apart.
        """
        tau = self.applied_torque(as_vector(tau_a, self.n_active, "tau_a"))
        if type(dt) is not float or not dt > 0.0 or dt == math.inf:  # fast path: a float > 0
            dt = as_number(dt, "dt", minimum=0.0, strict=True)
        self.last_applied = tau
        q, v, t = self.q, self.v, self.t
        h = dt
        stepper = self._fast_stepper()
        if stepper is not None:  # the same RK4 in C++ (planar_pm.core.compiled)
            q_new, v_new = np.empty(q.shape[0]), np.empty(v.shape[0])
            # the step and the frames' residual at its end, in C++ (a kind's closed form
            # differs by rounding); -1: not finite. The pose follows on demand.
            res = stepper.step(q, v, tau, t, h, q_new, v_new)
            if res < 0.0:
                raise SimulationError(f"non-finite plant state at t = {t + h:.6g} s", t=t + h)
            self.q, self.v, self.t = q_new, v_new, t + h
            if res > self.project_tol:
                self._project()
                self.projections += 1
                res = self.residual()
            if res > self.residual_tol:
                res = self.residual()  # the message gives the plant's own residual
                raise SimulationError(
                    f"loop-closure residual {res:.3g} m exceeds {self.residual_tol:.3g} m "
                    f"at t = {self.t:.6g} s",
                    t=self.t,
                )
            self.last_residual = res
            return
        else:
            f = self.acceleration
            # Every joint has one coordinate (the core checks nq == nv per joint),
            # so the configuration space is Euclidean: q + v dt integrates.
            k1 = f(q, v, tau, t)
            v2 = v + (0.5 * h) * k1
            k2 = f(q + (0.5 * h) * v, v2, tau, t + 0.5 * h)
            v3 = v + (0.5 * h) * k2
            k3 = f(q + (0.5 * h) * v2, v3, tau, t + 0.5 * h)
            v4 = v + h * k3
            k4 = f(q + h * v3, v4, tau, t + h)
            q_new = q + (h / 6.0) * (v + 2.0 * (v2 + v3) + v4)
            v_new = v + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        if not (math.isfinite(q_new.sum()) and math.isfinite(v_new.sum())):
            raise SimulationError(f"non-finite plant state at t = {t + h:.6g} s", t=t + h)
        self.q, self.v, self.t = q_new, v_new, t + h
        res = self.residual()
        if res > self.project_tol:
            self._project()
            self.projections += 1
            res = self.residual()
        if res > self.residual_tol:
            raise SimulationError(
                f"loop-closure residual {res:.3g} m exceeds {self.residual_tol:.3g} m "
                f"at t = {self.t:.6g} s",
                t=self.t,
            )
        self.last_residual = res

    def _project(self) -> None:
        """Back onto the constraint manifold: keep ``q_a``, ``qd_a``; re-solve the rest.

        On the planar engine's compiled chain when there is one (the steps of
        :meth:`planar_pm.ParallelRobot.project_state` in C++, which the
        compiled loop takes too, so that every loop projects alike), else by
        :meth:`planar_pm.ParallelRobot.project_state`, which also raises
        when the chain does not assemble.
        """
        stepper = self._fast_stepper()
        if stepper is not None and stepper.planar and "project_state" not in vars(self.robot):
            q, v = self.q.copy(), self.v.copy()
            if stepper.project(q, v) == 0:
                self.q, self.v = q, v
                return
        try:
            self.q, self.v = self.robot.project_state(self.q, self.v, data=self._rdata)
        except AssemblyError as exc:
            raise SimulationError(f"plant does not assemble at t = {self.t:.6g} s: {exc}") from exc
