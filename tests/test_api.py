"""Public API, the README's quick start, and the CLI."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import planar_pm as pp
from planar_pm.app import cli

ROOT = Path(__file__).resolve().parent.parent


def test_every_name_in_all_resolves():
    """Sorted, each name defined by planar_pm itself and documented."""
    assert pp.__all__ == sorted(pp.__all__)
    for name in pp.__all__:
        if name == "__version__":
            assert re.fullmatch(r"\d+\.\d+\.\d+(\.dev\d+)?", pp.__version__)
            continue
        obj = getattr(pp, name)
        assert obj.__module__.startswith("planar_pm."), (name, obj.__module__)
        assert (obj.__doc__ or "").strip(), f"{name} has no docstring"
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        pp.nope  # noqa: B018


def test_readme_quick_start_runs(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the README saves a result file
    text = (ROOT / "README.md").read_text()
    m = re.search(r"## Quick start\s+```python\n(.*?)```", text, re.S)
    assert m, "README has no quick start block"
    code = m.group(1)
    assert len(code.strip().splitlines()) <= 12
    # the quick start, then every later python block of the README, in order
    rest = re.findall(r"```python\n(.*?)```", text[m.end() :], re.S)
    exec(compile(code + "".join(rest), "README python blocks", "exec"), {})
    out = capsys.readouterr().out
    assert "SingularityMeasures" in out
    assert pp.SimResult.load(tmp_path / "asctc.npz").controller == "asctc"


def test_cli_info(capsys):
    assert cli.main(["info", "--samples", "13"]) == 0
    out = capsys.readouterr().out
    assert "Loop closure along the paper's circle" in out
    residual = float(re.search(r"max \|tip_i - C_i\| .*= (\S+) m", out).group(1))
    assert residual <= 1e-12


def test_cli_urdf_and_error_exit(tmp_path, capsys):
    out = tmp_path / "r.urdf"
    assert cli.main(["urdf", "--out", str(out), "--payload", "1.0"]) == 0
    assert pp.RRR3Robot.from_urdf(out).params.mp == pytest.approx(4.84)
    assert cli.main(["info", "--urdf", str(tmp_path / "none.urdf")]) == 2
    assert "planar-pm: error: argument --urdf: no such file" in capsys.readouterr().err


def test_cli_entry_point_help():
    res = subprocess.run(
        [sys.executable, "-m", "planar_pm", "--help"], capture_output=True, text=True
    )
    assert res.returncode == 0 and "info" in res.stdout and "urdf" in res.stdout


def test_not_a_3rrr_urdf_from_example_robot_data():
    """example-robot-data's double pendulum: one leg alone, refused with the list."""
    import importlib.metadata as md

    files = [f for f in md.files("example-robot-data") if str(f).endswith("/double_pendulum.urdf")]
    assert files, "example-robot-data ships double_pendulum.urdf"
    with pytest.raises(pp.UrdfError, match=r"missing: leg1_active.*found: joint1, joint2"):
        pp.RRR3Robot.from_urdf(files[0].locate())


def test_cli_paper_writes_everything(tmp_path, capsys):
    assert (
        cli.main(["paper", "--out", str(tmp_path), "--preset", "paper", "--duration", "0.2"]) == 0
    )
    out = capsys.readouterr().out
    assert "| CTC | all |" in out and "summary:" in out
    d = tmp_path / "paper"
    for name in ("ctc.npz", "sctc.npz", "asctc.npz", "metrics.md", "metrics.csv", "figure5.png"):
        assert (d / name).is_file(), name
    assert pp.SimResult.load(d / "asctc.npz").controller == "asctc"
    assert (tmp_path / "summary.md").read_text().startswith("# planar_pm")


def test_cli_simulate_and_config_errors(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('controller = "ctc"\nduration = 0.1\n')
    args = ["simulate", "--config", str(cfg), "--set", "controller_params.Kp=60"]
    assert cli.main([*args, "--out", str(tmp_path / "o"), "--no-figures"]) == 0
    assert (tmp_path / "o" / "ctc.npz").is_file()
    assert cli.main(["simulate", "--set", "plant.frction=1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "planar-pm: error: --set: key 'plant.frction': unknown key" in err


def test_cli_help_lists_the_commands_and_keys():
    for argv, words in (
        (["--help"], ["paper", "simulate", "info", "urdf"]),
        (
            ["simulate", "--help"],
            ["--config", "--set", "controller_params.Kp", "plant.payload_mass"],
        ),
    ):
        res = subprocess.run(
            [sys.executable, "-m", "planar_pm", *argv], capture_output=True, text=True
        )
        assert res.returncode == 0
        for w in words:
            assert w in res.stdout, w


def test_cli_simulate_bad_path_names_the_key(tmp_path, capsys):
    argv = [
        "simulate",
        "--set",
        "trajectory.radius=2.0",
        "--duration",
        "0.1",
        "--out",
        str(tmp_path),
    ]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "key 'trajectory': the path leaves the workspace" in err and "unreachable" in err
    argv = [
        "simulate",
        "--set",
        "start.X0=[3.0, 3.0, 0.0]",
        "--duration",
        "0.1",
        "--out",
        str(tmp_path),
    ]
    assert cli.main(argv) == 2
    assert "key 'start.X0': cannot start there" in capsys.readouterr().err


def test_cli_output_into_a_closed_pipe_ends_quietly():
    """``planar-pm info | head -1``: status 141 (as SIGPIPE), no traceback."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "planar_pm", "info", "--samples", "5"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        bufsize=0,
    )
    first = proc.stdout.readline()
    proc.stdout.close()  # the reader goes away after one line
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 141, err
    assert first.startswith(b"planar_pm:") and "Traceback" not in err, err


def test_study_module_without_importing_it():
    """``pp.study`` resolves on first use (a fresh interpreter: nothing imported it)."""
    code = "import sys, planar_pm as pp; assert 'planar_pm.study' not in sys.modules; "
    code += "print(pp.study.load_rows.__module__)"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.strip().startswith("planar_pm.study."), res.stderr
