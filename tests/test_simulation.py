"""simulate and SimResult: the loop, the record, saving, and every failure path."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp

X0 = np.array([0.528, 0.368, np.pi / 2])


@pytest.fixture
def plant(robot):
    return pp.Plant(robot)


def test_open_loop_run_and_record(plant):
    res = pp.simulate(plant, pp.OpenLoop((0.1, 0.0, -0.1)), None, 0.5, X0=X0)
    assert res.status == "completed" and len(res) == 501
    np.testing.assert_allclose(res.t[[0, -1]], [0.0, 0.5])
    np.testing.assert_array_equal(res.tau[0], [0.1, 0.0, -0.1])
    assert np.isnan(res.q_ref).all()
    assert res.residual.max() <= 1e-9
    np.testing.assert_allclose(res.X[0], X0, atol=1e-14)
    assert res.meta["controller"] == "open_loop" and res.meta["sim_dt"] == 1e-3


def test_zero_order_hold_with_substeps(robot):
    """sim_dt = dt / 4 gives the same trajectory as four plant steps by hand."""
    calls = []

    class Ramp(pp.Controller):
        name = "ramp"

        def step(self, t, q_a, qd_a, ref):
            calls.append(t)
            return np.array([t, 0.0, -t])

    res = pp.simulate(pp.Plant(robot), Ramp(dt=2e-3), None, 0.01, X0=X0, sim_dt=5e-4)
    np.testing.assert_allclose(calls, np.arange(6) * 2e-3)
    by_hand = pp.Plant(robot)
    by_hand.reset(X0)
    for t in np.arange(5) * 2e-3:
        for _ in range(4):
            by_hand.step([t, 0.0, -t], 5e-4)
    np.testing.assert_allclose(res.q_a[-1], by_hand.measure()[0], atol=1e-15)


def test_errors_and_sync_errors(robot, plant):
    res = pp.simulate(plant, pp.CTC(robot), pp.Circle.paper(), 0.2)
    np.testing.assert_allclose(res.e, res.q_ref - res.q_a)
    e = res.e
    np.testing.assert_allclose(res.sync[:, 0], e[:, 0] - e[:, 1])
    np.testing.assert_allclose(res.sync[:, 2], e[:, 2] - e[:, 0])
    np.testing.assert_allclose(res.X_ref[0], pp.Circle.paper().position(0.0))
    assert "e" in res.signals and res.signals["e"].shape == (len(res), 3)


def test_save_and_load_round_trip(tmp_path, robot, plant):
    res = pp.simulate(plant, pp.ASCTC(robot), pp.Circle.paper(), 0.05)
    path = res.save(tmp_path / "sub" / "run.npz")
    back = pp.SimResult.load(path)
    for name in ("t", "q_a", "X", "tau", "q_ref", "residual"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    np.testing.assert_array_equal(back.signals["weights"], res.signals["weights"])
    assert back.meta == res.meta and back.status == "completed"
    assert not list(tmp_path.glob("sub/.*"))  # no temporary file left


def test_load_rejects_bad_files(tmp_path, robot, plant):
    with pytest.raises(pp.ResultFileError, match="no such file"):
        pp.SimResult.load(tmp_path / "absent.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file at all")
    with pytest.raises(pp.ResultFileError, match="junk.npz: not a planar_pm SimResult .unreadable"):
        pp.SimResult.load(junk)
    path = pp.simulate(plant, pp.OpenLoop(), None, 0.05, X0=X0).save(tmp_path / "ok.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:300])
    with pytest.raises(pp.ResultFileError, match="unreadable"):
        pp.SimResult.load(truncated)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(pp.ResultFileError, match="no header"):
        pp.SimResult.load(other)


def test_divergence_keeps_the_partial_result(robot, plant):
    class Bad(pp.Controller):
        def step(self, t, q_a, qd_a, ref):
            return np.array([np.nan, 0, 0]) if t >= 0.01 else np.zeros(3)

    with pytest.raises(
        pp.SimulationError,
        match=r"stopped at t = 0.01 s: controller returned .* expected 3 finite efforts",
    ) as info:
        pp.simulate(plant, Bad(), None, 1.0, X0=X0)
    res = info.value.result
    assert isinstance(res, pp.SimResult) and res.status == "failed"
    assert len(res) == 10 and np.isfinite(res.q_a).all()

    class Short(pp.Controller):
        def step(self, t, q_a, qd_a, ref):
            return np.zeros(2)

    with pytest.raises(pp.SimulationError, match=r"expected 3 finite efforts, shape \(3,\)"):
        pp.simulate(plant, Short(), None, 0.1, X0=X0)


def test_plant_coming_apart_is_reported(robot):
    plant = pp.Plant(robot, project_tol=np.inf, residual_tol=1e-16)
    with pytest.raises(pp.SimulationError, match="loop-closure residual") as info:
        pp.simulate(plant, pp.OpenLoop((1.0, -1.0, 1.0)), None, 1.0, X0=X0)
    assert info.value.result.status == "failed"


def test_ctrl_c_returns_what_was_computed(robot, plant):
    class Interrupt(pp.Controller):
        def step(self, t, q_a, qd_a, ref):
            if t >= 0.02:
                raise KeyboardInterrupt
            return np.zeros(3)

    res = pp.simulate(plant, Interrupt(), None, 1.0, X0=X0)
    assert res.status == "interrupted" and len(res) == 20
    assert "interrupted at t = 0.02 s" in res.message


def test_bad_arguments(robot, plant):
    with pytest.raises(pp.InvalidParametersError, match="sim_dt"):
        pp.simulate(plant, pp.OpenLoop(), None, 0.1, X0=X0, sim_dt=3e-4)
    with pytest.raises(pp.InvalidParametersError, match="duration"):
        pp.simulate(plant, pp.OpenLoop(), None, -1.0, X0=X0)
    with pytest.raises(pp.InvalidParametersError, match="give an initial pose"):
        pp.simulate(plant, pp.OpenLoop(), None, 0.1)
    with pytest.raises(pp.ReferencePathError, match="leg 2"):
        pp.simulate(plant, pp.CTC(robot), pp.Line((0.5, 0.3, 0.0), (2.0, 0.3, 0.0), 2.0), 3.0)
    with pytest.raises(pp.InvalidParametersError, match="sampling period"):
        pp.OpenLoop(dt=0.0)


def test_a_tracking_controller_without_a_reference_is_refused_before_the_run():
    """CTC with ``reference=None``: an InvalidInputError at once, not a failed run at t = 0."""
    robot = pp.RRR3Robot.paper()
    plant = pp.Plant(robot)
    X0 = pp.Circle.paper().position(0.0)
    with pytest.raises(pp.InvalidInputError, match="ctc tracks a reference: give a trajectory"):
        pp.simulate(plant, pp.CTC(robot), None, duration=0.01, X0=X0)
    run = pp.simulate(plant, pp.OpenLoop(), None, duration=0.01, X0=X0)  # open loop needs none
    assert run.status == "completed" and len(run.t) == 11
