"""Kinematic analysis: every assembly and working mode, workspace and singularity maps, a path.

For the paper's 3-RRR: all the platform poses at one set of actuated
angles, all the elbow branches at one pose, the maps of one orientation
and working mode (reachable set, singularity curves, the singularity-free
region about home, conditioning, effort), the orientation workspace, and
the check of the paper's circle. Then the five-bar's maps, and the 2-RPR
of ``examples/data/`` (a robot from files: the generic methods).

The guide page ``docs/guide/kinematics.md`` includes its parts. Run it from
any folder: ``python examples/kinematics.py``; with
``PLANAR_PM_EXAMPLES_QUICK=1`` the maps are coarser. It writes its figures
and arrays into ``out/examples/kinematics/`` under the current folder.
"""

# [setup]
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

import planar_pm as pp

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK", "") == "1"
RESOLUTION = 80 if QUICK else 400  # grid points per axis of the maps
OUT = Path("out") / "examples" / "kinematics"
DATA = Path(__file__).resolve().parent / "data"
# [/setup]

# [assembly]
robot = pp.load_robot("3-RRR")
sols = robot.assembly_modes([-0.2582809, 1.60597346, -0.59985742])  # q_a [rad]
print(len(sols), "assembly modes,", sols.method)
for s in sols:  # sorted by phi, then x, y
    print(
        f"  X = {np.round(s.X, 4)}  elbows {s.working_mode}  assembly {s.assembly_mode:+d}"
        f"  parallel margin {s.parallel:.3f}  multiplicity {s.multiplicity}"
    )
# [/assembly]

# [count]
rng = np.random.default_rng(1)
counts: dict[int, int] = {}
for q_a in rng.uniform(-np.pi, np.pi, (100 if QUICK else 1000, 3)):  # uniform random q_a
    n = sum(s.multiplicity for s in robot.assembly_modes(q_a))
    counts[n] = counts.get(n, 0) + 1
print("assembly modes (with multiplicity): how often", dict(sorted(counts.items())))
# [/count]

# [working]
modes = robot.working_modes([0.5, 0.3, 0.2])  # every elbow branch at this pose
print(len(modes), "working modes:", [s.working_mode for s in modes])
for name in ("five-bar", "3-RPR"):
    other = pp.load_robot(name)
    print(f"  {name}: {len(other.working_modes(other.home_pose))} at home")
# [/working]

# [map]
wmap = robot.workspace(phi=0.0, modes=(1, 1, 1), resolution=RESOLUTION, dynamic=True)
print(f"reachable {wmap.reachable_area:.3f} m^2, singularity-free about home {wmap.free_area:.3f}")
print(f"  largest disc about home r = {wmap.free_radius:.3f} m")
print(f"  {len(wmap.curves('parallel'))} parallel singularity curves")
home = wmap.at(robot.home_pose)  # the values at the grid point nearest to home
print(f"  at home: condition {home['condition']:.3f},", end=" ")
print(f"effort {home['effort']:.2f} {wmap.effort_unit}")
# [/map]

# [figures]
from planar_pm.viz.maps import save_maps  # noqa: E402 (matplotlib, imported when needed)

ows = robot.orientation_workspace(
    (-0.35, 0.35), (1, 1, 1), n_phi=5 if QUICK else 19, resolution=RESOLUTION // 2
)
step2 = np.diff(ows.x[:2])[0] * np.diff(ows.y[:2])[0]  # cell area [m^2]
print(f"{len(ows.phis)} orientations in [-0.35, 0.35] rad: every one reachable on", end=" ")
print(f"{ows.total.sum() * step2:.3f} m^2, some on {ows.maximal.sum() * step2:.3f} m^2")
OUT.mkdir(parents=True, exist_ok=True)
written = save_maps(robot, wmap, OUT, ows=ows, stem="3rrr_")  # workspace, performance, orientation
print("wrote", *written, wmap.save(OUT / "3rrr_maps.npz"))
# [/figures]

# [path]
chk = robot.check_path(pp.Circle.paper(), np.linspace(0.0, 20.0, 201 if QUICK else 2001))
print(chk.summary())
print("smallest parallel margin, and when:", chk.worst("parallel"))
# [/path]

# [five_bar]
five_bar = pp.load_robot("five-bar")
fmap = five_bar.workspace(modes=(1, -1), resolution=RESOLUTION)  # elbow 1 out, elbow 2 in
print(f"five-bar (+1, -1): reachable {fmap.reachable_area:.4f} m^2,", end=" ")
print(f"{len(fmap.curves('parallel'))} parallel curves")
# [/five_bar]

# [generic]
two_rpr = pp.load_robot(DATA / "two_rpr.urdf")  # its loop file two_rpr.yaml beside it
print(two_rpr.assembly_modes([0.55, 0.45]).method, two_rpr.working_modes([0.3, 0.4]).method)
gmap = two_rpr.workspace(resolution=30 if QUICK else 150)  # batched Newton with continuation
print(f"2-RPR: reachable {gmap.reachable_area:.3f} m^2, free about home {gmap.free_area:.3f} m^2")
# [/generic]
