"""Kinematic analysis: maps, assembly and working modes, per robot kind.

Run: ``python benchmarks/bench_analysis.py [--resolution 400] [--calls 200]``.
Per kind, in the same run:

* a ``resolution`` x ``resolution`` map (reachability, both singularity
  determinants and the condition number, one orientation and working mode:
  :meth:`planar_pm.ParallelRobot.workspace`), median of 3 [s], beside the
  same map point by point (``pose_configuration``, ``parallel_determinant``,
  ``serial_determinant`` per grid point: timed on 500 points, scaled to the
  grid);
* the same map with the effort map (``dynamic=True``);
* ``assembly_modes`` and ``working_modes`` at random inputs, median [ms],
  and the largest number of assembly modes found;
* the generic method (a robot loaded from its files, multi-start Newton)
  for comparison.

Saves ``results/analysis.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, print_hot_path, write_json  # noqa: E402

import planar_pm as pp  # noqa: E402
from planar_pm.core import analysis  # noqa: E402
from planar_pm.robots import KINDS  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FILES = {"3-RRR": "planar_3rrr", "3-RPR": "planar_3rpr", "five-bar": "five_bar"}


def _median_s(fn, repeat: int = 3) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def _random_qa(robot, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    out = []
    while len(out) < n:
        if robot.kind == "3-RPR":
            out.append(rng.uniform(0.2, 1.0, 3))
            continue
        X = np.array(robot.home_pose) + rng.normal(0.0, 0.08, robot.task_dim)
        if robot.task_dim == 3:
            X[2] = rng.uniform(-np.pi, np.pi)
        modes = tuple(int(m) for m in rng.choice([-1, 1], robot.n_active))
        try:
            out.append(robot.inverse_kinematics(X, modes))
        except pp.PlanarPMError:
            out.append(rng.uniform(-np.pi, np.pi, robot.n_active))
    return out


def main() -> None:
    print_hot_path()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=400)
    ap.add_argument("--calls", type=int, default=200, help="random inputs per kind")
    args = ap.parse_args()
    n = args.resolution
    rows, record = [], []
    for name in KINDS:
        robot = pp.load_robot(name)
        X0 = np.array(robot.defaults.start, dtype=float)
        phi = float(X0[2]) if robot.task_dim == 3 else None
        wmap = robot.workspace(phi, resolution=n)
        bounds = (wmap.x[0], wmap.x[-1], wmap.y[0], wmap.y[-1])
        t_map = _median_s(lambda: robot.workspace(phi, resolution=n, bounds=bounds))
        t_dyn = _median_s(
            lambda: robot.workspace(phi, resolution=n, bounds=bounds, dynamic=True), repeat=1
        )
        d = robot.create_data()
        iy, ix = np.nonzero(wmap.reachable)
        pick = np.linspace(0, len(ix) - 1, 500).astype(int)
        pts = [
            np.array([wmap.x[ix[k]], wmap.y[iy[k]]] + ([phi] if phi is not None else []))
            for k in pick
        ]
        t0 = time.perf_counter()
        for X in pts:
            q = robot.pose_configuration(X, check=False, data=d)
            analysis.parallel_determinant(robot, q, d)
            analysis.serial_determinant(robot, q, d)
        t_pin = (time.perf_counter() - t0) / len(pts) * n * n
        rng = np.random.default_rng(0)
        qas = _random_qa(robot, args.calls, rng)
        data = robot.create_data()
        times, counts = [], []
        for qa in qas:
            t0 = time.perf_counter()
            sols = robot.assembly_modes(qa, data=data)
            times.append(time.perf_counter() - t0)
            counts.append(sols.count)
        most = int(np.argmax(counts))
        wtimes = []
        for qa in qas[: max(1, args.calls // 4)]:
            try:
                X = robot.forward_kinematics(qa)
            except pp.PlanarPMError:
                continue
            t0 = time.perf_counter()
            robot.working_modes(X, data=data)
            wtimes.append(time.perf_counter() - t0)
        generic = pp.ParallelRobot.from_urdf(
            ROOT / "urdf" / f"{FILES[name]}.urdf", ROOT / "urdf" / f"{FILES[name]}.yaml"
        )
        gtimes = []
        for qa in qas[:5]:
            t0 = time.perf_counter()
            generic.assembly_modes(qa)
            gtimes.append(time.perf_counter() - t0)
        entry = {
            "kind": name,
            "resolution": n,
            "map_s": t_map,
            "map_dynamic_s": t_dyn,
            "pointwise_map_s": t_pin,
            "reachable_points": int(wmap.reachable.sum()),
            "assembly_modes_ms": 1e3 * statistics.median(times),
            "assembly_modes_p90_ms": 1e3 * float(np.percentile(times, 90)),
            "working_modes_ms": 1e3 * statistics.median(wtimes) if wtimes else None,
            "generic_assembly_modes_ms": 1e3 * statistics.median(gtimes),
            "most_assembly_modes": counts[most],
            "most_at_q_a": [float(v) for v in qas[most]],
            "counts": {str(c): counts.count(c) for c in sorted(set(counts))},
        }
        record.append(entry)
        rows.append(
            [
                name,
                f"{t_map:.2f} s",
                f"{t_dyn:.2f} s",
                f"{t_pin:.2f} s",
                f"{entry['assembly_modes_ms']:.2f} ms",
                f"{entry['working_modes_ms']:.2f} ms" if wtimes else "-",
                f"{entry['generic_assembly_modes_ms']:.0f} ms",
                f"{counts[most]} (of {len(counts)} q_a: {entry['counts']})",
            ]
        )
    header = [
        "kind",
        f"{n}x{n} map",
        "with effort",
        "same, point by point",
        "assembly_modes",
        "working_modes",
        "generic (multi-start)",
        "most assembly modes",
    ]
    print(markdown_table(header, rows))
    path = write_json("analysis", {"machine": machine(), "kinds": record})
    print(f"\nsaved {path}")


if __name__ == "__main__":
    main()
