"""Meshcat replay of every shipped robot kind: the exported HTML is standalone and
animated, and a browser shows the robot in it (headless Chromium, compared with an
empty scene); display closes the loops."""

from __future__ import annotations

import base64
import dataclasses
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import umsgpack

import planar_pm as pp
from planar_pm.app import cli
from planar_pm.viz.visualization import Visualizer

KINDS = ("3-RRR", "3-RPR", "five-bar")
#: Links of each kind's URDF that the scene must name.
LINKS = {
    "3-RRR": ("leg1_link1", "platform"),
    "3-RPR": ("leg1_piston", "platform"),
    "five-bar": ("leg1_distal", "leg2_proximal"),
}
#: Fewest link pixels (orange) a screenshot of each kind shows.
MIN_ORANGE = {"3-RRR": 2000, "3-RPR": 1500, "five-bar": 2000}


@pytest.fixture(scope="module")
def runs(robot):
    circle = pp.Circle.paper()
    out = []
    for ctl in (pp.CTC(robot), pp.SCTC(robot), pp.ASCTC(robot)):
        plant = pp.Plant(robot, friction=pp.Friction.paper())
        out.append(pp.simulate(plant, ctl, circle, 0.5, X0=[0.528, 0.368, np.pi / 2]))
    return out


def kind_run(robot, controller, duration=0.3):
    d = robot.defaults
    plant = pp.Plant(robot, friction=pp.Friction(*d.friction))
    return pp.simulate(plant, controller(robot), d.demo, duration, X0=d.start)


@pytest.fixture(scope="module")
def kind_runs(runs):
    """Short runs of every kind: the 3-RRR's three, CTC and ASCTC of the others."""
    out = {"3-RRR": runs}
    for kind in KINDS[1:]:
        robot = pp.load_robot(kind)
        out[kind] = [kind_run(robot, c) for c in (pp.CTC, pp.ASCTC)]
    return out


@pytest.fixture(scope="module")
def viz(robot):
    with Visualizer(robot, quiet=True) as v:
        yield v


@pytest.fixture(scope="module")
def replay(request, tmp_path_factory, viz, kind_runs):
    """``(kind, runs, path)``: the HTML replay of a kind's runs, on the recorded robot.

    Parametrised indirectly by the kind (``@pytest.mark.parametrize("replay", KINDS,
    indirect=True)``); built once per kind.
    """
    kind = request.param
    rs = kind_runs[kind]
    path = tmp_path_factory.mktemp("html") / f"replay_{kind}.html"
    if kind == "3-RRR":
        viz.export_html(rs, path, fps=20)
    else:
        with Visualizer.for_result(rs, quiet=True) as v:
            v.export_html(rs, path, fps=20)
    return kind, rs, path


def commands(html: str) -> list[dict]:
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def paper_to_pinocchio(robot, q):
    """A configuration returned by display in Pinocchio's order."""
    return robot.to_pinocchio(q) if hasattr(robot, "to_pinocchio") else q


def test_display_closes_the_loops(viz, robot):
    q = viz.display(X=[0.5, 0.3, 0.1])
    assert np.abs(robot.loop_closure_residual(q)).max() < 1e-12
    q2 = viz.display(q_a=q[:3])
    np.testing.assert_allclose(q2, q, atol=1e-12)
    q3 = viz.display(q=robot.to_pinocchio(q))
    np.testing.assert_array_equal(q3, q)  # the paper order back
    with pytest.raises(pp.InvalidInputError, match="exactly one of q_a, X or q"):
        viz.display()
    with pytest.raises(pp.InvalidInputError, match="exactly one of q_a, X or q"):
        viz.display(q_a=q[:3], X=q[6:])


@pytest.mark.parametrize("kind", KINDS)
def test_display_round_trips(kind):
    robot = pp.load_robot(kind)
    with Visualizer(robot, quiet=True) as v:
        X = np.array(robot.defaults.start)
        q = paper_to_pinocchio(robot, v.display(X=X))
        assert q.shape == (robot.nq,)
        assert np.abs(robot.loop_residual(q)).max() < 1e-12
        np.testing.assert_allclose(robot.task_pose(q), X, atol=1e-12)
        # forward kinematics from the configuration shown: the same assembly
        q_a = q[robot.active_index]
        q2 = paper_to_pinocchio(robot, v.display(q_a=q_a + 1e-3))
        assert np.abs(robot.loop_residual(q2)).max() < 1e-12
        np.testing.assert_allclose(q2[robot.active_index], q_a + 1e-3, atol=1e-15)
        q3 = paper_to_pinocchio(robot, v.display(q_a=q_a))
        np.testing.assert_allclose(q3, q, atol=1e-10)
        q4 = paper_to_pinocchio(robot, v.display(q=q3))
        np.testing.assert_array_equal(q4, q3)
        with pytest.raises(pp.InvalidInputError, match="expected shape"):
            v.display(q_a=np.zeros(robot.n_active + 1))


def test_base_and_camera_of_each_kind(viz, robot):
    np.testing.assert_allclose(viz.base, robot.geometry.A, atol=1e-15)
    np.testing.assert_allclose(viz.center, robot.geometry.A.mean(axis=0), atol=1e-15)
    rpr = pp.load_robot("3-RPR")
    np.testing.assert_allclose(rpr.base_points(), np.array(rpr.params.base), atol=1e-15)
    fb = pp.load_robot("five-bar")
    np.testing.assert_allclose(fb.base_points(), np.array(fb.params.base), atol=1e-15)
    with Visualizer(fb, quiet=True) as v:
        # midway between the base and the home point: the linkage is centred
        np.testing.assert_allclose(v.center, [0.125, 0.15], atol=1e-12)
        assert v.root == "five_bar"


def test_replay_configurations_follow_the_record(kind_runs):
    for kind in KINDS[1:]:
        res = kind_runs[kind][0]
        robot = res.robot()
        with Visualizer(robot, quiet=True) as v:
            k = np.arange(0, len(res), 10)
            qs = v.replay_configurations(res, k)
        for q, qa, X in zip(qs, res.q_a[k], res.X[k]):
            assert np.abs(robot.loop_residual(q)).max() < 1e-10
            np.testing.assert_allclose(q[robot.active_index], qa, atol=1e-15)
            np.testing.assert_allclose(robot.task_pose(q), X, atol=1e-8)


@pytest.mark.parametrize("replay", KINDS, indirect=True)
def test_exported_html_is_standalone_and_animated(replay):
    kind, rs, path = replay
    html = path.read_text()
    assert "<script src" not in html and "<link" not in html
    assert not re.search(r"""(src|href)\s*=\s*["']https?://""", html)
    cmds = commands(html)
    types = {c["type"] for c in cmds}
    assert {"set_object", "set_transform", "set_animation"} <= types
    anim = next(c for c in cmds if c["type"] == "set_animation")
    tracks = anim["animations"]
    last = rs[-1].controller
    assert any(a["path"].endswith(f"markers/{last}") for a in tracks)
    frames = max(len(t["keys"]) for a in tracks for t in a["clip"]["tracks"])
    assert frames == int(round(rs[0].meta["duration"] * 20)) + 1  # 20 frames per second
    names = " ".join(c.get("path", "") for c in cmds)
    for link in LINKS[kind]:
        assert link in names, f"{link} not in the {kind} scene"
    assert "lines/path_ctc" in names and "lines/reference" in names
    assert "lines/base" in names
    # the robot's links move: a link's track takes more than one value
    moving = [
        a
        for a in tracks
        if LINKS[kind][0] in a["path"]
        and any(len({repr(k["value"]) for k in t["keys"]}) > 1 for t in a["clip"]["tracks"])
    ]
    assert moving, f"no moving {LINKS[kind][0]} in the {kind} animation"


def test_for_result_uses_the_recorded_robot(kind_runs, robot):
    for kind in KINDS:
        with Visualizer.for_result(kind_runs[kind], quiet=True) as v:
            assert v.robot.kind == kind and v.robot.n_active == kind_runs[kind][0].q_a.shape[1]
    # what the CLI does
    with Visualizer(kind_runs["five-bar"][0].robot(), quiet=True) as v:
        assert v.animate(kind_runs["five-bar"]) == 7
    old = dataclasses.replace(kind_runs["3-RRR"][0], meta={"controller": "ctc"})
    with pytest.raises(pp.ResultFileError, match="records no robot"):
        Visualizer.for_result(old, quiet=True)
    with Visualizer.for_result([old], robot=robot, quiet=True) as v:
        assert v.robot is robot
    with pytest.raises(pp.InvalidInputError, match="expected planar_pm.SimResult"):
        Visualizer.for_result([], quiet=True)


def test_replay_on_the_wrong_robot(viz, kind_runs):
    with pytest.raises(pp.InvalidInputError, match="2 actuated joints.*Visualizer.for_result"):
        viz.animate(kind_runs["five-bar"])


def test_bad_result_files(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_text("hello")
    with pytest.raises(pp.ResultFileError, match="bad.npz: not a planar_pm SimResult"):
        pp.viz.visualization.load_results([bad])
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


@pytest.fixture(scope="module")
def empty_screenshot(tmp_path_factory):
    """A screenshot of meshcat's default scene alone: gradient, grid, axes."""
    browser = _browser()
    if browser is None:
        pytest.skip("no Chromium here: `make test` installs it with apt-get when run as root")
    import meshcat

    tmp = tmp_path_factory.mktemp("empty")
    empty = tmp / "empty.html"
    vis = meshcat.Visualizer()
    try:
        empty.write_text(vis.static_html())
    finally:
        vis.window.server_proc.kill()
        vis.window.server_proc.wait()
    return screenshot(browser, empty, tmp / "empty.png", tmp / "profile")


@pytest.mark.parametrize("replay", KINDS, indirect=True)
def test_browser_shows_the_robot(tmp_path, replay, empty_screenshot):
    kind, _, path = replay
    browser = _browser()
    assert browser is not None
    robot_img = screenshot(browser, path, tmp_path / "robot.png", tmp_path / "p1")
    empty_img = empty_screenshot
    assert robot_img.shape == empty_img.shape
    changed = (np.abs(robot_img - empty_img).sum(axis=2) > 60).mean()
    assert orange(empty_img) < 20, "the empty scene has no robot colours"
    n = orange(robot_img)
    assert n > MIN_ORANGE[kind], f"only {n} link pixels in the {kind} screenshot"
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
