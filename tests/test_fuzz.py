"""Bad input at every public entry point: the library's own error, named; the CLI's
exit codes (2 for a fault, 130 for Ctrl-C), one line, no traceback; nothing lost.

A table per entry point; each row is (label, call, expected error class, message
pattern). The interrupts are a controller that raises KeyboardInterrupt.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.app import cli

ROOT = Path(__file__).resolve().parent.parent
R3 = pp.RRR3Robot.paper()
FB = pp.load_robot("five-bar")
X0 = np.array([0.528, 0.368, math.pi / 2])
QA = R3.inverse_kinematics(X0)
FB_Q = FB.pose_configuration(FB.home_pose)


def _plant():
    return pp.Plant(R3)


def _write(name: str, text: str) -> Path:
    import tempfile

    path = Path(tempfile.mkdtemp(prefix="planar_pm_fuzz_")) / name
    path.write_text(text)
    return path


LIBRARY = [
    # simulate
    (
        "simulate plant None",
        lambda: pp.simulate(None, pp.CTC(R3), None, 1.0, X0=X0),
        pp.InvalidInputError,
        "plant",
    ),
    (
        "simulate controller str",
        lambda: pp.simulate(_plant(), "ctc", None, 1.0, X0=X0),
        pp.InvalidInputError,
        "controller",
    ),
    (
        "simulate duration str",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, "1", X0=X0),
        pp.InvalidParametersError,
        "duration",
    ),
    (
        "simulate duration bool",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, True, X0=X0),
        pp.InvalidParametersError,
        "duration",
    ),
    (
        "simulate duration < 0",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, -1.0, X0=X0),
        pp.InvalidParametersError,
        "duration",
    ),
    (
        "simulate duration nan",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, math.nan, X0=X0),
        pp.InvalidParametersError,
        "duration",
    ),
    (
        "simulate duration tiny",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, 1e-9, X0=X0),
        pp.InvalidParametersError,
        "nothing to run",
    ),
    (
        "simulate duration huge",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, 1e9, X0=X0),
        pp.InvalidParametersError,
        "split the run",
    ),
    (
        "simulate X0 size",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, 0.01, X0=[0.5, 0.3]),
        pp.InvalidInputError,
        "X0",
    ),
    (
        "simulate X0 missing",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, 0.01),
        pp.InvalidParametersError,
        "X0",
    ),
    (
        "simulate X0 unreachable",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, 0.01, X0=[3, 3, 0]),
        pp.UnreachablePoseError,
        "unreachable",
    ),
    (
        "simulate sim_dt",
        lambda: pp.simulate(_plant(), pp.OpenLoop(), None, 0.01, X0=X0, sim_dt=3e-4),
        pp.InvalidParametersError,
        "sim_dt",
    ),
    (
        "simulate trajectory int",
        lambda: pp.simulate(_plant(), pp.CTC(R3), 5, 0.01),
        pp.InvalidInputError,
        "trajectory",
    ),
    # plant
    ("Plant robot None", lambda: pp.Plant(None), pp.InvalidInputError, "robot"),
    ("Plant friction str", lambda: pp.Plant(R3, friction="x"), pp.InvalidInputError, "friction"),
    (
        "Plant friction count",
        lambda: pp.Plant(R3, friction=[pp.Friction()]),
        pp.InvalidInputError,
        "3 of them",
    ),
    (
        "Plant disturbance int",
        lambda: pp.Plant(R3, disturbance=5),
        pp.InvalidInputError,
        "disturbance",
    ),
    (
        "Plant torque_limit < 0",
        lambda: pp.Plant(R3, torque_limit=-1.0),
        pp.InvalidParametersError,
        "torque_limit",
    ),
    (
        "Plant torque_limit str",
        lambda: pp.Plant(R3, torque_limit="a"),
        pp.InvalidParametersError,
        "torque_limit",
    ),
    (
        "Plant baumgarte nan",
        lambda: pp.Plant(R3, baumgarte=(math.nan, 0.0)),
        pp.InvalidParametersError,
        "baumgarte",
    ),
    ("Plant.step tau size", lambda: _plant().step([1.0, 2.0], 1e-3), pp.InvalidInputError, "tau_a"),
    ("Plant.reset both", lambda: _plant().reset(X0, q0=np.zeros(9)), pp.InvalidInputError, "X0"),
    (
        "Plant.reset q0 open",
        lambda: _plant().reset(q0=np.zeros(9)),
        pp.AssemblyError,
        "not assembled",
    ),
    # controllers
    ("CTC robot str", lambda: pp.CTC("robot"), pp.InvalidParametersError, "robot"),
    ("CTC Kp str", lambda: pp.CTC(R3, Kp="a"), pp.InvalidParametersError, "Kp"),
    ("CTC Kp bool", lambda: pp.CTC(R3, Kp=True), pp.InvalidParametersError, "Kp"),
    ("CTC Kp < 0", lambda: pp.CTC(R3, Kp=-1.0), pp.InvalidParametersError, "Kp"),
    ("CTC Kv size", lambda: pp.CTC(R3, Kv=[1.0, 2.0]), pp.InvalidParametersError, "Kv"),
    ("CTC dt 0", lambda: pp.CTC(R3, dt=0.0), pp.InvalidParametersError, "dt"),
    ("SCTC sigma < 0", lambda: pp.SCTC(R3, sigma=-1.0), pp.InvalidParametersError, "sigma"),
    ("ASCTC mu str", lambda: pp.ASCTC(R3, mu="x"), pp.InvalidParametersError, "mu"),
    ("ASCTC mu < 0", lambda: pp.ASCTC(R3, mu=-1.0), pp.InvalidParametersError, "mu"),
    ("ASCTC Q shape", lambda: pp.ASCTC(R3, Q=[[1.0]]), pp.InvalidParametersError, "Q"),
    ("ASCTC width 0", lambda: pp.ASCTC(R3, width=0.0), pp.InvalidParametersError, "width"),
    (
        "CTC step no ref",
        lambda: pp.CTC(R3).step(0.0, QA, np.zeros(3), None),
        pp.InvalidInputError,
        "ref",
    ),
    # robots
    ("load_robot int", lambda: pp.load_robot(5), pp.InvalidInputError, "robot"),
    ("load_robot unknown", lambda: pp.load_robot("4-RRR"), pp.InvalidInputError, "Available"),
    ("load_robot missing urdf", lambda: pp.load_robot("nope.urdf"), pp.UrdfError, "no such file"),
    (
        "load_robot loops int",
        lambda: pp.load_robot(ROOT / "urdf" / "five_bar.urdf", loops=5),
        pp.InvalidInputError,
        "loops",
    ),
    (
        "load_robot kind loops",
        lambda: pp.load_robot("five-bar", loops="x.yaml"),
        pp.InvalidInputError,
        "loops",
    ),
    (
        "load_robot params int",
        lambda: pp.load_robot("3-RRR", params=5),
        pp.InvalidParametersError,
        "params",
    ),
    (
        "load_robot params partial",
        lambda: pp.load_robot("five-bar", params={"l1": 0.2}),
        pp.InvalidParametersError,
        "missing",
    ),
    ("robot_from_spec str", lambda: pp.robot_from_spec("x"), pp.InvalidInputError, "spec"),
    ("robot_from_spec empty", lambda: pp.robot_from_spec({}), pp.InvalidInputError, "spec"),
    # kinematics
    ("IK str", lambda: R3.inverse_kinematics("abc"), pp.InvalidInputError, "X"),
    ("IK nan", lambda: R3.inverse_kinematics([math.nan, 0.3, 0.0]), pp.NonFiniteInputError, "X"),
    ("IK modes", lambda: R3.inverse_kinematics(X0, modes=[2, 1, 1]), pp.InvalidInputError, "modes"),
    (
        "IK unreachable",
        lambda: R3.inverse_kinematics([3.0, 3.0, 0.0]),
        pp.UnreachablePoseError,
        "unreachable",
    ),
    ("FK None", lambda: R3.forward_kinematics(None), pp.InvalidInputError, "q_a"),
    ("FK tol 1", lambda: R3.forward_kinematics(QA, tol=1.0), pp.InvalidInputError, "tol"),
    ("FK tol 0", lambda: R3.forward_kinematics(QA, tol=0.0), pp.InvalidInputError, "tol"),
    (
        "FK max_iter 0",
        lambda: R3.forward_kinematics(QA, max_iter=0),
        pp.InvalidInputError,
        "max_iter",
    ),
    (
        "FK guess and q_guess",
        lambda: R3.forward_kinematics(QA, X0, q_guess=np.zeros(9)),
        pp.InvalidInputError,
        "guess",
    ),
    (
        "FK far from assembly",
        lambda: R3.forward_kinematics([0.0, 0.0, 0.0]),
        pp.AssemblyError,
        "does not assemble",
    ),
    (
        "five-bar FK tol str",
        lambda: FB.full_configuration(FB_Q[FB.active_index], tol="x"),
        pp.InvalidInputError,
        "tol",
    ),
    (
        "five-bar IK modes",
        lambda: FB.inverse_kinematics(FB.home_pose, modes=(3, 1)),
        pp.InvalidInputError,
        "modes",
    ),
    ("five-bar IK size", lambda: FB.inverse_kinematics([0.1, 0.2, 0.3]), pp.InvalidInputError, "X"),
    ("task_pose size", lambda: FB.task_pose(np.zeros(3)), pp.InvalidInputError, "q"),
    (
        "state data str",
        lambda: FB.state(FB_Q[FB.active_index], data="x"),
        pp.InvalidInputError,
        "data",
    ),
    ("state_at open", lambda: FB.state_at(np.zeros(4)), pp.AssemblyError, "not assembled"),
    ("state_at tol str", lambda: FB.state_at(FB_Q, tol="x"), pp.InvalidInputError, "tol"),
    ("project_state list", lambda: FB.project_state([1, 2], [1, 2]), pp.InvalidInputError, "q"),
    (
        "actuated_vector size",
        lambda: FB.actuated_vector([1.0, 2.0, 3.0]),
        pp.InvalidInputError,
        "tau_a",
    ),
    (
        "margins threshold str",
        lambda: FB.check_singularity_margins(FB_Q, serial_threshold="a"),
        pp.InvalidInputError,
        "serial_threshold",
    ),
    # dynamics
    (
        "ID qd str",
        lambda: R3.inverse_dynamics(QA, "x", [0, 0, 0], guess=X0),
        pp.InvalidInputError,
        "qd_a",
    ),
    (
        "ID qdd inf",
        lambda: R3.inverse_dynamics(QA, [0, 0, 0], [math.inf, 0, 0], guess=X0),
        pp.NonFiniteInputError,
        "qdd_a",
    ),
    (
        "FD tau size",
        lambda: FB.forward_dynamics(FB_Q[FB.active_index], [0, 0], [1.0], q_guess=FB_Q),
        pp.InvalidInputError,
        "tau_a",
    ),
    (
        "State.ID size",
        lambda: FB.state_at(FB_Q, [0, 0]).inverse_dynamics([1.0]),
        pp.InvalidInputError,
        "qdd_a",
    ),
    ("State no velocity", lambda: FB.state_at(FB_Q).C, pp.InvalidInputError, "qd_a"),
    # references and trajectories
    (
        "JointReference traj int",
        lambda: pp.JointReference(R3, 5),
        pp.InvalidInputError,
        "trajectory",
    ),
    (
        "JointReference robot str",
        lambda: pp.JointReference("x", pp.Circle.paper()),
        pp.InvalidInputError,
        "robot",
    ),
    (
        "JointReference 2-D on 3-RRR",
        lambda: pp.JointReference(R3, pp.Circle(phi=None)).tabulate(np.zeros(1)),
        pp.InvalidInputError,
        "3 numbers",
    ),
    (
        "trajectory raises",
        lambda: pp.JointReference(R3, lambda t: 1 / 0).tabulate(np.zeros(2)),
        pp.InvalidInputError,
        "ZeroDivisionError",
    ),
    ("Circle radius 0", lambda: pp.Circle(radius=0.0), pp.InvalidParametersError, "radius"),
    ("Circle center size", lambda: pp.Circle(center=(1.0,)), pp.InvalidParametersError, "center"),
    (
        "Line sizes",
        lambda: pp.Line(start=(0.0, 0.0), end=(1.0, 1.0, 1.0), duration=1.0),
        pp.InvalidInputError,
        "end",
    ),
    (
        "Line duration 0",
        lambda: pp.Line(start=(0.0, 0.0), end=(1.0, 1.0), duration=0.0),
        pp.InvalidParametersError,
        "duration",
    ),
    (
        "FunctionTrajectory h",
        lambda: pp.FunctionTrajectory(lambda t: t, h=-1.0),
        pp.InvalidParametersError,
        "h",
    ),
    # models
    ("Friction < 0", lambda: pp.Friction(coulomb=-1.0), pp.InvalidParametersError, "coulomb"),
    ("Friction str", lambda: pp.Friction(viscous="a"), pp.InvalidParametersError, "viscous"),
    (
        "RRR3Params l1 < 0",
        lambda: pp.RRR3Params.paper().replace(l1=-0.4),
        pp.InvalidParametersError,
        "l1",
    ),
    (
        "RRR3Params unknown",
        lambda: pp.RRR3Params.paper().replace(nope=1),
        pp.InvalidParametersError,
        "Available",
    ),
    (
        "payload < 0",
        lambda: pp.RRR3Params.paper().with_payload(-1.0),
        pp.InvalidParametersError,
        "mass",
    ),
    (
        "RRR3Params coincident bases",
        lambda: pp.RRR3Params.paper().replace(base=((0, 0), (0, 0), (0.5, 0.8))),
        pp.InvalidParametersError,
        "coincide",
    ),
    (
        "RRR3Params legs too short",
        lambda: pp.RRR3Params.paper().replace(l1=0.05, l2=0.05, lc1=0.01, lc2=0.01),
        pp.InvalidParametersError,
        "can never hold one platform",
    ),
    (
        "analytic q_a for q",
        lambda: R3.analytic.active_dynamics(QA, np.zeros(3)),
        pp.InvalidInputError,
        "use RRR3Robot.active_dynamics",
    ),
    (
        "analytic qd_a shape",
        lambda: R3.analytic.active_dynamics(R3.configuration(QA, X0), np.zeros(2)),
        pp.InvalidInputError,
        "qd_a",
    ),
    (
        "RRR3Robot.from_urdf not XML",
        lambda: pp.RRR3Robot.from_urdf(_write("bad.urdf", "hello")),
        pp.UrdfError,
        "not XML",
    ),
    (
        "RRR3Robot.from_urdf truncated",
        lambda: pp.RRR3Robot.from_urdf(
            _write("t.urdf", (ROOT / "urdf" / "planar_3rrr.urdf").read_text()[:5000])
        ),
        pp.UrdfError,
        "not XML",
    ),
    (
        "load_robot not a URDF",
        lambda: pp.load_robot(_write("s.urdf", "<sdf/>"), loops=ROOT / "urdf" / "five_bar.yaml"),
        pp.UrdfError,
        "root element is <sdf>",
    ),
    (
        "LoopDeclaration text int",
        lambda: pp.LoopDeclaration.from_yaml_text(5),
        pp.MechanismError,
        "text",
    ),
    (
        "LoopDeclaration no mot",
        lambda: pp.LoopDeclaration.from_yaml_text("closed_loop: []\n"),
        pp.MechanismError,
        "name_mot",
    ),
]


@pytest.mark.parametrize(
    ("label", "call", "error", "pattern"), LIBRARY, ids=[r[0] for r in LIBRARY]
)
def test_library_raises_its_own_error(label, call, error, pattern):
    with pytest.raises(error, match=pattern) as exc:
        call()
    assert isinstance(exc.value, pp.PlanarPMError), label


def test_result_files_of_the_wrong_shape_are_refused(tmp_path):
    res = pp.simulate(pp.Plant(R3), pp.OpenLoop(), None, 0.01, X0=X0)
    good = tmp_path / "good.npz"
    res.save(good)
    for name, mutate in (
        ("cols", lambda d: d.update(q_a=d["q_a"][:, :2])),
        ("scalar", lambda d: d.update(t=np.array(1.0))),
        ("rows", lambda d: d.update(tau=d["tau"][:-1])),
    ):
        with np.load(good) as npz:
            data = {k: npz[k] for k in npz.files}
        mutate(data)
        bad = tmp_path / f"{name}.npz"
        np.savez(bad, **data)
        with pytest.raises(pp.ResultFileError, match="has shape"):
            pp.SimResult.load(bad)
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(pp.ResultFileError, match="not a .npz"):
        pp.SimResult.load(tmp_path / "text.npz")


def test_a_controller_raising_its_own_error_keeps_the_partial_run():
    class Broken(pp.Controller):
        def step(self, t, q_a, qd_a, ref):
            if t >= 0.005:
                raise RuntimeError("my controller broke")
            return np.zeros(3)

    with pytest.raises(pp.SimulationError, match="RuntimeError: my controller broke") as exc:
        pp.simulate(pp.Plant(R3), Broken(), None, 0.1, X0=X0)
    assert isinstance(exc.value.__cause__, RuntimeError)
    assert exc.value.result.status == "failed" and len(exc.value.result) == 5


def test_files_get_the_users_umask_and_stale_partials_are_cleaned(tmp_path):
    import os
    import time

    from planar_pm._io import STALE_SECONDS, write_text

    old = os.umask(0o022)
    try:
        stale = tmp_path / ".x.txt.planar_pm-partial-abc.tmp"
        stale.write_text("left by a killed writer")
        os.utime(stale, (time.time() - 2 * STALE_SECONDS,) * 2)
        fresh = tmp_path / ".x.txt.planar_pm-partial-def.tmp"
        fresh.write_text("another writer, now")
        write_text(tmp_path / "x.txt", "hello")
        assert (os.stat(tmp_path / "x.txt").st_mode & 0o777) == 0o644
        assert not stale.exists() and fresh.exists()
    finally:
        os.umask(old)


# -- the command line -----------------------------------------------------------------


def _cli(argv, capsys):
    code = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.err


CLI = [
    (
        "simulate out is a file",
        lambda p: ["simulate", "--duration", "0.01", "--out", p / "f"],
        "is an existing file",
    ),
    (
        "simulate bad key",
        lambda p: ["simulate", "--set", "plant.nope=1", "--out", p / "o"],
        "unknown key",
    ),
    (
        "simulate bad type",
        lambda p: ["simulate", "--set", "duration=[1]", "--out", p / "o"],
        "expected number",
    ),
    (
        "simulate negative duration",
        lambda p: ["simulate", "--duration", "-1", "--out", p / "o"],
        "duration",
    ),
    (
        "simulate X0 size",
        lambda p: ["simulate", "--set", "start.X0=[0.5]", "--out", p / "o"],
        "start.X0",
    ),
    (
        "simulate unknown robot",
        lambda p: ["simulate", "--robot", "4-RRR", "--out", p / "o"],
        "unknown robot",
    ),
    (
        "simulate missing config",
        lambda p: ["simulate", "--config", p / "none.toml", "--out", p / "o"],
        "no such file",
    ),
    (
        "simulate bad toml",
        lambda p: ["simulate", "--config", p / "f", "--out", p / "o"],
        "not valid TOML",
    ),
    (
        "paper out is a file",
        lambda p: ["paper", "--preset", "paper", "--duration", "0.01", "--out", p / "f"],
        "is an existing file",
    ),
    (
        "demo out is a file",
        lambda p: ["demo", "--robot", "five-bar", "--out", p / "f"],
        "is an existing file",
    ),
    (
        "replay missing",
        lambda p: ["replay", p / "none.npz", "--html", p / "r.html"],
        "no such file",
    ),
    ("replay not npz", lambda p: ["replay", p / "f", "--html", p / "r.html"], "not a .npz"),
    ("replay html is a folder", lambda p: ["replay", p / "f", "--html", p], "is a folder"),
    ("info missing urdf", lambda p: ["info", "--robot", p / "none.urdf"], "no such file"),
    ("info unknown kind", lambda p: ["info", "--robot", "hexapod"], "unknown robot kind"),
    ("info loops without robot", lambda p: ["info", "--loops", p / "f.yaml"], "with --loops"),
    ("urdf out is a folder", lambda p: ["urdf", "--robot", "3-RPR", "--out", p], "is a directory"),
    (
        "urdf payload five-bar",
        lambda p: ["urdf", "--robot", "five-bar", "--payload", "1"],
        "no platform",
    ),
    ("urdf all without out", lambda p: ["urdf", "--robot", "all"], "needs --out"),
    (
        "simulate into the package",
        lambda p: ["simulate", "--duration", "0.01", "--out", ROOT / "planar_pm" / "x"],
        "inside the installed package",
    ),
]


CLI += [
    (
        "urdf into the package",
        lambda p: ["urdf", "--robot", "3-RPR", "--out", ROOT / "planar_pm" / "x" / "r.urdf"],
        "inside the installed package",
    ),
    (
        "urdf all onto a file",
        lambda p: ["urdf", "--robot", "all", "--out", p / "f"],
        "is an existing file",
    ),
    (
        "replay html into the package",
        lambda p: ["replay", p / "f", "--html", ROOT / "planar_pm" / "r.html"],
        "inside the installed package",
    ),
]


STUDY = ROOT / "studies" / "asctc_vs_sctc.toml"
CLI += [
    (
        "study missing file",
        lambda p: ["study", "run", p / "none.toml", "--out", p / "o"],
        "no such study file",
    ),
    ("study bad toml", lambda p: ["study", "run", p / "f", "--out", p / "o"], "not valid TOML"),
    (
        "study out is a file",
        lambda p: ["study", "run", STUDY, "--out", p / "f"],
        "is an existing file",
    ),
    (
        "study workers 0",
        lambda p: ["study", "run", STUDY, "--out", p / "o", "--workers", "0"],
        "--workers",
    ),
    (
        "study into the package",
        lambda p: ["study", "run", STUDY, "--out", ROOT / "planar_pm" / "x"],
        "inside the installed package",
    ),
    ("study report of nothing", lambda p: ["study", "report", p / "none"], "not a study folder"),
    ("study report of a file", lambda p: ["study", "report", p / "f"], "not a study folder"),
]

CLI += [
    (
        "workspace out is a file",
        lambda p: ["workspace", "--robot", "five-bar", "--out", p / "f"],
        "is an existing file",
    ),
    (
        "workspace into the package",
        lambda p: ["workspace", "--robot", "five-bar", "--out", ROOT / "planar_pm" / "x"],
        "inside the installed package",
    ),
    (
        "workspace phi of a 2-DOF robot",
        lambda p: ["workspace", "--robot", "five-bar", "--phi", "0.1", "--out", p / "o"],
        "no orientation",
    ),
    (
        "workspace bad mode",
        lambda p: ["workspace", "--mode", "+x+", "--out", p / "o"],
        "--mode",
    ),
    (
        "workspace mode of the wrong size",
        lambda p: ["workspace", "--mode", "++", "--out", p / "o"],
        "--mode",
    ),
    (
        "workspace resolution",
        lambda p: ["workspace", "--resolution", "2", "--out", p / "o"],
        "--resolution",
    ),
    (
        "workspace phi range reversed",
        lambda p: ["workspace", "--phi-range", "1", "0", "--resolution", "16", "--out", p / "o"],
        "--phi-range",
    ),
    ("check-path unknown kind", lambda p: ["check-path", "--robot", "hexapod"], "unknown robot"),
    ("check-path samples", lambda p: ["check-path", "--samples", "1"], "--samples"),
    ("check-path bad mode", lambda p: ["check-path", "--mode", "1,2,3"], "--mode"),
    ("check-path missing config", lambda p: ["check-path", "--config", p / "none.toml"], "none"),
    ("check-path duration -1", lambda p: ["check-path", "--duration", "-1"], "duration"),
]


@pytest.mark.parametrize(("label", "argv", "pattern"), CLI, ids=[c[0] for c in CLI])
def test_cli_faults_exit_2_with_one_line(label, argv, pattern, tmp_path, capsys):
    (tmp_path / "f").write_text("a file [")
    (tmp_path / "f.yaml").write_text("closed_loop: []\n")
    code, err = _cli(argv(tmp_path), capsys)
    assert code == 2, (label, err)
    assert err.startswith("planar-pm: error:") and pattern in err, err
    assert "Traceback" not in err and err.count("\n") <= 2
    assert not (ROOT / "planar_pm" / "x").exists()


def test_cli_interrupt_saves_the_partial_run_and_exits_130(tmp_path, capsys, monkeypatch):
    from planar_pm.control.ctc import CTC

    step = CTC.step

    def interrupted(self, t, q_a, qd_a, ref):
        if t >= 0.05:
            raise KeyboardInterrupt
        return step(self, t, q_a, qd_a, ref)

    monkeypatch.setattr(CTC, "step", interrupted)
    argv = ["simulate", "--controller", "ctc", "--duration", "1", "--out", tmp_path, "--no-figures"]
    code, err = _cli(argv, capsys)
    assert code == 130 and "interrupted; partial result written" in err
    res = pp.SimResult.load(tmp_path / "ctc.npz")
    assert res.status == "interrupted" and len(res) == 50  # t = 0 .. 0.049 s
    assert "CTC is partial** (interrupted)" in (tmp_path / "metrics.md").read_text()
    # paper: Ctrl-C stops the whole command (no SCTC, no ASCTC after it)
    argv = [
        "paper",
        "--preset",
        "paper",
        "--duration",
        "1",
        "--out",
        tmp_path / "p",
        "--no-figures",
    ]
    code, err = _cli([*argv, "--no-replay"], capsys)
    assert code == 130
    assert sorted(f.name for f in (tmp_path / "p" / "paper").glob("*.npz")) == ["ctc.npz"]


def test_cli_diverged_run_saves_its_partial_result(tmp_path, capsys):
    argv = [
        "simulate",
        "--controller",
        "ctc",
        "--set",
        "controller_params.Kp=1e9",
        "--duration",
        "1",
    ]
    code, err = _cli([*argv, "--out", tmp_path, "--no-figures"], capsys)
    assert code == 2 and "planar-pm: error: simulation stopped" in err
    res = pp.SimResult.load(tmp_path / "ctc.npz")
    assert res.status == "failed" and 0 < len(res) < 1001
    assert "partial** (failed)" in (tmp_path / "metrics.md").read_text()


def test_scalar_constant_and_broken_trajectories():
    class Scalar:  # written for a scalar t, as one naturally does
        def position(self, t):
            return [0.49 + 0.03 * math.cos(t), 0.37 + 0.03 * math.sin(t), math.pi / 2]

        def velocity(self, t):
            return [-0.03 * math.sin(t), 0.03 * math.cos(t), 0.0]

        def acceleration(self, t):
            return [-0.03 * math.cos(t), -0.03 * math.sin(t), 0.0]

    class Constant:  # one pose for any t, array or not
        def position(self, t):
            return np.array([0.5, 0.3, 0.1])

        def velocity(self, t):
            return np.zeros(3)

        def acceleration(self, t):
            return np.zeros(3)

    class NaNMidway(Constant):
        def position(self, t):
            return np.array([0.5, 0.3, math.nan if 0.4 < t < 0.6 else 0.1])

    t = np.linspace(0.0, 1.0, 11)
    tab = pp.JointReference(R3, Scalar()).tabulate(t)
    np.testing.assert_allclose(tab.X[:, 0], 0.49 + 0.03 * np.cos(t))
    assert pp.JointReference(R3, Constant()).tabulate(t).q.shape == (11, 3)
    with pytest.raises(pp.InvalidInputError, match=r"position\(t\) is not finite at t = 0.5 s"):
        pp.JointReference(R3, NaNMidway()).tabulate(t)


def test_metrics_say_what_the_settings_changed(tmp_path, capsys):
    argv = [
        "simulate",
        "--controller",
        "ctc",
        "--set",
        "trajectory.radius=0.02",
        "--duration",
        "0.05",
    ]
    assert cli.main([*argv, "--out", str(tmp_path), "--no-figures"]) == 0
    head = (tmp_path / "metrics.md").read_text().splitlines()[0]
    assert "(changed: duration, trajectory.radius)" in head


# -- every entry point x every kind of bad value: the library's error or a result ----------

RP = pp.load_robot("3-RPR")
FB_MAP = FB.workspace(resolution=16)
BAD_VALUES = [None, "x", True, math.nan, [1.0], np.zeros((2, 2)), -1.0, object()]
SWEEP = {
    "R3.inverse_kinematics": lambda v: R3.inverse_kinematics(v),
    "R3.forward_kinematics": lambda v: R3.forward_kinematics(v),
    "R3.configuration": lambda v: R3.configuration(v),
    "R3.jacobians": lambda v: R3.jacobians(v),
    "R3.singularity_measures": lambda v: R3.singularity_measures(v),
    "R3.check_pose": lambda v: R3.check_pose(v),
    "R3.in_workspace": lambda v: R3.in_workspace(v),
    "R3.reach_margin": lambda v: R3.reach_margin(v),
    "R3.passive_angles": lambda v: R3.passive_angles(v, X0),
    "R3.velocity_map": lambda v: R3.velocity_map(v),
    "R3.constraint_drift": lambda v: R3.constraint_drift(v, np.zeros(9)),
    "R3.open_chain_dynamics": lambda v: R3.open_chain_dynamics(v, np.zeros(9)),
    "R3.active_dynamics": lambda v: R3.active_dynamics(v, [0, 0, 0]),
    "R3.projected_dynamics": lambda v: R3.projected_dynamics(v, [0, 0, 0]),
    "R3.kinetic_energy": lambda v: R3.kinetic_energy(QA, v),
    "R3.assemble": lambda v: R3.assemble(v),
    "R3.jacobian_oz_rate": lambda v: R3.jacobian_oz_rate(R3.configuration(QA, X0), v),
    "FB.inverse_kinematics": lambda v: FB.inverse_kinematics(v),
    "FB.forward_kinematics": lambda v: FB.forward_kinematics(v),
    "FB.state": lambda v: FB.state(v),
    "FB.state_at": lambda v: FB.state_at(v),
    "FB.singularity_margins": lambda v: FB.singularity_margins(v),
    "FB.actuated_task_jacobian": lambda v: FB.actuated_task_jacobian(v),
    "FB.in_workspace": lambda v: FB.in_workspace(v),
    "FB.home guess": lambda v: FB.full_configuration(FB.inverse_kinematics(FB.home_pose), guess=v),
    "RP.inverse_kinematics": lambda v: RP.inverse_kinematics(v),
    "RP.forward_kinematics": lambda v: RP.forward_kinematics(v),
    "Friction": lambda v: pp.Friction(v),
    "Friction.torque": lambda v: pp.Friction().torque(v),
    "StepDisturbance": lambda v: pp.StepDisturbance(v)(1.0),
    "ConstantDisturbance": lambda v: pp.ConstantDisturbance(v)(1.0),
    "Circle center": lambda v: pp.Circle(center=v),
    "Circle omega": lambda v: pp.Circle(omega=v),
    "Quintic": lambda v: pp.Quintic(start=v, end=(0, 0, 0), duration=1.0),
    "Line duration": lambda v: pp.Line(start=(0, 0, 0), end=(1, 0, 0), duration=v),
    "JointReference.check": lambda v: pp.JointReference(R3, pp.Circle.paper()).check(v),
    "OpenLoop": lambda v: pp.simulate(pp.Plant(R3), pp.OpenLoop(v), None, 0.005, X0=X0),
    "Plant.reset": lambda v: pp.Plant(R3).reset(v),
    "Plant.step dt": lambda v: (lambda p: (p.reset(X0), p.step([0, 0, 0], v)))(pp.Plant(R3)),
    "SimResult.load": lambda v: pp.SimResult.load(v),
    "RRR3Params.with_payload": lambda v: pp.RRR3Params.paper().with_payload(v),
    "RRR3Params.with_scaled_masses": lambda v: pp.RRR3Params.paper().with_scaled_masses(v),
    "RRR3Robot.from_params": lambda v: pp.RRR3Robot.from_params(v),
    "ConstrainedDynamics": lambda v: pp.ConstrainedDynamics(v),
    "simulate Xdot0": lambda v: pp.simulate(
        pp.Plant(R3), pp.OpenLoop(), None, 0.005, X0=X0, Xdot0=v
    ),
    "simulate meta": lambda v: pp.simulate(pp.Plant(R3), pp.OpenLoop(), None, 0.005, X0=X0, meta=v),
    "simulate progress": lambda v: pp.simulate(
        pp.Plant(R3), pp.OpenLoop(), None, 0.005, X0=X0, progress=v
    ),
    "ASCTC centers": lambda v: pp.ASCTC(R3, centers=v),
    "ASCTC w0": lambda v: pp.ASCTC(R3, w0=v),
    "SCTC sigma": lambda v: pp.SCTC(R3, sigma=v),
    "CTC dt": lambda v: pp.CTC(R3, dt=v),
    "LoopDeclaration.from_yaml": lambda v: pp.LoopDeclaration.from_yaml(v),
    "robot_from_spec": lambda v: pp.robot_from_spec({"kind": "five-bar", "params": v}),
    "R3.assembly_modes": lambda v: R3.assembly_modes(v),
    "FB.assembly_modes starts": lambda v: FB.assembly_modes(FB_Q[FB.active_index], starts=v),
    "R3.working_modes": lambda v: R3.working_modes(v),
    "RP.working_modes starts": lambda v: RP.working_modes(RP.home_pose, starts=v),
    "FB.workspace phi": lambda v: FB.workspace(phi=v, resolution=16),
    "R3.workspace resolution": lambda v: R3.workspace(resolution=v),
    "R3.workspace bounds": lambda v: R3.workspace(bounds=v, resolution=16),
    "R3.workspace modes": lambda v: R3.workspace(modes=v, resolution=16),
    "R3.orientation_workspace": lambda v: R3.orientation_workspace(v, resolution=16, n_phi=2),
    "R3.orientation_workspace n_phi": lambda v: R3.orientation_workspace(
        (0, 1), n_phi=v, resolution=16
    ),
    "R3.check_path": lambda v: R3.check_path(v),
    "FB.check_path times": lambda v: FB.check_path([[0.125, 0.3]], v),
    "FB.check_path threshold": lambda v: FB.check_path([[0.125, 0.3]], threshold=v),
    "R3.orientation_workspace resolution": lambda v: R3.orientation_workspace(
        (0, 1), n_phi=1, resolution=v
    ),
    "R3.orientation_workspace bounds": lambda v: R3.orientation_workspace(
        (0, 1), n_phi=1, resolution=16, bounds=v
    ),
    "FB.workspace dynamic": lambda v: FB.workspace(resolution=16, dynamic=v),
    "WorkspaceMap.at": lambda v: FB_MAP.at(v),
    "FB.assembly_modes seed": lambda v: FB.assembly_modes(FB_Q[FB.active_index], seed=v),
    "FB.inverse_dynamics_batch Q": lambda v: FB.inverse_dynamics_batch(v, [[0, 0]], [[0, 0]]),
    "FB.inverse_dynamics_batch qdd": lambda v: FB.inverse_dynamics_batch([FB_Q], [[0, 0]], v),
    "FB.inverse_dynamics_batch tol": lambda v: FB.inverse_dynamics_batch(
        [FB_Q], [[0, 0]], [[0, 0]], tol=v
    ),
}


@pytest.mark.parametrize("entry", sorted(SWEEP))
def test_bad_values_at_every_entry_point_raise_library_errors(entry):
    """Each bad value either works (some are valid for some entries) or raises a
    PlanarPMError; never a raw TypeError/AttributeError/IndexError/ValueError."""
    raw = []
    for value in BAD_VALUES:
        try:
            SWEEP[entry](value)
        except pp.PlanarPMError:
            pass
        except Exception as exc:  # what this test is looking for
            raw.append(f"{value!r:.30}: {type(exc).__name__}: {exc}")
    assert not raw, "\n".join(raw)


# -- finite input whose result overflows (issue 20) ----------------------------------
#
# Every public numeric call either returns finite numbers or raises the library's
# error (InputOverflowError, naming the argument, where the result overflowed);
# never NaN or infinity for finite input.

HUGE = [1e150, 1e200, -1e200, 1e308]
RP = pp.load_robot("3-RPR")
RP_X = RP.home_pose
RP_QA = RP.inverse_kinematics(RP_X)
RP_Q = RP.pose_configuration(RP_X)
FB_X = FB.home_pose
FB_QA = FB_Q[FB.active_index]
R3_Q = R3.pose_configuration(X0)


def _huge(n: int, v: float, k: int = 0) -> np.ndarray:
    out = np.zeros(n)
    out[k] = v
    return out


def _controller_step(ctrl, robot, v):
    """One period of ``ctrl`` on its reference but for a huge measured rate."""
    ref = pp.JointReference(robot, robot.defaults.demo)(0.0)
    return ctrl.step(0.0, ref.q, _huge(robot.n_active, v), ref)


OVERFLOW = {}
for _name, _r, _qa, _X, _q in (
    ("R3", R3, QA, X0, R3_Q),
    ("FB", FB, FB_QA, FB_X, FB_Q),
    ("RP", RP, RP_QA, RP_X, RP_Q),
):
    _n = _r.n_active
    OVERFLOW.update(
        {
            f"{_name}.inverse_dynamics qd_a guess": (
                lambda v, r=_r, qa=_qa, X=_X, n=_n: r.inverse_dynamics(
                    qa, _huge(n, v), np.zeros(n), X
                )
            ),
            f"{_name}.inverse_dynamics qd_a q_guess": (
                lambda v, r=_r, qa=_qa, q=_q, n=_n: r.inverse_dynamics(
                    qa, _huge(n, v), np.zeros(n), q_guess=q
                )
            ),
            f"{_name}.inverse_dynamics qdd_a q_guess": (
                lambda v, r=_r, qa=_qa, q=_q, n=_n: r.inverse_dynamics(
                    qa, np.zeros(n), np.full(n, v), q_guess=q
                )
            ),
            f"{_name}.forward_dynamics qd_a q_guess": (
                lambda v, r=_r, qa=_qa, q=_q, n=_n: r.forward_dynamics(
                    qa, _huge(n, v), np.zeros(n), q_guess=q
                )
            ),
            f"{_name}.forward_dynamics tau_a q_guess": (
                lambda v, r=_r, qa=_qa, q=_q, n=_n: r.forward_dynamics(
                    qa, np.zeros(n), np.full(n, v) * (-1.0) ** np.arange(n), q_guess=q
                )
            ),
            f"{_name}.forward_dynamics qd_a guess": (
                lambda v, r=_r, qa=_qa, X=_X, n=_n: r.forward_dynamics(
                    qa, _huge(n, v), np.zeros(n), X
                )
            ),
            f"{_name}.state_at dynamics": (
                lambda v, r=_r, q=_q, n=_n: r.state_at(q, _huge(n, v)).dynamics()
            ),
            f"{_name}.state_at bias": lambda v, r=_r, q=_q, n=_n: r.state_at(q, _huge(n, v)).bias(),
            f"{_name}.state_at kinetic_energy": (
                lambda v, r=_r, q=_q, n=_n: r.state_at(q, _huge(n, v)).kinetic_energy()
            ),
            f"{_name}.state_at C": lambda v, r=_r, q=_q, n=_n: r.state_at(q, _huge(n, v)).C,
            f"{_name}.inverse_dynamics_batch": (
                lambda v, r=_r, q=_q, n=_n: r.inverse_dynamics_batch(
                    [q, q], [np.zeros(n), _huge(n, v)], np.zeros((2, n))
                )
            ),
            f"{_name}.forward_dynamics_batch": (
                lambda v, r=_r, q=_q, n=_n: r.forward_dynamics_batch(
                    [q, q], [np.zeros(n), _huge(n, v)], np.zeros((2, n))
                )
            ),
            f"{_name}.forward_kinematics": (
                lambda v, r=_r, qa=_qa, X=_X, n=_n: r.forward_kinematics(qa + _huge(n, v), guess=X)
            ),
            f"{_name}.inverse_kinematics": (
                lambda v, r=_r, X=_X: r.inverse_kinematics(X + _huge(len(X), v))
            ),
            f"{_name}.task_jacobian": lambda v, r=_r, q=_q: r.task_jacobian(q + _huge(r.nq, v)),
            f"{_name}.singularity_margins": (
                lambda v, r=_r, q=_q: r.singularity_margins(q + _huge(r.nq, v))
            ),
            f"{_name}.Plant.step": (
                lambda v, r=_r, X=_X, n=_n: (lambda p: (p.reset(X), p.step(_huge(n, v), 1e-3)))(
                    pp.Plant(r)
                )
            ),
            f"{_name}.CTC.step": lambda v, r=_r: _controller_step(pp.CTC(r), r, v),
            f"{_name}.SCTC.step": lambda v, r=_r: _controller_step(pp.SCTC(r), r, v),
            f"{_name}.ASCTC.step": lambda v, r=_r: _controller_step(pp.ASCTC(r), r, v),
            f"{_name}.joint_motion": (
                lambda v, r=_r, X=_X: r.joint_motion(
                    np.zeros(1), X[None], _huge(len(X), v)[None], np.zeros((1, len(X)))
                )
            ),
        }
    )
OVERFLOW["R3.active_dynamics"] = lambda v: R3.active_dynamics(QA, _huge(3, v), guess=X0)
OVERFLOW["Friction.torque"] = lambda v: pp.Friction(1e300, 1e300).torque([v, 0.0, 0.0])
OVERFLOW["Friction.power"] = lambda v: pp.Friction(1.0, 1e300).power([v, 0.0, 0.0])
OVERFLOW["Quintic.acceleration"] = lambda v: pp.Quintic(
    start=(0, 0, 0), end=(v, 0, 0), duration=1e-300
).acceleration(np.array([0.3e-300]))
OVERFLOW["Line.velocity"] = lambda v: pp.Line(
    start=(-v, 0, 0), end=(v, 0, 0), duration=1e-300
).velocity(np.array([0.0]))
OVERFLOW["R3.kinetic_energy"] = lambda v: R3.kinetic_energy(QA, _huge(3, v), guess=X0)


def _numbers(value, seen=None):
    """Every float in a result (arrays, floats, tuples, records), flattened."""
    if isinstance(value, (float, int, np.floating, np.integer)) and not isinstance(value, bool):
        return [float(value)]
    if isinstance(value, np.ndarray):
        return value.astype(float).ravel().tolist() if value.dtype.kind in "fiu" else []
    if isinstance(value, (tuple, list)):
        return [x for v in value for x in _numbers(v)]
    if hasattr(value, "__dataclass_fields__"):
        return [x for k in value.__dataclass_fields__ for x in _numbers(getattr(value, k))]
    return []


@pytest.mark.parametrize("entry", sorted(OVERFLOW))
def test_huge_finite_input_never_gives_nan_or_inf(entry):
    """A finite input whose result would overflow gives the library's error, never
    NaN or inf (on the compiled path the check is in C++, a status)."""
    for value in HUGE:
        try:
            out = OVERFLOW[entry](value)
        except pp.InputOverflowError as exc:
            assert exc.name in str(exc) and "overflows" in str(exc), exc
            continue
        except pp.PlanarPMError:
            continue
        nums = np.array(_numbers(out))
        assert np.isfinite(nums).all(), f"{entry} at {value:g}: {nums[~np.isfinite(nums)][:5]}"


def test_the_overflow_error_names_the_argument():
    with pytest.raises(
        pp.InputOverflowError, match=r"invalid qd_a: too large: inverse_dynamics"
    ) as e:
        R3.inverse_dynamics(QA, [1e200, 0, 0], [0, 0, 0], guess=X0)
    assert e.value.sizes["qd_a"] == 1e200 and e.value.name == "qd_a"
    with pytest.raises(pp.InputOverflowError, match=r"invalid qdd_a: too large") as e:
        R3.inverse_dynamics(QA, [0, 0, 0], [1e308, 1e308, 1e308], q_guess=R3_Q)
    with pytest.raises(pp.InputOverflowError, match=r"invalid tau_a: too large: forward_dynamics"):
        FB.forward_dynamics(FB_QA, [0, 0], [1e308, -1e308], guess=FB_X)
    assert isinstance(e.value, pp.InvalidInputError) and isinstance(e.value, ValueError)


def test_robot_files_that_are_not_text_are_refused(tmp_path):
    """A binary URDF, a non-UTF-8 loop file, a folder: the library's error, named."""
    good_urdf = ROOT / "urdf" / "five_bar.urdf"
    good_yaml = ROOT / "urdf" / "five_bar.yaml"
    binary = tmp_path / "bin.urdf"
    binary.write_bytes(b"\x00\xff\xfe<robot/>")
    latin = tmp_path / "latin.yaml"
    latin.write_bytes(b"closed_loop: [[a, b]] # caf\xe9\n")
    with pytest.raises(pp.UrdfError, match="is a binary file, not text"):
        pp.load_robot(binary, loops=good_yaml)
    with pytest.raises(pp.MechanismError, match=r"is not UTF-8 text \(byte 0xe9 at offset 27\)"):
        pp.load_robot(good_urdf, loops=latin)
    with pytest.raises(pp.MechanismError, match="no such loop file"):
        pp.load_robot(good_urdf, loops=tmp_path)
    with pytest.raises(pp.UrdfError, match="is a binary file"):
        pp.RRR3Robot.from_urdf(binary)


def test_a_duration_whose_period_count_overflows_is_refused():
    with pytest.raises(pp.InvalidParametersError, match="controller periods .* split the run"):
        pp.simulate(pp.Plant(R3), pp.OpenLoop(), None, 1e308, X0=X0)
