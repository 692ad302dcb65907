"""The paper's comparison: one preset's three controllers, metrics, pinned numbers, Figures 5-8.

Run: ``python examples/paper.py [PRESET]`` (``paper``, ``authors`` or
``model_error``; from any folder; it writes into ``./out/examples/paper``).
At full size every run is the paper's 20 s and the metrics are the README's
tables; with ``PLANAR_PM_EXAMPLES_QUICK=1`` the runs are 3 s long (the
length of the record that the test suite pins) and no figures are drawn.
What ``planar-pm paper --preset PRESET --duration SECONDS --out DIR`` does,
in Python.
"""

# [setup]
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from planar_pm.app import experiments

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
NAME = sys.argv[1] if len(sys.argv) > 1 else "paper"
OUT = Path("out/examples/paper") / NAME
RECORDS = Path(__file__).resolve().parents[1] / "tests" / "data"  # the pinned numbers
# [/setup]

# [run]
p = experiments.preset(NAME)  # paper, authors or model_error
p = replace(p, duration=3.0 if QUICK else 20.0)  # [s]; the presets run 20 s
print(f"{p.name}: {p.description}; {p.duration:g} s, one lap = {p.period:g} s")
t0 = time.perf_counter()
results = experiments.run(p, progress=False)  # {"ctc": SimResult, "sctc": ..., "asctc": ...}
wall = time.perf_counter() - t0
print(f"3 runs in {wall:.1f} s: {3 * p.duration / wall:.0f}x real time")
# [/run]

# [metrics]
rows = experiments.all_metrics(results, p.period)  # "all", then "after first period"
print(experiments.markdown_table(rows))  # mrad and mm, as metrics.md
late = {m.controller: m for m in rows if m.window == "after first period"}
if late:  # runs longer than one lap: the README's table
    for c, m in late.items():
        if c == "ctc":
            continue
        ratio = m.joint_rms / late["ctc"].joint_rms
        print(f"{c.upper()} / CTC, joint RMS after the first lap:", np.round(ratio, 3))
# [/metrics]

# [pinned]
record = RECORDS / f"paper_metrics_{p.duration:g}s.json"  # studies/paper_numbers.py --record
if record.is_file():
    expected = json.loads(record.read_text())[p.name]
    worst = 0.0
    for m in rows:
        pinned = expected[f"{m.controller}/{m.window}"]
        for field in ("joint_rms", "joint_max", "xy_rms", "phi_rms", "sync_rms", "tau_rms"):
            got, want = np.atleast_1d(getattr(m, field)), np.asarray(pinned[field])
            worst = max(worst, float(np.max(np.abs(got - want) / np.abs(want))))
    print(f"largest relative difference from {record.name}: {worst:.1e} (pinned to 1e-9)")
# [/pinned]

# [learning]
asctc = results["asctc"].signals  # what Figure 8 draws
print(
    "ASCTC: max |X^T P B| = {:.1e}, weights moved by at most {:.1e} from W(0), "
    "max |theta_hat| = {:.1e} rad/s^2, rho_hat at the end = {} rad/s^2".format(
        np.abs(asctc["XPB"]).max(),
        np.abs(asctc["weights"] - asctc["weights"][0]).max(),
        np.abs(asctc["theta_hat"]).max(),
        np.round(asctc["rho_hat"][-1], 4),
    )
)
# [/learning]

# [write]
OUT.mkdir(parents=True, exist_ok=True)
for name, result in results.items():
    result.save(OUT / f"{name}.npz")  # planar-pm replay OUT/*.npz --html replay.html
(OUT / "metrics.csv").write_text(experiments.csv_text(rows))  # SI units, full precision
if not QUICK:
    from planar_pm.viz.figures import save_all

    for path in save_all(results, OUT, p.name):  # figure5.png ... figure8.png
        print("wrote", path)
print("results in", OUT)
# [/write]
