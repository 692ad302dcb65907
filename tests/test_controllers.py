"""CTC, SCTC, ASCTC and the RBF bank: hand computations, tracking, adaptation."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.control import RBFBank, coupling, grid_centers, lyapunov_P, sync_errors
from planar_pm.sim.trajectory import ReferenceSample


@pytest.fixture(scope="module")
def state(robot):
    X = np.array([0.5, 0.36, np.pi / 2])
    q = robot.configuration_from_pose(X)
    ref = ReferenceSample(
        0.0,
        q[:3] + np.array([0.01, -0.02, 0.005]),
        np.array([0.1, -0.2, 0.05]),
        np.array([0.5, 0.3, -0.4]),
        X,
        np.zeros(3),
        np.zeros(3),
    )
    return q, np.array([0.05, -0.1, 0.2]), ref


def test_ctc_is_eq_60(robot, state):
    q, qd_a, ref = state
    ctc = pp.CTC(robot, Kp=50, Kv=25)
    tau = ctc.step(0.0, q[:3], qd_a, ref)
    d = robot.active_dynamics(q[:3], qd_a, guess=q[6:9])
    e, e_dot = ref.q - q[:3], ref.qd - qd_a
    np.testing.assert_allclose(tau, d.M @ (ref.qdd + 25 * e_dot + 50 * e) + d.C @ qd_a, rtol=1e-12)


def test_sync_and_coupling_errors():
    e = np.array([1.0, 2.0, 4.0])
    np.testing.assert_array_equal(sync_errors(e), [-1.0, -2.0, 3.0])  # eq. 33
    eps = sync_errors(e)
    np.testing.assert_array_equal(
        coupling(eps), [-4.0, -1.0, 5.0]
    )  # eps1-eps3, eps2-eps1, eps3-eps2


def test_sctc_is_eq_61(robot, state):
    q, qd_a, ref = state
    sctc = pp.SCTC(robot, Kp=50, Kv=25, sigma=0.1)
    sctc._integral = np.array([0.3, -0.1, 0.2])  # as if after some periods
    tau = sctc.step(0.0, q[:3], qd_a, ref)
    e, e_dot = ref.q - q[:3], ref.qd - qd_a
    eps = np.array([e[0] - e[1], e[1] - e[2], e[2] - e[0]])
    d_eps = np.array([eps[0] - eps[2], eps[1] - eps[0], eps[2] - eps[1]])
    eps_dot = np.array([e_dot[0] - e_dot[1], e_dot[1] - e_dot[2], e_dot[2] - e_dot[0]])
    d_eps_dot = np.array(
        [eps_dot[0] - eps_dot[2], eps_dot[1] - eps_dot[0], eps_dot[2] - eps_dot[1]]
    )
    e_star = e + 0.1 * np.array([0.3, -0.1, 0.2])  # eq. 34
    e_star_dot = e_dot + 0.1 * d_eps
    qdd_r = ref.qdd + 0.1 * d_eps_dot  # eq. 36
    d = robot.active_dynamics(q[:3], qd_a, guess=q[6:9])
    want = d.M @ (qdd_r + 25 * e_star_dot + 50 * e_star) + d.C @ qd_a
    np.testing.assert_allclose(tau, want, rtol=1e-12)
    # the integral advanced by forward Euler
    np.testing.assert_allclose(sctc._integral, [0.3, -0.1, 0.2] + d_eps * 1e-3)


def test_sctc_with_sigma_zero_is_ctc(robot, state):
    q, qd_a, ref = state
    a = pp.SCTC(robot, sigma=0.0).step(0.0, q[:3], qd_a, ref)
    b = pp.CTC(robot).step(0.0, q[:3], qd_a, ref)
    np.testing.assert_allclose(a, b, rtol=1e-13)


def test_lyapunov_solution_satisfies_eq_55():
    Q = np.array([[2.0, 0.3], [0.3, 1.0]])
    P = lyapunov_P(50.0, 25.0, Q)
    A = np.array([[0.0, 1.0], [-50.0, -25.0]])
    np.testing.assert_allclose(A.T @ P + P @ A, -Q, atol=1e-12)
    assert np.linalg.eigvalsh(P).min() > 0
    np.testing.assert_allclose(P, P.T)


def test_rbf_bank():
    bank = RBFBank(width=0.25)
    assert bank.size == 25
    np.testing.assert_array_equal(grid_centers()[[0, 24]], [[-0.5, -0.5], [0.5, 0.5]])
    x = np.array([[0.0, 0.0], [0.25, -0.5], [1.0, 1.0]])
    R = bank.basis(x)
    assert R.shape == (3, 25)
    c = bank.centers
    want = np.exp(-((x[:, None, :] - c[None]) ** 2).sum(-1) / (2 * 0.25**2))
    np.testing.assert_allclose(R, want, rtol=1e-12)
    assert R[0, 12] == pytest.approx(1.0)  # the centre (0, 0) is unit 12
    np.testing.assert_allclose(bank.output(x), 0.01 * R.sum(axis=1))
    with pytest.raises(pp.InvalidInputError, match=r"expected shape \(3, 2\)"):
        bank.basis(np.zeros(3))
    with pytest.raises(pp.InvalidParametersError, match="'width'"):
        RBFBank(width=0.0)


def test_asctc_is_eq_37_with_the_adaptation_laws(robot, state):
    q, qd_a, ref = state
    ctl = pp.ASCTC(robot, mu=0.5, eta=0.2, w0=0.01, width=0.3)
    w_before = ctl.rbf.weights.copy()
    tau = ctl.step(0.0, q[:3], qd_a, ref)
    e_star, e_star_dot = ctl.e_star, ctl.e_star_dot
    x = np.column_stack((e_star, e_star_dot))
    R = np.exp(-((x[:, None, :] - grid_centers()[None]) ** 2).sum(-1) / (2 * 0.3**2))
    rho_hat = (w_before * R).sum(axis=1)  # eq. 42
    sctc = pp.SCTC(robot)
    _, _, qdd_r = sctc.coupled_errors(q[:3], qd_a, ref)
    d = robot.active_dynamics(q[:3], qd_a, guess=q[6:9])
    u = qdd_r + 25 * e_star_dot + 50 * e_star
    tau_cp, tau_er = d.M @ rho_hat, d.M @ np.zeros(3)  # eqs. 40, 51 (theta_hat(0) = 0)
    np.testing.assert_allclose(tau, d.M @ u + d.C @ qd_a + tau_cp + tau_er, rtol=1e-12)
    # eqs. 48-49 by forward Euler: W += dt mu X^T P B R, theta += dt eta X^T P B
    P = lyapunov_P(50.0, 25.0, np.eye(2))
    XPB = x @ P[:, 1]
    np.testing.assert_allclose(ctl.rbf.weights, w_before + 1e-3 * 0.5 * XPB[:, None] * R)
    np.testing.assert_allclose(ctl.theta_hat, 1e-3 * 0.2 * XPB)
    sig = ctl.signals()
    assert set(sig) >= {"weights", "rho_hat", "theta_hat", "e_star", "eps"}
    ctl.reset()
    np.testing.assert_array_equal(ctl.rbf.weights, 0.01)
    np.testing.assert_array_equal(ctl.theta_hat, 0.0)


def test_ctc_tracks_an_exact_model(robot):
    """Exact model, no friction, zero initial error (platform started on the path
    with the path's velocity): only the zero-order hold of the 1 kHz torque is
    left, which keeps the joint error below 1e-6 rad."""
    circle = pp.Circle.paper()
    res = pp.simulate(pp.Plant(robot), pp.CTC(robot), circle, 6.0, Xdot0=circle.velocity(0.0))
    worst = np.abs(res.e).max()
    assert worst <= 1e-6, f"max joint error {worst:.3g} rad"
    print(f"CTC on an exact model: max |e| = {worst:.2e} rad over 6 s")


def test_adaptation_beats_sctc_on_a_constant_unmodelled_torque(robot):
    """d_a = 0.5 N m on each joint, no friction: with mu = eta = 500 the error
    compensator integrates it away; SCTC keeps a steady error."""
    plant_kw = dict(disturbance=pp.ConstantDisturbance((0.5, 0.5, 0.5)))
    circle = pp.Circle.paper()

    def steady_rms(ctl):
        res = pp.simulate(pp.Plant(robot, **plant_kw), ctl, circle, 8.0, Xdot0=circle.velocity(0))
        e = res.e[res.t >= 4.0]
        return float(np.sqrt((e**2).mean()))

    sctc = steady_rms(pp.SCTC(robot))
    asctc = steady_rms(pp.ASCTC(robot, mu=500.0, eta=500.0))
    assert asctc < 0.5 * sctc, f"ASCTC {asctc:.3g} vs SCTC {sctc:.3g} rad RMS"


def test_erratum_E12_lyapunov_factor(robot):
    """Along the error dynamics (eq. 54) with the laws (48-49), V with 1/2 X^T P X
    decreases at -1/2 X^T Q X; the printed V (eq. 56, no 1/2) does not follow
    eq. 59, dV/dt = -X^T Q X."""
    kp, kv, mu, eta = 50.0, 25.0, 2.0, 3.0
    P = lyapunov_P(kp, kv, np.eye(2))
    bank = RBFBank(n=1, w0=0.0)
    W_star, th_star = np.linspace(-0.5, 0.5, 25), 0.3
    A = np.array([[0, 1], [-kp, -kv]])
    X, W, th = np.array([0.3, 0.4]), np.zeros(25), 0.0

    def V(X, W, th, half):
        c = 0.5 if half else 1.0
        Wt, tt = W_star - W, th_star - th
        return c * X @ P @ X + 0.5 / mu * Wt @ Wt + 0.5 / eta * tt**2

    def rhs(X, W, th):
        R = bank.basis(X[None])[0]
        s = X @ P[:, 1]
        dX = A @ X + np.array([0, 1]) * ((W_star - W) @ R + th_star - th)
        return dX, mu * s * R, eta * s

    h = 1e-6
    dX, dW, dth = rhs(X, W, th)

    def dV(half):
        ahead = V(X + h * dX, W + h * dW, th + h * dth, half)
        back = V(X - h * dX, W - h * dW, th - h * dth, half)
        return (ahead - back) / (2 * h)

    assert dV(True) == pytest.approx(-0.5 * X @ X, rel=1e-6)
    # printed: the cross term X^T P B (W~^T R + theta~) is left over, not cancelled
    cross = (X @ P[:, 1]) * ((W_star - W) @ bank.basis(X[None])[0] + th_star - th)
    assert abs(cross) > 1e-2
    assert dV(False) == pytest.approx(-X @ X + cross, rel=1e-6)


def test_controller_errors(robot, state):
    q, qd_a, _ = state
    with pytest.raises(pp.InvalidParametersError, match="'Kp'.*gains must be > 0"):
        pp.CTC(robot, Kp=-1)
    with pytest.raises(pp.InvalidParametersError, match="'sigma'"):
        pp.SCTC(robot, sigma=-0.1)
    with pytest.raises(pp.InvalidParametersError, match="'Q'.*positive definite"):
        pp.ASCTC(robot, Q=-np.eye(2))
    with pytest.raises(pp.InvalidParametersError, match="'robot'"):
        pp.CTC("robot")
    with pytest.raises(pp.InvalidInputError, match="CTC needs a reference"):
        pp.CTC(robot).step(0.0, q[:3], qd_a, None)
