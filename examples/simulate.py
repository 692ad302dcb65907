"""Simulate, read the record, save it, measure it, plot it and replay it in a browser.

Run: ``python examples/simulate.py`` (from any folder). Runs the paper's three
controllers on the circle of eq. 62 with the friction of eq. 63, prints what
a :class:`planar_pm.SimResult` holds and its error metrics, and writes into
``./out/examples/simulate/``: the records (``.npz``), the paper's Figures 5-8
(``.png``) and an offline meshcat replay (``replay.html``).
``PLANAR_PM_EXAMPLES_QUICK=1`` simulates 1 s instead of 8 s.
"""

# [setup]
import math
import os
from pathlib import Path

import numpy as np

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
DURATION = 1.0 if QUICK else 8.0  # [s]; one lap of the circle is 6 s
OUT = Path("out/examples/simulate")  # under the current folder
np.set_printoptions(precision=4, suppress=True)
# [/setup]

# [run]
robot = pp.RRR3Robot.paper()  # the controllers' nominal model
X0 = [0.528, 0.368, math.pi / 2]  # start pose A0 [m, m, rad]; default: the path's at t = 0
results = {}
for controller in (pp.CTC(robot), pp.SCTC(robot), pp.ASCTC(robot)):
    plant = pp.Plant(pp.RRR3Robot.paper(), friction=pp.Friction.paper())  # a fresh true robot
    result = pp.simulate(
        plant,
        controller,
        pp.Circle.paper(),  # a task path: mapped to joints by the controller's robot
        DURATION,
        X0=X0,
        progress=False,  # no progress bar (default: on a terminal, for runs over 1 s)
        meta={"note": "examples/simulate.py"},  # extra entries of result.meta
    )
    results[result.controller] = result
    wall = result.meta["wall_time"]  # [s]
    print(f"{result.controller}: {result.status}, {len(result)} rows in {wall:.2f} s")
# [/run]

# [kind]
five_bar = pp.load_robot("five-bar")  # any robot: the same calls
d = five_bar.defaults  # the kind's demo path, start pose, friction and gains
run = pp.simulate(
    pp.Plant(five_bar, friction=pp.Friction(*d.friction)),
    pp.SCTC(five_bar),
    d.demo,
    0.5 if QUICK else 2.0,
    X0=d.start,
)
task = run.meta["task_coordinates"]
print(f"{run.robot().kind} (task {task}): SCTC, last joint errors {run.e[-1]} rad")
# [/kind]

# [fields]
r = results["asctc"]
print("t", r.t.shape, "q_a", r.q_a.shape, "X", r.X.shape, "tau", r.tau.shape)
print("last row: e =", r.e[-1], "rad; X_error =", r.X_error[-1], "(m, m, rad)")
print("synchronization errors (eq. 33):", r.sync[-1])
print("signals:", {name: v.shape for name, v in r.signals.items()})
print("meta keys:", sorted(r.meta))
print("path check:", {k: r.meta["path_check"][k] for k in ("ok", "parallel_min", "serial_min")})
print("the plant's robot, rebuilt from the record:", r.robot().kind)
# [/fields]

# [save]
OUT.mkdir(parents=True, exist_ok=True)
paths = [res.save(OUT / f"{name}.npz") for name, res in results.items()]  # atomic writes
back = pp.SimResult.load(paths[2])
print("saved and loaded:", back.controller, np.array_equal(back.q_a, r.q_a), back.meta["X0"])
# [/save]

# [npz]
import json  # noqa: E402

with np.load(paths[2]) as f:  # the file without planar_pm: numpy and json alone
    header = json.loads(str(f["header"]))  # format, meta, status, message
    arrays = sorted(k for k in f.files if k != "header")
    print(header["format"], header["status"], "arrays:", ", ".join(arrays))
    print("q_a", f["q_a"].shape, "t", f["t"][[0, -1]], "controller", header["meta"]["controller"])
# [/npz]

# [metrics]
t_from = 6.0 if DURATION > 6.0 else DURATION / 2  # after the first lap (quick: the second half)
for name, res in results.items():
    late = res.t >= t_from
    joint = 1e3 * np.sqrt(np.mean(res.e[late] ** 2, axis=0))  # [mrad]
    xy = 1e3 * np.sqrt(np.mean(res.X_error[late, :2] ** 2, axis=0))  # [mm]
    peak = np.abs(res.tau_applied).max(axis=0)  # [N m]
    print(f"{name:5s} joint RMS {joint.round(3)} mrad, x, y RMS {xy.round(3)} mm", end="")
    print(f", |tau| max {peak.round(2)} N m")

from planar_pm.app.experiments import all_metrics, markdown_table  # noqa: E402

print(markdown_table(all_metrics(results, period=6.0)))  # the CLI's metrics.md
# [/metrics]

# [figures]
from planar_pm.viz import figures  # noqa: E402  (matplotlib: the "viz" extra)

for path in figures.save_all(results, OUT, title="examples/simulate.py"):
    print("wrote", path)
# [/figures]

# [replay]
from planar_pm.viz.visualization import Visualizer  # noqa: E402  (meshcat)

runs = list(results.values())
with Visualizer.for_result(runs, quiet=True) as viz:  # starts a local meshcat server
    html = viz.export_html(runs, OUT / "replay.html")  # the robot of the first, ghosts of all
print("wrote", html, f"({html.stat().st_size / 1e6:.1f} MB, opens offline in any browser)")
# [/replay]

# [open-loop]
push = pp.OpenLoop((0.5, 0.0, 0.0))  # a constant effort [N m] on joint 1; or a function tau(t)
free = pp.simulate(
    pp.Plant(pp.RRR3Robot.paper()), push, None, 0.2, X0=X0
)  # reference None: give X0
print(f"open loop: q_a moved by {free.q_a[-1] - free.q_a[0]} rad in 0.2 s; q_ref is NaN:", end=" ")
print(np.isnan(free.q_ref).all())
# [/open-loop]

# [many]
# many independent runs at once: the built-in controllers' loops in C++ threads
gains = (30.0, 50.0, 80.0, 120.0)
runs = [
    {
        "plant": pp.Plant(pp.RRR3Robot.paper(), friction=pp.Friction.paper()),  # each its own
        "controller": pp.CTC(robot, Kp=kp, Kv=2.0 * math.sqrt(kp)),
        "reference": pp.Circle.paper(),
        "duration": DURATION,
        "X0": X0,
    }
    for kp in gains
]
batch = pp.simulate_many(runs, threads=0)  # 0: one thread per core; the records of simulate
for kp, res in zip(gains, batch):
    rms = 1e3 * np.sqrt(np.mean(res.e**2))
    print(f"CTC Kp = {kp:5.1f}: joint RMS error {rms:.3f} mrad, {res.status}, {res.meta['loop']}")
# [/many]
