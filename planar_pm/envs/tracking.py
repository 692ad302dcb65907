"""The tracking environment: one closed-chain plant following a reference path."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from planar_pm.envs.task import (
    Batch,
    RewardWeights,
    actions_to_efforts,
    check_flag,
    make_task,
)
from planar_pm.errors import InvalidInputError, SimulationError
from planar_pm.robots import DEFAULT_KIND
from planar_pm.sim.simulation import SimResult

__all__ = ["TrackingEnv"]


class TrackingEnv(gym.Env[np.ndarray, np.ndarray]):
    """Track a reference path with any robot of the core: a ``gymnasium.Env``.

    The plant is :class:`planar_pm.Plant` (the closed chain, its loops exact to
    the plant's tolerance, friction and disturbance as given); one step is one
    control period ``dt`` with the effort held (zero-order hold), as
    :func:`planar_pm.simulate` runs a controller.

    * **Observation** (a float64 ``Box``, unbounded): ``q_a, qd_a, e, ed`` at
      the current period (``e = q_ref - q_a``, eq. 31; ``ed`` its rate), then
      ``q_ref, qd_ref`` at each ``lookahead`` period ahead (clamped at the
      episode's end); :attr:`layout` names the slices.
    * **Action** (``Box(-1, 1, (n_a,))``): the effort over its limit, ``tau_a
      = u * torque_limit``; values outside are clipped.
    * **Reward**: ``-(tracking error + effort)`` per period with
      :class:`planar_pm.envs.task.RewardWeights`.
    * **Termination**: the smaller singularity margin (parallel ``G_u``, serial
      ``[G; J_X]``, :meth:`planar_pm.ParallelRobot.singularity_margins`)
      below ``margin``, a coordinate outside its URDF position range, or the
      plant failed (a non-finite state, the chain came apart);
      **truncation** at ``duration`` (``round(duration / dt)`` periods).
      ``info["margin"]`` after a step is the compiled screen's: exact up to
      ``margin (1 + 1e-6)``, that bound above it.
    * **Reset**: ``seed`` seeds the episode's randomness: the plant's model error
      (``model_error``: each body's inertias scaled by a factor in ``[1 - r, 1 +
      r]``) and its start (``start_noise``: the reference's start pose moved
      by up to so much per task coordinate).

    Args:
        robot: A robot, a kind's name (``"3-RRR"``, ``"3-RPR"``, ``"five-bar"``)
            or a URDF path (with ``loops``).
        loops: The loop file of a URDF path.
        reference: The task path (any trajectory :func:`planar_pm.simulate`
            takes); default the kind's demo path.
        duration: Episode length [s] (truncation).
        dt: Control period [s] (one step).
        sim_dt: The plant's RK4 step [s], dividing ``dt`` (default ``dt``).
        lookahead: Periods ahead whose reference the observation shows.
        weights: The reward's weights.
        torque_limit: The efforts at ``|u| = 1`` [N m or N]: a number or one
            per actuated joint, ``"urdf"`` for the URDF's effort limits, or
            ``None`` (default) for three times the largest effort the
            reference needs per joint (the nominal model's inverse dynamics
            along it plus the friction; at least a tenth of the largest).
        friction: The plant's friction: ``"kind"`` (the kind's defaults),
            ``None``, ``(coulomb, viscous[, smoothing])``, or
            :class:`planar_pm.Friction` laws (one, or one per actuated joint).
        disturbance: The plant's disturbance ``d_a(t)``, or ``None``.
        model_error: Relative spread of the plant's inertias per episode, in
            ``[0, 1)``.
        start_noise: Spread of the start pose per task coordinate [m, rad].
        margin: Singularity margin below which an episode terminates (the
            reference's start must clear it).
        modes: Working mode of the reference (the plant starts in it).
        plant_options: Further :class:`planar_pm.Plant` arguments
            (``baumgarte``, ``project_tol``, ``residual_tol``, ``engine``).
        render_mode: ``None`` or ``"rgb_array"`` (:func:`planar_pm.viz.sketch.robot_image`).
        record: Keep the episode's record (:meth:`result`).

    Raises:
        ReferencePathError: The reference leaves the workspace.
        InvalidInputError: A bad or unknown argument.
        InvalidParametersError: A bad value (a margin the start does not
            clear, a torque limit <= 0).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(
        self,
        robot: object = DEFAULT_KIND,
        *,
        render_mode: str | None = None,
        record: bool = True,
        **options: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidInputError("render_mode", render_mode, 'expected None or "rgb_array"')
        self.render_mode = render_mode
        self.task = make_task(robot, options)
        task = self.task
        # a frame per step plays in real time (gymnasium's RecordVideo reads this)
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / task.dt))}
        self.observation_space = spaces.Box(-np.inf, np.inf, (task.obs_dim,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (task.n_active,), np.float64)
        self._batch = Batch(task, 1, record=check_flag("record", record))

    @property
    def layout(self) -> dict[str, slice]:
        """The observation's parts by name (``"q_a"``, ``"e"``, ``"q_ref[+10]"``...): slices."""
        return dict(self.task.layout)

    @property
    def robot(self) -> Any:
        """The nominal robot (the reference's, a controller's model)."""
        return self.task.robot

    @property
    def plant(self) -> Any:
        """The current episode's :class:`planar_pm.Plant` (``None`` before the first reset)."""
        if self._batch.episodes[0].plant is None:
            return None
        return self._batch.sync(0)

    @property
    def reference(self) -> Any:
        """The reference on the periods' grid, a :class:`planar_pm.ReferenceTable`."""
        return self.task.table

    @property
    def period(self) -> int:
        """The current period ``k`` (the observation is at ``t = k dt``)."""
        return int(self._batch.K[0])

    def _info(self) -> dict[str, Any]:
        b = self._batch
        k = int(b.K[0])
        info: dict[str, Any] = {
            "t": k * self.task.dt,
            "k": k,
            "margin": float(b.margin[0]),
            "residual": float(b.residual[0]),
        }
        why = b.episodes[0].why
        if why:
            info["termination"] = why
        return info

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode (see the class docstring).

        Args:
            seed: Seeds the episode's randomness (gymnasium's ``np_random``).
            options: None taken (anything else raises).
        """
        super().reset(seed=seed)
        if options:
            raise InvalidInputError("options", options, "this environment takes no reset options")
        b = self._batch
        b.reset(0, self.np_random)
        return self.task.observe(b.Q, b.V, b.K)[0], self._info()

    def step(self, action: object) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control period with ``action`` held (see the class docstring).

        Args:
            action: Normalised efforts (n_a,), clipped to ``[-1, 1]``.

        Raises:
            InvalidInputError: A bad action.
            SimulationError: A step after the episode ended (reset first).
        """
        b = self._batch
        if b.ended[0]:
            raise SimulationError("the episode has ended (or not started): call reset()")
        U, tau = actions_to_efforts(self.task, action, 1, single=True)
        why = b.step(tau)
        terminated = np.array([bool(why)])
        obs = self.task.observe(b.Q, b.V, b.K)[0]
        reward = float(self.task.reward(obs[None, :], U, terminated)[0])
        truncated = not why and int(b.K[0]) >= self.task.n
        return obs, reward, bool(why), bool(truncated), self._info()

    def result(self, name: str = "policy") -> SimResult:
        """The episode so far as a :class:`planar_pm.SimResult` (figures, metrics, replays).

        Args:
            name: The controller's name in the record.
        """
        return self._batch.episodes[0].result(int(self._batch.K[0]), name)

    def render(self) -> np.ndarray | None:
        """The plant drawn in its plane with the path and the target (``"rgb_array"``)."""
        if self.render_mode is None:
            return None
        from planar_pm.viz.sketch import robot_image

        plant = self.plant
        if plant is None:
            raise SimulationError("nothing to render before reset()")
        tb = self.task.table
        k = min(self.period, self.task.n)
        return robot_image(
            plant.robot,
            plant.q,
            path=tb.X,
            target=tb.X[k],
            title=f"{plant.robot.name}  t = {k * self.task.dt:.3f} s",
        )


#: For the docs: the reward's weights class is part of this module's interface.
_ = RewardWeights
