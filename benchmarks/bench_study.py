"""Studies: the same study serially and on a 2-worker Dask LocalCluster, and the overhead.

Run: ``python benchmarks/bench_study.py [--runs 32] [--seconds 5]``. Side by side
in one process, on the paper's 3-RRR (preset ``paper``):

* the same study (``--runs`` runs of ``--seconds`` simulated seconds, a grid over
  the trajectory's radius, CTC) serially (``workers=1``) and on a
  ``distributed.LocalCluster`` of 2 single-threaded process workers: wall
  times and the speed-up (the rows are checked identical);
* the study machinery's own overhead per run: ``run_one`` and its row file
  against building and simulating the same configuration directly, in
  interleaved pairs (median of the differences), as a fraction;
* runs per minute of the paper's 20 s run serially, and what a 64-core
  cluster would give (linear in workers, from the measured per-worker rate
  and the cluster's measured efficiency).

Prints a markdown table and writes ``results/study.json``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, markdown_table, print_hot_path, write_json  # noqa: E402

from planar_pm import study as st  # noqa: E402
from planar_pm.study import storage  # noqa: E402
from planar_pm.study.records import Row  # noqa: E402


def make_study(runs: int, seconds: float) -> st.Study:
    radii = [0.02 + 0.015 * k / max(runs - 1, 1) for k in range(runs)]
    return st.Study.from_dict(
        {
            "name": "bench",
            "base": {"preset": "paper", "duration": seconds},
            "design": {"controllers": ["ctc"], "grid": {"trajectory.radius": radii}},
        }
    )


def direct_run(seconds: float, settings: dict | None = None) -> float:
    """Wall time of building and simulating one configuration directly [s]."""
    from planar_pm.app import config, experiments

    t0 = time.perf_counter()
    p, c = config.build(settings or {"preset": "paper", "duration": seconds, "controller": "ctc"})
    experiments.run(p, [c], progress=False)
    return time.perf_counter() - t0


def study_run(run: dict, out: Path) -> float:
    """Wall time of the study machinery's path for one run: run_one and its row file [s]."""
    t0 = time.perf_counter()
    storage.write_row(out, Row.from_dict(st.run_one(run)))
    return time.perf_counter() - t0


def overhead(s: st.Study, pairs: int) -> tuple[float, float]:
    """Median (study path - direct) and median direct over interleaved pairs, same configs."""
    runs = st.configs(s)[:pairs]
    diffs, directs = [], []
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "runs").mkdir()
        study_run(runs[0], Path(tmp))  # imports and caches warm
        for k, run in enumerate(runs):
            if k % 2:  # alternate the order within a pair
                a = study_run(run, Path(tmp))
                b = direct_run(0.0, run["settings"])
            else:
                b = direct_run(0.0, run["settings"])
                a = study_run(run, Path(tmp))
            diffs.append(a - b)
            directs.append(b)
    return statistics.median(diffs), statistics.median(directs)


def main() -> None:
    print_hot_path()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=32, help="runs of the study (default 32)")
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds per run")
    parser.add_argument("--paper-runs", type=int, default=3, help="20 s runs to time (default 3)")
    args = parser.parse_args()
    from distributed import Client, LocalCluster

    s = make_study(args.runs, args.seconds)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        st.run_study(s, Path(tmp) / "serial")
        serial = time.perf_counter() - t0
        with (
            LocalCluster(
                n_workers=2,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            ) as cluster,
            Client(cluster) as client,
        ):
            client.submit(lambda: 1).result()  # workers up before the clock starts
            t0 = time.perf_counter()
            st.run_study(s, Path(tmp) / "dask", client=client)
            dask = time.perf_counter() - t0
        same = st.study_rows_equal(
            st.load_rows(Path(tmp) / "serial"), st.load_rows(Path(tmp) / "dask")
        )
    extra, direct = overhead(s, min(args.runs, 9))
    frac = extra / direct
    paper = statistics.median(direct_run(20.0) for _ in range(args.paper_runs))
    efficiency = (serial / dask) / 2.0
    rows = [
        [f"{args.runs} runs of {args.seconds:g} s, serial", f"{serial:.1f} s", "1.00x"],
        ["same on a 2-worker LocalCluster", f"{dask:.1f} s", f"{serial / dask:.2f}x"],
        ["rows identical (wall times aside)", str(same), "-"],
        [
            f"study overhead per run (run_one + row file vs build + simulate, "
            f"{args.seconds:g} s runs, median of interleaved pairs)",
            f"{1e3 * extra:.1f} ms",
            f"{100 * frac:.1f} %",
        ],
        [
            "serial study wall time per run (start-up and imports included)",
            f"{1e3 * serial / args.runs:.0f} ms",
            f"{serial / args.runs / direct:.2f}x the direct run",
        ],
        ["paper's 20 s run, serial: runs per minute", f"{60 / paper:.1f}", "-"],
        [
            "64 workers at the measured efficiency: runs per minute",
            f"{64 * efficiency * 60 / paper:.0f}",
            f"efficiency {efficiency:.2f}",
        ],
    ]
    table = markdown_table(["measure", "value", "ratio"], rows)
    m = machine()
    print(table)
    print(f"{m['cpu']} ({m['cores']} cores), Python {m['python']}, pin {m['pin']}")
    write_json(
        "study",
        {
            "machine": m,
            "runs": args.runs,
            "seconds": args.seconds,
            "serial_s": serial,
            "dask_s": dask,
            "speedup": serial / dask,
            "identical": same,
            "overhead": frac,
            "overhead_s": extra,
            "paper_run_s": paper,
        },
    )


if __name__ == "__main__":
    main()
