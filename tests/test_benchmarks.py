"""The benchmark scripts run (smoke test: tiny sizes, results to a temporary folder).

They measure time and assert nothing about it; this only keeps them working.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"


@pytest.mark.parametrize(
    ("script", "args", "result"),
    [
        ("bench_kinematics.py", [], "kinematics.json"),
        ("bench_dynamics.py", ["--states", "4", "--no-readme"], "dynamics.json"),
        ("bench_simulation.py", ["--duration", "0.2"], "simulation.json"),
        ("bench_kinds.py", ["--states", "3", "--run-seconds", "0.05", "--no-readme"], "kinds.json"),
        ("bench_study.py", ["--runs", "4", "--seconds", "0.05", "--paper-runs", "1"], "study.json"),
        ("bench_analysis.py", ["--resolution", "24", "--calls", "4"], "analysis.json"),
        ("bench_derivatives.py", ["--states", "2"], "derivatives.json"),
        ("bench_envs.py", ["--envs", "2", "--steps", "5", "--repeat", "1"], "envs.json"),
        (
            "bench_closed_loop.py",
            ["--seconds", "0.05", "--repeat", "1", "--runs", "2", "--batch-seconds", "0.05"],
            "closed_loop.json",
        ),
    ],
)
def test_benchmark_runs(tmp_path, script, args, result):
    env = {**os.environ, "PLANAR_PM_BENCH_RESULTS": str(tmp_path)}
    res = subprocess.run(
        [sys.executable, str(BENCH / script), *args], capture_output=True, text=True, env=env
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert "| " in res.stdout  # printed its table
    data = json.loads((tmp_path / result).read_text())
    assert data["machine"]["pin"].startswith("4.")
    if script == "bench_kinds.py":  # every kind measured, and the projection exact
        from planar_pm.robots import KINDS

        assert [k["kind"] for k in data["kinds"]] == list(KINDS)
        assert all(k["qdd_rel_error"] < 1e-10 for k in data["kinds"])
    if script == "bench_closed_loop.py":  # every kind, both paths, the batch and the profile
        assert sorted(data["kinds"]) == sorted(["3-RRR", "3-RPR", "five-bar"])
        for k in data["kinds"].values():
            assert set(k["period_us"]) >= {"ctc_before", "ctc_after", "slotine_li_after"}
            assert len(k["plant_profile_ns"]) == 8
        assert len(data["batch"]["runs_per_minute"]) == 4
