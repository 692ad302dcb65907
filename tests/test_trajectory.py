"""Task-space trajectories and the joint reference: derivatives by central differences."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp

H = 1e-5


def check_derivatives(tr, times, tol=1e-8):
    for t in times:
        v_fd = (tr.position(t + H) - tr.position(t - H)) / (2 * H)
        a_fd = (tr.velocity(t + H) - tr.velocity(t - H)) / (2 * H)
        np.testing.assert_allclose(tr.velocity(t), v_fd, atol=tol)
        np.testing.assert_allclose(tr.acceleration(t), a_fd, atol=tol)


def test_circle_is_eq_62():
    c = pp.Circle.paper()
    for t in (0.0, 1.0, 4.5):
        np.testing.assert_allclose(
            c.position(t),
            [0.49 + 0.03 * np.cos(np.pi * t / 3), 0.37 + 0.03 * np.sin(np.pi * t / 3), np.pi / 2],
        )
    check_derivatives(c, [0.0, 0.7, 3.3])
    assert pp.Circle.authors().phi == pytest.approx(np.pi / 12)
    assert c.position(np.array([0.0, 1.0])).shape == (2, 3)


def test_line_and_quintic():
    line = pp.Line((0.5, 0.3, 0.0), (0.55, 0.32, 0.1), 2.0, t0=1.0)
    np.testing.assert_allclose(line.position(0.0), (0.5, 0.3, 0.0))
    np.testing.assert_allclose(line.position(2.0), (0.525, 0.31, 0.05))
    np.testing.assert_allclose(line.position(5.0), (0.55, 0.32, 0.1))
    check_derivatives(line, [1.5, 2.5])
    quintic = pp.Quintic((0.5, 0.3, 0.0), (0.55, 0.32, 0.1), 2.0)
    check_derivatives(quintic, [0.1, 1.0, 1.9])
    for t in (0.0, 2.0):
        np.testing.assert_allclose(quintic.velocity(t), 0, atol=1e-15)
        np.testing.assert_allclose(quintic.acceleration(t), 0, atol=1e-15)
    np.testing.assert_allclose(quintic.position(2.0), (0.55, 0.32, 0.1))


def test_trajectory_validation():
    with pytest.raises(pp.InvalidParametersError, match="'radius'"):
        pp.Circle(radius=-1.0)
    with pytest.raises(pp.InvalidParametersError, match="'duration'"):
        pp.Quintic((0, 0, 0), (1, 1, 1), 0.0)
    with pytest.raises(pp.InvalidInputError, match="position\\(t\\), velocity\\(t\\)"):
        pp.JointReference(pp.RRR3Robot.paper(), object())


@pytest.mark.parametrize(
    "tr",
    [pp.Circle.paper(), pp.Circle.authors(), pp.Quintic((0.5, 0.3, 0.0), (0.55, 0.35, 0.3), 2.0)],
)
def test_joint_reference_derivatives(robot, tr):
    ref = pp.JointReference(robot, tr)
    for t in (0.3, 1.1, 1.7):
        s = ref(t)
        qd_fd = (ref(t + H).q - ref(t - H).q) / (2 * H)
        qdd_fd = (ref(t + H).qd - ref(t - H).qd) / (2 * H)
        np.testing.assert_allclose(s.qd, qd_fd, atol=1e-8)
        np.testing.assert_allclose(s.qdd, qdd_fd, atol=1e-7)
        np.testing.assert_allclose(s.q, robot.inverse_kinematics(tr.position(t)), atol=1e-14)
        # qd = J_oz Xdot (eq. 12), through the Pinocchio Jacobians
        q = robot.configuration_from_pose(tr.position(t))
        np.testing.assert_allclose(s.qd, robot.jacobians(q).J_oz @ tr.velocity(t), atol=1e-12)


def test_table_matches_single_samples(robot):
    ref = pp.JointReference(robot, pp.Circle.paper())
    times = np.linspace(0, 6, 13)
    table = ref.tabulate(times, check=True)
    for k, t in enumerate(times):
        s = ref(t)
        np.testing.assert_allclose(table.sample(k).qdd, s.qdd, atol=1e-14)


def test_bad_path_names_time_and_leg(robot):
    ref = pp.JointReference(robot, pp.Line((0.5, 0.3, 0.0), (2.0, 0.3, 0.0), 2.0))
    with pytest.raises(
        pp.ReferencePathError, match=r"fails at t = 0\.\d+ s, leg 2: serial"
    ) as info:
        ref.check(3.0)
    assert info.value.leg == 1
    assert 0.0 < info.value.t < 2.0
    np.testing.assert_allclose(info.value.pose, ref.trajectory.position(info.value.t))
    far = pp.JointReference(robot, pp.Circle(radius=2.0))
    with pytest.raises(pp.ReferencePathError, match=r"at t = 0 s, leg 1: pose .* is unreachable"):
        far.tabulate(np.linspace(0, 1.5, 151), check=True)


def test_function_trajectory_derivatives_on_the_paper_circle():
    """A plain t -> X, differentiated by five-point central differences (h = 2 ms):
    the accuracy that FunctionTrajectory's docstring quotes."""
    c = pp.Circle.paper()
    f = pp.FunctionTrajectory(lambda t: c.position(float(t)))
    t = np.linspace(0.0, 6.0, 601)
    np.testing.assert_allclose(f.position(t), c.position(t), atol=0)
    vel = np.abs(f.velocity(t) - c.velocity(t)).max()
    acc = np.abs(f.acceleration(t) - c.acceleration(t)).max()
    assert vel < 1e-12, vel  # measured 6e-14 m/s
    assert acc < 1e-9, acc  # measured 7e-11 m/s^2
    assert f.velocity(1.0).shape == (3,)
    with pytest.raises(pp.InvalidInputError, match="is not a pose"):
        pp.FunctionTrajectory(lambda t: "x").position(0.0)
    with pytest.raises(pp.InvalidParametersError, match="difference step"):
        pp.FunctionTrajectory(lambda t: t, h=0.0)


def test_a_table_evaluates_a_shipped_trajectory_once_with_the_same_numbers():
    """JointReference.tabulate takes a shipped trajectory's three rows at once
    (``_states``: one sine and cosine for the circle, five calls of ``f`` a time
    instead of ten for a function): the three methods' numbers to the bit; a
    subclass that overrides a method is evaluated by its methods."""
    from planar_pm.sim import trajectory as trm

    t = np.linspace(-0.5, 4.0, 451)
    t[50] = -0.0
    calls = []

    def f(s):
        calls.append(s)
        return (0.5 + 0.01 * np.cos(s), 0.3 + 0.01 * np.sin(3 * s), np.copysign(1e-3, s))

    cases = [(pp.Circle.paper(), 3), (pp.Circle((0.1, 0.3), 0.04, 2.0, None, 0.3), 2)]
    cases.append((pp.FunctionTrajectory(f, h=1e-3), 3))
    for tr, m in cases:
        calls.clear()
        got = trm._states(tr, t, m, ("x", "y", "phi")[:m])
        n_calls = len(calls)
        for name, a in zip(("position", "velocity", "acceleration"), got, strict=True):
            np.testing.assert_array_equal(a, getattr(tr, name)(t), err_msg=name)
        if calls:  # the function: 5 calls a time (its methods call the same)
            assert n_calls == 5 * len(t) and len(calls) == n_calls + 11 * len(t)

    class Faster(pp.Circle):
        def velocity(self, t):
            return 2.0 * super().velocity(t)

    got = trm._states(Faster(), t, 3, ("x", "y", "phi"))
    np.testing.assert_array_equal(got[1], 2.0 * pp.Circle().velocity(t))
    with pytest.raises(pp.InvalidInputError, match=r"position\(t\) gives \(3,\)"):
        trm._states(pp.Circle(), t, 2, ("x", "y"))
    with pytest.raises(pp.InvalidInputError, match="is not a pose"):
        trm._states(pp.FunctionTrajectory(lambda s: "x"), t, 3, ("x", "y", "phi"))


def test_a_function_defined_from_t_0_on_is_differentiated_one_sided_there():
    """Where f fails or is not finite on the central stencil (t +- 2h), the one-sided
    differences of the same order on the side where it evaluates: a path from t = 0
    on works in a table and a run; the errors name f's own failure."""
    import math

    c = pp.Circle.paper()

    def from_zero(t):  # math's way: raises before t = 0
        if t < 0.0:
            raise ValueError("math domain error")
        return c.position(t)

    def nan_before(t):  # numpy's way: NaN before t = 0
        return c.position(t) + (np.sqrt(t) - np.sqrt(abs(t)))

    t = np.linspace(0.0, 0.05, 26)
    for f in (from_zero, nan_before):
        tr = pp.FunctionTrajectory(f)
        X, Xd, Xdd = tr._states(t)
        np.testing.assert_array_equal(X, c.position(t))
        assert np.abs(Xd - c.velocity(t)).max() < 2e-12  # forward at t < 2h: 4e-13 measured
        assert np.abs(Xdd - c.acceleration(t)).max() < 3e-9  # 7e-10 measured
        np.testing.assert_array_equal(tr.velocity(t), Xd)
        np.testing.assert_array_equal(tr.acceleration(0.0), Xdd[0])
    robot = pp.load_robot("3-RRR")
    table = pp.JointReference(robot, from_zero).tabulate(t)
    np.testing.assert_array_equal(table.Xd[5:], pp.FunctionTrajectory(c.position).velocity(t)[5:])
    r = pp.simulate(pp.Plant(robot), pp.CTC(robot), from_zero, duration=0.05)
    assert r.status == "completed" and math.isfinite(r.e.max())
    end = pp.FunctionTrajectory(lambda s: c.position(s) if s <= 0.05 else np.full(3, np.nan))
    assert np.abs(end.velocity(0.05) - c.velocity(0.05)).max() < 1e-11  # backward
    island = pp.FunctionTrajectory(lambda s: c.position(s) if abs(s - 1.0) < 3e-3 else 1 / 0)
    with pytest.raises(
        pp.InvalidInputError,
        match=r"derivatives at t = 1 s need f .*"
        r"f\(t\) fails at t = 1.004 s: ZeroDivisionError",
    ):
        island.velocity(1.0)
    boom = pp.FunctionTrajectory(lambda s: c.position(s) if s < 1.0 else {}["boom"])
    with pytest.raises(pp.InvalidInputError) as info:
        pp.JointReference(robot, boom).tabulate(np.linspace(0.9, 1.1, 201))
    text = str(info.value)
    assert "f(t) fails at t = 1 s: KeyError: 'boom'" in text, text
    assert text.count("invalid trajectory") == 1 and "InvalidInputError" not in text, text
    assert isinstance(info.value.__cause__, KeyError)


def test_function_trajectory_is_recorded_by_the_function_s_name():
    """A result's ``meta["reference"]`` names the user's function, not an address."""

    def my_path(t):
        return [0.5 + 0.01 * np.cos(t), 0.3, 0.0]

    text = repr(pp.FunctionTrajectory(my_path, h=1e-3))
    assert "my_path" in text and "h=0.001" in text and " at 0x" not in text, text
