"""The closed chain's regressor: Y_a theta is the inverse dynamics, Slotine-Li, base parameters."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import planar_pm as pp
from planar_pm.core import regressor as reg

ROOT = Path(__file__).resolve().parent.parent


def _robots():
    out = [(k, pp.load_robot(k)) for k in ("3-RRR", "3-RPR", "five-bar")]
    out.append(
        (
            "two-RPR files (6d)",
            pp.ParallelRobot.from_urdf(
                ROOT / "examples/data/two_rpr_6d.urdf", ROOT / "examples/data/two_rpr_6d.yaml"
            ),
        )
    )
    path = ROOT / "urdf" / "five_bar"
    out.append(("five-bar files", pp.ParallelRobot.from_urdf(f"{path}.urdf", f"{path}.yaml")))
    return out


ROBOTS = _robots()
IDS = [label for label, _ in ROBOTS]


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    if robot.has_task:
        q = robot.pose_configuration(
            robot.defaults.start if robot.defaults.start is not None else robot.home_pose
        )
    else:
        q = robot.home_configuration
    n = robot.n_active
    return q, q[robot.active_index], *(rng.standard_normal(n) for _ in range(4))


def _rel(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)


@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_the_regressor_times_the_parameters_is_the_inverse_dynamics(label, robot):
    q, qa, qd, qdd, _, _ = _state(robot, 1)
    theta = robot.inertial_parameters()
    assert theta.shape == (10 * (robot.model.njoints - 1),)
    assert len(robot.parameter_names()) == theta.size
    Y = robot.regressor(qa, qd, qdd, q_guess=q)
    tau = robot.inverse_dynamics(qa, qd, qdd, q_guess=q)
    assert _rel(Y @ theta, tau) < 1e-12
    # a test that can fail: another acceleration gives other efforts
    assert _rel(Y @ theta, robot.inverse_dynamics(qa, qd, qdd + 1.0, q_guess=q)) > 1e-3


@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_the_slotine_li_form_is_the_cores_m_c_and_g_at_another_rate(label, robot):
    q, qa, qd, _, v_r, a_r = _state(robot, 2)
    theta = robot.inertial_parameters()
    Y = robot.slotine_li_regressor(qa, qd, v_r, a_r, q_guess=q)
    ad = robot.active_dynamics(qa, qd, q_guess=q)
    ref = ad.M @ a_r + ad.C @ v_r + ad.g
    assert _rel(Y @ theta, ref) < 1e-12
    # with v_r = qd_a and a_r = qdd_a it is the plain regressor
    np.testing.assert_allclose(
        robot.slotine_li_regressor(qa, qd, qd, a_r, q_guess=q),
        robot.regressor(qa, qd, a_r, q_guess=q),
        rtol=1e-12,
        atol=1e-12,
    )


def test_polarisation_of_pinocchios_regressor_is_its_christoffel_coriolis_matrix():
    """C_o(q, v) w = C_o(q, w) v: the Christoffel symbols are symmetric in their last two
    indices, so a quarter of Y(v + w) - Y(v - w) is C_o w exactly."""
    r = pp.load_robot("3-RRR")
    m, d = r.model, r.model.createData()
    rng = np.random.default_rng(3)
    q = r.pose_configuration(r.home_pose)
    v, w = rng.standard_normal(m.nv), rng.standard_normal(m.nv)
    theta = r.inertial_parameters()
    zero = np.zeros(m.nv)
    Yp = pin.computeJointTorqueRegressor(m, d, q, v + w, zero).copy()
    Ym = pin.computeJointTorqueRegressor(m, d, q, v - w, zero).copy()
    C_v = pin.computeCoriolisMatrix(m, d, q, v).copy()
    C_w = pin.computeCoriolisMatrix(m, d, q, w).copy()
    assert _rel(0.25 * (Yp - Ym) @ theta, C_v @ w) < 1e-12
    assert _rel(C_v @ w, C_w @ v) < 1e-12


def test_actuator_columns_are_the_plants_friction_armature_and_offset():
    r = pp.load_robot("five-bar")
    q, qa, qd, qdd, _, _ = _state(r, 4)
    fr = pp.Friction(0.3, 0.2, 0.5)
    Y = r.regressor(
        qa, qd, qdd, q_guess=q, friction=True, armature=True, offset=True, smoothing=0.5
    )
    names = r.parameter_names(friction=True, armature=True, offset=True)
    assert Y.shape == (2, len(names)) and names[-1] == "leg2_active.tau0"
    theta = np.concatenate(
        (r.inertial_parameters(), [0.2, 0.2], [0.3, 0.3], [0.01, 0.02], [0.05, -0.05])
    )
    expect = (
        r.inverse_dynamics(qa, qd, qdd, q_guess=q)
        + fr.torque(qd)
        + np.array([0.01, 0.02]) * qdd
        + np.array([0.05, -0.05])
    )
    assert _rel(Y @ theta, expect) < 1e-12


def test_the_batch_equals_single_calls_and_keeps_the_assembly_mode():
    r = pp.load_robot("3-RRR")
    ref = pp.JointReference(r, pp.Circle.paper())
    t = np.linspace(0.0, 1.0, 7)
    tab = ref.tabulate(t)
    Y, q = r.regressor_batch(tab.q, tab.qd, tab.qdd, guess=tab.X[0], friction=True)
    assert Y.shape == (7, 3, 96) and q.shape == (7, r.nq)
    for k in (0, 3, 6):
        single = r.regressor(tab.q[k], tab.qd[k], tab.qdd[k], guess=tab.X[k], friction=True)
        np.testing.assert_allclose(Y[k], single, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(r.task_pose(q[k]), tab.X[k], atol=1e-9)
    with pytest.raises(pp.InvalidInputError, match="as many rows"):
        r.regressor_batch(tab.q, tab.qd[:3], tab.qdd)


@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_base_parameters_reproduce_every_regressor(label, robot):
    bp = robot.base_parameters(friction=True, samples=40, seed=5)
    theta = np.concatenate((robot.inertial_parameters(), np.full(2 * robot.n_active, 0.1)))
    # at states not in the stack, and with other parameter values
    rng = np.random.default_rng(11)
    other = theta * rng.uniform(0.5, 1.5, theta.size)
    Y_new, _ = reg.random_stack(robot, 5, 99, 0.25, friction=True)
    for th in (theta, other):
        assert _rel(bp.base_regressor(Y_new) @ bp.to_base(th), Y_new @ th) < 1e-9
    assert bp.rank == len(bp.names) == len(bp.columns) < theta.size
    Yb = bp.base_regressor(Y_new)
    assert (
        np.linalg.matrix_rank(
            bp.base_regressor(reg.random_stack(robot, 40, 6, 0.25, friction=True)[0])
        )
        == bp.rank
    )
    assert Yb.shape[1] == bp.rank
    # a planar chain: every out-of-plane parameter is unidentifiable, and says why
    planar = [n for n in bp.standard_names if n.rsplit(".", 1)[-1] in reg.OUT_OF_PLANE]
    assert planar and all("out of the plane" in bp.unidentifiable[n] for n in planar)
    # the friction columns are base parameters of their own
    assert all(f"{j}.fv" in bp.names for j in robot.active_joints)


def test_base_parameter_names_read_as_combinations():
    bp = pp.load_robot("five-bar").base_parameters()
    assert bp.rank == 11
    assert "leg1_active.Izz + 0.04 leg1_passive.m + 0.133333 leg2_passive.mx" in bp.names
    assert "moves no actuated effort" in bp.unidentifiable["leg1_active.m"]
    with pytest.raises(pp.InvalidInputError, match="expected 40"):
        bp.to_base(np.zeros(3))


@pytest.mark.parametrize("kind", ["3-RRR", "3-RPR", "five-bar"])
def test_a_robot_with_other_inertias_is_its_urdf_rewritten(kind):
    r = pp.load_robot(kind)
    theta = r.inertial_parameters()
    same = r.with_inertial_parameters(theta)
    np.testing.assert_allclose(same.inertial_parameters(), theta, rtol=1e-12, atol=1e-15)
    other = r.with_inertial_parameters(theta * 1.3, name="heavier")
    assert other.name == "heavier"
    q, qa, qd, qdd, _, _ = _state(r, 7)
    tau = r.inverse_dynamics(qa, qd, qdd, q_guess=q)
    np.testing.assert_allclose(same.inverse_dynamics(qa, qd, qdd, q_guess=q), tau, rtol=1e-12)
    # the efforts are linear in the parameters
    np.testing.assert_allclose(
        other.inverse_dynamics(qa, qd, qdd, q_guess=q), 1.3 * tau, rtol=1e-10
    )
    # the spec rebuilds the new robot, not the first
    back = pp.robot_from_spec(other.spec())
    np.testing.assert_allclose(back.inertial_parameters(), 1.3 * theta, rtol=1e-12, atol=1e-15)
    with pytest.raises(pp.InvalidInputError, match="theta"):
        r.with_inertial_parameters(theta[:5])


def test_a_payload_on_any_robot_equals_the_kinds_own():
    """The generic payload at the task frame is the 3-RRR's params.with_payload (a mass and
    an inertia about P on the platform); the five-bar, which has no platform, takes it too."""
    r = pp.load_robot("3-RRR")
    kind = pp.load_robot("3-RRR", params=r.params.with_payload(1.5, 0.01))
    generic = r.with_payload(1.5, 0.01)
    q, qa, qd, qdd, _, _ = _state(r, 8)
    np.testing.assert_allclose(
        generic.inverse_dynamics(qa, qd, qdd, q_guess=q),
        kind.inverse_dynamics(qa, qd, qdd, q_guess=q),
        rtol=1e-10,
    )
    fb = pp.load_robot("five-bar")
    loaded = fb.with_payload(0.2)
    q, qa, _, _, _, _ = _state(fb, 9)
    zero = np.zeros(2)
    extra = loaded.inverse_dynamics(qa, zero, zero, q_guess=q) - fb.inverse_dynamics(
        qa, zero, zero, q_guess=q
    )
    # holding 0.2 kg at the end point: J_X^T m g, the virtual work of its weight
    J = fb.actuated_task_jacobian(q)
    np.testing.assert_allclose(extra, J.T @ np.array([0.0, 0.2 * 9.81]), rtol=1e-9)
    with pytest.raises(pp.PlanarPMError, match="mass"):
        fb.with_payload(-1.0)


@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_the_compiled_regressor_batch_equals_the_python_path(label, robot):
    from planar_pm.core import compiled

    if compiled.BACKEND != "compiled":
        pytest.skip("no compiled core")
    q0, qa, qd, qdd, _, _ = _state(robot, 12)
    rng = np.random.default_rng(13)
    n = robot.n_active
    QA = qa + 0.02 * np.cumsum(rng.standard_normal((30, n)), axis=0) / 10
    QD, QDD = rng.standard_normal((30, n)), rng.standard_normal((30, n))
    Yc, qc = robot.regressor_batch(QA, QD, QDD, q_guess=q0, friction=True)
    Yp, qp = robot.regressor_batch(QA, QD, QDD, q_guess=q0, friction=True, python_path=True)
    np.testing.assert_allclose(qc, qp, atol=1e-12)
    assert np.abs(Yc - Yp).max() <= 1e-12 * max(1.0, np.abs(Yp).max())
    theta = np.concatenate((robot.inertial_parameters(), np.zeros(2 * n)))
    tau = robot.inverse_dynamics_batch(qc, QD, QDD)
    assert np.abs(np.einsum("kij,j->ki", Yc, theta) - tau).max() <= 1e-12 * np.abs(tau).max()
