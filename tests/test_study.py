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
    p = pp.RobotParams.paper()
    a = st._perturb_inertia(p, 0.2, 5)
    assert a == st._perturb_inertia(p, 0.2, 5) and a != st._perturb_inertia(p, 0.2, 6)
    for name in ("m1", "m2", "I1", "I2"):
        ratio = np.array(getattr(a, name)) / np.array(getattr(p, name))
        assert np.all((0.8 <= ratio) & (ratio <= 1.2)) and not np.allclose(ratio, 1.0)
    assert a.l1 == p.l1 and 0.8 <= a.mp / p.mp <= 1.2
    fb = st._perturb_inertia(pp.load_robot("five-bar").params, 0.3, 1)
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
    # Ctrl-C after two runs: they are kept, the command exits 130, a rerun resumes
    calls = {"n": 0}
    real = st.run_one

    def interrupted(run, trace_dir=None):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(run, trace_dir)

    monkeypatch.setattr(st, "run_one", interrupted)
    assert cli.main(["study", "run", str(path), "--out", str(tmp_path / "p")]) == 130
    assert "2 finished runs are in" in capsys.readouterr().err
    assert len(st.done_hashes(tmp_path / "p")) == 2
    monkeypatch.setattr(st, "run_one", real)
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


def test_the_paired_table_pairs_by_sample():
    rows = [
        {"controller": c, "grid_point": 0, "sample": k, "replicate": 0, "m": v}
        for c, vals in (("ctc", [1.0, 2.0, 4.0, 3.0]), ("sctc", [0.5, 3.0, 2.0, 1.5]))
        for k, v in enumerate(vals)
    ]
    rows[-1]["m"] = float("nan")  # a failed run's metric: its pair is left out
    lines = st._paired(rows, "m")
    assert lines[-1].startswith("| SCTC | 3 | 0.500 |") and "| 2/3 |" in lines[-1]
    assert st._paired_ratios(rows, "m")["sctc"].tolist() == [0.5, 1.5, 0.5]


STUDIES = sorted((Path(__file__).resolve().parents[1] / "studies").glob("*.toml"))
SIZES = {"asctc_vs_sctc": 240, "robustness_3rrr": 600, "robustness_five_bar": 600}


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

    longer = st.Study.from_dict(
        {**_dict(tiny), "base": {**tiny.base, "duration": 0.6}, "design": _design(tiny)}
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
        while len(st.done_hashes(out)) < 2 and time.monotonic() < deadline:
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
        st._perturb_inertia(None, 0.2, 1)
