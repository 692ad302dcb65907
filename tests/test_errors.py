"""Every error path raises the library's own exception with a useful message."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp


def test_hierarchy():
    for cls in (
        pp.InvalidParametersError,
        pp.InvalidInputError,
        pp.NonFiniteInputError,
        pp.UnreachablePoseError,
        pp.SingularConfigurationError,
        pp.AssemblyError,
        pp.UrdfError,
    ):
        assert issubclass(cls, pp.PlanarPMError)
    assert issubclass(pp.NonFiniteInputError, ValueError)


def test_unreachable_pose_names_leg_and_excess(robot):
    X = np.array([1.5, 0.0, 0.0])  # far from A1 = (0, 0)
    with pytest.raises(pp.UnreachablePoseError, match=r"leg 1 .* too far by 0\.3\d* m") as info:
        robot.inverse_kinematics(X)
    err = info.value
    assert err.leg == 0
    assert err.legs == (0, 2)  # leg 3 cannot reach either
    assert str(err).endswith("for its reach [0.2, 1] m (out of reach too: leg 3)"), str(err)
    one = pp.UnreachablePoseError(X, 1, 1.2, (0.2, 1.0), [1])
    assert str(one).endswith("too far by 0.2 m for its reach [0.2, 1] m"), str(one)
    r = np.hypot(1.5 + 0.2 * np.cos(7 * np.pi / 6), 0.2 * np.sin(7 * np.pi / 6))
    assert err.distance == pytest.approx(r)
    assert err.excess == pytest.approx(r - 1.0)
    np.testing.assert_array_equal(err.pose, X)


def test_unreachable_too_close(robot):
    # put C1 on A1: inside the inner radius |l1 - l2| = 0.2 m
    X = np.array([0.2 * np.cos(np.pi / 6), 0.2 * np.sin(np.pi / 6), 0.0])
    with pytest.raises(pp.UnreachablePoseError, match="leg 1 .*too close by 0.2 m"):
        robot.configuration_from_pose(X)


def test_non_finite_input(robot):
    with pytest.raises(
        pp.NonFiniteInputError, match=r"invalid X: non-finite entries at indices \[1\]"
    ):
        robot.inverse_kinematics([0.5, np.nan, 0.0])
    with pytest.raises(
        pp.NonFiniteInputError, match=r"invalid q_a: non-finite entries at indices \[0, 2\]"
    ):
        robot.forward_kinematics([np.inf, 0.0, -np.inf])


def test_wrong_shape(robot):
    with pytest.raises(pp.InvalidInputError, match=r"invalid q: expected shape \(9,\), got \(3,\)"):
        robot.loop_closure_residual([0.0, 0.0, 0.0])
    with pytest.raises(pp.InvalidInputError, match="invalid X: not numeric"):
        robot.inverse_kinematics(["a", "b", "c"])


def test_bad_modes(robot):
    with pytest.raises(pp.InvalidInputError, match=r"three of \+1 .* or -1 .*got \(1, 0, 1\)"):
        robot.inverse_kinematics([0.5, 0.3, 0.0], modes=(1, 0, 1))


def test_fk_does_not_assemble(robot):
    # the legs' reach annuli do not meet: no assembly at all
    with pytest.raises(pp.AssemblyError, match=r"does not assemble for q_a = \[0, 0, 0\]") as info:
        robot.forward_kinematics([0.0, 0.0, 0.0], max_iter=20)
    err = info.value
    assert err.iterations <= 20
    assert err.residual > 1e-3
    np.testing.assert_array_equal(err.guess, robot.home_pose)


def test_serial_singularity(robot):
    # stretch leg 1 fully: |A1 C1| = l1 + l2
    C1 = 0.2 * np.array([np.cos(7 * np.pi / 6), np.sin(7 * np.pi / 6)])
    X = np.r_[np.array([1.0, 0.0]) - C1, 0.0]  # C1 at (1, 0), |A1 C1| = 1 m
    q = robot.configuration_from_pose(X)
    with pytest.raises(pp.SingularConfigurationError, match="serial singularity at leg 1") as info:
        robot.check_singularity(q)
    assert info.value.kind == "serial"
    assert info.value.leg == 0
    assert info.value.measure < 1e-6
    with pytest.raises(pp.SingularConfigurationError, match="serial singularity at leg 1"):
        robot.jacobians(q)


def test_parallel_singularity(robot):
    # phi such that all three links 2 point through one point: search along phi
    X0 = np.array([0.5, 0.3])
    best = None
    for phi in np.linspace(-np.pi, np.pi, 2001):
        X = np.r_[X0, phi]
        if not np.all(robot.reach_margin(X) > 0):
            continue
        q = robot.configuration_from_pose(X)
        m = robot.singularity_measures(q)
        if m.serial.min() > 0.1 and (best is None or m.parallel < best[0]):
            best = (m.parallel, q)
    assert best is not None and best[0] < 0.05
    with pytest.raises(
        pp.SingularConfigurationError, match="parallel singularity: measure"
    ) as info:
        robot.check_singularity(best[1])
    assert info.value.kind == "parallel"
    assert info.value.leg is None
    assert not robot.in_workspace(best[1][6:9])


def test_a_path_error_names_the_pose_where_its_cause_does_not():
    """A serial singularity of a kind whose measure is the whole chain's (the five-bar's
    ``[G; J_X]``) names no leg and no configuration: the path's error names the pose; an
    unreachable pose and the 3-RRR's singularities name theirs already."""
    five = pp.load_robot("five-bar")
    with pytest.raises(pp.ReferencePathError) as info:
        pp.JointReference(five, pp.Line((0.125, 0.3), (0.125, 0.6), 1.0)).check(1.0)
    err = info.value
    assert err.leg is None and err.cause.q is None
    assert str(err).endswith(f"(pose [0.125, {err.pose[1]:.4g}])"), str(err)
    rrr = pp.load_robot("3-RRR")
    with pytest.raises(pp.ReferencePathError) as info:
        pp.JointReference(rrr, pp.Line((0.5, 0.3, 0.0), (2.0, 0.3, 0.0), 2.0)).check(3.0)
    assert "(pose" not in str(info.value) and "(q = [" in str(info.value), str(info.value)
    with pytest.raises(pp.ReferencePathError) as info:
        pp.JointReference(five, pp.Line((0.125, 0.3), (0.125, 2.0), 0.01)).check(0.2)
    assert "(pose" not in str(info.value) and "pose [0.125, " in str(info.value)
