"""The Gymnasium environments: a step's cost, one env and N at once, against the references.

Run: ``python benchmarks/bench_envs.py [--envs 1 8 64] [--steps 300] [--repeat 5]``
(needs the ``gym`` extra). For the 3-RRR tracking task (1 ms periods, zero
actions from the reference's start), side by side in one process and
interleaved (each repeat runs every case once; medians):

* the unit: one bare ``pin.constraintDynamics`` call from Python;
* :class:`planar_pm.envs.tracking.TrackingEnv`'s ``step`` (with and without the
  episode's record);
* per env and step, for each ``--envs`` N: :class:`planar_pm.envs.vector.TrackingVectorEnv`
  (every plant in one C++ call, on 1 and 2 threads), against a Python loop
  over N single environments and gymnasium's ``SyncVectorEnv`` of them (the
  vector environment gymnasium builds by itself).

Prints a markdown table and writes ``results/envs.json``. Nothing is
asserted about the times.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402
import planar_pm.envs as E  # noqa: E402

KW = {"torque_limit": 20.0, "duration": 60.0}


def unit(robot: pp.ParallelRobot, steps: int) -> float:
    """One pin.constraintDynamics call from Python at the start [us], mean of ``steps``."""
    cd = pp.ConstrainedDynamics(robot)
    q = robot.start_configuration(robot.defaults.start)
    v, tau = np.zeros(robot.nv), np.zeros(robot.nv)
    t0 = time.perf_counter()
    for _ in range(steps):
        pin.constraintDynamics(cd.model, cd.data, q, v, tau, cd.models, cd.datas, cd.prox)
    return 1e6 * (time.perf_counter() - t0) / steps


def per_step(env, action, steps: int) -> float:
    """Mean time of one ``env.step(action)`` [us] over ``steps`` (reset first)."""
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(action)
    return 1e6 * (time.perf_counter() - t0) / steps


def main(argv: list[str] | None = None) -> int:
    """Measure and print; write ``results/envs.json``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, nargs="+", default=[1, 8, 64])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    import gymnasium as gym

    print_hot_path()
    robot = pp.load_robot("3-RRR")
    cases: dict[str, object] = {}
    single = E.TrackingEnv(robot, **KW)
    bare = E.TrackingEnv(robot, record=False, **KW)
    for n in args.envs:
        a = np.zeros((n, robot.n_active))
        for threads in (1, 2):
            ven = E.TrackingVectorEnv(n, robot, threads=threads, **KW)
            cases[f"vector N={n} threads={threads}"] = (ven, a, n)
        loop = [E.TrackingEnv(robot, record=False, **KW) for _ in range(n)]
        cases[f"loop over N={n} single envs"] = (loop, a, n)
        sync = gym.vector.SyncVectorEnv(
            [lambda: E.TrackingEnv(robot, record=False, **KW) for _ in range(n)]
        )
        cases[f"SyncVectorEnv N={n}"] = (sync, a, n)
    times: dict[str, list[float]] = {"unit": [], "single env": [], "single env, no record": []}
    times.update({k: [] for k in cases})
    zero = np.zeros(robot.n_active)
    for _ in range(args.repeat):
        times["unit"].append(unit(robot, args.steps))
        times["single env"].append(per_step(single, zero, args.steps))
        times["single env, no record"].append(per_step(bare, zero, args.steps))
        for name, (env, a, n) in cases.items():
            if isinstance(env, list):
                for e in env:
                    e.reset(seed=0)
                t0 = time.perf_counter()
                for _ in range(args.steps):
                    for e, ai in zip(env, a):
                        e.step(ai)
                us = 1e6 * (time.perf_counter() - t0) / args.steps
            else:
                us = per_step(env, a, args.steps)
            times[name].append(us / n)
    med = {k: statistics.median(v) for k, v in times.items()}
    u = med["unit"]
    rows = [[k, f"{v:.1f}", f"{v / u:.2f}"] for k, v in med.items()]
    print(markdown_table(["case (per env and 1 ms step)", "us", "x unit"], rows))
    path = write_json(
        "envs",
        {"machine": machine(), "args": vars(args), "us_per_env_step": med, "unit_us": u},
    )
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
