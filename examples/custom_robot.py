"""Bring your own robot: a 2-RPR that does not ship, from its URDF and its loop file.

The two files are ``examples/data/two_rpr.urdf`` (the open chain, the loop
cut at the end point E) and ``examples/data/two_rpr.yaml`` (the cut, the
actuated joints, the task, gravity). This script loads them with the
library's loader, assembles the closed chain, checks the loop closure and
the results against the 2-RPR's own geometry (circle intersection, leg
lengths, the potential energy), computes its active-joint dynamics, lists
its assembly modes, shows what the loader says about a wrong loop file,
tracks a circle with CTC on the plant and replays the run in a browser (the
URDF's visuals).

The guide page ``docs/guide/robots.md`` ("Bring your own robot") includes
its parts. Run it from any folder: ``python examples/custom_robot.py``; with
``PLANAR_PM_EXAMPLES_QUICK=1`` the closed-loop run is shorter. It writes
``out/examples/custom_robot/ctc.npz`` and ``replay.html`` (an offline
meshcat replay) under the current folder.
"""

# [setup]
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK", "") == "1"
DATA = Path(__file__).resolve().parent / "data"
OUT = Path("out") / "examples" / "custom_robot"
# [/setup]

# [load]
robot = pp.load_robot(DATA / "two_rpr.urdf", loops=DATA / "two_rpr.yaml")
print(robot)
print(
    "mobility", robot.mobility, "=", robot.nv, "coordinates -", robot.closure.rank, "closure rows"
)
print("actuated", robot.active_joints, robot.actuated_units, "efforts in", robot.effort_units)
print("task", robot.task_coordinates, "home pose", robot.home_pose, "[m]")
# [/load]

# [assemble]
q_a = np.array([0.55, 0.45])  # leg lengths rho_1, rho_2 [m]
q = robot.full_configuration(q_a, guess=robot.home_pose)  # Newton on the closure
print("q (Pinocchio order: alpha_1, rho_1, alpha_2, rho_2) =", q)
print("loop residual [m] =", robot.loop_residual(q))  # effector - leg2_tip, zero when closed
E = robot.task_pose(q)  # the same as robot.forward_kinematics(q_a, guess=...)
print("E =", E, "[m]")
# [/assemble]

# [check]
A1, A2 = np.array([0.0, 0.0]), np.array([0.6, 0.0])  # the base points of two_rpr.urdf [m]
# the 2-RPR's own forward kinematics: E on both circles |E - A_i| = rho_i, above the base
d = np.linalg.norm(A2 - A1)
a = (q_a[0] ** 2 - q_a[1] ** 2 + d**2) / (2.0 * d)
E_circles = A1 + a * (A2 - A1) / d + np.sqrt(q_a[0] ** 2 - a**2) * np.array([0.0, 1.0])
print("|E - E_circles| =", np.abs(E - E_circles).max())
X = np.array([0.25, 0.5])
rho = robot.inverse_kinematics(X)  # Newton on closure and task, from home_configuration
print("IK at", X, "->", rho, "; |A_i E| =", np.linalg.norm(X - A1), np.linalg.norm(X - A2))
# [/check]

# [dynamics]
st = robot.state(q_a, [0.1, -0.05], guess=E)  # assembled and factored once
print("M_a [kg] =\n", st.M)
print("g_a (holding forces at q_a) [N] =", st.g)
tau = st.inverse_dynamics([0.5, 0.0])  # forces [N] for qdd_a = (0.5, 0) m/s^2
print("tau =", tau, "-> qdd_a =", st.forward_dynamics(tau))
# g_a is the gradient of the potential energy along the closed chain: central differences
h = 1e-6
V = [
    [robot.state(q_a + s * h * e, q_guess=q).potential_energy() for s in (1, -1)] for e in np.eye(2)
]
print("dV/dq_a [N] =", np.array([(vp - vm) / (2 * h) for vp, vm in V]))
# Pinocchio's own constrained dynamics on the open chain with the same loop
pin_qdd = pp.ConstrainedDynamics(robot)(st.q, st.v, robot.actuated_vector(tau))
print("constraintDynamics qdd_a =", pin_qdd[robot.active_index])
# [/dynamics]

# [modes]
sols = robot.assembly_modes(q_a)  # no closed form: Newton from 256 random starts
print(len(sols), "assembly modes,", sols.method, "; E =", np.round(sols.X, 4).tolist())
# [/modes]

# [mistake]
text = (DATA / "two_rpr.yaml").read_text(encoding="utf-8")
wrong = pp.LoopDeclaration.from_yaml_text(
    text.replace("name_mot: [leg1_slider, leg2_slider]", "name_mot: [leg1_slider]"),
    source="two_rpr.yaml with one motor",
)
try:
    pp.load_robot(DATA / "two_rpr.urdf", loops=wrong)
except pp.MechanismError as exc:  # raised when loading, never later
    print(f"MechanismError (mobility {exc.mobility}, {exc.n_actuated} actuated): {exc}")
# [/mistake]

# [run]
circle = pp.Circle(center=(0.3, 0.4), radius=0.05, omega=np.pi, phi=None)
plant = pp.Plant(robot, friction=pp.Friction(0.5, 0.4))  # Coulomb [N], viscous [N s/m]
run = pp.simulate(plant, pp.CTC(robot), circle, duration=0.5 if QUICK else 2.0)
print("CTC after", run.t[-1], "s: joint errors", run.e[-1], "[m]")
print("wrote", run.save(OUT / "ctc.npz"))
# [/run]

# [replay]
from planar_pm.viz.visualization import Visualizer  # noqa: E402  (meshcat, the viz extra)

with Visualizer.for_result(run, quiet=True) as viz:  # the robot the run recorded, and its visuals
    html = viz.export_html(run, OUT / "replay.html")  # one standalone HTML file, opens offline
print("wrote", html)
# [/replay]
