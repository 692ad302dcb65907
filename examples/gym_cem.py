"""Reinforcement-learning style: the 3-RRR as a Gymnasium environment, CTC's gains found by CEM.

Run: ``python examples/gym_cem.py`` (from any folder; writes
``cem_learning_curve.png`` there; needs the ``gym`` extra, part of ``make
install``). Three steps:

* the environment (``planar_pm/Tracking-3RRR-v0``): its spaces, and one
  episode of the library's CTC driven through it, which is the run
  :func:`planar_pm.simulate` makes;
* a cross-entropy-method search (numpy, seeded) over CTC's gains ``(Kp,
  Kv)``: each generation is one episode per candidate, all of them at once
  in the vector environment (every plant stepped in one call of the
  compiled core), on plants whose inertias are off by up to 20 % (the same
  draw for every candidate of a generation, a new one each generation);
* the gains found, run once through :func:`planar_pm.simulate` beside the
  kind's default gains.

The policy is eq. 60 itself on a batch: ``tau = ID(q, qd_a, qdd_ref + Kv ed +
Kp e)`` with the nominal model's inverse dynamics of every env at once
(:meth:`planar_pm.ParallelRobot.inverse_dynamics_batch`).
"""

# [env]
import os

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import planar_pm as pp
import planar_pm.envs  # registers planar_pm/Tracking-*-v0

quick = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
LIMIT = 20.0  # [N m] the effort at |action| = 1
env = gym.make("planar_pm/Tracking-3RRR-v0", duration=0.5, torque_limit=LIMIT)
print("observation", env.observation_space.shape, "action", env.action_space)
print("layout", {k: (s.start, s.stop) for k, s in env.unwrapped.layout.items()})
# [/env]

# [ctc]
robot = env.unwrapped.robot
ctc = pp.CTC(robot)
obs, info = env.reset(seed=0)
ctc.reset()
ctc.initialize(env.unwrapped.plant.q)
lay, ref = env.unwrapped.layout, env.unwrapped.reference
ret, done, k = 0.0, False, 0
while not done:
    tau = ctc.step(k * 1e-3, obs[lay["q_a"]], obs[lay["qd_a"]], ref.sample(k))
    obs, r, terminated, truncated, info = env.step(tau / LIMIT)
    ret, k, done = ret + r, k + 1, terminated or truncated
episode = env.unwrapped.result("CTC")  # a SimResult, as simulate's
print(f"CTC episode: return {ret:.4f}, final |e| {np.abs(episode.e[-1]).max():.2e} rad")
# [/ctc]

# [cem]
N = 4 if quick else 16  # candidates per generation = envs
generations = 2 if quick else 20
duration = 0.1 if quick else 0.5
venv = pp.envs.TrackingVectorEnv(
    N, "3-RRR", duration=duration, torque_limit=LIMIT, model_error=0.2, start_noise=0.005
)
task = venv.task


def episode_returns(gains: np.ndarray, seed: int) -> np.ndarray:
    """One episode per row of ``gains`` (N, 2) = (Kp, Kv): the returns (N,)."""
    obs, info = venv.reset(seed=[seed] * N)  # the same plant for every candidate
    Kp, Kv = gains[:, :1], gains[:, 1:]
    total, alive = np.zeros(N), np.ones(N, dtype=bool)
    while alive.any():
        Q = np.array([p.q for p in venv.plants])
        e, ed = obs[:, lay["e"]], obs[:, lay["ed"]]
        u = task.table.qdd[info["k"]] + Kv * ed + Kp * e  # eq. 60's outer loop
        tau = robot.inverse_dynamics_batch(Q, obs[:, lay["qd_a"]], u, tol=None)
        obs, r, term, trunc, info = venv.step(tau / LIMIT)
        total += np.where(alive, r, 0.0)
        alive &= ~(term | trunc)
    return total


rng = np.random.default_rng(2026)
mean, std = np.log([10.0, 2.0]), np.array([1.0, 1.0])  # log-gains: a poor first guess
curve, best = [], []
for g in range(generations):
    logs = mean + std * rng.standard_normal((N, 2))
    R = episode_returns(np.exp(logs), seed=1000 + g)
    elite = logs[np.argsort(R)[-max(2, N // 4) :]]
    mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05
    curve.append(R.mean())
    best.append(np.sort(R)[-max(2, N // 4) :].mean())
    print(f"generation {g:2d}: mean return {R.mean():9.4f}, gains {np.exp(mean).round(1)}")
Kp, Kv = np.exp(mean)
# [/cem]

# [plot]
fig, ax = plt.subplots(figsize=(6, 3.5))
episodes = N * (1 + np.arange(len(curve)))
ax.plot(episodes, curve, "o-", label="mean of the generation")
ax.plot(episodes, best, "s--", label="mean of its elite")
ax.set_xlabel("episodes")
ax.set_ylabel("return")
ax.set_yscale("symlog", linthresh=0.01)
ax.legend()
ax.set_title(f"CEM over CTC's gains: Kp = {Kp:.1f}, Kv = {Kv:.1f}")
fig.tight_layout()
fig.savefig("cem_learning_curve.png", dpi=120)
print("wrote cem_learning_curve.png")
# [/plot]

# [check]
d = robot.defaults
for name, ctl in (("default gains", pp.CTC(robot)), ("CEM's gains", pp.CTC(robot, Kp, Kv))):
    run = pp.simulate(pp.Plant(robot, friction=pp.Friction(*d.friction)), ctl, d.demo, duration)
    rms = np.sqrt(np.mean(run.e**2, axis=0))
    print(f"simulate, {name} (Kp {ctl.Kp[0]:.1f}, Kv {ctl.Kv[0]:.1f}): RMS e {rms.round(6)} rad")
# [/check]
