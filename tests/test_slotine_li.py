"""Slotine-Li adaptive control: convergence, the Lyapunov function, the passivity-based law."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp
from planar_pm import ident
from planar_pm.app import config, experiments


@pytest.fixture(scope="module")
def setup():
    true = pp.load_robot("five-bar")
    nominal = pp.load_robot("five-bar", params=true.params.with_scaled_masses(0.7))
    ex = ident.excitation_trajectory(nominal, 3.0, harmonics=4, samples=40, margin=0.12, seed=1)
    beta = nominal.base_parameters().to_base(true.inertial_parameters())
    return true, nominal, ex, beta


def _lyapunov(robot, res, ctl, beta):
    """V = s^T M_a s / 2 + theta_err^T Gamma^-1 theta_err / 2 along a run."""
    s, th = res.signals["s"], res.signals["theta"]
    V = np.empty(len(res.t) - 1)
    q = None
    for k in range(len(V)):
        ad = robot.active_dynamics(res.q_a[k], res.qd_a[k], q_guess=q)
        q = ad.q if hasattr(ad, "q") else None
        err = th[k] - beta
        V[k] = 0.5 * s[k] @ ad.M @ s[k] + 0.5 * err @ (err / ctl.Gamma)
    return V


def test_it_adapts_to_the_true_model_and_the_error_vanishes(setup):
    true, nominal, ex, beta = setup
    runs = {}
    for gamma in (0.0, 100.0):
        ctl = pp.SlotineLi(nominal, Lambda=10.0, K=2.0, gamma=gamma)
        runs[gamma] = pp.simulate(pp.Plant(true, friction=pp.Friction.none()), ctl, ex, 4.0)
        assert runs[gamma].status == "completed"
    late = runs[0.0].t > 3.0
    fixed, adapted = (np.sqrt((runs[g].e[late] ** 2).mean()) for g in (0.0, 100.0))
    assert fixed > 1e-3 and adapted < 1e-6 * fixed / 1e-3
    th = runs[100.0].signals["theta"]
    # the gravity-borne combinations (the best excited) reach the true values
    gravity = [
        i for i, nm in enumerate(nominal.base_parameters().names) if ".mx" in nm.split(" ")[0]
    ]
    assert gravity
    start = np.abs(th[0, gravity] - beta[gravity]) / np.abs(beta[gravity])
    end = np.abs(th[-1, gravity] - beta[gravity]) / np.abs(beta[gravity])
    assert (start > 0.25).all() and (end < 0.05).all()
    # and the adapted model predicts the true torques along the path
    Y = []
    for k in range(0, len(runs[100.0].t) - 1, 200):
        st = pp.ParallelRobot.state(true, runs[100.0].q_a[k], runs[100.0].qd_a[k])
        Y.append(
            nominal.base_parameters().base_regressor(
                nominal.regressor(st.q_a, st.qd_a, np.zeros(2), q_guess=st.q)
            )
        )
    Y = np.vstack(Y)
    assert np.abs(Y @ (th[-1] - beta)).max() < 0.02 * np.abs(Y @ beta).max()


def test_the_lyapunov_function_does_not_increase(setup):
    true, nominal, ex, beta = setup
    ctl = pp.SlotineLi(nominal, Lambda=10.0, K=2.0, gamma=100.0)
    res = pp.simulate(pp.Plant(true, friction=pp.Friction.none()), ctl, ex, 1.5)
    V = _lyapunov(true, res, ctl, beta)
    assert V[0] > 0 and V[-1] < 0.5 * V[0]
    # explicit Euler of the update: increases at most of O(dt^2) per period
    assert np.diff(V).max() <= 1e-6 * V[0]


def test_with_exact_estimates_and_no_adaptation_it_is_the_passivity_based_law(setup):
    """s obeys M_a s' + (C_a + K) s = 0, so d/dt (s^T M_a s / 2) = -s^T K s (the skew
    symmetry of Mdot_a - 2 C_a): the energy's drop equals the dissipation's integral."""
    true, _, ex, _ = setup
    ctl = pp.SlotineLi(true, Lambda=10.0, K=2.0, gamma=0.0, dt=1e-4)  # a fine hold
    X0 = ex.position(0.0) + np.array([0.003, -0.002])  # off the reference: s(0) != 0
    res = pp.simulate(pp.Plant(true, friction=pp.Friction.none()), ctl, ex, 0.3, X0=X0)
    s = res.signals["s"]
    E = np.array(
        [0.5 * s[k] @ true.active_dynamics(res.q_a[k], res.qd_a[k]).M @ s[k] for k in range(len(s))]
    )
    P = (s**2 * ctl.K).sum(axis=1)
    dissipated = np.concatenate(([0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * ctl.dt)))
    assert E[0] > 1e-6
    assert np.abs(E[0] - E - dissipated).max() < 0.01 * E[0]
    # the estimates stayed at the exact values
    np.testing.assert_array_equal(res.signals["theta"][-1], ctl.theta0)


def test_slotine_li_in_a_configuration_and_its_settings():
    p, name = config.build(
        {
            "robot": "five-bar",
            "preset": "demo",
            "controller": "slotine_li",
            "duration": 0.1,
            "controller_params.Lambda": 10.0,
            "controller_params.K": [2.0, 2.0],
            "controller_params.gamma": 50.0,
        }
    )
    res = experiments.run(p, [name])["slotine_li"]
    assert res.status == "completed"
    s = res.meta["controller_settings"]
    assert s["Lambda"] == [10.0, 10.0] and s["gamma"] == 50.0 and len(s["base_parameters"]) == 11
    with pytest.raises(pp.InvalidParametersError):
        pp.SlotineLi(pp.load_robot("five-bar"), gamma=-1.0)
    with pytest.raises(pp.InvalidInputError, match="reference"):
        pp.simulate(
            pp.Plant(pp.load_robot("five-bar")),
            pp.SlotineLi(pp.load_robot("five-bar")),
            None,
            0.1,
            X0=(0.125, 0.3),
        )
