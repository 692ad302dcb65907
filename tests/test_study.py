"""Studies: the design's runs, one row each, resumable, the same serially and in processes."""

from __future__ import annotations

import contextlib
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import planar_pm as pp
from planar_pm import study as st
from planar_pm.app import cli
from planar_pm.study import backends, design, records, storage, summary
from planar_pm.study.records import Row, Run
from planar_pm.study.run import _perturb_inertia

TINY = """
name = "tiny"
[base]
preset = "paper"
duration = 0.15
[design]
controllers = ["sctc", "asctc"]
seed = 7
samples = 2
[design.grid]
"plant.payload_mass" = [0.0, 1.0]
[design.random]
"controller_params.mu" = {dist = "loguniform", low = 1e-3, high = 1e3}
"plant.inertia_perturbation" = 0.2
[report]
transient = 0.1
"""


@pytest.fixture()
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return st.Study.from_toml(path)


def test_the_design_expands_to_paired_seeded_runs(tiny):
    runs = st.configs(tiny)
    assert len(runs) == 2 * 2 * 1 * 2  # grid x samples x replicates x controllers
    assert len({r["hash"] for r in runs}) == len(runs)
    assert st.configs(tiny) == runs  # deterministic
    sctc, asctc = runs[0], runs[1]  # the same sample, both controllers (paired)
    assert sctc["varied"] == asctc["varied"] and sctc["seed"] == asctc["seed"]
    assert "controller_params.mu" not in sctc["settings"]  # not a parameter of SCTC
    assert asctc["settings"]["controller_params.mu"] == asctc["varied"]["controller_params.mu"]
    mu = [r["varied"]["controller_params.mu"] for r in runs]
    assert all(1e-3 <= m <= 1e3 for m in mu)
    # a sample's draws do not depend on how many samples there are
    more = st.configs(
        st.Study.from_dict({**_dict(tiny), "design": {**_design(tiny), "samples": 3}})
    )
    assert [r["hash"] for r in more if r["sample"] < 2] == [r["hash"] for r in runs]


def _dict(s):
    return {"name": s.name, "base": s.base, "report": {"transient": s.transient}}


def _design(s):
    return {
        "controllers": list(s.controllers),
        "grid": s.grid,
        "random": s.random,
        "samples": s.samples,
        "seed": s.seed,
    }


def test_rows_are_identical_serially_and_in_processes_and_resume(tiny, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    counts = st.run_study(tiny, a)
    assert counts == {"total": 8, "skipped": 0, "run": 8, "failed": 0}
    st.run_study(tiny, b, workers=2)
    rows_a, rows_b = st.load_rows(a), st.load_rows(b)
    assert st.study_rows_equal(rows_a, rows_b)
    assert all(r["status"] == "completed" for r in rows_a)
    assert {"late_joint_rms", "xy_rms", "tau_max", "energy", "sync_rms"} <= set(rows_a[0])
    # resume: nothing to do; one row lost (a run in flight): only it runs again
    assert st.run_study(tiny, a)["run"] == 0
    next((a / "runs").glob("*.parquet")).unlink()
    assert st.run_study(tiny, a) == {"total": 8, "skipped": 7, "run": 1, "failed": 0}
    assert st.study_rows_equal(st.load_rows(a), rows_b)
    # the perturbation is applied: the same grid point, two samples, other errors
    s0 = [r for r in rows_a if r["grid_point"] == 0 and r["controller"] == "sctc"]
    assert s0[0]["x:inertia_seed"] != s0[1]["x:inertia_seed"]
    assert s0[0]["late_joint_rms"] != s0[1]["late_joint_rms"]


def test_a_changed_study_is_refused_unless_forced(tiny, tmp_path):
    st.run_study(tiny, tmp_path / "o")
    other = st.Study.from_dict({**_dict(tiny), "design": {**_design(tiny), "seed": 8}})
    with pytest.raises(pp.ConfigError, match="holds another study"):
        st.run_study(other, tmp_path / "o")
    assert st.run_study(other, tmp_path / "o", force=True)["skipped"] == 0


def test_a_failing_run_is_a_row_not_the_end(tmp_path):
    s = st.Study.from_dict(
        {
            "name": "f",
            "base": {"preset": "paper", "duration": 0.05},
            "design": {
                "controllers": ["ctc"],
                "grid": {"start.X0": [[3.0, 3.0, 0.0], [0.528, 0.368, 1.5708]]},
            },
        }
    )
    st.run_study(s, tmp_path)
    rows = st.load_rows(tmp_path)
    assert [r["status"] for r in rows] == ["failed", "completed"]
    assert "unreachable" in rows[0]["message"]
    assert "| CTC | 2 | 1 |" in st.report(tmp_path)
    assert (tmp_path / "summary.md").is_file()
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "results.parquet").to_pylist()  # the failed row first
    assert table[0]["late_joint_rms"] is None
    assert table[1]["late_joint_rms"] == rows[1]["late_joint_rms"] > 0


def test_inertia_perturbation_is_seeded_and_bounded():
    p = pp.RRR3Params.paper()
    a = _perturb_inertia(p, 0.2, 5)
    assert a == _perturb_inertia(p, 0.2, 5) and a != _perturb_inertia(p, 0.2, 6)
    for name in ("m1", "m2", "I1", "I2"):
        ratio = np.array(getattr(a, name)) / np.array(getattr(p, name))
        assert np.all((0.8 <= ratio) & (ratio <= 1.2)) and not np.allclose(ratio, 1.0)
    assert a.l1 == p.l1 and 0.8 <= a.mp / p.mp <= 1.2
    fb = _perturb_inertia(pp.load_robot("five-bar").params, 0.3, 1)
    assert fb.l1 == 0.2 and fb.m1 != 0.4


BAD = [
    ("", "no such study file"),
    ("name = [", "not valid TOML"),
    ("[design]\ncontrollers = ['pid']", "unknown controllers"),
    ("[design.random]\n'plant.mass_scale' = {dist = 'beta'}", "dist one of"),
    ("[design.random]\n'plant.mass_scale' = {dist = 'uniform', low = 1.0}", "missing"),
    ("[design.grid]\n'plant.nope' = [1.0]", "unknown key"),
    ("[design.grid]\n'plant.mass_scale' = 2.0", "non-empty list"),
    ("[design]\nsamples = 0", "integer >= 1"),
    ("[base]\nduration = 'long'", "expected number"),
    ("[oops]\na = 1", "unknown table"),
]


@pytest.mark.parametrize(("text", "pattern"), BAD)
def test_bad_study_files(text, pattern, tmp_path, capsys):
    path = tmp_path / "s.toml"
    if text:
        path.write_text(text)
    with pytest.raises(pp.ConfigError, match=pattern):
        st.Study.from_toml(path)
    assert cli.main(["study", "run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("planar-pm: error:") and pattern in err and "Traceback" not in err


def test_cli_study_run_report_and_interrupt(tmp_path, capsys, monkeypatch):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    assert cli.main(["study", "run", str(path), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "8 runs in" in out and "| ASCTC | 4 | 0 |" in out
    assert "Paired, on the same samples" in out and "/ SCTC's" in out
    assert cli.main(["study", "report", str(tmp_path / "o"), "--metric", "xy_rms"]) == 0
    assert "median xy_rms" in capsys.readouterr().out
    summary = (tmp_path / "o" / "summary.md").read_text()  # a misspelt metric writes nothing
    assert cli.main(["study", "report", str(tmp_path / "o"), "--metric", "xy_rsm"]) == 2
    err = capsys.readouterr().err
    assert "key 'metric': no run has the metric 'xy_rsm'; theirs: " in err and "xy_rms" in err
    assert (tmp_path / "o" / "summary.md").read_text() == summary
    # the random draws (mu, the inertia seed) are not axes: one grid key, one line plot
    names = [f.name for f in st.plots(tmp_path / "o")]
    assert names == ["box_late_joint_rms.png", "vs_plant.payload_mass_late_joint_rms.png"]
    assert cli.main(["study", "report", str(tmp_path)]) == 2
    assert "not a study folder" in capsys.readouterr().err
    other = tmp_path / "other.toml"
    other.write_text(TINY.replace("seed = 7", "seed = 8"))
    assert cli.main(["study", "run", str(other), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "holds another study" in err and "Traceback" not in err
    assert len(st.done_hashes(tmp_path / "o")) == 8  # and nothing of it removed
    # Ctrl-C in the second task (8 runs in tasks of 2): the first task's two runs are
    # kept, the command exits 130, a rerun resumes (run_study calls the back ends'
    # run_batch: the one to replace)
    calls = {"n": 0}
    real = backends.run_batch
    assert real is st.run_batch
    assert [len(t) for t in backends.batches(list(range(8)), 1)] == [2, 2, 2, 2]

    def interrupted(runs, trace_dir=None):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(runs, trace_dir)

    monkeypatch.setattr(backends, "run_batch", interrupted)
    assert cli.main(["study", "run", str(path), "--out", str(tmp_path / "p")]) == 130
    assert "2 finished runs are in" in capsys.readouterr().err
    assert len(st.done_hashes(tmp_path / "p")) == 2
    monkeypatch.setattr(backends, "run_batch", real)
    seen = []
    st.run_study(st.Study.from_toml(path), tmp_path / "q", progress=lambda *a: seen.append(a))
    assert seen[0] == (0, 8, 0) and seen[-1] == (8, 8, 0) and len(seen) == 9
    # the resumed run's bar starts at the 2 done before and counts this session's 6
    assert cli.main(["study", "run", str(path), "--out", str(tmp_path / "p"), "--progress"]) == 0
    res = capsys.readouterr()
    assert "6 runs in" in res.out
    bar = res.err.replace("\r", "\n").strip().splitlines()
    assert any(line.lstrip().startswith("25%") and "2/8" in line for line in bar)
    assert not any("1/8" in line for line in bar)  # no count from 0 through the old runs
    assert "8/8" in bar[-1] and "failed=0" in bar[-1] and "run/s" in bar[-1]


def test_a_dask_local_cluster_gives_the_same_rows(tiny, tmp_path):
    """A real distributed.LocalCluster (processes, 127.0.0.1), through the API's client=."""
    from distributed import Client, LocalCluster

    st.run_study(tiny, tmp_path / "serial")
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
        counts = st.run_study(tiny, tmp_path / "dask", client=client)
    assert counts["run"] == 8 and counts["failed"] == 0
    assert st.study_rows_equal(st.load_rows(tmp_path / "serial"), st.load_rows(tmp_path / "dask"))


@contextlib.contextmanager
def _cluster(n_workers, **config):
    """``dask scheduler`` (``config``: its Dask settings) and ``n_workers`` ``dask worker``
    processes (no nanny) on 127.0.0.1."""
    import os

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).parent / "dask")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [
        subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env={
                **os.environ,
                **{f"DASK_DISTRIBUTED__SCHEDULER__{k.upper()}": v for k, v in config.items()},
            },
            **quiet,
        )
    ]
    try:
        time.sleep(1.0)
        worker = [dask, "worker", address, "--no-nanny", "--nthreads", "1", "--no-dashboard"]
        procs += [subprocess.Popen(worker, **quiet) for _ in range(n_workers)]
        yield address, procs[1:]
    finally:
        for proc in reversed(procs):
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()


def _kill_a_busy_worker(client, workers):
    """SIGKILL (no goodbye to the scheduler) a worker process while it has a task."""
    import os

    procs = {p.pid: p for p in workers}
    pid_of = client.run(os.getpid)  # {worker address: its pid}
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        busy = [w for w, keys in client.processing().items() if keys and w in pid_of]
        if busy and pid_of[busy[0]] in procs:
            proc = procs[pid_of[busy[0]]]
            proc.kill()
            return proc
        time.sleep(0.005)
    raise AssertionError("no worker had a task")


def test_an_existing_cluster_by_its_address(tiny, tmp_path, capsys):
    """``dask scheduler`` and ``dask worker`` as subprocesses; ``--scheduler tcp://...``."""
    with _cluster(1) as (address, _):
        path = tmp_path / "tiny.toml"
        path.write_text(TINY)
        argv = ["study", "run", str(path), "--out", str(tmp_path / "o"), "--scheduler", address]
        assert cli.main(argv) == 0, capsys.readouterr().err
        assert "8 runs in" in capsys.readouterr().out
    st.run_study(tiny, tmp_path / "serial")
    assert st.study_rows_equal(st.load_rows(tmp_path / "o"), st.load_rows(tmp_path / "serial"))


def test_a_worker_killed_mid_study_loses_nothing(tiny, tmp_path):
    """kill -9 of one of two workers while it runs a task: the scheduler gives its
    tasks to the other, every row arrives once, and the rows are the serial ones."""
    from distributed import Client

    longer = st.Study.from_dict(
        {**_dict(tiny), "base": {**tiny.base, "duration": 0.6}, "design": _design(tiny)}
    )
    out = tmp_path / "o"
    with _cluster(2) as (address, workers), Client(address, timeout="10s") as client:
        client.wait_for_workers(2, timeout=30)
        result = {}
        thread = threading.Thread(
            target=lambda: result.update(st.run_study(longer, out, client=client))
        )
        thread.start()
        deadline = time.monotonic() + 60
        while len(st.done_hashes(out)) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        killed = _kill_a_busy_worker(client, workers)
        thread.join(timeout=120)
        assert not thread.is_alive()
    assert killed.wait(timeout=5) == -signal.SIGKILL
    assert 2 <= len(st.done_hashes(out)) and result == {
        "total": 8,
        "skipped": 0,
        "run": 8,
        "failed": 0,
    }
    st.run_study(longer, tmp_path / "serial")
    assert st.study_rows_equal(st.load_rows(out), st.load_rows(tmp_path / "serial"))


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path, capsys):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    argv = [
        "study",
        "run",
        str(path),
        "--out",
        str(tmp_path / "o"),
        "--scheduler",
        "tcp://127.0.0.1:9",
    ]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "key '--scheduler': cannot reach tcp://127.0.0.1:9" in err and "Traceback" not in err


def test_joint_keys_and_the_report_plots(tmp_path, capsys):
    s = st.Study.from_dict(
        {
            "name": "joint",
            "base": {"preset": "paper", "duration": 0.12},
            "design": {
                "controllers": ["sctc", "asctc"],
                "grid": {
                    "controller_params.mu+controller_params.eta": [1e-3, 1e3],
                    "plant.payload_mass+plant.mass_scale": [[0.0, 1.0], [1.0, 1.2]],
                },
            },
            "report": {"transient": 0.05},
        }
    )
    runs = st.configs(s)
    asctc = [r for r in runs if r["controller"] == "asctc"][-1]["settings"]
    assert asctc["controller_params.mu"] == asctc["controller_params.eta"] == 1e3
    assert asctc["plant.payload_mass"] == 1.0 and asctc["plant.mass_scale"] == 1.2
    st.run_study(s, tmp_path)
    files = st.plots(tmp_path)
    assert [f.name for f in files] == ["box_late_joint_rms.png", "heatmap_late_joint_rms.png"]
    from matplotlib.image import imread

    for f in files:
        img = imread(f)
        assert img.shape[0] > 200 and len(np.unique(img.reshape(-1, img.shape[2]), axis=0)) > 50
    with pytest.raises(pp.ConfigError, match="expected number"):
        st.Study.from_dict(
            {"design": {"grid": {"plant.payload_mass+plant.mass_scale": [["a", 1]]}}}
        )
    assert cli.main(["study", "report", str(tmp_path)]) == 0
    assert "heatmap_late_joint_rms.png" in capsys.readouterr().out
    # a third swept key: one heatmap panel per value of it
    wide = dict(s.grid, **{"controller_params.width": [0.25, 0.5]})
    three = st.Study.from_dict({**_dict(s), "design": {**_design(s), "grid": wide}})
    st.run_study(three, tmp_path / "three")
    heat = st.plots(tmp_path / "three")[1]
    assert imread(heat).shape[1] > 1.5 * imread(files[1]).shape[1]


def _row(controller, sample, **metrics):
    return Row(
        hash=f"{controller}{sample}",
        controller=controller,
        grid_point=0,
        sample=sample,
        replicate=0,
        seed=1,
        varied={},
        status="completed",
        message="",
        metrics=metrics,
        wall_time=0.1,
    )


def test_the_paired_table_pairs_by_sample():
    rows = [
        _row(c, k, m=v)
        for c, vals in (("ctc", [1.0, 2.0, 4.0, 3.0]), ("sctc", [0.5, 3.0, 2.0, 1.5]))
        for k, v in enumerate(vals)
    ]
    rows[-1] = _row("sctc", 3, m=float("nan"))  # a failed run's metric: its pair is left out
    lines = summary._paired_table(rows, "m")
    assert lines[-1].startswith("| SCTC | 3 | 0.500 |") and "| 2/3 |" in lines[-1]
    assert summary.paired_ratios(rows, "m")["sctc"].tolist() == [0.5, 1.5, 0.5]
    assert summary._paired_table(rows[:4], "m") == []  # one controller: no pairs


STUDIES = sorted((Path(__file__).resolve().parents[1] / "studies").glob("*.toml"))
SIZES = {
    "asctc_vs_sctc": 240,
    "identified_3rrr": 80,
    "identified_five_bar": 80,
    "robustness_3rrr": 600,
    "robustness_five_bar": 600,
}


@pytest.mark.parametrize("path", STUDIES, ids=[p.stem for p in STUDIES])
def test_the_shipped_studies_load_and_a_tiny_version_runs(path, tmp_path):
    """Each study of ``studies/`` as shipped (its size, as its README numbers say) and
    cut to its first grid point, one sample and 0.1 s, run to completed rows."""
    import dataclasses

    s = st.Study.from_toml(path)
    assert len(st.configs(s)) == SIZES[path.stem]
    tiny = dataclasses.replace(
        s,
        base={**s.base, "duration": 0.1},
        grid={k: v[:1] for k, v in s.grid.items()},
        samples=1,
        transient=0.05,
    )
    counts = st.run_study(tiny, tmp_path)
    assert counts["run"] == len(s.controllers) and counts["failed"] == 0
    summary = st.report(tmp_path)
    assert "Paired" in summary
    # titled by the study's name, not the folder's; the metric with its unit
    assert summary.startswith(f"# Study {s.name}: "), summary[:80]
    assert "| median late_joint_rms [rad] |" in summary, summary[:300]  # revolute actuators


def test_metric_units_follow_the_robot():
    assert st.metric_unit("late_joint_rms", {"robot": "3-RPR"}) == "m"
    assert st.metric_unit("tau_max", {"robot": "3-RPR"}) == "N"
    assert st.metric_unit("joint2_max", {"robot": "five-bar"}) == "rad"
    assert st.metric_unit("tau_max") == "N m"  # default robot: the 3-RRR
    assert st.metric_unit("xy_rms", {"robot": "3-RPR"}) == "m"
    assert st.metric_unit("energy") == "J" and st.metric_unit("wall_time") == "s"
    assert st.metric_unit("late_sync_rms", {"robot": "missing.urdf"}) == "rad or m"


def test_a_task_that_keeps_losing_its_worker_is_a_row_and_runs_again_on_resume(tiny, tmp_path):
    """With ``allowed-failures = 0`` a task whose worker dies fails at once (KilledWorker):
    it is a failed row, kept as ``<hash>.lost.parquet``, and the next run of the study
    runs it again and replaces the row."""
    from distributed import Client

    # runs long enough (2 s each) that some are still running when the first is
    # done, also on a loaded machine (with 0.6 s runs the study could finish
    # before a busy worker was found)
    longer = st.Study.from_dict(
        {**_dict(tiny), "base": {**tiny.base, "duration": 2.0}, "design": _design(tiny)}
    )
    out = tmp_path / "o"
    with (
        _cluster(2, allowed_failures="0") as (address, workers),
        Client(address, timeout="10s") as client,
    ):
        client.wait_for_workers(2, timeout=30)
        result = {}
        thread = threading.Thread(
            target=lambda: result.update(st.run_study(longer, out, client=client))
        )
        thread.start()
        deadline = time.monotonic() + 60
        while len(st.done_hashes(out)) < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        _kill_a_busy_worker(client, workers)
        thread.join(timeout=120)
        assert not thread.is_alive()
        assert result["run"] == 8 and result["failed"] >= 1
        rows = st.load_rows(out)
        lost = [r for r in rows if r["status"] == "failed"]
        assert len(rows) == 8 and len(lost) == result["failed"]
        assert all("task failed: KilledWorker" in r["message"] for r in lost)
        assert len(list((out / "runs").glob("*.lost.parquet"))) == len(lost)
        table = st.report(out).split("\n\n")[1].splitlines()[2:]  # controller | runs | failed
        assert sum(int(row.split("|")[3]) for row in table) == len(lost), table
        again = st.run_study(longer, out, client=client)  # the lost ones only
    assert again == {"total": 8, "skipped": 8 - len(lost), "run": len(lost), "failed": 0}
    assert not list((out / "runs").glob("*.lost.parquet"))
    st.run_study(longer, tmp_path / "serial")
    assert st.study_rows_equal(st.load_rows(out), st.load_rows(tmp_path / "serial"))


def test_inertia_perturbation_of_a_robot_from_files_is_refused_when_read(tmp_path):
    """A URDF robot has no parameters to perturb: the study file's check says so
    (it crashed the serial study with a TypeError, and lost every Dask row)."""
    from planar_pm.robots import five_bar

    toml = tmp_path / "s.toml"
    toml.write_text(
        f'name = "s"\n[base]\nrobot = "{five_bar.URDF_PATH}"\nduration = 0.1\n'
        '"trajectory.center" = [0.125, 0.3]\n"trajectory.radius" = 0.01\n'
        '[design]\ncontrollers = ["ctc"]\nsamples = 1\n'
        '[design.random]\n"plant.inertia_perturbation" = 0.2\n'
    )
    with pytest.raises(pp.ConfigError, match="perturbs a robot kind's parameters"):
        st.Study.from_toml(toml)
    with pytest.raises(pp.ConfigError, match="no parameters to perturb"):
        _perturb_inertia(None, 0.2, 1)


# -- the package, its records, and a folder of the code before it --------------------------

NAMES = [
    "DISTRIBUTIONS",
    "FORMAT",
    "INERTIA_KEY",
    "Study",
    "configs",
    "done_hashes",
    "load_rows",
    "metric_unit",
    "plots",
    "report",
    "run_batch",
    "run_one",
    "run_study",
    "study_rows_equal",
]


def test_the_package_exports_the_names_of_the_module_it_was():
    assert st.__all__ == sorted(st.__all__) == NAMES
    assert pp.study is st
    for name in NAMES:
        obj = getattr(st, name)
        assert obj is not None, name
        if callable(obj):  # defined in one of the package's modules, not in __init__
            assert obj.__module__.startswith("planar_pm.study."), (name, obj.__module__)
    assert st.Study is design.Study and st.load_rows is storage.load_rows


def test_runs_are_records_and_configs_their_dicts(tiny):
    runs = design.runs(tiny)
    dicts = st.configs(tiny)
    assert dicts == [r.to_dict() for r in runs]
    assert list(dicts[0]) == [
        "settings",
        "varied",
        "controller",
        "grid_point",
        "sample",
        "replicate",
        "seed",
        "transient",
        "hash",
    ]
    for run in runs:
        assert Run.from_dict(run.to_dict()) == run
        fields = {k: v for k, v in run.to_dict().items() if k != "hash"}
        assert Run.create(**fields).hash == run.hash  # the hash is of everything else
    with pytest.raises(pp.ConfigError, match="key 'hash': missing: not a run"):
        st.run_one({k: v for k, v in dicts[0].items() if k != "hash"})
    with pytest.raises(pp.ConfigError, match="key 'seed': expected an integer >= 0, got -1"):
        Run.from_dict({**dicts[0], "seed": -1})
    with pytest.raises(pp.ConfigError, match="key 'settings': expected a dict"):
        Run.from_dict({**dicts[0], "settings": None})


def test_a_row_is_a_record_with_its_columns_in_one_place():
    run = Run.create(
        settings={"preset": "paper"},
        varied={"start.X0": [1.0, 2.0, 0.0], "plant.payload_mass": 0.5},
        controller="ctc",
        grid_point=1,
        sample=2,
        replicate=0,
        seed=9,
        transient=None,
    )
    row = Row.of(run, "completed", "", {"joint_rms": 0.1, "tau_max": 2.0}, wall_time=0.5)
    columns = row.to_dict()
    assert list(columns) == [
        *records.RUN_COLUMNS,
        "x:start.X0",
        "x:plant.payload_mass",
        "status",
        "message",
        "joint_rms",
        "tau_max",
        "wall_time",
    ]
    assert Row.from_dict(columns) == row and list(Row.from_dict(columns).to_dict()) == list(columns)
    assert row.value("tau_max") == 2.0 and row.value("x:plant.payload_mass") == 0.5
    assert row.value("status") == "completed" and row.value("lost") is None
    assert row.value("late_joint_rms") is None
    lost = backends._lost(run, RuntimeError("gone"))
    assert lost.to_dict()["lost"] is True and lost.metrics == {} and np.isnan(lost.wall_time)
    assert lost.message == "task failed: RuntimeError: gone" and Row.from_dict(lost.to_dict()).lost
    for change, pattern in (
        ({"status": None}, "key 'status': missing"),
        ({"status": "done"}, "'done' is no status. Known: completed, failed, interrupted"),
        ({"grid_point": -1}, "key 'grid_point': expected an integer >= 0, got -1"),
        ({"hash": 7}, "key 'hash': expected a non-empty string, got 7"),
        ({"lost": "yes"}, "key 'lost': expected true or false, got 'yes'"),
        ({"wall_time": "1 s"}, "key 'wall_time': expected seconds"),
    ):
        bad = {**columns, **change}
        bad = {k: v for k, v in bad.items() if v is not None}
        with pytest.raises(pp.ConfigError, match=pattern):
            Row.from_dict(bad)


def test_a_definition_round_trips_through_study_json(tiny, tmp_path):
    import json

    data = json.loads(tiny.to_json())
    assert data["format"] == st.FORMAT
    assert design.Study.from_definition(data) == tiny
    for change, pattern in (
        ({"samples": "2"}, "study.json: key 'samples': expected an integer, got '2'"),
        ({"transient": True}, "key 'transient': expected a time"),
        ({"grid": []}, "key 'grid': expected an object"),
    ):
        with pytest.raises(pp.ConfigError, match=pattern):
            design.Study.from_definition({**data, **change})
    with pytest.raises(pp.ConfigError, match="key 'seed': missing"):
        design.Study.from_definition({k: v for k, v in data.items() if k != "seed"})
    # in a folder: the reader's message names the file
    (tmp_path / "runs").mkdir()
    (tmp_path / "study.json").write_text(json.dumps({**data, "controllers": "ctc"}))
    with pytest.raises(pp.ConfigError, match=r"study.json is not a study definition \(key 'con"):
        st.load_rows(tmp_path)


def test_a_parquet_table_that_is_not_a_row_is_refused(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    (tmp_path / "runs").mkdir()
    pq.write_table(
        pa.Table.from_pylist([{"hash": "ab12", "controller": "ctc"}]),
        tmp_path / "runs" / "ab12.parquet",
    )
    with pytest.raises(
        pp.ConfigError, match=r"runs/ab12.parquet is not one run's row \(key 'grid_point"
    ):
        st.load_rows(tmp_path)


#: The study of ``tests/data/study_v1``, a folder that planar_pm/study.py wrote before it
#: became a package (commit b845a2b): it ran all four runs, then the second run's row
#: was replaced by a lost task's row (``_lost``) and the first run's row deleted (a
#: run in flight), and ``report`` wrote ``summary.md`` and ``results.parquet``;
#: ``tests/data/study_v1_rows.json`` is what its ``load_rows`` returned.
V1 = """
name = "v1"
[base]
preset = "paper"
duration = 0.05
[design]
controllers = ["sctc", "asctc"]
seed = 3
samples = 1
[design.grid]
"start.X0" = [[3.0, 3.0, 0.0], [0.528, 0.368, 1.5708]]
"plant.payload_mass+plant.mass_scale" = [[0.5, 1.1]]
[design.random]
"controller_params.mu" = {dist = "uniform", low = 1.0, high = 10.0}
"plant.inertia_perturbation" = 0.1
[report]
transient = 0.02
"""
DATA = Path(__file__).resolve().parent / "data"


def _same(a, b):
    """Rows or tables equal value for value, NaN equal to NaN (JSON writes both 'NaN')."""
    import json

    return json.dumps(a) == json.dumps(b)


@pytest.mark.generated_numbers
def test_a_folder_written_before_the_package_is_read_and_resumed(tmp_path):
    import json
    import shutil

    import pyarrow.parquet as pq

    old = DATA / "study_v1"
    out = tmp_path / "v1"
    shutil.copytree(old, out)
    (tmp_path / "v1.toml").write_text(V1)
    study = st.Study.from_toml(tmp_path / "v1.toml")
    assert study.to_json() == (old / "study.json").read_text()  # the same study: resumable
    runs = st.configs(study)
    hashes = ["582410137906317e", "e30953f685eafb01", "aea8b60316e8131d", "f2889e734e300ae4"]
    assert [r["hash"] for r in runs] == hashes  # the old hashes, in the old order
    # read: the rows, their columns in their order, and the report of the old code
    expected = json.loads((DATA / "study_v1_rows.json").read_text())
    rows = st.load_rows(out)
    assert _same(rows, expected) and [list(r) for r in rows] == [list(r) for r in expected]
    assert st.done_hashes(out) == set(hashes[2:])
    assert st.report(out) == (old / "summary.md").read_text()
    new, before = pq.read_table(out / "results.parquet"), pq.read_table(old / "results.parquet")
    assert new.schema == before.schema and _same(new.to_pylist(), before.to_pylist())
    assert [f.name for f in st.plots(out)] == ["box_late_joint_rms.png"]
    # a row written now has the old row's columns, types and (to the last digits) numbers
    again = tmp_path / "again"
    (again / "runs").mkdir(parents=True)
    storage.write_row(again, Row.from_dict(st.run_one(runs[2])))
    storage.write_row(again, backends._lost(Run.from_dict(runs[1]), RuntimeError("worker gone")))
    for name in (f"{hashes[2]}.parquet", f"{hashes[1]}.lost.parquet"):
        a, b = pq.read_table(again / "runs" / name), pq.read_table(old / "runs" / name)
        assert a.schema == b.schema, name
    fresh = pq.read_table(again / "runs" / f"{hashes[2]}.parquet").to_pylist()[0]
    stored = expected[1]
    for k, v in stored.items():
        if k == "wall_time":
            continue
        if isinstance(v, float):
            assert fresh[k] == pytest.approx(v, rel=1e-9, abs=1e-15), k
        else:
            assert fresh[k] == v, k
    lost = pq.read_table(again / "runs" / f"{hashes[1]}.lost.parquet").to_pylist()
    assert _same(lost, pq.read_table(old / "runs" / f"{hashes[1]}.lost.parquet").to_pylist())
    # resumed: the missing run and the lost one run again (both unreachable: failed rows)
    assert st.run_study(study, out) == {"total": 4, "skipped": 2, "run": 2, "failed": 2}
    assert st.done_hashes(out) == set(hashes) and not list((out / "runs").glob("*.lost.*"))
    rows = st.load_rows(out)
    assert [r["hash"] for r in rows] == hashes and _same(rows[2:], expected[1:])
    assert [r["status"] for r in rows[:2]] == ["failed", "failed"]
    assert "unreachable" in rows[1]["message"] and "lost" not in rows[1]
