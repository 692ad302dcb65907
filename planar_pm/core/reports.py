"""What ``planar-pm info`` prints of any robot of the core, line by line.

:meth:`planar_pm.ParallelRobot.report` delegates here (a kind may give its
own: the 3-RRR's has the paper's parameters and numbers).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np


def report(robot: Any, samples: int = 61) -> Iterator[str]:
    """The body of :meth:`planar_pm.ParallelRobot.report`."""
    m = robot.model
    yield f"planar_pm: {robot!r}"
    yield f"  hot path: {robot.hot_path}"
    yield f"  kind {robot.kind}; nq = {robot.nq}; mobility {robot.mobility}"
    units = ", ".join(robot.actuated_units)
    yield f"  actuated joints: {', '.join(robot.active_joints)} ({units})"
    yield (
        "  loops: "
        + "; ".join(f"{lp.frame_a} = {lp.frame_b} ({lp.type})" for lp in robot.declaration.loops)
        + f"; {robot.closure.rank} independent rows"
    )
    g = m.gravity.linear
    yield f"  gravity: ({g[0]:g}, {g[1]:g}, {g[2]:g}) m/s^2"
    if not robot.has_task:
        return
    yield f"  task: {robot.declaration.task_frame} ({', '.join(robot.task_coordinates)})"
    start = robot.defaults.start
    X = np.array(start if start is not None else robot.home_pose)
    q = robot.pose_configuration(X)
    q_a = q[robot.active_index]
    X2 = robot.forward_kinematics(q_a, q_guess=q + 0.01)
    yield "\nKinematics round trip (IK -> FK from a perturbed configuration)"
    yield f"  start pose X    = {np.array2string(X, precision=6)}"
    yield f"  IK  q_a         = {np.array2string(q_a, precision=6)}"
    yield f"  |X_FK - X|      = {np.abs(X2 - X).max():.2e}"
    st = robot.state_at(q, np.zeros(robot.n_active))
    units = ", ".join(robot.effort_units)
    yield f"  holding effort  = {np.array2string(st.g, precision=6)} ({units})"
    demo = robot.defaults.demo
    if demo is None:
        return
    T = robot.defaults.demo_duration
    yield f"\nLoop closure along the demo path, {samples} samples over {T:g} s"
    res, par, ser = [], [], []
    prev = q
    for Xt in np.atleast_2d(demo.position(np.linspace(0.0, T, samples))):
        qt = robot.pose_configuration(Xt, q_guess=prev, check=False)
        prev = qt
        qf = robot.full_configuration(qt[robot.active_index], q_guess=qt)
        res.append(np.abs(robot.loop_residual(qf)).max())
        mg = robot.singularity_margins(qf)
        par.append(mg.parallel)
        ser.append(mg.serial if mg.serial is not None else np.nan)
    yield f"  max closure residual (Pinocchio frames) = {max(res):.2e} m"
    yield f"  min serial margin 1/cond([G; J_X])      = {np.nanmin(ser):.3f}"
    yield f"  min parallel margin 1/cond(G_u)         = {min(par):.3f}"
