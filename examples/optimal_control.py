"""Optimal control with Crocoddyl: the 3-RRR between two poses in 0.5 s with the least effort.

Run: ``python examples/optimal_control.py`` (from any folder; writes
``optimal_control.png`` there). :func:`planar_pm.ocp.plan_motion` solves the
problem in the actuated coordinates (state ``(q_a, qd_a)``, control
``tau_a``, the exact derivatives of the closed chain) with FDDP, warm-started
on the quintic path between the same poses. Printed: the solve (iterations,
cost), the check of the analytic derivatives against Crocoddyl's
numerical differentiation, the plan's torques replayed open loop on the
plant (its states again, to the RK4 discretisation error), and the effort of
the plan against the quintic, both tracked by CTC on the plant with the
paper's friction.
"""

# [setup]
import crocoddyl  # the ocp extra
import matplotlib.pyplot as plt
import numpy as np

import planar_pm as pp
from planar_pm import ocp

robot = pp.load_robot("3-RRR")
X_start = robot.home_pose  # (x_P, y_P, phi) [m, m, rad]
X_goal = X_start + np.array([0.04, 0.03, 0.1])
duration = 0.5
# [/setup]

# [plan]
plan = ocp.plan_motion(robot, X_start, X_goal, duration, dt=0.01)
print(
    f"{plan.solver}: {plan.iterations} iterations, cost {plan.cost:.6g}, "
    f"final pose error {np.abs(plan.X[-1] - X_goal).max():.2e}"
)
# [/plan]

# [checks]
# calcDiff against Crocoddyl's finite differences, at a node of the plan
dam = ocp.action_model(robot, [ocp.TorqueCost(1.0), ocp.TaskPoseCost(X_goal, 100.0)])
num = crocoddyl.DifferentialActionModelNumDiff(dam, True)
k = len(plan.tau) // 2
x, u = np.concatenate((plan.q_a[k], plan.qd_a[k])), plan.tau[k]
d1, d2 = dam.createData(), num.createData()
for model, data in ((dam, d1), (num, d2)):
    model.calc(data, x, u)
    model.calcDiff(data, x, u)
for name in ("Fx", "Fu", "Lx"):
    a, b = getattr(d1, name), getattr(d2, name)
    print(f"NumDiff {name}: max relative difference {np.abs(a - b).max() / np.abs(a).max():.1e}")

# the plan's efforts open loop on the plant (RK4 at a tenth of the node interval)
replay = pp.simulate(
    pp.Plant(robot, friction=pp.Friction.none()),
    pp.OpenLoop(plan.effort_at, dt=plan.dt),
    None,
    duration,
    X0=X_start,
    sim_dt=plan.dt / 10,
)
print(f"replayed on the plant: states within {np.abs(replay.q_a - plan.q_a).max():.1e} rad")
# [/checks]

# [compare]
quintic = pp.Quintic(tuple(X_start), tuple(X_goal), duration)
tab = pp.JointReference(robot, quintic).tabulate(plan.t[:-1], check=True)
tau_q = np.array(
    [
        robot.inverse_dynamics(tab.q[i], tab.qd[i], tab.qdd[i], guess=tab.X[i])
        for i in range(len(tab.t))
    ]
)
runs = {}
for name, ref in (("optimal", plan.trajectory()), ("quintic", quintic)):
    runs[name] = pp.simulate(
        pp.Plant(robot, friction=pp.Friction.paper()), pp.CTC(robot), ref, duration
    )
print(
    "| reference | planned torque RMS [N m] | planned peak [N m] "
    "| CTC torque RMS [N m] | CTC xy error RMS [mm] |"
)
print("|---|---|---|---|---|")
for name, tau in (("optimal", plan.tau), ("quintic", tau_q)):
    res = runs[name]
    rms = np.sqrt((tau**2).mean(axis=0))
    ctc_rms = np.sqrt((res.tau**2).mean(axis=0))
    xy = np.sqrt((res.X_error[:, :2] ** 2).mean()) * 1e3
    print(
        f"| {name} | {np.array2string(rms, precision=2)} | "
        f"{np.array2string(np.abs(tau).max(axis=0), precision=2)} | "
        f"{np.array2string(ctc_rms, precision=2)} | {xy:.3f} |"
    )
# [/compare]

# [plot]
fig, axes = plt.subplots(1, 2, figsize=(10, 4))
for j in range(robot.n_active):
    (line,) = axes[0].step(
        plan.t[:-1], plan.tau[:, j], where="post", label=f"optimal, joint {j + 1}"
    )
    axes[0].plot(plan.t[:-1], tau_q[:, j], color=line.get_color(), ls="--")
axes[0].set_xlabel("t [s]")
axes[0].set_ylabel("tau [N m] (quintic dashed)")
axes[0].legend(fontsize=8)
Xq = quintic.position(plan.t)
axes[1].plot(plan.X[:, 0] * 1e3, plan.X[:, 1] * 1e3, "o-", ms=3, label="optimal")
axes[1].plot(Xq[:, 0] * 1e3, Xq[:, 1] * 1e3, "--", label="quintic")
axes[1].set_xlabel("x_P [mm]")
axes[1].set_ylabel("y_P [mm]")
axes[1].set_aspect("equal", adjustable="datalim")
axes[1].legend()
fig.suptitle("3-RRR, 0.5 s point to point: least effort (FDDP) against the quintic")
fig.tight_layout()
fig.savefig("optimal_control.png", dpi=120)
print("wrote optimal_control.png")
# [/plot]
