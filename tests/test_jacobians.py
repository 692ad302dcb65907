"""Jacobians of eqs. 8-13 and 19-23: formulas vs Pinocchio vs central differences."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.robots.rrr3 import analytic, kinematics

FD_STEP = 1e-6
FD_TOL = 1e-7  # central differences: O(h^2) truncation + O(eps/h) rounding
PIN_TOL = 1e-12  # formulas vs Pinocchio: rounding only
NAMES = ("J_z1", "J_o", "J_oz", "J_z2", "J_p", "J_pz")


def central(f, x, h=FD_STEP):
    """Central-difference Jacobian of f at x, columns by coordinate."""
    cols = []
    for k in range(len(x)):
        e = np.zeros(len(x))
        e[k] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.column_stack(cols)


@pytest.fixture(scope="module")
def states(robot, poses):
    return [robot.configuration_from_pose(X) for X in poses[:60]]


def test_analytic_equals_pinocchio(robot, states):
    for q in states:
        ja = robot.jacobians(q, source="analytic")
        jp = robot.jacobians(q, source="pinocchio")
        for name in NAMES:
            a, p = getattr(ja, name), getattr(jp, name)
            err = np.abs(a - p).max() / max(1.0, np.abs(a).max())
            assert err <= PIN_TOL, f"{name}: relative error {err:.3g} at q = {q}"


def test_J_oz_and_J_pz_by_central_differences(robot, states):
    """qd_a = J_oz Xdot (eq. 12) and qd_p = J_pz Xdot: differentiate the IK."""
    for q in states:
        jac = robot.jacobians(q)
        fd_a = central(lambda X: robot.inverse_kinematics(X), q[6:9])
        fd_p = central(lambda X: robot.configuration_from_pose(X)[3:6], q[6:9])
        np.testing.assert_allclose(jac.J_oz, fd_a, atol=FD_TOL * max(1, np.abs(fd_a).max()))
        np.testing.assert_allclose(jac.J_pz, fd_p, atol=FD_TOL * max(1, np.abs(fd_p).max()))


def test_J_z1_and_J_o_by_central_differences(robot, states):
    """Eq. 8 is the derivative of the closure residual g = |C - B| - l2 (eq. 1):
    dg/dX = J_z1 and dg/dq_a = -J_o."""
    g = robot.geometry
    for q in states:
        jac = robot.jacobians(q)
        dX = central(lambda X: kinematics.closure_residual(g, q[:3], X), q[6:9])
        dqa = central(lambda qa: kinematics.closure_residual(g, qa, q[6:9]), q[:3])
        np.testing.assert_allclose(jac.J_z1, dX, atol=FD_TOL)
        np.testing.assert_allclose(jac.J_o, -dqa, atol=FD_TOL)


def test_W_is_the_null_space_of_the_constraint_jacobian(robot, states):
    for q in states:
        W = robot.jacobians(q).W
        G = robot.constraint_jacobian(q)
        assert np.abs(G @ W).max() <= 1e-12
        np.testing.assert_array_equal(W[:3], np.eye(3))


def test_constraint_jacobian_by_central_differences(robot, states):
    for q in states[:10]:
        fd = central(robot.loop_closure_residual, q)
        np.testing.assert_allclose(robot.constraint_jacobian(q), fd, atol=FD_TOL)


def test_J_oz_rate_by_central_differences(robot, states):
    rng = np.random.default_rng(3)
    for q in states[:30]:
        X = q[6:9]
        Xdot = rng.normal(size=3) * [0.1, 0.1, 0.5]

        def J_oz_at(t):
            return robot.jacobians(robot.configuration_from_pose(X + t * Xdot)).J_oz

        h = 1e-5
        fd = (J_oz_at(h) - J_oz_at(-h)) / (2 * h)
        got = robot.jacobian_oz_rate(q, Xdot)
        np.testing.assert_allclose(got, fd, atol=1e-6 * max(1, np.abs(fd).max()))


# -- errata: the printed formulas fail the check the corrected ones pass ------


def test_erratum_E1_printed_cz1_fails_velocity_closure(robot, states):
    fails = 0
    for q in states:
        printed = robot.analytic.kinematic_jacobians(q, printed={"E1"})
        fd = central(lambda X: robot.inverse_kinematics(X), q[6:9])
        if np.abs(printed.J_oz - fd).max() > 1e-3:
            fails += 1
    assert fails == len(states)


def test_erratum_E5_printed_J_z2_fails(robot, states):
    fails = 0
    for q in states:
        printed = robot.analytic.kinematic_jacobians(q, printed={"E5"})
        corrected = robot.jacobians(q)
        fd = central(lambda X: robot.configuration_from_pose(X)[3:6], q[6:9])
        np.testing.assert_allclose(corrected.J_pz, fd, atol=1e-6 * max(1, np.abs(fd).max()))
        fails += np.abs(printed.J_pz - fd).max() > 1e-3
    assert fails == len(states)


def test_erratum_E6_printed_product_order_leaves_the_constraint_manifold(robot, states):
    for q in states:
        jac = robot.jacobians(q)
        G = robot.constraint_jacobian(q)
        assert np.abs(G @ analytic.printed_W(jac)).max() > 1e-3
        assert np.abs(G @ jac.W).max() <= 1e-12


def test_unknown_source(robot, states):
    with pytest.raises(pp.InvalidInputError, match="expected 'pinocchio' or 'analytic'"):
        robot.jacobians(states[0], source="sympy")
