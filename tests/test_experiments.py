"""Presets, metrics, tables, figures and the configuration of runs."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

import planar_pm as pp
from planar_pm import config, experiments, figures


@pytest.fixture(scope="module")
def short_runs():
    p = experiments.preset("paper")
    from dataclasses import replace

    p = replace(p, duration=0.3)
    return p, experiments.run(p)


def test_presets():
    ps = experiments.presets()
    assert list(ps) == ["paper", "authors", "model_error"]
    paper, authors, me = ps["paper"], ps["authors"], ps["model_error"]
    assert paper.trajectory == pp.Circle.paper() and paper.friction == pp.Friction.paper()
    np.testing.assert_allclose(paper.X0, [0.528, 0.368, np.pi / 2])
    assert paper.duration == 20.0 and paper.period == pytest.approx(6.0)
    assert authors.trajectory.phi == pytest.approx(np.pi / 12)
    assert authors.friction == pp.Friction.authors()
    np.testing.assert_array_equal(authors.disturbance(1.0), [0.001] * 3)
    assert me.plant_params.mp == pytest.approx(5.84)
    assert me.plant_params.m1[0] == pytest.approx(1.2 * 5.12)
    assert me.controller_kwargs["asctc"] == {"mu": 2000.0, "eta": 2000.0}
    with pytest.raises(pp.InvalidInputError, match="unknown preset. Available: paper, authors"):
        experiments.preset("nope")
    with pytest.raises(pp.InvalidInputError, match="unknown controller. Available: ctc, sctc"):
        experiments.make_controller("pid", pp.Robot.paper(), 1e-3)


def test_run_and_metrics(short_runs):
    p, results = short_runs
    assert set(results) == {"ctc", "sctc", "asctc"}
    r = results["sctc"]
    assert r.meta["preset"] == "paper" and r.controller == "sctc"
    m = experiments.metrics(r)
    np.testing.assert_allclose(m.joint_rms, np.sqrt((r.e**2).mean(axis=0)))
    np.testing.assert_allclose(m.xy_max, np.abs(r.X_error[:, :2]).max(axis=0))
    np.testing.assert_allclose(m.sync_rms, np.sqrt((r.sync**2).mean(axis=0)))
    late = experiments.metrics(r, t_from=0.2)
    np.testing.assert_allclose(late.joint_max, np.abs(r.e[r.t >= 0.2]).max(axis=0))
    rows = experiments.all_metrics(results, period=0.1)
    assert [m.window for m in rows] == ["all"] * 3 + ["after first period"] * 3
    assert len(experiments.all_metrics(results, period=6.0)) == 3  # run shorter than a lap


def test_tables(short_runs):
    _, results = short_runs
    rows = experiments.all_metrics(results, 0.1)
    md = experiments.markdown_table(rows)
    assert md.splitlines()[0].startswith("| controller | window | joint RMS")
    assert "| CTC | all |" in md and "| ASCTC | after first period |" in md
    table = list(csv.DictReader(io.StringIO(experiments.csv_text(rows))))
    assert len(table) == 6
    assert float(table[0]["joint1_rms_rad"]) == pytest.approx(rows[0].joint_rms[0], rel=1e-8)


def test_figures_are_written(tmp_path, short_runs):
    _, results = short_runs
    paths = figures.save_all(results, tmp_path, "test")
    assert [p.name for p in paths] == [f"figure{k}.png" for k in (5, 6, 7, 8)]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 20000
    with pytest.raises(pp.InvalidInputError, match="figure8 needs an ASCTC result"):
        figures.figure8(results["ctc"])


def test_config_file_and_flags(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(
        'preset = "authors"\ncontroller = "sctc"\nduration = 2.5\n'
        "[trajectory]\nradius = 0.02\n"
        "[plant]\npayload_mass = 1.0\nfriction = {coulomb = 0.1}\n"
        "[controller_params]\nsigma = 0.5\n"
    )
    settings = config.load_toml(path)
    key, value = config.parse_set("controller_params.Kp=80")
    settings[key] = value
    p, controller = config.build(settings)
    assert controller == "sctc" and p.duration == 2.5
    assert p.trajectory.radius == 0.02 and p.trajectory.phi == pytest.approx(np.pi / 12)
    assert p.friction.coulomb == 0.1 and p.friction.viscous == 0.5  # rest from the preset
    assert p.plant_params.mp == pytest.approx(4.84)
    assert p.controller_kwargs["sctc"] == {"sigma": 0.5, "Kp": 80.0}
    assert config.parse_set("controller=ctc") == ("controller", "ctc")
    assert config.parse_set("start.X0=[0.5, 0.3, 0.1]") == ("start.X0", [0.5, 0.3, 0.1])


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("duratoin = 3.0", r"key 'duratoin': unknown key. Known keys: preset"),
        ('duration = "long"', r"key 'duration': expected number, got 'long'"),
        ("[trajectory]\ncenter = [0.5]", r"key 'trajectory.center': expected two numbers"),
        ("[plant]\nfriction = {coulomb = true}", r"key 'plant.friction.coulomb': expected number"),
        ("duration = ", r"not valid TOML"),
    ],
)
def test_config_errors(tmp_path, text, pattern):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(pp.ConfigError, match=pattern):
        config.load_toml(path)


def test_config_build_errors():
    with pytest.raises(pp.ConfigError, match="unknown controller 'pid'. Available: ctc"):
        config.build({"controller": "pid"})
    with pytest.raises(pp.ConfigError, match="'controller_params.sigma': not a parameter of ctc"):
        config.build({"controller": "ctc", "controller_params.sigma": 0.1})
    with pytest.raises(pp.ConfigError, match="expected KEY=VALUE"):
        config.parse_set("duration")
    with pytest.raises(pp.ConfigError, match="no such file"):
        config.load_toml("/nonexistent/run.toml")
