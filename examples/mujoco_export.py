"""Any robot to MuJoCo: the MJCF export, checked against the library and read back by Pinocchio.

Writes the paper's 3-RRR as MJCF (``planar_3rrr.xml`` in the current
folder), loads it in MuJoCo (the ``bench`` extra, ``mujoco==3.17.0``),
compares MuJoCo's forward dynamics at assembled states with the library's
(the difference is MuJoCo's constraint softness, and it scales with it),
and reads the file back with Pinocchio's MJCF parser into the same open
chain and loops.

The guide page ``docs/guide/mujoco_gymnasium.md`` includes its parts. Run
it from any folder: ``python examples/mujoco_export.py``; with
``PLANAR_PM_EXAMPLES_QUICK=1`` it compares fewer states. Without MuJoCo it
skips the comparison.
"""

# [export]
from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK", "") == "1"
N_STATES = 3 if QUICK else 20  # assembled states compared

robot = pp.load_robot("3-RRR")
path = robot.write_mjcf("planar_3rrr.xml")  # the kind's friction, visuals, 1 ms RK4
print(f"wrote {path}: {len(path.read_text())} characters")
free = robot.mjcf_text(friction=None)  # frictionless: the dynamics to compare
softer = robot.mjcf_text(friction=None, solimp=(0.999, 0.999, 0.001))  # 10x softer loops
# [/export]

# [mujoco]
try:
    import mujoco
except ImportError:  # the bench extra is not installed
    mujoco = None
    print("mujoco is not installed (pip install 'planar_pm[bench]'): skipping the comparison")


def mujoco_qdd_a(m, d, q, v, tau_a):
    """MuJoCo's actuated accelerations at Pinocchio's (q, v): qpos/qvel are in its order."""
    mujoco.mj_resetData(m, d)
    d.qpos[:], d.qvel[:], d.ctrl[:] = q, v, tau_a
    mujoco.mj_forward(m, d)
    return d.qacc[robot.active_index].copy()


if mujoco is not None:
    rng = np.random.default_rng(2026)
    models = {d: mujoco.MjModel.from_xml_string(t) for d, t in ((0.9999, free), (0.999, softer))}
    worst = dict.fromkeys(models, 0.0)
    for _ in range(N_STATES):  # assembled states near the start pose, seeded
        X = np.array(robot.defaults.start) + rng.uniform(-0.04, 0.04, 3)
        st = robot.state_at(robot.pose_configuration(X), rng.normal(0.0, 0.5, 3))
        tau_a = rng.normal(0.0, 2.0, 3)
        lib = st.forward_dynamics(tau_a)  # the exact closed chain [rad/s^2]
        for dimp, m in models.items():
            mj = mujoco_qdd_a(m, mujoco.MjData(m), st.q, st.v, tau_a)
            worst[dimp] = max(worst[dimp], np.abs(mj - lib).max() / np.abs(lib).max())
    for dimp, err in worst.items():
        print(f"solimp d = {dimp}: MuJoCo's qdd_a vs the library's, max rel. error {err:.1e}")
# [/mujoco]

# [readback]
model, constraints = pin.buildModelAndLegacyConstraintsFromMJCF(str(path))
gravity = ET.parse(path).getroot().find("option").get("gravity")  # Pinocchio leaves it
model.gravity = pin.Motion(np.array(gravity.split(), dtype=float), np.zeros(3))
print(f"read back: nq = {model.nq}, joints {list(model.names)[1:]}")
print(f"  constraints: {[str(c.type) for c in constraints]}")
q = robot.pose_configuration(robot.defaults.start)
dM = np.abs(
    pin.crba(model, model.createData(), q) - pin.crba(robot.model, robot.model.createData(), q)
)
print(f"  |M(q) read back - M(q)| = {dM.max():.1e}")
datas = pin.StdVec_RigidConstraintData()
for c in constraints:
    datas.append(c.createData())
data = model.createData()
pin.initConstraintDynamics(model, data, constraints, datas)
v = robot.state_at(q, np.array([0.3, -0.2, 0.1])).v
tau = robot.actuated_vector([1.0, -0.5, 0.2])
qdd = pin.constraintDynamics(
    model, data, q, v, tau, constraints, datas, pin.ProximalSettings(1e-15, 1e-10, 100)
)
ref = pp.ConstrainedDynamics(robot)(q, v, tau)
print(f"  constraintDynamics, read back vs the library's: {np.abs(qdd - ref).max():.1e} rad/s^2")
# [/readback]
