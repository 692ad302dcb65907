"""The command line on every robot kind: demo, simulate, info, replay, urdf."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.app import cli

ROOT = Path(__file__).resolve().parent.parent


def _scene_paths(html: Path) -> str:
    """The scene paths of an exported meshcat page (its commands are msgpacked)."""
    import base64

    import umsgpack

    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html.read_text())
    return " ".join(umsgpack.unpackb(base64.b64decode(b)).get("path", "") for b in blobs)


def test_demo_five_bar_writes_everything(tmp_path, capsys):
    out = tmp_path / "fb"
    argv = ["demo", "--robot", "five-bar", "--out", str(out), "--duration", "0.2"]
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "| controller | window | joint RMS e1/e2 [mrad] |" in text
    for name in ("ctc.npz", "sctc.npz", "asctc.npz", "metrics.md", "metrics.csv"):
        assert (out / name).is_file(), name
    for name in ("figure5.png", "figure6.png", "figure7.png", "figure8.png", "replay.html"):
        assert (out / name).is_file(), name
    res = pp.SimResult.load(out / "sctc.npz")
    assert res.robot().kind == "five-bar" and res.q_a.shape[1] == 2 and res.X.shape[1] == 2
    assert "phi" not in (out / "metrics.md").read_text()
    assert "leg1_distal" in _scene_paths(out / "replay.html")
    header = (out / "metrics.csv").read_text().splitlines()[0]
    assert header.startswith("controller,window,joint1_rms_rad,joint2_rms_rad,joint1_max_rad")


def test_simulate_3rpr_and_its_sized_keys(tmp_path, capsys):
    argv = ["simulate", "--robot", "3-RPR", "--controller", "ctc", "--duration", "0.1"]
    assert cli.main([*argv, "--out", str(tmp_path / "o"), "--no-figures"]) == 0
    res = pp.SimResult.load(tmp_path / "o" / "ctc.npz")
    assert res.robot().kind == "3-RPR"
    assert res.meta["effort_units"] == ["N", "N", "N"]
    assert "[mm]" in (tmp_path / "o" / "metrics.md").read_text()
    bad = [*argv, "--set", "start.X0=[0.5, 0.3]", "--out", str(tmp_path / "p")]
    assert cli.main(bad) == 2
    err = capsys.readouterr().err
    assert "key 'start.X0': expected 3 numbers, one per task coordinates (x, y, phi)" in err
    # a payload at the five-bar's end point (it has no platform: the generic one)
    ok = ["simulate", "--robot", "five-bar", "--controller", "ctc", "--duration", "0.05"]
    ok += ["--set", "plant.payload_mass=0.1", "--no-figures"]
    assert cli.main([*ok, "--out", str(tmp_path / "q")]) == 0
    plant = pp.SimResult.load(tmp_path / "q" / "ctc.npz").robot()
    base = pp.load_robot("five-bar")
    assert plant.inertial_parameters()[0::10].sum() == pytest.approx(
        base.inertial_parameters()[0::10].sum() + 0.1
    )
    bad = ["simulate", "--robot", "five-bar", "--set", "plant.payload_mass=-1.0"]
    assert cli.main([*bad, "--out", str(tmp_path / "q2")]) == 2
    assert "a payload must be >= 0" in capsys.readouterr().err
    bad = ["simulate", "--robot", "five-bar", "--preset", "paper"]
    assert cli.main([*bad, "--out", str(tmp_path / "r")]) == 2
    assert "preset 'paper' is the paper's 3-RRR; for five-bar use 'demo'" in capsys.readouterr().err


def test_info_on_each_kind(capsys):
    assert cli.main(["info", "--robot", "five-bar", "--samples", "9"]) == 0
    out = capsys.readouterr().out
    assert "gravity: (0, -9.81, 0) m/s^2" in out and "task: leg1_tip (x, y)" in out
    residual = float(re.search(r"max closure residual .*= (\S+) m", out).group(1))
    assert residual <= 1e-12
    assert cli.main(["info", "--robot", "3-RPR", "--samples", "9"]) == 0
    assert "leg1_slider, leg2_slider, leg3_slider (m, m, m)" in capsys.readouterr().out
    assert cli.main(["info", "--robot", "4-RRR"]) == 2
    assert "unknown robot kind. Available: 3-RRR, 3-RPR, five-bar" in capsys.readouterr().err


def test_info_on_a_urdf_with_its_loop_file(capsys):
    urdf, loops = ROOT / "urdf" / "five_bar.urdf", ROOT / "urdf" / "five_bar.yaml"
    assert cli.main(["info", "--robot", str(urdf), "--loops", str(loops), "--samples", "3"]) == 0
    out = capsys.readouterr().out
    assert "ParallelRobot('five_bar', kind='urdf'" in out and "holding effort" in out


def test_replay_draws_the_recorded_robot(tmp_path, capsys):
    r = pp.load_robot("3-RPR")
    d = r.defaults
    res = pp.simulate(pp.Plant(r), pp.CTC(r), d.demo, 0.1, X0=d.start)
    res.save(tmp_path / "run.npz")
    assert cli.main(["replay", str(tmp_path / "run.npz"), "--html", str(tmp_path / "r.html")]) == 0
    assert "leg1_piston" in _scene_paths(tmp_path / "r.html")
    from planar_pm.viz.visualization import Visualizer

    with Visualizer.for_result([res], quiet=True) as viz:
        assert viz.robot.kind == "3-RPR"


def test_urdf_goes_to_stdout_and_never_into_the_package(tmp_path, capsys):
    files = [ROOT / "urdf" / n for n in ("planar_3rrr.urdf", "planar_3rrr.yaml")]
    before = [f.read_bytes() for f in files]
    assert cli.main(["urdf", "--payload", "5"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("<?xml") and 'value="8.84"' in out
    assert [f.read_bytes() for f in files] == before
    assert cli.main(["urdf", "--robot", "five-bar", "--out", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert cli.main(["urdf", "--robot", "five-bar", "--payload", "1"]) == 2


def test_working_mode_of_the_reference_reaches_the_plant():
    """JointReference(modes=...) assembles the plant in that mode (was: the default)."""
    robot = pp.RRR3Robot.paper()
    ref = pp.JointReference(robot, pp.Circle.paper(), modes=[-1, 1, 1])
    X0 = pp.Circle.paper().position(0.0)
    assert robot.in_workspace(X0, [-1, 1, 1])
    res = pp.simulate(pp.Plant(robot), pp.CTC(robot), ref, 0.2, X0=X0)
    assert res.status == "completed"
    assert np.abs(res.e[0]).max() < 1e-9
    assert np.abs(res.e).max() < 1e-2  # the transient of starting at rest; the bug: 2.3 rad


@pytest.mark.parametrize("name", ["3-RPR", "five-bar"])
def test_plain_callable_trajectory(name):
    r = pp.load_robot(name)
    circle = r.defaults.demo

    def path(t: float):
        return circle.position(t)  # a function of a scalar time only

    res = pp.simulate(pp.Plant(r), pp.CTC(r), path, 0.2, X0=r.defaults.start)
    exact = pp.JointReference(r, circle).tabulate(res.t)
    np.testing.assert_allclose(res.q_ref, exact.q, atol=1e-12)
    np.testing.assert_allclose(res.qd_ref, exact.qd, atol=1e-9)
    np.testing.assert_allclose(res.qdd_ref, exact.qdd, atol=1e-6)


def test_demo_all_runs_every_kind_but_the_paper_robot(tmp_path):
    argv = ["demo", "--robot", "all", "--out", str(tmp_path), "--duration", "0.05"]
    assert cli.main([*argv, "--no-figures", "--no-replay"]) == 0
    kinds = [k for k in pp.robots.KINDS if k != "3-RRR"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(k.lower() for k in kinds)
    for k in kinds:
        assert pp.SimResult.load(tmp_path / k.lower() / "ctc.npz").robot().kind == k


def test_simulate_a_robot_from_its_files(tmp_path, capsys):
    urdf = str(ROOT / "urdf" / "five_bar.urdf")
    base = ["simulate", "--robot", urdf, "--controller", "ctc", "--duration", "0.3", "--no-figures"]
    assert cli.main([*base, "--out", str(tmp_path / "a")]) == 2
    assert (
        "has no demo path: give trajectory.center and trajectory.radius" in capsys.readouterr().err
    )
    path = ["--set", "trajectory.center=[0.125, 0.3]", "--set", "trajectory.radius=0.03"]
    assert cli.main([*base, *path, "--out", str(tmp_path / "b")]) == 0
    res = pp.SimResult.load(tmp_path / "b" / "ctc.npz")
    assert res.robot().kind == "urdf" and res.meta["robot"]["urdf_path"] == urdf
    # the controller starts in the plant's assembly mode: it tracks from the first step
    assert np.abs(res.e).max() < 0.02
    bad = [*base, *path, "--set", "plant.mass_scale=1.2", "--out", str(tmp_path / "c")]
    assert cli.main(bad) == 2
    assert "robot from files: no parameters to scale" in capsys.readouterr().err
