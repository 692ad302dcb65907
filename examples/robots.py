"""The shipped robots: load each kind, change its parameters, compute with it, run its demo.

The three kinds are the paper's 3-RRR, a 3-RPR with prismatic actuators
and a five-bar standing in a vertical plane. This script loads each one,
walks the five-bar through inverse kinematics, assembly and dynamics,
builds kinds with other parameters, uses the 3-RRR's paper-order helpers,
writes a kind's two files and loads them back as a generic robot, and
runs each kind's demo path with SCTC on the plant.

The guide pages ``docs/guide/robots.md``, ``docs/guide/install.md`` and
``docs/guide/conventions.md`` include its parts (the last: the orders of the
coordinates, the singularity thresholds and the errors). Run it from any folder:
``python examples/robots.py``; with ``PLANAR_PM_EXAMPLES_QUICK=1`` the runs
are shorter. It writes the 3-RPR's files into ``out/examples/robots/``
under the current folder.
"""

# [setup]
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK", "") == "1"
OUT = Path("out") / "examples" / "robots"
# [/setup]

# [backend]
from planar_pm.core import compiled  # noqa: E402 (which path runs the hot path)

print("planar_pm", pp.__version__, "on", compiled.describe())
# [/backend]

# [load]
for name in ("3-RRR", "3-RPR", "five-bar"):
    robot = pp.load_robot(name)
    g = robot.model.gravity.linear
    print(
        f"{name}: {type(robot).__name__}, actuated {robot.active_joints} {robot.actuated_units}, "
        f"task {robot.task_coordinates}, home {np.round(robot.home_pose, 4)}, gravity {g}"
    )
# [/load]

# [five_bar]
five_bar = pp.load_robot("five-bar")
E = five_bar.home_pose  # task pose (x_E, y_E) [m]
q_a = five_bar.inverse_kinematics(E)  # closed form, elbows out
q = five_bar.full_configuration(q_a, guess=E)  # every joint, Pinocchio's order
print("q_a =", q_a, "[rad]; q =", q, "; closure residual", np.abs(five_bar.loop_residual(q)).max())
st = five_bar.state(q_a, [0.0, 0.0], q_guess=q)  # assembled and factored once
print("holding torques at rest g_a =", st.g, "[N m]")
tau = five_bar.inverse_dynamics(q_a, [0.2, -0.1], [1.0, 0.0], guess=E)  # gravity included
qdd = five_bar.forward_dynamics(q_a, [0.2, -0.1], tau, guess=E)  # back to [1, 0]
print("tau =", tau, "[N m] -> qdd_a =", qdd, "[rad/s^2]")
# [/five_bar]

# [params]
from planar_pm.robots.five_bar import FiveBarParams  # noqa: E402
from planar_pm.robots.rpr3 import RPR3Params  # noqa: E402

longer = pp.load_robot("five-bar", params=FiveBarParams.default().replace(l2=0.35))
loaded = pp.load_robot("3-RPR", params=RPR3Params.default().with_payload(1.0, 0.01))
paper_1kg = pp.load_robot("3-RRR", params=pp.RRR3Params.paper().with_payload(1.0))
for robot in (longer, loaded, paper_1kg):
    home = robot.home_pose
    M_a = robot.state(robot.inverse_kinematics(home), guess=home).M
    print(f"{robot!r}: M_a at home, diagonal {np.round(np.diag(M_a), 4)}")
# [/params]

# [rrr]
paper = pp.RRR3Robot.paper()  # Table 1 and the geometry; urdf/planar_3rrr.urdf
X = np.array([0.528, 0.368, np.pi / 2])  # platform pose (x_P, y_P, phi) [m, m, rad]
q_a = paper.inverse_kinematics(X)  # eq. 5, elbows (+1, +1, +1)
q9 = paper.configuration(q_a, guess=X)  # paper order [q_a, q_p, X], Newton on eq. 1
print("q = [q_a, q_p, X] =", np.round(q9, 6))
print("tip_i - C_i [m]:", np.abs(paper.loop_closure_residual(q9)).max())
jac = paper.jacobians(q9)  # J_z1, J_o, J_oz, J_z2, J_p, J_pz (eqs. 8-23)
print("qd_a for a platform velocity (0.01, 0, 0), eq. 12:", jac.J_oz @ [0.01, 0.0, 0.0])
print(paper.singularity_measures(q9))  # serial |sin q_p|, parallel 1/cond(J_z1)
# [/rrr]

# [orders]
paper, five_bar = pp.RRR3Robot.paper(), pp.load_robot("five-bar")  # afresh: this part stands alone
X = np.array([0.528, 0.368, np.pi / 2])  # platform pose (x_P, y_P, phi) [m, m, rad]
q9 = paper.configuration(paper.inverse_kinematics(X), guess=X)  # paper order [q_a, q_p, X]
q_pin = paper.to_pinocchio(q9)  # paper order -> Pinocchio's, by joint names
print("Pinocchio order:", np.round(q_pin, 6), "back:", np.allclose(paper.from_pinocchio(q_pin), q9))
print("3-RRR joints in Pinocchio's order:", list(paper.model.names)[1:])
q = five_bar.pose_configuration(five_bar.home_pose)  # a full configuration, Pinocchio's order
print("five-bar joints:", list(five_bar.model.names)[1:], "q_a at", five_bar.active_index)
print("q_a of a full configuration:", five_bar.active_coordinates(q))
# [/orders]

# [errors]
try:
    paper.inverse_kinematics([1.5, 0.3, 0.0])  # out of reach
except pp.UnreachablePoseError as exc:  # every error of the library is a pp.PlanarPMError
    print(f"{type(exc).__name__}: leg {exc.leg}, |A C| = {exc.distance:.3f} m, reach {exc.reach}")
    print(" ", exc)
# [/errors]

# [thresholds]
line = pp.Line(start=(0.49, 0.37, np.pi / 2), end=(0.8801, 0.37, np.pi / 2), duration=2.0)
pp.JointReference(paper, line).check(duration=2.0)  # the 3-RRR's own measures: it passes
run = pp.simulate(pp.Plant(pp.RRR3Robot.paper()), pp.CTC(paper), line, 2.0, progress=False)
chk = run.meta["path_check"]  # check_path: the generic margins
print(f"run {run.status}; path_check ok {chk['ok']}, serial margin {chk['serial_min']:.4f}")
end = line.position(2.0)
own = paper.singularity_measures(paper.check_pose(end))  # check_pose passes: paper order
generic = paper.singularity_margins(paper.pose_configuration(end, check=False))
print(f"at the end: own min |sin q_p| {own.serial.min():.4f}, parallel {own.parallel:.4f} (0.05);")
print(f"  generic serial {generic.serial:.4f}, parallel {generic.parallel:.4f} (0.02)")
# [/thresholds]

# [files]
from planar_pm.robots import write_kind_files  # noqa: E402

written = write_kind_files("3-RPR", OUT / "my_3rpr.urdf")  # the URDF and my_3rpr.yaml
print("wrote", *written)
generic = pp.load_robot(OUT / "my_3rpr.urdf")  # by path: the generic core, Newton's methods
kind = pp.load_robot("3-RPR")
X = kind.home_pose
q_a = generic.inverse_kinematics(X)  # Newton from the file's home_configuration
print("generic IK:", q_a, "kind's closed form:", kind.inverse_kinematics(X))
q_start = kind.pose_configuration(X)  # a full configuration, the same joint order in both
args = (q_start[kind.active_index], [0.01, 0.0, -0.02], [0.1, 0.2, 0.0])  # q_a, qd_a, qdd_a
tau_kind = kind.inverse_dynamics(*args, q_guess=q_start)
tau_generic = generic.inverse_dynamics(*args, q_guess=q_start)
print(f"{generic!r}: |tau_generic - tau_kind| = {np.abs(tau_generic - tau_kind).max():.1e} N")
# [/files]

# [demo]
for name in ("3-RRR", "3-RPR", "five-bar"):
    robot = pp.load_robot(name)
    d = robot.defaults  # the kind's demo path, start pose, friction and gains
    plant = pp.Plant(robot, friction=pp.Friction(*d.friction))
    run = pp.simulate(plant, pp.SCTC(robot), d.demo, duration=0.5 if QUICK else 2.0, X0=d.start)
    print(f"{name}: SCTC, {run.t[-1]:g} s, final joint errors {run.e[-1]}", run.robot().kind)
# [/demo]
