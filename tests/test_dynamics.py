"""Active-joint dynamics by W-projection: properties, Pinocchio's constrained
dynamics, the corrected formulas, and each dynamics erratum."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import planar_pm as pp

CD_TOL = 1e-9  # relative, vs pin.constraintDynamics
FORMULA_TOL = 1e-10  # relative, Pinocchio path vs corrected formulas
SKEW_TOL = 1e-6  # relative, Mdot_a by Richardson-extrapolated central differences
H = 1e-4  # step of the Richardson-extrapolated central difference: O(h^4) error


def ddt(f, h=H):
    """d f/dt at t = 0: central differences at h and h/2, Richardson-extrapolated."""
    d1 = (f(h) - f(-h)) / (2 * h)
    d2 = (f(h / 2) - f(-h / 2)) / h
    return (4 * d2 - d1) / 3


def rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / max(1.0, np.abs(b).max())


@pytest.fixture(scope="module")
def states(robot, poses):
    rng = np.random.default_rng(42)
    out = []
    for X in poses[:120]:
        q = robot.configuration_from_pose(X)
        out.append((q, rng.normal(size=3), rng.normal(size=3) * 5.0))
    return out


@pytest.fixture(scope="module")
def constrained(robot):
    """Pinocchio's own closed-chain dynamics (three 3-D point constraints tip_i = C_i)."""
    return pp.ConstrainedDynamics(robot).active


def test_M_a_symmetric_positive_definite(robot, states):
    for q, qd_a, _ in states:
        M = robot.projected_dynamics(q, qd_a).M
        np.testing.assert_allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0.1


def _M_a_along(robot, q, qd_a, t):
    q_a = q[:3] + t * qd_a
    return robot.active_dynamics(q_a, qd_a, guess=q[6:9]).M


def test_property_2_Mdot_minus_2C_is_skew(robot, states):
    for q, qd_a, _ in states[:40]:
        C = robot.projected_dynamics(q, qd_a).C
        Mdot = ddt(lambda t: _M_a_along(robot, q, qd_a, t))
        S = Mdot - 2 * C
        assert np.abs(S + S.T).max() <= SKEW_TOL * max(1.0, np.abs(Mdot).max()), f"q = {q}"


def test_energy_balance(robot, states):
    """dT/dt = tau . qd_a along the frictionless motion, by central differences."""
    for q, qd_a, tau in states[:40]:
        qdd = robot.forward_dynamics(q[:3], qd_a, tau, guess=q[6:9])

        def T(t):
            return robot.kinetic_energy(
                q[:3] + qd_a * t + 0.5 * qdd * t * t, qd_a + qdd * t, guess=q[6:9]
            )

        assert ddt(T) == pytest.approx(tau @ qd_a, rel=1e-6, abs=1e-9)


def test_forward_dynamics_matches_constraint_dynamics(robot, states, constrained):
    worst = 0.0
    for q, qd_a, tau in states:
        _, qd = robot.assemble(q[:3], qd_a, guess=q[6:9])
        ours = robot.forward_dynamics(q[:3], qd_a, tau, guess=q[6:9])
        theirs = constrained(q, qd, tau)
        err = rel(ours, theirs[:3])
        worst = max(worst, err)
        assert err <= CD_TOL, f"relative error {err:.3g} at q = {q}"
        # the dependent accelerations too: qdd = W qdd_a + Wdot qd_a
        ad = robot.projected_dynamics(q, qd_a)
        assert rel(ad.W @ ours + ad.Wdot @ qd_a, theirs) <= CD_TOL
    assert len(states) >= 100
    print(f"worst relative error vs constraintDynamics: {worst:.3g}")


def test_inverse_dynamics_fast_path(robot, states):
    for q, qd_a, tau in states:
        qdd = robot.forward_dynamics(q[:3], qd_a, tau, guess=q[6:9])
        assert rel(robot.inverse_dynamics(q[:3], qd_a, qdd, guess=q[6:9]), tau) <= 1e-10
        ad = robot.projected_dynamics(q, qd_a)
        assert rel(robot.projected_inverse_dynamics(q, qd_a, qdd), ad.torque(qdd)) <= 1e-10
        np.testing.assert_allclose(ad.coriolis_effort, ad.C @ qd_a)


def test_inverse_dynamics_and_pose(robot, states):
    q, qd_a, tau = states[3]
    g = q[6:9] + 1e-4
    t1, X = robot.inverse_dynamics_and_pose(q[:3], qd_a, tau, guess=g)
    np.testing.assert_array_equal(t1, robot.inverse_dynamics(q[:3], qd_a, tau, guess=g))
    np.testing.assert_allclose(X, q[6:9], atol=1e-13)


def test_W_and_Wdot(robot, states):
    h = 1e-6
    for q, qd_a, _ in states[:30]:
        W = robot.velocity_map(q)
        np.testing.assert_allclose(W, robot.jacobians(q).W, atol=1e-12)
        assert np.abs(robot.constraint_jacobian(q) @ W).max() <= 1e-13

        def W_at(t):
            qt, _ = robot.assemble(q[:3] + t * qd_a, guess=q[6:9])
            return robot.velocity_map(qt)

        fd = (W_at(h) - W_at(-h)) / (2 * h)
        np.testing.assert_allclose(robot.velocity_map_rate(q, qd_a), fd, atol=1e-6)


def test_drift_is_the_constraint_acceleration(robot, states):
    """G qdd + Gdot qd = 0 with qdd = W qdd_a + Wdot qd_a."""
    for q, qd_a, tau in states[:20]:
        ad = robot.projected_dynamics(q, qd_a)
        qdd = ad.W @ tau + ad.Wdot @ qd_a
        G = robot.constraint_jacobian(q)
        assert np.abs(G @ qdd + robot.constraint_drift(q, ad.qd)).max() <= 1e-12


def test_pinocchio_path_equals_corrected_formulas(robot, states):
    for q, qd_a, _ in states:
        ours = robot.projected_dynamics(q, qd_a)
        paper = robot.analytic.active_dynamics(q, qd_a)
        for name in ("M", "C", "W", "Wdot"):
            err = rel(getattr(paper, name), getattr(ours, name))
            assert err <= FORMULA_TOL, f"{name}: relative error {err:.3g} at q = {q}"
        M_o, C_o = robot.analytic.open_chain_dynamics(q, ours.qd)
        assert rel(M_o, ours.M_o) <= FORMULA_TOL
        assert rel(C_o, ours.C_o) <= FORMULA_TOL


def test_batch_equals_single(robot, poses):
    rng = np.random.default_rng(5)
    X = poses[:50]
    qd_a = rng.normal(size=(50, 3))
    q = robot.analytic.configurations(X)
    batch = robot.analytic.active_dynamics(q, qd_a)
    assert batch.M.shape == (50, 3, 3) and batch.coriolis_effort.shape == (50, 3)
    for k in range(50):
        single = robot.projected_dynamics(q[k], qd_a[k])
        assert rel(batch.M[k], single.M) <= FORMULA_TOL
        assert rel(batch.coriolis_effort[k], single.coriolis_effort) <= FORMULA_TOL
    assert np.isnan(robot.analytic.configurations([[3.0, 3.0, 0.0]])[0, :6]).all()


# -- dynamics errata ----------------------------------------------------------


def test_erratum_E7_printed_alpha_gamma(robot, states):
    for q, qd_a, _ in states[:30]:
        pin_M = robot.projected_dynamics(q, qd_a).M
        assert rel(robot.analytic.active_dynamics(q, qd_a, printed={"E7"}).M, pin_M) > 1e-2
        assert rel(robot.analytic.active_dynamics(q, qd_a).M, pin_M) <= FORMULA_TOL


def test_erratum_E8_printed_coriolis_breaks_property_2(robot, states):
    for q, qd_a, _ in states[:20]:
        printed = robot.analytic.active_dynamics(q, qd_a, printed={"E8"})
        corrected = robot.analytic.active_dynamics(q, qd_a)
        # the product C_a qd_a is right ...
        assert rel(printed.coriolis_effort, corrected.coriolis_effort) <= 1e-12
        M_o, C_o = robot.analytic.open_chain_dynamics(q, corrected.W @ qd_a, printed={"E8"})
        _, C_pin = robot.open_chain_dynamics(q, corrected.W @ qd_a)
        assert rel(C_o @ (corrected.W @ qd_a), C_pin @ (corrected.W @ qd_a)) <= 1e-12
        # ... but Mdot_a - 2 C_a is not skew-symmetric
        Mdot = ddt(lambda t: _M_a_along(robot, q, qd_a, t))
        S_printed, S = Mdot - 2 * printed.C, Mdot - 2 * corrected.C
        assert np.abs(S_printed + S_printed.T).max() > 1e-3
        assert np.abs(S + S.T).max() <= SKEW_TOL * max(1.0, np.abs(Mdot).max())


def test_all_printed_at_once_is_far_off(robot, states):
    q, qd_a, _ = states[0]
    printed = robot.analytic.active_dynamics(q, qd_a, printed=True)
    assert rel(printed.M, robot.projected_dynamics(q, qd_a).M) > 1e-2


def test_unknown_erratum(robot, states):
    with pytest.raises(pp.InvalidInputError, match=r"unknown errata \['E42'\]. Available: E1, E5"):
        robot.analytic.active_dynamics(states[0][0], states[0][1], printed={"E42"})


# -- errors ----------------------------------------------------------------------


def _parallel_singular_q(robot):
    best = None
    for phi in np.linspace(-np.pi, np.pi, 4001):
        X = np.array([0.5, 0.3, phi])
        if np.all(robot.reach_margin(X) > 0):
            q = robot.configuration_from_pose(X)
            m = robot.singularity_measures(q)
            if m.serial.min() > 0.1 and (best is None or m.parallel < best[0]):
                best = (m.parallel, q)
    # refine phi by bisection on det J_z1
    return best[1]


def test_parallel_singularity_raises(robot):
    q = _parallel_singular_q(robot)
    X = q[6:9].copy()

    def det(phi):
        return robot.singularity_measures(robot.configuration_from_pose([X[0], X[1], phi])).det_J_z1

    lo, hi = X[2] - 2e-3, X[2] + 2e-3
    assert det(lo) * det(hi) < 0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if det(lo) * det(mid) <= 0 else (mid, hi)
    qs = robot.configuration_from_pose([X[0], X[1], 0.5 * (lo + hi)])
    with pytest.raises(pp.SingularConfigurationError, match="parallel singularity"):
        robot.projected_dynamics(qs, [0.1, 0.0, 0.0])
    with pytest.raises(pp.SingularConfigurationError, match="parallel singularity"):
        robot.projected_inverse_dynamics(qs, [0.1, 0.0, 0.0], [0.0, 0.0, 0.0])


def test_serial_singularity_is_regular_for_the_projection(robot, constrained):
    """A stretched leg (J_o singular) is no singularity of the active-joint
    dynamics: W = [I; .; J_z1^-1 J_o] stays finite and M_a positive definite,
    and the projection still matches constrainDynamics. The paper's formulas
    divide by l1 sin q_p there (eq. 13): the analytic path refuses."""
    C1 = 0.2 * np.array([np.cos(7 * np.pi / 6), np.sin(7 * np.pi / 6)])
    X = np.r_[np.array([1.0, 0.0]) - C1, 0.0]  # leg 1 stretched: |A1 C1| = l1 + l2
    q = robot.configuration_from_pose(X)
    assert abs(np.sin(q[3])) < 1e-6
    qd_a, tau = np.array([0.2, -0.1, 0.3]), np.array([1.0, 0.0, -1.0])
    ad = robot.projected_dynamics(q, qd_a)
    assert np.isfinite(ad.W).all() and np.linalg.eigvalsh(ad.M).min() > 0.1
    qdd = robot.forward_dynamics(q[:3], qd_a, tau, guess=X)
    assert rel(qdd, constrained(q, ad.qd, tau)[:3]) <= 1e-6  # q_p itself is only ~1e-8 exact
    q[3] = 0.0  # exactly stretched
    with pytest.raises(pp.SingularConfigurationError, match="serial singularity at leg 1"):
        robot.analytic.active_dynamics(q, qd_a)
    nan = robot.analytic.active_dynamics(q, qd_a, nan_ok=True)
    assert not np.isfinite(nan.M).all()


def test_bad_state_inputs(robot, states):
    q, qd_a, _ = states[0]
    with pytest.raises(pp.NonFiniteInputError, match="invalid qd_a"):
        robot.active_dynamics(q[:3], [np.nan, 0, 0], guess=q[6:9])
    with pytest.raises(pp.InvalidInputError, match=r"invalid qdd_a: expected shape \(3,\)"):
        robot.inverse_dynamics(q[:3], qd_a, [1.0, 2.0], guess=q[6:9])
    with pytest.raises(pp.AssemblyError):
        robot.active_dynamics([0.0, 0.0, 0.0], qd_a)


def test_gravity_does_no_work(robot, states):
    """The plane is horizontal: Pinocchio's gravity along -z gives no joint torque."""
    q, _, _ = states[0]
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), robot.to_pinocchio(q))
    assert np.abs(g).max() == 0.0
