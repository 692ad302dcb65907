"""Presets, metrics, tables, figures and the configuration of runs."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.app import config, experiments
from planar_pm.viz import figures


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
        experiments.make_controller("pid", pp.RRR3Robot.paper(), 1e-3)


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


#: The controllers' colours in the figures (matplotlib's tab: green, blue, red).
TAB = {"ctc": (0x2C, 0xA0, 0x2C), "sctc": (0x1F, 0x77, 0xB4), "asctc": (0xD6, 0x27, 0x28)}


def png_pixels(path):
    """The RGB pixels (H, W, 3) of a PNG written by the figures, 0..255."""
    import matplotlib.image

    img = matplotlib.image.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4), img.shape
    return np.round(img[..., :3] * 255).astype(int)


def colour_pixels(img, rgb, tol=30):
    return int((np.abs(img - np.array(rgb)).sum(axis=2) <= tol).sum())


def check_plot(path, colours):
    """A PNG that shows plotted lines: not blank, many shades, the given colours drawn."""
    img = png_pixels(path)
    assert img.shape[0] > 300 and img.shape[1] > 500
    ink = (img.sum(axis=2) < 3 * 240).mean()  # not white
    assert 0.01 < ink < 0.6, f"{path.name}: {ink:.1%} of the pixels drawn"
    distinct = len(np.unique(img.reshape(-1, 3), axis=0))
    assert distinct > 50, f"{path.name}: only {distinct} colours"
    for name, rgb in colours.items():
        n = colour_pixels(img, rgb)
        assert n > 50, f"{path.name}: {name}'s colour on {n} pixels only"


def test_figures_are_written(tmp_path, short_runs):
    _, results = short_runs
    paths = figures.save_all(results, tmp_path, "test")
    assert [p.name for p in paths] == [f"figure{k}.png" for k in (5, 6, 7, 8)]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        check_plot(p, TAB)  # figure 8: joints 1-3 in red, blue, green
    with pytest.raises(pp.InvalidInputError, match="figure8 needs an ASCTC result"):
        figures.figure8(results["ctc"])


@pytest.fixture
def close_figures():
    yield
    figures._plt().close("all")


def _titles(fig):
    return [ax.get_title() for ax in fig.axes], [ax.get_ylabel() for ax in fig.axes]


def test_figure_panels_of_the_3rrr(short_runs, close_figures):
    _, results = short_runs
    fig = figures.figure6(results)
    titles, ylabels = _titles(fig)
    assert len(fig.axes) == 3
    assert titles[0] == "(a) error of actuated joint 1" and ylabels == [
        "e1 [mrad]",
        "e2 [mrad]",
        "e3 [mrad]",
    ]
    assert len(fig.axes[0].get_lines()) == 3  # the three controllers
    fig = figures.figure7(results)
    assert _titles(fig)[1] == ["e_x [mm]", "e_y [mm]", "e_phi [mrad]"]
    fig = figures.figure5(results)
    assert "A0" in [t.get_text() for t in fig.axes[0].texts]
    assert fig.axes[0].get_title() == "path of the platform centre P"
    fig = figures.figure8(results["asctc"])
    assert "25 per joint" in fig.axes[0].get_title()
    assert fig.axes[1].get_ylabel() == "theta_hat [rad/s^2]"
    # W(0) is the controller's w0, not the first record (after the first update)
    robot = pp.load_robot("3-RRR")
    fast = pp.simulate(
        pp.Plant(robot), pp.ASCTC(robot, mu=2000, eta=2000), robot.defaults.demo, 0.02
    )
    assert fast.signals["weights"][0, 0, 0] != 0.01
    fig = figures.figure8(fast)
    assert fig.axes[0].get_title().endswith("W(0) = 0.01"), fig.axes[0].get_title()
    first = fig.axes[0].get_lines()[0].get_ydata()[0]
    assert first == fast.signals["weights"][0, 0, 0] - 0.01


@pytest.fixture(scope="module")
def five_bar_runs():
    robot = pp.load_robot("five-bar")
    d = robot.defaults
    out = {}
    for ctl in (pp.CTC(robot), pp.SCTC(robot), pp.ASCTC(robot)):
        plant = pp.Plant(robot, friction=pp.Friction(*d.friction))
        out[ctl.name] = pp.simulate(plant, ctl, d.demo, 0.3, X0=d.start)
    return out


def test_figures_of_a_five_bar(tmp_path, five_bar_runs, close_figures):
    results = five_bar_runs
    fig = figures.figure6(results)
    assert len(fig.axes) == 2  # two actuated joints
    titles, ylabels = _titles(fig)
    assert titles == ["(a) error of actuated joint 1", "(b) error of actuated joint 2"]
    assert ylabels == ["e1 [mrad]", "e2 [mrad]"]
    np.testing.assert_allclose(fig.axes[1].get_lines()[0].get_ydata(), 1e3 * results["ctc"].e[:, 1])
    fig = figures.figure7(results)
    assert len(fig.axes) == 2  # task (x, y)
    assert _titles(fig)[1] == ["e_x [mm]", "e_y [mm]"]
    fig = figures.figure5(results)
    assert "start" in [t.get_text() for t in fig.axes[0].texts]
    assert fig.get_suptitle() == "Figure 5: tracking the path"
    fig = figures.figure8(results["asctc"])
    W = results["asctc"].signals["weights"]
    assert f"{W.shape[2]} per joint" in fig.axes[0].get_title()
    assert len(fig.axes[1].get_lines()) == 2
    paths = figures.save_all(results, tmp_path)
    assert [p.name for p in paths] == [f"figure{k}.png" for k in (5, 6, 7, 8)]
    for p in paths:
        check_plot(p, TAB if p.name != "figure8.png" else {"joint 1": TAB["asctc"]})


def test_figure_units_of_prismatic_joints(short_runs, close_figures):
    robot = pp.load_robot("3-RPR")
    d = robot.defaults
    res = pp.simulate(
        pp.Plant(robot, friction=pp.Friction(*d.friction)), pp.ASCTC(robot), d.demo, 0.1, X0=d.start
    )
    fig = figures.figure6({"asctc": res})
    assert _titles(fig)[1] == ["e1 [mm]", "e2 [mm]", "e3 [mm]"]
    assert figures.figure8(res).axes[2].get_ylabel() == "rho_hat [m/s^2]"
    # records without the units (older files): radians, the 3-RRR's coordinates
    from dataclasses import replace

    _, results = short_runs
    old = {k: replace(r, meta={"controller": k}) for k, r in results.items()}
    assert _titles(figures.figure6(old))[1] == ["e1 [mrad]", "e2 [mrad]", "e3 [mrad]"]
    assert _titles(figures.figure7(old))[1] == ["e_x [mm]", "e_y [mm]", "e_phi [mrad]"]
    # an unknown controller name: default colour, its own name as the label
    fig = figures.figure6({"pid": results["ctc"]})
    assert fig.axes[0].get_legend().get_texts()[0].get_text() == "pid"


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
