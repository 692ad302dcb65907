"""Inverse and forward kinematics, loop closure, and the paper's circle."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import angle_diff, sample_poses

import planar_pm as pp
from planar_pm.robots.rrr3 import kinematics

ROUND_TRIP_TOL = 1e-10  # [m, rad]
CLOSURE_TOL = 1e-12  # [m]


def test_ik_fk_round_trip(robot, poses):
    rng = np.random.default_rng(1)
    worst = 0.0
    for X in poses:
        q_a = robot.inverse_kinematics(X)
        guess = X + rng.uniform(-0.02, 0.02, 3)
        X2 = robot.forward_kinematics(q_a, guess)
        err = np.abs(np.r_[X2[:2] - X[:2], angle_diff(X2[2], X[2])]).max()
        worst = max(worst, err)
        assert err <= ROUND_TRIP_TOL, f"round trip error {err:.3g} at X = {X}"
    assert len(poses) >= 200
    print(f"worst round-trip error over {len(poses)} poses: {worst:.3g}")


@pytest.mark.parametrize("modes", [(1, 1, 1), (-1, 1, 1), (1, -1, -1), (-1, -1, -1)])
def test_round_trip_every_branch(robot, modes):
    for X in sample_poses(robot, 30, seed=7, modes=modes):
        q = robot.configuration_from_pose(X, modes)
        X2 = robot.forward_kinematics(q[:3], X + 0.01)
        assert np.abs(np.r_[X2[:2] - X[:2], angle_diff(X2[2], X[2])]).max() <= ROUND_TRIP_TOL
        # the passive angle of the configuration matches the assembled elbow
        np.testing.assert_allclose(
            angle_diff(robot.passive_angles(q[:3], X2), q[3:6]), 0, atol=1e-9
        )
        # the elbow branch: the paper's mode bends the elbow clockwise (q_p < 0)
        np.testing.assert_array_equal(np.sign(q[3:6]), -np.array(modes))


def test_loop_closure_residual_from_pinocchio_frames(robot, poses):
    worst = 0.0
    for X in poses:
        q = robot.configuration(robot.inverse_kinematics(X), X + 0.01)
        res = np.abs(robot.loop_closure_residual(q)).max()
        worst = max(worst, res)
        assert res <= CLOSURE_TOL, f"residual {res:.3g} m at X = {X}"
    print(f"worst loop-closure residual: {worst:.3g} m")


def test_configuration_from_pose_closes_the_loop(robot, poses):
    for X in poses[:50]:
        q = robot.configuration_from_pose(X)
        assert np.abs(robot.loop_closure_residual(q)).max() <= CLOSURE_TOL


def test_authors_initial_angles():
    """paper-notes.md: FK of (2.1636, 4.02, 0.5) rad is about (0.530, 0.369) m."""
    X = pp.RRR3Robot.paper().forward_kinematics([2.1636, 4.02, 0.5])
    np.testing.assert_allclose(X[:2], [0.530, 0.369], atol=5e-4)
    # next to the paper's starting point A0 = (0.528, 0.368)
    assert np.hypot(X[0] - 0.528, X[1] - 0.368) < 3e-3


def test_default_guess_is_the_home_pose(robot):
    np.testing.assert_allclose(robot.home_pose, [0.5, np.sqrt(3) / 6, 0.0])
    X = np.array([0.5, 0.3, 0.1])
    X2 = robot.forward_kinematics(robot.inverse_kinematics(X))
    np.testing.assert_allclose(X2, X, atol=ROUND_TRIP_TOL)


def test_fk_tracks_the_guess_assembly_mode(robot):
    """Two assembly modes of the same q_a: each guess converges to its own."""
    X1 = np.array([0.5, 0.3, 0.1])
    q_a = robot.inverse_kinematics(X1)
    other = None
    for phi in np.linspace(-np.pi, np.pi, 24, endpoint=False):
        try:
            X = robot.forward_kinematics(q_a, [0.5, 0.3, phi])
        except pp.AssemblyError:
            continue
        if np.abs(X - X1).max() > 1e-3:
            other = X
            break
    assert other is not None, "expected a second assembly mode"
    np.testing.assert_allclose(robot.forward_kinematics(q_a, other + 1e-3), other, atol=1e-10)
    np.testing.assert_allclose(robot.forward_kinematics(q_a, X1 + 1e-3), X1, atol=1e-10)


def test_ik_uses_atan2_in_the_second_quadrant(robot):
    """Erratum 4: leg 2 points into the second quadrant; tan^-1(y/x) misses by pi."""
    X = np.array([0.5, 0.3, 0.1])
    q = robot.configuration_from_pose(X)
    d = kinematics.attachment_points(robot.geometry, X)[1] - robot.geometry.A[1]
    assert d[0] < 0  # x_C2 < 0: second quadrant
    l1, l2 = robot.geometry.l1[1], robot.geometry.l2[1]
    r = np.hypot(*d)
    printed = np.arctan(d[1] / d[0]) + np.arccos((l1**2 - l2**2 + r**2) / (2 * l1 * r))
    assert abs(angle_diff(printed, q[1])) > 3.0  # off by pi
    q_bad = q.copy()
    q_bad[1] = printed
    assert np.abs(robot.loop_closure_residual(q_bad)).max() > 0.1


def test_printed_eq2_is_the_other_branch(robot):
    """Erratum 3: pi - acos(...) does not close the loop in the paper's mode."""
    X = np.array([0.5, 0.3, 0.1])
    q = robot.configuration_from_pose(X)
    g = robot.geometry
    r2 = (kinematics.leg_distances(g, X)) ** 2
    printed = np.pi - np.arccos((g.l1**2 + g.l2**2 - r2) / (2 * g.l1 * g.l2))
    q_bad = q.copy()
    q_bad[3:6] = printed
    assert np.abs(robot.loop_closure_residual(q_bad)).max() > 0.1
    corrected = np.arccos((g.l1**2 + g.l2**2 - r2) / (2 * g.l1 * g.l2)) - np.pi
    np.testing.assert_allclose(corrected, q[3:6], atol=1e-12)


def test_printed_eq4_typo(robot):
    """Erratum 2: y_Ci built from x_P does not reach the attachment point."""
    X = np.array([0.45, 0.3, 0.2])
    g = robot.geometry
    C = kinematics.attachment_points(g, X)
    y_printed = X[0] + g.l3 * np.sin(X[2] + g.psi) - g.A[:, 1]
    assert np.abs(y_printed - (C[:, 1] - g.A[:, 1])).max() > 0.1


def test_paper_circle_is_in_the_workspace(robot):
    """Eq. 62 with phi = pi/2 lies in the workspace, loop closed along it."""
    for t in np.linspace(0, 6, 61):
        X = [0.49 + 0.03 * np.cos(np.pi * t / 3), 0.37 + 0.03 * np.sin(np.pi * t / 3), np.pi / 2]
        q = robot.check_pose(X)
        assert np.abs(robot.loop_closure_residual(q)).max() <= CLOSURE_TOL


def test_frame_positions_match_closed_form(robot, poses):
    for X in poses[:20]:
        q = robot.configuration_from_pose(X)
        tips, cs = robot.frame_positions(q)
        np.testing.assert_allclose(cs, kinematics.attachment_points(robot.geometry, X), atol=1e-14)
        np.testing.assert_allclose(tips, cs, atol=1e-12)


def test_coordinate_map_round_trip(robot):
    q = np.arange(9.0)
    np.testing.assert_array_equal(robot.from_pinocchio(robot.to_pinocchio(q)), q)
    # the map follows joint names, not parse order
    for k, name in enumerate(pp.robots.rrr3.urdf.PAPER_JOINT_ORDER):
        jid = robot.model.getJointId(name)
        assert robot.to_pinocchio(q)[robot.model.joints[jid].idx_q] == q[k]


def test_reach_margin_and_workspace(robot):
    assert robot.reach_margin([0.5, 0.3, 0.0]).min() > 0
    assert robot.reach_margin([3.0, 3.0, 0.0]).max() < 0
    assert robot.in_workspace([0.5, 0.3, 0.0])
    assert not robot.in_workspace([3.0, 3.0, 0.0])
