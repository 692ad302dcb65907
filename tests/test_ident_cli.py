"""Logs on disk, the identification report and ``planar-pm identify``."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import planar_pm as pp
from planar_pm import ident
from planar_pm.app import cli
from planar_pm.ident.logs import Log, columns, read_log, write_log

FIVE_BAR = pp.load_robot("five-bar")
JOINTS = FIVE_BAR.active_joints  # leg1_active, leg2_active


def _arrays(n: int = 120, joints: int = 2, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = 1e-3 * np.arange(n)
    return t, rng.normal(size=(n, joints)), rng.normal(size=(n, joints))


def _header(*names: str) -> str:
    return ",".join(names) + "\n"


# -- the formats ------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_a_log_reads_back_as_written(tmp_path, suffix):
    t, q, tau = _arrays()
    path = write_log(tmp_path / f"run{suffix}", (t, q, tau), FIVE_BAR)
    log = read_log(path, FIVE_BAR)
    assert isinstance(log, Log) and log.source == str(path)
    for got, want in ((log.t, t), (log.q_a, q), (log.tau_a, tau)):
        np.testing.assert_array_equal(got, want)  # shortest round-trip text: the same floats
    assert log.samples == 120 and log.n_active == 2
    assert log.period == pytest.approx(1e-3) and log.duration == pytest.approx(0.119)
    with pytest.raises(ValueError):
        log.q_a[0, 0] = 1.0  # read-only
    again = write_log(tmp_path / f"again{suffix}", log, FIVE_BAR)
    np.testing.assert_array_equal(read_log(again, FIVE_BAR).tau_a, tau)


def test_the_written_columns_are_named_by_joint(tmp_path):
    t, q, tau = _arrays()
    write_log(tmp_path / "run.csv", (t, q, tau), FIVE_BAR)
    head = (tmp_path / "run.csv").read_text().splitlines()[0]
    assert head == "t,q[leg1_active],q[leg2_active],tau[leg1_active],tau[leg2_active]"
    assert head.split(",") == list(columns(FIVE_BAR))
    write_log(tmp_path / "run.npz", (t, q, tau), FIVE_BAR)
    with np.load(tmp_path / "run.npz") as z:
        assert sorted(z.files) == sorted(columns(FIVE_BAR))
        np.testing.assert_array_equal(z["tau[leg2_active]"], tau[:, 1])


def test_csv_columns_in_any_order_with_extra_columns_and_comments(tmp_path):
    t, q, tau = _arrays(n=5)
    lines = [
        "# a robot's log, SI units",
        _header(
            "tau[leg2_active]",
            "mode",
            "q[leg2_active]",
            "t",
            "q[leg1_active]",
            "tau[leg1_active]",
            "temperature",
        ).strip(),
    ]
    for k in range(5):
        a, b, c, d, e = (float(x) for x in (tau[k, 1], q[k, 1], t[k], q[k, 0], tau[k, 0]))
        lines.append(f"{a!r},run,{b!r},{c!r}, {d!r} ,{e!r},21.5")
    path = tmp_path / "shuffled.csv"
    path.write_text("\ufeff" + "\n".join(lines) + "\n\n")  # a BOM, a blank last line
    log = read_log(path, FIVE_BAR)
    np.testing.assert_array_equal(log.q_a, q)
    np.testing.assert_array_equal(log.tau_a, tau)
    np.testing.assert_array_equal(log.t, t)


def test_npz_with_whole_arrays_and_a_saved_result(tmp_path):
    t, q, tau = _arrays()
    np.savez(tmp_path / "whole.npz", t=t, q_a=q, tau_a=tau, notes=np.arange(3))
    log = read_log(tmp_path / "whole.npz", FIVE_BAR)
    np.testing.assert_array_equal(log.tau_a, tau)
    res = pp.simulate(pp.Plant(FIVE_BAR), pp.CTC(FIVE_BAR), pp.Hold(FIVE_BAR.defaults.start), 0.01)
    res.save(tmp_path / "run.npz")
    log = read_log(tmp_path / "run.npz", FIVE_BAR)
    np.testing.assert_array_equal(log.q_a, res.q_a)
    np.testing.assert_array_equal(log.tau_a, res.tau)
    with pytest.raises(pp.InvalidInputError, match=r"a result of a robot with the actuated joints"):
        read_log(tmp_path / "run.npz", pp.load_robot("3-RPR"))


# -- the errors -------------------------------------------------------------------------


def test_a_missing_column_is_named_with_what_was_found(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text(
        _header("t", "q[leg1_active]", "q[leg2_active]", "tau[leg1_active]") + "0,1,2,3\n"
    )
    with pytest.raises(pp.InvalidInputError) as err:
        read_log(path, FIVE_BAR)
    text = str(err.value)
    assert text.startswith(f"invalid log {path}: no column 'tau[leg2_active]'"), text
    assert "(five_bar's actuated joints: leg1_active, leg2_active)" in text
    assert "found: t, q[leg1_active], q[leg2_active], tau[leg1_active]" in text
    path.write_text(_header("time", *columns(FIVE_BAR)[1:]) + "0,1,2,3,4\n")
    with pytest.raises(pp.InvalidInputError, match=r"no column 't' "):
        read_log(path, FIVE_BAR)
    np.savez(tmp_path / "no_tau.npz", t=np.zeros(3), q_a=np.zeros((3, 2)))
    with pytest.raises(
        pp.InvalidInputError,
        match=re.escape("no array tau_a (or tau[leg1_active], tau[leg2_active])"),
    ):
        read_log(tmp_path / "no_tau.npz", FIVE_BAR)
    np.savez(
        tmp_path / "one_tau.npz",
        t=np.zeros(3),
        q_a=np.zeros((3, 2)),
        **{"tau[leg1_active]": np.zeros(3)},
    )
    with pytest.raises(pp.InvalidInputError, match=re.escape("no array 'tau[leg2_active]'")):
        read_log(tmp_path / "one_tau.npz", FIVE_BAR)


def test_a_log_of_another_joint_count_is_refused(tmp_path):
    t, q, tau = _arrays(joints=3)
    rrr = pp.load_robot("3-RRR")
    write_log(tmp_path / "rrr.csv", (t, q, tau), rrr)
    with pytest.raises(pp.InvalidInputError) as err:
        read_log(tmp_path / "rrr.csv", FIVE_BAR)
    assert (
        "columns q[leg3_active], tau[leg3_active] of joints that five_bar does not have "
        "(its actuated joints: leg1_active, leg2_active): a log of another robot?"
    ) in str(err.value)
    np.savez(
        tmp_path / "rrr_joints.npz",
        t=t,
        **{f"q[leg{k + 1}_active]": q[:, k] for k in range(3)},
        **{f"tau[leg{k + 1}_active]": tau[:, k] for k in range(3)},
    )
    with pytest.raises(
        pp.InvalidInputError, match=re.escape("arrays q[leg3_active], tau[leg3_active]")
    ):
        read_log(tmp_path / "rrr_joints.npz", FIVE_BAR)
    # a passive joint's encoder is another column, not another robot
    log = Log(t, q[:, :2], tau[:, :2])
    write_log(tmp_path / "fb.csv", log, FIVE_BAR)
    text = (tmp_path / "fb.csv").read_text().splitlines()
    extra = [text[0] + ",q[leg1_passive]"] + [row + ",0.5" for row in text[1:]]
    (tmp_path / "fb.csv").write_text("\n".join(extra) + "\n")
    np.testing.assert_array_equal(read_log(tmp_path / "fb.csv", FIVE_BAR).q_a, q[:, :2])
    np.savez(tmp_path / "rrr.npz", t=t, q_a=q, tau_a=tau)
    with pytest.raises(
        pp.InvalidInputError,
        match=re.escape(
            "array 'q_a' has shape (120, 3), expected (N, 2): one column per actuated "
            "joint of five_bar (leg1_active, leg2_active)"
        ),
    ):
        read_log(tmp_path / "rrr.npz", FIVE_BAR)
    with pytest.raises(pp.InvalidInputError, match="it has 3 actuated joints, five_bar has 2"):
        write_log(tmp_path / "x.csv", (t, q, tau), FIVE_BAR)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "abc", ""])
def test_a_bad_cell_is_named_by_column_and_line(tmp_path, bad):
    path = tmp_path / "bad.csv"
    path.write_text(_header(*columns(FIVE_BAR)) + "0,1,2,3,4\n" + f"0.001,1,{bad},3,4\n")
    what = "is not a number" if bad in ("abc", "") else "is not finite"
    with pytest.raises(
        pp.InvalidInputError,
        match=re.escape(f"column 'q[leg2_active]', line 3: {bad!r} {what}"),
    ):
        read_log(path, FIVE_BAR)


def test_non_finite_arrays_and_other_faults(tmp_path):
    t, q, tau = _arrays()
    tau[7, 1] = np.nan
    np.savez(tmp_path / "nan.npz", t=t, q_a=q, tau_a=tau)
    with pytest.raises(
        pp.InvalidInputError, match=r"array 'tau_a' holds a non-finite value \(nan\)"
    ):
        read_log(tmp_path / "nan.npz", FIVE_BAR)
    with pytest.raises(
        pp.InvalidInputError, match=r"tau_a holds a non-finite value \(nan\) at sample 7, column 1"
    ):
        Log(t, q, tau)
    with pytest.raises(
        pp.InvalidInputError, match=r"times must increase: t\[3\] = 0.001 s follows"
    ):
        Log(np.r_[0.0, 1e-3, 2e-3, 1e-3], np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(pp.InvalidInputError, match="expected a .csv or .npz file, not '.txt'"):
        read_log(tmp_path / "run.txt", FIVE_BAR)
    with pytest.raises(pp.InvalidInputError, match="no such file"):
        read_log(tmp_path / "missing.csv", FIVE_BAR)
    (tmp_path / "junk.npz").write_bytes(b"\x00\x01 not a zip")
    with pytest.raises(pp.InvalidInputError, match=r"junk.npz: not a .npz"):
        read_log(tmp_path / "junk.npz", FIVE_BAR)
    (tmp_path / "semi.csv").write_text("t;q[leg1_active]\n0;1\n")
    with pytest.raises(pp.InvalidInputError, match="separated by commas"):
        read_log(tmp_path / "semi.csv", FIVE_BAR)
    (tmp_path / "one.csv").write_text(_header(*columns(FIVE_BAR)) + "0,1,2,3,4\n")
    with pytest.raises(pp.InvalidInputError, match="1 data rows: a log needs at least 2"):
        read_log(tmp_path / "one.csv", FIVE_BAR)


# -- the command, end to end --------------------------------------------------------------


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """Two logs of a five-bar 20 % heavier than its model, with viscous friction, under CTC:
    along a short optimised excitation (as in test_ident.py), as CSV, and along the kind's
    demo circle (another motion, to validate on), as .npz."""
    true = pp.load_robot("five-bar", params=FIVE_BAR.params.with_scaled_masses(1.2))
    ex = ident.excitation_trajectory(FIVE_BAR, 3.0, harmonics=4, samples=40, margin=0.12, seed=1)
    d = tmp_path_factory.mktemp("logs")
    paths = []
    for name, motion, duration in (
        ("excite.csv", ex, 3.0),
        ("check.npz", FIVE_BAR.defaults.demo, 2.0),
    ):
        plant = pp.Plant(true, friction=pp.Friction(0.0, 0.03, 0.0))
        res = pp.simulate(plant, pp.CTC(FIVE_BAR, Kp=400, Kv=40), motion, duration)
        assert res.status == "completed"
        paths.append(write_log(d / name, (res.t, res.q_a, res.tau), FIVE_BAR))
    return paths


def test_identify_writes_the_report(logs, tmp_path, capsys):
    excite, check = logs
    out = tmp_path / "report"
    argv = ["identify", str(excite), "--robot", "five-bar", "--out", str(out), "--cutoff", "20"]
    assert cli.main([*argv, "--validate", str(check), "--armature"]) == 0
    printed = capsys.readouterr().out
    assert "five_bar: wls on" in printed and "condition number" in printed
    assert "| base parameter | estimate | std | rel. std [%] |" in printed
    assert "residual RMS: leg1_active" in printed
    for name in ("identification.md", "torques.png", "residuals.png", "estimates.json"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
        assert f"wrote {out / name}" in printed
    md = (out / "identification.md").read_text()
    assert "| base parameter | estimate | std | rel. std [%] |" in md
    for section in (
        "## Estimates",
        "## Residuals",
        "## Validation",
        "## Actuator parameters",
        "## Unidentifiable parameters",
    ):
        assert section in md, section
    assert "| condition number |" in md and "leg1_active.fv" in md
    assert "out of the plane of motion" in md and "`leg1_active.Ixx`" in md
    # an armature adds to its link's Izz: not identified alone, and the report says so
    assert re.search(
        r"^\| leg1_active\.Ia \| \S+ \| kg m\^2 \| in a combination only \|$", md, re.M
    )
    assert re.search(r"^\| leg1_active\.fv \| \S+ \| N m s/rad \| alone \|$", md, re.M)
    est = json.loads((out / "estimates.json").read_text())
    assert len(est["names"]) == len(est["values"]) == len(est["std"]) >= 10
    # the identified robot as files, which a config or a study takes as --robot
    if (out / "identified.urdf").is_file():
        model = pp.ParallelRobot.from_urdf(out / "identified.urdf", out / "identified.yaml")
        assert model.n_active == 2
    else:
        assert "no identified robot written" in printed
    assert est["method"] == "wls" and est["joints"] == list(JOINTS)
    # the model is good: its prediction on the other motion is within 0.1 % of the efforts
    rel = [
        float(x)
        for x in re.findall(
            r"\| `[^`]*check.npz` \| leg\d_active \| .* \| (\S+) \|$", md, flags=re.M
        )
    ]
    assert len(rel) == 2 and max(rel) < 0.1, md
    viscous = est["actuator_parameters"]["leg1_active.fv"]
    assert viscous == pytest.approx(0.03, rel=0.05)


def test_several_logs_are_estimate_and_validation(logs, tmp_path, capsys):
    excite, check = logs
    out = tmp_path / "two"
    argv = ["identify", str(excite), str(check), "--robot", "five-bar", "--out", str(out)]
    assert cli.main([*argv, "--cutoff", "20", "--method", "ols", "--no-friction"]) == 0
    printed = capsys.readouterr().out
    assert f"validation on {check}: error RMS leg1_active" in printed
    md = (out / "identification.md").read_text()
    assert "## Estimates from each log" in md and "`excite.csv` | `check.npz` |" in md
    assert "`ols`: ordinary least squares" in md and "## Actuator parameters" not in md


def test_identify_faults_are_one_line(logs, tmp_path, capsys):
    excite, check = logs

    def fails(*extra) -> str:
        capsys.readouterr()
        code = cli.main(["identify", *map(str, extra), "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert code == 2 and err.startswith("planar-pm: error: ") and err.count("\n") == 1, err
        return err

    err = fails(excite, "--robot", "3-RRR")
    assert f"invalid log {excite}: no column 'q[leg3_active]'" in err
    err = fails(excite, "--robot", "five-bar", "--cutoff", "600")
    assert f"invalid log {excite}: invalid parameter 'cutoff'" in err and "below half" in err
    err = fails(excite, excite, "--robot", "five-bar")
    assert "a log given twice" in err
    slow = tmp_path / "slow.npz"
    log = read_log(check, FIVE_BAR)
    write_log(slow, (2.0 * log.t, log.q_a, log.tau_a), FIVE_BAR)
    assert "the logs differ in sampling period" in fails(excite, slow, "--robot", "five-bar")
    assert not (tmp_path / "o").exists()
    capsys.readouterr()
    assert cli.main(["identify", str(excite), "--out", str(tmp_path / "o")]) == 2
    assert "the following arguments are required: --robot" in capsys.readouterr().err


def test_the_report_takes_an_identification_only(logs, tmp_path):
    from planar_pm.ident.report import write_report

    log = read_log(logs[0], FIVE_BAR)
    with pytest.raises(pp.InvalidInputError, match="expected an Identification"):
        write_report("estimates", tmp_path, log=log)
    assert not any(tmp_path.iterdir())


def test_the_identification_study_runs_quick(tmp_path):
    """studies/identification.py (the guide's numbers), its quick size on the five-bar."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "studies" / "identification.py"
    run = subprocess.run(
        [sys.executable, str(script), "--quick", "--kinds", "five-bar", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    rows = json.loads((tmp_path / "identification.json").read_text())
    assert rows[0]["kind"] == "five-bar"
    assert max(rows[0]["exact"]["relative_rms_error"]) < 1e-3
    assert max(rows[0]["sensors"]["relative_rms_error"]) < 0.02
