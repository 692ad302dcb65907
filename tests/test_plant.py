"""The closed-chain plant: energy, agreement with the reduced model, drift, RK4 order."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp

X0 = np.array([0.528, 0.368, np.pi / 2])
XDOT0 = np.array([0.05, -0.03, 0.2])


def free_run(plant, duration, dt, tau=lambda t: np.zeros(3)):
    steps = int(round(duration / dt))
    for k in range(steps):
        plant.step(tau(k * dt), dt)
    return plant


@pytest.mark.parametrize("engine", ["planar", "pinocchio"])
def test_energy_is_conserved_in_free_motion(robot, engine):
    plant = pp.Plant(robot, engine=engine)
    plant.reset(X0, XDOT0)
    E0 = plant.kinetic_energy()
    worst = 0.0
    for _ in range(2000):  # 2 s
        plant.step(np.zeros(3), 1e-3)
        worst = max(worst, abs(plant.kinetic_energy() - E0) / E0)
    assert worst <= 1e-8, f"relative energy drift {worst:.3g}"
    print(f"energy drift over 2 s: {worst:.2e}, residual {plant.residual():.2e} m")


@pytest.mark.parametrize("engine", ["planar", "pinocchio"])
def test_power_balance_with_torque_and_friction(robot, engine):
    """dT/dt = (tau - F_a) . qd_a: the energy change matches the work done."""
    friction = pp.Friction(0.0, 0.4)
    plant = pp.Plant(robot, friction=friction, engine=engine)
    plant.reset(X0, XDOT0)
    E0, work, dt = plant.kinetic_energy(), 0.0, 1e-4
    tau = np.array([0.3, -0.2, 0.1])
    for _ in range(5000):  # 0.5 s, trapezoidal work
        _, qd0 = plant.measure()
        plant.step(tau, dt)
        _, qd1 = plant.measure()
        p0 = (tau - friction.torque(qd0)) @ qd0
        p1 = (tau - friction.torque(qd1)) @ qd1
        work += 0.5 * dt * (p0 + p1)
    assert plant.kinetic_energy() - E0 == pytest.approx(work, rel=1e-6, abs=1e-10)


def rk4_reduced(robot, q_a, qd_a, X, tau, duration, dt):
    """The reduced active-joint model integrated by RK4: qdd_a = forward_dynamics."""

    def f(q, qd):
        return robot.forward_dynamics(q, qd, tau, guess=X)

    for _ in range(int(round(duration / dt))):
        k1q, k1v = qd_a, f(q_a, qd_a)
        k2q, k2v = qd_a + 0.5 * dt * k1v, f(q_a + 0.5 * dt * k1q, qd_a + 0.5 * dt * k1v)
        k3q, k3v = qd_a + 0.5 * dt * k2v, f(q_a + 0.5 * dt * k2q, qd_a + 0.5 * dt * k2v)
        k4q, k4v = qd_a + dt * k3v, f(q_a + dt * k3q, qd_a + dt * k3v)
        q_a = q_a + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        qd_a = qd_a + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        X = robot.forward_kinematics(q_a, X)
    return q_a, qd_a


@pytest.mark.parametrize("engine", ["planar", "pinocchio"])
def test_plant_matches_the_reduced_model(robot, engine):
    tau = np.array([0.2, -0.1, 0.15])
    plant = pp.Plant(robot, engine=engine)
    plant.reset(X0, XDOT0)
    q_a0, qd_a0 = plant.measure()
    free_run(plant, 2.0, 1e-3, lambda t: tau)
    q_ref, _ = rk4_reduced(robot, q_a0, qd_a0, X0, tau, 2.0, 1e-3)
    err = np.abs(plant.measure()[0] - q_ref).max()
    assert err <= 1e-8, f"plant vs reduced model: {err:.3g} rad after 2 s"


def test_residual_stays_below_1e_9_over_20_s(robot):
    plant = pp.Plant(robot, friction=pp.Friction.paper())
    plant.reset(X0, XDOT0)
    worst = 0.0
    for k in range(20000):
        plant.step(np.array([0.6 * np.sin(k * 1e-3), 0.0, -0.6]), 1e-3)
        worst = max(worst, plant.last_residual)
    assert worst <= 1e-9
    assert plant.residual() <= 1e-9
    print(f"worst residual over 20 s: {worst:.2e} m, projections: {plant.projections}")


def test_rk4_converges_at_fourth_order(robot):
    """No friction, a smooth time-varying load (the disturbance is evaluated at the
    RK4 stages; a commanded torque is held per step, which is first order in dt):
    the error against a 64x finer run falls 16x per halving."""

    def load(t):
        return np.array([2 * np.cos(5 * t), -1.0, 1.0])

    def final(dt):
        plant = pp.Plant(
            robot, disturbance=load, project_tol=np.inf, baumgarte=(0.0, 0.0), residual_tol=np.inf
        )
        plant.reset(X0, XDOT0 * 20)
        free_run(plant, 0.4, dt)
        return plant.measure()[0]

    ref = final(0.01 / 64)
    errs = [np.abs(final(dt) - ref).max() for dt in (0.005, 0.0025, 0.00125)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.8) & (orders < 4.3)), f"errors {errs}, orders {orders}"


def test_torque_limit_and_disturbance(robot):
    plant = pp.Plant(robot, torque_limit=1.0, disturbance=pp.StepDisturbance(0.5, (0.1, 0.0, 0.0)))
    np.testing.assert_array_equal(plant.applied_torque(np.array([2.0, -3.0, 0.5])), [1, -1, 0.5])
    d = pp.StepDisturbance()
    np.testing.assert_array_equal(d(0.4), [0, 0, 0])
    np.testing.assert_array_equal(d(0.5), [0.001] * 3)
    # a disturbance equal to the torque cancels it: the platform stays at rest
    plant = pp.Plant(robot, disturbance=pp.ConstantDisturbance((0.3, 0.2, 0.1)))
    plant.reset(X0)
    free_run(plant, 0.2, 1e-3, lambda t: np.array([0.3, 0.2, 0.1]))
    np.testing.assert_allclose(plant.pose(), X0, atol=1e-12)


def test_plant_errors(robot):
    with pytest.raises(pp.InvalidParametersError, match="torque_limit"):
        pp.Plant(robot, torque_limit=-1.0)
    with pytest.raises(pp.InvalidParametersError, match="baumgarte"):
        pp.Plant(robot, baumgarte=(-1.0, 0.0))
    plant = pp.Plant(robot)
    with pytest.raises(pp.UnreachablePoseError):
        plant.reset([3.0, 3.0, 0.0])
    plant.reset(X0)
    with pytest.raises(pp.NonFiniteInputError, match="tau_a"):
        plant.step([np.nan, 0.0, 0.0], 1e-3)
