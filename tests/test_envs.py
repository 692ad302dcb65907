"""The Gymnasium environments (planar_pm.envs): spaces, rewards, episodes, the vector env."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import planar_pm as pp  # noqa: E402
import planar_pm.envs as E  # noqa: E402
from planar_pm.app.experiments import metrics  # noqa: E402
from planar_pm.core import compiled  # noqa: E402

KINDS = list(E.ENV_IDS)
LIMIT = 20.0


@pytest.mark.parametrize("env_id", list(E.ENV_IDS.values()))
def test_check_env_passes_for_every_registered_environment(env_id):
    """gymnasium's own checker on each registered id (its warning on unbounded Boxes aside)."""
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, render_mode="rgb_array", duration=0.05)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Box observation space m.*infinity.*")
        check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something is drawn


def _ctc_episode(env, robot):
    """Drive ``env`` with the library's CTC (its torque as the normalised action)."""
    obs, _ = env.reset(seed=0)
    ctl = pp.CTC(robot)
    ctl.reset()
    ctl.initialize(env.unwrapped.plant.q.copy())
    lay, tb = env.unwrapped.layout, env.unwrapped.reference
    k, total, done = 0, 0.0, False
    while not done:
        tau = ctl.step(k * env.unwrapped.task.dt, obs[lay["q_a"]], obs[lay["qd_a"]], tb.sample(k))
        obs, r, term, trunc, info = env.step(tau / LIMIT)
        total += r
        k += 1
        done = term or trunc
    assert not term and trunc and k == env.unwrapped.task.n
    return env.unwrapped.result("CTC"), total


@pytest.mark.parametrize("kind", KINDS)
def test_a_ctc_episode_through_the_environment_reproduces_simulate(kind):
    """Same plant, reference, start and controller: the same run and metrics as simulate."""
    env = E.TrackingEnv(kind, duration=0.3, torque_limit=LIMIT)
    robot = env.unwrapped.robot
    res, total = _ctc_episode(env, robot)
    d = robot.defaults
    sim = pp.simulate(
        pp.Plant(robot, friction=pp.Friction(*d.friction)), pp.CTC(robot), d.demo, 0.3
    )
    assert res.t.shape == sim.t.shape
    assert np.abs(res.tau[:-1] - sim.tau[:-1]).max() <= 1e-12 * LIMIT
    for name in ("q_a", "qd_a", "X"):
        np.testing.assert_allclose(getattr(res, name), getattr(sim, name), rtol=0, atol=1e-11)
    m_env, m_sim = metrics(res), metrics(sim)
    for field in ("joint_rms", "joint_max", "xy_rms", "xy_max", "sync_rms"):
        np.testing.assert_allclose(getattr(m_env, field), getattr(m_sim, field), rtol=1e-9)
    if kind != "five-bar":
        assert m_env.phi_rms == pytest.approx(m_sim.phi_rms, rel=1e-9)
    # the return is the reward's sum: recomputed from the record (RewardWeights)
    w = E.RewardWeights()
    e = (res.q_ref - res.q_a)[1:] / w.scale
    u = res.tau[:-1] / LIMIT
    expect = -1e-3 * (w.tracking * (e**2).sum() + w.effort * (u**2).sum())
    assert total == pytest.approx(expect, rel=1e-9)
    # the record is a SimResult like simulate's: it saves and loads
    assert res.robot().kind == robot.kind


def _pair(n, **kw):
    ven = E.TrackingVectorEnv(n, "3-RRR", threads=2, **kw)
    singles = [E.TrackingEnv("3-RRR", record=False, **kw) for _ in range(n)]
    return ven, singles


def test_the_vector_environment_equals_n_single_ones_across_resets():
    """Model error, random starts and autoreset: every env's numbers equal a single env's."""
    n = 4
    kw = dict(duration=0.04, torque_limit=LIMIT, model_error=0.2, start_noise=0.01)
    ven, singles = _pair(n, **kw)
    obs, _ = ven.reset(seed=11)
    single = np.array([e.reset(seed=11 + i)[0] for i, e in enumerate(singles)])
    np.testing.assert_array_equal(obs, single)
    masses = {round(p.robot.inertial_parameters()[0], 12) for p in ven.plants}
    assert len(masses) == n  # each env its own model error
    rng = np.random.default_rng(3)
    ended = np.zeros(n, dtype=bool)
    resets = 0
    for _ in range(100):  # 40 periods an episode: two resets each
        a = rng.uniform(-0.5, 0.5, (n, 3))
        o, r, te, tr, info = ven.step(a)
        for i, env in enumerate(singles):
            if ended[i]:
                oi, ri, tei, tri = env.reset()[0], 0.0, False, False
                resets += 1
            else:
                oi, ri, tei, tri, _ = env.step(a[i])
            np.testing.assert_array_equal(o[i], oi)
            assert r[i] == ri and te[i] == tei and tr[i] == tri
        ended = te | tr
    assert resets >= 2 * n
    assert set(info) >= {"t", "_t", "margin", "residual"}


def test_the_vector_environment_without_the_compiled_step_agrees():
    """A Python disturbance takes the plants off the compiled step: the same run, to rounding."""

    def zero(t):
        return np.zeros(3)

    kw = dict(duration=0.05, torque_limit=LIMIT, plant_options={"engine": "planar"})
    fast = E.TrackingVectorEnv(2, "3-RRR", **kw)
    slow = E.TrackingVectorEnv(2, "3-RRR", disturbance=zero, **kw)
    fast.reset(seed=0)
    slow.reset(seed=0)
    if compiled.BACKEND == "compiled":
        assert all(p._fast_stepper() is not None for p in fast.plants)
    assert all(p._fast_stepper() is None for p in slow.plants)
    a = np.full((2, 3), 0.2)
    for _ in range(50):
        of, rf, *_ = fast.step(a)
        os_, rs, *_ = slow.step(a)
        np.testing.assert_allclose(of, os_, rtol=0, atol=1e-10)
        np.testing.assert_allclose(rf, rs, rtol=1e-9, atol=1e-15)


def test_an_episode_terminates_at_the_singularity_margin_with_the_penalty():
    """Full effort one way drives the five-bar into a singularity: terminated, penalised."""
    env = E.TrackingEnv("five-bar", duration=1.0)
    _, info = env.reset(seed=0)
    assert info["margin"] > env.unwrapped.task.margin  # known at the start already
    bound = env.unwrapped.task.margin * (1 + 1e-6)
    for _ in range(1000):
        obs, r, term, trunc, info = env.step(np.ones(2))
        if term or trunc:
            break
        # the screen's (guide): exact up to the bound, the bound above it
        m = env.unwrapped.robot.singularity_margins(env.unwrapped.plant.q)
        exact = min(m.parallel, m.serial)
        assert info["margin"] == bound or abs(info["margin"] - exact) < 1e-12, (info, exact)
        assert info["margin"] <= exact + 1e-12
    assert term and not trunc and info["k"] < 1000
    assert "singularity margin" in info["termination"]
    assert info["margin"] < env.unwrapped.task.margin
    assert r <= -E.RewardWeights().termination
    assert env.unwrapped.result().status == "failed"
    with pytest.raises(pp.SimulationError, match="reset"):
        env.step(np.zeros(2))


def test_an_episode_terminates_where_a_joint_leaves_its_urdf_range():
    """The 3-RPR's sliders stop at 0.2 and 1 m in the URDF (and in MuJoCo): so do episodes."""
    env = E.TrackingEnv("3-RPR", duration=1.0, torque_limit=200.0)
    env.reset(seed=0)
    for _ in range(1000):
        obs, r, term, trunc, info = env.step(np.array([-1.0, 0.0, 0.0]))
        if term or trunc:
            break
    assert term and "leg1_slider" in info["termination"] and "range [0.2, 1]" in info["termination"]


def test_a_margin_the_start_does_not_clear_is_refused():
    """Every episode would end at once: refused when the environment is made."""
    with pytest.raises(pp.InvalidParametersError, match="margin"):
        E.TrackingEnv("3-RRR", duration=0.1, margin=0.99)


def test_the_default_torque_limit_fits_the_reference():
    """Three times the largest effort the reference needs (inverse dynamics plus friction)."""
    env = E.TrackingEnv("3-RRR", duration=1.0)
    task = env.unwrapped.task
    robot = task.robot
    tb = task.table
    rows = np.arange(0, 1001, 10)  # every tenth period (EFFORT_STRIDE)
    Q = np.array([robot.full_configuration(tb.q[k], q_guess=task.q0) for k in rows])
    tau = robot.inverse_dynamics_batch(Q, tb.qd[rows], tb.qdd[rows])
    need = np.abs(tau + np.vstack([task.friction.torque(r) for r in tb.qd[rows]])).max(axis=0)
    expect = np.maximum(3.0 * need, 0.3 * need.max())
    np.testing.assert_allclose(task.torque_limit, expect, rtol=1e-9)
    urdf = E.TrackingEnv("3-RRR", duration=0.1, torque_limit="urdf").unwrapped.task
    np.testing.assert_array_equal(urdf.torque_limit, robot.model.effortLimit[robot.active_index])


def test_an_episode_truncates_at_its_duration():
    """Ten periods of 1 ms: truncated at the tenth."""
    env = E.TrackingEnv("five-bar", duration=0.01)
    env.reset(seed=1)
    flags = [env.step(np.zeros(2))[2:4] for _ in range(10)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    assert env.unwrapped.result().t[-1] == pytest.approx(0.01)


def test_observation_layout_and_reference_ahead():
    """The observation's slices hold what their names say; the reference ahead is clamped."""
    env = E.TrackingEnv("3-RPR", duration=0.02, lookahead=(0, 5, 50))
    obs, _ = env.reset(seed=0)
    lay, tb = env.layout, env.reference
    q_a, qd_a = env.plant.measure()
    np.testing.assert_array_equal(obs[lay["q_a"]], q_a)
    np.testing.assert_array_equal(obs[lay["e"]], tb.q[0] - q_a)
    np.testing.assert_array_equal(obs[lay["q_ref[+5]"]], tb.q[5])
    np.testing.assert_array_equal(obs[lay["qd_ref[+50]"]], tb.qd[-1])  # past the end
    assert env.observation_space.shape == (10 * 3,)


def test_start_noise_and_model_error_follow_the_seed():
    """The same seed, the same start and plant; another seed, others."""
    kw = dict(duration=0.01, start_noise=(0.01, 0.01, 0.02), model_error=0.3)
    a, b = E.TrackingEnv("3-RRR", **kw), E.TrackingEnv("3-RRR", **kw)
    oa, _ = a.reset(seed=7)
    ob, _ = b.reset(seed=7)
    np.testing.assert_array_equal(oa, ob)
    np.testing.assert_array_equal(
        a.plant.robot.inertial_parameters(), b.plant.robot.inertial_parameters()
    )
    oc, _ = b.reset(seed=8)
    assert np.abs(oa - oc).max() > 1e-4
    theta0 = a.robot.inertial_parameters().reshape(-1, 10)
    ratio = b.plant.robot.inertial_parameters().reshape(-1, 10)[:, 0] / np.where(
        theta0[:, 0] > 0, theta0[:, 0], 1.0
    )
    massive = theta0[:, 0] > 0
    assert np.all(np.abs(ratio[massive] - 1.0) <= 0.3) and np.any(ratio[massive] != 1.0)


def test_gymnasium_make_vec_builds_the_compiled_vector_environment():
    """The registered vector entry point: gymnasium.make_vec(..., "vector_entry_point")."""
    ven = gym.make_vec(
        E.ENV_IDS["3-RRR"], num_envs=3, vectorization_mode="vector_entry_point", duration=0.01
    )
    assert isinstance(ven, E.TrackingVectorEnv)
    one = gym.make("planar_pm.envs:" + E.ENV_IDS["five-bar"], duration=0.01)  # the module form
    assert isinstance(one.unwrapped, E.TrackingEnv) and one.unwrapped.robot.kind == "five-bar"
    obs, _ = ven.reset(seed=0)
    assert obs.shape == (3, 30) and ven.action_space.shape == (3, 3)
    frames = E.TrackingVectorEnv(2, "five-bar", render_mode="rgb_array", duration=0.01)
    frames.reset(seed=0)
    assert len(frames.render()) == 2


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: E.TrackingEnv(object()), "robot"),
        (lambda: E.TrackingEnv("3-RRR", torque_limit=-1.0), "torque_limit"),
        (lambda: E.TrackingEnv("3-RRR", model_error=1.5), "model_error"),
        (lambda: E.TrackingEnv("3-RRR", lookahead=(-1,)), "lookahead"),
        (lambda: E.TrackingEnv("3-RRR", render_mode="human"), "render_mode"),
        (lambda: E.TrackingEnv("3-RRR", friction="paper"), "friction"),
        (lambda: E.TrackingEnv("3-RRR", plant_options={"friction": None}), "plant_options"),
        (lambda: E.TrackingEnv("3-RRR", sim_dt=3e-4), "sim_dt"),
        (lambda: E.TrackingVectorEnv(0), "num_envs"),
        (lambda: E.TrackingVectorEnv(2, threads=-1), "threads"),
        (lambda: E.TrackingEnv("3-RRR", foo=1), "unknown environment option 'foo'"),
        (lambda: E.TrackingEnv("3-RRR", plant_options={"foo": 1}), "unknown Plant option"),
        (lambda: E.TrackingEnv("3-RRR", lookahead=(1, 1)), "lookahead"),
        (lambda: E.TrackingEnv("3-RRR", lookahead=(1.5,)), "lookahead"),
        (lambda: E.TrackingEnv("3-RRR", start_noise=(0.1, 0.1)), "start_noise"),
        (lambda: E.TrackingEnv("3-RRR", record="yes"), "record"),
        (lambda: E.RewardWeights(scale=0.0), "scale"),
    ],
)
def test_bad_arguments_raise_the_library_errors(make, match):
    """Each bad argument: a planar_pm error naming it."""
    with pytest.raises(pp.PlanarPMError, match=match):
        make()


def test_bad_actions_and_calls_out_of_order_raise():
    """Wrong shapes, NaN, a step before reset: the library's errors; nothing is stepped."""
    env = E.TrackingEnv("3-RRR", duration=0.01)
    with pytest.raises(pp.SimulationError):
        env.step(np.zeros(3))
    env.reset(seed=0)
    q = env.plant.q.copy()
    for bad in (np.zeros(2), [np.nan, 0.0, 0.0], "x", np.zeros((1, 3)), np.zeros((3, 1))):
        with pytest.raises(pp.InvalidInputError, match="action"):
            env.step(bad)
    np.testing.assert_array_equal(env.plant.q, q)
    with pytest.raises(pp.InvalidInputError, match="options"):
        env.reset(options={"x": 1})
    ven = E.TrackingVectorEnv(2, "3-RRR", duration=0.01)
    with pytest.raises(pp.SimulationError):
        ven.step(np.zeros((2, 3)))
    ven.reset(seed=0)
    for bad in (np.zeros(3), np.zeros(6)):
        with pytest.raises(pp.InvalidInputError, match="action"):
            ven.step(bad)
    with pytest.raises(pp.InvalidInputError, match="seed"):
        ven.reset(seed=[1])
    with pytest.raises(pp.InvalidInputError, match="reset"):
        E.TrackingEnv("3-RRR", duration=0.01).result()
    with pytest.raises(pp.InvalidParametersError, match="start_noise"):
        E.TrackingEnv("3-RRR", duration=0.01, start_noise=10.0).reset(seed=0)
    record_free = E.TrackingEnv("3-RRR", duration=0.01, record=False)
    record_free.reset(seed=0)
    with pytest.raises(pp.InvalidInputError, match="record"):
        record_free.result()


def test_a_single_lookahead_and_the_vector_envs_records():
    """``lookahead=10`` is one period ahead; the vector env's layout, reference and records."""
    env = E.TrackingEnv("3-RRR", duration=0.01, lookahead=10)
    assert list(env.layout) == ["q_a", "qd_a", "e", "ed", "q_ref[+10]", "qd_ref[+10]"]
    assert env.metadata["render_fps"] == 1000  # a frame per 1 ms step plays in real time
    ven = E.TrackingVectorEnv(2, "3-RRR", duration=0.01, record=True, lookahead=10)
    assert ven.layout == env.layout and ven.reference is ven.task.table
    ven.reset(seed=0)
    for _ in range(5):
        ven.step(np.zeros((2, 3)))
    res = ven.result(1)
    assert len(res) == 6 and np.array_equal(ven.periods, [5, 5])
    with pytest.raises(pp.InvalidInputError, match="env index"):
        ven.result(2)


@pytest.mark.skipif(compiled.BACKEND != "compiled", reason="the compiled core is not built")
def test_step_plants_checks_its_arguments():
    """One row per plant, each plant once: else the compiled call refuses, nothing stepped."""
    ven = E.TrackingVectorEnv(2, "3-RRR", duration=0.01)
    ven.reset(seed=0)
    st = [p._fast_stepper() for p in ven.plants]
    Q = np.array([p.q for p in ven.plants])
    V = np.array([p.v for p in ven.plants])
    q0 = Q.copy()
    for steppers, tau in (([st[0], st[0]], np.zeros((2, 3))), (st, np.zeros((1, 3)))):
        with pytest.raises(ValueError, match="step_plants"):
            compiled.step_plants(steppers, Q, V, tau, np.zeros(2), 1e-3, 1, (1e-11, 1e-6), 1)
    np.testing.assert_array_equal(Q, q0)
    out = compiled.step_plants(st, Q, V, np.zeros((2, 3)), np.zeros(2), 1e-3, 1, (1e-11, 1e-6), 2)
    assert list(out[0]) == [0, 0] and np.all(out[4] > 0)  # stepped, margins on both plants
