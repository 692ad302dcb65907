"""LQR against CTC: the five-bar held at its home pose in its vertical plane, then a step load.

Run: ``python examples/lqr.py`` (from any folder; writes ``lqr_five_bar.png``
and ``lqr_five_bar.md`` there). The five-bar stands in a vertical plane
(gravity -y), so holding its home pose takes about 1 N m per motor. At
``t = 0.3 s`` a step load of 0.05 N m (5 % of that) hits each motor; the
plant has Coulomb and viscous friction at the motors. Three controllers,
each on the same plant:

* CTC (eq. 60) with the kind's gains ``Kp = 50``, ``Kv = 25``, on a held
  reference (:class:`planar_pm.Hold`);
* LQR with its default weights: those for which LQR on ``M_a qdd_a = tau_a``
  gives CTC's gains, so the same bandwidth; it adds what the exact linear
  model knows (gravity's stiffness at home, the friction's viscous part);
* LQR by Bryson's rule: 1 mrad and 50 mrad/s of acceptable error, 0.5 N m
  of acceptable effort (``Q = diag(1/e^2)``, ``R = 1/tau^2``).

No controller here has integral action, so each ends with an offset: the
linear model's ``(A - B K)^-1 B d`` (tests/test_lqr.py checks it).
"""

# [setup]
import os

import matplotlib.pyplot as plt
import numpy as np

import planar_pm as pp

quick = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
robot = pp.load_robot("five-bar")
home = robot.home_pose  # (x_E, y_E) [m]
friction = pp.Friction(coulomb=0.01, viscous=0.005, smoothing=0.01)  # [N m], [N m s/rad]
load = pp.StepDisturbance(0.3, (0.05, -0.05))  # [s], [N m]
duration = 1.0 if quick else 2.0
# [/setup]

# [controllers]
controllers = {
    "CTC": (pp.CTC(robot), pp.Hold(tuple(home))),
    "LQR (CTC's bandwidth)": (pp.LQR(robot, pose=home, friction=friction), None),
    "LQR (Bryson)": (
        pp.LQR(
            robot,
            pose=home,
            Q=[1 / 1e-3**2] * 2 + [1 / 0.05**2] * 2,
            R=1 / 0.5**2,
            friction=friction,
        ),
        None,
    ),
}
for name, (ctl, _) in controllers.items():
    if isinstance(ctl, pp.LQR):
        print(f"{name}: K =\n{np.array2string(ctl.K, precision=3)}")
# [/controllers]

# [run]
runs = {}
for name, (ctl, ref) in controllers.items():
    plant = pp.Plant(robot, friction=friction, disturbance=load)
    runs[name] = pp.simulate(plant, ctl, ref, duration, X0=home)
    assert runs[name].status == "completed", runs[name].message
# [/run]

# [metrics]
rows = []
for name, res in runs.items():
    err = np.linalg.norm(res.X - home, axis=1) * 1e3  # [mm]
    after = res.t >= load.t0
    final = err[-1]
    outside = np.flatnonzero(after & (np.abs(err - final) > 0.05 * max(final, 1e-9)))
    settle = res.t[outside[-1]] - load.t0 if outside.size else 0.0
    tau = res.tau[after]
    rows.append(
        (
            name,
            err[after].max(),
            final,
            settle,
            np.sqrt(((tau - tau[0]) ** 2).mean()),
            np.abs(tau - res.tau[0]).max(),
        )
    )
head = (
    "| controller | peak error [mm] | final offset [mm] | settling (5 %) [s] "
    "| effort RMS change [N m] | effort peak change [N m] |"
)
lines = [head, "|---|---|---|---|---|---|"]
lines += [
    f"| {r[0]} | {r[1]:.3g} | {r[2]:.3g} | {r[3]:.2f} | {r[4]:.3g} | {r[5]:.3g} |" for r in rows
]
table = "\n".join(lines)
print(table)
with open("lqr_five_bar.md", "w", encoding="utf-8") as fh:
    fh.write(table + "\n")
# [/metrics]

# [plot]
fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
for name, res in runs.items():
    err = np.linalg.norm(res.X - home, axis=1) * 1e3
    (line,) = ax1.semilogy(res.t, err, label=name)
    change = res.tau - res.tau[0]
    ax2.plot(res.t, change[:, 0], color=line.get_color(), label=name)
    ax2.plot(res.t, change[:, 1], color=line.get_color(), ls="--")
for ax in (ax1, ax2):
    ax.axvline(load.t0, color="0.6", lw=0.8)
ax1.set_ylim(1e-3, 30)
ax1.set_ylabel("task error |E - E_home| [mm]")
ax1.set_title("Five-bar at home, a 0.05 N m step load at 0.3 s (friction in the plant)")
ax1.legend()
ax2.set_ylabel("effort change [N m]\n(motor 1 solid, motor 2 dashed)")
ax2.set_xlabel("t [s]")
fig.tight_layout()
fig.savefig("lqr_five_bar.png", dpi=120)
print("wrote lqr_five_bar.png, lqr_five_bar.md")
# [/plot]
