"""Optimal control with Crocoddyl in actuated coordinates: derivatives, solves, replay, tracking."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp

crocoddyl = pytest.importorskip("crocoddyl")
from planar_pm import ocp  # noqa: E402


@pytest.fixture(scope="module")
def rrr():
    return pp.load_robot("3-RRR")


@pytest.fixture(scope="module")
def move(rrr):
    X0 = rrr.home_pose
    X1 = X0 + np.array([0.04, 0.03, 0.1])
    return X0, X1, ocp.plan_motion(rrr, X0, X1, 0.5)


def _agree(dam, x, u):
    nd = crocoddyl.DifferentialActionModelNumDiff(dam, True)
    d1, d2 = dam.createData(), nd.createData()
    dam.calc(d1, x, u)
    dam.calcDiff(d1, x, u)
    nd.calc(d2, x, u)
    nd.calcDiff(d2, x, u)
    assert d1.cost == pytest.approx(d2.cost, rel=1e-12)
    np.testing.assert_allclose(d1.xout, d2.xout, rtol=1e-12, atol=1e-12)
    out = {}
    for k in ("Fx", "Fu", "Lx", "Lu"):
        a, b = getattr(d1, k), getattr(d2, k)
        out[k] = np.abs(a - b).max() / max(np.abs(a).max(), 1e-300)
    return out


@pytest.mark.parametrize("kind", ["3-RRR", "3-RPR", "five-bar"])
def test_calcdiff_agrees_with_crocoddyls_numdiff(kind):
    """Every cost term, friction inside its smoothing band, and an active margin barrier."""
    r = pp.load_robot(kind)
    n = r.n_active
    X = np.array(r.defaults.start)
    q = r.pose_configuration(X)
    qa = q[r.active_index]
    x = np.concatenate((qa, np.linspace(0.05, -0.05, n)))
    u = r.inverse_dynamics(qa, x[n:], np.zeros(n), q_guess=q) + 0.1
    m = pp.ParallelRobot.singularity_margins(r, q)
    costs = [
        ocp.TorqueCost(np.linspace(1.0, 2.0, n)),
        ocp.StateCost(np.zeros(2 * n), np.r_[np.ones(n), 2 * np.ones(n)]),
        ocp.TaskPoseCost(X + 0.01, 100.0),
        ocp.SingularityMarginCost(min(1.0, 1.5 * max(m.parallel, m.serial)), 10.0),
    ]
    dam = ocp.action_model(r, costs, friction=pp.Friction(0.1, 0.2, 0.5))
    err = _agree(dam, x, u)
    # NumDiff steps by sqrt(eps): its own error is about 1e-7 relative
    assert max(err.values()) < 1e-5, err
    # the barrier is on (its gradient enters Lx) and the terminal form has no control
    p = ocp.CostPoint(r, r.create_data(), q, x, u)
    assert costs[3].residual(p)[0].any()
    d = dam.createData()
    dam.calc(d, x)
    dam.calcDiff(d, x)
    assert np.isfinite(d.Lx).all()


def test_a_planned_move_converges_reaches_its_goal_and_saves_effort(rrr, move):
    X0, X1, plan = move
    assert plan.converged and plan.solver == "FDDP" and plan.integrator == "rk4"
    assert 1 <= plan.iterations < 20
    assert np.abs(plan.X[-1] - X1).max() < 1e-4
    assert np.abs(plan.qd_a[-1]).max() < 5e-3 and not plan.qd_a[0].any()
    # least effort: below the quintic path's RMS between the same poses
    ref = pp.JointReference(rrr, pp.Quintic(tuple(X0), tuple(X1), 0.5))
    tab = ref.tabulate(plan.t[:-1], check=True)
    tq = np.array(
        [
            rrr.inverse_dynamics(tab.q[k], tab.qd[k], tab.qdd[k], guess=tab.X[k])
            for k in range(len(tab.t))
        ]
    )
    assert (plan.torque_rms() < 0.95 * np.sqrt((tq**2).mean(axis=0))).all()


def test_the_plans_torques_replayed_on_the_plant_reproduce_its_states(rrr, move):
    """Open loop, with the plant's RK4 at a tenth of the node interval: the plan satisfies the
    closed-chain dynamics to its own RK4's discretisation error (here 2e-10 rad)."""
    X0, _, plan = move
    ctl = pp.OpenLoop(plan.effort_at, dt=plan.dt)
    res = pp.simulate(
        pp.Plant(rrr, friction=pp.Friction.none()), ctl, None, 0.5, X0=X0, sim_dt=plan.dt / 10
    )
    assert res.status == "completed"
    assert np.abs(res.q_a - plan.q_a).max() < 1e-8
    assert np.abs(res.qd_a - plan.qd_a).max() < 1e-7


def test_the_plan_is_a_trajectory_ctc_tracks(rrr, move):
    X0, X1, plan = move
    traj = plan.trajectory()
    np.testing.assert_allclose(traj.position(plan.t), plan.X, atol=1e-12)
    np.testing.assert_allclose(traj.velocity(plan.t[5]), plan.Xd[5], atol=1e-12)
    assert not traj.velocity(-1.0).any() and not traj.acceleration(0.7).any()
    np.testing.assert_allclose(traj.position(0.9), plan.X[-1])
    res = pp.simulate(pp.Plant(rrr, friction=pp.Friction.none()), pp.CTC(rrr), traj, 0.6)
    assert res.status == "completed"
    assert np.abs(res.X[-1] - X1).max() < 1e-3


def test_torque_limits_go_to_box_fddp(rrr, move):
    X0, X1, free = move
    limit = 0.9 * free.torque_peak().max()  # clips joint 1 only (a tight box takes ~60 iterations)
    plan = ocp.plan_motion(rrr, X0, X1, 0.5, torque_limit=limit, max_iter=200)
    assert plan.solver == "BoxFDDP" and plan.converged
    assert np.abs(plan.tau).max() <= limit * (1 + 1e-9)
    assert np.abs(plan.X[-1] - X1).max() < 1e-3
    assert plan.settings["torque_limit"] == [limit] * 3


def test_the_margin_barrier_keeps_the_path_away_from_singularities(rrr, move):
    X0, X1, free = move

    def lowest(plan):
        return min(pp.ParallelRobot.singularity_margins(rrr, q).serial for q in plan.q)

    m_free = lowest(free)
    guarded = ocp.plan_motion(rrr, X0, X1, 0.5, margin=m_free + 0.01, margin_weight=1e5)
    assert lowest(guarded) > m_free


def test_euler_and_clear_errors(rrr, move):
    X0, X1, _ = move
    plan = ocp.plan_motion(rrr, X0, X1, 0.3, dt=0.02, integrator="euler")
    assert plan.integrator == "euler" and len(plan.t) == 16
    with pytest.raises(pp.PlanningError, match="did not converge") as info:
        ocp.plan_motion(rrr, X0, X1, 0.5, max_iter=1)
    assert isinstance(info.value.plan, ocp.MotionPlan)
    for kwargs, pattern in (
        ({"integrator": "rk2"}, "rk4"),
        ({"dt": 0.4}, "two intervals"),
        ({"goal_weight": -1.0}, "goal_weight"),
        ({"torque_limit": 0.0}, "torque_limit"),
        ({"torque_limit": [1.0, 2.0]}, r"torque_limit.*a number or 3 \(one per actuated"),
        ({"torque_limit": [[1.0, 2.0, 3.0]]}, "a number or 3"),
    ):
        with pytest.raises(pp.InvalidParametersError, match=pattern):
            ocp.plan_motion(rrr, X0, X1, 0.5, **kwargs)
    with pytest.raises(pp.InvalidInputError, match="X_goal"):
        ocp.plan_motion(rrr, X0, X1[:2], 0.5)
    with pytest.raises(pp.InvalidInputError, match="cost terms"):
        ocp.action_model(rrr, ["torque"])


def test_a_solver_step_where_the_chain_does_not_assemble_is_a_planning_error():
    """A tight torque limit sends Box-FDDP's trial step on the five-bar to a state whose
    elbows cannot meet: a PlanningError with the last iterate and the step's error as
    its cause, not the AssemblyError from inside Crocoddyl's calc."""
    five = pp.load_robot("five-bar")
    X0 = five.home_pose
    with pytest.raises(pp.PlanningError, match=r"step at iteration \d+ failed \(Assembly") as info:
        ocp.plan_motion(five, X0, X0 + [0.03, -0.02], 0.3, dt=0.02, torque_limit=0.81)
    assert isinstance(info.value.__cause__, pp.AssemblyError)
    plan = info.value.plan
    assert isinstance(plan, ocp.MotionPlan) and not plan.converged
    assert np.abs(plan.tau).max() <= 0.81 + 1e-9
