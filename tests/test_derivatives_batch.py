"""Batched derivatives: N states at once, rows equal to N single calls, failed rows NaN."""

from __future__ import annotations

import numpy as np
import pytest

import planar_pm as pp

#: Rows of a batch against single calls, relative to each matrix's norm: the same
#: arithmetic, but the single call's Newton may start from its predictor.
ROW_RTOL = 1e-12


def _rel(A, B):
    return float(np.abs(A - B).max() / max(np.abs(B).max(), 1e-300))


def _rows(robot, n, seed):
    X0 = np.array(robot.defaults.start)
    q0 = robot.pose_configuration(X0)
    rng = np.random.default_rng(seed)
    QA = q0[robot.active_index] + rng.normal(0.0, 0.03, (n, robot.n_active))
    return q0, QA, rng.normal(0, 1, QA.shape), rng.normal(0, 2, QA.shape)


@pytest.mark.parametrize("name", ["3-RRR", "3-RPR", "five-bar"])
@pytest.mark.parametrize("threads", [1, 2])
def test_rows_equal_single_calls(name, threads):
    """Both batches, the compiled core on 1 and 2 threads (200 rows: both threads
    work), one start for every row, against single calls and the Python path."""
    robot = pp.load_robot(name)
    q0, QA, QD, QDD = _rows(robot, 200, 81)
    inv = robot.inverse_dynamics_derivatives_batch(QA, QD, QDD, q_guess=q0, threads=threads)
    assert inv.ok.all() and inv.dtau_dq.shape == (200, robot.n_active, robot.n_active)
    fwd = robot.forward_dynamics_derivatives_batch(QA, QD, inv.tau_a, q_guess=q0, threads=threads)
    assert fwd.ok.all() and fwd.q.shape == (200, robot.nq)
    if pp.core.compiled.BACKEND == "compiled":
        # the compiled rows themselves, no fallback: from starts near each row (from q0,
        # 0.03 rad away, a kind with its own assembly hands most rows to the Python path,
        # status 6, as the single call does)
        cc = robot._compiled_chain(robot.create_data())
        QG = inv.q + 1e-6
        for forward, third in ((False, QDD), (True, inv.tau_a)):
            raw, status = cc.derivatives_batch(forward, QA, QD, third, QG, 1e-14, 50, threads)
            assert not status.any()
            ref = fwd if forward else inv
            assert _rel(raw[:, : robot.n_active], ref.qdd_a if forward else ref.tau_a) <= ROW_RTOL
    d_p = robot.create_data()
    d_p.compiled = False
    for k in (0, 57, 199):
        a = robot.inverse_dynamics_derivatives(QA[k], QD[k], QDD[k], q_guess=q0)
        b = robot.forward_dynamics_derivatives(QA[k], QD[k], inv.tau_a[k], q_guess=q0)
        c = robot.forward_dynamics_derivatives(QA[k], QD[k], inv.tau_a[k], q_guess=q0, data=d_p)
        for n in ("tau_a", "q", "dtau_dq", "dtau_dqd", "dtau_dqdd"):
            assert _rel(getattr(inv.row(k), n), getattr(a, n)) <= ROW_RTOL, (name, k, n)
        for n in ("qdd_a", "q", "dqdd_dq", "dqdd_dqd", "dqdd_dtau"):
            assert _rel(getattr(fwd.row(k), n), getattr(b, n)) <= ROW_RTOL, (name, k, n)
            assert _rel(getattr(fwd.row(k), n), getattr(c, n)) <= ROW_RTOL, (name, k, n)


def test_every_row_of_a_small_batch_and_per_row_guesses():
    """A start per row (q_guess (N, nq), task poses (N, task_dim)), every row checked,
    and the Python path (no compiled core) giving the same record."""
    robot = pp.load_robot("five-bar")
    q0, QA, QD, TAU = _rows(robot, 12, 82)
    QG = np.array([robot.full_configuration(qa, q_guess=q0) for qa in QA])
    X = np.array([robot.task_pose(q) for q in QG])
    d_p = robot.create_data()
    d_p.compiled = False
    a = robot.forward_dynamics_derivatives_batch(QA, QD, TAU, q_guess=QG)
    b = robot.forward_dynamics_derivatives_batch(QA, QD, TAU, X)
    c = robot.forward_dynamics_derivatives_batch(QA, QD, TAU, q_guess=QG, data=d_p)
    for k in range(12):
        s = robot.forward_dynamics_derivatives(QA[k], QD[k], TAU[k], q_guess=QG[k])
        for rec in (a, b, c):
            for n in ("qdd_a", "q", "dqdd_dq", "dqdd_dqd", "dqdd_dtau"):
                assert _rel(getattr(rec.row(k), n), getattr(s, n)) <= ROW_RTOL, (k, n)


def test_a_failed_row_is_nan_and_bad_input_raises():
    robot = pp.load_robot("five-bar")
    q0, QA, QD, TAU = _rows(robot, 5, 83)
    QA[2] = [np.pi, 0.0]  # the legs point apart: no assembly
    for rec in (
        robot.forward_dynamics_derivatives_batch(QA, QD, TAU, q_guess=q0),
        robot.inverse_dynamics_derivatives_batch(QA, QD, TAU, q_guess=q0),
    ):
        assert rec.ok.tolist() == [True, True, False, True, True]
        assert np.isnan(rec.q[2]).all() and np.isfinite(rec.q[[0, 1, 3, 4]]).all()
    with pytest.raises(pp.InvalidInputError, match="expected"):
        robot.forward_dynamics_derivatives_batch(QA[:, :1], QD, TAU)
    with pytest.raises(pp.InvalidInputError, match="as many rows"):
        robot.forward_dynamics_derivatives_batch(QA, QD[:2], TAU)
    with pytest.raises(pp.NonFiniteInputError):
        robot.forward_dynamics_derivatives_batch(QA, QD * np.nan, TAU)
    with pytest.raises(pp.InvalidInputError, match="not both"):
        robot.forward_dynamics_derivatives_batch(QA, QD, TAU, robot.defaults.start, q_guess=q0)
    with pytest.raises(pp.InvalidInputError, match="q_guess"):
        robot.forward_dynamics_derivatives_batch(QA, QD, TAU, q_guess=np.zeros((2, robot.nq)))
    with pytest.raises(pp.InvalidInputError, match="threads"):
        robot.forward_dynamics_derivatives_batch(QA, QD, TAU, threads=0)


def test_a_6d_loop_batch(tmp_path):
    from tests.test_compiled import _six_d_robot

    robot, q = _six_d_robot(tmp_path)
    rng = np.random.default_rng(84)
    QA = q[robot.active_index] + rng.normal(0.0, 0.02, (6, 2))
    QD, QDD = rng.normal(0, 1, (6, 2)), rng.normal(0, 1, (6, 2))
    rec = robot.inverse_dynamics_derivatives_batch(QA, QD, QDD, q_guess=q)
    assert rec.ok.all()
    for k in range(6):
        s = robot.inverse_dynamics_derivatives(QA[k], QD[k], QDD[k], q_guess=q)
        assert _rel(rec.dtau_dq[k], s.dtau_dq) <= ROW_RTOL
