"""A 6d loop: the 2-RPR of ``custom_robot.py`` with its loop cut through a rigid body.

``examples/data/two_rpr.urdf`` cuts the 2-RPR's loop at the pin E (a ``3d``
loop: two frames whose origins coincide). ``examples/data/two_rpr_6d.urdf``
is the same mechanism cut through leg 2's rod instead, in its middle: the
rod's two halves are on the two sides of the cut, the pin E is a joint of
the tree (``pin_e``), and ``two_rpr_6d.yaml`` declares a ``6d`` loop (the two
frames at the cut coincide, rotation too: the halves are welded).

This script loads both with the library's loader and shows that they are
the same robot: the halves add up to the rod (mass, centre, inertia); the
closure rows (6 of a 6d loop, 3 of them independent in the plane) and the
mobility; forward kinematics; ``M_a``, ``C_a qd_a``, ``g_a`` and the inverse
dynamics in the actuated joints at random states; and Pinocchio's
``constraintDynamics`` on either open chain. The largest differences are at
rounding level.

The guide page ``docs/guide/robots.md`` ("Cut through a body: a 6d loop")
includes its parts. Run it from any folder: ``python
examples/six_d_loop.py``; with ``PLANAR_PM_EXAMPLES_QUICK=1`` it compares
fewer states. It writes no file.
"""

# [setup]
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK", "") == "1"
DATA = Path(__file__).resolve().parent / "data"
N_STATES = 5 if QUICK else 50  # random states compared
# [/setup]

# [load]
cut_at_pin = pp.load_robot(DATA / "two_rpr.urdf", loops=DATA / "two_rpr.yaml")
cut_in_rod = pp.load_robot(DATA / "two_rpr_6d.urdf", loops=DATA / "two_rpr_6d.yaml")
for robot in (cut_at_pin, cut_in_rod):
    loop = robot.declaration.loops[0]
    print(f"{robot.name}: {loop.type} loop {loop.frame_a} = {loop.frame_b}")
    print(
        f"  joints {list(robot.model.names)[1:]}\n"
        f"  mobility {robot.mobility} = nv {robot.nv} - {robot.closure.rank} independent of "
        f"{robot.closure.n_rows} closure rows (kept: {robot.loop_frames[0].rows})"
    )
# [/load]


# [split]
def body(robot: pp.ParallelRobot, joint: str) -> pin.Inertia:
    """The inertia a joint carries (its links merged), in the joint's frame."""
    return robot.model.inertias[robot.model.getJointId(joint)]


rod = body(cut_at_pin, "leg2_slider")  # leg 2's rod: its frame at E, x along the leg
inner, outer = body(cut_in_rod, "leg2_slider"), body(cut_in_rod, "pin_e")  # the two halves
for name, part in (("rod", rod), ("inner half", inner), ("outer half", outer)):
    izz_E = part.matrix()[5, 5]  # about the z axis through the frame's origin, E [kg m^2]
    print(f"{name:10s}: {part.mass:.4g} kg, centre x {part.lever[0]:+.4g} m, izz_E {izz_E:.6g}")
# welded, the halves' frames coincide (below): their spatial inertias add up to the rod's
print("|inner + outer - rod| =", np.abs((inner + outer).matrix() - rod.matrix()).max())
# [/split]

# [assemble]
q_a = np.array([0.55, 0.45])  # leg lengths rho_1, rho_2 [m]
q3 = cut_at_pin.full_configuration(q_a, guess=cut_at_pin.home_pose)
q6 = cut_in_rod.full_configuration(q_a, guess=cut_in_rod.home_pose)
print("q, cut at the pin (alpha_1, rho_1, alpha_2, rho_2):", q3)
print("q, cut in the rod (alpha_1, rho_1, pin_e, alpha_2, rho_2):", q6)
print("pin_e - (alpha_2 - alpha_1) =", q6[2] - (q3[2] - q3[0]))
residual = cut_in_rod.loop_residual(q6)  # log6: x, y, z [m], then about x, y, z [rad]
print("6d residual, its 6 rows:", " ".join(f"{r:.1e}" for r in residual))
m6 = cut_in_rod.model
d6 = m6.createData()
pin.forwardKinematics(m6, d6, q6)
weld = d6.oMi[m6.getJointId("pin_e")].actInv(d6.oMi[m6.getJointId("leg2_slider")])
print("outer half's frame to inner half's: |log6| =", np.abs(pin.log6(weld).vector).max())
X3, X6 = cut_at_pin.task_pose(q3), cut_in_rod.task_pose(q6)
print("E =", X6, "[m]; |E_6d - E_3d| =", np.abs(X6 - X3).max())
# [/assemble]

# [compare]
robots = (cut_at_pin, cut_in_rod)
pinocchio = [pp.ConstrainedDynamics(robot) for robot in robots]  # pin.constraintDynamics
names = ("E", "tau_a", "M_a", "C_a", "C_a qd_a", "g_a")
worst, largest = dict.fromkeys(names, 0.0), dict.fromkeys(names, 0.0)
pin_error = [0.0, 0.0]
rng = np.random.default_rng(0)
for _ in range(N_STATES):
    q_a = rng.uniform(0.45, 0.7, 2)  # leg lengths [m]: E above the base, inside the stroke
    qd_a, qdd_a = rng.normal(0.0, 0.5, 2), rng.normal(0.0, 2.0, 2)  # [m/s], [m/s^2]
    values = []
    for k, (robot, constrained) in enumerate(zip(robots, pinocchio)):
        st = robot.state(q_a, qd_a, guess=robot.home_pose)  # assembled and factored once
        dyn = st.dynamics()  # M_a, C_a, g_a (eq. 27)
        tau_a = st.inverse_dynamics(qdd_a)
        values.append((st.X, tau_a, dyn.M, dyn.C, dyn.C @ qd_a, dyn.g))
        qdd = constrained(st.q, st.v, robot.actuated_vector(tau_a))  # every coordinate
        pin_error[k] = max(pin_error[k], float(np.abs(qdd[robot.active_index] - qdd_a).max()))
    for name, a, b in zip(names, *values):
        worst[name] = max(worst[name], float(np.abs(a - b).max()))
        largest[name] = max(largest[name], float(np.abs(a).max()))
print(f"largest difference, cut at the pin vs cut in the rod, over {N_STATES} random states:")
for name in names:
    print(f"  {name:9s} {worst[name]:.1e}   (largest value {largest[name]:.3g})")
for robot, err in zip(robots, pin_error):
    print(f"{robot.name}: constraintDynamics gives back qdd_a to {err:.1e} m/s^2")
# [/compare]

# [mistake]
text = (DATA / "two_rpr_6d.yaml").read_text(encoding="utf-8")
as_3d = pp.LoopDeclaration.from_yaml_text(text.replace("[6d]", "[3d]"), source="as 3d")
try:
    pp.load_robot(DATA / "two_rpr_6d.urdf", loops=as_3d)
except pp.MechanismError as exc:  # the halves' rotation left free: one degree of freedom too many
    print(f"MechanismError (mobility {exc.mobility}, {exc.n_actuated} actuated): {exc}")
# [/mistake]
