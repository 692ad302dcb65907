"""Studies: the same study serially and on a 2-worker Dask LocalCluster, and the overhead.

Run: ``python benchmarks/bench_study.py [--runs 32] [--seconds 5]``. Side by side
in one process, on the paper's 3-RRR (preset ``paper``):

* the same study (``--runs`` runs of ``--seconds`` simulated seconds, a grid over
  the trajectory's radius, CTC) serially (``workers=1``) and on a
  ``distributed.LocalCluster`` of 2 single-threaded process workers: wall
  times and the speed-up (the rows are checked identical);
* the study machinery's own overhead per run: the serial study's wall time
  per run against ``planar_pm.simulate`` of the same configuration called
  directly (median of a few), as a fraction;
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
from _common import machine, markdown_table, write_json  # noqa: E402

from planar_pm import study as st  # noqa: E402


def make_study(runs: int, seconds: float) -> st.Study:
    radii = [0.02 + 0.015 * k / max(runs - 1, 1) for k in range(runs)]
    return st.Study.from_dict(
        {
            "name": "bench",
            "base": {"preset": "paper", "duration": seconds},
            "design": {"controllers": ["ctc"], "grid": {"trajectory.radius": radii}},
        }
    )


def direct_run(seconds: float) -> float:
    """Wall time of one simulate() of the study's first configuration [s]."""
    from planar_pm.app import config, experiments

    p, c = config.build({"preset": "paper", "duration": seconds, "controller": "ctc"})
    t0 = time.perf_counter()
    experiments.run(p, [c], progress=False)
    return time.perf_counter() - t0


def main() -> None:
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
    direct = statistics.median(direct_run(args.seconds) for _ in range(3))
    per_run = serial / args.runs
    overhead = (per_run - direct) / direct
    paper = statistics.median(direct_run(20.0) for _ in range(args.paper_runs))
    efficiency = (serial / dask) / 2.0
    rows = [
        [f"{args.runs} runs of {args.seconds:g} s, serial", f"{serial:.1f} s", "1.00x"],
        ["same on a 2-worker LocalCluster", f"{dask:.1f} s", f"{serial / dask:.2f}x"],
        ["rows identical (wall times aside)", str(same), "-"],
        [
            f"study overhead per run (vs simulate() of a {args.seconds:g} s run)",
            f"{1e3 * (per_run - direct):.0f} ms",
            f"{100 * overhead:.1f} %",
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
            "overhead": overhead,
            "paper_run_s": paper,
        },
    )


if __name__ == "__main__":
    main()
