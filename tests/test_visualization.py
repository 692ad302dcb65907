"""Meshcat replay: the exported HTML is standalone and animated, and a browser
shows the robot in it (headless Chromium, compared with an empty scene)."""

from __future__ import annotations

import base64
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import umsgpack

import planar_pm as pp
from planar_pm import cli
from planar_pm.visualization import Visualizer


@pytest.fixture(scope="module")
def runs(robot):
    circle = pp.Circle.paper()
    out = []
    for ctl in (pp.CTC(robot), pp.SCTC(robot), pp.ASCTC(robot)):
        plant = pp.Plant(robot, friction=pp.Friction.paper())
        out.append(pp.simulate(plant, ctl, circle, 0.5, X0=[0.528, 0.368, np.pi / 2]))
    return out


@pytest.fixture(scope="module")
def viz(robot):
    with Visualizer(robot, quiet=True) as v:
        yield v


@pytest.fixture(scope="module")
def replay_html(tmp_path_factory, viz, runs):
    path = tmp_path_factory.mktemp("html") / "replay.html"
    viz.export_html(runs, path, fps=20)
    return path


def commands(html: str) -> list[dict]:
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_display_closes_the_loops(viz, robot):
    q = viz.display(X=[0.5, 0.3, 0.1])
    assert np.abs(robot.loop_closure_residual(q)).max() < 1e-12
    q2 = viz.display(q_a=q[:3])
    np.testing.assert_allclose(q2, q, atol=1e-12)
    with pytest.raises(pp.InvalidInputError, match="exactly one of q_a or X"):
        viz.display()


def test_exported_html_is_standalone_and_animated(replay_html, runs):
    html = replay_html.read_text()
    assert "<script src" not in html and "<link" not in html
    assert not re.search(r"""(src|href)\s*=\s*["']https?://""", html)
    cmds = commands(html)
    types = {c["type"] for c in cmds}
    assert {"set_object", "set_transform", "set_animation"} <= types
    anim = next(c for c in cmds if c["type"] == "set_animation")
    tracks = anim["animations"]
    assert any(a["path"].endswith("markers/asctc") for a in tracks)
    frames = max(len(t["keys"]) for a in tracks for t in a["clip"]["tracks"])
    assert frames == int(0.5 * 20) + 1  # 0.5 s at 20 frames per second
    names = " ".join(c.get("path", "") for c in cmds)
    assert "leg1_link1" in names and "platform" in names and "lines/path_sctc" in names


def test_bad_result_files(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_text("hello")
    with pytest.raises(pp.ResultFileError, match="bad.npz: not a planar_pm SimResult"):
        pp.visualization.load_results([bad])
    assert cli.main(["replay", str(bad), "--html", str(tmp_path / "x.html")]) == 2
    assert "planar-pm: error:" in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()


def test_cli_replay_html(tmp_path, runs):
    paths = [r.save(tmp_path / f"{r.controller}.npz") for r in runs]
    out = tmp_path / "r.html"
    assert cli.main(["replay", *map(str, paths), "--html", str(out), "--speed", "2"]) == 0
    assert any(c["type"] == "set_animation" for c in commands(out.read_text()))


def _browser() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(browser: str, html: Path, png: Path, profile: Path) -> np.ndarray:
    from PIL import Image

    cmd = [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={profile}",
        "--window-size=1000,700",
        # wait in real time before the screenshot: with --virtual-time-budget
        # the animated WebGL page stalled Chromium in about one run of six here
        "--timeout=3000",
        f"--screenshot={png}",
        html.as_uri(),
    ]
    subprocess.run(cmd, capture_output=True, timeout=60, check=False)
    assert png.is_file(), f"no screenshot from {browser}"
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def orange(img: np.ndarray) -> int:
    """Pixels of the links' orange (0.85, 0.45, 0.10), shaded: the background has none."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(((r > 140) & (g > 50) & (g < 170) & (b < 90) & (r - b > 100)).sum())


def test_browser_shows_the_robot(tmp_path, replay_html):
    browser = _browser()
    if browser is None:
        pytest.skip("no Chromium here: `make test` installs it with apt-get when run as root")
    import meshcat

    empty = tmp_path / "empty.html"
    vis = meshcat.Visualizer()  # the default scene alone: gradient, grid, axes
    try:
        empty.write_text(vis.static_html())
    finally:
        vis.window.server_proc.kill()
    robot_img = screenshot(browser, replay_html, tmp_path / "robot.png", tmp_path / "p1")
    empty_img = screenshot(browser, empty, tmp_path / "empty.png", tmp_path / "p2")
    assert robot_img.shape == empty_img.shape
    changed = (np.abs(robot_img - empty_img).sum(axis=2) > 60).mean()
    assert orange(empty_img) < 20, "the empty scene has no robot colours"
    assert orange(robot_img) > 2000, f"only {orange(robot_img)} link pixels in the screenshot"
    assert changed > 0.02, f"only {changed:.1%} of the pixels differ from an empty scene"


def test_live_replay_plays_every_frame_in_time(viz, runs, monkeypatch):
    """0.5 s of record at 10x speed and 30 fps: 2 frames, the last at the runs' end."""
    placed = []
    original = viz._place

    def spy(viewer, results, names, k):
        placed.append(list(k))
        original(viewer, results, names, k)

    monkeypatch.setattr(viz, "_place", spy)
    import time

    t0 = time.perf_counter()
    viz.replay(runs, speed=10.0, fps=30.0)
    assert time.perf_counter() - t0 >= 1.5 / 30  # paced, not dumped
    assert len(placed) == int(0.5 / 10.0 * 30) + 1
    assert placed[0] == [0, 0, 0]
    assert placed[-1][0] < len(runs[0]) and placed[-1][0] > 0
    with pytest.raises(pp.InvalidInputError, match="nothing to replay"):
        viz.replay([])
    with pytest.raises(pp.InvalidInputError, match="expected planar_pm.SimResult"):
        viz.replay(["not a result"])


def test_progress_bar_runs(robot, capsys):
    res = pp.simulate(
        pp.Plant(robot), pp.OpenLoop(), None, 0.3, X0=[0.528, 0.368, 1.0], progress=True
    )
    assert res.status == "completed"
