"""LQR on the exact linear model: its gains, regulation, scheduled tracking, configs and studies."""

from __future__ import annotations

import json

import numpy as np
import pytest

import planar_pm as pp
from planar_pm import study as st
from planar_pm.app import config, experiments

control = pytest.importorskip("control")


@pytest.fixture(scope="module")
def five_bar():
    return pp.load_robot("five-bar")


def test_default_weights_give_ctc_gains_on_the_double_integrator():
    """The 3-RRR lies in a horizontal plane: at rest its linear model is M_a qdd = tau,
    and the default weights make continuous LQR's gain exactly M_a [Kp, Kv]."""
    r = pp.load_robot("3-RRR")
    X = r.home_pose
    c = pp.LQR(r, pose=X, discrete=False)
    n = r.n_active
    A = c.model.A
    assert np.abs(A[n:]).max() < 1e-12  # no stiffness, no damping at rest
    Ma = np.linalg.inv(c.model.B[n:])
    d = r.defaults
    np.testing.assert_allclose(c.K[:, :n], d.Kp * Ma, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(c.K[:, n:], d.Kv * Ma, rtol=1e-8, atol=1e-10)
    # the discrete gain of the 1 ms zero-order hold is close to it, not equal
    k = pp.LQR(r, pose=X).K
    assert 0 < np.abs(k - c.K).max() < 0.05 * np.abs(c.K).max()


def test_the_gain_is_python_controls_on_the_robots_linear_model(five_bar):
    X = five_bar.home_pose
    c = pp.LQR(five_bar, pose=X, Q=[100.0, 100.0, 1.0, 1.0], R=0.5)
    qa = five_bar.inverse_kinematics(X)
    tau = five_bar.inverse_dynamics(qa, np.zeros(2), np.zeros(2))
    lm = five_bar.linearize(qa, np.zeros(2), tau, dt=1e-3)
    K, _, _ = control.dlqr(lm.A, lm.B, np.diag([100.0, 100.0, 1.0, 1.0]), 0.5 * np.eye(2))
    np.testing.assert_allclose(c.K, K, rtol=1e-10)
    # the closed loop of the sampled model is stable, its poles inside the unit circle
    assert np.abs(np.linalg.eigvals(lm.A - lm.B @ c.K)).max() < 1.0


def test_regulation_against_a_step_holds_the_pose_where_the_linear_model_says(five_bar):
    """Gravity, friction's viscous part and a step disturbance: the final offset is the
    linear model's steady state, (A - B K)^-1 B d (the plant subtracts d_a, a load), to
    the nonlinearity's few per cent."""
    X = five_bar.home_pose
    fr = pp.Friction(0.0, 0.02, 0.0)
    d = np.array([0.02, -0.01])
    c = pp.LQR(five_bar, pose=X, friction=fr)
    plant = pp.Plant(five_bar, friction=fr, disturbance=pp.StepDisturbance(0.1, tuple(d)))
    res = pp.simulate(plant, c, None, 2.0, X0=X)
    assert res.status == "completed"
    qa0 = five_bar.inverse_kinematics(X)
    tau0 = five_bar.inverse_dynamics(qa0, np.zeros(2), np.zeros(2))
    lm = five_bar.linearize(qa0, np.zeros(2), tau0, friction=fr)
    x_ss = np.linalg.solve(lm.A - lm.B @ c.K, lm.B @ d)
    offset = np.concatenate((res.q_a[-1] - qa0, res.qd_a[-1]))
    assert np.linalg.norm(x_ss[:2]) > 1e-3  # a real offset, not zero
    np.testing.assert_allclose(offset[:2], x_ss[:2], rtol=0.03)
    assert np.abs(offset[2:]).max() < 1e-3  # settling (rad/s, against 1e-1 at the step)
    # the record says what ran
    s = res.meta["controller_settings"]
    assert s["mode"] == "regulation" and s["pose"] == pytest.approx(list(X))
    json.dumps(s)


def test_tracking_schedules_gains_along_the_path_like_ctc():
    r = pp.load_robot("3-RRR")
    traj = pp.Circle.paper()
    runs = {}
    for name, ctl in (
        ("every", pp.LQR(r, schedule=0.0)),
        ("10ms", pp.LQR(r, schedule=0.01)),
        ("ctc", pp.CTC(r)),
    ):
        runs[name] = pp.simulate(pp.Plant(r, friction=pp.Friction.none()), ctl, traj, 0.3)
        assert runs[name].status == "completed"
    # the plant starts at rest on a moving reference: the error is the start's transient
    err = {k: np.sqrt((v.e**2).mean()) for k, v in runs.items()}
    # the exact model's feedforward and a matched bandwidth track like CTC (here 1.2 %)
    assert err["every"] == pytest.approx(err["ctc"], rel=0.05)
    assert err["every"] != err["ctc"]
    assert err["10ms"] == pytest.approx(err["every"], rel=1e-3)


def test_the_schedule_really_updates_the_gain():
    r = pp.load_robot("3-RRR")
    c = pp.LQR(r, schedule=0.05)
    pp.simulate(pp.Plant(r), c, pp.Circle.paper(), 0.04)
    k_early = c.K.copy()
    pp.simulate(pp.Plant(r), c, pp.Circle.paper(), 0.12)  # a second knot at 0.05, 0.10
    assert c._knot == 2 and not np.allclose(c.K, k_early, rtol=1e-6)


@pytest.mark.parametrize("kind", ["3-RRR", "five-bar"])
def test_the_warm_started_riccati_gains_are_dlqrs(kind, monkeypatch):
    """Every knot after the first: Newton-Kleinman from the previous knot gives dlqr's gain."""
    from planar_pm.control import lqr

    worst, calls = [0.0], []
    step = lqr.riccati_step

    def checked(A, B, Q, R, P0):
        out = step(A, B, Q, R, P0)
        assert out is not None  # a knot away is near enough: no fallback
        K, P, _ = control.dlqr(A, B, Q, R)
        worst[0] = max(worst[0], float(np.abs(out[0] - K).max() / np.abs(K).max()))
        assert np.abs(out[1] - P).max() <= 1e-10 * np.abs(P).max()
        calls.append(1)
        return out

    monkeypatch.setattr(lqr, "riccati_step", checked)
    r = pp.load_robot(kind)
    d = r.defaults
    res = pp.simulate(pp.Plant(r), pp.LQR(r), d.demo, 0.2, X0=d.start)
    assert res.status == "completed" and len(calls) == 20  # 21 knots (0..200 ms), the first dlqr
    assert worst[0] < 1e-10
    # the Stein solve is scipy's direct one
    from scipy.linalg import solve_discrete_lyapunov

    rng = np.random.default_rng(0)
    M = rng.normal(size=(6, 6))
    M /= 1.2 * np.abs(np.linalg.eigvals(M)).max()
    W = rng.normal(size=(6, 6))
    W = W @ W.T
    np.testing.assert_allclose(lqr._stein(M, W), solve_discrete_lyapunov(M.T, W), atol=1e-11)
    # a far-off start (another pose's solution) that does not stabilise: dlqr instead
    A = np.array([[2.0, 0.0], [0.0, 0.5]])
    B = np.array([[1.0], [0.0]])
    assert step(A, B, np.eye(2), np.eye(1), np.zeros((2, 2))) is None


def test_a_tracking_lqr_needs_a_reference_and_bad_weights_are_clear(five_bar):
    with pytest.raises(pp.InvalidInputError, match="tracks a reference"):
        pp.simulate(pp.Plant(five_bar), pp.LQR(five_bar), None, 0.1, X0=five_bar.home_pose)
    X = five_bar.home_pose
    for kwargs, pattern in (
        ({"Q": [1.0, 2.0]}, "4 numbers or a \\(4, 4\\)"),
        ({"Q": [[1.0, 2.0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}, "symmetric"),
        ({"Q": -1.0}, "positive semidefinite"),
        ({"R": 0.0}, "positive definite"),
        ({"R": "big"}, "not numeric"),
        ({"friction": {"sticky": 1.0}}, "sticky"),
        ({"friction": 0.3}, "Friction"),
        ({"schedule": -1.0}, "schedule"),
        ({"discrete": "yes"}, "True or False"),
        ({"pose": [1.0]}, "pose"),
    ):
        with pytest.raises(pp.PlanarPMError, match=pattern):
            pp.LQR(five_bar, **{"pose": X, **kwargs})


def test_lqr_in_a_configuration_file_and_a_study(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(
        'robot = "five-bar"\npreset = "demo"\ncontroller = "lqr"\nduration = 0.2\n'
        "[controller_params]\nQ = [400.0, 400.0, 1.0, 1.0]\nR = 1.0\nschedule = 0.02\n"
        "discrete = true\nfriction = {viscous = 0.01}\n"
    )
    p, name = config.build(config.load_toml(path))
    assert name == "lqr"
    res = experiments.run(p, [name])["lqr"]
    assert res.status == "completed"
    s = res.meta["controller_settings"]
    assert s["Q"][0][0] == 400.0 and s["schedule"] == 0.02 and s["friction"]["viscous"] == 0.01
    assert res.meta["controller_kwargs"]["Q"] == [400.0, 400.0, 1.0, 1.0]
    with pytest.raises(pp.ConfigError, match="controller_params.discrete"):
        config.check_value("controller_params.discrete", 1, "test")
    with pytest.raises(pp.ConfigError, match="controller_params.friction"):
        config.check_value("controller_params.friction", {"coulomb": "x"}, "test")
    # a study pairs LQR with CTC on the same samples
    study = st.Study.from_dict(
        {
            "name": "lqr-vs-ctc",
            "base": {"robot": "five-bar", "preset": "demo", "duration": 0.1},
            "design": {
                "controllers": ["ctc", "lqr"],
                "samples": 1,
                "seed": 3,
                "grid": {"controller_params.R": [0.5, 2.0]},
            },
        }
    )
    counts = st.run_study(study, tmp_path / "study")
    assert counts["failed"] == 0 and counts["run"] == 4
    rows = st.load_rows(tmp_path / "study")
    lqr = sorted((r for r in rows if r["controller"] == "lqr"), key=lambda r: r["grid_point"])
    assert len(lqr) == 2 and lqr[0]["energy"] != lqr[1]["energy"]


def test_the_paper_comparison_still_runs_the_paper_three():
    assert pp.control.PAPER_CONTROLLERS == ("ctc", "sctc", "asctc")
    assert list(pp.control.CONTROLLERS) == ["ctc", "sctc", "asctc", "lqr", "slotine_li"]
    assert experiments.run.__defaults__[0] == ("ctc", "sctc", "asctc")


def test_hold_is_a_still_reference():
    h = pp.Hold((0.1, 0.3))
    assert h.position(0.5).tolist() == [0.1, 0.3]
    assert h.velocity(np.array([0.0, 1.0])).shape == (2, 2)
    assert not h.acceleration(2.0).any()
    with pytest.raises(pp.InvalidParametersError):
        pp.Hold((0.1,))


def test_a_plant_as_a_nonlinear_io_system_linearises_to_the_robots_model(five_bar):
    """The plant's friction law per joint and its disturbance enter; python-control's own
    finite-difference linearisation agrees with the exact model to its step."""
    from planar_pm.control import iosys

    X = five_bar.home_pose
    q = five_bar.pose_configuration(X)
    qa = q[five_bar.active_index]
    tau0 = five_bar.inverse_dynamics(qa, np.zeros(2), np.zeros(2), q_guess=q)
    fr = pp.Friction(0.0, 0.3, 0.0)
    plant = pp.Plant(five_bar, friction=fr, disturbance=pp.ConstantDisturbance((0.01, 0.02)))
    sysnl = iosys.nonlinear_system(plant)
    x0 = np.concatenate((qa, np.zeros(2)))
    # at rest the disturbance is a load: tau0 + d holds the pose
    hold = tau0 + np.array([0.01, 0.02])
    np.testing.assert_allclose(sysnl._rhs(0.0, x0, hold), 0.0, atol=1e-9)
    fd = control.linearize(sysnl, x0, hold)
    lin = five_bar.linearize(qa, np.zeros(2), tau0, q_guess=q, friction=fr)
    assert np.abs(fd.A - lin.A).max() <= 1e-4 * np.abs(lin.A).max()
    assert np.abs(fd.B - lin.B).max() <= 1e-4 * np.abs(lin.B).max()
    with pytest.raises(pp.InvalidInputError, match="its own friction"):
        iosys.nonlinear_system(plant, friction=fr)
    with pytest.raises(pp.InvalidInputError, match="robot or plant"):
        iosys.nonlinear_system("five-bar")


def test_lqr_regulates_a_prismatic_robot():
    r = pp.load_robot("3-RPR")
    X = np.array(r.defaults.start)
    c = pp.LQR(r, pose=X, Q=[1e6] * 3 + [1e2] * 3, R=1.0)
    res = pp.simulate(pp.Plant(r), c, None, 0.5, X0=X + np.r_[0.002, -0.001, 0.01])
    assert res.status == "completed"
    err = np.abs(res.X - X).max(axis=1)
    assert err[0] > 1e-3 and err[-1] < 1e-3 * err[0]
