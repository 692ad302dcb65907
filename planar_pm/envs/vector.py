"""N tracking plants stepped at once in the compiled core: a ``gymnasium.vector.VectorEnv``."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from planar_pm.envs.task import Batch, actions_to_efforts, check_flag, make_task
from planar_pm.errors import InvalidInputError, SimulationError
from planar_pm.robots import DEFAULT_KIND

__all__ = ["TrackingVectorEnv"]


class TrackingVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`planar_pm.envs.tracking.TrackingEnv`, one C++ call per step.

    Every plant advances by one control period in one call of the compiled
    core (``step_plants``: the plants' RK4 steps, projections and
    singularity margins on ``threads`` threads, the GIL released), without
    Python per plant; the observations and rewards are numpy over the
    batch. Env ``i`` computes exactly what a :class:`planar_pm.envs.tracking.TrackingEnv`
    with the same arguments computes after ``reset(seed=seed + i)``
    (gymnasium's seeding of vector environments), and the tests hold them
    equal. Without the compiled core (or with a plant it does not take: a
    disturbance of one's own) each plant takes its own
    :meth:`planar_pm.Plant.step`, the same run to rounding (1e-10 tested).

    Autoreset is gymnasium's ``NEXT_STEP`` mode: the step after an env's
    episode ended resets that env (its action ignored, reward 0).

    Args:
        num_envs: How many plants.
        robot: As :class:`planar_pm.envs.tracking.TrackingEnv`.
        threads: Threads for the plants' steps (0: every core; 1 by default,
            since a period of a few plants costs less than starting threads).
        render_mode: ``None`` or ``"rgb_array"`` (a tuple of frames).
        record: Keep each env's episode record (:meth:`result`).
        options: Every other argument of :class:`planar_pm.envs.tracking.TrackingEnv`,
            the same for every env.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 8,
        robot: object = DEFAULT_KIND,
        *,
        threads: int = 1,
        render_mode: str | None = None,
        record: bool = False,
        **options: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise InvalidInputError("num_envs", num_envs, "expected a whole number >= 1")
        if num_envs < 1:
            raise InvalidInputError("num_envs", num_envs, "expected a whole number >= 1")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidInputError("render_mode", render_mode, 'expected None or "rgb_array"')
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 0:
            raise InvalidInputError(
                "threads", threads, "expected a whole number >= 0 (0: every core)"
            )
        self.render_mode = render_mode
        self.num_envs = int(num_envs)
        self.threads = int(threads)
        self.task = make_task(robot, options)
        task = self.task
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / task.dt))}
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (task.obs_dim,), np.float64)
        self.single_action_space = spaces.Box(-1.0, 1.0, (task.n_active,), np.float64)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._batch = Batch(task, self.num_envs, record=check_flag("record", record))
        self._batch.threads = self.threads
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    @property
    def layout(self) -> dict[str, slice]:
        """The observation's parts by name, as the single env's (slices)."""
        return dict(self.task.layout)

    @property
    def robot(self) -> Any:
        """The nominal robot (the reference's, a controller's model)."""
        return self.task.robot

    @property
    def reference(self) -> Any:
        """The reference on the periods' grid, a :class:`planar_pm.ReferenceTable`."""
        return self.task.table

    @property
    def periods(self) -> np.ndarray:
        """Each env's current period ``k`` (num_envs,)."""
        return self._batch.K.copy()

    def result(self, i: int, name: str = "policy") -> Any:
        """Env ``i``'s episode so far as a :class:`planar_pm.SimResult` (with ``record=True``).

        After an episode ends, its record stays until the env's autoreset
        (the next step).

        Args:
            i: The env's index.
            name: The controller's name in the record.
        """
        if (
            isinstance(i, bool)
            or not isinstance(i, (int, np.integer))
            or not 0 <= i < self.num_envs
        ):
            raise InvalidInputError("i", i, f"expected an env index in [0, {self.num_envs})")
        return self._batch.episodes[int(i)].result(int(self._batch.K[i]), name)

    @property
    def plants(self) -> list[Any]:
        """The current episodes' :class:`planar_pm.Plant` objects, one per env (up to date)."""
        b = self._batch
        return [b.sync(i) if ep.plant is not None else None for i, ep in enumerate(b.episodes)]

    def _infos(self, why: dict[int, str] | None = None) -> dict[str, Any]:
        b = self._batch
        everywhere = np.ones(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {
            "t": b.K * self.task.dt,
            "_t": everywhere,
            "k": b.K.copy(),
            "_k": everywhere.copy(),
            "margin": b.margin.copy(),
            "_margin": everywhere.copy(),
            "residual": b.residual.copy(),
            "_residual": everywhere.copy(),
        }
        if why:
            text = np.full(self.num_envs, "", dtype=object)
            for i, w in why.items():
                text[i] = w
            infos["termination"] = text
            infos["_termination"] = text != ""
        return infos

    def _reset_env(self, i: int) -> None:
        rng = self._rngs[i]
        if rng is None:
            rng, _ = seeding.np_random(None)
            self._rngs[i] = rng
        self._batch.reset(i, rng)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every env.

        Args:
            seed: An int (env ``i`` gets ``seed + i``), one per env, or ``None``.
            options: None taken (anything else raises).
        """
        if options:
            raise InvalidInputError("options", options, "this environment takes no reset options")
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, (list, tuple)) and len(seed) == n:
            seeds = list(seed)
        else:
            raise InvalidInputError("seed", seed, f"expected an int, None or {n} of them")
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
            self._batch.reset(i, self._rngs[i])  # type: ignore[arg-type]
        self._autoreset[:] = False
        b = self._batch
        return self.task.observe(b.Q, b.V, b.K), self._infos()

    def step(
        self, actions: object
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control period of every env (autoreset ``NEXT_STEP``).

        Args:
            actions: Normalised efforts (num_envs, n_a), clipped to ``[-1, 1]``.

        Raises:
            InvalidInputError: Actions of another shape, or not finite.
            SimulationError: A step before the first reset.
        """
        b = self._batch
        if b.episodes[0].plant is None:
            raise SimulationError("call reset() before step()")
        n = self.num_envs
        U, tau = actions_to_efforts(self.task, actions, n)
        resetting = self._autoreset
        if resetting.any():
            live = np.flatnonzero(~resetting)
            for i in np.flatnonzero(resetting):
                self._reset_env(int(i))
            why = b.step(tau[live], live) if live.size else {}
        else:
            why = b.step(tau)
        terminated = np.zeros(n, dtype=bool)
        if why:
            terminated[list(why)] = True
        obs = self.task.observe(b.Q, b.V, b.K)
        rewards = self.task.reward(obs, U, terminated)
        rewards[resetting] = 0.0
        truncated = ~terminated & ~resetting & (b.K >= self.task.n)
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, self._infos(why)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """Every env's frame (``"rgb_array"``).

        As :meth:`planar_pm.envs.tracking.TrackingEnv.render`.

        Returns:
            One image per env, or ``None`` without a render mode.
        """
        if self.render_mode is None:
            return None
        from planar_pm.viz.sketch import robot_image

        tb = self.task.table
        frames = []
        for i, plant in enumerate(self.plants):
            if plant is None:
                raise SimulationError("nothing to render before reset()")
            k = min(int(self._batch.K[i]), self.task.n)
            title = f"{plant.robot.name}  t = {k * self.task.dt:.3f} s"
            frames.append(robot_image(plant.robot, plant.q, path=tb.X, target=tb.X[k], title=title))
        return tuple(frames)
