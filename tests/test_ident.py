"""Identification from logs: an excitation, a plant's log, estimates against the true values."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp
from planar_pm import ident

pytest.importorskip("cvxpy")


@pytest.fixture(scope="module")
def log():
    """The five-bar, masses 20 % above the nominal model's, viscous friction; CTC tracks a
    short optimised excitation; encoders and efforts as logged (with a little noise)."""
    nominal = pp.load_robot("five-bar")
    true = pp.load_robot("five-bar", params=nominal.params.with_scaled_masses(1.2))
    ex = ident.excitation_trajectory(nominal, 3.0, harmonics=4, samples=40, margin=0.12, seed=1)
    fr = pp.Friction(0.0, 0.03, 0.0)
    res = pp.simulate(
        pp.Plant(true, friction=fr), pp.CTC(nominal, Kp=400, Kv=40), ex.reference(), 3.0
    )
    assert res.status == "completed"
    rng = np.random.default_rng(0)
    q = res.q_a + rng.normal(scale=1e-6, size=res.q_a.shape)
    tau = res.tau + rng.normal(scale=1e-4, size=res.tau.shape)
    theta = np.concatenate((true.inertial_parameters(), [0.03, 0.03, 0.0, 0.0]))
    return nominal, true, ex, res.t, q, tau, theta


def test_the_excitation_rests_at_both_ends_and_keeps_its_bounds(log):
    nominal, _, ex, *_ = log
    q, qd, qdd = ex.joint_motion(np.array([0.0, ex.duration]))
    np.testing.assert_allclose(q[0], q[1], atol=1e-12)
    np.testing.assert_allclose(q[0], ex.q_start, atol=1e-12)
    assert np.abs(qd).max() < 1e-12 and np.abs(qdd).max() < 1e-9
    worst = ex.check()
    assert worst["worst_margin"] >= 0.12 and worst["worst_velocity"] <= 2.0
    assert worst["worst_velocity"] > 0.1  # it moves
    # the task-space view is the joint motion's forward kinematics
    X = ex.position(1.0)
    q1 = ex.joint_motion(1.0)[0][0]
    np.testing.assert_allclose(nominal.inverse_kinematics(X), q1, atol=1e-9)


@pytest.mark.parametrize("method", ["ols", "wls", "physical"])
def test_identification_finds_the_true_base_parameters(log, method):
    nominal, true, _, t, q, tau, theta = log
    idn = ident.identify(nominal, t, q, tau, method=method, cutoff=5.0)
    beta_true = idn.base.to_base(theta)
    well = idn.relative_std < 5.0  # the well-excited parameters
    assert well.sum() >= 6
    err = np.abs(idn.estimate - beta_true)
    assert (err[well] <= 4 * idn.std[well] + 0.01 * np.abs(beta_true[well])).all(), list(
        zip(idn.names, idn.estimate, beta_true, idn.std)
    )
    assert idn.residual_rms.max() < 0.01 and idn.condition < 1e4
    assert "| base parameter |" in idn.table()
    # what the nominal model gets wrong, the identified one predicts
    from planar_pm.ident.identify import prepare

    s = prepare(t, q, tau, 2, cutoff=5.0)
    pred = idn.predict(s.q_a, s.qd_a, s.qdd_a)
    assert np.sqrt(((pred - s.tau_a) ** 2).mean()) < 0.01


def test_the_physical_estimate_is_a_robot_close_to_the_true_one(log):
    nominal, true, _, t, q, tau, theta = log
    idn = ident.identify(nominal, t, q, tau, method="physical", cutoff=5.0)
    for i in range(nominal.model.njoints - 1):
        J = ident.pseudo_inertia(idn.standard[10 * i : 10 * i + 10])
        assert np.linalg.eigvalsh(J).min() >= -1e-9
    robot = idn.robot()
    assert isinstance(robot, pp.ParallelRobot) and "identified" in robot.name
    X = np.array(nominal.defaults.start)
    qa = nominal.inverse_kinematics(X)
    qd, qdd = np.array([0.3, -0.2]), np.array([1.0, 0.5])
    tau_true = true.inverse_dynamics(qa, qd, qdd, guess=X)
    tau_id = robot.inverse_dynamics(qa, qd, qdd, guess=X)
    tau_nom = nominal.inverse_dynamics(qa, qd, qdd, guess=X)
    assert np.abs(tau_id - tau_true).max() < 0.2 * np.abs(tau_nom - tau_true).max()
    # a plant and a controller take it
    res = pp.simulate(pp.Plant(robot), pp.CTC(robot), pp.Hold(tuple(X)), 0.05)
    assert res.status == "completed"


def test_bad_logs_are_clear(log):
    nominal, _, _, t, q, tau, _ = log
    with pytest.raises(pp.InvalidInputError, match="increase"):
        ident.identify(nominal, t[::-1], q, tau)
    with pytest.raises(pp.InvalidInputError, match="rows"):
        ident.identify(nominal, t, q[:-5], tau)
    with pytest.raises(pp.InvalidInputError, match="finite"):
        ident.identify(nominal, t, np.where(q > 1.0, np.nan, q), tau)
    with pytest.raises(pp.InvalidParametersError, match="method"):
        ident.identify(nominal, t, q, tau, method="magic")
    with pytest.raises(pp.InvalidInputError, match="too short"):
        ident.identify(nominal, t[:60], q[:60], tau[:60], cutoff=1.0)


def test_a_log_with_jittered_times_gives_the_same_estimates(log):
    """Timestamps need not be uniform: the log is resampled (positions by splines, the held
    efforts averaged over each period) before filtering."""
    nominal, true, _, t, q, tau, theta = log
    ref = ident.identify(nominal, t, q, tau, cutoff=5.0)
    keep = np.sort(np.random.default_rng(2).choice(len(t), size=len(t) * 3 // 4, replace=False))
    keep[0], keep[-1] = 0, len(t) - 1
    # the held effort of a dropped sample is the one before it: tau_k over [t_k, t_k+1)
    jit = ident.identify(nominal, t[keep], q[keep], tau[keep], cutoff=5.0)
    well = ref.relative_std < 5.0
    assert np.abs(jit.estimate - ref.estimate)[well].max() <= 3 * ref.std[well].max()


def test_measured_quantises_encoders_and_adds_seeded_noise():
    r = pp.load_robot("3-RPR")  # prismatic actuators: 1 um steps
    q = np.full((200, 3), 0.3 + 1.234e-7)
    tau = np.tile([1.0, -2.0, 0.5], (200, 1))
    Q, T = ident.measured(r, q, tau, noise=0.01, seed=4)
    np.testing.assert_allclose(Q, np.round(q / 1e-6) * 1e-6)
    assert 0.005 < np.std(T[:, 1] + 2.0) / 2.0 < 0.015
    Q2, T2 = ident.measured(r, q, tau, noise=0.01, seed=4)
    np.testing.assert_array_equal(T, T2)
    rev = pp.load_robot("five-bar")
    Qr, _ = ident.measured(rev, np.full((3, 2), 0.1), np.ones((3, 2)), noise=0.0)
    step = 2 * np.pi / 2**16
    np.testing.assert_allclose(Qr / step, np.round(Qr / step), atol=1e-9)


def test_a_configuration_runs_ctc_on_the_plants_identified_model():
    """``model.identified = true``: an identification experiment on the plant first (cached
    per plant), and the controller gets the identified model."""
    from planar_pm.app import config, experiments

    settings = {
        "robot": "five-bar",
        "preset": "demo",
        "controller": "ctc",
        "duration": 1.0,
        "plant.payload_mass": 0.3,
        "plant.mass_scale": 1.2,
    }
    runs = {}
    for flag in (False, True):
        p, name = config.build({**settings, "model.identified": flag})
        assert p.identify_model is flag
        runs[flag] = experiments.run(p, [name])["ctc"]
        assert runs[flag].status == "completed"
    late = runs[True].t > 0.5
    err = {f: np.sqrt((r.X_error[late] ** 2).mean()) for f, r in runs.items()}
    assert err[True] < 0.05 * err[False]  # the payload is in the identified model
    assert "identified" in runs[True].meta["controller_robot"]["name"]
    # the plant's identification is cached: the same plant again costs nothing
    plant = pp.Plant(
        pp.load_robot(
            "five-bar", params=pp.load_robot("five-bar").params.with_scaled_masses(1.2)
        ).with_payload(0.3),
        friction=p.friction,
    )
    a = ident.identify_plant(pp.load_robot("five-bar"), plant)
    assert ident.identify_plant(pp.load_robot("five-bar"), plant) is a
