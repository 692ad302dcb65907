"""A tiny study: serially, in local processes, on a Dask cluster, then its report.

Run: ``python examples/studies.py`` (from any folder; it writes into
``./out/examples/studies``). With ``PLANAR_PM_EXAMPLES_QUICK=1`` the runs are
0.5 s long and the Dask cluster runs in this process (threads), so the whole
script takes a few seconds; at full size each run is 8 s on the paper's
circle (one lap and 2 s) and the cluster has two worker processes.
"""

# [setup]
from __future__ import annotations

import dataclasses
import os
import shutil
import time
from pathlib import Path

import numpy as np

from planar_pm import study as st

QUICK = os.environ.get("PLANAR_PM_EXAMPLES_QUICK") == "1"
OUT = Path("out/examples/studies")
STUDIES = Path(__file__).resolve().parents[1] / "studies"  # the shipped study files
# [/setup]


# [define]
def define_study() -> st.Study:
    """Two controllers, paired, over two learning rates and random plants."""
    return st.Study.from_dict(
        {
            "name": "tiny",
            # any key of `planar-pm simulate`: preset, duration, controller_params.*, plant.*
            "base": {"preset": "paper", "duration": 0.5 if QUICK else 8.0},
            "design": {
                "controllers": ["sctc", "asctc"],  # paired: every sample runs both
                "seed": 2026,
                "samples": 2,  # random draws per grid point
                "grid": {"controller_params.mu+controller_params.eta": [1e-3, 1e3]},  # together
                "random": {
                    "plant.inertia_perturbation": 0.2,  # each mass, inertia x (1 + U(-0.2, 0.2))
                    "plant.friction.coulomb": {"dist": "uniform", "low": 0.35, "high": 0.65},
                },
            },
            "report": {"transient": 0.25 if QUICK else 6.0},  # late_* metrics from here [s]
        }
    )


# [/define]


# [local]
def run_here(study: st.Study) -> None:
    """Serially in this process (``workers=1``), then once more: the study resumes."""
    t0 = time.perf_counter()
    counts = st.run_study(study, OUT / "serial")
    print(f"serial: {counts} in {time.perf_counter() - t0:.1f} s")
    print("again, same folder:", st.run_study(study, OUT / "serial"))  # nothing left to run


# [/local]


# [processes]
def run_in_processes(study: st.Study) -> None:
    """Two local processes; the rows are the serial ones."""
    t0 = time.perf_counter()
    counts = st.run_study(study, OUT / "processes", workers=2)
    print(f"2 processes: {counts} in {time.perf_counter() - t0:.1f} s")
    same = st.study_rows_equal(st.load_rows(OUT / "serial"), st.load_rows(OUT / "processes"))
    print("rows identical to the serial ones (wall times aside):", same)


# [/processes]


# [dask]
def run_on_dask(study: st.Study) -> None:
    """A Dask cluster reached by its scheduler's address, as a remote one would be."""
    from distributed import Client, LocalCluster  # the extra `study`

    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=not QUICK,  # False: the workers are threads of this process, quick to start
        host=None if QUICK else "127.0.0.1",  # worker processes listen on this machine only
        dashboard_address=None,
    ) as cluster:
        address = cluster.scheduler_address  # a cluster of machines: "tcp://HOST:8786"
        with Client(address) as client:
            t0 = time.perf_counter()
            counts = st.run_study(study, OUT / "dask", client=client)
            print(f"Dask at {address}: {counts} in {time.perf_counter() - t0:.1f} s")
    same = st.study_rows_equal(st.load_rows(OUT / "serial"), st.load_rows(OUT / "dask"))
    print("rows identical to the serial ones (wall times aside):", same)


# [/dask]


# [report]
def report(out: Path) -> None:
    """``results.parquet`` and ``summary.md`` (printed), then the figures."""
    print(st.report(out))
    for path in st.plots(out):  # box plots, and here late_joint_rms against mu = eta
        print("wrote", path)


# [/report]


# [parquet]
def read_results(out: Path) -> None:
    """The rows with pyarrow: medians and paired ratios per learning rate."""
    import pyarrow.parquet as pq

    table = pq.read_table(out / "results.parquet")  # one row per run, every column
    print(table.num_rows, "rows;", ", ".join(table.column_names[:8]), "...")
    controller = np.array(table.column("controller").to_pylist())
    rate = np.array(table.column("x:controller_params.mu+controller_params.eta").to_pylist())
    rms = 1e3 * table.column("late_joint_rms").to_numpy()  # [rad] -> [mrad]
    for mu in sorted(set(rate)):
        sctc = rms[(controller == "sctc") & (rate == mu)]  # in the study's order: paired
        asctc = rms[(controller == "asctc") & (rate == mu)]
        print(
            f"mu = eta = {mu:g}: median SCTC {np.median(sctc):.3f} mrad, "
            f"ASCTC {np.median(asctc):.3f} mrad, paired ASCTC / SCTC {np.median(asctc / sctc):.3f}"
        )


# [/parquet]


# [toml]
def try_a_shipped_study() -> None:
    """A study file of ``studies/``, cut down to one sample of a short run."""
    shipped = st.Study.from_toml(STUDIES / "robustness_3rrr.toml")
    print(f"{shipped.name}: {len(st.configs(shipped))} runs as shipped")
    small = dataclasses.replace(
        shipped, samples=1, base={**shipped.base, "duration": 0.2}, transient=0.1
    )
    print(f"cut down: {st.run_study(small, OUT / 'robustness_small')}")


# [/toml]


# [main]
if __name__ == "__main__":  # required: Dask's worker processes import this file
    shutil.rmtree(OUT, ignore_errors=True)  # a fresh start (a second run would only resume)
    study = define_study()
    runs = st.configs(study)  # grid x samples x replicates x controllers
    print(f"{len(runs)} runs; the first: {runs[0]['controller']}, {runs[0]['varied']}")
    run_here(study)
    run_in_processes(study)
    run_on_dask(study)
    report(OUT / "serial")
    read_results(OUT / "serial")
    try_a_shipped_study()
# [/main]
