"""Which path runs, and what the compiled core buys: a few calls timed both ways.

Run: ``python examples/performance.py`` (from any folder; it writes no file).
Medians of repeated calls (``timeit``), side by side in one process: the
compiled core, the Python path (the reference) on a ``RobotData`` of its
own, and ``pin.constraintDynamics`` of the same closed chain as the unit.
It prints times and ratios and asserts nothing: the machine may be busy.
With ``PLANAR_PM_EXAMPLES_QUICK=1`` it runs fewer repeats, smaller batches
and a shorter simulation.
"""

# [setup]
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import timeit

import numpy as np

import planar_pm as pp
from planar_pm.core import compiled

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
REPEAT = 5 if QUICK else 15


def median_time(call, number: int) -> float:
    """The median over ``REPEAT`` rounds of ``number`` calls, per call [s]."""
    return statistics.median(timeit.repeat(call, number=number, repeat=REPEAT)) / number


# [/setup]


# [which]
print("hot path:", compiled.describe())  # what `planar-pm info` prints as "hot path"
print("BACKEND =", compiled.BACKEND, "| REASON =", compiled.REASON or "-")
# [/which]

# [calls]
print(f"\n{'call':<22} {'kind':<9} {'compiled':>9} {'Python':>9} {'ratio':>6} {'/ pin':>6}")
for kind in ("3-RRR", "3-RPR", "five-bar"):
    robot = pp.load_robot(kind)
    X = np.asarray(robot.defaults.start, dtype=float)  # the demo's start pose
    q = robot.full_configuration(robot.inverse_kinematics(X), guess=X)  # Pinocchio order
    n = robot.n_active
    q_a = q[robot.active_index] + 1e-4  # a control period later: q_guess = q is near
    qd_a, qdd_a = np.full(n, 0.1), np.full(n, 1.0)
    fast = robot.create_data()  # the compiled core (when built)
    slow = robot.create_data()
    slow.compiled = False  # this RobotData takes the Python path, the reference
    # the unit: pin.constraintDynamics of the same closed chain at an assembled state
    pin_dyn = pp.ConstrainedDynamics(robot)
    v = robot.state_at(q, qd_a).v
    unit = median_time(lambda: pin_dyn(q, v, np.zeros(robot.nv)), 200)
    tau = robot.inverse_dynamics(q_a, qd_a, qdd_a, q_guess=q, data=fast)
    ref = robot.inverse_dynamics(q_a, qd_a, qdd_a, q_guess=q, data=slow)
    gap = float(np.abs(tau - ref).max() / np.abs(ref).max())  # the same numbers both ways
    calls = {
        "inverse_dynamics": lambda d: robot.inverse_dynamics(q_a, qd_a, qdd_a, q_guess=q, data=d),
        "forward_dynamics": lambda d: robot.forward_dynamics(q_a, qd_a, tau, q_guess=q, data=d),
    }
    for name, call in calls.items():
        t_fast = median_time(lambda: call(fast), 200)
        t_slow = median_time(lambda: call(slow), 20)
        print(
            f"{name:<22} {kind:<9} {1e6 * t_fast:7.1f}us {1e6 * t_slow:7.1f}us "
            f"{t_slow / t_fast:5.1f}x {t_fast / unit:5.1f}x"
        )
    print(f"{'':<22} {kind:<9} tau_a: the two paths differ by {gap:.0e} relative")
print("ratio: Python / compiled; / pin: compiled / pin.constraintDynamics of the same chain")
# [/calls]

# [batch]
robot = pp.load_robot("3-RRR")
rng = np.random.default_rng(0)
start = np.asarray(robot.defaults.start, dtype=float)
poses = start + rng.uniform(-0.03, 0.03, (100, 3)) * [1.0, 1.0, 2.0]  # [m, m, rad] about it
states = np.array([robot.full_configuration(robot.inverse_kinematics(X), guess=X) for X in poses])
N = 2_000 if QUICK else 50_000
Q = np.tile(states, (N // len(states), 1))  # (N, nq): assembled, Pinocchio order
QD = rng.uniform(-0.5, 0.5, (N, robot.n_active))
QDD = rng.uniform(-2.0, 2.0, (N, robot.n_active))
one = median_time(lambda: robot.inverse_dynamics_batch(Q, QD, QDD, threads=1), 1)
every = median_time(lambda: robot.inverse_dynamics_batch(Q, QD, QDD), 1)  # one per core
slow = robot.create_data()
slow.compiled = False
k = 200  # the Python path builds a State per row: time a few rows
t_py = median_time(lambda: robot.inverse_dynamics_batch(Q[:k], QD[:k], QDD[:k], data=slow), 1)
cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
print(f"\ninverse_dynamics_batch, {N} states of the 3-RRR (closure checked on every row):")
print(f"  compiled, 1 thread:     {N / one:11,.0f} states/s")
print(f"  compiled, {cores} threads:    {N / every:11,.0f} states/s ({one / every:.2f}x 1 thread)")
print(f"  Python path:            {k / t_py:11,.0f} states/s ({t_py * N / k / every:.0f}x slower)")
# [/batch]

# [simulate]
CODE = """
import numpy as np
import planar_pm as pp
plant = pp.Plant(pp.RRR3Robot.paper(), friction=pp.Friction.paper())
X0 = [0.528, 0.368, np.pi / 2]
run = pp.simulate(plant, pp.CTC(pp.RRR3Robot.paper()), pp.Circle.paper(), duration={T}, X0=X0)
print(run.meta["wall_time"])
"""
T = 0.5 if QUICK else 5.0  # simulated seconds
walls = {}
for backend in ("compiled", "python"):  # a fresh process each: the backend is read at import
    env = {k: v for k, v in os.environ.items() if k != "PLANAR_PM_BACKEND"}
    if backend == "python":
        env["PLANAR_PM_BACKEND"] = "python"  # the whole process on the Python path
    cmd = [sys.executable, "-c", CODE.format(T=T)]
    run = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    walls[backend] = float(run.stdout.split()[-1])  # simulate's own wall time, imports aside
    print(f"CTC on the paper's circle, {T:g} s, {backend} path: {walls[backend]:.2f} s wall")
print(f"the compiled loop: {walls['python'] / walls['compiled']:.1f}x faster")
# [/simulate]
