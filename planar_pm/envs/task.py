"""What the tracking environments share: the task, the reward, the episodes, the batch step.

:class:`Task` is the fixed part (the robot, the tabulated reference, the
spaces' sizes, the reward); :class:`Episode` one plant's run (its plant,
why it ended, its record); :class:`Batch` holds N episodes' state in arrays
and advances them by one control period: in one call of the compiled core
(``step_plants``) where every plant has its compiled step, else one
:meth:`planar_pm.Plant.step` at a time (the reference). The single
environment is a batch of one, the vector environment a batch of N, so that
both compute the same numbers.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planar_pm._checks import as_number, positive_parameter
from planar_pm.core import compiled
from planar_pm.core.numerics import SINGULAR_THRESHOLD
from planar_pm.core.robot import ParallelRobot
from planar_pm.errors import (
    InvalidInputError,
    InvalidParametersError,
    PlanarPMError,
    SimulationError,
)
from planar_pm.robots import DEFAULT_KIND, load_robot
from planar_pm.sim.friction import Friction
from planar_pm.sim.plant import Plant
from planar_pm.sim.simulation import SimResult
from planar_pm.sim.trajectory import JointReference, ReferenceTable

#: The most draws of a randomised start (then :meth:`Task.start` raises).
START_TRIES = 50
#: The default torque limit is this many times the reference's largest effort per joint.
TORQUE_MARGIN = 3.0
#: Every so many periods of the reference enter that largest effort.
EFFORT_STRIDE = 10
#: The :class:`planar_pm.Plant` arguments ``plant_options`` may hold.
PLANT_OPTIONS = ("baumgarte", "project_tol", "residual_tol", "engine")


@dataclass(frozen=True)
class RewardWeights:
    r"""The weights of the tracking reward, per control period ``dt``.

    .. math::

        r_k = -\,dt \Big( w_e \sum_i \big(\tfrac{e_i}{s_e}\big)^2
              + w_{\dot e} \sum_i \big(\tfrac{\dot e_i}{s_{\dot e}}\big)^2
              + w_u \sum_i u_i^2 \Big) - w_T\,[\text{terminated}]

    with ``e = q_ref - q_a`` and ``ed = qd_ref - qd_a`` after the period (the
    library's tracking error, eq. 31) and ``u`` the normalised action in
    ``[-1, 1]`` (the effort over its limit). The factor ``dt`` makes an
    episode's return the integral over its duration, whatever the period:
    a run ``s_e`` off at every joint for ``T`` seconds returns ``-n_a T
    w_e`` (and the effort's share).

    Attributes:
        tracking: ``w_e``, weight of the tracking error, >= 0.
        rate: ``w_ed``, weight of its rate, >= 0.
        effort: ``w_u``, weight of the normalised effort, >= 0.
        scale: ``s_e``, the error that costs 1 per second [rad or m], > 0.
        rate_scale: ``s_ed``, the same for the rate [rad/s or m/s], > 0.
        termination: ``w_T``, the penalty when an episode terminates early
            (a singularity margin, the chain came apart), >= 0.
    """

    tracking: float = 1.0
    rate: float = 0.0
    effort: float = 0.01
    scale: float = 0.01
    rate_scale: float = 0.1
    termination: float = 10.0

    def __post_init__(self) -> None:
        """Validate the weights."""
        for name in ("tracking", "rate", "effort", "termination"):
            v = positive_parameter(name, getattr(self, name), allow_zero=True)
            object.__setattr__(self, name, v)
        for name in ("scale", "rate_scale"):
            object.__setattr__(self, name, positive_parameter(name, getattr(self, name)))


def _robot(robot: object, loops: object) -> ParallelRobot:
    """A robot object, or a shipped kind or URDF loaded."""
    if isinstance(robot, ParallelRobot):
        if loops is not None:
            raise InvalidInputError("loops", loops, "only with a URDF path for robot")
        return robot
    if isinstance(robot, (str, Path)):
        return load_robot(robot, loops)  # type: ignore[arg-type]
    raise InvalidInputError("robot", robot, "expected a robot, a kind's name or a URDF path")


def _lookahead(value: object) -> tuple[int, ...]:
    """Periods ahead: whole numbers >= 0, each once (an int alone is one)."""
    items = (value,) if isinstance(value, (int, np.integer)) else value
    try:
        ahead: tuple[Any, ...] = tuple(items)  # type: ignore[arg-type]
    except TypeError:
        raise InvalidInputError("lookahead", value, "expected whole periods ahead") from None
    ok = all(isinstance(j, (int, np.integer)) and not isinstance(j, bool) and j >= 0 for j in ahead)
    if not ok or len(set(ahead)) != len(ahead):
        raise InvalidInputError(
            "lookahead", value, "expected whole periods ahead, each >= 0 and given once"
        )
    return tuple(int(j) for j in ahead)


def _margin(robot: ParallelRobot, q: np.ndarray, data: Any = None) -> float:
    """The smaller singularity margin at ``q`` (parallel, and serial where there is a task)."""
    m = robot.singularity_margins(q, data=data)
    return float(m.parallel if m.serial is None else min(m.parallel, m.serial))


def _friction(value: object, robot: ParallelRobot) -> Friction | tuple[Friction, ...]:
    """The plant's friction: the kind's (``"kind"``), none (``None``), or the laws given."""
    if isinstance(value, str) and value == "kind":
        return Friction(*robot.defaults.friction)
    if value is None:
        return Friction.none()
    if isinstance(value, Friction):
        return value
    if (
        isinstance(value, tuple)
        and 2 <= len(value) <= 3
        and all(isinstance(x, (int, float, np.floating, np.integer)) for x in value)
    ):
        return Friction(*(float(x) for x in value))  # (coulomb, viscous[, smoothing])
    if (
        isinstance(value, Sequence)
        and len(value) == robot.n_active
        and all(isinstance(f, Friction) for f in value)
    ):
        return tuple(value)
    raise InvalidInputError(
        "friction",
        value,
        'expected "kind", None, a planar_pm.Friction, (coulomb, viscous[, smoothing]) '
        "or one Friction per actuated joint",
    )


class Task:
    """The fixed part of a tracking environment: the robot, the reference, the spaces, the reward.

    Args:
        robot: A robot, a kind's name or a URDF path.
        loops: The loop file of a URDF path.
        reference: The task path; default the kind's demo path.
        duration: Episode length [s].
        dt: Control period [s].
        sim_dt: The plant's RK4 step [s], dividing ``dt`` (default ``dt``).
        lookahead: Periods ahead whose reference the observation shows.
        weights: The reward's weights.
        torque_limit: The efforts at ``|u| = 1`` [N m or N]; default the
            URDF's effort limits.
        friction: ``"kind"``, ``None`` or :class:`planar_pm.Friction` laws.
        disturbance: The plant's disturbance ``d_a(t)``, or ``None``.
        model_error: Relative spread of the plant's inertias, in ``[0, 1)``.
        start_noise: Spread of the start pose per task coordinate [m, rad].
        margin: Singularity margin below which an episode terminates.
        modes: Working mode of the reference.
        plant_options: Further :class:`planar_pm.Plant` arguments.

    :class:`planar_pm.envs.tracking.TrackingEnv` says more of each.
    """

    def __init__(
        self,
        robot: object = DEFAULT_KIND,
        *,
        loops: object = None,
        reference: object = None,
        duration: float = 2.0,
        dt: float = 1e-3,
        sim_dt: float | None = None,
        lookahead: Sequence[int] = (1, 10, 100),
        weights: RewardWeights | None = None,
        torque_limit: object = None,
        friction: object = "kind",
        disturbance: Any = None,
        model_error: float = 0.0,
        start_noise: object = 0.0,
        margin: float = SINGULAR_THRESHOLD,
        modes: object = None,
        plant_options: dict[str, Any] | None = None,
    ) -> None:
        nominal = _robot(robot, loops)
        if not nominal.has_task:
            raise InvalidInputError("robot", nominal, "a tracking task needs a robot with a task")
        self.robot = nominal
        traj = reference if reference is not None else nominal.defaults.demo
        if traj is None:
            raise InvalidInputError(
                "reference", reference, f"{nominal.name} has no demo path: give a reference"
            )
        self.dt = positive_parameter("dt", dt, what="control period")
        self.h = self.dt if sim_dt is None else positive_parameter("sim_dt", sim_dt)
        self.sub = int(round(self.dt / self.h))
        if self.sub < 1 or abs(self.sub * self.h - self.dt) > 1e-9 * self.dt:
            raise InvalidParametersError("sim_dt", sim_dt, f"must divide the period {self.dt}")
        duration = positive_parameter("duration", duration, what="the episode's duration [s]")
        n = duration / self.dt
        if not math.isfinite(n) or n > 10_000_000:
            raise InvalidParametersError("duration", duration, "too many periods for an episode")
        self.n = int(round(n))
        if self.n < 1:
            raise InvalidParametersError("duration", duration, "shorter than one period")
        self.duration = self.n * self.dt
        self.lookahead = ahead = _lookahead(lookahead)
        self.weights = weights if weights is not None else RewardWeights()
        if not isinstance(self.weights, RewardWeights):
            raise InvalidInputError("weights", weights, "expected a planar_pm.envs.RewardWeights")
        na = nominal.n_active
        self.n_active = na
        self.friction = _friction(friction, nominal)
        if disturbance is not None and not callable(disturbance):
            raise InvalidInputError("disturbance", disturbance, "expected a callable t -> d_a")
        self.disturbance = disturbance
        self.model_error = positive_parameter("model_error", model_error, allow_zero=True)
        if self.model_error >= 1.0:
            raise InvalidParametersError("model_error", model_error, "a relative spread below 1")
        m = nominal.task_dim
        try:
            noise = np.broadcast_to(np.asarray(start_noise, dtype=float), (m,)).copy()
        except (TypeError, ValueError):
            raise InvalidParametersError(
                "start_noise", start_noise, f"expected a number or {m} (one per task coordinate)"
            ) from None
        if not (np.isfinite(noise).all() and (noise >= 0).all()):
            raise InvalidParametersError("start_noise", start_noise, "spreads >= 0 [m, rad]")
        self.start_noise = noise
        self.margin = as_number(margin, "margin", minimum=0.0)
        if plant_options is not None and not isinstance(plant_options, dict):
            raise InvalidInputError("plant_options", plant_options, "expected a dict")
        self.plant_options = dict(plant_options or {})
        for key in self.plant_options:
            if key in ("friction", "disturbance", "torque_limit"):
                raise InvalidInputError(
                    "plant_options", plant_options, f"give {key} to the environment itself"
                )
            if key not in PLANT_OPTIONS:
                raise InvalidInputError(
                    "plant_options",
                    plant_options,
                    f"unknown Plant option {key!r}. Available: {', '.join(PLANT_OPTIONS)}",
                )
        times = self.dt * np.arange(self.n + 1)
        self.reference = JointReference(nominal, traj, modes)
        #: The reference on the periods' grid, checked (reachable, clear of singularities).
        self.table: ReferenceTable = self.reference.tabulate(times, check=True)
        self.modes = self.reference.modes
        self.X0 = self.table.X[0].copy()
        self.q0 = nominal.start_configuration(self.X0, self.modes)
        start = _margin(nominal, self.q0)
        if start < self.margin:
            raise InvalidParametersError(
                "margin",
                margin,
                f"the reference starts with a singularity margin of {start:.3g}: every episode "
                "would end at once",
            )
        lim = self._torque_limit(torque_limit)
        #: The efforts at ``|u| = 1`` (n_a,) [N m or N].
        self.torque_limit = lim
        model = nominal.model
        lo = np.asarray(model.lowerPositionLimit, dtype=float)
        hi = np.asarray(model.upperPositionLimit, dtype=float)
        limited = np.isfinite(lo) & np.isfinite(hi) & (lo < hi)
        #: The coordinates with a URDF position range, and the range (an episode ends outside).
        self.limited = np.flatnonzero(limited)
        self._lo, self._hi = lo[self.limited], hi[self.limited]
        self._coordinate = [
            str(model.names[j]) for j in range(1, model.njoints) for _ in range(model.nqs[j])
        ]
        # the observation: q_a, qd_a, e, ed, then (q_ref, qd_ref) at each lookahead
        names = ["q_a", "qd_a", "e", "ed"]
        for j in ahead:
            names += [f"q_ref[+{j}]", f"qd_ref[+{j}]"]
        #: The observation's parts by name, slices of the vector (n_a entries each).
        self.layout = {name: slice(i * na, (i + 1) * na) for i, name in enumerate(names)}
        self.obs_dim = len(names) * na
        tb = self.table
        rows = [np.minimum(np.arange(self.n + 1) + j, self.n) for j in ahead]
        #: Per period: its reference and the reference ahead, (n + 1, (2 + 2 L) n_a).
        self._ref = np.concatenate(
            [tb.q, tb.qd] + [a for r in rows for a in (tb.q[r], tb.qd[r])], axis=1
        )
        self._ia = nominal.active_index.copy()
        self._buffers: dict[int, tuple[np.ndarray, ...]] = {}

    def _torque_limit(self, value: object) -> np.ndarray:
        """The efforts at ``|u| = 1``: given, the URDF's, or the reference's need (default)."""
        robot, na = self.robot, self.n_active
        if isinstance(value, str) and value == "urdf":
            lim = np.asarray(robot.model.effortLimit, dtype=float)[robot.active_index]
        elif value is None:
            lim = TORQUE_MARGIN * self._reference_effort()
            if lim.max() <= 0.0:  # nothing to do on the path: the URDF's limits
                lim = np.asarray(robot.model.effortLimit, dtype=float)[robot.active_index]
            lim = np.maximum(lim, 0.1 * lim.max())
        else:
            try:
                lim = np.broadcast_to(np.asarray(value, dtype=float), (na,)).copy()
            except (TypeError, ValueError):
                raise InvalidParametersError(
                    "torque_limit", value, f'expected None, "urdf", a number or {na} of them'
                ) from None
        if not (np.isfinite(lim).all() and (lim > 0).all()):
            raise InvalidParametersError("torque_limit", value, f"efforts {lim} must be > 0")
        return lim

    def _reference_effort(self) -> np.ndarray:
        """The largest effort per actuated joint the reference needs on the nominal model.

        Inverse dynamics along the tabulated reference (every
        :data:`EFFORT_STRIDE`-th period, the configurations by Newton from the
        previous one) plus the plant's friction at the reference's rates.
        """
        robot, tb = self.robot, self.table
        rows = np.unique(np.r_[np.arange(0, self.n + 1, EFFORT_STRIDE), self.n])
        Q = np.empty((len(rows), robot.nq))
        q = self.q0
        for i, k in enumerate(rows):
            q = Q[i] = robot.full_configuration(tb.q[k], q_guess=q)
        tau = robot.inverse_dynamics_batch(Q, tb.qd[rows], tb.qdd[rows], tol=None)
        laws = (
            self.friction if isinstance(self.friction, tuple) else (self.friction,) * self.n_active
        )
        fr = np.column_stack(
            [law.torque(tb.qd[rows][:, [j]]).ravel() for j, law in enumerate(laws)]
        )
        return np.abs(tau + fr).max(axis=0)

    def outside_limits(self, Q: np.ndarray) -> dict[int, str]:
        """The rows of ``Q`` (N, nq) with a coordinate out of its URDF range: the first, in words.

        Args:
            Q: Configurations (N, nq), Pinocchio order.
        """
        out: dict[int, str] = {}
        if not self.limited.size:
            return out
        x = Q[:, self.limited]
        bad = (x < self._lo) | (x > self._hi)
        if not bad.any():
            return out
        for i in np.flatnonzero(bad.any(axis=1)):
            j = int(np.flatnonzero(bad[i])[0])
            c = int(self.limited[j])
            out[int(i)] = (
                f"joint {self._coordinate[c]} at {x[i, j]:.6g} left its range "
                f"[{self._lo[j]:.6g}, {self._hi[j]:.6g}]"
            )
        return out

    # -- the plant of an episode -----------------------------------------------------------

    def plant_robot(self, rng: np.random.Generator) -> ParallelRobot:
        """The plant's robot of an episode: the nominal one, or its inertias scaled at random.

        Args:
            rng: The episode's random generator.

        With ``model_error = r > 0`` every body's ten inertial parameters are
        multiplied by one factor drawn uniformly in ``[1 - r, 1 + r]`` (its
        density scaled: the parameters stay physical); the geometry is kept.
        """
        if self.model_error == 0.0:
            return self.robot
        theta = self.robot.inertial_parameters().reshape(-1, 10)
        s = rng.uniform(1.0 - self.model_error, 1.0 + self.model_error, theta.shape[0])
        return self.robot.with_inertial_parameters((theta * s[:, None]).reshape(-1))

    def make_plant(self, robot: ParallelRobot) -> Plant:
        """A plant of ``robot`` with the task's friction and disturbance, its margins in C++."""
        plant = Plant(
            robot, friction=self.friction, disturbance=self.disturbance, **self.plant_options
        )
        stepper = plant._fast_stepper()
        if stepper is not None and robot._task_id is not None:
            stepper.set_margins(
                int(robot._task_id), [int(r) for r in robot._task_rows], self.margin
            )
        return plant

    def start(self, rng: np.random.Generator) -> np.ndarray:
        """An episode's start configuration: the reference's, or its pose moved at random.

        With ``start_noise`` the task pose is ``X_0 + U(-s, s)`` per
        coordinate, redrawn until it assembles in the reference's working
        mode with both singularity margins at least ``margin`` and every
        coordinate in its range.

        Raises:
            InvalidParametersError: No such start in :data:`START_TRIES` draws.

        Args:
            rng: The episode's random generator.
        """
        if not self.start_noise.any():
            return self.q0
        for _ in range(START_TRIES):
            X = self.X0 + rng.uniform(-self.start_noise, self.start_noise)
            try:
                q = self.robot.start_configuration(X, self.modes)
            except PlanarPMError:
                continue
            if _margin(self.robot, q) >= self.margin and not self.outside_limits(q[None]):
                return q
        raise InvalidParametersError(
            "start_noise",
            self.start_noise,
            f"no start within it assembled clear of singularities in {START_TRIES} draws: "
            "give a smaller spread",
        )

    # -- observations and rewards ----------------------------------------------------------

    def observe(self, Q: np.ndarray, V: np.ndarray, K: np.ndarray) -> np.ndarray:
        """Observations (N, obs_dim) of states at periods ``K``.

        Args:
            Q: Configurations (N, nq), Pinocchio order.
            V: Velocities (N, nv).
            K: The periods (N,), integers.
        """
        na, ia = self.n_active, self._ia
        ref = self._ref[K]
        obs = np.empty((len(K), self.obs_dim))
        qa, qda = Q[:, ia], V[:, ia]
        obs[:, :na] = qa
        obs[:, na : 2 * na] = qda
        obs[:, 2 * na : 3 * na] = ref[:, :na] - qa
        obs[:, 3 * na : 4 * na] = ref[:, na : 2 * na] - qda
        obs[:, 4 * na :] = ref[:, 2 * na :]
        return obs

    def reward(self, obs: np.ndarray, U: np.ndarray, terminated: np.ndarray) -> np.ndarray:
        """Rewards (N,) by the weights (:class:`RewardWeights`).

        Args:
            obs: Observations after the period (N, obs_dim).
            U: The normalised actions of the period (N, n_a).
            terminated: Whether each episode terminated in it (N,).
        """
        w, na = self.weights, self.n_active
        e = obs[:, 2 * na : 3 * na] / w.scale
        cost = w.tracking * np.einsum("ij,ij->i", e, e)
        if w.rate:
            ed = obs[:, 3 * na : 4 * na] / w.rate_scale
            cost = cost + w.rate * np.einsum("ij,ij->i", ed, ed)
        if w.effort:
            cost = cost + w.effort * np.einsum("ij,ij->i", U, U)
        return -self.dt * cost - w.termination * terminated


def make_task(robot: object, options: dict[str, Any]) -> Task:
    """A :class:`Task` of ``robot`` and the environment's keywords, unknown ones refused.

    Args:
        robot: As :class:`Task`.
        options: The environment's other keywords.

    Raises:
        InvalidInputError: An unknown keyword (the message lists the known ones).
    """
    known = [p for p in inspect.signature(Task.__init__).parameters if p not in ("self", "robot")]
    for key in options:
        if key not in known:
            raise InvalidInputError(
                "option", key, f"unknown environment option {key!r}. Available: {', '.join(known)}"
            )
    return Task(robot, **options)


def check_flag(name: str, value: object) -> bool:
    """``value`` if it is True or False, else the library's error.

    Args:
        name: The argument's name (for the error).
        value: Its value.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidInputError(name, value, "expected True or False")
    return bool(value)


class Episode:
    """One plant's episode: its plant, why it ended, its record (its state is its batch's).

    Args:
        task: The task it runs.
        record: Keep its record (:meth:`result`).
    """

    def __init__(self, task: Task, record: bool = False) -> None:
        self.task = task
        self.record = record
        self.plant: Plant | None = None
        self.why = ""
        self.rec: dict[str, np.ndarray] = {}

    def reset(self, rng: np.random.Generator) -> None:
        """A new episode: the plant's robot (model error), its start, the record.

        Args:
            rng: The episode's random generator.
        """
        task = self.task
        robot = task.plant_robot(rng)
        if self.plant is None or self.plant.robot is not robot:
            self.plant = task.make_plant(robot)
        q0 = task.start(rng)
        self.plant.reset(q0=q0)
        self.why = ""
        if self.record:
            n, na, m = task.n + 1, task.n_active, robot.task_dim
            self.rec = {
                "t": task.table.t.copy(),
                "q_a": np.full((n, na), np.nan),
                "qd_a": np.full((n, na), np.nan),
                "X": np.full((n, m), np.nan),
                "tau": np.full((n, na), np.nan),
                "residual": np.full(n, np.nan),
            }
            self.record_state(0)

    def record_state(self, k: int) -> None:
        """Row ``k`` of the record: the plant's state now.

        Args:
            k: The period.
        """
        plant = self.plant
        assert plant is not None
        plant._pose_of = None  # its q may have changed in place (a batch's row)
        q_a, qd_a = plant.measure()
        self.rec["q_a"][k] = q_a
        self.rec["qd_a"][k] = qd_a
        self.rec["X"][k] = plant.pose()
        self.rec["residual"][k] = plant.last_residual

    def result(self, k: int, name: str = "policy") -> SimResult:
        """The episode up to period ``k`` as a :class:`planar_pm.SimResult` (rows ``0..k``).

        The last row's effort is the one held over the last period (no
        action is taken at an episode's end); the rest is as
        :func:`planar_pm.simulate` records it, so that its figures, metrics
        and replays apply.

        Args:
            k: The current period.
            name: The controller's name in the record.
        """
        if not self.record:
            raise InvalidInputError("record", self.record, "this environment records no episode")
        if not self.rec:
            raise InvalidInputError("record", self.record, "no episode yet: call reset() first")
        task, plant = self.task, self.plant
        assert plant is not None
        rows = slice(0, k + 1)
        tau = self.rec["tau"][rows].copy()
        if k > 0:
            tau[k] = tau[k - 1]
        else:
            tau[k] = 0.0
        tb = task.table
        robot = plant.robot
        meta = {
            "controller": name,
            "dt": task.dt,
            "sim_dt": task.h,
            "duration": k * task.dt,
            "X0": [float(x) for x in self.rec["X"][0]],
            "robot": robot.spec(),
            "robot_kind": robot.kind,
            "task_coordinates": list(robot.task_coordinates),
            "actuated_joints": list(robot.active_joints),
            "actuated_units": list(robot.actuated_units),
            "effort_units": list(robot.effort_units),
            "loop": "environment",
            "projections": plant.projections,
            "termination": self.why,
        }
        return SimResult(
            t=self.rec["t"][rows].copy(),
            q_a=self.rec["q_a"][rows].copy(),
            qd_a=self.rec["qd_a"][rows].copy(),
            X=self.rec["X"][rows].copy(),
            tau=tau,
            tau_applied=tau.copy(),
            q_ref=tb.q[rows].copy(),
            qd_ref=tb.qd[rows].copy(),
            qdd_ref=tb.qdd[rows].copy(),
            X_ref=tb.X[rows].copy(),
            residual=self.rec["residual"][rows].copy(),
            meta=meta,
            status="failed" if self.why else "completed",
            message=self.why,
        )


def _python_period(plant: Plant, tau: np.ndarray, start: int, task: Task) -> str:
    """The rest of a period by :meth:`planar_pm.Plant.step`, from step ``start``.

    Returns:
        Why the plant failed, or "".
    """
    try:
        for _ in range(start, task.sub):
            plant.step(tau, task.h)
    except SimulationError as exc:
        return str(exc)
    return ""


class Batch:
    """N episodes stepped together: the vector environment's, or the single one's (N = 1).

    Their state lives in arrays (:attr:`Q`, :attr:`V`, :attr:`T`, :attr:`K`,
    the margins and residuals) that the compiled step writes in place; each
    plant's ``q`` and ``v`` are rows of :attr:`Q` and :attr:`V` (views), its
    other fields are brought up to date by :meth:`sync`. A period of all of
    them is one call of the compiled core (``step_plants``) and numpy over
    the batch: Python touches a plant only where the compiled step does not
    do the work (a plant that failed, a projection of the robot's own, a
    plant without the compiled step: a disturbance of one's own, the Python
    path), and for the records.

    Args:
        task: The task every episode runs.
        n: How many episodes.
        record: Keep each episode's record.
    """

    def __init__(self, task: Task, n: int, record: bool = False) -> None:
        self.task = task
        self.n = n
        self.episodes = [Episode(task, record) for _ in range(n)]
        self.record = record
        robot = task.robot
        #: Configurations (n, nq), Pinocchio order; row i is plant i's ``q``.
        self.Q = np.zeros((n, robot.nq))
        #: Velocities (n, nv); row i is plant i's ``v``.
        self.V = np.zeros((n, robot.nv))
        #: Times (n,) [s].
        self.T = np.zeros(n)
        #: Periods (n,).
        self.K = np.zeros(n, dtype=np.int64)
        #: The smaller singularity margin after the last period (n,).
        self.margin = np.full(n, np.nan)
        #: The loop-closure residual after the last period (n,) [m].
        self.residual = np.zeros(n)
        self.projections = np.zeros(n, dtype=np.int64)
        #: Whether each episode is over (or has not started).
        self.ended = np.ones(n, dtype=bool)
        self.tau = np.zeros((n, task.n_active))
        #: Threads of the compiled step, 0 for every core.
        self.threads = 1
        self._steppers: list[Any] | None | bool = None  # None: not looked up; False: not all
        self._out: dict[int, tuple[np.ndarray, ...]] = {}
        self._all = np.arange(n)

    def _own(self, i: int) -> Plant:
        """Plant ``i`` with its ``q`` and ``v`` made rows of the batch's arrays again."""
        p = self.episodes[i].plant
        assert p is not None
        self.Q[i], self.V[i] = p.q, p.v
        p.q, p.v = self.Q[i], self.V[i]
        self.T[i] = p.t
        self.residual[i] = p.last_residual
        self.projections[i] = p.projections
        return p

    def reset(self, i: int, rng: np.random.Generator) -> None:
        """A new episode of env ``i`` (:meth:`Episode.reset`).

        Args:
            i: The env.
            rng: Its random generator.
        """
        ep = self.episodes[i]
        old = ep.plant
        ep.reset(rng)
        if ep.plant is not old:
            self._steppers = None
        p = self._own(i)
        self.K[i] = 0
        self.margin[i] = _margin(p.robot, p.q, p._rdata)
        self.ended[i] = False
        self.tau[i] = 0.0

    def sync(self, i: int) -> Plant:
        """Plant ``i`` with every field up to date (its time, residual, projections).

        Args:
            i: The env.
        """
        p = self.episodes[i].plant
        if p is None:
            raise SimulationError("call reset() first")
        p.t = float(self.T[i])
        p.last_residual = float(self.residual[i])
        p.projections = int(self.projections[i])
        p.last_applied = self.tau[i].copy()
        p._pose_of = None
        return p

    def _compiled_steps(self) -> list[Any] | None:
        if self._steppers is None:
            found = [ep.plant._fast_stepper() for ep in self.episodes]  # type: ignore[union-attr]
            self._steppers = found if all(s is not None for s in found) else False
        return self._steppers if isinstance(self._steppers, list) else None

    def step(self, TAU: np.ndarray, rows: np.ndarray | None = None) -> dict[int, str]:
        """One control period of every episode (or of ``rows``) with ``TAU`` held.

        An episode terminates when its plant fails (a non-finite state, the
        chain came apart), a coordinate leaves its URDF range, or its smaller
        singularity margin falls below the task's ``margin``.

        Args:
            TAU: Efforts (len(rows), n_a) [N m or N], after the limits.
            rows: The episodes to step (default: all).

        Returns:
            Why each episode that terminated did, by its index.
        """
        task = self.task
        full = rows is None
        idx = self._all if rows is None else np.asarray(rows, dtype=np.int64)
        m = len(idx)
        why: dict[int, str] = {}
        TAU = np.ascontiguousarray(TAU, dtype=float)
        steppers = self._compiled_steps()
        if steppers is not None:
            if full:
                Q, V, T, chosen = self.Q, self.V, self.T, steppers
            else:
                Q, V, T = self.Q[idx], self.V[idx], self.T[idx]
                chosen = [steppers[i] for i in idx]
            out = self._out.get(m)
            if out is None:
                out = self._out[m] = (
                    np.zeros(m, dtype=np.int32),
                    np.zeros(m),
                    np.zeros(m, dtype=np.int32),
                    np.zeros(m, dtype=np.int32),
                    np.zeros((m, 2)),
                )
            p0 = self.episodes[0].plant
            assert p0 is not None
            status, res, proj, done, marg = compiled.step_plants(
                chosen,
                Q,
                V,
                TAU,
                T,
                task.h,
                task.sub,
                (p0.project_tol, p0.residual_tol),
                self.threads,
                out,
            )
            if full:
                self.residual[:] = res
                self.projections += proj
            else:
                self.Q[idx], self.V[idx], self.T[idx] = Q, V, T
                self.residual[idx] = res
                self.projections[idx] += proj
            margins = marg.min(axis=1)
            for jj in (
                np.flatnonzero(status).tolist() if status.any() else ()
            ):  # the plants the compiled step left
                j, i, code = jj, int(idx[jj]), int(status[jj])
                p = self.sync(i)
                if code == 1:
                    why[i] = f"non-finite plant state at t = {p.t + task.h:.6g} s"
                elif code == 2:
                    why[i] = (
                        f"loop-closure residual {res[j]:.3g} m exceeds {p.residual_tol:.3g} m "
                        f"at t = {p.t:.6g} s"
                    )
                else:  # 3: the plant's own projection (Python), then the rest of the period
                    try:
                        p._project()
                        p.projections += 1
                        p.last_residual = r = p.residual()
                        if r > p.residual_tol:
                            raise SimulationError(
                                f"loop-closure residual {r:.3g} m exceeds {p.residual_tol:.3g} m "
                                f"at t = {p.t:.6g} s",
                                t=p.t,
                            )
                        text = _python_period(p, TAU[j], int(done[j]), task)
                    except SimulationError as exc:
                        text = str(exc)
                    if text:
                        why[i] = text
                    margins[j] = np.nan
                    self._own(i)
        else:  # each plant's own step (the reference)
            margins = np.full(m, np.nan)
            for j, i in enumerate(idx.tolist()):
                p = self.sync(i)
                text = _python_period(p, TAU[j], 0, task)
                if text:
                    why[i] = text
                self._own(i)
        missing = np.isnan(margins)
        for j in np.flatnonzero(missing).tolist() if missing.any() else ():  # none compiled
            i = int(idx[j])
            if i not in why:
                pl = self.episodes[i].plant
                assert pl is not None
                margins[j] = _margin(pl.robot, self.Q[i], pl._rdata)
        if full:
            self.tau[:] = TAU
            self.margin[:] = margins
            self.K += 1
        else:
            self.tau[idx] = TAU
            self.margin[idx] = margins
            self.K[idx] += 1
        for j, text in task.outside_limits(self.Q if full else self.Q[idx]).items():
            why.setdefault(int(idx[j]), text)
        low = margins < task.margin
        for j in np.flatnonzero(low).tolist() if low.any() else ():
            why.setdefault(
                int(idx[j]), f"singularity margin {margins[j]:.3g} below {task.margin:.3g}"
            )
        ended = (self.K if full else self.K[idx]) >= task.n
        for i, text in why.items():
            self.episodes[i].why = text
        if why:
            ended[np.isin(idx, list(why))] = True
        self.ended[idx] = ended
        if self.record:
            for j, i in enumerate(idx.tolist()):
                ep = self.episodes[i]
                k = int(self.K[i])
                ep.rec["tau"][k - 1] = TAU[j]
                self.sync(i)
                ep.record_state(k)
        return why


def actions_to_efforts(
    task: Task, actions: object, n: int, single: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Normalised actions (N, n_a) clipped to ``[-1, 1]``, and their efforts [N m or N].

    Args:
        task: The task (its torque limits).
        actions: The actions, (N, n_a), or (n_a,) with ``single``.
        n: N.
        single: One environment's action, shape (n_a,) (then N = 1).

    Raises:
        InvalidInputError: Another shape, or values that are not finite.
    """
    shape = (task.n_active,) if single else (n, task.n_active)
    try:
        U = np.array(actions, dtype=float)
    except (TypeError, ValueError):
        U = None
    if U is None or U.shape != shape:
        raise InvalidInputError("action", actions, f"expected shape {shape}, values in [-1, 1]")
    U = U.reshape(n, task.n_active)
    if not np.isfinite(U).all():
        raise InvalidInputError("action", actions, "not finite")
    U = np.clip(U, -1.0, 1.0)
    return U, U * task.torque_limit
