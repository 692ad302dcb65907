"""The compiled core against the Python reference, and the choice between them.

Both paths on every shipped robot and on a robot loaded from its files, at
random states, to 1e-12 relative; the fallbacks (not built, another
Pinocchio, PLANAR_PM_BACKEND=python, a 6d loop, no convergence) each checked
in a fresh interpreter where they depend on import time.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.core import compiled

ROOT = Path(__file__).resolve().parent.parent
FILES = {"3-RRR": "planar_3rrr", "3-RPR": "planar_3rpr", "five-bar": "five_bar"}
ON_PYTHON = os.environ.get("PLANAR_PM_BACKEND", "").lower() == "python"
#: The compiled loop repeats the Python loop's floating-point operations in the
#: same order, so on the machine that built it the two records are bit-identical;
#: the tests allow this much (relative, and absolute near zero) because another
#: CPU's kernels (numpy's dispatch, OpenBLAS) may change a last bit.
SAME_LOOP_RTOL, SAME_LOOP_ATOL = 1e-13, 1e-15


def _close(x, y) -> bool:
    """``x`` and ``y`` equal to :data:`SAME_LOOP_RTOL` (NaN where both are NaN)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return x.shape == y.shape and np.allclose(
        x, y, rtol=SAME_LOOP_RTOL, atol=SAME_LOOP_ATOL, equal_nan=True
    )


needs_compiled = pytest.mark.skipif(
    compiled.BACKEND != "compiled", reason=f"compiled core not in use: {compiled.REASON}"
)


def test_the_compiled_core_is_built_where_a_compiler_is():
    """make test installs with the build: on a machine with a C++ compiler it must be there."""
    if ON_PYTHON or shutil.which("c++") is None:
        pytest.skip("Python path asked for, or no C++ compiler")
    assert compiled.BACKEND == "compiled", compiled.REASON
    assert "Pinocchio" in compiled.describe()


def _robots():
    out = [(name, pp.load_robot(name)) for name in FILES]
    stem = ROOT / "urdf" / FILES["five-bar"]
    out.append(("five-bar files", pp.ParallelRobot.from_urdf(f"{stem}.urdf", f"{stem}.yaml")))
    return out


@needs_compiled
@pytest.mark.parametrize(("label", "robot"), _robots(), ids=[r[0] for r in _robots()])
def test_compiled_inverse_dynamics_equals_the_python_path(label, robot):
    rng = np.random.default_rng(4)
    X0 = np.array(robot.defaults.start if robot.kind != "urdf" else robot.home_pose)
    q0 = robot.pose_configuration(X0, check=False)
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False  # this user's calls take the Python path
    for _ in range(25):
        q = robot.full_configuration(
            q0[robot.active_index] + rng.normal(0, 0.02, robot.n_active), q_guess=q0
        )
        qa = q[robot.active_index]
        qd, qdd = rng.normal(0, 1, robot.n_active), rng.normal(0, 3, robot.n_active)
        guess = q + rng.normal(0, 1e-3, robot.nq)  # a control period away
        tau_c, q_c = robot.inverse_dynamics_and_configuration(qa, qd, qdd, q_guess=guess, data=d_c)
        raw_tau, raw_q = np.empty(robot.n_active), np.empty(robot.nq)  # no silent fallback
        status = d_c.compiled.inverse_dynamics(qa, qd, qdd, guess, 1e-14, 50, raw_tau, raw_q)
        assert status == 0 and np.array_equal(raw_tau, tau_c)
        st = robot.state(qa, qd, q_guess=guess, data=d_p)  # the Python path
        tau_p = st.inverse_dynamics(qdd)
        assert np.abs(tau_c - tau_p).max() <= 1e-12 * np.abs(tau_p).max()
        gap = q_c - st.q
        gap[robot._revolute_indices] = (gap[robot._revolute_indices] + np.pi) % (2 * np.pi) - np.pi
        assert np.abs(gap).max() <= 1e-12
    assert d_c.compiled is not None and d_c.compiled is not False


@needs_compiled
@pytest.mark.parametrize(("label", "robot"), _robots(), ids=[r[0] for r in _robots()])
def test_compiled_forward_dynamics_equals_the_python_path(label, robot):
    rng = np.random.default_rng(5)
    X0 = np.array(robot.defaults.start if robot.kind != "urdf" else robot.home_pose)
    q0 = robot.pose_configuration(X0, check=False)
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False  # this user's calls take the Python path
    for _ in range(25):
        q = robot.full_configuration(
            q0[robot.active_index] + rng.normal(0, 0.02, robot.n_active), q_guess=q0
        )
        qa, qd, tau = (
            q[robot.active_index],
            rng.normal(0, 1, robot.n_active),
            rng.normal(0, 2, robot.n_active),
        )
        guess = q + rng.normal(0, 1e-3, robot.nq)
        qdd_c = robot.forward_dynamics(qa, qd, tau, q_guess=guess, data=d_c)
        qdd_p = robot.forward_dynamics(qa, qd, tau, q_guess=guess, data=d_p)
        assert np.abs(qdd_c - qdd_p).max() <= 1e-12 * np.abs(qdd_p).max()
        # and back: the compiled inverse dynamics of it is tau
        tau_back = robot.inverse_dynamics(qa, qd, qdd_c, q_guess=guess, data=d_c)
        assert np.abs(tau_back - tau).max() <= 1e-11 * max(1.0, np.abs(tau).max())
    assert d_p.compiled is False


@pytest.mark.parametrize(("label", "robot"), _robots(), ids=[r[0] for r in _robots()])
def test_batched_inverse_dynamics_equals_one_state_at_a_time(label, robot):
    rng = np.random.default_rng(6)
    X0 = np.array(robot.defaults.start if robot.kind != "urdf" else robot.home_pose)
    q0 = robot.pose_configuration(X0, check=False)
    Q = np.array(
        [
            robot.full_configuration(
                q0[robot.active_index] + rng.normal(0, 0.02, robot.n_active), q_guess=q0
            )
            for _ in range(40)
        ]
    )
    QD, QDD = rng.normal(size=(40, robot.n_active)), rng.normal(size=(40, robot.n_active))
    tau = robot.inverse_dynamics_batch(Q, QD, QDD)
    for k in (0, 17, 39):  # the reference: a State per row
        ref = robot.state_at(Q[k], QD[k]).inverse_dynamics(QDD[k])
        assert np.abs(tau[k] - ref).max() <= 1e-12 * np.abs(ref).max()
    d = robot.create_data()
    d.compiled = False
    assert (
        np.abs(robot.inverse_dynamics_batch(Q, QD, QDD, data=d) - tau).max()
        <= 1e-12 * np.abs(tau).max()
    )
    bad = Q.copy()
    bad[5, robot.dependent_index[0]] += 0.1
    with pytest.raises(pp.AssemblyError, match="row 5"):
        robot.inverse_dynamics_batch(bad, QD, QDD)
    with pytest.raises(pp.InvalidInputError):
        robot.inverse_dynamics_batch(Q, QD[:3], QDD)
    with pytest.raises(pp.InvalidInputError):
        robot.inverse_dynamics_batch(Q[:, :2], QD, QDD)


@needs_compiled
@pytest.mark.parametrize(("label", "robot"), _robots(), ids=[r[0] for r in _robots()])
def test_compiled_matrices_equal_the_python_path(label, robot):
    """W, Wdot, M_a, C_a, g_a (and M_o, C_o) of State.dynamics(), both paths."""
    rng = np.random.default_rng(7)
    X0 = np.array(robot.defaults.start if robot.kind != "urdf" else robot.home_pose)
    q0 = robot.pose_configuration(X0, check=False)
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False
    for _ in range(10):
        q = robot.full_configuration(
            q0[robot.active_index] + rng.normal(0, 0.02, robot.n_active), q_guess=q0
        )
        qd = rng.normal(0, 1, robot.n_active)
        a = robot.state_at(q, qd, data=d_c).dynamics()
        b = robot.state_at(q, qd, data=d_p).dynamics()
        for name in ("W", "Wdot", "M", "C", "g", "M_o", "C_o", "qd"):
            x, y = getattr(a, name), getattr(b, name)
            assert np.abs(x - y).max() <= 1e-12 * max(np.abs(y).max(), 1.0), name
    assert d_c.compiled is not None and d_c.compiled is not False


@needs_compiled
def test_where_the_compiled_newton_fails_the_python_path_raises_the_library_error():
    robot = pp.load_robot("five-bar")
    q = robot.pose_configuration(robot.home_pose)
    with pytest.raises(pp.AssemblyError):
        robot.inverse_dynamics_and_configuration([np.pi, 0.0], [0, 0], [0, 0], q_guess=q)


def _fresh(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-W", "always", "-c", code],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, **env},
    )


def test_the_backend_can_be_forced_to_python_without_a_warning():
    res = _fresh(
        "from planar_pm.core import compiled; print(compiled.BACKEND, '|', compiled.REASON)",
        PLANAR_PM_BACKEND="python",
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "python | PLANAR_PM_BACKEND=python"
    assert "RuntimeWarning" not in res.stderr


def test_an_extension_of_another_pinocchio_is_refused_with_one_warning():
    code = (
        "import sys, types\n"
        "fake = types.ModuleType('planar_pm._compiled')\n"
        "fake.pinocchio_version = '3.0.0'\n"
        "sys.modules['planar_pm._compiled'] = fake\n"
        "from planar_pm.core import compiled\n"
        "import planar_pm as pp\n"
        "r = pp.load_robot('five-bar')\n"
        "q = r.pose_configuration(r.home_pose)\n"
        "r.inverse_dynamics_and_configuration(q[r.active_index], [0, 0], [0, 0], q_guess=q)\n"
        "print(compiled.BACKEND)\n"
    )
    res = _fresh(code, PLANAR_PM_BACKEND="")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "python"
    assert res.stderr.count("RuntimeWarning") == 1
    assert "Pinocchio 3.0.0" in res.stderr and "this is Pinocchio 4." in res.stderr


def test_a_missing_extension_runs_the_python_path_with_one_warning():
    code = (
        "import sys\n"
        "sys.modules['planar_pm._compiled'] = None  # import fails, as when not built\n"
        "from planar_pm.core import compiled\n"
        "import planar_pm as pp\n"
        "r = pp.load_robot('3-RPR')\n"
        "q = r.pose_configuration(r.home_pose)\n"
        "print(r.inverse_dynamics_and_configuration(q[r.active_index], [0] * 3, [0] * 3,"
        " q_guess=q)[0].shape, compiled.BACKEND)\n"
    )
    res = _fresh(code, PLANAR_PM_BACKEND="")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "(3,) python"
    assert res.stderr.count("RuntimeWarning") == 1 and "not built" in res.stderr


def test_info_says_which_path_runs():
    res = subprocess.run(
        [sys.executable, "-m", "planar_pm.app.cli", "info", "--robot", "five-bar"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr
    line = [x for x in res.stdout.splitlines() if "hot path" in x][0]
    assert ("compiled (Pinocchio" in line) == (compiled.BACKEND == "compiled"), line


@needs_compiled
@pytest.mark.parametrize("name", list(FILES))
def test_the_compiled_plant_step_equals_the_python_step(name):
    robot = pp.load_robot(name)
    d = robot.defaults
    for fr, dist in (
        (pp.Friction(*d.friction), None),
        (pp.Friction(0.4, 0.5, 0.01), pp.StepDisturbance(0.05, tuple([0.01] * robot.n_active))),
        (pp.Friction.paper(), pp.ConstantDisturbance(tuple([-0.02] * robot.n_active))),
    ):
        a = pp.Plant(robot, friction=fr, disturbance=dist)
        b = pp.Plant(robot, friction=fr, disturbance=dist)
        b._stepper = None  # the Python RK4, the reference
        assert a._stepper is not None
        for p in (a, b):
            p.reset(np.array(d.start))
        tau = np.linspace(0.2, -0.3, robot.n_active)
        for _ in range(120):
            a.step(tau, 1e-3)
            b.step(tau, 1e-3)
        assert np.abs(a.q - b.q).max() <= 1e-13
        assert np.abs(a.v - b.v).max() <= 1e-12 * max(np.abs(b.v).max(), 1.0)


def test_a_disturbance_of_ones_own_runs_the_python_step():
    robot = pp.load_robot("five-bar")
    plant = pp.Plant(robot, disturbance=lambda t: np.array([0.01 * t, 0.0]))
    assert plant._stepper is None
    plant.reset(robot.home_pose)
    plant.step([0.0, 0.0], 1e-3)
    assert np.isfinite(plant.q).all()


SPLIT_LINK = """
  <link name="half"><inertial><origin xyz="0.075 0 0"/><mass value="0.1"/>
    <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.001"/></inertial></link>
  <joint name="e_joint" type="revolute"><parent link="leg1_tip"/><child link="half"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="-12" upper="12"/>
  </joint>
  <link name="half_end"/>
  <joint name="half_end_joint" type="fixed"><parent link="half"/><child link="half_end"/>
    <origin xyz="0.15 0 0" rpy="0 0 0"/></joint>
  <link name="leg2_mid"/>
  <joint name="leg2_mid_joint" type="fixed"><parent link="leg2_distal"/><child link="leg2_mid"/>
    <origin xyz="0.15 0 0" rpy="0 0 3.141592653589793"/></joint>
</robot>"""


@needs_compiled
def _six_d_robot(tmp_path):
    """The five-bar with distal link 2 split and welded (a 6d cut, as in test_robots),
    and a configuration near its home pose."""
    from planar_pm.robots import five_bar

    urdf = tmp_path / "fb6.urdf"
    text = five_bar.generate_urdf_text(five_bar.FiveBarParams.default())
    urdf.write_text(text.replace("</robot>", SPLIT_LINK))
    decl = pp.LoopDeclaration.from_yaml_text(
        "closed_loop: [[half_end, leg2_mid]]\ntype: [6d]\nname_mot: [leg1_active, leg2_active]\n"
        "planar_pm: {task_frame: leg1_tip, task_coordinates: [x, y], gravity: [0.0, -9.81, 0.0]}\n"
    )
    r = pp.ParallelRobot.from_urdf(urdf, decl)
    kind = pp.load_robot("five-bar")
    qk = kind.pose_configuration(kind.home_pose)
    q0 = np.zeros(r.nq)
    for name in ("leg1_active", "leg1_passive", "leg2_active", "leg2_passive"):
        q0[r.model.joints[r.model.getJointId(name)].idx_q] = qk[
            kind.model.joints[kind.model.getJointId(name)].idx_q
        ]
    return r, r.full_configuration(q0[r.active_index], q_guess=q0 + 0.01)


@needs_compiled
def test_a_6d_loop_plant_step_is_compiled_and_equal(tmp_path):
    r, q = _six_d_robot(tmp_path)
    a, b = pp.Plant(r), pp.Plant(r)
    b._stepper = None
    assert a._stepper is not None
    for p in (a, b):
        p.q, p.v, p.t = q.copy(), np.zeros(r.nv), 0.0
    for _ in range(100):
        a.step([0.01, -0.02], 1e-3)
        b.step([0.01, -0.02], 1e-3)
    assert np.abs(a.q - b.q).max() <= 1e-13 and np.abs(a.v - b.v).max() <= 1e-12


@needs_compiled
def test_a_6d_loop_runs_the_compiled_controllers_path_equal_to_python(tmp_path):
    """log6 residual rows, Jlog6 Jacobian, the spatial drift and the polarised Gdot W."""
    r, q = _six_d_robot(tmp_path)
    d_c, d_p = r.create_data(), r.create_data()
    d_p.compiled = False
    assert r._compiled_chain(d_c) is not None
    rng = np.random.default_rng(21)
    qa0 = q[r.active_index]
    for _ in range(15):
        qa = qa0 + rng.normal(0, 0.02, 2)
        qd, qdd = rng.normal(0, 1, 2), rng.normal(0, 3, 2)
        guess = q + rng.normal(0, 1e-3, r.nq)
        tau_c, q_c = r.inverse_dynamics_and_configuration(qa, qd, qdd, q_guess=guess, data=d_c)
        tau_p, q_p = r.inverse_dynamics_and_configuration(qa, qd, qdd, q_guess=guess, data=d_p)
        assert np.abs(tau_c - tau_p).max() <= 1e-12 * np.abs(tau_p).max()
        assert np.abs(q_c - q_p).max() <= 1e-12
        raw_tau, raw_q = np.empty(2), np.empty(r.nq)  # the compiled call itself, no fallback
        assert d_c.compiled.inverse_dynamics(qa, qd, qdd, guess, 1e-14, 50, raw_tau, raw_q) == 0
        assert np.array_equal(raw_tau, tau_c)
        fd_c = r.forward_dynamics(qa, qd, tau_c, q_guess=q_c, data=d_c)
        assert np.abs(fd_c - qdd).max() <= 1e-10 * np.abs(qdd).max()
        a = r.state_at(q_c, qd, data=d_c).dynamics()
        b = r.state_at(q_p, qd, data=d_p).dynamics()
        M = np.empty((r.nv, r.nv))
        outs = (np.empty((r.nv, 2)), np.empty((r.nv, 2)), M, M.copy(), np.empty((2, 2)))
        assert d_c.compiled.dynamics(q_c, qd, *outs, np.empty((2, 2)), np.empty(2)) == 0
        for name in ("W", "Wdot", "M", "C", "g", "M_o", "C_o"):
            x, y = getattr(a, name), getattr(b, name)
            assert np.abs(x - y).max() <= 1e-10 * max(np.abs(y).max(), 1.0), name
    Q = np.array([q_c, q_p])
    tau = r.inverse_dynamics_batch(Q, np.ones((2, 2)), np.ones((2, 2)))
    ref = r.inverse_dynamics_batch(Q, np.ones((2, 2)), np.ones((2, 2)), data=d_p)
    assert np.abs(tau - ref).max() <= 1e-12 * np.abs(ref).max()


def _assembled(robot, n, seed):
    rng = np.random.default_rng(seed)
    X0 = np.array(robot.defaults.start if robot.kind != "urdf" else robot.home_pose)
    q0 = robot.pose_configuration(X0, check=False)
    return rng, np.array(
        [
            robot.full_configuration(
                q0[robot.active_index] + rng.normal(0, 0.02, robot.n_active), q_guess=q0
            )
            for _ in range(n)
        ]
    )


@pytest.mark.parametrize(("label", "robot"), _robots(), ids=[r[0] for r in _robots()])
def test_batched_forward_dynamics_equals_one_state_at_a_time(label, robot):
    rng, Q = _assembled(robot, 40, 11)
    QD, TAU = rng.normal(size=(40, robot.n_active)), rng.normal(size=(40, robot.n_active))
    qdd = robot.forward_dynamics_batch(Q, QD, TAU)
    for k in (0, 23, 39):  # the reference: a State per row
        ref = robot.state_at(Q[k], QD[k]).forward_dynamics(TAU[k])
        assert np.abs(qdd[k] - ref).max() <= 1e-12 * np.abs(ref).max()
    # and back: the batched inverse dynamics of those accelerations gives the efforts
    back = robot.inverse_dynamics_batch(Q, QD, qdd)
    assert np.abs(back - TAU).max() <= 1e-10 * np.abs(TAU).max()
    d = robot.create_data()
    d.compiled = False
    assert (
        np.abs(robot.forward_dynamics_batch(Q, QD, TAU, data=d) - qdd).max()
        <= 1e-12 * np.abs(qdd).max()
    )
    bad = Q.copy()
    bad[7, robot.dependent_index[0]] += 0.1
    with pytest.raises(pp.AssemblyError, match="row 7"):
        robot.forward_dynamics_batch(bad, QD, TAU)
    assert robot.forward_dynamics_batch(bad, QD, TAU, tol=None).shape == (40, robot.n_active)
    with pytest.raises(pp.InvalidInputError):
        robot.forward_dynamics_batch(Q, QD, TAU[:, :1])


@needs_compiled
def test_batches_on_several_threads_give_the_same_numbers():
    """Rows are split among threads, each with its own scratch: bit-identical to one thread."""
    robot = pp.load_robot("3-RRR")
    rng, Q = _assembled(robot, 50, 12)
    Q = np.repeat(Q, 12, axis=0)  # 600 rows: enough for two threads
    QD, QDD = rng.normal(size=(600, 3)), rng.normal(size=(600, 3))
    one = robot.inverse_dynamics_batch(Q, QD, QDD, threads=1)
    for threads in (None, 2, 3):
        assert np.array_equal(robot.inverse_dynamics_batch(Q, QD, QDD, threads=threads), one)
        assert np.array_equal(
            robot.forward_dynamics_batch(Q, QD, QDD, threads=threads),
            robot.forward_dynamics_batch(Q, QD, QDD, threads=1),
        )
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(pp.InvalidInputError, match="threads"):
            robot.inverse_dynamics_batch(Q, QD, QDD, threads=bad)
    singular = Q.copy()
    singular[300] = robot.pose_configuration(robot.home_pose)  # fine row, then a bad one
    singular[301, robot.dependent_index[0]] += 0.05
    with pytest.raises(pp.AssemblyError, match="row 301"):
        robot.inverse_dynamics_batch(singular, QD, QDD)


@needs_compiled
@pytest.mark.parametrize(("label", "robot"), _robots(), ids=[r[0] for r in _robots()])
def test_calls_chained_on_the_returned_configuration_follow_the_python_path(label, robot):
    """q_guess = the configuration the last call returned: the compiled core predicts
    along that configuration's W first; it must land on the same root as the reference."""
    rng = np.random.default_rng(13)
    X0 = np.array(robot.defaults.start if robot.kind != "urdf" else robot.home_pose)
    q = robot.pose_configuration(X0, check=False)
    qa = q[robot.active_index].copy()
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False
    q_c = q_p = q
    for k in range(60):
        step = 1e-3 if k != 30 else 0.05  # one jump: the prediction is far off there
        qa = qa + rng.normal(0, step, robot.n_active)
        qd, qdd = rng.normal(0, 1, robot.n_active), rng.normal(0, 3, robot.n_active)
        tau_c, q_c = robot.inverse_dynamics_and_configuration(qa, qd, qdd, q_guess=q_c, data=d_c)
        tau_p, q_p = robot.inverse_dynamics_and_configuration(qa, qd, qdd, q_guess=q_p, data=d_p)
        assert np.abs(tau_c - tau_p).max() <= 1e-12 * np.abs(tau_p).max(), k
        assert np.abs(q_c - q_p).max() <= 1e-12, k
        qdd_c = robot.forward_dynamics(qa, qd, tau_c, q_guess=q_c, data=d_c)
        assert np.abs(qdd_c - qdd).max() <= 1e-10 * np.abs(qdd).max(), k


@needs_compiled
def test_the_compiled_fast_path_takes_any_input_the_python_path_takes():
    """Lists, int arrays, strided views: the same numbers; bad input: the library's errors."""
    robot = pp.load_robot("3-RRR")
    q = robot.pose_configuration(robot.defaults.start)
    qa = q[robot.active_index]
    ref = robot.inverse_dynamics(qa, [0.1, 0.2, 0.3], [1.0, 2.0, 3.0], q_guess=q)
    wide = np.zeros((3, 2))
    wide[:, 0] = [1.0, 2.0, 3.0]
    for qdd in ([1, 2, 3], np.array([1, 2, 3]), wide[:, 0], (1.0, 2.0, 3.0)):
        tau = robot.inverse_dynamics(list(qa), np.array([0.1, 0.2, 0.3]), qdd, q_guess=list(q))
        assert np.abs(tau - ref).max() <= 1e-12 * np.abs(ref).max()
    with pytest.raises(pp.InvalidInputError, match="qdd_a"):
        robot.inverse_dynamics(qa, [0, 0, 0], [1, 2], q_guess=q)
    with pytest.raises(pp.InvalidInputError, match="q_guess"):
        robot.inverse_dynamics(qa, [0, 0, 0], [1, 2, 3], q_guess=q[:5])
    with pytest.raises(pp.NonFiniteInputError, match="qd_a"):
        robot.inverse_dynamics(qa, [0, np.nan, 0], [1, 2, 3], q_guess=q)
    with pytest.raises(pp.NonFiniteInputError, match="tau_a"):
        robot.forward_dynamics(qa, [0, 0, 0], [1, np.inf, 3], q_guess=q)
    with pytest.raises(pp.InvalidInputError, match="q_a"):
        robot.forward_dynamics("abc", [0, 0, 0], [1, 2, 3], q_guess=q)


def _both_loops(monkeypatch, make, duration, **kw):
    """simulate() with the compiled loop and with the Python loop (same compiled step)."""
    from planar_pm.sim import simulation

    out = []
    for compiled_loop in (True, False):
        plant, ctl, ref = make()
        assert plant._stepper is not None
        with monkeypatch.context() as m:
            if not compiled_loop:
                m.setattr(simulation, "_compiled_loop", lambda p: None)
            try:
                res = pp.simulate(plant, ctl, ref, duration, progress=False, **kw)
            except pp.SimulationError as exc:
                res = exc
        out.append((res, plant))
    return out


def _same_record(a, b):
    for name in ("t", "q_a", "qd_a", "X", "tau", "tau_applied", "q_ref", "qd_ref", "qdd_ref"):
        x, y = getattr(a, name), getattr(b, name)
        assert _close(x, y), name
    # the frames' residual against a kind's closed form: rounding only
    assert np.abs(a.residual - b.residual).max() <= 1e-15
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        assert _close(a.signals[name], b.signals[name]), name
    assert (a.status, a.message) == (b.status, b.message)


@needs_compiled
@pytest.mark.parametrize(
    ("name", "controller", "sim_dt", "limit"),
    [
        ("3-RRR", "CTC", None, None),
        ("3-RRR", "ASCTC", 5e-4, 2.0),
        ("3-RPR", "SCTC", None, None),
        ("five-bar", "CTC", None, 0.05),
    ],
)
def test_the_compiled_loop_equals_the_python_loop(monkeypatch, name, controller, sim_dt, limit):
    """Every recorded number, the signals and the plant's final state: to SAME_LOOP_RTOL
    (bit-identical on the machine that built the compiled core)."""

    def make():
        robot = pp.load_robot(name)
        d = robot.defaults
        plant = pp.Plant(robot, friction=pp.Friction(*d.friction), torque_limit=limit)
        return plant, getattr(pp, controller)(robot), d.demo

    X0 = pp.load_robot(name).defaults.start
    (a, pa), (b, pb) = _both_loops(monkeypatch, make, 0.3, X0=X0, sim_dt=sim_dt)
    assert a.status == "completed" and len(a.t) == 301
    _same_record(a, b)
    assert _close(pa.q, pb.q) and _close(pa.v, pb.v) and _close(pa.t, pb.t)
    assert pa.projections == pb.projections
    assert _close(pa.last_applied, pb.last_applied)
    assert abs(pa.last_residual - pb.last_residual) <= 1e-15  # frames' vs closed form
    assert _close(pa.pose(), pb.pose())
    if limit is not None:
        assert np.abs(a.tau_applied).max() <= limit < np.abs(a.tau).max()


class _FailsAt(pp.CTC):
    """A CTC that raises (or is interrupted) at a given time."""

    def __init__(self, robot, t_stop, exc):
        super().__init__(robot)
        self.t_stop, self.exc = t_stop, exc

    def step(self, t, q_a, qd_a, ref):
        if t >= self.t_stop:
            raise self.exc
        return super().step(t, q_a, qd_a, ref)


@needs_compiled
def test_a_run_stopped_in_the_compiled_loop_keeps_the_same_record(monkeypatch):
    robot = pp.load_robot("3-RRR")
    d = robot.defaults

    def stops(exc):
        return lambda: (pp.Plant(robot), _FailsAt(robot, 0.0405, exc), d.demo)

    # the controller's own exception: a SimulationError whose result has 41 rows
    (a, pa), (b, pb) = _both_loops(monkeypatch, stops(ZeroDivisionError("boom")), 0.1)
    assert isinstance(a, pp.SimulationError) and isinstance(b, pp.SimulationError)
    assert str(a) == str(b) and "boom" in str(a)
    assert len(a.result.t) == 41
    _same_record(a.result, b.result)
    assert _close(pa.q, pb.q) and _close(pa.t, pb.t)
    # Ctrl-C: what was computed, status interrupted
    (a, pa), (b, pb) = _both_loops(monkeypatch, stops(KeyboardInterrupt()), 0.1)
    assert a.status == b.status == "interrupted" and len(a.t) == 41
    _same_record(a, b)

    # the plant comes apart (a residual tolerance no step can meet)
    def tight():
        plant = pp.Plant(robot, residual_tol=1e-30, project_tol=1.0)
        return plant, pp.CTC(robot), d.demo

    (a, pa), (b, pb) = _both_loops(monkeypatch, tight, 0.1)
    assert isinstance(a, pp.SimulationError) and str(a) == str(b)
    assert "loop-closure residual" in str(a)
    _same_record(a.result, b.result)
    assert _close(pa.q, pb.q) and _close(pa.t, pb.t)


@needs_compiled
def test_a_plant_subclass_with_its_own_measurement_runs_the_python_loop():
    from planar_pm.sim import simulation

    class Noisy(pp.Plant):
        def measure(self):
            q_a, qd_a = super().measure()
            return q_a + 1e-6, qd_a

    robot = pp.load_robot("five-bar")
    assert simulation._compiled_loop(pp.Plant(robot)) is not None
    assert simulation._compiled_loop(Noisy(robot)) is None
    res = pp.simulate(Noisy(robot), pp.CTC(robot), robot.defaults.demo, 0.02, progress=False)
    assert res.status == "completed"


@needs_compiled
@pytest.mark.parametrize(("label", "robot"), _robots(), ids=[r[0] for r in _robots()])
def test_the_planar_kernel_equals_pinocchios_algorithms(label, robot):
    """The compiled 2-D Newton-Euler kernel against the same C++ on Pinocchio's
    Jacobians, RNEA and CRBA (prismatic joints: 3-RPR; in-plane gravity: five-bar)."""
    cc_p = compiled.closed_chain(robot)
    cc_g = compiled.closed_chain(robot, planar=False)
    assert cc_p.planar and not cc_g.planar
    rng, Q = _assembled(robot, 30, 31)
    na, nq = robot.n_active, robot.nq
    for q in Q:
        qa = q[robot.active_index]
        qd, qdd = rng.normal(0, 1, na), rng.normal(0, 3, na)
        guess = q + rng.normal(0, 1e-3, nq)
        out = []
        for cc in (cc_p, cc_g):
            tau, q_out, acc, q2 = np.empty(na), np.empty(nq), np.empty(na), np.empty(nq)
            assert cc.inverse_dynamics(qa, qd, qdd, guess, 1e-14, 50, tau, q_out) == 0
            assert cc.forward_dynamics(qa, qd, tau, q_out, 1e-14, 50, acc, q2) == 0
            out.append((tau, q_out, acc))
        (t1, q1, a1), (t2, q2_, a2) = out
        assert np.abs(t1 - t2).max() <= 1e-12 * np.abs(t2).max()
        assert np.abs(q1 - q2_).max() <= 1e-13
        assert np.abs(a1 - a2).max() <= 1e-12 * np.abs(a2).max()
        assert np.abs(a1 - qdd).max() <= 1e-10 * np.abs(qdd).max()
    nv = robot.nv
    for q in Q[:10]:  # the matrices: W, Wdot, M_o, C_o (Christoffel), M_a, C_a, g_a
        qd = rng.normal(0, 1, na)
        mats = []
        for cc in (cc_p, cc_g):
            out = [np.empty((nv, na)), np.empty((nv, na)), np.empty((nv, nv)), np.empty((nv, nv))]
            out += [np.empty((na, na)), np.empty((na, na)), np.empty(na)]
            assert cc.dynamics(q, qd, *out) == 0
            mats.append(out)
        for name, x, y in zip(("W", "Wdot", "M_o", "C_o", "M_a", "C_a", "g_a"), *mats):
            assert np.abs(x - y).max() <= 1e-12 * max(np.abs(y).max(), 1.0), name
    QD, QDD = rng.normal(size=(30, na)), rng.normal(size=(30, na))
    t1, s1 = cc_p.inverse_dynamics_batch(Q, QD, QDD, 1e-9, 1)
    t2, s2 = cc_g.inverse_dynamics_batch(Q, QD, QDD, 1e-9, 1)
    assert not s1.any() and not s2.any()
    assert np.abs(t1 - t2).max() <= 1e-12 * np.abs(t2).max()
    f1, s1 = cc_p.forward_dynamics_batch(Q, QD, QDD, 1e-9, 1)
    f2, s2 = cc_g.forward_dynamics_batch(Q, QD, QDD, 1e-9, 1)
    assert not s1.any() and not s2.any()
    assert np.abs(f1 - f2).max() <= 1e-12 * np.abs(f2).max()
    bad = Q.copy()
    bad[3, robot.dependent_index[0]] += 0.01  # an open loop: both see it
    assert cc_p.inverse_dynamics_batch(bad, QD, QDD, 1e-9, 1)[1][3] == 3
    assert cc_g.inverse_dynamics_batch(bad, QD, QDD, 1e-9, 1)[1][3] == 3


def test_a_6d_loop_gets_no_planar_kernel(tmp_path):
    r, _ = _six_d_robot(tmp_path)  # a 6d loop
    assert compiled.planar_spec(r) is None
    assert compiled.planar_spec(pp.load_robot("3-RRR")) is not None


@needs_compiled
def test_the_3rrr_active_dynamics_in_one_compiled_call_equals_the_python_path():
    """Assembly and every matrix in the paper's order: q, qd, W, Wdot, M, C, g, M_o, C_o."""
    a, b = pp.load_robot("3-RRR"), pp.load_robot("3-RRR")
    b._data.compiled = False
    rng, Q = _assembled(a, 12, 41)
    for q in Q:
        qa, qd = q[a.active_index], rng.normal(0, 1, 3)
        guess = q + rng.normal(0, 1e-3, a.nq)
        x, y = a.active_dynamics(qa, qd, q_guess=guess), b.active_dynamics(qa, qd, q_guess=guess)
        for name in ("q", "qd", "qd_a", "W", "Wdot", "M", "C", "g", "M_o", "C_o"):
            u, v = getattr(x, name), getattr(y, name)
            assert np.abs(u - v).max() <= 1e-12 * max(np.abs(v).max(), 1.0), name
        assert abs(x.kinetic_energy - y.kinetic_energy) <= 1e-12 * y.kinetic_energy
    assert a._data.compiled_order is not None and b._data.compiled_order is None
    with pytest.raises(pp.InvalidInputError):
        a.active_dynamics(qa, [1.0, 2.0], q_guess=guess)


def _pose_robots():
    out = _robots()
    stem = ROOT / "urdf" / FILES["3-RRR"]  # no home: Levenberg-Marquardt from zero
    out.append(("3-RRR files", pp.ParallelRobot.from_urdf(f"{stem}.urdf", f"{stem}.yaml")))
    return out


def _start_pose(label):
    kind = label.split()[0]
    return np.array(pp.load_robot(kind).defaults.start)


@needs_compiled
@pytest.mark.parametrize(("label", "robot"), _pose_robots(), ids=[r[0] for r in _pose_robots()])
def test_the_compiled_start_of_a_task_pose_is_the_python_one(label, robot):
    """A task pose as the guess becomes a configuration in C++ (a kind's closed form
    as a program of legs, Levenberg-Marquardt for a robot from files) equal to the
    Python path's (_start: pose_configuration unchecked, home where out of reach)."""
    rng = np.random.default_rng(61)
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False
    cc = robot._compiled_chain(d_c)
    X0 = _start_pose(label)
    q_c = np.empty(robot.nq)
    reached = 0
    for spread in (0.01, 0.05, 2.0):  # 2 m: out of reach, the home configuration
        for _ in range(15):
            X = X0 + rng.normal(0, spread, robot.task_dim)
            assert cc.pose_start(X, q_c) == 0
            q_p = robot._start(X, None, d_p)
            assert np.abs(q_c - q_p).max() <= 1e-12, (label, X)
            reached += not np.array_equal(q_p, robot.home_configuration)
    assert reached >= 25  # most of them are reachable poses, not the fallback
    assert cc.pose_start(np.full(robot.task_dim, np.nan), q_c) == compiled.Status.BAD_INPUT
    assert cc.pose_start(np.zeros(robot.task_dim + 1), q_c) == compiled.Status.BAD_INPUT


@needs_compiled
@pytest.mark.parametrize(("label", "robot"), _robots(), ids=[r[0] for r in _robots()])
def test_every_call_with_a_task_pose_guess_is_compiled_and_equal(label, robot):
    """guess= a task pose (the README's call) runs the compiled core, no silent
    fallback, and equals the Python path to 1e-12: inverse and forward dynamics,
    assembly, active_dynamics and the State."""
    rng = np.random.default_rng(62)
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False
    X0 = _start_pose(label)
    q0 = robot.pose_configuration(X0, check=False)
    n = robot.n_active
    for _ in range(12):
        q = robot.full_configuration(q0[robot.active_index] + rng.normal(0, 0.02, n), q_guess=q0)
        qa = q[robot.active_index]
        X = robot.task_pose(q) + rng.normal(0, 1e-3, robot.task_dim)  # a control period away
        qd, qdd = rng.normal(0, 1, n), rng.normal(0, 3, n)
        raw_tau, raw_q = np.empty(n), np.empty(robot.nq)
        cc = robot._compiled_chain(d_c)
        assert cc.inverse_dynamics(qa, qd, qdd, X, 1e-14, 50, raw_tau, raw_q, True) == 0
        tau_c, qc = robot.inverse_dynamics_and_configuration(qa, qd, qdd, X, data=d_c)
        assert np.array_equal(tau_c, raw_tau) and np.array_equal(qc, raw_q)
        tau_p, qp = robot.inverse_dynamics_and_configuration(qa, qd, qdd, X, data=d_p)
        scale = max(np.abs(tau_p).max(), 1.0)
        assert np.abs(qc - qp).max() <= 1e-12 and np.abs(tau_c - tau_p).max() <= 1e-12 * scale
        a_c = robot.forward_dynamics(qa, qd, tau_p, X, data=d_c)
        a_p = robot.forward_dynamics(qa, qd, tau_p, X, data=d_p)
        assert np.abs(a_c - a_p).max() <= 1e-12 * max(np.abs(a_p).max(), 1.0)
        assert np.abs(a_c - qdd).max() <= 1e-9 * max(np.abs(qdd).max(), 1.0)
        f_c = robot.full_configuration(qa, X, data=d_c)
        assert np.abs(f_c - robot.full_configuration(qa, X, data=d_p)).max() <= 1e-12
        ad_c = robot.active_dynamics(qa, qd, X, data=d_c)
        ad_p = robot.active_dynamics(qa, qd, X, data=d_p)
        for name in ("q", "qd", "qd_a", "W", "Wdot", "M", "C", "g", "M_o", "C_o"):
            u, v = getattr(ad_c, name), getattr(ad_p, name)
            assert np.abs(u - v).max() <= 1e-12 * max(np.abs(v).max(), 1.0), name
        st_c, st_p = robot.state(qa, qd, X, data=d_c), robot.state(qa, qd, X, data=d_p)
        assert np.abs(st_c.q - st_p.q).max() <= 1e-12
    with pytest.raises(pp.InvalidInputError, match="not both"):
        robot.inverse_dynamics(qa, qd, qdd, X, q_guess=q, data=d_c)
    with pytest.raises(pp.InvalidInputError):
        robot.inverse_dynamics(qa, qd, qdd, [1.0] * (robot.task_dim + 1), data=d_c)
    tau_l = robot.inverse_dynamics(list(qa), list(qd), list(qdd), list(X), data=d_c)
    assert np.abs(tau_l - tau_c).max() <= 1e-12 * scale


@needs_compiled
def test_a_closed_form_the_compiled_core_does_not_know_runs_the_python_path():
    """A kind's subclass with its own closed-form inverse kinematics but no program:
    a task-pose guess gets no compiled start (status NO_POSE_START), the Python
    path answers."""

    class Mine(type(pp.load_robot("five-bar"))):
        def _ik_closed_form(self, X, modes):
            return super()._ik_closed_form(X, modes)

        def _pose_program(self):
            return pp.ParallelRobot._pose_program(self)

    robot = Mine()
    assert robot._pose_program() is None
    X = np.array(robot.defaults.start)
    q = robot.pose_configuration(X)
    qa, z = q[robot.active_index], np.zeros(robot.n_active)
    cc = robot._compiled_chain(robot._data)
    out_t, out_q = np.empty(2), np.empty(robot.nq)
    status = cc.inverse_dynamics(qa, z, z, X, 1e-14, 50, out_t, out_q, True)
    assert status == compiled.Status.NO_POSE_START
    ref = pp.load_robot("five-bar").inverse_dynamics(qa, z, z, X)
    assert np.abs(robot.inverse_dynamics(qa, z, z, X) - ref).max() <= 1e-12


@needs_compiled
@pytest.mark.parametrize("name", list(FILES))
def test_a_far_start_assembles_as_the_kind_does(name):
    """From far away (a jump of q_a), Newton on the full configuration could reach
    another assembly mode than the kind's own forward kinematics: the compiled core
    hands those to the Python path, so both paths give the same configuration."""
    robot = pp.load_robot(name)
    q0 = robot.pose_configuration(robot.defaults.start)
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False
    rng = np.random.default_rng(51)
    n = robot.n_active
    for step in (0.05, 0.2, 0.5):
        for _ in range(40):
            qa = q0[robot.active_index] + rng.uniform(-step, step, n)
            qd, qdd = rng.normal(0, 1, n), rng.normal(0, 1, n)
            out = []
            for d in (d_c, d_p):
                try:
                    out.append(
                        robot.inverse_dynamics_and_configuration(qa, qd, qdd, q_guess=q0, data=d)
                    )
                except pp.AssemblyError as exc:
                    out.append(type(exc))
            if isinstance(out[1], type):
                assert out[0] is out[1]
                continue
            (tc, qc), (tp, qp) = out
            assert np.abs(qc - qp).max() <= 1e-12, (step, qa)
            assert np.abs(tc - tp).max() <= 1e-12 * max(np.abs(tp).max(), 1.0)
    # and a chain of coarse steps fed back (the predictor is for small steps only)
    for step in (0.2, 0.5):
        qa, q_c, q_p = q0[robot.active_index].copy(), q0, q0
        for _ in range(30):
            qa = qa + rng.uniform(-step, step, n)
            try:
                _, q_p = robot.inverse_dynamics_and_configuration(
                    qa, qd, qdd, q_guess=q_p, data=d_p
                )
            except pp.AssemblyError:
                break
            _, q_c = robot.inverse_dynamics_and_configuration(qa, qd, qdd, q_guess=q_c, data=d_c)
            assert np.abs(q_c - q_p).max() <= 1e-12


@needs_compiled
def test_a_robot_data_in_a_batch_refuses_a_second_thread():
    """A batch releases the GIL: another thread using the same RobotData gets the
    library's error (never a crash or a wrong number)."""
    import threading

    robot = pp.load_robot("3-RRR")
    rng, Q = _assembled(robot, 50, 61)
    Q = np.tile(Q, (8000, 1))  # 400 000 rows: a few tenths of a second
    QD, QDD = np.ones((len(Q), 3)), np.ones((len(Q), 3))
    d = robot.create_data()
    q = Q[0]
    qa = q[robot.active_index]
    one = np.ones(3)
    ref = robot.inverse_dynamics(qa, one, one, q_guess=q)
    done = threading.Event()
    result = {}

    def batch():
        result["tau"] = robot.inverse_dynamics_batch(Q, QD, QDD, data=d, tol=None, threads=1)
        done.set()

    th = threading.Thread(target=batch)
    th.start()
    busy = ok = 0
    while not done.is_set():
        try:
            tau = robot.inverse_dynamics(qa, one, [1, 1, 1], q_guess=q, data=d)  # a list too
        except pp.InvalidInputError as exc:
            assert "another thread" in str(exc)
            busy += 1
        else:
            assert np.abs(tau - ref).max() <= 1e-12 * np.abs(ref).max()
            ok += 1
    th.join()
    assert busy > 0
    assert np.abs(result["tau"][0] - ref).max() <= 1e-12 * np.abs(ref).max()


class _Watcher(pp.CTC):
    """A CTC that looks at the plant each period, and may move it."""

    def __init__(self, robot, plant, rebind=False):
        super().__init__(robot)
        self.plant, self.rebind, self.seen = plant, rebind, []

    def step(self, t, q_a, qd_a, ref):
        p = self.plant
        self.seen.append((p.t, p.pose(), p.q, p.last_applied.copy()))
        if self.rebind and abs(t - 0.05) < 1e-9:
            p.q, p.v = p.q + 1e-4, p.v.copy()  # a nudge: the next steps start from it
        return super().step(t, q_a, qd_a, ref)


@needs_compiled
@pytest.mark.parametrize("rebind", [False, True])
def test_a_controller_sees_the_same_plant_in_both_loops(monkeypatch, rebind):
    robot = pp.load_robot("3-RRR")
    d = robot.defaults
    watchers = []

    def make():
        plant = pp.Plant(robot, friction=pp.Friction(*d.friction))
        watchers.append(_Watcher(robot, plant, rebind))
        return plant, watchers[-1], d.demo

    (a, pa), (b, pb) = _both_loops(monkeypatch, make, 0.1)
    _same_record(a, b)
    assert _close(pa.q, pb.q)
    for (t1, x1, q1, l1), (t2, x2, q2, l2) in zip(watchers[0].seen, watchers[1].seen, strict=True):
        assert _close(t1, t2) and _close(x1, x2) and _close(q1, q2)
        assert _close(l1, l2)
    kept = [q for _, _, q, _ in watchers[0].seen]
    assert len({id(q) for q in kept}) == len(kept)  # its own array every period


@needs_compiled
def test_a_failed_projection_reports_the_same_time_in_both_loops(monkeypatch):
    robot = pp.load_robot("3-RRR")

    def make():
        r = pp.load_robot("3-RRR")

        def refuse(*args, **kw):
            raise pp.AssemblyError(np.zeros(3), np.zeros(3), np.zeros(3), 1.0, 0, "refused")

        r.project_state = refuse  # type: ignore[method-assign]
        plant = pp.Plant(r, project_tol=1e-30)
        return plant, pp.CTC(robot), robot.defaults.demo

    (a, _), (b, _) = _both_loops(monkeypatch, make, 0.05)
    assert isinstance(a, pp.SimulationError) and str(a) == str(b)
    assert "t = 0.001 s" in str(a)


@needs_compiled
def test_patched_or_subclassed_plant_dynamics_are_not_bypassed():
    from planar_pm.sim import simulation

    robot = pp.load_robot("five-bar")

    class Spring(pp.Plant):
        def acceleration(self, q, v, tau_a, t):
            return super().acceleration(q, v, tau_a - 0.1 * q[self._ia], t)

    assert Spring(robot)._stepper is None and simulation._compiled_loop(Spring(robot)) is None
    p = pp.Plant(robot)
    p.measure = lambda: (np.zeros(2), np.zeros(2))  # type: ignore[method-assign]
    assert simulation._compiled_loop(p) is None
    # a disturbance set after construction: the compiled step follows it
    a, b = pp.Plant(robot), pp.Plant(robot)
    for p in (a, b):
        p.reset(np.array(robot.defaults.start))
        p.disturbance = pp.ConstantDisturbance((0.05, -0.05))
    b._stepper_disturbance, b._stepper = b.disturbance, None  # the Python step, the reference
    for _ in range(50):
        a.step([0.0, 0.0], 1e-3)
        b.step([0.0, 0.0], 1e-3)
    assert a._stepper is not None
    assert np.abs(a.q - b.q).max() <= 1e-13
