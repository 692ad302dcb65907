"""Kinematics cost per call, side by side with Pinocchio's own forward kinematics.

Run: ``python benchmarks/bench_kinematics.py``. Prints a table of median
microseconds per call and the ratio to ``pin.framesForwardKinematics`` on the
same model in the same run, and saves ``results/kinematics.json``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, median_us, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402
from planar_pm.robots.rrr3 import kinematics  # noqa: E402


def main() -> None:
    print_hot_path()
    robot = pp.RRR3Robot.paper()
    X = np.array([0.528, 0.368, np.pi / 2])
    q = robot.configuration_from_pose(X)
    q_a = q[:3]
    q_pin = robot.to_pinocchio(q)
    data = robot.model.createData()
    guess = X + 1e-4  # a simulation step away
    g = robot.geometry
    model = robot.analytic
    cases = [
        (
            "pin.framesForwardKinematics (reference)",
            lambda: pin.framesForwardKinematics(robot.model, data, q_pin),
        ),
        ("inverse_kinematics", lambda: robot.inverse_kinematics(X)),
        ("forward_kinematics (guess 1e-4 away)", lambda: robot.forward_kinematics(q_a, guess)),
        ("forward_kinematics (home guess)", lambda: robot.forward_kinematics(q_a)),
        (
            "kinematics.solve_forward_kinematics (unchecked)",
            lambda: kinematics.solve_forward_kinematics(g, q_a, guess),
        ),
        ("loop_closure_residual (Pinocchio)", lambda: robot.loop_closure_residual(q)),
        ("constraint_jacobian (Pinocchio)", lambda: robot.constraint_jacobian(q)),
        ("jacobians(source='pinocchio')", lambda: robot.jacobians(q)),
        ("jacobians(source='analytic')", lambda: robot.jacobians(q, source="analytic")),
        ("AnalyticModel.kinematic_jacobians (unchecked)", lambda: model.kinematic_jacobians(q)),
        ("singularity_measures", lambda: robot.singularity_measures(q)),
    ]
    ref = None
    rows, records = [], []
    for name, fn in cases:
        t = median_us(fn)
        ref = t if ref is None else ref
        rows.append([name, f"{t:.1f}", f"{t / ref:.1f}x"])
        records.append({"case": name, "median_us": t, "ratio": t / ref})
    info = machine()
    table = markdown_table(["call", "median us", "vs reference"], rows)
    print(f"planar_pm kinematics, {info['cpu']}, pin {info['pin']}, numpy {info['numpy']}\n")
    print(table)
    path = write_json("kinematics", {"machine": info, "results": records})
    print(f"\nsaved {path}")


if __name__ == "__main__":
    main()
