"""Exact derivatives of the closed chain in its actuated coordinates (issue 22, first step).

Against central finite differences of the library's own inverse and forward
dynamics with re-assembly, against Pinocchio's
``computeConstraintDynamicsDerivatives`` where the comparison is clean, and
against the identities ``dtau_dqdd = M_a`` and ``dqdd_dtau = M_a^-1``; on
every kind and on robots loaded from their files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import planar_pm as pp

ROOT = Path(__file__).resolve().parent.parent
#: Central differences with h = 1e-6 are accurate to about 1e-9 relative here;
#: the analytic Jacobians must agree to 1e-6 of the matrix's norm.
FD_RTOL = 1e-6
H = 1e-6


def _robots():
    out = [(k, pp.load_robot(k)) for k in ("3-RRR", "3-RPR", "five-bar")]
    for kind, stem in (("3-RRR", "planar_3rrr"), ("five-bar", "five_bar")):
        path = ROOT / "urdf" / stem
        robot = pp.ParallelRobot.from_urdf(f"{path}.urdf", f"{path}.yaml")
        out.append((f"{kind} files", robot))
    return out


ROBOTS = _robots()
IDS = [label for label, _ in ROBOTS]


def _states(label, robot, n, seed):
    """``n`` assembled states near the kind's demo start: (q, qd_a, qdd_a, tau_a)."""
    kind = label.split()[0]
    X0 = np.array(pp.load_robot(kind).defaults.start)
    q0 = robot.pose_configuration(X0, check=False)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        qa = q0[robot.active_index] + rng.normal(0.0, 0.03, robot.n_active)
        q = robot.full_configuration(qa, q_guess=q0)
        out.append((q, rng.normal(0, 1, robot.n_active), rng.normal(0, 2, robot.n_active)))
    return out


def _rel(A, B):
    return float(np.abs(A - B).max() / max(np.abs(B).max(), 1e-300))


def _central(f, x, h=H):
    cols = []
    for e in np.eye(len(x)):
        cols.append((f(x + h * e) - f(x - h * e)) / (2.0 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_inverse_dynamics_derivatives_against_central_differences(label, robot):
    for q, qd, qdd in _states(label, robot, 4, 71):
        qa = q[robot.active_index]
        D = robot.inverse_dynamics_derivatives(qa, qd, qdd, q_guess=q)

        def tau(x, y, z):  # re-assembled at every evaluation
            return robot.inverse_dynamics(x, y, z, q_guess=q)

        assert _rel(D.tau_a, tau(qa, qd, qdd)) <= 1e-12
        assert np.abs(D.q - robot.full_configuration(qa, q_guess=q)).max() <= 1e-12
        assert _rel(D.dtau_dq, _central(lambda x: tau(x, qd, qdd), qa)) <= FD_RTOL, label
        assert _rel(D.dtau_dqd, _central(lambda y: tau(qa, y, qdd), qd)) <= FD_RTOL, label
        assert _rel(D.dtau_dqdd, _central(lambda z: tau(qa, qd, z), qdd)) <= FD_RTOL, label
        M_a = robot.active_dynamics(qa, qd, q_guess=q).M  # in q_a's order on every robot
        assert _rel(D.dtau_dqdd, M_a) <= 1e-12


@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_forward_dynamics_derivatives_against_central_differences(label, robot):
    for q, qd, qdd in _states(label, robot, 4, 72):
        qa = q[robot.active_index]
        tau = robot.inverse_dynamics(qa, qd, qdd, q_guess=q)
        D = robot.forward_dynamics_derivatives(qa, qd, tau, q_guess=q)

        def acc(x, y, t):
            return robot.forward_dynamics(x, y, t, q_guess=q)

        assert _rel(D.qdd_a, qdd) <= 1e-9
        assert _rel(D.dqdd_dq, _central(lambda x: acc(x, qd, tau), qa)) <= FD_RTOL, label
        assert _rel(D.dqdd_dqd, _central(lambda y: acc(qa, y, tau), qd)) <= FD_RTOL, label
        assert _rel(D.dqdd_dtau, _central(lambda t: acc(qa, qd, t), tau)) <= FD_RTOL, label
        M_a = robot.inverse_dynamics_derivatives(qa, qd, qdd, q_guess=q).dtau_dqdd
        assert np.abs(D.dqdd_dtau @ M_a - np.eye(robot.n_active)).max() <= 1e-12


@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_against_pinocchios_constraint_dynamics_derivatives(label, robot):
    """``dqdd_dqd`` = the actuated rows of Pinocchio's ``ddq_dv`` times W and
    ``dqdd_dtau`` = its ``ddq_dtau`` on the actuated rows and columns, to
    round-off (its proximal KKT solve with mu = 1e-10 converges). ``dqdd_dq``
    is compared with central differences of Pinocchio's own ``constraintDynamics``
    along the manifold instead of with its ``ddq_dq``, which is wrong for loop
    constraints (the next test shows it)."""
    cd = pp.ConstrainedDynamics(robot)
    ia = robot.active_index
    for q, qd, qdd in _states(label, robot, 3, 73):
        qa = q[ia]
        tau = robot.inverse_dynamics(qa, qd, qdd, q_guess=q)
        st = robot.state_at(q, qd)
        cd(q, st.v, robot.actuated_vector(tau))
        ddq_dq, ddq_dv, ddq_dtau = pin.computeConstraintDynamicsDerivatives(
            cd.model, cd.data, cd.models, cd.datas, cd.prox
        )[:3]
        D = robot.forward_dynamics_derivatives(qa, qd, tau, q_guess=q)
        assert _rel(D.dqdd_dqd, ddq_dv[ia] @ st.W) <= 1e-10, label
        assert _rel(D.dqdd_dtau, ddq_dtau[np.ix_(ia, ia)]) <= 1e-10, label

        def pinocchio_qdd(x):  # Pinocchio's forward dynamics at the re-assembled state
            qq = robot.full_configuration(x, q_guess=q)
            s = robot.state_at(qq, qd)
            return cd(qq, s.v, robot.actuated_vector(tau))[ia]

        assert _rel(D.dqdd_dq, _central(pinocchio_qdd, qa)) <= FD_RTOL, label


def test_pinocchios_derivative_in_q_is_wrong_for_loop_constraints_only():
    """Which side is right where the two disagree: Pinocchio 4.1.0's
    ``computeConstraintDynamicsDerivatives`` gives a ``ddq_dq`` that agrees with
    central differences of its own ``constraintDynamics`` for a 3D contact with
    the world (``joint2 = 0``, 1e-10) and disagrees by O(1) for the same
    contact as a loop between two moving bodies (in LOCAL and in
    LOCAL_WORLD_ALIGNED), at zero velocity; the library's ``dqdd_dq`` agrees
    with those differences (the test above). Should this test fail, Pinocchio
    got it right: compare ``dqdd_dq`` with its ``ddq_dq W`` directly."""
    r = pp.load_robot("five-bar")
    m = r.model
    q = r.pose_configuration(np.array(r.defaults.start), check=False)
    d0 = m.createData()
    pin.framesForwardKinematics(m, d0, q)
    loop = r.declaration.loops[0]
    fa, fb = m.frames[m.getFrameId(loop.frame_a)], m.frames[m.getFrameId(loop.frame_b)]
    world = d0.oMf[m.getFrameId(loop.frame_b)]
    errors = {}
    for label, j2, pl2 in (("loop", fb.parentJoint, fb.placement), ("world", 0, world)):
        for ref in (pin.ReferenceFrame.LOCAL, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED):
            models = pin.StdVec_RigidConstraintModel()
            models.append(
                pin.RigidConstraintModel(
                    pin.ContactType.CONTACT_3D, m, fa.parentJoint, fa.placement, j2, pl2, ref
                )
            )
            datas = pin.StdVec_RigidConstraintData()
            datas.append(models[0].createData())
            d = m.createData()
            pin.initConstraintDynamics(m, d, models, datas)
            prox = pin.ProximalSettings(1e-15, 1e-10, 100)
            v, tau = np.zeros(m.nv), np.array([0.3, 0.0, -0.2, 0.0])

            def f(qq, d=d, models=models, datas=datas, prox=prox, v=v, tau=tau):
                return pin.constraintDynamics(m, d, qq, v, tau, models, datas, prox).copy()

            f(q)
            ddq_dq = pin.computeConstraintDynamicsDerivatives(m, d, models, datas, prox)[0].copy()
            errors[label, str(ref)] = _rel(ddq_dq, _central(f, q))
    assert all(e <= 1e-8 for (kind, _), e in errors.items() if kind == "world"), errors
    assert all(e >= 1e-2 for (kind, _), e in errors.items() if kind == "loop"), errors


def test_derivatives_take_every_guess_and_refuse_bad_input():
    robot = pp.load_robot("five-bar")
    X = np.array(robot.defaults.start)
    q = robot.pose_configuration(X)
    qa, z = q[robot.active_index], np.zeros(2)
    a = robot.inverse_dynamics_derivatives(qa, z, z, X)
    b = robot.inverse_dynamics_derivatives(qa, z, z, q_guess=q, data=robot.create_data())
    assert _rel(a.dtau_dq, b.dtau_dq) <= 1e-12 and np.abs(a.q - b.q).max() <= 1e-12
    with pytest.raises(pp.InvalidInputError):
        robot.inverse_dynamics_derivatives(qa, z, [1.0], X)
    with pytest.raises(pp.NonFiniteInputError):
        robot.forward_dynamics_derivatives(qa, z, [np.nan, 0.0], X)
    with pytest.raises(pp.AssemblyError):
        robot.forward_dynamics_derivatives([np.pi, 0.0], z, z, X)  # the legs point apart


def _six_d(tmp_path):
    """The five-bar with a welded split link (a 6d loop), on both paths, and four states."""
    from tests.test_compiled import _six_d_robot

    robot, q = _six_d_robot(tmp_path)
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False
    rng = np.random.default_rng(75)
    states = []
    for k in range(4):
        qa = q[robot.active_index] + rng.normal(0.0, 0.03, 2)
        qd = np.zeros(2) if k == 0 else rng.normal(0, 1, 2)
        states.append((robot.full_configuration(qa, q_guess=q), qd, rng.normal(0, 2, 2)))
    return robot, d_c, d_p, states


def test_6d_loop_derivatives_against_central_differences(tmp_path):
    """A 6d loop (log6 closure): inverse and forward derivatives, both paths, 1e-6."""
    robot, d_c, d_p, states = _six_d(tmp_path)
    for q, qd, qdd in states:
        qa = q[robot.active_index]
        for d in (d_c, d_p):

            def tau(x, y, z, d=d):
                return robot.inverse_dynamics(x, y, z, q_guess=q, data=d)

            def acc(x, y, t, d=d):
                return robot.forward_dynamics(x, y, t, q_guess=q, data=d)

            D = robot.inverse_dynamics_derivatives(qa, qd, qdd, q_guess=q, data=d)
            assert _rel(D.tau_a, tau(qa, qd, qdd)) <= 1e-12
            assert _rel(D.dtau_dq, _central(lambda x: tau(x, qd, qdd), qa)) <= FD_RTOL
            if qd.any():
                assert _rel(D.dtau_dqd, _central(lambda y: tau(qa, y, qdd), qd)) <= FD_RTOL
            assert _rel(D.dtau_dqdd, _central(lambda z: tau(qa, qd, z), qdd)) <= FD_RTOL
            t0 = D.tau_a
            F = robot.forward_dynamics_derivatives(qa, qd, t0, q_guess=q, data=d)
            assert _rel(F.qdd_a, qdd) <= 1e-9
            assert _rel(F.dqdd_dq, _central(lambda x: acc(x, qd, t0), qa)) <= FD_RTOL
            if qd.any():
                assert _rel(F.dqdd_dqd, _central(lambda y: acc(qa, y, t0), qd)) <= FD_RTOL
            assert _rel(F.dqdd_dtau, _central(lambda t: acc(qa, qd, t), t0)) <= FD_RTOL
            assert np.abs(F.dqdd_dtau @ D.dtau_dqdd - np.eye(2)).max() <= 1e-12


@pytest.mark.skipif(
    pp.core.compiled.BACKEND != "compiled", reason="the compiled core is not in use"
)
def test_6d_loop_compiled_derivatives_equal_the_python_path(tmp_path):
    """The compiled call itself (raw status 0, Pinocchio's algorithms: no planar kernel
    for a 6d loop) equals the Python reference to 1e-12 of each matrix's norm."""
    robot, d_c, d_p, states = _six_d(tmp_path)
    cc = robot._compiled_chain(d_c)
    assert not cc.planar
    raw = np.empty(2 + robot.nq + 12)
    for q, qd, qdd in states:
        qa = q[robot.active_index]
        assert cc.inverse_dynamics_derivatives(qa, qd, qdd, q, 1e-14, 50, raw, False) == 0
        a = robot.inverse_dynamics_derivatives(qa, qd, qdd, q_guess=q, data=d_c)
        b = robot.inverse_dynamics_derivatives(qa, qd, qdd, q_guess=q, data=d_p)
        for name in ("tau_a", "q", "dtau_dq", "dtau_dqd", "dtau_dqdd"):
            assert _rel(getattr(a, name), getattr(b, name)) <= 1e-12, name
        assert cc.forward_dynamics_derivatives(qa, qd, b.tau_a, q, 1e-14, 50, raw, False) == 0
        a = robot.forward_dynamics_derivatives(qa, qd, b.tau_a, q_guess=q, data=d_c)
        b = robot.forward_dynamics_derivatives(qa, qd, b.tau_a, q_guess=q, data=d_p)
        for name in ("qdd_a", "q", "dqdd_dq", "dqdd_dqd", "dqdd_dtau"):
            assert _rel(getattr(a, name), getattr(b, name)) <= 1e-12, name


def test_6d_loop_against_pinocchios_constraint_dynamics_derivatives(tmp_path):
    """Pinocchio's computeConstraintDynamicsDerivatives with a CONTACT_6D loop (LOCAL):
    ``dqdd_dqd`` = actuated rows of ``ddq_dv`` times W and ``dqdd_dtau`` = ``ddq_dtau``
    on the actuated rows and columns, to round-off (measured 8e-16, 4e-16); unlike the 3d
    loop's, its ``ddq_dq`` is right here: at zero velocity ``dqdd_dq`` = its actuated
    rows times W (3e-16), and at a moving state, where the velocity v = W qd_a moves
    with q_a, ``dqdd_dq`` = ``ddq_dq W + ddq_dv Wdot`` on the actuated rows (the chain
    rule; 8e-16); and against central differences of Pinocchio's own
    constraintDynamics along the manifold (4e-10)."""
    robot, d_c, d_p, states = _six_d(tmp_path)
    cd = pp.ConstrainedDynamics(robot)
    assert cd.models[0].type == pin.ContactType.CONTACT_6D
    ia = robot.active_index
    for q, qd, qdd in states:
        qa = q[ia]
        tau = robot.inverse_dynamics(qa, qd, qdd, q_guess=q)
        st = robot.state_at(q, qd)
        cd(q, st.v, robot.actuated_vector(tau))
        ddq_dq, ddq_dv, ddq_dtau = pin.computeConstraintDynamicsDerivatives(
            cd.model, cd.data, cd.models, cd.datas, cd.prox
        )[:3]
        D = robot.forward_dynamics_derivatives(qa, qd, tau, q_guess=q)
        if qd.any():
            assert _rel(D.dqdd_dqd, ddq_dv[ia] @ st.W) <= 1e-10
        assert _rel(D.dqdd_dtau, ddq_dtau[np.ix_(ia, ia)]) <= 1e-10
        if not qd.any():
            assert _rel(D.dqdd_dq, ddq_dq[ia] @ st.W) <= 1e-10
        assert _rel(D.dqdd_dq, ddq_dq[ia] @ st.W + ddq_dv[ia] @ st.Wdot) <= 1e-10

        def pinocchio_qdd(x, qd=qd, tau=tau, q=q):
            qq = robot.full_configuration(x, q_guess=q)
            s = robot.state_at(qq, qd)
            return cd(qq, s.v, robot.actuated_vector(tau))[ia]

        assert _rel(D.dqdd_dq, _central(pinocchio_qdd, qa)) <= FD_RTOL


@pytest.mark.skipif(
    pp.core.compiled.BACKEND != "compiled", reason="the compiled core is not in use"
)
@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_the_compiled_derivatives_on_pinocchios_algorithms_equal_the_python_path(label, robot):
    """The compiled chain without the planar kernel (Pinocchio's RNEA and kinematics
    derivatives, as for a spatial chain) equals the Python reference to 1e-12 too."""
    from planar_pm.core import compiled

    d_c, d_p = robot.create_data(), robot.create_data()
    d_c.compiled = compiled.closed_chain(robot, planar=False)
    d_p.compiled = False
    assert not d_c.compiled.planar
    for q, qd, qdd in _states(label, robot, 3, 76):
        qa = q[robot.active_index]
        a = robot.inverse_dynamics_derivatives(qa, qd, qdd, q_guess=q, data=d_c)
        b = robot.inverse_dynamics_derivatives(qa, qd, qdd, q_guess=q, data=d_p)
        for name in ("tau_a", "q", "dtau_dq", "dtau_dqd", "dtau_dqdd"):
            assert _rel(getattr(a, name), getattr(b, name)) <= 1e-12, (label, name)
        a = robot.forward_dynamics_derivatives(qa, qd, b.tau_a, q_guess=q, data=d_c)
        b = robot.forward_dynamics_derivatives(qa, qd, b.tau_a, q_guess=q, data=d_p)
        for name in ("qdd_a", "q", "dqdd_dq", "dqdd_dqd", "dqdd_dtau"):
            assert _rel(getattr(a, name), getattr(b, name)) <= 1e-12, (label, name)


@pytest.mark.skipif(
    pp.core.compiled.BACKEND != "compiled", reason="the compiled core is not in use"
)
@pytest.mark.parametrize(("label", "robot"), ROBOTS, ids=IDS)
def test_the_compiled_derivatives_equal_the_python_path(label, robot):
    """Both calls on the compiled core (no silent fallback: its raw status is 0) equal
    the Python reference to 1e-12 of each matrix's norm, with every kind of guess."""
    d_c, d_p = robot.create_data(), robot.create_data()
    d_p.compiled = False
    na, nq = robot.n_active, robot.nq
    for q, qd, qdd in _states(label, robot, 4, 74):
        qa = q[robot.active_index]
        tau = robot.inverse_dynamics(qa, qd, qdd, q_guess=q)
        cc = robot._compiled_chain(d_c)
        raw = np.empty(na + nq + 3 * na * na)
        assert cc.inverse_dynamics_derivatives(qa, qd, qdd, q, 1e-14, 50, raw, False) == 0
        assert cc.forward_dynamics_derivatives(qa, qd, tau, q, 1e-14, 50, raw, False) == 0
        guesses = [{"q_guess": q}]
        if robot.declaration.home_configuration:  # a task pose starts in the home's mode
            guesses.append({"guess": robot.task_pose(q)})
        for guess in guesses:
            a = robot.inverse_dynamics_derivatives(qa, qd, qdd, data=d_c, **guess)
            b = robot.inverse_dynamics_derivatives(qa, qd, qdd, data=d_p, **guess)
            for name in ("tau_a", "q", "dtau_dq", "dtau_dqd", "dtau_dqdd"):
                assert _rel(getattr(a, name), getattr(b, name)) <= 1e-12, (label, name)
            a = robot.forward_dynamics_derivatives(qa, qd, tau, data=d_c, **guess)
            b = robot.forward_dynamics_derivatives(qa, qd, tau, data=d_p, **guess)
            for name in ("qdd_a", "q", "dqdd_dq", "dqdd_dqd", "dqdd_dtau"):
                assert _rel(getattr(a, name), getattr(b, name)) <= 1e-12, (label, name)


# -- linear models ---------------------------------------------------------------------


def _equilibrium(name):
    robot = pp.load_robot(name)
    q = robot.pose_configuration(np.array(robot.defaults.start))
    qa, z = q[robot.active_index], np.zeros(robot.n_active)
    return robot, q, qa, robot.inverse_dynamics(qa, z, z, q_guess=q)


@pytest.mark.parametrize("name", ["3-RRR", "3-RPR", "five-bar"])
def test_linearize_is_the_jacobian_of_the_state_derivative(name):
    """A, B against central differences of f(x, u) = (qd_a, qdd_a(tau_a - F(qd_a)))
    with the viscous friction, at a moving state; the discrete model is the exact
    zero-order hold (its expm against a fine Euler product)."""
    robot, q, qa, tau0 = _equilibrium(name)
    n = robot.n_active
    qd = np.linspace(0.2, -0.1, n)
    fr = pp.Friction(0.0, 0.4, 0.0)  # viscous only: smooth
    lin = robot.linearize(qa, qd, tau0, q_guess=q, friction=fr)

    def f(x, u):
        return np.concatenate(
            (x[n:], robot.forward_dynamics(x[:n], x[n:], u - fr.torque(x[n:]), q_guess=q))
        )

    x0 = np.concatenate((qa, qd))
    assert _rel(lin.xdot0, f(x0, tau0)) <= 1e-12
    assert _rel(lin.A, _central(lambda x: f(x, tau0), x0)) <= FD_RTOL
    assert _rel(lin.B, _central(lambda u: f(x0, u), tau0)) <= FD_RTOL
    dt = 1e-3
    disc = robot.linearize(qa, qd, tau0, q_guess=q, friction=fr, dt=dt)
    k = 2000
    Ak = np.linalg.matrix_power(np.eye(2 * n) + lin.A * dt / k, k)
    assert _rel(disc.A, Ak) <= 1e-6 and disc.dt == dt
    Bk = sum(np.linalg.matrix_power(np.eye(2 * n) + lin.A * dt / k, i) for i in range(k))
    assert _rel(disc.B, Bk @ lin.B * (dt / k)) <= 1e-3  # a Riemann sum: first order in dt/k
    with pytest.raises(pp.InvalidInputError):
        robot.linearize(qa, qd, tau0, q_guess=q, dt=-1.0)


def test_python_control_state_space_and_its_own_linearisation_agree():
    """The StateSpace has the named signals; python-control's finite-difference
    linearize of the NonlinearIOSystem agrees with the analytic A, B to its step."""
    ct = pytest.importorskip("control")
    from planar_pm.control import iosys

    robot, q, qa, tau0 = _equilibrium("five-bar")
    fr = pp.Friction(0.0, 0.4, 0.0)
    lin = robot.linearize(qa, np.zeros(2), tau0, q_guess=q, friction=fr)
    ss = iosys.state_space(robot, lin)
    assert isinstance(ss, ct.StateSpace) and ss.dt == 0
    assert list(ss.state_labels) == ["q[leg1_active]", "q[leg2_active]", "qd[leg1_active]",
                                     "qd[leg2_active]"]  # fmt: skip
    assert list(ss.input_labels) == ["tau[leg1_active]", "tau[leg2_active]"]
    np.testing.assert_array_equal(ss.A, lin.A)
    sysnl = iosys.nonlinear_system(robot, friction=fr)
    x0 = np.concatenate((qa, np.zeros(2)))
    fd = ct.linearize(sysnl, x0, tau0)
    assert _rel(fd.A, lin.A) <= 1e-4 and _rel(fd.B, lin.B) <= 1e-4
    disc = iosys.state_space(robot, robot.linearize(qa, np.zeros(2), tau0, q_guess=q, dt=1e-3))
    assert disc.dt == 1e-3
    K, _, _ = ct.lqr(ss, np.eye(4), np.eye(2))  # the model is what control's design tools take
    closed = np.linalg.eigvals(lin.A - lin.B @ K)
    assert (closed.real < 0).all()  # the hanging-torque pose, stabilised
