"""The reference motion batched: the compiled core against the Python path.

:func:`planar_pm.core.motion.joint_motion` on the compiled core (configurations
unwrapped at once, the per-sample part and the margins' screen in C++) equals
:func:`planar_pm.core.motion.reference_motion`, the per-sample Python loop, on
every kind, on robots from their files (one with a ``6d`` loop), and fails
where it fails: the same sample, the same message, the same margin. The
3-RRR's own vectorised formulas screen their parallel measure the same way.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import planar_pm as pp
from planar_pm.core import compiled, motion
from planar_pm.core.numerics import SINGULAR_THRESHOLD, TWO_PI, inverse_condition_batch

ROOT = Path(__file__).resolve().parent.parent

needs_compiled = pytest.mark.skipif(
    compiled.BACKEND != "compiled", reason=f"compiled core not in use: {compiled.REASON}"
)

#: The compiled path against the Python one: relative to each array's largest entry.
TOL = 1e-12


def _files(name: str) -> pp.ParallelRobot:
    base = ROOT / name
    return pp.ParallelRobot.from_urdf(f"{base}.urdf", f"{base}.yaml")


def _robots() -> list[tuple[str, object]]:
    """(label, factory): a fresh robot per call (the compiled and the Python path each one)."""
    return [
        ("3-RRR", lambda: pp.load_robot("3-RRR")),
        ("3-RPR", lambda: pp.load_robot("3-RPR")),
        ("five-bar", lambda: pp.load_robot("five-bar")),
        ("five-bar files", lambda: _files("urdf/five_bar")),
        ("3-RPR files", lambda: _files("urdf/planar_3rpr")),
        ("two-RPR files (6d)", lambda: _files("examples/data/two_rpr_6d")),
    ]


ROBOTS = _robots()
IDS = [label for label, _ in ROBOTS]


def _path(robot, n: int):
    """``n`` samples (1 ms apart) of the kind's demo path, or a small circle about home."""
    t = 1e-3 * np.arange(n)
    demo = robot.defaults.demo
    if demo is not None:
        return t, demo.position(t), demo.velocity(t), demo.acceleration(t)
    X0 = np.asarray(robot.home_pose, dtype=float)
    w, r = 2.0, 0.01
    c, s = np.cos(w * t), np.sin(w * t)
    X, Xd, Xdd = np.tile(X0, (n, 1)), np.zeros((n, len(X0))), np.zeros((n, len(X0)))
    X[:, :2] += r * np.stack((c - 1.0, s), axis=1)
    Xd[:, :2] = r * w * np.stack((-s, c), axis=1)
    Xdd[:, :2] = -r * w * w * np.stack((c, s), axis=1)
    return t, X, Xd, Xdd


def _python(factory):
    r = factory()
    r._data.compiled = False  # this robot's own scratch: the Python path
    return r


def _rel(a, b):
    return float(np.nanmax(np.abs(a - b)) / max(float(np.nanmax(np.abs(b))), 1e-300))


@needs_compiled
@pytest.mark.parametrize(("label", "factory"), ROBOTS, ids=IDS)
def test_compiled_motion_equals_the_python_path(label, factory, monkeypatch):
    robot, ref = factory(), _python(factory)
    n = 2001 if robot.kind != "urdf" else 301  # Newton per sample on the files' robots
    t, X, Xd, Xdd = _path(robot, n)
    calls = []
    monkeypatch.setattr(motion, "reference_motion", lambda *a, **k: calls.append(1))
    got = motion.joint_motion(robot, t, X, Xd, Xdd, check=True)
    assert not calls  # the compiled path ran
    monkeypatch.undo()
    want = motion.joint_motion(ref, t, X, Xd, Xdd, check=True)
    for a, b in zip(got, want, strict=True):
        assert np.isfinite(a).all() and a.shape == (n, robot.n_active)
        assert _rel(a, b) <= TOL
    # the configurations by the kind's program in C++ (the compiled reference pass) against
    # its batched closed form in numpy: to rounding, not to the bit (libm's atan2 and acos)
    assert _rel(got[0], want[0]) <= 4e-16 * robot.nq


@needs_compiled
@pytest.mark.parametrize(("label", "factory"), ROBOTS, ids=IDS)
def test_compiled_margins_equal_numpys(label, factory):
    """Exact (threshold 0): the margins of check_margins; screened: a lower bound, exact
    below the threshold (1 + 1e-6), and on these paths every sample cleared."""
    robot = factory()
    t, X, Xd, Xdd = _path(robot, 201)
    Q, failed, _ = motion.path_configurations(robot, X, None, True)
    assert failed == len(t)
    cc = robot._compiled_chain(robot._data)
    rows = [int(r) for r in robot._task_rows]
    d = robot.create_data().pin
    mats = [motion._sample_matrices(robot, d, q) for q in Q]
    par = inverse_condition_batch(np.array([m[0] for m in mats]))
    ser = inverse_condition_batch(np.array([m[1] for m in mats]))
    _, _, exact, status = cc.motion_batch(Q, Xd, Xdd, int(robot._task_id), rows, 0.0, 1)
    assert not status.any()
    assert np.abs(exact[:, 0] - par).max() <= TOL and np.abs(exact[:, 1] - ser).max() <= TOL
    for thr in (SINGULAR_THRESHOLD, 0.5 * min(par.min(), ser.min()), 1.1 * ser.min()):
        _, _, screened, _ = cc.motion_batch(Q, Xd, Xdd, int(robot._task_id), rows, thr, 2)
        bound = thr * (1.0 + 1e-6)
        for j, m in enumerate((par, ser)):
            s = screened[:, j]
            assert (s <= m * (1.0 + 1e-12)).all()
            below = m < bound
            assert np.abs(s[below] - m[below]).max(initial=0.0) <= TOL
            assert ((s == bound) | (np.abs(s - m) <= TOL)).all()
    _, _, screened, _ = cc.motion_batch(
        Q, Xd, Xdd, int(robot._task_id), rows, SINGULAR_THRESHOLD, 1
    )
    assert (screened == SINGULAR_THRESHOLD * (1.0 + 1e-6)).all()  # no SVD on these paths


def _conditioned(rng, n: int, ratio: float) -> np.ndarray:
    """A random n x n matrix whose inverse condition number is about ``ratio``."""
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    s = np.geomspace(1.0, ratio, n)
    return (U * s) @ V.T * rng.uniform(0.1, 10.0, n)


@needs_compiled
@pytest.mark.parametrize("n", [2, 3, 6, 9])
def test_the_screen_is_a_lower_bound_and_exact_below_the_threshold(n):
    """Matrices whose unit-column inverse condition numbers straddle the threshold,
    zero columns, and the exact measure against numpy's SVD."""
    rng = np.random.default_rng(n)
    cc = pp.load_robot("five-bar")._compiled_chain(pp.load_robot("five-bar").create_data())
    A = np.array([_conditioned(rng, n, r) for r in np.geomspace(1e-4, 1.0, 400)])
    A[7, :, 1] = 0.0  # a zero column: 0
    A[8, 2 % n] = 0.0  # a zero row: singular
    want = inverse_condition_batch(A)
    flat = A.reshape(len(A), n * n)
    exact = cc.inverse_condition_batch(flat, n, 0.0)
    assert np.abs(exact - want).max() <= TOL
    assert exact[7] == 0.0
    for thr in (0.02, 0.1, 0.3, float(np.median(want))):
        s = cc.inverse_condition_batch(flat, n, thr)
        bound = thr * (1.0 + 1e-6)
        assert (s <= want + TOL).all()
        below = want < bound
        assert below.any() and (~below).any()
        assert np.abs(s[below] - want[below]).max() <= TOL
        cleared = s == bound
        assert cleared.sum() >= 0.5 * (want > 2.0 * thr).sum()  # the screen does its work


@needs_compiled
@pytest.mark.parametrize("n", [2, 6, 9])
def test_the_screen_along_a_smooth_family_crossing_the_threshold(n):
    """Rows near their predecessor (the anchor of near_anchor, Weyl's bound) as along a
    path: a family whose measure falls through the threshold and rises again, slowly and
    then in jumps; never cleared below, exact there, and most rows above cleared."""
    rng = np.random.default_rng(40 + n)
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    t = np.linspace(0.0, 1.0, 3000)
    low = np.concatenate((np.geomspace(0.5, 1e-3, 1500), np.geomspace(1e-3, 0.5, 1500)))
    low[2000::97] = 0.011  # jumps down beside the threshold
    cols = 1.0 + 0.5 * np.sin(3.0 * t)[:, None] * np.linspace(-1.0, 1.0, n)
    A = np.array(
        [(U * np.geomspace(1.0, lo, n)) @ V.T * c for lo, c in zip(low, cols, strict=True)]
    )
    want = inverse_condition_batch(A)
    cc = pp.load_robot("five-bar")._compiled_chain(pp.load_robot("five-bar").create_data())
    thr = 0.02
    s = cc.inverse_condition_batch(A.reshape(len(A), n * n), n, thr)
    bound = thr * (1.0 + 1e-6)
    below = want < bound
    assert below.sum() > 100 and (~below).sum() > 100
    np.testing.assert_allclose(s[below], want[below], rtol=0, atol=TOL)
    assert (s <= want + TOL).all()
    assert (s == bound).sum() >= 0.8 * (want > 2.0 * thr).sum()


@needs_compiled
@pytest.mark.parametrize(
    ("kind", "line", "match"),
    [
        ("3-RPR", ((0.0, 0.0, 0.6), (0.0, 0.0, 0.0)), r"t = 0\.\d+ s: parallel singularity"),
        ("3-RPR", ((0.0, 0.0, np.pi / 2), (0.6, 0.0, np.pi / 2)), r"unreachable: leg \d"),
        ("five-bar", ((0.125, 0.30), (0.125, 0.50)), r"t = 0\.9\d* s: serial singularity"),
        ("five-bar", ((0.125, 0.30), (0.125, 0.90)), r"reference path fails at t = 0\.\d+ s"),
        ("3-RRR", ((0.5, 0.3, 0.0), (2.0, 0.3, 0.0)), r"reference path fails at t = 0\.\d+ s"),
    ],
)
def test_the_same_error_at_the_same_sample(kind, line, match):
    """Singular and unreachable paths (the tests of test_robots): the compiled path
    raises the Python path's error, its time, pose, cause and margin to the bit."""
    robot, ref = pp.load_robot(kind), _python(lambda: pp.load_robot(kind))
    start, end = (np.array(p, dtype=float) for p in line)
    if kind == "3-RPR":  # about the kind's home position
        x, y, _ = robot.params.home
        start[:2] += (x, y)
        end[:2] += (x, y)
    path = pp.Line(start=tuple(start), end=tuple(end), duration=1.0)
    t = 1e-3 * np.arange(1001)
    X, Xd, Xdd = path.position(t), path.velocity(t), path.acceleration(t)
    errors = []
    for r in (robot, ref):
        with pytest.raises(pp.ReferencePathError, match=match) as info:
            motion.joint_motion(r, t, X, Xd, Xdd, check=True)
        errors.append(info.value)
    a, b = errors
    assert str(a) == str(b) and a.t == b.t and a.leg == b.leg
    np.testing.assert_array_equal(a.pose, b.pose)
    assert type(a.cause) is type(b.cause) and str(a.cause) == str(b.cause)
    if isinstance(b.cause, pp.SingularConfigurationError):
        assert a.cause.kind == b.cause.kind and a.cause.measure == b.cause.measure
    # without the check: the same motion, NaN rows where out of reach
    got = motion.joint_motion(robot, t, X, Xd, Xdd)
    want = motion.joint_motion(ref, t, X, Xd, Xdd)
    for u, v in zip(got, want, strict=True):
        np.testing.assert_array_equal(np.isnan(u), np.isnan(v))
        assert _rel(u, v) <= 1e-9  # up to the singularity's own conditioning


@needs_compiled
def test_files_robot_errors_equal_the_python_path():
    """A robot from its files (Newton per sample): the five-bar stretched to its serial
    singularity and past its reach."""
    t = 1e-3 * np.arange(401)
    for end, match in (((0.125, 0.50), "serial singularity"), ((0.125, 0.9), "t = ")):
        path = pp.Line(start=(0.125, 0.30 + 0.15), end=end, duration=0.4)
        X, Xd, Xdd = path.position(t), path.velocity(t), path.acceleration(t)
        errors = []
        for r in (_files("urdf/five_bar"), _python(lambda: _files("urdf/five_bar"))):
            with pytest.raises(pp.ReferencePathError, match=match) as info:
                motion.joint_motion(r, t, X, Xd, Xdd, check=True)
            errors.append(info.value)
        assert str(errors[0]) == str(errors[1]) and errors[0].t == errors[1].t


@needs_compiled
def test_an_overflow_raises_the_python_paths_error():
    """A row the compiled batch refuses (qdd_a not finite) goes through the Python path."""
    robot, ref = pp.load_robot("five-bar"), _python(lambda: pp.load_robot("five-bar"))
    t, X, Xd, Xdd = _path(robot, 50)
    Xdd = Xdd.copy()
    Xdd[31] = 1e308
    msgs = []
    for r in (robot, ref):
        with pytest.raises(pp.InputOverflowError) as info:
            motion.joint_motion(r, t, X, Xd, Xdd, check=True)
        msgs.append(str(info.value))
    assert msgs[0] == msgs[1]


def test_unwrap_path_is_unwrap_one_row_after_another():
    """Whole turns along a path, to the bit: drifting angles, jumps of turns, and jumps of
    half a turn (the row-by-row rule)."""
    robot = pp.load_robot("3-RRR")
    rng = np.random.default_rng(3)
    n = 500
    base = robot.home_configuration + np.cumsum(rng.normal(0.0, 0.05, (n, robot.nq)), axis=0)
    jumps = TWO_PI * rng.integers(-2, 3, (n, robot.nq))
    tie = base.copy()  # rows exactly half a turn apart after an odd turn: rounding to even
    i = robot._revolute_indices[0]
    tie[10:13, i] = 0.0, -0.55 * TWO_PI, -0.55 * TWO_PI - TWO_PI / 2
    half = base + jumps + np.pi * (rng.random((n, robot.nq)) < 0.05)
    for Q in (base, base + jumps, half, tie):
        for ref in (None, Q[0] + TWO_PI * 3.0):
            got = motion.unwrap_path(robot, Q, ref)
            want, prev = np.empty_like(Q), ref
            for k in range(n):
                want[k] = Q[k].copy() if prev is None else motion.unwrap(robot, Q[k], prev)
                prev = want[k]
            np.testing.assert_array_equal(got, want)
    fixed = [i for i in range(robot.nq) if i not in robot._revolute_indices]
    got = motion.unwrap_path(robot, base + jumps, None)
    np.testing.assert_array_equal(got[:, fixed], (base + jumps)[:, fixed])


def test_the_python_backend_runs_the_reference_loop(monkeypatch):
    robot = _python(lambda: pp.load_robot("five-bar"))
    t, X, Xd, Xdd = _path(robot, 20)
    calls = []
    real = motion.reference_motion
    monkeypatch.setattr(
        motion, "reference_motion", lambda *a, **k: calls.append(1) or real(*a, **k)
    )
    motion.joint_motion(robot, t, X, Xd, Xdd)
    assert calls == [1]


def test_the_3rrr_path_check_screens_its_parallel_measure():
    """The 3-RRR's own vectorised check: the screened parallel measure is the exact one
    below the threshold (1 + 1e-6) and a lower bound above; the check fails where the
    unscreened one does."""
    from planar_pm.robots.rrr3.robot import PARALLEL_THRESHOLD

    robot = pp.load_robot("3-RRR")
    an = robot.analytic
    rng = np.random.default_rng(5)
    X = np.column_stack(
        (rng.uniform(0.2, 0.8, 3000), rng.uniform(0.1, 0.7, 3000), rng.uniform(-np.pi, np.pi, 3000))
    )
    q = an.configurations(X, np.ones(3))
    J = an._jacobians(q, frozenset())[0]
    np.testing.assert_array_equal(np.moveaxis(an._jz1_stacked(q.T.copy()), -1, 0), J)
    J = J.copy()
    J[..., 2] /= an.geometry.l3.mean()
    fin = np.isfinite(J).all(axis=(1, 2))
    sv = np.linalg.svd(J[fin], compute_uv=False)
    exact = an.parallel_measure(q)  # samples last: the measure of J_z1 (N, 3, 3) to the bit
    np.testing.assert_array_equal(exact[fin], sv[:, -1] / sv[:, 0])
    assert np.isnan(exact[~fin]).all()
    assert np.isnan(exact).any() and (exact < PARALLEL_THRESHOLD).any()
    for thr in (PARALLEL_THRESHOLD, 0.3):
        s = an._parallel_screened(q, thr)
        np.testing.assert_array_equal(an._parallel_screened(q, thr, an._jz1(q)), s)
        fin = np.isfinite(exact)
        np.testing.assert_array_equal(np.isnan(s), ~fin)
        below = fin & (exact < thr * (1.0 + 1e-6))
        np.testing.assert_array_equal(s[below], exact[below])
        assert (s[fin] <= exact[fin]).all()
        assert (s[fin] == thr * (1.0 + 1e-6)).sum() > 0.5 * (exact[fin] > 2 * thr).sum()


def test_the_3rrr_joint_motion_is_unchanged():
    """The 3-RRR's override (its corrected formulas) with the shared Jacobians and the
    screened check: the unscreened formulas' numbers to the bit, and its errors."""
    robot = pp.load_robot("3-RRR")
    an = robot.analytic
    t, X, Xd, Xdd = _path(robot, 3001)
    got = robot.joint_motion(t, X, Xd, Xdd, check=True)
    want = an.joint_motion(an.configurations(X, np.ones(3)), Xd, Xdd)
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a, b)
    ref = pp.JointReference(robot, pp.Line((0.5, 0.3, 0.0), (2.0, 0.3, 0.0), 2.0))
    with pytest.raises(pp.ReferencePathError, match=r"fails at t = 0\.\d+ s, leg 2: serial"):
        ref.check(3.0)


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_clears_inverse_condition_never_clears_a_measure_below(n):
    """The vectorised certificate (numerics.clears_inverse_condition): True only where
    s_min / s_max is above the threshold (1 + 1e-6), and it clears most of those well
    above; a row not finite is never cleared."""
    from planar_pm.core.numerics import clears_inverse_condition

    rng = np.random.default_rng(10 + n)
    A = np.array([_conditioned(rng, n, r) for r in np.geomspace(1e-4, 1.0, 600)])
    A[3, 0, 0] = np.nan
    s = np.linalg.svd(np.nan_to_num(A), compute_uv=False)
    with np.errstate(invalid="ignore"):
        measure = s[:, -1] / s[:, 0]
    for thr in (0.02, 0.2, 0.5):
        ok = clears_inverse_condition(A, thr)
        assert not ok[3]
        assert (measure[ok] > thr * (1.0 + 1e-6)).all()
        if n > 1 and thr < 0.5:
            assert ok.sum() >= 0.5 * (measure > 2.0 * thr).sum() > 0
